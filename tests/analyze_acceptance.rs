//! The image side against rendered truth on a small seeded set (rendered
//! here, scored by `rouleau::workflow::evaluate`): interfaces found and
//! false, amplitude errors, per-cell τ errors. `guard_levels` holds the
//! levels the pipeline reaches today (a regression guard);
//! `acceptance_levels` asserts the interface targets (found ≥ 97%, false
//! ≤ 3%), met on this set; `tau_acceptance_levels` the per-cell τ targets
//! (median |err| ≤ 0.008, p90 ≤ 0.015, coverage ~68%) on this set and
//! `tau_acceptance_simulated` on the shipped series of simulated doublets,
//! both met since the outlines are deblurred. The full table:
//! `examples/evaluate_image.rs`.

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
    let s = evaluate_dir(&dir).unwrap().all;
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
    // Measured on this set: 11 true interfaces, found 11, false 0, 20
    // cells with τ, |dτ| median 0.0051, p90 0.0137, coverage 80% (0.0100,
    // 0.028 and 80% before the deblurring). The margins allow one
    // interface lost and one false.
    assert!(s.truth >= 10, "{s:?}");
    assert!(s.found_rate() >= 0.90, "{s:?}");
    assert!(s.false_rate() <= 0.10, "{s:?}");
    assert!(s.tau_err.len() >= 16, "{s:?}");
    assert!(abs_quantile(&s.tau_err, 0.5) <= 0.010, "{s:?}");
    assert!(abs_quantile(&s.tau_err, 0.9) <= 0.025, "{s:?}");
    assert!(s.tau_coverage() >= 0.6, "{s:?}");
}

#[test]
fn acceptance_levels() {
    let s = scores("accept");
    assert!(s.found_rate() >= 0.97, "{s:?}");
    assert!(s.false_rate() <= 0.03, "{s:?}");
}

#[test]
fn tau_acceptance_levels() {
    let s = scores("accept_tau");
    assert!(abs_quantile(&s.tau_err, 0.5) <= 0.008, "{s:?}");
    assert!(abs_quantile(&s.tau_err, 0.9) <= 0.015, "{s:?}");
    assert!((0.55..=0.80).contains(&s.tau_coverage()), "{s:?}");
}

/// The shipped series (40 simulated doublets, `fixtures/dextran`): the
/// cells the posterior uses. Measured: |dτ| median 0.0055, p90 0.0124,
/// `tau_err` covering 81% (it states more than these errors need: one
/// method term serves parametric renders too).
#[test]
fn tau_acceptance_simulated() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures/dextran");
    let s = evaluate_dir(&dir).unwrap().all;
    eprintln!(
        "simulated: {} cells, tau p50 {:.4} p90 {:.4} coverage {:.2}",
        s.tau_err.len(),
        abs_quantile(&s.tau_err, 0.5),
        abs_quantile(&s.tau_err, 0.9),
        s.tau_coverage()
    );
    assert!(s.tau_err.len() >= 70, "{s:?}");
    assert!(abs_quantile(&s.tau_err, 0.5) <= 0.008, "{s:?}");
    assert!(abs_quantile(&s.tau_err, 0.9) <= 0.015, "{s:?}");
    assert!(s.tau_coverage() >= 0.68, "{s:?}");
}
