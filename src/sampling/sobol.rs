//! Owen-scrambled, shuffled Sobol' points: a low-discrepancy sampler for renderers.
//!
//! [`OwenSobol`] hands out the coordinates of sample `index` of one pixel one request
//! at a time, as the [`Uniform`] trait asks: every [`Uniform::next_2d`] is the next
//! pair of dimensions, every [`Uniform::next_f64`] the next single dimension. Each
//! request is a point of the first two dimensions of the Sobol' sequence (a (0, 2)-
//! sequence in base 2: van der Corput and its companion) with its own randomisation,
//! the "padding" construction of Burley (B. Burley, "Practical Hash-based Owen
//! Scrambling", JCGT 9(4), 2020, section 4):
//!
//! 1. the sample index is shuffled by a nested uniform (Owen) scramble of its bits,
//!    seeded by the dimension, so that different dimensions pair up different samples
//!    (padded dimensions are decorrelated from each other);
//! 2. each coordinate of the shuffled point is Owen-scrambled with its own seed, by
//!    the hash-based Laine-Karras permutation of the bit-reversed value (Burley's
//!    listing 2, constants as published).
//!
//! What it guarantees:
//!
//! - **Every point is uniform** in `[0, 1)^2`: Owen scrambling randomises each point
//!   uniformly, so an estimator that is unbiased with independent uniforms stays
//!   unbiased whatever the requests are used for, even when different samples of a
//!   pixel use dimension `d` for different things (a path that ended, a lobe choice).
//! - **Stratification**: the first `2^m` samples of a pair of dimensions form a
//!   (0, m, 2)-net: every elementary interval `[a 2^-i, (a+1) 2^-i) x [b 2^-j, (b+1)
//!   2^-j)` with `i + j = m` holds exactly one point. For sample counts that are not
//!   powers of two the prefix is still well spread (the first `n` points of a
//!   (0, 2)-sequence). Integrands that are smooth in a pair of dimensions (pixel area,
//!   light area, a BSDF lobe) converge faster than with independent points.
//! - **Determinism**: the value depends only on `(seed, stream, index, dimension)`.
//! - **Precision**: a scrambled coordinate has 32 bits; the next 21 bits come from the
//!   scrambling hash (what Owen scrambling of the digits below 2^-32 does), so
//!   `next_f64` has 53 random bits and never returns 1.
//!
//! The per-pixel sample variance of a low-discrepancy sampler over-states the error
//! of the pixel's mean (its samples are negatively correlated); use independent
//! samples where a standard error is wanted.

use super::rng::Pcg32;

/// A source of uniform numbers in `[0, 1)`: the independent generator [`Pcg32`] or a
/// low-discrepancy sampler such as [`OwenSobol`].
pub trait Uniform {
    /// The next uniform number in `[0, 1)`.
    fn next_f64(&mut self) -> f64;
    /// The next two uniform numbers in `[0, 1)`, the `u` that 2-D warps take (a
    /// low-discrepancy sampler stratifies them jointly).
    fn next_2d(&mut self) -> [f64; 2];
}

impl Uniform for Pcg32 {
    #[inline]
    fn next_f64(&mut self) -> f64 {
        Pcg32::next_f64(self)
    }

    #[inline]
    fn next_2d(&mut self) -> [f64; 2] {
        Pcg32::next_2d(self)
    }
}

/// Sample `index` of a stream (a pixel) of Owen-scrambled Sobol' points; see the
/// module documentation.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OwenSobol {
    /// The stream's seed (the render's seed and the pixel, hashed).
    key: u64,
    /// The sample number within the stream.
    index: u32,
    /// The next dimension handed out.
    dimension: u32,
}

/// Direction numbers of Sobol' dimension 1, the (0, 2)-sequence companion of van der
/// Corput: `v_0 = 2^31`, `v_k = v_{k-1} xor (v_{k-1} >> 1)` (primitive polynomial
/// `x + 1`, initial `m_1 = 1`): Pascal's triangle mod 2.
const SOBOL_1: [u32; 32] = {
    let mut v = [0u32; 32];
    v[0] = 1 << 31;
    let mut k = 1;
    while k < 32 {
        v[k] = v[k - 1] ^ (v[k - 1] >> 1);
        k += 1;
    }
    v
};

/// The bit-reversed coordinate 1 of Sobol' point `b << 8 k`, for each byte `b` of the
/// index at byte position `k`: the coordinate is linear (xor) in the index bits, so
/// four lookups replace a loop over 32 bits whose branches a shuffled index makes
/// unpredictable (that loop cost as much as the rest of a Cornell-box path).
const SOBOL_1_REVERSED_BY_BYTE: [[u32; 256]; 4] = {
    let mut t = [[0u32; 256]; 4];
    let mut k = 0;
    while k < 4 {
        let mut b = 0;
        while b < 256 {
            let mut x = 0u32;
            let mut j = 0;
            while j < 8 {
                if (b >> j) & 1 == 1 {
                    x ^= SOBOL_1[8 * k + j].reverse_bits();
                }
                j += 1;
            }
            t[k][b] = x;
            b += 1;
        }
        k += 1;
    }
    t
};

impl OwenSobol {
    /// Sample `index` of stream `stream` (e.g. the pixel) of the sequence seeded by
    /// `seed`, before its first dimension.
    pub fn new(seed: u64, stream: u64, index: u32) -> Self {
        OwenSobol {
            key: mix64(seed ^ mix64(stream.wrapping_add(0x9e37_79b9_7f4a_7c15))),
            index,
            dimension: 0,
        }
    }

    /// The dimension the next request starts at.
    pub fn dimension(&self) -> u32 {
        self.dimension
    }

    /// The 64-bit seed of the randomisation of dimension `d`.
    #[inline]
    fn dimension_seed(&self, d: u32) -> u64 {
        mix64(self.key ^ (d as u64).wrapping_mul(0xd1b5_4a32_d192_ed03))
    }

    /// The shuffled index of the pair starting at dimension `d`, and the seed its
    /// coordinates are scrambled with.
    #[inline]
    fn shuffled(&self, d: u32) -> (u32, u64) {
        let seed = self.dimension_seed(d);
        (nested_uniform_scramble(self.index, seed as u32), seed)
    }
}

impl Uniform for OwenSobol {
    fn next_f64(&mut self) -> f64 {
        let (i, seed) = self.shuffled(self.dimension);
        self.dimension += 1;
        // Dimension 0 of Sobol' is the bit reversal of the index (van der Corput), so
        // its scramble `reverse(LK(reverse(reverse(i))))` is `reverse(LK(i))`.
        let x = laine_karras_permutation(i, (seed >> 32) as u32).reverse_bits();
        to_unit(x, seed)
    }

    fn next_2d(&mut self) -> [f64; 2] {
        let (i, seed) = self.shuffled(self.dimension);
        self.dimension += 2;
        let s = mix64(seed);
        let x = laine_karras_permutation(i, (seed >> 32) as u32).reverse_bits();
        let y = laine_karras_permutation(sobol_1_reversed(i), s as u32).reverse_bits();
        [to_unit(x, seed), to_unit(y, s)]
    }
}

/// Coordinate 1 of Sobol' point `index`, bit-reversed (the form the scramble takes).
#[inline]
fn sobol_1_reversed(index: u32) -> u32 {
    let t = &SOBOL_1_REVERSED_BY_BYTE;
    t[0][(index & 0xff) as usize]
        ^ t[1][((index >> 8) & 0xff) as usize]
        ^ t[2][((index >> 16) & 0xff) as usize]
        ^ t[3][(index >> 24) as usize]
}

/// Coordinate 1 of Sobol' point `index`.
#[cfg(test)]
fn sobol_1(index: u32) -> u32 {
    sobol_1_reversed(index).reverse_bits()
}

/// A 32-bit fraction and 21 more random bits (from `seed`) as an `f64` in `[0, 1)`.
#[inline]
fn to_unit(x: u32, seed: u64) -> f64 {
    let low = (seed >> 11) & ((1 << 21) - 1);
    (((x as u64) << 21) | low) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Burley's hash-based Laine-Karras permutation (JCGT 2020, listing 2): a bijection of
/// 32-bit values in which each bit depends only on the bits below it, so that applied
/// to a bit-reversed fraction it permutes each digit given the digits above it.
#[inline]
fn laine_karras_permutation(mut x: u32, seed: u32) -> u32 {
    x = x.wrapping_add(seed);
    x ^= x.wrapping_mul(0x6c50_b47c);
    x ^= x.wrapping_mul(0xb82f_1e52);
    x ^= x.wrapping_mul(0xc7af_e638);
    x ^= x.wrapping_mul(0x8d22_f6e6);
    x
}

/// Owen's nested uniform scramble of the 32-bit fraction `x` (Burley 2020, listing 3).
#[inline]
fn nested_uniform_scramble(x: u32, seed: u32) -> u32 {
    laine_karras_permutation(x.reverse_bits(), seed).reverse_bits()
}

/// A 64-bit finaliser (Stafford's "Mix13" variant of the MurmurHash3 finaliser, as in
/// SplitMix64): every input bit affects every output bit.
#[inline]
fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The unscrambled coordinate: Sobol's second dimension in natural (not Gray-code)
    /// order, from its direction numbers 1/2, 3/4, 5/8: 0, 1/2, 3/4, 1/4, 5/8, 1/8, 3/8,
    /// 7/8 (Bratley and Fox, ACM TOMS 14, 1988, algorithm 659, dimension 2).
    #[test]
    fn unscrambled_dimension_one_matches_the_sobol_table() {
        let want = [0.0, 0.5, 0.75, 0.25, 0.625, 0.125, 0.375, 0.875];
        for (i, w) in want.iter().enumerate() {
            assert_eq!(sobol_1(i as u32) as f64 / 2f64.powi(32), *w, "index {i}");
        }
    }

    #[test]
    fn owen_scramble_is_a_bijection_that_keeps_leading_digits_nested() {
        // Values that share their top k bits keep sharing k bits after the scramble
        // (the permutation of digit j depends only on digits above it).
        for seed in [1u32, 77, 0xdead_beef] {
            let mut seen = std::collections::HashSet::new();
            for x in 0..4096u32 {
                let a = x << 20;
                assert!(seen.insert(nested_uniform_scramble(a, seed)));
                let b = a | 0x000f_ffff;
                assert_eq!(
                    nested_uniform_scramble(a, seed) >> 20,
                    nested_uniform_scramble(b, seed) >> 20
                );
            }
        }
    }

    /// Every prefix of `2^m` samples of each padded pair is a (0, m, 2)-net: one point in
    /// every elementary interval of area `2^-m`, whatever the stream and dimension.
    #[test]
    fn power_of_two_prefixes_are_0_m_2_nets() {
        for (seed, stream) in [(0u64, 0u64), (3, 12_345), (99, 7)] {
            for pair in 0..6u32 {
                for m in [2u32, 4, 6, 8] {
                    let n = 1u32 << m;
                    let points: Vec<[f64; 2]> = (0..n)
                        .map(|i| {
                            let mut s = OwenSobol::new(seed, stream, i);
                            // Skip earlier requests: a 1-D one then pairs.
                            s.dimension = 1 + 2 * pair;
                            s.next_2d()
                        })
                        .collect();
                    for i in 0..=m {
                        let (nx, ny) = (1u64 << i, 1u64 << (m - i));
                        let mut count = vec![0u32; (nx * ny) as usize];
                        for p in &points {
                            assert!((0.0..1.0).contains(&p[0]) && (0.0..1.0).contains(&p[1]));
                            let cx = (p[0] * nx as f64) as u64;
                            let cy = (p[1] * ny as f64) as u64;
                            count[(cy * nx + cx) as usize] += 1;
                        }
                        assert!(
                            count.iter().all(|&c| c == 1),
                            "seed {seed} stream {stream} pair {pair} m {m} split {i}"
                        );
                    }
                }
            }
        }
    }

    /// 1-D requests are stratified too: the first `2^m` values fall one per interval of
    /// width `2^-m`.
    #[test]
    fn one_dimensional_prefixes_are_stratified() {
        for d in 0..5u32 {
            let n = 64u32;
            let mut count = [0u32; 64];
            for i in 0..n {
                let mut s = OwenSobol::new(5, 17, i);
                s.dimension = d;
                count[(s.next_f64() * 64.0) as usize] += 1;
            }
            assert!(count.iter().all(|&c| c == 1), "dimension {d}: {count:?}");
        }
    }

    /// Randomised QMC is unbiased and, on a discontinuous 2-D integrand (the quarter
    /// disc `x^2 + y^2 < 1`, area pi/4), far less noisy than independent points.
    /// Over 2000 independent streams of 64 samples: the mean is within 4 standard
    /// errors of pi/4, and the variance of a 64-sample estimate is at most a quarter
    /// of the independent one (Owen-scrambled nets give `O(n^-3/2)` on such an edge,
    /// an expected ratio near 1/8 at n = 64; the independent variance is known exactly,
    /// `p (1 - p) / 64`).
    #[test]
    fn estimates_are_unbiased_and_less_noisy_than_independent_ones() {
        let exact = std::f64::consts::FRAC_PI_4;
        let (streams, n) = (2000u64, 64u32);
        let estimates: Vec<f64> = (0..streams)
            .map(|stream| {
                let hits = (0..n)
                    .filter(|&i| {
                        let mut s = OwenSobol::new(11, stream, i);
                        let _ = s.next_f64(); // a 1-D request first, as a renderer would
                        let [x, y] = s.next_2d();
                        x * x + y * y < 1.0
                    })
                    .count();
                hits as f64 / n as f64
            })
            .collect();
        let mean = estimates.iter().sum::<f64>() / streams as f64;
        let var = estimates.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (streams - 1) as f64;
        let independent = exact * (1.0 - exact) / n as f64;
        let se = (var / streams as f64).sqrt();
        assert!((mean - exact).abs() < 4.0 * se, "mean {mean}, se {se}");
        assert!(
            var < independent / 4.0,
            "variance {var} vs independent {independent}"
        );
    }

    /// Different dimensions of one sample are not correlated: the pairs (dimension 0,
    /// dimension 2) of 4096 samples are spread like independent points (each of 64
    /// cells near 64 points; a chi-square with 63 degrees of freedom below 110, p ~ 1e-4).
    #[test]
    fn padded_dimensions_are_decorrelated() {
        let mut count = [0u32; 64];
        for i in 0..4096u32 {
            let mut s = OwenSobol::new(1, 2, i);
            let a = s.next_f64();
            let _ = s.next_f64();
            let b = s.next_f64();
            count[(a * 8.0) as usize * 8 + (b * 8.0) as usize] += 1;
        }
        let chi2: f64 = count
            .iter()
            .map(|&c| (c as f64 - 64.0).powi(2) / 64.0)
            .sum();
        assert!(chi2 < 110.0, "chi2 {chi2}: {count:?}");
        assert!(
            chi2 > 0.0,
            "perfectly even cells would mean the two are one net"
        );
    }

    #[test]
    fn the_same_sample_gives_the_same_numbers() {
        let draw = || {
            let mut s = OwenSobol::new(4, 9, 13);
            (s.next_f64(), s.next_2d(), s.next_f64(), s.dimension())
        };
        assert_eq!(draw(), draw());
        assert_eq!(draw().3, 4);
    }
}
