//! Four triangles side by side: the watertight test of [`Triangle::intersect`] run on
//! four triangles at once.
//!
//! # Layout
//!
//! The vertices are stored structure-of-arrays, `p[vertex][axis][lane]`, so that each
//! step of the test (translate, shear, edge functions, distance, error bound) is one
//! operation on four `f64` lanes: with AVX2 (`target-cpu=native`) LLVM turns the
//! `[f64; 4]` loops below into single 256-bit instructions. The BVH keeps its leaves
//! in these packs (one to four per leaf).
//!
//! # Why the results are bit for bit those of [`Triangle::intersect`]
//!
//! Each lane performs exactly the operations of the scalar test, on the same operands
//! and in the same order: `(p - o)`, `x + S_x z`, `x_1 y_2 - y_1 x_2`, `(e_0 + e_1) + e_2`,
//! `((e_0 z_0 + e_1 z_1) + e_2 z_2)`, `1 / det`, the error bound with `f64::max`, and so
//! on. IEEE 754 rounds every `+ - * /` of the same operands identically whether it runs
//! in a scalar or a vector register, and Rust neither reassociates nor fuses
//! multiply-adds without being asked to. So every lane computes the same `t` and
//! barycentrics and takes the same accept or reject decisions: each of the scalar
//! test's rejections is evaluated as the same comparison, negated as written (so NaN
//! decides the same way), into a lane mask. The only difference is control flow: the
//! scalar test returns at its first failed check, the pack returns when no lane is left
//! (after the edge test, after the `t > 0` sign test, and at the end), so a lane that
//! fails early has its later values computed but ignored. The degenerate-triangle check
//! is precomputed per lane by the scalar code itself ([`Triangle::is_degenerate`]).
//!
//! `renderer/tests/geometry.rs` checks lane against scalar on adversarial rays.
//!
//! # Why `f64` lanes and no `f32` pre-test
//!
//! An `f32` pre-test would need a derived margin and would still have to be followed
//! by this test for every candidate; it costs as many instructions per lane as this
//! test does up to its first exit (the edge functions), which is where most packs are
//! rejected. Testing the exact `f64` arithmetic four-wide gives identical results with
//! nothing to prove beyond "same operations".

use super::ray::PreparedRay;
use super::rounding::gamma;
use super::triangle::{Triangle, TriangleHit};

/// The number of triangles in a pack.
pub const LANES: usize = 4;

type F4 = [f64; LANES];

/// A lane mask: all ones (true) or all zeros (false) per lane, as vector comparisons
/// produce them, so that LLVM keeps masks in vector registers.
type M4 = [u64; LANES];

/// Up to four triangles, structure-of-arrays, for the four-wide watertight test.
#[derive(Debug, Clone, PartialEq)]
#[repr(C)]
pub struct Triangle4 {
    /// `p[vertex][axis][lane]`.
    p: [[F4; 3]; 3],
    /// The lanes that hold a triangle that can be hit (not padding, not degenerate).
    active: M4,
}

/// The hits of one pack: which lanes' triangles are hit with `0 < t <= t_max`, and the
/// hit records (meaningful only for those lanes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Triangle4Hits {
    /// Bit `i` is set if lane `i` is hit.
    pub hit: u32,
    /// Ray parameter of each lane's hit.
    pub t: F4,
    /// Weight of `p0` of each lane's hit.
    pub b0: F4,
    /// Weight of `p1`.
    pub b1: F4,
    /// Weight of `p2`.
    pub b2: F4,
}

impl Triangle4Hits {
    /// The hit record of `lane` (which must be hit), as [`Triangle::intersect`] returns it.
    #[inline]
    pub fn lane(&self, lane: usize) -> TriangleHit {
        TriangleHit {
            t: self.t[lane],
            b0: self.b0[lane],
            b1: self.b1[lane],
            b2: self.b2[lane],
        }
    }
}

#[inline(always)]
fn splat(x: f64) -> F4 {
    [x; LANES]
}

#[inline(always)]
fn zip(a: F4, b: F4, f: impl Fn(f64, f64) -> f64) -> F4 {
    [f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2]), f(a[3], b[3])]
}

#[inline(always)]
fn add(a: F4, b: F4) -> F4 {
    zip(a, b, |x, y| x + y)
}

#[inline(always)]
fn sub(a: F4, b: F4) -> F4 {
    zip(a, b, |x, y| x - y)
}

#[inline(always)]
fn mul(a: F4, b: F4) -> F4 {
    zip(a, b, |x, y| x * y)
}

#[inline(always)]
fn div(a: F4, b: F4) -> F4 {
    zip(a, b, |x, y| x / y)
}

#[inline(always)]
fn max(a: F4, b: F4) -> F4 {
    zip(a, b, f64::max)
}

#[inline(always)]
fn abs(a: F4) -> F4 {
    a.map(f64::abs)
}

/// The mask of lanes where `f(a, b)` holds.
#[inline(always)]
fn compare(a: F4, b: F4, f: impl Fn(f64, f64) -> bool) -> M4 {
    let m = |i: usize| if f(a[i], b[i]) { u64::MAX } else { 0 };
    [m(0), m(1), m(2), m(3)]
}

#[inline(always)]
fn and(a: M4, b: M4) -> M4 {
    [a[0] & b[0], a[1] & b[1], a[2] & b[2], a[3] & b[3]]
}

#[inline(always)]
fn or(a: M4, b: M4) -> M4 {
    [a[0] | b[0], a[1] | b[1], a[2] | b[2], a[3] | b[3]]
}

/// `a and not b`.
#[inline(always)]
fn and_not(a: M4, b: M4) -> M4 {
    [a[0] & !b[0], a[1] & !b[1], a[2] & !b[2], a[3] & !b[3]]
}

#[inline(always)]
fn any(a: M4) -> bool {
    (a[0] | a[1] | a[2] | a[3]) != 0
}

/// Bit `i` set where lane `i` of the mask is.
#[inline(always)]
fn bits(a: M4) -> u32 {
    (a[0] & 1 | (a[1] & 1) << 1 | (a[2] & 1) << 2 | (a[3] & 1) << 3) as u32
}

impl Triangle4 {
    /// A pack of `triangles` (up to four; `None` leaves a lane empty); empty lanes are
    /// never hit.
    ///
    /// # Panics
    /// If there are more than four triangles.
    pub fn new(triangles: &[Option<Triangle>]) -> Triangle4 {
        assert!(
            triangles.len() <= LANES,
            "a pack holds at most four triangles"
        );
        let mut pack = Triangle4 {
            p: [[splat(0.0); 3]; 3],
            active: [0; LANES],
        };
        for (lane, tri) in triangles.iter().enumerate() {
            let Some(tri) = tri else { continue };
            for (v, p) in [tri.p0, tri.p1, tri.p2].into_iter().enumerate() {
                for axis in 0..3 {
                    pack.p[v][axis][lane] = p[axis];
                }
            }
            if !tri.is_degenerate() {
                pack.active[lane] = u64::MAX;
            }
        }
        pack
    }

    /// The triangle in `lane` (all zero for an empty lane).
    pub fn triangle(&self, lane: usize) -> Triangle {
        let p =
            |v: usize| glam::DVec3::new(self.p[v][0][lane], self.p[v][1][lane], self.p[v][2][lane]);
        Triangle::new(p(0), p(1), p(2))
    }

    /// Bit `i` is set if lane `i` holds a triangle that can be hit.
    pub fn active(&self) -> u32 {
        bits(self.active)
    }

    /// The hits of `ray` with `0 < t <= t_max` on the four lanes, or `None` if no lane is
    /// hit: lane by lane exactly [`Triangle::intersect`] (see the module docs).
    #[inline(always)]
    pub fn intersect(&self, ray: &PreparedRay, t_max: f64) -> Option<Triangle4Hits> {
        let o = ray.ray.origin.to_array();
        let [kx, ky, kz] = ray.permutation;
        let s = ray.shear;
        let (sx, sy, sz) = (splat(s.x), splat(s.y), splat(s.z));
        let zero = splat(0.0);

        // 1-2. Translate to the ray origin and permute so the ray runs along z.
        let permute = |v: usize| {
            let p = &self.p[v];
            (
                sub(p[kx], splat(o[kx])),
                sub(p[ky], splat(o[ky])),
                sub(p[kz], splat(o[kz])),
            )
        };
        let (x0, y0, z0) = permute(0);
        let (x1, y1, z1) = permute(1);
        let (x2, y2, z2) = permute(2);

        // 3. Shear the ray onto the z axis.
        let (x0, y0) = (add(x0, mul(sx, z0)), add(y0, mul(sy, z0)));
        let (x1, y1) = (add(x1, mul(sx, z1)), add(y1, mul(sy, z1)));
        let (x2, y2) = (add(x2, mul(sx, z2)), add(y2, mul(sy, z2)));

        // 4. Edge functions; mixed signs mean the ray passes outside an edge.
        let e0 = sub(mul(x1, y2), mul(y1, x2));
        let e1 = sub(mul(x2, y0), mul(y2, x0));
        let e2 = sub(mul(x0, y1), mul(y0, x1));
        let negative = |e: F4| compare(e, zero, |x, z| x < z);
        let positive = |e: F4| compare(e, zero, |x, z| x > z);
        let mixed = and(
            or(or(negative(e0), negative(e1)), negative(e2)),
            or(or(positive(e0), positive(e1)), positive(e2)),
        );
        let mut hit = and_not(self.active, mixed);
        if !any(hit) {
            return None;
        }
        let det = add(add(e0, e1), e2);
        hit = and_not(hit, compare(det, zero, |d, z| d == z));

        // 5. Scaled distance; reject hits behind the origin.
        let (z0, z1, z2) = (mul(sz, z0), mul(sz, z1), mul(sz, z2));
        let t_scaled = add(add(mul(e0, z0), mul(e1, z1)), mul(e2, z2));
        let behind = or(
            and(
                compare(det, zero, |d, z| d < z),
                compare(t_scaled, zero, |t, z| t >= z),
            ),
            and(
                compare(det, zero, |d, z| d > z),
                compare(t_scaled, zero, |t, z| t <= z),
            ),
        );
        hit = and_not(hit, behind);
        // Most lanes that pass the edge test are the surface the ray leaves or one
        // behind it: skip the division for them.
        if !any(hit) {
            return None;
        }
        let inv_det = div(splat(1.0), det);
        let t = mul(t_scaled, inv_det);
        // The scalar test's rejections, as written there (so that a NaN `t_max` or
        // bound decides the same way).
        let beyond = or(
            compare(t, t, |a, b| a != b),
            compare(t, splat(t_max), |t, m| t > m),
        );
        hit = and_not(hit, beyond);

        // Conservative t > 0 (pbrt-v4 6.8), as in the scalar test.
        let max_z = max(max(abs(z0), abs(z1)), abs(z2));
        let max_x = max(max(abs(x0), abs(x1)), abs(x2));
        let max_y = max(max(abs(y0), abs(y1)), abs(y2));
        let delta_z = mul(splat(gamma(3)), max_z);
        let delta_x = mul(splat(gamma(5)), add(max_x, max_z));
        let delta_y = mul(splat(gamma(5)), add(max_y, max_z));
        let delta_e = mul(
            splat(2.0),
            add(
                add(mul(mul(splat(gamma(2)), max_x), max_y), mul(delta_y, max_x)),
                mul(delta_x, max_y),
            ),
        );
        let max_e = max(max(abs(e0), abs(e1)), abs(e2));
        let delta_t = mul(
            mul(
                splat(3.0),
                add(
                    add(mul(mul(splat(gamma(3)), max_e), max_z), mul(delta_e, max_z)),
                    mul(delta_z, max_e),
                ),
            ),
            abs(inv_det),
        );
        hit = and_not(hit, compare(t, delta_t, |t, d| t <= d));
        if !any(hit) {
            return None;
        }
        Some(Triangle4Hits {
            hit: bits(hit),
            t,
            b0: mul(e0, inv_det),
            b1: mul(e1, inv_det),
            b2: mul(e2, inv_det),
        })
    }
}
