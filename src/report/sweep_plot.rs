//! The amplitude-vs-ε_ad plot of a sweep (paper, Fig. 4b): one series per
//! τ pair, branch and interface, as PNG + SVG.

use super::plot::{write_figure, Figure, Panel, Series, SeriesKind};
use crate::error::Result;
use crate::sim::sweep::SweepRow;
use std::path::{Path, PathBuf};

/// Plot amplitude vs ε_ad per branch and interface (paper Fig. 4b) to `<stem>.png/.svg`.
pub fn plot_amplitudes(rows: &[SweepRow], stem: &Path, title: &str) -> Result<[PathBuf; 2]> {
    // One series per (τ pair, branch, interface); τ enters the label only
    // when several pairs are plotted together (merged tables).
    let pair = |r: &SweepRow| format!("tau {:.2}/{:.2}", r.tau1, r.tau2);
    let mut keys: Vec<(String, &str, usize)> = rows
        .iter()
        .map(|r| (pair(r), r.branch.as_str(), r.interface))
        .collect();
    keys.sort();
    keys.dedup();
    let many_pairs = keys.iter().any(|k| k.0 != keys[0].0);
    let series = keys
        .iter()
        .enumerate()
        .map(|(i, (t, b, f))| {
            let pts: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| {
                    &pair(r) == t
                        && r.branch.as_str() == *b
                        && r.interface == *f
                        && r.zone.amplitude_um.is_finite()
                })
                .map(|r| (r.eps_ad_uj_m2, r.zone.amplitude_um))
                .collect();
            let label = if many_pairs {
                format!("{t}, {b}, interface {f}")
            } else {
                format!("{b}, interface {f}")
            };
            Series::line(label, pts, i).with_kind(SeriesKind::LinePoints)
        })
        .collect();
    let fig = Figure::new(vec![Panel {
        title: title.to_string(),
        x_label: "eps_ad (uJ/m^2)".into(),
        y_label: "amplitude (um)".into(),
        series,
        ..Default::default()
    }]);
    write_figure(&fig, stem)
}
