//! The renderer's materials: the closed set of surface scattering models, in RGB, behind
//! one enum ([`Material`]) with one forwarding `match` per operation.
//!
//! | scene `type` | type | model (source) | lobes | sides | sampling |
//! |---|---|---|---|---|---|
//! | `diffuse` | [`Diffuse`] | Lambert, `f = R / pi` | diffuse reflection | front | cosine-weighted (Malley) |
//! | `dielectric` | [`Dielectric`] | smooth interface, exact unpolarised Fresnel ([`microscatter::fresnel::dielectric`]) | specular reflection + transmission | both | reflection with probability `F` |
//! | `conductor` | [`Conductor`] | mirror, exact complex Fresnel per channel ([`microscatter::fresnel::conductor`]) | specular reflection | front | the mirror direction |
//! | `rough_conductor` | [`RoughConductor`] | Cook-Torrance (Walter et al. 2007) with Smith height-correlated masking, per-channel Fresnel, optional Kulla-Conty 2017 compensation | glossy reflection | front | visible normals (Heitz & d'Eon 2014), plus a cosine lobe when compensated |
//! | `rough_dielectric` | [`RoughDielectric`] | Walter et al. 2007 reflection and refraction, optional Kulla-Conty compensation (GGX) | glossy reflection + transmission | both | visible normals, then reflection with probability `F` |
//! | `merl` | [`Merl`] | a MERL-layout table (Matusik et al. 2003), nearest cell | glossy reflection | front | tabulated half-vector density, 10 % cosine |
//! | `twosided` | [`Material::TwoSided`] | the inner opaque material on both sides (Mitsuba's `twosided`) | the inner's | both | the inner's, mirrored |
//! | `null` | [`Material::Null`] | no surface (a medium boundary) | none | both | straight through |
//!
//! The scalar models live in the library ([`microscatter::bsdf`]); this module builds
//! them from the scene description ([`Material::from_description`], validating every
//! value with an error naming the field), adds the colour channels and the one-sided
//! conventions of Mitsuba 3, so that a scene renders the same in both programs. Each
//! type's module (one per scene type, named after it) opens with its parameter table:
//! domain and default of every field, the model and its source.
//!
//! # Conventions
//! - **Frame.** Every direction is a unit vector in the **local shading frame**: `+z` is
//!   the shading normal, the side it points to is the *front* (the outside, `ext_ior`,
//!   the exterior medium). `wo` points towards the viewer (the previous path vertex),
//!   `wi` towards the light (the next vertex), both **away** from the surface (pbrt-v4).
//!   `cos theta` of a direction is its `z`.
//! - **Values.** [`Material::eval`] is the BSDF `f(wo, wi)` per channel, per steradian,
//!   **without** the cosine. It is 0 for a delta lobe, and [`Material::pdf`] is then 0
//!   too: only [`Material::sample`] produces delta directions.
//! - **Samples.** [`MaterialSample`] carries `f`, `wi`, the density `pdf` per steradian
//!   (for a delta lobe the discrete probability of choosing it, with `f` the value
//!   divided by `|cos theta_i|`, as pbrt-v4), the [`Lobe`] and `eta`, the relative index
//!   crossed (`n(wi) / n(wo)`, 1 for reflection). [`MaterialSample::weight`] is
//!   `f |cos theta_i| / pdf`. `u_lobe` in `[0, 1)` chooses the lobe and `u` in
//!   `[0, 1)^2` places the direction; the direction and the pdf never depend on the
//!   channel (one shared direction, per-channel values).
//! - **Radiance.** Transmission values are for radiance (pbrt-v4's
//!   `TransportMode::Radiance`): crossing into a medium of relative index `eta'` scales
//!   radiance by `1 / eta'^2`, so a smooth dielectric's transmission weight is
//!   `1 / eta'^2`; the energy it carries is the weight times `eta'^2`.
//! - **Sides.** Diffuse, conductors, rough conductors and MERL tables are one-sided, as
//!   in Mitsuba: black (eval 0, sample `None`, pdf 0) unless `wo.z > 0` and `wi.z > 0`.
//!   `twosided` evaluates its inner material with both directions mirrored (`z -> -z`)
//!   when `wo.z < 0`, and mirrors the sampled `wi` back; it refuses materials that
//!   transmit (dielectrics, `null`), as Mitsuba does. Dielectrics see both sides:
//!   `eta = int_ior / ext_ior` from the front, `1 / eta` from the back.
//! - **Masking.** The rough models use Smith's height-correlated `G2` (the scene format
//!   says so, and the energy tables are for it); Mitsuba 3 uses the separable
//!   `G1(wo) G1(wi)`, which is slightly darker at grazing angles.

pub mod conductor;
pub mod dielectric;
pub mod diffuse;
pub mod energy_tables;
pub mod merl;
pub mod merl_sampler;
pub mod rough_conductor;
pub mod rough_dielectric;
pub mod twosided;

use std::path::Path;

use glam::DVec3;
use microscatter::bsdf::{BsdfSample, Lobe};

pub use conductor::{ChannelFresnel, Conductor, BUILTIN_METALS};
pub use dielectric::Dielectric;
pub use diffuse::Diffuse;
pub use energy_tables::{conductor_energy_table, dielectric_energy_table};
pub use merl::Merl;
pub use rough_conductor::RoughConductor;
pub use rough_dielectric::RoughDielectric;

use crate::scene::{ColorValue, MaterialDescription, SceneError};
use crate::spectrum::Spectrum;

/// One sampled direction (see the [module documentation](self) for the conventions).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MaterialSample {
    /// `f(wo, wi)` per channel, per steradian (a delta lobe: the value divided by
    /// `|cos theta_i|`).
    pub f: Spectrum,
    /// The sampled direction, local frame, pointing away from the surface.
    pub wi: DVec3,
    /// Density per steradian of drawing `wi` (a delta lobe: its discrete probability).
    pub pdf: f64,
    /// The lobe it came from.
    pub lobe: Lobe,
    /// Relative index of refraction crossed, `n(wi) / n(wo)` (1 for reflection).
    pub eta: f64,
}

impl MaterialSample {
    /// The Monte Carlo weight `f |cos theta_i| / pdf` per channel (0 if `pdf` is 0).
    pub fn weight(&self) -> Spectrum {
        if self.pdf > 0.0 {
            self.f * (self.wi.z.abs() / self.pdf)
        } else {
            Spectrum::ZERO
        }
    }

    /// A scalar library sample, the same value in every channel.
    pub fn from_scalar(s: BsdfSample) -> MaterialSample {
        MaterialSample {
            f: Spectrum::splat(s.f),
            wi: s.wi,
            pdf: s.pdf,
            lobe: s.lobe,
            eta: s.eta,
        }
    }
}

/// A surface's scattering: the closed set of the scene format's material types (table
/// in the [module documentation](self)), dispatched by one `match`.
#[derive(Debug, Clone)]
pub enum Material {
    /// Lambertian reflection.
    Diffuse(Diffuse),
    /// A smooth dielectric interface.
    Dielectric(Dielectric),
    /// A smooth conductor (mirror).
    Conductor(Conductor),
    /// Microfacet reflection from a conductor.
    RoughConductor(RoughConductor),
    /// Microfacet reflection and refraction through a dielectric interface.
    RoughDielectric(RoughDielectric),
    /// A tabulated isotropic BRDF.
    Merl(Merl),
    /// The inner (opaque) material on both sides.
    TwoSided(Box<Material>),
    /// No surface: the integrator continues the ray unchanged.
    Null,
}

/// `w` mirrored through the surface, `z -> -z`.
#[inline]
pub(crate) fn mirror(w: DVec3) -> DVec3 {
    DVec3::new(w.x, w.y, -w.z)
}

impl Material {
    /// Build and validate from the scene description; relative paths (MERL) resolve
    /// against `base_dir`. Errors name the field and the value (`alpha: -0.1 must be >
    /// 0`); MERL file errors name the file. The caller prefixes `materials.<name>: `.
    pub fn from_description(
        desc: &MaterialDescription,
        base_dir: &Path,
    ) -> Result<Material, SceneError> {
        Ok(match desc {
            MaterialDescription::Diffuse { reflectance } => {
                Material::Diffuse(Diffuse::new(unit_color("reflectance", reflectance)?)?)
            }
            MaterialDescription::Dielectric { int_ior, ext_ior } => {
                Material::Dielectric(Dielectric::new(ior_ratio(*int_ior, *ext_ior)?)?)
            }
            MaterialDescription::Conductor { index } => {
                Material::Conductor(Conductor::new(ChannelFresnel::from_index(index)?))
            }
            MaterialDescription::RoughConductor {
                alpha,
                distribution,
                index,
                compensate,
            } => Material::RoughConductor(RoughConductor::new(
                check_alpha(*alpha)?,
                *distribution,
                ChannelFresnel::from_index(index)?,
                *compensate,
            )?),
            MaterialDescription::RoughDielectric {
                alpha,
                distribution,
                int_ior,
                ext_ior,
                compensate,
            } => Material::RoughDielectric(RoughDielectric::new(
                check_alpha(*alpha)?,
                *distribution,
                ior_ratio(*int_ior, *ext_ior)?,
                *compensate,
            )?),
            MaterialDescription::Merl { path } => Material::Merl(Merl::read(&base_dir.join(path))?),
            MaterialDescription::Twosided { material } => {
                let inner = Material::from_description(material, base_dir)?;
                if inner.has_transmission() {
                    return Err(SceneError::new(format!(
                        "material: twosided wraps opaque materials only, but \"{}\" \
                         transmits light (Mitsuba refuses it too); give the dielectric \
                         itself, it has both sides",
                        inner.type_name()
                    )));
                }
                Material::TwoSided(Box::new(inner))
            }
            MaterialDescription::Null => Material::Null,
        })
    }

    /// A Lambertian material with the given albedo (OBJ/MTL `Kd`), each channel in
    /// `[0, 1]`.
    pub fn diffuse(reflectance: Spectrum) -> Result<Material, SceneError> {
        Ok(Material::Diffuse(Diffuse::new(reflectance)?))
    }

    /// `f(wo, wi)` per channel, per steradian, in the local shading frame (`z` = shading
    /// normal), both directions pointing away from the surface; no cosine. 0 for delta
    /// lobes.
    pub fn eval(&self, wo: DVec3, wi: DVec3) -> Spectrum {
        match self {
            Material::Diffuse(m) => m.eval(wo, wi),
            Material::Dielectric(_) | Material::Conductor(_) | Material::Null => Spectrum::ZERO,
            Material::RoughConductor(m) => m.eval(wo, wi),
            Material::RoughDielectric(m) => m.eval(wo, wi),
            Material::Merl(m) => m.eval(wo, wi),
            Material::TwoSided(m) => twosided::eval(m, wo, wi),
        }
    }

    /// Sample `wi` given `wo`: `u_lobe` in `[0, 1)` chooses the lobe, `u` in `[0, 1)^2`
    /// places the direction. `None` when nothing is scattered (e.g. `wo` behind a
    /// one-sided material).
    pub fn sample(&self, wo: DVec3, u_lobe: f64, u: [f64; 2]) -> Option<MaterialSample> {
        match self {
            Material::Diffuse(m) => m.sample(wo, u),
            Material::Dielectric(m) => m.sample(wo, u_lobe),
            Material::Conductor(m) => m.sample(wo),
            Material::RoughConductor(m) => m.sample(wo, u_lobe, u),
            Material::RoughDielectric(m) => m.sample(wo, u_lobe, u),
            Material::Merl(m) => m.sample(wo, u_lobe, u),
            Material::TwoSided(m) => twosided::sample(m, wo, u_lobe, u),
            Material::Null => null_sample(wo),
        }
    }

    /// Solid-angle density with which [`Material::sample`] draws `wi` (0 for delta
    /// lobes).
    pub fn pdf(&self, wo: DVec3, wi: DVec3) -> f64 {
        match self {
            Material::Diffuse(m) => m.pdf(wo, wi),
            Material::Dielectric(_) | Material::Conductor(_) | Material::Null => 0.0,
            Material::RoughConductor(m) => m.pdf(wo, wi),
            Material::RoughDielectric(m) => m.pdf(wo, wi),
            Material::Merl(m) => m.pdf(wo, wi),
            Material::TwoSided(m) => twosided::pdf(m, wo, wi),
        }
    }

    /// Whether every lobe is a Dirac delta (next-event estimation is useless there):
    /// smooth dielectrics and conductors, and `null`.
    pub fn is_specular(&self) -> bool {
        match self {
            Material::Dielectric(_) | Material::Conductor(_) | Material::Null => true,
            Material::Diffuse(_)
            | Material::RoughConductor(_)
            | Material::RoughDielectric(_)
            | Material::Merl(_) => false,
            Material::TwoSided(m) => m.is_specular(),
        }
    }

    /// `null`: the surface is not there (a medium boundary); the integrator continues
    /// the ray unchanged.
    pub fn is_null(&self) -> bool {
        matches!(self, Material::Null)
    }

    /// Whether light can cross the surface (dielectrics and `null`).
    pub fn has_transmission(&self) -> bool {
        match self {
            Material::Dielectric(_) | Material::RoughDielectric(_) | Material::Null => true,
            Material::TwoSided(m) => m.has_transmission(),
            _ => false,
        }
    }

    /// The scene-file name of the type (`rough_conductor`).
    pub fn type_name(&self) -> &'static str {
        match self {
            Material::Diffuse(_) => "diffuse",
            Material::Dielectric(_) => "dielectric",
            Material::Conductor(_) => "conductor",
            Material::RoughConductor(_) => "rough_conductor",
            Material::RoughDielectric(_) => "rough_dielectric",
            Material::Merl(_) => "merl",
            Material::TwoSided(_) => "twosided",
            Material::Null => "null",
        }
    }
}

/// `null` passes the ray straight through with weight 1 (Mitsuba's `null` BSDF), should
/// an integrator sample it rather than test [`Material::is_null`].
fn null_sample(wo: DVec3) -> Option<MaterialSample> {
    (wo.z != 0.0 && wo.is_finite()).then(|| MaterialSample {
        f: Spectrum::splat(1.0 / wo.z.abs()),
        wi: -wo,
        pdf: 1.0,
        lobe: Lobe::SpecularTransmission,
        eta: 1.0,
    })
}

// ---------------------------------------------------------------------------------------
// Validation shared by the material types: each message names the field and its value.

/// A colour as written: `0.5` or `[1.2, 0, 0]`.
fn show_color(c: &ColorValue) -> String {
    match *c {
        ColorValue::Grey(v) => format!("{v}"),
        ColorValue::Rgb([r, g, b]) => format!("[{r}, {g}, {b}]"),
    }
}

/// Every channel of a reflectance in `[0, 1]`.
fn unit_color(field: &str, c: &ColorValue) -> Result<Spectrum, SceneError> {
    let rgb = c.rgb();
    if rgb.iter().all(|v| (0.0..=1.0).contains(v)) {
        Ok(Spectrum(rgb))
    } else {
        Err(SceneError::new(format!(
            "{field}: {} must lie in [0, 1]",
            show_color(c)
        )))
    }
}

/// A roughness: finite and `> 0` (a smooth surface is `conductor` or `dielectric`).
fn check_alpha(alpha: f64) -> Result<f64, SceneError> {
    if alpha.is_finite() && alpha > 0.0 {
        Ok(alpha)
    } else {
        Err(SceneError::new(format!(
            "alpha: {alpha} must be > 0 (and finite); for a smooth surface use \
             \"conductor\" or \"dielectric\""
        )))
    }
}

/// `eta = int_ior / ext_ior`, both finite and `> 0`.
fn ior_ratio(int_ior: f64, ext_ior: f64) -> Result<f64, SceneError> {
    for (field, v) in [("int_ior", int_ior), ("ext_ior", ext_ior)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(SceneError::new(format!(
                "{field}: {v} must be > 0 (and finite)"
            )));
        }
    }
    Ok(int_ior / ext_ior)
}
