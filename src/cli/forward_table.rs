//! `rouleau forward-table`: the forward model over asymmetric doublets
//! (`rouleau::inverse::forward`): every cell pair τ1 ≤ τ2 of a τ grid, a
//! two-branch continuation over ε_ad each, into one sweep-format CSV;
//! `--shard i/k` (every k-th pair), `--merge`, and `--slurm DIR` for a job
//! array (docs/cluster.md). Prints the surrogate's residual when it writes
//! a whole table.

use super::slurm_args::{absolute, plan_and_submit, shards_and_merge, text, JobContext, SlurmArgs};
use super::values::parse_list;
use anyhow::{bail, Context};
use clap::Args;
use rouleau::cluster::{Layout, ShardedJob};
use rouleau::inverse::forward::{build_pairs, ForwardGrid, ForwardModel};
use rouleau::inverse::AmplitudeMeasure;
use rouleau::model::{check_tau, RbcModel};
use rouleau::sim::sweep::{merge, write_csv, SweepRow};
use std::path::{Path, PathBuf};

/// Largest default shard count (Slurm's default MaxArraySize is 1001).
const MAX_DEFAULT_SHARDS: usize = 1000;

/// Arguments of `rouleau forward-table`.
#[derive(Args, Debug)]
pub struct ForwardTableArgs {
    /// τ nodes of either cell: `T1,T2,...` or `start:stop:step`.
    #[arg(long, default_value = "0.5:0.725:0.025")]
    pub tau: String,
    /// ε_ad nodes (µJ/m²): `E1,E2,...` or `start:stop:step`.
    #[arg(long, default_value = "0:10:0.125")]
    pub eps_uj_m2: String,
    /// Points per cell.
    #[arg(long, default_value_t = 128)]
    pub n: usize,
    /// Model file (default: the paper's cell).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Run only shard i of k (0-based `i/k`): every k-th pair from the i-th.
    #[arg(long)]
    pub shard: Option<String>,
    /// Merge these shard CSVs into --out instead of simulating.
    #[arg(long, num_args = 1..)]
    pub merge: Vec<PathBuf>,
    /// Output CSV.
    #[arg(long, default_value = "forward_doublets.csv")]
    pub out: PathBuf,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Write a Slurm job array of this table into DIR instead of running it
    /// (one task per shard of pairs, and the merge). See docs/cluster.md.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["shard", "merge"], help_heading = "Slurm")]
    pub slurm: Option<PathBuf>,
    /// Scheduler options of `--slurm`.
    #[command(flatten)]
    pub cluster: SlurmArgs,
}

/// Run `rouleau forward-table`.
pub fn run(args: ForwardTableArgs) -> anyhow::Result<()> {
    let grid = ForwardGrid {
        tau: parse_list(&args.tau).map_err(|e| anyhow::anyhow!("--tau: {e}"))?,
        eps_uj_m2: parse_list(&args.eps_uj_m2).map_err(|e| anyhow::anyhow!("--eps-uj-m2: {e}"))?,
        n: args.n,
    };
    for &t in &grid.tau {
        check_tau("--tau", t)?;
    }
    if let Some(e) = grid.eps_uj_m2.iter().find(|e| **e < 0.0) {
        bail!("--eps-uj-m2: {e} is negative");
    }
    if let Some(dir) = &args.slurm {
        return slurm(&args, &grid, dir);
    }
    if !args.merge.is_empty() {
        let rows = merge(&args.merge)?;
        write_csv(&args.out, &rows)?;
        eprintln!("merged {} rows into {}", rows.len(), args.out.display());
        return report_surrogate(&rows, &args.out);
    }
    let model = RbcModel::load_or_default(args.model.as_deref())?;
    let pairs = match &args.shard {
        Some(s) => {
            let (i, k) = s
                .split_once('/')
                .and_then(|(a, b)| Some((a.parse().ok()?, b.parse().ok()?)))
                .with_context(|| format!("--shard {s}: expected i/k"))?;
            grid.shard_pairs(i, k)?
        }
        None => grid.pairs(),
    };
    let total = pairs.len() * grid.eps_uj_m2.len() * 2;
    let bar = super::progress::bar(total as u64, "forward table", args.quiet);
    let rows = build_pairs(&model, &grid, &pairs, &|| bar.inc(1)).context("forward table")?;
    bar.finish_and_clear();
    write_csv(&args.out, &rows)?;
    let bad = rows.iter().filter(|r| !r.converged).count();
    eprintln!(
        "{} pairs, {} rows to {} ({} not converged)",
        pairs.len(),
        rows.len(),
        args.out.display(),
        bad
    );
    if args.shard.is_none() {
        report_surrogate(&rows, &args.out)?;
    }
    Ok(())
}

/// Print the surrogate's residual against the simulator.
fn report_surrogate(rows: &[SweepRow], out: &Path) -> anyhow::Result<()> {
    for m in [
        AmplitudeMeasure::AmplitudeFixed,
        AmplitudeMeasure::Amplitude,
    ] {
        let f = ForwardModel::from_rows(rows, m, out)?;
        let (p50, p90, max) = f.interp_err_quantiles();
        eprintln!(
            "surrogate ({m:?}): residual rms {:.4} um, max {:.4} um; tau interpolation rms {:.4} um; model error {:.4} um; local interpolation error p50 {p50:.4} p90 {p90:.4} max {max:.4} um",
            f.fit_rms_um,
            f.fit_max_um,
            f.tau_interp_rms_um,
            f.model_error_um()
        );
    }
    Ok(())
}

fn slurm(args: &ForwardTableArgs, grid: &ForwardGrid, dir: &Path) -> anyhow::Result<()> {
    let n_pairs = grid.pairs().len();
    let k = args
        .cluster
        .shards
        .unwrap_or(n_pairs.min(MAX_DEFAULT_SHARDS));
    if k == 0 || k > n_pairs {
        bail!("--shards {k}: need 1 to {n_pairs} (one cell pair or more per shard)");
    }
    let JobContext {
        workdir,
        program,
        model_file,
        model,
    } = JobContext::new(args.model.as_deref())?;
    let layout = Layout::create(dir)?;
    let merge_output = absolute(&workdir, &args.out);
    let mut arguments: Vec<String> = vec![
        "forward-table".into(),
        "--tau".into(),
        args.tau.clone(),
        "--eps-uj-m2".into(),
        args.eps_uj_m2.clone(),
        "--n".into(),
        args.n.to_string(),
    ];
    if let Some(m) = &model_file {
        arguments.extend(["--model".into(), text(m)?]);
    }
    let (shards, merge_args) =
        shards_and_merge(&layout, &arguments, k, "forward-table", &merge_output)?;
    let job = ShardedJob {
        name: "rouleau-forward-table".into(),
        program,
        workdir,
        arguments,
        inputs: serde_json::json!({ "model_file": model_file, "model": model }),
        shards,
        merge_args,
        merge_output,
    };
    plan_and_submit(&args.cluster, layout, &job)
}
