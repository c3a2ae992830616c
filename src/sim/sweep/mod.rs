//! Sweeps of aggregate equilibria over ε_ad (paper, Fig. 4b): independent
//! points in parallel (rayon), or continuations warm-started from the
//! neighbouring ε_ad, upwards (from the paper's start at the lowest ε_ad)
//! and downwards (from a buckled start at the highest), to expose
//! hysteresis (docs/design.md, "Numerics": sweeps and hysteresis).
//!
//! The CSV has one row per ε_ad per interface per branch, with the columns
//! `src/inverse/table.rs` reads. Branch names: `independent`, `up`, `down`.
//! Determinism: each point depends only on its parameters (and, on a
//! continuation, on the previous point of the same branch), so results are
//! identical at any thread count; rows are sorted (branch, ε_ad, interface).

use super::aggregate::{relax_aggregate, AggregateParams, AggregateResult, Start};
use super::simulate::contours;
use crate::error::{Error, Result};
use crate::io::atomic::write_atomic;
use crate::io::record_csv::{columns_of, Floats, RecordCsv};
use crate::measure::ContactZone;
use crate::model::RbcModel;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// How the points of a sweep are started.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Continuation {
    /// Every point from the paper's start, in parallel.
    Independent,
    /// Upwards in ε_ad, each from the previous equilibrium.
    Up,
    /// Downwards from a buckled start at the highest ε_ad.
    Down,
    /// Up and down (both branches).
    Both,
}

/// The branch a sweep point belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Branch {
    /// Every point from the paper's start.
    Independent,
    /// Upwards in ε_ad, each from the previous equilibrium.
    Up,
    /// Downwards in ε_ad, from a buckled start.
    Down,
}

impl Branch {
    /// The name in tables and plots.
    pub(crate) fn as_str(&self) -> &'static str {
        match self {
            Branch::Independent => "independent",
            Branch::Up => "up",
            Branch::Down => "down",
        }
    }
}

impl std::fmt::Display for Branch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One CSV row: one interface of one equilibrium of one branch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepRow {
    /// τ of the first cell.
    pub(crate) tau1: f64,
    /// τ of the second cell.
    pub(crate) tau2: f64,
    /// κ_B / model κ_B (first cell's).
    pub(crate) kappa_scale: f64,
    /// ε_ad (µJ/m²).
    pub(crate) eps_ad_uj_m2: f64,
    /// Branch.
    pub(crate) branch: Branch,
    /// Interface index from one tip.
    pub(crate) interface: usize,
    /// Total energy (J/m).
    pub(crate) energy_j_m: f64,
    /// Adhesion energy (J/m).
    pub(crate) adhesion_energy_j_m: f64,
    /// The interface's measurement.
    #[serde(flatten)]
    pub(crate) zone: ContactZone,
    /// Mean gap (µm).
    pub(crate) gap_um: f64,
    /// Solver converged.
    pub converged: bool,
    /// Points per cell.
    pub(crate) n: usize,
}

/// Rows of one relaxed aggregate.
pub(crate) fn rows_of(
    base: &AggregateParams,
    r: &AggregateResult,
    branch: Branch,
) -> Vec<SweepRow> {
    let tau = |i: usize| *base.tau.get(i).or(base.tau.first()).unwrap_or(&f64::NAN);
    r.interfaces
        .iter()
        .map(|f| SweepRow {
            tau1: tau(0),
            tau2: tau(1),
            kappa_scale: *base.kappa_scale.first().unwrap_or(&1.0),
            eps_ad_uj_m2: r.eps_ad_uj_m2,
            branch,
            interface: f.index,
            energy_j_m: r.energy_j_m,
            adhesion_energy_j_m: r.adhesion_energy_j_m,
            zone: f.zone,
            gap_um: f.gap_um,
            converged: r.converged,
            n: r.n,
        })
        .collect()
}

/// The ε_ad values of shard `i` of `k` (every k-th value from the i-th).
pub fn shard(eps: &[f64], i: usize, k: usize) -> Result<Vec<f64>> {
    if k == 0 || i >= k {
        return Err(Error::invalid(
            "shard",
            format!("{i}/{k}"),
            "need i < k (0-based)",
        ));
    }
    Ok(eps.iter().copied().skip(i).step_by(k).collect())
}

/// Run a sweep over `eps` (µJ/m²); `tick` is called after every point.
pub fn run_sweep(
    model: &RbcModel,
    base: &AggregateParams,
    eps: &[f64],
    mode: Continuation,
    tick: &(dyn Fn() + Sync),
) -> Result<Vec<SweepRow>> {
    let mut sorted = eps.to_vec();
    sorted.sort_by(f64::total_cmp);
    let branches: Vec<Branch> = match mode {
        Continuation::Independent => vec![Branch::Independent],
        Continuation::Up => vec![Branch::Up],
        Continuation::Down => vec![Branch::Down],
        Continuation::Both => vec![Branch::Up, Branch::Down],
    };
    let per: Vec<Vec<SweepRow>> = branches
        .par_iter()
        .map(|b| match b {
            Branch::Independent => independent(model, base, &sorted, tick),
            Branch::Up => continuation(model, base, &sorted, Branch::Up, tick),
            Branch::Down => {
                let down: Vec<f64> = sorted.iter().rev().copied().collect();
                continuation(model, base, &down, Branch::Down, tick)
            }
        })
        .collect::<Result<_>>()?;
    let mut rows: Vec<SweepRow> = per.into_iter().flatten().collect();
    // Branches in the order of their names, as the tables have always been.
    rows.sort_by(|a, b| {
        a.branch
            .as_str()
            .cmp(b.branch.as_str())
            .then(a.eps_ad_uj_m2.total_cmp(&b.eps_ad_uj_m2))
            .then(a.interface.cmp(&b.interface))
    });
    Ok(rows)
}

fn independent(
    model: &RbcModel,
    base: &AggregateParams,
    eps: &[f64],
    tick: &(dyn Fn() + Sync),
) -> Result<Vec<SweepRow>> {
    let rows: Vec<Vec<SweepRow>> = eps
        .par_iter()
        .map(|&e| {
            let p = AggregateParams {
                eps_ad_uj_m2: e,
                ..base.clone()
            };
            let r = relax_aggregate(model, &p)?;
            tick();
            Ok(rows_of(base, &r, Branch::Independent))
        })
        .collect::<Result<_>>()?;
    Ok(rows.into_iter().flatten().collect())
}

fn continuation(
    model: &RbcModel,
    base: &AggregateParams,
    eps: &[f64],
    branch: Branch,
    tick: &(dyn Fn() + Sync),
) -> Result<Vec<SweepRow>> {
    let mut out = Vec::new();
    let mut warm = None;
    for &e in eps {
        let p = AggregateParams {
            eps_ad_uj_m2: e,
            start: if branch == Branch::Down {
                Start::Buckled
            } else {
                base.start
            },
            contours: warm.take(),
            // A branch starts single-level: the committed tables
            // (models/tables) were made so, and a two-level first point
            // lands on a neighbouring discrete minimum whose small
            // differences then travel along the branch (≤ 2% in amplitude).
            two_level: false,
            ..base.clone()
        };
        let r = relax_aggregate(model, &p)?;
        tick();
        out.extend(rows_of(base, &r, branch));
        // ε_ad = 0 leaves the cells apart: the next point restarts fresh.
        if e > 0.0 {
            warm = Some(contours(&r.curves));
        }
    }
    Ok(out)
}

/// Write rows as CSV (atomically).
pub fn write_csv(path: &Path, rows: &[SweepRow]) -> Result<()> {
    let bad = |e: String| Error::output(path, e);
    let Some(first) = rows.first() else {
        return write_atomic(path, b"");
    };
    let mut table = RecordCsv::new(columns_of(first), Floats::Shortest).map_err(bad)?;
    for r in rows {
        table.push(r).map_err(bad)?;
    }
    write_atomic(path, &table.finish().map_err(bad)?)
}

/// Read a sweep CSV.
pub(crate) fn read_csv(path: &Path) -> Result<Vec<SweepRow>> {
    crate::io::record_csv::read_records(path)
}

/// Merge shards: all rows, sorted and de-duplicated by (pair, branch, ε_ad, interface).
pub fn merge(paths: &[PathBuf]) -> Result<Vec<SweepRow>> {
    let mut rows = Vec::new();
    for p in paths {
        rows.extend(read_csv(p)?);
    }
    rows.sort_by(|a, b| {
        a.tau1
            .total_cmp(&b.tau1)
            .then(a.tau2.total_cmp(&b.tau2))
            .then(a.branch.as_str().cmp(b.branch.as_str()))
            .then(a.eps_ad_uj_m2.total_cmp(&b.eps_ad_uj_m2))
            .then(a.interface.cmp(&b.interface))
    });
    rows.dedup_by(|a, b| {
        a.tau1 == b.tau1
            && a.tau2 == b.tau2
            && a.branch == b.branch
            && a.eps_ad_uj_m2 == b.eps_ad_uj_m2
            && a.interface == b.interface
    });
    Ok(rows)
}

#[cfg(test)]
mod tests;
