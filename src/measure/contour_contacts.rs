//! Contact zones of a set of closed cell contours (simulated shapes, or any
//! outlines known exactly), for the same measurement as images
//! (docs/design.md, "Measuring a contact zone": in a simulation the interface
//! is the part of one membrane within the interaction range of the other).
//!
//! For each pair of cells, the points of cell a within `cutoff_um` of cell
//! b's outline (distance to its closed polyline) are found; the longest
//! cyclic run of them is a's side of the contact, and likewise for b. The
//! interface is the midline of the two runs paired by fraction of arclength
//! (symmetric, and central where the membranes peel apart at the rims),
//! ordered along a's outline from one end to the other; its two end points
//! are the junctions; the gap is the distance from a's run to b. Contacts are then ordered along
//! the aggregate: a walk over the contact graph from a tip (a cell with one
//! neighbour; the lowest-numbered one), so in a rouleau contact 0 is at a
//! tip and each next one shares a cell with the previous.
//!
//! The cut-off: the Lennard-Jones zero-force distance d0 is 0.489 µm (paper),
//! so membranes that adhere sit ≈ d0 apart and peel apart at the rims. The
//! default 1.0 µm ≈ 2·d0 takes the whole adhering zone plus the start of the
//! rims, where the attraction (≈ r⁻⁶) has fallen below 2% of its range; a
//! smaller cut-off shortens the contact towards the flat core. It is a
//! parameter because the contact length, and so bulge fits, depend on it.

use super::contact_zone::polyline_length;
use serde::{Deserialize, Serialize};

/// How contacts are found.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactSettings {
    /// Largest membrane–membrane distance counted as contact (µm; default 1.0 ≈ 2·d0).
    pub cutoff_um: f64,
    /// Fewest outline points a contact must have.
    pub min_points: usize,
}

impl Default for ContactSettings {
    fn default() -> Self {
        ContactSettings {
            cutoff_um: 1.0,
            min_points: 4,
        }
    }
}

/// One contact zone between two closed contours.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ContourContact {
    /// Position along the aggregate, 0 at a tip.
    pub(crate) index: usize,
    /// The two cells (indices into the input), the one nearer the start tip first.
    pub(crate) cells: [usize; 2],
    /// Midline of the two membranes, ordered from one junction to the other (µm).
    pub(crate) points_um: Vec<[f64; 2]>,
    /// The two junctions: first and last midline points (µm).
    pub(crate) junctions_um: [[f64; 2]; 2],
    /// Mean membrane–membrane distance along the contact (µm).
    pub(crate) gap_mean_um: f64,
    /// Smallest membrane–membrane distance (µm).
    pub(crate) gap_min_um: f64,
    /// Largest membrane–membrane distance (µm; ≤ the cut-off).
    pub(crate) gap_max_um: f64,
    /// Arclength of the midline (µm).
    pub(crate) contact_length_um: f64,
}

/// Find and order the contacts of `cells` (closed polylines, last point not
/// repeating the first).
pub(crate) fn find_contacts(
    cells: &[&[[f64; 2]]],
    settings: &ContactSettings,
) -> Vec<ContourContact> {
    let boxes: Vec<[f64; 4]> = cells.iter().map(|c| bounds(c.iter())).collect();
    let mut raw: Vec<ContourContact> = Vec::new();
    for a in 0..cells.len() {
        for b in a + 1..cells.len() {
            if !boxes_near(&boxes[a], &boxes[b], settings.cutoff_um) {
                continue;
            }
            if let Some(c) = contact_of(cells[a], cells[b], settings) {
                raw.push(ContourContact { cells: [a, b], ..c });
            }
        }
    }
    order_along_aggregate(raw, cells.len())
}

/// Largest distance between two points of an outline (µm): the cell diameter.
pub(crate) fn feret_diameter_um(points: &[[f64; 2]]) -> f64 {
    let mut best = 0.0f64;
    for (i, p) in points.iter().enumerate() {
        for q in &points[i + 1..] {
            best = best.max((p[0] - q[0]).hypot(p[1] - q[1]));
        }
    }
    best
}

/// Bounding box [x_min, y_min, x_max, y_max] of points.
pub(crate) fn bounds<'a>(points: impl Iterator<Item = &'a [f64; 2]>) -> [f64; 4] {
    points.fold(
        [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ],
        |b, p| {
            [
                b[0].min(p[0]),
                b[1].min(p[1]),
                b[2].max(p[0]),
                b[3].max(p[1]),
            ]
        },
    )
}

fn boxes_near(a: &[f64; 4], b: &[f64; 4], d: f64) -> bool {
    a[0] - d <= b[2] && b[0] - d <= a[2] && a[1] - d <= b[3] && b[1] - d <= a[3]
}

/// Nearest point of the closed polyline `poly` to `p`, and its distance.
fn nearest_on(poly: &[[f64; 2]], p: [f64; 2]) -> ([f64; 2], f64) {
    let n = poly.len();
    let mut best = (poly[0], f64::INFINITY);
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        let ab = [b[0] - a[0], b[1] - a[1]];
        let l2 = ab[0] * ab[0] + ab[1] * ab[1];
        let t = if l2 > 0.0 {
            (((p[0] - a[0]) * ab[0] + (p[1] - a[1]) * ab[1]) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let q = [a[0] + t * ab[0], a[1] + t * ab[1]];
        let d = (p[0] - q[0]).hypot(p[1] - q[1]);
        if d < best.1 {
            best = (q, d);
        }
    }
    best
}

/// The contact of `a` with `b` (cells field left for the caller).
fn contact_of(
    a: &[[f64; 2]],
    b: &[[f64; 2]],
    settings: &ContactSettings,
) -> Option<ContourContact> {
    if a.len() < 3 || b.len() < 3 {
        return None;
    }
    let (run_a, gaps) = run_near(a, b, settings)?;
    let (run_b, _) = run_near(b, a, settings)?;
    // Pair the two membranes by fraction of arclength, the partner's run
    // taken in whichever direction puts its ends beside ours (both outlines
    // are counter-clockwise, so normally reversed): a symmetric midline that
    // stays central where the membranes peel apart at the rims.
    let m = run_a.len().max(run_b.len()).max(2);
    let ra = resample_open(&run_a, m);
    let mut rb = resample_open(&run_b, m);
    let d = |p: [f64; 2], q: [f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]);
    if d(ra[0], rb[0]) + d(ra[m - 1], rb[m - 1]) > d(ra[0], rb[m - 1]) + d(ra[m - 1], rb[0]) {
        rb.reverse();
    }
    let points_um: Vec<[f64; 2]> = ra
        .iter()
        .zip(&rb)
        .map(|(p, q)| [0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])])
        .collect();
    let len = points_um.len();
    let gap_mean_um = gaps.iter().sum::<f64>() / gaps.len() as f64;
    let junctions_um = [points_um[0], points_um[len - 1]];
    Some(ContourContact {
        index: 0,
        cells: [0, 0],
        contact_length_um: polyline_length(&points_um),
        junctions_um,
        gap_mean_um,
        gap_min_um: gaps.iter().copied().fold(f64::INFINITY, f64::min),
        gap_max_um: gaps.iter().copied().fold(0.0, f64::max),
        points_um,
    })
}

/// The longest run of `a`'s points within the cut-off of `b`, in order,
/// with their distances to `b`.
fn run_near(
    a: &[[f64; 2]],
    b: &[[f64; 2]],
    settings: &ContactSettings,
) -> Option<(Vec<[f64; 2]>, Vec<f64>)> {
    let near: Vec<f64> = a.iter().map(|&p| nearest_on(b, p).1).collect();
    let inside: Vec<bool> = near.iter().map(|d| *d <= settings.cutoff_um).collect();
    let (start, len) = longest_cyclic_run(&inside)?;
    if len < settings.min_points.max(2) {
        return None;
    }
    let n = a.len();
    let idx = (0..len).map(|k| (start + k) % n);
    let mut points: Vec<[f64; 2]> = idx.clone().map(|i| a[i]).collect();
    let gaps: Vec<f64> = idx.map(|i| near[i]).collect();
    if len < n {
        // The run's ends where the distance crosses the cut-off, between
        // the last vertex inside and the first outside (linear in the
        // distance): without them the zone's ends jump by a whole polygon
        // side as the shape changes smoothly, and every fit on the zone
        // jumps with them (±2% in amplitude between neighbouring ε_ad at
        // N = 128, see docs/inverse.md).
        let cross = |inside: usize, outside: usize| {
            let (di, d_out) = (near[inside], near[outside]);
            let t = ((settings.cutoff_um - di) / (d_out - di)).clamp(0.0, 1.0);
            let (p, q) = (a[inside], a[outside]);
            [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]
        };
        let last = (start + len - 1) % n;
        points.insert(0, cross(start, (start + n - 1) % n));
        points.push(cross(last, (last + 1) % n));
    }
    Some((points, gaps))
}

/// `m` points equally spaced in arclength along an open polyline.
fn resample_open(p: &[[f64; 2]], m: usize) -> Vec<[f64; 2]> {
    let mut cum = vec![0.0];
    for w in p.windows(2) {
        let l = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
        cum.push(cum.last().unwrap() + l);
    }
    let total = *cum.last().unwrap();
    if !(total > 0.0) {
        return vec![p[0]; m];
    }
    let mut out = Vec::with_capacity(m);
    let mut j = 0;
    for k in 0..m {
        let s = total * k as f64 / (m - 1) as f64;
        while j + 2 < cum.len() && cum[j + 1] < s {
            j += 1;
        }
        let seg = (cum[j + 1] - cum[j]).max(f64::MIN_POSITIVE);
        let t = ((s - cum[j]) / seg).clamp(0.0, 1.0);
        out.push([
            p[j][0] + t * (p[j + 1][0] - p[j][0]),
            p[j][1] + t * (p[j + 1][1] - p[j][1]),
        ]);
    }
    out
}

/// Start and length of the longest run of `true` in a cyclic sequence.
/// All `true` gives the whole sequence from index 0.
fn longest_cyclic_run(mask: &[bool]) -> Option<(usize, usize)> {
    let n = mask.len();
    if n == 0 || !mask.iter().any(|&m| m) {
        return None;
    }
    if mask.iter().all(|&m| m) {
        return Some((0, n));
    }
    // Start scanning just after a `false` so no run wraps past the scan start.
    let first_false = mask.iter().position(|&m| !m)?;
    let mut best = (0, 0);
    let mut run_start = 0;
    let mut run_len = 0;
    for k in 1..=n {
        let i = (first_false + k) % n;
        if mask[i] {
            if run_len == 0 {
                run_start = i;
            }
            run_len += 1;
            if run_len > best.1 {
                best = (run_start, run_len);
            }
        } else {
            run_len = 0;
        }
    }
    Some(best)
}

/// Order contacts by a walk over the contact graph from a tip, component by
/// component (lowest cell index first); each contact's cells are put in walk order.
fn order_along_aggregate(raw: Vec<ContourContact>, n_cells: usize) -> Vec<ContourContact> {
    let mut degree = vec![0usize; n_cells];
    for c in &raw {
        degree[c.cells[0]] += 1;
        degree[c.cells[1]] += 1;
    }
    let mut used = vec![false; raw.len()];
    let mut visited = vec![false; n_cells];
    let mut out = Vec::with_capacity(raw.len());
    loop {
        // Next component: a tip (degree 1) if there is one, else any cell with contacts.
        let start = (0..n_cells)
            .find(|&i| !visited[i] && degree[i] == 1)
            .or_else(|| (0..n_cells).find(|&i| !visited[i] && degree[i] > 1));
        let Some(start) = start else { break };
        let mut queue = std::collections::VecDeque::from([start]);
        visited[start] = true;
        while let Some(cell) = queue.pop_front() {
            for (k, c) in raw.iter().enumerate() {
                if used[k] || !c.cells.contains(&cell) {
                    continue;
                }
                used[k] = true;
                let other = if c.cells[0] == cell {
                    c.cells[1]
                } else {
                    c.cells[0]
                };
                let mut c = c.clone();
                c.cells = [cell, other];
                c.index = out.len();
                out.push(c);
                if !visited[other] {
                    visited[other] = true;
                    queue.push_back(other);
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// An ellipse with a flattened side: the left/right half-plane beyond `cut` clipped to x = cut.
    fn pressed_ellipse(cx: f64, a: f64, b: f64, cut: f64, side: f64, n: usize) -> Vec<[f64; 2]> {
        (0..n)
            .map(|i| {
                let t = 2.0 * PI * i as f64 / n as f64;
                let x = cx + a * t.cos();
                let y = b * t.sin();
                let x = if side * (x - cut) > 0.0 { cut } else { x };
                [x, y]
            })
            .collect()
    }

    #[test]
    fn two_pressed_ellipses_meet_along_a_straight_interface() {
        // Cells at x = ±3 clipped to x = ±0.25: a flat contact of gap 0.5 µm
        // along x = 0 whose ends lie where the ellipses cross x = ±0.25.
        let left = pressed_ellipse(-3.0, 4.0, 1.2, -0.25, 1.0, 400);
        let right = pressed_ellipse(3.0, 4.0, 1.2, 0.25, -1.0, 400);
        let s = ContactSettings {
            cutoff_um: 0.6,
            ..Default::default()
        };
        let contacts = find_contacts(&[&left, &right], &s);
        assert_eq!(contacts.len(), 1);
        let c = &contacts[0];
        assert!((c.gap_min_um - 0.5).abs() < 1e-9, "{}", c.gap_min_um);
        assert!(
            c.points_um.iter().all(|p| p[0].abs() < 0.1),
            "midline on x = 0"
        );
        // The flat faces end at y = ±b·sin(acos(2.75/4)).
        let half = 1.2 * (1.0 - (2.75f64 / 4.0).powi(2)).sqrt();
        let span = (c.junctions_um[0][1] - c.junctions_um[1][1]).abs();
        assert!(span >= 2.0 * half - 0.05, "span {span} vs {}", 2.0 * half);
    }

    #[test]
    fn rouleau_order_starts_at_a_tip() {
        // Four circles in a row, numbered out of order: 2 - 0 - 3 - 1.
        let circle = |cx: f64| -> Vec<[f64; 2]> {
            (0..200)
                .map(|i| {
                    let t = 2.0 * PI * i as f64 / 200.0;
                    [cx + t.cos(), t.sin()]
                })
                .collect()
        };
        let cells = [circle(2.1), circle(6.3), circle(0.0), circle(4.2)];
        let refs: Vec<&[[f64; 2]]> = cells.iter().map(|c| c.as_slice()).collect();
        let contacts = find_contacts(&refs, &ContactSettings::default());
        let pairs: Vec<[usize; 2]> = contacts.iter().map(|c| c.cells).collect();
        assert_eq!(pairs, vec![[1, 3], [3, 0], [0, 2]]);
    }

    #[test]
    fn runs_wrap_around() {
        let m = [true, true, false, false, true, true, true];
        assert_eq!(longest_cyclic_run(&m), Some((4, 5)));
        assert_eq!(longest_cyclic_run(&[false, false]), None);
    }
}
