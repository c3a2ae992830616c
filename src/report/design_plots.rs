//! Plots of a design summary, as PNG and SVG (plotters; the bitmap is drawn
//! into a buffer and encoded with `image`, the embedded DejaVu Sans Mono is
//! registered with plotters' ab_glyph backend):
//! - `amplitude_vs_concentration`: mean amplitude ± standard error per
//!   (agent, cell state), as the paper's Fig. 3;
//! - `shape_fractions_vs_concentration`: fraction of sigmoid, male-female
//!   and parachute per (agent, cell state), as the paper's Fig. 2(b,c).
//!
//! Kept small and local until the project's shared plot helper lands.

use super::design_summary::GroupSummary;
use super::overlay::FONT_BYTES;
use crate::error::{Error, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

const SIZE: (u32, u32) = (720, 480);
const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT_BYTES);
    });
}

/// Series of the groups: (label, groups sorted by concentration).
fn series(groups: &[GroupSummary]) -> Vec<(String, Vec<&GroupSummary>)> {
    let mut out: Vec<(String, Vec<&GroupSummary>)> = Vec::new();
    for g in groups {
        let label = format!("{} {}", g.agent, g.cell_state).trim().to_string();
        match out.iter_mut().find(|s| s.0 == label) {
            Some(s) => s.1.push(g),
            None => out.push((label, vec![g])),
        }
    }
    for s in &mut out {
        s.1.sort_by(|a, b| a.concentration_mg_ml.total_cmp(&b.concentration_mg_ml));
    }
    out
}

fn x_range(groups: &[GroupSummary]) -> (f64, f64) {
    let (lo, hi) = groups
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), g| {
            (a.min(g.concentration_mg_ml), b.max(g.concentration_mg_ml))
        });
    if !(hi > lo) {
        (lo - 1.0, lo + 1.0)
    } else {
        let pad = 0.05 * (hi - lo);
        (lo - pad, hi + pad)
    }
}

fn draw_amplitude<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    groups: &[GroupSummary],
) -> std::result::Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let (x0, x1) = x_range(groups);
    let y1 = groups
        .iter()
        .map(|g| g.mean_amplitude_um + g.se_amplitude_um.max(0.0))
        .filter(|v| v.is_finite())
        .fold(0.1f64, f64::max)
        * 1.15;
    let mut chart = ChartBuilder::on(root)
        .margin(12)
        .caption(
            "Contact-zone amplitude vs concentration",
            ("sans-serif", 18),
        )
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d(x0..x1, 0.0..y1)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("concentration (mg/ml)")
        .y_desc("amplitude (µm), mean ± SE")
        .draw()
        .map_err(|e| e.to_string())?;
    for (k, (label, gs)) in series(groups).into_iter().enumerate() {
        let c = COLOURS[k % COLOURS.len()];
        let pts: Vec<(f64, f64)> = gs
            .iter()
            .filter(|g| g.mean_amplitude_um.is_finite())
            .map(|g| (g.concentration_mg_ml, g.mean_amplitude_um))
            .collect();
        chart
            .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
            .map_err(|e| e.to_string())?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 4, c.filled())))
            .map_err(|e| e.to_string())?;
        let cap = 0.01 * (x1 - x0);
        for g in gs.iter().filter(|g| g.se_amplitude_um.is_finite()) {
            let (x, m, se) = (
                g.concentration_mg_ml,
                g.mean_amplitude_um,
                g.se_amplitude_um,
            );
            for seg in [
                vec![(x, m - se), (x, m + se)],
                vec![(x - cap, m - se), (x + cap, m - se)],
                vec![(x - cap, m + se), (x + cap, m + se)],
            ] {
                chart
                    .draw_series(std::iter::once(PathElement::new(seg, c.stroke_width(1))))
                    .map_err(|e| e.to_string())?;
            }
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| e.to_string())?;
    root.present().map_err(|e| e.to_string())
}

fn draw_fractions<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    groups: &[GroupSummary],
) -> std::result::Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let (x0, x1) = x_range(groups);
    let mut chart = ChartBuilder::on(root)
        .margin(12)
        .caption("Shape classes vs concentration", ("sans-serif", 18))
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d(x0..x1, 0.0..1.05)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("concentration (mg/ml)")
        .y_desc("fraction of interfaces")
        .draw()
        .map_err(|e| e.to_string())?;
    let classes = ["sigmoid", "male-female", "parachute"];
    for (k, (label, gs)) in series(groups).into_iter().enumerate() {
        for (ci, class) in classes.iter().enumerate() {
            let c = COLOURS[ci];
            let pts: Vec<(f64, f64)> = gs
                .iter()
                .filter(|g| g.fractions[ci].is_finite())
                .map(|g| (g.concentration_mg_ml, g.fractions[ci]))
                .collect();
            let style = c.stroke_width(if k == 0 { 2 } else { 1 });
            chart
                .draw_series(LineSeries::new(pts.clone(), style))
                .map_err(|e| e.to_string())?
                .label(format!("{class} ({label})"))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style));
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled())))
                .map_err(|e| e.to_string())?;
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| e.to_string())?;
    root.present().map_err(|e| e.to_string())
}

#[derive(Clone, Copy)]
enum Plot {
    Amplitude,
    Fractions,
}

fn draw_on<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    plot: Plot,
    groups: &[GroupSummary],
) -> std::result::Result<(), String> {
    match plot {
        Plot::Amplitude => draw_amplitude(root, groups),
        Plot::Fractions => draw_fractions(root, groups),
    }
}

fn write_both(dir: &Path, name: &str, groups: &[GroupSummary], plot: Plot) -> Result<()> {
    register_font();
    let svg_path = dir.join(format!("{name}.svg"));
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, SIZE).into_drawing_area();
        draw_on(&root, plot, groups).map_err(|e| Error::output(&svg_path, e))?;
    }
    crate::io::atomic::write_text_atomic(&svg_path, &text)?;
    let png_path = dir.join(format!("{name}.png"));
    let mut buf = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, SIZE).into_drawing_area();
        draw_on(&root, plot, groups).map_err(|e| Error::output(&png_path, e))?;
    }
    let img = image::RgbImage::from_raw(SIZE.0, SIZE.1, buf)
        .ok_or_else(|| Error::output(&png_path, "bitmap buffer size"))?;
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .map_err(|e| Error::output(&png_path, e))?;
    crate::io::atomic::write_atomic(&png_path, &bytes)
}

/// Write both plots (PNG + SVG) into `dir`.
pub fn write_design_plots(dir: &Path, groups: &[GroupSummary]) -> Result<()> {
    write_both(dir, "amplitude_vs_concentration", groups, Plot::Amplitude)?;
    write_both(
        dir,
        "shape_fractions_vs_concentration",
        groups,
        Plot::Fractions,
    )
}
