//! Participating media: what the volumetric integrators sample distances and
//! transmittance in.
//!
//! | module | what |
//! |--------|------|
//! | [`homogeneous`] | constant chromatic coefficients, spectral-MIS free flights, exact transmittance |
//! | [`grid`] | a density grid, null-scattering free flights, ratio-tracking transmittance |
//! | [`phase`] | phase functions with one lobe per channel (isotropic, HG, tabulated Mie) |
//!
//! A [`Medium`] is built from a scene's [`MediumDescription`]: Mitsuba-style
//! `homogeneous` coefficients, a `grid`, or a `table` written by `microscatter medium`
//! (its RGB band coefficients per mm, scaled to scene units by `scene_unit_mm`, with the
//! band-averaged Mie phase function or HG with the table's `g`).
//!
//! # Units and conventions
//! Coefficients are per scene unit. Directions are propagation directions (the phase
//! function's `cos theta` is `incident . scattered`). Which medium a point is in is
//! decided by the surfaces the path crosses ([`crate::scene::Scene::medium_after`]): a
//! surface with an `interior` or `exterior` medium is a boundary, interior on the side
//! opposite the geometric normal, as Mitsuba's `interior`/`exterior`.

pub mod grid;
pub mod homogeneous;
pub mod phase;

use std::path::Path;

use glam::DVec3;
use microscatter::medium::MediumTable;
use microscatter::sampling::Uniform;

pub use grid::GridMedium;
pub use homogeneous::Homogeneous;
pub use phase::{MediumPhase, PhaseScatter};

use crate::geometry::Ray;
use crate::scene::{
    ColorValue, MediumDescription, PhaseDescription, SceneError, TablePhase, VolumeData,
};
use crate::spectrum::Spectrum;

/// The outcome of sampling a free flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MediumEvent {
    /// `Some(t)`: the light scattered at ray parameter `t`. `None`: it reached the end
    /// of the segment (the next surface, or infinity).
    pub scatter: Option<f64>,
    /// What the path throughput is multiplied by (transmittance and, at a scattering
    /// event, `sigma_s`, over the sampling density).
    pub weight: Spectrum,
}

/// How a medium varies in space.
#[derive(Debug, Clone, PartialEq)]
pub enum MediumKind {
    /// Constant coefficients.
    Homogeneous(Homogeneous),
    /// A density grid.
    Grid(GridMedium),
}

/// A participating medium: coefficients and a phase function.
#[derive(Debug, Clone, PartialEq)]
pub struct Medium {
    /// The coefficients.
    pub kind: MediumKind,
    /// The phase function (the same everywhere in the medium).
    pub phase: MediumPhase,
}

impl Medium {
    /// Sample a free flight along `ray` (unit direction) up to `t_max` (the next
    /// surface; infinite if there is none) for a path of throughput `beta`.
    #[inline]
    pub fn sample(
        &self,
        ray: &Ray,
        t_max: f64,
        beta: Spectrum,
        rng: &mut impl Uniform,
    ) -> MediumEvent {
        match &self.kind {
            MediumKind::Homogeneous(m) => m.sample(t_max, beta, rng),
            MediumKind::Grid(m) => m.sample(ray, t_max, beta, rng),
        }
    }

    /// The transmittance along `ray` up to `t_max` (exact for homogeneous media, an
    /// unbiased estimate for grids).
    #[inline]
    pub fn transmittance(&self, ray: &Ray, t_max: f64, rng: &mut impl Uniform) -> Spectrum {
        match &self.kind {
            MediumKind::Homogeneous(m) => m.transmittance(t_max),
            MediumKind::Grid(m) => m.transmittance(ray, t_max, rng),
        }
    }

    /// The scattering and extinction coefficients at `p`.
    #[inline]
    pub fn coefficients_at(&self, p: DVec3) -> (Spectrum, Spectrum) {
        match &self.kind {
            MediumKind::Homogeneous(m) => (m.sigma_s(), m.sigma_t()),
            MediumKind::Grid(m) => {
                let d = m.density(p);
                (m.sigma_s() * d, m.sigma_t() * d)
            }
        }
    }

    /// A bound on `max_c sigma_t,c` everywhere in the medium.
    pub fn majorant(&self) -> f64 {
        match &self.kind {
            MediumKind::Homogeneous(m) => m.sigma_t().max_value(),
            MediumKind::Grid(m) => m.majorant(),
        }
    }

    /// The part `[t0, t1]` of `ray` up to `t_max` where the medium may be non-zero
    /// (all of it for homogeneous media, the grid's box for grids).
    pub fn extent(&self, ray: &Ray, t_max: f64) -> Option<(f64, f64)> {
        match &self.kind {
            MediumKind::Homogeneous(_) => Some((0.0, t_max)),
            MediumKind::Grid(m) => m.clip(ray, t_max),
        }
    }

    /// Build the medium `name` from its description; relative paths resolve against
    /// `base_dir`.
    pub fn from_description(
        name: &str,
        desc: &MediumDescription,
        base_dir: &Path,
    ) -> Result<Medium, SceneError> {
        Medium::from_description_at(name, desc, base_dir, None)
    }

    /// [`Medium::from_description`], with a `table` medium's coefficients and phase
    /// function taken at one wavelength per channel (`wavelengths_nm[c]` for channel
    /// `c`) instead of band-averaged: one pass of a spectral render
    /// ([`crate::render::render_spectral_media`]). Media given in RGB are the same at
    /// every wavelength of their channel.
    pub fn from_description_at(
        name: &str,
        desc: &MediumDescription,
        base_dir: &Path,
        wavelengths_nm: Option<[f64; 3]>,
    ) -> Result<Medium, SceneError> {
        let field = |f: &str| format!("media.{name}: {f}");
        match desc {
            MediumDescription::Homogeneous {
                sigma_t,
                albedo,
                scale,
                phase,
            } => {
                let (sigma_t, albedo) = coefficients(&field, sigma_t, albedo, *scale)?;
                let sigma_s = sigma_t * albedo;
                Ok(Medium {
                    kind: MediumKind::Homogeneous(Homogeneous::new(sigma_s, sigma_t - sigma_s)),
                    phase: phase_of(&field, phase)?,
                })
            }
            MediumDescription::Table {
                path,
                scene_unit_mm,
                scale,
                phase,
            } => {
                if !(scene_unit_mm.is_finite() && *scene_unit_mm > 0.0) {
                    return Err(SceneError::new(format!(
                        "{}: {scene_unit_mm} (the length of one scene unit in mm must be positive)",
                        field("scene_unit_mm")
                    )));
                }
                check_scale(&field, *scale)?;
                let file = base_dir.join(path);
                let text = std::fs::read_to_string(&file).map_err(|e| {
                    SceneError::new(format!("{}: cannot read {path:?}: {e}", field("path")))
                        .in_file(&file)
                })?;
                let table = MediumTable::from_json(&text).map_err(|e| {
                    SceneError::new(format!("{}: {e}", field("path"))).in_file(&file)
                })?;
                if !table.rgb.complete {
                    return Err(SceneError::new(format!(
                        "{}: the table {path:?} does not cover the visible range, so it has no \
                         RGB coefficients (regenerate it with wavelengths over 380-780 nm)",
                        field("path")
                    ))
                    .in_file(&file));
                }
                let k = scene_unit_mm * scale;
                let (sigma_s, sigma_a, g) = match wavelengths_nm {
                    None => (
                        table.rgb.sigma_s_per_mm,
                        table.rgb.sigma_a_per_mm,
                        table.rgb.g,
                    ),
                    Some(l) => table.channels_at(l),
                };
                let sigma_s = Spectrum(sigma_s) * k;
                let sigma_a = Spectrum(sigma_a) * k;
                let phase = match phase {
                    TablePhase::Hg => MediumPhase::hg(g)
                        .map_err(|e| SceneError::new(format!("{}: {e}", field("phase"))))?,
                    TablePhase::Tabulated if !table.phase_grid_resolved() => {
                        return Err(SceneError::new(format!(
                            "{}: the table {path:?} does not resolve its phase function's \
                             forward peak (it integrates to within {:.3} of 1 on its angle \
                             grid): regenerate it with finer phase_angles_deg near 0 degrees, \
                             or use \"phase\": \"hg\" (its g is exact)",
                            field("phase"),
                            table.integration.max_phase_grid_error
                        ))
                        .in_file(&file));
                    }
                    TablePhase::Tabulated => {
                        let lobes = match wavelengths_nm {
                            None => table.rgb_phase_functions(),
                            Some(l) => table.phase_functions_at(l),
                        };
                        MediumPhase::tabulated(lobes.map_err(|e| {
                            SceneError::new(format!("{}: {e}", field("path"))).in_file(&file)
                        })?)
                    }
                };
                Ok(Medium {
                    kind: MediumKind::Homogeneous(Homogeneous::new(sigma_s, sigma_a)),
                    phase,
                })
            }
            MediumDescription::Grid {
                min,
                max,
                density,
                sigma_t,
                albedo,
                scale,
                phase,
            } => {
                let (sigma_t, albedo) = coefficients(&field, sigma_t, albedo, *scale)?;
                let (resolution, values) = match density {
                    VolumeData::Inline { resolution, values } => (*resolution, values.clone()),
                    VolumeData::File { path } => {
                        let file = base_dir.join(path);
                        let bytes = std::fs::read(&file).map_err(|e| {
                            SceneError::new(format!(
                                "{}: cannot read {path:?}: {e}",
                                field("density.path")
                            ))
                            .in_file(&file)
                        })?;
                        read_vol(&bytes).map_err(|e| {
                            SceneError::new(format!("{}: {e}", field("density.path")))
                                .in_file(&file)
                        })?
                    }
                };
                let grid = GridMedium::new(
                    DVec3::from(*min),
                    DVec3::from(*max),
                    resolution,
                    values,
                    sigma_t,
                    albedo,
                )
                .map_err(|e| SceneError::new(field(&e)))?;
                Ok(Medium {
                    kind: MediumKind::Grid(grid),
                    phase: phase_of(&field, phase)?,
                })
            }
        }
    }
}

fn check_scale(field: &dyn Fn(&str) -> String, scale: f64) -> Result<(), SceneError> {
    if scale.is_finite() && scale >= 0.0 {
        Ok(())
    } else {
        Err(SceneError::new(format!(
            "{}: {scale} (must be finite and >= 0)",
            field("scale")
        )))
    }
}

/// `sigma_t * scale` and the albedo, checked.
fn coefficients(
    field: &dyn Fn(&str) -> String,
    sigma_t: &ColorValue,
    albedo: &ColorValue,
    scale: f64,
) -> Result<(Spectrum, Spectrum), SceneError> {
    check_scale(field, scale)?;
    let st = sigma_t.rgb();
    if let Some(v) = st.iter().find(|v| !(v.is_finite() && **v >= 0.0)) {
        return Err(SceneError::new(format!(
            "{}: {v} in {st:?} (extinction must be finite and >= 0)",
            field("sigma_t")
        )));
    }
    let a = albedo.rgb();
    if let Some(v) = a
        .iter()
        .find(|v| !(v.is_finite() && (0.0..=1.0).contains(*v)))
    {
        return Err(SceneError::new(format!(
            "{}: {v} in {a:?} (the albedo must be in [0, 1])",
            field("albedo")
        )));
    }
    Ok((Spectrum(st) * scale, Spectrum(a)))
}

fn phase_of(
    field: &dyn Fn(&str) -> String,
    phase: &PhaseDescription,
) -> Result<MediumPhase, SceneError> {
    match phase {
        PhaseDescription::Isotropic => Ok(MediumPhase::ISOTROPIC),
        PhaseDescription::Hg { g } => MediumPhase::hg([*g; 3])
            .map_err(|e| SceneError::new(format!("{}: {e}", field("phase.g")))),
    }
}

/// Read a Mitsuba `.vol` grid (version 3, float32, one channel): resolution and
/// values, x fastest. The file's bounding box is not used (the scene gives `min` and
/// `max`).
pub fn read_vol(bytes: &[u8]) -> Result<([usize; 3], Vec<f32>), String> {
    if bytes.len() < 48 || &bytes[0..3] != b"VOL" {
        return Err("not a Mitsuba .vol file (no \"VOL\" header)".into());
    }
    if bytes[3] != 3 {
        return Err(format!(
            "version {} (only version 3 is read)",
            bytes[3] as u32
        ));
    }
    let int = |o: usize| i32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
    let encoding = int(4);
    if encoding != 1 {
        return Err(format!("encoding {encoding} (only 1, float32, is read)"));
    }
    let res = [int(8), int(12), int(16)];
    let channels = int(20);
    if res.iter().any(|&r| r <= 0) {
        return Err(format!("resolution {res:?} (must be positive)"));
    }
    if channels != 1 {
        return Err(format!("{channels} channels (a density grid has 1)"));
    }
    let res = res.map(|r| r as usize);
    let n = res[0]
        .checked_mul(res[1])
        .and_then(|v| v.checked_mul(res[2]))
        .ok_or("resolution too large")?;
    let data = &bytes[48..];
    if data.len() != 4 * n {
        return Err(format!(
            "{} bytes of data for resolution {res:?} ({} expected)",
            data.len(),
            4 * n
        ));
    }
    let values = data
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    Ok((res, values))
}

/// Write a Mitsuba `.vol` grid (version 3, float32, one channel) with bounding box
/// `min..max`.
pub fn write_vol(resolution: [usize; 3], values: &[f32], min: [f32; 3], max: [f32; 3]) -> Vec<u8> {
    let mut out = Vec::with_capacity(48 + 4 * values.len());
    out.extend_from_slice(b"VOL");
    out.push(3);
    out.extend_from_slice(&1i32.to_le_bytes());
    for r in resolution {
        out.extend_from_slice(&(r as i32).to_le_bytes());
    }
    out.extend_from_slice(&1i32.to_le_bytes());
    for v in min.iter().chain(max.iter()) {
        out.extend_from_slice(&v.to_le_bytes());
    }
    for v in values {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vol_files_round_trip_and_bad_ones_are_named() {
        let values: Vec<f32> = (0..24).map(|i| i as f32 * 0.5).collect();
        let bytes = write_vol([2, 3, 4], &values, [0.0; 3], [1.0; 3]);
        let (res, back) = read_vol(&bytes).unwrap();
        assert_eq!(res, [2, 3, 4]);
        assert_eq!(back, values);
        assert!(read_vol(&bytes[..60])
            .unwrap_err()
            .contains("bytes of data"));
        assert!(read_vol(b"XYZ").unwrap_err().contains("VOL"));
    }
}
