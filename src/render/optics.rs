//! Image formation: membranes as thin lines blurred by a Gaussian point
//! spread function, splatted analytically (no supersampled canvas).
//!
//! Each closed outline is resampled at an arclength step ≤ σ/3 (and ≤ half a
//! pixel); each sample deposits its share of the line's photons as a
//! normalised 2D Gaussian on the pixels within 4σ. The Gaussian's variance
//!   σ² = σ_psf² + w_line²/12 + p²/12
//! adds the PSF, the membrane's width (a box of width w_line) and the pixel's
//! own box integration, each by its second moment — the anti-aliasing a
//! supersampled canvas would give, at a fraction of the cost. A membrane's
//! in-focus peak (photons per pixel at the line's centre) is
//! `membrane_photons`; where two membranes lie within the PSF of each other
//! (the shared interface of two cells) their photons add, as in real
//! confocal sections.
//!
//! Defocus (z-stacks, page at distance z from the focal plane of the cells):
//! the PSF widens as σ(z) = σ₀ √(1 + (z/z_R)²) and the membrane's photons per
//! length fall as 1 / (1 + (z/z_R)²) (optical sectioning), with z_R =
//! `axial_scale_um`. The cells themselves are 2D: the same outline on every page.

use serde::{Deserialize, Serialize};

/// Optical parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Optics {
    /// Lateral PSF standard deviation σ (µm).
    pub psf_sigma_um: f64,
    /// Membrane line width in the object (µm; stained membrane thickness).
    pub line_width_um: f64,
    /// Axial scale z_R of the defocus law (µm).
    pub axial_scale_um: f64,
    /// Peak photons per pixel at the centre of one in-focus membrane.
    pub membrane_photons: f64,
}

impl Default for Optics {
    fn default() -> Self {
        Optics {
            psf_sigma_um: 0.22,
            line_width_um: 0.1,
            axial_scale_um: 0.6,
            membrane_photons: 60.0,
        }
    }
}

impl Optics {
    /// Reject non-physical values.
    pub fn validate(&self) -> crate::Result<()> {
        use crate::error::Error;
        if !(self.psf_sigma_um.is_finite() && self.psf_sigma_um > 0.0 && self.psf_sigma_um <= 5.0) {
            return Err(Error::invalid(
                "--psf-um",
                self.psf_sigma_um,
                "PSF σ must be in (0, 5] µm",
            ));
        }
        if !(self.line_width_um.is_finite() && self.line_width_um >= 0.0) {
            return Err(Error::invalid(
                "--line-width-um",
                self.line_width_um,
                "must be ≥ 0",
            ));
        }
        if !(self.axial_scale_um.is_finite() && self.axial_scale_um > 0.0) {
            return Err(Error::invalid(
                "axial_scale_um",
                self.axial_scale_um,
                "must be > 0",
            ));
        }
        if !(self.membrane_photons.is_finite() && self.membrane_photons > 0.0) {
            return Err(Error::invalid(
                "--photons",
                self.membrane_photons,
                "must be > 0",
            ));
        }
        Ok(())
    }

    /// Effective Gaussian σ in pixels at defocus `z_um` for pixel size `pixel_um`.
    pub(crate) fn sigma_px(&self, pixel_um: f64, z_um: f64) -> f64 {
        let widen = 1.0 + (z_um / self.axial_scale_um).powi(2);
        let s2 = self.psf_sigma_um.powi(2) * widen
            + self.line_width_um.powi(2) / 12.0
            + pixel_um.powi(2) / 12.0;
        s2.sqrt() / pixel_um
    }

    /// Photons per pixel-length of membrane at defocus `z_um`.
    pub fn line_density_px(&self, pixel_um: f64, z_um: f64) -> f64 {
        let in_focus = self.sigma_px(pixel_um, 0.0);
        let loss = 1.0 / (1.0 + (z_um / self.axial_scale_um).powi(2));
        self.membrane_photons * (2.0 * std::f64::consts::PI).sqrt() * in_focus * loss
    }
}

/// A small bright blob (debris): a filled disc, approximated by a Gaussian of
/// σ² = r²/4 (the disc's second moment) convolved with the PSF.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Blob {
    /// Centre (µm, image frame: x right, y down).
    pub(crate) centre_um: [f64; 2],
    /// Radius (µm).
    pub(crate) radius_um: f64,
    /// Peak photons per pixel in focus.
    pub(crate) photons: f64,
}

/// A grayscale canvas of expected photon counts.
#[derive(Debug, Clone, PartialEq)]
pub struct Canvas {
    /// Width (columns).
    pub(crate) width: usize,
    /// Height (rows).
    pub(crate) height: usize,
    /// Row-major values.
    pub data: Vec<f32>,
}

impl Canvas {
    /// A zero canvas.
    pub(crate) fn new(width: usize, height: usize) -> Self {
        Canvas {
            width,
            height,
            data: vec![0.0; width * height],
        }
    }

    /// Add a normalised 2D Gaussian of total `weight` centred at (x, y) pixels.
    pub(crate) fn splat(&mut self, x: f64, y: f64, sigma: f64, weight: f64) {
        let r = 4.0 * sigma;
        let (Some((c0, c1)), Some((r0, r1))) = (
            range_within(x - r, x + r, self.width),
            range_within(y - r, y + r, self.height),
        ) else {
            return;
        };
        let inv = 1.0 / (2.0 * sigma * sigma);
        let norm = weight / (2.0 * std::f64::consts::PI * sigma * sigma);
        let nx = c1 - c0 + 1;
        let gx: Vec<f32> = (c0..=c1)
            .map(|col| {
                let d = col as f64 - x;
                (-d * d * inv).exp() as f32
            })
            .collect();
        for row in r0..=r1 {
            let d = row as f64 - y;
            let gy = ((-d * d * inv).exp() * norm) as f32;
            let line = &mut self.data[row * self.width + c0..row * self.width + c0 + nx];
            for (v, g) in line.iter_mut().zip(&gx[..nx]) {
                *v += g * gy;
            }
        }
    }

    /// Draw a closed polyline given in pixels: `density` photons per pixel of length.
    pub(crate) fn draw_closed(&mut self, points_px: &[[f64; 2]], sigma: f64, density: f64) {
        let step = (sigma / 3.0).min(0.5);
        resample_closed(points_px, step, |p, ds| {
            self.splat(p[0], p[1], sigma, density * ds)
        });
    }

    /// Draw a blob (pixels) with PSF σ `sigma` px.
    pub(crate) fn draw_blob(&mut self, centre_px: [f64; 2], radius_px: f64, sigma: f64, peak: f64) {
        let s = (sigma * sigma + 0.25 * radius_px * radius_px).sqrt();
        let weight = peak * 2.0 * std::f64::consts::PI * s * s;
        self.splat(centre_px[0], centre_px[1], s, weight);
    }
}

/// Pixel index range [lo, hi] of the real interval [a, b], clamped to 0..n.
fn range_within(a: f64, b: f64, n: usize) -> Option<(usize, usize)> {
    let lo = a.ceil().max(0.0);
    let hi = b.floor().min(n as f64 - 1.0);
    (lo <= hi).then_some((lo as usize, hi as usize))
}

/// Walk a closed polyline at arclength steps ≤ `step`, calling `f(point, ds)`
/// at the midpoint of each sub-segment with its length.
pub(crate) fn resample_closed(points: &[[f64; 2]], step: f64, mut f: impl FnMut([f64; 2], f64)) {
    let n = points.len();
    if n < 2 {
        return;
    }
    for i in 0..n {
        let (a, b) = (points[i], points[(i + 1) % n]);
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        if !(len > 0.0) {
            continue;
        }
        let k = (len / step).ceil().max(1.0) as usize;
        let ds = len / k as f64;
        for j in 0..k {
            let t = (j as f64 + 0.5) / k as f64;
            f([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])], ds);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_line_peak_and_profile() {
        // A long vertical line through column 32.0: the profile across it is a
        // 1D Gaussian of peak density/(√(2π)σ) — the analytic line integral.
        let mut c = Canvas::new(64, 64);
        let sigma = 1.7;
        let density = 10.0;
        c.draw_closed(&[[32.0, -40.0], [32.0, 104.0]], sigma, density);
        let peak = density / ((2.0 * std::f64::consts::PI).sqrt() * sigma);
        let v = |col: usize| c.data[32 * 64 + col] as f64;
        // The closed polyline runs down and back up: twice the density.
        assert!(
            (v(32) - 2.0 * peak).abs() < 1e-3 * peak,
            "{} vs {}",
            v(32),
            2.0 * peak
        );
        let expected = 2.0 * peak * (-(2.0f64).powi(2) / (2.0 * sigma * sigma)).exp();
        assert!((v(34) - expected).abs() < 1e-3 * peak);
    }

    #[test]
    fn defocus_widens_and_dims() {
        let o = Optics::default();
        assert!(o.sigma_px(0.25, 1.0) > o.sigma_px(0.25, 0.0));
        let ratio = o.line_density_px(0.25, o.axial_scale_um) / o.line_density_px(0.25, 0.0);
        assert!((ratio - 0.5).abs() < 1e-12);
    }
}
