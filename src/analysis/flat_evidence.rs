//! The amplitude's own error and the flat call on evidence.
//!
//! σ_A (1σ) of a least-squares sine amplitude over a contact of length L
//! sampled by a centre line whose localisation errors are correlated over
//! about `CORRELATION_PX` pixels (the denoise blur and the optics' PSF each
//! span about a pixel): with rms residual r and N = L / (correlation
//! length) independent points, σ_A = r·√(2/N) (the two quadratures of a
//! sine share the residual variance), floored at a tenth of a pixel (the
//! centroid line-centre estimator's systematic error).
//!
//! An interface is `flat` when |A| < [`FLAT_SIGMAS`]·σ_A. A pure-noise
//! amplitude is Rayleigh distributed (the modulus of two Gaussian
//! quadratures), so the cut at 2.5 σ calls 96% of truly flat contacts flat
//! (1 − e^(−2.5²/2)), where 2 σ would call only 86%.

use crate::measure::contact_zone::{ContactZone, FitQuality};
use crate::measure::ShapeClass;

/// Pixels over which the centre line's localisation errors are correlated.
const CORRELATION_PX: f64 = 2.0;
/// Multiples of σ_A within which an amplitude is flat.
pub(crate) const FLAT_SIGMAS: f64 = 2.5;

/// σ_A of `zone` measured at pixel size `pixel_um` (µm).
pub(crate) fn amplitude_err_um(zone: &ContactZone, pixel_um: f64) -> f64 {
    let n = (zone.contact_length_um / (CORRELATION_PX * pixel_um)).max(3.0);
    (zone.rms_um * (2.0 / n).sqrt()).max(0.1 * pixel_um)
}

/// Set `zone.flat` on evidence (|A| < [`FLAT_SIGMAS`]·σ_A); a flat
/// interface is classed male-female, as the classifier does.
pub(crate) fn decide_flat(zone: &mut ContactZone, amplitude_err_um: f64) {
    zone.flat = zone.amplitude_um.abs() < FLAT_SIGMAS * amplitude_err_um;
    if zone.flat {
        zone.shape = ShapeClass::MaleFemale;
        // A flat contact's sine explains nothing: its R² is no verdict.
        if zone.quality == FitQuality::Poor {
            zone.quality = FitQuality::Good;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_shrinks_with_length_and_flat_follows_it() {
        let mut z = ContactZone::from_amplitude(0.05);
        z.rms_um = 0.1;
        z.contact_length_um = 6.0;
        let e = amplitude_err_um(&z, 0.25);
        // N = 6 / 0.5 = 12 → 0.1·√(1/6) = 0.041 (above the 0.025 floor).
        assert!((e - 0.1 * (1.0f64 / 6.0).sqrt()).abs() < 1e-12, "{e}");
        decide_flat(&mut z, e);
        assert!(z.flat);
        z.amplitude_um = 0.2;
        decide_flat(&mut z, e);
        assert!(!z.flat);
        // The floor: a perfect fit still has a tenth of a pixel.
        z.rms_um = 0.0;
        assert_eq!(amplitude_err_um(&z, 0.25), 0.025);
    }
}
