//! A deliberately simple volumetric path tracer, the reference [`super::volpath`] is
//! checked against: no next-event estimation, no MIS, and distances sampled by a
//! different method.
//!
//! - **One channel per path**: each path picks a colour channel `c` uniformly and
//!   carries only it (throughput 3 in `c`, 0 elsewhere), so free flights are analog in
//!   that channel's coefficients: no colour weights at all.
//! - **Distances**: delta tracking against the medium's majorant for every medium,
//!   homogeneous ones included (where [`super::volpath`] samples closed-form
//!   exponentials with spectral MIS). At each tentative collision the event is
//!   scattering, absorption (the path ends) or a null collision with probabilities
//!   `sigma_s,c / sigma_bar`, `sigma_a,c / sigma_bar`, `1 - sigma_t,c / sigma_bar`,
//!   weight 1.
//! - **Directions**: phase functions and BSDFs are sampled; light is found only when a
//!   path happens to hit an emitter or escape to an environment (weight 1).
//! - **Roulette**: [`super::volpath::survives_roulette`] from `rr_depth` on.
//!
//! It is slow where light is small and unbiased everywhere: a second estimator of the
//! same integral.

use microscatter::sampling::{Frame, Uniform};

use super::path::{escaped_light, hit_emission, PathStats};
use super::volpath::survives_roulette;
use crate::geometry::Ray;
use crate::scene::{PathSettings, Scene};
use crate::spectrum::Spectrum;

/// Null surfaces crossed in a row before a path is given up.
const MAX_NULL_CROSSINGS: u32 = 256;

/// Where delta tracking along a segment ended.
enum Flight {
    /// Scattered at `t`.
    Scatter(f64),
    /// Reached the end of the segment.
    Pass,
    /// Absorbed.
    Absorbed,
}

/// Analog delta tracking in channel `c` along `ray` up to `t_max` in medium `m`.
fn delta_track(
    scene: &Scene,
    m: u32,
    c: usize,
    ray: &Ray,
    t_max: f64,
    rng: &mut impl Uniform,
) -> Flight {
    let medium = &scene.media[m as usize];
    let majorant = medium.majorant();
    if majorant <= 0.0 {
        return Flight::Pass;
    }
    let Some((t0, t1)) = medium.extent(ray, t_max) else {
        return Flight::Pass;
    };
    let mut t = t0;
    loop {
        t -= (1.0 - rng.next_f64()).ln() / majorant;
        if t >= t1 {
            return Flight::Pass;
        }
        let (sigma_s, sigma_t) = medium.coefficients_at(ray.at(t));
        let u = rng.next_f64() * majorant;
        if u < sigma_s[c] {
            return Flight::Scatter(t);
        } else if u < sigma_t[c] {
            return Flight::Absorbed;
        }
    }
}

/// The radiance arriving along `ray`: one sample, by the simple estimator above.
pub fn radiance(
    scene: &Scene,
    settings: &PathSettings,
    mut ray: Ray,
    rng: &mut impl Uniform,
    stats: &mut PathStats,
) -> Spectrum {
    let max_depth = if settings.max_depth < 0 {
        u32::MAX
    } else {
        settings.max_depth as u32
    };
    let mut radiance = Spectrum::ZERO;
    let c = ((rng.next_f64() * 3.0) as usize).min(2);
    let mut beta = Spectrum::ZERO;
    beta[c] = 3.0;
    let mut medium = scene.camera_medium;
    let mut depth: u32 = 1;
    let mut eta_scale = 1.0;
    let mut null_crossings = 0;
    loop {
        stats.rays += 1;
        let hit = scene.geometry.intersect(&ray, f64::INFINITY);
        let mut scattered = None;
        if let Some(m) = medium {
            let t_max = hit.as_ref().map_or(f64::INFINITY, |h| h.t);
            match delta_track(scene, m, c, &ray, t_max, rng) {
                Flight::Absorbed => break,
                Flight::Scatter(t) => scattered = Some(t),
                Flight::Pass => {}
            }
        }
        if let Some(t) = scattered {
            if depth >= max_depth {
                break;
            }
            null_crossings = 0;
            let p = ray.at(t);
            let phase = &scene.media[medium.expect("in a medium") as usize].phase;
            let u_channel = rng.next_f64();
            let s = phase.sample(ray.direction, u_channel, rng.next_2d());
            beta *= s.weight;
            ray = Ray::new(p, s.direction);
        } else {
            let Some(hit) = hit else {
                if !(depth == 1 && settings.hide_emitters) {
                    radiance += beta * escaped_light(scene, ray.direction, ray.origin, 1.0, false);
                }
                break;
            };
            if !(depth == 1 && settings.hide_emitters) {
                radiance += beta
                    * hit_emission(scene, &hit, ray.direction, ray.origin, false, |_, _, _| 1.0);
            }
            let material = scene.material(&hit);
            if material.is_null() {
                null_crossings += 1;
                if null_crossings > MAX_NULL_CROSSINGS {
                    break;
                }
                medium = scene.medium_after(&hit, ray.direction, medium);
                ray = hit.spawn_ray(ray.direction);
                continue;
            }
            null_crossings = 0;
            if depth >= max_depth {
                break;
            }
            let frame = Frame::from_normal(hit.shading_normal);
            let wo = frame.to_local(-ray.direction);
            let u_lobe = rng.next_f64();
            let Some(s) = material.sample(wo, u_lobe, rng.next_2d()) else {
                break;
            };
            beta *= s.weight();
            if s.lobe.is_transmission() {
                eta_scale *= s.eta * s.eta;
            }
            let wi = frame.to_world(s.wi);
            medium = scene.medium_after(&hit, wi, medium);
            ray = hit.spawn_ray(wi);
        }
        if beta.is_black() || !beta.is_finite() {
            break;
        }
        depth += 1;
        if depth > settings.rr_depth && !survives_roulette(&mut beta, eta_scale, rng) {
            break;
        }
    }
    radiance
}
