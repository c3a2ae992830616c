//! Equality-constrained Newton (SQP) with an exact Hessian, by the null-space
//! method (Nocedal & Wright, "Numerical Optimization", 2nd ed., §18.1 and
//! §16.2): at each iterate the constraint Jacobian is factored J^T = Q [R; 0]
//! by m Householder reflectors (m is small: a few constraints per cell), the
//! Lagrangian Hessian is rotated into that basis in O(m n²), and the step's
//! null-space part solves the reduced system (Z^T W Z + μ I) p_z = −r by
//! Cholesky, with least-squares multipliers at every iterate.
//! Globalisation: Levenberg–Marquardt damping μ adapted by the ratio of the
//! actual to the predicted decrease of the ℓ1 merit f + ρ‖c‖₁ (a trust
//! region in disguise, §4.3), with a second-order correction onto the
//! constraints for a rejected step (§15.6). μ = 0 once the model is trusted:
//! pure Newton, quadratic convergence. The damping makes soft modes (one
//! cell sliding on another, the buckling mode near its threshold) take
//! Newton steps rather than gradient steps scaled by the stiffest mode — a
//! fixed Levenberg shift from the Hessian's diagonal crawled there for
//! hundreds of iterations. A stationary point whose reduced Hessian is not
//! positive definite (the flat contact above the buckling threshold) is
//! left along the direction of most negative curvature, so the iteration
//! ends at minima, not saddles.
//!
//! The linear algebra of an iteration is behind the `Algebra` trait:
//! dense (`dense.rs`) for one or two cells, blocked (`block.rs`: per-cell
//! null spaces, envelope Cholesky) when the
//! problem declares a [`BlockStructure`] of three or more blocks, at O(n b²)
//! instead of O(n³) for a rouleau. The two reach the same minimum; their
//! steps agree where the Hessian is positive definite along the global
//! gauge direction too (the blocked algebra factors one direction more, so
//! it raises the damping there where the dense one may not; tested equal on
//! a 3-cell LJ problem).
//!
//! Written by hand because no crate offers a dense equality-constrained
//! Newton with negative-curvature handling (argmin's trust region is
//! unconstrained).

use super::block::BlockAlgebra;
pub(crate) use super::block::BlockStructure;
use super::dense::DenseAlgebra;
use crate::sim::stop::StopReason;
use nalgebra::{DMatrix, DVector};

/// A smooth objective with equality constraints c(x) = 0.
pub(crate) trait ConstrainedProblem {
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
    /// The problem's block structure, when it has one (see [`BlockStructure`]).
    fn blocks(&self) -> Option<BlockStructure> {
        None
    }
}

/// The linear algebra of one iteration, in the rotated basis of the
/// null-space method: steps `dt` are rotated full vectors (range part fixed
/// by the linearised constraints, null part free), mapped back by `apply_q`.
pub(super) trait Algebra {
    /// The range-space step exists (the constraints are not degenerate).
    fn range_ok(&self) -> bool;
    /// The reduced Hessian is positive definite.
    fn is_minimum(&self) -> bool;
    /// Largest |diagonal| of the reduced Hessian (the damping's scale).
    fn scale(&self) -> f64;
    /// The step of the reduced system shifted by μ, if positive definite.
    fn damped_step(&self, mu: f64) -> Option<DVector<f64>>;
    /// The direction of most negative curvature of the reduced Hessian, in
    /// null-space coordinates, oriented downhill.
    fn curvature_direction(&self) -> DVector<f64>;
    /// The rotated step with null-space part `pz` (plus the range step).
    fn full_step(&self, pz: &DVector<f64>) -> DVector<f64>;
    /// dt ← Q dt.
    fn apply_q(&self, dt: &mut DVector<f64>);
    /// The quadratic model (∇f + Jλ)·dt + ½ dt·W dt of the Lagrangian.
    fn model(&self, dt: &DVector<f64>) -> f64;
    /// The range step back onto c = 0 from a point with violation `c`.
    fn correction(&self, c: &DVector<f64>) -> Option<DVector<f64>>;
}

/// The data of an iterate an [`Algebra`] is built from: the point, the
/// objective's gradient, the constraint values and the last multipliers
/// (kept when the new ones cannot be solved for).
#[derive(Clone, Copy)]
pub(super) struct Iterate<'a> {
    pub(super) x: &'a [f64],
    pub(super) grad: &'a DVector<f64>,
    pub(super) c: &'a DVector<f64>,
    pub(super) prev_lambda: &'a [f64],
}

/// What an [`Algebra`] constructor hands back besides itself.
pub(super) struct Setup<A> {
    pub(super) alg: A,
    pub(super) lambda: Vec<f64>,
    pub(super) rg: f64,
}

/// Tolerances and limits of [`minimise`].
#[derive(Debug, Clone, Copy)]
pub struct SqpOptions {
    /// Stop when the reduced gradient's max-norm is below this.
    pub(crate) grad_tol: f64,
    /// … and the constraint violation's max-norm is below this.
    pub(crate) constraint_tol: f64,
    /// Iteration limit.
    pub(crate) max_iter: usize,
    /// Largest allowed max-norm of one step.
    pub(crate) max_step: f64,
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
pub(crate) struct SqpResult {
    /// Final variables.
    pub(crate) x: Vec<f64>,
    /// Final objective value.
    pub(crate) value: f64,
    /// Newton iterations taken.
    pub(crate) iterations: usize,
    /// True when the tolerances were met at a point with positive-definite reduced Hessian.
    pub(crate) converged: bool,
    /// Final reduced-gradient max-norm.
    pub(crate) reduced_gradient: f64,
    /// Final constraint-violation max-norm.
    pub(crate) constraint_violation: f64,
    /// Why it stopped.
    pub(crate) stop_reason: StopReason,
}

/// Largest |diagonal entry| of `m` (at least 1e-300): the damping's scale.
pub(super) fn max_abs_diagonal(m: &DMatrix<f64>) -> f64 {
    m.diagonal()
        .iter()
        .fold(0.0_f64, |a, &d| a.max(d.abs()))
        .max(1e-300)
}

/// The eigenvector of the lowest eigenvalue of the symmetric `m`.
pub(super) fn lowest_eigenvector(m: DMatrix<f64>) -> DVector<f64> {
    let eig = m.symmetric_eigen();
    let (imin, _) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .fold(
            (0, f64::INFINITY),
            |a, (i, &l)| if l < a.1 { (i, l) } else { a },
        );
    eig.eigenvectors.column(imin).into_owned()
}

pub(super) fn max_abs(v: &DVector<f64>) -> f64 {
    v.iter().fold(0.0, |a, &b| a.max(b.abs()))
}

/// The Lagrangian ℓ1 merit f + λ·c + ρ‖c‖₁ at fixed λ. With the λ·c term
/// the quadratic model q(d) = (∇f + Jλ)·d + ½ d·W d is accurate to second
/// order along steps that keep the linearised constraints, so the ratio test
/// does not reject good Newton steps for their constraint curvature (the
/// Maratos effect that a plain ℓ1 merit suffers).
fn merit(p: &dyn ConstrainedProblem, x: &[f64], lambda: &[f64], rho: f64) -> f64 {
    let c = p.constraints(x);
    p.value(x)
        + c.iter()
            .zip(lambda)
            .map(|(ci, li)| li * ci + rho * ci.abs())
            .sum::<f64>()
}

/// The iteration's algebra: blocked when the problem has at least three
/// blocks (two are as dense as one), dense otherwise.
fn algebra(
    p: &dyn ConstrainedProblem,
    it: &Iterate,
    hess: &mut DMatrix<f64>,
) -> Setup<Box<dyn Algebra>> {
    fn boxed<A: Algebra + 'static>(s: Setup<A>) -> Setup<Box<dyn Algebra>> {
        Setup {
            alg: Box::new(s.alg),
            lambda: s.lambda,
            rg: s.rg,
        }
    }
    match p.blocks().filter(|b| b.len() >= 3) {
        Some(b) => boxed(BlockAlgebra::new(p, &b, it, hess)),
        None => boxed(DenseAlgebra::new(p, it, hess)),
    }
}

/// Minimise `p` from `x0`. Never panics on a bad problem: non-finite values
/// end the iteration with `converged = false` and the reason.
pub(crate) fn minimise(p: &dyn ConstrainedProblem, x0: &[f64], opts: &SqpOptions) -> SqpResult {
    let n = p.dim();
    let m = p.n_constraints();
    let mut x = x0.to_vec();
    let mut lambda = vec![0.0; m];
    let mut grad = DVector::zeros(n);
    let mut hess = DMatrix::zeros(n, n);
    let mut value = f64::NAN;
    let mut rg = f64::INFINITY;
    let mut cv = f64::INFINITY;
    let mut damping = Damping::default();
    for it in 0..opts.max_iter {
        hess.fill(0.0);
        value = p.derivatives(&x, &mut grad, &mut hess);
        let c = p.constraints(&x);
        let it_data = Iterate {
            x: &x,
            grad: &grad,
            c: &c,
            prev_lambda: &lambda,
        };
        let setup = algebra(p, &it_data, &mut hess);
        let alg = setup.alg;
        (lambda, rg) = (setup.lambda, setup.rg);
        cv = max_abs(&c);
        if !(value.is_finite() && rg.is_finite() && cv.is_finite()) {
            let why = StopReason::NonFinite;
            return finish(x, value, it, false, rg, cv, why);
        }
        if !alg.range_ok() {
            let why = StopReason::DegenerateConstraints;
            return finish(x, value, it, false, rg, cv, why);
        }
        let stationary = rg < opts.grad_tol && cv < opts.constraint_tol;
        if stationary && alg.is_minimum() {
            return finish(x, value, it, true, rg, cv, StopReason::Converged);
        }
        let step = Step {
            p,
            alg: alg.as_ref(),
            c1: c.iter().map(|v| v.abs()).sum(),
            lc: c.iter().zip(&lambda).map(|(ci, li)| ci * li).sum(),
            lambda: &lambda,
            rho: 2.0 * lambda.iter().fold(0.0_f64, |a, &b| a.max(b.abs())) + 1e-6,
            value,
            max_step: opts.max_step,
        };
        let moved = if stationary {
            // A stationary point that is not a minimum: leave it along the
            // direction of most negative curvature.
            step.negative_curvature(&x)
        } else {
            step.damped(&x, &mut damping)
        };
        match moved {
            Some(xn) => x = xn,
            None => {
                let why = if damping.exhausted {
                    StopReason::DampingLimit
                } else {
                    StopReason::NoDescent
                };
                let ok = cv < opts.constraint_tol.max(1e-10) && rg < 1e3 * opts.grad_tol;
                return finish(x, value, it, ok, rg, cv, why);
            }
        }
    }
    finish(
        x,
        value,
        opts.max_iter,
        false,
        rg,
        cv,
        StopReason::IterationLimit,
    )
}

/// Levenberg–Marquardt damping of the reduced Hessian, adapted by the ratio
/// of actual to predicted merit decrease (a trust region in disguise:
/// Nocedal & Wright §4.3 and §18.5). Undamped steps are pure Newton, so the
/// iteration converges quadratically once the model is trusted; soft modes
/// (sliding of one cell on another, the buckling mode near its threshold)
/// get Newton steps instead of gradient steps scaled by the stiffest mode.
#[derive(Debug, Default)]
struct Damping {
    mu: f64,
    exhausted: bool,
}

/// A trial point of [`Step::damped`].
struct Trial {
    x: Vec<f64>,
    pred: f64,
    ratio: f64,
    /// The predicted change is at the rounding level: accept without a ratio.
    tiny: bool,
}

impl Trial {
    fn acceptable(&self) -> bool {
        self.tiny || (self.pred > 0.0 && self.ratio > 1e-4)
    }
}

/// The data of one iteration's step computation.
struct Step<'a> {
    p: &'a dyn ConstrainedProblem,
    alg: &'a dyn Algebra,
    c1: f64,
    lc: f64,
    lambda: &'a [f64],
    rho: f64,
    value: f64,
    max_step: f64,
}

impl Step<'_> {
    /// The step in the original variables from a rotated step `dt`, capped
    /// to `max_step`; with the predicted merit decrease of the quadratic model.
    fn assemble(&self, mut dt: DVector<f64>) -> (DVector<f64>, f64) {
        let mut d = dt.clone();
        self.alg.apply_q(&mut d);
        let dmax = max_abs(&d);
        let s = if dmax > self.max_step {
            self.max_step / dmax
        } else {
            1.0
        };
        d *= s;
        dt *= s;
        (d, -self.alg.model(&dt))
    }

    fn merit(&self, x: &[f64]) -> f64 {
        merit(self.p, x, self.lambda, self.rho)
    }

    /// Project back onto the constraints (second-order correction, N&W §15.6).
    fn corrected(&self, xt: &[f64]) -> Option<Vec<f64>> {
        let mut dc = self.alg.correction(&self.p.constraints(xt))?;
        self.alg.apply_q(&mut dc);
        Some(xt.iter().zip(dc.iter()).map(|(a, b)| a + b).collect())
    }

    /// Evaluate a trial point: the penalty's change is taken as evaluated
    /// (‖c‖₁ is not smooth and the step's own curvature regenerates
    /// violations of the size of the quadratic terms, which a linearised
    /// penalty model would predict as removed), the Lagrangian's change is
    /// compared with its quadratic model `pred_lagrangian`.
    fn trial(&self, x: Vec<f64>, pred_lagrangian: f64) -> Trial {
        let c = self.p.constraints(&x);
        let lagrangian = self.p.value(&x)
            + c.iter()
                .zip(self.lambda)
                .map(|(ci, li)| ci * li)
                .sum::<f64>();
        let penalty = self.rho * c.iter().map(|v| v.abs()).sum::<f64>();
        let dpen = self.rho * self.c1 - penalty;
        let actual = (self.value + self.lc - lagrangian) + dpen;
        let pred = pred_lagrangian + dpen;
        let tiny = 1e-14 * (1.0 + self.value.abs());
        Trial {
            x,
            pred,
            ratio: if lagrangian.is_finite() {
                actual / pred
            } else {
                f64::NEG_INFINITY
            },
            tiny: pred.abs() < tiny && lagrangian.is_finite(),
        }
    }

    /// A damped Newton step accepted by the ratio test; adapts `damping`.
    fn damped(&self, x: &[f64], damping: &mut Damping) -> Option<Vec<f64>> {
        let floor = 1e-10 * self.alg.scale();
        for _ in 0..60 {
            let mu = damping.mu;
            let Some(dt) = self.alg.damped_step(mu) else {
                damping.mu = (4.0 * mu).max(floor);
                continue;
            };
            let (d, pred_lagrangian) = self.assemble(dt);
            let xt: Vec<f64> = x.iter().zip(d.iter()).map(|(a, b)| a + b).collect();
            let mut best = self.trial(xt, pred_lagrangian);
            if !best.acceptable() {
                if let Some(t) = self
                    .corrected(&best.x)
                    .map(|xs| self.trial(xs, pred_lagrangian))
                {
                    if t.acceptable() {
                        best = t;
                    }
                }
            }
            if best.acceptable() {
                // Trusted: relax the damping, back to pure Newton below the floor.
                if best.ratio > 0.5 {
                    damping.mu = if mu / 3.0 < floor { 0.0 } else { mu / 3.0 };
                } else if best.ratio < 0.25 {
                    damping.mu = (2.0 * mu).max(floor);
                }
                return Some(best.x);
            }
            damping.mu = (3.0 * mu).max(floor);
        }
        damping.exhausted = true;
        None
    }

    /// At a stationary point with an indefinite reduced Hessian: a step
    /// along the eigenvector of most negative curvature, halved until the
    /// merit decreases.
    fn negative_curvature(&self, x: &[f64]) -> Option<Vec<f64>> {
        let v = self.alg.curvature_direction();
        let m0 = self.value + self.lc + self.rho * self.c1;
        let mut a = 0.1;
        for _ in 0..30 {
            let (d, _) = self.assemble(self.alg.full_step(&(&v * a)));
            let xt: Vec<f64> = x.iter().zip(d.iter()).map(|(p, q)| p + q).collect();
            if self.merit(&xt) < m0 {
                return Some(xt);
            }
            a *= 0.5;
        }
        None
    }
}

#[allow(clippy::too_many_arguments)]
fn finish(
    x: Vec<f64>,
    value: f64,
    iterations: usize,
    converged: bool,
    reduced_gradient: f64,
    constraint_violation: f64,
    why: StopReason,
) -> SqpResult {
    SqpResult {
        x,
        value,
        iterations,
        converged,
        reduced_gradient,
        constraint_violation,
        stop_reason: why,
    }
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
