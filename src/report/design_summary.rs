//! Per-group summary of a batch against a sample design (`--design
//! samples.csv` with columns file, agent, concentration_mg_ml, cell_state;
//! extra columns kept): n, mean amplitude ± standard error, fraction of each
//! shape class and of flat interfaces — the paper's Fig. 2(b,c) and Fig. 3.
//!
//! A design row matches a result's file when the paths are equal, when the
//! result's path ends with the design's (relative) path, or, failing both,
//! when the file names are equal. Standard error = sample standard
//! deviation / √n (empty for n < 2). Extra columns keep their value when it
//! is the same for the whole group, else the distinct values joined by `|`.

use crate::analysis::batch::PageReport;
use crate::error::{Error, Result};
use crate::io::design::{match_row, Design, DesignRow};
use crate::measure::shape_class::ShapeClass;
use std::path::Path;

/// Summary of one group.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct GroupSummary {
    /// Agent.
    pub(crate) agent: String,
    /// Concentration (mg/ml).
    pub(crate) concentration_mg_ml: f64,
    /// Cell state.
    pub(crate) cell_state: String,
    /// Extra column values.
    pub(crate) extra: Vec<String>,
    /// Files of the design in this group that have results.
    pub(crate) n_files: usize,
    /// Interfaces measured.
    pub(crate) n: usize,
    /// Mean amplitude (µm).
    pub(crate) mean_amplitude_um: f64,
    /// Standard error of the mean (µm); NaN for n < 2.
    pub(crate) se_amplitude_um: f64,
    /// Fractions of sigmoid, male-female, parachute, and of flat.
    pub(crate) fractions: [f64; 4],
}

/// Group the measured interfaces of `reports` by (agent, concentration, cell state).
pub(crate) fn summarize(design: &Design, reports: &[PageReport]) -> Vec<GroupSummary> {
    type Key = (String, u64, String);
    type Measured = (f64, ShapeClass, bool);
    type Group<'a> = (Key, Vec<&'a DesignRow>, Vec<Measured>, Vec<&'a Path>);
    let mut groups: Vec<Group> = Vec::new();
    for r in reports {
        let Some(row) = match_row(design, &r.file) else {
            continue;
        };
        let key = (
            row.agent.clone(),
            row.concentration_mg_ml.to_bits(),
            row.cell_state.clone(),
        );
        let pos = match groups.iter().position(|g| g.0 == key) {
            Some(p) => p,
            None => {
                groups.push((key, Vec::new(), Vec::new(), Vec::new()));
                groups.len() - 1
            }
        };
        let g = &mut groups[pos];
        if !g.1.contains(&row) {
            g.1.push(row);
        }
        if !g.3.contains(&r.file.as_path()) {
            g.3.push(r.file.as_path());
        }
        if let Ok(aggs) = &r.outcome {
            for a in aggs {
                for i in &a.interfaces {
                    g.2.push((i.zone.amplitude_um, i.zone.shape, i.zone.flat));
                }
            }
        }
    }
    let mut out: Vec<GroupSummary> = groups
        .into_iter()
        .map(|(key, rows, vals, files)| {
            let n = vals.len();
            let mean = vals.iter().map(|v| v.0).sum::<f64>() / n.max(1) as f64;
            let se = if n >= 2 {
                let var = vals.iter().map(|v| (v.0 - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
                (var / n as f64).sqrt()
            } else {
                f64::NAN
            };
            let frac = |f: &dyn Fn(&(f64, ShapeClass, bool)) -> bool| {
                if n == 0 {
                    f64::NAN
                } else {
                    vals.iter().filter(|v| f(v)).count() as f64 / n as f64
                }
            };
            let extra = (0..design.extra_columns.len())
                .map(|k| {
                    let mut v: Vec<&str> = rows.iter().map(|r| r.extra[k].as_str()).collect();
                    v.sort_unstable();
                    v.dedup();
                    v.join("|")
                })
                .collect();
            GroupSummary {
                agent: key.0,
                concentration_mg_ml: f64::from_bits(key.1),
                cell_state: key.2,
                extra,
                n_files: files.len(),
                n,
                mean_amplitude_um: if n == 0 { f64::NAN } else { mean },
                se_amplitude_um: se,
                fractions: [
                    frac(&|v| v.1 == ShapeClass::Sigmoid),
                    frac(&|v| v.1 == ShapeClass::MaleFemale),
                    frac(&|v| v.1 == ShapeClass::Parachute),
                    frac(&|v| v.2),
                ],
            }
        })
        .collect();
    out.sort_by(|a, b| {
        (a.agent.as_str(), a.cell_state.as_str())
            .cmp(&(b.agent.as_str(), b.cell_state.as_str()))
            .then(a.concentration_mg_ml.total_cmp(&b.concentration_mg_ml))
    });
    out
}

/// The summary as CSV text.
pub(crate) fn summary_csv(design: &Design, groups: &[GroupSummary]) -> Result<String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let bad = |e: csv::Error| Error::output("summary.csv", e);
    let mut header: Vec<String> = ["agent", "concentration_mg_ml", "cell_state"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    header.extend(design.extra_columns.iter().cloned());
    header.extend(
        [
            "n_files",
            "n",
            "mean_amplitude_um",
            "se_amplitude_um",
            "fraction_sigmoid",
            "fraction_male_female",
            "fraction_parachute",
            "fraction_flat",
        ]
        .iter()
        .map(|s| s.to_string()),
    );
    w.write_record(&header).map_err(bad)?;
    let num = |v: f64| {
        if v.is_finite() {
            format!("{v:.6}")
        } else {
            String::new()
        }
    };
    for g in groups {
        let mut row = vec![
            g.agent.clone(),
            num(g.concentration_mg_ml),
            g.cell_state.clone(),
        ];
        row.extend(g.extra.iter().cloned());
        row.push(g.n_files.to_string());
        row.push(g.n.to_string());
        row.push(num(g.mean_amplitude_um));
        row.push(num(g.se_amplitude_um));
        row.extend(g.fractions.iter().map(|&f| num(f)));
        w.write_record(&row).map_err(bad)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| Error::output("summary.csv", e))?;
    String::from_utf8(bytes).map_err(|e| Error::output("summary.csv", e))
}
