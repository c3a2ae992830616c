//! Conversions between the model's dimensionless numbers and physical units.

use crate::error::Result;
use crate::model::{check_tau, positive};
use std::f64::consts::PI;

/// Perimeter L = 2π R0 / √τ of a cell with effective radius R0 = √(S/π).
pub fn perimeter_from_r0(r0: f64, tau: f64) -> Result<f64> {
    positive("r0", r0)?;
    check_tau("tau", tau)?;
    Ok(2.0 * PI * r0 / tau.sqrt())
}

/// β = ε_ad L²/κ (all SI).
pub(crate) fn beta_from_eps_ad(eps_ad_j_m2: f64, kappa_j: f64, perimeter_m: f64) -> f64 {
    eps_ad_j_m2 * perimeter_m * perimeter_m / kappa_j
}

/// ε_ad = κ β / L² (all SI).
pub(crate) fn eps_ad_from_beta(beta: f64, kappa_j: f64, perimeter_m: f64) -> f64 {
    kappa_j * beta / (perimeter_m * perimeter_m)
}

/// J/m² → µJ/m².
pub(crate) const UJ_PER_J: f64 = 1e6;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_thresholds_in_physical_units() {
        // κ = 4e-19 J, L = 24 µm: ε_c = 2.05 and 3.31 µJ/m² (paper: "~2" and "~3.2").
        let (kappa, l) = (4e-19, 24e-6);
        let e60 = eps_ad_from_beta(crate::theory::beta_c(0.60).unwrap(), kappa, l) * UJ_PER_J;
        let e65 = eps_ad_from_beta(crate::theory::beta_c(0.65).unwrap(), kappa, l) * UJ_PER_J;
        assert!((e60 - 2.05).abs() < 0.01, "{e60}");
        assert!((e65 - 3.31).abs() < 0.01, "{e65}");
        let b = beta_from_eps_ad(e65 / UJ_PER_J, kappa, l);
        assert!((b - crate::theory::beta_c(0.65).unwrap()).abs() < 1e-9);
    }

    #[test]
    fn perimeter_of_the_paper_cell() {
        // R0 = 3 µm: L ≈ 23.4 µm at τ = 0.65 and 24.3 µm at 0.60 (docs/design.md).
        assert!((perimeter_from_r0(3.0, 0.65).unwrap() - 23.38).abs() < 0.01);
        assert!((perimeter_from_r0(3.0, 0.60).unwrap() - 24.33).abs() < 0.01);
        assert!(perimeter_from_r0(-3.0, 0.6).is_err());
    }
}
