//! What a medium table needs to be accurate to a given relative error of its RGB
//! coefficients: Mie series terms, radius nodes of the size integration, and the step
//! of the wavelength grid.
//!
//! [`table_needs`] measures it for one configuration with the studies of
//! [`super::study`] (the same measurements `plots/medium_speed_accuracy` charts):
//!
//! - **Mie terms**: Wiscombe's `N(x)` at the largest size parameter the table meets,
//!   `x = 2 pi r_max n_host / lambda_min` over its own wavelengths (the library's
//!   series sums at least that many terms for every sphere);
//! - **radius nodes**: the cheapest fixed rule (15 nodes a panel in `ln r`) of
//!   [`SizeStudyOptions::quick`] whose worst error (relative `sigma_s`, `sigma_a`,
//!   absolute `g`, at 550 nm) against 512 panels is within the tolerance;
//! - **wavelength step**: the coarsest subsampling of the table's own grid (every
//!   2nd, 3rd, ... wavelength, ends kept) whose RGB band averages of `sigma_s`,
//!   `sigma_a` and `sigma_s (1 - g)` are within the tolerance of the full grid's (no
//!   Mie evaluation: the spectra are interpolated as the band averages do). Relative
//!   to the table's grid: a grid that is itself too coarse is not detected here
//!   (`plots/medium_speed_accuracy` measures the presets against 1 nm).
//!
//! `None` means that no rule tried was good enough: keep the table's own setting (the
//! adaptive default, or a finer grid).

use super::study::{size_integration_study, SizeMethod, SizeStudyOptions};
use super::{Medium, MediumError, MediumTable};
use crate::colorimetry::spectrum_to_rgb_bands;
use crate::mie::terms::wiscombe_terms;

/// The outcome of [`table_needs`].
#[derive(Debug, Clone, PartialEq)]
pub struct TableNeeds {
    /// The coefficient tolerance it was measured for.
    pub tolerance: f64,
    /// `2 pi r_max n_host / lambda_min` over the constituents.
    pub largest_size_parameter: f64,
    /// Wiscombe's number of terms there.
    pub mie_terms: usize,
    /// Radius nodes per continuous constituent of the cheapest fixed rule within the
    /// tolerance.
    pub radius_nodes: Option<usize>,
    /// The coarsest wavelength step within the tolerance.
    pub wavelength_step_nm: Option<f64>,
}

/// Measure what `table` (computed from its `config`) needs for coefficients within
/// `tolerance` (relative; `g` absolute). Well under a second for the presets (one
/// wavelength of a 512-panel integration is the costliest part).
pub fn table_needs(table: &MediumTable, tolerance: f64) -> Result<TableNeeds, MediumError> {
    let config = &table.config;
    let medium = Medium::new(config.clone())?;
    let lambda_min = medium
        .wavelengths_nm
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    let n_host = medium.host.at(lambda_min, "host")?.re;
    let r_max = medium
        .constituents
        .iter()
        .map(|c| c.distribution.radius_range_um().1)
        .fold(0.0, f64::max);
    let x = 2.0 * std::f64::consts::PI * r_max * n_host / (lambda_min * 1e-3);
    let size = size_integration_study(config, &SizeStudyOptions::quick(), &mut |_, _| {})?;
    let radius_nodes = size
        .points
        .iter()
        .filter_map(|p| match p.method {
            SizeMethod::Fixed { panels } if p.errors.worst() <= tolerance => Some(15 * panels),
            _ => None,
        })
        .min();
    Ok(TableNeeds {
        tolerance,
        largest_size_parameter: x,
        mie_terms: wiscombe_terms(x),
        radius_nodes,
        wavelength_step_nm: coarsest_step(table, tolerance),
    })
}

/// The coarsest subsampling of the table's grid within `tolerance` (module docs).
fn coarsest_step(table: &MediumTable, tolerance: f64) -> Option<f64> {
    let w = &table.wavelengths_nm;
    let n = w.len();
    let reduced: Vec<f64> = table
        .sigma_s_per_mm
        .iter()
        .zip(&table.g)
        .map(|(s, g)| s * (1.0 - g))
        .collect();
    let spectra = [&table.sigma_s_per_mm, &table.sigma_a_per_mm, &reduced];
    let full = spectra.map(|v| spectrum_to_rgb_bands(w, v));
    let rel = |a: f64, b: f64| {
        if b == 0.0 {
            (a - b).abs()
        } else {
            ((a - b) / b).abs()
        }
    };
    let mut best = None;
    for k in 2..n {
        if (n - 1) % k != 0 || (n - 1) / k < 2 {
            continue;
        }
        let keep: Vec<usize> = (0..n).step_by(k).collect();
        let ws: Vec<f64> = keep.iter().map(|&i| w[i]).collect();
        let worst = spectra
            .iter()
            .zip(&full)
            .flat_map(|(v, f)| {
                let sub: Vec<f64> = keep.iter().map(|&i| v[i]).collect();
                let b = spectrum_to_rgb_bands(&ws, &sub);
                (0..3).map(move |c| rel(b[c], f[c]))
            })
            .fold(0.0, f64::max);
        // Uniform grids only: the step is the spacing of the kept wavelengths.
        let step = ws[1] - ws[0];
        let uniform = ws
            .windows(2)
            .all(|p| ((p[1] - p[0]) - step).abs() < 1e-6 * step);
        if worst <= tolerance && uniform {
            best = Some(step);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::medium::presets;
    use crate::medium::table::compute;

    /// Skim milk (fat globules up to a few µm, casein micelles): a tighter tolerance
    /// never needs fewer radius nodes or allows a coarser wavelength grid; a loose one
    /// is met by some rule of each kind.
    #[test]
    fn tighter_tolerances_need_more() {
        let config = presets::milk(0.1, 3.4, 20.0).unwrap();
        let table = compute(config, &|_, _| {}).unwrap();
        let loose = table_needs(&table, 0.05).unwrap();
        let tight = table_needs(&table, 1e-5).unwrap();
        assert!(loose.largest_size_parameter > 1.0, "{loose:?}");
        assert_eq!(
            loose.mie_terms,
            wiscombe_terms(loose.largest_size_parameter)
        );
        let nodes = |n: &TableNeeds| n.radius_nodes.unwrap_or(usize::MAX);
        assert!(nodes(&tight) >= nodes(&loose), "{loose:?} {tight:?}");
        assert!(loose.radius_nodes.is_some(), "{loose:?}");
        let step = |n: &TableNeeds| n.wavelength_step_nm.unwrap_or(0.0);
        assert!(step(&tight) <= step(&loose), "{loose:?} {tight:?}");
        assert!(loose.wavelength_step_nm.is_some(), "{loose:?}");
        assert!(step(&tight) < step(&loose), "{loose:?} {tight:?}");
    }
}
