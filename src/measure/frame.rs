//! The frame an interface is fitted in.
//!
//! docs/design.md ("Measuring a contact zone", Frame): a sigmoid's principal axis
//! is tilted against its chord, so fitting in the PCA frame loses about a
//! third of a micron of amplitude even on exact geometry. The default is the
//! chord frame: origin at the first end point (a junction), x along the line
//! to the last end point, y perpendicular (counter-clockwise from x). The PCA
//! frame (origin at the centroid, x along the principal axis, oriented like
//! the chord) is kept as an option.

use serde::{Deserialize, Serialize};

/// Which frame the sine is fitted in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum FitFrame {
    /// x along the chord between the interface's two end points (default).
    #[default]
    Chord,
    /// x along the principal axis of the interface points.
    Pca,
}

/// A rigid 2D frame: origin and unit x axis (y is x turned by +90°).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Origin in the input coordinates.
    pub(crate) origin: [f64; 2],
    /// Unit x axis in the input coordinates.
    pub(crate) axis: [f64; 2],
}

impl Frame {
    /// The frame of `points` (ordered along the curve) of the given kind.
    /// Returns `None` for fewer than two distinct points.
    pub(crate) fn of(points: &[[f64; 2]], kind: FitFrame) -> Option<Frame> {
        let (first, last) = (*points.first()?, *points.last()?);
        let chord = [last[0] - first[0], last[1] - first[1]];
        let len = chord[0].hypot(chord[1]);
        if !(len > 0.0) {
            return None;
        }
        let chord_axis = [chord[0] / len, chord[1] / len];
        match kind {
            FitFrame::Chord => Some(Frame {
                origin: first,
                axis: chord_axis,
            }),
            FitFrame::Pca => {
                let axis = principal_axis(points)?;
                // Orient like the chord so x still runs from the first end point to the last.
                let dot = axis[0] * chord_axis[0] + axis[1] * chord_axis[1];
                let axis = if dot < 0.0 {
                    [-axis[0], -axis[1]]
                } else {
                    axis
                };
                Some(Frame {
                    origin: first,
                    axis,
                })
            }
        }
    }

    /// Coordinates of `p` in this frame.
    pub(crate) fn to_local(self, p: [f64; 2]) -> [f64; 2] {
        let d = [p[0] - self.origin[0], p[1] - self.origin[1]];
        [
            d[0] * self.axis[0] + d[1] * self.axis[1],
            -d[0] * self.axis[1] + d[1] * self.axis[0],
        ]
    }

    /// Input coordinates of the local point `q`.
    pub(crate) fn to_global(self, q: [f64; 2]) -> [f64; 2] {
        [
            self.origin[0] + q[0] * self.axis[0] - q[1] * self.axis[1],
            self.origin[1] + q[0] * self.axis[1] + q[1] * self.axis[0],
        ]
    }

    /// All of `points` in this frame.
    pub(crate) fn localize(&self, points: &[[f64; 2]]) -> Vec<[f64; 2]> {
        points.iter().map(|&p| self.to_local(p)).collect()
    }
}

/// Unit eigenvector of the largest eigenvalue of the points' covariance.
fn principal_axis(points: &[[f64; 2]]) -> Option<[f64; 2]> {
    let n = points.len() as f64;
    let (mx, my) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), p| (a + p[0], b + p[1]));
    let (mx, my) = (mx / n, my / n);
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in points {
        let (dx, dy) = (p[0] - mx, p[1] - my);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    // Angle of the major axis of a symmetric 2x2 matrix.
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let axis = [angle.cos(), angle.sin()];
    (sxx + syy > 0.0).then_some(axis)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chord_frame_maps_end_points_to_the_x_axis() {
        let pts = [[1.0, 1.0], [2.0, 3.0], [3.0, 3.0]];
        let f = Frame::of(&pts, FitFrame::Chord).unwrap();
        let a = f.to_local(pts[0]);
        let b = f.to_local(pts[2]);
        assert!(a[0].abs() < 1e-12 && a[1].abs() < 1e-12);
        assert!((b[0] - 8f64.sqrt()).abs() < 1e-12 && b[1].abs() < 1e-12);
        let g = f.to_global(f.to_local([0.3, -2.0]));
        assert!((g[0] - 0.3).abs() < 1e-12 && (g[1] + 2.0).abs() < 1e-12);
        // (2,3) lies left of the chord (1,1)->(3,3): positive local y.
        assert!(f.to_local(pts[1])[1] > 0.0);
    }

    #[test]
    fn pca_axis_of_a_tilted_line() {
        let pts: Vec<[f64; 2]> = (0..10).map(|i| [i as f64, 0.5 * i as f64]).collect();
        let f = Frame::of(&pts, FitFrame::Pca).unwrap();
        let expected = [2.0 / 5f64.sqrt(), 1.0 / 5f64.sqrt()];
        assert!((f.axis[0] - expected[0]).abs() < 1e-12 && (f.axis[1] - expected[1]).abs() < 1e-12);
        assert!(Frame::of(&[[1.0, 1.0], [1.0, 1.0]], FitFrame::Chord).is_none());
    }
}
