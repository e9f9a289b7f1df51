//! `microscatter advise SCENE --tolerance 0.05`: for every medium and rough conductor
//! of a scene, the cheapest model that stays within the tolerance, and why.
//!
//! The scene is loaded and built as `microscatter render` does (JSON or Mitsuba XML),
//! and the library's advisor ([`microscatter::advisor`]) is asked about what was
//! built:
//!
//! | input of [`MediumCase`] | taken from |
//! |---|---|
//! | `channels` | the built medium (so `scale`, `albedo`/`sigma_t`, `scene_unit_mm` are applied as the renderer applies them): `sigma_s`, `sigma_t - sigma_s`, the phase function's mean cosine per channel; a grid's at density 1 |
//! | `shape` | the objects that hold the medium as `interior`, the thinnest if several (a sphere's thickness is its diameter, a mesh's its thinnest part, [`microscatter_render::scene::thickness`]): a sphere is [`Shape::Sphere`] of its radius (walked as itself), a mesh [`Shape::Slab`] of its thickness; a semi-infinite slab for a medium in no object (the camera's, an exterior) |
//! | `eta` | the thinnest object's boundary: `int_ior / ext_ior` of a (rough) dielectric, 1 otherwise |
//! | `diffusion_blocker` | why the diffusion integrators cannot render it: any enclosing object's boundary that is not a smooth dielectric, a mesh whose thickness cannot be measured, the camera inside it, or no enclosing object at all |
//! | `homogeneous` | whether the built medium is homogeneous (a grid is not) |
//! | `spectra` | a `table` medium's per-wavelength `sigma_s`, `sigma_a`, `g`, scaled to scene units by `scene_unit_mm * scale` |
//! | `hg_l1` | a `table` medium: `int |p_HG(g_c) - p_c| dOmega` of each RGB band's Mie phase function `p_c` against HG with the `g_c` the renderer uses, whichever `phase` the scene picked (the table is the truth either way); `None` for media given with an HG or isotropic phase function, which is then exact |
//!
//! Every `rough_conductor` (also inside `twosided`) is passed to
//! [`advise_rough_conductor`] with its NDF and `compensate` flag.
//!
//! Coefficients are per scene unit and thicknesses in scene units, so the optical
//! thickness does not depend on the unit. Output: a table on standard output, or with
//! `--json` an array of objects (keys in `renderer/README.md`, "advise"); progress on
//! standard error.

use std::path::{Path, PathBuf};

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use microscatter::advisor::{
    advise_medium, advise_rough_conductor, coefficient_tolerance, Advice, AdvisorOptions, Channels,
    MaterialAdvice, MediumCase, PhaseChoice, Shape, Spectra, Transport,
};
use microscatter::diffusion::ModelKind;
use microscatter::medium::needs::{table_needs, TableNeeds};
use microscatter::medium::MediumTable;
use microscatter::phase::HgError;
use microscatter_render::materials::Material;
use microscatter_render::media::{Medium, MediumKind};
use microscatter_render::scene::thickness::{mesh_thickness, sphere_thickness, PERCENTILE};
use microscatter_render::scene::{
    load_description, CameraDescription, DistributionName, IntegratorDescription,
    MaterialDescription, MediumDescription, Scene, SceneDescription, ShapeDescription, TablePhase,
};
use serde_json::{json, Value};

use super::CliResult;

#[derive(Args, Debug, Clone)]
pub struct AdviseArgs {
    /// The scene: a microscatter `.json` file or a Mitsuba 3 `.xml` file.
    pub scene: PathBuf,
    /// Largest acceptable estimated relative error of each object's radiance (e.g.
    /// 0.05 for 5 %).
    #[arg(long, allow_negative_numbers = true)]
    pub tolerance: f64,
    /// Print a JSON array instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Random walks per channel and medium (default 50000; fewer is faster and
    /// noisier: the standard error of a dense medium's reflectance is ~0.3 % at 50000).
    #[arg(long)]
    pub walks: Option<u64>,
    /// Seed of the random walks (default 2024; the advice is deterministic).
    #[arg(long)]
    pub seed: Option<u64>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// One object that holds a medium as its interior.
struct Enclosure {
    /// `shapes[2] (sphere)`.
    what: String,
    /// Thickness (scene units) and how it was measured, or why it could not be.
    thickness: Result<(f64, String), String>,
    /// The radius (scene units) if the object is an analytic sphere.
    sphere_radius: Option<f64>,
    /// `n_inside / n_outside` of the boundary (1 without an interface).
    eta: f64,
    /// Why the diffusion integrators cannot render this object, if so.
    blocker: Option<String>,
}

/// A medium's case for the advisor, with what the reason should say about where it is.
struct MediumInput {
    name: String,
    case: MediumCase,
    /// Where the medium is and how thick that is.
    context: String,
    /// Anything not measured.
    notes: Vec<String>,
    /// The table of a `table` medium.
    table: Option<MediumTable>,
}

/// One line of the output.
enum Row {
    Medium {
        name: String,
        advice: Box<Advice>,
        context: String,
        notes: Vec<String>,
        /// What a `table` medium's table needs.
        table: Option<TableNeeds>,
    },
    Material {
        name: String,
        advice: MaterialAdvice,
        what: String,
    },
}

pub fn run(args: AdviseArgs) -> CliResult {
    let mut options = AdvisorOptions::new(args.tolerance).map_err(|e| e.to_string())?;
    match args.walks {
        Some(0) => return Err("--walks: 0 must be at least 1".into()),
        Some(n) => options.walks = n,
        None => {}
    }
    if let Some(s) = args.seed {
        options.seed = s;
    }
    let loaded = load_description(&args.scene).map_err(|e| e.to_string())?;
    for w in &loaded.warnings {
        eprintln!("warning: {w}");
    }
    let desc = loaded.description;
    let scene =
        Scene::build(&desc, &loaded.base_dir).map_err(|e| e.in_file(&args.scene).to_string())?;
    for w in &scene.warnings {
        eprintln!("warning: {w}");
    }

    let rows = advise_rows(
        &args.scene,
        &desc,
        &scene,
        &loaded.base_dir,
        &options,
        args.quiet,
    )?;

    if args.json {
        let out: Vec<Value> = rows.iter().map(row_json).collect();
        println!("{}", serde_json::to_string_pretty(&out).expect("json"));
    } else {
        print_table(&args.scene, &options, &rows);
    }
    Ok(())
}

/// Every medium's and rough conductor's advice, in the order of the output.
fn advise_rows(
    scene_path: &Path,
    desc: &SceneDescription,
    scene: &Scene,
    base_dir: &Path,
    options: &AdvisorOptions,
    quiet: bool,
) -> Result<Vec<Row>, String> {
    let inputs = medium_inputs(desc, scene, base_dir)?;
    let bar = if quiet || inputs.is_empty() {
        ProgressBar::hidden()
    } else {
        let bar = ProgressBar::new(inputs.len() as u64);
        bar.set_style(
            ProgressStyle::with_template("{msg:28} [{bar:30}] {pos}/{len} media {elapsed}")
                .expect("valid template")
                .progress_chars("=> "),
        );
        bar
    };
    let mut rows = Vec::new();
    for input in inputs {
        bar.set_message(input.name.clone());
        let advice = advise_medium(&input.case, options)
            .map_err(|e| format!("{}: media.{}: {e}", scene_path.display(), input.name))?;
        // The table may add what the models leave of the tolerance (at least a tenth).
        let table = match &input.table {
            Some(t) => {
                let share =
                    (options.tolerance - advice.estimated_error).max(options.tolerance / 10.0);
                let tol = coefficient_tolerance(&input.case, share)
                    .map_err(|e| format!("media.{}: {e}", input.name))?;
                Some(
                    table_needs(t, tol)
                        .map_err(|e| format!("media.{}: its table: {e}", input.name))?,
                )
            }
            None => None,
        };
        bar.inc(1);
        rows.push(Row::Medium {
            name: input.name,
            advice: Box::new(advice),
            context: input.context,
            notes: input.notes,
            table,
        });
    }
    bar.finish_and_clear();
    for (name, m) in &desc.materials {
        if let Some((what, ndf_material)) = rough_conductor(name, m, scene) {
            let advice = advise_rough_conductor(
                &ndf_material.ndf(),
                ndf_material.is_compensated(),
                options.tolerance,
            )
            .map_err(|e| format!("materials.{name}: {e}"))?;
            rows.push(Row::Material {
                name: name.clone(),
                advice,
                what,
            });
        }
    }

    Ok(rows)
}

/// What `render --auto` did to a scene ([`auto_apply`]).
pub struct AutoChoice {
    /// One line for the terminal and the image header: the integrator chosen, each
    /// medium's transport, phase and estimated error, and why.
    pub summary: String,
    /// Wavelengths per channel of a spectral render of the table media, if any medium
    /// needs one (the most any medium needs).
    pub spectral_passes: Option<u32>,
}

/// Advise on the scene `desc` describes (with the command line's overrides already in
/// it) and apply the advice to `desc`: the integrator (one per scene: volumetric if any
/// medium needs volumetric transport or no single diffusion model keeps every medium
/// within the tolerance, else the diffusion model with the smallest worst error, path
/// settings kept), each table medium's phase function (`hg` or `tabulated`) and each
/// rough conductor's energy compensation. Spectral advice cannot be followed: it is
/// returned as a warning with the error RGB adds. The estimated error in the summary
/// is, per medium, that of the options actually applied.
pub fn auto_apply(
    scene_path: &Path,
    desc: &mut SceneDescription,
    base_dir: &Path,
    tolerance: f64,
    walks: Option<u64>,
    quiet: bool,
) -> Result<AutoChoice, String> {
    let mut options = AdvisorOptions::new(tolerance).map_err(|e| format!("--{e}"))?;
    match walks {
        Some(0) => return Err("--walks: 0 must be at least 1".into()),
        Some(n) => options.walks = n,
        None => {}
    }
    let scene = Scene::build(desc, base_dir).map_err(|e| e.in_file(scene_path).to_string())?;
    let rows = advise_rows(scene_path, desc, &scene, base_dir, &options, quiet)?;
    let media: Vec<(&String, &Advice)> = rows
        .iter()
        .filter_map(|r| match r {
            Row::Medium { name, advice, .. } => Some((name, &**advice)),
            Row::Material { .. } => None,
        })
        .collect();
    let mut parts = Vec::new();

    // The integrator.
    let volumetric: Vec<&String> = media
        .iter()
        .filter(|(_, a)| a.transport == Transport::Volumetric)
        .map(|(n, _)| *n)
        .collect();
    let model = if media.is_empty() || !volumetric.is_empty() {
        None
    } else {
        scene_models(&rows, tolerance)
            .into_iter()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(kind, _)| kind)
    };
    let settings = desc.integrator.settings().clone();
    let integrator = match model {
        Some(kind) => {
            desc.integrator = match kind {
                ModelKind::StandardDipole => IntegratorDescription::Dipole(settings.into()),
                ModelKind::BetterDipole => IntegratorDescription::BetterDipole(settings.into()),
                ModelKind::DirectionalDipole => {
                    IntegratorDescription::DirectionalDipole(settings.into())
                }
            };
            format!("{} (diffusion for every medium)", integrator_type(kind))
        }
        None if media.is_empty() => {
            format!("{} (no media: as the scene says)", scene.integrator.name())
        }
        None => {
            if !matches!(
                desc.integrator,
                IntegratorDescription::Volpath(_)
                    | IntegratorDescription::Volpathmis(_)
                    | IntegratorDescription::VolpathReference(_)
            ) {
                desc.integrator = IntegratorDescription::Volpath(settings);
            }
            let why = if volumetric.is_empty() {
                "no one diffusion model keeps every medium within the tolerance".to_string()
            } else {
                let names: Vec<String> = volumetric.iter().map(|n| format!("media.{n}")).collect();
                format!("{} need volumetric transport", names.join(", "))
            };
            let name = match &desc.integrator {
                IntegratorDescription::Volpathmis(_) => "volpathmis",
                IntegratorDescription::VolpathReference(_) => "volpath_reference",
                _ => "volpath",
            };
            format!("{name} ({why})")
        }
    };

    // Per medium: phase, colour, the error of what is applied.
    let mut worst: f64 = 0.0;
    let mut spectral_passes: u32 = 0;
    for (name, a) in &media {
        let mut e = match (model, a.transport_criterion.models.is_empty()) {
            (Some(kind), false) => a.transport_criterion.model(kind).map_or(0.0, |m| m.error),
            _ => 0.0,
        };
        let mut phase = a.phase.name();
        if let Some(MediumDescription::Table { phase: p, .. }) = desc.media.get_mut(*name) {
            *p = match a.phase {
                PhaseChoice::Hg => TablePhase::Hg,
                PhaseChoice::Tabulated => TablePhase::Tabulated,
            };
            if a.phase == PhaseChoice::Hg {
                e += a.phase_advice.cheap_error.unwrap_or(0.0);
            }
        } else {
            phase = "as given";
        }
        let mut color = String::new();
        if let Some(k) = a.spectral_passes {
            // The advisor's spectral render: its band quadrature error.
            e += a.color_advice.error;
            spectral_passes = spectral_passes.max(k as u32);
            color = format!(", spectral ({k} wavelengths per channel)");
        }
        worst = worst.max(e);
        let transport = match model {
            Some(kind) => format!("diffusion ({})", integrator_type(kind)),
            None => "volumetric".to_string(),
        };
        parts.push(format!(
            "media.{name}: {transport}, phase {phase}{color}, {}",
            pct(e)
        ));
    }
    for r in &rows {
        if let Row::Material { name, advice, .. } = r {
            let mut d = desc.materials.get_mut(name);
            while let Some(MaterialDescription::Twosided { material }) = d {
                d = Some(&mut **material);
            }
            if let Some(MaterialDescription::RoughConductor { compensate, .. }) = d {
                *compensate = advice.compensate;
            }
            worst = worst.max(advice.estimated_error);
            parts.push(format!(
                "materials.{name}: compensate {}, {}",
                advice.compensate,
                pct(advice.estimated_error)
            ));
        }
    }
    let summary = format!(
        "auto, tolerance {}: {integrator}; {}; estimated error <= {}",
        pct(tolerance),
        if parts.is_empty() {
            "nothing to advise on".to_string()
        } else {
            parts.join("; ")
        },
        pct(worst)
    );
    Ok(AutoChoice {
        summary,
        spectral_passes: (spectral_passes > 1).then_some(spectral_passes),
    })
}

/// The scene-file integrator `type` that renders with `model`.
fn integrator_type(model: ModelKind) -> &'static str {
    match model {
        ModelKind::StandardDipole => "dipole",
        ModelKind::BetterDipole => "better_dipole",
        ModelKind::DirectionalDipole => "directional_dipole",
    }
}

/// A number with four significant digits, without trailing zeros.
fn num(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    if x == 0.0 {
        return "0".into();
    }
    let decimals = (3 - x.abs().log10().floor() as i32).clamp(0, 12) as usize;
    let s = format!("{x:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

fn pct(x: f64) -> String {
    if x < 0.001 {
        format!("{:.2} %", 100.0 * x)
    } else {
        format!("{:.1} %", 100.0 * x)
    }
}

/// The scene material behind a description's material name.
fn scene_material<'a>(scene: &'a Scene, name: &str) -> Option<&'a Material> {
    let i = scene.material_names.iter().position(|n| n == name)?;
    scene.materials.get(i)
}

/// Boundary `eta` and diffusion blocker of a shape with material `material`.
fn boundary(what: &str, material: Option<(&str, &Material)>) -> (f64, Option<String>) {
    let need = "the diffusion integrators need a smooth dielectric";
    match material {
        None => (
            1.0,
            Some(format!(
                "the boundary of {what} is its OBJ's MTL materials (diffuse, opaque): {need}"
            )),
        ),
        Some((_, Material::Dielectric(d))) => (d.eta(), None),
        Some((name, Material::RoughDielectric(r))) => (
            r.base().eta,
            Some(format!(
                "the boundary of {what} (materials.{name}) is a rough dielectric: {need}"
            )),
        ),
        Some((name, Material::Null)) => (
            1.0,
            Some(format!(
                "the boundary of {what} (materials.{name}) is null (no surface): {need}"
            )),
        ),
        Some((name, m)) => (
            1.0,
            Some(format!(
                "the boundary of {what} (materials.{name}) is {} (opaque: no light enters): {need}",
                m.type_name()
            )),
        ),
    }
}

/// Every object of the scene that holds a medium as interior, by medium name.
fn enclosures(desc: &SceneDescription, scene: &Scene) -> Vec<(String, Enclosure)> {
    let mut out = Vec::new();
    let (mut mesh, mut sphere) = (0usize, 0usize);
    for (i, shape) in desc.shapes.iter().enumerate() {
        let what = format!("shapes[{i}] ({})", shape.type_name());
        // The built geometry has meshes and spheres in shape order (Scene::build).
        let (is_sphere, k) = match shape {
            ShapeDescription::Sphere { .. } => {
                sphere += 1;
                (true, sphere - 1)
            }
            _ => {
                mesh += 1;
                (false, mesh - 1)
            }
        };
        let common = shape.common();
        let Some(medium) = &common.interior else {
            continue;
        };
        let built_sphere = if is_sphere {
            scene.geometry.spheres().get(k)
        } else {
            None
        };
        let sphere_radius = built_sphere.map(|s| 0.5 * sphere_thickness(s));
        let thickness = if is_sphere {
            built_sphere
                .map(|s| (sphere_thickness(s), "its diameter".to_string()))
                .ok_or_else(|| format!("{what}: not in the built scene"))
        } else {
            match scene.geometry.meshes().get(k) {
                Some(m) => mesh_thickness(m).map(|t| {
                    (
                        t.thickness,
                        format!(
                            "the {:.0}th percentile of {} inward chords; median {}",
                            100.0 * PERCENTILE,
                            t.chords,
                            num(t.median)
                        ),
                    )
                }),
                None => Err(format!("{what}: not in the built scene")),
            }
        };
        let material = common
            .material
            .as_deref()
            .and_then(|n| scene_material(scene, n).map(|m| (n, m)));
        let (eta, blocker) = boundary(&what, material);
        out.push((
            medium.clone(),
            Enclosure {
                what,
                thickness,
                sphere_radius,
                eta,
                blocker,
            },
        ));
    }
    out
}

/// The built medium's coefficients per channel (a grid's at density 1).
fn channels(medium: &Medium) -> Channels {
    let (sigma_s, sigma_t) = match &medium.kind {
        MediumKind::Homogeneous(h) => (h.sigma_s(), h.sigma_t()),
        MediumKind::Grid(g) => (g.sigma_s(), g.sigma_t()),
    };
    Channels {
        sigma_a: [0, 1, 2].map(|c| (sigma_t[c] - sigma_s[c]).max(0.0)),
        sigma_s: [0, 1, 2].map(|c| sigma_s[c]),
        g: medium.phase.mean_cosine(),
    }
}

/// What the advisor reads from a `table` medium's table.
type TableInputs = (Option<Spectra>, Option<[f64; 3]>, Option<MediumTable>);

/// A table medium's spectra (per scene unit), each band's HG L1 error and the table,
/// reading the table the renderer read.
fn table_inputs(
    desc: &MediumDescription,
    base_dir: &Path,
    channels: &Channels,
    notes: &mut Vec<String>,
) -> Result<TableInputs, String> {
    let MediumDescription::Table {
        path,
        scene_unit_mm,
        scale,
        ..
    } = desc
    else {
        return Ok((None, None, None));
    };
    let file = base_dir.join(path);
    let text = std::fs::read_to_string(&file)
        .map_err(|e| format!("{}: cannot read the table: {e}", file.display()))?;
    let table = MediumTable::from_json(&text).map_err(|e| format!("{}: {e}", file.display()))?;
    let k = scene_unit_mm * scale;
    let spectra = Spectra {
        wavelengths_nm: table.wavelengths_nm.clone(),
        sigma_a: table.sigma_a_per_mm.iter().map(|v| v * k).collect(),
        sigma_s: table.sigma_s_per_mm.iter().map(|v| v * k).collect(),
        g: table.g.clone(),
    };
    let l1 = if !table.phase_grid_resolved() {
        notes.push(format!(
            "HG against the table not measured: the table does not resolve its phase \
             function's forward peak (integrates to within {:.3} of 1)",
            table.integration.max_phase_grid_error
        ));
        None
    } else {
        match table.rgb_phase_functions() {
            Ok(bands) => {
                let mut l1 = [0.0; 3];
                for c in 0..3 {
                    l1[c] = HgError::with_g(&bands[c], channels.g[c])
                        .map_err(|e| format!("{}: band {c}: {e}", file.display()))?
                        .l1;
                }
                Some(l1)
            }
            Err(e) => {
                notes.push(format!(
                    "HG against the table not measured: its phase function: {e}"
                ));
                None
            }
        }
    };
    Ok((Some(spectra), l1, Some(table)))
}

/// The advisor's case for every medium of the scene.
fn medium_inputs(
    desc: &SceneDescription,
    scene: &Scene,
    base_dir: &Path,
) -> Result<Vec<MediumInput>, String> {
    let all = enclosures(desc, scene);
    let CameraDescription::Perspective {
        medium: camera_medium,
        ..
    } = &desc.camera;
    let mut inputs = Vec::new();
    for (index, name) in scene.medium_names.iter().enumerate() {
        let medium = &scene.media[index];
        let mine: Vec<&Enclosure> = all
            .iter()
            .filter(|(m, _)| m == name)
            .map(|(_, e)| e)
            .collect();
        let thinnest = mine
            .iter()
            .filter_map(|e| e.thickness.as_ref().ok().map(|t| (e, t)))
            .min_by(|a, b| a.1 .0.total_cmp(&b.1 .0));
        let in_camera = camera_medium.as_deref() == Some(name.as_str());
        let mut notes = Vec::new();

        // Where it is, and every reason diffusion cannot render it.
        let mut blockers = Vec::new();
        if mine.is_empty() {
            let exterior_of: Vec<String> = desc
                .shapes
                .iter()
                .enumerate()
                .filter(|(_, s)| s.common().exterior.as_deref() == Some(name.as_str()))
                .map(|(i, s)| format!("shapes[{i}] ({})", s.type_name()))
                .collect();
            let place = if in_camera {
                "it is the camera's medium, inside no shape".to_string()
            } else if !exterior_of.is_empty() {
                format!("it is only the exterior of {}", exterior_of.join(", "))
            } else {
                "no shape has it as interior and the camera is not in it".to_string()
            };
            blockers.push(format!(
                "{place}: the diffusion integrators render media inside smooth dielectric shapes"
            ));
        } else if in_camera {
            blockers.push(
                "the camera is inside it: the diffusion integrators see objects from outside"
                    .to_string(),
            );
        }
        blockers.extend(mine.iter().filter_map(|e| e.blocker.clone()));
        for e in &mine {
            if let Err(err) = &e.thickness {
                blockers.push(format!(
                    "the thickness of {} is not measured ({err})",
                    e.what
                ));
            }
        }
        if let MediumKind::Grid(_) = medium.kind {
            blockers.push(
                "heterogeneous (a grid): the diffusion models need constant coefficients".into(),
            );
            notes.push("a grid: thickness_mfp and albedo_reduced are at density 1".into());
        }
        blockers.dedup();
        let blocker = (!blockers.is_empty()).then(|| blockers.join("; and "));

        let (shape, eta, context) = match thinnest {
            Some((e, (t, how))) => {
                let place = if mine.len() == 1 {
                    format!("inside {}", e.what)
                } else {
                    let list: Vec<&str> = mine.iter().map(|e| e.what.as_str()).collect();
                    format!("inside {}; the thinnest, {},", list.join(", "), e.what)
                };
                // A sphere is walked as itself, anything else as a slab of its thickness.
                let shape = match e.sphere_radius {
                    Some(radius) => Shape::Sphere { radius },
                    None => Shape::Slab { thickness: *t },
                };
                (
                    shape,
                    e.eta,
                    format!("{place} is {} scene units thick ({how})", num(*t)),
                )
            }
            None => (
                Shape::Slab {
                    thickness: f64::INFINITY,
                },
                mine.first().map_or(1.0, |e| e.eta),
                if mine.is_empty() {
                    "inside no shape: advised as a semi-infinite slab".to_string()
                } else {
                    "no enclosing shape's thickness is measured: advised as a semi-infinite slab"
                        .to_string()
                },
            ),
        };
        let channels = channels(medium);
        let (spectra, hg_l1, table) =
            table_inputs(&desc.media[name], base_dir, &channels, &mut notes)
                .map_err(|e| format!("media.{name}: {e}"))?;
        inputs.push(MediumInput {
            name: name.clone(),
            case: MediumCase {
                channels,
                eta,
                shape,
                diffusion_blocker: blocker,
                homogeneous: matches!(medium.kind, MediumKind::Homogeneous(_)),
                spectra,
                hg_l1,
            },
            context,
            notes,
            table,
        });
    }
    Ok(inputs)
}

/// The rough conductor of material `name` (also inside `twosided`), with its
/// description's distribution and roughness for the reason.
fn rough_conductor<'a>(
    name: &str,
    desc: &MaterialDescription,
    scene: &'a Scene,
) -> Option<(String, &'a microscatter_render::materials::RoughConductor)> {
    let mut d = desc;
    while let MaterialDescription::Twosided { material } = d {
        d = material;
    }
    let MaterialDescription::RoughConductor {
        alpha,
        distribution,
        ..
    } = d
    else {
        return None;
    };
    let mut m = scene_material(scene, name)?;
    while let Material::TwoSided(inner) = m {
        m = inner;
    }
    let Material::RoughConductor(rc) = m else {
        return None;
    };
    let dist = match distribution {
        DistributionName::Ggx => "ggx",
        DistributionName::Beckmann => "beckmann",
    };
    Some((
        format!("rough conductor, {dist}, alpha {}", num(*alpha)),
        rc,
    ))
}

fn row_json(row: &Row) -> Value {
    match row {
        Row::Medium {
            name,
            advice,
            context,
            notes,
            table,
        } => {
            let model = match advice.transport {
                Transport::Diffusion(m) => Some(integrator_type(m)),
                Transport::Volumetric => None,
            };
            let tc = &advice.transport_criterion;
            // Every model's signed per-channel reflectance error and its weighted RMS.
            let models: serde_json::Map<String, Value> = tc
                .models
                .iter()
                .map(|m| {
                    (
                        integrator_type(m.model).to_string(),
                        json!({"error": m.error, "channel_errors": m.channel_errors,
                               "profile_error": m.profile_error}),
                    )
                })
                .collect();
            json!({
                "medium": name,
                "transport": advice.transport.name(),
                "model": model,
                "phase": advice.phase.name(),
                "color": advice.color.name(),
                // The error of a spectral render (render --spectral-media K) per K.
                "spectral_errors": advice.color_criterion.as_ref().map(|cc| {
                    cc.spectral_errors
                        .iter()
                        .map(|&(k, e)| json!({"passes": k, "error": e}))
                        .collect::<Vec<_>>()
                }),
                "reason": medium_reason(advice, context, notes, table.as_ref()),
                "estimated_error": advice.estimated_error,
                "table": table.as_ref().map(|n| json!({
                    "coefficient_tolerance": n.tolerance,
                    "largest_size_parameter": n.largest_size_parameter,
                    "mie_terms": n.mie_terms,
                    "radius_nodes": n.radius_nodes,
                    "wavelength_step_nm": n.wavelength_step_nm,
                })),
                // serde_json writes the infinite thickness of an unbounded medium as null.
                "thickness_mfp": tc.thickness_mfp,
                "albedo_reduced": tc.albedo_reduced,
                "diffusion_models": models,
            })
        }
        Row::Material { name, advice, what } => json!({
            "material": name,
            "transport": Value::Null,
            "phase": Value::Null,
            "color": Value::Null,
            "reason": format!("{what}: {}", advice.reason),
            "estimated_error": advice.estimated_error,
            "compensate": advice.compensate,
        }),
    }
}

/// Where the medium is, then the advisor's reason, then anything not measured.
fn medium_reason(
    advice: &Advice,
    context: &str,
    notes: &[String],
    table: Option<&TableNeeds>,
) -> String {
    let mut s = format!("{context}; {}", advice.reason);
    if let Some(t) = table {
        s.push_str("; ");
        s.push_str(&table_sentence(t));
    }
    for n in notes {
        s.push_str("; ");
        s.push_str(n);
    }
    s
}

/// What a table needs, in one sentence.
fn table_sentence(t: &TableNeeds) -> String {
    let nodes = match t.radius_nodes {
        Some(n) => format!("{n} radius nodes per constituent (a fixed rule) suffice"),
        None => "no fixed rule up to 480 radius nodes suffices (keep the adaptive one)".into(),
    };
    let step = match t.wavelength_step_nm {
        Some(s) => format!("a {s} nm wavelength step"),
        None => "the table's own wavelength grid (no coarser subsampling is within it)".into(),
    };
    format!(
        "the table's coefficients must be within {} relative: {nodes}, with {step}, \
         and Mie series of {} terms at its largest size parameter, x = {:.4}",
        pct(t.tolerance),
        t.mie_terms,
        t.largest_size_parameter
    )
}

/// The scene has one integrator: the diffusion models that keep every medium advised
/// diffusion within the tolerance (its transport error with that model plus its phase
/// and colour errors), with the worst medium's error under each.
fn scene_models(rows: &[Row], tolerance: f64) -> Vec<(ModelKind, f64)> {
    let diffusion: Vec<&Advice> = rows
        .iter()
        .filter_map(|r| match r {
            Row::Medium { advice, .. } if matches!(advice.transport, Transport::Diffusion(_)) => {
                Some(&**advice)
            }
            _ => None,
        })
        .collect();
    if diffusion.is_empty() {
        return Vec::new();
    }
    ModelKind::ALL
        .into_iter()
        .filter_map(|kind| {
            let worst = diffusion
                .iter()
                .map(|a| {
                    a.transport_criterion
                        .model(kind)
                        .map_or(f64::INFINITY, |m| m.error)
                        + a.phase_advice.error
                        + a.color_advice.error
                })
                .fold(0.0, f64::max);
            (worst <= tolerance).then_some((kind, worst))
        })
        .collect()
}

fn print_table(scene: &Path, options: &AdvisorOptions, rows: &[Row]) {
    println!(
        "{}: tolerance {}, {} walks per channel, seed {}",
        scene.display(),
        pct(options.tolerance),
        options.walks,
        options.seed
    );
    if rows.is_empty() {
        println!("no media and no rough conductors: nothing to advise");
        return;
    }
    println!();
    println!(
        "{:<24} {:<32} {:<10} {:<9} {:>9}",
        "medium / material", "transport / brdf", "phase", "color", "error"
    );
    for row in rows {
        match row {
            Row::Medium {
                name,
                advice,
                context,
                notes,
                table,
            } => {
                let transport = match advice.transport {
                    Transport::Diffusion(m) => {
                        format!("diffusion ({})", integrator_type(m))
                    }
                    Transport::Volumetric => "volumetric".into(),
                };
                println!(
                    "{:<24} {:<32} {:<10} {:<9} {:>9}",
                    format!("media.{name}"),
                    transport,
                    advice.phase.name(),
                    advice.color.name(),
                    pct(advice.estimated_error)
                );
                println!("    {context}");
                for r in [
                    &advice.transport_advice.reason,
                    &advice.phase_advice.reason,
                    &advice.color_advice.reason,
                ] {
                    println!("    {r}");
                }
                if let Some(t) = table {
                    println!("    {}", table_sentence(t));
                }
                for n in notes {
                    println!("    note: {n}");
                }
            }
            Row::Material { name, advice, what } => {
                println!(
                    "{:<24} {:<32} {:<10} {:<9} {:>9}",
                    format!("materials.{name}"),
                    if advice.compensate {
                        "compensate"
                    } else {
                        "no compensation"
                    },
                    "-",
                    "-",
                    pct(advice.estimated_error)
                );
                println!("    {what}: {}", advice.reason);
            }
        }
    }
    let diffusion = rows
        .iter()
        .filter(|r| {
            matches!(r, Row::Medium { advice, .. } if matches!(advice.transport, Transport::Diffusion(_)))
        })
        .count();
    if diffusion > 1 {
        let models = scene_models(rows, options.tolerance);
        println!();
        if models.is_empty() {
            println!(
                "one integrator renders the whole scene, and no diffusion model keeps all {diffusion} media advised diffusion within {}: use volpath, or the best model of the medium that matters most",
                pct(options.tolerance)
            );
        } else {
            let list: Vec<String> = models
                .iter()
                .map(|(m, e)| format!("{} (worst {})", integrator_type(*m), pct(*e)))
                .collect();
            println!(
                "one integrator renders the whole scene; within {} for all {diffusion} media advised diffusion: {}",
                pct(options.tolerance),
                list.join(", ")
            );
        }
    }
}
