//! Amplitude curves driven by the simulator itself (docs/design.md, "Interaction
//! energy from amplitudes"): brackets come from a table's samples; every
//! evaluation inside a bracket runs an equilibrium at that ε_ad,
//! warm-started from the equilibrium at the bracket's nearer end (itself
//! simulated once and cached), so the result does not depend on the order
//! in which parallel rows ask. Every simulated point is cached on disk,
//! keyed by all parameters and the simulator's model version (failures
//! too). The table's amplitudes only bracket: the root finder checks the
//! simulator's own values at the bracket ends and widens the bracket along
//! the table's ε grid when they disagree (`inverse::solve`).

use super::cache::DiskCache;
use super::curve::AmplitudeCurve;
use super::table::{AmplitudeMeasure, AmplitudeTable, PairKey};
use crate::error::Result;
use crate::io::contours::CellContour;
use crate::measure::ContactZone;
use serde::{Deserialize, Serialize};

/// One simulated equilibrium of a doublet.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimPoint {
    /// ε_ad in µJ/m².
    pub(crate) eps_uj_m2: f64,
    /// Total energy per unit length (J/m).
    pub(crate) energy_j_m: f64,
    /// The contact zone, measured as on images; `None` when the cells do
    /// not touch (no contact: amplitude 0).
    pub(crate) zone: Option<ContactZone>,
    /// Equilibrium contours, for warm starts.
    #[serde(default)]
    pub(crate) contours: Vec<CellContour>,
}

impl SimPoint {
    /// A point of a curve given by one amplitude ([`ContactZone::from_amplitude`]),
    /// e.g. from a stand-in simulator with a known curve.
    pub fn amplitude_only(
        eps_uj_m2: f64,
        amplitude_um: f64,
        energy_j_m: f64,
        contours: Vec<CellContour>,
    ) -> Self {
        SimPoint {
            eps_uj_m2,
            energy_j_m,
            zone: Some(ContactZone::from_amplitude(amplitude_um)),
            contours,
        }
    }

    /// The amplitude in `measure` (0 without a contact).
    pub fn measure(&self, measure: AmplitudeMeasure) -> f64 {
        self.zone.map_or(0.0, |z| z.measure(measure))
    }
}

/// A simulator of doublet equilibria.
pub trait DoubletSimulator: Sync {
    /// A string that changes whenever the simulator's physics or numerics
    /// change; part of every cache key.
    fn version(&self) -> String;
    /// The equilibrium of `key` at `eps_uj_m2`, started from `warm` if given.
    fn equilibrium(
        &self,
        key: &PairKey,
        eps_uj_m2: f64,
        warm: Option<&[CellContour]>,
    ) -> Result<SimPoint>;
}

/// A curve whose samples come from a table and whose values come from the simulator.
pub struct SimulatedCurve<'a> {
    /// Bracketing samples.
    pub(crate) table: AmplitudeTable,
    /// The simulator.
    pub(crate) simulator: &'a dyn DoubletSimulator,
    /// The cache.
    pub(crate) cache: &'a DiskCache,
}

impl SimulatedCurve<'_> {
    /// The cache key of the equilibrium at `eps` started from `warm_from`'s
    /// (`None`: the paper's start): every parameter and the simulator version.
    pub(crate) fn cache_key(&self, eps: f64, warm_from: Option<f64>) -> String {
        let k = &self.table.key;
        format!(
            "{}|tau {:.6} {:.6}|kappa {:.6}|eps {:.9}|warm {}",
            self.simulator.version(),
            k.tau1,
            k.tau2,
            k.kappa_scale,
            eps,
            warm_from
                .map(|w| format!("{w:.9}"))
                .unwrap_or_else(|| "paper".into())
        )
    }

    /// The equilibrium at `eps` from the paper's start (cached).
    pub(crate) fn cold_point(&self, eps: f64) -> Result<SimPoint> {
        self.cache.get_or_compute(&self.cache_key(eps, None), || {
            self.simulator.equilibrium(&self.table.key, eps, None)
        })
    }

    /// The equilibrium at `eps`, warm-started from the (cold) equilibrium at
    /// `warm_from`; when that one failed, from the paper's start instead.
    fn point(&self, eps: f64, warm_from: Option<f64>) -> Result<SimPoint> {
        let Some(w) = warm_from else {
            return self.cold_point(eps);
        };
        let Ok(start) = self.cold_point(w) else {
            return self.cold_point(eps);
        };
        self.cache
            .get_or_compute(&self.cache_key(eps, Some(w)), || {
                self.simulator
                    .equilibrium(&self.table.key, eps, Some(&start.contours))
            })
    }

    /// The table sample nearest to `eps` (the lower one on a tie, so the
    /// choice does not depend on who asks first).
    fn nearest_sample(&self, eps: f64) -> f64 {
        self.table
            .points
            .iter()
            .map(|p| p.0)
            .min_by(|a, b| (a - eps).abs().total_cmp(&(b - eps).abs()))
            .unwrap_or(eps)
    }
}

impl AmplitudeCurve for SimulatedCurve<'_> {
    fn amplitude(&self, eps_uj_m2: f64) -> Result<f64> {
        let from = self.nearest_sample(eps_uj_m2);
        let warm = ((from - eps_uj_m2).abs() > 1e-12).then_some(from);
        Ok(self.point(eps_uj_m2, warm)?.measure(self.table.measure))
    }
    fn samples(&self) -> Vec<(f64, f64)> {
        self.table.points.clone()
    }
    fn describe(&self) -> String {
        format!(
            "simulator {} bracketed by {}",
            self.simulator.version(),
            self.table.source.display()
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::inverse::solve::{invert_amplitude, ResultKind, SolveSettings};
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// A stand-in simulator with a known smooth curve A = max(0, ε − 2)^½.
    struct Sqrt(AtomicUsize);
    impl DoubletSimulator for Sqrt {
        fn version(&self) -> String {
            "sqrt-test-1".into()
        }
        fn equilibrium(
            &self,
            _: &PairKey,
            eps: f64,
            _: Option<&[CellContour]>,
        ) -> Result<SimPoint> {
            self.0.fetch_add(1, Ordering::SeqCst);
            let a = (eps - 2.0).max(0.0).sqrt();
            Ok(SimPoint::amplitude_only(eps, a, -eps, vec![]))
        }
    }

    #[test]
    fn refines_beyond_the_table_and_caches() {
        let dir = std::env::temp_dir().join(format!("rouleau-simcurve-{}", std::process::id()));
        let cache = DiskCache::new(&dir);
        let sim = Sqrt(AtomicUsize::new(0));
        // A coarse table whose linear interpolation is off by up to ~0.1 µm.
        let points = (0..=8)
            .map(|i| i as f64)
            .map(|e| (e, (e - 2.0f64).max(0.0).sqrt()))
            .collect();
        let table = AmplitudeTable {
            key: PairKey::new(0.65, 0.65, 1.0),
            measure: AmplitudeMeasure::AmplitudeFixed,
            points,
            source: "t".into(),
        };
        let curve = SimulatedCurve {
            table: table.clone(),
            simulator: &sim,
            cache: &cache,
        };
        let s = SolveSettings {
            flat_um: 0.01,
            tol_uj_m2: 1e-9,
        };
        let inv = invert_amplitude(&curve, 1.5, false, &s).unwrap();
        assert_eq!(inv.kind, ResultKind::Value);
        assert!((inv.eps_uj_m2 - 4.25).abs() < 1e-6, "{}", inv.eps_uj_m2);
        let from_table = invert_amplitude(&table, 1.5, false, &s).unwrap().eps_uj_m2;
        assert!(
            (from_table - 4.25).abs() > 1e-3,
            "the table alone is coarser"
        );
        let calls = sim.0.load(Ordering::SeqCst);
        assert!(calls > 0);
        let again = invert_amplitude(&curve, 1.5, false, &s).unwrap();
        assert_eq!(again, inv);
        assert_eq!(
            sim.0.load(Ordering::SeqCst),
            calls,
            "second run served from the cache"
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}
