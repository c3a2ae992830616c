//! Contrast enhancement and denoising before the threshold (paper, S.I.
//! "Contact zone contour extraction": the raw images were contrast
//! enhanced; DESIGN.md pipeline step 2).
//!
//! - [`subtract_background_plane`]: removes an illumination gradient by a
//!   least-squares plane through a 1-in-16 subsample of the pixels, refitted
//!   once on those at or below the first plane (membranes are bright and
//!   sparse, so the refit sees background only).
//! - [`gaussian_blur`]: separable Gaussian, kernel truncated at 3σ, edges
//!   clamped. Written here rather than taken from `imageproc` because it runs
//!   in place on the page's `Vec<f32>` (no `ImageBuffer` copies) and sits in
//!   the hot path of the 3 ms budget.
//! - [`Stretch`]: linear contrast stretch between two percentiles (from a
//!   4096-bin histogram of a 1-in-4 subsample) onto 0..=65535, the scale of
//!   the 16-bit Otsu.

use super::raster::Gray;

/// Subtract the least-squares plane a + b·x + c·y fitted to the background.
pub fn subtract_background_plane(img: &mut Gray) {
    if img.width < 2 || img.height < 2 {
        return;
    }
    let Some(first) = fit_plane(img, None) else {
        return;
    };
    let plane = fit_plane(img, Some(first)).unwrap_or(first);
    let [a, b, c] = plane;
    for y in 0..img.height {
        let row = &mut img.data[y * img.width..(y + 1) * img.width];
        let base = a + c * y as f64;
        for (x, v) in row.iter_mut().enumerate() {
            *v -= (base + b * x as f64) as f32;
        }
    }
}

/// Subsampling stride (both axes) of the background fit: a plane has three
/// parameters, and every 4th pixel of every 4th row is plenty.
const PLANE_STRIDE: usize = 4;

/// Plane through the (subsampled) pixels, or (with `below`) through those at
/// or below that plane. Branch-free weights: the below/above test is a coin
/// toss on noisy background and would defeat branch prediction.
fn fit_plane(img: &Gray, below: Option<[f64; 3]>) -> Option<[f64; 3]> {
    let mut m = nalgebra::Matrix3::<f64>::zeros();
    let mut r = nalgebra::Vector3::<f64>::zeros();
    let [a, b, c] = below.unwrap_or([f64::INFINITY, 0.0, 0.0]);
    for y in (0..img.height).step_by(PLANE_STRIDE) {
        let row = &img.data[y * img.width..(y + 1) * img.width];
        let yf = y as f64;
        let (mut n, mut sx, mut sxx, mut sv, mut sxv) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for x in (0..img.width).step_by(PLANE_STRIDE) {
            let v = row[x] as f64;
            let xf = x as f64;
            let limit = if below.is_some() {
                a + b * xf + c * yf
            } else {
                f64::INFINITY
            };
            let w = ((v <= limit) & v.is_finite()) as u8 as f64;
            let v = if v.is_finite() { v } else { 0.0 };
            n += w;
            sx += w * xf;
            sxx += w * xf * xf;
            sv += w * v;
            sxv += w * xf * v;
        }
        m[(0, 0)] += n;
        m[(0, 1)] += sx;
        m[(0, 2)] += n * yf;
        m[(1, 1)] += sxx;
        m[(1, 2)] += sx * yf;
        m[(2, 2)] += n * yf * yf;
        r[0] += sv;
        r[1] += sxv;
        r[2] += sv * yf;
    }
    m[(1, 0)] = m[(0, 1)];
    m[(2, 0)] = m[(0, 2)];
    m[(2, 1)] = m[(1, 2)];
    let s = m.lu().solve(&r)?;
    s.iter().all(|v| v.is_finite()).then(|| [s[0], s[1], s[2]])
}

/// [`subtract_background_plane`] then [`gaussian_blur`] of `page`, without
/// copying the page first: the plane is subtracted as the horizontal pass
/// reads each row. The same numbers as the two calls on a copy.
pub fn plane_free_blur(page: &Gray, sigma_px: f64) -> Gray {
    let plane = if page.width < 2 || page.height < 2 {
        None
    } else {
        fit_plane(page, None).map(|first| fit_plane(page, Some(first)).unwrap_or(first))
    };
    let (w, h) = (page.width, page.height);
    let fill = |y: usize, out: &mut [f32]| {
        let row = &page.data[y * w..(y + 1) * w];
        match plane {
            Some([a, b, c]) => {
                let base = a + c * y as f64;
                for (x, (o, &v)) in out.iter_mut().zip(row).enumerate() {
                    *o = v - (base + b * x as f64) as f32;
                }
            }
            None => out.copy_from_slice(row),
        }
    };
    let mut out = Gray::zeros(w, h);
    if !(sigma_px > 0.0) || page.data.is_empty() {
        for y in 0..h {
            fill(y, &mut out.data[y * w..(y + 1) * w]);
        }
        return out;
    }
    let kernel = gaussian_kernel(sigma_px);
    let tmp = horizontal_pass(w, h, &kernel, fill);
    vertical_pass(&tmp, &mut out.data, w, h, &kernel);
    out
}

/// Blur `img` with a Gaussian of standard deviation `sigma_px` (no-op for σ ≤ 0).
pub fn gaussian_blur(img: &mut Gray, sigma_px: f64) {
    if !(sigma_px > 0.0) || img.data.is_empty() {
        return;
    }
    let (w, h) = (img.width, img.height);
    let kernel = gaussian_kernel(sigma_px);
    let tmp = horizontal_pass(w, h, &kernel, |y, out| {
        out.copy_from_slice(&img.data[y * w..(y + 1) * w])
    });
    vertical_pass(&tmp, &mut img.data, w, h, &kernel);
}

/// Normalised Gaussian kernel of standard deviation `sigma_px`, truncated at 3σ.
fn gaussian_kernel(sigma_px: f64) -> Vec<f32> {
    let r = (3.0 * sigma_px).ceil() as usize;
    let k: Vec<f64> = (0..=2 * r)
        .map(|i| {
            let d = i as f64 - r as f64;
            (-0.5 * d * d / (sigma_px * sigma_px)).exp()
        })
        .collect();
    let sum: f64 = k.iter().sum();
    k.iter().map(|v| (v / sum) as f32).collect()
}

/// Horizontal pass of the blur into a new buffer; `fill(y, row)` writes
/// row `y` of the input, rows are padded by clamping.
fn horizontal_pass(
    w: usize,
    h: usize,
    kernel: &[f32],
    mut fill: impl FnMut(usize, &mut [f32]),
) -> Vec<f32> {
    let r = (kernel.len() - 1) / 2;
    let mut tmp = vec![0f32; w * h];
    let mut padded = vec![0f32; w + 2 * r];
    for y in 0..h {
        fill(y, &mut padded[r..r + w]);
        let (first, last) = (padded[r], padded[r + w - 1]);
        padded[..r].fill(first);
        padded[r + w..].fill(last);
        let out = &mut tmp[y * w..(y + 1) * w];
        // The kernel is symmetric: pair the taps (half the multiplies).
        for (o, &p) in out.iter_mut().zip(&padded[r..r + w]) {
            *o = kernel[r] * p;
        }
        for j in 1..=r {
            let (left, right) = (&padded[r - j..r - j + w], &padded[r + j..r + j + w]);
            for ((o, &a), &b) in out.iter_mut().zip(left).zip(right) {
                *o += kernel[r + j] * (a + b);
            }
        }
    }
    tmp
}

/// Vertical pass from `tmp` into `out`: whole rows at a time so the inner
/// loop vectorises, edges clamped, symmetric taps paired.
fn vertical_pass(tmp: &[f32], out: &mut [f32], w: usize, h: usize, kernel: &[f32]) {
    let r = (kernel.len() - 1) / 2;
    for y in 0..h {
        let row = &mut out[y * w..(y + 1) * w];
        let src = |d: i64| {
            let s = (y as i64 + d).clamp(0, h as i64 - 1) as usize;
            &tmp[s * w..(s + 1) * w]
        };
        for (o, &p) in row.iter_mut().zip(src(0)) {
            *o = kernel[r] * p;
        }
        for j in 1..=r {
            let (up, down) = (src(-(j as i64)), src(j as i64));
            for ((o, &a), &b) in row.iter_mut().zip(up).zip(down) {
                *o += kernel[r + j] * (a + b);
            }
        }
    }
}

/// A linear contrast stretch onto the 16-bit range: `v ↦ clamp((v − lo)·k, 0, 65535)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stretch {
    /// Intensity mapped to 0.
    pub lo: f32,
    /// Scale (65535 / (hi − lo)).
    pub k: f32,
}

impl Stretch {
    /// The stretch putting the `lo_pct` percentile at 0 and the `hi_pct`
    /// percentile at 65535, percentiles from a 4096-bin histogram of every
    /// other pixel of every other row. `None` for a constant image.
    pub fn of(img: &Gray, lo_pct: f64, hi_pct: f64) -> Option<Stretch> {
        // The subsample, read in place (no copy of it), row by row.
        let (w, h) = (img.width, img.height);
        let rows = || {
            (0..h)
                .step_by(2)
                .map(move |y| &img.data[y * w..(y + 1) * w])
        };
        let (mut min, mut max, mut count) = (f32::INFINITY, f32::NEG_INFINITY, 0usize);
        for row in rows() {
            for &v in row.iter().step_by(2) {
                if v.is_finite() {
                    min = min.min(v);
                    max = max.max(v);
                    count += 1;
                }
            }
        }
        if !(max > min) {
            return None;
        }
        const BINS: usize = 4096;
        let scale = (BINS - 1) as f32 / (max - min);
        let mut hist = [0usize; BINS];
        for row in rows() {
            for &v in row.iter().step_by(2) {
                if v.is_finite() {
                    hist[((v - min) * scale) as usize] += 1;
                }
            }
        }
        let at = |pct: f64| -> f32 {
            let target = (pct / 100.0 * count as f64) as usize;
            let mut acc = 0;
            for (i, &c) in hist.iter().enumerate() {
                acc += c;
                if acc > target {
                    return min + i as f32 / scale;
                }
            }
            max
        };
        let (lo, mut hi) = (at(lo_pct), at(hi_pct) + 1.0 / scale);
        if !(hi > lo) {
            hi = max;
        }
        (hi > lo).then(|| Stretch {
            lo,
            k: 65535.0 / (hi - lo),
        })
    }

    /// The stretched value of `v` (non-finite values map to 0).
    #[inline]
    pub fn apply(&self, v: f32) -> u16 {
        if v.is_finite() {
            ((v - self.lo) * self.k).clamp(0.0, 65535.0) as u16
        } else {
            0
        }
    }
}

/// Stretch linearly so the `lo_pct` percentile maps to 0 and the `hi_pct`
/// percentile to 65535 (clamped). Returns `None` for a constant image.
pub fn stretch_to_u16(img: &Gray, lo_pct: f64, hi_pct: f64) -> Option<Vec<u16>> {
    let s = Stretch::of(img, lo_pct, hi_pct)?;
    Some(img.data.iter().map(|&v| s.apply(v)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plane_is_removed_exactly() {
        let mut g = Gray::zeros(30, 20);
        for y in 0..20 {
            for x in 0..30 {
                g.data[y * 30 + x] = 100.0 + 2.0 * x as f32 - 1.5 * y as f32;
            }
        }
        subtract_background_plane(&mut g);
        assert!(g.data.iter().all(|v| v.abs() < 1e-2), "{:?}", g.range());
    }

    #[test]
    fn plane_free_blur_equals_plane_then_blur_on_a_copy() {
        // A tilted background, bright lines and hash noise, on odd sizes.
        let (w, h) = (37, 23);
        let mut g = Gray::zeros(w, h);
        for (i, v) in g.data.iter_mut().enumerate() {
            let (x, y) = ((i % w) as f32, (i / w) as f32);
            let noise = ((i as u64 * 2_654_435_761) % 1000) as f32 / 100.0;
            let line = if (x - 0.7 * y - 5.0).abs() < 1.5 {
                80.0
            } else {
                0.0
            };
            *v = 200.0 + 1.3 * x - 0.8 * y + line + noise;
        }
        for sigma in [0.0, 1.0, 1.7] {
            let mut reference = g.clone();
            subtract_background_plane(&mut reference);
            gaussian_blur(&mut reference, sigma);
            assert_eq!(plane_free_blur(&g, sigma), reference, "sigma {sigma}");
        }
    }

    #[test]
    fn blur_keeps_mass_and_spreads_a_point_like_a_gaussian() {
        let mut g = Gray::zeros(41, 41);
        g.data[20 * 41 + 20] = 1.0;
        gaussian_blur(&mut g, 2.0);
        let sum: f32 = g.data.iter().sum();
        assert!((sum - 1.0).abs() < 1e-4);
        // Second moment along x equals σ² (truncation at 3σ removes < 1%).
        let var: f32 = (0..41)
            .flat_map(|y| (0..41).map(move |x| (x, y)))
            .map(|(x, y)| g.at(x, y) * (x as f32 - 20.0).powi(2))
            .sum();
        assert!((var - 4.0).abs() < 0.15, "var {var}");
    }

    #[test]
    fn stretch_maps_percentiles_and_rejects_constant() {
        let mut g = Gray::zeros(100, 1);
        for (i, v) in g.data.iter_mut().enumerate() {
            *v = i as f32;
        }
        let s = stretch_to_u16(&g, 0.0, 100.0).unwrap();
        assert_eq!(s[0], 0);
        assert!(s[99] > 65000);
        assert!(stretch_to_u16(&Gray::zeros(5, 5), 1.0, 99.0).is_none());
    }
}
