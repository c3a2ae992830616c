//! `rouleau analyze`: confocal images and stacks → contact zones, sine
//! amplitudes and shape classes. Thin: parses arguments into
//! `rouleau::workflow::analyze`'s job and prints what it gives.

use super::progress::Bars;
use anyhow::Context;
use clap::{Args, ValueEnum};
use rouleau::analysis::batch::{BatchSettings, PageSelect};
use rouleau::analysis::selection::{ChannelSelect, SeriesSelect};
use rouleau::analysis::threshold::Threshold;
use rouleau::analysis::AnalyzeSettings;
use rouleau::measure::FitFrame;
use rouleau::model::RbcModel;
use rouleau::report::results_table;
use rouleau::workflow::analyze::{analyze, AnalyzeJob, AnalyzeOutcome};
use std::path::PathBuf;

/// Fit frame on the command line.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum FrameArg {
    /// Through the interface's two junctions (default).
    Chord,
    /// Principal axis of the interface points.
    Pca,
}

/// Threshold method on the command line.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum ThresholdArg {
    /// Otsu on the 16-bit histogram (default).
    Otsu,
    /// Triangle method.
    Triangle,
}

/// Arguments of `rouleau analyze`.
#[derive(Args, Debug)]
pub struct AnalyzeArgs {
    /// Image files or folders (searched recursively for .lif, .lsm, .tif, .tiff, .png).
    #[arg(required = true)]
    pub paths: Vec<PathBuf>,
    /// Output table(s): `.csv` (one row per interface) or `.json`; may be repeated.
    #[arg(long)]
    pub out: Vec<PathBuf>,
    /// Print the JSON results on stdout.
    #[arg(long)]
    pub json: bool,
    /// Folder for one overlay PNG per analysed page.
    #[arg(long)]
    pub overlay: Option<PathBuf>,
    /// Sample design CSV (file, agent, concentration_mg_ml, cell_state, ...):
    /// writes summary.csv and plots.
    #[arg(long)]
    pub design: Option<PathBuf>,
    /// Folder for summary.csv and the plots (default: beside the first --out, else .).
    #[arg(long)]
    pub summary_dir: Option<PathBuf>,
    /// Folder for one Fiji RoiSet .zip per page (interfaces, fitted sines, junctions).
    #[arg(long, value_name = "DIR")]
    pub roi: Option<PathBuf>,
    /// Self-contained HTML report of the analysis (tables, plots, gallery).
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    /// Stack page: best (focus measure), all, or a 0-based page number.
    #[arg(long, default_value = "best")]
    pub page: PageSelect,
    /// Channel: auto (the most membrane-like, per series) or a 0-based channel number.
    #[arg(long, default_value = "auto")]
    pub channel: ChannelSelect,
    /// Series of multi-image files (LIF, OME-TIFF): all, a 0-based index, or a name.
    #[arg(long, default_value = "all")]
    pub series: SeriesSelect,
    /// Pixel size (µm), overriding the files' own.
    #[arg(long)]
    pub pixel_um: Option<f64>,
    /// Fit frame.
    #[arg(long, value_enum, default_value_t = FrameArg::Chord)]
    pub frame: FrameArg,
    /// Threshold method.
    #[arg(long, value_enum, default_value_t = ThresholdArg::Otsu)]
    pub threshold: ThresholdArg,
    /// Spur pruning length (µm).
    #[arg(long, default_value_t = 1.0)]
    pub prune_um: f64,
    /// Gaussian denoise σ (pixels).
    #[arg(long, default_value_t = 1.0)]
    pub blur_sigma_px: f64,
    /// Largest page decoded (pixels); larger pages are failed rows.
    #[arg(long, default_value_t = rouleau::limits::DEFAULT_MAX_PAGE_PIXELS)]
    pub max_pixels: usize,
    /// Most pixels decoded from one file over all its pages; the pages
    /// beyond are failed rows (a guard against decompression bombs).
    #[arg(long, default_value_t = rouleau::limits::DEFAULT_MAX_FILE_PIXELS)]
    pub max_file_pixels: u64,
    /// Model file (TOML) for the default pixel size.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// The batch settings the arguments describe.
impl AnalyzeArgs {
    /// The arguments of `rouleau analyze PATHS` with every setting at its
    /// default: what `run` and `calibrate` analyse with.
    pub fn defaults(paths: Vec<PathBuf>, model: Option<PathBuf>, quiet: bool) -> Self {
        AnalyzeArgs {
            paths,
            out: vec![],
            json: false,
            overlay: None,
            design: None,
            summary_dir: None,
            roi: None,
            report: None,
            page: Default::default(),
            channel: Default::default(),
            series: Default::default(),
            pixel_um: None,
            frame: FrameArg::Chord,
            threshold: ThresholdArg::Otsu,
            prune_um: 1.0,
            blur_sigma_px: 1.0,
            max_pixels: rouleau::limits::DEFAULT_MAX_PAGE_PIXELS,
            max_file_pixels: rouleau::limits::DEFAULT_MAX_FILE_PIXELS,
            model,
            threads: None,
            quiet,
        }
    }
}

pub fn batch_settings(args: &AnalyzeArgs, model: &RbcModel) -> anyhow::Result<BatchSettings> {
    let mut analyze = AnalyzeSettings {
        blur_sigma_px: args.blur_sigma_px,
        prune_um: args.prune_um,
        threshold: match args.threshold {
            ThresholdArg::Otsu => Threshold::Otsu,
            ThresholdArg::Triangle => Threshold::Triangle,
        },
        ..AnalyzeSettings::default()
    };
    analyze.measure.frame = match args.frame {
        FrameArg::Chord => FitFrame::Chord,
        FrameArg::Pca => FitFrame::Pca,
    };
    Ok(BatchSettings {
        page: args.page,
        channel: args.channel,
        series: args.series.clone(),
        pixel_um_flag: args.pixel_um,
        default_pixel_um: model.imaging.pixel_um,
        analyze,
        limits: rouleau::limits::ReadLimits {
            max_page_pixels: args.max_pixels,
            max_file_pixels: args.max_file_pixels,
        },
    })
}

/// Run `rouleau analyze`; fails (non-zero exit) when any file failed.
pub fn run(args: AnalyzeArgs) -> anyhow::Result<()> {
    let model = RbcModel::load_or_default(args.model.as_deref())?;
    let job = AnalyzeJob {
        paths: args.paths.clone(),
        batch: batch_settings(&args, &model)?,
        tables: args.out.clone(),
        overlay_dir: args.overlay.clone(),
        design: args.design.clone(),
        summary_dir: args.summary_dir.clone(),
        roi_dir: args.roi.clone(),
        report: args.report.clone(),
    };
    let bars = Bars::new(args.quiet);
    let outcome = in_pool(args.threads, || analyze(&job, &bars))??;
    if args.json {
        println!("{}", results_table::to_json(&outcome.reports)?);
    }
    report(&outcome, args.quiet)
}

/// Run `f` on `threads` worker threads (default: all cores).
pub fn in_pool<R: Send>(threads: Option<usize>, f: impl FnOnce() -> R + Send) -> anyhow::Result<R> {
    Ok(match threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build()
            .context("thread pool")?
            .install(f),
        None => f(),
    })
}

/// Print the one-line summary, overlay problems and failed files; an
/// error (non-zero exit) when any file failed.
pub fn report(outcome: &AnalyzeOutcome, quiet: bool) -> anyhow::Result<()> {
    report_skipped(&outcome.skipped, quiet);
    eprintln!("{}", outcome.summary);
    for e in &outcome.overlay_errors {
        eprintln!("overlay: {e}");
    }
    for e in &outcome.page_output_errors {
        eprintln!("{e}");
    }
    if outcome.summary.failed_files > 0 {
        for r in outcome.failures() {
            let page = r
                .origin
                .page
                .map(|p| format!(" (page {p})"))
                .unwrap_or_default();
            eprintln!(
                "failed: {}{page}: {}",
                r.file.display(),
                r.outcome.as_ref().err().map(String::as_str).unwrap_or("")
            );
        }
        anyhow::bail!(
            "{} of {} files failed",
            outcome.summary.failed_files,
            outcome.summary.files
        );
    }
    Ok(())
}

/// One line for the files a folder scan passed over (by extension), naming a few.
fn report_skipped(skipped: &[PathBuf], quiet: bool) {
    if skipped.is_empty() || quiet {
        return;
    }
    let mut by_ext: std::collections::BTreeMap<String, usize> = Default::default();
    for p in skipped {
        let e = p
            .extension()
            .map(|e| format!(".{}", e.to_string_lossy().to_ascii_lowercase()))
            .unwrap_or_else(|| "no extension".into());
        *by_ext.entry(e).or_default() += 1;
    }
    let kinds: Vec<String> = by_ext.iter().map(|(e, n)| format!("{n} {e}")).collect();
    let names: Vec<String> = skipped
        .iter()
        .take(5)
        .map(|p| p.display().to_string())
        .collect();
    let more = if skipped.len() > 5 { ", ..." } else { "" };
    eprintln!(
        "skipped {} file(s) that are not .lif/.lsm/.tif/.tiff/.png ({}): {}{more}",
        skipped.len(),
        kinds.join(", "),
        names.join(", ")
    );
}
