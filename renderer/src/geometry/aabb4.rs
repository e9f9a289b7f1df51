//! Four boxes side by side in `f32`, and a slab test of one ray against all four that
//! is conservative: it never rejects a box that the exact ray segment meets.
//!
//! # Layout
//!
//! [`Aabb4`] stores `min[axis][box]` and `max[axis][box]` as `[f32; 4]` rows (96
//! bytes), so the slab test is a dozen 4-wide `f32` operations, which LLVM compiles to
//! SSE/AVX instructions (`target-cpu=native`). Boxes are rounded outward to `f32` when
//! stored ([`f32_outward`]), so a stored box contains the exact one.
//!
//! # The conservative `f32` slab test
//!
//! The exact test is Kay & Kajiya's: with `T_a = (plane_a - o_a) / d_a` the segment
//! `0 <= t <= t_max` meets the box iff `T_enter = max(0, max_a T_near,a) <=
//! T_exit = min(t_max, min_a T_far,a)`, near and far plane of each slab picked by the
//! sign of `d_a`. The `f32` test rounds the ray, not the boxes (which are already
//! `f32`), so that each computed distance errs only to the safe side of a small
//! relative error (the argument follows Ize, "Robust BVH Ray Traversal", JCGT 2(2),
//! 2013, and pbrt-v4 section 6.8, extended to an origin rounded to `f32`):
//!
//! 1. **Origin, rounded by direction.** For the near planes the origin is rounded to
//!    the `f32` on the far side of the slab (up for `d_a >= 0`, down for `d_a < 0`); for
//!    the far planes to the near side. So `plane - o'` is, exactly, at most `plane -
//!    o` in the direction of travel for near planes and at least it for far planes:
//!    `T'_near <= T_near` and `T'_far >= T_far`, where `T'` uses the rounded origin.
//!    Rounding-to-nearest preserves the sign (and zero-ness) of a difference.
//! 2. **Relative error.** A computed near distance is
//!    `(plane - o')(1 + d_1) (1/d_a)(1 + d_2)(1 + d_3)(1 + d_4)`: the `f32`
//!    subtraction, the reciprocal (rounded in `f64`, then to `f32`) and the `f32`
//!    product, so `|computed / T' - 1| <= g_n = 3.01 u`, `u = 2^-24`, as long as nothing
//!    overflows or underflows; a far distance has one more rounding (below),
//!    `g_f = 4.01 u`. Hence `t_enter' <= T_enter (1 + g_n)` and, for every far distance
//!    that is non-negative (all of them, when the exact segment meets the box),
//!    `t_far' >= T_far W (1 - g_f)`.
//! 3. **Widening.** The far distances use `1/d_a` multiplied (in `f32`) by
//!    [`F32_SLAB_WIDENING`] `W = 1 + 2^-19`, and `t_max` is rounded up to `f32` and
//!    multiplied by `W` (one more rounding, `1 - u`). As `W (1 - g_f) > 1 + g_n`,
//!    whenever the exact `T_enter <= T_exit` the computed `t_enter' <= t_exit'`: boxes
//!    are culled on `t_enter' > t_exit'` only.
//! 4. **Underflow.** Distances below `2^-126` may lose their relative accuracy; each
//!    product then errs by at most `2^-150` absolutely, so the comparison allows
//!    [`UNDERFLOW_SLACK`] `= 2^-140` on top (which is lost in the rounding of any
//!    distance above `2^-116`, where it is not needed).
//! 5. **Range.** Overflow is excluded by accepting a ray for the `f32` test only if
//!    every origin component has `|o_a| <= 2^64` and every direction component is `0`
//!    (its reciprocal is then an exact infinity, and the slab either contains the
//!    origin, giving `0 * inf = NaN` or an infinity of the right sign, or does not) or
//!    has `2^-60 <= |d_a| <= 2^60`; and the BVH uses the test only if its root box lies
//!    within `2^64` too. Distances are then below `2^126`. NaN distances (origin exactly
//!    on a plane of a slab it is parallel to) fail both comparisons and are ignored, as
//!    in the `f64` test. Other rays (which no renderer produces) take [`Aabb4::entries_f64`],
//!    the `f64` test of [`Aabb::intersect`](super::Aabb::intersect) on the stored boxes.
//!
//! Empty slots hold the empty box (`min = +inf`, `max = -inf`), whose near distance is
//! `+inf` for every accepted ray, so the `f32` test never reports them; the `f64` test
//! rejects them explicitly.
//!
//! The entry distances the test returns obey the same bound, `t_enter' <= T_enter (1 +
//! g) + 2^-150`, so a box whose entry exceeds the current limit `t_exit'` computed from
//! a smaller `t_max` can be culled when it is popped from a traversal stack.

use glam::DVec3;

use super::aabb::Aabb;
use super::ray::PreparedRay;

/// `W = 1 + 2^-19 = 1 + 32 u`: the factor applied to far distances and `t_max` in the
/// `f32` slab test (step 3 of the module docs; `W (1 - 4.01 u) > 1 + 3.01 u` needs only
/// `W > 1 + 7.1 u`, so the margin is more than fourfold).
pub const F32_SLAB_WIDENING: f32 = 1.0 + 1.0 / (1u32 << 19) as f32;

/// `2^-140` (a subnormal: `2^9` times the smallest one): absolute slack of the `f32`
/// comparison for underflowing distances (step 4).
pub const UNDERFLOW_SLACK: f32 = f32::from_bits(1 << 9);

/// Origins beyond this magnitude take the `f64` test.
const F32_ORIGIN_LIMIT: f64 = 18446744073709551616.0; // 2^64
/// Direction components outside `[2^-60, 2^60]` in magnitude (and not zero) take the
/// `f64` test.
const F32_DIRECTION_MIN: f64 = 1.0 / 1152921504606846976.0; // 2^-60
const F32_DIRECTION_MAX: f64 = 1152921504606846976.0; // 2^60

/// Boxes whose coordinates are all within this magnitude can be tested in `f32`.
pub const F32_BOX_LIMIT: f64 = F32_ORIGIN_LIMIT;

/// Four axis-aligned boxes, `f32`, structure of arrays. Unused slots are empty boxes.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct Aabb4 {
    /// `min[axis][box]`.
    pub min: [[f32; 4]; 3],
    /// `max[axis][box]`.
    pub max: [[f32; 4]; 3],
}

/// A ray rounded for the `f32` slab test (steps 1-3 of the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb4Ray {
    /// Origin rounded away from the near planes (up where `d_a >= 0`).
    near_origin: [f32; 3],
    /// Origin rounded away from the far planes.
    far_origin: [f32; 3],
    /// `1 / d_a` in `f32`.
    inv_near: [f32; 3],
    /// `W / d_a` in `f32`.
    inv_far: [f32; 3],
    /// Whether `d_a` is negative (including `-0`): the near plane is then `max`.
    negative: [bool; 3],
}

/// The boxes a ray enters: bit `i` of `hit` for box `i`, with its entry distance
/// `t_enter[i]` (`f32`, within the bound of the module docs; meaningful only where hit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb4Entries {
    /// Bit `i` is set if the segment may meet box `i` (it is never clear for a box the
    /// exact segment meets).
    pub hit: u32,
    /// The entry distances.
    pub t_enter: [f32; 4],
}

impl Aabb4Ray {
    /// The rounded ray, or `None` if `ray` lies outside the range in which the `f32` test
    /// is shown to be conservative (step 5 of the module docs).
    pub fn new(ray: &PreparedRay) -> Option<Aabb4Ray> {
        let o = ray.ray.origin.to_array();
        let d = ray.ray.direction.to_array();
        let inv = ray.inv_direction.to_array();
        let mut r = Aabb4Ray {
            near_origin: [0.0; 3],
            far_origin: [0.0; 3],
            inv_near: [0.0; 3],
            inv_far: [0.0; 3],
            negative: ray.direction_is_negative,
        };
        for a in 0..3 {
            let magnitude = d[a].abs();
            let direction_ok =
                magnitude == 0.0 || (F32_DIRECTION_MIN..=F32_DIRECTION_MAX).contains(&magnitude);
            // Written so that NaN fails.
            if !(o[a].abs() <= F32_ORIGIN_LIMIT && direction_ok) {
                return None;
            }
            let (up, down) = (f32_up(o[a]), f32_down(o[a]));
            (r.near_origin[a], r.far_origin[a]) = if r.negative[a] {
                (down, up)
            } else {
                (up, down)
            };
            r.inv_near[a] = inv[a] as f32;
            r.inv_far[a] = r.inv_near[a] * F32_SLAB_WIDENING;
        }
        Some(r)
    }

    /// The limit the exit distances are clipped to for a segment ending at `t_max`:
    /// `t_max` rounded up to `f32`, times `W`.
    #[inline]
    pub fn limit(t_max: f64) -> f32 {
        f32_outward(t_max, false) * F32_SLAB_WIDENING
    }
}

impl Aabb4 {
    /// Four empty boxes.
    pub const EMPTY: Aabb4 = Aabb4 {
        min: [[f32::INFINITY; 4]; 3],
        max: [[f32::NEG_INFINITY; 4]; 3],
    };

    /// The boxes `boxes` (at most four), rounded outward to `f32`; the other slots are
    /// empty.
    ///
    /// # Panics
    /// If there are more than four boxes.
    pub fn new(boxes: &[Aabb]) -> Aabb4 {
        assert!(boxes.len() <= 4, "an Aabb4 holds at most four boxes");
        let mut b = Aabb4::EMPTY;
        for (i, bounds) in boxes.iter().enumerate() {
            for a in 0..3 {
                b.min[a][i] = f32_outward(bounds.min[a], true);
                b.max[a][i] = f32_outward(bounds.max[a], false);
            }
        }
        b
    }

    /// Box `i` as stored.
    pub fn get(&self, i: usize) -> Aabb {
        Aabb::new(
            DVec3::new(
                self.min[0][i] as f64,
                self.min[1][i] as f64,
                self.min[2][i] as f64,
            ),
            DVec3::new(
                self.max[0][i] as f64,
                self.max[1][i] as f64,
                self.max[2][i] as f64,
            ),
        )
    }

    /// The conservative `f32` slab test of all four boxes (module docs); `limit` is
    /// [`Aabb4Ray::limit`] of the segment's end.
    #[inline(always)]
    pub fn entries(&self, ray: &Aabb4Ray, limit: f32) -> Aabb4Entries {
        let mut t_enter = [0.0f32; 4];
        let mut t_exit = [limit; 4];
        for a in 0..3 {
            let (near, far) = if ray.negative[a] {
                (&self.max[a], &self.min[a])
            } else {
                (&self.min[a], &self.max[a])
            };
            let (on, of) = (ray.near_origin[a], ray.far_origin[a]);
            let (inv_near, inv_far) = (ray.inv_near[a], ray.inv_far[a]);
            for i in 0..4 {
                let t_near = (near[i] - on) * inv_near;
                let t_far = (far[i] - of) * inv_far;
                // A NaN distance fails both comparisons and is ignored.
                t_enter[i] = if t_near > t_enter[i] {
                    t_near
                } else {
                    t_enter[i]
                };
                t_exit[i] = if t_far < t_exit[i] { t_far } else { t_exit[i] };
            }
        }
        let mut hit = 0;
        for i in 0..4 {
            hit |= u32::from(t_enter[i] <= t_exit[i] + UNDERFLOW_SLACK) << i;
        }
        Aabb4Entries { hit, t_enter }
    }

    /// The `f64` slab test of [`Aabb::intersect`] on the four stored boxes, for rays
    /// outside the range of the `f32` test; entry distances are rounded down to `f32`
    /// (so they obey the bound of the `f32` test too). Empty slots are never hit.
    pub fn entries_f64(&self, ray: &PreparedRay, t_max: f64) -> Aabb4Entries {
        let mut entries = Aabb4Entries {
            hit: 0,
            t_enter: [0.0; 4],
        };
        for i in 0..4 {
            let b = self.get(i);
            if b.is_empty() {
                continue;
            }
            if let Some(t) = b.intersect(ray, t_max) {
                entries.hit |= 1 << i;
                entries.t_enter[i] = f32_outward(t, true);
            }
        }
        entries
    }
}

/// Whether an entry distance `t_enter` (from [`Aabb4::entries`] or
/// [`Aabb4::entries_f64`]) may still be reached on a segment whose limit is `limit`
/// ([`Aabb4Ray::limit`]).
#[inline(always)]
pub fn may_enter(t_enter: f32, limit: f32) -> bool {
    t_enter <= limit + UNDERFLOW_SLACK
}

/// `x` rounded to an `f32` that is `<= x` (`down`) or `>= x` (`!down`); finite inputs
/// beyond the `f32` range go to `+-f32::MAX` on the safe side.
pub fn f32_outward(x: f64, down: bool) -> f32 {
    let mut f = x as f32;
    if down {
        if f as f64 > x {
            f = f32_step(f, false);
        }
    } else if (f as f64) < x {
        f = f32_step(f, true);
    }
    f
}

/// The smallest `f32 >= x`, for finite `|x| <= f32::MAX`, without branches (the
/// direction of the rounding is random for ray origins, so branches mispredict).
#[inline(always)]
fn f32_up(x: f64) -> f32 {
    let f = x as f32;
    let bits = f.to_bits();
    // One step up is `bits + 1` for `f >= +0` and `bits - 1` for `f < 0`; `f = -0`
    // needs no step (it comes from `x <= -0`).
    let step = 1u32.wrapping_sub(2 * (bits >> 31));
    f32::from_bits(bits.wrapping_add(u32::from((f as f64) < x).wrapping_mul(step)))
}

/// The largest `f32 <= x`, for finite `|x| <= f32::MAX`, without branches.
#[inline(always)]
fn f32_down(x: f64) -> f32 {
    let f = x as f32;
    let bits = f.to_bits();
    // One step down is `bits - 1` for `f > 0` and `bits + 1` for `f <= -0`; `f = +0`
    // needs no step (it comes from `x >= +0`).
    let step = (2 * (bits >> 31)).wrapping_sub(1);
    f32::from_bits(bits.wrapping_add(u32::from((f as f64) > x).wrapping_mul(step)))
}

/// The neighbouring `f32` above (`up`) or below.
fn f32_step(f: f32, up: bool) -> f32 {
    if f.is_infinite() {
        // Only reached for values beyond the f32 range, rounded the wrong way.
        return if up { -f32::MAX } else { f32::MAX };
    }
    if f == 0.0 {
        return if up {
            f32::from_bits(1)
        } else {
            -f32::from_bits(1)
        };
    }
    let bits = f.to_bits();
    if (f > 0.0) == up {
        f32::from_bits(bits + 1)
    } else {
        f32::from_bits(bits - 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn f32_rounding_is_outward() {
        for x in [
            0.1, -0.1, 1e-300, -1e-300, 0.0, 3.0, 1e300, -1e300, 16777217.0,
        ] {
            assert!(f32_outward(x, true) as f64 <= x, "{x}");
            assert!(f32_outward(x, false) as f64 >= x, "{x}");
        }
        assert_eq!(f32_outward(3.0, true), 3.0);
        assert_eq!(f32_outward(3.0, false), 3.0);
    }

    #[test]
    fn branchless_rounding_matches_the_general_one() {
        let mut x = 1.234567890123e-50f64;
        let mut values = vec![0.0, -0.0, 1.0, -1.0, 3.0, 0.1, -0.1, 1e-45, -1e-45, 1e-300];
        values.extend([-1e-300, 16777217.0, -16777217.0, f32::MAX as f64, 1e38]);
        while x < 1e38 {
            values.extend([x, -x, x * (1.0 + 1e-9), -x * (1.0 - 1e-12)]);
            x *= 1.7;
        }
        for x in values {
            assert_eq!(f32_up(x).to_bits(), f32_outward(x, false).to_bits(), "{x}");
            assert_eq!(f32_down(x).to_bits(), f32_outward(x, true).to_bits(), "{x}");
            assert!(f32_up(x) as f64 >= x && f32_down(x) as f64 <= x, "{x}");
        }
    }

    #[test]
    fn the_widening_covers_three_roundings_on_each_side() {
        let u = f32::EPSILON as f64 / 2.0;
        let w = F32_SLAB_WIDENING as f64;
        assert_eq!(w, 1.0 + 32.0 * u);
        assert!(w * (1.0 - 4.01 * u) > 1.0 + 3.01 * u);
        assert!(w * (1.0 - u) > 1.0 + 3.01 * u);
        const { assert!(UNDERFLOW_SLACK > 0.0 && UNDERFLOW_SLACK < f32::MIN_POSITIVE) };
        assert_eq!(UNDERFLOW_SLACK, 2f32.powi(-140));
    }
}
