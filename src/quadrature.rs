//! Gauss-Legendre quadrature on `[-1, 1]`.
//!
//! Used wherever an integral over `mu = cos theta` is needed: normalisation of phase
//! functions, the asymmetry parameter by quadrature, phase-function tables. An
//! `n`-point rule integrates polynomials of degree `2n - 1` exactly, and `|S1|^2 +
//! |S2|^2` of an `N`-term Mie series is a polynomial of degree `2N` in `mu`, so
//! `N + 2` nodes integrate a Mie phase function to rounding error.

/// An `n`-point Gauss-Legendre rule: `integral f(x) dx ~ sum w_i f(x_i)` on `[-1, 1]`.
#[derive(Debug, Clone, PartialEq)]
pub struct GaussLegendre {
    /// Nodes `x_i`, ascending.
    pub nodes: Vec<f64>,
    /// Weights `w_i`, summing to 2.
    pub weights: Vec<f64>,
}

/// Nodes and weights of the `n`-point Gauss-Legendre rule on `[-1, 1]`, nodes
/// ascending.
///
/// Nodes are the roots of `P_n`, found by Newton's method from Tricomi's initial
/// approximation `cos(pi (4k - 1) / (4n + 2))` (Abramowitz & Stegun 22.16.6), with
/// `P_n` and `P_n'` from the three-term recurrence; weights `2 / ((1 - x^2) P_n'(x)^2)`
/// (A&S 25.4.29). Accurate to a few ulp for `n` up to about 1e5; cost `O(n^2)`.
pub fn gauss_legendre(n: usize) -> GaussLegendre {
    let mut nodes = vec![0.0; n];
    let mut weights = vec![0.0; n];
    let nf = n as f64;
    for k in 0..n.div_ceil(2) {
        // k-th root from the top.
        let mut x = (std::f64::consts::PI * (4.0 * k as f64 + 3.0) / (4.0 * nf + 2.0)).cos();
        let mut dp = 0.0;
        for _ in 0..100 {
            let (p, d) = legendre_and_derivative(n, x);
            dp = d;
            let dx = p / d;
            x -= dx;
            if dx.abs() <= 1e-16 * x.abs().max(1e-300) {
                let (_, d) = legendre_and_derivative(n, x);
                dp = d;
                break;
            }
        }
        let w = 2.0 / ((1.0 - x * x) * dp * dp);
        nodes[n - 1 - k] = x;
        weights[n - 1 - k] = w;
        nodes[k] = -x;
        weights[k] = w;
    }
    if n % 2 == 1 {
        nodes[n / 2] = 0.0;
    }
    GaussLegendre { nodes, weights }
}

/// `P_n(x)` and `P_n'(x)` by the recurrence `(k+1) P_{k+1} = (2k+1) x P_k - k P_{k-1}`.
fn legendre_and_derivative(n: usize, x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, x);
    if n == 0 {
        return (1.0, 0.0);
    }
    for k in 1..n {
        let kf = k as f64;
        let p2 = ((2.0 * kf + 1.0) * x * p1 - kf * p0) / (kf + 1.0);
        p0 = p1;
        p1 = p2;
    }
    let d = n as f64 * (x * p1 - p0) / (x * x - 1.0);
    (p1, d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integrates_polynomials_exactly() {
        // int_{-1}^{1} x^k dx = 2/(k+1) for even k, 0 for odd k.
        for n in [1, 2, 5, 16, 101] {
            let GaussLegendre {
                nodes: x,
                weights: w,
            } = gauss_legendre(n);
            for k in 0..(2 * n) {
                let got: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(k as i32)).sum();
                let want = if k % 2 == 0 {
                    2.0 / (k as f64 + 1.0)
                } else {
                    0.0
                };
                assert!((got - want).abs() < 1e-13, "n={n} k={k}: {got} vs {want}");
            }
        }
    }

    #[test]
    fn weights_sum_to_two_and_nodes_ascend() {
        let GaussLegendre {
            nodes: x,
            weights: w,
        } = gauss_legendre(1000);
        assert!((w.iter().sum::<f64>() - 2.0).abs() < 1e-13);
        assert!(x.windows(2).all(|p| p[0] < p[1]));
    }
}
