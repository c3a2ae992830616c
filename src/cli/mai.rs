//! `rouleau mai`: top views of sedimented cells → the microscopic
//! aggregation index per image, per cell and per agent and concentration.
//! Thin: parses arguments, drives `rouleau::topview::batch`, writes the
//! outputs with `rouleau::report`.

use super::progress;
use anyhow::Context;
use clap::Args;
use rouleau::analysis::batch::{collect_files, PageSelect};
use rouleau::model::RbcModel;
use rouleau::report::{mai_overlay, mai_plot, mai_tables};
use rouleau::topview::batch::{analyze_files, MaiBatchSettings};
use rouleau::topview::groups::group;
use rouleau::topview::settings::MaiSettings;
use std::path::PathBuf;

/// Arguments of `rouleau mai`.
#[derive(Args, Debug)]
pub struct MaiArgs {
    /// Image files or folders (searched recursively for .tif, .tiff, .png).
    #[arg(required = true)]
    pub paths: Vec<PathBuf>,
    /// Sample design CSV (file, agent, concentration_mg_ml, cell_state):
    /// writes mai_groups.csv and the MAI-vs-concentration plot.
    #[arg(long)]
    pub design: Option<PathBuf>,
    /// Output folder (mai.csv, mai_cells.csv, mai.json, groups, plot, overlays/).
    #[arg(long, default_value = "out/mai")]
    pub out: PathBuf,
    /// Print the JSON (files[] and groups[]) on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Shortest stretch along which two membranes must be one line to make
    /// a contact (µm; the paper's 4 px at 0.25 µm).
    #[arg(long, default_value_t = 1.0)]
    pub min_contact_um: f64,
    /// Pixel size (µm), overriding the files' own.
    #[arg(long)]
    pub pixel_um: Option<f64>,
    /// Border rule: a cell counts when its centroid lies this far inside the field (µm).
    #[arg(long, default_value_t = 4.0)]
    pub guard_um: f64,
    /// Stack page: best (focus measure) or a 0-based page number.
    #[arg(long, default_value = "best")]
    pub page: PageSelect,
    /// No overlay pictures.
    #[arg(long)]
    pub no_overlays: bool,
    /// Model file (TOML) for the default pixel size.
    #[arg(long)]
    pub model: Option<PathBuf>,
}

/// Run `rouleau mai`; fails (non-zero exit) when any file failed.
pub fn run(args: MaiArgs) -> anyhow::Result<()> {
    if let Some(p) = args.pixel_um {
        anyhow::ensure!(p.is_finite() && p > 0.0, "--pixel-um must be > 0, got {p}");
    }
    let model = RbcModel::load_or_default(args.model.as_deref())?;
    let mut mai = MaiSettings {
        guard_um: args.guard_um,
        ..MaiSettings::default()
    };
    mai.criterion.min_contact_um = args.min_contact_um;
    mai.validate()?;
    let settings = MaiBatchSettings {
        mai,
        page: args.page,
        pixel_um_flag: args.pixel_um,
        default_pixel_um: model.imaging.pixel_um,
    };
    let design = match &args.design {
        Some(p) => Some(rouleau::io::design::read_design(p)?),
        None => None,
    };
    let scan = collect_files(&args.paths)?;
    for (p, e) in &scan.problems {
        eprintln!("failed: {}: {e}", p.display());
    }
    let files = scan.files;
    anyhow::ensure!(!files.is_empty(), "no image files found");
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let overlays = (!args.no_overlays).then(|| args.out.join("overlays"));
    let overlay_errors = std::sync::Mutex::new(Vec::new());
    let on_field = |file: &std::path::Path, page: &_, a: &_, seg: &_, pixel_um: f64| {
        if let Some(dir) = &overlays {
            if let Err(e) =
                mai_overlay::write_mai_overlay(dir, file, page, seg, a, pixel_um, mai.guard_um)
            {
                overlay_errors
                    .lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .push(e.to_string());
            }
        }
    };
    let bar = progress::bar(files.len() as u64, "mai", args.quiet || files.len() < 2);
    let run = || analyze_files(&files, &settings, &on_field, &|| bar.inc(1));
    let reports = match args.threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build()
            .context("thread pool")?
            .install(run),
        None => run(),
    };
    bar.finish_and_clear();
    let groups = design.as_ref().map(|d| group(d, &reports));
    mai_tables::write_tables(&args.out, &reports, groups.as_deref())?;
    if let Some(g) = &groups {
        mai_plot::write_mai_plot(&args.out, g)?;
    }
    if args.json {
        println!(
            "{}",
            mai_tables::to_json(&reports, groups.as_deref().unwrap_or(&[]))?
        );
    } else if let Some(g) = &groups {
        print!("{}", mai_tables::groups_text(g));
    } else {
        print!("{}", mai_tables::files_text(&reports));
    }
    let failed: Vec<_> = reports.iter().filter(|r| r.outcome.is_err()).collect();
    eprintln!(
        "{} files, {} analysed, {} failed; tables in {}",
        reports.len(),
        reports.len() - failed.len(),
        failed.len(),
        args.out.display()
    );
    for e in overlay_errors.into_inner().unwrap_or_default() {
        eprintln!("overlay: {e}");
    }
    if !failed.is_empty() {
        for r in &failed {
            eprintln!(
                "failed: {}: {}",
                r.file.display(),
                r.outcome.as_ref().err().map(String::as_str).unwrap_or("")
            );
        }
        anyhow::bail!("{} of {} files failed", failed.len(), reports.len());
    }
    anyhow::ensure!(
        scan.problems.is_empty(),
        "{} path(s) could not be read",
        scan.problems.len()
    );
    Ok(())
}
