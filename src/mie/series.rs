//! The Lorenz-Mie coefficients `a_n`, `b_n` and the efficiencies summed from them.

use num_complex::Complex64;

use super::error::MieError;
use super::logderiv;
use super::terms::{max_terms, wiscombe_terms, CONVERGED_REL};

/// Smallest and largest size parameter accepted. The validated domain (tests and
/// BENCHMARKS.md) is `1e-6 <= x <= 1e6`; the accepted range is wider because nothing
/// breaks there, but it is not covered by the reference tests.
pub const X_MIN: f64 = 1e-9;
/// See [`X_MIN`].
pub const X_MAX: f64 = 1e7;
/// Largest accepted `|Re m|` and `Im m` (validated up to 10).
pub const M_MAX: f64 = 1e3;

/// How `D_n(m x)` is computed. Only [`LogDerivative::Lentz`] is exact everywhere; the
/// others exist so their cost and error can be measured against it
/// (`microscatter plot mie-convergence`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LogDerivative {
    /// Continued fraction at the top order, then downward recurrence (default).
    #[default]
    Lentz,
    /// Upward recurrence from `D_0 = cot z`: cheap, but unstable once `n > |m x|` and for
    /// large `Im(m) x` (Wiscombe 1979, section 4).
    Upward,
    /// Downward recurrence started from `D = 0` at `max(N, |m x|) + 15` (the BHMIE
    /// program of Bohren & Huffman 1983, appendix A).
    ZeroStart,
}

/// How many terms to sum (see [`super::terms`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Terms {
    /// At least Wiscombe's `N`, then until the terms are negligible in double precision
    /// (default).
    #[default]
    Converged,
    /// Exactly Wiscombe's `N = x + 4.05 x^(1/3) + 2`, as MIEV0 and most codes sum.
    Wiscombe,
    /// Exactly this many terms (for convergence studies).
    Fixed(usize),
}

/// Options of the series evaluation. The defaults are the exact method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SeriesOptions {
    pub terms: Terms,
    pub log_derivative: LogDerivative,
}

/// Extinction, scattering, absorption and backscattering efficiencies (cross section
/// divided by the geometric cross section `pi r^2`) and the asymmetry parameter
/// `g = <cos theta>`.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Efficiencies {
    pub qext: f64,
    pub qsca: f64,
    pub qabs: f64,
    pub qback: f64,
    pub g: f64,
}

/// The coefficients `a_n`, `b_n` (`n = 1..=N`) of one sphere and its efficiencies.
#[derive(Debug, Clone, Default)]
pub struct MieSeries {
    pub(crate) m: Complex64,
    pub(crate) x: f64,
    pub(crate) a: Vec<Complex64>,
    pub(crate) b: Vec<Complex64>,
    pub(crate) efficiencies: Efficiencies,
}

impl MieSeries {
    /// Relative refractive index `m` (particle / host), `Im(m) >= 0` absorbing.
    pub fn m(&self) -> Complex64 {
        self.m
    }
    /// Size parameter `x = 2 pi r n_host / lambda_0`.
    pub fn x(&self) -> f64 {
        self.x
    }
    /// Number of terms summed.
    pub fn n_terms(&self) -> usize {
        self.a.len()
    }
    /// Electric multipole coefficients `a_1..a_N` (index 0 holds `a_1`).
    pub fn a(&self) -> &[Complex64] {
        &self.a
    }
    /// Magnetic multipole coefficients `b_1..b_N` (index 0 holds `b_1`).
    pub fn b(&self) -> &[Complex64] {
        &self.b
    }
    /// `Q_ext, Q_sca, Q_abs, Q_back, g`.
    pub fn efficiencies(&self) -> Efficiencies {
        self.efficiencies
    }
}

/// Check `m` and `x` against the accepted domain.
pub fn validate(m: Complex64, x: f64) -> Result<(), MieError> {
    if !m.re.is_finite() {
        return Err(MieError::NonFinite {
            field: "Re(m)",
            value: m.re,
        });
    }
    if !m.im.is_finite() {
        return Err(MieError::NonFinite {
            field: "Im(m)",
            value: m.im,
        });
    }
    if m.im < 0.0 {
        return Err(MieError::NegativeAbsorption { im: m.im });
    }
    if m.re <= 0.0 {
        return Err(MieError::NonPositiveRealIndex { re: m.re });
    }
    if !(x.is_finite() && x > 0.0) {
        return Err(MieError::InvalidSizeParameter { x });
    }
    if !(X_MIN..=X_MAX).contains(&x) {
        return Err(MieError::OutOfRange {
            field: "x",
            value: x,
            min: X_MIN,
            max: X_MAX,
        });
    }
    if m.re > M_MAX {
        return Err(MieError::OutOfRange {
            field: "Re(m)",
            value: m.re,
            min: 0.0,
            max: M_MAX,
        });
    }
    if m.im > M_MAX {
        return Err(MieError::OutOfRange {
            field: "Im(m)",
            value: m.im,
            min: 0.0,
            max: M_MAX,
        });
    }
    Ok(())
}

/// Reusable buffers for evaluating many spheres without allocating per sphere.
#[derive(Debug, Default, Clone)]
pub struct MieSolver {
    /// `R_n(m x) = psi_{n+1}(mx) / psi_n(mx)`, `n = 1..=N`.
    ratio_mx: Vec<Complex64>,
    /// `R_k(x)` for `k = n_osc..=N` (orders above the turning point).
    ratio_x: Vec<f64>,
    series: MieSeries,
}

impl MieSolver {
    pub fn new() -> Self {
        Self::default()
    }

    /// Evaluate the series for relative index `m` and size parameter `x` with the exact
    /// default method.
    pub fn solve(&mut self, m: Complex64, x: f64) -> Result<&MieSeries, MieError> {
        self.solve_with(m, x, SeriesOptions::default())
    }

    /// Evaluate the series with explicit options.
    pub fn solve_with(
        &mut self,
        m: Complex64,
        x: f64,
        options: SeriesOptions,
    ) -> Result<&MieSeries, MieError> {
        validate(m, x)?;
        // (orders prepared, order after which the sum may stop early)
        let (n_terms, stop_from) = match options.terms {
            Terms::Converged => (max_terms(x), wiscombe_terms(x)),
            Terms::Wiscombe => (wiscombe_terms(x), usize::MAX),
            Terms::Fixed(n) => (n.max(1), usize::MAX),
        };
        self.fill_ratios(m * x, n_terms, options.log_derivative);
        self.evaluate(m, x, n_terms, stop_from);
        Ok(&self.series)
    }

    /// Take the last result out of the solver.
    pub fn into_series(self) -> MieSeries {
        self.series
    }

    fn fill_ratios(&mut self, z: Complex64, n_terms: usize, method: LogDerivative) {
        self.ratio_mx.clear();
        self.ratio_mx.resize(n_terms, Complex64::default());
        match method {
            LogDerivative::Lentz => logderiv::fill_ratios(z, &mut self.ratio_mx),
            LogDerivative::Upward => logderiv::fill_ratios_upward(z, &mut self.ratio_mx),
            LogDerivative::ZeroStart => logderiv::fill_ratios_zero_start(z, &mut self.ratio_mx),
        }
    }

    /// The series proper. Per order `n`, with `D = D_n(m x)`:
    ///
    /// `a_n = P_a / (P_a - i Q_a)`, `P_a = (D/m + n/x) psi_n - psi_{n-1}`,
    /// `Q_a = (D/m + n/x) chi_n - chi_{n-1}` (Bohren & Huffman eq. 4.88 with
    /// `xi_n = psi_n - i chi_n`), and `b_n` likewise with `m D` for `D/m`.
    ///
    /// `psi_n(x)` comes from the upward recurrence while `n <= x`, where it oscillates
    /// and the recurrence is stable, and above that from `psi_n = psi_{n-1} R_{n-1}(x)`
    /// with the ratio `R_k = psi_{k+1}/psi_k` by downward recurrence. There `psi_n` is
    /// the minimal solution and the upward recurrence would lose all digits for small
    /// `x`; the numerators are then written without cancellation, with
    /// `D_n(z) = (n+1)/z - R_n(z)`:
    ///
    /// `P_a = psi_n [ (n+1)/x (1-m)(1+m)/m^2 - R_n(mx)/m + R_n(x) ]`,
    /// `P_b = psi_n [ R_n(x) - m R_n(mx) ]`.
    ///
    /// (The plain forms `psi_n (D/m - D_n(x))` cancel two terms of size `(n+1)/x` and
    /// lose `1/x^2` in relative precision: measured, g was off by 1e-3 at `x = 1e-6`.)
    /// `chi_n(x)` is the dominant solution and the upward recurrence is stable for it.
    ///
    /// Absorption is summed per term as `Re(a) - |a|^2 = -Im(P_a conj(Q_a)) / |P_a - i
    /// Q_a|^2`, exact and free of the cancellation in `Q_ext - Q_sca`; `Q_ext` is then
    /// `Q_sca + Q_abs`, which keeps full relative precision in the Rayleigh regime where
    /// `Re(a_1)` is a tiny difference. The optical theorem `Re S(0) = x^2 Q_ext / 4`
    /// (tested) checks the two routes against each other.
    fn evaluate(&mut self, m: Complex64, x: f64, n_terms: usize, stop_from: usize) {
        let inv_x = 1.0 / x;
        let inv_m = logderiv::recip(m);
        let inv_z = inv_m * inv_x;
        // (1 - m)(1 + m) / m^2 / x: exact for m near 1, where 1/m^2 - 1 would round.
        let contrast = (1.0 - m) * (1.0 + m) * inv_m * inv_m * inv_x;

        // Orders above the turning point use psi_n from ratios R_k(x), k >= n_osc.
        let n_osc = (x.floor() as usize).min(n_terms);
        self.ratio_x.clear();
        self.ratio_x.resize(n_terms - n_osc + 1, 0.0);
        logderiv::fill_ratios_real(x, n_osc, &mut self.ratio_x);

        let series = &mut self.series;
        series.m = m;
        series.x = x;
        series.a.clear();
        series.b.clear();
        series.a.reserve(n_terms);
        series.b.reserve(n_terms);

        let (sin_x, cos_x) = x.sin_cos();
        // psi_{n-2}, psi_{n-1}, chi_{n-2}, chi_{n-1}, starting at n = 1.
        let (mut psi_2, mut psi_1) = (cos_x, sin_x);
        let (mut chi_2, mut chi_1) = (-sin_x, cos_x);

        let mut sum_sca = 0.0;
        let mut sum_abs = 0.0;
        let mut sum_back = Complex64::default();
        let mut sum_g = 0.0;
        // a_{n-1}, b_{n-1} (zero before the first order) and 1/n.
        let (mut a_prev, mut b_prev) = (Complex64::default(), Complex64::default());
        let mut inv_n_next = 1.0;
        let mut sign = -1.0;
        let mut negligible = 0;

        for n in 1..=n_terms {
            let nf = n as f64;
            let n_x = nf * inv_x;
            let r_mx = self.ratio_mx[n - 1];
            let d = inv_z * (nf + 1.0) - r_mx;
            // D/m + n/x and m D + n/x
            let da = d * inv_m + n_x;
            let db = d * m + n_x;

            let chi = (2.0 * nf - 1.0) * inv_x * chi_1 - chi_2;
            let (psi, pa, pb) = if n <= n_osc {
                let psi = (2.0 * nf - 1.0) * inv_x * psi_1 - psi_2;
                (psi, da * psi - psi_1, db * psi - psi_1)
            } else {
                let psi = psi_1 * self.ratio_x[n - 1 - n_osc];
                let r_x = self.ratio_x[n - n_osc];
                let pa = (contrast * (nf + 1.0) - r_mx * inv_m + r_x) * psi;
                let pb = (r_x - m * r_mx) * psi;
                (psi, pa, pb)
            };
            let qa = da * chi - chi_1;
            let qb = db * chi - chi_1;
            let [(an, abs_a), (bn, abs_b)] = coefficients(pa, qa, pb, qb);

            // 1/n and 1/(n+1) give both weights of the asymmetry sum with one division:
            // (2n+1)/(n(n+1)) = 1/n + 1/(n+1) and (n-1)(n+1)/n = n - 1/n.
            let inv_n = inv_n_next;
            inv_n_next = 1.0 / (nf + 1.0);
            let two_n1 = 2.0 * nf + 1.0;
            sum_sca += two_n1 * (an.norm_sqr() + bn.norm_sqr());
            sum_abs += two_n1 * (abs_a + abs_b);
            sum_back += (an - bn) * (two_n1 * sign);
            sum_g += (inv_n + inv_n_next) * (an * bn.conj()).re
                + (nf - inv_n) * (a_prev * an.conj() + b_prev * bn.conj()).re;
            a_prev = an;
            b_prev = bn;
            sign = -sign;

            series.a.push(an);
            series.b.push(bn);
            psi_2 = psi_1;
            psi_1 = psi;
            chi_2 = chi_1;
            chi_1 = chi;

            // Adaptive stop: two consecutive negligible terms past Wiscombe's N.
            if n >= stop_from {
                let size = two_n1 * (an.norm() + bn.norm());
                if size < CONVERGED_REL * sum_sca {
                    negligible += 1;
                    if negligible == 2 {
                        break;
                    }
                } else {
                    negligible = 0;
                }
            }
        }

        let inv_x2 = inv_x * inv_x;
        let qsca = 2.0 * inv_x2 * sum_sca;
        let qabs = 2.0 * inv_x2 * sum_abs;
        series.efficiencies = Efficiencies {
            qext: qsca + qabs,
            qsca,
            qabs,
            qback: inv_x2 * sum_back.norm_sqr(),
            g: if sum_sca > 0.0 {
                2.0 * sum_g / sum_sca
            } else {
                0.0
            },
        };
    }
}

/// `a = P_a / (P_a - i Q_a)`, `b = P_b / (P_b - i Q_b)` and their absorption parts
/// `Re(c) - |c|^2 = -Im(P conj(Q)) / |P - i Q|^2`.
///
/// Both reciprocals come from one division, `1/(|d_a|^2 |d_b|^2)`. The product stays
/// far inside the double range over the accepted domain (at most about 1e160, for
/// `x = 1e-9` and `Re m -> 0`); if it ever left it, the separate divisions are used.
#[inline(always)]
fn coefficients(
    pa: Complex64,
    qa: Complex64,
    pb: Complex64,
    qb: Complex64,
) -> [(Complex64, f64); 2] {
    // P - i Q = (P.re + Q.im) + i (P.im - Q.re)
    let da = Complex64::new(pa.re + qa.im, pa.im - qa.re);
    let db = Complex64::new(pb.re + qb.im, pb.im - qb.re);
    let (na, nb) = (da.norm_sqr(), db.norm_sqr());
    let product = na * nb;
    let (inv_a, inv_b) = if product.is_normal() {
        let inv = 1.0 / product;
        (inv * nb, inv * na)
    } else {
        (1.0 / na, 1.0 / nb)
    };
    let one = |p: Complex64, q: Complex64, d: Complex64, inv: f64| {
        (p * d.conj() * inv, -(p * q.conj()).im * inv)
    };
    [one(pa, qa, da, inv_a), one(pb, qb, db, inv_b)]
}

/// Evaluate one sphere with the exact default method.
///
/// `m` is the relative refractive index (particle over host) with `Im(m) >= 0`
/// absorbing; `x = 2 pi r n_host / lambda_0` the size parameter.
pub fn mie(m: Complex64, x: f64) -> Result<MieSeries, MieError> {
    let mut solver = MieSolver::new();
    solver.solve(m, x)?;
    Ok(solver.into_series())
}
