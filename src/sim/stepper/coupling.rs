//! The implicit part of a stiff extra force that couples cells (the
//! Lennard-Jones adhesion): each step solves
//!
//! A_i x_i + Δt S_ii (K X^{n+1})_i = b_i + Δt S_ii (K X^n)_i  for all cells i,
//!
//! with A_i the cell's own factored system (module `stepper`) and K the
//! force's stiffness on the R point coordinates it touches. K couples the
//! cells, so the step is one linear system; K has rank ≤ R (the points near
//! a contact, a few hundred), so it is solved by the Woodbury identity
//! instead of a joint factorisation: with U = Δt Ŝ E (E picks the R
//! coordinates, Ŝ the cells' single layers) and V = K Eᵀ,
//!
//! x = y − Z (I + V Z)⁻¹ V y,  y = A⁻¹ b,  Z = A⁻¹ U,
//!
//! where A⁻¹ is block diagonal (the cells' own LU factors): R extra solves
//! and one R × R factorisation per step. Treating the cross-cell blocks
//! implicitly matters: with only a cell's own block implicit (partner
//! frozen) the stiffness damps a mode in which both membranes move together
//! (the buckling mode, whose true stiffness is ~0) by the factor 1 + Δt m k,
//! and at the steps the implicit scheme allows (m k Δt ~ 10⁵) a buckling
//! instability never grows.

use super::{CellSystem, ForceDensity, StepOutcome};
use crate::error::{Error, Result};
use crate::sim::geometry::Curve;
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

/// A stiffness K on some point coordinates: f(X + δ) ≈ f(X) − K δ.
#[derive(Debug, Clone)]
pub(crate) struct Stiffness {
    /// The coordinates K acts on: (cell, point, axis 0 = x / 1 = y).
    pub(crate) coords: Vec<(usize, usize, usize)>,
    /// K on those coordinates (R × R, force density per displacement, in
    /// the solver's units).
    pub(crate) matrix: DMatrix<f64>,
}

/// The Woodbury correction of one step (see the module header).
pub(super) struct ImplicitCoupling {
    /// Per coordinate: (cell, row of the cell's [x; y] block).
    rows: Vec<(usize, usize)>,
    k: DMatrix<f64>,
    /// Per coordinate c: A_cell⁻¹ [Δt S e_row; 0].
    z: Vec<DVector<f64>>,
    cap: nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>,
}

impl ImplicitCoupling {
    /// The correction for the factored `systems` of this step.
    pub(super) fn new(systems: &[CellSystem], k: Stiffness, step: usize) -> Result<Self> {
        let rows: Vec<(usize, usize)> = k
            .coords
            .iter()
            .map(|&(c, p, a)| (c, a * systems[c].n + p))
            .collect();
        let z: Vec<DVector<f64>> = rows
            .par_iter()
            .map(|&(c, r)| {
                let sys = &systems[c];
                let mut b = DVector::zeros(3 * sys.n);
                for i in 0..2 * sys.n {
                    b[i] = sys.dt * sys.s[(i, r)];
                }
                sys.solve_rhs(&b, step, c)
            })
            .collect::<Result<_>>()?;
        let m = rows.len();
        // Eᵀ Z is block diagonal by cell: column c of Z lives in its own cell.
        let mut etz = DMatrix::zeros(m, m);
        for (c, zc) in z.iter().enumerate() {
            for (r, &(cell, row)) in rows.iter().enumerate() {
                if cell == rows[c].0 {
                    etz[(r, c)] = zc[row];
                }
            }
        }
        let cap = (DMatrix::identity(m, m) + &k.matrix * etz).lu();
        Ok(ImplicitCoupling {
            rows,
            k: k.matrix,
            z,
            cap,
        })
    }

    fn gather(&self, value: impl Fn(usize, usize) -> f64) -> DVector<f64> {
        DVector::from_iterator(self.rows.len(), self.rows.iter().map(|&(c, r)| value(c, r)))
    }

    /// f + K X: the known part of the implicit force.
    pub(super) fn with_k_times_x(&self, f: &[ForceDensity], curves: &[Curve]) -> Vec<ForceDensity> {
        let kx = &self.k * self.gather(|c, r| coordinate(&curves[c], r));
        let mut out = f.to_vec();
        for (&(c, r), v) in self.rows.iter().zip(kx.iter()) {
            add_at(&mut out[c], r, *v);
        }
        out
    }

    /// Turn the cells' own solutions y into the coupled solution x.
    pub(super) fn correct(&self, sols: &mut [DVector<f64>], step: usize) -> Result<()> {
        let vy = &self.k * self.gather(|c, r| sols[c][r]);
        let w = self.cap.solve(&vy).ok_or_else(|| Error::Simulation {
            step,
            cell: None,
            message: "singular adhesion coupling (capacitance matrix)".into(),
        })?;
        for ((&(c, _), zc), wc) in self.rows.iter().zip(&self.z).zip(w.iter()) {
            sols[c].axpy(-wc, zc, 1.0);
        }
        Ok(())
    }

    /// Add the implicit part −K (X^{n+1} − X^n) to the solves' forces.
    pub(super) fn add_force_change(&self, out: &mut [StepOutcome], curves: &[Curve]) {
        let d = self.gather(|c, r| coordinate(&out[c].curve, r) - coordinate(&curves[c], r));
        let mut forces: Vec<ForceDensity> = out
            .iter_mut()
            .map(|o| std::mem::take(&mut o.force))
            .collect();
        self.subtract_k_times(&mut forces, d);
        for (o, f) in out.iter_mut().zip(forces) {
            o.force = f;
        }
    }

    /// Subtract K x from the forces, for solutions `sols` (the [x; y; σ]
    /// of each cell): the linear part of the implicit force, for the
    /// coupled step's operator.
    pub(super) fn subtract_k_times_solution(
        &self,
        forces: &mut [ForceDensity],
        sols: &[DVector<f64>],
    ) {
        self.subtract_k_times(forces, self.gather(|c, r| sols[c][r]));
    }

    fn subtract_k_times(&self, forces: &mut [ForceDensity], x: DVector<f64>) {
        let kx = &self.k * x;
        for (&(c, r), v) in self.rows.iter().zip(kx.iter()) {
            add_at(&mut forces[c], r, -v);
        }
    }
}

/// Row r of a cell's [x; y] block.
fn coordinate(c: &Curve, r: usize) -> f64 {
    let n = c.len();
    if r < n {
        c.x[r]
    } else {
        c.y[r - n]
    }
}

fn add_at(f: &mut ForceDensity, r: usize, v: f64) {
    let n = f.0.len();
    if r < n {
        f.0[r] += v;
    } else {
        f.1[r - n] += v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::shapes;

    /// The Woodbury step against the slow, obviously right one: the joint
    /// system blockdiag(A_i) + Δt Ŝ E K Eᵀ assembled densely and solved.
    #[test]
    fn woodbury_step_equals_the_joint_dense_solve() {
        let (n, dt) = (16, 0.05);
        let a = shapes::ellipse(0.8, 1.0, n).unwrap();
        let b = a.translated(0.3, 2.5);
        let sys = [
            CellSystem::assemble(&a, 1.0, dt),
            CellSystem::assemble(&b, 1.3, dt),
        ];
        let coords = vec![
            (0, 3, 1),
            (0, 4, 1),
            (0, 4, 0),
            (1, 10, 1),
            (1, 11, 1),
            (1, 11, 0),
        ];
        let r = coords.len();
        let g = DMatrix::from_fn(r, r, |i, j| ((i * 7 + j * 3) % 5) as f64 - 2.0);
        let k = Stiffness {
            coords,
            matrix: &g * g.transpose(),
        };
        let coupling = ImplicitCoupling::new(&sys, k.clone(), 0).unwrap();
        let rhs: Vec<DVector<f64>> = (0..2)
            .map(|i| DVector::from_fn(3 * n, |j, _| ((j * 13 + i * 5) % 11) as f64 / 11.0))
            .collect();
        let mut sols: Vec<DVector<f64>> = (0..2)
            .map(|i| sys[i].solve_rhs(&rhs[i], 0, i).unwrap())
            .collect();
        coupling.correct(&mut sols, 0).unwrap();

        let m = 3 * n;
        let mut joint = DMatrix::zeros(2 * m, 2 * m);
        for (i, s) in sys.iter().enumerate() {
            let inv = s.lu.solve(&DMatrix::identity(m, m)).unwrap();
            let ai = inv.try_inverse().unwrap();
            joint.view_mut((m * i, m * i), (m, m)).copy_from(&ai);
        }
        let row = |&(c, p, a): &(usize, usize, usize)| (c, a * n + p);
        for (ci, x) in k.coords.iter().enumerate() {
            let (cell_i, row_i) = row(x);
            for (cj, y) in k.coords.iter().enumerate() {
                let (cell_j, row_j) = row(y);
                for q in 0..2 * n {
                    joint[(m * cell_i + q, m * cell_j + row_j)] +=
                        dt * sys[cell_i].s[(q, row_i)] * k.matrix[(ci, cj)];
                }
            }
        }
        let b_all = DVector::from_iterator(2 * m, rhs.iter().flat_map(|v| v.iter().copied()));
        let x = joint.lu().solve(&b_all).unwrap();
        let scale = x.amax();
        for i in 0..2 {
            for j in 0..m {
                let d = (sols[i][j] - x[m * i + j]).abs();
                assert!(
                    d < 1e-8 * scale,
                    "cell {i} row {j}: {} vs {}",
                    sols[i][j],
                    x[m * i + j]
                );
            }
        }
        // And the coupling is not negligible here.
        let own = sys[0].solve_rhs(&rhs[0], 0, 0).unwrap();
        assert!((&own - &sols[0]).amax() > 1e-3 * scale);
    }
}
