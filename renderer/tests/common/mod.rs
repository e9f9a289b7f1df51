//! Helpers shared by the render tests: build a scene from JSON, render it, and compare
//! films by their own standard errors.
#![allow(dead_code)] // each test file uses a subset

use std::path::Path;

use microscatter_render::film::Film;
use microscatter_render::render::{render, RenderSettings};
use microscatter_render::scene::{parse_json, SamplerKind, Scene};

/// Parse and build `json` (relative paths against the working directory); panics with
/// the error and the scene.
pub fn build(json: &str) -> Scene {
    let desc = parse_json(json).unwrap_or_else(|e| panic!("{e}\n{json}"));
    Scene::build(&desc, Path::new(".")).unwrap_or_else(|e| panic!("{e}\n{json}"))
}

/// Render at `spp` with `seed` on the current thread pool, no progress bar; asserts
/// that no sample was NaN or infinite.
pub fn render_scene(scene: &Scene, spp: u32, seed: u64) -> Film {
    render_scene_with(scene, spp, seed, SamplerKind::Independent)
}

/// [`render_scene`] with the sampler `sampler`.
pub fn render_scene_with(scene: &Scene, spp: u32, seed: u64, sampler: SamplerKind) -> Film {
    let film = render(
        scene,
        &RenderSettings {
            spp,
            seed,
            sampler,
            time_budget: None,
            progress: false,
        },
    )
    .unwrap()
    .film;
    assert_eq!(film.non_finite_samples(), 0, "non-finite samples");
    film
}

/// Mean and standard error of the mean over `pixels`, by channel, treating pixel means
/// as independent samples of the same value.
pub fn block_mean(film: &Film, pixels: &[(u32, u32)]) -> ([f64; 3], [f64; 3]) {
    let mut mean = [0.0; 3];
    let mut var = [0.0; 3];
    for &(x, y) in pixels {
        let m = film.mean(x, y);
        let e = film.standard_error(x, y);
        for c in 0..3 {
            mean[c] += m[c];
            var[c] += e[c] * e[c];
        }
    }
    let n = pixels.len() as f64;
    (mean.map(|m| m / n), var.map(|v| v.sqrt() / n))
}

/// z-scores of the difference of two independent renders, per 4x4 block: their RMS is
/// ~1 if both estimate the same image and the standard errors are honest. Also
/// returns the number of z-scores.
pub fn block_z_rms(a: &Film, b: &Film) -> (f64, usize) {
    let bounds = a.bounds();
    let mut sum = 0.0;
    let mut n = 0;
    for by in (0..bounds.height).step_by(4) {
        for bx in (0..bounds.width).step_by(4) {
            let pixels: Vec<(u32, u32)> = (by..by + 4)
                .flat_map(|y| (bx..bx + 4).map(move |x| (x, y)))
                .collect();
            let (ma, ea) = block_mean(a, &pixels);
            let (mb, eb) = block_mean(b, &pixels);
            for c in 0..3 {
                let s = (ea[c] * ea[c] + eb[c] * eb[c]).sqrt();
                if s > 0.0 {
                    let z = (ma[c] - mb[c]) / s;
                    sum += z * z;
                    n += 1;
                }
            }
        }
    }
    ((sum / n as f64).sqrt(), n)
}

/// A medium table (the committed fog table's layout and 5 nm grid) of a purely
/// absorbing medium with `sigma_a(lambda)` per mm at its wavelengths, written to a
/// scratch file named after `tag`; with the grid and the coefficients (the renderer
/// interpolates them linearly, holding the ends). Its RGB coefficients are the band
/// averages, as `microscatter medium` writes them.
pub fn absorbing_table(
    tag: &str,
    sigma_a: impl Fn(f64) -> f64,
) -> (std::path::PathBuf, Vec<f64>, Vec<f64>) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let text = std::fs::read_to_string(root.join("tables/fog.json")).unwrap();
    let mut t: serde_json::Value = serde_json::from_str(&text).unwrap();
    let l: Vec<f64> = t["wavelengths_nm"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let sigma_a: Vec<f64> = l.iter().map(|&x| sigma_a(x)).collect();
    let zeros = vec![0.0; l.len()];
    for (key, values) in [
        ("sigma_s_per_mm", &zeros),
        ("sigma_a_per_mm", &sigma_a),
        ("sigma_t_per_mm", &sigma_a),
        ("g", &zeros),
        ("sigma_s_reduced_per_mm", &zeros),
        ("albedo", &zeros),
    ] {
        t[key] = serde_json::json!(values);
    }
    let band = microscatter::colorimetry::spectrum_to_rgb_bands(&l, &sigma_a);
    t["rgb"]["sigma_s_per_mm"] = serde_json::json!([0.0, 0.0, 0.0]);
    t["rgb"]["sigma_a_per_mm"] = serde_json::json!(band);
    t["rgb"]["sigma_t_per_mm"] = serde_json::json!(band);
    t["rgb"]["g"] = serde_json::json!([0.0, 0.0, 0.0]);
    t["rgb"]["sigma_s_reduced_per_mm"] = serde_json::json!([0.0, 0.0, 0.0]);
    t["rgb"]["albedo"] = serde_json::json!([0.0, 0.0, 0.0]);
    let path = std::env::temp_dir().join(format!(
        "microscatter-{tag}-{}-absorber.json",
        std::process::id()
    ));
    std::fs::write(&path, serde_json::to_string(&t).unwrap()).unwrap();
    (path, l, sigma_a)
}
