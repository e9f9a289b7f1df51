//! Diffusion BSSRDF models of dense, highly scattering media: the standard dipole
//! (Jensen et al. 2001), the better dipole (d'Eon 2012) and the directional dipole
//! (Frisvad et al. 2014), their radius samplers, the Fresnel moments behind their
//! boundary conditions, and a brute-force random walk to test them against.
//!
//! # Units, frames and conventions
//!
//! - **Coefficients** `sigma_a`, `sigma_s` (and `sigma_s' = sigma_s (1 - g)`) are per unit
//!   length; radii and positions are in the same unit. One model instance is one
//!   wavelength band (one RGB channel): build three for RGB
//!   ([`DiffusionModel::rgb`]).
//! - **`eta = n_inside / n_outside`** (1.3 for a water-like medium in air).
//! - **Profiles** `R(r)` ([`RadialProfile::profile`]) are radiant exitances per unit area
//!   (`1/length^2`) leaving a flat semi-infinite medium at distance `r` from where
//!   **unit power entered** (the Fresnel reflection at the entry is not part of them:
//!   multiply by the transmittance `T(w_i)` for power incident from outside). Their
//!   integral over the plane is the total diffuse reflectance
//!   ([`RadialProfile::total_reflectance`]): `<= 1` at every albedo for the standard and
//!   better dipoles, not for the directional dipole (below).
//! - **Directions**: `w_i`, `w_o` are unit vectors *outside* the medium pointing **away
//!   from the surface** (towards the light and the viewer; the library's BSDF
//!   convention), normals `n_i`, `n_o` point **out of** the medium. The directional
//!   dipole refracts `w_i` into the propagation direction `w_12` (pointing into the
//!   medium); [`DirectionalDipole::sd_refracted`] takes `w_12` itself.
//! - **BSSRDFs** (`bssrdf(xi, ni, wi, xo, no, wo)`) are per unit area and steradian,
//!   with the Fresnel transmittances of entry and exit included, so an outgoing radiance
//!   is `L_o = int_A int S L_i cos(theta_i) dw_i dA_i`.
//!
//! # Which type
//!
//! | type | model | profile | total reflectance |
//! |---|---|---|---|
//! | [`StandardDipole`] | Jensen et al. 2001, as published (Egan-Hilgeman `A`) | closed form | closed form (the paper's) |
//! | [`BetterDipole`] | d'Eon 2012 (Grosjean `D`, moment `A`, fluence + flux exitance) | closed form | closed form, checked by quadrature |
//! | [`DirectionalDipole`] | Frisvad et al. 2014, `S_d(x_i, w_i; x_o)` | normal incidence (for sampling) | quadrature of that profile |
//! | [`SingleScattering`] | Jensen et al. 2001's `S^(1)`, Hanrahan & Krueger 1993's flat first-order BRDF | normal incidence, 1D quadrature | quadrature |
//! | [`DiffusionModel`] | the closed set, one `match` | | |
//! | [`RadiusSampler`] | radii with density `2 pi r R(r)`, exact pdf | | |
//! | [`fresnel_moments`] | `C1`, `C2` by quadrature, the published fits, `A` | | |
//! | [`reference::random_walk`] | brute-force Monte Carlo in a semi-infinite medium or a slab of finite thickness | binned | with standard errors, and transmittance |
//! | [`study`] | every model against the walk over albedo and slab thickness (`plots/diffusion_error.png`) | | |
//!
//! For an integrator, per channel: draw a radius from a [`RadiusSampler`] of the
//! channel's model ([`RadiusSampler::sample_disk`] gives the offset in the tangent
//! plane and its density per unit area, [`RadiusSampler::pdf_area`] the density of any
//! other point, for combining probe axes and channels), then weight by
//! [`DiffusionModel::bssrdf`] at the found entry point. The dipoles' point sources
//! stand for light scattered more than once (explicitly so in the better dipole, whose
//! multiple scattering carries `alpha'^2`); the directional dipole is meant by its
//! authors to include single scattering. Single scattering itself, the `S^(1)` term
//! of Jensen et al. 2001, is [`SingleScattering`] ([`single_scattering`]): the exact
//! first-order BRDF of the flat semi-infinite medium behind its Fresnel boundary, its
//! albedo and its radial profile at normal incidence, which the renderer adds to every
//! model (`renderer/src/integrators/subsurface.rs`).
//!
//! # Accuracy against the random walk
//!
//! Measured by `tests/diffusion.rs` (isotropic scattering, `eta = 1.3`, `sigma_t' = 1`
//! so radii are in reduced mean free paths, 5e5 / 5e5 / 1e6 walks of seed 2024, bin
//! standard errors 0.3-1.9 %, 8 % in the last bin at 0.5). The walk's columns are its
//! exitance per unit area per unit power entering, multiply scattered and all orders;
//! each model's column is the relative error (%) of its mean over the bin against the
//! walk's multiply scattered exitance (the part the dipoles model) and against
//! everything (what a renderer shows when no single-scattering term is added). The
//! directional dipole is evaluated at normal incidence on a flat surface. The tests
//! assert these with margins. (The walk itself is tested against Chandrasekhar's exact
//! plane albedo and the exact single-scattering profile for `eta = 1`.)
//!
//! | `alpha'` | r (mfp) | walk: multiple | walk: all | standard | better | directional |
//! |---|---|---|---|---|---|---|
//! | 0.99 | 0-0.1 | 1.708e-1 | 9.857e-1 | -53.0 / -91.8 | -70.0 / -94.8 | +204 / -47.2 |
//! | 0.99 | 0.1-0.25 | 9.126e-2 | 2.165e-1 | -15.7 / -64.5 | -45.7 / -77.1 | +194 / +23.9 |
//! | 0.99 | 0.25-0.5 | 5.335e-2 | 8.093e-2 | +23.4 / -18.6 | -17.3 / -45.5 | +135 / +54.8 |
//! | 0.99 | 0.5-1 | 2.848e-2 | 3.268e-2 | +46.1 / +27.3 | +10.1 / -4.0 | +83.8 / +60.2 |
//! | 0.99 | 1-2 | 1.240e-2 | 1.272e-2 | +27.2 / +24.0 | +21.9 / +18.8 | +51.5 / +47.7 |
//! | 0.99 | 2-4 | 4.058e-3 | 4.063e-3 | +1.0 / +0.9 | +18.7 / +18.5 | +34.8 / +34.6 |
//! | 0.99 | 4-8 | 8.519e-4 | 8.519e-4 | -2.9 / -2.9 | +10.6 / +10.6 | +23.0 / +23.0 |
//! | 0.99 | 8-16 | 9.149e-5 | 9.149e-5 | -0.1 / -0.1 | +3.2 / +3.2 | +12.8 / +12.8 |
//! | 0.99 | total R_d | 0.5818 | 0.6574 | +10.8 / -2.0 | +10.3 / -2.3 | +49.8 / +32.5 |
//! | 0.9 | 0-0.1 | 1.286e-1 | 8.714e-1 | -49.7 / -92.6 | -73.2 / -96.0 | +291 / -42.2 |
//! | 0.9 | 0.1-0.25 | 6.768e-2 | 1.803e-1 | -8.9 / -65.8 | -51.0 / -81.6 | +274 / +40.6 |
//! | 0.9 | 0.25-0.5 | 3.746e-2 | 6.211e-2 | +39.0 / -16.2 | -22.5 / -53.3 | +201 / +81.6 |
//! | 0.9 | 0.5-1 | 1.773e-2 | 2.155e-2 | +76.8 / +45.5 | +9.9 / -9.6 | +141 / +98.6 |
//! | 0.9 | 1-2 | 6.422e-3 | 6.704e-3 | +57.2 / +50.6 | +25.0 / +19.7 | +96.3 / +88.0 |
//! | 0.9 | 2-4 | 1.495e-3 | 1.501e-3 | +12.3 / +11.9 | +21.3 / +20.8 | +66.2 / +65.5 |
//! | 0.9 | 4-8 | 1.595e-4 | 1.595e-4 | -9.2 / -9.2 | +12.4 / +12.4 | +42.2 / +42.2 |
//! | 0.9 | 8-16 | 4.312e-6 | 4.312e-6 | -19.0 / -19.0 | +3.7 / +3.7 | +16.0 / +16.0 |
//! | 0.9 | total R_d | 0.2226 | 0.2909 | +34.4 / +2.8 | +9.3 / -16.4 | +113 / +63.1 |
//! | 0.5 | 0-0.1 | 3.265e-2 | 4.416e-1 | -20.9 / -94.2 | -78.2 / -98.4 | +1304 / +3.8 |
//! | 0.5 | 0.1-0.25 | 1.602e-2 | 7.835e-2 | +52.4 / -68.8 | -57.7 / -91.3 | +1255 / +177 |
//! | 0.5 | 0.25-0.5 | 7.647e-3 | 2.148e-2 | +162 / -6.7 | -24.9 / -73.3 | +1014 / +297 |
//! | 0.5 | 0.5-1 | 2.891e-3 | 5.020e-3 | +277 / +117 | +20.1 / -30.8 | +782 / +408 |
//! | 0.5 | 1-2 | 7.154e-4 | 8.692e-4 | +262 / +198 | +50.8 / +24.1 | +582 / +461 |
//! | 0.5 | 2-4 | 8.895e-5 | 9.196e-5 | +117 / +110 | +51.5 / +46.6 | +379 / +363 |
//! | 0.5 | 4-8 | 3.605e-6 | 3.613e-6 | -7.0 / -7.2 | +33.0 / +32.7 | +159 / +159 |
//! | 0.5 | 8-16 | 1.873e-8 | 1.873e-8 | -71.4 / -71.4 | +7.4 / +7.4 | -12.8 / -12.8 |
//! | 0.5 | total R_d | 0.0256 | 0.0635 | +191 / +17.0 | +12.7 / -54.5 | +773 / +253 |
//!
//! Diffusion is an asymptotic theory of many scattering events: it is good at high
//! albedo and at several mean free paths from the source, and degrades as `alpha'`
//! falls, where most light leaves after few events near the entry point. Every model
//! misses the peak of low-order scattering within 0.25 mfp. The better dipole is the
//! most uniform (within 22 % of the multiply scattered light beyond 0.5 mfp at 0.99,
//! 25 % at 0.9, 52 % at 0.5, and its total within 13 % at every albedo); the standard
//! dipole is the more accurate far from the source at high albedo (within 3 % beyond
//! 2 mfp at 0.99) but up to 46 % high at 0.5-2 mfp and far too bright at low albedo;
//! the directional dipole, as published, is too bright everywhere at normal incidence
//! (its total even exceeds 1 as `alpha' -> 1`; see [`directional_dipole`]).

pub mod better_dipole;
pub mod coefficients;
pub mod directional_dipole;
pub mod error;
pub mod fresnel_moments;
pub mod profile;
pub mod reference;
pub mod single_scattering;
pub mod sphere_exitance;
pub mod sphere_walk;
pub mod standard_dipole;
pub mod study;

use glam::DVec3;

pub use better_dipole::BetterDipole;
pub use coefficients::DiffusionCoefficients;
pub use directional_dipole::DirectionalDipole;
pub use error::DiffusionError;
pub use fresnel_moments::{Boundary, BoundaryCoefficients};
pub use profile::{
    annulus_mean, integrate_profile, DiskSample, RadialProfile, RadiusSample, RadiusSampler,
};
pub use reference::{random_walk, Incidence, RandomWalkConfig, RandomWalkResult};
pub use single_scattering::SingleScattering;
pub use sphere_exitance::{sphere_exitance, SphereExitance};
pub use sphere_walk::{sphere_walk, SphereWalkConfig, SphereWalkResult};
pub use standard_dipole::StandardDipole;

use crate::fresnel;

/// The Fresnel transmittance `1 - F_r` of light arriving from outside at cosine
/// `cos_theta` (measured outside, from the outward normal) into a medium of relative
/// index `eta = n_inside / n_outside`; 0 for `cos_theta <= 0` (below the surface).
/// By reciprocity it is also the transmittance of light leaving towards that
/// direction.
pub fn transmittance_outside(cos_theta: f64, eta: f64) -> f64 {
    if cos_theta > 0.0 {
        1.0 - fresnel::dielectric(cos_theta, eta).r
    } else {
        0.0
    }
}

/// Which diffusion model: the names of the integrator's `--integrator` choices.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelKind {
    /// [`StandardDipole`] as published.
    StandardDipole,
    /// [`BetterDipole`].
    BetterDipole,
    /// [`DirectionalDipole`].
    DirectionalDipole,
}

impl ModelKind {
    /// Every kind, in the order of the table in the module docs.
    pub const ALL: [ModelKind; 3] = [
        ModelKind::StandardDipole,
        ModelKind::BetterDipole,
        ModelKind::DirectionalDipole,
    ];

    /// A short name ("standard dipole").
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::StandardDipole => "standard dipole",
            ModelKind::BetterDipole => "better dipole",
            ModelKind::DirectionalDipole => "directional dipole",
        }
    }

    /// The model of one band from `sigma_a`, `sigma_s` (not reduced), the
    /// Henyey-Greenstein `g` and `eta = n_inside / n_outside`.
    pub fn build(
        self,
        sigma_a: f64,
        sigma_s: f64,
        g: f64,
        eta: f64,
    ) -> Result<DiffusionModel, DiffusionError> {
        let c = DiffusionCoefficients::from_phase(sigma_a, sigma_s, g, eta)?;
        Ok(DiffusionModel::from_coefficients(
            self,
            c,
            sigma_a + sigma_s,
        ))
    }
}

/// The closed set of diffusion models, dispatched by one `match`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DiffusionModel {
    Standard(StandardDipole),
    Better(BetterDipole),
    Directional(DirectionalDipole),
}

impl DiffusionModel {
    /// The model `kind` of validated coefficients; `sigma_t` is the unreduced
    /// extinction `sigma_a + sigma_s` (used by the directional dipole only).
    pub fn from_coefficients(kind: ModelKind, c: DiffusionCoefficients, sigma_t: f64) -> Self {
        match kind {
            ModelKind::StandardDipole => DiffusionModel::Standard(
                StandardDipole::from_coefficients(c, Boundary::JensenEganHilgeman),
            ),
            ModelKind::BetterDipole => DiffusionModel::Better(BetterDipole::from_coefficients(c)),
            ModelKind::DirectionalDipole => {
                DiffusionModel::Directional(DirectionalDipole::from_coefficients(c, sigma_t))
            }
        }
    }

    /// One model per RGB channel from the channels' `sigma_a`, `sigma_s`, `g` and one
    /// `eta`; errors name the channel.
    pub fn rgb(
        kind: ModelKind,
        sigma_a: [f64; 3],
        sigma_s: [f64; 3],
        g: [f64; 3],
        eta: f64,
    ) -> Result<[DiffusionModel; 3], DiffusionError> {
        let c = DiffusionCoefficients::rgb(sigma_a, sigma_s, g, eta)?;
        Ok(std::array::from_fn(|k| {
            DiffusionModel::from_coefficients(kind, c[k], sigma_a[k] + sigma_s[k])
        }))
    }

    /// Which model this is.
    pub fn kind(&self) -> ModelKind {
        match self {
            DiffusionModel::Standard(_) => ModelKind::StandardDipole,
            DiffusionModel::Better(_) => ModelKind::BetterDipole,
            DiffusionModel::Directional(_) => ModelKind::DirectionalDipole,
        }
    }

    /// The coefficients.
    pub fn coefficients(&self) -> &DiffusionCoefficients {
        match self {
            DiffusionModel::Standard(m) => m.coefficients(),
            DiffusionModel::Better(m) => m.coefficients(),
            DiffusionModel::Directional(m) => m.coefficients(),
        }
    }

    /// The power the BSSRDF lets out per unit power entering, at normal incidence:
    /// `int int S(x_i, w_i; x_o, w_o) cos theta_o dw_o dA_o / T(w_i)` on a flat
    /// surface. The better and directional dipoles normalise their exit so this is
    /// [`RadialProfile::total_reflectance`]; the standard dipole as published lets out
    /// only `1 - 2 C1(1/eta)` of its `R_d` ([`StandardDipole::exit_transmission`], 0.87
    /// at `eta = 1.3`), which is what a render of it shows.
    pub fn rendered_reflectance(&self) -> f64 {
        self.total_reflectance() * self.exit_fraction()
    }

    /// The fraction of the profile the BSSRDF lets out at the exit: `1 - 2 C1(1/eta)`
    /// for the standard dipole as published, 1 for the others (their exit is
    /// normalised).
    pub fn exit_fraction(&self) -> f64 {
        match self {
            DiffusionModel::Standard(m) => m.exit_transmission(),
            DiffusionModel::Better(_) | DiffusionModel::Directional(_) => 1.0,
        }
    }

    /// The BSSRDF `S(x_i, w_i; x_o, w_o)` with both Fresnel transmittances, per unit
    /// area and steradian (conventions in the [module docs](self)).
    pub fn bssrdf(&self, xi: DVec3, ni: DVec3, wi: DVec3, xo: DVec3, no: DVec3, wo: DVec3) -> f64 {
        match self {
            DiffusionModel::Standard(m) => m.bssrdf(xi, ni, wi, xo, no, wo),
            DiffusionModel::Better(m) => m.bssrdf(xi, ni, wi, xo, no, wo),
            DiffusionModel::Directional(m) => m.bssrdf(xi, ni, wi, xo, no, wo),
        }
    }
}

impl RadialProfile for DiffusionModel {
    fn profile(&self, r: f64) -> f64 {
        match self {
            DiffusionModel::Standard(m) => m.profile(r),
            DiffusionModel::Better(m) => m.profile(r),
            DiffusionModel::Directional(m) => m.profile(r),
        }
    }

    fn total_reflectance(&self) -> f64 {
        match self {
            DiffusionModel::Standard(m) => m.total_reflectance(),
            DiffusionModel::Better(m) => m.total_reflectance(),
            DiffusionModel::Directional(m) => m.total_reflectance(),
        }
    }

    fn mean_free_path(&self) -> f64 {
        self.coefficients().mean_free_path()
    }

    fn name(&self) -> &'static str {
        self.kind().name()
    }
}
