//! The bundled example scenes: each loads and builds, and the Mitsuba XML versions of
//! the Cornell boxes and of the translucent spheres render the same image as our JSON
//! versions.

use std::path::{Path, PathBuf};

use microscatter::bsdf::MerlBrdf;
use microscatter_render::render::{render, RenderSettings};
use microscatter_render::scene::{
    load_description, CameraDescription, MaterialDescription, MediumDescription, PhaseDescription,
    SamplerKind, Scene,
};

fn scene_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name)
}

/// Load, shrink to `size` pixels and build.
fn small(name: &str, size: u32) -> Scene {
    let loaded = load_description(&scene_path(name)).unwrap();
    assert!(loaded.warnings.is_empty(), "{name}: {:?}", loaded.warnings);
    let mut desc = loaded.description;
    let CameraDescription::Perspective { width, height, .. } = &mut desc.camera;
    (*width, *height) = (size, size);
    Scene::build(&desc, &loaded.base_dir).unwrap()
}

fn pixels(scene: &Scene, spp: u32) -> Vec<[f64; 3]> {
    let settings = RenderSettings {
        spp,
        seed: 11,
        sampler: SamplerKind::Independent,
        time_budget: None,
        progress: false,
    };
    render(scene, &settings).unwrap().film.pixels()
}

/// The XML import and the JSON file describe one scene: same description, so the same
/// image bit for bit (a much stronger check than agreement within noise; any difference
/// in camera, materials, light or depth would change the pixels).
#[test]
fn mitsuba_xml_cornell_box_renders_the_same_image_as_json() {
    for stem in [
        "cornell_box",
        "cornell_box_empty",
        "cornell_box_spheres",
        "cornell_box_fog_hg",
    ] {
        let json = load_description(&scene_path(&format!("{stem}.json"))).unwrap();
        let xml = load_description(&scene_path(&format!("{stem}.xml"))).unwrap();
        assert_eq!(json.description, xml.description, "{stem}");
        let a = pixels(&small(&format!("{stem}.json"), 32), 4);
        let b = pixels(&small(&format!("{stem}.xml"), 32), 4);
        assert_eq!(a, b, "{stem}");
        // And the image is not trivially black or saturated.
        let mean: f64 = a.iter().map(|p| p[0] + p[1] + p[2]).sum::<f64>() / (3 * a.len()) as f64;
        assert!(mean > 0.05 && mean < 5.0, "{stem}: mean {mean}");
    }
}

/// The Mitsuba twin of the dense translucent scene (`make_translucent_hg.py`): the XML
/// and the JSON give one description and the same image bit for bit, and that
/// description is `translucent.json` with its two milk tables reduced to homogeneous
/// media (the tables' RGB coefficients, one HG g each), the marble copied, and
/// everything else unchanged.
#[test]
fn mitsuba_xml_translucent_hg_renders_the_same_image_as_json() {
    let json = load_description(&scene_path("translucent_hg.json")).unwrap();
    let xml = load_description(&scene_path("translucent_hg.xml")).unwrap();
    assert!(xml.warnings.is_empty(), "{:?}", xml.warnings);
    assert_eq!(json.description, xml.description);

    // The same scene as translucent.json apart from the media.
    let original = load_description(&scene_path("translucent.json"))
        .unwrap()
        .description;
    let twin = &json.description;
    assert_eq!(twin.camera, original.camera);
    assert_eq!(twin.integrator, original.integrator);
    assert_eq!(twin.sampler, original.sampler);
    assert_eq!(twin.materials, original.materials);
    assert_eq!(twin.shapes, original.shapes);
    assert_eq!(twin.lights, original.lights);

    // A homogeneous medium of the twin: sigma_t (times `scale`), albedo, phase. Mitsuba
    // reads an <rgb> sigma_t as a reflectance and rejects channels above 1, so the
    // twin must keep them at most 1 and put the rest in `scale`.
    let homogeneous = |d: &MediumDescription| -> ([f64; 3], [f64; 3], PhaseDescription) {
        let MediumDescription::Homogeneous {
            sigma_t,
            albedo,
            scale,
            phase,
        } = d
        else {
            panic!("not homogeneous: {d:?}");
        };
        let st = sigma_t.rgb();
        assert!(st.iter().all(|&v| v <= 1.0), "sigma_t {st:?} > 1: {d:?}");
        (st.map(|v| v * scale), albedo.rgb(), phase.clone())
    };
    // Written with 6 significant digits, hence 1e-5 relative.
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-5 * b.abs();
    let (sigma_t, albedo, phase) = homogeneous(&twin.media["marble"]);
    let MediumDescription::Homogeneous {
        sigma_t: marble_sigma_t,
        albedo: marble_albedo,
        scale: 1.0,
        phase: PhaseDescription::Isotropic,
    } = &original.media["marble"]
    else {
        panic!("translucent.json: marble: {:?}", original.media["marble"]);
    };
    assert_eq!(phase, PhaseDescription::Isotropic);
    for c in 0..3 {
        assert!(
            close(sigma_t[c], marble_sigma_t.rgb()[c]),
            "marble sigma_t {sigma_t:?}"
        );
        assert!(
            close(albedo[c], marble_albedo.rgb()[c]),
            "marble albedo {albedo:?}"
        );
    }

    // Each milk is its table's RGB band coefficients (scene unit 1 mm) and the
    // sigma_s-weighted mean g.
    for (name, table) in [
        ("skim_milk", "milk_skim.json"),
        ("whole_milk", "milk_whole.json"),
    ] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../tables")
            .join(table);
        let table: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let channel = |key: &str| -> [f64; 3] {
            let v = &table["rgb"][key];
            [0, 1, 2].map(|c| {
                v[c].as_f64()
                    .unwrap_or_else(|| panic!("{}: rgb.{key}", path.display()))
            })
        };
        let (sigma_s, sigma_a, g) = (
            channel("sigma_s_per_mm"),
            channel("sigma_a_per_mm"),
            channel("g"),
        );
        let (sigma_t, albedo, phase) = homogeneous(&twin.media[name]);
        for c in 0..3 {
            let t = sigma_s[c] + sigma_a[c];
            assert!(
                close(sigma_t[c], t),
                "{name}: sigma_t[{c}] {} vs {t}",
                sigma_t[c]
            );
            let a = sigma_s[c] / t;
            assert!(
                close(albedo[c], a),
                "{name}: albedo[{c}] {} vs {a}",
                albedo[c]
            );
        }
        let mean_g = (0..3).map(|c| sigma_s[c] * g[c]).sum::<f64>() / sigma_s.iter().sum::<f64>();
        let PhaseDescription::Hg { g: twin_g } = phase else {
            panic!("{name}: phase {phase:?}");
        };
        assert!(close(twin_g, mean_g), "{name}: g {twin_g} vs {mean_g}");
    }

    let a = pixels(&small("translucent_hg.json", 32), 4);
    let b = pixels(&small("translucent_hg.xml", 32), 4);
    assert_eq!(a, b);
    let mean: f64 = a.iter().map(|p| p[0] + p[1] + p[2]).sum::<f64>() / (3 * a.len()) as f64;
    assert!(mean > 0.05 && mean < 5.0, "mean {mean}");
}

/// Every scene file in renderer/scenes loads and builds without warnings. MERL tables
/// under `tables/brdf/` are generated, not committed (tables/README.md): where one is
/// missing, the build must fail naming it, and the scene must build with a stand-in
/// table in its place.
#[test]
fn every_bundled_scene_builds() {
    let mut count = 0;
    let stand_in = std::env::temp_dir().join(format!(
        "microscatter-scenes-{}-stand-in.binary",
        std::process::id()
    ));
    for entry in std::fs::read_dir(scene_path("")).unwrap() {
        let path = entry.unwrap().path();
        let ext = path.extension().and_then(|e| e.to_str());
        if matches!(ext, Some("json") | Some("xml")) {
            let loaded = load_description(&path).unwrap_or_else(|e| panic!("{e}"));
            let mut desc = loaded.description;
            let missing: Vec<String> = desc
                .materials
                .iter()
                .filter_map(|(name, m)| match m {
                    MaterialDescription::Merl { path: table }
                        if !loaded.base_dir.join(table).exists() =>
                    {
                        assert!(
                            table.starts_with("../../tables/brdf"),
                            "{}: material {name} reads {}, which is missing and not a generated table",
                            path.display(),
                            table.display()
                        );
                        Some(name.clone())
                    }
                    _ => None,
                })
                .collect();
            if !missing.is_empty() {
                let e = Scene::build(&desc, &loaded.base_dir)
                    .unwrap_err()
                    .to_string();
                assert!(e.contains("tables/brdf/"), "{}: {e}", path.display());
                if !stand_in.exists() {
                    let table = MerlBrdf::from_fn(|_, _| [0.5 / std::f64::consts::PI; 3]);
                    std::fs::write(&stand_in, table.to_bytes()).unwrap();
                }
                for name in missing {
                    desc.materials.insert(
                        name,
                        MaterialDescription::Merl {
                            path: stand_in.clone(),
                        },
                    );
                }
            }
            Scene::build(&desc, &loaded.base_dir)
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            count += 1;
        }
    }
    let _ = std::fs::remove_file(&stand_in);
    assert!(count >= 6, "found {count} scenes");
}
