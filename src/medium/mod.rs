//! Participating media from particles: bulk scattering and absorption coefficients,
//! asymmetry parameter and phase function per wavelength, for a mixture of particle
//! types in a host (Frisvad, Christensen & Jensen 2007, "Computing the scattering
//! properties of participating media using Lorenz-Mie theory", ACM TOG 26(3)).
//!
//! # Bulk coefficients
//! For particle types `i` with number densities `N_i` (per µm³) and mean cross
//! sections `<C>_i` over their size distributions (see [`ensemble`] and the
//! definitions in [`crate::mie::host`]):
//!
//! - `sigma_s = sum N_i <C_sca>_i`
//! - `sigma_t = sum N_i <C_ext>_i + 4 pi Im(n_host) / lambda_0`
//! - `sigma_a = sigma_t - sigma_s` (host absorption over the whole volume plus the
//!   particles' `C_abs`, which may be negative: this is how Frisvad et al. combine
//!   them, the particles' apparent cross sections accounting for the host they displace)
//! - `g = sum N_i <g C_sca>_i / sigma_s`, `sigma_s' = sigma_s (1 - g)`
//! - `p(theta) = sum N_i <C_sca p>_i / sigma_s`.
//!
//! Coefficients are per mm in the tables (`sigma_per_mm = 1000 * sigma_per_um`).
//! Number density from a volume fraction: `N = phi / <4/3 pi r^3>`.

pub mod config;
pub mod ensemble;
pub mod material;
pub mod needs;
pub mod presets;
pub mod size_distribution;
pub mod study;
pub mod table;

use std::f64::consts::PI;
use std::fmt;
use std::sync::atomic::{AtomicUsize, Ordering};

use num_complex::Complex64;
use rayon::prelude::*;

pub use config::{
    default_theta_grid_deg, AbsorberSpec, HostSpec, IorSpec, MediumConfig, ParticleSpec,
    WavelengthSpec,
};
pub use ensemble::{average_over_sizes, EnsembleAverage, SizeIntegration};
pub use material::{IndexSpectrum, MaterialError, MolarAbsorber, ABSORBER_NAMES, MATERIAL_NAMES};
pub use size_distribution::{SizeDistribution, SizeError, SizeSpec, Weighting};
pub use table::MediumTable;

use crate::mie::{MieError, SphereSolver};

/// Why a medium could not be computed. Each variant names the field and value.
#[derive(Debug, Clone, PartialEq)]
pub enum MediumError {
    /// A configuration field is invalid.
    Config {
        field: String,
        value: String,
        reason: String,
    },
    Material {
        field: String,
        error: MaterialError,
    },
    Size {
        particle: String,
        error: SizeError,
    },
    Mie {
        particle: String,
        wavelength_nm: f64,
        error: MieError,
    },
}

impl fmt::Display for MediumError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MediumError::Config {
                field,
                value,
                reason,
            } => write!(f, "{field} is {value}, but {reason}"),
            MediumError::Material { field, error } => write!(f, "{field}: {error}"),
            MediumError::Size { particle, error } => {
                write!(f, "particle \"{particle}\": size.{error}")
            }
            MediumError::Mie {
                particle,
                wavelength_nm,
                error,
            } => write!(f, "particle \"{particle}\" at {wavelength_nm} nm: {error}"),
        }
    }
}

impl std::error::Error for MediumError {}

fn config_error(field: impl Into<String>, value: impl fmt::Display, reason: &str) -> MediumError {
    MediumError::Config {
        field: field.into(),
        value: value.to_string(),
        reason: reason.to_string(),
    }
}

/// Largest host attenuation across one particle, `alpha = 4 pi r Im(n_host) /
/// lambda_0`, that a medium accepts (see `crate::mie::host`).
pub const MAX_HOST_ATTENUATION: f64 = 1.0;

/// A refractive index resolved to a function of wavelength.
#[derive(Debug, Clone)]
pub enum Ior {
    Constant(Complex64),
    Spectrum(IndexSpectrum),
}

impl Ior {
    fn resolve(spec: &IorSpec, field: &str) -> Result<Ior, MediumError> {
        match spec {
            IorSpec::Constant([re, im]) => {
                if !(re.is_finite() && *re > 0.0) {
                    return Err(config_error(
                        format!("{field}[0]"),
                        re,
                        "the real part must be a finite number > 0",
                    ));
                }
                if !(im.is_finite() && *im >= 0.0) {
                    return Err(config_error(
                        format!("{field}[1]"),
                        im,
                        "the imaginary part must be >= 0 (n + ik, k >= 0 absorbing; \
                         flip the sign if your data use n - ik)",
                    ));
                }
                Ok(Ior::Constant(Complex64::new(*re, *im)))
            }
            IorSpec::Material(name) => {
                IndexSpectrum::builtin(name)
                    .map(Ior::Spectrum)
                    .map_err(|error| MediumError::Material {
                        field: field.to_string(),
                        error,
                    })
            }
        }
    }

    fn at(&self, wavelength_nm: f64, field: &str) -> Result<Complex64, MediumError> {
        match self {
            Ior::Constant(c) => Ok(*c),
            Ior::Spectrum(s) => s.at(wavelength_nm).map_err(|error| MediumError::Material {
                field: field.to_string(),
                error,
            }),
        }
    }
}

/// One validated particle type.
#[derive(Debug, Clone)]
pub struct Constituent {
    pub name: String,
    pub ior: Ior,
    pub distribution: SizeDistribution,
    pub number_density_per_um3: f64,
    pub volume_fraction: f64,
}

/// A validated medium, ready to evaluate.
#[derive(Debug, Clone)]
pub struct Medium {
    pub config: MediumConfig,
    pub wavelengths_nm: Vec<f64>,
    pub host: Ior,
    /// Dissolved absorbers of the host and their concentrations (mol/L).
    pub absorbers: Vec<(MolarAbsorber, f64)>,
    pub constituents: Vec<Constituent>,
    pub theta_deg: Vec<f64>,
    pub integration: SizeIntegration,
}

/// Everything computed at one wavelength.
#[derive(Debug, Clone, PartialEq)]
pub struct SpectralSample {
    pub wavelength_nm: f64,
    pub host_sigma_a_per_mm: f64,
    /// Per constituent, in the order of the configuration.
    pub constituents: Vec<EnsembleAverage>,
    pub sigma_s_per_mm: f64,
    pub sigma_a_per_mm: f64,
    pub sigma_t_per_mm: f64,
    pub g: f64,
    /// Phase function (per sr) at the medium's `theta_deg`.
    pub phase: Vec<f64>,
}

fn wavelengths(spec: &WavelengthSpec) -> Result<Vec<f64>, MediumError> {
    let list = match spec {
        WavelengthSpec::List(v) => v.clone(),
        WavelengthSpec::Range { from, to, step } => {
            if !(step.is_finite() && *step > 0.0) {
                return Err(config_error("wavelengths_nm.step", step, "it must be > 0"));
            }
            if !(from.is_finite() && to.is_finite() && to >= from) {
                return Err(config_error(
                    "wavelengths_nm.to",
                    to,
                    &format!("it must be a number >= from ({from})"),
                ));
            }
            let n = ((to - from) / step + 1e-9).floor() as usize;
            if n > 100_000 {
                return Err(config_error(
                    "wavelengths_nm.step",
                    step,
                    "it gives over 1e5 wavelengths",
                ));
            }
            (0..=n).map(|i| from + step * i as f64).collect()
        }
    };
    if list.is_empty() {
        return Err(config_error(
            "wavelengths_nm",
            "[]",
            "at least one wavelength is needed",
        ));
    }
    for (i, &w) in list.iter().enumerate() {
        if !(w.is_finite() && w > 0.0) {
            return Err(config_error(
                format!("wavelengths_nm[{i}]"),
                w,
                "it must be > 0",
            ));
        }
        if i > 0 && w <= list[i - 1] {
            return Err(config_error(
                format!("wavelengths_nm[{i}]"),
                w,
                &format!("wavelengths must ascend (previous {})", list[i - 1]),
            ));
        }
    }
    Ok(list)
}

fn theta_grid(spec: &Option<Vec<f64>>) -> Result<Vec<f64>, MediumError> {
    let Some(t) = spec else {
        return Ok(default_theta_grid_deg());
    };
    if t.len() < 2 || t[0] != 0.0 || *t.last().unwrap_or(&0.0) != 180.0 {
        return Err(config_error(
            "phase_angles_deg",
            format!("{} angles from {:?} to {:?}", t.len(), t.first(), t.last()),
            "it must run from exactly 0 to exactly 180 degrees",
        ));
    }
    for i in 1..t.len() {
        if t[i].partial_cmp(&t[i - 1]) != Some(std::cmp::Ordering::Greater) {
            return Err(config_error(
                format!("phase_angles_deg[{i}]"),
                t[i],
                "angles must ascend",
            ));
        }
    }
    Ok(t.clone())
}

impl Medium {
    /// Validate a configuration: every field, every material at every wavelength, every
    /// size distribution and concentration.
    pub fn new(config: MediumConfig) -> Result<Medium, MediumError> {
        let wavelengths_nm = wavelengths(&config.wavelengths_nm)?;
        let host = Ior::resolve(&config.host.ior, "host.ior")?;
        for &w in &wavelengths_nm {
            host.at(w, "host.ior")?;
        }
        let mut absorbers = Vec::new();
        for (i, a) in config.host.absorbers.iter().enumerate() {
            let field = format!("host.absorbers[{i}]");
            let spectrum =
                MolarAbsorber::builtin(&a.name).map_err(|error| MediumError::Material {
                    field: format!("{field}.name"),
                    error,
                })?;
            if !(a.mol_per_l.is_finite() && a.mol_per_l >= 0.0) {
                return Err(config_error(
                    format!("{field}.mol_per_l"),
                    a.mol_per_l,
                    "it must be a finite number >= 0",
                ));
            }
            for &w in &wavelengths_nm {
                spectrum.at(w).map_err(|error| MediumError::Material {
                    field: field.clone(),
                    error,
                })?;
            }
            absorbers.push((spectrum, a.mol_per_l));
        }
        if config.particles.is_empty() {
            return Err(config_error(
                "particles",
                "[]",
                "at least one particle type is needed",
            ));
        }
        let mut constituents = Vec::new();
        let mut total_fraction = 0.0;
        for (i, p) in config.particles.iter().enumerate() {
            let field = format!("particles[{i}]");
            let ior = Ior::resolve(&p.ior, &format!("{field}.ior"))?;
            for &w in &wavelengths_nm {
                ior.at(w, &format!("{field}.ior"))?;
            }
            let distribution = p.size.build().map_err(|error| MediumError::Size {
                particle: p.name.clone(),
                error,
            })?;
            let volume = distribution.mean_volume_um3();
            let (n, phi) = match (p.number_density_per_um3, p.volume_fraction) {
                (Some(_), Some(_)) | (None, None) => {
                    return Err(config_error(
                        field.clone(),
                        format!("\"{}\"", p.name),
                        "give exactly one of number_density_per_um3 and volume_fraction",
                    ))
                }
                (Some(n), None) => {
                    if !(n.is_finite() && n >= 0.0) {
                        return Err(config_error(
                            format!("{field}.number_density_per_um3"),
                            n,
                            "it must be a finite number >= 0",
                        ));
                    }
                    (n, n * volume)
                }
                (None, Some(phi)) => {
                    if !(phi > 0.0 && phi < 1.0) {
                        return Err(config_error(
                            format!("{field}.volume_fraction"),
                            phi,
                            "it must lie in (0, 1)",
                        ));
                    }
                    (distribution.number_density_from_volume_fraction(phi), phi)
                }
            };
            total_fraction += phi;
            constituents.push(Constituent {
                name: p.name.clone(),
                ior,
                distribution,
                number_density_per_um3: n,
                volume_fraction: phi,
            });
        }
        if total_fraction >= 1.0 {
            return Err(config_error(
                "particles",
                format!("a total volume fraction of {total_fraction}"),
                "the particles must fill less than the whole volume",
            ));
        }
        let rel_tol = config.size_integration.rel_tol;
        if !(rel_tol > 0.0 && rel_tol < 1.0) {
            return Err(config_error(
                "size_integration.rel_tol",
                rel_tol,
                "it must lie in (0, 1)",
            ));
        }
        let theta_deg = theta_grid(&config.phase_angles_deg)?;
        let phase_tol = config.size_integration.phase_tol;
        if !(phase_tol > 0.0 && phase_tol <= 2.0) {
            return Err(config_error(
                "size_integration.phase_tol",
                phase_tol,
                "it must lie in (0, 2]",
            ));
        }
        let integration = SizeIntegration {
            rel_tol,
            max_panels: config.size_integration.max_panels.max(1),
            phase_tol,
            fixed_panels: None,
        };
        Ok(Medium {
            config,
            wavelengths_nm,
            host,
            absorbers,
            constituents,
            theta_deg,
            integration,
        })
    }

    /// `mu = cos theta` of the phase grid (exact at 0 and 180 degrees).
    pub fn mu(&self) -> Vec<f64> {
        crate::mie::angles_to_mu(&self.theta_deg).expect("validated angles")
    }

    /// Everything at one wavelength.
    pub fn sample(
        &self,
        solver: &mut SphereSolver,
        wavelength_nm: f64,
        mu: &[f64],
    ) -> Result<SpectralSample, MediumError> {
        let lambda_um = wavelength_nm * 1e-3;
        let mut host = self.host.at(wavelength_nm, "host.ior")?;
        for (absorber, c) in &self.absorbers {
            host.im +=
                absorber
                    .added_k(*c, wavelength_nm)
                    .map_err(|error| MediumError::Material {
                        field: "host.absorbers".to_string(),
                        error,
                    })?;
        }
        // 4 pi k / lambda per µm, times 1000 per mm.
        let host_sigma_a_per_mm = 4.0 * PI * host.im / lambda_um * 1e3;
        let mut averages = Vec::with_capacity(self.constituents.len());
        let (mut sigma_s, mut sigma_ext, mut g_sum) = (0.0, 0.0, 0.0);
        let mut phase = vec![0.0; mu.len()];
        for c in &self.constituents {
            let ior = c.ior.at(wavelength_nm, &c.name)?;
            // The far-field cross sections grow like e^alpha in an absorbing host; past
            // alpha ~ 1 they no longer describe a particle seen from a distance.
            let alpha = 4.0 * PI * c.distribution.radius_range_um().1 * host.im / lambda_um;
            if alpha > MAX_HOST_ATTENUATION {
                return Err(config_error(
                    format!("particles \"{}\" at {wavelength_nm} nm", c.name),
                    format!(
                        "alpha = 4 pi r Im(n_host) / lambda = {alpha:.3e} at the largest \
                         radius"
                    ),
                    &format!(
                        "the cross sections in an absorbing host (Frisvad et al. 2007) hold \
                         for alpha <= {MAX_HOST_ATTENUATION}: the host absorbs too much \
                         across one particle; use smaller particles or a less absorbing \
                         host"
                    ),
                ));
            }
            let avg = average_over_sizes(
                solver,
                &c.distribution,
                ior,
                host,
                lambda_um,
                mu,
                &self.integration,
            )
            .map_err(|error| MediumError::Mie {
                particle: c.name.clone(),
                wavelength_nm,
                error,
            })?;
            let n = c.number_density_per_um3 * 1e3; // per µm³ * µm² -> per µm -> per mm
            let s = n * avg.c_sca_um2;
            sigma_s += s;
            sigma_ext += n * avg.c_ext_um2;
            g_sum += s * avg.g;
            for (p, v) in phase.iter_mut().zip(&avg.phase) {
                *p += s * v;
            }
            averages.push(avg);
        }
        let sigma_t = sigma_ext + host_sigma_a_per_mm;
        if sigma_s > 0.0 {
            phase.iter_mut().for_each(|p| *p /= sigma_s);
        } else {
            phase.iter_mut().for_each(|p| *p = 1.0 / (4.0 * PI));
        }
        Ok(SpectralSample {
            wavelength_nm,
            host_sigma_a_per_mm,
            constituents: averages,
            sigma_s_per_mm: sigma_s,
            sigma_a_per_mm: sigma_t - sigma_s,
            sigma_t_per_mm: sigma_t,
            g: if sigma_s > 0.0 { g_sum / sigma_s } else { 0.0 },
            phase,
        })
    }

    /// Every wavelength, in parallel (rayon), in order. `progress(done, total)` is
    /// called as wavelengths finish (from worker threads).
    pub fn evaluate(
        &self,
        progress: &(dyn Fn(usize, usize) + Sync),
    ) -> Result<Vec<SpectralSample>, MediumError> {
        let mu = self.mu();
        let total = self.wavelengths_nm.len();
        let done = AtomicUsize::new(0);
        self.wavelengths_nm
            .par_iter()
            .map_init(SphereSolver::new, |solver, &w| {
                let r = self.sample(solver, w, &mu);
                progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
                r
            })
            .collect()
    }
}
