//! The Lorenz-Mie series against 40-digit references, grouped by physical regime.
//!
//! References: `tests/data/mie_reference.json`, written by `tests/data/mie_reference.py`
//! (mpmath, an independent implementation, >= 50 working digits). Case names carry their
//! source (Bohren & Huffman 1983 appendix A; Wiscombe 1979 NCAR/TN-140 MIEV0 test cases
//! as also used by Du 2004, Appl. Opt. 43, 1951; the rest are grid points of the regime).
//!
//! Tolerances (per quantity, relative):
//! - Q_ext, Q_sca, g: 1e-13. Measured worst 2.3e-14 (x = 1e5); the target is
//!   1e-10, aim 1e-13.
//! - Q_abs: 1e-12. For weak absorption Q_abs is summed from Im(P conj Q) with P, Q
//!   nearly real; measured worst 2.5e-13 (m = 1.33 + 1e-5 i, x = 100).
//! - Q_back: max(1e-12, 2e-14 x). The backscattering sum alternates in sign and
//!   cancels; its error grows about linearly with x (measured 1.1e-10 at x = 1e4,
//!   1.1e-9 at x = 1e5, 1.2e-8 at x = 1e6 for m = 1.33): the documented bound.
//! - S1, S2: max(1e-12, 5e-15 x) + 2e-20 x^2 of max(|S|, x sqrt(Q_sca)/2). The
//!   angular recurrence accumulates rounding over N orders (measured 2.6e-12 at
//!   x = 1e3); the backscattering amplitude of a non-absorbing sphere is an alternating
//!   sum over 1e6 orders that cancels by a factor ~x and grows faster (m = 1.33:
//!   1.0e-10 at x = 3e4, 7.0e-10 at 1e5, 1.7e-8 at 1e6, where the 1e-8 target is
//!   missed; absorbing m = 1.5 + 0.01i: 2.0e-11 at 1e6).
//! - m near 1 (regime "near_one", |m - 1| from 1e-2 down to 1e-12): every coefficient is
//!   proportional to m - 1. For |m - 1| >= 1e-3 the numerators are differences of
//!   functions at x and m x and lose about 3e-16/|m - 1|; below that they come from the
//!   recurrence for Delta_n = R_n(x) - R_n(mx), which loses nothing to m - 1 (Q's within
//!   4.4e-14 at |m - 1| = 1e-12, also at zeros of psi_1(x)) but accumulates ~x eps
//!   (measured at x = 1000: Q_ext 1.9e-14, Q_back 5.1e-11, S 6.9e-12). The tolerances
//!   above gain 3e-16/max(|m-1|, 1e-3) (x10 for Q_back), and 1e-15 x (Q's), 1e-13 x
//!   (Q_back), 2e-15 x (S).

use microscatter::mie::reference::{compare, reference_set, ReferenceCase};
use microscatter::mie::MieSolver;

struct Tolerance {
    q: f64,
    qabs: f64,
    qback: f64,
    s: f64,
}

fn tolerance(case: &ReferenceCase) -> Tolerance {
    let (loss, along_x) = if case.regime == "near_one" {
        (3e-16 / (case.m() - 1.0).norm().max(1e-3), case.x)
    } else {
        (0.0, 0.0)
    };
    Tolerance {
        q: 1e-13 + loss + 1e-15 * along_x,
        qabs: 1e-12 + loss + 1e-15 * along_x,
        qback: (1e-12f64).max(2e-14 * case.x) + 10.0 * loss + 1e-13 * along_x,
        s: (1e-12f64).max(5e-15 * case.x) + 2e-20 * case.x * case.x + loss + 2e-15 * along_x,
    }
}

/// Check every reference case of `regime`; returns how many were checked.
fn check_regime(regime: &str) -> usize {
    let set = reference_set();
    let mut solver = MieSolver::new();
    let mut failures = Vec::new();
    let mut count = 0;
    for case in set.cases.iter().filter(|c| c.regime == regime) {
        count += 1;
        let series = solver.solve(case.m(), case.x).unwrap();
        let e = compare(series, case);
        let t = tolerance(case);
        for (name, err, tol) in [
            ("qext", e.qext, t.q),
            ("qsca", e.qsca, t.q),
            ("g", e.g, t.q),
            ("qabs", e.qabs, t.qabs),
            ("qback", e.qback, t.qback),
            ("S", e.s, t.s),
        ] {
            if err.is_nan() || err > tol {
                failures.push(format!(
                    "{} (m={}, x={}): {name} error {err:.2e} > {tol:.1e}",
                    case.name,
                    case.m(),
                    case.x
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    count
}

#[test]
fn nonabsorbing() {
    // Bohren & Huffman appendix A, m = 1.55, x = 5.213 (and more)
    assert!(check_regime("nonabsorbing") >= 1);
}

#[test]
fn absorbing() {
    assert!(check_regime("absorbing") >= 4);
}

#[test]
fn small_particles() {
    // x from 1e-6 to 0.1: the full series keeps full precision there (see series.rs);
    // MIEV0 test cases 5, 6, 12, 13 sit at the small-particle switch.
    assert!(check_regime("small") >= 20);
}

#[test]
fn large_size_parameters() {
    assert!(check_regime("large") >= 8);
}

#[test]
fn index_near_one() {
    assert!(check_regime("near_one") >= 6);
}

#[test]
fn index_below_one() {
    assert!(check_regime("below_one") >= 8);
}

#[test]
fn strong_absorption() {
    assert!(check_regime("strong_absorption") >= 8);
}

#[test]
fn every_case_has_a_known_regime() {
    let known = [
        "nonabsorbing",
        "absorbing",
        "small",
        "large",
        "near_one",
        "below_one",
        "strong_absorption",
    ];
    let set = reference_set();
    assert!(set.cases.len() >= 60, "{} cases", set.cases.len());
    for case in &set.cases {
        assert!(
            known.contains(&case.regime.as_str()),
            "{}: regime {}",
            case.name,
            case.regime
        );
        assert_eq!(case.s1.len(), case.angles_deg.len(), "{}", case.name);
        assert_eq!(case.s2.len(), case.angles_deg.len(), "{}", case.name);
    }
}
