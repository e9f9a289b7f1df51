//! How many terms of the Lorenz-Mie series to sum.
//!
//! For `n > x` the Riccati-Bessel function `psi_n(x)` decays faster than exponentially
//! while `chi_n(x)` grows, so `|a_n|, |b_n| ~ psi_n / chi_n` fall off super-exponentially
//! across a transition region of width `~x^(1/3)` (the Airy region of the Debye
//! expansion); the number of terms is therefore `x + c x^(1/3) + d`.
//!
//! Wiscombe (1980, "Improved Mie scattering algorithms", Appl. Opt. 19, 1505, eq. 1)
//! chose `c = 4.05`, `d = 2`. Measured here against longer sums (see
//! `tests/mie_invariants.rs::wiscombe_truncation_error_is_measured` and the chart
//! `plots/mie_convergence.svg`), that truncation leaves a relative error in `Q_ext` of
//! up to about 2e-10 (x = 50, m = 1.5 + 0.01i: the first omitted term `a_68` is 1e-9),
//! which misses a 1e-13 target. Requiring every omitted term to be below 1e-17 of the
//! sum needs `c` between 6.0 and 6.7 over `0.1 <= x <= 1e5` and `0.75 <= |m| <= 14`.
//! The default ([`crate::mie::Terms::Converged`]) therefore stops adaptively: it sums at least
//! Wiscombe's `N`, then continues until two consecutive terms are negligible, up to the
//! ceiling [`max_terms`] = `x + 7 x^(1/3) + 3`. The adaptive stop costs one comparison
//! per term and typically adds 2 to 10 per cent more terms than Wiscombe's `N`.
//! The internal index `|m| x` does not enter: the coefficients depend on the internal
//! field only through the bounded logarithmic derivative `D_n(m x)`.

/// Wiscombe's criterion `N = round(x + 4.05 x^(1/3) + 2)` (Wiscombe 1980, eq. 1).
pub fn wiscombe_terms(x: f64) -> usize {
    (x + 4.05 * x.cbrt() + 2.0).round().max(1.0) as usize
}

/// The most terms the adaptive default sums: `ceil(x + 7 x^(1/3) + 3)`. Every measured
/// case converged (terms below 1e-17 of the sum) before it; see the module docs.
pub fn max_terms(x: f64) -> usize {
    (x + 7.0 * x.cbrt() + 3.0).ceil() as usize
}

/// Relative size below which a term counts as negligible for the adaptive stop:
/// `(2n+1)(|a_n|_1 + |b_n|_1) < CONVERGED_REL * sum (2k+1)(|a_k|^2 + |b_k|^2)` (with
/// `|c|_1 = |Re c| + |Im c| >= |c|`, cheaper than the modulus), the right
/// side being `x^2 Q_sca / 2`, which bounds the term's share of `Q_ext`, `Q_sca` and
/// (with `g` bounded by 1) of `g Q_sca`.
pub const CONVERGED_REL: f64 = 1e-17;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wiscombe_terms_examples() {
        // x = 10: 10 + 4.05 * 2.154 + 2 = 20.73 -> 21.
        assert_eq!(wiscombe_terms(10.0), 21);
        // x = 1000: 1000 + 40.5 + 2 = 1042.5 -> 1043 (round half away from zero).
        assert_eq!(wiscombe_terms(1000.0), 1043);
        // Tiny spheres still get the dipole and quadrupole terms.
        assert_eq!(wiscombe_terms(1e-6), 2);
        assert_eq!(max_terms(1000.0), 1073);
    }
}
