//! Threshold, equilibrium amplitude and equilibrium energy of the model
//! (paper eqs. betac and Aeq), from the order-4 energy and from the
//! exact-constraint energy.

use super::constraints::Closure;
use super::energy::{energy, Order4};
use crate::error::{Error, Result};
use argmin::core::{CostFunction, Executor};
use argmin::solver::brent::BrentOpt;
use serde::Serialize;
use std::f64::consts::PI;

/// The threshold β_c where E2 changes sign:
/// β_c = 8π²(9s − 8) / (s(s − 1)(2s − 1)), s = √(1 − τ).
///
/// Errors where the model has no threshold: τ ≥ 3/4 (the adhesion term then
/// stabilises the flat contact: no buckling) and τ ≤ 1 − (8/9)² (the flat
/// contact is unstable even without adhesion).
/// The paper's check values (Supplementary, "Analytical model") are
/// β_c(0.60) = 2959.1 and β_c(0.65) = 4772.3; the unit tests hold them.
pub(crate) fn beta_c(tau: f64) -> Result<f64> {
    crate::model::check_tau("tau", tau)?;
    let (c, b) = Order4::beta_parts(tau);
    let bc = -c.e2 / b.e2;
    if tau >= 0.75 {
        return Err(Error::NoSolution(format!(
            "tau = {tau}: the model does not buckle for tau >= 0.75 (beta_c diverges at 3/4)"
        )));
    }
    if !(bc.is_finite() && bc > 0.0) {
        return Err(Error::NoSolution(format!(
            "tau = {tau}: the model's flat contact is unstable without adhesion (tau <= {:.4})",
            1.0 - (8.0f64 / 9.0).powi(2)
        )));
    }
    Ok(bc)
}

/// The paper's printed eq. (betac), kept verbatim to test against [`beta_c`]:
/// 8π²(9√(1−τ) − 8) / (−2√(1−τ)τ + 3τ + 3√(1−τ) − 3).
#[cfg(test)]
pub(crate) fn beta_c_paper(tau: f64) -> f64 {
    let s = (1.0 - tau).sqrt();
    8.0 * PI * PI * (9.0 * s - 8.0) / (-2.0 * s * tau + 3.0 * tau + 3.0 * s - 3.0)
}

/// The order-4 equilibrium amplitude: 0 below β_c, √(−E2/2E4) above it.
/// Errors when the order-4 energy has no minimum (E4 ≤ 0 above β_c: the
/// subcritical side, where the expansion is unbounded below).
pub(crate) fn a_eq(beta: f64, tau: f64) -> Result<f64> {
    let bc = beta_c(tau)?;
    if beta <= bc {
        return Ok(0.0);
    }
    let o = Order4::new(beta, tau);
    if o.e4 <= 0.0 {
        return Err(Error::NoSolution(format!(
            "beta = {beta}, tau = {tau}: the order-4 energy has no minimum (E4 = {:.3e} <= 0)",
            o.e4
        )));
    }
    o.stationary_amplitude()
        .ok_or_else(|| Error::NoSolution(format!("beta = {beta}, tau = {tau}: no real amplitude")))
}

/// The paper's printed eq. (Aeq) for β ≥ β_c, kept verbatim to test against [`a_eq`].
#[cfg(test)]
pub(crate) fn a_eq_paper(beta: f64, tau: f64) -> f64 {
    let s = (1.0 - tau).sqrt();
    let num = beta * (4.0 * s - 2.0) + 16.0 * PI * PI * (1.0 / (1.0 - s) - 8.0 / s);
    let den = (beta * tau * (-5.0 * s * tau - tau + 4.0 * s + 1.0)
        + 8.0 * PI * PI * (5.0 * (s + 1.0) + (11.0 - 84.0 * s) * tau))
        / ((1.0 - tau) * tau);
    num.sqrt() / (PI * den.sqrt())
}

/// The saturation amplitude lim_{β→∞} A_eq = √(2s(2s − 1) / (π²(5s² + s − 1))).
pub(crate) fn a_sat(tau: f64) -> Result<f64> {
    beta_c(tau)?;
    let (_, b) = Order4::beta_parts(tau);
    let a2 = -b.e2 / (2.0 * b.e4);
    (a2 > 0.0)
        .then(|| a2.sqrt())
        .ok_or_else(|| Error::NoSolution(format!("tau = {tau}: no saturation amplitude")))
}

/// The order-4 equilibrium energy E(A_eq) (the flat branch below β_c).
pub(crate) fn e_eq(beta: f64, tau: f64) -> Result<f64> {
    Ok(Order4::new(beta, tau).energy(a_eq(beta, tau)?))
}

/// Nature of the bifurcation at β_c, from the sign of E4(β_c).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub(crate) enum Criticality {
    /// E4(β_c) > 0: forward bifurcation, A_eq grows continuously from 0.
    Supercritical,
    /// E4(β_c) < 0: backward bifurcation; the order-4 model has no small stable buckled state.
    Subcritical,
}

/// Whether the model's bifurcation is forward or backward at `tau`.
pub(crate) fn criticality(tau: f64) -> Result<Criticality> {
    let bc = beta_c(tau)?;
    Ok(if Order4::new(bc, tau).e4 > 0.0 {
        Criticality::Supercritical
    } else {
        Criticality::Subcritical
    })
}

/// Largest amplitude at which a closure is physical: the paper's order-4
/// bending polynomial 8π⁴A² − 20π⁶A⁴ peaks at A = √0.2/π ≈ 0.142 and falls
/// (to negative bending energies) beyond it.
fn max_amplitude(closure: Closure) -> f64 {
    match closure {
        Closure::PaperOrder4 => 0.2f64.sqrt() / PI,
        Closure::ExactSine => 0.5,
    }
}

/// The global minimum over A of the exact-constraint energy (no expansion)
/// within the closure's physical range: a grid, then Brent's method around
/// the best node. With [`Closure::ExactSine`] this is the model with nothing
/// truncated; with the paper's polynomials the higher orders they imply are
/// strongly negative, and the minimum near the order-4 A_eq can disappear.
pub(crate) fn a_eq_exact(beta: f64, tau: f64, closure: Closure) -> Result<f64> {
    crate::model::check_tau("tau", tau)?;
    const GRID: usize = 200;
    let hi = max_amplitude(closure);
    let nodes: Vec<(f64, f64)> = (0..=GRID)
        .map(|i| hi * i as f64 / GRID as f64)
        .map_while(|a| energy(a, beta, tau, closure).ok().map(|e| (a, e)))
        .collect();
    let best = (0..nodes.len())
        .min_by(|&i, &j| nodes[i].1.total_cmp(&nodes[j].1))
        .ok_or_else(|| Error::NoSolution(format!("tau = {tau}: no valid model shape")))?;
    if best == 0 {
        return Ok(0.0);
    }
    let (lo, up) = (nodes[best - 1].0, nodes[(best + 1).min(nodes.len() - 1)].0);
    let cost = ExactCost { beta, tau, closure };
    let solver = BrentOpt::new(lo, up).set_tolerance(1e-10, 1e-12);
    let res = Executor::new(cost, solver)
        .configure(|s| s.max_iters(200))
        .run()
        .map_err(|e| Error::NoSolution(format!("minimising the exact energy: {e}")))?;
    Ok(res.state.best_param.unwrap_or(nodes[best].0))
}

struct ExactCost {
    beta: f64,
    tau: f64,
    closure: Closure,
}

impl CostFunction for ExactCost {
    type Param = f64;
    type Output = f64;
    fn cost(&self, a: &f64) -> std::result::Result<f64, argmin::core::Error> {
        // Outside the valid range the energy is +∞, which Brent treats as a wall.
        Ok(energy(*a, self.beta, self.tau, self.closure).unwrap_or(f64::INFINITY))
    }
}

/// How far E_eq(β) is from a straight line: the largest |E_eq − least-squares
/// line| over β ∈ [0, k β_c], relative to the range of E_eq there. The paper
/// says E_eq "decreases linearly with β".
pub(crate) fn linearity_deviation(tau: f64, k: f64) -> Result<f64> {
    let bc = beta_c(tau)?;
    let pts = (0..=400)
        .map(|i| k * bc * i as f64 / 400.0)
        .map(|b| e_eq(b, tau).map(|e| (b, e)))
        .collect::<Result<Vec<(f64, f64)>>>()?;
    let n = pts.len() as f64;
    let (mx, my) = pts
        .iter()
        .fold((0.0, 0.0), |(a, b), p| (a + p.0 / n, b + p.1 / n));
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let slope = sxy / sxx;
    let range = pts.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max)
        - pts.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    let worst = pts
        .iter()
        .map(|p| (p.1 - my - slope * (p.0 - mx)).abs())
        .fold(0.0, f64::max);
    Ok(worst / range)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_check_values() {
        assert!((beta_c(0.60).unwrap() - 2959.1).abs() < 0.1);
        assert!((beta_c(0.65).unwrap() - 4772.3).abs() < 0.1);
        let a60 = a_eq(2.0 * beta_c(0.60).unwrap(), 0.60).unwrap();
        let a65 = a_eq(2.0 * beta_c(0.65).unwrap(), 0.65).unwrap();
        assert!((a60 - 0.1283).abs() < 1e-4, "A_eq(0.60) = {a60}");
        assert!((a65 - 0.1063).abs() < 1e-4, "A_eq(0.65) = {a65}");
        assert!((a_sat(0.60).unwrap() - 0.144).abs() < 5e-4);
        assert!((a_sat(0.65).unwrap() - 0.128).abs() < 5e-4);
    }

    #[test]
    fn printed_formulas_agree_with_the_order4_minimum() {
        // τ ∈ [0.4, 0.75): β_c from E2 = 0, the paper's eq. betac; A_eq = the
        // minimiser of E0 + E2A² + E4A⁴ found by a dense scan, the paper's eq. Aeq.
        for i in 0..=34 {
            let tau = 0.40 + 0.01 * i as f64;
            let bc = beta_c(tau).unwrap();
            assert!((bc - beta_c_paper(tau)).abs() < 1e-9 * bc, "tau {tau}");
            for &f in &[1.2, 2.0, 4.0, 20.0] {
                let beta = f * bc;
                let o = Order4::new(beta, tau);
                if o.e4 <= 0.0 {
                    assert!(a_eq(beta, tau).is_err());
                    continue;
                }
                let scan = (0..=200_000)
                    .map(|k| k as f64 / 200_000.0)
                    .min_by(|&x, &y| o.energy(x).total_cmp(&o.energy(y)))
                    .unwrap();
                let a = a_eq(beta, tau).unwrap();
                assert!(
                    (a - scan).abs() < 5e-6,
                    "tau {tau} beta {beta}: {a} vs scan {scan}"
                );
                assert!((a - a_eq_paper(beta, tau)).abs() < 1e-10 * a.max(1e-3));
            }
        }
    }

    #[test]
    fn a2_coefficient_of_the_exact_energy_changes_sign_at_beta_c() {
        // Second difference of the exact-constraint energy at A = 0.
        for closure in [Closure::PaperOrder4, Closure::ExactSine] {
            for &tau in &[0.5, 0.6, 0.65, 0.7] {
                let bc = beta_c(tau).unwrap();
                let h = 1e-3;
                let c2 = |beta: f64| {
                    let e = |a| energy(a, beta, tau, closure).unwrap();
                    (e(h) - e(0.0)) / (h * h)
                };
                assert!(c2(0.99 * bc) > 0.0 && c2(1.01 * bc) < 0.0, "tau {tau}");
            }
        }
    }

    #[test]
    fn equilibrium_energy_is_nearly_linear_in_beta() {
        // Paper: "the energy of the equilibrium configuration decreases linearly with β".
        // Over [0, 4β_c] the deviation from the best straight line stays below
        // 0.5% of the energy's range (measured: see `linearity_deviation`).
        for &tau in &[0.6, 0.65] {
            let dev = linearity_deviation(tau, 4.0).unwrap();
            assert!(dev < 5e-3, "tau {tau}: deviation {dev}");
        }
    }

    #[test]
    fn exact_minimum_tracks_the_order4_minimum_near_threshold() {
        // Close above a supercritical threshold the expansion is accurate, and
        // the error grows like the next order as β moves away from β_c.
        let tau = 0.65;
        let bc = beta_c(tau).unwrap();
        let rel = |f: f64| {
            let a4 = a_eq(f * bc, tau).unwrap();
            let ax = a_eq_exact(f * bc, tau, Closure::ExactSine).unwrap();
            (ax - a4).abs() / a4
        };
        assert!(rel(1.02) < 0.01, "{}", rel(1.02));
        assert!(rel(1.05) < 0.03, "{}", rel(1.05));
        assert!(rel(2.0) > rel(1.05));
        assert_eq!(a_eq_exact(0.5 * bc, tau, Closure::ExactSine).unwrap(), 0.0);
    }

    #[test]
    fn no_threshold_outside_the_model() {
        assert!(beta_c(0.75).is_err());
        assert!(beta_c(0.8).is_err());
        assert!(beta_c(0.15).is_err());
        assert!(beta_c(1.5).is_err());
        assert_eq!(criticality(0.65).unwrap(), Criticality::Supercritical);
    }
}
