//! Stokes relaxation of inextensible vesicles: the semi-implicit scheme of
//! Veerapaneni, Gueyffier, Zorin & Biros (J. Comput. Phys. 2009, §4):
//!
//! X^{n+1} − X^n = Δt [S^n(−κ B^n X^{n+1} + T^n σ^{n+1}) + u_ext^{n+1}],
//! Div^n X^{n+1} = Div^n X^n,
//!
//! with S the self single layer, B = d⁴/ds⁴, T and Div the tension and
//! divergence operators, all with geometry frozen at step n (`stokes`,
//! `bending`, `tension`), one dense 3N × 3N LU per cell per step. The
//! velocity that other cells induce (u_ext, their single layers on the
//! frozen geometry applied to their step-(n+1) forces) is implicit too:
//! all cells are solved together by GMRES preconditioned with the cells'
//! own solves (module `coupled`). A 1e-10 multiple of
//! the mean tension is added to the divergence rows: on a circle the tension
//! is defined only up to a constant (a constant σ makes a uniform normal
//! force, which moves no fluid), and this picks σ of zero mean there while
//! leaving every other shape's constraint unchanged to 1e-10.
//!
//! After each accepted step: equal-arclength reparametrisation (spectral;
//! this is the tangential reparametrisation keeping the points equispaced)
//! with a weak anti-aliasing filter exp(−36 (|k|/(N/2))³⁶), then a correction
//! by a normal displacement (a + b(c − c̄)) n that restores each cell's area
//! and perimeter (Newton on a, b; the per-step corrections are reported).
//!
//! Step-size controller (after Quaife & Biros, J. Comput. Phys. 2016, who use
//! the area and length errors as the local error estimate): err = the
//! largest relative change of a cell's area or perimeter in one uncorrected
//! step; a step with err > 10·tol is rejected; Δt ← Δt·clamp(0.9√(tol/err),
//! 0.5, 2), at most `dt_max`.
//!
//! Equilibrium criterion: max |u| < `velocity_tol` and the relative energy
//! decay rate −(dE/dt)/E < `energy_rate_tol` on the same step (both in the
//! units below); else the time or step limit is reported as "not converged".
//!
//! With an extra force ([`ExplicitForce`], the adhesion) three things
//! change. Its stiffness can be taken implicitly across cells
//! ([`ExplicitForce::stiffness`], module `coupling`). A step whose solve
//! raises the total energy by more than `step_tol` × the bending energy is
//! rejected and halved (a gradient flow cannot; such a step is the
//! explicit remainder going unstable). And the run is also an equilibrium
//! when the total energy changed by less than `stationary_tol` × the
//! bending energy over `stationary_window` steps spanning at least
//! `stationary_time`: strongly adhering cells keep a residual drift (with
//! the cells' mutual flow implicit, measured max |u| 4·10⁻³ for τ
//! 0.50/0.65 at 1.16 µJ/m² and 3·10⁻² for the buckled 0.65/0.65 pair at
//! 3 µJ/m², with the energy constant to 10⁻⁶; weaker contacts reach
//! `velocity_tol`) whose cause has not been found. Near a saddle (a flat
//! contact about to buckle) both criteria can stop a run before the
//! instability has grown: dynamics cannot tell a saddle with a slow
//! unstable mode from a minimum in finite time (see `aggregate::stokes`).
//!
//! Units: the solve is nondimensional — lengths in ℓ = R0 of the first cell,
//! energies in its κ_B, time in µℓ³/κ_B, tension in κ_B/ℓ², velocity in
//! κ_B/(µℓ²); the public API takes and returns SI.

use super::bending::d4_matrix;
use super::geometry::{Curve, Spectral};
use super::stokes::single_layer_matrix;
use super::tension::{divergence_matrix, ds_matrix, tension_matrix};
use crate::error::{Error, Result};
use crate::sim::stop::StopReason;
pub(crate) use coupling::Stiffness;
use nalgebra::{DMatrix, DVector};
use rustfft::num_complex::Complex;
use std::f64::consts::PI;

/// Options of the Stokes relaxation (nondimensional, see the module header).
#[derive(Debug, Clone, Copy)]
pub struct StokesOptions {
    /// First time step.
    pub dt_initial: f64,
    /// Largest time step.
    pub dt_max: f64,
    /// Target relative area/perimeter error per step.
    pub step_tol: f64,
    /// Equilibrium: max |u| below this.
    pub velocity_tol: f64,
    /// Equilibrium: relative energy decay rate below this.
    pub energy_rate_tol: f64,
    /// Step limit.
    pub max_steps: usize,
    /// Time limit.
    pub max_time: f64,
    /// Keep a snapshot every k accepted steps (0 = none).
    pub snapshot_every: usize,
    /// With an extra force: also an equilibrium when the total energy
    /// changed by less than `stationary_tol` × the bending energy over the
    /// last `stationary_window` accepted steps (see [`relax_stokes_with_force`]).
    pub stationary_window: usize,
    /// See `stationary_window`.
    pub stationary_tol: f64,
    /// The window must also span at least this much time (solver units):
    /// a run whose steps collapsed is not stationary, only slow. A flat
    /// contact about to buckle also sits still for a long time (τ 0.65/0.65
    /// at 3 µJ/m²: flat from 0.1 s to beyond 8.6 s ≈ 120 units, where the
    /// default window stopped it; with this criterion off, buckled, 0.15%
    /// lower, by 52 s). A longer window waits for such modes but also for
    /// every slow drift (500 units: the same run had not stopped after
    /// 12 min), so the default stays short and the CLI lets a user wait.
    pub stationary_time: f64,
}

impl Default for StokesOptions {
    fn default() -> Self {
        StokesOptions {
            dt_initial: 1e-2,
            dt_max: 50.0,
            step_tol: 1e-5,
            velocity_tol: 1e-5,
            energy_rate_tol: 1e-7,
            max_steps: 4000,
            max_time: 1e5,
            snapshot_every: 0,
            stationary_window: 50,
            stationary_tol: 1e-5,
            stationary_time: 5.0,
        }
    }
}

/// Progress of a run (for a progress line on stderr).
#[derive(Debug, Clone, Copy)]
pub struct Progress {
    /// Accepted steps so far.
    pub step: usize,
    /// Physical time (s).
    pub time_s: f64,
    /// Current time step (s).
    pub dt_s: f64,
    /// Total bending energy (J/m).
    pub energy_j_m: f64,
    /// Max |u| (m/s).
    pub velocity_m_s: f64,
}

/// Outcome of [`relax_stokes`], in SI.
#[derive(Debug, Clone)]
pub struct StokesRun {
    /// Final shapes (m).
    pub(crate) curves: Vec<Curve>,
    /// Accepted steps.
    pub steps: usize,
    /// Rejected steps.
    pub rejected_steps: usize,
    /// Simulated time (s).
    pub time_s: f64,
    /// Max |u| on the last step (m/s).
    pub velocity_norm: f64,
    /// Largest relative area drift of a cell, final vs initial.
    pub(crate) area_drift: f64,
    /// Largest relative perimeter drift of a cell, final vs initial.
    pub(crate) perimeter_drift: f64,
    /// Largest per-step relative area/perimeter correction applied.
    pub max_step_correction: f64,
    /// GMRES iterations of the cells' coupled solves (module `coupled`),
    /// summed over the accepted steps (0 for one cell).
    pub coupling_iterations: usize,
    /// Reached the equilibrium criterion.
    pub(crate) converged: bool,
    /// Why the run stopped.
    pub(crate) stop_reason: StopReason,
    /// (time s, total bending energy J/m) after each accepted step, starting at t = 0.
    pub energy_history: Vec<(f64, f64)>,
    /// Snapshots (step, time s, shapes) every `snapshot_every` steps.
    pub snapshots: Vec<(usize, f64, Vec<Curve>)>,
}

struct Scales {
    length: f64,
    kappa: f64,
    mu: f64,
}

impl Scales {
    fn time(&self) -> f64 {
        self.mu * self.length.powi(3) / self.kappa
    }
    fn velocity(&self) -> f64 {
        self.length / self.time()
    }
}

/// Relax free cells `initial` (SI) with rigidities `kappa` (J) in a fluid of
/// viscosity `mu` (Pa·s) to equilibrium. `progress` is called after each
/// accepted step.
pub fn relax_stokes(
    initial: &[Curve],
    kappa: &[f64],
    mu: f64,
    opts: &StokesOptions,
    progress: Option<&(dyn Fn(&Progress) + Sync)>,
) -> Result<StokesRun> {
    relax_stokes_with_force(initial, kappa, mu, opts, progress, None)
}

/// The solver's length unit ℓ (m): R0 = √(S/π) of the first cell. An
/// [`ExplicitForce`] sees lengths in ℓ and energies in κ_B of the first cell.
pub(crate) fn solver_length_unit(initial: &[Curve]) -> f64 {
    (initial[0].area() / PI).sqrt()
}

/// An extra membrane force treated explicitly (the Lennard-Jones adhesion,
/// `aggregate::stokes`), in the solver's nondimensional units (see
/// the module header): lengths in ℓ = R0 of cell 0, energies in its κ_B.
pub(crate) trait ExplicitForce: Sync {
    /// Force density on every point of every cell for the shapes `curves`,
    /// and the energy it derives from (added to the energy budget).
    fn evaluate(&self, curves: &[Curve]) -> (Vec<ForceDensity>, f64);

    /// The energy alone (default: from [`ExplicitForce::evaluate`]).
    fn energy(&self, curves: &[Curve]) -> f64 {
        self.evaluate(curves).1
    }

    /// A stiffness to take implicitly: K with f(X + δ) ≈ f(X) − K δ for
    /// displacements δ of the points of all cells (see [`Stiffness`]). The
    /// step then solves with f^n − K (X^{n+1} − X^n), the same force at a
    /// fixed point (equilibria do not depend on K), but the stiff modes K
    /// describes are implicit. Default: none (fully explicit).
    fn stiffness(&self, _curves: &[Curve]) -> Option<Stiffness> {
        None
    }
}

/// A force density (f_x, f_y) at a cell's points.
pub(crate) type ForceDensity = (Vec<f64>, Vec<f64>);

/// [`relax_stokes`] with an extra explicit force: each cell's velocity gains
/// S_ii f_extra,i, and the other cells see f_extra,i as part of its force.
pub(crate) fn relax_stokes_with_force(
    initial: &[Curve],
    kappa: &[f64],
    mu: f64,
    opts: &StokesOptions,
    progress: Option<&(dyn Fn(&Progress) + Sync)>,
    extra: Option<&dyn ExplicitForce>,
) -> Result<StokesRun> {
    if initial.is_empty() || initial.len() != kappa.len() {
        return Err(Error::invalid(
            "cells",
            initial.len(),
            "need one rigidity per cell",
        ));
    }
    let sc = Scales {
        length: solver_length_unit(initial),
        kappa: kappa[0],
        mu,
    };
    let mut curves: Vec<Curve> = initial.iter().map(|c| c.scaled(1.0 / sc.length)).collect();
    let kap: Vec<f64> = kappa.iter().map(|k| k / sc.kappa).collect();
    let a0: Vec<f64> = curves.iter().map(|c| c.area()).collect();
    let l0: Vec<f64> = curves.iter().map(|c| c.perimeter()).collect();
    // The force each cell's last implicit solve exerted, with the curve it sat on.
    let mut sources: Vec<Option<Source>> = vec![None; curves.len()];
    // (bending, total) energy. With an extra force the total can be near
    // zero or negative: rates and tolerances are then measured against the
    // bending energy.
    let energies = |cs: &[Curve]| {
        let eb: f64 = cs.iter().zip(&kap).map(|(c, k)| c.bending_energy(*k)).sum();
        (eb, eb + extra.map(|x| x.energy(cs)).unwrap_or(0.0))
    };
    let mut e_old = energies(&curves).1;
    let mut run = StokesRun {
        curves: Vec::new(),
        steps: 0,
        rejected_steps: 0,
        time_s: 0.0,
        velocity_norm: f64::NAN,
        area_drift: 0.0,
        perimeter_drift: 0.0,
        max_step_correction: 0.0,
        coupling_iterations: 0,
        converged: false,
        // Until the loop below says why it stopped.
        stop_reason: StopReason::StepLimit {
            max_steps: opts.max_steps,
        },
        energy_history: vec![(0.0, e_old * sc.kappa / sc.length)],
        snapshots: Vec::new(),
    };
    let (mut t, mut dt) = (0.0, opts.dt_initial);
    let mut attempts = 0;
    loop {
        if run.steps >= opts.max_steps {
            run.stop_reason = StopReason::StepLimit {
                max_steps: opts.max_steps,
            };
            break;
        }
        if t >= opts.max_time {
            run.stop_reason = StopReason::TimeLimit {
                seconds: opts.max_time * sc.time(),
            };
            break;
        }
        attempts += 1;
        if attempts > 4 * opts.max_steps + 100 {
            run.stop_reason = StopReason::TooManyRejected;
            break;
        }
        let Some(solved) = coupled_step(&curves, &kap, dt, &sources, run.steps, extra)? else {
            dt *= 0.5;
            run.rejected_steps += 1;
            continue;
        };
        let new = solved.outcomes;
        let mut err: f64 = 0.0;
        for (i, o) in new.iter().enumerate() {
            err = err.max(((o.curve.area() - curves[i].area()) / a0[i]).abs());
            err = err.max(((o.curve.perimeter() - curves[i].perimeter()) / l0[i]).abs());
        }
        if !err.is_finite() {
            return Err(Error::Simulation {
                step: run.steps,
                cell: None,
                message: "non-finite shape after the implicit solve (blow-up)".into(),
            });
        }
        if err > 10.0 * opts.step_tol && dt > 1e-12 {
            dt *= (0.9 * (opts.step_tol / err).sqrt()).clamp(0.1, 0.5);
            run.rejected_steps += 1;
            continue;
        }
        let mut vmax: f64 = 0.0;
        for (i, o) in new.iter().enumerate() {
            let c = &o.curve;
            for k in 0..c.len() {
                let u = (c.x[k] - curves[i].x[k]).hypot(c.y[k] - curves[i].y[k]) / dt;
                vmax = vmax.max(u);
            }
        }
        // The energy of the solve's own shapes: what the reparametrisation
        // and area/perimeter correction change on top is not the dynamics'.
        let e_raw = match extra {
            Some(_) => energies(&new.iter().map(|o| o.curve.clone()).collect::<Vec<_>>()).1,
            None => 0.0,
        };
        let mut fixed = Vec::with_capacity(new.len());
        let mut step_correction: f64 = 0.0;
        for (i, o) in new.into_iter().enumerate() {
            let (c, corr) = reparametrise_and_correct(&o.curve, a0[i], l0[i]).map_err(|m| {
                Error::Simulation {
                    step: run.steps,
                    cell: Some(i),
                    message: m,
                }
            })?;
            step_correction = step_correction.max(corr);
            fixed.push(c);
        }
        let (e_bending, e_new) = energies(&fixed);
        let e_scale = if extra.is_some() { e_bending } else { e_new };
        if rises(extra.is_some(), e_old, e_raw, e_scale, opts.step_tol) && dt > 1e-12 {
            dt *= 0.5;
            run.rejected_steps += 1;
            continue;
        }
        run.max_step_correction = run.max_step_correction.max(step_correction);
        run.coupling_iterations += solved.iterations;
        sources = solved.sources;
        curves = fixed;
        t += dt;
        run.steps += 1;
        let rate = (e_old - e_new) / (dt * e_scale);
        e_old = e_new;
        run.energy_history
            .push((t * sc.time(), e_new * sc.kappa / sc.length));
        run.velocity_norm = vmax * sc.velocity();
        if opts.snapshot_every > 0 && run.steps.is_multiple_of(opts.snapshot_every) {
            run.snapshots
                .push((run.steps, t * sc.time(), to_si(&curves, sc.length)));
        }
        if let Some(p) = progress {
            p(&Progress {
                step: run.steps,
                time_s: t * sc.time(),
                dt_s: dt * sc.time(),
                energy_j_m: e_new * sc.kappa / sc.length,
                velocity_m_s: run.velocity_norm,
            });
        }
        let window = window_change(&run.energy_history, opts, sc.time());
        if let (true, Some(change)) = (extra.is_some(), window) {
            let scale = e_scale.abs() * sc.kappa / sc.length;
            if change < opts.stationary_tol * scale {
                run.converged = true;
                run.stop_reason = StopReason::EnergyStationary {
                    change: change / scale,
                    window: opts.stationary_window,
                    max_velocity: vmax,
                };
                break;
            }
        }
        if vmax < opts.velocity_tol && rate.abs() < opts.energy_rate_tol {
            run.converged = true;
            run.stop_reason = StopReason::Settled {
                max_velocity: vmax,
                velocity_tol: opts.velocity_tol,
                rate,
                rate_tol: opts.energy_rate_tol,
            };
            break;
        }
        dt = (dt * (0.9 * (opts.step_tol / err.max(1e-300)).sqrt()).clamp(0.5, 2.0))
            .min(opts.dt_max);
    }
    for (i, c) in curves.iter().enumerate() {
        run.area_drift = run.area_drift.max(((c.area() - a0[i]) / a0[i]).abs());
        run.perimeter_drift = run
            .perimeter_drift
            .max(((c.perimeter() - l0[i]) / l0[i]).abs());
    }
    // Drifts against the caller's own initial curves (the correction targets).
    run.curves = to_si(&curves, sc.length);
    run.time_s = t * sc.time();
    Ok(run)
}

/// |E_now − E| (J/m) over the last `stationary_window` accepted steps of
/// the (time s, energy J/m) `history`, when they span at least
/// `stationary_time` (solver units; `time_unit` s each).
fn window_change(history: &[(f64, f64)], opts: &StokesOptions, time_unit: f64) -> Option<f64> {
    let w = opts.stationary_window;
    if w == 0 || history.len() <= w {
        return None;
    }
    let (now, then) = (history[history.len() - 1], history[history.len() - 1 - w]);
    (now.0 - then.0 >= opts.stationary_time * time_unit).then(|| (now.1 - then.1).abs())
}

/// A gradient flow never raises its energy: with an extra (stiff, partly
/// explicit) force a step whose solve does, by more than the per-step shape
/// tolerance allows, is the explicit remainder going unstable and is
/// rejected. The solve's own shapes are judged (`e_raw`), not the
/// reparametrised and corrected ones: restoring area and perimeter moves
/// the energy by tension × length error, which under adhesion's high
/// tension exceeds the tolerance at any Δt (measured: ~10⁻³ of the energy
/// per step for τ 0.50/0.65, while the solve itself lowered it).
/// Without an extra force the area/perimeter controller alone decides.
fn rises(has_extra: bool, e_old: f64, e_raw: f64, e_scale: f64, step_tol: f64) -> bool {
    has_extra && e_raw - e_old > step_tol * e_scale.abs()
}

fn to_si(curves: &[Curve], length: f64) -> Vec<Curve> {
    curves.iter().map(|c| c.scaled(length)).collect()
}

/// The result of one cell's implicit solve.
#[derive(Debug, Clone)]
pub struct StepOutcome {
    /// X^{n+1}, on the parameter points of X^n.
    pub(crate) curve: Curve,
    /// σ^{n+1} (read by the coupled-step test against the dense system).
    #[cfg_attr(not(test), allow(dead_code))]
    pub(crate) sigma: Vec<f64>,
    /// The implicit membrane force −κ B^n X^{n+1} + T^n σ^{n+1} at the points
    /// of X^n, plus the implicit part −K (X^{n+1} − X^n) of an extra force.
    pub(crate) force: (Vec<f64>, Vec<f64>),
}

/// One cell's factored 3N × 3N system for one step (nondimensional, µ = 1).
pub struct CellSystem {
    n: usize,
    lu: nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>,
    s: DMatrix<f64>,
    bb: DMatrix<f64>,
    tm: DMatrix<f64>,
    kappa: f64,
    dt: f64,
    x: Vec<f64>,
    y: Vec<f64>,
    divx: DVector<f64>,
}

impl CellSystem {
    /// Assemble and factor the system of `curve` (frozen geometry) for step `dt`.
    pub fn assemble(curve: &Curve, kappa: f64, dt: f64) -> Self {
        let n = curve.len();
        let sp = Spectral::new(n);
        let g = curve.geometry_with(&sp);
        let s = single_layer_matrix(curve, &g, 1.0);
        let ds = ds_matrix(&sp, &g);
        let tm = tension_matrix(&ds, &g);
        let div = divergence_matrix(&ds, &g);
        let b = d4_matrix(&sp, curve.perimeter());
        let mut bb = DMatrix::zeros(2 * n, 2 * n);
        bb.view_mut((0, 0), (n, n)).copy_from(&b);
        bb.view_mut((n, n), (n, n)).copy_from(&b);
        // S·blockdiag(B, B) and S·T by FFTs along the rows (B and D_α are
        // circulant): O(N² log N) instead of two dense O(N³) products.
        let q = 2.0 * PI / curve.perimeter();
        let sb = right_multiply_circulant(&sp, &s, |k| Complex::new((q * k as f64).powi(4), 0.0));
        let mut sw = s.clone();
        for j in 0..n {
            let w = 1.0 / g.speed[j];
            sw.column_mut(j).scale_mut(w);
            sw.column_mut(j + n).scale_mut(w);
        }
        let nn = n as i64;
        let sd = right_multiply_circulant(&sp, &sw, |k| {
            if 2 * k.abs() == nn {
                Complex::new(0.0, 0.0)
            } else {
                Complex::new(0.0, k as f64)
            }
        });
        let mut st = DMatrix::zeros(2 * n, n);
        for j in 0..n {
            for i in 0..2 * n {
                st[(i, j)] = sd[(i, j)] * g.tx[j] + sd[(i, j + n)] * g.ty[j];
            }
        }
        let mut a = DMatrix::zeros(3 * n, 3 * n);
        {
            let mut tl = a.view_mut((0, 0), (2 * n, 2 * n));
            tl.copy_from(&(sb * (dt * kappa)));
            for i in 0..2 * n {
                tl[(i, i)] += 1.0;
            }
        }
        debug_assert!((&s * &tm - &st).amax() <= 1e-8 * st.amax().max(1.0));
        a.view_mut((0, 2 * n), (2 * n, n)).copy_from(&(st * (-dt)));
        a.view_mut((2 * n, 0), (n, 2 * n)).copy_from(&div);
        let reg = 1e-10 / n as f64;
        for i in 0..n {
            for j in 0..n {
                a[(2 * n + i, 2 * n + j)] = -reg;
            }
        }
        let xv = DVector::from_iterator(2 * n, curve.x.iter().chain(&curve.y).copied());
        let divx = &div * &xv;
        CellSystem {
            n,
            lu: a.lu(),
            s,
            bb,
            tm,
            kappa,
            dt,
            x: curve.x.clone(),
            y: curve.y.clone(),
            divx,
        }
    }

    /// Solve with the external velocity `uext` at the points.
    pub fn solve(
        &self,
        uext: &(Vec<f64>, Vec<f64>),
        step: usize,
        cell: usize,
    ) -> Result<StepOutcome> {
        self.solve_with_force(uext, None, step, cell)
    }

    /// Solve with the external velocity `uext` and an explicit extra force
    /// density on this cell (its own velocity S·f_extra joins the right-hand side).
    pub(crate) fn solve_with_force(
        &self,
        uext: &(Vec<f64>, Vec<f64>),
        extra: Option<&(Vec<f64>, Vec<f64>)>,
        step: usize,
        cell: usize,
    ) -> Result<StepOutcome> {
        let sol = self.solve_rhs(&self.rhs(uext, extra), step, cell)?;
        Ok(self.outcome(&sol))
    }

    /// The right-hand side [X^n + Δt (u_ext + S f); Div X^n].
    fn rhs(
        &self,
        uext: &(Vec<f64>, Vec<f64>),
        extra: Option<&(Vec<f64>, Vec<f64>)>,
    ) -> DVector<f64> {
        let n = self.n;
        let mut rhs = DVector::zeros(3 * n);
        for k in 0..n {
            rhs[k] = self.x[k] + self.dt * uext.0[k];
            rhs[n + k] = self.y[k] + self.dt * uext.1[k];
            rhs[2 * n + k] = self.divx[k];
        }
        if let Some(f) = extra {
            let (ux, uy) = super::stokes::apply(&self.s, &f.0, &f.1);
            for k in 0..n {
                rhs[k] += self.dt * ux[k];
                rhs[n + k] += self.dt * uy[k];
            }
        }
        rhs
    }

    /// [X^{n+1}; σ^{n+1}] for a right-hand side.
    fn solve_rhs(&self, rhs: &DVector<f64>, step: usize, cell: usize) -> Result<DVector<f64>> {
        let bad = |m: &str| Error::Simulation {
            step,
            cell: Some(cell),
            message: m.to_string(),
        };
        let sol = self
            .lu
            .solve(rhs)
            .ok_or_else(|| bad("singular implicit system"))?;
        if sol.iter().any(|v| !v.is_finite()) {
            return Err(bad("NaN in the implicit solve (blow-up)"));
        }
        Ok(sol)
    }

    /// [Δt u; 0]: the right-hand side of a velocity alone (linear in u).
    fn velocity_rhs(&self, u: &(Vec<f64>, Vec<f64>)) -> DVector<f64> {
        let n = self.n;
        let mut rhs = DVector::zeros(3 * n);
        for k in 0..n {
            rhs[k] = self.dt * u.0[k];
            rhs[n + k] = self.dt * u.1[k];
        }
        rhs
    }

    /// −κ B X + T σ of a solution [X; σ] (linear in it).
    fn force_of(&self, sol: &DVector<f64>) -> ForceDensity {
        let n = self.n;
        let f = (&self.bb * sol.rows(0, 2 * n)) * (-self.kappa) + &self.tm * sol.rows(2 * n, n);
        (
            f.rows(0, n).iter().copied().collect(),
            f.rows(n, n).iter().copied().collect(),
        )
    }

    /// The shape, tension and membrane force of a solution.
    fn outcome(&self, sol: &DVector<f64>) -> StepOutcome {
        let n = self.n;
        StepOutcome {
            curve: Curve::new(
                sol.rows(0, n).iter().copied().collect(),
                sol.rows(n, n).iter().copied().collect(),
            ),
            sigma: sol.rows(2 * n, n).iter().copied().collect(),
            force: self.force_of(sol),
        }
    }
}

/// M · blockdiag(C, C) for a matrix M with 2N columns and the circulant C
/// of Fourier `symbol`: each row's two N-blocks are filtered by FFT
/// (row · C = the circulant of the reversed symbol applied to the row; C is
/// applied from the right, so the symbol is evaluated at −k).
fn right_multiply_circulant(
    sp: &Spectral,
    m: &DMatrix<f64>,
    symbol: impl Fn(i64) -> Complex<f64>,
) -> DMatrix<f64> {
    let n = sp.len();
    let rows = m.nrows();
    let mut out = DMatrix::zeros(rows, 2 * n);
    let sym: Vec<Complex<f64>> = (0..n).map(|j| symbol(-sp.wavenumber(j))).collect();
    let mut row = vec![0.0; n];
    for i in 0..rows {
        for blk in 0..2 {
            for j in 0..n {
                row[j] = m[(i, blk * n + j)];
            }
            let mut c = sp.forward(&row);
            for (z, s) in c.iter_mut().zip(&sym) {
                *z *= s;
            }
            let r = sp.inverse_real(c);
            for j in 0..n {
                out[(i, blk * n + j)] = r[j];
            }
        }
    }
    out
}

mod coupled;
mod coupling;
mod gmres;
use coupled::{coupled_step, Source};
mod reparametrise;
pub(crate) use reparametrise::{onto_targets, reparametrise_and_correct};
#[cfg(test)]
mod tests;
