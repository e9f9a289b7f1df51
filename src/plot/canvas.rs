//! A drawing surface in logical pixels over a plotters backend.
//!
//! Charts lay themselves out in *logical* pixels (the size the user asked
//! for). A [`Canvas`] maps them to *device* pixels: 1:1 for SVG, and
//! `scale`:1 for the bitmap, which is rendered supersampled and averaged
//! down so that lines and markers are antialiased.
//!
//! It also hides two differences between plotters' SVG and bitmap backends:
//! - Axis-aligned lines are drawn as filled rectangles snapped to whole
//!   logical pixels, so grid lines, ticks and frames stay crisp in both.
//! - Text is always anchored at the top of its layout box, and the baseline
//!   is placed from the font's own metrics, because the two backends put the
//!   baseline at different heights for the same anchor (the bitmap backend
//!   puts it at half the text size below the anchor; the SVG one 0.76 em
//!   below). The SVG font size is also corrected so that its em matches the
//!   `ab_glyph` size used to measure text.

use plotters::coord::Shift;
use plotters::element::{Circle, DashedPathElement, PathElement, Polygon, Rectangle};
use plotters::prelude::{DrawingArea, DrawingBackend};
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{Color, FontTransform, ShapeStyle, TextStyle};

use super::clip::Rect;
use super::font::{font_desc, CAP_HEIGHT};
use super::palette::{RGBColor, WHITE};
use super::{LineStyle, Marker, PlotError};

/// Which backend a canvas draws on (they place text differently).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Target {
    Bitmap,
    Svg,
}

/// Horizontal text alignment relative to the anchor point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum HAlign {
    Left,
    Centre,
    Right,
}

/// Vertical text alignment relative to the anchor point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum VAlign {
    /// The top of capital letters is at the anchor.
    Top,
    /// Capital letters are centred on the anchor.
    Middle,
}

/// ab_glyph's text size is the ascender-to-descender height (2384 font
/// units); the em is 2048 units.
const EM_PER_SIZE: f64 = 2048.0 / 2384.0;

/// A logical-pixel drawing surface.
pub(crate) struct Canvas<DB: DrawingBackend> {
    area: DrawingArea<DB, Shift>,
    scale: f64,
    target: Target,
    width: f64,
    height: f64,
}

impl<DB: DrawingBackend> Canvas<DB> {
    /// A canvas over the whole of `area`, with `scale` device pixels per
    /// logical pixel.
    pub fn new(area: DrawingArea<DB, Shift>, scale: f64, target: Target) -> Self {
        let (w, h) = area.dim_in_pixel();
        Canvas {
            width: f64::from(w) / scale,
            height: f64::from(h) / scale,
            area,
            scale,
            target,
        }
    }

    /// The sub-canvas with logical origin `(x, y)` and size `(w, h)`.
    pub fn sub(&self, x: f64, y: f64, w: f64, h: f64) -> Self {
        let area = self.area.clone().shrink(
            (self.dev(x), self.dev(y)),
            (self.dev(w).max(1), self.dev(h).max(1)),
        );
        Canvas::new(area, self.scale, self.target)
    }

    /// Logical width.
    pub fn width(&self) -> f64 {
        self.width
    }

    /// Logical height.
    pub fn height(&self) -> f64 {
        self.height
    }

    fn dev(&self, v: f64) -> i32 {
        (v * self.scale).round() as i32
    }

    fn dev_pt(&self, p: (f64, f64)) -> (i32, i32) {
        (self.dev(p.0), self.dev(p.1))
    }

    fn stroke(&self, colour: RGBColor, width: f64) -> ShapeStyle {
        ShapeStyle {
            color: colour.to_rgba(),
            filled: false,
            stroke_width: (width * self.scale).round().max(1.0) as u32,
        }
    }

    /// Fills `r` (device pixels `[x0, x1) x [y0, y1)` after rounding).
    pub fn fill_rect(&self, r: Rect, colour: RGBColor) -> Result<(), PlotError> {
        let (x0, y0) = self.dev_pt((r.x0, r.y0));
        let (x1, y1) = self.dev_pt((r.x1, r.y1));
        let (x1, y1) = (x1.max(x0 + 1), y1.max(y0 + 1));
        self.area
            .draw(&Rectangle::new([(x0, y0), (x1, y1)], colour.filled()))?;
        Ok(())
    }

    /// Snaps a line of `width` centred on `c` to whole logical pixels.
    fn snap(c: f64, width: f64) -> (f64, f64) {
        let w = width.round().max(1.0);
        let a = (c - w / 2.0).round();
        (a, a + w)
    }

    /// A crisp horizontal line from `x0` to `x1` at height `y`, optionally
    /// dashed with `(dash, gap)` lengths.
    pub fn hline(
        &self,
        x0: f64,
        x1: f64,
        y: f64,
        width: f64,
        colour: RGBColor,
        dash: Option<(f64, f64)>,
    ) -> Result<(), PlotError> {
        let (y0, y1) = Self::snap(y, width);
        let (x0, x1) = (x0.min(x1), x0.max(x1));
        for (a, b) in dashes(x0, x1, dash) {
            self.fill_rect(
                Rect {
                    x0: a,
                    y0,
                    x1: b,
                    y1,
                },
                colour,
            )?;
        }
        Ok(())
    }

    /// A crisp vertical line from `y0` to `y1` at `x`, optionally dashed.
    pub fn vline(
        &self,
        x: f64,
        y0: f64,
        y1: f64,
        width: f64,
        colour: RGBColor,
        dash: Option<(f64, f64)>,
    ) -> Result<(), PlotError> {
        let (x0, x1) = Self::snap(x, width);
        let (y0, y1) = (y0.min(y1), y0.max(y1));
        for (a, b) in dashes(y0, y1, dash) {
            self.fill_rect(
                Rect {
                    x0,
                    y0: a,
                    x1,
                    y1: b,
                },
                colour,
            )?;
        }
        Ok(())
    }

    /// The outline of `r`, drawn inside-out centred on its edges.
    pub fn stroke_rect(&self, r: Rect, width: f64, colour: RGBColor) -> Result<(), PlotError> {
        let half = width.round().max(1.0) / 2.0;
        self.hline(r.x0 - half, r.x1 + half, r.y0, width, colour, None)?;
        self.hline(r.x0 - half, r.x1 + half, r.y1, width, colour, None)?;
        self.vline(r.x0, r.y0, r.y1, width, colour, None)?;
        self.vline(r.x1, r.y0, r.y1, width, colour, None)
    }

    /// A polyline in `style` (a no-op for [`LineStyle::None`] or fewer than
    /// two points).
    pub fn polyline(
        &self,
        points: &[(f64, f64)],
        colour: RGBColor,
        width: f64,
        style: LineStyle,
    ) -> Result<(), PlotError> {
        if points.len() < 2 {
            return Ok(());
        }
        let pts: Vec<(i32, i32)> = points.iter().map(|&p| self.dev_pt(p)).collect();
        let stroke = self.stroke(colour, width);
        let dashed = |dash: f64, gap: f64| {
            let dash = (dash * self.scale).round().max(1.0) as i32;
            let gap = (gap * self.scale).round().max(1.0) as i32;
            DashedPathElement::new(pts.clone(), dash, gap, stroke)
        };
        match style {
            LineStyle::None => {}
            LineStyle::Solid => self.area.draw(&PathElement::new(pts.clone(), stroke))?,
            LineStyle::Dashed => self
                .area
                .draw(&dashed(3.5 * width.max(2.0), 2.0 * width.max(2.0)))?,
            LineStyle::Dotted => self.area.draw(&dashed(width, 1.5 * width.max(2.0)))?,
        }
        Ok(())
    }

    /// A marker of `shape`, `size` pixels across, centred on `c`. Filled
    /// shapes get a thin white edge so overlapping markers stay distinct.
    pub fn marker(
        &self,
        shape: Marker,
        c: (f64, f64),
        size: f64,
        colour: RGBColor,
    ) -> Result<(), PlotError> {
        let r = size / 2.0;
        let edge = 1.0;
        let polygon = |pts: &[(f64, f64)], rad: f64| -> Vec<(i32, i32)> {
            pts.iter()
                .map(|&(dx, dy)| self.dev_pt((c.0 + dx * rad, c.1 + dy * rad)))
                .collect()
        };
        let filled_polygon = |unit: &[(f64, f64)], rad: f64| -> Result<(), PlotError> {
            self.area
                .draw(&Polygon::new(polygon(unit, rad + edge), WHITE.filled()))?;
            self.area
                .draw(&Polygon::new(polygon(unit, rad), colour.filled()))?;
            Ok(())
        };
        match shape {
            Marker::Circle => {
                let c = self.dev_pt(c);
                let rd = (r * self.scale).round().max(1.0) as i32;
                let re = ((r + edge) * self.scale).round() as i32;
                self.area.draw(&Circle::new(c, re, WHITE.filled()))?;
                self.area.draw(&Circle::new(c, rd, colour.filled()))?;
            }
            Marker::Square => {
                let s = 0.9;
                filled_polygon(&[(-s, -s), (s, -s), (s, s), (-s, s)], r)?;
            }
            Marker::Diamond => {
                let (w, h) = (0.95, 1.25);
                filled_polygon(&[(0.0, -h), (w, 0.0), (0.0, h), (-w, 0.0)], r)?;
            }
            Marker::Triangle => {
                let k = 1.25;
                filled_polygon(&[(0.0, -k), (0.866 * k, 0.5 * k), (-0.866 * k, 0.5 * k)], r)?;
            }
            Marker::InvertedTriangle => {
                let k = 1.25;
                filled_polygon(
                    &[(0.0, k), (0.866 * k, -0.5 * k), (-0.866 * k, -0.5 * k)],
                    r,
                )?;
            }
            Marker::Cross | Marker::Plus => {
                let k = if shape == Marker::Cross { 0.8 } else { 1.05 };
                let arms: [[(f64, f64); 2]; 2] = if shape == Marker::Cross {
                    [[(-k, -k), (k, k)], [(-k, k), (k, -k)]]
                } else {
                    [[(-k, 0.0), (k, 0.0)], [(0.0, -k), (0.0, k)]]
                };
                let stroke = self.stroke(colour, (size / 4.0).max(1.5));
                for arm in arms {
                    self.area
                        .draw(&PathElement::new(polygon(&arm, r), stroke))?;
                }
            }
        }
        Ok(())
    }

    /// Draws `text` of `size` pixels anchored at `pos`. `vertical` text
    /// reads upwards (the y-axis label); its alignment is relative to the
    /// text's own frame.
    #[allow(clippy::too_many_arguments)]
    pub fn text(
        &self,
        text: &str,
        pos: (f64, f64),
        size: f64,
        colour: RGBColor,
        h: HAlign,
        v: VAlign,
        vertical: bool,
    ) -> Result<(), PlotError> {
        if text.is_empty() {
            return Ok(());
        }
        let size_dev = size * self.scale;
        // Distance from the anchor down to the baseline, in the text frame.
        let baseline = match v {
            VAlign::Top => CAP_HEIGHT * size_dev,
            VAlign::Middle => 0.5 * CAP_HEIGHT * size_dev,
        };
        // Where each backend puts the baseline below a top anchor, and the
        // size to request so that the em matches ab_glyph's.
        let (backend_baseline, backend_size) = match self.target {
            Target::Bitmap => (0.5 * size_dev, size_dev),
            Target::Svg => (0.76 * EM_PER_SIZE * size_dev, 1.24 * EM_PER_SIZE * size_dev),
        };
        let shift = baseline - backend_baseline;
        let (x, y) = (pos.0 * self.scale, pos.1 * self.scale);
        let (x, y) = if vertical {
            (x + shift, y)
        } else {
            (x, y + shift)
        };
        let hpos = match h {
            HAlign::Left => HPos::Left,
            HAlign::Centre => HPos::Center,
            HAlign::Right => HPos::Right,
        };
        let mut style = TextStyle::from(font_desc(backend_size))
            .color(&colour)
            .pos(Pos::new(hpos, VPos::Top));
        if vertical {
            style = style.transform(FontTransform::Rotate270);
        }
        self.area
            .draw_text(text, &style, (x.round() as i32, y.round() as i32))?;
        Ok(())
    }
}

/// The solid pieces of `[a, b]` for a `(dash, gap)` pattern (the whole
/// interval when `None`).
fn dashes(a: f64, b: f64, dash: Option<(f64, f64)>) -> Vec<(f64, f64)> {
    match dash {
        Some((d, g)) if d > 0.0 && g > 0.0 => {
            let mut out = Vec::new();
            let mut s = a;
            while s < b {
                out.push((s, (s + d).min(b)));
                s += d + g;
            }
            out
        }
        _ => vec![(a, b)],
    }
}
