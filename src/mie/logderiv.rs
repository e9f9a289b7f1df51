//! The logarithmic derivative `D_n(z) = psi_n'(z) / psi_n(z)` of the Riccati-Bessel
//! function `psi_n(z) = z j_n(z)`, carried as the ratio
//!
//! `R_n(z) = psi_{n+1}(z) / psi_n(z)`, with `D_n(z) = (n+1)/z - R_n(z)`
//!
//! (from `psi_n' = (n+1)/z psi_n - psi_{n+1}`). For small `|z|`, `D_n ~ (n+1)/z` while
//! `R_n ~ z/(2n+3)`: the combinations the series needs, `m D_n(mx) - D_n(x) =
//! R_n(x) - m R_n(mx)`, then come without the cancellation of two `(n+1)/x` terms that
//! costs `1/x^2` in relative precision when `D_n` is stored (measured: g off by 1e-3 at
//! `x = 1e-6`).
//!
//! Method (Wiscombe 1979, NCAR/TN-140+STR, section 4; Lentz 1976, Appl. Opt. 15, 668):
//! the ratio at the highest order comes from a continued fraction, then the three-term
//! recurrence runs downward. Downward is stable for every `z`: `psi_n` is the minimal
//! solution above the turning point `n ~ |z|`, and below it the two solutions have
//! comparable size, so a start error never grows; the continued fraction makes the
//! start exact. This keeps `D_n` exact for large `|m| x` and large `Im(m) x`, where the
//! upward recurrence fails.

use num_complex::Complex64;

/// Convergence: successive approximants of the continued fraction agree to this
/// relative accuracy (below the double-precision epsilon, so the start is exact).
const CF_EPS: f64 = 1e-17;
/// Rescale the continued-fraction recurrence when values exceed this magnitude.
const CF_BIG: f64 = 1e30;
/// Hard limit on partial denominators; far more than any accepted `|z|` needs.
const CF_MAX_TERMS: usize = 100_000_000;
/// Partial denominators tried at the highest needed order before falling back to a
/// start above the turning point (see [`fill_ratios`]).
const CF_QUICK_LIMIT: usize = 64;

/// `psi_{n-1}(z) / psi_n(z)` for one order `n >= 1` from the continued fraction
///
/// `psi_{n-1}/psi_n = b_0 - 1/(b_1 - 1/(b_2 - ...))`, `b_k = (2n + 2k + 1)/z`,
///
/// which follows from the recurrence `psi_{n-1} + psi_{n+1} = (2n+1)/z psi_n` (Lentz
/// 1976 writes the same fraction with alternating signs). Returns the value and the
/// number of partial denominators used.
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
    wallis(n, recip(z), limit)
}

/// The arithmetic the continued fraction needs, so one implementation serves complex
/// `z = m x` and real `x` (where real arithmetic halves the cost).
trait CfNumber:
    Copy
    + std::ops::Mul<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<f64, Output = Self>
{
    const ZERO: Self;
    const ONE: Self;
    fn norm_sqr(self) -> f64;
    fn div(a: Self, b: Self) -> Self;
}

impl CfNumber for f64 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    fn norm_sqr(self) -> f64 {
        self * self
    }
    fn div(a: Self, b: Self) -> Self {
        a / b
    }
}

impl CfNumber for Complex64 {
    const ZERO: Self = Complex64::new(0.0, 0.0);
    const ONE: Self = Complex64::new(1.0, 0.0);
    fn norm_sqr(self) -> f64 {
        Complex64::norm_sqr(&self)
    }
    fn div(a: Self, b: Self) -> Self {
        div(a, b)
    }
}

/// `psi_{n-1}/psi_n` by the Wallis recurrences (see [`continued_fraction_limited`]),
/// given `1/z`.
fn wallis<T: CfNumber>(n: usize, inv_z: T, limit: usize) -> Option<(T, usize)> {
    let (mut a_prev, mut a) = (T::ONE, inv_z * (2 * n + 1) as f64);
    let (mut b_prev, mut b) = (T::ZERO, T::ONE);
    // Converged when |A_k|^2 |B_{k-1}|^2 > threshold = |det|^2 / CF_EPS^2.
    let mut threshold = 1.0 / (CF_EPS * CF_EPS);
    let mut hits = 0;
    // Two partial denominators per pass; the convergence and size tests run once per
    // pass (they cost as much as a step).
    let mut k = 1;
    while k < limit.max(2) {
        for kk in [k, k + 1] {
            let bk = inv_z * (2 * (n + kk) + 1) as f64;
            let a_next = bk * a - a_prev;
            let b_next = bk * b - b_prev;
            (a_prev, a, b_prev, b) = (a, a_next, b, b_next);
        }
        k += 2;
        let (na, nb) = (a.norm_sqr(), b.norm_sqr());
        if na * b_prev.norm_sqr() > threshold {
            // Two passes in a row, so a near-zero B in the oscillatory region cannot
            // fake convergence.
            hits += 1;
            if hits == 2 {
                return Some((T::div(a, b), k - 1));
            }
        } else {
            hits = 0;
        }
        let size = na.max(nb);
        if size > CF_BIG * CF_BIG {
            let s = 1.0 / size.sqrt();
            a = a * s;
            a_prev = a_prev * s;
            b = b * s;
            b_prev = b_prev * s;
            threshold *= s * s * s * s;
        }
    }
    None
}

/// Fill `out[n-1] = R_n(z) = psi_{n+1}(z) / psi_n(z)` for `n = 1..=out.len()`.
///
/// Steps:
/// 1. Start order. The continued fraction at `N + 1` (`N = out.len()`) converges in a
///    few dozen partial denominators when `N > |z|` or `Im z` is large, and is tried
///    first then; otherwise it would need about `|z| - N` of them, and it is cheaper to
///    start at `|z| + 4 |z|^(1/3) + 16`, past the turning region where the fraction
///    converges in a few dozen terms, and recur down: a recurrence step costs half a
///    fraction step.
/// 2. Downward recurrence `psi_{n-1} = (2n+1)/z psi_n - psi_{n+1}` in its linear form
///    (Miller's algorithm): the serial chain is one complex multiply-add per order, with
///    a rescaling whenever the values leave `[1e-100, 1e100]`. This is the recurrence
///    `R_{n-1} = 1 / ((2n+1)/z - R_n)` without its division on the chain; the ratios
///    for `n <= N` are formed from independent divisions that overlap in the pipeline.
pub fn fill_ratios(z: Complex64, out: &mut [Complex64]) {
    let n_max = out.len();
    if n_max == 0 {
        return;
    }
    let size = z.norm_sqr().sqrt();
    let quick = (n_max + 1) as f64 >= size || z.im.abs() >= 0.2 * size;
    let start = if quick {
        continued_fraction_limited(n_max + 1, z, CF_QUICK_LIMIT)
    } else {
        None
    };
    let (n_top, f_top) = match start {
        Some((f, _)) => (n_max + 1, f),
        None => {
            let n_top = (n_max + 1).max((size + 4.0 * size.cbrt()).ceil() as usize + 16);
            (n_top, continued_fraction(n_top, z).0)
        }
    };
    let inv_z = recip(z);
    let inv_z2 = inv_z * inv_z;
    // (hi, lo) = (psi_n, psi_{n-1}) unnormalised, starting at n = n_top with psi = 1.
    let mut hi = Complex64::new(1.0, 0.0);
    let mut lo = f_top;
    // Keep |hi|^2 + |lo|^2 inside [1e-200, 1e200] (a sum of squares: cheaper than a
    // NaN-aware max, and never small unless both values are).
    let rescale = |hi: &mut Complex64, lo: &mut Complex64| {
        let size = hi.norm_sqr() + lo.norm_sqr();
        if !(1e-200..=1e200).contains(&size) {
            let scale = 1.0 / size.sqrt();
            *hi *= scale;
            *lo *= scale;
        }
    };
    // Two orders at once, n -> n-2, with k_n = (2n-1)/z:
    //   psi_{n-2} = k_n psi_{n-1} - psi_n
    //   psi_{n-3} = (k_{n-1} k_n - 1) psi_{n-1} - k_{n-1} psi_n
    // Both depend only on (psi_n, psi_{n-1}), so the serial chain is one complex
    // multiply-add per two orders.
    let double = |n: usize, hi: Complex64, lo: Complex64| {
        let (k_n, k_n1) = (inv_z * (2 * n - 1) as f64, inv_z * (2 * n - 3) as f64);
        let c = inv_z2 * ((2 * n - 1) * (2 * n - 3)) as f64 - 1.0;
        (k_n * lo - hi, c * lo - k_n1 * hi)
    };
    let mut n = n_top;
    // Above the highest needed order: recur without output, down to n = N + 1.
    while n >= n_max + 3 {
        (hi, lo) = double(n, hi, lo);
        rescale(&mut hi, &mut lo);
        n -= 2;
    }
    if n == n_max + 2 {
        (hi, lo) = (lo, inv_z * (2 * n - 1) as f64 * lo - hi);
        n -= 1;
    }
    // At order n: R_{n-1} = psi_n / psi_{n-1} = hi / lo.
    while n >= 3 {
        out[n - 2] = div(hi, lo);
        let (p2, p3) = double(n, hi, lo);
        out[n - 3] = div(lo, p2);
        (hi, lo) = (p2, p3);
        rescale(&mut hi, &mut lo);
        n -= 2;
    }
    if n == 2 {
        out[0] = div(hi, lo);
    }
}

/// `psi_{n-1}(x) / psi_n(x)` for real `x` from the continued fraction (real arithmetic).
pub fn psi_ratio_real(n: usize, x: f64) -> f64 {
    wallis(n, 1.0 / x, CF_MAX_TERMS)
        .expect("continued fraction converges")
        .0
}

/// Real-argument version: `out[i] = R_k(x)` for `k = k_lo + i` (`k_lo >= 0`). Used for
/// `psi_n(x)` above the turning point, where `psi_{k+1} = psi_k R_k` replaces the
/// upward recurrence, which loses every digit there for small `x`.
pub fn fill_ratios_real(x: f64, k_lo: usize, out: &mut [f64]) {
    let len = out.len();
    if len == 0 {
        return;
    }
    let k_hi = k_lo + len - 1;
    // R_{k_hi} = psi_{k_hi+1} / psi_{k_hi} = 1 / (psi_{k_hi} / psi_{k_hi+1}).
    let inv_x = 1.0 / x;
    let (f, _) = wallis(k_hi + 1, inv_x, CF_MAX_TERMS).expect("continued fraction converges");
    let mut r = 1.0 / f;
    out[len - 1] = r;
    for i in (0..len - 1).rev() {
        // R_{k-1} = 1 / ((2k+1)/x - R_k) with k = k_lo + i + 1.
        let k = (k_lo + i + 1) as f64;
        r = 1.0 / ((2.0 * k + 1.0) * inv_x - r);
        out[i] = r;
    }
}

/// `R_n(z)` from `D_n` by upward recurrence `D_n = -n/z + 1/(n/z - D_{n-1})` from
/// `D_0 = cot z`. Kept only as a measured alternative: it is unstable for `n > |z|` and
/// for large `Im z` (Wiscombe 1979, section 4), and `R_n = (n+1)/z - D_n` cancels for
/// small `z`.
pub fn fill_ratios_upward(z: Complex64, out: &mut [Complex64]) {
    let inv_z = recip(z);
    let mut d = cot(z);
    for (i, slot) in out.iter_mut().enumerate() {
        let n_over_z = inv_z * (i + 1) as f64;
        d = recip(n_over_z - d) - n_over_z;
        *slot = inv_z * (i + 2) as f64 - d;
    }
}

/// `R_n(z)` by downward recurrence `R_{n-1} = 1/((2n+1)/z - R_n)` from `R = 0` at order
/// `max(N, |z|) + 15`, as Bohren & Huffman's BHMIE starts `D_n` (1983, appendix A).
/// Kept as a measured alternative.
pub fn fill_ratios_zero_start(z: Complex64, out: &mut [Complex64]) {
    let n_max = out.len();
    let n_start = n_max.max(z.norm().ceil() as usize) + 15;
    let inv_z = recip(z);
    let mut r = Complex64::new(0.0, 0.0);
    for n in (1..=n_start).rev() {
        // r holds R_n; compute R_{n-1}.
        if n <= n_max {
            out[n - 1] = r;
        }
        r = recip(inv_z * (2 * n + 1) as f64 - r);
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
    Complex64::new(
        (a.re * b.re + a.im * b.im) * s,
        (a.im * b.re - a.re * b.im) * s,
    )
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

    /// `psi_1` and `psi_2` from closed forms; below |z| = 0.5 the closed forms cancel,
    /// so the Taylor series of `z j_n(z)` (Abramowitz & Stegun 10.1.2) is used,
    /// truncated where the next term is below 1e-17 relative.
    fn psi12(z: Complex64) -> (Complex64, Complex64) {
        if z.norm() < 0.5 {
            let u = z * z;
            // z j_1 = z^2/3 (1 - u/10 + u^2/280 - u^3/15120 + u^4/1330560)
            let p1 = u / 3.0
                * (1.0
                    - u * (1.0 / 10.0 - u * (1.0 / 280.0 - u * (1.0 / 15120.0 - u / 1330560.0))));
            // z j_2 = z^3/15 (1 - u/14 + u^2/504 - u^3/33264 + u^4/3459456)
            let p2 = u * z / 15.0
                * (1.0
                    - u * (1.0 / 14.0 - u * (1.0 / 504.0 - u * (1.0 / 33264.0 - u / 3459456.0))));
            (p1, p2)
        } else {
            let p1 = z.sin() / z - z.cos();
            let p2 = (3.0 / (z * z) - 1.0) * z.sin() - 3.0 * z.cos() / z;
            (p1, p2)
        }
    }

    #[test]
    fn ratio_matches_closed_form() {
        for z in [
            Complex64::new(0.7, 0.0),
            Complex64::new(3.2, 0.4),
            Complex64::new(15.0, 15.0),
            Complex64::new(0.05, 1e-3),
            Complex64::new(1e-6, 0.0),
        ] {
            let (p1, p2) = psi12(z);
            let want = p2 / p1;
            let mut out = [Complex64::default(); 1];
            fill_ratios(z, &mut out);
            assert!(
                (out[0] - want).norm() <= 1e-13 * want.norm(),
                "z={z}: {} vs {want}",
                out[0]
            );
            // and the continued fraction at n = 2 gives psi_1/psi_2
            let (f, _) = continued_fraction(2, z);
            assert!((f.inv() - want).norm() <= 1e-13 * want.norm(), "z={z}");
        }
    }

    #[test]
    fn downward_recurrence_agrees_with_continued_fraction_at_every_order() {
        // Large |z| and large Im(z): the cases where the upward recurrence fails.
        for z in [
            Complex64::new(150.0, 1.5),
            Complex64::new(100.0, 100.0),
            Complex64::new(7.5, 0.0),
        ] {
            let mut out = vec![Complex64::default(); 200];
            fill_ratios(z, &mut out);
            for n in [1, 17, 99, 150, 200] {
                let want = continued_fraction(n + 1, z).0.inv();
                let got = out[n - 1];
                assert!(
                    (got - want).norm() <= 1e-12 * want.norm().max(1e-3),
                    "n={n} z={z}: {got} vs {want}"
                );
            }
        }
    }

    #[test]
    fn real_version_matches_complex_version() {
        let x = 37.0;
        let mut re = vec![0.0; 30];
        fill_ratios_real(x, 31, &mut re);
        let mut cx = vec![Complex64::default(); 60];
        fill_ratios(Complex64::new(x, 0.0), &mut cx);
        for (i, r) in re.iter().enumerate() {
            let want = cx[31 + i - 1].re;
            assert!(
                (r - want).abs() <= 1e-13 * want.abs(),
                "k={}: {r} vs {want}",
                31 + i
            );
        }
    }

    #[test]
    fn alternatives_agree_where_they_are_stable() {
        // Small Im z and n < |z|: upward and zero-start are fine there.
        let z = Complex64::new(40.0, 0.1);
        let n = 20;
        let (mut exact, mut up, mut zero) = (
            vec![Complex64::default(); n],
            vec![Complex64::default(); n],
            vec![Complex64::default(); n],
        );
        fill_ratios(z, &mut exact);
        fill_ratios_upward(z, &mut up);
        fill_ratios_zero_start(z, &mut zero);
        let mut worst_zero: f64 = 0.0;
        for k in 0..n {
            assert!(
                (up[k] - exact[k]).norm() < 1e-10 * exact[k].norm(),
                "upward k={k}"
            );
            worst_zero = worst_zero.max((zero[k] - exact[k]).norm() / exact[k].norm());
        }
        // BHMIE's zero start only 15 orders above |z| is not fully damped: it agrees to
        // about 9 digits here (measured 2e-9), which is why it is an alternative only.
        assert!(worst_zero < 1e-6, "zero start {worst_zero:e}");
    }
}
