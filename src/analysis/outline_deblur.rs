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
//!   measured free-ridge widths ([`super::cell_outline::RidgeFit::blur_sigma2_px2`], a fit of the mean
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

use super::cell_outline::{dense_outline, ridge_fit, PageCell, MAX_BLUR_SIGMA2_PX2};
use crate::measure::reduced_area::polygon_perimeter;
use crate::raster::Gray;
use crate::render::optics::Canvas;
use nalgebra::DVector;
use std::f64::consts::PI;

/// Rounds of the iteration: on a noise-free rendered doublet (τ 0.61 and
/// 0.64, three rotations) τ is within 0.005 of the truth after three rounds
/// and moves by at most 0.003 up to the fifth; two rounds left the
/// parametric renders' τ up to 0.002 further off; every round raises the
/// gain on the page's noise (module header). Measured by rebuilding with
/// 2 and 5 rounds; no test runs other counts.
const ITERATIONS: usize = 3;

/// Margin (pixels) of the drawing canvas beyond the blur's reach (4σ): the
/// chains start a pixel inside the ridge and its profiles reach 4 px.
const MARGIN_PX: f64 = 10.0;

/// Smallest blur σ² (pixels²) an aggregate is drawn with (the largest is
/// what a profile can read, [`MAX_BLUR_SIGMA2_PX2`]).
const MIN_SIGMA2_PX2: f64 = 0.25;

/// One cell's deblurred outline.
pub(crate) struct Deblurred {
    /// Fourier coefficients of x(t) and y(t), as the page fit's.
    pub(crate) cx: DVector<f64>,
    pub(crate) cy: DVector<f64>,
    /// Per harmonic (0 = the constant), the factor by which a change of the
    /// page fit changes the outline.
    pub(crate) gain: Vec<f64>,
}

/// Deblur one aggregate's outlines, `cells` fitted on the page. Without a
/// blur to draw with (no cell with a free membrane) or when the outlines
/// cannot be drawn (a non-finite point), every cell keeps its page fit
/// (gain 1).
pub(crate) fn deblur(cells: &[PageCell<'_>]) -> Vec<Deblurred> {
    let identity = || {
        cells
            .iter()
            .map(|c| Deblurred {
                cx: c.fit.cx.clone(),
                cy: c.fit.cy.clone(),
                gain: vec![1.0; c.frame.k_max + 1],
            })
            .collect()
    };
    let Some(sigma2_px2) = cells
        .iter()
        .map(|c| c.fit.blur_sigma2_px2)
        .filter(|w| *w > 0.0)
        .min_by(f64::total_cmp)
        .map(|w| w.clamp(MIN_SIGMA2_PX2, MAX_BLUR_SIGMA2_PX2))
    else {
        return identity();
    };
    let reach_px = sigma2_px2.sqrt() * 4.0 + MARGIN_PX;
    let mut coeffs: Vec<(DVector<f64>, DVector<f64>)> = cells
        .iter()
        .map(|c| (c.fit.cx.clone(), c.fit.cy.clone()))
        .collect();
    for _ in 0..ITERATIONS {
        let dense: Vec<Vec<[f64; 2]>> = cells
            .iter()
            .zip(&coeffs)
            .map(|(c, (x, y))| dense_outline(x, y, c.frame.k_max))
            .collect();
        let Some((image, origin_px)) = draw(&dense, sigma2_px2, reach_px) else {
            return identity();
        };
        let local = |p: &[f64; 2]| [p[0] - origin_px[0], p[1] - origin_px[1]];
        for (cell, c) in cells.iter().zip(coeffs.iter_mut()) {
            let chain: Vec<[f64; 2]> = cell.input.chain.iter().map(local).collect();
            let contacts: Vec<Vec<[f64; 2]>> = cell
                .input
                .contacts_px
                .iter()
                .map(|c| c.iter().map(local).collect())
                .collect();
            let refs: Vec<&[[f64; 2]]> = contacts.iter().map(|c| c.as_slice()).collect();
            // The page's frame: a chain moved by whole pixels keeps its
            // normals and its basis.
            let again = ridge_fit(&cell.frame, &chain, &refs, &image);
            let mut dx = &cell.fit.cx - &again.cx;
            let mut dy = &cell.fit.cy - &again.cy;
            // The drawing's fit is in canvas coordinates.
            dx[0] -= origin_px[0];
            dy[0] -= origin_px[1];
            c.0 += dx;
            c.1 += dy;
        }
    }
    cells
        .iter()
        .zip(coeffs)
        .map(|(cell, (cx, cy))| {
            let k_max = cell.frame.k_max;
            let length_px = polygon_perimeter(&dense_outline(&cx, &cy, k_max));
            let gain = (0..=k_max)
                .map(|k| {
                    if length_px <= 0.0 {
                        return 1.0;
                    }
                    let w = 2.0 * PI * k as f64 / length_px;
                    let g = (-0.5 * sigma2_px2 * w * w).exp();
                    (0..=ITERATIONS).map(|j| (1.0 - g).powi(j as i32)).sum()
                })
                .collect();
            Deblurred { cx, cy, gain }
        })
        .collect()
}

/// The outlines drawn as thin lines blurred by a Gaussian of variance
/// `sigma2_px2` on a canvas `reach_px` beyond them; the canvas and its
/// origin on the page (`None` when a point is not finite).
fn draw(dense: &[Vec<[f64; 2]>], sigma2_px2: f64, reach_px: f64) -> Option<(Gray, [f64; 2])> {
    let (mut x0, mut y0) = (f64::INFINITY, f64::INFINITY);
    let (mut x1, mut y1) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
    for p in dense.iter().flatten() {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return None;
        }
        x0 = x0.min(p[0]);
        y0 = y0.min(p[1]);
        x1 = x1.max(p[0]);
        y1 = y1.max(p[1]);
    }
    if !(x0.is_finite() && y0.is_finite()) {
        return None;
    }
    let origin = [(x0 - reach_px).floor(), (y0 - reach_px).floor()];
    let width = ((x1 - origin[0]) + reach_px).ceil() as usize + 1;
    let height = ((y1 - origin[1]) + reach_px).ceil() as usize + 1;
    let mut canvas = Canvas::new(width, height);
    for d in dense {
        let pts: Vec<[f64; 2]> = d
            .iter()
            .map(|p| [p[0] - origin[0], p[1] - origin[1]])
            .collect();
        canvas.draw_closed(&pts, sigma2_px2.sqrt(), 1.0);
    }
    let image = Gray {
        width,
        height,
        data: canvas.data,
    };
    Some((image, origin))
}
