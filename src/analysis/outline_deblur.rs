//! Deblurring an aggregate's cell outlines by matching rendered ridges
//! (Van Cittert's iteration, P. H. van Cittert, Z. Phys. 69, 298 (1931),
//! on the outlines' Fourier coefficients instead of on pixels).
//!
//! Blur moves a membrane's ridge: towards the centre of curvature by
//! σ²κ/2 where the curvature is mild, by more at a rim whose radius is a few
//! blur widths, and at a junction, where three membranes meet under one
//! blurred spot, or at a contact, where two membranes a gap apart make one
//! flat-topped ridge, in ways no closed formula gives. The page's ridge fit
//! R (the Fourier coefficients of the outline through the ridge,
//! [`super::cell_outline`]) is what blur made of the true outlines O;
//! drawing a trial set of outlines as the page shows membranes — thin lines
//! blurred by a Gaussian of the page's measured width — and fitting them
//! with the same chains and contacts gives B(O). The iteration
//! O ← O + (R − B(O)), started at O = R, moves every cell's outline until
//! its rendered ridge falls on the page's, all of an aggregate's cells
//! together (each one's ridge is bent by its neighbours').
//!
//! - The blur: one σ² for the aggregate, the smallest of its cells'
//!   measured free-ridge widths ([`RidgeFit::width2_px`], a fit of the mean
//!   profile across the free membrane): inside a rouleau a cell's rims lie
//!   near its neighbours', whose membranes widen its mean profile, and its
//!   tips or a doublet's far sides give the page's blur. (Scaling σ² each
//!   round until the rendered width matches the page's was tried: on the
//!   rendered sets it moved the simulated doublets' τ by +0.001 and the
//!   parametric ones' by −0.002, and it diverged where a width was read
//!   off a crowded rouleau; not used.)
//! - A wiggle of harmonic k (wavelength L/k on an outline of length L) is
//!   damped by g_k = exp(−σ²ω_k²/2), ω_k = 2πk/L, and after
//!   [`ITERATIONS`] rounds the page's wiggle comes out multiplied by
//!   Σ_{j ≤ ITERATIONS} (1 − g_k)^j: the gain [`Deblurred::gain`] with which
//!   the caller passes the noise of the page fit (a bootstrap) to the
//!   outline. A finite number of rounds keeps that gain bounded (the blur
//!   cannot be undone on scales it erased; noise there would be multiplied
//!   by 1/g_k).
//!
//! Written here: it drives the crate's own renderer canvas and ridge fit.

use super::cell_outline::{dense_outline, ridge_fit, CellInput, RidgeFit};
use crate::raster::Gray;
use crate::render::optics::Canvas;
use nalgebra::DVector;
use std::f64::consts::PI;

/// Rounds of the iteration: on a noise-free rendered doublet τ moves by
/// less than 0.002 between the third and the fifth round, while every
/// round raises the gain on the page's noise (module header).
pub(crate) const ITERATIONS: usize = 3;

/// Margin (pixels) of the drawing canvas beyond the blur's reach (4σ): the
/// chains start a pixel inside the ridge and its profiles reach 4 px.
const MARGIN_PX: f64 = 10.0;

/// Smallest and largest blur σ² (pixels²) a cell is drawn with.
const SIGMA2_PX: [f64; 2] = [0.25, 16.0];

/// One cell's deblurred outline.
pub(crate) struct Deblurred {
    /// Fourier coefficients of x(t) and y(t), as [`RidgeFit::cx`].
    pub(crate) cx: DVector<f64>,
    pub(crate) cy: DVector<f64>,
    /// Per harmonic (0 = the constant), the factor by which a change of the
    /// page fit changes the outline.
    pub(crate) gain: Vec<f64>,
}

/// Deblur one aggregate's outlines: `fits[k]` is the page fit of the cell
/// `inputs[k]`. A cell whose rendered ridge cannot be fitted keeps the
/// page fit from then on (gain 1).
pub(crate) fn deblur(
    fits: &[RidgeFit],
    inputs: &[&CellInput<'_>],
    pixel_um: f64,
) -> Vec<Deblurred> {
    let identity = || {
        fits.iter()
            .map(|f| Deblurred {
                cx: f.cx.clone(),
                cy: f.cy.clone(),
                gain: vec![1.0; f.k_max + 1],
            })
            .collect()
    };
    let Some(sigma2) = fits
        .iter()
        .map(|f| f.width2_px)
        .filter(|w| *w > 0.0)
        .min_by(f64::total_cmp)
        .map(|w| w.clamp(SIGMA2_PX[0], SIGMA2_PX[1]))
    else {
        // No free membrane to read the blur from.
        return identity();
    };
    let mut coeffs: Vec<(DVector<f64>, DVector<f64>)> =
        fits.iter().map(|f| (f.cx.clone(), f.cy.clone())).collect();
    let mut live = vec![true; fits.len()];
    for _ in 0..ITERATIONS {
        let dense: Vec<Vec<[f64; 2]>> = fits
            .iter()
            .zip(&coeffs)
            .map(|(f, (x, y))| dense_outline(x, y, f.k_max))
            .collect();
        let reach = sigma2.sqrt() * 4.0 + MARGIN_PX;
        let Some((image, origin)) = draw(&dense, sigma2, reach) else {
            return identity();
        };
        let local = |p: &[f64; 2]| [p[0] - origin[0], p[1] - origin[1]];
        for k in 0..fits.len() {
            if !live[k] {
                continue;
            }
            let chain: Vec<[f64; 2]> = inputs[k].chain.iter().map(local).collect();
            let contacts: Vec<Vec<[f64; 2]>> = inputs[k]
                .contacts_px
                .iter()
                .map(|c| c.iter().map(local).collect())
                .collect();
            let refs: Vec<&[[f64; 2]]> = contacts.iter().map(|c| c.as_slice()).collect();
            let again = ridge_fit(&chain, &refs, &image, pixel_um)
                .filter(|a| a.cx.len() == fits[k].cx.len());
            let Some(again) = again else {
                // Back to the page fit: a half-corrected outline is no better.
                live[k] = false;
                coeffs[k] = (fits[k].cx.clone(), fits[k].cy.clone());
                continue;
            };
            let (f, c) = (&fits[k], &mut coeffs[k]);
            let mut dx = &f.cx - &again.cx;
            let mut dy = &f.cy - &again.cy;
            dx[0] -= origin[0];
            dy[0] -= origin[1];
            c.0 += dx;
            c.1 += dy;
        }
    }
    fits.iter()
        .zip(coeffs)
        .zip(&live)
        .map(|((f, (cx, cy)), live)| {
            let length = outline_length(&dense_outline(&cx, &cy, f.k_max));
            let gain = (0..=f.k_max)
                .map(|k| {
                    if !*live || length <= 0.0 {
                        return 1.0;
                    }
                    let w = 2.0 * PI * k as f64 / length;
                    let g = (-0.5 * sigma2 * w * w).exp();
                    (0..=ITERATIONS).map(|j| (1.0 - g).powi(j as i32)).sum()
                })
                .collect();
            Deblurred { cx, cy, gain }
        })
        .collect()
}

/// The outlines drawn as thin lines blurred by a Gaussian of variance
/// `sigma2` on a canvas `reach` pixels beyond them; the canvas and its
/// origin on the page.
fn draw(dense: &[Vec<[f64; 2]>], sigma2: f64, reach: f64) -> Option<(Gray, [f64; 2])> {
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for p in dense.iter().flatten() {
        x0 = x0.min(p[0]);
        y0 = y0.min(p[1]);
        x1 = x1.max(p[0]);
        y1 = y1.max(p[1]);
    }
    if !(x0.is_finite() && y0.is_finite() && x1.is_finite() && y1.is_finite()) {
        return None;
    }
    let origin = [(x0 - reach).floor(), (y0 - reach).floor()];
    let width = ((x1 - origin[0]) + reach).ceil() as usize + 1;
    let height = ((y1 - origin[1]) + reach).ceil() as usize + 1;
    let mut canvas = Canvas::new(width, height);
    for d in dense {
        let pts: Vec<[f64; 2]> = d
            .iter()
            .map(|p| [p[0] - origin[0], p[1] - origin[1]])
            .collect();
        canvas.draw_closed(&pts, sigma2.sqrt(), 1.0);
    }
    let image = Gray {
        width,
        height,
        data: canvas.data,
    };
    Some((image, origin))
}

/// Length of a closed polyline (its units).
fn outline_length(p: &[[f64; 2]]) -> f64 {
    crate::measure::reduced_area::polygon_perimeter(p)
}
