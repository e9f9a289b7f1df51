//! Light paths through one smooth refracting sphere: the geometry of next-event
//! estimation from inside a medium bounded by a smooth dielectric.
//!
//! A shadow ray from a point `x` inside a glass (or milk) sphere to a light point `y`
//! outside is always blocked by the sphere itself: light reaches `x` only along paths
//! that *refract* at the boundary, `x -> s -> y` with `s` on the sphere where Snell's
//! law holds. Path tracers (Mitsuba 3, pbrt-v4) find such paths only when a sampled
//! direction happens to leave through the boundary and hit the light, which for a
//! small or distant light inside a dense medium is rare. Manifold next-event
//! estimation (Hanika, Droske & Fascione, "Manifold Next Event Estimation", CGF 34(4),
//! 2015) solves for `s` instead, by Newton steps on the specular manifold of a general
//! surface, from one starting point, so it can miss solutions. For a sphere the problem
//! is one-dimensional and is solved here completely:
//!
//! - **Plane of incidence.** The incident ray, the normal at `s` (through the centre
//!   `c`) and the refracted ray lie in one plane, so `x`, `c`, `y` and `s` are
//!   coplanar. In that plane `s` is a function of one angle: the direction `phi` of
//!   the ray leaving `x` (from inside, every direction meets the sphere exactly once).
//! - **Snell's law** as a root: with `t` the unit tangent of the circle at `s`,
//!   `f(phi) = eta (d_i . t) - (d_t . t)`, `d_i` the direction from `x` to `s`, `d_t`
//!   from `s` to `y`, `eta = n_inside / n_outside` (the tangential components of the
//!   two unit directions scale by the indices). Only the arc of the circle that `y`
//!   sees (`d_t . n > 0`) can carry a solution; `f` is continuous on it.
//! - **All roots.** The arc is scanned at [`SCAN_STEPS`] directions `phi`, every sign
//!   change is refined by the Illinois variant of regula falsi to ~1e-13 rad, and
//!   wherever `|f|` dips towards zero between two samples without changing sign (the
//!   parabola through three samples reaches a tenth of the middle one) a golden-section
//!   search looks for the pair of roots that a caustic puts closer together than one
//!   step. Paths behind the critical angle have none. The completeness is tested
//!   against brute-force ray casting (the solid angle through which `x` sees a patch of
//!   the light, and the configurations the first stability report found missed, in
//!   STABILITY.md).
//! - **Jacobian.** The estimator needs the density change from area at the light to
//!   solid angle at `x`, `d omega_x / dA_y` (Hanika et al.'s generalised geometry
//!   term). It is the inverse of the forward map's: trace two perturbed directions each
//!   way from `x` through the refraction (analytic ray-sphere intersection and Snell)
//!   to the plane of the light at `y` and take the area of the parallelogram their
//!   central differences span ([`area_per_solid_angle`]; the step shrinks from 1e-5 rad
//!   where a perturbed ray would be totally reflected, next to the critical angle).
//!   Without refraction it is
//!   `|cos theta_y| / d^2`; through the sphere it carries the lensing.
//!
//! Frames and units: world space, scene units; `eta` is the sphere material's
//! `int_ior / ext_ior` (the inside is opposite the outward normal).

use glam::{DVec2, DVec3};

/// Directions scanned across the arc of the sphere the light point sees.
pub const SCAN_STEPS: usize = 48;

/// Most solutions returned by [`connect`] (in practice 1, near a caustic 3).
pub const MAX_SOLUTIONS: usize = 4;

/// Half-widths of the central differences of [`area_per_solid_angle`] and
/// [`solid_angle_per_solid_angle`], radians: the first whose four rays all refract.
const DIFFERENCE_STEPS: [f64; 4] = [1e-5, 1e-7, 1e-9, 1e-11];

/// A sphere of relative index `eta = n_inside / n_outside`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefractingSphere {
    /// Centre, scene units.
    pub center: DVec3,
    /// Radius, scene units.
    pub radius: f64,
    /// `n_inside / n_outside`.
    pub eta: f64,
}

/// A smooth dielectric sphere of a scene, filled with a medium.
#[derive(Debug, Clone, PartialEq)]
pub struct RefractingBoundary {
    /// The scene shape.
    pub shape: crate::geometry::ShapeId,
    /// Its geometry and index.
    pub sphere: RefractingSphere,
    /// Per scene light: whether it lies wholly outside the sphere (so that light
    /// reaches the inside only through the surface).
    pub lights_outside: Vec<bool>,
}

/// A path `x -> s -> y` refracted once at the sphere.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RefractedPath {
    /// Unit direction from `x` to `s`.
    pub direction: DVec3,
    /// Distance from `x` to `s`.
    pub distance: f64,
    /// The point `s` on the sphere.
    pub exit: DVec3,
    /// Cosine between `direction` and the outward normal at `s` (> 0).
    pub cos_inside: f64,
    /// Unit direction from `s` to `y`.
    pub refracted: DVec3,
    /// `d omega_x / dA_y`: solid angle at `x` per unit area at `y` on the plane of
    /// normal `plane_normal` given to [`connect`].
    pub jacobian: f64,
}

/// The tangential component of a unit direction along the circle's tangent at unit
/// normal `n` (counter-clockwise): `d . t` with `t = (-n.y, n.x)`.
#[inline]
fn tangential(d: DVec2, n: DVec2) -> f64 {
    n.x * d.y - n.y * d.x
}

/// Where a refracted path goes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Target {
    /// A point `y` outside the sphere, on a light surface of unit normal
    /// `plane_normal` (the area measure of the Jacobian), or a point light (`None`:
    /// the area perpendicular to the arriving ray).
    Point {
        /// The point.
        y: DVec3,
        /// The light's normal there.
        plane_normal: Option<DVec3>,
    },
    /// Infinitely far away in the unit direction `w` (constant and directional
    /// lights): the Jacobian is `d omega_x / d omega_out`, solid angle per solid angle.
    Direction(DVec3),
}

/// In the plane of incidence (circle of radius `r` about the origin, `x` inside; the
/// target `y` outside, or at infinity along +x if `None`): the point where the ray
/// from `x` along `(cos phi, sin phi)` leaves, and the Snell residual there, or `None`
/// where the target cannot see that point.
#[inline]
fn residual(x: DVec2, y: Option<DVec2>, r: f64, eta: f64, phi: f64) -> Option<(f64, DVec2, f64)> {
    let (sin, cos) = phi.sin_cos();
    let d = DVec2::new(cos, sin);
    let b = x.dot(d);
    let c = (r - x.length()) * (r + x.length());
    let t = (b * b + c).max(0.0).sqrt() - b;
    let s = x + t * d;
    let n = s / r;
    let dt = match y {
        Some(y) => {
            let to_y = y - s;
            if to_y.dot(n) <= 0.0 {
                return None;
            }
            to_y / to_y.length()
        }
        None => {
            if n.x <= 0.0 {
                return None;
            }
            DVec2::X
        }
    };
    Some((eta * tangential(d, n) - tangential(dt, n), s, t))
}

/// Every path from `x` (inside `sphere`) to `target` that refracts once at the
/// sphere, written into `out`; returns how many.
pub fn connect(
    sphere: &RefractingSphere,
    x: DVec3,
    target: Target,
    out: &mut [RefractedPath; MAX_SOLUTIONS],
) -> usize {
    let r = sphere.radius;
    let p = x - sphere.center;
    if p.length() >= r {
        return 0;
    }
    // The plane of incidence: e1 towards the target, e2 towards x's offset from that
    // axis.
    let (e1, y_dist) = match target {
        Target::Point { y, .. } => {
            let q = y - sphere.center;
            let q_len = q.length();
            if q_len <= r || q_len.is_nan() {
                return 0;
            }
            (q / q_len, Some(q_len))
        }
        Target::Direction(w) => (w, None),
    };
    let along = p.dot(e1);
    let off = p - along * e1;
    let off_len = off.length();
    let e2 = if off_len > 1e-12 * r {
        off / off_len
    } else {
        e1.any_orthonormal_vector()
    };
    let x2 = DVec2::new(along, off_len);
    let y2 = y_dist.map(|d| DVec2::new(d, 0.0));
    // The arc the target sees runs between its tangent points at +-theta_max (a half
    // circle for a target at infinity); the directions from x to them bound the scan
    // (counter-clockwise from -theta_max).
    let cos_max = y_dist.map_or(0.0, |d| r / d);
    let sin_max = ((1.0 - cos_max) * (1.0 + cos_max)).sqrt();
    let lo_point = r * DVec2::new(cos_max, -sin_max);
    let hi_point = r * DVec2::new(cos_max, sin_max);
    let phi_lo = (lo_point - x2).y.atan2((lo_point - x2).x);
    let mut phi_hi = (hi_point - x2).y.atan2((hi_point - x2).x);
    if phi_hi <= phi_lo {
        phi_hi += std::f64::consts::TAU;
    }
    let eta = sphere.eta;
    let step = (phi_hi - phi_lo) / SCAN_STEPS as f64;
    let mut count = 0;
    // Sample the open arc (the tangent points themselves see y at grazing angles).
    let mut roots = [0.0; 2 * MAX_SOLUTIONS];
    let mut n_roots = 0;
    let mut push = |phi: Option<f64>| {
        if let Some(phi) = phi {
            if n_roots < roots.len() {
                roots[n_roots] = phi;
                n_roots += 1;
            }
        }
    };
    // The last two visible samples (phi, f).
    let mut prev: Option<(f64, f64)> = None;
    let mut prev2: Option<(f64, f64)> = None;
    for k in 0..=SCAN_STEPS {
        let phi = phi_lo + step * (k as f64).clamp(1e-6, SCAN_STEPS as f64 - 1e-6);
        let current = residual(x2, y2, r, eta, phi).map(|(f, _, _)| (phi, f));
        match (prev2, prev, current) {
            (_, Some((a, fa)), Some((b, fb))) if fa == 0.0 || (fa < 0.0) != (fb < 0.0) => {
                push(refine(x2, y2, r, eta, a, fa, b, fb));
            }
            (Some((a, fa)), Some((_, fm)), Some((b, fb))) if dips(fa, fm, fb) => {
                // |f| has a local minimum at a sample without a sign change: a pair of
                // roots closer than one step (next to a caustic) may hide there.
                if let Some((c, fc)) = minimum(x2, y2, r, eta, a, b, fm.signum()) {
                    if (fc < 0.0) != (fm < 0.0) {
                        push(refine(x2, y2, r, eta, a, fa, c, fc));
                        push(refine(x2, y2, r, eta, c, fc, b, fb));
                    }
                }
            }
            _ => {}
        }
        prev2 = if current.is_some() { prev } else { None };
        prev = current;
    }
    for &phi in &roots[..n_roots] {
        if count == MAX_SOLUTIONS {
            break;
        }
        if let Some(path) = lift(sphere, x, target, e1, e2, x2, y2, phi) {
            out[count] = path;
            count += 1;
        }
    }
    count
}

/// Whether three same-signed residual samples dip towards zero in the middle far enough
/// that the parabola through them crosses zero (or nearly: within a tenth of the middle
/// value, for shapes a parabola fits loosely).
#[inline]
fn dips(fa: f64, fm: f64, fb: f64) -> bool {
    let (a, m, b) = (fa.abs(), fm.abs(), fb.abs());
    if (fa < 0.0) != (fm < 0.0) || (fm < 0.0) != (fb < 0.0) || !(m < a && m < b) {
        return false;
    }
    // Equally spaced samples: vertex value m - (b - a)^2 / (8 (a + b - 2 m)).
    let curvature = a + b - 2.0 * m;
    curvature > 0.0 && m - (b - a) * (b - a) / (8.0 * curvature) < 0.1 * m
}

/// The minimum of `sign * f` on `[a, b]` (around a local minimum of `|f|`) by golden
/// section, as `(phi, f)`, stopping as soon as `f` changes sign; `None` where the
/// target cannot see a probed point.
#[allow(clippy::too_many_arguments)]
fn minimum(
    x: DVec2,
    y: Option<DVec2>,
    r: f64,
    eta: f64,
    mut a: f64,
    mut b: f64,
    sign: f64,
) -> Option<(f64, f64)> {
    const INV_PHI: f64 = 0.618_033_988_749_894_9;
    let eval = |phi: f64| residual(x, y, r, eta, phi).map(|(f, _, _)| f);
    let mut c = b - INV_PHI * (b - a);
    let mut d = a + INV_PHI * (b - a);
    let (mut fc, mut fd) = (eval(c)?, eval(d)?);
    for _ in 0..60 {
        if fc * sign < 0.0 {
            return Some((c, fc));
        }
        if fd * sign < 0.0 {
            return Some((d, fd));
        }
        if (b - a).abs() < 1e-13 {
            break;
        }
        if fc * sign < fd * sign {
            b = d;
            d = c;
            fd = fc;
            c = b - INV_PHI * (b - a);
            fc = eval(c)?;
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + INV_PHI * (b - a);
            fd = eval(d)?;
        }
    }
    Some(if fc * sign < fd * sign {
        (c, fc)
    } else {
        (d, fd)
    })
}

/// A root of the residual between `a` and `b` (opposite signs) by the Illinois method.
#[allow(clippy::too_many_arguments)]
fn refine(
    x: DVec2,
    y: Option<DVec2>,
    r: f64,
    eta: f64,
    mut a: f64,
    mut fa: f64,
    mut b: f64,
    mut fb: f64,
) -> Option<f64> {
    if fa == 0.0 {
        return Some(a);
    }
    let mut side = 0;
    for _ in 0..100 {
        let c = (a * fb - b * fa) / (fb - fa);
        let c = if c > a.min(b) && c < a.max(b) {
            c
        } else {
            0.5 * (a + b)
        };
        let (fc, _, _) = residual(x, y, r, eta, c)?;
        if fc == 0.0 || (b - a).abs() < 1e-13 {
            return Some(c);
        }
        if (fc < 0.0) == (fb < 0.0) {
            b = c;
            fb = fc;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        } else {
            a = c;
            fa = fc;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        }
    }
    Some(0.5 * (a + b))
}

/// The 3-D path for the in-plane root `phi`, with its Jacobian.
#[allow(clippy::too_many_arguments)]
fn lift(
    sphere: &RefractingSphere,
    x: DVec3,
    target: Target,
    e1: DVec3,
    e2: DVec3,
    x2: DVec2,
    y2: Option<DVec2>,
    phi: f64,
) -> Option<RefractedPath> {
    let (_, s2, t) = residual(x2, y2, sphere.radius, sphere.eta, phi)?;
    let (sin, cos) = phi.sin_cos();
    let direction = cos * e1 + sin * e2;
    let exit = sphere.center + s2.x * e1 + s2.y * e2;
    let normal = (exit - sphere.center) / sphere.radius;
    let cos_inside = direction.dot(normal);
    let (refracted, spread) = match target {
        Target::Point { y, plane_normal } => {
            let refracted = (y - exit).normalize();
            let plane = plane_normal.unwrap_or(-refracted);
            (
                refracted,
                area_per_solid_angle(sphere, x, direction, y, plane),
            )
        }
        Target::Direction(w) => (w, solid_angle_per_solid_angle(sphere, x, direction)),
    };
    if !(spread > 0.0 && spread.is_finite() && cos_inside > 0.0) {
        return None;
    }
    Some(RefractedPath {
        direction,
        distance: t,
        exit,
        cos_inside,
        refracted,
        jacobian: 1.0 / spread,
    })
}

/// Where the ray from `x` (inside) along the unit direction `w` leaves the sphere, the
/// refracted direction, or `None` under total internal reflection.
#[inline]
pub fn refract_out(sphere: &RefractingSphere, x: DVec3, w: DVec3) -> Option<(DVec3, DVec3)> {
    let p = x - sphere.center;
    let b = p.dot(w);
    let c = (sphere.radius - p.length()) * (sphere.radius + p.length());
    let t = -b + (b * b + c).max(0.0).sqrt();
    let s = x + t * w;
    let n = (s - sphere.center) / sphere.radius;
    let cos_i = w.dot(n);
    let tangent = sphere.eta * (w - cos_i * n);
    let sin2 = tangent.length_squared();
    if sin2 >= 1.0 {
        return None;
    }
    Some((s, tangent + (1.0 - sin2).sqrt() * n))
}

/// `dA_y / d omega_x`: the area swept on the plane through `y` with unit normal
/// `plane_normal` per unit solid angle of directions leaving `x` around `w`, through
/// the refraction (central differences of [`refract_out`] and the plane intersection).
/// 0 if a perturbed ray is totally reflected or misses the plane.
pub fn area_per_solid_angle(
    sphere: &RefractingSphere,
    x: DVec3,
    w: DVec3,
    y: DVec3,
    plane_normal: DVec3,
) -> f64 {
    let (a, b) = w.any_orthonormal_pair();
    let land = |d: DVec3| -> Option<DVec3> {
        let (s, wt) = refract_out(sphere, x, d.normalize())?;
        let denom = wt.dot(plane_normal);
        if denom == 0.0 {
            return None;
        }
        let u = (y - s).dot(plane_normal) / denom;
        (u > 0.0).then(|| s + u * wt)
    };
    // Next to the critical angle a perturbed ray may be totally reflected: shrink the
    // step (the path itself refracts, so a small enough step always works).
    for h in DIFFERENCE_STEPS {
        if let (Some(a_plus), Some(a_minus), Some(b_plus), Some(b_minus)) = (
            land(w + h * a),
            land(w - h * a),
            land(w + h * b),
            land(w - h * b),
        ) {
            let da = (a_plus - a_minus) / (2.0 * h);
            let db = (b_plus - b_minus) / (2.0 * h);
            return da.cross(db).dot(plane_normal).abs();
        }
    }
    0.0
}

/// `d omega_out / d omega_x`: the solid angle of refracted directions per unit solid
/// angle of directions leaving `x` around `w` (central differences of
/// [`refract_out`]); 0 if a perturbed ray is totally reflected.
pub fn solid_angle_per_solid_angle(sphere: &RefractingSphere, x: DVec3, w: DVec3) -> f64 {
    let (a, b) = w.any_orthonormal_pair();
    let out = |d: DVec3| refract_out(sphere, x, d.normalize()).map(|(_, wt)| wt);
    let Some(centre) = out(w) else {
        return 0.0;
    };
    for h in DIFFERENCE_STEPS {
        if let (Some(a_plus), Some(a_minus), Some(b_plus), Some(b_minus)) = (
            out(w + h * a),
            out(w - h * a),
            out(w + h * b),
            out(w - h * b),
        ) {
            let da = (a_plus - a_minus) / (2.0 * h);
            let db = (b_plus - b_minus) / (2.0 * h);
            return da.cross(db).dot(centre).abs();
        }
    }
    0.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use microscatter::sampling::{Frame, Pcg32, Uniform};

    fn sphere() -> RefractingSphere {
        RefractingSphere {
            center: DVec3::new(0.3, -0.2, 0.1),
            radius: 1.0,
            eta: 1.33,
        }
    }

    fn uniform_direction(rng: &mut impl Uniform) -> DVec3 {
        let z = 1.0 - 2.0 * rng.next_f64();
        let r = (1.0 - z * z).max(0.0).sqrt();
        let phi = std::f64::consts::TAU * rng.next_f64();
        DVec3::new(r * phi.cos(), r * phi.sin(), z)
    }

    #[test]
    fn every_solution_obeys_snell_and_reaches_the_light() {
        let s = sphere();
        let mut rng = Pcg32::new(3, 4);
        let mut out = [RefractedPath::default(); MAX_SOLUTIONS];
        let mut found = 0;
        for _ in 0..2000 {
            let x = s.center + 0.999 * rng.next_f64().cbrt() * uniform_direction(&mut rng);
            let y = s.center + (1.01 + 5.0 * rng.next_f64()) * uniform_direction(&mut rng);
            let n = connect(
                &s,
                x,
                Target::Point {
                    y,
                    plane_normal: None,
                },
                &mut out,
            );
            found += n;
            for path in &out[..n] {
                let (exit, wt) = refract_out(&s, x, path.direction).expect("not reflected");
                assert!(
                    (exit - path.exit).length() < 1e-9,
                    "{exit} vs {}",
                    path.exit
                );
                // The refracted ray passes through y.
                let miss = (y - exit).cross(wt).length();
                assert!(miss < 1e-8 * (y - exit).length(), "misses y by {miss}");
                assert!((wt - path.refracted).length() < 1e-8);
            }
        }
        // Roughly the fraction of configurations inside the critical cone; mostly one each.
        assert!(found > 500, "{found} solutions in 2000 configurations");
    }

    /// Brute force: the solid angle of directions from `x` whose refracted rays cross a
    /// small disk about `y` on the light's plane is `sum_k J_k A_disk` to first order.
    /// Directions are uniform on the sphere (so a missed solution would show), or in a
    /// narrow cone about the first solution for a pair of solutions next to a caustic,
    /// where only a tiny disk lies inside the two-solution region.
    #[test]
    fn jacobian_and_solution_count_match_ray_casting() {
        let s = sphere();
        // (x offset from centre, y offset, light normal, disk radius, cone half-angle)
        let cases = [
            (
                DVec3::new(0.2, 0.1, -0.3),
                DVec3::new(0.5, 3.0, 0.2),
                DVec3::new(0.0, -1.0, 0.0),
                0.12,
                None,
            ),
            (
                DVec3::new(0.0, -0.9, 0.1),
                DVec3::new(0.3, 2.5, -0.4),
                DVec3::new(0.2, -1.0, 0.1),
                0.12,
                None,
            ),
            (
                DVec3::new(0.6, 0.0, 0.6),
                DVec3::new(-1.5, 0.4, 0.2),
                DVec3::new(1.0, 0.0, 0.0),
                0.12,
                None,
            ),
            (
                DVec3::new(0.95, 0.0, 0.0),
                DVec3::new(1.2, 1.2, 0.0),
                DVec3::new(0.0, -1.0, 0.0),
                0.12,
                None,
            ),
            // Two solutions (found by a random search of configurations).
            (
                DVec3::new(0.6725933197921783, 0.4642907105109477, 0.30488088892227755),
                DVec3::new(-0.2421567339616847, -2.474017897281531, -1.95303220120133),
                DVec3::new(0.3, 1.0, 0.8),
                0.002,
                Some(0.05),
            ),
        ];
        let mut rng = Pcg32::new(11, 12);
        let mut out = [RefractedPath::default(); MAX_SOLUTIONS];
        let mut counts = Vec::new();
        for (xo, yo, nrm, rho, cone) in cases {
            let x = s.center + xo;
            let y = s.center + yo;
            let normal = nrm.normalize();
            let n = connect(
                &s,
                x,
                Target::Point {
                    y,
                    plane_normal: Some(normal),
                },
                &mut out,
            );
            counts.push(n);
            let predicted: f64 = out[..n].iter().map(|p| p.jacobian).sum();
            let (cos_cone, frame) = match cone {
                Some(alpha) => (f64::cos(alpha), Frame::from_normal(out[0].direction)),
                None => (-1.0, Frame::from_normal(DVec3::Z)),
            };
            let solid_angle = std::f64::consts::TAU * (1.0 - cos_cone);
            let samples = 4_000_000;
            let mut hits = 0u64;
            for _ in 0..samples {
                let z = 1.0 - rng.next_f64() * (1.0 - cos_cone);
                let r = (1.0 - z * z).max(0.0).sqrt();
                let phi = std::f64::consts::TAU * rng.next_f64();
                let w = frame.to_world(DVec3::new(r * phi.cos(), r * phi.sin(), z));
                let Some((e, wt)) = refract_out(&s, x, w) else {
                    continue;
                };
                let denom = wt.dot(normal);
                if denom == 0.0 {
                    continue;
                }
                let u = (y - e).dot(normal) / denom;
                if u > 0.0 && (e + u * wt - y).length() < rho {
                    hits += 1;
                }
            }
            let area = std::f64::consts::PI * rho * rho;
            let measured = hits as f64 / samples as f64 * solid_angle / area;
            let se = measured / (hits.max(1) as f64).sqrt();
            // Binomial noise (5 sigma) plus the disk's second-order averaging: (rho /
            // distance)^2 < 1e-2 for the wide disks, 2 % allowed; next to the caustic
            // J varies fastest, 5 % allowed for the 0.002 disk.
            let slack = if cone.is_some() { 0.05 } else { 0.02 };
            assert!(
                (measured - predicted).abs() < 5.0 * se + slack * predicted,
                "case {xo}: {n} solutions, sum J = {predicted}, ray casting {measured} +- {se} ({hits} hits)"
            );
            assert!(hits > 1000, "case {xo}: only {hits} hits");
        }
        assert_eq!(counts, [1, 1, 1, 1, 2]);
    }

    /// The same for a target at infinity: the fraction of uniform directions from `x`
    /// that leave within a cone of half-angle 0.04 rad about `w` is `sum_k J_k
    /// Omega_cone / (4 pi)`, `J = d omega_x / d omega_out`.
    #[test]
    fn jacobian_towards_infinity_matches_ray_casting() {
        let s = sphere();
        let mut rng = Pcg32::new(13, 14);
        let mut out = [RefractedPath::default(); MAX_SOLUTIONS];
        let cases = [
            (DVec3::new(0.2, 0.1, -0.3), DVec3::new(0.1, 1.0, 0.2)),
            (DVec3::new(0.0, -0.9, 0.1), DVec3::new(0.0, 1.0, 0.0)),
            (DVec3::new(0.7, 0.0, 0.0), DVec3::new(0.3, 1.0, 0.0)),
        ];
        for (xo, w) in cases {
            let x = s.center + xo;
            let w = w.normalize();
            let n = connect(&s, x, Target::Direction(w), &mut out);
            assert_eq!(n, 1, "case {xo}");
            let predicted: f64 = out[..n].iter().map(|p| p.jacobian).sum();
            let alpha: f64 = 0.04;
            let cone = std::f64::consts::TAU * (1.0 - alpha.cos());
            let samples = 4_000_000;
            let mut hits = 0u64;
            for _ in 0..samples {
                let d = uniform_direction(&mut rng);
                if let Some((_, wt)) = refract_out(&s, x, d) {
                    if wt.dot(w) > alpha.cos() {
                        hits += 1;
                    }
                }
            }
            let measured = hits as f64 / samples as f64 * 4.0 * std::f64::consts::PI / cone;
            let se = measured / (hits.max(1) as f64).sqrt();
            // 5 sigma plus 1 % for the cone's second-order averaging (alpha^2 ~ 2e-3).
            assert!(
                (measured - predicted).abs() < 5.0 * se + 0.01 * predicted,
                "case {xo}: J = {predicted}, ray casting {measured} +- {se} ({hits} hits)"
            );
            for p in &out[..n] {
                let (_, wt) = refract_out(&s, x, p.direction).unwrap();
                assert!((wt - w).length() < 1e-9);
            }
        }
    }

    /// The two failures of the first stability report (STABILITY.md section 7),
    /// found there by brute-force ray casting: a pair of paths 5.1e-3 rad apart next to
    /// a caustic (T J = 6.3 and 6.1; the scan's step is ~1.5e-2 rad here), which the
    /// scan alone missed, and a path that leaves at cos theta_t = 4.4e-3, whose
    /// Jacobian's difference step of 1e-5 rad crossed the critical angle. Both must be
    /// found, each refracting through `y`.
    #[test]
    fn caustic_pairs_and_grazing_exits_are_found() {
        let s = RefractingSphere {
            center: DVec3::new(0.3, -0.2, 0.1),
            radius: 1.0,
            eta: 1.5,
        };
        let mut out = [RefractedPath::default(); MAX_SOLUTIONS];
        let cases = [
            (
                s.center + DVec3::new(0.40872812291905153, 0.5572462494283829, 0.12484283964364687),
                DVec3::new(0.9527493197735957, -3.6370957953653766, 0.05307102947754604),
                2,
            ),
            (
                DVec3::new(
                    -0.23762048530264251,
                    -0.6796212212419349,
                    0.7767157866169604,
                ),
                DVec3::new(-0.7181295475349976, -2.206227592260016, -0.6894426703087195),
                1,
            ),
        ];
        for (x, y, expected) in cases {
            let n = connect(
                &s,
                x,
                Target::Point {
                    y,
                    plane_normal: None,
                },
                &mut out,
            );
            assert_eq!(n, expected, "x {x} y {y}");
            for p in &out[..n] {
                let (exit, wt) = refract_out(&s, x, p.direction).unwrap();
                assert!((y - exit).cross(wt).length() < 1e-8 * (y - exit).length());
                assert!(p.jacobian > 0.0 && p.jacobian.is_finite());
            }
        }
    }

    #[test]
    fn without_refraction_the_jacobian_is_the_geometry_term() {
        let s = RefractingSphere {
            eta: 1.0,
            ..sphere()
        };
        let x = s.center + DVec3::new(0.1, 0.2, -0.3);
        let y = s.center + DVec3::new(1.0, 3.0, 0.5);
        let normal = DVec3::new(0.3, -1.0, 0.2).normalize();
        let mut out = [RefractedPath::default(); MAX_SOLUTIONS];
        let n = connect(
            &s,
            x,
            Target::Point {
                y,
                plane_normal: Some(normal),
            },
            &mut out,
        );
        assert_eq!(n, 1);
        let v = y - x;
        let g = normal.dot(v).abs() / v.length().powi(3);
        assert!(
            (out[0].jacobian / g - 1.0).abs() < 1e-8,
            "{} vs {g}",
            out[0].jacobian
        );
        assert!((out[0].direction - v.normalize()).length() < 1e-10);
    }
}
