//! Square pixels from non-square ones (x–z side views, anisotropic scans):
//! the coarser axis is resampled by linear interpolation onto the finer
//! axis' pixel size, so no measured detail is thrown away and lengths keep
//! one scale. Sample centres map as `src = (dst + ½)·(new/old) − ½`,
//! clamped at the edges (the usual pixel-centre convention).

use super::pixel_size::short;
use crate::raster::Gray;

/// Aspect ratios beyond this are refused rather than stretched.
pub(crate) const MAX_ASPECT: f64 = 20.0;

/// Resample `g` (pixel `x_um` wide, `y_um` high) to square pixels of
/// `min(x_um, y_um)`. Returns the image, its pixel size and what was done.
pub(crate) fn to_square(g: &Gray, x_um: f64, y_um: f64) -> Result<(Gray, f64, String), String> {
    let ratio = x_um.max(y_um) / x_um.min(y_um);
    if !(ratio.is_finite() && ratio <= MAX_ASPECT) {
        return Err(format!(
            "pixels of {} x {} µm are too far from square to resample (more than {MAX_ASPECT}:1)",
            short(x_um),
            short(y_um)
        ));
    }
    let p = x_um.min(y_um);
    let w = ((g.width as f64 * x_um / p).round() as usize).max(1);
    let h = ((g.height as f64 * y_um / p).round() as usize).max(1);
    if w.saturating_mul(h) > super::source::MAX_PLANE_PIXELS {
        return Err(format!("resampled picture of {w} x {h} pixels refused"));
    }
    let coord = |d: usize, scale: f64, n: usize| {
        let s = ((d as f64 + 0.5) * scale - 0.5).clamp(0.0, (n - 1) as f64);
        let i = (s.floor() as usize).min(n.saturating_sub(2));
        (i, s - i as f64)
    };
    let (sx, sy) = (p / x_um, p / y_um);
    let mut out = Gray::zeros(w, h);
    for y in 0..h {
        let (y0, fy) = coord(y, sy, g.height);
        let y1 = (y0 + 1).min(g.height - 1);
        for x in 0..w {
            let (x0, fx) = coord(x, sx, g.width);
            let x1 = (x0 + 1).min(g.width - 1);
            let top = g.at(x0, y0) as f64 * (1.0 - fx) + g.at(x1, y0) as f64 * fx;
            let bottom = g.at(x0, y1) as f64 * (1.0 - fx) + g.at(x1, y1) as f64 * fx;
            out.data[y * w + x] = (top * (1.0 - fy) + bottom * fy) as f32;
        }
    }
    let note = format!(
        "non-square pixels ({} x {} µm) resampled to {} µm squares ({} x {} px)",
        short(x_um),
        short(y_um),
        short(p),
        w,
        h
    );
    Ok((out, p, note))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_linear_ramp_stays_linear_in_microns() {
        // Value = position in µm along y; pixels 0.1 x 0.3 µm.
        let (w, h) = (4, 10);
        let mut g = Gray::zeros(w, h);
        for y in 0..h {
            for x in 0..w {
                g.data[y * w + x] = (y as f32 + 0.5) * 0.3;
            }
        }
        let (s, p, note) = to_square(&g, 0.1, 0.3).unwrap();
        assert!((p - 0.1).abs() < 1e-12 && note.contains("0.1 x 0.3"));
        assert_eq!((s.width, s.height), (4, 30));
        // Away from the clamped edges, each new row's value is its centre in µm.
        for y in 2..28 {
            let want = (y as f64 + 0.5) * 0.1;
            assert!(
                (s.at(1, y) as f64 - want).abs() < 1e-5,
                "row {y}: {}",
                s.at(1, y)
            );
        }
        assert!(to_square(&g, 0.1, 3.0).unwrap_err().contains("too far"));
    }
}
