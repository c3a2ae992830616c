//! Initial cell shapes: an ellipse of given reduced area, a discocyte-like
//! (biconcave) outline, or an outline read from a contour file. Every shape
//! has effective radius R0 = √(S/π) (paper: 3 µm), is counter-clockwise,
//! centred on the origin, and parametrised by equal arclength.
//!
//! The ellipse reaches any τ ∈ (0, 1); the discocyte family
//! x = a cos t, y = b sin t (δ + (1 − δ) cos² t), δ = 0.3, only τ in a
//! bounded window (its τ is limited by the dimple), and asks for anything
//! else are errors, not silently different shapes.

use super::geometry::{is_fft_friendly, Curve};
use crate::error::{Error, Result};
use crate::io::contours::CellContour;
use std::f64::consts::PI;

/// Smallest number of points per cell the simulator accepts.
pub(crate) const MIN_POINTS: usize = 16;

/// Check a point count: at least [`MIN_POINTS`], even, and FFT-friendly.
pub(crate) fn check_points(n: usize) -> Result<()> {
    if n < MIN_POINTS || n % 2 == 1 || !is_fft_friendly(n) {
        return Err(Error::invalid(
            "n",
            n,
            format!("need an even FFT-friendly size (2^a 3^b 5^c) of at least {MIN_POINTS}, e.g. 64, 128, 256"),
        ));
    }
    Ok(())
}

fn check_tau(tau: f64) -> Result<()> {
    if tau.is_finite() && tau > 0.0 && tau < 1.0 {
        Ok(())
    } else {
        Err(Error::invalid(
            "tau",
            tau,
            "a reduced area must lie in (0, 1)",
        ))
    }
}

/// Sample a parametric outline densely, scale it to area πR0², and return
/// `n` equal-arclength points.
fn finish(mut param: impl FnMut(f64) -> [f64; 2], r0: f64, n: usize) -> Curve {
    let m = (8 * n).max(1024);
    let (mut x, mut y) = (Vec::with_capacity(m), Vec::with_capacity(m));
    for j in 0..m {
        let p = param(2.0 * PI * j as f64 / m as f64);
        x.push(p[0]);
        y.push(p[1]);
    }
    let fine = Curve::new(x, y);
    let s = (PI * r0 * r0 / fine.area()).sqrt();
    fine.scaled(s).equal_arclength(n)
}

/// Samples of the ellipse perimeter quadrature: (sin t, cos t) at
/// t = 2πj/m, computed once per [`ellipse`] call (the bisection evaluates
/// τ(q) some 55 times on the same nodes).
fn ellipse_nodes() -> Vec<(f64, f64)> {
    let m = 4096;
    (0..m)
        .map(|j| (2.0 * PI * j as f64 / m as f64).sin_cos())
        .collect()
}

/// Reduced area of the ellipse with semi-axes q and 1/q, on the nodes of
/// [`ellipse_nodes`].
fn ellipse_tau(q: f64, nodes: &[(f64, f64)]) -> f64 {
    let per: f64 = nodes
        .iter()
        .map(|&(s, c)| (q * s).hypot(c / q))
        .sum::<f64>()
        * 2.0
        * PI
        / nodes.len() as f64;
    4.0 * PI * PI / (per * per)
}

/// An ellipse of reduced area `tau` and effective radius `r0`, long axis
/// along x, `n` points.
pub fn ellipse(tau: f64, r0: f64, n: usize) -> Result<Curve> {
    check_tau(tau)?;
    check_points(n)?;
    if !(r0.is_finite() && r0 > 0.0) {
        return Err(Error::invalid("r0", r0, "must be > 0"));
    }
    if tau < 0.05 {
        return Err(Error::invalid(
            "tau",
            tau,
            "below 0.05 the ellipse is a needle the grid cannot resolve",
        ));
    }
    // τ(q) decreases from 1 at q = 1; bisection on q.
    let nodes = ellipse_nodes();
    let (mut lo, mut hi) = (1.0_f64, 2.0_f64);
    while ellipse_tau(hi, &nodes) > tau {
        hi *= 2.0;
    }
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        // The bracket is two adjacent floats: further halvings change nothing.
        if mid == lo || mid == hi {
            break;
        }
        if ellipse_tau(mid, &nodes) > tau {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let q = 0.5 * (lo + hi);
    Ok(finish(|t| [q * t.cos(), t.sin() / q], r0, n))
}

const DIMPLE: f64 = 0.3;

fn discocyte_param(aspect: f64) -> impl Fn(f64) -> [f64; 2] {
    move |t: f64| {
        let c = t.cos();
        [c, aspect * t.sin() * (DIMPLE + (1.0 - DIMPLE) * c * c)]
    }
}

fn discocyte_tau(aspect: f64) -> f64 {
    let f = discocyte_param(aspect);
    let m = 1024;
    let pts: Vec<[f64; 2]> = (0..m).map(|j| f(2.0 * PI * j as f64 / m as f64)).collect();
    Curve::new(
        pts.iter().map(|p| p[0]).collect(),
        pts.iter().map(|p| p[1]).collect(),
    )
    .reduced_area()
}

/// A discocyte-like (biconcave) outline of reduced area `tau`, effective
/// radius `r0`, `n` points. Only τ within the family's window (about
/// 0.35–0.8) is reachable; others are an error.
pub(crate) fn discocyte(tau: f64, r0: f64, n: usize) -> Result<Curve> {
    check_tau(tau)?;
    check_points(n)?;
    // τ grows with the aspect b/a up to a maximum; scan, then bisect the rising part.
    let grid: Vec<f64> = (1..=40).map(|k| 0.05 * k as f64).collect();
    let taus: Vec<f64> = grid.iter().map(|&a| discocyte_tau(a)).collect();
    let (imax, tmax) = taus.iter().enumerate().fold(
        (0, 0.0),
        |acc, (i, &t)| if t > acc.1 { (i, t) } else { acc },
    );
    if tau < taus[0] || tau > tmax {
        return Err(Error::invalid(
            "tau",
            tau,
            format!(
                "the discocyte shape reaches only {:.3}..{:.3}; use the ellipse",
                taus[0], tmax
            ),
        ));
    }
    let k = (1..=imax).find(|&k| taus[k] >= tau).unwrap_or(imax);
    let (mut lo, mut hi) = (if k == 0 { grid[0] } else { grid[k - 1] }, grid[k]);
    for _ in 0..50 {
        let mid = 0.5 * (lo + hi);
        if discocyte_tau(mid) < tau {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(finish(discocyte_param(0.5 * (lo + hi)), r0, n))
}

/// A cell outline from a contour file (µm), converted to metres, centred on
/// its centroid when `centre` is set, and re-sampled to `n` equal-arclength
/// points. The polyline is first resampled by arclength and smoothed by a
/// spectral low-pass (its corners are not physical), so its τ can differ from
/// the polygon's by a little; the curve's own τ is what the run uses.
pub(crate) fn from_contour(contour: &CellContour, n: usize, centre: bool) -> Result<Curve> {
    check_points(n)?;
    let p = &contour.points_um;
    if p.len() < 3 {
        return Err(Error::invalid(
            "contour",
            p.len(),
            "needs at least 3 points",
        ));
    }
    // Linear interpolation by arclength onto m points.
    let m = (4 * n).max(4 * p.len()).next_power_of_two();
    let mut cum = vec![0.0];
    for i in 0..p.len() {
        let (a, b) = (p[i], p[(i + 1) % p.len()]);
        cum.push(cum[i] + (b[0] - a[0]).hypot(b[1] - a[1]));
    }
    let total = cum[p.len()];
    let (mut x, mut y) = (Vec::with_capacity(m), Vec::with_capacity(m));
    let mut seg = 0;
    for j in 0..m {
        let s = total * j as f64 / m as f64;
        while cum[seg + 1] < s {
            seg += 1;
        }
        let (a, b) = (p[seg], p[(seg + 1) % p.len()]);
        let w = (s - cum[seg]) / (cum[seg + 1] - cum[seg]).max(f64::MIN_POSITIVE);
        x.push((a[0] + w * (b[0] - a[0])) * 1e-6);
        y.push((a[1] + w * (b[1] - a[1])) * 1e-6);
    }
    // Low-pass to the resolution of the target grid (keep |k| < n/3).
    let fine = Curve::new(x, y);
    let coarse = fine.resample((2 * n / 3) & !1).resample(4 * n);
    let mut c = coarse.equal_arclength(n);
    if c.area() <= 0.0 || !c.is_finite() {
        return Err(Error::invalid(
            "contour",
            contour.cell,
            "outline encloses no area or self-intersects",
        ));
    }
    if centre {
        let g = c.centroid();
        c = c.translated(-g[0], -g[1]);
    }
    Ok(c)
}

/// Curve in metres → contour in µm for cell `cell`.
pub(crate) fn to_contour(curve: &Curve, cell: usize) -> CellContour {
    CellContour {
        cell,
        points_um: curve
            .x
            .iter()
            .zip(&curve.y)
            .map(|(x, y)| [x * 1e6, y * 1e6])
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ellipse_has_requested_tau_and_r0() {
        for &tau in &[0.4, 0.65, 0.95] {
            let c = ellipse(tau, 3e-6, 128).unwrap();
            // τ = 0.4 has sharp tips: 128 points resolve them to ~1e-5.
            assert!(
                (c.reduced_area() - tau).abs() < 5e-5,
                "tau {}",
                c.reduced_area()
            );
            assert!((c.area() - PI * 9e-12).abs() < 1e-5 * PI * 9e-12);
            assert!(c.area() > 0.0);
            // L = 2π R0/√τ
            assert!((c.perimeter() - 2.0 * PI * 3e-6 / tau.sqrt()).abs() < 3e-5 * c.perimeter());
        }
        assert!(ellipse(1.2, 3e-6, 128).is_err());
        assert!(ellipse(0.65, 3e-6, 127).is_err());
        assert!(ellipse(0.65, 3e-6, 8).is_err());
    }

    #[test]
    fn discocyte_is_biconcave() {
        let c = discocyte(0.6, 3e-6, 128).unwrap();
        assert!((c.reduced_area() - 0.6).abs() < 1e-6);
        let g = c.geometry();
        assert!(g.curvature.iter().any(|&k| k < 0.0), "has a dimple");
        assert!(discocyte(0.97, 3e-6, 128).is_err());
    }

    #[test]
    fn contour_round_trip() {
        let c = ellipse(0.7, 3e-6, 256).unwrap();
        let back = from_contour(&to_contour(&c, 0), 64, true).unwrap();
        assert!((back.reduced_area() - 0.7).abs() < 1e-4);
    }
}
