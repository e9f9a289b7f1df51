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
//! 3. **Equiangular sampling** (Kulla & Fajardo 2012) in optically thin homogeneous
//!    media: along every segment inside such a medium a light point is drawn (from the
//!    segment's origin) and a second scattering distance is drawn equiangularly towards
//!    it ([`super::equiangular`]); its single-scattering contribution is added with the
//!    power heuristic over the three ways the same (distance, light point) pair can be
//!    produced: free flight and light sampling, free flight and phase sampling,
//!    equiangular and light sampling. The densities are compared in the measure `dt dA(y)` (the
//!    common `cos` at the light cancels). A medium is thin when its largest `sigma_t`
//!    times the scene's diameter is below [`EQUIANGULAR_MAX_OPTICAL_SIZE`]; in dense
//!    media free flights already find the light and the extra shadow ray would be
//!    wasted. It is off unless the integrator settings say `"equiangular": true`: it
//!    costs a light sample and a shadow ray per span, which pays for small lights in
//!    thin media but not for the large light of the foggy Cornell box (BENCHMARKS.md).
//! 4. **Medium tracking.** Crossing a surface that is a medium boundary (it names an
//!    interior or exterior medium) puts the path in the medium on the side it leaves
//!    to ([`Scene::medium_after`]); other surfaces keep the current medium. The camera
//!    starts in its `camera.medium`.
//! 5. **Russian roulette** from segment `rr_depth` on continues with probability
//!    `q = min(1, mean_c beta_c eta^2)`: only paths whose mean throughput has fallen
//!    below 1 are played, and a survivor's is lifted back to 1. The mean, not the
//!    maximum: under path-level spectral MIS a path's energy gathers in its hero channel
//!    (up to 3 there, near 0 elsewhere), and the maximum would keep such paths alive for
//!    thousands of events more than they are worth. Mitsuba caps `q` at
//!    0.95, which in a medium of albedo 0.9998 (whole milk) kills a path that still
//!    carries almost all of its energy with probability 5 % per event, and divides the
//!    survivors by `0.95^n`: after 100 events a weight of 170 on a path that survived
//!    with probability 0.6 %, i.e. fireflies. Without the cap the mean weight of a
//!    surviving path never exceeds 1 (no channel above 3), and paths end at the rate the
//!    medium absorbs.
//!
//! 6. **Next-event estimation through a refracting sphere** (`refracted_nee`, on by
//!    default). At a medium vertex inside a smooth dielectric sphere
//!    ([`Scene::refracting_boundary`]), a light wholly outside the sphere is reached
//!    along every path that refracts once at its surface: a light point drawn by area
//!    (or a direction, for lights at infinity) and [`refraction::connect`]'s solutions
//!    of Snell's law, each with its Fresnel transmission times `eta^2`, the interior
//!    and exterior transmittance and the Jacobian `d omega_x / dA_y`. Its density in
//!    solid angle at the vertex, `pick p_A / J`, is weighed against the phase density
//!    by the power heuristic; a phase-sampled path that leaves through the sphere (one
//!    refraction, then only null surfaces and unscattered free flight) and finds the
//!    light gets the complementary weight, with `J` recomputed by the forward map
//!    ([`refraction::area_per_solid_angle`], [`refraction::solid_angle_per_solid_angle`]).
//!    The connection is played by Russian roulette with probability
//!    `min(1, exp(-sigma_t,min depth) / REFRACTED_NEE_ROULETTE)`, `depth` the vertex's
//!    distance below the surface, a bound on every refracted path's transmittance:
//!    deep inside dense milk it would cost a solve and two rays for nothing.
//!
//! With [`LightSampling::Bsdf`] step 2 is skipped: light is found only by phase and BSDF
//! sampling. [`super::volpath_reference`] is an independent, simpler estimator for
//! cross-checks.

use glam::DVec3;
use microscatter::bsdf::Lobe;
use microscatter::fresnel;
use microscatter::sampling::{Frame, Uniform};

use super::equiangular::RaySpan;
use super::path::{escaped_light, hit_emission, power_heuristic, PathStats};
use super::refraction::{self, RefractedPath, RefractingBoundary, Target};
use crate::geometry::{Ray, RaySegment, SurfaceInteraction, SurfacePoint};
use crate::lights::{Light, LightSample, LightTarget};
use crate::media::{Homogeneous, MediumKind, MediumPhase};
use crate::scene::{LightSampling, PathSettings, Scene};
use crate::spectrum::Spectrum;

/// Null surfaces crossed in a row (by a path or a shadow ray) before it is given up.
const MAX_NULL_CROSSINGS: u32 = 256;

/// Refracted next-event estimation from a vertex whose transmittance to the surface is
/// bounded by `T` runs with probability `min(1, T / REFRACTED_NEE_ROULETTE)`.
pub const REFRACTED_NEE_ROULETTE: f64 = 0.01;

/// Homogeneous media whose largest extinction times the scene's diameter is below this
/// get equiangular sampling (see the [module docs](self)).
pub const EQUIANGULAR_MAX_OPTICAL_SIZE: f64 = 30.0;

/// A medium vertex drawn by free flight on a span where equiangular sampling also
/// runs: what the densities of the other strategies need.
#[derive(Debug, Clone, Copy)]
pub(crate) struct FreeFlightVertex {
    /// The span the distance was drawn on (from its origin).
    span: RaySpan,
    /// The distance along it.
    t: f64,
    /// The free-flight density of `t`.
    pdf: f64,
}

/// A path that left a medium vertex inside a refracting sphere: what weighting the
/// emission it may find through the sphere's surface needs.
/// (Also used by the single-scattering term of [`super::subsurface`].)
#[derive(Debug, Clone, Copy)]
pub(crate) struct RefractedOrigin<'a> {
    pub(crate) boundary: &'a RefractingBoundary,
    /// The vertex.
    pub(crate) x: DVec3,
    /// The phase-sampled direction that left it, and its density.
    pub(crate) direction: DVec3,
    pub(crate) pdf: f64,
    /// Whether the path has since refracted out through the sphere (else it is still
    /// on its way to the surface).
    pub(crate) crossed: bool,
}

/// The light strategy's density at the light point `y` (unit normal `n`), in area
/// measure, for a light sample drawn from `x`: `pdf_li(x -> y) |cos_y| / |y - x|^2`;
/// 1 for point lights (a discrete choice, and the only way to reach them).
#[inline]
fn light_area_density(light: &Light, x: DVec3, y: DVec3, n: DVec3) -> f64 {
    if light.is_delta() {
        return 1.0;
    }
    let v = y - x;
    let d2 = v.length_squared();
    if d2.is_nan() || d2 <= 0.0 {
        return 0.0;
    }
    let d = d2.sqrt();
    light.pdf_li(x, v / d, None) * n.dot(v).abs() / (d2 * d)
}

/// The geometry factor `|cos_y| / |y - x|^2` that turns a solid-angle density at `x`
/// into an area density at `y` (`1 / |y - x|^2` for point lights, which have no
/// surface).
#[inline]
fn area_factor(light: &Light, x: DVec3, y: DVec3, n: DVec3) -> f64 {
    let v = y - x;
    let d2 = v.length_squared();
    if light.is_delta() {
        1.0 / d2
    } else {
        n.dot(v).abs() / (d2 * d2.sqrt())
    }
}

/// The equiangular strategy's density (area measure at `y` times `dt`) for the light
/// point `y` (normal `n`) of light `i` and distance `t` on `span`.
#[inline]
fn equiangular_density(scene: &Scene, i: usize, span: &RaySpan, y: DVec3, n: DVec3, t: f64) -> f64 {
    let light = &scene.lights[i];
    if light.is_infinite() {
        return 0.0;
    }
    scene.light_sampler.pmf(i) * light_area_density(light, span.origin, y, n) * span.pdf(y, t)
}

/// The point a light sample lands on and the normal there (`None` for lights at
/// infinity; point lights get an arbitrary normal, unused).
#[inline]
fn target_point(target: &LightTarget) -> Option<(DVec3, DVec3)> {
    match target {
        LightTarget::Surface(p) => Some((p.point, p.normal)),
        LightTarget::Point(p) => Some((*p, DVec3::Z)),
        LightTarget::Infinite => None,
    }
}

/// Power heuristic of `a` against `b` and `c`.
#[inline]
fn power3(a: f64, b: f64, c: f64) -> f64 {
    let d = a * a + b * b + c * c;
    if d > 0.0 {
        a * a / d
    } else {
        0.0
    }
}

/// The continuation probability of Russian roulette for throughput `beta` (see the
/// [module docs](self)): `min(1, mean_c beta_c eta_scale)`.
#[inline]
pub fn roulette_probability(beta: Spectrum, eta_scale: f64) -> f64 {
    (beta.average() * eta_scale).clamp(0.0, 1.0)
}

/// Russian roulette with [`roulette_probability`]: `false` if the path ends, else
/// `beta` is divided by the continuation probability (when it is below 1).
#[inline]
pub fn survives_roulette(beta: &mut Spectrum, eta_scale: f64, rng: &mut impl Uniform) -> bool {
    let q = roulette_probability(*beta, eta_scale);
    if q >= 1.0 {
        return true;
    }
    if q <= 0.0 || rng.next_f64() >= q {
        return false;
    }
    *beta = *beta / q;
    true
}

/// The phase function at a vertex reached along `incident`, as next-event estimation
/// takes it: `wi -> (value, sampling density under the channel ratios)`.
#[inline]
fn phase_lobe<'a>(
    phase: &'a MediumPhase,
    incident: DVec3,
    ratios: Spectrum,
) -> impl Fn(DVec3) -> (Spectrum, f64) + 'a {
    move |wi| {
        let c = incident.dot(wi);
        (phase.eval(c), phase.pdf_hero(c, ratios))
    }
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
    rng: &mut impl Uniform,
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
/// `free_flight` is set at medium vertices on spans where equiangular sampling runs
/// too (three-way MIS).
#[allow(clippy::too_many_arguments)]
fn next_event(
    scene: &Scene,
    origin: Origin,
    medium_towards: impl Fn(DVec3) -> Option<u32>,
    scattering: impl Fn(DVec3) -> (Spectrum, f64),
    free_flight: Option<&FreeFlightVertex>,
    rng: &mut impl Uniform,
    stats: &mut PathStats,
) -> Spectrum {
    let Some((i, pick, u)) = scene.light_sampler.pick(rng) else {
        return Spectrum::ZERO;
    };
    light_connection(
        scene,
        origin,
        (i, pick, u),
        medium_towards,
        scattering,
        free_flight,
        rng,
        stats,
    )
}

/// [`next_event`] for the chosen light `i` (picked with probability `pick`) and the
/// uniforms `u` of its point.
#[allow(clippy::too_many_arguments)]
fn light_connection(
    scene: &Scene,
    origin: Origin,
    (i, pick, u): (usize, f64, [f64; 2]),
    medium_towards: impl Fn(DVec3) -> Option<u32>,
    scattering: impl Fn(DVec3) -> (Spectrum, f64),
    free_flight: Option<&FreeFlightVertex>,
    rng: &mut impl Uniform,
    stats: &mut PathStats,
) -> Spectrum {
    let light: &Light = &scene.lights[i];
    let p = origin.point().point;
    let Some(ls) = light.sample_li(p, u) else {
        return Spectrum::ZERO;
    };
    if ls.pdf.is_nan() || ls.pdf <= 0.0 || ls.radiance.is_black() {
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
    let w = match (free_flight, target_point(&ls.target)) {
        (Some(ff), Some((y, n))) => {
            // Densities in dt dA(y).
            let (a_light, a_phase) = if ls.is_delta {
                (ff.pdf * pick, 0.0)
            } else {
                let g = area_factor(light, p, y, n);
                (ff.pdf * p_light * g, ff.pdf * scatter_pdf * g)
            };
            let a_eq = equiangular_density(scene, i, &ff.span, y, n, ff.t);
            power3(a_light, a_phase, a_eq)
        }
        _ if ls.is_delta => 1.0,
        _ => power_heuristic(p_light, scatter_pdf),
    };
    f * ls.radiance * tr * (w / p_light)
}

/// Next-event estimation from the medium vertex `x` (medium `medium`, incident
/// direction `incident`) inside the refracting sphere `boundary`: lights wholly outside
/// the sphere are connected through its surface along every refracted path
/// ([`refraction::connect`]), with the light point drawn by area; other lights as
/// [`next_event`] does (with `free_flight` for three-way MIS). Weighted against phase
/// sampling by the power heuristic in solid angle at `x` (see the
/// [module docs](self)); not yet times the throughput.
#[allow(clippy::too_many_arguments)]
pub(crate) fn refracted_next_event(
    scene: &Scene,
    boundary: &RefractingBoundary,
    x: DVec3,
    medium: u32,
    incident: DVec3,
    phase: &MediumPhase,
    ratios: Spectrum,
    free_flight: Option<&FreeFlightVertex>,
    rng: &mut impl Uniform,
    stats: &mut PathStats,
) -> Spectrum {
    let Some((i, pick, u)) = scene.light_sampler.pick(rng) else {
        return Spectrum::ZERO;
    };
    if !boundary.lights_outside[i] {
        return light_connection(
            scene,
            Origin::Medium(x),
            (i, pick, u),
            |_| Some(medium),
            phase_lobe(phase, incident, ratios),
            free_flight,
            rng,
            stats,
        );
    }
    // Russian roulette on the connection by a bound on its transmittance: every
    // refracted path runs at least the vertex's depth below the surface through the
    // medium, so in a dense homogeneous medium a vertex deep inside contributes
    // nothing worth the solve. Continue with probability min(1, T_bound /
    // REFRACTED_NEE_ROULETTE) and divide by it (unbiased; the MIS weights are those of
    // the connection's expectation, unchanged).
    let sigma_min = match &scene.media[medium as usize].kind {
        MediumKind::Homogeneous(h) => h.sigma_t().min_value(),
        _ => 0.0,
    };
    let below = boundary.sphere.radius - (x - boundary.sphere.center).length();
    let q = ((-sigma_min * below.max(0.0)).exp() / REFRACTED_NEE_ROULETTE).min(1.0);
    if q < 1.0 && rng.next_f64() >= q {
        return Spectrum::ZERO;
    }
    let light = &scene.lights[i];
    // Where the light is, for the shadow ray and the refraction solver, and the density
    // of that choice: per unit area on area lights, per unit solid angle of the
    // outgoing direction for a constant light, 1 for delta lights (a discrete choice).
    let (target, aim, p_light) = match light {
        Light::Point(l) => (
            LightTarget::Point(l.position()),
            Target::Point {
                y: l.position(),
                plane_normal: None,
            },
            1.0,
        ),
        Light::Constant(_) | Light::Directional(_) => match light.sample_li(x, u) {
            Some(ls) if ls.pdf > 0.0 => (LightTarget::Infinite, Target::Direction(ls.wi), ls.pdf),
            _ => return Spectrum::ZERO,
        },
        Light::Triangle(_) | Light::Sphere(_) => match light.sample_area(u) {
            Some((sp, pdf)) if pdf > 0.0 => (
                LightTarget::Surface(sp),
                Target::Point {
                    y: sp.point,
                    plane_normal: Some(sp.normal),
                },
                pdf,
            ),
            _ => return Spectrum::ZERO,
        },
    };
    let mut paths = [RefractedPath::default(); refraction::MAX_SOLUTIONS];
    let n = refraction::connect(&boundary.sphere, x, aim, &mut paths);
    let eta = boundary.sphere.eta;
    let mut total = Spectrum::ZERO;
    for path in &paths[..n] {
        let c = incident.dot(path.direction);
        let f = phase.eval(c);
        let le = match (light, aim) {
            (Light::Point(l), _) => l.intensity(),
            (Light::Directional(l), _) => l.irradiance(),
            (Light::Constant(_), _) => light.escaped_radiance(path.refracted),
            (
                _,
                Target::Point {
                    plane_normal: Some(n),
                    ..
                },
            ) => light.emitted_radiance(n, -path.refracted),
            _ => Spectrum::ZERO,
        };
        if f.is_black() || le.is_black() {
            continue;
        }
        // Leaving the sphere: Fresnel transmittance, and radiance grows by eta^2 on the
        // way in (the dielectric's refraction weight).
        let terms = fresnel::dielectric(path.cos_inside, 1.0 / eta);
        if terms.cos_theta_t.is_none() {
            continue;
        }
        let tau = (1.0 - terms.r) * eta * eta;
        // The ray from x must leave through this sphere, nothing in between.
        let ray = Ray::new(x, path.direction);
        stats.shadow_rays += 1;
        let Some(exit) = scene.geometry.intersect(&ray, f64::INFINITY) else {
            continue;
        };
        if exit.shape != boundary.shape {
            continue;
        }
        let tr_in = scene.media[medium as usize].transmittance(&ray, exit.t, rng);
        if tr_in.is_black() {
            continue;
        }
        let sample = LightSample {
            radiance: le,
            wi: path.refracted,
            pdf: 1.0,
            target,
            is_delta: light.is_delta(),
        };
        let outside = scene.medium_after(&exit, path.refracted, Some(medium));
        let tr_out = transmittance(scene, Origin::Surface(&exit), &sample, outside, rng, stats);
        if tr_out.is_black() {
            continue;
        }
        let w = if light.is_delta() {
            1.0
        } else {
            power_heuristic(pick * p_light / path.jacobian, phase.pdf_hero(c, ratios))
        };
        total += f * tr_in * tr_out * le * (tau * w * path.jacobian / (q * pick * p_light));
    }
    total
}

/// The weight of emission found by phase sampling from `origin` through its refracting
/// sphere, at `y` (normal `n`) on light `i`: the power heuristic against
/// [`refracted_next_event`]'s density for the same direction.
pub(crate) fn refracted_emission_weight(
    scene: &Scene,
    origin: &RefractedOrigin,
    i: usize,
    y: DVec3,
    n: DVec3,
) -> f64 {
    if !origin.boundary.lights_outside[i] {
        return 1.0;
    }
    let light = &scene.lights[i];
    let area =
        refraction::area_per_solid_angle(&origin.boundary.sphere, origin.x, origin.direction, y, n);
    power_heuristic(
        origin.pdf,
        scene.light_sampler.pmf(i) * light.pdf_area() * area,
    )
}

/// The light at infinity a path finds when it escapes along `direction` after leaving
/// `origin`'s refracting sphere: each light weighted by the power heuristic against
/// [`refracted_next_event`]'s density for the same direction at the vertex.
pub(crate) fn refracted_escape(
    scene: &Scene,
    origin: &RefractedOrigin,
    direction: DVec3,
) -> Spectrum {
    let mut sum = Spectrum::ZERO;
    for &i in &scene.infinite_lights {
        let light = &scene.lights[i];
        let le = light.escaped_radiance(direction);
        if le.is_black() {
            continue;
        }
        let w = if origin.boundary.lights_outside[i] {
            let spread = refraction::solid_angle_per_solid_angle(
                &origin.boundary.sphere,
                origin.x,
                origin.direction,
            );
            let p = scene.light_sampler.pmf(i) * light.pdf_li(origin.x, direction, None) * spread;
            power_heuristic(origin.pdf, p)
        } else {
            1.0
        };
        sum += le * w;
    }
    sum
}

/// The equiangular strategy on `span` inside the homogeneous medium `m` (index
/// `medium`) for a path of throughput `beta` at the span's start: a light point, a
/// distance towards it, the single-scattering contribution weighted against the two
/// free-flight strategies, as (unweighted estimate, MIS weight). Not yet times `beta`.
#[allow(clippy::too_many_arguments)]
fn equiangular_event(
    scene: &Scene,
    m: &Homogeneous,
    phase: &MediumPhase,
    medium: Option<u32>,
    span: &RaySpan,
    beta: Spectrum,
    ratios: Spectrum,
    rng: &mut impl Uniform,
    stats: &mut PathStats,
) -> (Spectrum, f64) {
    let none = (Spectrum::ZERO, 0.0);
    let Some((i, pick, u)) = scene.light_sampler.pick(rng) else {
        return none;
    };
    let u_t = rng.next_f64();
    let light = &scene.lights[i];
    if light.is_infinite() {
        return none;
    }
    let Some(ls) = light.sample_li(span.origin, u) else {
        return none;
    };
    let Some((y, n)) = target_point(&ls.target) else {
        return none;
    };
    let Some((t, eq_pdf)) = span.sample(y, u_t) else {
        return none;
    };
    let x = span.origin + t * span.direction;
    let v = y - x;
    let d2 = v.length_squared();
    if d2.is_nan() || d2 <= 0.0 {
        return none;
    }
    let wi = v / d2.sqrt();
    // What leaves y towards x: area lights by their emission there, point lights by
    // their intensity (radiance at the span's origin times its squared distance).
    let le = match ls.target {
        LightTarget::Surface(sp) => light.emitted_radiance(sp.normal, -wi),
        _ => ls.radiance * (y - span.origin).length_squared(),
    };
    if le.is_black() {
        return none;
    }
    let cos = span.direction.dot(wi);
    let f = phase.eval(cos);
    let a_eq = pick * light_area_density(light, span.origin, y, n) * eq_pdf;
    if a_eq.is_nan() || a_eq <= 0.0 {
        return none;
    }
    let g = area_factor(light, x, y, n);
    let ff_pdf = m.free_flight_pdf(t, beta);
    let (a_light, a_phase) = if light.is_delta() {
        (ff_pdf * pick, 0.0)
    } else {
        (
            ff_pdf * pick * light_area_density(light, x, y, n),
            ff_pdf * phase.pdf_hero(cos, ratios) * g,
        )
    };
    let w = power3(a_eq, a_light, a_phase);
    let sample = LightSample { wi, ..ls };
    let tr = transmittance(scene, Origin::Medium(x), &sample, medium, rng, stats);
    if tr.is_black() {
        return none;
    }
    (
        m.transmittance(t) * m.sigma_s() * f * le * tr * (g / a_eq),
        w,
    )
}

/// The radiance arriving at the camera along `ray`: one sample of the volumetric
/// path-space integral.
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
    let mut medium = scene.camera_medium;
    let mut depth: u32 = 1;
    let mut prev_point = ray.origin;
    let mut prev_pdf = 1.0;
    let mut prev_specular = true;
    let mut eta_scale = 1.0;
    let mut null_crossings = 0;
    // Set when the last vertex was a free flight on an equiangular span.
    let mut prev_free_flight: Option<FreeFlightVertex> = None;
    // Path-level spectral MIS in dense homogeneous media: the hero channel and the
    // channels' density ratios (mean 1), see `Homogeneous::sample_hero`.
    let hero = ((rng.next_f64() * 3.0) as usize).min(2);
    let mut ratios = Spectrum::ONE;
    let scene_size = scene.geometry.bounds().extent().length();
    // Set while the path runs from a medium vertex inside a refracting sphere out
    // through its surface.
    let mut refracted_origin: Option<RefractedOrigin> = None;
    let refracted_nee = nee && settings.refracted_nee;

    loop {
        stats.rays += 1;
        let hit = scene.geometry.intersect(&ray, f64::INFINITY);

        // Free flight through the medium the ray is in.
        if let Some(index) = medium {
            let m = &scene.media[index as usize];
            let t_max = hit.as_ref().map_or(f64::INFINITY, |h| h.t);
            let beta_span = beta;
            let span = match &m.kind {
                MediumKind::Homogeneous(h)
                    if nee
                        && settings.equiangular
                        && depth < max_depth
                        && h.sigma_t().max_value() * scene_size < EQUIANGULAR_MAX_OPTICAL_SIZE =>
                {
                    let span = RaySpan {
                        origin: ray.origin,
                        direction: ray.direction,
                        t_max,
                    };
                    let (l, w) = equiangular_event(
                        scene, h, &m.phase, medium, &span, beta_span, ratios, rng, stats,
                    );
                    radiance += beta_span * l * w;
                    Some((span, h))
                }
                _ => None,
            };
            let event = match &m.kind {
                MediumKind::Homogeneous(h) if span.is_none() => {
                    h.sample_hero(t_max, hero, &mut ratios, rng)
                }
                _ => m.sample(&ray, t_max, beta, rng),
            };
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
                let free_flight = span.map(|(span, h)| FreeFlightVertex {
                    span,
                    t,
                    pdf: h.free_flight_pdf(t, beta_span),
                });
                // Paths through a refracting sphere to a light take two more segments.
                let boundary = if refracted_nee && depth + 1 < max_depth {
                    scene.refracting_boundary(index, p)
                } else {
                    None
                };
                if let Some(b) = boundary {
                    radiance += beta
                        * refracted_next_event(
                            scene,
                            b,
                            p,
                            index,
                            incident,
                            phase,
                            ratios,
                            free_flight.as_ref(),
                            rng,
                            stats,
                        );
                } else if nee {
                    radiance += beta
                        * next_event(
                            scene,
                            Origin::Medium(p),
                            |_| medium,
                            phase_lobe(phase, incident, ratios),
                            free_flight.as_ref(),
                            rng,
                            stats,
                        );
                }
                let s = phase.sample_hero(incident, hero, &mut ratios, rng.next_2d());
                refracted_origin = boundary.map(|boundary| RefractedOrigin {
                    boundary,
                    x: p,
                    direction: s.direction,
                    pdf: s.pdf,
                    crossed: false,
                });
                beta *= s.weight;
                prev_point = p;
                prev_pdf = s.pdf;
                prev_specular = false;
                prev_free_flight = free_flight;
                ray = Ray::new(p, s.direction);
                depth += 1;
                if depth > settings.rr_depth && !survives_roulette(&mut beta, eta_scale, rng) {
                    break;
                }
                continue;
            }
        }

        let Some(hit) = hit else {
            if let Some(o) = refracted_origin.filter(|o| o.crossed) {
                radiance += beta * refracted_escape(scene, &o, ray.direction);
                break;
            }
            // Lights at infinity have no equiangular strategy: two-way MIS.
            if !(depth == 1 && settings.hide_emitters) {
                let mis = !prev_specular && nee;
                radiance += beta * escaped_light(scene, ray.direction, prev_point, prev_pdf, mis);
            }
            break;
        };

        if !(depth == 1 && settings.hide_emitters) {
            let refracted = refracted_origin.filter(|o| o.crossed);
            let mis = (!prev_specular && nee) || refracted.is_some();
            let weight = |i: usize, light: &Light, p_light: f64| match &prev_free_flight {
                _ if refracted.is_some() => refracted_emission_weight(
                    scene,
                    refracted.as_ref().unwrap(),
                    i,
                    hit.point,
                    hit.geometric_normal,
                ),
                Some(ff) => {
                    let (y, n) = (hit.point, hit.geometric_normal);
                    let g = area_factor(light, prev_point, y, n);
                    let a_eq = equiangular_density(scene, i, &ff.span, y, n, ff.t);
                    power3(ff.pdf * prev_pdf * g, ff.pdf * p_light * g, a_eq)
                }
                None => power_heuristic(prev_pdf, p_light),
            };
            radiance += beta * hit_emission(scene, &hit, ray.direction, prev_point, mis, weight);
        }

        let material = scene.material(&hit);
        if material.is_null() {
            null_crossings += 1;
            if null_crossings > MAX_NULL_CROSSINGS {
                break;
            }
            if refracted_origin.is_some_and(|o| !o.crossed) {
                // Inside the sphere: refracted_next_event sees this surface as a blocker.
                refracted_origin = None;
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
                    None,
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
        refracted_origin = refracted_origin.filter(|o| !o.crossed).and_then(|o| {
            (hit.shape == o.boundary.shape && s.lobe == Lobe::SpecularTransmission)
                .then_some(RefractedOrigin { crossed: true, ..o })
        });
        beta *= weight;
        prev_specular = s.lobe.is_specular();
        prev_pdf = s.pdf;
        prev_point = hit.point;
        prev_free_flight = None;
        if s.lobe.is_transmission() {
            eta_scale *= s.eta * s.eta;
        }
        let wi = frame.to_world(s.wi);
        medium = scene.medium_after(&hit, wi, medium);
        ray = hit.spawn_ray(wi);
        depth += 1;
        if depth > settings.rr_depth && !survives_roulette(&mut beta, eta_scale, rng) {
            break;
        }
    }
    radiance
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roulette_only_plays_paths_below_unit_mean_throughput() {
        assert_eq!(roulette_probability(Spectrum::rgb(2.0, 0.5, 0.5), 1.0), 1.0);
        assert!((roulette_probability(Spectrum::rgb(2.4, 0.0, 0.0), 1.0) - 0.8).abs() < 1e-15);
        assert_eq!(roulette_probability(Spectrum::splat(0.3), 1.0), 0.3);
        assert_eq!(roulette_probability(Spectrum::splat(0.3), 4.0), 1.0);
        assert_eq!(roulette_probability(Spectrum::ZERO, 1.0), 0.0);
    }
}

#[cfg(test)]
mod equiangular_tests {
    use super::*;
    use crate::scene::parse_json;
    use std::path::Path;

    /// A unit-radiance square light (side 1, facing down) at z = 1 in an unbounded
    /// isotropic medium, sigma_t = 0.5, albedo 1; the camera is in the medium.
    fn scene() -> Scene {
        let json = r#"{
          "version": 1,
          "camera": {"type": "perspective", "eye": [0, 0, -5], "look_at": [0, 0, 0],
                     "width": 4, "height": 4, "medium": "fog"},
          "integrator": {"type": "volpath", "max_depth": 2},
          "materials": {"none": {"type": "null"}},
          "media": {"fog": {"type": "homogeneous", "sigma_t": 0.5, "albedo": 1}},
          "shapes": [{"type": "rectangle", "material": "none",
                      "emitter": {"type": "area", "radiance": 1},
                      "transform": [{"scale": [0.5, 0.5, 1]},
                                    {"rotate": {"axis": [1, 0, 0], "angle_deg": 180}},
                                    {"translate": [0, 0, 1]}]}]
        }"#;
        Scene::build(&parse_json(json).unwrap(), Path::new(".")).unwrap()
    }

    /// Single scattering along a span by quadrature: int T sigma_s p int Le T' dw dt.
    fn quadrature(span: &RaySpan, sigma: f64) -> f64 {
        let (nt, ny) = (400, 40);
        let mut sum = 0.0;
        let dt = span.t_max / nt as f64;
        let da = 1.0 / (ny * ny) as f64;
        for i in 0..nt {
            let t = (i as f64 + 0.5) * dt;
            let x = span.origin + t * span.direction;
            let mut inner = 0.0;
            for a in 0..ny {
                for b in 0..ny {
                    let y = DVec3::new(
                        -0.5 + (a as f64 + 0.5) / ny as f64,
                        -0.5 + (b as f64 + 0.5) / ny as f64,
                        1.0,
                    );
                    let v = y - x;
                    let d2 = v.length_squared();
                    let d = d2.sqrt();
                    let cos_y = v.z / d;
                    inner += (-sigma * d).exp() * cos_y / d2 * da;
                }
            }
            sum += (-sigma * t).exp() * sigma * inner / (4.0 * std::f64::consts::PI) * dt;
        }
        sum
    }

    #[test]
    fn equiangular_single_scattering_matches_quadrature() {
        let scene = scene();
        let m = &scene.media[0];
        let MediumKind::Homogeneous(h) = &m.kind else {
            unreachable!()
        };
        let span = RaySpan {
            origin: DVec3::new(-2.0, 0.3, 0.0),
            direction: DVec3::X,
            t_max: 4.0,
        };
        let exact = quadrature(&span, 0.5);
        let mut rng = microscatter::sampling::Pcg32::new(5, 6);
        let mut stats = PathStats::default();
        let n = 200_000;
        let mut sum = 0.0;
        let mut sum2 = 0.0;
        for _ in 0..n {
            // The estimator without its MIS weight: w = 1 would need the weights
            // turned off; instead sum B's weighted estimate and A's, C's below.
            let v = equiangular_event(
                &scene,
                h,
                &m.phase,
                Some(0),
                &span,
                Spectrum::ONE,
                Spectrum::ONE,
                &mut rng,
                &mut stats,
            )
            .0[0];
            sum += v;
            sum2 += v * v;
        }
        let mean = sum / n as f64;
        let se = ((sum2 / n as f64 - mean * mean) / n as f64).sqrt();
        // Strategy A by hand: free flight, then a light sample, no MIS.
        let (mut sum_a, mut sum_a2) = (0.0, 0.0);
        for _ in 0..n {
            let e = h.sample(span.t_max, Spectrum::ONE, &mut rng);
            let Some(t) = e.scatter else { continue };
            let x = span.origin + t * span.direction;
            let Some((i, pick)) = scene.light_sampler.sample(rng.next_f64()) else {
                continue;
            };
            let Some(ls) = scene.lights[i].sample_li(x, rng.next_2d()) else {
                continue;
            };
            let tr = transmittance(
                &scene,
                Origin::Medium(x),
                &ls,
                Some(0),
                &mut rng,
                &mut stats,
            );
            let v = (e.weight * m.phase.eval(span.direction.dot(ls.wi)) * ls.radiance * tr)[0]
                / (pick * ls.pdf);
            sum_a += v;
            sum_a2 += v * v;
        }
        let mean_a = sum_a / n as f64;
        let se_a = ((sum_a2 / n as f64 - mean_a * mean_a) / n as f64).sqrt();
        // Both estimators of the same integral within 5 standard errors of the
        // quadrature (midpoint rules of 400 x 40 x 40 nodes on a smooth integrand:
        // error ~1e-4 relative, added to the bound).
        for (name, m, e) in [("equiangular", mean, se), ("free flight", mean_a, se_a)] {
            assert!(
                (m - exact).abs() < 5.0 * e + 1e-4 * exact,
                "{name}: {m} +- {e} vs quadrature {exact}"
            );
        }
    }
}
