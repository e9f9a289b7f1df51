//! Ray-scene intersection: rays, triangles, spheres, meshes from OBJ/MTL, the BVH, and
//! robust spawning of secondary rays.
//!
//! # Conventions
//!
//! - **Precision and units.** Everything is `f64` (`glam::DVec3`), in scene units.
//! - **Rays** are `origin + t direction` with `t > 0`; a query covers `0 < t <= t_max`
//!   (pass `f64::INFINITY` for an unbounded ray). Intersectors accept any non-zero
//!   direction and measure `t` in units of its length; rays spawned from surfaces have
//!   unit directions.
//! - **Orientation.** A triangle's front side is given by its winding: the geometric
//!   normal is `(p1 - p0) x (p2 - p0)` normalised (counter-clockwise seen from the front,
//!   as in OBJ and Mitsuba). Sphere normals point outward. Intersections are two-sided;
//!   the [`SurfaceInteraction`] reports the oriented geometric normal so callers decide
//!   what the side means (one-sided emitters, medium interfaces).
//! - **Closest hit** means the smallest `t`; equal `t` goes to the primitive given
//!   first. The BVH and the brute-force reference ([`brute_force_intersect`]) agree
//!   exactly under this rule.
//! - **Secondary rays** are spawned with [`SurfaceInteraction::spawn_ray`] and
//!   [`SurfaceInteraction::spawn_ray_to`], which offset the origin past the hit point's
//!   rounding-error box (pbrt-v4's method, see [`ray`]); never add an epsilon by hand.
//!
//! # Pieces
//!
//! | module | what |
//! |--------|------|
//! | [`ray`] | [`Ray`], [`PreparedRay`], [`SurfacePoint`] and the offsetting of ray origins, [`RaySegment`] |
//! | [`triangle`] | [`Triangle`]: watertight intersection (Woop, Benthin & Wald 2013) |
//! | [`triangle4`] | [`Triangle4`]: the same test on four triangles at once, bit for bit |
//! | [`sphere`] | [`Sphere`]: intersection after Haines et al. 2019, in interval arithmetic |
//! | [`aabb`] | [`Aabb`] and the robust slab test |
//! | [`aabb4`] | [`Aabb4`]: four boxes in `f32` and the conservative four-wide slab test |
//! | [`primitive`] | the [`Primitive`] trait the BVH is generic over |
//! | [`bvh`] | [`Bvh`]: binned SAH (Wald 2007) collapsed to four-wide nodes, closest-hit and any-hit traversal |
//! | [`mesh`] | [`TriangleMesh`]: indexed triangles with normals, uvs and materials |
//! | [`obj`], [`mtl`] | Wavefront OBJ and MTL loading with errors naming file and line |
//! | [`interaction`] | [`SurfaceInteraction`], [`ShapeId`] |
//! | [`scene_geometry`] | [`SceneGeometry`]: meshes and spheres behind one BVH |
//! | [`rounding`] | `gamma_n` error bounds, next-float steps, [`Interval`](rounding::Interval) |
//!
//! # Example
//!
//! ```
//! use glam::DVec3;
//! use microscatter_render::geometry::{Ray, SceneGeometry, Sphere, TriangleMesh};
//!
//! let ball = TriangleMesh::icosphere(3, DVec3::ZERO, 1.0);
//! let moon = Sphere::new(DVec3::new(3.0, 0.0, 0.0), 0.5).unwrap();
//! let scene = SceneGeometry::new(vec![ball], vec![moon]);
//!
//! let ray = Ray::new(DVec3::new(0.0, 0.0, -5.0), DVec3::Z);
//! let hit = scene.intersect(&ray, f64::INFINITY).unwrap();
//! assert!((hit.t - 4.0).abs() < 0.01);
//! // Leave the surface towards the moon without hitting the ball again.
//! let shadow = hit.spawn_ray_to_point(DVec3::new(3.0, 0.0, 0.0));
//! assert!(scene.segment_occluded(&shadow) == scene.occluded(&shadow.ray, shadow.t_max));
//! ```

pub mod aabb;
pub mod aabb4;
pub mod bvh;
pub mod interaction;
pub mod mesh;
pub mod mtl;
pub mod obj;
pub mod primitive;
pub mod ray;
pub mod rounding;
pub mod scene_geometry;
pub mod sphere;
pub mod triangle;
pub mod triangle4;

pub use aabb::Aabb;
pub use aabb4::{Aabb4, Aabb4Entries, Aabb4Ray};
pub use bvh::{
    brute_force_intersect, brute_force_occluded, Bvh, BvhChild, BvhHit, BvhNode, BvhOptions,
    BvhStats,
};
pub use interaction::{ShapeId, SurfaceInteraction};
pub use mesh::{MeshError, TriangleMesh};
pub use mtl::{load_mtl, parse_mtl, MtlLibrary, MtlMaterial};
pub use obj::{load_obj, parse_obj, NamedRange, ObjError, ObjErrorKind, ObjModel};
pub use primitive::{Primitive, PrimitiveHit};
pub use ray::{PreparedRay, Ray, RaySegment, SurfacePoint, SHADOW_EPSILON};
pub use scene_geometry::{SceneGeometry, Shape, ShapeHit};
pub use sphere::{Sphere, SphereError, SphereHit, SpherePoint};
pub use triangle::{Triangle, TriangleHit};
pub use triangle4::{Triangle4, Triangle4Hits};
