//! Curves for `rouleau invert`'s default path: brackets from the amplitude
//! tables, values refined on the simulator (docs/design.md, "Interaction energy
//! from amplitudes").
//!
//! For a cell pair the provider picks the matching table (or the τ
//! interpolation between two symmetric tables, [`curve_for`]); when none fits
//! (τ outside the tables' span, another κ scale) it builds a coarse table on
//! the fly — the simulator's equilibria from the paper's start on
//! [`RefineSettings::coarse_grid_uj_m2`], each point in the disk cache, so the
//! table is rebuilt for free next time. The row's value is then solved on
//! [`SimulatedCurve`] (Brent on the simulator, warm starts, cache).
//!
//! Fallback policy: when the simulator fails for a row (an equilibrium does
//! not converge, no sign change of the simulator's curve near the table's
//! bracket), the row is answered from the table and flagged
//! (`curve = table_fallback` and a `warning` with the simulator's message)
//! rather than made an error: the table is the same simulator's output on a
//! grid, so its value is the best available number, and the flag keeps the
//! row honest. A pair for which not even a coarse table can be built is an
//! error row. The interval (amplitude error, τ dispersity) is always
//! computed on the tables: it needs many inversions, and its width is set by
//! the dispersity, not by the table's interpolation error.

use super::cache::DiskCache;
use super::curve::{AmplitudeCurve, CurveSource};
use super::run::CurveProvider;
use super::simulated::{DoubletSimulator, SimPoint, SimulatedCurve};
use super::table::{curve_for, AmplitudeMeasure, AmplitudeTable, PairKey};
use crate::error::{Error, Result};
use crate::io::contours::CellContour;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// Settings of the simulator refinement.
#[derive(Debug, Clone, PartialEq)]
pub struct RefineSettings {
    /// The measure compared (must match the tables').
    pub(crate) measure: AmplitudeMeasure,
    /// ε_ad grid (µJ/m²) of tables built on the fly.
    pub(crate) coarse_grid_uj_m2: Vec<f64>,
}

impl Default for RefineSettings {
    fn default() -> Self {
        RefineSettings {
            measure: AmplitudeMeasure::AmplitudeFixed,
            // 0..8 µJ/m² in steps of 1: the span of models/tables at half its density.
            coarse_grid_uj_m2: (0..=8).map(f64::from).collect(),
        }
    }
}

/// A simulator that counts the equilibria it computes (for progress and tests).
struct Counting<'a> {
    inner: &'a dyn DoubletSimulator,
    calls: AtomicUsize,
}

impl DoubletSimulator for Counting<'_> {
    fn version(&self) -> String {
        self.inner.version()
    }
    fn equilibrium(
        &self,
        key: &PairKey,
        eps_uj_m2: f64,
        warm: Option<&[CellContour]>,
    ) -> Result<SimPoint> {
        self.calls.fetch_add(1, Ordering::Relaxed);
        self.inner.equilibrium(key, eps_uj_m2, warm)
    }
}

/// Tables for brackets and intervals, the simulator for values.
pub struct SimulatorProvider<'a> {
    tables: Vec<AmplitudeTable>,
    simulator: Counting<'a>,
    cache: &'a DiskCache,
    settings: RefineSettings,
    built: Mutex<Vec<AmplitudeTable>>,
}

impl<'a> SimulatorProvider<'a> {
    /// A provider over `tables` (may be empty: every pair then gets a coarse table).
    pub fn new(
        tables: Vec<AmplitudeTable>,
        simulator: &'a dyn DoubletSimulator,
        cache: &'a DiskCache,
        settings: RefineSettings,
    ) -> Self {
        SimulatorProvider {
            tables,
            simulator: Counting {
                inner: simulator,
                calls: AtomicUsize::new(0),
            },
            cache,
            settings,
            built: Mutex::new(Vec::new()),
        }
    }

    /// Equilibria computed so far by the simulator (cache hits not counted).
    pub fn simulations(&self) -> usize {
        self.simulator.calls.load(Ordering::Relaxed)
    }

    /// The table for `key`: a shipped one, else one built on the fly.
    pub(crate) fn table(&self, key: &PairKey) -> Result<AmplitudeTable> {
        if let Some(t) = curve_for(&self.tables, key) {
            return Ok(t);
        }
        if let Some(t) = self.lock_built().iter().find(|t| t.key.matches(key)) {
            return Ok(t.clone());
        }
        let t = self.coarse_table(key)?;
        let mut built = self.lock_built();
        // Another thread may have built the same (identical) table meanwhile.
        if !built.iter().any(|b| b.key.matches(key)) {
            built.push(t.clone());
        }
        Ok(t)
    }

    fn lock_built(&self) -> std::sync::MutexGuard<'_, Vec<AmplitudeTable>> {
        self.built.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// A coarse table of the simulator's cold equilibria on the grid; failed
    /// points are left out (said in the table's source).
    fn coarse_table(&self, key: &PairKey) -> Result<AmplitudeTable> {
        let probe = SimulatedCurve {
            table: AmplitudeTable {
                key: *key,
                measure: self.settings.measure,
                points: vec![],
                source: PathBuf::new(),
            },
            simulator: &self.simulator,
            cache: self.cache,
        };
        let grid = &self.settings.coarse_grid_uj_m2;
        let points: Vec<(f64, f64)> = grid
            .iter()
            .filter_map(|&e| {
                probe
                    .cold_point(e)
                    .ok()
                    .map(|p| (e, p.measure(self.settings.measure)))
            })
            .collect();
        if points.len() < 2 {
            return Err(Error::NoSolution(format!(
                "no table for tau {}/{}, kappa x{}, and the simulator converged at only {} of {} \
                 grid points to build one",
                key.tau1,
                key.tau2,
                key.kappa_scale,
                points.len(),
                grid.len()
            )));
        }
        Ok(AmplitudeTable {
            key: *key,
            measure: self.settings.measure,
            source: PathBuf::from(format!(
                "on-the-fly table ({} of {} points converged, cache {})",
                points.len(),
                grid.len(),
                self.cache.dir().display()
            )),
            points,
        })
    }
}

impl CurveProvider for SimulatorProvider<'_> {
    fn kind(&self) -> CurveSource {
        CurveSource::Simulator
    }
    fn curve(&self, key: &PairKey) -> Result<Arc<dyn AmplitudeCurve + '_>> {
        Ok(Arc::new(SimulatedCurve {
            table: self.table(key)?,
            simulator: &self.simulator,
            cache: self.cache,
        }))
    }
    fn interval_curve(&self, key: &PairKey) -> Result<Arc<dyn AmplitudeCurve + '_>> {
        Ok(Arc::new(self.table(key)?))
    }
    fn fallback(&self, key: &PairKey) -> Option<Arc<dyn AmplitudeCurve + '_>> {
        self.table(key)
            .ok()
            .map(|t| Arc::new(t) as Arc<dyn AmplitudeCurve>)
    }
}
