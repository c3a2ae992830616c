//! Outputs of `rouleau invert`: the per-row energies CSV, the per-group
//! summary CSV, the JSON document, and the bell-curve plot of ε_ad vs
//! concentration beside the paper's heuristic mapping
//! (`models/dextran70.toml`), which is drawn only for comparison. Per group
//! the plot shows the mean ± one standard error (bars: the spread between
//! cells) and, shifted slightly right, the median with its 95% bootstrap
//! interval (a vertical segment): the robust estimate, which one amplitude on
//! the saturation plateau cannot drag (see `inverse::groups`); shifted left,
//! the groups' mean lower and upper bounds with a short segment pointing the
//! open way, so groups of bounds only are not left out of the picture.

use super::plot::{write_figure, Figure, Panel, Series, SeriesKind};
use crate::error::{Error, Result};
use crate::inverse::{GroupSummary, InvertReport};
use crate::io::atomic::write_atomic;
use crate::model::AgentMapping;
use std::path::{Path, PathBuf};

fn opt(v: Option<f64>) -> String {
    v.map(|x| format!("{x:.6}")).unwrap_or_default()
}

/// The per-row table: one line per input row.
pub(crate) fn rows_csv(report: &InvertReport) -> Result<String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let io = |e: csv::Error| Error::output("energies.csv", e);
    w.write_record([
        "row",
        "file",
        "agent",
        "concentration_mg_ml",
        "group",
        "tau1",
        "tau2",
        "amplitude_um",
        "result",
        "eps_ad_uj_m2",
        "eps_low_uj_m2",
        "eps_high_uj_m2",
        "roots",
        "error",
        "curve",
        "warning",
    ])
    .map_err(io)?;
    for r in &report.rows {
        let roots: Vec<String> = r.roots.iter().map(|x| format!("{x:.6}")).collect();
        w.write_record([
            r.row.to_string(),
            r.file.clone().unwrap_or_default(),
            r.group.agent.clone().unwrap_or_default(),
            opt(r.group.concentration_mg_ml),
            r.group.label.clone().unwrap_or_default(),
            opt(r.tau1),
            opt(r.tau2),
            opt(r.amplitude_um),
            r.result.as_str().to_string(),
            opt(r.eps_ad_uj_m2),
            opt(r.eps_low_uj_m2),
            opt(r.eps_high_uj_m2),
            roots.join(";"),
            r.error.clone().unwrap_or_default(),
            r.curve.map(|c| c.as_str().to_string()).unwrap_or_default(),
            r.warning.clone().unwrap_or_default(),
        ])
        .map_err(io)?;
    }
    String::from_utf8(
        w.into_inner()
            .map_err(|e| Error::output("energies.csv", e))?,
    )
    .map_err(|e| Error::output("energies.csv", e))
}

/// The per-group table.
pub(crate) fn groups_csv(report: &InvertReport) -> Result<String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for g in &report.groups {
        w.serialize(g).map_err(|e| Error::output("groups.csv", e))?;
    }
    String::from_utf8(w.into_inner().map_err(|e| Error::output("groups.csv", e))?)
        .map_err(|e| Error::output("groups.csv", e))
}

/// The JSON document (`rows` and `groups`).
pub fn report_json(report: &InvertReport) -> Result<String> {
    serde_json::to_string_pretty(report).map_err(|e| Error::output("stdout", e))
}

/// Write `energies.csv`-style rows to `path` and the groups beside it (`<stem>_groups.csv`).
pub(crate) fn write_tables(report: &InvertReport, path: &Path) -> Result<[PathBuf; 2]> {
    write_atomic(path, rows_csv(report)?.as_bytes())?;
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "energies".into());
    let groups = path.with_file_name(format!("{stem}_groups.csv"));
    write_atomic(&groups, groups_csv(report)?.as_bytes())?;
    Ok([path.to_path_buf(), groups])
}

/// The bell-curve plot per agent, with the paper's mapping beside it when
/// `mapping` is for the same agent. Writes `eps_vs_concentration.{png,svg}`.
pub(crate) fn write_bell_plot(
    report: &InvertReport,
    mapping: Option<&AgentMapping>,
    all_variants: bool,
    dir: &Path,
) -> Result<Vec<PathBuf>> {
    match bell_figure(report, mapping, all_variants) {
        Some(fig) => Ok(write_figure(&fig, &dir.join("eps_vs_concentration"))?.to_vec()),
        None => Ok(vec![]),
    }
}

/// The bell-curve figure (`None` without any agent). The mapping is drawn
/// in its default variant only unless `all_variants`; the axes are scaled
/// to the data (means ± SE, medians and their intervals, bounds with their
/// segments), and the mapping's curve is cut where it leaves them — with
/// every variant asked for, the axes take in the curves too.
pub(crate) fn bell_figure(
    report: &InvertReport,
    mapping: Option<&AgentMapping>,
    all_variants: bool,
) -> Option<Figure> {
    let mut agents: Vec<String> = report
        .groups
        .iter()
        .filter_map(|g| g.agent.clone())
        .collect();
    agents.sort();
    agents.dedup();
    if agents.is_empty() {
        return None;
    }
    let cmax_all = report
        .groups
        .iter()
        .filter_map(|g| g.concentration_mg_ml)
        .fold(1.0, f64::max);
    let mut series = Vec::new();
    let mut curves = Vec::new();
    for (k, agent) in agents.iter().enumerate() {
        let mut pts: Vec<(f64, f64, f64)> = report
            .groups
            .iter()
            .filter(|g| g.agent.as_deref() == Some(agent.as_str()))
            .filter_map(|g| {
                Some((
                    g.concentration_mg_ml?,
                    g.eps_ad_uj_m2?,
                    g.eps_se_uj_m2.unwrap_or(0.0),
                ))
            })
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        series.push(
            Series::line(
                format!("{agent}: mean ± SE"),
                pts.iter().map(|p| (p.0, p.1)).collect(),
                k,
            )
            .with_kind(SeriesKind::LinePoints)
            .with_errors(pts.iter().map(|p| p.2).collect()),
        );
        // The median in its own colour, after the agents' and the mapping's.
        let median_color = agents.len() + mapping.map_or(0, |m| m.variants.len()) + k;
        series.extend(median_series(report, agent, median_color, 0.015 * cmax_all));
        // Two colours per agent (lower, upper) after every median's.
        let bound_color =
            agents.len() + mapping.map_or(0, |m| m.variants.len()) + agents.len() + 2 * k;
        series.extend(bound_series(report, agent, bound_color, -0.015 * cmax_all));
        if let Some(m) = mapping.filter(|m| &m.agent == agent) {
            let cmax = pts
                .iter()
                .map(|p| p.0)
                .fold(2.0 * m.peak_concentration_mg_ml, f64::max);
            for (j, v) in m.variants.iter().enumerate() {
                if !all_variants && v.name != m.default_variant {
                    continue;
                }
                let curve = (0..=100)
                    .map(|i| cmax * i as f64 / 100.0)
                    .filter_map(|c| m.eps_ad_uj_m2(&v.name, c).ok().map(|e| (c, e)))
                    .collect();
                curves.push(
                    Series::line(
                        format!(
                            "paper heuristic ({}, {} uJ/m2 max)",
                            v.name, v.eps_max_uj_m2
                        ),
                        curve,
                        agents.len() + j,
                    )
                    .with_kind(SeriesKind::Dashed),
                );
            }
        }
    }
    let (x_range, y_range) = if all_variants {
        (None, None)
    } else {
        (Some((0.0, 1.05 * cmax_all)), Some(data_y_range(&series)))
    };
    series.extend(curves);
    let panel = Panel {
        title: "Adhesion energy vs concentration (mean ± SE; median, 95% bootstrap)".into(),
        x_label: "concentration (mg/ml)".into(),
        y_label: "ε_ad (µJ/m²)".into(),
        series,
        x_range,
        y_range,
    };
    Some(Figure::new(vec![panel]))
}

/// From 0 (or the lowest point) to a little above the highest point of the
/// data series, error bars included; room at the top for the legend.
fn data_y_range(series: &[Series]) -> (f64, f64) {
    let (mut lo, mut hi) = (0.0f64, f64::NEG_INFINITY);
    for s in series {
        for (i, &(_, y)) in s.points.iter().enumerate() {
            let e = s
                .y_err
                .as_ref()
                .and_then(|e| e.get(i))
                .copied()
                .unwrap_or(0.0);
            if y.is_finite() && e.is_finite() {
                lo = lo.min(y - e);
                hi = hi.max(y + e);
            }
        }
    }
    if !(hi > lo) {
        return (0.0, 1.0);
    }
    (lo, hi + 0.35 * (hi - lo))
}

/// The mean lower and upper bounds of `agent`'s groups (markers `dx` beside
/// the means, with a segment of 1 µJ/m² pointing the way the bound is open),
/// so a group whose rows are all bounds — flat contacts, or amplitudes beyond
/// the curve — still shows on the plot.
fn bound_series(report: &InvertReport, agent: &str, color: usize, dx: f64) -> Vec<Series> {
    let groups: Vec<(f64, &GroupSummary)> = report
        .groups
        .iter()
        .filter(|g| g.agent.as_deref() == Some(agent))
        .filter_map(|g| Some((g.concentration_mg_ml? + dx, g)))
        .collect();
    let lower: Vec<(f64, f64)> = groups
        .iter()
        .filter_map(|(c, g)| Some((*c, g.lower_bound_mean_uj_m2?)))
        .collect();
    let upper: Vec<(f64, f64)> = groups
        .iter()
        .filter_map(|(c, g)| Some((*c, g.upper_bound_mean_uj_m2?)))
        .collect();
    let mut out = bound_markers(
        format!("{agent}: mean lower bound (eps >=)"),
        lower,
        1.0,
        color,
    );
    out.extend(bound_markers(
        format!("{agent}: mean upper bound (eps <=)"),
        upper,
        -1.0,
        color + 1,
    ));
    out
}

/// Markers at the bounds `pts` and one unnamed segment each, 1 µJ/m² long,
/// up (`sign` = 1) or down (−1): the way the bound is open.
fn bound_markers(name: String, pts: Vec<(f64, f64)>, sign: f64, color: usize) -> Vec<Series> {
    if pts.is_empty() {
        return vec![];
    }
    let mut out: Vec<Series> = pts
        .iter()
        .map(|&(c, b)| Series::line(String::new(), vec![(c, b), (c, b + sign)], color))
        .collect();
    out.push(Series::line(name, pts, color).with_kind(SeriesKind::Points));
    out
}

/// The medians of `agent`'s groups (markers, `dx` to the right of the means)
/// and one unnamed vertical segment per group for its bootstrap interval.
fn median_series(report: &InvertReport, agent: &str, color: usize, dx: f64) -> Vec<Series> {
    let groups: Vec<_> = report
        .groups
        .iter()
        .filter(|g| g.agent.as_deref() == Some(agent))
        .filter_map(|g| Some((g.concentration_mg_ml? + dx, g)))
        .collect();
    let mut medians: Vec<(f64, f64)> = groups
        .iter()
        .filter_map(|(c, g)| Some((*c, g.eps_median_uj_m2?)))
        .collect();
    medians.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out = vec![
        Series::line(format!("{agent}: median, 95% bootstrap"), medians, color)
            .with_kind(SeriesKind::Points),
    ];
    for (c, g) in &groups {
        if let (Some(lo), Some(hi)) = (g.eps_median_ci_low_uj_m2, g.eps_median_ci_high_uj_m2) {
            out.push(Series::line(String::new(), vec![(*c, lo), (*c, hi)], color));
        }
    }
    out
}
