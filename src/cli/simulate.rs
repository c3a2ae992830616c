//! `rouleau simulate`: relax free cells to equilibrium (fast path or Stokes
//! dynamics) and write the shapes (CSV), a JSON summary and pictures.

use anyhow::{bail, Context};
use clap::{Args, ValueEnum};
use rouleau::io::contours::{read_contours, write_contours, CellContour};
use rouleau::model::RbcModel;
use rouleau::report::sim_plots::{write_plots, SimulationPlot};
use rouleau::sim::aggregate::stokes::relax_aggregate_stokes;
use rouleau::sim::aggregate::{relax_aggregate, AggregateParams, Start};
use rouleau::sim::simulate::{contours, simulate, Dynamics, InitialShape, SimulationParams};
use rouleau::sim::stepper::{Progress, StokesOptions};
use rouleau::sim::stop::StopReason;
use serde::Serialize;
use std::path::PathBuf;

/// How the equilibrium is reached.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum DynamicsArg {
    /// Direct constrained minimisation of the bending energy (fast).
    Fast,
    /// Boundary-integral Stokes relaxation (the paper's method).
    Stokes,
}

/// Initial shape family.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum ShapeArg {
    /// Ellipse of the requested reduced area.
    Ellipse,
    /// Discocyte-like (biconcave) outline; reaches only τ ≈ 0.35–0.8.
    Discocyte,
}

/// Arguments of `rouleau simulate`.
#[derive(Args, Debug)]
pub struct SimulateArgs {
    /// Number of cells, placed side by side (flat faces facing) at the model's initial gap.
    #[arg(long, default_value_t = 1)]
    pub cells: usize,
    /// Reduced area τ = 4πS/L²: one value for all cells or one per cell (comma-separated).
    /// Default: the model's.
    #[arg(long, value_delimiter = ',')]
    pub tau: Vec<f64>,
    /// Points per cell (even, FFT-friendly: 64, 128, 256, ...).
    #[arg(long, default_value_t = 128)]
    pub n: usize,
    /// Model parameter file (TOML, like models/rbc.toml); default: built-in.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// fast: direct minimisation; stokes: boundary-integral relaxation.
    #[arg(long, value_enum, default_value_t = DynamicsArg::Fast)]
    pub dynamics: DynamicsArg,
    /// Initial shape family (ignored with --contours).
    #[arg(long, value_enum, default_value_t = ShapeArg::Ellipse)]
    pub shape: ShapeArg,
    /// Start from the outlines in this contour CSV (cell,x_um,y_um); their own τ is kept.
    #[arg(long)]
    pub contours: Option<PathBuf>,
    /// Write the final contours (CSV, counter-clockwise, µm) here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the JSON summary on stdout.
    #[arg(long)]
    pub json: bool,
    /// Write simulation.svg and simulation.png (shapes, energy vs time) into this folder.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Stokes: keep the shapes every K steps, written next to --out as <stem>.stepK.csv.
    #[arg(long)]
    pub snapshot_every: Option<usize>,
    /// Stokes: step limit.
    #[arg(long, default_value_t = 4000)]
    pub max_steps: usize,
    /// Stokes: target relative area/perimeter error per step (the step-size controller's tolerance).
    #[arg(long, default_value_t = 1e-5)]
    pub step_tol: f64,
    /// Stokes: equilibrium when max |u| falls below this (units κ_B/(µ R0²)
    /// of the first cell) with the energy decay rate below 1e-7 (µR0³/κ_B).
    #[arg(long, default_value_t = 1e-5)]
    pub velocity_tol: f64,
    /// Stokes, aggregates: also an equilibrium when the energy changed by
    /// less than 1e-5 of the bending energy over the last 50 steps, if they
    /// span at least this time (units µR0³/κ_B of the first cell, ~0.07 s
    /// for an RBC). A flat contact about to buckle can sit still for tens
    /// of seconds before its unstable mode shows: raise this (with
    /// --max-steps) to wait for it, or compare with --start buckled.
    #[arg(long, default_value_t = StokesOptions::default().stationary_time)]
    pub stationary_time: f64,
    /// Adhesion energy ε_ad (µJ/m²): relax an adhering aggregate (fast path,
    /// or Stokes dynamics with --dynamics stokes).
    #[arg(long)]
    pub eps_uj_m2: Option<f64>,
    /// κ_B / model κ_B, one value or one per cell (with --eps-uj-m2).
    #[arg(long, value_delimiter = ',', default_value = "1")]
    pub kappa_scale: Vec<f64>,
    /// Initial state of an aggregate (with --eps-uj-m2).
    #[arg(long, value_enum, default_value_t = StartArg::Paper)]
    pub start: StartArg,
    /// Seed of the aggregate's initial perturbation.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// From the paper's start, solve at N directly instead of at N/2 first
    /// (the two-level start; same equilibrium up to the polygons' discrete
    /// detail, 2× slower).
    #[arg(long)]
    pub single_level: bool,
    /// Lift the caps on --n and --cells (see docs/reliability.md).
    #[arg(long)]
    pub force: bool,
}

/// Initial state of an adhering aggregate.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum StartArg {
    /// Flat contact, no perturbation.
    Flat,
    /// S-shaped initial deformation.
    Buckled,
    /// Side by side at the initial gap with a small seeded perturbation.
    Paper,
}

/// The adhering-aggregate branch of `rouleau simulate`.
fn run_aggregate(args: &SimulateArgs, model: &RbcModel, eps: f64) -> anyhow::Result<()> {
    let start_contours = match &args.contours {
        Some(p) => Some(read_contours(p)?),
        None => None,
    };
    // A contour start keeps the contours' own τ unless --tau says otherwise:
    // the model's τ would ask the first step to change every cell's shape.
    let tau = match (&start_contours, args.tau.is_empty()) {
        (_, false) => args.tau.clone(),
        (Some(cs), true) => contour_taus(cs),
        (None, true) => vec![model.cell.tau],
    };
    let params = AggregateParams {
        cells: args.cells,
        tau,
        kappa_scale: args.kappa_scale.clone(),
        n: args.n,
        eps_ad_uj_m2: eps,
        start: match args.start {
            StartArg::Flat => Start::Flat,
            StartArg::Buckled => Start::Buckled,
            StartArg::Paper => Start::Paper,
        },
        seed: args.seed,
        two_level: !args.single_level,
        contours: start_contours,
        limits: work_limits(args.force),
        ..Default::default()
    };
    if args.snapshot_every.is_some()
        && (args.out.is_none() || matches!(args.dynamics, DynamicsArg::Fast))
    {
        bail!("--snapshot-every needs --out and --dynamics stokes (snapshots are written next to --out)");
    }
    let (r, history, stokes) = match args.dynamics {
        DynamicsArg::Fast => (
            relax_aggregate(model, &params).context("simulate")?,
            Vec::new(),
            None,
        ),
        DynamicsArg::Stokes => {
            let opts = stokes_options(args)?;
            let bar = indicatif::ProgressBar::new_spinner();
            let progress = |p: &Progress| report_progress(&bar, p);
            let s = relax_aggregate_stokes(model, &params, &opts, Some(&progress))
                .context("simulate")?;
            bar.finish_and_clear();
            let info = StokesInfo {
                steps: s.run.steps,
                rejected_steps: s.run.rejected_steps,
                time_s: s.run.time_s,
                velocity_m_s: s.run.velocity_norm,
                coupling_iterations: s.run.coupling_iterations,
                max_step_correction: s.run.max_step_correction,
            };
            if let Some(path) = &args.out {
                write_snapshots(path, &s.run.snapshots)?;
            }
            (s.result, s.run.energy_history, Some(info))
        }
    };
    if let Some(path) = &args.out {
        write_contours(path, &contours(&r.curves))?;
    }
    if let Some(dir) = &args.plot {
        let title = format!(
            "{} cells, eps_ad = {} uJ/m2, N = {}, E = {:.4e} J/m",
            r.cells.len(),
            eps,
            r.n,
            r.energy_j_m
        );
        write_plots(
            dir,
            "simulation",
            &SimulationPlot {
                curves: &r.curves,
                energy_history: &history,
                title,
            },
        )?;
    }
    if args.json {
        let out = AggregateJson {
            result: &r,
            dynamics: if stokes.is_some() { "stokes" } else { "fast" },
            stokes: stokes.as_ref(),
        };
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        for (i, c) in r.cells.iter().enumerate() {
            println!(
                "cell {i}: tau {:.4}  L {:.4} um  S {:.4} um2  E_B {:.5e} J/m",
                c.tau, c.perimeter_um, c.area_um2, c.bending_energy_j_m
            );
        }
        for f in &r.interfaces {
            let z = &f.zone;
            println!(
                "interface {} cells {:?}: {} (flat {}), A = {:.4} um (fixed {:.4}, range {:.4}-{:.4}), sagitta {:.4} um, lambda {:.3} um, contact {:.3} um, gap {:.4} um",
                f.index, f.cells, z.shape, z.flat, z.amplitude_um, z.amplitude_fixed_um,
                z.amplitude_min_um, z.amplitude_max_um, z.sagitta_um, z.wavelength_um,
                z.contact_length_um, f.gap_um
            );
        }
        println!(
            "E = {:.6e} J/m (bending {:.6e}, adhesion {:.6e}); drift area {:.1e} perimeter {:.1e}; {} iterations; {}",
            r.energy_j_m, r.bending_energy_j_m, r.adhesion_energy_j_m, r.area_drift,
            r.perimeter_drift, r.iterations, r.stop_reason
        );
        if let Some(s) = &stokes {
            println!(
                "Stokes: {} steps ({} rejected), t = {:.4e} s, max|u| = {:.2e} m/s, {} coupled-solve iterations",
                s.steps, s.rejected_steps, s.time_s, s.velocity_m_s, s.coupling_iterations
            );
        }
    }
    if !r.converged {
        bail!("{}", not_converged(&r.stop_reason));
    }
    Ok(())
}

/// The JSON summary of an aggregate: the result, and on the Stokes path its dynamics.
#[derive(Serialize)]
struct AggregateJson<'a> {
    #[serde(flatten)]
    result: &'a rouleau::sim::aggregate::AggregateResult,
    dynamics: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    stokes: Option<&'a StokesInfo>,
}

/// What a Stokes run of an aggregate adds to its summary.
#[derive(Serialize)]
struct StokesInfo {
    steps: usize,
    rejected_steps: usize,
    time_s: f64,
    velocity_m_s: f64,
    max_step_correction: f64,
    /// GMRES iterations of the cells' coupled solves, summed over the steps.
    coupling_iterations: usize,
}

/// Snapshots (step, time, shapes) next to `path`, as <stem>.step<K>.csv.
fn write_snapshots(path: &std::path::Path, snapshots: &[Snapshot]) -> anyhow::Result<()> {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    for (step, _, curves) in snapshots {
        let snap = path.with_file_name(format!("{stem}.step{step}.csv"));
        write_contours(&snap, &contours(curves))?;
    }
    Ok(())
}

type Snapshot = (usize, f64, Vec<rouleau::sim::geometry::Curve>);

/// The error line of a run that did not converge (reasons that already say so are kept as they are).
fn not_converged(reason: &StopReason) -> String {
    let reason = reason.to_string();
    if reason.starts_with("not converged") {
        reason
    } else {
        format!("not converged: {reason}")
    }
}

/// Each contour's reduced area 4πS/L² as the polygon it is (shoelace area,
/// chord lengths): what the fast path, itself a polygon model, conserves.
/// (`read_contours` has already refused outlines of fewer than 3 points or
/// no area.)
fn contour_taus(contours: &[CellContour]) -> Vec<f64> {
    contours.iter().map(CellContour::reduced_area).collect()
}

fn work_limits(force: bool) -> rouleau::limits::WorkLimits {
    if force {
        rouleau::limits::WorkLimits::unbounded()
    } else {
        Default::default()
    }
}

fn stokes_options(args: &SimulateArgs) -> anyhow::Result<StokesOptions> {
    if !(args.step_tol.is_finite() && args.step_tol > 0.0 && args.step_tol < 1e-2) {
        bail!("--step-tol {} must lie in (0, 1e-2)", args.step_tol);
    }
    if !(args.velocity_tol.is_finite() && args.velocity_tol > 0.0) {
        bail!("--velocity-tol {} must be > 0", args.velocity_tol);
    }
    if !(args.stationary_time.is_finite() && args.stationary_time >= 0.0) {
        bail!("--stationary-time {} must be >= 0", args.stationary_time);
    }
    Ok(StokesOptions {
        max_steps: args.max_steps,
        step_tol: args.step_tol,
        velocity_tol: args.velocity_tol,
        stationary_time: args.stationary_time,
        snapshot_every: args.snapshot_every.unwrap_or(0),
        ..StokesOptions::default()
    })
}

fn report_progress(bar: &indicatif::ProgressBar, p: &Progress) {
    if p.step.is_multiple_of(10) {
        bar.set_message(format!(
            "step {} t = {:.3e} s, dt = {:.1e} s, E = {:.5e} J/m, max|u| = {:.2e} m/s",
            p.step, p.time_s, p.dt_s, p.energy_j_m, p.velocity_m_s
        ));
        bar.tick();
    }
}

/// Run `rouleau simulate`.
pub fn run(args: SimulateArgs) -> anyhow::Result<()> {
    let model = RbcModel::load_or_default(args.model.as_deref())?;
    if let Some(eps) = args.eps_uj_m2 {
        return run_aggregate(&args, &model, eps);
    }
    let initial = match &args.contours {
        Some(p) => InitialShape::Contours(read_contours(p)?),
        None => match args.shape {
            ShapeArg::Ellipse => InitialShape::Ellipse,
            ShapeArg::Discocyte => InitialShape::Discocyte,
        },
    };
    if args.snapshot_every.is_some() && args.out.is_none() {
        bail!("--snapshot-every needs --out (snapshots are written next to it)");
    }
    let mut params = SimulationParams {
        cells: args.cells,
        tau: if args.tau.is_empty() {
            vec![model.cell.tau]
        } else {
            args.tau.clone()
        },
        n: args.n,
        dynamics: match args.dynamics {
            DynamicsArg::Fast => Dynamics::Fast,
            DynamicsArg::Stokes => Dynamics::Stokes,
        },
        initial,
        limits: work_limits(args.force),
        ..Default::default()
    };
    params.stokes = stokes_options(&args)?;
    let bar = indicatif::ProgressBar::new_spinner();
    let show = matches!(params.dynamics, Dynamics::Stokes);
    let progress = |p: &Progress| {
        if show {
            report_progress(&bar, p);
        }
    };
    let out = simulate(&model, &params, Some(&progress)).context("simulate")?;
    bar.finish_and_clear();
    if let Some(path) = &args.out {
        write_contours(path, &contours(&out.curves))?;
        write_snapshots(path, &out.snapshots)?;
    }
    if let Some(dir) = &args.plot {
        let s = &out.summary;
        let title = format!(
            "{} cell(s), {:?}, N = {}, e = {}",
            s.cells.len(),
            s.dynamics,
            s.n,
            s.cells
                .iter()
                .map(|c| format!("{:.4}", c.reduced_bending_energy))
                .collect::<Vec<_>>()
                .join(", ")
        );
        write_plots(
            dir,
            "simulation",
            &SimulationPlot {
                curves: &out.curves,
                energy_history: &out.energy_history,
                title,
            },
        )?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&out.summary)?);
    } else {
        let s = &out.summary;
        for (i, c) in s.cells.iter().enumerate() {
            println!(
                "cell {i}: tau {:.4}  L {:.4} um  S {:.4} um2  E_B {:.5e} J/m  e = E_B L/kappa {:.6}",
                c.tau, c.perimeter_um, c.area_um2, c.bending_energy_j_m, c.reduced_bending_energy
            );
        }
        println!(
            "{:?}: {} steps, t = {:.4e} s, drift area {:.1e} perimeter {:.1e}, {:.3} s wall; {}",
            s.dynamics, s.steps, s.time_s, s.area_drift, s.perimeter_drift, s.wall_s, s.stop_reason
        );
    }
    if !out.summary.converged {
        bail!("{}", not_converged(&out.summary.stop_reason));
    }
    Ok(())
}
