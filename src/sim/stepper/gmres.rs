//! GMRES (Saad & Schultz, SIAM J. Sci. Stat. Comput. 1986) for the coupled
//! step of several cells: (I − L) z = b, with L z the cells' response
//! (their own factored solves) to the flow the others' forces induce.
//!
//! Written by hand: the system is small (3N per cell), dense and given
//! only as a closure, and no well-kept crate offers a matrix-free GMRES
//! over nalgebra vectors. Arnoldi with modified Gram–Schmidt (plus one
//! re-orthogonalisation pass, which keeps the basis orthogonal when the
//! residual drops by many orders), Givens rotations for the small
//! least-squares problem, no restarts: the caller bounds the iterations
//! and treats a miss as a failed step.
//!
//! Why not the fixed-point (Jacobi) iteration z ← b + L z: near a contact
//! the two membranes sit a small fraction of their wavelengths apart, so a
//! force on one moves the other almost as much as itself (S_ij ≈ S_ii),
//! and under the stiff adhesion L's spectral radius reaches 1 and beyond
//! (measured: the sweep-to-sweep change growing ×1.3 per sweep at
//! Δt ≈ 0.1 for τ 0.60/0.60 at ε_ad 1.16 µJ/m²). GMRES converges whatever
//! the spectral radius, in as many iterations as L has distinct clusters
//! of eigenvalues.

use nalgebra::{DMatrix, DVector};

/// The outcome of [`gmres`].
#[derive(Debug, Clone)]
pub(crate) struct GmresResult {
    /// The approximate solution.
    pub(crate) x: DVector<f64>,
    /// Iterations (applications of the operator, not counting the initial residual).
    pub(crate) iterations: usize,
    /// Final residual norm over the right-hand side's norm.
    pub(crate) relative_residual: f64,
    /// Reached the tolerance.
    pub(crate) converged: bool,
}

/// Solve A x = b from the guess `x0`, with `apply(v)` = A v, to a residual
/// below `tol`·|b| in at most `max_iter` iterations.
pub(crate) fn gmres(
    apply: impl Fn(&DVector<f64>) -> DVector<f64>,
    b: &DVector<f64>,
    x0: DVector<f64>,
    tol: f64,
    max_iter: usize,
) -> GmresResult {
    let bnorm = b.norm();
    if bnorm == 0.0 {
        return GmresResult {
            x: DVector::zeros(b.len()),
            iterations: 0,
            relative_residual: 0.0,
            converged: true,
        };
    }
    let r0 = b - apply(&x0);
    let beta = r0.norm();
    let mut out = GmresResult {
        x: x0,
        iterations: 0,
        relative_residual: beta / bnorm,
        converged: beta <= tol * bnorm,
    };
    if out.converged || max_iter == 0 {
        return out;
    }
    let mut basis = vec![r0 / beta];
    let mut h = DMatrix::zeros(max_iter + 1, max_iter);
    let mut rot: Vec<(f64, f64)> = Vec::with_capacity(max_iter);
    let mut g = DVector::zeros(max_iter + 1);
    g[0] = beta;
    let mut k = 0;
    while k < max_iter {
        let mut w = apply(&basis[k]);
        orthogonalise(&mut w, &basis, &mut h, k);
        let wn = w.norm();
        h[(k + 1, k)] = wn;
        for (i, &(c, s)) in rot.iter().enumerate() {
            let (a, b) = (h[(i, k)], h[(i + 1, k)]);
            h[(i, k)] = c * a + s * b;
            h[(i + 1, k)] = -s * a + c * b;
        }
        let (c, s) = givens(h[(k, k)], h[(k + 1, k)]);
        h[(k, k)] = c * h[(k, k)] + s * h[(k + 1, k)];
        h[(k + 1, k)] = 0.0;
        g[k + 1] = -s * g[k];
        g[k] *= c;
        rot.push((c, s));
        k += 1;
        out.relative_residual = g[k].abs() / bnorm;
        if out.relative_residual <= tol || wn == 0.0 {
            break;
        }
        basis.push(w / wn);
    }
    let y = back_substitute(&h, &g, k);
    for (i, yi) in y.iter().enumerate() {
        out.x.axpy(*yi, &basis[i], 1.0);
    }
    out.iterations = k;
    out.converged = out.relative_residual <= tol;
    out
}

/// Modified Gram–Schmidt of `w` against `basis`, twice, the coefficients
/// summed into column `k` of `h`.
fn orthogonalise(w: &mut DVector<f64>, basis: &[DVector<f64>], h: &mut DMatrix<f64>, k: usize) {
    for _ in 0..2 {
        for (i, v) in basis.iter().enumerate() {
            let c = v.dot(w);
            h[(i, k)] += c;
            w.axpy(-c, v, 1.0);
        }
    }
}

/// (c, s) with [c s; −s c] [a; b] = [r; 0].
fn givens(a: f64, b: f64) -> (f64, f64) {
    if b == 0.0 {
        (1.0, 0.0)
    } else {
        let r = a.hypot(b);
        (a / r, b / r)
    }
}

/// y from the upper triangular k × k part of `h`: h y = g.
fn back_substitute(h: &DMatrix<f64>, g: &DVector<f64>, k: usize) -> Vec<f64> {
    let mut y = vec![0.0; k];
    for i in (0..k).rev() {
        let s: f64 = (i + 1..k).map(|j| h[(i, j)] * y[j]).sum();
        y[i] = (g[i] - s) / h[(i, i)];
    }
    y
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// I − L with L random of spectral radius well above 1: the fixed-point
    /// iteration diverges, GMRES must still give the LU solution.
    fn system(n: usize, radius: f64, seed: u64) -> (DMatrix<f64>, DVector<f64>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let l = DMatrix::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
        let rho = l
            .complex_eigenvalues()
            .iter()
            .map(|z| z.norm())
            .fold(0.0, f64::max);
        let a = DMatrix::identity(n, n) - l * (radius / rho);
        let b = DVector::from_fn(n, |_, _| rng.random_range(-1.0..1.0));
        (a, b)
    }

    #[test]
    fn matches_the_direct_solve_where_fixed_point_iteration_diverges() {
        let (a, b) = system(40, 1.5, 3);
        let want = a.clone().lu().solve(&b).unwrap();
        let r = gmres(|v| &a * v, &b, DVector::zeros(40), 1e-12, 40);
        assert!(r.converged, "{r:?}");
        assert!(
            (&r.x - &want).amax() < 1e-9 * want.amax(),
            "{:?}",
            r.x - want
        );
        assert!((r.relative_residual - (&b - &a * &r.x).norm() / b.norm()).abs() < 1e-12);
    }

    #[test]
    fn a_good_guess_and_few_eigenvalue_clusters_need_few_iterations() {
        // I + a rank-3 perturbation: at most 4 distinct eigenvalues.
        let n = 50;
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let u = DMatrix::from_fn(n, 3, |_, _| rng.random_range(-1.0..1.0));
        let w = DMatrix::from_fn(3, n, |_, _| rng.random_range(-1.0..1.0));
        let a = DMatrix::identity(n, n) + &u * &w;
        let b = DVector::from_fn(n, |_, _| rng.random_range(-1.0..1.0));
        let r = gmres(|v| &a * v, &b, DVector::zeros(n), 1e-12, 20);
        assert!(r.converged && r.iterations <= 4, "{r:?}");
        let exact = a.clone().lu().solve(&b).unwrap();
        let again = gmres(|v| &a * v, &b, exact.clone(), 1e-12, 20);
        assert_eq!(again.iterations, 0);
        assert_eq!(again.x, exact);
    }

    #[test]
    fn reports_a_miss_within_the_iteration_bound() {
        let (a, b) = system(30, 1.5, 9);
        let r = gmres(|v| &a * v, &b, DVector::zeros(30), 1e-14, 3);
        assert!(!r.converged && r.iterations == 3);
        // The reported residual is the true one of the returned iterate.
        let true_res = (&b - &a * &r.x).norm() / b.norm();
        assert!(
            (r.relative_residual - true_res).abs() < 1e-10,
            "{r:?} {true_res}"
        );
    }
}
