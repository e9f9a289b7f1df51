//! The advisor: the cheapest model of a medium (or a surface) that stays within a
//! tolerance, and why, each criterion backed by a measurement made for *this* medium.
//!
//! # What it decides
//!
//! For a medium, three independent choices, each between a cheap and an exact option:
//!
//! | criterion | cheap | exact | measured by |
//! |---|---|---|---|
//! | transport | a diffusion BSSRDF ([`Transport::Diffusion`]) | volumetric path tracing | the brute-force random walk with the medium's own coefficients in the object itself if it is a sphere ([`crate::diffusion::sphere_walk`](mod@crate::diffusion::sphere_walk)), else in a slab of its thickness ([`crate::diffusion::reference`]), against every diffusion model as the renderer renders it on that shape |
//! | phase | Henyey-Greenstein with the band's `g` | the band-averaged Mie table | the walk's share of singly scattered light times the L1 distance of HG from the table |
//! | colour | RGB band-averaged coefficients | spectral | the band average of the transported quantity against the quantity of the band-averaged coefficients |
//!
//! Every error is a **relative error of the radiance the medium sends to the camera**
//! (reflected by an object, or transmitted and scattered by a thin medium), as an RMS
//! over the three channels weighted by each channel's share of that light:
//! `sqrt(sum_c (e_c L_c)^2 / 3) / (sum_c L_c / 3)`, `e_c` the relative error of channel
//! `c` and `L_c` its light (the walk's reflectance, or everything leaving). That is the
//! quantity a relative RMSE over an object's pixels measures when the image is lit
//! evenly (no noise). For the transport criterion `L_c` is the object's light per
//! unit light arriving, `T_avg R_c + (1 - T_avg)`: what enters (`T_avg`, the
//! cosine-weighted Fresnel transmittance of the boundary) and comes back out
//! (`R_c`, the walk's), plus what the boundary reflects without entering, which every
//! render of the object shows alike and which dilutes the error of its pixels; `e_c`
//! is the model's error of the first part over all of `L_c`. Without that dilution the
//! dark syrup sphere of `renderer/scenes/translucent_thin.json`, 65 % of whose pixels'
//! light is its boundary's reflection, was overstated threefold (`renderer/README.md`,
//! "How good the estimate is"). The phase and colour criteria stay relative to the
//! light leaving the medium (an upper bound of their share of the object's light).
//!
//! The exact options cost nothing in error (volumetric path tracing is unbiased; the
//! table is the phase function; spectral transport is the definition), so the estimated
//! error of an advice is the sum of the errors of the cheap options it takes (the sum
//! rather than a root-sum-square: the errors may add coherently). Choices are made
//! greedily in the order of what they save: diffusion first (it replaces hundreds of
//! scattering events by one profile lookup), then RGB, then HG, each taken while the
//! sum stays within the tolerance.
//!
//! # Tables: what a medium's table needs
//!
//! For a `table` medium the table is an input with its own error. [`coefficient_tolerance`]
//! turns the share of the tolerance the models leave into the relative accuracy its
//! coefficients need (the better dipole's sensitivity to `sigma_s`, `sigma_a`, and `1 -
//! g` for `g`); [`crate::medium::needs::table_needs`] measures the Mie terms, radius
//! nodes and wavelength step that reach it (`microscatter advise`, key `table`).
//!
//! # Transport: diffusion or volumetric
//!
//! [`transport_criterion`] runs a random walk for each channel with the medium's
//! `sigma_a`, `sigma_s`, Henyey-Greenstein `g` and the boundary's `eta`, under even
//! (diffuse) lighting, in the object's [`Shape`], and compares what each diffusion
//! model ([`ModelKind::ALL`]), plus the exact single scattering the renderer adds (the
//! walk's own single-scattering tally), lets out with what the walk lets out:
//! `e_c = T_avg (R_model + R_single - R_walk) / (T_avg R_walk + 1 - T_avg)`, the
//! error over the object's light, its boundary's own reflection `1 - T_avg` included
//! (see above). Under even lighting an object's radiance is proportional to that
//! light, so this is the error of its image;
//! light lost through a thin object's back, low albedo and the missing near-field peak
//! all show in it. The profile error (the fraction of exitance misplaced) is reported
//! too ([`TransportCriterion::profile_error`]): it bounds what a sharp shadow edge or a
//! small light would show.
//!
//! **A sphere** ([`Shape::Sphere`], the renderer's analytic spheres) is walked as
//! itself ([`sphere_walk`](mod@crate::diffusion::sphere_walk)): lit by radiance uniform
//! over every outside direction, the entry refracted with its Fresnel weight as the
//! slab's diffuse incidence, Fresnel reflection and transmission at the curved
//! boundary. `R_walk` is everything that leaves the sphere (the light crossing it
//! unscattered too, which a volumetric render shows and a diffusion render does not),
//! `R_single` the walk's exits after one collision without an internal reflection (what
//! the renderer's single-scattering term computes exactly on a sphere), and `R_model`
//! what a render of the model lets out of the uniformly lit sphere
//! ([`sphere_exitance`](mod@crate::diffusion::sphere_exitance): the BSSRDF integrated
//! over the sphere's surface at the Euclidean distance the renderer's probe rays use;
//! for the standard and better dipoles their flat reflectance within a chord of the
//! diameter, the standard dipole's exit loss included; the directional dipole at the
//! sphere's normals under diffuse light). Because every point of a uniformly lit sphere
//! is alike, the mean radiance over its image is what leaves per unit area over `pi`
//! whatever the exit directions, so the comparison of totals is the comparison of the
//! images' means. Measured against renders on `renderer/scenes/translucent_hg.json`
//! (`renderer/README.md`, "How good the estimate is"): every model within a factor of
//! 1.3 of its render's mean bias on the three spheres (the slab of the sphere's
//! diameter was within a factor of 2 in five of the nine cases).
//!
//! **Anything else** ([`Shape::Slab`]: a mesh's thinnest feature, or an unbounded
//! medium) is walked in a slab as thick as the object ([`random_walk`],
//! [`Incidence::Diffuse`]; the slab of `src/diffusion/study.rs`, whose chart
//! `plots/diffusion_error.png` shows the same error against albedo and thickness),
//! against each model of the semi-infinite medium: `R_walk` is the slab's scattered
//! reflectance through its lit face, `R_model` what a render of the model lets out
//! ([`crate::diffusion::DiffusionModel::rendered_reflectance`]: the standard dipole as
//! published keeps only `1 - 2 C1(1/eta)` of its `R_d`; the directional dipole's total
//! is taken at normal incidence; light entering obliquely scatters back more than at
//! normal incidence, by 5 % at `alpha' = 0.99`, `g = 0.8`, which the dipoles, whose
//! source depth ignores the direction of entry, do not see). Not measured for meshes:
//! their curvature, and light that crosses a thin part to leave elsewhere on the object.
//! Not measured for any shape: oblique or uneven lighting (a scene's lights) and the
//! exit direction (the walks tally where light leaves, not where it goes; on a
//! uniformly lit sphere it does not matter, above).
//!
//! Diffusion is possible only where the renderer's diffusion integrators apply (a
//! homogeneous medium inside a smooth dielectric shape: [`MediumCase::diffusion_blocker`]);
//! elsewhere the walk is still run (for the phase and colour criteria and to report
//! what diffusion would cost).
//!
//! # Phase: HG or tabulated
//!
//! Multiple scattering forgets the phase function's shape beyond `g` (similarity);
//! single scattering does not. [`phase_error`]: `e_c = s_c L1_c / 2`, where `s_c` is
//! the share of singly scattered light in all light leaving the slab or the sphere
//! (reflected and transmitted, unscattered included, from the walk) and `L1_c = int
//! |p_HG - p| dOmega` ([`crate::phase::HgError::l1`]) is twice the fraction of singly
//! scattered power HG sends the wrong way. Measured against renders
//! (`renderer/README.md`, "Advisor").
//!
//! # Colour: RGB or spectral
//!
//! [`color_criterion`]: the renderer transports each channel with band-averaged
//! coefficients ([`crate::colorimetry::spectrum_to_rgb_bands`]). A spectral renderer
//! would average the *result* over the band instead. For the two quantities an image
//! of the medium is made of, with the band weights `w_c(lambda)`:
//!
//! - the diffuse reflectance of a thick object, `R(alpha'(lambda))` (the better dipole's
//!   total reflectance at the boundary's `eta`): `e_R = |<R(alpha'(lambda))>_c -
//!   R(alpha'_c)| / R(alpha'_c)`;
//! - the unscattered transmittance through the object of light entering diffusely,
//!   `T_L(sigma_t) = <exp(-sigma_t s(mu_t))>` over the refracted cosines `mu_t` of
//!   cosine-weighted incidence with Fresnel weights (as the walk), `s` the path
//!   across: `L / mu_t` through a slab of thickness `L`, the chord `2 R mu_t` of a
//!   sphere of radius `R`:
//!   `e_T = |<T_L(sigma_t(lambda))>_c - T_L(sigma_t,c)| / T_L(sigma_t,c)`;
//!
//! each weighted by its share of the light leaving (the walk's scattered light and
//! unscattered transmittance): `e_c = (R e_R + T e_T) / (R + T)`. Only table media have
//! spectra; media given in RGB are RGB by definition (error 0).
//!
//! The renderer's spectral mode (`render --spectral-media K`) averages K wavelengths per
//! band, the equal-weight strata of [`crate::colorimetry::rgb_band_strata`]; the same
//! `e_c` with the strata's means in place of the band averages is its error,
//! [`ColorCriterion::spectral_errors`] for each K of [`SPECTRAL_PASSES`].

use crate::colorimetry::{cie, interpolate, rgb_band_weights};
use crate::diffusion::profile::annulus_mean;
use crate::diffusion::reference::{random_walk, Incidence, RandomWalkConfig, RandomWalkResult};
use crate::diffusion::sphere_exitance::sphere_exitance;
use crate::diffusion::sphere_walk::{sphere_walk, SphereWalkConfig, SphereWalkResult};
use crate::diffusion::study::PROFILE_BIN_EDGES;
use crate::diffusion::{BetterDipole, DiffusionError, ModelKind, RadialProfile};
use crate::microfacet::{average_albedo, Masking, Ndf};

/// Why an advice could not be computed; every message names the field and the value.
#[derive(Debug, Clone, PartialEq)]
pub enum AdvisorError {
    /// A parameter out of its domain.
    Invalid {
        field: &'static str,
        value: f64,
        reason: &'static str,
    },
    /// The random walk or a diffusion model refused the coefficients.
    Diffusion(DiffusionError),
}

impl std::fmt::Display for AdvisorError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AdvisorError::Invalid {
                field,
                value,
                reason,
            } => write!(f, "{field} is {value}: {reason}"),
            AdvisorError::Diffusion(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for AdvisorError {}

impl From<DiffusionError> for AdvisorError {
    fn from(e: DiffusionError) -> Self {
        AdvisorError::Diffusion(e)
    }
}

/// How hard to look.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdvisorOptions {
    /// Largest acceptable estimated relative error of the medium's radiance, `> 0`.
    pub tolerance: f64,
    /// Random walks per channel, `> 0`.
    pub walks: u64,
    /// Seed of every walk (the advice is deterministic).
    pub seed: u64,
}

impl AdvisorOptions {
    /// The command's default: 5e4 walks per channel (the walk's standard error of a
    /// dense medium's reflectance is then ~0.3 %, far below the diffusion errors of
    /// 5-20 % it resolves), seed 2024.
    pub fn new(tolerance: f64) -> Result<AdvisorOptions, AdvisorError> {
        check_tolerance(tolerance)?;
        Ok(AdvisorOptions {
            tolerance,
            walks: 50_000,
            seed: 2024,
        })
    }

    /// For tests: 8000 walks per channel (standard errors ~0.8 % on a dense medium).
    pub fn quick(tolerance: f64) -> Result<AdvisorOptions, AdvisorError> {
        Ok(AdvisorOptions {
            walks: 8000,
            ..AdvisorOptions::new(tolerance)?
        })
    }
}

/// The accuracy a medium's table must give its coefficients so that the object's
/// light stays within `share` (relative): `share (1 - g_max) / s`, `s >= 1` the largest
/// sensitivity `|d ln R / d ln sigma|` of the better dipole's diffuse reflectance to
/// `sigma_s` or `sigma_a` over the channels (below 1 at high albedo, where `R` depends
/// on `sqrt(1 - alpha')`; just above 1 at low albedo), and `1 - g` because an absolute
/// error of `g` is a relative error `1 / (1 - g)` times larger of `sigma_s'`. What the
/// table then needs is [`crate::medium::needs::table_needs`].
pub fn coefficient_tolerance(case: &MediumCase, share: f64) -> Result<f64, AdvisorError> {
    check_tolerance(share)?;
    let ch = &case.channels;
    let eta = if case.eta > 0.0 { case.eta } else { 1.0 };
    let mut s: f64 = 1.0;
    let mut g_max: f64 = 0.0;
    for c in 0..3 {
        let r = |sa: f64, ss: f64| -> Result<f64, AdvisorError> {
            Ok(BetterDipole::new(sa, ss * (1.0 - ch.g[c]), eta)?.total_reflectance())
        };
        let (sa, ss) = (ch.sigma_a[c].max(0.0), ch.sigma_s[c].max(0.0));
        let r0 = r(sa, ss)?;
        if r0 > 0.0 {
            let h = 1e-4;
            let ds = (r(sa, ss * (1.0 + h))?.ln() - r0.ln()).abs() / h;
            let da = if sa > 0.0 {
                (r(sa * (1.0 + h), ss)?.ln() - r0.ln()).abs() / h
            } else {
                0.0
            };
            s = s.max(ds).max(da);
        }
        g_max = g_max.max(ch.g[c]);
    }
    Ok(share * (1.0 - g_max).clamp(0.01, 1.0) / s)
}

/// Refuse a tolerance that is not a positive finite number.
pub fn check_tolerance(tolerance: f64) -> Result<(), AdvisorError> {
    if tolerance > 0.0 && tolerance.is_finite() {
        Ok(())
    } else {
        Err(AdvisorError::Invalid {
            field: "tolerance",
            value: tolerance,
            reason: "it must be a positive relative error, e.g. 0.05",
        })
    }
}

/// Per-channel (red, green, blue) coefficients, per unit length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Channels {
    pub sigma_a: [f64; 3],
    pub sigma_s: [f64; 3],
    /// Henyey-Greenstein asymmetry (the mean cosine), `(-1, 1)`.
    pub g: [f64; 3],
}

impl Channels {
    /// `sigma_a + sigma_s (1 - g)` of channel `c`.
    pub fn sigma_t_reduced(&self, c: usize) -> f64 {
        self.sigma_a[c] + self.sigma_s[c] * (1.0 - self.g[c])
    }
    /// The reduced albedo `sigma_s' / sigma_t'` of channel `c` (0 without extinction).
    pub fn albedo_reduced(&self, c: usize) -> f64 {
        let t = self.sigma_t_reduced(c);
        if t > 0.0 {
            self.sigma_s[c] * (1.0 - self.g[c]) / t
        } else {
            0.0
        }
    }
}

/// A medium's spectra, per unit length (the same unit as [`Channels`]), aligned with
/// `wavelengths_nm`.
#[derive(Debug, Clone, PartialEq)]
pub struct Spectra {
    pub wavelengths_nm: Vec<f64>,
    pub sigma_a: Vec<f64>,
    pub sigma_s: Vec<f64>,
    pub g: Vec<f64>,
}

/// The object a medium fills, as [`transport_criterion`] models it; lengths in the
/// unit of the coefficients.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// A slab of `thickness` (a mesh's thinnest feature, `> 0`), lit from one side;
    /// `f64::INFINITY` for a medium without bounds.
    Slab { thickness: f64 },
    /// A sphere of `radius` (`> 0`, finite), lit evenly from every direction.
    Sphere { radius: f64 },
}

impl Shape {
    /// The object's thickness: the slab's, the sphere's diameter.
    pub fn thickness(&self) -> f64 {
        match *self {
            Shape::Slab { thickness } => thickness,
            Shape::Sphere { radius } => 2.0 * radius,
        }
    }

    /// What the walk runs in, for the reasons: "a slab of the object's thickness".
    pub fn walk_name(&self) -> &'static str {
        match self {
            Shape::Slab { .. } => "a slab of the object's thickness",
            Shape::Sphere { .. } => "the sphere itself, lit evenly",
        }
    }
}

/// Everything the advisor needs to know about one medium in one object.
#[derive(Debug, Clone, PartialEq)]
pub struct MediumCase {
    /// The coefficients the renderer uses.
    pub channels: Channels,
    /// Relative index `n_inside / n_outside` of the boundary (1 for a null boundary).
    pub eta: f64,
    /// The object the medium fills, as the transport criterion walks it.
    pub shape: Shape,
    /// `None` if the renderer's diffusion integrators can render this medium (a
    /// homogeneous medium inside a smooth dielectric), else why not.
    pub diffusion_blocker: Option<String>,
    /// Whether the coefficients are constant in space (a grid is not: no walk is run).
    pub homogeneous: bool,
    /// The medium's spectra (table media).
    pub spectra: Option<Spectra>,
    /// `int |p_HG - p| dOmega` of each band's tabulated phase function (table media);
    /// `None`: the medium is given with an HG (or isotropic) phase function.
    pub hg_l1: Option<[f64; 3]>,
}

/// Light transport in the medium.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transport {
    /// A diffusion BSSRDF (with the renderer's single-scattering term).
    Diffusion(ModelKind),
    /// Volumetric path tracing.
    Volumetric,
}

impl Transport {
    /// `"diffusion"` or `"volumetric"`.
    pub fn name(self) -> &'static str {
        match self {
            Transport::Diffusion(_) => "diffusion",
            Transport::Volumetric => "volumetric",
        }
    }
}

/// The phase function.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PhaseChoice {
    Hg,
    Tabulated,
}

impl PhaseChoice {
    /// `"hg"` or `"tabulated"`.
    pub fn name(self) -> &'static str {
        match self {
            PhaseChoice::Hg => "hg",
            PhaseChoice::Tabulated => "tabulated",
        }
    }
}

/// Colour transport.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColorChoice {
    Rgb,
    Spectral,
}

impl ColorChoice {
    /// `"rgb"` or `"spectral"`.
    pub fn name(self) -> &'static str {
        match self {
            ColorChoice::Rgb => "rgb",
            ColorChoice::Spectral => "spectral",
        }
    }
}

/// The walk's light leaving the object, per channel, per unit power entering. A
/// slab's lit side is its top face; a sphere's is all of it (lit evenly), so there
/// `reflectance` is every scattered exit and `transmittance` the light that crosses
/// unscattered, leaving on the far side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WalkLight {
    /// Scattered reflectance (single + multiple).
    pub reflectance: f64,
    /// Its singly scattered part (in a sphere with or without internal reflections).
    pub reflectance_single: f64,
    /// Its standard error (a slab: all exits through the top; a sphere: all exits).
    pub reflectance_std_error: f64,
    /// Transmittance, every order (a sphere: unscattered only).
    pub transmittance: f64,
    /// Its singly scattered part.
    pub transmittance_single: f64,
    /// Its unscattered part (Beer-Lambert with the faces' Fresnel reflections).
    pub transmittance_unscattered: f64,
    /// Light mirrored back by the bottom face without scattering (0 in a sphere).
    pub reflectance_unscattered: f64,
    /// Mean collisions per walk.
    pub mean_events: f64,
}

impl WalkLight {
    fn of(w: &RandomWalkResult) -> WalkLight {
        WalkLight {
            reflectance: w.reflectance_single.mean + w.reflectance_multiple.mean,
            reflectance_single: w.reflectance_single.mean,
            reflectance_std_error: w.reflectance.std_error,
            transmittance: w.transmittance.mean,
            transmittance_single: w.transmittance_single.mean,
            transmittance_unscattered: w.transmittance_unscattered.mean,
            reflectance_unscattered: w.reflectance_unscattered.mean,
            mean_events: w.mean_events,
        }
    }

    fn of_sphere(w: &SphereWalkResult) -> WalkLight {
        WalkLight {
            reflectance: w.scattered(),
            reflectance_single: w.exit_single.mean + w.exit_single_reflected.mean,
            reflectance_std_error: w.exit.std_error,
            transmittance: w.exit_unscattered.mean,
            transmittance_single: 0.0,
            transmittance_unscattered: w.exit_unscattered.mean,
            reflectance_unscattered: 0.0,
            mean_events: w.mean_events,
        }
    }

    /// Everything that leaves, through either face, at any order.
    pub fn total(&self) -> f64 {
        self.reflectance + self.reflectance_unscattered + self.transmittance
    }

    /// The share of singly scattered light in everything that leaves.
    pub fn single_share(&self) -> f64 {
        let t = self.total();
        if t > 0.0 {
            (self.reflectance_single + self.transmittance_single) / t
        } else {
            0.0
        }
    }
}

/// One diffusion model's error on this medium.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelEstimate {
    pub model: ModelKind,
    /// Per channel `T_avg (R_model + R_single - R_scattered) / (T_avg R_scattered + 1 -
    /// T_avg)`, signed: the model's error of the object's light, its boundary's own
    /// reflection `1 - T_avg` included (for a sphere `R_scattered` is everything that
    /// leaves it, unscattered included).
    pub channel_errors: [f64; 3],
    /// Their channel-weighted RMS (see the [module docs](self)).
    pub error: f64,
    /// The weighted RMS of the channels' misplaced exitance over `R_scattered`.
    pub profile_error: f64,
}

/// The outcome of [`transport_criterion`].
#[derive(Debug, Clone, PartialEq)]
pub struct TransportCriterion {
    /// Per channel, what the walk measured (`None` for a heterogeneous medium).
    pub light: Option<[WalkLight; 3]>,
    /// Every model's error, in the order of [`ModelKind::ALL`] (empty without a walk).
    pub models: Vec<ModelEstimate>,
    /// The thickness in reduced mean free paths, per channel.
    pub thickness_mfp: [f64; 3],
    /// The reduced albedo, per channel.
    pub albedo_reduced: [f64; 3],
    /// Why diffusion cannot be used at all, if so.
    pub blocker: Option<String>,
}

impl TransportCriterion {
    /// The most accurate model, if diffusion is possible.
    pub fn best(&self) -> Option<&ModelEstimate> {
        if self.blocker.is_some() {
            return None;
        }
        self.models
            .iter()
            .min_by(|a, b| a.error.total_cmp(&b.error))
    }

    /// The estimate of `model`.
    pub fn model(&self, model: ModelKind) -> Option<&ModelEstimate> {
        self.models.iter().find(|m| m.model == model)
    }

    /// The best model's profile error.
    pub fn profile_error(&self) -> Option<f64> {
        self.best().map(|m| m.profile_error)
    }
}

/// `sqrt(sum (e_c L_c)^2 / 3) / (sum L_c / 3)`: the channel-weighted RMS of relative
/// errors `e` of channels carrying light `l` (0 when there is no light).
pub fn weighted_rms(e: [f64; 3], l: [f64; 3]) -> f64 {
    let mean = (l[0] + l[1] + l[2]) / 3.0;
    if mean <= 0.0 || mean.is_nan() {
        return 0.0;
    }
    let ms = (0..3).map(|c| (e[c] * l[c]).powi(2)).sum::<f64>() / 3.0;
    ms.sqrt() / mean
}

fn check_case(case: &MediumCase) -> Result<(), AdvisorError> {
    let bad = |field, value, reason| AdvisorError::Invalid {
        field,
        value,
        reason,
    };
    let ch = &case.channels;
    for c in 0..3 {
        for (field, v) in [("sigma_a", ch.sigma_a[c]), ("sigma_s", ch.sigma_s[c])] {
            if v < 0.0 || !v.is_finite() {
                return Err(bad(field, v, "a coefficient must be finite and >= 0"));
            }
        }
        if ch.g[c] <= -1.0 || ch.g[c] >= 1.0 || ch.g[c].is_nan() {
            return Err(bad("g", ch.g[c], "the mean cosine must be in (-1, 1)"));
        }
    }
    if case.eta <= 0.0 || !case.eta.is_finite() {
        return Err(bad("eta", case.eta, "the relative index must be > 0"));
    }
    match case.shape {
        Shape::Slab { thickness } if thickness <= 0.0 || thickness.is_nan() => Err(bad(
            "thickness",
            thickness,
            "the object's thickness must be > 0 (infinite for an unbounded medium)",
        )),
        Shape::Sphere { radius } if radius <= 0.0 || !radius.is_finite() => Err(bad(
            "radius",
            radius,
            "the sphere's radius must be finite and > 0",
        )),
        _ => Ok(()),
    }
}

/// The transport criterion of the [module docs](self): one walk per channel with the
/// medium's coefficients in the object's [`Shape`] (a slab of its thickness, or the
/// sphere), against every diffusion model.
pub fn transport_criterion(
    case: &MediumCase,
    options: &AdvisorOptions,
) -> Result<TransportCriterion, AdvisorError> {
    check_case(case)?;
    let ch = &case.channels;
    let thickness_mfp = std::array::from_fn(|c| case.shape.thickness() * ch.sigma_t_reduced(c));
    let albedo_reduced = std::array::from_fn(|c| ch.albedo_reduced(c));
    let mut blocker = case.diffusion_blocker.clone();
    let no_extinction = (0..3).any(|c| ch.sigma_a[c] + ch.sigma_s[c] <= 0.0);
    if !case.homogeneous || no_extinction {
        if blocker.is_none() {
            blocker = Some(if no_extinction {
                "a channel has no extinction: nothing to diffuse".into()
            } else {
                "heterogeneous: the diffusion models need constant coefficients".into()
            });
        }
        return Ok(TransportCriterion {
            light: None,
            models: Vec::new(),
            thickness_mfp,
            albedo_reduced,
            blocker,
        });
    }
    let (light, models) = match case.shape {
        Shape::Slab { thickness } => slab_criterion(case, thickness, options)?,
        Shape::Sphere { radius } => sphere_criterion(case, radius, options)?,
    };
    Ok(TransportCriterion {
        light: Some(light),
        models,
        thickness_mfp,
        albedo_reduced,
        blocker,
    })
}

/// The bin edges of channel `c`'s walk: [`PROFILE_BIN_EDGES`] in its reduced mean free
/// paths.
fn profile_edges(ch: &Channels, c: usize) -> Vec<f64> {
    let mfp = 1.0 / ch.sigma_t_reduced(c);
    PROFILE_BIN_EDGES.iter().map(|e| e * mfp).collect()
}

/// Under even light, the share of the light arriving at a boundary of relative index
/// `eta` that enters (`T_avg = int_0^1 T(mu) 2 mu dmu`) and the share it reflects
/// (`1 - T_avg`, which every render of the object shows alike).
fn boundary_split(eta: f64) -> (f64, f64) {
    let t = crate::diffusion::reference::diffuse_transmittance(eta);
    (t, 1.0 - t)
}

/// The slab walk of every channel and every model's error against it.
fn slab_criterion(
    case: &MediumCase,
    thickness: f64,
    options: &AdvisorOptions,
) -> Result<([WalkLight; 3], Vec<ModelEstimate>), AdvisorError> {
    let ch = &case.channels;
    let walks: Vec<RandomWalkResult> = (0..3)
        .map(|c| {
            let mut config = RandomWalkConfig::new(
                ch.sigma_a[c],
                ch.sigma_s[c],
                ch.g[c],
                case.eta,
                profile_edges(ch, c),
                options.walks,
                options.seed.wrapping_add(c as u64),
            );
            config.thickness = thickness;
            config.incidence = Incidence::Diffuse;
            random_walk(&config)
        })
        .collect::<Result<_, _>>()?;
    let light: [WalkLight; 3] = std::array::from_fn(|c| WalkLight::of(&walks[c]));
    // The object's light per unit light arriving: what enters and comes back, plus
    // what the boundary reflects (module docs).
    let (t_in, r_boundary) = boundary_split(case.eta);
    let weights = light.map(|l| t_in * l.reflectance + r_boundary);
    let area = |r0: f64, r1: f64| std::f64::consts::PI * (r1 * r1 - r0 * r0);
    let mut models = Vec::new();
    for kind in ModelKind::ALL {
        let mut e = [0.0; 3];
        let mut misplaced = [0.0; 3];
        for c in 0..3 {
            let w = &walks[c];
            let model = kind.build(ch.sigma_a[c], ch.sigma_s[c], ch.g[c], case.eta)?;
            // What a render of the model lets out (the standard dipole as published
            // loses `2 C1(1/eta)` of its `R_d` at the exit), not its `R_d`.
            let total = model.rendered_reflectance();
            let exit = model.exit_fraction();
            let r_scattered = light[c].reflectance;
            e[c] = if r_scattered > 0.0 {
                t_in * (total - w.reflectance_multiple.mean) / weights[c]
            } else {
                0.0
            };
            // The misplaced exitance, as study.rs: per bin and beyond the last edge.
            let mut sum = 0.0;
            let mut model_inside = 0.0;
            let mut walk_inside = 0.0;
            for b in &w.bins {
                let m = exit * annulus_mean(&model, b.r0, b.r1) * area(b.r0, b.r1);
                let x = b.multiple.mean * area(b.r0, b.r1);
                sum += (m - x).abs();
                model_inside += m;
                walk_inside += x;
            }
            sum += ((total - model_inside) - (w.reflectance_multiple.mean - walk_inside)).abs();
            misplaced[c] = if r_scattered > 0.0 {
                sum / r_scattered
            } else {
                0.0
            };
        }
        models.push(ModelEstimate {
            model: kind,
            channel_errors: e,
            error: weighted_rms(e, weights),
            profile_error: weighted_rms(misplaced, light.map(|l| l.reflectance)),
        });
    }
    Ok((light, models))
}

/// The sphere walk of every channel and every model's error against it (module docs,
/// "On a sphere").
fn sphere_criterion(
    case: &MediumCase,
    radius: f64,
    options: &AdvisorOptions,
) -> Result<([WalkLight; 3], Vec<ModelEstimate>), AdvisorError> {
    let ch = &case.channels;
    let diameter = 2.0 * radius;
    // The profile's bins up to the diameter (no chord is longer).
    let edges: [Vec<f64>; 3] = std::array::from_fn(|c| {
        let all = profile_edges(ch, c);
        let mut e: Vec<f64> = all.iter().copied().filter(|&x| x < diameter).collect();
        if all.len() > e.len() {
            e.push(diameter);
        }
        e
    });
    let walks: Vec<SphereWalkResult> = (0..3)
        .map(|c| {
            sphere_walk(&SphereWalkConfig::new(
                ch.sigma_a[c],
                ch.sigma_s[c],
                ch.g[c],
                case.eta,
                radius,
                edges[c].clone(),
                options.walks,
                options.seed.wrapping_add(c as u64),
            ))
        })
        .collect::<Result<_, _>>()?;
    let light: [WalkLight; 3] = std::array::from_fn(|c| WalkLight::of_sphere(&walks[c]));
    // Everything that leaves is seen: the scattered light and the light crossing,
    // beside what the boundary reflects (module docs).
    let (t_in, r_boundary) = boundary_split(case.eta);
    let seen: [f64; 3] = std::array::from_fn(|c| walks[c].exit.mean);
    let object: [f64; 3] = std::array::from_fn(|c| t_in * seen[c] + r_boundary);
    let area = |r0: f64, r1: f64| {
        let (a, b) = (r0.min(diameter), r1.min(diameter));
        std::f64::consts::PI * (b * b - a * a)
    };
    let mut models = Vec::new();
    for kind in ModelKind::ALL {
        let mut e = [0.0; 3];
        let mut misplaced = [0.0; 3];
        for c in 0..3 {
            let w = &walks[c];
            let model = kind.build(ch.sigma_a[c], ch.sigma_s[c], ch.g[c], case.eta)?;
            let exitance = sphere_exitance(&model, radius, &edges[c]);
            // The render: the model's exit plus the exact single scattering (the
            // walk's own tally of it); no unscattered light.
            let rendered = exitance.total + w.exit_single.mean;
            e[c] = if seen[c] > 0.0 {
                t_in * (rendered - seen[c]) / object[c]
            } else {
                0.0
            };
            // Misplaced exitance: per chord bin and beyond the last edge, against the
            // walk's diffuse part (all scattered light but the renderer's single
            // scattering), plus the unscattered light no diffusion render has.
            let mut sum = 0.0;
            let mut model_inside = 0.0;
            let mut walk_inside = 0.0;
            for (b, &m) in w.bins.iter().zip(&exitance.bins) {
                let x = b.multiple.mean * area(b.r0, b.r1);
                sum += (m - x).abs();
                model_inside += m;
                walk_inside += x;
            }
            sum += ((exitance.total - model_inside) - (w.diffuse() - walk_inside)).abs();
            sum += w.exit_unscattered.mean;
            misplaced[c] = if seen[c] > 0.0 { sum / seen[c] } else { 0.0 };
        }
        models.push(ModelEstimate {
            model: kind,
            channel_errors: e,
            error: weighted_rms(e, object),
            profile_error: weighted_rms(misplaced, seen),
        });
    }
    Ok((light, models))
}

/// The phase criterion of the [module docs](self): `s_c L1_c / 2` per channel,
/// weighted by the light leaving; 0 when there is no table (nothing to compare).
pub fn phase_error(hg_l1: [f64; 3], light: &[WalkLight; 3]) -> f64 {
    let e = std::array::from_fn(|c| light[c].single_share() * 0.5 * hg_l1[c]);
    weighted_rms(e, light.map(|l| l.total()))
}

/// The outcome of [`color_criterion`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColorCriterion {
    /// Per channel: the relative error of the reflectance of band-averaged coefficients.
    pub reflectance_errors: [f64; 3],
    /// Per channel: the same for the unscattered transmittance.
    pub transmittance_errors: [f64; 3],
    /// The channel-weighted error.
    pub error: f64,
    /// The channel-weighted error of a spectral render with `k` wavelengths per channel
    /// ([`crate::colorimetry::rgb_band_strata`]: the band average by `k` equal-weight
    /// strata) against the exact band average, for each `k` of [`SPECTRAL_PASSES`].
    pub spectral_errors: [(usize, f64); SPECTRAL_PASSES.len()],
}

/// The numbers of wavelengths per channel (passes of a spectral render) the colour
/// criterion measures.
pub const SPECTRAL_PASSES: [usize; 8] = [2, 3, 4, 6, 8, 12, 16, 32];

impl ColorCriterion {
    /// The fewest passes of a spectral render whose band quadrature stays within
    /// `tolerance`, with that error; the most measured if none does.
    pub fn passes_for(&self, tolerance: f64) -> (usize, f64) {
        self.spectral_errors
            .iter()
            .copied()
            .find(|&(_, e)| e <= tolerance)
            .or_else(|| self.spectral_errors.last().copied())
            .unwrap_or((1, self.error))
    }
}

/// The colour criterion of the [module docs](self), from the spectra, the channels the
/// renderer uses, `eta`, the object's shape and the walk's light.
pub fn color_criterion(
    spectra: &Spectra,
    channels: &Channels,
    eta: f64,
    shape: &Shape,
    light: &[WalkLight; 3],
) -> Result<ColorCriterion, AdvisorError> {
    let n = spectra.wavelengths_nm.len();
    if n < 2 || spectra.sigma_a.len() != n || spectra.sigma_s.len() != n || spectra.g.len() != n {
        return Err(AdvisorError::Invalid {
            field: "spectra",
            value: n as f64,
            reason: "need >= 2 wavelengths and sigma_a, sigma_s, g of the same length",
        });
    }
    let reflectance = |sigma_a: f64, sigma_s: f64, g: f64| -> Result<f64, AdvisorError> {
        Ok(BetterDipole::new(sigma_a.max(0.0), sigma_s * (1.0 - g), eta)?.total_reflectance())
    };
    // Under diffuse incidence, as the walk: outside cosines by 16-point Gauss-Legendre,
    // weighted by 2 mu_o T(mu_o) / T_avg, each refracted ray crossing the slab's L /
    // mu_t or the sphere's chord 2 R mu_t.
    let rule = crate::quadrature::gauss_legendre(16);
    let paths: Vec<(f64, f64)> = rule
        .nodes
        .iter()
        .zip(&rule.weights)
        .filter_map(|(&x, &w)| {
            let mu_o = 0.5 * (x + 1.0);
            let f = crate::fresnel::dielectric(mu_o, eta);
            let mu_t = f.cos_theta_t?;
            let length = match *shape {
                Shape::Slab { thickness } => thickness / mu_t,
                Shape::Sphere { radius } => 2.0 * radius * mu_t,
            };
            (mu_t > 0.0).then_some((w * mu_o * (1.0 - f.r), length))
        })
        .collect();
    let t_sum: f64 = paths.iter().map(|p| p.0).sum();
    let transmittance = |sigma_t: f64| {
        if shape.thickness().is_finite() && t_sum > 0.0 {
            paths
                .iter()
                .map(|&(w, length)| w * (-sigma_t * length).exp())
                .sum::<f64>()
                / t_sum
        } else {
            0.0
        }
    };
    let t = cie();
    let weights = rgb_band_weights();
    let mut sum_r = [0.0; 3];
    let mut sum_t = [0.0; 3];
    let mut sum_w = [0.0; 3];
    let l = &spectra.wavelengths_nm;
    for (i, &lambda) in t.wavelengths_nm.iter().enumerate() {
        if weights.iter().all(|w| w[i] <= 0.0) {
            continue;
        }
        let sa = interpolate(l, &spectra.sigma_a, lambda);
        let ss = interpolate(l, &spectra.sigma_s, lambda);
        let g = interpolate(l, &spectra.g, lambda);
        let r = reflectance(sa, ss, g)?;
        let tr = transmittance(sa + ss);
        for c in 0..3 {
            let w = weights[c][i];
            sum_r[c] += w * r;
            sum_t[c] += w * tr;
            sum_w[c] += w;
        }
    }
    let mut reflectance_errors = [0.0; 3];
    let mut transmittance_errors = [0.0; 3];
    let mut e = [0.0; 3];
    for c in 0..3 {
        let r_rgb = reflectance(channels.sigma_a[c], channels.sigma_s[c], channels.g[c])?;
        let t_rgb = transmittance(channels.sigma_a[c] + channels.sigma_s[c]);
        let rel = |band: f64, rgb: f64| {
            if rgb > 0.0 {
                (band - rgb).abs() / rgb
            } else if band > 0.0 {
                1.0
            } else {
                0.0
            }
        };
        reflectance_errors[c] = rel(sum_r[c] / sum_w[c], r_rgb);
        transmittance_errors[c] = rel(sum_t[c] / sum_w[c], t_rgb);
        let (wr, wt) = (light[c].reflectance, light[c].transmittance_unscattered);
        e[c] = if wr + wt > 0.0 {
            (wr * reflectance_errors[c] + wt * transmittance_errors[c]) / (wr + wt)
        } else {
            0.0
        };
    }
    // A spectral render with k passes: the band averages by k strata.
    let mut spectral_errors = SPECTRAL_PASSES.map(|k| (k, 0.0));
    for (slot, k) in spectral_errors.iter_mut().zip(SPECTRAL_PASSES) {
        let strata = crate::colorimetry::rgb_band_strata(k);
        let mut e_k = [0.0; 3];
        for c in 0..3 {
            let (mut r_k, mut t_k) = (0.0, 0.0);
            for lambda in &strata {
                let sa = interpolate(l, &spectra.sigma_a, lambda[c]);
                let ss = interpolate(l, &spectra.sigma_s, lambda[c]);
                let g = interpolate(l, &spectra.g, lambda[c]);
                r_k += reflectance(sa, ss, g)? / k as f64;
                t_k += transmittance(sa + ss) / k as f64;
            }
            let rel = |approx: f64, exact: f64| {
                if exact > 0.0 {
                    (approx - exact).abs() / exact
                } else {
                    0.0
                }
            };
            let (wr, wt) = (light[c].reflectance, light[c].transmittance_unscattered);
            e_k[c] = if wr + wt > 0.0 {
                (wr * rel(r_k, sum_r[c] / sum_w[c]) + wt * rel(t_k, sum_t[c] / sum_w[c]))
                    / (wr + wt)
            } else {
                0.0
            };
        }
        slot.1 = weighted_rms(e_k, light.map(|l| l.total()));
    }
    Ok(ColorCriterion {
        reflectance_errors,
        transmittance_errors,
        error: weighted_rms(e, light.map(|l| l.total())),
        spectral_errors,
    })
}

/// One criterion's outcome: the error of its cheap option and why.
#[derive(Debug, Clone, PartialEq)]
pub struct CriterionAdvice {
    /// The relative error the cheap option would add (`None`: not possible at all).
    pub cheap_error: Option<f64>,
    /// What the chosen option adds to [`Advice::estimated_error`].
    pub error: f64,
    pub reason: String,
}

/// The advice for one medium.
#[derive(Debug, Clone, PartialEq)]
pub struct Advice {
    pub transport: Transport,
    pub phase: PhaseChoice,
    pub color: ColorChoice,
    /// One sentence per criterion.
    pub reason: String,
    /// The sum of the chosen options' errors (relative error of the medium's
    /// radiance; see the [module docs](self)).
    pub estimated_error: f64,
    pub transport_advice: CriterionAdvice,
    pub phase_advice: CriterionAdvice,
    pub color_advice: CriterionAdvice,
    /// The measurements behind it.
    pub transport_criterion: TransportCriterion,
    pub color_criterion: Option<ColorCriterion>,
    /// With spectral colour: the wavelengths per channel of the spectral render the
    /// advice assumes (its error is `color_advice.error`).
    pub spectral_passes: Option<usize>,
}

fn pct(x: f64) -> String {
    if x < 0.001 {
        format!("{:.2} %", 100.0 * x)
    } else {
        format!("{:.1} %", 100.0 * x)
    }
}

/// Advise on one medium; see the [module docs](self).
pub fn advise_medium(case: &MediumCase, options: &AdvisorOptions) -> Result<Advice, AdvisorError> {
    check_tolerance(options.tolerance)?;
    if options.walks == 0 {
        return Err(AdvisorError::Invalid {
            field: "walks",
            value: 0.0,
            reason: "it must be > 0",
        });
    }
    let tc = transport_criterion(case, options)?;
    let tol = options.tolerance;
    let mut budget = tol;
    let albedo_min = tc
        .albedo_reduced
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    let size_min = tc
        .thickness_mfp
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    let regime = format!(
        "reduced albedo >= {albedo_min:.4}, thickness >= {} reduced mean free paths",
        if size_min.is_finite() {
            format!("{size_min:.3}")
        } else {
            "infinite".into()
        }
    );

    // Transport.
    let (transport, transport_advice) = match (tc.best(), &tc.blocker) {
        (Some(best), _) if best.error <= budget => {
            budget -= best.error;
            (
                Transport::Diffusion(best.model),
                CriterionAdvice {
                    cheap_error: Some(best.error),
                    error: best.error,
                    reason: format!(
                        "diffusion: the {} with single scattering is {} from the random walk in {} ({regime}; profile misplaced {})",
                        best.model.name(),
                        pct(best.error),
                        case.shape.walk_name(),
                        pct(best.profile_error)
                    ),
                },
            )
        }
        (Some(best), _) => (
            Transport::Volumetric,
            CriterionAdvice {
                cheap_error: Some(best.error),
                error: 0.0,
                reason: format!(
                    "volumetric: the best diffusion model ({}) is {} from the random walk in {} ({regime}), above the tolerance {}",
                    best.model.name(),
                    pct(best.error),
                    case.shape.walk_name(),
                    pct(tol)
                ),
            },
        ),
        (None, blocker) => {
            let measured = tc
                .models
                .iter()
                .min_by(|a, b| a.error.total_cmp(&b.error))
                .map(|m| format!(" (diffusion would be {} off here; {regime})", pct(m.error)))
                .unwrap_or_default();
            (
                Transport::Volumetric,
                CriterionAdvice {
                    cheap_error: tc
                        .models
                        .iter()
                        .map(|m| m.error)
                        .min_by(|a, b| a.total_cmp(b)),
                    error: 0.0,
                    reason: format!(
                        "volumetric: {}{measured}",
                        blocker.as_deref().unwrap_or("diffusion is not possible")
                    ),
                },
            )
        }
    };

    // Colour.
    let color_criterion = match (&case.spectra, &tc.light) {
        (Some(s), Some(light)) => Some(color_criterion(
            s,
            &case.channels,
            case.eta,
            &case.shape,
            light,
        )?),
        _ => None,
    };
    let mut spectral_passes = None;
    let (color, color_advice) = match &color_criterion {
        None => (
            ColorChoice::Rgb,
            CriterionAdvice {
                cheap_error: Some(0.0),
                error: 0.0,
                reason: "rgb: the medium is given in RGB (no spectrum to compare)".into(),
            },
        ),
        Some(cc) if cc.error <= budget => {
            budget -= cc.error;
            (
                ColorChoice::Rgb,
                CriterionAdvice {
                    cheap_error: Some(cc.error),
                    error: cc.error,
                    reason: format!(
                        "rgb: band-averaged coefficients change the reflectance and transmittance by {}",
                        pct(cc.error)
                    ),
                },
            )
        }
        Some(cc) => {
            // A spectral render with the fewest passes within what is left.
            let (passes, e) = cc.passes_for(budget.max(0.0));
            budget -= e;
            spectral_passes = Some(passes);
            (
                ColorChoice::Spectral,
                CriterionAdvice {
                    cheap_error: Some(cc.error),
                    error: e,
                    reason: format!(
                        "spectral: band-averaged coefficients change the reflectance and transmittance by {}, above the remaining tolerance; {passes} wavelengths per channel (render --spectral-media {passes}) keep the band average within {}",
                        pct(cc.error),
                        pct(e)
                    ),
                },
            )
        }
    };

    // Phase.
    let (phase, phase_advice) = match (case.hg_l1, &tc.light) {
        (Some(l1), Some(light)) => {
            let e = phase_error(l1, light);
            let share = weighted_rms(light.map(|l| l.single_share()), light.map(|l| l.total()));
            let l1_max = l1.iter().copied().fold(0.0, f64::max);
            if e <= budget {
                (
                    PhaseChoice::Hg,
                    CriterionAdvice {
                        cheap_error: Some(e),
                        error: e,
                        reason: format!(
                            "hg: {} of the light leaving is singly scattered and HG's L1 distance from the table is <= {l1_max:.3}: {}",
                            pct(share),
                            pct(e)
                        ),
                    },
                )
            } else {
                (
                    PhaseChoice::Tabulated,
                    CriterionAdvice {
                        cheap_error: Some(e),
                        error: 0.0,
                        reason: format!(
                            "tabulated: {} of the light leaving is singly scattered and HG's L1 distance from the table is up to {l1_max:.3}: HG would be {} off",
                            pct(share),
                            pct(e)
                        ),
                    },
                )
            }
        }
        _ => (
            PhaseChoice::Hg,
            CriterionAdvice {
                cheap_error: None,
                error: 0.0,
                reason: "hg: the medium is given with a Henyey-Greenstein phase function (no table to compare)".into(),
            },
        ),
    };
    let estimated_error = transport_advice.error + color_advice.error + phase_advice.error;
    let reason = format!(
        "{}; {}; {}",
        transport_advice.reason, phase_advice.reason, color_advice.reason
    );
    Ok(Advice {
        transport,
        phase,
        color,
        reason,
        estimated_error,
        transport_advice,
        phase_advice,
        color_advice,
        transport_criterion: tc,
        color_criterion,
        spectral_passes,
    })
}

/// The advice for a rough conductor.
#[derive(Debug, Clone, PartialEq)]
pub struct MaterialAdvice {
    /// Whether energy compensation should be on.
    pub compensate: bool,
    /// The relative error of the reflected radiance of the advised model.
    pub estimated_error: f64,
    pub reason: String,
}

/// A rough conductor: single-scattering microfacet theory loses `1 - E_avg` of the
/// energy of a white (F = 1) surface (`E_avg` by quadrature,
/// [`crate::microfacet::average_albedo`]), which is the average relative error of its
/// reflected radiance under even lighting (a bound: a coloured Fresnel term loses less,
/// about `F_avg` times as much). Kulla-Conty compensation restores it to the
/// interpolation error of its tables (5e-6, `src/bsdf/compensation.rs`).
pub fn advise_rough_conductor(
    ndf: &Ndf,
    compensated: bool,
    tolerance: f64,
) -> Result<MaterialAdvice, AdvisorError> {
    check_tolerance(tolerance)?;
    let loss = (1.0 - average_albedo(ndf, Masking::HeightCorrelated).value).max(0.0);
    Ok(if compensated {
        MaterialAdvice {
            compensate: loss > tolerance,
            estimated_error: 5e-6,
            reason: if loss > tolerance {
                format!(
                    "as is: compensation restores the {} single scattering loses",
                    pct(loss)
                )
            } else {
                format!(
                    "compensation could be off: single scattering loses only {} here",
                    pct(loss)
                )
            },
        }
    } else if loss <= tolerance {
        MaterialAdvice {
            compensate: false,
            estimated_error: loss,
            reason: format!(
                "as is: single-scattering microfacet theory loses {} of the energy (white furnace)",
                pct(loss)
            ),
        }
    } else {
        MaterialAdvice {
            compensate: true,
            estimated_error: 5e-6,
            reason: format!(
                "turn on \"compensate\": single-scattering microfacet theory loses {} of the energy (white furnace)",
                pct(loss)
            ),
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grey(sigma_a: f64, sigma_s: f64, g: f64) -> Channels {
        Channels {
            sigma_a: [sigma_a; 3],
            sigma_s: [sigma_s; 3],
            g: [g; 3],
        }
    }

    /// An error of `sigma_a` or `sigma_s` within the coefficient tolerance moves the
    /// better dipole's reflectance (what an object shows) by at most the share, for a
    /// dense milk-like medium and for a low-albedo one. The dense medium's reflectance
    /// is insensitive (`|d ln R / d ln sigma| < 1`), so its `g` of 0.8 sets the
    /// tolerance, `share (1 - g)`; the dark one's sensitivity is above 1.
    #[test]
    fn coefficient_tolerance_keeps_the_reflectance_within_the_share() {
        let share = 0.01;
        let dense = grey(0.0005, 1.0, 0.8);
        let dark = grey(0.5, 1.0, 0.0);
        let mut tolerances = Vec::new();
        for ch in [dense, dark] {
            let t = coefficient_tolerance(&case(ch, f64::INFINITY), share).unwrap();
            assert!(t > 0.0 && t <= share, "{t}");
            let r = |sa: f64, ss: f64| {
                BetterDipole::new(sa, ss * (1.0 - ch.g[0]), 1.3)
                    .unwrap()
                    .total_reflectance()
            };
            let r0 = r(ch.sigma_a[0], ch.sigma_s[0]);
            for (fa, fs) in [
                (1.0 + t, 1.0),
                (1.0 - t, 1.0),
                (1.0, 1.0 + t),
                (1.0, 1.0 - t),
            ] {
                let moved = (r(ch.sigma_a[0] * fa, ch.sigma_s[0] * fs) / r0 - 1.0).abs();
                assert!(moved <= share * 1.01, "{moved} > {share} at tolerance {t}");
            }
            tolerances.push(t);
        }
        assert!(
            (tolerances[0] - share * 0.2).abs() < 1e-12,
            "{tolerances:?}"
        );
        assert!(tolerances[1] < share, "{tolerances:?}");
        assert!(coefficient_tolerance(&case(dark, 1.0), 0.0).is_err());
    }

    fn case(channels: Channels, thickness: f64) -> MediumCase {
        MediumCase {
            channels,
            eta: 1.3,
            shape: Shape::Slab { thickness },
            diffusion_blocker: None,
            homogeneous: true,
            spectra: None,
            hg_l1: None,
        }
    }

    #[test]
    fn dense_high_albedo_object_gets_diffusion_within_its_measured_error() {
        // alpha' = 0.99, isotropic, 100 mean free paths thick, diffuse incidence: what
        // the models let out (with the walk's single scattering) against the walk,
        // measured here with 8000 walks (standard error ~0.6 %): standard dipole
        // +2.6 % (its R_d is ~13 % high at normal incidence, plots/README.md, and it
        // keeps 87 % of it at the exit), better dipole +8.1 %, directional +42 %. A
        // tolerance of 0.05 admits the standard dipole, 0.015 refuses every model.
        let o = AdvisorOptions::quick(0.05).unwrap();
        let a = advise_medium(&case(grey(0.01, 0.99, 0.0), 100.0), &o).unwrap();
        let best = a.transport_criterion.best().unwrap();
        assert_eq!(best.model, ModelKind::StandardDipole, "{best:?}");
        assert!(best.error > 0.015 && best.error < 0.04, "{best:?}");
        let better = a
            .transport_criterion
            .model(ModelKind::BetterDipole)
            .unwrap();
        assert!(better.error > 0.05 && better.error < 0.11, "{better:?}");
        assert_eq!(
            a.transport,
            Transport::Diffusion(ModelKind::StandardDipole),
            "{}",
            a.reason
        );
        assert!((a.estimated_error - best.error).abs() < 1e-12);
        let tight = AdvisorOptions::quick(0.015).unwrap();
        let b = advise_medium(&case(grey(0.01, 0.99, 0.0), 100.0), &tight).unwrap();
        assert_eq!(b.transport, Transport::Volumetric, "{}", b.reason);
        assert!(b.estimated_error <= 0.015);
    }

    #[test]
    fn thin_slab_is_volumetric() {
        // A slab of 0.5 mfp at alpha' = 0.99 transmits most light: plots/diffusion_error
        // has every model over 100 % off there (the semi-infinite models keep the light
        // the slab loses through its back).
        let o = AdvisorOptions::quick(0.5).unwrap();
        let thin = advise_medium(&case(grey(0.01, 0.99, 0.0), 0.5), &o).unwrap();
        assert_eq!(thin.transport, Transport::Volumetric, "{}", thin.reason);
        assert!(thin.transport_advice.cheap_error.unwrap() > 1.0);
    }

    /// The standard dipole more than 20 % off, the better one under 10 %, and the
    /// advice the better one.
    fn standard_dipole_out_better_dipole_in(a: &Advice) {
        let tc = &a.transport_criterion;
        let (sd, bd) = (
            tc.model(ModelKind::StandardDipole).unwrap().error,
            tc.model(ModelKind::BetterDipole).unwrap().error,
        );
        assert!(sd > 0.2, "standard dipole {sd}");
        assert!(bd < 0.1, "better dipole {bd}");
        assert_eq!(
            a.transport,
            Transport::Diffusion(ModelKind::BetterDipole),
            "{}",
            a.reason
        );
    }

    #[test]
    fn low_albedo_rules_out_the_standard_dipole_not_the_better_one() {
        // alpha' = 0.3, semi-infinite: plots/README.md has the standard dipole + single
        // scattering +96 % off in total reflectance and the better dipole +5 % (most of
        // the light is singly scattered, which the renderer adds exactly). Of the
        // object's light (the boundary's own reflection, 1 - T_avg = 6 % at eta 1.3,
        // is comparable to the 10 % the medium sends back) that is 26 % and under 10 %:
        // the standard dipole is out at a tolerance of 15 %, the better one in. The
        // advisor picks by measurement, not by an albedo threshold.
        let o = AdvisorOptions::quick(0.15).unwrap();
        let a = advise_medium(&case(grey(0.7, 0.3, 0.0), f64::INFINITY), &o).unwrap();
        standard_dipole_out_better_dipole_in(&a);
    }

    #[test]
    fn diffusion_error_falls_with_thickness_and_rises_with_albedo_in_a_thin_slab() {
        // The light lost through the back of a slab the semi-infinite models do not
        // know: more the thinner the slab and, at a fixed thickness, the longer the
        // diffusion length (higher albedo). Measured with 8000 walks: 1.28, 0.38, 0.11
        // at 1, 3, 10 mfp (alpha' = 0.99); 0.10, 0.38, 0.66 at alpha' = 0.9, 0.99, 0.999
        // (3 mfp); the steps are tens of standard errors.
        let o = AdvisorOptions::quick(0.05).unwrap();
        let error = |albedo: f64, thickness: f64| {
            let c = case(grey(1.0 - albedo, albedo, 0.0), thickness);
            let t = transport_criterion(&c, &o).unwrap();
            t.model(ModelKind::BetterDipole).unwrap().error
        };
        let by_thickness: Vec<f64> = [1.0, 3.0, 10.0].iter().map(|&t| error(0.99, t)).collect();
        assert!(
            by_thickness.windows(2).all(|w| w[1] < w[0]),
            "{by_thickness:?}"
        );
        let by_albedo: Vec<f64> = [0.9, 0.99, 0.999].iter().map(|&a| error(a, 3.0)).collect();
        assert!(by_albedo.windows(2).all(|w| w[1] > w[0]), "{by_albedo:?}");
    }

    fn sphere(channels: Channels, radius: f64) -> MediumCase {
        MediumCase {
            shape: Shape::Sphere { radius },
            ..case(channels, 1.0)
        }
    }

    #[test]
    fn a_large_sphere_is_advised_as_the_semi_infinite_medium() {
        // alpha' = 0.99, isotropic, a sphere of 1000 mean free paths: curvature is
        // O(diffusion length / R) = O(6e-3) here, so each dipole's error is that of the
        // semi-infinite slab. Measured with 8000 walks: standard dipole +1.7 % / +2.6 %
        // (sphere / slab), better dipole +7.2 % / +8.1 %; each walk's standard error
        // is ~0.6 %, so they must agree within 3 combined standard errors, 2.5 %. (The
        // directional dipole is not compared: on the sphere it is integrated under
        // diffuse light, in the slab taken at normal incidence.)
        let o = AdvisorOptions::quick(0.05).unwrap();
        let ch = grey(0.01, 0.99, 0.0);
        let a = transport_criterion(&sphere(ch, 1000.0), &o).unwrap();
        let b = transport_criterion(&case(ch, f64::INFINITY), &o).unwrap();
        for kind in [ModelKind::StandardDipole, ModelKind::BetterDipole] {
            let (x, y) = (a.model(kind).unwrap(), b.model(kind).unwrap());
            for c in 0..3 {
                let d = x.channel_errors[c] - y.channel_errors[c];
                assert!(d.abs() < 0.025, "{kind:?} channel {c}: {x:?} vs {y:?}");
            }
        }
        let light = a.light.unwrap()[0];
        assert!(light.transmittance < 1e-12, "{light:?}");
        assert!((a.thickness_mfp[0] - 2000.0).abs() < 1e-9);
    }

    #[test]
    fn a_thin_sphere_lets_out_what_a_slab_of_its_diameter_loses() {
        // 3 mean free paths across at alpha' = 0.99: a slab that thick transmits 36 %
        // through its back, so the semi-infinite models are too bright against its
        // top (better dipole +33 %, measured with 8000 walks); a sphere lets all of it
        // out, 89 % scattered and 8 % unscattered against the slab's 55 %, and the
        // models, whose profiles the sphere cuts at its diameter and which have no
        // unscattered light, are too dark (-38 %; the directional dipole, too bright
        // everywhere, +15 %). Either way volumetric at 10 %.
        let o = AdvisorOptions::quick(0.1).unwrap();
        let ch = grey(0.01, 0.99, 0.0);
        let slab = advise_medium(&case(ch, 3.0), &o).unwrap();
        let ball = advise_medium(&sphere(ch, 1.5), &o).unwrap();
        let (ls, lb) = (
            slab.transport_criterion.light.unwrap()[0],
            ball.transport_criterion.light.unwrap()[0],
        );
        assert!(lb.reflectance > ls.reflectance + 0.3, "{lb:?} vs {ls:?}");
        assert!(lb.transmittance > 0.05, "{lb:?}");
        let better = |a: &Advice| {
            a.transport_criterion
                .model(ModelKind::BetterDipole)
                .unwrap()
                .channel_errors[0]
        };
        assert!(better(&slab) > 0.25, "{}", better(&slab));
        assert!(better(&ball) < -0.3, "{}", better(&ball));
        assert_eq!(ball.transport, Transport::Volumetric, "{}", ball.reason);
        assert!(ball.reason.contains("the sphere itself"), "{}", ball.reason);
    }

    #[test]
    fn low_albedo_sphere_rules_out_the_standard_dipole_not_the_better_one() {
        // As in the semi-infinite slab above, on a sphere of 50 mean free paths at
        // alpha' = 0.3 (measured with 8000 walks, of the light leaving the medium:
        // standard dipole +76 %, better dipole +1.7 %; of the object's light, with the
        // boundary's reflection: 26 % and under 10 %).
        let o = AdvisorOptions::quick(0.15).unwrap();
        let a = advise_medium(&sphere(grey(0.7, 0.3, 0.0), 50.0), &o).unwrap();
        standard_dipole_out_better_dipole_in(&a);
    }

    #[test]
    fn blocked_or_heterogeneous_media_are_volumetric_at_any_tolerance() {
        let o = AdvisorOptions::quick(10.0).unwrap();
        let mut c = case(grey(0.001, 0.999, 0.0), 1000.0);
        c.diffusion_blocker = Some("not inside a dielectric".into());
        let a = advise_medium(&c, &o).unwrap();
        assert_eq!(a.transport, Transport::Volumetric);
        assert!(a.reason.contains("not inside a dielectric"), "{}", a.reason);
        c.diffusion_blocker = None;
        c.homogeneous = false;
        let a = advise_medium(&c, &o).unwrap();
        assert_eq!(a.transport, Transport::Volumetric);
        assert!(a.transport_criterion.light.is_none());
        assert!(a.reason.contains("heterogeneous"), "{}", a.reason);
    }

    #[test]
    fn phase_error_follows_the_single_scattering_share() {
        // Same L1: an optically thin slab (most scattered light scattered once) gets a
        // larger HG error than a dense thick one (hundreds of events per path).
        let o = AdvisorOptions::quick(0.05).unwrap();
        let mut thin = case(grey(0.0, 1.0, 0.8), 0.3);
        thin.eta = 1.0;
        thin.diffusion_blocker = Some("null boundary".into());
        thin.hg_l1 = Some([0.8; 3]);
        let mut dense = case(grey(0.001, 10.0, 0.8), 50.0);
        dense.hg_l1 = Some([0.8; 3]);
        let a = advise_medium(&thin, &o).unwrap();
        let b = advise_medium(&dense, &o).unwrap();
        let (ea, eb) = (
            a.phase_advice.cheap_error.unwrap(),
            b.phase_advice.cheap_error.unwrap(),
        );
        // Thin: 1 - exp(-0.3) = 26 % of the light scatters, most of it once: share
        // ~0.2, error ~0.08. Dense: the single share of the reflectance is a few %.
        assert!(ea > 0.05 && ea < 0.2, "{ea}");
        assert!(eb < 0.3 * ea, "{eb} vs {ea}");
        assert_eq!(a.phase, PhaseChoice::Tabulated, "{}", a.reason);
        assert_eq!(b.phase, PhaseChoice::Hg, "{}", b.reason);
    }

    #[test]
    fn flat_spectra_have_no_colour_error_and_steep_ones_do() {
        let o = AdvisorOptions::quick(0.05).unwrap();
        let w: Vec<f64> = (0..=80).map(|i| 380.0 + 5.0 * i as f64).collect();
        let mut c = case(grey(0.02, 1.0, 0.0), 3.0);
        c.spectra = Some(Spectra {
            wavelengths_nm: w.clone(),
            sigma_a: vec![0.02; w.len()],
            sigma_s: vec![1.0; w.len()],
            g: vec![0.0; w.len()],
        });
        let a = advise_medium(&c, &o).unwrap();
        assert!(a.color_criterion.unwrap().error < 1e-12);
        assert_eq!(a.color, ColorChoice::Rgb);
        // sigma_t from 0.1 to 10 per unit across the spectrum: exp(-sigma_t L) averaged
        // over a band is far from exp(-<sigma_t> L) (Jensen's inequality) at L = 3.
        let steep: Vec<f64> = w
            .iter()
            .map(|l| 10f64.powf(1.0 - (l - 380.0) / 200.0))
            .collect();
        let ch = Channels {
            sigma_a: [0.0; 3],
            sigma_s: crate::colorimetry::spectrum_to_rgb_bands(&w, &steep),
            g: [0.0; 3],
        };
        let mut s = case(ch, 3.0);
        s.spectra = Some(Spectra {
            wavelengths_nm: w.clone(),
            sigma_a: vec![0.0; w.len()],
            sigma_s: steep,
            g: vec![0.0; w.len()],
        });
        let b = advise_medium(&s, &o).unwrap();
        let cc = b.color_criterion.unwrap();
        assert!(cc.transmittance_errors.iter().any(|&e| e > 0.1), "{cc:?}");
        assert_eq!(b.color, ColorChoice::Spectral, "{}", b.reason);
        // The strata of a spectral render converge on the band average: far below the
        // RGB error with many passes, and the fewest passes that meet a tolerance do.
        let errors = cc.spectral_errors;
        assert!(errors[0].1 < cc.error, "{cc:?}");
        let (_, e_most) = errors[errors.len() - 1];
        assert!(e_most < 0.01 * cc.error, "{cc:?}");
        let (k, e) = cc.passes_for(1e-3);
        assert!(k > SPECTRAL_PASSES[0] && e <= 1e-3, "{cc:?}");
        assert!(
            errors.iter().take_while(|p| p.0 < k).all(|p| p.1 > 1e-3),
            "{cc:?}"
        );
        // The flat spectrum needs no second wavelength.
        let flat = a.color_criterion.unwrap();
        assert_eq!(flat.passes_for(1e-9).0, SPECTRAL_PASSES[0]);
    }

    #[test]
    fn bad_input_names_the_field() {
        for t in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let e = AdvisorOptions::new(t).unwrap_err().to_string();
            assert!(e.starts_with("tolerance is"), "{e}");
        }
        let o = AdvisorOptions::quick(0.05).unwrap();
        let e = advise_medium(&case(grey(0.1, 1.0, 0.0), 0.0), &o)
            .unwrap_err()
            .to_string();
        assert!(e.contains("thickness is 0"), "{e}");
        for r in [0.0, f64::INFINITY] {
            let e = advise_medium(&sphere(grey(0.1, 1.0, 0.0), r), &o)
                .unwrap_err()
                .to_string();
            assert!(e.contains(&format!("radius is {r}")), "{e}");
        }
        let e = advise_medium(&case(grey(0.1, 1.0, 1.0), 1.0), &o)
            .unwrap_err()
            .to_string();
        assert!(e.contains("g is 1"), "{e}");
    }

    #[test]
    fn rough_conductor_compensation_when_the_loss_exceeds_the_tolerance() {
        // GGX at alpha = 1 loses ~ 40 % of a white furnace's energy (Kulla & Conty 2017,
        // fig. 2), at alpha = 0.05 well under 1 %.
        let rough = Ndf::Ggx(crate::microfacet::Ggx::isotropic(1.0).unwrap());
        let a = advise_rough_conductor(&rough, false, 0.05).unwrap();
        assert!(a.compensate, "{}", a.reason);
        let smooth = Ndf::Ggx(crate::microfacet::Ggx::isotropic(0.05).unwrap());
        let b = advise_rough_conductor(&smooth, false, 0.05).unwrap();
        assert!(!b.compensate && b.estimated_error < 0.01, "{}", b.reason);
    }
}
