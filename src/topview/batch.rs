//! `rouleau mai` as a library call: files (folders searched recursively,
//! as `analyze`) → one [`MaiFileReport`] per file, in parallel (rayon),
//! sorted by file so the result does not depend on the thread count. A
//! file that cannot be read, or whose page cannot be analysed, is a report
//! with its error; the others go on. Stacks: the best-focused page
//! (variance of the Laplacian, `analysis::focus`) or the page asked for;
//! one page per file, as one field gives one index.

use super::field::{analyze_field, FieldAnalysis};
use super::segment::Segmentation;
use super::settings::MaiSettings;
use crate::analysis::batch::{error_text, PageSelect};
use crate::analysis::focus::laplacian_variance;
use crate::io::image_read::read_image_file;
use crate::io::pixel_size::PixelSizeSource;
use crate::raster::Gray;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// Settings of a batch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MaiBatchSettings {
    /// The analysis.
    pub mai: MaiSettings,
    /// Page of a stack: best or a number (`all` is refused).
    pub page: PageSelect,
    /// `--pixel-um`, overriding the files' own pixel size.
    pub pixel_um_flag: Option<f64>,
    /// Pixel size when a file has none (µm; the model default).
    pub default_pixel_um: f64,
}

/// The outcome for one file.
#[derive(Debug, Clone, PartialEq)]
pub struct MaiFileReport {
    /// The file, as given or found.
    pub file: PathBuf,
    /// The page analysed (0-based), when one was.
    pub(crate) page: Option<usize>,
    /// Pixel size used (µm).
    pub(crate) pixel_um: f64,
    /// Where it came from.
    pub(crate) pixel_size_source: PixelSizeSource,
    /// What the page shows, or why the file failed.
    pub outcome: Result<FieldAnalysis, String>,
}

/// What the per-field callback is given: the file, its page, the
/// analysis and the segmentation, and the pixel size.
pub(crate) type OnField<'a> = dyn Fn(&Path, &Gray, &FieldAnalysis, &Segmentation, f64) + Sync + 'a;

/// Analyse every file in parallel; `on_field` after each analysed page
/// (overlays), `on_file` after each file (a progress bar).
pub fn analyze_files(
    files: &[PathBuf],
    s: &MaiBatchSettings,
    on_field: &OnField<'_>,
    on_file: &(dyn Fn() + Sync),
) -> Vec<MaiFileReport> {
    let mut reports: Vec<MaiFileReport> = files
        .par_iter()
        .map(|f| {
            let r = analyze_file(f, s, on_field);
            on_file();
            r
        })
        .collect();
    reports.sort_by(|a, b| a.file.cmp(&b.file));
    reports
}

/// Analyse one file.
pub(crate) fn analyze_file(
    path: &Path,
    s: &MaiBatchSettings,
    on_field: &OnField<'_>,
) -> MaiFileReport {
    let mut report = MaiFileReport {
        file: path.to_path_buf(),
        page: None,
        pixel_um: s.pixel_um_flag.unwrap_or(s.default_pixel_um),
        pixel_size_source: if s.pixel_um_flag.is_some() {
            PixelSizeSource::Flag
        } else {
            PixelSizeSource::Default
        },
        outcome: Err(String::new()),
    };
    let file = match read_image_file(path, s.pixel_um_flag, s.default_pixel_um) {
        Ok(f) => f,
        Err(e) => {
            report.outcome = Err(error_text(&e));
            return report;
        }
    };
    report.pixel_um = file.pixel_um;
    report.pixel_size_source = file.pixel_size_source;
    let n = file.pages.len();
    let chosen = match s.page {
        PageSelect::All => {
            report.outcome = Err("one page per file: use --page best or a page number".into());
            return report;
        }
        PageSelect::Index(k) if k >= n => {
            report.outcome = Err(format!("page {k} requested, the file has {n} page(s)"));
            return report;
        }
        PageSelect::Index(k) => k,
        PageSelect::Best if n == 1 => 0,
        PageSelect::Best => {
            let scores: Vec<f64> = file
                .pages
                .iter()
                .map(|p| p.as_ref().map_or(f64::NEG_INFINITY, laplacian_variance))
                .collect();
            (0..n).fold(0, |best, k| if scores[k] > scores[best] { k } else { best })
        }
    };
    report.page = Some(chosen);
    let page = match &file.pages[chosen] {
        Ok(g) => g,
        Err(e) => {
            report.outcome = Err(error_text(e));
            return report;
        }
    };
    report.outcome = match analyze_field(page, file.pixel_um, &s.mai) {
        Ok((a, seg)) => {
            on_field(path, page, &a, &seg, file.pixel_um);
            Ok(a)
        }
        Err(e) => Err(error_text(&e)),
    };
    report
}
