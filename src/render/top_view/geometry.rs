//! Plane geometry of closed outlines (µm, image frame: x right, y down):
//! area and centroid (shoelace), bounding boxes, the crossings of two
//! outlines, clipping by a half-plane (Sutherland–Hodgman for one edge),
//! distances between outlines and the pixels inside one (even–odd scan
//! lines through the pixel centres). Outlines are small polygons (a few
//! hundred vertices); the pairwise routines prune by bounding boxes.

/// A closed polygon, last vertex joined to the first.
pub type Outline = Vec<[f64; 2]>;

/// [xmin, ymin, xmax, ymax].
pub fn bbox(p: &[[f64; 2]]) -> [f64; 4] {
    crate::measure::contour_contacts::bounds(p.iter())
}

/// Whether two boxes come within `gap` of each other.
pub fn boxes_near(a: &[f64; 4], b: &[f64; 4], gap: f64) -> bool {
    a[0] - gap <= b[2] && b[0] - gap <= a[2] && a[1] - gap <= b[3] && b[1] - gap <= a[3]
}

/// Area enclosed (µm²).
pub fn area(p: &[[f64; 2]]) -> f64 {
    crate::render::shapes::signed_area(p).abs()
}

/// Centroid of the enclosed region (the vertex mean when degenerate).
pub fn centroid(p: &[[f64; 2]]) -> [f64; 2] {
    crate::measure::reduced_area::polygon_centroid(p)
}

/// Perimeter (µm).
pub fn perimeter(p: &[[f64; 2]]) -> f64 {
    crate::measure::reduced_area::polygon_perimeter(p)
}

/// Length of an open polyline (µm).
pub fn polyline_length(p: &[[f64; 2]]) -> f64 {
    p.windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum()
}

/// Keep the part of `p` where n·x ≤ c (Sutherland–Hodgman, one edge).
pub fn clip_half_plane(p: &[[f64; 2]], n: [f64; 2], c: f64) -> Outline {
    let side = |q: [f64; 2]| n[0] * q[0] + n[1] * q[1] - c;
    let mut out = Vec::with_capacity(p.len() + 2);
    let m = p.len();
    for i in 0..m {
        let (a, b) = (p[i], p[(i + 1) % m]);
        let (sa, sb) = (side(a), side(b));
        if sa <= 0.0 {
            out.push(a);
        }
        if (sa <= 0.0) != (sb <= 0.0) {
            let t = sa / (sa - sb);
            out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
        }
    }
    out
}

/// The points where the outlines `a` and `b` cross.
#[cfg(test)]
pub fn crossings(a: &[[f64; 2]], b: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let (ba, bb) = (bbox(a), bbox(b));
    let mut out = Vec::new();
    if !boxes_near(&ba, &bb, 0.0) {
        return out;
    }
    let near = |p: [f64; 2], q: [f64; 2], r: &[f64; 4]| {
        p[0].max(q[0]) >= r[0]
            && p[0].min(q[0]) <= r[2]
            && p[1].max(q[1]) >= r[1]
            && p[1].min(q[1]) <= r[3]
    };
    let eb: Vec<usize> = (0..b.len())
        .filter(|&j| near(b[j], b[(j + 1) % b.len()], &ba))
        .collect();
    for i in 0..a.len() {
        let (p, q) = (a[i], a[(i + 1) % a.len()]);
        if !near(p, q, &bb) {
            continue;
        }
        for &j in &eb {
            let (r, s) = (b[j], b[(j + 1) % b.len()]);
            if let Some(x) = segment_crossing(p, q, r, s) {
                out.push(x);
            }
        }
    }
    out
}

fn segment_crossing(p: [f64; 2], q: [f64; 2], r: [f64; 2], s: [f64; 2]) -> Option<[f64; 2]> {
    let d1 = [q[0] - p[0], q[1] - p[1]];
    let d2 = [s[0] - r[0], s[1] - r[1]];
    let den = d1[0] * d2[1] - d1[1] * d2[0];
    if den.abs() < 1e-15 {
        return None;
    }
    let w = [r[0] - p[0], r[1] - p[1]];
    let t = (w[0] * d2[1] - w[1] * d2[0]) / den;
    let u = (w[0] * d1[1] - w[1] * d1[0]) / den;
    ((0.0..1.0).contains(&t) && (0.0..1.0).contains(&u))
        .then(|| [p[0] + t * d1[0], p[1] + t * d1[1]])
}

/// Distance from `x` to the segment [a, b] and the nearest point.
#[cfg(test)]
pub fn point_segment(x: [f64; 2], a: [f64; 2], b: [f64; 2]) -> (f64, [f64; 2]) {
    let (d2, q) = point_segment_sq(x, a, b);
    (d2.sqrt(), q)
}

/// Squared distance from `x` to the segment [a, b] and the nearest point
/// (plain `sqrt` of sums of squares: no overflow at these scales, and far
/// cheaper than `hypot` in the inner loops).
fn point_segment_sq(x: [f64; 2], a: [f64; 2], b: [f64; 2]) -> (f64, [f64; 2]) {
    let d = [b[0] - a[0], b[1] - a[1]];
    let l2 = d[0] * d[0] + d[1] * d[1];
    let t = if l2 > 0.0 {
        (((x[0] - a[0]) * d[0] + (x[1] - a[1]) * d[1]) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let q = [a[0] + t * d[0], a[1] + t * d[1]];
    let (ex, ey) = (x[0] - q[0], x[1] - q[1]);
    (ex * ex + ey * ey, q)
}

/// Nearest point of the outline `b` to `x` (distance, point), over the
/// edges of `b` listed in `edges`.
#[cfg(test)]
pub fn nearest_on(x: [f64; 2], b: &[[f64; 2]], edges: &[usize]) -> (f64, [f64; 2]) {
    let mut best = (f64::INFINITY, x);
    for &j in edges {
        let r = point_segment(x, b[j], b[(j + 1) % b.len()]);
        if r.0 < best.0 {
            best = r;
        }
    }
    best
}

/// Smallest distance between the outlines `a` and `b` (0 when they cross);
/// `f64::INFINITY` when their boxes are farther apart than `within`.
#[cfg(test)]
pub fn outline_distance(a: &[[f64; 2]], b: &[[f64; 2]], within: f64) -> f64 {
    let (ba, bb) = (bbox(a), bbox(b));
    if !boxes_near(&ba, &bb, within) {
        return f64::INFINITY;
    }
    if !crossings(a, b).is_empty() {
        return 0.0;
    }
    let edges_near = |p: &[[f64; 2]], r: &[f64; 4]| -> Vec<usize> {
        (0..p.len())
            .filter(|&j| {
                let (u, v) = (p[j], p[(j + 1) % p.len()]);
                boxes_near(
                    &[
                        u[0].min(v[0]),
                        u[1].min(v[1]),
                        u[0].max(v[0]),
                        u[1].max(v[1]),
                    ],
                    r,
                    within,
                )
            })
            .collect()
    };
    let (ea, eb) = (edges_near(a, &bb), edges_near(b, &ba));
    let mut best = f64::INFINITY;
    for &i in &ea {
        best = best.min(nearest_on(a[i], b, &eb).0);
    }
    for &j in &eb {
        best = best.min(nearest_on(b[j], a, &ea).0);
    }
    best
}

/// Whether `x` lies inside the outline (even–odd rule).
pub fn contains(p: &[[f64; 2]], x: [f64; 2]) -> bool {
    let n = p.len();
    let mut inside = false;
    for i in 0..n {
        let (a, b) = (p[i], p[(i + 1) % n]);
        if (a[1] > x[1]) != (b[1] > x[1]) {
            let t = (x[1] - a[1]) / (b[1] - a[1]);
            if x[0] < a[0] + t * (b[0] - a[0]) {
                inside = !inside;
            }
        }
    }
    inside
}

/// Pixels whose centres lie inside the outline given in pixels (even–odd
/// scan lines along each row's centre), as (row, first column, last
/// column) runs clipped to a `width` × `height` image.
pub fn scan_fill(p_px: &[[f64; 2]], width: usize, height: usize) -> Vec<(usize, usize, usize)> {
    let b = bbox(p_px);
    let mut runs = Vec::new();
    if p_px.len() < 3 || !(b[0].is_finite()) {
        return runs;
    }
    let y0 = b[1].ceil().max(0.0) as usize;
    let y1 = (b[3].floor().min(height as f64 - 1.0)).max(-1.0);
    if y1 < 0.0 {
        return runs;
    }
    let n = p_px.len();
    let mut xs = Vec::new();
    for y in y0..=y1 as usize {
        let yc = y as f64;
        xs.clear();
        for i in 0..n {
            let (a, c) = (p_px[i], p_px[(i + 1) % n]);
            if (a[1] > yc) != (c[1] > yc) {
                let t = (yc - a[1]) / (c[1] - a[1]);
                xs.push(a[0] + t * (c[0] - a[0]));
            }
        }
        xs.sort_by(f64::total_cmp);
        for w in xs.chunks_exact(2) {
            let lo = w[0].ceil().max(0.0);
            let hi = w[1].floor().min(width as f64 - 1.0);
            // A crossing exactly at a pixel centre belongs to the left span only.
            let hi = if hi == w[1] { hi - 1.0 } else { hi };
            if lo <= hi {
                runs.push((y, lo as usize, hi as usize));
            }
        }
    }
    runs
}

/// An outline's edges bucketed on a square grid over its bounding box,
/// for nearest-point and crossing queries in time proportional to the
/// edges near the query rather than to the whole outline.
#[derive(Debug, Clone, PartialEq)]
pub struct EdgeGrid {
    outline: Outline,
    bbox: [f64; 4],
    cell: f64,
    nx: usize,
    ny: usize,
    buckets: Vec<Vec<u32>>,
}

impl EdgeGrid {
    /// Index `outline` on cells of `cell_um`.
    pub fn new(outline: &[[f64; 2]], cell_um: f64) -> Self {
        let b = bbox(outline);
        let cell = cell_um.max(1e-3);
        let nx = (((b[2] - b[0]) / cell).floor() as usize + 1).min(4096);
        let ny = (((b[3] - b[1]) / cell).floor() as usize + 1).min(4096);
        let mut g = EdgeGrid {
            outline: outline.to_vec(),
            bbox: b,
            cell,
            nx,
            ny,
            buckets: vec![Vec::new(); nx * ny],
        };
        let n = outline.len();
        for j in 0..n {
            let (u, v) = (outline[j], outline[(j + 1) % n]);
            let (x0, y0) = g.cell_of([u[0].min(v[0]), u[1].min(v[1])]);
            let (x1, y1) = g.cell_of([u[0].max(v[0]), u[1].max(v[1])]);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    g.buckets[y * nx + x].push(j as u32);
                }
            }
        }
        g
    }

    /// The indexed outline.
    pub fn outline(&self) -> &Outline {
        &self.outline
    }

    /// The outline's bounding box.
    pub fn bbox(&self) -> [f64; 4] {
        self.bbox
    }

    fn cell_of(&self, p: [f64; 2]) -> (usize, usize) {
        let x = ((p[0] - self.bbox[0]) / self.cell)
            .floor()
            .clamp(0.0, (self.nx - 1) as f64);
        let y = ((p[1] - self.bbox[1]) / self.cell)
            .floor()
            .clamp(0.0, (self.ny - 1) as f64);
        (x as usize, y as usize)
    }

    /// Edges whose buckets meet the box [x0, y0, x1, y1] (may repeat).
    fn edges_in(&self, r: [f64; 4], mut f: impl FnMut(usize)) {
        if !boxes_near(&self.bbox, &r, 0.0) {
            return;
        }
        let (x0, y0) = self.cell_of([r[0], r[1]]);
        let (x1, y1) = self.cell_of([r[2], r[3]]);
        for y in y0..=y1 {
            for x in x0..=x1 {
                for &j in &self.buckets[y * self.nx + x] {
                    f(j as usize);
                }
            }
        }
    }

    /// Nearest point of the outline to `x` among edges within `reach`
    /// (distance, point); `None` when no edge is that near.
    pub fn nearest(&self, x: [f64; 2], reach: f64) -> Option<(f64, [f64; 2])> {
        let mut best: Option<(f64, [f64; 2])> = None;
        let o = &self.outline;
        let r2 = reach * reach;
        self.edges_in(
            [x[0] - reach, x[1] - reach, x[0] + reach, x[1] + reach],
            |j| {
                let r = point_segment_sq(x, o[j], o[(j + 1) % o.len()]);
                if r.0 <= r2 && best.is_none_or(|b| r.0 < b.0) {
                    best = Some(r);
                }
            },
        );
        best.map(|(d2, q)| (d2.sqrt(), q))
    }

    /// The points where the outline `a` crosses the indexed outline.
    pub fn crossings_with(&self, a: &[[f64; 2]]) -> Vec<[f64; 2]> {
        let o = &self.outline;
        let bb = self.bbox;
        let mut out = Vec::new();
        let n = a.len();
        for i in 0..n {
            let (p, q) = (a[i], a[(i + 1) % n]);
            if p[0].max(q[0]) < bb[0]
                || p[0].min(q[0]) > bb[2]
                || p[1].max(q[1]) < bb[1]
                || p[1].min(q[1]) > bb[3]
            {
                continue;
            }
            let mut hits: Vec<usize> = Vec::new();
            self.edges_in(
                [
                    p[0].min(q[0]),
                    p[1].min(q[1]),
                    p[0].max(q[0]),
                    p[1].max(q[1]),
                ],
                |j| hits.push(j),
            );
            hits.sort_unstable();
            hits.dedup();
            for j in hits {
                if let Some(x) = segment_crossing(p, q, o[j], o[(j + 1) % o.len()]) {
                    out.push(x);
                }
            }
        }
        out
    }

    /// Whether the segment [p, q] crosses the outline.
    pub fn crosses(&self, p: [f64; 2], q: [f64; 2]) -> bool {
        let o = &self.outline;
        let mut hit = false;
        self.edges_in(
            [
                p[0].min(q[0]),
                p[1].min(q[1]),
                p[0].max(q[0]),
                p[1].max(q[1]),
            ],
            |j| {
                hit = hit || segment_crossing(p, q, o[j], o[(j + 1) % o.len()]).is_some();
            },
        );
        hit
    }
}

/// Smallest distance between the outline `a` and the indexed outline `b`,
/// 0 when they cross or one holds the other; `f64::INFINITY` when it is
/// more than `within`.
pub fn indexed_distance(a: &[[f64; 2]], b: &EdgeGrid, within: f64) -> f64 {
    let ba = bbox(a);
    let bb = b.bbox();
    if !boxes_near(&ba, &bb, within) {
        return f64::INFINITY;
    }
    // One inside the other (no crossing needed).
    if boxes_near(&ba, &bb, 0.0) && (contains(b.outline(), a[0]) || contains(a, b.outline()[0])) {
        return 0.0;
    }
    let n = a.len();
    let mut best = f64::INFINITY;
    for i in 0..n {
        let (p, q) = (a[i], a[(i + 1) % n]);
        if p[0] < bb[0] - within
            || p[0] > bb[2] + within
            || p[1] < bb[1] - within
            || p[1] > bb[3] + within
        {
            continue;
        }
        if b.crosses(p, q) {
            return 0.0;
        }
        if let Some((d, _)) = b.nearest(p, within.min(best)) {
            best = best.min(d);
        }
    }
    // Containment without crossing: a vertex of one inside the other.
    if best.is_infinite()
        && boxes_near(&ba, &bb, 0.0)
        && (contains(b.outline(), a[0]) || contains(a, b.outline()[0]))
    {
        return 0.0;
    }
    // The nearest point of `a` to a vertex of `b` can lie inside an edge of `a`.
    if best > 0.0 {
        let ga = EdgeGrid::new(a, 0.5);
        for &v in b.outline() {
            if v[0] < ba[0] - within
                || v[0] > ba[2] + within
                || v[1] < ba[1] - within
                || v[1] > ba[3] + within
            {
                continue;
            }
            if let Some((d, _)) = ga.nearest(v, within.min(best)) {
                best = best.min(d);
            }
        }
    }
    if best > within {
        f64::INFINITY
    } else {
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn circle(c: [f64; 2], r: f64, n: usize) -> Outline {
        (0..n)
            .map(|i| {
                let t = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
                [c[0] + r * t.cos(), c[1] + r * t.sin()]
            })
            .collect()
    }

    #[test]
    fn circle_area_centroid_and_chord() {
        let a = circle([1.0, 2.0], 4.0, 2000);
        assert!((area(&a) - std::f64::consts::PI * 16.0).abs() < 1e-3);
        let c = centroid(&a);
        assert!((c[0] - 1.0).abs() < 1e-9 && (c[1] - 2.0).abs() < 1e-9);
        // Two circles of radius 4 at distance 6 cross on x = 3 (relative), chord 2√7.
        let b = circle([7.0, 2.0], 4.0, 2000);
        let x = crossings(&a, &b);
        assert_eq!(x.len(), 2);
        let chord = (x[0][0] - x[1][0]).hypot(x[0][1] - x[1][1]);
        assert!((chord - 2.0 * 7f64.sqrt()).abs() < 1e-3, "{chord}");
        let clipped = clip_half_plane(&a, [1.0, 0.0], 4.0);
        assert!(clipped.iter().all(|p| p[0] <= 4.0 + 1e-12));
        assert!(area(&clipped) < area(&a));
    }

    #[test]
    fn distances_and_fill() {
        let a = circle([0.0, 0.0], 4.0, 720);
        let b = circle([9.5, 0.0], 4.0, 720);
        assert!((outline_distance(&a, &b, 5.0) - 1.5).abs() < 1e-3);
        assert_eq!(outline_distance(&a, &b, 0.5), f64::INFINITY);
        assert!(contains(&a, [0.0, 0.0]) && !contains(&a, [4.1, 0.0]));
        let gb = EdgeGrid::new(&b, 0.5);
        assert!((indexed_distance(&a, &gb, 5.0) - 1.5).abs() < 1e-3);
        let c = circle([7.0, 0.0], 4.0, 720);
        assert_eq!(indexed_distance(&a, &EdgeGrid::new(&c, 0.5), 5.0), 0.0);
        let inner = circle([0.5, 0.0], 1.0, 90);
        assert_eq!(indexed_distance(&inner, &EdgeGrid::new(&a, 0.5), 5.0), 0.0);
        let (d, q) = gb.nearest([4.0, 0.0], 2.0).unwrap();
        assert!((d - 1.5).abs() < 1e-3 && (q[0] - 5.5).abs() < 1e-3);
        assert!(gb.nearest([0.0, 0.0], 2.0).is_none());
        // A 10 px disc: the filled pixel count is close to its area.
        let px = circle([20.3, 20.7], 10.0, 720);
        let n: usize = scan_fill(&px, 64, 64).iter().map(|r| r.2 - r.1 + 1).sum();
        assert!(
            (n as f64 - std::f64::consts::PI * 100.0).abs() < 12.0,
            "{n}"
        );
    }
}
