//! Measuring one contact zone: frame, sine fits under the paper's wavelength
//! rules, the ill-conditioning guards of docs/design.md, and the shape class.
//! One function for images and simulations alike, so both are measured the
//! same way (docs/design.md, "Measuring a contact zone").
//!
//! Reported per interface (µm):
//! - `amplitude_um`, `wavelength_um`, `phase_rad`, `offset_um`: the paper's
//!   fit — λ free (within `sigmoid_lambda_range` × chord) for sigmoids, λ in
//!   2D·(1 ± `window_fraction`) for bulges (D the cell diameter);
//! - `amplitude_fixed_um`: bulges, λ pinned at 2D; sigmoids, the free fit's A;
//! - `amplitude_min_um`/`amplitude_max_um`: the range of fixed-λ amplitudes
//!   over the class's window (bulges: 2D ± 20%; sigmoids: ±20% around the
//!   fitted λ) — an honest error bar on the windowed amplitude;
//! - `sagitta_um`: the largest distance from the chord (model-free);
//! - `contact_length_um`: the interface's arclength.

use super::frame::{FitFrame, Frame};
use super::shape_class::{classify, ClassifyRules, Lobes, ShapeClass};
use super::sine_fit::{SineFit, SineFitter};
use serde::{Deserialize, Serialize};

/// How interfaces are fitted and classified.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeasureSettings {
    /// Fit frame (default: chord).
    pub frame: FitFrame,
    /// Half-width of the bulge wavelength window around twice the cell diameter (paper: 0.2).
    pub(crate) window_fraction: f64,
    /// λ search interval for sigmoids, in multiples of the chord length.
    pub(crate) sigmoid_lambda_range: [f64; 2],
    /// Classifier thresholds.
    pub(crate) classify: ClassifyRules,
    /// R² below which a non-flat fit is flagged `poor`.
    pub(crate) min_r2: f64,
    /// Fewest points for a fit to be trusted.
    pub(crate) min_points: usize,
}

impl Default for MeasureSettings {
    fn default() -> Self {
        MeasureSettings {
            frame: FitFrame::Chord,
            window_fraction: 0.2,
            sigmoid_lambda_range: [0.5, 2.5],
            classify: ClassifyRules::default(),
            min_r2: 0.8,
            min_points: 6,
        }
    }
}

/// Trust in a fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(crate) enum FitQuality {
    /// Enough points and a good R² (or a flat interface).
    Good,
    /// R² below `min_r2`.
    Poor,
    /// Fewer than `min_points` points.
    Short,
}

impl FitQuality {}

/// Everything measured on one interface: the one record of a contact zone,
/// carried (flattened, the same names) by the analysis tables and JSON, the
/// simulator's interfaces and sweeps, the inverse loop's simulated points
/// and the renderer's truth.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactZone {
    /// Shape class.
    pub shape: ShapeClass,
    /// Sagitta below the flat resolution.
    pub flat: bool,
    /// Amplitude of the paper's windowed / free fit (µm).
    pub amplitude_um: f64,
    /// Amplitude with λ pinned (µm): 2D for bulges, the free λ for sigmoids.
    pub amplitude_fixed_um: f64,
    /// Smallest amplitude over the class's λ window (µm).
    pub amplitude_min_um: f64,
    /// Largest amplitude over the class's λ window (µm).
    pub amplitude_max_um: f64,
    /// Largest distance of the interface from its chord (µm).
    pub sagitta_um: f64,
    /// Fitted wavelength (µm).
    pub wavelength_um: f64,
    /// Fitted phase (rad), x measured from the first end point along the frame axis.
    pub(crate) phase_rad: f64,
    /// Fitted offset (µm).
    pub(crate) offset_um: f64,
    /// RMS residual of the fit (µm).
    pub(crate) rms_um: f64,
    /// Coefficient of determination of the fit.
    pub(crate) r2: f64,
    /// Arclength of the interface (µm).
    pub contact_length_um: f64,
    /// Cell diameter the bulge window was built from (µm).
    pub cell_diameter_um: f64,
    /// Trust in the fit.
    pub(crate) quality: FitQuality,
}

impl ContactZone {
    /// The amplitude in `measure` (µm).
    pub(crate) fn measure(&self, measure: AmplitudeMeasure) -> f64 {
        match measure {
            AmplitudeMeasure::Amplitude => self.amplitude_um,
            AmplitudeMeasure::AmplitudeFixed => self.amplitude_fixed_um,
            AmplitudeMeasure::Sagitta => self.sagitta_um,
        }
    }

    /// A zone known only by one amplitude (µm), every amplitude measure and
    /// the sagitta equal to it, flat when it is 0: what a stand-in forward
    /// model with a known curve A(ε_ad) produces. Nothing else is measured:
    /// wavelength, phase, offset, lengths and residuals are 0, R² is 1.
    pub(crate) fn from_amplitude(amplitude_um: f64) -> Self {
        ContactZone {
            shape: ShapeClass::MaleFemale,
            flat: amplitude_um == 0.0,
            amplitude_um,
            amplitude_fixed_um: amplitude_um,
            amplitude_min_um: amplitude_um,
            amplitude_max_um: amplitude_um,
            sagitta_um: amplitude_um,
            wavelength_um: 0.0,
            phase_rad: 0.0,
            offset_um: 0.0,
            rms_um: 0.0,
            r2: 1.0,
            contact_length_um: 0.0,
            cell_diameter_um: 0.0,
            quality: FitQuality::Good,
        }
    }
}

/// Which contact-zone measure an inversion compares (the same on images and
/// simulations, docs/design.md "Measuring a contact zone").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum AmplitudeMeasure {
    /// The paper's windowed/free sine amplitude.
    Amplitude,
    /// λ pinned at twice the cell diameter for bulges, free λ for sigmoids (default: well conditioned).
    #[default]
    AmplitudeFixed,
    /// The model-free sagitta.
    Sagitta,
}

impl AmplitudeMeasure {
    /// The table column holding this measure.
    pub(crate) fn column(&self) -> &'static str {
        match self {
            AmplitudeMeasure::Amplitude => "amplitude_um",
            AmplitudeMeasure::AmplitudeFixed => "amplitude_fixed_um",
            AmplitudeMeasure::Sagitta => "sagitta_um",
        }
    }

    /// Parse a command-line name (`amplitude`, `amplitude-fixed`, `sagitta`).
    pub fn parse(s: &str) -> Option<Self> {
        match s.trim().to_ascii_lowercase().replace('-', "_").as_str() {
            "amplitude" | "amplitude_um" => Some(AmplitudeMeasure::Amplitude),
            "amplitude_fixed" | "amplitude_fixed_um" | "fixed" => {
                Some(AmplitudeMeasure::AmplitudeFixed)
            }
            "sagitta" | "sagitta_um" => Some(AmplitudeMeasure::Sagitta),
            _ => None,
        }
    }
}

/// Why an interface could not be measured.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MeasureError {
    /// Fewer than three points or no extent along the frame axis.
    #[error("interface too short to fit ({0} points)")]
    TooShort(usize),
    /// The cell diameter is not a positive number.
    #[error("cell diameter must be > 0")]
    BadDiameter,
}

/// Measure the interface `points_um` (ordered from one end point to the
/// other) between cells whose outlines are `cells_um` (may be empty: then
/// no parachute test), for a cell diameter `cell_diameter_um`.
pub(crate) fn measure_contact_zone(
    points_um: &[[f64; 2]],
    cells_um: &[&[[f64; 2]]],
    cell_diameter_um: f64,
    settings: &MeasureSettings,
) -> Result<(ContactZone, Frame), MeasureError> {
    if !(cell_diameter_um.is_finite() && cell_diameter_um > 0.0) {
        return Err(MeasureError::BadDiameter);
    }
    let Prepared {
        frame,
        fitter,
        chord_local,
        shape,
        flat,
        chord_len,
    } = prepare(points_um, cells_um, settings)?;
    let w = settings.window_fraction;
    let (fit, fixed, range) = if shape.is_bulge() {
        // The windowed fit and the range share the window 2D·(1 ± w).
        let nominal = 2.0 * cell_diameter_um;
        let (fit, range) = fitter.fit_bounded_with_range(nominal * (1.0 - w), nominal * (1.0 + w));
        (fit, fitter.fit_fixed(nominal).amplitude, range)
    } else {
        let fit = windowed_fit(&fitter, shape, cell_diameter_um, chord_len, settings);
        let range = fitter.amplitude_range(fit.wavelength * (1.0 - w), fit.wavelength * (1.0 + w));
        (fit, fit.amplitude, range)
    };
    let quality = if fitter.len() < settings.min_points {
        FitQuality::Short
    } else if !flat && fit.r2 < settings.min_r2 {
        FitQuality::Poor
    } else {
        FitQuality::Good
    };
    let zone = ContactZone {
        shape,
        flat,
        amplitude_um: fit.amplitude,
        amplitude_fixed_um: fixed,
        amplitude_min_um: range.0.min(fit.amplitude),
        amplitude_max_um: range.1.max(fit.amplitude),
        sagitta_um: Lobes::of(&chord_local).sagitta(),
        wavelength_um: fit.wavelength,
        phase_rad: fit.phase_rad,
        offset_um: fit.offset,
        rms_um: fit.rms,
        r2: fit.r2,
        contact_length_um: polyline_length(points_um),
        cell_diameter_um,
        quality,
    };
    Ok((zone, frame))
}

/// The wavelength (µm) of the paper's fit alone ([`measure_contact_zone`]'s
/// `wavelength_um`, without the other measures): for callers that refit
/// many times at a fixed λ.
pub(crate) fn fitted_wavelength_um(
    points_um: &[[f64; 2]],
    cells_um: &[&[[f64; 2]]],
    cell_diameter_um: f64,
    settings: &MeasureSettings,
) -> Result<f64, MeasureError> {
    if !(cell_diameter_um.is_finite() && cell_diameter_um > 0.0) {
        return Err(MeasureError::BadDiameter);
    }
    let p = prepare(points_um, cells_um, settings)?;
    Ok(windowed_fit(&p.fitter, p.shape, cell_diameter_um, p.chord_len, settings).wavelength)
}

/// What every measure of an interface starts from.
struct Prepared {
    frame: Frame,
    fitter: SineFitter,
    /// The points in the chord frame (the classifier's and the sagitta's).
    chord_local: Vec<[f64; 2]>,
    shape: ShapeClass,
    flat: bool,
    /// Extent of the points along the fit frame's axis.
    chord_len: f64,
}

fn prepare(
    points_um: &[[f64; 2]],
    cells_um: &[&[[f64; 2]]],
    settings: &MeasureSettings,
) -> Result<Prepared, MeasureError> {
    let frame =
        Frame::of(points_um, settings.frame).ok_or(MeasureError::TooShort(points_um.len()))?;
    let local = frame.localize(points_um);
    let fitter = SineFitter::new(&local).ok_or(MeasureError::TooShort(points_um.len()))?;
    // The classifier reads shapes against the chord whatever the fit frame.
    let chord =
        Frame::of(points_um, FitFrame::Chord).ok_or(MeasureError::TooShort(points_um.len()))?;
    let chord_local = chord.localize(points_um);
    let cells_local: Vec<Vec<[f64; 2]>> = cells_um.iter().map(|c| chord.localize(c)).collect();
    let cell_refs: Vec<&[[f64; 2]]> = cells_local.iter().map(|c| c.as_slice()).collect();
    let (shape, flat) = classify(&chord_local, &cell_refs, &settings.classify);
    let chord_len = local.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max)
        - local.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
    Ok(Prepared {
        frame,
        fitter,
        chord_local,
        shape,
        flat,
        chord_len,
    })
}

/// The paper's fit: λ within 2D·(1 ± window) for bulges, free within
/// `sigmoid_lambda_range` × chord for sigmoids.
fn windowed_fit(
    fitter: &SineFitter,
    shape: ShapeClass,
    cell_diameter_um: f64,
    chord_len: f64,
    settings: &MeasureSettings,
) -> SineFit {
    let w = settings.window_fraction;
    if shape.is_bulge() {
        let nominal = 2.0 * cell_diameter_um;
        fitter.fit_bounded(nominal * (1.0 - w), nominal * (1.0 + w))
    } else {
        let [a, b] = settings.sigmoid_lambda_range;
        fitter.fit_bounded(a * chord_len, b * chord_len)
    }
}

/// Arclength of an open polyline.
pub(crate) fn polyline_length(points: &[[f64; 2]]) -> f64 {
    points
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// Points of y = a sin(2πx/λ + φ) over [0, w], rotated by `theta` and shifted.
    fn placed(a: f64, lambda: f64, phi: f64, w: f64, theta: f64) -> Vec<[f64; 2]> {
        let y0 = a * phi.sin();
        (0..80)
            .map(|i| {
                let x = w * i as f64 / 79.0;
                let y = a * (2.0 * PI * x / lambda + phi).sin() - y0;
                [
                    3.0 + x * theta.cos() - y * theta.sin(),
                    -1.0 + x * theta.sin() + y * theta.cos(),
                ]
            })
            .collect()
    }

    #[test]
    fn sigmoid_exact_geometry_any_rotation() {
        // One full period across the chord: ends on the chord, sigmoid.
        for &theta in &[0.0, 0.7, 2.5, -1.9] {
            let pts = placed(1.2, 6.0, 0.0, 6.0, theta);
            let (z, _) = measure_contact_zone(&pts, &[], 8.0, &MeasureSettings::default()).unwrap();
            assert_eq!(z.shape, ShapeClass::Sigmoid);
            assert!(
                (z.amplitude_um - 1.2).abs() < 1e-6,
                "A = {}",
                z.amplitude_um
            );
            assert!((z.wavelength_um - 6.0).abs() < 1e-5);
            assert!(z.amplitude_min_um <= z.amplitude_um && z.amplitude_um <= z.amplitude_max_um);
            assert!(
                (z.contact_length_um - crate::measure::contact_zone::polyline_length(&pts)).abs()
                    < 1e-12
            );
        }
    }

    #[test]
    fn bulge_with_lambda_at_twice_the_diameter() {
        // Half a period over the chord, λ = 2D exactly: every measure recovers A.
        let d = 4.0;
        let pts = placed(0.9, 2.0 * d, 0.0, d, 0.3);
        let (z, _) = measure_contact_zone(&pts, &[], d, &MeasureSettings::default()).unwrap();
        assert_eq!(z.shape, ShapeClass::MaleFemale);
        assert!(!z.flat);
        assert!((z.amplitude_fixed_um - 0.9).abs() < 1e-9);
        assert!((z.sagitta_um - 0.9).abs() < 2e-3);
        assert!(z.amplitude_min_um <= 0.9 && 0.9 <= z.amplitude_max_um);
        assert!(
            (z.wavelength_um - 8.0).abs() < 1e-4,
            "lambda {}",
            z.wavelength_um
        );
    }

    #[test]
    fn pca_frame_loses_amplitude_on_a_sigmoid() {
        // docs/design.md: a sigmoid's principal axis is tilted against its chord.
        let pts = placed(1.2, 6.0, 0.0, 6.0, 0.0);
        let s = MeasureSettings {
            frame: FitFrame::Pca,
            ..Default::default()
        };
        let (z, _) = measure_contact_zone(&pts, &[], 8.0, &s).unwrap();
        assert!(
            z.amplitude_um < 1.2 - 0.1,
            "PCA amplitude {}",
            z.amplitude_um
        );
    }

    #[test]
    fn rejects_degenerate_input() {
        assert_eq!(
            measure_contact_zone(&[[0.0, 0.0]], &[], 8.0, &MeasureSettings::default()).unwrap_err(),
            MeasureError::TooShort(1)
        );
        assert!(measure_contact_zone(
            &[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]],
            &[],
            0.0,
            &MeasureSettings::default()
        )
        .is_err());
    }
}
