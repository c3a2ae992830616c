//! Outputs of the posterior inversion (`inverse::bayes`): `energies.csv`
//! (one row per interface), `energies_groups.csv` (one row per agent and
//! concentration; an open end of a bound left empty), `energies.json` (the
//! same and every group's posterior on its grid), a ridgeline of the
//! groups' posteriors, and ε_ad vs concentration with the 68% and 95%
//! credible intervals beside the paper's heuristic mapping
//! (`models/dextran70.toml`, drawn for comparison only; its axis follows
//! the data, and the mapping's other variants — the 22.5 µJ/m² of the
//! paper's Fig. 3 caption — are drawn only on request).

use super::plot::{write_figure, Figure, Panel, Series, SeriesKind};
use crate::error::{Error, Result};
use crate::inverse::bayes::PosteriorReport;
use crate::inverse::posterior::{PosteriorKind, PosteriorSummary};
use crate::io::atomic::write_atomic;
use crate::model::AgentMapping;
use std::path::Path;

/// What the ε-vs-concentration plot draws beside the data.
#[derive(Debug, Clone)]
pub(crate) struct PlotOptions {
    /// The mapping (its default variant always).
    pub(crate) mapping: AgentMapping,
    /// Its other variants too.
    pub(crate) all_variants: bool,
}

fn opt(v: Option<f64>) -> String {
    v.map(|x| format!("{x:.4}")).unwrap_or_default()
}

fn summary_fields(s: &PosteriorSummary) -> [String; 7] {
    [
        s.kind.as_str().to_string(),
        opt(s.median),
        opt(s.mean),
        opt(s.ci68.0),
        opt(s.ci68.1),
        opt(s.ci95.0),
        opt(s.ci95.1),
    ]
}

const SUMMARY_COLUMNS: [&str; 7] = [
    "kind",
    "eps_median_uj_m2",
    "eps_mean_uj_m2",
    "eps_ci68_low_uj_m2",
    "eps_ci68_high_uj_m2",
    "eps_ci95_low_uj_m2",
    "eps_ci95_high_uj_m2",
];

fn finish(w: csv::Writer<Vec<u8>>, name: &str) -> Result<String> {
    let bytes = w.into_inner().map_err(|e| Error::output(name, e))?;
    String::from_utf8(bytes).map_err(|e| Error::output(name, e))
}

/// `energies.csv`.
pub(crate) fn cells_csv(r: &PosteriorReport) -> Result<String> {
    let io = |e: csv::Error| Error::output("energies.csv", e);
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut head = vec![
        "row",
        "file",
        "agent",
        "concentration_mg_ml",
        "group",
        "amplitude_um",
    ];
    head.extend(SUMMARY_COLUMNS);
    head.extend(["tau1", "tau2", "tau_source", "error"]);
    w.write_record(&head).map_err(io)?;
    for c in &r.cells {
        let mut rec = vec![
            c.row.to_string(),
            c.file.clone().unwrap_or_default(),
            c.group.agent.clone().unwrap_or_default(),
            opt(c.group.concentration_mg_ml),
            c.group.label.clone().unwrap_or_default(),
            opt(c.amplitude_um),
        ];
        rec.extend(summary_fields(&c.summary));
        rec.extend([
            opt(c.tau1),
            opt(c.tau2),
            c.tau_source.as_str().to_string(),
            c.error.clone().unwrap_or_default(),
        ]);
        w.write_record(&rec).map_err(io)?;
    }
    finish(w, "energies.csv")
}

/// `energies_groups.csv`.
pub(crate) fn groups_csv(r: &PosteriorReport) -> Result<String> {
    let io = |e: csv::Error| Error::output("energies_groups.csv", e);
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut head = vec!["agent", "concentration_mg_ml", "n_cells"];
    head.extend(SUMMARY_COLUMNS);
    w.write_record(&head).map_err(io)?;
    for g in &r.groups {
        let mut rec = vec![
            g.group.agent.clone().unwrap_or_default(),
            opt(g.group.concentration_mg_ml),
            g.n_cells.to_string(),
        ];
        rec.extend(summary_fields(&g.summary));
        w.write_record(&rec).map_err(io)?;
    }
    finish(w, "energies_groups.csv")
}

/// Write the tables (`path`, `<stem>_groups.csv`, `<stem>.json`) and the
/// plots (into `plot_dir`).
pub(crate) fn write_posterior_outputs(
    r: &PosteriorReport,
    path: Option<&Path>,
    plot_dir: Option<&Path>,
    plot: &PlotOptions,
) -> Result<()> {
    if let Some(path) = path {
        write_atomic(path, cells_csv(r)?.as_bytes())?;
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "energies".into());
        write_atomic(
            &path.with_file_name(format!("{stem}_groups.csv")),
            groups_csv(r)?.as_bytes(),
        )?;
        let json = serde_json::to_string_pretty(r).map_err(|e| Error::output(path, e))?;
        write_atomic(&path.with_extension("json"), json.as_bytes())?;
    }
    if let Some(dir) = plot_dir {
        write_figure(&ridgeline_figure(r), &dir.join("posterior_groups"))?;
        if let Some(f) = eps_figure(r, plot) {
            write_figure(&f, &dir.join("eps_vs_concentration"))?;
        }
    }
    Ok(())
}

fn label(g: &crate::inverse::GroupKey) -> String {
    let mut s = g.agent.clone().unwrap_or_else(|| "group".into());
    if let Some(c) = g.concentration_mg_ml {
        s.push_str(&format!(" {c} mg/ml"));
    }
    if let Some(l) = &g.label {
        s.push_str(&format!(" {l}"));
    }
    s
}

/// Each group's posterior, scaled to a common peak height and stacked.
pub(crate) fn ridgeline_figure(r: &PosteriorReport) -> Figure {
    let series: Vec<Series> = r
        .groups
        .iter()
        .enumerate()
        .map(|(k, g)| {
            let peak = g.posterior.density.iter().copied().fold(0.0, f64::max);
            let pts = g
                .posterior
                .eps_uj_m2
                .iter()
                .zip(&g.posterior.density)
                .map(|(e, d)| (*e, k as f64 + 0.9 * d / peak.max(f64::MIN_POSITIVE)))
                .collect();
            Series::line(
                format!("{} ({})", label(&g.group), g.summary.kind.as_str()),
                pts,
                k,
            )
        })
        .collect();
    let panel = Panel {
        title: "Posterior of ε_ad per group (each scaled to its peak, stacked)".into(),
        x_label: "ε_ad (µJ/m²)".into(),
        y_label: "group (stacked densities)".into(),
        series,
        ..Default::default()
    };
    Figure::new(vec![panel])
}

/// Medians and credible intervals per concentration, the mapping beside
/// them; `None` without concentrations.
pub(crate) fn eps_figure(r: &PosteriorReport, plot: &PlotOptions) -> Option<Figure> {
    let groups: Vec<(f64, &PosteriorSummary)> = r
        .groups
        .iter()
        .filter_map(|g| Some((g.group.concentration_mg_ml?, &g.summary)))
        .collect();
    if groups.is_empty() {
        return None;
    }
    let (_, eps_max) = (
        r.eps_grid_uj_m2[0],
        r.eps_grid_uj_m2[r.eps_grid_uj_m2.len() - 1],
    );
    let mut series = Vec::new();
    let medians: Vec<(f64, f64)> = groups
        .iter()
        .filter_map(|(c, s)| Some((*c, s.median?)))
        .collect();
    // Points, not a line: a line would run through the groups that have
    // only a bound, below their bound.
    series.push(Series::line("posterior median", medians, 0).with_kind(SeriesKind::Points));
    // The axis follows the data (closed intervals, bounds plus a margin)
    // and the mapping drawn; an open end is drawn to the axis' top.
    let m = &plot.mapping;
    let shown = |name: &str| plot.all_variants || name == m.default_variant;
    let top = groups
        .iter()
        .map(|(_, s)| s.ci95.1.unwrap_or(s.ci95.0.unwrap_or(0.0) + 1.5))
        .chain(
            m.variants
                .iter()
                .filter(|v| shown(&v.name))
                .map(|v| v.eps_max_uj_m2),
        )
        .fold(1.0, f64::max);
    let y_max = (1.1 * top).min(eps_max * 1.05).max(1.0);
    for (k, (c, s)) in groups.iter().enumerate() {
        // 95% as a segment, 68% beside it; an open end drawn to the top of
        // the axis with a marker at the bound. One legend entry per level.
        let open = |v: Option<f64>| v.unwrap_or(y_max).min(y_max);
        let (lo95, hi95) = (s.ci95.0.unwrap_or(0.0), open(s.ci95.1));
        let (lo68, hi68) = (s.ci68.0.unwrap_or(0.0), open(s.ci68.1));
        let first = |name: &str| {
            if k == 0 {
                name.to_string()
            } else {
                String::new()
            }
        };
        series.push(Series::line(
            first("95% credible interval"),
            vec![(*c, lo95), (*c, hi95)],
            1,
        ));
        series.push(Series::line(
            first("68% credible interval"),
            vec![(*c + 1.0, lo68), (*c + 1.0, hi68)],
            2,
        ));
        if s.kind == PosteriorKind::LowerBound {
            let name = if groups[..k]
                .iter()
                .any(|(_, g)| g.kind == PosteriorKind::LowerBound)
            {
                String::new()
            } else {
                "95% lower bound".to_string()
            };
            series.push(Series::line(name, vec![(*c, lo95)], 3).with_kind(SeriesKind::Points));
        }
    }
    let cmax = groups.iter().map(|g| g.0).fold(1.0, f64::max);
    for (j, v) in m.variants.iter().enumerate() {
        if !shown(&v.name) {
            continue;
        }
        let curve = (0..=100)
            .map(|i| cmax * i as f64 / 100.0)
            .filter_map(|c| m.eps_ad_uj_m2(&v.name, c).ok().map(|e| (c, e)))
            .collect();
        series.push(
            Series::line(
                format!(
                    "paper heuristic ({}, {} uJ/m2 max)",
                    v.name, v.eps_max_uj_m2
                ),
                curve,
                4 + j,
            )
            .with_kind(SeriesKind::Dashed),
        );
    }
    let panel = Panel {
        title: "ε_ad vs concentration (posterior median, 68% and 95% credible intervals)".into(),
        x_label: "concentration (mg/ml)".into(),
        y_label: "ε_ad (µJ/m²)".into(),
        series,
        y_range: Some((0.0, y_max)),
        ..Default::default()
    };
    Some(Figure::new(vec![panel]))
}
