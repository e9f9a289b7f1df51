//! `merl`: a tabulated isotropic RGB BRDF in the layout of the MERL database (Matusik,
//! Pfister, Brand & McMillan 2003), the library's [`MerlBrdf`]: `f` per channel is the
//! value of the cell holding `(wi, wo)` in Rusinkiewicz's half/difference angles
//! (nearest cell, as the database's reference reader; cells without data count as 0).
//! One-sided, as Mitsuba's measured BRDFs.
//!
//! | parameter | domain | default |
//! |---|---|---|
//! | `path` | a `.binary` file (relative to the scene file), e.g. from `microscatter brdf table` | required |
//!
//! **Sampling** follows the table: a piecewise-constant density of the half vector,
//! tabulated per incident elevation from the table's own luminance times the cosine,
//! mixed with 10 % cosine-weighted samples ([`MerlSampler`]; built once per table when
//! it is read, about 0.5 million lookups).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::DVec3;
use microscatter::bsdf::merl::MerlError;
use microscatter::bsdf::{Lobe, MerlBrdf};

use super::merl_sampler::MerlSampler;
use super::MaterialSample;
use crate::scene::SceneError;
use crate::spectrum::Spectrum;

/// A MERL-layout table, shared (it is 34 MB) by every copy of the material, with its
/// sampling tables.
#[derive(Clone)]
pub struct Merl {
    table: Arc<MerlBrdf>,
    sampler: Arc<MerlSampler>,
    /// The file it was read from (empty for a table built in memory).
    path: PathBuf,
}

/// Names the file only (the table has 4.4 million values).
impl std::fmt::Debug for Merl {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Merl")
            .field("path", &self.path)
            .finish_non_exhaustive()
    }
}

impl Merl {
    /// Read a `.binary` file; errors name the file.
    pub fn read(path: &Path) -> Result<Merl, SceneError> {
        let table = MerlBrdf::read(path).map_err(|e| {
            let message = match e {
                MerlError::Io { message, .. } => {
                    format!("path: cannot read the MERL table: {message}")
                }
                MerlError::Format { .. } => format!("path: {e}"),
            };
            SceneError::new(message).in_file(path)
        })?;
        Ok(Merl {
            sampler: Arc::new(MerlSampler::new(&table)),
            table: Arc::new(table),
            path: path.to_path_buf(),
        })
    }

    /// A table already in memory.
    pub fn new(table: Arc<MerlBrdf>) -> Merl {
        Merl {
            sampler: Arc::new(MerlSampler::new(&table)),
            table,
            path: PathBuf::new(),
        }
    }

    /// The table.
    pub fn table(&self) -> &MerlBrdf {
        &self.table
    }

    /// The file the table came from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The cell's RGB value in front, 0 otherwise.
    pub fn eval(&self, wo: DVec3, wi: DVec3) -> Spectrum {
        if !(wo.z > 0.0 && wi.z > 0.0) {
            return Spectrum::ZERO;
        }
        Spectrum(self.table.lookup(wi, wo).map(|v| v.max(0.0)))
    }

    /// A `wi` from the tabulated density (`None` for `wo` behind the surface, or a half
    /// vector that reflects below the horizon).
    pub fn sample(&self, wo: DVec3, u_lobe: f64, u: [f64; 2]) -> Option<MaterialSample> {
        let wi = self.sampler.sample(wo, u_lobe, u)?;
        let pdf = self.sampler.pdf(wo, wi);
        (pdf > 0.0).then(|| MaterialSample {
            f: self.eval(wo, wi),
            wi,
            pdf,
            lobe: Lobe::GlossyReflection,
            eta: 1.0,
        })
    }

    /// The density of [`Merl::sample`] (0 unless both directions are in front).
    pub fn pdf(&self, wo: DVec3, wi: DVec3) -> f64 {
        self.sampler.pdf(wo, wi)
    }
}
