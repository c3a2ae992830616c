//! `rouleau analyze` as a library call: the files under some paths →
//! one [`PageReport`] per analysed page (in parallel, sorted, the same at
//! any thread count; [`crate::analysis::batch`]), written as CSV or JSON
//! tables, one overlay per page, and — with a design — the per-group
//! summary and its plots; on request one Fiji ROI set per page and the
//! self-contained `report.html` ([`crate::report::html`]). A file that
//! fails is a report with its error; the others go on, and the outcome
//! counts the failures.

use crate::analysis::batch::{
    analyze_files, collect_files, unread_report, BatchSettings, BatchSummary, PageReport,
};
use crate::error::{Error, Result};
use crate::io::atomic::write_text_atomic;
use crate::io::page_origin::PageOrigin;
use crate::progress::Progress;
use crate::report::html::gallery::GalleryPage;
use crate::report::html::provenance::Provenance;
use crate::report::html::{write_report, ReportInput};
use crate::report::output_names::{replace_manifest, OutputNames};
use crate::report::{design_plots, design_summary, overlay, results_table, roi};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// What to analyse and which outputs to write.
#[derive(Debug, Clone)]
pub struct AnalyzeJob {
    /// Image files, or folders searched recursively.
    pub paths: Vec<PathBuf>,
    /// Page choice, pixel size and the image pipeline's settings.
    pub batch: BatchSettings,
    /// Result tables: `.json` as JSON, anything else as CSV.
    pub tables: Vec<PathBuf>,
    /// Folder for one overlay PNG per analysed page.
    pub overlay_dir: Option<PathBuf>,
    /// Sample design (file, agent, concentration_mg_ml, cell_state, ...):
    /// a `summary.csv` and plots per group.
    pub design: Option<PathBuf>,
    /// Folder of the summary and plots (default: beside the first table, else `.`).
    pub summary_dir: Option<PathBuf>,
    /// Folder for one Fiji RoiSet `.zip` per analysed page with an interface.
    pub roi_dir: Option<PathBuf>,
    /// The self-contained HTML report of the analysis.
    pub report: Option<PathBuf>,
}

/// What an analysis found and wrote.
#[derive(Debug, Clone)]
pub struct AnalyzeOutcome {
    /// One report per analysed (or failed) page, sorted by file and page.
    pub reports: Vec<PageReport>,
    /// Counts for the one-line summary.
    pub summary: BatchSummary,
    /// Overlays that could not be written (the tables were).
    pub overlay_errors: Vec<String>,
    /// ROI sets or report pictures that could not be made (the tables were written).
    pub page_output_errors: Vec<String>,
    /// Files in the folders searched that are not images by their name.
    pub skipped: Vec<PathBuf>,
}

impl AnalyzeOutcome {
    /// The reports that failed.
    pub fn failures(&self) -> impl Iterator<Item = &PageReport> {
        self.reports.iter().filter(|r| r.failed())
    }
}

/// Analyse every file under `job.paths` and write the outputs asked for.
/// Errors are about the job itself (no files, an output that cannot be
/// written); a file that cannot be read or analysed is a failed report.
pub fn analyze(job: &AnalyzeJob, progress: &dyn Progress) -> Result<AnalyzeOutcome> {
    let (outcome, gallery) = analyze_with_gallery(job, progress, job.report.is_some())?;
    if let Some(path) = &job.report {
        let design = match &job.design {
            Some(d) => Some(crate::io::design::read_design(d)?),
            None => None,
        };
        let plots = match &design {
            Some(d) => {
                let groups = design_summary::summarize(d, &outcome.reports);
                let [amplitude, fractions] = design_plots::design_figures(&groups);
                vec![
                    ("amplitude vs concentration".to_string(), amplitude),
                    ("shape fractions vs concentration".to_string(), fractions),
                ]
            }
            None => vec![],
        };
        let input = ReportInput {
            title: "rouleau analyze".into(),
            provenance: Provenance::now(job_entries(job), settings_blocks(&job.batch)),
            reports: &outcome.reports,
            gallery: &gallery,
            design: design.as_ref(),
            inversion: None,
            truth: &[],
            plots,
            warnings: analysis_warnings(&outcome),
        };
        write_report(path, &input)?;
    }
    Ok(outcome)
}

/// The job's inputs and outputs for a report's provenance.
pub(crate) fn job_entries(job: &AnalyzeJob) -> Vec<(String, String)> {
    let paths = |p: &[PathBuf]| {
        p.iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut e = vec![("images".to_string(), paths(&job.paths))];
    if let Some(d) = &job.design {
        e.push(("sample design".into(), d.display().to_string()));
    }
    e.push((
        "pixel size".into(),
        match job.batch.pixel_um_flag {
            Some(p) => format!("{p} µm (--pixel-um)"),
            None => format!(
                "from each file, else {} µm (model default)",
                job.batch.default_pixel_um
            ),
        },
    ));
    e.push((
        "page, channel, series".into(),
        format!(
            "{:?}, {:?}, {:?}",
            job.batch.page, job.batch.channel, job.batch.series
        ),
    ));
    e
}

/// The image pipeline's settings as a text block (TOML).
pub(crate) fn settings_blocks(batch: &BatchSettings) -> Vec<(String, String)> {
    let text =
        toml::to_string_pretty(&batch.analyze).unwrap_or_else(|_| format!("{:#?}", batch.analyze));
    vec![("image pipeline settings".into(), text)]
}

/// What an analysis warns about, one line each: calibration and
/// resampling per page, files passed over, outputs not written.
pub(crate) fn analysis_warnings(outcome: &AnalyzeOutcome) -> Vec<String> {
    let mut w = Vec::new();
    for r in &outcome.reports {
        for x in &r.origin.warnings {
            w.push(format!("{} ({}): {x}", r.file.display(), r.origin.label()));
        }
    }
    for p in &outcome.skipped {
        w.push(format!(
            "skipped (not an image by its name): {}",
            p.display()
        ));
    }
    w.extend(
        outcome
            .overlay_errors
            .iter()
            .map(|e| format!("overlay: {e}")),
    );
    w.extend(outcome.page_output_errors.iter().cloned());
    w
}

/// [`analyze`] without the report, keeping the pages' pictures for one
/// when `gallery` is set.
pub(crate) fn analyze_with_gallery(
    job: &AnalyzeJob,
    progress: &dyn Progress,
    gallery: bool,
) -> Result<(AnalyzeOutcome, Vec<GalleryPage>)> {
    job.batch.validate()?;
    let scan = collect_files(&job.paths)?;
    let files = scan.files;
    if files.is_empty() && scan.problems.is_empty() {
        return Err(Error::invalid(
            "paths",
            job.paths
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(" "),
            "no image files found (.lif, .lsm, .tif, .tiff, .png)",
        ));
    }
    let overlay_errors = Mutex::new(Vec::new());
    let page_output_errors = Mutex::new(Vec::new());
    let pictures = Mutex::new(Vec::new());
    let names = OutputNames::new(&files);
    let written = Mutex::new(BTreeSet::new());
    let on_page = |file: &Path, origin: &PageOrigin, gray: &_, analysis: &_| {
        if let Some(dir) = &job.overlay_dir {
            let (stem, label, px) = (names.of(file), origin.label(), origin.pixel_um);
            match overlay::write_overlay(dir, &stem, &label, gray, analysis, px) {
                Ok(()) => lock(&written).insert(overlay::overlay_name(&stem, &label)),
                Err(e) => {
                    lock(&overlay_errors).push(e.to_string());
                    false
                }
            };
        }
        if let Some(dir) = &job.roi_dir {
            if let Err(e) = roi::write_roi_set(dir, file, origin, analysis) {
                lock(&page_output_errors).push(format!("ROI set: {e}"));
            }
        }
        if gallery {
            match GalleryPage::of(file, origin, gray, analysis) {
                Ok(g) => lock(&pictures).push(g),
                Err(e) => lock(&page_output_errors).push(format!("report picture: {e}")),
            }
        }
    };
    progress.start("files", files.len() as u64);
    let mut reports = analyze_files(&files, &job.batch, &on_page, &|| progress.step());
    progress.finish();
    if !scan.problems.is_empty() {
        let unread = scan.problems.iter();
        reports.extend(unread.map(|(p, e)| unread_report(p, &job.batch, e.clone())));
        reports.sort_by(|a, b| a.file.cmp(&b.file));
    }
    if let Some(dir) = &job.overlay_dir {
        // Overlays of a previous run into this folder that this run did
        // not write again (images removed or renamed) are removed.
        if let Err(e) = replace_manifest(dir, &lock(&written)) {
            lock(&overlay_errors).push(e.to_string());
        }
    }
    for table in &job.tables {
        results_table::write_results(table, &reports)?;
    }
    if let Some(design_path) = &job.design {
        let design = crate::io::design::read_design(design_path)?;
        let groups = design_summary::summarize(&design, &reports);
        let dir = job.summary_dir.clone().unwrap_or_else(|| {
            job.tables
                .first()
                .and_then(|o| o.parent())
                .filter(|p| !p.as_os_str().is_empty())
                .map(PathBuf::from)
                .unwrap_or_else(|| PathBuf::from("."))
        });
        let csv = design_summary::summary_csv(&design, &groups)?;
        write_text_atomic(&dir.join("summary.csv"), &csv)?;
        design_plots::write_design_plots(&dir, &groups)?;
    }
    let sorted = |m: Mutex<Vec<String>>| {
        let mut v = m.into_inner().unwrap_or_default();
        v.sort();
        v
    };
    let outcome = AnalyzeOutcome {
        summary: BatchSummary::of(&reports),
        reports,
        overlay_errors: sorted(overlay_errors),
        page_output_errors: sorted(page_output_errors),
        skipped: scan.skipped,
    };
    Ok((outcome, pictures.into_inner().unwrap_or_default()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::progress::Silent;

    /// A folder with one rendered doublet and one file that is not an
    /// image: the doublet's interface is measured and tabled, the broken
    /// file is one failed report, and the job itself succeeds.
    #[test]
    fn a_bad_file_is_a_failed_report_and_the_rest_goes_on() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let dir = std::env::temp_dir().join(format!("rouleau-job-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::copy(root.join("fixtures/render/img_000.tif"), dir.join("a.tif")).unwrap();
        std::fs::write(dir.join("b.tif"), b"not a tiff").unwrap();
        let table = dir.join("out/results.csv");
        let job = AnalyzeJob {
            paths: vec![dir.clone()],
            batch: BatchSettings::default(),
            tables: vec![table.clone()],
            overlay_dir: None,
            design: None,
            summary_dir: None,
            roi_dir: None,
            report: None,
        };
        let outcome = analyze(&job, &Silent).unwrap();
        let text = std::fs::read_to_string(&table).unwrap();
        std::fs::remove_dir_all(&dir).ok();
        assert_eq!(outcome.summary.files, 2);
        assert_eq!(outcome.summary.failed_files, 1);
        assert_eq!(outcome.summary.interfaces, 1);
        assert_eq!(outcome.failures().count(), 1);
        assert_eq!(text.lines().count(), 3, "{text}");
        assert!(text.contains("b.tif") && text.contains("error:"), "{text}");
    }
}
