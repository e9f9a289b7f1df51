//! Physical invariants of the Lorenz-Mie series, independent of any reference data.

use microscatter::mie::terms::max_terms;
use microscatter::mie::{mie, wiscombe_terms, MieSolver, SeriesOptions, Terms};
use microscatter::quadrature::gauss_legendre;
use num_complex::Complex64;

fn c(re: f64, im: f64) -> Complex64 {
    Complex64::new(re, im)
}

/// Energy conservation: without absorption every extinguished photon is scattered.
/// Q_abs is summed per term as -Im(P conj Q)/|P - iQ|^2, which is exactly zero for real
/// m, so the equality is exact, not just to rounding.
#[test]
fn nonabsorbing_qext_equals_qsca() {
    for m in [0.5, 0.75, 1.0001, 1.33, 1.5, 3.0, 10.0] {
        for x in [1e-6, 1e-3, 0.1, 1.0, 10.0, 100.0, 1000.0] {
            let q = mie(c(m, 0.0), x).unwrap().efficiencies();
            assert_eq!(q.qabs, 0.0, "m={m} x={x}");
            assert_eq!(q.qext, q.qsca, "m={m} x={x}");
        }
    }
}

/// Optical theorem (Bohren & Huffman eq. 4.76): Re S(0) = x^2 Q_ext / 4. Q_ext is summed
/// as Q_sca + Q_abs while S(0) sums (2n+1)/2 (a_n + b_n), so this checks two independent
/// routes. Tolerance 1e-12: both are sums of ~N positive-weight terms with relative
/// rounding ~N eps; where Re S(0) is a tiny difference (Rayleigh regime, real m) the
/// comparison is made against |S(0)| instead.
#[test]
fn optical_theorem() {
    for m in [
        c(1.5, 0.0),
        c(1.33, 1e-5),
        c(1.5, 1.0),
        c(10.0, 10.0),
        c(0.75, 0.0),
        c(2.0, 10.0),
    ] {
        for x in [0.01, 0.3, 3.0, 30.0, 300.0, 3000.0] {
            let sphere = mie(m, x).unwrap();
            let q = sphere.efficiencies();
            let s0 = sphere.amplitudes(1.0);
            let want = x * x * q.qext / 4.0;
            let scale = s0.s1.norm();
            assert!(
                (s0.s1.re - want).abs() <= 1e-12 * scale,
                "m={m} x={x}: {} vs {want}",
                s0.s1.re
            );
            assert_eq!(s0.s1, s0.s2, "S1(0) = S2(0) by symmetry");
        }
    }
}

/// Normalisation and asymmetry by quadrature: |S1|^2 + |S2|^2 is a polynomial of degree
/// 2N in mu, so an (N + 2)-point Gauss-Legendre rule integrates it to rounding.
/// int p dOmega = 1 and int p mu dOmega = g, each within 1e-12 (sum of N+2 positive
/// terms with eps-level relative error each, plus the a_n b_n series of g).
#[test]
fn phase_function_normalisation_and_asymmetry_by_quadrature() {
    for m in [
        c(1.5, 0.0),
        c(1.33, 1e-3),
        c(1.5, 0.5),
        c(0.9, 0.0),
        c(4.0, 3.0),
    ] {
        for x in [0.05, 1.0, 7.0, 60.0, 400.0] {
            let sphere = mie(m, x).unwrap();
            let g = sphere.efficiencies().g;
            let rule = gauss_legendre(sphere.n_terms() + 2);
            let (mu, w) = (&rule.nodes, &rule.weights);
            let two_pi = 2.0 * std::f64::consts::PI;
            let (mut norm, mut mean) = (0.0, 0.0);
            for (mu, w) in mu.iter().zip(w) {
                let p = sphere.phase_function(*mu);
                norm += two_pi * w * p;
                mean += two_pi * w * p * mu;
            }
            assert!((norm - 1.0).abs() < 1e-12, "m={m} x={x}: int p = {norm}");
            assert!(
                (mean - g).abs() < 1e-12,
                "m={m} x={x}: int p mu = {mean}, g = {g}"
            );
        }
    }
}

/// Rayleigh limit (Bohren & Huffman eqs. 5.8, 5.11): for x -> 0,
/// Q_sca = (8/3) x^4 |K|^2 and Q_abs = 4 x Im K with K = (m^2 - 1)/(m^2 + 2), g -> 0.
/// The next terms are relative O(x^2), so at x = 1e-4 the limit holds to ~1e-7.
#[test]
fn rayleigh_limit() {
    let x = 1e-4;
    for m in [c(1.5, 0.0), c(1.33, 0.01), c(3.0, 4.0), c(0.2, 2.0)] {
        let k = (m * m - 1.0) / (m * m + 2.0);
        let q = mie(m, x).unwrap().efficiencies();
        let qsca = 8.0 / 3.0 * x.powi(4) * k.norm_sqr();
        assert!(
            (q.qsca / qsca - 1.0).abs() < 1e-6,
            "m={m}: Q_sca {} vs {qsca}",
            q.qsca
        );
        if k.im > 0.0 {
            let qabs = 4.0 * x * k.im;
            assert!(
                (q.qabs / qabs - 1.0).abs() < 1e-6,
                "m={m}: Q_abs {} vs {qabs}",
                q.qabs
            );
        }
        // g grows as x^2 (quadrupole-dipole interference): g/x^2 at x = 1e-4 and at
        // x = 1e-3 agree to the next order, O(|m x|^2) <= 2.5e-5 here.
        let g3 = mie(m, 1e-3).unwrap().efficiencies().g;
        assert!(
            ((q.g / (x * x)) / (g3 / 1e-6) - 1.0).abs() < 1e-4,
            "m={m}: g = {}, {g3}",
            q.g
        );
        // Dipole backscatter equals 3/2 of Q_sca for a Rayleigh sphere.
        assert!(
            (q.qback / (1.5 * qsca) - 1.0).abs() < 1e-6,
            "m={m}: Q_back {}",
            q.qback
        );
    }
}

/// The bottom of the accepted range: at x = 1e-8 the Rayleigh expressions are exact to
/// relative O(x^2) = 1e-16, so the full series must match them to rounding (1e-13
/// allows for the ~1e2 ulp of a handful of operations on quantities of size x^-n).
/// This is why no separate small-particle series is needed (ARCHITECTURE.md).
#[test]
fn rayleigh_limit_is_exact_at_the_bottom_of_the_range() {
    for x in [1e-8, 1e-9] {
        for m in [
            c(1.5, 0.0),
            c(1.5, 0.1),
            c(3.0, 4.0),
            c(0.2, 2.0),
            c(10.0, 10.0),
        ] {
            let k = (m * m - 1.0) / (m * m + 2.0);
            let q = mie(m, x).unwrap().efficiencies();
            let qsca = 8.0 / 3.0 * x.powi(4) * k.norm_sqr();
            assert!(
                (q.qsca / qsca - 1.0).abs() < 1e-13,
                "m={m} x={x}: Q_sca {} vs {qsca}",
                q.qsca
            );
            if m.im > 0.0 {
                let qabs = 4.0 * x * k.im;
                assert!(
                    (q.qabs / qabs - 1.0).abs() < 1e-13,
                    "m={m} x={x}: Q_abs {} vs {qabs}",
                    q.qabs
                );
            }
        }
    }
}

/// Mueller elements of a sphere (Bohren & Huffman eqs. 3.16, 4.77): S11^2 = S12^2 +
/// S33^2 + S34^2 at every angle (a pure, non-depolarising scatterer), S12 = S34 = 0
/// exactly forward and backward (S1 = +-S2 there), and p = S11 / (pi x^2 Q_sca).
/// The identity holds to rounding of products of |S|^2, so 1e-12 relative to S11^2.
#[test]
fn mueller_elements_are_consistent() {
    for (m, x) in [
        (c(1.5, 0.0), 5.0),
        (c(1.33, 0.01), 40.0),
        (c(2.0, 1.0), 0.7),
        (c(0.8, 0.0), 300.0),
    ] {
        let sphere = mie(m, x).unwrap();
        let qsca = sphere.efficiencies().qsca;
        for deg in [0.0, 10.0, 45.0, 90.0, 133.0, 179.0, 180.0] {
            let mu: f64 = if deg == 180.0 {
                -1.0
            } else {
                f64::to_radians(deg).cos()
            };
            let mm = sphere.mueller(mu);
            let lhs = mm.s11 * mm.s11;
            let rhs = mm.s12 * mm.s12 + mm.s33 * mm.s33 + mm.s34 * mm.s34;
            assert!(
                (lhs - rhs).abs() <= 1e-12 * lhs,
                "m={m} x={x} {deg}: {mm:?}"
            );
            assert!(mm.s11 > 0.0 && mm.s12.abs() <= mm.s11 * (1.0 + 1e-15));
            let p = sphere.phase_function(mu);
            let want = mm.s11 / (std::f64::consts::PI * x * x * qsca);
            assert!(
                (p - want).abs() <= 1e-14 * want,
                "m={m} x={x} {deg}: p {p} vs {want}"
            );
            if deg == 0.0 || deg == 180.0 {
                assert_eq!(mm.s12, 0.0, "m={m} x={x} {deg}");
                assert!(mm.s34.abs() <= 1e-15 * mm.s11, "m={m} x={x} {deg}");
            }
        }
    }
}

/// The corners of the accepted domain (x from 1e-9 to 1e7 is covered by the sweep up to
/// 1e6; here |m| = 1e-3, Re m and Im m = 1e3, and x = 1e-9 with extreme indices): the
/// squared denominators of the series stay in range, results are finite and physical.
#[test]
fn corners_of_the_accepted_domain_are_finite() {
    let corners = [
        (c(1e-3, 0.0), 1e-9),
        (c(1e-3, 0.0), 50.0),
        (c(0.00071, 0.00071), 1e-9),
        (c(1e3, 0.0), 1e-9),
        (c(1e3, 1e3), 1e-9),
        (c(1e3, 1e3), 10.0),
        (c(1e-6, 1e3), 1e-9),
        (c(1e3, 0.0), 30.0),
    ];
    for (m, x) in corners {
        let sphere = mie(m, x).unwrap();
        let q = sphere.efficiencies();
        let ctx = format!("m={m} x={x}: {q:?}");
        for v in [q.qext, q.qsca, q.qabs, q.qback, q.g] {
            assert!(v.is_finite(), "{ctx}");
        }
        assert!(
            q.qsca > 0.0 && q.qabs >= 0.0 && q.qsca <= q.qext * (1.0 + 1e-12),
            "{ctx}"
        );
        let s = sphere.amplitudes(-1.0);
        assert!(s.s1.norm().is_finite(), "{ctx}");
    }
    // Just outside: rejected with the field named.
    let err = mie(c(5e-4, 0.0), 1.0).unwrap_err().to_string();
    assert!(err.contains("|m|"), "{err}");
    let err = mie(c(1.5, 0.0), 1e-10).unwrap_err().to_string();
    assert!(err.contains("x is 1e-10"), "{err}");
}

/// m = 1 exactly: nothing scatters. Zeros, not noise (g is reported as 0).
#[test]
fn index_one_scatters_nothing() {
    let sphere = mie(c(1.0, 0.0), 10.0).unwrap();
    assert_eq!(sphere.efficiencies(), Default::default());
    assert_eq!(sphere.amplitudes(0.3), Default::default());
    // And the limit m -> 1 is approached smoothly: Q_sca scales as |m - 1|^2.
    let q1 = mie(c(1.0 + 1e-6, 0.0), 10.0).unwrap().efficiencies().qsca;
    let q2 = mie(c(1.0 + 1e-9, 0.0), 10.0).unwrap().efficiencies().qsca;
    assert!((q1 / q2 / 1e6 - 1.0).abs() < 1e-5, "{q1} {q2}");
}

/// Terms::Fixed far above x stops where chi_n would overflow instead of returning NaN.
#[test]
fn fixed_terms_far_above_x_are_finite() {
    let mut solver = MieSolver::new();
    for (x, n) in [(1e-9, 30), (1e-3, 200), (1.0, 500)] {
        let fixed = SeriesOptions {
            terms: Terms::Fixed(n),
            ..Default::default()
        };
        let q = solver
            .solve_with(c(1.5, 0.01), x, fixed)
            .unwrap()
            .efficiencies();
        let q_default = mie(c(1.5, 0.01), x).unwrap().efficiencies();
        assert!(
            (q.qext / q_default.qext - 1.0).abs() < 1e-14,
            "x={x} n={n}: {q:?}"
        );
        assert!(
            (q.g - q_default.g).abs() <= 1e-13 * q_default.g.abs().max(1e-300),
            "x={x} n={n}"
        );
    }
}

/// A truncated series has the same leading coefficients as the full one: Terms::Fixed(n)
/// for n around floor(x) (where psi_n changes method) and near m = 1 (Delta path)
/// reproduces the default's a_k, b_k for k <= n (to 1e-12 relative of the largest).
#[test]
fn truncated_series_keep_their_coefficients() {
    let mut solver = MieSolver::new();
    for (m, x) in [
        (c(1.5, 0.01), 10.0),
        (c(1.5, 0.01), 1000.0),
        (c(1.0005, 0.0), 50.0),
        (c(0.75, 0.0), 37.5),
    ] {
        let full = mie(m, x).unwrap();
        let scale = full
            .coefficients()
            .map(|(a, b)| a.norm().max(b.norm()))
            .fold(0.0, f64::max);
        let fl = x.floor() as usize;
        for n in [fl.saturating_sub(20).max(1), fl - 1, fl, fl + 1, fl + 5] {
            let fixed = SeriesOptions {
                terms: Terms::Fixed(n),
                ..Default::default()
            };
            let part = solver.solve_with(m, x, fixed).unwrap();
            assert_eq!(part.n_terms(), n);
            for k in 1..=n {
                let (da, db) = (
                    (part.a(k) - full.a(k)).norm(),
                    (part.b(k) - full.b(k)).norm(),
                );
                assert!(
                    da.max(db) <= 1e-12 * scale,
                    "m={m} x={x} N={n} k={k}: {da:e} {db:e}"
                );
            }
        }
    }
}

/// Convergence in the number of terms: 40 terms beyond the adaptive default change
/// Q_ext, Q_sca and g by less than 1e-14 relative (the default stops when terms are
/// below 1e-17 of the sum; the longer sum also starts the real D_n(x) recurrence at a
/// different order, which changes every term by a few ulp, hence 1e-14, not 1e-17;
/// g sums terms of both signs (Re a_n conj(b_n) and the a_n conj(a_{n+1}) products),
/// which lose up to a further decade at small x, hence 1e-13 for g).
#[test]
fn default_terms_are_converged() {
    let mut solver = MieSolver::new();
    for m in [
        c(1.5, 0.01),
        c(1.33, 0.0),
        c(10.0, 10.0),
        c(0.75, 0.0),
        c(3.0, 0.0),
    ] {
        for x in [0.5, 5.0, 50.0, 500.0, 5000.0] {
            let sphere = solver.solve(m, x).unwrap();
            let (n, q) = (sphere.n_terms(), sphere.efficiencies());
            assert!(
                n >= wiscombe_terms(x) && n <= max_terms(x),
                "m={m} x={x}: {n} terms"
            );
            let more = SeriesOptions {
                terms: Terms::Fixed(n + 40),
                ..Default::default()
            };
            let q2 = solver.solve_with(m, x, more).unwrap().efficiencies();
            for (name, a, b, tol) in [
                ("qext", q.qext, q2.qext, 1e-14),
                ("qsca", q.qsca, q2.qsca, 1e-14),
                ("g", q.g, q2.g, 1e-13),
            ] {
                assert!(
                    (a - b).abs() <= tol * b.abs(),
                    "m={m} x={x} {name}: {a} vs {b}"
                );
            }
        }
    }
}

/// Wiscombe's criterion alone (x + 4.05 x^(1/3) + 2 terms) is measured, not assumed:
/// its truncation error in Q_ext stays below 1e-9 relative but reaches ~1e-10 (x = 50),
/// which is why the default sums further (see `microscatter::mie::terms`).
#[test]
fn wiscombe_truncation_error_is_measured() {
    let mut solver = MieSolver::new();
    let mut worst: f64 = 0.0;
    for m in [c(1.5, 0.01), c(1.33, 0.0), c(10.0, 10.0), c(0.75, 0.0)] {
        for x in [1.0, 10.0, 50.0, 100.0, 1000.0] {
            let wiscombe = SeriesOptions {
                terms: Terms::Wiscombe,
                ..Default::default()
            };
            let qw = solver
                .solve_with(m, x, wiscombe)
                .unwrap()
                .efficiencies()
                .qext;
            let q = solver.solve(m, x).unwrap().efficiencies().qext;
            worst = worst.max((qw - q).abs() / q);
        }
    }
    assert!(worst < 1e-9, "Wiscombe truncation error {worst:e}");
    assert!(
        worst > 1e-12,
        "Wiscombe truncation error {worst:e}: the docs overstate it"
    );
}

/// Reciprocity of the solver: reusing buffers gives bit-identical results.
#[test]
fn solver_reuse_is_bit_identical() {
    let mut solver = MieSolver::new();
    let big = solver.solve(c(1.5, 0.01), 2000.0).unwrap().efficiencies();
    let small = solver.solve(c(1.33, 0.0), 3.0).unwrap().efficiencies();
    assert_eq!(big, mie(c(1.5, 0.01), 2000.0).unwrap().efficiencies());
    assert_eq!(small, mie(c(1.33, 0.0), 3.0).unwrap().efficiencies());
}

/// Whole-domain sweep: x from 1e-6 to 1e6, Re m from 0.01 to 10, Im m from 0 to 10.
/// Every result is finite and physical: 0 <= Q_sca <= Q_ext (to rounding), Q_abs >= 0,
/// Q_back >= 0, |g| <= 1, and |S| finite at 0, 90 and 180 degrees.
#[test]
fn sweep_whole_domain_is_finite_and_physical() {
    let res = [0.01, 0.1, 0.5, 0.9, 1.0, 1.0001, 1.5, 3.0, 10.0];
    let ims = [0.0, 1e-8, 1e-3, 0.1, 1.0, 10.0];
    let xs = [1e-6, 1e-4, 1e-2, 0.1, 1.0, 10.0, 100.0, 1e3, 1e4, 1e5];
    let mut solver = MieSolver::new();
    let mut checked = 0;
    let check = |m: Complex64, x: f64, solver: &mut MieSolver| {
        let sphere = solver.solve(m, x).unwrap();
        let q = sphere.efficiencies();
        let ctx = format!("m={m} x={x}: {q:?}");
        for v in [q.qext, q.qsca, q.qabs, q.qback, q.g] {
            assert!(v.is_finite(), "{ctx}");
        }
        assert!(q.qsca >= 0.0 && q.qabs >= 0.0 && q.qback >= 0.0, "{ctx}");
        assert!(q.qsca <= q.qext * (1.0 + 1e-12), "{ctx}");
        assert!(q.g.abs() <= 1.0 + 1e-12, "{ctx}");
        for mu in [1.0, 0.0, -1.0] {
            let s = sphere.amplitudes(mu);
            assert!(
                s.s1.norm().is_finite() && s.s2.norm().is_finite(),
                "{ctx} mu={mu}"
            );
        }
    };
    for &re in &res {
        for &im in &ims {
            for &x in &xs {
                check(c(re, im), x, &mut solver);
                checked += 1;
            }
        }
    }
    // The top of the domain, x = 1e6, for a handful of indices (each takes ~0.1 s).
    for m in [c(1.5, 0.01), c(0.01, 0.0), c(10.0, 10.0), c(1.0001, 0.0)] {
        check(m, 1e6, &mut solver);
        checked += 1;
    }
    assert_eq!(checked, res.len() * ims.len() * xs.len() + 4);
}
