//! Fiji ROI sets of an analysed page: one RoiSet `.zip` per page
//! ([`crate::io::imagej_roi`]) holding, per aggregate `a` and interface `i`,
//! - `<image>_a<a>_i<i>_interface`: the measured interface, a polyline
//!   through its points junction to junction (yellow);
//! - `<image>_a<a>_i<i>_sine`: the fitted sine, a polyline of 41 points over
//!   the same span (red);
//! - `<image>_a<a>_i<i>_junctions`: its two junctions, a multi-point (green);
//!
//! `<image>` is the file's stem (folders joined by `__`, as the overlays)
//! and the page label. Coordinates are ImageJ's (pixel corners at integers,
//! a pixel centre at +0.5). In a stack (more than one channel or plane) each
//! ROI carries the page's channel, z-slice and time frame (1-based), so
//! Fiji shows it on that plane only; tiles are not a hyperstack axis and are
//! not recorded. Cell outlines are added as polygons `<image>_a<a>_c<k>_cell`
//! once the analysis records them ([`cell_rois`]).

use super::fit_path::fitted_sine_px;
use super::overlay::overlay_stem;
use crate::analysis::pipeline::{AggregateResult, PageAnalysis};
use crate::error::Result;
use crate::io::atomic::write_atomic;
use crate::io::imagej_roi::{roi_set_zip, Roi, RoiKind, StackPosition};
use crate::io::page_origin::PageOrigin;
use std::path::{Path, PathBuf};

const INTERFACE_ARGB: u32 = 0xFFFF_DC00;
const SINE_ARGB: u32 = 0xFFFF_2828;
const JUNCTION_ARGB: u32 = 0xFF00_E600;
/// Points of the fitted-sine polyline, less one.
const SINE_STEPS: usize = 40;

/// The page's position in ImageJ's hyperstack terms; all zero for a single plane.
pub(crate) fn stack_position(origin: &PageOrigin) -> StackPosition {
    if origin.n_channels <= 1 && origin.n_pages <= 1 {
        return StackPosition::default();
    }
    StackPosition {
        channel: origin.channel as u32 + 1,
        slice: origin.z as u32 + 1,
        frame: origin.t as u32 + 1,
    }
}

/// The ROIs of one page, named after `image` (see the module header).
pub(crate) fn page_rois(
    image: &str,
    origin: &PageOrigin,
    analysis: &PageAnalysis,
    pixel_um: f64,
) -> Vec<Roi> {
    let pos = stack_position(origin);
    let mut rois = Vec::new();
    for (a, agg) in analysis.aggregates.iter().enumerate() {
        for itf in &agg.interfaces {
            let stem = format!("{image}_a{a}_i{}", itf.index);
            let roi = |kind_name: &str, kind, pts: &[[f64; 2]], argb| {
                Roi::from_centres(format!("{stem}_{kind_name}"), kind, pts, argb, pos)
            };
            rois.push(roi(
                "interface",
                RoiKind::Polyline,
                &itf.polyline_px,
                INTERFACE_ARGB,
            ));
            let sine = fitted_sine_px(itf, pixel_um, SINE_STEPS);
            rois.push(roi("sine", RoiKind::Polyline, &sine, SINE_ARGB));
            rois.push(roi(
                "junctions",
                RoiKind::Points,
                &itf.junctions_px,
                JUNCTION_ARGB,
            ));
        }
        rois.extend(cell_rois(image, a, agg, pos));
    }
    rois
}

/// Cell outlines as polygons. The analysis's aggregates do not carry their
/// cells' outlines yet; when they do, map each outline (pixel centres) to
/// `Roi::from_centres(format!("{image}_a{a}_c{k}_cell"), RoiKind::Polygon, ..)` here.
fn cell_rois(_image: &str, _a: usize, _agg: &AggregateResult, _pos: StackPosition) -> Vec<Roi> {
    Vec::new()
}

/// The image part of ROI and file names: the file's stem and the page label.
pub(crate) fn image_name(file: &Path, origin: &PageOrigin) -> String {
    format!("{}_{}", overlay_stem(file), origin.label())
}

/// Write the page's RoiSet to `dir/<image>.zip` (atomically); a page
/// without interfaces writes none. Returns the path written.
pub(crate) fn write_roi_set(
    dir: &Path,
    file: &Path,
    origin: &PageOrigin,
    analysis: &PageAnalysis,
) -> Result<Option<PathBuf>> {
    let image = image_name(file, origin);
    let rois = page_rois(&image, origin, analysis, origin.pixel_um);
    if rois.is_empty() {
        return Ok(None);
    }
    let path = dir.join(format!("{image}.zip"));
    write_atomic(&path, &roi_set_zip(&rois)?)?;
    Ok(Some(path))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::batch::{analyze_file, BatchSettings};
    use crate::io::imagej_roi::reader::read_roi;
    use std::sync::Mutex;

    /// A rendered doublet's ROIs, through the test reader: the interface
    /// polyline is the measured points, the junction ROI the junctions and
    /// the sine ROI the fitted sine, each half a pixel off rouleau's
    /// pixel centres; names and types as documented.
    #[test]
    fn rois_land_on_the_measured_points() {
        let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/render/img_000.tif");
        let pages = Mutex::new(Vec::new());
        let on_page = |_: &Path, o: &PageOrigin, _: &_, a: &PageAnalysis| {
            pages.lock().unwrap().push((o.clone(), a.clone()));
        };
        analyze_file(&file, &BatchSettings::default(), &on_page);
        let (origin, analysis) = pages.into_inner().unwrap().pop().unwrap();
        let rois = page_rois("img", &origin, &analysis, origin.pixel_um);
        let itf = &analysis.aggregates[0].interfaces[0];
        assert_eq!(
            rois.len(),
            3 * analysis
                .aggregates
                .iter()
                .map(|a| a.interfaces.len())
                .sum::<usize>()
        );
        let close = |got: &[[f32; 2]], want: &[[f64; 2]]| {
            assert_eq!(got.len(), want.len());
            for (g, w) in got.iter().zip(want) {
                for k in 0..2 {
                    assert!((g[k] as f64 - (w[k] + 0.5)).abs() < 1e-4, "{g:?} vs {w:?}");
                }
            }
        };
        let by_name = |n: &str| {
            let r = rois.iter().find(|r| r.name == n).unwrap();
            read_roi(&r.encode().unwrap()).unwrap()
        };
        let line = by_name("img_a0_i0_interface");
        assert_eq!(line.type_code, 5);
        close(&line.points, &itf.polyline_px);
        let junctions = by_name("img_a0_i0_junctions");
        assert_eq!(junctions.type_code, 10);
        close(&junctions.points, &itf.junctions_px);
        let sine = by_name("img_a0_i0_sine");
        close(
            &sine.points,
            &fitted_sine_px(itf, origin.pixel_um, SINE_STEPS),
        );
        // A single plane: no stack position.
        assert_eq!(
            (line.channel, line.slice, line.frame, line.position),
            (0, 0, 0, 0)
        );
    }

    #[test]
    fn stack_pages_carry_their_position() {
        let mut o = PageOrigin::unread(0.1, crate::io::pixel_size::PixelSizeSource::Default);
        assert_eq!(stack_position(&o), StackPosition::default());
        (o.n_channels, o.n_pages, o.channel, o.z, o.t) = (2, 6, 1, 2, 1);
        let p = stack_position(&o);
        assert_eq!((p.channel, p.slice, p.frame), (2, 3, 2));
    }
}
