//! Bounded least-squares fit of y = A sin(2πx/λ + φ) + c.
//!
//! Paper, Methods "Imaging of the interfacial shape": the interface is fitted
//! with a sine; λ is free for sigmoid shapes and limited to ±20% around twice
//! the cell diameter for male-female and parachute shapes.
//!
//! Method (docs/design.md, "Measuring a contact zone"): for a fixed λ the model
//! a·sin(kx) + b·cos(kx) + c is linear, so it is solved exactly by least
//! squares (3×3 normal equations on centred, scaled abscissae), giving
//! A = √(a² + b²) ≥ 0 with the sign carried by φ = atan2(b, a). The residual
//! as a function of λ alone is then minimised over the bounded interval: a
//! log-spaced grid locates the best basin (the residual can have several)
//! and Brent's method (`argmin::BrentOpt`) refines it inside the neighbouring
//! grid cells. This finds the global optimum to the grid's resolution of the
//! basins, as a bounded least-squares fit must.
//!
//! The fixed-λ solves take their sines and cosines from the branch-free
//! kernel of [`super::trig`] (within 2 ulp of libm), four points at a time.

use super::trig;
use argmin::core::{CostFunction, Executor};
use argmin::solver::brent::BrentOpt;
use std::cell::RefCell;
use std::f64::consts::PI;

/// Grid points over the λ interval before the Brent refinement.
const LAMBDA_GRID: usize = 48;

/// The result of one sine fit, in the fit frame's units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SineFit {
    /// Amplitude A ≥ 0.
    pub(crate) amplitude: f64,
    /// Wavelength λ.
    pub(crate) wavelength: f64,
    /// Phase φ in (−π, π], for x measured from the frame origin.
    pub(crate) phase_rad: f64,
    /// Offset c.
    pub(crate) offset: f64,
    /// Root-mean-square residual.
    pub(crate) rms: f64,
    /// Coefficient of determination 1 − SS_res/SS_tot (1 when y is constant and fitted exactly).
    pub(crate) r2: f64,
}

impl SineFit {
    /// The fitted curve at abscissa `x` (sine by [`trig::sin`], within
    /// 2 ulp of libm's).
    #[cfg(test)]
    pub(crate) fn eval(&self, x: f64) -> f64 {
        self.amplitude * trig::sin(self.angle(x)) + self.offset
    }

    /// [`Self::eval`] at each of `xs`, into `out` (the same length): the
    /// same numbers, with the sines computed side by side.
    pub(crate) fn eval_each(&self, xs: &[f64], out: &mut [f64]) {
        assert_eq!(xs.len(), out.len());
        for (o, &x) in out.iter_mut().zip(xs) {
            *o = self.angle(x);
        }
        trig::sin_in_place(out);
        for o in out.iter_mut() {
            *o = self.amplitude * *o + self.offset;
        }
    }

    /// The sine's argument at `x`.
    fn angle(&self, x: f64) -> f64 {
        2.0 * PI * x / self.wavelength + self.phase_rad
    }
}

/// Points prepared once for many fixed-λ solves.
#[derive(Debug, Clone)]
pub(crate) struct SineFitter {
    /// Abscissae relative to their midpoint, divided by `scale`.
    u: Vec<f64>,
    y: Vec<f64>,
    x_mid: f64,
    scale: f64,
    sst: f64,
    /// Scratch for a solve's sines and cosines (2 × the points).
    basis: RefCell<Vec<f64>>,
}

impl SineFitter {
    /// Prepare a fit of `points` = (x, y). Needs at least 3 points with distinct x.
    pub(crate) fn new(points: &[[f64; 2]]) -> Option<Self> {
        if points.len() < 3
            || points
                .iter()
                .any(|p| !p[0].is_finite() || !p[1].is_finite())
        {
            return None;
        }
        let (xmin, xmax) = points
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p[0]), b.max(p[0]))
            });
        let scale = 0.5 * (xmax - xmin);
        if !(scale > 0.0) {
            return None;
        }
        let x_mid = 0.5 * (xmin + xmax);
        let y: Vec<f64> = points.iter().map(|p| p[1]).collect();
        let mean = y.iter().sum::<f64>() / y.len() as f64;
        let sst = y.iter().map(|v| (v - mean).powi(2)).sum();
        Some(SineFitter {
            u: points.iter().map(|p| (p[0] - x_mid) / scale).collect(),
            y,
            x_mid,
            scale,
            sst,
            basis: RefCell::new(vec![0.0; 2 * points.len()]),
        })
    }

    /// Number of points.
    pub(crate) fn len(&self) -> usize {
        self.y.len()
    }

    /// The exact least-squares fit at fixed wavelength.
    pub(crate) fn fit_fixed(&self, wavelength: f64) -> SineFit {
        let (coef, ssr) = self.solve(wavelength);
        self.to_fit(wavelength, coef, ssr)
    }

    /// The global least-squares optimum over λ ∈ [lo, hi].
    pub(crate) fn fit_bounded(&self, lo: f64, hi: f64) -> SineFit {
        let (lo, hi) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        if !(hi > lo) {
            return self.fit_fixed(lo);
        }
        let grid = lambda_grid(lo, hi);
        let ssr: Vec<f64> = grid.iter().map(|&l| self.solve(l).1).collect();
        self.refined_best(&grid, &ssr)
    }

    /// [`Self::fit_bounded`] and [`Self::amplitude_range`] over the same
    /// window, for `lo < hi`: both walk the same λ grid, so its fixed-λ
    /// solves are done once (the same numbers as the two calls).
    pub(crate) fn fit_bounded_with_range(&self, lo: f64, hi: f64) -> (SineFit, (f64, f64)) {
        if !(hi > lo) {
            return (self.fit_bounded(lo, hi), self.amplitude_range(lo, hi));
        }
        let grid = lambda_grid(lo, hi);
        let solves: Vec<([f64; 3], f64)> = grid.iter().map(|&l| self.solve(l)).collect();
        let ssr: Vec<f64> = solves.iter().map(|s| s.1).collect();
        let range = grid
            .iter()
            .zip(&solves)
            .map(|(&l, &(coef, ssr))| self.to_fit(l, coef, ssr).amplitude)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        (self.refined_best(&grid, &ssr), range)
    }

    /// The fit at the grid's best λ, refined by Brent inside the
    /// neighbouring grid cells (kept only if it does not do worse).
    fn refined_best(&self, grid: &[f64], ssr: &[f64]) -> SineFit {
        let best = (0..grid.len())
            .min_by(|&a, &b| ssr[a].total_cmp(&ssr[b]))
            .unwrap_or(0);
        let a = grid[best.saturating_sub(1)];
        let b = grid[(best + 1).min(grid.len() - 1)];
        // The accepted refinement's solve is the fit's (no second solve).
        let (l, (coef, res)) = self
            .refine(a, b)
            .map(|l| (l, self.solve(l)))
            .filter(|(_, s)| s.1 <= ssr[best])
            .unwrap_or_else(|| (grid[best], self.solve(grid[best])));
        self.to_fit(l, coef, res)
    }

    /// Smallest and largest amplitude of the fixed-λ fits over λ ∈ [lo, hi]
    /// (sampled on the grid and at both ends): the honest error bar of a
    /// windowed amplitude.
    pub(crate) fn amplitude_range(&self, lo: f64, hi: f64) -> (f64, f64) {
        lambda_grid(lo, hi)
            .into_iter()
            .map(|l| self.fit_fixed(l).amplitude)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            })
    }

    fn refine(&self, a: f64, b: f64) -> Option<f64> {
        if !(b > a) {
            return None;
        }
        let solver = BrentOpt::new(a, b).set_tolerance(1e-8, 1e-10 * b);
        let res = Executor::new(LambdaCost(self), solver)
            .configure(|s| s.max_iters(100))
            .run()
            .ok()?;
        res.state.best_param.filter(|l| l.is_finite())
    }

    /// Coefficients (a, b, c) in the scaled frame and the residual sum of squares.
    ///
    /// The points' sines and cosines are computed four at a time
    /// ([`super::trig`]) and kept for the residual pass.
    fn solve(&self, wavelength: f64) -> ([f64; 3], f64) {
        let k = 2.0 * PI * self.scale / wavelength;
        let n = self.u.len();
        // One buffer per fitter: zeroing a fresh one for each of a fit's
        // ~70 solves showed in the profile.
        let mut buf = self.basis.borrow_mut();
        let (sin, cos) = buf.split_at_mut(n);
        trig::sin_cos_scaled(k, &self.u, sin, cos);
        self.solve_basis(sin, cos)
    }

    /// The least-squares (a, b, c) and residual for the basis
    /// (sin kuᵢ, cos kuᵢ, 1) given as its two columns. The sums run in
    /// two interleaved halves (even and odd points), so that each is two
    /// independent chains of additions instead of one.
    fn solve_basis(&self, sin: &[f64], cos: &[f64]) -> ([f64; 3], f64) {
        // Σs², Σsc, Σs, Σc², Σc, Σsy, Σcy, Σy in two lanes each.
        let mut acc = [[0.0f64; 2]; 8];
        let mut add = |lane: usize, s: f64, c: f64, y: f64| {
            for (a, v) in acc
                .iter_mut()
                .zip([s * s, s * c, s, c * c, c, s * y, c * y, y])
            {
                a[lane] += v;
            }
        };
        let (mut s2, mut c2, mut y2) = (
            sin.chunks_exact(2),
            cos.chunks_exact(2),
            self.y.chunks_exact(2),
        );
        for ((s, c), y) in (&mut s2).zip(&mut c2).zip(&mut y2) {
            add(0, s[0], c[0], y[0]);
            add(1, s[1], c[1], y[1]);
        }
        for ((&s, &c), &y) in s2
            .remainder()
            .iter()
            .zip(c2.remainder())
            .zip(y2.remainder())
        {
            add(0, s, c, y);
        }
        let [ss, sc, s1, cc, c1, sy, cy, y1] = acc.map(|a| a[0] + a[1]);
        let n = self.y.len() as f64;
        let m = [[ss, sc, s1], [sc, cc, c1], [s1, c1, n]];
        let coef = solve3(m, [sy, cy, y1]).unwrap_or_else(|| {
            // Degenerate basis (kx tiny everywhere): fall back to a constant.
            let mean = self.y.iter().sum::<f64>() / self.y.len() as f64;
            [0.0, 0.0, mean]
        });
        let ssr = sin
            .iter()
            .zip(cos)
            .zip(&self.y)
            .map(|((&s, &c), &y)| {
                let f = coef[0] * s + coef[1] * c + coef[2];
                (y - f).powi(2)
            })
            .sum();
        (coef, ssr)
    }

    /// [`Self::solve`] with libm's sine and cosine and the normal equations
    /// summed point by point: the reference the fast solve is tested against.
    #[cfg(test)]
    fn solve_reference(&self, wavelength: f64) -> ([f64; 3], f64) {
        let k = 2.0 * PI * self.scale / wavelength;
        let mut m = [[0.0f64; 3]; 3];
        let mut r = [0.0f64; 3];
        for (&u, &y) in self.u.iter().zip(&self.y) {
            let (s, c) = (k * u).sin_cos();
            let phi = [s, c, 1.0];
            for i in 0..3 {
                r[i] += phi[i] * y;
                for j in 0..3 {
                    m[i][j] += phi[i] * phi[j];
                }
            }
        }
        let mean = self.y.iter().sum::<f64>() / self.y.len() as f64;
        let coef = solve3(m, r).unwrap_or([0.0, 0.0, mean]);
        let ssr = self
            .u
            .iter()
            .zip(&self.y)
            .map(|(&u, &y)| {
                (y - coef[0] * (k * u).sin() - coef[1] * (k * u).cos() - coef[2]).powi(2)
            })
            .sum();
        (coef, ssr)
    }

    fn to_fit(&self, wavelength: f64, c: [f64; 3], ssr: f64) -> SineFit {
        let k = 2.0 * PI / wavelength;
        // a sin(k(x − xm)) + b cos(k(x − xm)) = A sin(kx + φ_c − k xm).
        let phase = wrap_angle(c[1].atan2(c[0]) - k * self.x_mid);
        let r2 = if self.sst > 0.0 {
            1.0 - ssr / self.sst
        } else {
            1.0
        };
        SineFit {
            amplitude: c[0].hypot(c[1]),
            wavelength,
            phase_rad: phase,
            offset: c[2],
            rms: (ssr / self.y.len() as f64).sqrt(),
            r2,
        }
    }
}

/// The log-spaced λ grid over [lo, hi] of the bounded fit and the range.
fn lambda_grid(lo: f64, hi: f64) -> Vec<f64> {
    (0..LAMBDA_GRID)
        .map(|i| lo * (hi / lo).powf(i as f64 / (LAMBDA_GRID - 1) as f64))
        .collect()
}

struct LambdaCost<'a>(&'a SineFitter);

impl CostFunction for LambdaCost<'_> {
    type Param = f64;
    type Output = f64;
    fn cost(&self, lambda: &f64) -> Result<f64, argmin::core::Error> {
        Ok(self.0.solve(*lambda).1)
    }
}

/// Wrap an angle into (−π, π].
pub(crate) fn wrap_angle(a: f64) -> f64 {
    let w = a.rem_euclid(2.0 * PI);
    if w > PI {
        w - 2.0 * PI
    } else {
        w
    }
}

/// Solve a symmetric 3×3 system by Gaussian elimination with partial pivoting.
fn solve3(mut m: [[f64; 3]; 3], mut r: [f64; 3]) -> Option<[f64; 3]> {
    let norm = m.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
    for col in 0..3 {
        let piv = (col..3).max_by(|&a, &b| m[a][col].abs().total_cmp(&m[b][col].abs()))?;
        if m[piv][col].abs() <= 1e-13 * norm {
            return None;
        }
        m.swap(col, piv);
        r.swap(col, piv);
        for row in col + 1..3 {
            let f = m[row][col] / m[col][col];
            for j in col..3 {
                m[row][j] -= f * m[col][j];
            }
            r[row] -= f * r[col];
        }
    }
    let mut x = [0.0; 3];
    for i in (0..3).rev() {
        let s: f64 = (i + 1..3).map(|j| m[i][j] * x[j]).sum();
        x[i] = (r[i] - s) / m[i][i];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn samples(a: f64, lambda: f64, phi: f64, c: f64, x0: f64, x1: f64, n: usize) -> Vec<[f64; 2]> {
        (0..n)
            .map(|i| {
                let x = x0 + (x1 - x0) * i as f64 / (n - 1) as f64;
                [x, a * (2.0 * PI * x / lambda + phi).sin() + c]
            })
            .collect()
    }

    #[test]
    fn fixed_wavelength_recovers_exact_parameters() {
        let pts = samples(1.3, 7.0, -0.4, 0.25, 0.0, 7.0, 41);
        let f = SineFitter::new(&pts).unwrap().fit_fixed(7.0);
        assert!((f.amplitude - 1.3).abs() < 1e-10);
        assert!((f.phase_rad + 0.4).abs() < 1e-10);
        assert!((f.offset - 0.25).abs() < 1e-10);
        assert!(f.rms < 1e-10 && (f.r2 - 1.0).abs() < 1e-12);
    }

    #[test]
    fn negative_amplitude_goes_into_the_phase() {
        let pts = samples(-0.8, 10.0, 0.0, 0.0, 0.0, 5.0, 30);
        let f = SineFitter::new(&pts).unwrap().fit_fixed(10.0);
        assert!((f.amplitude - 0.8).abs() < 1e-10);
        assert!((f.phase_rad.abs() - PI).abs() < 1e-9);
    }

    #[test]
    fn bounded_fit_finds_the_true_wavelength_inside_the_window() {
        let pts = samples(0.9, 6.3, 0.7, -0.1, 0.0, 6.0, 60);
        let f = SineFitter::new(&pts).unwrap().fit_bounded(3.0, 15.0);
        assert!(
            (f.wavelength - 6.3).abs() < 1e-5,
            "lambda = {}",
            f.wavelength
        );
        assert!((f.amplitude - 0.9).abs() < 1e-6);
    }

    #[test]
    fn bounded_fit_stops_at_the_window_edge() {
        // True lambda 20 outside [8, 12]: the optimum is on the bound.
        let pts = samples(1.0, 20.0, 0.0, 0.0, 0.0, 8.0, 60);
        let f = SineFitter::new(&pts).unwrap().fit_bounded(8.0, 12.0);
        assert!(
            (f.wavelength - 12.0).abs() < 1e-3,
            "lambda = {}",
            f.wavelength
        );
    }

    #[test]
    fn bounded_fit_is_the_global_minimum_of_a_dense_scan() {
        // Noisy-ish data with a multimodal residual: compare against a brute-force scan.
        let pts: Vec<[f64; 2]> = (0..50)
            .map(|i| {
                let x = i as f64 * 0.2;
                [
                    x,
                    0.7 * (2.0 * PI * x / 4.1).sin() + 0.3 * (2.0 * PI * x / 1.7).cos(),
                ]
            })
            .collect();
        let fitter = SineFitter::new(&pts).unwrap();
        let f = fitter.fit_bounded(1.0, 12.0);
        let brute = (0..20_000)
            .map(|i| 1.0 + 11.0 * i as f64 / 19_999.0)
            .map(|l| fitter.fit_fixed(l).rms)
            .fold(f64::INFINITY, f64::min);
        assert!(f.rms <= brute + 1e-9, "fit {} vs brute {}", f.rms, brute);
    }

    #[test]
    fn shared_grid_equals_the_two_calls() {
        let pts: Vec<[f64; 2]> = (0..37)
            .map(|i| {
                let x = i as f64 * 0.23;
                [
                    x,
                    0.6 * (x / 1.3).sin() + 0.05 * ((i * 7919) % 13) as f64 / 13.0,
                ]
            })
            .collect();
        let fitter = SineFitter::new(&pts).unwrap();
        for (lo, hi) in [(3.0, 9.0), (6.4, 9.6), (5.0, 5.0), (9.0, 4.0)] {
            let (fit, range) = fitter.fit_bounded_with_range(lo, hi);
            assert_eq!(fit, fitter.fit_bounded(lo, hi), "{lo} {hi}");
            assert_eq!(range, fitter.amplitude_range(lo, hi), "{lo} {hi}");
        }
    }

    #[test]
    fn fast_basis_solves_equal_the_libm_reference_to_1e_12() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for trial in 0..300 {
            // Lengths on and off the 4- and 2-lane chunks, short to long.
            let n = [16, 37, 127, 128, 129, 300][trial % 6];
            let pts: Vec<[f64; 2]> = (0..n)
                .map(|i| {
                    let x = i as f64 * 0.2 + rng.random_range(-0.05..0.05);
                    [x, rng.random_range(-1.0..1.0) + (x / 1.7).sin()]
                })
                .collect();
            let fitter = SineFitter::new(&pts).unwrap();
            let span = 2.0 * fitter.scale;
            // Well conditioned (from 4 points a period to λ twice the
            // span): the coefficients agree to 1e-12. Far beyond it sin and
            // cos are nearly collinear on the points, and their large,
            // cancelling coefficients carry each basis's last bits: only the
            // residuals are compared.
            let lambda = rng.random_range(0.25 * span..2.0 * span);
            let (c, ssr) = fitter.solve(lambda);
            let (cr, ssr_r) = fitter.solve_reference(lambda);
            let scale = cr.iter().fold(1.0f64, |a, v| a.max(v.abs()));
            for (a, b) in c.iter().zip(&cr) {
                assert!(
                    (a - b).abs() <= 1e-12 * scale,
                    "n {n} λ {lambda}: {c:?} vs {cr:?}"
                );
            }
            let sy2: f64 = pts.iter().map(|p| p[1] * p[1]).sum();
            assert!((ssr - ssr_r).abs() <= 1e-12 * sy2, "{ssr} vs {ssr_r}");
            let long = rng.random_range(2.0 * span..100.0 * span);
            let (_, ssr) = fitter.solve(long);
            let (_, ssr_r) = fitter.solve_reference(long);
            assert!((ssr - ssr_r).abs() <= 1e-9 * sy2, "{ssr} vs {ssr_r}");
        }
    }

    #[test]
    fn eval_each_equals_eval() {
        let fit = SineFit {
            amplitude: 0.83,
            wavelength: 9.7,
            phase_rad: -2.1,
            offset: 0.2,
            rms: 0.0,
            r2: 1.0,
        };
        let xs: Vec<f64> = (0..131).map(|i| -30.0 + 0.61 * i as f64).collect();
        let mut out = vec![0.0; xs.len()];
        fit.eval_each(&xs, &mut out);
        for (x, y) in xs.iter().zip(&out) {
            assert_eq!(y.to_bits(), fit.eval(*x).to_bits(), "{x}");
        }
    }

    #[test]
    fn degenerate_inputs() {
        assert!(SineFitter::new(&[[0.0, 0.0], [1.0, 1.0]]).is_none());
        assert!(SineFitter::new(&[[1.0, 0.0], [1.0, 1.0], [1.0, 2.0]]).is_none());
        assert!(SineFitter::new(&[[0.0, 0.0], [1.0, f64::NAN], [2.0, 0.0]]).is_none());
        let flat = SineFitter::new(&[[0.0, 0.5], [1.0, 0.5], [2.0, 0.5], [3.0, 0.5]]).unwrap();
        let f = flat.fit_bounded(2.0, 8.0);
        assert!(f.amplitude < 1e-9 && (f.offset - 0.5).abs() < 1e-9 && f.r2 == 1.0);
    }
}
