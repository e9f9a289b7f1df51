//! `plot advisor`: the advisor's phase and colour criteria measured for every named
//! medium against the variable they depend on, the object's optical thickness.
//!
//! For each committed preset (the tables of `tables/`, computed here as `demo` does)
//! and each slab thickness, [`advise_medium`] runs its random walk in a slab of that
//! many reduced mean free paths (of the green channel) with the table's RGB
//! coefficients, no refractive boundary and even light, and measures:
//!
//! - **phase**: the relative error of the light leaving when Henyey-Greenstein of the
//!   same `g` replaces the band's Mie phase function, `s L1 / 2` (`s` the walk's share of
//!   singly scattered light, `L1` the table's HG distance);
//! - **colour**: the relative error of RGB transport of band-averaged coefficients
//!   against band-averaged spectral transport.
//!
//! The advisor has no fixed thresholds: a criterion takes the cheap option where its
//! measured error is within the tolerance, so the chart shows, per medium, the
//! thickness at which each cheap option stops being good enough for a tolerance (the
//! lines at 1 % and at the default 5 %).

use std::path::{Path, PathBuf};

use microscatter::advisor::{advise_medium, AdvisorOptions, Channels, MediumCase, Shape, Spectra};
use microscatter::medium::table::compute;
use microscatter::medium::MediumTable;
use microscatter::phase::HgError;
use microscatter::plot::palette::series_colour;
use microscatter::plot::{Chart, Figure, LegendPosition, Marker, Scale, Series};

use super::medium::committed_presets;

/// Errors below this are drawn at it (log axis).
const FLOOR: f64 = 1e-5;

/// One medium's errors along the thickness sweep.
struct MediumCurve {
    name: String,
    /// (thickness in reduced mean free paths, phase error, colour error).
    points: Vec<(f64, f64, f64)>,
}

/// The advisor's case for `table` in a slab `thickness_mm` thick.
fn case(table: &MediumTable, thickness_mm: f64) -> Result<MediumCase, String> {
    let rgb = &table.rgb;
    let channels = Channels {
        sigma_a: rgb.sigma_a_per_mm,
        sigma_s: rgb.sigma_s_per_mm,
        g: rgb.g,
    };
    let bands = table.rgb_phase_functions()?;
    let mut l1 = [0.0; 3];
    for c in 0..3 {
        l1[c] = HgError::with_g(&bands[c], rgb.g[c])
            .map_err(|e| format!("{}: band {c}: {e}", table.name))?
            .l1;
    }
    Ok(MediumCase {
        channels,
        eta: 1.0,
        shape: Shape::Slab {
            thickness: thickness_mm,
        },
        diffusion_blocker: Some("a chart of the phase and colour criteria".into()),
        homogeneous: true,
        spectra: Some(Spectra {
            wavelengths_nm: table.wavelengths_nm.clone(),
            sigma_a: table.sigma_a_per_mm.clone(),
            sigma_s: table.sigma_s_per_mm.clone(),
            g: table.g.clone(),
        }),
        hg_l1: Some(l1),
    })
}

/// Writes `advisor_criteria.{svg,png}` into `out`.
pub fn advisor_criteria_chart(out: &Path, quick: bool) -> Result<Vec<PathBuf>, String> {
    let thicknesses: &[f64] = if quick {
        &[0.1, 1.0, 10.0, 100.0]
    } else {
        &[0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0]
    };
    let options = AdvisorOptions {
        walks: if quick { 1000 } else { 4000 },
        ..AdvisorOptions::new(0.05).map_err(|e| e.to_string())?
    };
    let start = std::time::Instant::now();
    let mut curves = Vec::new();
    for (stem, config) in committed_presets()? {
        let table = compute(config, &|_, _| {}).map_err(|e| format!("{stem}: {e}"))?;
        let mfp_mm = 1.0 / (table.rgb.sigma_a_per_mm[1] + table.rgb.sigma_s_reduced_per_mm[1]);
        let mut points = Vec::new();
        for &t in thicknesses {
            let advice = advise_medium(&case(&table, t * mfp_mm)?, &options)
                .map_err(|e| format!("{stem} at {t} mfp: {e}"))?;
            let phase = advice.phase_advice.cheap_error.unwrap_or(f64::NAN);
            let colour = advice.color_advice.cheap_error.unwrap_or(f64::NAN);
            points.push((t, phase, colour));
        }
        println!(
            "  {stem:<26} albedo' {:.4} g {:.3}:  phase {}  colour {}",
            table.rgb.sigma_s_reduced_per_mm[1]
                / (table.rgb.sigma_a_per_mm[1] + table.rgb.sigma_s_reduced_per_mm[1]),
            table.rgb.g[1],
            points
                .iter()
                .map(|p| format!("{:.2}%", 100.0 * p.1))
                .collect::<Vec<_>>()
                .join(" "),
            points
                .iter()
                .map(|p| format!("{:.2}%", 100.0 * p.2))
                .collect::<Vec<_>>()
                .join(" ")
        );
        curves.push(MediumCurve {
            name: stem.to_string(),
            points,
        });
    }
    println!(
        "advisor criteria: {} media x {} thicknesses in {:.1} s",
        curves.len(),
        thicknesses.len(),
        start.elapsed().as_secs_f64()
    );
    let panel = |title: &str, y_label: &str, pick: fn(&(f64, f64, f64)) -> f64| {
        let mut chart = Chart::new(title)
            .x_label("slab thickness (reduced mean free paths, green band)")
            .y_label(y_label)
            .x_scale(Scale::Log10)
            .y_scale(Scale::Log10)
            .y_range(FLOOR, 1.0)
            .hline(0.05, "5 % (default tolerance)")
            .hline(0.01, "1 %");
        for (i, c) in curves.iter().enumerate() {
            let pts: Vec<(f64, f64)> = c
                .points
                .iter()
                .filter(|p| pick(p).is_finite())
                .map(|p| (p.0, pick(p).max(FLOOR)))
                .collect();
            chart = chart.series(
                Series::line_points(c.name.clone(), pts)
                    .colour(series_colour(i))
                    .marker(Marker::Circle),
            );
        }
        chart.legend(LegendPosition::Auto)
    };
    let figure = Figure::new(2)
        .panel(panel(
            "Phase: HG instead of the Mie table (error s L1 / 2)",
            "relative error of the light leaving",
            |p| p.1,
        ))
        .panel(panel(
            "Colour: RGB bands instead of spectral transport",
            "relative error of the light leaving",
            |p| p.2,
        ));
    let saved = figure
        .save(out, "advisor_criteria")
        .map_err(|e| e.to_string())?;
    Ok(vec![saved.svg, saved.png])
}
