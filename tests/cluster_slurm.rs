//! `rouleau sweep --slurm` on a real Slurm: runs `tests/cluster/slurm_local.sh`,
//! which starts a private single-node cluster, submits sweeps through the
//! binary and compares the merged tables with the single-machine sweep.
//!
//! Without Slurm installed (no `slurmctld`) the test says SKIP and passes,
//! unless `ROULEAU_REQUIRE_SLURM=1` (as CI sets it), when it fails.

use std::io::Write;
use std::path::Path;
use std::process::Command;

/// Say `text` on stderr past the test harness's capture, so a skip or the
/// rounds' timings show in a plain `cargo test` log.
fn say(text: &str) {
    let _ = writeln!(std::io::stderr(), "{text}");
}

fn installed(program: &str) -> bool {
    let path = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&path)
        .chain(["/usr/sbin".into(), "/sbin".into()])
        .any(|d| d.join(program).is_file())
}

#[test]
fn sweep_on_a_private_slurm() {
    let required = std::env::var("ROULEAU_REQUIRE_SLURM").is_ok_and(|v| v == "1");
    let missing: Vec<&str> = ["slurmctld", "slurmd", "sbatch", "munged"]
        .into_iter()
        .filter(|p| !installed(p))
        .collect();
    if !missing.is_empty() {
        assert!(
            !required,
            "ROULEAU_REQUIRE_SLURM=1 but {} not installed (apt-get install slurm-wlm munge)",
            missing.join(", ")
        );
        say(&format!(
            "SKIP sweep_on_a_private_slurm: {} not installed (apt-get install slurm-wlm munge; \
             set ROULEAU_REQUIRE_SLURM=1 to make this a failure)",
            missing.join(", ")
        ));
        return;
    }
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/cluster/slurm_local.sh");
    let out = Command::new("bash")
        .arg(&script)
        .arg(env!("CARGO_BIN_EXE_rouleau"))
        .env("ROULEAU_SLURM_NO_INSTALL", "1")
        .output()
        .expect("running bash");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "{} failed ({}):\n{stdout}\n{stderr}",
        script.display(),
        out.status
    );
    for round in [
        "1. 3-shard sweep merged",
        "2. rerun with every shard done",
        "3. killed task resubmitted alone",
        "4. failed task marked",
        "5. other arguments refused",
        "all passed",
    ] {
        assert!(stderr.contains(round), "no `{round}` in:\n{stderr}");
    }
    for line in stderr.lines().filter(|l| l.starts_with("slurm_local: ")) {
        say(line);
    }
}
