//! Shape class of a contact zone: sigmoid, male-female, parachute, plus a
//! `flat` flag (paper, "Analysis of RBC doublet shapes").
//!
//! The paper's definitions, and how they are read here (all lengths in µm,
//! all measured in the interface's chord frame, so the same rules serve
//! images and simulations):
//! - **flat**: the interface's sagitta (largest distance from its chord) is
//!   below the resolution `flat_sagitta_um` (images: one pixel; simulations:
//!   a small fixed length). A flat interface is classed male-female, as the
//!   paper does, and flagged so users can separate it.
//! - **sigmoid** ("non-monotonous curvature of the contact zone, cells
//!   laterally displaced"): the interface crosses its chord, i.e. it has a
//!   lobe on each side, the smaller at least `sigmoid_lobe_ratio` of the
//!   larger. A single bulge has one lobe.
//! - **parachute** ("at least one of the cells having a convex and a concave
//!   side"): a bulge whose cell bends as a whole. For each cell, the part of
//!   its outline facing away from the interface over the middle of the chord
//!   is fitted with a parabola; if its curvature has the same sign as the
//!   interface's (the far side follows the bulge: one side concave, the other
//!   convex) and at least `parachute_curvature_ratio` of it, the doublet is a
//!   parachute.
//! - **male-female** ("the interface had a bulge, with rather flat
//!   non-interacting large membrane parts"): every other bulge.

use serde::{Deserialize, Serialize};

/// The paper's three classes of contact-zone shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ShapeClass {
    /// S-shape: the interface crosses its chord.
    Sigmoid,
    /// A single bulge with rather flat free membranes (flat interfaces included).
    MaleFemale,
    /// A bulge with a cell convex on one side and concave on the other.
    Parachute,
}

impl ShapeClass {
    /// The name used in tables (`sigmoid`, `male-female`, `parachute`).
    pub fn as_str(&self) -> &'static str {
        match self {
            ShapeClass::Sigmoid => "sigmoid",
            ShapeClass::MaleFemale => "male-female",
            ShapeClass::Parachute => "parachute",
        }
    }

    /// Whether the paper's bulge rule (λ within ±20% of twice the cell diameter) applies.
    pub fn is_bulge(&self) -> bool {
        !matches!(self, ShapeClass::Sigmoid)
    }

    /// Parse a table name.
    pub fn parse(s: &str) -> Option<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "sigmoid" | "s" | "s-shape" => Some(ShapeClass::Sigmoid),
            "male-female" | "male_female" | "malefemale" | "flat" => Some(ShapeClass::MaleFemale),
            "parachute" => Some(ShapeClass::Parachute),
            _ => None,
        }
    }
}

impl std::fmt::Display for ShapeClass {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Thresholds of the classifier.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClassifyRules {
    /// Sagitta (µm) below which an interface is flat.
    pub flat_sagitta_um: f64,
    /// Smaller lobe / larger lobe above which a chord-crossing interface is sigmoid.
    pub sigmoid_lobe_ratio: f64,
    /// Far-side / interface curvature (same sign) above which a bulge is a parachute.
    pub parachute_curvature_ratio: f64,
    /// Half-width of the central band, as a fraction of the chord, used for curvatures.
    pub band_fraction: f64,
}

impl Default for ClassifyRules {
    fn default() -> Self {
        ClassifyRules {
            flat_sagitta_um: 0.1,
            sigmoid_lobe_ratio: 0.3,
            parachute_curvature_ratio: 0.35,
            band_fraction: 0.3,
        }
    }
}

/// Lobes of an interface in its chord frame: the largest excursion on each side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lobes {
    /// Largest y > 0 (0 if none).
    pub positive: f64,
    /// Largest −y > 0 (0 if none).
    pub negative: f64,
}

impl Lobes {
    /// Lobes of local points (x along the chord, y its distance).
    pub fn of(local: &[[f64; 2]]) -> Self {
        local.iter().fold(
            Lobes {
                positive: 0.0,
                negative: 0.0,
            },
            |l, p| Lobes {
                positive: l.positive.max(p[1]),
                negative: l.negative.max(-p[1]),
            },
        )
    }

    /// The sagitta: the largest distance from the chord.
    pub fn sagitta(&self) -> f64 {
        self.positive.max(self.negative)
    }
}

/// Classify an interface given in its chord frame (`interface`: x from 0 to
/// the chord length) and, optionally, the outlines of the two cells in the
/// same frame (any order, closed or open polylines).
pub fn classify(
    interface: &[[f64; 2]],
    cells: &[&[[f64; 2]]],
    rules: &ClassifyRules,
) -> (ShapeClass, bool) {
    let lobes = Lobes::of(interface);
    if lobes.sagitta() < rules.flat_sagitta_um {
        return (ShapeClass::MaleFemale, true);
    }
    let (small, large) = (lobes.positive.min(lobes.negative), lobes.sagitta());
    if small >= rules.sigmoid_lobe_ratio * large {
        return (ShapeClass::Sigmoid, false);
    }
    let chord = interface
        .iter()
        .map(|p| p[0])
        .fold(f64::NEG_INFINITY, f64::max)
        - interface.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
    let mid = interface.iter().map(|p| p[0]).sum::<f64>() / interface.len() as f64;
    let band = (
        mid - rules.band_fraction * chord,
        mid + rules.band_fraction * chord,
    );
    let Some(c_interface) = band_curvature(interface, band) else {
        return (ShapeClass::MaleFemale, false);
    };
    let parachute = cells
        .iter()
        .filter_map(|cell| far_side_curvature(cell, interface, band))
        .any(|c_far| {
            c_far * c_interface > 0.0
                && c_far.abs() >= rules.parachute_curvature_ratio * c_interface.abs()
        });
    if parachute {
        (ShapeClass::Parachute, false)
    } else {
        (ShapeClass::MaleFemale, false)
    }
}

/// Curvature 2c of the least-squares parabola y = a + b x + c x² through the
/// points whose x lies in `band`.
fn band_curvature(points: &[[f64; 2]], band: (f64, f64)) -> Option<f64> {
    let sel: Vec<[f64; 2]> = points
        .iter()
        .copied()
        .filter(|p| p[0] >= band.0 && p[0] <= band.1)
        .collect();
    parabola_curvature(&sel)
}

/// The far side of `cell`: its outline points in the band that lie on the
/// cell's side of the interface and farther from it than half the cell's
/// largest distance — the membrane facing away from the contact.
fn far_side_curvature(cell: &[[f64; 2]], interface: &[[f64; 2]], band: (f64, f64)) -> Option<f64> {
    let mean_y = cell.iter().map(|p| p[1]).sum::<f64>() / cell.len().max(1) as f64;
    let side = if mean_y >= 0.0 { 1.0 } else { -1.0 };
    let height = cell.iter().map(|p| side * p[1]).fold(0.0, f64::max);
    let far: Vec<[f64; 2]> = cell
        .iter()
        .copied()
        .filter(|p| p[0] >= band.0 && p[0] <= band.1)
        .filter(|p| side * (p[1] - interface_y(interface, p[0])) > 0.5 * height)
        .collect();
    parabola_curvature(&far)
}

/// Linear interpolation of the interface's y at abscissa x (clamped).
fn interface_y(interface: &[[f64; 2]], x: f64) -> f64 {
    let mut best = (f64::INFINITY, 0.0);
    for w in interface.windows(2) {
        let (a, b) = (w[0], w[1]);
        let (lo, hi) = if a[0] <= b[0] { (a, b) } else { (b, a) };
        if x >= lo[0] && x <= hi[0] && hi[0] > lo[0] {
            return lo[1] + (hi[1] - lo[1]) * (x - lo[0]) / (hi[0] - lo[0]);
        }
        for p in [a, b] {
            if (p[0] - x).abs() < best.0 {
                best = ((p[0] - x).abs(), p[1]);
            }
        }
    }
    best.1
}

fn parabola_curvature(points: &[[f64; 2]]) -> Option<f64> {
    if points.len() < 4 {
        return None;
    }
    let n = points.len() as f64;
    let mx = points.iter().map(|p| p[0]).sum::<f64>() / n;
    // Normal equations of y = a + b t + c t², t = x − mean(x).
    let mut s = [0.0f64; 5];
    let mut r = [0.0f64; 3];
    for p in points {
        let t = p[0] - mx;
        let mut tk = 1.0;
        for (k, sk) in s.iter_mut().enumerate() {
            *sk += tk;
            if k < 3 {
                r[k] += tk * p[1];
            }
            tk *= t;
        }
    }
    let m = nalgebra::Matrix3::new(s[0], s[1], s[2], s[1], s[2], s[3], s[2], s[3], s[4]);
    let sol = m.lu().solve(&nalgebra::Vector3::new(r[0], r[1], r[2]))?;
    sol[2].is_finite().then_some(2.0 * sol[2])
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn curve(f: impl Fn(f64) -> f64, w: f64, n: usize) -> Vec<[f64; 2]> {
        (0..n)
            .map(|i| w * i as f64 / (n - 1) as f64)
            .map(|x| [x, f(x)])
            .collect()
    }

    /// A cell as a closed outline: the interface below and a far side `far(x)` above (or below).
    fn cell(interface: &[[f64; 2]], far: impl Fn(f64) -> f64) -> Vec<[f64; 2]> {
        let mut out = interface.to_vec();
        out.extend(interface.iter().rev().map(|p| [p[0], far(p[0])]));
        out
    }

    #[test]
    fn flat_sigmoid_bulge() {
        let w = 7.0;
        let rules = ClassifyRules::default();
        let flat = curve(|x| 0.02 * (2.0 * PI * x / w).sin(), w, 50);
        assert_eq!(classify(&flat, &[], &rules), (ShapeClass::MaleFemale, true));
        let s = curve(|x| 0.8 * (2.0 * PI * x / w).sin(), w, 50);
        assert_eq!(classify(&s, &[], &rules).0, ShapeClass::Sigmoid);
        let bulge = curve(|x| 1.0 * (PI * x / w).sin(), w, 50);
        assert_eq!(
            classify(&bulge, &[], &rules),
            (ShapeClass::MaleFemale, false)
        );
    }

    #[test]
    fn parachute_when_a_cell_follows_the_bulge() {
        let w = 7.0;
        let rules = ClassifyRules::default();
        let bulge = curve(|x| 1.0 * (PI * x / w).sin(), w, 60);
        // Male-female: the upper cell's far side is flat, the lower cell is convex downwards.
        let upper_flat = cell(&bulge, |_| 2.2);
        let lower_convex = cell(&bulge, |x| -2.0 - 0.8 * (PI * x / w).sin());
        assert_eq!(
            classify(&bulge, &[&upper_flat, &lower_convex], &rules).0,
            ShapeClass::MaleFemale
        );
        // Parachute: the upper cell's far side bulges up with the interface.
        let upper_cap = cell(&bulge, |x| 2.0 + 0.9 * (PI * x / w).sin());
        assert_eq!(
            classify(&bulge, &[&upper_cap, &lower_convex], &rules).0,
            ShapeClass::Parachute
        );
    }

    #[test]
    fn names_round_trip() {
        for c in [
            ShapeClass::Sigmoid,
            ShapeClass::MaleFemale,
            ShapeClass::Parachute,
        ] {
            assert_eq!(ShapeClass::parse(c.as_str()), Some(c));
        }
        assert_eq!(
            serde_json::to_string(&ShapeClass::MaleFemale).unwrap(),
            "\"male-female\""
        );
    }
}
