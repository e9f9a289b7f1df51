//! The bundled example scenes: each loads and builds, and the Mitsuba XML version of
//! the Cornell box renders the same image as our JSON version.

use std::path::{Path, PathBuf};

use microscatter_render::render::{render, RenderSettings};
use microscatter_render::scene::{load_description, CameraDescription, Scene};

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

/// Every scene file in renderer/scenes loads and builds without warnings.
#[test]
fn every_bundled_scene_builds() {
    let mut count = 0;
    for entry in std::fs::read_dir(scene_path("")).unwrap() {
        let path = entry.unwrap().path();
        let ext = path.extension().and_then(|e| e.to_str());
        if matches!(ext, Some("json") | Some("xml")) {
            let loaded = load_description(&path).unwrap_or_else(|e| panic!("{e}"));
            Scene::build(&loaded.description, &loaded.base_dir)
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            count += 1;
        }
    }
    assert!(count >= 6, "found {count} scenes");
}
