//! The results of `rouleau analyze` as a CSV table (one row per interface)
//! and as JSON (files → aggregates → interfaces), with the column and key
//! names of the analysis; every row starts with the page's origin
//! ([`PageOrigin`]: series, channel, page, calibration, warnings). Pixel coordinates: x = column, y = row, pixel centres
//! at integers, origin top-left. Pages are 0-based.
//!
//! CSV `status`: `ok` for a measured interface, with `; poor fit` or
//! `; short fit` from the fit-quality flag and `; touches border` when its
//! aggregate reaches the image edge; `no interface` for a page without any
//! (lone cells are counted in `cells`); `error: <reason>` for a file or page
//! that failed.

use crate::analysis::batch::PageReport;
use crate::analysis::contact_zone::FitQuality;
use crate::analysis::pipeline::{AggregateResult, InterfaceResult};
use crate::error::{Error, Result};
use crate::io::page_origin::{PageOrigin, ORIGIN_COLUMNS};
use serde::Serialize;
use std::path::Path;

/// The measured columns of a CSV row, between the origin and the junctions.
const MEASURE_COLUMNS: [&str; 17] = [
    "aggregate",
    "cells",
    "interface",
    "shape",
    "flat",
    "amplitude_um",
    "amplitude_fixed_um",
    "amplitude_min_um",
    "amplitude_max_um",
    "sagitta_um",
    "wavelength_um",
    "phase_rad",
    "offset_um",
    "rms_um",
    "r2",
    "contact_length_um",
    "cell_diameter_um",
];

/// The junction and status columns that end a CSV row.
const END_COLUMNS: [&str; 5] = ["x0_px", "y0_px", "x1_px", "y1_px", "status"];

/// CSV header, in order: `file`, the page's origin
/// ([`crate::io::page_origin::ORIGIN_COLUMNS`]), the measurement, junctions, status.
pub fn csv_columns() -> Vec<&'static str> {
    let mut c = vec!["file"];
    c.extend(ORIGIN_COLUMNS);
    c.extend(MEASURE_COLUMNS);
    c.extend(END_COLUMNS);
    c
}

fn num(v: f64) -> String {
    format!("{v:.6}")
}

/// The status text of one interface row.
pub fn interface_status(agg: &AggregateResult, i: &InterfaceResult) -> String {
    let mut s = String::from("ok");
    match i.zone.quality {
        FitQuality::Good => {}
        FitQuality::Poor => s.push_str("; poor fit"),
        FitQuality::Short => s.push_str("; short fit"),
    }
    if agg.touches_border {
        s.push_str("; touches border");
    }
    s
}

/// The CSV table of `reports`.
pub fn to_csv(reports: &[PageReport]) -> Result<String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let bad = |e: csv::Error| Error::output("results.csv", e);
    w.write_record(csv_columns()).map_err(bad)?;
    for r in reports {
        let mut head = vec![r.file.display().to_string()];
        head.extend(r.origin.csv_fields());
        let blank_row = |status: String, cells: String| {
            let mut row = head.clone();
            row.extend([String::new(), cells]);
            row.resize(head.len() + MEASURE_COLUMNS.len() + 4, String::new());
            row.push(status);
            row
        };
        match &r.outcome {
            Err(e) => w
                .write_record(blank_row(format!("error: {e}"), String::new()))
                .map_err(bad)?,
            Ok(aggs) => {
                let mut any = false;
                for (a, agg) in aggs.iter().enumerate() {
                    for i in &agg.interfaces {
                        any = true;
                        let z = &i.zone;
                        let mut row = head.clone();
                        row.extend([
                            a.to_string(),
                            agg.cells.to_string(),
                            i.index.to_string(),
                            z.shape.as_str().to_string(),
                            z.flat.to_string(),
                            num(z.amplitude_um),
                            num(z.amplitude_fixed_um),
                            num(z.amplitude_min_um),
                            num(z.amplitude_max_um),
                            num(z.sagitta_um),
                            num(z.wavelength_um),
                            num(z.phase_rad),
                            num(z.offset_um),
                            num(z.rms_um),
                            num(z.r2),
                            num(z.contact_length_um),
                            num(z.cell_diameter_um),
                            num(i.junctions_px[0][0]),
                            num(i.junctions_px[0][1]),
                            num(i.junctions_px[1][0]),
                            num(i.junctions_px[1][1]),
                            interface_status(agg, i),
                        ]);
                        w.write_record(row).map_err(bad)?;
                    }
                }
                if !any {
                    let cells: usize = aggs.iter().map(|a| a.cells).sum();
                    w.write_record(blank_row("no interface".into(), cells.to_string()))
                        .map_err(bad)?;
                }
            }
        }
    }
    let bytes = w
        .into_inner()
        .map_err(|e| Error::output("results.csv", e))?;
    String::from_utf8(bytes).map_err(|e| Error::output("results.csv", e))
}

/// JSON document: `{"files": [...]}`.
#[derive(Debug, Serialize)]
pub struct JsonResults<'a> {
    /// One entry per page report.
    pub files: Vec<JsonFile<'a>>,
}

/// One analysed page (or unreadable file).
#[derive(Debug, Serialize)]
pub struct JsonFile<'a> {
    /// The file.
    pub file: String,
    /// Series, channel, page (null for an unreadable file), calibration, warnings.
    #[serde(flatten)]
    pub origin: &'a PageOrigin,
    /// `ok` or `error`.
    pub status: &'static str,
    /// The reason of an error.
    pub error: Option<String>,
    /// Aggregates found.
    pub aggregates: Vec<JsonAggregate>,
}

/// One aggregate.
#[derive(Debug, Serialize)]
pub struct JsonAggregate {
    /// Number of cells.
    pub cells: usize,
    /// Whether it reaches the image edge.
    pub touches_border: bool,
    /// Interfaces, ordered from one tip.
    pub interfaces: Vec<JsonInterface>,
}

/// One interface.
#[derive(Debug, Serialize)]
pub struct JsonInterface {
    /// Position in the aggregate, 0 at a tip.
    pub index: usize,
    /// The two junctions, [x, y] pixels.
    pub junctions_px: [[f64; 2]; 2],
    /// Amplitude (µm).
    pub amplitude_um: f64,
    /// Amplitude with λ pinned (µm).
    pub amplitude_fixed_um: f64,
    /// Smallest amplitude over the λ window (µm).
    pub amplitude_min_um: f64,
    /// Largest amplitude over the λ window (µm).
    pub amplitude_max_um: f64,
    /// Largest distance from the chord (µm).
    pub sagitta_um: f64,
    /// Wavelength (µm).
    pub wavelength_um: f64,
    /// Phase (rad).
    pub phase_rad: f64,
    /// Offset (µm).
    pub offset_um: f64,
    /// RMS residual (µm).
    pub rms_um: f64,
    /// R².
    pub r2: f64,
    /// Arclength (µm).
    pub contact_length_um: f64,
    /// Cell diameter (µm).
    pub cell_diameter_um: f64,
    /// Shape class.
    pub shape: &'static str,
    /// Flat flag.
    pub flat: bool,
}

/// The JSON form of `reports`.
pub fn to_json_value(reports: &[PageReport]) -> JsonResults<'_> {
    JsonResults {
        files: reports
            .iter()
            .map(|r| JsonFile {
                file: r.file.display().to_string(),
                origin: &r.origin,
                status: if r.failed() { "error" } else { "ok" },
                error: r.outcome.as_ref().err().cloned(),
                aggregates: r
                    .outcome
                    .as_ref()
                    .map(|aggs| aggs.iter().map(json_aggregate).collect())
                    .unwrap_or_default(),
            })
            .collect(),
    }
}

fn json_aggregate(a: &AggregateResult) -> JsonAggregate {
    JsonAggregate {
        cells: a.cells,
        touches_border: a.touches_border,
        interfaces: a
            .interfaces
            .iter()
            .map(|i| {
                let z = &i.zone;
                JsonInterface {
                    index: i.index,
                    junctions_px: i.junctions_px,
                    amplitude_um: z.amplitude_um,
                    amplitude_fixed_um: z.amplitude_fixed_um,
                    amplitude_min_um: z.amplitude_min_um,
                    amplitude_max_um: z.amplitude_max_um,
                    sagitta_um: z.sagitta_um,
                    wavelength_um: z.wavelength_um,
                    phase_rad: z.phase_rad,
                    offset_um: z.offset_um,
                    rms_um: z.rms_um,
                    r2: z.r2,
                    contact_length_um: z.contact_length_um,
                    cell_diameter_um: z.cell_diameter_um,
                    shape: z.shape.as_str(),
                    flat: z.flat,
                }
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
pub fn write_results(path: &Path, reports: &[PageReport]) -> Result<()> {
    let json = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"));
    let text = if json {
        to_json(reports)?
    } else {
        to_csv(reports)?
    };
    crate::io::atomic::write_text_atomic(path, &text)
}
