//! Contacts between neighbouring cells: where, along their shared
//! boundary, the two membranes are one line, and for how long
//! ([`super::criterion`]).
//!
//! Cell labels end near their membrane's crest (`segment`), and where two
//! membranes come close the segmentation may still resolve their two
//! crests while the criterion calls them one line, so contacts are not
//! looked for between adjacent labels only: every boundary pixel of a cell
//! (a pixel with a 4-neighbour outside the cell) is paired with the nearest
//! pixel of each other cell within `peak_window_um`. For each such pair
//! of pixels the profile across is sampled on the page smoothed by
//! `profile_sigma_um` (background removed): along the line through the
//! two pixels, centred between them, every 0.5 px over ±
//! `peak_window_um`, each sample the mean of nine bilinear samples spread
//! ± 2 px across that line (noise is averaged along the membranes, never
//! across them; a membrane of a cell bends by < 0.1 px over ± 2 px). The
//! membranes are one line there unless the profile shows a dip of at least
//! `min_dip` of the fainter peak ([`super::criterion::profile_dip`]) that
//! also exceeds `min_dip_snr` × the noise of a profile sample (a dip within
//! the noise is no evidence of a gap).
//!
//! On each cell's side, one-line boundary pixels at most 2 px apart (one
//! missed pixel on a straight line) make one stretch; a stretch measures
//! the span between its two farthest pixels plus one pixel ("over a
//! distance of at least 4 pixels": four pixels in a row measure 4 px). The
//! pair's one-line length is the mean of its two cells' longest stretches.

use super::criterion::{profile_dip, ContactCriterion};
use super::prepare::Prepared;
use super::segment::Segmentation;
use crate::raster::Gray;

/// A pair of neighbouring cells (labels) and what their boundary shows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Boundary {
    /// The two labels, smaller first.
    pub(crate) cells: [u32; 2],
    /// Longest one-line stretch (µm).
    pub(crate) one_line_um: f64,
    /// The longest one-line stretch's two ends (pixels), when there is one.
    pub(crate) line_px: Option<[[f64; 2]; 2]>,
}

/// Samples along a profile per side of the boundary step (0.5 px).
const PROFILE_STEP_PX: f64 = 0.5;
/// Offsets along the boundary averaged into one profile sample (px).
const ALONG_PX: [f64; 9] = [-2.0, -1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5, 2.0];

/// Bilinear sample of `g` at (x, y) pixels, edges clamped.
fn bilinear(g: &Gray, x: f64, y: f64) -> f64 {
    let (w, h) = (g.width, g.height);
    let x = x.clamp(0.0, (w - 1) as f64);
    let y = y.clamp(0.0, (h - 1) as f64);
    let (x0, y0) = (x.floor() as usize, y.floor() as usize);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (fx, fy) = (x - x0 as f64, y - y0 as f64);
    let v = |xx: usize, yy: usize| g.data[yy * w + xx] as f64;
    (v(x0, y0) * (1.0 - fx) + v(x1, y0) * fx) * (1.0 - fy)
        + (v(x0, y1) * (1.0 - fx) + v(x1, y1) * fx) * fy
}

/// One profile sample at `at` (pixels) for a profile along the unit `normal`:
/// the mean of bilinear samples spread along the boundary.
pub(crate) fn profile_sample(g: &Gray, at: [f64; 2], normal: [f64; 2]) -> f64 {
    let t = [-normal[1], normal[0]];
    ALONG_PX
        .iter()
        .map(|&u| bilinear(g, at[0] + u * t[0], at[1] + u * t[1]))
        .sum::<f64>()
        / ALONG_PX.len() as f64
}

/// A boundary pixel of one cell and the nearest pixel of a neighbour.
#[derive(Debug, Clone, Copy)]
struct Facing {
    /// (this cell, the neighbour).
    cells: [u32; 2],
    /// This cell's boundary pixel.
    from: [f64; 2],
    /// The neighbour's nearest pixel.
    to: [f64; 2],
    /// Linear index of `from`.
    pixel: usize,
}

/// Every pair of neighbouring cells with its one-line length, sorted by pair.
pub(crate) fn boundaries(seg: &Segmentation, p: &Prepared, c: &ContactCriterion) -> Vec<Boundary> {
    let (w, h) = (seg.width as i64, seg.height as i64);
    let l = &seg.labels;
    let px = p.pixel_um;
    let reach = (c.peak_window_um / px).ceil().max(2.0) as i64;
    let mut facing = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let a = l[i];
            if a == 0 {
                continue;
            }
            let edge = [(1, 0), (-1, 0), (0, 1), (0, -1)].iter().any(|&(dx, dy)| {
                let (nx, ny) = (x + dx, y + dy);
                nx < 0 || ny < 0 || nx >= w || ny >= h || l[(ny * w + nx) as usize] != a
            });
            if !edge {
                continue;
            }
            // The nearest pixel of each other cell within reach (first in raster order on ties).
            let mut near: Vec<(u32, i64, [i64; 2])> = Vec::new();
            for dy in -reach..=reach {
                for dx in -reach..=reach {
                    let (nx, ny) = (x + dx, y + dy);
                    if nx < 0 || ny < 0 || nx >= w || ny >= h {
                        continue;
                    }
                    let b = l[(ny * w + nx) as usize];
                    let d2 = dx * dx + dy * dy;
                    if b == 0 || b == a || d2 > reach * reach {
                        continue;
                    }
                    match near.iter_mut().find(|e| e.0 == b) {
                        Some(e) if d2 < e.1 => *e = (b, d2, [nx, ny]),
                        Some(_) => {}
                        None => near.push((b, d2, [nx, ny])),
                    }
                }
            }
            for (b, _, q) in near {
                facing.push(Facing {
                    cells: [a, b],
                    from: [x as f64, y as f64],
                    to: [q[0] as f64, q[1] as f64],
                    pixel: i,
                });
            }
        }
    }
    let key = |f: &Facing| [f.cells[0].min(f.cells[1]), f.cells[0].max(f.cells[1])];
    facing.sort_by(|a, b| {
        key(a)
            .cmp(&key(b))
            .then(a.cells[0].cmp(&b.cells[0]))
            .then(a.pixel.cmp(&b.pixel))
    });
    let peak_half = ((c.peak_window_um / px) / PROFILE_STEP_PX).round().max(2.0) as usize;
    let valley_half = ((c.valley_window_um / px) / PROFILE_STEP_PX)
        .round()
        .max(1.0) as usize;
    let mut out = Vec::new();
    let mut start = 0;
    let mut profile = vec![0.0; 2 * peak_half + 1];
    while start < facing.len() {
        let pair = key(&facing[start]);
        let end = start
            + facing[start..]
                .iter()
                .take_while(|f| key(f) == pair)
                .count();
        // One-line points seen from each side.
        let mut one_line: [Vec<[f64; 2]>; 2] = [Vec::new(), Vec::new()];
        let mut seen = [0usize; 2];
        for f in &facing[start..end] {
            let side = (f.cells[0] != pair[0]) as usize;
            seen[side] += 1;
            let d = [f.to[0] - f.from[0], f.to[1] - f.from[1]];
            let len = (d[0] * d[0] + d[1] * d[1]).sqrt().max(1e-9);
            let n = [d[0] / len, d[1] / len];
            let mid = [0.5 * (f.from[0] + f.to[0]), 0.5 * (f.from[1] + f.to[1])];
            for (k, v) in profile.iter_mut().enumerate() {
                let t = (k as f64 - peak_half as f64) * PROFILE_STEP_PX;
                *v = profile_sample(&p.profile, [mid[0] + t * n[0], mid[1] + t * n[1]], n);
            }
            let (dip, depth) = profile_dip(&profile, peak_half, valley_half, peak_half);
            let noise = p.profile_unit * p.sigma_at(f.pixel);
            if !(dip >= c.min_dip && depth >= c.min_dip_snr * noise) {
                one_line[side].push(f.from);
            }
        }
        let stretches: Vec<(f64, Option<[[f64; 2]; 2]>)> = (0..2)
            .filter(|&k| seen[k] > 0)
            .map(|k| longest_stretch_px(&one_line[k]))
            .collect();
        let n_sides = stretches.len().max(1) as f64;
        out.push(Boundary {
            cells: pair,
            one_line_um: stretches.iter().map(|s| s.0).sum::<f64>() * px / n_sides,
            line_px: stretches
                .iter()
                .filter(|s| s.1.is_some())
                .max_by(|a, b| a.0.total_cmp(&b.0))
                .and_then(|s| s.1),
        });
        start = end;
    }
    out
}

/// Longest stretch (pixels) of points joined by links of at most 2 px:
/// the span between its two farthest points plus one pixel, and those two points.
fn longest_stretch_px(pts: &[[f64; 2]]) -> (f64, Option<[[f64; 2]; 2]>) {
    let n = pts.len();
    if n == 0 {
        return (0.0, None);
    }
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    let d2 = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2);
    for i in 0..n {
        for j in i + 1..n {
            if d2(pts[i], pts[j]) <= 4.0 + 1e-9 {
                let (a, b) = (find(&mut parent, i), find(&mut parent, j));
                parent[a.max(b)] = a.min(b);
            }
        }
    }
    let roots: Vec<usize> = (0..n).map(|i| find(&mut parent, i)).collect();
    let mut best = (-1.0f64, [pts[0], pts[0]]);
    for i in 0..n {
        for j in i..n {
            let d = d2(pts[i], pts[j]);
            if roots[i] == roots[j] && d > best.0 {
                best = (d, [pts[i], pts[j]]);
            }
        }
    }
    (best.0.sqrt() + 1.0, Some(best.1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn four_pixels_in_a_row_measure_four_pixels() {
        let row: Vec<[f64; 2]> = (0..4).map(|k| [10.5, k as f64]).collect();
        assert!((longest_stretch_px(&row).0 - 4.0).abs() < 1e-12);
        // A gap of one crack is bridged, of two it is not.
        let mut bridged = row.clone();
        bridged.push([10.5, 5.0]);
        assert!((longest_stretch_px(&bridged).0 - 6.0).abs() < 1e-12);
        let mut apart = row;
        apart.push([10.5, 6.0]);
        assert!((longest_stretch_px(&apart).0 - 4.0).abs() < 1e-12);
        // A diagonal staircase of cracks: span √2·k plus one.
        let stair: Vec<[f64; 2]> = (0..4)
            .flat_map(|k| [[k as f64 + 0.5, k as f64], [k as f64 + 1.0, k as f64 + 0.5]])
            .collect();
        let want = ((3.5f64).powi(2) * 2.0).sqrt() + 1.0;
        assert!((longest_stretch_px(&stair).0 - want).abs() < 1e-9);
    }

    #[test]
    fn bilinear_and_profile_sample_of_a_plane() {
        let mut g = Gray::zeros(10, 10);
        for y in 0..10 {
            for x in 0..10 {
                g.data[y * 10 + x] = (2 * x + 3 * y) as f32;
            }
        }
        assert!((bilinear(&g, 2.5, 3.25) - (5.0 + 9.75)).abs() < 1e-9);
        // Along the boundary the plane averages to its centre value.
        let n = [0.6, 0.8];
        assert!((profile_sample(&g, [4.0, 4.0], n) - 20.0).abs() < 1e-9);
    }
}
