//! Volumetric path tracing: surfaces and participating media, next-event estimation
//! through media, MIS between light sampling and phase/BSDF sampling.
//!
//! The structure is [`super::path`]'s with media added (pbrt-v4's `VolPathIntegrator`
//! and Mitsuba 3's `volpathmis` are the models):
//!
//! 1. **Free flight.** Along every segment that runs inside a medium the medium samples
//!    where the light interacts ([`crate::media::Medium::sample`]): spectral MIS over
//!    the channels for homogeneous media, null-scattering tracking for grids; either
//!    way the throughput weight is bounded, so chromatic media render without colour
//!    noise. A scattering event is a path vertex like a surface vertex, and counts one
//!    segment towards `max_depth`.
//! 2. **Next-event estimation** from medium and surface vertices: a light sample and its
//!    transmittance, traced through every null surface (medium boundaries) between the
//!    vertex and the light, each medium's transmittance multiplied in (exact in
//!    homogeneous media, ratio tracking in grids). Any other surface blocks it. The
//!    sample is weighted against phase/BSDF sampling by the power heuristic on the
//!    directional densities; emission found by phase/BSDF sampling is weighted the
//!    other way, using the density of the direction that left the last scattering
//!    vertex (null surfaces crossed since do not change it).
//! 3. **Medium tracking.** Crossing a surface that is a medium boundary (it names an
//!    interior or exterior medium) puts the path in the medium on the side it leaves
//!    to ([`Scene::medium_after`]); other surfaces keep the current medium. The camera
//!    starts in its `camera.medium`.
//! 4. **Russian roulette** from segment `rr_depth` on continues with probability
//!    `q = min(1, max_c beta_c eta^2)`: only paths whose throughput has fallen below 1
//!    are played, and a survivor's throughput is lifted back to 1. Mitsuba caps `q` at
//!    0.95, which in a medium of albedo 0.9998 (whole milk) kills a path that still
//!    carries almost all of its energy with probability 5 % per event, and divides the
//!    survivors by `0.95^n`: after 100 events a weight of 170 on a path that survived
//!    with probability 0.6 %, i.e. fireflies. Without the cap the weight of a surviving
//!    path never exceeds 1 (times its colour ratio), and paths end at the rate the
//!    medium absorbs.
//!
//! With [`LightSampling::Bsdf`] step 2 is skipped: light is found only by phase and BSDF
//! sampling. [`super::volpath_reference`] is an independent, simpler estimator for
//! cross-checks.

use glam::DVec3;
use microscatter::sampling::{Frame, Pcg32};

use super::path::{power_heuristic, PathStats};
use crate::geometry::{Ray, RaySegment, SurfaceInteraction, SurfacePoint};
use crate::lights::{Light, LightSample, LightTarget};
use crate::media::MediumPhase;
use crate::scene::{LightSampling, PathSettings, Scene};
use crate::spectrum::Spectrum;

/// Null surfaces crossed in a row (by a path or a shadow ray) before it is given up.
const MAX_NULL_CROSSINGS: u32 = 256;

/// The continuation probability of Russian roulette for throughput `beta` (see the
/// [module docs](self)): `min(1, max_c beta_c eta_scale)`.
#[inline]
pub fn roulette_probability(beta: Spectrum, eta_scale: f64) -> f64 {
    (beta.max_value() * eta_scale).clamp(0.0, 1.0)
}

/// What a shadow ray starts from.
#[derive(Clone, Copy)]
enum Origin<'a> {
    /// A surface (offset along its normal when spawning).
    Surface(&'a SurfaceInteraction),
    /// A point inside a medium (no offset needed).
    Medium(DVec3),
}

impl Origin<'_> {
    fn point(&self) -> SurfacePoint {
        match self {
            Origin::Surface(h) => h.surface_point(),
            Origin::Medium(p) => SurfacePoint {
                point: *p,
                error: DVec3::ZERO,
                normal: DVec3::Z,
            },
        }
    }
}

/// The segment from `from` to the light sample's target.
fn segment_to(from: &SurfacePoint, target: &LightTarget, wi: DVec3) -> RaySegment {
    match target {
        LightTarget::Surface(p) => from.spawn_ray_to(p),
        LightTarget::Point(p) => from.spawn_ray_to_point(*p),
        LightTarget::Infinite => RaySegment {
            ray: from.spawn_ray(wi),
            t_max: f64::INFINITY,
        },
    }
}

/// The transmittance from `origin` to a light sample, starting in `medium`: through
/// null surfaces (changing medium at boundaries), zero at any other surface.
fn transmittance(
    scene: &Scene,
    origin: Origin,
    sample: &LightSample,
    mut medium: Option<u32>,
    rng: &mut Pcg32,
    stats: &mut PathStats,
) -> Spectrum {
    let mut tr = Spectrum::ONE;
    let mut seg = segment_to(&origin.point(), &sample.target, sample.wi);
    for _ in 0..=MAX_NULL_CROSSINGS {
        stats.shadow_rays += 1;
        let hit = scene.geometry.intersect(&seg.ray, seg.t_max);
        let t_end = hit.as_ref().map_or(seg.t_max, |h| h.t);
        if let Some(m) = medium {
            tr *= scene.media[m as usize].transmittance(&seg.ray, t_end, rng);
            if tr.is_black() {
                return Spectrum::ZERO;
            }
        }
        let Some(hit) = hit else {
            return tr;
        };
        if !scene.material(&hit).is_null() {
            return Spectrum::ZERO;
        }
        medium = scene.medium_after(&hit, seg.ray.direction, medium);
        seg = segment_to(&hit.surface_point(), &sample.target, sample.wi);
    }
    Spectrum::ZERO
}

/// One light sample for the vertex `origin` (in `medium` on the side of the light),
/// with `scattering(wi) -> (f, pdf)` the phase function or BSDF times cosine and its
/// sampling density: the MIS-weighted contribution, not yet times the throughput.
#[allow(clippy::too_many_arguments)]
fn next_event(
    scene: &Scene,
    origin: Origin,
    medium_towards: impl Fn(DVec3) -> Option<u32>,
    scattering: impl Fn(DVec3) -> (Spectrum, f64),
    rng: &mut Pcg32,
    stats: &mut PathStats,
) -> Spectrum {
    let u_light = rng.next_f64();
    let u = rng.next_2d();
    let Some((i, pick)) = scene.light_sampler.sample(u_light) else {
        return Spectrum::ZERO;
    };
    let light: &Light = &scene.lights[i];
    let p = origin.point().point;
    let Some(ls) = light.sample_li(p, u) else {
        return Spectrum::ZERO;
    };
    if !(ls.pdf > 0.0) || ls.radiance.is_black() {
        return Spectrum::ZERO;
    }
    let (f, scatter_pdf) = scattering(ls.wi);
    if f.is_black() {
        return Spectrum::ZERO;
    }
    let tr = transmittance(scene, origin, &ls, medium_towards(ls.wi), rng, stats);
    if tr.is_black() {
        return Spectrum::ZERO;
    }
    let p_light = pick * ls.pdf;
    let w = if ls.is_delta {
        1.0
    } else {
        power_heuristic(p_light, scatter_pdf)
    };
    f * ls.radiance * tr * (w / p_light)
}

/// The radiance arriving at the camera along `ray`: one sample of the volumetric
/// path-space integral.
pub fn radiance(
    scene: &Scene,
    settings: &PathSettings,
    mut ray: Ray,
    rng: &mut Pcg32,
    stats: &mut PathStats,
) -> Spectrum {
    let max_depth = if settings.max_depth < 0 {
        u32::MAX
    } else {
        settings.max_depth as u32
    };
    let nee = settings.sampling == LightSampling::Mis && !scene.lights.is_empty();
    let mut radiance = Spectrum::ZERO;
    let mut beta = Spectrum::ONE;
    let mut medium = scene.camera_medium;
    let mut depth: u32 = 1;
    let mut prev_point = ray.origin;
    let mut prev_pdf = 1.0;
    let mut prev_specular = true;
    let mut eta_scale = 1.0;
    let mut null_crossings = 0;

    loop {
        stats.rays += 1;
        let hit = scene.geometry.intersect(&ray, f64::INFINITY);

        // Free flight through the medium the ray is in.
        if let Some(m) = medium {
            let m = &scene.media[m as usize];
            let t_max = hit.as_ref().map_or(f64::INFINITY, |h| h.t);
            let event = m.sample(&ray, t_max, beta, rng);
            beta *= event.weight;
            if beta.is_black() || !beta.is_finite() {
                break;
            }
            if let Some(t) = event.scatter {
                if depth >= max_depth {
                    break;
                }
                null_crossings = 0;
                let p = ray.at(t);
                let phase: &MediumPhase = &m.phase;
                let incident = ray.direction;
                if nee {
                    radiance += beta
                        * next_event(
                            scene,
                            Origin::Medium(p),
                            |_| medium,
                            |wi| {
                                let c = incident.dot(wi);
                                (phase.eval(c), phase.pdf(c))
                            },
                            rng,
                            stats,
                        );
                }
                let u_channel = rng.next_f64();
                let s = phase.sample(incident, u_channel, rng.next_2d());
                beta *= s.weight;
                prev_point = p;
                prev_pdf = s.pdf;
                prev_specular = false;
                ray = Ray::new(p, s.direction);
                depth += 1;
                if depth > settings.rr_depth {
                    let q = roulette_probability(beta, eta_scale);
                    if q < 1.0 {
                        if q <= 0.0 || rng.next_f64() >= q {
                            break;
                        }
                        beta = beta / q;
                    }
                }
                continue;
            }
        }

        let Some(hit) = hit else {
            if !(depth == 1 && settings.hide_emitters) {
                for &i in &scene.infinite_lights {
                    let light = &scene.lights[i];
                    let le = light.escaped_radiance(ray.direction);
                    if le.is_black() {
                        continue;
                    }
                    let w = if prev_specular || !nee {
                        1.0
                    } else {
                        let p_light = scene.light_sampler.pmf(i)
                            * light.pdf_li(prev_point, ray.direction, None);
                        power_heuristic(prev_pdf, p_light)
                    };
                    radiance += beta * le * w;
                }
            }
            break;
        };

        if let Some(i) = scene.area_light(&hit) {
            if !(depth == 1 && settings.hide_emitters) {
                let light = &scene.lights[i];
                let le = light.emitted_radiance(hit.geometric_normal, -ray.direction);
                if !le.is_black() {
                    let w = if prev_specular || !nee {
                        1.0
                    } else {
                        let p_light = scene.light_sampler.pmf(i)
                            * light.pdf_li(prev_point, ray.direction, Some(&hit));
                        power_heuristic(prev_pdf, p_light)
                    };
                    radiance += beta * le * w;
                }
            }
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

        if nee && !material.is_specular() {
            radiance += beta
                * next_event(
                    scene,
                    Origin::Surface(&hit),
                    |wi| scene.medium_after(&hit, wi, medium),
                    |wi_world| {
                        let wi = frame.to_local(wi_world);
                        (material.eval(wo, wi) * wi.z.abs(), material.pdf(wo, wi))
                    },
                    rng,
                    stats,
                );
        }

        let u_lobe = rng.next_f64();
        let u = rng.next_2d();
        let Some(s) = material.sample(wo, u_lobe, u) else {
            break;
        };
        let weight = s.weight();
        if weight.is_black() {
            break;
        }
        beta *= weight;
        prev_specular = s.lobe.is_specular();
        prev_pdf = s.pdf;
        prev_point = hit.point;
        if s.lobe.is_transmission() {
            eta_scale *= s.eta * s.eta;
        }
        let wi = frame.to_world(s.wi);
        medium = scene.medium_after(&hit, wi, medium);
        ray = hit.spawn_ray(wi);
        depth += 1;

        if depth > settings.rr_depth {
            let q = roulette_probability(beta, eta_scale);
            if q < 1.0 {
                if q <= 0.0 || rng.next_f64() >= q {
                    break;
                }
                beta = beta / q;
            }
        }
    }
    radiance
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roulette_only_plays_paths_below_unit_throughput() {
        assert_eq!(roulette_probability(Spectrum::rgb(2.0, 0.1, 0.1), 1.0), 1.0);
        assert_eq!(roulette_probability(Spectrum::splat(0.3), 1.0), 0.3);
        assert_eq!(roulette_probability(Spectrum::splat(0.3), 4.0), 1.0);
        assert_eq!(roulette_probability(Spectrum::ZERO, 1.0), 0.0);
    }
}
