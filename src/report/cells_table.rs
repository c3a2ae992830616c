//! `cells.csv`: one row per cell of every analysed aggregate — its outline
//! geometry and reduced area τ with its 1σ error
//! ([`crate::analysis::cell_outline`]), beside `results.csv` (the
//! interfaces' `tau1`/`tau2` refer to these cells by `aggregate` and `cell`).

use crate::analysis::batch::PageReport;
use crate::analysis::cell_outline::CellOutline;
use crate::error::{Error, Result};
use crate::io::page_origin::PageOrigin;
use crate::io::record_csv::{columns_of, Floats, RecordCsv};
use crate::measure::reduced_area::CellGeometry;
use serde::Serialize;
use std::path::{Path, PathBuf};

#[derive(Serialize)]
struct CellRow<'a> {
    file: String,
    #[serde(flatten)]
    origin: &'a PageOrigin,
    aggregate: usize,
    cell: usize,
    #[serde(flatten)]
    geometry: &'a CellGeometry,
    tau_err: f64,
    touches_border: bool,
}

fn row<'a>(
    file: String,
    origin: &'a PageOrigin,
    aggregate: usize,
    o: &'a CellOutline,
) -> CellRow<'a> {
    CellRow {
        file,
        origin,
        aggregate,
        cell: o.index,
        geometry: &o.geometry,
        tau_err: o.tau_err,
        touches_border: o.touches_border,
    }
}

/// The `cells.csv` text of `reports` (floats with 6 decimals).
pub(crate) fn to_cells_csv(reports: &[PageReport]) -> Result<String> {
    let bad = |e: String| Error::output("cells.csv", e);
    let origin = PageOrigin::unread(0.0, crate::io::pixel_size::PixelSizeSource::Default);
    let geometry = CellGeometry::of_polygon(&[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
        .ok_or_else(|| bad("no sample geometry".into()))?;
    let sample = CellOutline {
        index: 0,
        geometry,
        tau_err: 0.0,
        touches_border: false,
        points_px: Vec::new(),
    };
    let columns = columns_of(&row(String::new(), &origin, 0, &sample));
    let mut table = RecordCsv::new(columns, Floats::Fixed(6)).map_err(bad)?;
    for r in reports {
        let Ok(aggs) = &r.outcome else { continue };
        for (a, agg) in aggs.iter().enumerate() {
            for o in &agg.outlines {
                table
                    .push(&row(r.file.display().to_string(), &r.origin, a, o))
                    .map_err(bad)?;
            }
        }
    }
    String::from_utf8(table.finish().map_err(bad)?).map_err(|e| Error::output("cells.csv", e))
}

/// Where the cells table of the results table `results` goes: `cells.csv`
/// in the same folder (`<stem>_cells.csv` when the results are themselves
/// called `cells.csv`).
pub(crate) fn cells_path(results: &Path) -> PathBuf {
    let dir = results.parent().unwrap_or(Path::new(""));
    if results.file_name().is_some_and(|n| n == "cells.csv") {
        dir.join("cells_cells.csv")
    } else {
        dir.join("cells.csv")
    }
}

/// Write `cells.csv` beside the results table `results` (atomically).
pub(crate) fn write_cells_beside(results: &Path, reports: &[PageReport]) -> Result<()> {
    crate::io::atomic::write_text_atomic(&cells_path(results), &to_cells_csv(reports)?)
}
