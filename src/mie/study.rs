//! Measured accuracy and cost of the series and of its alternatives: the data behind
//! the charts `mie_convergence` and `mie_speed_accuracy`. Every error here is against
//! the 40-digit references of [`super::reference`].

use std::time::Duration;

use super::reference::{compare, ReferenceCase};
use super::series::{LogDerivative, MieSolver, SeriesOptions, Terms};
use super::terms::wiscombe_terms;
use crate::timing::seconds_per_call;

/// Error of a truncated series against the reference, at one number of terms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConvergencePoint {
    pub n_terms: usize,
    /// `(N - x) / x^(1/3)`: the number of terms on the scale of Wiscombe's criterion, on
    /// which curves for different `x` fall on top of each other.
    pub c: f64,
    pub qext_error: f64,
    pub s_error: f64,
}

/// Errors of `Q_ext` and of `S1, S2` (over the case's angles) for every number of terms
/// with `c` from `c_min` to `c_max`.
pub fn convergence(case: &ReferenceCase, c_min: f64, c_max: f64) -> Vec<ConvergencePoint> {
    let x = case.x;
    let cbrt = x.cbrt();
    let lo = (x + c_min * cbrt).max(1.0).ceil() as usize;
    let hi = (x + c_max * cbrt).floor() as usize;
    let mut solver = MieSolver::new();
    (lo..=hi)
        .map(|n| {
            let options = SeriesOptions {
                terms: Terms::Fixed(n),
                ..Default::default()
            };
            let series = solver
                .solve_with(case.m(), x, options)
                .expect("reference cases are valid");
            let e = compare(series, case);
            ConvergencePoint {
                n_terms: n,
                c: (n as f64 - x) / cbrt,
                qext_error: e.qext,
                s_error: e.s,
            }
        })
        .collect()
}

/// A way of evaluating the series whose cost and error are compared.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Method {
    pub name: &'static str,
    pub log_derivative: LogDerivative,
    pub terms: MethodTerms,
}

/// How a [`Method`] chooses the number of terms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MethodTerms {
    /// The library default.
    Converged,
    /// Wiscombe's `x + 4.05 x^(1/3) + 2`.
    Wiscombe,
    /// `x + c x^(1/3) + 2` with a smaller `c`: cheaper, less accurate.
    Fewer(f64),
}

/// The default and the alternatives it is measured against.
pub const METHODS: [Method; 5] = [
    Method {
        name: "microscatter: continued fraction + Miller, adaptive N",
        log_derivative: LogDerivative::ContinuedFraction,
        terms: MethodTerms::Converged,
    },
    Method {
        name: "same, Wiscombe N = x + 4.05 x^1/3 + 2",
        log_derivative: LogDerivative::ContinuedFraction,
        terms: MethodTerms::Wiscombe,
    },
    Method {
        name: "fewer terms, N = x + 2 x^1/3 + 2",
        log_derivative: LogDerivative::ContinuedFraction,
        terms: MethodTerms::Fewer(2.0),
    },
    Method {
        name: "upward recurrence for D_n, Wiscombe N",
        log_derivative: LogDerivative::Upward,
        terms: MethodTerms::Wiscombe,
    },
    Method {
        name: "BHMIE start (D = 0 at |mx| + 15), Wiscombe N",
        log_derivative: LogDerivative::ZeroStart,
        terms: MethodTerms::Wiscombe,
    },
];

impl Method {
    pub fn options(&self, x: f64) -> SeriesOptions {
        let terms = match self.terms {
            MethodTerms::Converged => Terms::Converged,
            MethodTerms::Wiscombe => Terms::Fixed(wiscombe_terms(x)),
            MethodTerms::Fewer(c) => {
                Terms::Fixed((x + c * x.cbrt() + 2.0).round().max(1.0) as usize)
            }
        };
        SeriesOptions {
            terms,
            log_derivative: self.log_derivative,
        }
    }
}

/// Cost and error of one method on one case.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MethodPoint {
    pub x: f64,
    /// Seconds per evaluation of the efficiencies (`a_n`, `b_n`, `Q`'s, `g`).
    pub seconds: f64,
    /// Worst relative error of `Q_ext`, `Q_sca`, `Q_abs` and `g`.
    pub q_error: f64,
    pub n_terms: usize,
}

/// Time and error of `method` on `case`, timing for at least `min_time` per repeat.
pub fn measure(method: &Method, case: &ReferenceCase, min_time: Duration) -> MethodPoint {
    let mut solver = MieSolver::new();
    let options = method.options(case.x);
    let m = case.m();
    let series = solver.solve_with(m, case.x, options).expect("valid case");
    let q_error = compare(series, case).worst_q();
    let n_terms = series.n_terms();
    let seconds = seconds_per_call(min_time, 3, || {
        std::hint::black_box(
            solver
                .solve_with(m, case.x, options)
                .unwrap()
                .efficiencies(),
        );
    });
    MethodPoint {
        x: case.x,
        seconds,
        q_error,
        n_terms,
    }
}
