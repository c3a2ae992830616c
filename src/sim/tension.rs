//! Tension and inextensibility (paper: "the velocity field along the
//! membrane has to be divergence-free"; Veerapaneni et al. 2009 §2): the
//! tension force is f_σ = (σ X_s)_s and σ is the Lagrange multiplier of the
//! local constraint Div u = X_s · u_s = 0. This file builds the two linear
//! operators as dense matrices on one cell with frozen geometry:
//! T σ = D_s(σ t) (N → 2N) and Div u = t_x D_s u_x + t_y D_s u_y (2N → N),
//! with D_s = |X_α|⁻¹ D_α spectral. Note Div = −T^T in the discrete ds-weighted
//! inner product, so the tension does no work on inextensible motions.

use super::bending::circulant;
use super::geometry::{Geometry, Spectral};
use nalgebra::DMatrix;
use rustfft::num_complex::Complex;

/// The arclength-derivative matrix D_s = diag(1/|X_α|) D_α.
pub(crate) fn ds_matrix(sp: &Spectral, geom: &Geometry) -> DMatrix<f64> {
    let n = sp.len() as i64;
    let mut d = circulant(sp, |k| {
        if 2 * k.abs() == n {
            Complex::new(0.0, 0.0)
        } else {
            Complex::new(0.0, k as f64)
        }
    });
    for i in 0..d.nrows() {
        let s = 1.0 / geom.speed[i];
        d.row_mut(i).scale_mut(s);
    }
    d
}

/// T = [D_s diag(t_x); D_s diag(t_y)] (2N × N): the tension force of σ.
pub(crate) fn tension_matrix(ds: &DMatrix<f64>, geom: &Geometry) -> DMatrix<f64> {
    let n = ds.nrows();
    let mut t = DMatrix::zeros(2 * n, n);
    for i in 0..n {
        for j in 0..n {
            t[(i, j)] = ds[(i, j)] * geom.tx[j];
            t[(i + n, j)] = ds[(i, j)] * geom.ty[j];
        }
    }
    t
}

/// Div = [diag(t_x) D_s, diag(t_y) D_s] (N × 2N): surface divergence of a velocity.
pub(crate) fn divergence_matrix(ds: &DMatrix<f64>, geom: &Geometry) -> DMatrix<f64> {
    let n = ds.nrows();
    let mut d = DMatrix::zeros(n, 2 * n);
    for i in 0..n {
        for j in 0..n {
            d[(i, j)] = geom.tx[i] * ds[(i, j)];
            d[(i, j + n)] = geom.ty[i] * ds[(i, j)];
        }
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::geometry::Curve;
    use std::f64::consts::PI;

    #[test]
    fn constant_tension_on_circle_is_inward_and_rotation_is_divergence_free() {
        let (r, n) = (1.5, 32);
        let t: Vec<f64> = (0..n).map(|j| 2.0 * PI * j as f64 / n as f64).collect();
        let c = Curve::new(
            t.iter().map(|t| r * t.cos()).collect(),
            t.iter().map(|t| r * t.sin()).collect(),
        );
        let sp = Spectral::new(n);
        let g = c.geometry_with(&sp);
        let ds = ds_matrix(&sp, &g);
        let f = tension_matrix(&ds, &g) * nalgebra::DVector::from_element(n, 2.0);
        for i in 0..n {
            // (σ X_s)_s = σ X_ss = −σ c n
            assert!((f[i] + 2.0 / r * g.nx[i]).abs() < 1e-12);
            assert!((f[i + n] + 2.0 / r * g.ny[i]).abs() < 1e-12);
        }
        // Rigid rotation u = (−y, x) and a dilation u = X (divergence 1).
        let rot = nalgebra::DVector::from_iterator(
            2 * n,
            c.y.iter().map(|v| -v).chain(c.x.iter().copied()),
        );
        let dil = nalgebra::DVector::from_iterator(2 * n, c.x.iter().chain(&c.y).copied());
        let d = divergence_matrix(&ds, &g);
        assert!((&d * rot).amax() < 1e-12);
        assert!(((&d * dil).add_scalar(-1.0)).amax() < 1e-12);
    }
}
