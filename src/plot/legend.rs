//! The legend: where it goes and how it is drawn.

use plotters::prelude::DrawingBackend;

use super::canvas::{Canvas, HAlign, VAlign};
use super::clip::Rect;
use super::palette::{RGBColor, LEGEND_BORDER, TEXT, WHITE};
use super::{LineStyle, Marker, PlotError};

/// Where the legend is drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LegendPosition {
    /// The inside corner that covers no data (tried in the order upper
    /// right, upper left, lower right, lower left); if every corner would
    /// cover data, outside the plot on the right.
    #[default]
    Auto,
    /// Inside the plot, upper right corner.
    UpperRight,
    /// Inside the plot, upper left corner.
    UpperLeft,
    /// Inside the plot, lower right corner.
    LowerRight,
    /// Inside the plot, lower left corner.
    LowerLeft,
    /// To the right of the plot (the plot is narrowed to make room).
    OutsideRight,
    /// No legend.
    Hidden,
}

/// Text size of legend entries.
pub(crate) const LEGEND_TEXT: f64 = 17.0;
/// Height of one legend row.
const ROW: f64 = 25.0;
/// Inner padding of the legend box.
const PAD: f64 = 9.0;
/// Length of the line sample.
const SAMPLE: f64 = 36.0;
/// Gap between the sample and the text.
const GAP: f64 = 8.0;
/// Distance of an inside legend from the plot frame.
pub(crate) const INSET: f64 = 10.0;

/// What one legend row shows.
#[derive(Clone, Debug)]
pub(crate) struct LegendEntry {
    pub name: String,
    pub colour: RGBColor,
    pub line: LineStyle,
    pub line_width: f64,
    pub marker: Option<Marker>,
    pub marker_size: f64,
}

/// The size of the legend box for `entries`.
pub(crate) fn legend_size(entries: &[LegendEntry]) -> (f64, f64) {
    let text_w = entries
        .iter()
        .map(|e| super::font::text_width(&e.name, LEGEND_TEXT))
        .fold(0.0, f64::max);
    (
        2.0 * PAD + SAMPLE + GAP + text_w,
        2.0 * PAD + ROW * entries.len() as f64 - 4.0,
    )
}

/// The legend rectangle for an inside corner of `plot`, or `None` for the
/// positions that are not inside corners.
pub(crate) fn corner_rect(position: LegendPosition, plot: &Rect, size: (f64, f64)) -> Option<Rect> {
    let (w, h) = size;
    let left = plot.x0 + INSET;
    let right = plot.x1 - INSET - w;
    let top = plot.y0 + INSET;
    let bottom = plot.y1 - INSET - h;
    let (x, y) = match position {
        LegendPosition::UpperRight => (right, top),
        LegendPosition::UpperLeft => (left, top),
        LegendPosition::LowerRight => (right, bottom),
        LegendPosition::LowerLeft => (left, bottom),
        _ => return None,
    };
    Some(Rect {
        x0: x,
        y0: y,
        x1: x + w,
        y1: y + h,
    })
}

/// Draws the legend box at `rect`.
pub(crate) fn draw_legend<DB: DrawingBackend>(
    canvas: &Canvas<DB>,
    entries: &[LegendEntry],
    rect: Rect,
) -> Result<(), PlotError> {
    canvas.fill_rect(rect, WHITE)?;
    canvas.stroke_rect(rect, 1.0, LEGEND_BORDER)?;
    for (i, e) in entries.iter().enumerate() {
        let yc = rect.y0 + PAD + ROW * i as f64 + (ROW - 4.0) / 2.0;
        let x0 = rect.x0 + PAD;
        if e.line != LineStyle::None {
            canvas.polyline(
                &[(x0, yc), (x0 + SAMPLE, yc)],
                e.colour,
                e.line_width,
                e.line,
            )?;
        }
        if let Some(m) = e.marker {
            canvas.marker(
                m,
                (x0 + SAMPLE / 2.0, yc),
                e.marker_size.min(ROW - 8.0),
                e.colour,
            )?;
        }
        canvas.text(
            &e.name,
            (x0 + SAMPLE + GAP, yc),
            LEGEND_TEXT,
            TEXT,
            HAlign::Left,
            VAlign::Middle,
            false,
        )?;
    }
    Ok(())
}
