//! # microscatter-render
//!
//! The path tracer that renders the toolkit's tables: scenes, geometry, lights,
//! materials and integrators. The `microscatter` program (`src/main.rs`) is its
//! command line.
//!
//! ## Conventions
//! - World space is right-handed; lengths are in scene units (a medium table's
//!   coefficients per mm are scaled by the scene's `scene_unit_mm`).
//! - Directions are unit `DVec3`s; a ray is `origin + t * direction`, `t > 0`.

pub mod camera;
pub mod film;
pub mod geometry;
pub mod integrators;
pub mod lights;
pub mod materials;
pub mod media;
pub mod render;
pub mod scene;
pub mod spectrum;

pub use spectrum::Spectrum;
