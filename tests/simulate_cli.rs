//! `rouleau simulate` end to end: outputs, JSON keys, bad input.

use std::process::Command;

fn rouleau() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rouleau"))
}

#[test]
fn writes_json_csv_and_plots() {
    let dir = std::env::temp_dir().join(format!("rouleau-sim-cli-{}", std::process::id()));
    let csv = dir.join("shape.csv");
    let out = rouleau()
        .args([
            "simulate", "--cells", "2", "--tau", "0.65", "--n", "64", "--json",
        ])
        .arg("--out")
        .arg(&csv)
        .arg("--plot")
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "n",
        "steps",
        "time_s",
        "velocity_norm",
        "area_drift",
        "perimeter_drift",
        "converged",
        "stop_reason",
        "wall_s",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    let cells = v["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 2);
    for c in cells {
        for key in [
            "tau",
            "perimeter_um",
            "area_um2",
            "bending_energy_j_m",
            "reduced_bending_energy",
        ] {
            assert!(c.get(key).is_some(), "missing cells[].{key}");
        }
        assert!((c["tau"].as_f64().unwrap() - 0.65).abs() < 1e-9);
    }
    let contours = rouleau::io::contours::read_contours(&csv).unwrap();
    assert_eq!(contours.len(), 2);
    assert!(contours[0].points_um.len() == 64);
    // read_contours reverses clockwise input; check the file itself is counter-clockwise.
    let text = std::fs::read_to_string(&csv).unwrap();
    let pts: Vec<[f64; 2]> = text
        .lines()
        .skip(1)
        .filter(|l| l.starts_with("0,"))
        .map(|l| {
            let f: Vec<f64> = l.split(',').skip(1).map(|x| x.parse().unwrap()).collect();
            [f[0], f[1]]
        })
        .collect();
    let c0 = rouleau::io::contours::CellContour {
        cell: 0,
        points_um: pts,
    };
    assert!(c0.signed_area_um2() > 0.0);
    assert!(dir.join("simulation.svg").exists() && dir.join("simulation.png").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_input_fails_cleanly() {
    for args in [
        vec!["simulate", "--tau", "1.5"],
        vec!["simulate", "--tau", "0"],
        vec!["simulate", "--n", "127"],
        vec!["simulate", "--n", "8"],
        vec!["simulate", "--shape", "discocyte", "--tau", "0.95"],
        vec!["simulate", "--tau", "nan"],
        vec!["simulate", "--dynamics", "stokes", "--velocity-tol", "0"],
        vec![
            "simulate",
            "--cells",
            "2",
            "--eps-uj-m2",
            "1",
            "--dynamics",
            "stokes",
            "--stationary-time=-1",
        ],
    ] {
        let out = rouleau().args(&args).output().unwrap();
        assert!(!out.status.success(), "{args:?} should fail");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("error"), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    }
}

#[test]
fn stokes_snapshots_are_written() {
    let dir = std::env::temp_dir().join(format!("rouleau-sim-snap-{}", std::process::id()));
    let csv = dir.join("run.csv");
    let out = rouleau()
        .args([
            "simulate",
            "--dynamics",
            "stokes",
            "--n",
            "32",
            "--tau",
            "0.8",
            "--snapshot-every",
            "5",
        ])
        .arg("--out")
        .arg(&csv)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(csv.exists() && dir.join("run.step5.csv").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// An adhering doublet by Stokes dynamics: the JSON says so and carries
/// the run's steps; a run cut short by the step limit writes its summary,
/// its snapshots, and exits non-zero saying why.
#[test]
fn stokes_aggregate_reports_its_dynamics_and_a_step_limit() {
    let dir = std::env::temp_dir().join(format!("rouleau-sim-stokes-adh-{}", std::process::id()));
    let csv = dir.join("doublet.csv");
    let out = rouleau()
        .args([
            "simulate",
            "--cells",
            "2",
            "--tau",
            "0.65",
            "--n",
            "32",
            "--eps-uj-m2",
            "3",
            "--dynamics",
            "stokes",
            "--max-steps",
            "6",
            "--snapshot-every",
            "3",
            "--json",
        ])
        .arg("--out")
        .arg(&csv)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("step limit 6"), "{err}");
    assert!(!err.contains("not converged: not converged"), "{err}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["dynamics"], "stokes");
    assert_eq!(v["stokes"]["steps"], 6);
    assert_eq!(v["converged"], false);
    assert!(v["stokes"]["coupling_iterations"].as_u64().unwrap() > 0);
    assert!(v["adhesion_energy_j_m"].as_f64().unwrap() < 0.0);
    assert!(csv.exists() && dir.join("doublet.step3.csv").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Continuation from a contour file: without --tau the contours' own τ is
/// kept, so a doublet's equilibrium written with --out is again an
/// equilibrium when read back (same energy, few iterations), for a τ other
/// than the model's.
#[test]
fn aggregate_contour_start_keeps_the_contours_tau() {
    let dir = std::env::temp_dir().join(format!("rouleau-sim-cont-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("eq.csv");
    let run = |extra: &[&str]| {
        let out = rouleau()
            .args([
                "simulate",
                "--cells",
                "2",
                "--n",
                "64",
                "--eps-uj-m2",
                "2",
                "--json",
            ])
            .args(extra)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        assert!(out.status.success(), "{err}");
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let first = run(&["--tau", "0.55,0.6", "--out", csv.to_str().unwrap()]);
    let again = run(&["--contours", csv.to_str().unwrap()]);
    let (e0, e1) = (
        first["energy_j_m"].as_f64().unwrap(),
        again["energy_j_m"].as_f64().unwrap(),
    );
    assert!((e1 - e0).abs() < 1e-3 * e0.abs(), "E {e1} vs {e0}");
    for (i, want) in [0.55, 0.6].iter().enumerate() {
        let tau = again["cells"][i]["tau"].as_f64().unwrap();
        assert!((tau - want).abs() < 2e-3, "cell {i}: tau {tau}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
