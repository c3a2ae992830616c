//! Line, point and error-bar plots written as PNG and SVG with `plotters`.
//!
//! Every figure is written twice: SVG for papers and PNG for quick looks.
//! Text needs a font; the DejaVu Sans Mono font shipped in `assets/fonts/`
//! is registered with plotters' `ab_glyph` backend once, so plots look the
//! same on every machine and need no system fonts. PNG bytes come from
//! plotters' bitmap backend rendering into a buffer and `image` encoding it.
//! Both files are written whole or not at all.

use crate::error::{Error, Result};
use crate::io::atomic::write_atomic;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Once;

static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSansMono.ttf");
static REGISTER: Once = Once::new();

/// Register the shipped font as plotters' "sans-serif" (idempotent).
pub(crate) fn ensure_font() {
    REGISTER.call_once(|| {
        // The font is compiled in; failure would be a build defect, and plots then lack text.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum SeriesKind {
    /// A solid line.
    Line,
    /// A dashed line.
    Dashed,
    /// Markers only.
    Points,
    /// A line with markers.
    LinePoints,
}

/// One named data series.
#[derive(Debug, Clone)]
pub(crate) struct Series {
    /// Legend label.
    pub name: String,
    /// (x, y) points.
    pub(crate) points: Vec<(f64, f64)>,
    /// Symmetric y error (same length as `points`), drawn as bars.
    pub(crate) y_err: Option<Vec<f64>>,
    /// Drawing style.
    pub(crate) kind: SeriesKind,
    /// Palette index (series with equal index share a colour).
    pub(crate) color: usize,
}

impl Series {
    /// A solid line series with the next colour.
    pub(crate) fn line(name: impl Into<String>, points: Vec<(f64, f64)>, color: usize) -> Self {
        Series {
            name: name.into(),
            points,
            y_err: None,
            kind: SeriesKind::Line,
            color,
        }
    }

    /// The same series drawn in another style.
    pub(crate) fn with_kind(mut self, kind: SeriesKind) -> Self {
        self.kind = kind;
        self
    }

    /// The same series with y error bars.
    pub(crate) fn with_errors(mut self, err: Vec<f64>) -> Self {
        self.y_err = Some(err);
        self
    }
}

/// One set of axes.
#[derive(Debug, Clone, Default)]
pub(crate) struct Panel {
    /// Title above the axes.
    pub(crate) title: String,
    /// x-axis label.
    pub(crate) x_label: String,
    /// y-axis label.
    pub(crate) y_label: String,
    /// The data.
    pub(crate) series: Vec<Series>,
    /// Fixed x range; from the data when `None`.
    pub(crate) x_range: Option<(f64, f64)>,
    /// Fixed y range; from the data when `None`.
    pub(crate) y_range: Option<(f64, f64)>,
}

/// Panels laid out side by side.
#[derive(Debug, Clone)]
pub(crate) struct Figure {
    /// The panels, left to right.
    pub(crate) panels: Vec<Panel>,
    /// Width of one panel in pixels.
    pub(crate) panel_width: u32,
    /// Height in pixels.
    pub(crate) height: u32,
}

impl Figure {
    /// A figure of the given panels at the default size (720 × 520 per panel).
    pub(crate) fn new(panels: Vec<Panel>) -> Self {
        Figure {
            panels,
            panel_width: 720,
            height: 520,
        }
    }
}

const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// Write `fig` to `<stem>.png` and `<stem>.svg`; returns both paths.
pub(crate) fn write_figure(fig: &Figure, stem: &Path) -> Result<[PathBuf; 2]> {
    ensure_font();
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    let (w, h) = (fig.panel_width * fig.panels.len().max(1) as u32, fig.height);

    let svg_text = figure_svg(fig).map_err(|e| Error::output(&svg, e))?;
    let mut rgb = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        draw_figure(fig, &root).map_err(|e| Error::output(&png, e))?;
        root.present().map_err(|e| Error::output(&png, e))?;
    }
    let img = image::RgbImage::from_raw(w, h, rgb)
        .ok_or_else(|| Error::output(&png, "bitmap size mismatch"))?;
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .map_err(|e| Error::output(&png, e))?;
    write_atomic(&png, &bytes)?;
    write_atomic(&svg, svg_text.as_bytes())?;
    Ok([png, svg])
}

/// `fig` as SVG text.
pub(crate) fn figure_svg(fig: &Figure) -> Result<String> {
    ensure_font();
    let (w, h) = (fig.panel_width * fig.panels.len().max(1) as u32, fig.height);
    let mut svg_text = String::new();
    {
        let root = SVGBackend::with_string(&mut svg_text, (w, h)).into_drawing_area();
        draw_figure(fig, &root).map_err(|e| Error::output("svg figure", e))?;
        root.present().map_err(|e| Error::output("svg figure", e))?;
    }
    Ok(svg_text)
}

type DrawResult<DB> =
    std::result::Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

fn draw_figure<DB: DrawingBackend>(fig: &Figure, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let areas = root.split_evenly((1, fig.panels.len().max(1)));
    for (panel, area) in fig.panels.iter().zip(areas.iter()) {
        draw_panel(panel, area)?;
    }
    Ok(())
}

fn data_range(panel: &Panel) -> ((f64, f64), (f64, f64)) {
    let mut xr = (f64::INFINITY, f64::NEG_INFINITY);
    let mut yr = (f64::INFINITY, f64::NEG_INFINITY);
    for s in &panel.series {
        for (i, &(x, y)) in s.points.iter().enumerate() {
            if !(x.is_finite() && y.is_finite()) {
                continue;
            }
            let e = s
                .y_err
                .as_ref()
                .and_then(|e| e.get(i))
                .copied()
                .filter(|e| e.is_finite())
                .unwrap_or(0.0);
            xr = (xr.0.min(x), xr.1.max(x));
            yr = (yr.0.min(y - e), yr.1.max(y + e));
        }
    }
    (
        panel.x_range.unwrap_or_else(|| pad(xr, 0.02)),
        panel.y_range.unwrap_or_else(|| pad(yr, 0.05)),
    )
}

fn pad(r: (f64, f64), frac: f64) -> (f64, f64) {
    if !(r.0.is_finite() && r.1.is_finite()) {
        return (0.0, 1.0);
    }
    let span = r.1 - r.0;
    if span <= 0.0 {
        let d = if r.0 == 0.0 { 1.0 } else { 0.1 * r.0.abs() };
        return (r.0 - d, r.1 + d);
    }
    (r.0 - frac * span, r.1 + frac * span)
}

/// Tick label with no trailing zeros (`2000`, `0.25`, `1e-6`).
fn tick(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    if v.abs() >= 1e5 || v.abs() < 1e-3 {
        return format!("{v:.1e}");
    }
    let s = format!("{v:.4}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

fn draw_panel<DB: DrawingBackend>(panel: &Panel, area: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
    let ((x0, x1), (y0, y1)) = data_range(panel);
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 15))
        .light_line_style(RGBColor(240, 240, 240))
        .bold_line_style(RGBColor(215, 215, 215))
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .draw()?;
    for s in &panel.series {
        let color = PALETTE[s.color % PALETTE.len()];
        let inside = |&(x, y): &(f64, f64)| {
            x.is_finite() && y.is_finite() && x >= x0 && x <= x1 && y >= y0 && y <= y1
        };
        let style = color.stroke_width(2);
        // Lines are cut where they leave the axes instead of being pinned to the frame.
        let mut segments: Vec<Vec<(f64, f64)>> = s
            .points
            .split(|p| !inside(p))
            .filter(|seg| !seg.is_empty())
            .map(|seg| seg.to_vec())
            .collect();
        if segments.is_empty() {
            segments.push(Vec::new());
        }
        for seg in &segments[1..] {
            match s.kind {
                SeriesKind::Line | SeriesKind::LinePoints => {
                    chart.draw_series(LineSeries::new(seg.clone(), style))?;
                }
                SeriesKind::Dashed => {
                    chart.draw_series(DashedLineSeries::new(seg.clone(), 8, 5, style))?;
                }
                SeriesKind::Points => {}
            }
        }
        if s.kind == SeriesKind::LinePoints {
            let pts: Vec<(f64, f64)> = segments.iter().flatten().copied().collect();
            chart.draw_series(pts.into_iter().map(|p| Circle::new(p, 4, color.filled())))?;
        }
        let first = segments[0].clone();
        let anno = match s.kind {
            SeriesKind::Line | SeriesKind::LinePoints => {
                chart.draw_series(LineSeries::new(first, style))?
            }
            SeriesKind::Dashed => chart.draw_series(DashedLineSeries::new(first, 8, 5, style))?,
            SeriesKind::Points => {
                let pts: Vec<(f64, f64)> = segments.iter().flatten().copied().collect();
                chart.draw_series(pts.into_iter().map(|p| Circle::new(p, 4, color.filled())))?
            }
        };
        if !s.name.is_empty() {
            anno.label(s.name.as_str()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        }
        if let Some(err) = &s.y_err {
            let bars = s
                .points
                .iter()
                .zip(err)
                .filter(|((x, y), e)| x.is_finite() && y.is_finite() && e.is_finite())
                .map(|(&(x, y), &e)| {
                    ErrorBar::new_vertical(x, y - e, y, y + e, color.stroke_width(1), 6)
                });
            chart.draw_series(bars)?;
        }
    }
    if panel.series.iter().any(|s| !s.name.is_empty()) {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .label_font(("sans-serif", 13))
            .position(SeriesLabelPosition::UpperRight)
            .draw()?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_png_and_svg() {
        let dir = std::env::temp_dir().join(format!("rouleau-plot-{}", std::process::id()));
        let fig = Figure::new(vec![Panel {
            title: "test".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            series: vec![
                Series::line("a", vec![(0.0, 0.0), (1.0, 1.0)], 0),
                Series::line("b", vec![(0.0, 1.0), (1.0, 0.5)], 1)
                    .with_kind(SeriesKind::Points)
                    .with_errors(vec![0.1, 0.2]),
            ],
            ..Default::default()
        }]);
        let [png, svg] = write_figure(&fig, &dir.join("fig")).unwrap();
        let img = image::open(&png).unwrap();
        assert_eq!((img.width(), img.height()), (720, 520));
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.contains("<svg") && text.contains("font-family=\"sans-serif\""));
        std::fs::remove_dir_all(&dir).ok();
    }
}
