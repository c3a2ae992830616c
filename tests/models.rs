//! The shipped parameter files equal the built-in defaults, and bad files fail clearly.

use rouleau::model::{AgentMapping, RbcModel};
use std::path::Path;

fn models() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("models").leak()
}

#[test]
fn rbc_toml_is_the_default() {
    let m = RbcModel::load(&models().join("rbc.toml")).unwrap();
    assert_eq!(m, RbcModel::default());
    // The paper's cell: R0 = 3 µm, L ≈ 23.4 µm at τ = 0.65.
    assert!((m.perimeter_um(0.65) - 23.38).abs() < 0.01);
}

#[test]
fn dextran_mapping_is_the_papers_bell() {
    let m = AgentMapping::load(&models().join("dextran70.toml")).unwrap();
    assert_eq!(m, AgentMapping::dextran70());
    let e = |c| m.eps_ad_uj_m2("text", c).unwrap();
    assert_eq!(e(0.0), 0.0);
    assert!((e(60.0) - 6.9).abs() < 1e-12);
    assert!((e(30.0) - 3.45).abs() < 1e-12);
    assert!((e(90.0) - 3.45).abs() < 1e-12, "symmetric fall");
    assert_eq!(e(150.0), 0.0);
    assert!((m.eps_ad_uj_m2("caption", 60.0).unwrap() - 22.5).abs() < 1e-12);
    assert!(m.eps_ad_uj_m2("nope", 60.0).is_err());
    assert!(m.eps_ad_uj_m2("text", -1.0).is_err());
}

#[test]
fn unknown_keys_and_bad_values_are_named() {
    let dir = std::env::temp_dir().join(format!("rouleau-models-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let base = std::fs::read_to_string(models().join("rbc.toml")).unwrap();
    let typo = dir.join("typo.toml");
    std::fs::write(&typo, base.replace("kappa_j = 4e-19", "kapa_j = 4e-19")).unwrap();
    let msg = RbcModel::load(&typo).unwrap_err().to_string();
    assert!(msg.contains("typo.toml") && msg.contains("kapa_j"), "{msg}");
    let negative = dir.join("negative.toml");
    std::fs::write(
        &negative,
        base.replace("kappa_j = 4e-19", "kappa_j = -4e-19"),
    )
    .unwrap();
    let msg = RbcModel::load(&negative).unwrap_err().to_string();
    assert!(
        msg.contains("cell.kappa_j") && msg.contains("-0.0000000000000000004"),
        "{msg}"
    );
    let tau = dir.join("tau.toml");
    std::fs::write(&tau, base.replace("tau = 0.65 ", "tau = 1.65 ")).unwrap();
    assert!(RbcModel::load(&tau)
        .unwrap_err()
        .to_string()
        .contains("cell.tau"));
    assert!(RbcModel::load(&dir.join("missing.toml")).is_err());
    std::fs::remove_dir_all(&dir).ok();
}
