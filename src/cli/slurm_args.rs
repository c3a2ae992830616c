//! The Slurm options shared by sharded subcommands (`sweep`, `forward-table`)
//! and the common tail of their `--slurm DIR`: prepare the folder, write the
//! scripts, print the states, and submit (docs/cluster.md).

use anyhow::Context;
use clap::Args;
use rouleau::cluster::{index_list, prepare, Layout, Shard, ShardedJob, SlurmOptions};
use std::path::{Path, PathBuf};

/// Scheduler options of `--slurm DIR` (not part of the job: change them freely on a rerun).
#[derive(Args, Debug, Clone)]
pub struct SlurmArgs {
    /// Number of array tasks (default: one per ε_ad value or cell pair, at most 1000).
    #[arg(long, value_name = "K", requires = "slurm", help_heading = "Slurm")]
    pub shards: Option<usize>,
    /// Submit with sbatch and print the job ids (default: print how to submit).
    #[arg(long, requires = "slurm", help_heading = "Slurm")]
    pub submit: bool,
    /// Slurm partition of the jobs (default: the cluster's).
    #[arg(long, value_name = "P", requires = "slurm", help_heading = "Slurm")]
    pub partition: Option<String>,
    /// Time limit of each task and of the merge (default: the partition's).
    #[arg(
        long,
        value_name = "HH:MM:SS",
        requires = "slurm",
        help_heading = "Slurm"
    )]
    pub time: Option<String>,
    /// CPUs of each task; the shard runs that many threads (SLURM_CPUS_PER_TASK).
    #[arg(
        long,
        value_name = "C",
        default_value_t = 1,
        requires = "slurm",
        help_heading = "Slurm"
    )]
    pub cpus_per_task: u32,
    /// Another sbatch option for both scripts, e.g. --sbatch-arg=--account=lab (repeatable).
    #[arg(
        long,
        value_name = "ARG",
        allow_hyphen_values = true,
        requires = "slurm",
        help_heading = "Slurm"
    )]
    pub sbatch_arg: Vec<String>,
    /// Reuse DIR even if it holds another job: delete its shards and start over.
    #[arg(long, requires = "slurm", help_heading = "Slurm")]
    pub force: bool,
}

/// Prepare `layout` for `job`, write its scripts, and submit with `--submit`.
pub(super) fn plan_and_submit(
    args: &SlurmArgs,
    layout: Layout,
    job: &ShardedJob,
) -> anyhow::Result<()> {
    let opts = SlurmOptions {
        partition: args.partition.clone(),
        time: args.time.clone(),
        cpus_per_task: args.cpus_per_task,
        sbatch_args: args.sbatch_arg.clone(),
    };
    let mut plan = prepare(layout, job, &opts, args.force)?;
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

/// `p` as an absolute path: relative to the working directory, with its
/// existing parent resolved (the file itself may not exist yet).
pub(super) fn absolute(workdir: &Path, p: &Path) -> PathBuf {
    let full = workdir.join(p);
    match (full.parent().map(Path::canonicalize), full.file_name()) {
        (Some(Ok(parent)), Some(name)) => parent.join(name),
        _ => full,
    }
}

pub(super) fn text(p: &Path) -> anyhow::Result<String> {
    p.to_str()
        .map(str::to_string)
        .with_context(|| format!("{}: path is not valid UTF-8", p.display()))
}

/// Where a job runs: the working directory and this binary (absolute), the
/// model file (resolved) and its values.
pub(super) struct JobContext {
    pub(super) workdir: PathBuf,
    pub(super) program: PathBuf,
    pub(super) model_file: Option<PathBuf>,
    pub(super) model: rouleau::model::RbcModel,
}

impl JobContext {
    /// The context of a job with `--model model`.
    pub(super) fn new(model: Option<&Path>) -> anyhow::Result<Self> {
        let workdir = std::env::current_dir()
            .and_then(|d| d.canonicalize())
            .context("the working directory")?;
        let program = std::env::current_exe()
            .and_then(|p| p.canonicalize())
            .context("the path of this rouleau binary")?;
        let model_file = match model {
            Some(p) => Some(
                p.canonicalize()
                    .with_context(|| format!("--model {}", p.display()))?,
            ),
            None => None,
        };
        let model = rouleau::model::RbcModel::load_or_default(model_file.as_deref())?;
        model.validate()?;
        Ok(JobContext {
            workdir,
            program,
            model_file,
            model,
        })
    }
}

/// `k` shards of `arguments` (each with `--shard i/k --out DIR/shards/shard-i.csv
/// --quiet`) and the merge's arguments (`SUBCOMMAND --merge <shards> --out
/// MERGED --quiet`).
pub(super) fn shards_and_merge(
    layout: &Layout,
    arguments: &[String],
    k: usize,
    subcommand: &str,
    merge_output: &Path,
) -> anyhow::Result<(Vec<Shard>, Vec<String>)> {
    let shards = (0..k)
        .map(|i| {
            let output = layout.shard_output(i, "csv");
            let mut a = arguments.to_vec();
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
    let mut merge_args = vec![subcommand.to_string(), "--merge".to_string()];
    for s in &shards {
        merge_args.push(text(&s.output)?);
    }
    merge_args.extend(["--out".into(), text(merge_output)?, "--quiet".into()]);
    Ok((shards, merge_args))
}
