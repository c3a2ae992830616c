//! The end-to-end job on the shipped concentration series (fixtures/dextran,
//! rendered from simulated doublets, τ per cell in 0.60–0.65): render → analyze →
//! invert recovers each concentration's ε_ad inside its reported range,
//! flat contacts give upper bounds above the true ε_ad, amplitudes beyond the
//! curve lower bounds below it, and the groups' best estimates peak at the
//! mapping's peak (60 mg/ml).

use std::collections::HashMap;
use std::path::Path;
use std::process::Command;

#[test]
fn run_recovers_the_series() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = std::env::temp_dir().join(format!("rouleau-run-{}", std::process::id()));
    run(&root.join("fixtures/dextran"), &out, &["--method", "roots"]);
    for f in [
        "results.csv",
        "summary.csv",
        "energies.csv",
        "energies_groups.csv",
        "eps_vs_concentration.png",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let mut truth: HashMap<String, f64> = HashMap::new();
    for r in csv::Reader::from_path(root.join("fixtures/dextran/truth.csv"))
        .unwrap()
        .deserialize::<HashMap<String, String>>()
    {
        let r = r.unwrap();
        truth.insert(
            r["concentration_mg_ml"].clone(),
            r["eps_ad_uj_m2"].parse().unwrap(),
        );
    }
    let num = |s: &str| s.parse::<f64>().ok();
    let mut checked = 0;
    let mut peak: Option<(f64, f64)> = None;
    for g in csv::Reader::from_path(out.join("energies_groups.csv"))
        .unwrap()
        .deserialize::<HashMap<String, String>>()
    {
        let g = g.unwrap();
        let c: f64 = g["concentration_mg_ml"].parse().unwrap();
        let t = *truth
            .iter()
            .find(|(k, _)| k.parse::<f64>().unwrap() == c)
            .unwrap()
            .1;
        let n: usize = g["n"].parse().unwrap();
        if n > 0 {
            let lo = num(&g["eps_low_mean_uj_m2"]).unwrap();
            let hi = num(&g["eps_high_mean_uj_m2"]).unwrap_or(f64::INFINITY);
            assert!(
                lo <= t && t <= hi,
                "{c} mg/ml: truth {t} outside [{lo}, {hi}]"
            );
        }
        if let Some(ub) = num(&g["upper_bound_mean_uj_m2"]) {
            assert!(
                t <= ub + 1e-9,
                "{c} mg/ml: truth {t} above the upper bound {ub}"
            );
        }
        if let Some(lb) = num(&g["lower_bound_mean_uj_m2"]) {
            assert!(
                t >= lb - 1e-9,
                "{c} mg/ml: truth {t} below the lower bound {lb}"
            );
        }
        // The group's best estimate: the median of its values, else the
        // mean of its lower bounds (amplitudes beyond the curve).
        let best = num(&g["eps_median_uj_m2"]).or_else(|| num(&g["lower_bound_mean_uj_m2"]));
        if let Some(b) = best {
            if peak.is_none_or(|(_, v)| b > v) {
                peak = Some((c, b));
            }
        }
        checked += 1;
    }
    assert_eq!(checked, 5);
    // The bell curve peaks where the mapping does (60 mg/ml).
    assert_eq!(peak.map(|p| p.0), Some(60.0), "{peak:?}");
    std::fs::remove_dir_all(&out).ok();
}

/// Every group's 95% statement of a posterior run in `out` holds its truth
/// (`truth_csv`: ε_ad per file and concentration); interval groups'
/// medians are within 15%; the peak group (6.9 µJ/m², 60 mg/ml) is an
/// interval or a lower bound whose 95% lower end is at least 3 µJ/m².
fn check_posterior_groups(out: &Path, truth_csv: &Path) {
    for f in [
        "energies.csv",
        "energies_groups.csv",
        "energies.json",
        "eps_vs_concentration.png",
        "posterior_groups.png",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let truth: HashMap<String, f64> = csv::Reader::from_path(truth_csv)
        .unwrap()
        .deserialize::<HashMap<String, String>>()
        .map(|r| {
            let r = r.unwrap();
            let c: f64 = r["concentration_mg_ml"].parse().unwrap();
            (format!("{c}"), r["eps_ad_uj_m2"].parse().unwrap())
        })
        .collect();
    let num = |s: &str| s.parse::<f64>().ok();
    let mut checked = 0;
    for g in csv::Reader::from_path(out.join("energies_groups.csv"))
        .unwrap()
        .deserialize::<HashMap<String, String>>()
    {
        let g = g.unwrap();
        let c: f64 = g["concentration_mg_ml"].parse().unwrap();
        let t = truth[&format!("{c}")];
        let lo = num(&g["eps_ci95_low_uj_m2"]).unwrap_or(0.0);
        let hi = num(&g["eps_ci95_high_uj_m2"]).unwrap_or(f64::INFINITY);
        assert!(
            lo <= t && t <= hi,
            "{c} mg/ml: truth {t} outside [{lo}, {hi}]"
        );
        let kind = g["kind"].as_str();
        if kind == "interval" {
            let m = num(&g["eps_median_uj_m2"]).unwrap();
            assert!(
                (m - t).abs() <= 0.15 * t,
                "{c} mg/ml: median {m}, truth {t}"
            );
        } else {
            assert!(
                g["eps_median_uj_m2"].is_empty(),
                "{c} mg/ml: a {kind} with a median"
            );
        }
        if t > 6.0 {
            assert!(kind == "interval" || kind == "lower_bound", "{kind}");
            assert!(lo >= 3.0, "{c} mg/ml: 95% lower end {lo}");
        }
        checked += 1;
    }
    assert_eq!(checked, 5);
}

/// `rouleau ARGS…` from the crate's folder, which must succeed.
fn rouleau(args: &[&str]) {
    let status = Command::new(env!("CARGO_BIN_EXE_rouleau"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
}

/// `rouleau run DIR --out OUT --quiet EXTRA…`, which must succeed.
fn run(dir: &Path, out: &Path, extra: &[&str]) {
    let mut args = vec![
        "run",
        dir.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ];
    args.extend(extra);
    rouleau(&args);
}

/// The default method (posterior) on the shipped series, each cell's τ
/// measured from its outline in the image.
#[test]
fn posterior_run_holds_the_truth() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = std::env::temp_dir().join(format!("rouleau-run-post-{}", std::process::id()));
    run(&root.join("fixtures/dextran"), &out, &[]);
    check_posterior_groups(&out, &root.join("fixtures/dextran/truth.csv"));
    std::fs::remove_dir_all(&out).ok();
}

/// The same on a series the tests render here with another seed and τ per
/// cell across 0.58–0.67 (simulated doublets, ~15 s), τ measured.
#[test]
fn posterior_run_holds_the_truth_on_a_fresh_series() {
    let dir = std::env::temp_dir().join(format!("rouleau-fresh-{}", std::process::id()));
    // Beside the set, not inside it: the run reads every image under it.
    let out = dir.with_extension("out");
    let _ = std::fs::remove_dir_all(&dir);
    rouleau(&[
        "render",
        "--design-set",
        dir.to_str().unwrap(),
        "--seed",
        "77",
        "--tau-range",
        "0.58:0.67",
    ]);
    run(&dir, &out, &[]);
    check_posterior_groups(&out, &dir.join("truth.csv"));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::remove_dir_all(&out).ok();
}
