//! `rouleau simulate` as a library call: build the initial cells, place them
//! side by side, relax them on the fast path or by Stokes dynamics, and
//! summarise the result in the units of the outside world (µm, J/m).
//!
//! Layout: every cell has its long axis along x; cells are stacked along y
//! (flat faces facing, as in a rouleau) with the model's surface-to-surface
//! gap (paper: 600 nm), cell 0 at the bottom, the stack centred on the origin.

use super::equilibrium::{relax_free_cell_to, FastCell, FastOptions};
use super::geometry::Curve;
use super::shapes::{self, check_points};
use super::stepper::{relax_stokes, Progress, StokesOptions};
use crate::error::{Error, Result};
use crate::io::contours::CellContour;
use crate::model::RbcModel;
use crate::sim::stop::StopReason;
use rayon::prelude::*;
use serde::Serialize;
use std::f64::consts::PI;

/// How the equilibrium is reached.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Dynamics {
    /// Direct constrained minimisation (default; `equilibrium`).
    Fast,
    /// The paper's boundary-integral Stokes relaxation (`stepper`).
    Stokes,
}

/// The initial shape of each cell.
#[derive(Debug, Clone, PartialEq)]
pub enum InitialShape {
    /// Ellipse of the requested τ.
    Ellipse,
    /// Discocyte-like outline of the requested τ (limited τ window).
    Discocyte,
    /// Outlines from a contour file (µm), one per cell; their own τ is used.
    Contours(Vec<CellContour>),
}

/// Parameters of a simulation beyond the model.
#[derive(Debug, Clone)]
pub struct SimulationParams {
    /// Number of cells.
    pub cells: usize,
    /// Reduced area per cell (one value = all cells).
    pub tau: Vec<f64>,
    /// Points per cell.
    pub n: usize,
    /// Fast path or Stokes relaxation.
    pub dynamics: Dynamics,
    /// Initial shape.
    pub initial: InitialShape,
    /// Stokes options (nondimensional, see `stepper`).
    pub stokes: StokesOptions,
    /// Fast-path options.
    pub fast: FastOptions,
    /// Caps on cells and points per cell (lifted by `--force`).
    pub limits: crate::limits::WorkLimits,
}

impl Default for SimulationParams {
    fn default() -> Self {
        SimulationParams {
            cells: 1,
            tau: vec![0.65],
            n: 128,
            dynamics: Dynamics::Fast,
            initial: InitialShape::Ellipse,
            stokes: StokesOptions::default(),
            fast: FastOptions::default(),
            limits: Default::default(),
        }
    }
}

/// Per-cell figures of the JSON summary.
#[derive(Debug, Clone, Serialize)]
pub struct CellSummary {
    /// Reduced area 4πS/L² of the final shape.
    pub tau: f64,
    /// Perimeter (µm).
    pub perimeter_um: f64,
    /// Area (µm²).
    pub area_um2: f64,
    /// Bending energy κ_B/2 ∮c² dl (J/m).
    pub bending_energy_j_m: f64,
    /// e = E_B L/κ_B (2π² for a circle).
    pub reduced_bending_energy: f64,
    /// Centroid (µm).
    pub(crate) centroid_um: [f64; 2],
}

/// The JSON summary of a run.
#[derive(Debug, Clone, Serialize)]
pub struct SimulationSummary {
    /// Per-cell figures.
    pub cells: Vec<CellSummary>,
    /// Points per cell.
    pub n: usize,
    /// `fast` or `stokes`.
    pub dynamics: Dynamics,
    /// Time steps (Stokes) or Newton iterations summed over cells (fast).
    pub steps: usize,
    /// Simulated time (s); 0 on the fast path.
    pub time_s: f64,
    /// Max |u| on the last step (m/s); null on the fast path (no dynamics).
    pub(crate) velocity_norm: Option<f64>,
    /// Largest relative area drift of a cell (final vs target).
    pub area_drift: f64,
    /// Largest relative perimeter drift of a cell (final vs target).
    pub perimeter_drift: f64,
    /// Stokes: largest per-step area/perimeter correction (the scheme's raw error).
    pub(crate) max_step_correction: Option<f64>,
    /// Reached the equilibrium criterion.
    pub converged: bool,
    /// What stopped the run.
    pub stop_reason: StopReason,
    /// Wall-clock seconds of the relaxation.
    pub wall_s: f64,
}

/// Everything a run produces.
#[derive(Debug, Clone)]
pub struct SimulationOutput {
    /// Summary (JSON).
    pub summary: SimulationSummary,
    /// Final shapes (m), counter-clockwise.
    pub curves: Vec<Curve>,
    /// (time s, total bending energy J/m); empty on the fast path.
    pub energy_history: Vec<(f64, f64)>,
    /// Stokes snapshots (step, time s, shapes).
    pub snapshots: Vec<(usize, f64, Vec<Curve>)>,
}

fn tau_of(params: &SimulationParams, i: usize) -> Result<f64> {
    match params.tau.len() {
        1 => Ok(params.tau[0]),
        k if k == params.cells => Ok(params.tau[i]),
        k => Err(Error::invalid(
            "tau",
            format!("{k} values"),
            format!("give one τ or one per cell ({})", params.cells),
        )),
    }
}

/// The initial shapes (m), not yet placed.
pub(crate) fn initial_shapes(model: &RbcModel, params: &SimulationParams) -> Result<Vec<Curve>> {
    check_points(params.n)?;
    params.limits.check(params.cells, params.n)?;
    if params.cells == 0 {
        return Err(Error::invalid("cells", 0, "need at least one cell"));
    }
    let r0 = model.cell.r0_um * 1e-6;
    (0..params.cells)
        .map(|i| match &params.initial {
            InitialShape::Ellipse => shapes::ellipse(tau_of(params, i)?, r0, params.n),
            InitialShape::Discocyte => shapes::discocyte(tau_of(params, i)?, r0, params.n),
            InitialShape::Contours(cs) => {
                let c = cs.get(i).ok_or_else(|| {
                    Error::invalid(
                        "cells",
                        params.cells,
                        format!("the contour file has only {} cells", cs.len()),
                    )
                })?;
                shapes::from_contour(c, params.n, true)
            }
        })
        .collect()
}

/// Stack centred cells along y with surface gap `gap` (m), centred on the origin.
pub(crate) fn layout_side_by_side(curves: &[Curve], gap: f64) -> Vec<Curve> {
    let centred: Vec<Curve> = curves
        .iter()
        .map(|c| {
            let g = c.centroid();
            c.translated(-g[0], -g[1])
        })
        .collect();
    let mut y = 0.0;
    let mut placed = Vec::with_capacity(curves.len());
    for (i, c) in centred.iter().enumerate() {
        let b = c.bounds();
        if i > 0 {
            y += gap - b[2];
        } else {
            y = -b[2];
        }
        placed.push(c.translated(0.0, y));
        y += b[3];
    }
    let top = placed.last().map(|c| c.bounds()[3]).unwrap_or(0.0);
    let bottom = placed.first().map(|c| c.bounds()[2]).unwrap_or(0.0);
    let shift = -0.5 * (top + bottom);
    placed.iter().map(|c| c.translated(0.0, shift)).collect()
}

/// Targets of cell i: perimeter and area from R0 and τ (the model's cell),
/// or the initial curve's own for contour starts.
fn targets(
    model: &RbcModel,
    params: &SimulationParams,
    init: &Curve,
    i: usize,
) -> Result<(f64, f64)> {
    match params.initial {
        InitialShape::Contours(_) => Ok((init.perimeter(), init.area())),
        _ => {
            let r0 = model.cell.r0_um * 1e-6;
            let tau = tau_of(params, i)?;
            Ok((2.0 * PI * r0 / tau.sqrt(), PI * r0 * r0))
        }
    }
}

/// Run a simulation of free cells.
pub fn simulate(
    model: &RbcModel,
    params: &SimulationParams,
    progress: Option<&(dyn Fn(&Progress) + Sync)>,
) -> Result<SimulationOutput> {
    model.validate()?;
    let init = initial_shapes(model, params)?;
    let gap = model.adhesion.initial_gap_nm * 1e-9;
    let kappa = model.cell.kappa_j;
    let start = std::time::Instant::now();
    let tg: Vec<(f64, f64)> = (0..init.len())
        .map(|i| targets(model, params, &init[i], i))
        .collect::<Result<_>>()?;
    let out = match params.dynamics {
        Dynamics::Fast => {
            let cells: Vec<FastCell> = (0..init.len())
                .into_par_iter()
                .map(|i| relax_free_cell_to(&init[i], tg[i].0, tg[i].1, i, &params.fast))
                .collect::<Result<_>>()?;
            let curves = layout_side_by_side(
                &cells.iter().map(|c| c.curve.clone()).collect::<Vec<_>>(),
                gap,
            );
            let energies: Vec<f64> = cells.iter().map(|c| c.reduced_energy()).collect();
            // The polygon's own perimeter and area (what e refers to), not the interpolant's.
            let lengths: Vec<(f64, f64)> = cells.iter().map(|c| (c.perimeter, c.area)).collect();
            let summary = SimulationSummary {
                cells: summarise(&curves, &lengths, &energies, kappa),
                n: params.n,
                dynamics: Dynamics::Fast,
                steps: cells.iter().map(|c| c.iterations).sum(),
                time_s: 0.0,
                velocity_norm: None,
                area_drift: max_drift(cells.iter().map(|c| c.area), tg.iter().map(|t| t.1)),
                perimeter_drift: max_drift(
                    cells.iter().map(|c| c.perimeter),
                    tg.iter().map(|t| t.0),
                ),
                max_step_correction: None,
                converged: cells.iter().all(|c| c.converged),
                stop_reason: fast_reason(&cells),
                wall_s: start.elapsed().as_secs_f64(),
            };
            SimulationOutput {
                summary,
                curves,
                energy_history: Vec::new(),
                snapshots: Vec::new(),
            }
        }
        Dynamics::Stokes => {
            // Start exactly at the targets: the sampled initial shape misses
            // them by its resolution (~1e-5 for τ = 0.4 at N = 128).
            let exact = super::stepper::onto_targets(&init, &tg)?;
            let placed = layout_side_by_side(&exact, gap);
            let kap = vec![kappa; placed.len()];
            let run = relax_stokes(
                &placed,
                &kap,
                model.fluid.outer_viscosity_pa_s,
                &params.stokes,
                progress,
            )?;
            let energies: Vec<f64> = run
                .curves
                .iter()
                .map(|c| c.reduced_bending_energy())
                .collect();
            let lengths: Vec<(f64, f64)> = run
                .curves
                .iter()
                .map(|c| (c.perimeter(), c.area()))
                .collect();
            // Stokes conserves the initial curves' own area and perimeter
            // (which differ from the targets by the initial shape's resolution).
            let summary = SimulationSummary {
                cells: summarise(&run.curves, &lengths, &energies, kappa),
                n: params.n,
                dynamics: Dynamics::Stokes,
                steps: run.steps,
                time_s: run.time_s,
                velocity_norm: Some(run.velocity_norm),
                area_drift: run.area_drift,
                perimeter_drift: run.perimeter_drift,
                max_step_correction: Some(run.max_step_correction),
                converged: run.converged,
                stop_reason: run.stop_reason.clone(),
                wall_s: start.elapsed().as_secs_f64(),
            };
            SimulationOutput {
                summary,
                curves: run.curves,
                energy_history: run.energy_history,
                snapshots: run.snapshots,
            }
        }
    };
    Ok(out)
}

fn fast_reason(cells: &[FastCell]) -> StopReason {
    match cells.iter().enumerate().find(|(_, c)| !c.converged) {
        None => StopReason::NewtonMinimum,
        Some((i, c)) => StopReason::CellNotConverged {
            cell: i,
            reason: Box::new(c.stop_reason.clone()),
        },
    }
}

fn max_drift(got: impl Iterator<Item = f64>, want: impl Iterator<Item = f64>) -> f64 {
    got.zip(want)
        .map(|(g, w)| ((g - w) / w).abs())
        .fold(0.0, f64::max)
}

fn summarise(
    curves: &[Curve],
    lengths: &[(f64, f64)],
    reduced: &[f64],
    kappa: f64,
) -> Vec<CellSummary> {
    curves
        .iter()
        .zip(lengths)
        .zip(reduced)
        .map(|((c, &(l, a)), &e)| {
            let g = c.centroid();
            CellSummary {
                tau: 4.0 * PI * a / (l * l),
                perimeter_um: l * 1e6,
                area_um2: a * 1e12,
                bending_energy_j_m: e * kappa / l,
                reduced_bending_energy: e,
                centroid_um: [g[0] * 1e6, g[1] * 1e6],
            }
        })
        .collect()
}

/// Final shapes as contour records (µm), counter-clockwise.
pub fn contours(curves: &[Curve]) -> Vec<CellContour> {
    curves
        .iter()
        .enumerate()
        .map(|(i, c)| shapes::to_contour(c, i))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_and_stokes_agree_through_the_driver() {
        let model = RbcModel::default();
        let mut p = SimulationParams {
            n: 64,
            ..Default::default()
        };
        let fast = simulate(&model, &p, None).unwrap();
        p.dynamics = Dynamics::Stokes;
        let stokes = simulate(&model, &p, None).unwrap();
        let (ef, es) = (
            fast.summary.cells[0].reduced_bending_energy,
            stokes.summary.cells[0].reduced_bending_energy,
        );
        assert!(fast.summary.converged && stokes.summary.converged);
        assert!((ef - es).abs() < 1e-3 * es, "{ef} vs {es}");
        assert!((fast.summary.cells[0].tau - 0.65).abs() < 1e-3);
        assert!(stokes.summary.area_drift < 1e-6 && stokes.summary.perimeter_drift < 1e-6);
    }

    #[test]
    fn bad_input_is_an_error() {
        let model = RbcModel::default();
        for p in [
            SimulationParams {
                tau: vec![1.2],
                ..Default::default()
            },
            SimulationParams {
                tau: vec![0.0],
                ..Default::default()
            },
            SimulationParams {
                n: 100 + 1,
                ..Default::default()
            },
            SimulationParams {
                n: 8,
                ..Default::default()
            },
            SimulationParams {
                n: 14 * 7,
                ..Default::default()
            },
            SimulationParams {
                tau: vec![0.9],
                initial: InitialShape::Discocyte,
                ..Default::default()
            },
            SimulationParams {
                cells: 2,
                tau: vec![0.6, 0.6, 0.6],
                ..Default::default()
            },
        ] {
            assert!(simulate(&model, &p, None).is_err(), "{p:?}");
        }
    }

    #[test]
    fn cells_are_stacked_with_the_gap() {
        let model = RbcModel::default();
        let p = SimulationParams {
            cells: 3,
            n: 64,
            ..Default::default()
        };
        let out = simulate(&model, &p, None).unwrap();
        for w in out.curves.windows(2) {
            let gap = w[1].bounds()[2] - w[0].bounds()[3];
            assert!((gap - 600e-9).abs() < 1e-12, "{gap}");
        }
    }
}
