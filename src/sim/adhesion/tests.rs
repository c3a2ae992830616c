use super::*;
use crate::model::D0Reading;

fn params(eps_ad_uj: f64) -> LjParams {
    LjParams::from_eps_ad(eps_ad_uj * 1e-6, 489e-9, D0Reading::ZeroForce).unwrap()
}

/// Energy per length of two straight parallel membranes at distance `d`
/// with the term's quadrature: vertex spacing `h` on one, `h/f` on the
/// upsampled partner (vertices aligned; both directions are equal).
fn line_line(lj: &SwitchedLj, d: f64, h: f64, f: usize) -> f64 {
    let hp = h / f as f64;
    let kmax = (lj.r_cut / hp).ceil() as i64 + 1;
    (-kmax..=kmax)
        .map(|k| {
            let x = k as f64 * hp;
            hp * lj.eval((x * x + d * d).sqrt()).0
        })
        .sum()
}

#[test]
fn flat_membranes_have_eps_ad_and_zero_force_at_d0() {
    let p = params(3.0);
    let q = AdhesionQuadrature::default();
    // SI units: energies per length in J/m.
    let lj = SwitchedLj::new(&p, &q, 1.0, 1.0);
    let d0 = 489e-9;
    // N = 128 at R0 = 3 µm and tau = 0.65: h = 23.4 µm / 128 = 183 nm.
    let h = 2.0 * std::f64::consts::PI * 3e-6 / 0.65f64.sqrt() / 128.0;
    let e = line_line(&lj, d0, h, q.upsample);
    assert!(
        (e / p.eps_ad() + 1.0).abs() < 1e-3,
        "E/eps_ad = {}",
        e / p.eps_ad()
    );
    let dd = 1e-12;
    let force = -(line_line(&lj, d0 + dd, h, q.upsample) - line_line(&lj, d0 - dd, h, q.upsample))
        / (2.0 * dd);
    // Force scale: eps_ad / sigma (the well's slope scale).
    let scale = p.eps_ad() / p.sigma;
    assert!(
        (force / scale).abs() < 1e-3,
        "force/scale = {}",
        force / scale
    );
}

#[test]
fn force_converges_with_upsampling() {
    // Closer than d0 (the repulsive side, where the integrand is sharpest) and at d0.
    let p = params(3.0);
    let lj = SwitchedLj::new(&p, &AdhesionQuadrature::default(), 1.0, 1.0);
    let h = 183e-9;
    let force = |d: f64, f: usize| {
        let dd = 1e-12;
        -(line_line(&lj, d + dd, h, f) - line_line(&lj, d - dd, h, f)) / (2.0 * dd)
    };
    let exact = force(0.42e-6, 64);
    let errs: Vec<f64> = [1, 2, 4, 8]
        .iter()
        .map(|&f| ((force(0.42e-6, f) - exact) / exact).abs())
        .collect();
    // Spectral convergence: each doubling gains a lot; f = 4 is below 1e-6.
    assert!(errs[0] > 1e-3, "{errs:?}");
    assert!(errs[1] < 0.1 * errs[0] && errs[2] < 1e-6, "{errs:?}");
}

fn ellipse_pts(a: f64, b: f64, cx: f64, cy: f64, n: usize, phase: f64) -> Vec<[f64; 2]> {
    (0..n)
        .map(|k| {
            let t = 2.0 * std::f64::consts::PI * k as f64 / n as f64 + phase;
            [cx + a * t.cos(), cy + b * t.sin()]
        })
        .collect()
}

#[test]
fn gradient_and_hessian_match_finite_differences() {
    // Nondimensional units: lengths in µm.
    let lj = SwitchedLj {
        epsilon: 3.0,
        sigma: 0.46,
        r_switch: 2.3,
        r_cut: 2.76,
    };
    let pos = vec![
        ellipse_pts(3.0, 1.2, 0.0, 0.0, 16, 0.0),
        ellipse_pts(2.8, 1.1, 0.3, 2.9, 12, 0.2),
    ];
    let term = LjAdhesion::new(lj, 3, &[1.1, 1.0]);
    let np = 2 * (16 + 12);
    let mut g: Vec<Vec<[f64; 2]>> = pos.iter().map(|p| vec![[0.0; 2]; p.len()]).collect();
    let mut h = DMatrix::zeros(np, np);
    let e = term.evaluate(&pos, Some(&mut g), Some(&mut h));
    assert!(e < 0.0, "{e}");
    let flat_idx = |i: usize| {
        if i < 32 {
            (0, i / 2, i % 2)
        } else {
            (1, (i - 32) / 2, i % 2)
        }
    };
    let step = 1e-6;
    for i in 0..np {
        let (c, k, xy) = flat_idx(i);
        let mut pp = pos.clone();
        let mut pm = pos.clone();
        pp[c][k][xy] += step;
        pm[c][k][xy] -= step;
        let fd = (term.evaluate(&pp, None, None) - term.evaluate(&pm, None, None)) / (2.0 * step);
        assert!(
            (fd - g[c][k][xy]).abs() < 1e-6 * (1.0 + fd.abs()),
            "grad {i}: {fd} vs {}",
            g[c][k][xy]
        );
        let mut gp: Vec<Vec<[f64; 2]>> = pos.iter().map(|p| vec![[0.0; 2]; p.len()]).collect();
        let mut gm = gp.clone();
        term.evaluate(&pp, Some(&mut gp), None);
        term.evaluate(&pm, Some(&mut gm), None);
        for j in 0..np {
            let (c2, k2, xy2) = flat_idx(j);
            let fd = (gp[c2][k2][xy2] - gm[c2][k2][xy2]) / (2.0 * step);
            assert!(
                (fd - h[(j, i)]).abs() < 1e-5 * (1.0 + fd.abs()),
                "hess ({j},{i}): {fd} vs {}",
                h[(j, i)]
            );
        }
    }
}

#[test]
fn far_cells_cost_nothing() {
    let lj = SwitchedLj {
        epsilon: 3.0,
        sigma: 0.46,
        r_switch: 2.3,
        r_cut: 2.76,
    };
    let pos = vec![
        ellipse_pts(3.0, 1.2, 0.0, 0.0, 16, 0.0),
        ellipse_pts(3.0, 1.2, 0.0, 20.0, 16, 0.0),
    ];
    let term = LjAdhesion::new(lj, 4, &[1.0, 1.0]);
    assert!(term.near_pairs(&pos).is_empty());
    assert_eq!(term.evaluate(&pos, None, None), 0.0);
}

#[test]
fn force_density_is_attractive_between_separated_cells() {
    let p = params(2.0);
    let q = AdhesionQuadrature::default();
    let n = 64;
    let a: Vec<[f64; 2]> = ellipse_pts(3.6e-6, 1.6e-6, 0.0, 0.0, n, 0.0);
    let b: Vec<[f64; 2]> = ellipse_pts(3.6e-6, 1.6e-6, 0.0, 3.8e-6, n, 0.0);
    let curves: Vec<Curve> = [a, b]
        .iter()
        .map(|c| {
            Curve::new(
                c.iter().map(|v| v[0]).collect(),
                c.iter().map(|v| v[1]).collect(),
            )
        })
        .collect();
    let f = adhesion_force_density(&curves, &p, &q);
    // The top of cell 0 (vertex n/4) is pulled up, the bottom of cell 1 down.
    assert!(f[0][n / 4][1] > 0.0 && f[1][3 * n / 4][1] < 0.0);
    assert!(adhesion_energy(&curves, &p, &q) < 0.0);
    assert!(lj_time_step(2e-6, 489e-9, 1e-3, 1.8e-7).is_finite());
}

/// The pair loop's fast form (one root, one division) is the plain one.
#[test]
fn eval_r2_matches_eval() {
    let lj = SwitchedLj::new(&params(3.0), &AdhesionQuadrature::default(), 1e-6, 4e-13);
    for k in 0..400 {
        let r = lj.sigma * (0.8 + 5.5 * k as f64 / 400.0);
        let (rr, inv_r, f0, f1, f2) = lj.eval_r2(r * r);
        let (g0, g1, g2) = lj.eval(r);
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-13 * b.abs().max(1e-300);
        assert!(close(rr, r) && close(inv_r, 1.0 / r), "r {r}");
        assert!(
            close(f0, g0) && close(f1, g1) && close(f2, g2),
            "r {r}: {f0} {f1} {f2} vs {g0} {g1} {g2}"
        );
    }
}

/// The energy-only form (no root inside the switch start) is the plain φ.
#[test]
fn energy_r2_matches_eval() {
    let lj = SwitchedLj::new(&params(3.0), &AdhesionQuadrature::default(), 1e-6, 4e-13);
    for k in 0..400 {
        let r = lj.sigma * (0.8 + 5.5 * k as f64 / 400.0);
        let (g0, _, _) = lj.eval(r);
        let f0 = lj.energy_r2(r * r);
        assert!(
            (f0 - g0).abs() <= 1e-13 * g0.abs().max(1e-300),
            "r {r}: {f0} vs {g0}"
        );
    }
    assert_eq!(lj.energy_r2(lj.r_cut * lj.r_cut * 1.01), 0.0);
}

/// The energy-only pair loop visits the derivative loop's pairs in its
/// order: the same energy.
#[test]
fn energy_only_evaluation_matches_the_derivative_one() {
    let lj = SwitchedLj {
        epsilon: 3.0,
        sigma: 0.46,
        r_switch: 2.3,
        r_cut: 2.76,
    };
    let pos = vec![
        ellipse_pts(3.0, 1.2, 0.0, 0.0, 64, 0.0),
        ellipse_pts(2.8, 1.1, 0.3, 2.9, 48, 0.2),
        ellipse_pts(3.0, 1.2, 0.5, 5.6, 64, 0.1),
    ];
    let term = LjAdhesion::new(lj, 4, &[0.3, 0.35, 0.3]);
    let mut g: Vec<Vec<[f64; 2]>> = pos.iter().map(|p| vec![[0.0; 2]; p.len()]).collect();
    let np = 2 * (64 + 48 + 64);
    let mut h = DMatrix::zeros(np, np);
    let e_d = term.evaluate(&pos, Some(&mut g), Some(&mut h));
    let e = term.evaluate(&pos, None, None);
    assert!(e < 0.0);
    assert!((e - e_d).abs() <= 1e-14 * e.abs(), "{e} vs {e_d}");
}
