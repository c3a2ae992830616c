//! Adhering aggregates on the fast path: n cells (doublet, rouleau of 7,
//! any n) side by side, flat faces facing, at the model's initial surface
//! gap (paper: 600 nm), each with its own τ and κ_B, relaxed to the minimum
//! of E_B + E_adh at fixed area and perimeter of every cell by
//! [`relax_cells`] with the Lennard-Jones term of [`super::adhesion`].
//!
//! Initial states ([`Start`]):
//! - `paper`: each cell's free equilibrium shape (long axis along x),
//!   stacked along y at the initial gap, plus a small seeded asymmetric
//!   perturbation so the symmetric flat state can be left: every vertex
//!   moves along y by δ(θ) = Σ_{m=2..6} a_m cos(mθ + φ_m), θ the polar angle
//!   about the cell's centroid, a_m ~ N(0,1), φ_m ~ U(0, 2π) from
//!   `ChaCha8Rng::seed_from_u64(seed + cell)`, scaled so max|δ| =
//!   `perturbation_um` (default 0.02 µm);
//! - `flat`: the same without perturbation (the flat contact, which stays
//!   flat where it is a local minimum: the metastable branch);
//! - `buckled`: every cell displaced by y += A₀ sin(2π(x − x_c)/W) (W its
//!   width, A₀ = `buckled_amplitude_um`, default 0.4 µm), an S-shaped start;
//! - a contour file (continuation from a neighbouring ε_ad): its shapes
//!   and positions as they are, with the targets of the requested τ.
//!
//! At ε_ad = 0 there is no interaction: each cell relaxes on its own and
//! stays where it was placed (the cells do not aggregate).

use super::adhesion::{AdhesionQuadrature, LjAdhesion, SwitchedLj};
use super::contact::{measure_interfaces, InterfaceSummary};
use super::equilibrium::{
    relax_cells, relax_free_cell_to, CellTarget, FastOptions, PositionTerm, SqpOptions,
};
use super::geometry::Curve;
use super::lennard_jones::LjParams;
use super::shapes::{self, check_points};
use super::simulate::layout_side_by_side;
use crate::error::{Error, Result};
use crate::io::contours::CellContour;
use crate::measure::contact_zone::MeasureSettings;
use crate::measure::contour_contacts::ContactSettings;
use crate::model::RbcModel;
use crate::sim::stop::{RoundInfo, StopReason};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rayon::prelude::*;
use serde::Serialize;
use std::f64::consts::PI;

/// Version of the aggregate physics and numerics (part of cache keys).
pub(crate) const AGGREGATE_MODEL_VERSION: u32 = 2;

/// Initial state of an aggregate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Start {
    /// Flat contact, no perturbation.
    Flat,
    /// S-shaped initial deformation.
    Buckled,
    /// The paper's: side by side at the initial gap, seeded small perturbation.
    Paper,
}

/// Parameters of an aggregate relaxation.
#[derive(Debug, Clone)]
pub struct AggregateParams {
    /// Number of cells.
    pub cells: usize,
    /// τ per cell (one value = all).
    pub tau: Vec<f64>,
    /// κ_B / model κ_B per cell (one value = all).
    pub kappa_scale: Vec<f64>,
    /// Points per cell.
    pub n: usize,
    /// Adhesion energy ε_ad (µJ/m²).
    pub eps_ad_uj_m2: f64,
    /// Initial state (ignored when `contours` is given).
    pub start: Start,
    /// Seed of the perturbation.
    pub seed: u64,
    /// Largest perturbation displacement (µm).
    pub perturbation_um: f64,
    /// Amplitude of the `buckled` start (µm).
    pub buckled_amplitude_um: f64,
    /// Start from these shapes and positions (µm) instead.
    pub contours: Option<Vec<CellContour>>,
    /// Adhesion quadrature.
    pub quadrature: AdhesionQuadrature,
    /// Newton options of one round (see [`relax_aggregate`]).
    pub sqp: SqpOptions,
    /// Most rounds of Newton iterations.
    pub max_rounds: usize,
    /// From the paper's start at N ≥ 128: relax at N/2 first and start from
    /// that equilibrium (see [`relax_aggregate`]). Default on.
    pub two_level: bool,
    /// Stationarity: relative energy change over one round below this.
    pub energy_tol: f64,
    /// Contact finding.
    pub contact: ContactSettings,
    /// Interface measurement.
    pub measure: MeasureSettings,
    /// Caps on cells and points per cell (lifted by `--force`).
    pub limits: crate::limits::WorkLimits,
}

impl Default for AggregateParams {
    fn default() -> Self {
        AggregateParams {
            cells: 2,
            tau: vec![0.65],
            kappa_scale: vec![1.0],
            n: 128,
            eps_ad_uj_m2: 1.0,
            start: Start::Paper,
            seed: 1,
            perturbation_um: 0.02,
            buckled_amplitude_um: 0.4,
            contours: None,
            quadrature: AdhesionQuadrature::default(),
            sqp: SqpOptions {
                max_iter: 300,
                ..SqpOptions::default()
            },
            max_rounds: 2,
            two_level: true,
            energy_tol: 1e-8,
            contact: ContactSettings::default(),
            measure: MeasureSettings::default(),
            limits: Default::default(),
        }
    }
}

/// One cell of the result.
#[derive(Debug, Clone, Serialize)]
pub struct AggregateCell {
    /// Reduced area of the final polygon.
    pub tau: f64,
    /// κ_B (J).
    pub(crate) kappa_j: f64,
    /// Perimeter (µm).
    pub perimeter_um: f64,
    /// Area (µm²).
    pub area_um2: f64,
    /// Bending energy (J/m).
    pub bending_energy_j_m: f64,
    /// Centroid (µm).
    pub(crate) centroid_um: [f64; 2],
}

/// The relaxed aggregate.
#[derive(Debug, Clone, Serialize)]
pub struct AggregateResult {
    /// ε_ad (µJ/m²).
    pub(crate) eps_ad_uj_m2: f64,
    /// Points per cell.
    pub n: usize,
    /// The cells.
    pub cells: Vec<AggregateCell>,
    /// Total bending energy (J/m).
    pub bending_energy_j_m: f64,
    /// Adhesion energy (J/m).
    pub adhesion_energy_j_m: f64,
    /// Total energy (J/m).
    pub energy_j_m: f64,
    /// Largest relative area error over cells.
    pub area_drift: f64,
    /// Largest relative perimeter error over cells.
    pub perimeter_drift: f64,
    /// Newton iterations.
    pub iterations: usize,
    /// Converged to a minimum.
    pub converged: bool,
    /// Why the solver stopped.
    pub stop_reason: StopReason,
    /// The measured interfaces, ordered from one tip.
    pub interfaces: Vec<InterfaceSummary>,
    /// Final shapes (m).
    #[serde(skip)]
    pub curves: Vec<Curve>,
}

fn per_cell(v: &[f64], n: usize, name: &str) -> Result<Vec<f64>> {
    match v.len() {
        1 => Ok(vec![v[0]; n]),
        k if k == n => Ok(v.to_vec()),
        k => Err(Error::invalid(
            name,
            format!("{k} values"),
            format!("give one value or one per cell ({n})"),
        )),
    }
}

/// Targets (perimeter m, area m², κ J) of every cell.
fn targets(model: &RbcModel, p: &AggregateParams) -> Result<Vec<(f64, f64, f64)>> {
    let taus = per_cell(&p.tau, p.cells, "tau")?;
    let ks = per_cell(&p.kappa_scale, p.cells, "kappa-scale")?;
    let r0 = model.cell.r0_um * 1e-6;
    taus.iter()
        .zip(&ks)
        .map(|(&t, &k)| {
            crate::model::check_tau("tau", t)?;
            crate::model::positive("kappa-scale", k)?;
            Ok((
                2.0 * PI * r0 / t.sqrt(),
                PI * r0 * r0,
                k * model.cell.kappa_j,
            ))
        })
        .collect()
}

/// The initial shapes and positions (m).
pub(crate) fn initial_state(model: &RbcModel, p: &AggregateParams) -> Result<Vec<Curve>> {
    check_points(p.n)?;
    if p.cells == 0 {
        return Err(Error::invalid("cells", 0, "need at least one cell"));
    }
    if let Some(cs) = &p.contours {
        if cs.len() != p.cells {
            return Err(Error::invalid(
                "cells",
                p.cells,
                format!("the contour file has {} cells", cs.len()),
            ));
        }
        return cs
            .iter()
            .map(|c| shapes::from_contour(c, p.n, false))
            .collect();
    }
    let tg = targets(model, p)?;
    let taus = per_cell(&p.tau, p.cells, "tau")?;
    let r0 = model.cell.r0_um * 1e-6;
    let opts = FastOptions {
        extrapolate: false,
        ..FastOptions::default()
    };
    let free: Vec<Curve> = (0..p.cells)
        .into_par_iter()
        .map(|i| {
            let e = shapes::ellipse(taus[i], r0, p.n)?;
            Ok(relax_free_cell_to(&e, tg[i].0, tg[i].1, i, &opts)?.curve)
        })
        .collect::<Result<_>>()?;
    let placed = layout_side_by_side(&free, model.adhesion.initial_gap_nm * 1e-9);
    Ok(placed
        .iter()
        .enumerate()
        .map(|(i, c)| match p.start {
            Start::Flat => c.clone(),
            Start::Paper => perturbed(c, p.perturbation_um * 1e-6, p.seed.wrapping_add(i as u64)),
            Start::Buckled => s_shaped(c, p.buckled_amplitude_um * 1e-6),
        })
        .collect())
}

/// The seeded asymmetric perturbation of the module header.
pub(crate) fn perturbed(c: &Curve, max_disp: f64, seed: u64) -> Curve {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let modes: Vec<(f64, f64, f64)> = (2..=6)
        .map(|m| {
            let a: f64 = rng.sample(StandardNormal);
            let ph: f64 = rng.random::<f64>() * 2.0 * PI;
            (m as f64, a, ph)
        })
        .collect();
    let g = c.centroid();
    let d: Vec<f64> =
        c.x.iter()
            .zip(&c.y)
            .map(|(x, y)| {
                let t = (y - g[1]).atan2(x - g[0]);
                modes.iter().map(|(m, a, ph)| a * (m * t + ph).cos()).sum()
            })
            .collect();
    let dmax = d.iter().fold(0.0f64, |a, v| a.max(v.abs())).max(1e-300);
    Curve::new(
        c.x.clone(),
        c.y.iter()
            .zip(&d)
            .map(|(y, v)| y + max_disp * v / dmax)
            .collect(),
    )
}

fn s_shaped(c: &Curve, amp: f64) -> Curve {
    let b = c.bounds();
    let (xc, w) = (0.5 * (b[0] + b[1]), b[1] - b[0]);
    Curve::new(
        c.x.clone(),
        c.x.iter()
            .zip(&c.y)
            .map(|(x, y)| y + amp * (2.0 * PI * (x - xc) / w).sin())
            .collect(),
    )
}

/// Relax an aggregate to equilibrium and measure its interfaces.
///
/// Two levels (`two_level`, from the paper's start with adhesion at
/// N ≥ 128): most Newton iterations from the paper's start are spent
/// bringing the cells into contact and letting the contact buckle, at a cost
/// per iteration that grows like N² to N³; the same path at N/2 is 3–4×
/// cheaper per iteration, and its equilibrium is close to the N one (the
/// contact has the same shape; only the discrete detail differs), so the N
/// solve started there needs 15–50 iterations instead of 60–100. The result
/// is an equilibrium at N like any other; the iterations reported are both
/// levels'. (N/2 = 64 keeps the buckled shapes; N/2 = 32 already pins the
/// contact flat, hence one level down only.)
pub fn relax_aggregate(model: &RbcModel, p: &AggregateParams) -> Result<AggregateResult> {
    model.validate()?;
    p.limits.check(p.cells, p.n)?;
    if !(p.eps_ad_uj_m2.is_finite() && p.eps_ad_uj_m2 >= 0.0) {
        return Err(Error::invalid("eps-uj-m2", p.eps_ad_uj_m2, "must be >= 0"));
    }
    let two_level = p.two_level
        && p.contours.is_none()
        && p.start == Start::Paper
        && p.cells >= 2
        && p.eps_ad_uj_m2 > 0.0
        && p.n >= 128;
    if two_level {
        return relax_two_level(model, p);
    }
    let tg = targets(model, p)?;
    let init = initial_state(model, p)?;
    let ell = 1e-6;
    let kref = model.cell.kappa_j;
    let e_unit = kref / ell;
    let lj_si = LjParams::from_eps_ad(
        p.eps_ad_uj_m2 * 1e-6,
        model.adhesion.d0_nm * 1e-9,
        model.adhesion.d0_reading,
    )?;
    let (curves, bending, adhesion, iterations, converged, reason) =
        if p.eps_ad_uj_m2 == 0.0 || p.cells < 2 {
            relax_apart(&init, &tg, p)?
        } else {
            let cells: Vec<CellTarget> = init
                .iter()
                .zip(&tg)
                .map(|(c, t)| CellTarget {
                    initial: c.clone(),
                    perimeter: t.0,
                    area: t.1,
                    kappa: t.2,
                })
                .collect();
            let lj = SwitchedLj::new(&lj_si, &p.quadrature, ell, e_unit);
            let sides: Vec<f64> = tg.iter().map(|t| t.0 / ell / p.n as f64).collect();
            let term = LjAdhesion::new(lj, p.quadrature.upsample, &sides);
            let (r, conv, reason) = relax_rounds(cells, term, ell, kref, p)?;
            // Adhesion energy of the final vertices, same quadrature.
            let lj2 = SwitchedLj::new(&lj_si, &p.quadrature, ell, e_unit);
            let term2 = LjAdhesion::new(lj2, p.quadrature.upsample, &sides);
            let pos: Vec<Vec<[f64; 2]>> = r
                .curves
                .iter()
                .map(|c| {
                    c.x.iter()
                        .zip(&c.y)
                        .map(|(x, y)| [x / ell, y / ell])
                        .collect()
                })
                .collect();
            let adh = term2.evaluate(&pos, None, None) * e_unit;
            (
                r.curves,
                r.bending_energy,
                adh,
                r.solver.iterations,
                conv,
                reason,
            )
        };
    let cells: Vec<AggregateCell> = curves
        .iter()
        .zip(&tg)
        .zip(&bending)
        .map(|((c, t), &eb)| {
            let a = polygon_area(c);
            let g = c.centroid();
            AggregateCell {
                tau: 4.0 * PI * a / (t.0 * t.0),
                kappa_j: t.2,
                perimeter_um: polygon_perimeter(c) * 1e6,
                area_um2: a * 1e12,
                bending_energy_j_m: eb,
                centroid_um: [g[0] * 1e6, g[1] * 1e6],
            }
        })
        .collect();
    let area_drift = curves
        .iter()
        .zip(&tg)
        .map(|(c, t)| ((polygon_area(c) - t.1) / t.1).abs())
        .fold(0.0, f64::max);
    let perimeter_drift = curves
        .iter()
        .zip(&tg)
        .map(|(c, t)| ((polygon_perimeter(c) - t.0) / t.0).abs())
        .fold(0.0, f64::max);
    let eb: f64 = bending.iter().sum();
    Ok(AggregateResult {
        eps_ad_uj_m2: p.eps_ad_uj_m2,
        n: p.n,
        cells,
        bending_energy_j_m: eb,
        adhesion_energy_j_m: adhesion,
        energy_j_m: eb + adhesion,
        area_drift,
        perimeter_drift,
        iterations,
        converged,
        stop_reason: reason,
        interfaces: measure_interfaces(&curves, p.eps_ad_uj_m2, &p.contact, &p.measure),
        curves,
    })
}

/// The two-level relaxation of [`relax_aggregate`]: N/2 from the paper's
/// start, then N from that equilibrium. A coarse level that fails or does
/// not converge is no start: then N is solved from the paper's start.
fn relax_two_level(model: &RbcModel, p: &AggregateParams) -> Result<AggregateResult> {
    let coarse_params = AggregateParams {
        n: p.n / 2,
        two_level: false,
        ..p.clone()
    };
    let single = AggregateParams {
        two_level: false,
        ..p.clone()
    };
    let coarse = match relax_aggregate(model, &coarse_params) {
        Ok(c) if c.converged => c,
        _ => return relax_aggregate(model, &single),
    };
    let fine_params = AggregateParams {
        contours: Some(crate::sim::simulate::contours(&coarse.curves)),
        two_level: false,
        ..p.clone()
    };
    let mut r = relax_aggregate(model, &fine_params)?;
    r.stop_reason = StopReason::FromCoarse {
        reason: Box::new(r.stop_reason),
        n: p.n,
        coarse_n: coarse_params.n,
        coarse_iterations: coarse.iterations,
    };
    r.iterations += coarse.iterations;
    Ok(r)
}

/// Newton in rounds of `p.sqp.max_iter` iterations, each restarted from the
/// last shapes (re-gauged): stops when the solver converges (reduced
/// gradient 1e-9, positive-definite reduced Hessian) or when the total
/// energy changed by less than `energy_tol` (relative) over a round with the
/// constraints met. With the damped Newton of [`super::equilibrium::sqp`] a
/// doublet converges in one round of 30–80 iterations; the second round is
/// a safety net.
fn relax_rounds(
    mut cells: Vec<CellTarget>,
    term: LjAdhesion,
    ell: f64,
    kref: f64,
    p: &AggregateParams,
) -> Result<(super::equilibrium::CoupledResult, bool, StopReason)> {
    let term = std::sync::Arc::new(term);
    let mut last = f64::INFINITY;
    let mut total_it = 0;
    for round in 0..p.max_rounds.max(1) {
        let boxed: Box<dyn PositionTerm> = Box::new(SharedTerm(term.clone()));
        let mut r = relax_cells(&cells, vec![boxed], ell, kref, &p.sqp)?;
        total_it += r.solver.iterations;
        r.solver.iterations = total_it;
        let e = r.total_energy;
        let de = ((e - last) / e).abs();
        let info = RoundInfo {
            iterations: total_it,
            reduced_gradient: r.solver.reduced_gradient,
            constraint_residual: r.solver.constraint_violation,
            energy_change: (round > 0).then_some(de),
        };
        if r.solver.converged {
            return Ok((r, true, StopReason::AggregateConverged(info)));
        }
        if de < p.energy_tol && r.solver.constraint_violation < 1e-5 {
            return Ok((r, true, StopReason::AggregateStationary(info)));
        }
        if round + 1 == p.max_rounds.max(1) {
            return Ok((r, false, StopReason::RoundsExhausted(info)));
        }
        last = e;
        for (c, curve) in cells.iter_mut().zip(&r.curves) {
            c.initial = curve.clone();
        }
    }
    unreachable!("the loop returns on its last round")
}

/// An `Arc`'d term, so rounds reuse the upsampling matrices.
struct SharedTerm(std::sync::Arc<LjAdhesion>);

impl PositionTerm for SharedTerm {
    fn evaluate(
        &self,
        pos: &[Vec<[f64; 2]>],
        grad: Option<&mut [Vec<[f64; 2]>]>,
        hess: Option<&mut nalgebra::DMatrix<f64>>,
    ) -> f64 {
        self.0.evaluate(pos, grad, hess)
    }

    fn coupled_pairs(&self, pos: &[Vec<[f64; 2]>]) -> Option<Vec<(usize, usize)>> {
        self.0.coupled_pairs(pos)
    }
}

type Relaxed = (Vec<Curve>, Vec<f64>, f64, usize, bool, StopReason);

/// No interaction: every cell relaxes on its own, centroid kept.
fn relax_apart(init: &[Curve], tg: &[(f64, f64, f64)], p: &AggregateParams) -> Result<Relaxed> {
    let opts = FastOptions {
        extrapolate: false,
        sqp: p.sqp,
    };
    let cells: Vec<_> = init
        .par_iter()
        .enumerate()
        .map(|(i, c)| relax_free_cell_to(c, tg[i].0, tg[i].1, i, &opts))
        .collect::<Result<_>>()?;
    let curves: Vec<Curve> = cells
        .iter()
        .zip(init)
        .map(|(f, c0)| {
            let (g, g0) = (f.curve.centroid(), c0.centroid());
            f.curve.translated(g0[0] - g[0], g0[1] - g[1])
        })
        .collect();
    let bending = cells
        .iter()
        .zip(tg)
        .map(|(c, t)| c.reduced_energy_polygon * t.2 / c.perimeter)
        .collect();
    let it = cells.iter().map(|c| c.iterations).sum();
    let conv = cells.iter().all(|c| c.converged);
    let reason = if conv {
        StopReason::NoInteraction
    } else {
        StopReason::Cells(cells.iter().map(|c| c.stop_reason.clone()).collect())
    };
    Ok((curves, bending, 0.0, it, conv, reason))
}

/// Area of the polygon through the vertices (m²).
pub(crate) fn polygon_area(c: &Curve) -> f64 {
    let n = c.len();
    0.5 * (0..n)
        .map(|k| {
            let j = (k + 1) % n;
            c.x[k] * c.y[j] - c.x[j] * c.y[k]
        })
        .sum::<f64>()
}

/// Perimeter of the polygon through the vertices (m).
pub(crate) fn polygon_perimeter(c: &Curve) -> f64 {
    let n = c.len();
    (0..n)
        .map(|k| {
            let j = (k + 1) % n;
            (c.x[j] - c.x[k]).hypot(c.y[j] - c.y[k])
        })
        .sum()
}

pub mod stokes;

#[cfg(test)]
mod tests;
