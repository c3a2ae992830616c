//! The null-space linear algebra of one SQP iteration for a dense problem
//! (Nocedal & Wright §18.1, §16.2): J^T = Q [R; 0] by Householder
//! reflectors, the Lagrangian Hessian rotated into that basis in O(m n²),
//! the reduced system (Z^T W Z + μ I) p_z = −r solved by Cholesky.

use super::sqp::{
    lowest_eigenvector, max_abs, max_abs_diagonal, Algebra, ConstrainedProblem, Iterate, Setup,
};
use nalgebra::{DMatrix, DVector};

/// Householder factorisation J^T = Q [R; 0] of an n × m matrix (m ≤ n).
pub(super) struct Householder {
    pub(super) vs: Vec<DVector<f64>>,
    pub(super) betas: Vec<f64>,
    pub(super) r: DMatrix<f64>,
}

impl Householder {
    pub(super) fn new(mut a: DMatrix<f64>) -> Self {
        let (n, m) = a.shape();
        let mut vs = Vec::with_capacity(m);
        let mut betas = Vec::with_capacity(m);
        for c in 0..m {
            let mut v = DVector::zeros(n);
            for i in c..n {
                v[i] = a[(i, c)];
            }
            let norm = v.norm();
            let alpha = if v[c] >= 0.0 { -norm } else { norm };
            v[c] -= alpha;
            let vv = v.norm_squared();
            let beta = if vv > 0.0 { 2.0 / vv } else { 0.0 };
            for j in c..m {
                let d: f64 = (c..n).map(|i| v[i] * a[(i, j)]).sum();
                for i in c..n {
                    a[(i, j)] -= beta * d * v[i];
                }
            }
            vs.push(v);
            betas.push(beta);
        }
        let r = a.rows(0, m).upper_triangle();
        Householder { vs, betas, r }
    }

    pub(super) fn apply_qt(&self, x: &mut DVector<f64>) {
        for (v, &b) in self.vs.iter().zip(&self.betas) {
            let d = v.dot(x);
            x.axpy(-b * d, v, 1.0);
        }
    }

    pub(super) fn apply_q(&self, x: &mut DVector<f64>) {
        for (v, &b) in self.vs.iter().zip(&self.betas).rev() {
            let d = v.dot(x);
            x.axpy(-b * d, v, 1.0);
        }
    }

    /// W ← Q^T W Q for symmetric W.
    pub(super) fn rotate(&self, w: &mut DMatrix<f64>) {
        let n = w.nrows();
        for (v, &b) in self.vs.iter().zip(&self.betas) {
            // rows: W ← W − b v (v^T W)
            let vt_w = w.tr_mul(v); // n × 1 = W^T v
            for j in 0..n {
                let s = b * vt_w[j];
                if s != 0.0 {
                    for i in 0..n {
                        w[(i, j)] -= s * v[i];
                    }
                }
            }
            // columns: W ← W − b (W v) v^T
            let wv = &*w * v;
            for j in 0..n {
                let s = b * v[j];
                if s != 0.0 {
                    for i in 0..n {
                        w[(i, j)] -= s * wv[i];
                    }
                }
            }
        }
    }
}

/// One iteration's factorisations for a dense problem.
pub(super) struct DenseAlgebra {
    qr: Householder,
    gt: DVector<f64>,
    wt: DMatrix<f64>,
    wzz: DMatrix<f64>,
    rhs: DVector<f64>,
    py: DVector<f64>,
}

impl DenseAlgebra {
    /// Factor at `x`: multipliers, the Lagrangian Hessian (added to `hess`,
    /// which holds the objective's) and the reduced system.
    pub(super) fn new(
        p: &dyn ConstrainedProblem,
        it: &Iterate,
        hess: &mut DMatrix<f64>,
    ) -> Setup<Self> {
        let (x, grad, c, prev_lambda) = (it.x, it.grad, it.c, it.prev_lambda);
        let (n, m) = (p.dim(), p.n_constraints());
        let qr = Householder::new(p.constraint_jacobian_t(x));
        let mut gt = grad.clone();
        qr.apply_qt(&mut gt);
        // Least-squares multipliers at every iterate, R λ = −(Q^T g)_y: the
        // Lagrangian Hessian is then the one of the current point (a lagged
        // update leaves it wrong for many steps after a large move).
        let lambda: Vec<f64> = match qr.r.solve_upper_triangular(&(-gt.rows(0, m).into_owned())) {
            Some(l) => l.iter().copied().collect(),
            None => prev_lambda.to_vec(),
        };
        p.add_constraint_hessians(x, &lambda, hess);
        let rg = max_abs(&gt.rows(m, n - m).into_owned());
        // Range-space step: R^T p_y = −c.
        let py = qr.r.tr_solve_upper_triangular(&(-c));
        let mut wt = hess.clone();
        qr.rotate(&mut wt);
        let wzz = wt.view((m, m), (n - m, n - m)).into_owned();
        let wzy = wt.view((m, 0), (n - m, m)).into_owned();
        let py = py.unwrap_or_else(|| DVector::from_element(m, f64::NAN));
        let rhs = -(gt.rows(m, n - m) + &wzy * &py);
        let alg = DenseAlgebra {
            qr,
            gt,
            wt,
            wzz,
            rhs,
            py,
        };
        Setup { alg, lambda, rg }
    }
}

impl Algebra for DenseAlgebra {
    fn range_ok(&self) -> bool {
        self.py.iter().all(|v| v.is_finite())
    }

    fn is_minimum(&self) -> bool {
        self.wzz.clone().cholesky().is_some()
    }

    fn scale(&self) -> f64 {
        max_abs_diagonal(&self.wzz)
    }

    fn damped_step(&self, mu: f64) -> Option<DVector<f64>> {
        let factor = if mu == 0.0 {
            self.wzz.clone().cholesky()
        } else {
            let mut shifted = self.wzz.clone();
            for i in 0..shifted.nrows() {
                shifted[(i, i)] += mu;
            }
            shifted.cholesky()
        };
        factor.map(|ch| self.full_step(&ch.solve(&self.rhs)))
    }

    fn full_step(&self, pz: &DVector<f64>) -> DVector<f64> {
        let (m, n) = (self.py.len(), self.gt.len());
        let mut dt = DVector::zeros(n);
        dt.rows_mut(0, m).copy_from(&self.py);
        dt.rows_mut(m, n - m).copy_from(pz);
        dt
    }

    fn curvature_direction(&self) -> DVector<f64> {
        let v = lowest_eigenvector(self.wzz.clone());
        let sgn = if v.dot(&self.rhs) >= 0.0 { 1.0 } else { -1.0 };
        v * sgn
    }

    fn apply_q(&self, dt: &mut DVector<f64>) {
        self.qr.apply_q(dt);
    }

    fn model(&self, dt: &DVector<f64>) -> f64 {
        let (m, n) = (self.py.len(), self.gt.len());
        // (∇f + Jλ) in the rotated basis is [0; g_z] with least-squares λ.
        self.gt.rows(m, n - m).dot(&dt.rows(m, n - m)) + 0.5 * dt.dot(&(&self.wt * dt))
    }

    fn correction(&self, c: &DVector<f64>) -> Option<DVector<f64>> {
        let py2 = self.qr.r.tr_solve_upper_triangular(&(-c))?;
        let mut dc = DVector::zeros(self.gt.len());
        dc.rows_mut(0, py2.len()).copy_from(&py2);
        Some(dc)
    }
}
