//! A cell's 2D geometry from its closed membrane contour: area (shoelace),
//! perimeter, the reduced area τ = 4π·area/perimeter² (1 for a circle; the
//! simulator's definition for a 2D section, paper Methods "Simulations"),
//! the Feret diameter and the thickness across it. Shared by the renderer's
//! truth (the contour a cell was drawn from) and the image side (the fitted
//! outline of [`crate::analysis::cell_outline`]), so both say τ the same way.

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Geometry of one closed cell contour (µm).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CellGeometry {
    /// Enclosed area (µm²).
    pub area_um2: f64,
    /// Perimeter (µm).
    pub perimeter_um: f64,
    /// Reduced area 4π·area/perimeter².
    pub tau: f64,
    /// Largest distance between two contour points (µm).
    pub diameter_um: f64,
    /// Extent of the contour perpendicular to that diameter (µm).
    pub thickness_um: f64,
}

/// Signed shoelace area of a closed polygon (the last point joins the
/// first; positive when counter-clockwise in x-right, y-up axes).
pub(crate) fn signed_polygon_area(p: &[[f64; 2]]) -> f64 {
    let n = p.len();
    0.5 * (0..n)
        .map(|i| {
            let (a, b) = (p[i], p[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
}

/// Absolute shoelace area of a closed polygon.
pub(crate) fn polygon_area(p: &[[f64; 2]]) -> f64 {
    signed_polygon_area(p).abs()
}

/// Area centroid of a closed polygon (its vertex mean when degenerate).
pub(crate) fn polygon_centroid(p: &[[f64; 2]]) -> [f64; 2] {
    let n = p.len();
    let (mut a, mut cx, mut cy) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let (u, v) = (p[i], p[(i + 1) % n]);
        let w = u[0] * v[1] - v[0] * u[1];
        a += w;
        cx += (u[0] + v[0]) * w;
        cy += (u[1] + v[1]) * w;
    }
    if a.abs() > 1e-12 {
        [cx / (3.0 * a), cy / (3.0 * a)]
    } else {
        let m = n.max(1) as f64;
        [
            p.iter().map(|q| q[0]).sum::<f64>() / m,
            p.iter().map(|q| q[1]).sum::<f64>() / m,
        ]
    }
}

/// Perimeter of a closed polygon.
pub(crate) fn polygon_perimeter(p: &[[f64; 2]]) -> f64 {
    let n = p.len();
    (0..n)
        .map(|i| {
            let (a, b) = (p[i], p[(i + 1) % n]);
            (b[0] - a[0]).hypot(b[1] - a[1])
        })
        .sum()
}

/// The reduced area of a closed polygon.
pub(crate) fn reduced_area(area: f64, perimeter: f64) -> f64 {
    4.0 * PI * area / (perimeter * perimeter)
}

impl CellGeometry {
    /// Geometry of the closed polygon `p` (µm; at least 3 points, else `None`).
    pub fn of_polygon(p: &[[f64; 2]]) -> Option<Self> {
        if p.len() < 3 {
            return None;
        }
        let area_um2 = polygon_area(p);
        let perimeter_um = polygon_perimeter(p);
        if !(area_um2 > 0.0 && perimeter_um > 0.0) {
            return None;
        }
        let (mut best, mut ends) = (0.0f64, (p[0], p[0]));
        for (i, a) in p.iter().enumerate() {
            for b in &p[i + 1..] {
                let d = (a[0] - b[0]).hypot(a[1] - b[1]);
                if d > best {
                    best = d;
                    ends = (*a, *b);
                }
            }
        }
        let n = [
            -(ends.1[1] - ends.0[1]) / best.max(1e-12),
            (ends.1[0] - ends.0[0]) / best.max(1e-12),
        ];
        let (lo, hi) = p
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), q| {
                let v = q[0] * n[0] + q[1] * n[1];
                (l.min(v), h.max(v))
            });
        Some(CellGeometry {
            area_um2,
            perimeter_um,
            tau: reduced_area(area_um2, perimeter_um),
            diameter_um: best,
            thickness_um: hi - lo,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ellipse(a: f64, b: f64, n: usize) -> Vec<[f64; 2]> {
        (0..n)
            .map(|k| {
                let t = 2.0 * PI * k as f64 / n as f64;
                [a * t.cos(), b * t.sin()]
            })
            .collect()
    }

    #[test]
    fn circle_has_tau_one_and_ellipse_matches_ramanujan() {
        let c = CellGeometry::of_polygon(&ellipse(3.0, 3.0, 4000)).unwrap();
        assert!((c.tau - 1.0).abs() < 1e-5, "{c:?}");
        assert!((c.area_um2 - PI * 9.0).abs() < 1e-3);
        let (a, b) = (4.0, 1.2);
        let e = CellGeometry::of_polygon(&ellipse(a, b, 4000)).unwrap();
        let h = ((a - b) / (a + b)).powi(2);
        let p = PI * (a + b) * (1.0 + 3.0 * h / (10.0 + (4.0 - 3.0 * h).sqrt()));
        assert!(
            (e.perimeter_um - p).abs() < 1e-4,
            "{} vs {p}",
            e.perimeter_um
        );
        assert!((e.tau - 4.0 * PI * PI * a * b / (p * p)).abs() < 1e-5);
        assert!((e.diameter_um - 2.0 * a).abs() < 1e-6);
        assert!((e.thickness_um - 2.0 * b).abs() < 1e-6);
        let shifted: Vec<[f64; 2]> = ellipse(a, b, 999)
            .iter()
            .map(|q| [q[0] + 2.0, q[1] - 1.0])
            .collect();
        let c = polygon_centroid(&shifted);
        assert!(
            (c[0] - 2.0).abs() < 1e-9 && (c[1] + 1.0).abs() < 1e-9,
            "{c:?}"
        );
    }

    #[test]
    fn degenerate_polygons_have_no_geometry() {
        assert!(CellGeometry::of_polygon(&[[0.0, 0.0], [1.0, 0.0]]).is_none());
        assert!(CellGeometry::of_polygon(&[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]).is_none());
    }
}
