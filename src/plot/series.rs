//! A named data series and how it is drawn.

use super::palette::RGBColor;

/// How the line joining a series' points is stroked.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LineStyle {
    /// No line: points only.
    None,
    /// A continuous line.
    #[default]
    Solid,
    /// Dashes of 3.5 and gaps of 2 line widths.
    Dashed,
    /// Dots one line width long, 1.5 line widths apart.
    Dotted,
}

/// The shape drawn at each point of a series.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    /// Filled disc.
    Circle,
    /// Filled square.
    Square,
    /// Filled upward triangle.
    Triangle,
    /// Filled diamond.
    Diamond,
    /// Filled downward triangle.
    InvertedTriangle,
    /// Diagonal cross (stroked).
    Cross,
    /// Upright cross (stroked).
    Plus,
}

impl Marker {
    /// The shape given to the `index`-th series when none is chosen, so that
    /// series differ in shape as well as colour.
    pub fn for_index(index: usize) -> Marker {
        const ORDER: [Marker; 7] = [
            Marker::Circle,
            Marker::Square,
            Marker::Triangle,
            Marker::Diamond,
            Marker::InvertedTriangle,
            Marker::Cross,
            Marker::Plus,
        ];
        ORDER[index % ORDER.len()]
    }
}

/// Which marker, if any, a series draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum MarkerChoice {
    Off,
    /// The shape [`Marker::for_index`] assigns to the series' position.
    Auto,
    Shape(Marker),
}

/// One named series of `(x, y)` points in data units.
///
/// Points are drawn in the order given. Points that cannot be shown (a
/// non-finite coordinate, or a non-positive one on a log axis) are skipped
/// and break the line; see [`Chart`](super::Chart).
///
/// ```
/// use microscatter::plot::{Marker, Series};
/// let s = Series::line("Henyey-Greenstein g=0.8", [(0.0, 2.0), (90.0, 0.05)])
///     .dashed()
///     .marker(Marker::Square);
/// assert_eq!(s.name(), "Henyey-Greenstein g=0.8");
/// ```
#[derive(Clone, Debug)]
pub struct Series {
    pub(crate) name: String,
    pub(crate) points: Vec<(f64, f64)>,
    pub(crate) labels: Vec<String>,
    pub(crate) line: LineStyle,
    pub(crate) marker: MarkerChoice,
    pub(crate) colour: Option<RGBColor>,
    pub(crate) line_width: f64,
    pub(crate) marker_size: f64,
}

impl Series {
    fn new(name: impl Into<String>, points: impl IntoIterator<Item = (f64, f64)>) -> Self {
        Series {
            name: name.into(),
            points: points.into_iter().collect(),
            labels: Vec::new(),
            line: LineStyle::Solid,
            marker: MarkerChoice::Off,
            colour: None,
            line_width: 2.0,
            marker_size: 8.0,
        }
    }

    /// A series drawn as a solid line without markers. An empty `name`
    /// keeps the series out of the legend.
    pub fn line(name: impl Into<String>, points: impl IntoIterator<Item = (f64, f64)>) -> Self {
        Series::new(name, points)
    }

    /// A series drawn as a solid line with a marker at every point.
    pub fn line_points(
        name: impl Into<String>,
        points: impl IntoIterator<Item = (f64, f64)>,
    ) -> Self {
        Series {
            marker: MarkerChoice::Auto,
            marker_size: 7.0,
            ..Series::new(name, points)
        }
    }

    /// A series drawn as markers only (a scatter plot).
    pub fn scatter(name: impl Into<String>, points: impl IntoIterator<Item = (f64, f64)>) -> Self {
        Series {
            line: LineStyle::None,
            marker: MarkerChoice::Auto,
            marker_size: 10.0,
            ..Series::new(name, points)
        }
    }

    /// A series from parallel slices of x and y (the shorter one decides
    /// the length), drawn as a solid line.
    pub fn from_xy(name: impl Into<String>, x: &[f64], y: &[f64]) -> Self {
        Series::new(name, x.iter().copied().zip(y.iter().copied()))
    }

    /// Sets the line style ([`LineStyle::None`] draws markers only).
    pub fn line_style(mut self, style: LineStyle) -> Self {
        self.line = style;
        self
    }

    /// Shorthand for `line_style(LineStyle::Dashed)`.
    pub fn dashed(self) -> Self {
        self.line_style(LineStyle::Dashed)
    }

    /// Shorthand for `line_style(LineStyle::Dotted)`.
    pub fn dotted(self) -> Self {
        self.line_style(LineStyle::Dotted)
    }

    /// Draws `marker` at every point.
    pub fn marker(mut self, marker: Marker) -> Self {
        self.marker = MarkerChoice::Shape(marker);
        self
    }

    /// Draws no markers.
    pub fn no_markers(mut self) -> Self {
        self.marker = MarkerChoice::Off;
        self
    }

    /// Overrides the palette colour.
    pub fn colour(mut self, colour: RGBColor) -> Self {
        self.colour = Some(colour);
        self
    }

    /// Line width in pixels (default 2). Values are clamped to [0.5, 20].
    pub fn line_width(mut self, px: f64) -> Self {
        self.line_width = px.clamp(0.5, 20.0);
        self
    }

    /// Marker size (width of the shape) in pixels. Clamped to [2, 40].
    pub fn marker_size(mut self, px: f64) -> Self {
        self.marker_size = px.clamp(2.0, 40.0);
        self
    }

    /// Text drawn next to each point, in point order (e.g. the method name
    /// of each point of a speed-vs-accuracy scatter). Fewer labels than
    /// points leave the remaining points unlabelled; empty strings are not
    /// drawn. Labels are placed beside their marker, avoiding each other
    /// where possible.
    pub fn point_labels<S: Into<String>>(mut self, labels: impl IntoIterator<Item = S>) -> Self {
        self.labels = labels.into_iter().map(Into::into).collect();
        self
    }

    /// The legend name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The points, in data units.
    pub fn points(&self) -> &[(f64, f64)] {
        &self.points
    }
}
