//! Triangles and the watertight ray-triangle intersection of Woop, Benthin & Wald 2013.
//!
//! # The test (Woop et al., "Watertight ray/triangle intersection", JCGT 2(1), 2013)
//!
//! 1. **Translate** the vertices by the ray origin, so the ray starts at `0`.
//! 2. **Permute** axes so that `z` is the axis of the largest `|direction|` component
//!    (`kz`; then `kx`, `ky` cyclically): the shear below never divides by a small number.
//! 3. **Shear** `x += S_x z`, `y += S_y z` with `S_x = -d_x / d_z`, `S_y = -d_y / d_z`:
//!    the ray becomes the `+z` axis, and the 2D question is whether the origin of the
//!    `xy` plane lies in the projected triangle.
//! 4. **Edge functions** `e_0 = x_1 y_2 - y_1 x_2` (and cyclically) are twice the signed
//!    areas of the triangles the origin makes with each edge. The ray hits iff they do
//!    not have mixed signs; zeros are accepted on either side, so a ray through an edge
//!    or vertex hits at least one triangle.
//! 5. **Distance**: with `det = e_0 + e_1 + e_2`, `t = (e_0 z_0 + e_1 z_1 + e_2 z_2) S_z /
//!    det` and the barycentrics are `b_i = e_i / det`.
//!
//! **Why it is watertight.** A vertex's transformed coordinates depend only on the
//! vertex and the ray, so two triangles sharing an edge compute bit-identical sheared
//! endpoints, and their edge functions for that edge are `a b - c d` and `c d - a b`:
//! exact negatives in IEEE arithmetic (multiplication commutes, subtraction is
//! antisymmetric). The origin is therefore on the inner side of the edge for exactly one
//! of them, or exactly on it for both. The paper's fallback to double precision when an
//! edge function is zero is not needed: we compute in `f64` throughout.
//!
//! **Conservative `t > 0`.** A hit is accepted only if `t` exceeds the bound on its
//! rounding error derived in pbrt-v4 (section 6.8, "Avoiding Intersections Behind Ray
//! Origins", here with `f64`'s `gamma_n`), so that a ray spawned by [`SurfacePoint::offset_origin`] never finds the
//! surface it left.
//!
//! Triangles are two-sided: both windings are hit. Triangles whose computed edge cross
//! product is exactly zero (zero area) are never hit, so their normal is always defined.

use glam::DVec3;

use super::aabb::Aabb;
use super::primitive::{Primitive, PrimitiveHit};
use super::ray::{PreparedRay, SurfacePoint};
use super::rounding::gamma;

/// A triangle by its three vertex positions (scene units). The winding `p0 -> p1 -> p2`
/// defines the front side: the geometric normal is `(p1 - p0) x (p2 - p0)`, normalised.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Triangle {
    /// First vertex.
    pub p0: DVec3,
    /// Second vertex.
    pub p1: DVec3,
    /// Third vertex.
    pub p2: DVec3,
}

/// A ray-triangle intersection: the distance and the barycentric coordinates of the hit,
/// `point = b0 p0 + b1 p1 + b2 p2` with `b0 + b1 + b2 = 1`, all in `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriangleHit {
    /// Ray parameter of the hit.
    pub t: f64,
    /// Weight of `p0`.
    pub b0: f64,
    /// Weight of `p1`.
    pub b1: f64,
    /// Weight of `p2`.
    pub b2: f64,
}

impl PrimitiveHit for TriangleHit {
    fn t(&self) -> f64 {
        self.t
    }
}

impl Triangle {
    /// The triangle `p0, p1, p2`.
    pub fn new(p0: DVec3, p1: DVec3, p2: DVec3) -> Triangle {
        Triangle { p0, p1, p2 }
    }

    /// `(p1 - p0) x (p2 - p0)`: twice the area times the unit geometric normal.
    pub fn area_vector(&self) -> DVec3 {
        (self.p1 - self.p0).cross(self.p2 - self.p0)
    }

    /// The area.
    pub fn area(&self) -> f64 {
        0.5 * self.area_vector().length()
    }

    /// Whether the computed area vector is exactly zero (such triangles are never hit).
    pub fn is_degenerate(&self) -> bool {
        self.area_vector().length_squared() == 0.0
    }

    /// The unit geometric normal (right-handed with the winding); NaN for degenerate
    /// triangles.
    pub fn geometric_normal(&self) -> DVec3 {
        self.area_vector().normalize()
    }

    /// The first intersection of `ray` with `0 < t <= t_max` (Woop et al. 2013, with the
    /// conservative `t > 0` of pbrt-v4).
    ///
    /// [`Triangle4::intersect`](super::Triangle4::intersect), which the BVH uses,
    /// repeats this arithmetic lane by lane: change both together (the tests check that
    /// they agree bit for bit).
    #[inline]
    pub fn intersect(&self, ray: &PreparedRay, t_max: f64) -> Option<TriangleHit> {
        let o = ray.ray.origin;
        let [kx, ky, kz] = ray.permutation;
        let s = ray.shear;

        // 1-2. Translate to the ray origin and permute so the ray runs along z.
        let permute = |p: DVec3| {
            let q = (p - o).to_array();
            (q[kx], q[ky], q[kz])
        };
        let (x0, y0, z0) = permute(self.p0);
        let (x1, y1, z1) = permute(self.p1);
        let (x2, y2, z2) = permute(self.p2);

        // 3. Shear the ray onto the z axis (z is scaled only if the edge test passes).
        let (x0, y0) = (x0 + s.x * z0, y0 + s.y * z0);
        let (x1, y1) = (x1 + s.x * z1, y1 + s.y * z1);
        let (x2, y2) = (x2 + s.x * z2, y2 + s.y * z2);

        // 4. Edge functions; mixed signs mean the ray passes outside an edge.
        let e0 = x1 * y2 - y1 * x2;
        let e1 = x2 * y0 - y2 * x0;
        let e2 = x0 * y1 - y0 * x1;
        if (e0 < 0.0 || e1 < 0.0 || e2 < 0.0) && (e0 > 0.0 || e1 > 0.0 || e2 > 0.0) {
            return None;
        }
        let det = e0 + e1 + e2;
        if det == 0.0 {
            // The ray lies in the triangle's plane (or the triangle projects to a line).
            return None;
        }

        // 5. Scaled distance; reject hits behind the origin before dividing.
        let (z0, z1, z2) = (s.z * z0, s.z * z1, s.z * z2);
        let t_scaled = e0 * z0 + e1 * z1 + e2 * z2;
        if (det < 0.0 && t_scaled >= 0.0) || (det > 0.0 && t_scaled <= 0.0) {
            return None;
        }
        let inv_det = 1.0 / det;
        let t = t_scaled * inv_det;
        if t.is_nan() || t > t_max {
            return None;
        }

        // Conservative t > 0: the bound on the rounding error of t (pbrt-v4 6.8), built
        // up from the errors of the sheared z, of x and y, and of the edge functions.
        let max_z = z0.abs().max(z1.abs()).max(z2.abs());
        let max_x = x0.abs().max(x1.abs()).max(x2.abs());
        let max_y = y0.abs().max(y1.abs()).max(y2.abs());
        let delta_z = gamma(3) * max_z;
        let delta_x = gamma(5) * (max_x + max_z);
        let delta_y = gamma(5) * (max_y + max_z);
        let delta_e = 2.0 * (gamma(2) * max_x * max_y + delta_y * max_x + delta_x * max_y);
        let max_e = e0.abs().max(e1.abs()).max(e2.abs());
        let delta_t =
            3.0 * (gamma(3) * max_e * max_z + delta_e * max_z + delta_z * max_e) * inv_det.abs();
        if t <= delta_t {
            return None;
        }
        if self.is_degenerate() {
            return None;
        }
        Some(TriangleHit {
            t,
            b0: e0 * inv_det,
            b1: e1 * inv_det,
            b2: e2 * inv_det,
        })
    }

    /// The point with barycentric coordinates `(b0, b1, b2)` (non-negative, summing to
    /// one), its rounding-error bound `gamma_7 (|b0 p0| + |b1 p1| + |b2 p2|)` (pbrt-v4
    /// 6.8, "Bounding Intersection Point Error"; the barycentric form is far tighter
    /// than `o + t d`) and the geometric normal.
    pub fn surface_point(&self, b0: f64, b1: f64, b2: f64) -> SurfacePoint {
        let (a, b, c) = (b0 * self.p0, b1 * self.p1, b2 * self.p2);
        SurfacePoint {
            point: a + b + c,
            error: gamma(7) * (a.abs() + b.abs() + c.abs()),
            normal: self.geometric_normal(),
        }
    }
}

impl Primitive for Triangle {
    type Hit = TriangleHit;

    fn bounds(&self) -> Aabb {
        Aabb::new(
            self.p0.min(self.p1).min(self.p2),
            self.p0.max(self.p1).max(self.p2),
        )
    }

    #[inline]
    fn intersect(&self, ray: &PreparedRay, t_max: f64) -> Option<TriangleHit> {
        Triangle::intersect(self, ray, t_max)
    }

    fn as_triangle(&self) -> Option<Triangle> {
        Some(*self)
    }

    fn from_triangle_hit(hit: TriangleHit) -> TriangleHit {
        hit
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::ray::Ray;

    fn hit(tri: &Triangle, o: DVec3, d: DVec3) -> Option<TriangleHit> {
        tri.intersect(&PreparedRay::new(&Ray::new(o, d)), f64::INFINITY)
    }

    #[test]
    fn a_ray_through_the_centroid_hits_with_equal_barycentrics() {
        let tri = Triangle::new(DVec3::ZERO, DVec3::X, DVec3::Y);
        let c = (tri.p0 + tri.p1 + tri.p2) / 3.0;
        let h = hit(&tri, c + DVec3::new(0.0, 0.0, 2.0), -DVec3::Z).unwrap();
        assert!((h.t - 2.0).abs() < 1e-15);
        for b in [h.b0, h.b1, h.b2] {
            assert!((b - 1.0 / 3.0).abs() < 1e-15);
        }
        // Both sides are hit; t is in units of the direction's length.
        let h = hit(&tri, c - DVec3::new(0.0, 0.0, 2.0), 4.0 * DVec3::Z).unwrap();
        assert!((h.t - 0.5).abs() < 1e-15);
        let p = tri.surface_point(h.b0, h.b1, h.b2);
        assert!((p.point - c).abs().max_element() <= p.error.max_element() + 1e-17);
        assert_eq!(p.normal, DVec3::Z);
    }

    #[test]
    fn misses_behind_beside_parallel_and_beyond_t_max() {
        let tri = Triangle::new(DVec3::ZERO, DVec3::X, DVec3::Y);
        let o = DVec3::new(0.25, 0.25, 1.0);
        assert!(hit(&tri, o, DVec3::Z).is_none());
        assert!(hit(&tri, DVec3::new(1.0, 1.0, 1.0), -DVec3::Z).is_none());
        assert!(hit(&tri, DVec3::new(-1.0, 0.25, 0.0), DVec3::X).is_none());
        let r = PreparedRay::new(&Ray::new(o, -DVec3::Z));
        assert!(tri.intersect(&r, 0.999).is_none());
        assert!(tri.intersect(&r, 1.0).is_some());
    }

    #[test]
    fn degenerate_triangles_are_never_hit() {
        for tri in [
            Triangle::new(DVec3::ZERO, DVec3::X, 2.0 * DVec3::X),
            Triangle::new(DVec3::ONE, DVec3::ONE, DVec3::ONE),
            Triangle::new(DVec3::ZERO, DVec3::ZERO, DVec3::Y),
        ] {
            assert!(tri.is_degenerate());
            for d in [DVec3::Z, DVec3::new(0.1, 0.2, -1.0), DVec3::Y] {
                assert!(hit(&tri, DVec3::new(0.5, 0.0, 0.5) - d, d).is_none());
            }
        }
    }
}
