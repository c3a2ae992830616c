//! The posterior inversion as library calls: measurements → per-cell and
//! per-group posteriors of ε_ad (`inverse::bayes`) written as
//! `energies.csv`, `energies_groups.csv`, `energies.json` and the two plots
//! (`report::posterior_outputs`); and the image-error calibration
//! (`inverse::calibration`): rendered sets with a `truth.csv` (ε_ad, τ,
//! τ2 per file) analysed by the image pipeline and compared with the
//! forward table.

use super::analyze::{analyze, AnalyzeJob};
use crate::analysis::batch::BatchSettings;
use crate::error::{Error, Result};
use crate::inverse::bayes::{invert_posterior, join_tau, BayesSettings, PosteriorReport};
use crate::inverse::calibration::ImageErrorModel;
use crate::inverse::forward::ForwardModel;
use crate::inverse::input::from_reports;
use crate::inverse::{AmplitudeMeasure, Measurement};
use crate::model::AgentMapping;
use crate::progress::Progress;
use crate::report::posterior_outputs::{write_posterior_outputs, PlotOptions};
use std::path::{Path, PathBuf};

/// A posterior inversion and its outputs.
#[derive(Debug, Clone)]
pub struct PosteriorJob {
    /// The forward table (`rouleau forward-table`).
    pub forward_table: PathBuf,
    /// The image-error calibration (`rouleau calibrate`); `None`: floors only.
    pub calibration: Option<PathBuf>,
    /// The measure compared.
    pub measure: AmplitudeMeasure,
    /// Priors and grid.
    pub settings: BayesSettings,
    /// τ per file joined onto the rows (columns `file`, `tau1`|`tau`, `tau2`, optional `_err`).
    pub tau_table: Option<PathBuf>,
    /// Per-row table path (`<stem>_groups.csv` and `<stem>.json` beside it).
    pub table: Option<PathBuf>,
    /// Folder of the plots.
    pub plot_dir: Option<PathBuf>,
    /// The mapping drawn beside the data (default: the paper's dextran-70 heuristic).
    pub mapping: Option<AgentMapping>,
    /// Draw the mapping's other variants too (the 22.5 µJ/m² caption value).
    pub all_variants: bool,
}

/// The forward model and the error model of `job`, read before any image
/// so a wrong path fails at once.
pub fn read_models(job: &PosteriorJob) -> Result<(ForwardModel, ImageErrorModel)> {
    let forward = ForwardModel::load(&job.forward_table, job.measure)?;
    let errors = match &job.calibration {
        Some(p) => ImageErrorModel::load(p)?,
        None => ImageErrorModel::floor(),
    };
    Ok((forward, errors))
}

/// Invert `rows` and write the job's outputs.
pub fn run_posterior(
    job: &PosteriorJob,
    models: &(ForwardModel, ImageErrorModel),
    rows: &[Measurement],
    progress: &dyn Progress,
) -> Result<PosteriorReport> {
    let mut rows = rows.to_vec();
    if let Some(t) = &job.tau_table {
        join_tau(&mut rows, t)?;
    }
    progress.start("posterior", rows.len() as u64);
    let report = invert_posterior(&rows, &models.0, &models.1, &job.settings, &|| {
        progress.step()
    })?;
    progress.finish();
    let plot = PlotOptions {
        mapping: job.mapping.clone().unwrap_or_else(AgentMapping::dextran70),
        all_variants: job.all_variants,
    };
    write_posterior_outputs(
        &report,
        job.table.as_deref(),
        job.plot_dir.as_deref(),
        &plot,
    )?;
    Ok(report)
}

/// The calibration job: rendered sets → (forward A, measured a) pairs → bins.
#[derive(Debug, Clone)]
pub struct CalibrationJob {
    /// Rendered design sets (each with `design.csv` and `truth.csv`).
    pub sets: Vec<PathBuf>,
    /// The forward table.
    pub forward_table: PathBuf,
    /// The measure compared.
    pub measure: AmplitudeMeasure,
    /// The image pipeline's settings.
    pub batch: BatchSettings,
    /// Doublets per bin.
    pub per_bin: usize,
    /// The calibration CSV to write.
    pub out: PathBuf,
    /// The residuals (file, eps, tau1, tau2, forward, measured) to write beside it.
    pub pairs_out: Option<PathBuf>,
}

/// Run the calibration and write its table.
pub fn calibrate(job: &CalibrationJob, progress: &dyn Progress) -> Result<ImageErrorModel> {
    let forward = ForwardModel::load(&job.forward_table, job.measure)?;
    let mut pairs = Vec::new();
    let mut tau_residuals = Vec::new();
    let mut lines = String::from("file,eps_ad_uj_m2,tau1,tau2,forward_um,measured_um\n");
    for set in &job.sets {
        let truth = read_truth(&set.join("truth.csv"))?;
        let outcome = analyze(
            &AnalyzeJob {
                paths: vec![set.clone()],
                batch: job.batch.clone(),
                tables: vec![],
                overlay_dir: None,
                design: None,
                summary_dir: None,
                roi_dir: None,
                report: None,
            },
            progress,
        )?;
        let rows = from_reports(&outcome.reports, job.measure, None)?;
        let name_of = |m: &Measurement| {
            m.file
                .as_deref()
                .and_then(|f| Path::new(f).file_name())
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default()
        };
        for m in &rows {
            let (Some(a), None) = (m.amplitude_um, &m.error) else {
                continue;
            };
            let name = name_of(m);
            // One interface per image: a doublet.
            if rows.iter().filter(|o| name_of(o) == name).count() != 1 {
                continue;
            }
            let Some(&(eps, t1, t2)) = truth.iter().find(|t| t.0 == name).map(|t| &t.1) else {
                continue;
            };
            if !(eps > 0.0) {
                continue;
            }
            let f = forward.amplitude(eps, t1, t2);
            lines.push_str(&format!("{name},{eps},{t1},{t2},{f:.6},{a:.6}\n"));
            pairs.push((f, a));
            // Each cell's τ residual, the doublet's two τ sorted and paired
            // in order (which outline is which cell does not matter here).
            if let Some((m1, m2)) = m.tau {
                let (lo, hi) = (m1.min(m2), m1.max(m2));
                let (tl, th) = (t1.min(t2), t1.max(t2));
                tau_residuals.push((f, lo - tl));
                tau_residuals.push((f, hi - th));
            }
        }
    }
    let model =
        ImageErrorModel::from_pairs(&pairs, job.per_bin)?.with_tau_residuals(&tau_residuals);
    model.write(&job.out)?;
    if let Some(p) = &job.pairs_out {
        crate::io::atomic::write_atomic(p, lines.as_bytes())?;
    }
    Ok(model)
}

type Truth = Vec<(String, (f64, f64, f64))>;

/// (file, (ε_ad, τ1, τ2)) of a rendered set's `truth.csv`.
fn read_truth(path: &Path) -> Result<Truth> {
    let bad = |row: Option<usize>, m: String| Error::Input {
        path: path.to_path_buf(),
        row,
        message: m,
    };
    let mut rdr = csv::Reader::from_path(path).map_err(|e| bad(None, e.to_string()))?;
    let mut out = Vec::new();
    for (k, rec) in rdr
        .deserialize::<std::collections::HashMap<String, String>>()
        .enumerate()
    {
        let rec = rec.map_err(|e| bad(Some(k + 1), e.to_string()))?;
        let num = |c: &str| -> Result<f64> {
            rec.get(c)
                .and_then(|v| v.parse().ok())
                .ok_or_else(|| bad(Some(k + 1), format!("`{c}` missing or not a number")))
        };
        let t1 = num("tau")?;
        out.push((
            rec.get("file").cloned().unwrap_or_default(),
            (num("eps_ad_uj_m2")?, t1, num("tau2").unwrap_or(t1)),
        ));
    }
    Ok(out)
}
