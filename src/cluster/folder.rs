//! The job folder `DIR` of a sharded job on Slurm, and what a run (or a
//! rerun) of the submitting command does with it:
//!
//! ```text
//! DIR/manifest.json      the job (arguments, shard count, version, inputs) and its submissions
//! DIR/array.sbatch       the job array: task i runs shard i
//! DIR/merge.sbatch       the merge, after the array (afterok)
//! DIR/shards/            one output file per shard, each whole or absent
//! DIR/status/            shard-<i>.failed / merge.failed: why a task failed
//! DIR/logs/              shard-<i>.<array job>.out, merge.<job>.out
//! ```
//!
//! A shard is done when its output exists and no failure marker does; a
//! rerun submits an array of the other shards only, and the merge after
//! them (or the merge alone when every shard is done). A folder that holds
//! a different job is refused unless the caller forces a fresh start, which
//! deletes its shards.

use super::job::ShardedJob;
use super::manifest::{Manifest, Submission};
use super::slurm::{
    array_script, index_list, merge_script, parsable_submit, queued_jobs, sh_quote, SlurmOptions,
};
use crate::error::{Error, Result};
use crate::io::atomic::write_text_atomic;
use std::path::{Path, PathBuf};

/// The paths of a job folder.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// The folder itself.
    pub(crate) dir: PathBuf,
    /// `manifest.json`.
    pub manifest: PathBuf,
    /// `array.sbatch`.
    pub array_script: PathBuf,
    /// `merge.sbatch`.
    pub merge_script: PathBuf,
    /// `shards/`.
    pub(crate) shards: PathBuf,
    /// `status/`.
    pub(crate) status: PathBuf,
    /// `logs/`.
    pub logs: PathBuf,
}

impl Layout {
    /// The layout under `dir`, as given (no file-system access).
    pub(crate) fn at(dir: PathBuf) -> Self {
        Layout {
            manifest: dir.join("manifest.json"),
            array_script: dir.join("array.sbatch"),
            merge_script: dir.join("merge.sbatch"),
            shards: dir.join("shards"),
            status: dir.join("status"),
            logs: dir.join("logs"),
            dir,
        }
    }

    /// Create `dir` if needed and take its canonical path (the scripts run
    /// elsewhere, later: every path in them is absolute).
    pub fn create(dir: &Path) -> Result<Self> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        let dir = dir.canonicalize().map_err(|e| Error::io(dir, e))?;
        Ok(Self::at(dir))
    }

    /// Where shard `i` writes: `shards/shard-<i>.<ext>`.
    pub fn shard_output(&self, i: usize, ext: &str) -> PathBuf {
        self.shards.join(format!("shard-{i}.{ext}"))
    }

    fn shard_marker(&self, i: usize) -> PathBuf {
        self.status.join(format!("shard-{i}.failed"))
    }

    fn merge_marker(&self) -> PathBuf {
        self.status.join("merge.failed")
    }
}

/// What the folder says of one shard.
#[derive(Debug, Clone, PartialEq)]
pub enum ShardState {
    /// Output present, no failure recorded.
    Done,
    /// The task recorded a failure (the marker's first line).
    Failed(String),
    /// No output (never run, still queued or running, or killed).
    Missing,
}

/// Read the state of every shard from the files.
fn shard_states(layout: &Layout, outputs: &[PathBuf]) -> Vec<ShardState> {
    outputs
        .iter()
        .enumerate()
        .map(
            |(i, out)| match std::fs::read_to_string(layout.shard_marker(i)) {
                Ok(text) => {
                    ShardState::Failed(text.lines().next().unwrap_or("").trim().to_string())
                }
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                    ShardState::Failed(format!("unreadable failure marker: {e}"))
                }
                Err(_) if out.is_file() => ShardState::Done,
                Err(_) => ShardState::Missing,
            },
        )
        .collect()
}

/// A prepared folder: scripts and manifest written, shard states read.
#[derive(Debug)]
pub struct Plan {
    /// The folder's paths.
    pub layout: Layout,
    /// The manifest as written.
    pub(crate) manifest: Manifest,
    /// State of each shard.
    pub(crate) states: Vec<ShardState>,
    /// The merge's failure marker, when its last run failed.
    pub(crate) merge_failed: Option<String>,
}

/// Write the scripts and the manifest of `job` into `layout` and read what
/// is done. A folder holding another job is an error, unless `force`, which
/// deletes its shards and failure markers and starts over (logs are kept).
pub fn prepare(layout: Layout, job: &ShardedJob, opts: &SlurmOptions, force: bool) -> Result<Plan> {
    job.validate()?;
    opts.validate()?;
    if let Some(s) = job
        .shards
        .iter()
        .find(|s| s.output.parent() != Some(layout.shards.as_path()))
    {
        return Err(Error::invalid(
            "shard output",
            s.output.display(),
            format!("must lie in {}", layout.shards.display()),
        ));
    }
    let mut manifest = Manifest::of(job);
    let refuse = |why: String| {
        Error::cluster(
            layout.dir.display(),
            format!("{why}; use another folder, or --force to delete its shards and start over"),
        )
    };
    match Manifest::read(&layout.manifest)? {
        Some(old) => {
            let diffs = old.differences(&manifest);
            if diffs.is_empty() {
                manifest.submissions = old.submissions;
            } else if force {
                wipe(&layout)?;
            } else {
                return Err(refuse(format!(
                    "holds a different job (manifest.json): {}",
                    diffs.join("; ")
                )));
            }
        }
        None if has_entries(&layout.shards) || has_entries(&layout.status) => {
            if !force {
                return Err(refuse(format!(
                    "{} holds files but there is no manifest.json to tell which job made them",
                    layout.shards.display()
                )));
            }
            wipe(&layout)?;
        }
        None => {}
    }
    for d in [&layout.shards, &layout.status, &layout.logs] {
        std::fs::create_dir_all(d).map_err(|e| Error::io(d, e))?;
    }
    // The manifest first: it fixes what the folder's shards belong to.
    manifest.write(&layout.manifest)?;
    write_text_atomic(&layout.array_script, &array_script(job, &layout, opts)?)?;
    write_text_atomic(&layout.merge_script, &merge_script(job, &layout, opts)?)?;
    let states = shard_states(&layout, &manifest.shard_outputs);
    let merge_failed = std::fs::read_to_string(layout.merge_marker())
        .ok()
        .map(|t| t.lines().next().unwrap_or("").trim().to_string());
    Ok(Plan {
        layout,
        manifest,
        states,
        merge_failed,
    })
}

fn has_entries(dir: &Path) -> bool {
    std::fs::read_dir(dir).is_ok_and(|mut d| d.next().is_some())
}

fn wipe(layout: &Layout) -> Result<()> {
    for d in [&layout.shards, &layout.status] {
        match std::fs::remove_dir_all(d) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(Error::io(d, e)),
            _ => {}
        }
    }
    Ok(())
}

impl Plan {
    /// Shards to (re)submit: every one not done.
    pub(crate) fn to_run(&self) -> Vec<usize> {
        (0..self.states.len())
            .filter(|&i| self.states[i] != ShardState::Done)
            .collect()
    }

    /// What the folder holds, for people: counts, then each failure.
    pub fn describe(&self) -> String {
        let count = |f: fn(&ShardState) -> bool| self.states.iter().filter(|s| f(s)).count();
        let mut s = format!(
            "{}: {} shards: {} done, {} failed, {} missing\n",
            self.layout.dir.display(),
            self.states.len(),
            count(|s| *s == ShardState::Done),
            count(|s| matches!(s, ShardState::Failed(_))),
            count(|s| *s == ShardState::Missing),
        );
        for (i, st) in self.states.iter().enumerate() {
            if let ShardState::Failed(why) = st {
                s += &format!(
                    "  shard {i} failed: {why} (log: {}/shard-{i}.*.out)\n",
                    self.layout.logs.display()
                );
            }
        }
        if let Some(last) = self.manifest.submissions.last() {
            let id = |j: Option<u64>| j.map_or("none".to_string(), |j| j.to_string());
            s += &format!(
                "  last submission: array job {} (shards {}), merge job {}; missing shards may still be queued or running (squeue)\n",
                id(last.array_job),
                if last.shards.is_empty() { "none".to_string() } else { index_list(&last.shards) },
                id(last.merge_job)
            );
        }
        if let Some(why) = &self.merge_failed {
            s += &format!(
                "  last merge failed: {why} (log: {}/merge.*.out)\n",
                self.layout.logs.display()
            );
        }
        s
    }

    /// The shell commands that submit what is left, as a user would type them.
    pub fn submit_commands(&self) -> String {
        let array = sh_quote(&self.layout.array_script.to_string_lossy());
        let merge = sh_quote(&self.layout.merge_script.to_string_lossy());
        let run = self.to_run();
        if run.is_empty() {
            format!("sbatch {merge}")
        } else {
            format!(
                "jid=$(sbatch --parsable --array={} {array}) && sbatch --dependency=afterok:\"${{jid%%;*}}\" {merge}",
                index_list(&run)
            )
        }
    }

    /// Submit with `sbatch`: the array of the shards not done, then the
    /// merge after it. Refused while an earlier submission from this folder
    /// is still queued or running (it would run the same shards twice).
    /// The submission is recorded in the manifest.
    pub fn submit(&mut self) -> Result<Submission> {
        self.submit_with("sbatch", "squeue")
    }

    pub(crate) fn submit_with(&mut self, sbatch: &str, squeue: &str) -> Result<Submission> {
        let recorded = self.manifest.job_ids();
        if !recorded.is_empty() {
            let queued = queued_jobs(squeue)?;
            let live: Vec<String> = recorded
                .iter()
                .filter(|id| queued.contains(id))
                .map(u64::to_string)
                .collect();
            if !live.is_empty() {
                return Err(Error::cluster(
                    self.layout.dir.display(),
                    format!(
                        "job(s) {} submitted from this folder are still queued or running; wait for them, or cancel them with `scancel {}`, then rerun",
                        live.join(", "),
                        live.join(" ")
                    ),
                ));
            }
        }
        let run = self.to_run();
        let script = |p: &Path| p.to_string_lossy().into_owned();
        let mut sub = Submission {
            array_job: None,
            shards: run.clone(),
            merge_job: None,
            submitted_unix_s: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_secs()),
        };
        let mut merge_args = vec!["--parsable".to_string()];
        if !run.is_empty() {
            let id = parsable_submit(
                sbatch,
                &[
                    "--parsable".into(),
                    format!("--array={}", index_list(&run)),
                    script(&self.layout.array_script),
                ],
            )?;
            sub.array_job = Some(id);
            merge_args.push(format!("--dependency=afterok:{id}"));
        }
        merge_args.push(script(&self.layout.merge_script));
        let merged = parsable_submit(sbatch, &merge_args);
        sub.merge_job = merged.as_ref().ok().copied();
        self.manifest.submissions.push(sub.clone());
        self.manifest.write(&self.layout.manifest)?;
        match merged {
            Ok(_) => Ok(sub),
            Err(e) => Err(match sub.array_job {
                Some(id) => Error::cluster(
                    format!("array job {id} was submitted, but the merge was not"),
                    format!("{e}; rerun once the array has finished to submit the merge"),
                ),
                None => e,
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cluster::job::Shard;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("rouleau-folder-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    fn job(layout: &Layout, k: usize, n: &str) -> ShardedJob {
        ShardedJob {
            name: "t".into(),
            program: "/bin/true".into(),
            workdir: "/".into(),
            arguments: vec!["sweep".into(), "--n".into(), n.into()],
            inputs: serde_json::json!({"model": {"kappa_j": 4e-19}}),
            shards: (0..k)
                .map(|i| Shard {
                    args: vec![format!("{i}/{k}")],
                    output: layout.shard_output(i, "csv"),
                })
                .collect(),
            merge_args: vec!["merge".into()],
            merge_output: layout.dir.join("merged.csv"),
        }
    }

    #[test]
    fn states_come_from_outputs_and_markers() {
        let layout = Layout::create(&scratch("states")).unwrap();
        let j = job(&layout, 4, "64");
        let plan = prepare(layout.clone(), &j, &SlurmOptions::default(), false).unwrap();
        assert_eq!(plan.to_run(), vec![0, 1, 2, 3]);
        assert!(layout.array_script.is_file() && layout.merge_script.is_file());
        assert!(layout.logs.is_dir());
        // Shard 0 done; 1 wrote its file but then failed; 2 failed without
        // output; 3 never ran (or was killed before its atomic write).
        std::fs::write(layout.shard_output(0, "csv"), "a\n").unwrap();
        std::fs::write(layout.shard_output(1, "csv"), "a\n").unwrap();
        std::fs::write(layout.shard_marker(1), "exit 1, job 5_1\n").unwrap();
        std::fs::write(layout.shard_marker(2), "signal TERM, job 5_2\n").unwrap();
        let plan = prepare(layout.clone(), &j, &SlurmOptions::default(), false).unwrap();
        assert_eq!(
            plan.states,
            vec![
                ShardState::Done,
                ShardState::Failed("exit 1, job 5_1".into()),
                ShardState::Failed("signal TERM, job 5_2".into()),
                ShardState::Missing
            ]
        );
        assert_eq!(plan.to_run(), vec![1, 2, 3]);
        let d = plan.describe();
        assert!(d.contains("4 shards: 1 done, 2 failed, 1 missing"), "{d}");
        assert!(d.contains("shard 2 failed: signal TERM, job 5_2"), "{d}");
        let cmd = plan.submit_commands();
        assert!(
            cmd.starts_with("jid=$(sbatch --parsable --array=1-3 "),
            "{cmd}"
        );
        assert!(cmd.contains("--dependency=afterok:\"${jid%%;*}\""), "{cmd}");
        // All done: the merge alone.
        for i in 1..4 {
            std::fs::write(layout.shard_output(i, "csv"), "a\n").unwrap();
            let _ = std::fs::remove_file(layout.shard_marker(i));
        }
        let plan = prepare(layout.clone(), &j, &SlurmOptions::default(), false).unwrap();
        assert!(plan.to_run().is_empty());
        assert_eq!(
            plan.submit_commands(),
            format!("sbatch {}", layout.merge_script.display())
        );
        std::fs::remove_dir_all(&layout.dir).unwrap();
    }

    #[test]
    fn another_job_is_refused_unless_forced() {
        let layout = Layout::create(&scratch("mismatch")).unwrap();
        let opts = SlurmOptions::default();
        prepare(layout.clone(), &job(&layout, 2, "64"), &opts, false).unwrap();
        std::fs::write(layout.shard_output(0, "csv"), "a\n").unwrap();
        let err = prepare(layout.clone(), &job(&layout, 2, "128"), &opts, false)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("holds a different job")
                && err.contains("`sweep --n 64` → `sweep --n 128`"),
            "{err}"
        );
        let err = prepare(layout.clone(), &job(&layout, 3, "64"), &opts, false)
            .unwrap_err()
            .to_string();
        assert!(err.contains("shard count 2 → 3"), "{err}");
        // Nothing was touched by the refusals.
        assert!(layout.shard_output(0, "csv").is_file());
        // Scheduler options may change between runs.
        let longer = SlurmOptions {
            time: Some("04:00:00".into()),
            ..opts.clone()
        };
        let plan = prepare(layout.clone(), &job(&layout, 2, "64"), &longer, false).unwrap();
        assert_eq!(plan.to_run(), vec![1]);
        let text = std::fs::read_to_string(&layout.array_script).unwrap();
        assert!(text.contains("#SBATCH --time=04:00:00"));
        // Forced: the old shards are gone.
        let plan = prepare(layout.clone(), &job(&layout, 3, "64"), &opts, true).unwrap();
        assert_eq!(plan.to_run(), vec![0, 1, 2]);
        assert_eq!(plan.manifest.shards, 3);
        // Files without a manifest are of unknown origin.
        std::fs::remove_file(&layout.manifest).unwrap();
        std::fs::write(layout.shard_output(0, "csv"), "a\n").unwrap();
        let err = prepare(layout.clone(), &job(&layout, 3, "64"), &opts, false)
            .unwrap_err()
            .to_string();
        assert!(err.contains("no manifest.json"), "{err}");
        std::fs::remove_dir_all(&layout.dir).unwrap();
    }

    /// A stand-in for sbatch/squeue: a shell script that logs its arguments
    /// and answers with the next job id.
    fn fake(dir: &Path, name: &str, body: &str) -> String {
        let p = dir.join(name);
        std::fs::write(&p, format!("#!/bin/sh\n{body}\n")).unwrap();
        std::process::Command::new("chmod")
            .arg("+x")
            .arg(&p)
            .status()
            .unwrap();
        p.display().to_string()
    }

    #[test]
    fn submit_runs_missing_shards_then_merge_and_records_it() {
        let root = scratch("submit");
        let layout = Layout::create(&root.join("job")).unwrap();
        let log = root.join("calls");
        let sbatch = fake(
            &root,
            "sbatch",
            &format!(
                "echo \"$@\" >> {0}; n=$(wc -l < {0}); echo \"$((100 + n));cluster\"",
                log.display()
            ),
        );
        let empty_queue = fake(&root, "squeue", "exit 0");
        let j = job(&layout, 3, "64");
        // No manifest yet but a shard file: a forced fresh start wipes it.
        std::fs::create_dir_all(&layout.shards).unwrap();
        std::fs::write(layout.shard_output(1, "csv"), "a\n").unwrap();
        let mut plan = prepare(layout.clone(), &j, &SlurmOptions::default(), true).unwrap();
        let sub = plan.submit_with(&sbatch, &empty_queue).unwrap();
        assert_eq!((sub.array_job, sub.merge_job), (Some(101), Some(102)));
        assert_eq!(sub.shards, vec![0, 1, 2]);
        // Shard 1 succeeded, 0 and 2 did not: the rerun submits those two.
        std::fs::write(layout.shard_output(1, "csv"), "a\n").unwrap();
        std::fs::write(layout.shard_marker(2), "exit 1\n").unwrap();
        let mut plan = prepare(layout.clone(), &j, &SlurmOptions::default(), false).unwrap();
        let busy = fake(&root, "squeue-busy", "echo 101_[0,2]; echo 102");
        let err = plan.submit_with(&sbatch, &busy).unwrap_err().to_string();
        assert!(
            err.contains("101, 102") && err.contains("scancel 101 102"),
            "{err}"
        );
        assert!(plan
            .describe()
            .contains("last submission: array job 101 (shards 0-2), merge job 102;"));
        let sub = plan.submit_with(&sbatch, &empty_queue).unwrap();
        assert_eq!((sub.array_job, sub.merge_job), (Some(103), Some(104)));
        let calls = std::fs::read_to_string(&log).unwrap();
        let lines: Vec<&str> = calls.lines().collect();
        let a = layout.array_script.display().to_string();
        let m = layout.merge_script.display().to_string();
        assert_eq!(
            lines,
            [
                format!("--parsable --array=0-2 {a}"),
                format!("--parsable --dependency=afterok:101 {m}"),
                format!("--parsable --array=0,2 {a}"),
                format!("--parsable --dependency=afterok:103 {m}"),
            ]
        );
        let m = Manifest::read(&layout.manifest).unwrap().unwrap();
        assert_eq!(m.job_ids(), vec![101, 102, 103, 104]);
        // Everything done: the merge alone, no dependency.
        std::fs::write(layout.shard_output(0, "csv"), "a\n").unwrap();
        std::fs::write(layout.shard_output(2, "csv"), "a\n").unwrap();
        std::fs::remove_file(layout.shard_marker(2)).unwrap();
        let mut plan = prepare(layout.clone(), &j, &SlurmOptions::default(), false).unwrap();
        let sub = plan.submit_with(&sbatch, &empty_queue).unwrap();
        assert_eq!((sub.array_job, sub.merge_job), (None, Some(105)));
        let calls = std::fs::read_to_string(&log).unwrap();
        assert_eq!(
            calls.lines().last().unwrap(),
            format!("--parsable {}", layout.merge_script.display())
        );
        // A rejected merge names the array that did go in.
        std::fs::remove_file(layout.shard_output(0, "csv")).unwrap();
        let picky = fake(
            &root,
            "sbatch-picky",
            "case \"$*\" in *merge*) echo 'sbatch: error: invalid dependency' >&2; exit 1;; esac; echo 200",
        );
        let mut plan = prepare(layout.clone(), &j, &SlurmOptions::default(), false).unwrap();
        let err = plan
            .submit_with(&picky, &empty_queue)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("array job 200 was submitted") && err.contains("invalid dependency"),
            "{err}"
        );
        std::fs::remove_dir_all(&root).unwrap();
    }
}
