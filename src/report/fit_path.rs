//! The fitted sine of an interface as a path in page pixels, for every
//! picture and ROI that draws it: the measurement's y = A sin(2πx/λ + φ) + c
//! in its fit frame (µm), sampled evenly over the x range the interface's
//! points span and mapped back to pixel centres.

use crate::analysis::pipeline::InterfaceResult;

/// `steps` + 1 points of `itf`'s fitted sine, [x, y] pixels (pixel centres
/// at integers), on a page of pixel size `pixel_um`.
pub(crate) fn fitted_sine_px(itf: &InterfaceResult, pixel_um: f64, steps: usize) -> Vec<[f64; 2]> {
    let (z, frame) = (&itf.zone, &itf.frame);
    let (x0, x1) = itf
        .polyline_px
        .iter()
        .map(|p| frame.to_local([p[0] * pixel_um, p[1] * pixel_um])[0])
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
    let steps = steps.max(1);
    (0..=steps)
        .map(|k| {
            let x = x0 + (x1 - x0) * k as f64 / steps as f64;
            let y = z.amplitude_um
                * (2.0 * std::f64::consts::PI * x / z.wavelength_um + z.phase_rad).sin()
                + z.offset_um;
            let g = frame.to_global([x, y]);
            [g[0] / pixel_um, g[1] / pixel_um]
        })
        .collect()
}
