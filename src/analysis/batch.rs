//! `rouleau analyze` as a library call: files (or folders, recursively) →
//! one [`PageReport`] per analysed page, in parallel (rayon), sorted by file
//! and page so the result does not depend on the thread count. A file or
//! page that cannot be read is a report with its error; the others go on.
//!
//! Page choice for stacks ([`PageSelect`]): `best` (default) analyses the
//! page with the largest variance of the Laplacian ([`super::focus`]),
//! `all` every page, `N` page N (0-based). Pages that fail to decode are
//! reported as errors whatever the choice.

use super::focus::laplacian_variance;
use super::pipeline::{analyze_page, AggregateResult, AnalyzeSettings, PageAnalysis};
use super::raster::Gray;
use crate::error::{Error, Result};
use crate::io::image_read::read_image_file;
use crate::io::pixel_size::PixelSizeSource;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// Which page(s) of a stack to analyse.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PageSelect {
    /// The best-focused page (variance of the Laplacian).
    #[default]
    Best,
    /// Every page.
    All,
    /// One page, 0-based.
    Index(usize),
}

impl std::str::FromStr for PageSelect {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s.trim().to_ascii_lowercase().as_str() {
            "best" => Ok(PageSelect::Best),
            "all" => Ok(PageSelect::All),
            n => n
                .parse()
                .map(PageSelect::Index)
                .map_err(|_| format!("--page must be best, all or a page number, not {s:?}")),
        }
    }
}

/// Settings of a batch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatchSettings {
    /// Page choice for stacks.
    pub page: PageSelect,
    /// `--pixel-um`, overriding the files' own pixel size.
    pub pixel_um_flag: Option<f64>,
    /// Pixel size when a file has none (µm; the model default).
    pub default_pixel_um: f64,
    /// The image pipeline's settings.
    pub analyze: AnalyzeSettings,
}

/// The outcome for one page of one file (or for a file that could not be read).
#[derive(Debug, Clone, PartialEq)]
pub struct PageReport {
    /// The file, as given or found.
    pub file: PathBuf,
    /// The page (0-based); `None` when the file could not be read at all.
    pub page: Option<usize>,
    /// Pixel size used (µm).
    pub pixel_um: f64,
    /// Where it came from.
    pub pixel_size_source: PixelSizeSource,
    /// Number of pages in the file (0 when unreadable).
    pub n_pages: usize,
    /// Focus measure of the page (variance of the Laplacian), when computed.
    pub focus: Option<f64>,
    /// What was found, or why the page failed.
    pub outcome: std::result::Result<Vec<AggregateResult>, String>,
}

impl PageReport {
    /// Whether this page failed.
    pub fn failed(&self) -> bool {
        self.outcome.is_err()
    }
}

/// Image files under `paths`: files as given, folders searched recursively
/// for .tif/.tiff/.png (any case); sorted, duplicates removed.
pub fn collect_files(paths: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in paths {
        let meta = std::fs::metadata(p).map_err(|e| Error::io(p, e))?;
        if meta.is_dir() {
            walk(p, &mut out)?;
        } else {
            out.push(p.clone());
        }
    }
    out.sort();
    out.dedup();
    Ok(out)
}

fn walk(dir: &Path, out: &mut Vec<PathBuf>) -> Result<()> {
    let entries = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    for entry in entries {
        let path = entry.map_err(|e| Error::io(dir, e))?.path();
        if path.is_dir() {
            walk(&path, out)?;
        } else if is_image_name(&path) {
            out.push(path);
        }
    }
    Ok(())
}

/// Whether a file name looks like an image the tool reads.
pub fn is_image_name(path: &Path) -> bool {
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .is_some_and(|e| matches!(e.as_str(), "tif" | "tiff" | "png"))
}

/// Analyse every file in parallel. `on_page` is called for each analysed
/// page with its image and analysis (for overlays); `on_file` after each
/// file (for a progress bar). Reports are sorted by file, then page.
pub fn analyze_files(
    files: &[PathBuf],
    settings: &BatchSettings,
    on_page: &(dyn Fn(&Path, usize, &Gray, &PageAnalysis, f64) + Sync),
    on_file: &(dyn Fn() + Sync),
) -> Vec<PageReport> {
    let mut reports: Vec<PageReport> = files
        .par_iter()
        .flat_map_iter(|f| {
            let r = analyze_file(f, settings, on_page);
            on_file();
            r
        })
        .collect();
    reports.sort_by(|a, b| a.file.cmp(&b.file).then(a.page.cmp(&b.page)));
    reports
}

/// Analyse one file: one report per analysed page, plus one per page that
/// failed, in page order.
pub fn analyze_file(
    path: &Path,
    settings: &BatchSettings,
    on_page: &(dyn Fn(&Path, usize, &Gray, &PageAnalysis, f64) + Sync),
) -> Vec<PageReport> {
    let file = match read_image_file(path, settings.pixel_um_flag, settings.default_pixel_um) {
        Ok(f) => f,
        Err(e) => {
            return vec![PageReport {
                file: path.to_path_buf(),
                page: None,
                pixel_um: settings.pixel_um_flag.unwrap_or(settings.default_pixel_um),
                pixel_size_source: if settings.pixel_um_flag.is_some() {
                    PixelSizeSource::Flag
                } else {
                    PixelSizeSource::Default
                },
                n_pages: 0,
                focus: None,
                outcome: Err(error_text(&e)),
            }]
        }
    };
    let n_pages = file.pages.len();
    let report = |page: usize, focus: Option<f64>, outcome| PageReport {
        file: path.to_path_buf(),
        page: Some(page),
        pixel_um: file.pixel_um,
        pixel_size_source: file.pixel_size_source,
        n_pages,
        focus,
        outcome,
    };
    let mut out = Vec::new();
    let mut good: Vec<usize> = Vec::new();
    for (i, p) in file.pages.iter().enumerate() {
        match p {
            Ok(_) => good.push(i),
            Err(e) => out.push(report(i, None, Err(error_text(e)))),
        }
    }
    let focus: Vec<Option<f64>> = file
        .pages
        .iter()
        .map(|p| match (p, settings.page, n_pages > 1) {
            (Ok(g), PageSelect::Best, true) => Some(laplacian_variance(g)),
            _ => None,
        })
        .collect();
    let chosen: Vec<usize> = match settings.page {
        PageSelect::All => good,
        PageSelect::Index(n) if n < n_pages => {
            // A corrupt requested page is already reported; other pages are not asked for.
            out.retain(|r| r.page == Some(n));
            good.into_iter().filter(|&i| i == n).collect()
        }
        PageSelect::Index(n) => {
            return vec![report(
                n,
                None,
                Err(format!(
                    "page {n} requested, the file has {n_pages} page(s)"
                )),
            )]
        }
        PageSelect::Best => good
            .iter()
            .copied()
            .reduce(|a, b| {
                if focus[b].unwrap_or(0.0) > focus[a].unwrap_or(0.0) {
                    b
                } else {
                    a
                }
            })
            .into_iter()
            .collect(),
    };
    for i in chosen {
        let Ok(page) = &file.pages[i] else { continue };
        let outcome = analyze_page(page, file.pixel_um, &settings.analyze).map(|a| {
            on_page(path, i, page, &a, file.pixel_um);
            a.aggregates
        });
        out.push(report(i, focus[i], outcome.map_err(|e| e.to_string())));
    }
    out.sort_by_key(|r| r.page);
    out
}

/// The message of an error without the file name (the row already has it).
pub(crate) fn error_text(e: &Error) -> String {
    match e {
        Error::Image { message, .. } => message.clone(),
        Error::Io { source, .. } => source.to_string(),
        other => other.to_string(),
    }
}

/// Counts for the one-line summary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BatchSummary {
    /// Files processed.
    pub files: usize,
    /// Pages analysed.
    pub pages: usize,
    /// Aggregates (with at least one cell; lone cells included).
    pub aggregates: usize,
    /// Lone cells.
    pub single_cells: usize,
    /// Interfaces measured.
    pub interfaces: usize,
    /// Files with at least one failed page.
    pub failed_files: usize,
}

impl BatchSummary {
    /// Count `reports` (sorted by file).
    pub fn of(reports: &[PageReport]) -> Self {
        let mut s = BatchSummary::default();
        let mut files: Vec<&Path> = reports.iter().map(|r| r.file.as_path()).collect();
        files.dedup();
        s.files = files.len();
        let mut failed: Vec<&Path> = reports
            .iter()
            .filter(|r| r.failed())
            .map(|r| r.file.as_path())
            .collect();
        failed.dedup();
        s.failed_files = failed.len();
        for r in reports {
            if let Ok(aggs) = &r.outcome {
                s.pages += 1;
                s.aggregates += aggs.len();
                s.single_cells += aggs.iter().filter(|a| a.cells == 1).count();
                s.interfaces += aggs.iter().map(|a| a.interfaces.len()).sum::<usize>();
            }
        }
        s
    }
}

impl std::fmt::Display for BatchSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} files, {} pages, {} aggregates ({} single cells), {} interfaces, {} failed files",
            self.files,
            self.pages,
            self.aggregates,
            self.single_cells,
            self.interfaces,
            self.failed_files
        )
    }
}
