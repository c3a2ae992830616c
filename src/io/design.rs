//! The sample design of a batch: a CSV with columns file, agent,
//! concentration_mg_ml and optionally cell_state (extra columns kept, e.g.
//! `group`, the label `invert` groups by), read by `analyze --design`,
//! `run`, `invert --design` and `mai --design`.
//!
//! A design row matches a result's file when the paths are equal, when the
//! result's path ends with the design's (relative) path, or, failing both,
//! when the file names are equal.

use crate::error::{Error, Result};
use std::path::Path;
/// One row of the design table.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct DesignRow {
    /// The image file (path or name).
    pub(crate) file: String,
    /// Aggregating agent (e.g. dextran 70 kDa, fibrinogen).
    pub(crate) agent: String,
    /// Concentration (mg/ml).
    pub(crate) concentration_mg_ml: f64,
    /// Cell state (e.g. discocyte, echinocyte).
    pub(crate) cell_state: String,
    /// Extra columns, in header order.
    pub(crate) extra: Vec<String>,
}

/// A design table.
#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    /// Names of the extra columns.
    pub(crate) extra_columns: Vec<String>,
    /// Rows.
    pub(crate) rows: Vec<DesignRow>,
}

/// Read a design CSV.
pub fn read_design(path: &Path) -> Result<Design> {
    let err = |row: Option<usize>, m: String| Error::Input {
        path: path.to_path_buf(),
        row,
        message: m,
    };
    let mut rd = csv::Reader::from_path(path).map_err(|e| err(None, e.to_string()))?;
    let header: Vec<String> = rd
        .headers()
        .map_err(|e| err(None, e.to_string()))?
        .iter()
        .map(|h| h.trim().to_string())
        .collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| err(None, format!("missing column {name}")))
    };
    let (cf, ca, cc) = (col("file")?, col("agent")?, col("concentration_mg_ml")?);
    // The cell state may be left out (empty for every row).
    let cs = col("cell_state").ok();
    let extra_idx: Vec<usize> = (0..header.len())
        .filter(|i| ![Some(cf), Some(ca), Some(cc), cs].contains(&Some(*i)))
        .collect();
    let mut rows = Vec::new();
    for (k, rec) in rd.records().enumerate() {
        let rec = rec.map_err(|e| err(Some(k + 1), e.to_string()))?;
        let get = |i: usize| rec.get(i).unwrap_or("").trim().to_string();
        let conc: f64 = get(cc).parse().map_err(|_| {
            err(
                Some(k + 1),
                format!("concentration_mg_ml {:?} is not a number", get(cc)),
            )
        })?;
        rows.push(DesignRow {
            file: get(cf),
            agent: get(ca),
            concentration_mg_ml: conc,
            cell_state: cs.map(get).unwrap_or_default(),
            extra: extra_idx.iter().map(|&i| get(i)).collect(),
        });
    }
    Ok(Design {
        extra_columns: extra_idx.iter().map(|&i| header[i].clone()).collect(),
        rows,
    })
}

/// The design row of a result file, if any.
pub(crate) fn match_row<'a>(design: &'a Design, file: &Path) -> Option<&'a DesignRow> {
    let name = file.file_name();
    design
        .rows
        .iter()
        .find(|r| Path::new(&r.file) == file)
        .or_else(|| design.rows.iter().find(|r| file.ends_with(&r.file)))
        .or_else(|| {
            design
                .rows
                .iter()
                .find(|r| Path::new(&r.file).file_name() == name && name.is_some())
        })
}
