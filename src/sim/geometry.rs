//! Spectral geometry of closed curves (Veerapaneni, Gueyffier, Zorin & Biros,
//! J. Comput. Phys. 228 (2009), §2): a cell is N points X(α_j), α_j = 2πj/N,
//! of a periodic parameter α ∈ [0, 2π); derivatives are taken by FFT
//! (`rustfft`), integrals by the trapezoid rule, which is spectrally accurate
//! for smooth periodic integrands.
//!
//! # Sign conventions (the only place they are stated)
//! - Curves run **counter-clockwise** in a y-up frame, so the enclosed area
//!   ½∮(x y_α − y x_α) dα is positive.
//! - Unit tangent t = X_s = X_α/|X_α|; **outward** unit normal
//!   n = (t_y, −t_x) (the tangent turned clockwise by 90°).
//! - Signed curvature c = (x_α y_αα − y_α x_αα)/|X_α|³, so that t_s = −c n
//!   and n_s = c t: a circle of radius R has c = +1/R; a dimple (concave part
//!   seen from outside) has c < 0.
//! - Bending energy E_B = κ_B/2 ∮ c² ds (paper eq. Energy-Helfrich-total, no
//!   spontaneous curvature); a circle has reduced energy e = E_B L/κ_B = 2π².
//!
//! The functions work in any consistent length unit; the simulator uses SI
//! (metres) at its interfaces.

use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};
use std::f64::consts::PI;
use std::sync::Arc;

/// FFT plans and spectral operators for periodic signals of one length N.
#[derive(Clone)]
pub(crate) struct Spectral {
    n: usize,
    fwd: Arc<dyn Fft<f64>>,
    inv: Arc<dyn Fft<f64>>,
}

impl std::fmt::Debug for Spectral {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Spectral({})", self.n)
    }
}

impl Spectral {
    /// Plans for length `n` (any n ≥ 1; FFT-friendly sizes are fastest).
    pub(crate) fn new(n: usize) -> Self {
        let mut planner = FftPlanner::new();
        Spectral {
            n,
            fwd: planner.plan_fft_forward(n),
            inv: planner.plan_fft_inverse(n),
        }
    }

    /// The signal length N.
    pub(crate) fn len(&self) -> usize {
        self.n
    }

    /// Integer wavenumber of FFT bin `j`: 0, 1, …, N/2, −N/2+1, …, −1.
    pub(crate) fn wavenumber(&self, j: usize) -> i64 {
        let n = self.n as i64;
        let j = j as i64;
        if j <= n / 2 {
            j
        } else {
            j - n
        }
    }

    /// Unnormalised forward transform f̂_k = Σ_j f_j e^{−ikα_j}.
    pub(crate) fn forward(&self, f: &[f64]) -> Vec<Complex<f64>> {
        let mut buf: Vec<Complex<f64>> = f.iter().map(|&v| Complex::new(v, 0.0)).collect();
        self.fwd.process(&mut buf);
        buf
    }

    /// Inverse of [`Spectral::forward`] (divides by N), real part.
    pub(crate) fn inverse_real(&self, mut c: Vec<Complex<f64>>) -> Vec<f64> {
        self.inv.process(&mut c);
        let s = 1.0 / self.n as f64;
        c.iter().map(|z| z.re * s).collect()
    }

    /// Multiply the spectrum of `f` by `symbol(k)` (k the integer
    /// wavenumber) and transform back. The Nyquist bin gets `nyquist(k)`.
    pub(crate) fn apply_symbol(&self, f: &[f64], symbol: impl Fn(i64) -> Complex<f64>) -> Vec<f64> {
        let mut c = self.forward(f);
        for (j, z) in c.iter_mut().enumerate() {
            *z *= symbol(self.wavenumber(j));
        }
        self.inverse_real(c)
    }

    /// The `order`-th derivative d^p f/dα^p. For odd orders the Nyquist
    /// mode is dropped (its derivative is not real).
    pub(crate) fn derivative(&self, f: &[f64], order: u32) -> Vec<f64> {
        let n = self.n as i64;
        self.apply_symbol(f, |k| {
            if order % 2 == 1 && 2 * k.abs() == n {
                Complex::new(0.0, 0.0)
            } else {
                Complex::new(0.0, k as f64).powu(order)
            }
        })
    }

    /// First column of the circulant matrix of the operator with Fourier
    /// `symbol`: M_ij = col[(i − j) mod N].
    pub(crate) fn circulant_column(&self, symbol: impl Fn(i64) -> Complex<f64>) -> Vec<f64> {
        let mut e = vec![0.0; self.n];
        e[0] = 1.0;
        self.apply_symbol(&e, symbol)
    }
}

/// Trigonometric interpolation of `f` onto `m` equispaced points (m ≥ N:
/// upsampling by zero padding; m < N: truncation of the spectrum).
pub(crate) fn resample_periodic(f: &[f64], m: usize) -> Vec<f64> {
    let n = f.len();
    if m == n {
        return f.to_vec();
    }
    let sp = Spectral::new(n);
    let c = sp.forward(f);
    let mut out = vec![Complex::new(0.0, 0.0); m];
    let kmax = (n.min(m) / 2) as i64;
    for (j, z) in c.iter().enumerate() {
        let k = sp.wavenumber(j);
        if k.abs() > kmax {
            continue;
        }
        // Split an even-length Nyquist mode between ±k so the result stays real.
        let half = 2 * k.abs() == n.min(m) as i64 && n.min(m).is_multiple_of(2);
        let w = if half { 0.5 } else { 1.0 };
        let put = |k: i64| ((k + m as i64) % m as i64) as usize;
        if half {
            out[put(k)] += *z * w;
            out[put(-k)] += *z * w;
        } else {
            out[put(k)] += *z;
        }
    }
    let scale = m as f64 / n as f64;
    Spectral::new(m)
        .inverse_real(out)
        .into_iter()
        .map(|v| v * scale)
        .collect()
}

/// Value at α of the real trigonometric series with FFT coefficients `c`
/// (Nyquist mode taken as cos(Nα/2)).
fn fourier_eval(sp: &Spectral, c: &[Complex<f64>], alpha: f64) -> f64 {
    let n = sp.len();
    let step = Complex::new(alpha.cos(), alpha.sin());
    let mut e = Complex::new(1.0, 0.0);
    let mut sum = c[0].re;
    for ck in c.iter().take(n.div_ceil(2)).skip(1) {
        e *= step;
        sum += 2.0 * (ck * e).re;
    }
    if n.is_multiple_of(2) {
        sum += c[n / 2].re * (alpha * (n / 2) as f64).cos();
    }
    sum / n as f64
}

/// A closed curve: N points, counter-clockwise, not repeating the first.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    /// x coordinates.
    pub x: Vec<f64>,
    /// y coordinates.
    pub y: Vec<f64>,
}

/// Derived spectral quantities of a [`Curve`] at its points.
#[derive(Debug, Clone)]
pub(crate) struct Geometry {
    /// dx/dα.
    pub(crate) xa: Vec<f64>,
    /// dy/dα.
    pub(crate) ya: Vec<f64>,
    /// |X_α| (ds/dα).
    pub(crate) speed: Vec<f64>,
    /// Unit tangent, x component.
    pub(crate) tx: Vec<f64>,
    /// Unit tangent, y component.
    pub(crate) ty: Vec<f64>,
    /// Outward unit normal, x component (= t_y).
    pub(crate) nx: Vec<f64>,
    /// Outward unit normal, y component (= −t_x).
    pub(crate) ny: Vec<f64>,
    /// Signed curvature (+1/R on a circle).
    pub(crate) curvature: Vec<f64>,
}

impl Curve {
    /// A curve from coordinate vectors (same length).
    pub(crate) fn new(x: Vec<f64>, y: Vec<f64>) -> Self {
        debug_assert_eq!(x.len(), y.len());
        Curve { x, y }
    }

    /// Number of points N.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True when the curve has no points.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Tangent, normal, curvature at the points.
    pub(crate) fn geometry(&self) -> Geometry {
        let sp = Spectral::new(self.len());
        self.geometry_with(&sp)
    }

    /// [`Curve::geometry`] with given FFT plans.
    pub(crate) fn geometry_with(&self, sp: &Spectral) -> Geometry {
        let xa = sp.derivative(&self.x, 1);
        let ya = sp.derivative(&self.y, 1);
        let xaa = sp.derivative(&self.x, 2);
        let yaa = sp.derivative(&self.y, 2);
        let n = self.len();
        let mut g = Geometry {
            speed: vec![0.0; n],
            tx: vec![0.0; n],
            ty: vec![0.0; n],
            nx: vec![0.0; n],
            ny: vec![0.0; n],
            curvature: vec![0.0; n],
            xa,
            ya,
        };
        for i in 0..n {
            let s = g.xa[i].hypot(g.ya[i]);
            g.speed[i] = s;
            g.tx[i] = g.xa[i] / s;
            g.ty[i] = g.ya[i] / s;
            g.nx[i] = g.ty[i];
            g.ny[i] = -g.tx[i];
            g.curvature[i] = (g.xa[i] * yaa[i] - g.ya[i] * xaa[i]) / (s * s * s);
        }
        g
    }

    /// Enclosed area ½∮(x y_α − y x_α) dα (positive when counter-clockwise).
    pub(crate) fn area(&self) -> f64 {
        let g = self.geometry();
        let h = 2.0 * PI / self.len() as f64;
        0.5 * h
            * (0..self.len())
                .map(|i| self.x[i] * g.ya[i] - self.y[i] * g.xa[i])
                .sum::<f64>()
    }

    /// Perimeter ∮|X_α| dα.
    pub(crate) fn perimeter(&self) -> f64 {
        let g = self.geometry();
        2.0 * PI / self.len() as f64 * g.speed.iter().sum::<f64>()
    }

    /// Reduced area τ = 4πS/L².
    pub(crate) fn reduced_area(&self) -> f64 {
        let l = self.perimeter();
        4.0 * PI * self.area() / (l * l)
    }

    /// Bending energy κ_B/2 ∮ c² ds (per unit length in z).
    pub(crate) fn bending_energy(&self, kappa: f64) -> f64 {
        let g = self.geometry();
        let h = 2.0 * PI / self.len() as f64;
        0.5 * kappa
            * h
            * (0..self.len())
                .map(|i| g.curvature[i].powi(2) * g.speed[i])
                .sum::<f64>()
    }

    /// Reduced bending energy e = E_B L/κ_B (2π² for a circle).
    pub(crate) fn reduced_bending_energy(&self) -> f64 {
        self.bending_energy(1.0) * self.perimeter()
    }

    /// Centroid of the enclosed region.
    pub(crate) fn centroid(&self) -> [f64; 2] {
        // ∮ x² y_α /2 and −∮ y² x_α /2 are the first moments of area.
        let g = self.geometry();
        let h = 2.0 * PI / self.len() as f64;
        let a = self.area();
        let mx: f64 = (0..self.len()).map(|i| self.x[i].powi(2) * g.ya[i]).sum();
        let my: f64 = (0..self.len()).map(|i| self.y[i].powi(2) * g.xa[i]).sum();
        [0.5 * h * mx / a, -0.5 * h * my / a]
    }

    /// The same curve on `m` points by trigonometric interpolation in α.
    pub(crate) fn resample(&self, m: usize) -> Curve {
        Curve::new(resample_periodic(&self.x, m), resample_periodic(&self.y, m))
    }

    /// Arclength derivative d/ds = |X_α|⁻¹ d/dα of a field `f` on the points.
    #[cfg(test)]
    pub(crate) fn arclength_derivative(
        &self,
        sp: &Spectral,
        geom: &Geometry,
        f: &[f64],
    ) -> Vec<f64> {
        sp.derivative(f, 1)
            .iter()
            .zip(&geom.speed)
            .map(|(d, s)| d / s)
            .collect()
    }

    /// The same curve re-parametrised by `m` points equally spaced in
    /// arclength (spectral interpolation; Newton on s(α) = jL/m).
    pub(crate) fn equal_arclength(&self, m: usize) -> Curve {
        let n = self.len();
        let sp = Spectral::new(n);
        let g = self.geometry_with(&sp);
        let cs = sp.forward(&g.speed);
        let len = 2.0 * PI * cs[0].re / n as f64;
        // s(α) = mean·α + Σ_{k≠0} ŝ_k/(ik) e^{ikα} − (value at 0).
        let mut ci = cs.clone();
        ci[0] = Complex::new(0.0, 0.0);
        for (j, z) in ci.iter_mut().enumerate() {
            let k = sp.wavenumber(j);
            *z = if k == 0 || 2 * k.abs() == n as i64 {
                Complex::new(0.0, 0.0)
            } else {
                *z / Complex::new(0.0, k as f64)
            };
        }
        let mean = cs[0].re / n as f64;
        let s0 = fourier_eval(&sp, &ci, 0.0);
        let s_of = |a: f64| mean * a + fourier_eval(&sp, &ci, a) - s0;
        let cx = sp.forward(&self.x);
        let cy = sp.forward(&self.y);
        let mut xs = Vec::with_capacity(m);
        let mut ys = Vec::with_capacity(m);
        for j in 0..m {
            let target = len * j as f64 / m as f64;
            let mut a = 2.0 * PI * j as f64 / m as f64;
            for _ in 0..30 {
                let ds = fourier_eval(&sp, &cs, a);
                let da = (s_of(a) - target) / ds;
                a -= da;
                if da.abs() < 1e-15 {
                    break;
                }
            }
            xs.push(fourier_eval(&sp, &cx, a));
            ys.push(fourier_eval(&sp, &cy, a));
        }
        Curve::new(xs, ys)
    }

    /// Translate by (dx, dy).
    pub(crate) fn translated(&self, dx: f64, dy: f64) -> Curve {
        Curve::new(
            self.x.iter().map(|v| v + dx).collect(),
            self.y.iter().map(|v| v + dy).collect(),
        )
    }

    /// Scale all coordinates by `s`.
    pub fn scaled(&self, s: f64) -> Curve {
        Curve::new(
            self.x.iter().map(|v| v * s).collect(),
            self.y.iter().map(|v| v * s).collect(),
        )
    }

    /// Smallest and largest x and y: [xmin, xmax, ymin, ymax].
    pub(crate) fn bounds(&self) -> [f64; 4] {
        let f =
            |v: &[f64], init: f64, op: fn(f64, f64) -> f64| v.iter().fold(init, |a, &b| op(a, b));
        [
            f(&self.x, f64::INFINITY, f64::min),
            f(&self.x, f64::NEG_INFINITY, f64::max),
            f(&self.y, f64::INFINITY, f64::min),
            f(&self.y, f64::NEG_INFINITY, f64::max),
        ]
    }

    /// True when every coordinate is finite.
    pub(crate) fn is_finite(&self) -> bool {
        self.x.iter().chain(&self.y).all(|v| v.is_finite())
    }
}

/// Whether `n` is an FFT-friendly size (2^a 3^b 5^c).
pub(crate) fn is_fft_friendly(mut n: usize) -> bool {
    if n == 0 {
        return false;
    }
    for p in [2, 3, 5] {
        while n.is_multiple_of(p) {
            n /= p;
        }
    }
    n == 1
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ellipse(a: f64, b: f64, n: usize) -> Curve {
        let t: Vec<f64> = (0..n).map(|j| 2.0 * PI * j as f64 / n as f64).collect();
        Curve::new(
            t.iter().map(|t| a * t.cos()).collect(),
            t.iter().map(|t| b * t.sin()).collect(),
        )
    }

    #[test]
    fn circle_values_and_signs() {
        let r = 2.5;
        let c = ellipse(r, r, 64);
        let g = c.geometry();
        assert!((c.area() - PI * r * r).abs() < 1e-12);
        assert!((c.perimeter() - 2.0 * PI * r).abs() < 1e-12);
        assert!((c.reduced_area() - 1.0).abs() < 1e-13);
        for i in 0..64 {
            assert!((g.curvature[i] - 1.0 / r).abs() < 1e-12);
            // outward normal = position / r
            assert!((g.nx[i] - c.x[i] / r).abs() < 1e-12);
            assert!((g.ny[i] - c.y[i] / r).abs() < 1e-12);
        }
        assert!((c.reduced_bending_energy() - 2.0 * PI * PI).abs() < 1e-11);
    }

    #[test]
    fn ellipse_against_closed_forms() {
        let (a, b) = (3.0, 1.2);
        let c = ellipse(a, b, 128);
        assert!((c.area() - PI * a * b).abs() < 1e-12);
        // Perimeter by the Gauss–Kummer series with h = ((a−b)/(a+b))².
        let h = ((a - b) / (a + b)).powi(2);
        let mut sum = 1.0;
        let mut coef = 1.0_f64; // binom(1/2, k)
        for k in 1..40 {
            coef *= (0.5 - (k as f64 - 1.0)) / k as f64;
            sum += coef * coef * h.powi(k);
        }
        let p = PI * (a + b) * sum;
        assert!(
            (c.perimeter() - p).abs() < 1e-10,
            "{} vs {}",
            c.perimeter(),
            p
        );
        // Curvature at the vertices: a/b² at (a,0), b/a² at (0,b).
        let g = c.geometry();
        assert!((g.curvature[0] - a / (b * b)).abs() < 1e-9);
        assert!((g.curvature[32] - b / (a * a)).abs() < 1e-9);
        // Bending energy: ∮c² ds = ∫ (ab)² / (a²sin²+b²cos²)^{5/2} dt, by a fine midpoint sum.
        let m = 200_000;
        let mut e = 0.0;
        for j in 0..m {
            let t = 2.0 * PI * (j as f64 + 0.5) / m as f64;
            let q = a * a * t.sin().powi(2) + b * b * t.cos().powi(2);
            e += (a * b).powi(2) / q.powf(2.5);
        }
        e *= 2.0 * PI / m as f64 * 0.5;
        assert!((c.bending_energy(1.0) - e).abs() < 1e-8 * e);
    }

    #[test]
    fn resampling_and_arclength() {
        let c = ellipse(2.0, 1.0, 64);
        let up = c.resample(256);
        assert!((up.area() - c.area()).abs() < 1e-12);
        let back = up.resample(64);
        for i in 0..64 {
            assert!((back.x[i] - c.x[i]).abs() < 1e-12);
        }
        let eq = c.resample(256).equal_arclength(96);
        let g = eq.geometry();
        let mean = g.speed.iter().sum::<f64>() / 96.0;
        for s in &g.speed {
            assert!((s - mean).abs() < 1e-6 * mean, "speed {s} vs {mean}");
        }
        assert!((eq.perimeter() - c.perimeter()).abs() < 1e-10);
        assert!((eq.area() - c.area()).abs() < 1e-10);
    }

    #[test]
    fn fft_sizes() {
        assert!(is_fft_friendly(128));
        assert!(is_fft_friendly(96));
        assert!(!is_fft_friendly(127));
        assert!(!is_fft_friendly(0));
    }
}
