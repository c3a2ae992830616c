//! Stokes single-layer potential of the 2D Stokeslet, viscosity ratio 1
//! (paper eq. velocity_integral_depletion with λ = 1, so the double layer
//! vanishes): u(x) = 1/(4πµ) ∮ G(x, y) f(y) ds(y), G = −ln|r| I + r⊗r/|r|²,
//! r = x − y.
//!
//! Self-interaction: the log singularity is integrated by Kress's product
//! quadrature (R. Kress, "Linear Integral Equations", 3rd ed., §12.3;
//! Veerapaneni et al. 2009 §3.2), spectrally accurate:
//! ∫₀^{2π} ln(4 sin²((t − α)/2)) φ(α) dα ≈ Σ_j R_j(t) φ(α_j),
//! R_j(t) = −(2π/n) Σ_{m=1}^{n−1} cos(m(t − α_j))/m − (π/n²) cos(n(t − α_j)),
//! n = N/2, which is exact for trigonometric polynomials of degree < n
//! because ∫ ln(4 sin²(α/2)) e^{imα} dα = −2π/|m| (m ≠ 0), 0 (m = 0). The
//! remainder −½ ln(|r|²/(4 sin²((t − α)/2))) and r⊗r/|r|² are smooth and
//! use the trapezoid rule, with diagonal limits −ln|X_α| and t⊗t.
//!
//! Other cells: the trapezoid rule, whose error at distance d from a source
//! of point spacing h is ~e^{−2πd/h}; targets closer than
//! [`NEAR_FIELD_SPACINGS`] spacings use a source upsampled ×[`NEAR_UPSAMPLE`]
//! by FFT, pushing that error down accordingly.
//!
//! Written by hand (no crate does boundary integrals). Any consistent units.

use super::geometry::{resample_periodic, Curve, Geometry};
use nalgebra::DMatrix;
use std::f64::consts::PI;

/// Targets closer than this many source spacings use the upsampled source.
pub(crate) const NEAR_FIELD_SPACINGS: f64 = 5.0;
/// Upsampling factor of the near-field source.
pub(crate) const NEAR_UPSAMPLE: usize = 4;

/// Kress weights R(d) for index distance d = (i − j) mod N, N even.
pub(crate) fn kress_weights(npts: usize) -> Vec<f64> {
    let n = npts / 2;
    (0..npts)
        .map(|d| {
            let t = 2.0 * PI * d as f64 / npts as f64;
            let s: f64 = (1..n).map(|m| (m as f64 * t).cos() / m as f64).sum();
            -(2.0 * PI / n as f64) * s - PI / (n * n) as f64 * (n as f64 * t).cos()
        })
        .collect()
}

/// The self-interaction matrix S (2N × 2N), velocity = S · force density,
/// unknowns ordered [f_x(0..N), f_y(0..N)], for viscosity `mu`.
pub(crate) fn single_layer_matrix(curve: &Curve, geom: &Geometry, mu: f64) -> DMatrix<f64> {
    let n = curve.len();
    let w = kress_weights(n);
    let h = 2.0 * PI / n as f64;
    let pre = 1.0 / (4.0 * PI * mu);
    let mut s = DMatrix::zeros(2 * n, 2 * n);
    for i in 0..n {
        for j in 0..n {
            let d = (i + n - j) % n;
            let (lg, rxx, rxy, ryy);
            if i == j {
                lg = -geom.speed[i].ln();
                rxx = geom.tx[i] * geom.tx[i];
                rxy = geom.tx[i] * geom.ty[i];
                ryy = geom.ty[i] * geom.ty[i];
            } else {
                let rx = curve.x[i] - curve.x[j];
                let ry = curve.y[i] - curve.y[j];
                let r2 = rx * rx + ry * ry;
                let sn = (0.5 * h * d as f64).sin();
                lg = -0.5 * (r2 / (4.0 * sn * sn)).ln();
                rxx = rx * rx / r2;
                rxy = rx * ry / r2;
                ryy = ry * ry / r2;
            }
            let sj = geom.speed[j] * pre;
            let diag = -0.5 * w[d] + h * lg;
            s[(i, j)] = sj * (diag + h * rxx);
            s[(i, j + n)] = sj * h * rxy;
            s[(i + n, j)] = sj * h * rxy;
            s[(i + n, j + n)] = sj * (diag + h * ryy);
        }
    }
    s
}

/// Velocity at `targets` (x, y) induced by force density (fx, fy) on the
/// points of `source` (not containing the targets), trapezoid rule with the
/// near-field upsampling described in the module header.
pub(crate) fn single_layer_eval(
    source: &Curve,
    fx: &[f64],
    fy: &[f64],
    tx: &[f64],
    ty: &[f64],
    mu: f64,
) -> (Vec<f64>, Vec<f64>) {
    let n = source.len();
    let spacing = source.perimeter() / n as f64;
    let near_d2 = (NEAR_FIELD_SPACINGS * spacing).powi(2);
    let coarse = Quadrature::new(source, fx, fy);
    let mut fine: Option<Quadrature> = None;
    let mut ux = vec![0.0; tx.len()];
    let mut uy = vec![0.0; tx.len()];
    for k in 0..tx.len() {
        let near =
            (0..n).any(|j| (source.x[j] - tx[k]).powi(2) + (source.y[j] - ty[k]).powi(2) < near_d2);
        let q = if near {
            fine.get_or_insert_with(|| {
                let m = NEAR_UPSAMPLE * n;
                let up = source.resample(m);
                Quadrature::new(&up, &resample_periodic(fx, m), &resample_periodic(fy, m))
            })
        } else {
            &coarse
        };
        let (a, b) = q.velocity(tx[k], ty[k]);
        ux[k] = a / (4.0 * PI * mu);
        uy[k] = b / (4.0 * PI * mu);
    }
    (ux, uy)
}

/// Trapezoid nodes: positions and force × ds weights.
struct Quadrature {
    x: Vec<f64>,
    y: Vec<f64>,
    wx: Vec<f64>,
    wy: Vec<f64>,
}

impl Quadrature {
    fn new(c: &Curve, fx: &[f64], fy: &[f64]) -> Self {
        let g = c.geometry();
        let h = 2.0 * PI / c.len() as f64;
        Quadrature {
            x: c.x.clone(),
            y: c.y.clone(),
            wx: (0..c.len()).map(|j| fx[j] * g.speed[j] * h).collect(),
            wy: (0..c.len()).map(|j| fy[j] * g.speed[j] * h).collect(),
        }
    }

    fn velocity(&self, px: f64, py: f64) -> (f64, f64) {
        let (mut ux, mut uy) = (0.0, 0.0);
        for j in 0..self.x.len() {
            let rx = px - self.x[j];
            let ry = py - self.y[j];
            let r2 = rx * rx + ry * ry;
            let lg = -0.5 * r2.ln();
            let rf = (rx * self.wx[j] + ry * self.wy[j]) / r2;
            ux += lg * self.wx[j] + rf * rx;
            uy += lg * self.wy[j] + rf * ry;
        }
        (ux, uy)
    }
}

/// Apply S to (fx, fy).
pub(crate) fn apply(s: &DMatrix<f64>, fx: &[f64], fy: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let n = fx.len();
    let f = nalgebra::DVector::from_iterator(2 * n, fx.iter().chain(fy).copied());
    let u = s * f;
    (
        u.rows(0, n).iter().copied().collect(),
        u.rows(n, n).iter().copied().collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use rustfft::num_complex::Complex;

    fn circle(r: f64, n: usize) -> Curve {
        let t: Vec<f64> = (0..n).map(|j| 2.0 * PI * j as f64 / n as f64).collect();
        Curve::new(
            t.iter().map(|t| r * t.cos()).collect(),
            t.iter().map(|t| r * t.sin()).collect(),
        )
    }

    /// The single layer on a circle of radius R, derived in complex notation
    /// (force f = f_x + i f_y, point z = R e^{iθ}): G·F = f(½ − ln|r|) +
    /// (r/r̄) f̄/2, and on the circle r/r̄ = −e^{i(θ+θ₀)}. With
    /// ∫₀^{2π} ln|2 sin(φ/2)| e^{ikφ} dφ = −π/|k| (k ≠ 0), 0 (k = 0), a density
    /// f = Σ_k f_k e^{ikθ} gives
    /// u(θ₀) = R/(4πµ) [Σ_k λ_k f_k e^{ikθ₀} − π e^{iθ₀} conj(f_1)],
    /// λ_0 = 2π(½ − ln R), λ_k = π/|k|: every mode k ≠ 1 is an eigenfunction
    /// with eigenvalue Rλ_k/(4πµ); for k = 1 the normal force (f_1 real)
    /// gives 0 (the area cannot change) and the tangential one (f_1
    /// imaginary) R/(2µ) (rigid rotation).
    fn analytic(r: f64, mu: f64, modes: &[(i64, Complex<f64>)], theta: f64) -> Complex<f64> {
        let mut u = Complex::new(0.0, 0.0);
        for &(k, fk) in modes {
            let lam = if k == 0 {
                2.0 * PI * (0.5 - r.ln())
            } else {
                PI / k.abs() as f64
            };
            u += fk * lam * Complex::from_polar(1.0, k as f64 * theta);
            if k == 1 {
                u -= PI * Complex::from_polar(1.0, theta) * fk.conj();
            }
        }
        u * r / (4.0 * PI * mu)
    }

    #[test]
    fn circle_eigenvalues() {
        let (r, mu, n) = (3e-6, 1e-3, 64);
        let c = circle(r, n);
        let s = single_layer_matrix(&c, &c.geometry(), mu);
        let modes = [
            (0, Complex::new(0.3, -0.2)),
            (1, Complex::new(0.7, 0.4)),
            (-1, Complex::new(0.1, 0.5)),
            (2, Complex::new(-0.4, 0.2)),
            (-3, Complex::new(0.2, 0.1)),
            (7, Complex::new(0.05, -0.3)),
            (-20, Complex::new(0.1, 0.1)),
        ];
        let (mut fx, mut fy) = (vec![0.0; n], vec![0.0; n]);
        for j in 0..n {
            let th = 2.0 * PI * j as f64 / n as f64;
            let f: Complex<f64> = modes
                .iter()
                .map(|&(k, fk)| fk * Complex::from_polar(1.0, k as f64 * th))
                .sum();
            fx[j] = f.re;
            fy[j] = f.im;
        }
        let (ux, uy) = apply(&s, &fx, &fy);
        let scale = r / (4.0 * PI * mu);
        for j in 0..n {
            let th = 2.0 * PI * j as f64 / n as f64;
            let u = analytic(r, mu, &modes, th);
            assert!(
                (ux[j] - u.re).abs() < 1e-12 * scale * 30.0,
                "{j}: {} vs {}",
                ux[j],
                u.re
            );
            assert!((uy[j] - u.im).abs() < 1e-12 * scale * 30.0);
        }
    }

    #[test]
    fn off_surface_matches_self_quadrature_limit() {
        // Far field of a rigid translation: compare the trapezoid evaluation
        // with the same integral on a 16× finer source.
        let c = circle(1.0, 64);
        let fx = vec![1.0; 64];
        let fy: Vec<f64> = (0..64).map(|j| (j as f64 * 0.3).sin()).collect();
        let fine = c.resample(1024);
        let (fxf, fyf) = (resample_periodic(&fx, 1024), resample_periodic(&fy, 1024));
        for &(px, py) in &[(1.2, 0.0), (1.05, 0.3), (3.0, 2.0)] {
            let (a, b) = single_layer_eval(&c, &fx, &fy, &[px], &[py], 1.0);
            let (af, bf) = single_layer_eval(&fine, &fxf, &fyf, &[px], &[py], 1.0);
            assert!(
                (a[0] - af[0]).abs() < 1e-9 && (b[0] - bf[0]).abs() < 1e-9,
                "({px},{py}): {} {}",
                a[0],
                af[0]
            );
        }
    }
}
