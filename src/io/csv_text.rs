//! A table as CSV text in memory (written whole afterwards, `atomic`).

use crate::error::{Error, Result};

/// `rows` (the header first) as CSV text; `name` names the table in errors.
pub(crate) fn csv_text(name: &str, rows: &[Vec<String>]) -> Result<String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.write_record(r).map_err(|e| Error::output(name, e))?;
    }
    let bytes = w.into_inner().map_err(|e| Error::output(name, e))?;
    String::from_utf8(bytes).map_err(|e| Error::output(name, e))
}
