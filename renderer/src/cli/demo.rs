//! `microscatter demo`: the main job. Checks the Lorenz-Mie core against the 40-digit
//! references, times it, computes the preset medium tables into `tables/`, writes
//! every chart into `plots/` and renders the Cornell box with the path tracer.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use clap::Args;

use microscatter::mie::reference::{compare, reference_set};
use microscatter::mie::MieSolver;

use super::bench::{format_seconds, mie_suite};
use super::medium::{check_overwrite, committed_presets, compute_with_progress, write_table};
use super::plot::{write_charts, write_medium_charts, Which};
use super::CliResult;

#[derive(Args)]
pub struct DemoArgs {
    /// Directory for the charts.
    #[arg(long, default_value = "plots")]
    out: PathBuf,
    /// Directory for the preset medium tables.
    #[arg(long, default_value = "tables")]
    tables: PathBuf,
    /// Short timing runs: a smoke test of the whole job (used by CI).
    #[arg(long)]
    quick: bool,
}

pub fn run(args: DemoArgs) -> CliResult {
    let start = Instant::now();
    println!("microscatter demo: Lorenz-Mie core and media\n");

    // 1. Accuracy against the references, by regime.
    let set = reference_set();
    println!(
        "1. Accuracy against {} reference spheres ({}; {}):",
        set.cases.len(),
        set.generator,
        set.generated_with
    );
    let mut by_regime: BTreeMap<&str, (usize, [f64; 6])> = BTreeMap::new();
    let mut solver = MieSolver::new();
    for case in &set.cases {
        let series = solver
            .solve(case.m(), case.x)
            .map_err(|e| format!("{}: {e}", case.name))?;
        let e = compare(series, case);
        let entry = by_regime
            .entry(case.regime.as_str())
            .or_insert((0, [0.0; 6]));
        entry.0 += 1;
        for (w, v) in entry
            .1
            .iter_mut()
            .zip([e.qext, e.qsca, e.qabs, e.g, e.qback, e.s])
        {
            *w = w.max(v);
        }
    }
    println!(
        "   {:<18} {:>5} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}",
        "regime", "cases", "Q_ext", "Q_sca", "Q_abs", "g", "Q_back", "S1,S2"
    );
    for (regime, (count, w)) in &by_regime {
        println!(
            "   {regime:<18} {count:>5} {:>9.1e} {:>9.1e} {:>9.1e} {:>9.1e} {:>9.1e} {:>9.1e}",
            w[0], w[1], w[2], w[3], w[4], w[5]
        );
    }
    println!(
        "   (worst relative error per regime; the bounds and their reasons are in BENCHMARKS.md)\n"
    );

    // 2. Speed.
    let (min_time, repeats) = if args.quick {
        (Duration::from_millis(10), 3)
    } else {
        (Duration::from_millis(200), 5)
    };
    println!("2. Speed (m = 1.5 + 0.01i; see BENCHMARKS.md for the peers):");
    mie_suite(min_time, repeats, None, &mut |w| {
        println!(
            "   {:<22} {:>12}  {}",
            w.name,
            format_seconds(w.seconds),
            w.what
        );
    });
    println!();

    // 3. Media: the preset tables and their charts.
    println!(
        "3. Media: preset tables into {}/ (81 wavelengths, 361 phase angles each):",
        args.tables.display()
    );
    std::fs::create_dir_all(&args.tables)
        .map_err(|e| format!("creating {}: {e}", args.tables.display()))?;
    std::fs::create_dir_all(&args.out)
        .map_err(|e| format!("creating {}: {e}", args.out.display()))?;
    println!(
        "   {:<30} {:>7}  {:<30} {:<26} {:>6} {:>6}",
        "table", "time", "sigma_s' R,G,B (1/mm)", "albedo R,G,B", "g 550", "HG L1"
    );
    let mut medium_charts = Vec::new();
    let presets = committed_presets()?;
    // Check every destination before writing any.
    for (stem, _) in &presets {
        check_overwrite(&args.tables.join(format!("{stem}.json")), false)?;
    }
    for (stem, config) in presets {
        let path = args.tables.join(format!("{stem}.json"));
        let t0 = Instant::now();
        let table = compute_with_progress(config, false)?;
        let seconds = t0.elapsed().as_secs_f64();
        write_table(&table, &path, false)?;
        let i = table
            .wavelengths_nm
            .iter()
            .position(|&w| w == 550.0)
            .unwrap_or(0);
        let rgb = &table.rgb;
        println!(
            "   {:<30} {:>6.2}s  {:<30} {:<26} {:>6.3} {:>6.3}",
            format!("{stem}.json"),
            seconds,
            format!(
                "{:.3e}, {:.3e}, {:.3e}",
                rgb.sigma_s_reduced_per_mm[0],
                rgb.sigma_s_reduced_per_mm[1],
                rgb.sigma_s_reduced_per_mm[2]
            ),
            format!(
                "{:.5}, {:.5}, {:.5}",
                rgb.albedo[0], rgb.albedo[1], rgb.albedo[2]
            ),
            table.g[i],
            table.phase.hg_error[i].l1
        );
        medium_charts.extend(write_medium_charts(&table, &args.out)?);
    }
    println!(
        "   (HG L1: integral of |p - p_HG| over the sphere at 550 nm, Henyey-Greenstein with \
         the same g; 0 is exact, 2 is disjoint)\n"
    );

    // 4. Charts.
    println!("4. Charts:");
    for path in
        medium_charts
            .into_iter()
            .chain(write_charts(Which::All, &args.out, args.quick, &set)?)
    {
        println!("   wrote {}", path.display());
    }
    // 5. The path tracers on the bundled scenes.
    println!("\n5. Renders (renderer/scenes/):");
    for job in RENDERS {
        println!("   {} ({}.json):", job.what, job.scene);
        let png = args.out.join(format!("render_{}.png", job.scene));
        let rendered = render_scene(job, &png, &args.tables, args.quick)?;
        println!("   {rendered}");
        println!("   wrote {}", png.display());
    }
    println!("\ndone in {:.1} s", start.elapsed().as_secs_f64());
    Ok(())
}

/// A bundled scene `demo` renders, at the scene's resolution and `spp` (full) or at
/// `quick_size` and `quick_spp`.
struct RenderJob {
    scene: &'static str,
    what: &'static str,
    spp: u32,
    quick_size: (u32, u32),
    quick_spp: u32,
    /// BRDF tables the scene reads, written first.
    tables: &'static [TableJob],
}

/// A MERL table a scene's material reads: written by `brdf table ARGS` (plus
/// `quick_args` in quick mode) into `TABLES/brdf/FILE`, and the material `material`
/// pointed at it (the scene names the same file under the repository's `tables/`).
struct TableJob {
    material: &'static str,
    file: &'static str,
    args: &'static [&'static str],
    quick_args: &'static [&'static str],
}

const RENDERS: &[RenderJob] = &[
    RenderJob {
        scene: "cornell_box",
        what: "the Cornell box, path tracing",
        spp: 256,
        quick_size: (128, 128),
        quick_spp: 16,
        tables: &[],
    },
    RenderJob {
        scene: "cornell_box_microgeometry",
        what: "gold measured on a random Beckmann surface (left, a BRDF table from \
               microgeometry) against the single-scattering formula (right), path tracing",
        spp: 64,
        quick_size: (64, 64),
        quick_spp: 4,
        tables: &[TableJob {
            material: "measured_gold",
            file: "gold_beckmann_0.5_microgeometry.binary",
            args: &[
                "--microgeometry",
                "--model",
                "beckmann",
                "--alpha",
                "0.5",
                "--material",
                "gold",
            ],
            quick_args: &["--rays-per-cell", "2", "--size", "128"],
        }],
    },
    RenderJob {
        scene: "cornell_box_fog",
        what: "the Cornell box in dense fog (Mie phase function of the fog table), volpath",
        spp: 64,
        quick_size: (96, 96),
        quick_spp: 4,
        tables: &[],
    },
    RenderJob {
        scene: "translucent",
        what: "skim milk, whole milk and marble behind dielectric boundaries, volpath",
        spp: 32,
        quick_size: (64, 40),
        quick_spp: 1,
        tables: &[],
    },
];

/// Render a bundled scene into `png` and describe the render in one line.
fn render_scene(
    job: &RenderJob,
    png: &std::path::Path,
    tables: &std::path::Path,
    quick: bool,
) -> Result<String, String> {
    use microscatter_render::render::{render, RenderSettings};
    use microscatter_render::scene::{
        load_description, CameraDescription, MaterialDescription, Scene,
    };

    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(format!("{}.json", job.scene));
    let loaded = load_description(&path).map_err(|e| e.to_string())?;
    let mut desc = loaded.description;
    let spp = if quick { job.quick_spp } else { job.spp };
    if quick {
        let CameraDescription::Perspective { width, height, .. } = &mut desc.camera;
        (*width, *height) = job.quick_size;
    }
    for t in job.tables {
        let dir = tables.join("brdf");
        std::fs::create_dir_all(&dir)
            .map_err(|e| format!("creating directory {}: {e}", dir.display()))?;
        let out = dir.join(t.file);
        let mut table_args = t.args.to_vec();
        if quick {
            table_args.extend(t.quick_args);
        }
        println!(
            "   brdf table {} --out {}",
            table_args.join(" "),
            out.display()
        );
        super::brdf::write_table_from_args(&table_args, &out)?;
        let path = std::path::absolute(&out).map_err(|e| format!("{}: {e}", out.display()))?;
        match desc.materials.get_mut(t.material) {
            Some(m @ MaterialDescription::Merl { .. }) => *m = MaterialDescription::Merl { path },
            _ => {
                return Err(format!(
                    "renderer/scenes/{}.json: the demo expects a merl material {:?}",
                    job.scene, t.material
                ))
            }
        }
    }
    let scene = Scene::build(&desc, &loaded.base_dir).map_err(|e| e.to_string())?;
    let output = render(
        &scene,
        &RenderSettings {
            spp,
            seed: desc.sampler.seed,
            sampler: desc.sampler.kind,
            time_budget: None,
            progress: true,
        },
    )
    .map_err(|e| e.to_string())?;
    output.film.write_png(png, 0.0)?;
    let b = output.film.bounds();
    Ok(format!(
        "{}x{} at {} spp, {} max_depth {}: {:.1} s, {:.3} M paths/s on {} threads",
        b.width,
        b.height,
        output.spp,
        scene.integrator.name(),
        scene.integrator.settings().max_depth,
        output.seconds,
        output.paths_per_second() * 1e-6,
        rayon::current_num_threads()
    ))
}
