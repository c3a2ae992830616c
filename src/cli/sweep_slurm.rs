//! `rouleau sweep … --slurm DIR`: the sweep the arguments describe as a
//! sharded job (shard i = `sweep … --shard i/K`, merge = `sweep --merge`),
//! handed to the library's Slurm layer (`rouleau::cluster`).

use super::sweep::{ContinuationArg, SweepArgs};
use super::values::parse_list;
use anyhow::{bail, Context};
use clap::ValueEnum;
use rouleau::cluster::{index_list, prepare, Layout, Shard, ShardedJob, SlurmOptions};
use rouleau::model::{check_tau, RbcModel};
use std::path::{Path, PathBuf};

/// Largest default shard count (Slurm's default MaxArraySize is 1001).
const MAX_DEFAULT_SHARDS: usize = 1000;

/// Write the scripts and manifest into `dir`; submit with `--submit`.
pub(super) fn run(args: &SweepArgs, dir: &Path) -> anyhow::Result<()> {
    let eps = parse_list(&args.eps_uj_m2).map_err(|e| anyhow::anyhow!("--eps-uj-m2: {e}"))?;
    let k = args.shards.unwrap_or(eps.len().min(MAX_DEFAULT_SHARDS));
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
    let workdir = std::env::current_dir()
        .and_then(|d| d.canonicalize())
        .context("the working directory")?;
    let program = std::env::current_exe()
        .and_then(|p| p.canonicalize())
        .context("the path of this rouleau binary")?;
    let model_file = match &args.model {
        Some(p) => Some(
            p.canonicalize()
                .with_context(|| format!("--model {}", p.display()))?,
        ),
        None => None,
    };
    let model = RbcModel::load_or_default(model_file.as_deref())?;
    model.validate()?;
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
    let shards = (0..k)
        .map(|i| {
            let output = layout.shard_output(i, "csv");
            let mut a = arguments.clone();
            a.extend([
                "--shard".into(),
                format!("{i}/{k}"),
                "--out".into(),
                text(&output)?,
                "--quiet".into(),
            ]);
            Ok(Shard { args: a, output })
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let mut merge_args = vec!["sweep".to_string(), "--merge".to_string()];
    for s in &shards {
        merge_args.push(text(&s.output)?);
    }
    merge_args.extend(["--out".into(), text(&merge_output)?, "--quiet".into()]);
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
    let opts = SlurmOptions {
        partition: args.partition.clone(),
        time: args.time.clone(),
        cpus_per_task: args.cpus_per_task,
        sbatch_args: args.sbatch_arg.clone(),
    };
    let mut plan = prepare(layout, &job, &opts, args.force)?;
    eprint!("{}", plan.describe());
    let l = &plan.layout;
    eprintln!(
        "wrote {}, {}, {}",
        l.array_script.display(),
        l.merge_script.display(),
        l.manifest.display()
    );
    if !args.submit {
        println!(
            "to submit, rerun this command with --submit, or run:\n  {}",
            plan.submit_commands()
        );
        return Ok(());
    }
    let sub = plan.submit()?;
    let logs = plan.layout.logs.display().to_string();
    if let Some(id) = sub.array_job {
        println!(
            "submitted array job {id}: shards {} (logs {logs}/shard-<i>.{id}.out)",
            index_list(&sub.shards)
        );
    }
    if let Some(id) = sub.merge_job {
        let after = sub
            .array_job
            .map_or("every shard is done".to_string(), |a| {
                format!("after job {a}")
            });
        println!(
            "submitted merge job {id}: {after}, into {} (log {logs}/merge.{id}.out)",
            job.merge_output.display()
        );
    }
    Ok(())
}

fn value_name(c: ContinuationArg) -> String {
    c.to_possible_value()
        .map_or_else(|| format!("{c:?}"), |v| v.get_name().to_string())
}

/// `p` as an absolute path: relative to the working directory, with its
/// existing parent resolved (the file itself may not exist yet).
fn absolute(workdir: &Path, p: &Path) -> PathBuf {
    let full = workdir.join(p);
    match (full.parent().map(Path::canonicalize), full.file_name()) {
        (Some(Ok(parent)), Some(name)) => parent.join(name),
        _ => full,
    }
}

fn text(p: &Path) -> anyhow::Result<String> {
    p.to_str()
        .map(str::to_string)
        .with_context(|| format!("{}: path is not valid UTF-8", p.display()))
}
