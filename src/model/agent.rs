//! Concentration → adhesion-energy mappings for an aggregating agent.
//!
//! The paper (Flormann et al. 2017, "Simulation and theory" and Fig. 3
//! caption) maps dextran-70 concentration to ε_ad by a piecewise-linear bell:
//! a linear rise from 0 at 0 mg/ml to a maximum at 60 mg/ml and a symmetric
//! linear fall back to 0 at 120 mg/ml. The maximum is 6.9 µJ/m² in the text
//! and 22.5 µJ/m² in a figure caption; both are kept as named variants. This
//! is the paper's heuristic, not a measurement: `rouleau invert` estimates
//! ε_ad from data and plots this beside it only for comparison.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A piecewise-linear bell mapping for one agent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AgentMapping {
    /// Schema version (1).
    pub(crate) version: u32,
    /// Agent name as it appears in design files (e.g. `dextran`).
    pub(crate) agent: String,
    /// Molecular weight in kDa, informative.
    pub(crate) molecular_weight_kda: f64,
    /// Where the mapping comes from and what it is (and is not).
    pub(crate) note: String,
    /// Concentration of the maximum in mg/ml (paper: 60).
    pub(crate) peak_concentration_mg_ml: f64,
    /// Name of the variant used when none is asked for.
    pub(crate) default_variant: String,
    /// The named maxima.
    pub(crate) variants: Vec<MappingVariant>,
}

/// One named maximum of the bell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MappingVariant {
    /// Variant name (e.g. `text`, `caption`).
    pub(crate) name: String,
    /// ε_ad at the peak concentration in µJ/m².
    pub(crate) eps_max_uj_m2: f64,
    /// Where in the paper this value stands.
    pub(crate) source: String,
}

impl AgentMapping {
    /// The paper's dextran-70 mapping; equals `models/dextran70.toml`.
    pub fn dextran70() -> Self {
        AgentMapping {
            version: 1,
            agent: "dextran".into(),
            molecular_weight_kda: 70.0,
            note: "Flormann et al. 2017 heuristic: linear rise of eps_ad with concentration up to a \
                   maximum at 60 mg/ml, then a symmetric linear fall. Chosen by the authors to match \
                   the width and height of the amplitude bell (Fig. 3); not a measurement."
                .into(),
            peak_concentration_mg_ml: 60.0,
            default_variant: "text".into(),
            variants: vec![
                MappingVariant {
                    name: "text".into(),
                    eps_max_uj_m2: 6.9,
                    source: "main text, section 'Simulation and theory'".into(),
                },
                MappingVariant {
                    name: "caption".into(),
                    eps_max_uj_m2: 22.5,
                    source: "caption of Fig. 3 (contradicts the text)".into(),
                },
            ],
        }
    }

    /// Load and validate a mapping file.
    pub fn load(path: &Path) -> Result<Self> {
        let m: AgentMapping = super::load_toml(path)?;
        m.validate().map_err(|e| Error::Model {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        Ok(m)
    }

    /// Check the peak, the variants and the default.
    pub(crate) fn validate(&self) -> Result<()> {
        super::rbc::positive("peak_concentration_mg_ml", self.peak_concentration_mg_ml)?;
        for v in &self.variants {
            if !(v.eps_max_uj_m2.is_finite() && v.eps_max_uj_m2 >= 0.0) {
                return Err(Error::invalid(
                    &format!("variants.{}.eps_max_uj_m2", v.name),
                    v.eps_max_uj_m2,
                    "must be >= 0",
                ));
            }
        }
        self.variant(&self.default_variant).map(|_| ())
    }

    /// The variant called `name`.
    pub(crate) fn variant(&self, name: &str) -> Result<&MappingVariant> {
        self.variants
            .iter()
            .find(|v| v.name == name)
            .ok_or_else(|| {
                let known: Vec<&str> = self.variants.iter().map(|v| v.name.as_str()).collect();
                Error::invalid(
                    "variant",
                    name,
                    format!("known variants: {}", known.join(", ")),
                )
            })
    }

    /// ε_ad in µJ/m² at `concentration_mg_ml` for the variant `name`
    /// (0 outside [0, 2·peak]).
    pub fn eps_ad_uj_m2(&self, name: &str, concentration_mg_ml: f64) -> Result<f64> {
        let v = self.variant(name)?;
        if !concentration_mg_ml.is_finite() || concentration_mg_ml < 0.0 {
            return Err(Error::invalid(
                "concentration_mg_ml",
                concentration_mg_ml,
                "must be >= 0",
            ));
        }
        let x = concentration_mg_ml / self.peak_concentration_mg_ml;
        let shape = if x <= 1.0 { x } else { (2.0 - x).max(0.0) };
        Ok(v.eps_max_uj_m2 * shape)
    }
}
