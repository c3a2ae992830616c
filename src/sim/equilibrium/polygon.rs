//! Cells as equilateral polygons parametrised by their side angles, the
//! variables of the fast equilibrium path.
//!
//! Cell i has N_i sides of fixed length h_i = L_i/N_i and side angles θ_k
//! (edge e_k = h(cos θ_k, sin θ_k)), plus a base point T_i: vertex
//! X_k = T + Σ_{j<k} e_j. Perimeter and point spacing are exact by
//! construction; closure Σe_k = 0, the area and gauges are constraints.
//! Besides the rigid motions, an equilateral polygon has one soft mode of
//! its own: sliding all vertices along the curve changes the energy only by
//! a discretisation-small amount, which leaves the reduced Hessian nearly
//! singular (and the Newton iteration in its expensive negative-curvature
//! branch). It is pinned by a "slide" constraint per cell: vertex 0 stays on
//! the ray from the vertex mean M = (1/N)Σ X_k fixed at the start,
//! (X_0 − M) × u = 0. Translations are fixed, where wanted, through M.
//! Discrete bending energy (the discrete elastica; second-order accurate):
//! E_B = κ/(2h) Σ_k φ_k², φ_k = θ_k − θ_{k−1} (the turning angle at vertex
//! k; φ_0 carries the +2π of a counter-clockwise loop).
//!
//! Variables of an [`Assembly`] are stacked per cell as [θ_0 … θ_{N−1}, T_x, T_y].
//! Interactions between cells ([`PositionTerm`], e.g. the Lennard-Jones
//! adhesion) are written in vertex positions; the assembly
//! pulls their gradient and Hessian back to angles by the chain rule
//! ∂X_k/∂θ_j = e_j^⊥ (j < k), ∂²X_k/∂θ_j² = −e_j, ∂X_k/∂T = I, in O(n²).
//!
//! Everything here is nondimensional: lengths in a unit ℓ and energies in a
//! unit κ_ref chosen by the caller (the free-cell driver uses ℓ = L, κ_ref = κ_B).

use super::sqp::ConstrainedProblem;
use nalgebra::{DMatrix, DVector};
use std::f64::consts::PI;

/// One cell of an [`Assembly`].
#[derive(Debug, Clone)]
pub(crate) struct PolygonCell {
    /// Number of sides N.
    pub(crate) n: usize,
    /// Side length h = L/N (units of ℓ).
    pub(crate) side: f64,
    /// Target enclosed area (units of ℓ²).
    pub(crate) area_target: f64,
    /// Bending rigidity in units of κ_ref.
    pub(crate) kappa: f64,
    /// When set, the vertex mean (1/N)Σ X_k is held here (translation gauge).
    pub(crate) fixed_centre: Option<[f64; 2]>,
}

/// How the rotation symmetry is removed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Gauge {
    /// Each cell's mean side angle is fixed (right for non-interacting cells).
    PerCell,
    /// Only the mean side angle over all cells is fixed (interacting cells).
    Global,
}

/// An interaction energy written in vertex positions.
pub(crate) trait PositionTerm: Send + Sync {
    /// Energy of the vertex positions `pos[cell][k]`; when given, add ∂E/∂X
    /// to `grad[cell][k]` and the Hessian to `hess`, indexed by
    /// [`Assembly::position_index`].
    fn evaluate(
        &self,
        pos: &[Vec<[f64; 2]>],
        grad: Option<&mut [Vec<[f64; 2]>]>,
        hess: Option<&mut DMatrix<f64>>,
    ) -> f64;

    /// The pairs of cells (i, j) whose Hessian blocks this term may write
    /// at `pos`, besides the diagonal blocks; `None`: any. The pull-back
    /// reads and clears only those blocks, so a term must not write others.
    fn coupled_pairs(&self, _pos: &[Vec<[f64; 2]>]) -> Option<Vec<(usize, usize)>> {
        None
    }
}

/// Several polygon cells, their constraints and interaction terms.
pub(crate) struct Assembly {
    /// The cells.
    pub(crate) cells: Vec<PolygonCell>,
    /// Rotation gauge.
    pub(crate) gauge: Gauge,
    /// Target mean angle(s) of the gauge: one per cell (PerCell) or one (Global).
    pub(crate) gauge_targets: Vec<f64>,
    /// Interaction terms.
    pub(crate) terms: Vec<Box<dyn PositionTerm>>,
    /// Per cell: the unit ray direction u of the slide constraint.
    pub(crate) rays: Vec<[f64; 2]>,
    pub(super) var_offset: Vec<usize>,
    pub(super) pos_offset: Vec<usize>,
    /// The position-space Hessian's buffers, kept zero between evaluations.
    pub(super) scratch: std::sync::Mutex<super::pullback::PullScratch>,
}

impl Assembly {
    /// An assembly; the gauge targets are taken from `x0` (see [`Assembly::gauge_from`]).
    pub(crate) fn new(cells: Vec<PolygonCell>, gauge: Gauge) -> Self {
        let mut var_offset = Vec::new();
        let mut pos_offset = Vec::new();
        let (mut v, mut p) = (0, 0);
        for c in &cells {
            var_offset.push(v);
            pos_offset.push(p);
            v += c.n + 2;
            p += 2 * c.n;
        }
        let ng = if gauge == Gauge::PerCell {
            cells.len()
        } else {
            1
        };
        let ncells = cells.len();
        Assembly {
            cells,
            gauge,
            gauge_targets: vec![0.0; ng],
            terms: Vec::new(),
            rays: vec![[1.0, 0.0]; ncells],
            var_offset,
            pos_offset,
            scratch: Default::default(),
        }
    }

    /// Set the gauge targets (mean angles, slide rays) from the state `x`.
    pub(crate) fn gauge_from(&mut self, x: &[f64]) {
        self.gauge_targets = self.gauge_values(x);
        for i in 0..self.cells.len() {
            let d = self.slide_vector(x, i);
            let norm = d[0].hypot(d[1]);
            self.rays[i] = if norm > 0.0 {
                [d[0] / norm, d[1] / norm]
            } else {
                [1.0, 0.0]
            };
        }
    }

    /// X_0 − M = −Σ_j w_j e_j with w_j = (N − 1 − j)/N.
    fn slide_vector(&self, x: &[f64], i: usize) -> [f64; 2] {
        let c = &self.cells[i];
        let mut d = [0.0, 0.0];
        for (j, t) in self.angles(x, i).iter().enumerate() {
            let w = (c.n - 1 - j) as f64 / c.n as f64;
            d[0] -= w * c.side * t.cos();
            d[1] -= w * c.side * t.sin();
        }
        d
    }

    /// The vertex mean M of cell `i`.
    pub(crate) fn vertex_mean(&self, x: &[f64], i: usize) -> [f64; 2] {
        let d = self.slide_vector(x, i);
        let t = self.base(x, i);
        [t[0] - d[0], t[1] - d[1]]
    }

    /// Total number of position coordinates.
    pub(crate) fn n_positions(&self) -> usize {
        self.cells.iter().map(|c| 2 * c.n).sum()
    }

    pub(super) fn angles<'a>(&self, x: &'a [f64], i: usize) -> &'a [f64] {
        &x[self.var_offset[i]..self.var_offset[i] + self.cells[i].n]
    }

    fn base(&self, x: &[f64], i: usize) -> [f64; 2] {
        let o = self.var_offset[i] + self.cells[i].n;
        [x[o], x[o + 1]]
    }

    /// Vertex positions of every cell.
    pub(crate) fn positions(&self, x: &[f64]) -> Vec<Vec<[f64; 2]>> {
        (0..self.cells.len())
            .map(|i| self.cell_positions(x, i))
            .collect()
    }

    fn cell_positions(&self, x: &[f64], i: usize) -> Vec<[f64; 2]> {
        let h = self.cells[i].side;
        let mut p = self.base(x, i);
        self.angles(x, i)
            .iter()
            .map(|&t| {
                let out = p;
                p[0] += h * t.cos();
                p[1] += h * t.sin();
                out
            })
            .collect()
    }

    fn gauge_values(&self, x: &[f64]) -> Vec<f64> {
        let means: Vec<(f64, usize)> = (0..self.cells.len())
            .map(|i| (self.angles(x, i).iter().sum::<f64>(), self.cells[i].n))
            .collect();
        match self.gauge {
            Gauge::PerCell => means.iter().map(|(s, n)| s / *n as f64).collect(),
            Gauge::Global => {
                let (s, n) = means.iter().fold((0.0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
                vec![s / n as f64]
            }
        }
    }

    /// Discrete bending energy of cell `i` (units of κ_ref).
    pub(crate) fn bending_energy(&self, x: &[f64], i: usize) -> f64 {
        let c = &self.cells[i];
        let th = self.angles(x, i);
        let s: f64 = (0..c.n).map(|k| turning(th, k).powi(2)).sum();
        0.5 * c.kappa * s / c.side
    }

    /// Signed area of cell `i`'s polygon (from its own vertices, closure not assumed).
    pub(crate) fn area(&self, x: &[f64], i: usize) -> f64 {
        let c = &self.cells[i];
        let th = self.angles(x, i);
        let mut p = [0.0, 0.0];
        let mut a = 0.0;
        for &t in th {
            let e = [c.side * t.cos(), c.side * t.sin()];
            a += p[0] * e[1] - p[1] * e[0];
            p[0] += e[0];
            p[1] += e[1];
        }
        0.5 * a
    }

    fn constraints_per_cell(&self, i: usize) -> usize {
        4 + usize::from(self.gauge == Gauge::PerCell)
            + if self.cells[i].fixed_centre.is_some() {
                2
            } else {
                0
            }
    }
}

/// Turning angle at vertex k (between sides k−1 and k).
fn turning(th: &[f64], k: usize) -> f64 {
    let n = th.len();
    if k == 0 {
        th[0] - th[n - 1] + 2.0 * PI
    } else {
        th[k] - th[k - 1]
    }
}

impl ConstrainedProblem for Assembly {
    fn dim(&self) -> usize {
        self.cells.iter().map(|c| c.n + 2).sum()
    }

    fn n_constraints(&self) -> usize {
        let per: usize = (0..self.cells.len())
            .map(|i| self.constraints_per_cell(i))
            .sum();
        per + usize::from(self.gauge == Gauge::Global)
    }

    fn value(&self, x: &[f64]) -> f64 {
        let mut e: f64 = (0..self.cells.len())
            .map(|i| self.bending_energy(x, i))
            .sum();
        if !self.terms.is_empty() {
            let pos = self.positions(x);
            e += self
                .terms
                .iter()
                .map(|t| t.evaluate(&pos, None, None))
                .sum::<f64>();
        }
        e
    }

    fn derivatives(&self, x: &[f64], grad: &mut DVector<f64>, hess: &mut DMatrix<f64>) -> f64 {
        grad.fill(0.0);
        let mut e = 0.0;
        for (i, c) in self.cells.iter().enumerate() {
            let th = self.angles(x, i);
            let o = self.var_offset[i];
            let w = c.kappa / c.side;
            for k in 0..c.n {
                let kp = (k + 1) % c.n;
                let km = (k + c.n - 1) % c.n;
                grad[o + k] = w * (turning(th, k) - turning(th, kp));
                hess[(o + k, o + k)] += 2.0 * w;
                hess[(o + k, o + kp)] -= w;
                hess[(o + k, o + km)] -= w;
            }
            e += self.bending_energy(x, i);
        }
        if !self.terms.is_empty() {
            let pos = self.positions(x);
            let mut gpos: Vec<Vec<[f64; 2]>> =
                pos.iter().map(|p| vec![[0.0; 2]; p.len()]).collect();
            e += self.position_terms(x, &pos, &mut gpos, grad, hess);
        }
        e
    }

    fn constraints(&self, x: &[f64]) -> DVector<f64> {
        let mut c = Vec::with_capacity(self.n_constraints());
        let g = self.gauge_values(x);
        for (i, cell) in self.cells.iter().enumerate() {
            let th = self.angles(x, i);
            c.push(cell.side * th.iter().map(|t| t.cos()).sum::<f64>());
            c.push(cell.side * th.iter().map(|t| t.sin()).sum::<f64>());
            c.push(self.area(x, i) - cell.area_target);
            let d = self.slide_vector(x, i);
            let u = self.rays[i];
            c.push(d[0] * u[1] - d[1] * u[0]);
            if self.gauge == Gauge::PerCell {
                c.push(g[i] - self.gauge_targets[i]);
            }
            if let Some(b) = cell.fixed_centre {
                let m = self.vertex_mean(x, i);
                c.push(m[0] - b[0]);
                c.push(m[1] - b[1]);
            }
        }
        if self.gauge == Gauge::Global {
            c.push(g[0] - self.gauge_targets[0]);
        }
        DVector::from_vec(c)
    }

    fn constraint_jacobian_t(&self, x: &[f64]) -> DMatrix<f64> {
        let mut jt = DMatrix::zeros(self.dim(), self.n_constraints());
        let ntot: usize = self.cells.iter().map(|c| c.n).sum();
        let mut col = 0;
        for (i, cell) in self.cells.iter().enumerate() {
            let th = self.angles(x, i);
            let o = self.var_offset[i];
            let h = cell.side;
            let (p, e) = partial_sums(th, h);
            for k in 0..cell.n {
                jt[(o + k, col)] = -h * th[k].sin();
                jt[(o + k, col + 1)] = h * th[k].cos();
                // ∂A/∂θ_m = ½ e_m·(P_m + P_{m+1} − P_N)
                let w = [
                    p[k][0] + p[k + 1][0] - p[cell.n][0],
                    p[k][1] + p[k + 1][1] - p[cell.n][1],
                ];
                jt[(o + k, col + 2)] = 0.5 * (e[k][0] * w[0] + e[k][1] * w[1]);
            }
            let u = self.rays[i];
            for j in 0..cell.n {
                let w = (cell.n - 1 - j) as f64 / cell.n as f64 * h;
                let (sj, cj) = th[j].sin_cos();
                jt[(o + j, col + 3)] = w * (sj * u[1] + cj * u[0]);
            }
            col += 4;
            if self.gauge == Gauge::PerCell {
                for k in 0..cell.n {
                    jt[(o + k, col)] = 1.0 / cell.n as f64;
                }
                col += 1;
            }
            if cell.fixed_centre.is_some() {
                for j in 0..cell.n {
                    let w = (cell.n - 1 - j) as f64 / cell.n as f64 * h;
                    let (sj, cj) = th[j].sin_cos();
                    jt[(o + j, col)] = -w * sj;
                    jt[(o + j, col + 1)] = w * cj;
                }
                jt[(o + cell.n, col)] = 1.0;
                jt[(o + cell.n + 1, col + 1)] = 1.0;
                col += 2;
            }
        }
        if self.gauge == Gauge::Global {
            for (i, cell) in self.cells.iter().enumerate() {
                for k in 0..cell.n {
                    jt[(self.var_offset[i] + k, col)] = 1.0 / ntot as f64;
                }
            }
        }
        jt
    }

    /// Cells are blocks: closure, area, slide and centre constraints are
    /// per cell; the global rotation gauge is the one coupling constraint.
    fn blocks(&self) -> Option<super::sqp::BlockStructure> {
        let mut cons = Vec::new();
        let mut k = 0;
        for i in 0..self.cells.len() {
            let m = self.constraints_per_cell(i);
            cons.push(k..k + m);
            k += m;
        }
        Some(super::sqp::BlockStructure {
            vars: (0..self.cells.len()).map(|i| self.var_range(i)).collect(),
            cons,
            global: usize::from(self.gauge == Gauge::Global),
        })
    }

    fn add_constraint_hessians(&self, x: &[f64], lambda: &[f64], hess: &mut DMatrix<f64>) {
        let mut col = 0;
        for (i, cell) in self.cells.iter().enumerate() {
            let th = self.angles(x, i);
            let o = self.var_offset[i];
            let h = cell.side;
            let (lx, ly, la) = (lambda[col], lambda[col + 1], lambda[col + 2]);
            let (p, e) = partial_sums(th, h);
            let sc: Vec<(f64, f64)> = th.iter().map(|t| t.sin_cos()).collect();
            let w = 0.5 * la * h * h;
            for m in 0..cell.n {
                let (sm, cm) = sc[m];
                hess[(o + m, o + m)] += -lx * h * cm - ly * h * sm;
                // diagonal of the area Hessian: ½ e_m^⊥·(P_m + P_{m+1} − P_N)
                let q = [
                    p[m][0] + p[m + 1][0] - p[cell.n][0],
                    p[m][1] + p[m + 1][1] - p[cell.n][1],
                ];
                hess[(o + m, o + m)] += 0.5 * la * (-e[m][1] * q[0] + e[m][0] * q[1]);
                for nn in 0..m {
                    // n < m: (h²/2) sin(θ_m − θ_n)
                    let (sn, cn) = sc[nn];
                    let v = w * (sm * cn - cm * sn);
                    hess[(o + m, o + nn)] += v;
                    hess[(o + nn, o + m)] += v;
                }
            }
            // slide: ∂²g/∂θ_j² = w_j h (cos θ_j u_y − sin θ_j u_x)
            let ls = lambda[col + 3];
            let u = self.rays[i];
            let nc = if self.gauge == Gauge::PerCell {
                col + 5
            } else {
                col + 4
            };
            for j in 0..cell.n {
                let w = (cell.n - 1 - j) as f64 / cell.n as f64 * h;
                let (sj, cj) = sc[j];
                let mut v = ls * w * (cj * u[1] - sj * u[0]);
                if cell.fixed_centre.is_some() {
                    v += lambda[nc] * (-w * cj) + lambda[nc + 1] * (-w * sj);
                }
                hess[(o + j, o + j)] += v;
            }
            col += self.constraints_per_cell(i);
        }
    }
}

/// Partial sums P_k = Σ_{j<k} e_j (k = 0..=N) and the edges e_k.
fn partial_sums(th: &[f64], h: f64) -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
    let e: Vec<[f64; 2]> = th.iter().map(|t| [h * t.cos(), h * t.sin()]).collect();
    let mut p = Vec::with_capacity(th.len() + 1);
    let mut acc = [0.0, 0.0];
    p.push(acc);
    for ek in &e {
        acc[0] += ek[0];
        acc[1] += ek[1];
        p.push(acc);
    }
    (p, e)
}

/// Side angles (unwrapped, counter-clockwise) of the polygon through the
/// points of a closed curve; the sides are generally not all equal, the
/// solver's constraints take care of that.
pub(crate) fn angles_from_points(x: &[f64], y: &[f64]) -> Vec<f64> {
    let n = x.len();
    let mut th = Vec::with_capacity(n);
    let mut prev = 0.0;
    for k in 0..n {
        let kp = (k + 1) % n;
        let mut t = (y[kp] - y[k]).atan2(x[kp] - x[k]);
        if k > 0 {
            while t - prev > PI {
                t -= 2.0 * PI;
            }
            while t - prev < -PI {
                t += 2.0 * PI;
            }
        }
        th.push(t);
        prev = t;
    }
    th
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Springs pulling every vertex towards a fixed point: ½ k |X − a|².
    struct Springs {
        k: f64,
        anchor: [f64; 2],
    }

    impl PositionTerm for Springs {
        fn evaluate(
            &self,
            pos: &[Vec<[f64; 2]>],
            mut grad: Option<&mut [Vec<[f64; 2]>]>,
            mut hess: Option<&mut DMatrix<f64>>,
        ) -> f64 {
            let mut e = 0.0;
            let mut idx = 0;
            for (i, cell) in pos.iter().enumerate() {
                for (k, p) in cell.iter().enumerate() {
                    let d = [p[0] - self.anchor[0], p[1] - self.anchor[1]];
                    e += 0.5 * self.k * (d[0] * d[0] + d[1] * d[1]);
                    if let Some(g) = grad.as_deref_mut() {
                        g[i][k][0] += self.k * d[0];
                        g[i][k][1] += self.k * d[1];
                    }
                    if let Some(h) = hess.as_deref_mut() {
                        h[(idx, idx)] += self.k;
                        h[(idx + 1, idx + 1)] += self.k;
                    }
                    idx += 2;
                }
            }
            e
        }
    }

    fn assembly_with_term() -> (Assembly, Vec<f64>) {
        let cells = vec![
            PolygonCell {
                n: 12,
                side: 0.5,
                area_target: 1.0,
                kappa: 1.0,
                fixed_centre: None,
            },
            PolygonCell {
                n: 10,
                side: 0.6,
                area_target: 1.0,
                kappa: 2.0,
                fixed_centre: Some([3.0, 0.0]),
            },
        ];
        let mut a = Assembly::new(cells, Gauge::Global);
        a.terms.push(Box::new(Springs {
            k: 0.7,
            anchor: [0.3, -0.2],
        }));
        let mut x = Vec::new();
        for (c, shift) in [(12usize, 0.1), (10, -0.2)] {
            for k in 0..c {
                x.push(2.0 * PI * k as f64 / c as f64 + 0.3 * (k as f64 * 1.7 + shift).sin());
            }
            x.push(0.4 + shift);
            x.push(-0.3 * shift);
        }
        a.gauge_from(&x);
        (a, x)
    }

    /// Gradient and Hessian (objective and Lagrangian) against central differences.
    #[test]
    fn derivatives_match_finite_differences() {
        let (a, x) = assembly_with_term();
        let n = a.dim();
        let mut g = DVector::zeros(n);
        let mut h = DMatrix::zeros(n, n);
        let lam: Vec<f64> = (0..a.n_constraints())
            .map(|i| 0.3 + 0.1 * i as f64)
            .collect();
        a.derivatives(&x, &mut g, &mut h);
        a.add_constraint_hessians(&x, &lam, &mut h);
        let lag = |x: &[f64]| {
            a.value(x)
                + a.constraints(x)
                    .iter()
                    .zip(&lam)
                    .map(|(c, l)| c * l)
                    .sum::<f64>()
        };
        let lag_grad = |x: &[f64]| {
            let mut g = DVector::zeros(n);
            let mut hh = DMatrix::zeros(n, n);
            a.derivatives(x, &mut g, &mut hh);
            g + a.constraint_jacobian_t(x) * DVector::from_vec(lam.clone())
        };
        let eps = 1e-6;
        let g_lag = lag_grad(&x);
        for j in 0..n {
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[j] += eps;
            xm[j] -= eps;
            let fd = (lag(&xp) - lag(&xm)) / (2.0 * eps);
            assert!(
                (fd - g_lag[j]).abs() < 1e-6 * (1.0 + fd.abs()),
                "grad {j}: {fd} vs {}",
                g_lag[j]
            );
            let col = (lag_grad(&xp) - lag_grad(&xm)) / (2.0 * eps);
            for i in 0..n {
                assert!(
                    (col[i] - h[(i, j)]).abs() < 1e-5 * (1.0 + col[i].abs()),
                    "hess ({i},{j}): {} vs {}",
                    col[i],
                    h[(i, j)]
                );
            }
        }
    }
}
