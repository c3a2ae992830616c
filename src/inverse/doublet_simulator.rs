//! The fast-path doublet simulator behind `rouleau invert`'s refinement
//! ([`crate::inverse::DoubletSimulator`]): one aggregate equilibrium of two
//! cells at the pair's τ and κ_B scale, started from the paper's state or
//! warm from a neighbouring equilibrium, measured on interface 0.

use super::cache::fnv1a;
use super::simulated::{DoubletSimulator, SimPoint};
use super::table::PairKey;
use crate::error::{Error, Result};
use crate::io::contours::CellContour;
use crate::model::RbcModel;
use crate::sim::aggregate::{relax_aggregate, AggregateParams, AGGREGATE_MODEL_VERSION};
use crate::sim::simulate::contours;

/// Fast-path doublet equilibria for the inverse loop.
#[derive(Debug, Clone)]
pub struct FastDoubletSimulator {
    /// Model parameters.
    pub(crate) model: RbcModel,
    /// Base aggregate parameters (N, quadrature, solver); τ, κ and ε_ad are set per call.
    pub(crate) base: AggregateParams,
}

impl FastDoubletSimulator {
    /// A simulator with N points per cell and the model's defaults.
    pub fn new(model: RbcModel, n: usize) -> Self {
        FastDoubletSimulator {
            model,
            base: AggregateParams {
                n,
                ..Default::default()
            },
        }
    }
}

impl DoubletSimulator for FastDoubletSimulator {
    /// The solver version, N and quadrature in clear, and a fingerprint of
    /// every model parameter (κ_B, R0, d0, gap, ...) and every base setting
    /// (Newton options, tolerances, start, seed, measurement): a cache entry
    /// made with other parameters is never reused. The fingerprint hashes the
    /// `Debug` text, which prints floats exactly; a change of that text (a new
    /// field) only costs cache misses, never a wrong hit.
    fn version(&self) -> String {
        let params = format!("{:?}|{:?}", self.model, self.base);
        format!(
            "fast-doublet-v{AGGREGATE_MODEL_VERSION}-n{}-f{}-rc{}-model{}-p{:016x}",
            self.base.n,
            self.base.quadrature.upsample,
            self.base.quadrature.r_cut_sigma,
            self.model.version,
            fnv1a(params.as_bytes())
        )
    }

    fn equilibrium(
        &self,
        key: &PairKey,
        eps_uj_m2: f64,
        warm: Option<&[CellContour]>,
    ) -> Result<SimPoint> {
        let p = AggregateParams {
            cells: 2,
            tau: vec![key.tau1, key.tau2],
            kappa_scale: vec![key.kappa_scale],
            eps_ad_uj_m2: eps_uj_m2,
            contours: warm.map(|w| w.to_vec()),
            ..self.base.clone()
        };
        let r = relax_aggregate(&self.model, &p)?;
        if !r.converged {
            return Err(Error::Simulation {
                step: r.iterations,
                cell: None,
                message: format!("doublet at eps_ad = {eps_uj_m2} uJ/m2: {}", r.stop_reason),
            });
        }
        Ok(SimPoint {
            eps_uj_m2,
            zone: r.interfaces.first().map(|f| f.zone),
            energy_j_m: r.energy_j_m,
            contours: contours(&r.curves),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn version_names_n_and_model_version() {
        let s = FastDoubletSimulator::new(RbcModel::default(), 128);
        let v = s.version();
        assert!(
            v.contains("n128") && v.contains(&format!("v{AGGREGATE_MODEL_VERSION}")),
            "{v}"
        );
        assert_ne!(
            v,
            FastDoubletSimulator::new(RbcModel::default(), 256).version()
        );
        // Any model parameter changes the key, not only the schema version.
        let mut stiffer = RbcModel::default();
        stiffer.cell.kappa_j *= 1.5;
        assert_ne!(v, FastDoubletSimulator::new(stiffer, 128).version());
        let mut tighter = FastDoubletSimulator::new(RbcModel::default(), 128);
        tighter.base.energy_tol *= 0.1;
        assert_ne!(v, tighter.version());
        assert_eq!(v, s.version(), "stable");
    }
}
