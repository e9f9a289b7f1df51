//! [`Chart`]: one set of axes with line and scatter series.

use std::path::Path;

use plotters::prelude::DrawingBackend;

use super::axis::Axis;
use super::canvas::{Canvas, HAlign, VAlign};
use super::clip::{clip_polyline, Rect};
use super::font::{register_fonts, text_width, CAP_HEIGHT};
use super::legend::{corner_rect, draw_legend, legend_size, LegendEntry};
use super::output::{self, Render, RenderReport, SavedChart};
use super::palette::{
    series_colour, RGBColor, FRAME, GRID_MAJOR, GRID_MINOR, REFERENCE, TEXT, WHITE,
};
use super::reference::{Orientation, ReferenceLine};
use super::series::MarkerChoice;
use super::ticks::{linear_ticks_with_step, ticks, ExponentStyle, Ticks};
use super::{LegendPosition, LineStyle, Marker, PlotError, Scale, Series};

/// Text sizes (see [`font`](super::font) for what a size measures).
const TITLE_TEXT: f64 = 24.0;
const AXIS_LABEL_TEXT: f64 = 20.0;
const TICK_TEXT: f64 = 17.0;
/// Reference-line and point labels.
const NOTE_TEXT: f64 = 15.0;
/// Height of a line of text from the top of capitals to the bottom of
/// descenders, as a fraction of the text size.
const LINE_HEIGHT: f64 = CAP_HEIGHT + 0.21;

const MARGIN: f64 = 16.0;
const TICK_LEN: f64 = 6.0;
const MINOR_TICK_LEN: f64 = 3.5;
/// Gap between a tick's end and its label.
const TICK_GAP: f64 = 5.0;
/// Gap between tick labels and the axis label.
const LABEL_GAP: f64 = 9.0;
/// Wanted spacing between labelled ticks (an upper bound on their number;
/// labels are thinned further if they would overlap).
const X_TICK_SPACING: f64 = 90.0;
const Y_TICK_SPACING: f64 = 60.0;

/// Default figure size in pixels.
pub const DEFAULT_SIZE: (u32, u32) = (1000, 700);

/// A chart with one pair of axes: line series, scatter series, reference
/// lines and a legend, written as SVG and PNG by [`Chart::save`].
///
/// # Points that cannot be shown
/// A point with a non-finite coordinate (NaN, ±∞), or with a coordinate
/// `<= 0` on a log axis, is *skipped*: it is not drawn, does not count
/// towards automatic ranges, and breaks its series' line (the points either
/// side are not joined), as matplotlib does with masked values. The number
/// of skipped points is reported in [`SavedChart::skipped_points`]. Points
/// outside an explicit range are not skipped but clipped: lines are cut at
/// the frame and markers outside are not drawn.
///
/// # Ranges
/// Without [`x_range`](Chart::x_range) / [`y_range`](Chart::y_range), an
/// axis spans its data (and reference lines) plus 5 % of the span on each
/// side, measured in decades on a log axis.
///
/// ```no_run
/// use microscatter::plot::{Chart, Scale, Series};
/// let x: Vec<f64> = (1..=100).map(|i| i as f64).collect();
/// let err: Vec<f64> = x.iter().map(|n| 1e-3 / (n * n)).collect();
/// Chart::new("Convergence of the Mie series")
///     .x_label("number of terms")
///     .y_label("relative error")
///     .x_scale(Scale::Log10)
///     .y_scale(Scale::Log10)
///     .series(Series::from_xy("Q_ext", &x, &err))
///     .hline(1e-7, "1e-7 target")
///     .save("plots", "convergence")?;
/// # Ok::<(), microscatter::plot::PlotError>(())
/// ```
#[derive(Clone, Debug)]
pub struct Chart {
    title: String,
    x: Axis,
    y: Axis,
    series: Vec<Series>,
    references: Vec<ReferenceLine>,
    legend: LegendPosition,
    size: (u32, u32),
    exponents: ExponentStyle,
}

impl Chart {
    /// An empty chart titled `title` (empty for none), 1000 x 700 pixels,
    /// linear axes with automatic ranges, automatic legend placement.
    pub fn new(title: impl Into<String>) -> Self {
        Chart {
            title: title.into(),
            x: Axis::default(),
            y: Axis::default(),
            series: Vec::new(),
            references: Vec::new(),
            legend: LegendPosition::Auto,
            size: DEFAULT_SIZE,
            exponents: ExponentStyle::Superscript,
        }
    }

    /// Sets the x-axis label (with its units, e.g. "scattering angle (deg)").
    pub fn x_label(mut self, label: impl Into<String>) -> Self {
        self.x.label = label.into();
        self
    }

    /// Sets the y-axis label.
    pub fn y_label(mut self, label: impl Into<String>) -> Self {
        self.y.label = label.into();
        self
    }

    /// Sets the x-axis scale.
    pub fn x_scale(mut self, scale: Scale) -> Self {
        self.x.scale = scale;
        self
    }

    /// Sets the y-axis scale.
    pub fn y_scale(mut self, scale: Scale) -> Self {
        self.y.scale = scale;
        self
    }

    /// Fixes the x range to `[min, max]` in data units (`0 < min` on a log
    /// axis; checked when rendering).
    pub fn x_range(mut self, min: f64, max: f64) -> Self {
        self.x.range = Some((min, max));
        self
    }

    /// Fixes the y range to `[min, max]` in data units.
    pub fn y_range(mut self, min: f64, max: f64) -> Self {
        self.y.range = Some((min, max));
        self
    }

    /// Puts labelled x ticks at the multiples of `step` (linear axes only;
    /// ignored on a log axis). By default a step of 1, 2, 2.5 or 5 times a
    /// power of ten is chosen to fit the labels; use this for e.g. 30° steps.
    pub fn x_tick_step(mut self, step: f64) -> Self {
        self.x.tick_step = Some(step);
        self
    }

    /// Puts labelled y ticks at the multiples of `step` (linear axes only).
    pub fn y_tick_step(mut self, step: f64) -> Self {
        self.y.tick_step = Some(step);
        self
    }

    /// Adds a series. Series without an explicit colour get the palette
    /// colour of their position among all series.
    pub fn series(mut self, series: Series) -> Self {
        self.series.push(series);
        self
    }

    /// Adds several series.
    pub fn extend_series(mut self, series: impl IntoIterator<Item = Series>) -> Self {
        self.series.extend(series);
        self
    }

    /// Adds a horizontal reference line `y = value` labelled `label`.
    pub fn hline(self, value: f64, label: impl Into<String>) -> Self {
        self.reference(ReferenceLine::horizontal(value, label))
    }

    /// Adds a vertical reference line `x = value` labelled `label`.
    pub fn vline(self, value: f64, label: impl Into<String>) -> Self {
        self.reference(ReferenceLine::vertical(value, label))
    }

    /// Adds a reference line.
    pub fn reference(mut self, line: ReferenceLine) -> Self {
        self.references.push(line);
        self
    }

    /// Sets where the legend goes (default [`LegendPosition::Auto`]).
    pub fn legend(mut self, position: LegendPosition) -> Self {
        self.legend = position;
        self
    }

    /// Sets the output size in pixels (default 1000 x 700). Ignored when the
    /// chart is a panel of a [`Figure`](super::Figure).
    pub fn size(mut self, width: u32, height: u32) -> Self {
        self.size = (width, height);
        self
    }

    /// Sets how powers of ten are written in tick labels (default
    /// [`ExponentStyle::Superscript`]).
    pub fn exponent_style(mut self, style: ExponentStyle) -> Self {
        self.exponents = style;
        self
    }

    /// The series added so far.
    pub fn series_list(&self) -> &[Series] {
        &self.series
    }

    /// Writes `<dir>/<stem>.svg` and `<dir>/<stem>.png`, creating `dir` if
    /// needed. `stem` must be a plain file name without extension.
    pub fn save(&self, dir: impl AsRef<Path>, stem: &str) -> Result<SavedChart, PlotError> {
        output::save(self, dir.as_ref(), stem)
    }

    /// The chart as an SVG document.
    pub fn to_svg(&self) -> Result<String, PlotError> {
        output::render_svg(self).map(|(svg, _)| svg)
    }

    /// The chart as a PNG file in memory.
    pub fn to_png(&self) -> Result<Vec<u8>, PlotError> {
        output::render_png(self).map(|(png, _)| png)
    }
}

impl Render for Chart {
    fn size(&self) -> (u32, u32) {
        self.size
    }

    fn render<DB: DrawingBackend>(&self, canvas: &Canvas<DB>) -> Result<RenderReport, PlotError> {
        register_fonts()?;
        let prepared = self.prepare()?;
        let xs = prepared.values(|p| p.0, Orientation::Vertical);
        let ys = prepared.values(|p| p.1, Orientation::Horizontal);
        let x_range = self.x.resolve("x", xs)?;
        let y_range = self.y.resolve("y", ys)?;
        for (name, axis, (lo, hi)) in [("x", &self.x, x_range), ("y", &self.y, y_range)] {
            if let (Scale::Linear, Some(step)) = (axis.scale, axis.tick_step) {
                if !(step.is_finite() && step > 0.0 && (hi - lo) / step <= 1000.0) {
                    return Err(PlotError::InvalidChart(format!(
                        "{name}-axis tick step {step} must be positive and give at most 1000 ticks"
                    )));
                }
            }
        }
        let entries = self.legend_entries(&prepared);
        let legend_wh = legend_size(&entries);
        let show_legend = self.legend != LegendPosition::Hidden && !entries.is_empty();

        let mut outside = show_legend && self.legend == LegendPosition::OutsideRight;
        let reserve = |outside: bool| if outside { legend_wh.0 + 14.0 } else { 0.0 };
        let mut layout = self.layout(canvas, x_range, y_range, reserve(outside));
        let mut geometry = Geometry::new(&prepared, &layout);
        let mut legend_rect = None;
        if show_legend && !outside {
            legend_rect = match self.legend {
                LegendPosition::Auto => {
                    let free = free_corner(&geometry, &layout.plot, legend_wh);
                    if free.is_none() {
                        outside = true;
                        layout = self.layout(canvas, x_range, y_range, reserve(true));
                        geometry = Geometry::new(&prepared, &layout);
                    }
                    free
                }
                position => corner_rect(position, &layout.plot, legend_wh),
            };
        }
        if show_legend && outside {
            let x0 = layout.plot.x1 + 14.0;
            legend_rect = Some(Rect {
                x0,
                y0: layout.plot.y0,
                x1: x0 + legend_wh.0,
                y1: layout.plot.y0 + legend_wh.1,
            });
        }

        self.draw_grid(canvas, &layout)?;
        self.draw_references(canvas, &prepared, &layout)?;
        for (s, (runs, markers)) in prepared
            .series
            .iter()
            .zip(geometry.lines.iter().zip(&geometry.markers))
        {
            for run in runs {
                canvas.polyline(run, s.colour, s.line_width, s.line)?;
            }
            if let Some(m) = s.marker {
                for &p in markers {
                    canvas.marker(m, p, s.marker_size, s.colour)?;
                }
            }
        }
        canvas.stroke_rect(layout.plot, 1.0, FRAME)?;
        self.draw_axes(canvas, &layout)?;
        for label in &geometry.reference_labels {
            canvas.fill_rect(label.rect.inflate(2.0), WHITE)?;
            canvas.text(
                &label.text,
                (label.rect.x0, label.rect.y0),
                NOTE_TEXT,
                REFERENCE,
                HAlign::Left,
                VAlign::Top,
                false,
            )?;
        }
        for label in &geometry.point_labels {
            canvas.text(
                &label.text,
                (label.rect.x0, label.rect.y0),
                NOTE_TEXT,
                TEXT,
                HAlign::Left,
                VAlign::Top,
                false,
            )?;
        }
        if let Some(rect) = legend_rect {
            draw_legend(canvas, &entries, rect)?;
        }
        Ok(RenderReport {
            skipped_points: prepared.skipped,
        })
    }
}

/// A series converted to scaled coordinates, with its resolved style.
struct PreparedSeries {
    colour: RGBColor,
    line: LineStyle,
    line_width: f64,
    marker: Option<Marker>,
    marker_size: f64,
    /// Maximal runs of consecutive showable points.
    runs: Vec<Vec<(f64, f64)>>,
    /// Showable points with their labels.
    points: Vec<((f64, f64), Option<String>)>,
}

struct PreparedReference {
    orientation: Orientation,
    t: f64,
    label: String,
}

struct Prepared {
    series: Vec<PreparedSeries>,
    references: Vec<PreparedReference>,
    skipped: usize,
}

impl Prepared {
    /// Scaled values on one axis: series points and the reference lines of
    /// `orientation` (vertical lines for x, horizontal for y).
    fn values(&self, pick: fn((f64, f64)) -> f64, orientation: Orientation) -> Vec<f64> {
        let points = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().map(move |(p, _)| pick(*p)));
        let refs = self
            .references
            .iter()
            .filter(|r| r.orientation == orientation)
            .map(|r| r.t);
        points.chain(refs).collect()
    }
}

/// The plot rectangle and the ticks, in logical pixels.
struct Layout {
    plot: Rect,
    x: (f64, f64),
    y: (f64, f64),
    x_ticks: Ticks,
    y_ticks: Ticks,
}

impl Layout {
    fn px_x(&self, t: f64) -> f64 {
        self.plot.x0 + (t - self.x.0) / (self.x.1 - self.x.0) * self.plot.width()
    }

    fn px_y(&self, t: f64) -> f64 {
        self.plot.y1 - (t - self.y.0) / (self.y.1 - self.y.0) * self.plot.height()
    }

    fn px(&self, t: (f64, f64)) -> (f64, f64) {
        (self.px_x(t.0), self.px_y(t.1))
    }
}

/// A point label and the box it occupies.
struct PlacedLabel {
    text: String,
    rect: Rect,
}

/// Everything the data occupies on the canvas, in logical pixels.
struct Geometry {
    /// Per series: clipped line runs.
    lines: Vec<Vec<Vec<(f64, f64)>>>,
    /// Per series: marker centres inside the plot.
    markers: Vec<Vec<(f64, f64)>>,
    point_labels: Vec<PlacedLabel>,
    reference_labels: Vec<PlacedLabel>,
}

impl Geometry {
    fn new(prepared: &Prepared, layout: &Layout) -> Self {
        let plot = layout.plot;
        let lines = prepared
            .series
            .iter()
            .map(|s| {
                if s.line == LineStyle::None {
                    return Vec::new();
                }
                s.runs
                    .iter()
                    .flat_map(|run| {
                        let px: Vec<(f64, f64)> = run.iter().map(|&t| layout.px(t)).collect();
                        clip_polyline(&px, &plot)
                    })
                    .collect()
            })
            .collect();
        let markers: Vec<Vec<(f64, f64)>> = prepared
            .series
            .iter()
            .map(|s| {
                s.points
                    .iter()
                    .map(|(t, _)| layout.px(*t))
                    .filter(|p| plot.contains(*p, 0.5))
                    .collect()
            })
            .collect();
        let mut geometry = Geometry {
            lines,
            markers,
            point_labels: Vec::new(),
            reference_labels: Vec::new(),
        };
        let samples = geometry.samples();
        geometry.reference_labels = place_reference_labels(prepared, layout, &samples);
        geometry.point_labels = place_point_labels(prepared, layout, &geometry.reference_labels);
        geometry
    }

    /// Pixel samples along everything drawn, for legend placement.
    fn samples(&self) -> Vec<(f64, f64)> {
        const STEP: f64 = 5.0;
        let mut out = Vec::new();
        for runs in &self.lines {
            for run in runs {
                for w in run.windows(2) {
                    let (a, b) = (w[0], w[1]);
                    let n = ((b.0 - a.0).hypot(b.1 - a.1) / STEP).ceil().max(1.0) as usize;
                    for i in 0..=n {
                        let f = i as f64 / n as f64;
                        out.push((a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1)));
                    }
                }
            }
        }
        out.extend(self.markers.iter().flatten().copied());
        out
    }
}

/// The first inside corner whose legend box covers nothing drawn.
fn free_corner(geometry: &Geometry, plot: &Rect, size: (f64, f64)) -> Option<Rect> {
    if size.0 > 0.6 * plot.width() || size.1 > 0.8 * plot.height() {
        return None;
    }
    let samples = geometry.samples();
    [
        LegendPosition::UpperRight,
        LegendPosition::UpperLeft,
        LegendPosition::LowerRight,
        LegendPosition::LowerLeft,
    ]
    .into_iter()
    .filter_map(|p| corner_rect(p, plot, size))
    .find(|rect| {
        let zone = rect.inflate(4.0);
        !samples.iter().any(|&p| zone.contains(p, 0.0))
            && !geometry
                .point_labels
                .iter()
                .any(|l| l.rect.intersects(&zone))
            && !geometry
                .reference_labels
                .iter()
                .any(|l| l.rect.intersects(&zone))
    })
}

/// Places each reference line's label beside its line, at the first of
/// four positions (right end above, left end above, right end below, left
/// end below; for vertical lines: top right, top left, bottom right, bottom
/// left) that stays inside the plot and covers no data or earlier label.
fn place_reference_labels(
    prepared: &Prepared,
    layout: &Layout,
    samples: &[(f64, f64)],
) -> Vec<PlacedLabel> {
    let plot = layout.plot;
    let inner = plot.inflate(-3.0);
    let mut placed: Vec<PlacedLabel> = Vec::new();
    for r in prepared.references.iter().filter(|r| !r.label.is_empty()) {
        let w = text_width(&r.label, NOTE_TEXT);
        let h = NOTE_TEXT * LINE_HEIGHT;
        let corners = match r.orientation {
            Orientation::Horizontal => {
                let y = layout.px_y(r.t);
                let (left, right) = (plot.x0 + 8.0, plot.x1 - 8.0 - w);
                let (above, below) = (y - 4.0 - h, y + 5.0);
                [(right, above), (left, above), (right, below), (left, below)]
            }
            Orientation::Vertical => {
                let x = layout.px_x(r.t);
                let (top, bottom) = (plot.y0 + 6.0, plot.y1 - 6.0 - h);
                let (left, right) = (x - 6.0 - w, x + 6.0);
                [(right, top), (left, top), (right, bottom), (left, bottom)]
            }
        };
        let boxes = corners.map(|(x0, y0)| Rect {
            x0,
            y0,
            x1: x0 + w,
            y1: y0 + h,
        });
        let inside =
            |b: &Rect| inner.contains((b.x0, b.y0), 0.0) && inner.contains((b.x1, b.y1), 0.0);
        let free = |b: &Rect| {
            let zone = b.inflate(2.0);
            !samples.iter().any(|&p| zone.contains(p, 0.0))
                && !placed.iter().any(|l| l.rect.intersects(&zone))
        };
        let rect = boxes
            .iter()
            .find(|b| inside(b) && free(b))
            .or_else(|| boxes.iter().find(|b| inside(b)))
            .copied()
            .unwrap_or(boxes[0]);
        placed.push(PlacedLabel {
            text: r.label.clone(),
            rect,
        });
    }
    placed
}

/// Places each point label beside its marker: the first of eight positions
/// around the point that stays inside the plot and overlaps neither an
/// earlier label nor another marker (or, failing that, the first inside).
fn place_point_labels(
    prepared: &Prepared,
    layout: &Layout,
    reference_labels: &[PlacedLabel],
) -> Vec<PlacedLabel> {
    let plot = layout.plot;
    let mut obstacles: Vec<Rect> = reference_labels.iter().map(|l| l.rect).collect();
    for s in &prepared.series {
        let r = s.marker_size / 2.0 + 1.0;
        for (t, _) in &s.points {
            let (x, y) = layout.px(*t);
            obstacles.push(Rect {
                x0: x - r,
                y0: y - r,
                x1: x + r,
                y1: y + r,
            });
        }
    }
    let mut placed: Vec<PlacedLabel> = Vec::new();
    for s in &prepared.series {
        for (t, label) in &s.points {
            let Some(text) = label.as_ref().filter(|l| !l.is_empty()) else {
                continue;
            };
            let (x, y) = layout.px(*t);
            if !plot.contains((x, y), 0.5) {
                continue;
            }
            let w = text_width(text, NOTE_TEXT);
            // Box from the top of capitals to the bottom of descenders;
            // side positions centre the capitals on the point.
            let h = NOTE_TEXT * LINE_HEIGHT;
            let centred = y - NOTE_TEXT * CAP_HEIGHT / 2.0;
            let g = s.marker_size / 2.0 + 4.0;
            let d = g * 0.75;
            let candidates = [
                (x + g, centred),
                (x - g - w, centred),
                (x - w / 2.0, y - g - h),
                (x - w / 2.0, y + g),
                (x + d, y - d - h),
                (x + d, y + d),
                (x - d - w, y - d - h),
                (x - d - w, y + d),
            ];
            let boxes: Vec<Rect> = candidates
                .iter()
                .map(|&(x0, y0)| Rect {
                    x0,
                    y0,
                    x1: x0 + w,
                    y1: y0 + h,
                })
                .collect();
            let own = Rect {
                x0: x - g,
                y0: y - g,
                x1: x + g,
                y1: y + g,
            };
            let inside = |b: &Rect| {
                plot.inflate(-2.0).contains((b.x0, b.y0), 0.0)
                    && plot.inflate(-2.0).contains((b.x1, b.y1), 0.0)
            };
            let free = |b: &Rect| {
                !placed.iter().any(|p| p.rect.inflate(2.0).intersects(b))
                    && !obstacles
                        .iter()
                        .filter(|o| !own.contains(((o.x0 + o.x1) / 2.0, (o.y0 + o.y1) / 2.0), 0.0))
                        .any(|o| o.intersects(b))
            };
            let rect = boxes
                .iter()
                .find(|b| inside(b) && free(b))
                .or_else(|| boxes.iter().find(|b| inside(b)))
                .copied()
                .unwrap_or(boxes[0]);
            placed.push(PlacedLabel {
                text: text.clone(),
                rect,
            });
        }
    }
    placed
}

impl Chart {
    /// Converts series and reference lines to scaled coordinates.
    fn prepare(&self) -> Result<Prepared, PlotError> {
        let mut skipped = 0;
        let series = self
            .series
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let mut runs = Vec::new();
                let mut run = Vec::new();
                let mut points = Vec::new();
                for (k, &(x, y)) in s.points.iter().enumerate() {
                    match (self.x.scale.forward(x), self.y.scale.forward(y)) {
                        (Some(tx), Some(ty)) => {
                            run.push((tx, ty));
                            points.push(((tx, ty), s.labels.get(k).cloned()));
                        }
                        _ => {
                            skipped += 1;
                            if !run.is_empty() {
                                runs.push(std::mem::take(&mut run));
                            }
                        }
                    }
                }
                if !run.is_empty() {
                    runs.push(run);
                }
                PreparedSeries {
                    colour: s.colour.unwrap_or_else(|| series_colour(i)),
                    line: s.line,
                    line_width: s.line_width,
                    marker: match s.marker {
                        MarkerChoice::Off => None,
                        MarkerChoice::Auto => Some(Marker::for_index(i)),
                        MarkerChoice::Shape(m) => Some(m),
                    },
                    marker_size: s.marker_size,
                    runs,
                    points,
                }
            })
            .collect();
        let references = self
            .references
            .iter()
            .map(|r| {
                let (scale, axis) = match r.orientation {
                    Orientation::Horizontal => (self.y.scale, "y"),
                    Orientation::Vertical => (self.x.scale, "x"),
                };
                scale
                    .forward(r.value)
                    .map(|t| PreparedReference {
                        orientation: r.orientation,
                        t,
                        label: r.label.clone(),
                    })
                    .ok_or_else(|| {
                        PlotError::InvalidChart(format!(
                            "reference line {axis} = {} (\"{}\") cannot be shown on a {scale:?} {axis}-axis",
                            r.value, r.label
                        ))
                    })
            })
            .collect::<Result<_, _>>()?;
        Ok(Prepared {
            series,
            references,
            skipped,
        })
    }

    fn legend_entries(&self, prepared: &Prepared) -> Vec<LegendEntry> {
        self.series
            .iter()
            .zip(&prepared.series)
            .filter(|(s, _)| !s.name.is_empty())
            .map(|(s, p)| LegendEntry {
                name: s.name.clone(),
                colour: p.colour,
                line: p.line,
                line_width: p.line_width,
                marker: p.marker,
                marker_size: p.marker_size,
            })
            .collect()
    }

    /// Lays out the plot rectangle and chooses ticks whose labels fit,
    /// leaving `reserve_right` pixels on the right for an outside legend.
    fn layout<DB: DrawingBackend>(
        &self,
        canvas: &Canvas<DB>,
        x: (f64, f64),
        y: (f64, f64),
        reserve_right: f64,
    ) -> Layout {
        let (w, h) = (canvas.width(), canvas.height());
        let top = if self.title.is_empty() {
            MARGIN + TICK_TEXT * CAP_HEIGHT / 2.0
        } else {
            MARGIN + TITLE_TEXT * LINE_HEIGHT + 10.0
        };
        let x_label_h = if self.x.label.is_empty() {
            0.0
        } else {
            LABEL_GAP + AXIS_LABEL_TEXT * LINE_HEIGHT
        };
        let bottom = (h - MARGIN - x_label_h - TICK_TEXT * LINE_HEIGHT - TICK_LEN - TICK_GAP)
            .round()
            .max(top + 10.0);
        let y_ticks = fit_ticks(&self.y, y, bottom - top, false, self.exponents);
        let y_tick_w = y_ticks
            .major
            .iter()
            .map(|t| text_width(&t.label, TICK_TEXT))
            .fold(0.0, f64::max);
        let y_label_w = if self.y.label.is_empty() {
            0.0
        } else {
            AXIS_LABEL_TEXT * LINE_HEIGHT + LABEL_GAP
        };
        let left = (MARGIN + y_label_w + y_tick_w + TICK_GAP + TICK_LEN).round();
        let mut right = (w - MARGIN - reserve_right).round().max(left + 10.0);
        let mut x_ticks = fit_ticks(&self.x, x, right - left, true, self.exponents);
        // Keep the last x tick label inside the canvas.
        if let Some(last) = x_ticks.major.last() {
            let px = left + (last.t - x.0) / (x.1 - x.0) * (right - left);
            let overflow = px + text_width(&last.label, TICK_TEXT) / 2.0 - (w - 4.0);
            if overflow > 0.0 {
                right = (right - overflow).round().max(left + 10.0);
                x_ticks = fit_ticks(&self.x, x, right - left, true, self.exponents);
            }
        }
        Layout {
            plot: Rect {
                x0: left,
                y0: top.round(),
                x1: right,
                y1: bottom,
            },
            x,
            y,
            x_ticks,
            y_ticks,
        }
    }

    fn draw_grid<DB: DrawingBackend>(
        &self,
        canvas: &Canvas<DB>,
        l: &Layout,
    ) -> Result<(), PlotError> {
        let p = l.plot;
        let interior_x = |x: f64| x > p.x0 + 0.5 && x < p.x1 - 0.5;
        let interior_y = |y: f64| y > p.y0 + 0.5 && y < p.y1 - 0.5;
        if self.x.scale == Scale::Log10 {
            for &t in &l.x_ticks.minor {
                let x = l.px_x(t);
                if interior_x(x) {
                    canvas.vline(x, p.y0, p.y1, 1.0, GRID_MINOR, None)?;
                }
            }
        }
        if self.y.scale == Scale::Log10 {
            for &t in &l.y_ticks.minor {
                let y = l.px_y(t);
                if interior_y(y) {
                    canvas.hline(p.x0, p.x1, y, 1.0, GRID_MINOR, None)?;
                }
            }
        }
        for tick in &l.x_ticks.major {
            let x = l.px_x(tick.t);
            if interior_x(x) {
                canvas.vline(x, p.y0, p.y1, 1.0, GRID_MAJOR, None)?;
            }
        }
        for tick in &l.y_ticks.major {
            let y = l.px_y(tick.t);
            if interior_y(y) {
                canvas.hline(p.x0, p.x1, y, 1.0, GRID_MAJOR, None)?;
            }
        }
        Ok(())
    }

    fn draw_references<DB: DrawingBackend>(
        &self,
        canvas: &Canvas<DB>,
        prepared: &Prepared,
        l: &Layout,
    ) -> Result<(), PlotError> {
        let p = l.plot;
        let dash = Some((7.0, 4.0));
        for r in &prepared.references {
            match r.orientation {
                Orientation::Horizontal => {
                    let y = l.px_y(r.t);
                    if y >= p.y0 && y <= p.y1 {
                        canvas.hline(p.x0, p.x1, y, 1.5, REFERENCE, dash)?;
                    }
                }
                Orientation::Vertical => {
                    let x = l.px_x(r.t);
                    if x >= p.x0 && x <= p.x1 {
                        canvas.vline(x, p.y0, p.y1, 1.5, REFERENCE, dash)?;
                    }
                }
            }
        }
        Ok(())
    }

    fn draw_axes<DB: DrawingBackend>(
        &self,
        canvas: &Canvas<DB>,
        l: &Layout,
    ) -> Result<(), PlotError> {
        let p = l.plot;
        let on_x = |x: f64| x >= p.x0 - 0.5 && x <= p.x1 + 0.5;
        let on_y = |y: f64| y >= p.y0 - 0.5 && y <= p.y1 + 0.5;
        for &t in &l.x_ticks.minor {
            let x = l.px_x(t);
            if on_x(x) {
                canvas.vline(x, p.y1, p.y1 + MINOR_TICK_LEN, 1.0, FRAME, None)?;
            }
        }
        for &t in &l.y_ticks.minor {
            let y = l.px_y(t);
            if on_y(y) {
                canvas.hline(p.x0 - MINOR_TICK_LEN, p.x0, y, 1.0, FRAME, None)?;
            }
        }
        let label_top = p.y1 + TICK_LEN + TICK_GAP;
        for tick in &l.x_ticks.major {
            let x = l.px_x(tick.t);
            if on_x(x) {
                canvas.vline(x, p.y1, p.y1 + TICK_LEN, 1.0, FRAME, None)?;
                canvas.text(
                    &tick.label,
                    (x, label_top),
                    TICK_TEXT,
                    TEXT,
                    HAlign::Centre,
                    VAlign::Top,
                    false,
                )?;
            }
        }
        let label_right = p.x0 - TICK_LEN - TICK_GAP;
        for tick in &l.y_ticks.major {
            let y = l.px_y(tick.t);
            if on_y(y) {
                canvas.hline(p.x0 - TICK_LEN, p.x0, y, 1.0, FRAME, None)?;
                canvas.text(
                    &tick.label,
                    (label_right, y),
                    TICK_TEXT,
                    TEXT,
                    HAlign::Right,
                    VAlign::Middle,
                    false,
                )?;
            }
        }
        let (w, h) = (canvas.width(), canvas.height());
        canvas.text(
            &self.x.label,
            (
                (p.x0 + p.x1) / 2.0,
                h - MARGIN - AXIS_LABEL_TEXT * LINE_HEIGHT,
            ),
            AXIS_LABEL_TEXT,
            TEXT,
            HAlign::Centre,
            VAlign::Top,
            false,
        )?;
        canvas.text(
            &self.y.label,
            (MARGIN, (p.y0 + p.y1) / 2.0),
            AXIS_LABEL_TEXT,
            TEXT,
            HAlign::Centre,
            VAlign::Top,
            true,
        )?;
        if !self.title.is_empty() {
            // Centred over the plot, but kept inside the canvas.
            let tw = text_width(&self.title, TITLE_TEXT);
            let cx = ((p.x0 + p.x1) / 2.0)
                .min(w - MARGIN - tw / 2.0)
                .max(MARGIN + tw / 2.0);
            canvas.text(
                &self.title,
                (cx, MARGIN),
                TITLE_TEXT,
                TEXT,
                HAlign::Centre,
                VAlign::Top,
                false,
            )?;
        }
        Ok(())
    }
}

/// Ticks for an axis of `len` pixels: as many labelled ticks as the
/// spacing target allows, thinned until their labels do not overlap.
fn fit_ticks(
    axis: &Axis,
    (lo, hi): (f64, f64),
    len: f64,
    horizontal: bool,
    style: ExponentStyle,
) -> Ticks {
    let scale = axis.scale;
    let spacing = if horizontal {
        X_TICK_SPACING
    } else {
        Y_TICK_SPACING
    };
    let px_per_unit = len / (hi - lo);
    if let (Scale::Linear, Some(step)) = (scale, axis.tick_step) {
        return linear_ticks_with_step(lo, hi, step, px_per_unit, style);
    }
    let mut n = ((len / spacing).floor() as usize).clamp(2, 12);
    loop {
        let t = ticks(scale, lo, hi, n, px_per_unit, style);
        let fits = t.major.windows(2).all(|w| {
            let gap = (w[1].t - w[0].t).abs() * px_per_unit;
            if horizontal {
                let need =
                    (text_width(&w[0].label, TICK_TEXT) + text_width(&w[1].label, TICK_TEXT)) / 2.0
                        + 0.8 * TICK_TEXT;
                gap >= need
            } else {
                gap >= TICK_TEXT * (CAP_HEIGHT + 0.6)
            }
        });
        if fits || n <= 2 {
            return t;
        }
        n -= 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Unshowable points break the line into separate runs and are counted.
    #[test]
    fn skipped_points_break_the_line() {
        let chart = Chart::new("").y_scale(Scale::Log10).series(Series::line(
            "s",
            [
                (0.0, 1.0),
                (1.0, 2.0),
                (2.0, 0.0),
                (3.0, 4.0),
                (4.0, f64::NAN),
                (5.0, 6.0),
            ],
        ));
        let prepared = chart.prepare().unwrap();
        assert_eq!(prepared.skipped, 2);
        let runs: Vec<usize> = prepared.series[0].runs.iter().map(Vec::len).collect();
        assert_eq!(runs, [2, 1, 1]);
        assert_eq!(prepared.series[0].points.len(), 4);
    }
}
