//! `microscatter advise` as a user runs it (the real binary), on the bundled scenes and
//! on a small inline scene whose media span the advisor's cases, and the mesh
//! thickness measurement it relies on (`microscatter_render::scene::thickness`).
//! Every run uses 8000 walks per channel (`AdvisorOptions::quick`'s count).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use glam::DVec3;
use microscatter_render::geometry::TriangleMesh;
use microscatter_render::scene::thickness::{mesh_thickness, sphere_thickness};
use microscatter_render::scene::{parse_json, Scene};
use serde_json::Value;

mod common;

const MEDIUM_KEYS: [&str; 12] = [
    "albedo_reduced",
    "color",
    "diffusion_models",
    "estimated_error",
    "medium",
    "model",
    "phase",
    "reason",
    "spectral_errors",
    "table",
    "thickness_mfp",
    "transport",
];
const MATERIAL_KEYS: [&str; 7] = [
    "color",
    "compensate",
    "estimated_error",
    "material",
    "phase",
    "reason",
    "transport",
];

fn scene_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name)
}

fn temp_file(name: &str, text: &str) -> PathBuf {
    let path =
        std::env::temp_dir().join(format!("microscatter-advise-{}-{name}", std::process::id()));
    std::fs::write(&path, text).unwrap();
    path
}

fn advise(scene: &Path, extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_microscatter"))
        .arg("advise")
        .arg(scene)
        .args(["--walks", "8000"])
        .args(extra)
        .output()
        .unwrap()
}

/// The `--json` rows by their `medium` or `material` name; asserts success and the
/// exact keys of every row.
fn advise_json(scene: &Path, tolerance: &str) -> Vec<Value> {
    let out = advise(scene, &["--tolerance", tolerance, "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rows: Vec<Value> = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "stdout is not a JSON array ({e}): {}",
            String::from_utf8_lossy(&out.stdout)
        )
    });
    for row in &rows {
        let mut keys: Vec<&str> = row
            .as_object()
            .unwrap()
            .keys()
            .map(|k| k.as_str())
            .collect();
        keys.sort_unstable();
        if row.get("medium").is_some() {
            assert_eq!(keys, MEDIUM_KEYS, "{row}");
        } else {
            assert_eq!(keys, MATERIAL_KEYS, "{row}");
        }
    }
    rows
}

fn row<'a>(rows: &'a [Value], key: &str, name: &str) -> &'a Value {
    rows.iter()
        .find(|r| r[key] == name)
        .unwrap_or_else(|| panic!("no {key} {name:?} in {rows:?}"))
}

fn failure(out: &Output) -> String {
    assert!(!out.status.success(), "expected a failure");
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(!stderr.contains("panicked"), "{stderr}");
    stderr
}

#[test]
fn dense_milk_spheres_get_diffusion() {
    // translucent_hg.json: spheres of 50 mm diameter, 39 to 197 reduced mean free
    // paths thick, reduced albedo > 0.99 (renderer/scenes/README.md), each walked as
    // the sphere itself. Both milks are measured within about 5 % (skim) and 3 %
    // (whole) of the object's light by their best model, the better dipole (4.7 % and
    // 2.9 % at 50000 walks; the renders measure -4.2 % and -3.1 %, renderer/README.md);
    // the walk's standard error at the 8000 walks here is ~0.3 % per channel. A
    // tolerance of 8 % admits both, with the better dipole.
    let rows = advise_json(&scene_path("translucent_hg.json"), "0.08");
    assert_eq!(rows.len(), 3);
    for name in ["skim_milk", "whole_milk"] {
        let r = row(&rows, "medium", name);
        assert_eq!(r["transport"], "diffusion", "{r}");
        assert_eq!(r["model"], "better_dipole", "{r}");
        assert!(r["estimated_error"].as_f64().unwrap() <= 0.08, "{r}");
        let mfp = r["thickness_mfp"].as_array().unwrap();
        assert!(mfp.iter().all(|t| t.as_f64().unwrap() > 30.0), "{r}");
        let reason = r["reason"].as_str().unwrap();
        assert!(reason.contains("50 scene units thick"), "{reason}");
        assert!(
            reason.contains("random walk in the sphere itself"),
            "{reason}"
        );
    }
    let marble = row(&rows, "medium", "marble");
    assert!(marble["transport"].is_string());
    // RGB media have no table to advise on.
    assert!(rows.iter().all(|r| r["table"].is_null()));
}

/// The signed error of each model on each sphere of translucent_hg.json: the mean bias
/// of its render against a 512-spp volpath reference (`benches/mitsuba/diffusion.py`,
/// 4096 spp; renderer/README.md, "How good the estimate is"), in per cent.
const RENDER_BIAS: [(&str, [(&str, f64); 3]); 3] = [
    (
        "skim_milk",
        [
            ("dipole", -11.1),
            ("better_dipole", -4.2),
            ("directional_dipole", 27.0),
        ],
    ),
    (
        "whole_milk",
        [
            ("dipole", -10.3),
            ("better_dipole", -3.1),
            ("directional_dipole", 25.0),
        ],
    ),
    (
        "marble",
        [
            ("dipole", -7.7),
            ("better_dipole", 1.0),
            ("directional_dipole", 25.0),
        ],
    ),
];

/// The same for the objects of translucent_thin.json (`benches/advisor_scenes.py`,
/// 2048 spp against a 512-spp volpath reference, over each object's pixels;
/// renderer/README.md), in per cent.
const RENDER_BIAS_THIN: [(&str, [(&str, f64); 3]); 3] = [
    (
        "skim_milk",
        [
            ("dipole", 15.5),
            ("better_dipole", 26.0),
            ("directional_dipole", 60.3),
        ],
    ),
    (
        "cloudy_syrup",
        [
            ("dipole", 33.8),
            ("better_dipole", -11.5),
            ("directional_dipole", 209.0),
        ],
    ),
    (
        "whole_milk",
        [
            ("dipole", -9.0),
            ("better_dipole", -1.9),
            ("directional_dipole", 26.5),
        ],
    ),
];

/// Every model's estimated error on every object of `scene` against `biases`: the
/// ratios (advisor / render), after asserting each is within a factor of 2 with the
/// same sign. The advisor's error is the channel-weighted RMS, its sign taken from the
/// channels' sum.
fn ratios_within_a_factor_of_2(scene: &str, biases: &[(&str, [(&str, f64); 3])]) -> Vec<f64> {
    let rows = advise_json(&scene_path(scene), "0.05");
    let mut ratios = Vec::new();
    for (medium, models) in biases {
        let r = row(&rows, "medium", medium);
        for (model, render) in models {
            let m = &r["diffusion_models"][model];
            let errors: Vec<f64> = m["channel_errors"]
                .as_array()
                .unwrap()
                .iter()
                .map(|e| e.as_f64().unwrap())
                .collect();
            let signed = 100.0 * m["error"].as_f64().unwrap() * errors.iter().sum::<f64>().signum();
            let ratio = signed / render;
            assert!(
                (0.5..=2.0).contains(&ratio),
                "{scene} {medium} {model}: advisor {signed:+.2} % against the render's {render:+.1} %"
            );
            ratios.push(ratio);
        }
    }
    ratios
}

#[test]
fn the_estimate_matches_the_measured_render_bias_within_a_factor_of_2() {
    // Issue 8: on the project's translucent scenes, every model's estimated error on
    // every object within a factor of 2 of what its render measured, with the same
    // sign. At this test's 8000 walks the ratios are 0.86-1.25 on the dense spheres
    // and 0.64-1.86 on the thin sheet, the dark syrup and the whole milk (at 50000
    // walks 0.87-1.12 and 0.63-1.79, renderer/README.md). The closest to a bound, the
    // dipole on the sheet (1.86: +28.8 % against +15.5 %), is limited by the sheet's
    // finite size and the floor under it, which the slab walk leaves out (README);
    // the walk's standard error is ~0.3 % per channel, a hundredth of that error.
    let hg = ratios_within_a_factor_of_2("translucent_hg.json", &RENDER_BIAS);
    let thin = ratios_within_a_factor_of_2("translucent_thin.json", &RENDER_BIAS_THIN);
    assert_eq!((hg.len(), thin.len()), (9, 9));
}

#[test]
fn thin_sheet_and_low_albedo_sphere_get_volumetric_the_dense_sphere_diffusion() {
    // translucent_thin.json (renderer/scenes/README.md) at 5 %. The errors quoted are
    // the advisor's at 50000 walks; at this test's 8000 (seeds 2024 and 7) they moved
    // by at most a tenth of themselves, and every bound below is further than that.
    // What the renders measure: renderer/README.md, "How good the estimate is".
    let rows = advise_json(&scene_path("translucent_thin.json"), "0.05");
    assert_eq!(rows.len(), 3);
    let errors = |r: &Value| -> Vec<(String, f64, Vec<f64>)> {
        let models = r["diffusion_models"].as_object().unwrap();
        assert_eq!(models.len(), 3, "{r}");
        models
            .iter()
            .map(|(k, m)| {
                let c = m["channel_errors"].as_array().unwrap();
                let c = c.iter().map(|e| e.as_f64().unwrap()).collect();
                (k.clone(), m["error"].as_f64().unwrap(), c)
            })
            .collect()
    };

    // Skim milk in a 3 mm box: 2.4 / 3.3 / 5.7 reduced mean free paths thick, walked
    // as a slab that thin. Such a slab loses a third of the light through its back
    // (36 % at 3 mfp, alpha' = 0.99), which the semi-infinite models keep: every model
    // is too bright in every channel (dipole +44 / +36 / +9 %, better dipole +55 /
    // +46 / +16 %, directional dipole +96 / +83 / +49 %), the best 31 % off.
    let sheet = row(&rows, "medium", "skim_milk");
    assert_eq!(sheet["transport"], "volumetric", "{sheet}");
    let mfp: Vec<f64> = sheet["thickness_mfp"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_f64().unwrap())
        .collect();
    assert!(mfp.iter().all(|&t| (2.0..6.0).contains(&t)), "{sheet}");
    let reason = sheet["reason"].as_str().unwrap();
    assert!(reason.contains("3 scene units thick"), "{reason}");
    assert!(
        reason.contains("a slab of the object's thickness"),
        "{reason}"
    );
    for (model, error, channels) in errors(sheet) {
        assert!(error > 0.2, "skim_milk {model}: {error}");
        assert!(channels.iter().all(|&e| e > 0.0), "skim_milk {model}");
    }

    // A cloudy syrup, reduced albedo 0.55 / 0.42 / 0.30 with HG g = 0.8, 36-67 reduced
    // mean free paths across: optically thick, but each path scatters only a few
    // times, forward, and the models are far off in the light that comes out of it
    // (better dipole -34 / -35 / -33 %, too dark: the low orders of forward scattering
    // return light diffusion does not; dipole +61 / +93 / +134 %; directional dipole
    // +330 / +576 / +1032 %). Its boundary's own reflection is most of its light, so
    // of the object's light that is -12 / -8 / -5 %, +22 %, +120-146 % (50000 walks):
    // every model is still beyond the 5 % tolerance. With g = 0 the same reduced
    // coefficients give the better dipole under 2 %: it is the anisotropy at low albedo,
    // not the albedo alone, that rules diffusion out.
    let syrup = row(&rows, "medium", "cloudy_syrup");
    assert_eq!(syrup["transport"], "volumetric", "{syrup}");
    for (c, want) in [0.55, 0.42, 0.30].into_iter().enumerate() {
        let a = syrup["albedo_reduced"][c].as_f64().unwrap();
        assert!((a - want).abs() < 1e-4, "{syrup}");
        assert!(
            syrup["thickness_mfp"][c].as_f64().unwrap() > 30.0,
            "{syrup}"
        );
    }
    for (model, error, _) in errors(syrup) {
        assert!(error > 0.07, "cloudy_syrup {model}: {error}");
    }

    // Whole milk, the sphere of translucent_hg.json (197-360 mfp across, alpha' >
    // 0.996): the better dipole within 3.1 %, as there.
    let milk = row(&rows, "medium", "whole_milk");
    assert_eq!(milk["transport"], "diffusion", "{milk}");
    assert_eq!(milk["model"], "better_dipole", "{milk}");
    assert!(milk["estimated_error"].as_f64().unwrap() < 0.045, "{milk}");
}

const INLINE: &str = r#"{
  "version": 1,
  "camera": {"type": "perspective", "eye": [0, 0, -10], "look_at": [0, 0, 0]},
  "materials": {
    "glass": {"type": "dielectric", "int_ior": 1.3, "ext_ior": 1.0},
    "none": {"type": "null"},
    "frosted": {"type": "rough_dielectric", "alpha": 0.3, "int_ior": 1.3, "ext_ior": 1.0},
    "gold": {"type": "rough_conductor", "metal": "gold", "alpha": 0.05},
    "rough_metal": {"type": "twosided", "material": {"type": "rough_conductor", "alpha": 1.0}}
  },
  "media": {
    "sheet": {"type": "homogeneous", "sigma_t": 5, "albedo": 0.99},
    "ink": {"type": "homogeneous", "sigma_t": 100, "albedo": 0.3},
    "haze": {"type": "homogeneous", "sigma_t": 100, "albedo": 0.999},
    "wax": {"type": "homogeneous", "sigma_t": 100, "albedo": 0.999},
    "air": {"type": "homogeneous", "sigma_t": 0.01, "albedo": 0.9}
  },
  "shapes": [
    {"type": "cube", "material": "glass", "interior": "sheet", "transform": [{"scale": [5, 5, 0.05]}]},
    {"type": "sphere", "center": [0, 3, 0], "radius": 1, "material": "glass", "interior": "ink"},
    {"type": "sphere", "center": [3, 0, 0], "radius": 1, "material": "none", "interior": "haze"},
    {"type": "sphere", "center": [-3, 0, 0], "radius": 1, "material": "frosted", "interior": "wax"},
    {"type": "sphere", "center": [0, -3, 0], "radius": 0.5, "material": "gold"},
    {"type": "sphere", "center": [0, -5, 0], "radius": 0.5, "material": "rough_metal", "exterior": "air"},
    {"type": "sphere", "center": [0, 5, 0], "radius": 0.5, "material": "glass", "interior": "ink"}
  ],
  "lights": [{"type": "constant", "radiance": 1}]
}"#;

#[test]
fn thin_slab_blocked_boundaries_and_rough_conductors() {
    let path = temp_file("inline.json", INLINE);
    let rows = advise_json(&path, "0.05");
    assert_eq!(rows.len(), 7, "{rows:?}");

    // A glass sheet 0.1 thick (the cube scaled by 0.05 in z) at sigma_t 5: 0.5 mean
    // free paths, most light goes through; every diffusion model is > 100 % off.
    let sheet = row(&rows, "medium", "sheet");
    assert_eq!(sheet["transport"], "volumetric", "{sheet}");
    assert!(sheet["model"].is_null());
    let mfp = sheet["thickness_mfp"][0].as_f64().unwrap();
    assert!((mfp - 0.5).abs() < 0.01, "{sheet}");
    assert!(sheet["reason"]
        .as_str()
        .unwrap()
        .contains("0.1 scene units thick"));

    // Reduced albedo 0.3 in two spheres, of diameters 2 and 1: the thinner sets the
    // slab, 100 mean free paths. The standard dipole is ~100 % off there
    // (src/advisor.rs tests), so if diffusion is advised it is not the standard dipole.
    let ink = row(&rows, "medium", "ink");
    assert!((ink["albedo_reduced"][1].as_f64().unwrap() - 0.3).abs() < 1e-9);
    assert!((ink["thickness_mfp"][1].as_f64().unwrap() - 100.0).abs() < 1e-9);
    let reason = ink["reason"].as_str().unwrap();
    assert!(
        reason
            .starts_with("inside shapes[1] (sphere), shapes[6] (sphere); the thinnest, shapes[6]"),
        "{reason}"
    );
    assert_ne!(ink["model"], "dipole", "{ink}");

    // Null and rough-dielectric boundaries: volumetric whatever the measurement, and
    // the reason says why.
    let haze = row(&rows, "medium", "haze");
    assert_eq!(haze["transport"], "volumetric");
    let reason = haze["reason"].as_str().unwrap();
    assert!(
        reason.contains("the boundary of shapes[2] (sphere)") && reason.contains("null"),
        "{reason}"
    );
    let wax = row(&rows, "medium", "wax");
    assert_eq!(wax["transport"], "volumetric");
    assert!(wax["reason"].as_str().unwrap().contains("rough dielectric"));

    // A medium outside every shape: semi-infinite (thickness null in JSON), blocked.
    let air = row(&rows, "medium", "air");
    assert_eq!(air["transport"], "volumetric");
    assert!(air["thickness_mfp"][0].is_null(), "{air}");
    assert!(air["reason"]
        .as_str()
        .unwrap()
        .contains("only the exterior of shapes[5]"));

    // GGX alpha 0.05 loses < 1 % (no compensation needed), alpha 1 about 40 %.
    let gold = row(&rows, "material", "gold");
    assert_eq!(gold["compensate"], false, "{gold}");
    assert!(gold["transport"].is_null() && gold["phase"].is_null() && gold["color"].is_null());
    assert!(gold["estimated_error"].as_f64().unwrap() < 0.01);
    let rough = row(&rows, "material", "rough_metal");
    assert_eq!(rough["compensate"], true, "{rough}");
    assert!(rough["reason"].as_str().unwrap().contains("compensate"));
    let _ = std::fs::remove_file(&path);
}

#[test]
fn table_output_and_table_media() {
    // cornell_box_fog.json: a table medium (tables/fog.json) in a null cube, so the
    // spectra and the HG-vs-table distance are measured; optically thin (0.1 reduced
    // mean free paths), so the walks are fast.
    let out = advise(
        &scene_path("cornell_box_fog.json"),
        &["--tolerance", "0.05", "--quiet"],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    for expected in [
        "medium / material",
        "media.fog",
        "volumetric",
        "HG's L1 distance from the table",
        "band-averaged coefficients change",
        "is null (no surface)",
        "5th percentile of 4096 inward chords",
        // What the table needs (src/medium/needs.rs): the fog's droplets reach x ~ 600.
        "the table's coefficients must be within",
        "Mie series of",
    ] {
        assert!(text.contains(expected), "{expected:?} missing in\n{text}");
    }
}

#[test]
fn bad_tolerances_name_the_tolerance() {
    let scene = scene_path("cornell_box_fog.json");
    for t in ["0", "-1", "NaN", "inf"] {
        let e = failure(&advise(&scene, &["--tolerance", t]));
        assert!(e.contains("tolerance is"), "{t}: {e}");
    }
    let e = failure(&advise(&scene, &["--tolerance", "0.05", "--walks", "0"]));
    assert!(e.contains("--walks"), "{e}");
}

#[test]
fn missing_and_malformed_scenes_name_the_file_and_field() {
    let missing = std::env::temp_dir().join("microscatter-advise-no-such-scene.json");
    let e = failure(&advise(&missing, &["--tolerance", "0.05"]));
    assert!(e.contains(&missing.display().to_string()), "{e}");
    let bad = temp_file(
        "bad.json",
        &INLINE.replace(r#""sigma_t": 5,"#, r#""sigma_t": -5,"#),
    );
    let e = failure(&advise(&bad, &["--tolerance", "0.05"]));
    assert!(
        e.contains("media.sheet") && e.contains("sigma_t") && e.contains("-5"),
        "{e}"
    );
    let _ = std::fs::remove_file(&bad);
}

/// The built mesh of a scene with one shape.
fn built_mesh(shape: &str) -> TriangleMesh {
    let json = format!(
        r#"{{"version": 1, "camera": {{"type": "perspective", "eye": [0, 0, -10], "look_at": [0, 0, 0]}},
            "materials": {{"m": {{"type": "null"}}}}, "shapes": [{shape}]}}"#
    );
    let desc = parse_json(&json).unwrap();
    let scene = Scene::build(&desc, Path::new(".")).unwrap();
    scene.geometry.meshes()[0].clone()
}

#[test]
fn mesh_thickness_of_boxes_and_spheres() {
    // A cube of edge 3, rotated: every inward normal meets the opposite face, so the
    // thickness is the edge to rounding.
    let cube = built_mesh(
        r#"{"type": "cube", "material": "m", "transform": [{"scale": [1.5, 1.5, 1.5]},
            {"rotate": {"axis": [1, 2, 3], "angle_deg": 37}}, {"translate": [4, 5, 6]}]}"#,
    );
    let t = mesh_thickness(&cube).unwrap();
    assert!((t.thickness - 3.0).abs() < 0.03, "{t:?}");
    assert_eq!(t.chords, t.probes);

    // A 4 x 2 x 0.2 box: its thin side, not the bounding box's.
    let slab =
        built_mesh(r#"{"type": "cube", "material": "m", "transform": [{"scale": [2, 1, 0.1]}]}"#);
    let t = mesh_thickness(&slab).unwrap();
    assert!((t.thickness - 0.2).abs() < 0.006, "{t:?}");

    // A tessellated sphere of radius 2: within 2 % of the diameter (faces' normals
    // pass near the centre), as an analytic sphere's thickness is its diameter.
    let ball = TriangleMesh::icosphere(3, DVec3::new(1.0, 0.0, 0.0), 2.0);
    let t = mesh_thickness(&ball).unwrap();
    assert!((t.thickness - 4.0).abs() < 0.08, "{t:?}");
    let sphere = microscatter_render::geometry::Sphere::new(DVec3::ZERO, 2.0).unwrap();
    assert_eq!(sphere_thickness(&sphere), 4.0);

    // Open or inside-out surfaces have no interior to measure.
    let open = built_mesh(r#"{"type": "rectangle", "material": "m"}"#);
    assert!(mesh_thickness(&open)
        .unwrap_err()
        .contains("not a closed surface"));
    let inverted = built_mesh(r#"{"type": "cube", "material": "m", "flip_normals": true}"#);
    assert!(mesh_thickness(&inverted)
        .unwrap_err()
        .contains("not a closed surface"));
}

fn exr_text(path: &Path, name: &str) -> Option<String> {
    let meta = exr::meta::MetaData::read_from_file(path, false).unwrap();
    match meta.headers[0]
        .own_attributes
        .other
        .get(&exr::meta::attribute::Text::from(name))
    {
        Some(exr::meta::attribute::AttributeValue::Text(t)) => Some(t.to_string()),
        _ => None,
    }
}

fn render_auto(scene: &Path, tolerance: &str, out: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_microscatter"))
        .arg("render")
        .arg(scene)
        .args(["--auto", "--tolerance", tolerance, "--walks", "8000"])
        .args([
            "--spp", "1", "--width", "24", "--height", "15", "--quiet", "--force",
        ])
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

/// Spectral advice is followed: a sphere of a table medium whose absorption swings by
/// a factor of 4 within every RGB band (`common::absorbing_table`) behind a null
/// boundary (so volumetric, with no transport error) changes its light by several per
/// cent in RGB, more than the tolerance of 2 %, so the advisor asks for spectral
/// colour; `render --auto` renders the medium spectrally with the passes it names
/// (recorded in `microscatterColor`), and without `--auto` the header says `rgb`.
#[test]
fn render_auto_renders_spectral_media_when_advised() {
    let (table, _, _) =
        common::absorbing_table("advise", |l| 0.25 + 0.375 * (1.0 + (l / 25.0).sin()));
    let scene = temp_file(
        "spectral.json",
        &format!(
            r#"{{
  "version": 1,
  "camera": {{"type": "perspective", "eye": [0, 0, -10], "look_at": [0, 0, 0], "fov_deg": 20}},
  "integrator": {{"type": "volpath", "max_depth": -1}},
  "materials": {{"none": {{"type": "null"}}}},
  "media": {{"absorber": {{"type": "table", "path": {path:?}, "scene_unit_mm": 1, "phase": "hg"}}}},
  "shapes": [{{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "none", "interior": "absorber"}}],
  "lights": [{{"type": "constant", "radiance": 1}}]
}}"#,
            path = table.display().to_string()
        ),
    );
    let out = std::env::temp_dir().join(format!(
        "microscatter-auto-spectral-{}.exr",
        std::process::id()
    ));
    let run = render_auto(&scene, "0.02", &out);
    assert!(run.status.success(), "{}", failure(&run));
    let auto = exr_text(&out, "microscatterAuto").unwrap();
    let color = exr_text(&out, "microscatterColor").unwrap();
    let passes: String = auto
        .split("spectral (")
        .nth(1)
        .map(|s| s.chars().take_while(|c| c.is_ascii_digit()).collect())
        .unwrap_or_else(|| panic!("the absorber is not spectral: {auto}"));
    assert!(
        color.starts_with(&format!("spectral media: {passes} wavelengths per channel")),
        "{color} / {auto}"
    );
    let plain = Command::new(env!("CARGO_BIN_EXE_microscatter"))
        .arg("render")
        .arg(&scene)
        .args([
            "--spp", "1", "--width", "8", "--height", "5", "--quiet", "--force", "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(plain.status.success(), "{}", failure(&plain));
    assert_eq!(exr_text(&out, "microscatterColor").unwrap(), "rgb");
    for f in [&out, &scene, &table] {
        let _ = std::fs::remove_file(f);
    }
}

/// `render --auto` applies the advice and records it: the dense spheres render with a
/// diffusion integrator when every medium is within the tolerance (10 %: the worst,
/// skim milk, is ~5 % off with the better dipole), and with volpath when one medium
/// needs volumetric transport (2 %); the EXR header's `microscatterAuto` says which
/// and why, and `integrator` agrees. `--auto` with `--integrator` is refused.
#[test]
fn render_auto_applies_and_records_the_advice() {
    let scene = scene_path("translucent_hg.json");
    let out = std::env::temp_dir().join(format!("microscatter-auto-{}.exr", std::process::id()));

    let run = render_auto(&scene, "0.1", &out);
    assert!(run.status.success(), "{}", failure(&run));
    let auto = exr_text(&out, "microscatterAuto").expect("microscatterAuto in the header");
    assert!(auto.starts_with("auto, tolerance 10.0 %:"), "{auto}");
    assert!(auto.contains("(diffusion for every medium)"), "{auto}");
    for medium in ["marble", "skim_milk", "whole_milk"] {
        assert!(
            auto.contains(&format!("media.{medium}: diffusion")),
            "{auto}"
        );
    }
    let integrator = exr_text(&out, "integrator").unwrap();
    assert!(integrator.contains("dipole"), "{integrator}");

    let run = render_auto(&scene, "0.02", &out);
    assert!(run.status.success(), "{}", failure(&run));
    let auto = exr_text(&out, "microscatterAuto").unwrap();
    assert!(auto.contains(": volpath ("), "{auto}");
    assert!(auto.contains("need volumetric transport"), "{auto}");
    assert!(exr_text(&out, "integrator").unwrap().starts_with("volpath"));
    let _ = std::fs::remove_file(&out);

    let both = Command::new(env!("CARGO_BIN_EXE_microscatter"))
        .arg("render")
        .arg(&scene)
        .args(["--auto", "--integrator", "path", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(!both.status.success());
    let err = String::from_utf8_lossy(&both.stderr);
    assert!(
        err.contains("--integrator") && err.contains("--auto"),
        "{err}"
    );
    assert!(!out.exists());
}
