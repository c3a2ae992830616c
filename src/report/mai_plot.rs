//! The MAI-vs-concentration figure (paper, "Microscopic aggregation
//! index", figure (b)): one panel per agent (dextran and fibrinogen span
//! different concentration ranges), mean MAI ± standard error per
//! concentration, PNG + SVG through [`super::plot`].

use super::plot::{write_figure, Figure, Panel, Series, SeriesKind};
use crate::error::Result;
use crate::topview::groups::MaiGroup;
use std::path::{Path, PathBuf};

/// Write `mai_vs_concentration.{png,svg}` into `dir`; returns the two paths.
pub fn write_mai_plot(dir: &Path, groups: &[MaiGroup]) -> Result<[PathBuf; 2]> {
    let mut agents: Vec<&str> = groups.iter().map(|g| g.agent.as_str()).collect();
    agents.dedup();
    let panels = agents
        .iter()
        .enumerate()
        .map(|(k, agent)| {
            let gs: Vec<&MaiGroup> = groups.iter().filter(|g| g.agent == *agent).collect();
            let err = gs
                .iter()
                .map(|g| if g.mai_se.is_finite() { g.mai_se } else { 0.0 })
                .collect();
            Panel {
                title: format!("MAI vs concentration: {agent}"),
                x_label: "concentration (mg/ml)".into(),
                y_label: "MAI (aggregated / all cells), mean ± SE".into(),
                series: vec![Series::line(
                    *agent,
                    gs.iter()
                        .map(|g| (g.concentration_mg_ml, g.mai_mean))
                        .collect(),
                    k,
                )
                .with_kind(SeriesKind::LinePoints)
                .with_errors(err)],
                y_range: Some((0.0, 1.0)),
                ..Default::default()
            }
        })
        .collect();
    write_figure(&Figure::new(panels), &dir.join("mai_vs_concentration"))
}
