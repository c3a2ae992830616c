//! Per-group summary of a batch against a sample design (the design CSV of
//! `analyze --design`: file, agent, concentration_mg_ml, cell_state; rows
//! matched to files by `io::design::match_row`): per agent and
//! concentration the number of images analysed, the mean MAI over them and
//! its standard error (sample standard deviation / √n; NaN for n < 2) —
//! the paper's MAI-vs-concentration figure (its error bars are standard
//! deviations: SD = SE·√n). Groups come sorted by agent, then concentration.

use super::batch::MaiFileReport;
use crate::io::design::{match_row, Design};
use serde::{Deserialize, Serialize};

/// One agent and concentration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MaiGroup {
    /// Agent.
    pub(crate) agent: String,
    /// Concentration (mg/ml).
    pub(crate) concentration_mg_ml: f64,
    /// Images analysed.
    pub(crate) n_images: usize,
    /// Mean MAI.
    pub(crate) mai_mean: f64,
    /// Standard error of the mean MAI (NaN for n < 2).
    pub(crate) mai_se: f64,
}

/// Group the analysed files of `reports` by the design's agent and concentration.
pub fn group(design: &Design, reports: &[MaiFileReport]) -> Vec<MaiGroup> {
    let mut groups: Vec<(String, f64, Vec<f64>)> = Vec::new();
    for r in reports {
        let (Some(row), Ok(a)) = (match_row(design, &r.file), &r.outcome) else {
            continue;
        };
        match groups
            .iter_mut()
            .find(|g| g.0 == row.agent && g.1.to_bits() == row.concentration_mg_ml.to_bits())
        {
            Some(g) => g.2.push(a.summary.mai),
            None => groups.push((
                row.agent.clone(),
                row.concentration_mg_ml,
                vec![a.summary.mai],
            )),
        }
    }
    let mut out: Vec<MaiGroup> = groups
        .into_iter()
        .map(|(agent, c, v)| {
            let n = v.len();
            let mean = v.iter().sum::<f64>() / n as f64;
            let se = if n >= 2 {
                (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64 / n as f64)
                    .sqrt()
            } else {
                f64::NAN
            };
            MaiGroup {
                agent,
                concentration_mg_ml: c,
                n_images: n,
                mai_mean: mean,
                mai_se: se,
            }
        })
        .collect();
    out.sort_by(|a, b| {
        a.agent
            .cmp(&b.agent)
            .then(a.concentration_mg_ml.total_cmp(&b.concentration_mg_ml))
    });
    out
}
