//! Faces of the skeleton that are pieces of a cell, not cells: where a
//! cell's interior pinches to nothing within the blur (the tongue of a
//! steep S shape, a cell folded against its neighbour in a rouleau, two
//! cells barely apart), the threshold closes the pinch and the skeleton
//! cuts the cell into a large face and a small one. Taken as a cell, the
//! small face splits the contact it borders into pieces and adds contacts
//! inside a cell.
//!
//! Rule: a face smaller than `FRAGMENT_FRACTION` of the aggregate's largest
//! face is a fragment. It is merged, with the wall pixels between them,
//! into the neighbouring face it shares the shortest wall with: the pinch
//! is where an interior narrows to zero, a short wall by its nature, while
//! the contact with the other cell runs along the fragment's length.
//! Fragments are merged smallest first, and the faces re-measured after
//! each merge (two fragments of one cell merge into one face, which may then
//! be large enough). In the sections the paper images (Flormann et al.
//! 2017), the cells of an aggregate differ in section area by well under
//! a factor two; a genuinely small cell (a fragment of the section plane
//! grazing a cell's edge) is merged into its neighbour.

use super::components::{LocalComplement, WALL};

/// Faces below this fraction of the aggregate's largest face are fragments.
pub(crate) const FRAGMENT_FRACTION: f64 = 0.45;

/// Merge the fragments among the faces of `lc` that are at least
/// `min_cell_area_px` large (labels ≥ 2). A merged fragment's area becomes 0.
pub(crate) fn merge_fragments(lc: &mut LocalComplement, min_cell_area_px: usize) {
    loop {
        let cells: Vec<u32> = (2..lc.areas.len() as u32)
            .filter(|&l| lc.areas[l as usize] >= min_cell_area_px.max(1))
            .collect();
        let Some(largest) = cells.iter().map(|&l| lc.areas[l as usize]).max() else {
            return;
        };
        let limit = FRAGMENT_FRACTION * largest as f64;
        let mut fragments: Vec<u32> = cells
            .iter()
            .copied()
            .filter(|&l| (lc.areas[l as usize] as f64) < limit)
            .collect();
        fragments.sort_by_key(|&l| (lc.areas[l as usize], l));
        let merged = fragments
            .iter()
            .find_map(|&f| host_of(lc, f, &cells).map(|g| (f, g)));
        let Some((f, g)) = merged else {
            return;
        };
        merge(lc, f, g);
    }
}

/// The 8-neighbour labels of box pixel `(x, y)` (out-of-box neighbours skipped).
fn neighbour_labels(lc: &LocalComplement, x: usize, y: usize) -> impl Iterator<Item = u32> + '_ {
    crate::raster::NEIGHBOURS_8
        .into_iter()
        .filter_map(move |(dx, dy)| {
            let (nx, ny) = (x as i64 + dx, y as i64 + dy);
            (nx >= 0 && ny >= 0 && (nx as usize) < lc.w && (ny as usize) < lc.h)
                .then(|| lc.labels[ny as usize * lc.w + nx as usize])
        })
}

/// The cell (among `cells`) that shares the fewest wall pixels with `f`,
/// of those sharing any.
fn host_of(lc: &LocalComplement, f: u32, cells: &[u32]) -> Option<u32> {
    let mut shared: Vec<(u32, usize)> = Vec::new();
    for y in 0..lc.h {
        for x in 0..lc.w {
            if lc.labels[y * lc.w + x] != WALL {
                continue;
            }
            let near: Vec<u32> = neighbour_labels(lc, x, y).collect();
            if !near.contains(&f) {
                continue;
            }
            let mut seen: Vec<u32> = Vec::new();
            for &g in &near {
                if g != f && cells.contains(&g) && !seen.contains(&g) {
                    seen.push(g);
                    match shared.iter_mut().find(|s| s.0 == g) {
                        Some(s) => s.1 += 1,
                        None => shared.push((g, 1)),
                    }
                }
            }
        }
    }
    shared
        .into_iter()
        .min_by_key(|&(g, n)| (n, g))
        .map(|(g, _)| g)
}

/// Relabel fragment `f` as `g`, with the wall pixels that touch only the two
/// of them (and other wall pixels): the union is one face.
fn merge(lc: &mut LocalComplement, f: u32, g: u32) {
    let mut bridge = Vec::new();
    for y in 0..lc.h {
        for x in 0..lc.w {
            if lc.labels[y * lc.w + x] != WALL {
                continue;
            }
            let near: Vec<u32> = neighbour_labels(lc, x, y).collect();
            let only_pair = near.iter().all(|&l| l == f || l == g || l == WALL);
            if only_pair && near.contains(&f) && near.contains(&g) {
                bridge.push(y * lc.w + x);
            }
        }
    }
    for l in lc.labels.iter_mut() {
        if *l == f {
            *l = g;
        }
    }
    for &i in &bridge {
        lc.labels[i] = g;
    }
    lc.areas[g as usize] += lc.areas[f as usize] + bridge.len();
    lc.areas[f as usize] = 0;
}
