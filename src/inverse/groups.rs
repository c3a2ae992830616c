//! Per-group statistics of inverted ε_ad (per agent and concentration).
//!
//! Over the rows of a group that gave a value:
//! - the mean ε_ad and its standard error s/√n: the spread between cells,
//!   as a ±1 SE bar (≈ 68% for a normal mean; no claim beyond that);
//! - a 95% bootstrap interval of the mean (percentile method, 2000
//!   resamples, seeded: the same input gives the same interval);
//! - the median, the robust estimate: near saturation A(ε_ad) is flat, so one
//!   amplitude on the plateau inverts to a far-off ε_ad and can move a mean
//!   by several µJ/m² while the median moves by at most one rank; with a 95%
//!   percentile bootstrap interval of the median (same resamples' seed). For
//!   small n the median's bootstrap distribution is lumpy (it takes only the
//!   sample's values or midpoints), so its interval is coarse — still the
//!   range where the median of a resampled group falls 95% of the time.
//!
//! Rows that gave only a bound are counted separately, not averaged in: a
//! flat contact says ε_ad ≤ ε_c, not ε_ad = ε_c.

use super::input::GroupKey;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

/// Bootstrap resamples per group.
const BOOTSTRAP: usize = 2000;

/// Statistics of one group.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GroupSummary {
    /// Agent, if known.
    pub(crate) agent: Option<String>,
    /// Concentration in mg/ml, if known.
    pub(crate) concentration_mg_ml: Option<f64>,
    /// Group label, if any.
    pub(crate) group: Option<String>,
    /// Rows with a value.
    pub(crate) n: usize,
    /// Rows giving only an upper bound (flat contacts).
    pub(crate) n_upper_bound: usize,
    /// Rows giving only a lower bound.
    pub(crate) n_lower_bound: usize,
    /// Rows that failed.
    pub(crate) n_error: usize,
    /// Mean ε_ad of the values (µJ/m²).
    pub(crate) eps_ad_uj_m2: Option<f64>,
    /// Standard error of the mean (µJ/m²).
    pub(crate) eps_se_uj_m2: Option<f64>,
    /// 95% bootstrap interval of the mean, low end (µJ/m²).
    pub(crate) eps_ci_low_uj_m2: Option<f64>,
    /// 95% bootstrap interval of the mean, high end (µJ/m²).
    pub(crate) eps_ci_high_uj_m2: Option<f64>,
    /// Median ε_ad of the values (µJ/m²): the robust estimate.
    pub(crate) eps_median_uj_m2: Option<f64>,
    /// 95% bootstrap interval of the median, low end (µJ/m²).
    pub(crate) eps_median_ci_low_uj_m2: Option<f64>,
    /// 95% bootstrap interval of the median, high end (µJ/m²).
    pub(crate) eps_median_ci_high_uj_m2: Option<f64>,
    /// Mean of the upper bounds, when the group has any (µJ/m²).
    pub(crate) upper_bound_mean_uj_m2: Option<f64>,
    /// Mean of the lower bounds (amplitudes above the curve's largest), when
    /// the group has any (µJ/m²).
    pub(crate) lower_bound_mean_uj_m2: Option<f64>,
    /// Mean over the group's values of their intervals' low ends (µJ/m²): with
    /// the high end, the range the group's ε_ad may span once the τ
    /// dispersity and the fit error are allowed for (not a confidence interval).
    pub(crate) eps_low_mean_uj_m2: Option<f64>,
    /// Mean of the intervals' high ends (µJ/m²); `None` when any is open.
    pub(crate) eps_high_mean_uj_m2: Option<f64>,
}

/// What one row contributes to its group.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Contribution {
    /// A value with its interval (high end `None` when open).
    Value(f64, f64, Option<f64>),
    /// An upper bound.
    Upper(f64),
    /// A lower bound.
    Lower(f64),
    /// An error.
    Error,
}

/// Summarise each group; groups come out sorted by agent, then concentration, then label.
pub(crate) fn summarise_groups(rows: &[(GroupKey, Contribution)], seed: u64) -> Vec<GroupSummary> {
    let mut keys: Vec<GroupKey> = Vec::new();
    for (k, _) in rows {
        if !keys.contains(k) {
            keys.push(k.clone());
        }
    }
    keys.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    keys.iter()
        .map(|key| {
            let of = |f: &dyn Fn(&Contribution) -> Option<f64>| -> Vec<f64> {
                rows.iter()
                    .filter(|(k, _)| k == key)
                    .filter_map(|(_, c)| f(c))
                    .collect()
            };
            let values = of(&|c| {
                if let Contribution::Value(v, _, _) = c {
                    Some(*v)
                } else {
                    None
                }
            });
            let lows = of(&|c| {
                if let Contribution::Value(_, lo, _) = c {
                    Some(*lo)
                } else {
                    None
                }
            });
            let highs: Option<Vec<f64>> = rows
                .iter()
                .filter(|(k, _)| k == key)
                .filter_map(|(_, c)| match c {
                    Contribution::Value(_, _, hi) => Some(*hi),
                    _ => None,
                })
                .collect();
            let uppers = of(&|c| {
                if let Contribution::Upper(v) = c {
                    Some(*v)
                } else {
                    None
                }
            });
            let lowers = of(&|c| {
                if let Contribution::Lower(v) = c {
                    Some(*v)
                } else {
                    None
                }
            });
            let errors = rows
                .iter()
                .filter(|(k, c)| k == key && matches!(c, Contribution::Error))
                .count();
            let (mean, se) = mean_se(&values);
            let ci = bootstrap_ci(&values, seed, mean_of);
            let median_ci = bootstrap_ci(&values, seed, median_of);
            GroupSummary {
                agent: key.agent.clone(),
                concentration_mg_ml: key.concentration_mg_ml,
                group: key.label.clone(),
                n: values.len(),
                n_upper_bound: uppers.len(),
                n_lower_bound: lowers.len(),
                n_error: errors,
                eps_ad_uj_m2: mean,
                eps_se_uj_m2: se,
                eps_ci_low_uj_m2: ci.map(|c| c.0),
                eps_ci_high_uj_m2: ci.map(|c| c.1),
                eps_median_uj_m2: (!values.is_empty()).then(|| median_of(&mut values.clone())),
                eps_median_ci_low_uj_m2: median_ci.map(|c| c.0),
                eps_median_ci_high_uj_m2: median_ci.map(|c| c.1),
                upper_bound_mean_uj_m2: mean_se(&uppers).0,
                lower_bound_mean_uj_m2: mean_se(&lowers).0,
                eps_low_mean_uj_m2: mean_se(&lows).0,
                eps_high_mean_uj_m2: highs.and_then(|h| mean_se(&h).0),
            }
        })
        .collect()
}

/// Mean and standard error (None for the SE of fewer than two values).
pub(crate) fn mean_se(v: &[f64]) -> (Option<f64>, Option<f64>) {
    if v.is_empty() {
        return (None, None);
    }
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    if v.len() < 2 {
        return (Some(mean), None);
    }
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (Some(mean), Some((var / n).sqrt()))
}

fn mean_of(v: &mut [f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// The median (mean of the two middle values for an even count).
pub(crate) fn median_of(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Percentile 95% bootstrap interval of `statistic`.
fn bootstrap_ci(v: &[f64], seed: u64, statistic: fn(&mut [f64]) -> f64) -> Option<(f64, f64)> {
    if v.len() < 2 {
        return None;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut sample = vec![0.0; v.len()];
    let mut stats: Vec<f64> = (0..BOOTSTRAP)
        .map(|_| {
            for s in sample.iter_mut() {
                *s = v[rng.random_range(0..v.len())];
            }
            statistic(&mut sample)
        })
        .collect();
    stats.sort_by(f64::total_cmp);
    let at = |q: f64| stats[((q * (BOOTSTRAP - 1) as f64).round() as usize).min(BOOTSTRAP - 1)];
    Some((at(0.025), at(0.975)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_standard_error() {
        let (m, se) = mean_se(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(m, Some(2.5));
        // s = √(5/3), SE = s/2.
        assert!((se.unwrap() - (5.0f64 / 3.0).sqrt() / 2.0).abs() < 1e-12);
        assert_eq!(mean_se(&[7.0]), (Some(7.0), None));
    }

    #[test]
    fn groups_count_bounds_separately_and_are_reproducible() {
        let g = |c: f64| GroupKey {
            agent: Some("dextran".into()),
            concentration_mg_ml: Some(c),
            label: None,
        };
        let rows = vec![
            (g(60.0), Contribution::Value(6.0, 5.0, Some(7.0))),
            (g(60.0), Contribution::Value(7.0, 6.0, Some(8.0))),
            (g(60.0), Contribution::Value(8.0, 7.0, None)),
            (g(60.0), Contribution::Upper(3.0)),
            (g(20.0), Contribution::Error),
            (g(20.0), Contribution::Lower(9.0)),
        ];
        let s = summarise_groups(&rows, 7);
        assert_eq!(s.len(), 2);
        assert_eq!(s[0].concentration_mg_ml, Some(20.0));
        assert_eq!((s[0].n, s[0].n_lower_bound, s[0].n_error), (0, 1, 1));
        assert_eq!((s[1].n, s[1].n_upper_bound), (3, 1));
        assert_eq!(s[1].eps_ad_uj_m2, Some(7.0));
        assert_eq!(s[1].eps_low_mean_uj_m2, Some(6.0));
        assert_eq!(
            s[1].eps_high_mean_uj_m2, None,
            "one open interval opens the group's"
        );
        let (lo, hi) = (
            s[1].eps_ci_low_uj_m2.unwrap(),
            s[1].eps_ci_high_uj_m2.unwrap(),
        );
        assert!((6.0..7.0).contains(&lo) && hi > 7.0 && hi <= 8.0);
        assert_eq!(summarise_groups(&rows, 7), s);
    }

    #[test]
    fn median_resists_a_plateau_outlier() {
        let g = GroupKey {
            agent: Some("dextran".into()),
            concentration_mg_ml: Some(60.0),
            label: None,
        };
        // Nine cells near 4 µJ/m² and one amplitude on the plateau inverted to 20.
        let values = [3.6, 3.8, 3.9, 4.0, 4.0, 4.1, 4.2, 4.3, 4.4, 20.0];
        let rows: Vec<_> = values
            .iter()
            .map(|&v| (g.clone(), Contribution::Value(v, v, Some(v))))
            .collect();
        let s = &summarise_groups(&rows, 3)[0];
        let mean = s.eps_ad_uj_m2.unwrap();
        assert!((mean - 5.63).abs() < 1e-9, "{mean}");
        // Median of the ten: (4.0 + 4.1) / 2.
        assert!((s.eps_median_uj_m2.unwrap() - 4.05).abs() < 1e-12);
        let (lo, hi) = (
            s.eps_median_ci_low_uj_m2.unwrap(),
            s.eps_median_ci_high_uj_m2.unwrap(),
        );
        // The median's resamples stay among the bulk's values; the mean's reach the outlier.
        assert!(
            lo >= 3.6 && hi <= 4.4 && lo < 4.05 && hi > 4.05,
            "{lo} {hi}"
        );
        assert!(s.eps_ci_high_uj_m2.unwrap() > 6.0);
        assert_eq!(median_of(&mut [3.0, 1.0, 2.0]), 2.0);
    }
}
