//! Amplitude functions `S1(theta)`, `S2(theta)`, the Mueller matrix and the phase
//! function of one sphere.
//!
//! Conventions (Bohren & Huffman 1983, eqs. 4.74 and 3.16): `S1` is the amplitude
//! perpendicular to the scattering plane, `S2` parallel to it, unnormalised, so that
//! `S1(0) = S2(0) = sum (2n+1)/2 (a_n + b_n)` and `Re S(0) = x^2 Q_ext / 4` (optical
//! theorem). Angles are scattering angles `theta` from the forward direction; the
//! functions take `mu = cos theta`.

use num_complex::Complex64;

use super::series::MieSeries;

/// `S1` and `S2` at one scattering angle.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Amplitudes {
    pub s1: Complex64,
    pub s2: Complex64,
}

/// The amplitudes exactly forward (0 degrees) and backward (180 degrees).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForwardBackward {
    pub forward: Amplitudes,
    pub backward: Amplitudes,
}

/// The four independent elements of the Mueller (scattering) matrix of a sphere,
/// Bohren & Huffman eq. 3.16, unnormalised (units of `|S|^2`):
/// `S11 = (|S2|^2 + |S1|^2)/2`, `S12 = (|S2|^2 - |S1|^2)/2`, `S33 = Re(S2 S1*)`,
/// `S34 = Im(S2 S1*)`.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Mueller {
    pub s11: f64,
    pub s12: f64,
    pub s33: f64,
    pub s34: f64,
}

/// An angle that is not a scattering angle in `[0, 180]` degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AngleError {
    /// Position in the list.
    pub index: usize,
    pub value: f64,
}

impl std::fmt::Display for AngleError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "angle {} is {}: scattering angles are in degrees, from 0 to 180",
            self.index, self.value
        )
    }
}

impl std::error::Error for AngleError {}

/// `mu = cos theta` for angles in degrees, checked to lie in `[0, 180]`; 0 and 180 map
/// to exactly 1 and -1 (so the closed forms are used there).
pub fn angles_to_mu(angles_deg: &[f64]) -> Result<Vec<f64>, AngleError> {
    angles_deg
        .iter()
        .enumerate()
        .map(|(index, &value)| {
            if !(0.0..=180.0).contains(&value) {
                return Err(AngleError { index, value });
            }
            Ok(if value == 180.0 {
                -1.0
            } else {
                value.to_radians().cos()
            })
        })
        .collect()
}

impl Amplitudes {
    /// Mueller matrix elements from the amplitudes.
    pub fn mueller(&self) -> Mueller {
        let (i1, i2) = (self.s1.norm_sqr(), self.s2.norm_sqr());
        let cross = self.s2 * self.s1.conj();
        Mueller {
            s11: 0.5 * (i2 + i1),
            s12: 0.5 * (i2 - i1),
            s33: cross.re,
            s34: cross.im,
        }
    }
}

impl MieSeries {
    /// `S1`, `S2` at `mu = cos theta`, by the angular functions `pi_n`, `tau_n`
    /// (Bohren & Huffman eq. 4.47, upward recurrence, stable for `|mu| <= 1`).
    pub fn amplitudes(&self, mu: f64) -> Amplitudes {
        let mut out = [Amplitudes::default()];
        self.amplitudes_into(&[mu], &mut out);
        out[0]
    }

    /// `S1`, `S2` for many `mu = cos theta` at once (`out.len() == mu.len()`).
    ///
    /// The order loop is outside and the angle loop inside, so the inner loop has no
    /// dependency between iterations and compiles to vector instructions.
    pub fn amplitudes_into(&self, mu: &[f64], out: &mut [Amplitudes]) {
        assert_eq!(mu.len(), out.len(), "one output slot per angle");
        // Process angles in blocks that stay in L1 cache.
        const BLOCK: usize = 256;
        for (mu_block, out_block) in mu.chunks(BLOCK).zip(out.chunks_mut(BLOCK)) {
            self.amplitude_block(mu_block, out_block);
        }
        // Exactly forward and backward, pi_n and tau_n are +-n(n+1)/2; the closed forms
        // avoid the rounding the recurrence accumulates over N orders (~N eps).
        if mu.iter().any(|&m| m == 1.0 || m == -1.0) {
            let ends = self.forward_backward();
            for (m, o) in mu.iter().zip(out.iter_mut()) {
                if *m == 1.0 {
                    *o = ends.forward;
                } else if *m == -1.0 {
                    *o = ends.backward;
                }
            }
        }
    }

    /// `S(0) = sum (2n+1)/2 (a_n + b_n)` and
    /// `S1(180) = -S2(180) = sum (2n+1)/2 (-1)^(n+1) (a_n - b_n)` (Bohren & Huffman
    /// section 4.4.4).
    pub fn forward_backward(&self) -> ForwardBackward {
        let mut forward = Complex64::default();
        let mut backward = Complex64::default();
        let mut sign = 1.0;
        for (i, (a, b)) in self.coefficients().enumerate() {
            let half = i as f64 + 1.5; // (2n+1)/2
            forward += (a + b) * half;
            backward += (a - b) * (half * sign);
            sign = -sign;
        }
        ForwardBackward {
            forward: Amplitudes {
                s1: forward,
                s2: forward,
            },
            backward: Amplitudes {
                s1: backward,
                s2: -backward,
            },
        }
    }

    fn amplitude_block(&self, mu: &[f64], out: &mut [Amplitudes]) {
        let k = mu.len();
        // Structure of arrays: pi_{n-1}, pi_{n-2} and the four accumulators.
        let mut pi_1 = vec![0.0; k];
        let mut pi_2 = vec![0.0; k];
        let mut s1r = vec![0.0; k];
        let mut s1i = vec![0.0; k];
        let mut s2r = vec![0.0; k];
        let mut s2i = vec![0.0; k];
        for (i, (an, bn)) in self.coefficients().enumerate() {
            let n = (i + 1) as f64;
            let c = (2.0 * n + 1.0) / (n * (n + 1.0));
            let (ar, ai, br, bi) = (c * an.re, c * an.im, c * bn.re, c * bn.im);
            // pi_n = ((2n-1) mu pi_{n-1} - n pi_{n-2}) / (n-1); pi_1 = 1.
            let (p1, p2) = if i == 0 {
                (0.0, 0.0)
            } else {
                ((2.0 * n - 1.0) / (n - 1.0), n / (n - 1.0))
            };
            for j in 0..k {
                let m = mu[j];
                let pi = if i == 0 {
                    1.0
                } else {
                    p1 * m * pi_1[j] - p2 * pi_2[j]
                };
                let tau = n * m * pi - (n + 1.0) * pi_1[j];
                s1r[j] += ar * pi + br * tau;
                s1i[j] += ai * pi + bi * tau;
                s2r[j] += ar * tau + br * pi;
                s2i[j] += ai * tau + bi * pi;
                pi_2[j] = pi_1[j];
                pi_1[j] = pi;
            }
        }
        for j in 0..k {
            out[j] = Amplitudes {
                s1: Complex64::new(s1r[j], s1i[j]),
                s2: Complex64::new(s2r[j], s2i[j]),
            };
        }
    }

    /// `S1`, `S2` at scattering angles in degrees, each in `[0, 180]`; 180 (and 0) use
    /// the exact closed forms. An angle outside the range, or not finite, is an error
    /// naming its position and value.
    pub fn amplitudes_at_degrees(&self, angles_deg: &[f64]) -> Result<Vec<Amplitudes>, AngleError> {
        let mu = angles_to_mu(angles_deg)?;
        let mut out = vec![Amplitudes::default(); mu.len()];
        self.amplitudes_into(&mu, &mut out);
        Ok(out)
    }

    /// Mueller matrix elements at `mu = cos theta`.
    pub fn mueller(&self, mu: f64) -> Mueller {
        self.amplitudes(mu).mueller()
    }

    /// Phase function at `mu = cos theta` for unpolarised light, normalised so that its
    /// integral over the sphere of directions is 1 (units: per steradian):
    /// `p = (|S1|^2 + |S2|^2) / (2 pi x^2 Q_sca)`.
    pub fn phase_function(&self, mu: f64) -> f64 {
        let s = self.amplitudes(mu);
        self.phase_from_amplitudes(&s)
    }

    /// The normalised phase function from already computed amplitudes.
    pub fn phase_from_amplitudes(&self, s: &Amplitudes) -> f64 {
        let qsca = self.efficiencies.qsca;
        if qsca <= 0.0 {
            return 1.0 / (4.0 * std::f64::consts::PI);
        }
        (s.s1.norm_sqr() + s.s2.norm_sqr()) / (2.0 * std::f64::consts::PI * self.x * self.x * qsca)
    }
}
