//! Per-cell likelihood of ε_ad: a measured contact-zone value a of one
//! doublet interface, the forward model A(ε_ad, τ1, τ2)
//! (`inverse::forward`), the image-error model (`inverse::calibration`) and
//! the two cells' reduced areas, each measured (τ ± τ_err, a normal prior
//! cut to the table) or unknown (the population prior, uniform):
//!
//! L(ε) = ∫∫ p(a | A(ε, τ1, τ2)) p(τ1) p(τ2) dτ1 dτ2,
//! p(a | A) = (1 − f)·N(a; A + b(A), s²) + f/a_max,
//! s² = σ_fit² + spread(A)² + σ_interp(ε, τ1, τ2)² + σ_model²,
//!
//! with b, spread and the outlier fraction f from the calibration, σ_fit
//! the row's own error where it states one, σ_interp the surrogate's local
//! interpolation error (`inverse::forward`: large only where A bends
//! between table nodes, at the buckling threshold), σ_model the
//! surrogate's global residual (only without a calibration: the
//! calibration's residuals are taken against the surrogate, so its spread
//! holds σ_model already, averaged over its bin), and a_max the range of
//! the outlier component. The τ integral
//! is a product rule: the midpoints of `TAU_NODES` equal slices of a uniform
//! prior, or Gauss–Hermite-like equally spaced nodes over ±2.5 τ_err with
//! normal weights for a measured τ. Values are kept as logarithms (a
//! group's product of many cells underflows otherwise).
//!
//! Calibration nuisance: the bias b(A) and the τ bias removed from measured
//! τ are estimates from a finite calibration set, with standard errors
//! (`ImageErrorModel::bias_se_at`, `tau_bias_se_at`). Their error is the
//! same for every cell a group holds, so it does not average out over the
//! group: each likelihood is computed on a grid of the two offsets (z
//! equally spaced with normal weights: [`AMPLITUDE_BIAS_NODES`] over ±3 for
//! the amplitude, [`TAU_BIAS_NODES`] over ±2.4 for τ), and the group
//! posterior marginalises them after the product over its cells
//! (`inverse::bayes`). A grid rather than a 3-point Gauss–Hermite rule: a
//! group of N cells pins the offset to ~√(n_bin/N) of its standard error
//! (n_bin the calibration bin's doublets), narrower than that rule's node
//! spacing (√3) once N exceeds n_bin, and the marginal would then become
//! a three-point mixture whose central 95% spans only ±√3 standard
//! errors. One cell alone marginalises them the same way. The offsets are
//! taken fully correlated across amplitude bins (one z for a group whose
//! cells fall in different bins): the conservative choice.

use super::calibration::ImageErrorModel;
use super::forward::ForwardModel;

/// Nodes of a uniform τ prior in the τ integral.
pub const TAU_NODES: usize = 12;

/// Nodes of a measured τ (normal) in the τ integral.
const MEASURED_TAU_NODES: usize = 9;

/// Range of the outlier component (µm): any amplitude a doublet can show.
const OUTLIER_RANGE_UM: f64 = 3.0;

/// Nodes of the amplitude-bias offset (over ±3 standard errors).
pub const AMPLITUDE_BIAS_NODES: usize = 11;
/// Nodes of the τ-bias offset (over ±2.4 standard errors).
pub const TAU_BIAS_NODES: usize = 5;

/// Quadrature nodes of a standard normal: (z, weight).
type Rule = Vec<(f64, f64)>;

/// `m` equally spaced z over ±`half` with normal weights summing to 1.
fn normal_rule(m: usize, half: f64) -> Rule {
    let z = |i: usize| -half + 2.0 * half * i as f64 / (m - 1) as f64;
    let w: Vec<f64> = (0..m).map(|i| (-0.5 * z(i) * z(i)).exp()).collect();
    let total: f64 = w.iter().sum();
    (0..m).map(|i| (z(i), w[i] / total)).collect()
}

/// The amplitude- and τ-bias rules.
fn bias_rules() -> (Rule, Rule) {
    (
        normal_rule(AMPLITUDE_BIAS_NODES, 3.0),
        normal_rule(TAU_BIAS_NODES, 2.4),
    )
}

/// The joint nuisance nodes (amplitude-bias z, τ-bias z, weight), in the
/// order of [`LikelihoodModel::log_likelihoods`]: amplitude outer.
pub(crate) fn nuisance_nodes() -> Vec<(f64, f64, f64)> {
    let (a, t) = bias_rules();
    let mut out = Vec::with_capacity(a.len() * t.len());
    for &(za, wa) in &a {
        for &(zt, wt) in &t {
            out.push((za, zt, wa * wt));
        }
    }
    out
}

/// What is known of one cell's τ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TauPrior {
    /// Measured from the cell's outline: τ ± its standard error.
    Measured {
        /// τ.
        tau: f64,
        /// Standard error (> 0).
        err: f64,
    },
    /// Unknown: uniform over the population range.
    Uniform {
        /// Lowest τ.
        lo: f64,
        /// Highest τ.
        hi: f64,
    },
}

impl TauPrior {
    /// Quadrature nodes (τ, weight), weights summing to 1.
    pub(crate) fn nodes(&self) -> Vec<(f64, f64)> {
        match *self {
            TauPrior::Uniform { lo, hi } => {
                let m = if hi > lo { TAU_NODES } else { 1 };
                (0..m)
                    .map(|i| (lo + (hi - lo) * (i as f64 + 0.5) / m as f64, 1.0 / m as f64))
                    .collect()
            }
            TauPrior::Measured { tau, err } => {
                if !(err > 0.0) {
                    return vec![(tau, 1.0)];
                }
                let m = MEASURED_TAU_NODES;
                let z = |i: usize| -2.5 + 5.0 * i as f64 / (m - 1) as f64;
                let w: Vec<f64> = (0..m).map(|i| (-0.5 * z(i) * z(i)).exp()).collect();
                let total: f64 = w.iter().sum();
                (0..m).map(|i| (tau + err * z(i), w[i] / total)).collect()
            }
        }
    }

    /// The central value (for tables): τ, or the middle of the range.
    pub(crate) fn center(&self) -> f64 {
        match *self {
            TauPrior::Measured { tau, .. } => tau,
            TauPrior::Uniform { lo, hi } => 0.5 * (lo + hi),
        }
    }
}

/// One interface to weigh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellObservation {
    /// The measured value (µm).
    pub amplitude_um: f64,
    /// The row's own fit error (µm; 0 when the row states none).
    pub fit_err_um: f64,
    /// First cell's τ.
    pub tau1: TauPrior,
    /// Second cell's τ.
    pub tau2: TauPrior,
    /// Whether a measured τ had the calibration's τ bias removed (then its
    /// standard error is a nuisance of the likelihood).
    pub tau_bias_removed: bool,
}

/// The pieces every cell's likelihood uses.
#[derive(Debug, Clone)]
pub struct LikelihoodModel<'a> {
    /// The forward model.
    pub forward: &'a ForwardModel,
    /// The image-error model.
    pub errors: &'a ImageErrorModel,
    /// The ε_ad grid (µJ/m²), ascending: the posterior's support.
    pub eps_grid: Vec<f64>,
}

impl LikelihoodModel<'_> {
    /// ln L(ε) on the grid at every node of [`nuisance_nodes`], in its order.
    pub fn log_likelihoods(&self, c: &CellObservation) -> Vec<Vec<f64>> {
        let n = self.eps_grid.len();
        // A calibration measured against the surrogate holds its residual already.
        let model_var = if self.errors.includes_model_error {
            0.0
        } else {
            self.forward.model_error_um().powi(2)
        };
        let a_se = self.errors.bias_se_at(c.amplitude_um);
        let t_se = if c.tau_bias_removed {
            self.errors.tau_bias_se_at(c.amplitude_um)
        } else {
            0.0
        };
        let shifted = |p: TauPrior, dt: f64| match p {
            TauPrior::Measured { tau, err } => TauPrior::Measured { tau: tau + dt, err },
            u => u,
        };
        let (a_rule, t_rule) = bias_rules();
        let mut by_tau_shift: Vec<Vec<Vec<f64>>> = Vec::with_capacity(t_rule.len());
        for (k, &(zt, _)) in t_rule.iter().enumerate() {
            if t_se == 0.0 && k > 0 {
                by_tau_shift.push(by_tau_shift[0].clone());
                continue;
            }
            // The calibration's τ bias was removed; its error shifts both cells alike.
            let n1 = shifted(c.tau1, zt * t_se).nodes();
            let n2 = shifted(c.tau2, zt * t_se).nodes();
            let mut l = vec![vec![0.0; n]; a_rule.len()];
            for &(t1, w1) in &n1 {
                for &(t2, w2) in &n2 {
                    let w = w1 * w2;
                    let curve = self.forward.curve_on(&self.eps_grid, t1, t2);
                    let interp = self.forward.interp_err_on(&self.eps_grid, t1, t2);
                    for (la, &(za, _)) in l.iter_mut().zip(&a_rule) {
                        for ((lk, &a), &e) in la.iter_mut().zip(&curve).zip(&interp) {
                            *lk += w * density(c, a, za * a_se, self.errors, model_var + e * e);
                        }
                    }
                }
            }
            by_tau_shift.push(l);
        }
        // Order of `nuisance_nodes`: amplitude z outer, τ z inner.
        let mut out = Vec::with_capacity(a_rule.len() * t_rule.len());
        for ia in 0..a_rule.len() {
            for by_t in &by_tau_shift {
                out.push(
                    by_t[ia]
                        .iter()
                        .map(|x| x.max(f64::MIN_POSITIVE).ln())
                        .collect(),
                );
            }
        }
        out
    }
}

/// ln Σ_k w_k exp(l_k(ε)) at every ε: the nuisance marginalised out of
/// `logs` (one vector per node of [`nuisance_nodes`]).
pub(crate) fn marginalise(logs: &[Vec<f64>]) -> Vec<f64> {
    let nodes = nuisance_nodes();
    let n = logs.first().map_or(0, Vec::len);
    (0..n)
        .map(|i| {
            let top = logs.iter().map(|l| l[i]).fold(f64::NEG_INFINITY, f64::max);
            let s: f64 = logs
                .iter()
                .zip(&nodes)
                .map(|(l, &(_, _, w))| w * (l[i] - top).exp())
                .sum();
            top + s.ln()
        })
        .collect()
}

/// p(a | A) of the module header, the calibration's bias offset by
/// `bias_shift` (µm); `model_var` the forward model's variance at this
/// point (σ_interp² + σ_model²).
fn density(
    c: &CellObservation,
    a_model: f64,
    bias_shift: f64,
    errors: &ImageErrorModel,
    model_var: f64,
) -> f64 {
    let (bias, spread, f) = errors.at(a_model);
    let var = c.fit_err_um * c.fit_err_um + spread * spread + model_var;
    let r = c.amplitude_um - a_model - bias - bias_shift;
    let normal = (-0.5 * r * r / var).exp() / (std::f64::consts::TAU * var).sqrt();
    (1.0 - f) * normal + f / OUTLIER_RANGE_UM
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tau_nodes_integrate_their_prior() {
        let u = TauPrior::Uniform { lo: 0.5, hi: 0.7 }.nodes();
        assert_eq!(u.len(), TAU_NODES);
        let mean: f64 = u.iter().map(|(t, w)| t * w).sum();
        let var: f64 = u.iter().map(|(t, w)| (t - 0.6).powi(2) * w).sum();
        assert!((mean - 0.6).abs() < 1e-12);
        // Uniform variance (0.2)²/12 = 3.33e-3; the midpoint rule has (1 − 1/m²) of it.
        assert!((var - 0.04 / 12.0 * (1.0 - 1.0 / 144.0)).abs() < 1e-12);
        let m = TauPrior::Measured {
            tau: 0.62,
            err: 0.01,
        }
        .nodes();
        let mean: f64 = m.iter().map(|(t, w)| t * w).sum();
        let sd = m
            .iter()
            .map(|(t, w)| (t - 0.62).powi(2) * w)
            .sum::<f64>()
            .sqrt();
        assert!((mean - 0.62).abs() < 1e-12);
        // Nine nodes over ±2.5σ: the standard deviation within 5% of σ.
        assert!((sd - 0.01).abs() < 5e-4, "{sd}");
    }

    #[test]
    fn nuisance_rule_integrates_normal_moments() {
        let nodes = nuisance_nodes();
        assert_eq!(nodes.len(), AMPLITUDE_BIAS_NODES * TAU_BIAS_NODES);
        let m =
            |f: &dyn Fn(f64, f64) -> f64| nodes.iter().map(|&(a, t, w)| w * f(a, t)).sum::<f64>();
        assert!((m(&|_, _| 1.0) - 1.0).abs() < 1e-12);
        assert!(m(&|a, t| a + t).abs() < 1e-12);
        // The grids truncate the normal at ±3 and ±2.4: E z² 0.990 and 0.982.
        let (va, vt) = (m(&|a, _| a * a), m(&|_, t| t * t));
        assert!(
            (va - 0.9899).abs() < 1e-3 && (vt - 0.9821).abs() < 1e-3,
            "{va} {vt}"
        );
        // The two independent.
        assert!((m(&|a, t| a * a * t * t) - va * vt).abs() < 1e-12);
        // Marginalising equal logs gives them back.
        let logs = vec![vec![-3.0, 1.0]; nodes.len()];
        let g = marginalise(&logs);
        assert!((g[0] + 3.0).abs() < 1e-12 && (g[1] - 1.0).abs() < 1e-12);
    }
}
