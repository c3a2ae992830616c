//! Posteriors of ε_ad on a grid: one cell's (its likelihood under the
//! prior), and a group's (agent and concentration): the product of its
//! cells' likelihoods under a flat prior on [0, ε_max], ε_max the forward
//! table's upper end. The cells of a group share one ε_ad (no hierarchical
//! scatter; docs/inverse.md says why).
//!
//! Summaries: median, mean, central 68% and 95% credible intervals, and a
//! `kind`. A posterior whose density at the prior's upper edge is at least
//! [`EDGE_FRACTION`] of its peak has not been bounded from above by the
//! data (the amplitude saturates on the plateau): it is a `lower_bound`,
//! reported as the one-sided 95% (and 68%) lower bound, without a median
//! or mean that would only restate the prior's edge. Likewise at zero (a
//! contact that stays flat below the buckling threshold): `upper_bound`,
//! the one-sided upper bounds. Open at both edges: `unconstrained`.
//! Otherwise `interval`. Quantiles are linear in the cumulative
//! distribution of the piecewise-linear density (trapezoids).

use serde::Serialize;

/// Density at an edge, relative to the peak, from which the posterior
/// counts as running to that edge.
pub const EDGE_FRACTION: f64 = 0.1;

/// What a posterior pins down.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PosteriorKind {
    /// Bounded on both sides: median, mean and two-sided intervals.
    Interval,
    /// Runs to the prior's upper edge: one-sided lower bounds only.
    LowerBound,
    /// Runs to zero: one-sided upper bounds only.
    UpperBound,
    /// Runs to both edges: the data do not constrain ε_ad.
    Unconstrained,
    /// No usable measurement.
    Error,
}

impl PosteriorKind {
    /// The name in tables.
    pub fn as_str(&self) -> &'static str {
        match self {
            PosteriorKind::Interval => "interval",
            PosteriorKind::LowerBound => "lower_bound",
            PosteriorKind::UpperBound => "upper_bound",
            PosteriorKind::Unconstrained => "unconstrained",
            PosteriorKind::Error => "error",
        }
    }
}

/// An interval as text with two decimals: `a – b`, an open end as `≥ a`
/// or `≤ b`, nothing as `–`.
pub fn interval_text(lo: Option<f64>, hi: Option<f64>) -> String {
    match (lo, hi) {
        (Some(l), Some(h)) => format!("{l:.2} – {h:.2}"),
        (Some(l), None) => format!("≥ {l:.2}"),
        (None, Some(h)) => format!("≤ {h:.2}"),
        (None, None) => "–".into(),
    }
}

/// The summary of one posterior (µJ/m²); `None` where the kind has no such number.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PosteriorSummary {
    /// What it pins down.
    pub kind: PosteriorKind,
    /// Median (intervals only).
    pub median: Option<f64>,
    /// Mean (intervals only).
    pub mean: Option<f64>,
    /// 68% interval, or the one-sided 68% bound at its end.
    pub ci68: (Option<f64>, Option<f64>),
    /// 95% interval, or the one-sided 95% bound at its end.
    pub ci95: (Option<f64>, Option<f64>),
    /// Central 68% interval whatever the kind (calibration checks).
    #[serde(skip)]
    pub central68: (f64, f64),
    /// Central 95% interval whatever the kind.
    #[serde(skip)]
    pub central95: (f64, f64),
}

/// A normalised density on a grid.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GridPosterior {
    /// ε_ad nodes (µJ/m²).
    pub eps_uj_m2: Vec<f64>,
    /// Density (per µJ/m²), integrating to 1 (trapezoids).
    pub density: Vec<f64>,
}

impl GridPosterior {
    /// From log-likelihoods summed over cells, under the flat prior.
    pub fn from_log(eps: &[f64], log_l: &[f64]) -> Self {
        let top = log_l.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mut d: Vec<f64> = log_l.iter().map(|l| (l - top).exp()).collect();
        let z = trapezoid(eps, &d);
        for x in &mut d {
            *x /= z;
        }
        GridPosterior {
            eps_uj_m2: eps.to_vec(),
            density: d,
        }
    }

    /// Cumulative distribution at the nodes.
    fn cdf(&self) -> Vec<f64> {
        let (e, d) = (&self.eps_uj_m2, &self.density);
        let mut c = vec![0.0; e.len()];
        for i in 1..e.len() {
            c[i] = c[i - 1] + 0.5 * (d[i] + d[i - 1]) * (e[i] - e[i - 1]);
        }
        let total = c[e.len() - 1];
        c.iter().map(|x| x / total).collect()
    }

    /// The p-quantile.
    pub fn quantile(&self, p: f64) -> f64 {
        quantile_of(&self.eps_uj_m2, &self.cdf(), p)
    }

    /// The summary of the module header.
    pub fn summary(&self) -> PosteriorSummary {
        let e = &self.eps_uj_m2;
        let c = self.cdf();
        let q = |p: f64| quantile_of(e, &c, p);
        let peak = self.density.iter().copied().fold(0.0, f64::max);
        let at_top = self.density[e.len() - 1] >= EDGE_FRACTION * peak;
        let at_zero = self.density[0] >= EDGE_FRACTION * peak;
        let mean = trapezoid(
            e,
            &e.iter()
                .zip(&self.density)
                .map(|(x, d)| x * d)
                .collect::<Vec<_>>(),
        );
        let central68 = (q(0.16), q(0.84));
        let central95 = (q(0.025), q(0.975));
        let (kind, median, mean, ci68, ci95) = match (at_zero, at_top) {
            (false, false) => (
                PosteriorKind::Interval,
                Some(q(0.5)),
                Some(mean),
                (Some(central68.0), Some(central68.1)),
                (Some(central95.0), Some(central95.1)),
            ),
            (false, true) => (
                PosteriorKind::LowerBound,
                None,
                None,
                (Some(q(0.32)), None),
                (Some(q(0.05)), None),
            ),
            (true, false) => (
                PosteriorKind::UpperBound,
                None,
                None,
                (None, Some(q(0.68))),
                (None, Some(q(0.95))),
            ),
            (true, true) => (
                PosteriorKind::Unconstrained,
                None,
                None,
                (None, None),
                (None, None),
            ),
        };
        PosteriorSummary {
            kind,
            median,
            mean,
            ci68,
            ci95,
            central68,
            central95,
        }
    }
}

/// Whether the summary's 95% statement holds `eps` (an open end holds everything beyond).
pub fn ci95_holds(s: &PosteriorSummary, eps: f64) -> bool {
    match s.kind {
        PosteriorKind::Error => false,
        PosteriorKind::Unconstrained => true,
        _ => s.ci95.0.is_none_or(|lo| lo <= eps) && s.ci95.1.is_none_or(|hi| eps <= hi),
    }
}

fn quantile_of(e: &[f64], c: &[f64], p: f64) -> f64 {
    let k = c.partition_point(|&x| x < p);
    if k == 0 {
        return e[0];
    }
    if k >= e.len() {
        return e[e.len() - 1];
    }
    let t = (p - c[k - 1]) / (c[k] - c[k - 1]).max(f64::MIN_POSITIVE);
    e[k - 1] + t * (e[k] - e[k - 1])
}

fn trapezoid(x: &[f64], y: &[f64]) -> f64 {
    x.windows(2)
        .zip(y.windows(2))
        .map(|(x, y)| 0.5 * (y[0] + y[1]) * (x[1] - x[0]))
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> Vec<f64> {
        (0..=1000).map(|i| 0.01 * i as f64).collect()
    }

    #[test]
    fn a_normal_posterior_has_its_textbook_summary() {
        let e = grid();
        let log: Vec<f64> = e.iter().map(|x| -0.5 * ((x - 5.0) / 0.5).powi(2)).collect();
        let s = GridPosterior::from_log(&e, &log).summary();
        assert_eq!(s.kind, PosteriorKind::Interval);
        assert!((s.median.unwrap() - 5.0).abs() < 1e-3);
        assert!((s.mean.unwrap() - 5.0).abs() < 1e-3);
        // ±0.9945σ and ±1.96σ.
        assert!((s.ci68.0.unwrap() - (5.0 - 0.9945 * 0.5)).abs() < 2e-3);
        assert!((s.ci95.1.unwrap() - (5.0 + 1.96 * 0.5)).abs() < 2e-3);
        assert!(ci95_holds(&s, 5.9) && !ci95_holds(&s, 6.1));
    }

    #[test]
    fn edges_make_bounds() {
        let e = grid();
        // A step: flat above 4 (a plateau), falling below.
        let log: Vec<f64> = e
            .iter()
            .map(|x| {
                if *x > 4.0 {
                    0.0
                } else {
                    -2.0 * (4.0 - x).powi(2)
                }
            })
            .collect();
        let s = GridPosterior::from_log(&e, &log).summary();
        assert_eq!(s.kind, PosteriorKind::LowerBound);
        assert!(s.median.is_none() && s.ci95.1.is_none());
        let lo = s.ci95.0.unwrap();
        assert!(lo > 3.0 && lo < 4.3, "{lo}");
        let flipped: Vec<f64> = log.iter().rev().copied().collect();
        let s = GridPosterior::from_log(&e, &flipped).summary();
        assert_eq!(s.kind, PosteriorKind::UpperBound);
        assert!((s.ci95.1.unwrap() - (10.0 - lo)).abs() < 1e-6);
        let flat = vec![0.0; e.len()];
        let s = GridPosterior::from_log(&e, &flat).summary();
        assert_eq!(s.kind, PosteriorKind::Unconstrained);
        assert!((s.central95.0 - 0.25).abs() < 1e-9);
    }
}
