//! High-precision reference results for the Lorenz-Mie series, and how to compare
//! against them.
//!
//! The committed file `tests/data/mie_reference.json` is written by
//! `tests/data/mie_reference.py` (mpmath, 40+ significant digits, an implementation
//! independent of this crate). It is embedded here so the tests, the convergence charts
//! and `microscatter demo` all measure against the same numbers.

use num_complex::Complex64;
use serde::Deserialize;

use super::series::{Efficiencies, MieSeries};

/// The embedded reference file.
pub const REFERENCE_JSON: &str = include_str!("../../tests/data/mie_reference.json");

/// The reference file.
#[derive(Debug, Clone, Deserialize)]
pub struct ReferenceSet {
    pub generator: String,
    #[serde(default)]
    pub generated_with: String,
    pub cases: Vec<ReferenceCase>,
}

/// One sphere computed at high precision.
#[derive(Debug, Clone, Deserialize)]
pub struct ReferenceCase {
    pub name: String,
    #[serde(default)]
    pub source: String,
    /// One of "small", "nonabsorbing", "absorbing", "large", "near_one", "below_one",
    /// "strong_absorption".
    pub regime: String,
    pub m: [f64; 2],
    pub x: f64,
    pub qext: f64,
    pub qsca: f64,
    pub qabs: f64,
    pub qback: f64,
    pub g: f64,
    #[serde(default)]
    pub angles_deg: Vec<f64>,
    #[serde(default)]
    pub s1: Vec<[f64; 2]>,
    #[serde(default)]
    pub s2: Vec<[f64; 2]>,
}

impl ReferenceCase {
    pub fn m(&self) -> Complex64 {
        Complex64::new(self.m[0], self.m[1])
    }
    pub fn efficiencies(&self) -> Efficiencies {
        Efficiencies {
            qext: self.qext,
            qsca: self.qsca,
            qabs: self.qabs,
            qback: self.qback,
            g: self.g,
        }
    }
}

/// Parse the embedded reference set.
pub fn reference_set() -> ReferenceSet {
    serde_json::from_str(REFERENCE_JSON).expect("embedded reference file parses")
}

/// Errors of one computed sphere against its reference.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ReferenceErrors {
    /// Relative errors `|q - q_ref| / |q_ref|` (0 when both are 0).
    pub qext: f64,
    pub qsca: f64,
    pub qabs: f64,
    pub qback: f64,
    pub g: f64,
    /// `max over angles |S - S_ref| / max(|S_ref|, x sqrt(Q_sca) / 2)` for S1 and S2:
    /// relative where |S| is not tiny, else relative to the typical amplitude.
    pub s: f64,
}

impl ReferenceErrors {
    /// The largest efficiency error (Q_ext, Q_sca, Q_abs, g; not Q_back or S).
    pub fn worst_q(&self) -> f64 {
        [self.qsca, self.qabs, self.g]
            .into_iter()
            .fold(self.qext, max_nan)
    }
}

/// The larger of two errors, NaN if either is (`f64::max` would drop a NaN and hide a
/// broken result).
pub fn max_nan(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

/// Relative error, with `0/0 = 0`.
pub fn relative_error(got: f64, want: f64) -> f64 {
    if got == want {
        0.0
    } else {
        (got - want).abs() / want.abs()
    }
}

/// Compare a computed series with a reference case.
pub fn compare(series: &MieSeries, case: &ReferenceCase) -> ReferenceErrors {
    let q = series.efficiencies();
    let amps = series
        .amplitudes_at_degrees(&case.angles_deg)
        .expect("reference angles are in [0, 180]");
    let typical = case.x * case.qsca.sqrt() / 2.0;
    let mut s = 0.0f64;
    for (i, amp) in amps.iter().enumerate() {
        for (got, want) in [(amp.s1, case.s1[i]), (amp.s2, case.s2[i])] {
            let want = Complex64::new(want[0], want[1]);
            s = max_nan(s, (got - want).norm() / want.norm().max(typical));
        }
    }
    ReferenceErrors {
        qext: relative_error(q.qext, case.qext),
        qsca: relative_error(q.qsca, case.qsca),
        // Without absorption the reference Q_abs is 0: measure against Q_ext instead.
        qabs: if case.m[1] == 0.0 {
            q.qabs.abs() / case.qext
        } else {
            relative_error(q.qabs, case.qabs)
        },
        qback: relative_error(q.qback, case.qback),
        g: relative_error(q.g, case.g),
        s,
    }
}
