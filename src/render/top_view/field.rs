//! The cells of one top-view field: objects built one by one, then packed.
//!
//! Objects ([`ObjectKind`]):
//! - **flat clusters** of 2–`max_cluster` discocytes or tilted cells, grown
//!   by attaching each new cell to a random member at a random angle so
//!   that their undeformed outlines overlap along a chord of 1.8–5 µm; both
//!   outlines are then flattened onto the line through their crossings, so
//!   the contact is one shared straight membrane (drawn by both cells, twice
//!   as bright as a free rim). A new cell that overlaps a third member
//!   along a chord of 1.2–6 µm makes a second contact (a closed loop);
//!   one that comes closer than the clearance to a member without such a
//!   chord is rejected;
//! - **rouleaux lying on their side**, 3–8 cells: the section through the
//!   axis shows the side view (`render::shapes`, flat or gently sigmoid /
//!   male-female interfaces of 0.2–0.8 µm), each interface one line;
//! - **near misses**, the hard negatives: two cells whose outlines come
//!   `near_miss_gap_um` apart (0.3–1 µm) at their closest point, without
//!   touching;
//! - **single cells**: discocytes, tilted, crenated, or on edge.
//!
//! The number of cells is `density_per_mm2` over the field grown by
//! `margin_um` on every side (so cells are cut by the image border as in
//! a real field of a larger slide), `aggregated_fraction` of them in
//! clusters and rouleaux (`rouleau_share` of those in rouleaux),
//! `near_miss_fraction` of the rest in near-miss pairs. Objects are packed
//! by [`super::packing::relax`] keeping `clearance_um` between objects;
//! where the packing could not make room (above ≈ 2 × 10⁴ cells/mm² of
//! mostly single cells, or ≈ 3 × 10⁴ with many rouleaux), an object whose
//! exact outline still comes within 0.9 × the clearance of another
//! object's is dropped (the one with fewer cells). What was meant is kept
//! ([`DesignedPair`]); what counts is the truth measured on the final
//! geometry (`super::truth`).

use super::cells::{BaseShape, CellKind, TopCell};
use super::geometry::{
    area, bbox, boxes_near, centroid, indexed_distance, perimeter, EdgeGrid, Outline,
};
use super::packing::{pack, probes_of, PackSettings, Probe};
use crate::error::{Error, Result};
use crate::render::compose::ExactAggregate;
use crate::render::shapes::{lone_cell, AggregateSpec, CellSpec, InterfaceClass, InterfaceSpec};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// What a field is made of.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FieldSpec {
    /// Target cells per mm² (the paper's almost covered bottom: ≈ 2.9 × 10⁴).
    pub density_per_mm2: f64,
    /// Target fraction of cells built into clusters and rouleaux.
    pub aggregated_fraction: f64,
    /// Share of those cells in rouleaux lying on their side.
    pub rouleau_share: f64,
    /// Fraction of discocytes drawn tilted (ellipses).
    pub tilted_fraction: f64,
    /// Fraction of single cells drawn crenated.
    pub crenated_fraction: f64,
    /// Fraction of single cells standing on edge.
    pub on_edge_fraction: f64,
    /// Fraction of the non-aggregated cells placed in near-miss pairs.
    pub near_miss_fraction: f64,
    /// Gap of a near-miss pair at its closest point (µm), [low, high].
    pub near_miss_gap_um: [f64; 2],
    /// Clearance kept between separate objects (µm).
    pub clearance_um: f64,
    /// Discocyte diameter range (µm).
    pub diameter_um: [f64; 2],
    /// Per-cell brightness range (log-uniform).
    pub brightness: [f64; 2],
    /// Largest flat cluster (cells).
    pub max_cluster: usize,
    /// Band around the field that is filled too (µm).
    pub margin_um: f64,
}

impl Default for FieldSpec {
    fn default() -> Self {
        FieldSpec {
            density_per_mm2: 2.0e4,
            aggregated_fraction: 0.5,
            rouleau_share: 0.35,
            tilted_fraction: 0.2,
            crenated_fraction: 0.12,
            on_edge_fraction: 0.06,
            near_miss_fraction: 0.25,
            near_miss_gap_um: [0.3, 1.0],
            clearance_um: 1.0,
            diameter_um: [6.8, 8.4],
            brightness: [0.55, 1.5],
            max_cluster: 8,
            margin_um: 6.0,
        }
    }
}

impl FieldSpec {
    /// The same field with what lets it reach the paper's ≈ 2.9 × 10⁴
    /// cells/mm² (flat cells of 6.8–8.4 µm fill a bottom at ≈ 2 × 10⁴):
    /// cells of 6.2–7.6 µm, half of them tilted, three quarters of the
    /// aggregated ones in rouleaux on their side, 0.9 µm between objects.
    pub fn dense(self) -> Self {
        FieldSpec {
            diameter_um: [6.2, 7.6],
            tilted_fraction: 0.5,
            rouleau_share: self.rouleau_share.max(0.75),
            clearance_um: 0.9,
            ..self
        }
    }

    /// Reject impossible specifications.
    pub(crate) fn validate(&self) -> Result<()> {
        if !(self.density_per_mm2.is_finite() && (0.0..=6.0e4).contains(&self.density_per_mm2)) {
            return Err(Error::invalid(
                "--density-per-mm2",
                self.density_per_mm2,
                "must be in [0, 60000] cells/mm²",
            ));
        }
        for (name, v) in [
            ("--aggregated", self.aggregated_fraction),
            ("rouleau_share", self.rouleau_share),
            ("tilted_fraction", self.tilted_fraction),
            ("crenated_fraction", self.crenated_fraction),
            ("on_edge_fraction", self.on_edge_fraction),
            ("near_miss_fraction", self.near_miss_fraction),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(Error::invalid(name, v, "must be a fraction in [0, 1]"));
            }
        }
        let [g0, g1] = self.near_miss_gap_um;
        if !(g0 > 0.0 && g1 >= g0 && g1 < self.clearance_um + 2.0) {
            return Err(Error::invalid(
                "near_miss_gap_um",
                format!("{g0}..{g1}"),
                "need 0 < low ≤ high",
            ));
        }
        let [d0, d1] = self.diameter_um;
        if !(d0 >= 4.0 && d1 >= d0 && d1 <= 12.0) {
            return Err(Error::invalid(
                "diameter_um",
                format!("{d0}..{d1}"),
                "need 4 ≤ low ≤ high ≤ 12 µm",
            ));
        }
        let [b0, b1] = self.brightness;
        if !(b0 > 0.0 && b1 >= b0) {
            return Err(Error::invalid(
                "brightness",
                format!("{b0}..{b1}"),
                "need 0 < low ≤ high",
            ));
        }
        if !(self.clearance_um > 0.0 && self.margin_um >= 0.0 && self.max_cluster >= 2) {
            return Err(Error::invalid(
                "clearance/margin/max_cluster",
                format!(
                    "{}/{}/{}",
                    self.clearance_um, self.margin_um, self.max_cluster
                ),
                "need clearance > 0, margin ≥ 0, max_cluster ≥ 2",
            ));
        }
        Ok(())
    }
}

/// What the generator built an object as.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub(crate) enum ObjectKind {
    /// Flat cells in contact along shared lines.
    Cluster,
    /// A rouleau lying on its side.
    Rouleau,
    /// Two cells close but apart.
    NearMiss,
    /// One cell.
    Single,
}

/// What the generator meant a pair of cells to be.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub(crate) enum PairIntent {
    /// A flattened contact of a flat cluster.
    SharedLine,
    /// An interface of a rouleau.
    RouleauInterface,
    /// Two cells a small gap apart.
    NearMiss,
}

/// A pair the generator placed on purpose.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub(crate) struct DesignedPair {
    /// The two cells (indices into the scene's cells).
    pub(crate) cells: [usize; 2],
    /// What it was meant as.
    pub(crate) intent: PairIntent,
    /// Chord of the flattened contact, or the near miss's gap (µm).
    pub(crate) length_um: f64,
}

/// The cells of a field, exact geometry in image µm.
#[derive(Debug, Clone, PartialEq)]
pub struct TopViewScene {
    /// Field of view [width, height] (µm).
    pub(crate) field_um: [f64; 2],
    /// Every cell, in the field or in the margin.
    pub cells: Vec<TopCell>,
    /// The kind of each object (indexed by `TopCell::particle`).
    pub(crate) objects: Vec<ObjectKind>,
    /// The pairs placed on purpose.
    pub(crate) designed: Vec<DesignedPair>,
    /// Objects dropped because the packing found no room for them.
    pub(crate) dropped_objects: usize,
}

struct Object {
    kind: ObjectKind,
    cells: Vec<TopCell>,
    pairs: Vec<([usize; 2], PairIntent, f64)>,
}

fn uniform(rng: &mut ChaCha8Rng, r: [f64; 2]) -> f64 {
    r[0] + (r[1] - r[0]) * rng.random::<f64>()
}

fn cell_at(
    kind: CellKind,
    shape: BaseShape,
    centre: [f64; 2],
    spec: &FieldSpec,
    rng: &mut ChaCha8Rng,
) -> TopCell {
    let brightness = uniform(rng, [spec.brightness[0].ln(), spec.brightness[1].ln()]).exp();
    let (rim_glow, centre_glow) = if kind == CellKind::OnEdge {
        let g = uniform(rng, [0.0, 0.1]);
        (g, g)
    } else {
        let r = uniform(rng, [0.15, 0.45]);
        (r, r * uniform(rng, [0.15, 0.6]))
    };
    TopCell {
        kind,
        centre_um: centre,
        shape,
        outline_um: shape.outline(centre),
        brightness,
        rim_glow,
        centre_glow,
        particle: 0,
    }
}

/// A discocyte, possibly tilted.
fn flat_shape(spec: &FieldSpec, rng: &mut ChaCha8Rng) -> (CellKind, BaseShape) {
    let a = 0.5 * uniform(rng, spec.diameter_um);
    if rng.random::<f64>() < spec.tilted_fraction {
        let b = a * uniform(rng, [0.55, 0.9]);
        let angle_rad = uniform(rng, [0.0, PI]);
        (
            CellKind::Tilted,
            BaseShape::Ellipse {
                a_um: a,
                b_um: b,
                angle_rad,
            },
        )
    } else {
        (
            CellKind::Discocyte,
            BaseShape::Ellipse {
                a_um: a,
                b_um: a,
                angle_rad: 0.0,
            },
        )
    }
}

/// A single cell's shape: crenated, on edge (`None`: the caller builds it) or flat.
fn single_shape(spec: &FieldSpec, rng: &mut ChaCha8Rng) -> Option<(CellKind, BaseShape)> {
    let u = rng.random::<f64>();
    if u < spec.crenated_fraction {
        let radius_um = 0.46 * uniform(rng, spec.diameter_um);
        Some((
            CellKind::Crenated,
            BaseShape::Crenated {
                radius_um,
                spicules: rng.random_range(8..=14),
                amplitude: uniform(rng, [0.03, 0.07]),
                phase_rad: uniform(rng, [0.0, 2.0 * PI]),
            },
        ))
    } else if u < spec.crenated_fraction + spec.on_edge_fraction {
        None
    } else {
        Some(flat_shape(spec, rng))
    }
}

/// Place a side-view outline (µm, y up, about its own origin) into the image frame.
fn side_view_in_image(outline: &[[f64; 2]], angle: f64, at: [f64; 2]) -> Outline {
    let (s, c) = angle.sin_cos();
    outline
        .iter()
        .map(|p| {
            let (x, y) = (p[0], -p[1]);
            [at[0] + c * x - s * y, at[1] + s * x + c * y]
        })
        .collect()
}

fn on_edge_cell(outline: Outline, spec: &FieldSpec, rng: &mut ChaCha8Rng) -> TopCell {
    let c = centroid(&outline);
    let mut cell = cell_at(CellKind::OnEdge, BaseShape::SideView, c, spec, rng);
    cell.outline_um = outline;
    cell
}

fn single(spec: &FieldSpec, rng: &mut ChaCha8Rng) -> Object {
    let cell = match single_shape(spec, rng) {
        Some((kind, shape)) => cell_at(kind, shape, [0.0, 0.0], spec, rng),
        None => {
            let cs = CellSpec {
                diameter_um: uniform(rng, spec.diameter_um),
                thickness_um: uniform(rng, [1.8, 2.4]),
                dimple_um: uniform(rng, [0.0, 0.35]),
            };
            let angle = uniform(rng, [0.0, 2.0 * PI]);
            on_edge_cell(
                side_view_in_image(&lone_cell(cs), angle, [0.0, 0.0]),
                spec,
                rng,
            )
        }
    };
    Object {
        kind: ObjectKind::Single,
        cells: vec![cell],
        pairs: vec![],
    }
}

/// The chord of two crossing outlines: its length (0 when they do not
/// cross) and its end points (the two crossings farthest apart).
fn chord(a: &[[f64; 2]], b: &EdgeGrid) -> (f64, [[f64; 2]; 2]) {
    let x = b.crossings_with(a);
    let mut best = (0.0, [[0.0; 2]; 2]);
    for i in 0..x.len() {
        for j in i + 1..x.len() {
            let d = (x[i][0] - x[j][0]).hypot(x[i][1] - x[j][1]);
            if d > best.0 {
                best = (d, [x[i], x[j]]);
            }
        }
    }
    best
}

fn cluster(n: usize, spec: &FieldSpec, rng: &mut ChaCha8Rng) -> Object {
    let (kind, shape) = flat_shape(spec, rng);
    let mut cells = vec![cell_at(kind, shape, [0.0, 0.0], spec, rng)];
    let mut grids = vec![EdgeGrid::new(&cells[0].outline_um, 0.5)];
    let mut contacts: Vec<[usize; 2]> = Vec::new();
    let mut tries = 0;
    while cells.len() < n && tries < 40 * n {
        tries += 1;
        let m = rng.random_range(0..cells.len());
        let theta = uniform(rng, [0.0, 2.0 * PI]);
        let (kind, shape) = flat_shape(spec, rng);
        let r1 = cells[m].shape.radius_at(theta);
        let r2 = shape.radius_at(theta + PI);
        let want = uniform(rng, [1.8, 5.0]).min(1.5 * r1.min(r2));
        let d = (r1 * r1 - 0.25 * want * want).sqrt() + (r2 * r2 - 0.25 * want * want).sqrt();
        let c = [
            cells[m].centre_um[0] + d * theta.cos(),
            cells[m].centre_um[1] + d * theta.sin(),
        ];
        let cand = cell_at(kind, shape, c, spec, rng);
        let (len_m, _) = chord(&cand.outline_um, &grids[m]);
        if len_m < 1.2 {
            continue;
        }
        let mut extra = Vec::new();
        let mut ok = true;
        for (j, other) in cells.iter().enumerate() {
            if j == m {
                continue;
            }
            let dist = indexed_distance(&cand.outline_um, &grids[j], spec.clearance_um);
            if dist == 0.0 {
                let (len, _) = chord(&cand.outline_um, &grids[j]);
                let centre_inside = super::geometry::contains(&other.outline_um, cand.centre_um)
                    || super::geometry::contains(&cand.outline_um, other.centre_um);
                if (1.2..=6.0).contains(&len) && !centre_inside {
                    extra.push(j);
                } else {
                    ok = false;
                }
            } else if dist < spec.clearance_um {
                ok = false;
            }
            if !ok {
                break;
            }
        }
        if !ok {
            continue;
        }
        let k = cells.len();
        grids.push(EdgeGrid::new(&cand.outline_um, 0.5));
        cells.push(cand);
        contacts.push([m, k]);
        contacts.extend(extra.into_iter().map(|j| [j, k]));
    }
    // Flatten every contact onto the line through the undeformed outlines' crossings.
    let mut pairs = Vec::new();
    for &[i, j] in &contacts {
        let (len, x) = chord(grids[i].outline(), &grids[j]);
        cells[i].flatten(x[0], x[1]);
        cells[j].flatten(x[0], x[1]);
        pairs.push(([i, j], PairIntent::SharedLine, len));
    }
    Object {
        kind: if cells.len() >= 2 {
            ObjectKind::Cluster
        } else {
            ObjectKind::Single
        },
        cells,
        pairs,
    }
}

fn rouleau(n: usize, spec: &FieldSpec, rng: &mut ChaCha8Rng) -> Option<Object> {
    let cells: Vec<CellSpec> = (0..n)
        .map(|_| CellSpec {
            diameter_um: uniform(rng, spec.diameter_um),
            thickness_um: uniform(rng, [1.8, 2.4]),
            dimple_um: 0.0,
        })
        .collect();
    let interfaces: Vec<InterfaceSpec> = (0..n - 1)
        .map(|_| {
            let u = rng.random::<f64>();
            let class = if u < 0.6 {
                InterfaceClass::Flat
            } else if u < 0.8 {
                InterfaceClass::MaleFemale
            } else {
                InterfaceClass::Sigmoid
            };
            InterfaceSpec {
                class,
                amplitude_um: if class == InterfaceClass::Flat {
                    0.0
                } else {
                    uniform(rng, [0.2, 0.8])
                },
                sign: if rng.random::<bool>() { 1.0 } else { -1.0 },
            }
        })
        .collect();
    let mut agg_spec = AggregateSpec {
        cells: cells.clone(),
        interfaces,
    };
    let agg = match ExactAggregate::parametric(&agg_spec) {
        Ok(a) => a,
        Err(_) => {
            for f in agg_spec.interfaces.iter_mut() {
                f.class = InterfaceClass::Flat;
                f.amplitude_um = 0.0;
            }
            ExactAggregate::parametric(&agg_spec).ok()?
        }
    };
    let angle = uniform(rng, [0.0, 2.0 * PI]);
    let cells: Vec<TopCell> = agg
        .cells
        .iter()
        .map(|o| on_edge_cell(side_view_in_image(o, angle, [0.0, 0.0]), spec, rng))
        .collect();
    let pairs = agg
        .interfaces
        .iter()
        .map(|f| {
            let len = super::geometry::polyline_length(&f.points_um);
            (f.cells, PairIntent::RouleauInterface, len)
        })
        .collect();
    Some(Object {
        kind: ObjectKind::Rouleau,
        cells,
        pairs,
    })
}

fn near_miss(spec: &FieldSpec, rng: &mut ChaCha8Rng) -> Object {
    let pick = |rng: &mut ChaCha8Rng| loop {
        if let Some(s) = single_shape(spec, rng) {
            return s;
        }
    };
    let (ka, sa) = pick(rng);
    let (kb, sb) = pick(rng);
    let gap = uniform(rng, spec.near_miss_gap_um);
    let theta = uniform(rng, [0.0, 2.0 * PI]);
    let a = cell_at(ka, sa, [0.0, 0.0], spec, rng);
    let mut d = sa.radius_at(theta) + sb.radius_at(theta + PI) + gap;
    let mut b = cell_at(kb, sb, [d * theta.cos(), d * theta.sin()], spec, rng);
    let grid_a = EdgeGrid::new(&a.outline_um, 0.5);
    for _ in 0..6 {
        let actual = indexed_distance(&b.outline_um, &grid_a, gap + 3.0);
        let step = if actual == 0.0 { 0.5 } else { gap - actual };
        if step.abs() < 1e-4 {
            break;
        }
        d += step;
        b.centre_um = [d * theta.cos(), d * theta.sin()];
        b.outline_um = sb.outline(b.centre_um);
    }
    Object {
        kind: ObjectKind::NearMiss,
        cells: vec![a, b],
        pairs: vec![([0, 1], PairIntent::NearMiss, gap)],
    }
}

/// Build the objects of a field and pack them into it.
pub(crate) fn generate_field(
    spec: &FieldSpec,
    field_um: [f64; 2],
    rng: &mut ChaCha8Rng,
) -> Result<TopViewScene> {
    spec.validate()?;
    let m = spec.margin_um;
    let domain = [-m, -m, field_um[0] + m, field_um[1] + m];
    let area_mm2 = (domain[2] - domain[0]) * (domain[3] - domain[1]) * 1e-6;
    let total = (spec.density_per_mm2 * area_mm2).round() as usize;
    let n_agg = (spec.aggregated_fraction * total as f64).round() as usize;
    let mut objects: Vec<Object> = Vec::new();
    let mut in_agg = 0;
    while in_agg < n_agg {
        let left = n_agg - in_agg;
        let obj = if left >= 3 && rng.random::<f64>() < spec.rouleau_share {
            let n = rng.random_range(3..=8usize).min(left);
            rouleau(n, spec, rng)
        } else {
            // Sizes 2, 3, … with geometrically falling odds (mean ≈ 3.5).
            let mut n = 2;
            while n < spec.max_cluster && rng.random::<f64>() < 0.6 {
                n += 1;
            }
            Some(cluster(n.min(left.max(2)), spec, rng))
        };
        if let Some(o) = obj {
            in_agg += o.cells.len();
            objects.push(o);
        }
    }
    let rest = total.saturating_sub(in_agg);
    let pairs = ((spec.near_miss_fraction * rest as f64) / 2.0).round() as usize;
    for _ in 0..pairs {
        objects.push(near_miss(spec, rng));
    }
    for _ in 0..rest.saturating_sub(2 * pairs) {
        objects.push(single(spec, rng));
    }
    // What cannot fit is not packed: objects (in a random order) are left
    // out while their footprints, each cell grown by half the clearance,
    // exceed 78 % of the domain (random jammed discs cover ≈ 84 %).
    let grown = |c: &TopCell| {
        let h = 0.5 * spec.clearance_um;
        area(&c.outline_um) + perimeter(&c.outline_um) * h + PI * h * h
    };
    let mut footprint: f64 = objects.iter().flat_map(|o| o.cells.iter()).map(grown).sum();
    let room = 0.78 * (domain[2] - domain[0]) * (domain[3] - domain[1]);
    let mut left_out = 0;
    if footprint > room {
        let mut order: Vec<usize> = (0..objects.len()).collect();
        for i in (1..order.len()).rev() {
            order.swap(i, rng.random_range(0..=i));
        }
        let mut keep = vec![true; objects.len()];
        for &k in &order {
            if footprint <= room {
                break;
            }
            footprint -= objects[k].cells.iter().map(grown).sum::<f64>();
            keep[k] = false;
            left_out += 1;
        }
        let mut k = 0;
        objects.retain(|_| {
            k += 1;
            keep[k - 1]
        });
    }
    // Centre each object on its bounding box; its probes follow.
    let mut probes: Vec<Vec<Probe>> = Vec::with_capacity(objects.len());
    for o in objects.iter_mut() {
        let all: Vec<[f64; 2]> = o
            .cells
            .iter()
            .flat_map(|c| c.outline_um.iter().copied())
            .collect();
        let b = bbox(&all);
        let shift = [-0.5 * (b[0] + b[2]), -0.5 * (b[1] + b[3])];
        for c in o.cells.iter_mut() {
            translate(c, shift);
        }
        probes.push(
            o.cells
                .iter()
                .flat_map(|c| probes_of(&c.outline_um, 0.5 * spec.clearance_um))
                .collect(),
        );
    }
    let mut positions: Vec<[f64; 2]> = objects
        .iter()
        .map(|_| {
            [
                uniform(rng, [domain[0], domain[2]]),
                uniform(rng, [domain[1], domain[3]]),
            ]
        })
        .collect();
    let weights: Vec<f64> = objects.iter().map(|o| o.cells.len() as f64).collect();
    pack(
        &mut positions,
        &probes,
        &weights,
        &PackSettings {
            domain_um: domain,
            max_step_um: 0.6,
            tolerance_um: 0.01,
            max_sweeps: 60,
        },
    );
    for (o, p) in objects.iter_mut().zip(&positions) {
        for c in o.cells.iter_mut() {
            translate(c, *p);
        }
    }
    let alive = resolve_conflicts(&objects, spec.clearance_um * 0.9);
    let mut scene = TopViewScene {
        field_um,
        cells: Vec::new(),
        objects: Vec::new(),
        designed: Vec::new(),
        dropped_objects: left_out + alive.iter().filter(|a| !**a).count(),
    };
    for (o, _) in objects.into_iter().zip(&alive).filter(|(_, a)| **a) {
        let k = scene.objects.len();
        let base = scene.cells.len();
        scene.objects.push(o.kind);
        for mut c in o.cells {
            c.particle = k;
            scene.cells.push(c);
        }
        for (ab, intent, len) in o.pairs {
            scene.designed.push(DesignedPair {
                cells: [base + ab[0], base + ab[1]],
                intent,
                length_um: len,
            });
        }
    }
    Ok(scene)
}

fn translate(c: &mut TopCell, d: [f64; 2]) {
    c.centre_um = [c.centre_um[0] + d[0], c.centre_um[1] + d[1]];
    for p in c.outline_um.iter_mut() {
        p[0] += d[0];
        p[1] += d[1];
    }
}

/// Which objects stay: while two cells of different objects come closer
/// than `min_gap_um`, drop the object with fewer cells (the later on ties).
fn resolve_conflicts(objects: &[Object], min_gap_um: f64) -> Vec<bool> {
    let mut flat: Vec<(usize, &TopCell, [f64; 4], EdgeGrid)> = Vec::new();
    for (k, o) in objects.iter().enumerate() {
        for c in &o.cells {
            flat.push((k, c, bbox(&c.outline_um), EdgeGrid::new(&c.outline_um, 0.5)));
        }
    }
    // Sweep in x so only neighbours are compared.
    flat.sort_by(|a, b| a.2[0].total_cmp(&b.2[0]));
    let mut conflicts = Vec::new();
    for i in 0..flat.len() {
        for j in i + 1..flat.len() {
            if flat[j].2[0] > flat[i].2[2] + min_gap_um {
                break;
            }
            let (ka, kb) = (flat[i].0, flat[j].0);
            if ka == kb || !boxes_near(&flat[i].2, &flat[j].2, min_gap_um) {
                continue;
            }
            if indexed_distance(&flat[i].1.outline_um, &flat[j].3, min_gap_um) < min_gap_um {
                conflicts.push((ka.min(kb), ka.max(kb)));
            }
        }
    }
    conflicts.sort_unstable();
    conflicts.dedup();
    let mut alive = vec![true; objects.len()];
    for (a, b) in conflicts {
        if !(alive[a] && alive[b]) {
            continue;
        }
        let drop = if objects[a].cells.len() < objects[b].cells.len() {
            a
        } else {
            b
        };
        alive[drop] = false;
    }
    alive
}

#[cfg(test)]
mod tests {
    use super::super::geometry::outline_distance;
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn dense_field_keeps_clearance_and_contacts() {
        let spec = FieldSpec {
            density_per_mm2: 2.9e4,
            aggregated_fraction: 0.8,
            ..FieldSpec::default()
        }
        .dense();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let scene = generate_field(&spec, [60.0, 60.0], &mut rng).unwrap();
        let cells = &scene.cells;
        let area = 72.0 * 72.0 * 1e-6;
        let density = cells.len() as f64 / area;
        assert!(density > 2.3e4, "density {density}");
        // Cells of different objects keep 0.9 × the clearance.
        for i in 0..cells.len() {
            for j in i + 1..cells.len() {
                if cells[i].particle != cells[j].particle {
                    let d = outline_distance(&cells[i].outline_um, &cells[j].outline_um, 1.0);
                    assert!(d >= 0.9 * spec.clearance_um - 1e-9, "{i} {j} {d}");
                }
            }
        }
        // Flattened contacts share a chord: the outlines touch without
        // crossing (but where a third contact's flattening cuts into it).
        let shared: Vec<f64> = scene
            .designed
            .iter()
            .filter(|p| p.intent == PairIntent::SharedLine)
            .map(|p| {
                assert!(p.length_um >= 1.2, "{}", p.length_um);
                let (a, b) = (&cells[p.cells[0]].outline_um, &cells[p.cells[1]].outline_um);
                outline_distance(a, b, 1.0)
            })
            .collect();
        assert!(shared.len() >= 5, "{}", shared.len());
        let apart = shared.iter().filter(|&&d| d > 1e-6).count();
        assert!(apart * 10 <= shared.len(), "{apart} of {}", shared.len());
        assert!(shared.iter().all(|&d| d < 0.5), "{shared:?}");
    }
}
