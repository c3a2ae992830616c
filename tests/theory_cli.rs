//! `rouleau theory` end to end: JSON keys and values, plots, bad input.

use std::process::Command;

fn rouleau(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rouleau"))
        .args(args)
        .output()
        .expect("run rouleau")
}

#[test]
fn json_has_the_documented_keys_and_the_papers_numbers() {
    let out = rouleau(&[
        "theory",
        "--tau",
        "0.65",
        "--perimeter-um",
        "24",
        "--beta",
        "0,9544.53",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "tau",
        "beta_c",
        "eps_c_uj_m2",
        "perimeter_um",
        "kappa_j",
        "a_sat",
        "points",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert!((v["beta_c"].as_f64().unwrap() - 4772.3).abs() < 0.1);
    assert!((v["eps_c_uj_m2"].as_f64().unwrap() - 3.31).abs() < 0.01);
    let p = &v["points"][1];
    for key in [
        "beta",
        "eps_uj_m2",
        "a_eq",
        "amplitude_um",
        "amplitude_paper_um",
        "energy",
    ] {
        assert!(p.get(key).is_some(), "missing points[].{key}");
    }
    assert!((p["a_eq"].as_f64().unwrap() - 0.1063).abs() < 1e-4);
    assert!((p["amplitude_paper_um"].as_f64().unwrap() - 0.1063 * 24.0).abs() < 0.01);
}

#[test]
fn eps_list_and_model_defaults() {
    // Default L from R0 = 3 µm at τ = 0.6: 24.33 µm; ε_c = κ β_c / L².
    let out = rouleau(&["theory", "--tau", "0.6", "--eps-uj-m2", "1:3:1", "--json"]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let l = v["perimeter_um"].as_f64().unwrap();
    assert!((l - 24.33).abs() < 0.01);
    let eps_c = 4e-19 * 2959.1486 / (l * 1e-6f64).powi(2) * 1e6;
    assert!((v["eps_c_uj_m2"].as_f64().unwrap() - eps_c).abs() < 1e-3);
    assert_eq!(v["points"].as_array().unwrap().len(), 3);
    assert!((v["points"][2]["eps_uj_m2"].as_f64().unwrap() - 3.0).abs() < 1e-9);
}

#[test]
fn table_and_plots() {
    let dir = std::env::temp_dir().join(format!("rouleau-theory-{}", std::process::id()));
    let out = rouleau(&["theory", "--tau", "0.6", "--plot", dir.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("beta_c") && text.contains("2959.1"), "{text}");
    for f in ["fig5b", "fig5c", "fig5d"] {
        for ext in ["png", "svg", "csv"] {
            let p = dir.join(format!("{f}.{ext}"));
            assert!(
                p.metadata().map(|m| m.len() > 100).unwrap_or(false),
                "{} missing",
                p.display()
            );
        }
    }
    let csv = std::fs::read_to_string(dir.join("fig5c.csv")).unwrap();
    assert!(csv.starts_with("tau,beta_c\n") && csv.lines().count() == 402);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_input_is_a_clear_error() {
    for (args, needle) in [
        (vec!["theory", "--tau", "1.2"], "1.2"),
        (vec!["theory", "--tau", "0.8"], "0.75"),
        (vec!["theory", "--kappa", "-4e-19"], "kappa"),
        (vec!["theory", "--perimeter-um", "0"], "perimeter"),
        (vec!["theory", "--beta", "1,x"], "x"),
        (vec!["theory", "--beta", "-5"], "-5"),
        (
            vec!["theory", "--model", "/nonexistent/rbc.toml"],
            "/nonexistent/rbc.toml",
        ),
    ] {
        let out = rouleau(&args);
        assert!(!out.status.success(), "{args:?} should fail");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(needle) && !err.contains("panicked"),
            "{args:?}: {err}"
        );
    }
}
