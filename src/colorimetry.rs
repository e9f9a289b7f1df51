//! CIE colorimetry: spectra to CIE 1931 XYZ and linear sRGB, and the reduction of
//! spectral medium coefficients to RGB.
//!
//! # Data
//! The CIE 1931 2° colour-matching functions (1 nm, 360-830 nm) and the CIE D65
//! illuminant (1 nm, 300-830 nm) are `data/cie/*.csv`, extracted by `data/extract.py`
//! from colour-science (which reproduces the CIE's published tables, CIE 015:2018);
//! see `data/README.md`.
//!
//! # Spectrum to XYZ to linear sRGB
//! A reflectance (or transmittance) `R(lambda)` seen under D65 has
//! `X = sum R S x_bar / sum S y_bar` (likewise `Y`, `Z`), summed at 1 nm from 360 to
//! 830 nm (so the perfect white has `Y = 1`). Spectra given on another grid are
//! interpolated linearly onto it and held constant beyond their ends (where the
//! colour-matching functions are all but zero). Linear sRGB is `M XYZ` with `M` derived
//! from the IEC 61966-2-1 primaries (0.64, 0.33), (0.30, 0.60), (0.15, 0.06) and the D65
//! white (0.3127, 0.3290); no transfer function is applied.
//!
//! # RGB medium coefficients
//! A coefficient spectrum (`sigma_s(lambda)`, `sigma_a(lambda)`, `g(lambda)`) is not a
//! colour, and the linear map above can make a channel of a coefficient negative. The
//! RGB coefficients are therefore **band averages**: channel `c` is the average of the
//! spectrum weighted by `w_c(lambda) = max(0, rbar_c(lambda)) S_D65(lambda)`, where
//! `rbar_c` are the sRGB colour-matching functions (the rows of `M` applied to
//! `x_bar, y_bar, z_bar`). Each channel is then a physical coefficient (non-negative,
//! between the spectrum's extremes, exact for a flat spectrum) that represents the
//! wavelengths that channel sees under white light. This is the approach of Frisvad,
//! Christensen & Jensen 2007 (each channel the colour-matching-weighted average of the
//! spectrum), with the sRGB functions so the channels are those of the renderer's
//! colour space, and the D65 weight so a white light balances them. An average of
//! coefficients is not the coefficient of the averaged appearance (transmittance is
//! `exp(-sigma_t d)`, not linear in `sigma`); the medium tables keep the spectral
//! coefficients so a renderer can go spectral, and the error of RGB against spectral
//! rendering is measured where it matters (the advisor).

use std::sync::OnceLock;

/// First and last wavelength (nm) of the 1 nm colour-matching grid.
pub const CMF_MIN_NM: f64 = 360.0;
pub const CMF_MAX_NM: f64 = 830.0;

/// The CIE tables on the 1 nm grid 360..=830.
#[derive(Debug, Clone)]
pub struct CieTables {
    pub wavelengths_nm: Vec<f64>,
    pub x_bar: Vec<f64>,
    pub y_bar: Vec<f64>,
    pub z_bar: Vec<f64>,
    /// D65 relative spectral power on the same grid.
    pub d65: Vec<f64>,
}

fn parse_columns(text: &str, columns: usize) -> Vec<Vec<f64>> {
    let mut out = vec![Vec::new(); columns];
    for line in text.lines() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') || line.starts_with("wavelength") {
            continue;
        }
        let values: Vec<f64> = line
            .split(',')
            .map(|f| f.trim().parse::<f64>().expect("committed CIE data parse"))
            .collect();
        assert_eq!(values.len(), columns, "committed CIE data: {line}");
        for (c, v) in out.iter_mut().zip(values) {
            c.push(v);
        }
    }
    out
}

/// The committed CIE tables (parsed once).
pub fn cie() -> &'static CieTables {
    static TABLES: OnceLock<CieTables> = OnceLock::new();
    TABLES.get_or_init(|| {
        let cmf = parse_columns(include_str!("../data/cie/cie1931_2deg.csv"), 4);
        let d65 = parse_columns(include_str!("../data/cie/d65.csv"), 2);
        let d65_at = |w: f64| {
            let i = d65[0]
                .iter()
                .position(|&x| x == w)
                .expect("D65 covers the CMF grid");
            d65[1][i]
        };
        CieTables {
            d65: cmf[0].iter().map(|&w| d65_at(w)).collect(),
            wavelengths_nm: cmf[0].clone(),
            x_bar: cmf[1].clone(),
            y_bar: cmf[2].clone(),
            z_bar: cmf[3].clone(),
        }
    })
}

/// Linear interpolation of `(wavelengths, values)` at `w`, constant beyond the ends.
pub fn interpolate(wavelengths_nm: &[f64], values: &[f64], w: f64) -> f64 {
    assert_eq!(wavelengths_nm.len(), values.len());
    let n = wavelengths_nm.len();
    if n == 1 || w <= wavelengths_nm[0] {
        return values[0];
    }
    if w >= wavelengths_nm[n - 1] {
        return values[n - 1];
    }
    let j = wavelengths_nm.partition_point(|&x| x <= w);
    let i = j - 1;
    let t = (w - wavelengths_nm[i]) / (wavelengths_nm[j] - wavelengths_nm[i]);
    values[i] + t * (values[j] - values[i])
}

/// XYZ of a reflectance spectrum under D65, white `Y = 1` (see the module docs).
pub fn reflectance_to_xyz(wavelengths_nm: &[f64], reflectance: &[f64]) -> [f64; 3] {
    let t = cie();
    let mut xyz = [0.0; 3];
    let mut norm = 0.0;
    for (i, &w) in t.wavelengths_nm.iter().enumerate() {
        let r = interpolate(wavelengths_nm, reflectance, w) * t.d65[i];
        xyz[0] += r * t.x_bar[i];
        xyz[1] += r * t.y_bar[i];
        xyz[2] += r * t.z_bar[i];
        norm += t.d65[i] * t.y_bar[i];
    }
    xyz.map(|v| v / norm)
}

/// The XYZ to linear sRGB matrix, derived from the IEC 61966-2-1 primaries and the D65
/// white chromaticity.
pub fn xyz_to_srgb_matrix() -> [[f64; 3]; 3] {
    static M: OnceLock<[[f64; 3]; 3]> = OnceLock::new();
    *M.get_or_init(|| {
        let xyz = |x: f64, y: f64| [x / y, 1.0, (1.0 - x - y) / y];
        let (r, g, b) = (xyz(0.64, 0.33), xyz(0.30, 0.60), xyz(0.15, 0.06));
        let w = xyz(0.3127, 0.3290);
        // Columns r, g, b scaled so that r + g + b = white.
        let p = [[r[0], g[0], b[0]], [r[1], g[1], b[1]], [r[2], g[2], b[2]]];
        let s = mul(&invert(&p), &w);
        let rgb_to_xyz = [
            [p[0][0] * s[0], p[0][1] * s[1], p[0][2] * s[2]],
            [p[1][0] * s[0], p[1][1] * s[1], p[1][2] * s[2]],
            [p[2][0] * s[0], p[2][1] * s[1], p[2][2] * s[2]],
        ];
        invert(&rgb_to_xyz)
    })
}

fn mul(m: &[[f64; 3]; 3], v: &[f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2])
}

fn invert(m: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let c = |i: usize, j: usize| {
        let (i1, i2) = ((i + 1) % 3, (i + 2) % 3);
        let (j1, j2) = ((j + 1) % 3, (j + 2) % 3);
        m[i1][j1] * m[i2][j2] - m[i1][j2] * m[i2][j1]
    };
    let det = m[0][0] * c(0, 0) + m[0][1] * c(0, 1) + m[0][2] * c(0, 2);
    let mut out = [[0.0; 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = c(j, i) / det;
        }
    }
    out
}

/// Linear sRGB of an XYZ triple.
pub fn xyz_to_linear_srgb(xyz: [f64; 3]) -> [f64; 3] {
    mul(&xyz_to_srgb_matrix(), &xyz)
}

/// Linear sRGB of a reflectance spectrum under D65.
pub fn reflectance_to_linear_srgb(wavelengths_nm: &[f64], reflectance: &[f64]) -> [f64; 3] {
    xyz_to_linear_srgb(reflectance_to_xyz(wavelengths_nm, reflectance))
}

/// The sRGB transfer function (IEC 61966-2-1), for display values in `[0, 1]`.
pub fn srgb_encode(linear: f64) -> f64 {
    let v = linear.clamp(0.0, 1.0);
    if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// The channel weights `w_c(lambda) = max(0, rbar_c) S_D65` on the 1 nm grid.
pub fn rgb_band_weights() -> &'static [Vec<f64>; 3] {
    static W: OnceLock<[Vec<f64>; 3]> = OnceLock::new();
    W.get_or_init(|| {
        let t = cie();
        let m = xyz_to_srgb_matrix();
        let mut w = [Vec::new(), Vec::new(), Vec::new()];
        for i in 0..t.wavelengths_nm.len() {
            let rgb = mul(&m, &[t.x_bar[i], t.y_bar[i], t.z_bar[i]]);
            for c in 0..3 {
                w[c].push(rgb[c].max(0.0) * t.d65[i]);
            }
        }
        w
    })
}

/// The RGB band averages of a coefficient spectrum (see the module docs). A spectrum
/// on a sub-range is held constant beyond its ends.
pub fn spectrum_to_rgb_bands(wavelengths_nm: &[f64], values: &[f64]) -> [f64; 3] {
    let t = cie();
    let w = rgb_band_weights();
    let mut out = [0.0; 3];
    for c in 0..3 {
        let mut num = 0.0;
        let mut den = 0.0;
        for (i, &l) in t.wavelengths_nm.iter().enumerate() {
            num += w[c][i] * interpolate(wavelengths_nm, values, l);
            den += w[c][i];
        }
        out[c] = num / den;
    }
    out
}

/// `k` wavelengths per RGB band that split it into strata of equal weight: pass `s`
/// (0-based) gets, for each channel, the wavelength at which the band's cumulative
/// weight `w_c` reaches `(s + 1/2) / k` (linear in the cumulative weight between the
/// CIE grid's 1 nm nodes). The mean of a quantity over the `k` passes is the midpoint
/// rule for its band average `int f w_c / int w_c` in the cumulative weight, exact for
/// a constant and accurate to `O(1/k^2)` for a smooth `f`: what a renderer that
/// carries one wavelength per channel averages over passes to render spectrally.
///
/// Panics if `k` is 0.
pub fn rgb_band_strata(k: usize) -> Vec<[f64; 3]> {
    assert!(k > 0, "rgb_band_strata: k must be at least 1");
    let t = cie();
    let w = rgb_band_weights();
    let l = &t.wavelengths_nm;
    // Cumulative weight at each node (trapezoid between nodes).
    let cumulative: [Vec<f64>; 3] = std::array::from_fn(|c| {
        let mut acc = vec![0.0; l.len()];
        for i in 1..l.len() {
            acc[i] = acc[i - 1] + 0.5 * (w[c][i - 1] + w[c][i]) * (l[i] - l[i - 1]);
        }
        acc
    });
    (0..k)
        .map(|s| {
            let q = (s as f64 + 0.5) / k as f64;
            std::array::from_fn(|c| {
                let acc = &cumulative[c];
                let target = q * acc[acc.len() - 1];
                let j = acc.partition_point(|&a| a < target).clamp(1, acc.len() - 1);
                let (a0, a1) = (acc[j - 1], acc[j]);
                let f = if a1 > a0 {
                    (target - a0) / (a1 - a0)
                } else {
                    0.5
                };
                l[j - 1] + f * (l[j] - l[j - 1])
            })
        })
        .collect()
}

/// The weighted-mean wavelength of each RGB band, nm (for labels and for renderers that
/// want one wavelength per channel).
pub fn rgb_band_centres_nm() -> [f64; 3] {
    let t = cie();
    spectrum_to_rgb_bands(&t.wavelengths_nm, &t.wavelengths_nm)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn band_strata_average_to_the_band_average() {
        // Many strata reproduce the band's mean wavelength and the band average of a
        // steep spectrum (the midpoint rule in the cumulative weight).
        let t = cie();
        let centres = rgb_band_centres_nm();
        let strata = rgb_band_strata(64);
        for c in 0..3 {
            let mean: f64 = strata.iter().map(|s| s[c]).sum::<f64>() / 64.0;
            assert!(
                (mean - centres[c]).abs() < 0.5,
                "band {c}: {mean} against {}",
                centres[c]
            );
            let steep: Vec<f64> = t
                .wavelengths_nm
                .iter()
                .map(|l| (l / 100.0).exp() * 1e-3)
                .collect();
            let band = spectrum_to_rgb_bands(&t.wavelengths_nm, &steep)[c];
            let strat: f64 = strata
                .iter()
                .map(|s| (s[c] / 100.0).exp() * 1e-3)
                .sum::<f64>()
                / 64.0;
            // Within 0.3 % for a spectrum rising 20-fold over the visible (measured 0.12 %
            // in red, whose weight has a second lobe in the blue: the quantity jumps
            // across the gap between the lobes, where the midpoint rule is only first
            // order).
            assert!(
                (strat / band - 1.0).abs() < 3e-3,
                "band {c}: {strat} against {band}"
            );
            // Ascending within a band, inside the visible range.
            assert!(strata.windows(2).all(|p| p[0][c] < p[1][c]));
            assert!(strata[0][c] > 360.0 && strata[63][c] < 830.0);
        }
    }

    #[test]
    fn srgb_matrix_matches_the_standard() {
        // IEC 61966-2-1 (amendment 1) gives the XYZ to sRGB matrix to 4 decimals:
        // [3.2406 -1.5372 -0.4986; -0.9689 1.8758 0.0415; 0.0557 -0.2040 1.0570].
        let m = xyz_to_srgb_matrix();
        let want = [
            [3.2406, -1.5372, -0.4986],
            [-0.9689, 1.8758, 0.0415],
            [0.0557, -0.2040, 1.0570],
        ];
        for i in 0..3 {
            for j in 0..3 {
                assert!((m[i][j] - want[i][j]).abs() < 6e-4, "{i}{j}: {}", m[i][j]);
            }
        }
    }

    #[test]
    fn white_is_white_and_flat_coefficients_stay_flat() {
        let t = cie();
        let ones = vec![1.0; t.wavelengths_nm.len()];
        let rgb = reflectance_to_linear_srgb(&t.wavelengths_nm, &ones);
        for c in rgb {
            assert!((c - 1.0).abs() < 2e-3, "{rgb:?}");
        }
        let bands = spectrum_to_rgb_bands(&[380.0, 780.0], &[2.5, 2.5]);
        for c in bands {
            assert!((c - 2.5).abs() < 1e-12);
        }
        // Band centres lie in the red, green and blue.
        let [r, g, b] = rgb_band_centres_nm();
        assert!((580.0..650.0).contains(&r), "{r}");
        assert!((500.0..570.0).contains(&g), "{g}");
        assert!((430.0..480.0).contains(&b), "{b}");
    }
}
