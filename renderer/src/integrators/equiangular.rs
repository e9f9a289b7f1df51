//! Equiangular sampling of a distance along a ray towards a point (Kulla & Fajardo,
//! "Importance Sampling Techniques for Path Tracing in Participating Media", EGSR
//! 2012, section 3).
//!
//! Light scattered once towards the camera from a segment of ray passing near a light
//! point `y` falls off as `1 / |x(t) - y|^2`; free-flight sampling, which follows the
//! transmittance, puts almost no samples where that peak is in a thin medium (the
//! fireflies of a hazy room lit by a lamp). With `Delta = (y - o) . d` the foot of the
//! perpendicular from `y` and `D` its distance to the ray, the density
//!
//! `pdf(t) = D / ((theta_b - theta_a) (D^2 + (t - Delta)^2))` on `[t_0, t_1]`,
//! `theta = atan((t - Delta) / D)`,
//!
//! is exactly proportional to `1 / |x(t) - y|^2`: the angle subtended at `y` is sampled
//! uniformly, `t = Delta + D tan(theta_a + u (theta_b - theta_a))`.

use glam::DVec3;

/// The part of a ray a distance is drawn on: `origin + t direction`, `t` in
/// `[0, t_max]` (`t_max` may be infinite).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RaySpan {
    /// Ray origin.
    pub origin: DVec3,
    /// Unit direction.
    pub direction: DVec3,
    /// End of the span.
    pub t_max: f64,
}

impl RaySpan {
    /// `(Delta, D)`: where the perpendicular from `y` meets the ray, and its length.
    #[inline]
    fn foot(&self, y: DVec3) -> (f64, f64) {
        let v = y - self.origin;
        let delta = v.dot(self.direction);
        let d = (v - delta * self.direction).length();
        (delta, d)
    }

    /// The angles subtended at `y` by the ends of the span.
    #[inline]
    fn angles(&self, delta: f64, d: f64) -> (f64, f64) {
        let a = (-delta / d).atan();
        let b = if self.t_max.is_infinite() {
            std::f64::consts::FRAC_PI_2
        } else {
            ((self.t_max - delta) / d).atan()
        };
        (a, b)
    }

    /// A distance drawn equiangularly towards `y` from the uniform `u`, and its density;
    /// `None` if `y` lies (numerically) on the ray's line or the span is empty.
    pub fn sample(&self, y: DVec3, u: f64) -> Option<(f64, f64)> {
        let (delta, d) = self.foot(y);
        if !(d > 1e-12 * (delta.abs() + 1.0) && self.t_max > 0.0) {
            return None;
        }
        let (a, b) = self.angles(delta, d);
        if a.is_nan() || b.is_nan() || b <= a {
            return None;
        }
        let theta = a + u * (b - a);
        let t = (delta + d * theta.tan()).clamp(0.0, self.t_max);
        let s = t - delta;
        let pdf = d / ((b - a) * (d * d + s * s));
        (pdf > 0.0 && pdf.is_finite() && t < self.t_max).then_some((t, pdf))
    }

    /// The density [`RaySpan::sample`] draws `t` with, for the point `y` (0 outside
    /// the span or where it cannot sample).
    pub fn pdf(&self, y: DVec3, t: f64) -> f64 {
        if !(0.0..self.t_max).contains(&t) {
            return 0.0;
        }
        let (delta, d) = self.foot(y);
        if d.is_nan() || d <= 1e-12 * (delta.abs() + 1.0) {
            return 0.0;
        }
        let (a, b) = self.angles(delta, d);
        if a.is_nan() || b.is_nan() || b <= a {
            return 0.0;
        }
        let s = t - delta;
        d / ((b - a) * (d * d + s * s))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_density_integrates_to_one_and_matches_the_inverse_cdf() {
        let span = RaySpan {
            origin: DVec3::new(0.0, 0.0, 0.0),
            direction: DVec3::X,
            t_max: 10.0,
        };
        let y = DVec3::new(3.0, 0.5, 0.2);
        // Midpoint rule on a fine grid: the integrand is smooth (width D ~ 0.54).
        let n = 200_000;
        let h = span.t_max / n as f64;
        let total: f64 = (0..n).map(|i| span.pdf(y, (i as f64 + 0.5) * h) * h).sum();
        assert!((total - 1.0).abs() < 1e-6, "{total}");
        // The sample at u is the u-quantile: integrate the pdf up to it.
        for u in [0.1, 0.5, 0.9] {
            let (t, pdf) = span.sample(y, u).unwrap();
            assert!((pdf - span.pdf(y, t)).abs() < 1e-12 * pdf);
            let m = 100_000;
            let hh = t / m as f64;
            let cdf: f64 = (0..m)
                .map(|i| span.pdf(y, (i as f64 + 0.5) * hh) * hh)
                .sum();
            assert!((cdf - u).abs() < 1e-6, "u {u}: cdf {cdf}");
        }
    }

    #[test]
    fn infinite_spans_and_points_behind_the_origin() {
        let span = RaySpan {
            origin: DVec3::ZERO,
            direction: DVec3::Z,
            t_max: f64::INFINITY,
        };
        let y = DVec3::new(1.0, 0.0, -2.0);
        let (t, pdf) = span.sample(y, 0.5).unwrap();
        assert!(t > 0.0 && pdf > 0.0);
        assert_eq!(span.pdf(y, -1.0), 0.0);
        // A point on the ray's line cannot be sampled towards.
        assert!(span.sample(DVec3::new(0.0, 0.0, 3.0), 0.5).is_none());
    }
}
