//! `rouleau run` as a library call: analyse a folder of images with its
//! `design.csv`, hand the measured interfaces to the inversion in memory,
//! and write everything into one output folder: `results.csv`,
//! `summary.csv` and the amplitude / shape-fraction plots per group,
//! `overlays/`, `energies.csv`, `energies_groups.csv`, the
//! ε-vs-concentration plot, one Fiji ROI set per page in `rois/` and the
//! self-contained `report.html` of it all.

use super::analyze::{
    analysis_warnings, analyze_with_gallery, job_entries, settings_blocks, AnalyzeJob,
    AnalyzeOutcome,
};
use super::invert::{invert, read_curve_tables, InvertJob, InvertOutcome};
use super::posterior::{read_models, run_posterior, PosteriorJob};
use crate::analysis::batch::BatchSettings;
use crate::error::{Error, Result};
use crate::inverse::bayes::PosteriorReport;
use crate::inverse::input::from_reports;
use crate::model::AgentMapping;
use crate::model::RbcModel;
use crate::progress::Progress;
use crate::report::html::provenance::Provenance;
use crate::report::html::{write_report, Estimates, ReportInput};
use crate::report::posterior_outputs::{eps_figure, ridgeline_figure, PlotOptions};
use crate::report::{design_plots, design_summary, invert_outputs};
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
    /// Files that rows of `design.csv` name but the folder does not hold.
    pub missing_design_files: Vec<String>,
}

impl RunOutcome {
    /// Whether any image failed or any design row names a missing file
    /// (the outputs of the rest were written; the exit code says so).
    pub fn incomplete(&self) -> bool {
        self.analysis.summary.failed_files > 0 || !self.missing_design_files.is_empty()
    }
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
    let analyze_job = AnalyzeJob {
        paths: vec![job.dir.clone()],
        batch: job.batch.clone(),
        tables: vec![job.out.join("results.csv")],
        overlay_dir: Some(job.out.join("overlays")),
        design: Some(design.clone()),
        summary_dir: Some(job.out.clone()),
        roi_dir: Some(job.out.join("rois")),
        report: None,
    };
    let (analysis, gallery) = analyze_with_gallery(&analyze_job, progress, true)?;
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
    let missing_design_files = crate::io::design::read_design(&design)?
        .rows
        .into_iter()
        .map(|r| r.file)
        .filter(|f| !job.dir.join(f).exists())
        .collect();
    let outcome = RunOutcome {
        analysis,
        inversion,
        posterior,
        truth: truth_by_concentration(&job.dir),
        missing_design_files,
    };
    write_run_report(job, &analyze_job, model, &outcome, &gallery)?;
    Ok(outcome)
}

/// `report.html` of a run: the analysis, the inversion, the plots of both.
fn write_run_report(
    job: &RunJob,
    analyze_job: &AnalyzeJob,
    model: &RbcModel,
    outcome: &RunOutcome,
    gallery: &[crate::report::html::gallery::GalleryPage],
) -> Result<()> {
    let design = crate::io::design::read_design(&job.dir.join("design.csv"))?;
    let mut plots = Vec::new();
    let mut entries = job_entries(analyze_job);
    let mut warnings = analysis_warnings(&outcome.analysis);
    let estimates = match (&outcome.posterior, &outcome.inversion, &job.posterior) {
        (Some(p), _, Some(pj)) => {
            let options = PlotOptions {
                mapping: pj.mapping.clone().unwrap_or_else(AgentMapping::dextran70),
                all_variants: pj.all_variants,
            };
            if let Some(f) = eps_figure(p, &options) {
                plots.push(("adhesion energy vs concentration".to_string(), f));
            }
            plots.push(("posterior of each group".to_string(), ridgeline_figure(p)));
            entries.push(("method".into(), "posterior".into()));
            entries.push((
                "forward table".into(),
                pj.forward_table.display().to_string(),
            ));
            entries.push((
                "image-error calibration".into(),
                pj.calibration
                    .as_ref()
                    .map_or("none (floors only)".into(), |c| c.display().to_string()),
            ));
            entries.push((
                "tau prior".into(),
                format!("uniform {:.3} – {:.3}", p.tau_prior.0, p.tau_prior.1),
            ));
            Some(Estimates::Posterior(p))
        }
        (_, Some(inv), _) => {
            let report = &inv.report;
            let mapping = job
                .invert
                .mapping
                .clone()
                .unwrap_or_else(AgentMapping::dextran70);
            if let Some(f) =
                invert_outputs::bell_figure(report, Some(&mapping), job.invert.all_mapping_variants)
            {
                plots.push(("adhesion energy vs concentration".to_string(), f));
            }
            entries.push(("method".into(), "roots".into()));
            entries.push((
                "amplitude curves".into(),
                format!("{:?}", job.invert.curves),
            ));
            entries.push((
                "inversion settings".into(),
                format!("{:?}", job.invert.settings),
            ));
            for r in &report.rows {
                if let Some(w) = &r.warning {
                    warnings.push(format!(
                        "row {} ({}): {w}",
                        r.row,
                        r.file.as_deref().unwrap_or("-")
                    ));
                }
            }
            if let Some(e) = &inv.cache_write_error {
                warnings.push(format!("simulation cache not written: {e}"));
            }
            Some(Estimates::Roots(report))
        }
        _ => None,
    };
    let groups = design_summary::summarize(&design, &outcome.analysis.reports);
    let [amplitude, fractions] = design_plots::design_figures(&groups);
    plots.push(("amplitude vs concentration".into(), amplitude));
    plots.push(("shape fractions vs concentration".into(), fractions));
    entries.push((
        "measure compared".into(),
        format!("{:?}", job.invert.measure),
    ));
    entries.push(("output folder".into(), job.out.display().to_string()));
    let mut blocks = vec![(
        "model values".to_string(),
        toml::to_string_pretty(model).unwrap_or_else(|_| format!("{model:#?}")),
    )];
    blocks.extend(settings_blocks(&job.batch));
    let input = ReportInput {
        title: format!("rouleau run: {}", job.dir.display()),
        provenance: Provenance::now(entries, blocks),
        reports: &outcome.analysis.reports,
        gallery,
        design: Some(&design),
        inversion: estimates,
        truth: &outcome.truth,
        plots,
        warnings,
    };
    write_report(&job.out.join("report.html"), &input)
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
