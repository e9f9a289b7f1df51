//! Sampling support shared by every sampler in the crate.
//!
//! - [`rng`]: PCG32, the deterministic random number generator of tests and renderer.
//! - [`sobol`]: the [`Uniform`] trait both samplers implement, and Owen-scrambled
//!   Sobol' points ([`OwenSobol`]), the renderer's low-discrepancy sampler.
//! - [`frame`]: orthonormal frames (Duff et al. 2017) and spherical coordinates of
//!   directions about a frame's axis.
//! - [`chi_square`]: the chi-square goodness-of-fit harness every sampler's test uses
//!   (phase functions on the sphere; BSDFs on the hemisphere).
//! - [`gamma`]: the regularised incomplete gamma functions behind its p-values.

pub mod chi_square;
pub mod frame;
pub mod gamma;
pub mod rng;
pub mod sobol;

pub use chi_square::{ChiSquareResult, ChiSquareTest, Domain, ThetaBinning};
pub use frame::{spherical_coords, spherical_direction, Frame, SphericalCoords};
pub use rng::Pcg32;
pub use sobol::{OwenSobol, Uniform};
