//! `rouleau run` as a library call: analyse a folder of images with its
//! `design.csv`, hand the measured interfaces to the inversion in memory,
//! and write everything into one output folder: `results.csv`,
//! `summary.csv` and the amplitude / shape-fraction plots per group,
//! `overlays/`, `energies.csv`, `energies_groups.csv` and the
//! ε-vs-concentration plot.

use super::analyze::{analyze, AnalyzeJob, AnalyzeOutcome};
use super::invert::{invert, read_curve_tables, InvertJob, InvertOutcome};
use super::posterior::{read_models, run_posterior, PosteriorJob};
use crate::analysis::batch::BatchSettings;
use crate::error::{Error, Result};
use crate::inverse::bayes::PosteriorReport;
use crate::inverse::input::from_reports;
use crate::model::RbcModel;
use crate::progress::Progress;
use std::path::{Path, PathBuf};

/// The end-to-end job.
#[derive(Debug, Clone)]
pub struct RunJob {
    /// Folder of images with a `design.csv` (file, agent, concentration_mg_ml, cell_state).
    pub dir: PathBuf,
    /// Output folder.
    pub out: PathBuf,
    /// Page choice, pixel size and the image pipeline's settings.
    pub batch: BatchSettings,
    /// The inversion; its output paths are set by the run (inside `out`).
    pub invert: InvertJob,
    /// The posterior inversion (the default method); when given, it runs
    /// instead of `invert`, its outputs inside `out` as well.
    pub posterior: Option<PosteriorJob>,
}

/// What a run gave.
#[derive(Debug, Clone)]
pub struct RunOutcome {
    /// The analysis.
    pub analysis: AnalyzeOutcome,
    /// The per-row roots inversion (`--method roots`).
    pub inversion: Option<InvertOutcome>,
    /// The posterior inversion (the default).
    pub posterior: Option<PosteriorReport>,
    /// ε_ad per concentration from the folder's `truth.csv` (rendered sets), else empty.
    pub truth: Vec<(f64, f64)>,
}

/// Run the whole job. The amplitude tables are read before any image, so
/// a wrong table folder fails at once.
pub fn run(job: &RunJob, model: &RbcModel, progress: &dyn Progress) -> Result<RunOutcome> {
    let design = job.dir.join("design.csv");
    if !design.is_file() {
        return Err(Error::invalid(
            "folder",
            job.dir.display(),
            "has no design.csv (columns file, agent, concentration_mg_ml, cell_state)",
        ));
    }
    let models = match &job.posterior {
        Some(p) => Some(read_models(p)?),
        None => None,
    };
    let tables = match models {
        Some(_) => vec![],
        None => read_curve_tables(&job.invert.curves, job.invert.measure)?,
    };
    std::fs::create_dir_all(&job.out).map_err(|e| Error::io(&job.out, e))?;
    let analysis = analyze(
        &AnalyzeJob {
            paths: vec![job.dir.clone()],
            batch: job.batch.clone(),
            tables: vec![job.out.join("results.csv")],
            overlay_dir: Some(job.out.join("overlays")),
            design: Some(design.clone()),
            summary_dir: Some(job.out.clone()),
        },
        progress,
    )?;
    let rows = from_reports(&analysis.reports, job.invert.measure, Some(&design))?;
    let (mut inversion, mut posterior) = (None, None);
    match (&job.posterior, &models) {
        (Some(p), Some(m)) => {
            let p = PosteriorJob {
                table: Some(job.out.join("energies.csv")),
                plot_dir: Some(job.out.clone()),
                ..p.clone()
            };
            posterior = Some(run_posterior(&p, m, &rows, progress)?);
        }
        _ => {
            let invert_job = InvertJob {
                table: Some(job.out.join("energies.csv")),
                plot_dir: Some(job.out.clone()),
                ..job.invert.clone()
            };
            inversion = Some(invert(&invert_job, model, tables, &rows, progress)?);
        }
    }
    Ok(RunOutcome {
        analysis,
        inversion,
        posterior,
        truth: truth_by_concentration(&job.dir),
    })
}

/// ε_ad per concentration from a rendered set's `truth.csv`, when the folder has one.
pub(crate) fn truth_by_concentration(dir: &Path) -> Vec<(f64, f64)> {
    let Ok(mut rdr) = csv::Reader::from_path(dir.join("truth.csv")) else {
        return vec![];
    };
    let mut out: Vec<(f64, f64)> = Vec::new();
    for rec in rdr
        .deserialize::<std::collections::HashMap<String, String>>()
        .flatten()
    {
        let get = |k: &str| rec.get(k).and_then(|v| v.parse::<f64>().ok());
        if let (Some(c), Some(e)) = (get("concentration_mg_ml"), get("eps_ad_uj_m2")) {
            if !out.iter().any(|p| p.0 == c) {
                out.push((c, e));
            }
        }
    }
    out
}
