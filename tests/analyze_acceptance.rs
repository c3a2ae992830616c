//! The image side against rendered truth on a small seeded set (rendered
//! here, scored by `rouleau::workflow::evaluate`): interfaces found and
//! false, amplitude errors, per-cell τ errors. `guard_levels` holds the
//! levels the pipeline reaches today (a regression guard);
//! `acceptance_levels` asserts the targets (found ≥ 97%, false ≤ 3%,
//! τ median |err| ≤ 0.008, p90 ≤ 0.015, coverage ~68%) and is ignored until
//! they are met. The full table: `examples/evaluate_image.rs`.

use rouleau::render::set::{write_set, SetSettings};
use rouleau::workflow::evaluate::{abs_quantile, evaluate_dir, Scores};
use std::path::PathBuf;

fn scores(name: &str) -> Scores {
    let dir: PathBuf =
        std::env::temp_dir().join(format!("rouleau_accept_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let settings = SetSettings {
        count: 10,
        seed: 4242,
        ..SetSettings::default()
    };
    write_set(&dir, &settings).unwrap();
    let s = evaluate_dir(&dir).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    eprintln!(
        "found {}/{}, false {}, tau p50 {:.4} p90 {:.4} coverage {:.2}",
        s.found,
        s.truth,
        s.false_found,
        abs_quantile(&s.tau_err, 0.5),
        abs_quantile(&s.tau_err, 0.9),
        s.tau_coverage()
    );
    s
}

#[test]
fn guard_levels() {
    let s = scores("guard");
    // Measured on this set: 11 true interfaces, found 9 (81.8%), false 5
    // (45.5%), 20 cells with τ, |dτ| median 0.0100, p90 0.027, coverage
    // 85% (55% without the method term of `tau_err`). The margins allow
    // one interface more lost or false.
    assert!(s.truth >= 8, "{s:?}");
    assert!(s.found_rate() >= 0.72, "{s:?}");
    assert!(s.false_rate() <= 0.55, "{s:?}");
    assert!(s.tau_err.len() >= 16, "{s:?}");
    assert!(abs_quantile(&s.tau_err, 0.5) <= 0.015, "{s:?}");
    assert!(abs_quantile(&s.tau_err, 0.9) <= 0.04, "{s:?}");
    assert!(s.tau_coverage() >= 0.6, "{s:?}");
}

#[test]
#[ignore = "acceptance levels not reached yet"]
fn acceptance_levels() {
    let s = scores("accept");
    assert!(s.found_rate() >= 0.97, "{s:?}");
    assert!(s.false_rate() <= 0.03, "{s:?}");
    assert!(abs_quantile(&s.tau_err, 0.5) <= 0.008, "{s:?}");
    assert!(abs_quantile(&s.tau_err, 0.9) <= 0.015, "{s:?}");
    assert!((0.55..=0.80).contains(&s.tau_coverage()), "{s:?}");
}
