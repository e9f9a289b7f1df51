//! Published values, typed in from their sources, to the digits published.
//!
//! Tolerance: half a unit in the last published digit (relative), since the sources
//! print rounded values.

use microscatter::mie::mie;
use num_complex::Complex64;

fn agrees(got: f64, published: f64, digits: i32) -> bool {
    // Half a unit in the last of `digits` significant digits.
    let unit = 10f64.powi(published.abs().log10().floor() as i32 - (digits - 1));
    (got - published).abs() <= 0.5 * unit * (1.0 + 1e-9)
}

/// Bohren & Huffman (1983), appendix A, BHMIE sample output: m = 1.55, sphere radius
/// 0.525 um at wavelength 0.6328 um: Q_ext = Q_sca = 3.10543, Q_back = 2.92534.
#[test]
fn bohren_huffman_appendix_a() {
    let x = 2.0 * std::f64::consts::PI * 0.525 / 0.6328;
    let q = mie(Complex64::new(1.55, 0.0), x).unwrap().efficiencies();
    assert!(agrees(q.qext, 3.10543, 6), "{}", q.qext);
    assert!(agrees(q.qsca, 3.10543, 6), "{}", q.qsca);
    assert!(agrees(q.qback, 2.92534, 6), "{}", q.qback);
}

/// Wiscombe (1979), NCAR/TN-140+STR, MIEV0 test cases: Q_ext, Q_sca and g Q_sca to
/// seven digits, as tabulated in the MIEV0 test driver (MVTstNew.f). MIEV0 writes the
/// index as n - ik; here it is n + ik, k >= 0.
#[test]
fn wiscombe_miev0_test_cases() {
    // (case, Re m, Im m, x, Q_ext, Q_sca, g Q_sca)
    let cases = [
        (7, 0.75, 0.0, 10.0, 2.232265e0, 2.232265e0, 2.001164e0),
        (8, 0.75, 0.0, 1000.0, 1.997908e0, 1.997908e0, 1.688121e0),
        (9, 1.33, 1e-5, 1.0, 9.395198e-2, 9.392330e-2, 1.733048e-2),
        (10, 1.33, 1e-5, 100.0, 2.101321e0, 2.096594e0, 1.821854e0),
        (11, 1.33, 1e-5, 10000.0, 2.004089e0, 1.723857e0, 1.564987e0),
        (13, 1.5, 1.0, 0.056, 1.033467e-1, 1.216311e-5, 6.193255e-9),
        (14, 1.5, 1.0, 1.0, 2.336321e0, 6.634538e-1, 1.274736e-1),
        (15, 1.5, 1.0, 100.0, 2.097502e0, 1.283697e0, 1.091466e0),
        (16, 1.5, 1.0, 10000.0, 2.004368e0, 1.236574e0, 1.046525e0),
        (17, 10.0, 10.0, 1.0, 2.532993e0, 2.049405e0, -2.267961e-1),
        (18, 10.0, 10.0, 100.0, 2.071124e0, 1.836785e0, 1.021648e0),
        (19, 10.0, 10.0, 10000.0, 2.005914e0, 1.795393e0, 9.842238e-1),
    ];
    for (id, re, im, x, qext, qsca, gqsca) in cases {
        let q = mie(Complex64::new(re, im), x).unwrap().efficiencies();
        assert!(
            agrees(q.qext, qext, 7),
            "case {id}: Q_ext {} vs {qext}",
            q.qext
        );
        assert!(
            agrees(q.qsca, qsca, 7),
            "case {id}: Q_sca {} vs {qsca}",
            q.qsca
        );
        assert!(
            agrees(q.g * q.qsca, gqsca, 7),
            "case {id}: g Q_sca {} vs {gqsca}",
            q.g * q.qsca
        );
    }
}

/// MIEV0 test case 14 (m = 1.5 + 1i, x = 1): S1, S2 at 0, 30, ..., 180 degrees to six
/// digits. MIEV0's amplitudes are the complex conjugates of Bohren & Huffman's because
/// of its opposite sign convention, so the published values are conjugated here.
#[test]
fn wiscombe_miev0_case_14_amplitudes() {
    // (angle, Re S1, Im S1, Re S2, Im S2) in MIEV0's convention.
    let rows = [
        (0.0, 5.84080e-1, 1.90515e-1, 5.84080e-1, 1.90515e-1),
        (30.0, 5.65702e-1, 1.87200e-1, 5.00161e-1, 1.45611e-1),
        (60.0, 5.17525e-1, 1.78443e-1, 2.87964e-1, 4.10540e-2),
        (90.0, 4.56340e-1, 1.67167e-1, 3.62285e-2, -6.18265e-2),
        (120.0, 4.00212e-1, 1.56643e-1, -1.74875e-1, -1.22959e-1),
        (150.0, 3.62157e-1, 1.49391e-1, -3.05682e-1, -1.43846e-1),
        (180.0, 3.48844e-1, 1.46829e-1, -3.48844e-1, -1.46829e-1),
    ];
    let sphere = mie(Complex64::new(1.5, 1.0), 1.0).unwrap();
    for (deg, s1r, s1i, s2r, s2i) in rows {
        let deg: f64 = deg;
        let s = sphere.amplitudes(if deg == 180.0 {
            -1.0
        } else {
            deg.to_radians().cos()
        });
        let s1 = s.s1.conj();
        let s2 = s.s2.conj();
        for (got, want) in [(s1.re, s1r), (s1.im, s1i), (s2.re, s2r), (s2.im, s2i)] {
            assert!(agrees(got, want, 6), "{deg} deg: {got} vs {want}");
        }
    }
}
