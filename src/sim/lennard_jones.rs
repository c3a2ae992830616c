//! Lennard-Jones membrane–membrane interaction: the pair potential and its
//! conversions to the macroscopic adhesion energy (paper, "Modelling and
//! numerical methods", eqs. LJpotential–LJforce and the flat-plate integrals).
//!
//! φ(r) = 4ε[(σ/r)¹² − (σ/r)⁶] is an energy per (length × length × length in
//! the invariant direction), so ε is in J/m³. Integrating φ over an infinite
//! straight line at distance d gives the energy per unit length of a point
//! facing a flat membrane; its zero-force distance is d0 = (231/160)^(1/6) σ
//! and its depth there is ε_ad = 1.89273 ε σ, the adhesion energy per area
//! of two flat membranes. The test `constants_from_line_integral` derives
//! both numbers by quadrature instead of trusting the closed forms below.

use crate::error::{Error, Result};
use crate::model::D0Reading;
use std::f64::consts::PI;

/// d0/σ for the zero-force distance of two flat membranes: (231/160)^(1/6).
pub(crate) fn zero_force_ratio() -> f64 {
    (231.0_f64 / 160.0).powf(1.0 / 6.0)
}

/// r*/σ for the minimum of the pair potential: 2^(1/6).
pub(crate) fn potential_minimum_ratio() -> f64 {
    2.0_f64.powf(1.0 / 6.0)
}

/// ε_ad / (ε σ) = 48·5^(5/6)·6^(1/6) / (11·77^(5/6)) · π ≈ 1.89273.
pub(crate) fn adhesion_factor() -> f64 {
    48.0 * 5.0_f64.powf(5.0 / 6.0) * 6.0_f64.powf(1.0 / 6.0) / (11.0 * 77.0_f64.powf(5.0 / 6.0))
        * PI
}

/// The pair potential φ(r) = 4ε[(σ/r)¹² − (σ/r)⁶].
#[cfg(test)]
pub(crate) fn pair_potential(r: f64, epsilon: f64, sigma: f64) -> f64 {
    let s6 = (sigma / r).powi(6);
    4.0 * epsilon * (s6 * s6 - s6)
}

/// dφ/dr.
#[cfg(test)]
pub(crate) fn pair_potential_derivative(r: f64, epsilon: f64, sigma: f64) -> f64 {
    let s6 = (sigma / r).powi(6);
    4.0 * epsilon * (-12.0 * s6 * s6 + 6.0 * s6) / r
}

/// The microscopic LJ parameters of one interaction, in SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LjParams {
    /// ε in J/m³.
    pub(crate) epsilon: f64,
    /// σ in m.
    pub(crate) sigma: f64,
}

impl LjParams {
    /// From the macroscopic adhesion energy ε_ad (J/m²) and the characteristic
    /// distance `d0_m` read as `reading`.
    pub(crate) fn from_eps_ad(eps_ad_j_m2: f64, d0_m: f64, reading: D0Reading) -> Result<Self> {
        if !(eps_ad_j_m2.is_finite() && eps_ad_j_m2 >= 0.0) {
            return Err(Error::invalid(
                "eps_ad",
                eps_ad_j_m2,
                "must be a finite number >= 0",
            ));
        }
        let sigma = sigma_from_d0(d0_m, reading)?;
        Ok(LjParams {
            epsilon: epsilon_from_eps_ad(eps_ad_j_m2, sigma),
            sigma,
        })
    }

    /// ε_ad (J/m²) of these parameters.
    #[cfg(test)]
    pub(crate) fn eps_ad(&self) -> f64 {
        eps_ad_from_epsilon(self.epsilon, self.sigma)
    }

    /// Zero-force distance of two flat membranes (m).
    #[cfg(test)]
    pub(crate) fn d0_flat(&self) -> f64 {
        zero_force_ratio() * self.sigma
    }
}

/// σ (m) from the characteristic distance d0 (m) under the given reading.
pub(crate) fn sigma_from_d0(d0_m: f64, reading: D0Reading) -> Result<f64> {
    if !(d0_m.is_finite() && d0_m > 0.0) {
        return Err(Error::invalid("d0", d0_m, "must be a finite length > 0"));
    }
    Ok(match reading {
        D0Reading::ZeroForce => d0_m / zero_force_ratio(),
        D0Reading::PotentialMinimum => d0_m / potential_minimum_ratio(),
    })
}

/// d0 (m) from σ (m) under the given reading.
#[cfg(test)]
pub(crate) fn d0_from_sigma(sigma_m: f64, reading: D0Reading) -> f64 {
    match reading {
        D0Reading::ZeroForce => sigma_m * zero_force_ratio(),
        D0Reading::PotentialMinimum => sigma_m * potential_minimum_ratio(),
    }
}

/// ε (J/m³) from ε_ad (J/m²) and σ (m).
pub(crate) fn epsilon_from_eps_ad(eps_ad_j_m2: f64, sigma_m: f64) -> f64 {
    eps_ad_j_m2 / (adhesion_factor() * sigma_m)
}

/// ε_ad (J/m²) from ε (J/m³) and σ (m).
#[cfg(test)]
pub(crate) fn eps_ad_from_epsilon(epsilon: f64, sigma_m: f64) -> f64 {
    adhesion_factor() * epsilon * sigma_m
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Energy per unit length of a point at distance `d` from an infinite
    /// line: ∫ φ(√(x² + d²)) dx, by composite Simpson on a graded grid.
    fn line_energy(d: f64, eps: f64, sigma: f64) -> f64 {
        // x = d·sinh(u) maps the real line so the integrand decays like a power of cosh(u).
        let n = 20_000;
        let umax = 12.0;
        let h = 2.0 * umax / n as f64;
        let f = |u: f64| {
            let x = d * u.sinh();
            pair_potential((x * x + d * d).sqrt(), eps, sigma) * d * u.cosh()
        };
        let mut s = f(-umax) + f(umax);
        for i in 1..n {
            let u = -umax + i as f64 * h;
            s += if i % 2 == 1 { 4.0 } else { 2.0 } * f(u);
        }
        s * h / 3.0
    }

    #[test]
    fn constants_from_line_integral() {
        let (eps, sigma) = (1.0, 1.0);
        // Zero force: d/dd of the line energy vanishes. Bisection on a central difference.
        let force = |d: f64| {
            let h = 1e-5;
            (line_energy(d + h, eps, sigma) - line_energy(d - h, eps, sigma)) / (2.0 * h)
        };
        let (mut lo, mut hi) = (0.9, 1.3);
        assert!(force(lo) < 0.0 && force(hi) > 0.0);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if force(mid) < 0.0 {
                lo = mid
            } else {
                hi = mid
            }
        }
        let d0 = 0.5 * (lo + hi);
        assert!((d0 - zero_force_ratio()).abs() < 1e-7, "d0/sigma = {d0}");
        assert!((d0 - 1.06312).abs() < 1e-5);
        let factor = -line_energy(d0, eps, sigma);
        assert!(
            (factor - 1.89273).abs() < 1e-5,
            "eps_ad/(eps sigma) = {factor}"
        );
        assert!((factor - adhesion_factor()).abs() < 1e-9);
    }

    #[test]
    fn round_trips() {
        let d0 = 489e-9;
        let p = LjParams::from_eps_ad(3.31e-6, d0, D0Reading::ZeroForce).unwrap();
        assert!((p.sigma - 459.97e-9).abs() < 0.01e-9, "sigma = {}", p.sigma);
        assert!((p.d0_flat() - d0).abs() < 1e-15);
        assert!((p.eps_ad() - 3.31e-6).abs() < 1e-18);
        let q = sigma_from_d0(d0, D0Reading::PotentialMinimum).unwrap();
        assert!((q - 435.6e-9).abs() < 0.1e-9);
        assert!((d0_from_sigma(q, D0Reading::PotentialMinimum) - d0).abs() < 1e-15);
        assert!(LjParams::from_eps_ad(-1.0, d0, D0Reading::ZeroForce).is_err());
        assert!(sigma_from_d0(0.0, D0Reading::ZeroForce).is_err());
    }

    #[test]
    fn derivative_matches_potential() {
        let (eps, sigma) = (2.0, 0.46);
        for &r in &[0.45, 0.5, 0.6, 0.9] {
            let h = 1e-7;
            let fd =
                (pair_potential(r + h, eps, sigma) - pair_potential(r - h, eps, sigma)) / (2.0 * h);
            let an = pair_potential_derivative(r, eps, sigma);
            assert!((fd - an).abs() < 1e-5 * an.abs().max(1.0));
        }
    }
}
