//! Pictures of a simulation: the final shapes (µm, equal aspect) and the
//! energy (bending, plus adhesion for aggregates) against time, as SVG and
//! PNG (plotters; the PNG is drawn into a buffer and encoded with `image`;
//! text uses the embedded DejaVu Sans Mono so no system fonts are needed).

use crate::error::{Error, Result};
use crate::sim::geometry::Curve;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

const FONT: &str = "sans-serif";
static FONT_ONCE: Once = Once::new();

fn register_font() {
    FONT_ONCE.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../../assets/fonts/DejaVuSansMono.ttf");
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, bytes);
    });
}

/// What to draw.
#[derive(Debug, Clone)]
pub struct SimulationPlot<'a> {
    /// Final shapes (m).
    pub curves: &'a [Curve],
    /// (time s, total energy J/m: bending, plus adhesion for aggregates); empty for the fast path.
    pub energy_history: &'a [(f64, f64)],
    /// Title line.
    pub title: String,
}

const SIZE: (u32, u32) = (1100, 520);

/// Write `plot` as `<stem>.svg` and `<stem>.png` in `dir`.
pub fn write_plots(dir: &Path, stem: &str, plot: &SimulationPlot) -> Result<()> {
    register_font();
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let svg_path = dir.join(format!("{stem}.svg"));
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        draw(&root, plot).map_err(|e| Error::output(&svg_path, e))?;
        root.present().map_err(|e| Error::output(&svg_path, e))?;
    }
    crate::io::atomic::write_text_atomic(&svg_path, &svg)?;
    let png_path = dir.join(format!("{stem}.png"));
    let mut buf = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, SIZE).into_drawing_area();
        draw(&root, plot).map_err(|e| Error::output(&png_path, e))?;
        root.present().map_err(|e| Error::output(&png_path, e))?;
    }
    let img = image::RgbImage::from_raw(SIZE.0, SIZE.1, buf)
        .ok_or_else(|| Error::output(&png_path, "bad buffer"))?;
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .map_err(|e| Error::output(&png_path, e))?;
    crate::io::atomic::write_atomic(&png_path, &bytes)
}

type DrawResult = std::result::Result<(), String>;

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, plot: &SimulationPlot) -> DrawResult {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let root = root
        .titled(&plot.title, (FONT, 18))
        .map_err(|e| e.to_string())?;
    let (left, right) = root.split_horizontally(SIZE.0 / 2);
    draw_shapes(&left, plot.curves)?;
    draw_energy(&right, plot.energy_history)
}

fn draw_shapes<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, curves: &[Curve]) -> DrawResult {
    let mut b = [
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    for c in curves {
        let cb = c.bounds();
        b = [
            b[0].min(cb[0]),
            b[1].max(cb[1]),
            b[2].min(cb[2]),
            b[3].max(cb[3]),
        ];
    }
    let (cx, cy) = (0.5 * (b[0] + b[1]) * 1e6, 0.5 * (b[2] + b[3]) * 1e6);
    let half = 0.55 * ((b[1] - b[0]).max(b[3] - b[2])) * 1e6;
    let mut chart = ChartBuilder::on(area)
        .margin(10)
        .caption("shapes (µm)", (FONT, 14))
        .x_label_area_size(30)
        .y_label_area_size(40)
        .build_cartesian_2d(cx - half..cx + half, cy - half..cy + half)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .label_style((FONT, 11))
        .draw()
        .map_err(|e| e.to_string())?;
    for (i, c) in curves.iter().enumerate() {
        let colour = Palette99::pick(i).to_rgba();
        let pts: Vec<(f64, f64)> = (0..=c.len())
            .map(|k| (c.x[k % c.len()] * 1e6, c.y[k % c.len()] * 1e6))
            .collect();
        chart
            .draw_series(LineSeries::new(pts, colour.stroke_width(2)))
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

fn draw_energy<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    history: &[(f64, f64)],
) -> DrawResult {
    if history.len() < 2 {
        area.draw(&Text::new(
            "fast path: no time history (direct minimisation)",
            (20, 200),
            (FONT, 14),
        ))
        .map_err(|e| e.to_string())?;
        return Ok(());
    }
    // Log time axis: relaxation runs over decades; the t = 0 point is left out.
    let pts: Vec<(f64, f64)> = history.iter().copied().filter(|h| h.0 > 0.0).collect();
    let t_min = pts.first().map(|h| h.0).unwrap_or(1e-6);
    let t_max = pts.last().map(|h| h.0).unwrap_or(1.0).max(t_min * 10.0);
    let (lo, hi) = history
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |a, h| {
            (a.0.min(h.1), a.1.max(h.1))
        });
    let pad = 0.05 * (hi - lo).max(1e-3 * hi.abs());
    let mut chart = ChartBuilder::on(area)
        .margin(10)
        .caption(
            "energy (J/m; bending + adhesion) vs time (s, log)",
            (FONT, 14),
        )
        .x_label_area_size(30)
        .y_label_area_size(80)
        .build_cartesian_2d((t_min..t_max).log_scale(), (lo - pad)..(hi + pad))
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .label_style((FONT, 11))
        .y_label_formatter(&|v| format!("{v:.3e}"))
        .x_label_formatter(&|v| format!("{v:.0e}"))
        .draw()
        .map_err(|e| e.to_string())?;
    chart
        .draw_series(LineSeries::new(
            history.iter().copied(),
            BLUE.stroke_width(2),
        ))
        .map_err(|e| e.to_string())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_svg_and_png() {
        let c = crate::sim::shapes::ellipse(0.7, 3e-6, 64).unwrap();
        let dir = std::env::temp_dir().join(format!("rouleau-plot-{}", std::process::id()));
        let hist = [(0.0, 2e-12), (0.1, 1.5e-12), (0.2, 1.45e-12)];
        let plot = SimulationPlot {
            curves: std::slice::from_ref(&c),
            energy_history: &hist,
            title: "test".into(),
        };
        write_plots(&dir, "sim", &plot).unwrap();
        let svg = std::fs::read_to_string(dir.join("sim.svg")).unwrap();
        assert!(svg.contains("<svg") && svg.contains("polyline"));
        let png = image::open(dir.join("sim.png")).unwrap();
        assert_eq!(png.width(), SIZE.0);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
