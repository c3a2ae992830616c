//! Equality-constrained Newton (SQP) with an exact Hessian, by the null-space
//! method (Nocedal & Wright, "Numerical Optimization", 2nd ed., §18.1 and
//! §16.2): at each iterate the constraint Jacobian is factored J^T = Q [R; 0]
//! by m Householder reflectors (m is small: a few constraints per cell), the
//! Lagrangian Hessian is rotated into that basis in O(m n²), and the step's
//! null-space part solves the reduced system (Z^T W Z + μ I) p_z = −r by
//! Cholesky. μ = 0 when the reduced Hessian is positive definite (pure
//! Newton, quadratic convergence); otherwise μ comes from its smallest
//! eigenvalue and, near a stationary point, the step follows the direction
//! of negative curvature, so the iteration ends at minima, not saddles.
//! Globalisation: backtracking on the ℓ1 merit f + ρ‖c‖₁.
//!
//! Written by hand because no crate offers a dense equality-constrained
//! Newton with negative-curvature handling (argmin's trust region is
//! unconstrained).

use nalgebra::{DMatrix, DVector};

/// A smooth objective with equality constraints c(x) = 0.
pub trait ConstrainedProblem {
    /// Number of variables n.
    fn dim(&self) -> usize;
    /// Number of constraints m.
    fn n_constraints(&self) -> usize;
    /// Objective value only (line search).
    fn value(&self, x: &[f64]) -> f64;
    /// Objective value; writes the gradient and the (dense) Hessian.
    fn derivatives(&self, x: &[f64], grad: &mut DVector<f64>, hess: &mut DMatrix<f64>) -> f64;
    /// Constraint values c(x).
    fn constraints(&self, x: &[f64]) -> DVector<f64>;
    /// Constraint Jacobian transposed (n × m): column i is ∇c_i.
    fn constraint_jacobian_t(&self, x: &[f64]) -> DMatrix<f64>;
    /// Add Σ λ_i ∇²c_i to `hess`.
    fn add_constraint_hessians(&self, x: &[f64], lambda: &[f64], hess: &mut DMatrix<f64>);
}

/// Tolerances and limits of [`minimise`].
#[derive(Debug, Clone, Copy)]
pub struct SqpOptions {
    /// Stop when the reduced gradient's max-norm is below this.
    pub grad_tol: f64,
    /// … and the constraint violation's max-norm is below this.
    pub constraint_tol: f64,
    /// Iteration limit.
    pub max_iter: usize,
    /// Largest allowed max-norm of one step.
    pub max_step: f64,
}

impl Default for SqpOptions {
    fn default() -> Self {
        SqpOptions {
            grad_tol: 1e-9,
            constraint_tol: 1e-12,
            max_iter: 200,
            max_step: 0.3,
        }
    }
}

/// Outcome of [`minimise`].
#[derive(Debug, Clone)]
pub struct SqpResult {
    /// Final variables.
    pub x: Vec<f64>,
    /// Final Lagrange multipliers (L = f + λ·c).
    pub lambda: Vec<f64>,
    /// Final objective value.
    pub value: f64,
    /// Newton iterations taken.
    pub iterations: usize,
    /// True when the tolerances were met at a point with positive-definite reduced Hessian.
    pub converged: bool,
    /// Final reduced-gradient max-norm.
    pub reduced_gradient: f64,
    /// Final constraint-violation max-norm.
    pub constraint_violation: f64,
    /// Why it stopped.
    pub stop_reason: String,
}

/// Householder factorisation J^T = Q [R; 0] of an n × m matrix (m ≤ n).
struct Householder {
    vs: Vec<DVector<f64>>,
    betas: Vec<f64>,
    r: DMatrix<f64>,
}

impl Householder {
    fn new(mut a: DMatrix<f64>) -> Self {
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

    fn apply_qt(&self, x: &mut DVector<f64>) {
        for (v, &b) in self.vs.iter().zip(&self.betas) {
            let d = v.dot(x);
            x.axpy(-b * d, v, 1.0);
        }
    }

    fn apply_q(&self, x: &mut DVector<f64>) {
        for (v, &b) in self.vs.iter().zip(&self.betas).rev() {
            let d = v.dot(x);
            x.axpy(-b * d, v, 1.0);
        }
    }

    /// W ← Q^T W Q for symmetric W.
    fn rotate(&self, w: &mut DMatrix<f64>) {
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

fn max_abs(v: &DVector<f64>) -> f64 {
    v.iter().fold(0.0, |a, &b| a.max(b.abs()))
}

fn merit(p: &dyn ConstrainedProblem, x: &[f64], rho: f64) -> f64 {
    p.value(x) + rho * p.constraints(x).iter().map(|c| c.abs()).sum::<f64>()
}

/// Minimise `p` from `x0`. Never panics on a bad problem: non-finite values
/// end the iteration with `converged = false` and the reason.
pub fn minimise(p: &dyn ConstrainedProblem, x0: &[f64], opts: &SqpOptions) -> SqpResult {
    let n = p.dim();
    let m = p.n_constraints();
    let mut x = x0.to_vec();
    let mut lambda = vec![0.0; m];
    let mut grad = DVector::zeros(n);
    let mut hess = DMatrix::zeros(n, n);
    let mut rho;
    let mut value = f64::NAN;
    let mut rg = f64::INFINITY;
    let mut cv = f64::INFINITY;
    for it in 0..opts.max_iter {
        hess.fill(0.0);
        value = p.derivatives(&x, &mut grad, &mut hess);
        let c = p.constraints(&x);
        let qr = Householder::new(p.constraint_jacobian_t(&x));
        let mut gt = grad.clone();
        qr.apply_qt(&mut gt);
        if it == 0 {
            // Least-squares multipliers: R λ = −(Q^T g)_y.
            let rhs = -gt.rows(0, m).into_owned();
            if let Some(l) = qr.r.solve_upper_triangular(&rhs) {
                lambda = l.iter().copied().collect();
            }
        }
        p.add_constraint_hessians(&x, &lambda, &mut hess);
        rg = max_abs(&gt.rows(m, n - m).into_owned());
        cv = max_abs(&c);
        if !(value.is_finite() && rg.is_finite() && cv.is_finite()) {
            return finish(
                x,
                lambda,
                value,
                it,
                false,
                rg,
                cv,
                "non-finite energy or gradient",
            );
        }
        // Range-space step: R^T p_y = −c.
        let py = match qr.r.tr_solve_upper_triangular(&(-&c)) {
            Some(v) => v,
            None => {
                return finish(
                    x,
                    lambda,
                    value,
                    it,
                    false,
                    rg,
                    cv,
                    "constraints are degenerate",
                )
            }
        };
        let mut wt = hess.clone();
        qr.rotate(&mut wt);
        let wzz = wt.view((m, m), (n - m, n - m)).into_owned();
        let wzy = wt.view((m, 0), (n - m, m)).into_owned();
        let rhs = -(gt.rows(m, n - m) + &wzy * &py);
        let (pz, positive_definite) = reduced_step(&wzz, &rhs, rg, opts.grad_tol);
        if rg < opts.grad_tol && cv < opts.constraint_tol && positive_definite {
            return finish(x, lambda, value, it, true, rg, cv, "converged");
        }
        let mut dt = DVector::zeros(n);
        dt.rows_mut(0, m).copy_from(&py);
        dt.rows_mut(m, n - m).copy_from(&pz);
        let wd = &wt * &dt;
        let lam_rhs = -(gt.rows(0, m) + wd.rows(0, m));
        let lambda_new: Vec<f64> = match qr.r.solve_upper_triangular(&lam_rhs) {
            Some(l) => l.iter().copied().collect(),
            None => lambda.clone(),
        };
        let mut d = dt;
        qr.apply_q(&mut d);
        let dmax = max_abs(&d);
        if dmax > opts.max_step {
            d *= opts.max_step / dmax;
        }
        let lmax = lambda_new.iter().fold(0.0_f64, |a, &b| a.max(b.abs()));
        // Penalty from the current multipliers (not a running maximum: one
        // stiff early step must not throttle every later one).
        rho = 2.0 * lmax + 1e-6;
        let c1: f64 = c.iter().map(|v| v.abs()).sum();
        let slope = grad.dot(&d) - rho * c1;
        let m0 = value + rho * c1;
        let mut alpha = 1.0;
        let near = rg < 1e3 * opts.grad_tol && cv < 1e3 * opts.constraint_tol.max(1e-10);
        let accept =
            |mt: f64, alpha: f64| mt.is_finite() && mt <= m0 + 1e-4 * alpha * slope.min(0.0);
        if !near {
            // Second-order correction (Nocedal & Wright §15.6) against the
            // Maratos effect of stiff interaction terms: a rejected full step
            // is retried with a range-space step back onto the constraints.
            let xt: Vec<f64> = x.iter().zip(d.iter()).map(|(a, b)| a + b).collect();
            if !accept(merit(p, &xt, rho), 1.0) {
                if let Some(py2) = qr.r.tr_solve_upper_triangular(&(-p.constraints(&xt))) {
                    let mut dc = DVector::zeros(n);
                    dc.rows_mut(0, m).copy_from(&py2);
                    qr.apply_q(&mut dc);
                    let xs: Vec<f64> = xt.iter().zip(dc.iter()).map(|(a, b)| a + b).collect();
                    if accept(merit(p, &xs, rho), 1.0) {
                        x = xs;
                        lambda.copy_from_slice(&lambda_new);
                        continue;
                    }
                }
            }
        }
        loop {
            let xt: Vec<f64> = x.iter().zip(d.iter()).map(|(a, b)| a + alpha * b).collect();
            let mt = merit(p, &xt, rho);
            if near || (mt.is_finite() && mt <= m0 + 1e-4 * alpha * slope.min(0.0)) || alpha < 1e-6
            {
                x = xt;
                break;
            }
            alpha *= 0.5;
        }
        for (l, ln) in lambda.iter_mut().zip(&lambda_new) {
            *l += alpha * (ln - *l);
        }
    }
    finish(
        x,
        lambda,
        value,
        opts.max_iter,
        false,
        rg,
        cv,
        "iteration limit",
    )
}

#[allow(clippy::too_many_arguments)]
fn finish(
    x: Vec<f64>,
    lambda: Vec<f64>,
    value: f64,
    iterations: usize,
    converged: bool,
    reduced_gradient: f64,
    constraint_violation: f64,
    why: &str,
) -> SqpResult {
    SqpResult {
        x,
        lambda,
        value,
        iterations,
        converged,
        reduced_gradient,
        constraint_violation,
        stop_reason: why.to_string(),
    }
}

/// Solve (W + μI) p = rhs with μ = 0 if W is positive definite; otherwise
/// shift past the smallest eigenvalue and, when the gradient is nearly zero
/// (a saddle), add the negative-curvature direction.
fn reduced_step(
    w: &DMatrix<f64>,
    rhs: &DVector<f64>,
    rg: f64,
    grad_tol: f64,
) -> (DVector<f64>, bool) {
    if let Some(ch) = w.clone().cholesky() {
        return (ch.solve(rhs), true);
    }
    let scale0 = w
        .diagonal()
        .iter()
        .fold(0.0_f64, |a, &d| a.max(d.abs()))
        .max(1e-300);
    if rg >= 1e3 * grad_tol.max(1e-12) {
        // Away from stationarity: Levenberg shifts retried by Cholesky
        // (much cheaper than an eigen-decomposition).
        let mut mu = 1e-3 * scale0;
        for _ in 0..30 {
            let mut shifted = w.clone();
            for i in 0..w.nrows() {
                shifted[(i, i)] += mu;
            }
            if let Some(ch) = shifted.cholesky() {
                return (ch.solve(rhs), false);
            }
            mu *= 4.0;
        }
    }
    let eig = w.clone().symmetric_eigen();
    let (imin, lmin) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .fold(
            (0, f64::INFINITY),
            |a, (i, &l)| if l < a.1 { (i, l) } else { a },
        );
    let scale = eig.eigenvalues.iter().fold(0.0_f64, |a, &l| a.max(l.abs()));
    let mu = -1.5 * lmin + 1e-8 * scale;
    let mut shifted = w.clone();
    for i in 0..w.nrows() {
        shifted[(i, i)] += mu;
    }
    let mut p = match shifted.cholesky() {
        Some(ch) => ch.solve(rhs),
        None => rhs / scale.max(1e-300),
    };
    if rg < 1e3 * grad_tol.max(1e-12) {
        // At a saddle: move along the eigenvector of negative curvature, in
        // the direction that does not oppose the (tiny) gradient.
        let v = eig.eigenvectors.column(imin).into_owned();
        let sgn = if v.dot(rhs) >= 0.0 { 1.0 } else { -1.0 };
        p += v * (0.1 * sgn);
    }
    (p, false)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// min −x² + y² on the unit circle: minima at (±1, 0), maxima at (0, ±1).
    struct Quad;
    impl ConstrainedProblem for Quad {
        fn dim(&self) -> usize {
            2
        }
        fn n_constraints(&self) -> usize {
            1
        }
        fn value(&self, x: &[f64]) -> f64 {
            -x[0] * x[0] + x[1] * x[1]
        }
        fn derivatives(&self, x: &[f64], g: &mut DVector<f64>, h: &mut DMatrix<f64>) -> f64 {
            g[0] = -2.0 * x[0];
            g[1] = 2.0 * x[1];
            h[(0, 0)] = -2.0;
            h[(1, 1)] = 2.0;
            self.value(x)
        }
        fn constraints(&self, x: &[f64]) -> DVector<f64> {
            DVector::from_vec(vec![x[0] * x[0] + x[1] * x[1] - 1.0])
        }
        fn constraint_jacobian_t(&self, x: &[f64]) -> DMatrix<f64> {
            DMatrix::from_vec(2, 1, vec![2.0 * x[0], 2.0 * x[1]])
        }
        fn add_constraint_hessians(&self, _x: &[f64], l: &[f64], h: &mut DMatrix<f64>) {
            h[(0, 0)] += 2.0 * l[0];
            h[(1, 1)] += 2.0 * l[0];
        }
    }

    #[test]
    fn escapes_a_saddle_to_a_minimum() {
        // (0, 1) is a constrained stationary point (a maximum along the circle).
        let r = minimise(&Quad, &[0.0, 1.0], &SqpOptions::default());
        assert!(r.converged, "{}", r.stop_reason);
        assert!(
            (r.x[0].abs() - 1.0).abs() < 1e-9 && r.x[1].abs() < 1e-9,
            "{:?}",
            r.x
        );
        assert!((r.value + 1.0).abs() < 1e-12);
    }
}
