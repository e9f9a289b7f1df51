//! Floating-point rounding error: the `gamma_n` bounds, stepping to the neighbouring
//! double, and intervals that are guaranteed to contain the exact result.
//!
//! With IEEE 754 round-to-nearest every `+ - * / sqrt` returns the exact result times
//! `(1 + delta)` with `|delta| <= u`, the unit roundoff (`u = 2^-53` for `f64`). A
//! chain of `n` such operations is bounded by `(1 + u)^n - 1 <= gamma_n = n u / (1 - n
//! u)` (Higham, "Accuracy and Stability of Numerical Algorithms", 2nd ed. 2002, lemma
//! 3.1; pbrt-v4 section 6.8, "Floating-Point Arithmetic"). These bounds let the intersectors say how far a computed
//! point may be from the surface and how small a computed `t` may be and still be
//! trusted to be positive.
//!
//! Rust never fuses a multiply and an add unless asked to (`mul_add`), so the bounds hold
//! whatever the target CPU.

/// The unit roundoff of `f64`, `u = 2^-53`: half the distance from 1 to the next double.
pub const UNIT_ROUNDOFF: f64 = f64::EPSILON * 0.5;

/// `gamma_n = n u / (1 - n u)`: a bound on the relative error of `n` successive rounded
/// operations (Higham 2002, lemma 3.1).
pub const fn gamma(n: u32) -> f64 {
    let nu = n as f64 * UNIT_ROUNDOFF;
    nu / (1.0 - nu)
}

/// The smallest double greater than `x` (`x` itself for `+inf` and NaN; `-0` and `+0`
/// both step to the smallest positive subnormal).
pub fn next_float_up(x: f64) -> f64 {
    if x.is_nan() || x == f64::INFINITY {
        return x;
    }
    // Both zeros step to the smallest positive subnormal.
    let x = if x == 0.0 { 0.0 } else { x };
    let bits = x.to_bits();
    if x >= 0.0 {
        f64::from_bits(bits + 1)
    } else {
        f64::from_bits(bits - 1)
    }
}

/// The largest double smaller than `x` (`x` itself for `-inf` and NaN).
pub fn next_float_down(x: f64) -> f64 {
    if x.is_nan() || x == f64::NEG_INFINITY {
        return x;
    }
    let x = if x == 0.0 { -0.0 } else { x };
    let bits = x.to_bits();
    if x > 0.0 {
        f64::from_bits(bits - 1)
    } else {
        f64::from_bits(bits + 1)
    }
}

/// [`next_float_up`]`(x)` if `direction > 0`, [`next_float_down`]`(x)` if `direction <
/// 0`, else `x`: bit for bit the same, including zeros, infinities and NaN, but without
/// branches (callers step each coordinate by the sign of an offset, which is
/// unpredictable).
#[inline]
pub fn next_float_towards_sign(x: f64, direction: f64) -> f64 {
    const SIGN: u64 = 1 << 63;
    let (up, down) = (direction > 0.0, direction < 0.0);
    let bits = x.to_bits();
    let negative = bits & SIGN != 0;
    // Away from zero (up from a positive number, down from a negative one) the bits
    // grow by one; towards zero they shrink by one. Both zeros go to the smallest
    // subnormal of the direction's sign.
    let stepped = if up != negative {
        bits.wrapping_add(1)
    } else {
        bits.wrapping_sub(1)
    };
    let from_zero = if up { 1 } else { SIGN | 1 };
    let moved = if x == 0.0 { from_zero } else { stepped };
    // NaN and the infinity in the direction of the step stay.
    let stays =
        !(up | down) | x.is_nan() | (up & (x == f64::INFINITY)) | (down & (x == f64::NEG_INFINITY));
    f64::from_bits(if stays { bits } else { moved })
}

/// A value computed in floating point together with a closed interval `[lo, hi]` that
/// contains the exact result of the same computation.
///
/// Every operation rounds the bounds outward by one step, so the exact result of the
/// same operations on the exact operands lies inside (pbrt-v4, section "Managing
/// Rounding Error", "Interval Arithmetic"; pbrt-v3's `EFloat` also carried the value).
/// Used where a decision must be conservative: the sphere intersector accepts a root
/// only if its whole interval is positive, and returns its `value`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// Lower bound.
    pub lo: f64,
    /// The result of the same operations in ordinary floating point (`lo <= value <=
    /// hi`).
    pub value: f64,
    /// Upper bound.
    pub hi: f64,
}

impl Interval {
    /// The exact value `v` (an interval of width zero).
    pub fn exact(v: f64) -> Interval {
        Interval {
            lo: v,
            value: v,
            hi: v,
        }
    }

    /// The interval `[lo, hi]` around `value`.
    pub fn new(lo: f64, value: f64, hi: f64) -> Interval {
        debug_assert!(
            !(lo > value || value > hi),
            "interval [{lo}, {hi}] around {value}"
        );
        Interval { lo, value, hi }
    }

    /// Whether zero lies in the interval.
    pub fn contains_zero(self) -> bool {
        self.lo <= 0.0 && self.hi >= 0.0
    }

    /// The square `x^2`, which is never negative (unlike `x * x` for an interval
    /// containing zero).
    pub fn square(self) -> Interval {
        let (a, b) = (self.lo * self.lo, self.hi * self.hi);
        let value = self.value * self.value;
        if self.contains_zero() {
            Interval::new(0.0, value, next_float_up(a.max(b)))
        } else {
            Interval::new(next_float_down(a.min(b)), value, next_float_up(a.max(b)))
        }
    }

    /// The square root of the non-negative part of the interval.
    pub fn sqrt(self) -> Interval {
        Interval::new(
            next_float_down(self.lo.max(0.0).sqrt()).max(0.0),
            self.value.max(0.0).sqrt(),
            next_float_up(self.hi.max(0.0).sqrt()),
        )
    }

    /// The interval clamped to `[0, inf)` from below (for quantities known to be
    /// non-negative, like a discriminant once it has been accepted).
    pub fn clamp_non_negative(self) -> Interval {
        Interval::new(self.lo.max(0.0), self.value.max(0.0), self.hi.max(0.0))
    }
}

impl std::ops::Add for Interval {
    type Output = Interval;
    fn add(self, rhs: Interval) -> Interval {
        Interval::new(
            next_float_down(self.lo + rhs.lo),
            self.value + rhs.value,
            next_float_up(self.hi + rhs.hi),
        )
    }
}

impl std::ops::Sub for Interval {
    type Output = Interval;
    fn sub(self, rhs: Interval) -> Interval {
        Interval::new(
            next_float_down(self.lo - rhs.hi),
            self.value - rhs.value,
            next_float_up(self.hi - rhs.lo),
        )
    }
}

impl std::ops::Neg for Interval {
    type Output = Interval;
    fn neg(self) -> Interval {
        Interval::new(-self.hi, -self.value, -self.lo)
    }
}

impl std::ops::Mul for Interval {
    type Output = Interval;
    fn mul(self, rhs: Interval) -> Interval {
        let p = [
            self.lo * rhs.lo,
            self.lo * rhs.hi,
            self.hi * rhs.lo,
            self.hi * rhs.hi,
        ];
        let lo = p[0].min(p[1]).min(p[2]).min(p[3]);
        let hi = p[0].max(p[1]).max(p[2]).max(p[3]);
        Interval::new(
            next_float_down(lo),
            self.value * rhs.value,
            next_float_up(hi),
        )
    }
}

impl std::ops::Div for Interval {
    type Output = Interval;
    /// Division; a divisor interval containing zero gives the whole real line.
    fn div(self, rhs: Interval) -> Interval {
        if rhs.contains_zero() {
            return Interval::new(f64::NEG_INFINITY, self.value / rhs.value, f64::INFINITY);
        }
        let q = [
            self.lo / rhs.lo,
            self.lo / rhs.hi,
            self.hi / rhs.lo,
            self.hi / rhs.hi,
        ];
        let lo = q[0].min(q[1]).min(q[2]).min(q[3]);
        let hi = q[0].max(q[1]).max(q[2]).max(q[3]);
        Interval::new(
            next_float_down(lo),
            self.value / rhs.value,
            next_float_up(hi),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn next_float_steps_one_ulp_and_handles_zeros_and_infinities() {
        assert_eq!(next_float_up(1.0), 1.0 + f64::EPSILON);
        assert_eq!(next_float_down(1.0), 1.0 - f64::EPSILON / 2.0);
        assert_eq!(next_float_up(-1.0), -1.0 + f64::EPSILON / 2.0);
        assert_eq!(next_float_up(0.0), f64::from_bits(1));
        assert_eq!(next_float_up(-0.0), f64::from_bits(1));
        assert_eq!(next_float_down(0.0), -f64::from_bits(1));
        assert_eq!(next_float_up(f64::INFINITY), f64::INFINITY);
        assert_eq!(next_float_down(f64::NEG_INFINITY), f64::NEG_INFINITY);
        assert_eq!(next_float_up(f64::MAX), f64::INFINITY);
        assert_eq!(next_float_up(f64::NEG_INFINITY), -f64::MAX);
    }

    #[test]
    fn the_branch_free_step_is_next_float_up_and_down() {
        let mut values = vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            f64::from_bits(1),
            -f64::from_bits(1),
            f64::MAX,
            -f64::MAX,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            -f64::NAN,
            548.8,
            -1e-300,
        ];
        let mut x = 1e-310;
        while x < 1e300 {
            values.extend([x, -x]);
            x *= 3.7;
        }
        for x in values {
            for d in [1.0, -1.0, 0.0, -0.0, 1e-300, -f64::INFINITY, f64::NAN] {
                let expected = if d > 0.0 {
                    next_float_up(x)
                } else if d < 0.0 {
                    next_float_down(x)
                } else {
                    x
                };
                assert_eq!(
                    next_float_towards_sign(x, d).to_bits(),
                    expected.to_bits(),
                    "{x} towards {d}"
                );
            }
        }
    }

    #[test]
    fn gamma_is_n_unit_roundoffs_to_first_order() {
        assert!((gamma(3) / (3.0 * UNIT_ROUNDOFF) - 1.0).abs() < 1e-14);
        assert!(gamma(1) > UNIT_ROUNDOFF);
    }

    #[test]
    fn intervals_contain_the_exact_result() {
        // 0.1 is not representable: the interval arithmetic of the doubles nearest 0.1,
        // 0.2 and 0.3 must still bracket the rounded result of each operation.
        let a = Interval::exact(0.1);
        let b = Interval::exact(0.2);
        let s = a + b;
        assert!(s.lo < 0.1 + 0.2 && 0.1 + 0.2 < s.hi);
        let p = (a - b) * (a + b);
        assert!(p.lo <= -0.03 && -0.03 <= p.hi && p.hi - p.lo < 1e-16);
        assert_eq!(p.value, (0.1 - 0.2) * (0.1 + 0.2));
        assert_eq!(Interval::new(-1.0, 0.5, 2.0).square().lo, 0.0);
        let q = Interval::exact(1.0) / Interval::new(-1.0, 0.5, 1.0);
        assert!(q.lo == f64::NEG_INFINITY && q.hi == f64::INFINITY);
        let r = Interval::exact(2.0).sqrt();
        assert!(r.lo < std::f64::consts::SQRT_2 && std::f64::consts::SQRT_2 < r.hi);
    }
}
