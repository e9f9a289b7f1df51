//! The medium table: a self-describing JSON file of spectral and RGB coefficients and
//! phase functions, what `microscatter medium` writes and the renderer reads.
//!
//! Top-level fields (units in the names; arrays aligned with `wavelengths_nm`):
//!
//! | field | meaning |
//! |---|---|
//! | `schema_version` | [`SCHEMA_VERSION`]; readers refuse other versions |
//! | `generator` | `{name, version}` of the program that wrote it |
//! | `name`, `description` | from the configuration |
//! | `config` | the whole input configuration, so the table can be regenerated |
//! | `wavelengths_nm` | vacuum wavelengths |
//! | `sigma_s_per_mm`, `sigma_a_per_mm`, `sigma_t_per_mm`, `g`, `sigma_s_reduced_per_mm`, `albedo` | bulk coefficients |
//! | `host_sigma_a_per_mm` | the host's own absorption `4 pi Im(n_host) / lambda_0` |
//! | `constituents[]` | per particle type: `name`, `number_density_per_um3`, `volume_fraction`, `mean_radius_um`, and per wavelength `c_ext_um2`, `c_sca_um2`, `c_abs_um2`, `g`, `sigma_s_per_mm`, `estimated_rel_error` |
//! | `phase` | `theta_deg` (non-uniform grid) and `p_per_sr[wavelength][angle]`, plus per wavelength the error of Henyey-Greenstein with the same `g` (`hg_error`) |
//! | `rgb` | `sigma_s_per_mm`, `sigma_a_per_mm`, `sigma_t_per_mm`, `g`, `sigma_s_reduced_per_mm`, `albedo` as `[R, G, B]`, with `method` and `band_centres_nm` |
//! | `integration` | the size-integration tolerance and the largest error estimates reached |

use serde::{Deserialize, Serialize};

use super::config::MediumConfig;
use super::{Medium, MediumError, SpectralSample};
use crate::colorimetry::{interpolate, rgb_band_centres_nm, spectrum_to_rgb_bands};
use crate::phase::{HgError, TabulatedPhase};

/// Version of the table layout.
pub const SCHEMA_VERSION: u32 = 1;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Generator {
    pub name: String,
    pub version: String,
}

impl Generator {
    pub fn this() -> Self {
        Generator {
            name: "microscatter".to_string(),
            version: env!("CARGO_PKG_VERSION").to_string(),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConstituentTable {
    pub name: String,
    pub number_density_per_um3: f64,
    pub volume_fraction: f64,
    /// Number-weighted mean radius.
    pub mean_radius_um: f64,
    pub c_ext_um2: Vec<f64>,
    pub c_sca_um2: Vec<f64>,
    pub c_abs_um2: Vec<f64>,
    pub g: Vec<f64>,
    pub sigma_s_per_mm: Vec<f64>,
    pub estimated_rel_error: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhaseTable {
    pub theta_deg: Vec<f64>,
    /// `p_per_sr[i][j]`: wavelength `i`, angle `j`; each row integrates to 1 over the
    /// sphere.
    pub p_per_sr: Vec<Vec<f64>>,
    /// Per wavelength: how far Henyey-Greenstein with the same `g` is from `p`.
    pub hg_error: Vec<HgError>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RgbCoefficients {
    pub sigma_s_per_mm: [f64; 3],
    pub sigma_a_per_mm: [f64; 3],
    pub sigma_t_per_mm: [f64; 3],
    pub g: [f64; 3],
    pub sigma_s_reduced_per_mm: [f64; 3],
    pub albedo: [f64; 3],
    /// How the channels were formed (see `crate::colorimetry`).
    pub method: String,
    /// The weighted-mean wavelength of each band.
    pub band_centres_nm: [f64; 3],
    /// Whether the table's wavelengths cover 400-700 nm in steps of at most 20 nm
    /// ([`rgb_coverage_ok`]). If not, the bands were averaged from what there is (a
    /// spectrum is held constant beyond its ends) and should not be used as colours;
    /// `microscatter medium --format` refuses them.
    pub complete: bool,
}

/// Whether wavelengths (ascending, nm) cover 400-700 nm with no gap wider than 20 nm,
/// so that the RGB band averages are meaningful.
pub fn rgb_coverage_ok(wavelengths_nm: &[f64]) -> bool {
    let (Some(&lo), Some(&hi)) = (wavelengths_nm.first(), wavelengths_nm.last()) else {
        return false;
    };
    lo <= 400.0
        && hi >= 700.0
        && wavelengths_nm
            .windows(2)
            .all(|w| w[1] - w[0] <= 20.0 || w[1] <= 400.0 || w[0] >= 700.0)
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IntegrationReport {
    pub rel_tol: f64,
    /// Largest estimated relative error of any constituent's cross sections.
    pub max_estimated_rel_error: f64,
    /// Largest Kronrod-Gauss difference of a phase function, integrated over the
    /// sphere.
    pub max_phase_l1_error: f64,
    /// Whether every size integral met the tolerance.
    pub converged: bool,
    pub mie_evaluations: usize,
    /// Largest `|I - 1|` over the wavelengths, `I = 2 pi int p dmu` of the phase
    /// function's interpolant on `phase.theta_deg` before the rows were normalised:
    /// how far the angle grid is from resolving the forward (diffraction) peak. The
    /// rows are normalised, so beyond [`PHASE_GRID_TOLERANCE`] the scattering away from
    /// the peak is off by the factor `I` (glass spheres of 1 cm in water on the default
    /// grid: `I` = 9.5, STABILITY.md). 0 in tables written before this field existed.
    #[serde(default)]
    pub max_phase_grid_error: f64,
}

/// The largest [`IntegrationReport::max_phase_grid_error`] at which a table's phase
/// function is trusted (1 %); beyond it `microscatter medium` warns and the renderer
/// refuses the table's tabulated phase function (its `g` stays exact).
pub const PHASE_GRID_TOLERANCE: f64 = 0.01;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MediumTable {
    pub schema_version: u32,
    pub generator: Generator,
    pub name: String,
    pub description: String,
    pub config: MediumConfig,
    pub wavelengths_nm: Vec<f64>,
    pub sigma_s_per_mm: Vec<f64>,
    pub sigma_a_per_mm: Vec<f64>,
    pub sigma_t_per_mm: Vec<f64>,
    pub g: Vec<f64>,
    pub sigma_s_reduced_per_mm: Vec<f64>,
    pub albedo: Vec<f64>,
    pub host_sigma_a_per_mm: Vec<f64>,
    pub constituents: Vec<ConstituentTable>,
    pub phase: PhaseTable,
    pub rgb: RgbCoefficients,
    pub integration: IntegrationReport,
}

/// The method string stored in `rgb.method`.
pub const RGB_METHOD: &str = "band average: each channel is the spectrum averaged with \
    weights max(0, sRGB colour-matching function of the channel) x D65 (CIE 1931 2 deg); \
    sigma_t = sigma_s + sigma_a, sigma_s' and albedo per channel from those";

fn albedo(s: f64, t: f64) -> f64 {
    if t > 0.0 {
        s / t
    } else {
        0.0
    }
}

/// Round to `digits` significant digits (keeps tables small; the phase function's own
/// accuracy is ~1e-4).
fn round_sig(v: f64, digits: i32) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let e = v.abs().log10().floor() as i32;
    let scale = 10f64.powi(digits - 1 - e);
    (v * scale).round() / scale
}

impl MediumTable {
    /// Whether the angle grid resolves the phase function's forward peak at every
    /// wavelength ([`PHASE_GRID_TOLERANCE`]).
    pub fn phase_grid_resolved(&self) -> bool {
        self.integration.max_phase_grid_error <= PHASE_GRID_TOLERANCE
    }

    /// Assemble the table from the samples of [`Medium::evaluate`].
    pub fn from_samples(
        medium: &Medium,
        samples: &[SpectralSample],
    ) -> Result<MediumTable, MediumError> {
        let w: Vec<f64> = samples.iter().map(|s| s.wavelength_nm).collect();
        let col = |f: fn(&SpectralSample) -> f64| samples.iter().map(f).collect::<Vec<f64>>();
        let sigma_s = col(|s| s.sigma_s_per_mm);
        let sigma_a = col(|s| s.sigma_a_per_mm);
        let sigma_t = col(|s| s.sigma_t_per_mm);
        let g = col(|s| s.g);
        let constituents = medium
            .constituents
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let per = |f: fn(&super::EnsembleAverage) -> f64| {
                    samples
                        .iter()
                        .map(|s| f(&s.constituents[i]))
                        .collect::<Vec<f64>>()
                };
                let n_per_mm = c.number_density_per_um3 * 1e3;
                ConstituentTable {
                    name: c.name.clone(),
                    number_density_per_um3: c.number_density_per_um3,
                    volume_fraction: c.volume_fraction,
                    mean_radius_um: c.distribution.moment_um(1.0),
                    c_ext_um2: per(|a| a.c_ext_um2),
                    c_sca_um2: per(|a| a.c_sca_um2),
                    c_abs_um2: per(|a| a.c_abs_um2),
                    g: per(|a| a.g),
                    sigma_s_per_mm: per(|a| a.c_sca_um2)
                        .into_iter()
                        .map(|c| c * n_per_mm)
                        .collect(),
                    estimated_rel_error: per(|a| a.estimated_rel_error),
                }
            })
            .collect();
        let hg = samples
            .iter()
            .map(|s| {
                TabulatedPhase::new(&medium.theta_deg, &s.phase)
                    .and_then(|table| HgError::with_g(&table, s.g))
                    .map_err(|e| MediumError::Config {
                        field: format!("phase function at {} nm", s.wavelength_nm),
                        value: format!("g = {}", s.g),
                        reason: format!("no Henyey-Greenstein comparison is possible: {e}"),
                    })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let p_per_sr = samples
            .iter()
            .map(|s| s.phase.iter().map(|&p| round_sig(p, 7)).collect())
            .collect();

        // RGB band averages of sigma_s, sigma_a, and of g weighted by sigma_s (so that
        // sigma_s g, the quantity that adds over constituents, is what is averaged).
        let rgb_s = spectrum_to_rgb_bands(&w, &sigma_s);
        let rgb_a = spectrum_to_rgb_bands(&w, &sigma_a);
        let sg: Vec<f64> = sigma_s.iter().zip(&g).map(|(s, g)| s * g).collect();
        let rgb_sg = spectrum_to_rgb_bands(&w, &sg);
        let rgb_g = [0, 1, 2].map(|c| {
            if rgb_s[c] > 0.0 {
                rgb_sg[c] / rgb_s[c]
            } else {
                0.0
            }
        });
        let rgb_t = [0, 1, 2].map(|c| rgb_s[c] + rgb_a[c]);
        let rgb = RgbCoefficients {
            sigma_s_per_mm: rgb_s,
            sigma_a_per_mm: rgb_a,
            sigma_t_per_mm: rgb_t,
            g: rgb_g,
            sigma_s_reduced_per_mm: [0, 1, 2].map(|c| rgb_s[c] * (1.0 - rgb_g[c])),
            albedo: [0, 1, 2].map(|c| albedo(rgb_s[c], rgb_t[c])),
            method: RGB_METHOD.to_string(),
            band_centres_nm: rgb_band_centres_nm(),
            complete: rgb_coverage_ok(&w),
        };
        let averages = samples.iter().flat_map(|s| s.constituents.iter());
        let integration = IntegrationReport {
            rel_tol: medium.integration.rel_tol,
            max_estimated_rel_error: averages
                .clone()
                .map(|a| a.estimated_rel_error)
                .fold(0.0, f64::max),
            max_phase_l1_error: averages
                .clone()
                .map(|a| a.phase_l1_error)
                .fold(0.0, f64::max),
            converged: averages.clone().all(|a| a.converged),
            mie_evaluations: averages.map(|a| a.evaluations).sum(),
            max_phase_grid_error: samples
                .iter()
                .filter_map(|s| TabulatedPhase::new(&medium.theta_deg, &s.phase).ok())
                .map(|t| (t.input_integral() - 1.0).abs())
                .fold(0.0, f64::max),
        };
        Ok(MediumTable {
            schema_version: SCHEMA_VERSION,
            generator: Generator::this(),
            name: medium.config.name.clone(),
            description: medium.config.description.clone(),
            config: medium.config.clone(),
            sigma_s_reduced_per_mm: sigma_s.iter().zip(&g).map(|(s, g)| s * (1.0 - g)).collect(),
            albedo: sigma_s
                .iter()
                .zip(&sigma_t)
                .map(|(&s, &t)| albedo(s, t))
                .collect(),
            host_sigma_a_per_mm: col(|s| s.host_sigma_a_per_mm),
            wavelengths_nm: w,
            sigma_s_per_mm: sigma_s,
            sigma_a_per_mm: sigma_a,
            sigma_t_per_mm: sigma_t,
            g,
            constituents,
            phase: PhaseTable {
                theta_deg: medium.theta_deg.clone(),
                p_per_sr,
                hg_error: hg,
            },
            rgb,
            integration,
        })
    }

    /// The tabulated phase function at wavelength index `i` (exact sampling by its CDF;
    /// see [`TabulatedPhase`]), for renderers.
    pub fn phase_function(&self, i: usize) -> Result<TabulatedPhase, String> {
        let row = self.phase.p_per_sr.get(i).ok_or_else(|| {
            format!(
                "wavelength index {i} is outside the table ({} wavelengths)",
                self.wavelengths_nm.len()
            )
        })?;
        TabulatedPhase::new(&self.phase.theta_deg, row)
            .map_err(|e| format!("phase function at {} nm: {e}", self.wavelengths_nm[i]))
    }

    /// The wavelengths and the phase table's rows, one per wavelength (an error if they
    /// do not match).
    fn phase_rows(&self) -> Result<(&[f64], &[Vec<f64>]), String> {
        let (w, rows) = (&self.wavelengths_nm, &self.phase.p_per_sr);
        if rows.len() != w.len() || w.is_empty() {
            return Err(format!(
                "phase table has {} rows for {} wavelengths",
                rows.len(),
                w.len()
            ));
        }
        Ok((w, rows))
    }

    /// The phase function of each RGB band (red, green, blue), for RGB renderers: at
    /// every angle node the band average of `sigma_s(lambda) p(lambda, theta)` divided
    /// by the band average of `sigma_s` (the same band weights as [`RgbCoefficients`]).
    /// This is the angular distribution of the light the band scatters, so its mean
    /// cosine is `rgb.g` up to the interpolation of the table, and it is normalised
    /// because every `p(lambda, .)` is.
    pub fn rgb_phase_functions(&self) -> Result<[TabulatedPhase; 3], String> {
        let (w, rows) = self.phase_rows()?;
        let sigma_s = spectrum_to_rgb_bands(w, &self.sigma_s_per_mm);
        let nodes = self.phase.theta_deg.len();
        let mut bands = [
            Vec::with_capacity(nodes),
            Vec::with_capacity(nodes),
            Vec::with_capacity(nodes),
        ];
        let mut column = vec![0.0; w.len()];
        for j in 0..nodes {
            for (i, row) in rows.iter().enumerate() {
                let p = row.get(j).copied().ok_or_else(|| {
                    format!(
                        "phase row at {} nm has {} values for {nodes} angles",
                        w[i],
                        row.len()
                    )
                })?;
                column[i] = self.sigma_s_per_mm[i] * p;
            }
            let band = spectrum_to_rgb_bands(w, &column);
            for (c, values) in bands.iter_mut().enumerate() {
                values.push(if sigma_s[c] > 0.0 {
                    band[c] / sigma_s[c]
                } else {
                    1.0 / (4.0 * std::f64::consts::PI)
                });
            }
        }
        let make = |c: usize| {
            TabulatedPhase::new(&self.phase.theta_deg, &bands[c])
                .map_err(|e| format!("phase function of RGB band {c}: {e}"))
        };
        Ok([make(0)?, make(1)?, make(2)?])
    }

    /// Scattering and absorption coefficients (per mm) and `g` with one wavelength per
    /// channel, `wavelengths_nm[c]` for channel `c` (linear interpolation in the
    /// table's wavelengths, held constant beyond its ends): the coefficients of one
    /// pass of a spectral render ([`crate::colorimetry::rgb_band_strata`]).
    pub fn channels_at(&self, wavelengths_nm: [f64; 3]) -> ([f64; 3], [f64; 3], [f64; 3]) {
        let w = &self.wavelengths_nm;
        let at = |values: &[f64]| wavelengths_nm.map(|l| interpolate(w, values, l));
        (
            at(&self.sigma_s_per_mm),
            at(&self.sigma_a_per_mm),
            at(&self.g),
        )
    }

    /// The phase functions with one wavelength per channel: the table's rows at the two
    /// wavelengths around `wavelengths_nm[c]`, mixed with the weights of linear
    /// interpolation times their scattering coefficients (what scatters at the
    /// interpolated `sigma_s`), as [`MediumTable::rgb_phase_functions`] mixes a band.
    pub fn phase_functions_at(
        &self,
        wavelengths_nm: [f64; 3],
    ) -> Result<[TabulatedPhase; 3], String> {
        let (w, rows) = self.phase_rows()?;
        let nodes = self.phase.theta_deg.len();
        let make = |c: usize| {
            let l = wavelengths_nm[c];
            // Rows i and j with weights (1 - t, t), as `interpolate` picks them.
            let (i, j, t) = if w.len() == 1 || l <= w[0] {
                (0, 0, 0.0)
            } else if l >= w[w.len() - 1] {
                (w.len() - 1, w.len() - 1, 0.0)
            } else {
                let j = w.partition_point(|&x| x <= l);
                (j - 1, j, (l - w[j - 1]) / (w[j] - w[j - 1]))
            };
            let (a, b) = (
                (1.0 - t) * self.sigma_s_per_mm[i],
                t * self.sigma_s_per_mm[j],
            );
            let mut values = Vec::with_capacity(nodes);
            for k in 0..nodes {
                let (pi, pj) = (rows[i].get(k), rows[j].get(k));
                let (Some(&pi), Some(&pj)) = (pi, pj) else {
                    return Err(format!(
                        "phase rows at {} and {} nm have fewer than {nodes} values",
                        w[i], w[j]
                    ));
                };
                values.push(if a + b > 0.0 {
                    (a * pi + b * pj) / (a + b)
                } else {
                    (1.0 - t) * pi + t * pj
                });
            }
            TabulatedPhase::new(&self.phase.theta_deg, &values)
                .map_err(|e| format!("phase function at {l:.1} nm: {e}"))
        };
        Ok([make(0)?, make(1)?, make(2)?])
    }

    /// Read a table, checking the schema version.
    pub fn from_json(text: &str) -> Result<MediumTable, String> {
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| format!("not JSON: {e}"))?;
        match value.get("schema_version").and_then(|v| v.as_u64()) {
            Some(v) if v == SCHEMA_VERSION as u64 => {}
            Some(v) => {
                return Err(format!(
                    "schema_version is {v}, but this microscatter reads version {SCHEMA_VERSION}"
                ))
            }
            None => return Err("no schema_version: not a microscatter medium table".to_string()),
        }
        serde_json::from_value(value).map_err(|e| format!("malformed medium table: {e}"))
    }

    /// Serialise as JSON: pretty-printed objects, with each array of numbers on one
    /// line (a table stays readable and diffable, and a third of the size).
    pub fn to_json(&self) -> String {
        collapse_number_arrays(&serde_json::to_string_pretty(self).expect("tables serialise"))
    }
}

/// Join the lines of every innermost JSON array whose elements are all numbers onto the
/// line of its opening bracket.
fn collapse_number_arrays(pretty: &str) -> String {
    let lines: Vec<&str> = pretty.lines().collect();
    let mut out = String::with_capacity(pretty.len());
    let mut i = 0;
    while i < lines.len() {
        let line = lines[i];
        if line.ends_with('[') {
            // Find the closing line and check that everything between is a number.
            let mut j = i + 1;
            let mut numbers = Vec::new();
            while j < lines.len() {
                let t = lines[j].trim();
                if t.starts_with(']') {
                    break;
                }
                let v = t.trim_end_matches(',');
                if v.parse::<f64>().is_err() {
                    break;
                }
                numbers.push(v);
                j += 1;
            }
            if j < lines.len() && lines[j].trim().starts_with(']') && !numbers.is_empty() {
                out.push_str(line);
                out.push_str(&numbers.join(", "));
                out.push_str(lines[j].trim());
                out.push('\n');
                i = j + 1;
                continue;
            }
        }
        out.push_str(line);
        out.push('\n');
        i += 1;
    }
    out.pop();
    out
}

/// Compute the table of a configuration (all wavelengths in parallel).
pub fn compute(
    config: MediumConfig,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<MediumTable, super::MediumError> {
    let medium = Medium::new(config)?;
    let samples = medium.evaluate(progress)?;
    MediumTable::from_samples(&medium, &samples)
}
