//! A page made ready for segmentation and contact profiles: background
//! removed, smoothed at two scales, with a noise model.
//!
//! - **Background**: the 5th percentile of each tile of
//!   `background_tile_um` (gaps between cells and dim cell centres fall
//!   in every tile of a sedimented field), interpolated bilinearly between
//!   the tiles' centres, subtracted.
//! - **Noise**: photon and read noise make the variance linear in the
//!   signal, σ²(I) = a + b·I. Each pixel's noise sample is the Immerkær
//!   residual (Immerkær, CVIU 64, 300, 1996: the 3 × 3 kernel
//!   [1 −2 1; −2 4 −2; 1 −2 1] / 6 cancels planes and has unit gain on
//!   white noise); its spread (1.4826 × median |r|) is taken in 12 bins of
//!   the smoothed level over the darker half of the pixels (membranes,
//!   whose curvature the kernel also sees, stay out) and a + b·I fitted by
//!   least squares (b ≥ 0).
//! - **Smoothing**: `smooth_sigma_um` for membrane detection,
//!   `profile_sigma_um` (the criterion's) for the contact profiles.
//! - **Calibration**: the ridge measure and the profile samples are
//!   applied once to a seeded unit white-noise image, so thresholds are in
//!   units of the noise they would see, whatever the smoothing.

use super::criterion::ContactCriterion;
use super::settings::MaiSettings;
use crate::analysis::enhance::gaussian_blur;
use crate::raster::Gray;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// σ²(I) = a + b·I, I in the page's units before background removal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct NoiseModel {
    /// Variance at zero signal.
    pub(crate) a: f64,
    /// Variance per unit of signal.
    pub(crate) b: f64,
}

impl NoiseModel {
    /// Noise standard deviation at level `level`.
    pub(crate) fn sigma(&self, level: f64) -> f64 {
        (self.a + self.b * level.max(0.0)).max(1e-12).sqrt()
    }
}

/// What the detectors need of one page.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Prepared {
    /// Background map (page units).
    pub(crate) background: Gray,
    /// Background-free page smoothed by `smooth_sigma_um`.
    pub(crate) smooth: Gray,
    /// Background-free page smoothed by `profile_sigma_um`.
    pub(crate) profile: Gray,
    /// Noise model.
    pub(crate) noise: NoiseModel,
    /// The ridge strength (see `ridge`) of unit white noise after the
    /// segmentation smoothing: its root mean square.
    pub(crate) ridge_unit: f64,
    /// Standard deviation of one profile sample (see `contacts`) on unit
    /// white noise after the profile smoothing.
    pub(crate) profile_unit: f64,
    /// Smoothing σ of `smooth` (pixels).
    pub(crate) smooth_sigma_px: f64,
    /// Pixel size (µm).
    pub(crate) pixel_um: f64,
}

impl Prepared {
    /// Noise σ at pixel `i` of the original page.
    pub(crate) fn sigma_at(&self, i: usize) -> f64 {
        self.noise
            .sigma(self.smooth.data[i] as f64 + self.background.data[i] as f64)
    }
}

/// Prepare `page` (pixel size `pixel_um`).
pub(crate) fn prepare(page: &Gray, pixel_um: f64, s: &MaiSettings) -> Prepared {
    let background = background_map(
        page,
        (s.background_tile_um / pixel_um).round().max(8.0) as usize,
    );
    let mut free = page.clone();
    for (v, b) in free.data.iter_mut().zip(&background.data) {
        *v -= b;
    }
    let smooth_sigma_px = s.smooth_sigma_um / pixel_um;
    let mut smooth = free.clone();
    gaussian_blur(&mut smooth, smooth_sigma_px);
    let mut profile = free;
    gaussian_blur(&mut profile, s.criterion.profile_sigma_um / pixel_um);
    let noise = noise_model(page, &smooth, &background);
    let (ridge_unit, profile_unit) = calibrate(smooth_sigma_px, &s.criterion, pixel_um);
    Prepared {
        background,
        smooth,
        profile,
        noise,
        ridge_unit,
        profile_unit,
        smooth_sigma_px,
        pixel_um,
    }
}

/// The 5th percentile of `tile`-pixel tiles, bilinear between tile centres.
fn background_map(page: &Gray, tile: usize) -> Gray {
    let (w, h) = (page.width, page.height);
    let (tx, ty) = (w.div_ceil(tile).max(1), h.div_ceil(tile).max(1));
    let mut level = vec![0.0f32; tx * ty];
    let mut buf = Vec::with_capacity(tile * tile);
    for j in 0..ty {
        for i in 0..tx {
            buf.clear();
            for y in j * tile..((j + 1) * tile).min(h) {
                buf.extend(
                    page.data[y * w + i * tile..y * w + ((i + 1) * tile).min(w)]
                        .iter()
                        .copied()
                        .filter(|v| v.is_finite()),
                );
            }
            level[j * tx + i] = if buf.is_empty() {
                0.0
            } else {
                let k = buf.len() / 20;
                *buf.select_nth_unstable_by(k, f32::total_cmp).1
            };
        }
    }
    let mut out = Gray::zeros(w, h);
    // Tile centres at (i + ½)·tile − ½ in pixel coordinates; clamped beyond the outer centres.
    let axis = |v: usize, n: usize| {
        let c = (v as f64 + 0.5) / tile as f64 - 0.5;
        let c = c.clamp(0.0, (n - 1) as f64);
        let i0 = (c.floor() as usize).min(n - 1);
        let i1 = (i0 + 1).min(n - 1);
        (i0, i1, (c - i0 as f64) as f32)
    };
    for y in 0..h {
        let (j0, j1, fy) = axis(y, ty);
        for x in 0..w {
            let (i0, i1, fx) = axis(x, tx);
            let a = level[j0 * tx + i0] * (1.0 - fx) + level[j0 * tx + i1] * fx;
            let b = level[j1 * tx + i0] * (1.0 - fx) + level[j1 * tx + i1] * fx;
            out.data[y * w + x] = a * (1.0 - fy) + b * fy;
        }
    }
    out
}

/// Fit σ² = a + b·I on the darker half of the page (see the module header).
fn noise_model(page: &Gray, smooth: &Gray, background: &Gray) -> NoiseModel {
    let (w, h) = (page.width, page.height);
    if w < 3 || h < 3 {
        return NoiseModel { a: 1.0, b: 0.0 };
    }
    let d = &page.data;
    let mut samples: Vec<(f32, f32)> = Vec::with_capacity((w - 2) * (h - 2));
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let i = y * w + x;
            let r = (d[i - w - 1] + d[i - w + 1] + d[i + w - 1] + d[i + w + 1]
                - 2.0 * (d[i - w] + d[i + w] + d[i - 1] + d[i + 1])
                + 4.0 * d[i])
                / 6.0;
            let level = smooth.data[i] + background.data[i];
            if r.is_finite() && level.is_finite() {
                samples.push((level, r.abs()));
            }
        }
    }
    if samples.len() < 200 {
        return NoiseModel { a: 1.0, b: 0.0 };
    }
    samples.sort_by(|p, q| p.0.total_cmp(&q.0));
    let half = &samples[..samples.len() / 2];
    let bins = 12;
    let mut pts: Vec<(f64, f64)> = Vec::with_capacity(bins);
    for k in 0..bins {
        let part = &half[k * half.len() / bins..(k + 1) * half.len() / bins];
        if part.is_empty() {
            continue;
        }
        let mut r: Vec<f32> = part.iter().map(|s| s.1).collect();
        let m = r.len() / 2;
        let med = *r.select_nth_unstable_by(m, f32::total_cmp).1 as f64;
        let level = part.iter().map(|s| s.0 as f64).sum::<f64>() / part.len() as f64;
        pts.push((level, (1.4826 * med).powi(2)));
    }
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let b = if sxx > 0.0 { (sxy / sxx).max(0.0) } else { 0.0 };
    let a = (my - b * mx).max(0.05 * my).max(1e-6);
    NoiseModel { a, b }
}

/// Side of the white-noise calibration image.
const CALIBRATION_PX: usize = 128;

/// RMS ridge strength and profile-sample σ of unit white noise.
fn calibrate(smooth_sigma_px: f64, c: &ContactCriterion, pixel_um: f64) -> (f64, f64) {
    let n = CALIBRATION_PX;
    let mut rng = ChaCha8Rng::seed_from_u64(0x5eed);
    let normal = Normal::new(0.0, 1.0).expect("unit normal");
    let mut g = Gray::zeros(n, n);
    for v in g.data.iter_mut() {
        *v = normal.sample(&mut rng) as f32;
    }
    let mut s = g.clone();
    gaussian_blur(&mut s, smooth_sigma_px);
    let r = super::ridge::ridge_strength(&s);
    let (mut sum, mut count) = (0.0f64, 0usize);
    for y in 8..n - 8 {
        for x in 8..n - 8 {
            sum += (r.data[y * n + x] as f64).powi(2);
            count += 1;
        }
    }
    let ridge_unit = (sum / count.max(1) as f64).sqrt().max(1e-9);
    let mut p = g;
    gaussian_blur(&mut p, c.profile_sigma_um / pixel_um);
    let vals: Vec<f64> = (0..2000)
        .map(|k| {
            let t = k as f64 * 2.399_963;
            let centre = [
                16.0 + (k % 48) as f64 * 2.0 + 0.37 * t.sin(),
                16.0 + (k / 48) as f64 * 2.0 + 0.37 * t.cos(),
            ];
            super::contacts::profile_sample(&p, centre, [t.cos(), t.sin()])
        })
        .collect();
    let m = vals.iter().sum::<f64>() / vals.len() as f64;
    let var = vals.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (vals.len() - 1) as f64;
    (ridge_unit, var.sqrt().max(1e-9))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_model_recovers_poisson_like_variance() {
        // σ² = 4 + 0.5·I on a smooth ramp from 10 to 200.
        let (w, h) = (200, 200);
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let normal = Normal::new(0.0, 1.0).unwrap();
        let mut g = Gray::zeros(w, h);
        for y in 0..h {
            for x in 0..w {
                let level = 10.0 + 190.0 * x as f64 / w as f64;
                let sd = (4.0 + 0.5 * level).sqrt();
                g.data[y * w + x] = (level + sd * normal.sample(&mut rng)) as f32;
            }
        }
        let mut s = g.clone();
        gaussian_blur(&mut s, 2.0);
        let m = noise_model(&g, &s, &Gray::zeros(w, h));
        assert!(
            (m.sigma(20.0) / (14.0f64).sqrt() - 1.0).abs() < 0.08,
            "{m:?}"
        );
        assert!(
            (m.sigma(100.0) / (54.0f64).sqrt() - 1.0).abs() < 0.08,
            "{m:?}"
        );
    }

    #[test]
    fn background_follows_a_gradient_under_sparse_lines() {
        let (w, h) = (240, 240);
        let mut g = Gray::zeros(w, h);
        for y in 0..h {
            for x in 0..w {
                let bg = 100.0 + 0.2 * x as f32;
                let line = if x % 30 == 0 { 500.0 } else { 0.0 };
                g.data[y * w + x] = bg + line;
            }
        }
        let b = background_map(&g, 48);
        for &(x, y) in &[(24usize, 24usize), (120, 120), (215, 200)] {
            let want = 100.0 + 0.2 * x as f32;
            assert!(
                (b.at(x, y) - want).abs() < 6.0,
                "{x},{y}: {} vs {want}",
                b.at(x, y)
            );
        }
    }
}
