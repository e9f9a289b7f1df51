//! The brute-force reference: a volumetric random walk in a homogeneous slab, semi-infinite
//! or of finite thickness, under smooth dielectric boundaries, tallying the radiant
//! exitance in radial bins and the transmittance through the bottom face.
//!
//! # Setting
//!
//! The medium fills `-thickness < z < 0` with coefficients `sigma_a`, `sigma_s` (per
//! unit length), a Henyey-Greenstein phase function of asymmetry `g`, and relative
//! index `eta = n_inside / n_outside` against the outside `z > 0` (and, for a finite
//! slab, the same outside medium below `z = -thickness`). `thickness` is in the unit of
//! length of the coefficients; `f64::INFINITY` (the default of
//! [`RandomWalkConfig::new`]) is the semi-infinite medium of the diffusion models. Unit power enters at the origin
//! at normal incidence (or, with [`Incidence::Diffuse`], from an evenly bright sky): the walk starts at the origin heading straight down with
//! weight 1 (the specular reflection `F(0)` of the entry is not part of the tally, so
//! every result is *per unit power entering*, the normalisation of the diffusion
//! profiles).
//!
//! # The walk
//!
//! Free flights are exponential in `sigma_t = sigma_a + sigma_s`; at each collision the
//! weight is multiplied by the single-scattering albedo `sigma_s / sigma_t` (absorption
//! by weight) and the direction is drawn from the Henyey-Greenstein phase function
//! ([`crate::phase::HenyeyGreenstein`]). A flight that reaches `z = 0` meets the
//! boundary there: the exact Fresnel reflectance `R = fresnel::dielectric(cos, 1/eta)`
//! (total internal reflection beyond the critical angle) splits the weight, `(1 - R) w`
//! leaves and is tallied at the exit radius `rho = sqrt(x^2 + y^2)`, `R w` is mirrored
//! back and continues. A flight that reaches the bottom face `z = -thickness` of a
//! finite slab meets the same smooth boundary (the same `eta`, the same exact Fresnel
//! split): the transmitted part is tallied as transmittance, the reflected part is
//! mirrored up and continues. For `thickness = f64::INFINITY` the bottom test never
//! passes and the walk draws the same random numbers as without it (the results of a
//! semi-infinite walk are bit-for-bit those of the walk before slabs were added). Below a weight of 0.05 Russian roulette keeps a walk with
//! probability `w / 0.05` at weight 0.05. For `g = 0` directions are drawn uniformly
//! on the sphere directly (the same distribution, without a frame). All of this is unbiased; walks longer than
//! `max_events` collisions are stopped and their weight is reported as `lost_weight`.
//!
//! # Tallies
//!
//! Exits are classified by the number of collisions before them: after exactly one
//! (single scattering) or after two or more (multiple scattering), which is what the
//! dipoles model (they leave single scattering to a separate term). In a finite slab
//! light can also leave without any collision: through the bottom (Beer-Lambert,
//! `exp(-sigma_t thickness)` of the entering power at `eta = 1`) or, after a Fresnel
//! reflection at the bottom face, through the top at `rho = 0`; these exits are
//! tallied as *unscattered*, are part of the bins' `total` and of `reflectance` /
//! `transmittance`, and of neither `single` nor `multiple` (they never happen in a
//! semi-infinite medium). For each radial bin
//! `[r_j, r_{j+1})` the exitance per unit area is the tallied weight over `N pi
//! (r_{j+1}^2 - r_j^2)`, `N` the number of walks; its standard error comes from the
//! per-walk sums of the weights in the bin (a walk can leave through a bin more than
//! once). The total diffuse reflectance tallies every exit through the top, at any
//! radius; the transmittance every exit through the bottom (not binned), each with its
//! single, multiple and unscattered parts and standard errors from the per-walk sums.
//! With `sigma_a = 0`, `reflectance + transmittance + lost_weight = 1` in expectation (and exactly, walk by walk, when
//! Russian roulette never plays, e.g. at `eta = 1`).
//!
//! # Determinism
//!
//! Walks are run in chunks of 4096, chunk `c` on PCG32 stream `c` seeded with `seed`,
//! in parallel (rayon), and the chunk results are summed in chunk order, so the result
//! is bit-for-bit the same for any number of threads.

use rayon::prelude::*;

use crate::fresnel;
use crate::phase::{HenyeyGreenstein, PhaseFunction};
use crate::sampling::Pcg32;

use super::coefficients::{check_eta, check_g};
use super::DiffusionError;

/// The configuration of a random walk; see the [module docs](self).
#[derive(Debug, Clone, PartialEq)]
pub struct RandomWalkConfig {
    /// Absorption coefficient, per unit length, `>= 0`.
    pub sigma_a: f64,
    /// Scattering coefficient (not reduced), per unit length, `>= 0`.
    pub sigma_s: f64,
    /// Henyey-Greenstein asymmetry, `(-1, 1)`.
    pub g: f64,
    /// Relative index `n_inside / n_outside`, `> 0`.
    pub eta: f64,
    /// Radial bin edges, ascending from 0, same length unit as the coefficients.
    pub bin_edges: Vec<f64>,
    /// Number of walks, `> 0`.
    pub walks: u64,
    /// Seed of the PCG32 streams.
    pub seed: u64,
    /// Collisions after which a walk is stopped (its weight counted as lost).
    pub max_events: u64,
    /// Slab thickness, `> 0`, same length unit as the coefficients; `f64::INFINITY` for
    /// the semi-infinite medium (the default).
    pub thickness: f64,
    /// How the light enters: along the normal (the default, the diffusion models'
    /// normalisation) or from a uniformly bright sky ([`Incidence`]).
    pub incidence: Incidence,
}

/// The direction of the light entering at the origin.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Incidence {
    /// Along the inward normal (weight 1; no random numbers drawn).
    #[default]
    Normal,
    /// Diffuse: incident radiance uniform over the outside hemisphere (an evenly lit
    /// object). The outside direction is drawn cosine-weighted, refracted by Snell's
    /// law, and the walk starts with weight `T(theta_o) / T_avg`, `T` the Fresnel
    /// transmittance and `T_avg = int_0^1 T(mu) 2 mu d mu` (64-point Gauss-Legendre),
    /// so that results stay per unit power entering.
    Diffuse,
}

/// `int_0^1 T(mu) 2 mu dmu`, the cosine-weighted mean Fresnel transmittance from
/// outside into a medium of relative index `eta`.
pub fn diffuse_transmittance(eta: f64) -> f64 {
    let rule = crate::quadrature::gauss_legendre(64);
    rule.nodes
        .iter()
        .zip(&rule.weights)
        .map(|(&x, &w)| {
            let mu = 0.5 * (x + 1.0);
            0.5 * w * (1.0 - fresnel::dielectric(mu, eta).r) * 2.0 * mu
        })
        .sum()
}

impl RandomWalkConfig {
    /// A configuration of a semi-infinite medium (`thickness = f64::INFINITY`) with
    /// `max_events = 1e6`; set `thickness` for a finite slab.
    pub fn new(
        sigma_a: f64,
        sigma_s: f64,
        g: f64,
        eta: f64,
        bin_edges: Vec<f64>,
        walks: u64,
        seed: u64,
    ) -> Self {
        RandomWalkConfig {
            sigma_a,
            sigma_s,
            g,
            eta,
            bin_edges,
            walks,
            seed,
            max_events: 1_000_000,
            thickness: f64::INFINITY,
            incidence: Incidence::Normal,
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
        if self.thickness <= 0.0 || self.thickness.is_nan() {
            return Err(DiffusionError::InvalidRandomWalk {
                field: "thickness",
                value: self.thickness,
                reason: "the slab thickness must be > 0 (f64::INFINITY for a semi-infinite medium)",
            });
        }
        Ok(())
    }
}

/// The checks every random walk's configuration shares (the slab's here, the
/// sphere's in `sphere_walk.rs`): coefficients, `g`, `eta`, counts and bin edges, each
/// error naming the field and the value.
pub(super) fn check_walk(
    sigma_a: f64,
    sigma_s: f64,
    g: f64,
    eta: f64,
    walks: u64,
    max_events: u64,
    bin_edges: &[f64],
) -> Result<(), DiffusionError> {
    let bad = |field, value, reason| DiffusionError::InvalidRandomWalk {
        field,
        value,
        reason,
    };
    for (field, value) in [("sigma_a", sigma_a), ("sigma_s", sigma_s)] {
        if !(value.is_finite() && value >= 0.0) {
            return Err(DiffusionError::InvalidCoefficient {
                field,
                value,
                channel: None,
            });
        }
    }
    if sigma_a + sigma_s <= 0.0 {
        return Err(bad(
            "sigma_a + sigma_s",
            sigma_a + sigma_s,
            "it must be > 0",
        ));
    }
    check_g(g, None)?;
    check_eta(eta)?;
    if walks == 0 {
        return Err(bad("walks", 0.0, "it must be > 0"));
    }
    if max_events == 0 {
        return Err(bad("max_events", 0.0, "it must be > 0"));
    }
    if bin_edges.len() < 2 || bin_edges[0] != 0.0 {
        return Err(bad(
            "bin_edges[0]",
            bin_edges.first().copied().unwrap_or(f64::NAN),
            "the edges must start at 0 and hold at least two values",
        ));
    }
    for (i, w) in bin_edges.windows(2).enumerate() {
        if !(w[1] > w[0] && w[1].is_finite()) {
            return Err(bad(
                "bin_edges",
                w[1],
                if i == 0 {
                    "the edges must be finite and strictly ascending (bin_edges[1])"
                } else {
                    "the edges must be finite and strictly ascending"
                },
            ));
        }
    }
    Ok(())
}

/// The radial bins of `edges` from their sums (per bin: total, single, multiple; sum and
/// sum of squares) over `n` walks, per unit area of each annulus clipped at `max_radius`
/// (`f64::INFINITY` for a slab; a sphere's diameter, beyond which no chord reaches; a
/// bin wholly beyond it is 0).
pub(super) fn radial_bins(
    sums: &[[f64; 6]],
    edges: &[f64],
    n: f64,
    max_radius: f64,
) -> Vec<RadialBin> {
    sums.iter()
        .enumerate()
        .map(|(j, s)| {
            let (r0, r1) = (edges[j], edges[j + 1]);
            let (a0, a1) = (r0.min(max_radius), r1.min(max_radius));
            let area = std::f64::consts::PI * (a1 * a1 - a0 * a0);
            let scale = if area > 0.0 { 1.0 / area } else { 0.0 };
            RadialBin {
                r0,
                r1,
                total: Estimate::from_sums(s[0], s[1], n, scale),
                single: Estimate::from_sums(s[2], s[3], n, scale),
                multiple: Estimate::from_sums(s[4], s[5], n, scale),
            }
        })
        .collect()
}

/// A Monte Carlo estimate with its standard error.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Estimate {
    pub mean: f64,
    pub std_error: f64,
}

impl Estimate {
    /// From the sum and the sum of squares of `n` independent per-walk values, scaled by
    /// `scale` (the mean is `scale sum / n`).
    pub(super) fn from_sums(sum: f64, sum_sq: f64, n: f64, scale: f64) -> Estimate {
        let mean = sum / n;
        let var = (sum_sq / n - mean * mean).max(0.0) / (n - 1.0).max(1.0);
        Estimate {
            mean: scale * mean,
            std_error: scale * var.sqrt(),
        }
    }
}

/// The exitance of one radial bin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RadialBin {
    /// Inner radius `r_j`.
    pub r0: f64,
    /// Outer radius `r_{j+1}`.
    pub r1: f64,
    /// Exitance per unit area (per unit power entering), all orders of scattering (and,
    /// in a finite slab, the unscattered light mirrored by the bottom face, at `rho = 0`).
    pub total: Estimate,
    /// The part that left after exactly one collision.
    pub single: Estimate,
    /// The part that left after two or more collisions.
    pub multiple: Estimate,
}

/// The outcome of [`random_walk`].
#[derive(Debug, Clone, PartialEq)]
pub struct RandomWalkResult {
    /// The configuration that produced it.
    pub config: RandomWalkConfig,
    /// One entry per bin, in order.
    pub bins: Vec<RadialBin>,
    /// Total diffuse reflectance (every exit through the top, at any radius), per unit
    /// power entering.
    pub reflectance: Estimate,
    /// Its single-scattering part.
    pub reflectance_single: Estimate,
    /// Its multiple-scattering part.
    pub reflectance_multiple: Estimate,
    /// Its unscattered part (light mirrored by the bottom face of a finite slab; 0 in a
    /// semi-infinite medium).
    pub reflectance_unscattered: Estimate,
    /// Total transmittance (every exit through the bottom face), per unit power
    /// entering; 0 in a semi-infinite medium.
    pub transmittance: Estimate,
    /// Its single-scattering part.
    pub transmittance_single: Estimate,
    /// Its multiple-scattering part.
    pub transmittance_multiple: Estimate,
    /// Its unscattered part (Beer-Lambert, with the Fresnel interreflections of the two
    /// faces).
    pub transmittance_unscattered: Estimate,
    /// Weight of walks stopped at `max_events`, per walk.
    pub lost_weight: f64,
    /// Mean number of collisions per walk.
    pub mean_events: f64,
}

/// One walk's exits through a face, by order: `[single, multiple, unscattered]`.
type Orders = [f64; 3];

/// Add `(sum, square)` of a walk's exits through a face to `acc`: total, single,
/// multiple, unscattered.
fn add_face(acc: &mut [f64; 8], o: Orders) {
    let t = o[0] + o[1] + o[2];
    acc[0] += t;
    acc[1] += t * t;
    for k in 0..3 {
        acc[2 + 2 * k] += o[k];
        acc[3 + 2 * k] += o[k] * o[k];
    }
}

/// Add `other`'s per-bin sums to `bins` (the walks' chunks, merged).
pub(super) fn merge_bins(bins: &mut [[f64; 6]], other: &[[f64; 6]]) {
    for (a, b) in bins.iter_mut().zip(other) {
        for k in 0..6 {
            a[k] += b[k];
        }
    }
}

/// Add one walk's exits to the per-bin sums of [`radial_bins`]: the exits `(bin,
/// weights)` (bins may repeat) are grouped by bin and summed, `split` turns a bin's
/// weights into (total, single, multiple), and each is added with its square.
pub(super) fn add_walk_bins<const N: usize>(
    bins: &mut [[f64; 6]],
    exits: &mut [(usize, [f64; N])],
    split: impl Fn([f64; N]) -> [f64; 3],
) {
    exits.sort_unstable_by_key(|e| e.0);
    for group in exits.chunk_by(|a, b| a.0 == b.0) {
        let mut w = [0.0; N];
        for (_, x) in group {
            for (a, v) in w.iter_mut().zip(x) {
                *a += v;
            }
        }
        let acc = &mut bins[group[0].0];
        for (k, v) in split(w).into_iter().enumerate() {
            acc[2 * k] += v;
            acc[2 * k + 1] += v * v;
        }
    }
}

/// The four estimates (total, single, multiple, unscattered) of a face's sums.
fn face_estimates(acc: &[f64; 8], n: f64) -> [Estimate; 4] {
    [0, 1, 2, 3].map(|k| Estimate::from_sums(acc[2 * k], acc[2 * k + 1], n, 1.0))
}

/// Sums over a chunk of walks (bins: total, single, multiple; sums and squares).
#[derive(Debug, Clone)]
struct Sums {
    bin: Vec<[f64; 6]>,
    /// Top face: total, single, multiple, unscattered: sum and sum of squares.
    reflectance: [f64; 8],
    /// Bottom face, the same.
    transmittance: [f64; 8],
    lost: f64,
    events: f64,
}

impl Sums {
    fn new(bins: usize) -> Sums {
        Sums {
            bin: vec![[0.0; 6]; bins],
            reflectance: [0.0; 8],
            transmittance: [0.0; 8],
            lost: 0.0,
            events: 0.0,
        }
    }

    fn add(&mut self, other: &Sums) {
        merge_bins(&mut self.bin, &other.bin);
        for k in 0..8 {
            self.reflectance[k] += other.reflectance[k];
            self.transmittance[k] += other.transmittance[k];
        }
        self.lost += other.lost;
        self.events += other.events;
    }

    /// Add one walk's per-bin weights `(bin, single, multiple, unscattered)` (bins may
    /// repeat) and its exits through the top and bottom faces.
    fn add_walk(&mut self, exits: &mut [(usize, Orders)], top: Orders, bottom: Orders) {
        add_walk_bins(&mut self.bin, exits, |[s, m, u]| [s + m + u, s, m]);
        add_face(&mut self.reflectance, top);
        add_face(&mut self.transmittance, bottom);
    }
}

pub(super) const CHUNK: u64 = 4096;
/// Below this weight a walk plays Russian roulette (survival probability `w /
/// ROULETTE_WEIGHT`, weight raised to `ROULETTE_WEIGHT`).
pub(super) const ROULETTE_WEIGHT: f64 = 0.05;

/// A uniformly distributed unit vector (the isotropic phase function, sampled without
/// building a frame around the incident direction).
pub(super) fn uniform_sphere(u: [f64; 2]) -> glam::DVec3 {
    let z = 1.0 - 2.0 * u[0];
    let r = ((1.0 - z) * (1.0 + z)).max(0.0).sqrt();
    let (sin, cos) = (std::f64::consts::TAU * u[1]).sin_cos();
    glam::DVec3::new(r * cos, r * sin, z)
}

/// Run the random walk of `config`; see the [module docs](self). Errors name the field
/// and value of an invalid configuration.
pub fn random_walk(config: &RandomWalkConfig) -> Result<RandomWalkResult, DiffusionError> {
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
    let bins = radial_bins(&sums.bin, &config.bin_edges, n, f64::INFINITY);
    let [reflectance, reflectance_single, reflectance_multiple, reflectance_unscattered] =
        face_estimates(&sums.reflectance, n);
    let [transmittance, transmittance_single, transmittance_multiple, transmittance_unscattered] =
        face_estimates(&sums.transmittance, n);
    Ok(RandomWalkResult {
        config: config.clone(),
        bins,
        reflectance,
        reflectance_single,
        reflectance_multiple,
        reflectance_unscattered,
        transmittance,
        transmittance_single,
        transmittance_multiple,
        transmittance_unscattered,
        lost_weight: sums.lost / n,
        mean_events: sums.events / n,
    })
}

/// `count` walks on stream `chunk`.
fn run_chunk(config: &RandomWalkConfig, phase: &HenyeyGreenstein, chunk: u64, count: u64) -> Sums {
    let n_bins = config.bin_edges.len() - 1;
    let edges = &config.bin_edges;
    let r_max = edges[n_bins];
    let mut sums = Sums::new(n_bins);
    let mut rng = Pcg32::new(config.seed, chunk);
    let sigma_t = config.sigma_a + config.sigma_s;
    let albedo = config.sigma_s / sigma_t;
    let inv_eta = 1.0 / config.eta;
    let isotropic = config.g == 0.0;
    // -inf for a semi-infinite medium: the bottom test below never passes.
    let z_bottom = -config.thickness;
    let t_avg = match config.incidence {
        Incidence::Normal => 1.0,
        Incidence::Diffuse => diffuse_transmittance(config.eta),
    };
    let mut exits: Vec<(usize, Orders)> = Vec::with_capacity(16);
    // The order slot of an exit after `events` collisions.
    let order = |events: u64| match events {
        0 => 2,
        1 => 0,
        _ => 1,
    };

    for _ in 0..count {
        exits.clear();
        let mut top: Orders = [0.0; 3];
        let mut bottom: Orders = [0.0; 3];
        let mut p = glam::DVec3::ZERO;
        let (mut d, mut w) = match config.incidence {
            Incidence::Normal => (glam::DVec3::NEG_Z, 1.0),
            Incidence::Diffuse => {
                let cos_o = rng.next_f64().sqrt();
                let phi = std::f64::consts::TAU * rng.next_f64();
                let f = fresnel::dielectric(cos_o, config.eta);
                let cos_t = f.cos_theta_t.unwrap_or(0.0);
                let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
                (
                    glam::DVec3::new(sin_t * phi.cos(), sin_t * phi.sin(), -cos_t),
                    (1.0 - f.r) / t_avg,
                )
            }
        };
        let mut events = 0u64;
        loop {
            let t = -(1.0 - rng.next_f64()).ln() / sigma_t;
            let z = p.z + t * d.z;
            if z >= 0.0 && d.z > 0.0 {
                // The flight reaches the boundary: split by the exact Fresnel reflectance.
                let tb = -p.z / d.z;
                p += tb * d;
                p.z = 0.0;
                let cos = d.z;
                let transmitted = (1.0 - fresnel::dielectric(cos, inv_eta).r) * w;
                if transmitted > 0.0 {
                    let rho = p.x.hypot(p.y);
                    let mut o: Orders = [0.0; 3];
                    o[order(events)] = transmitted;
                    for k in 0..3 {
                        top[k] += o[k];
                    }
                    if rho < r_max {
                        let j = edges.partition_point(|&e| e <= rho) - 1;
                        exits.push((j.min(n_bins - 1), o));
                    }
                }
                w -= transmitted;
                d.z = -d.z;
                if w <= 0.0 {
                    break;
                }
            } else if z <= z_bottom && d.z < 0.0 {
                // The flight reaches the bottom face of a finite slab: the same split.
                let tb = (z_bottom - p.z) / d.z;
                p += tb * d;
                p.z = z_bottom;
                let cos = -d.z;
                let transmitted = (1.0 - fresnel::dielectric(cos, inv_eta).r) * w;
                if transmitted > 0.0 {
                    bottom[order(events)] += transmitted;
                }
                w -= transmitted;
                d.z = -d.z;
                if w <= 0.0 {
                    break;
                }
            } else {
                p += t * d;
                events += 1;
                if events > config.max_events {
                    sums.lost += w;
                    break;
                }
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
        sums.add_walk(&mut exits, top, bottom);
    }
    sums
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn configuration_errors_name_the_field() {
        let ok = RandomWalkConfig::new(0.1, 1.0, 0.0, 1.3, vec![0.0, 1.0], 10, 1);
        assert!(random_walk(&ok).is_ok());
        let mut c = ok.clone();
        c.walks = 0;
        let e = random_walk(&c).unwrap_err();
        assert!(e.to_string().contains("walks is 0"), "{e}");
        let mut c = ok.clone();
        c.bin_edges = vec![0.0, 1.0, 1.0];
        let e = random_walk(&c).unwrap_err();
        assert!(e.to_string().contains("bin_edges is 1"), "{e}");
        let mut c = ok.clone();
        c.bin_edges = vec![0.5, 1.0];
        let e = random_walk(&c).unwrap_err();
        assert!(e.to_string().contains("bin_edges[0] is 0.5"), "{e}");
        let mut c = ok.clone();
        c.g = -1.0;
        let e = random_walk(&c).unwrap_err();
        assert!(e.to_string().contains("g is -1"), "{e}");
        for t in [0.0, -1.0, f64::NAN] {
            let mut c = ok.clone();
            c.thickness = t;
            let e = random_walk(&c).unwrap_err();
            assert!(e.to_string().contains(&format!("thickness is {t}")), "{e}");
        }
        let mut c = ok;
        c.sigma_a = f64::NAN;
        let e = random_walk(&c).unwrap_err();
        assert!(e.to_string().contains("sigma_a is NaN"), "{e}");
    }

    #[test]
    fn index_matched_pure_absorber_is_black_and_pure_scatterer_is_white() {
        // No scattering: the beam goes straight down and never returns.
        let c = RandomWalkConfig::new(1.0, 0.0, 0.0, 1.3, vec![0.0, 1.0], 1000, 3);
        let r = random_walk(&c).unwrap();
        assert_eq!(r.reflectance.mean, 0.0);
        // No absorption: every walk leaves (weight conserved), apart from the few that
        // roulette stops or that exceed max_events (none here: weight stays 1 without
        // absorption and total internal reflection does not lower it).
        let c = RandomWalkConfig::new(0.0, 1.0, 0.0, 1.0, vec![0.0, 1.0], 2000, 4);
        let r = random_walk(&c).unwrap();
        assert!(
            (r.reflectance.mean + r.lost_weight - 1.0).abs() < 1e-12,
            "{} + {}",
            r.reflectance.mean,
            r.lost_weight
        );
    }

    #[test]
    fn deterministic_for_a_seed() {
        let c = RandomWalkConfig::new(0.1, 1.0, 0.5, 1.3, vec![0.0, 0.5, 2.0], 10_000, 9);
        let a = random_walk(&c).unwrap();
        let b = random_walk(&c).unwrap();
        assert_eq!(a, b);
    }
}
