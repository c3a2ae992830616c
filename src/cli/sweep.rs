//! `rouleau sweep`: aggregate equilibria over a range of ε_ad (paper Fig. 4b),
//! independent points in parallel or continuations up/down in ε_ad, to a
//! CSV (one row per ε_ad per interface per branch) and an amplitude plot;
//! `--shard i/k` for job arrays, `--merge` to join shards, `--slurm DIR` to
//! write (and `--submit`) a Slurm job array of shards plus their merge.

use super::values::parse_list;
use anyhow::{bail, Context};
use clap::{Args, ValueEnum};
use rouleau::model::RbcModel;
use rouleau::report::sweep_plot::plot_amplitudes;
use rouleau::sim::aggregate::{AggregateParams, Start};
use rouleau::sim::hysteresis::Lower;
use rouleau::sim::sweep::{merge, run_sweep, shard, write_csv, Continuation};
use std::path::PathBuf;

/// Continuation mode.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum ContinuationArg {
    /// Every point from the paper's start, in parallel.
    None,
    /// Upwards in ε_ad, warm-started.
    Up,
    /// Downwards from a buckled start.
    Down,
    /// Both branches.
    Both,
}

/// Arguments of `rouleau sweep`.
#[derive(Args, Debug)]
pub struct SweepArgs {
    /// Reduced areas of the cells (one or one per cell).
    #[arg(long, value_delimiter = ',', default_value = "0.65,0.65")]
    pub tau: Vec<f64>,
    /// κ_B scale per cell (one or one per cell).
    #[arg(long, value_delimiter = ',', default_value = "1")]
    pub kappa_scale: Vec<f64>,
    /// ε_ad values (µJ/m²): list and/or start:stop:step.
    #[arg(long, default_value = "0:8.23:0.25")]
    pub eps_uj_m2: String,
    /// Number of cells.
    #[arg(long, default_value_t = 2)]
    pub cells: usize,
    /// Points per cell.
    #[arg(long, default_value_t = 128)]
    pub n: usize,
    /// Continuation mode.
    #[arg(long, value_enum, default_value_t = ContinuationArg::None)]
    pub continuation: ContinuationArg,
    /// Run only shard i of k (`i/k`, 0-based) of the ε_ad list.
    #[arg(long)]
    pub shard: Option<String>,
    /// Seed of the initial perturbation.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Model parameter file.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Output CSV.
    #[arg(long, default_value = "sweep.csv")]
    pub out: PathBuf,
    /// Write amplitude.png/.svg (amplitude vs ε_ad) here.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Merge these shard CSVs into --out instead of simulating.
    #[arg(long, num_args = 1..)]
    pub merge: Vec<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Write a Slurm job array of this sweep into DIR instead of running it:
    /// DIR/array.sbatch (one task per shard), DIR/merge.sbatch (after the
    /// array, merges into --out), DIR/manifest.json. A rerun of the same
    /// command resubmits only missing or failed shards. See docs/cluster.md.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["shard", "merge"], help_heading = "Slurm")]
    pub slurm: Option<PathBuf>,
    /// Scheduler options of `--slurm`.
    #[command(flatten)]
    pub cluster: super::slurm_args::SlurmArgs,
}

/// Run `rouleau sweep`.
pub fn run(args: SweepArgs) -> anyhow::Result<()> {
    if let Some(dir) = &args.slurm {
        return super::sweep_slurm::run(&args, dir);
    }
    if !args.merge.is_empty() {
        let rows = merge(&args.merge)?;
        write_csv(&args.out, &rows)?;
        eprintln!("merged {} rows into {}", rows.len(), args.out.display());
        if let Some(dir) = &args.plot {
            std::fs::create_dir_all(dir)?;
            plot_amplitudes(&rows, &dir.join("amplitude"), "merged sweeps")?;
        }
        return Ok(());
    }
    let model = RbcModel::load_or_default(args.model.as_deref())?;
    let mut eps = parse_list(&args.eps_uj_m2).map_err(|e| anyhow::anyhow!("--eps-uj-m2: {e}"))?;
    if let Some(s) = &args.shard {
        let (i, k) = s
            .split_once('/')
            .and_then(|(a, b)| Some((a.parse().ok()?, b.parse().ok()?)))
            .with_context(|| format!("--shard {s}: expected i/k"))?;
        eps = shard(&eps, i, k)?;
    }
    if eps.is_empty() {
        bail!("no ε_ad values to run");
    }
    let base = AggregateParams {
        cells: args.cells,
        tau: args.tau.clone(),
        kappa_scale: args.kappa_scale.clone(),
        n: args.n,
        seed: args.seed,
        start: Start::Paper,
        ..Default::default()
    };
    let mode = match args.continuation {
        ContinuationArg::None => Continuation::Independent,
        ContinuationArg::Up => Continuation::Up,
        ContinuationArg::Down => Continuation::Down,
        ContinuationArg::Both => Continuation::Both,
    };
    let total = eps.len()
        * if matches!(mode, Continuation::Both) {
            2
        } else {
            1
        };
    let bar = super::progress::bar(total as u64, "sweep", args.quiet);
    let tick = || bar.inc(1);
    let rows = run_sweep(&model, &base, &eps, mode, &tick).context("sweep")?;
    bar.finish_and_clear();
    write_csv(&args.out, &rows)?;
    if let Some(dir) = &args.plot {
        std::fs::create_dir_all(dir)?;
        let title = format!("tau {:?}, N = {}", args.tau, args.n);
        plot_amplitudes(&rows, &dir.join("amplitude"), &title)?;
    }
    if matches!(mode, Continuation::Both) {
        report_hysteresis(&rows, &args.out)?;
    }
    let bad = rows.iter().filter(|r| !r.converged).count();
    eprintln!(
        "{} rows to {} ({} not converged)",
        rows.len(),
        args.out.display(),
        bad
    );
    Ok(())
}

/// Print the up/down verdict and write it beside the CSV as JSON.
fn report_hysteresis(
    rows: &[rouleau::sim::sweep::SweepRow],
    out: &std::path::Path,
) -> anyhow::Result<()> {
    let h = rouleau::sim::hysteresis::analyse(rows);
    let fmt = |v: Option<f64>| v.map_or("none".to_string(), |e| format!("{e} uJ/m2"));
    let differ = h.pairs.iter().filter(|p| p.lower != Lower::Equal).count();
    eprintln!(
        "hysteresis: threshold up {}, down {} (grid {} uJ/m2): {} bifurcation; branches differ in energy (> 1e-6 relative) at {} of {} points, by at most {:.1e}",
        fmt(h.threshold_up_uj_m2),
        fmt(h.threshold_down_uj_m2),
        h.resolution_uj_m2,
        h.bifurcation,
        differ,
        h.pairs.len(),
        h.max_relative_energy_difference
    );
    let path = out.with_extension("hysteresis.json");
    rouleau::io::atomic::write_atomic(&path, serde_json::to_string_pretty(&h)?.as_bytes())
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}
