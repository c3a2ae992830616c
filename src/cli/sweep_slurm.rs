//! `rouleau sweep … --slurm DIR`: the sweep the arguments describe as a
//! sharded job (shard i = `sweep … --shard i/K`, merge = `sweep --merge`),
//! handed to the library's Slurm layer (`rouleau::cluster`).

use super::slurm_args::{absolute, shards_and_merge, text, JobContext};
use super::sweep::{ContinuationArg, SweepArgs};
use super::values::parse_list;
use anyhow::bail;
use clap::ValueEnum;
use rouleau::cluster::{Layout, ShardedJob};
use rouleau::model::check_tau;
use std::path::Path;

/// Largest default shard count (Slurm's default MaxArraySize is 1001).
const MAX_DEFAULT_SHARDS: usize = 1000;

/// Write the scripts and manifest into `dir`; submit with `--submit`.
pub(super) fn run(args: &SweepArgs, dir: &Path) -> anyhow::Result<()> {
    let eps = parse_list(&args.eps_uj_m2).map_err(|e| anyhow::anyhow!("--eps-uj-m2: {e}"))?;
    let k = args
        .cluster
        .shards
        .unwrap_or(eps.len().min(MAX_DEFAULT_SHARDS));
    if k == 0 || k > eps.len() {
        bail!(
            "--shards {k}: need 1 to {} (one ε_ad value or more per shard)",
            eps.len()
        );
    }
    if k > 1 && !matches!(args.continuation, ContinuationArg::None) {
        bail!(
            "--continuation {} follows ε_ad from point to point, so shards of it would not \
             match the single-machine sweep; use --continuation none, or --shards 1",
            value_name(args.continuation)
        );
    }
    // What every task would reject, rejected once here.
    for &t in &args.tau {
        check_tau("tau", t)?;
    }
    if let Some(e) = eps.iter().find(|e| **e < 0.0) {
        bail!("--eps-uj-m2: {e} is negative");
    }
    let JobContext {
        workdir,
        program,
        model_file,
        model,
    } = JobContext::new(args.model.as_deref())?;
    let layout = Layout::create(dir)?;
    let merge_output = absolute(&workdir, &args.out);

    let join = |v: &[f64]| v.iter().map(f64::to_string).collect::<Vec<_>>().join(",");
    let mut arguments: Vec<String> = vec![
        "sweep".into(),
        "--tau".into(),
        join(&args.tau),
        "--kappa-scale".into(),
        join(&args.kappa_scale),
        "--eps-uj-m2".into(),
        args.eps_uj_m2.clone(),
        "--cells".into(),
        args.cells.to_string(),
        "--n".into(),
        args.n.to_string(),
        "--continuation".into(),
        value_name(args.continuation),
        "--seed".into(),
        args.seed.to_string(),
    ];
    if let Some(m) = &model_file {
        arguments.extend(["--model".into(), text(m)?]);
    }
    let (shards, mut merge_args) =
        shards_and_merge(&layout, &arguments, k, "sweep", &merge_output)?;
    if let Some(p) = &args.plot {
        merge_args.extend(["--plot".into(), text(&absolute(&workdir, p))?]);
    }
    let job = ShardedJob {
        name: "rouleau-sweep".into(),
        program,
        workdir,
        arguments,
        inputs: serde_json::json!({ "model_file": model_file, "model": model }),
        shards,
        merge_args,
        merge_output,
    };
    super::slurm_args::plan_and_submit(&args.cluster, layout, &job)
}

fn value_name(c: ContinuationArg) -> String {
    c.to_possible_value()
        .map_or_else(|| format!("{c:?}"), |v| v.get_name().to_string())
}
