//! The results of `rouleau analyze` as a CSV table (one row per interface)
//! and as JSON (files → aggregates → interfaces). Both carry the same two
//! records under their own field names: the page's origin ([`PageOrigin`]:
//! series, channel, page, calibration, warnings) and each interface's
//! [`ContactZone`]. Pixel coordinates: x = column, y = row, pixel centres
//! at integers, origin top-left. Pages are 0-based.
//!
//! Per interface the CSV also carries `amplitude_err_um` and the two joined
//! cells' `tau1`, `tau2`, `tau1_err`, `tau2_err` (what `rouleau invert`
//! reads); JSON lists each aggregate's `cells` (outline geometry, τ) and
//! `n_cells`, and each interface's `cells: [i, j]`. Next to a CSV table,
//! `cells.csv` lists every cell ([`super::cells_table`]).
//!
//! CSV `status`: `ok` for a measured interface, with `; poor fit` or
//! `; short fit` from the fit-quality flag and `; touches border` when its
//! aggregate reaches the image edge; `no interface` for a page without any
//! (lone cells are counted in `cells`); `error: <reason>` for a file or page
//! that failed. The origin's `warnings` are joined by `; `.

use crate::analysis::batch::PageReport;
use crate::analysis::cell_outline::CellOutline;
use crate::analysis::pipeline::AggregateResult;
use crate::error::{Error, Result};
use crate::io::page_origin::PageOrigin;
use crate::io::record_csv::{columns_of, Floats, RecordCsv};
use crate::measure::contact_zone::ContactZone;
use serde::Serialize;
use std::path::Path;

/// One row of the CSV table: an interface with its measurement, or a page
/// with none (`no interface`), or a file or page that failed (`error: …`).
#[derive(Serialize)]
struct CsvRow<'a> {
    file: String,
    #[serde(flatten)]
    origin: &'a PageOrigin,
    aggregate: Option<usize>,
    cells: Option<usize>,
    interface: Option<usize>,
    #[serde(flatten)]
    zone: Option<&'a ContactZone>,
    amplitude_err_um: Option<f64>,
    tau1: Option<f64>,
    tau2: Option<f64>,
    tau1_err: Option<f64>,
    tau2_err: Option<f64>,
    x0_px: Option<f64>,
    y0_px: Option<f64>,
    x1_px: Option<f64>,
    y1_px: Option<f64>,
    status: String,
}

/// The CSV header, in order.
pub(crate) fn csv_columns() -> Vec<String> {
    let zone = ContactZone::from_amplitude(0.0);
    let origin = PageOrigin::unread(0.0, crate::io::pixel_size::PixelSizeSource::Default);
    columns_of(&CsvRow {
        file: String::new(),
        origin: &origin,
        aggregate: Some(0),
        cells: Some(0),
        interface: Some(0),
        zone: Some(&zone),
        amplitude_err_um: Some(0.0),
        tau1: Some(0.0),
        tau2: Some(0.0),
        tau1_err: Some(0.0),
        tau2_err: Some(0.0),
        x0_px: Some(0.0),
        y0_px: Some(0.0),
        x1_px: Some(0.0),
        y1_px: Some(0.0),
        status: String::new(),
    })
}

/// The CSV table of `reports` (floats with 6 decimals).
pub(crate) fn to_csv(reports: &[PageReport]) -> Result<String> {
    let bad = |e: String| Error::output("results.csv", e);
    let mut table = RecordCsv::new(csv_columns(), Floats::Fixed(6)).map_err(bad)?;
    for r in reports {
        let blank = |status: String, cells: Option<usize>| CsvRow {
            file: r.file.display().to_string(),
            origin: &r.origin,
            aggregate: None,
            cells,
            interface: None,
            zone: None,
            amplitude_err_um: None,
            tau1: None,
            tau2: None,
            tau1_err: None,
            tau2_err: None,
            x0_px: None,
            y0_px: None,
            x1_px: None,
            y1_px: None,
            status,
        };
        match &r.outcome {
            Err(e) => table.push(&blank(format!("error: {e}"), None)),
            Ok(aggs) if aggs.iter().all(|a| a.interfaces.is_empty()) => {
                let cells = aggs.iter().map(|a| a.cells).sum();
                table.push(&blank("no interface".into(), Some(cells)))
            }
            Ok(aggs) => aggs
                .iter()
                .enumerate()
                .flat_map(|(a, agg)| agg.interfaces.iter().map(move |i| (a, agg, i)))
                .try_for_each(|(a, agg, i)| {
                    let [[x0, y0], [x1, y1]] = i.junctions_px;
                    let [c1, c2] = i.cells.map(|c| agg.outline(c));
                    table.push(&CsvRow {
                        aggregate: Some(a),
                        cells: Some(agg.cells),
                        interface: Some(i.index),
                        zone: Some(&i.zone),
                        amplitude_err_um: Some(i.amplitude_err_um),
                        tau1: c1.map(|o| o.geometry.tau),
                        tau2: c2.map(|o| o.geometry.tau),
                        tau1_err: c1.map(|o| o.tau_err),
                        tau2_err: c2.map(|o| o.tau_err),
                        x0_px: Some(x0),
                        y0_px: Some(y0),
                        x1_px: Some(x1),
                        y1_px: Some(y1),
                        ..blank(agg.interface_status(i), None)
                    })
                }),
        }
        .map_err(bad)?;
    }
    String::from_utf8(table.finish().map_err(bad)?).map_err(|e| Error::output("results.csv", e))
}

/// Whether a page was analysed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub(crate) enum PageStatus {
    /// Analysed (whether or not it held interfaces).
    Ok,
    /// The file or page could not be read or analysed.
    Error,
}

/// JSON document: `{"files": [...]}`.
#[derive(Debug, Serialize)]
pub(crate) struct JsonResults<'a> {
    /// One entry per page report.
    pub(crate) files: Vec<JsonFile<'a>>,
}

/// One analysed page (or unreadable file).
#[derive(Debug, Serialize)]
pub(crate) struct JsonFile<'a> {
    /// The file.
    pub(crate) file: String,
    /// Series, channel, page (null for an unreadable file), calibration, warnings.
    #[serde(flatten)]
    pub(crate) origin: &'a PageOrigin,
    /// Whether the page was analysed.
    pub(crate) status: PageStatus,
    /// The reason of an error.
    pub(crate) error: Option<&'a str>,
    /// Aggregates found.
    pub(crate) aggregates: Vec<JsonAggregate<'a>>,
}

/// One aggregate.
#[derive(Debug, Serialize)]
pub(crate) struct JsonAggregate<'a> {
    /// Number of cells.
    pub(crate) n_cells: usize,
    /// Each cell's outline geometry and τ.
    pub(crate) cells: &'a [CellOutline],
    /// Whether it reaches the image edge.
    pub(crate) touches_border: bool,
    /// Interfaces, ordered from one tip.
    pub(crate) interfaces: Vec<JsonInterface<'a>>,
}

/// One interface.
#[derive(Debug, Serialize)]
pub(crate) struct JsonInterface<'a> {
    /// Position in the aggregate, 0 at a tip.
    pub(crate) index: usize,
    /// The two junctions, [x, y] pixels.
    pub(crate) junctions_px: [[f64; 2]; 2],
    /// The two cells it joins (their `index` in `cells`).
    pub(crate) cells: [usize; 2],
    /// The measurement.
    #[serde(flatten)]
    pub(crate) zone: &'a ContactZone,
    /// 1σ error of the amplitude (µm).
    pub(crate) amplitude_err_um: f64,
}

/// The JSON form of `reports`.
pub(crate) fn to_json_value(reports: &[PageReport]) -> JsonResults<'_> {
    JsonResults {
        files: reports
            .iter()
            .map(|r| JsonFile {
                file: r.file.display().to_string(),
                origin: &r.origin,
                status: if r.failed() {
                    PageStatus::Error
                } else {
                    PageStatus::Ok
                },
                error: r.outcome.as_ref().err().map(String::as_str),
                aggregates: r
                    .outcome
                    .as_ref()
                    .map(|aggs| aggs.iter().map(json_aggregate).collect())
                    .unwrap_or_default(),
            })
            .collect(),
    }
}

fn json_aggregate(a: &AggregateResult) -> JsonAggregate<'_> {
    JsonAggregate {
        n_cells: a.cells,
        cells: &a.outlines,
        touches_border: a.touches_border,
        interfaces: a
            .interfaces
            .iter()
            .map(|i| JsonInterface {
                index: i.index,
                junctions_px: i.junctions_px,
                cells: i.cells,
                zone: &i.zone,
                amplitude_err_um: i.amplitude_err_um,
            })
            .collect(),
    }
}

/// Pretty JSON text of `reports`.
pub fn to_json(reports: &[PageReport]) -> Result<String> {
    serde_json::to_string_pretty(&to_json_value(reports))
        .map_err(|e| Error::output("results.json", e))
}

/// Write `reports` to `path`: JSON when it ends in `.json`, CSV otherwise (atomically).
pub(crate) fn write_results(path: &Path, reports: &[PageReport]) -> Result<()> {
    let json = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"));
    if json {
        return crate::io::atomic::write_text_atomic(path, &to_json(reports)?);
    }
    crate::io::atomic::write_text_atomic(path, &to_csv(reports)?)?;
    super::cells_table::write_cells_beside(path, reports)
}
