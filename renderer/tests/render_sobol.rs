//! The `sobol` sampler (Owen-scrambled Sobol' points) in the renderer: unbiased on a
//! scene with a closed-form answer, less noisy than independent samples where the
//! integrand is smooth, deterministic across thread counts, and chosen by scene files.
//!
//! A low-discrepancy render's per-pixel sample variance over-states its error, so the
//! statistics here are over independent randomisations (one render per seed): the
//! spread of the per-seed results is an honest error of their mean (randomised
//! quasi-Monte Carlo; Owen 1997).

use std::f64::consts::PI;

use microscatter_render::scene::{parse_json, SamplerKind};

mod common;
use common::{build, render_scene_with};

const FURNACE: &str = r#"{
  "version": 1,
  "camera": {"type": "perspective", "eye": [0, 0, 4], "look_at": [0, 0, 0], "fov_deg": 40,
             "width": 32, "height": 32},
  "integrator": {"type": "path", "max_depth": -1, "rr_depth": 5},
  "sampler": {"type": "sobol", "spp": 16},
  "materials": {"grey": {"type": "diffuse", "reflectance": [0.5, 0.25, 0.8]}},
  "shapes": [{"type": "sphere", "radius": 1, "material": "grey"}],
  "lights": [{"type": "constant", "radiance": 1}]
}"#;

/// Mean and standard error of the mean of `values`.
fn mean_and_error(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// The furnace (a Lambertian sphere under uniform radiance returns its albedo) with
/// the sobol sampler: over 24 seeds, the mean of the centre pixels' average is the
/// albedo within 5 standard errors of the per-seed spread (Student t with 23 degrees
/// of freedom: a false failure has probability ~5e-5 per channel). Paths of every
/// length with Russian roulette: the later bounces use padded dimensions whose
/// meaning differs between samples, which must not bias the result.
#[test]
fn sobol_furnace_returns_the_albedo() {
    let scene = build(FURNACE);
    assert_eq!(scene.sampler.kind, SamplerKind::Sobol);
    let per_seed: Vec<[f64; 3]> = (0..24)
        .map(|seed| {
            let film = render_scene_with(&scene, 16, seed, SamplerKind::Sobol);
            let mut m = [0.0; 3];
            for y in 12..20 {
                for x in 12..20 {
                    let p = film.mean(x, y);
                    for c in 0..3 {
                        m[c] += p[c] / 64.0;
                    }
                }
            }
            m
        })
        .collect();
    for (c, albedo) in [0.5, 0.25, 0.8].into_iter().enumerate() {
        let (m, e) = mean_and_error(&per_seed.iter().map(|p| p[c]).collect::<Vec<_>>());
        assert!(
            (m - albedo).abs() < 5.0 * e + 1e-12,
            "channel {c}: {m} vs albedo {albedo} (stderr {e})"
        );
    }
}

/// A Lambertian floor under a square area light seen by a wide camera (8 x 8 pixels
/// over 0.4 x 0.4 of the floor), direct light only: the integrand is smooth in the
/// pixel position and in the light and BSDF samples, the case stratification is for.
/// Per pixel, the variance over 16 seeds of a 16-spp estimate; its mean over the
/// pixels with the sobol sampler is at most a quarter of the independent one (measured
/// ratio 7.3; 2.9 before the light choice reused its number for the point, which a
/// quad of two triangles needs to stay stratified; the variance estimates from 16
/// seeds carry ~35 % noise each, averaged over 64 pixels to ~5 %, so 4 separates the
/// two). The two means agree (within 5 combined standard errors of the seed spread).
#[test]
fn sobol_is_less_noisy_than_independent_samples_on_direct_light() {
    let json = r#"{
  "version": 1,
  "camera": {"type": "perspective", "eye": [0, 0, 0.9], "look_at": [0, 0, 0], "fov_deg": 25,
             "width": 8, "height": 8},
  "integrator": {"type": "path", "max_depth": 2},
  "materials": {"floor": {"type": "diffuse", "reflectance": 0.7},
                "black": {"type": "diffuse", "reflectance": 0}},
  "shapes": [
    {"type": "rectangle", "material": "floor", "transform": [{"scale": [5, 5, 1]}]},
    {"type": "rectangle", "material": "black", "emitter": {"type": "area", "radiance": 4},
     "transform": [{"scale": [0.5, 0.5, 1]}, {"rotate": {"axis": [1, 0, 0], "angle_deg": 180}},
                   {"translate": [0, 0, 1]}]}
  ]
}"#;
    let scene = build(json);
    let seeds = 16;
    let run = |kind: SamplerKind| -> (f64, f64, f64) {
        let films: Vec<Vec<[f64; 3]>> = (0..seeds)
            .map(|seed| render_scene_with(&scene, 16, seed, kind).pixels())
            .collect();
        let pixels = films[0].len();
        let mut var_sum = 0.0;
        let image_means: Vec<f64> = films
            .iter()
            .map(|f| f.iter().map(|p| p[0]).sum::<f64>() / pixels as f64)
            .collect();
        for k in 0..pixels {
            let v: Vec<f64> = films.iter().map(|f| f[k][0]).collect();
            let (_, e) = mean_and_error(&v);
            var_sum += e * e * seeds as f64;
        }
        let (m, e) = mean_and_error(&image_means);
        (var_sum / pixels as f64, m, e)
    };
    let (var_ind, m_ind, e_ind) = run(SamplerKind::Independent);
    let (var_sob, m_sob, e_sob) = run(SamplerKind::Sobol);
    assert!(
        var_sob < var_ind / 4.0,
        "sobol {var_sob} vs independent {var_ind}"
    );
    assert!(
        (m_sob - m_ind).abs() < 5.0 * (e_ind * e_ind + e_sob * e_sob).sqrt(),
        "means {m_sob} vs {m_ind}"
    );
    // Sanity: the image is the lit floor, of the order of rho E / pi ~ 0.7 * 4 * 0.5 / pi.
    assert!(m_ind > 0.1 && m_ind < 0.7 * 4.0 / PI, "{m_ind}");
}

/// Sobol renders are a pure function of scene and seed too: 1 and 2 threads agree
/// bit for bit.
#[test]
fn sobol_images_do_not_depend_on_the_thread_count() {
    let scene = build(FURNACE);
    let render_on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| render_scene_with(&scene, 4, 9, SamplerKind::Sobol))
    };
    assert_eq!(render_on(1).pixels(), render_on(2).pixels());
}

/// `sampler.type` in scene files: `independent` by default, `sobol` on request, and
/// anything else an error that names the value and the choices.
#[test]
fn scene_files_choose_the_sampler() {
    let with = |sampler: &str| {
        FURNACE.replace(
            r#""sampler": {"type": "sobol", "spp": 16},"#,
            &format!(r#""sampler": {sampler},"#),
        )
    };
    let kind = |json: &str| parse_json(json).unwrap().sampler.kind;
    assert_eq!(kind(&with(r#"{"spp": 4}"#)), SamplerKind::Independent);
    assert_eq!(kind(&with(r#"{"type": "sobol"}"#)), SamplerKind::Sobol);
    assert_eq!(
        kind(&with(r#"{"type": "independent"}"#)),
        SamplerKind::Independent
    );
    let err = parse_json(&with(r#"{"type": "halton"}"#))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("halton") && err.contains("sobol") && err.contains("independent"),
        "{err}"
    );
}
