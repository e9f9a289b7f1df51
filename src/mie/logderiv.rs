//! The logarithmic derivative `D_n(z) = psi_n'(z) / psi_n(z)` of the Riccati-Bessel
//! function `psi_n(z) = z j_n(z)`, for complex `z = m x`.
//!
//! Method (Wiscombe 1979, NCAR/TN-140+STR, section 4; Lentz 1976, Appl. Opt. 15, 668):
//! the value at the highest order is found from a continued fraction, then
//! `D_{n-1} = n/z - 1 / (D_n + n/z)` runs downward. The downward recurrence is stable
//! for every `z` because `psi_n` is the minimal solution of the three-term recurrence
//! above the turning point `n ~ |z|` and the two solutions have comparable size below
//! it, so a start error never grows; the continued fraction makes the start exact, so
//! nothing depends on starting "far enough" above `|z|`. This keeps `D_n` exact for
//! large `|m| x` and for large `Im(m) x`, where the upward recurrence fails.

use num_complex::Complex64;

/// Convergence: successive approximants of the continued fraction agree to this
/// relative accuracy (below the double-precision epsilon, so the start is exact).
const CF_EPS: f64 = 1e-17;
/// Rescale the continued-fraction recurrence when values exceed this magnitude.
const CF_BIG: f64 = 1e50;
/// Hard limit on partial denominators; far more than any accepted `|z|` needs.
const CF_MAX_TERMS: usize = 100_000_000;
/// Partial denominators tried at the highest needed order before falling back to a
/// start above the turning point (see [`fill_downward`]).
const CF_QUICK_LIMIT: usize = 64;

/// `D_n(z)` for one order `n >= 1` from the continued fraction
///
/// `psi_{n-1}/psi_n = b_0 - 1/(b_1 - 1/(b_2 - ...))`, `b_k = (2n + 2k + 1)/z`,
///
/// which follows from the recurrence `psi_{n-1} + psi_{n+1} = (2n+1)/z psi_n`, and
/// `D_n = psi_{n-1}/psi_n - n/z` (Lentz 1976 writes the same fraction with alternating
/// signs). Returns the value and the number of partial denominators used.
pub fn continued_fraction(n: usize, z: Complex64) -> (Complex64, usize) {
    continued_fraction_limited(n, z, CF_MAX_TERMS).expect("continued fraction converges")
}

/// The continued fraction with a limit on partial denominators: `None` if it has not
/// converged within `limit`.
///
/// Evaluated by the fundamental recurrences `A_k = b_k A_{k-1} - A_{k-2}`,
/// `B_k = b_k B_{k-1} - B_{k-2}` (Wallis), whose serial chain is one complex
/// multiply-add per term, rather than by the modified Lentz method, whose chain is two
/// complex divisions. Convergence is tested without dividing: since every partial
/// numerator is -1, the determinant `A_k B_{k-1} - A_{k-1} B_k` has modulus 1, so the
/// relative change between successive approximants is exactly `1/|A_k B_{k-1}|`.
/// `A` and `B` are rescaled together when large; the determinant's scale is tracked.
pub fn continued_fraction_limited(
    n: usize,
    z: Complex64,
    limit: usize,
) -> Option<(Complex64, usize)> {
    let inv_z = recip(z);
    let one = Complex64::new(1.0, 0.0);
    let (mut a_prev, mut a) = (one, inv_z * (2 * n + 1) as f64);
    let (mut b_prev, mut b) = (Complex64::new(0.0, 0.0), one);
    // Converged when |A_k|^2 |B_{k-1}|^2 > threshold = |det|^2 / CF_EPS^2.
    let mut threshold = 1.0 / (CF_EPS * CF_EPS);
    let mut hits = 0;
    for k in 1..=limit {
        let bk = inv_z * (2 * (n + k) + 1) as f64;
        let a_next = bk * a - a_prev;
        let b_next = bk * b - b_prev;
        (a_prev, a, b_prev, b) = (a, a_next, b, b_next);
        if a.norm_sqr() * b_prev.norm_sqr() > threshold {
            // Two in a row, so a near-zero B in the oscillatory region cannot fake it.
            hits += 1;
            if hits == 2 {
                return Some((div(a, b) - inv_z * n as f64, k));
            }
        } else {
            hits = 0;
        }
        let size = a.norm_sqr().max(b.norm_sqr());
        if size > CF_BIG * CF_BIG {
            let s = 1.0 / size.sqrt();
            a *= s;
            a_prev *= s;
            b *= s;
            b_prev *= s;
            threshold *= s * s * s * s;
        }
    }
    None
}

/// Fill `out[n-1] = D_n(z)` for `n = 1..=out.len()`.
///
/// Steps:
/// 1. Start order. The continued fraction at `N = out.len()` converges in a few
///    dozen partial denominators when `N > |z|` or `Im z` is large; otherwise it needs
///    about `|z| - N` of them, each costing two complex divisions in a serial chain, and
///    it is cheaper to start at `n_top = ceil(|z|) + 16`, above the turning point, and
///    recur down to `N`.
/// 2. Downward recurrence. `D_{n-1} = n/z - 1/(D_n + n/z)` is the recurrence
///    `psi_{n-1} = (2n+1)/z psi_n - psi_{n+1}` for the ratio `psi_{n-1}/psi_n`; it is run
///    in that linear form (Miller's algorithm), whose serial chain is one complex
///    multiply-add instead of a complex division, with a rescaling whenever the values
///    leave `[1e-100, 1e100]`. `D_n = psi_{n-1}/psi_n - n/z` is then formed for `n <= N`;
///    those divisions are independent of each other and overlap in the pipeline.
///    Rounding is the same as in the ratio form: the two are one recurrence.
pub fn fill_downward(z: Complex64, out: &mut [Complex64]) {
    let n_max = out.len();
    if n_max == 0 {
        return;
    }
    let (n_top, d_top) = match continued_fraction_limited(n_max, z, CF_QUICK_LIMIT) {
        Some((d, _)) => (n_max, d),
        None => {
            let n_top = n_max.max(z.norm().ceil() as usize + 16);
            (n_top, continued_fraction(n_top, z).0)
        }
    };
    let inv_z = recip(z);
    // (hi, lo) = (psi_n, psi_{n-1}) unnormalised, starting at n = n_top with psi = 1.
    let mut hi = Complex64::new(1.0, 0.0);
    let mut lo = d_top + inv_z * n_top as f64;
    // One step down: psi_{n-2} = (2n-1)/z psi_{n-1} - psi_n; rescale off the
    // critical path when the values leave [1e-100, 1e100].
    let step = |n: usize, hi: &mut Complex64, lo: &mut Complex64| {
        let next = inv_z * (2 * n - 1) as f64 * *lo - *hi;
        *hi = *lo;
        *lo = next;
        let size = hi.re.abs().max(hi.im.abs()).max(lo.re.abs().max(lo.im.abs()));
        if !(1e-100..=1e100).contains(&size) {
            let scale = 1.0 / size;
            *hi *= scale;
            *lo *= scale;
        }
    };
    // Above the highest needed order: recur without output.
    for n in (n_max + 1..=n_top).rev() {
        step(n, &mut hi, &mut lo);
    }
    for n in (1..=n_max).rev() {
        out[n - 1] = div(lo, hi) - inv_z * n as f64;
        if n > 1 {
            step(n, &mut hi, &mut lo);
        }
    }
}

/// `1 / z` with one real division (num-complex's `inv` divides twice).
#[inline(always)]
pub fn recip(z: Complex64) -> Complex64 {
    let s = 1.0 / z.norm_sqr();
    Complex64::new(z.re * s, -z.im * s)
}

/// `a / b` with one real division (no scaling: callers keep `|b|^2` in range).
#[inline(always)]
pub fn div(a: Complex64, b: Complex64) -> Complex64 {
    let s = 1.0 / b.norm_sqr();
    Complex64::new((a.re * b.re + a.im * b.im) * s, (a.im * b.re - a.re * b.im) * s)
}

/// Real-argument version: `out[i] = D_n(x)` for `n = n_lo + i`, `n_lo >= 1`, up to
/// `n_lo + out.len() - 1`. Used for `psi_n(x)` above the turning point, where it is
/// computed as a product of ratios rather than by the unstable upward recurrence.
pub fn fill_downward_real(x: f64, n_lo: usize, out: &mut [f64]) {
    let len = out.len();
    if len == 0 {
        return;
    }
    let n_hi = n_lo + len - 1;
    let (start, _) = continued_fraction(n_hi, Complex64::new(x, 0.0));
    let inv_x = 1.0 / x;
    let mut d = start.re;
    out[len - 1] = d;
    for i in (1..len).rev() {
        let n_over_x = (n_lo + i) as f64 * inv_x;
        d = n_over_x - 1.0 / (d + n_over_x);
        out[i - 1] = d;
    }
}

/// `D_n(z)` by upward recurrence `D_n = -n/z + 1/(n/z - D_{n-1})` from `D_0 = cot z`.
/// Kept only as a measured alternative: it is unstable for `n > |z|` and for large
/// `Im z` (Wiscombe 1979, section 4).
pub fn fill_upward(z: Complex64, out: &mut [Complex64]) {
    let inv_z = recip(z);
    let mut d = cot(z);
    for (i, slot) in out.iter_mut().enumerate() {
        let n_over_z = inv_z * (i + 1) as f64;
        d = (n_over_z - d).inv() - n_over_z;
        *slot = d;
    }
}

/// `D_n(z)` by downward recurrence from `D = 0` at order `max(N, |z|) + 15`, as in
/// Bohren & Huffman's BHMIE (1983, appendix A). Kept as a measured alternative.
pub fn fill_downward_zero_start(z: Complex64, out: &mut [Complex64]) {
    let n_max = out.len();
    let n_start = n_max.max(z.norm().ceil() as usize) + 15;
    let inv_z = recip(z);
    let mut d = Complex64::new(0.0, 0.0);
    for n in (2..=n_start).rev() {
        let n_over_z = inv_z * n as f64;
        d = n_over_z - (d + n_over_z).inv();
        if n - 1 <= n_max {
            out[n - 2] = d;
        }
    }
}

/// `cot z` without overflow for large `|Im z|`:
/// `cot(a + ib) = (sin 2a - i sinh 2b) / (cosh 2b - cos 2a)`.
fn cot(z: Complex64) -> Complex64 {
    let (a2, b2) = (2.0 * z.re, 2.0 * z.im);
    if b2.abs() > 40.0 {
        return Complex64::new(0.0, -b2.signum());
    }
    let den = b2.cosh() - a2.cos();
    Complex64::new(a2.sin() / den, -b2.sinh() / den)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `D_n(z)` from the closed forms `psi_0 = sin z`, `psi_1 = sin z / z - cos z`.
    /// Below |z| = 0.5 the closed form cancels, so `psi_1 = z j_1(z)` comes from its
    /// Taylor series `z^2/3 - z^4/30 + z^6/840 - z^8/45360 + z^10/3991680` (Abramowitz &
    /// Stegun 10.1.2), truncated where the next term is below 1e-17 relative.
    fn d1_closed_form(z: Complex64) -> Complex64 {
        let psi0 = z.sin();
        let psi1 = if z.norm() < 0.5 {
            let z2 = z * z;
            z2 * (1.0 / 3.0 - z2 * (1.0 / 30.0 - z2 * (1.0 / 840.0 - z2 * (1.0 / 45360.0 - z2 / 3991680.0))))
        } else {
            z.sin() / z - z.cos()
        };
        psi0 / psi1 - 1.0 / z
    }

    #[test]
    fn continued_fraction_matches_closed_form_d1() {
        for z in [
            Complex64::new(0.7, 0.0),
            Complex64::new(3.2, 0.4),
            Complex64::new(15.0, 15.0),
            Complex64::new(0.05, 1e-3),
        ] {
            let (d, _) = continued_fraction(1, z);
            let want = d1_closed_form(z);
            assert!((d - want).norm() <= 1e-13 * want.norm(), "z={z}: {d} vs {want}");
        }
    }

    #[test]
    fn downward_recurrence_agrees_with_continued_fraction_at_every_order() {
        // Large |z| and large Im(z): the cases where the upward recurrence fails.
        for z in [Complex64::new(150.0, 1.5), Complex64::new(100.0, 100.0), Complex64::new(7.5, 0.0)] {
            let mut out = vec![Complex64::default(); 200];
            fill_downward(z, &mut out);
            for n in [1, 17, 99, 150, 200] {
                let (cf, _) = continued_fraction(n, z);
                let got = out[n - 1];
                assert!((got - cf).norm() <= 1e-12 * cf.norm().max(1.0), "n={n} z={z}: {got} vs {cf}");
            }
        }
    }

    #[test]
    fn real_version_matches_complex_version() {
        let x = 37.0;
        let mut re = vec![0.0; 30];
        fill_downward_real(x, 31, &mut re);
        for (i, d) in re.iter().enumerate() {
            let (cf, _) = continued_fraction(31 + i, Complex64::new(x, 0.0));
            assert!((d - cf.re).abs() <= 1e-13 * cf.re.abs().max(1.0));
        }
    }
}
