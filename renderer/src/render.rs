//! Rendering an image: tiles in parallel, passes of samples, budgets and progress.
//!
//! # Determinism
//! Sample `s` of pixel `(x, y)` draws every random number from its own sampler: with
//! the `independent` sampler a PCG32 stream seeded by `(seed, s)` with the pixel index
//! as the stream selector; with `sobol` the `s`-th Owen-scrambled Sobol' point of the
//! pixel's stream (seeded by `seed` and the pixel). Either way its value does not
//! depend on which thread renders it or in what order. Each tile's film
//! accumulates its pixels' samples in sample order and tiles own disjoint pixels, so
//! the image is bitwise identical for any thread count.
//!
//! # Budgets
//! Samples are taken in passes over the whole image (1, 1, 2, 4, ... samples per pixel,
//! at most 16 per pass). With a time budget the render stops after the pass during
//! which the budget ran out, so every pixel has the same sample count and the result
//! is the deterministic image of that many samples.

use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};
use microscatter::sampling::{OwenSobol, Pcg32, Uniform};
use rayon::prelude::*;

use crate::film::{Film, PixelBounds};
use crate::geometry::Ray;
use crate::integrators::{path, volpath, volpath_reference, PathStats};
use crate::scene::{IntegratorDescription, PathSettings, SamplerKind, Scene};
use crate::spectrum::Spectrum;

/// Tile edge in pixels.
pub const TILE_SIZE: u32 = 16;

/// How long and with what to render.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderSettings {
    /// Samples per pixel (the upper bound when `time_budget` is set).
    pub spp: u32,
    /// Seed of every random number.
    pub seed: u64,
    /// How each pixel's samples are placed.
    pub sampler: SamplerKind,
    /// Stop after the pass during which this much time has passed.
    pub time_budget: Option<Duration>,
    /// Show a progress bar on standard error.
    pub progress: bool,
}

/// A finished render.
#[derive(Debug, Clone)]
pub struct RenderOutput {
    /// The image (mean and standard error per pixel).
    pub film: Film,
    /// Samples per pixel taken.
    pub spp: u32,
    /// Wall-clock seconds of the sampling (scene loading excluded).
    pub seconds: f64,
    /// Rays traced.
    pub stats: PathStats,
}

impl RenderOutput {
    /// Camera paths per second of wall-clock time.
    pub fn paths_per_second(&self) -> f64 {
        let b = self.film.bounds();
        b.width as f64 * b.height as f64 * self.spp as f64 / self.seconds
    }
}

/// Why a render could not start.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderError(pub String);

impl std::fmt::Display for RenderError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for RenderError {}

/// The seed of sample `s` (SplitMix64 finaliser of seed and sample index, so nearby
/// seeds and samples give unrelated streams).
fn sample_seed(seed: u64, s: u32) -> u64 {
    let mut z = seed
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(s as u64)
        .wrapping_add(0x632B_E59B_D9B4_E019);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The tiles covering a `width x height` image, in row-major order.
fn tiles(width: u32, height: u32) -> Vec<PixelBounds> {
    let mut out = Vec::new();
    for y0 in (0..height).step_by(TILE_SIZE as usize) {
        for x0 in (0..width).step_by(TILE_SIZE as usize) {
            out.push(PixelBounds {
                x0,
                y0,
                width: TILE_SIZE.min(width - x0),
                height: TILE_SIZE.min(height - y0),
            });
        }
    }
    out
}

/// The uniform numbers of one camera sample.
pub enum PixelSampler {
    Independent(Pcg32),
    Sobol(OwenSobol),
}

impl PixelSampler {
    /// Sample `s` of pixel number `pixel` of a render seeded by `seed`.
    pub fn new(kind: SamplerKind, seed: u64, pixel: u64, s: u32) -> PixelSampler {
        match kind {
            SamplerKind::Independent => {
                PixelSampler::Independent(Pcg32::new(sample_seed(seed, s), pixel))
            }
            SamplerKind::Sobol => PixelSampler::Sobol(OwenSobol::new(seed, pixel, s)),
        }
    }
}

impl Uniform for PixelSampler {
    #[inline]
    fn next_f64(&mut self) -> f64 {
        match self {
            PixelSampler::Independent(r) => r.next_f64(),
            PixelSampler::Sobol(s) => s.next_f64(),
        }
    }

    #[inline]
    fn next_2d(&mut self) -> [f64; 2] {
        match self {
            PixelSampler::Independent(r) => r.next_2d(),
            PixelSampler::Sobol(s) => s.next_2d(),
        }
    }
}

/// An integrator's estimator of the radiance along a camera ray.
type Estimator = fn(&Scene, &PathSettings, Ray, &mut PixelSampler, &mut PathStats) -> Spectrum;

/// Render `desc` with its `table` media transported spectrally: `passes` renders, pass
/// `s` with every table medium's coefficients and phase function at one wavelength per
/// channel, the `s`-th of `passes` equal-weight strata of the channel's band
/// ([`microscatter::colorimetry::rgb_band_strata`]), each with `ceil(spp / passes)`
/// samples per pixel and its own seed, their samples pooled into one film. Each channel
/// is then the band average of the light transported at each wavelength, where an RGB
/// render transports the band-averaged coefficients (the difference the advisor's
/// colour criterion estimates, `microscatter::advisor`). Surfaces, lights and media
/// given in RGB are the same at every wavelength of their channel. The film records
/// `passes x ceil(spp / passes)` samples per pixel.
pub fn render_spectral_media(
    desc: &crate::scene::SceneDescription,
    base_dir: &std::path::Path,
    settings: &RenderSettings,
    passes: u32,
) -> Result<RenderOutput, RenderError> {
    if passes == 0 {
        return Err(RenderError("spectral passes: 0 must be at least 1".into()));
    }
    if settings.time_budget.is_some() {
        return Err(RenderError(
            "a time budget cannot be split over the passes of a spectral render; give spp".into(),
        ));
    }
    let spp = settings.spp.div_ceil(passes).max(1);
    let mut total: Option<RenderOutput> = None;
    for (s, wavelengths) in microscatter::colorimetry::rgb_band_strata(passes as usize)
        .into_iter()
        .enumerate()
    {
        let scene = Scene::build_at(desc, base_dir, Some(wavelengths))
            .map_err(|e| RenderError(e.to_string()))?;
        let pass = render(
            &scene,
            &RenderSettings {
                spp,
                // Passes far apart in seed space (PCG32 streams and Sobol' scrambles
                // are derived from the seed).
                seed: settings
                    .seed
                    .wrapping_add((s as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)),
                ..settings.clone()
            },
        )?;
        match &mut total {
            None => total = Some(pass),
            Some(t) => {
                t.film.accumulate(&pass.film);
                t.spp += pass.spp;
                t.seconds += pass.seconds;
                t.stats += pass.stats;
            }
        }
    }
    Ok(total.expect("at least one pass"))
}

/// Render `scene` on the current rayon thread pool.
pub fn render(scene: &Scene, settings: &RenderSettings) -> Result<RenderOutput, RenderError> {
    let (estimator, path_settings): (Estimator, &PathSettings) = match &scene.integrator {
        IntegratorDescription::Path(s) => (path::radiance, s),
        IntegratorDescription::Volpath(s) | IntegratorDescription::Volpathmis(s) => {
            (volpath::radiance, s)
        }
        IntegratorDescription::VolpathReference(s) => (volpath_reference::radiance, s),
        IntegratorDescription::Dipole(s)
        | IntegratorDescription::BetterDipole(s)
        | IntegratorDescription::DirectionalDipole(s) => (path::radiance, s),
    };
    if settings.spp == 0 {
        return Err(RenderError("spp: 0 must be at least 1".into()));
    }
    let (width, height) = (scene.camera.width(), scene.camera.height());
    let mut tile_films: Vec<(Film, PathStats)> = tiles(width, height)
        .into_iter()
        .map(|b| (Film::new(b), PathStats::default()))
        .collect();

    let bar = if settings.progress {
        let bar = ProgressBar::new(settings.spp as u64 * width as u64 * height as u64);
        bar.set_style(
            ProgressStyle::with_template(
                "{spinner} render [{elapsed_precise}] {wide_bar} {percent}% ({msg}) ETA {eta}",
            )
            .expect("valid template"),
        );
        bar
    } else {
        ProgressBar::hidden()
    };

    let start = Instant::now();
    let mut done = 0u32;
    let mut pass = 0u32;
    while done < settings.spp {
        // 1, 1, 2, 4, 8, 16, 16, ... samples per pixel.
        let size = if pass == 0 {
            1
        } else {
            (1u32 << (pass - 1).min(4)).min(16)
        };
        let count = size.min(settings.spp - done);
        let first = done;
        tile_films.par_iter_mut().for_each(|(film, stats)| {
            let b = film.bounds();
            for y in b.y0..b.y0 + b.height {
                for x in b.x0..b.x0 + b.width {
                    let pixel = y as u64 * width as u64 + x as u64;
                    for s in first..first + count {
                        let mut rng = PixelSampler::new(settings.sampler, settings.seed, pixel, s);
                        let [jx, jy] = rng.next_2d();
                        let lens = rng.next_2d();
                        let ray = scene
                            .camera
                            .generate_ray(x as f64 + jx, y as f64 + jy, lens);
                        let l = estimator(scene, path_settings, ray, &mut rng, stats);
                        film.add_sample(x, y, l.to_rgb());
                    }
                }
            }
            bar.inc(b.width as u64 * b.height as u64 * count as u64);
        });
        done += count;
        bar.set_message(format!("{done}/{} spp", settings.spp));
        if let Some(budget) = settings.time_budget {
            if start.elapsed() >= budget {
                break;
            }
        }
        pass += 1;
    }
    let seconds = start.elapsed().as_secs_f64();
    bar.finish_and_clear();

    let mut film = Film::full(width, height);
    let mut stats = PathStats::default();
    for (tile, s) in &tile_films {
        film.merge_tile(tile);
        stats += *s;
    }
    Ok(RenderOutput {
        film,
        spp: done,
        seconds,
        stats,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiles_cover_the_image_once() {
        let t = tiles(37, 20);
        let area: u32 = t.iter().map(|b| b.width * b.height).sum();
        assert_eq!(area, 37 * 20);
        assert!(t
            .iter()
            .all(|b| b.x0 + b.width <= 37 && b.y0 + b.height <= 20));
    }

    #[test]
    fn sample_seeds_differ() {
        let mut seen = std::collections::HashSet::new();
        for seed in 0..4 {
            for s in 0..256 {
                assert!(seen.insert(sample_seed(seed, s)));
            }
        }
    }
}
