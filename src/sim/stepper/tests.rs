use super::*;
use crate::sim::equilibrium::{relax_free_cell_to, FastOptions};
use crate::sim::shapes;

const R0: f64 = 3e-6;
const KAPPA: f64 = 4e-19;
const MU: f64 = 1e-3;

#[test]
fn circle_is_stationary() {
    let t: Vec<f64> = (0..64).map(|j| 2.0 * PI * j as f64 / 64.0).collect();
    let circle = Curve::new(
        t.iter().map(|t| R0 * t.cos()).collect(),
        t.iter().map(|t| R0 * t.sin()).collect(),
    );
    let nd = circle.scaled(1.0 / R0);
    let zero = (vec![0.0; 64], vec![0.0; 64]);
    let next = CellSystem::assemble(&nd, 1.0, 1.0)
        .solve(&zero, 0, 0)
        .unwrap();
    let next = next.curve;
    let umax = (0..64)
        .map(|k| (next.x[k] - nd.x[k]).hypot(next.y[k] - nd.y[k]))
        .fold(0.0, f64::max);
    // Velocity scale of a unit-curvature bending force: κ/(µR0²) = 1 here;
    // the 3N system's condition number is ~N⁴, so round-off is ~1e-11.
    assert!(umax < 1e-9, "circle moved by {umax}");
}

/// e(τ) by Stokes relaxation vs the fast path (0.1%) vs shooting on the
/// shape equation (0.5%, at the initial curve's own τ, which differs from
/// the requested one by the N = 64 resolution of the ellipse).
#[test]
fn ellipse_relaxes_like_fast_path() {
    use crate::sim::equilibrium::tests::{guess_from, shooting_reference};
    for &tau in &[0.4, 0.5, 0.65, 0.8, 0.95] {
        let n = 64;
        let init = shapes::ellipse(tau, R0, n).unwrap();
        let t0 = std::time::Instant::now();
        let run = relax_stokes(
            std::slice::from_ref(&init),
            &[KAPPA],
            MU,
            &StokesOptions::default(),
            None,
        )
        .unwrap();
        let wall = t0.elapsed().as_secs_f64();
        let e_stokes = run.curves[0].reduced_bending_energy();
        let (l, a) = (init.perimeter(), init.area());
        let fast = relax_free_cell_to(&init, l, a, 0, &FastOptions::default()).unwrap();
        eprintln!(
            "tau {tau}: stokes e {e_stokes:.6} fast {:.6} steps {} rejected {} t {:.3e} s drift {:.1e}/{:.1e} corr {:.1e} wall {wall:.2}s: {}",
            fast.reduced_energy(),
            run.steps,
            run.rejected_steps,
            run.time_s,
            run.area_drift,
            run.perimeter_drift,
            run.max_step_correction,
            run.stop_reason
        );
        assert!(run.converged, "{}", run.stop_reason);
        assert!((e_stokes - fast.reduced_energy()).abs() < 1e-4 * e_stokes);
        let e_ref = shooting_reference(init.reduced_area(), guess_from(&run.curves[0]));
        eprintln!("  shooting reference {e_ref:.6}");
        assert!((e_stokes - e_ref).abs() < 1e-5 * e_ref);
        assert!(run.area_drift < 1e-6 && run.perimeter_drift < 1e-6);
        let h = &run.energy_history;
        for w in h.windows(2) {
            assert!(
                w[1].1 <= w[0].1 * (1.0 + 1e-12),
                "energy rose at t = {}: {} → {}",
                w[1].0,
                w[0].1,
                w[1].1
            );
        }
    }
}

#[test]
fn two_free_cells_relax_independently() {
    let (tau, n) = (0.65, 64);
    let one = shapes::ellipse(tau, R0, n).unwrap();
    // Long axes along x, side by side along y, 1 µm surface gap.
    let b = one.bounds();
    let half = 0.5 * (b[3] - b[2]);
    let pair = [
        one.translated(0.0, -(half + 0.5e-6)),
        one.translated(0.0, half + 0.5e-6),
    ];
    let single = relax_stokes(
        std::slice::from_ref(&one),
        &[KAPPA],
        MU,
        &StokesOptions::default(),
        None,
    )
    .unwrap();
    let run = relax_stokes(&pair, &[KAPPA, KAPPA], MU, &StokesOptions::default(), None).unwrap();
    assert!(run.converged, "{}", run.stop_reason);
    let e1 = single.curves[0].reduced_bending_energy();
    for c in &run.curves {
        let e = c.reduced_bending_energy();
        assert!((e - e1).abs() < 1e-4 * e1, "{e} vs {e1}");
    }
    // No spurious attraction: the gap stays open (hydrodynamics may shift the cells a little).
    let (lo, hi) = (run.curves[0].bounds(), run.curves[1].bounds());
    let gap = hi[2] - lo[3];
    eprintln!("gap {gap:e} (start 1e-6), e {e1}, steps {}", run.steps);
    assert!(gap > 0.5e-6, "gap closed to {gap}");
}
#[test]
fn blow_up_is_reported_with_the_step() {
    let mut c = shapes::ellipse(0.8, R0, 32).unwrap();
    c.x[5] = f64::NAN;
    match relax_stokes(&[c], &[KAPPA], MU, &StokesOptions::default(), None) {
        Err(Error::Simulation { step, message, .. }) => {
            assert_eq!(step, 0);
            assert!(
                message.contains("NaN") || message.contains("non-finite"),
                "{message}"
            );
        }
        other => panic!("expected a simulation error, got {other:?}"),
    }
}

#[test]
fn step_limit_is_reported_as_not_converged() {
    let c = shapes::ellipse(0.65, R0, 32).unwrap();
    let opts = StokesOptions {
        max_steps: 5,
        ..Default::default()
    };
    let run = relax_stokes(&[c], &[KAPPA], MU, &opts, None).unwrap();
    assert!(!run.converged);
    assert!(
        matches!(
            run.stop_reason,
            crate::sim::stop::StopReason::StepLimit { .. }
        ),
        "{}",
        run.stop_reason
    );
}

/// A uniform pressure on the membrane (f = −p n) moves no fluid (∮G·n ds = 0),
/// so an explicit extra force of that kind leaves the relaxation unchanged;
/// its energy p·S is constant at fixed area.
struct Pressure(f64);

impl ExplicitForce for Pressure {
    fn evaluate(&self, curves: &[Curve]) -> (Vec<ForceDensity>, f64) {
        let f = curves
            .iter()
            .map(|c| {
                let g = c.geometry();
                (
                    g.nx.iter().map(|v| -self.0 * v).collect(),
                    g.ny.iter().map(|v| -self.0 * v).collect(),
                )
            })
            .collect();
        (f, self.0 * curves.iter().map(|c| c.area()).sum::<f64>())
    }
}

#[test]
fn explicit_pressure_does_not_change_the_relaxation() {
    let init = shapes::ellipse(0.8, R0, 32).unwrap();
    let one = std::slice::from_ref(&init);
    let plain = relax_stokes(one, &[KAPPA], MU, &StokesOptions::default(), None).unwrap();
    let p = Pressure(5.0);
    let with =
        relax_stokes_with_force(one, &[KAPPA], MU, &StokesOptions::default(), None, Some(&p))
            .unwrap();
    assert!(with.converged, "{}", with.stop_reason);
    let (a, b) = (
        plain.curves[0].reduced_bending_energy(),
        with.curves[0].reduced_bending_energy(),
    );
    assert!((a - b).abs() < 1e-8 * a, "{a} vs {b}");
}

/// A uniform force density F e_x on a circle of radius R0 translates it at
/// u = R(½ − ln R)F/(2µ) (the k = 0 eigenvalue of the single layer, see
/// `stokes`), i.e. F/4 in the solver's units (R = 1); note the 2D Stokes
/// paradox: with a net force the log depends on the length unit, which
/// cancels only when the forces on all cells sum to zero (as adhesion's do).
struct Push(f64);

impl ExplicitForce for Push {
    fn evaluate(&self, curves: &[Curve]) -> (Vec<ForceDensity>, f64) {
        let f = curves
            .iter()
            .map(|c| (vec![self.0; c.len()], vec![0.0; c.len()]))
            .collect();
        (f, 0.0)
    }
}

#[test]
fn explicit_uniform_force_translates_a_circle() {
    let t: Vec<f64> = (0..32).map(|j| 2.0 * PI * j as f64 / 32.0).collect();
    let circle = Curve::new(
        t.iter().map(|t| R0 * t.cos()).collect(),
        t.iter().map(|t| R0 * t.sin()).collect(),
    );
    let opts = StokesOptions {
        max_steps: 5,
        ..Default::default()
    };
    let run =
        relax_stokes_with_force(&[circle], &[KAPPA], MU, &opts, None, Some(&Push(0.01))).unwrap();
    let t_nd = run.time_s / (MU * R0.powi(3) / KAPPA);
    let moved = run.curves[0].centroid()[0] / R0;
    assert!(
        (moved - 0.01 / 4.0 * t_nd).abs() < 1e-6 * moved.abs().max(1e-12) + 1e-12,
        "{moved} vs {}",
        0.0025 * t_nd
    );
    assert!(moved > 0.0);
}
