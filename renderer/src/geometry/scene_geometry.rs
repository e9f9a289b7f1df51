//! All the surfaces of a scene in one BVH: meshes and spheres.

use super::aabb::Aabb;
use super::bvh::Bvh;
use super::interaction::{ShapeId, SurfaceInteraction};
use super::mesh::TriangleMesh;
use super::primitive::{Primitive, PrimitiveHit};
use super::ray::{PreparedRay, Ray, RaySegment};
use super::sphere::{Sphere, SphereHit};
use super::triangle::{Triangle, TriangleHit};

/// The closed set of primitives a scene is made of.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// One triangle of a mesh (its positions, copied for locality).
    Triangle(Triangle),
    /// A sphere.
    Sphere(Sphere),
}

/// The hit record of a [`Shape`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ShapeHit {
    /// A triangle hit.
    Triangle(TriangleHit),
    /// A sphere hit.
    Sphere(SphereHit),
}

impl PrimitiveHit for ShapeHit {
    fn t(&self) -> f64 {
        match self {
            ShapeHit::Triangle(h) => h.t,
            ShapeHit::Sphere(h) => h.t,
        }
    }
}

impl Primitive for Shape {
    type Hit = ShapeHit;

    fn bounds(&self) -> Aabb {
        match self {
            Shape::Triangle(t) => t.bounds(),
            Shape::Sphere(s) => s.bounds(),
        }
    }

    #[inline]
    fn intersect(&self, ray: &PreparedRay, t_max: f64) -> Option<ShapeHit> {
        match self {
            Shape::Triangle(t) => t.intersect(ray, t_max).map(ShapeHit::Triangle),
            Shape::Sphere(s) => s.intersect(ray, t_max).map(ShapeHit::Sphere),
        }
    }

    fn as_triangle(&self) -> Option<Triangle> {
        match self {
            Shape::Triangle(t) => Some(*t),
            Shape::Sphere(_) => None,
        }
    }

    fn from_triangle_hit(hit: TriangleHit) -> ShapeHit {
        ShapeHit::Triangle(hit)
    }
}

/// The scene's surfaces: meshes and spheres, one BVH over all their primitives.
///
/// Triangles whose area vector is exactly zero are left out (they can never be hit).
/// Closest-hit ties (equal `t`) go to the shape added first: meshes in order, their
/// triangles in order, then spheres.
#[derive(Debug, Clone)]
pub struct SceneGeometry {
    meshes: Vec<TriangleMesh>,
    spheres: Vec<Sphere>,
    bvh: Bvh<Shape>,
    /// The shape of each BVH primitive, by input index.
    shape_ids: Vec<ShapeId>,
}

impl SceneGeometry {
    /// Build the BVH over `meshes` and `spheres` (in parallel with rayon for large
    /// scenes; the tree does not depend on the number of threads).
    pub fn new(meshes: Vec<TriangleMesh>, spheres: Vec<Sphere>) -> SceneGeometry {
        let mut shapes = Vec::new();
        let mut shape_ids = Vec::new();
        for (m, mesh) in meshes.iter().enumerate() {
            for i in 0..mesh.len() {
                let triangle = mesh.triangle(i);
                if !triangle.is_degenerate() {
                    shapes.push(Shape::Triangle(triangle));
                    shape_ids.push(ShapeId::Triangle {
                        mesh: m as u32,
                        triangle: i as u32,
                    });
                }
            }
        }
        for (i, sphere) in spheres.iter().enumerate() {
            shapes.push(Shape::Sphere(*sphere));
            shape_ids.push(ShapeId::Sphere { sphere: i as u32 });
        }
        SceneGeometry {
            meshes,
            spheres,
            bvh: Bvh::new(shapes),
            shape_ids,
        }
    }

    /// The meshes, as given.
    pub fn meshes(&self) -> &[TriangleMesh] {
        &self.meshes
    }

    /// The spheres, as given.
    pub fn spheres(&self) -> &[Sphere] {
        &self.spheres
    }

    /// The BVH over all shapes.
    pub fn bvh(&self) -> &Bvh<Shape> {
        &self.bvh
    }

    /// The box of every surface.
    pub fn bounds(&self) -> Aabb {
        self.bvh.bounds()
    }

    /// The closest surface hit with `0 < t <= t_max`.
    pub fn intersect(&self, ray: &Ray, t_max: f64) -> Option<SurfaceInteraction> {
        let hit = self.bvh.intersect(ray, t_max)?;
        let shape = self.shape_ids[hit.primitive];
        Some(match (shape, hit.hit) {
            (ShapeId::Triangle { mesh, triangle }, ShapeHit::Triangle(h)) => {
                let mesh = &self.meshes[mesh as usize];
                let i = triangle as usize;
                let b = [h.b0, h.b1, h.b2];
                let surface = mesh.triangle(i).surface_point(h.b0, h.b1, h.b2);
                SurfaceInteraction {
                    t: h.t,
                    point: surface.point,
                    point_error: surface.error,
                    geometric_normal: surface.normal,
                    shading_normal: mesh.shading_normal(i, b).unwrap_or(surface.normal),
                    uv: mesh.uv(i, b),
                    shape,
                    material: mesh.triangle_materials()[i],
                }
            }
            (ShapeId::Sphere { sphere }, ShapeHit::Sphere(h)) => {
                let p = self.spheres[sphere as usize].hit_point(ray.origin, ray.direction, h.t);
                SurfaceInteraction {
                    t: h.t,
                    point: p.surface.point,
                    point_error: p.surface.error,
                    geometric_normal: p.surface.normal,
                    shading_normal: p.surface.normal,
                    uv: p.uv,
                    shape,
                    material: None,
                }
            }
            _ => unreachable!("shape ids follow the shapes"),
        })
    }

    /// Whether any surface is hit with `0 < t <= t_max`.
    pub fn occluded(&self, ray: &Ray, t_max: f64) -> bool {
        self.bvh.occluded(ray, t_max)
    }

    /// Whether any surface blocks the segment (a shadow ray).
    pub fn segment_occluded(&self, segment: &RaySegment) -> bool {
        self.bvh.occluded(&segment.ray, segment.t_max)
    }
}
