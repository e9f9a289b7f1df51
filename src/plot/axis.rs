//! Axis scales and the resolution of an axis's visible range.
//!
//! All geometry is done in *scaled* coordinates `t`: `t = v` on a linear axis
//! and `t = log10(v)` on a log axis. A straight segment in `t` is what is
//! drawn, so clipping and range padding happen there too.

use super::PlotError;

/// How data values map onto an axis.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Scale {
    /// Values are placed proportionally to `v`.
    #[default]
    Linear,
    /// Values are placed proportionally to `log10(v)`. Only finite `v > 0`
    /// can be shown; other values are skipped (see [`Chart`](super::Chart)).
    Log10,
}

impl Scale {
    /// The scaled coordinate of `v`, or `None` if `v` cannot be shown on
    /// this scale (not finite, or not positive on a log axis).
    pub fn forward(self, v: f64) -> Option<f64> {
        match self {
            Scale::Linear if v.is_finite() => Some(v),
            Scale::Log10 if v.is_finite() && v > 0.0 => Some(v.log10()),
            _ => None,
        }
    }

    /// The data value at scaled coordinate `t` (inverse of [`Scale::forward`]).
    pub fn inverse(self, t: f64) -> f64 {
        match self {
            Scale::Linear => t,
            Scale::Log10 => 10f64.powf(t),
        }
    }
}

/// Fraction of the data span added on each side of an automatic range.
const AUTO_PAD_FRACTION: f64 = 0.05;
/// Least padding of an automatic log range, in decades.
const AUTO_PAD_MIN_DECADES: f64 = 0.05;

/// One axis of a chart: its label, scale and optional explicit range.
#[derive(Clone, Debug, Default)]
pub(crate) struct Axis {
    pub label: String,
    pub scale: Scale,
    /// Explicit range in data units, `(min, max)`.
    pub range: Option<(f64, f64)>,
    /// Explicit distance between labelled ticks (linear axes only).
    pub tick_step: Option<f64>,
}

impl Axis {
    /// The visible range in scaled coordinates.
    ///
    /// An explicit range is validated: both ends finite, `min < max`, and
    /// `min > 0` on a log axis; `name` ("x" or "y") names the axis in the
    /// error. Otherwise the range spans the finite scaled `values` (which the
    /// caller has already filtered through [`Scale::forward`]) padded by 5 %
    /// of their span on each side (at least 0.05 decade on a log axis). A
    /// single value is padded to a unit-size (linear) or one-decade (log)
    /// window; no values give `[0, 1]` or `[1, 10]`.
    pub fn resolve(
        &self,
        name: &str,
        values: impl IntoIterator<Item = f64>,
    ) -> Result<(f64, f64), PlotError> {
        if let Some((lo, hi)) = self.range {
            let invalid = |why: &str| {
                PlotError::InvalidChart(format!("{name}-axis range ({lo}, {hi}) {why}"))
            };
            if !(lo.is_finite() && hi.is_finite()) {
                return Err(invalid("is not finite"));
            }
            if lo >= hi {
                return Err(invalid("must have min < max"));
            }
            return match (self.scale.forward(lo), self.scale.forward(hi)) {
                (Some(a), Some(b)) => Ok((a, b)),
                _ => Err(invalid("must be positive on a log10 axis")),
            };
        }
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for t in values.into_iter().filter(|t| t.is_finite()) {
            lo = lo.min(t);
            hi = hi.max(t);
        }
        if lo > hi {
            return Ok((0.0, 1.0));
        }
        let span = hi - lo;
        let pad = match self.scale {
            Scale::Linear if span > 0.0 => AUTO_PAD_FRACTION * span,
            Scale::Linear => 0.5 * lo.abs().max(1.0),
            Scale::Log10 if span > 0.0 => (AUTO_PAD_FRACTION * span).max(AUTO_PAD_MIN_DECADES),
            Scale::Log10 => 0.5,
        };
        Ok((lo - pad, hi + pad))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_forward_rejects_non_positive_and_non_finite() {
        assert_eq!(Scale::Log10.forward(100.0), Some(2.0));
        assert_eq!(Scale::Log10.forward(0.0), None);
        assert_eq!(Scale::Log10.forward(-1.0), None);
        assert_eq!(Scale::Log10.forward(f64::NAN), None);
        assert_eq!(Scale::Linear.forward(f64::INFINITY), None);
        assert_eq!(Scale::Linear.forward(-3.0), Some(-3.0));
    }

    #[test]
    fn auto_log_range_pads_in_decades() {
        let axis = Axis {
            scale: Scale::Log10,
            ..Axis::default()
        };
        let (lo, hi) = axis.resolve("y", [-12.0, -2.0]).unwrap();
        assert!((lo - -12.5).abs() < 1e-12 && (hi - -1.5).abs() < 1e-12);
    }

    #[test]
    fn explicit_log_range_must_be_positive() {
        let axis = Axis {
            scale: Scale::Log10,
            range: Some((0.0, 1.0)),
            ..Axis::default()
        };
        let err = axis.resolve("x", []).unwrap_err().to_string();
        assert!(err.contains("x-axis") && err.contains("positive"), "{err}");
    }
}
