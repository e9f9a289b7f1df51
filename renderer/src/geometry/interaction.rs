//! The record of a ray hitting a scene surface.

use glam::{DVec2, DVec3};

use super::ray::{Ray, RaySegment, SurfacePoint};

/// Which shape of a [`SceneGeometry`](super::SceneGeometry) a hit is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ShapeId {
    /// Triangle `triangle` of mesh `mesh` (indices into the scene's meshes and the mesh's
    /// triangles).
    Triangle {
        /// Index of the mesh.
        mesh: u32,
        /// Index of the triangle in the mesh.
        triangle: u32,
    },
    /// Sphere `sphere` (index into the scene's spheres).
    Sphere {
        /// Index of the sphere.
        sphere: u32,
    },
}

/// Where a ray meets a surface, with everything shading and the next ray need.
///
/// Frames: all vectors are in world space. The geometric normal is the true normal of
/// the surface, oriented by the shape (triangle winding, outward for spheres) and *not*
/// flipped towards the ray, so it tells which side was hit (one-sided emitters, media
/// inside and outside). The shading normal is the interpolated vertex normal where the
/// mesh has one, else the geometric normal; it may lie on the other side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceInteraction {
    /// Ray parameter of the hit (in units of the ray direction's length).
    pub t: f64,
    /// The hit point (scene units), computed from the surface (barycentric
    /// interpolation, or reprojection onto the sphere), not from `o + t d`.
    pub point: DVec3,
    /// Per-component bound on the rounding error of `point` (scene units).
    pub point_error: DVec3,
    /// Unit geometric normal.
    pub geometric_normal: DVec3,
    /// Unit shading normal.
    pub shading_normal: DVec3,
    /// Texture coordinates: interpolated vertex uvs, barycentric `(b1, b2)` for meshes
    /// without them, `(phi / 2 pi, theta / pi)` on spheres.
    pub uv: DVec2,
    /// The shape that was hit.
    pub shape: ShapeId,
    /// The mesh triangle's material index (into the materials of the file the mesh came
    /// from); `None` for spheres and faces without a material.
    pub material: Option<u32>,
}

impl SurfaceInteraction {
    /// The point, its error bound and the geometric normal: what offsetting needs.
    #[inline]
    pub fn surface_point(&self) -> SurfacePoint {
        SurfacePoint {
            point: self.point,
            error: self.point_error,
            normal: self.geometric_normal,
        }
    }

    /// A ray leaving the surface along `direction` (normalised here), started just past
    /// the point's error box on `direction`'s side so that it does not hit this surface
    /// again ([`SurfacePoint::offset_origin`]).
    #[inline]
    pub fn spawn_ray(&self, direction: DVec3) -> Ray {
        self.surface_point().spawn_ray(direction)
    }

    /// The shadow segment to `target`, a point not on a surface (point lights).
    pub fn spawn_ray_to_point(&self, target: DVec3) -> RaySegment {
        self.surface_point().spawn_ray_to_point(target)
    }

    /// The shadow segment to a point on another surface (area lights), offset at both
    /// ends.
    #[inline]
    pub fn spawn_ray_to(&self, target: &SurfacePoint) -> RaySegment {
        self.surface_point().spawn_ray_to(target)
    }
}
