use super::*;

fn params(tau: &[f64], eps: f64) -> AggregateParams {
    AggregateParams {
        tau: tau.to_vec(),
        eps_ad_uj_m2: eps,
        ..Default::default()
    }
}

#[test]
fn doublet_adheres_at_gap_d0() {
    let t = std::time::Instant::now();
    let r = relax_aggregate(&RbcModel::default(), &params(&[0.65], 1.0)).unwrap();
    eprintln!(
        "{:.2}s {:?} {:e} {} {:?}",
        t.elapsed().as_secs_f64(),
        r.stop_reason,
        r.energy_j_m,
        r.iterations,
        r.interfaces
    );
    assert!(r.converged, "{}", r.stop_reason);
    assert!(
        r.area_drift < 1e-6 && r.perimeter_drift < 1e-6,
        "{} {}",
        r.area_drift,
        r.perimeter_drift
    );
    assert_eq!(r.interfaces.len(), 1);
    let gap = r.interfaces[0].gap_um;
    // The mean over the whole contact (cut-off 1 µm) includes the rims; the
    // flat core sits at d0 = 0.489 µm.
    assert!(gap > 0.45 && gap < 0.56, "gap {gap}");
    assert!(r.adhesion_energy_j_m < 0.0);
}

#[test]
fn no_adhesion_no_aggregation() {
    let r = relax_aggregate(&RbcModel::default(), &params(&[0.65], 0.0)).unwrap();
    assert!(r.converged, "{}", r.stop_reason);
    assert_eq!(r.adhesion_energy_j_m, 0.0);
    let c = &r.curves;
    let gap = c[1].bounds()[2] - c[0].bounds()[3];
    assert!(gap > 0.55e-6, "gap {gap}");
}
