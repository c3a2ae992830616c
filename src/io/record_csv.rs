//! CSV tables of serde records. The `csv` crate writes no maps, and so no
//! record with a `#[serde(flatten)]` part — the shared
//! [`ContactZone`](crate::measure::ContactZone) every table with a
//! measurement carries. Here a record is first turned into an ordered JSON
//! object (serde_json with `preserve_order`), and its scalar fields are
//! written in that order under a fixed header. Reading needs no help: the
//! `csv` crate reads flattened records ([`read_records`] adds the file and
//! row to its errors).
//!
//! Values: integers as they are, floats by [`Floats`] (the shortest text
//! that reads back to the same float, as the `csv` crate writes them, or a
//! fixed number of decimals; `ryu`, as the `csv` crate uses), booleans `true`/`false`, strings as they are;
//! `None` (and a NaN, which JSON cannot hold) is an empty field; a list of
//! strings (warnings) is one field, its items joined by `; `.

use crate::error::Error;
use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::Value;
use std::path::Path;

/// Every row of the CSV table at `path` as a `T`; an error names the file
/// and, for a bad row, its number (1 = the first after the header).
pub(crate) fn read_records<T: DeserializeOwned>(path: &Path) -> crate::error::Result<Vec<T>> {
    let bad = |row: usize, e: csv::Error| Error::Input {
        path: path.to_path_buf(),
        row: Some(row),
        message: e.to_string(),
    };
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    csv::Reader::from_reader(file)
        .deserialize()
        .enumerate()
        .map(|(k, r)| r.map_err(|e| bad(k + 1, e)))
        .collect()
}

/// How floats are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Floats {
    /// The shortest text that reads back to the same float.
    Shortest,
    /// This many decimals.
    Fixed(usize),
}

/// The field names of `record`, in order (the columns it fills).
pub(crate) fn columns_of<T: Serialize>(record: &T) -> Vec<String> {
    match serde_json::to_value(record) {
        Ok(Value::Object(map)) => map.keys().cloned().collect(),
        _ => Vec::new(),
    }
}

/// A CSV table being written: a header, then one line per record.
pub(crate) struct RecordCsv {
    columns: Vec<String>,
    floats: Floats,
    out: csv::Writer<Vec<u8>>,
}

impl RecordCsv {
    /// A table with these columns (the header is written at once).
    pub(crate) fn new(columns: Vec<String>, floats: Floats) -> Result<Self, String> {
        let mut out = csv::Writer::from_writer(Vec::new());
        out.write_record(&columns).map_err(|e| e.to_string())?;
        Ok(RecordCsv {
            columns,
            floats,
            out,
        })
    }

    /// Append one record. Columns the record lacks are left empty; a field
    /// of the record that is not a column, or is not a scalar, is an error
    /// (a table never drops data silently).
    pub(crate) fn push<T: Serialize>(&mut self, record: &T) -> Result<(), String> {
        let Value::Object(mut map) = serde_json::to_value(record).map_err(|e| e.to_string())?
        else {
            return Err("a table row must be a record".into());
        };
        let mut line = Vec::with_capacity(self.columns.len());
        for c in &self.columns {
            line.push(match map.shift_remove(c) {
                None | Some(Value::Null) => String::new(),
                Some(v) => self.text(c, v)?,
            });
        }
        if let Some(extra) = map.keys().next() {
            return Err(format!("field `{extra}` has no column"));
        }
        self.out.write_record(&line).map_err(|e| e.to_string())
    }

    /// The table's bytes.
    pub(crate) fn finish(self) -> Result<Vec<u8>, String> {
        self.out.into_inner().map_err(|e| e.to_string())
    }

    fn text(&self, column: &str, v: Value) -> Result<String, String> {
        Ok(match v {
            Value::Bool(b) => b.to_string(),
            Value::String(s) => s,
            Value::Number(n) => match (n.as_f64(), self.floats) {
                (Some(f), Floats::Fixed(d)) if n.is_f64() => format!("{f:.d$}"),
                // As the csv crate writes floats (serde_json adds a `+` to exponents).
                (Some(f), Floats::Shortest) if n.is_f64() => {
                    ryu::Buffer::new().format(f).to_string()
                }
                _ => n.to_string(),
            },
            Value::Null => String::new(),
            Value::Array(items) if items.iter().all(Value::is_string) => items
                .iter()
                .filter_map(Value::as_str)
                .collect::<Vec<_>>()
                .join("; "),
            Value::Array(_) | Value::Object(_) => {
                return Err(format!("field `{column}` is not a single value"))
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    struct Inner {
        a: f64,
        flag: bool,
    }

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    struct Row {
        name: String,
        n: usize,
        #[serde(flatten)]
        inner: Inner,
        tail: f64,
    }

    fn rows() -> Vec<Row> {
        vec![
            Row {
                name: "x".into(),
                n: 3,
                inner: Inner { a: 0.1, flag: true },
                tail: -1.694455615690437e-11,
            },
            Row {
                name: "y, z".into(),
                n: 0,
                inner: Inner {
                    a: 2.0,
                    flag: false,
                },
                tail: 1e300,
            },
        ]
    }

    #[test]
    fn flattened_records_round_trip_through_the_csv_crate() {
        let rows = rows();
        let mut t = RecordCsv::new(columns_of(&rows[0]), Floats::Shortest).unwrap();
        for r in &rows {
            t.push(r).unwrap();
        }
        let bytes = t.finish().unwrap();
        let text = String::from_utf8(bytes.clone()).unwrap();
        assert!(text.starts_with("name,n,a,flag,tail\n"), "{text}");
        // The same text as the csv crate writes for the same values unflattened.
        let mut plain = csv::Writer::from_writer(Vec::new());
        plain
            .serialize(("x", 3, 0.1, true, -1.694455615690437e-11))
            .unwrap();
        plain.serialize(("y, z", 0, 2.0, false, 1e300)).unwrap();
        let plain = String::from_utf8(plain.into_inner().unwrap()).unwrap();
        assert_eq!(text.split_once('\n').unwrap().1, plain);
        let back: Vec<Row> = csv::Reader::from_reader(bytes.as_slice())
            .deserialize()
            .collect::<Result<_, _>>()
            .unwrap();
        assert_eq!(back, rows);
    }

    #[test]
    fn fixed_decimals_missing_columns_and_strays() {
        let mut t = RecordCsv::new(
            vec!["name".into(), "n".into(), "a".into(), "gone".into()],
            Floats::Fixed(3),
        )
        .unwrap();
        #[derive(Serialize)]
        struct Short {
            name: &'static str,
            n: usize,
            a: Option<f64>,
        }
        t.push(&Short {
            name: "p",
            n: 7,
            a: Some(1.0 / 3.0),
        })
        .unwrap();
        t.push(&Short {
            name: "q",
            n: 8,
            a: None,
        })
        .unwrap();
        assert_eq!(
            String::from_utf8(t.finish().unwrap()).unwrap(),
            "name,n,a,gone\np,7,0.333,\nq,8,,\n"
        );
        let mut t = RecordCsv::new(vec!["name".into()], Floats::Shortest).unwrap();
        assert!(t.push(&rows()[0]).unwrap_err().contains("has no column"));
    }
}
