//! Shape of one model cell: R and L1 from the perimeter and area constraints.

use crate::error::{Error, Result};
use std::f64::consts::PI;

/// How the contact zone's length and bending energy depend on A.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) enum Closure {
    /// The paper's order-4 polynomials: ℓ = 1 + π²A² − ¾π⁴A⁴, b = 8π⁴A² − 20π⁶A⁴.
    #[default]
    PaperOrder4,
    /// The exact arclength and ∫C² ds of one sine period.
    ExactSine,
}

/// Quadrature points for the periodic sine integrals (trapezoid: spectrally accurate).
const SINE_QUADRATURE: usize = 96;

impl Closure {
    /// Contact length per L1: (1/L1)∫√(1 + y'²) dx.
    pub(crate) fn contact_length(&self, a: f64) -> f64 {
        let p2 = (PI * a).powi(2);
        match self {
            Closure::PaperOrder4 => 1.0 + p2 - 0.75 * p2 * p2,
            Closure::ExactSine => periodic_mean(|t| (1.0 + 4.0 * p2 * t.cos().powi(2)).sqrt()),
        }
    }

    /// Contact-zone bending energy times L1: L1 ∫ C² ds.
    pub(crate) fn bending(&self, a: f64) -> f64 {
        let p2 = (PI * a).powi(2);
        match self {
            Closure::PaperOrder4 => 8.0 * PI.powi(4) * a * a - 20.0 * PI.powi(6) * a.powi(4),
            Closure::ExactSine => {
                16.0 * PI.powi(4)
                    * a
                    * a
                    * periodic_mean(|t| {
                        t.sin().powi(2) / (1.0 + 4.0 * p2 * t.cos().powi(2)).powf(2.5)
                    })
            }
        }
    }
}

/// Mean of a 2π-periodic function by the trapezoid rule.
fn periodic_mean(f: impl Fn(f64) -> f64) -> f64 {
    (0..SINE_QUADRATURE)
        .map(|k| f(2.0 * PI * k as f64 / SINE_QUADRATURE as f64))
        .sum::<f64>()
        / SINE_QUADRATURE as f64
}

/// Cap radius R and straight length L1 of one cell, in units of L.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Shape {
    /// Cap radius R/L.
    pub(crate) r: f64,
    /// Straight length L1/L (also the contact zone's projected length).
    pub(crate) l1: f64,
}

/// Solve the constraints exactly for amplitude `a` at reduced area `tau`.
///
/// With P = 1 + ℓ(A), eliminating L1 = (1 − 2πR)/P from the area constraint
/// gives π(4 − P)R² − 2R + τP/4π = 0, whose smaller root is the cell's R.
pub(crate) fn solve_shape(a: f64, tau: f64, closure: Closure) -> Result<Shape> {
    crate::model::check_tau("tau", tau)?;
    if !(a.is_finite() && a >= 0.0) {
        return Err(Error::invalid(
            "A",
            a,
            "the amplitude must be a finite number >= 0",
        ));
    }
    let p = 1.0 + closure.contact_length(a);
    let q = 4.0 - p;
    let disc = 1.0 - q * p * tau / 4.0;
    if !(disc >= 0.0 && q > 0.0) {
        return Err(Error::NoSolution(format!(
            "no real cell shape for A = {a}, tau = {tau}"
        )));
    }
    // Rationalised smaller root, stable for small q: R = τP/4π / (1 + √disc).
    let r = tau * p / (4.0 * PI) / (1.0 + disc.sqrt());
    let l1 = (1.0 - 2.0 * PI * r) / p;
    if !(r > 0.0 && l1 > 0.0) {
        return Err(Error::NoSolution(format!(
            "the model cell degenerates (R = {r:.4}, L1 = {l1:.4}) at A = {a}, tau = {tau}"
        )));
    }
    Ok(Shape { r, l1 })
}

/// The paper's order-4 expansion of R(A) (eq. Rexpr), with s = √(1 − τ).
#[cfg(test)]
pub(crate) fn r_order4(a: f64, tau: f64) -> f64 {
    let s = (1.0 - tau).sqrt();
    (1.0 - s) / (2.0 * PI) + 0.25 * a * a * PI * (1.0 - s)
        - PI.powi(3) * a.powi(4) * (1.0 - s) * (1.0 + 2.0 * s) / (16.0 * s)
}

/// The paper's order-4 expansion of L1(A) (eq. L1expr), with s = √(1 − τ).
#[cfg(test)]
pub(crate) fn l1_order4(a: f64, tau: f64) -> f64 {
    let s = (1.0 - tau).sqrt();
    0.5 * s - PI * PI * a * a / 4.0 + a.powi(4) * PI.powi(4) * (s * s + 3.0 * s + 1.0) / (16.0 * s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_cell_is_a_stadium() {
        // A = 0: R = (1 − s)/2π, L1 = s/2, and the constraints hold.
        for &tau in &[0.4, 0.6, 0.65, 0.9] {
            let s = (1.0f64 - tau).sqrt();
            let sh = solve_shape(0.0, tau, Closure::PaperOrder4).unwrap();
            assert!((sh.r - (1.0 - s) / (2.0 * PI)).abs() < 1e-14);
            assert!((sh.l1 - s / 2.0).abs() < 1e-14);
            assert!((PI * sh.r * sh.r + 2.0 * sh.r * sh.l1 - tau / (4.0 * PI)).abs() < 1e-14);
        }
    }

    #[test]
    fn constraints_hold_for_both_closures() {
        for closure in [Closure::PaperOrder4, Closure::ExactSine] {
            for &(a, tau) in &[(0.05, 0.6), (0.12, 0.65), (0.2, 0.5)] {
                let sh = solve_shape(a, tau, closure).unwrap();
                let per = 2.0 * PI * sh.r + sh.l1 * (1.0 + closure.contact_length(a));
                let area = PI * sh.r * sh.r + 2.0 * sh.r * sh.l1;
                assert!((per - 1.0).abs() < 1e-13 && (area - tau / (4.0 * PI)).abs() < 1e-14);
            }
        }
    }

    #[test]
    fn paper_series_match_the_exact_solution_to_order_four() {
        // The residual of the order-4 series must shrink like A⁶.
        let tau = 0.6;
        let err = |a: f64| {
            let sh = solve_shape(a, tau, Closure::PaperOrder4).unwrap();
            (
                (sh.r - r_order4(a, tau)).abs(),
                (sh.l1 - l1_order4(a, tau)).abs(),
            )
        };
        let (r1, l1) = err(0.02);
        let (r2, l2) = err(0.01);
        assert!(
            r1 / r2 > 40.0 && l1 / l2 > 40.0,
            "ratios {} {}",
            r1 / r2,
            l1 / l2
        );
    }

    #[test]
    fn exact_sine_integrals_expand_like_the_paper() {
        // ℓ and b agree with the order-4 polynomials up to O(A⁶).
        let a: f64 = 0.01;
        let dl = Closure::ExactSine.contact_length(a) - Closure::PaperOrder4.contact_length(a);
        let db = Closure::ExactSine.bending(a) - Closure::PaperOrder4.bending(a);
        assert!(dl.abs() < 10.0 * (PI * a).powi(6), "dl = {dl}");
        assert!(db.abs() < 1e3 * (PI * a).powi(6), "db = {db}");
        // The exact arclength of one period: (2/π)·E(m) with E the complete elliptic
        // integral of the second kind; at 2πA = 1, E(−1) = 1.9100988945138562.
        let a1 = 1.0 / (2.0 * PI);
        let expected = 2.0 / PI * 1.910_098_894_513_856_2;
        assert!((Closure::ExactSine.contact_length(a1) - expected).abs() < 1e-12);
    }

    #[test]
    fn rejects_bad_input() {
        assert!(solve_shape(0.1, 1.2, Closure::PaperOrder4).is_err());
        assert!(solve_shape(-0.1, 0.6, Closure::PaperOrder4).is_err());
        assert!(solve_shape(f64::NAN, 0.6, Closure::PaperOrder4).is_err());
    }
}
