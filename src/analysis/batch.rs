//! `rouleau analyze` as a library call: files (or folders, recursively) →
//! one [`PageReport`] per analysed page, in parallel (rayon), sorted by file,
//! series, channel and page so the result does not depend on the thread
//! count. A file, series or page that cannot be read is a report with its
//! error; the others go on.
//!
//! Per file ([`crate::io::source`]): the series chosen by `--series`
//! ([`SeriesSelect`], default all), in each the channel chosen by
//! `--channel` ([`ChannelSelect`]; `auto`, the default, takes the most
//! membrane-like channel, [`super::membrane_channel`], scored on up to three
//! z-planes of the first time point), then the pages of that channel
//! ([`PageSelect`]): `best` (default) the z-plane with the largest variance
//! of the Laplacian ([`super::focus`]) at each time point and tile, `all`
//! every plane, `N` plane N (0-based, z fastest, then t, then tile).
//! Non-square pixels are resampled to square ([`crate::io::resample`])
//! before analysis, with a warning on the row. Pages that fail to decode
//! are reported as errors whatever the choice.

use super::focus::laplacian_variance;
use super::membrane_channel::{pick, ridge_score};
use super::pipeline::{analyze_page, AggregateResult, AnalyzeSettings, PageAnalysis};
use super::selection::{ChannelSelect, SeriesSelect};
use crate::error::{Error, Result};
use crate::io::page_origin::{ChannelChoice, PageOrigin};
use crate::io::pixel_size::PixelSizeSource;
use crate::io::resample::to_square;
use crate::io::source::{ImageSource, PlaneIndex, Series};
use crate::raster::Gray;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// Which page(s) of a stack to analyse.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PageSelect {
    /// The best-focused z-plane (variance of the Laplacian), per time point and tile.
    #[default]
    Best,
    /// Every page.
    All,
    /// One page of the channel, 0-based (z fastest, then t, then tile).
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
#[derive(Debug, Clone, PartialEq)]
pub struct BatchSettings {
    /// Page choice for stacks.
    pub page: PageSelect,
    /// Channel choice.
    pub channel: ChannelSelect,
    /// Series choice.
    pub series: SeriesSelect,
    /// `--pixel-um`, overriding the files' own pixel size.
    pub pixel_um_flag: Option<f64>,
    /// Pixel size when a file has none (µm; the model default).
    pub default_pixel_um: f64,
    /// The image pipeline's settings.
    pub analyze: AnalyzeSettings,
    /// Bounds on the pixels decoded per page and per file.
    pub limits: crate::limits::ReadLimits,
}

impl Default for BatchSettings {
    fn default() -> Self {
        BatchSettings {
            page: PageSelect::Best,
            channel: ChannelSelect::Auto,
            series: SeriesSelect::All,
            pixel_um_flag: None,
            default_pixel_um: crate::model::RbcModel::default().imaging.pixel_um,
            analyze: AnalyzeSettings::default(),
            limits: Default::default(),
        }
    }
}

/// The outcome for one page of one file (or for a file or series that could not be read).
#[derive(Debug, Clone, PartialEq)]
pub struct PageReport {
    /// The file, as given or found.
    pub file: PathBuf,
    /// Series, channel, page, calibration and warnings.
    pub origin: PageOrigin,
    /// Focus measure of the page (variance of the Laplacian), when computed.
    pub(crate) focus: Option<f64>,
    /// What was found, or why the page failed.
    pub outcome: std::result::Result<Vec<AggregateResult>, String>,
}

impl PageReport {
    /// Whether this page failed.
    pub(crate) fn failed(&self) -> bool {
        self.outcome.is_err()
    }
}

/// The files a scan found, and what it passed over.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FileScan {
    /// Image files, sorted, without duplicates.
    pub files: Vec<PathBuf>,
    /// Files in the folders searched that are not images by their name.
    pub skipped: Vec<PathBuf>,
    /// Paths that could not be searched or read (missing, unreadable
    /// folders, FIFOs and other non-regular files), with why: each is one
    /// failed report, and the batch goes on.
    pub problems: Vec<(PathBuf, String)>,
}

/// Image files under `paths`: files as given, folders searched recursively
/// for .lif, .lsm, .tif/.tiff (OME-TIFF included) and .png (any case);
/// sorted, duplicates removed. Other files found in folders are listed as
/// skipped; paths that are missing, unreadable or not regular files (a FIFO
/// would block the reader for ever) are listed as problems.
pub fn collect_files(paths: &[PathBuf]) -> Result<FileScan> {
    let mut scan = FileScan::default();
    for p in paths {
        match std::fs::metadata(p) {
            Err(e) => scan.problems.push((p.clone(), e.to_string())),
            Ok(meta) if meta.is_dir() => walk(p, &mut scan),
            Ok(meta) => add_file(p.clone(), &meta, &mut scan, true),
        }
    }
    scan.files.sort();
    scan.files.dedup();
    scan.skipped.sort();
    scan.problems.sort();
    scan.problems.dedup();
    Ok(scan)
}

fn walk(dir: &Path, scan: &mut FileScan) {
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) => return scan.problems.push((dir.to_path_buf(), e.to_string())),
    };
    for entry in entries {
        let path = match entry {
            Ok(e) => e.path(),
            Err(e) => return scan.problems.push((dir.to_path_buf(), e.to_string())),
        };
        match std::fs::metadata(&path) {
            Err(e) => scan.problems.push((path, e.to_string())),
            Ok(meta) if meta.is_dir() => walk(&path, scan),
            Ok(meta) => add_file(path, &meta, scan, false),
        }
    }
}

fn add_file(path: PathBuf, meta: &std::fs::Metadata, scan: &mut FileScan, given: bool) {
    if !meta.is_file() {
        if given || is_image_name(&path) {
            let why = "not a regular file (a FIFO, device or socket); skipped".to_string();
            scan.problems.push((path, why));
        } else {
            scan.skipped.push(path);
        }
    } else if given || is_image_name(&path) {
        scan.files.push(path);
    } else {
        scan.skipped.push(path);
    }
}

/// Whether a file name looks like an image the tool reads.
pub(crate) fn is_image_name(path: &Path) -> bool {
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .is_some_and(|e| matches!(e.as_str(), "tif" | "tiff" | "png" | "lif" | "lsm"))
}

/// Called for each analysed page with its origin, image (square pixels) and analysis.
pub(crate) type OnPage<'a> = dyn Fn(&Path, &PageOrigin, &Gray, &PageAnalysis) + Sync + 'a;

/// Analyse every file in parallel. `on_page` is called for each analysed
/// page (for overlays); `on_file` after each file (for a progress bar).
/// Reports are sorted by file, series, channel, then page.
pub(crate) fn analyze_files(
    files: &[PathBuf],
    settings: &BatchSettings,
    on_page: &OnPage<'_>,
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
    reports.sort_by(|a, b| a.file.cmp(&b.file).then(order(a).cmp(&order(b))));
    reports
}

fn order(r: &PageReport) -> (usize, usize, Option<usize>) {
    (r.origin.series, r.origin.channel, r.origin.page)
}

/// Analyse one file: per chosen series, one report per analysed page plus
/// one per page that failed, in page order.
pub fn analyze_file(
    path: &Path,
    settings: &BatchSettings,
    on_page: &OnPage<'_>,
) -> Vec<PageReport> {
    let unread = |e: String| unread_report(path, settings, e);
    let mut src = match ImageSource::open(path, settings.pixel_um_flag, settings.default_pixel_um) {
        Ok(s) => s.with_limits(settings.limits),
        Err(e) => return vec![unread(error_text(&e))],
    };
    let names: Vec<String> = src.series.iter().map(|s| s.name.clone()).collect();
    let chosen = match settings.series.choose(&names) {
        Ok(c) => c,
        Err(e) => return vec![unread(e)],
    };
    let mut out = Vec::new();
    for si in chosen {
        let series = src.series[si].clone();
        analyze_series(&mut src, &series, settings, on_page, &mut out);
    }
    out.sort_by_key(order);
    out
}

/// The report of a file (or path) that could not be read at all.
pub(crate) fn unread_report(path: &Path, settings: &BatchSettings, error: String) -> PageReport {
    PageReport {
        file: path.to_path_buf(),
        origin: PageOrigin::unread(
            settings.pixel_um_flag.unwrap_or(settings.default_pixel_um),
            if settings.pixel_um_flag.is_some() {
                PixelSizeSource::Flag
            } else {
                PixelSizeSource::Default
            },
        ),
        focus: None,
        outcome: Err(error),
    }
}

fn analyze_series(
    src: &mut ImageSource,
    s: &Series,
    settings: &BatchSettings,
    on_page: &OnPage<'_>,
    out: &mut Vec<PageReport>,
) {
    let d = s.dims;
    let n_pages = d.planes_per_channel();
    let mut origin = PageOrigin {
        series: s.index,
        series_name: s.name.clone(),
        n_channels: d.channels,
        n_pages,
        pixel_um: s.calibration.pixel_um,
        pixel_size_source: s.calibration.source,
        warnings: s.calibration.warnings.clone(),
        ..PageOrigin::unread(s.calibration.pixel_um, s.calibration.source)
    };
    let path = src.path.clone();
    let fail = |origin: &PageOrigin, e: String| PageReport {
        file: path.clone(),
        origin: origin.clone(),
        focus: None,
        outcome: Err(e),
    };
    if let Some(p) = &s.problem {
        out.push(fail(&origin, p.clone()));
        return;
    }
    let (channel, choice) = match settings.channel {
        _ if d.channels == 1 => (0, ChannelChoice::Only),
        ChannelSelect::Index(n) if n < d.channels => (n, ChannelChoice::Flag),
        ChannelSelect::Index(n) => {
            origin.channel = n;
            let e = format!(
                "channel {n} requested, the series has {} channel(s)",
                d.channels
            );
            out.push(fail(&origin, e));
            return;
        }
        ChannelSelect::Auto => {
            let (c, note) = pick(&channel_scores(src, s));
            origin.warnings.extend(note);
            (c, ChannelChoice::Auto)
        }
    };
    origin.channel = channel;
    origin.channel_choice = choice;
    let plane = |k: usize| PlaneIndex {
        channel,
        z: k % d.z,
        t: (k / d.z) % d.t,
        tile: k / (d.z * d.t),
    };
    let at_page = |origin: &PageOrigin, k: usize| {
        let p = plane(k);
        PageOrigin {
            page: Some(k),
            z: p.z,
            t: p.t,
            tile: p.tile,
            ..origin.clone()
        }
    };
    // Groups of pages among which one is chosen (or every page).
    let groups: Vec<Vec<usize>> = match settings.page {
        PageSelect::All => (0..n_pages).map(|k| vec![k]).collect(),
        PageSelect::Index(n) if n < n_pages => vec![vec![n]],
        PageSelect::Index(n) => {
            let e = format!("page {n} requested, the channel has {n_pages} page(s)");
            let mut o = origin.clone();
            o.page = Some(n);
            out.push(fail(&o, e));
            return;
        }
        PageSelect::Best => (0..d.t * d.tiles)
            .map(|g| (g * d.z..(g + 1) * d.z).collect())
            .collect(),
    };
    for group in groups {
        let mut best: Option<(usize, Gray, Option<f64>)> = None;
        for &k in &group {
            match src.read_plane(s.index, plane(k)) {
                Err(e) => out.push(fail(&at_page(&origin, k), error_text(&e))),
                Ok(g) => {
                    let focus = (group.len() > 1).then(|| laplacian_variance(&g));
                    if best
                        .as_ref()
                        .is_none_or(|b| focus.unwrap_or(0.0) > b.2.unwrap_or(0.0))
                    {
                        best = Some((k, g, focus));
                    }
                }
            }
        }
        let Some((k, raw, focus)) = best else {
            continue;
        };
        let mut o = at_page(&origin, k);
        let cal = &s.calibration;
        let page = if cal.is_square() {
            Ok(raw)
        } else {
            to_square(&raw, cal.pixel_um, cal.pixel_y_um).map(|(g, p, note)| {
                o.pixel_um = p;
                o.warnings.push(note);
                g
            })
        };
        let outcome = page.and_then(|page| {
            analyze_page(&page, o.pixel_um, &settings.analyze)
                .map(|a| {
                    on_page(&path, &o, &page, &a);
                    a.aggregates
                })
                .map_err(|e| e.to_string())
        });
        out.push(PageReport {
            file: path.clone(),
            origin: o,
            focus,
            outcome,
        });
    }
}

/// Ridge scores of every channel, each the mean over up to three z-planes
/// of the first time point and tile (a plane that fails to read scores −1).
fn channel_scores(src: &mut ImageSource, s: &Series) -> Vec<f64> {
    let d = s.dims;
    let zs: Vec<usize> = if d.z <= 3 {
        (0..d.z).collect()
    } else {
        vec![d.z / 4, d.z / 2, (3 * d.z) / 4]
    };
    let pixel = s.calibration.pixel_um.min(s.calibration.pixel_y_um);
    (0..d.channels)
        .map(|channel| {
            let total: f64 = zs
                .iter()
                .map(|&z| {
                    let at = PlaneIndex {
                        channel,
                        z,
                        t: 0,
                        tile: 0,
                    };
                    src.read_plane(s.index, at)
                        .map(|g| ridge_score(&g, pixel))
                        .unwrap_or(-1.0)
                })
                .sum();
            total / zs.len() as f64
        })
        .collect()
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
    pub(crate) pages: usize,
    /// Aggregates (with at least one cell; lone cells included).
    pub(crate) aggregates: usize,
    /// Lone cells.
    pub(crate) single_cells: usize,
    /// Interfaces measured.
    pub(crate) interfaces: usize,
    /// Files with at least one failed page.
    pub failed_files: usize,
}

impl BatchSummary {
    /// Count `reports` (sorted by file).
    pub(crate) fn of(reports: &[PageReport]) -> Self {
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
