//! Connected components on pixel lists, and the complement of one component
//! labelled inside its own bounding box — the cell interiors ("faces") of a
//! skeleton and the holes of a mask.
//!
//! Method: both are run-based two-pass labellings. Each row is cut into
//! runs (foreground runs for the components, free runs for the complement);
//! a run is joined, by union–find, to the runs of the row above that touch
//! it (diagonals included for 8-connectivity, overlap only for 4); a last
//! pass over the runs, in raster order, numbers the sets by their first
//! pixel, which is the order a flood fill from each unvisited pixel in
//! raster order gives. No whole-image table is allocated.

use crate::raster::{all_zero, Mask};

/// 8-connected components of the foreground of `mask`, each a list of
/// linear indices in raster order; components come in raster order of their
/// first pixel.
///
/// Run-based: each row's foreground runs are joined (union–find) to the runs
/// of the row above that touch them, diagonals included, so only two rows of
/// runs and one parent per run are held, never a whole-image table.
pub(crate) fn components_8(mask: &Mask) -> Vec<Vec<usize>> {
    let w = mask.width;
    // Runs as (row start index + x0, row start index + x1), x1 exclusive.
    let mut runs: Vec<(usize, usize)> = Vec::new();
    let mut parent: Vec<u32> = Vec::new();
    let mut above = 0..0;
    for y in 0..mask.height {
        let row = &mask.data[y * w..(y + 1) * w];
        let first = runs.len();
        push_runs(row, y * w, &mut runs);
        let mut k = above.start;
        for r in first..runs.len() {
            parent.push(r as u32);
            // A run above, shifted down a row by `w`, touches [a, b) when it
            // overlaps [a − 1, b + 1); one that ends short of it cannot touch
            // later runs either.
            let (a, b) = runs[r];
            while k < above.end && runs[k].1 + w < a {
                k += 1;
            }
            let mut j = k;
            while j < above.end && runs[j].0 + w <= b {
                union(&mut parent, j, r);
                j += 1;
            }
        }
        above = first..runs.len();
    }
    collect_components(&runs, &mut parent)
}

/// Foreground runs of one row, appended as linear index ranges (`base` = the row's first index).
fn push_runs(row: &[u8], base: usize, runs: &mut Vec<(usize, usize)>) {
    let n = row.len();
    let mut x = 0;
    while x < n {
        // Masks are mostly background: at word boundaries, skip whole zero blocks.
        if x.is_multiple_of(8) {
            if row.get(x..x + 32).is_some_and(all_zero) {
                x += 32;
                continue;
            }
            if row.get(x..x + 8).is_some_and(all_zero) {
                x += 8;
                continue;
            }
        }
        if row[x] == 0 {
            x += 1;
            continue;
        }
        let a = x;
        while x < n && row[x] != 0 {
            x += 1;
        }
        runs.push((base + a, base + x));
    }
}

const UNSET: u32 = u32::MAX;

fn find(parent: &mut [u32], mut i: usize) -> usize {
    while parent[i] as usize != i {
        let up = parent[parent[i] as usize];
        parent[i] = up;
        i = up as usize;
    }
    i
}

/// Join the sets of runs `a` and `b`, the earlier run's root the root.
fn union(parent: &mut [u32], a: usize, b: usize) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    let (lo, hi) = (ra.min(rb), ra.max(rb));
    parent[hi] = lo as u32;
}

/// Pixel lists per set of runs: the runs are in raster order, so components
/// are numbered by their first run and each list comes out sorted.
fn collect_components(runs: &[(usize, usize)], parent: &mut [u32]) -> Vec<Vec<usize>> {
    let mut comp_of_root = vec![UNSET; runs.len()];
    let mut out: Vec<Vec<usize>> = Vec::new();
    for (r, &(a, b)) in runs.iter().enumerate() {
        let root = find(parent, r);
        if comp_of_root[root] == UNSET {
            comp_of_root[root] = out.len() as u32;
            out.push(Vec::new());
        }
        out[comp_of_root[root] as usize].extend(a..b);
    }
    out
}

/// Bounding box [x0, y0, x1, y1] (inclusive) of `pixels` grown by one on
/// each side; [−1, −1, 1, 1] for none.
fn grown_bbox(pixels: &[usize], width: usize) -> [i64; 4] {
    if pixels.is_empty() {
        return [-1, -1, 1, 1];
    }
    let mut b = [usize::MAX, usize::MAX, 0, 0];
    for &i in pixels {
        let (x, y) = (i % width, i / width);
        b = [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)];
    }
    [
        b[0] as i64 - 1,
        b[1] as i64 - 1,
        b[2] as i64 + 1,
        b[3] as i64 + 1,
    ]
}

/// Region label of a wall pixel in a [`LocalComplement`].
pub(crate) const WALL: u32 = 0;
/// Region label of the part connected to the box's edge (the outside).
pub(crate) const OUTSIDE: u32 = 1;

/// The complement of a set of wall pixels, 4-connected regions labelled
/// inside the walls' bounding box grown by one pixel on each side. Region
/// [`OUTSIDE`] touches the box edge; regions 2.. are enclosed by the walls.
#[derive(Debug, Clone)]
pub(crate) struct LocalComplement {
    /// Image column of the box's first column (may be −1).
    pub(crate) x0: i64,
    /// Image row of the box's first row (may be −1).
    pub(crate) y0: i64,
    /// Box width.
    pub(crate) w: usize,
    /// Box height.
    pub(crate) h: usize,
    /// Region label per box pixel.
    pub(crate) labels: Vec<u32>,
    /// Pixel count per label (index = label).
    pub(crate) areas: Vec<usize>,
}

impl LocalComplement {
    /// Label the complement of `walls` (linear indices into an image of width `width`).
    pub(crate) fn new(walls: &[usize], width: usize) -> Self {
        let [x0, y0, x1, y1] = grown_bbox(walls, width);
        let (w, h) = ((x1 - x0 + 1) as usize, (y1 - y0 + 1) as usize);
        // Walls in raster order give each row's free runs as the gaps
        // between them, so the box is never scanned pixel by pixel.
        let sorted: std::borrow::Cow<[usize]> = if walls.windows(2).all(|p| p[0] < p[1]) {
            walls.into()
        } else {
            let mut v = walls.to_vec();
            v.sort_unstable();
            v.dedup();
            v.into()
        };
        let mut labels = vec![WALL; w * h];
        let mut runs: Vec<(usize, usize)> = Vec::new();
        let mut parent: Vec<u32> = Vec::new();
        let mut above = 0..0;
        let mut next_wall = sorted.iter().peekable();
        for ly in 0..h {
            let (first, row) = (runs.len(), ly * w);
            // Image index of this row's column x0 (the box may start at −1).
            let y = ly as i64 + y0;
            let (start, end) = (y * width as i64 + x0, (y + 1) * width as i64);
            let mut x = 0;
            while let Some(&&i) = next_wall.peek().filter(|&&&i| (i as i64) < end) {
                let lx = (i as i64 - start) as usize;
                if lx > x {
                    runs.push((row + x, row + lx));
                }
                x = lx + 1;
                next_wall.next();
            }
            if x < w {
                runs.push((row + x, row + w));
            }
            // Joined 4-connected (by overlap) to the runs above, union–find.
            let mut k = above.start;
            for r in first..runs.len() {
                parent.push(r as u32);
                let (a, b) = runs[r];
                while k < above.end && runs[k].1 + w <= a {
                    k += 1;
                }
                let mut j = k;
                while j < above.end && runs[j].0 + w < b {
                    union(&mut parent, j, r);
                    j += 1;
                }
            }
            above = first..runs.len();
        }
        // The box's edge is free and connected, so the outside is the set
        // of the first run (the corner); the enclosed regions are numbered
        // by their first pixel, as a flood from each unlabelled pixel in
        // raster order would number them.
        let mut areas = vec![walls.len(), 0];
        let mut label_of_root = vec![UNSET; runs.len()];
        for (r, &(a, b)) in runs.iter().enumerate() {
            let root = find(&mut parent, r);
            if label_of_root[root] == UNSET {
                label_of_root[root] = if root == 0 {
                    OUTSIDE
                } else {
                    areas.push(0);
                    areas.len() as u32 - 1
                };
            }
            let label = label_of_root[root];
            areas[label as usize] += b - a;
            labels[a..b].fill(label);
        }
        LocalComplement {
            x0,
            y0,
            w,
            h,
            labels,
            areas,
        }
    }

    /// Label at image coordinates (x, y); [`OUTSIDE`] beyond the box.
    pub(crate) fn label_at(&self, x: i64, y: i64) -> u32 {
        let (lx, ly) = (x - self.x0, y - self.y0);
        if lx < 0 || ly < 0 || lx >= self.w as i64 || ly >= self.h as i64 {
            OUTSIDE
        } else {
            self.labels[ly as usize * self.w + lx as usize]
        }
    }

    /// Number of labels (walls, outside and enclosed regions).
    pub(crate) fn n_labels(&self) -> usize {
        self.areas.len()
    }

    /// Image coordinates of every pixel with label `label`.
    pub(crate) fn pixels_of(&self, label: u32) -> impl Iterator<Item = (i64, i64)> + '_ {
        self.labels
            .iter()
            .enumerate()
            .filter(move |(_, &l)| l == label)
            .map(|(i, _)| ((i % self.w) as i64 + self.x0, (i / self.w) as i64 + self.y0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raster::NEIGHBOURS_8;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The original depth-first labelling over a whole-image `seen` table.
    fn components_8_reference(mask: &Mask) -> Vec<Vec<usize>> {
        let (w, h) = (mask.width as i64, mask.height as i64);
        let mut seen = vec![false; mask.data.len()];
        let mut out = Vec::new();
        let mut stack = Vec::new();
        for start in mask.foreground() {
            if seen[start] {
                continue;
            }
            seen[start] = true;
            stack.push(start);
            let mut comp = Vec::new();
            while let Some(i) = stack.pop() {
                comp.push(i);
                let (x, y) = ((i % mask.width) as i64, (i / mask.width) as i64);
                for (dx, dy) in NEIGHBOURS_8 {
                    let (nx, ny) = (x + dx, y + dy);
                    if nx >= 0 && ny >= 0 && nx < w && ny < h {
                        let j = (ny * w + nx) as usize;
                        if mask.data[j] != 0 && !seen[j] {
                            seen[j] = true;
                            stack.push(j);
                        }
                    }
                }
            }
            comp.sort_unstable();
            out.push(comp);
        }
        out
    }

    #[test]
    fn components_8_equal_the_reference_on_random_masks() {
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let mut total = 0;
        for _ in 0..400 {
            let (w, h) = (rng.random_range(1..50), rng.random_range(1..50));
            let p: f64 = rng.random_range(0.05..0.7);
            let mut m = Mask::new(w, h);
            for v in m.data.iter_mut() {
                // Any non-zero byte is foreground.
                *v = if rng.random_bool(p) {
                    rng.random_range(1..=255)
                } else {
                    0
                };
            }
            let comps = components_8(&m);
            assert_eq!(comps, components_8_reference(&m));
            total += comps.len();
        }
        assert!(total > 5_000, "{total}");
    }

    /// The original flood-fill labelling: outside from every edge pixel,
    /// then a flood from each unlabelled pixel in raster order.
    fn local_complement_reference(walls: &[usize], width: usize) -> LocalComplement {
        let xs = walls.iter().map(|&i| (i % width) as i64);
        let ys = walls.iter().map(|&i| (i / width) as i64);
        let (x0, x1) = (xs.clone().min().unwrap_or(0) - 1, xs.max().unwrap_or(0) + 1);
        let (y0, y1) = (ys.clone().min().unwrap_or(0) - 1, ys.max().unwrap_or(0) + 1);
        let (w, h) = ((x1 - x0 + 1) as usize, (y1 - y0 + 1) as usize);
        let mut labels = vec![UNSET; w * h];
        for &i in walls {
            let (x, y) = ((i % width) as i64 - x0, (i / width) as i64 - y0);
            labels[y as usize * w + x as usize] = WALL;
        }
        let mut areas = vec![walls.len(), 0];
        let mut stack = Vec::new();
        let edge = (0..w)
            .flat_map(|x| [x, (h - 1) * w + x])
            .chain((0..h).flat_map(|y| [y * w, y * w + w - 1]));
        let mut flood = |seed: usize, label: u32, labels: &mut Vec<u32>, areas: &mut Vec<usize>| {
            if labels[seed] != UNSET {
                return;
            }
            labels[seed] = label;
            stack.push(seed);
            while let Some(i) = stack.pop() {
                areas[label as usize] += 1;
                let (x, y) = (i % w, i / w);
                let mut visit = |j: usize| {
                    if labels[j] == UNSET {
                        labels[j] = label;
                        stack.push(j);
                    }
                };
                if x > 0 {
                    visit(i - 1);
                }
                if x + 1 < w {
                    visit(i + 1);
                }
                if y > 0 {
                    visit(i - w);
                }
                if y + 1 < h {
                    visit(i + w);
                }
            }
        };
        for seed in edge {
            flood(seed, OUTSIDE, &mut labels, &mut areas);
        }
        for seed in 0..w * h {
            if labels[seed] == UNSET {
                let label = areas.len() as u32;
                areas.push(0);
                flood(seed, label, &mut labels, &mut areas);
            }
        }
        LocalComplement {
            x0,
            y0,
            w,
            h,
            labels,
            areas,
        }
    }

    #[test]
    fn local_complement_equals_the_reference_on_random_walls() {
        let mut rng = ChaCha8Rng::seed_from_u64(22);
        let mut enclosed = 0;
        for _ in 0..400 {
            let (w, h) = (rng.random_range(1..40), rng.random_range(1..40));
            let p: f64 = rng.random_range(0.1..0.8);
            let mut m = Mask::new(w, h);
            for v in m.data.iter_mut() {
                *v = rng.random_bool(p) as u8;
            }
            // Whole components (as the pipeline passes them), and a raw pixel set.
            let mut sets = components_8(&m);
            sets.push(m.foreground());
            // Out of order, with a repeated wall.
            let mut shuffled = m.foreground();
            if let Some(&i) = shuffled.first() {
                shuffled.push(i);
            }
            shuffled.reverse();
            sets.push(shuffled);
            for walls in sets {
                let (a, b) = (
                    LocalComplement::new(&walls, w),
                    local_complement_reference(&walls, w),
                );
                assert_eq!(
                    (a.x0, a.y0, a.w, a.h, &a.labels, &a.areas),
                    (b.x0, b.y0, b.w, b.h, &b.labels, &b.areas)
                );
                enclosed += a.n_labels() - 2;
            }
        }
        assert!(enclosed > 2_000, "{enclosed}");
        let a = LocalComplement::new(&[], 5);
        let b = local_complement_reference(&[], 5);
        assert_eq!((a.labels, a.areas), (b.labels, b.areas));
    }

    #[test]
    fn two_boxes_sharing_a_wall_give_two_enclosed_regions() {
        // A 9x5 rectangle outline split by a vertical wall at x = 4.
        let mut m = Mask::new(12, 8);
        for x in 1..=9 {
            m.set(x, 1, true);
            m.set(x, 5, true);
        }
        for y in 1..=5 {
            m.set(1, y, true);
            m.set(5, y, true);
            m.set(9, y, true);
        }
        let comps = components_8(&m);
        assert_eq!(comps.len(), 1);
        let lc = LocalComplement::new(&comps[0], m.width);
        assert_eq!(lc.n_labels(), 4);
        assert_eq!(lc.areas[2], 9);
        assert_eq!(lc.areas[3], 9);
        assert_eq!(lc.label_at(3, 3), 2);
        assert_eq!(lc.label_at(7, 3), 3);
        assert_eq!(lc.label_at(0, 0), OUTSIDE);
        assert_eq!(lc.label_at(100, 100), OUTSIDE);
    }

    #[test]
    fn diagonal_walls_close_a_region_for_4_connected_complement() {
        // A diamond drawn with 8-connected steps encloses its centre.
        let mut m = Mask::new(7, 7);
        for (x, y) in [
            (3, 1),
            (4, 2),
            (5, 3),
            (4, 4),
            (3, 5),
            (2, 4),
            (1, 3),
            (2, 2),
        ] {
            m.set(x, y, true);
        }
        let comps = components_8(&m);
        let lc = LocalComplement::new(&comps[0], 7);
        assert_eq!(lc.label_at(3, 3), 2);
        assert_eq!(lc.areas[2], 5);
    }
}
