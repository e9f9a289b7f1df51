//! The path integrator on scenes with closed-form answers, and the properties a
//! renderer must have: determinism across thread counts, agreement between seeds and
//! between estimators (next-event estimation + MIS against BSDF sampling only).
//!
//! Tolerances are stated where they are used; statistical ones are multiples of the
//! standard error the film itself measures (per-pixel sample variance / n).

use std::f64::consts::PI;

mod common;
use common::{block_mean, block_z_rms, build, render_scene};

const FURNACE: &str = r#"{
  "version": 1,
  "camera": {"type": "perspective", "eye": [0, 0, 4], "look_at": [0, 0, 0], "fov_deg": 40,
             "width": 32, "height": 32},
  "integrator": {"type": "path", "max_depth": -1, "rr_depth": 5},
  "materials": {"grey": {"type": "diffuse", "reflectance": [0.5, 0.25, 0.8]}},
  "shapes": [{"type": "sphere", "radius": 1, "material": "grey"}],
  "lights": [{"type": "constant", "radiance": 1}]
}"#;

/// pbrt's and Mitsuba's furnace: a convex Lambertian object under uniform radiance L
/// sees only the environment, so it reflects exactly albedo * L in every direction; the
/// background is L. Both the MIS and the BSDF-only estimators must return that, within
/// 5 standard errors of the block mean (a false failure has probability ~6e-7 per
/// channel).
#[test]
fn lambertian_sphere_in_uniform_environment_returns_its_albedo() {
    for sampling in ["mis", "bsdf"] {
        let scene = build(&FURNACE.replace(
            "\"rr_depth\": 5}",
            &format!("\"rr_depth\": 5, \"sampling\": \"{sampling}\"}}"),
        ));
        let film = render_scene(&scene, 64, 1);
        // Pixels whose footprint lies inside the sphere's silhouette: the sphere (radius
        // 1 at distance 4) spans tan^-1(1/sqrt(15)) = 14.5 deg of the 20 deg half field.
        let centre: Vec<(u32, u32)> = (12..20)
            .flat_map(|y| (12..20).map(move |x| (x, y)))
            .collect();
        let (m, e) = block_mean(&film, &centre);
        for (c, albedo) in [0.5, 0.25, 0.8].into_iter().enumerate() {
            assert!(
                (m[c] - albedo).abs() < 5.0 * e[c] + 1e-12,
                "{sampling}: channel {c}: {} vs albedo {albedo} (stderr {})",
                m[c],
                e[c]
            );
        }
        // Background pixels see the environment: exactly 1.
        assert_eq!(film.mean(0, 0), [1.0; 3], "{sampling}");
    }
}

/// A Lambertian plane under a point light: L = (rho / pi) I cos(theta) / d^2, with no
/// noise from the light (one point) and none from the plane (nothing else to see). The
/// camera looks straight down, so each pixel averages the closed form over its
/// footprint; it is compared with the closed form integrated over the footprint by a
/// 16 x 16 midpoint rule (error ~1e-5 relative for these smooth variations). The only
/// noise is the pixel jitter's, measured by the film: within 5 standard errors plus
/// 1e-4 relative for the midpoint rule.
#[test]
fn lambertian_plane_under_a_point_light() {
    let (rho, intensity, h) = (0.6, 5.0, 2.0);
    let json = format!(
        r#"{{
  "version": 1,
  "camera": {{"type": "perspective", "eye": [0, 0, 3], "look_at": [0, 0, 0], "up": [0, 1, 0],
             "fov_deg": 60, "width": 16, "height": 16}},
  "integrator": {{"type": "path", "max_depth": -1}},
  "materials": {{"m": {{"type": "diffuse", "reflectance": {rho}}}}},
  "shapes": [{{"type": "rectangle", "material": "m", "transform": [{{"scale": [10, 10, 1]}}]}}],
  "lights": [{{"type": "point", "position": [0.5, 0, {h}], "intensity": {intensity}}}]
}}"#
    );
    let scene = build(&json);
    let film = render_scene(&scene, 256, 3);
    let camera = scene.camera;
    for (px, py) in [(0u32, 0u32), (8, 8), (3, 12), (15, 4)] {
        // The closed form averaged over the pixel.
        let mut expected = 0.0;
        let n = 16;
        for i in 0..n {
            for j in 0..n {
                let x = px as f64 + (i as f64 + 0.5) / n as f64;
                let y = py as f64 + (j as f64 + 0.5) / n as f64;
                let ray = camera.generate_ray(x, y, [0.5, 0.5]);
                let t = -ray.origin.z / ray.direction.z;
                let p = ray.origin + t * ray.direction;
                let to_light = glam::DVec3::new(0.5, 0.0, h) - p;
                let d2 = to_light.length_squared();
                let cos = to_light.z / d2.sqrt();
                expected += rho / PI * intensity * cos / d2;
            }
        }
        expected /= (n * n) as f64;
        let got = film.mean(px, py)[0];
        let stderr = film.standard_error(px, py)[0];
        assert!(
            stderr < 5e-3 * expected,
            "jitter noise {stderr} of {expected}"
        );
        assert!(
            (got - expected).abs() < 5.0 * stderr + 1e-4 * expected,
            "pixel ({px}, {py}): {got} vs closed form {expected} (stderr {stderr})"
        );
    }
}

/// Seen directly, an area emitter of radiance L is L in every pixel it covers
/// (rectangle and sphere), and black from behind: area emitters are one-sided.
#[test]
fn radiance_of_a_directly_seen_area_light() {
    for shape in [
        r#"{"type": "rectangle", "material": "black", "emitter": {"type": "area", "radiance": [3, 2, 1]}, "transform": [{"scale": [2, 2, 1]}]}"#,
        r#"{"type": "sphere", "radius": 1.5, "material": "black", "emitter": {"type": "area", "radiance": [3, 2, 1]}}"#,
    ] {
        for (eye, lit) in [(4.0, true), (-4.0, false)] {
            let json = format!(
                r#"{{
  "version": 1,
  "camera": {{"type": "perspective", "eye": [0, 0, {eye}], "look_at": [0, 0, 0], "fov_deg": 10,
             "width": 8, "height": 8}},
  "materials": {{"black": {{"type": "diffuse", "reflectance": 0}}}},
  "shapes": [{shape}]
}}"#
            );
            let scene = build(&json);
            let film = render_scene(&scene, 4, 0);
            let expect = if lit || shape.contains("sphere") {
                [3.0, 2.0, 1.0]
            } else {
                [0.0; 3]
            };
            for (x, y) in [(0, 0), (4, 4), (7, 2)] {
                assert_eq!(film.mean(x, y), expect, "{shape} from z = {eye}");
            }
        }
    }
}

/// Irradiance at the origin of the plane z = 0 from a uniform emitting square
/// [-a, a]^2 at height h facing down: Lambert's polygon formula, E = L/2 sum_i
/// theta_i (n . (v_i x v_{i+1}) / |v_i x v_{i+1}|), for the unit vectors v_i to the
/// corners.
fn square_irradiance(radiance: f64, a: f64, h: f64) -> f64 {
    use glam::DVec3;
    let corners = [
        DVec3::new(-a, -a, h),
        DVec3::new(a, -a, h),
        DVec3::new(a, a, h),
        DVec3::new(-a, a, h),
    ];
    let mut sum = 0.0;
    for i in 0..4 {
        let (v0, v1) = (corners[i].normalize(), corners[(i + 1) % 4].normalize());
        let c = v0.cross(v1);
        sum += v0.dot(v1).acos() * c.z / c.length();
    }
    0.5 * radiance * sum.abs()
}

/// A Lambertian floor under a square area light, seen straight down by a narrow camera
/// (pixels within 0.02 of the origin, where E varies by < 1e-4 relative): radiance
/// rho E / pi by NEE + MIS and by BSDF sampling alone, each within 5 standard errors
/// (plus the 1e-4 footprint variation), at max_depth 2 (direct light only: the light's
/// own surface is black so nothing else contributes either way).
#[test]
fn area_light_over_a_plane_matches_lamberts_formula_with_either_estimator() {
    let (rho, radiance, a, h) = (0.7, 4.0, 0.5, 1.0);
    let expected = rho / PI * square_irradiance(radiance, a, h);
    for sampling in ["mis", "bsdf"] {
        let json = format!(
            r#"{{
  "version": 1,
  "camera": {{"type": "perspective", "eye": [0, 0, 0.9], "look_at": [0, 0, 0], "fov_deg": 2,
             "width": 8, "height": 8}},
  "integrator": {{"type": "path", "max_depth": 2, "sampling": "{sampling}"}},
  "materials": {{"floor": {{"type": "diffuse", "reflectance": {rho}}},
                "black": {{"type": "diffuse", "reflectance": 0}}}},
  "shapes": [
    {{"type": "rectangle", "material": "floor", "transform": [{{"scale": [5, 5, 1]}}]}},
    {{"type": "rectangle", "material": "black", "emitter": {{"type": "area", "radiance": {radiance}}},
     "transform": [{{"scale": [{a}, {a}, 1]}}, {{"rotate": {{"axis": [1, 0, 0], "angle_deg": 180}}}},
                   {{"translate": [0, 0, {h}]}}]}}
  ]
}}"#
        );
        let scene = build(&json);
        let film = render_scene(&scene, if sampling == "mis" { 64 } else { 1024 }, 5);
        let all: Vec<(u32, u32)> = (0..8).flat_map(|y| (0..8).map(move |x| (x, y))).collect();
        let (m, e) = block_mean(&film, &all);
        assert!(
            (m[0] - expected).abs() < 5.0 * e[0] + 1e-4 * expected,
            "{sampling}: {} vs {expected} (stderr {})",
            m[0],
            e[0]
        );
    }
}

const BOXED: &str = r#"{
  "version": 1,
  "camera": {"type": "perspective", "eye": [0, 0, 3.5], "look_at": [0, 0, 0], "fov_deg": 50,
             "width": 24, "height": 24},
  "integrator": {"type": "path", "max_depth": 6},
  "materials": {
    "walls": {"type": "twosided", "material": {"type": "diffuse", "reflectance": [0.7, 0.5, 0.3]}},
    "ball": {"type": "diffuse", "reflectance": 0.8},
    "black": {"type": "diffuse", "reflectance": 0}
  },
  "shapes": [
    {"type": "cube", "material": "walls", "flip_normals": true, "transform": [{"scale": [1.5, 1.5, 4]}]},
    {"type": "sphere", "center": [0.4, -0.8, 0], "radius": 0.6, "material": "ball"},
    {"type": "rectangle", "material": "black", "emitter": {"type": "area", "radiance": 6},
     "transform": [{"scale": [0.4, 0.4, 1]}, {"rotate": {"axis": [1, 0, 0], "angle_deg": 90}},
                   {"translate": [0, 1.49, 0]}]},
    {"type": "sphere", "center": [-0.6, 0.7, -0.5], "radius": 0.15, "material": "black",
     "emitter": {"type": "area", "radiance": [8, 4, 2]}}
  ],
  "lights": [{"type": "point", "position": [0.8, 0.8, 1], "intensity": 0.5}]
}"#;

/// Rendering is a pure function of the scene and the seed: one thread and two threads
/// give bitwise the same image.
#[test]
fn images_do_not_depend_on_the_thread_count() {
    let scene = build(BOXED);
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| render_scene(&scene, 4, 9));
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap()
        .install(|| render_scene(&scene, 4, 9));
    assert_eq!(one.pixels(), two.pixels());
}

/// Two seeds, and the two estimators, agree within their noise on a closed box with
/// interreflection, an area light, a small sphere light and a point light. 108 block
/// z-scores: their RMS is 1 +- 0.14 (one sigma of a chi distribution with 108 dof)
/// for consistent renders; 1.6 is about 4 sigma away. A bias of a few percent (e.g.
/// a missing MIS weight or a wrong pdf) gives RMS >> 2 at these sample counts.
#[test]
fn seeds_and_estimators_agree_within_noise() {
    let scene = build(BOXED);
    let a = render_scene(&scene, 32, 1);
    let b = render_scene(&scene, 32, 2);
    let (z, _) = block_z_rms(&a, &b);
    assert!(z < 1.6, "two seeds: block z RMS {z}");
    let bsdf_only = build(&BOXED.replace(
        "\"max_depth\": 6",
        "\"max_depth\": 6, \"sampling\": \"bsdf\"",
    ));
    // The point light cannot be hit by BSDF sampling: without it, both must agree.
    let no_point = |s: &str| {
        s.replace(
            r#"[{"type": "point", "position": [0.8, 0.8, 1], "intensity": 0.5}]"#,
            "[]",
        )
    };
    let mis = render_scene(&build(&no_point(BOXED)), 32, 3);
    let bsdf = render_scene(
        &build(&no_point(&BOXED.replace(
            "\"max_depth\": 6",
            "\"max_depth\": 6, \"sampling\": \"bsdf\"",
        ))),
        256,
        4,
    );
    let (z, _) = block_z_rms(&mis, &bsdf);
    assert!(z < 1.6, "MIS vs BSDF sampling: block z RMS {z}");
    drop(bsdf_only);
}

/// A tabulated BRDF in the MERL layout, end to end: a table of the constant
/// `albedo / pi` (written here with the library's `MerlBrdf::from_fn`, read back by the
/// scene's `merl` material) on the furnace sphere returns its albedo, as the analytic
/// Lambertian does, within 5 standard errors. The table stores 8-byte floats of
/// `albedo / pi` exactly up to the format's per-channel scale, so no interpolation
/// error enters.
#[test]
fn merl_table_in_uniform_environment_returns_its_albedo() {
    use microscatter::bsdf::MerlBrdf;
    let albedo = [0.6, 0.3, 0.9];
    let dir = std::env::temp_dir().join(format!("microscatter-merl-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let table = dir.join("constant.binary");
    std::fs::write(
        &table,
        MerlBrdf::from_fn(|_, _| albedo.map(|a| a / PI)).to_bytes(),
    )
    .unwrap();
    let json = FURNACE.replace(
        r#"{"grey": {"type": "diffuse", "reflectance": [0.5, 0.25, 0.8]}}"#,
        &format!(
            r#"{{"grey": {{"type": "merl", "path": {:?}}}}}"#,
            table.display().to_string()
        ),
    );
    let scene = build(&json);
    let film = render_scene(&scene, 64, 8);
    let centre: Vec<(u32, u32)> = (12..20)
        .flat_map(|y| (12..20).map(move |x| (x, y)))
        .collect();
    let (m, e) = block_mean(&film, &centre);
    for c in 0..3 {
        assert!(
            (m[c] - albedo[c]).abs() < 5.0 * e[c] + 1e-6,
            "channel {c}: {} vs albedo {} (stderr {})",
            m[c],
            albedo[c],
            e[c]
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
