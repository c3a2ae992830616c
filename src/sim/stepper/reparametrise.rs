//! After each accepted step of the Stokes relaxation (module header of
//! `stepper`): equal-arclength reparametrisation (spectral) with a weak
//! anti-aliasing filter, then a normal displacement (a + b(c − c̄)) n that
//! restores each cell's area and perimeter (Newton on a, b).

use crate::error::{Error, Result};
use crate::sim::geometry::{Curve, Spectral};
use rustfft::num_complex::Complex;
use std::f64::consts::PI;

/// Each curve reparametrised and corrected onto its (perimeter, area)
/// target exactly, as a run starts: a sampled initial shape misses its
/// targets by its resolution.
pub(crate) fn onto_targets(curves: &[Curve], targets: &[(f64, f64)]) -> Result<Vec<Curve>> {
    curves
        .iter()
        .zip(targets)
        .enumerate()
        .map(|(i, (c, &(l, a)))| {
            reparametrise_and_correct(c, a, l)
                .map(|r| r.0)
                .map_err(|m| Error::Simulation {
                    step: 0,
                    cell: Some(i),
                    message: m,
                })
        })
        .collect()
}

/// Equal-arclength reparametrisation, anti-aliasing filter, and the
/// area/perimeter correction to `a0`, `l0` (any length unit); returns the
/// curve and the relative size of the correction. Errors say why (blow-up,
/// non-positive area).
pub(crate) fn reparametrise_and_correct(
    c: &Curve,
    a0: f64,
    l0: f64,
) -> std::result::Result<(Curve, f64), String> {
    if !c.is_finite() {
        return Err("non-finite shape (blow-up)".into());
    }
    let n = c.len();
    let eq = c.equal_arclength(n);
    let sp = Spectral::new(n);
    let filt = |k: i64| {
        Complex::new(
            (-36.0 * (k.abs() as f64 / (n as f64 / 2.0)).powi(36)).exp(),
            0.0,
        )
    };
    let mut cur = Curve::new(sp.apply_symbol(&eq.x, filt), sp.apply_symbol(&eq.y, filt));
    let (a_start, l_start) = (cur.area(), cur.perimeter());
    if a_start.is_nan() || a_start <= 0.0 {
        return Err("cell area became non-positive (self-intersection or blow-up)".into());
    }
    for _ in 0..4 {
        let g = cur.geometry_with(&sp);
        let (a, l) = (cur.area(), cur.perimeter());
        let (da, dl) = (a0 - a, l0 - l);
        if da.abs() < 1e-15 * a0 && dl.abs() < 1e-15 * l0 {
            break;
        }
        let h = 2.0 * PI / n as f64;
        let cbar = 2.0 * PI / l;
        let m2: f64 = (0..n)
            .map(|k| g.curvature[k] * (g.curvature[k] - cbar) * g.speed[k] * h)
            .sum();
        let alpha = da / l;
        let beta = if m2.abs() > 1e-12 * cbar * cbar * l {
            (dl - 2.0 * PI * alpha) / m2
        } else {
            0.0
        };
        let disp: Vec<f64> = (0..n)
            .map(|k| alpha + beta * (g.curvature[k] - cbar))
            .collect();
        cur = Curve::new(
            (0..n).map(|k| cur.x[k] + disp[k] * g.nx[k]).collect(),
            (0..n).map(|k| cur.y[k] + disp[k] * g.ny[k]).collect(),
        );
    }
    let corr = ((a_start - a0) / a0).abs().max(((l_start - l0) / l0).abs());
    Ok((cur, corr))
}
