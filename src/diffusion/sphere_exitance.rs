//! What a render of a diffusion model lets out of a uniformly lit sphere: the model's
//! side of the comparison with the sphere's random walk ([`super::sphere_walk`](mod@super::sphere_walk)).
//!
//! # The quantity
//!
//! The renderer (`renderer/src/integrators/subsurface.rs`) integrates the BSSRDF over
//! the object's surface: for light leaving at `x_o` its probe rays find entry points
//! `x_i` on the surface, and the model is evaluated at the real points, normals and
//! directions, the radial profiles at the Euclidean distance `|x_o - x_i|` (the probe
//! reaches every point within the sampler's largest radius, whose outer mass is below
//! 1e-9 of the total, [`super::RadiusSampler::truncated_mass`]). A sphere of radius `R`
//! under radiance uniform over every outside direction lets out, per unit power
//! entering (`pi T_avg` per unit area, `T_avg = int_0^1 T(mu) 2 mu dmu` the Fresnel
//! transmittance of diffuse light),
//!
//! ```text
//!     F = 1/(pi T_avg) int_A dA_i int dw_i cos theta_i int dw_o cos theta_o S(x_i, w_i; x_o, w_o)
//!       = int_A dA_i int dw_i cos theta_i S(x_i, w_i; x_o, n_o) / T(n_o),
//! ```
//!
//! since every model's `S` depends on `w_o` only through its Fresnel factor `T(w_o)`
//! (whose cosine-weighted integral is `pi T_avg`). By symmetry the inner integral
//! depends on `x_i` only through the chord `r = |x_o - x_i|`, and the sphere's surface
//! at chords between `r` and `r + dr` from a point has the area `2 pi r dr` of a flat
//! annulus (the zone at polar angle `theta` has area `2 pi R^2 sin theta dtheta`, and
//! `r = 2 R sin(theta / 2)` gives `r dr = R^2 sin theta dtheta`: Archimedes' hat-box
//! theorem), up to the diameter:
//!
//! ```text
//!     F = int_0^{2R} 2 pi r g(r) dr,    g(r) = int dw_i cos theta_i S(x_i(r), w_i; x_o, n_o) / T(n_o).
//! ```
//!
//! Because every exit point of a uniformly lit sphere is alike, the mean radiance over
//! the sphere's image is `F` times the power entering per unit area over `pi`,
//! whatever the angular distribution of the exit (`int L(mu) 2 mu dmu` is the
//! exitance over `pi`): `F` is the number to compare with the walk's exit.
//!
//! # The models
//!
//! - **Standard and better dipoles**: `S = T(w_i) R(r) T(w_o) / (pi N)` with `N` the
//!   exit normalisation (1 for the standard dipole as published), so `g(r) = f R(r)`,
//!   `f` the [`DiffusionModel::exit_fraction`], and `F = f int_0^{2R} 2 pi r R(r) dr`:
//!   the flat model's reflectance within a chord of the diameter. These models see the
//!   distance only; curvature changes nothing else for them, and as `R -> inf` `F`
//!   is [`DiffusionModel::rendered_reflectance`].
//! - **Directional dipole**: `S_d` depends on the normals and on the refracted
//!   direction, so `g(r)` is integrated over `w_i` at the sphere's geometry
//!   ([`chord_density`]: 16-point Gauss-Legendre in `cos theta_i`, 32 midpoints in
//!   azimuth, 16 of them by the mirror symmetry about the plane of `x_i`, `x_o` and
//!   the centre). This is the model under diffuse light, not at normal incidence.
//!
//! The radial integral uses the nodes of the profiles' tables
//! ([`super::profile`]: geometric from `1e-4 l'`, 32 a decade, 8-point Gauss-Legendre
//! in each interval), split at the caller's bin edges, up to `2R`.

use std::f64::consts::{PI, TAU};

use glam::DVec3;

use super::{transmittance_outside, DiffusionModel, RadialProfile};
use crate::quadrature::gauss_legendre;

/// Gauss-Legendre points in `cos theta_i` of [`chord_density`] in [`sphere_exitance`].
pub const DIRECTION_COSINES: usize = 16;
/// Azimuths (midpoints on `[0, 2 pi)`) of [`chord_density`] in [`sphere_exitance`].
pub const DIRECTION_AZIMUTHS: usize = 32;

/// Nodes a decade and first node of the radial quadrature (those of the profiles'
/// tables, [`super::profile`]).
const NODES_PER_DECADE: usize = 32;
const FIRST_NODE_MFP: f64 = 1e-4;

/// A model's exit from a uniformly lit sphere, per unit power entering.
#[derive(Debug, Clone, PartialEq)]
pub struct SphereExitance {
    /// `F`, everything the model lets out (module docs).
    pub total: f64,
    /// Its part at chords in each bin `[edges[j], edges[j + 1])` (bins beyond the
    /// diameter hold 0).
    pub bins: Vec<f64>,
}

/// `2 pi r g(r)`: the model's exit per unit chord at chord `r` from where it leaves,
/// on a sphere of `radius` (module docs), with `n_mu` Gauss-Legendre cosines and
/// `n_phi` (even) azimuth midpoints over the incident hemisphere. Valid for every
/// model; [`sphere_exitance`] uses it for the directional dipole.
pub fn chord_density(
    model: &DiffusionModel,
    radius: f64,
    r: f64,
    n_mu: usize,
    n_phi: usize,
) -> f64 {
    let eta = model.coefficients().eta();
    let theta = 2.0 * (0.5 * r / radius).min(1.0).asin();
    let (sin, cos) = theta.sin_cos();
    let xo = DVec3::new(0.0, 0.0, radius);
    let no = DVec3::Z;
    let ni = DVec3::new(sin, 0.0, cos);
    let xi = radius * ni;
    // The tangent frame at x_i: t1 in the plane of x_i, x_o and the centre.
    let t1 = DVec3::new(cos, 0.0, -sin);
    let t2 = DVec3::Y;
    let rule = gauss_legendre(n_mu);
    let half = n_phi / 2;
    let d_phi = PI / half as f64;
    let mut sum = 0.0;
    for (x, w) in rule.nodes.iter().zip(&rule.weights) {
        let mu = 0.5 * (x + 1.0);
        let s = (1.0 - mu * mu).max(0.0).sqrt();
        let mut ring = 0.0;
        for k in 0..half {
            let phi = (k as f64 + 0.5) * d_phi;
            let wi = mu * ni + s * (phi.cos() * t1 + phi.sin() * t2);
            ring += model.bssrdf(xi, ni, wi, xo, no, no);
        }
        // dw = dmu dphi; the half ring counts twice (mirror symmetry in y).
        sum += 0.5 * w * mu * 2.0 * d_phi * ring;
    }
    let t_o = transmittance_outside(1.0, eta);
    if t_o > 0.0 {
        TAU * r * sum / t_o
    } else {
        0.0
    }
}

/// `int_0^{2 radius} density(r) dr`, split at `edges` into bins, by the profiles'
/// geometric nodes (module docs); `l` the reduced mean free path.
fn integrate_chords(
    density: &dyn Fn(f64) -> f64,
    l: f64,
    radius: f64,
    edges: &[f64],
) -> SphereExitance {
    let diameter = 2.0 * radius;
    let ratio = 10f64.powf(1.0 / NODES_PER_DECADE as f64);
    let mut nodes = vec![0.0];
    let mut x = FIRST_NODE_MFP * l;
    while x < diameter {
        nodes.push(x);
        x *= ratio;
    }
    nodes.extend(edges.iter().copied().filter(|&e| e > 0.0 && e < diameter));
    nodes.push(diameter);
    nodes.sort_by(f64::total_cmp);
    nodes.dedup();
    let rule = gauss_legendre(8);
    let n_bins = edges.len().saturating_sub(1);
    let mut bins = vec![0.0; n_bins];
    let mut total = 0.0;
    for w in nodes.windows(2) {
        let (a, b) = (w[0], w[1]);
        let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
        let m: f64 = rule
            .nodes
            .iter()
            .zip(&rule.weights)
            .map(|(x, wt)| wt * density(mid + half * x))
            .sum::<f64>()
            * half;
        total += m;
        if n_bins > 0 && mid < edges[n_bins] && mid >= edges[0] {
            let j = edges.partition_point(|&e| e <= mid) - 1;
            bins[j.min(n_bins - 1)] += m;
        }
    }
    SphereExitance { total, bins }
}

/// What a render of `model` lets out of a uniformly lit sphere of `radius` (same unit
/// as the coefficients), per unit power entering, in total and per chord bin of
/// `edges` (ascending; may be empty); see the [module docs](self).
pub fn sphere_exitance(model: &DiffusionModel, radius: f64, edges: &[f64]) -> SphereExitance {
    let l = model.mean_free_path();
    match model {
        DiffusionModel::Directional(_) => integrate_chords(
            &|r| chord_density(model, radius, r, DIRECTION_COSINES, DIRECTION_AZIMUTHS),
            l,
            radius,
            edges,
        ),
        DiffusionModel::Standard(_) | DiffusionModel::Better(_) => {
            let f = model.exit_fraction();
            integrate_chords(&|r| f * TAU * r * model.profile(r), l, radius, edges)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diffusion::ModelKind;

    fn models(alpha: f64, g: f64, eta: f64) -> Vec<DiffusionModel> {
        // sigma_t' = 1: lengths in reduced mean free paths.
        let sigma_s = alpha / (1.0 - g);
        ModelKind::ALL
            .iter()
            .map(|k| k.build(1.0 - alpha, sigma_s, g, eta).unwrap())
            .collect()
    }

    #[test]
    fn dipoles_on_a_large_sphere_let_out_their_rendered_reflectance() {
        // R = 1e6 mfp: the mass beyond the diameter is exp(-sigma_tr 2e6), nothing;
        // the quadrature is that of the profiles' own tables (rounding-level against
        // the closed forms), so 1e-9 relative.
        for m in &models(0.99, 0.0, 1.3)[..2] {
            let f = sphere_exitance(m, 1e6, &[]).total;
            let want = m.rendered_reflectance();
            assert!(
                (f - want).abs() < 1e-9 * want,
                "{}: {f} vs {want}",
                m.kind().name()
            );
        }
    }

    #[test]
    fn the_quadrature_over_directions_reproduces_the_dipoles() {
        // The dipoles' g(r) is f R(r) exactly; the direction quadrature of
        // chord_density integrates T(w_i) cos theta_i / (pi N) over the hemisphere
        // (16 Gauss-Legendre cosines: the Fresnel factor is smooth in mu except its
        // kink-free rise near grazing, 1e-5 relative), which checks both the
        // quadrature and the normalisation T_avg = N (and 1 - 2 C1(1/eta) for the
        // standard dipole's exit) against the 1-D path.
        for m in &models(0.95, 0.3, 1.4)[..2] {
            for r in [0.01, 0.5, 3.0, 15.0] {
                let quad = chord_density(m, 8.0, r, DIRECTION_COSINES, DIRECTION_AZIMUTHS);
                let want = m.exit_fraction() * TAU * r * m.profile(r);
                assert!(
                    (quad - want).abs() < 1e-5 * want,
                    "{} at {r}: {quad} vs {want}",
                    m.kind().name()
                );
            }
        }
    }

    #[test]
    fn the_sphere_truncates_the_dipoles_at_its_diameter() {
        // On a sphere of 4 mfp radius the dipoles lose the profile's mass beyond a
        // chord of 8 mfp, the closed form of the standard dipole's mass within r
        // (StandardDipole::reflectance_within) times its exit fraction.
        let m = &models(0.999, 0.0, 1.3)[0];
        let DiffusionModel::Standard(sd) = m else {
            unreachable!()
        };
        let f = sphere_exitance(m, 4.0, &[]).total;
        let want = m.exit_fraction() * sd.reflectance_within(8.0);
        assert!((f - want).abs() < 1e-9 * want, "{f} vs {want}");
        assert!(f < 0.97 * m.rendered_reflectance(), "{f}");
    }

    #[test]
    fn bins_add_up_to_the_total_within_their_edges() {
        let edges = [0.0, 0.5, 2.0, 10.0, 40.0];
        for m in &models(0.99, 0.5, 1.3) {
            let e = sphere_exitance(m, 10.0, &edges);
            // The last bin reaches beyond the diameter: the bins hold everything.
            let sum: f64 = e.bins.iter().sum();
            assert!((sum - e.total).abs() < 1e-12 * e.total, "{e:?}");
            assert!(e.bins.iter().all(|&b| b > 0.0), "{e:?}");
        }
    }

    #[test]
    fn directional_dipole_direction_quadrature_is_converged() {
        // Doubling both direction counts changes the directional dipole's exit by
        // less than 0.3 % (its S_d is clamped at 0, a kink the rule does not resolve
        // exactly), on a sphere of 20 mfp, at two albedos.
        for alpha in [0.9, 0.999] {
            let m = &models(alpha, 0.0, 1.3)[2];
            let l = m.mean_free_path();
            let coarse = integrate_chords(
                &|r| chord_density(m, 20.0, r, DIRECTION_COSINES, DIRECTION_AZIMUTHS),
                l,
                20.0,
                &[],
            )
            .total;
            let fine = integrate_chords(
                &|r| chord_density(m, 20.0, r, 2 * DIRECTION_COSINES, 2 * DIRECTION_AZIMUTHS),
                l,
                20.0,
                &[],
            )
            .total;
            assert!(
                (coarse - fine).abs() < 3e-3 * fine,
                "{alpha}: {coarse} vs {fine}"
            );
        }
    }
}
