//! Membranes of a top view: bright thin lines, found as ridges.
//!
//! Ridge strength R = max(0, −λ_min) of the Hessian of the smoothed page
//! (central differences; λ_min the most negative eigenvalue), the
//! curvature across a bright line (Steger, IEEE PAMI 20, 113, 1998, as a
//! detector without the sub-pixel step). Flat glow inside a cell and the
//! glow's soft edge have little curvature; a membrane, at any brightness,
//! has a strong one. The threshold is in units of the noise: R at a pixel
//! is divided by the local noise σ (the page's noise model at that level)
//! times the RMS ridge strength of unit white noise after the same
//! smoothing, and membranes are followed by hysteresis — pixels above
//! `ridge_low` 8-connected to pixels above `ridge_high` (Canny's rule).
//! Specks under 1 µm² are removed and one-pixel breaks closed (3 × 3
//! closing, `imageproc`), so a faint stretch of a ring does not open a
//! cell's inside into the gaps.

use super::prepare::Prepared;
use super::settings::MaiSettings;
use crate::analysis::mask_clean::remove_small_components;
use crate::raster::{Gray, Mask, NEIGHBOURS_8};

/// R = max(0, −λ_min(Hessian)) of `s` (0 on the one-pixel frame).
pub(crate) fn ridge_strength(s: &Gray) -> Gray {
    let (w, h) = (s.width, s.height);
    let mut r = Gray::zeros(w, h);
    if w < 3 || h < 3 {
        return r;
    }
    let d = &s.data;
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let i = y * w + x;
            let dxx = d[i - 1] - 2.0 * d[i] + d[i + 1];
            let dyy = d[i - w] - 2.0 * d[i] + d[i + w];
            let dxy = 0.25 * (d[i + w + 1] - d[i + w - 1] - d[i - w + 1] + d[i - w - 1]);
            let half = 0.5 * (dxx - dyy);
            let lmin = 0.5 * (dxx + dyy) - (half * half + dxy * dxy).sqrt();
            r.data[i] = (-lmin).max(0.0);
        }
    }
    r
}

/// The membrane mask of a prepared page.
pub(crate) fn membrane_mask(p: &Prepared, s: &MaiSettings) -> Mask {
    let r = ridge_strength(&p.smooth);
    let (w, h) = (r.width, r.height);
    let scale: Vec<f32> = (0..w * h)
        .map(|i| (p.ridge_unit * p.sigma_at(i)) as f32)
        .collect();
    let (hi, lo) = (s.ridge_high as f32, s.ridge_low as f32);
    // Near the crest only: R at least CREST_FRACTION of the largest R within
    // one pixel, so a membrane is about 1.3σ wide whatever its brightness.
    let mut near_crest = vec![false; w * h];
    for y in 1..h.saturating_sub(1) {
        for x in 1..w - 1 {
            let i = y * w + x;
            let m = [
                i - w - 1,
                i - w,
                i - w + 1,
                i - 1,
                i + 1,
                i + w - 1,
                i + w,
                i + w + 1,
            ]
            .iter()
            .fold(r.data[i], |m, &j| m.max(r.data[j]));
            near_crest[i] = r.data[i] >= CREST_FRACTION * m;
        }
    }
    let mut mask = Mask::new(w, h);
    let mut stack = Vec::new();
    for i in 0..w * h {
        if mask.data[i] == 0 && near_crest[i] && r.data[i] > hi * scale[i] {
            mask.data[i] = 1;
            stack.push(i);
            while let Some(j) = stack.pop() {
                let (x, y) = ((j % w) as i64, (j / w) as i64);
                for (dx, dy) in NEIGHBOURS_8 {
                    let (nx, ny) = (x + dx, y + dy);
                    if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                        continue;
                    }
                    let k = ny as usize * w + nx as usize;
                    if mask.data[k] == 0 && near_crest[k] && r.data[k] > lo * scale[k] {
                        mask.data[k] = 1;
                        stack.push(k);
                    }
                }
            }
        }
    }
    let speck = (1.0 / (p.pixel_um * p.pixel_um)).round().max(4.0) as usize;
    remove_small_components(&mut mask, speck);
    mask
}

/// Fraction of the neighbourhood's largest ridge strength a membrane pixel keeps.
const CREST_FRACTION: f32 = 0.4;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_is_a_ridge_and_a_plateau_is_not() {
        // A vertical Gaussian line (σ 1.2 px) at x = 20 and a smooth step at x = 45.
        let (w, h) = (64, 16);
        let mut g = Gray::zeros(w, h);
        for y in 0..h {
            for x in 0..w {
                let line = 100.0 * (-0.5 * ((x as f32 - 20.0) / 1.2).powi(2)).exp();
                let step = 30.0 / (1.0 + (-(x as f32 - 45.0) / 2.0).exp());
                g.data[y * w + x] = line + step;
            }
        }
        let r = ridge_strength(&g);
        let at = |x: usize| r.at(x, 8);
        assert!(at(20) > 40.0, "{}", at(20));
        // The step's bright side bends down a little; far weaker than the line.
        assert!((30..64).all(|x| at(x) < 0.1 * at(20)));
        // Across a line the strength is its second difference at the crest.
        let want = 100.0 * (2.0 - 2.0 * (-0.5f32 / 1.44).exp());
        assert!((at(20) - want).abs() < 0.01 * want, "{} vs {want}", at(20));
    }
}
