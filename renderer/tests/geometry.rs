//! Ray-scene intersection: the BVH against brute force, watertightness, sphere
//! precision, robust secondary rays, and OBJ/MTL loading.

use std::path::{Path, PathBuf};

use glam::DVec3;

use microscatter::sampling::Pcg32;
use microscatter_render::geometry::{
    brute_force_intersect, brute_force_occluded, load_obj, parse_mtl, parse_obj, Aabb, Aabb4,
    Aabb4Ray, Bvh, BvhOptions, ObjErrorKind, PreparedRay, Primitive, PrimitiveHit, Ray,
    SceneGeometry, Shape, ShapeId, Sphere, SurfacePoint, Triangle, Triangle4, TriangleMesh,
};

// ---------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------

const U: f64 = f64::EPSILON / 2.0;

fn uniform_direction(rng: &mut Pcg32) -> DVec3 {
    let z = 1.0 - 2.0 * rng.next_f64();
    let phi = 2.0 * std::f64::consts::PI * rng.next_f64();
    let s = (1.0 - z * z).max(0.0).sqrt();
    DVec3::new(s * phi.cos(), s * phi.sin(), z)
}

fn uniform_in(rng: &mut Pcg32, lo: f64, hi: f64) -> DVec3 {
    DVec3::new(
        lo + (hi - lo) * rng.next_f64(),
        lo + (hi - lo) * rng.next_f64(),
        lo + (hi - lo) * rng.next_f64(),
    )
}

fn log_uniform(rng: &mut Pcg32, lo: f64, hi: f64) -> f64 {
    (lo.ln() + (hi / lo).ln() * rng.next_f64()).exp()
}

/// A uniformly distributed point of `tri` (as barycentric weights).
fn point_on(rng: &mut Pcg32, tri: &Triangle) -> DVec3 {
    let (mut u, mut v) = (rng.next_f64(), rng.next_f64());
    if u + v > 1.0 {
        (u, v) = (1.0 - u, 1.0 - v);
    }
    (1.0 - u - v) * tri.p0 + u * tri.p1 + v * tri.p2
}

fn triangle_soup(rng: &mut Pcg32, n: usize) -> Vec<Triangle> {
    (0..n)
        .map(|_| {
            let c = uniform_in(rng, 0.0, 1.0);
            let size = log_uniform(rng, 1e-3, 0.3);
            Triangle::new(
                c + size * uniform_direction(rng),
                c + size * uniform_direction(rng),
                c + size * uniform_direction(rng),
            )
        })
        .collect()
}

/// A query: a ray and its `t_max`.
struct Query {
    ray: Ray,
    t_max: f64,
}

/// Random rays about the unit cube: a third aimed at points of `targets`, a third with
/// axis-parallel directions (both signs of zero), the rest in uniform directions; half
/// unbounded, half with a random `t_max`.
fn random_queries(rng: &mut Pcg32, n: usize, targets: &[DVec3]) -> Vec<Query> {
    (0..n)
        .map(|i| {
            let origin = uniform_in(rng, -0.5, 1.5);
            let direction = match i % 3 {
                0 if !targets.is_empty() => {
                    let target = targets[(rng.next_u32() as usize) % targets.len()];
                    target - origin
                }
                1 => {
                    let axis = (rng.next_u32() % 3) as usize;
                    let sign = if rng.next_u32() % 2 == 0 { 1.0 } else { -1.0 };
                    let zero = if rng.next_u32() % 2 == 0 { 0.0 } else { -0.0 };
                    let mut d = DVec3::splat(zero);
                    d[axis] = sign;
                    d
                }
                _ => uniform_direction(rng),
            };
            let t_max = if rng.next_u32() % 2 == 0 {
                f64::INFINITY
            } else {
                2.0 * rng.next_f64()
            };
            Query {
                ray: Ray::new(origin, direction),
                t_max,
            }
        })
        .collect()
}

/// The BVH (with `options`) and brute force agree on every query: the same closest
/// primitive, the same `t` bit for bit (the BVH's four-wide triangle test does the
/// scalar test's arithmetic), the same occlusion answer. Returns the number of hits.
fn assert_bvh_agrees<P: Primitive + Clone>(
    label: &str,
    primitives: &[P],
    queries: &[Query],
    options: BvhOptions,
) -> usize {
    let bvh = Bvh::with_options(primitives.to_vec(), options);
    let stats = bvh.stats();
    assert!(
        stats.max_leaf_size <= options.max_leaf_size,
        "{label}: {stats:?}"
    );
    let mut hits = 0;
    for (i, q) in queries.iter().enumerate() {
        let fast = bvh.intersect(&q.ray, q.t_max);
        let slow = brute_force_intersect(primitives, &q.ray, q.t_max);
        match (fast, slow) {
            (Some(a), Some(b)) => {
                assert_eq!(a.primitive, b.primitive, "{label}: query {i}");
                let (ta, tb) = (a.hit.t(), b.hit.t());
                assert_eq!(
                    ta.to_bits(),
                    tb.to_bits(),
                    "{label}: query {i}: {ta} vs {tb}"
                );
                hits += 1;
            }
            (None, None) => {}
            (a, b) => panic!(
                "{label}: query {i} ({:?}, t_max {}): BVH {:?}, brute force {:?}",
                q.ray,
                q.t_max,
                a.map(|h| h.primitive),
                b.map(|h| h.primitive)
            ),
        }
        assert_eq!(
            bvh.occluded(&q.ray, q.t_max),
            brute_force_occluded(primitives, &q.ray, q.t_max),
            "{label}: occlusion of query {i}"
        );
    }
    hits
}

fn default_and_extreme_options() -> [BvhOptions; 3] {
    [
        BvhOptions::default(),
        BvhOptions {
            bins: 2,
            max_leaf_size: 1,
            traversal_cost: 0.1,
        },
        BvhOptions {
            bins: 32,
            max_leaf_size: 4,
            traversal_cost: 4.0,
        },
    ]
}

/// The unit cube `[0, 1]^3` as 12 triangles wound outward.
fn cube() -> TriangleMesh {
    let positions = (0..8)
        .map(|i| DVec3::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64))
        .collect();
    let quads = [
        [0, 2, 3, 1], // z = 0
        [4, 5, 7, 6], // z = 1
        [0, 1, 5, 4], // y = 0
        [2, 6, 7, 3], // y = 1
        [0, 4, 6, 2], // x = 0
        [1, 3, 7, 5], // x = 1
    ];
    let triangles = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    TriangleMesh::new(positions, triangles).unwrap()
}

fn mesh_triangles(mesh: &TriangleMesh) -> Vec<Triangle> {
    (0..mesh.len()).map(|i| mesh.triangle(i)).collect()
}

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

// ---------------------------------------------------------------------------------
// BVH against brute force
// ---------------------------------------------------------------------------------

#[test]
fn bvh_matches_brute_force_on_random_triangle_soups() {
    let mut rng = Pcg32::new(1, 1);
    let tris = triangle_soup(&mut rng, 3000);
    let targets: Vec<DVec3> = tris.iter().map(|t| point_on(&mut rng, t)).collect();
    let queries = random_queries(&mut rng, 3000, &targets);
    for options in default_and_extreme_options() {
        let hits = assert_bvh_agrees("soup", &tris, &queries, options);
        assert!(hits > 1000, "only {hits} hits: the test would be weak");
    }
}

#[test]
fn bvh_matches_brute_force_on_random_spheres_and_mixed_shapes() {
    let mut rng = Pcg32::new(2, 1);
    let spheres: Vec<Sphere> = (0..800)
        .map(|_| {
            Sphere::new(
                uniform_in(&mut rng, 0.0, 1.0),
                log_uniform(&mut rng, 1e-3, 0.1),
            )
            .unwrap()
        })
        .collect();
    let targets: Vec<DVec3> = spheres
        .iter()
        .map(|s| s.center() + 0.9 * s.radius() * uniform_direction(&mut rng))
        .collect();
    let queries = random_queries(&mut rng, 2000, &targets);
    let hits = assert_bvh_agrees("spheres", &spheres, &queries, BvhOptions::default());
    assert!(hits > 600, "{hits}");

    let mut shapes: Vec<Shape> = spheres.iter().map(|&s| Shape::Sphere(s)).collect();
    shapes.extend(
        triangle_soup(&mut rng, 1000)
            .into_iter()
            .map(Shape::Triangle),
    );
    let hits = assert_bvh_agrees("mixed", &shapes, &queries, BvhOptions::default());
    assert!(hits > 600, "{hits}");
}

#[test]
fn bvh_matches_brute_force_with_degenerate_triangles_mixed_in() {
    let mut rng = Pcg32::new(3, 1);
    let mut tris = triangle_soup(&mut rng, 1500);
    for i in 0..500 {
        let a = uniform_in(&mut rng, 0.0, 1.0);
        let b = uniform_in(&mut rng, 0.0, 1.0);
        tris.push(match i % 3 {
            0 => Triangle::new(a, b, a),
            1 => Triangle::new(a, a, a),
            _ => Triangle::new(a, b, 2.0 * b - a),
        });
    }
    // Interleave so the degenerate ones are everywhere in index order.
    let n = tris.len();
    let tris: Vec<Triangle> = (0..n).map(|i| tris[(i * 7) % n]).collect();
    let targets: Vec<DVec3> = tris.iter().map(|t| point_on(&mut rng, t)).collect();
    let queries = random_queries(&mut rng, 3000, &targets);
    let hits = assert_bvh_agrees("degenerate mix", &tris, &queries, BvhOptions::default());
    assert!(hits > 800, "{hits}");
    // Hits on the degenerate triangles never happen.
    let bvh = Bvh::new(tris.clone());
    for q in &queries {
        if let Some(h) = bvh.intersect(&q.ray, q.t_max) {
            assert!(!tris[h.primitive].is_degenerate());
        }
    }
}

#[test]
fn bvh_hits_are_the_brute_force_hits_bit_for_bit() {
    // t and the barycentrics, on a closed mesh (every ray from inside hits) and a soup.
    let mut rng = Pcg32::new(20, 1);
    let mesh = TriangleMesh::icosphere(3, DVec3::splat(0.5), 0.45);
    for tris in [mesh_triangles(&mesh), triangle_soup(&mut rng, 2000)] {
        let targets: Vec<DVec3> = tris.iter().map(|t| point_on(&mut rng, t)).collect();
        let queries = random_queries(&mut rng, 3000, &targets);
        let bvh = Bvh::new(tris.clone());
        let mut hits = 0;
        for q in &queries {
            let fast = bvh.intersect(&q.ray, q.t_max);
            let slow = brute_force_intersect(&tris, &q.ray, q.t_max);
            assert_eq!(fast.is_some(), slow.is_some(), "{:?}", q.ray);
            if let (Some(a), Some(b)) = (fast, slow) {
                assert_eq!(a.primitive, b.primitive);
                let bits = |h: &microscatter_render::geometry::TriangleHit| {
                    [h.t, h.b0, h.b1, h.b2].map(f64::to_bits)
                };
                assert_eq!(bits(&a.hit), bits(&b.hit), "{:?}", q.ray);
                hits += 1;
            }
        }
        assert!(hits > 1000, "{hits}");
    }
}

/// Rays that are hard for the triangle test: through vertices and edge points, along
/// the axes (with both signs of zero), in the triangle's plane, and from points on the
/// triangle; `t_max` unbounded, random, exactly at a hit, zero and NaN.
fn adversarial_triangle_rays(rng: &mut Pcg32, tris: &[Triangle], n: usize) -> Vec<(Query, usize)> {
    (0..n)
        .map(|i| {
            let index = (rng.next_u32() as usize) % tris.len();
            let tri = &tris[index];
            let vertices = [tri.p0, tri.p1, tri.p2];
            let v = vertices[(rng.next_u32() % 3) as usize];
            let w = vertices[(rng.next_u32() % 3) as usize];
            let on_edge = v + rng.next_f64() * (w - v);
            let target = match i % 4 {
                0 => v,
                1 => on_edge,
                _ => point_on(rng, tri),
            };
            let (origin, direction) = match (i / 4) % 5 {
                0 => {
                    let o = uniform_in(rng, -0.5, 1.5);
                    (o, target - o)
                }
                1 => {
                    let axis = (rng.next_u32() % 3) as usize;
                    let zero = if rng.next_u32() % 2 == 0 { 0.0 } else { -0.0 };
                    let mut d = DVec3::splat(zero);
                    d[axis] = if rng.next_u32() % 2 == 0 { 1.0 } else { -1.0 };
                    (target - 0.7 * d, d)
                }
                2 => {
                    // In the plane of the triangle, through the target.
                    (target - (w - v), w - v)
                }
                3 => (target, uniform_direction(rng)),
                _ => (uniform_in(rng, -0.5, 1.5), uniform_direction(rng)),
            };
            let ray = Ray::new(origin, direction);
            let t_max = match rng.next_u32() % 6 {
                0 | 1 => f64::INFINITY,
                2 => 2.0 * rng.next_f64(),
                3 => tri
                    .intersect(&PreparedRay::new(&ray), f64::INFINITY)
                    .map_or(1.0, |h| h.t),
                4 => 0.0,
                _ => f64::NAN,
            };
            (Query { ray, t_max }, index)
        })
        .collect()
}

#[test]
fn triangle_packs_are_the_scalar_test_lane_by_lane_bit_for_bit() {
    let mut rng = Pcg32::new(21, 1);
    let mut tris = triangle_soup(&mut rng, 400);
    // Shared edges, axis-aligned and degenerate triangles.
    tris.extend(planar_grid(4, 0.5));
    tris.extend(mesh_triangles(&cube()));
    tris.push(Triangle::new(DVec3::ZERO, DVec3::X, 2.0 * DVec3::X));
    tris.push(Triangle::new(DVec3::ONE, DVec3::ONE, DVec3::ONE));
    let queries = adversarial_triangle_rays(&mut rng, &tris, 20_000);
    let mut hits = 0;
    for (i, (q, target)) in queries.iter().enumerate() {
        let ray = PreparedRay::new(&q.ray);
        // A pack of up to four triangles, one of them the one aimed at, with an empty
        // lane now and then.
        let mut lanes: Vec<Option<Triangle>> = (0..1 + i % 4)
            .map(|_| {
                (rng.next_u32() % 7 != 0).then(|| tris[(rng.next_u32() as usize) % tris.len()])
            })
            .collect();
        let n = lanes.len();
        lanes[(rng.next_u32() as usize) % n] = Some(tris[*target]);
        let pack = Triangle4::new(&lanes);
        let hits4 = pack.intersect(&ray, q.t_max);
        for (lane, tri) in lanes.iter().enumerate() {
            let scalar = tri.and_then(|t| t.intersect(&ray, q.t_max));
            let packed = hits4
                .filter(|h| h.hit & (1 << lane) != 0)
                .map(|h| h.lane(lane));
            let bits = |h: microscatter_render::geometry::TriangleHit| {
                [h.t, h.b0, h.b1, h.b2].map(f64::to_bits)
            };
            assert_eq!(
                scalar.map(bits),
                packed.map(bits),
                "query {i} {:?} t_max {} lane {lane}",
                q.ray,
                q.t_max
            );
            hits += usize::from(scalar.is_some());
        }
        if let Some(h) = hits4 {
            assert_eq!(h.hit >> lanes.len(), 0, "empty lanes are never hit");
        }
    }
    assert!(hits > 5000, "{hits}");
}

/// A value on a grid of `2^-10`, below `2^10` in magnitude: exactly representable in
/// `f32` and leaves room for exact sums in `f64`.
fn grid_value(rng: &mut Pcg32) -> f64 {
    ((rng.next_u32() % (1 << 20)) as f64 - (1 << 19) as f64) / 1024.0
}

#[test]
fn the_f32_box_test_never_rejects_a_box_the_exact_ray_meets() {
    // Boxes with f32 coordinates and rays that meet them exactly: the ray passes
    // through a point of the box's surface (corner, edge or face point) at t = 2^k,
    // with the origin computed exactly as point - t d (all values on coarse grids, so
    // no rounding happens). t_max is the touching t itself, or more.
    let mut rng = Pcg32::new(22, 1);
    let mut tested = 0;
    for i in 0..200_000 {
        let a = DVec3::new(
            grid_value(&mut rng),
            grid_value(&mut rng),
            grid_value(&mut rng),
        );
        let b = DVec3::new(
            grid_value(&mut rng),
            grid_value(&mut rng),
            grid_value(&mut rng),
        );
        let mut bounds = Aabb::new(a.min(b), a.max(b));
        if i % 5 == 0 {
            // Flat boxes.
            bounds.max.y = bounds.min.y;
        }
        // A point on the surface: each coordinate at min, max or inside, at least one
        // at a face.
        let mut p = DVec3::ZERO;
        for axis in 0..3 {
            p[axis] = match rng.next_u32() % 3 {
                0 => bounds.min[axis],
                1 => bounds.max[axis],
                _ => {
                    let f = (rng.next_u32() % 1024) as f64 / 1024.0;
                    let v = bounds.min[axis] + f * (bounds.max[axis] - bounds.min[axis]);
                    (v * 1024.0).round() / 1024.0
                }
            };
        }
        p.x = if rng.next_u32() % 2 == 0 {
            bounds.min.x
        } else {
            bounds.max.x
        };
        let mut d = DVec3::ZERO;
        for axis in 0..3 {
            d[axis] = match rng.next_u32() % 6 {
                0 => 0.0,
                1 => -0.0,
                _ => ((rng.next_u32() % 2048) as f64 - 1024.0) / 256.0,
            };
        }
        if d == DVec3::ZERO {
            continue;
        }
        let t = 2f64.powi((rng.next_u32() % 12) as i32 - 4);
        let origin = p - t * d;
        assert_eq!(origin + t * d, p, "exact construction");
        let ray = Ray::new(origin, d);
        let prepared = PreparedRay::new(&ray);
        let box_ray = Aabb4Ray::new(&prepared).expect("in the f32 range");
        let slot = (rng.next_u32() % 4) as usize;
        let mut boxes = vec![Aabb::new(DVec3::splat(1e3), DVec3::splat(1e3 + 1.0)); 4];
        boxes[slot] = bounds;
        let four = Aabb4::new(&boxes);
        assert_eq!(four.get(slot), bounds, "f32 coordinates are stored exactly");
        for t_max in [t, 2.0 * t, f64::INFINITY] {
            let limit = Aabb4Ray::limit(t_max);
            let e = four.entries(&box_ray, limit);
            assert!(
                e.hit & (1 << slot) != 0,
                "{bounds:?} missed by {ray:?} through {p} at t = {t}, t_max {t_max}"
            );
            // The entry distance is not beyond the touching point (up to the bound).
            assert!(e.t_enter[slot] as f64 <= t * (1.0 + 1e-6), "{e:?}");
            // The f64 test agrees.
            assert!(four.entries_f64(&prepared, t_max).hit & (1 << slot) != 0);
            tested += 1;
        }
    }
    assert!(tested > 500_000, "{tested}");
}

#[test]
fn the_f32_box_test_rejects_boxes_that_are_clearly_missed() {
    // Not needed for correctness, but the test must cull: boxes missed by a margin of
    // 1e-4 of the distance are rejected.
    let mut rng = Pcg32::new(23, 1);
    let mut missed = 0;
    for _ in 0..20_000 {
        let c = uniform_in(&mut rng, -10.0, 10.0);
        let half = DVec3::splat(0.5 * log_uniform(&mut rng, 1e-3, 1.0));
        let bounds = Aabb::new(c - half, c + half);
        let origin = c + 30.0 * uniform_direction(&mut rng);
        // Aim beside the box: at a corner pushed outward.
        let corner = c + half * DVec3::new(1.0, 1.0, 1.0) * 1.01 + DVec3::splat(1e-3);
        let ray = Ray::new(origin, (corner + (corner - c) * 0.5 - origin).normalize());
        let prepared = PreparedRay::new(&ray);
        // The slab distances in f64 (accurate to ~1e-15 relative).
        let (mut t_enter, mut t_exit) = (0.0f64, f64::INFINITY);
        for axis in 0..3 {
            let t0 = (bounds.min[axis] - origin[axis]) / ray.direction[axis];
            let t1 = (bounds.max[axis] - origin[axis]) / ray.direction[axis];
            t_enter = t_enter.max(t0.min(t1));
            t_exit = t_exit.min(t0.max(t1));
        }
        let e = Aabb4::new(&[bounds]).entries(
            &Aabb4Ray::new(&prepared).unwrap(),
            Aabb4Ray::limit(f64::INFINITY),
        );
        if t_enter > t_exit * (1.0 + 1e-4) {
            assert_eq!(e.hit, 0, "{bounds:?} {ray:?}");
            missed += 1;
        }
        // Empty slots are never hit.
        assert_eq!(e.hit & !1, 0);
    }
    assert!(missed > 5000, "{missed}");
}

#[test]
fn bvh_matches_brute_force_for_rays_spawned_on_its_surfaces() {
    // Secondary rays as a path tracer makes them, in a closed box with blocks: the
    // Cornell box.
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/meshes");
    let mut tris = Vec::new();
    for name in [
        "floor",
        "ceiling",
        "back_wall",
        "left_wall",
        "right_wall",
        "light",
    ] {
        tris.extend(mesh_triangles(
            &load_obj(&dir.join(format!("{name}.obj"))).unwrap().mesh,
        ));
    }
    for name in ["short_block", "tall_block"] {
        tris.extend(mesh_triangles(
            &load_obj(&dir.join(format!("{name}.obj"))).unwrap().mesh,
        ));
    }
    let mut rng = Pcg32::new(24, 1);
    let bvh = Bvh::new(tris.clone());
    let mut queries = Vec::new();
    for _ in 0..3000 {
        let tri = &tris[(rng.next_u32() as usize) % tris.len()];
        if tri.is_degenerate() {
            continue;
        }
        let p = point_on(&mut rng, tri);
        let b = {
            // Barycentrics of p, for the error bound.
            let s = tri.surface_point(1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0);
            SurfacePoint { point: p, ..s }
        };
        let ray = b.spawn_ray(uniform_direction(&mut rng));
        queries.push(Query {
            ray,
            t_max: f64::INFINITY,
        });
        let target = tris[(rng.next_u32() as usize) % tris.len()];
        let segment = b.spawn_ray_to(&target.surface_point(0.2, 0.3, 0.5));
        queries.push(Query {
            ray: segment.ray,
            t_max: segment.t_max,
        });
    }
    let hits = assert_bvh_agrees("cornell", &tris, &queries, BvhOptions::default());
    assert!(hits > 2000, "{hits}");
    drop(bvh);
}

/// A grid of `n x n` unit squares in the plane `z = height`, two triangles each,
/// sharing vertices.
fn planar_grid(n: usize, height: f64) -> Vec<Triangle> {
    let s = 1.0 / n as f64;
    let mut tris = Vec::new();
    for i in 0..n {
        for j in 0..n {
            let p = |a: usize, b: usize| DVec3::new((i + a) as f64 * s, (j + b) as f64 * s, height);
            tris.push(Triangle::new(p(0, 0), p(1, 0), p(1, 1)));
            tris.push(Triangle::new(p(0, 0), p(1, 1), p(0, 1)));
        }
    }
    tris
}

#[test]
fn bvh_matches_brute_force_when_everything_is_in_one_plane() {
    let mut rng = Pcg32::new(4, 1);
    // An axis-aligned plane: every box is flat.
    let grid = planar_grid(24, 0.5);
    let targets: Vec<DVec3> = grid.iter().map(|t| point_on(&mut rng, t)).collect();
    let mut queries = random_queries(&mut rng, 2000, &targets);
    // Rays straight down through the grid's vertices and edge midpoints (ties between
    // the triangles sharing them), and rays lying in the plane.
    for i in 0..=48 {
        for j in 0..=48 {
            let (x, y) = (i as f64 / 48.0, j as f64 / 48.0);
            queries.push(Query {
                ray: Ray::new(DVec3::new(x, y, 2.0), DVec3::new(0.0, -0.0, -1.0)),
                t_max: f64::INFINITY,
            });
            queries.push(Query {
                ray: Ray::new(DVec3::new(x, -1.0, 0.5), DVec3::new(0.0, 1.0, 0.0)),
                t_max: f64::INFINITY,
            });
        }
    }
    // Random grazing rays from just above the plane.
    for _ in 0..1000 {
        let o = DVec3::new(
            rng.next_f64(),
            rng.next_f64(),
            0.5 + log_uniform(&mut rng, 1e-12, 1e-2),
        );
        let mut d = uniform_direction(&mut rng);
        d.z = -log_uniform(&mut rng, 1e-9, 1e-1);
        queries.push(Query {
            ray: Ray::new(o, d),
            t_max: f64::INFINITY,
        });
    }
    for options in default_and_extreme_options() {
        let hits = assert_bvh_agrees("axis-aligned plane", &grid, &queries, options);
        assert!(hits > 2500, "{hits}");
    }
    // A tilted plane (vertices rounded off it, so boxes are thin but not flat).
    let normal = DVec3::new(1.0, 2.0, 3.0).normalize();
    let (u, v) = (
        normal.any_orthonormal_pair().0,
        normal.any_orthonormal_pair().1,
    );
    let tilted: Vec<Triangle> = grid
        .iter()
        .map(|t| {
            let map = |p: DVec3| DVec3::splat(0.5) + (p.x - 0.5) * u + (p.y - 0.5) * v;
            Triangle::new(map(t.p0), map(t.p1), map(t.p2))
        })
        .collect();
    let targets: Vec<DVec3> = tilted.iter().map(|t| point_on(&mut rng, t)).collect();
    let queries = random_queries(&mut rng, 2000, &targets);
    let hits = assert_bvh_agrees("tilted plane", &tilted, &queries, BvhOptions::default());
    assert!(hits > 500, "{hits}");
}

#[test]
fn bvh_matches_brute_force_with_many_identical_primitives() {
    let mut rng = Pcg32::new(5, 1);
    let a = Triangle::new(DVec3::ZERO, DVec3::X, DVec3::Y);
    let b = Triangle::new(
        DVec3::new(0.2, 0.2, 0.0),
        DVec3::new(1.0, 0.3, 0.0),
        DVec3::new(0.4, 1.0, 0.0),
    );
    let mut tris = Vec::new();
    for i in 0..1200 {
        tris.push(if i % 3 == 0 { b } else { a });
    }
    let targets = [DVec3::new(0.3, 0.3, 0.0), DVec3::new(0.5, 0.5, 0.0)];
    let mut queries = random_queries(&mut rng, 1500, &targets);
    for i in 0..1000 {
        let origin = uniform_in(&mut rng, -0.5, 1.5);
        queries.push(Query {
            ray: Ray::new(origin, targets[i % 2] - origin),
            t_max: f64::INFINITY,
        });
    }
    let hits = assert_bvh_agrees(
        "identical triangles",
        &tris,
        &queries,
        BvhOptions::default(),
    );
    assert!(hits > 300, "{hits}");
    let s = Sphere::new(DVec3::new(0.4, 0.4, 0.0), 0.25).unwrap();
    let spheres = vec![s; 600];
    let hits = assert_bvh_agrees(
        "identical spheres",
        &spheres,
        &queries,
        BvhOptions::default(),
    );
    assert!(hits > 300, "{hits}");
}

#[test]
fn bvh_matches_brute_force_for_axis_parallel_rays_through_vertices() {
    // Origins on the vertex coordinates of a closed mesh, directions along the axes
    // (signed zeros in the other components): slab planes through the origin.
    let mesh = TriangleMesh::icosphere(2, DVec3::splat(0.5), 0.4);
    let tris = mesh_triangles(&mesh);
    let mut queries = Vec::new();
    for p in mesh.positions() {
        for axis in 0..3 {
            for sign in [1.0, -1.0] {
                for zero in [0.0, -0.0] {
                    let mut d = DVec3::splat(zero);
                    d[axis] = sign;
                    let mut o = *p;
                    o[axis] -= sign * 2.0;
                    queries.push(Query {
                        ray: Ray::new(o, d),
                        t_max: f64::INFINITY,
                    });
                }
            }
        }
    }
    let hits = assert_bvh_agrees(
        "axis rays through vertices",
        &tris,
        &queries,
        BvhOptions::default(),
    );
    assert!(hits >= queries.len() / 2, "{hits} of {}", queries.len());
}

#[test]
fn the_tree_does_not_depend_on_the_number_of_threads() {
    let mut rng = Pcg32::new(6, 1);
    let tris = triangle_soup(&mut rng, 30_000);
    let build = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| Bvh::new(tris.clone()))
    };
    let (one, two) = (build(1), build(2));
    assert_eq!(one.nodes(), two.nodes());
    assert_eq!(one.primitive_order(), two.primitive_order());
    assert_eq!(one.nodes(), Bvh::new(tris.clone()).nodes());
    let stats = one.stats();
    assert!(stats.max_leaf_size <= 4 && stats.depth < 64, "{stats:?}");
}

// ---------------------------------------------------------------------------------
// Watertightness
// ---------------------------------------------------------------------------------

/// Möller & Trumbore's test (1997), which is not watertight: the watertightness tests
/// check that it does miss some of their rays, so that they are sharp.
fn moller_trumbore_hits(t: &Triangle, r: &Ray) -> bool {
    let (e1, e2) = (t.p1 - t.p0, t.p2 - t.p0);
    let p = r.direction.cross(e2);
    let det = e1.dot(p);
    if det == 0.0 {
        return false;
    }
    let inv = 1.0 / det;
    let s = r.origin - t.p0;
    let u = s.dot(p) * inv;
    let q = s.cross(e1);
    let v = r.direction.dot(q) * inv;
    (0.0..=1.0).contains(&u) && v >= 0.0 && u + v <= 1.0 && e2.dot(q) * inv > 0.0
}

/// Every intersection of the ray with the triangles (unbounded), clustered: hits at the
/// same distance (several triangles meeting at an edge or vertex) count once.
fn distinct_hits(tris: &[Triangle], ray: &Ray) -> (usize, usize) {
    let prepared = PreparedRay::new(ray);
    let mut ts: Vec<f64> = tris
        .iter()
        .filter_map(|t| t.intersect(&prepared, f64::INFINITY).map(|h| h.t))
        .collect();
    ts.sort_by(f64::total_cmp);
    let raw = ts.len();
    ts.dedup_by(|b, a| (*b - *a).abs() <= 1e-9 * a.abs().max(1e-9));
    (ts.len(), raw)
}

/// Rays aimed exactly at the vertices and at points on the edges of a closed convex
/// mesh. From outside through an interior point, each must find exactly two distinct
/// hits (in and out); from the interior point, exactly one; the BVH must find the
/// entry. Returns the number of targets and how many of the rays from inside
/// Möller-Trumbore misses.
fn assert_watertight(
    label: &str,
    mesh: &TriangleMesh,
    center: DVec3,
    rng: &mut Pcg32,
) -> (usize, usize) {
    let tris = mesh_triangles(mesh);
    let bvh = Bvh::new(tris.clone());
    let mut targets: Vec<DVec3> = mesh.positions().to_vec();
    for t in mesh.triangles() {
        for k in 0..3 {
            let (a, b) = (
                mesh.positions()[t[k] as usize],
                mesh.positions()[t[(k + 1) % 3] as usize],
            );
            for s in [0.5, 1e-9, 1.0 - 1e-9, rng.next_f64()] {
                targets.push(a + s * (b - a));
            }
        }
    }
    let extent = mesh
        .positions()
        .iter()
        .map(|p| (*p - center).length())
        .fold(0.0, f64::max);
    let mut naive_misses = 0;
    for (i, &target) in targets.iter().enumerate() {
        let interior = center + 0.3 * extent * rng.next_f64() * uniform_direction(rng);
        let outward = target - interior;
        let origin = target + (0.5 + 2.0 * rng.next_f64()) * outward;
        let from_outside = Ray::new(origin, target - origin);
        let (clusters, raw) = distinct_hits(&tris, &from_outside);
        assert_eq!(
            clusters, 2,
            "{label}: target {i} from outside: {raw} raw hits"
        );
        let entry = bvh
            .intersect(&from_outside, f64::INFINITY)
            .unwrap_or_else(|| panic!("{label}: BVH missed target {i}"));
        assert!(
            (entry.hit.t - 1.0).abs() < 1e-9,
            "{label}: target {i}: t = {}",
            entry.hit.t
        );

        let from_inside = Ray::new(interior, outward);
        let (clusters, raw) = distinct_hits(&tris, &from_inside);
        assert_eq!(
            clusters, 1,
            "{label}: target {i} from inside: {raw} raw hits"
        );
        let exit = bvh.intersect(&from_inside, f64::INFINITY).unwrap();
        assert!((exit.hit.t - 1.0).abs() < 1e-9);
        if !tris.iter().any(|t| moller_trumbore_hits(t, &from_inside)) {
            naive_misses += 1;
        }
    }
    (targets.len(), naive_misses)
}

#[test]
fn rays_through_shared_edges_and_vertices_never_slip_through() {
    let mut rng = Pcg32::new(7, 1);
    let (n, _) = assert_watertight("cube", &cube(), DVec3::splat(0.5), &mut rng);
    assert!(n > 100);
    let center = DVec3::new(0.3, -0.2, 0.7);
    let sphere = TriangleMesh::icosphere(3, center, 1.3);
    let (n, naive_misses) = assert_watertight("icosphere", &sphere, center, &mut rng);
    assert!(n > 15_000);
    // The same rays slip through Möller-Trumbore's test (about 9% of them).
    assert!(
        naive_misses > n / 50,
        "Möller-Trumbore missed only {naive_misses} of {n}"
    );
    // Far from the origin, where the translation to the ray origin rounds.
    let center = DVec3::new(1e4, -3e4, 2e4);
    let far = TriangleMesh::icosphere(2, center, 0.5);
    assert_watertight("far icosphere", &far, center, &mut rng);
}

#[test]
fn a_closed_mesh_has_an_odd_number_of_surfaces_around_every_interior_point() {
    // Parity: from random interior points in random directions, one crossing; from
    // random exterior points, zero or two.
    let mut rng = Pcg32::new(8, 1);
    let center = DVec3::splat(0.5);
    let mesh = TriangleMesh::icosphere(3, center, 0.5);
    let tris = mesh_triangles(&mesh);
    for _ in 0..2000 {
        let inside = center + 0.45 * rng.next_f64().cbrt() * uniform_direction(&mut rng);
        let (clusters, _) = distinct_hits(&tris, &Ray::new(inside, uniform_direction(&mut rng)));
        assert_eq!(clusters, 1);
        let outside = center + (0.6 + rng.next_f64()) * uniform_direction(&mut rng);
        let (clusters, _) = distinct_hits(&tris, &Ray::new(outside, uniform_direction(&mut rng)));
        assert!(clusters == 0 || clusters == 2, "{clusters}");
    }
}

// ---------------------------------------------------------------------------------
// Sphere precision
// ---------------------------------------------------------------------------------

/// The textbook quadratic `(-b - sqrt(b^2 - 4ac)) / 2a`, to show what the tests catch.
fn textbook_sphere_hit(center: DVec3, radius: f64, ray: &Ray) -> bool {
    let f = ray.origin - center;
    let a = ray.direction.dot(ray.direction);
    let b = 2.0 * f.dot(ray.direction);
    let c = f.dot(f) - radius * radius;
    b * b - 4.0 * a * c >= 0.0
}

#[test]
fn a_tiny_sphere_far_away_is_hit_exactly_where_it_is() {
    // Radius 1e-4 at ~3.9e5 from the ray origins: rays aimed at 0.999 r from the centre
    // hit, at 1.001 r miss. The aim itself is accurate to ~1e-6 r (rounding of the
    // target point and of the direction over 4e5), so the margin of 1e-3 r is safe.
    let mut rng = Pcg32::new(9, 1);
    let center = DVec3::new(1e5, -2e5, 3e5);
    let radius = 1e-4;
    let sphere = Sphere::new(center, radius).unwrap();
    let mut textbook_wrong = 0;
    let n = 2000;
    for i in 0..n {
        let origin = uniform_in(&mut rng, -1.0, 1.0);
        let axis = (center - origin).normalize();
        let (u, v) = axis.any_orthonormal_pair();
        let phi = 2.0 * std::f64::consts::PI * rng.next_f64();
        let side = u * phi.cos() + v * phi.sin();
        let k = if i % 2 == 0 { 0.999 } else { 1.001 };
        let ray = Ray::new(origin, (center + k * radius * side - origin).normalize());
        let hit = sphere.intersect(&PreparedRay::new(&ray), f64::INFINITY);
        assert_eq!(hit.is_some(), k < 1.0, "ray {i} at {k} r");
        if textbook_sphere_hit(center, radius, &ray) != (k < 1.0) {
            textbook_wrong += 1;
        }
        if let Some(h) = hit {
            let p = sphere.hit_point(ray.origin, ray.direction, h.t);
            let off_surface = ((p.surface.point - center).length() - radius).abs();
            // The bound holds per component; its length bounds the distance.
            assert!(
                off_surface <= p.surface.error.length(),
                "ray {i}: {off_surface:e}"
            );
            // ... and it is tiny: the doubles near the sphere are 6e-11 apart.
            assert!(off_surface < 1e-5 * radius, "ray {i}: {off_surface:e}");
        }
    }
    // The textbook discriminant cannot tell these rays apart.
    assert!(
        textbook_wrong > n / 10,
        "textbook wrong on only {textbook_wrong}"
    );
}

/// Double-double arithmetic (Dekker 1971): just enough to evaluate `|o + t d - c|^2 -
/// r^2` with ~106 bits.
#[derive(Clone, Copy)]
struct DoubleDouble(f64, f64);

impl DoubleDouble {
    fn two_sum(a: f64, b: f64) -> DoubleDouble {
        let s = a + b;
        let bb = s - a;
        DoubleDouble(s, (a - (s - bb)) + (b - bb))
    }
    fn two_prod(a: f64, b: f64) -> DoubleDouble {
        let p = a * b;
        DoubleDouble(p, a.mul_add(b, -p))
    }
    fn add(self, o: DoubleDouble) -> DoubleDouble {
        let s = DoubleDouble::two_sum(self.0, o.0);
        let e = s.1 + self.1 + o.1;
        DoubleDouble::two_sum(s.0, e)
    }
    fn mul(self, o: DoubleDouble) -> DoubleDouble {
        let p = DoubleDouble::two_prod(self.0, o.0);
        let e = p.1 + self.0 * o.1 + self.1 * o.0;
        DoubleDouble::two_sum(p.0, e)
    }
    fn neg(self) -> DoubleDouble {
        DoubleDouble(-self.0, -self.1)
    }
}

/// The exact root near `t` of `|o + t d - c|^2 = r^2` for the given doubles, by one
/// Newton step with the residual in double-double.
fn reference_root(center: DVec3, radius: f64, ray: &Ray, t: f64) -> f64 {
    let mut g = DoubleDouble::two_prod(radius, radius).neg();
    let mut slope = 0.0;
    for i in 0..3 {
        let f = DoubleDouble::two_sum(ray.origin[i], -center[i]);
        let x = f.add(DoubleDouble::two_prod(t, ray.direction[i]));
        g = g.add(x.mul(x));
        slope += 2.0 * x.0 * ray.direction[i];
    }
    t - (g.0 + g.1) / slope
}

#[test]
fn a_huge_sphere_near_the_ray_origin_is_hit_at_the_right_distance() {
    // Radius 1e6, origins 1e-6 to 1 above its top. The exact root of the quadratic for
    // the given doubles is the reference; the error allowed is 16 u r: `c = f.f - r^2`
    // carries u |f|^2 from rounding alone, which moves the near root by u r / |cos| with
    // |cos| >= 0.1 here, and the doubles on the surface are u r apart anyway.
    let mut rng = Pcg32::new(10, 1);
    let radius = 1e6;
    let center = DVec3::new(0.0, 0.0, -radius);
    let sphere = Sphere::new(center, radius).unwrap();
    let mut worst = 0.0f64;
    for i in 0..3000 {
        let height = log_uniform(&mut rng, 1e-6, 1.0);
        let origin = DVec3::new(
            2.0 * rng.next_f64() - 1.0,
            2.0 * rng.next_f64() - 1.0,
            height,
        );
        let mut d = uniform_direction(&mut rng);
        d.z = -(0.1 + 0.9 * rng.next_f64());
        let ray = Ray::new(origin, d.normalize());
        let h = sphere
            .intersect(&PreparedRay::new(&ray), f64::INFINITY)
            .unwrap_or_else(|| panic!("ray {i} from {height:e} above missed"));
        let t_ref = reference_root(center, radius, &ray, h.t);
        let error = (h.t - t_ref).abs();
        worst = worst.max(error / (U * radius));
        assert!(error <= 16.0 * U * radius, "ray {i}: t {} vs {t_ref}", h.t);
        assert!(h.t > 0.0);
        // Upward rays from there never hit.
        let up = Ray::new(origin, DVec3::new(d.x, d.y, -d.z).normalize());
        assert!(
            sphere
                .intersect(&PreparedRay::new(&up), f64::INFINITY)
                .is_none(),
            "ray {i} up"
        );
    }
    assert!(worst > 0.0);
}

// ---------------------------------------------------------------------------------
// Robust secondary rays
// ---------------------------------------------------------------------------------

/// A direction leaving a surface with normal `n` on side `side` (+1 or -1): uniform,
/// or grazing (1e-12 to 1e-2 rad above the tangent plane).
fn leaving_direction(rng: &mut Pcg32, n: DVec3, side: f64, grazing: bool) -> DVec3 {
    let (u, v) = n.any_orthonormal_pair();
    let elevation = if grazing {
        log_uniform(rng, 1e-12, 1e-2)
    } else {
        (rng.next_f64()).asin().max(1e-12)
    };
    let phi = 2.0 * std::f64::consts::PI * rng.next_f64();
    let tangent = u * phi.cos() + v * phi.sin();
    (elevation.cos() * tangent + side * elevation.sin() * n).normalize()
}

#[test]
fn rays_leaving_a_triangle_never_hit_it_again() {
    // Triangles from 1e-3 to 1e3 in size, up to 1e6 from the origin; rays leave hit
    // points in random and in grazing directions on both sides.
    let mut rng = Pcg32::new(11, 1);
    let mut tested = 0;
    for _ in 0..300 {
        let scale = log_uniform(&mut rng, 1e-3, 1e3);
        let offset = uniform_direction(&mut rng) * log_uniform(&mut rng, 1e-3, 1e6);
        let tri = Triangle::new(
            offset + scale * uniform_direction(&mut rng),
            offset + scale * uniform_direction(&mut rng),
            offset + scale * uniform_direction(&mut rng),
        );
        let prims = [tri];
        for _ in 0..20 {
            let target = point_on(&mut rng, &tri);
            let origin = target + 2.0 * scale * uniform_direction(&mut rng);
            let ray = Ray::new(origin, (target - origin).normalize());
            let Some(hit) = brute_force_intersect(&prims, &ray, f64::INFINITY) else {
                continue;
            };
            let h = hit.hit;
            let p = tri.surface_point(h.b0, h.b1, h.b2);
            for side in [1.0, -1.0] {
                for grazing in [false, true] {
                    let w = leaving_direction(&mut rng, p.normal, side, grazing);
                    let next = p.spawn_ray(w);
                    assert!(
                        brute_force_intersect(&prims, &next, f64::INFINITY).is_none(),
                        "re-hit: scale {scale:e}, offset {:e}, side {side}, grazing {grazing}",
                        offset.length()
                    );
                    tested += 1;
                }
            }
        }
    }
    assert!(tested > 15_000, "{tested}");
}

#[test]
fn rays_leaving_a_sphere_outward_never_hit_it_and_inward_always_do() {
    let mut rng = Pcg32::new(12, 1);
    for _ in 0..300 {
        let radius = log_uniform(&mut rng, 1e-4, 1e4);
        let center = uniform_direction(&mut rng) * log_uniform(&mut rng, 1e-3, 1e6);
        let sphere = Sphere::new(center, radius).unwrap();
        for _ in 0..20 {
            let target = center + radius * uniform_direction(&mut rng);
            let origin = target + 3.0 * radius * uniform_direction(&mut rng);
            let ray = Ray::new(origin, (target - origin).normalize());
            let Some(h) = sphere.intersect(&PreparedRay::new(&ray), f64::INFINITY) else {
                continue;
            };
            let p = sphere.hit_point(ray.origin, ray.direction, h.t).surface;
            for grazing in [false, true] {
                let out = p.spawn_ray(leaving_direction(&mut rng, p.normal, 1.0, grazing));
                assert!(sphere
                    .intersect(&PreparedRay::new(&out), f64::INFINITY)
                    .is_none());
                // Inward: the far side. The exact exit of the spawned ray (from its
                // actual origin, a few ulps inside) is the reference; the allowed error
                // is the conditioning of the root, u |f| (r + |c|) / chord, since
                // f = o - c is rounded at the scale of |c| and c' = f.f - r^2 at r^2.
                let w = leaving_direction(&mut rng, p.normal, -1.0, grazing);
                let inward = p.spawn_ray(w);
                let far = sphere
                    .intersect(&PreparedRay::new(&inward), f64::INFINITY)
                    .unwrap_or_else(|| panic!("leaked: r {radius:e}, w.n {:e}", w.dot(p.normal)));
                let exact = reference_root(center, radius, &inward, far.t);
                let allowed = 16.0 * U * radius * (radius + center.length()) / exact;
                assert!((far.t - exact).abs() <= allowed, "t {} vs {exact}", far.t);
                assert!(exact > 0.0 && exact <= 2.0 * radius * (1.0 + 1e-9));
            }
        }
    }
}

#[test]
fn rays_inside_closed_meshes_do_not_leak_even_near_edges() {
    // From points on the inside of a cube and an icosphere (hit from the interior),
    // including points within 1e-12 of an edge, rays leaving inward, uniformly and
    // grazing, always hit the mesh again; rays leaving outward never do (convex).
    let mut rng = Pcg32::new(13, 1);
    let scenes = [
        (SceneGeometry::new(vec![cube()], vec![]), DVec3::splat(0.5)),
        (
            SceneGeometry::new(
                vec![TriangleMesh::icosphere(3, DVec3::splat(2.0), 1.5)],
                vec![],
            ),
            DVec3::splat(2.0),
        ),
    ];
    for (scene, center) in &scenes {
        let mesh = &scene.meshes()[0];
        for i in 0..4000 {
            // Aim from the centre at a point of a random triangle, near an edge for half.
            let t = mesh.triangle((rng.next_u32() as usize) % mesh.len());
            let target = if i % 2 == 0 {
                point_on(&mut rng, &t)
            } else {
                let s = rng.next_f64();
                let edge = t.p0 + s * (t.p1 - t.p0);
                edge + log_uniform(&mut rng, 1e-12, 1e-6) * (t.p2 - edge)
            };
            let hit = scene
                .intersect(&Ray::new(*center, target - *center), f64::INFINITY)
                .expect("from the inside every ray hits");
            let p = hit.surface_point();
            let inward = if p.normal.dot(*center - p.point) > 0.0 {
                1.0
            } else {
                -1.0
            };
            for grazing in [false, true] {
                let w = leaving_direction(&mut rng, p.normal, inward, grazing);
                let next = hit.spawn_ray(w);
                let again = scene.intersect(&next, f64::INFINITY);
                assert!(again.is_some(), "leaked at {:?} along {w:?}", p.point);
                assert_ne!(again.unwrap().shape, hit.shape);
                let w = leaving_direction(&mut rng, p.normal, -inward, grazing);
                assert!(!scene.occluded(&hit.spawn_ray(w), f64::INFINITY));
            }
        }
    }
}

#[test]
fn grazing_rays_across_coplanar_neighbours_do_not_hit_them() {
    // A quad split along its diagonal: rays leaving hit points near the diagonal, almost
    // parallel to the plane and across the neighbour, miss both triangles.
    let mut rng = Pcg32::new(14, 1);
    let (a, b, c, d) = (
        DVec3::new(-3.0, -3.0, 7.0),
        DVec3::new(5.0, -2.0, 7.5),
        DVec3::new(4.0, 6.0, 8.0),
        DVec3::new(-4.0, 5.0, 7.5),
    );
    // A parallelogram: d = a + c - b exactly, so the two triangles are coplanar.
    assert_eq!(d, a + c - b);
    let quad = vec![Triangle::new(a, b, c), Triangle::new(a, c, d)];
    for _ in 0..5000 {
        let s = rng.next_f64();
        let on_diagonal = a + s * (c - a);
        let near = on_diagonal + log_uniform(&mut rng, 1e-14, 1e-6) * (b - on_diagonal);
        let origin = near + DVec3::new(0.1, 0.2, 3.0);
        let Some(hit) =
            brute_force_intersect(&quad, &Ray::new(origin, near - origin), f64::INFINITY)
        else {
            panic!("aimed at the quad");
        };
        let h = hit.hit;
        let p = quad[hit.primitive].surface_point(h.b0, h.b1, h.b2);
        // Across the diagonal towards d, lifted off the plane by a tiny angle.
        let across = (d - b).normalize();
        for side in [1.0, -1.0] {
            let lift = log_uniform(&mut rng, 1e-12, 1e-3);
            let w = (across - across.dot(p.normal) * p.normal + side * lift * p.normal).normalize();
            assert!(brute_force_intersect(&quad, &p.spawn_ray(w), f64::INFINITY).is_none());
        }
    }
}

#[test]
fn shadow_rays_between_surfaces_are_not_blocked_by_either_end() {
    // A floor and a light quad facing it, far from the origin; segments between random
    // points on them are unoccluded, and a blocker in between occludes them.
    let mut rng = Pcg32::new(15, 1);
    let o = DVec3::new(1e3, -2e3, 5e2);
    let floor = TriangleMesh::new(
        vec![
            o,
            o + DVec3::new(10.0, 0.0, 0.0),
            o + DVec3::new(10.0, 10.0, 0.0),
            o + DVec3::new(0.0, 10.0, 0.0),
        ],
        vec![[0, 1, 2], [0, 2, 3]],
    )
    .unwrap();
    let l = o + DVec3::new(4.0, 4.0, 5.0);
    let light = TriangleMesh::new(
        vec![
            l,
            l + DVec3::new(0.0, 2.0, 0.0),
            l + DVec3::new(2.0, 2.0, 0.0),
            l + DVec3::new(2.0, 0.0, 0.0),
        ],
        vec![[0, 1, 2], [0, 2, 3]],
    )
    .unwrap();
    let scene = SceneGeometry::new(vec![floor.clone(), light.clone()], vec![]);
    let blocker = Sphere::new(o + DVec3::new(5.0, 5.0, 2.5), 0.5).unwrap();
    let blocked = SceneGeometry::new(vec![floor.clone(), light.clone()], vec![blocker]);
    for i in 0..5000 {
        let floor_triangle = floor.triangle(i % 2);
        let light_triangle = light.triangle((i / 2) % 2);
        let down = Ray::new(point_on(&mut rng, &floor_triangle) + DVec3::Z, -DVec3::Z);
        let hit = scene.intersect(&down, f64::INFINITY).unwrap();
        assert!(matches!(hit.shape, ShapeId::Triangle { mesh: 0, .. }));
        let (u, v) = (rng.next_f64(), rng.next_f64());
        let (u, v) = if u + v > 1.0 {
            (1.0 - u, 1.0 - v)
        } else {
            (u, v)
        };
        let target = light_triangle.surface_point(1.0 - u - v, u, v);
        let segment = hit.spawn_ray_to(&target);
        assert!(!scene.segment_occluded(&segment), "segment {i}");
        // And back from the light to the floor.
        let back = target.spawn_ray_to(&hit.surface_point());
        assert!(!scene.segment_occluded(&back), "segment {i} back");
    }
    // Through the blocker's centre.
    let from = scene
        .intersect(
            &Ray::new(o + DVec3::new(5.0, 5.0, 1.0), -DVec3::Z),
            f64::INFINITY,
        )
        .unwrap();
    let through = SurfacePoint {
        point: o + DVec3::new(5.0, 5.0, 5.0),
        error: DVec3::ZERO,
        normal: -DVec3::Z,
    };
    assert!(blocked.segment_occluded(&from.spawn_ray_to(&through)));
    assert!(!scene.segment_occluded(&from.spawn_ray_to(&through)));
}

// ---------------------------------------------------------------------------------
// Scene geometry: what a hit reports
// ---------------------------------------------------------------------------------

#[test]
fn interactions_report_normals_uvs_materials_and_shapes() {
    let model = load_obj(&data("cube.obj")).unwrap();
    let ball = Sphere::new(DVec3::new(3.0, 0.5, 0.5), 0.5).unwrap();
    let scene = SceneGeometry::new(vec![model.mesh.clone()], vec![ball]);

    // The bottom face (red, index 0) from below, at (0.25, 0.75).
    let hit = scene
        .intersect(
            &Ray::new(DVec3::new(0.25, 0.75, -1.0), DVec3::Z),
            f64::INFINITY,
        )
        .unwrap();
    assert!((hit.t - 1.0).abs() < 1e-15);
    assert_eq!(hit.geometric_normal, -DVec3::Z);
    assert_eq!(hit.shading_normal, -DVec3::Z);
    assert_eq!(hit.material, Some(0));
    assert!(matches!(
        hit.shape,
        ShapeId::Triangle {
            mesh: 0,
            triangle: 0 | 1
        }
    ));
    // The bottom face's corners carry uv = (x, y).
    assert!(
        (hit.uv - glam::DVec2::new(0.25, 0.75)).length() < 1e-15,
        "{:?}",
        hit.uv
    );
    let off = (hit.point - DVec3::new(0.25, 0.75, 0.0)).abs();
    assert!(off.cmple(hit.point_error + DVec3::splat(1e-300)).all());

    // The right face is the emitter.
    let hit = scene
        .intersect(
            &Ray::new(DVec3::new(2.0, 0.5, 0.5), -DVec3::X),
            f64::INFINITY,
        )
        .unwrap();
    assert_eq!(
        model.materials[hit.material.unwrap() as usize].name,
        "light"
    );
    assert_eq!(hit.geometric_normal, DVec3::X);

    // The sphere, from the far side.
    let hit = scene
        .intersect(
            &Ray::new(DVec3::new(5.0, 0.5, 0.5), -DVec3::X),
            f64::INFINITY,
        )
        .unwrap();
    assert_eq!(hit.shape, ShapeId::Sphere { sphere: 0 });
    assert!((hit.t - 1.5).abs() < 1e-15);
    assert!((hit.geometric_normal - DVec3::X).length() < 1e-15);
    assert_eq!(hit.material, None);
    assert!(scene.occluded(&Ray::new(DVec3::new(5.0, 0.5, 0.5), -DVec3::X), 1.5));
    assert!(!scene.occluded(&Ray::new(DVec3::new(5.0, 0.5, 0.5), -DVec3::X), 1.49));
}

#[test]
fn smooth_meshes_interpolate_their_vertex_normals() {
    let mesh = TriangleMesh::icosphere(2, DVec3::ZERO, 1.0);
    let scene = SceneGeometry::new(vec![mesh], vec![]);
    let mut rng = Pcg32::new(16, 1);
    for _ in 0..200 {
        let d = uniform_direction(&mut rng);
        let hit = scene
            .intersect(&Ray::new(3.0 * d, -d), f64::INFINITY)
            .unwrap();
        // Vertex normals are radial, so the interpolated normal is close to radial, closer
        // than the facet's.
        let radial = hit.point.normalize();
        assert!((hit.shading_normal.length() - 1.0).abs() < 1e-14);
        assert!(hit.shading_normal.dot(radial) >= hit.geometric_normal.dot(radial) - 1e-12);
    }
}

// ---------------------------------------------------------------------------------
// OBJ and MTL
// ---------------------------------------------------------------------------------

#[test]
fn the_cube_loads_with_its_materials_groups_and_attributes() {
    let model = load_obj(&data("cube.obj")).unwrap();
    let mesh = &model.mesh;
    assert_eq!(mesh.len(), 12);
    // Every face has its own normal: 6 faces x 4 corners distinct vertices.
    assert_eq!(mesh.positions().len(), 24);
    assert_eq!(mesh.normals().unwrap().len(), 24);
    assert_eq!(mesh.uvs().unwrap().len(), 24);
    assert!((mesh.area() - 6.0).abs() < 1e-14);

    let names: Vec<&str> = model.materials.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["red", "white", "light"]);
    let [red, white, light] = [
        &model.materials[0],
        &model.materials[1],
        &model.materials[2],
    ];
    assert_eq!(red.diffuse, DVec3::new(0.8, 0.1, 0.1));
    assert_eq!(red.specular, DVec3::splat(0.04));
    assert_eq!(red.specular_exponent, 20.0);
    assert_eq!(white.diffuse, DVec3::splat(0.7));
    assert_eq!(white.emission, DVec3::ZERO);
    assert_eq!(light.emission, DVec3::new(17.0, 12.0, 4.0));
    assert_eq!(light.diffuse, DVec3::ZERO);
    assert_eq!(
        (light.ior, light.dissolve, light.illum),
        (1.5, 0.9, Some(2))
    );
    assert_eq!(
        light.diffuse_texture.as_deref(),
        Some(data("textures/light.png").as_path())
    );
    assert_eq!(light.file, data("cube.mtl"));
    assert_eq!(light.line, 10);
    // map_Bump is reported, with its file and line.
    assert_eq!(model.warnings.len(), 1, "{:?}", model.warnings);
    assert!(
        model.warnings[0].contains("cube.mtl:17"),
        "{}",
        model.warnings[0]
    );

    let m: Vec<Option<u32>> = mesh.triangle_materials().to_vec();
    let expected: Vec<Option<u32>> = [0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2]
        .iter()
        .map(|&i| Some(i))
        .collect();
    assert_eq!(m, expected);
    assert_eq!(model.objects.len(), 1);
    assert_eq!(model.objects[0].name, "cube");
    assert_eq!(model.objects[0].triangles, 0..12);
    let groups: Vec<(&str, std::ops::Range<usize>)> = model
        .groups
        .iter()
        .map(|g| (g.name.as_str(), g.triangles.clone()))
        .collect();
    assert_eq!(groups, [("bottom_and_top", 0..4), ("sides", 4..12)]);

    // The negative-index face is the front face (y = 0) with normal -y.
    let front = mesh.triangle(4);
    assert_eq!(front.geometric_normal(), -DVec3::Y);
    assert_eq!(
        mesh.normals().unwrap()[mesh.triangles()[4][0] as usize],
        -DVec3::Y
    );
    // Every face is wound outward.
    for i in 0..12 {
        let t = mesh.triangle(i);
        let outward = (t.p0 + t.p1 + t.p2) / 3.0 - DVec3::splat(0.5);
        assert!(t.geometric_normal().dot(outward) > 0.0, "triangle {i}");
    }
    // And it is closed: watertight like the hand-built cube.
    let mut rng = Pcg32::new(17, 1);
    assert_watertight("cube.obj", mesh, DVec3::splat(0.5), &mut rng);
}

#[test]
fn polygons_are_fans_and_negative_indices_count_back() {
    let model = load_obj(&data("polygons.obj")).unwrap();
    let mesh = &model.mesh;
    assert_eq!(mesh.len(), 3 + 4);
    assert!(mesh.normals().is_none());
    assert!(mesh.uvs().is_some());
    // Fans from the first corner.
    let p = mesh.positions();
    for (k, t) in mesh.triangles()[..3].iter().enumerate() {
        assert_eq!(p[t[0] as usize], DVec3::ZERO, "triangle {k}");
    }
    for t in &mesh.triangles()[3..] {
        assert_eq!(p[t[0] as usize], DVec3::new(10.0, 0.0, 0.0));
    }
    // Areas: the pentagon by the shoelace formula, the hexagon likewise.
    let shoelace = |pts: &[(f64, f64)]| {
        let n = pts.len();
        0.5 * (0..n)
            .map(|i| pts[i].0 * pts[(i + 1) % n].1 - pts[(i + 1) % n].0 * pts[i].1)
            .sum::<f64>()
    };
    let pentagon = shoelace(&[(0.0, 0.0), (2.0, 0.0), (3.0, 1.5), (1.0, 3.0), (-1.0, 1.5)]);
    let hexagon = shoelace(&[
        (10.0, 0.0),
        (11.0, 0.0),
        (11.5, 1.0),
        (11.0, 2.0),
        (10.0, 2.0),
        (9.5, 1.0),
    ]);
    assert!((mesh.area() - pentagon - hexagon).abs() < 1e-12);
    // Both face +z.
    for i in 0..mesh.len() {
        assert!(mesh.triangle(i).geometric_normal().dot(DVec3::Z) > 0.999);
    }
    // `l` is reported; `s` is not.
    assert_eq!(model.warnings.len(), 1, "{:?}", model.warnings);
    assert!(
        model.warnings[0].contains("polygons.obj:19"),
        "{}",
        model.warnings[0]
    );
    assert_eq!(mesh.triangle_materials(), &[None; 7]);
}

/// Parse `text` as if it were `tests/data/errors.obj`; the error must name that file
/// and `line`, and its message must contain each of `needles`.
fn assert_obj_error(text: &str, line: usize, needles: &[&str]) -> ObjErrorKind {
    let path = data("errors.obj");
    let e = parse_obj(text, &path).expect_err(text);
    let message = e.to_string();
    assert!(
        message.contains(&format!("errors.obj:{line}: ")),
        "{message}"
    );
    for n in needles {
        assert!(message.contains(n), "`{n}` not in: {message}");
    }
    assert_eq!(e.line, Some(line));
    e.kind
}

const TRIANGLE: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";

#[test]
fn obj_errors_name_the_file_the_line_and_the_problem() {
    assert_obj_error("v 0 0 0\nv 1 x 0\n", 2, &["`x` is not a number"]);
    assert_obj_error("v 0 0 nan\n", 1, &["`nan` is not finite"]);
    assert_obj_error("# comment\nv 0 0\n", 2, &["three coordinates"]);
    assert_obj_error("vn 0 1\n", 1, &["vn"]);
    assert_obj_error("vt\n", 1, &["vt"]);
    assert_obj_error(
        &format!("{TRIANGLE}f 1 2 4\n"),
        4,
        &["vertex index 4", "3 defined"],
    );
    assert_obj_error(&format!("{TRIANGLE}f 0 1 2\n"), 4, &["index 0"]);
    assert_obj_error(&format!("{TRIANGLE}f -4 -2 -1\n"), 4, &["vertex index -4"]);
    assert_obj_error(
        &format!("{TRIANGLE}vt 0 0\nf 1/2 2/1 3/1\n"),
        5,
        &["texture coordinate index 2"],
    );
    assert_obj_error(
        &format!("{TRIANGLE}f 1//1 2//1 3//1\n"),
        4,
        &["normal index 1", "0 defined"],
    );
    assert_obj_error(&format!("{TRIANGLE}f 1 2\n"), 4, &["at least 3 corners"]);
    assert_obj_error(&format!("{TRIANGLE}f 1 2 3/1/1/1\n"), 4, &["`3/1/1/1`"]);
    assert_obj_error(&format!("{TRIANGLE}f 1 2 three\n"), 4, &["`three`"]);
    assert_obj_error("v 0 0 0\nbogus 1 2\n", 2, &["unknown statement `bogus`"]);
    assert_obj_error("cstype bspline\n", 1, &["free-form"]);
    assert_obj_error(&format!("{TRIANGLE}usemtl\n"), 4, &["usemtl"]);
    // A material that no library defines: the usemtl line, the name, the libraries.
    let kind = assert_obj_error(
        &format!("mtllib cube.mtl\n{TRIANGLE}usemtl red\nf 1 2 3\nusemtl green\nf 1 2 3\n"),
        7,
        &["`green`", "cube.mtl"],
    );
    assert!(matches!(kind, ObjErrorKind::UnknownMaterial { .. }));
    assert_obj_error(
        &format!("{TRIANGLE}usemtl red\nf 1 2 3\n"),
        4,
        &["no material library"],
    );
    // usemtl before mtllib is fine.
    let path = data("errors.obj");
    let m = parse_obj(
        &format!("usemtl white\n{TRIANGLE}f 1 2 3\nmtllib cube.mtl\n"),
        &path,
    )
    .unwrap();
    assert_eq!(m.mesh.triangle_materials(), &[Some(1)]);
}

#[test]
fn a_missing_material_library_is_named_with_the_obj_line() {
    let kind = assert_obj_error(
        &format!("# header\nmtllib nowhere.mtl\n{TRIANGLE}"),
        2,
        &["nowhere.mtl", "cannot read material library"],
    );
    let ObjErrorKind::MissingMaterialLibrary { library, .. } = kind else {
        panic!("{kind:?}");
    };
    assert_eq!(library, data("nowhere.mtl"));
}

#[test]
fn errors_inside_a_material_library_name_the_library_and_its_line() {
    let e = load_obj(&data("uses_bad_colour.obj")).unwrap_err();
    let message = e.to_string();
    assert!(
        message.contains("bad_colour.mtl:4: `abc` is not a number"),
        "{message}"
    );
    let path = data("inline.mtl");
    for (text, line, needle) in [
        ("Kd 1 1 1\n", 1, "before the first newmtl"),
        ("newmtl a\nKd 1 1\n", 2, "one or three numbers"),
        ("newmtl a\nKe -1 0 0\n", 2, "negative"),
        ("newmtl a\n\nKd spectral file.rfl\n", 3, "spectral"),
        ("newmtl a\nNs\n", 2, "one number"),
        ("newmtl a\nillum two\n", 2, "`two`"),
        ("newmtl\n", 1, "a material name"),
    ] {
        let e = parse_mtl(text, &path).unwrap_err();
        let message = e.to_string();
        assert!(
            message.contains(&format!("inline.mtl:{line}: ")),
            "{message}"
        );
        assert!(message.contains(needle), "{message}");
    }
}

#[test]
fn a_missing_obj_file_is_named() {
    let e = load_obj(&data("no_such_file.obj")).unwrap_err();
    let message = e.to_string();
    assert!(message.contains("no_such_file.obj"), "{message}");
    assert!(e.line.is_none());
    assert!(matches!(e.kind, ObjErrorKind::Read(_)));
}

#[test]
fn mangled_obj_files_give_errors_not_panics() {
    // Thousands of random edits of the cube: each parses or fails, never panics, and
    // every error names the file and a line.
    let original = std::fs::read_to_string(data("cube.obj")).unwrap();
    let path = data("cube.obj");
    let alphabet: Vec<char> = "0123456789-+./ \n\\#fvtnxeE".chars().collect();
    let mut rng = Pcg32::new(18, 1);
    let mut errors = 0;
    for _ in 0..3000 {
        let mut chars: Vec<char> = original.chars().collect();
        for _ in 0..1 + rng.next_u32() % 4 {
            let i = rng.next_u32() as usize % chars.len();
            match rng.next_u32() % 3 {
                0 => chars[i] = alphabet[rng.next_u32() as usize % alphabet.len()],
                1 => {
                    chars.remove(i);
                }
                _ => chars.insert(i, alphabet[rng.next_u32() as usize % alphabet.len()]),
            }
        }
        let text: String = chars.into_iter().collect();
        if let Err(e) = parse_obj(&text, &path) {
            errors += 1;
            let message = e.to_string();
            assert!(
                message.contains("cube.obj:") || message.contains("cube.mtl"),
                "{message}"
            );
        }
    }
    assert!(errors > 300, "{errors}");
}

#[test]
fn degenerate_rays_hit_nothing_and_do_not_panic() {
    let mut rng = Pcg32::new(19, 1);
    let mut shapes: Vec<Shape> = triangle_soup(&mut rng, 200)
        .into_iter()
        .map(Shape::Triangle)
        .collect();
    shapes.push(Shape::Sphere(Sphere::new(DVec3::splat(0.5), 0.3).unwrap()));
    let bvh = Bvh::new(shapes.clone());
    let inside = DVec3::splat(0.5);
    for ray in [
        Ray::new(inside, DVec3::ZERO),
        Ray::new(inside, DVec3::new(f64::NAN, 0.0, 1.0)),
        Ray::new(DVec3::new(f64::NAN, 0.5, 0.5), DVec3::Z),
        Ray::new(inside, DVec3::new(f64::INFINITY, 0.0, 0.0)),
    ] {
        assert!(bvh.intersect(&ray, f64::INFINITY).is_none(), "{ray:?}");
        assert!(!bvh.occluded(&ray, f64::INFINITY), "{ray:?}");
        assert!(
            brute_force_intersect(&shapes, &ray, f64::INFINITY).is_none(),
            "{ray:?}"
        );
    }
    // A NaN t_max bounds nothing in.
    let ray = Ray::new(inside, DVec3::Z);
    assert!(bvh.intersect(&ray, f64::NAN).is_none());
    assert!(bvh.intersect(&ray, f64::INFINITY).is_some());
}
