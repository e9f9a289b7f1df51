//! Unidirectional path tracing with next-event estimation and multiple importance
//! sampling (Veach 1997, ch. 9; the structure of pbrt-v4's `PathIntegrator` and Mitsuba
//! 3's `path`).
//!
//! At every vertex the estimator takes two samples of the light arriving there:
//!
//! 1. **Next-event estimation**: a light chosen by [`LightSampler::balanced`], a point on
//!    it from [`Light::sample_li`], a shadow ray; weighted by the power heuristic
//!    `w = p_light^2 / (p_light^2 + p_bsdf^2)` (Veach eq. 9.13, beta = 2).
//! 2. **BSDF sampling**: the next direction; if it hits an emitter (or escapes to an
//!    environment), that emission is weighted by `p_bsdf^2 / (p_bsdf^2 + p_light^2)`,
//!    where `p_light` is the pick probability times [`Light::pdf_li`]. Delta lobes and
//!    delta lights take weight 1 (the other strategy cannot produce them).
//!
//! With [`LightSampling::Bsdf`] step 1 is skipped and emission always has weight 1: the
//! simple estimator the MIS one is tested against (same mean).
//!
//! **Depth** follows Mitsuba 3: `max_depth` counts path *segments* from the camera, so
//! emission reached by segment `k` is added when `k <= max_depth` and next-event
//! estimation at the vertex of segment `k` (a path of `k + 1` segments) when
//! `k + 1 <= max_depth`; `max_depth = 1` shows only emitters, `2` is direct lighting,
//! `-1` unbounded. Null surfaces (medium boundaries) are passed through without
//! counting a segment.
//!
//! **Russian roulette** from segment `rr_depth` on: continue with probability
//! `q = min(max_c(beta_c) * eta^2, 0.95)` and divide by `q` (Mitsuba's rule; `eta^2`
//! undoes the radiance scaling of refraction so paths inside glass are not killed for
//! it).
//!
//! Frames: shading happens in the frame of the shading normal; materials see `wo`, `wi`
//! pointing away from the surface in that frame ([`crate::materials`]).

use std::f64::consts::FRAC_1_PI;

use glam::DVec3;
use microscatter::bsdf::lambertian::sample_cosine_hemisphere;
use microscatter::fresnel;
use microscatter::sampling::{Frame, Uniform};

use super::subsurface::ScatteringOrigin;
use super::volpath::{refracted_emission_weight, refracted_escape};
use crate::geometry::{Ray, SurfaceInteraction};
use crate::lights::{Light, LightTarget};
use crate::scene::{LightSampling, PathSettings, Scene};
use crate::spectrum::Spectrum;

/// Rays a path traced, for throughput statistics.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PathStats {
    /// Closest-hit rays (camera and bounce rays).
    pub rays: u64,
    /// Shadow rays.
    pub shadow_rays: u64,
}

impl std::ops::AddAssign for PathStats {
    fn add_assign(&mut self, o: PathStats) {
        self.rays += o.rays;
        self.shadow_rays += o.shadow_rays;
    }
}

/// Null surfaces crossed in a row before a path is given up (a ray stuck in coplanar
/// null faces would otherwise never end).
const MAX_NULL_CROSSINGS: u32 = 256;

/// The power heuristic with beta = 2 for the strategy with density `a` against `b`.
#[inline]
pub fn power_heuristic(a: f64, b: f64) -> f64 {
    let (a2, b2) = (a * a, b * b);
    if a2 + b2 > 0.0 {
        a2 / (a2 + b2)
    } else {
        0.0
    }
}

/// The radiance of the lights at infinity along `direction`, for a path that left
/// `prev_point` in that direction with (solid-angle) density `prev_pdf`: each light's
/// contribution weighted by the power heuristic against next-event estimation when
/// `mis`, else by 1 (a specular or delta bounce, or no next-event estimation).
pub(crate) fn escaped_light(
    scene: &Scene,
    direction: DVec3,
    prev_point: DVec3,
    prev_pdf: f64,
    mis: bool,
) -> Spectrum {
    let mut sum = Spectrum::ZERO;
    for &i in &scene.infinite_lights {
        let light = &scene.lights[i];
        let le = light.escaped_radiance(direction);
        if le.is_black() {
            continue;
        }
        let w = if mis {
            let p_light = scene.light_sampler.pmf(i) * light.pdf_li(prev_point, direction, None);
            power_heuristic(prev_pdf, p_light)
        } else {
            1.0
        };
        sum += le * w;
    }
    sum
}

/// The radiance the area light at `hit` (if the surface emits) sends back along the
/// ray that found it, `direction`, from a path that left `prev_point`: weighted by
/// `weight(light index, light, p_light)` when `mis`, `p_light` being the density with
/// which next-event estimation from `prev_point` picks this point (pick probability
/// times solid-angle density), else by 1.
pub(crate) fn hit_emission(
    scene: &Scene,
    hit: &SurfaceInteraction,
    direction: DVec3,
    prev_point: DVec3,
    mis: bool,
    weight: impl FnOnce(usize, &Light, f64) -> f64,
) -> Spectrum {
    let Some(i) = scene.area_light(hit) else {
        return Spectrum::ZERO;
    };
    let light = &scene.lights[i];
    let le = light.emitted_radiance(hit.geometric_normal, -direction);
    if le.is_black() || !mis {
        return le;
    }
    let p_light = scene.light_sampler.pmf(i) * light.pdf_li(prev_point, direction, Some(hit));
    le * weight(i, light, p_light)
}

/// Whether the shadow connection to a sampled light point is unblocked.
pub(crate) fn unoccluded(
    scene: &Scene,
    hit: &SurfaceInteraction,
    wi: DVec3,
    target: &LightTarget,
) -> bool {
    match target {
        LightTarget::Surface(p) => !scene.geometry.segment_occluded(&hit.spawn_ray_to(p)),
        LightTarget::Point(p) => !scene.geometry.segment_occluded(&hit.spawn_ray_to_point(*p)),
        LightTarget::Infinite => !scene.geometry.occluded(&hit.spawn_ray(wi), f64::INFINITY),
    }
}

/// The radiance arriving at the camera along `ray`: one sample of the path-space
/// integral, drawing its random numbers from `rng`.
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
    let nee = settings.sampling == LightSampling::Mis && !scene.lights.is_empty();
    let mut radiance = Spectrum::ZERO;
    let mut beta = Spectrum::ONE;
    // Segments so far, counting the current ray.
    let mut depth: u32 = 1;
    // The previous scattering vertex, for MIS of emission found by BSDF sampling.
    let mut prev_point = ray.origin;
    let mut prev_pdf = 1.0;
    let mut prev_specular = true;
    let mut eta_scale = 1.0;
    let mut null_crossings = 0;
    let single_scattering = scene.integrator.single_scattering();
    // Set while a path that left a subsurface object after single scattering has not
    // yet met a non-null surface: how the emission it finds is weighted.
    let mut scattering_origin: Option<ScatteringOrigin> = None;

    loop {
        stats.rays += 1;
        let Some(hit) = scene.geometry.intersect(&ray, f64::INFINITY) else {
            // Escaped: lights at infinity.
            match scattering_origin {
                // Left a subsurface object after single scattering: weighted against
                // that vertex's next-event estimation.
                Some(ScatteringOrigin::Sphere(o)) if nee => {
                    radiance += beta * refracted_escape(scene, &o, ray.direction);
                }
                Some(ScatteringOrigin::Mesh) if nee => {}
                _ if depth == 1 && settings.hide_emitters => {}
                _ => {
                    let mis = !prev_specular && nee;
                    radiance +=
                        beta * escaped_light(scene, ray.direction, prev_point, prev_pdf, mis);
                }
            }
            break;
        };

        // Emission of the surface hit.
        match scattering_origin {
            Some(ScatteringOrigin::Sphere(o)) if nee => {
                let (y, n) = (hit.point, hit.geometric_normal);
                radiance += beta
                    * hit_emission(scene, &hit, ray.direction, prev_point, true, |i, _, _| {
                        refracted_emission_weight(scene, &o, i, y, n)
                    });
            }
            Some(ScatteringOrigin::Mesh) if nee => {}
            _ if depth == 1 && settings.hide_emitters => {}
            _ => {
                let mis = !prev_specular && nee;
                radiance += beta
                    * hit_emission(
                        scene,
                        &hit,
                        ray.direction,
                        prev_point,
                        mis,
                        |_, _, p_light| power_heuristic(prev_pdf, p_light),
                    );
            }
        }

        let material = scene.material(&hit);
        if !material.is_null() {
            scattering_origin = None;
        }
        if material.is_null() {
            null_crossings += 1;
            if null_crossings > MAX_NULL_CROSSINGS {
                break;
            }
            ray = hit.spawn_ray(ray.direction);
            continue;
        }
        null_crossings = 0;
        if depth >= max_depth {
            break;
        }

        let frame = Frame::from_normal(hit.shading_normal);
        let wo = frame.to_local(-ray.direction);

        // A dense translucent object rendered by a diffusion BSSRDF (the dipole
        // integrators; see `subsurface`), entered from outside: the diffusion term
        // through a probed entry point and, if enabled, the single-scattering term
        // along the refracted ray; next-event estimation for both, one continuation.
        if let Some(object) = scene.subsurface_object(&hit) {
            if -ray.direction.dot(hit.geometric_normal) > 0.0 && wo.z > 0.0 {
                let wo_world = -ray.direction;
                let f = fresnel::dielectric(wo.z, object.eta).r;
                if rng.next_f64() < f {
                    // Specular reflection, weight 1.
                    let wi = frame.to_world(DVec3::new(-wo.x, -wo.y, wo.z));
                    prev_specular = true;
                    prev_point = hit.point;
                    ray = hit.spawn_ray(wi);
                    depth += 1;
                    if depth > settings.rr_depth && !roulette(&mut beta, eta_scale, rng) {
                        break;
                    }
                    continue;
                }
                // Diffusion: x_o -> x_i is one segment, NEE from x_i a second.
                let mut diffusion = None;
                if depth + 1 < max_depth {
                    if let Some((xi, pdf_area)) = object.probe(scene, &hit, rng, stats) {
                        let beta_d = beta / ((1.0 - f) * pdf_area);
                        let ni = xi.geometric_normal;
                        if nee {
                            let lobe = |wi: DVec3| object.eval(&xi, wi, &hit, wo_world);
                            radiance +=
                                beta_d * diffusion_next_event(scene, &xi, ni, lobe, rng, stats);
                        }
                        diffusion = Some((xi, beta_d));
                    }
                }
                // Single scattering: x_o -> x one segment, the refracted connection
                // to a light two more (as volpath counts them).
                let mut single = None;
                if single_scattering && depth + 2 < max_depth {
                    if let Some(v) = object.scattering_vertex(scene, &hit, &frame, wo, rng, stats) {
                        let beta_s = beta * v.weight;
                        if nee {
                            radiance +=
                                beta_s * object.single_scattering_nee(scene, &v, rng, stats);
                        }
                        single = Some((v, beta_s));
                    }
                }
                // One continuation: single scattering with probability q.
                let q = match (&diffusion, &single) {
                    (Some(_), Some(_)) => object.single_share(),
                    (None, Some(_)) => 1.0,
                    (Some(_), None) => 0.0,
                    (None, None) => break,
                };
                let through_single = q >= 1.0 || (q > 0.0 && rng.next_f64() < q);
                if through_single {
                    let Some((mut v, beta_s)) = single else {
                        break;
                    };
                    let Some(exit) = object.single_scattering_exit(scene, &mut v, rng, stats)
                    else {
                        break;
                    };
                    beta = beta_s * exit.weight / q;
                    if beta.is_black() || !beta.is_finite() {
                        break;
                    }
                    prev_specular = true;
                    prev_point = exit.point;
                    scattering_origin = Some(exit.origin);
                    ray = exit.ray;
                    depth += 3;
                } else {
                    let Some((xi, beta_d)) = diffusion else {
                        break;
                    };
                    let ni = xi.geometric_normal;
                    let local = sample_cosine_hemisphere(rng.next_2d());
                    if local.z <= 0.0 {
                        break;
                    }
                    let wi = Frame::from_normal(ni).to_world(local);
                    let pdf = local.z * FRAC_1_PI;
                    beta = beta_d
                        * object.eval(&xi, wi, &hit, wo_world)
                        * (local.z / (pdf * (1.0 - q)));
                    if beta.is_black() {
                        break;
                    }
                    prev_specular = false;
                    prev_pdf = pdf;
                    prev_point = xi.point;
                    ray = xi.spawn_ray(wi);
                    depth += 2;
                }
                if depth > settings.rr_depth && !roulette(&mut beta, eta_scale, rng) {
                    break;
                }
                continue;
            }
        }

        // Next-event estimation: a path one segment longer (depth < max_depth here).
        if nee && !material.is_specular() {
            if let Some((i, pick, u)) = scene.light_sampler.pick(rng) {
                let light: &Light = &scene.lights[i];
                if let Some(ls) = light.sample_li(hit.point, u) {
                    let wi = frame.to_local(ls.wi);
                    let f = material.eval(wo, wi) * wi.z.abs();
                    if ls.pdf > 0.0 && !f.is_black() && !ls.radiance.is_black() {
                        stats.shadow_rays += 1;
                        if unoccluded(scene, &hit, ls.wi, &ls.target) {
                            let p_light = pick * ls.pdf;
                            let w = if ls.is_delta {
                                1.0
                            } else {
                                power_heuristic(p_light, material.pdf(wo, wi))
                            };
                            radiance += beta * f * ls.radiance * (w / p_light);
                        }
                    }
                }
            }
        }

        // BSDF sampling: the next segment.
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
        ray = hit.spawn_ray(wi);
        depth += 1;

        if depth > settings.rr_depth && !roulette(&mut beta, eta_scale, rng) {
            break;
        }
    }
    radiance
}

/// Next-event estimation from the diffusion entry point `xi` (normal `ni`) whose
/// "BSDF" is `lobe(wi)` (the BSSRDF over the densities so far), weighted against the
/// cosine continuation by the power heuristic; not yet times the throughput.
fn diffusion_next_event(
    scene: &Scene,
    xi: &SurfaceInteraction,
    ni: DVec3,
    lobe: impl Fn(DVec3) -> Spectrum,
    rng: &mut impl Uniform,
    stats: &mut PathStats,
) -> Spectrum {
    let Some((i, pick, u)) = scene.light_sampler.pick(rng) else {
        return Spectrum::ZERO;
    };
    let Some(ls) = scene.lights[i].sample_li(xi.point, u) else {
        return Spectrum::ZERO;
    };
    let cos = ls.wi.dot(ni);
    if cos <= 0.0 || ls.pdf <= 0.0 || ls.radiance.is_black() {
        return Spectrum::ZERO;
    }
    let value = lobe(ls.wi) * cos;
    stats.shadow_rays += 1;
    if value.is_black() || !unoccluded(scene, xi, ls.wi, &ls.target) {
        return Spectrum::ZERO;
    }
    let p_light = pick * ls.pdf;
    let w = if ls.is_delta {
        1.0
    } else {
        power_heuristic(p_light, cos * FRAC_1_PI)
    };
    value * ls.radiance * (w / p_light)
}

/// Russian roulette as Mitsuba's `path`: continue with probability
/// `min(0.95, max_c beta_c eta^2)`, dividing `beta` by it; `false` if the path ends.
#[inline]
fn roulette(beta: &mut Spectrum, eta_scale: f64, rng: &mut impl Uniform) -> bool {
    let q = (beta.max_value() * eta_scale).min(0.95);
    if q <= 0.0 || rng.next_f64() >= q {
        return false;
    }
    *beta = *beta / q;
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn power_heuristic_weights_sum_to_one() {
        for (a, b) in [(1.0, 3.0), (0.2, 0.0), (5.0, 5.0)] {
            let s = power_heuristic(a, b) + power_heuristic(b, a);
            assert!((s - 1.0).abs() < 1e-15);
        }
        assert_eq!(power_heuristic(0.0, 0.0), 0.0);
    }
}
