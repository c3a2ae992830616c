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

/// τ = 0.65/0.65: flat at ε_ad = 1.0, S-shaped of order 1 µm well above the
/// threshold (sweep: threshold between 1.5 and 2.0 µJ/m²; the analytical
/// model's ε_c = 3.31 µJ/m² with κ∮C², 1.65 with κ_B/2∮c²).
#[test]
fn tau_065_is_flat_below_and_buckled_above_threshold() {
    let m = RbcModel::default();
    let low = relax_aggregate(&m, &params(&[0.65], 1.0)).unwrap();
    assert!(low.interfaces[0].zone.flat && low.interfaces[0].zone.amplitude_um < 0.05);
    let high = relax_aggregate(&m, &params(&[0.65], 3.0)).unwrap();
    let f = &high.interfaces[0];
    assert!(
        !f.zone.flat && f.zone.amplitude_um > 0.5 && f.zone.amplitude_um < 1.5,
        "{f:?}"
    );
    assert!(high.converged, "{}", high.stop_reason);
    assert!(
        high.area_drift < 1e-6 && high.perimeter_drift < 1e-6,
        "{} {}",
        high.area_drift,
        high.perimeter_drift
    );
}

/// The threshold is lower for τ = 0.60 than 0.65: at ε_ad = 1.5 the 0.60
/// doublet is buckled, the 0.65 one flat.
#[test]
fn threshold_order() {
    let m = RbcModel::default();
    let a = relax_aggregate(&m, &params(&[0.60], 1.5)).unwrap();
    let b = relax_aggregate(&m, &params(&[0.65], 1.5)).unwrap();
    assert!(!a.interfaces[0].zone.flat && b.interfaces[0].zone.flat);
}

/// The two-level start (N/2 first) and the direct solve from the paper's
/// start reach the same buckled equilibrium: energy to 1e-5, amplitude to
/// 2% (neighbouring discrete minima of the N = 128 polygons differ by that).
#[test]
fn two_level_start_reaches_the_direct_equilibrium() {
    let model = RbcModel::default();
    let two = relax_aggregate(&model, &params(&[0.65], 3.0)).unwrap();
    let direct = relax_aggregate(
        &model,
        &AggregateParams {
            two_level: false,
            ..params(&[0.65], 3.0)
        },
    )
    .unwrap();
    assert!(two.converged && direct.converged);
    assert!(
        matches!(
            two.stop_reason,
            crate::sim::stop::StopReason::FromCoarse {
                n: 128,
                coarse_n: 64,
                ..
            }
        ),
        "{}",
        two.stop_reason
    );
    let de = ((two.energy_j_m - direct.energy_j_m) / direct.energy_j_m).abs();
    assert!(de < 1e-5, "energy {de:e}");
    let (a2, a1) = (
        two.interfaces[0].zone.amplitude_um,
        direct.interfaces[0].zone.amplitude_um,
    );
    assert!(a1 > 0.5, "buckled: {a1}");
    assert!((a2 - a1).abs() < 0.02 * a1, "amplitude {a2} vs {a1}");
    assert_eq!(
        two.interfaces[0].zone.shape,
        direct.interfaces[0].zone.shape
    );
}

/// The buckled doublet (τ 0.65/0.65, 3 µJ/m²) at N = 128 and N = 256: the
/// required bounds (energy 0.5%, amplitude 2%; measured 0.02% and 0.2%),
/// the same class; and the N = 128 result bit-identical on 1 and 2 threads.
#[test]
fn buckled_doublet_is_converged_in_n_and_independent_of_threads() {
    let model = RbcModel::default();
    let at = |n: usize| {
        relax_aggregate(
            &model,
            &AggregateParams {
                n,
                ..params(&[0.65], 3.0)
            },
        )
        .unwrap()
    };
    let (a, b) = (at(128), at(256));
    assert!(a.converged && b.converged);
    let (ia, ib) = (&a.interfaces[0], &b.interfaces[0]);
    assert_eq!(ia.zone.shape, crate::measure::ShapeClass::Sigmoid);
    assert_eq!(ia.zone.shape, ib.zone.shape);
    let de = (a.energy_j_m - b.energy_j_m).abs() / b.energy_j_m.abs();
    assert!(de < 5e-3, "E {} vs {}", a.energy_j_m, b.energy_j_m);
    let da = (ia.zone.amplitude_um - ib.zone.amplitude_um).abs() / ib.zone.amplitude_um;
    assert!(
        da < 0.02,
        "A {} vs {}",
        ia.zone.amplitude_um,
        ib.zone.amplitude_um
    );
    let on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| at(128))
    };
    let (one, two) = (on(1), on(2));
    assert_eq!(one.energy_j_m.to_bits(), two.energy_j_m.to_bits());
    assert_eq!(one.curves, two.curves);
    assert_eq!(one.energy_j_m.to_bits(), a.energy_j_m.to_bits());
}
