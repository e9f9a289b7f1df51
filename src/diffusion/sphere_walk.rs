//! The brute-force reference on a sphere: a volumetric random walk in a homogeneous
//! sphere behind a smooth dielectric boundary, lit uniformly from every direction,
//! tallying everything that leaves by its order of scattering and by its distance from
//! where it entered.
//!
//! # Setting
//!
//! The medium fills the sphere `|x| < radius` with coefficients `sigma_a`, `sigma_s`
//! (per unit length), a Henyey-Greenstein phase function of asymmetry `g`, and
//! relative index `eta = n_inside / n_outside` against the outside. `radius` is in the
//! unit of length of the coefficients. The sphere is lit by radiance uniform over every
//! outside direction at every point of its surface (an object in an evenly bright
//! environment), so every entry point is alike and the walk starts at the north pole
//! `(0, 0, radius)`: the outside direction is drawn cosine-weighted about the normal
//! and refracted by Snell's law, and the walk starts with weight `T(theta_o) / T_avg`
//! (`T` the Fresnel transmittance, `T_avg = int_0^1 T(mu) 2 mu dmu`), as
//! [`super::reference`]'s [`super::Incidence::Diffuse`] does for the slab. Every result
//! is *per unit power entering* (the specular reflection of the entry is not part of
//! it).
//!
//! # The walk
//!
//! That of [`super::reference`]: exponential free flights in `sigma_t = sigma_a +
//! sigma_s`, absorption by weight (`w *= sigma_s / sigma_t` at each collision),
//! Henyey-Greenstein directions (uniform on the sphere for `g = 0`), Russian roulette
//! below a weight of 0.05. A flight that reaches the sphere meets the boundary at the
//! crossing `x`, normal `n = x / radius`: the exact Fresnel reflectance `R =
//! fresnel::dielectric(d . n, 1/eta)` splits the weight, `(1 - R) w` leaves and is
//! tallied, `R w` is mirrored about the tangent plane and continues (total internal
//! reflection beyond the critical angle). Walks longer than `max_events` collisions (or
//! internal reflections: a ray nearly tangent to the surface creeps along it by total
//! internal reflection in steps of `2 radius cos`) are stopped and their weight is
//! reported as `lost_weight`; the weight absorbed at
//! collisions is tallied too, so `exit + absorbed + lost_weight = 1` in expectation
//! (exactly, walk by walk, without absorption at `eta = 1`, where roulette never plays).
//!
//! # Tallies
//!
//! Exits are classified as the renderer's terms divide the light
//! (`renderer/src/integrators/subsurface.rs`):
//!
//! - **single**: exactly one collision and no reflection at the boundary, before or
//!   after it: the paths the renderer's single-scattering term computes exactly (it
//!   refracts in once and out once);
//! - **single reflected**: one collision and at least one internal reflection: left to
//!   the diffusion term by the renderer (it ends single scattering at an internal
//!   reflection), counted apart for the phase criterion's share of singly scattered
//!   light;
//! - **multiple**: two or more collisions, what the diffusion models stand for;
//! - **unscattered**: no collision: light that crosses the sphere (after any number of
//!   internal reflections) and leaves on the far side; neither the diffusion term nor
//!   the single-scattering term of a diffusion render has it.
//!
//! The exits are also binned by the chord `|x_exit - x_entry|` (the Euclidean distance
//! at which the renderer evaluates a radial profile): for each bin `[r_j, r_{j+1})` the
//! exitance per unit area is the tallied weight over `N A_j`, `A_j = pi (min(r_{j+1},
//! 2 radius)^2 - min(r_j, 2 radius)^2)` the area of the sphere's surface at those
//! chords from a point (a sphere's surface within chord `r` of a point has the area `pi
//! r^2` of the flat disc of radius `r`, Archimedes' hat-box theorem), `N` the number of
//! walks; bins wholly beyond the diameter hold nothing. Standard errors come from the
//! per-walk sums.
//!
//! # Determinism
//!
//! As the slab walk: chunks of 4096 walks, chunk `c` on PCG32 stream `c` seeded with
//! `seed`, run in parallel (rayon) and summed in chunk order, so the result is
//! bit-for-bit the same for any number of threads.

use glam::DVec3;
use rayon::prelude::*;

use crate::fresnel;
use crate::phase::{HenyeyGreenstein, PhaseFunction};
use crate::sampling::Pcg32;

use super::reference::{
    add_walk_bins, check_walk, diffuse_transmittance, merge_bins, radial_bins, uniform_sphere,
    Estimate, RadialBin, CHUNK, ROULETTE_WEIGHT,
};
use super::DiffusionError;

/// The configuration of a random walk in a sphere; see the [module docs](self).
#[derive(Debug, Clone, PartialEq)]
pub struct SphereWalkConfig {
    /// Absorption coefficient, per unit length, `>= 0`.
    pub sigma_a: f64,
    /// Scattering coefficient (not reduced), per unit length, `>= 0`.
    pub sigma_s: f64,
    /// Henyey-Greenstein asymmetry, `(-1, 1)`.
    pub g: f64,
    /// Relative index `n_inside / n_outside`, `> 0`.
    pub eta: f64,
    /// Radius of the sphere, `> 0` and finite, same length unit as the coefficients.
    pub radius: f64,
    /// Chord bin edges (distance from the entry point), ascending from 0, same length
    /// unit as the coefficients.
    pub bin_edges: Vec<f64>,
    /// Number of walks, `> 0`.
    pub walks: u64,
    /// Seed of the PCG32 streams.
    pub seed: u64,
    /// Collisions after which a walk is stopped (its weight counted as lost).
    pub max_events: u64,
}

impl SphereWalkConfig {
    /// A configuration with `max_events = 1e6`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        sigma_a: f64,
        sigma_s: f64,
        g: f64,
        eta: f64,
        radius: f64,
        bin_edges: Vec<f64>,
        walks: u64,
        seed: u64,
    ) -> Self {
        SphereWalkConfig {
            sigma_a,
            sigma_s,
            g,
            eta,
            radius,
            bin_edges,
            walks,
            seed,
            max_events: 1_000_000,
        }
    }

    fn validate(&self) -> Result<(), DiffusionError> {
        check_walk(
            self.sigma_a,
            self.sigma_s,
            self.g,
            self.eta,
            self.walks,
            self.max_events,
            &self.bin_edges,
        )?;
        if !(self.radius > 0.0 && self.radius.is_finite()) {
            return Err(DiffusionError::InvalidRandomWalk {
                field: "radius",
                value: self.radius,
                reason: "the sphere's radius must be finite and > 0",
            });
        }
        Ok(())
    }
}

/// The outcome of [`sphere_walk`].
#[derive(Debug, Clone, PartialEq)]
pub struct SphereWalkResult {
    /// The configuration that produced it.
    pub config: SphereWalkConfig,
    /// One entry per chord bin, in order: exitance per unit area of the sphere's
    /// surface; `single` is the renderer's single scattering, `multiple` every other
    /// scattered exit (single reflected and multiple), `total` adds the unscattered.
    pub bins: Vec<RadialBin>,
    /// Everything that leaves, per unit power entering.
    pub exit: Estimate,
    /// One collision, no internal reflection (the renderer's single scattering).
    pub exit_single: Estimate,
    /// One collision and at least one internal reflection.
    pub exit_single_reflected: Estimate,
    /// Two or more collisions.
    pub exit_multiple: Estimate,
    /// No collision: light crossing the sphere.
    pub exit_unscattered: Estimate,
    /// The weight absorbed at collisions, per unit power entering.
    pub absorbed: Estimate,
    /// Weight of walks stopped at `max_events`, per walk.
    pub lost_weight: f64,
    /// Mean number of collisions per walk.
    pub mean_events: f64,
}

impl SphereWalkResult {
    /// Every scattered exit (all but the unscattered).
    pub fn scattered(&self) -> f64 {
        self.exit_single.mean + self.exit_single_reflected.mean + self.exit_multiple.mean
    }

    /// The scattered exits the renderer leaves to its diffusion term: single reflected
    /// and multiple.
    pub fn diffuse(&self) -> f64 {
        self.exit_single_reflected.mean + self.exit_multiple.mean
    }
}

/// The class of an exit: `[single, single reflected, multiple, unscattered]`.
type Classes = [f64; 4];

/// The class slot of an exit after `events` collisions, `reflected` if the walk was
/// internally reflected before.
fn class(events: u64, reflected: bool) -> usize {
    match (events, reflected) {
        (0, _) => 3,
        (1, false) => 0,
        (1, true) => 1,
        _ => 2,
    }
}

/// Sums over a chunk of walks.
#[derive(Debug, Clone)]
struct Sums {
    /// Per bin: total, single, other scattered: sum and sum of squares.
    bin: Vec<[f64; 6]>,
    /// Exit total and each class: sum and sum of squares.
    exit: [f64; 10],
    /// Absorbed: sum and sum of squares.
    absorbed: [f64; 2],
    lost: f64,
    events: f64,
}

impl Sums {
    fn new(bins: usize) -> Sums {
        Sums {
            bin: vec![[0.0; 6]; bins],
            exit: [0.0; 10],
            absorbed: [0.0; 2],
            lost: 0.0,
            events: 0.0,
        }
    }

    fn add(&mut self, other: &Sums) {
        merge_bins(&mut self.bin, &other.bin);
        for k in 0..10 {
            self.exit[k] += other.exit[k];
        }
        for k in 0..2 {
            self.absorbed[k] += other.absorbed[k];
        }
        self.lost += other.lost;
        self.events += other.events;
    }

    /// Add one walk's per-bin exits (bins may repeat), its exits by class and its
    /// absorbed weight.
    fn add_walk(&mut self, exits: &mut [(usize, Classes)], out: Classes, absorbed: f64) {
        add_walk_bins(&mut self.bin, exits, |c| {
            [c[0] + c[1] + c[2] + c[3], c[0], c[1] + c[2]]
        });
        let t: f64 = out.iter().sum();
        self.exit[0] += t;
        self.exit[1] += t * t;
        for (k, x) in out.iter().enumerate() {
            self.exit[2 + 2 * k] += x;
            self.exit[3 + 2 * k] += x * x;
        }
        self.absorbed[0] += absorbed;
        self.absorbed[1] += absorbed * absorbed;
    }
}

/// Run the random walk of `config`; see the [module docs](self). Errors name the field
/// and value of an invalid configuration.
pub fn sphere_walk(config: &SphereWalkConfig) -> Result<SphereWalkResult, DiffusionError> {
    config.validate()?;
    let n_bins = config.bin_edges.len() - 1;
    let chunks = config.walks.div_ceil(CHUNK);
    let phase = HenyeyGreenstein::new(config.g).expect("g validated");
    let partial: Vec<Sums> = (0..chunks)
        .into_par_iter()
        .map(|c| {
            let first = c * CHUNK;
            let count = CHUNK.min(config.walks - first);
            run_chunk(config, &phase, c, count)
        })
        .collect();
    let mut sums = Sums::new(n_bins);
    for p in &partial {
        sums.add(p);
    }

    let n = config.walks as f64;
    let bins = radial_bins(&sums.bin, &config.bin_edges, n, 2.0 * config.radius);
    let e = |k: usize| Estimate::from_sums(sums.exit[2 * k], sums.exit[2 * k + 1], n, 1.0);
    Ok(SphereWalkResult {
        config: config.clone(),
        bins,
        exit: e(0),
        exit_single: e(1),
        exit_single_reflected: e(2),
        exit_multiple: e(3),
        exit_unscattered: e(4),
        absorbed: Estimate::from_sums(sums.absorbed[0], sums.absorbed[1], n, 1.0),
        lost_weight: sums.lost / n,
        mean_events: sums.events / n,
    })
}

/// `count` walks on stream `chunk`.
fn run_chunk(config: &SphereWalkConfig, phase: &HenyeyGreenstein, chunk: u64, count: u64) -> Sums {
    let n_bins = config.bin_edges.len() - 1;
    let edges = &config.bin_edges;
    let r_max = edges[n_bins];
    let mut sums = Sums::new(n_bins);
    let mut rng = Pcg32::new(config.seed, chunk);
    let sigma_t = config.sigma_a + config.sigma_s;
    let albedo = config.sigma_s / sigma_t;
    let inv_eta = 1.0 / config.eta;
    let isotropic = config.g == 0.0;
    let radius = config.radius;
    let t_avg = diffuse_transmittance(config.eta);
    let entry = DVec3::new(0.0, 0.0, radius);
    let mut exits: Vec<(usize, Classes)> = Vec::with_capacity(16);

    for _ in 0..count {
        exits.clear();
        let mut out: Classes = [0.0; 4];
        let mut absorbed = 0.0;
        // Entry: a cosine-weighted outside direction, refracted at the north pole.
        let cos_o = rng.next_f64().sqrt();
        let phi = std::f64::consts::TAU * rng.next_f64();
        let f = fresnel::dielectric(cos_o, config.eta);
        let cos_t = f.cos_theta_t.unwrap_or(0.0);
        let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
        let mut d = DVec3::new(sin_t * phi.cos(), sin_t * phi.sin(), -cos_t);
        let mut w = (1.0 - f.r) / t_avg;
        let mut p = entry;
        let mut events = 0u64;
        let mut reflections = 0u64;
        let mut reflected = false;
        while w > 0.0 {
            let t = -(1.0 - rng.next_f64()).ln() / sigma_t;
            // The distance to the sphere along d: the positive root of |p + s d| = R
            // (p is inside or on the sphere).
            let b = p.dot(d);
            let c = p.length_squared() - radius * radius;
            let s_exit = -b + (b * b - c).max(0.0).sqrt();
            if t >= s_exit {
                // The flight reaches the boundary: split by the exact Fresnel reflectance.
                let n = (p + s_exit * d).normalize();
                p = radius * n;
                let cos = d.dot(n);
                let transmitted = (1.0 - fresnel::dielectric(cos, inv_eta).r) * w;
                if transmitted > 0.0 {
                    let slot = class(events, reflected);
                    out[slot] += transmitted;
                    let mut o: Classes = [0.0; 4];
                    o[slot] = transmitted;
                    let chord = (p - entry).length();
                    if chord < r_max {
                        let j = edges.partition_point(|&e| e <= chord) - 1;
                        exits.push((j.min(n_bins - 1), o));
                    }
                }
                w -= transmitted;
                d -= 2.0 * cos * n;
                reflected = true;
                reflections += 1;
                if w <= 0.0 {
                    break;
                }
                if reflections > config.max_events {
                    // A ray creeping along the surface by total internal reflection.
                    sums.lost += w;
                    break;
                }
            } else {
                p += t * d;
                events += 1;
                if events > config.max_events {
                    sums.lost += w;
                    break;
                }
                absorbed += w * (1.0 - albedo);
                w *= albedo;
                if w <= 0.0 {
                    break;
                }
                d = if isotropic {
                    uniform_sphere(rng.next_2d())
                } else {
                    phase.sample(rng.next_2d()).direction(d)
                };
            }
            if w < ROULETTE_WEIGHT {
                // Survive with probability w / ROULETTE_WEIGHT at weight ROULETTE_WEIGHT.
                if rng.next_f64() * ROULETTE_WEIGHT < w {
                    w = ROULETTE_WEIGHT;
                } else {
                    break;
                }
            }
        }
        sums.events += events as f64;
        sums.add_walk(&mut exits, out, absorbed);
    }
    sums
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diffusion::reference::{random_walk, Incidence, RandomWalkConfig};
    use crate::quadrature::gauss_legendre;

    /// `int_a^b f` by `n`-point Gauss-Legendre on `m` equal pieces.
    fn integrate(f: &dyn Fn(f64) -> f64, a: f64, b: f64, n: usize, m: usize) -> f64 {
        let rule = gauss_legendre(n);
        let h = (b - a) / m as f64;
        let mut sum = 0.0;
        for i in 0..m {
            let mid = a + (i as f64 + 0.5) * h;
            for (x, w) in rule.nodes.iter().zip(&rule.weights) {
                sum += 0.5 * h * w * f(mid + 0.5 * h * x);
            }
        }
        sum
    }

    #[test]
    fn configuration_errors_name_the_field() {
        let ok = SphereWalkConfig::new(0.1, 1.0, 0.0, 1.3, 2.0, vec![0.0, 1.0], 10, 1);
        assert!(sphere_walk(&ok).is_ok());
        for r in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let mut c = ok.clone();
            c.radius = r;
            let e = sphere_walk(&c).unwrap_err();
            assert!(e.to_string().contains(&format!("radius is {r}")), "{e}");
        }
        let mut c = ok.clone();
        c.walks = 0;
        assert!(sphere_walk(&c)
            .unwrap_err()
            .to_string()
            .contains("walks is 0"));
        let mut c = ok.clone();
        c.bin_edges = vec![0.0, 1.0, 1.0];
        assert!(sphere_walk(&c)
            .unwrap_err()
            .to_string()
            .contains("bin_edges is 1"));
        let mut c = ok;
        c.g = 1.0;
        assert!(sphere_walk(&c).unwrap_err().to_string().contains("g is 1"));
    }

    #[test]
    fn without_absorption_everything_leaves() {
        // eta = 1: no Fresnel split, the weight stays 1 and roulette never plays, so
        // every walk leaves with weight exactly 1 (none reaches max_events here).
        let c = SphereWalkConfig::new(0.0, 2.0, 0.7, 1.0, 3.0, vec![0.0, 1.0], 3000, 4);
        let r = sphere_walk(&c).unwrap();
        assert_eq!(r.lost_weight, 0.0);
        assert!((r.exit.mean - 1.0).abs() < 1e-12, "{:?}", r.exit);
        assert!(r.exit.std_error < 1e-12);
        assert_eq!(r.absorbed.mean, 0.0);
    }

    #[test]
    fn exit_and_absorption_add_up_to_the_power_entering() {
        // eta = 1.3 with absorption: Fresnel reflections lower the weight and roulette
        // plays, so the balance holds in expectation: |exit + absorbed - 1| is tested
        // against 4 standard errors of the per-walk sum (bounded by the sum of the two
        // standard errors).
        let c = SphereWalkConfig::new(0.05, 1.0, 0.5, 1.3, 5.0, vec![0.0, 1.0], 40_000, 7);
        let r = sphere_walk(&c).unwrap();
        let sum = r.exit.mean + r.absorbed.mean + r.lost_weight;
        let se = r.exit.std_error + r.absorbed.std_error;
        assert!((sum - 1.0).abs() < 4.0 * se, "{sum} +- {se}");
        assert!(r.exit.mean > 0.2 && r.absorbed.mean > 0.2, "{r:?}");
        // The classes add up to the exit.
        let classes = r.scattered() + r.exit_unscattered.mean;
        assert!((classes - r.exit.mean).abs() < 1e-12);
    }

    #[test]
    fn pure_absorber_transmits_by_beer_lambert_with_internal_reflections() {
        // No scattering: light entering at outside cosine mu refracts to mu_t and runs
        // chords of 2 R mu_t, reflecting internally with the same angle every time, so
        // the exit is sum_k (1 - F) F^k exp(-(k + 1) tau) = (1 - F) e^-tau / (1 - F
        // e^-tau), F = F(mu, eta) (= the internal reflectance at mu_t, by
        // reciprocity), tau = 2 R sigma_t mu_t; averaged over cosine-weighted entry
        // with weight T(mu) / T_avg. 64-point Gauss-Legendre on 16 pieces of [0, 1]
        // (the integrand has a kink only at mu = 0). The walk: 40000 walks, tested at
        // 4 standard errors.
        let (sigma_t, radius, eta) = (0.4, 1.5, 1.3);
        let t_avg = diffuse_transmittance(eta);
        let want = integrate(
            &|mu: f64| {
                let f = fresnel::dielectric(mu, eta);
                let Some(mu_t) = f.cos_theta_t else {
                    return 0.0;
                };
                let att = (-2.0 * radius * sigma_t * mu_t).exp();
                2.0 * mu * (1.0 - f.r) / t_avg * (1.0 - f.r) * att / (1.0 - f.r * att)
            },
            0.0,
            1.0,
            64,
            16,
        );
        let c = SphereWalkConfig::new(sigma_t, 0.0, 0.0, eta, radius, vec![0.0, 1.0], 40_000, 3);
        let r = sphere_walk(&c).unwrap();
        assert_eq!(r.scattered(), 0.0);
        let got = r.exit_unscattered;
        assert!(
            (got.mean - want).abs() < 4.0 * got.std_error,
            "{got:?} vs {want}"
        );
        assert!(want > 0.2 && want < 0.6, "{want}");
    }

    #[test]
    fn single_scattering_of_a_small_isotropic_sphere_matches_quadrature() {
        // eta = 1, isotropic, optical radius sigma_t R = 0.5. Uniform radiance L
        // outside: the radiance arriving unscattered at x from direction w is L exp(-
        // sigma_t s(x, w)), s the distance to the surface, so first collisions happen
        // at rate sigma_s L 4 pi P(x) per unit volume, with P(x) = (1/4 pi) int exp(-
        // sigma_t s(x, w)) dw the probability that a uniformly directed ray from x
        // leaves unscattered; each leaves unscattered with probability P(x) again. Per
        // unit power entering (pi L times the area 4 pi R^2):
        //     single = sigma_s int_V P^2 dV / (pi R^2),
        // with P(r) = 1/2 int_-1^1 exp(-sigma_t (-r mu + sqrt(R^2 - r^2 (1 - mu^2))))
        // dmu at distance r from the centre. The unscattered crossing is int_0^1 2 mu
        // exp(-2 sigma_t R mu) dmu. Both by Gauss-Legendre (smooth integrands: 1e-10
        // relative). The walk's 2e5 walks give standard errors of ~0.2 %, tested at 4.
        let (sigma_a, sigma_s, radius) = (0.1, 0.4, 1.0);
        let sigma_t = sigma_a + sigma_s;
        let p = |r: f64| {
            0.5 * integrate(
                &|mu: f64| {
                    let s = -r * mu + (radius * radius - r * r * (1.0 - mu * mu)).sqrt();
                    (-sigma_t * s).exp()
                },
                -1.0,
                1.0,
                32,
                4,
            )
        };
        let volume = integrate(
            &|r: f64| 4.0 * std::f64::consts::PI * r * r * p(r) * p(r),
            0.0,
            radius,
            32,
            4,
        );
        let single = sigma_s * volume / (std::f64::consts::PI * radius * radius);
        let unscattered = integrate(
            &|mu: f64| 2.0 * mu * (-2.0 * sigma_t * radius * mu).exp(),
            0.0,
            1.0,
            32,
            1,
        );
        let c = SphereWalkConfig::new(
            sigma_a,
            sigma_s,
            0.0,
            1.0,
            radius,
            vec![0.0, 2.0],
            200_000,
            11,
        );
        let r = sphere_walk(&c).unwrap();
        let s = r.exit_single;
        assert!(
            (s.mean - single).abs() < 4.0 * s.std_error,
            "{s:?} vs {single}"
        );
        let u = r.exit_unscattered;
        assert!(
            (u.mean - unscattered).abs() < 4.0 * u.std_error,
            "{u:?} vs {unscattered}"
        );
        // eta = 1: nothing reflects.
        assert_eq!(r.exit_single_reflected.mean, 0.0);
        // Every exit is within the diameter: the one bin [0, 2R) holds all of it.
        let area = std::f64::consts::PI * 4.0 * radius * radius;
        assert!((r.bins[0].total.mean * area - r.exit.mean).abs() < 1e-12);
        assert!((r.bins[0].single.mean * area - s.mean).abs() < 1e-12);
    }

    #[test]
    fn a_large_sphere_reflects_like_the_semi_infinite_medium() {
        // R = 1000 reduced mean free paths at alpha' = 0.95 (diffusion length ~2.6
        // mfp): curvature changes the reflectance by O(2.6 / 1000), far below the
        // walks' standard errors (~0.4 % each at 20000 walks), so the sphere's
        // scattered exit and the semi-infinite slab's diffuse reflectance agree within
        // 4 combined standard errors, and so do their singly scattered parts (at eta
        // 1.3 the slab's single tally includes single scattering after an internal
        // reflection, which the sphere counts apart; in the semi-infinite slab there is
        // none: a ray mirrored down can only come back by scattering).
        let (sigma_a, sigma_s, g, eta) = (0.05, 1.9, 0.5, 1.3);
        let mfp = 1.0 / (sigma_a + sigma_s * (1.0 - g));
        let edges: Vec<f64> = [0.0, 0.5, 1.0, 2.0, 4.0].iter().map(|e| e * mfp).collect();
        let c = SphereWalkConfig::new(
            sigma_a,
            sigma_s,
            g,
            eta,
            1000.0 * mfp,
            edges.clone(),
            20_000,
            5,
        );
        let s = sphere_walk(&c).unwrap();
        let mut slab = RandomWalkConfig::new(sigma_a, sigma_s, g, eta, edges, 20_000, 6);
        slab.incidence = Incidence::Diffuse;
        let w = random_walk(&slab).unwrap();
        let se = (s.exit.std_error.powi(2) + w.reflectance.std_error.powi(2)).sqrt();
        assert!(
            (s.scattered() - w.reflectance.mean).abs() < 4.0 * se,
            "{} vs {} +- {se}",
            s.scattered(),
            w.reflectance.mean
        );
        let single = s.exit_single.mean + s.exit_single_reflected.mean;
        let se1 = (s.exit_single.std_error.powi(2) + w.reflectance_single.std_error.powi(2)).sqrt();
        assert!(
            (single - w.reflectance_single.mean).abs() < 4.0 * se1,
            "{single} vs {:?}",
            w.reflectance_single
        );
        assert!(s.exit_unscattered.mean < 1e-12);
        // The binned exitance near the entry agrees too (the sphere's surface within
        // 4 mfp is flat to 1e-5).
        for (a, b) in s.bins.iter().zip(&w.bins) {
            let se = (a.multiple.std_error.powi(2) + b.multiple.std_error.powi(2)).sqrt();
            assert!(
                (a.multiple.mean - b.multiple.mean).abs() < 4.0 * se,
                "{a:?} vs {b:?}"
            );
        }
    }

    #[test]
    fn deterministic_for_a_seed() {
        let c = SphereWalkConfig::new(0.1, 1.0, 0.5, 1.3, 2.0, vec![0.0, 0.5, 2.0], 10_000, 9);
        assert_eq!(sphere_walk(&c).unwrap(), sphere_walk(&c).unwrap());
    }
}
