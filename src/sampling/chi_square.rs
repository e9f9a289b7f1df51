//! Chi-square goodness-of-fit test of a sampler of directions against its pdf.
//!
//! Every sampler in the crate (phase functions now, BSDFs later) is checked the same way:
//! draw `n` directions with the sampler, histogram them on a grid over
//! `(cos theta, phi)`, integrate the claimed pdf over each bin to get the expected
//! counts, and compare with Pearson's statistic `X^2 = sum (O - E)^2 / E`. Under the
//! null hypothesis (the sampler draws from the pdf) `X^2` follows a chi-square
//! distribution with `cells - 1` degrees of freedom, and the p-value is
//! `Q((cells - 1)/2, X^2/2)` ([`super::gamma::chi_square_sf`]). This follows the test
//! of Mitsuba (`mitsuba/python/chi2.py`) and pbrt-v3's `bsdfs` tests, in our own code:
//!
//! - **Domain and frame.** Directions are given in spherical coordinates about the
//!   frame's `n` axis ([`super::frame`]): `cos_theta` in `[-1, 1]` for
//!   [`Domain::Sphere`] (phase functions, `n` = incident propagation direction) or
//!   `[0, 1]` for [`Domain::Hemisphere`] (BSDFs, `n` = shading normal); `phi` in
//!   radians, any value (wrapped into `[0, 2 pi)`). The pdf is a density per steradian
//!   with respect to `dOmega = d(cos theta) d(phi)`.
//! - **Bins.** `theta_bins x phi_bins`, uniform in `phi`; in `theta` uniform in
//!   `cos theta` (equal solid angle, the default), uniform in angle, or of equal
//!   probability under the pdf ([`ThetaBinning`]): the last is the one to use for
//!   strongly peaked pdfs, whose peak would otherwise sit inside one bin. The edges
//!   depend only on the pdf, never on the samples, so the test stays valid.
//! - **Expected counts** by adaptive tensor-product Gauss-Lobatto quadrature of the pdf
//!   over each bin (9x9 points including the cell's edges; the cell whose estimate
//!   changes most when halved is split, along `cos theta` or `phi`, until the changes sum
//!   to below 1e-9 of the bin's probability or 1e-14, or 512 cells), so quadrature
//!   error is far below the statistical resolution of any feasible sample count; a pdf
//!   discontinuous along a curve (a BSDF's critical angle) converges linearly and may
//!   stop at the cell limit, with its error estimate reported
//!   ([`ChiSquareResult::quadrature_error`], ~1e-10 for the BSDF tests; the counts need
//!   only be far more accurate than the `1/sqrt(E)` a cell resolves;
//!   [`ChiSquareTest::with_quadrature`] loosens both limits for piecewise-constant pdfs).
//! - **Missing samples.** A sampler may return `None` (no direction, e.g. a BSDF sample
//!   below the horizon); such samples, and samples outside the domain, form one extra
//!   cell whose expected count is `n (1 - int pdf dOmega)`, so a pdf that integrates to
//!   less than 1 over the domain must be matched by samples that fail equally often.
//! - **Small cells.** Bins with expected count below `min_expected` (default 5, the
//!   usual validity condition of the chi-square approximation) are pooled in order of
//!   increasing expected count into cells of at least `min_expected`, as Mitsuba does.
//!   Pooling would hide samples where the pdf is (nearly) zero, so each small bin is
//!   also tested on its own: observing `O` or more where `E` was expected must not be
//!   less likely than the significance level (Poisson upper tail
//!   [`super::gamma::poisson_upper_tail`], Bonferroni-corrected over the small bins).
//! - **Significance.** Default 0.01. When a test suite runs `k` such tests, the
//!   per-test level is Šidák-corrected, `1 - (1 - alpha)^(1/k)`, so the chance that a
//!   correct sampler fails anywhere in the suite stays `alpha`
//!   ([`ChiSquareTest::with_test_count`]). The tests are deterministic for a given seed.
//!
//! A failing test returns a readable report ([`ChiSquareResult::report`]): the
//! statistic, the cells that contribute most with their observed and expected counts,
//! and any hard problems (non-finite samples, negative pdf, samples where the pdf is
//! zero).

use std::collections::BinaryHeap;
use std::f64::consts::{PI, TAU};
use std::fmt;

use super::frame::SphericalCoords;
use super::gamma::{chi_square_sf, poisson_upper_tail};
use super::rng::Pcg32;

/// The set of directions the sampler covers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Domain {
    /// All directions: `cos theta` in `[-1, 1]`.
    #[default]
    Sphere,
    /// The upper hemisphere about `n`: `cos theta` in `[0, 1]`.
    Hemisphere,
}

impl Domain {
    /// Smallest `cos theta` of the domain.
    pub fn min_cos_theta(self) -> f64 {
        match self {
            Domain::Sphere => -1.0,
            Domain::Hemisphere => 0.0,
        }
    }

    /// Largest polar angle `theta` of the domain, in radians.
    pub fn max_theta(self) -> f64 {
        match self {
            Domain::Sphere => PI,
            Domain::Hemisphere => 0.5 * PI,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Domain::Sphere => "sphere",
            Domain::Hemisphere => "hemisphere",
        }
    }
}

/// How the polar angle is cut into bins.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ThetaBinning {
    /// Uniform in `cos theta`: every bin has the same solid angle.
    #[default]
    UniformCosine,
    /// Uniform in `theta`: finer solid angle near the poles.
    UniformAngle,
    /// Each `theta` band holds the same probability under the pdf (edges bracketed on a
    /// fine grid of the pdf's marginal in `theta`, then bisected). For strongly peaked pdfs
    /// (Henyey-Greenstein with `|g| > 0.9`, Mie phase functions, glossy BSDFs).
    EqualProbability,
}

/// Configuration of a chi-square test; see the [module documentation](self).
#[derive(Debug, Clone, PartialEq)]
pub struct ChiSquareTest {
    theta_bins: usize,
    phi_bins: usize,
    domain: Domain,
    binning: ThetaBinning,
    min_expected: f64,
    significance: f64,
    test_count: usize,
    quadrature_tolerance: f64,
    quadrature_cells: usize,
}

/// One cell of the comparison, as shown in the failure report.
#[derive(Debug, Clone, PartialEq)]
pub struct CellReport {
    /// Which bins the cell covers, in words (angles in degrees).
    pub description: String,
    pub observed: u64,
    pub expected: f64,
    /// `(observed - expected)^2 / expected`.
    pub contribution: f64,
}

/// The outcome of [`ChiSquareTest::run`].
#[derive(Debug, Clone, PartialEq)]
pub struct ChiSquareResult {
    /// Pearson's `X^2` over the pooled cells.
    pub statistic: f64,
    /// Degrees of freedom, `cells - 1`.
    pub dof: usize,
    /// `Pr(X^2_dof >= statistic)`.
    pub p_value: f64,
    /// The significance level requested, before the Šidák correction.
    pub significance: f64,
    /// The per-test level the p-value is compared with (after the Šidák correction).
    pub per_test_significance: f64,
    pub n_samples: usize,
    /// Samples for which the sampler returned `None`.
    pub n_none: usize,
    /// Finite samples outside the domain (counted with the `None` samples).
    pub n_outside: usize,
    /// Samples with a non-finite coordinate or `|cos theta| > 1 + 1e-9` (a hard failure).
    pub n_invalid: usize,
    /// `int pdf dOmega` over the domain (quadrature).
    pub pdf_integral: f64,
    /// Estimated absolute error of the quadrature, summed over the bins (of
    /// `pdf_integral`; the expected counts' errors are `n_samples` times their share).
    pub quadrature_error: f64,
    /// Number of cells after pooling (including the cell of missing samples).
    pub cells: usize,
    /// Number of bins merged into pooled cells.
    pub pooled_bins: usize,
    /// Bin edges in `theta`, degrees, ascending from the pole (`theta_bins + 1` values).
    pub theta_edges_deg: Vec<f64>,
    pub phi_bins: usize,
    /// Observed counts per bin, `theta`-major: index `i_theta * phi_bins + i_phi`.
    pub observed: Vec<u64>,
    /// Expected counts per bin, same layout.
    pub expected: Vec<f64>,
    /// The cells contributing most to the statistic, largest first (at most 10).
    pub worst: Vec<CellReport>,
    /// Hard failures that fail the test whatever the p-value.
    pub problems: Vec<String>,
    /// Bins whose quadrature stopped at the cell limit before its tolerance (a pdf
    /// discontinuous along a curve converges only linearly); a warning, not a failure:
    /// [`ChiSquareResult::quadrature_error`] says how large the error is.
    pub unconverged_bins: usize,
    domain: Domain,
}

impl ChiSquareResult {
    /// `true` if there are no hard problems and `p_value >= per_test_significance`.
    pub fn passed(&self) -> bool {
        self.problems.is_empty() && self.p_value >= self.per_test_significance
    }

    /// A multi-line human-readable summary: verdict, statistic, sample accounting, the
    /// worst cells (observed against expected) and the problems.
    pub fn report(&self) -> String {
        self.to_string()
    }
}

impl fmt::Display for ChiSquareResult {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let verdict = if self.passed() { "passed" } else { "FAILED" };
        writeln!(
            f,
            "chi-square test {verdict}: X^2 = {:.2} with {} dof, p-value {:.3e} \
             (per-test significance {:.3e}, from {} with Sidak correction)",
            self.statistic, self.dof, self.p_value, self.per_test_significance, self.significance
        )?;
        writeln!(
            f,
            "{} samples: {} none, {} outside the {}, {} invalid; pdf integrates to {:.9} \
             (quadrature error {:.1e}) over the {}; {} bins ({} x {}) -> {} cells ({} bins \
             pooled)",
            self.n_samples,
            self.n_none,
            self.n_outside,
            self.domain.name(),
            self.n_invalid,
            self.pdf_integral,
            self.quadrature_error,
            self.domain.name(),
            self.observed.len(),
            self.theta_edges_deg.len() - 1,
            self.phi_bins,
            self.cells,
            self.pooled_bins
        )?;
        if self.unconverged_bins > 0 {
            writeln!(
                f,
                "warning: quadrature of {} bins stopped at the cell limit",
                self.unconverged_bins
            )?;
        }
        writeln!(f, "largest contributions (observed vs expected):")?;
        for c in &self.worst {
            writeln!(
                f,
                "  {}: {} vs {:.1}  ((O-E)^2/E = {:.2})",
                c.description, c.observed, c.expected, c.contribution
            )?;
        }
        if !self.problems.is_empty() {
            writeln!(f, "problems:")?;
            for p in &self.problems {
                writeln!(f, "  - {p}")?;
            }
        }
        Ok(())
    }
}

impl ChiSquareTest {
    /// A test on the sphere with `theta_bins x phi_bins` bins, uniform in `cos theta`,
    /// significance 0.01, one test, cells pooled below an expected count of 5.
    ///
    /// Panics if either count is zero.
    pub fn new(theta_bins: usize, phi_bins: usize) -> Self {
        assert!(
            theta_bins > 0 && phi_bins > 0,
            "ChiSquareTest: theta_bins ({theta_bins}) and phi_bins ({phi_bins}) must be > 0"
        );
        ChiSquareTest {
            theta_bins,
            phi_bins,
            domain: Domain::Sphere,
            binning: ThetaBinning::UniformCosine,
            min_expected: 5.0,
            significance: 0.01,
            test_count: 1,
            quadrature_tolerance: REL_TOL,
            quadrature_cells: MAX_CELLS,
        }
    }

    /// Sphere or hemisphere.
    pub fn with_domain(mut self, domain: Domain) -> Self {
        self.domain = domain;
        self
    }

    /// How `theta` is binned.
    pub fn with_theta_binning(mut self, binning: ThetaBinning) -> Self {
        self.binning = binning;
        self
    }

    /// Significance level `alpha` in `(0, 1)` of the whole suite (default 0.01).
    pub fn with_significance(mut self, alpha: f64) -> Self {
        assert!(
            alpha > 0.0 && alpha < 1.0,
            "ChiSquareTest: significance is {alpha}, but it must be in (0, 1)"
        );
        self.significance = alpha;
        self
    }

    /// The number `k >= 1` of tests in the suite, for the Šidák correction.
    pub fn with_test_count(mut self, k: usize) -> Self {
        self.test_count = k.max(1);
        self
    }

    /// Bins with fewer expected samples than this are pooled (default 5).
    pub fn with_min_expected(mut self, min_expected: f64) -> Self {
        assert!(
            min_expected > 0.0,
            "ChiSquareTest: min_expected is {min_expected}, but it must be > 0"
        );
        self.min_expected = min_expected;
        self
    }

    /// How accurately each bin's expected probability is integrated: to `rel_tol`
    /// relative (default 1e-9), with at most `max_cells` cells per bin (default 512).
    /// A piecewise-constant pdf (a tabulated sampler) is discontinuous along curves
    /// that cross the bins, where the adaptive quadrature converges only linearly and
    /// would spend its full 512 cells on every bin; a looser limit (1e-5, 32 cells)
    /// keeps the errors of the counts ([`ChiSquareResult::quadrature_error`] times the
    /// sample count, spread over the bins) far below the `sqrt(E)` a bin resolves, at
    /// a tenth of the cost.
    ///
    /// Panics unless `0 < rel_tol < 1e-3` and `max_cells >= 1`.
    pub fn with_quadrature(mut self, rel_tol: f64, max_cells: usize) -> Self {
        assert!(
            rel_tol > 0.0 && rel_tol < 1e-3 && max_cells >= 1,
            "ChiSquareTest: quadrature tolerance {rel_tol} must be in (0, 1e-3) and the cell \
             limit {max_cells} at least 1"
        );
        self.quadrature_tolerance = rel_tol;
        self.quadrature_cells = max_cells;
        self
    }

    /// The Šidák-corrected per-test level `1 - (1 - alpha)^(1/k)`.
    pub fn per_test_significance(&self) -> f64 {
        -((-self.significance).ln_1p() / self.test_count as f64).exp_m1()
    }

    /// Run the test.
    ///
    /// - `sample(u)` maps two uniforms in `[0, 1)` (from [`Pcg32`] seeded with `seed`)
    ///   to a direction in spherical coordinates about `n`, or `None` if the sampler
    ///   produces no direction.
    /// - `pdf(cos_theta, phi)` is the density (per steradian) the sampler claims, for
    ///   `cos_theta` in the domain and `phi` in `[0, 2 pi]`.
    /// - `n_samples` directions are drawn; ~1e5..1e7 is typical (expected counts per bin
    ///   should mostly exceed `min_expected`).
    pub fn run<S, P>(&self, mut sample: S, pdf: P, n_samples: usize, seed: u64) -> ChiSquareResult
    where
        S: FnMut([f64; 2]) -> Option<SphericalCoords>,
        P: Fn(f64, f64) -> f64,
    {
        let mut problems = Vec::new();
        let integrator = CellIntegrator::new();
        let checked_pdf = |mu: f64, phi: f64| {
            let p = pdf(mu, phi);
            if p.is_finite() && p >= 0.0 {
                p
            } else {
                f64::NAN
            }
        };

        // Bin edges, from the pole down, in theta (degrees, for reports) and cos theta.
        let mu_edges = self.mu_edges(&integrator, &checked_pdf);
        let theta_edges_deg: Vec<f64> = mu_edges.iter().map(|m| m.acos().to_degrees()).collect();
        let phi_width = TAU / self.phi_bins as f64;

        // Expected probabilities.
        let n_bins = self.theta_bins * self.phi_bins;
        let mut probability = vec![0.0; n_bins];
        let mut unconverged_bins = 0;
        let mut quadrature_error = 0.0;
        let mut bad_pdf = false;
        for i in 0..self.theta_bins {
            for j in 0..self.phi_bins {
                let cell = Cell {
                    mu0: mu_edges[i + 1],
                    mu1: mu_edges[i],
                    phi0: j as f64 * phi_width,
                    phi1: (j + 1) as f64 * phi_width,
                };
                let integral = integrator.integrate_with_limit(
                    &checked_pdf,
                    cell,
                    self.quadrature_tolerance,
                    ABS_TOL,
                    self.quadrature_cells,
                );
                if integral.value.is_nan() {
                    bad_pdf = true;
                }
                unconverged_bins += usize::from(!integral.converged);
                quadrature_error += integral.error;
                probability[i * self.phi_bins + j] = integral.value;
            }
        }
        if bad_pdf {
            problems.push("the pdf returned a negative or non-finite value".to_string());
        }
        let pdf_integral: f64 = probability.iter().sum();
        if pdf_integral > 1.0 + 1e-6f64.max(2.0 * quadrature_error) {
            problems.push(format!(
                "the pdf integrates to {pdf_integral:.9} > 1 over the {}",
                self.domain.name()
            ));
        }

        // Histogram of the samples.
        let mut observed = vec![0u64; n_bins];
        let (mut n_none, mut n_outside, mut n_invalid) = (0usize, 0usize, 0usize);
        let mut first_invalid = None;
        let mut rng = Pcg32::new(seed, CHI_SQUARE_STREAM);
        let interior_edges = &mu_edges[1..self.theta_bins];
        let min_mu = self.domain.min_cos_theta();
        for _ in 0..n_samples {
            let Some(coords) = sample(rng.next_2d()) else {
                n_none += 1;
                continue;
            };
            let SphericalCoords { cos_theta, phi } = coords;
            if !cos_theta.is_finite() || !phi.is_finite() || cos_theta.abs() > 1.0 + 1e-9 {
                n_invalid += 1;
                first_invalid.get_or_insert(coords);
                continue;
            }
            let mu = cos_theta.clamp(-1.0, 1.0);
            if mu < min_mu {
                n_outside += 1;
                continue;
            }
            // Edges descend in mu: the bin index is the number of interior edges >= mu.
            let i = interior_edges.partition_point(|&e| e >= mu);
            let wrapped = phi.rem_euclid(TAU);
            let j = ((wrapped / phi_width) as usize).min(self.phi_bins - 1);
            observed[i * self.phi_bins + j] += 1;
        }
        if let Some(c) = first_invalid {
            problems.push(format!(
                "{n_invalid} samples are not directions (first: cos_theta = {}, phi = {})",
                c.cos_theta, c.phi
            ));
        }

        // Cells: every bin, plus the cell of missing samples.
        let n = n_samples as f64;
        let mut cells: Vec<RawCell> = (0..n_bins)
            .map(|k| RawCell {
                observed: observed[k],
                expected: n * probability[k],
                bin: Some(k),
            })
            .collect();
        cells.push(RawCell {
            observed: (n_none + n_outside) as u64,
            expected: n * (1.0 - pdf_integral).max(0.0),
            bin: None,
        });
        let expected: Vec<f64> = cells[..n_bins].iter().map(|c| c.expected).collect();
        let per_test = self.per_test_significance();
        let describe = |bin: Option<usize>| -> String {
            match bin {
                None => "no sample / outside the domain".to_string(),
                Some(k) => {
                    let (i, j) = (k / self.phi_bins, k % self.phi_bins);
                    format!(
                        "theta {:.3}-{:.3} deg, phi {:.1}-{:.1} deg",
                        theta_edges_deg[i],
                        theta_edges_deg[i + 1],
                        (j as f64 * phi_width).to_degrees(),
                        ((j + 1) as f64 * phi_width).to_degrees()
                    )
                }
            }
        };

        // Small cells one by one: a Poisson tail test, Bonferroni over the small cells.
        let small: Vec<&RawCell> = cells
            .iter()
            .filter(|c| c.expected < self.min_expected)
            .collect();
        if !small.is_empty() {
            let level = per_test / small.len() as f64;
            let mut flagged: Vec<(f64, &RawCell)> = small
                .iter()
                .filter(|c| c.observed as f64 > c.expected)
                .map(|c| (poisson_upper_tail(c.observed, c.expected), *c))
                .filter(|(tail, _)| *tail < level)
                .collect();
            flagged.sort_by(|a, b| a.0.total_cmp(&b.0));
            for (tail, c) in flagged.iter().take(5) {
                problems.push(format!(
                    "{}: observed {} where {:.3e} were expected (Poisson tail {:.2e} < {:.2e})",
                    describe(c.bin),
                    c.observed,
                    c.expected,
                    tail,
                    level
                ));
            }
            if flagged.len() > 5 {
                problems.push(format!("... and {} more such cells", flagged.len() - 5));
            }
        }

        // Pool small cells in order of increasing expected count.
        let (pooled, pooled_bins) = pool(cells, self.min_expected);
        let mut statistic = 0.0;
        let mut contributions: Vec<CellReport> = Vec::with_capacity(pooled.len());
        for c in &pooled {
            let d = c.observed as f64 - c.expected;
            let contribution = d * d / c.expected;
            statistic += contribution;
            let description = if c.members.len() == 1 {
                describe(c.members[0])
            } else {
                format!(
                    "{} pooled bins (first: {})",
                    c.members.len(),
                    describe(c.members[0])
                )
            };
            contributions.push(CellReport {
                description,
                observed: c.observed,
                expected: c.expected,
                contribution,
            });
        }
        contributions.sort_by(|a, b| b.contribution.total_cmp(&a.contribution));
        contributions.truncate(10);
        let dof = pooled.len().saturating_sub(1);
        let p_value = if dof == 0 {
            problems.push(format!(
                "only {} cell(s) with an expected count >= {}: too few samples or bins",
                pooled.len(),
                self.min_expected
            ));
            f64::NAN
        } else {
            chi_square_sf(statistic, dof)
        };

        ChiSquareResult {
            statistic,
            dof,
            p_value,
            significance: self.significance,
            per_test_significance: per_test,
            n_samples,
            n_none,
            n_outside,
            n_invalid,
            pdf_integral,
            quadrature_error,
            cells: pooled.len(),
            pooled_bins,
            theta_edges_deg,
            phi_bins: self.phi_bins,
            observed,
            expected,
            worst: contributions,
            problems,
            unconverged_bins,
            domain: self.domain,
        }
    }

    /// `cos theta` of the theta-bin edges, descending from 1 (`theta_bins + 1` values,
    /// the ends exact).
    fn mu_edges(&self, integrator: &CellIntegrator, pdf: &impl Fn(f64, f64) -> f64) -> Vec<f64> {
        let nt = self.theta_bins;
        let min_mu = self.domain.min_cos_theta();
        let max_theta = self.domain.max_theta();
        let mut edges: Vec<f64> = match self.binning {
            ThetaBinning::UniformCosine => (0..=nt)
                .map(|i| 1.0 - (1.0 - min_mu) * i as f64 / nt as f64)
                .collect(),
            ThetaBinning::UniformAngle => (0..=nt)
                .map(|i| (max_theta * i as f64 / nt as f64).cos())
                .collect(),
            ThetaBinning::EqualProbability => {
                equal_probability_edges(integrator, pdf, nt, max_theta)
            }
        };
        edges[0] = 1.0;
        edges[nt] = min_mu;
        edges
    }
}

/// Samples of the chi-square test come from this PCG32 stream.
const CHI_SQUARE_STREAM: u64 = 0x6368_6932; // "chi2"

/// Quadrature tolerances of the expected probabilities (see the module docs).
const REL_TOL: f64 = 1e-9;
const ABS_TOL: f64 = 1e-14;

/// Sub-bands per theta bin in which [`equal_probability_edges`] brackets each edge.
const SUB_BANDS: usize = 8;

/// Edges (as cos theta, descending) that cut the pdf's marginal in theta into `nt`
/// bands of equal probability.
///
/// The marginal is integrated on `SUB_BANDS * nt` sub-bands uniform in theta (each to
/// 1e-7 relative, over all azimuths), its cumulative sum brackets every edge in one
/// sub-band, and bisection within that sub-band (on the integral from the sub-band's
/// start) places it to 1e-3 of a bin's share (the edges need not be exact: they only
/// have to be fixed before sampling). (The previous version bisected over the
/// whole remaining range on band integrals to 1e-6, after a total over the whole
/// domain in one adaptive integral: that total missed a cap of 2 degrees about the
/// pole, and then the bins silently fell back to uniform angle.)
fn equal_probability_edges(
    integrator: &CellIntegrator,
    pdf: &impl Fn(f64, f64) -> f64,
    nt: usize,
    max_theta: f64,
) -> Vec<f64> {
    // Probability between polar angles a < b over all azimuths.
    let band = |a: f64, b: f64| {
        let v = integrator
            .integrate(
                pdf,
                Cell {
                    mu0: b.cos(),
                    mu1: a.cos(),
                    phi0: 0.0,
                    phi1: TAU,
                },
                1e-7,
                1e-15,
            )
            .value;
        if v.is_finite() {
            v.max(0.0)
        } else {
            0.0
        }
    };
    let n_sub = SUB_BANDS * nt;
    let sub: Vec<f64> = (0..=n_sub)
        .map(|k| max_theta * k as f64 / n_sub as f64)
        .collect();
    let mut cdf = vec![0.0; n_sub + 1];
    for k in 0..n_sub {
        cdf[k + 1] = cdf[k] + band(sub[k], sub[k + 1]);
    }
    let total = cdf[n_sub];
    let mut edges = Vec::with_capacity(nt + 1);
    edges.push(1.0);
    if total.is_nan() || total <= 0.0 {
        // No mass to equalise: fall back to uniform angle.
        edges.extend((1..=nt).map(|i| (max_theta * i as f64 / nt as f64).cos()));
        return edges;
    }
    let share = total / nt as f64;
    for k in 1..nt {
        let target = share * k as f64;
        // The sub-band [sub[j], sub[j + 1]] with cdf[j] < target <= cdf[j + 1].
        let j = (cdf.partition_point(|&c| c < target).max(1) - 1).min(n_sub - 1);
        let need = target - cdf[j];
        let (mut lo, mut hi) = (sub[j], sub[j + 1]);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            let mass = band(sub[j], mid);
            if (mass - need).abs() < 1e-3 * share || !(mid > lo && mid < hi) {
                lo = mid;
                hi = mid;
                break;
            }
            if mass < need {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        edges.push((0.5 * (lo + hi)).cos());
    }
    edges.push(max_theta.cos());
    // Rounding could produce equal edges: keep them descending.
    for k in 1..edges.len() {
        if edges[k] > edges[k - 1] {
            edges[k] = edges[k - 1];
        }
    }
    edges
}

/// A rectangle in `(cos theta, phi)`.
#[derive(Debug, Clone, Copy)]
struct Cell {
    mu0: f64,
    mu1: f64,
    phi0: f64,
    phi1: f64,
}

struct Integral {
    value: f64,
    /// Estimated absolute error (the sum over the final cells of how much splitting them
    /// changed the estimate).
    error: f64,
    converged: bool,
}

/// Gauss-Lobatto points per axis and cell (exact to degree 15; the ends of the interval
/// are nodes).
const POINTS: usize = 9;
/// Cells per integral before giving up (the estimate is returned, flagged unconverged).
const MAX_CELLS: usize = 512;

/// The `n`-point Gauss-Lobatto rule on `[-1, 1]`: nodes `-1, 1` and the roots of
/// `P'_{n-1}`, weights `2 / (n (n - 1) P_{n-1}(x)^2)` (Newton on the Legendre
/// recurrence from the Chebyshev-Lobatto points).
fn gauss_lobatto(n: usize) -> (Vec<f64>, Vec<f64>) {
    let m = n - 1;
    let mut x: Vec<f64> = (0..n).map(|i| -(PI * i as f64 / m as f64).cos()).collect();
    let legendre = |x: f64| {
        // (P_{m-1}(x), P_m(x))
        let (mut p0, mut p1) = (1.0, x);
        for k in 2..=m {
            let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
            p0 = p1;
            p1 = p2;
        }
        (p0, p1)
    };
    for _ in 0..100 {
        let mut change: f64 = 0.0;
        for xi in x.iter_mut().take(m).skip(1) {
            let (pm1, pm) = legendre(*xi);
            let step = (*xi * pm - pm1) / (n as f64 * pm);
            *xi -= step;
            change = change.max(step.abs());
        }
        if change < 1e-16 {
            break;
        }
    }
    let w = x
        .iter()
        .map(|&xi| {
            let (_, pm) = legendre(xi);
            2.0 / ((m * n) as f64 * pm * pm)
        })
        .collect();
    (x, w)
}

/// Adaptive tensor-product Gauss-Lobatto quadrature over cells in `(cos theta, phi)`.
///
/// Each cell's estimate is compared with the two ways of splitting it in half; the cell
/// whose estimate changes most is split (in the direction that changed it more) until
/// the sum of the changes is below the tolerance (globally, not per cell) or
/// [`MAX_CELLS`] cells exist. Lobatto rather than Gauss-Legendre nodes because an open
/// rule is blind near the cell's edges: the 8-point Gauss rule's outermost node is at
/// 98 % of the half-width, so a step in the last 1 % of a cell was invisible to the
/// cell and to both of its halves, and `int_0^1 [mu > 0.995]` came out 0, "converged"
/// (a two-level pdf integrated to 1.0003 over the sphere). With the end nodes a step
/// anywhere changes some estimate.
struct CellIntegrator {
    nodes: Vec<f64>,
    weights: Vec<f64>,
}

/// A cell of the adaptive quadrature with its assessment (ordered by `error`).
struct Piece {
    cell: Cell,
    /// The better estimate (of the split that changed the rule's estimate more).
    value: f64,
    /// `|split - rule|` for that split: the estimated error of the cell.
    error: f64,
    split_mu: bool,
    /// The rule's values on the two halves of that split.
    halves: [f64; 2],
}

impl PartialEq for Piece {
    fn eq(&self, other: &Self) -> bool {
        self.error.total_cmp(&other.error).is_eq()
    }
}

impl Eq for Piece {}

impl PartialOrd for Piece {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Piece {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.error.total_cmp(&other.error)
    }
}

impl CellIntegrator {
    fn new() -> Self {
        let (nodes, weights) = gauss_lobatto(POINTS);
        CellIntegrator { nodes, weights }
    }

    /// The fixed 9x9-point rule on one cell.
    fn rule(&self, f: &impl Fn(f64, f64) -> f64, c: Cell) -> f64 {
        let (hm, cm) = (0.5 * (c.mu1 - c.mu0), 0.5 * (c.mu1 + c.mu0));
        let (hp, cp) = (0.5 * (c.phi1 - c.phi0), 0.5 * (c.phi1 + c.phi0));
        let mut sum = 0.0;
        for (xm, wm) in self.nodes.iter().zip(&self.weights) {
            let mu = cm + hm * xm;
            let mut row = 0.0;
            for (xp, wp) in self.nodes.iter().zip(&self.weights) {
                row += wp * f(mu, cp + hp * xp);
            }
            sum += wm * row;
        }
        sum * hm * hp
    }

    fn halves(c: Cell, split_mu: bool) -> [Cell; 2] {
        if split_mu {
            let mid = 0.5 * (c.mu0 + c.mu1);
            [Cell { mu1: mid, ..c }, Cell { mu0: mid, ..c }]
        } else {
            let mid = 0.5 * (c.phi0 + c.phi1);
            [Cell { phi1: mid, ..c }, Cell { phi0: mid, ..c }]
        }
    }

    /// Compare the rule's `estimate` on `cell` with both splits.
    fn assess(&self, f: &impl Fn(f64, f64) -> f64, cell: Cell, estimate: f64) -> Piece {
        let [a, b] = Self::halves(cell, true).map(|h| self.rule(f, h));
        let [p, q] = Self::halves(cell, false).map(|h| self.rule(f, h));
        let (err_mu, err_phi) = ((a + b - estimate).abs(), (p + q - estimate).abs());
        let split_mu = err_phi.partial_cmp(&err_mu) != Some(std::cmp::Ordering::Greater);
        let (value, halves) = if split_mu {
            (a + b, [a, b])
        } else {
            (p + q, [p, q])
        };
        let resolvable = cell.mu1 - cell.mu0 > 4.0 * f64::EPSILON && cell.phi1 - cell.phi0 > 1e-14;
        Piece {
            cell,
            value,
            error: if resolvable { err_mu.max(err_phi) } else { 0.0 },
            split_mu,
            halves,
        }
    }

    /// `int int f dmu dphi` over `cell` to `max(rel |value|, abs)` (see the type's docs).
    fn integrate(&self, f: &impl Fn(f64, f64) -> f64, cell: Cell, rel: f64, abs: f64) -> Integral {
        self.integrate_with_limit(f, cell, rel, abs, MAX_CELLS)
    }

    /// [`CellIntegrator::integrate`] with at most `max_cells` cells.
    fn integrate_with_limit(
        &self,
        f: &impl Fn(f64, f64) -> f64,
        cell: Cell,
        rel: f64,
        abs: f64,
        max_cells: usize,
    ) -> Integral {
        if cell.mu1 <= cell.mu0 || cell.phi1 <= cell.phi0 {
            return Integral {
                value: 0.0,
                error: 0.0,
                converged: true,
            };
        }
        let first = self.assess(f, cell, self.rule(f, cell));
        let (mut value, mut error) = (first.value, first.error);
        let mut pieces = BinaryHeap::from([first]);
        let mut converged = true;
        loop {
            if value.is_nan() || error.is_nan() {
                return Integral {
                    value: f64::NAN,
                    error: f64::NAN,
                    converged: false,
                };
            }
            if error <= (rel * value.abs()).max(abs) {
                break;
            }
            let worst = pieces.peek().expect("at least one cell");
            if pieces.len() >= max_cells || worst.error == 0.0 {
                converged = false;
                break;
            }
            let p = pieces.pop().expect("at least one cell");
            value -= p.value;
            error -= p.error;
            let cells = Self::halves(p.cell, p.split_mu);
            for (c, estimate) in cells.into_iter().zip(p.halves) {
                let child = self.assess(f, c, estimate);
                value += child.value;
                error += child.error;
                pieces.push(child);
            }
        }
        // The sums afresh (the running ones drift by rounding).
        Integral {
            value: pieces.iter().map(|p| p.value).sum(),
            error: pieces.iter().map(|p| p.error).sum(),
            converged,
        }
    }
}

/// A bin (`Some(index)`) or the cell of missing samples (`None`).
struct RawCell {
    observed: u64,
    expected: f64,
    bin: Option<usize>,
}

struct PooledCell {
    observed: u64,
    expected: f64,
    members: Vec<Option<usize>>,
}

/// Pool cells with expected count below `min_expected`: in order of increasing expected
/// count, accumulate them until the pool reaches `min_expected`, then start a new pool.
/// A final pool still below `min_expected` joins the smallest cell that is large
/// enough. The grouping depends only on expected counts, so the statistic keeps its
/// chi-square distribution. Returns the cells and the number of bins pooled.
fn pool(mut cells: Vec<RawCell>, min_expected: f64) -> (Vec<PooledCell>, usize) {
    cells.sort_by(|a, b| a.expected.total_cmp(&b.expected));
    let mut out: Vec<PooledCell> = Vec::new();
    let mut current: Option<PooledCell> = None;
    let mut pooled_bins = 0;
    for c in cells {
        if c.expected >= min_expected && current.is_none() {
            out.push(PooledCell {
                observed: c.observed,
                expected: c.expected,
                members: vec![c.bin],
            });
            continue;
        }
        let pool = current.get_or_insert_with(|| PooledCell {
            observed: 0,
            expected: 0.0,
            members: Vec::new(),
        });
        pool.observed += c.observed;
        pool.expected += c.expected;
        pool.members.push(c.bin);
        if pool.expected >= min_expected {
            let done = current.take().expect("pool exists");
            if done.members.len() > 1 {
                pooled_bins += done.members.len();
            }
            out.push(done);
        }
    }
    if let Some(rest) = current {
        // Too little left for a cell of its own: merge into the smallest full cell (the
        // first one pushed, since cells arrive sorted), or keep it if it is all there is.
        let n_rest = rest.members.len();
        match out
            .iter_mut()
            .min_by(|a, b| a.expected.total_cmp(&b.expected))
        {
            Some(target) => {
                if target.members.len() == 1 {
                    pooled_bins += 1;
                }
                pooled_bins += n_rest;
                target.observed += rest.observed;
                target.expected += rest.expected;
                target.members.extend(rest.members);
            }
            None => {
                if rest.expected > 0.0 {
                    pooled_bins += n_rest;
                    out.push(rest);
                }
            }
        }
    }
    // Cells with zero expected count and no pool partner cannot enter the statistic.
    out.retain(|c| c.expected > 0.0);
    (out, pooled_bins)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn uniform_sphere(u: [f64; 2]) -> Option<SphericalCoords> {
        Some(SphericalCoords {
            cos_theta: 1.0 - 2.0 * u[0],
            phi: TAU * u[1],
        })
    }

    #[test]
    fn uniform_sphere_passes() {
        let r = ChiSquareTest::new(16, 8).run(uniform_sphere, |_, _| 0.25 / PI, 100_000, 1);
        assert!(r.passed(), "{r}");
        assert!((r.pdf_integral - 1.0).abs() < 1e-12);
        // 128 bins; the (empty) cell of missing samples is pooled with the smallest bin.
        assert_eq!(r.dof, 127);
    }

    #[test]
    fn detects_azimuthal_bias() {
        // phi drawn from [0, 1.9 pi) instead of [0, 2 pi).
        let r = ChiSquareTest::new(16, 16).run(
            |u| {
                Some(SphericalCoords {
                    cos_theta: 1.0 - 2.0 * u[0],
                    phi: 1.9 * PI * u[1],
                })
            },
            |_, _| 0.25 / PI,
            100_000,
            2,
        );
        assert!(!r.passed(), "{r}");
        assert!(r.p_value < 1e-100, "{r}");
    }

    #[test]
    fn missing_samples_must_match_the_pdf_integral() {
        // Cosine-weighted hemisphere sampled on the sphere domain: valid.
        let cosine = |u: [f64; 2]| {
            Some(SphericalCoords {
                cos_theta: u[0].sqrt(),
                phi: TAU * u[1],
            })
        };
        let pdf = |mu: f64, _phi: f64| if mu > 0.0 { mu / PI } else { 0.0 };
        let r = ChiSquareTest::new(16, 8)
            .with_domain(Domain::Hemisphere)
            .run(cosine, pdf, 100_000, 3);
        assert!(r.passed(), "{r}");
        // The sampler fails a quarter of the time but the pdf integrates to 1: detected.
        let lossy = |u: [f64; 2]| {
            if u[1] < 0.25 {
                None
            } else {
                cosine(u)
            }
        };
        let r = ChiSquareTest::new(16, 8)
            .with_domain(Domain::Hemisphere)
            .run(lossy, pdf, 100_000, 3);
        assert!(!r.passed(), "{r}");
        // ... and passes once the pdf says so.
        let r = ChiSquareTest::new(16, 8)
            .with_domain(Domain::Hemisphere)
            .run(
                |u| lossy([u[0], u[1]]),
                |mu, phi| if phi >= 0.25 * TAU { pdf(mu, phi) } else { 0.0 },
                100_000,
                3,
            );
        assert!(r.passed(), "{r}");
    }

    #[test]
    fn sidak_correction() {
        let t = ChiSquareTest::new(4, 4).with_significance(0.01);
        assert!((t.per_test_significance() - 0.01).abs() < 1e-15);
        let t = t.with_test_count(10);
        let want = 1.0 - 0.99f64.powf(0.1);
        assert!((t.per_test_significance() - want).abs() < 1e-15);
    }

    #[test]
    fn adaptive_quadrature_resolves_a_narrow_peak() {
        // int_{0}^{1} int_0^{2pi} (1-g^2) / (4 pi (1+g^2-2 g mu)^1.5) = fraction of HG
        // with g = 0.999 in the forward hemisphere.
        let g: f64 = 0.999;
        // r^2 = 1 + g^2 - 2 g mu written without cancellation at the peak.
        let f = |mu: f64, _: f64| {
            let r2 = (1.0 - g) * (1.0 - g) + 2.0 * g * (1.0 - mu);
            (1.0 - g * g) / (4.0 * PI * r2 * r2.sqrt())
        };
        let integrator = CellIntegrator::new();
        let cell = Cell {
            mu0: 0.0,
            mu1: 1.0,
            phi0: 0.0,
            phi1: TAU,
        };
        let got = integrator.integrate(&f, cell, 1e-12, 1e-16);
        // Closed form: (1-g^2)/(2g) [1/(1-g) - 1/sqrt(1+g^2)].
        let want = (1.0 - g * g) / (2.0 * g) * (1.0 / (1.0 - g) - 1.0 / (1.0 + g * g).sqrt());
        assert!(got.converged);
        assert!((got.value - want).abs() < 1e-12, "{} vs {want}", got.value);
    }

    #[test]
    fn equal_probability_edges_split_the_mass() {
        let f = |mu: f64, _: f64| 0.25 / PI + 0.0 * mu;
        let integrator = CellIntegrator::new();
        let edges = equal_probability_edges(&integrator, &f, 4, PI);
        // Uniform on the sphere: equal-probability edges are uniform in cos theta.
        for (k, e) in edges.iter().enumerate() {
            let want = 1.0 - 0.5 * k as f64;
            assert!((e - want).abs() < 0.02, "edge {k}: {e} vs {want}");
        }
    }

    /// A pdf constant on each side of the polar angle `edge_deg` (weights `a` above,
    /// `b` below, normalised over the sphere) and its exact sampler, whose own edge and
    /// weights may differ from the pdf's (for the negative controls).
    fn two_level(edge_deg: f64, a: f64, b: f64) -> (impl Fn(f64, f64) -> f64, f64) {
        let mu_e = edge_deg.to_radians().cos();
        // Mass above: a (1 - mu_e) 2 pi, below: b (1 + mu_e) 2 pi.
        let norm = TAU * (a * (1.0 - mu_e) + b * (1.0 + mu_e));
        let upper = a * (1.0 - mu_e) * TAU / norm;
        (
            move |mu: f64, _phi: f64| if mu > mu_e { a / norm } else { b / norm },
            upper,
        )
    }

    fn two_level_sampler(
        edge_deg: f64,
        upper: f64,
    ) -> impl FnMut([f64; 2]) -> Option<SphericalCoords> {
        let mu_e = edge_deg.to_radians().cos();
        move |u: [f64; 2]| {
            let cos_theta = if u[0] < upper {
                1.0 - (1.0 - mu_e) * u[0] / upper
            } else {
                mu_e - (1.0 + mu_e) * (u[0] - upper) / (1.0 - upper)
            };
            Some(SphericalCoords {
                cos_theta,
                phi: TAU * u[1],
            })
        }
    }

    #[test]
    fn equal_probability_bins_of_a_discontinuous_pdf() {
        // A jump by 5x at 50 degrees (a total-internal-reflection edge has the same
        // shape): the equal-probability bands must hold equal mass, the right sampler
        // pass, and a sampler whose edge is 0.5 degree off, or whose upper mass is 1 %
        // too large, fail.
        let (pdf, upper) = two_level(50.0, 5.0, 1.0);
        let test = ChiSquareTest::new(20, 8).with_theta_binning(ThetaBinning::EqualProbability);
        let r = test.run(two_level_sampler(50.0, upper), &pdf, 1_000_000, 11);
        let bands: Vec<f64> = (0..20)
            .map(|i| r.expected[i * 8..(i + 1) * 8].iter().sum::<f64>())
            .collect();
        let (lo, hi) = bands.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &b| {
            (lo.min(b), hi.max(b))
        });
        assert!(r.passed(), "{r}");
        assert!(
            hi / lo - 1.0 < 0.02,
            "band masses {lo:.1}..{hi:.1}: {:?}",
            r.theta_edges_deg
        );
        assert!((r.pdf_integral - 1.0).abs() < 1e-9, "{}", r.pdf_integral);
        assert_eq!(r.unconverged_bins, 0, "{r}");
        let shifted = test.run(two_level_sampler(50.5, upper), &pdf, 1_000_000, 12);
        assert!(!shifted.passed(), "{shifted}");
        let heavier = test.run(two_level_sampler(50.0, upper * 1.01), &pdf, 1_000_000, 13);
        assert!(!heavier.passed(), "{heavier}");
        // Equal solid angle bins: the pdf integrates to 1 (it came out 1.0003, the step
        // hidden near bin edges, and the right sampler failed).
        let r = ChiSquareTest::new(20, 8).run(two_level_sampler(50.0, upper), &pdf, 1_000_000, 14);
        assert!(r.passed(), "{r}");
        assert!((r.pdf_integral - 1.0).abs() < 1e-9, "{}", r.pdf_integral);
    }

    #[test]
    fn equal_probability_bins_of_a_narrow_cap() {
        // Uniform on a cap of 2 degrees: all of the mass is in the first 1.1 % of the
        // polar angle, where no node of the 8-point rule over the sphere falls. The bands
        // must still cut the cap into equal parts, and a cap of 2.05 degrees fail.
        let cap = |deg: f64| {
            let mu_c = deg.to_radians().cos();
            let p = 1.0 / (TAU * (1.0 - mu_c));
            (
                move |mu: f64, _phi: f64| if mu >= mu_c { p } else { 0.0 },
                move |u: [f64; 2]| {
                    Some(SphericalCoords {
                        cos_theta: 1.0 - (1.0 - mu_c) * u[0],
                        phi: TAU * u[1],
                    })
                },
            )
        };
        let (pdf, sampler) = cap(2.0);
        let test = ChiSquareTest::new(10, 6).with_theta_binning(ThetaBinning::EqualProbability);
        let r = test.run(sampler, pdf, 200_000, 21);
        assert!(r.passed(), "{r}");
        assert!(
            r.theta_edges_deg[9] < 2.0 && r.theta_edges_deg[1] > 0.5,
            "{:?}",
            r.theta_edges_deg
        );
        let (_, wider) = cap(2.05);
        let r = test.run(wider, pdf, 200_000, 22);
        assert!(!r.passed(), "{r}");
    }

    #[test]
    fn adaptive_quadrature_sees_a_step_near_a_cell_edge() {
        // A step in the last 1 % of the cell was invisible to the 8-point Gauss rule on
        // the cell and on both halves (all three agreed on 0, accepted as converged);
        // the Lobatto rule's end nodes see it.
        let integrator = CellIntegrator::new();
        for edge in [0.9, 0.99, 0.995, 0.999, 0.99999] {
            let f = move |mu: f64, _: f64| if mu > edge { 1.0 } else { 0.0 };
            let cell = Cell {
                mu0: 0.0,
                mu1: 1.0,
                phi0: 0.0,
                phi1: 1.0,
            };
            let got = integrator.integrate(&f, cell, 1e-9, 1e-14);
            assert!(got.converged, "{edge}");
            assert!(
                (got.value - (1.0 - edge)).abs() < 1e-9,
                "step at {edge}: {} (error estimate {:.1e})",
                got.value,
                got.error
            );
        }
        // The rule: weights sum to 2, exact for x^14, ends are nodes.
        let (x, w) = gauss_lobatto(POINTS);
        assert_eq!((x[0], x[POINTS - 1]), (-1.0, 1.0));
        assert!((w.iter().sum::<f64>() - 2.0).abs() < 1e-14);
        let m14: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(14)).sum();
        assert!((m14 - 2.0 / 15.0).abs() < 1e-14, "{m14}");
    }
}
