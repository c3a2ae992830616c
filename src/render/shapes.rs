//! Parametric side views of RBC doublets and rouleaux with interfaces of a
//! chosen class and amplitude (paper, "Analysis of RBC doublet shapes":
//! parachute, male-female, sigmoid; flat counted with male-female).
//!
//! Geometry (µm, y up, aggregate frame): cells are stacked along +y, cell 0
//! at the bottom tip; interface i lies between cells i and i+1, horizontal,
//! centred on x = 0, with its baseline at height `y_i`. Each interface is
//! defined *exactly* as a sine in its chord frame (the line through its two
//! junctions), so the shared fit recovers the generated amplitude on exact
//! geometry:
//! - sigmoid: one period along the contact, `y = A sin(2πs/w)`, s ∈ [0, w], λ = w;
//! - male-female and parachute: a single bulge with λ = 2D, D the interface's
//!   cell diameter, `y = A cos(2π(s − w/2)/λ) − A cos(πw/λ)`, zero at both ends;
//! - flat: A = 0.
//!
//! The contact length is `w = min(D_i, D_{i+1}) − 0.8·mean thickness`: the
//! rounded rims overhang the junctions by 0.4 thickness each side.
//!
//! **Cell diameter.** A cell is drawn as wide as its widest contact plus its
//! two rim overhangs — pressed against a smaller partner it does not show its
//! nominal `diameter_um`, so the nominal value cannot be measured from the
//! picture. The interface's cell diameter D (truth `cell_diameter_um`, and
//! the bulge's λ = 2D) is therefore the *drawn* width along the interface's
//! chord of the wider of its two cells; `rouleau analyze` measures the same
//! thing on the image (`analysis::pipeline::cell_diameter_px`).
//! Free membranes leave a junction at a contact angle (55°) to the
//! interface's tangent there (so steep interfaces keep wide wedges), round the rim
//! (two cubic Béziers with a vertical tangent at the outermost point) and
//! run along the far side, which follows the interface by a factor k:
//! sigmoid 0.4 (cells laterally sheared), male-female 0 (flat far sides),
//! parachute 1 for the cell the bulge points into (the cell bends as a whole:
//! concave on its contact side, convex on its far side) and 0 for the other.
//! Where the far side does not follow, it is lifted (blended from zero at
//! the junction) so the cell keeps a minimum thickness. A biconcave dimple
//! of settable depth is pressed into each tip cell's far side. Between the
//! interfaces of a rouleau, the spacing is the cell thickness, widened where
//! two neighbouring interfaces would come closer than `MIN_THICKNESS_UM`.

use crate::error::{Error, Result};
use crate::measure::ShapeClass;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The smallest local thickness (µm) a generated cell may have.
///
/// 1.4 µm, not less: two membranes closer than about 1.2 µm merge under the
/// set's PSF (σ up to 0.3 µm) at its pixel sizes (up to 0.3 µm), and the
/// skeleton then encloses regions no real aggregate has.
pub(crate) const MIN_THICKNESS_UM: f64 = 1.4;
/// Interface sample spacing along x (µm); outlines are resampled for drawing.
const INTERFACE_STEP_UM: f64 = 0.02;
/// Points per Bézier segment of a rim.
const BEZIER_POINTS: usize = 48;
/// Angle (rad) at which a free membrane leaves its junction.
const CONTACT_ANGLE_RAD: f64 = 55.0 * PI / 180.0;
/// Rim overhang beyond a junction, in thicknesses.
const OVERHANG_PER_THICKNESS: f64 = 0.4;
/// Fraction of the bulge height by which a non-following far side is lifted.
const LIFT_FRACTION: f64 = 0.6;

/// The class an interface is generated as.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InterfaceClass {
    /// One sine period along the contact (S-shape).
    Sigmoid,
    /// A single bulge, λ = 2D, far sides flat.
    MaleFemale,
    /// A single bulge, λ = 2D, one cell bent as a whole.
    Parachute,
    /// No deformation (A = 0).
    Flat,
}

impl InterfaceClass {
    /// Every class, in table order.
    pub const ALL: [InterfaceClass; 4] = [
        InterfaceClass::Sigmoid,
        InterfaceClass::MaleFemale,
        InterfaceClass::Parachute,
        InterfaceClass::Flat,
    ];

    /// Name on the command line and in tables.
    pub(crate) fn as_str(&self) -> &'static str {
        match self {
            InterfaceClass::Sigmoid => "sigmoid",
            InterfaceClass::MaleFemale => "male-female",
            InterfaceClass::Parachute => "parachute",
            InterfaceClass::Flat => "flat",
        }
    }

    /// Parse a name (`sigmoid`, `male-female`, `parachute`, `flat`).
    pub fn parse(s: &str) -> Result<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "sigmoid" => Ok(InterfaceClass::Sigmoid),
            "male-female" | "male_female" => Ok(InterfaceClass::MaleFemale),
            "parachute" => Ok(InterfaceClass::Parachute),
            "flat" => Ok(InterfaceClass::Flat),
            _ => Err(Error::invalid(
                "--class",
                s,
                "expected sigmoid, male-female, parachute or flat",
            )),
        }
    }

    /// What the shared classifier should answer on the exact geometry:
    /// (shape, flat flag).
    pub fn expected_shape(&self) -> (ShapeClass, bool) {
        match self {
            InterfaceClass::Sigmoid => (ShapeClass::Sigmoid, false),
            InterfaceClass::MaleFemale => (ShapeClass::MaleFemale, false),
            InterfaceClass::Parachute => (ShapeClass::Parachute, false),
            InterfaceClass::Flat => (ShapeClass::MaleFemale, true),
        }
    }
}

impl std::fmt::Display for InterfaceClass {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One cell of a parametric aggregate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CellSpec {
    /// Rim-to-rim diameter (µm).
    pub diameter_um: f64,
    /// Thickness at the rims (µm).
    pub thickness_um: f64,
    /// Depth of the biconcave dimple pressed into a free far side (µm).
    pub dimple_um: f64,
}

impl Default for CellSpec {
    fn default() -> Self {
        CellSpec {
            diameter_um: 8.0,
            thickness_um: 2.2,
            dimple_um: 0.0,
        }
    }
}

/// One interface of a parametric aggregate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InterfaceSpec {
    /// Generated class.
    pub class: InterfaceClass,
    /// Generated amplitude A (µm, ≥ 0; ignored for flat).
    pub amplitude_um: f64,
    /// +1: the bulge (or the sigmoid's first lobe) points into the upper cell; −1: the lower.
    pub sign: f64,
}

/// A parametric aggregate: n cells, n − 1 interfaces, from the bottom tip up.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AggregateSpec {
    /// Cells from the bottom tip.
    pub cells: Vec<CellSpec>,
    /// Interfaces; interface i joins cells i and i + 1.
    pub interfaces: Vec<InterfaceSpec>,
}

impl AggregateSpec {
    /// n equal default cells with every interface of one class and amplitude.
    pub fn uniform(n: usize, class: InterfaceClass, amplitude_um: f64) -> Self {
        AggregateSpec {
            cells: vec![CellSpec::default(); n],
            interfaces: vec![
                InterfaceSpec {
                    class,
                    amplitude_um,
                    sign: 1.0,
                };
                n.saturating_sub(1)
            ],
        }
    }

    /// Reject impossible parameters with a clear message.
    pub(crate) fn validate(&self) -> Result<()> {
        let n = self.cells.len();
        if !(2..=20).contains(&n) {
            return Err(Error::invalid(
                "--cells",
                n,
                "an aggregate needs 2 to 20 cells",
            ));
        }
        if self.interfaces.len() != n - 1 {
            return Err(Error::invalid(
                "interfaces",
                self.interfaces.len(),
                format!("{n} cells need {} interfaces", n - 1),
            ));
        }
        for c in &self.cells {
            if !(c.diameter_um.is_finite() && (3.0..=20.0).contains(&c.diameter_um)) {
                return Err(Error::invalid(
                    "diameter_um",
                    c.diameter_um,
                    "must be in [3, 20] µm",
                ));
            }
            if !(c.thickness_um.is_finite()
                && (1.2..=0.6 * c.diameter_um).contains(&c.thickness_um))
            {
                return Err(Error::invalid(
                    "thickness_um",
                    c.thickness_um,
                    "must be in [1.2 µm, 0.6 × diameter]",
                ));
            }
            if !(c.dimple_um.is_finite() && (0.0..=0.4 * c.thickness_um).contains(&c.dimple_um)) {
                return Err(Error::invalid(
                    "dimple_um",
                    c.dimple_um,
                    "must be in [0, 0.4 × thickness]",
                ));
            }
        }
        for (i, f) in self.interfaces.iter().enumerate() {
            let d = self.cells[i].diameter_um.min(self.cells[i + 1].diameter_um);
            if !(f.amplitude_um.is_finite() && f.amplitude_um >= 0.0 && f.amplitude_um <= 0.4 * d) {
                return Err(Error::invalid(
                    "--amplitude-um",
                    f.amplitude_um,
                    format!("must be in [0, {:.2}] µm (0.4 × cell diameter)", 0.4 * d),
                ));
            }
            if !(f.sign == 1.0 || f.sign == -1.0) {
                return Err(Error::invalid("sign", f.sign, "must be +1 or -1"));
            }
        }
        Ok(())
    }
}

/// One generated interface, exact geometry.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Interface {
    /// Index from the bottom tip (0-based).
    pub(crate) index: usize,
    /// The two cells it joins (lower, upper).
    pub(crate) cells: [usize; 2],
    /// Generated class.
    pub(crate) class: InterfaceClass,
    /// Generated amplitude (µm; 0 for flat).
    pub(crate) amplitude_um: f64,
    /// Generated wavelength (µm): w for sigmoids, 2D for bulges and flat.
    pub(crate) wavelength_um: f64,
    /// The cell diameter D the wavelength rule uses: the drawn width of the
    /// wider of the two cells along the chord (µm; see the module header).
    pub(crate) cell_diameter_um: f64,
    /// The interface polyline from its left junction to its right one (µm).
    pub(crate) points_um: Vec<[f64; 2]>,
}

impl Interface {}

/// A generated aggregate: closed counter-clockwise outlines sharing the interface lines.
#[derive(Debug, Clone, PartialEq)]
pub struct Aggregate {
    /// Closed outlines (last point not repeating the first), µm.
    pub cells: Vec<Vec<[f64; 2]>>,
    /// Interfaces from the bottom tip.
    pub(crate) interfaces: Vec<Interface>,
}

impl Aggregate {
    /// Apply the rigid motion p ↦ R(θ) p + t to every point.
    pub(crate) fn transformed(&self, theta_rad: f64, shift_um: [f64; 2]) -> Aggregate {
        let (s, c) = theta_rad.sin_cos();
        let tf = |p: &[f64; 2]| {
            [
                c * p[0] - s * p[1] + shift_um[0],
                s * p[0] + c * p[1] + shift_um[1],
            ]
        };
        Aggregate {
            cells: self
                .cells
                .iter()
                .map(|c| c.iter().map(tf).collect())
                .collect(),
            interfaces: self
                .interfaces
                .iter()
                .map(|f| Interface {
                    points_um: f.points_um.iter().map(tf).collect(),
                    ..f.clone()
                })
                .collect(),
        }
    }

    /// Axis-aligned bounding box `[xmin, ymin, xmax, ymax]` (µm).
    pub(crate) fn bounds_um(&self) -> [f64; 4] {
        bounds(self.cells.iter().flatten())
    }
}

pub(crate) use crate::measure::contour_contacts::bounds;

/// The exact profile of one interface: y(x) over x ∈ [−w/2, w/2] about its baseline.
#[derive(Debug, Clone, Copy)]
struct Profile {
    class: InterfaceClass,
    amplitude: f64,
    wavelength: f64,
    w: f64,
}

impl Profile {
    fn y(&self, x: f64) -> f64 {
        let s = (x + 0.5 * self.w).clamp(0.0, self.w);
        match self.class {
            InterfaceClass::Flat => 0.0,
            InterfaceClass::Sigmoid => self.amplitude * (2.0 * PI * s / self.w).sin(),
            InterfaceClass::MaleFemale | InterfaceClass::Parachute => {
                self.amplitude
                    * ((2.0 * PI * (s - 0.5 * self.w) / self.wavelength).cos()
                        - (PI * self.w / self.wavelength).cos())
            }
        }
    }

    /// Slopes dy/dx at the left and right junctions.
    fn end_slopes(&self) -> [f64; 2] {
        let (h, d) = (0.5 * self.w, 1e-6);
        [
            (self.y(-h + d) - self.y(-h)) / d,
            (self.y(h) - self.y(h - d)) / d,
        ]
    }

    /// Largest value of `side · y` over the contact (≥ 0).
    fn max_toward(&self, side: f64) -> f64 {
        (0..=200)
            .map(|i| side * self.y(-0.5 * self.w + self.w * i as f64 / 200.0))
            .fold(0.0, f64::max)
    }
}

/// Build the exact geometry of `spec` (validated first).
pub fn build_aggregate(spec: &AggregateSpec) -> Result<Aggregate> {
    spec.validate()?;
    let n = spec.cells.len();
    let mut profiles: Vec<Profile> = (0..n - 1).map(|i| profile_of(spec, i)).collect();
    let widths = drawn_widths(spec, &profiles);
    for (i, p) in profiles.iter_mut().enumerate() {
        if p.class != InterfaceClass::Sigmoid {
            p.wavelength = 2.0 * widths[i].max(widths[i + 1]);
        }
    }
    let baselines = baselines(spec, &profiles);
    let interfaces: Vec<Interface> = (0..n - 1)
        .map(|i| {
            let p = profiles[i];
            let h = 0.5 * p.w;
            let m = ((p.w / INTERFACE_STEP_UM).ceil() as usize).max(64);
            let points_um = (0..=m)
                .map(|k| {
                    let x = -h + p.w * k as f64 / m as f64;
                    [x, baselines[i] + p.y(x)]
                })
                .collect();
            Interface {
                index: i,
                cells: [i, i + 1],
                class: p.class,
                amplitude_um: p.amplitude.abs(),
                wavelength_um: p.wavelength,
                cell_diameter_um: widths[i].max(widths[i + 1]),
                points_um,
            }
        })
        .collect();
    let mut cells = Vec::with_capacity(n);
    for c in 0..n {
        cells.push(cell_outline(spec, &profiles, &baselines, &interfaces, c));
    }
    Ok(Aggregate { cells, interfaces })
}

/// Each cell's drawn width along the interfaces (µm): its widest contact
/// plus its rim overhang on both sides.
fn drawn_widths(spec: &AggregateSpec, profiles: &[Profile]) -> Vec<f64> {
    let n = spec.cells.len();
    (0..n)
        .map(|c| {
            let t = spec.cells[c].thickness_um;
            if c == 0 {
                profiles[0].w + 2.0 * OVERHANG_PER_THICKNESS * t
            } else if c == n - 1 {
                profiles[n - 2].w + 2.0 * OVERHANG_PER_THICKNESS * t
            } else {
                profiles[c - 1].w.max(profiles[c].w) + 2.0 * OVERHANG_PER_THICKNESS * t
            }
        })
        .collect()
}

fn profile_of(spec: &AggregateSpec, i: usize) -> Profile {
    let (a, b) = (spec.cells[i], spec.cells[i + 1]);
    let t = 0.5 * (a.thickness_um + b.thickness_um);
    let w = a.diameter_um.min(b.diameter_um) - 2.0 * OVERHANG_PER_THICKNESS * t;
    let f = spec.interfaces[i];
    let amplitude = if f.class == InterfaceClass::Flat {
        0.0
    } else {
        f.sign * f.amplitude_um
    };
    // Bulges get λ = 2D once the drawn widths are known (`build_aggregate`).
    let wavelength = if f.class == InterfaceClass::Sigmoid {
        w
    } else {
        2.0 * a.diameter_um.min(b.diameter_um)
    };
    Profile {
        class: f.class,
        amplitude,
        wavelength,
        w,
    }
}

/// Baseline heights of the interfaces: cell thicknesses, widened so no cell
/// between two interfaces gets thinner than `MIN_THICKNESS_UM`.
fn baselines(spec: &AggregateSpec, profiles: &[Profile]) -> Vec<f64> {
    let mut y = vec![0.0; profiles.len()];
    for i in 1..profiles.len() {
        let (lo, hi) = (profiles[i - 1], profiles[i]);
        let h = 0.5 * lo.w.min(hi.w);
        let closest = (0..=200)
            .map(|k| -h + 2.0 * h * k as f64 / 200.0)
            .map(|x| lo.y(x) - hi.y(x))
            .fold(f64::NEG_INFINITY, f64::max);
        y[i] = y[i - 1] + spec.cells[i].thickness_um.max(MIN_THICKNESS_UM + closest);
    }
    y
}

/// How much a tip cell's far side follows the interface it sits on.
fn follow_factor(class: InterfaceClass, profile: &Profile, side: f64) -> f64 {
    match class {
        InterfaceClass::Sigmoid => 0.4,
        InterfaceClass::MaleFemale | InterfaceClass::Flat => 0.0,
        // The cell the bulge points into bends as a whole.
        InterfaceClass::Parachute => {
            if profile.max_toward(side) > 0.0 {
                1.0
            } else {
                0.0
            }
        }
    }
}

fn cell_outline(
    spec: &AggregateSpec,
    profiles: &[Profile],
    baselines: &[f64],
    interfaces: &[Interface],
    c: usize,
) -> Vec<[f64; 2]> {
    let n = spec.cells.len();
    let cell = spec.cells[c];
    let mut out: Vec<[f64; 2]> = Vec::new();
    if c == 0 {
        // Bottom tip: its top is interface 0, traversed right to left, then the free side.
        out.extend(interfaces[0].points_um.iter().rev());
        let free = free_side(cell, &profiles[0], baselines[0], -1.0);
        out.extend(free.iter().rev().skip(1).take(free.len() - 2));
    } else if c == n - 1 {
        let i = n - 2;
        out.extend(interfaces[i].points_um.iter());
        let free = free_side(cell, &profiles[i], baselines[i], 1.0);
        out.extend(free.iter().skip(1).take(free.len() - 2));
    } else {
        let (lo, hi) = (&interfaces[c - 1], &interfaces[c]);
        let (s_lo, s_hi) = (profiles[c - 1].end_slopes(), profiles[c].end_slopes());
        let thickness = cell.thickness_um;
        out.extend(lo.points_um.iter());
        let right = rim(
            [*lo.points_um.last().unwrap(), *hi.points_um.last().unwrap()],
            [s_lo[1], s_hi[1]],
            1.0,
            thickness,
        );
        out.extend(right.iter().skip(1).take(right.len() - 2));
        out.extend(hi.points_um.iter().rev());
        let left = rim(
            [lo.points_um[0], hi.points_um[0]],
            [s_lo[0], s_hi[0]],
            -1.0,
            thickness,
        );
        out.extend(left.iter().rev().skip(1).take(left.len() - 2));
    }
    out
}

/// A side rim between a lower junction `a` and an upper junction `b` of the
/// same cell (`dir` = +1 right, −1 left), where the interfaces have slopes
/// `slopes` (dy/dx): leaves each junction at the contact angle to its
/// interface's tangent and passes the outermost point with a vertical tangent.
fn rim(ends: [[f64; 2]; 2], slopes: [f64; 2], dir: f64, thickness: f64) -> Vec<[f64; 2]> {
    let [a, b] = ends;
    let e = OVERHANG_PER_THICKNESS * thickness;
    let outer = [
        dir * (dir * a[0]).max(dir * b[0]) + dir * e,
        0.5 * (a[1] + b[1]),
    ];
    let handle = 0.35 * thickness;
    // In the frame mirrored to `dir` and flipped to the cell's side of each
    // interface (above the lower one, below the upper one).
    let alpha_a = CONTACT_ANGLE_RAD + (dir * slopes[0]).atan();
    let alpha_b = CONTACT_ANGLE_RAD + (-dir * slopes[1]).atan();
    let k = 0.55 * 0.5 * (b[1] - a[1]);
    let mut pts = bezier(
        a,
        [
            a[0] + dir * handle * alpha_a.cos(),
            a[1] + handle * alpha_a.sin(),
        ],
        [outer[0], outer[1] - k],
        outer,
    );
    pts.pop();
    pts.extend(bezier(
        outer,
        [outer[0], outer[1] + k],
        [
            b[0] + dir * handle * alpha_b.cos(),
            b[1] - handle * alpha_b.sin(),
        ],
        b,
    ));
    pts
}

/// The free membrane of a tip cell on `side` (+1 above, −1 below) of the
/// interface `p` with baseline `y0`, from the right junction over the far
/// side to the left junction.
fn free_side(cell: CellSpec, p: &Profile, y0: f64, side: f64) -> Vec<[f64; 2]> {
    let t = cell.thickness_um;
    let h = 0.5 * p.w;
    let e = OVERHANG_PER_THICKNESS * t;
    let inset = 0.3 * t;
    let handle = 0.35 * t;
    let k = follow_factor(p.class, p, side);
    let lift = LIFT_FRACTION * (1.0 - k) * p.max_toward(side);
    let top_half = h - inset;
    // Straight frame: the interface is y = 0, the far side at y = t. A rim
    // from the right junction to the top; it leaves at the contact angle to
    // the interface's own tangent there (slope `m` in this frame), so a
    // steep interface does not squeeze the cell into a thin wedge.
    let half = |m: f64| {
        let alpha = CONTACT_ANGLE_RAD + m.atan();
        let (ca, sa) = (alpha.cos(), alpha.sin());
        let outer = [h + e, 0.5 * t];
        let mut pts = bezier(
            [h, 0.0],
            [h + handle * ca, handle * sa],
            [outer[0], outer[1] - 0.55 * 0.5 * t],
            outer,
        );
        pts.pop();
        pts.extend(bezier(
            outer,
            [outer[0], outer[1] + 0.55 * 0.5 * t],
            [top_half + 0.55 * (e + inset), t],
            [top_half, t],
        ));
        pts
    };
    let [m_left, m_right] = p.end_slopes();
    let mut straight = half(side * m_right);
    // The left rim is built like the right one in the mirrored frame, run
    // from the top down to the junction.
    let left: Vec<[f64; 2]> = half(-side * m_left)
        .iter()
        .rev()
        .map(|q| [-q[0], q[1]])
        .collect();
    straight.pop();
    let m = ((2.0 * top_half / INTERFACE_STEP_UM).ceil() as usize).max(32);
    for i in 0..m {
        let x = top_half - 2.0 * top_half * i as f64 / m as f64;
        let dimple = cell.dimple_um * (0.5 * PI * x / top_half).cos().powi(2);
        straight.push([x, t - dimple]);
    }
    straight.extend(left);
    straight
        .iter()
        .map(|q| {
            let blend = (q[1] / t).clamp(0.0, 1.0);
            [
                q[0],
                y0 + side * q[1] + k * p.y(q[0]) * blend + side * lift * blend,
            ]
        })
        .collect()
}

/// Cubic Bézier from `p0` to `p3`, `BEZIER_POINTS` points including both ends.
fn bezier(p0: [f64; 2], p1: [f64; 2], p2: [f64; 2], p3: [f64; 2]) -> Vec<[f64; 2]> {
    (0..BEZIER_POINTS)
        .map(|i| {
            let t = i as f64 / (BEZIER_POINTS - 1) as f64;
            let u = 1.0 - t;
            let (b0, b1, b2, b3) = (u * u * u, 3.0 * u * u * t, 3.0 * u * t * t, t * t * t);
            [
                b0 * p0[0] + b1 * p1[0] + b2 * p2[0] + b3 * p3[0],
                b0 * p0[1] + b1 * p1[1] + b2 * p2[1] + b3 * p3[1],
            ]
        })
        .collect()
}

/// A lone cell's side view (no interface), centred on the origin,
/// counter-clockwise: a superellipse |x/a|⁴ + |y/b|⁴ = 1 (a = D/2, b = t/2:
/// flat faces, rounded rims) whose faces are pressed in by the dimple over
/// the central 55% of the diameter.
pub(crate) fn lone_cell(cell: CellSpec) -> Vec<[f64; 2]> {
    let (a, b) = (0.5 * cell.diameter_um, 0.5 * cell.thickness_um);
    let m = 600;
    (0..m)
        .map(|i| {
            let phi = 2.0 * PI * i as f64 / m as f64;
            let (s, c) = phi.sin_cos();
            let x = a * c.signum() * c.abs().sqrt();
            let y = b * s.signum() * s.abs().sqrt();
            let core = 0.55 * a;
            let dimple = if x.abs() < core {
                cell.dimple_um * (0.5 * PI * x / core).cos().powi(2)
            } else {
                0.0
            };
            [x, y - s.signum() * dimple * s.abs().sqrt()]
        })
        .collect()
}

/// The closest approach (µm) of two membrane pieces that should stay apart,
/// and where (the two points). Pieces are the interface polylines and the
/// free parts of each outline (its points on no interface); points within
/// `junction_radius_um` of a junction, where three membranes meet by
/// construction, are left out. Pieces closer than the optics resolve merge
/// into one line in the picture and enclose regions no real aggregate has.
pub fn min_clearance_um(
    cells: &[Vec<[f64; 2]>],
    interfaces: &[&[[f64; 2]]],
    junction_radius_um: f64,
) -> (f64, [[f64; 2]; 2]) {
    let junctions: Vec<[f64; 2]> = interfaces
        .iter()
        .filter(|f| !f.is_empty())
        .flat_map(|f| [f[0], f[f.len() - 1]])
        .collect();
    let near_junction = |p: &[f64; 2]| {
        junctions
            .iter()
            .any(|j| (p[0] - j[0]).hypot(p[1] - j[1]) < junction_radius_um)
    };
    // (piece, point): interfaces are pieces 0..m, cell c's free part m + c.
    let m = interfaces.len();
    let mut labelled: Vec<(usize, [f64; 2])> = Vec::new();
    for (i, f) in interfaces.iter().enumerate() {
        labelled.extend(f.iter().filter(|p| !near_junction(p)).map(|&p| (i, p)));
    }
    for (c, o) in cells.iter().enumerate() {
        let on_interface = |p: &[f64; 2]| interfaces.iter().any(|f| f.contains(p));
        labelled.extend(
            o.iter()
                .filter(|p| !near_junction(p) && !on_interface(p))
                .map(|&p| (m + c, p)),
        );
    }
    let mut best = (f64::INFINITY, [[f64::NAN; 2]; 2]);
    for (k, &(a, p)) in labelled.iter().enumerate() {
        for &(b, q) in &labelled[k + 1..] {
            if a == b {
                continue;
            }
            let d = (p[0] - q[0]).hypot(p[1] - q[1]);
            if d < best.0 {
                best = (d, [p, q]);
            }
        }
    }
    best
}

/// Where two outlines cross, or one crosses itself: the first proper
/// crossing of two segments found, as (outline, segment, outline, segment),
/// or `None` when every outline is a simple closed curve and outlines only
/// meet along shared vertices and segments (the interface lines they share
/// are the same points, so touching there is not crossing).
pub fn first_crossing(outlines: &[Vec<[f64; 2]>]) -> Option<(usize, usize, usize, usize)> {
    let segs: Vec<Vec<[[f64; 2]; 2]>> = outlines
        .iter()
        .map(|o| (0..o.len()).map(|i| [o[i], o[(i + 1) % o.len()]]).collect())
        .collect();
    for a in 0..segs.len() {
        for b in a..segs.len() {
            for (i, s) in segs[a].iter().enumerate() {
                let lo = if a == b { i + 2 } else { 0 };
                for (j, t) in segs[b].iter().enumerate().skip(lo) {
                    // A closed outline's last segment neighbours its first.
                    if a == b && i == 0 && j + 1 == segs[b].len() {
                        continue;
                    }
                    if segments_cross(s, t) {
                        return Some((a, i, b, j));
                    }
                }
            }
        }
    }
    None
}

/// Whether two segments cross at a point interior to both (touching at an
/// end point or running along each other is not crossing).
fn segments_cross(s: &[[f64; 2]; 2], t: &[[f64; 2]; 2]) -> bool {
    let orient = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
        let v = (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]);
        if v.abs() < 1e-12 {
            0
        } else {
            v.signum() as i32
        }
    };
    if s[0][0].max(s[1][0]) < t[0][0].min(t[1][0])
        || t[0][0].max(t[1][0]) < s[0][0].min(s[1][0])
        || s[0][1].max(s[1][1]) < t[0][1].min(t[1][1])
        || t[0][1].max(t[1][1]) < s[0][1].min(s[1][1])
    {
        return false;
    }
    let (d1, d2) = (orient(s[0], s[1], t[0]), orient(s[0], s[1], t[1]));
    let (d3, d4) = (orient(t[0], t[1], s[0]), orient(t[0], t[1], s[1]));
    d1 * d2 < 0 && d3 * d4 < 0
}

/// Signed area of a closed polyline (positive when counter-clockwise).
pub fn signed_area(p: &[[f64; 2]]) -> f64 {
    crate::measure::reduced_area::signed_polygon_area(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rouleau_cells_keep_their_minimum_thickness() {
        // Opposite large bulges on neighbouring interfaces would cross without the widening.
        let mut spec = AggregateSpec::uniform(4, InterfaceClass::MaleFemale, 2.5);
        spec.interfaces[1].sign = -1.0;
        let agg = build_aggregate(&spec).unwrap();
        for w in agg.interfaces.windows(2) {
            let (lo, hi) = (&w[0].points_um, &w[1].points_um);
            for p in lo {
                // Nearest point of the next interface above.
                let d = hi
                    .iter()
                    .map(|q| (p[0] - q[0]).hypot(p[1] - q[1]))
                    .fold(f64::INFINITY, f64::min);
                assert!(d >= MIN_THICKNESS_UM * 0.7, "gap {d} at {p:?}");
            }
            let mid = |v: &[[f64; 2]]| v[v.len() / 2][1];
            assert!(mid(hi) - mid(lo) >= MIN_THICKNESS_UM - 1e-9);
        }
    }

    #[test]
    fn bad_specs_are_rejected() {
        assert!(AggregateSpec::uniform(1, InterfaceClass::Flat, 0.0)
            .validate()
            .is_err());
        assert!(AggregateSpec::uniform(2, InterfaceClass::Sigmoid, 3.5)
            .validate()
            .is_err());
        let mut s = AggregateSpec::uniform(2, InterfaceClass::Sigmoid, 1.0);
        s.cells[0].thickness_um = 0.5;
        assert!(s.validate().is_err());
        s = AggregateSpec::uniform(2, InterfaceClass::Sigmoid, 1.0);
        s.interfaces[0].sign = 0.5;
        assert!(s.validate().is_err());
        assert!(InterfaceClass::parse("banana").is_err());
        for c in InterfaceClass::ALL {
            assert_eq!(InterfaceClass::parse(c.as_str()).unwrap(), c);
        }
    }

    #[test]
    fn lone_cell_is_counter_clockwise_with_its_diameter() {
        let c = CellSpec {
            dimple_um: 0.3,
            ..CellSpec::default()
        };
        let o = lone_cell(c);
        assert!(signed_area(&o) > 0.0);
        let b = bounds(o.iter());
        assert!((b[2] - b[0] - c.diameter_um).abs() < 1e-9);
        let t = b[3] - b[1];
        assert!(
            t <= c.thickness_um + 1e-9 && t > 0.95 * c.thickness_um,
            "{t}"
        );
    }
}
