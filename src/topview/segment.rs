//! A labelled segmentation of a dense field of membrane rings: each cell
//! one label, touching cells split, whatever their tilt, crenation or
//! brightness.
//!
//! 1. Membranes ([`super::ridge`]) cut the page into 4-connected free
//!    regions (`imageproc::region_labelling`): cells' insides, and the
//!    gaps between cells.
//! 2. A free region is a cell's **inside** when its area lies in
//!    [`min_inside_um2`, `max_inside_um2`] and its solidity (area over the
//!    area of the convex hull of its pixels' corners) is at least
//!    `min_solidity`: an inside is bounded by one membrane and is convex
//!    or nearly so (a crenated rim bumps it a little, a rouleau cell's is
//!    a slab); a gap between cells is bounded by several cells' rims
//!    bulging into it — three touching discs leave a curved triangle of
//!    solidity ≈ 0.6 — or is large and open. A region too large for one
//!    inside but solid (two insides joined where their shared line is too
//!    faint to detect) is split at the saddles of its distance map: its
//!    distance to the membranes (`imageproc`'s exact Euclidean transform)
//!    has one maximum per inside, and markers are the maxima that rise at
//!    least 1.5 px above every saddle towards a higher one (h-maxima),
//!    each region then grown back by a watershed on the negated distance.
//! 3. Insides and gaps are the markers of a watershed on the smoothed
//!    page ([`super::watershed`]) over the membrane pixels, so labels meet
//!    on the membranes' crests: a cell ends at its membrane's centre line,
//!    two cells sharing a line meet on it, and a cell next to a gap ends
//!    where its membrane does.

use super::prepare::Prepared;
use super::ridge::membrane_mask;
use super::settings::MaiSettings;
use super::watershed::{flood, quantise};
use crate::raster::Mask;
use imageproc::point::Point;
use imageproc::region_labelling::{connected_components, Connectivity};

/// The segmentation of one page.
#[derive(Debug, Clone, PartialEq)]
pub struct Segmentation {
    /// Width (pixels).
    pub(crate) width: usize,
    /// Height (pixels).
    pub(crate) height: usize,
    /// Row-major labels: 0 outside every cell, 1..=`n_cells` a cell.
    pub(crate) labels: Vec<u32>,
    /// Number of cells.
    pub(crate) n_cells: usize,
    /// The membrane mask the insides were cut by.
    pub(crate) membrane: Mask,
}

/// Levels of the smoothed page's watershed (quantised between its extremes).
const FLOOD_LEVELS: usize = 2048;
/// Label value of the gaps' marker during flooding.
const GAP: u32 = u32::MAX;
/// Least rise of a distance maximum above its saddle that makes it a
/// separate piece (µm; at least 1.5 px).
const SADDLE_UM: f64 = 0.4;
/// Least fraction of a piece's outer edges that face a membrane (or the
/// image border) for it to be a cell's inside: a cell's membrane encloses
/// it all round but at a break, while a piece cut from the gaps between
/// cells also faces the cuts.
const MIN_MEMBRANE_FRACTION: f64 = 0.93;

/// What decides whether a piece of free space is a cell's inside.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PieceFeatures {
    /// Pixels.
    pub(crate) area_px: usize,
    /// Centroid (pixels).
    pub(crate) centroid_px: [f64; 2],
    /// Area over the convex hull's area.
    pub(crate) solidity: f64,
    /// Fraction of the outer edges facing a membrane or the border.
    pub(crate) membrane_fraction: f64,
    /// √(λ₁/λ₂) of its second moments: 1 for a disc, 3 for a 3:1 ellipse or slab.
    pub(crate) elongation: f64,
    /// Largest distance of its pixels to a membrane (pixels).
    pub(crate) depth_px: f64,
}

/// A piece of free space.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Piece {
    /// Linear pixel indices.
    pub(crate) pixels: Vec<u32>,
    /// Its features.
    pub(crate) features: PieceFeatures,
}

/// Cut the free space of `membrane` into pieces and measure them.
pub(crate) fn pieces(p: &Prepared, membrane: &Mask, s: &MaiSettings) -> Vec<Piece> {
    let (w, h) = (p.smooth.width, p.smooth.height);
    let free = image::GrayImage::from_fn(w as u32, h as u32, |x, y| {
        image::Luma([1 - membrane.data[y as usize * w + x as usize]])
    });
    let comps = connected_components(&free, Connectivity::Four, image::Luma([0u8])).into_raw();
    let n_comps = comps.iter().copied().max().unwrap_or(0) as usize;
    let mut regions: Vec<Vec<u32>> = vec![Vec::new(); n_comps + 1];
    for (i, &c) in comps.iter().enumerate() {
        if c != 0 {
            regions[c as usize].push(i as u32);
        }
    }
    // Distance of every free pixel to the nearest membrane pixel (`imageproc`'s exact transform).
    let walls = image::GrayImage::from_fn(w as u32, h as u32, |x, y| {
        image::Luma([membrane.data[y as usize * w + x as usize] * 255])
    });
    let d2: Vec<u32> = imageproc::distance_transform::euclidean_squared_distance_transform(&walls)
        .into_raw()
        .into_iter()
        .map(|v| v.min(u32::MAX as f64) as u32)
        .collect();
    let dist: Vec<f32> = d2.iter().map(|&v| (v as f32).sqrt()).collect();
    let px_area = p.pixel_um * p.pixel_um;
    let min_px = s.min_inside_um2 / px_area;
    let h_px = (SADDLE_UM / p.pixel_um).max(1.5);
    // Every free region is cut at its distance map's saddles; each piece
    // is then judged on its own (an inside leaking into the gaps through a
    // break in a faint ring comes off at the break).
    let mut owner = vec![0u32; w * h];
    let mut parts: Vec<Vec<u32>> = Vec::new();
    for region in regions.iter().skip(1) {
        let cut = if (region.len() as f64) < min_px {
            vec![region.clone()]
        } else {
            split(region, &d2, w, h_px as f32)
                .into_iter()
                .filter(|r| !r.is_empty())
                .collect()
        };
        for part in cut {
            parts.push(part);
            let id = parts.len() as u32;
            for &i in &parts[id as usize - 1] {
                owner[i as usize] = id;
            }
        }
    }
    parts
        .iter()
        .enumerate()
        .map(|(k, part)| {
            let (sx, sy) = part.iter().fold((0.0, 0.0), |(a, b), &i| {
                (a + (i as usize % w) as f64, b + (i as usize / w) as f64)
            });
            let n = part.len().max(1) as f64;
            let (mx, my) = (sx / n, sy / n);
            let (mut cxx, mut cyy, mut cxy) = (0.0, 0.0, 0.0);
            for &i in part {
                let (x, y) = ((i as usize % w) as f64 - mx, (i as usize / w) as f64 - my);
                cxx += x * x;
                cyy += y * y;
                cxy += x * y;
            }
            let (tr, det) = ((cxx + cyy) / n, (cxx * cyy - cxy * cxy) / (n * n));
            let disc = (0.25 * tr * tr - det).max(0.0).sqrt();
            let (l1, l2) = (0.5 * tr + disc, (0.5 * tr - disc).max(1e-9));
            Piece {
                pixels: part.clone(),
                features: PieceFeatures {
                    area_px: part.len(),
                    centroid_px: [sx / n, sy / n],
                    solidity: solidity(part, &owner, w, h),
                    membrane_fraction: membrane_fraction(
                        part,
                        &owner,
                        membrane,
                        w,
                        h,
                        k as u32 + 1,
                    ),
                    elongation: (l1 / l2).sqrt(),
                    depth_px: part
                        .iter()
                        .map(|&i| dist[i as usize] as f64)
                        .fold(0.0, f64::max),
                },
            }
        })
        .collect()
}

/// Whether a piece is a cell's inside. Measured on rendered fields of
/// every kind of cell (see `docs/mai.md`): the inside of a flat cell
/// faces its membrane on ≥ 94 % of its outer edges (the rest where a
/// faint ring broke) and has a solidity ≥ 0.83, a rouleau cell's slab
/// faces it on ≥ 89 % and is elongated (≥ 2.4) but may bend (solidity
/// down to 0.65 with sigmoid interfaces); a gap faces the cuts to the
/// other gaps (median 86 %) and bulges inwards (solidity median 0.68).
pub(crate) fn is_inside(f: &PieceFeatures, s: &MaiSettings, pixel_um: f64) -> bool {
    let area = f.area_px as f64 * pixel_um * pixel_um;
    let convex = f.solidity >= s.min_solidity;
    let slab = f.elongation >= MIN_SLAB_ELONGATION
        && f.solidity >= MIN_SLAB_SOLIDITY
        && area <= MAX_SLAB_UM2;
    (s.min_inside_um2..=s.max_inside_um2).contains(&area)
        && f.membrane_fraction >= MIN_MEMBRANE_FRACTION
        && (convex || slab)
}

/// Half-width a gap must reach somewhere to hold a background marker (µm).
const MIN_GAP_DEPTH_UM: f64 = 0.4;
/// Elongation that makes a bent piece a cell on edge's slab.
const MIN_SLAB_ELONGATION: f64 = 2.2;
/// Solidity a slab must keep.
const MIN_SLAB_SOLIDITY: f64 = 0.62;
/// Largest slab (µm²): a cell on edge shows 3–12 µm² inside.
const MAX_SLAB_UM2: f64 = 15.0;

/// Segment a prepared page.
pub(crate) fn segment(p: &Prepared, s: &MaiSettings) -> Segmentation {
    let (w, h) = (p.smooth.width, p.smooth.height);
    let membrane = membrane_mask(p, s);
    let mut labels = vec![0u32; w * h];
    let mut n_cells = 0u32;
    for piece in pieces(p, &membrane, s) {
        // A sliver between two crests (a gap too narrow to hold a
        // background marker, or free space opened inside a double ridge)
        // is left to the flood: the cells on either side meet in it, and
        // the contact profile decides whether their membranes are apart.
        let l = if is_inside(&piece.features, s, p.pixel_um) {
            n_cells += 1;
            n_cells
        } else if piece.features.depth_px * p.pixel_um >= MIN_GAP_DEPTH_UM {
            GAP
        } else {
            0
        };
        for &i in &piece.pixels {
            labels[i as usize] = l;
        }
    }
    flood(
        &mut labels,
        &quantise(&p.smooth.data, FLOOD_LEVELS),
        FLOOD_LEVELS,
        w,
        None,
    );
    for l in labels.iter_mut() {
        if *l == GAP {
            *l = 0;
        }
    }
    Segmentation {
        width: w,
        height: h,
        labels,
        n_cells: n_cells as usize,
        membrane,
    }
}

/// Fraction of the piece's outer pixel edges (to a pixel not of the
/// piece) that face a membrane pixel or the image border.
fn membrane_fraction(
    piece: &[u32],
    owner: &[u32],
    membrane: &Mask,
    w: usize,
    h: usize,
    id: u32,
) -> f64 {
    let (mut facing, mut total) = (0usize, 0usize);
    for &i in piece {
        let i = i as usize;
        let (x, y) = (i % w, i / w);
        let nbrs = [
            (x + 1 < w).then(|| i + 1),
            (x > 0).then(|| i - 1),
            (y + 1 < h).then(|| i + w),
            (y > 0).then(|| i - w),
        ];
        for n in nbrs {
            match n {
                None => {
                    facing += 1;
                    total += 1;
                }
                Some(j) if owner[j] != id => {
                    total += 1;
                    if membrane.data[j] != 0 {
                        facing += 1;
                    }
                }
                _ => {}
            }
        }
    }
    if total == 0 {
        return 1.0;
    }
    facing as f64 / total as f64
}

/// Area over the area of the convex hull of the pixels' corners.
fn solidity(region: &[u32], comps: &[u32], w: usize, h: usize) -> f64 {
    let own = comps[region[0] as usize];
    let mut corners: Vec<Point<i64>> = Vec::new();
    for &i in region {
        let i = i as usize;
        let (x, y) = (i % w, i / w);
        let edge = x == 0
            || y == 0
            || x + 1 == w
            || y + 1 == h
            || comps[i - 1] != own
            || comps[i + 1] != own
            || comps[i - w] != own
            || comps[i + w] != own;
        if edge {
            let (x, y) = (x as i64, y as i64);
            corners.extend([
                Point::new(x, y),
                Point::new(x + 1, y),
                Point::new(x, y + 1),
                Point::new(x + 1, y + 1),
            ]);
        }
    }
    let hull = imageproc::geometry::convex_hull(corners);
    let n = hull.len();
    let twice: i64 = (0..n)
        .map(|k| {
            let (a, b) = (hull[k], hull[(k + 1) % n]);
            a.x * b.y - b.x * a.y
        })
        .sum();
    let hull_area = 0.5 * twice.abs() as f64;
    if hull_area <= 0.0 {
        return 0.0;
    }
    region.len() as f64 / hull_area
}

/// Split a region at the saddles of its distance map (`d2`, squared
/// distances to the nearest membrane): markers are its h-maxima
/// ([`SADDLE_UM`]), grown back by a watershed on the negated distance.
fn split(region: &[u32], d2: &[u32], w: usize, h: f32) -> Vec<Vec<u32>> {
    // The region's box with a one-pixel frame around it.
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
    for &i in region {
        let (x, y) = (i as usize % w, i as usize / w);
        x0 = x0.min(x);
        y0 = y0.min(y);
        x1 = x1.max(x);
        y1 = y1.max(y);
    }
    let (bw, bh) = (x1 - x0 + 3, y1 - y0 + 3);
    let local = |i: u32| {
        let (x, y) = (i as usize % w, i as usize / w);
        (y - y0 + 1) * bw + (x - x0 + 1)
    };
    let mut inside = vec![false; bw * bh];
    let mut d = vec![0u32; bw * bh];
    for &i in region {
        inside[local(i)] = true;
        d[local(i)] = d2[i as usize];
    }
    let markers = h_maxima(&d, &inside, bw, h);
    if markers.len() < 2 {
        return vec![region.to_vec()];
    }
    let mut labels = vec![0u32; bw * bh];
    for (l, &inn) in labels.iter_mut().zip(&inside) {
        if !inn {
            *l = GAP;
        }
    }
    for (k, m) in markers.iter().enumerate() {
        for &i in m {
            labels[i] = k as u32 + 1;
        }
    }
    let top = d.iter().copied().max().unwrap_or(0);
    let neg: Vec<u32> = d.iter().map(|&v| top - v).collect();
    flood(&mut labels, &neg, top as usize + 1, bw, Some(GAP));
    let mut out = vec![Vec::new(); markers.len()];
    for &i in region {
        let l = labels[local(i)];
        if l != GAP && l != 0 {
            out[l as usize - 1].push(i);
        }
    }
    out
}

/// The regional maxima of `f` over `inside` that are at least `h` above
/// the highest saddle joining them to a higher maximum (the h-maxima), each
/// as its plateau's pixels: found by flooding from the highest value down
/// (a union–find of pixels in decreasing order; a component dies at a
/// merge when its peak is lower than the other's, and is kept if it had
/// risen at least `h` above that merge level).
fn h_maxima(d2: &[u32], inside: &[bool], bw: usize, h: f32) -> Vec<Vec<usize>> {
    let f: Vec<f32> = d2.iter().map(|&v| (v as f32).sqrt()).collect();
    // Pixels by decreasing distance, raster order within a distance (a counting sort).
    let top = d2.iter().copied().max().unwrap_or(0) as usize;
    let mut count = vec![0usize; top + 2];
    for (i, &v) in d2.iter().enumerate() {
        if inside[i] {
            count[top - v as usize + 1] += 1;
        }
    }
    for k in 1..count.len() {
        count[k] += count[k - 1];
    }
    let mut order = vec![0usize; count[top + 1]];
    for (i, &v) in d2.iter().enumerate() {
        if inside[i] {
            let slot = &mut count[top - v as usize];
            order[*slot] = i;
            *slot += 1;
        }
    }
    let mut parent: Vec<usize> = (0..f.len()).collect();
    let mut seen = vec![false; f.len()];
    let mut kept: Vec<usize> = Vec::new();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    for &i in &order {
        seen[i] = true;
        for j in [i + 1, i.wrapping_sub(1), i + bw, i.wrapping_sub(bw)] {
            if j >= f.len() || !seen[j] {
                continue;
            }
            let (a, b) = (find(&mut parent, i), find(&mut parent, j));
            if a == b {
                continue;
            }
            // The lower-peaked component merges into the higher one at level f[i].
            let (lo, hi) = if f[a] < f[b] || (f[a] == f[b] && a > b) {
                (a, b)
            } else {
                (b, a)
            };
            if f[lo] - f[i] >= h && i != lo {
                kept.push(lo);
            }
            parent[lo] = hi;
        }
    }
    // The highest component of the region survives every merge.
    if let Some(&top) = order.first() {
        kept.push(find(&mut parent, top));
    }
    // A component's root is its highest pixel (the higher-peaked root
    // survives every merge). Each kept component's marker: the pixels
    // within h/2 of its peak reached from the peak through such pixels,
    // which never cross a saddle (at least h below the lower peak).
    let mut out = Vec::new();
    for &root in &kept {
        let top = f[root];
        let seed = root;
        let mut marker = vec![seed];
        let mut mark = vec![false; f.len()];
        mark[seed] = true;
        let mut k = 0;
        while k < marker.len() {
            let i = marker[k];
            k += 1;
            for j in [i + 1, i.wrapping_sub(1), i + bw, i.wrapping_sub(bw)] {
                if j < f.len() && inside[j] && !mark[j] && f[j] >= top - 0.5 * h {
                    mark[j] = true;
                    marker.push(j);
                }
            }
        }
        out.push(marker);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two discs of radius 12 px whose centres are 20 px apart: one region
    /// with a waist.
    fn two_discs(w: usize, h: usize) -> Vec<u32> {
        (0..w * h)
            .filter(|&i| {
                let (x, y) = ((i % w) as f64, (i / w) as f64);
                (x - 20.0).hypot(y - 20.0) <= 12.0 || (x - 40.0).hypot(y - 20.0) <= 12.0
            })
            .map(|i| i as u32)
            .collect()
    }

    fn squared_distances(region: &[u32], w: usize, h: usize) -> Vec<u32> {
        let mut walls = image::GrayImage::from_pixel(w as u32, h as u32, image::Luma([255]));
        for &i in region {
            walls.put_pixel(
                (i as usize % w) as u32,
                (i as usize / w) as u32,
                image::Luma([0]),
            );
        }
        imageproc::distance_transform::euclidean_squared_distance_transform(&walls)
            .into_raw()
            .into_iter()
            .map(|v| v as u32)
            .collect()
    }

    #[test]
    fn a_waist_is_cut_and_a_disc_is_not() {
        let (w, h) = (60, 40);
        let region = two_discs(w, h);
        let parts = split(&region, &squared_distances(&region, w, h), w, 1.5);
        assert_eq!(parts.len(), 2);
        assert_eq!(parts.iter().map(Vec::len).sum::<usize>(), region.len());
        for p in &parts {
            // Each half holds one centre and about half the pixels.
            let share = p.len() as f64 / region.len() as f64;
            assert!((share - 0.5).abs() < 0.05, "{share}");
        }
        let disc: Vec<u32> = region
            .iter()
            .copied()
            .filter(|&i| {
                ((i as usize % w) as f64 - 20.0).hypot((i as usize / w) as f64 - 20.0) <= 12.0
            })
            .collect();
        assert_eq!(
            split(&disc, &squared_distances(&disc, w, h), w, 1.5).len(),
            1
        );
    }
}
