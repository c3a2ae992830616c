//! The detector: field of view, pixel size, background with a linear
//! gradient, photon (Poisson) and read (Gaussian) noise, gain and offset,
//! 8- or 16-bit quantisation; and the placement of an object in the field.
//!
//! Pixel coordinates: x = column, y = row, pixel centres at integers, origin
//! top-left; image µm = pixel × `pixel_um` (so pixel (0, 0) covers
//! [−p/2, p/2]²). Objects are built in a y-up frame (µm) and placed by a
//! rotation, a reflection of y (image rows run down) and a shift.
//!
//! Digitisation of one pixel with expected photons λ = background + signal:
//!   ADU = round(gain · Poisson(λ) + offset + N(0, read_noise²)), clamped to
//!   the bit depth — or, with `noise = false`, round(gain · λ + offset).

use crate::error::{Error, Result};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal, Poisson};
use serde::{Deserialize, Serialize};

/// Detector parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Camera {
    /// Image width (columns).
    pub width_px: usize,
    /// Image height (rows).
    pub height_px: usize,
    /// Pixel size (µm).
    pub pixel_um: f64,
    /// Bits per sample: 8 or 16.
    pub bits: u8,
    /// Mean background photons per pixel at the image centre.
    pub background_photons: f64,
    /// Relative background change across the full width and height
    /// (b = b₀ (1 + gx (x/W − ½) + gy (y/H − ½))).
    pub gradient: [f64; 2],
    /// Gain (ADU per photon).
    pub gain_adu_per_photon: f64,
    /// Offset (ADU).
    pub offset_adu: f64,
    /// Read noise standard deviation (ADU).
    pub read_noise_adu: f64,
    /// Whether to draw noise (false: the noise-free expected image).
    pub noise: bool,
}

impl Default for Camera {
    fn default() -> Self {
        Camera {
            width_px: 256,
            height_px: 256,
            pixel_um: 0.25,
            bits: 8,
            background_photons: 4.0,
            gradient: [0.0, 0.0],
            gain_adu_per_photon: 1.5,
            offset_adu: 5.0,
            read_noise_adu: 2.0,
            noise: true,
        }
    }
}

impl Camera {
    /// Reject impossible parameters.
    pub fn validate(&self) -> Result<()> {
        if !(1..=8192).contains(&self.width_px) || !(1..=8192).contains(&self.height_px) {
            return Err(Error::invalid(
                "--size",
                format!("{}x{}", self.width_px, self.height_px),
                "width and height must be 1..=8192 pixels",
            ));
        }
        if !(self.pixel_um.is_finite() && self.pixel_um >= 0.01 && self.pixel_um <= 10.0) {
            return Err(Error::invalid(
                "--pixel-um",
                self.pixel_um,
                "must be in [0.01, 10] µm",
            ));
        }
        if self.bits != 8 && self.bits != 16 {
            return Err(Error::invalid("--bits", self.bits, "must be 8 or 16"));
        }
        let non_negative = [
            ("--background", self.background_photons),
            ("--gain", self.gain_adu_per_photon),
            ("--offset", self.offset_adu),
            ("--read-noise", self.read_noise_adu),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::invalid(name, v, "must be a finite number ≥ 0"));
            }
        }
        if self
            .gradient
            .iter()
            .any(|g| !(g.is_finite() && g.abs() <= 1.0))
        {
            return Err(Error::invalid(
                "gradient",
                format!("{:?}", self.gradient),
                "each component must be in [-1, 1]",
            ));
        }
        Ok(())
    }

    /// Largest ADU of the bit depth.
    pub(crate) fn max_adu(&self) -> f64 {
        if self.bits == 8 {
            255.0
        } else {
            65535.0
        }
    }

    /// Field of view (µm): [width, height].
    pub fn field_um(&self) -> [f64; 2] {
        [
            self.width_px as f64 * self.pixel_um,
            self.height_px as f64 * self.pixel_um,
        ]
    }

    /// Expected background photons at pixel (col, row).
    pub(crate) fn background_at(&self, col: usize, row: usize) -> f64 {
        let u = col as f64 / self.width_px as f64 - 0.5;
        let v = row as f64 / self.height_px as f64 - 0.5;
        (self.background_photons * (1.0 + self.gradient[0] * u + self.gradient[1] * v)).max(0.0)
    }

    /// Digitise expected signal photons (`signal`, row-major, background not
    /// included) into ADU, drawing noise from `rng` in row-major order.
    pub(crate) fn digitize(&self, signal: &[f32], rng: &mut ChaCha8Rng) -> Vec<u16> {
        let read = Normal::new(0.0, self.read_noise_adu.max(1e-12)).expect("σ > 0");
        let max = self.max_adu();
        let mut out = Vec::with_capacity(signal.len());
        for (i, &s) in signal.iter().enumerate() {
            let lambda = self.background_at(i % self.width_px, i / self.width_px) + s as f64;
            let adu = if self.noise {
                let photons = poisson(lambda, rng);
                let r = if self.read_noise_adu > 0.0 {
                    read.sample(rng)
                } else {
                    0.0
                };
                self.gain_adu_per_photon * photons + self.offset_adu + r
            } else {
                self.gain_adu_per_photon * lambda + self.offset_adu
            };
            out.push(adu.round().clamp(0.0, max) as u16);
        }
        out
    }
}

/// One Poisson draw. Small means by Knuth's product of uniforms (exact and
/// fast there), larger ones by `rand_distr`'s PTRS sampler.
fn poisson(lambda: f64, rng: &mut ChaCha8Rng) -> f64 {
    if !(lambda > 0.0) {
        return 0.0;
    }
    if lambda < 12.0 {
        let limit = (-lambda).exp();
        let mut k = 0.0;
        let mut p: f64 = rng.random();
        while p > limit {
            k += 1.0;
            p *= rng.random::<f64>();
        }
        k
    } else {
        Poisson::new(lambda)
            .map(|d| d.sample(rng))
            .unwrap_or(lambda)
    }
}

/// Where and how an object built in its own y-up frame (µm) sits in the image.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Placement {
    /// Counter-clockwise rotation in the object's y-up frame (degrees).
    pub rotation_deg: f64,
    /// Where the object's origin lands (image µm, x right, y down).
    pub centre_um: [f64; 2],
}

impl Placement {
    /// Reject a rotation or centre that is not a finite number.
    pub fn validate(&self) -> Result<()> {
        crate::limits::check_in("rotation-deg", self.rotation_deg, -1e6, 1e6, "°")?;
        for c in self.centre_um {
            crate::limits::check_in("centre_um", c, -1e6, 1e6, "µm")?;
        }
        Ok(())
    }

    /// Image µm (y down) of an object point (µm, y up).
    pub(crate) fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.rotation_deg.to_radians().sin_cos();
        let (x, y) = (c * p[0] - s * p[1], s * p[0] + c * p[1]);
        [self.centre_um[0] + x, self.centre_um[1] - y]
    }

    /// Image pixels of an object point, for pixel size `pixel_um`.
    pub(crate) fn to_px(self, p: [f64; 2], pixel_um: f64) -> [f64; 2] {
        let q = self.apply(p);
        [q[0] / pixel_um, q[1] / pixel_um]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn noise_statistics_match_the_model() {
        // A blank field: mean ADU = gain·b + offset, variance = gain²·b + read².
        let cam = Camera {
            width_px: 200,
            height_px: 200,
            bits: 16,
            background_photons: 7.0,
            gain_adu_per_photon: 10.0,
            offset_adu: 100.0,
            read_noise_adu: 3.0,
            ..Camera::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let img = cam.digitize(&vec![0.0; 200 * 200], &mut rng);
        let n = img.len() as f64;
        let mean = img.iter().map(|&v| v as f64).sum::<f64>() / n;
        let var = img.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / n;
        assert!((mean - 170.0).abs() < 0.3, "mean {mean}");
        let expected_var = 100.0 * 7.0 + 9.0 + 1.0 / 12.0;
        assert!(
            (var / expected_var - 1.0).abs() < 0.03,
            "var {var} vs {expected_var}"
        );
    }

    #[test]
    fn large_mean_poisson() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let n = 20000;
        let xs: Vec<f64> = (0..n).map(|_| poisson(50.0, &mut rng)).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!((mean - 50.0).abs() < 0.25, "mean {mean}");
        assert!((var / 50.0 - 1.0).abs() < 0.05, "var {var}");
    }

    #[test]
    fn placement_flips_y_and_rotates() {
        let p = Placement {
            rotation_deg: 90.0,
            centre_um: [10.0, 10.0],
        };
        let q = p.apply([1.0, 0.0]);
        // (1,0) turns to (0,1) in the y-up frame, i.e. one µm *up* the image.
        assert!((q[0] - 10.0).abs() < 1e-12 && (q[1] - 9.0).abs() < 1e-12);
    }
}
