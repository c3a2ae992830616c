//! Faces of the skeleton that are pieces of a cell, not cells: where a
//! cell's interior pinches to nothing within the blur (the tongue of a
//! steep S shape, a cell folded against its neighbour in a rouleau, two
//! cells barely apart), the threshold closes the pinch and the skeleton
//! cuts the cell into a large face and a small one. Taken as a cell, the
//! small face splits the contact it borders into pieces and adds contacts
//! inside a cell.
//!
//! Rule: a face smaller than `FRAGMENT_FRACTION` of the median of the
//! aggregate's other faces is a fragment. It is merged, with the wall pixels between them,
//! into the neighbouring face it shares the shortest wall with: the pinch
//! is where an interior narrows to zero, a short wall by its nature, while
//! the contact with the other cell runs along the fragment's length.
//! Fragments are merged smallest first, and the faces re-measured after
//! each merge (two fragments of one cell merge into one face, which may then
//! be large enough). The cells of an aggregate differ in section area:
//! the smallest interior among the renderer's rouleau fixtures is two
//! thirds of the median of the others, well above the bar; a
//! cell seen below 0.45 of the median (the section plane grazing its rim)
//! is merged into its neighbour, and its contacts are lost.

use super::components::{LocalComplement, WALL};

/// Faces below this fraction of the median of the aggregate's other faces are fragments.
pub(crate) const FRAGMENT_FRACTION: f64 = 0.45;

/// Merge the fragments among the faces of `lc` that are at least
/// `min_cell_area_px` large (labels ≥ 2). A merged fragment's area becomes 0.
pub(crate) fn merge_fragments(lc: &mut LocalComplement, min_cell_area_px: usize) {
    loop {
        let cells: Vec<u32> = (2..lc.areas.len() as u32)
            .filter(|&l| lc.areas[l as usize] >= min_cell_area_px.max(1))
            .collect();
        let area = |l: u32| lc.areas[l as usize];
        // A face is judged against the median of the others (the upper
        // middle one of an even count), so a fragment never sets its own bar.
        let is_fragment = |f: u32| {
            let mut others: Vec<usize> = cells
                .iter()
                .filter(|&&l| l != f)
                .map(|&l| area(l))
                .collect();
            others.sort_unstable();
            others
                .get(others.len() / 2)
                .is_some_and(|&m| (area(f) as f64) < FRAGMENT_FRACTION * m as f64)
        };
        let mut fragments: Vec<u32> = cells.iter().copied().filter(|&l| is_fragment(l)).collect();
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

#[cfg(test)]
mod tests {
    use crate::analysis::aggregate::{find_aggregates, FoundAggregate};
    use crate::analysis::skeleton_graph::SkeletonGraph;
    use crate::raster::Mask;

    /// A skeleton drawn as text ('#' a skeleton pixel), with a 2-pixel margin.
    fn skeleton(rows: &[&str]) -> Mask {
        let (w, h) = (rows[0].len() + 4, rows.len() + 4);
        let mut m = Mask {
            width: w,
            height: h,
            data: vec![0; w * h],
        };
        for (y, r) in rows.iter().enumerate() {
            for (x, c) in r.bytes().enumerate() {
                m.data[(y + 2) * w + x + 2] = (c == b'#') as u8;
            }
        }
        m
    }

    fn aggregates(rows: &[&str]) -> Vec<FoundAggregate> {
        let m = skeleton(rows);
        find_aggregates(&m, &SkeletonGraph::build(&m), None, 4, 0)
    }

    /// Drawn rows: cell A on the left (9 × 20), the interface at column
    /// 10, and cell B on the right, whose top-left tongue (3 × 10, along the
    /// interface) is pinched off from B's body by a 3-pixel wall.
    const TONGUE: [&str; 22] = [
        "###############               ",
        "#.........#...#               ",
        "#.........#...#               ",
        "#.........#...#               ",
        "#.........#...#               ",
        "#.........#...#               ",
        "#.........#...#               ",
        "#.........#...#               ",
        "#.........#...#               ",
        "#.........#...#               ",
        "#.........#...#               ",
        "#.........#######################",
        "#.........#.....................#",
        "#.........#.....................#",
        "#.........#.....................#",
        "#.........#.....................#",
        "#.........#.....................#",
        "#.........#.....................#",
        "#.........#.....................#",
        "#.........#.....................#",
        "#.........#.....................#",
        "#################################",
    ];

    #[test]
    fn a_pinched_off_tongue_is_part_of_its_cell_and_the_contact_is_one_curve() {
        let rows: Vec<String> = TONGUE.iter().map(|r| format!("{r:<33}")).collect();
        let rows: Vec<&str> = rows.iter().map(|s| s.as_str()).collect();
        let aggs = aggregates(&rows);
        assert_eq!(aggs.len(), 1);
        let a = &aggs[0];
        // Two cells: A (9 × 20 = 180 px) and B (body 21 × 9 + tongue 3 × 10
        // + the 3 pinch pixels = 222 px).
        assert_eq!(
            a.cells.len(),
            2,
            "{:?}",
            a.cells.iter().map(|c| c.area_px).collect::<Vec<_>>()
        );
        let mut areas: Vec<usize> = a.cells.iter().map(|c| c.area_px).collect();
        areas.sort_unstable();
        assert_eq!(areas, vec![180, 222]);
        // One interface, the whole of column 12 (the drawn column 10 plus
        // the margin) from the top wall to the bottom one.
        assert_eq!(a.interfaces.len(), 1);
        let p = &a.interfaces[0].polyline_px;
        let ys: Vec<f64> = p.iter().map(|q| q[1]).collect();
        let (lo, hi) = (
            ys.iter().cloned().fold(f64::MAX, f64::min),
            ys.iter().cloned().fold(f64::MIN, f64::max),
        );
        assert!(lo <= 3.0 && hi >= 22.0, "{lo} {hi}");
        assert!(p.iter().all(|q| (q[0] - 12.0).abs() <= 1.0), "{p:?}");
    }

    #[test]
    fn a_side_branch_into_a_cell_is_no_interface() {
        let rows = [
            "#####################",
            "#.........#.........#",
            "#.........#.........#",
            "#.........#.........#",
            "#.........#.........#",
            "#.........######....#",
            "#.........#.........#",
            "#.........#.........#",
            "#.........#.........#",
            "#.........#.........#",
            "#####################",
        ];
        let aggs = aggregates(&rows);
        let a = &aggs[0];
        assert_eq!(a.cells.len(), 2);
        // The interface is one curve through the branch's junction.
        assert_eq!(a.interfaces.len(), 1);
        let p = &a.interfaces[0].polyline_px;
        assert!(p.iter().all(|q| (q[0] - 12.0).abs() <= 1.0), "{p:?}");
        // From the top wall (row 2) to the bottom one (row 12), the
        // junctions' distorted pixels aside.
        let (y0, y1) = (
            p[0][1].min(p[p.len() - 1][1]),
            p[0][1].max(p[p.len() - 1][1]),
        );
        assert!(y0 <= 3.0 && y1 >= 11.0, "{p:?}");
    }

    #[test]
    fn cells_that_touch_at_a_point_have_no_interface() {
        // A rouleau's neighbours touching corner to corner: one skeleton
        // component, two cells, no contact.
        let rows = [
            "###########          ",
            "#.........#          ",
            "#.........#          ",
            "#.........#          ",
            "#.........#          ",
            "##################   ",
            "          #.......#  ",
            "          #.......#  ",
            "          #.......#  ",
            "          #########  ",
        ];
        let aggs = aggregates(&rows);
        assert_eq!(aggs.len(), 1);
        assert_eq!(aggs[0].cells.len(), 2);
        assert!(aggs[0].interfaces.is_empty());
    }
}
