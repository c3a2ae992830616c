//! The image side's error model: how a contact-zone measure read from a
//! confocal image departs from the forward model's value for the same
//! doublet. Made by rendering simulated doublets of known ε_ad and τ pair
//! (`render::design_set`), analysing the pictures with the image pipeline,
//! and comparing each measured value a with A(ε_ad, τ1, τ2) of the forward
//! table (`inverse::forward`): residuals r = a − A binned by A (equal-count
//! bins), per bin the mean (bias) and standard deviation (spread) of the
//! residuals within five robust spreads (1.4826·MAD) of their median, and
//! the fraction beyond (outliers: a mis-segmented contact, a wrong shape
//! class). Doublets at ε_ad = 0 (cells that do not touch) and images with
//! more than one interface are left out: they are not doublets. The likelihood (`inverse::likelihood`)
//! reads a = A + bias(A) + N(0, spread(A)² + …) with the outlier fraction
//! as a broad mixture component; bias and spread are linear in A between
//! bin centres and constant beyond the outer ones.
//!
//! The same doublets give the image side's τ error: each doublet's two
//! measured τ (from the cell outlines) sorted against its two true τ, per
//! amplitude bin the median (the bias the likelihood removes from measured
//! τ, looked up at the measured amplitude) and the robust spread.
//!
//! Comparing with the forward table, not with the renderer's own contour
//! measure, makes the table's residual against the renders part of the
//! calibration: it is the error the likelihood has to carry.

use crate::error::{Error, Result};
use crate::io::atomic::write_atomic;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// σ/√n, 0 when n = 0.
fn standard_error(sigma: f64, n: usize) -> f64 {
    if n == 0 {
        0.0
    } else {
        sigma / (n as f64).sqrt()
    }
}

/// One amplitude bin of the calibration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CalibrationBin {
    /// Lowest forward amplitude in the bin (µm).
    pub amplitude_low_um: f64,
    /// Highest forward amplitude in the bin (µm).
    pub amplitude_high_um: f64,
    /// Mean forward amplitude of the bin (µm): where bias and spread apply.
    pub amplitude_center_um: f64,
    /// Doublets in the bin.
    pub n: usize,
    /// Mean of measured − forward (µm).
    pub bias_um: f64,
    /// Standard deviation of measured − forward (µm).
    pub spread_um: f64,
    /// Fraction of residuals beyond five robust spreads of the median.
    pub outlier_fraction: f64,
    /// Median of measured − true τ of the bin's cells (each doublet's two
    /// τ sorted, paired in order); 0 in tables made without τ.
    #[serde(default)]
    pub tau_bias: f64,
    /// Robust spread (1.4826·MAD) of those τ residuals.
    #[serde(default)]
    pub tau_spread: f64,
}

/// The image-error model: bins sorted by amplitude.
#[derive(Debug, Clone, PartialEq)]
pub struct ImageErrorModel {
    /// The bins.
    pub bins: Vec<CalibrationBin>,
    /// Whether the spreads were measured against the forward surrogate (a
    /// calibration), and so already hold its residual; the floor does not.
    pub includes_model_error: bool,
}

/// Smallest spread used (µm): the pixel grid's floor (0.25 µm pixels read
/// to a fraction of a pixel), so a bin of nearly equal residuals cannot
/// make a likelihood spike.
pub const MIN_SPREAD_UM: f64 = 0.02;

/// Smallest outlier fraction used: a mixture component always there, so
/// one bad cell cannot veto a group's posterior.
pub const MIN_OUTLIER_FRACTION: f64 = 0.02;

impl ImageErrorModel {
    /// No image error at all beyond the floors (for tests and tables-only use).
    pub fn floor() -> Self {
        ImageErrorModel {
            bins: vec![CalibrationBin {
                amplitude_low_um: 0.0,
                amplitude_high_um: f64::INFINITY,
                amplitude_center_um: 0.0,
                n: 0,
                bias_um: 0.0,
                spread_um: MIN_SPREAD_UM,
                outlier_fraction: MIN_OUTLIER_FRACTION,
                tau_bias: 0.0,
                tau_spread: 0.0,
            }],
            includes_model_error: false,
        }
    }

    /// Bin `pairs` of (forward A, measured a) into bins of `per_bin` each
    /// (the last bin takes the remainder).
    pub fn from_pairs(pairs: &[(f64, f64)], per_bin: usize) -> Result<Self> {
        let mut p: Vec<(f64, f64)> = pairs
            .iter()
            .copied()
            .filter(|(a, m)| a.is_finite() && m.is_finite())
            .collect();
        if per_bin < 3 || p.len() < per_bin {
            return Err(Error::invalid(
                "calibration",
                format!("{} doublets", p.len()),
                format!("need at least {} (per bin {per_bin} ≥ 3)", per_bin.max(3)),
            ));
        }
        p.sort_by(|a, b| a.0.total_cmp(&b.0));
        let k = p.len() / per_bin;
        let bins = (0..k)
            .map(|b| {
                let end = if b + 1 == k {
                    p.len()
                } else {
                    (b + 1) * per_bin
                };
                bin_of(&p[b * per_bin..end])
            })
            .collect();
        Ok(ImageErrorModel {
            bins,
            includes_model_error: true,
        })
    }

    /// (bias, spread, outlier fraction) at forward amplitude `a_um`, spread
    /// and outlier fraction at least their floors.
    pub fn at(&self, a_um: f64) -> (f64, f64, f64) {
        (
            self.interp(a_um, |x| x.bias_um),
            self.interp(a_um, |x| x.spread_um.max(MIN_SPREAD_UM)),
            self.interp(a_um, |x| x.outlier_fraction.max(MIN_OUTLIER_FRACTION)),
        )
    }

    /// The image side's τ bias (measured − true) at amplitude `a_um`.
    pub fn tau_bias_at(&self, a_um: f64) -> f64 {
        self.interp(a_um, |x| x.tau_bias)
    }

    /// Standard error of the bias at `a_um` (µm): the bin's spread over
    /// √n (0 for a bin without doublets, as in [`ImageErrorModel::floor`]).
    pub fn bias_se_at(&self, a_um: f64) -> f64 {
        self.interp(a_um, |x| standard_error(x.spread_um, x.n))
    }

    /// Standard error of the τ bias at `a_um`: a median of the bin's 2n
    /// cells, 1.2533 robust spreads over √(2n).
    pub fn tau_bias_se_at(&self, a_um: f64) -> f64 {
        self.interp(a_um, |x| 1.2533 * standard_error(x.tau_spread, 2 * x.n))
    }

    /// `value` of the bins, linear in A between bin centres and constant
    /// beyond the outer ones.
    fn interp(&self, a_um: f64, value: impl Fn(&CalibrationBin) -> f64) -> f64 {
        let b = &self.bins;
        let Some(k) = b.iter().position(|x| x.amplitude_center_um > a_um) else {
            return value(&b[b.len() - 1]);
        };
        if k == 0 {
            return value(&b[0]);
        }
        let (lo, hi) = (value(&b[k - 1]), value(&b[k]));
        let t = (a_um - b[k - 1].amplitude_center_um)
            / (b[k].amplitude_center_um - b[k - 1].amplitude_center_um);
        lo + t * (hi - lo)
    }

    /// Set each bin's τ bias and spread from `residuals` (forward A,
    /// measured − true τ of one cell): a residual belongs to the bin whose
    /// amplitude range holds its A, or the nearest one. Bins without
    /// residuals keep 0.
    pub fn with_tau_residuals(mut self, residuals: &[(f64, f64)]) -> Self {
        let median = |v: &[f64]| super::groups::median_of(&mut v.to_vec());
        let n = self.bins.len();
        for k in 0..n {
            let r: Vec<f64> = residuals
                .iter()
                .filter(|(a, r)| {
                    r.is_finite()
                        && (k == 0 || *a > self.bins[k - 1].amplitude_high_um)
                        && (k + 1 == n || *a <= self.bins[k].amplitude_high_um)
                })
                .map(|p| p.1)
                .collect();
            if r.is_empty() {
                continue;
            }
            let m = median(&r);
            self.bins[k].tau_bias = m;
            self.bins[k].tau_spread =
                1.4826 * median(&r.iter().map(|x| (x - m).abs()).collect::<Vec<_>>());
        }
        self
    }

    /// Read a calibration CSV (the columns of [`CalibrationBin`]).
    pub fn load(path: &Path) -> Result<Self> {
        let bins: Vec<CalibrationBin> = crate::io::record_csv::read_records(path)?;
        if bins.is_empty() {
            return Err(Error::Input {
                path: path.to_path_buf(),
                row: None,
                message: "no calibration bins".into(),
            });
        }
        Ok(ImageErrorModel {
            bins,
            includes_model_error: true,
        })
    }

    /// Write the bins as CSV (atomically).
    pub fn write(&self, path: &Path) -> Result<()> {
        let mut w = csv::Writer::from_writer(Vec::new());
        for b in &self.bins {
            w.serialize(b).map_err(|e| Error::output(path, e))?;
        }
        let bytes = w.into_inner().map_err(|e| Error::output(path, e))?;
        write_atomic(path, &bytes)
    }
}

/// Bias and spread of the residuals within five robust spreads
/// (1.4826·MAD) of their median; those beyond are the outliers.
fn bin_of(p: &[(f64, f64)]) -> CalibrationBin {
    let r: Vec<f64> = p.iter().map(|(a, m)| m - a).collect();
    let median = |v: &[f64]| super::groups::median_of(&mut v.to_vec());
    let m = median(&r);
    let mad = 1.4826 * median(&r.iter().map(|x| (x - m).abs()).collect::<Vec<_>>());
    let kept: Vec<f64> = r
        .iter()
        .copied()
        .filter(|x| (x - m).abs() <= 5.0 * mad.max(1e-12))
        .collect();
    let k = kept.len() as f64;
    let bias = kept.iter().sum::<f64>() / k;
    let spread = (kept.iter().map(|x| (x - bias).powi(2)).sum::<f64>() / (k - 1.0).max(1.0)).sqrt();
    let n = p.len() as f64;
    CalibrationBin {
        amplitude_low_um: p[0].0,
        amplitude_high_um: p[p.len() - 1].0,
        amplitude_center_um: p.iter().map(|x| x.0).sum::<f64>() / n,
        n: p.len(),
        bias_um: bias,
        spread_um: spread,
        outlier_fraction: (p.len() - kept.len()) as f64 / n,
        tau_bias: 0.0,
        tau_spread: 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn bins_recover_a_known_bias_and_spread() {
        // a = A + 0.05 + N(0, 0.1²) (Box–Muller), seeded.
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let pairs: Vec<(f64, f64)> = (0..4000)
            .map(|i| {
                let a = 1.5 * i as f64 / 4000.0;
                let (u, v): (f64, f64) = (rng.random(), rng.random());
                let z = (-2.0 * (1.0 - u).ln()).sqrt() * (std::f64::consts::TAU * v).cos();
                (a, a + 0.05 + 0.1 * z)
            })
            .collect();
        let m = ImageErrorModel::from_pairs(&pairs, 1000).unwrap();
        assert_eq!(m.bins.len(), 4);
        for b in &m.bins {
            // Standard errors: 0.1/√1000 ≈ 0.003 (bias), ≈ 0.0022 (spread).
            assert!((b.bias_um - 0.05).abs() < 0.012, "{b:?}");
            assert!((b.spread_um - 0.1).abs() < 0.01, "{b:?}");
        }
        let (bias, spread, out) = m.at(0.7);
        assert!((bias - 0.05).abs() < 0.012 && (spread - 0.1).abs() < 0.01);
        assert!(out >= MIN_OUTLIER_FRACTION);
        let dir = std::env::temp_dir().join(format!("rouleau-cal-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("cal.csv");
        m.write(&f).unwrap();
        assert_eq!(ImageErrorModel::load(&f).unwrap(), m);
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn tau_residuals_give_each_bin_its_median() {
        let pairs: Vec<(f64, f64)> = (0..40)
            .map(|i| (i as f64 / 40.0, i as f64 / 40.0))
            .collect();
        // Bin 0 (A < 0.5): residuals −0.01 with one outlier; bin 1: +0.004.
        let mut r: Vec<(f64, f64)> = (0..20).map(|i| (i as f64 / 40.0, -0.01)).collect();
        r.push((0.1, 0.3));
        r.extend((20..40).map(|i| (i as f64 / 40.0, 0.004 + 0.001 * (i % 3) as f64 - 0.001)));
        let m = ImageErrorModel::from_pairs(&pairs, 20)
            .unwrap()
            .with_tau_residuals(&r);
        assert_eq!(m.bins.len(), 2);
        assert!((m.bins[0].tau_bias + 0.01).abs() < 1e-12, "{:?}", m.bins[0]);
        assert!(
            (m.bins[1].tau_bias - 0.004).abs() < 1e-12,
            "{:?}",
            m.bins[1]
        );
        // Beyond the outer centres the bins' own values, between them linear.
        assert!((m.tau_bias_at(0.0) + 0.01).abs() < 1e-12);
        let mid = 0.5 * (m.bins[0].amplitude_center_um + m.bins[1].amplitude_center_um);
        assert!((m.tau_bias_at(mid) + 0.003).abs() < 1e-12);
        // An old table without the columns reads as no τ bias.
        let dir = std::env::temp_dir().join(format!("rouleau-cal-tau-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("old.csv");
        std::fs::write(
            &f,
            "amplitude_low_um,amplitude_high_um,amplitude_center_um,n,bias_um,spread_um,outlier_fraction\n\
             0,1,0.5,10,0.01,0.05,0\n",
        )
        .unwrap();
        assert_eq!(ImageErrorModel::load(&f).unwrap().tau_bias_at(0.5), 0.0);
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn too_few_doublets_is_an_error() {
        assert!(ImageErrorModel::from_pairs(&[(0.1, 0.1); 5], 10).is_err());
    }
}
