//! A heterogeneous medium: a density on a voxel grid times chromatic coefficients,
//! sampled by null-scattering (delta and ratio tracking).
//!
//! # The medium
//! `sigma_t(x) = d(x) sigma_t`, `sigma_s(x) = d(x) albedo sigma_t` inside an
//! axis-aligned box, zero outside; `d` interpolates trilinearly between samples at the
//! voxel centres (the box is cut into `nx x ny x nz` cells, sample `(i, j, k)` at the
//! centre of cell `(i, j, k)`, clamped at the faces), as Mitsuba 3's `gridvolume` with
//! its default filter.
//!
//! # Free flight: null-scattering path integral (Miller, Georgiev & Jarosz 2019)
//! A grey majorant `sigma_bar = max d * max_c sigma_t,c` bounds every channel; tentative
//! collisions are drawn at rate `sigma_bar` along the part of the ray inside the box.
//! At each, with `sigma_n,c = sigma_bar - sigma_t,c(x) >= 0`, the walk either scatters
//! (probability `P_s`) or continues (a null collision, `1 - P_s`), and the throughput is
//! multiplied by `sigma_s,c / (sigma_bar P_s)` or `sigma_n,c / (sigma_bar (1 - P_s))`.
//! Absorption is never sampled: its share simply does not appear in either weight.
//! `P_s = <sigma_s> / (<sigma_s> + <sigma_n>)`, with `<.>` the average over channels
//! weighted by the throughput (as in [`super::homogeneous`]), so the weights stay
//! bounded whatever the colour. For a grey medium both weights are
//! `1 - sigma_a(x) / sigma_bar`, and without absorption exactly 1: classic delta
//! tracking (Woodcock et al. 1965).
//!
//! # Transmittance: ratio tracking (Novák, Selle & Jarosz 2014)
//! `T_c = prod sigma_n,c(x_i) / sigma_bar` over the tentative collisions `x_i`, an
//! unbiased estimate for every channel at once.

use glam::DVec3;
use microscatter::sampling::Uniform;

use super::homogeneous::{channel_probabilities, dot};
use super::MediumEvent;
use crate::geometry::Ray;
use crate::spectrum::Spectrum;

/// A density grid in an axis-aligned box, with coefficients per unit density.
#[derive(Debug, Clone, PartialEq)]
pub struct GridMedium {
    min: DVec3,
    max: DVec3,
    resolution: [usize; 3],
    density: Vec<f32>,
    sigma_t: Spectrum,
    sigma_s: Spectrum,
    majorant: f64,
}

/// Why a grid cannot be built.
pub type GridError = String;

impl GridMedium {
    /// A grid of `resolution` samples (x fastest, then y, then z) filling the box
    /// `min..max`, with extinction `sigma_t` and albedo `albedo` at density 1.
    pub fn new(
        min: DVec3,
        max: DVec3,
        resolution: [usize; 3],
        density: Vec<f32>,
        sigma_t: Spectrum,
        albedo: Spectrum,
    ) -> Result<GridMedium, GridError> {
        if !(min.is_finite() && max.is_finite() && min.cmplt(max).all()) {
            return Err(format!(
                "bounds: min {:?} must be below max {:?} in every axis",
                min.to_array(),
                max.to_array()
            ));
        }
        if resolution.contains(&0) {
            return Err(format!("resolution: {resolution:?} has a zero axis"));
        }
        let n = resolution[0] * resolution[1] * resolution[2];
        if density.len() != n {
            return Err(format!(
                "density: {} values for resolution {resolution:?} ({n} expected)",
                density.len()
            ));
        }
        if let Some((i, d)) = density
            .iter()
            .enumerate()
            .find(|(_, d)| !(d.is_finite() && **d >= 0.0))
        {
            return Err(format!(
                "density[{i}]: {d} (densities must be finite and >= 0)"
            ));
        }
        let max_density = density.iter().fold(0.0f32, |a, &b| a.max(b)) as f64;
        Ok(GridMedium {
            min,
            max,
            resolution,
            density,
            sigma_t,
            sigma_s: sigma_t * albedo,
            majorant: max_density * sigma_t.max_value(),
        })
    }

    /// The density at `p` (0 outside the box).
    pub fn density(&self, p: DVec3) -> f64 {
        let r = self.resolution;
        let u = (p - self.min) / (self.max - self.min);
        if !(u.cmpge(DVec3::ZERO).all() && u.cmple(DVec3::ONE).all()) {
            return 0.0;
        }
        // Continuous sample coordinates: sample i sits at (i + 0.5) / n.
        let coord = |a: usize| (u[a] * r[a] as f64 - 0.5).clamp(0.0, (r[a] - 1) as f64);
        let (x, y, z) = (coord(0), coord(1), coord(2));
        let (x0, y0, z0) = (x as usize, y as usize, z as usize);
        let (x1, y1, z1) = (
            (x0 + 1).min(r[0] - 1),
            (y0 + 1).min(r[1] - 1),
            (z0 + 1).min(r[2] - 1),
        );
        let (fx, fy, fz) = (x - x0 as f64, y - y0 as f64, z - z0 as f64);
        let at = |i: usize, j: usize, k: usize| self.density[i + r[0] * (j + r[1] * k)] as f64;
        let lerp = |a: f64, b: f64, t: f64| a + (b - a) * t;
        let c00 = lerp(at(x0, y0, z0), at(x1, y0, z0), fx);
        let c10 = lerp(at(x0, y1, z0), at(x1, y1, z0), fx);
        let c01 = lerp(at(x0, y0, z1), at(x1, y0, z1), fx);
        let c11 = lerp(at(x0, y1, z1), at(x1, y1, z1), fx);
        lerp(lerp(c00, c10, fy), lerp(c01, c11, fy), fz)
    }

    /// The majorant `max d * max_c sigma_t,c`.
    pub fn majorant(&self) -> f64 {
        self.majorant
    }

    /// Extinction at density 1.
    pub fn sigma_t(&self) -> Spectrum {
        self.sigma_t
    }

    /// Scattering at density 1.
    pub fn sigma_s(&self) -> Spectrum {
        self.sigma_s
    }

    /// The part `[t0, t1]` of `ray` (up to `t_max`) inside the box, if any.
    pub fn clip(&self, ray: &Ray, t_max: f64) -> Option<(f64, f64)> {
        let mut t0 = 0.0f64;
        let mut t1 = t_max;
        for a in 0..3 {
            let inv = 1.0 / ray.direction[a];
            let mut near = (self.min[a] - ray.origin[a]) * inv;
            let mut far = (self.max[a] - ray.origin[a]) * inv;
            if near > far {
                std::mem::swap(&mut near, &mut far);
            }
            // NaN (origin on a slab plane of a parallel ray) compares false: ignored.
            if near > t0 {
                t0 = near;
            }
            if far < t1 {
                t1 = far;
            }
        }
        (t0 < t1).then_some((t0, t1))
    }

    /// Sample where light travelling along `ray` (unit direction) up to `t_max`
    /// interacts, for a path of throughput `beta` (see the [module docs](self)).
    pub fn sample(
        &self,
        ray: &Ray,
        t_max: f64,
        beta: Spectrum,
        rng: &mut impl Uniform,
    ) -> MediumEvent {
        let pass = MediumEvent {
            scatter: None,
            weight: Spectrum::ONE,
        };
        if self.majorant <= 0.0 {
            return pass;
        }
        let Some((t0, t1)) = self.clip(ray, t_max) else {
            return pass;
        };
        let mut weight = Spectrum::ONE;
        let mut t = t0;
        loop {
            t -= (1.0 - rng.next_f64()).ln() / self.majorant;
            if t >= t1 {
                return MediumEvent {
                    scatter: None,
                    weight,
                };
            }
            let d = self.density(ray.at(t));
            let sigma_t = self.sigma_t * d;
            let sigma_s = self.sigma_s * d;
            let sigma_n = (Spectrum::splat(self.majorant) - sigma_t).map(|v| v.max(0.0));
            let w = channel_probabilities(beta * weight);
            let (ws, wn) = (dot(w, sigma_s), dot(w, sigma_n));
            let total = ws + wn;
            if total.is_nan() || total <= 0.0 {
                // Pure absorption at the majorant: the path ends.
                return MediumEvent {
                    scatter: None,
                    weight: Spectrum::ZERO,
                };
            }
            let p_s = ws / (ws + wn);
            if rng.next_f64() < p_s {
                weight *= sigma_s / (self.majorant * p_s);
                return MediumEvent {
                    scatter: Some(t),
                    weight,
                };
            }
            weight *= sigma_n / (self.majorant * (1.0 - p_s));
        }
    }

    /// An unbiased estimate of the transmittance along `ray` up to `t_max` (ratio
    /// tracking).
    pub fn transmittance(&self, ray: &Ray, t_max: f64, rng: &mut impl Uniform) -> Spectrum {
        if self.majorant <= 0.0 {
            return Spectrum::ONE;
        }
        let Some((t0, t1)) = self.clip(ray, t_max) else {
            return Spectrum::ONE;
        };
        let mut tr = Spectrum::ONE;
        let mut t = t0;
        loop {
            t -= (1.0 - rng.next_f64()).ln() / self.majorant;
            if t >= t1 {
                return tr;
            }
            let sigma_t = self.sigma_t * self.density(ray.at(t));
            tr *= (Spectrum::splat(self.majorant) - sigma_t).map(|v| v.max(0.0)) / self.majorant;
            // Roulette of a vanishing estimate (unbiased: survivors are divided by q).
            let m = tr.max_value();
            if m < 0.1 {
                let q = m.max(1e-3) / 0.1;
                if rng.next_f64() >= q {
                    return Spectrum::ZERO;
                }
                tr = tr / q;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn uniform(d: f32) -> GridMedium {
        GridMedium::new(
            DVec3::ZERO,
            DVec3::ONE,
            [2, 2, 2],
            vec![d; 8],
            Spectrum::rgb(1.0, 2.0, 3.0),
            Spectrum::splat(0.5),
        )
        .unwrap()
    }

    #[test]
    fn trilinear_density_reproduces_a_linear_ramp_between_centres() {
        // d = x-sample index: values 0 and 1 at x = 0.25 and 0.75.
        let g = GridMedium::new(
            DVec3::ZERO,
            DVec3::ONE,
            [2, 1, 1],
            vec![0.0, 1.0],
            Spectrum::ONE,
            Spectrum::ONE,
        )
        .unwrap();
        assert!((g.density(DVec3::new(0.5, 0.5, 0.5)) - 0.5).abs() < 1e-12);
        assert!((g.density(DVec3::new(0.1, 0.5, 0.5)) - 0.0).abs() < 1e-12);
        assert!((g.density(DVec3::new(0.9, 0.2, 0.7)) - 1.0).abs() < 1e-12);
        assert_eq!(g.density(DVec3::new(1.5, 0.5, 0.5)), 0.0);
    }

    #[test]
    fn ratio_tracking_of_a_uniform_grid_averages_to_beer_lambert() {
        let g = uniform(0.7);
        let mut rng = microscatter::sampling::Pcg32::new(3, 4);
        let ray = Ray::new(DVec3::new(-1.0, 0.5, 0.5), DVec3::X);
        let n = 100_000;
        let mut sum = Spectrum::ZERO;
        for _ in 0..n {
            sum += g.transmittance(&ray, 10.0, &mut rng);
        }
        let mean = sum / n as f64;
        for c in 0..3 {
            let exact = (-0.7 * [1.0f64, 2.0, 3.0][c]).exp();
            assert!(
                (mean[c] - exact).abs() < 0.01 * exact + 2e-3,
                "{c}: {} vs {exact}",
                mean[c]
            );
        }
    }

    #[test]
    fn bad_grids_name_the_field() {
        let e = GridMedium::new(
            DVec3::ZERO,
            DVec3::ONE,
            [2, 2, 2],
            vec![1.0; 7],
            Spectrum::ONE,
            Spectrum::ONE,
        )
        .unwrap_err();
        assert!(e.starts_with("density:"), "{e}");
        let e = GridMedium::new(
            DVec3::ONE,
            DVec3::ZERO,
            [1, 1, 1],
            vec![1.0],
            Spectrum::ONE,
            Spectrum::ONE,
        )
        .unwrap_err();
        assert!(e.starts_with("bounds:"), "{e}");
        let mut d = vec![1.0; 8];
        d[3] = -1.0;
        let e = GridMedium::new(
            DVec3::ZERO,
            DVec3::ONE,
            [2, 2, 2],
            d,
            Spectrum::ONE,
            Spectrum::ONE,
        )
        .unwrap_err();
        assert!(e.starts_with("density[3]"), "{e}");
    }
}
