//! The gallery: per analysed page a crop around each aggregate with an
//! interface (the whole page when it has none), drawn at a size one can
//! judge and overlaid in vector form: the page itself (contrast-stretched
//! gray) as a PNG at its own resolution, scaled up without smoothing to at
//! least [`MIN_SIDE_PX`] on screen, and over it as SVG the pruned skeleton
//! (blue dots at the pixel centres, the membrane visible around them),
//! each cell's fitted outline (magenta, its τ as the tooltip), the
//! measured interface (yellow), the fitted sine (red, dashed), the
//! junctions (green rings) and each interface's index, placed beyond its
//! first junction, off the contact.
//!
//! Pictures are made while the page's pixels are at hand (the batch's
//! per-page callback); the numbers beside them come from the page's report
//! and the inversion's rows when the report is written.

use super::data_uri::png_data_uri;
use super::escape;
use crate::analysis::pipeline::{AggregateResult, PageAnalysis};
use crate::error::Result;
use crate::io::page_origin::PageOrigin;
use crate::raster::Gray;
use crate::report::fit_path::fitted_sine_px;
use crate::report::overlay::percentiles;
use image::{Rgb, RgbImage};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Smallest side of a crop on screen (CSS pixels).
pub(crate) const MIN_SIDE_PX: usize = 320;

/// One page's pictures.
#[derive(Debug, Clone, PartialEq)]
pub struct GalleryPage {
    /// The file.
    pub(crate) file: PathBuf,
    /// The page label ([`PageOrigin::label`]).
    pub(crate) label: String,
    /// One per aggregate with an interface, in aggregate order; one whole-page picture when none has.
    pub(crate) crops: Vec<Crop>,
}

/// One picture.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Crop {
    /// The aggregate shown, `None` for a whole page.
    pub(crate) aggregate: Option<usize>,
    /// The inline SVG.
    pub(crate) svg: String,
}

/// A crop rectangle in page pixels: [x0, y0, width, height].
type Rect = [usize; 4];

impl GalleryPage {
    /// The pictures of one analysed page.
    pub(crate) fn of(
        file: &Path,
        origin: &PageOrigin,
        gray: &Gray,
        analysis: &PageAnalysis,
    ) -> Result<Self> {
        let px = origin.pixel_um;
        let (lo, hi) = percentiles(gray);
        let mut crops = Vec::new();
        for (a, agg) in analysis.aggregates.iter().enumerate() {
            if agg.interfaces.is_empty() {
                continue;
            }
            let rect = aggregate_rect(agg, px, gray.width, gray.height);
            crops.push(Crop {
                aggregate: Some(a),
                svg: crop_svg(gray, analysis, (lo, hi), rect, Some((a, agg)), px)?,
            });
        }
        if crops.is_empty() {
            let rect = [0, 0, gray.width, gray.height];
            crops.push(Crop {
                aggregate: None,
                svg: crop_svg(gray, analysis, (lo, hi), rect, None, px)?,
            });
        }
        Ok(GalleryPage {
            file: file.to_path_buf(),
            label: origin.label(),
            crops,
        })
    }
}

/// The aggregate's interfaces' extent grown by about one cell diameter
/// on each side (the cells lie beside their interfaces), within the page.
fn aggregate_rect(agg: &AggregateResult, pixel_um: f64, w: usize, h: usize) -> Rect {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    let mut diameter_px: f64 = 0.0;
    for itf in &agg.interfaces {
        for p in &itf.polyline_px {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        diameter_px = diameter_px.max(itf.zone.cell_diameter_um / pixel_um);
    }
    let margin = if diameter_px.is_finite() {
        (0.65 * diameter_px).max(12.0)
    } else {
        24.0
    };
    let x0 = (lo[0] - margin).floor().max(0.0) as usize;
    let y0 = (lo[1] - margin).floor().max(0.0) as usize;
    let x1 = ((hi[0] + margin).ceil() as usize + 1).min(w);
    let y1 = ((hi[1] + margin).ceil() as usize + 1).min(h);
    [
        x0,
        y0,
        x1.saturating_sub(x0).max(1),
        y1.saturating_sub(y0).max(1),
    ]
}

/// The crop's pixels: gray scaled by the page's percentiles.
fn crop_png(gray: &Gray, (lo, hi): (f32, f32), r: Rect) -> RgbImage {
    let [x0, y0, w, h] = r;
    let mut img = RgbImage::new(w as u32, h as u32);
    for y in 0..h {
        for x in 0..w {
            let (gx, gy) = (x0 + x, y0 + y);
            let v = gray.at(gx, gy);
            let g = (((v - lo) / (hi - lo).max(f32::EPSILON)).clamp(0.0, 1.0) * 230.0) as u8;
            img.put_pixel(x as u32, y as u32, Rgb([g, g, g]));
        }
    }
    img
}

/// The pruned skeleton inside the crop as one path of dots at the pixel
/// centres (blue), thin enough to leave the membrane under it visible.
fn skeleton_path(analysis: &PageAnalysis, width: usize, r: Rect, u: f64) -> String {
    let [x0, y0, w, h] = r;
    let mut d = String::new();
    for y in y0..y0 + h {
        for x in x0..x0 + w {
            if analysis.skeleton.data[y * width + x] != 0 {
                let _ = write!(d, "M{}.5 {}.5h0", x, y);
            }
        }
    }
    if d.is_empty() {
        return d;
    }
    format!(
        "<path class=\"skeleton\" d=\"{d}\" stroke=\"#4696ff\" stroke-width=\"{:.3}\" \
         stroke-linecap=\"round\" opacity=\"0.8\"/>",
        2.2 * u
    )
}

/// Points as an SVG `points` list in pixel-corner coordinates (centre + 0.5).
fn svg_points(pts: &[[f64; 2]]) -> String {
    let mut s = String::new();
    for p in pts {
        let _ = write!(s, "{:.2},{:.2} ", p[0] + 0.5, p[1] + 0.5);
    }
    s.trim_end().to_string()
}

fn crop_svg(
    gray: &Gray,
    analysis: &PageAnalysis,
    range: (f32, f32),
    r: Rect,
    agg: Option<(usize, &AggregateResult)>,
    pixel_um: f64,
) -> Result<String> {
    let [x0, y0, w, h] = r;
    let uri = png_data_uri(&crop_png(gray, range, r))?;
    let scale = MIN_SIDE_PX.div_ceil(w.max(h)).max(1);
    let (sw, sh) = (w * scale, h * scale);
    // Marks and text in screen pixels whatever the scale.
    let u = 1.0 / scale as f64;
    let mut s = format!(
        "<svg class=\"crop\" xmlns=\"http://www.w3.org/2000/svg\" width=\"{sw}\" height=\"{sh}\" \
         viewBox=\"{x0} {y0} {w} {h}\" role=\"img\">\
         <image x=\"{x0}\" y=\"{y0}\" width=\"{w}\" height=\"{h}\" href=\"{uri}\" \
         style=\"image-rendering:pixelated\" preserveAspectRatio=\"none\"/>"
    );
    s.push_str(&skeleton_path(analysis, gray.width, r, u));
    if let Some((_, agg)) = agg {
        // Each cell's fitted outline under the interfaces, with its τ.
        for o in &agg.outlines {
            let _ = write!(
                s,
                "<polygon class=\"outline\" points=\"{}\" fill=\"none\" stroke=\"#ff40ff\" \
                 stroke-width=\"{:.3}\"><title>cell {}: τ = {:.3} ± {:.3}</title></polygon>",
                svg_points(&o.points_px),
                1.2 * u,
                o.index,
                o.geometry.tau,
                o.tau_err
            );
        }
        for itf in &agg.interfaces {
            let sine = fitted_sine_px(itf, pixel_um, 60);
            let _ = write!(
                s,
                "<polyline class=\"itf\" points=\"{}\" fill=\"none\" stroke=\"#ffdc00\" \
                 stroke-width=\"{:.3}\"/>\
                 <polyline class=\"sine\" points=\"{}\" fill=\"none\" stroke=\"#ff3030\" \
                 stroke-width=\"{:.3}\" stroke-dasharray=\"{:.3} {:.3}\"/>",
                svg_points(&itf.polyline_px),
                1.6 * u,
                svg_points(&sine),
                1.6 * u,
                5.0 * u,
                3.0 * u
            );
            for j in itf.junctions_px {
                let _ = write!(
                    s,
                    "<circle class=\"junction\" cx=\"{:.2}\" cy=\"{:.2}\" r=\"{:.3}\" fill=\"none\" \
                     stroke=\"#00e000\" stroke-width=\"{:.3}\"/>",
                    j[0] + 0.5,
                    j[1] + 0.5,
                    4.0 * u,
                    1.5 * u
                );
            }
            let [a, b] = itf.junctions_px;
            let (dx, dy) = (a[0] - b[0], a[1] - b[1]);
            let len = dx.hypot(dy).max(1e-9);
            let off = 14.0 * u;
            let (tx, ty) = (a[0] + 0.5 + dx / len * off, a[1] + 0.5 + dy / len * off);
            let _ = write!(
                s,
                "<text x=\"{tx:.2}\" y=\"{ty:.2}\" font-size=\"{:.3}\" fill=\"#fff\" \
                 stroke=\"#000\" stroke-width=\"{:.3}\" paint-order=\"stroke\" \
                 text-anchor=\"middle\" dominant-baseline=\"middle\">{}</text>",
                13.0 * u,
                3.0 * u,
                itf.index
            );
        }
    }
    s.push_str("</svg>");
    Ok(s)
}

/// The figure of one crop with its caption.
pub(crate) fn crop_figure(page_id: &str, file: &str, label: &str, crop: &Crop) -> String {
    let what = match crop.aggregate {
        Some(a) => format!("aggregate {a}"),
        None => "whole page, no interface".into(),
    };
    format!(
        "<figure id=\"{page_id}-{}\">{}<figcaption>{} · {} · {what}</figcaption></figure>",
        crop.aggregate.map_or("page".into(), |a| format!("a{a}")),
        crop.svg,
        escape(file),
        escape(label)
    )
}
