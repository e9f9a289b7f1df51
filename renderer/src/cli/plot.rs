//! `microscatter plot`: write charts (SVG and PNG).
//!
//! ```text
//! microscatter plot mie-convergence | mie-phase | medium-convergence | brdf | microgeometry [--out DIR] [--quick]
//! microscatter plot phase TABLE.json [--out DIR]
//! microscatter plot all [TABLE.json] [--out DIR] [--quick]
//! microscatter plot diffusion [--out DIR] [--quick]
//! ```

use std::path::{Path, PathBuf};
use std::time::Duration;

use clap::{Args, ValueEnum};
use glam::DVec3;
use indicatif::{ProgressBar, ProgressStyle};
use num_complex::Complex64;
use rayon::prelude::*;

use microscatter::bsdf::{Bsdf, CompensatedConductor, RoughConductor};
use microscatter::diffusion::study::{
    diffusion_study, time_models, DiffusionStudy, ModelError, StudyOptions, StudyPoint,
};
use microscatter::diffusion::ModelKind;
use microscatter::fresnel::Fresnel;

use microscatter::medium::presets;
use microscatter::medium::study::{
    size_integration_study, wavelength_grid_study, Errors, GridStudyOptions, SizeIntegrationPoint,
    SizeIntegrationStudy, SizeMethod, SizeStudyOptions, WavelengthGridStudy,
};
use microscatter::medium::table::compute;
use microscatter::medium::{MediumTable, SizeIntegration};
use microscatter::microfacet::{average_albedo, directional_albedo, Masking, Ndf};
use microscatter::mie::mie;
use microscatter::mie::reference::{reference_set, ReferenceCase, ReferenceSet};
use microscatter::mie::study::{convergence, measure, METHODS};
use microscatter::phase::{HenyeyGreenstein, PhaseFunction};
use microscatter::plot::palette::{
    BLACK, BLUE, BLUISH_GREEN, ORANGE, REDDISH_PURPLE, SKY_BLUE, VERMILLION,
};
use microscatter::plot::{
    Chart, Figure, LegendPosition, Marker, PolarChart, RGBColor, Scale, Series,
};
use microscatter::quadrature::gauss_legendre;

use super::medium::read_table;
use super::CliResult;

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Which {
    /// Error of Q_ext and S against the number of terms; time against error per method.
    MieConvergence,
    /// Phase functions and polarisation of a few spheres.
    MiePhase,
    /// Phase function (log and polar) and coefficient spectra of the medium table TABLE.
    Phase,
    /// Medium tables: error against time for the size integration and the wavelength
    /// grid (whole milk).
    MediumConvergence,
    /// BRDF lobes of rough gold (GGX), the directional albedo of rough conductors with
    /// and without energy compensation (GGX, Beckmann), and the microgeometry charts.
    Brdf,
    /// BRDFs from microgeometry: a random Beckmann surface measured by tracing every
    /// bounce against Smith theory and Kulla-Conty, and error against rays per cell and
    /// time.
    Microgeometry,
    /// The volumetric integrators on the Cornell box in fog: relative MSE against
    /// render time (a few minutes; not part of `all`).
    VolumetricConvergence,
    /// Error of the diffusion BSSRDF models against a random walk, against albedo and
    /// slab thickness (about 30 s; not part of `all`).
    Diffusion,
    /// The advisor's phase and colour criteria for every named medium against the
    /// slab thickness (about two minutes; not part of `all`).
    Advisor,
    /// Every chart (the medium charts of TABLE, or of the milk preset without one);
    /// `volumetric-convergence`, `diffusion` and `advisor` excepted.
    All,
    /// The atlas: every chart this program draws, `all` plus `volumetric-convergence`,
    /// `diffusion` and `advisor` (several minutes). The charts of the side-by-side comparisons with
    /// Mitsuba come from the scripts in `benches/` (`plots/README.md` lists both).
    Atlas,
}

#[derive(Args)]
#[command(after_help = "Examples:
  microscatter plot all --out plots/
  microscatter medium --preset milk --out milk.json && microscatter plot phase milk.json --out plots/
  microscatter plot medium-convergence --quick
  microscatter plot brdf --out plots/
  microscatter plot atlas --out plots/

`plot phase TABLE` writes medium_<name>_phase.{svg,png} and medium_<name>_spectra.{svg,png},
<name> being the table's name; `medium-convergence` writes medium_speed_accuracy.{svg,png};
`brdf` writes brdf_lobes.{svg,png}, brdf_albedo.{svg,png} and the microgeometry charts;
`microgeometry` writes only brdf_microgeometry{,_surfaces,_speed_accuracy}.{svg,png};
`volumetric-convergence` writes render_fog_speed_accuracy.{svg,png};
`diffusion` writes diffusion_error.{svg,png}; `advisor` writes advisor_criteria.{svg,png};
`atlas` writes all of them.
Existing files are overwritten only if microscatter wrote them.")]
pub struct PlotArgs {
    /// Which chart(s) to write.
    #[arg(value_enum)]
    which: Which,
    /// A medium table (JSON written by `microscatter medium`): required by `phase`,
    /// optional for `all`.
    table: Option<PathBuf>,
    /// Output directory (created if missing).
    #[arg(long, default_value = "plots")]
    out: PathBuf,
    /// Shorter timing runs and smaller studies (noisier times, same kind of chart).
    #[arg(long)]
    quick: bool,
}

pub fn run(args: PlotArgs) -> CliResult {
    let table = match (&args.table, args.which) {
        (None, Which::Phase) => {
            return Err(
                "`plot phase` needs a medium table: microscatter plot phase TABLE.json \
                 (write one with `microscatter medium --preset milk --out milk.json`)"
                    .to_string(),
            )
        }
        (Some(path), Which::Phase | Which::All | Which::Atlas) => Some(read_table(path)?),
        (Some(path), _) => {
            return Err(format!(
                "{}: a TABLE applies only to `plot phase`, `plot all` and `plot atlas`",
                path.display()
            ))
        }
        (None, _) => None,
    };
    write_charts_for(
        args.which,
        table.as_ref(),
        &args.out,
        args.quick,
        &reference_set(),
    )
    .map(|written| {
        for path in written {
            println!("wrote {}", path.display());
        }
    })
}

/// Write the chosen charts into `out`; returns the files written. `Which::All` draws
/// the medium charts of the milk preset (computed here, a fraction of a second);
/// `Which::Phase` needs a table (see [`write_medium_charts`]).
pub fn write_charts(
    which: Which,
    out: &Path,
    quick: bool,
    set: &ReferenceSet,
) -> Result<Vec<PathBuf>, String> {
    write_charts_for(which, None, out, quick, set)
}

fn write_charts_for(
    which: Which,
    table: Option<&MediumTable>,
    out: &Path,
    quick: bool,
    set: &ReferenceSet,
) -> Result<Vec<PathBuf>, String> {
    std::fs::create_dir_all(out)
        .map_err(|e| format!("creating output directory {}: {e}", out.display()))?;
    if which == Which::Atlas {
        let mut written = write_charts_for(Which::All, table, out, quick, set)?;
        for more in [
            Which::VolumetricConvergence,
            Which::Diffusion,
            Which::Advisor,
        ] {
            written.extend(write_charts_for(more, None, out, quick, set)?);
        }
        return Ok(written);
    }
    let mut written = Vec::new();
    if which == Which::Advisor {
        written.extend(super::advisor_charts::advisor_criteria_chart(out, quick)?);
    }
    if matches!(which, Which::MieConvergence | Which::All) {
        written.extend(mie_convergence_chart(set, out)?);
        written.extend(mie_speed_accuracy_chart(set, out, quick)?);
    }
    if matches!(which, Which::MiePhase | Which::All) {
        written.extend(mie_phase_chart(out)?);
    }
    if matches!(which, Which::Phase | Which::All) {
        match table {
            Some(t) => written.extend(write_medium_charts(t, out)?),
            None if which == Which::All => {
                let milk = default_milk_table()?;
                written.extend(write_medium_charts(&milk, out)?);
            }
            None => return Err("`plot phase` needs a medium table".to_string()),
        }
    }
    if matches!(which, Which::MediumConvergence | Which::All) {
        written.extend(medium_speed_accuracy_chart(out, quick)?);
    }
    if matches!(which, Which::Brdf | Which::All) {
        written.extend(write_brdf_charts(out, quick)?);
    }
    if matches!(which, Which::Brdf | Which::Microgeometry | Which::All) {
        written.extend(super::microgeometry::write_microgeometry_charts(
            out, quick,
        )?);
    }
    if which == Which::Diffusion {
        written.extend(diffusion_error_chart(out, quick)?);
    }
    if which == Which::VolumetricConvergence {
        written.extend(super::render_charts::volumetric_convergence_chart(
            out, quick,
        )?);
    }
    Ok(written)
}

/// The whole-milk preset (3.5 % fat, 3.4 % protein, 20 MPa) at its default grid.
fn default_milk_table() -> Result<MediumTable, String> {
    let mut config = presets::milk(3.5, 3.4, 20.0).map_err(|e| format!("milk preset: {e}"))?;
    // The name of the committed table (tables/milk_whole.json), so its charts match.
    config.name = "milk_whole".to_string();
    compute(config, &|_, _| {}).map_err(|e| format!("milk preset: {e}"))
}

pub(super) fn progress(len: usize, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len as u64);
    bar.set_style(
        ProgressStyle::with_template("{msg:28} [{bar:30}] {pos}/{len} {elapsed}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_message(what.to_string());
    bar
}

fn find<'a>(set: &'a ReferenceSet, name: &str) -> Result<&'a ReferenceCase, String> {
    set.cases.iter().find(|c| c.name == name).ok_or_else(|| {
        format!("reference case {name} is missing from tests/data/mie_reference.json")
    })
}

/// Cases of the convergence chart: water-like m = 1.33 + 1e-5i (MIEV0 cases 9-11 and
/// x = 1000) and the benchmark index at x = 10.
const CONVERGENCE_CASES: [&str; 5] = [
    "wiscombe_du_m1.33+1e-05i_x1",
    "benchmark_m1.5+0.01i_x10",
    "wiscombe_du_m1.33+1e-05i_x100",
    "wiscombe_du_m1.33+1e-05i_x1000",
    "wiscombe_du_m1.33+1e-05i_x10000",
];

/// Errors below this are drawn at it (an exact 0 has no place on a log axis).
const ERROR_FLOOR: f64 = 1e-17;

fn label(case: &ReferenceCase) -> String {
    let m = case.m();
    format!("x = {}, m = {}{:+}i", case.x, m.re, m.im)
}

fn mie_convergence_chart(set: &ReferenceSet, out: &Path) -> Result<Vec<PathBuf>, String> {
    let bar = progress(CONVERGENCE_CASES.len(), "convergence in N");
    let (mut q_series, mut s_series) = (Vec::new(), Vec::new());
    for name in CONVERGENCE_CASES {
        let case = find(set, name)?;
        let points = convergence(case, -2.0, 9.0);
        let floor = |e: f64| e.max(ERROR_FLOOR);
        q_series.push(Series::line_points(
            label(case),
            points.iter().map(|p| (p.c, floor(p.qext_error))),
        ));
        s_series.push(Series::line_points(
            label(case),
            points.iter().map(|p| (p.c, floor(p.s_error))),
        ));
        bar.inc(1);
    }
    bar.finish_and_clear();
    let panel = |title: &str, y: &str, series: Vec<Series>, legend: LegendPosition| {
        Chart::new(title)
            .x_label("(N - x) / x^(1/3): number of terms N on Wiscombe's scale")
            .y_label(y)
            .y_scale(Scale::Log10)
            .y_range(1e-17, 10.0)
            .extend_series(series)
            .vline(4.05, "Wiscombe N")
            .vline(7.0, "default ceiling")
            .hline(1e-13, "1e-13")
            .legend(legend)
    };
    let figure = Figure::pair(
        panel(
            "Q_ext",
            "relative error of Q_ext vs 50-digit reference",
            q_series,
            LegendPosition::LowerLeft,
        ),
        panel(
            "S1, S2 (worst angle; colours as left)",
            "error of S / max(|S|, x sqrt(Q_sca)/2)",
            s_series,
            LegendPosition::Hidden,
        ),
    )
    .title("Lorenz-Mie series: error against the number of terms (errors < 1e-17 drawn at 1e-17)");
    let saved = figure
        .save(out, "mie_convergence")
        .map_err(|e| e.to_string())?;
    Ok(vec![saved.svg, saved.png])
}

/// Cases of the speed-against-accuracy chart: m = 1.33 + 1e-5i from x = 1 to 1e4.
const SPEED_CASES: [&str; 4] = [
    "wiscombe_du_m1.33+1e-05i_x1",
    "wiscombe_du_m1.33+1e-05i_x100",
    "wiscombe_du_m1.33+1e-05i_x1000",
    "wiscombe_du_m1.33+1e-05i_x10000",
];

fn mie_speed_accuracy_chart(
    set: &ReferenceSet,
    out: &Path,
    quick: bool,
) -> Result<Vec<PathBuf>, String> {
    let min_time = if quick {
        Duration::from_millis(5)
    } else {
        Duration::from_millis(60)
    };
    let cases: Vec<&ReferenceCase> = SPEED_CASES
        .iter()
        .map(|n| find(set, n))
        .collect::<Result<_, _>>()?;
    let bar = progress(METHODS.len() * cases.len(), "speed against accuracy");
    let mut series = Vec::new();
    for method in &METHODS {
        let mut pts = Vec::new();
        let mut labels = Vec::new();
        for case in &cases {
            let p = measure(method, case, min_time);
            pts.push((p.seconds * 1e6, p.q_error.max(ERROR_FLOOR)));
            labels.push(format!("x={}", case.x));
            bar.inc(1);
        }
        series.push(Series::line_points(method.name, pts).point_labels(labels));
    }
    bar.finish_and_clear();
    let chart =
        Chart::new("Lorenz-Mie efficiencies: time against error, m = 1.33 + 1e-5i, x = 1 ... 1e4")
            .x_label("time per sphere (µs, one thread)")
            .y_label("worst relative error of Q_ext, Q_sca, Q_abs, g")
            .x_scale(Scale::Log10)
            .y_scale(Scale::Log10)
            .y_range(1e-17, 1.0)
            .extend_series(series)
            .hline(1e-13, "1e-13 aim")
            .hline(1e-10, "1e-10 target")
            .legend(LegendPosition::OutsideRight)
            .size(1400, 760);
    let saved = chart
        .save(out, "mie_speed_accuracy")
        .map_err(|e| e.to_string())?;
    Ok(vec![saved.svg, saved.png])
}

fn mie_phase_chart(out: &Path) -> Result<Vec<PathBuf>, String> {
    // A water droplet growing from Rayleigh to geometric optics, and an absorber.
    let spheres = [
        ("water, x = 0.5", Complex64::new(1.33, 0.0), 0.5),
        ("water, x = 5", Complex64::new(1.33, 0.0), 5.0),
        ("water, x = 50", Complex64::new(1.33, 0.0), 50.0),
        (
            "soot-like m = 1.75+0.44i, x = 5",
            Complex64::new(1.75, 0.44),
            5.0,
        ),
    ];
    let angles: Vec<f64> = (0..=1800).map(|i| i as f64 * 0.1).collect();
    let (mut phase, mut pol) = (Vec::new(), Vec::new());
    for (name, m, x) in spheres {
        let sphere = mie(m, x).map_err(|e| e.to_string())?;
        let g = sphere.efficiencies().g;
        let mu: Vec<f64> = angles.iter().map(|a| a.to_radians().cos()).collect();
        let mut amps = vec![Default::default(); mu.len()];
        sphere.amplitudes_into(&mu, &mut amps);
        let name = format!("{name} (g = {g:.3}, N = {})", sphere.n_terms());
        phase.push(Series::line(
            name.clone(),
            angles
                .iter()
                .zip(&amps)
                .map(|(a, s)| (*a, sphere.phase_from_amplitudes(s))),
        ));
        pol.push(Series::line(
            name,
            angles.iter().zip(&amps).map(|(a, s)| {
                let mm = s.mueller();
                (*a, -mm.s12 / mm.s11)
            }),
        ));
    }
    let figure = Figure::pair(
        Chart::new("Phase function p(θ), normalised over the sphere")
            .x_label("scattering angle θ (degrees)")
            .y_label("p(θ) (1/sr)")
            .y_scale(Scale::Log10)
            .x_range(0.0, 180.0)
            .x_tick_step(30.0)
            .extend_series(phase)
            .legend(LegendPosition::UpperRight),
        Chart::new("Degree of linear polarisation -S12/S11 (colours as left)")
            .x_label("scattering angle θ (degrees)")
            .y_label("-S12 / S11")
            .x_range(0.0, 180.0)
            .x_tick_step(30.0)
            .y_range(-1.0, 1.0)
            .extend_series(pol)
            .legend(LegendPosition::Hidden),
    )
    .title("Lorenz-Mie scattering by single spheres");
    let saved = figure
        .save(out, "mie_phase_functions")
        .map_err(|e| e.to_string())?;
    Ok(vec![saved.svg, saved.png])
}

/// A file-name-safe form of a table name: letters, digits, `.`, `-` and `_` kept,
/// anything else replaced by `_`.
fn file_safe(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '_') {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() || s.chars().all(|c| c == '.') {
        "medium".to_string()
    } else {
        s
    }
}

/// Indices of up to four wavelengths of the table, nearest to 450, 550, 650 and
/// 750 nm (all of them if the table has four or fewer), ascending.
fn phase_wavelengths(wavelengths_nm: &[f64]) -> Vec<usize> {
    if wavelengths_nm.len() <= 4 {
        return (0..wavelengths_nm.len()).collect();
    }
    let mut picked: Vec<usize> = [450.0, 550.0, 650.0, 750.0]
        .iter()
        .map(|&target: &f64| {
            (0..wavelengths_nm.len())
                .min_by(|&i, &j| {
                    (wavelengths_nm[i] - target)
                        .abs()
                        .total_cmp(&(wavelengths_nm[j] - target).abs())
                })
                .expect("non-empty")
        })
        .collect();
    picked.sort_unstable();
    picked.dedup();
    picked
}

/// Colours of the phase curves, short to long wavelengths.
const WAVELENGTH_COLOURS: [RGBColor; 4] = [BLUE, BLUISH_GREEN, ORANGE, VERMILLION];
/// Legend sample of "dashed: Henyey-Greenstein".
const GREY: RGBColor = RGBColor(0x55, 0x55, 0x55);

fn format_nm(w: f64) -> String {
    if (w - w.round()).abs() < 1e-9 {
        format!("{}", w.round())
    } else {
        format!("{w:.1}")
    }
}

/// Write the phase-function figure (`medium_<name>_phase`) and the spectra figure
/// (`medium_<name>_spectra`) of a medium table into `out`; returns the files written.
pub fn write_medium_charts(table: &MediumTable, out: &Path) -> Result<Vec<PathBuf>, String> {
    let stem = format!("medium_{}", file_safe(&table.name));
    let mut written = Vec::new();
    for (figure, suffix) in [
        (phase_figure(table)?, "phase"),
        (spectra_figure(table)?, "spectra"),
    ] {
        let saved = figure
            .save(out, &format!("{stem}_{suffix}"))
            .map_err(|e| e.to_string())?;
        written.push(saved.svg);
        written.push(saved.png);
    }
    Ok(written)
}

fn describe(table: &MediumTable) -> String {
    if table.description.is_empty() {
        table.name.clone()
    } else {
        table.description.clone()
    }
}

fn phase_figure(table: &MediumTable) -> Result<Figure, String> {
    let theta = &table.phase.theta_deg;
    let picked = phase_wavelengths(&table.wavelengths_nm);
    if picked.is_empty() {
        return Err(format!("table {}: no wavelengths", table.name));
    }
    let mut cartesian = Vec::new();
    let mut polar = Vec::new();
    let (mut p_min, mut p_max) = (f64::INFINITY, 0.0f64);
    for (k, &i) in picked.iter().enumerate() {
        let colour = WAVELENGTH_COLOURS[k % WAVELENGTH_COLOURS.len()];
        let p = table
            .phase
            .p_per_sr
            .get(i)
            .ok_or_else(|| format!("table {}: phase.p_per_sr has no row {i}", table.name))?;
        let hg_error = table
            .phase
            .hg_error
            .get(i)
            .ok_or_else(|| format!("table {}: phase.hg_error has no entry {i}", table.name))?;
        let g = table.g[i];
        let hg = HenyeyGreenstein::new(g).map_err(|e| {
            format!(
                "table {} at {} nm: {e}",
                table.name, table.wavelengths_nm[i]
            )
        })?;
        let hg_points: Vec<(f64, f64)> = theta
            .iter()
            .map(|&t| (t, hg.eval(t.to_radians().cos())))
            .collect();
        let mie_points: Vec<(f64, f64)> = theta.iter().copied().zip(p.iter().copied()).collect();
        for &(_, v) in mie_points.iter().chain(&hg_points) {
            if v > 0.0 {
                p_min = p_min.min(v);
                p_max = p_max.max(v);
            }
        }
        let name = format!(
            "λ = {} nm: g = {g:.3}, HG L1 error {:.2}",
            format_nm(table.wavelengths_nm[i]),
            hg_error.l1
        );
        cartesian.push(Series::line(name, mie_points.clone()).colour(colour));
        cartesian.push(
            Series::line("", hg_points.clone())
                .dashed()
                .colour(colour)
                .line_width(1.5),
        );
        polar.push(Series::line("", mie_points).colour(colour));
        polar.push(
            Series::line("", hg_points)
                .dashed()
                .colour(colour)
                .line_width(1.5),
        );
    }
    if !(p_min.is_finite() && p_max > p_min) {
        return Err(format!(
            "table {}: the phase function has no positive range to plot",
            table.name
        ));
    }
    cartesian.push(
        Series::line("dashed: Henyey-Greenstein, same g", [])
            .dashed()
            .colour(GREY),
    );
    let isotropic = 1.0 / (4.0 * std::f64::consts::PI);
    let left = Chart::new("p(θ) per steradian, with Henyey-Greenstein of the same g")
        .x_label("scattering angle θ (degrees)")
        .y_label("p(θ) (1/sr)")
        .y_scale(Scale::Log10)
        .x_range(0.0, 180.0)
        .x_tick_step(30.0)
        .extend_series(cartesian)
        .hline(isotropic, "isotropic 1/4π")
        .legend(LegendPosition::UpperRight);
    let centre = p_min / 2.0;
    let right = PolarChart::new("Polar view (colours as left; light travels to the right)")
        .radius_label(format!(
            "rings: p(θ) in 1/sr; radius = log10(p / {}) ",
            microscatter::plot::format_number(
                centre,
                microscatter::plot::ExponentStyle::Superscript
            )
        ))
        .radius_scale(Scale::Log10)
        .radius_range(centre, p_max * 1.05)
        .mirror(true)
        .extend_series(polar)
        .ring(isotropic, "isotropic")
        .legend(LegendPosition::Hidden);
    Ok(Figure::pair(left, right)
        .panel_size(820, 640)
        .title(format!("{}: phase function", describe(table))))
}

fn spectra_figure(table: &MediumTable) -> Result<Figure, String> {
    let w = &table.wavelengths_nm;
    let n = w.len();
    for (field, len) in [
        ("sigma_s_per_mm", table.sigma_s_per_mm.len()),
        ("sigma_a_per_mm", table.sigma_a_per_mm.len()),
        ("g", table.g.len()),
        ("sigma_s_reduced_per_mm", table.sigma_s_reduced_per_mm.len()),
        ("host_sigma_a_per_mm", table.host_sigma_a_per_mm.len()),
    ] {
        if len != n {
            return Err(format!(
                "table {}: {field} has {len} values for {n} wavelengths",
                table.name
            ));
        }
    }
    let several = table.constituents.len() > 1;
    let constituent_colours = [BLUE, VERMILLION, BLUISH_GREEN, REDDISH_PURPLE, ORANGE];
    let line = |name: &str, ys: &[f64], colour: RGBColor| {
        Series::line(name, w.iter().copied().zip(ys.iter().copied())).colour(colour)
    };
    let total_name = if several { "medium (total)" } else { "medium" };
    let centres = table.rgb.band_centres_nm;
    let rgb = |values: [f64; 3]| {
        Series::scatter("RGB bands (R, G, B)", centres.iter().copied().zip(values))
            .marker(Marker::Diamond)
            .colour(BLACK)
            .marker_size(12.0)
            .point_labels(["R", "G", "B"])
    };
    let per_constituent =
        |f: &dyn Fn(&microscatter::medium::table::ConstituentTable) -> Vec<f64>, suffix: &str| {
            if !several {
                return Vec::new();
            }
            table
                .constituents
                .iter()
                .enumerate()
                .map(|(k, c)| {
                    line(
                        &format!("{}{suffix}", c.name),
                        &f(c),
                        constituent_colours[k % constituent_colours.len()],
                    )
                })
                .collect::<Vec<_>>()
        };
    let panel = |title: &str, y: &str, scale: Scale, legend: LegendPosition| {
        Chart::new(title)
            .x_label("wavelength λ (nm)")
            .y_label(y)
            .y_scale(scale)
            .legend(legend)
    };
    let sigma_s = panel(
        "Scattering coefficient",
        "σ_s (mm⁻¹)",
        Scale::Log10,
        LegendPosition::Auto,
    )
    .series(line(total_name, &table.sigma_s_per_mm, BLACK).line_width(2.5))
    .extend_series(per_constituent(&|c| c.sigma_s_per_mm.clone(), ""))
    .series(rgb(table.rgb.sigma_s_per_mm));

    // Particle absorption N <C_abs> (may be negative in an absorbing host: the
    // particles displace absorbing host; such points are not drawn on the log axis, and
    // a constituent whose term is nowhere positive is left out).
    let absorption = |c: &microscatter::medium::table::ConstituentTable| -> Vec<f64> {
        c.c_abs_um2
            .iter()
            .map(|a| a * c.number_density_per_um3 * 1e3)
            .collect()
    };
    let mut sigma_a = panel(
        "Absorption coefficient (particle terms where > 0)",
        "σ_a (mm⁻¹)",
        Scale::Log10,
        LegendPosition::Auto,
    )
    .series(line(total_name, &table.sigma_a_per_mm, BLACK).line_width(2.5));
    let host_absorbs = table.host_sigma_a_per_mm.iter().any(|&v| v > 0.0);
    if host_absorbs {
        sigma_a = sigma_a.series(line("host", &table.host_sigma_a_per_mm, SKY_BLUE).dashed());
    }
    // With one constituent in a clear host the particle term is the total: not drawn.
    let particle_terms: Vec<Series> = table
        .constituents
        .iter()
        .enumerate()
        .filter(|_| several || host_absorbs)
        .filter(|(_, c)| absorption(c).iter().any(|&v| v > 0.0))
        .map(|(k, c)| {
            let s = line(
                &format!("{}: N<C_abs>", c.name),
                &absorption(c),
                constituent_colours[k % constituent_colours.len()],
            );
            if several {
                s
            } else {
                s.dotted()
            }
        })
        .collect();
    let sigma_a = sigma_a
        .extend_series(particle_terms)
        .series(rgb(table.rgb.sigma_a_per_mm));

    let as_above = if several { " (colours as above)" } else { "" };
    let reduced = panel(
        &format!("Reduced scattering σ_s' = σ_s (1 - g){as_above}"),
        "σ_s' (mm⁻¹)",
        Scale::Log10,
        LegendPosition::Hidden,
    )
    .series(line(total_name, &table.sigma_s_reduced_per_mm, BLACK).line_width(2.5))
    .extend_series(per_constituent(
        &|c| {
            c.sigma_s_per_mm
                .iter()
                .zip(&c.g)
                .map(|(s, g)| s * (1.0 - g))
                .collect()
        },
        "",
    ))
    .series(rgb(table.rgb.sigma_s_reduced_per_mm));

    let g = panel(
        &format!("Asymmetry parameter g, mean cos θ{as_above}"),
        "g",
        Scale::Linear,
        LegendPosition::Hidden,
    )
    .series(line(total_name, &table.g, BLACK).line_width(2.5))
    .extend_series(per_constituent(&|c| c.g.clone(), ""))
    .series(rgb(table.rgb.g));
    Ok(Figure::new(2)
        .panel(sigma_s)
        .panel(sigma_a)
        .panel(reduced)
        .panel(g)
        .panel_size(820, 560)
        .title(format!(
            "{}: coefficients against wavelength ({} wavelengths)",
            describe(table),
            n
        )))
}

/// Errors below this are drawn at it (an exact 0 has no place on a log axis).
const MEDIUM_ERROR_FLOOR: f64 = 1e-16;

/// Measure the speed against accuracy of medium tables (size integration and
/// wavelength grid, see `microscatter::medium::study`) for whole milk, and in the full
/// run also the size integration of the fog preset; print the numbers and write
/// `medium_speed_accuracy` into `out`. `quick` runs a smaller study of milk alone (about
/// a second) for CI.
pub fn medium_speed_accuracy_chart(out: &Path, quick: bool) -> Result<Vec<PathBuf>, String> {
    let milk = presets::milk(3.5, 3.4, 20.0).map_err(|e| format!("milk preset: {e}"))?;
    let (size_options, grid_options) = if quick {
        (SizeStudyOptions::quick(), GridStudyOptions::quick())
    } else {
        (SizeStudyOptions::full(), GridStudyOptions::full())
    };
    let run_size = |config: &microscatter::medium::MediumConfig,
                    options: &SizeStudyOptions,
                    what: &str|
     -> Result<SizeIntegrationStudy, String> {
        let bar = progress(
            options.fixed_panels.len() + options.rel_tols.len() + 1,
            &format!("size integration ({what})"),
        );
        let study = size_integration_study(config, options, &mut |done, _| {
            bar.set_position(done as u64)
        })
        .map_err(|e| format!("size-integration study of {what}: {e}"))?;
        bar.finish_and_clear();
        Ok(study)
    };
    let milk_size = run_size(&milk, &size_options, "milk")?;
    let fog_size = if quick {
        None
    } else {
        let fog = presets::fog(4.0, 0.1).map_err(|e| format!("fog preset: {e}"))?;
        Some(run_size(&fog, &SizeStudyOptions::fog(), "fog")?)
    };
    let bar = progress(grid_options.steps_nm.len() + 1, "wavelength grid (milk)");
    let grid = wavelength_grid_study(&milk, &grid_options, &mut |done, _| {
        bar.set_position(done as u64)
    })
    .map_err(|e| format!("wavelength-grid study: {e}"))?;
    bar.finish_and_clear();
    print_size_study(&milk_size);
    if let Some(f) = &fog_size {
        print_size_study(f);
    }
    print_grid_study(&grid);

    let floor = |e: f64| e.max(MEDIUM_ERROR_FLOOR);
    type Quantity = (&'static str, RGBColor, fn(&Errors) -> f64);
    let quantities: [Quantity; 3] = [
        ("σ_s (relative)", BLUE, |e| e.sigma_s_rel),
        ("σ_a (relative)", VERMILLION, |e| e.sigma_a_rel),
        ("g (absolute)", BLUISH_GREEN, |e| e.g_abs),
    ];
    let is_adaptive = |p: &&SizeIntegrationPoint| matches!(p.method, SizeMethod::Adaptive { .. });
    let point_label = |p: &SizeIntegrationPoint| match p.method {
        SizeMethod::Fixed { panels } => format!("{}", 15 * panels),
        SizeMethod::Adaptive { rel_tol } => format!("{rel_tol:.0e}"),
    };
    // Both size panels share their ranges, so that they compare at a glance.
    let all_points = milk_size
        .points
        .iter()
        .chain(fog_size.iter().flat_map(|f| f.points.iter()));
    let (mut x_lo, mut x_hi, mut y_lo, mut y_hi) = (f64::INFINITY, 0.0f64, f64::INFINITY, 0.0f64);
    for p in all_points {
        let ms = p.seconds_per_wavelength * 1e3;
        x_lo = x_lo.min(ms);
        x_hi = x_hi.max(ms);
        for (_, _, error) in &quantities {
            let e = floor(error(&p.errors));
            y_lo = y_lo.min(e);
            y_hi = y_hi.max(e);
        }
    }
    let (x_lo, x_hi) = (x_lo / 1.25, x_hi * 1.25);
    let (y_lo, y_hi) = (y_lo / 3.0, (y_hi * 3.0).max(1e-3));
    let default_tol = SizeIntegration::default().rel_tol;
    let size_panel = |adaptive: bool| {
        let pick = |study: &SizeIntegrationStudy| -> Vec<SizeIntegrationPoint> {
            study
                .points
                .iter()
                .filter(|p| is_adaptive(p) == adaptive)
                .cloned()
                .collect()
        };
        let milk_points = pick(&milk_size);
        let mut series: Vec<Series> = quantities
            .iter()
            .enumerate()
            .map(|(k, (name, colour, error))| {
                let s = Series::line_points(
                    format!("milk: {name}"),
                    milk_points
                        .iter()
                        .map(|p| (p.seconds_per_wavelength * 1e3, floor(error(&p.errors)))),
                )
                .colour(*colour);
                if k == 0 {
                    s.point_labels(milk_points.iter().map(point_label))
                } else {
                    s
                }
            })
            .collect();
        if let Some(fog) = &fog_size {
            let fog_points = pick(fog);
            series.push(
                Series::line_points(
                    "fog: σ_s (relative)",
                    fog_points
                        .iter()
                        .map(|p| (p.seconds_per_wavelength * 1e3, floor(p.errors.sigma_s_rel))),
                )
                .colour(BLACK)
                .dashed()
                .marker(Marker::Diamond)
                .point_labels(fog_points.iter().map(point_label)),
            );
        }
        let wavelengths: Vec<String> = milk_size
            .wavelengths_nm
            .iter()
            .map(|&w| format_nm(w))
            .collect();
        Chart::new(if adaptive {
            format!(
                "Adaptive size integration, labelled by rel_tol (worst of {} nm)",
                wavelengths.join(", ")
            )
        } else {
            format!(
                "Fixed panels, labelled by radius nodes (worst of {} nm)",
                wavelengths.join(", ")
            )
        })
        .x_label("time per wavelength (ms, one thread, phase function included)")
        .y_label(match &fog_size {
            Some(fog) => format!(
                "error against {} (milk), {} (fog) radius nodes",
                15 * milk_size.reference_panels,
                15 * fog.reference_panels
            ),
            None => format!(
                "error against {} radius nodes",
                15 * milk_size.reference_panels
            ),
        })
        .x_scale(Scale::Log10)
        .y_scale(Scale::Log10)
        .x_range(x_lo, x_hi)
        .y_range(y_lo, y_hi)
        .extend_series(series)
        .hline(default_tol, format!("default rel_tol {default_tol:.0e}"))
        .legend(LegendPosition::LowerLeft)
    };

    let grid_quantities: [Quantity; 4] = [
        ("σ_s (relative)", BLUE, |e| e.sigma_s_rel),
        ("σ_a (relative)", VERMILLION, |e| e.sigma_a_rel),
        ("g (absolute)", BLUISH_GREEN, |e| e.g_abs),
        ("σ_s' (relative)", REDDISH_PURPLE, |e| e.phase_or_reduced),
    ];
    let grid_series: Vec<Series> = grid_quantities
        .iter()
        .enumerate()
        .map(|(k, (name, colour, error))| {
            let s = Series::line_points(
                format!("milk: {name}"),
                grid.points
                    .iter()
                    .map(|p| (p.seconds, floor(error(&p.errors)))),
            )
            .colour(*colour);
            if k == 0 {
                s.point_labels(
                    grid.points
                        .iter()
                        .map(|p| format!("{} nm", format_nm(p.step_nm))),
                )
            } else {
                s
            }
        })
        .collect();
    let grid_chart = Chart::new(format!(
        "RGB coefficients from coarser grids, against {} nm",
        format_nm(grid.reference_step_nm)
    ))
    .x_label("time per table, 380-780 nm (s, one thread)")
    .y_label("error of the RGB coefficients (worst channel)")
    .x_scale(Scale::Log10)
    .y_scale(Scale::Log10)
    .extend_series(grid_series)
    .legend(LegendPosition::LowerLeft);
    let figure = Figure::new(3)
        .panel(size_panel(false))
        .panel(size_panel(true))
        .panel(grid_chart)
        .panel_size(760, 640)
        .title(format!(
            "Medium tables, speed against accuracy: {}{}",
            milk.description,
            if quick {
                " (quick run)"
            } else {
                "; fog at 4 µm, 0.1 g/m³ (σ_s)"
            }
        ));
    let saved = figure
        .save(out, "medium_speed_accuracy")
        .map_err(|e| e.to_string())?;
    Ok(vec![saved.svg, saved.png])
}

fn print_size_study(size: &SizeIntegrationStudy) {
    println!(
        "{}: size integration at {:?} nm against {} radius nodes \
         ({:.1} ms per wavelength)",
        size.medium_name,
        size.wavelengths_nm,
        15 * size.reference_panels,
        size.reference_seconds_per_wavelength * 1e3,
    );
    let c = &size.reference_check;
    println!(
        "  the reference with half its nodes differs by: sigma_s {:.1e}, sigma_a {:.1e}, \
         g {:.1e}, phase L1 {:.1e}",
        c.sigma_s_rel, c.sigma_a_rel, c.g_abs, c.phase_or_reduced
    );
    println!(
        "  {:<12} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10}",
        "method", "Mie/wl", "ms/wl", "sigma_s", "sigma_a", "g", "phase L1"
    );
    for p in &size.points {
        let flag = match p.method {
            SizeMethod::Adaptive { .. } if !p.converged => " (tolerance not met)",
            _ => "",
        };
        println!(
            "  {:<12} {:>10.0} {:>10.3} {:>10.1e} {:>10.1e} {:>10.1e} {:>10.1e}{flag}",
            p.method.label(),
            p.mie_evaluations_per_wavelength,
            p.seconds_per_wavelength * 1e3,
            p.errors.sigma_s_rel,
            p.errors.sigma_a_rel,
            p.errors.g_abs,
            p.errors.phase_or_reduced,
        );
    }
}

fn print_grid_study(grid: &WavelengthGridStudy) {
    println!(
        "{}: RGB coefficients against a {} nm grid ({} wavelengths, {:.2} s one thread)",
        grid.medium_name,
        format_nm(grid.reference_step_nm),
        grid.reference_wavelengths,
        grid.reference_seconds
    );
    println!(
        "  {:<12} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10}",
        "step", "lambdas", "s/table", "sigma_s", "sigma_a", "g", "sigma_s'"
    );
    for p in &grid.points {
        println!(
            "  {:<12} {:>10} {:>10.3} {:>10.1e} {:>10.1e} {:>10.1e} {:>10.1e}",
            format!("{} nm", format_nm(p.step_nm)),
            p.wavelengths,
            p.seconds,
            p.errors.sigma_s_rel,
            p.errors.sigma_a_rel,
            p.errors.g_abs,
            p.errors.phase_or_reduced
        );
    }
}

// ---------------------------------------------------------------------------------
// BRDF charts: lobes of a rough gold conductor, and the albedo of the rough mirror and
// of gold with and without the Kulla-Conty energy compensation.
// ---------------------------------------------------------------------------------

/// Gold at about 550 nm (Johnson & Christy 1972): `eta = n + i k`.
const GOLD_ETA: Complex64 = Complex64::new(0.424, 2.472);

/// GGX roughnesses of the lobe chart.
const LOBE_ALPHAS: [f64; 5] = [0.05, 0.1, 0.2, 0.4, 0.8];

/// Cosines of the viewing direction in the albedo chart.
const ALBEDO_MUS: [f64; 3] = [1.0, 0.5, 0.1];

/// Colours of the roughnesses (lobes) and of the cosines (albedo), in order.
const ROUGHNESS_COLOURS: [RGBColor; 5] = [BLUE, VERMILLION, BLUISH_GREEN, REDDISH_PURPLE, ORANGE];

/// Albedos within this of 1 are drawn at it on the log axis of deviations.
const ALBEDO_DEVIATION_FLOOR: f64 = 1e-9;

fn gold() -> Result<Fresnel, String> {
    Fresnel::conductor(GOLD_ETA).map_err(|e| format!("gold's index: {e}"))
}

/// The committed energy-compensation table of `ndf` (`ggx` or `beckmann`),
/// height-correlated masking.
/// `wo` at cosine `mu` in the `xz` plane, on the `+x` side (azimuth 0).
fn direction_at_cosine(mu: f64) -> DVec3 {
    DVec3::new(((1.0 - mu) * (1.0 + mu)).max(0.0).sqrt(), 0.0, mu)
}

/// `wi` in the plane of incidence of [`direction_at_cosine`] at the signed angle
/// `theta_deg` from the normal: `> 0` on the far side of the normal from `wo` (where
/// the mirror direction lies), `< 0` on `wo`'s side (towards back-scattering).
fn in_plane_direction(theta_deg: f64) -> DVec3 {
    let (s, c) = theta_deg.to_radians().sin_cos();
    DVec3::new(-s, 0.0, c)
}

/// Write `brdf_lobes` and `brdf_albedo` into `out`; returns the files written.
/// `quick` computes the albedo at fewer roughnesses (and skips the check of the
/// tabulated `E_avg` against fresh quadrature).
pub fn write_brdf_charts(out: &Path, quick: bool) -> Result<Vec<PathBuf>, String> {
    let mut written = Vec::new();
    let saved = brdf_lobe_figure()?
        .save(out, "brdf_lobes")
        .map_err(|e| e.to_string())?;
    written.extend([saved.svg, saved.png]);
    let study = albedo_study(quick)?;
    print_albedo_study(&study);
    let saved = albedo_figure(&study)
        .save(out, "brdf_albedo")
        .map_err(|e| e.to_string())?;
    written.extend([saved.svg, saved.png]);
    Ok(written)
}

/// `f(wo, wi) cos(theta_i)` of GGX gold in the plane of incidence, for
/// `theta_i` in (-90°, 90°) (signed as [`in_plane_direction`]).
fn lobe(alpha: f64, theta_o_deg: f64, fresnel: Fresnel) -> Result<Vec<(f64, f64)>, String> {
    let ndf = Ndf::from_name("ggx", alpha, alpha).map_err(|e| e.to_string())?;
    let brdf = RoughConductor::new(ndf, Masking::HeightCorrelated, fresnel);
    let wo = direction_at_cosine(theta_o_deg.to_radians().cos());
    // 0.25° steps, stopping short of the horizon (where f cos(theta_i) = 0).
    Ok((-359..=359)
        .map(|k| {
            let theta = 0.25 * k as f64;
            let wi = in_plane_direction(theta);
            (theta, brdf.f(wo, wi) * wi.z)
        })
        .collect())
}

fn brdf_lobe_figure() -> Result<Figure, String> {
    let fresnel = gold()?;
    let x_label = "θ_i (°): > 0 beyond the normal (mirror side), < 0 on wo's side";
    let cartesian = |theta_o: f64, legend: LegendPosition| -> Result<Chart, String> {
        let mut chart = Chart::new(if legend == LegendPosition::Hidden {
            format!("θ_o = {theta_o}° (colours as left)")
        } else {
            format!("θ_o = {theta_o}°")
        })
        .x_label(x_label)
        .y_label("f(wo, wi) cos θ_i (1/sr)")
        .y_scale(Scale::Log10)
        .x_range(-90.0, 90.0)
        .x_tick_step(30.0)
        .y_range(1e-3, 300.0)
        .vline(-theta_o, "wo")
        .vline(theta_o, "mirror")
        .legend(legend);
        for (&alpha, &colour) in LOBE_ALPHAS.iter().zip(&ROUGHNESS_COLOURS) {
            chart = chart.series(
                Series::line(format!("α = {alpha}"), lobe(alpha, theta_o, fresnel)?).colour(colour),
            );
        }
        Ok(chart)
    };
    // The polar view: the normal points right (0°), angles grow counter-clockwise, so
    // a spoke at angle a is theta_i = a on the mirror side (up) and a - 360° on wo's
    // side (down); the surface is the vertical diameter. Each lobe is scaled to its
    // peak (1) so that the broad lobes are visible beside the narrow ones.
    let theta_o = 70.0;
    let mut polar = PolarChart::new(format!("θ_o = {theta_o}°, each lobe scaled to its peak"))
        .radius_label("normal at 0°, mirror side up (330° = θ_i -30°); radius f cos θ_i / peak")
        .radius_range(0.0, 1.05)
        .angle_step(30.0)
        .ring_label_angle(135.0)
        .legend(LegendPosition::LowerLeft);
    for (&alpha, &colour) in LOBE_ALPHAS.iter().zip(&ROUGHNESS_COLOURS) {
        let points = lobe(alpha, theta_o, fresnel)?;
        let peak = points.iter().map(|p| p.1).fold(0.0, f64::max);
        let peak_at = points
            .iter()
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map_or(f64::NAN, |p| p.0);
        polar = polar.series(
            Series::line(
                format!("α = {alpha}: peak at {peak_at:.1}°"),
                points.into_iter().map(|(t, v)| (t, v / peak)),
            )
            .colour(colour)
            .no_markers(),
        );
    }
    polar = polar
        .series(
            Series::line("wo", [(-theta_o, 0.0), (-theta_o, 1.05)])
                .colour(BLACK)
                .line_width(2.0)
                .no_markers(),
        )
        .series(
            Series::line("mirror direction", [(theta_o, 0.0), (theta_o, 1.05)])
                .colour(BLACK)
                .dashed()
                .line_width(1.5)
                .no_markers(),
        )
        .series(
            Series::line("surface", [(90.0, 1.05), (270.0, 1.05)])
                .colour(GREY)
                .line_width(2.5)
                .no_markers(),
        );
    Ok(Figure::new(3)
        .panel(cartesian(30.0, LegendPosition::UpperLeft)?)
        .panel(cartesian(70.0, LegendPosition::Hidden)?)
        .panel(polar)
        .panel_size(760, 640)
        .title(format!(
            "GGX rough gold (η = {} + {}i, ~550 nm), height-correlated Smith: \
             BRDF lobes in the plane of incidence",
            GOLD_ETA.re, GOLD_ETA.im
        )))
}

/// Gauss-Legendre order of each panel of [`hemisphere_albedos`].
const PANEL_ORDER: usize = 12;

/// Panel ends in `[lo, hi]` graded geometrically towards `centre`: `centre` and
/// `centre ± scale 2^k` for `k >= -2`, inside the interval.
fn graded_breaks(lo: f64, hi: f64, centre: f64, scale: f64, breaks: &mut Vec<f64>) {
    if !(scale > 0.0 && scale.is_finite()) {
        return;
    }
    breaks.push(centre.clamp(lo, hi));
    let mut d = scale / 4.0;
    while d < hi - lo {
        breaks.extend(
            [centre - d, centre + d]
                .into_iter()
                .filter(|&x| x > lo && x < hi),
        );
        d *= 2.0;
    }
}

/// Composite Gauss-Legendre nodes and weights on `[lo, hi]` cut at `breaks`.
fn composite_rule(lo: f64, hi: f64, mut breaks: Vec<f64>, rule: &[(f64, f64)]) -> Vec<(f64, f64)> {
    breaks.extend([lo, hi]);
    breaks.sort_by(f64::total_cmp);
    breaks.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * (hi - lo));
    breaks
        .windows(2)
        .flat_map(|w| {
            let (a, b) = (w[0], w[1]);
            rule.iter()
                .map(move |&(x, wt)| (a + 0.5 * (x + 1.0) * (b - a), 0.5 * (b - a) * wt))
        })
        .collect()
}

/// `int f(wo, wi) cos(theta_i) dwi` over the upper hemisphere for each BSDF, `wo` at
/// cosine `mu_o` ([`direction_at_cosine`]), by a product of composite Gauss-Legendre
/// rules in `(cos theta_i, phi_i)`: the panels are graded geometrically towards the
/// mirror direction, on the scale of the lobe (`2 alpha sin theta_o + 2 alpha^2` in
/// `cos theta_i`, `2 alpha / sin theta_o` in `phi_i`), and towards the horizon on the
/// scale `alpha` (the grazing layer of `E(mu_i)` in the compensation lobe). The BSDFs
/// are isotropic, so `phi_i` runs over `[0, pi]` and the sum is doubled. Independent
/// of the library's albedo quadrature (which integrates over microfacet slopes); the
/// two agree to about 1e-9 (printed by `plot brdf`).
fn hemisphere_albedos(bsdfs: &[&dyn Bsdf], mu_o: f64, alpha: f64) -> Vec<f64> {
    use std::f64::consts::PI;
    let gl = gauss_legendre(PANEL_ORDER);
    let rule: Vec<(f64, f64)> = gl
        .nodes
        .iter()
        .copied()
        .zip(gl.weights.iter().copied())
        .collect();
    let wo = direction_at_cosine(mu_o);
    let sin_o = wo.x;
    let mut mu_breaks = Vec::new();
    graded_breaks(
        0.0,
        1.0,
        mu_o,
        2.0 * alpha * sin_o + 2.0 * alpha * alpha,
        &mut mu_breaks,
    );
    graded_breaks(0.0, 1.0, 0.0, alpha, &mut mu_breaks);
    let mut phi_breaks = Vec::new();
    if sin_o > 1e-12 {
        graded_breaks(0.0, PI, PI, 2.0 * alpha / sin_o, &mut phi_breaks);
    }
    let mu_rule = composite_rule(0.0, 1.0, mu_breaks, &rule);
    let phi_rule: Vec<(f64, f64, f64, f64)> = composite_rule(0.0, PI, phi_breaks, &rule)
        .into_iter()
        .map(|(phi, w)| {
            let (s, c) = phi.sin_cos();
            (c, s, w, phi)
        })
        .collect();
    let mut sums = vec![0.0; bsdfs.len()];
    for &(mu, w_mu) in &mu_rule {
        let sin_i = ((1.0 - mu) * (1.0 + mu)).max(0.0).sqrt();
        for &(c, s, w_phi, _) in &phi_rule {
            let wi = DVec3::new(sin_i * c, sin_i * s, mu);
            let w = 2.0 * w_mu * w_phi * mu;
            for (sum, bsdf) in sums.iter_mut().zip(bsdfs) {
                *sum += w * bsdf.f(wo, wi);
            }
        }
    }
    sums
}

/// The albedos of one distribution at one roughness and viewing cosine.
#[derive(Clone, Debug)]
struct AlbedoPoint {
    alpha: f64,
    mu: f64,
    /// `E(mu)` of the rough mirror by the library's quadrature (`directional_albedo`).
    mirror_single: f64,
    /// The same by [`hemisphere_albedos`] (a check of that rule).
    mirror_single_quadrature: f64,
    /// The same interpolated from the energy table.
    mirror_single_table: f64,
    /// The compensated rough mirror by [`hemisphere_albedos`].
    mirror_compensated: f64,
    gold_single: f64,
    gold_compensated: f64,
}

struct AlbedoStudy {
    /// `ggx` and `beckmann`: points ordered by `mu`, then `alpha`.
    curves: Vec<(&'static str, Vec<AlbedoPoint>)>,
    /// `E_avg(alpha)` of each table, at the chart's roughnesses.
    e_avg: Vec<Vec<(f64, f64)>>,
    /// `E_avg` by the library's adaptive quadrature (`average_albedo`), a few
    /// roughnesses (empty in a quick run).
    e_avg_fresh: Vec<Vec<(f64, f64)>>,
    /// The table's `E_avg` at the same roughnesses.
    e_avg_fresh_table: Vec<Vec<(f64, f64)>>,
    /// Each table's measured interpolation error.
    interpolation_error: Vec<f64>,
    alphas: Vec<f64>,
    seconds: f64,
}

/// Roughnesses of the albedo chart: `n` points log-spaced over `[0.01, 1]`.
fn albedo_alphas(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| 10f64.powf(-2.0 + 2.0 * i as f64 / (n - 1) as f64))
        .collect()
}

fn albedo_study(quick: bool) -> Result<AlbedoStudy, String> {
    let start = std::time::Instant::now();
    let alphas = albedo_alphas(if quick { 9 } else { 25 });
    let gold = gold()?;
    let mut curves = Vec::new();
    let mut e_avg = Vec::new();
    let mut e_avg_fresh = Vec::new();
    let mut e_avg_fresh_table = Vec::new();
    let mut interpolation_error = Vec::new();
    let jobs: Vec<(f64, f64)> = ALBEDO_MUS
        .iter()
        .flat_map(|&mu| alphas.iter().map(move |&a| (mu, a)))
        .collect();
    for name in ["ggx", "beckmann"] {
        let table = super::brdf::committed_energy_table(name)?;
        let bar = progress(jobs.len(), &format!("albedo quadrature ({name})"));
        let points = jobs
            .par_iter()
            .map(|&(mu, alpha)| -> Result<AlbedoPoint, String> {
                let ndf = Ndf::from_name(name, alpha, alpha).map_err(|e| e.to_string())?;
                let masking = Masking::HeightCorrelated;
                let mirror = RoughConductor::new(ndf, masking, Fresnel::One);
                let gold = RoughConductor::new(ndf, masking, gold);
                let mirror_c = CompensatedConductor::new(mirror, &table)?;
                let gold_c = CompensatedConductor::new(gold, &table)?;
                let q = hemisphere_albedos(&[&mirror, &mirror_c, &gold, &gold_c], mu, alpha);
                let e = directional_albedo(&ndf, masking, mu).map_err(|e| e.to_string())?;
                bar.inc(1);
                Ok(AlbedoPoint {
                    alpha,
                    mu,
                    mirror_single: e.value,
                    mirror_single_quadrature: q[0],
                    mirror_single_table: table.e(alpha, mu),
                    mirror_compensated: q[1],
                    gold_single: q[2],
                    gold_compensated: q[3],
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        bar.finish_and_clear();
        e_avg.push(alphas.iter().map(|&a| (a, table.e_avg(a))).collect());
        e_avg_fresh.push(if quick {
            Vec::new()
        } else {
            [0.01, 0.03, 0.1, 0.3, 1.0]
                .par_iter()
                .map(|&a| -> Result<(f64, f64), String> {
                    let ndf = Ndf::from_name(name, a, a).map_err(|e| e.to_string())?;
                    Ok((a, average_albedo(&ndf, Masking::HeightCorrelated).value))
                })
                .collect::<Result<Vec<_>, _>>()?
        });
        e_avg_fresh_table.push(
            e_avg_fresh
                .last()
                .into_iter()
                .flatten()
                .map(|&(a, _)| (a, table.e_avg(a)))
                .collect(),
        );
        interpolation_error.push(table.interpolation_error);
        curves.push((name, points));
    }
    Ok(AlbedoStudy {
        curves,
        e_avg,
        e_avg_fresh,
        e_avg_fresh_table,
        interpolation_error,
        alphas,
        seconds: start.elapsed().as_secs_f64(),
    })
}

impl AlbedoStudy {
    /// The worst `|compensated mirror albedo - 1|` of distribution `k`, and its
    /// `(alpha, mu)`.
    fn worst_deviation(&self, k: usize) -> (f64, f64, f64) {
        self.curves[k]
            .1
            .iter()
            .map(|p| ((p.mirror_compensated - 1.0).abs(), p.alpha, p.mu))
            .fold(
                (0.0, f64::NAN, f64::NAN),
                |a, b| if b.0 > a.0 { b } else { a },
            )
    }

    /// The worst difference between this module's quadrature and the library's `E`.
    fn worst_quadrature_check(&self) -> f64 {
        self.curves
            .iter()
            .flat_map(|c| c.1.iter())
            .map(|p| (p.mirror_single_quadrature - p.mirror_single).abs())
            .fold(0.0, f64::max)
    }
}

fn print_albedo_study(study: &AlbedoStudy) {
    println!(
        "brdf albedo: {} roughnesses x {} cosines x 2 distributions in {:.2} s; the \
         hemisphere quadrature agrees with directional_albedo to {:.1e}",
        study.alphas.len(),
        ALBEDO_MUS.len(),
        study.seconds,
        study.worst_quadrature_check()
    );
    for (k, (name, points)) in study.curves.iter().enumerate() {
        let (d, a, mu) = study.worst_deviation(k);
        let table_e = points
            .iter()
            .map(|p| (p.mirror_single_table - p.mirror_single).abs())
            .fold(0.0, f64::max);
        println!(
            "  {name}: compensated mirror, worst |albedo - 1| {d:.2e} (alpha = {a:.3}, \
             mu = {mu}); worst |E_table - E| at these points {table_e:.2e} (the table \
             reports {:.1e} at its cell midpoints)",
            study.interpolation_error[k]
        );
        for (&(a, fresh), &(_, table)) in
            study.e_avg_fresh[k].iter().zip(&study.e_avg_fresh_table[k])
        {
            println!(
                "  {name}: E_avg({a}) table {table:.6}, adaptive quadrature {fresh:.6} \
                 (difference {:.1e})",
                table - fresh
            );
        }
    }
}

fn albedo_figure(study: &AlbedoStudy) -> Figure {
    let display = |name: &str| if name == "ggx" { "GGX" } else { "Beckmann" };
    let albedo_panel = |k: usize, gold: bool| {
        let (name, points) = &study.curves[k];
        let mut chart = Chart::new(if gold {
            format!(
                "{}, gold (η = {} + {}i)",
                display(name),
                GOLD_ETA.re,
                GOLD_ETA.im
            )
        } else {
            format!(
                "{}, rough mirror (F = 1): compensated lines coincide at 1",
                display(name)
            )
        })
        .x_label("roughness α")
        .y_label("directional albedo ∫ f cos θ_i dω_i")
        .x_scale(Scale::Log10)
        .x_range(0.01, 1.0);
        for (&mu, &colour) in ALBEDO_MUS.iter().zip(&ROUGHNESS_COLOURS) {
            let curve = |value: fn(&AlbedoPoint) -> f64| -> Vec<(f64, f64)> {
                points
                    .iter()
                    .filter(|p| p.mu == mu)
                    .map(|p| (p.alpha, value(p)))
                    .collect()
            };
            let (single, compensated) = if gold {
                (curve(|p| p.gold_single), curve(|p| p.gold_compensated))
            } else {
                (curve(|p| p.mirror_single), curve(|p| p.mirror_compensated))
            };
            chart = chart
                .series(
                    Series::line_points(format!("μ_o = {mu}: compensated"), compensated)
                        .colour(colour)
                        .marker(Marker::Circle),
                )
                .series(
                    Series::line(format!("μ_o = {mu}: single scattering"), single)
                        .colour(colour)
                        .dashed(),
                );
        }
        if !gold {
            chart = chart.series(
                Series::line("E_avg(α) (table)", study.e_avg[k].clone())
                    .colour(BLACK)
                    .dotted()
                    .line_width(2.0),
            );
            if !study.e_avg_fresh[k].is_empty() {
                chart = chart.series(
                    Series::scatter("E_avg, adaptive quadrature", study.e_avg_fresh[k].clone())
                        .colour(BLACK)
                        .marker(Marker::Diamond),
                );
            }
        }
        chart.legend(LegendPosition::LowerLeft)
    };
    let deviation_panel = |k: usize| {
        let (name, points) = &study.curves[k];
        let mut chart = Chart::new(format!(
            "{}: compensated mirror, |albedo - 1| (< 1e-9 drawn at 1e-9)",
            display(name)
        ))
        .x_label("roughness α")
        .y_label("|∫ (f_ss + f_ms) cos θ_i dω_i - 1|")
        .x_scale(Scale::Log10)
        .y_scale(Scale::Log10)
        .x_range(0.01, 1.0)
        .y_range(ALBEDO_DEVIATION_FLOOR, 1e-2)
        .hline(
            study.interpolation_error[k],
            format!(
                "table interpolation error {:.1e}",
                study.interpolation_error[k]
            ),
        );
        for (&mu, &colour) in ALBEDO_MUS.iter().zip(&ROUGHNESS_COLOURS) {
            chart = chart.series(
                Series::line_points(
                    format!("μ_o = {mu}"),
                    points.iter().filter(|p| p.mu == mu).map(|p| {
                        (
                            p.alpha,
                            (p.mirror_compensated - 1.0)
                                .abs()
                                .max(ALBEDO_DEVIATION_FLOOR),
                        )
                    }),
                )
                .colour(colour)
                .marker(Marker::Circle),
            );
        }
        let check: Vec<(f64, f64)> = study
            .alphas
            .iter()
            .map(|&a| {
                let worst = points
                    .iter()
                    .filter(|p| p.alpha == a)
                    .map(|p| (p.mirror_single_quadrature - p.mirror_single).abs())
                    .fold(0.0, f64::max);
                (a, worst.max(ALBEDO_DEVIATION_FLOOR))
            })
            .collect();
        chart
            .series(
                Series::line("quadrature check: |Q[f_ss] - E|, worst μ_o", check)
                    .colour(GREY)
                    .dotted(),
            )
            .legend(LegendPosition::UpperLeft)
    };
    Figure::new(2)
        .panel(albedo_panel(0, false))
        .panel(albedo_panel(1, false))
        .panel(albedo_panel(0, true))
        .panel(albedo_panel(1, true))
        .panel(deviation_panel(0))
        .panel(deviation_panel(1))
        .panel_size(820, 600)
        .title(
            "Directional albedo of rough conductors, single scattering (dashed) and with \
             Kulla-Conty energy compensation (solid, by quadrature of the BSDF)",
        )
}

/// The colour of a diffusion model in `diffusion_error`.
fn model_colour(kind: ModelKind) -> RGBColor {
    match kind {
        ModelKind::StandardDipole => BLUE,
        ModelKind::BetterDipole => VERMILLION,
        ModelKind::DirectionalDipole => BLUISH_GREEN,
    }
}

/// Errors below this are drawn at it (log axes; the decade above it holds the legend).
const DIFFUSION_ERROR_FLOOR: f64 = 1e-4;

/// Write `diffusion_error` into `out` from `microscatter::diffusion::study` (the full
/// study is about 30 s on 2 cores; `quick` runs `StudyOptions::quick`, about 2 s).
pub fn diffusion_error_chart(out: &Path, quick: bool) -> Result<Vec<PathBuf>, String> {
    let options = if quick {
        StudyOptions::quick()
    } else {
        StudyOptions::full()
    };
    let start = std::time::Instant::now();
    let study = diffusion_study(&options).map_err(|e| format!("diffusion study: {e}"))?;
    let seconds = start.elapsed().as_secs_f64();
    print_diffusion_study(&study, seconds);
    let saved = diffusion_error_figure(&study, quick)
        .save(out, "diffusion_error")
        .map_err(|e| e.to_string())?;
    Ok(vec![saved.svg, saved.png])
}

fn print_diffusion_study(study: &DiffusionStudy, seconds: f64) {
    let walks: usize = study.albedo_sweep.len() + study.thickness_sweep.len();
    println!(
        "diffusion study: {walks} random walks of {} walks each in {seconds:.1} s; \
         errors model / model + exact single scattering (reflectance signed, profile = \
         fraction of exitance misplaced)",
        study.options.walks
    );
    let row = |p: &StudyPoint| {
        let mut line = format!(
            "  eta {} alpha' {:<6} thickness {:<5}  R_ms {:.4} R_ss {:.4} T {:.4} \
             (profile noise {:.3}):",
            p.eta,
            p.albedo,
            p.thickness,
            p.walk_reflectance_multiple.mean,
            p.walk_reflectance_single.mean,
            p.walk_transmittance.mean,
            p.profile_noise[0]
        );
        for m in &p.models {
            line += &format!(
                "  {}: R {:+.3} / {:+.3}, profile {:.3} / {:.3}",
                m.model.name(),
                m.reflectance,
                m.reflectance_with_single,
                m.profile,
                m.profile_with_single
            );
        }
        println!("{line}");
    };
    study.albedo_sweep.iter().for_each(row);
    study.thickness_sweep.iter().for_each(row);
    let albedo = 0.99;
    let eta = study.options.etas[0];
    let per_walk = study
        .albedo_sweep
        .iter()
        .find(|p| p.albedo == albedo && p.eta == eta)
        .map(|p| p.walk_seconds / study.options.walks as f64 * rayon::current_num_threads() as f64);
    match time_models(albedo, eta, 2_000_000) {
        Ok(costs) => {
            for c in costs {
                println!(
                    "  cost at alpha' {albedo}: {} {:.0} ns per profile evaluation",
                    c.model.name(),
                    c.ns_per_profile
                );
            }
        }
        Err(e) => println!("  timing failed: {e}"),
    }
    if let Some(s) = per_walk {
        println!(
            "  cost at alpha' {albedo}: random walk {:.1} us per walk (thread time)",
            s * 1e6
        );
    }
}

fn diffusion_error_figure(study: &DiffusionStudy, quick: bool) -> Figure {
    let eta0 = study.options.etas[0];
    type Metric = fn(&ModelError) -> f64;
    let floor = |v: f64| v.abs().max(DIFFUSION_ERROR_FLOOR);
    // One panel: for each model, the metric alone (solid) and with exact single
    // scattering (dashed), against x.
    let panel = |title: String,
                 x_label: &str,
                 y_label: &str,
                 points: Vec<&StudyPoint>,
                 x: fn(&StudyPoint) -> f64,
                 metrics: (Metric, Metric),
                 noise: bool,
                 legend: LegendPosition| {
        let mut chart = Chart::new(title)
            .x_label(x_label)
            .y_label(y_label)
            .x_scale(Scale::Log10)
            .y_scale(Scale::Log10)
            .y_range(DIFFUSION_ERROR_FLOOR, 40.0)
            .hline(0.1, "10 %");
        for kind in ModelKind::ALL {
            let curve = |metric: Metric| -> Vec<(f64, f64)> {
                points
                    .iter()
                    .map(|p| (x(p), floor(metric(p.model(kind)))))
                    .collect()
            };
            chart = chart
                .series(
                    Series::line_points(kind.name(), curve(metrics.0))
                        .colour(model_colour(kind))
                        .marker(Marker::Circle),
                )
                .series(
                    Series::line("", curve(metrics.1))
                        .colour(model_colour(kind))
                        .dashed(),
                );
        }
        // Legend entries for the two line styles.
        chart = chart
            .series(Series::line("solid: model vs multiple scattering", Vec::new()).colour(BLACK))
            .series(
                Series::line("dashed: model + exact single vs all orders", Vec::new())
                    .colour(BLACK)
                    .dashed(),
            );
        if noise {
            chart = chart.series(
                Series::line(
                    "noise floor of the walk",
                    points.iter().map(|p| (x(p), p.profile_noise[0])),
                )
                .colour(GREY)
                .dotted(),
            );
        }
        chart.legend(legend)
    };
    let one_minus = |p: &StudyPoint| 1.0 - p.albedo;
    let thickness = |p: &StudyPoint| p.thickness;
    let albedo_points = |eta: f64| -> Vec<&StudyPoint> {
        study.albedo_sweep.iter().filter(|p| p.eta == eta).collect()
    };
    let slab_points = |albedo: f64| -> Vec<&StudyPoint> {
        study
            .thickness_sweep
            .iter()
            .filter(|p| p.albedo == albedo)
            .collect()
    };
    let profile: (Metric, Metric) = (|m| m.profile, |m| m.profile_with_single);
    let reflectance: (Metric, Metric) = (|m| m.reflectance, |m| m.reflectance_with_single);
    let profile_label = "∫|R_model - R_walk| dA / ∫R_walk dA";
    let reflectance_label = "|R_d,model - R_d,walk| / R_d,walk";
    let albedo_x = "1 - α' (semi-infinite medium)";
    let thickness_x = "slab thickness (mean free paths 1/σ_t')";
    let mut figure = Figure::new(2)
        .panel(panel(
            format!("Profile error against albedo, η = {eta0}"),
            albedo_x,
            profile_label,
            albedo_points(eta0),
            one_minus,
            profile,
            true,
            LegendPosition::LowerRight,
        ))
        .panel(panel(
            format!("Reflectance error against albedo, η = {eta0}"),
            albedo_x,
            reflectance_label,
            albedo_points(eta0),
            one_minus,
            reflectance,
            false,
            LegendPosition::LowerRight,
        ));
    for &a in &study.options.thickness_albedos {
        figure = figure
            .panel(panel(
                format!("Profile error against thickness, α' = {a}, η = {eta0}"),
                thickness_x,
                profile_label,
                slab_points(a),
                thickness,
                profile,
                true,
                LegendPosition::LowerLeft,
            ))
            .panel(panel(
                format!("Reflectance error against thickness, α' = {a}, η = {eta0}"),
                thickness_x,
                reflectance_label,
                slab_points(a),
                thickness,
                reflectance,
                false,
                LegendPosition::LowerLeft,
            ));
    }
    for &eta in study.options.etas.iter().skip(1) {
        figure = figure
            .panel(panel(
                format!("Profile error against albedo, η = {eta}"),
                albedo_x,
                profile_label,
                albedo_points(eta),
                one_minus,
                profile,
                true,
                LegendPosition::LowerRight,
            ))
            .panel(panel(
                format!("Reflectance error against albedo, η = {eta}"),
                albedo_x,
                reflectance_label,
                albedo_points(eta),
                one_minus,
                reflectance,
                false,
                LegendPosition::LowerRight,
            ));
    }
    figure.panel_size(820, 560).title(format!(
        "Diffusion models against a random walk (isotropic, σ_t' = 1, normal incidence, \
         {} walks a point{}): solid = model vs multiply scattered light, dashed = model + \
         exact single scattering vs all orders; the models are semi-infinite",
        study.options.walks,
        if quick { ", quick run" } else { "" }
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use microscatter::medium::WavelengthSpec;

    /// A fresh directory under the system temp dir, removed on drop.
    struct TempDir(PathBuf);

    impl TempDir {
        fn new(tag: &str) -> Self {
            let dir = std::env::temp_dir().join(format!(
                "microscatter-cli-plot-{tag}-{}",
                std::process::id()
            ));
            let _ = std::fs::remove_dir_all(&dir);
            std::fs::create_dir_all(&dir).expect("create temp dir");
            TempDir(dir)
        }
    }

    impl Drop for TempDir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    /// Checks an SVG (well-formed ends, our mark) and a PNG (signature, IHDR size).
    fn assert_valid_chart(svg: &Path, png: &Path) {
        let text = std::fs::read_to_string(svg).expect("read svg");
        assert!(text.starts_with("<svg "), "{}", svg.display());
        assert!(text.trim_end().ends_with("</svg>"), "{}", svg.display());
        assert!(text.contains("generated by microscatter"));
        let bytes = std::fs::read(png).expect("read png");
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}", png.display());
        assert_eq!(&bytes[12..16], b"IHDR");
        let width = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
        let height = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
        assert!(width >= 800 && height >= 500, "{width} x {height}");
    }

    fn small_milk_table() -> MediumTable {
        let mut config = presets::milk(3.5, 3.4, 20.0).unwrap();
        config.wavelengths_nm = WavelengthSpec::List(vec![450.0, 550.0, 650.0]);
        compute(config, &|_, _| {}).unwrap()
    }

    #[test]
    fn phase_and_spectra_charts_are_written_for_a_small_table() {
        let dir = TempDir::new("medium");
        let table = small_milk_table();
        let written = write_medium_charts(&table, &dir.0).unwrap();
        let stem = format!("medium_{}", file_safe(&table.name));
        let expect: Vec<PathBuf> = ["phase.svg", "phase.png", "spectra.svg", "spectra.png"]
            .iter()
            .map(|s| dir.0.join(format!("{stem}_{s}")))
            .collect();
        assert_eq!(written, expect);
        assert_valid_chart(&expect[0], &expect[1]);
        assert_valid_chart(&expect[2], &expect[3]);
        // The legend names each wavelength with its g and Henyey-Greenstein error, and
        // the polar panel labels its rings.
        let svg = std::fs::read_to_string(&expect[0]).unwrap();
        for w in ["450", "550", "650"] {
            assert!(svg.contains(&format!("λ = {w} nm: g = ")), "{w}");
        }
        assert!(svg.contains("HG L1 error") && svg.contains("isotropic"));
        assert!(svg.contains("10⁻¹") && svg.contains("150°"));
        let svg = std::fs::read_to_string(&expect[2]).unwrap();
        for text in [
            "σ_s (mm⁻¹)",
            "σ_a (mm⁻¹)",
            "wavelength λ (nm)",
            "casein micelles",
        ] {
            assert!(svg.contains(text), "{text}");
        }
        // Writing again replaces our own files.
        write_medium_charts(&table, &dir.0).unwrap();
    }

    #[test]
    fn quick_speed_accuracy_chart_is_written() {
        let dir = TempDir::new("speed");
        let written = medium_speed_accuracy_chart(&dir.0, true).unwrap();
        assert_eq!(written.len(), 2);
        assert_valid_chart(&written[0], &written[1]);
    }

    #[test]
    fn quick_diffusion_chart_is_written() {
        let dir = TempDir::new("diffusion");
        let written = write_charts(Which::Diffusion, &dir.0, true, &reference_set()).unwrap();
        assert_eq!(written.len(), 2);
        assert_valid_chart(&written[0], &written[1]);
    }

    #[test]
    fn brdf_charts_are_written() {
        let dir = TempDir::new("brdf");
        let written = write_charts(Which::Brdf, &dir.0, true, &reference_set()).unwrap();
        let expect: Vec<PathBuf> = [
            "brdf_lobes.svg",
            "brdf_lobes.png",
            "brdf_albedo.svg",
            "brdf_albedo.png",
            "brdf_microgeometry_surfaces.svg",
            "brdf_microgeometry_surfaces.png",
            "brdf_microgeometry.svg",
            "brdf_microgeometry.png",
            "brdf_microgeometry_speed_accuracy.svg",
            "brdf_microgeometry_speed_accuracy.png",
        ]
        .iter()
        .map(|s| dir.0.join(s))
        .collect();
        assert_eq!(written, expect);
        for pair in expect[4..].chunks(2) {
            assert_valid_chart(&pair[0], &pair[1]);
        }
        let svg = std::fs::read_to_string(&expect[6]).unwrap();
        for text in ["single bounce", "Smith + Kulla-Conty", "GGX-slope surface"] {
            assert!(svg.contains(text), "{text}");
        }
        assert_valid_chart(&expect[0], &expect[1]);
        assert_valid_chart(&expect[2], &expect[3]);
        let svg = std::fs::read_to_string(&expect[0]).unwrap();
        for text in [
            "α = 0.05",
            "α = 0.8",
            "θ_o = 30°",
            "θ_o = 70°",
            "mirror direction",
        ] {
            assert!(svg.contains(text), "{text}");
        }
        let svg = std::fs::read_to_string(&expect[2]).unwrap();
        for text in [
            "roughness α",
            "E_avg(α) (table)",
            "μ_o = 0.1: compensated",
            "gold",
        ] {
            assert!(svg.contains(text), "{text}");
        }
    }

    /// The compensated rough mirror, integrated by this module's quadrature, is white
    /// to within the energy table's interpolation error, and the quadrature of the
    /// single-scattering lobe reproduces the library's `E`. Bounds: 4e-4 is the
    /// tables' measured interpolation error (2.8e-4, 1.8e-4) plus the error of the
    /// `E_avg` normalisation between roughness nodes (up to 3e-3 relative, times
    /// `1 - E(mu_o)`, measured 2.5e-4 at worst); 1e-8 is twice the measured agreement.
    #[test]
    fn compensated_mirror_is_white_in_the_albedo_study() {
        let study = albedo_study(true).unwrap();
        for k in 0..study.curves.len() {
            let (d, alpha, mu) = study.worst_deviation(k);
            assert!(
                d < 4e-4,
                "{}: {d:e} at alpha {alpha}, mu {mu}",
                study.curves[k].0
            );
        }
        assert!(study.worst_quadrature_check() < 1e-8);
        // Gold reflects less than the mirror, and compensation adds energy.
        for p in study.curves.iter().flat_map(|c| c.1.iter()) {
            assert!(p.gold_single < p.mirror_single && p.gold_compensated < 1.0);
            assert!(p.gold_compensated >= p.gold_single - 1e-12);
        }
    }

    #[test]
    fn phase_needs_a_table_and_others_refuse_one() {
        let args = |which, table: Option<&str>| PlotArgs {
            which,
            table: table.map(PathBuf::from),
            out: std::env::temp_dir().join("microscatter-cli-plot-unused"),
            quick: true,
        };
        let e = run(args(Which::Phase, None)).unwrap_err();
        assert!(e.contains("needs a medium table"), "{e}");
        let e = run(args(Which::MiePhase, Some("t.json"))).unwrap_err();
        assert!(e.contains("t.json") && e.contains("plot phase"), "{e}");
        let e = run(args(Which::Phase, Some("/nonexistent/t.json"))).unwrap_err();
        assert!(e.contains("/nonexistent/t.json"), "{e}");
    }

    #[test]
    fn names_and_wavelengths() {
        assert_eq!(
            file_safe("milk_fat3.5_protein3.4"),
            "milk_fat3.5_protein3.4"
        );
        assert_eq!(file_safe("fat globules/in water"), "fat_globules_in_water");
        assert_eq!(file_safe(".."), "medium");
        let grid: Vec<f64> = (0..=80).map(|i| 380.0 + 5.0 * i as f64).collect();
        let picked: Vec<f64> = phase_wavelengths(&grid).iter().map(|&i| grid[i]).collect();
        assert_eq!(picked, [450.0, 550.0, 650.0, 750.0]);
        assert_eq!(phase_wavelengths(&[500.0, 600.0]), [0, 1]);
        let short = [400.0, 410.0, 420.0, 430.0, 440.0];
        assert_eq!(phase_wavelengths(&short), [4]);
    }
}
