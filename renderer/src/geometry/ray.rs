//! Rays, rays prepared for intersection tests, and robust spawning of secondary rays.
//!
//! # Leaving a surface without hitting it again
//!
//! A computed intersection point is almost never exactly on the surface; a ray started
//! there may find the same surface again at a tiny `t` ("shadow acne"), or, started on
//! the far side, pass through a neighbouring surface ("light leaks"). A fixed epsilon
//! cannot be right at every scale. We use the method of pbrt-v4 (Pharr, Jakob &
//! Humphreys, "Physically Based Rendering", 4th ed. 2023, section 6.8 "Managing
//! Rounding Error": "Bounding Intersection Point Error" and "Robust Spawned Ray
//! Origins"), which has two halves:
//!
//! 1. **Error bounds on the hit point.** Every intersector returns, with its point `p`,
//!    a per-component bound `e` on `|p - p_exact|` derived from the operations that
//!    computed `p` (triangles: `gamma_7 sum |b_i p_i|` for the barycentric
//!    interpolation; spheres: `gamma_5 |p - c| + gamma_2 |p|` after reprojection onto
//!    the sphere). The exact surface point lies in the box `p +- e`.
//! 2. **Offsetting past the box.** The new origin is moved along the geometric normal
//!    `n` by `d = |n| . e` (the half-width of the box along `n`), to the side the new
//!    direction `w` points to, and each component is then stepped one double further
//!    away, so the rounding of the addition cannot bring it back. The origin is now on
//!    `w`'s side of the surface's tangent plane, whatever the rounding was.
//!
//! For this to work the intersectors must not report hits at "`t` = 0 plus rounding":
//! the triangle test accepts `t` only above its own error bound (pbrt-v4, "Avoiding
//! Intersections Behind Ray Origins") and the sphere test only roots whose
//! interval-arithmetic enclosure is positive. The offset is tiny (a few units in the
//! last place of the point's coordinates), so rays leaving near an edge do not jump
//! through the adjacent surface; only points within such a distance of another
//! surface can still leak.
//!
//! We chose this over Wächter & Binder 2019 ("A fast and robust method for avoiding
//! self-intersection", Ray Tracing Gems ch. 6), whose offsets are fixed multiples of
//! the point's ulp tuned for `f32`: the error bounds here are derived, not tuned, and
//! they also make the `t > 0` decision of the intersectors conservative.
//!
//! Shadow rays between two surface points offset both ends and stop
//! [`SHADOW_EPSILON`] (relative) short of the target, which absorbs the remaining
//! rounding of `t` on the target's own surface.

use glam::DVec3;

use super::aabb::SLAB_WIDENING;
use super::rounding::next_float_towards_sign;

/// A ray `origin + t direction`, `t > 0`.
///
/// Intersectors accept any non-zero direction and return `t` in units of its length;
/// rays spawned by this module have unit directions, as the crate's conventions ask.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    /// Where the ray starts (scene units).
    pub origin: DVec3,
    /// Where it goes (unit length for rays spawned from surfaces).
    pub direction: DVec3,
}

impl Ray {
    /// The ray from `origin` along `direction`.
    pub fn new(origin: DVec3, direction: DVec3) -> Ray {
        Ray { origin, direction }
    }

    /// The point at parameter `t`.
    pub fn at(&self, t: f64) -> DVec3 {
        self.origin + t * self.direction
    }
}

/// A ray and the constants every intersection test of it shares, computed once per
/// traversal: the reciprocal direction for the slab test and the permutation and shear
/// of the watertight triangle test (Woop et al. 2013).
#[derive(Debug, Clone, Copy)]
pub struct PreparedRay {
    /// The ray itself.
    pub ray: Ray,
    /// `1 / direction` per component (`+-inf` for zero components).
    pub(crate) inv_direction: DVec3,
    /// `inv_direction` times the slab test's widening `1 + 2 gamma_3` (for exit
    /// distances; the extra rounding of the product is far inside the margin).
    pub(crate) inv_direction_far: DVec3,
    /// Whether each direction component is negative (including `-0`), which selects
    /// the near and far plane of each slab.
    pub(crate) direction_is_negative: [bool; 3],
    /// `[kx, ky, kz]`: `kz` is the axis of the largest `|direction|` component, `kx, ky`
    /// the next two cyclically.
    pub(crate) permutation: [usize; 3],
    /// `(S_x, S_y, S_z) = (-d_kx / d_kz, -d_ky / d_kz, 1 / d_kz)`: the shear that maps the
    /// ray onto the unit `+z` axis of ray space.
    pub(crate) shear: DVec3,
}

impl PreparedRay {
    /// Precompute the per-ray constants of `ray`.
    pub fn new(ray: &Ray) -> PreparedRay {
        let d = ray.direction;
        let a = d.abs();
        let kz = if a.x >= a.y && a.x >= a.z {
            0
        } else if a.y >= a.z {
            1
        } else {
            2
        };
        let kx = (kz + 1) % 3;
        let ky = (kx + 1) % 3;
        let inv = DVec3::ONE / d;
        PreparedRay {
            ray: *ray,
            inv_direction: inv,
            inv_direction_far: inv * SLAB_WIDENING,
            direction_is_negative: [
                d.x.is_sign_negative(),
                d.y.is_sign_negative(),
                d.z.is_sign_negative(),
            ],
            permutation: [kx, ky, kz],
            // The shear from the reciprocal: any shear defines the same ray up to rounding,
            // and watertightness needs only that every triangle sees the same one.
            shear: DVec3::new(-d[kx] * inv[kz], -d[ky] * inv[kz], inv[kz]),
        }
    }
}

/// Relative amount by which a shadow ray between two points stops short of its target:
/// `t_max = (1 - SHADOW_EPSILON) |target - origin|`. With both ends offset past their
/// error boxes this only has to absorb the rounding of `t` on the target's own surface,
/// which is ~1e-15 of the target triangle's distance; 1e-9 leaves a wide margin and
/// ignores occluders only within a billionth of the segment's length of the target.
pub const SHADOW_EPSILON: f64 = 1e-9;

/// A point on a surface with what a ray needs to leave it robustly: a bound on its
/// rounding error and the geometric normal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfacePoint {
    /// The computed point (scene units).
    pub point: DVec3,
    /// Per-component bound on `|point - exact point|` (scene units, `>= 0`).
    pub error: DVec3,
    /// Unit geometric normal (either orientation; only its line matters here).
    pub normal: DVec3,
}

/// A ray together with the largest `t` that belongs to it (a shadow ray or any other
/// bounded segment).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RaySegment {
    /// The ray, with a unit direction.
    pub ray: Ray,
    /// Intersections with `t > t_max` are not part of the segment.
    pub t_max: f64,
}

impl SurfacePoint {
    /// The origin for a ray leaving this point along `w`: the point moved along the
    /// normal, to `w`'s side, just past the error box (pbrt-v4 `OffsetRayOrigin`).
    #[inline]
    pub fn offset_origin(&self, w: DVec3) -> DVec3 {
        let n = self.normal;
        // Half-width of the error box along n.
        let d = n.abs().dot(self.error);
        // `d n` or its negation, to w's side (the negation as a sign flip, so that it
        // needs no branch).
        let flip = if w.dot(n) < 0.0 { 1u64 << 63 } else { 0 };
        let offset = (d * n)
            .to_array()
            .map(|c| f64::from_bits(c.to_bits() ^ flip));
        let po = self.point + DVec3::from_array(offset);
        // Step each moved component one more double away, so that rounding in the
        // addition cannot have left it inside the box.
        DVec3::new(
            next_float_towards_sign(po.x, offset[0]),
            next_float_towards_sign(po.y, offset[1]),
            next_float_towards_sign(po.z, offset[2]),
        )
    }

    /// A ray leaving this point along `direction` (normalised here); it does not hit this
    /// surface at `t` near zero.
    #[inline]
    pub fn spawn_ray(&self, direction: DVec3) -> Ray {
        let w = direction.normalize();
        Ray::new(self.offset_origin(w), w)
    }

    /// The segment from this point to `target` (a point not on a surface, e.g. a point
    /// light), ending [`SHADOW_EPSILON`] short of it.
    pub fn spawn_ray_to_point(&self, target: DVec3) -> RaySegment {
        let origin = self.offset_origin(target - self.point);
        segment(origin, target)
    }

    /// The segment from this point to another surface point (e.g. a sampled point on an
    /// area light): both ends are offset towards each other, and the segment ends
    /// [`SHADOW_EPSILON`] short of the target, so neither surface occludes it.
    #[inline]
    pub fn spawn_ray_to(&self, target: &SurfacePoint) -> RaySegment {
        let origin = self.offset_origin(target.point - self.point);
        let end = target.offset_origin(origin - target.point);
        segment(origin, end)
    }
}

fn segment(origin: DVec3, end: DVec3) -> RaySegment {
    let v = end - origin;
    let length = v.length();
    RaySegment {
        ray: Ray::new(origin, v / length),
        t_max: length * (1.0 - SHADOW_EPSILON),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_offset_origin_leaves_the_error_box_on_the_side_of_the_direction() {
        let p = SurfacePoint {
            point: DVec3::new(1.0, 2.0, 3.0),
            error: DVec3::new(1e-15, 2e-15, 4e-15),
            normal: DVec3::new(0.0, 0.6, 0.8),
        };
        let half_width = p.normal.abs().dot(p.error);
        for w in [DVec3::new(0.3, 0.5, 0.1), DVec3::new(0.0, -1.0, 0.2)] {
            let o = p.offset_origin(w);
            let side = (o - p.point).dot(p.normal);
            assert!(side.abs() > half_width, "{side} vs {half_width}");
            assert_eq!(side > 0.0, w.dot(p.normal) > 0.0);
        }
    }

    #[test]
    fn prepared_rays_pick_the_dominant_axis_and_shear_onto_it() {
        let ray = Ray::new(DVec3::ZERO, DVec3::new(0.2, -0.9, 0.3));
        let r = PreparedRay::new(&ray);
        assert_eq!(r.permutation, [2, 0, 1]);
        // The sheared direction is (0, 0, 1).
        let d = ray.direction;
        let (kx, ky, kz) = (2, 0, 1);
        assert!((d[kx] + r.shear.x * d[kz]).abs() < 1e-16);
        assert!((d[ky] + r.shear.y * d[kz]).abs() < 1e-16);
        assert!(r.inv_direction_far.x > r.inv_direction.x);
        assert!((r.shear.z * d[kz] - 1.0).abs() < 1e-16);
        assert_eq!(r.direction_is_negative, [false, true, false]);
    }

    #[test]
    fn segments_stop_just_short_of_their_target() {
        let p = SurfacePoint {
            point: DVec3::ZERO,
            error: DVec3::ZERO,
            normal: DVec3::Z,
        };
        let s = p.spawn_ray_to_point(DVec3::new(0.0, 3.0, 4.0));
        assert!((s.ray.direction.length() - 1.0).abs() < 1e-15);
        assert!(s.t_max < 5.0 && s.t_max > 5.0 * (1.0 - 2.0 * SHADOW_EPSILON));
    }
}
