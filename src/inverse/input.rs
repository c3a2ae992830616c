//! Measured amplitudes to invert: `rouleau analyze` output (CSV or JSON) or
//! a plain CSV with an `amplitude_um` column and optional `tau1`, `tau2`,
//! `tau1_err`, `tau2_err` (each cell's measured τ and its 1σ error, as
//! `rouleau analyze` writes them), `kappa_scale`, `group`, `flat`, `amplitude_min_um`, `amplitude_max_um`
//! and design columns (`agent`, `concentration_mg_ml`, `cell_state`), or a
//! separate design CSV joined on `file`. τ in these inputs is taken as the
//! image side's measurement (the posterior removes its calibrated bias);
//! τ from elsewhere is joined with `--tau-table` and taken as given.
//!
//! A malformed file (missing amplitude column, unreadable) is an error; a
//! malformed row (non-numeric or negative amplitude, failed analysis) is an
//! error of that row only, and the others are still processed.

use super::table::AmplitudeMeasure;
use crate::analysis::batch::PageReport;
use crate::error::{Error, Result};
use crate::io::design::{match_row, read_design, Design};
use crate::measure::ContactZone;
use serde::Serialize;
use std::path::Path;

/// What a measurement belongs to, for per-group statistics.
#[derive(Debug, Clone, PartialEq, PartialOrd, Serialize, Default)]
pub struct GroupKey {
    /// Aggregating agent (`dextran`, `fibrinogen`, ...), if known.
    pub agent: Option<String>,
    /// Concentration in mg/ml, if known.
    pub concentration_mg_ml: Option<f64>,
    /// Free-form group label (the `group` column), if any.
    pub label: Option<String>,
}

/// One measured interface.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Measurement {
    /// 1-based data row in the input.
    pub row: usize,
    /// Source image, if the input names it.
    pub file: Option<String>,
    /// The measured amplitude (µm) in the chosen measure.
    pub amplitude_um: Option<f64>,
    /// Lower end of the amplitude's error interval (µm).
    pub amplitude_low_um: Option<f64>,
    /// Upper end of the amplitude's error interval (µm).
    pub amplitude_high_um: Option<f64>,
    /// Flagged flat by the measurement.
    pub flat: bool,
    /// Per-row reduced areas, if given.
    pub tau: Option<(f64, f64)>,
    /// 1σ errors of those reduced areas, if given.
    pub tau_err: Option<(f64, f64)>,
    /// Whether `tau` was measured by the image side (`rouleau analyze`
    /// outlines: its results table, JSON, or a run in memory), so the
    /// image-error calibration's τ bias applies; τ joined from a table
    /// (`--tau-table`) is taken as given.
    pub tau_from_image: bool,
    /// Per-row κ scale, if given.
    pub kappa_scale: Option<f64>,
    /// Group of the row.
    pub group: GroupKey,
    /// Why the row cannot be inverted, if it cannot.
    pub error: Option<String>,
}

impl Measurement {
    /// A row with only an amplitude (µm) and a group: no file, no error
    /// interval, the model's cell parameters (for programmatic inputs).
    pub fn amplitude_only(row: usize, amplitude_um: f64, group: GroupKey) -> Self {
        Measurement {
            row,
            file: None,
            amplitude_um: Some(amplitude_um),
            amplitude_low_um: None,
            amplitude_high_um: None,
            flat: false,
            tau: None,
            tau_err: None,
            tau_from_image: false,
            kappa_scale: None,
            group,
            error: None,
        }
    }
}

/// Read measurements from a CSV or JSON file (by extension), optionally
/// joining a design CSV on `file`.
pub fn read_measurements(
    path: &Path,
    measure: AmplitudeMeasure,
    design: Option<&Path>,
) -> Result<Vec<Measurement>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut rows = if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"))
    {
        parse_analyze_json(&text, measure).map_err(|m| Error::Input {
            path: path.to_path_buf(),
            row: None,
            message: m,
        })?
    } else {
        parse_csv(&text, measure).map_err(|(row, m)| Error::Input {
            path: path.to_path_buf(),
            row,
            message: m,
        })?
    };
    if let Some(d) = design {
        apply_design(&mut rows, &read_design(d)?);
    }
    Ok(rows)
}

/// Rows from an analysis in memory, one per interface of every page (and
/// one per failed page or page without an interface, as an error row), the
/// same rows as [`read_measurements`] gives for the CSV table of the same
/// reports, but with the measurements unrounded.
pub(crate) fn from_reports(
    reports: &[PageReport],
    measure: AmplitudeMeasure,
    design: Option<&Path>,
) -> Result<Vec<Measurement>> {
    let windowed = matches!(
        measure,
        AmplitudeMeasure::Amplitude | AmplitudeMeasure::AmplitudeFixed
    );
    let mut rows: Vec<Measurement> = Vec::new();
    let mut push = |file: &Path, zone: Option<&ContactZone>, cells: CellTaus, status: String| {
        let error = (status != "ok").then(|| format!("analysis status `{status}`"));
        rows.push(Measurement {
            row: rows.len() + 1,
            file: Some(file.display().to_string()),
            amplitude_um: zone.map(|z| z.measure(measure)),
            amplitude_low_um: zone.filter(|_| windowed).map(|z| z.amplitude_min_um),
            amplitude_high_um: zone.filter(|_| windowed).map(|z| z.amplitude_max_um),
            flat: zone.is_some_and(|z| z.flat),
            tau: cells.map(|c| (c[0].0, c[1].0)),
            tau_err: cells.map(|c| (c[0].1, c[1].1)),
            tau_from_image: true,
            kappa_scale: None,
            group: GroupKey::default(),
            error: error.or_else(|| {
                zone.is_none()
                    .then(|| format!("`{}` is empty", measure.column()))
            }),
        });
    };
    for r in reports {
        match &r.outcome {
            Err(e) => push(&r.file, None, None, format!("error: {e}")),
            Ok(aggs) if aggs.iter().all(|a| a.interfaces.is_empty()) => {
                push(&r.file, None, None, "no interface".into())
            }
            Ok(aggs) => {
                for agg in aggs {
                    for i in &agg.interfaces {
                        // Both cells' τ or none, as the CSV table's columns.
                        let [a, b] = i.cells.map(|c| agg.outline(c));
                        let cells = a
                            .zip(b)
                            .map(|(a, b)| [a, b].map(|o| (o.geometry.tau, o.tau_err)));
                        push(&r.file, Some(&i.zone), cells, agg.interface_status(i));
                    }
                }
            }
        }
    }
    if let Some(d) = design {
        apply_design(&mut rows, &read_design(d)?);
    }
    Ok(rows)
}

/// Both cells' (τ, τ error) of an interface, when both outlines were fitted.
type CellTaus = Option<[(f64, f64); 2]>;

/// Each row's group from the design row of its file
/// ([`crate::io::design::match_row`]: the path, its end, or the file name);
/// a `group` column of the design is the group's label.
fn apply_design(rows: &mut [Measurement], design: &Design) {
    let label = design.extra_columns.iter().position(|c| c == "group");
    for r in rows {
        let Some(d) = r
            .file
            .as_deref()
            .and_then(|f| match_row(design, Path::new(f)))
        else {
            continue;
        };
        r.group = GroupKey {
            agent: Some(d.agent.clone()).filter(|a| !a.is_empty()),
            concentration_mg_ml: Some(d.concentration_mg_ml),
            label: label
                .and_then(|i| d.extra.get(i))
                .filter(|s| !s.is_empty())
                .cloned(),
        };
    }
}

fn parse_csv(
    text: &str,
    measure: AmplitudeMeasure,
) -> std::result::Result<Vec<Measurement>, (Option<usize>, String)> {
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(text.as_bytes());
    let headers = rdr.headers().map_err(|e| (None, e.to_string()))?.clone();
    let col = |n: &str| headers.iter().position(|h| h == n);
    let amp = col(measure.column())
        .or_else(|| col("amplitude_um"))
        .ok_or((
            None,
            format!("missing column `{}` (or `amplitude_um`)", measure.column()),
        ))?;
    let amp_name = headers.get(amp).unwrap_or("").to_string();
    let windowed = matches!(
        measure,
        AmplitudeMeasure::Amplitude | AmplitudeMeasure::AmplitudeFixed
    );
    let mut out = Vec::new();
    for (k, rec) in rdr.records().enumerate() {
        let row = k + 1;
        let rec = rec.map_err(|e| (Some(row), e.to_string()))?;
        let get = |n: &str| col(n).and_then(|i| rec.get(i)).filter(|s| !s.is_empty());
        let mut error = None;
        // A value that is present must be a finite number: a typo or `NaN`
        // is an error of the row, never a silent default or another group.
        let mut num = |n: &str| match get(n).map(|s| (s, s.parse::<f64>())) {
            None => None,
            Some((_, Ok(v))) if v.is_finite() => Some(v),
            Some((s, _)) => {
                error.get_or_insert_with(|| format!("`{n}` = `{s}` is not a finite number"));
                None
            }
        };
        let (tau1, tau2) = (num("tau1"), num("tau2"));
        let (tau1_err, tau2_err) = (num("tau1_err"), num("tau2_err"));
        let (amp_lo, amp_hi) = (num("amplitude_min_um"), num("amplitude_max_um"));
        let kappa_scale = num("kappa_scale");
        let concentration = num("concentration_mg_ml");
        if let Some(status) = get("status").filter(|s| *s != "ok") {
            error = Some(format!("analysis status `{status}`"));
        }
        let amplitude = match rec.get(amp).unwrap_or("") {
            "" => {
                error.get_or_insert_with(|| format!("`{amp_name}` is empty"));
                None
            }
            s => match s.parse::<f64>() {
                Ok(v) if v.is_finite() && v >= 0.0 => Some(v),
                Ok(v) => {
                    error.get_or_insert_with(|| {
                        format!("`{amp_name}` = {v} is negative or not finite")
                    });
                    None
                }
                Err(_) => {
                    error.get_or_insert_with(|| format!("`{amp_name}` = `{s}` is not a number"));
                    None
                }
            },
        };
        let tau = match (tau1, tau2) {
            (Some(a), Some(b)) => Some((a, b)),
            (Some(_), None) | (None, Some(_)) => {
                error.get_or_insert_with(|| "give both `tau1` and `tau2`, or neither".into());
                None
            }
            _ => None,
        };
        let tau_err = tau1_err.zip(tau2_err);
        if let (Some(lo), Some(hi)) = (amp_lo, amp_hi) {
            if lo > hi {
                error.get_or_insert_with(|| {
                    format!("`amplitude_min_um` = {lo} exceeds `amplitude_max_um` = {hi}")
                });
            }
        }
        out.push(Measurement {
            row,
            file: get("file").map(str::to_string),
            amplitude_um: amplitude,
            amplitude_low_um: amp_lo.filter(|_| windowed),
            amplitude_high_um: amp_hi.filter(|_| windowed),
            flat: get("flat").is_some_and(|s| matches!(s, "true" | "1" | "yes")),
            tau,
            tau_err,
            tau_from_image: true,
            kappa_scale,
            group: GroupKey {
                agent: get("agent").map(str::to_string),
                concentration_mg_ml: concentration,
                label: get("group").map(str::to_string),
            },
            error,
        });
    }
    Ok(out)
}

/// Rows from `rouleau analyze --json`: one per interface of every file.
fn parse_analyze_json(
    text: &str,
    measure: AmplitudeMeasure,
) -> std::result::Result<Vec<Measurement>, String> {
    let v: serde_json::Value = serde_json::from_str(text).map_err(|e| e.to_string())?;
    let files = v
        .get("files")
        .and_then(|f| f.as_array())
        .ok_or("expected {\"files\": [...]} from rouleau analyze")?;
    let mut out = Vec::new();
    for f in files {
        let file = f.get("file").and_then(|s| s.as_str()).map(str::to_string);
        let failed = f
            .get("status")
            .and_then(|s| s.as_str())
            .filter(|s| *s != "ok")
            .map(|s| s.to_string());
        if let Some(status) = &failed {
            let reason = f.get("error").and_then(|e| e.as_str()).unwrap_or("");
            out.push(Measurement {
                row: out.len() + 1,
                file: file.clone(),
                amplitude_um: None,
                amplitude_low_um: None,
                amplitude_high_um: None,
                flat: false,
                tau: None,
                tau_err: None,
                tau_from_image: false,
                kappa_scale: None,
                group: GroupKey::default(),
                error: Some(format!("analysis status `{status}`: {reason}")),
            });
            continue;
        }
        let aggregates = f
            .get("aggregates")
            .and_then(|a| a.as_array())
            .cloned()
            .unwrap_or_default();
        let before = out.len();
        for agg in &aggregates {
            let border = agg.get("touches_border").and_then(|b| b.as_bool()) == Some(true);
            let interfaces = agg.get("interfaces").and_then(|i| i.as_array());
            for iface in interfaces.into_iter().flatten() {
                let num = |n: &str| iface.get(n).and_then(|x| x.as_f64());
                // Each joined cell's τ and error from the aggregate's `cells` list.
                let cell = |k: usize| -> Option<(f64, f64)> {
                    let want = iface.get("cells")?.as_array()?.get(k)?.as_u64()?;
                    let c = agg
                        .get("cells")?
                        .as_array()?
                        .iter()
                        .find(|c| c.get("index").and_then(|i| i.as_u64()) == Some(want))?;
                    Some((c.get("tau")?.as_f64()?, c.get("tau_err")?.as_f64()?))
                };
                let cells = cell(0).zip(cell(1));
                let amplitude = num(measure.column()).or_else(|| num("amplitude_um"));
                // The CSV table's `status` column, rebuilt from the fields
                // it is made of, so both inputs give the same rows.
                let mut status = String::from("ok");
                match iface.get("quality").and_then(|q| q.as_str()) {
                    Some("poor") => status.push_str("; poor fit"),
                    Some("short") => status.push_str("; short fit"),
                    _ => {}
                }
                if border {
                    status.push_str("; touches border");
                }
                let error = if status != "ok" {
                    Some(format!("analysis status `{status}`"))
                } else {
                    match amplitude {
                        Some(a) if a >= 0.0 => None,
                        _ => Some("missing or negative amplitude".to_string()),
                    }
                };
                out.push(Measurement {
                    row: out.len() + 1,
                    file: file.clone(),
                    amplitude_um: amplitude.filter(|a| *a >= 0.0),
                    amplitude_low_um: num("amplitude_min_um"),
                    amplitude_high_um: num("amplitude_max_um"),
                    flat: iface.get("flat").and_then(|x| x.as_bool()).unwrap_or(false),
                    tau: cells.map(|(a, b)| (a.0, b.0)),
                    tau_err: cells.map(|(a, b)| (a.1, b.1)),
                    tau_from_image: true,
                    kappa_scale: None,
                    group: GroupKey::default(),
                    error,
                });
            }
        }
        if out.len() == before {
            out.push(Measurement {
                row: out.len() + 1,
                file: file.clone(),
                amplitude_um: None,
                amplitude_low_um: None,
                amplitude_high_um: None,
                flat: false,
                tau: None,
                tau_err: None,
                tau_from_image: false,
                kappa_scale: None,
                group: GroupKey::default(),
                error: Some("analysis status `no interface`".into()),
            });
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plain_csv_with_bad_rows() {
        let text = "amplitude_um,tau1,tau2,group\n0.8,0.6,0.65,a\nx,,,a\n-1,,,b\n,,,b\n0.0,,,b\n";
        let rows = parse_csv(text, AmplitudeMeasure::AmplitudeFixed).unwrap();
        assert_eq!(rows.len(), 5);
        assert_eq!(rows[0].amplitude_um, Some(0.8));
        assert_eq!(rows[0].tau, Some((0.6, 0.65)));
        assert!(rows[1]
            .error
            .as_deref()
            .unwrap()
            .contains("`x` is not a number"));
        assert!(rows[2].error.as_deref().unwrap().contains("negative"));
        assert!(rows[3].error.as_deref().unwrap().contains("empty"));
        assert_eq!(rows[4].amplitude_um, Some(0.0));
        assert_eq!(rows[4].group.label.as_deref(), Some("b"));
        assert!(parse_csv("value\n1\n", AmplitudeMeasure::Amplitude)
            .unwrap_err()
            .1
            .contains("amplitude_um"));
    }

    #[test]
    fn present_values_must_be_numbers_and_intervals_ordered() {
        let text = "amplitude_um,tau1,tau2,concentration_mg_ml,amplitude_min_um,amplitude_max_um\n\
                    0.5,NaN,0.6,,,\n0.5,0.6,,,,\n0.5,,,forty,,\n0.5,,,,0.9,0.2\n0.5,0.6,0.62,40,0.4,0.6\n";
        let rows = parse_csv(text, AmplitudeMeasure::AmplitudeFixed).unwrap();
        let errors: Vec<&str> = rows
            .iter()
            .map(|r| r.error.as_deref().unwrap_or(""))
            .collect();
        assert!(
            errors[0].contains("tau1") && errors[0].contains("NaN"),
            "{errors:?}"
        );
        assert!(errors[1].contains("tau2"), "{errors:?}");
        assert!(errors[2].contains("forty"), "{errors:?}");
        assert!(errors[3].contains("exceeds"), "{errors:?}");
        assert_eq!(rows[4].error, None);
        assert_eq!(rows[4].tau, Some((0.6, 0.62)));
        assert_eq!(rows[4].group.concentration_mg_ml, Some(40.0));
    }

    #[test]
    fn analyze_json_rows() {
        let text = r#"{"files":[{"file":"a.tif","status":"ok","aggregates":[{"cells":2,"interfaces":[
            {"index":0,"amplitude_um":1.0,"amplitude_fixed_um":0.9,"amplitude_min_um":0.7,"amplitude_max_um":1.2,"flat":false}]}]},
            {"file":"b.tif","status":"error","error":"corrupt","aggregates":[]}]}"#;
        let rows = parse_analyze_json(text, AmplitudeMeasure::AmplitudeFixed).unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[0].amplitude_um, Some(0.9));
        assert!(rows[1].error.as_deref().unwrap().contains("corrupt"));
        assert_eq!(rows[0].amplitude_low_um, Some(0.7));
    }
}
