//! The scene file, as written: serde types of the JSON format (`"version": 1`).
//!
//! Every object is tagged by `"type"`; every field not marked required has the default
//! given in its doc comment (and in `renderer/README.md`); unknown fields are errors, so
//! a typo never silently falls back to a default. Paths are relative to the scene file.
//! Lengths are in scene units, angles in degrees, colours linear sRGB (a number is a
//! grey). The Mitsuba importer ([`super::mitsuba`]) produces the same types, so a scene
//! has one meaning whichever file it came from.
//!
//! A description is only data: [`super::build`] checks the values (a negative radius,
//! an unknown material name, a missing mesh) and turns it into a renderable scene.

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

/// The version this build reads and writes.
pub const SCENE_VERSION: u32 = 1;

/// A whole scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneDescription {
    /// Format version; must be [`SCENE_VERSION`]. Required.
    pub version: u32,
    /// The camera. Required.
    pub camera: CameraDescription,
    /// How light transport is computed. Default: `{"type": "path"}`.
    #[serde(default)]
    pub integrator: IntegratorDescription,
    /// Samples per pixel and seed. Default: `{"spp": 64, "seed": 0}`.
    #[serde(default)]
    pub sampler: SamplerDescription,
    /// Named materials, referred to by shapes. Default: none.
    #[serde(default)]
    pub materials: BTreeMap<String, MaterialDescription>,
    /// Named participating media, referred to by shapes' `interior`/`exterior` and by
    /// the camera. Default: none.
    #[serde(default)]
    pub media: BTreeMap<String, MediumDescription>,
    /// The surfaces. Default: none.
    #[serde(default)]
    pub shapes: Vec<ShapeDescription>,
    /// Lights that are not surfaces (area lights are shapes with an `emitter`).
    /// Default: none.
    #[serde(default)]
    pub lights: Vec<LightDescription>,
}

/// A colour: a number (grey) or `[r, g, b]` in linear sRGB.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ColorValue {
    /// The same value in every channel.
    Grey(f64),
    /// Linear sRGB.
    Rgb([f64; 3]),
}

impl ColorValue {
    /// As three channels.
    pub fn rgb(&self) -> [f64; 3] {
        match *self {
            ColorValue::Grey(v) => [v; 3],
            ColorValue::Rgb(c) => c,
        }
    }
}

/// The camera: eye point, view point, up, field of view, resolution (the course model),
/// with an optional thin lens.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum CameraDescription {
    /// A perspective camera with a box pixel filter.
    Perspective {
        /// Eye point. Required.
        eye: [f64; 3],
        /// The point looked at. Required.
        look_at: [f64; 3],
        /// Up direction (need not be orthogonal to the view). Default `[0, 1, 0]`.
        #[serde(default = "default_up")]
        up: [f64; 3],
        /// Field of view in degrees, across the axis `fov_axis` names. Default 40.
        #[serde(default = "default_fov")]
        fov_deg: f64,
        /// `"x"`, `"y"`, `"diagonal"`, `"smaller"` or `"larger"`. Default `"y"`
        /// (vertical). Mitsuba's default is `"x"`; the importer sets it explicitly.
        #[serde(default = "default_fov_axis")]
        fov_axis: String,
        /// Image width in pixels. Default 512.
        #[serde(default = "default_resolution")]
        width: u32,
        /// Image height in pixels. Default 512.
        #[serde(default = "default_resolution")]
        height: u32,
        /// Thin-lens aperture radius (scene units); 0 is a pinhole. Default 0.
        #[serde(default)]
        aperture_radius: f64,
        /// Distance to the plane in focus; default: the distance from eye to `look_at`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        focus_distance: Option<f64>,
        /// The medium the camera sits in (a name in `media`). Default: none (vacuum).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        medium: Option<String>,
    },
}

fn default_up() -> [f64; 3] {
    [0.0, 1.0, 0.0]
}
fn default_fov() -> f64 {
    40.0
}
fn default_fov_axis() -> String {
    "y".into()
}
fn default_resolution() -> u32 {
    512
}

/// How radiance is estimated.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum IntegratorDescription {
    /// Unidirectional path tracing of surfaces (media are ignored, as in Mitsuba's
    /// `path`).
    Path(PathSettings),
    /// Volumetric path tracing (Mitsuba's `volpath`).
    Volpath(PathSettings),
    /// Volumetric path tracing with spectral MIS (Mitsuba's `volpathmis`; here the
    /// same integrator as `volpath`, which always uses spectral MIS).
    Volpathmis(PathSettings),
    /// The simple volumetric reference: no next-event estimation, no MIS, delta
    /// tracking for every medium.
    VolpathReference(PathSettings),
    /// Path tracing with a diffusion BSSRDF for every smooth dielectric shape that
    /// encloses a homogeneous medium: Jensen et al. 2001's standard dipole, plus
    /// single scattering ([`DiffusionSettings::single_scattering`]).
    Dipole(DiffusionSettings),
    /// The same with d'Eon 2012's better dipole.
    BetterDipole(DiffusionSettings),
    /// The same with Frisvad et al. 2014's directional dipole.
    DirectionalDipole(DiffusionSettings),
}

impl Default for IntegratorDescription {
    fn default() -> Self {
        IntegratorDescription::Path(PathSettings::default())
    }
}

impl IntegratorDescription {
    /// The path settings every integrator shares.
    pub fn settings(&self) -> &PathSettings {
        match self {
            IntegratorDescription::Path(s)
            | IntegratorDescription::Volpath(s)
            | IntegratorDescription::Volpathmis(s)
            | IntegratorDescription::VolpathReference(s) => s,
            IntegratorDescription::Dipole(s)
            | IntegratorDescription::BetterDipole(s)
            | IntegratorDescription::DirectionalDipole(s) => &s.path,
        }
    }
    /// Mutable path settings.
    pub fn settings_mut(&mut self) -> &mut PathSettings {
        match self {
            IntegratorDescription::Path(s)
            | IntegratorDescription::Volpath(s)
            | IntegratorDescription::Volpathmis(s)
            | IntegratorDescription::VolpathReference(s) => s,
            IntegratorDescription::Dipole(s)
            | IntegratorDescription::BetterDipole(s)
            | IntegratorDescription::DirectionalDipole(s) => &mut s.path,
        }
    }
    /// The scene-file name of the integrator.
    pub fn name(&self) -> &'static str {
        match self {
            IntegratorDescription::Path(_) => "path",
            IntegratorDescription::Volpath(_) => "volpath",
            IntegratorDescription::Volpathmis(_) => "volpathmis",
            IntegratorDescription::VolpathReference(_) => "volpath_reference",
            IntegratorDescription::Dipole(_) => "dipole",
            IntegratorDescription::BetterDipole(_) => "better_dipole",
            IntegratorDescription::DirectionalDipole(_) => "directional_dipole",
        }
    }

    /// The diffusion model of the diffusion-BSSRDF integrators, `None` for the others.
    pub fn diffusion_model(&self) -> Option<microscatter::diffusion::ModelKind> {
        use microscatter::diffusion::ModelKind;
        match self {
            IntegratorDescription::Dipole(_) => Some(ModelKind::StandardDipole),
            IntegratorDescription::BetterDipole(_) => Some(ModelKind::BetterDipole),
            IntegratorDescription::DirectionalDipole(_) => Some(ModelKind::DirectionalDipole),
            _ => None,
        }
    }

    /// Whether the diffusion integrators add single scattering
    /// ([`DiffusionSettings::single_scattering`]); `false` for the others.
    pub fn single_scattering(&self) -> bool {
        match self {
            IntegratorDescription::Dipole(s)
            | IntegratorDescription::BetterDipole(s)
            | IntegratorDescription::DirectionalDipole(s) => s.single_scattering,
            _ => false,
        }
    }
}

/// Settings of the diffusion integrators (`dipole`, `better_dipole`,
/// `directional_dipole`): every field of [`PathSettings`], in the same object, and
///
/// | field | type | meaning | default |
/// |---|---|---|---|
/// | `single_scattering` | boolean | add the single-scattering term `S^(1)` (Jensen et al. 2001) to the diffusion model: light refracted into the object, scattered once and refracted out ([`crate::integrators::subsurface`]) | true |
///
/// It dereferences to its [`PathSettings`] and converts from them (with
/// `single_scattering` true).
#[derive(Debug, Clone, PartialEq)]
pub struct DiffusionSettings {
    /// The path settings.
    pub path: PathSettings,
    /// Whether single scattering is added. Default true.
    pub single_scattering: bool,
}

impl Default for DiffusionSettings {
    fn default() -> Self {
        PathSettings::default().into()
    }
}

impl From<PathSettings> for DiffusionSettings {
    fn from(path: PathSettings) -> Self {
        DiffusionSettings {
            path,
            single_scattering: true,
        }
    }
}

impl std::ops::Deref for DiffusionSettings {
    type Target = PathSettings;
    fn deref(&self) -> &PathSettings {
        &self.path
    }
}

impl std::ops::DerefMut for DiffusionSettings {
    fn deref_mut(&mut self) -> &mut PathSettings {
        &mut self.path
    }
}

/// The scene-file field of [`DiffusionSettings::single_scattering`].
const SINGLE_SCATTERING: &str = "single_scattering";

/// One flat object: the path settings' fields and `single_scattering` (written always,
/// so a written scene says which it used).
impl Serialize for DiffusionSettings {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::Error;
        let mut value = serde_json::to_value(&self.path).map_err(S::Error::custom)?;
        let Some(map) = value.as_object_mut() else {
            return Err(S::Error::custom(
                "path settings must serialize as an object",
            ));
        };
        map.insert(
            SINGLE_SCATTERING.into(),
            serde_json::Value::Bool(self.single_scattering),
        );
        value.serialize(serializer)
    }
}

/// `single_scattering` is taken out of the object and the rest read as
/// [`PathSettings`], whose unknown fields stay errors.
impl<'de> Deserialize<'de> for DiffusionSettings {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let value = serde_json::Value::deserialize(deserializer)?;
        let serde_json::Value::Object(mut map) = value else {
            return Err(D::Error::custom("integrator settings must be an object"));
        };
        let single_scattering = match map.remove(SINGLE_SCATTERING) {
            None => true,
            Some(serde_json::Value::Bool(b)) => b,
            Some(other) => {
                return Err(D::Error::custom(format!(
                    "{SINGLE_SCATTERING} is {other}, but it must be true or false"
                )))
            }
        };
        let path =
            PathSettings::deserialize(serde_json::Value::Object(map)).map_err(D::Error::custom)?;
        Ok(DiffusionSettings {
            path,
            single_scattering,
        })
    }
}

/// Settings of a path integrator, with Mitsuba 3's meanings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathSettings {
    /// Longest path, counted in segments from the camera: 1 shows only emitters seen
    /// directly, 2 is direct lighting, -1 is unbounded. Default -1.
    #[serde(default = "default_max_depth")]
    pub max_depth: i32,
    /// Depth (in segments) from which Russian roulette may end paths. Default 5.
    #[serde(default = "default_rr_depth")]
    pub rr_depth: u32,
    /// Whether emitters seen directly by the camera are black. Default false.
    #[serde(default)]
    pub hide_emitters: bool,
    /// How light is found: `"mis"` (next-event estimation and BSDF sampling combined by
    /// the power heuristic) or `"bsdf"` (BSDF sampling only, a reference). Default
    /// `"mis"`.
    #[serde(default)]
    pub sampling: LightSampling,
    /// Volumetric integrators: also sample scattering distances equiangularly towards
    /// lights in optically thin homogeneous media (Kulla & Fajardo 2012), combined with
    /// free-flight sampling by MIS. Default false: it pays where a small light sits in a
    /// thin medium (1.5x faster to equal error measured on a lamp in fog), not in the
    /// foggy Cornell box (1.5x slower), see BENCHMARKS.md.
    #[serde(default)]
    pub equiangular: bool,
    /// Volumetric integrators: next-event estimation from inside a medium that fills a
    /// smooth dielectric sphere, through its surface: every path that refracts once
    /// at the sphere on its way to an area or point light outside is found by solving
    /// Snell's law ([`crate::integrators::refraction`]) and weighted by MIS against
    /// phase sampling. Default true; `false` leaves such light to be found by phase
    /// sampling alone, as Mitsuba 3 and pbrt-v4 do.
    #[serde(default = "default_true")]
    pub refracted_nee: bool,
}

fn default_true() -> bool {
    true
}

fn default_max_depth() -> i32 {
    -1
}
fn default_rr_depth() -> u32 {
    5
}

impl Default for PathSettings {
    fn default() -> Self {
        PathSettings {
            max_depth: default_max_depth(),
            rr_depth: default_rr_depth(),
            hide_emitters: false,
            sampling: LightSampling::default(),
            equiangular: false,
            refracted_nee: true,
        }
    }
}

/// Light-finding strategy of a path integrator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LightSampling {
    /// Next-event estimation and BSDF sampling, power heuristic.
    #[default]
    Mis,
    /// BSDF sampling only: emitters are found when paths hit them.
    Bsdf,
}

/// Samples per pixel, the seed, and how the samples are placed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SamplerDescription {
    /// `"independent"` (default) or `"sobol"`.
    #[serde(default, rename = "type")]
    pub kind: SamplerKind,
    /// Samples per pixel. Default 64.
    #[serde(default = "default_spp")]
    pub spp: u32,
    /// Seed of every random number the render draws. Default 0.
    #[serde(default)]
    pub seed: u64,
}

/// How a pixel's samples are placed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SamplerKind {
    /// Independent uniform numbers (PCG32), as Mitsuba's `independent`: the per-pixel
    /// sample variance is an honest estimate of the pixel's error (the `stderr` layer,
    /// `microscatter diff`'s z-scores).
    #[default]
    Independent,
    /// Owen-scrambled Sobol' points ([`microscatter::sampling::OwenSobol`]): every
    /// request of a path (pixel position, lens, light, BSDF, ...) is stratified over the
    /// pixel's samples, so images converge faster; the `stderr` layer then over-states
    /// the error.
    Sobol,
}

impl SamplerKind {
    /// The name in scene files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            SamplerKind::Independent => "independent",
            SamplerKind::Sobol => "sobol",
        }
    }
}

fn default_spp() -> u32 {
    64
}

impl Default for SamplerDescription {
    fn default() -> Self {
        SamplerDescription {
            kind: SamplerKind::Independent,
            spp: default_spp(),
            seed: 0,
        }
    }
}

/// A microfacet distribution's name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DistributionName {
    /// Trowbridge-Reitz / GGX.
    #[default]
    Ggx,
    /// Beckmann.
    Beckmann,
}

/// The complex index of a conductor: a named metal, or `eta` and `k` per channel, or
/// neither (a perfect mirror, Mitsuba's `"none"`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ConductorIndex {
    /// A built-in metal: `"gold"`, `"silver"`, `"copper"`, `"aluminium"` (index spectra
    /// in `tables/ior/`, taken at the RGB band centres). Default: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub metal: Option<String>,
    /// Real part of the index, relative to the outside. Default: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eta: Option<ColorValue>,
    /// Imaginary part (extinction coefficient), >= 0. Default: 0 when `eta` is given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k: Option<ColorValue>,
}

/// A surface's scattering.
///
/// Opaque materials (diffuse, conductors, MERL tables) reflect only on the side the
/// shading normal points to, and are black seen from behind, as in Mitsuba; wrap them
/// in `twosided` to reflect on both sides.
///
/// (Unknown fields are rejected by [`super::parse_json`], which knows the flattened
/// fields serde's `deny_unknown_fields` cannot see.)
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum MaterialDescription {
    /// Lambertian reflection.
    Diffuse {
        /// Albedo in [0, 1]. Default 0.5.
        #[serde(default = "default_reflectance")]
        reflectance: ColorValue,
    },
    /// A smooth boundary between two dielectrics (Fresnel reflection and refraction).
    Dielectric {
        /// Index of refraction of the inside (the side opposite the normal).
        /// Default 1.5046 (BK7, Mitsuba's default).
        #[serde(default = "default_int_ior")]
        int_ior: f64,
        /// Index of the outside. Default 1.000277 (air).
        #[serde(default = "default_ext_ior")]
        ext_ior: f64,
    },
    /// A smooth metal (a mirror with the Fresnel reflectance of a complex index).
    Conductor {
        /// The index; default: a perfect mirror.
        #[serde(flatten)]
        index: ConductorIndex,
    },
    /// The library's rough conductor (microfacet reflection, Smith height-correlated
    /// masking, exact complex Fresnel).
    RoughConductor {
        /// Roughness alpha (> 0). Default 0.1.
        #[serde(default = "default_alpha")]
        alpha: f64,
        /// `"ggx"` or `"beckmann"`. Default `"ggx"`.
        #[serde(default)]
        distribution: DistributionName,
        /// The index; default: a perfect mirror.
        #[serde(flatten)]
        index: ConductorIndex,
        /// Add the multiple-scattering energy lost by single-scattering microfacet
        /// theory (Kulla & Conty 2017, from `tables/energy/`). Default false.
        #[serde(default)]
        compensate: bool,
    },
    /// The library's rough dielectric (microfacet reflection and transmission).
    RoughDielectric {
        /// Roughness alpha (> 0). Default 0.1.
        #[serde(default = "default_alpha")]
        alpha: f64,
        /// `"ggx"` or `"beckmann"`. Default `"ggx"`.
        #[serde(default)]
        distribution: DistributionName,
        /// Inside index. Default 1.5046.
        #[serde(default = "default_int_ior")]
        int_ior: f64,
        /// Outside index. Default 1.000277.
        #[serde(default = "default_ext_ior")]
        ext_ior: f64,
        /// Energy compensation from `tables/energy/` (GGX only). Default false.
        #[serde(default)]
        compensate: bool,
    },
    /// A measured or generated isotropic BRDF in the MERL binary layout
    /// (`microscatter brdf table` writes them).
    Merl {
        /// The `.binary` file. Required.
        path: PathBuf,
    },
    /// Reflect on both sides with the same opaque material.
    Twosided {
        /// The material used on either side. Required.
        material: Box<MaterialDescription>,
    },
    /// No surface at all: light passes straight through (a boundary of a medium).
    Null,
}

fn default_reflectance() -> ColorValue {
    ColorValue::Grey(0.5)
}
fn default_int_ior() -> f64 {
    1.5046
}
fn default_ext_ior() -> f64 {
    1.000277
}
fn default_alpha() -> f64 {
    0.1
}

/// A homogeneous or tabulated participating medium (rendered by the volumetric
/// integrators).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum MediumDescription {
    /// Constant coefficients, as Mitsuba's `homogeneous`.
    Homogeneous {
        /// Extinction coefficient per scene unit (before `scale`). Default 1.
        #[serde(default = "default_one")]
        sigma_t: ColorValue,
        /// Single-scattering albedo in [0, 1]. Default 0.75 (Mitsuba's).
        #[serde(default = "default_medium_albedo")]
        albedo: ColorValue,
        /// Multiplies `sigma_t`. Default 1.
        #[serde(default = "default_scale")]
        scale: f64,
        /// The phase function. Default isotropic.
        #[serde(default)]
        phase: PhaseDescription,
    },
    /// The RGB coefficients and phase function of a table written by
    /// `microscatter medium` (homogeneous).
    Table {
        /// The table, relative to the scene file. Required.
        path: String,
        /// The length of one scene unit in mm (the table's coefficients are per mm).
        /// Required.
        scene_unit_mm: f64,
        /// Multiplies the coefficients: the number density of the particles relative to
        /// the table's (e.g. a denser fog). Default 1.
        #[serde(default = "default_scale")]
        scale: f64,
        /// `"tabulated"` (the band-averaged Mie phase function of the table, default) or
        /// `"hg"` (Henyey-Greenstein with the table's `g` per channel).
        #[serde(default)]
        phase: TablePhase,
    },
    /// A density on a voxel grid in an axis-aligned box times constant coefficients
    /// (Mitsuba's `heterogeneous` with a `gridvolume` density).
    Grid {
        /// The box's lower corner (scene units). Required.
        min: [f64; 3],
        /// The box's upper corner. Required.
        max: [f64; 3],
        /// The density samples, at the voxel centres. Required.
        density: VolumeData,
        /// Extinction coefficient per scene unit at density 1 (before `scale`).
        /// Default 1.
        #[serde(default = "default_one")]
        sigma_t: ColorValue,
        /// Single-scattering albedo in [0, 1]. Default 0.75.
        #[serde(default = "default_medium_albedo")]
        albedo: ColorValue,
        /// Multiplies `sigma_t`. Default 1.
        #[serde(default = "default_scale")]
        scale: f64,
        /// The phase function. Default isotropic.
        #[serde(default)]
        phase: PhaseDescription,
    },
}

/// Which phase function a `table` medium uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TablePhase {
    /// The table's Mie phase function, averaged over each RGB band.
    #[default]
    Tabulated,
    /// Henyey-Greenstein with the table's mean cosine per band.
    Hg,
}

/// Samples of a scalar field on a grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum VolumeData {
    /// In the scene file: `resolution` `[nx, ny, nz]` and `nx ny nz` values, x fastest.
    Inline {
        /// Samples per axis.
        resolution: [usize; 3],
        /// The values, x fastest, then y, then z.
        values: Vec<f32>,
    },
    /// A Mitsuba `.vol` file (version 3, float32, one channel), relative to the scene
    /// file.
    File {
        /// The file.
        path: String,
    },
}

fn default_one() -> ColorValue {
    ColorValue::Grey(1.0)
}
fn default_medium_albedo() -> ColorValue {
    ColorValue::Grey(0.75)
}
fn default_scale() -> f64 {
    1.0
}

/// A phase function.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum PhaseDescription {
    /// Uniform over the sphere.
    #[default]
    Isotropic,
    /// Henyey-Greenstein.
    Hg {
        /// Mean cosine, in (-1, 1). Default 0.
        #[serde(default)]
        g: f64,
    },
}

/// One step of a transform; a list of steps applies them in order (the first step is
/// applied to the object first), as nested Mitsuba `<transform>` children.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum TransformStep {
    /// Move by a vector.
    Translate([f64; 3]),
    /// Scale per axis.
    Scale([f64; 3]),
    /// Rotate by `angle_deg` (right-handed) about `axis`.
    Rotate {
        /// Axis (normalised here).
        axis: [f64; 3],
        /// Angle in degrees.
        angle_deg: f64,
    },
    /// A row-major 4x4 matrix (last row `[0, 0, 0, 1]`).
    Matrix([[f64; 4]; 4]),
    /// Place the object's origin at `origin`, its `+z` towards `target`, its `+y`
    /// along `up` (Mitsuba's `lookat`).
    LookAt {
        /// Where the origin goes.
        origin: [f64; 3],
        /// The point `+z` faces.
        target: [f64; 3],
        /// Up direction.
        up: [f64; 3],
    },
}

/// The light a surface emits: Mitsuba's `area` emitter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum EmitterDescription {
    /// Uniform radiance from every point of the surface.
    Area {
        /// Radiance (W m^-2 sr^-1 per channel). Required.
        radiance: ColorValue,
        /// Emit from both sides; default false: only towards the side the geometric
        /// normal points to (triangle winding, outward on spheres), as Mitsuba.
        #[serde(default)]
        two_sided: bool,
    },
}

/// What a shape is made of and what surrounds it, shared by every shape type.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ShapeCommon {
    /// Name in `materials`. Default: the OBJ's MTL material where there is one, else an
    /// error (every surface needs a material; use `"null"` for pure medium boundaries).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub material: Option<String>,
    /// Light emitted by the surface. Default: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub emitter: Option<EmitterDescription>,
    /// Medium on the side opposite the geometric normal. Default: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub interior: Option<String>,
    /// Medium on the side of the geometric normal. Default: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exterior: Option<String>,
    /// Object to world, applied to the shape's own coordinates. Default: identity.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub transform: Vec<TransformStep>,
    /// Turn the shape inside out (reverse the normals). Default false.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub flip_normals: bool,
}

/// A surface.
///
/// (Unknown fields are rejected by [`super::parse_json`].)
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ShapeDescription {
    /// A Wavefront OBJ mesh (with its MTL materials).
    Obj {
        /// The `.obj` file, relative to the scene file. Required.
        path: PathBuf,
        /// Ignore the file's vertex normals and shade with the geometric normals.
        /// Default false.
        #[serde(default)]
        face_normals: bool,
        /// Material, emitter, media and transform.
        #[serde(flatten)]
        common: ShapeCommon,
    },
    /// A sphere.
    Sphere {
        /// Centre (before `transform`). Default `[0, 0, 0]`.
        #[serde(default)]
        center: [f64; 3],
        /// Radius (> 0, before `transform`). Default 1.
        #[serde(default = "default_radius")]
        radius: f64,
        /// Material, emitter, media and transform (a sphere's transform may only
        /// translate, rotate and scale uniformly).
        #[serde(flatten)]
        common: ShapeCommon,
    },
    /// The square `[-1, 1]^2` in the plane `z = 0`, normal `+z` (Mitsuba's
    /// `rectangle`), placed by `transform`.
    Rectangle {
        /// Material, emitter, media and transform.
        #[serde(flatten)]
        common: ShapeCommon,
    },
    /// The cube `[-1, 1]^3` with outward normals (Mitsuba's `cube`), placed by
    /// `transform`.
    Cube {
        /// Material, emitter, media and transform.
        #[serde(flatten)]
        common: ShapeCommon,
    },
    /// Triangles given in the scene file.
    Mesh {
        /// Vertex positions. Required.
        positions: Vec<[f64; 3]>,
        /// Vertex indices per triangle (counter-clockwise seen from the front). Required.
        triangles: Vec<[u32; 3]>,
        /// Material, emitter, media and transform.
        #[serde(flatten)]
        common: ShapeCommon,
    },
}

fn default_radius() -> f64 {
    1.0
}

impl ShapeDescription {
    /// The fields every shape has.
    pub fn common(&self) -> &ShapeCommon {
        match self {
            ShapeDescription::Obj { common, .. }
            | ShapeDescription::Sphere { common, .. }
            | ShapeDescription::Rectangle { common }
            | ShapeDescription::Cube { common }
            | ShapeDescription::Mesh { common, .. } => common,
        }
    }
    /// The scene-file name of the type.
    pub fn type_name(&self) -> &'static str {
        match self {
            ShapeDescription::Obj { .. } => "obj",
            ShapeDescription::Sphere { .. } => "sphere",
            ShapeDescription::Rectangle { .. } => "rectangle",
            ShapeDescription::Cube { .. } => "cube",
            ShapeDescription::Mesh { .. } => "mesh",
        }
    }
}

/// A light that is not a surface.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum LightDescription {
    /// An isotropic point light.
    Point {
        /// Position. Required.
        position: [f64; 3],
        /// Radiant intensity (W sr^-1 per channel). Required.
        intensity: ColorValue,
    },
    /// Parallel light from infinitely far away.
    Directional {
        /// The direction the light travels (from the light into the scene). Required.
        direction: [f64; 3],
        /// Irradiance on a surface facing the light (W m^-2 per channel). Required.
        irradiance: ColorValue,
    },
    /// Uniform radiance arriving from every direction (an environment at infinity).
    Constant {
        /// Radiance (W m^-2 sr^-1 per channel). Required.
        radiance: ColorValue,
    },
}
