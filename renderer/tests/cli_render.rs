//! `microscatter render` as a user runs it, on a copy of the bundled Cornell box: the
//! images it writes and their headers, the command line overriding (never rewriting)
//! the scene, determinism, the time budget, overwrite protection and the errors.
//! Every render is 16 or 32 pixels wide at a few samples per pixel.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use exr::meta::attribute::{AttributeValue, Text};
use serde_json::Value;

use microscatter_render::film::{read_exr_layers, read_exr_rgb, RgbImage};
use microscatter_render::scene::{load_description, CameraDescription, Scene};

/// A directory removed when the test passes (kept for a look when it fails).
struct TempDir(PathBuf);

impl TempDir {
    fn new(name: &str) -> TempDir {
        let path = std::env::temp_dir().join(format!(
            "microscatter-cli-render-{}-{name}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&path);
        std::fs::create_dir_all(&path).unwrap();
        TempDir(path)
    }

    fn join(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }

    /// The names of the files in `sub` (sorted).
    fn files(&self, sub: &str) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(self.join(sub))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// Copy the bundled Cornell box (JSON, XML and meshes) into `dir/scene/`; returns the
/// JSON scene's path.
fn cornell(dir: &TempDir) -> PathBuf {
    let from = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let to = dir.join("scene");
    std::fs::create_dir_all(to.join("meshes")).unwrap();
    for name in ["cornell_box.json", "cornell_box.xml"] {
        std::fs::copy(from.join(name), to.join(name)).unwrap();
    }
    for entry in std::fs::read_dir(from.join("meshes")).unwrap() {
        let path = entry.unwrap().path();
        std::fs::copy(&path, to.join("meshes").join(path.file_name().unwrap())).unwrap();
    }
    to.join("cornell_box.json")
}

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_microscatter"))
        .args(args)
        .output()
        .expect("binary runs")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

/// `microscatter render SCENE ARGS --quiet`, which must succeed.
fn render_ok(scene: &Path, args: &[&str]) -> Output {
    let mut all = vec!["render".to_string(), s(scene), "--quiet".into()];
    all.extend(args.iter().map(|a| a.to_string()));
    let all: Vec<&str> = all.iter().map(String::as_str).collect();
    let out = run(&all);
    assert!(
        out.status.success(),
        "render {all:?} failed: {}",
        text(&out.stderr)
    );
    out
}

/// `microscatter ARGS`, which must fail; returns its standard error, after checking the
/// message names every one of `parts`.
fn fails(args: &[&str], parts: &[&str]) -> String {
    let out = run(args);
    assert!(!out.status.success(), "{args:?} succeeded");
    let err = text(&out.stderr);
    for p in parts {
        assert!(err.contains(p), "{args:?}: {err:?} does not name {p:?}");
    }
    err
}

/// The header attributes of the first layer (`spp`, `seed`, ...) and the software name.
fn header(path: &Path) -> (HashMap<String, AttributeValue>, String) {
    let meta = exr::meta::MetaData::read_from_file(path, false).unwrap();
    let h = &meta.headers[0];
    let attributes = h
        .own_attributes
        .other
        .iter()
        .map(|(k, v)| (k.to_string(), v.clone()))
        .collect();
    let software = h
        .own_attributes
        .software_name
        .as_ref()
        .map_or(String::new(), Text::to_string);
    (attributes, software)
}

fn header_spp(path: &Path) -> i32 {
    match header(path).0.get("spp") {
        Some(AttributeValue::I32(n)) => *n,
        other => panic!("spp: {other:?}"),
    }
}

fn header_text(path: &Path, key: &str) -> String {
    match header(path).0.get(key) {
        Some(AttributeValue::Text(t)) => t.to_string(),
        other => panic!("{key}: {other:?}"),
    }
}

fn image(path: &Path) -> RgbImage {
    read_exr_rgb(path).unwrap()
}

/// No temporary file of the atomic write is left beside the outputs.
fn assert_no_partial_files(dir: &TempDir, sub: &str) {
    let files = dir.files(sub);
    assert!(
        files.iter().all(|f| !f.contains(".partial")),
        "left behind: {files:?}"
    );
}

#[test]
fn renders_the_cornell_box_to_exr_and_png() {
    let dir = TempDir::new("exr-png");
    let scene = cornell(&dir);
    let (exr_path, png_path) = (dir.join("out/box.exr"), dir.join("out/box.png"));
    render_ok(
        &scene,
        &[
            "--out",
            &s(&exr_path),
            "--png",
            &s(&png_path),
            "--width",
            "16",
            "--spp",
            "2",
        ],
    );
    assert_eq!(dir.files("out"), ["box.exr", "box.png"]);
    assert_no_partial_files(&dir, "out");

    // EXR: R, G, B floats; spp, time, integrator and seed in the header.
    let meta = exr::meta::MetaData::read_from_file(&exr_path, false).unwrap();
    let channels: Vec<String> = meta.headers[0]
        .channels
        .list
        .iter()
        .map(|c| c.name.to_string())
        .collect();
    assert_eq!(channels, ["B", "G", "R"]);
    let (attributes, software) = header(&exr_path);
    assert!(software.starts_with("microscatter"), "{software}");
    assert_eq!(header_spp(&exr_path), 2);
    match attributes.get("renderTimeSeconds") {
        Some(AttributeValue::F64(t)) => assert!(*t > 0.0 && *t < 60.0, "{t}"),
        other => panic!("renderTimeSeconds: {other:?}"),
    }
    let integrator = header_text(&exr_path, "integrator");
    assert!(
        integrator.starts_with("path") && integrator.contains("max_depth 8"),
        "{integrator}"
    );
    assert_eq!(header_text(&exr_path, "seed"), "0");
    let img = image(&exr_path);
    assert_eq!((img.width, img.height), (16, 16));
    assert!(img
        .pixels
        .iter()
        .flatten()
        .all(|v| v.is_finite() && *v >= 0.0));
    assert!(img.pixels.iter().any(|p| p[0] > 0.0));

    // PNG: 16 x 16 8-bit RGB.
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(&png_path).unwrap(),
    ));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let frame = reader.next_frame(&mut buf).unwrap();
    assert_eq!((frame.width, frame.height), (16, 16));
    assert_eq!(frame.color_type, png::ColorType::Rgb);
    assert_eq!(frame.bit_depth, png::BitDepth::Eight);
    assert!(buf[..frame.buffer_size()].iter().any(|&b| b > 0));
}

#[test]
fn the_command_line_overrides_the_scene_and_never_rewrites_it() {
    let dir = TempDir::new("overrides");
    let scene = cornell(&dir);
    let before = std::fs::read(&scene).unwrap();
    let scene_files = dir.files("scene");
    let out = dir.join("out/o.exr");
    render_ok(
        &scene,
        &[
            "--out",
            &s(&out),
            "--width",
            "16",
            "--spp",
            "3",
            "--seed",
            "42",
            "--max-depth",
            "2",
        ],
    );
    assert_eq!(std::fs::read(&scene).unwrap(), before, "the scene changed");
    assert_eq!(dir.files("scene"), scene_files);
    assert_eq!(header_spp(&out), 3);
    assert_eq!(header_text(&out, "seed"), "42");
    let integrator = header_text(&out, "integrator");
    assert!(integrator.contains("max_depth 2"), "{integrator}");
    // --width alone keeps the scene's aspect (square).
    assert_eq!((image(&out).width, image(&out).height), (16, 16));
    render_ok(
        &scene,
        &[
            "--out",
            &s(&out),
            "--width",
            "16",
            "--height",
            "8",
            "--spp",
            "1",
        ],
    );
    assert_eq!((image(&out).width, image(&out).height), (16, 8));
}

#[test]
fn json_summary_reports_spp_time_and_throughput() {
    let dir = TempDir::new("json");
    let scene = cornell(&dir);
    let out = dir.join("out/j.exr");
    let output = render_ok(
        &scene,
        &[
            "--out",
            &s(&out),
            "--width",
            "16",
            "--spp",
            "2",
            "--threads",
            "1",
            "--json",
        ],
    );
    let v: Value = serde_json::from_slice(&output.stdout).expect("JSON on stdout");
    assert_eq!(v["spp"], 2, "{v}");
    assert_eq!(
        (v["width"].as_u64(), v["height"].as_u64()),
        (Some(16), Some(16))
    );
    assert_eq!(v["threads"], 1, "{v}");
    assert!(v["seconds"].as_f64().unwrap() > 0.0, "{v}");
    assert!(v["paths_per_second"].as_f64().unwrap() > 0.0, "{v}");
    // At least one camera ray per sample.
    assert!(v["rays"].as_u64().unwrap() >= 16 * 16 * 2, "{v}");
    assert_eq!(v["out"], s(&out));
}

#[test]
fn the_same_seed_gives_the_same_pixels_on_any_number_of_threads() {
    let dir = TempDir::new("determinism");
    let scene = cornell(&dir);
    let render = |name: &str, seed: &str, threads: &str| {
        let out = dir.join(&format!("out/{name}.exr"));
        render_ok(
            &scene,
            &[
                "--out",
                &s(&out),
                "--width",
                "16",
                "--spp",
                "4",
                "--seed",
                seed,
                "--threads",
                threads,
            ],
        );
        image(&out).pixels
    };
    let a = render("a", "5", "1");
    let b = render("b", "5", "2");
    let c = render("c", "6", "2");
    assert_eq!(a, b, "1 and 2 threads differ");
    assert_ne!(a, c, "seeds 5 and 6 give the same image");
}

#[test]
fn the_mitsuba_xml_scene_renders_the_same_pixels_as_the_json() {
    let dir = TempDir::new("xml");
    let json = cornell(&dir);
    let xml = json.with_extension("xml");
    let (a, b) = (dir.join("out/json.exr"), dir.join("out/xml.exr"));
    for (scene, out) in [(&json, &a), (&xml, &b)] {
        render_ok(scene, &["--out", &s(out), "--width", "16", "--spp", "2"]);
    }
    assert_eq!(image(&a).pixels, image(&b).pixels);
}

/// Passes of 1, 1, 2, 4, 8 and then 16 samples per pixel: a render stopped between
/// passes has one of these sample counts.
fn is_whole_passes(spp: i32) -> bool {
    [1, 2, 4, 8, 16].contains(&spp) || (spp > 16 && spp % 16 == 0)
}

#[test]
fn a_time_budget_stops_after_whole_passes() {
    let dir = TempDir::new("time");
    let scene = cornell(&dir);
    let out = dir.join("out/t.exr");
    let output = render_ok(
        &scene,
        &[
            "--out",
            &s(&out),
            "--width",
            "16",
            "--spp",
            "1000000",
            "--time",
            "0.001",
            "--json",
        ],
    );
    let spp = header_spp(&out);
    assert!((1..1_000_000).contains(&spp), "spp {spp}");
    assert!(is_whole_passes(spp), "spp {spp}");
    let v: Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(v["spp"], spp);
    // Without --spp, the budget alone decides.
    render_ok(
        &scene,
        &["--out", &s(&out), "--width", "16", "--time", "0.001"],
    );
    assert!(is_whole_passes(header_spp(&out)));
}

/// With `--max-depth 1` only emitters seen directly contribute: pixels that do not see
/// the ceiling light are exactly 0 and pixels that see only the light are its radiance.
#[test]
fn max_depth_one_shows_only_the_emitter() {
    let dir = TempDir::new("depth1");
    let scene_path = cornell(&dir);
    let out = dir.join("out/d.exr");
    let size = 32;
    render_ok(
        &scene_path,
        &[
            "--out",
            &s(&out),
            "--width",
            &size.to_string(),
            "--spp",
            "8",
            "--max-depth",
            "1",
        ],
    );
    let img = image(&out);

    // Where the light's corners (meshes/light.obj) land on the image.
    let loaded = load_description(&scene_path).unwrap();
    let mut desc = loaded.description;
    let CameraDescription::Perspective { width, height, .. } = &mut desc.camera;
    (*width, *height) = (size, size);
    let scene = Scene::build(&desc, &loaded.base_dir).unwrap();
    let corners: Vec<(f64, f64)> = [
        [343.0, 227.0],
        [343.0, 332.0],
        [213.0, 332.0],
        [213.0, 227.0],
    ]
    .iter()
    .map(|&[x, z]| scene.camera.project(glam::DVec3::new(x, 548.8, z)).unwrap())
    .collect();
    let (x_min, x_max, y_min, y_max) = corners.iter().fold(
        (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ),
        |(a, b, c, d), &(x, y)| (a.min(x), b.max(x), c.min(y), d.max(y)),
    );
    // Inside the convex quadrilateral: on the same side of every edge.
    let inside = |(px, py): (f64, f64)| {
        let sides: Vec<f64> = (0..4)
            .map(|i| {
                let (ax, ay) = corners[i];
                let (bx, by) = corners[(i + 1) % 4];
                (bx - ax) * (py - ay) - (by - ay) * (px - ax)
            })
            .collect();
        sides.iter().all(|&v| v > 0.0) || sides.iter().all(|&v| v < 0.0)
    };

    let radiance = [20.72f32, 10.85, 2.77];
    let (mut lit, mut dark) = (0, 0);
    for y in 0..img.height {
        for x in 0..img.width {
            let p = img.pixels[y * img.width + x];
            let (x0, y0) = (x as f64, y as f64);
            let (x1, y1) = (x0 + 1.0, y0 + 1.0);
            if x1 <= x_min || x0 >= x_max || y1 <= y_min || y0 >= y_max {
                assert_eq!(p, [0.0; 3], "pixel ({x}, {y}) off the light");
                dark += 1;
            } else if [(x0, y0), (x1, y0), (x0, y1), (x1, y1)]
                .into_iter()
                .all(inside)
            {
                for c in 0..3 {
                    assert!(
                        (p[c] / radiance[c] - 1.0).abs() < 1e-6,
                        "pixel ({x}, {y}) on the light: {p:?}"
                    );
                }
                lit += 1;
            } else {
                // On the edge: a fraction of the radiance, the same in every channel.
                let f = p[0] / radiance[0];
                assert!((0.0..=1.0 + 1e-6).contains(&f), "({x}, {y}): {p:?}");
                for c in 1..3 {
                    assert!((p[c] - f * radiance[c]).abs() < 1e-5 * radiance[c]);
                }
            }
        }
    }
    assert!(lit >= 2, "only {lit} pixels see nothing but the light");
    assert!(dark > size * size / 2, "{dark}");
}

#[test]
fn stderr_flag_writes_a_standard_error_layer() {
    let dir = TempDir::new("stderr");
    let scene = cornell(&dir);
    let (with, without) = (dir.join("out/with.exr"), dir.join("out/without.exr"));
    let args = ["--width", "16", "--spp", "4"];
    render_ok(
        &scene,
        &[&["--out", &s(&with), "--stderr"], &args[..]].concat(),
    );
    render_ok(&scene, &[&["--out", &s(&without)], &args[..]].concat());
    let layers = read_exr_layers(&with).unwrap();
    let names: Vec<&str> = layers.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["", "stderr"]);
    let se = &layers[1].1;
    assert_eq!((se.width, se.height), (16, 16));
    assert!(se
        .pixels
        .iter()
        .flatten()
        .all(|v| v.is_finite() && *v >= 0.0));
    assert!(se.pixels.iter().flatten().any(|v| *v > 0.0));
    assert_eq!(read_exr_layers(&without).unwrap().len(), 1);
    // Same seed: the mean layer does not depend on the flag.
    assert_eq!(layers[0].1.pixels, image(&without).pixels);
}

#[test]
fn only_images_microscatter_wrote_are_replaced_without_force() {
    let dir = TempDir::new("overwrite");
    let scene = cornell(&dir);
    std::fs::create_dir_all(dir.join("out")).unwrap();
    for name in ["o.exr", "o.png"] {
        let target = dir.join(&format!("out/{name}"));
        let flag = if name.ends_with("exr") {
            "--out"
        } else {
            "--png"
        };
        let call = |force: bool| {
            let (scene, target) = (s(&scene), s(&target));
            let mut a = vec![
                "render", &scene, flag, &target, "--width", "16", "--spp", "1", "--quiet",
            ];
            if force {
                a.push("--force");
            }
            run(&a)
        };

        // Someone else's file is kept.
        std::fs::write(&target, b"hello").unwrap();
        let refused = call(false);
        assert!(!refused.status.success());
        let err = text(&refused.stderr);
        assert!(
            err.contains(&s(&target)) && err.contains("--force"),
            "{err}"
        );
        assert_eq!(std::fs::read(&target).unwrap(), b"hello");
        // --force replaces it.
        let forced = call(true);
        assert!(forced.status.success(), "{}", text(&forced.stderr));
        assert_ne!(std::fs::read(&target).unwrap(), b"hello");
        // An image of ours is replaced without --force.
        let again = call(false);
        assert!(again.status.success(), "{}", text(&again.stderr));
    }
    assert_eq!(dir.files("out"), ["o.exr", "o.png"]);
    assert_eq!(header_spp(&dir.join("out/o.exr")), 1);
}

#[test]
fn errors_name_the_file_flag_or_value() {
    let dir = TempDir::new("errors");
    let scene = cornell(&dir);
    let out = s(&dir.join("out/e.exr"));
    let scene_s = s(&scene);

    let missing = s(&dir.join("scene/no_such_scene.json"));
    fails(
        &["render", &missing, "--out", &out],
        &["no_such_scene.json", "cannot read"],
    );

    let yaml = dir.join("scene/cornell_box.yaml");
    std::fs::copy(&scene, &yaml).unwrap();
    fails(
        &["render", &s(&yaml), "--out", &out],
        &[
            "cornell_box.yaml",
            "unknown scene file type",
            ".json",
            ".xml",
        ],
    );

    fails(
        &["render", &scene_s],
        &["nothing to write", "--out", "--png"],
    );
    fails(
        &[
            "render",
            &scene_s,
            "--out",
            &out,
            "--threads",
            "0",
            "--width",
            "16",
        ],
        &["--threads", "0"],
    );
    fails(
        &["render", &scene_s, "--out", &out, "--time", "-1"],
        &["--time", "-1", "positive"],
    );
    fails(
        &["render", &scene_s, "--out", &out, "--integrator", "foo"],
        &["--integrator", "foo", "path"],
    );

    // Malformed JSON: the file and the line (a missing comma on line 5).
    let malformed = dir.join("scene/malformed.json");
    std::fs::write(
        &malformed,
        "{\n  \"version\": 1,\n  \"camera\": {\"type\": \"perspective\", \"eye\": [0, 0, 5], \"look_at\": [0, 0, 0]},\n  \"shapes\": [\n    {\"type\": \"sphere\" \"radius\": 1}\n  ]\n}\n",
    )
    .unwrap();
    fails(
        &["render", &s(&malformed), "--out", &out],
        &["malformed.json:5:", "malformed JSON"],
    );

    // A value the scene builder rejects: the scene file, the object, field and value.
    let bad = dir.join("scene/bad.json");
    let text = std::fs::read_to_string(&scene).unwrap().replace(
        "\"reflectance\": [0.7384, 0.736, 0.7385]",
        "\"reflectance\": [1.7384, 0.736, 0.7385]",
    );
    std::fs::write(&bad, text).unwrap();
    fails(
        &["render", &s(&bad), "--out", &out],
        &["bad.json", "materials.white", "reflectance", "1.7384"],
    );

    // A depth override the scene builder rejects.
    fails(
        &["render", &scene_s, "--out", &out, "--max-depth", "0"],
        &["max_depth", "0"],
    );
    // Nothing was written by any of them.
    assert!(!dir.join("out").exists() || dir.files("out").is_empty());
}

/// `--sampler sobol` renders another image of the same scene (other noise), records the
/// sampler in the EXR header, and warns that `--stderr` over-states its error.
#[test]
fn sampler_flag_chooses_the_sampler_and_is_recorded() {
    let dir = TempDir::new("sampler");
    let scene = cornell(&dir);
    let (sobol, independent) = (dir.join("out/sobol.exr"), dir.join("out/independent.exr"));
    let args = ["--width", "16", "--spp", "4"];
    let out = render_ok(
        &scene,
        &[
            &["--out", &s(&sobol), "--sampler", "sobol", "--stderr"],
            &args[..],
        ]
        .concat(),
    );
    assert!(
        text(&out.stderr).contains("over-states"),
        "{}",
        text(&out.stderr)
    );
    let out = render_ok(&scene, &[&["--out", &s(&independent)], &args[..]].concat());
    assert!(!text(&out.stderr).contains("over-states"));
    assert_eq!(header_text(&sobol, "sampler"), "sobol");
    assert_eq!(header_text(&independent, "sampler"), "independent");
    assert_ne!(image(&sobol).pixels, image(&independent).pixels);
    let err = run(&[
        "render",
        &s(&scene),
        "--sampler",
        "halton",
        "--out",
        "x.exr",
    ]);
    assert!(!err.status.success());
    assert!(
        text(&err.stderr).contains("halton"),
        "{}",
        text(&err.stderr)
    );
}
