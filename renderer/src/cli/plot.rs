//! `microscatter plot`: write charts (SVG and PNG).

use std::path::{Path, PathBuf};
use std::time::Duration;

use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use num_complex::Complex64;

use microscatter::mie::mie;
use microscatter::mie::reference::{reference_set, ReferenceCase, ReferenceSet};
use microscatter::mie::study::{convergence, measure, METHODS};
use microscatter::plot::{Chart, Figure, LegendPosition, Scale, Series};

use super::CliResult;

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Which {
    /// Error of Q_ext and S against the number of terms; time against error per method.
    MieConvergence,
    /// Phase functions and polarisation of a few spheres.
    MiePhase,
    /// Every chart.
    All,
}

#[derive(Args)]
pub struct PlotArgs {
    /// Which chart(s) to write.
    #[arg(value_enum)]
    which: Which,
    /// Output directory (created if missing).
    #[arg(long, default_value = "plots")]
    out: PathBuf,
    /// Shorter timing runs (noisier times, same errors).
    #[arg(long)]
    quick: bool,
}

pub fn run(args: PlotArgs) -> CliResult {
    write_charts(args.which, &args.out, args.quick, &reference_set()).map(|written| {
        for path in written {
            println!("wrote {}", path.display());
        }
    })
}

/// Write the chosen charts into `out`; returns the files written.
pub fn write_charts(
    which: Which,
    out: &Path,
    quick: bool,
    set: &ReferenceSet,
) -> Result<Vec<PathBuf>, String> {
    std::fs::create_dir_all(out)
        .map_err(|e| format!("creating output directory {}: {e}", out.display()))?;
    let mut written = Vec::new();
    if matches!(which, Which::MieConvergence | Which::All) {
        written.extend(mie_convergence_chart(set, out)?);
        written.extend(mie_speed_accuracy_chart(set, out, quick)?);
    }
    if matches!(which, Which::MiePhase | Which::All) {
        written.extend(mie_phase_chart(out)?);
    }
    Ok(written)
}

fn progress(len: usize, what: &str) -> ProgressBar {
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
