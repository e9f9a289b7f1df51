//! Diffusion BSSRDFs in the path tracer: light that enters a dense translucent object
//! at one point and leaves at another, by one of the library's diffusion models
//! ([`microscatter::diffusion`]) instead of a random walk through the medium.
//!
//! A *subsurface object* is a shape whose material is a smooth `dielectric` and whose
//! interior is a homogeneous (or table) medium; the `dipole`, `better_dipole` and
//! `directional_dipole` integrators give each one a model per RGB channel, from the
//! medium's `sigma_a`, `sigma_s`, its phase function's mean cosine `g` and the
//! dielectric's `eta`. The path integrator ([`super::path`]) then, at a hit from
//! outside:
//!
//! 1. reflects specularly with the Fresnel probability `F(cos theta_o)` (weight 1), else
//! 2. draws the entry point `x_i` with probe rays ([`SubsurfaceObject::probe`], the
//!    method of pbrt-v3's `SeparableBSSRDF::Sample_Sp`): an axis (the normal with
//!    probability 1/2, each tangent 1/4), a channel (1/3 each), a point of the plane
//!    across the axis at a radius drawn from that channel's profile
//!    ([`RadiusSampler::sample_disk`]), and the line through it along the axis
//!    clipped to the sphere of that channel's largest radius about `x_o`; every
//!    crossing of the line with the object is a candidate and one is chosen
//!    uniformly. Its density per unit area combines the six (axis, channel) ways of
//!    reaching it: `sum P(axis) / 3 * pdf_area_c(r_axis) |n_i . axis| / n`, `r_axis`
//!    the distance from `x_o` across that axis and `n` the number of candidates (of
//!    the line actually traced; pbrt makes the same approximation for the other
//!    axes' lines, exact for flat and convex objects where every line crosses twice);
//! 3. treats `x_i` as a surface vertex whose "BSDF" is `S(x_i, w_i; x_o, w_o)` divided
//!    by the two densities so far ([`SubsurfaceObject::eval`]): next-event estimation
//!    from it and a cosine-distributed continuation, with the usual MIS.
//!
//! # Single scattering
//!
//! The models' point sources stand for light scattered more than once; with
//! `"single_scattering": true` (the default, [`crate::scene::DiffusionSettings`]) the
//! first-order term `S^(1)` of Jensen et al. 2001 is added, computed by Monte Carlo
//! along the actual refracted ray rather than from the flat-surface BRDF
//! ([`microscatter::diffusion::SingleScattering`], which the tests use as the
//! reference). At a hit from outside, in the transmitted branch (probability `1 -
//! F`):
//!
//! 1. **Refraction in** ([`SubsurfaceObject::scattering_vertex`]): the camera-side
//!    direction is refracted exactly (Snell, about the shading normal), weight `T_o /
//!    (1 - F) / eta^2 = 1 / eta^2` (radiance divided by `eta^2` on its way out to the
//!    camera); the exit distance of the refracted ray is traced.
//! 2. **Distance**: a free flight in the interior medium by the path-level spectral MIS
//!    of [`crate::media::Homogeneous::sample_hero`] (hero channel drawn uniformly,
//!    density `sigma_t,hero exp(-sigma_t,hero s)`, weight `sigma_s T(s) / <r p>`). A
//!    flight that reaches the far side is not single scattering: it contributes
//!    nothing (light crossing the object unscattered is not part of either term).
//! 3. **Light at the scattering point x** ([`SubsurfaceObject::single_scattering_nee`]),
//!    with the medium's own phase function (for the isotropic and Henyey-Greenstein
//!    media of the tests the library's `f1` exactly; the diffusion models see only its
//!    mean cosine):
//!    - *spheres*: exact, by volpath's refracted next-event estimation
//!      ([`super::volpath`], `refracted_next_event`): every path `x -> s -> y` that
//!      refracts once at the sphere, Fresnel transmittance times `eta^2`, the interior
//!      transmittance along the refracted path, the Jacobian, MIS against phase
//!      sampling (power heuristic);
//!    - *meshes* (no exact refracted connection): a light sample drawn from `x` as if
//!      nothing refracted, the straight line to it traced to its crossing of the
//!      boundary; there the boundary is taken as locally flat: the in-medium path is
//!      Jensen's `s'_i = s_i |w_i . n_i| / sqrt(1 - (1 - |w_i . n_i|^2) / eta^2)`, the
//!      phase function is evaluated at the direction refracted at the crossing, the
//!      Fresnel transmittance of the crossing and the solid-angle compression of the
//!      refraction, `dw_inside = |w . n| / (eta^2 mu_inside) dw`, are applied, and the
//!      light is tested from the crossing. For a flat boundary under a distant light
//!      this is exact (the test of a cube under uniform light checks it); elsewhere it
//!      approximates the refracted connection (the crossing point, the lensing).
//!      Jensen et al.'s eq. 9 integrates over the outside solid angle without the
//!      compression factor, which with radiance's `eta^2` would make single scattering
//!      `eta^2 mu_inside / |w . n|` too bright (1.69 at normal incidence, `eta =
//!      1.3`). The sample has weight 1 (no MIS).
//! 4. **Indirect light** (light from the rest of the scene arriving at `x`): a
//!    phase-sampled direction from `x` ([`SubsurfaceObject::single_scattering_exit`]),
//!    traced to the boundary and refracted out with weight `T eta^2` times the interior
//!    transmittance; internal reflection ends it (that light would be scattered again,
//!    order >= 2). The emission this continuation finds next is weighted against step
//!    3: on spheres by volpath's refracted MIS weights, on meshes by 0 (step 3 already
//!    counts all direct light there, approximately). From then on it is an ordinary
//!    path. With `"sampling": "bsdf"` step 3 is skipped and the continuation finds
//!    direct light with weight 1: on meshes that is the exact refracted transport,
//!    which differs from step 3's approximation.
//!
//! A path continues one way only: through the diffusion entry point (its cosine
//! continuation) with probability `1 - q`, through the single-scattering exit with
//! probability `q`, dividing by it; `q` is the single-scattering share of the object's
//! normal-incidence reflectance (`R_1 / (R_1 + R_d)`, channel mean, clamped to
//! `[0.1, 0.9]`), or 0 / 1 when only one of the two continuations exists for this
//! sample (the choice may depend on what was drawn before it, so the estimator stays
//! unbiased). Next-event estimation is done for both terms on every sample.
//!
//! **Depth.** As in `volpath`: the segment from the entry to the scattering point is one
//! segment, the refracted connection to a light two more, so single scattering of
//! direct light needs `max_depth >= 4` when the object is seen directly (the diffusion
//! term counts `x_o -> x_i` as one segment and needs 3).
//!
//! **The directional dipole** is described by its authors as including single
//! scattering (its source term is derived from the full first-order term). It gets
//! `S^(1)` too, as the issue asks; this counts first-order light twice and makes an
//! already too bright model brighter: at normal incidence (`eta = 1.3`, isotropic) its
//! total exceeds the random walk's total, single scattering included, by 33 / 63 /
//! 253 % at `alpha' = 0.99 / 0.9 / 0.5`, and by 44 / 87 / 312 % with `S^(1)` added
//! (`tests/diffusion.rs`, `totals_with_single_scattering_against_random_walk`).
//! `"single_scattering": false` gives the model as published. For comparison the
//! better dipole's total goes from -2 / -16 / -55 % without to +9 / +7 / +5 % with
//! single scattering, the standard dipole's from -2 / +3 / +17 % to +9 / +26 / +77 %.
//! Single scattering is 11 / 23 / 60 % of all the light the walk returns at those
//! albedos.

use glam::DVec3;
use microscatter::diffusion::{
    DiffusionModel, ModelKind, RadialProfile, RadiusSampler, SingleScattering,
};
use microscatter::fresnel;
use microscatter::sampling::{Frame, Uniform};

use super::path::{unoccluded, PathStats};
use super::volpath::{refracted_next_event, RefractedOrigin};
use crate::geometry::{Ray, ShapeId, SurfaceInteraction};
use crate::media::{Homogeneous, MediumKind, MediumPhase};
use crate::scene::Scene;
use crate::spectrum::Spectrum;

/// Bounds of the probability with which a path continues through the
/// single-scattering exit rather than the diffusion entry point.
const SINGLE_SHARE_RANGE: (f64, f64) = (0.1, 0.9);

/// Most crossings of a probe line with the object that are kept.
const MAX_PROBE_HITS: usize = 16;

/// Which scene shape an object is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObjectShape {
    /// Every triangle of mesh `i`.
    Mesh(u32),
    /// Sphere `i`.
    Sphere(u32),
}

impl ObjectShape {
    /// Whether a hit is on this shape.
    #[inline]
    pub fn contains(&self, shape: ShapeId) -> bool {
        match (self, shape) {
            (ObjectShape::Mesh(m), ShapeId::Triangle { mesh, .. }) => *m == mesh,
            (ObjectShape::Sphere(s), ShapeId::Sphere { sphere }) => *s == sphere,
            _ => false,
        }
    }
}

/// A dielectric shape filled with a medium, rendered by a diffusion model.
#[derive(Debug, Clone)]
pub struct SubsurfaceObject {
    /// The shape.
    pub shape: ObjectShape,
    /// `n_inside / n_outside` of its dielectric.
    pub eta: f64,
    samplers: [RadiusSampler<DiffusionModel>; 3],
    /// The flat-surface single scattering of each channel (for the continuation's
    /// choice probability and the tests).
    single: [SingleScattering; 3],
    /// The probability `q` of continuing through the single-scattering exit (see the
    /// [module docs](self)).
    single_share: f64,
}

/// A single-scattering vertex inside an object (see the [module docs](self)).
#[derive(Debug, Clone, Copy)]
pub struct ScatteringVertex<'a> {
    /// The point.
    pub x: DVec3,
    /// The direction the (camera) path travelled to reach it: the refracted ray's.
    pub incident: DVec3,
    /// The path's weight from the entry to here: `1 / eta^2` times the free-flight
    /// weight.
    pub weight: Spectrum,
    /// The spectral-MIS state: hero channel and channel density ratios.
    pub hero: usize,
    pub ratios: Spectrum,
    /// The interior medium (index, coefficients, phase function).
    pub medium: u32,
    pub homogeneous: &'a Homogeneous,
    pub phase: &'a MediumPhase,
}

/// Where a single-scattering continuation leaves the object.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ScatteringExit<'a> {
    /// The ray leaving the object, from its surface.
    pub ray: Ray,
    /// The boundary point it leaves from.
    pub point: DVec3,
    /// What the path weight is multiplied by: the phase sample's weight, the interior
    /// transmittance, `T eta^2`.
    pub weight: Spectrum,
    /// How the emission it finds next is weighted.
    pub origin: ScatteringOrigin<'a>,
}

/// The MIS rule for the emission a single-scattering continuation finds next.
#[derive(Debug, Clone, Copy)]
pub(crate) enum ScatteringOrigin<'a> {
    /// From a sphere: volpath's refracted weights against its refracted next-event
    /// estimation.
    Sphere(RefractedOrigin<'a>),
    /// From a mesh: weight 0 under next-event estimation (which counted it), else 1.
    Mesh,
}

impl SubsurfaceObject {
    /// The object `shape` of dielectric index `eta` filled with a medium of
    /// per-channel `sigma_a`, `sigma_s` and mean cosine `g`, rendered by `kind`. Errors
    /// name the channel and the value.
    pub fn new(
        shape: ObjectShape,
        kind: ModelKind,
        sigma_a: [f64; 3],
        sigma_s: [f64; 3],
        g: [f64; 3],
        eta: f64,
    ) -> Result<SubsurfaceObject, String> {
        let channel = |c: usize| -> Result<RadiusSampler<DiffusionModel>, String> {
            let model = kind
                .build(sigma_a[c], sigma_s[c], g[c], eta)
                .map_err(|e| format!("channel {c}: {e}"))?;
            RadiusSampler::new(model).map_err(|e| format!("channel {c}: {e}"))
        };
        let samplers = [channel(0)?, channel(1)?, channel(2)?];
        let single = SingleScattering::rgb(sigma_a, sigma_s, g, eta).map_err(|e| e.to_string())?;
        let share = (0..3)
            .map(|c| {
                let r1 = single[c].total_reflectance();
                let rd = samplers[c].profile().total_reflectance().max(0.0);
                if r1 + rd > 0.0 {
                    r1 / (r1 + rd)
                } else {
                    0.5
                }
            })
            .sum::<f64>()
            / 3.0;
        Ok(SubsurfaceObject {
            shape,
            eta,
            samplers,
            single,
            single_share: share.clamp(SINGLE_SHARE_RANGE.0, SINGLE_SHARE_RANGE.1),
        })
    }

    /// The flat-surface single scattering of channel `c`
    /// ([`microscatter::diffusion::single_scattering`]).
    pub fn single_scattering(&self, c: usize) -> &SingleScattering {
        &self.single[c]
    }

    /// The probability of continuing a path through the single-scattering exit when
    /// both continuations exist.
    pub fn single_share(&self) -> f64 {
        self.single_share
    }

    /// Steps 1 and 2 of the [module docs](self)' single scattering: refract the
    /// camera-side direction `wo` (local to `frame`, the shading frame at `xo`) into
    /// the object and draw a scattering distance along it. `None` if it cannot enter,
    /// the interior is not homogeneous, or the flight reaches the far side.
    pub fn scattering_vertex<'s>(
        &self,
        scene: &'s Scene,
        xo: &SurfaceInteraction,
        frame: &Frame,
        wo: DVec3,
        rng: &mut impl Uniform,
        stats: &mut PathStats,
    ) -> Option<ScatteringVertex<'s>> {
        let hero = ((rng.next_f64() * 3.0) as usize).min(2);
        let terms = fresnel::dielectric(wo.z, self.eta);
        let cos_t = terms.cos_theta_t?;
        let d = frame
            .to_world(DVec3::new(-wo.x / self.eta, -wo.y / self.eta, -cos_t))
            .normalize();
        if d.dot(xo.geometric_normal) >= 0.0 {
            return None;
        }
        let medium = scene.medium_after(xo, d, None)?;
        let m = &scene.media[medium as usize];
        let MediumKind::Homogeneous(h) = &m.kind else {
            return None;
        };
        let ray = xo.spawn_ray(d);
        stats.rays += 1;
        let t_max = scene
            .geometry
            .intersect(&ray, f64::INFINITY)
            .map_or(f64::INFINITY, |hit| hit.t);
        let mut ratios = Spectrum::ONE;
        let event = h.sample_hero(t_max, hero, &mut ratios, rng);
        let t = event.scatter?;
        let weight = event.weight / (self.eta * self.eta);
        if weight.is_black() || !weight.is_finite() {
            return None;
        }
        Some(ScatteringVertex {
            x: ray.at(t),
            incident: d,
            weight,
            hero,
            ratios,
            medium,
            homogeneous: h,
            phase: &m.phase,
        })
    }

    /// Step 3 of the [module docs](self)' single scattering: the light arriving at the
    /// vertex after one refraction, scattered towards the camera path (not yet times
    /// the vertex's weight or the path's throughput).
    pub fn single_scattering_nee(
        &self,
        scene: &Scene,
        v: &ScatteringVertex,
        rng: &mut impl Uniform,
        stats: &mut PathStats,
    ) -> Spectrum {
        if let ObjectShape::Sphere(_) = self.shape {
            if let Some(b) = scene
                .refracting_boundary(v.medium, v.x)
                .filter(|b| self.shape.contains(b.shape))
            {
                return refracted_next_event(
                    scene, b, v.x, v.medium, v.incident, v.phase, v.ratios, None, rng, stats,
                );
            }
        }
        self.flat_next_event(scene, v, rng, stats)
    }

    /// The meshes' next-event estimation of single scattering: a light sample as if
    /// nothing refracted, the boundary taken as flat at the straight line's crossing
    /// (see the [module docs](self)).
    fn flat_next_event(
        &self,
        scene: &Scene,
        v: &ScatteringVertex,
        rng: &mut impl Uniform,
        stats: &mut PathStats,
    ) -> Spectrum {
        let Some((i, pick, u)) = scene.light_sampler.pick(rng) else {
            return Spectrum::ZERO;
        };
        let Some(ls) = scene.lights[i].sample_li(v.x, u) else {
            return Spectrum::ZERO;
        };
        if ls.pdf.is_nan() || ls.pdf <= 0.0 || ls.radiance.is_black() {
            return Spectrum::ZERO;
        }
        // The straight line's crossing of the boundary.
        stats.shadow_rays += 1;
        let Some(exit) = scene
            .geometry
            .intersect(&Ray::new(v.x, ls.wi), f64::INFINITY)
        else {
            return Spectrum::ZERO;
        };
        if !self.shape.contains(exit.shape) {
            return Spectrum::ZERO;
        }
        let n = exit.geometric_normal;
        let cos_out = ls.wi.dot(n);
        let terms = fresnel::dielectric(cos_out, self.eta);
        let Some(cos_in) = terms.cos_theta_t.filter(|_| cos_out > 0.0) else {
            return Spectrum::ZERO;
        };
        // Refracted at the crossing: the direction towards the light inside, the
        // in-medium length s'_i and the solid-angle compression times eta^2.
        let towards = ((ls.wi - cos_out * n) / self.eta + cos_in * n).normalize();
        let length = exit.t * cos_out / cos_in;
        let f = v.phase.eval(v.incident.dot(towards));
        let tr = v.homogeneous.transmittance(length);
        let value = f * tr * ((1.0 - terms.r) * cos_out / cos_in);
        if value.is_black() {
            return Spectrum::ZERO;
        }
        stats.shadow_rays += 1;
        if !unoccluded(scene, &exit, ls.wi, &ls.target) {
            return Spectrum::ZERO;
        }
        value * ls.radiance / (pick * ls.pdf)
    }

    /// Step 4 of the [module docs](self)' single scattering: a phase-sampled
    /// direction from the vertex, refracted out of the object. `None` if it meets
    /// anything but the object's boundary first or is totally reflected there.
    pub(crate) fn single_scattering_exit<'s>(
        &self,
        scene: &'s Scene,
        v: &mut ScatteringVertex,
        rng: &mut impl Uniform,
        stats: &mut PathStats,
    ) -> Option<ScatteringExit<'s>> {
        let s = v
            .phase
            .sample_hero(v.incident, v.hero, &mut v.ratios, rng.next_2d());
        if s.weight.is_black() || s.pdf <= 0.0 {
            return None;
        }
        let ray = Ray::new(v.x, s.direction);
        stats.rays += 1;
        let hit = scene.geometry.intersect(&ray, f64::INFINITY)?;
        if !self.shape.contains(hit.shape) {
            return None;
        }
        let n = hit.geometric_normal;
        let cos = s.direction.dot(n);
        if cos <= 0.0 {
            return None;
        }
        let terms = fresnel::dielectric(cos, 1.0 / self.eta);
        let cos_out = terms.cos_theta_t?;
        let out = (self.eta * (s.direction - cos * n) + cos_out * n).normalize();
        let weight =
            s.weight * v.homogeneous.transmittance(hit.t) * ((1.0 - terms.r) * self.eta * self.eta);
        let origin = match self.shape {
            ObjectShape::Sphere(_) => {
                let boundary = scene
                    .refracting_boundary(v.medium, v.x)
                    .filter(|b| self.shape.contains(b.shape))?;
                ScatteringOrigin::Sphere(RefractedOrigin {
                    boundary,
                    x: v.x,
                    direction: s.direction,
                    pdf: s.pdf,
                    crossed: true,
                })
            }
            ObjectShape::Mesh(_) => ScatteringOrigin::Mesh,
        };
        Some(ScatteringExit {
            ray: hit.spawn_ray(out),
            point: hit.point,
            weight,
            origin,
        })
    }

    /// The model of channel `c`.
    pub fn model(&self, c: usize) -> &DiffusionModel {
        self.samplers[c].profile()
    }

    /// The BSSRDF `S(x_i, w_i; x_o, w_o)` per channel (per unit area and steradian,
    /// both Fresnel transmissions included); `wi`, `wo` point away from the surface.
    pub fn eval(
        &self,
        xi: &SurfaceInteraction,
        wi: DVec3,
        xo: &SurfaceInteraction,
        wo: DVec3,
    ) -> Spectrum {
        let (ni, no) = (xi.geometric_normal, xo.geometric_normal);
        let s = |c: usize| {
            self.model(c)
                .bssrdf(xi.point, ni, wi, xo.point, no, wo)
                .max(0.0)
        };
        Spectrum::rgb(s(0), s(1), s(2))
    }

    /// The density per unit area with which [`SubsurfaceObject::probe`] from `xo`
    /// (whose probe axes are `frame`'s) finds `xi`, given the number of candidates `n`
    /// on the traced line.
    fn pdf_area(
        &self,
        xo: &SurfaceInteraction,
        frame: &Frame,
        xi: &SurfaceInteraction,
        n: usize,
    ) -> f64 {
        let d = xi.point - xo.point;
        let axes = [(frame.n, 0.5), (frame.s, 0.25), (frame.t, 0.25)];
        let mut pdf = 0.0;
        for (axis, p_axis) in axes {
            let along = d.dot(axis);
            let r = (d.length_squared() - along * along).max(0.0).sqrt();
            let cos = xi.geometric_normal.dot(axis).abs();
            for sampler in &self.samplers {
                pdf += p_axis / 3.0 * sampler.pdf_area(r) * cos;
            }
        }
        pdf / n as f64
    }

    /// An entry point for light leaving at `xo` (see the [module docs](self)), with
    /// its density per unit area; `None` if the probe line misses the object.
    pub fn probe(
        &self,
        scene: &Scene,
        xo: &SurfaceInteraction,
        rng: &mut impl Uniform,
        stats: &mut PathStats,
    ) -> Option<(SurfaceInteraction, f64)> {
        let frame = Frame::from_normal(xo.geometric_normal);
        let u_axis = rng.next_f64();
        let (axis, a1, a2) = if u_axis < 0.5 {
            (frame.n, frame.s, frame.t)
        } else if u_axis < 0.75 {
            (frame.s, frame.t, frame.n)
        } else {
            (frame.t, frame.n, frame.s)
        };
        let c = ((rng.next_f64() * 3.0) as usize).min(2);
        let sampler = &self.samplers[c];
        let disk = sampler.sample_disk(rng.next_2d());
        let r_max = sampler.max_radius();
        if disk.radius >= r_max || disk.radius.is_nan() {
            return None;
        }
        let half = ((r_max - disk.radius) * (r_max + disk.radius)).sqrt();
        let base = xo.point + disk.x * a1 + disk.y * a2;
        let mut origin = base + half * axis;
        let mut remaining = 2.0 * half;
        let mut hits: [Option<SurfaceInteraction>; MAX_PROBE_HITS] = [None; MAX_PROBE_HITS];
        let mut n = 0;
        while n < MAX_PROBE_HITS && remaining > 0.0 {
            stats.rays += 1;
            let ray = Ray::new(origin, -axis);
            let Some(hit) = scene.geometry.intersect(&ray, remaining) else {
                break;
            };
            if self.shape.contains(hit.shape) {
                hits[n] = Some(hit);
                n += 1;
            }
            let next = hit.spawn_ray(-axis);
            remaining -= (next.origin - origin).dot(-axis);
            origin = next.origin;
        }
        if n == 0 {
            return None;
        }
        let k = ((rng.next_f64() * n as f64) as usize).min(n - 1);
        let xi = hits[k]?;
        let pdf = self.pdf_area(xo, &frame, &xi, n);
        (pdf > 0.0 && pdf.is_finite()).then_some((xi, pdf))
    }

    /// The smallest reduced albedo and the largest mean free path over the channels,
    /// for the regime check.
    pub fn regime(&self) -> (f64, f64) {
        let mut albedo = f64::INFINITY;
        let mut mfp: f64 = 0.0;
        for c in 0..3 {
            let k = self.model(c).coefficients();
            albedo = albedo.min(k.albedo_reduced());
            mfp = mfp.max(k.mean_free_path());
        }
        (albedo, mfp)
    }
}
