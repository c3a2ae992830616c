//! The contact criterion of the microscopic aggregation index (paper,
//! "Microscopic aggregation index": two cells are aggregated when their
//! membranes are *optically indistinguishable* over at least 4 pixels,
//! 1 µm at the paper's 0.25 µm pixel).
//!
//! "Optically indistinguishable" is made precise on the intensity profile
//! across the two membranes (background subtracted): the membranes are
//! **one line** at a point of their shared boundary when the profile shows
//! no dip between them of at least `min_dip` (20 %) of the fainter
//! membrane's peak. Two membranes at separation s, each blurred by a
//! Gaussian of σ, show a dip only for s > 2σ (the Sparrow limit), of 20 %
//! at s ≈ 2.66σ: at σ ≈ 0.26 µm (a 0.22 µm PSF with the membrane's and the
//! pixel's width, and the profile's own smoothing) two equally bright
//! membranes closer than ≈ 0.7 µm are one line; a fainter partner is
//! swallowed by a brighter one's flank further out (to ≈ 3.2σ at a
//! brightness ratio of 0.4), and the glow inside the cells deepens the dip.
//! [`profile_dip`] measures the dip on a sampled profile: over the points v
//! near the boundary (within `valley_window_um`), the deepest notch
//! min(max left of v, max right of v) − I(v), the two maxima sought within
//! `peak_window_um` of the boundary, relative to the smaller maximum. A
//! profile that only rises to one crest (a shared line) has no notch.
//!
//! The same function decides the image side ([`super::contacts`], on
//! profiles sampled from the page) and the rendered truth (on the
//! noise-free profile of two membranes of known separation, brightness and
//! blur, [`model_profile`]), so both apply one definition.
//!
//! A contact is a stretch of the shared boundary along which the membranes
//! are one line, at least `min_contact_um` long. **Pixel-size rule:** the
//! threshold is a physical length; in pixels it is `min_contact_um /
//! pixel_um` (4 px at 0.25 µm, 5 px at 0.2 µm), and a stretch of boundary
//! pixels measures the span between its two farthest boundary points plus
//! one pixel (each boundary point stands for one pixel edge).

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// The parameters of the contact criterion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactCriterion {
    /// Shortest one-line stretch that makes a contact (µm; the paper's 4 px at 0.25 µm).
    pub min_contact_um: f64,
    /// Smallest dip between two membranes, as a fraction of the fainter
    /// membrane's peak above background, that shows them as two lines.
    pub(crate) min_dip: f64,
    /// The dip's valley is sought within this distance of the boundary (µm).
    pub(crate) valley_window_um: f64,
    /// The two membranes' peaks are sought within this distance of the boundary (µm).
    pub(crate) peak_window_um: f64,
    /// Gaussian smoothing of the page the profiles are sampled from (µm).
    pub(crate) profile_sigma_um: f64,
    /// On a page, a dip counts only when it also exceeds this many times
    /// the noise of a profile sample (a dip within the noise is no
    /// evidence of a gap). Not used on noise-free profiles.
    pub(crate) min_dip_snr: f64,
}

impl Default for ContactCriterion {
    fn default() -> Self {
        ContactCriterion {
            min_contact_um: 1.0,
            min_dip: 0.2,
            valley_window_um: 0.5,
            peak_window_um: 1.0,
            profile_sigma_um: 0.12,
            min_dip_snr: 2.0,
        }
    }
}

impl ContactCriterion {
    /// Reject values outside their domain.
    pub(crate) fn validate(&self) -> Result<()> {
        if !(self.min_contact_um.is_finite() && self.min_contact_um > 0.0) {
            return Err(Error::invalid(
                "--min-contact-um",
                self.min_contact_um,
                "must be > 0",
            ));
        }
        if !(self.min_dip > 0.0 && self.min_dip < 1.0) {
            return Err(Error::invalid("min_dip", self.min_dip, "must be in (0, 1)"));
        }
        if !(self.valley_window_um > 0.0 && self.peak_window_um >= self.valley_window_um) {
            return Err(Error::invalid(
                "valley/peak window",
                format!("{}/{}", self.valley_window_um, self.peak_window_um),
                "need 0 < valley window ≤ peak window (µm)",
            ));
        }
        if !(self.min_dip_snr.is_finite() && self.min_dip_snr >= 0.0) {
            return Err(Error::invalid(
                "min_dip_snr",
                self.min_dip_snr,
                "must be ≥ 0",
            ));
        }
        if !(self.profile_sigma_um.is_finite() && self.profile_sigma_um >= 0.0) {
            return Err(Error::invalid(
                "profile_sigma_um",
                self.profile_sigma_um,
                "must be ≥ 0",
            ));
        }
        Ok(())
    }
}

/// The variance (pixels²) of the Gaussian kernel `analysis::enhance::gaussian_blur`
/// applies for `sigma_px`: sampled at whole pixels, truncated at 3σ and
/// normalised (less than σ² for σ below a pixel).
pub(crate) fn blur_variance_px2(sigma_px: f64) -> f64 {
    if !(sigma_px > 0.0) {
        return 0.0;
    }
    let r = (3.0 * sigma_px).ceil() as i64;
    let w: Vec<(f64, f64)> = (-r..=r)
        .map(|d| {
            let d = d as f64;
            (d * d, (-0.5 * d * d / (sigma_px * sigma_px)).exp())
        })
        .collect();
    let sum: f64 = w.iter().map(|v| v.1).sum();
    w.iter().map(|v| v.0 * v.1).sum::<f64>() / sum
}

/// The deepest notch of a profile near its centre: returns (dip fraction,
/// notch depth in the profile's units). `p` is sampled at equal steps with
/// the boundary at index `centre`; the valley is sought within
/// `valley_half` samples of it and the peaks within `peak_half`.
pub(crate) fn profile_dip(
    p: &[f64],
    centre: usize,
    valley_half: usize,
    peak_half: usize,
) -> (f64, f64) {
    if p.is_empty() || centre >= p.len() {
        return (0.0, 0.0);
    }
    let lo = centre.saturating_sub(peak_half);
    let hi = (centre + peak_half).min(p.len() - 1);
    let v0 = centre.saturating_sub(valley_half).max(lo);
    let v1 = (centre + valley_half).min(hi);
    // Running maxima from the window's ends: left[v] = max p[lo..=v], right[v] = max p[v..=hi].
    let mut left = vec![f64::NEG_INFINITY; hi - lo + 1];
    let mut m = f64::NEG_INFINITY;
    for i in lo..=hi {
        m = m.max(p[i]);
        left[i - lo] = m;
    }
    let mut best = (0.0, 0.0);
    let mut right = f64::NEG_INFINITY;
    for i in (lo..=hi).rev() {
        right = right.max(p[i]);
        if i < v0 || i > v1 {
            continue;
        }
        let low = left[i - lo].min(right);
        if low > 0.0 {
            let depth = low - p[i];
            let frac = depth / low;
            if frac > best.0 {
                best = (frac, depth);
            }
        }
    }
    best
}

/// Two membranes across their shared boundary, as the page shows them
/// (background subtracted): the profile's model for the rendered truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct MembranePair {
    /// Separation of the two membranes' centre lines (µm).
    pub(crate) separation_um: f64,
    /// Peak of each membrane alone (the first on the negative side).
    pub(crate) peaks: [f64; 2],
    /// Fluorescence of each cell's inside next to its membrane.
    pub(crate) glows: [f64; 2],
    /// Gaussian σ of a membrane's image (µm).
    pub(crate) line_sigma_um: f64,
    /// Gaussian σ of the blur of the insides' edge (µm).
    pub(crate) glow_sigma_um: f64,
}

impl MembranePair {
    /// The noise-free profile sampled at `step_um` from −`half`·step to
    /// +`half`·step, the midpoint between the membranes at the centre:
    /// membrane 0 at −s/2 with its cell's inside beyond it (x < −s/2),
    /// membrane 1 at +s/2 with its inside at x > s/2.
    pub(crate) fn model_profile(&self, step_um: f64, half: usize) -> Vec<f64> {
        let s2 = 0.5 * self.separation_um;
        let ls = self.line_sigma_um.max(1e-9);
        let gs = self.glow_sigma_um.max(1e-9);
        let phi = |z: f64| 0.5 * crate::analysis::contact_end::erfc(-z / std::f64::consts::SQRT_2);
        (0..=2 * half)
            .map(|k| {
                let x = (k as f64 - half as f64) * step_um;
                let a = (-0.5 * ((x + s2) / ls).powi(2)).exp();
                let b = (-0.5 * ((x - s2) / ls).powi(2)).exp();
                self.peaks[0] * a
                    + self.peaks[1] * b
                    + self.glows[0] * phi((-s2 - x) / gs)
                    + self.glows[1] * phi((x - s2) / gs)
            })
            .collect()
    }

    /// Whether the pair is one line under `c`.
    pub(crate) fn is_one_line(&self, c: &ContactCriterion) -> bool {
        // 0.04 µm: at least five samples per σ for any PSF the tool takes.
        let step = 0.04;
        let peak_half = (c.peak_window_um / step).round() as usize;
        let valley_half = (c.valley_window_um / step).round() as usize;
        let p = self.model_profile(step, peak_half);
        profile_dip(&p, peak_half, valley_half, peak_half).0 < c.min_dip
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pair(s: f64, sigma: f64) -> MembranePair {
        MembranePair {
            separation_um: s,
            peaks: [1.0, 1.0],
            glows: [0.0, 0.0],
            line_sigma_um: sigma,
            glow_sigma_um: sigma,
        }
    }

    #[test]
    fn two_gaussians_dip_as_the_closed_form() {
        // Equal Gaussians at ±s/2: the midpoint is 2 exp(−s²/8σ²) and the
        // peak the maximum of the sum; Sparrow: no dip for s ≤ 2σ.
        let sigma = 0.25;
        for &(s_over_sigma, expected) in &[(2.0, 0.0), (2.5, 0.130), (2.7, 0.219), (3.0, 0.358)] {
            let p = pair(s_over_sigma * sigma, sigma).model_profile(0.001, 1000);
            let (dip, _) = profile_dip(&p, 1000, 500, 1000);
            assert!(
                (dip - expected).abs() < 2e-3,
                "s/σ = {s_over_sigma}: dip {dip} vs {expected}"
            );
        }
    }

    #[test]
    fn one_crest_has_no_dip_and_threshold_separates() {
        let c = ContactCriterion::default();
        // A shared line (s = 0), with the insides glowing on both sides.
        let mut shared = pair(0.0, 0.28);
        shared.glows = [0.3, 0.2];
        assert!(shared.is_one_line(&c));
        // 20 % dip at s ≈ 2.66σ: just below one line, just above two.
        assert!(pair(2.55 * 0.28, 0.28).is_one_line(&c));
        assert!(!pair(2.8 * 0.28, 0.28).is_one_line(&c));
        // A much fainter partner vanishes into the brighter one's flank.
        let mut faint = pair(2.8 * 0.28, 0.28);
        faint.peaks = [1.0, 0.15];
        assert!(faint.is_one_line(&c));
    }

    #[test]
    fn notch_outside_the_valley_window_is_ignored() {
        // A crest at the centre and a second membrane 1.6 µm away (inside a
        // thin cell): the valley between them lies outside the window.
        let step = 0.05;
        let p: Vec<f64> = (0..=40)
            .map(|k| {
                let x = (k as f64 - 20.0) * step;
                (-0.5 * (x / 0.25f64).powi(2)).exp() + (-0.5 * ((x - 1.6) / 0.25f64).powi(2)).exp()
            })
            .collect();
        assert_eq!(profile_dip(&p, 20, 10, 20).0, 0.0);
        // With a window reaching the valley it is found.
        assert!(profile_dip(&p, 20, 18, 20).0 > 0.5);
    }
}
