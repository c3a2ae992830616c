//! The Stokes path with Lennard-Jones adhesion (`sim::aggregate::stokes`)
//! against the fast path (an independent method: direct constrained
//! minimisation of the polygon energy) and against the physics: no
//! aggregation without adhesion, a contact at the LJ distance, area and
//! perimeter conserved, the same buckled equilibrium.
//!
//! The two discretisations (spectral curve vs polygon) differ by ~0.7% in
//! energy at N = 64 and 0.15% at N = 128. Runs from the paper's start to
//! a buckled contact take 20–200 s at N = 128 (README), too long for a
//! test: the tests start from the fast path's equilibria.

use rouleau::measure::ShapeClass;
use rouleau::model::RbcModel;
use rouleau::sim::aggregate::stokes::relax_aggregate_stokes;
use rouleau::sim::aggregate::{relax_aggregate, AggregateParams};
use rouleau::sim::simulate::contours;
use rouleau::sim::stepper::StokesOptions;

fn params(eps: f64) -> AggregateParams {
    AggregateParams {
        tau: vec![0.65],
        n: 64,
        eps_ad_uj_m2: eps,
        two_level: false,
        ..Default::default()
    }
}

fn stokes_options() -> StokesOptions {
    StokesOptions {
        max_steps: 3000,
        ..Default::default()
    }
}

/// The fast path's buckled equilibrium is a Stokes equilibrium: started
/// there, the Stokes path stays (energy, amplitude, class).
#[test]
fn stokes_keeps_the_fast_paths_buckled_equilibrium() {
    // N = 128 here: at N = 64 the spectral and polygon equilibria differ
    // enough that the Stokes path needs thousands of (small) steps between them.
    let model = RbcModel::default();
    let at_128 = AggregateParams {
        n: 128,
        ..params(3.0)
    };
    let fast = relax_aggregate(&model, &at_128).unwrap();
    assert_eq!(fast.interfaces[0].zone.shape, ShapeClass::Sigmoid);
    let p = AggregateParams {
        contours: Some(contours(&fast.curves)),
        ..at_128
    };
    let stokes = relax_aggregate_stokes(&model, &p, &stokes_options(), None).unwrap();
    let s = &stokes.result;
    assert!(s.converged, "{}", s.stop_reason);
    assert!(s.area_drift < 1e-6 && s.perimeter_drift < 1e-6);
    let (a, b) = (&s.interfaces[0], &fast.interfaces[0]);
    assert_eq!(a.zone.shape, b.zone.shape);
    assert!(
        (a.zone.amplitude_um - b.zone.amplitude_um).abs() < 0.1 * b.zone.amplitude_um,
        "A {} vs fast {}",
        a.zone.amplitude_um,
        b.zone.amplitude_um
    );
    assert!(
        (a.gap_um - b.gap_um).abs() < 0.02,
        "gap {} vs {}",
        a.gap_um,
        b.gap_um
    );
    let rel = (s.energy_j_m - fast.energy_j_m).abs() / fast.energy_j_m.abs();
    assert!(
        rel < 0.012,
        "E {} vs fast {}",
        s.energy_j_m,
        fast.energy_j_m
    );
}

/// The cells' mutual flow solved with each step (GMRES, `stepper::coupled`):
/// at τ 0.50/0.65, 1.16 µJ/m² (the paper's male-female case, Fig. 4 a1),
/// started from the fast path's equilibrium, the Stokes run stays there
/// and comes to rest by the velocity criterion within a few steps and
/// without rejected ones. (With the fixed-point sweeps this replaced: 129
/// steps, 120 rejected, a residual drift max|u| ~ 10⁻², stopped only by
/// the energy-stationarity criterion.)
#[test]
fn stokes_rests_at_the_fast_male_female_equilibrium() {
    let model = RbcModel::default();
    let p = AggregateParams {
        tau: vec![0.5, 0.65],
        n: 128,
        eps_ad_uj_m2: 1.16,
        ..Default::default()
    };
    let fast = relax_aggregate(&model, &p).unwrap();
    assert_eq!(fast.interfaces[0].zone.shape, ShapeClass::MaleFemale);
    let from_fast = AggregateParams {
        contours: Some(contours(&fast.curves)),
        ..p
    };
    let stokes = relax_aggregate_stokes(&model, &from_fast, &stokes_options(), None).unwrap();
    let (s, run) = (&stokes.result, &stokes.run);
    assert!(s.converged, "{}", s.stop_reason);
    assert!(
        matches!(
            s.stop_reason,
            rouleau::sim::stop::StopReason::Settled { .. }
        ),
        "{}",
        s.stop_reason
    );
    assert!(
        run.steps <= 60 && run.rejected_steps <= 2,
        "{} steps, {} rejected",
        run.steps,
        run.rejected_steps
    );
    assert!(run.coupling_iterations > 0);
    let (a, b) = (&s.interfaces[0], &fast.interfaces[0]);
    assert_eq!(a.zone.shape, b.zone.shape);
    assert!(
        (a.zone.amplitude_um - b.zone.amplitude_um).abs() < 0.05 * b.zone.amplitude_um,
        "A {} vs {}",
        a.zone.amplitude_um,
        b.zone.amplitude_um
    );
    let rel = (s.energy_j_m - fast.energy_j_m).abs() / fast.energy_j_m.abs();
    assert!(
        rel < 0.005,
        "E {} vs fast {}",
        s.energy_j_m,
        fast.energy_j_m
    );
}

/// From the paper's start (600 nm apart) the cells close to the LJ
/// distance within a few hundred steps into the fast path's contact
/// (adhesion energy, contact length), the energy never rises by more than
/// the area/perimeter correction's ~1e-3 of E_B per step, area and
/// perimeter are kept.
#[test]
fn stokes_doublet_closes_to_the_lj_distance() {
    let model = RbcModel::default();
    let p = params(3.0);
    let opts = StokesOptions {
        max_steps: 300,
        ..Default::default()
    };
    let stokes = relax_aggregate_stokes(&model, &p, &opts, None).unwrap();
    let s = &stokes.result;
    assert!(s.area_drift < 1e-6 && s.perimeter_drift < 1e-6);
    let fast = relax_aggregate(&model, &p).unwrap();
    let gap = s.interfaces[0].gap_um;
    assert!((gap - fast.interfaces[0].gap_um).abs() < 0.03, "gap {gap}");
    // The contact has formed: the adhesion energy and contact length of
    // the fast path's equilibrium (its own buckling still to come).
    let (adh, adh_fast) = (s.adhesion_energy_j_m, fast.adhesion_energy_j_m);
    assert!(
        (adh - adh_fast).abs() < 0.05 * adh_fast.abs(),
        "E_adh {adh} vs {adh_fast}"
    );
    let (lc, lc_fast) = (
        s.interfaces[0].zone.contact_length_um,
        fast.interfaces[0].zone.contact_length_um,
    );
    assert!((lc - lc_fast).abs() < 0.5, "contact {lc} vs {lc_fast} um");
    let h = &stokes.run.energy_history;
    let e_b = s.bending_energy_j_m;
    let worst_rise = h
        .windows(2)
        .map(|w| w[1].1 - w[0].1)
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(worst_rise <= 2e-3 * e_b, "rise {worst_rise} vs E_B {e_b}");
}

#[test]
fn stokes_doublet_without_adhesion_does_not_aggregate() {
    let model = RbcModel::default();
    let p = params(0.0);
    let s = relax_aggregate_stokes(&model, &p, &stokes_options(), None).unwrap();
    assert!(s.result.converged, "{}", s.result.stop_reason);
    assert_eq!(s.result.adhesion_energy_j_m, 0.0);
    // The cells stay apart: placed 600 nm apart, they never come closer.
    let (a, b) = (&s.result.curves[0], &s.result.curves[1]);
    let mut closest = f64::INFINITY;
    for k in 0..a.len() {
        for j in 0..b.len() {
            closest = closest.min((a.x[k] - b.x[j]).hypot(a.y[k] - b.y[j]));
        }
    }
    assert!(closest > 0.59e-6, "closest approach {closest} m");
}

/// Cells, the coupling's columns and the sweeps run in parallel; the
/// result must not depend on the thread count (a 3-cell rouleau, 20 steps).
#[test]
fn stokes_aggregate_is_identical_across_thread_counts() {
    let model = RbcModel::default();
    let p = AggregateParams {
        cells: 3,
        n: 32,
        ..params(3.0)
    };
    let opts = StokesOptions {
        max_steps: 20,
        ..Default::default()
    };
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| relax_aggregate_stokes(&model, &p, &opts, None).unwrap())
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a.run.steps, b.run.steps);
    for (c, d) in a.result.curves.iter().zip(&b.result.curves) {
        assert_eq!(c.x, d.x);
        assert_eq!(c.y, d.y);
    }
    assert_eq!(a.result.energy_j_m, b.result.energy_j_m);
}
