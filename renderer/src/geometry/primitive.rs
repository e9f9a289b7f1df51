//! The interface the BVH is built over: anything with bounds and a ray test.

use super::aabb::Aabb;
use super::ray::PreparedRay;
use super::triangle::{Triangle, TriangleHit};

/// What an intersection test returns: at least the ray parameter of the hit, plus
/// whatever the primitive needs to build the full surface interaction later (only the
/// closest hit is ever turned into one).
pub trait PrimitiveHit: Copy {
    /// The ray parameter `t` of the hit (in units of the ray direction's length).
    fn t(&self) -> f64;
}

/// A primitive the BVH can hold (a triangle, a sphere, or an enum over a closed set).
///
/// Contract, which the BVH relies on to return the same answers as a brute-force loop:
/// - `intersect` reports a hit exactly when the first valid hit along the ray has
///   `0 < t <= t_max`, and its `t` does not depend on `t_max` (only whether it is
///   reported does);
/// - every reported hit point lies in `bounds()` up to the rounding of the ray
///   parameter;
/// - a primitive whose [`as_triangle`](Primitive::as_triangle) is `Some(triangle)`
///   intersects exactly as `triangle.intersect(ray, t_max).map(Self::from_triangle_hit)`
///   (the BVH tests such primitives four at a time with
///   [`Triangle4`](super::Triangle4) instead of calling `intersect`).
pub trait Primitive: Send + Sync {
    /// The hit record of one test.
    type Hit: PrimitiveHit;

    /// A box containing the primitive.
    fn bounds(&self) -> Aabb;

    /// The first intersection with `0 < t <= t_max`, if any.
    fn intersect(&self, ray: &PreparedRay, t_max: f64) -> Option<Self::Hit>;

    /// Whether there is any intersection with `0 < t <= t_max` (shadow rays).
    fn occludes(&self, ray: &PreparedRay, t_max: f64) -> bool {
        self.intersect(ray, t_max).is_some()
    }

    /// The primitive as a triangle, if it is one (default: never).
    fn as_triangle(&self) -> Option<Triangle> {
        None
    }

    /// The hit record of a hit on the triangle of [`as_triangle`](Primitive::as_triangle).
    /// Called only for primitives whose `as_triangle` is `Some`; the default, for types
    /// that are never triangles, is never called.
    fn from_triangle_hit(hit: TriangleHit) -> Self::Hit {
        unreachable!("from_triangle_hit({hit:?}) of a type that has no triangles")
    }
}
