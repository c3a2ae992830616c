//! Plots of a design summary, PNG + SVG through the shared
//! [`super::plot`] helper:
//! - `amplitude_vs_concentration`: mean amplitude ± standard error per
//!   (agent, cell state), as the paper's Fig. 3;
//! - `shape_fractions_vs_concentration`: fraction of sigmoid, male-female
//!   and parachute per (agent, cell state), as the paper's Fig. 2(b,c).

use super::design_summary::GroupSummary;
use super::plot::{write_figure, Figure, Panel, Series, SeriesKind};
use crate::error::Result;
use std::path::Path;

/// Series of the groups: (label, groups sorted by concentration).
fn series(groups: &[GroupSummary]) -> Vec<(String, Vec<&GroupSummary>)> {
    let mut out: Vec<(String, Vec<&GroupSummary>)> = Vec::new();
    for g in groups {
        let label = format!("{} {}", g.agent, g.cell_state).trim().to_string();
        match out.iter_mut().find(|s| s.0 == label) {
            Some(s) => s.1.push(g),
            None => out.push((label, vec![g])),
        }
    }
    for s in &mut out {
        s.1.sort_by(|a, b| a.concentration_mg_ml.total_cmp(&b.concentration_mg_ml));
    }
    out
}

fn amplitude_panel(groups: &[GroupSummary]) -> Panel {
    let series = series(groups)
        .into_iter()
        .enumerate()
        .map(|(k, (label, gs))| {
            let gs: Vec<&GroupSummary> = gs
                .into_iter()
                .filter(|g| g.mean_amplitude_um.is_finite())
                .collect();
            // No SE (n < 2) draws no bar.
            let err = gs
                .iter()
                .map(|g| {
                    if g.se_amplitude_um.is_finite() {
                        g.se_amplitude_um
                    } else {
                        0.0
                    }
                })
                .collect();
            Series::line(
                label,
                gs.iter()
                    .map(|g| (g.concentration_mg_ml, g.mean_amplitude_um))
                    .collect(),
                k,
            )
            .with_kind(SeriesKind::LinePoints)
            .with_errors(err)
        })
        .collect();
    Panel {
        title: "Contact-zone amplitude vs concentration".into(),
        x_label: "concentration (mg/ml)".into(),
        y_label: "amplitude (µm), mean ± SE".into(),
        series,
        ..Default::default()
    }
}

fn fractions_panel(groups: &[GroupSummary]) -> Panel {
    let classes = ["sigmoid", "male-female", "parachute"];
    let mut out = Vec::new();
    for (k, (label, gs)) in series(groups).into_iter().enumerate() {
        for (ci, class) in classes.iter().enumerate() {
            let pts = gs
                .iter()
                .filter(|g| g.fractions[ci].is_finite())
                .map(|g| (g.concentration_mg_ml, g.fractions[ci]))
                .collect();
            let kind = if k == 0 {
                SeriesKind::LinePoints
            } else {
                SeriesKind::Dashed
            };
            out.push(Series::line(format!("{class} ({label})"), pts, ci).with_kind(kind));
        }
    }
    Panel {
        title: "Shape classes vs concentration".into(),
        x_label: "concentration (mg/ml)".into(),
        y_label: "fraction of interfaces".into(),
        y_range: Some((0.0, fraction_top(&out))),
        series: out,
        ..Default::default()
    }
}

/// The amplitude figure and the shape-fraction figure of the groups.
pub(crate) fn design_figures(groups: &[GroupSummary]) -> [Figure; 2] {
    [
        Figure::new(vec![amplitude_panel(groups)]),
        Figure::new(vec![fractions_panel(groups)]),
    ]
}

/// Top of the fraction axis: a little above the largest fraction drawn
/// (fractions stay fractions: never above 1.05, at least 0.1).
fn fraction_top(series: &[Series]) -> f64 {
    let max = series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    (max * 1.1).clamp(0.1, 1.05)
}

/// Write both plots (PNG + SVG) into `dir`.
pub(crate) fn write_design_plots(dir: &Path, groups: &[GroupSummary]) -> Result<()> {
    let [amplitude, fractions] = design_figures(groups);
    write_figure(&amplitude, &dir.join("amplitude_vs_concentration"))?;
    write_figure(&fractions, &dir.join("shape_fractions_vs_concentration"))?;
    Ok(())
}
