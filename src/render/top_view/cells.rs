//! The cells of a top view: what a confocal section just above the cover
//! slip shows of a sedimented RBC (paper, "Microscopic aggregation index";
//! Fig. 8a).
//!
//! - a **discocyte** lying flat: its rim is cut where the membrane is
//!   steep, a bright closed line (a circle), and the flat bottom membrane
//!   on the glass glows inside it, brightest in the annulus under the rim
//!   and dimmer in the dimple, which lifts off the glass;
//! - a **tilted** discocyte: the same seen obliquely, an ellipse;
//! - a **crenated** cell (echinocyte-like): a circle with `spicules`
//!   bumps, r(θ) = R (1 + a sin(kθ + φ));
//! - a cell **on edge** (alone, or in a rouleau lying on its side): the
//!   section contains the cell's axis, so it shows the side-view outline
//!   (`render::shapes`), with little glow inside.
//!
//! The inside's glow is `centre_glow + (rim_glow − centre_glow) ·
//! smoothstep((ρ − 0.35) / 0.5)` of the membrane's peak, ρ the point's
//! radius relative to the base shape's (0 at the centre, 1 on the rim);
//! on-edge cells glow uniformly at `rim_glow`. Each cell carries its own
//! brightness (stain uptake, focus), a factor on its membrane and glow.

use super::geometry::{clip_half_plane, Outline};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// What a cell is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub(crate) enum CellKind {
    /// A discocyte lying flat.
    Discocyte,
    /// A discocyte seen obliquely (an ellipse).
    Tilted,
    /// A crenated cell.
    Crenated,
    /// A cell standing on its edge (alone or in a rouleau on its side).
    OnEdge,
}

impl CellKind {
    /// Table name.
    pub(crate) fn as_str(&self) -> &'static str {
        match self {
            CellKind::Discocyte => "discocyte",
            CellKind::Tilted => "tilted",
            CellKind::Crenated => "crenated",
            CellKind::OnEdge => "on-edge",
        }
    }
}

/// The undeformed shape, in the image frame (µm), about the cell's centre.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", tag = "shape")]
pub(crate) enum BaseShape {
    /// An ellipse of semi-axes `a_um` ≥ `b_um`, its `a` axis at `angle_rad` from x.
    Ellipse {
        /// Semi-major axis (µm).
        a_um: f64,
        /// Semi-minor axis (µm).
        b_um: f64,
        /// Direction of the major axis (rad, from x towards y).
        angle_rad: f64,
    },
    /// r(θ) = R (1 + amplitude · sin(spicules · θ + phase)).
    Crenated {
        /// Mean radius (µm).
        radius_um: f64,
        /// Number of bumps.
        spicules: u32,
        /// Relative bump amplitude.
        amplitude: f64,
        /// Phase (rad).
        phase_rad: f64,
    },
    /// A side-view outline (given, not parametric).
    SideView,
}

/// One cell of a field.
#[derive(Debug, Clone, PartialEq)]
pub struct TopCell {
    /// Kind.
    pub(crate) kind: CellKind,
    /// Centre of the base shape (image µm).
    pub(crate) centre_um: [f64; 2],
    /// Base shape.
    pub(crate) shape: BaseShape,
    /// The drawn membrane (image µm), flattened where it touches a neighbour.
    pub outline_um: Outline,
    /// Brightness factor on the membrane and the glow.
    pub(crate) brightness: f64,
    /// Glow under the rim (fraction of the membrane's peak).
    pub(crate) rim_glow: f64,
    /// Glow at the centre (fraction of the membrane's peak).
    pub(crate) centre_glow: f64,
    /// The generator's object (cluster, rouleau, pair or single) it belongs to.
    pub(crate) particle: usize,
}

/// Outline vertex spacing (µm): fine against the PSF (σ ≥ 0.15 µm).
const STEP_UM: f64 = 0.08;

impl BaseShape {
    /// The closed outline about `centre` (image µm).
    pub(crate) fn outline(&self, centre: [f64; 2]) -> Outline {
        match *self {
            BaseShape::Ellipse {
                a_um,
                b_um,
                angle_rad,
            } => {
                let per =
                    PI * (3.0 * (a_um + b_um) - ((3.0 * a_um + b_um) * (a_um + 3.0 * b_um)).sqrt());
                let n = ((per / STEP_UM).ceil() as usize).max(64);
                let (s, c) = angle_rad.sin_cos();
                (0..n)
                    .map(|i| {
                        let t = 2.0 * PI * i as f64 / n as f64;
                        let (x, y) = (a_um * t.cos(), b_um * t.sin());
                        [centre[0] + c * x - s * y, centre[1] + s * x + c * y]
                    })
                    .collect()
            }
            BaseShape::Crenated {
                radius_um,
                spicules,
                amplitude,
                ..
            } => {
                let n = (((2.0 * PI * radius_um * (1.0 + 4.0 * amplitude * spicules as f64))
                    / STEP_UM)
                    .ceil() as usize)
                    .max(64);
                (0..n)
                    .map(|i| {
                        let t = 2.0 * PI * i as f64 / n as f64;
                        let r = self.radius_at(t);
                        [centre[0] + r * t.cos(), centre[1] + r * t.sin()]
                    })
                    .collect()
            }
            BaseShape::SideView => Vec::new(),
        }
    }

    /// Radius of the base shape in the direction `theta` (image frame).
    pub(crate) fn radius_at(&self, theta: f64) -> f64 {
        match *self {
            BaseShape::Ellipse {
                a_um,
                b_um,
                angle_rad,
            } => {
                let t = theta - angle_rad;
                let (s, c) = t.sin_cos();
                a_um * b_um / ((b_um * c).powi(2) + (a_um * s).powi(2)).sqrt()
            }
            BaseShape::Crenated {
                radius_um,
                spicules,
                amplitude,
                phase_rad,
            } => radius_um * (1.0 + amplitude * (spicules as f64 * theta + phase_rad).sin()),
            BaseShape::SideView => 0.0,
        }
    }

    /// Relative radius ρ of the point `d` (offset from the centre, µm).
    pub(crate) fn relative_radius(&self, d: [f64; 2]) -> f64 {
        match *self {
            BaseShape::Ellipse {
                a_um,
                b_um,
                angle_rad,
            } => {
                let (s, c) = angle_rad.sin_cos();
                let (x, y) = (c * d[0] + s * d[1], -s * d[0] + c * d[1]);
                ((x / a_um).powi(2) + (y / b_um).powi(2)).sqrt()
            }
            BaseShape::Crenated { .. } => {
                let r = d[0].hypot(d[1]);
                r / self.radius_at(d[1].atan2(d[0])).max(1e-9)
            }
            BaseShape::SideView => 1.0,
        }
    }
}

impl TopCell {
    /// The glow at image point `p` (µm) inside the cell, as a fraction of
    /// the membrane's peak, before the brightness factor.
    pub(crate) fn glow_at(&self, p: [f64; 2]) -> f64 {
        if self.shape == BaseShape::SideView {
            return self.rim_glow;
        }
        let rho = self
            .shape
            .relative_radius([p[0] - self.centre_um[0], p[1] - self.centre_um[1]]);
        let t = ((rho - 0.35) / 0.5).clamp(0.0, 1.0);
        let s = t * t * (3.0 - 2.0 * t);
        self.centre_glow + (self.rim_glow - self.centre_glow) * s
    }

    /// Flatten the outline against a neighbour along the line through
    /// `x0`, `x1` (the crossings of the two undeformed outlines), keeping
    /// the side of the cell's centre.
    pub(crate) fn flatten(&mut self, x0: [f64; 2], x1: [f64; 2]) {
        let n = [-(x1[1] - x0[1]), x1[0] - x0[0]];
        let c = n[0] * x0[0] + n[1] * x0[1];
        let own = n[0] * self.centre_um[0] + n[1] * self.centre_um[1] - c;
        let (n, c) = if own <= 0.0 {
            (n, c)
        } else {
            ([-n[0], -n[1]], -c)
        };
        self.outline_um = clip_half_plane(&self.outline_um, n, c);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::top_view::geometry::{area, crossings};

    #[test]
    fn ellipse_outline_radius_and_glow() {
        let s = BaseShape::Ellipse {
            a_um: 4.0,
            b_um: 2.0,
            angle_rad: 0.5,
        };
        let o = s.outline([10.0, 10.0]);
        assert!((area(&o) - PI * 8.0).abs() < 0.02);
        for t in [0.0, 0.5, 1.3, 2.9] {
            let r = s.radius_at(t);
            let p = [r * f64::cos(t), r * f64::sin(t)];
            assert!((s.relative_radius(p) - 1.0).abs() < 1e-9);
        }
        let cell = TopCell {
            kind: CellKind::Tilted,
            centre_um: [10.0, 10.0],
            shape: s,
            outline_um: o,
            brightness: 1.0,
            rim_glow: 0.4,
            centre_glow: 0.1,
            particle: 0,
        };
        assert!((cell.glow_at([10.0, 10.0]) - 0.1).abs() < 1e-12);
        assert!(cell.glow_at([10.0 + 3.9 * 0.5f64.cos(), 10.0 + 3.9 * 0.5f64.sin()]) > 0.39);
    }

    #[test]
    fn flattened_pair_shares_one_chord() {
        let shape = BaseShape::Ellipse {
            a_um: 4.0,
            b_um: 4.0,
            angle_rad: 0.0,
        };
        let mk = |c: [f64; 2]| TopCell {
            kind: CellKind::Discocyte,
            centre_um: c,
            shape,
            outline_um: shape.outline(c),
            brightness: 1.0,
            rim_glow: 0.3,
            centre_glow: 0.1,
            particle: 0,
        };
        let (mut a, mut b) = (mk([0.0, 0.0]), mk([7.0, 0.0]));
        let x = crossings(&a.outline_um, &b.outline_um);
        assert_eq!(x.len(), 2);
        a.flatten(x[0], x[1]);
        b.flatten(x[0], x[1]);
        // Both now end on the line through the crossings (x ≈ 3.5), the
        // shared chord of length 2·√(16 − 3.5²), each on its own side.
        let n = [-(x[1][1] - x[0][1]), x[1][0] - x[0][0]];
        let c = n[0] * x[0][0] + n[1] * x[0][1];
        let side = |p: &[f64; 2]| n[0] * p[0] + n[1] * p[1] - c;
        let on = |o: &Outline| o.iter().filter(|p| side(p).abs() < 1e-9).count();
        assert!(on(&a.outline_um) >= 2 && on(&b.outline_um) >= 2);
        let sa = side(&[0.0, 0.0]).signum();
        assert!(a.outline_um.iter().all(|p| side(p) * sa >= -1e-9));
        assert!(b.outline_um.iter().all(|p| side(p) * sa <= 1e-9));
        let chord = (x[0][0] - x[1][0]).hypot(x[0][1] - x[1][1]);
        assert!(
            (chord - 2.0 * (16.0f64 - 12.25).sqrt()).abs() < 1e-2,
            "{chord}"
        );
    }
}
