//! The image side against rendered truth: analyse every image of a rendered
//! folder (`rouleau render --set` or `--design-set`, each image with its
//! JSON sidecar) and score the interfaces and cells against the sidecars.
//!
//! - An interface is **found** when a detected one has both junctions near
//!   the true ones (sum of the two distances, either order, below
//!   [`MATCH_PX`] pixels); every detected interface matching no true one is
//!   **false** (border-touching aggregates included on both sides).
//! - **Amplitude error**: measured `amplitude_um` against the generated
//!   amplitude (parametric renders; `amplitude_fixed_um` for bulges, which
//!   are drawn with λ = 2D) or the exact contour's fitted amplitude
//!   (simulated contours), relative, for true amplitudes ≥ 0.15 µm.
//! - **Flat calls**: found contacts with true amplitude ≥ 0.15 µm called flat.
//! - **Cells**: each detected cell outline is matched to the nearest true
//!   cell centre (within [`CELL_MATCH_UM`]); τ error = measured − true and
//!   the share with |error| ≤ `tau_err` (the 1σ coverage, ~68% when honest).
//!   Cells touching the border are left out of the τ scores.
//! - **Adhering only**: a design set's `truth.csv` gives each image's ε_ad;
//!   the images with ε_ad > 0 are scored a second time on their own. At
//!   ε_ad = 0 the cells do not adhere and stay where the simulator placed
//!   them, their facing membranes ~0.5–1.1 µm apart, so the truth's contact
//!   (the part within the 1 µm cut-off) hangs on gaps an image cannot tell
//!   apart (docs/analysis.md); the split shows what the other doublets score.

use crate::analysis::batch::{analyze_file, BatchSettings, PageSelect};
use crate::analysis::pipeline::{AggregateResult, PageAnalysis};
use crate::error::{Error, Result};
use crate::raster::Gray;
use crate::render::shapes::InterfaceClass;
use crate::render::truth::ImageTruth;
use std::path::{Path, PathBuf};

/// Junction match tolerance (sum of both junction distances, pixels).
pub const MATCH_PX: f64 = 8.0;
/// Largest distance between a detected and a true cell centre (µm).
pub const CELL_MATCH_UM: f64 = 2.0;
/// True amplitudes from which relative errors and flat calls are scored (µm).
pub const CURVED_UM: f64 = 0.15;

/// The scores of one folder.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Scores {
    /// True interfaces.
    pub truth: usize,
    /// True interfaces found.
    pub found: usize,
    /// Detected interfaces matching none.
    pub false_found: usize,
    /// |relative amplitude error| of found interfaces with true A ≥ 0.15 µm.
    pub amplitude_rel_err: Vec<f64>,
    /// Of those, how many were called flat.
    pub curved_called_flat: usize,
    /// τ error (measured − true) of matched, inner cells.
    pub tau_err: Vec<f64>,
    /// Of those, how many lie within the stated 1σ `tau_err`.
    pub tau_covered: usize,
}

impl Scores {
    /// Share of true interfaces found.
    pub fn found_rate(&self) -> f64 {
        self.found as f64 / self.truth.max(1) as f64
    }
    /// False interfaces per true interface.
    pub fn false_rate(&self) -> f64 {
        self.false_found as f64 / self.truth.max(1) as f64
    }
    /// Share of curved contacts called flat.
    pub fn flat_rate(&self) -> f64 {
        self.curved_called_flat as f64 / self.amplitude_rel_err.len().max(1) as f64
    }
    /// Share of cells whose |τ error| is within `tau_err`.
    pub fn tau_coverage(&self) -> f64 {
        self.tau_covered as f64 / self.tau_err.len().max(1) as f64
    }
}

/// The `q` quantile (0–1) of |values| (NaN when empty).
pub fn abs_quantile(values: &[f64], q: f64) -> f64 {
    let mut v: Vec<f64> = values.iter().map(|x| x.abs()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let i = ((v.len() - 1) as f64 * q).round() as usize;
    v[i]
}

/// Median of signed values (NaN when empty).
pub fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn none(_: &Path, _: &crate::io::page_origin::PageOrigin, _: &Gray, _: &PageAnalysis) {}

/// The scores of one folder: every image, and for a design set the
/// adhering doublets (ε_ad > 0) alone.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Evaluation {
    /// Every image.
    pub all: Scores,
    /// The images whose `truth.csv` row has ε_ad > 0 (None without such a table).
    pub adhering: Option<Scores>,
}

/// ε_ad (µJ/m²) per image file name from a design set's `truth.csv`; empty
/// when the folder has none or its table has no `eps_ad_uj_m2` column.
fn eps_by_file(dir: &Path) -> Result<std::collections::HashMap<String, f64>> {
    let path = dir.join("truth.csv");
    let mut out = std::collections::HashMap::new();
    if !path.is_file() {
        return Ok(out);
    }
    let bad = |row: Option<usize>, m: String| Error::Input {
        path: path.clone(),
        row,
        message: m,
    };
    let mut rdr = csv::Reader::from_path(&path).map_err(|e| bad(None, e.to_string()))?;
    let headers = rdr.headers().map_err(|e| bad(None, e.to_string()))?.clone();
    let (Some(file), Some(eps)) = (
        headers.iter().position(|h| h == "file"),
        headers.iter().position(|h| h == "eps_ad_uj_m2"),
    ) else {
        return Ok(out);
    };
    for (k, rec) in rdr.records().enumerate() {
        let rec = rec.map_err(|e| bad(Some(k + 1), e.to_string()))?;
        let v = rec.get(eps).unwrap_or("");
        let e: f64 = v
            .parse()
            .map_err(|_| bad(Some(k + 1), format!("eps_ad_uj_m2 `{v}` is not a number")))?;
        out.insert(rec.get(file).unwrap_or("").to_string(), e);
    }
    Ok(out)
}

/// Analyse and score every `.tif` with a `.json` sidecar in `dir`.
pub fn evaluate_dir(dir: &Path) -> Result<Evaluation> {
    let settings = BatchSettings {
        page: PageSelect::Best,
        ..BatchSettings::default()
    };
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "tif"))
        .collect();
    files.sort();
    let eps = eps_by_file(dir)?;
    let mut s = Scores::default();
    let mut adhering = (!eps.is_empty()).then(Scores::default);
    for f in files {
        let side = f.with_extension("json");
        let text = std::fs::read_to_string(&side).map_err(|e| Error::io(&side, e))?;
        let truth: ImageTruth = serde_json::from_str(&text).map_err(|e| Error::Input {
            path: side.clone(),
            row: None,
            message: e.to_string(),
        })?;
        let reports = analyze_file(&f, &settings, &none);
        let aggs: Vec<&AggregateResult> = reports
            .iter()
            .filter_map(|r| r.outcome.as_ref().ok())
            .flatten()
            .collect();
        let pixel_um = reports.first().map_or(0.25, |r| r.origin.pixel_um);
        score_image(&truth, &aggs, pixel_um, &mut s);
        let name = f.file_name().map(|n| n.to_string_lossy().into_owned());
        if let (Some(a), Some(e)) = (adhering.as_mut(), name.and_then(|n| eps.get(&n))) {
            if *e > 0.0 {
                score_image(&truth, &aggs, pixel_um, a);
            }
        }
    }
    Ok(Evaluation { all: s, adhering })
}

fn dist(p: [f64; 2], q: [f64; 2]) -> f64 {
    (p[0] - q[0]).hypot(p[1] - q[1])
}

fn score_image(truth: &ImageTruth, aggs: &[&AggregateResult], pixel_um: f64, s: &mut Scores) {
    let detected: Vec<(usize, &crate::analysis::InterfaceResult)> = aggs
        .iter()
        .enumerate()
        .flat_map(|(a, agg)| agg.interfaces.iter().map(move |i| (a, i)))
        .collect();
    let mut used = vec![false; detected.len()];
    for ta in &truth.aggregates {
        for t in &ta.interfaces {
            s.truth += 1;
            let j = t.junctions_px;
            let best = detected
                .iter()
                .enumerate()
                .map(|(k, (_, i))| {
                    let [p, q] = i.junctions_px;
                    let e = (dist(p, j[0]) + dist(q, j[1])).min(dist(p, j[1]) + dist(q, j[0]));
                    (e, k)
                })
                .filter(|m| m.0 < MATCH_PX && !used[m.1])
                .min_by(|a, b| a.0.total_cmp(&b.0));
            let Some((_, k)) = best else { continue };
            used[k] = true;
            s.found += 1;
            let z = &detected[k].1.zone;
            // Bulges are generated with λ = 2D: compared with the pinned-λ fit.
            let bulge = matches!(
                t.class,
                Some(InterfaceClass::MaleFemale | InterfaceClass::Parachute)
            );
            let measured = if bulge {
                z.amplitude_fixed_um
            } else {
                z.amplitude_um
            };
            let a_true = t
                .amplitude_um
                .or(t.exact.map(|e| e.amplitude_um))
                .unwrap_or(0.0)
                .abs();
            if a_true >= CURVED_UM {
                s.amplitude_rel_err.push((measured.abs() - a_true) / a_true);
                s.curved_called_flat += z.flat as usize;
            }
        }
    }
    s.false_found += used.iter().filter(|u| !**u).count();
    // Cells: nearest true centre.
    let centres: Vec<([f64; 2], f64)> = truth
        .aggregates
        .iter()
        .flat_map(|a| {
            a.cell_centres_px
                .iter()
                .zip(&a.cell_shapes)
                .map(|(c, g)| (*c, g.tau))
        })
        .collect();
    for agg in aggs {
        for o in agg.outlines.iter().filter(|o| !o.touches_border) {
            let c = o.centroid_px();
            let near = centres
                .iter()
                .map(|(q, tau)| (dist(c, *q) * pixel_um, *tau))
                .filter(|m| m.0 < CELL_MATCH_UM)
                .min_by(|a, b| a.0.total_cmp(&b.0));
            if let Some((_, tau)) = near {
                let e = o.geometry.tau - tau;
                s.tau_err.push(e);
                s.tau_covered += (e.abs() <= o.tau_err) as usize;
            }
        }
    }
}

/// One line of the acceptance table for `name`.
pub fn table_line(name: &str, s: &Scores) -> String {
    format!(
        "{name:<28} {:>4} {:>6.1}% {:>5.1}% {:>4} {:>7.1}% {:>7.1}% {:>5.1}% {:>4} {:>+7.4} {:>7.4} {:>7.4} {:>5.1}%",
        s.truth,
        100.0 * s.found_rate(),
        100.0 * s.false_rate(),
        s.amplitude_rel_err.len(),
        100.0 * abs_quantile(&s.amplitude_rel_err, 0.5),
        100.0 * abs_quantile(&s.amplitude_rel_err, 0.9),
        100.0 * s.flat_rate(),
        s.tau_err.len(),
        median(&s.tau_err),
        abs_quantile(&s.tau_err, 0.5),
        abs_quantile(&s.tau_err, 0.9),
        100.0 * s.tau_coverage(),
    )
}

/// The header of [`table_line`].
pub const TABLE_HEADER: &str = "set                          true  found false  nA  |dA|p50  |dA|p90 flat%  nτ   dτ p50 |dτ|p50 |dτ|p90 cover";
