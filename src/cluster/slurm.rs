//! Slurm as plain text and plain commands: the two batch scripts of a
//! sharded job (a job array of the shards, a merge that depends on it with
//! `afterok`), and the `sbatch --parsable` / `squeue` calls that submit and
//! watch them. No Slurm library is linked: the scripts are what a user
//! would write by hand (see the sbatch and squeue manual pages), so they can
//! be read, edited and submitted without rouleau (tested on Slurm 22.05:
//! `tests/cluster/slurm_local.sh`).
//!
//! A task runs its shard with `RAYON_NUM_THREADS` set to
//! `SLURM_CPUS_PER_TASK`; a failing or terminated task leaves
//! `status/shard-<i>.failed` (exit status, job, node, time), and the shard's
//! own output is written atomically by the program, so a killed task leaves
//! no file at all. The merge carries `--kill-on-invalid-dep=yes`: when a
//! shard fails, Slurm cancels the merge instead of leaving it pending forever.

use super::folder::Layout;
use super::job::{absolute_text, ShardedJob};
use super::manifest::TOOL_VERSION;
use crate::error::{Error, Result};
use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::process::Command;

/// Scheduler options of the scripts. They do not change what a shard
/// computes, so a rerun may change them (e.g. a longer `time` after tasks
/// ran out of it).
#[derive(Debug, Clone, PartialEq)]
pub struct SlurmOptions {
    /// `--partition` of both jobs (the cluster's default when `None`).
    pub partition: Option<String>,
    /// `--time` limit of every task and of the merge (`[D-]HH:MM:SS`, or
    /// any form sbatch takes; the partition's default when `None`).
    pub time: Option<String>,
    /// `--cpus-per-task` of the array tasks: the threads of each shard.
    pub cpus_per_task: u32,
    /// Further sbatch options (`--account=lab`, `--mem=4G`, `--qos=short`),
    /// written as `#SBATCH` lines into both scripts.
    pub sbatch_args: Vec<String>,
}

impl Default for SlurmOptions {
    fn default() -> Self {
        SlurmOptions {
            partition: None,
            time: None,
            cpus_per_task: 1,
            sbatch_args: Vec::new(),
        }
    }
}

impl SlurmOptions {
    /// Reject what would break a script line or that sbatch cannot read.
    pub(crate) fn validate(&self) -> Result<()> {
        if let Some(p) = &self.partition {
            if p.is_empty() || p.chars().any(|c| c.is_whitespace() || c == '#') {
                return Err(Error::invalid("partition", p, "one name, no spaces"));
            }
        }
        if let Some(t) = &self.time {
            let ok = !t.is_empty()
                && t.starts_with(|c: char| c.is_ascii_digit())
                && t.chars()
                    .all(|c| c.is_ascii_digit() || c == ':' || c == '-');
            if !ok {
                return Err(Error::invalid(
                    "time",
                    t,
                    "expected a Slurm time limit such as 01:30:00 or 2-00:00:00",
                ));
            }
        }
        if self.cpus_per_task == 0 {
            return Err(Error::invalid("cpus-per-task", 0, "need at least 1"));
        }
        for a in &self.sbatch_args {
            if !a.starts_with('-') || a.contains(['\n', '\r', '\0']) {
                return Err(Error::invalid(
                    "sbatch-arg",
                    a,
                    "expected one sbatch option such as --account=lab (one line, starting with -)",
                ));
            }
        }
        Ok(())
    }
}

/// Quote one word for `sh`: as it is when it holds only characters the
/// shell leaves alone, else in single quotes.
pub(crate) fn sh_quote(word: &str) -> String {
    let plain = |c: char| c.is_ascii_alphanumeric() || "_./:,=+@%^-".contains(c);
    if !word.is_empty() && word.chars().all(plain) {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', r"'\''"))
    }
}

/// A value on an `#SBATCH` line: sbatch splits those lines at blanks and
/// honours double quotes, so a value with blanks is double-quoted.
fn sbatch_value(v: &str) -> Result<String> {
    if !v.contains(char::is_whitespace) {
        Ok(v.to_string())
    } else if v.contains('"') {
        Err(Error::invalid(
            "path",
            v,
            "an #SBATCH value cannot hold both blanks and double quotes",
        ))
    } else {
        Ok(format!("\"{v}\""))
    }
}

/// Indices as sbatch's `--array` list: runs joined (`0-2,5,7-9`).
pub fn index_list(indices: &[usize]) -> String {
    let mut sorted: Vec<usize> = indices.to_vec();
    sorted.sort_unstable();
    sorted.dedup();
    let mut out = String::new();
    let mut k = 0;
    while k < sorted.len() {
        let mut end = k;
        while end + 1 < sorted.len() && sorted[end + 1] == sorted[end] + 1 {
            end += 1;
        }
        if !out.is_empty() {
            out.push(',');
        }
        if end == k {
            let _ = write!(out, "{}", sorted[k]);
        } else {
            let _ = write!(out, "{}-{}", sorted[k], sorted[end]);
        }
        k = end + 1;
    }
    out
}

/// The command line of one run: program and arguments, quoted.
fn command_line(job: &ShardedJob, args: &[String]) -> Result<String> {
    let mut words = vec![sh_quote(absolute_text(&job.program)?)];
    words.extend(args.iter().map(|a| sh_quote(a)));
    Ok(words.join(" "))
}

/// The `#SBATCH` block of a script: name, `extra` (script-specific
/// options), log, working directory, CPUs, then the user's options.
fn sbatch_block(
    job: &ShardedJob,
    opts: &SlurmOptions,
    job_name: &str,
    extra: &[(&str, String)],
    log: &str,
    cpus: u32,
) -> Result<String> {
    let mut lines: Vec<(&str, String)> = vec![("job-name", job_name.to_string())];
    lines.extend(extra.iter().cloned());
    lines.push(("output", log.to_string()));
    lines.push(("chdir", absolute_text(&job.workdir)?.to_string()));
    lines.push(("cpus-per-task", cpus.to_string()));
    if let Some(p) = &opts.partition {
        lines.push(("partition", p.clone()));
    }
    if let Some(t) = &opts.time {
        lines.push(("time", t.clone()));
    }
    let mut s = String::new();
    for (k, v) in lines {
        let _ = writeln!(s, "#SBATCH --{k}={}", sbatch_value(&v)?);
    }
    for a in &opts.sbatch_args {
        let _ = writeln!(s, "#SBATCH {a}");
    }
    Ok(s)
}

/// The shell preamble: `$job` names the task, `failed REASON` writes the
/// marker (exit status, job, node, time), a stale marker is removed, a
/// SIGTERM (scancel, time limit) is recorded, then the working directory
/// and the thread count.
fn preamble(job: &ShardedJob, job_expr: &str, marker: &str) -> Result<String> {
    Ok(format!(
        r#"
set -u
{job_expr}
marker={marker}
failed() {{
    printf 'exit %s, job %s, node %s, at %s\n' "$1" "$job" "${{SLURMD_NODENAME:-?}}" \
        "$(date -u +%Y-%m-%dT%H:%M:%SZ)" > "$marker"
}}
rm -f "$marker"
trap 'failed "signal TERM"; exit 143' TERM
cd {} || {{ failed "cd"; exit 1; }}
# One thread per CPU that Slurm gave the task.
export RAYON_NUM_THREADS="${{SLURM_CPUS_PER_TASK:-1}}"
"#,
        sh_quote(absolute_text(&job.workdir)?)
    ))
}

/// `array.sbatch`: task `i` runs shard `i`.
pub(crate) fn array_script(
    job: &ShardedJob,
    layout: &Layout,
    opts: &SlurmOptions,
) -> Result<String> {
    let k = job.shards.len();
    let logs = absolute_text(&layout.logs)?;
    let status = absolute_text(&layout.status)?;
    let mut s = format!(
        "#!/bin/sh\n\
         # rouleau {TOOL_VERSION}: a job array of {k} shard(s); task i runs shard i of\n\
         #   {}\n\
         # and writes its file of {}/ whole or not at all. A failed or killed task\n\
         # leaves {status}/shard-<i>.failed. Rerun the rouleau command that wrote this\n\
         # file to resubmit only the missing or failed shards (see manifest.json).\n",
        command_line(job, &job.arguments)?,
        absolute_text(&layout.shards)?,
    );
    s += &sbatch_block(
        job,
        opts,
        &job.name,
        &[("array", format!("0-{}", k - 1))],
        &format!("{logs}/shard-%a.%A.out"),
        opts.cpus_per_task,
    )?;
    s += &preamble(
        job,
        "i=\"${SLURM_ARRAY_TASK_ID:?submit this script with sbatch: it is a job array}\"\n\
         job=\"${SLURM_ARRAY_JOB_ID:-?}_$i\"",
        &format!("{}/\"shard-$i.failed\"", sh_quote(status)),
    )?;
    s += "case \"$i\" in\n";
    for (i, shard) in job.shards.iter().enumerate() {
        let _ = writeln!(s, "{i}) {} ;;", command_line(job, &shard.args)?);
    }
    let _ = write!(
        s,
        "*) echo \"no shard $i: this job has shards 0-{}\" >&2; false ;;\n\
         esac\n\
         rc=$?\n\
         [ \"$rc\" -eq 0 ] || failed \"$rc\"\n\
         exit \"$rc\"\n",
        k - 1
    );
    Ok(s)
}

/// `merge.sbatch`: checks that every shard is there, then merges.
pub(crate) fn merge_script(
    job: &ShardedJob,
    layout: &Layout,
    opts: &SlurmOptions,
) -> Result<String> {
    let logs = absolute_text(&layout.logs)?;
    let status = absolute_text(&layout.status)?;
    let mut s = format!(
        "#!/bin/sh\n\
         # rouleau {TOOL_VERSION}: the merge of the {} shard(s) into\n\
         #   {}\n\
         # rouleau submits it with --dependency=afterok on the array, so it runs only\n\
         # once every shard succeeded; by hand, after the shards: sbatch merge.sbatch\n",
        job.shards.len(),
        absolute_text(&job.merge_output)?,
    );
    s += &sbatch_block(
        job,
        opts,
        &format!("{}-merge", job.name),
        &[("kill-on-invalid-dep", "yes".to_string())],
        &format!("{logs}/merge.%j.out"),
        1,
    )?;
    s += &preamble(
        job,
        "job=\"${SLURM_JOB_ID:-?}\"",
        &format!("{}/merge.failed", sh_quote(status)),
    )?;
    s += "for f in \\\n";
    for shard in &job.shards {
        let _ = writeln!(s, "    {} \\", sh_quote(absolute_text(&shard.output)?));
    }
    let _ = write!(
        s,
        "; do\n\
         \x20   if [ ! -f \"$f\" ]; then\n\
         \x20       echo \"missing shard output $f: rerun the rouleau command to resubmit it\" >&2\n\
         \x20       failed \"missing $f\"\n\
         \x20       exit 1\n\
         \x20   fi\n\
         done\n\
         {}\n\
         rc=$?\n\
         [ \"$rc\" -eq 0 ] || failed \"$rc\"\n\
         exit \"$rc\"\n",
        command_line(job, &job.merge_args)?
    );
    Ok(s)
}

/// Run `program args` (sbatch) and read the job id it prints with
/// `--parsable` (`id` or `id;cluster`). Any failure is an error carrying
/// the command and sbatch's own message.
pub(crate) fn parsable_submit(program: &str, args: &[String]) -> Result<u64> {
    let shown = std::iter::once(program.to_string())
        .chain(args.iter().map(|a| sh_quote(a)))
        .collect::<Vec<_>>()
        .join(" ");
    let out = Command::new(program).args(args).output().map_err(|e| {
        let hint = if e.kind() == std::io::ErrorKind::NotFound {
            format!("`{program}` not found on PATH: submit from a Slurm login node")
        } else {
            e.to_string()
        };
        Error::cluster(&shown, hint)
    })?;
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() {
        return Err(Error::cluster(
            &shown,
            format!("rejected ({}): {}", out.status, stderr.trim()),
        ));
    }
    let id = stdout.trim().split(';').next().unwrap_or("");
    id.parse().map_err(|_| {
        Error::cluster(
            &shown,
            format!(
                "expected a job id, got `{}` {}",
                stdout.trim(),
                stderr.trim()
            ),
        )
    })
}

/// Ids of the jobs `squeue` lists (pending, running, completing): array
/// tasks (`12_3`, `12_[4-9]`) count under their array's id.
pub(crate) fn queued_jobs(program: &str) -> Result<BTreeSet<u64>> {
    let args = ["--noheader", "--format=%i"];
    let shown = format!("{program} {}", args.join(" "));
    let out = Command::new(program)
        .args(args)
        .output()
        .map_err(|e| Error::cluster(&shown, e))?;
    if !out.status.success() {
        return Err(Error::cluster(
            &shown,
            format!(
                "failed ({}): {}",
                out.status,
                String::from_utf8_lossy(&out.stderr).trim()
            ),
        ));
    }
    Ok(parse_queue(&String::from_utf8_lossy(&out.stdout)))
}

/// The job ids in `squeue --format=%i` output.
fn parse_queue(text: &str) -> BTreeSet<u64> {
    text.split_whitespace()
        .filter_map(|w| w.split(['_', '.', ';']).next()?.parse().ok())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cluster::job::Shard;
    use std::path::PathBuf;

    fn job(k: usize) -> (ShardedJob, Layout) {
        let layout = Layout::at(PathBuf::from("/scratch/my runs/sw"));
        let shards = (0..k)
            .map(|i| Shard {
                args: vec![
                    "sweep".into(),
                    "--shard".into(),
                    format!("{i}/{k}"),
                    "--out".into(),
                    layout.shard_output(i, "csv").display().to_string(),
                    "--note".into(),
                    "it's".into(),
                ],
                output: layout.shard_output(i, "csv"),
            })
            .collect();
        let job = ShardedJob {
            name: "rouleau-sweep".into(),
            program: "/opt/rouleau/bin/rouleau".into(),
            workdir: "/home/u/project".into(),
            arguments: vec!["sweep".into(), "--n".into(), "64".into()],
            inputs: serde_json::Value::Null,
            shards,
            merge_args: vec!["sweep".into(), "--merge".into(), "x".into()],
            merge_output: "/home/u/project/merged.csv".into(),
        };
        (job, layout)
    }

    fn opts() -> SlurmOptions {
        SlurmOptions {
            partition: Some("short".into()),
            time: Some("00:20:00".into()),
            cpus_per_task: 4,
            sbatch_args: vec!["--account=lab".into(), "--mem=2G".into()],
        }
    }

    #[test]
    fn quoting_survives_the_shell() {
        let words = [
            "plain-1.5/x:y,z",
            "with space",
            "it's",
            "",
            "$HOME `x` \"q\"",
            "a\\b",
        ];
        let script = format!(
            "printf '%s\\n' {}",
            words
                .iter()
                .map(|w| sh_quote(w))
                .collect::<Vec<_>>()
                .join(" ")
        );
        let out = Command::new("sh").arg("-c").arg(&script).output().unwrap();
        let printed = String::from_utf8(out.stdout).unwrap();
        assert_eq!(printed, words.map(|w| format!("{w}\n")).concat());
        assert_eq!(sh_quote("0.62,0.65"), "0.62,0.65");
        assert_eq!(sh_quote("it's"), r"'it'\''s'");
    }

    #[test]
    fn array_script_runs_each_shard_with_its_own_arguments() {
        let (job, layout) = job(3);
        let s = array_script(&job, &layout, &opts()).unwrap();
        assert!(s.starts_with("#!/bin/sh\n"));
        // The #SBATCH block is contiguous (sbatch stops at the first command).
        let sbatch: Vec<&str> = s
            .lines()
            .skip_while(|l| !l.starts_with("#SBATCH"))
            .take_while(|l| l.starts_with("#SBATCH"))
            .collect();
        assert_eq!(
            sbatch,
            [
                "#SBATCH --job-name=rouleau-sweep",
                "#SBATCH --array=0-2",
                "#SBATCH --output=\"/scratch/my runs/sw/logs/shard-%a.%A.out\"",
                "#SBATCH --chdir=/home/u/project",
                "#SBATCH --cpus-per-task=4",
                "#SBATCH --partition=short",
                "#SBATCH --time=00:20:00",
                "#SBATCH --account=lab",
                "#SBATCH --mem=2G",
            ]
        );
        assert_eq!(s.matches("#SBATCH").count(), sbatch.len());
        assert!(s.contains("export RAYON_NUM_THREADS=\"${SLURM_CPUS_PER_TASK:-1}\""));
        for i in 0..3 {
            let line = format!(
                "{i}) /opt/rouleau/bin/rouleau sweep --shard {i}/3 --out '/scratch/my runs/sw/shards/shard-{i}.csv' --note 'it'\\''s' ;;"
            );
            assert!(s.contains(&line), "missing `{line}` in\n{s}");
        }
        assert!(!s.contains("3) "));
    }

    /// Run the script's task `i` with `sh`, the program replaced by one that
    /// prints its arguments (or fails), in a scratch folder; the task's
    /// output and its failure marker, if any.
    fn run_task(i: &str, fail: bool) -> (std::process::Output, Option<String>) {
        let root =
            std::env::temp_dir().join(format!("rouleau-array-{}-{i}-{fail}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let layout = Layout::at(root.join("d d"));
        std::fs::create_dir_all(&layout.status).unwrap();
        let prog = root.join("prog");
        let body = if fail {
            "exit 7"
        } else {
            "printf '[%s]' \"$@\"; echo \" threads=$RAYON_NUM_THREADS\""
        };
        std::fs::write(&prog, format!("#!/bin/sh\n{body}\n")).unwrap();
        Command::new("chmod").arg("+x").arg(&prog).status().unwrap();
        let (mut j, _) = job(2);
        j.program = prog;
        j.workdir = root.clone();
        let path = root.join("array.sbatch");
        std::fs::write(
            &path,
            array_script(&j, &layout, &SlurmOptions::default()).unwrap(),
        )
        .unwrap();
        let out = Command::new("sh")
            .arg(&path)
            .env("SLURM_ARRAY_TASK_ID", i)
            .env("SLURM_ARRAY_JOB_ID", "77")
            .env("SLURM_CPUS_PER_TASK", "3")
            .output()
            .unwrap();
        let marker = std::fs::read_to_string(layout.status.join(format!("shard-{i}.failed"))).ok();
        std::fs::remove_dir_all(&root).unwrap();
        (out, marker)
    }

    #[test]
    fn a_task_runs_its_shard_and_marks_failures() {
        let (out, marker) = run_task("1", false);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(
            String::from_utf8_lossy(&out.stdout),
            "[sweep][--shard][1/2][--out][/scratch/my runs/sw/shards/shard-1.csv][--note][it's] threads=3\n"
        );
        assert_eq!(marker, None);
        let (out, marker) = run_task("0", true);
        assert_eq!(out.status.code(), Some(7));
        let text = marker.unwrap();
        assert!(text.starts_with("exit 7, job 77_0, node ?, at "), "{text}");
        let (out, _) = run_task("5", false);
        assert!(!out.status.success());
        assert!(
            String::from_utf8_lossy(&out.stderr).contains("no shard 5: this job has shards 0-1")
        );
    }

    #[test]
    fn merge_script_checks_shards_then_merges() {
        let (job, layout) = job(2);
        let s = merge_script(&job, &layout, &opts()).unwrap();
        assert!(s.contains("#SBATCH --job-name=rouleau-sweep-merge\n"));
        assert!(s.contains("#SBATCH --kill-on-invalid-dep=yes\n"));
        assert!(s.contains("#SBATCH --output=\"/scratch/my runs/sw/logs/merge.%j.out\"\n"));
        assert!(s.contains("#SBATCH --cpus-per-task=1\n"));
        assert!(s.contains("    '/scratch/my runs/sw/shards/shard-1.csv' \\\n"));
        assert!(s.contains("\n/opt/rouleau/bin/rouleau sweep --merge x\n"));
        // Syntax check by the shell itself.
        let path = std::env::temp_dir().join(format!("rouleau-merge-{}.sh", std::process::id()));
        std::fs::write(&path, &s).unwrap();
        let st = Command::new("sh").arg("-n").arg(&path).status().unwrap();
        assert!(st.success());
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn options_are_checked() {
        assert!(opts().validate().is_ok());
        for bad in [
            SlurmOptions {
                partition: Some("a b".into()),
                ..opts()
            },
            SlurmOptions {
                time: Some("1h".into()),
                ..opts()
            },
            SlurmOptions {
                cpus_per_task: 0,
                ..opts()
            },
            SlurmOptions {
                sbatch_args: vec!["account=lab".into()],
                ..opts()
            },
            SlurmOptions {
                sbatch_args: vec!["--a\n#SBATCH --b".into()],
                ..opts()
            },
        ] {
            assert!(bad.validate().is_err(), "{bad:?}");
        }
        assert!(SlurmOptions {
            time: Some("2-00:00:00".into()),
            ..opts()
        }
        .validate()
        .is_ok());
    }

    #[test]
    fn index_lists_join_runs() {
        assert_eq!(index_list(&[0, 1, 2]), "0-2");
        assert_eq!(index_list(&[5, 0, 2, 1, 7, 8, 9]), "0-2,5,7-9");
        assert_eq!(index_list(&[4]), "4");
    }

    #[test]
    fn sbatch_errors_are_clear() {
        let err = parsable_submit("/nonexistent/sbatch", &["x".into()])
            .unwrap_err()
            .to_string();
        assert!(err.contains("not found on PATH"), "{err}");
        let say = |script: &str| {
            parsable_submit("sh", &["-c".into(), script.into()]).map_err(|e| e.to_string())
        };
        let err =
            say("echo 'sbatch: error: invalid partition specified: gpu' >&2; exit 1").unwrap_err();
        assert!(
            err.contains("rejected") && err.contains("invalid partition specified: gpu"),
            "{err}"
        );
        assert_eq!(say("echo 123"), Ok(123));
        assert_eq!(say("echo '456;cluster1'"), Ok(456));
        assert!(say("echo Submitted batch job 9")
            .unwrap_err()
            .contains("expected a job id"));
    }

    #[test]
    fn queue_ids_fold_array_tasks() {
        let q = parse_queue("12_[4-9]\n12_3\n13\n  20_1\n");
        assert_eq!(q.into_iter().collect::<Vec<_>>(), vec![12, 13, 20]);
    }
}
