//! Spectral transport of table media (`render::render_spectral_media`) against the
//! closed form of the one case that has one: an absorbing sphere in front of a uniform
//! sky. With no scattering, a camera ray through the centre sees the sky attenuated by
//! `exp(-sigma_a(lambda) 2R)`, so a channel of a spectral render is the band average
//! `<exp(-tau(lambda))>_c` (weights of `microscatter::colorimetry::rgb_band_weights`
//! over the CIE 1 nm grid), and of an RGB render `exp(-<tau>_c)`. Jensen's inequality
//! makes the two differ; the test asserts each render matches its own closed form and
//! that the two closed forms are far apart, so it fails if the passes do not reach the
//! medium.

use microscatter::colorimetry::{cie, interpolate, rgb_band_strata, rgb_band_weights};
use microscatter_render::render::{render, render_spectral_media, RenderSettings};
use microscatter_render::scene::{parse_json, SamplerKind, Scene};

mod common;

/// Optical depth across the sphere: 0.5 to 2.0, oscillating with a 160 nm period, so
/// that absorption varies by up to a factor of 4 within each RGB band.
fn optical_depth(lambda_nm: f64) -> f64 {
    0.5 + 0.75 * (1.0 + (lambda_nm / 25.0).sin())
}

const RADIUS: f64 = 1.0;

/// The band averages of `f(lambda)` over the CIE grid: the exact spectral value.
fn band_average(f: impl Fn(f64) -> f64) -> [f64; 3] {
    let t = cie();
    let w = rgb_band_weights();
    std::array::from_fn(|c| {
        let (mut num, mut den) = (0.0, 0.0);
        for (i, &l) in t.wavelengths_nm.iter().enumerate() {
            num += w[c][i] * f(l);
            den += w[c][i];
        }
        num / den
    })
}

#[test]
fn spectral_passes_average_the_transmittance_over_each_band() {
    let (table, grid, sigma_a) =
        common::absorbing_table("spectral", |l| optical_depth(l) / (2.0 * RADIUS));
    // The optical depth the renderer sees: the table interpolated.
    let tau = |lambda: f64| 2.0 * RADIUS * interpolate(&grid, &sigma_a, lambda);
    // Camera 10 radii away with a 0.1 degree field: every ray's chord is 2R to 1e-5.
    let json = format!(
        r#"{{
  "version": 1,
  "camera": {{"type": "perspective", "eye": [0, 0, -10], "look_at": [0, 0, 0],
             "fov_deg": 0.1, "width": 4, "height": 4}},
  "integrator": {{"type": "volpath", "max_depth": -1}},
  "materials": {{"none": {{"type": "null"}}}},
  "media": {{"absorber": {{"type": "table", "path": {path:?}, "scene_unit_mm": 1, "phase": "hg"}}}},
  "shapes": [{{"type": "sphere", "center": [0, 0, 0], "radius": {RADIUS}, "material": "none", "interior": "absorber"}}],
  "lights": [{{"type": "constant", "radiance": 1}}]
}}"#,
        path = table.display().to_string()
    );
    let desc = parse_json(&json).unwrap();
    let base = std::env::temp_dir();
    let settings = RenderSettings {
        spp: 16384,
        seed: 3,
        sampler: SamplerKind::Independent,
        time_budget: None,
        progress: false,
    };
    let passes = 32;
    let spectral = render_spectral_media(&desc, &base, &settings, passes).unwrap();
    let rgb = render(&Scene::build(&desc, &base).unwrap(), &settings).unwrap();
    std::fs::remove_file(&table).unwrap();
    assert_eq!(spectral.spp, 16384);

    let exact = band_average(|l| (-tau(l)).exp());
    let tau_rgb = band_average(tau);
    // What 32 equal-weight strata make of the band average: the passes' quadrature.
    let strata = rgb_band_strata(passes as usize);
    let quadrature: [f64; 3] = std::array::from_fn(|c| {
        strata.iter().map(|s| (-tau(s[c])).exp()).sum::<f64>() / passes as f64
    });
    let mean = |out: &microscatter_render::render::RenderOutput| -> ([f64; 3], [f64; 3]) {
        let b = out.film.bounds();
        let n = (b.width * b.height) as f64;
        let (mut m, mut se2) = ([0.0; 3], [0.0; 3]);
        for y in 0..b.height {
            for x in 0..b.width {
                let (v, e) = (out.film.mean(x, y), out.film.standard_error(x, y));
                for c in 0..3 {
                    m[c] += v[c] / n;
                    se2[c] += e[c] * e[c] / (n * n);
                }
            }
        }
        (m, se2.map(f64::sqrt))
    };
    let (s_mean, s_se) = mean(&spectral);
    let (r_mean, r_se) = mean(&rgb);
    for c in 0..3 {
        let rgb_exact = (-tau_rgb[c]).exp();
        println!(
            "channel {c}: spectral {:.5} +- {:.5} (exact {:.5}, 32 strata {:.5}); rgb {:.5} +- {:.5} (exact {rgb_exact:.5})",
            s_mean[c], s_se[c], exact[c], quadrature[c], r_mean[c], r_se[c]
        );
        // The strata resolve the band average to 0.3 %.
        assert!(
            (quadrature[c] / exact[c] - 1.0).abs() < 3e-3,
            "channel {c}: {} against {}",
            quadrature[c],
            exact[c]
        );
        // Each render within 5 standard errors of its closed form (plus the strata's
        // own quadrature error for the spectral one).
        assert!(
            (s_mean[c] - exact[c]).abs() <= 5.0 * s_se[c] + (quadrature[c] - exact[c]).abs(),
            "channel {c}: spectral {} +- {} against {}",
            s_mean[c],
            s_se[c],
            exact[c]
        );
        assert!(
            (r_mean[c] - rgb_exact).abs() <= 5.0 * r_se[c],
            "channel {c}: rgb {} +- {} against {rgb_exact}",
            r_mean[c],
            r_se[c]
        );
        // And the two differ by far more than the noise: the test can tell them apart
        // (by 7 % in red and blue to 14 % in green).
        assert!(
            (exact[c] - rgb_exact).abs() > 10.0 * (s_se[c] + r_se[c]),
            "channel {c}: spectral {} and rgb {rgb_exact} too close for this test",
            exact[c]
        );
    }
}
