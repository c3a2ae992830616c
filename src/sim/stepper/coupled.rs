//! One time step of all cells at once: each cell's implicit system
//! (module `stepper`) plus the flow the other cells' forces induce on it,
//! solved together.
//!
//! Per cell i, with A_i its own factored system (and the adhesion
//! stiffness's Woodbury correction, module `coupling`, which couples the
//! cells' stiff adhering points):
//!
//! A_i z_i = b_i + [Δt Σ_{j≠i} S_ij g_j(z_j); 0],
//!
//! where g_j = −κ B X_j^{n+1} + T σ_j^{n+1} − (K (X^{n+1} − X^n))_j + f_j^n
//! is the force cell j exerts during the step and S_ij its single layer
//! evaluated on cell i's points, both on the geometry frozen at step n.
//! With P⁻¹ the cells' own solves and L z = P⁻¹[Δt S_ij g_lin(z)] the
//! response to the linear part of g, this is (I − L) z = P⁻¹ b', solved by
//! GMRES (module `gmres`, which says why not the fixed-point sweeps
//! z ← P⁻¹ b' + L z this replaced), from the sweep that uses the previous
//! step's forces as a first guess. A step whose GMRES misses its tolerance
//! within [`MAX_COUPLING_ITERATIONS`] is reported as `None` and the caller
//! retries it with a shorter step.

use super::coupling::ImplicitCoupling;
use super::gmres::gmres;
use super::{CellSystem, ExplicitForce, ForceDensity, StepOutcome};
use crate::error::{Error, Result};
use crate::sim::geometry::Curve;
use crate::sim::stokes::single_layer_eval;
use nalgebra::DVector;
use rayon::prelude::*;

/// GMRES iterations allowed per step before the step is retried shorter.
pub(crate) const MAX_COUPLING_ITERATIONS: usize = 60;

/// The coupled solve's tolerance: residual over right-hand side (the right
/// -hand side holds the positions, O(1) in the solver's units).
pub(crate) const COUPLING_TOL: f64 = 1e-11;

/// A cell's force density during a step, on the curve it was exerted from.
#[derive(Clone)]
pub(crate) struct Source {
    curve: Curve,
    force: ForceDensity,
}

/// A coupled step's solution.
pub(crate) struct CoupledStep {
    /// Each cell's X^{n+1}, σ^{n+1} and implicit force.
    pub(crate) outcomes: Vec<StepOutcome>,
    /// The forces the cells exerted (the next step's first guess).
    pub(crate) sources: Vec<Option<Source>>,
    /// GMRES iterations taken.
    pub(crate) iterations: usize,
}

/// The pieces of one step: factored systems, the adhesion coupling and
/// the known forces.
struct Step<'a> {
    curves: &'a [Curve],
    systems: Vec<CellSystem>,
    coupling: Option<ImplicitCoupling>,
    /// f^n of the extra force, per cell.
    forces: Option<Vec<ForceDensity>>,
    /// What the own solves take as given: f^n (+ K X^n with K implicit).
    given: Option<Vec<ForceDensity>>,
    step: usize,
}

/// One step of all cells (see the module header); `None` when the coupled
/// solve did not converge at this `dt`.
pub(crate) fn coupled_step(
    curves: &[Curve],
    kap: &[f64],
    dt: f64,
    lagged: &[Option<Source>],
    step: usize,
    extra: Option<&dyn ExplicitForce>,
) -> Result<Option<CoupledStep>> {
    let s = Step::new(curves, kap, dt, step, extra)?;
    let guess = s.own_solve(&s.rhs(&external_velocities(curves, lagged)))?;
    if curves.len() == 1 {
        return Ok(Some(s.finish(guess, 0)));
    }
    let known = s.given.as_ref().map(|g| s.sources_of(g.clone()));
    let b = match &known {
        Some(k) => s.own_solve(&s.rhs(&external_velocities(curves, k)))?,
        None => s.own_solve(&s.rhs(&zero_velocities(curves)))?,
    };
    let sizes: Vec<usize> = b.iter().map(|v| v.len()).collect();
    // GMRES takes a plain operator: a failed solve inside it poisons the
    // iterate with NaN, and its error is kept to be returned as it was.
    let failure: std::cell::RefCell<Option<Error>> = std::cell::RefCell::new(None);
    let apply = |v: &DVector<f64>| {
        let z = split(v, &sizes);
        match s.response(&z) {
            Ok(lz) => v - join(&lz),
            Err(e) => {
                failure.borrow_mut().get_or_insert(e);
                DVector::from_element(v.len(), f64::NAN)
            }
        }
    };
    let r = gmres(
        apply,
        &join(&b),
        join(&guess),
        COUPLING_TOL,
        MAX_COUPLING_ITERATIONS,
    );
    if let Some(e) = failure.into_inner() {
        return Err(e);
    }
    if r.x.iter().any(|v| !v.is_finite()) {
        return Err(Error::Simulation {
            step,
            cell: None,
            message: "non-finite coupled solve (blow-up)".into(),
        });
    }
    if !r.converged {
        return Ok(None);
    }
    Ok(Some(s.finish(split(&r.x, &sizes), r.iterations)))
}

impl<'a> Step<'a> {
    fn new(
        curves: &'a [Curve],
        kap: &[f64],
        dt: f64,
        step: usize,
        extra: Option<&dyn ExplicitForce>,
    ) -> Result<Self> {
        let forces = extra.map(|x| x.evaluate(curves).0);
        let systems: Vec<CellSystem> = (0..curves.len())
            .into_par_iter()
            .map(|i| CellSystem::assemble(&curves[i], kap[i], dt))
            .collect();
        let coupling = match extra.and_then(|x| x.stiffness(curves)) {
            Some(k) => Some(ImplicitCoupling::new(&systems, k, step)?),
            None => None,
        };
        let given = match (&forces, &coupling) {
            (Some(f), Some(c)) => Some(c.with_k_times_x(f, curves)),
            _ => forces.clone(),
        };
        Ok(Step {
            curves,
            systems,
            coupling,
            forces,
            given,
            step,
        })
    }

    /// Each cell's full right-hand side with the external velocities `u`.
    fn rhs(&self, u: &[ForceDensity]) -> Vec<DVector<f64>> {
        let given = self.given.as_ref();
        (0..self.systems.len())
            .map(|i| self.systems[i].rhs(&u[i], given.map(|g| &g[i])))
            .collect()
    }

    /// P⁻¹: the cells' own solves with the adhesion's Woodbury correction.
    fn own_solve(&self, rhs: &[DVector<f64>]) -> Result<Vec<DVector<f64>>> {
        let mut sols = (0..self.systems.len())
            .into_par_iter()
            .map(|i| self.systems[i].solve_rhs(&rhs[i], self.step, i))
            .collect::<Result<Vec<_>>>()?;
        if let Some(c) = &self.coupling {
            c.correct(&mut sols, self.step)?;
        }
        Ok(sols)
    }

    /// L z: the own solves' response to the flow of the linear part of the
    /// forces of `z`.
    fn response(&self, z: &[DVector<f64>]) -> Result<Vec<DVector<f64>>> {
        let mut f: Vec<ForceDensity> = self
            .systems
            .iter()
            .zip(z)
            .map(|(s, zi)| s.force_of(zi))
            .collect();
        if let Some(c) = &self.coupling {
            c.subtract_k_times_solution(&mut f, z);
        }
        let u = external_velocities(self.curves, &self.sources_of(f));
        let rhs: Vec<DVector<f64>> = self
            .systems
            .iter()
            .zip(&u)
            .map(|(s, ui)| s.velocity_rhs(ui))
            .collect();
        self.own_solve(&rhs)
    }

    fn sources_of(&self, forces: Vec<ForceDensity>) -> Vec<Option<Source>> {
        self.curves
            .iter()
            .zip(forces)
            .map(|(c, force)| {
                Some(Source {
                    curve: c.clone(),
                    force,
                })
            })
            .collect()
    }

    /// Outcomes and the forces exerted, from the solutions.
    fn finish(&self, sols: Vec<DVector<f64>>, iterations: usize) -> CoupledStep {
        let mut outcomes: Vec<StepOutcome> = self
            .systems
            .iter()
            .zip(&sols)
            .map(|(s, x)| s.outcome(x))
            .collect();
        if let Some(c) = &self.coupling {
            c.add_force_change(&mut outcomes, self.curves);
        }
        let exerted: Vec<ForceDensity> = outcomes
            .iter()
            .enumerate()
            .map(|(i, o)| match &self.forces {
                Some(f) => add(&o.force, &f[i]),
                None => o.force.clone(),
            })
            .collect();
        CoupledStep {
            sources: self.sources_of(exerted),
            outcomes,
            iterations,
        }
    }
}

fn add(a: &ForceDensity, b: &ForceDensity) -> ForceDensity {
    (
        a.0.iter().zip(&b.0).map(|(p, q)| p + q).collect(),
        a.1.iter().zip(&b.1).map(|(p, q)| p + q).collect(),
    )
}

fn zero_velocities(curves: &[Curve]) -> Vec<ForceDensity> {
    curves
        .iter()
        .map(|c| (vec![0.0; c.len()], vec![0.0; c.len()]))
        .collect()
}

/// The velocities the other cells' `sources` induce on each cell's points
/// (none from a cell without a source: before the first step).
fn external_velocities(curves: &[Curve], sources: &[Option<Source>]) -> Vec<ForceDensity> {
    (0..curves.len())
        .into_par_iter()
        .map(|i| {
            let m = curves[i].len();
            let (mut ux, mut uy) = (vec![0.0; m], vec![0.0; m]);
            for (_, src) in sources.iter().enumerate().filter(|&(j, _)| j != i) {
                let Some(src) = src else { continue };
                let (a, b) = single_layer_eval(
                    &src.curve,
                    &src.force.0,
                    &src.force.1,
                    &curves[i].x,
                    &curves[i].y,
                    1.0,
                );
                for k in 0..m {
                    ux[k] += a[k];
                    uy[k] += b[k];
                }
            }
            (ux, uy)
        })
        .collect()
}

fn split(v: &DVector<f64>, sizes: &[usize]) -> Vec<DVector<f64>> {
    let mut o = 0;
    sizes
        .iter()
        .map(|&n| {
            let part = v.rows(o, n).into_owned();
            o += n;
            part
        })
        .collect()
}

fn join(parts: &[DVector<f64>]) -> DVector<f64> {
    DVector::from_iterator(
        parts.iter().map(|p| p.len()).sum(),
        parts.iter().flat_map(|p| p.iter().copied()),
    )
}

#[cfg(test)]
mod tests {
    use super::super::Stiffness;
    use super::*;
    use crate::sim::shapes;
    use nalgebra::DMatrix;

    /// A fixed force and stiffness, to test the step's algebra alone.
    struct Fixed {
        forces: Vec<ForceDensity>,
        k: Stiffness,
    }

    impl ExplicitForce for Fixed {
        fn evaluate(&self, _: &[Curve]) -> (Vec<ForceDensity>, f64) {
            (self.forces.clone(), 0.0)
        }
        fn stiffness(&self, _: &[Curve]) -> Option<Stiffness> {
            Some(self.k.clone())
        }
    }

    /// Columns of the single layer of `src` evaluated on `dst`'s points.
    fn cross_matrix(src: &Curve, dst: &Curve) -> DMatrix<f64> {
        let n = src.len();
        let mut m = DMatrix::zeros(2 * dst.len(), 2 * n);
        for col in 0..2 * n {
            let (mut fx, mut fy) = (vec![0.0; n], vec![0.0; n]);
            if col < n {
                fx[col] = 1.0;
            } else {
                fy[col - n] = 1.0;
            }
            let (ux, uy) = single_layer_eval(src, &fx, &fy, &dst.x, &dst.y, 1.0);
            for (r, v) in ux.iter().chain(&uy).enumerate() {
                m[(r, col)] = *v;
            }
        }
        m
    }

    /// The slow, obviously right step: the joint system of both cells,
    /// self and cross single layers, membrane forces and K, all assembled
    /// densely and solved by LU.
    fn joint_dense_step(curves: &[Curve], kap: &[f64], dt: f64, x: &Fixed) -> Vec<DVector<f64>> {
        let n = curves[0].len();
        let m = 3 * n;
        let sys: Vec<CellSystem> = (0..2)
            .map(|i| CellSystem::assemble(&curves[i], kap[i], dt))
            .collect();
        let s = |i: usize, j: usize| {
            if i == j {
                sys[i].s.clone()
            } else {
                cross_matrix(&curves[j], &curves[i])
            }
        };
        // Force of a cell's unknowns: [−κ B, T] (2n × 3n), minus K on X.
        let mut force = DMatrix::zeros(4 * n, 2 * m);
        for (j, sj) in sys.iter().enumerate() {
            let mut f = DMatrix::zeros(2 * n, m);
            f.view_mut((0, 0), (2 * n, 2 * n))
                .copy_from(&(&sj.bb * (-sj.kappa)));
            f.view_mut((0, 2 * n), (2 * n, n)).copy_from(&sj.tm);
            force.view_mut((2 * n * j, m * j), (2 * n, m)).copy_from(&f);
        }
        let row = |&(c, p, a): &(usize, usize, usize)| (c, a * n + p);
        for (ci, a) in x.k.coords.iter().enumerate() {
            let (cell_i, r_i) = row(a);
            for (cj, b) in x.k.coords.iter().enumerate() {
                let (cell_j, r_j) = row(b);
                force[(2 * n * cell_i + r_i, m * cell_j + r_j)] -= x.k.matrix[(ci, cj)];
            }
        }
        // Known force: f^n + K X^n.
        let mut known = DVector::zeros(4 * n);
        for j in 0..2 {
            for k in 0..n {
                known[2 * n * j + k] = x.forces[j].0[k];
                known[2 * n * j + n + k] = x.forces[j].1[k];
            }
        }
        let xn = DVector::from_iterator(
            4 * n,
            curves.iter().flat_map(|c| c.x.iter().chain(&c.y).copied()),
        );
        for (ci, a) in x.k.coords.iter().enumerate() {
            let (cell_i, r_i) = row(a);
            for (cj, b) in x.k.coords.iter().enumerate() {
                let (cell_j, r_j) = row(b);
                known[2 * n * cell_i + r_i] += x.k.matrix[(ci, cj)] * xn[2 * n * cell_j + r_j];
            }
        }
        let mut a = DMatrix::zeros(2 * m, 2 * m);
        let mut b = DVector::zeros(2 * m);
        for i in 0..2 {
            // Identity on X, the divergence rows as in the cell's own system.
            let own = sys[i].lu.solve(&DMatrix::identity(m, m)).unwrap();
            let own = own.try_inverse().unwrap();
            a.view_mut((m * i + 2 * n, m * i), (n, m))
                .copy_from(&own.view((2 * n, 0), (n, m)));
            for r in 0..2 * n {
                a[(m * i + r, m * i + r)] += 1.0;
            }
            for k in 0..n {
                b[m * i + k] = curves[i].x[k];
                b[m * i + n + k] = curves[i].y[k];
                b[m * i + 2 * n + k] = sys[i].divx[k];
            }
            for j in 0..2 {
                let sij = s(i, j) * dt;
                let v = &sij * force.view((2 * n * j, 0), (2 * n, 2 * m));
                let mut top = a.view_mut((m * i, 0), (2 * n, 2 * m));
                top -= v;
                let kb = &sij * known.rows(2 * n * j, 2 * n);
                let mut bt = b.rows_mut(m * i, 2 * n);
                bt += kb;
            }
        }
        let z = a.lu().solve(&b).unwrap();
        (0..2).map(|i| z.rows(m * i, m).into_owned()).collect()
    }

    #[test]
    fn gmres_step_equals_the_joint_dense_solve() {
        let n = 16;
        let a = shapes::ellipse(0.7, 1.0, n).unwrap();
        let (lo, hi) = (
            a.y.iter().cloned().fold(f64::INFINITY, f64::min),
            a.y.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
        );
        let curves = vec![a.clone(), a.translated(0.05, hi - lo + 0.15)];
        let kap = [1.0, 1.4];
        // Stiff springs between facing points: top of cell 0, bottom of 1.
        let coords = vec![(0, 4, 1), (0, 4, 0), (1, 12, 1), (1, 12, 0)];
        let g = DMatrix::from_row_slice(
            4,
            4,
            &[
                1.0, 0.2, -1.0, -0.2, 0.2, 0.5, -0.2, -0.5, -1.0, -0.2, 1.0, 0.2, -0.2, -0.5, 0.2,
                0.5,
            ],
        );
        let forces: Vec<ForceDensity> = (0..2)
            .map(|i| {
                let f = |k: usize| ((k * 7 + i * 3) % 5) as f64 - 2.0;
                ((0..n).map(f).collect(), (0..n).map(|k| f(k + 1)).collect())
            })
            .collect();
        let fixed = Fixed {
            forces,
            k: Stiffness {
                coords,
                matrix: g * 300.0,
            },
        };
        let dt = 0.05;
        let want = joint_dense_step(&curves, &kap, dt, &fixed);
        let got = coupled_step(&curves, &kap, dt, &[None, None], 0, Some(&fixed))
            .unwrap()
            .expect("the coupled solve converges");
        assert!(
            got.iterations > 2,
            "the coupling must matter: {}",
            got.iterations
        );
        for i in 0..2 {
            let o = &got.outcomes[i];
            let z: Vec<f64> = o
                .curve
                .x
                .iter()
                .chain(&o.curve.y)
                .chain(&o.sigma)
                .copied()
                .collect();
            let scale = want[i].amax();
            for (r, (g, w)) in z.iter().zip(want[i].iter()).enumerate() {
                assert!((g - w).abs() < 1e-8 * scale, "cell {i} row {r}: {g} vs {w}");
            }
        }
    }
}
