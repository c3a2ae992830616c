//! Everything `rouleau theory` reports for one τ, as a serialisable summary.

use super::bifurcation::{
    a_eq, a_eq_exact, a_sat, beta_c, criticality, linearity_deviation, Criticality,
};
use super::constraints::{solve_shape, Closure};
use super::energy::{energy, Order4};
use super::units::{beta_from_eps_ad, eps_ad_from_beta, UJ_PER_J};
use crate::error::{Error, Result};
use serde::Serialize;

/// The physical inputs of the model.
#[derive(Debug, Clone, PartialEq)]
pub struct TheoryInputs {
    /// Reduced area τ.
    pub tau: f64,
    /// Bending rigidity κ in J (the model's κ∮C² convention).
    pub kappa_j: f64,
    /// Cell perimeter L in µm.
    pub perimeter_um: f64,
    /// Adhesion strengths to evaluate, as β = ε_ad L²/κ.
    pub betas: Vec<f64>,
}

/// One evaluated adhesion strength.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TheoryPoint {
    /// β = ε_ad L²/κ.
    pub(crate) beta: f64,
    /// ε_ad in µJ/m².
    pub(crate) eps_uj_m2: f64,
    /// Order-4 equilibrium amplitude A_eq (units of L1·L in y = A L1 sin); `None`
    /// where the order-4 energy has no minimum.
    pub(crate) a_eq: Option<f64>,
    /// Minimiser of the fully exact energy (exact constraints and sine integrals).
    pub(crate) a_eq_exact: Option<f64>,
    /// Physical amplitude A_eq·L1·L in µm (the model's own y = A L1 sin).
    pub(crate) amplitude_um: Option<f64>,
    /// The paper's convention A_eq·L in µm.
    pub(crate) amplitude_paper_um: Option<f64>,
    /// Order-4 equilibrium energy E* = E L/κ.
    pub(crate) energy: Option<f64>,
    /// Exact-constraint energy at `a_eq_exact`.
    pub(crate) energy_exact: Option<f64>,
    /// Why a value is missing, if one is.
    pub(crate) note: Option<String>,
}

/// The model's threshold and saturation at one τ, plus any evaluated points.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TheorySummary {
    /// Reduced area.
    pub(crate) tau: f64,
    /// Buckling threshold β_c.
    pub(crate) beta_c: f64,
    /// ε_c = κ β_c / L² in µJ/m² with κ as given (the paper's reading).
    pub(crate) eps_c_uj_m2: f64,
    /// ε_c with κ/2 — the model energy κ∮C² matched to the simulator's κ_B/2∮c².
    pub(crate) eps_c_kappa_half_uj_m2: f64,
    /// Perimeter L in µm.
    pub(crate) perimeter_um: f64,
    /// κ in J.
    pub(crate) kappa_j: f64,
    /// Forward or backward bifurcation (sign of E4 at β_c).
    pub(crate) criticality: Criticality,
    /// lim_{β→∞} A_eq (order 4).
    pub(crate) a_sat: f64,
    /// A_sat·L1(A_sat)·L in µm.
    pub(crate) a_sat_um: f64,
    /// A_sat·L in µm (the paper's "0.13 L = 3.1 µm").
    pub(crate) a_sat_paper_um: f64,
    /// Largest deviation of E_eq(β) from a straight line over [0, 4β_c],
    /// relative to E_eq's range there (the paper: "decreases linearly").
    /// `None` where the order-4 energy has no minimum somewhere in that range (subcritical τ).
    pub(crate) e_eq_linearity: Option<f64>,
    /// Order-4 coefficients at β = 0 and per unit β: (E0, E2, E4) constant and slope.
    pub(crate) order4_constant: [f64; 3],
    /// Slopes dE0/dβ, dE2/dβ, dE4/dβ.
    pub(crate) order4_per_beta: [f64; 3],
    /// Evaluated adhesion strengths.
    pub(crate) points: Vec<TheoryPoint>,
}

impl TheoryInputs {
    /// Check the inputs' domains.
    pub fn validate(&self) -> Result<()> {
        crate::model::check_tau("tau", self.tau)?;
        crate::model::positive("kappa", self.kappa_j)?;
        crate::model::positive("perimeter", self.perimeter_um)?;
        for &b in &self.betas {
            if !(b.is_finite() && b >= 0.0) {
                return Err(Error::invalid("beta", b, "must be a finite number >= 0"));
            }
        }
        Ok(())
    }

    /// β for an adhesion energy in µJ/m² with these κ and L.
    pub fn beta_of_eps(&self, eps_uj_m2: f64) -> f64 {
        beta_from_eps_ad(eps_uj_m2 / UJ_PER_J, self.kappa_j, self.perimeter_um * 1e-6)
    }

    /// ε_ad in µJ/m² for β with these κ and L.
    pub(crate) fn eps_of_beta(&self, beta: f64) -> f64 {
        eps_ad_from_beta(beta, self.kappa_j, self.perimeter_um * 1e-6) * UJ_PER_J
    }
}

impl TheorySummary {
    /// Evaluate the model.
    pub fn compute(inputs: &TheoryInputs) -> Result<Self> {
        inputs.validate()?;
        let tau = inputs.tau;
        let bc = beta_c(tau)?;
        let sat = a_sat(tau)?;
        let l = inputs.perimeter_um;
        let (c, b) = Order4::beta_parts(tau);
        let sat_l1 = solve_shape(sat, tau, Closure::PaperOrder4)?.l1;
        Ok(TheorySummary {
            tau,
            beta_c: bc,
            eps_c_uj_m2: inputs.eps_of_beta(bc),
            eps_c_kappa_half_uj_m2: 0.5 * inputs.eps_of_beta(bc),
            perimeter_um: l,
            kappa_j: inputs.kappa_j,
            criticality: criticality(tau)?,
            a_sat: sat,
            a_sat_um: sat * sat_l1 * l,
            a_sat_paper_um: sat * l,
            e_eq_linearity: linearity_deviation(tau, 4.0).ok(),
            order4_constant: [c.e0, c.e2, c.e4],
            order4_per_beta: [b.e0, b.e2, b.e4],
            points: inputs
                .betas
                .iter()
                .map(|&beta| point(inputs, beta))
                .collect(),
        })
    }
}

fn point(inputs: &TheoryInputs, beta: f64) -> TheoryPoint {
    let tau = inputs.tau;
    let l = inputs.perimeter_um;
    let order4 = a_eq(beta, tau);
    let exact = a_eq_exact(beta, tau, Closure::ExactSine).ok();
    let note = order4.as_ref().err().map(|e| e.to_string());
    let a = order4.ok();
    let l1 = a
        .and_then(|a| solve_shape(a, tau, Closure::PaperOrder4).ok())
        .map(|s| s.l1);
    TheoryPoint {
        beta,
        eps_uj_m2: inputs.eps_of_beta(beta),
        a_eq: a,
        a_eq_exact: exact,
        amplitude_um: a.zip(l1).map(|(a, l1)| a * l1 * l),
        amplitude_paper_um: a.map(|a| a * l),
        energy: a.map(|a| Order4::new(beta, tau).energy(a)),
        energy_exact: exact.and_then(|a| energy(a, beta, tau, Closure::ExactSine).ok()),
        note,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_for_the_paper_cell() {
        let inputs = TheoryInputs {
            tau: 0.65,
            kappa_j: 4e-19,
            perimeter_um: 24.0,
            betas: vec![0.0, 9544.5],
        };
        let s = TheorySummary::compute(&inputs).unwrap();
        assert!((s.eps_c_uj_m2 - 3.31).abs() < 0.01);
        assert!((s.eps_c_kappa_half_uj_m2 - 1.657).abs() < 0.01);
        assert_eq!(s.points[0].a_eq, Some(0.0));
        assert!((s.points[1].a_eq.unwrap() - 0.1063).abs() < 1e-4);
        // Paper: "saturates at ~0.13 L = 3.1 µm"; the model's own amplitude is A L1 L.
        assert!(
            (s.a_sat_paper_um - 3.07).abs() < 0.02,
            "{}",
            s.a_sat_paper_um
        );
        assert!(s.a_sat_um > 0.7 && s.a_sat_um < 0.9, "{}", s.a_sat_um);
        let beta = inputs.beta_of_eps(3.31);
        assert!((inputs.eps_of_beta(beta) - 3.31).abs() < 1e-12);
    }

    #[test]
    fn bad_inputs_are_named() {
        let bad = TheoryInputs {
            tau: 0.65,
            kappa_j: -1.0,
            perimeter_um: 24.0,
            betas: vec![],
        };
        let msg = TheorySummary::compute(&bad).unwrap_err().to_string();
        assert!(msg.contains("kappa") && msg.contains("-1"), "{msg}");
        let no_buckling = TheoryInputs {
            tau: 0.8,
            kappa_j: 4e-19,
            perimeter_um: 24.0,
            betas: vec![],
        };
        assert!(TheorySummary::compute(&no_buckling)
            .unwrap_err()
            .to_string()
            .contains("0.8"));
    }
}
