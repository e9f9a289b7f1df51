//! Phase functions with one lobe per colour channel.
//!
//! A medium made of particles scatters each wavelength with its own phase function
//! (milk's Mie lobe has `g` = 0.85 in red and 0.88 in blue). [`MediumPhase`] holds one
//! phase function per channel of [`Spectrum`]; a grey phase function (the same in every
//! channel) is stored once and costs nothing extra.
//!
//! **Sampling** draws from the equal mixture of the channels' lobes,
//! `pdf(w) = (1/3) sum_c p_c(w)`, by picking a channel uniformly and sampling its lobe
//! exactly; the weight is `p_c(w) / pdf(w)` per channel (one-sample MIS over the channels
//! with the balance heuristic, as Mitsuba's `volpathmis` does for distances). The mixture
//! is fixed, not weighted by the path's throughput, so that `pdf` is a function of the
//! direction alone and next-event estimation can weight against it. For a grey phase
//! function the weight is exactly 1.
//!
//! **Convention** (the library's, [`microscatter::phase`]): directions are propagation
//! directions, `cos theta = incident . scattered`, `+1` forward.

use glam::DVec3;
use microscatter::phase::{scatter_direction, HenyeyGreenstein, PhaseFunction, TabulatedPhase};

use crate::spectrum::Spectrum;

/// The lobes of a [`MediumPhase`].
#[derive(Debug, Clone, PartialEq)]
enum Lobes {
    /// Uniform over the sphere.
    Isotropic,
    /// The same Henyey-Greenstein lobe in every channel.
    GreyHg(HenyeyGreenstein),
    /// One Henyey-Greenstein lobe per channel.
    Hg([HenyeyGreenstein; 3]),
    /// One tabulated lobe per channel (e.g. the RGB band averages of a Mie table).
    Tabulated(Box<[TabulatedPhase; 3]>),
}

/// A phase function per colour channel (see the [module docs](self)).
#[derive(Debug, Clone, PartialEq)]
pub struct MediumPhase {
    lobes: Lobes,
}

/// A sampled scattering direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseScatter {
    /// The scattered propagation direction (unit).
    pub direction: DVec3,
    /// `p_c / pdf` per channel: what the path throughput is multiplied by.
    pub weight: Spectrum,
    /// The mixture density the direction was drawn with, per steradian.
    pub pdf: f64,
}

const INV_FOUR_PI: f64 = 0.25 * std::f64::consts::FRAC_1_PI;

impl MediumPhase {
    /// Isotropic scattering.
    pub const ISOTROPIC: MediumPhase = MediumPhase {
        lobes: Lobes::Isotropic,
    };

    /// Henyey-Greenstein with mean cosine `g[c]` in channel `c`; `g` must be finite
    /// and in `(-1, 1)`.
    pub fn hg(g: [f64; 3]) -> Result<MediumPhase, String> {
        let lobe = |c: usize| {
            HenyeyGreenstein::new(g[c]).map_err(|e| format!("g = {} (channel {c}): {e}", g[c]))
        };
        let lobes = [lobe(0)?, lobe(1)?, lobe(2)?];
        Ok(MediumPhase {
            lobes: if g[0] == g[1] && g[1] == g[2] {
                if g[0] == 0.0 {
                    Lobes::Isotropic
                } else {
                    Lobes::GreyHg(lobes[0])
                }
            } else {
                Lobes::Hg(lobes)
            },
        })
    }

    /// One tabulated phase function per channel.
    pub fn tabulated(lobes: [TabulatedPhase; 3]) -> MediumPhase {
        MediumPhase {
            lobes: Lobes::Tabulated(Box::new(lobes)),
        }
    }

    /// Whether every channel has the same lobe (the sampling weight is then 1).
    pub fn is_grey(&self) -> bool {
        matches!(self.lobes, Lobes::Isotropic | Lobes::GreyHg(_))
    }

    /// The mean cosine of each channel's lobe.
    pub fn mean_cosine(&self) -> [f64; 3] {
        match &self.lobes {
            Lobes::Isotropic => [0.0; 3],
            Lobes::GreyHg(p) => [p.g(); 3],
            Lobes::Hg(p) => p.map(|p| p.g()),
            Lobes::Tabulated(p) => [0, 1, 2].map(|c| p[c].mean_cosine()),
        }
    }

    /// The phase function of each channel at scattering angle `cos_theta`, per
    /// steradian.
    #[inline]
    pub fn eval(&self, cos_theta: f64) -> Spectrum {
        match &self.lobes {
            Lobes::Isotropic => Spectrum::splat(INV_FOUR_PI),
            Lobes::GreyHg(p) => Spectrum::splat(p.eval(cos_theta)),
            Lobes::Hg(p) => Spectrum(p.map(|p| p.eval(cos_theta))),
            Lobes::Tabulated(p) => Spectrum([0, 1, 2].map(|c| p[c].eval(cos_theta))),
        }
    }

    /// The density [`MediumPhase::sample`] draws `cos_theta` with, per steradian: the
    /// average of the channels' lobes.
    #[inline]
    pub fn pdf(&self, cos_theta: f64) -> f64 {
        match &self.lobes {
            Lobes::Isotropic => INV_FOUR_PI,
            Lobes::GreyHg(p) => p.pdf(cos_theta),
            _ => self.eval(cos_theta).average(),
        }
    }

    /// A scattered direction for light propagating along `incident` (unit), from a
    /// channel pick `u_channel` and two uniforms `u`, all in `[0, 1)`.
    pub fn sample(&self, incident: DVec3, u_channel: f64, u: [f64; 2]) -> PhaseScatter {
        let (cos_theta, phi) = match &self.lobes {
            Lobes::Isotropic => {
                let cos_theta = 1.0 - 2.0 * u[0];
                (cos_theta, std::f64::consts::TAU * u[1])
            }
            Lobes::GreyHg(p) => {
                let s = p.sample(u);
                (s.cos_theta, s.phi)
            }
            Lobes::Hg(p) => {
                let s = p[channel(u_channel)].sample(u);
                (s.cos_theta, s.phi)
            }
            Lobes::Tabulated(p) => {
                let s = p[channel(u_channel)].sample(u);
                (s.cos_theta, s.phi)
            }
        };
        let direction = scatter_direction(incident, cos_theta, phi);
        if self.is_grey() {
            let pdf = self.pdf(cos_theta);
            return PhaseScatter {
                direction,
                weight: Spectrum::ONE,
                pdf,
            };
        }
        let value = self.eval(cos_theta);
        let pdf = value.average();
        PhaseScatter {
            direction,
            weight: value / pdf,
            pdf,
        }
    }
}

impl MediumPhase {
    /// The density of [`MediumPhase::sample_hero`] for a path whose channel density
    /// ratios are `ratios` (mean 1): `<r_k p_k(cos theta)>`, the one-sample-MIS density
    /// over hero channels. For a grey phase function it is the phase function.
    #[inline]
    pub fn pdf_hero(&self, cos_theta: f64, ratios: Spectrum) -> f64 {
        if self.is_grey() {
            return self.pdf(cos_theta);
        }
        (ratios * self.eval(cos_theta)).average()
    }

    /// A scattered direction drawn from the lobe of the path's hero channel, as a step
    /// of path-level spectral MIS (see `Homogeneous::sample_hero`): `ratios` is updated
    /// with the lobes' values and renormalised to mean 1, the weight is
    /// `p_c / <r p>` and `pdf` is [`MediumPhase::pdf_hero`] before the update. Per-event
    /// mixing ([`MediumPhase::sample`]) lets the channel ratios drift over hundreds of
    /// events in milk (its red and blue lobes differ); this keeps the product of the
    /// weights along a path at `P_c / <P>`, at most 3.
    pub fn sample_hero(
        &self,
        incident: DVec3,
        hero: usize,
        ratios: &mut Spectrum,
        u: [f64; 2],
    ) -> PhaseScatter {
        if self.is_grey() {
            return self.sample(incident, 0.0, u);
        }
        let (cos_theta, phi) = match &self.lobes {
            Lobes::Hg(p) => {
                let s = p[hero].sample(u);
                (s.cos_theta, s.phi)
            }
            Lobes::Tabulated(p) => {
                let s = p[hero].sample(u);
                (s.cos_theta, s.phi)
            }
            Lobes::Isotropic | Lobes::GreyHg(_) => unreachable!("grey lobes return above"),
        };
        let direction = scatter_direction(incident, cos_theta, phi);
        let value = self.eval(cos_theta);
        let pdf = (*ratios * value).average();
        if !(pdf.is_finite() && pdf > 0.0) {
            return PhaseScatter {
                direction,
                weight: Spectrum::ZERO,
                pdf: 0.0,
            };
        }
        *ratios = *ratios * value / pdf;
        PhaseScatter {
            direction,
            weight: value / pdf,
            pdf,
        }
    }
}

/// The channel a uniform picks, equal odds.
#[inline]
fn channel(u: f64) -> usize {
    ((u * 3.0) as usize).min(2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grey_hg_is_stored_once_and_weights_are_one() {
        let p = MediumPhase::hg([0.5; 3]).unwrap();
        assert!(p.is_grey());
        let s = p.sample(DVec3::Z, 0.7, [0.3, 0.6]);
        assert_eq!(s.weight, Spectrum::ONE);
        assert!((s.pdf - p.eval(s.direction.z)[0]).abs() < 1e-12 * s.pdf);
        assert_eq!(MediumPhase::hg([0.0; 3]).unwrap(), MediumPhase::ISOTROPIC);
    }

    #[test]
    fn chromatic_weights_are_each_lobe_over_the_mixture() {
        let p = MediumPhase::hg([0.2, 0.5, 0.8]).unwrap();
        let s = p.sample(DVec3::X, 0.9, [0.1, 0.2]);
        let v = p.eval(s.direction.x);
        for c in 0..3 {
            assert!((s.weight[c] - v[c] / s.pdf).abs() < 1e-12 * s.weight[c]);
        }
        assert!((s.pdf - p.pdf(s.direction.x)).abs() < 1e-12 * s.pdf);
    }

    #[test]
    fn invalid_g_names_the_channel() {
        let e = MediumPhase::hg([0.2, 1.0, 0.1]).unwrap_err();
        assert!(e.contains("channel 1"), "{e}");
    }
}
