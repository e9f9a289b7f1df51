//! Criterion benchmarks of ray-scene intersection on a ~100k-triangle mesh. Run with
//! `cargo bench -p microscatter-render --bench geometry`.
//!
//! The mesh is an icosphere subdivided 6 times (81,920 triangles, radius 1) whose
//! vertices are pushed in or out radially by up to 5%, so that the triangles are not
//! all alike. Everything runs on one thread (a one-thread rayon pool for the build).
//!
//! - `bvh_build/bins/N`: BVH construction (binned SAH with N bins per axis), including
//!   the bounds pass and the copy of the input; `bins/16/two_threads` the default
//!   build on two threads.
//! - `bvh_rays/closest_hit/outside`: 65,536 rays from a sphere of radius 3 towards random points
//!   of the unit ball (most hit; coherence is low), reported per ray.
//! - `bvh_rays/closest_hit/inside`: 65,536 rays from random points inside in uniform directions
//!   (every ray hits, as in a closed room).
//! - `bvh_rays/occluded/*`: the same rays as shadow rays with `t_max` = infinity.
//! - `cornell/*`: the Cornell box of `renderer/scenes/cornell_box.json` (36 triangles),
//!   with the rays a path tracer casts there: `camera` rays from the eye through the
//!   image, `bounce` rays leaving the surfaces those hit in cosine-distributed
//!   directions (spawned as the integrator spawns them), and `shadow` segments from
//!   those surface points to uniform points on the light. `scene_intersect` is the
//!   closest hit with the surface interaction built, as the integrator calls it.

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use glam::DVec3;
use microscatter::sampling::Pcg32;
use microscatter_render::geometry::{
    load_obj, Bvh, BvhOptions, Ray, RaySegment, SceneGeometry, SurfacePoint, Triangle, TriangleMesh,
};

const RAYS: usize = 65_536;

fn uniform_direction(rng: &mut Pcg32) -> DVec3 {
    let z = 1.0 - 2.0 * rng.next_f64();
    let phi = std::f64::consts::TAU * rng.next_f64();
    let s = (1.0 - z * z).max(0.0).sqrt();
    DVec3::new(s * phi.cos(), s * phi.sin(), z)
}

/// The bumpy icosphere's triangles.
fn mesh() -> Vec<Triangle> {
    let sphere = TriangleMesh::icosphere(6, DVec3::ZERO, 1.0);
    let mut rng = Pcg32::new(7, 3);
    let positions: Vec<DVec3> = sphere
        .positions()
        .iter()
        .map(|p| *p * (1.0 + 0.05 * (2.0 * rng.next_f64() - 1.0)))
        .collect();
    let bumpy = TriangleMesh::new(positions, sphere.triangles().to_vec()).unwrap();
    (0..bumpy.len()).map(|i| bumpy.triangle(i)).collect()
}

fn outside_rays() -> Vec<Ray> {
    let mut rng = Pcg32::new(8, 3);
    (0..RAYS)
        .map(|_| {
            let origin = 3.0 * uniform_direction(&mut rng);
            let target = rng.next_f64().cbrt() * uniform_direction(&mut rng);
            Ray::new(origin, (target - origin).normalize())
        })
        .collect()
}

fn inside_rays() -> Vec<Ray> {
    let mut rng = Pcg32::new(9, 3);
    (0..RAYS)
        .map(|_| {
            let origin = 0.9 * rng.next_f64().cbrt() * uniform_direction(&mut rng);
            Ray::new(origin, uniform_direction(&mut rng))
        })
        .collect()
}

fn one_thread() -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
}

fn build(c: &mut Criterion) {
    let tris = mesh();
    let pool = one_thread();
    let mut group = c.benchmark_group("bvh_build");
    group.sample_size(10);
    group.throughput(Throughput::Elements(tris.len() as u64));
    for bins in [8, 16, 32] {
        let options = BvhOptions {
            bins,
            ..BvhOptions::default()
        };
        group.bench_with_input(BenchmarkId::new("bins", bins), &options, |b, options| {
            b.iter(|| pool.install(|| Bvh::with_options(black_box(tris.clone()), *options)))
        });
    }
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    group.bench_function("bins/16/two_threads", |b| {
        b.iter(|| two.install(|| Bvh::new(black_box(tris.clone()))))
    });
    group.finish();
    let bvh = pool.install(|| Bvh::new(tris));
    eprintln!("tree: {:?}", bvh.stats());
}

fn traverse(c: &mut Criterion) {
    let bvh = one_thread().install(|| Bvh::new(mesh()));
    for (name, rays) in [("outside", outside_rays()), ("inside", inside_rays())] {
        let hits = rays
            .iter()
            .filter(|r| bvh.intersect(r, f64::INFINITY).is_some())
            .count();
        eprintln!("{name}: {hits} of {} rays hit", rays.len());
        let mut group = c.benchmark_group("bvh_rays");
        group.sample_size(10);
        group.throughput(Throughput::Elements(rays.len() as u64));
        group.bench_function(BenchmarkId::new("closest_hit", name), |b| {
            b.iter(|| {
                rays.iter()
                    .filter_map(|r| bvh.intersect(black_box(r), f64::INFINITY))
                    .map(|h| h.primitive)
                    .sum::<usize>()
            })
        });
        group.bench_function(BenchmarkId::new("occluded", name), |b| {
            b.iter(|| {
                rays.iter()
                    .filter(|r| bvh.occluded(black_box(r), f64::INFINITY))
                    .count()
            })
        });
        group.finish();
    }
}

/// The Cornell box's meshes, as the scene file lists them.
fn cornell_box() -> SceneGeometry {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/meshes");
    let names = [
        "floor",
        "ceiling",
        "back_wall",
        "left_wall",
        "right_wall",
        "light",
        "short_block",
        "tall_block",
    ];
    let meshes = names
        .iter()
        .map(|n| load_obj(&dir.join(format!("{n}.obj"))).unwrap().mesh)
        .collect();
    SceneGeometry::new(meshes, Vec::new())
}

/// A cosine-distributed direction about `n`.
fn cosine_direction(rng: &mut Pcg32, n: DVec3) -> DVec3 {
    let (r, phi) = (
        rng.next_f64().sqrt(),
        std::f64::consts::TAU * rng.next_f64(),
    );
    let (t, b) = n.any_orthonormal_pair();
    let z = (1.0 - r * r).max(0.0).sqrt();
    (r * phi.cos()) * t + (r * phi.sin()) * b + z * n
}

/// Camera rays, bounce rays and shadow segments of the Cornell box (see the module
/// docs).
fn cornell_rays(scene: &SceneGeometry) -> (Vec<Ray>, Vec<Ray>, Vec<RaySegment>) {
    let mut rng = Pcg32::new(10, 3);
    let eye = DVec3::new(278.0, 273.0, -800.0);
    let half = (39.307648f64.to_radians() / 2.0).tan();
    let camera: Vec<Ray> = (0..RAYS)
        .map(|_| {
            let (x, y) = (2.0 * rng.next_f64() - 1.0, 2.0 * rng.next_f64() - 1.0);
            Ray::new(eye, DVec3::new(-x * half, y * half, 1.0).normalize())
        })
        .collect();
    let light = [
        DVec3::new(343.0, 548.8, 227.0),
        DVec3::new(343.0, 548.8, 332.0),
        DVec3::new(213.0, 548.8, 332.0),
    ];
    let mut bounce = Vec::new();
    let mut shadow = Vec::new();
    for ray in &camera {
        let Some(hit) = scene.intersect(ray, f64::INFINITY) else {
            continue;
        };
        let mut n = hit.geometric_normal;
        if n.dot(ray.direction) > 0.0 {
            n = -n;
        }
        bounce.push(hit.spawn_ray(cosine_direction(&mut rng, n)));
        let (u, v) = (rng.next_f64(), rng.next_f64());
        let target = SurfacePoint {
            point: DVec3::new(213.0 + 130.0 * u, 548.8, 227.0 + 105.0 * v),
            error: DVec3::ZERO,
            normal: (light[1] - light[0]).cross(light[2] - light[0]).normalize(),
        };
        shadow.push(hit.spawn_ray_to(&target));
    }
    (camera, bounce, shadow)
}

fn cornell(c: &mut Criterion) {
    let scene = one_thread().install(cornell_box);
    eprintln!("cornell box tree: {:?}", scene.bvh().stats());
    let (camera, bounce, shadow) = cornell_rays(&scene);
    let bvh = scene.bvh();
    let mut group = c.benchmark_group("cornell");
    group.sample_size(20);
    for (name, rays) in [("camera", &camera), ("bounce", &bounce)] {
        group.throughput(Throughput::Elements(rays.len() as u64));
        group.bench_function(BenchmarkId::new("closest_hit", name), |b| {
            b.iter(|| {
                rays.iter()
                    .filter_map(|r| bvh.intersect(black_box(r), f64::INFINITY))
                    .map(|h| h.primitive)
                    .sum::<usize>()
            })
        });
        group.bench_function(BenchmarkId::new("scene_intersect", name), |b| {
            b.iter(|| {
                rays.iter()
                    .filter_map(|r| scene.intersect(black_box(r), f64::INFINITY))
                    .map(|h| h.t)
                    .sum::<f64>()
            })
        });
    }
    group.throughput(Throughput::Elements(shadow.len() as u64));
    group.bench_function("occluded/shadow", |b| {
        b.iter(|| {
            shadow
                .iter()
                .filter(|s| scene.segment_occluded(black_box(s)))
                .count()
        })
    });
    group.finish();
}

criterion_group!(benches, build, traverse, cornell);
criterion_main!(benches);
