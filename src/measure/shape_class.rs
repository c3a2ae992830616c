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
//!   side"): a bulge whose cell bends as a whole, its far side following the
//!   interface. For each cell, the part of its outline facing away from the
//!   interface over the chord's middle `2·band_fraction` is taken, and its
//!   deflection (centre against the line through its ends) is compared with
//!   the interface's sagitta: a deflection in the bulge's direction of at
//!   least `parachute_follow_ratio` (0.5) of the sagitta means the far side
//!   follows the bulge (one side concave, the other convex); a flat far side
//!   gives 0. Comparing deflections with the whole bulge, not curvatures, keeps
//!   the small, sharply curved central dimple of a biconcave cell from reading
//!   as a bent cell unless it is over half as deep as the bulge is high.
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
    #[cfg(test)]
    pub(crate) fn parse(s: &str) -> Option<Self> {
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
    pub(crate) flat_sagitta_um: f64,
    /// Smaller lobe / larger lobe above which a chord-crossing interface is sigmoid.
    pub(crate) sigmoid_lobe_ratio: f64,
    /// Far-side deflection / interface sagitta (bulge direction) above which a bulge is a parachute.
    pub(crate) parachute_follow_ratio: f64,
    /// Half-width of the central band, as a fraction of the chord, where far sides are read.
    pub(crate) band_fraction: f64,
}

impl Default for ClassifyRules {
    fn default() -> Self {
        ClassifyRules {
            flat_sagitta_um: 0.1,
            sigmoid_lobe_ratio: 0.3,
            parachute_follow_ratio: 0.5,
            band_fraction: 0.45,
        }
    }
}

/// Lobes of an interface in its chord frame: the largest excursion on each side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Lobes {
    /// Largest y > 0 (0 if none).
    pub(crate) positive: f64,
    /// Largest −y > 0 (0 if none).
    pub(crate) negative: f64,
}

impl Lobes {
    /// Lobes of local points (x along the chord, y its distance).
    pub(crate) fn of(local: &[[f64; 2]]) -> Self {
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
    pub(crate) fn sagitta(&self) -> f64 {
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
    // The bulge's direction and size: its larger lobe.
    let (direction, sagitta) = if lobes.positive >= lobes.negative {
        (1.0, lobes.positive)
    } else {
        (-1.0, lobes.negative)
    };
    let parachute = cells
        .iter()
        .filter_map(|cell| far_side_deflection(cell, interface, band))
        .any(|d| direction * d >= rules.parachute_follow_ratio * sagitta);
    if parachute {
        (ShapeClass::Parachute, false)
    } else {
        (ShapeClass::MaleFemale, false)
    }
}

/// The far side of `cell`: its outline points within `band` that lie on the
/// cell's side of the interface and farther from it than half the cell's
/// largest distance — the membrane facing away from the contact. Returns its
/// deflection in +y: the mean of its central fifth minus the line through
/// the means of its two outer sixths, evaluated there.
fn far_side_deflection(cell: &[[f64; 2]], interface: &[[f64; 2]], band: (f64, f64)) -> Option<f64> {
    let mean_y = cell.iter().map(|p| p[1]).sum::<f64>() / cell.len().max(1) as f64;
    let side = if mean_y >= 0.0 { 1.0 } else { -1.0 };
    let height = cell.iter().map(|p| side * p[1]).fold(0.0, f64::max);
    let increasing = x_never_decreases(interface);
    let mut far: Vec<[f64; 2]> = cell
        .iter()
        .copied()
        .filter(|p| p[0] >= band.0 && p[0] <= band.1)
        .filter(|p| side * (p[1] - interface_y_fast(interface, increasing, p[0])) > 0.5 * height)
        .collect();
    if far.len() < 12 {
        return None;
    }
    far.sort_by(|a, b| a[0].total_cmp(&b[0]));
    let (x0, x1) = (far[0][0], far[far.len() - 1][0]);
    let span = x1 - x0;
    let mean_of = |lo: f64, hi: f64| {
        let sel: Vec<&[f64; 2]> = far.iter().filter(|p| p[0] >= lo && p[0] <= hi).collect();
        let n = sel.len() as f64;
        (!sel.is_empty()).then(|| {
            sel.iter()
                .fold([0.0, 0.0], |m, p| [m[0] + p[0] / n, m[1] + p[1] / n])
        })
    };
    let left = mean_of(x0, x0 + span / 6.0)?;
    let right = mean_of(x1 - span / 6.0, x1)?;
    let centre = mean_of(x0 + 0.4 * span, x0 + 0.6 * span)?;
    let t = (centre[0] - left[0]) / (right[0] - left[0]);
    Some(centre[1] - (left[1] + t * (right[1] - left[1])))
}

fn x_never_decreases(pts: &[[f64; 2]]) -> bool {
    pts.windows(2).all(|w| w[0][0] <= w[1][0])
}

/// [`interface_y`], by binary search where the interface's x never
/// decreases (the usual case in the chord frame): the segments before the
/// first point at or beyond `x` all end short of it, so the first segment
/// holding `x`, if any, is found from there; otherwise the scan.
/// `increasing`: [`x_never_decreases`] of the interface.
fn interface_y_fast(interface: &[[f64; 2]], increasing: bool, x: f64) -> f64 {
    if !increasing {
        return interface_y(interface, x);
    }
    let n = interface.len();
    let mut i = interface
        .get(1..)
        .map_or(0, |rest| rest.partition_point(|p| p[0] < x));
    while i + 1 < n {
        let (lo, hi) = (interface[i], interface[i + 1]);
        if lo[0] > x {
            break;
        }
        if hi[0] > lo[0] {
            return lo[1] + (hi[1] - lo[1]) * (x - lo[0]) / (hi[0] - lo[0]);
        }
        i += 1;
    }
    interface_y(interface, x)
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
        // A biconcave dimple on the convex cell's far side is not a bent cell
        // unless it is over half as deep as the bulge is high.
        let small = curve(|x| 0.3 * (PI * x / w).sin(), w, 60);
        let dimpled = cell(&small, |x| {
            let u = (x - w / 2.0) / (0.15 * w);
            -2.0 + 0.12 * (-u * u).exp()
        });
        let flat_top = cell(&small, |_| 2.2);
        assert_eq!(
            classify(&small, &[&flat_top, &dimpled], &rules).0,
            ShapeClass::MaleFemale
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
    #[test]
    fn the_interface_height_by_search_equals_the_scan() {
        let mut state = 0x853c_49e6_748f_ea9bu64;
        let mut next = move || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for case in 0..2000 {
            let n = 2 + (next() * 40.0) as usize;
            let mut x = next() - 0.5;
            let interface: Vec<[f64; 2]> = (0..n)
                .map(|_| {
                    // Steps forward, repeated x, and now and then a step back.
                    x += match (next() * 10.0) as usize {
                        0 => 0.0,
                        1 if case % 3 == 0 => -0.3,
                        _ => 0.1 + 0.5 * next(),
                    };
                    [x, next() - 0.5]
                })
                .collect();
            let span = interface[n - 1][0] - interface[0][0];
            for k in 0..20 {
                let q = if k < 3 {
                    interface[(next() * n as f64) as usize][0]
                } else {
                    interface[0][0] - 1.0 + (span + 2.0) * next()
                };
                assert_eq!(
                    interface_y_fast(&interface, x_never_decreases(&interface), q).to_bits(),
                    interface_y(&interface, q).to_bits(),
                    "{interface:?} {q}"
                );
            }
        }
    }
}
