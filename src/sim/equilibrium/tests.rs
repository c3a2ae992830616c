//! Fast path against an independent reference: shooting on the 2D shape
//! equation κ(c_ss + c³/2) − σc + p = 0 (first variation of E_B + σL − pS
//! under an outward normal displacement, with the sign conventions of
//! `geometry`) for shapes symmetric about both axes.
use super::*;
use crate::sim::shapes;

/// State along the quarter contour from the x-axis tip (s = 0, ψ = π/2) to
/// the y-axis (s = L/4, ψ = π), L = 1, κ = 1:
/// [ψ, c, c_s, ξ = x − x(0), y, ∫ξ sinψ ds, ∫c² ds].
fn rhs(u: &[f64; 7], sigma: f64, p: f64) -> [f64; 7] {
    let (psi, c, cs, xi) = (u[0], u[1], u[2], u[3]);
    [
        c,
        cs,
        sigma * c - p - 0.5 * c * c * c,
        psi.cos(),
        psi.sin(),
        xi * psi.sin(),
        c * c,
    ]
}

/// Integrate the quarter by RK4; return [ψ(L/4) − π, c_s(L/4), τ − τ_target] and e.
fn shoot(q: [f64; 3], tau: f64) -> ([f64; 3], f64) {
    let steps = 4000;
    let h = 0.25 / steps as f64;
    let mut u = [PI / 2.0, q[0], 0.0, 0.0, 0.0, 0.0, 0.0];
    let add = |u: &[f64; 7], k: &[f64; 7], w: f64| {
        let mut o = *u;
        for i in 0..7 {
            o[i] += w * k[i];
        }
        o
    };
    for _ in 0..steps {
        let k1 = rhs(&u, q[1], q[2]);
        let k2 = rhs(&add(&u, &k1, h / 2.0), q[1], q[2]);
        let k3 = rhs(&add(&u, &k2, h / 2.0), q[1], q[2]);
        let k4 = rhs(&add(&u, &k3, h), q[1], q[2]);
        for i in 0..7 {
            u[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
    // Quadrant area ∫x dy with x = ξ − ξ(L/4), so that the end lies on the y-axis.
    let area_q = u[5] - u[3] * u[4];
    ([u[0] - PI, u[2], 16.0 * PI * area_q - tau], 2.0 * u[6])
}

/// Newton on the three shooting unknowns (c(0), σ, p) with a
/// finite-difference Jacobian. Returns e = E_B L/κ.
pub(crate) fn shooting_reference(tau: f64, guess: [f64; 3]) -> f64 {
    let mut q = guess;
    for _ in 0..40 {
        let (r, _) = shoot(q, tau);
        if r.iter().all(|v| v.abs() < 1e-11) {
            break;
        }
        let mut jac = nalgebra::Matrix3::zeros();
        for j in 0..3 {
            let d = 1e-6 * (1.0 + q[j].abs());
            let mut qp = q;
            qp[j] += d;
            let (rp, _) = shoot(qp, tau);
            for i in 0..3 {
                jac[(i, j)] = (rp[i] - r[i]) / d;
            }
        }
        let dq = jac
            .lu()
            .solve(&nalgebra::Vector3::new(-r[0], -r[1], -r[2]))
            .expect("shooting Jacobian");
        for j in 0..3 {
            q[j] += dq[j];
        }
    }
    let (r, e) = shoot(q, tau);
    assert!(
        r.iter().all(|v| v.abs() < 1e-8),
        "shooting did not converge at tau {tau}: {r:?}"
    );
    e
}

/// Initial guess for the shooting from a shape: c at the x-axis tip, and σ, p
/// by least squares of the shape equation on its spectral curvature.
pub(crate) fn guess_from(curve: &Curve) -> [f64; 3] {
    let l = curve.perimeter();
    let c = curve.scaled(1.0 / l);
    let sp = crate::sim::geometry::Spectral::new(c.len());
    let g = c.geometry_with(&sp);
    let cs = c.arclength_derivative(&sp, &g, &g.curvature);
    let css = c.arclength_derivative(&sp, &g, &cs);
    // css + c³/2 = σ c − p
    let (mut a11, mut a12, mut a22, mut b1, mut b2) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for i in 0..c.len() {
        let (k, r) = (g.curvature[i], css[i] + 0.5 * g.curvature[i].powi(3));
        a11 += k * k;
        a12 -= k;
        a22 += 1.0;
        b1 += k * r;
        b2 -= r;
    }
    let det = a11 * a22 - a12 * a12;
    let sigma = (b1 * a22 - a12 * b2) / det;
    let p = (a11 * b2 - a12 * b1) / det;
    let itip = (0..c.len())
        .max_by(|&a, &b| c.x[a].total_cmp(&c.x[b]))
        .unwrap();
    [g.curvature[itip], sigma, p]
}

fn fast(tau: f64, n: usize) -> FastCell {
    let init = shapes::ellipse(tau, 3e-6, n).unwrap();
    let (l, a) = (2.0 * PI * 3e-6 / tau.sqrt(), PI * 9e-12);
    let r = relax_free_cell_to(&init, l, a, 0, &FastOptions::default()).unwrap();
    assert!(r.converged, "tau {tau}: {}", r.stop_reason);
    r
}

#[test]
fn free_cell_matches_shooting_reference() {
    for &tau in &[0.4, 0.5, 0.65, 0.8, 0.95] {
        let f = fast(tau, 128);
        let e_ref = shooting_reference(tau, guess_from(&f.curve));
        let e = f.reduced_energy();
        eprintln!(
            "tau {tau}: fast e = {e:.6} (polygon {:.6}, spectral {:.6}) reference {e_ref:.6} [{} it]",
            f.reduced_energy_polygon, f.curve.reduced_bending_energy(), f.iterations
        );
        assert!(
            (e - e_ref).abs() < 1e-4 * e_ref,
            "tau {tau}: {e} vs {e_ref}"
        );
        assert!((f.area - PI * 9e-12).abs() < 1e-9 * PI * 9e-12);
    }
}

#[test]
fn energy_tends_to_circle() {
    // Near the circle e − 2π² is linear in 1 − τ: extrapolate to τ = 1.
    let e99 = fast(0.99, 64).reduced_energy();
    let e995 = fast(0.995, 64).reduced_energy();
    let circle = 2.0 * PI * PI;
    let limit = 2.0 * e995 - e99;
    eprintln!("e(0.99) {e99} e(0.995) {e995} limit {limit}");
    assert!(e99 > e995 && e995 > circle);
    assert!((limit - circle).abs() < 1e-3 * circle, "{limit}");
}

#[test]
fn n_convergence_at_065() {
    let e128 = fast(0.65, 128).reduced_energy();
    let e256 = fast(0.65, 256).reduced_energy();
    eprintln!("e128 {e128} e256 {e256}");
    assert!((e128 - e256).abs() < 1e-4 * e256);
}

/// Weak anisotropic springs pulling every vertex of cell i towards the
/// anchor a_i (nondimensional ½k((x − a_x)²/2 + (y − a_y)²)): binds the free
/// translations and rotations of a coupled run (cells long along x).
struct Tether(f64, Vec<[f64; 2]>);

impl PositionTerm for Tether {
    fn evaluate(
        &self,
        pos: &[Vec<[f64; 2]>],
        mut grad: Option<&mut [Vec<[f64; 2]>]>,
        mut hess: Option<&mut nalgebra::DMatrix<f64>>,
    ) -> f64 {
        let mut e = 0.0;
        let mut idx = 0;
        for (i, cell) in pos.iter().enumerate() {
            for (k, q) in cell.iter().enumerate() {
                let p = [q[0] - self.1[i][0], q[1] - self.1[i][1]];
                e += 0.5 * self.0 * (0.5 * p[0] * p[0] + p[1] * p[1]);
                if let Some(g) = grad.as_deref_mut() {
                    g[i][k][0] += 0.5 * self.0 * p[0];
                    g[i][k][1] += self.0 * p[1];
                }
                if let Some(h) = hess.as_deref_mut() {
                    h[(idx, idx)] += 0.5 * self.0;
                    h[(idx + 1, idx + 1)] += self.0;
                }
                idx += 2;
            }
        }
        e
    }
}

/// The coupled driver (global gauge, free translations, pulled-back terms)
/// with a vanishingly weak tether reproduces the free-cell energies.
#[test]
fn coupled_cells_with_weak_tether_match_free_cells() {
    let (l, a) = (2.0 * PI * 3e-6 / 0.65_f64.sqrt(), PI * 9e-12);
    let base = shapes::ellipse(0.65, 3e-6, 64).unwrap();
    let cells: Vec<CellTarget> = [-4e-6, 4e-6]
        .iter()
        .map(|&dy| CellTarget {
            initial: base.translated(0.0, dy),
            perimeter: l,
            area: a,
            kappa: 4e-19,
        })
        .collect();
    // Cell 1 has to travel 4 µm to its anchor (cell 0 is held by the gauge).
    let anchors = vec![[0.0, 0.0], [0.0, 0.0]];
    let tether = Tether(1e-4, anchors);
    let r = relax_cells(
        &cells,
        vec![Box::new(tether)],
        3e-6,
        4e-19,
        &SqpOptions::default(),
    )
    .unwrap();
    assert!(r.solver.converged, "{}", r.solver.stop_reason);
    let free = relax_free_cell_to(
        &base,
        l,
        a,
        0,
        &FastOptions {
            extrapolate: false,
            ..Default::default()
        },
    )
    .unwrap();
    for e in &r.bending_energy {
        let e_red = e * l / 4e-19;
        assert!(
            (e_red - free.reduced_energy_polygon).abs() < 1e-4 * e_red,
            "{e_red} vs {}",
            free.reduced_energy_polygon
        );
    }
}
