//! The null-space linear algebra of one SQP iteration for a problem made of
//! blocks (cells of a rouleau): every constraint but at most one involves
//! one block's variables only, and the Hessian couples a block only to the
//! blocks it touches (neighbours in the stack). The dense method
//! ([`super::dense`]) costs O(n³) per iteration for n = Σ n_i variables —
//! for a 7-cell rouleau at N = 128 (n = 910) a factorisation per step and
//! an O(m n²) rotation dominated the run.
//!
//! Here (Nocedal & Wright §16.2, the null-space method, applied blockwise):
//! 1. each block's constraint Jacobian is factored by its own Householder
//!    reflectors, J_iᵀ = Q_i [R_i; 0], so Q = diag(Q_i) keeps the Hessian's
//!    block pattern in W̃ = Qᵀ W Q, and the reduced coordinates are the
//!    blocks' own null coordinates;
//! 2. a global constraint aᵀd = −c_g (the rotation gauge of an aggregate)
//!    is kept as one linear condition âᵀu = y_g on those coordinates and
//!    solved by the bordered system [K â; âᵀ 0] with two solves of K;
//! 3. K = H + μI is factored by an envelope (profile) Cholesky, which keeps
//!    the fill inside each row's profile: a block-banded K costs
//!    O(n b²) instead of O(n³) (b the block size).
//!
//! Written by hand: nalgebra has no profile or block-banded Cholesky (the
//! envelope factor is [`super::envelope`]). Tested against the dense
//! algebra (same iterates to rounding).

use super::dense::Householder;
use super::envelope::Envelope;
use super::sqp::{
    lowest_eigenvector, max_abs, max_abs_diagonal, Algebra, ConstrainedProblem, Iterate, Setup,
};
use nalgebra::{DMatrix, DVector};
use std::ops::Range;

/// Variables and constraints grouped by blocks: block i owns the variables
/// `vars[i]` and the constraints `cons[i]` (contiguous, in order), which
/// involve its variables only; the last `global` (0 or 1) constraints may
/// involve all variables.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct BlockStructure {
    /// Variable range of each block.
    pub(crate) vars: Vec<Range<usize>>,
    /// Constraint range of each block.
    pub(crate) cons: Vec<Range<usize>>,
    /// Number of global constraints, after all the blocks' (0 or 1).
    pub(crate) global: usize,
}

impl BlockStructure {
    /// Number of blocks.
    pub(crate) fn len(&self) -> usize {
        self.vars.len()
    }
}

/// One iteration's factorisations for a problem with a [`BlockStructure`].
pub(super) struct BlockAlgebra {
    blocks: BlockStructure,
    qrs: Vec<Householder>,
    /// Qᵀ W Q (n × n, the blocks' pattern).
    wt: DMatrix<f64>,
    /// Rotated coordinate of each reduced (null) coordinate.
    null_idx: Vec<usize>,
    /// Reduced Hessian H (null × null) and its profile.
    h: DMatrix<f64>,
    first: Vec<usize>,
    /// Lagrangian gradient ℓ in reduced coordinates (⊥ â).
    lz: DVector<f64>,
    /// Right-hand side r = ℓ + (W̃ y)_null of the reduced system.
    r: DVector<f64>,
    /// Unit global-constraint direction â in reduced coordinates, its
    /// norm before scaling and its range parts (zero when no global constraint).
    ahat: DVector<f64>,
    anorm: f64,
    a_t: DVector<f64>,
    /// Range step: rotated vector with the blocks' range parts, and y_g.
    yt: DVector<f64>,
    y_g: f64,
}

impl BlockAlgebra {
    /// Factor at `x`: multipliers, the Lagrangian Hessian (added to `hess`,
    /// which holds the objective's) and the reduced system.
    pub(super) fn new(
        p: &dyn ConstrainedProblem,
        b: &BlockStructure,
        it: &Iterate,
        hess: &mut DMatrix<f64>,
    ) -> Setup<Self> {
        let (x, grad, c, prev_lambda) = (it.x, it.grad, it.c, it.prev_lambda);
        let (n, m) = (p.dim(), p.n_constraints());
        let jt = p.constraint_jacobian_t(x);
        let qrs: Vec<Householder> = (0..b.len())
            .map(|i| {
                let (v, k) = (&b.vars[i], &b.cons[i]);
                Householder::new(jt.view((v.start, k.start), (v.len(), k.len())).into_owned())
            })
            .collect();
        let rot_t = |v: DVector<f64>| -> DVector<f64> {
            let mut v = v;
            for (q, r) in qrs.iter().zip(&b.vars) {
                let mut seg = v.rows(r.start, r.len()).into_owned();
                q.apply_qt(&mut seg);
                v.rows_mut(r.start, r.len()).copy_from(&seg);
            }
            v
        };
        let null_idx: Vec<usize> = b
            .vars
            .iter()
            .zip(&b.cons)
            .flat_map(|(v, k)| v.start + k.len()..v.end)
            .collect();
        let gather = |v: &DVector<f64>| {
            DVector::from_iterator(null_idx.len(), null_idx.iter().map(|&i| v[i]))
        };
        let gt = rot_t(grad.clone());
        let a_t = if b.global == 1 {
            rot_t(jt.column(m - 1).into_owned())
        } else {
            DVector::zeros(n)
        };
        let g_n = gather(&gt);
        let a_n = gather(&a_t);
        let anorm = a_n.norm();
        let ahat = if b.global == 1 { &a_n / anorm } else { a_n };
        // No global constraint (per-cell gauges): no global multiplier.
        let lambda_g = if b.global == 1 {
            -ahat.dot(&g_n) / anorm
        } else {
            0.0
        };
        let lambda =
            block_multipliers(&qrs, b, &gt, &a_t, lambda_g).unwrap_or_else(|| prev_lambda.to_vec());
        p.add_constraint_hessians(x, &lambda, hess);
        let lz = if b.global == 1 {
            &g_n - &ahat * ahat.dot(&g_n)
        } else {
            g_n
        };
        let rg = max_abs(&lz);
        let (yt, y_g) = range_step(&qrs, b, &a_t, anorm, c);
        let mut wt = hess.clone();
        let nonzero = nonzero_blocks(&wt, &b.vars);
        for (i, (q, r)) in qrs.iter().zip(&b.vars).enumerate() {
            let touching: Vec<Range<usize>> = (0..b.len())
                .filter(|&j| nonzero[i * b.len() + j])
                .map(|j| b.vars[j].clone())
                .collect();
            rotate_block(&mut wt, q, r.start, &touching);
        }
        let h = DMatrix::from_fn(null_idx.len(), null_idx.len(), |i, j| {
            wt[(null_idx[i], null_idx[j])]
        });
        let first = Envelope::profile(&h);
        let r = &lz + gather(&(&wt * &yt));
        let alg = BlockAlgebra {
            blocks: b.clone(),
            qrs,
            wt,
            null_idx,
            h,
            first,
            lz,
            r,
            ahat,
            anorm,
            a_t,
            yt,
            y_g,
        };
        Setup { alg, lambda, rg }
    }

    fn global(&self) -> bool {
        self.blocks.global == 1
    }

    /// The rotated full step with reduced part `u`.
    fn with_reduced(&self, u: &DVector<f64>) -> DVector<f64> {
        let mut dt = self.yt.clone();
        for (k, &i) in self.null_idx.iter().enumerate() {
            dt[i] = u[k];
        }
        dt
    }

    /// The reduced Hessian restricted to â⊥, as a dense matrix in the basis
    /// P e_1 … P e_{k−1} of the reflector P that maps â to e_0; and P.
    fn projected(&self) -> (DMatrix<f64>, Option<(DVector<f64>, f64)>) {
        if !self.global() {
            return (self.h.clone(), None);
        }
        let k = self.h.nrows();
        let mut w = self.ahat.clone();
        w[0] -= if w[0] >= 0.0 { -1.0 } else { 1.0 };
        let beta = 2.0 / w.norm_squared();
        let hw = &self.h * &w;
        let whw = w.dot(&hw);
        // P H P = H − β(w hwᵀ + hw wᵀ) + β² (wᵀHw) w wᵀ
        let php = DMatrix::from_fn(k, k, |i, j| {
            self.h[(i, j)] - beta * (w[i] * hw[j] + hw[i] * w[j]) + beta * beta * whw * w[i] * w[j]
        });
        (
            php.view((1, 1), (k - 1, k - 1)).into_owned(),
            Some((w, beta)),
        )
    }
}

/// Least-squares multipliers: λ_g from the global column, then per block
/// R_i λ_i = −(g_r,i + a_r,i λ_g). `None` when a block's R is singular.
fn block_multipliers(
    qrs: &[Householder],
    b: &BlockStructure,
    gt: &DVector<f64>,
    a_t: &DVector<f64>,
    lambda_g: f64,
) -> Option<Vec<f64>> {
    let mut lambda = Vec::new();
    for (i, q) in qrs.iter().enumerate() {
        let (o, mi) = (b.vars[i].start, b.cons[i].len());
        let rhs = -(gt.rows(o, mi) + a_t.rows(o, mi) * lambda_g);
        lambda.extend(q.r.solve_upper_triangular(&rhs)?.iter().copied());
    }
    if b.global == 1 {
        lambda.push(lambda_g);
    }
    Some(lambda)
}

/// The range step onto the linearised constraints: per block R_iᵀ y_i = −c_i,
/// then y_g = (−c_g − Σ a_r,i·y_i)/‖a_n‖. Non-finite when degenerate.
fn range_step(
    qrs: &[Householder],
    b: &BlockStructure,
    a_t: &DVector<f64>,
    anorm: f64,
    c: &DVector<f64>,
) -> (DVector<f64>, f64) {
    let mut yt = DVector::zeros(a_t.len());
    let mut ay = 0.0;
    for (i, q) in qrs.iter().enumerate() {
        let (o, k) = (b.vars[i].start, &b.cons[i]);
        let ci = -c.rows(k.start, k.len());
        let Some(y) = q.r.tr_solve_upper_triangular(&ci) else {
            return (DVector::from_element(a_t.len(), f64::NAN), f64::NAN);
        };
        ay += a_t.rows(o, k.len()).dot(&y);
        yt.rows_mut(o, k.len()).copy_from(&y);
    }
    let y_g = if b.global == 1 {
        (-c[c.len() - 1] - ay) / anorm
    } else {
        0.0
    };
    (yt, y_g)
}

/// `nz[i·nb + j]`: block (i, j) of the symmetric `w` has a nonzero entry
/// (cells i and j touch). Column-major: block (i, j) is read down columns of j.
fn nonzero_blocks(w: &DMatrix<f64>, vars: &[Range<usize>]) -> Vec<bool> {
    let nb = vars.len();
    let mut nz = vec![false; nb * nb];
    for (j, cj) in vars.iter().enumerate() {
        for (i, ri) in vars.iter().enumerate() {
            nz[i * nb + j] = cj
                .clone()
                .any(|c| w.column(c).rows_range(ri.clone()).iter().any(|v| *v != 0.0));
        }
    }
    nz
}

/// W ← Q_iᵀ W Q_i for the reflectors of the block starting at `o`: rows and
/// columns of that block only, so the other blocks' pattern is kept, and
/// of those only the parts in the blocks `touching` it (the others are
/// zero and stay zero: a rouleau's cell touches its two neighbours, so
/// this is 3 blocks of 7 at most). Restricted, every entry gets the same
/// sums as over whole rows and columns.
fn rotate_block(w: &mut DMatrix<f64>, q: &Householder, o: usize, touching: &[Range<usize>]) {
    for (v, &beta) in q.vs.iter().zip(&q.betas) {
        let len = v.len();
        // Rows: W[o.., j] −= β v (vᵀ W[o.., j]).
        for j in touching.iter().flat_map(|r| r.clone()) {
            let mut col = w.column_mut(j);
            let mut seg = col.rows_mut(o, len);
            let d = v.dot(&seg);
            if d != 0.0 {
                seg.axpy(-beta * d, v, 1.0);
            }
        }
        // Columns: W[:, o..] −= β (W[:, o..] v) vᵀ, row block by row block.
        for r in touching {
            let wv = w.view((r.start, o), (r.len(), len)) * v;
            for (k, &vk) in v.iter().enumerate() {
                if vk != 0.0 {
                    w.column_mut(o + k)
                        .rows_mut(r.start, r.len())
                        .axpy(-beta * vk, &wv, 1.0);
                }
            }
        }
    }
}

impl Algebra for BlockAlgebra {
    fn range_ok(&self) -> bool {
        self.yt.iter().all(|v| v.is_finite())
            && self.y_g.is_finite()
            && (!self.global() || self.anorm > 0.0)
    }

    fn is_minimum(&self) -> bool {
        self.projected().0.cholesky().is_some()
    }

    fn scale(&self) -> f64 {
        max_abs_diagonal(&self.h)
    }

    fn damped_step(&self, mu: f64) -> Option<DVector<f64>> {
        let k = Envelope::factor(&self.h, mu, &self.first)?;
        let s1 = k.solve(&self.r);
        let u = if self.global() {
            let s2 = k.solve(&self.ahat);
            let nu = -(self.y_g + self.ahat.dot(&s1)) / self.ahat.dot(&s2);
            -(s1 + s2 * nu)
        } else {
            -s1
        };
        Some(self.with_reduced(&u))
    }

    fn full_step(&self, pz: &DVector<f64>) -> DVector<f64> {
        self.with_reduced(&(&self.ahat * self.y_g + pz))
    }

    fn curvature_direction(&self) -> DVector<f64> {
        let (m, refl) = self.projected();
        let v = lowest_eigenvector(m);
        let u = match refl {
            None => v,
            Some((w, beta)) => {
                let mut e = DVector::zeros(v.len() + 1);
                e.rows_mut(1, v.len()).copy_from(&v);
                let d = w.dot(&e);
                e - w * (beta * d)
            }
        };
        let sgn = if u.dot(&self.r) <= 0.0 { 1.0 } else { -1.0 };
        u * sgn
    }

    fn apply_q(&self, dt: &mut DVector<f64>) {
        for (q, r) in self.qrs.iter().zip(&self.blocks.vars) {
            let mut seg = dt.rows(r.start, r.len()).into_owned();
            q.apply_q(&mut seg);
            dt.rows_mut(r.start, r.len()).copy_from(&seg);
        }
    }

    fn model(&self, dt: &DVector<f64>) -> f64 {
        let lz: f64 = self
            .null_idx
            .iter()
            .zip(self.lz.iter())
            .map(|(&i, l)| l * dt[i])
            .sum();
        lz + 0.5 * dt.dot(&(&self.wt * dt))
    }

    fn correction(&self, c: &DVector<f64>) -> Option<DVector<f64>> {
        let (yt, y_g) = range_step(&self.qrs, &self.blocks, &self.a_t, self.anorm, c);
        if !(yt.iter().all(|v| v.is_finite()) && y_g.is_finite()) {
            return None;
        }
        let mut dt = yt;
        for (k, &i) in self.null_idx.iter().enumerate() {
            dt[i] = self.ahat[k] * y_g;
        }
        Some(dt)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The same problem without its block structure (dense algebra).
    struct DenseOnly<'a>(&'a dyn ConstrainedProblem);

    impl ConstrainedProblem for DenseOnly<'_> {
        fn dim(&self) -> usize {
            self.0.dim()
        }
        fn n_constraints(&self) -> usize {
            self.0.n_constraints()
        }
        fn value(&self, x: &[f64]) -> f64 {
            self.0.value(x)
        }
        fn derivatives(&self, x: &[f64], g: &mut DVector<f64>, h: &mut DMatrix<f64>) -> f64 {
            self.0.derivatives(x, g, h)
        }
        fn constraints(&self, x: &[f64]) -> DVector<f64> {
            self.0.constraints(x)
        }
        fn constraint_jacobian_t(&self, x: &[f64]) -> DMatrix<f64> {
            self.0.constraint_jacobian_t(x)
        }
        fn add_constraint_hessians(&self, x: &[f64], l: &[f64], h: &mut DMatrix<f64>) {
            self.0.add_constraint_hessians(x, l, h)
        }
    }

    /// Three adhering elliptic cells in a row (a small rouleau).
    fn three_cells() -> (super::super::Assembly, Vec<f64>) {
        use super::super::polygon::{angles_from_points, Assembly, Gauge, PolygonCell};
        use crate::sim::adhesion::{LjAdhesion, SwitchedLj};
        let n = 24;
        let mut cells = Vec::new();
        let mut x0 = Vec::new();
        let mut sides = Vec::new();
        for c in 0..3 {
            let (xs, ys): (Vec<f64>, Vec<f64>) = (0..n)
                .map(|k| {
                    let t = 2.0 * std::f64::consts::PI * k as f64 / n as f64 + 0.05 * c as f64;
                    (
                        1.0 * t.cos() + 0.02 * c as f64,
                        0.45 * t.sin() + 1.05 * c as f64,
                    )
                })
                .unzip();
            let perimeter: f64 = (0..n)
                .map(|k| (xs[(k + 1) % n] - xs[k]).hypot(ys[(k + 1) % n] - ys[k]))
                .sum();
            let side = perimeter / n as f64;
            sides.push(side);
            cells.push(PolygonCell {
                n,
                side,
                area_target: 0.95 * std::f64::consts::PI * 0.45,
                kappa: 1.0,
                fixed_centre: (c == 0).then_some([0.0, 0.0]),
            });
            x0.extend(angles_from_points(&xs, &ys));
            x0.push(xs[0]);
            x0.push(ys[0]);
        }
        let mut a = Assembly::new(cells, Gauge::Global);
        a.gauge_from(&x0);
        let sigma = 0.1;
        let lj = SwitchedLj {
            epsilon: 40.0,
            sigma,
            r_switch: 5.0 * sigma,
            r_cut: 6.0 * sigma,
        };
        a.terms.push(Box::new(LjAdhesion::new(lj, 4, &sides)));
        (a, x0)
    }

    /// The blocked algebra takes the dense algebra's steps: same minimum,
    /// same iteration count, iterates equal to rounding.
    #[test]
    fn blocked_iteration_matches_dense() {
        use super::super::sqp::{minimise, SqpOptions};
        let (a, x0) = three_cells();
        assert_eq!(a.blocks().unwrap().len(), 3);
        let opts = SqpOptions::default();
        let blocked = minimise(&a, &x0, &opts);
        let dense = minimise(&DenseOnly(&a), &x0, &opts);
        assert!(
            blocked.converged && dense.converged,
            "{} / {}",
            blocked.stop_reason,
            dense.stop_reason
        );
        assert_eq!(blocked.iterations, dense.iterations);
        assert!((blocked.value - dense.value).abs() < 1e-12 * dense.value.abs().max(1.0));
        let dx = blocked
            .x
            .iter()
            .zip(&dense.x)
            .fold(0.0_f64, |m, (p, q)| m.max((p - q).abs()));
        assert!(dx < 1e-8, "max |Δx| {dx:e}");
        // The cells did adhere (the test exercises the coupling).
        assert!(dense.value < a.value(&x0) - 1.0);
    }
}
