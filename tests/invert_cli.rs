//! `rouleau invert --method roots` end to end on the analytical curve:
//! values, bounds, per-row errors, groups, files.

use std::process::Command;

fn rouleau(args: &[&str]) -> std::process::Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_rouleau"));
    cmd.args(args);
    if args.first() == Some(&"invert") {
        cmd.args(["--method", "roots"]);
    }
    cmd.output().expect("run rouleau")
}

#[test]
fn values_bounds_and_row_errors() {
    let dir = std::env::temp_dir().join(format!("rouleau-invert-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let input = dir.join("m.csv");
    // Amplitudes of the analytical model (τ = 0.65, L = 23.38 µm) at ε = 5 and 7 µJ/m²,
    // a flat contact, an unreachable amplitude, and two malformed rows.
    let a5 = amplitude(5.0);
    let a7 = amplitude(7.0);
    std::fs::write(
        &input,
        format!("file,amplitude_um,agent,concentration_mg_ml\na,{a5},dextran,40\nb,{a7},dextran,60\nc,0.02,dextran,10\nd,5.0,dextran,60\ne,abc,dextran,60\nf,-0.3,dextran,60\n"),
    )
    .unwrap();
    let out_csv = dir.join("energies.csv");
    let out = rouleau(&[
        "invert",
        input.to_str().unwrap(),
        "--curve",
        "theory",
        "--json",
        "--out",
        out_csv.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(
        !out.status.success(),
        "malformed rows make the exit code non-zero"
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 6);
    let eps = |i: usize| rows[i]["eps_ad_uj_m2"].as_f64().unwrap();
    assert_eq!(rows[0]["result"], "value");
    assert!((eps(0) - 5.0).abs() < 1e-3 && (eps(1) - 7.0).abs() < 1e-3);
    assert_eq!(rows[2]["result"], "upper_bound");
    assert!(
        eps(2) > 3.49 && eps(2) < 3.6,
        "eps_c of the model: {}",
        eps(2)
    );
    assert_eq!(rows[3]["result"], "lower_bound");
    assert_eq!(rows[4]["result"], "error");
    assert!(rows[4]["error"].as_str().unwrap().contains("abc"));
    assert!(rows[5]["error"].as_str().unwrap().contains("negative"));
    for key in [
        "row",
        "amplitude_um",
        "eps_low_uj_m2",
        "eps_high_uj_m2",
        "roots",
    ] {
        assert!(rows[0].get(key).is_some(), "{key}");
    }
    let groups = v["groups"].as_array().unwrap();
    let g60 = groups
        .iter()
        .find(|g| g["concentration_mg_ml"] == 60.0)
        .unwrap();
    assert_eq!(g60["n"], 1);
    assert_eq!(g60["agent"], "dextran");
    assert!(g60.get("eps_se_uj_m2").is_some());
    let text = std::fs::read_to_string(&out_csv).unwrap();
    assert_eq!(text.lines().count(), 7);
    assert!(dir.join("energies_groups.csv").exists());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn missing_column_and_missing_tables_are_clear() {
    let dir = std::env::temp_dir().join(format!("rouleau-invert-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let input = dir.join("m.csv");
    std::fs::write(&input, "file,value\na,1\n").unwrap();
    let out = rouleau(&["invert", input.to_str().unwrap(), "--curve", "theory"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("amplitude_um"));
    let out = rouleau(&[
        "invert",
        input.to_str().unwrap(),
        "--tables",
        "/nonexistent/tables",
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/tables"));
    std::fs::remove_dir_all(&dir).ok();
}

/// The model's physical amplitude A·L1·L at ε_ad for τ = 0.65, R0 = 3 µm.
fn amplitude(eps: f64) -> f64 {
    use rouleau::inverse::{AmplitudeCurve, TheoryCurve};
    let l = rouleau::theory::units::perimeter_from_r0(3.0, 0.65).unwrap();
    TheoryCurve {
        tau: 0.65,
        kappa_j: 4e-19,
        perimeter_um: l,
        eps_grid: vec![],
    }
    .amplitude(eps)
    .unwrap()
}

/// ε_ad where the lower-energy branch of a sweep CSV (interface 0, by
/// `amplitude_um`) first crosses `a`, by linear interpolation.
fn table_crossing(path: &str, a: f64) -> f64 {
    let mut best: std::collections::BTreeMap<i64, (f64, f64, f64)> = Default::default();
    for r in csv::Reader::from_path(path)
        .unwrap()
        .deserialize::<std::collections::HashMap<String, String>>()
    {
        let r = r.unwrap();
        if r["interface"] != "0" {
            continue;
        }
        let num = |k: &str| r[k].parse::<f64>().unwrap();
        let (e, en, amp) = (num("eps_ad_uj_m2"), num("energy_j_m"), num("amplitude_um"));
        let key = (e * 1e6).round() as i64;
        if best.get(&key).is_none_or(|b| en < b.1) {
            best.insert(key, (e, en, amp));
        }
    }
    let pts: Vec<(f64, f64)> = best.values().map(|v| (v.0, v.2)).collect();
    pts.windows(2)
        .find(|w| (w[0].1 - a) * (w[1].1 - a) <= 0.0 && w[0].1 != w[1].1)
        .map(|w| w[0].0 + (w[1].0 - w[0].0) * (a - w[0].1) / (w[1].1 - w[0].1))
        .unwrap()
}

#[test]
fn tables_with_and_without_the_simulator() {
    let dir = std::env::temp_dir().join(format!("rouleau-invert-sim-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let input = dir.join("m.csv");
    // 0.5 µm is on the rising part of the τ = 0.65 table (0.39 at 1.75, 0.56 at 2.0 µJ/m²);
    // 5.0 µm is beyond every table (lower bound, no simulation needed); then malformed rows.
    std::fs::write(
        &input,
        "file,amplitude_um,tau1,tau2\na,0.5,0.65,0.65\nb,5.0,0.65,0.65\nc,,0.65,0.65\nd,x,0.65,0.65\ne,-1,0.65,0.65\n",
    )
    .unwrap();
    let tables = concat!(env!("CARGO_MANIFEST_DIR"), "/models/tables");
    let out = rouleau(&[
        "invert",
        input.to_str().unwrap(),
        "--tables",
        tables,
        "--no-simulate",
        "--json",
        "--quiet",
    ]);
    assert!(!out.status.success(), "malformed rows: non-zero exit");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 5);
    assert_eq!(rows[0]["result"], "value");
    assert_eq!(rows[0]["curve"], "table");
    // Linear interpolation of the committed table's lower-energy branch,
    // recomputed here from the CSV.
    let e = rows[0]["eps_ad_uj_m2"].as_f64().unwrap();
    let want = table_crossing(&format!("{tables}/sweep_tau_0.65_0.65.csv"), 0.5);
    assert!((e - want).abs() < 1e-6, "{e} vs {want}");
    assert_eq!(rows[1]["result"], "lower_bound");
    for (i, what) in [(2, "amplitude"), (3, "x"), (4, "negative")] {
        assert_eq!(rows[i]["result"], "error");
        assert!(
            rows[i]["error"].as_str().unwrap().contains(what),
            "{}",
            rows[i]["error"]
        );
    }
    // The default path builds the simulator and says where its cache is; the
    // lower bound and the malformed rows need no equilibrium.
    let cache = dir.join("cache");
    let no_sim_needed = dir.join("bounds.csv");
    std::fs::write(
        &no_sim_needed,
        "file,amplitude_um,tau1,tau2\nb,5.0,0.65,0.65\nd,x,0.65,0.65\n",
    )
    .unwrap();
    let out = rouleau(&[
        "invert",
        no_sim_needed.to_str().unwrap(),
        "--tables",
        tables,
        "--cache-dir",
        cache.to_str().unwrap(),
        "--json",
        "--quiet",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains(cache.to_str().unwrap()), "{stderr}");
    assert!(!out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["rows"][0]["result"], "lower_bound");
    assert_eq!(v["rows"][0]["curve"], "simulator");
    assert_eq!(v["rows"][1]["result"], "error");
    assert!(stderr.contains("0 equilibria simulated"), "{stderr}");
    std::fs::remove_dir_all(&dir).ok();
}
