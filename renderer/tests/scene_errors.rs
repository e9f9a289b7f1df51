//! Scene files a user gets wrong: every error from `Scene::build` (and the OBJ/MTL
//! loading behind it) names the object, the field and the value, and nothing panics.
//! Fixtures are in `tests/data/scenes/`; most scenes are a small valid base scene with
//! one field changed, so each error is caused by that field alone.

use std::path::{Path, PathBuf};

use serde_json::{json, Value};

use microscatter_render::render::{render, RenderSettings};
use microscatter_render::scene::{
    parse_json, SamplerKind, Scene, SceneDescription, SceneError, ShapeCommon, ShapeDescription,
    TransformStep,
};

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/scenes")
}

/// A valid scene: a diffuse sphere under a constant environment, 8 x 8 pixels.
fn base() -> Value {
    json!({
        "version": 1,
        "camera": {"type": "perspective", "eye": [0, 0, 5], "look_at": [0, 0, 0],
                   "width": 8, "height": 8},
        "sampler": {"spp": 1},
        "materials": {"white": {"type": "diffuse", "reflectance": 0.5}},
        "shapes": [{"type": "sphere", "radius": 1, "material": "white"}],
        "lights": [{"type": "constant", "radiance": 1}]
    })
}

fn description(v: &Value) -> SceneDescription {
    parse_json(&v.to_string()).unwrap_or_else(|e| panic!("{e}: {v}"))
}

fn build(v: &Value) -> Result<Scene, SceneError> {
    Scene::build(&description(v), &fixtures())
}

/// The message of building the base scene after `edit`.
fn error_of(edit: impl FnOnce(&mut Value)) -> String {
    let mut v = base();
    edit(&mut v);
    match build(&v) {
        Ok(_) => panic!("built without an error: {v}"),
        Err(e) => e.to_string(),
    }
}

fn assert_names(message: &str, parts: &[&str]) {
    for p in parts {
        assert!(
            message.contains(p),
            "the message {message:?} does not contain {p:?}"
        );
    }
}

fn settings(spp: u32) -> RenderSettings {
    RenderSettings {
        spp,
        seed: 1,
        sampler: SamplerKind::Independent,
        time_budget: None,
        progress: false,
    }
}

#[test]
fn the_base_scene_builds_and_renders() {
    let scene = build(&base()).unwrap();
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    let image = render(&scene, &settings(1)).unwrap().film.pixels();
    assert_eq!(image.len(), 64);
}

// ---------------------------------------------------------------------------------------
// Meshes

#[test]
fn a_missing_obj_file_is_named_by_its_path() {
    let mut v = base();
    v["shapes"][0] = json!({"type": "obj", "path": "no_such_mesh.obj", "material": "white"});
    let e = build(&v).unwrap_err();
    assert_eq!(e.file, Some(fixtures().join("no_such_mesh.obj")));
    assert_names(
        &e.to_string(),
        &["no_such_mesh.obj", "shapes[0] (obj)", "cannot read"],
    );
}

#[test]
fn a_malformed_obj_line_is_named_by_file_and_line() {
    let e = error_of(|v| {
        v["shapes"][0] = json!({"type": "obj", "path": "bad_line.obj", "material": "white"});
    });
    assert_names(&e, &["bad_line.obj:3:", "shapes[0] (obj)", "`abc`"]);
}

#[test]
fn an_obj_without_mtl_needs_a_material() {
    let e = error_of(|v| v["shapes"][0] = json!({"type": "obj", "path": "no_mtl.obj"}));
    assert_names(&e, &["shapes[0] (obj)", "material", "missing"]);
    // Named, it builds.
    let mut v = base();
    v["shapes"][0] = json!({"type": "obj", "path": "no_mtl.obj", "material": "white"});
    build(&v).unwrap();
}

#[test]
fn a_mesh_index_out_of_range_is_named() {
    let e = error_of(|v| {
        v["shapes"][0] = json!({"type": "mesh", "material": "white",
            "positions": [[0, 0, 0], [1, 0, 0], [0, 1, 0]], "triangles": [[0, 1, 7]]});
    });
    assert_names(&e, &["shapes[0] (mesh)", "7"]);
}

#[test]
fn an_empty_mesh_and_an_empty_scene_render_black_without_panicking() {
    let mut v = base();
    v["shapes"][0] = json!({"type": "mesh", "material": "white", "positions": [], "triangles": []});
    v["lights"] = json!([]);
    let scene = build(&v).unwrap();
    assert!(scene.warnings.iter().any(|w| w.contains("no lights")));
    let image = render(&scene, &settings(1)).unwrap().film.pixels();
    assert!(image.iter().all(|p| *p == [0.0; 3]));
    v["shapes"] = json!([]);
    build(&v).unwrap();
}

/// An OBJ with MTL materials and no scene material: each face gets its MTL material
/// (Kd), and the faces whose MTL has Ke become area lights of radiance Ke.
#[test]
fn obj_mtl_materials_and_emission_are_used() {
    let v = json!({
        "version": 1,
        "camera": {"type": "perspective", "eye": [0, 0, 5], "look_at": [0, 0, 0],
                   "fov_deg": 40, "width": 8, "height": 4},
        "integrator": {"type": "path", "max_depth": 1},
        "shapes": [{"type": "obj", "path": "glow.obj"}],
        "lights": [{"type": "constant", "radiance": 1}]
    });
    let scene = build(&v).unwrap();
    // The constant light and the two triangles of the emissive quad.
    assert_eq!(scene.lights.len(), 3);
    for name in ["glow", "paint"] {
        assert!(
            scene
                .material_names
                .iter()
                .any(|m| m.starts_with("mtl:") && m.ends_with(&format!(":{name}"))),
            "{:?}",
            scene.material_names
        );
    }
    // The quads fill the view; the camera's right is +x, so the left half of the image
    // sees "glow" (x < 0) and the right half "paint". Pixel columns 0-3 and 4-7 meet at
    // the seam x = 0 exactly.
    let pixel = |image: &[[f64; 3]], x: usize, y: usize| image[y * 8 + x];
    let emitted = render(&scene, &settings(4)).unwrap().film.pixels();
    for y in 0..4 {
        for x in 0..8 {
            let expected = if x < 4 { [2.0, 1.0, 0.5] } else { [0.0; 3] };
            assert_eq!(pixel(&emitted, x, y), expected, "pixel ({x}, {y})");
        }
    }
    // One bounce, BSDF sampling only: a Lambertian plane under a unit environment
    // reflects its Kd exactly per sample (f cos / pdf = Kd), up to rounding.
    let mut v = v;
    v["integrator"] = json!({"type": "path", "max_depth": 2, "sampling": "bsdf"});
    let scene = build(&v).unwrap();
    let lit = render(&scene, &settings(4)).unwrap().film.pixels();
    for y in 0..4 {
        for x in 0..8 {
            let expected = if x < 4 {
                [2.5, 1.5, 1.0]
            } else {
                [0.25, 0.5, 0.75]
            };
            let p = pixel(&lit, x, y);
            for c in 0..3 {
                assert!(
                    (p[c] - expected[c]).abs() < 1e-12,
                    "pixel ({x}, {y}): {p:?}, expected {expected:?}"
                );
            }
        }
    }
}

#[test]
fn an_emitter_of_zero_area_is_an_error() {
    let e = error_of(|v| {
        // Collinear and repeated vertices: every triangle is degenerate.
        v["shapes"][0] = json!({"type": "mesh", "material": "white",
            "positions": [[0, 0, 0], [1, 0, 0], [2, 0, 0]],
            "triangles": [[0, 1, 2], [0, 0, 1]],
            "emitter": {"type": "area", "radiance": 1}});
    });
    assert_names(&e, &["shapes[0] (mesh)", "emitter", "zero area"]);
}

// ---------------------------------------------------------------------------------------
// Names

#[test]
fn an_unknown_material_lists_the_known_ones() {
    let e = error_of(|v| {
        v["materials"]["black"] = json!({"type": "diffuse", "reflectance": 0});
        v["shapes"][0]["material"] = json!("nope");
    });
    assert_names(
        &e,
        &["shapes[0] (sphere)", "material", "\"nope\"", "black, white"],
    );
}

#[test]
fn an_unknown_medium_lists_the_known_ones() {
    let e = error_of(|v| v["shapes"][0]["interior"] = json!("fog"));
    assert_names(
        &e,
        &["shapes[0] (sphere)", "interior", "\"fog\"", "none defined"],
    );
    let e = error_of(|v| {
        v["media"] = json!({"smoke": {"type": "homogeneous"}});
        v["shapes"][0]["exterior"] = json!("fog");
    });
    assert_names(&e, &["exterior", "\"fog\"", "smoke"]);
    let e = error_of(|v| v["camera"]["medium"] = json!("fog"));
    assert_names(&e, &["camera.medium", "\"fog\""]);
}

// ---------------------------------------------------------------------------------------
// Transforms and shapes

#[test]
fn a_nan_in_a_transform_matrix_is_named() {
    // JSON has no NaN, but a description built in code (or by an importer) can.
    let mut desc = description(&base());
    let mut rows = [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ];
    rows[1][2] = f64::NAN;
    desc.shapes[0] = ShapeDescription::Rectangle {
        common: ShapeCommon {
            material: Some("white".into()),
            transform: vec![
                TransformStep::Translate([0.0, 0.0, 1.0]),
                TransformStep::Matrix(rows),
            ],
            ..ShapeCommon::default()
        },
    };
    let e = Scene::build(&desc, &fixtures()).unwrap_err().to_string();
    assert_names(
        &e,
        &["shapes[0] (rectangle)", "transform[1]", "NaN", "non-finite"],
    );
}

#[test]
fn a_zero_scale_is_named() {
    let e = error_of(|v| {
        v["shapes"][0] = json!({"type": "rectangle", "material": "white",
            "transform": [{"scale": [1, 0, 1]}]});
    });
    assert_names(
        &e,
        &[
            "shapes[0] (rectangle)",
            "transform[0]",
            "scale",
            "[1, 0, 1]",
        ],
    );
}

#[test]
fn a_non_uniform_scale_on_a_sphere_is_named() {
    let e = error_of(|v| {
        v["shapes"][0]["transform"] = json!([{"scale": [1, 2, 1]},
            {"rotate": {"axis": [0, 0, 1], "angle_deg": 30}}, {"translate": [0, 1, 0]}]);
    });
    // The value: the scale factors (the lengths of the transformed unit axes).
    assert_names(
        &e,
        &[
            "shapes[0] (sphere)",
            "transform",
            "[1.0, 2.0, 1.0]",
            "uniformly",
        ],
    );
    // Uniform scales, rotations and translations are fine.
    let mut v = base();
    v["shapes"][0]["transform"] = json!([{"scale": [2, 2, 2]},
        {"rotate": {"axis": [1, 1, 0], "angle_deg": 30}}, {"translate": [0, 1, 0]}]);
    build(&v).unwrap();
}

#[test]
fn a_negative_sphere_radius_is_named() {
    let e = error_of(|v| v["shapes"][0]["radius"] = json!(-1.5));
    assert_names(&e, &["shapes[0] (sphere)", "radius", "-1.5"]);
    let e = error_of(|v| v["shapes"][0]["radius"] = json!(0));
    assert_names(&e, &["radius", "0"]);
}

#[test]
fn a_degenerate_rotation_is_named() {
    let e = error_of(|v| {
        v["shapes"][0]["transform"] = json!([{"rotate": {"axis": [0, 0, 0], "angle_deg": 30}}]);
    });
    assert_names(&e, &["shapes[0] (sphere)", "transform[0]", "axis"]);
}

// ---------------------------------------------------------------------------------------
// Emission and materials

#[test]
fn negative_radiance_is_named() {
    let e =
        error_of(|v| v["shapes"][0]["emitter"] = json!({"type": "area", "radiance": [-1, 1, 1]}));
    assert_names(&e, &["shapes[0] (sphere)", "emitter.radiance", "-1"]);
    let e = error_of(|v| v["lights"][0]["radiance"] = json!(-2));
    assert_names(&e, &["lights[0]", "radiance", "-2"]);
    let e = error_of(|v| {
        v["lights"][0] = json!({"type": "point", "position": [0, 3, 0], "intensity": [1, -3, 1]})
    });
    assert_names(&e, &["lights[0]", "intensity", "-3"]);
}

#[test]
fn a_reflectance_above_one_is_named() {
    let e = error_of(|v| v["materials"]["white"]["reflectance"] = json!(1.5));
    assert_names(&e, &["materials.white", "reflectance", "1.5", "[0, 1]"]);
    let e = error_of(|v| v["materials"]["white"]["reflectance"] = json!([0.5, 1.25, 0.5]));
    assert_names(&e, &["materials.white", "reflectance", "1.25"]);
}

#[test]
fn a_non_positive_alpha_on_rough_conductor_is_named() {
    for alpha in ["0", "-0.1"] {
        let e = error_of(|v| {
            v["materials"]["white"] = json!({"type": "rough_conductor", "metal": "gold",
                "alpha": alpha.parse::<f64>().unwrap()});
        });
        assert_names(&e, &["materials.white", "alpha", alpha, "> 0"]);
    }
}

#[test]
fn an_unknown_metal_lists_the_known_ones() {
    let e = error_of(|v| {
        v["materials"]["white"] = json!({"type": "conductor", "metal": "unobtainium"})
    });
    assert_names(&e, &["materials.white", "metal", "unobtainium", "gold"]);
}

// ---------------------------------------------------------------------------------------
// Integrator, sampler and camera

#[test]
fn a_max_depth_of_zero_or_below_minus_one_is_named() {
    for depth in [0, -2] {
        let e = error_of(|v| v["integrator"] = json!({"type": "path", "max_depth": depth}));
        assert_names(&e, &["integrator.max_depth", &format!("{depth} must be")]);
    }
}

#[test]
fn zero_spp_is_named() {
    let e = error_of(|v| v["sampler"]["spp"] = json!(0));
    assert_names(&e, &["sampler.spp", "0"]);
}

#[test]
fn a_camera_looking_at_its_eye_is_named() {
    let e = error_of(|v| v["camera"]["look_at"] = json!([0, 0, 5]));
    assert_names(&e, &["camera.look_at", "[0, 0, 5]", "eye"]);
}

#[test]
fn a_field_of_view_of_180_degrees_is_named() {
    let e = error_of(|v| v["camera"]["fov_deg"] = json!(180));
    assert_names(&e, &["camera.fov_deg", "180"]);
}

#[test]
fn other_camera_fields_are_named() {
    let e = error_of(|v| v["camera"]["fov_axis"] = json!("z"));
    assert_names(&e, &["camera.fov_axis", "z"]);
    let e = error_of(|v| v["camera"]["width"] = json!(0));
    assert_names(&e, &["camera.width", "0"]);
    let e = error_of(|v| v["camera"]["up"] = json!([0, 0, 1]));
    assert_names(&e, &["camera.up", "[0, 0, 1]"]);
}

#[test]
fn a_medium_behind_a_dielectric_mesh_is_warned_about_under_volpath() {
    // A medium in a dielectric cube: refracted next-event estimation covers smooth
    // spheres only, so the scene says so (naming the medium), for volumetric
    // integrators; a smooth dielectric sphere gets no warning.
    let mut v = base();
    v["integrator"] = json!({"type": "volpath"});
    v["materials"]["glass"] = json!({"type": "dielectric", "int_ior": 1.33});
    v["media"] = json!({"juice": {"type": "homogeneous", "sigma_t": 2, "albedo": 0.9}});
    v["shapes"] = json!([{"type": "cube", "material": "glass", "interior": "juice"}]);
    let scene = build(&v).unwrap();
    assert!(
        scene
            .warnings
            .iter()
            .any(|w| w.contains("media.juice") && w.contains("dielectric mesh")),
        "{:?}",
        scene.warnings
    );
    v["shapes"] = json!([{"type": "sphere", "material": "glass", "interior": "juice"}]);
    let scene = build(&v).unwrap();
    assert!(
        !scene.warnings.iter().any(|w| w.contains("media.juice")),
        "{:?}",
        scene.warnings
    );
}
