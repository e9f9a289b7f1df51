//! `microscatter render`: render a scene file (our JSON or Mitsuba 3 XML) to EXR/PNG.
//!
//! The command line overrides the scene file's settings (spp, seed, integrator,
//! depth, resolution) and never rewrites the file. Images are written to a temporary
//! file next to the target and renamed when complete, so an interrupted render never
//! leaves a truncated image; an existing image not written by microscatter is not
//! replaced without `--force`.

use std::path::{Path, PathBuf};
use std::time::Duration;

use clap::{Args, ValueEnum};
use microscatter_render::film::RenderInfo;
use microscatter_render::render::{render, render_spectral_media, RenderOutput, RenderSettings};
use microscatter_render::scene::{
    load_description, CameraDescription, IntegratorDescription, LightSampling, SamplerKind, Scene,
};

use super::CliResult;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum IntegratorName {
    /// Path tracing of surfaces.
    Path,
    /// Volumetric path tracing.
    Volpath,
    /// Volumetric path tracing with spectral MIS (the same as volpath here).
    Volpathmis,
    /// The simple volumetric reference (no next-event estimation, no MIS).
    VolpathReference,
    /// Path tracing with the standard dipole BSSRDF (Jensen et al. 2001) for media in
    /// smooth dielectric shapes.
    Dipole,
    /// The same with the better dipole (d'Eon 2012).
    BetterDipole,
    /// The same with the directional dipole (Frisvad et al. 2014).
    DirectionalDipole,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SamplingName {
    /// Next-event estimation + BSDF sampling, power heuristic.
    Mis,
    /// BSDF sampling only (a reference estimator).
    Bsdf,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SamplerName {
    /// Independent random numbers (PCG32): the stderr layer is an honest error estimate.
    Independent,
    /// Owen-scrambled Sobol' points: faster convergence; the stderr layer over-states the error.
    Sobol,
}

#[derive(Args, Debug, Clone)]
pub struct RenderArgs {
    /// The scene: a microscatter `.json` file or a Mitsuba 3 `.xml` file.
    pub scene: PathBuf,
    /// OpenEXR output (linear sRGB R, G, B as 32-bit floats; spp, time, seed in the header).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// PNG output (sRGB, 8 bits), after `--exposure`.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Exposure of the PNG in stops (multiplies radiance by 2^STOPS).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub exposure: f64,
    /// Samples per pixel (default: the scene's).
    #[arg(long)]
    pub spp: Option<u32>,
    /// Stop after about this many seconds of sampling (whole passes; at most --spp).
    #[arg(long, allow_negative_numbers = true)]
    pub time: Option<f64>,
    /// Seed (default: the scene's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Sample placement (default: the scene's `sampler.type`, itself `independent` by default).
    #[arg(long, value_enum)]
    pub sampler: Option<SamplerName>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Integrator (default: the scene's).
    #[arg(long, value_enum)]
    pub integrator: Option<IntegratorName>,
    /// Longest path in segments, Mitsuba's meaning: 1 emitters only, 2 direct light, -1 unbounded.
    #[arg(long, allow_negative_numbers = true)]
    pub max_depth: Option<i32>,
    /// Light sampling strategy (default: the scene's).
    #[arg(long, value_enum)]
    pub sampling: Option<SamplingName>,
    /// Image width in pixels (default: the scene's; the height follows the aspect unless --height).
    #[arg(long)]
    pub width: Option<u32>,
    /// Image height in pixels.
    #[arg(long)]
    pub height: Option<u32>,
    /// Also write the per-pixel standard error as an EXR layer `stderr` (read by `diff`:
    /// render both images to compare with it).
    #[arg(long)]
    pub stderr: bool,
    /// Replace output files even if they were not written by microscatter.
    #[arg(long)]
    pub force: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Print a JSON summary (spp, seconds, paths and rays per second) on standard output.
    #[arg(long)]
    pub json: bool,
    /// Transport the scene's `table` media spectrally: K passes, each with every table
    /// medium at one wavelength per channel (K equal-weight strata of the channel's
    /// band), pooled; surfaces and lights stay RGB. Costs K scene builds; the samples
    /// per pixel are split over the passes. Default: RGB (band-averaged coefficients),
    /// or what --auto chooses.
    #[arg(long, value_name = "K")]
    pub spectral_media: Option<u32>,
    /// Apply `microscatter advise`: the cheapest integrator, phase functions and energy
    /// compensation that keep every medium and material within --tolerance; what was
    /// chosen is printed and recorded in the EXR header (`microscatterAuto`).
    #[arg(long, conflicts_with = "integrator")]
    pub auto: bool,
    /// The relative error --auto may spend (default 0.05).
    #[arg(long, requires = "auto", allow_negative_numbers = true)]
    pub tolerance: Option<f64>,
    /// Random walks per channel and medium for --auto (default 50000, as `advise`).
    #[arg(long, requires = "auto")]
    pub walks: Option<u64>,
}

/// Refuse to replace an image that microscatter did not write.
fn check_image_overwrite(path: &Path, force: bool) -> CliResult {
    if force || !path.exists() {
        return Ok(());
    }
    let ours = match path.extension().and_then(|e| e.to_str()) {
        Some("exr") => exr::meta::MetaData::read_from_file(path, false)
            .ok()
            .and_then(|m| {
                m.headers.first().and_then(|h| {
                    h.own_attributes
                        .software_name
                        .as_ref()
                        .map(|s| s.to_string().starts_with("microscatter"))
                })
            })
            .unwrap_or(false),
        Some("png") => std::fs::read(path)
            .map(|b| b.windows(12).any(|w| w == b"microscatter"))
            .unwrap_or(false),
        _ => false,
    };
    if ours {
        Ok(())
    } else {
        Err(format!(
            "{} exists and was not written by microscatter; not overwriting it (use --force)",
            path.display()
        ))
    }
}

/// Write with `write` to a temporary file beside `path`, then rename it into place.
fn write_atomically(path: &Path, write: impl FnOnce(&Path) -> Result<(), String>) -> CliResult {
    let name = path
        .file_name()
        .ok_or_else(|| format!("{}: not a file name", path.display()))?
        .to_string_lossy()
        .to_string();
    // Keep the extension last: the image writers pick the format by it.
    let tmp = path.with_file_name(format!(
        ".{name}.partial-{}.{}",
        std::process::id(),
        path.extension().and_then(|e| e.to_str()).unwrap_or("tmp")
    ));
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| format!("creating {}: {e}", dir.display()))?;
    }
    if let Err(e) = write(&tmp) {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        format!("renaming {} to {}: {e}", tmp.display(), path.display())
    })
}

pub fn run(args: RenderArgs) -> CliResult {
    if args.out.is_none() && args.png.is_none() {
        return Err("nothing to write: give --out IMAGE.exr and/or --png IMAGE.png".into());
    }
    for p in [&args.out, &args.png].into_iter().flatten() {
        check_image_overwrite(p, args.force)?;
    }
    let loaded = load_description(&args.scene).map_err(|e| e.to_string())?;
    for w in &loaded.warnings {
        eprintln!("warning: {w}");
    }
    let mut desc = loaded.description;

    // Command-line overrides.
    if let Some(name) = args.integrator {
        let settings = desc.integrator.settings().clone();
        desc.integrator = match name {
            IntegratorName::Path => IntegratorDescription::Path(settings),
            IntegratorName::Volpath => IntegratorDescription::Volpath(settings),
            IntegratorName::Volpathmis => IntegratorDescription::Volpathmis(settings),
            IntegratorName::VolpathReference => IntegratorDescription::VolpathReference(settings),
            IntegratorName::Dipole => IntegratorDescription::Dipole(settings.into()),
            IntegratorName::BetterDipole => IntegratorDescription::BetterDipole(settings.into()),
            IntegratorName::DirectionalDipole => {
                IntegratorDescription::DirectionalDipole(settings.into())
            }
        };
    }
    if let Some(d) = args.max_depth {
        desc.integrator.settings_mut().max_depth = d;
    }
    if let Some(s) = args.sampling {
        desc.integrator.settings_mut().sampling = match s {
            SamplingName::Mis => LightSampling::Mis,
            SamplingName::Bsdf => LightSampling::Bsdf,
        };
    }
    if let Some(spp) = args.spp {
        desc.sampler.spp = spp;
    }
    if let Some(seed) = args.seed {
        desc.sampler.seed = seed;
    }
    if let Some(s) = args.sampler {
        desc.sampler.kind = match s {
            SamplerName::Independent => SamplerKind::Independent,
            SamplerName::Sobol => SamplerKind::Sobol,
        };
    }
    let CameraDescription::Perspective { width, height, .. } = &mut desc.camera;
    match (args.width, args.height) {
        (Some(w), Some(h)) => (*width, *height) = (w, h),
        (Some(w), None) => {
            *height = ((w as f64 * *height as f64 / *width as f64).round() as u32).max(1);
            *width = w;
        }
        (None, Some(h)) => {
            *width = ((h as f64 * *width as f64 / *height as f64).round() as u32).max(1);
            *height = h;
        }
        (None, None) => {}
    }
    let mut spectral = args.spectral_media;
    if spectral == Some(0) {
        return Err("--spectral-media: 0 must be at least 1".into());
    }
    let auto = if args.auto {
        let choice = super::advise::auto_apply(
            &args.scene,
            &mut desc,
            &loaded.base_dir,
            args.tolerance.unwrap_or(0.05),
            args.walks,
            args.quiet || args.json,
        )?;
        if !args.json {
            eprintln!("{}", choice.summary);
        }
        if spectral.is_none() {
            spectral = choice.spectral_passes;
        }
        Some(choice.summary)
    } else {
        None
    };
    if args.stderr && desc.sampler.kind == SamplerKind::Sobol {
        eprintln!(
            "warning: --stderr with the sobol sampler: the per-pixel sample variance \
             over-states the error of a low-discrepancy render (use --sampler independent \
             for standard errors and diff z-scores)"
        );
    }
    let time_budget = match args.time {
        Some(t) if t.is_finite() && t > 0.0 => Some(Duration::from_secs_f64(t)),
        Some(t) => return Err(format!("--time: {t} must be a positive number of seconds")),
        None => None,
    };
    if spectral.is_some() && time_budget.is_some() {
        return Err(
            "--time with a spectral render: the budget cannot be split over its passes; give --spp"
                .into(),
        );
    }

    let scene =
        Scene::build(&desc, &loaded.base_dir).map_err(|e| e.in_file(&args.scene).to_string())?;
    for w in &scene.warnings {
        eprintln!("warning: {w}");
    }
    let settings = RenderSettings {
        spp: if time_budget.is_some() && args.spp.is_none() {
            u32::MAX / 2
        } else {
            desc.sampler.spp
        },
        seed: desc.sampler.seed,
        sampler: desc.sampler.kind,
        time_budget,
        progress: !args.quiet && !args.json,
    };
    let run = || match spectral {
        Some(k) if k > 1 => render_spectral_media(&desc, &loaded.base_dir, &settings, k),
        _ => render(&scene, &settings),
    };
    let output = match args.threads {
        Some(0) => return Err("--threads: 0 must be at least 1".into()),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| format!("--threads {n}: {e}"))?
            .install(run),
        None => run(),
    }
    .map_err(|e| e.to_string())?;
    if output.film.non_finite_samples() > 0 {
        eprintln!(
            "warning: {} samples were NaN or infinite and counted as 0 (an integrator bug; please report it with the scene)",
            output.film.non_finite_samples()
        );
    }

    let info = RenderInfo {
        spp: output.spp,
        seconds: output.seconds,
        integrator: format!(
            "{} (max_depth {}, {:?})",
            scene.integrator.name(),
            scene.integrator.settings().max_depth,
            scene.integrator.settings().sampling
        ),
        seed: desc.sampler.seed,
        sampler: desc.sampler.kind.name().to_string(),
        scene: args.scene.display().to_string(),
        auto: auto.clone(),
        color: match spectral {
            Some(k) if k > 1 => format!(
                "spectral media: {k} wavelengths per channel (equal-weight strata of each RGB band); surfaces and lights RGB"
            ),
            _ => "rgb".to_string(),
        },
    };
    if let Some(out) = &args.out {
        write_atomically(out, |tmp| output.film.write_exr(tmp, &info, args.stderr))?;
    }
    if let Some(png) = &args.png {
        write_atomically(png, |tmp| output.film.write_png(tmp, args.exposure))?;
    }
    // The pool the render ran on, not the global one `rayon::current_num_threads`
    // sees here.
    let threads = args.threads.unwrap_or_else(rayon::current_num_threads);
    report(&args, threads, &scene, &output, auto.as_deref());
    Ok(())
}

fn report(
    args: &RenderArgs,
    threads: usize,
    scene: &Scene,
    output: &RenderOutput,
    auto: Option<&str>,
) {
    let b = output.film.bounds();
    let rays = output.stats.rays + output.stats.shadow_rays;
    if args.json {
        let summary = serde_json::json!({
            "scene": args.scene.display().to_string(),
            "width": b.width,
            "height": b.height,
            "spp": output.spp,
            "seconds": output.seconds,
            "threads": threads,
            "integrator": scene.integrator.name(),
            "max_depth": scene.integrator.settings().max_depth,
            "paths_per_second": output.paths_per_second(),
            "rays": output.stats.rays,
            "shadow_rays": output.stats.shadow_rays,
            "rays_per_second": rays as f64 / output.seconds,
            "out": args.out.as_ref().map(|p| p.display().to_string()),
            "png": args.png.as_ref().map(|p| p.display().to_string()),
            "auto": auto,
        });
        println!("{}", serde_json::to_string_pretty(&summary).expect("json"));
    } else {
        eprintln!(
            "rendered {}x{} at {} spp in {:.2} s: {:.2} M paths/s, {:.2} M rays/s ({} closest-hit, {} shadow)",
            b.width,
            b.height,
            output.spp,
            output.seconds,
            output.paths_per_second() * 1e-6,
            rays as f64 / output.seconds * 1e-6,
            output.stats.rays,
            output.stats.shadow_rays
        );
    }
}
