//! The pipeline on images drawn by code with known geometry (tests/common/draw.rs).

mod common;
use common::draw::{doublet, lone_cell, rouleau, Scene};
use rouleau::analysis::{analyze_page, AnalyzeSettings};
use rouleau::measure::ShapeClass;

const PX: f64 = 0.25;

fn merge(scenes: Vec<Scene>) -> Scene {
    Scene {
        lines: scenes.into_iter().flat_map(|s| s.lines).collect(),
    }
}

#[test]
fn sigmoid_doublet_structure_junctions_and_diameter() {
    for (k, &(a, theta)) in [(0.8f64, 0.0f64), (1.2, 0.6), (1.6, -2.2)]
        .iter()
        .enumerate()
    {
        let s = doublet("sigmoid", a, 8.0, 2.0, 6.0, 10.0).placed(theta, [10.0, 10.0], [0.0, 0.0]);
        let img = s.render(80, 80, PX, 0.15, 30.0, k as u64);
        let r = analyze_page(&img, PX, &AnalyzeSettings::default()).unwrap();
        assert_eq!(r.aggregates.len(), 1, "a={a}");
        let agg = &r.aggregates[0];
        assert_eq!(agg.cells, 2);
        assert_eq!(agg.interfaces.len(), 1);
        let z = &agg.interfaces[0].zone;
        assert_eq!(z.shape, ShapeClass::Sigmoid, "a={a}");
        // Amplitude accuracy is asserted over a sweep (below); here a loose bound.
        assert!(
            (z.amplitude_um - a).abs() <= 0.3 * a,
            "a={a} got {}",
            z.amplitude_um
        );
        // Junctions at (6,10) and (14,10) µm before rotation about (10,10).
        let (s_, c_) = theta.sin_cos();
        let truth = [
            [10.0 - 4.0 * c_, 10.0 - 4.0 * s_],
            [10.0 + 4.0 * c_, 10.0 + 4.0 * s_],
        ];
        let j = agg.interfaces[0]
            .junctions_px
            .map(|p| [p[0] * PX, p[1] * PX]);
        let d = |p: [f64; 2], q: [f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]);
        let err =
            (d(j[0], truth[0]) + d(j[1], truth[1])).min(d(j[0], truth[1]) + d(j[1], truth[0]));
        assert!(err < 1.0, "junction error {err} µm");
        assert!(
            (z.cell_diameter_um - 8.0).abs() < 1.0,
            "D = {}",
            z.cell_diameter_um
        );
    }
}

#[test]
fn bulge_doublet_fixed_amplitude_and_sagitta() {
    for (k, &a) in [0.6, 1.0, 1.5].iter().enumerate() {
        let img =
            doublet("bulge", a, 8.0, 1.5, 6.0, 10.0).render(80, 80, PX, 0.15, 30.0, 10 + k as u64);
        let r = analyze_page(&img, PX, &AnalyzeSettings::default()).unwrap();
        let z = &r.aggregates[0].interfaces[0].zone;
        assert!(z.shape.is_bulge(), "a={a} {:?}", z.shape);
        assert!(
            (z.sagitta_um - a).abs() <= 0.1 + 0.05 * a,
            "a={a} sagitta {}",
            z.sagitta_um
        );
        assert!(
            z.amplitude_min_um - 0.1 <= a && a <= z.amplitude_max_um + 0.1,
            "{z:?}"
        );
    }
}

#[test]
fn lone_cells_have_no_interface_and_rouleau_order_follows_the_chain() {
    let s = merge(vec![
        lone_cell(8.0, 1.5, 8.0, 8.0),
        rouleau(5, 2.5, 8.0, 0.6, 4.0, 22.0),
    ]);
    let img = s.render(110, 120, PX, 0.15, 20.0, 3);
    let r = analyze_page(&img, PX, &AnalyzeSettings::default()).unwrap();
    assert_eq!(
        r.aggregates.len(),
        2,
        "{:?}",
        r.aggregates.iter().map(|a| a.cells).collect::<Vec<_>>()
    );
    let lone = r
        .aggregates
        .iter()
        .find(|a| a.cells == 1)
        .expect("lone cell");
    assert!(lone.interfaces.is_empty());
    let rl = r
        .aggregates
        .iter()
        .find(|a| a.cells == 5)
        .expect("rouleau of 5");
    assert_eq!(rl.interfaces.len(), 4);
    let xs: Vec<f64> = rl
        .interfaces
        .iter()
        .map(|i| 0.5 * (i.junctions_px[0][0] + i.junctions_px[1][0]))
        .collect();
    assert!(
        xs.windows(2).all(|w| w[1] > w[0]) || xs.windows(2).all(|w| w[1] < w[0]),
        "{xs:?}"
    );
    for i in &rl.interfaces {
        assert!(
            (i.zone.sagitta_um - 0.6).abs() < 0.2,
            "{}",
            i.zone.sagitta_um
        );
    }
}

/// The required bound (error ≤ 0.1 µm + 5%) on sigmoid amplitude and bulge
/// sagitta, over amplitudes and rotations, for at least 90% of the cases.
#[test]
fn amplitude_sweep_meets_the_issue_bound() {
    let mut fails = Vec::new();
    let mut n = 0;
    for class in ["sigmoid", "bulge"] {
        for (k, a) in [0.4f64, 1.0, 1.6].into_iter().enumerate() {
            for (m, theta) in [0.0f64, 0.6, 2.0, -0.8].into_iter().enumerate() {
                let img = doublet(class, a, 8.0, 2.0, 6.0, 12.0)
                    .placed(theta, [10.0, 12.0], [0.0, 0.0])
                    .render(80, 96, PX, 0.15, 30.0, (k * 10 + m) as u64);
                let r = analyze_page(&img, PX, &AnalyzeSettings::default()).unwrap();
                n += 1;
                let Some(i) = r.aggregates.first().and_then(|a| a.interfaces.first()) else {
                    fails.push(format!("{class} {a} {theta}: no interface"));
                    continue;
                };
                let got = if class == "sigmoid" {
                    i.zone.amplitude_um
                } else {
                    i.zone.sagitta_um
                };
                if (got - a).abs() > 0.1 + 0.05 * a {
                    fails.push(format!("{class} a={a} θ={theta}: got {got:.3}"));
                }
            }
        }
    }
    assert!(
        fails.len() * 10 <= n,
        "{} of {n} outside the bound: {fails:?}",
        fails.len()
    );
}
