//! Labelled horizontal and vertical reference lines.

/// The direction of a reference line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Orientation {
    /// `y = value`, across the whole plot.
    Horizontal,
    /// `x = value`, across the whole plot.
    Vertical,
}

/// A thin dashed grey line at a fixed data value, with an optional label,
/// e.g. an accuracy target (`y = 1e-13`, "1e-13 target") or a critical angle.
///
/// Reference values are included in automatic ranges, so the line is always
/// visible. A value that cannot be shown on its axis (non-positive on a log
/// axis, not finite) makes rendering fail with
/// [`PlotError::InvalidChart`](super::PlotError::InvalidChart).
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceLine {
    /// Horizontal (`y = value`) or vertical (`x = value`).
    pub orientation: Orientation,
    /// Position in data units.
    pub value: f64,
    /// Text drawn beside the line; empty for none.
    pub label: String,
}

impl ReferenceLine {
    /// The line `y = value`, labelled at its right end above the line.
    pub fn horizontal(value: f64, label: impl Into<String>) -> Self {
        ReferenceLine {
            orientation: Orientation::Horizontal,
            value,
            label: label.into(),
        }
    }

    /// The line `x = value`, labelled at its top beside the line.
    pub fn vertical(value: f64, label: impl Into<String>) -> Self {
        ReferenceLine {
            orientation: Orientation::Vertical,
            value,
            label: label.into(),
        }
    }
}
