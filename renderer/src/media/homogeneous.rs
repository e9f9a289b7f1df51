//! A homogeneous medium with chromatic coefficients, sampled with spectral MIS.
//!
//! # Free-flight sampling without colour noise
//!
//! With `sigma_t` different per channel there is no single exponential distance
//! distribution that is proportional to every channel's transmittance. Sampling the
//! distance from one channel (pbrt-v3 style, Mitsuba's `volpath` in RGB) and weighting
//! the others by the ratio of their transmittance to the pdf is unbiased but gives
//! weights `e^{-(sigma_c - sigma_k) t}` that grow without bound: colour noise and
//! fireflies in dense media. Instead a channel `k` is picked with probability `w_k` and
//! `t ~ sigma_t,k e^{-sigma_t,k t}`, and the estimate uses the *mixture* density
//! (one-sample MIS with the balance heuristic over channels; Mitsuba's `volpathmis`,
//! Miller, Georgiev & Jarosz 2019):
//!
//! - scattering at `t < t_max`: `pdf(t) = sum_k w_k sigma_t,k e^{-sigma_t,k t}` and the
//!   throughput is multiplied by `sigma_s,c e^{-sigma_t,c t} / pdf(t)`;
//! - reaching the surface at `t_max`: `P = sum_k w_k e^{-sigma_t,k t_max}` and the
//!   throughput is multiplied by `e^{-sigma_t,c t_max} / P`.
//!
//! Every channel's weight is bounded by `1 / w_c` (times its albedo), so the estimate
//! never explodes; for a grey medium the weights are exactly the albedo and 1. The
//! channel probabilities `w` are proportional to the path throughput (so a channel that
//! carries no more energy is not sampled), with a uniform floor so every channel that
//! still carries energy keeps a non-zero probability.

use microscatter::sampling::Uniform;

use super::MediumEvent;
use crate::spectrum::Spectrum;

/// Constant coefficients, per scene unit.
#[derive(Debug, Clone, PartialEq)]
pub struct Homogeneous {
    sigma_s: Spectrum,
    sigma_t: Spectrum,
}

impl Homogeneous {
    /// From the scattering and absorption coefficients (per scene unit, non-negative
    /// and finite; the caller checks).
    pub fn new(sigma_s: Spectrum, sigma_a: Spectrum) -> Homogeneous {
        Homogeneous {
            sigma_s,
            sigma_t: sigma_s + sigma_a,
        }
    }

    /// The scattering coefficient.
    pub fn sigma_s(&self) -> Spectrum {
        self.sigma_s
    }

    /// The extinction coefficient.
    pub fn sigma_t(&self) -> Spectrum {
        self.sigma_t
    }

    /// The transmittance over a distance `t`.
    #[inline]
    pub fn transmittance(&self, t: f64) -> Spectrum {
        if t.is_infinite() {
            return self.sigma_t.map(|s| if s > 0.0 { 0.0 } else { 1.0 });
        }
        (self.sigma_t * -t).exp()
    }

    /// The density with which [`Homogeneous::sample`] draws a scattering distance `t`
    /// for a path of throughput `beta`: `sum_k w_k sigma_t,k e^{-sigma_t,k t}`.
    #[inline]
    pub fn free_flight_pdf(&self, t: f64, beta: Spectrum) -> f64 {
        dot(
            channel_probabilities(beta),
            self.sigma_t * self.transmittance(t),
        )
    }

    /// Sample where light travelling up to `t_max` (possibly infinite) interacts, for a
    /// path of throughput `beta` (see the [module docs](self)).
    pub fn sample(&self, t_max: f64, beta: Spectrum, rng: &mut impl Uniform) -> MediumEvent {
        let w = channel_probabilities(beta);
        let k = pick(w, rng.next_f64());
        let s = self.sigma_t[k];
        let u = rng.next_f64();
        let t = if s > 0.0 {
            -(1.0 - u).ln() / s
        } else {
            f64::INFINITY
        };
        if t < t_max {
            let tr = self.transmittance(t);
            let pdf = dot(w, self.sigma_t * tr);
            MediumEvent {
                scatter: Some(t),
                weight: if pdf > 0.0 {
                    self.sigma_s * tr / pdf
                } else {
                    Spectrum::ZERO
                },
            }
        } else {
            let tr = self.transmittance(t_max);
            let p = dot(w, tr);
            MediumEvent {
                scatter: None,
                weight: if p > 0.0 { tr / p } else { Spectrum::ZERO },
            }
        }
    }
}

impl Homogeneous {
    /// Sample a free flight up to `t_max` from the path's hero channel `hero`, as one
    /// step of path-level spectral MIS (the hero-wavelength estimator of Wilkie et al.
    /// 2014, in pbrt-v4's ratio form): `r[k]` holds `p_k(path) / <p(path)>`, the
    /// density the path so far would have had had channel `k` been the hero, over the
    /// average over channels. The distance is drawn from the hero's exponential; `r` is
    /// updated with this step's densities `p_k` (`sigma_t,k T_k` at a scattering event,
    /// `T_k` when passing) and renormalised to mean 1, and the returned weight is
    /// `f_c / <r p>`, `f_c` the step's contribution (`sigma_s,c T_c`, or `T_c`). The
    /// product of the weights along a path is then `F_c(path) / <p(path)>`, which is at
    /// most 3 times the albedo to the power of the number of events: colour noise stays
    /// bounded however many events the path has (the per-event mixture of
    /// [`Homogeneous::sample`] lets the channel ratios drift as a random walk, which
    /// shows as colour confetti in dense chromatic media such as milk).
    pub fn sample_hero(
        &self,
        t_max: f64,
        hero: usize,
        r: &mut Spectrum,
        rng: &mut impl Uniform,
    ) -> MediumEvent {
        let s = self.sigma_t[hero];
        let u = rng.next_f64();
        let t = if s > 0.0 {
            -(1.0 - u).ln() / s
        } else {
            f64::INFINITY
        };
        let (scatter, f, p) = if t < t_max {
            let tr = self.transmittance(t);
            (Some(t), self.sigma_s * tr, self.sigma_t * tr)
        } else {
            let tr = self.transmittance(t_max);
            (None, tr, tr)
        };
        let norm = (*r * p).average();
        if !(norm > 0.0 && norm.is_finite()) {
            return MediumEvent {
                scatter: None,
                weight: Spectrum::ZERO,
            };
        }
        *r = *r * p / norm;
        MediumEvent {
            scatter,
            weight: f / norm,
        }
    }
}

/// Channel probabilities proportional to `beta` (absolute values), mixed with a 1 %
/// uniform floor; uniform if `beta` is black.
#[inline]
pub(crate) fn channel_probabilities(beta: Spectrum) -> [f64; 3] {
    let b = beta.0.map(f64::abs);
    let sum = b[0] + b[1] + b[2];
    if !(sum.is_finite() && sum > 0.0) {
        return [1.0 / 3.0; 3];
    }
    const FLOOR: f64 = 0.01;
    b.map(|v| (1.0 - FLOOR) * v / sum + FLOOR / 3.0)
}

/// The channel a uniform `u` picks with probabilities `w`.
#[inline]
pub(crate) fn pick(w: [f64; 3], u: f64) -> usize {
    if u < w[0] {
        0
    } else if u < w[0] + w[1] {
        1
    } else {
        2
    }
}

#[inline]
pub(crate) fn dot(w: [f64; 3], s: Spectrum) -> f64 {
    w[0] * s[0] + w[1] * s[1] + w[2] * s[2]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hero_sampling_is_unbiased_per_channel_over_a_chain_of_events() {
        // E[prod weights * 1{k events then pass}] over uniformly chosen heroes equals the
        // exact per-channel path integral: for two flights in a row up to t_max, the
        // probability-weighted mean of passing twice is T_c(t_max)^2.
        let m = Homogeneous::new(Spectrum::rgb(0.3, 1.0, 2.5), Spectrum::rgb(0.05, 0.1, 0.4));
        let mut rng = microscatter::sampling::Pcg32::new(11, 12);
        let n = 400_000;
        let mut sum = Spectrum::ZERO;
        let mut max_weight: f64 = 0.0;
        for _ in 0..n {
            let hero = ((rng.next_f64() * 3.0) as usize).min(2);
            let mut r = Spectrum::ONE;
            let mut w = Spectrum::ONE;
            let mut passes = 0;
            for _ in 0..2 {
                let e = m.sample_hero(0.7, hero, &mut r, &mut rng);
                w *= e.weight;
                if e.scatter.is_none() {
                    passes += 1;
                }
            }
            max_weight = max_weight.max(w.max_value());
            assert!((r.average() - 1.0).abs() < 1e-12);
            if passes == 2 {
                sum += w;
            }
        }
        let mean = sum / n as f64;
        let exact = m.transmittance(0.7) * m.transmittance(0.7);
        for c in 0..3 {
            assert!(
                (mean[c] - exact[c]).abs() < 0.02 * exact[c],
                "{c}: {} vs {}",
                mean[c],
                exact[c]
            );
        }
        // Path-level MIS bounds every weight by 3 (times albedos <= 1).
        assert!(max_weight <= 3.0 + 1e-9, "{max_weight}");
    }

    #[test]
    fn grey_media_weigh_scattering_by_the_albedo() {
        let m = Homogeneous::new(Spectrum::splat(0.6), Spectrum::splat(0.4));
        let mut rng = microscatter::sampling::Pcg32::new(1, 2);
        for _ in 0..100 {
            let e = m.sample(2.0, Spectrum::ONE, &mut rng);
            match e.scatter {
                Some(t) => {
                    assert!(t < 2.0);
                    for c in 0..3 {
                        assert!((e.weight[c] - 0.6).abs() < 1e-12);
                    }
                }
                None => assert!((e.weight[0] - 1.0).abs() < 1e-12),
            }
        }
    }

    #[test]
    fn the_mean_weight_of_passing_is_the_transmittance() {
        // E[weight * 1{pass}] = e^{-sigma_c t_max} for every channel.
        let m = Homogeneous::new(Spectrum::rgb(0.2, 1.0, 3.0), Spectrum::rgb(0.1, 0.0, 0.5));
        let mut rng = microscatter::sampling::Pcg32::new(7, 3);
        let n = 200_000;
        let mut sum = Spectrum::ZERO;
        for _ in 0..n {
            let e = m.sample(1.0, Spectrum::rgb(1.0, 0.5, 0.2), &mut rng);
            if e.scatter.is_none() {
                sum += e.weight;
            }
        }
        let mean = sum / n as f64;
        let exact = m.transmittance(1.0);
        for c in 0..3 {
            // Bernoulli-like estimator: relative standard error below 1 % here.
            assert!(
                (mean[c] - exact[c]).abs() < 0.03 * exact[c],
                "{c}: {} vs {}",
                mean[c],
                exact[c]
            );
        }
    }
}
