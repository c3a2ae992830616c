//! Amplitude tables: simulated contact-zone amplitude vs ε_ad for one cell
//! pair, as written by `rouleau sweep` (one CSV row per ε_ad per interface
//! per branch) and committed under `models/tables/`.
//!
//! The columns the inverse loop reads are `tau1, tau2, kappa_scale,
//! eps_ad_uj_m2, branch, interface, energy_j_m` and the amplitude measures
//! (`amplitude_um`, `amplitude_fixed_um`, `sagitta_um`, ...); other columns
//! are ignored. Where several branches (continuation up / down) exist at one
//! ε_ad, the one of lower total energy is the equilibrium and is used unless
//! a branch is asked for.

use crate::error::{Error, Result};
use crate::sim::sweep::{read_csv, Branch};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

pub use crate::measure::contact_zone::AmplitudeMeasure;

/// The cell-pair parameters a table is for. τ1 ≤ τ2 by convention.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PairKey {
    /// Smaller reduced area.
    pub tau1: f64,
    /// Larger reduced area.
    pub(crate) tau2: f64,
    /// κ_B of both cells relative to the model's κ_B.
    pub(crate) kappa_scale: f64,
}

impl PairKey {
    /// A key with the reduced areas put in order.
    pub fn new(tau_a: f64, tau_b: f64, kappa_scale: f64) -> Self {
        PairKey {
            tau1: tau_a.min(tau_b),
            tau2: tau_a.max(tau_b),
            kappa_scale,
        }
    }

    /// Whether two keys denote the same pair (to 1e-6).
    pub(crate) fn matches(&self, other: &PairKey) -> bool {
        (self.tau1 - other.tau1).abs() < 1e-6
            && (self.tau2 - other.tau2).abs() < 1e-6
            && (self.kappa_scale - other.kappa_scale).abs() < 1e-6
    }

    /// Whether both cells have the same τ.
    pub(crate) fn is_symmetric(&self) -> bool {
        (self.tau1 - self.tau2).abs() < 1e-9
    }
}

/// One sampled curve A(ε_ad) for one pair, interface and measure.
#[derive(Debug, Clone, PartialEq)]
pub struct AmplitudeTable {
    /// The pair.
    pub key: PairKey,
    /// The measure the amplitudes are in.
    pub measure: AmplitudeMeasure,
    /// (ε_ad in µJ/m², amplitude in µm), sorted by ε_ad, one point per ε_ad.
    pub points: Vec<(f64, f64)>,
    /// Where the table came from (file), for messages.
    pub source: PathBuf,
}

/// Read every (pair, interface 0) curve of `measure` in a sweep CSV.
/// `branch`: `None` = lowest energy per ε_ad, `Some(b)` = that branch only.
pub fn read_tables(
    path: &Path,
    measure: AmplitudeMeasure,
    branch: Option<Branch>,
) -> Result<Vec<AmplitudeTable>> {
    // (pair index, ε bits) → (energy, amplitude); pairs kept in first-seen order.
    let mut pairs: Vec<PairKey> = Vec::new();
    let mut best: BTreeMap<(usize, u64), (f64, f64)> = BTreeMap::new();
    for row in read_csv(path)? {
        if row.interface != 0 || branch.is_some_and(|b| b != row.branch) {
            continue;
        }
        let a = row.zone.measure(measure);
        if !a.is_finite() {
            continue;
        }
        let key = PairKey::new(row.tau1, row.tau2, row.kappa_scale);
        let idx = pairs
            .iter()
            .position(|p| p.matches(&key))
            .unwrap_or_else(|| {
                pairs.push(key);
                pairs.len() - 1
            });
        let energy = row.energy_j_m;
        let slot = best
            .entry((idx, row.eps_ad_uj_m2.to_bits()))
            .or_insert((energy, a));
        if energy < slot.0 {
            *slot = (energy, a);
        }
    }
    let tables: Vec<AmplitudeTable> = pairs
        .iter()
        .enumerate()
        .map(|(i, key)| {
            let mut points: Vec<(f64, f64)> = best
                .iter()
                .filter(|((p, _), _)| *p == i)
                .map(|((_, e), (_, a))| (f64::from_bits(*e), *a))
                .collect();
            points.sort_by(|a, b| a.0.total_cmp(&b.0));
            AmplitudeTable {
                key: *key,
                measure,
                points,
                source: path.to_path_buf(),
            }
        })
        .filter(|t| t.points.len() >= 2)
        .collect();
    if tables.is_empty() {
        return Err(Error::Input {
            path: path.to_path_buf(),
            row: None,
            message: format!(
                "no usable rows (need tau1, tau2, eps_ad_uj_m2 and {})",
                measure.column()
            ),
        });
    }
    Ok(tables)
}

/// All tables in the CSV files of a folder (not recursive), sorted by file name.
pub fn read_table_dir(
    dir: &Path,
    measure: AmplitudeMeasure,
    branch: Option<Branch>,
) -> Result<Vec<AmplitudeTable>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "csv"))
        .collect();
    files.sort();
    let mut out = Vec::new();
    for f in files {
        out.extend(read_tables(&f, measure, branch)?);
    }
    Ok(out)
}

impl AmplitudeTable {
    /// Linear interpolation of the amplitude at ε_ad (clamped to the table's range).
    pub(crate) fn amplitude_at(&self, eps: f64) -> f64 {
        interpolate(&self.points, eps)
    }

    /// The ε_ad range covered.
    pub(crate) fn eps_range(&self) -> (f64, f64) {
        (self.points[0].0, self.points[self.points.len() - 1].0)
    }
}

/// Piecewise-linear interpolation of sorted (x, y) points, clamped at the ends.
pub(crate) fn interpolate(points: &[(f64, f64)], x: f64) -> f64 {
    match points.iter().position(|p| p.0 >= x) {
        None => points.last().map(|p| p.1).unwrap_or(f64::NAN),
        Some(0) => points[0].1,
        Some(i) => {
            let (a, b) = (points[i - 1], points[i]);
            a.1 + (b.1 - a.1) * (x - a.0) / (b.0 - a.0)
        }
    }
}

/// A curve for `key` from `tables`: the matching table, or — for a
/// symmetric pair between two symmetric tables of the same κ — the linear
/// interpolation in τ of their curves on the union of their ε grids.
pub(crate) fn curve_for(tables: &[AmplitudeTable], key: &PairKey) -> Option<AmplitudeTable> {
    if let Some(t) = tables.iter().find(|t| t.key.matches(key)) {
        return Some(t.clone());
    }
    if !key.is_symmetric() {
        // No table for this unequal pair: the symmetric tables at the
        // pair's mean τ (an approximation; measured per-cell τ rarely hit
        // a table's pair exactly).
        let mean = 0.5 * (key.tau1 + key.tau2);
        return curve_for(tables, &PairKey::new(mean, mean, key.kappa_scale));
    }
    let sym = |t: &&AmplitudeTable| {
        t.key.is_symmetric() && (t.key.kappa_scale - key.kappa_scale).abs() < 1e-6
    };
    let below = tables
        .iter()
        .filter(sym)
        .filter(|t| t.key.tau1 < key.tau1)
        .max_by(|a, b| a.key.tau1.total_cmp(&b.key.tau1))?;
    let above = tables
        .iter()
        .filter(sym)
        .filter(|t| t.key.tau1 > key.tau1)
        .min_by(|a, b| a.key.tau1.total_cmp(&b.key.tau1))?;
    let w = (key.tau1 - below.key.tau1) / (above.key.tau1 - below.key.tau1);
    let (lo, hi) = (
        below.eps_range().0.max(above.eps_range().0),
        below.eps_range().1.min(above.eps_range().1),
    );
    let mut grid: Vec<f64> = below
        .points
        .iter()
        .chain(&above.points)
        .map(|p| p.0)
        .filter(|e| *e >= lo && *e <= hi)
        .collect();
    grid.sort_by(f64::total_cmp);
    grid.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    let points = grid
        .iter()
        .map(|&e| {
            (
                e,
                (1.0 - w) * below.amplitude_at(e) + w * above.amplitude_at(e),
            )
        })
        .collect();
    Some(AmplitudeTable {
        key: *key,
        measure: below.measure,
        points,
        source: below.source.clone(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::sweep::{write_csv, SweepRow};

    /// A sweep's CSV, as `rouleau sweep` writes it, reads as one table per pair.
    #[test]
    fn a_sweep_csv_reads_as_a_table() {
        use crate::model::RbcModel;
        use crate::sim::aggregate::AggregateParams;
        use crate::sim::sweep::{run_sweep, Continuation};
        let base = AggregateParams {
            tau: vec![0.65, 0.65],
            n: 64,
            ..Default::default()
        };
        let rows = run_sweep(
            &RbcModel::default(),
            &base,
            &[0.5, 1.0],
            Continuation::Independent,
            &|| {},
        )
        .unwrap();
        let dir = std::env::temp_dir().join(format!("rouleau-table-sweep-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("sweep.csv");
        write_csv(&path, &rows).unwrap();
        let tables = read_tables(&path, AmplitudeMeasure::Amplitude, None).unwrap();
        std::fs::remove_dir_all(&dir).ok();
        assert_eq!(tables.len(), 1);
        assert_eq!(tables[0].points.len(), 2);
        assert!((tables[0].key.tau1 - 0.65).abs() < 1e-12);
    }

    #[test]
    fn lowest_energy_branch_wins() {
        use crate::measure::ContactZone;
        let row = |eps: f64, branch: Branch, interface: usize, energy: f64, a: f64| SweepRow {
            tau1: 0.65,
            tau2: 0.65,
            kappa_scale: 1.0,
            eps_ad_uj_m2: eps,
            branch,
            interface,
            energy_j_m: energy,
            adhesion_energy_j_m: 0.0,
            zone: ContactZone::from_amplitude(a),
            gap_um: 0.5,
            converged: true,
            n: 128,
        };
        let rows = [
            row(1.0, Branch::Up, 0, -1.0, 0.0),
            row(2.0, Branch::Up, 0, -2.0, 0.0),
            row(2.0, Branch::Down, 0, -3.0, 0.8),
            row(2.0, Branch::Down, 1, -3.0, 9.9),
            row(3.0, Branch::Up, 0, -5.0, 1.0),
        ];
        let dir = std::env::temp_dir().join(format!("rouleau-table-{}", std::process::id()));
        let p = dir.join("t.csv");
        write_csv(&p, &rows).unwrap();
        let t = read_tables(&p, AmplitudeMeasure::AmplitudeFixed, None).unwrap();
        assert_eq!(t.len(), 1);
        assert_eq!(t[0].points, vec![(1.0, 0.0), (2.0, 0.8), (3.0, 1.0)]);
        let up = read_tables(&p, AmplitudeMeasure::AmplitudeFixed, Some(Branch::Up)).unwrap();
        assert_eq!(up[0].points, vec![(1.0, 0.0), (2.0, 0.0), (3.0, 1.0)]);
        assert!((t[0].amplitude_at(2.5) - 0.9).abs() < 1e-12);
        write_csv(&p, &rows[..1]).unwrap();
        assert!(read_tables(&p, AmplitudeMeasure::Sagitta, None).is_err());
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn symmetric_pairs_interpolate_in_tau() {
        let mk = |tau: f64, a: f64| AmplitudeTable {
            key: PairKey::new(tau, tau, 1.0),
            measure: AmplitudeMeasure::AmplitudeFixed,
            points: vec![(0.0, 0.0), (4.0, a)],
            source: PathBuf::new(),
        };
        let tables = vec![mk(0.60, 2.0), mk(0.65, 1.0)];
        let c = curve_for(&tables, &PairKey::new(0.62, 0.62, 1.0)).unwrap();
        assert!((c.amplitude_at(4.0) - 1.6).abs() < 1e-12);
        // An unequal pair without its own table: the symmetric one at the
        // mean τ 0.625, halfway between 2.0 and 1.0.
        let u = curve_for(&tables, &PairKey::new(0.60, 0.65, 1.0)).unwrap();
        assert!((u.amplitude_at(4.0) - 1.5).abs() < 1e-12);
        assert!(curve_for(&tables, &PairKey::new(0.70, 0.70, 1.0)).is_none());
        assert!(curve_for(&tables, &PairKey::new(0.66, 0.80, 1.0)).is_none());
    }
}
