//! Choosing one light in proportion to its power, or to a balance of power and the
//! irradiance it gives the scene ([`LightSampler::balanced`], what scenes use).
//!
//! Next-event estimation samples one light per vertex; choosing it with probability
//! `p_i = Phi_i / sum Phi` (pbrt-v4 section 12.6.2, `PowerLightSampler`) spends the
//! samples where the light is. `Phi` is [`Light::power`], luminance-weighted, so call
//! [`Light::preprocess`] on infinite lights first.
//!
//! The choice inverts the discrete CDF by binary search (`O(log n)`; pbrt-v4 uses an
//! alias table, `O(1)`, but its rounding can leave a zero-weight slot with a non-zero
//! chance, and the integrator's light count makes the search cheap). Lights whose power
//! is zero (or not finite) are never chosen; if no light has positive power the choice
//! falls back to uniform over all lights, so a scene of black lights still renders
//! (black).
//!
//! # Balanced
//!
//! Power alone misjudges infinite lights: a constant sky's power is `4 pi^2 r^2 L` over
//! the scene's bounding sphere, so in a scene 1000 units across lit by a sky and a
//! softbox the sky takes 92 % of the choices although the softbox gives a surface
//! facing it 30 % of its light (`renderer/scenes/translucent_hg.json`); a softbox sample
//! then weighs 12 times its share. Estimators that make one or two light choices per
//! path (the diffusion integrators) feel this directly. [`LightSampler::balanced`]
//! chooses with `p_i = (P_i + E_i) / 2`, `P_i` the power share and `E_i` the share of
//! each light's *largest irradiance at the scene's centre*: `max_n int L_i max(0, n .
//! w) dw` over 26 receiver normals `n` (the axes, the face and the body diagonals),
//! the integral by the light's own `sample_li` on an 8 x 8 grid (`pi L` for a constant
//! sky, `L Omega` for a small area light, `I / d^2` for a point light, `E` for a
//! directional light; no visibility). Half of the power share is kept, so no light
//! with power is ever chosen less than half as often as by power alone (its variance
//! at most doubles), and the choice stays deterministic.

use super::Light;

/// A discrete distribution over lights, proportional to their power.
#[derive(Debug, Clone, PartialEq)]
pub struct LightSampler {
    /// Probability of each light.
    pmf: Vec<f64>,
    /// `cdf[i] = sum_{j < i} pmf_j`, normalised so that `cdf[n] = 1` exactly.
    cdf: Vec<f64>,
    /// The last light with a non-zero probability (for `u` rounding to the top).
    last_positive: usize,
}

impl LightSampler {
    /// The distribution over `lights` by [`Light::power`].
    pub fn new(lights: &[Light]) -> LightSampler {
        LightSampler::from_weights(
            lights
                .iter()
                .map(|l| {
                    let p = l.power();
                    if p.is_finite() && p > 0.0 {
                        p
                    } else {
                        0.0
                    }
                })
                .collect(),
        )
    }

    /// The distribution `(power share + irradiance share) / 2` of the [module
    /// docs](self), the irradiance estimated at `center` (call [`Light::preprocess`]
    /// first).
    pub fn balanced(lights: &[Light], center: glam::DVec3) -> LightSampler {
        let power = LightSampler::new(lights);
        let irradiance: Vec<f64> = lights
            .iter()
            .map(|l| largest_irradiance(l, center))
            .collect();
        let total: f64 = irradiance.iter().sum();
        if total <= 0.0 || !total.is_finite() {
            return power;
        }
        let weights: Vec<f64> = (0..lights.len())
            .map(|i| {
                if power.pmf[i] > 0.0 {
                    0.5 * power.pmf[i] + 0.5 * irradiance[i] / total
                } else {
                    0.0
                }
            })
            .collect();
        LightSampler::from_weights(weights)
    }

    fn from_weights(mut weights: Vec<f64>) -> LightSampler {
        if weights.iter().all(|&w| w == 0.0) {
            weights.iter_mut().for_each(|w| *w = 1.0);
        }
        let mut cdf = Vec::with_capacity(weights.len() + 1);
        cdf.push(0.0);
        let mut sum = 0.0;
        for &w in &weights {
            sum += w;
            cdf.push(sum);
        }
        let pmf = weights.iter().map(|w| w / sum).collect();
        cdf.iter_mut().for_each(|c| *c /= sum);
        let last_positive = weights.iter().rposition(|&w| w > 0.0).unwrap_or(0);
        LightSampler {
            pmf,
            cdf,
            last_positive,
        }
    }

    /// The number of lights.
    pub fn len(&self) -> usize {
        self.pmf.len()
    }

    /// Whether there are no lights.
    pub fn is_empty(&self) -> bool {
        self.pmf.is_empty()
    }

    /// A light index and its probability, from a uniform `u` in `[0, 1)`; `None` if
    /// there are no lights.
    pub fn sample(&self, u: f64) -> Option<(usize, f64)> {
        if self.pmf.is_empty() {
            return None;
        }
        let u = if u >= 0.0 { u } else { 0.0 };
        // The first light whose CDF interval (cdf[i], cdf[i + 1]] lies above u: never one
        // of zero width.
        let i = self.cdf[1..]
            .partition_point(|&c| c <= u)
            .min(self.last_positive);
        Some((i, self.pmf[i]))
    }

    /// A light for next-event estimation, its probability and the two uniforms for its
    /// point, from one 2-D draw of `rng` whatever is done with it (so every
    /// integrator's light choice consumes the same request).
    ///
    /// The first number chooses the light and is then rescaled to `[0, 1)` within the
    /// light's CDF interval, `(u_0 - cdf_i) / pmf_i`, to serve as the point's first
    /// coordinate: given the light it is uniform and independent of `u_1`, and a
    /// stratified pair stays stratified over each light (a quad of two triangles
    /// receives half of a (0, 2)-net each, not two random halves), which is what a
    /// low-discrepancy sampler needs.
    #[inline]
    pub fn pick(
        &self,
        rng: &mut impl microscatter::sampling::Uniform,
    ) -> Option<(usize, f64, [f64; 2])> {
        let [u0, u1] = rng.next_2d();
        self.sample(u0).map(|(i, pick)| {
            let (lo, width) = (self.cdf[i], self.cdf[i + 1] - self.cdf[i]);
            let r = if width > 0.0 {
                ((u0 - lo) / width).clamp(0.0, ONE_MINUS_EPSILON)
            } else {
                0.0
            };
            (i, pick, [r, u1])
        })
    }

    /// The probability of choosing light `index` (0 for indices out of range).
    pub fn pmf(&self, index: usize) -> f64 {
        self.pmf.get(index).copied().unwrap_or(0.0)
    }
}

/// The largest `f64` below 1.
const ONE_MINUS_EPSILON: f64 = 1.0 - f64::EPSILON / 2.0;

/// `max_n int L max(0, n . w) dw` at `x` over 26 receiver normals, by the light's own
/// `sample_li` on an 8 x 8 grid (luminance; no visibility).
fn largest_irradiance(light: &Light, x: glam::DVec3) -> f64 {
    let samples: Vec<(glam::DVec3, f64)> = (0..64)
        .filter_map(|k| {
            let u = [((k % 8) as f64 + 0.5) / 8.0, ((k / 8) as f64 + 0.5) / 8.0];
            let s = light.sample_li(x, u)?;
            let v = s.radiance.luminance() / s.pdf;
            (s.pdf > 0.0 && v.is_finite() && v > 0.0).then_some((s.wi, v / 64.0))
        })
        .collect();
    let mut best: f64 = 0.0;
    for a in -1i32..=1 {
        for b in -1i32..=1 {
            for c in -1i32..=1 {
                if (a, b, c) == (0, 0, 0) {
                    continue;
                }
                let n = glam::DVec3::new(a as f64, b as f64, c as f64).normalize();
                let e: f64 = samples.iter().map(|(w, v)| v * n.dot(*w).max(0.0)).sum();
                best = best.max(e);
            }
        }
    }
    best
}
