//! Bending force of the 2D Helfrich energy (paper eq. membrane_forces) in the
//! form f_b = −κ_B X_ssss, with the remaining −(3/2)κ_B (c² X_s)_s part of
//! the paper's force absorbed into the tension (σ = ζ + (3/2)κ_B c² up to
//! sign conventions; see `tension`): Veerapaneni et al. 2009, eq. (2.4).
//! Sign conventions are those of `geometry`: for a circle, −κX_ssss =
//! −(κ/R³) n, an inward pull balanced by the tension.

use super::geometry::Spectral;
#[cfg(test)]
use super::geometry::{Curve, Geometry};
use nalgebra::DMatrix;
use rustfft::num_complex::Complex;
use std::f64::consts::PI;

/// −κ X_ssss at the points, with the exact (local) arclength derivative.
#[cfg(test)]
pub(crate) fn bending_force(
    curve: &Curve,
    sp: &Spectral,
    geom: &Geometry,
    kappa: f64,
) -> (Vec<f64>, Vec<f64>) {
    let d4 = |f: &[f64]| {
        let mut g = f.to_vec();
        for _ in 0..4 {
            g = curve.arclength_derivative(sp, geom, &g);
        }
        g.iter().map(|v| -kappa * v).collect::<Vec<f64>>()
    };
    (d4(&curve.x), d4(&curve.y))
}

/// The matrix of d⁴/ds⁴ for points equispaced in arclength on a curve of
/// perimeter `perimeter` (symbol (2πk/L)⁴, circulant).
pub(crate) fn d4_matrix(sp: &Spectral, perimeter: f64) -> DMatrix<f64> {
    let q = 2.0 * PI / perimeter;
    circulant(sp, |k| Complex::new((q * k as f64).powi(4), 0.0))
}

/// The dense circulant matrix of a Fourier multiplier.
pub(crate) fn circulant(sp: &Spectral, symbol: impl Fn(i64) -> Complex<f64>) -> DMatrix<f64> {
    let n = sp.len();
    let col = sp.circulant_column(symbol);
    DMatrix::from_fn(n, n, |i, j| col[(i + n - j) % n])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circle_force_is_inward_and_energy_gradient() {
        let (r, n) = (2.0, 64);
        let t: Vec<f64> = (0..n).map(|j| 2.0 * PI * j as f64 / n as f64).collect();
        let c = Curve::new(
            t.iter().map(|t| r * t.cos()).collect(),
            t.iter().map(|t| r * t.sin()).collect(),
        );
        let sp = Spectral::new(n);
        let g = c.geometry_with(&sp);
        let (fx, fy) = bending_force(&c, &sp, &g, 1.0);
        for i in 0..n {
            let fn_ = fx[i] * g.nx[i] + fy[i] * g.ny[i];
            assert!((fn_ + 1.0 / r.powi(3)).abs() < 1e-10, "{fn_}");
        }
        // d4 matrix reproduces the spectral 4th derivative on equispaced points.
        let m = d4_matrix(&sp, c.perimeter());
        let v = &m * nalgebra::DVector::from_vec(c.x.clone());
        for i in 0..n {
            assert!((-v[i] - fx[i]).abs() < 1e-10);
        }
    }
}
