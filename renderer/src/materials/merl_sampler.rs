//! Importance sampling of a tabulated isotropic BRDF: a piecewise-constant density of
//! the half vector, tabulated per incident elevation, mixed with the cosine density.
//!
//! # What is tabulated
//!
//! For an isotropic BRDF the light a surface reflects from `wo` is concentrated around
//! the half vector `h = (wo + wi) / |wo + wi|` near the normal, whatever `wo` is (a
//! microfacet lobe is `D(h)` times slowly varying factors), so `h` is the variable to
//! tabulate, as in the half-vector parameterisation of the MERL database itself
//! (Rusinkiewicz 1998) and in Dupuy & Jakob 2018's measured BRDFs. Reflecting `wo` about
//! `h` gives `wi = 2 (wo . h) h - wo`, with `dOmega_i = 4 (wo . h) dOmega_h` (Walter et
//! al. 2007, eq. 14).
//!
//! For each of [`THETA_O_NODES`] incident elevations `theta_o` (evenly spaced from the
//! normal to the horizon; `wo` in the `xz` plane) the hemisphere of `h` is cut into
//! [`H_ROWS`] rows and [`H_COLUMNS`] columns: rows at `theta_h = (pi/2) (j / H_ROWS)^2`
//! (the square-root spacing of the MERL layout, which puts the finest rows around the
//! normal, where glossy lobes are), columns evenly in the azimuth of `h` measured from
//! that of `wo`. Each cell gets the mass of the target density
//! `Y(f(wo, wi)) cos(theta_i) 4 (wo . h)` per `dOmega_h` (`Y` the luminance of the RGB
//! value), estimated from [`SUBPOINTS`]^2 points in the cell; cells whose `wi` falls
//! below the horizon have none.
//!
//! # Sampling and density
//!
//! With probability [`COSINE_SHARE`] `wi` is drawn from the cosine density (so that a
//! cell the table resolves as empty, or light the luminance ignores, is still reached);
//! otherwise one of the two nodes that bracket the actual `theta_o` is picked with the
//! linear-interpolation weights, a cell of that node with its probability, and `h`
//! uniformly in solid angle inside the cell (`cos theta_h` uniform between the row's
//! edges, the azimuth uniform in the column, added to that of `wo`). The density of
//! `wi` is then exactly
//!
//! ```text
//! pdf(wi) = c cos(theta_i)/pi + (1 - c) sum_k w_k P_k(cell of h) / (Omega(cell) 4 (wo . h))
//! ```
//!
//! which [`MerlSampler::pdf`] evaluates: piecewise constant in `h`, so it is finite
//! everywhere `wo . h > 0` (a density uniform in `(theta_h, phi_h)` would diverge at the
//! pole). Half vectors whose `wi` lies below the horizon are drawn with their share of
//! the probability and returned as no sample, which keeps the estimator unbiased (they
//! carry no light) and the density honest. A node whose table has no mass at all (a
//! black table, or one with no values in front) samples the cosine density instead.
//!
//! `renderer/tests/materials.rs` checks the sampler with the chi-square test against
//! this density, and measures the variance it saves over cosine sampling.

use std::f64::consts::{FRAC_1_PI, FRAC_PI_2, TAU};

use glam::DVec3;
use microscatter::bsdf::lambertian::sample_cosine_hemisphere;
use microscatter::bsdf::MerlBrdf;

/// Incident elevations tabulated, from the normal (0) to the horizon (90 degrees),
/// every 2.8 degrees.
pub const THETA_O_NODES: usize = 33;
/// Rows of the half-vector hemisphere (square-root spacing in `theta_h`).
pub const H_ROWS: usize = 64;
/// Columns (even in the azimuth of `h` relative to `wo`).
pub const H_COLUMNS: usize = 64;
/// Points per cell and axis at which the target density is averaged.
pub const SUBPOINTS: usize = 2;
/// The share of samples drawn from the cosine density.
pub const COSINE_SHARE: f64 = 0.1;
/// The elevation at which the horizon node is tabulated (at exactly 90 degrees `wo`
/// reflects nothing).
const GRAZING_NODE: f64 = 89.5 * std::f64::consts::PI / 180.0;

/// Rec. 709 luminance weights (linear sRGB).
const LUMINANCE: [f64; 3] = [0.2126, 0.7152, 0.0722];

/// The tabulated half-vector densities of one table.
#[derive(Debug, Clone)]
pub struct MerlSampler {
    /// Per node: the cell distribution, or `None` if the table has no mass there.
    nodes: Vec<Option<CellDistribution>>,
    /// `cos theta_h` of the row edges, from 1 (the normal) down to 0.
    row_cos: [f64; H_ROWS + 1],
}

/// A discrete distribution over the cells of one node.
#[derive(Debug, Clone)]
struct CellDistribution {
    /// Cumulative probability of the rows (`H_ROWS + 1` entries from 0 to 1).
    rows: Vec<f64>,
    /// Per row, the cumulative probability of its columns given the row (`H_COLUMNS +
    /// 1` entries each).
    columns: Vec<f64>,
    /// Probability per steradian of `h` in each cell, `P(cell) / Omega(cell)`.
    density: Vec<f64>,
}

/// Index `i` with `cdf[i] <= u < cdf[i + 1]` in a cumulative table from 0 to 1, and
/// `u`'s position within that interval, in `[0, 1)`.
fn pick(cdf: &[f64], u: f64) -> (usize, f64) {
    let last = cdf.len() - 2;
    let i = cdf.partition_point(|&c| c <= u).saturating_sub(1).min(last);
    let width = cdf[i + 1] - cdf[i];
    let v = if width > 0.0 {
        ((u - cdf[i]) / width).clamp(0.0, 1.0 - f64::EPSILON / 2.0)
    } else {
        0.5
    };
    (i, v)
}

/// Cumulative sums of `masses` divided by their total, the last exactly 1 (uniform if
/// the total is 0).
fn cumulative(masses: &[f64]) -> Vec<f64> {
    let total: f64 = masses.iter().sum();
    let mut cdf = Vec::with_capacity(masses.len() + 1);
    cdf.push(0.0);
    let mut acc = 0.0;
    for (i, m) in masses.iter().enumerate() {
        acc += m;
        cdf.push(if total > 0.0 {
            acc / total
        } else {
            (i + 1) as f64 / masses.len() as f64
        });
    }
    *cdf.last_mut().expect("masses is not empty") = 1.0;
    cdf
}

/// The node position of a direction with `cos theta_o = cos_o`: the lower node and the
/// weight of the upper one.
fn node_position(cos_o: f64) -> (usize, f64) {
    let t = cos_o.clamp(0.0, 1.0).acos() / FRAC_PI_2 * (THETA_O_NODES - 1) as f64;
    let k = (t as usize).min(THETA_O_NODES - 2);
    (k, (t - k as f64).clamp(0.0, 1.0))
}

impl MerlSampler {
    /// Tabulate the half-vector densities of `table` (about 0.5 million lookups).
    pub fn new(table: &MerlBrdf) -> MerlSampler {
        let mut row_cos = [0.0; H_ROWS + 1];
        for (j, c) in row_cos.iter_mut().enumerate() {
            let s = j as f64 / H_ROWS as f64;
            *c = (FRAC_PI_2 * s * s).cos();
        }
        row_cos[H_ROWS] = 0.0;
        let nodes = (0..THETA_O_NODES)
            .map(|k| {
                let theta = (FRAC_PI_2 * k as f64 / (THETA_O_NODES - 1) as f64).min(GRAZING_NODE);
                let wo = DVec3::new(theta.sin(), 0.0, theta.cos());
                CellDistribution::new(table, wo, &row_cos)
            })
            .collect();
        MerlSampler { nodes, row_cos }
    }

    /// A direction `wi` for `wo` (local frame, both in front), or `None` when `wo` is
    /// behind the surface or the half vector drawn reflects below the horizon.
    /// `u_lobe` chooses between the cosine and the tabulated density and the node; `u`
    /// places the direction.
    pub fn sample(&self, wo: DVec3, u_lobe: f64, u: [f64; 2]) -> Option<DVec3> {
        if wo.z <= 0.0 || !wo.is_finite() {
            return None;
        }
        let wi = if u_lobe < COSINE_SHARE {
            sample_cosine_hemisphere(u)
        } else {
            let (k, w_upper) = node_position(wo.z);
            let v = (u_lobe - COSINE_SHARE) / (1.0 - COSINE_SHARE);
            let node = if v < 1.0 - w_upper { k } else { k + 1 };
            match &self.nodes[node] {
                None => sample_cosine_hemisphere(u),
                Some(dist) => {
                    let h = dist.sample_h(&self.row_cos, wo.y.atan2(wo.x), u)?;
                    let d = wo.dot(h);
                    if d <= 0.0 {
                        return None;
                    }
                    2.0 * d * h - wo
                }
            }
        };
        (wi.z > 0.0 && wi.is_finite()).then_some(wi)
    }

    /// The solid-angle density with which [`MerlSampler::sample`] draws `wi` (0 unless
    /// both directions are in front).
    pub fn pdf(&self, wo: DVec3, wi: DVec3) -> f64 {
        if !(wo.z > 0.0 && wi.z > 0.0) {
            return 0.0;
        }
        let cosine = wi.z * FRAC_1_PI;
        let sum = wo + wi;
        let length = sum.length();
        let h = sum / length;
        let d = wo.dot(h);
        let phi_o = wo.y.atan2(wo.x);
        let (k, w_upper) = node_position(wo.z);
        let tabulated = |node: usize| match &self.nodes[node] {
            None => cosine,
            Some(dist) if d > 0.0 && length > 0.0 => {
                dist.density_of(&self.row_cos, phi_o, h) / (4.0 * d)
            }
            Some(_) => 0.0,
        };
        let mut table = 0.0;
        if w_upper < 1.0 {
            table += (1.0 - w_upper) * tabulated(k);
        }
        if w_upper > 0.0 {
            table += w_upper * tabulated(k + 1);
        }
        COSINE_SHARE * cosine + (1.0 - COSINE_SHARE) * table
    }
}

/// Row of `cos_h` (rows descend in `cos theta_h`).
fn row_of(row_cos: &[f64; H_ROWS + 1], cos_h: f64) -> usize {
    // The number of interior edges at or above cos_h.
    row_cos[1..H_ROWS]
        .partition_point(|&c| c >= cos_h)
        .min(H_ROWS - 1)
}

/// Column of the relative azimuth `phi` (any value; wrapped).
fn column_of(phi: f64) -> usize {
    ((phi.rem_euclid(TAU) / (TAU / H_COLUMNS as f64)) as usize).min(H_COLUMNS - 1)
}

impl CellDistribution {
    /// The cells' masses for incidence `wo` (in the `xz` plane), or `None` if they sum
    /// to zero (or to something not finite).
    fn new(table: &MerlBrdf, wo: DVec3, row_cos: &[f64; H_ROWS + 1]) -> Option<CellDistribution> {
        let dphi = TAU / H_COLUMNS as f64;
        let mut mass = vec![0.0; H_ROWS * H_COLUMNS];
        for j in 0..H_ROWS {
            let (c0, c1) = (row_cos[j], row_cos[j + 1]);
            let omega = (c0 - c1) * dphi;
            for col in 0..H_COLUMNS {
                let mut sum = 0.0;
                for a in 0..SUBPOINTS {
                    let cos_h = c0 - (a as f64 + 0.5) / SUBPOINTS as f64 * (c0 - c1);
                    let sin_h = (1.0 - cos_h * cos_h).max(0.0).sqrt();
                    for b in 0..SUBPOINTS {
                        let phi = (col as f64 + (b as f64 + 0.5) / SUBPOINTS as f64) * dphi;
                        let h = DVec3::new(sin_h * phi.cos(), sin_h * phi.sin(), cos_h);
                        let d = wo.dot(h);
                        if d <= 0.0 {
                            continue;
                        }
                        let wi = 2.0 * d * h - wo;
                        if wi.z <= 0.0 {
                            continue;
                        }
                        let f = table.lookup(wi, wo);
                        let y: f64 = (0..3).map(|c| LUMINANCE[c] * f[c].max(0.0)).sum();
                        sum += y * wi.z * 4.0 * d;
                    }
                }
                mass[j * H_COLUMNS + col] = sum / (SUBPOINTS * SUBPOINTS) as f64 * omega;
            }
        }
        let total: f64 = mass.iter().sum();
        if !(total > 0.0 && total.is_finite()) {
            return None;
        }
        let row_mass: Vec<f64> = mass.chunks(H_COLUMNS).map(|r| r.iter().sum()).collect();
        let rows = cumulative(&row_mass);
        let columns = mass.chunks(H_COLUMNS).flat_map(cumulative).collect();
        let density = mass
            .iter()
            .enumerate()
            .map(|(i, m)| {
                let j = i / H_COLUMNS;
                m / total / ((row_cos[j] - row_cos[j + 1]) * dphi)
            })
            .collect();
        Some(CellDistribution {
            rows,
            columns,
            density,
        })
    }

    /// A half vector for a `wo` of azimuth `phi_o`, or `None` if the cell drawn has no
    /// probability (only possible through rounding of the cumulative tables).
    fn sample_h(&self, row_cos: &[f64; H_ROWS + 1], phi_o: f64, u: [f64; 2]) -> Option<DVec3> {
        let (j, v_row) = pick(&self.rows, u[0]);
        let columns = &self.columns[j * (H_COLUMNS + 1)..(j + 1) * (H_COLUMNS + 1)];
        let (col, v_col) = pick(columns, u[1]);
        if self.density[j * H_COLUMNS + col] <= 0.0 {
            return None;
        }
        let cos_h = row_cos[j] - v_row * (row_cos[j] - row_cos[j + 1]);
        let sin_h = (1.0 - cos_h * cos_h).max(0.0).sqrt();
        let phi = phi_o + (col as f64 + v_col) * (TAU / H_COLUMNS as f64);
        Some(DVec3::new(sin_h * phi.cos(), sin_h * phi.sin(), cos_h))
    }

    /// Probability per steradian of the half vector `h` (unit) for a `wo` of azimuth
    /// `phi_o`.
    fn density_of(&self, row_cos: &[f64; H_ROWS + 1], phi_o: f64, h: DVec3) -> f64 {
        let j = row_of(row_cos, h.z);
        let col = column_of(h.y.atan2(h.x) - phi_o);
        self.density[j * H_COLUMNS + col]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pick_finds_the_interval_and_skips_empty_ones() {
        let cdf = [0.0, 0.25, 0.25, 1.0];
        assert_eq!(pick(&cdf, 0.0), (0, 0.0));
        assert_eq!(pick(&cdf, 0.125), (0, 0.5));
        // The empty interval [0.25, 0.25) is never chosen.
        assert_eq!(pick(&cdf, 0.25).0, 2);
        assert_eq!(pick(&cdf, 1.0 - 1e-17).0, 2);
    }

    #[test]
    fn rows_and_columns_invert_the_sampled_cell() {
        let row_cos = {
            let mut r = [0.0; H_ROWS + 1];
            for (j, c) in r.iter_mut().enumerate() {
                let s = j as f64 / H_ROWS as f64;
                *c = (FRAC_PI_2 * s * s).cos();
            }
            r[H_ROWS] = 0.0;
            r
        };
        for j in 0..H_ROWS {
            let mid = 0.5 * (row_cos[j] + row_cos[j + 1]);
            assert_eq!(row_of(&row_cos, mid), j);
        }
        for col in 0..H_COLUMNS {
            let phi = (col as f64 + 0.5) * TAU / H_COLUMNS as f64;
            assert_eq!(column_of(phi), col);
            assert_eq!(column_of(phi - TAU), col);
        }
    }
}
