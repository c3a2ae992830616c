//! Cells, aggregates and their interfaces, read off the pruned skeleton
//! (docs/design.md, "The image side" step 5; paper S.I. "Contact zone contour extraction").
//!
//! - An **aggregate** is an 8-connected skeleton component.
//! - Its **cells** are the faces of the skeleton: the bounded 4-connected
//!   regions of the complement enclosed by that component (labelled in the
//!   component's own bounding box), at least `min_cell_area_px` large.
//! - An **interface** is a branch whose two sides are two different cells:
//!   each branch pixel votes with the regions of its 4-neighbours, and the
//!   two leading votes must both be cells (the second at least a quarter of
//!   the first). Several branches separating the same pair (a spur left on
//!   the interface, pieces of a contact split by a fragment) are chained
//!   through their shared nodes: one contact per touching pair.
//! - **Fragments** of a cell (a face cut off where its interior pinches
//!   shut) are merged into the cell first ([`super::fragments`]): no
//!   interface inside a cell.
//! - Interfaces are **ordered from one tip**: the cells and interfaces form a
//!   graph; the walk starts at a cell with one neighbour (the one with the
//!   smallest centroid x, then y) and visits cells breadth first, so in a
//!   rouleau index 0 is the interface at a tip and the indices follow the chain.

use super::cell_outline::trace_region;
use super::components::{components_8, LocalComplement, OUTSIDE, WALL};
use super::fragments::merge_fragments;
use super::grid_search::first_minimum;
use super::skeleton_graph::SkeletonGraph;
use super::subpixel::{refine_point, refine_polyline};
use crate::raster::{Gray, Mask};

/// A cell interior found in the skeleton.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Cell {
    /// Interior area in pixels.
    pub(crate) area_px: usize,
    /// Centroid of the interior, [x, y] pixels.
    pub(crate) centroid: [f64; 2],
    /// Skeleton pixels bounding the interior (its outline), [x, y] pixels, raster order.
    pub(crate) outline: Vec<[f64; 2]>,
    /// The interior's outer boundary pixels in order around it, [x, y]
    /// pixels ([`super::cell_outline::trace_region`]).
    pub(crate) chain: Vec<[f64; 2]>,
}

/// An interface between two cells.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct FoundInterface {
    /// The two cells (indices into [`FoundAggregate::cells`]).
    pub(crate) cells: [usize; 2],
    /// Polyline from one junction to the other, [x, y] pixels; the end
    /// points are the refined junction positions ([`refine_junction`]).
    pub(crate) polyline_px: Vec<[f64; 2]>,
    /// At each end, the parabolas (pixels) fitted to the other membranes
    /// leaving that junction: where the interface meets them
    /// is the junction ([`super::pipeline`] slides the ends along the fitted sine to them).
    pub(crate) end_lines_px: [Vec<Line>; 2],
    /// At each end, the other branches leaving its junction, along which
    /// the contact may go on ([`super::contact_end::continuation`]).
    pub(crate) continuations: [Vec<Continuation>; 2],
}

/// A branch leaving an interface's junction, followed for at most
/// `CONTINUATION_PX`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Continuation {
    /// Its pixels, refined, ordered away from the junction.
    pub(crate) points_px: Vec<[f64; 2]>,
    /// Whether it ends at its far node (shorter than `CONTINUATION_PX`),
    /// not at the cut.
    pub(crate) reaches_node: bool,
}

/// A membrane near a junction, as a parabola in its own frame (pixels).
pub(crate) type Line = MembraneCurve;

/// One aggregate (or lone cell) of the image.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct FoundAggregate {
    /// Its cells.
    pub(crate) cells: Vec<Cell>,
    /// Its interfaces, ordered from one tip.
    pub(crate) interfaces: Vec<FoundInterface>,
    /// Whether its skeleton comes within the border margin of the image edge.
    pub(crate) touches_border: bool,
    /// Bounding box of its skeleton, [x0, y0, x1, y1] pixels (inclusive).
    pub(crate) bbox: [usize; 4],
}

/// Find the aggregates of `skel` (with its graph `graph`); components
/// without any cell (debris, open curves) are left out. `image` (the
/// denoised page) moves interface and junction-ring points to the sub-pixel
/// membrane centre.
pub(crate) fn find_aggregates(
    skel: &Mask,
    graph: &SkeletonGraph,
    image: Option<&Gray>,
    min_cell_area_px: usize,
    border_margin_px: usize,
) -> Vec<FoundAggregate> {
    let width = skel.width;
    let comps = components_8(skel);
    // Pixel → component through the sorted skeleton pixels (a few thousand),
    // not a whole-image table.
    let mut comp_of: Vec<(usize, usize)> = comps
        .iter()
        .enumerate()
        .flat_map(|(c, comp)| comp.iter().map(move |&i| (i, c)))
        .collect();
    comp_of.sort_unstable();
    let mut branches_of: Vec<Vec<usize>> = vec![Vec::new(); comps.len()];
    for (k, b) in graph.branches.iter().enumerate() {
        if let Some(&p) = b.pixels.first() {
            if let Ok(at) = comp_of.binary_search_by_key(&p, |e| e.0) {
                branches_of[comp_of[at].1].push(k);
            }
        }
    }
    let mut out = Vec::new();
    for (c, comp) in comps.iter().enumerate() {
        let mut lc = LocalComplement::new(comp, width);
        merge_fragments(&mut lc, min_cell_area_px);
        // Enclosed regions large enough to be cells, in label order.
        let cell_of_label: Vec<Option<usize>> = {
            let mut next = 0;
            (0..lc.n_labels())
                .map(|l| {
                    (l >= 2 && lc.areas[l] >= min_cell_area_px).then(|| {
                        next += 1;
                        next - 1
                    })
                })
                .collect()
        };
        let n_cells = cell_of_label.iter().flatten().count();
        if n_cells == 0 {
            continue;
        }
        let cells = describe_cells(comp, &lc, &cell_of_label, n_cells, width);
        let side_of = |x: i64, y: i64| -> Option<Side> {
            match lc.label_at(x, y) {
                WALL => None,
                OUTSIDE => Some(Side::Outside),
                l => cell_of_label[l as usize].map(Side::Cell),
            }
        };
        let mut pair_branches: Vec<([usize; 2], usize)> = Vec::new();
        for &k in &branches_of[c] {
            if let Some(pair) = separated_cells(&graph.branches[k].pixels, width, &side_of) {
                pair_branches.push((pair, k));
            }
        }
        pair_branches.sort_unstable();
        let interface_branches: Vec<usize> = pair_branches.iter().map(|p| p.1).collect();
        let mut interfaces = Vec::new();
        let mut i = 0;
        while i < pair_branches.len() {
            let pair = pair_branches[i].0;
            let j = (i..pair_branches.len())
                .find(|&j| pair_branches[j].0 != pair)
                .unwrap_or(pair_branches.len());
            let ks: Vec<usize> = pair_branches[i..j].iter().map(|p| p.1).collect();
            let (poly, ends) = chain_branches(graph, &ks);
            let continuations = ends.map(|n| continuations(graph, image, n, &interface_branches));
            let poly = match image {
                Some(img) => refine_polyline(img, &poly),
                None => poly,
            };
            let end_lines_px = ends.map(|n| branch_lines(graph, image, n, &ks));
            interfaces.push(FoundInterface {
                cells: pair,
                polyline_px: refine_ends(graph, image, poly, ends, &end_lines_px),
                end_lines_px,
                continuations,
            });
            i = j;
        }
        let interfaces = order_from_tip(interfaces, &cells);
        let (xs, ys) = (
            comp.iter().map(|&i| i % width),
            comp.iter().map(|&i| i / width),
        );
        let bbox = [
            xs.clone().min().unwrap_or(0),
            ys.clone().min().unwrap_or(0),
            xs.max().unwrap_or(0),
            ys.max().unwrap_or(0),
        ];
        let m = border_margin_px;
        let touches_border =
            bbox[0] < m || bbox[1] < m || bbox[2] + m >= skel.width || bbox[3] + m >= skel.height;
        out.push(FoundAggregate {
            cells,
            interfaces,
            touches_border,
            bbox,
        });
    }
    out
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Side {
    Outside,
    Cell(usize),
}

fn describe_cells(
    comp: &[usize],
    lc: &LocalComplement,
    cell_of_label: &[Option<usize>],
    n_cells: usize,
    width: usize,
) -> Vec<Cell> {
    let mut sums = vec![(0.0f64, 0.0f64); n_cells];
    for (ly, row) in lc.labels.chunks_exact(lc.w).enumerate() {
        let y = (ly as i64 + lc.y0) as f64;
        for (lx, &l) in row.iter().enumerate() {
            if let Some(c) = cell_of_label[l as usize] {
                sums[c].0 += (lx as i64 + lc.x0) as f64;
                sums[c].1 += y;
            }
        }
    }
    // A wall pixel is on a cell's outline when it touches the cell, diagonals
    // included: the outermost pixels of a rim often touch the interior only
    // diagonally, and leaving them out would shorten the measured diameter.
    let mut outlines: Vec<Vec<[f64; 2]>> = vec![Vec::new(); n_cells];
    let stride = lc.w as i64;
    for &p in comp {
        let (x, y) = ((p % width) as i64, (p / width) as i64);
        // The box is the walls' grown by one, so every neighbour is inside it.
        let centre = (y - lc.y0) * stride + (x - lc.x0);
        let mut seen: [Option<usize>; 8] = [None; 8];
        for (k, (dx, dy)) in crate::raster::NEIGHBOURS_8.into_iter().enumerate() {
            let label = lc.labels[(centre + dy * stride + dx) as usize];
            if let Some(c) = cell_of_label[label as usize] {
                if !seen.contains(&Some(c)) {
                    outlines[c].push([x as f64, y as f64]);
                }
                seen[k] = Some(c);
            }
        }
    }
    let mut label_area = vec![0usize; n_cells];
    let mut chains: Vec<Vec<[f64; 2]>> = vec![Vec::new(); n_cells];
    for (l, c) in cell_of_label.iter().enumerate() {
        if let Some(c) = c {
            label_area[*c] = lc.areas[l];
            chains[*c] = trace_region(&lc.labels, lc.w, lc.h, l as u32)
                .into_iter()
                .map(|p| [(p[0] + lc.x0) as f64, (p[1] + lc.y0) as f64])
                .collect();
        }
    }
    (0..n_cells)
        .map(|c| Cell {
            area_px: label_area[c],
            centroid: [
                sums[c].0 / label_area[c] as f64,
                sums[c].1 / label_area[c] as f64,
            ],
            outline: std::mem::take(&mut outlines[c]),
            chain: std::mem::take(&mut chains[c]),
        })
        .collect()
}

/// The two cells a branch separates, by the votes of its pixels' 4-neighbours.
fn separated_cells(
    pixels: &[usize],
    width: usize,
    side_of: &impl Fn(i64, i64) -> Option<Side>,
) -> Option<[usize; 2]> {
    let mut votes: Vec<(Side, usize)> = Vec::new();
    for &p in pixels {
        let (x, y) = ((p % width) as i64, (p / width) as i64);
        for (dx, dy) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
            if let Some(s) = side_of(x + dx, y + dy) {
                match votes.iter_mut().find(|v| v.0 == s) {
                    Some(v) => v.1 += 1,
                    None => votes.push((s, 1)),
                }
            }
        }
    }
    votes.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    match votes.as_slice() {
        [(Side::Cell(a), na), (Side::Cell(b), nb), ..] if 4 * nb >= *na => {
            Some([(*a).min(*b), (*a).max(*b)])
        }
        _ => None,
    }
}

/// One polyline through the given branches (chained through shared nodes);
/// the longest branch alone when they do not form a simple chain.
fn chain_branches(graph: &SkeletonGraph, ks: &[usize]) -> (Vec<[f64; 2]>, [usize; 2]) {
    let longest = || {
        let k = *ks
            .iter()
            .max_by(|&&a, &&b| {
                let (la, lb) = (
                    graph.length_px(&graph.branches[a]),
                    graph.length_px(&graph.branches[b]),
                );
                la.total_cmp(&lb).then(b.cmp(&a))
            })
            .unwrap_or(&ks[0]);
        (graph.polyline(&graph.branches[k]), graph.branches[k].ends)
    };
    if ks.len() == 1 {
        let b = &graph.branches[ks[0]];
        return (graph.polyline(b), b.ends);
    }
    let count = |n: usize| {
        ks.iter()
            .map(|&k| graph.branches[k].ends.iter().filter(|&&e| e == n).count())
            .sum::<usize>()
    };
    let Some(start) = ks
        .iter()
        .flat_map(|&k| graph.branches[k].ends)
        .filter(|&n| count(n) == 1)
        .min()
    else {
        return longest();
    };
    let mut used = vec![false; ks.len()];
    let mut node = start;
    let mut out: Vec<[f64; 2]> = Vec::new();
    for _ in 0..ks.len() {
        let Some(j) =
            (0..ks.len()).find(|&j| !used[j] && graph.branches[ks[j]].ends.contains(&node))
        else {
            return longest();
        };
        used[j] = true;
        let b = &graph.branches[ks[j]];
        let mut p = graph.polyline(b);
        if b.ends[0] != node {
            p.reverse();
            node = b.ends[0];
        } else {
            node = b.ends[1];
        }
        if !out.is_empty() {
            p.remove(0);
        }
        out.extend(p);
    }
    (out, [start, node])
}

/// Longest stretch of a branch followed past a junction (pixels).
const CONTINUATION_PX: f64 = 30.0;

/// The branches at `node` other than interfaces, each up to
/// `CONTINUATION_PX` (moved to the sub-pixel membrane centre with
/// `image`): where the contact may go on past the junction
/// ([`super::contact_end::continuation`]).
fn continuations(
    graph: &SkeletonGraph,
    image: Option<&Gray>,
    node: usize,
    interface_branches: &[usize],
) -> Vec<Continuation> {
    branches_from(graph, node, interface_branches)
        .map(|pts| {
            let mut len = 0.0;
            let mut kept = vec![pts[0]];
            let mut reaches_node = true;
            for w in pts.windows(2) {
                len += (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
                if len > CONTINUATION_PX {
                    reaches_node = false;
                    break;
                }
                kept.push(w[1]);
            }
            let points_px = match image {
                Some(img) if kept.len() >= 3 => refine_polyline(img, &kept),
                _ => kept,
            };
            Continuation {
                points_px,
                reaches_node,
            }
        })
        .collect()
}

/// Radii (pixels) of the ring around a junction whose branch pixels define
/// the branch directions: inside `JUNCTION_INNER_PX` the thinning bends
/// branches towards each other, so those pixels are not used.
const JUNCTION_INNER_PX: f64 = 2.0;
/// Outer radius of that ring for the free membranes (fitted with lines).
const JUNCTION_OUTER_PX: f64 = 8.0;
/// Outer radius for the interface itself (fitted with a parabola, since a
/// sigmoid turns noticeably within a few pixels of its ends).
const INTERFACE_OUTER_PX: f64 = 10.0;
/// Largest accepted move of a junction from the skeleton's node (pixels).
const MAX_JUNCTION_SHIFT_PX: f64 = 5.0;
/// Steps of the junction's search over ±`MAX_JUNCTION_SHIFT_PX` (candidates: one more).
const JUNCTION_STEPS: usize = 400;
/// Every how many candidates the junction search's coarse pass takes.
const JUNCTION_COARSE_STRIDE: usize = 8;

/// Replace each junction end of the interface polyline by the refined
/// junction and drop the interface pixels inside the distorted zone.
fn refine_ends(
    graph: &SkeletonGraph,
    image: Option<&Gray>,
    mut poly: Vec<[f64; 2]>,
    ends: [usize; 2],
    end_lines: &[Vec<Line>; 2],
) -> Vec<[f64; 2]> {
    for (k, &node) in ends.iter().enumerate() {
        if k == 1 {
            poly.reverse();
        }
        let c = graph.nodes[node].centre;
        let dist = |p: &[f64; 2]| (p[0] - c[0]).hypot(p[1] - c[1]);
        let ring: Vec<[f64; 2]> = poly
            .iter()
            .copied()
            .take_while(|p| dist(p) < INTERFACE_OUTER_PX)
            .filter(|p| dist(p) >= JUNCTION_INNER_PX)
            .collect();
        let _ = image;
        if let Some(j) = refine_junction(c, &ring, &end_lines[k]) {
            let keep_from = poly
                .iter()
                .position(|p| dist(p) >= JUNCTION_INNER_PX)
                .unwrap_or(poly.len());
            // Keep enough of short interfaces to fit.
            if poly.len() - keep_from >= 4 {
                poly.drain(..keep_from);
            } else {
                poly.remove(0);
            }
            poly.insert(0, j);
        }
        if k == 1 {
            poly.reverse();
        }
    }
    poly
}

/// Junction position refined on the interface's own extension: a parabola
/// fitted to the interface points `ring` (between `JUNCTION_INNER_PX` and
/// `INTERFACE_OUTER_PX` from the node's centre) is followed to where it
/// comes closest, in least squares, to the lines fitted to the node's other
/// branches (between `JUNCTION_INNER_PX` and `JUNCTION_OUTER_PX`). Skeleton junctions sit off the true meeting point (the
/// thinning pulls them into the widest angle, by a pixel or more), which
/// would tilt the chord and bias sagitta and amplitude; keeping the junction
/// on the interface's extension removes the error across the interface.
/// `None` for end points, degenerate lines, or a correction of
/// `MAX_JUNCTION_SHIFT_PX` or more.
pub(crate) fn refine_junction(c: [f64; 2], ring: &[[f64; 2]], lines: &[Line]) -> Option<[f64; 2]> {
    if ring.len() < 4 || lines.len() < 2 {
        return None;
    }
    let curve = Parabola::fit(ring, c)?;
    // Walk the interface's parabola outwards past the skeleton's node and
    // keep the point closest, in least squares, to the other branches' lines.
    let cost = |x: [f64; 2]| lines_cost(x, lines);
    let (t_lo, t_hi) = (
        curve.t_node - MAX_JUNCTION_SHIFT_PX,
        curve.t_node + MAX_JUNCTION_SHIFT_PX,
    );
    // Candidates every 0.025 px, searched coarse to fine (every 0.2 px
    // first, as the end slides: the cost is as smooth on that scale).
    let at = |k: usize| curve.at(t_lo + (t_hi - t_lo) * k as f64 / JUNCTION_STEPS as f64);
    let (k, _) = first_minimum(JUNCTION_STEPS, JUNCTION_COARSE_STRIDE, |k| {
        Some(cost(at(k)))
    })?;
    let x = at(k);
    ((x[0] - c[0]).hypot(x[1] - c[1]) < MAX_JUNCTION_SHIFT_PX).then_some(x)
}

/// Sum of squared distances from `x` to the membrane curves (pixels).
pub(crate) fn lines_cost(x: [f64; 2], lines: &[Line]) -> f64 {
    lines.iter().map(|c| c.offset(x).powi(2)).sum()
}

/// y = a + b t + c t² along the principal axis of a membrane's points near
/// a junction (pixels): curved rims bend within a few pixels of the
/// junction, and a straight line through them would meet the others too far out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct MembraneCurve {
    origin: [f64; 2],
    axis: [f64; 2],
    coef: [f64; 3],
    /// Abscissae of the first and last fitted points.
    span: [f64; 2],
}

impl MembraneCurve {
    /// Fit to `pts` (at least 4).
    pub(crate) fn fit(pts: &[[f64; 2]]) -> Option<Self> {
        let p = Parabola::fit(pts, pts[0])?;
        let mut c = MembraneCurve {
            origin: p.origin,
            axis: p.axis,
            coef: p.coef,
            span: [0.0; 2],
        };
        c.span = [c.param(pts[0]), c.param(pts[pts.len() - 1])];
        Some(c)
    }

    /// Abscissae of the first and last points the curve was fitted to
    /// (for a membrane at a junction: the nearest to the node first).
    pub(crate) fn span(&self) -> [f64; 2] {
        self.span
    }

    /// Abscissa of `x` along the curve's axis.
    pub(crate) fn param(&self, x: [f64; 2]) -> f64 {
        (x[0] - self.origin[0]) * self.axis[0] + (x[1] - self.origin[1]) * self.axis[1]
    }

    /// The curve's point at abscissa `t`.
    pub(crate) fn at(&self, t: f64) -> [f64; 2] {
        let y = self.coef[0] + self.coef[1] * t + self.coef[2] * t * t;
        [
            self.origin[0] + t * self.axis[0] - y * self.axis[1],
            self.origin[1] + t * self.axis[1] + y * self.axis[0],
        ]
    }

    /// Offset of `x` from the curve, measured across the curve's axis.
    pub(crate) fn offset(&self, x: [f64; 2]) -> f64 {
        let v = [x[0] - self.origin[0], x[1] - self.origin[1]];
        let t = v[0] * self.axis[0] + v[1] * self.axis[1];
        let y = -v[0] * self.axis[1] + v[1] * self.axis[0];
        let f = self.coef[0] + self.coef[1] * t + self.coef[2] * t * t;
        // Scale the vertical offset to a perpendicular distance.
        (y - f) / (1.0 + (self.coef[1] + 2.0 * self.coef[2] * t).powi(2)).sqrt()
    }
}

/// y = a + b t + c t² along the principal axis of the interface's end points.
struct Parabola {
    origin: [f64; 2],
    axis: [f64; 2],
    coef: [f64; 3],
    /// Abscissa of the skeleton node on the axis.
    t_node: f64,
}

impl Parabola {
    fn fit(pts: &[[f64; 2]], node: [f64; 2]) -> Option<Parabola> {
        let (origin, axis) = fit_line(pts);
        let local = |p: &[f64; 2]| {
            let v = [p[0] - origin[0], p[1] - origin[1]];
            (
                v[0] * axis[0] + v[1] * axis[1],
                -v[0] * axis[1] + v[1] * axis[0],
            )
        };
        let mut m = nalgebra::Matrix3::<f64>::zeros();
        let mut r = nalgebra::Vector3::<f64>::zeros();
        for p in pts {
            let (t, y) = local(p);
            let phi = [1.0, t, t * t];
            for i in 0..3 {
                r[i] += phi[i] * y;
                for k in 0..3 {
                    m[(i, k)] += phi[i] * phi[k];
                }
            }
        }
        let sol = m.lu().solve(&r)?;
        Some(Parabola {
            origin,
            axis,
            coef: [sol[0], sol[1], sol[2]],
            t_node: local(&node).0,
        })
    }

    fn at(&self, t: f64) -> [f64; 2] {
        let y = self.coef[0] + self.coef[1] * t + self.coef[2] * t * t;
        [
            self.origin[0] + t * self.axis[0] - y * self.axis[1],
            self.origin[1] + t * self.axis[1] + y * self.axis[0],
        ]
    }
}

/// The polylines of the branches at `node` other than `exclude`, each
/// ordered away from the node (a loop at the node, once from each end).
fn branches_from<'a>(
    graph: &'a SkeletonGraph,
    node: usize,
    exclude: &'a [usize],
) -> impl Iterator<Item = Vec<[f64; 2]>> + 'a {
    graph
        .branches
        .iter()
        .enumerate()
        .filter(move |(bk, _)| !exclude.contains(bk))
        .flat_map(move |(_, b)| {
            b.ends
                .iter()
                .enumerate()
                .filter(move |(_, &e)| e == node)
                .map(move |(side, _)| {
                    let mut pts = graph.polyline(b);
                    if side == 1 {
                        pts.reverse();
                    }
                    pts
                })
        })
}

/// Lines fitted to the branches at `node` other than `exclude` (pixels
/// between `JUNCTION_INNER_PX` and `JUNCTION_OUTER_PX` from the node's
/// centre, moved to the sub-pixel membrane centre when `image` is given).
pub(crate) fn branch_lines(
    graph: &SkeletonGraph,
    image: Option<&Gray>,
    node: usize,
    exclude: &[usize],
) -> Vec<Line> {
    let c = graph.nodes[node].centre;
    let mut lines = Vec::new();
    for pts in branches_from(graph, node, exclude) {
        let n = match image {
            Some(_) => pts.len().min((JUNCTION_OUTER_PX * 1.5) as usize + 3),
            None => pts.len(),
        };
        // Refined lazily: the points past the ring are never needed.
        let point = |i: usize| match image {
            Some(img) => refine_point(img, &pts[..n], i),
            None => pts[i],
        };
        let pts: Vec<[f64; 2]> = (0..n)
            .map(point)
            .take_while(|p| (p[0] - c[0]).hypot(p[1] - c[1]) < JUNCTION_OUTER_PX)
            .filter(|p| (p[0] - c[0]).hypot(p[1] - c[1]) >= JUNCTION_INNER_PX)
            .collect();
        if pts.len() >= 4 {
            if let Some(c) = MembraneCurve::fit(&pts) {
                lines.push(c);
            }
        }
    }
    lines
}

/// Centroid and unit direction of the principal axis of `pts`.
pub(super) fn fit_line(pts: &[[f64; 2]]) -> ([f64; 2], [f64; 2]) {
    let n = pts.len() as f64;
    let m = pts
        .iter()
        .fold([0.0, 0.0], |a, p| [a[0] + p[0] / n, a[1] + p[1] / n]);
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in pts {
        let (dx, dy) = (p[0] - m[0], p[1] - m[1]);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    (m, [angle.cos(), angle.sin()])
}

/// Order interfaces breadth first from a tip cell.
fn order_from_tip(interfaces: Vec<FoundInterface>, cells: &[Cell]) -> Vec<FoundInterface> {
    if interfaces.len() <= 1 {
        return interfaces;
    }
    let n = cells.len();
    let mut degree = vec![0usize; n];
    for f in &interfaces {
        degree[f.cells[0]] += 1;
        degree[f.cells[1]] += 1;
    }
    let key = |c: usize| (cells[c].centroid[0], cells[c].centroid[1]);
    let by_position = |a: &usize, b: &usize| {
        let (ka, kb) = (key(*a), key(*b));
        ka.0.total_cmp(&kb.0).then(ka.1.total_cmp(&kb.1))
    };
    let mut order = Vec::with_capacity(interfaces.len());
    let mut used = vec![false; interfaces.len()];
    let mut visited = vec![false; n];
    // Every connected part of the cell graph, each from its own tip.
    while order.len() < interfaces.len() {
        let mut candidates: Vec<usize> = (0..n).filter(|&c| !visited[c] && degree[c] > 0).collect();
        let min_deg = candidates.iter().map(|&c| degree[c]).min().unwrap_or(0);
        candidates.retain(|&c| degree[c] == min_deg);
        candidates.sort_by(by_position);
        let Some(&start) = candidates.first() else {
            break;
        };
        let mut queue = std::collections::VecDeque::from([start]);
        visited[start] = true;
        while let Some(c) = queue.pop_front() {
            let mut next: Vec<(usize, usize)> = (0..interfaces.len())
                .filter(|&k| !used[k] && interfaces[k].cells.contains(&c))
                .map(|k| {
                    let f = interfaces[k].cells;
                    (k, if f[0] == c { f[1] } else { f[0] })
                })
                .collect();
            next.sort_by(|a, b| by_position(&a.1, &b.1));
            for (k, other) in next {
                used[k] = true;
                order.push(k);
                if !visited[other] {
                    visited[other] = true;
                    queue.push_back(other);
                }
            }
        }
    }
    let mut slots: Vec<Option<FoundInterface>> = interfaces.into_iter().map(Some).collect();
    order.into_iter().filter_map(|k| slots[k].take()).collect()
}
