//! The null-space linear algebra of one SQP iteration for a dense problem
//! (Nocedal & Wright §18.1, §16.2): J^T = Q [R; 0] by Householder
//! reflectors, the Lagrangian Hessian rotated into that basis in O(m n²),
//! the reduced system (Z^T W Z + μ I) p_z = −r solved by Cholesky
//! (nalgebra's: the tiled envelope factor of [`super::envelope`] with a
//! full profile was no faster at a doublet's sizes, 120–250).

use super::envelope::dot;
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

    /// W ← Q^T W Q for symmetric W, by the compact WY form of the
    /// reflectors, Q = H_1 ⋯ H_m = I − Y T Yᵀ (Y = [v_1 … v_m], T upper
    /// triangular; Golub & Van Loan, "Matrix Computations", 4th ed.,
    /// §5.1.7): with P = W Y, C = Tᵀ (Yᵀ P) T and G = P T − ½ Y C,
    /// Qᵀ W Q = W − Y Gᵀ − G Yᵀ, a symmetric rank-2m update. Two passes
    /// over W (P, then the update of its lower triangle, mirrored) instead
    /// of four per reflector: the reflector-by-reflector form read and
    /// wrote all of W 4m times and was a fifth of a doublet's run.
    /// Tested against that form (`wy_rotation_matches_reflectors`).
    pub(super) fn rotate(&self, w: &mut DMatrix<f64>) {
        let (n, m) = (w.nrows(), self.vs.len());
        if m == 0 {
            return;
        }
        let y = DMatrix::from_fn(n, m, |i, k| self.vs[k][i]);
        let t = self.wy_factor();
        // P = W Y, column by column of W (W symmetric: P[j, k] = W[:, j]·v_k).
        let mut pm = DMatrix::zeros(n, m);
        for j in 0..n {
            let wj = &w.as_slice()[j * n..(j + 1) * n];
            for k in 0..m {
                pm[(j, k)] = dot(wj, &y.as_slice()[k * n..(k + 1) * n]);
            }
        }
        let ytp = DMatrix::from_fn(m, m, |k, l| {
            dot(
                &y.as_slice()[k * n..(k + 1) * n],
                &pm.as_slice()[l * n..(l + 1) * n],
            )
        });
        let c = plain_mul(&plain_mul(&t.transpose(), &ytp), &t);
        let g = plain_mul(&pm, &t) - plain_mul(&y, &c) * 0.5;
        // Lower triangle of W − Y Gᵀ − G Yᵀ, column j: rows j.. less
        // Σ_k (v_k G[j, k] + G[:, k] v_k[j]).
        for j in 0..n {
            let wj = &mut w.as_mut_slice()[j * n + j..(j + 1) * n];
            for k in 0..m {
                let (a, b) = (g[(j, k)], y[(j, k)]);
                // Column-major: column k is [k n, (k + 1) n).
                let (yk, gk) = (
                    &y.as_slice()[k * n + j..(k + 1) * n],
                    &g.as_slice()[k * n + j..(k + 1) * n],
                );
                for ((wi, yi), gi) in wj.iter_mut().zip(yk).zip(gk) {
                    *wi -= yi * a + gi * b;
                }
            }
        }
        for j in 0..n {
            for i in j + 1..n {
                w[(j, i)] = w[(i, j)];
            }
        }
    }

    /// The upper triangular T of Q = I − Y T Yᵀ: column k is
    /// [−β_k T_{k−1} Y_{k−1}ᵀ v_k; β_k] (Q_k = Q_{k−1} H_k).
    fn wy_factor(&self) -> DMatrix<f64> {
        let m = self.vs.len();
        let mut t = DMatrix::zeros(m, m);
        for k in 0..m {
            let b = self.betas[k];
            let yv: Vec<f64> = (0..k).map(|i| self.vs[i].dot(&self.vs[k])).collect();
            for i in 0..k {
                let s: f64 = (i..k).map(|l| t[(i, l)] * yv[l]).sum();
                t[(i, k)] = -b * s;
            }
            t[(k, k)] = b;
        }
        t
    }
}

/// a·b by the plain triple loop, for the thin products of the WY rotation:
/// nalgebra hands products of matrices larger than 5×5 to matrixmultiply,
/// whose kernels are chosen at run time by CPU feature (FMA or not), so its
/// rounding would depend on the machine.
fn plain_mul(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
    let (n, k, m) = (a.nrows(), a.ncols(), b.ncols());
    DMatrix::from_fn(n, m, |i, j| (0..k).map(|l| a[(i, l)] * b[(l, j)]).sum())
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The reflector-by-reflector rotation W ← H_k W H_k, k = 1..m (the
    /// obviously correct form the WY rotation replaces).
    fn rotate_by_reflectors(q: &Householder, w: &mut DMatrix<f64>) {
        for (v, &b) in q.vs.iter().zip(&q.betas) {
            let h = DMatrix::identity(v.len(), v.len()) - v * v.transpose() * b;
            *w = &h * &*w * &h;
        }
    }

    #[test]
    fn wy_rotation_matches_reflectors() {
        let (n, m) = (37, 6);
        let jt = DMatrix::from_fn(n, m, |i, j| ((i * 13 + j * 7) % 17) as f64 * 0.1 - 0.7);
        let a = DMatrix::from_fn(n, n, |i, j| ((i * 5 + j * 11) % 23) as f64 * 0.05 - 0.5);
        let w0 = &a + a.transpose();
        let q = Householder::new(jt);
        let mut want = w0.clone();
        rotate_by_reflectors(&q, &mut want);
        let mut got = w0.clone();
        q.rotate(&mut got);
        let err = (&got - &want).amax();
        assert!(err < 1e-12 * want.amax(), "max |Δ| {err:e}");
        assert_eq!(got, got.transpose());
    }
}
