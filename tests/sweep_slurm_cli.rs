//! `rouleau sweep --slurm` without a cluster: the folder it writes, what it
//! prints, what it refuses, and how sbatch's answers reach the user (a
//! stand-in `sbatch` on PATH). The real cluster is `tests/cluster_slurm.rs`.

use std::ffi::{OsStr, OsString};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rouleau-slurm-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `rouleau sweep <the documented sweep> --slurm job ARGS` run in `cwd`.
fn sweep(cwd: &Path, extra: &[&str], path: Option<&OsStr>) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_rouleau"));
    c.current_dir(cwd).args([
        "sweep",
        "--tau",
        "0.62,0.65",
        "--eps-uj-m2",
        "2:3.5:0.5",
        "--n",
        "64",
        "--slurm",
        "job",
        "--out",
        "job/merged.csv",
    ]);
    c.args(extra);
    if let Some(p) = path {
        c.env("PATH", p);
    }
    c.output().unwrap()
}

fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn writes_the_folder_and_says_how_to_submit() {
    let cwd = scratch("write");
    let o = sweep(&cwd, &["--shards", "3", "--cpus-per-task", "2"], None);
    let (stdout, stderr) = text(&o);
    assert!(o.status.success(), "{stderr}");
    let dir = cwd.canonicalize().unwrap().join("job");
    assert!(
        stderr.contains("3 shards: 0 done, 0 failed, 3 missing"),
        "{stderr}"
    );
    assert_eq!(
        stdout,
        format!(
            "to submit, rerun this command with --submit, or run:\n  jid=$(sbatch --parsable --array=0-2 {0}/array.sbatch) && sbatch --dependency=afterok:\"${{jid%%;*}}\" {0}/merge.sbatch\n",
            dir.display()
        )
    );
    let array = std::fs::read_to_string(dir.join("array.sbatch")).unwrap();
    let exe = Path::new(env!("CARGO_BIN_EXE_rouleau"))
        .canonicalize()
        .unwrap();
    // Shard 2 of 3 is exactly the single-machine sweep's shard, into the folder.
    let line = format!(
        "2) {} sweep --tau 0.62,0.65 --kappa-scale 1 --eps-uj-m2 2:3.5:0.5 --cells 2 --n 64 --continuation none --seed 1 --shard 2/3 --out {}/shards/shard-2.csv --quiet ;;",
        exe.display(),
        dir.display()
    );
    assert!(array.contains(&line), "no `{line}` in\n{array}");
    assert!(array.contains("#SBATCH --cpus-per-task=2\n"));
    assert!(array.contains(&format!(
        "#SBATCH --chdir={}\n",
        cwd.canonicalize().unwrap().display()
    )));
    let merge = std::fs::read_to_string(dir.join("merge.sbatch")).unwrap();
    assert!(merge.contains(&format!(
        "sweep --merge {0}/shards/shard-0.csv {0}/shards/shard-1.csv {0}/shards/shard-2.csv --out {0}/merged.csv --quiet\n",
        dir.display()
    )));
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(m["shards"], 3);
    assert_eq!(m["tool_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(m["inputs"]["model"]["cell"]["kappa_j"], 4e-19);
    assert_eq!(m["inputs"]["model_file"], serde_json::Value::Null);
    assert!(dir.join("logs").is_dir() && dir.join("shards").is_dir());
    // The default shard count is one per ε_ad value; another count is
    // another job.
    let o = sweep(&cwd, &[], None);
    let (_, stderr) = text(&o);
    assert!(!o.status.success());
    assert!(
        stderr.contains("shard count 3 → 4") && stderr.contains("--force"),
        "{stderr}"
    );
    let o = sweep(&cwd, &["--force"], None);
    assert!(o.status.success(), "{}", text(&o).1);
    assert!(text(&o).1.contains("4 shards: 0 done"));
    std::fs::remove_dir_all(&cwd).unwrap();
}

#[test]
fn refuses_what_would_not_match_the_local_sweep() {
    let cwd = scratch("refuse");
    let cases: [(&[&str], &str); 4] = [
        (&["--shards", "5"], "--shards 5: need 1 to 4"),
        (&["--shards", "0"], "--shards 0: need 1 to 4"),
        (
            &["--shards", "2", "--continuation", "up"],
            "--continuation up follows ε_ad",
        ),
        (&["--time", "2h"], "invalid time = 2h"),
    ];
    for (extra, expected) in cases {
        let o = sweep(&cwd, extra, None);
        let (_, stderr) = text(&o);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {stderr}");
        assert!(stderr.contains(expected), "{extra:?}: {stderr}");
    }
    // A continuation as one task is the local sweep itself.
    let o = sweep(&cwd, &["--shards", "1", "--continuation", "both"], None);
    assert!(o.status.success(), "{}", text(&o).1);
    std::fs::remove_dir_all(&cwd).unwrap();
}

fn fake_bin(dir: &Path, name: &str, body: &str) {
    let p = dir.join(name);
    std::fs::write(&p, format!("#!/bin/sh\n{body}\n")).unwrap();
    Command::new("chmod").arg("+x").arg(&p).status().unwrap();
}

#[test]
fn submit_prints_job_ids_and_passes_on_sbatch_errors() {
    let cwd = scratch("submit");
    let bin = cwd.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    // No sbatch at all.
    let o = sweep(&cwd, &["--shards", "2", "--submit"], Some(bin.as_os_str()));
    let (_, stderr) = text(&o);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr.contains("`sbatch` not found on PATH"), "{stderr}");
    // A rejected job: sbatch's own words come through.
    fake_bin(
        &bin,
        "sbatch",
        "echo 'sbatch: error: Batch job submission failed: Invalid account or account/partition combination specified' >&2; exit 1",
    );
    let o = sweep(&cwd, &["--shards", "2", "--submit"], Some(bin.as_os_str()));
    let (_, stderr) = text(&o);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr.contains("rejected") && stderr.contains("Invalid account or account/partition"),
        "{stderr}"
    );
    // Accepted: ids printed; with those ids queued, a rerun is refused.
    let calls = cwd.join("calls");
    fake_bin(
        &bin,
        "sbatch",
        &format!(
            "echo \"$@\" >> '{0}'; n=$(wc -l < '{0}'); echo $((500 + n))",
            calls.display()
        ),
    );
    fake_bin(&bin, "squeue", "echo 501_[0-1]; echo 502");
    // The stand-ins first, then the system's tools (wc).
    let path: OsString =
        std::env::join_paths([bin.clone(), "/usr/bin".into(), "/bin".into()]).unwrap();
    let o = sweep(&cwd, &["--shards", "2", "--submit"], Some(&path));
    let (stdout, stderr) = text(&o);
    assert!(o.status.success(), "{stderr}");
    assert!(
        stdout.contains("submitted array job 501: shards 0-1 "),
        "{stdout}"
    );
    assert!(
        stdout.contains("submitted merge job 502: after job 501, into "),
        "{stdout}"
    );
    let o = sweep(&cwd, &["--shards", "2", "--submit"], Some(&path));
    assert!(text(&o)
        .1
        .contains("501, 502 submitted from this folder are still queued"));
    std::fs::remove_dir_all(&cwd).unwrap();
}
