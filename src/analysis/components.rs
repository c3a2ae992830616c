//! Connected components on pixel lists, and the complement of one component
//! labelled inside its own bounding box — the cell interiors ("faces") of a
//! skeleton and the holes of a mask. Everything works on the foreground pixel
//! lists and small local boxes, never on whole-image passes.

use super::raster::{Mask, NEIGHBOURS_8};

/// 8-connected components of the foreground of `mask`, each a list of linear
/// indices in discovery order; components come in raster order of their first pixel.
pub fn components_8(mask: &Mask) -> Vec<Vec<usize>> {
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

/// Region label of a wall pixel in a [`LocalComplement`].
pub const WALL: u32 = 0;
/// Region label of the part connected to the box's edge (the outside).
pub const OUTSIDE: u32 = 1;

/// The complement of a set of wall pixels, 4-connected regions labelled
/// inside the walls' bounding box grown by one pixel on each side. Region
/// [`OUTSIDE`] touches the box edge; regions 2.. are enclosed by the walls.
#[derive(Debug, Clone)]
pub struct LocalComplement {
    /// Image column of the box's first column (may be −1).
    pub x0: i64,
    /// Image row of the box's first row (may be −1).
    pub y0: i64,
    /// Box width.
    pub w: usize,
    /// Box height.
    pub h: usize,
    /// Region label per box pixel.
    pub labels: Vec<u32>,
    /// Pixel count per label (index = label).
    pub areas: Vec<usize>,
}

impl LocalComplement {
    /// Label the complement of `walls` (linear indices into an image of width `width`).
    pub fn new(walls: &[usize], width: usize) -> Self {
        let xs = walls.iter().map(|&i| (i % width) as i64);
        let ys = walls.iter().map(|&i| (i / width) as i64);
        let (x0, x1) = (xs.clone().min().unwrap_or(0) - 1, xs.max().unwrap_or(0) + 1);
        let (y0, y1) = (ys.clone().min().unwrap_or(0) - 1, ys.max().unwrap_or(0) + 1);
        let (w, h) = ((x1 - x0 + 1) as usize, (y1 - y0 + 1) as usize);
        const UNSET: u32 = u32::MAX;
        let mut labels = vec![UNSET; w * h];
        for &i in walls {
            let (x, y) = ((i % width) as i64 - x0, (i / width) as i64 - y0);
            labels[y as usize * w + x as usize] = WALL;
        }
        let mut areas = vec![walls.len(), 0];
        let mut stack = Vec::new();
        // Outside first (flood from every edge pixel), then enclosed regions in raster order.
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

    /// Label at image coordinates (x, y); [`OUTSIDE`] beyond the box.
    pub fn label_at(&self, x: i64, y: i64) -> u32 {
        let (lx, ly) = (x - self.x0, y - self.y0);
        if lx < 0 || ly < 0 || lx >= self.w as i64 || ly >= self.h as i64 {
            OUTSIDE
        } else {
            self.labels[ly as usize * self.w + lx as usize]
        }
    }

    /// Number of labels (walls, outside and enclosed regions).
    pub fn n_labels(&self) -> usize {
        self.areas.len()
    }

    /// Image coordinates of every pixel with label `label`.
    pub fn pixels_of(&self, label: u32) -> impl Iterator<Item = (i64, i64)> + '_ {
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
