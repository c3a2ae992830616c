//! Overlay of a top view for checking `rouleau mai` by eye: the page
//! (contrast-stretched gray), each cell tinted by its cluster (single
//! cells light grey, each cluster its own hue; cells outside the counting
//! frame faintly), the cells' edges brighter, every contact's one-line
//! stretch drawn in red, the counting frame in white, and the numbers
//! written in the corner.

use super::overlay::{draw_text, overlay_stem, percentiles, write_png, FONT_BYTES};
use crate::error::{Error, Result};
use crate::raster::Gray;
use crate::topview::field::FieldAnalysis;
use crate::topview::mai::inner_frame;
use crate::topview::segment::Segmentation;
use ab_glyph::FontRef;
use image::{Rgb, RgbImage};
use imageproc::drawing::{draw_hollow_rect_mut, draw_line_segment_mut};
use imageproc::rect::Rect;
use std::path::Path;

const SINGLE: [f32; 3] = [200.0, 200.0, 200.0];
const CONTACT: Rgb<u8> = Rgb([255, 40, 40]);
const FRAME: Rgb<u8> = Rgb([255, 255, 255]);

/// The colour of cluster `k`: hues a golden angle apart.
fn cluster_colour(k: usize) -> [f32; 3] {
    let h = (k as f32 * 0.618_034).fract() * 6.0;
    let x = 1.0 - (h % 2.0 - 1.0).abs();
    let (r, g, b) = match h as usize {
        0 => (1.0, x, 0.0),
        1 => (x, 1.0, 0.0),
        2 => (0.0, 1.0, x),
        3 => (0.0, x, 1.0),
        4 => (x, 0.0, 1.0),
        _ => (1.0, 0.0, x),
    };
    [60.0 + 195.0 * r, 60.0 + 195.0 * g, 60.0 + 195.0 * b]
}

/// Draw the overlay.
pub(crate) fn mai_overlay_image(
    page: &Gray,
    seg: &Segmentation,
    a: &FieldAnalysis,
    pixel_um: f64,
    guard_um: f64,
) -> Result<RgbImage> {
    let font = FontRef::try_from_slice(FONT_BYTES)
        .map_err(|e| Error::output("overlay font", e.to_string()))?;
    let (w, h) = (page.width, page.height);
    let (lo, hi) = percentiles(page);
    let mut img = RgbImage::new(w as u32, h as u32);
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let g = ((page.data[i] - lo) / (hi - lo).max(f32::EPSILON)).clamp(0.0, 1.0) * 220.0;
            let l = seg.labels[i];
            let px = if l == 0 {
                [g; 3]
            } else {
                let c = &a.cells[l as usize - 1];
                let tint = if c.aggregated {
                    cluster_colour(c.cluster)
                } else {
                    SINGLE
                };
                let edge = [(1i64, 0i64), (-1, 0), (0, 1), (0, -1)]
                    .iter()
                    .any(|&(dx, dy)| {
                        let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                        nx >= 0
                            && ny >= 0
                            && (nx as usize) < w
                            && (ny as usize) < h
                            && seg.labels[ny as usize * w + nx as usize] != l
                    });
                let k = match (edge, c.counted) {
                    (true, true) => 0.8,
                    (false, true) => 0.4,
                    (true, false) => 0.4,
                    (false, false) => 0.15,
                };
                [0, 1, 2].map(|j| g * (1.0 - k) + tint[j] * k)
            };
            img.put_pixel(
                x as u32,
                y as u32,
                Rgb(px.map(|v| v.clamp(0.0, 255.0) as u8)),
            );
        }
    }
    let at = |p: [f64; 2]| (p[0] as f32 + 0.5, p[1] as f32 + 0.5);
    for c in a.contacts.iter().filter(|c| c.contact) {
        if let Some([p, q]) = c.line_px {
            for (dx, dy) in [(0.0, 0.0), (0.6, 0.0), (0.0, 0.6), (-0.6, 0.0), (0.0, -0.6)] {
                let (a0, a1) = at(p);
                let (b0, b1) = at(q);
                draw_line_segment_mut(&mut img, (a0 + dx, a1 + dy), (b0 + dx, b1 + dy), CONTACT);
            }
        }
    }
    let f = inner_frame([w as f64 * pixel_um, h as f64 * pixel_um], guard_um);
    let (x0, y0) = (
        (f[0] / pixel_um).round() as i32,
        (f[1] / pixel_um).round() as i32,
    );
    let (x1, y1) = (
        (f[2] / pixel_um).round() as i32,
        (f[3] / pixel_um).round() as i32,
    );
    if x1 > x0 && y1 > y0 {
        draw_hollow_rect_mut(
            &mut img,
            Rect::at(x0, y0).of_size((x1 - x0) as u32, (y1 - y0) as u32),
            FRAME,
        );
    }
    let s = &a.summary;
    let text = format!(
        "MAI {:.3}  cells {}  aggregated {}  clusters {}",
        s.mai, s.n_cells, s.n_aggregated_cells, s.n_clusters
    );
    draw_text(&mut img, &font, 6.0, 4.0, 14.0, &text);
    Ok(img)
}

/// Draw and write the overlay PNG of `file` (atomically) into `dir`.
pub fn write_mai_overlay(
    dir: &Path,
    file: &Path,
    page: &Gray,
    seg: &Segmentation,
    a: &FieldAnalysis,
    pixel_um: f64,
    guard_um: f64,
) -> Result<()> {
    let img = mai_overlay_image(page, seg, a, pixel_um, guard_um)?;
    write_png(&dir.join(format!("{}.png", overlay_stem(file))), &img)
}
