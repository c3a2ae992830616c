//! Overlay pictures for checking fits by eye: the page (contrast-stretched
//! gray), the pruned skeleton (blue), each cell's fitted outline (magenta),
//! each interface (yellow) with its
//! junctions (green), the fitted sine drawn in place (red) and its index,
//! class and amplitude written beside it. Lines drawn with `imageproc`;
//! text in DejaVu Sans Mono (embedded), rasterised with `ab_glyph` directly
//! (imageproc's own text drawing sits behind a feature this crate does not enable). Pages smaller than
//! 400 pixels are drawn at twice the size so the text stays readable.

use crate::analysis::pipeline::PageAnalysis;
use crate::error::{Error, Result};
use crate::raster::Gray;
use ab_glyph::{point, Font, FontRef, PxScale, ScaleFont};
use image::{Rgb, RgbImage};
use imageproc::drawing::draw_line_segment_mut;
use std::path::Path;

/// The embedded font.
pub(crate) static FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSansMono.ttf");

const SKELETON: Rgb<u8> = Rgb([60, 140, 255]);
const INTERFACE: Rgb<u8> = Rgb([255, 220, 0]);
const SINE: Rgb<u8> = Rgb([255, 40, 40]);
const JUNCTION: Rgb<u8> = Rgb([0, 230, 0]);
const TEXT: Rgb<u8> = Rgb([255, 255, 255]);
const OUTLINE: Rgb<u8> = Rgb([255, 0, 200]);

/// Draw the overlay of `analysis` on `page` (pixel size `pixel_um`).
pub(crate) fn overlay_image(
    page: &Gray,
    analysis: &PageAnalysis,
    pixel_um: f64,
) -> Result<RgbImage> {
    let font = FontRef::try_from_slice(FONT_BYTES)
        .map_err(|e| Error::output("overlay font", e.to_string()))?;
    let s = if page.width.max(page.height) < 400 {
        2
    } else {
        1
    };
    let (w, h) = (page.width, page.height);
    let (lo, hi) = percentiles(page);
    let mut img = RgbImage::new((w * s) as u32, (h * s) as u32);
    for y in 0..h * s {
        for x in 0..w * s {
            let v = page.at(x / s, y / s);
            let g = (((v - lo) / (hi - lo).max(f32::EPSILON)).clamp(0.0, 1.0) * 200.0) as u8;
            img.put_pixel(x as u32, y as u32, Rgb([g, g, g]));
        }
    }
    let sf = s as f32;
    // Pixel centres at integer coordinates: (x + 0.5) · s on the canvas.
    let at = |p: [f64; 2]| ((p[0] as f32 + 0.5) * sf, (p[1] as f32 + 0.5) * sf);
    for (i, &v) in analysis.skeleton.data.iter().enumerate() {
        if v != 0 {
            for dy in 0..s {
                for dx in 0..s {
                    img.put_pixel(
                        ((i % w) * s + dx) as u32,
                        ((i / w) * s + dy) as u32,
                        SKELETON,
                    );
                }
            }
        }
    }
    for agg in &analysis.aggregates {
        // Cell outlines first, so interfaces and sines are drawn over them.
        for o in &agg.outlines {
            let n = o.points_px.len();
            for k in 0..n {
                let (a, b) = (o.points_px[k], o.points_px[(k + 1) % n]);
                draw_line_segment_mut(&mut img, at(a), at(b), OUTLINE);
            }
        }
    }
    for agg in &analysis.aggregates {
        for itf in &agg.interfaces {
            for seg in itf.polyline_px.windows(2) {
                draw_line_segment_mut(&mut img, at(seg[0]), at(seg[1]), INTERFACE);
            }
            let z = &itf.zone;
            let sine = super::fit_path::fitted_sine_px(itf, pixel_um, 60);
            for seg in sine.windows(2) {
                draw_line_segment_mut(&mut img, at(seg[0]), at(seg[1]), SINE);
            }
            for j in itf.junctions_px {
                let (cx, cy) = at(j);
                draw_line_segment_mut(&mut img, (cx - 3.0, cy), (cx + 3.0, cy), JUNCTION);
                draw_line_segment_mut(&mut img, (cx, cy - 3.0), (cx, cy + 3.0), JUNCTION);
            }
            let mid = itf.polyline_px[itf.polyline_px.len() / 2];
            let (tx, ty) = at(mid);
            let label = format!(
                "{} {}{} A={:.2}",
                itf.index,
                z.shape.as_str(),
                if z.flat { " flat" } else { "" },
                z.amplitude_um
            );
            draw_text(&mut img, &font, tx + 6.0, ty + 6.0, 12.0, &label);
        }
    }
    Ok(img)
}

/// Draw `text` in white with its top-left corner at (x, y), blending by coverage.
pub(crate) fn draw_text(img: &mut RgbImage, font: &FontRef, x: f32, y: f32, size: f32, text: &str) {
    let scale = PxScale::from(size);
    let scaled = font.as_scaled(scale);
    let mut caret = point(x, y + scaled.ascent());
    for c in text.chars() {
        let id = scaled.glyph_id(c);
        let glyph = id.with_scale_and_position(scale, caret);
        caret.x += scaled.h_advance(id);
        let Some(outline) = font.outline_glyph(glyph) else {
            continue;
        };
        let b = outline.px_bounds();
        outline.draw(|gx, gy, cov| {
            let (px, py) = (b.min.x as i64 + gx as i64, b.min.y as i64 + gy as i64);
            if px >= 0 && py >= 0 && (px as u32) < img.width() && (py as u32) < img.height() {
                let p = img.get_pixel_mut(px as u32, py as u32);
                for k in 0..3 {
                    p.0[k] = (p.0[k] as f32 * (1.0 - cov) + TEXT.0[k] as f32 * cov) as u8;
                }
            }
        });
    }
}

pub(crate) fn percentiles(page: &Gray) -> (f32, f32) {
    let mut v: Vec<f32> = page
        .data
        .iter()
        .copied()
        .filter(|x| x.is_finite())
        .collect();
    if v.is_empty() {
        return (0.0, 1.0);
    }
    let k_lo = v.len() / 200;
    let k_hi = (v.len() * 998 / 1000).min(v.len() - 1);
    let lo = *v.select_nth_unstable_by(k_lo, f32::total_cmp).1;
    let hi = *v.select_nth_unstable_by(k_hi, f32::total_cmp).1;
    (lo, if hi > lo { hi } else { lo + 1.0 })
}

/// Overlay file name for page `label` of the image named `stem` (unique
/// in its batch: [`super::output_names`]).
pub(crate) fn overlay_name(stem: &str, label: &str) -> String {
    format!("{stem}_{label}.png")
}

/// The file's path components joined by `__` (without its extension), so
/// files of the same name in different folders get different overlays.
pub(crate) fn overlay_stem(file: &Path) -> String {
    let stem: Vec<String> = file
        .with_extension("")
        .components()
        .filter_map(|c| match c {
            std::path::Component::Normal(s) => Some(s.to_string_lossy().into_owned()),
            _ => None,
        })
        .collect();
    stem.join("__")
}

/// Draw and write the overlay PNG (atomically) to `dir`.
pub(crate) fn write_overlay(
    dir: &Path,
    stem: &str,
    label: &str,
    gray: &Gray,
    analysis: &PageAnalysis,
    pixel_um: f64,
) -> Result<()> {
    let img = overlay_image(gray, analysis, pixel_um)?;
    write_png(&dir.join(overlay_name(stem, label)), &img)
}

/// Encode `img` as PNG and write it to `path` (atomically).
pub(crate) fn write_png(path: &Path, img: &RgbImage) -> Result<()> {
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .map_err(|e| Error::output(path, e))?;
    crate::io::atomic::write_atomic(path, &bytes)
}
