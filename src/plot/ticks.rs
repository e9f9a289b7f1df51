//! Tick positions and tick labels.
//!
//! Linear axes get "nice" steps of 1, 2, 2.5 or 5 times a power of ten.
//! Log axes get one labelled tick per decade (or every k-th decade when
//! space is short), labelled `10⁻¹²` or `1e-12` ([`ExponentStyle`]), with
//! unlabelled minor ticks at 2..9 times each decade. A log axis spanning
//! less than about a decade falls back to ticks at 1, 2, 5 (or 1..9) times
//! a power of ten, labelled as plain numbers.
//!
//! All positions are in scaled coordinates (see [`Scale`]).

use super::Scale;

/// How powers of ten are written in tick labels.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ExponentStyle {
    /// `10⁻¹²`, `2×10⁻³` (Unicode superscripts, as in print).
    #[default]
    Superscript,
    /// `1e-12`, `2e-3` (as in code and data files).
    ENotation,
}

/// A labelled tick.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Tick {
    /// Position in scaled coordinates.
    pub t: f64,
    pub label: String,
}

/// The ticks of one axis.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Ticks {
    pub major: Vec<Tick>,
    /// Unlabelled minor ticks, in scaled coordinates.
    pub minor: Vec<f64>,
}

/// Relative tolerance used when deciding whether a tick lies in the range.
const EPS: f64 = 1e-9;

/// Ticks for the scaled range `[lo, hi]` with at most about `max_labels`
/// labelled ticks. `px_per_unit` (pixels per scaled unit) decides whether
/// minor ticks would be too dense to draw.
pub(crate) fn ticks(
    scale: Scale,
    lo: f64,
    hi: f64,
    max_labels: usize,
    px_per_unit: f64,
    style: ExponentStyle,
) -> Ticks {
    match scale {
        Scale::Linear => linear_ticks(lo, hi, max_labels, px_per_unit, style),
        Scale::Log10 => log_ticks(lo, hi, max_labels, px_per_unit, style),
    }
}

fn linear_ticks(
    lo: f64,
    hi: f64,
    max_labels: usize,
    px_per_unit: f64,
    style: ExponentStyle,
) -> Ticks {
    // The smallest step of 1, 2, 2.5 or 5 times a power of ten that gives at
    // most `max_labels` ticks in range.
    let count = |step: f64| {
        let slack = EPS * (hi - lo);
        ((hi + slack) / step).floor() - ((lo - slack) / step).ceil() + 1.0
    };
    let max = max_labels.max(2) as f64;
    let mut magnitude = 10f64.powf(((hi - lo) / max).log10().floor() - 1.0);
    let mut step = f64::NAN;
    'search: for _ in 0..4 {
        for m in [1.0, 2.0, 2.5, 5.0] {
            if count(m * magnitude) <= max {
                step = m * magnitude;
                break 'search;
            }
        }
        magnitude *= 10.0;
    }
    if !step.is_finite() {
        step = hi - lo;
    }
    linear_ticks_with_step(lo, hi, step, px_per_unit, style)
}

/// Linear ticks at the multiples of `step` in `[lo, hi]`, with minor ticks
/// at a nice subdivision of it.
pub(crate) fn linear_ticks_with_step(
    lo: f64,
    hi: f64,
    step: f64,
    px_per_unit: f64,
    style: ExponentStyle,
) -> Ticks {
    let slack = EPS * (hi - lo);
    let k0 = ((lo - slack) / step).ceil() as i64;
    let k1 = ((hi + slack) / step).floor() as i64;
    let max_abs = lo.abs().max(hi.abs());
    let formatter = LinearFormatter::new(step, max_abs, style);
    let major = (k0..=k1)
        .map(|k| {
            let t = k as f64 * step;
            Tick {
                t,
                label: formatter.format(t),
            }
        })
        .collect();
    let divisions = minor_divisions(step);
    let minor_step = step / divisions as f64;
    let minor = if minor_step * px_per_unit >= 4.0 {
        let m0 = ((lo - slack) / minor_step).ceil() as i64;
        let m1 = ((hi + slack) / minor_step).floor() as i64;
        (m0..=m1)
            .filter(|m| m.rem_euclid(divisions) != 0)
            .map(|m| m as f64 * minor_step)
            .collect()
    } else {
        Vec::new()
    };
    Ticks { major, minor }
}

/// Into how many intervals minor ticks divide `step`: the first of 5, 4, 3,
/// 2 that makes the minor step 1, 1.5, 2, 2.5 or 5 times a power of ten
/// (5 for a step of 1 or 5, 4 for 2, 3 for 30 or 45).
fn minor_divisions(step: f64) -> i64 {
    let nice = |v: f64| {
        let m = v / 10f64.powf(v.log10().floor());
        [1.0, 1.5, 2.0, 2.5, 5.0, 10.0]
            .iter()
            .any(|n| (m - n).abs() < 1e-6)
    };
    [5, 4, 3, 2]
        .into_iter()
        .find(|&d| nice(step / d as f64))
        .unwrap_or(5)
}

fn log_ticks(
    lo: f64,
    hi: f64,
    max_labels: usize,
    px_per_decade: f64,
    style: ExponentStyle,
) -> Ticks {
    let d0 = (lo - EPS).ceil() as i64;
    let d1 = (hi + EPS).floor() as i64;
    let decades = d1 - d0 + 1;
    if decades >= 2 {
        let count = |k: i64| (d0..=d1).filter(|d| d.rem_euclid(k) == 0).count();
        let stride = [1, 2, 3, 4, 5, 10, 20, 50, 100]
            .into_iter()
            .find(|&k| count(k) <= max_labels.max(2))
            .unwrap_or(100);
        let major: Vec<Tick> = (d0..=d1)
            .filter(|d| d.rem_euclid(stride) == 0)
            .map(|d| Tick {
                t: d as f64,
                label: format_decade(d, style),
            })
            .collect();
        let minor = if stride == 1 && px_per_decade >= 30.0 {
            let mut minor = Vec::new();
            for d in (lo.floor() as i64)..=(hi.ceil() as i64) {
                for m in 2..=9 {
                    let t = d as f64 + f64::from(m).log10();
                    if t >= lo && t <= hi {
                        minor.push(t);
                    }
                }
            }
            minor
        } else {
            (d0..=d1)
                .filter(|d| d.rem_euclid(stride) != 0)
                .map(|d| d as f64)
                .collect()
        };
        return Ticks { major, minor };
    }
    // Less than two decade ticks in range: ticks at mantissa * 10^d.
    let mantissa_ticks = |set: &[u32]| -> Vec<f64> {
        let mut out = Vec::new();
        for d in (lo.floor() as i64)..=(hi.ceil() as i64) {
            for &m in set {
                let t = d as f64 + f64::from(m).log10();
                if t >= lo - EPS && t <= hi + EPS {
                    out.push(t);
                }
            }
        }
        out
    };
    let label = |t: f64| format_number(Scale::Log10.inverse(t), style);
    for set in [&[1, 2, 5][..], &[1, 2, 3, 4, 5, 6, 7, 8, 9][..]] {
        let ts = mantissa_ticks(set);
        if ts.len() >= 3 && ts.len() <= max_labels.max(3) {
            let minor = mantissa_ticks(&[1, 2, 3, 4, 5, 6, 7, 8, 9])
                .into_iter()
                .filter(|t| !ts.iter().any(|u| (u - t).abs() < EPS))
                .collect();
            let major = ts
                .into_iter()
                .map(|t| Tick { t, label: label(t) })
                .collect();
            return Ticks { major, minor };
        }
    }
    // Narrower still: nice linear ticks in data units, placed on the log axis.
    let (vlo, vhi) = (Scale::Log10.inverse(lo), Scale::Log10.inverse(hi));
    let linear = linear_ticks(vlo, vhi, max_labels, 0.0, style);
    let major = linear
        .major
        .into_iter()
        .filter_map(|tick| {
            Scale::Log10.forward(tick.t).map(|t| Tick {
                t,
                label: tick.label,
            })
        })
        .collect();
    Ticks {
        major,
        minor: Vec::new(),
    }
}

/// Formats the ticks of one linear axis consistently: a fixed number of
/// decimals, or a common power of ten when values are very large or small.
struct LinearFormatter {
    decimals: usize,
    /// Common exponent for scientific labels, if used.
    exponent: Option<i32>,
    style: ExponentStyle,
}

impl LinearFormatter {
    fn new(step: f64, max_abs: f64, style: ExponentStyle) -> Self {
        if max_abs >= 1e5 || (max_abs > 0.0 && max_abs < 1e-3) {
            let e = max_abs.log10().floor() as i32;
            let scaled_step = step / 10f64.powi(e);
            LinearFormatter {
                decimals: decimals_for(scaled_step),
                exponent: Some(e),
                style,
            }
        } else {
            LinearFormatter {
                decimals: decimals_for(step),
                exponent: None,
                style,
            }
        }
    }

    fn format(&self, v: f64) -> String {
        match self.exponent {
            None => minus_sign(format!("{:.*}", self.decimals, v)),
            Some(_) if v == 0.0 => "0".to_string(),
            Some(e) => {
                let m = minus_sign(format!("{:.*}", self.decimals, v / 10f64.powi(e)));
                times_power(&m, e, self.style)
            }
        }
    }
}

/// The number of decimals needed to write multiples of `step` exactly.
fn decimals_for(step: f64) -> usize {
    (0..=12)
        .find(|&d| {
            let scaled = step * 10f64.powi(d as i32);
            (scaled - scaled.round()).abs() < 1e-6 * scaled.abs().max(1.0)
        })
        .unwrap_or(12)
}

/// The label of the decade `10^d`.
pub(crate) fn format_decade(d: i64, style: ExponentStyle) -> String {
    match style {
        ExponentStyle::Superscript => format!("10{}", superscript(d)),
        ExponentStyle::ENotation => format!("1e{d}"),
    }
}

/// A compact label for an arbitrary positive or negative value: plain
/// decimals between 1e-3 and 1e5, otherwise `m×10ⁿ` / `me-n` with up to
/// three significant digits.
pub fn format_number(v: f64, style: ExponentStyle) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if (1e-3..1e5).contains(&a) {
        let e = a.log10().floor() as i32;
        let decimals = (2 - e).max(0) as usize;
        let s = format!("{v:.decimals$}");
        let s = if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        };
        return minus_sign(s);
    }
    let mut e = a.log10().floor() as i32;
    let mut m = v / 10f64.powi(e);
    if (m.abs() * 100.0).round() >= 1000.0 {
        e += 1;
        m /= 10.0;
    }
    let ms = format!("{m:.2}");
    let ms = ms.trim_end_matches('0').trim_end_matches('.').to_string();
    if ms == "1" {
        return format_decade(i64::from(e), style);
    }
    times_power(&minus_sign(ms), e, style)
}

fn times_power(mantissa: &str, e: i32, style: ExponentStyle) -> String {
    match style {
        ExponentStyle::Superscript => format!("{mantissa}×10{}", superscript(i64::from(e))),
        ExponentStyle::ENotation => format!("{}e{e}", mantissa.replace('\u{2212}', "-")),
    }
}

/// Typographic minus (U+2212) instead of the hyphen, as in print.
fn minus_sign(s: String) -> String {
    match s.strip_prefix('-') {
        // "-0" and "-0.00" are zero.
        Some(digits) if digits.chars().all(|c| c == '0' || c == '.') => digits.to_string(),
        Some(digits) => format!("\u{2212}{digits}"),
        None => s,
    }
}

/// `n` in Unicode superscript digits.
fn superscript(n: i64) -> String {
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut s = String::new();
    if n < 0 {
        s.push('⁻');
    }
    for c in n.unsigned_abs().to_string().chars() {
        s.push(DIGITS[c.to_digit(10).unwrap_or(0) as usize]);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(t: &Ticks) -> Vec<&str> {
        t.major.iter().map(|t| t.label.as_str()).collect()
    }

    #[test]
    fn log_ticks_label_decades() {
        let t = ticks(
            Scale::Log10,
            -12.3,
            -1.7,
            20,
            50.0,
            ExponentStyle::ENotation,
        );
        assert_eq!(labels(&t)[0], "1e-12");
        assert_eq!(labels(&t).last().copied(), Some("1e-2"));
        let t = ticks(Scale::Log10, -12.3, -1.7, 6, 50.0, ExponentStyle::ENotation);
        assert_eq!(
            labels(&t),
            ["1e-12", "1e-10", "1e-8", "1e-6", "1e-4", "1e-2"]
        );
        let t = ticks(
            Scale::Log10,
            -3.0,
            1.0,
            10,
            100.0,
            ExponentStyle::Superscript,
        );
        assert_eq!(labels(&t), ["10⁻³", "10⁻²", "10⁻¹", "10⁰", "10¹"]);
        assert_eq!(t.minor.len(), 4 * 8);
    }

    #[test]
    fn narrow_log_range_uses_mantissas() {
        let lo = 0.2f64.log10();
        let hi = 3.0f64.log10();
        let t = ticks(Scale::Log10, lo, hi, 8, 500.0, ExponentStyle::Superscript);
        assert_eq!(labels(&t), ["0.2", "0.5", "1", "2"]);
    }

    #[test]
    fn linear_ticks_are_nice() {
        let t = ticks(
            Scale::Linear,
            -9.0,
            189.0,
            8,
            3.0,
            ExponentStyle::Superscript,
        );
        assert_eq!(
            labels(&t),
            ["0", "25", "50", "75", "100", "125", "150", "175"]
        );
        let t = ticks(
            Scale::Linear,
            -9.0,
            189.0,
            6,
            3.0,
            ExponentStyle::Superscript,
        );
        assert_eq!(labels(&t), ["0", "50", "100", "150"]);
        let t = linear_ticks_with_step(0.0, 180.0, 30.0, 4.0, ExponentStyle::Superscript);
        assert_eq!(labels(&t).len(), 7);
        assert_eq!(t.minor.len(), 12, "minor ticks every 10 degrees");
        let t = ticks(
            Scale::Linear,
            -1.05,
            1.05,
            6,
            300.0,
            ExponentStyle::Superscript,
        );
        assert_eq!(
            labels(&t),
            ["\u{2212}1.0", "\u{2212}0.5", "0.0", "0.5", "1.0"]
        );
    }

    #[test]
    fn numbers_are_compact() {
        assert_eq!(format_number(0.25, ExponentStyle::ENotation), "0.25");
        assert_eq!(format_number(2.5e-7, ExponentStyle::ENotation), "2.5e-7");
        assert_eq!(format_number(1e-13, ExponentStyle::ENotation), "1e-13");
        assert_eq!(format_number(1e-13, ExponentStyle::Superscript), "10⁻¹³");
        assert_eq!(
            format_number(-3e6, ExponentStyle::Superscript),
            "\u{2212}3×10⁶"
        );
    }
}
