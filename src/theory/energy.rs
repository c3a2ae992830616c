//! The model's energy E*(A; β, τ): exact under the constraints, and its
//! order-4 Taylor expansion.

use super::constraints::{solve_shape, Closure};
use crate::error::Result;
use std::f64::consts::PI;

/// E* = −β L1 ℓ(A) + 2π/R + b(A)/L1 with R, L1 from the exact constraints.
pub(crate) fn energy(a: f64, beta: f64, tau: f64, closure: Closure) -> Result<f64> {
    let sh = solve_shape(a, tau, closure)?;
    Ok(-beta * sh.l1 * closure.contact_length(a) + 2.0 * PI / sh.r + closure.bending(a) / sh.l1)
}

/// The order-4 expansion E* ≈ E0 + E2 A² + E4 A⁴.
///
/// Derived symbolically (sympy: series of the exact-constraint energy in A,
/// s = √(1 − τ)):
/// - E0 = −βs/2 − 4π²/(s − 1)
/// - E2 = −β π²(2s − 1)/4 + 2π⁴(9s − 8)/(s(s − 1))
/// - E4 = β π⁴(5s² + s − 1)/(16s) − π⁶(84s² − 95s + 16)/(2s²(s − 1))
///
/// The β-terms and E2 agree with the paper's printed expansion; its
/// β-independent A⁴ terms are garbled in print (a missing operator), which is
/// why they are derived, not transcribed. Both closures share this expansion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Order4 {
    /// A⁰ coefficient.
    pub(crate) e0: f64,
    /// A² coefficient.
    pub(crate) e2: f64,
    /// A⁴ coefficient.
    pub(crate) e4: f64,
}

impl Order4 {
    /// The coefficients at (β, τ).
    pub(crate) fn new(beta: f64, tau: f64) -> Self {
        let (b0, b1) = Self::beta_parts(tau);
        Order4 {
            e0: b0.e0 + beta * b1.e0,
            e2: b0.e2 + beta * b1.e2,
            e4: b0.e4 + beta * b1.e4,
        }
    }

    /// The coefficients split as (β-independent part, part per unit β):
    /// every coefficient is affine in β.
    pub(crate) fn beta_parts(tau: f64) -> (Order4, Order4) {
        let s = (1.0 - tau).sqrt();
        let (p2, p4, p6) = (PI * PI, PI.powi(4), PI.powi(6));
        let constant = Order4 {
            e0: -4.0 * p2 / (s - 1.0),
            e2: 2.0 * p4 * (9.0 * s - 8.0) / (s * (s - 1.0)),
            e4: -p6 * (84.0 * s * s - 95.0 * s + 16.0) / (2.0 * s * s * (s - 1.0)),
        };
        let per_beta = Order4 {
            e0: -s / 2.0,
            e2: -p2 * (2.0 * s - 1.0) / 4.0,
            e4: p4 * (5.0 * s * s + s - 1.0) / (16.0 * s),
        };
        (constant, per_beta)
    }

    /// E0 + E2 A² + E4 A⁴.
    pub(crate) fn energy(&self, a: f64) -> f64 {
        let a2 = a * a;
        self.e0 + a2 * (self.e2 + a2 * self.e4)
    }

    /// The non-zero stationary amplitude √(−E2/2E4), if real.
    pub(crate) fn stationary_amplitude(&self) -> Option<f64> {
        let a2 = -self.e2 / (2.0 * self.e4);
        (a2 > 0.0 && a2.is_finite()).then(|| a2.sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Taylor coefficients of an even function f(A) from samples at small A:
    /// fit f(A) − f(0) = c2 A² + c4 A⁴ + c6 A⁶ by least squares in A².
    fn even_coefficients(f: impl Fn(f64) -> f64) -> (f64, f64, f64) {
        let f0 = f(0.0);
        let hs = [0.004, 0.006, 0.008, 0.010, 0.012];
        let rows: Vec<([f64; 3], f64)> = hs
            .iter()
            .map(|&h: &f64| ([h * h, h.powi(4), h.powi(6)], f(h) - f0))
            .collect();
        let mut m = nalgebra::Matrix3::zeros();
        let mut r = nalgebra::Vector3::zeros();
        for (x, y) in &rows {
            for i in 0..3 {
                r[i] += x[i] * y;
                for j in 0..3 {
                    m[(i, j)] += x[i] * x[j];
                }
            }
        }
        let c = m.lu().solve(&r).unwrap();
        (f0, c[0], c[1])
    }

    #[test]
    fn expansion_matches_the_exact_constraint_energy() {
        for closure in [Closure::PaperOrder4, Closure::ExactSine] {
            for &tau in &[0.45, 0.6, 0.65, 0.72] {
                for &beta in &[0.0, 2000.0, 6000.0] {
                    let (e0, e2, e4) =
                        even_coefficients(|a| energy(a, beta, tau, closure).unwrap());
                    let o = Order4::new(beta, tau);
                    assert!(
                        (e0 - o.e0).abs() < 1e-9 * o.e0.abs().max(1.0),
                        "E0 {e0} vs {}",
                        o.e0
                    );
                    assert!(
                        (e2 - o.e2).abs() < 1e-5 * o.e2.abs().max(100.0),
                        "E2 {e2} vs {} (tau {tau}, beta {beta})",
                        o.e2
                    );
                    assert!(
                        (e4 - o.e4).abs() < 2e-3 * o.e4.abs().max(1e4),
                        "E4 {e4} vs {} (tau {tau}, beta {beta})",
                        o.e4
                    );
                }
            }
        }
    }

    #[test]
    fn flat_energy_is_the_stadium() {
        // A = 0: E = 2π/R0 − β L1 with R0 = (1 − s)/2π, L1 = s/2.
        let (tau, beta) = (0.6, 1234.0);
        let s = (1.0f64 - tau).sqrt();
        let expected = 4.0 * PI * PI / (1.0 - s) - beta * s / 2.0;
        assert!((Order4::new(beta, tau).e0 - expected).abs() < 1e-9);
        assert!((energy(0.0, beta, tau, Closure::PaperOrder4).unwrap() - expected).abs() < 1e-9);
    }
}
