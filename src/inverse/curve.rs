//! Amplitude curves A(ε_ad): what an inversion is solved against.
//!
//! A curve knows a set of samples (for bracketing) and can evaluate itself
//! between them: a table interpolates; the analytical model evaluates its
//! formula; the simulator (see `inverse::simulated`) runs an equilibrium.

use super::table::AmplitudeTable;
use crate::error::Result;
use crate::theory::{a_eq, solve_shape, units::beta_from_eps_ad, Closure};
use serde::Serialize;

/// Where the curve a row was inverted on came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CurveSource {
    /// A simulated amplitude table (`models/tables/`).
    Table,
    /// The analytical buckling model.
    Theory,
    /// The simulator itself, bracketed by a table.
    Simulator,
    /// The table, because the simulator failed for the row (see its warning).
    TableFallback,
}

impl CurveSource {
    /// The name in tables.
    pub(crate) fn as_str(&self) -> &'static str {
        match self {
            CurveSource::Table => "table",
            CurveSource::Theory => "theory",
            CurveSource::Simulator => "simulator",
            CurveSource::TableFallback => "table_fallback",
        }
    }
}

/// A(ε_ad) for one cell pair, in µm, ε_ad in µJ/m².
pub trait AmplitudeCurve: Sync {
    /// Amplitude at ε_ad.
    fn amplitude(&self, eps_uj_m2: f64) -> Result<f64>;
    /// Known samples (ε_ad, A), sorted by ε_ad, covering the curve's domain.
    fn samples(&self) -> Vec<(f64, f64)>;
    /// A short description for reports (`table models/tables/x.csv`, `theory`, ...).
    fn describe(&self) -> String;
}

impl AmplitudeCurve for AmplitudeTable {
    fn amplitude(&self, eps_uj_m2: f64) -> Result<f64> {
        Ok(self.amplitude_at(eps_uj_m2))
    }
    fn samples(&self) -> Vec<(f64, f64)> {
        self.points.clone()
    }
    fn describe(&self) -> String {
        format!(
            "table {} (tau {}/{}, kappa x{})",
            self.source.display(),
            self.key.tau1,
            self.key.tau2,
            self.key.kappa_scale
        )
    }
}

/// The analytical model's physical amplitude A_eq·L1·L(ε_ad) for a symmetric
/// doublet (order-4 A_eq): an offline curve, and an analytic test case.
#[derive(Debug, Clone, PartialEq)]
pub struct TheoryCurve {
    /// Reduced area of both cells.
    pub tau: f64,
    /// κ in J.
    pub kappa_j: f64,
    /// Perimeter in µm.
    pub perimeter_um: f64,
    /// ε_ad samples (µJ/m²) used for bracketing.
    pub eps_grid: Vec<f64>,
}

impl AmplitudeCurve for TheoryCurve {
    fn amplitude(&self, eps_uj_m2: f64) -> Result<f64> {
        let l = self.perimeter_um * 1e-6;
        let a = a_eq(
            beta_from_eps_ad(eps_uj_m2 * 1e-6, self.kappa_j, l),
            self.tau,
        )?;
        Ok(a * solve_shape(a, self.tau, Closure::PaperOrder4)?.l1 * self.perimeter_um)
    }
    fn samples(&self) -> Vec<(f64, f64)> {
        self.eps_grid
            .iter()
            .filter_map(|&e| self.amplitude(e).ok().map(|a| (e, a)))
            .collect()
    }
    fn describe(&self) -> String {
        format!(
            "analytical model (tau {}, L {} um)",
            self.tau, self.perimeter_um
        )
    }
}
