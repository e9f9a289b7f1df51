//! The Mitsuba 3 XML import: exact conversion of a scene using every supported element,
//! Mitsuba's defaults, `$name` substitution, errors that name the element and its line,
//! warnings, and the round trip through our JSON format.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use microscatter_render::scene::mitsuba::{parse_mitsuba_xml, MitsubaImport};
use microscatter_render::scene::{
    load_description, parse_json, to_json, CameraDescription, ColorValue, ConductorIndex,
    DistributionName, EmitterDescription, IntegratorDescription, LightDescription, LightSampling,
    MaterialDescription, MediumDescription, PathSettings, PhaseDescription, SamplerDescription,
    SamplerKind, SceneDescription, SceneError, ShapeCommon, ShapeDescription, TransformStep,
};

const CORNELL: &str = include_str!("data/mitsuba/cornell.xml");

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/mitsuba")
        .join(name)
}

/// A scene with a camera (fov 45, box filter) and `body` after it.
fn scene_with(body: &str) -> String {
    format!(
        "<scene version=\"3.0.0\">\n\
         \x20   <sensor type=\"perspective\">\n\
         \x20       <float name=\"fov\" value=\"45\"/>\n\
         \x20       <film type=\"hdrfilm\"><rfilter type=\"box\"/></film>\n\
         \x20   </sensor>\n\
         {body}\n\
         </scene>\n"
    )
}

fn import(text: &str) -> MitsubaImport {
    parse_mitsuba_xml(text).unwrap_or_else(|e| panic!("import failed: {e}\n{text}"))
}

fn import_error(text: &str) -> SceneError {
    match parse_mitsuba_xml(text) {
        Ok(_) => panic!("import should fail:\n{text}"),
        Err(e) => e,
    }
}

/// 1-based line of the first line of `text` containing `needle`.
fn line_of(text: &str, needle: &str) -> usize {
    text.lines()
        .position(|l| l.contains(needle))
        .unwrap_or_else(|| panic!("`{needle}` not in the text"))
        + 1
}

/// The error is on the line holding `needle` and its message contains every one of
/// `words`.
fn assert_error(text: &str, needle: &str, words: &[&str]) {
    let e = import_error(text);
    assert_eq!(e.line, Some(line_of(text, needle)), "{e}");
    for word in words {
        assert!(e.message.contains(word), "`{word}` not in: {e}");
    }
}

fn material(scene: &SceneDescription, name: &str) -> MaterialDescription {
    scene
        .materials
        .get(name)
        .unwrap_or_else(|| panic!("no material `{name}` in {:?}", scene.materials.keys()))
        .clone()
}

fn camera(scene: &SceneDescription) -> (&[f64; 3], &[f64; 3], &[f64; 3], f64, &str) {
    let CameraDescription::Perspective {
        eye,
        look_at,
        up,
        fov_deg,
        fov_axis,
        ..
    } = &scene.camera;
    (eye, look_at, up, *fov_deg, fov_axis)
}

fn assert_close(a: &[f64; 3], b: [f64; 3], tolerance: f64) {
    for i in 0..3 {
        assert!((a[i] - b[i]).abs() <= tolerance, "{a:?} != {b:?}");
    }
}

fn common(material: &str) -> ShapeCommon {
    ShapeCommon {
        material: Some(material.into()),
        ..ShapeCommon::default()
    }
}

fn diffuse(reflectance: ColorValue) -> MaterialDescription {
    MaterialDescription::Diffuse { reflectance }
}

/// The description `cornell.xml` must give, written out field by field.
fn expected_cornell() -> SceneDescription {
    let grey = ColorValue::Grey;
    let rgb = ColorValue::Rgb;
    let materials: BTreeMap<String, MaterialDescription> = [
        (
            "white",
            MaterialDescription::Twosided {
                material: Box::new(diffuse(rgb([0.725, 0.71, 0.68]))),
            },
        ),
        (
            "red",
            MaterialDescription::Twosided {
                material: Box::new(diffuse(rgb([0.63, 0.065, 0.05]))),
            },
        ),
        ("red_inner", diffuse(rgb([0.63, 0.065, 0.05]))),
        ("grey", diffuse(grey(0.25))),
        (
            "water",
            MaterialDescription::Dielectric {
                int_ior: 1.3330,
                ext_ior: 1.0,
            },
        ),
        (
            "frosted",
            MaterialDescription::RoughDielectric {
                alpha: 0.2,
                distribution: DistributionName::Ggx,
                int_ior: 1.5046,
                ext_ior: 1.000277,
                compensate: false,
            },
        ),
        (
            "gold",
            MaterialDescription::Conductor {
                index: ConductorIndex {
                    metal: Some("gold".into()),
                    eta: None,
                    k: None,
                },
            },
        ),
        (
            "mirror",
            MaterialDescription::Conductor {
                index: ConductorIndex::default(),
            },
        ),
        (
            "brushed",
            MaterialDescription::RoughConductor {
                alpha: 0.3,
                distribution: DistributionName::Beckmann,
                index: ConductorIndex {
                    metal: None,
                    eta: Some(rgb([0.2, 0.9, 1.1])),
                    k: Some(grey(1.0)),
                },
                compensate: false,
            },
        ),
        ("boundary", MaterialDescription::Null),
        ("shape2_bsdf", diffuse(grey(0.5))),
        ("default_diffuse", diffuse(grey(0.5))),
        (
            "rough_copper",
            MaterialDescription::RoughConductor {
                alpha: 0.1,
                distribution: DistributionName::Beckmann,
                index: ConductorIndex {
                    metal: Some("copper".into()),
                    eta: None,
                    k: None,
                },
                compensate: false,
            },
        ),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    let media: BTreeMap<String, MediumDescription> = [
        (
            "fog",
            MediumDescription::Homogeneous {
                sigma_t: rgb([0.1, 0.2, 0.3]),
                albedo: grey(0.9),
                scale: 2.0,
                phase: PhaseDescription::Hg { g: 0.7 },
            },
        ),
        (
            "shape3_exterior",
            MediumDescription::Homogeneous {
                sigma_t: grey(0.5),
                albedo: grey(0.75),
                scale: 1.0,
                phase: PhaseDescription::Isotropic,
            },
        ),
        (
            "shape3_interior",
            MediumDescription::Homogeneous {
                sigma_t: grey(1.0),
                albedo: grey(0.75),
                scale: 1.0,
                phase: PhaseDescription::Isotropic,
            },
        ),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    let shapes = vec![
        ShapeDescription::Obj {
            path: "box.obj".into(),
            face_normals: true,
            common: ShapeCommon {
                transform: vec![
                    TransformStep::Scale([0.3; 3]),
                    TransformStep::Rotate {
                        axis: [0.0, 1.0, 0.0],
                        angle_deg: 30.0,
                    },
                    TransformStep::Translate([0.4, 0.0, 0.0]),
                    TransformStep::Matrix([
                        [1.0, 0.0, 0.0, 0.0],
                        [0.0, 1.0, 0.0, 0.3],
                        [0.0, 0.0, 1.0, 0.0],
                        [0.0, 0.0, 0.0, 1.0],
                    ]),
                ],
                ..common("white")
            },
        },
        ShapeDescription::Sphere {
            center: [-0.4, 0.5, 0.2],
            radius: 0.3,
            common: ShapeCommon {
                interior: Some("fog".into()),
                ..common("water")
            },
        },
        ShapeDescription::Rectangle {
            common: ShapeCommon {
                emitter: Some(EmitterDescription::Area {
                    radiance: rgb([17.0, 12.0, 4.0]),
                    two_sided: false,
                }),
                transform: vec![
                    TransformStep::Scale([0.25, 0.25, 1.0]),
                    TransformStep::Rotate {
                        axis: [1.0, 0.0, 0.0],
                        angle_deg: 90.0,
                    },
                    TransformStep::Translate([0.0, 1.99, 0.0]),
                ],
                ..common("shape2_bsdf")
            },
        },
        ShapeDescription::Cube {
            common: ShapeCommon {
                interior: Some("shape3_interior".into()),
                exterior: Some("shape3_exterior".into()),
                transform: vec![TransformStep::LookAt {
                    origin: [0.0; 3],
                    target: [0.0, 0.0, 1.0],
                    up: [0.0, 1.0, 0.0],
                }],
                flip_normals: true,
                ..common("boundary")
            },
        },
        ShapeDescription::Rectangle {
            common: ShapeCommon {
                transform: vec![TransformStep::Rotate {
                    axis: [1.0, 0.0, 0.0],
                    angle_deg: -90.0,
                }],
                ..common("default_diffuse")
            },
        },
        ShapeDescription::Sphere {
            center: [0.0; 3],
            radius: 1.0,
            common: common("rough_copper"),
        },
    ];
    SceneDescription {
        version: 1,
        camera: CameraDescription::Perspective {
            eye: [0.0, 1.0, 6.8],
            look_at: [0.0, 1.0, 0.0],
            up: [0.0, 1.0, 0.0],
            fov_deg: 39.3077,
            fov_axis: "smaller".into(),
            width: 64,
            height: 48,
            aperture_radius: 0.0,
            focus_distance: None,
            medium: None,
        },
        integrator: IntegratorDescription::Volpath(PathSettings {
            max_depth: 8,
            rr_depth: 3,
            hide_emitters: true,
            sampling: LightSampling::Mis,
            equiangular: false,
            refracted_nee: true,
        }),
        // `stratified` in the file: Mitsuba's stratified samplers become ours, `sobol`.
        sampler: SamplerDescription {
            kind: SamplerKind::Sobol,
            spp: 16,
            seed: 7,
        },
        materials,
        media,
        shapes,
        lights: vec![
            LightDescription::Constant {
                radiance: grey(0.1),
            },
            LightDescription::Point {
                position: [0.0, 3.0, 0.0],
                intensity: grey(10.0),
            },
            LightDescription::Point {
                position: [1.0, 2.0, 3.0],
                intensity: grey(1.0),
            },
            LightDescription::Directional {
                direction: [0.0, -1.0, 0.0],
                irradiance: grey(2.0),
            },
        ],
    }
}

#[test]
fn cornell_box_converts_to_the_exact_description() {
    let import = import(CORNELL);
    assert!(import.warnings.is_empty(), "{:?}", import.warnings);
    let expected = expected_cornell();
    let scene = &import.scene;
    // Field by field first, so that a failure says where.
    assert_eq!(scene.camera, expected.camera);
    assert_eq!(scene.integrator, expected.integrator);
    assert_eq!(scene.sampler, expected.sampler);
    assert_eq!(
        scene.materials.keys().collect::<Vec<_>>(),
        expected.materials.keys().collect::<Vec<_>>()
    );
    for (name, m) in &expected.materials {
        assert_eq!(&scene.materials[name], m, "material `{name}`");
    }
    assert_eq!(scene.media, expected.media);
    assert_eq!(scene.shapes.len(), expected.shapes.len());
    for (i, (got, want)) in scene.shapes.iter().zip(&expected.shapes).enumerate() {
        assert_eq!(got, want, "shape {i}");
    }
    assert_eq!(scene.lights, expected.lights);
    assert_eq!(*scene, expected);
}

#[test]
fn the_import_round_trips_through_json() {
    let scene = import(CORNELL).scene;
    let text = to_json(&scene);
    let again = parse_json(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
    assert_eq!(again, scene);
}

#[test]
fn a_file_is_loaded_by_extension_and_errors_name_it() {
    let loaded = load_description(&data("cornell.xml")).unwrap();
    assert_eq!(loaded.description, expected_cornell());
    assert_eq!(loaded.base_dir, data(""));
    assert!(loaded.warnings.is_empty());
    // The mesh path is kept as written: relative to the XML file, as ours are.
    assert!(loaded.base_dir.join("box.obj").is_file());

    let path = data("unknown_property.xml");
    let e = load_description(&path).unwrap_err();
    assert_eq!(e.file.as_deref(), Some(path.as_path()));
    assert_eq!(e.line, Some(7));
    let text = e.to_string();
    assert!(
        text.starts_with(&format!("{}:7: ", path.display())),
        "{text}"
    );
    assert!(text.contains("roughness"), "{text}");
}

#[test]
fn mitsuba_defaults_are_written_explicitly() {
    let import = import(
        "<scene version=\"2.1.0\">\n\
         <sensor type=\"perspective\"><float name=\"fov\" value=\"30\"/></sensor>\n\
         <shape type=\"sphere\"/>\n\
         </scene>",
    );
    let scene = &import.scene;
    // No integrator element: Mitsuba's path tracer with its defaults.
    assert_eq!(
        scene.integrator,
        IntegratorDescription::Path(PathSettings {
            max_depth: -1,
            rr_depth: 5,
            hide_emitters: false,
            sampling: LightSampling::Mis,
            equiangular: false,
            refracted_nee: true,
        })
    );
    // No sampler: Mitsuba's independent sampler, 4 samples.
    assert_eq!(
        scene.sampler,
        SamplerDescription {
            kind: SamplerKind::Independent,
            spp: 4,
            seed: 0
        }
    );
    let CameraDescription::Perspective {
        eye,
        look_at,
        up,
        fov_deg,
        fov_axis,
        width,
        height,
        ..
    } = &scene.camera;
    // No to_world: the camera at the origin looking down +z.
    assert_eq!(
        (*eye, *look_at, *up),
        ([0.0; 3], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0])
    );
    assert_eq!(*fov_deg, 30.0);
    assert_eq!(fov_axis, "x", "Mitsuba's fov_axis default, not ours (y)");
    // No film: Mitsuba's 768 x 576, with a warning about its gaussian filter.
    assert_eq!((*width, *height), (768, 576));
    assert_eq!(import.warnings.len(), 1, "{:?}", import.warnings);
    assert!(import.warnings[0].contains("gaussian"));
    assert!(
        import.warnings[0].starts_with("line 2:"),
        "{:?}",
        import.warnings
    );
    // No bsdf: Mitsuba's diffuse 0.5.
    assert_eq!(
        scene.shapes,
        vec![ShapeDescription::Sphere {
            center: [0.0; 3],
            radius: 1.0,
            common: common("default_diffuse"),
        }]
    );
    assert_eq!(
        material(scene, "default_diffuse"),
        diffuse(ColorValue::Grey(0.5))
    );
}

#[test]
fn plugin_defaults_are_mitsubas() {
    let scene = import(&scene_with(
        r#"
    <bsdf type="diffuse" id="d"/>
    <bsdf type="dielectric" id="glass"/>
    <bsdf type="roughdielectric" id="rough_glass"/>
    <bsdf type="roughconductor" id="rough_mirror"/>
    <medium type="homogeneous" id="smoke"><phase type="hg"/></medium>
    <emitter type="constant"/>
    <emitter type="point"/>
    <emitter type="directional"/>
    <shape type="rectangle"><emitter type="area"/></shape>"#,
    ))
    .scene;
    assert_eq!(material(&scene, "d"), diffuse(ColorValue::Grey(0.5)));
    assert_eq!(
        material(&scene, "glass"),
        MaterialDescription::Dielectric {
            int_ior: 1.5046,
            ext_ior: 1.000277
        }
    );
    assert_eq!(
        material(&scene, "rough_glass"),
        MaterialDescription::RoughDielectric {
            alpha: 0.1,
            distribution: DistributionName::Beckmann,
            int_ior: 1.5046,
            ext_ior: 1.000277,
            compensate: false,
        }
    );
    assert_eq!(
        material(&scene, "rough_mirror"),
        MaterialDescription::RoughConductor {
            alpha: 0.1,
            distribution: DistributionName::Beckmann,
            index: ConductorIndex::default(),
            compensate: false,
        }
    );
    assert_eq!(
        scene.media["smoke"],
        MediumDescription::Homogeneous {
            sigma_t: ColorValue::Grey(1.0),
            albedo: ColorValue::Grey(0.75),
            scale: 1.0,
            phase: PhaseDescription::Hg { g: 0.8 },
        }
    );
    let one = ColorValue::Grey(1.0);
    assert_eq!(
        scene.lights,
        vec![
            LightDescription::Constant { radiance: one },
            LightDescription::Point {
                position: [0.0; 3],
                intensity: one
            },
            LightDescription::Directional {
                direction: [0.0, 0.0, 1.0],
                irradiance: one
            },
        ]
    );
    assert_eq!(
        scene.shapes[0].common().emitter,
        Some(EmitterDescription::Area {
            radiance: one,
            two_sided: false
        })
    );
}

#[test]
fn named_indices_of_refraction_are_mitsubas_table() {
    // (name as written, value): Mitsuba's table; names are case-insensitive.
    let cases = [
        ("vacuum", 1.0),
        ("helium", 1.00004),
        ("hydrogen", 1.00013),
        ("air", 1.000277),
        ("carbon dioxide", 1.00045),
        ("water", 1.3330),
        ("acetone", 1.36),
        ("ethanol", 1.361),
        ("carbon tetrachloride", 1.461),
        ("glycerol", 1.4729),
        ("benzene", 1.501),
        ("silicone oil", 1.52045),
        ("bromine", 1.661),
        ("water ice", 1.31),
        ("fused quartz", 1.458),
        ("pyrex", 1.470),
        ("acrylic glass", 1.49),
        ("polypropylene", 1.49),
        ("BK7", 1.5046),
        ("sodium chloride", 1.544),
        ("amber", 1.55),
        ("PET", 1.575),
        ("diamond", 2.419),
    ];
    for (name, value) in cases {
        let ext = if name == "vacuum" { "air" } else { "vacuum" };
        let scene = import(&scene_with(&format!(
            "<bsdf type=\"dielectric\" id=\"g\">\
             <string name=\"int_ior\" value=\"{name}\"/>\
             <string name=\"ext_ior\" value=\"{ext}\"/></bsdf>"
        )))
        .scene;
        let MaterialDescription::Dielectric { int_ior, ext_ior } = material(&scene, "g") else {
            panic!("not a dielectric")
        };
        assert_eq!(int_ior, value, "{name}");
        assert_eq!(ext_ior, if ext == "air" { 1.000277 } else { 1.0 });
    }
    // Also on the rough dielectric, and a number is a number.
    let scene = import(&scene_with(
        "<bsdf type=\"roughdielectric\" id=\"g\">\
         <string name=\"int_ior\" value=\"diamond\"/>\
         <float name=\"ext_ior\" value=\"1.33\"/></bsdf>",
    ))
    .scene;
    assert!(matches!(
        material(&scene, "g"),
        MaterialDescription::RoughDielectric { int_ior, ext_ior, .. }
            if int_ior == 2.419 && ext_ior == 1.33
    ));
    // An unknown name lists the known ones.
    let text = scene_with(
        "<bsdf type=\"dielectric\" id=\"g\">\n\
         <string name=\"int_ior\" value=\"unobtainium\"/>\n</bsdf>",
    );
    assert_error(&text, "unobtainium", &["unobtainium", "bk7", "diamond"]);
    // Equal indices are no interface (Mitsuba rejects them too).
    let text = scene_with(
        "<bsdf type=\"dielectric\" id=\"g\">\n\
         <float name=\"int_ior\" value=\"1.000277\"/>\n</bsdf>",
    );
    assert_error(&text, "int_ior", &["differ"]);
}

#[test]
fn conductor_indices_follow_mitsuba() {
    let scene = import(&scene_with(
        r#"
    <bsdf type="conductor" id="au"><string name="material" value="Au"/></bsdf>
    <bsdf type="conductor" id="ag"><string name="material" value="Ag"/></bsdf>
    <bsdf type="conductor" id="cu"><string name="material" value="Cu"/></bsdf>
    <bsdf type="conductor" id="al"><string name="material" value="Al"/></bsdf>
    <bsdf type="conductor" id="none"><string name="material" value="none"/></bsdf>
    <bsdf type="conductor" id="eta_only"><rgb name="eta" value="0.2, 0.9, 1.1"/></bsdf>
    <bsdf type="conductor" id="eta_k">
        <float name="eta" value="1.5"/><rgb name="k" value="3, 2, 1"/>
    </bsdf>
    <bsdf type="conductor" id="k_only"><rgb name="k" value="3"/></bsdf>"#,
    ))
    .scene;
    let index = |name: &str| match material(&scene, name) {
        MaterialDescription::Conductor { index } => index,
        m => panic!("{name}: {m:?}"),
    };
    let metal = |m: &str| ConductorIndex {
        metal: Some(m.into()),
        eta: None,
        k: None,
    };
    assert_eq!(index("au"), metal("gold"));
    assert_eq!(index("ag"), metal("silver"));
    assert_eq!(index("cu"), metal("copper"));
    assert_eq!(index("al"), metal("aluminium"));
    assert_eq!(index("none"), ConductorIndex::default());
    // Mitsuba's k defaults to 1 when eta is given.
    assert_eq!(
        index("eta_only"),
        ConductorIndex {
            metal: None,
            eta: Some(ColorValue::Rgb([0.2, 0.9, 1.1])),
            k: Some(ColorValue::Grey(1.0)),
        }
    );
    assert_eq!(
        index("eta_k"),
        ConductorIndex {
            metal: None,
            eta: Some(ColorValue::Grey(1.5)),
            k: Some(ColorValue::Rgb([3.0, 2.0, 1.0])),
        }
    );
    // k alone keeps Mitsuba's eta = 0: a perfect mirror whatever k is.
    assert_eq!(index("k_only"), ConductorIndex::default());

    let text = scene_with(
        "<bsdf type=\"conductor\" id=\"c\">\n\
         <string name=\"material\" value=\"W\"/>\n</bsdf>",
    );
    assert_error(&text, "value=\"W\"", &["\"W\"", "none, Au, Ag, Cu, Al"]);
    let text = scene_with(
        "<bsdf type=\"roughconductor\" id=\"c\">\n\
         <string name=\"material\" value=\"Au\"/>\n\
         <rgb name=\"eta\" value=\"1\"/>\n</bsdf>",
    );
    assert_error(&text, "\"material\"", &["either `material` or `eta`/`k`"]);
}

#[test]
fn default_bsdfs_and_generated_names() {
    // Two shapes without a bsdf share one default material; an id that takes the
    // generated names pushes them to a suffix; anonymous nested bsdfs and media are
    // named after their shape's index.
    let scene = import(&scene_with(
        r#"
    <bsdf type="conductor" id="default_diffuse"/>
    <medium type="homogeneous" id="shape1_interior"/>
    <shape type="sphere"/>
    <shape type="cube">
        <bsdf type="diffuse"><float name="reflectance" value="0.8"/></bsdf>
        <medium type="homogeneous" name="interior"/>
    </shape>
    <shape type="rectangle"/>"#,
    ))
    .scene;
    let names: Vec<_> = scene
        .shapes
        .iter()
        .map(|s| s.common().material.clone().unwrap())
        .collect();
    assert_eq!(
        names,
        ["default_diffuse_2", "shape1_bsdf", "default_diffuse_2"]
    );
    assert_eq!(
        material(&scene, "default_diffuse_2"),
        diffuse(ColorValue::Grey(0.5))
    );
    assert_eq!(
        material(&scene, "shape1_bsdf"),
        diffuse(ColorValue::Grey(0.8))
    );
    assert!(matches!(
        material(&scene, "default_diffuse"),
        MaterialDescription::Conductor { .. }
    ));
    assert_eq!(
        scene.shapes[1].common().interior.as_deref(),
        Some("shape1_interior_2")
    );
    assert_eq!(
        scene.media.keys().collect::<Vec<_>>(),
        ["shape1_interior", "shape1_interior_2"]
    );
}

#[test]
fn references_may_point_forwards_and_backwards() {
    let scene = import(&scene_with(
        r#"
    <bsdf type="diffuse" id="early"/>
    <shape type="sphere"><ref id="early"/></shape>
    <shape type="sphere"><ref id="late"/><ref name="exterior" id="air"/></shape>
    <bsdf type="twosided" id="late"><ref id="early"/></bsdf>
    <medium type="homogeneous" id="air"><float name="sigma_t" value="0.01"/></medium>"#,
    ))
    .scene;
    assert_eq!(scene.shapes[0].common().material.as_deref(), Some("early"));
    assert_eq!(scene.shapes[1].common().material.as_deref(), Some("late"));
    assert_eq!(scene.shapes[1].common().exterior.as_deref(), Some("air"));
    assert_eq!(
        material(&scene, "late"),
        MaterialDescription::Twosided {
            material: Box::new(diffuse(ColorValue::Grey(0.5)))
        }
    );
    assert_eq!(scene.materials.len(), 2);
    assert_eq!(scene.media.len(), 1);

    // A bsdf inside itself, a medium ref without a side, a ref to a shape.
    let text = scene_with("<bsdf type=\"twosided\" id=\"loop\">\n<ref id=\"loop\"/>\n</bsdf>");
    assert_error(&text, "<ref id=\"loop\"/>", &["loop", "itself"]);
    let text = scene_with(
        "<medium type=\"homogeneous\" id=\"m\"/>\n<shape type=\"cube\">\n<ref id=\"m\"/>\n</shape>",
    );
    assert_error(&text, "<ref id=\"m\"/>", &["interior", "exterior"]);
    let text = scene_with(
        "<shape type=\"cube\" id=\"box\"/>\n<shape type=\"cube\">\n<ref id=\"box\"/>\n</shape>",
    );
    assert_error(&text, "<ref id=\"box\"/>", &["box", "<shape"]);
    let text =
        scene_with("<bsdf type=\"null\" id=\"x\"/>\n<medium type=\"homogeneous\" id=\"x\"/>");
    assert_error(&text, "<medium", &["id `x`", "already used"]);
}

#[test]
fn defaults_are_substituted_as_mitsuba_does() {
    let text = r#"<scene version="3.0.0">
    <default name="spp" value="32"/>
    <default name="spp_hi" value="1024"/>
    <default name="r" value="0.5"/>
    <default name="spp" value="8"/>
    <sensor type="perspective">
        <float name="fov" value="4$r"/>
        <sampler type="independent">
            <integer name="sample_count" value="$spp_hi"/>
            <integer name="seed" value="$spp"/>
        </sampler>
        <film type="hdrfilm"><rfilter type="box"/></film>
    </sensor>
    <shape type="sphere"><float name="radius" value="$r"/></shape>
</scene>"#;
    let import = import(text);
    // The longest name that matches: `$spp_hi` is not `$spp` followed by `_hi`.
    assert_eq!(
        import.scene.sampler,
        SamplerDescription {
            kind: SamplerKind::Independent,
            spp: 1024,
            seed: 32
        }
    );
    assert_eq!(camera(&import.scene).3, 40.5);
    assert!(matches!(
        import.scene.shapes[0],
        ShapeDescription::Sphere { radius, .. } if radius == 0.5
    ));
    // The first default of a name wins (Mitsuba keeps it for the command line to
    // override); the second one is reported.
    assert_eq!(import.warnings.len(), 1, "{:?}", import.warnings);
    assert!(
        import.warnings[0].starts_with("line 5:"),
        "{:?}",
        import.warnings
    );

    // An undefined name, and a name used before its default.
    let text =
        scene_with("<shape type=\"sphere\">\n<float name=\"radius\" value=\"$size\"/>\n</shape>");
    assert_error(
        &text,
        "$size",
        &["`$size` is not defined", "<float name=\"radius\">"],
    );
    let text = scene_with("<shape type=\"sphere\">\n<float name=\"radius\" value=\"$late\"/>\n</shape>\n<default name=\"late\" value=\"1\"/>");
    assert_error(&text, "$late", &["`$late` is not defined"]);
}

#[test]
fn errors_name_the_element_and_its_line() {
    // An unknown element at the top level and inside a plugin.
    let text = scene_with("    <include filename=\"other.xml\"/>");
    assert_error(&text, "<include", &["<include>", "top level"]);
    let text = scene_with("<shape type=\"sphere\">\n    <sphere_thing/>\n</shape>");
    assert_error(
        &text,
        "<sphere_thing",
        &["<sphere_thing>", "<shape type=\"sphere\">"],
    );

    // An unknown property on a known plugin, and a known property of the wrong type.
    let text = scene_with(
        "<bsdf type=\"diffuse\" id=\"matte\">\n\
         \x20   <float name=\"roughness\" value=\"0.2\"/>\n</bsdf>",
    );
    assert_error(
        &text,
        "roughness",
        &[
            "roughness",
            "<bsdf type=\"diffuse\" id=\"matte\">",
            "reflectance",
        ],
    );
    let text = scene_with(
        "<integrator type=\"path\">\n<float name=\"max_depth\" value=\"4\"/>\n</integrator>",
    );
    assert_error(&text, "max_depth", &["max_depth", "<integer>"]);
    let text = scene_with(
        "<shape type=\"sphere\">\n<boolean name=\"flip_normals\" value=\"yes\"/>\n</shape>",
    );
    assert_error(&text, "flip_normals", &["yes", "true"]);

    // Unsupported plugin types.
    let text = scene_with(
        "<shape type=\"ply\">\n<string name=\"filename\" value=\"bunny.ply\"/>\n</shape>",
    );
    assert_error(
        &text,
        "type=\"ply\"",
        &["`ply`", "obj, sphere, rectangle, cube"],
    );
    let text = scene_with("<bsdf type=\"plastic\" id=\"p\"/>");
    assert_error(&text, "plastic", &["`plastic`", "diffuse"]);
    let text = scene_with("<emitter type=\"envmap\"/>");
    assert_error(&text, "envmap", &["`envmap`", "constant"]);

    // A reference to an id nothing has.
    let text = scene_with("<shape type=\"cube\">\n    <ref id=\"nowhere\"/>\n</shape>");
    assert_error(&text, "nowhere", &["`nowhere`", "<ref id=\"nowhere\">"]);

    // A malformed number, an infinite one, and NaN in a matrix.
    let text =
        scene_with("<shape type=\"sphere\">\n<float name=\"radius\" value=\"1.5x\"/>\n</shape>");
    assert_error(&text, "1.5x", &["1.5x", "<float name=\"radius\">"]);
    let text = scene_with(
        "<shape type=\"sphere\">\n<point name=\"center\" x=\"0\" y=\"inf\" z=\"0\"/>\n</shape>",
    );
    assert_error(&text, "inf", &["inf", "not a finite number"]);
    let text = scene_with(
        "<shape type=\"cube\">\n<transform name=\"to_world\">\n\
         <matrix value=\"1 0 0 NaN  0 1 0 0  0 0 1 0  0 0 0 1\"/>\n</transform>\n</shape>",
    );
    assert_error(&text, "<matrix", &["<matrix>", "NaN"]);
    let text = scene_with(
        "<shape type=\"cube\">\n<transform name=\"to_world\">\n\
         <matrix value=\"1 0 0 0  0 1 0 0  0 0 1 0  0 0 0.5 1\"/>\n</transform>\n</shape>",
    );
    assert_error(&text, "<matrix", &["<matrix>", "last row"]);

    // Anisotropic roughness.
    let text = scene_with(
        "<bsdf type=\"roughconductor\" id=\"brushed\">\n\
         <float name=\"alpha_u\" value=\"0.1\"/>\n\
         <float name=\"alpha_v\" value=\"0.3\"/>\n</bsdf>",
    );
    assert_error(&text, "alpha_v", &["anisotropic", "0.1", "0.3"]);

    // An unknown attribute, a filter we do not have, a sensor we do not have.
    let text = scene_with("<shape type=\"sphere\" colour=\"red\"/>");
    assert_error(&text, "colour", &["colour"]);
    let text =
        "<scene version=\"3.0.0\">\n<sensor type=\"perspective\">\n<film type=\"hdrfilm\">\n\
                <rfilter type=\"gaussian\"/>\n</film>\n</sensor>\n</scene>";
    assert_error(text, "gaussian", &["`gaussian`", "box"]);
    let text = "<scene version=\"3.0.0\">\n<sensor type=\"thinlens\"/>\n</scene>";
    assert_error(text, "thinlens", &["`thinlens`", "perspective"]);
    let text = scene_with("<shape type=\"cube\">\n<emitter type=\"area\">\n<boolean name=\"crop\" value=\"true\"/></emitter></shape>");
    assert_error(&text, "crop", &["crop", "radiance"]);

    // A spectrum that is not one uniform value.
    let text = scene_with(
        "<bsdf type=\"diffuse\" id=\"d\">\n\
         <spectrum name=\"reflectance\" value=\"400:0.1, 700:0.9\"/>\n</bsdf>",
    );
    assert_error(&text, "400:0.1", &["uniform"]);

    // The file itself: malformed XML, an old version, no sensor.
    let e = import_error("<scene version=\"3.0.0\">\n<shape type=\"cube\">\n</scene>");
    assert_eq!(e.line, Some(3), "{e}");
    assert!(e.message.contains("malformed XML"), "{e}");
    let e = import_error("<scene version=\"0.6.0\">\n</scene>");
    assert_eq!(e.line, Some(1));
    assert!(e.message.contains("0.6.0"), "{e}");
    let e = import_error("<scene version=\"3.0.0\">\n<shape type=\"cube\"/>\n</scene>");
    assert!(e.message.contains("no <sensor>"), "{e}");
}

#[test]
fn a_film_without_rfilter_warns_about_the_gaussian() {
    let text = "<scene version=\"3.0.0\">\n<sensor type=\"perspective\">\n\
                <film type=\"hdrfilm\">\n<integer name=\"width\" value=\"32\"/>\n\
                </film>\n</sensor>\n</scene>";
    let import = import(text);
    assert_eq!(import.warnings.len(), 1, "{:?}", import.warnings);
    let warning = &import.warnings[0];
    assert!(warning.starts_with("line 3:"), "{warning}");
    assert!(
        warning.contains("gaussian") && warning.contains("box"),
        "{warning}"
    );
    let CameraDescription::Perspective { width, height, .. } = import.scene.camera;
    assert_eq!((width, height), (32, 576));
    // With a box filter there is nothing to warn about.
    assert!(crate::import(&scene_with("")).warnings.is_empty());
}

#[test]
fn camera_transforms_become_eye_look_at_and_up() {
    let sensor = |transform: &str| {
        format!(
            "<scene version=\"3.0.0\">\n<sensor type=\"perspective\">\n\
             <float name=\"fov\" value=\"45\"/>\n\
             <transform name=\"to_world\">\n{transform}\n</transform>\n\
             <film type=\"hdrfilm\"><rfilter type=\"box\"/></film>\n</sensor>\n</scene>"
        )
    };
    // A rotation by 90 degrees about +y turns +z into +x, then the translation.
    let scene = import(&sensor(
        "<rotate y=\"1\" angle=\"90\"/>\n<translate value=\"1 2 3\"/>",
    ))
    .scene;
    let (eye, look_at, up, _, _) = camera(&scene);
    assert_close(eye, [1.0, 2.0, 3.0], 1e-12);
    assert_close(look_at, [2.0, 2.0, 3.0], 1e-12);
    assert_close(up, [0.0, 1.0, 0.0], 1e-12);

    // A lookat after a uniform scale: the same view, look_at one scaled unit away.
    let scene = import(&sensor(
        "<scale value=\"2\"/>\n<lookat origin=\"0, 0, 5\" target=\"0, 0, 0\" up=\"0, 1, 0\"/>",
    ))
    .scene;
    let (eye, look_at, up, _, _) = camera(&scene);
    assert_close(eye, [0.0, 0.0, 5.0], 1e-12);
    assert_close(look_at, [0.0, 0.0, 3.0], 1e-12);
    assert_close(up, [0.0, 1.0, 0.0], 1e-12);

    // A matrix: Mitsuba's frame columns (x = up cross z, y, z = forward, position).
    // Looking from (0, 0, 5) towards -z with +y up: x = (-1, 0, 0), z = (0, 0, -1).
    let scene = import(&sensor(
        "<matrix value=\"-1 0 0 0  0 1 0 0  0 0 -1 5  0 0 0 1\"/>",
    ))
    .scene;
    let (eye, look_at, up, _, _) = camera(&scene);
    assert_eq!(
        (*eye, *look_at, *up),
        ([0.0, 0.0, 5.0], [0.0, 0.0, 4.0], [0.0, 1.0, 0.0])
    );

    // A single lookat is copied across unchanged (up need not be orthogonal).
    let scene = import(&sensor(
        "<lookat origin=\"1, 2, 3\" target=\"4, 5, 6\" up=\"0, 0, 1\"/>",
    ))
    .scene;
    let (eye, look_at, up, _, _) = camera(&scene);
    assert_eq!(
        (*eye, *look_at, *up),
        ([1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [0.0, 0.0, 1.0])
    );

    // A mirrored or unevenly scaled camera cannot be expressed.
    let text =
        sensor("<scale x=\"-1\"/>\n<lookat origin=\"0, 0, 5\" target=\"0, 0, 0\" up=\"0, 1, 0\"/>");
    assert_error(&text, "<transform", &["mirror"]);
    let text = sensor("<scale value=\"1 2 1\"/>");
    assert_error(&text, "<transform", &["unevenly"]);
    let text = sensor("<lookat origin=\"0, 0, 5\" target=\"0, 0, 5\" up=\"0, 1, 0\"/>");
    assert_error(&text, "<lookat", &["coincide"]);
}

#[test]
fn field_of_view_without_fov_is_mitsubas_50mm_lens() {
    let text = "<scene version=\"3.0.0\">\n<sensor type=\"perspective\">\n\
                <film type=\"hdrfilm\"><rfilter type=\"box\"/></film>\n</sensor>\n</scene>";
    let scene = import(text).scene;
    let (_, _, _, fov_deg, fov_axis) = camera(&scene);
    // 2 atan(43.267 mm / (2 * 50 mm)): the diagonal of 36 x 24 mm film.
    assert!((fov_deg - 46.793).abs() < 1e-3, "{fov_deg}");
    assert_eq!(fov_axis, "diagonal");
    let text = text.replace(
        "<film",
        "<string name=\"focal_length\" value=\"28mm\"/>\n<film",
    );
    let scene = import(&text).scene;
    let (_, _, _, fov_deg, fov_axis) = camera(&scene);
    assert!((fov_deg - 75.380).abs() < 1e-3, "{fov_deg}");
    assert_eq!(fov_axis, "diagonal");
}

#[test]
fn lights_placed_by_to_world() {
    let scene = import(&scene_with(
        r#"
    <emitter type="directional">
        <transform name="to_world"><rotate x="1" angle="90"/></transform>
        <rgb name="irradiance" value="3"/>
    </emitter>
    <emitter type="point">
        <transform name="to_world">
            <rotate x="1" angle="90"/><translate value="0, 4, 0"/>
        </transform>
    </emitter>"#,
    ))
    .scene;
    // +z rotated by 90 degrees about +x is -y.
    let LightDescription::Directional { direction, .. } = &scene.lights[0] else {
        panic!("{:?}", scene.lights[0])
    };
    assert_close(direction, [0.0, -1.0, 0.0], 1e-12);
    assert_eq!(
        scene.lights[1],
        LightDescription::Point {
            position: [0.0, 4.0, 0.0],
            intensity: ColorValue::Grey(1.0)
        }
    );
    let text = scene_with(
        "<emitter type=\"point\">\n<point name=\"position\" value=\"0\"/>\n\
         <transform name=\"to_world\"><translate x=\"1\"/></transform>\n</emitter>",
    );
    assert_error(&text, "position", &["either `position` or `to_world`"]);
}

#[test]
fn values_take_mitsubas_spellings() {
    let scene = import(&scene_with(
        r#"
    <bsdf type="diffuse" id="a"><rgb name="reflectance" value="0.1 0.2 0.3"/></bsdf>
    <bsdf type="diffuse" id="b"><rgb name="reflectance" value="0.1,0.2,0.3"/></bsdf>
    <bsdf type="diffuse" id="c"><rgb name="reflectance" value="0.4"/></bsdf>
    <bsdf type="diffuse" id="d"><float name="reflectance" value="0.4"/></bsdf>
    <shape type="sphere">
        <point name="center" value="1"/>
        <integer name="radius" value="2"/>
        <boolean name="flip_normals" value="True"/>
        <transform name="to_world">
            <scale value="1, 2, 3"/>
            <scale y="2"/>
            <rotate value="0 0 1" angle="45"/>
            <translate y="1"/>
        </transform>
    </shape>"#,
    ))
    .scene;
    let rgb = diffuse(ColorValue::Rgb([0.1, 0.2, 0.3]));
    assert_eq!(material(&scene, "a"), rgb);
    assert_eq!(material(&scene, "b"), rgb);
    assert_eq!(material(&scene, "c"), diffuse(ColorValue::Grey(0.4)));
    assert_eq!(material(&scene, "d"), diffuse(ColorValue::Grey(0.4)));
    let ShapeDescription::Sphere {
        center,
        radius,
        common,
    } = &scene.shapes[0]
    else {
        panic!("{:?}", scene.shapes[0])
    };
    assert_eq!((*center, *radius), ([1.0; 3], 2.0));
    assert!(common.flip_normals);
    assert_eq!(
        common.transform,
        vec![
            TransformStep::Scale([1.0, 2.0, 3.0]),
            TransformStep::Scale([1.0, 2.0, 1.0]),
            TransformStep::Rotate {
                axis: [0.0, 0.0, 1.0],
                angle_deg: 45.0
            },
            TransformStep::Translate([0.0, 1.0, 0.0]),
        ]
    );
    let text = scene_with(
        "<shape type=\"sphere\">\n<point name=\"center\" value=\"1\" x=\"2\"/>\n</shape>",
    );
    assert_error(&text, "center", &["either `value` or `x`/`y`/`z`"]);
    let text = scene_with("<shape type=\"sphere\">\n<float name=\"radius\" value=\"1\"/>\n<float name=\"radius\" value=\"2\"/>\n</shape>");
    assert_error(&text, "value=\"2\"", &["`radius` is given twice"]);
}
