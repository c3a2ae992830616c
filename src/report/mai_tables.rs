//! The tables of `rouleau mai`, whole or absent (`io::atomic`):
//! - `mai.csv`, one row per image: `file, n_cells, n_aggregated_cells, mai,
//!   n_clusters, density_per_mm2`, then `page, pixel_um,
//!   pixel_size_source` (calibration) and `error` (empty when the image was
//!   analysed; a file that failed is a row with its error and empty numbers);
//! - `mai_cells.csv`, one row per counted cell (border rule):
//!   `file, cell, x_px, y_px, area_um2, cluster, aggregated`;
//! - `mai_groups.csv`, one row per agent and concentration of the design:
//!   `agent, concentration_mg_ml, n_images, mai_mean, mai_se`;
//! - the JSON: `files[]` (each image's numbers, its counted cells and its
//!   contacts) and `groups[]`.

use crate::error::{Error, Result};
use crate::io::atomic::write_text_atomic;
use crate::io::csv_text::csv_text;
use crate::topview::batch::MaiFileReport;
use crate::topview::groups::MaiGroup;
use crate::topview::mai::{CellRecord, ContactRecord, MaiSummary, MAI_COLUMNS};
use serde::Serialize;
use std::path::Path;

fn num(v: f64, digits: usize) -> String {
    if v.is_finite() {
        format!("{v:.digits$}")
    } else {
        String::new()
    }
}

fn header(cols: &[&str]) -> Vec<String> {
    cols.iter().map(|s| s.to_string()).collect()
}

/// `mai.csv`.
pub(crate) fn mai_csv(reports: &[MaiFileReport]) -> Result<String> {
    let mut rows = vec![header(
        &[
            &MAI_COLUMNS[..],
            &["page", "pixel_um", "pixel_size_source", "error"],
        ]
        .concat(),
    )];
    for r in reports {
        let mut row = vec![r.file.display().to_string()];
        match &r.outcome {
            Ok(a) => {
                let s = &a.summary;
                row.extend([
                    s.n_cells.to_string(),
                    s.n_aggregated_cells.to_string(),
                    num(s.mai, 6),
                    s.n_clusters.to_string(),
                    num(s.density_per_mm2, 1),
                ]);
            }
            Err(_) => row.extend(std::iter::repeat_n(String::new(), 5)),
        }
        row.push(r.page.map(|p| p.to_string()).unwrap_or_default());
        row.push(r.pixel_um.to_string());
        row.push(r.pixel_size_source.as_str().to_string());
        row.push(r.outcome.as_ref().err().cloned().unwrap_or_default());
        rows.push(row);
    }
    csv_text("mai.csv", &rows)
}

/// `mai_cells.csv`.
pub(crate) fn cells_csv(reports: &[MaiFileReport]) -> Result<String> {
    let mut rows = vec![header(&[
        "file",
        "cell",
        "x_px",
        "y_px",
        "area_um2",
        "cluster",
        "aggregated",
    ])];
    for r in reports {
        let Ok(a) = &r.outcome else { continue };
        for c in a.cells.iter().filter(|c| c.counted) {
            rows.push(vec![
                r.file.display().to_string(),
                c.cell.to_string(),
                num(c.x_px, 2),
                num(c.y_px, 2),
                num(c.area_um2, 3),
                c.cluster.to_string(),
                c.aggregated.to_string(),
            ]);
        }
    }
    csv_text("mai_cells.csv", &rows)
}

/// `mai_groups.csv`.
pub(crate) fn groups_csv(groups: &[MaiGroup]) -> Result<String> {
    let mut rows = vec![header(&[
        "agent",
        "concentration_mg_ml",
        "n_images",
        "mai_mean",
        "mai_se",
    ])];
    for g in groups {
        rows.push(vec![
            g.agent.clone(),
            num(g.concentration_mg_ml, 3),
            g.n_images.to_string(),
            num(g.mai_mean, 6),
            num(g.mai_se, 6),
        ]);
    }
    csv_text("mai_groups.csv", &rows)
}

#[derive(Serialize)]
struct FileJson<'a> {
    file: String,
    page: Option<usize>,
    pixel_um: f64,
    pixel_size_source: &'a str,
    error: Option<&'a str>,
    #[serde(flatten)]
    summary: Option<&'a MaiSummary>,
    cells: Vec<&'a CellRecord>,
    contacts: Vec<&'a ContactRecord>,
}

#[derive(Serialize)]
struct GroupJson<'a> {
    agent: &'a str,
    concentration_mg_ml: f64,
    n_images: usize,
    mai_mean: f64,
    mai_se: Option<f64>,
}

#[derive(Serialize)]
struct AllJson<'a> {
    files: Vec<FileJson<'a>>,
    groups: Vec<GroupJson<'a>>,
}

/// The JSON: `files[]` (numbers, counted cells, contacts) and `groups[]`
/// (an SE of NaN, n < 2, is `null`).
pub fn to_json(reports: &[MaiFileReport], groups: &[MaiGroup]) -> Result<String> {
    let files = reports
        .iter()
        .map(|r| {
            let ok = r.outcome.as_ref().ok();
            FileJson {
                file: r.file.display().to_string(),
                page: r.page,
                pixel_um: r.pixel_um,
                pixel_size_source: r.pixel_size_source.as_str(),
                error: r.outcome.as_ref().err().map(String::as_str),
                summary: ok.map(|a| &a.summary),
                cells: ok
                    .map(|a| a.cells.iter().filter(|c| c.counted).collect())
                    .unwrap_or_default(),
                contacts: ok
                    .map(|a| a.contacts.iter().filter(|c| c.contact).collect())
                    .unwrap_or_default(),
            }
        })
        .collect();
    let groups = groups
        .iter()
        .map(|g| GroupJson {
            agent: &g.agent,
            concentration_mg_ml: g.concentration_mg_ml,
            n_images: g.n_images,
            mai_mean: g.mai_mean,
            mai_se: g.mai_se.is_finite().then_some(g.mai_se),
        })
        .collect();
    serde_json::to_string_pretty(&AllJson { files, groups })
        .map_err(|e| Error::output("mai.json", e))
}

/// Write `mai.csv`, `mai_cells.csv`, `mai.json` and (with groups)
/// `mai_groups.csv` into `dir`.
pub fn write_tables(
    dir: &Path,
    reports: &[MaiFileReport],
    groups: Option<&[MaiGroup]>,
) -> Result<()> {
    write_text_atomic(&dir.join("mai.csv"), &mai_csv(reports)?)?;
    write_text_atomic(&dir.join("mai_cells.csv"), &cells_csv(reports)?)?;
    write_text_atomic(
        &dir.join("mai.json"),
        &(to_json(reports, groups.unwrap_or(&[]))? + "\n"),
    )?;
    if let Some(g) = groups {
        write_text_atomic(&dir.join("mai_groups.csv"), &groups_csv(g)?)?;
    }
    Ok(())
}

/// The per-group table as aligned text, for the terminal.
pub fn groups_text(groups: &[MaiGroup]) -> String {
    let mut out = format!(
        "{:<16} {:>14} {:>8} {:>9} {:>8}\n",
        "agent", "conc. (mg/ml)", "images", "MAI mean", "MAI SE"
    );
    for g in groups {
        out.push_str(&format!(
            "{:<16} {:>14} {:>8} {:>9.3} {:>8}\n",
            g.agent,
            num(g.concentration_mg_ml, 2),
            g.n_images,
            g.mai_mean,
            if g.mai_se.is_finite() {
                format!("{:.3}", g.mai_se)
            } else {
                "-".into()
            }
        ));
    }
    out
}

/// The per-image table as aligned text, for the terminal.
pub fn files_text(reports: &[MaiFileReport]) -> String {
    let mut out = format!(
        "{:<40} {:>7} {:>10} {:>6} {:>9} {:>12}\n",
        "file", "cells", "aggregated", "MAI", "clusters", "cells/mm2"
    );
    for r in reports {
        let name = r.file.display().to_string();
        match &r.outcome {
            Ok(a) => {
                let s = &a.summary;
                out.push_str(&format!(
                    "{:<40} {:>7} {:>10} {:>6.3} {:>9} {:>12.0}\n",
                    name, s.n_cells, s.n_aggregated_cells, s.mai, s.n_clusters, s.density_per_mm2
                ));
            }
            Err(e) => out.push_str(&format!("{name:<40} error: {e}\n")),
        }
    }
    out
}
