//! Speed against accuracy of the volumetric integrators: `microscatter plot
//! volumetric-convergence` writes `render_fog_speed_accuracy.{svg,png}`.
//!
//! The scene is the bundled Cornell box in dense fog (`cornell_box_fog.json`, the fog
//! table's Mie phase function), shrunk to a small image so the study takes minutes.
//! The reference is `volpath` at many samples per pixel, rendered as two halves with
//! different seeds; every estimator is rendered at a sweep of spp with another seed,
//! timed, and scored by the relative MSE against the reference with the reference's own
//! noise removed, `(mean((img - ref)^2) - var_ref) / mean(ref)^2`, `var_ref =
//! mean((ref_a - ref_b)^2) / 4` (the estimator `benches/mitsuba` uses). For an unbiased
//! estimator the points fall on a line of slope -1 (MSE proportional to 1 / time); the
//! lower the line, the faster the estimator reaches a given error.

use std::path::{Path, PathBuf};

use microscatter::plot::{Chart, LegendPosition, Scale, Series};
use microscatter_render::render::{render, RenderSettings};
use microscatter_render::scene::{
    load_description, CameraDescription, IntegratorDescription, SamplerKind, Scene,
    SceneDescription,
};

/// One estimator of the study.
struct Estimator {
    name: &'static str,
    /// Sets the integrator on the description.
    set: fn(&mut SceneDescription),
}

fn volpath(desc: &mut SceneDescription) {
    let s = desc.integrator.settings().clone();
    desc.integrator = IntegratorDescription::Volpath(s);
}

fn volpath_equiangular(desc: &mut SceneDescription) {
    let mut s = desc.integrator.settings().clone();
    s.equiangular = true;
    desc.integrator = IntegratorDescription::Volpath(s);
}

fn reference(desc: &mut SceneDescription) {
    let s = desc.integrator.settings().clone();
    desc.integrator = IntegratorDescription::VolpathReference(s);
}

fn volpath_sobol(desc: &mut SceneDescription) {
    volpath(desc);
    desc.sampler.kind = SamplerKind::Sobol;
}

const ESTIMATORS: [Estimator; 4] = [
    Estimator {
        name: "volpath (NEE + MIS)",
        set: volpath,
    },
    Estimator {
        name: "volpath, sobol sampler",
        set: volpath_sobol,
    },
    Estimator {
        name: "volpath with equiangular sampling",
        set: volpath_equiangular,
    },
    Estimator {
        name: "volpath_reference (no NEE, delta tracking)",
        set: reference,
    },
];

/// Render `desc` (after `set`) at `spp` with `seed`: the pixels and the seconds.
fn run(
    base: &SceneDescription,
    base_dir: &Path,
    set: fn(&mut SceneDescription),
    spp: u32,
    seed: u64,
) -> Result<(Vec<[f64; 3]>, f64), String> {
    let mut desc = base.clone();
    set(&mut desc);
    let scene = Scene::build(&desc, base_dir).map_err(|e| e.to_string())?;
    let out = render(
        &scene,
        &RenderSettings {
            spp,
            seed,
            sampler: desc.sampler.kind,
            time_budget: None,
            progress: false,
        },
    )
    .map_err(|e| e.to_string())?;
    Ok((out.film.pixels(), out.seconds))
}

/// The relative MSE of `img` against `reference` with the reference's variance
/// `var_ref` removed (floored at a tiny positive value for the log axis).
fn rel_mse(img: &[[f64; 3]], reference: &[[f64; 3]], var_ref: f64, mean_ref: f64) -> f64 {
    let n = (3 * img.len()) as f64;
    let mse: f64 = img
        .iter()
        .zip(reference)
        .flat_map(|(a, b)| (0..3).map(move |c| (a[c] - b[c]).powi(2)))
        .sum::<f64>()
        / n;
    ((mse - var_ref) / (mean_ref * mean_ref)).max(1e-12)
}

/// Run the study and write the chart into `out`.
pub fn volumetric_convergence_chart(out: &Path, quick: bool) -> Result<Vec<PathBuf>, String> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell_box_fog.json");
    let loaded = load_description(&path).map_err(|e| e.to_string())?;
    let mut base = loaded.description;
    let (size, reference_spp, sweep): (u32, u32, &[u32]) = if quick {
        (24, 256, &[2, 8, 32])
    } else {
        (48, 4096, &[4, 16, 64, 256])
    };
    let CameraDescription::Perspective { width, height, .. } = &mut base.camera;
    (*width, *height) = (size, size);

    let bar = super::plot::progress(2 + ESTIMATORS.len() * sweep.len(), "volumetric study");
    let (ref_a, _) = run(
        &base,
        &loaded.base_dir,
        volpath,
        reference_spp / 2,
        1_000_003,
    )?;
    bar.inc(1);
    let (ref_b, _) = run(
        &base,
        &loaded.base_dir,
        volpath,
        reference_spp / 2,
        2_000_003,
    )?;
    bar.inc(1);
    let reference: Vec<[f64; 3]> = ref_a
        .iter()
        .zip(&ref_b)
        .map(|(a, b)| std::array::from_fn(|c| 0.5 * (a[c] + b[c])))
        .collect();
    let n = (3 * reference.len()) as f64;
    let mean_ref = reference.iter().flatten().sum::<f64>() / n;
    let var_ref = ref_a
        .iter()
        .zip(&ref_b)
        .flat_map(|(a, b)| (0..3).map(move |c| (a[c] - b[c]).powi(2)))
        .sum::<f64>()
        / n
        / 4.0;

    let mut series = Vec::new();
    for e in &ESTIMATORS {
        let mut points = Vec::new();
        let mut labels = Vec::new();
        for &spp in sweep {
            let (img, seconds) = run(&base, &loaded.base_dir, e.set, spp, 7)?;
            points.push((seconds, rel_mse(&img, &reference, var_ref, mean_ref)));
            labels.push(format!("{spp} spp"));
            bar.inc(1);
        }
        series.push(Series::line_points(e.name, points).point_labels(labels));
    }
    bar.finish_and_clear();
    let chart = Chart::new(format!(
        "Cornell box in dense fog (Mie phase function), {size} x {size} pixels: error against time"
    ))
    .x_label(format!(
        "render time (s, {} threads)",
        rayon::current_num_threads()
    ))
    .y_label(format!(
        "relative MSE against volpath at {reference_spp} spp (its noise removed)"
    ))
    .x_scale(Scale::Log10)
    .y_scale(Scale::Log10)
    .extend_series(series)
    .legend(LegendPosition::OutsideRight)
    .size(1400, 760);
    let saved = chart
        .save(out, "render_fog_speed_accuracy")
        .map_err(|e| e.to_string())?;
    Ok(vec![saved.svg, saved.png])
}
