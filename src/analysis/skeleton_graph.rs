//! The skeleton as a graph: nodes (end points and junctions) joined by
//! branches (ordered pixel chains), and spur pruning by length.
//!
//! A skeleton pixel with exactly two 8-neighbours lies on a branch; every
//! other pixel is a node pixel: end points have one neighbour, junction
//! pixels three or more (adjacent junction pixels form one junction node).
//! Because branch pixels have two neighbours, tracing them is unambiguous.
//! Closed curves without any node (a lone cell's outline) get one anchor
//! node. Nodes left with exactly two branch ends (the "junctions" of a
//! digital staircase, or what a pruned spur leaves) are dissolved so each
//! branch runs from a real end point or junction to another.

use crate::raster::{Mask, NEIGHBOURS_8};

/// A node: end point, junction, or loop anchor.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Node {
    /// Linear indices of the node's pixels.
    pub(crate) pixels: Vec<usize>,
    /// Mean position of its pixels, [x, y] in pixels.
    pub(crate) centre: [f64; 2],
}

/// A branch between two nodes (the same node for a loop).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Branch {
    /// Pixels strictly between the end nodes, ordered from `ends[0]` to `ends[1]`.
    pub(crate) pixels: Vec<usize>,
    /// Node indices at the two ends.
    pub(crate) ends: [usize; 2],
}

/// Nodes and branches of a skeleton.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SkeletonGraph {
    /// Image width (for decoding linear indices).
    pub(crate) width: usize,
    /// Nodes; some may be unused after pruning (no branch ends there).
    pub(crate) nodes: Vec<Node>,
    /// Branches.
    pub(crate) branches: Vec<Branch>,
}

const NONE: u32 = u32::MAX;

impl SkeletonGraph {
    /// Build the graph of a one-pixel-wide skeleton.
    pub(crate) fn build(skel: &Mask) -> Self {
        let width = skel.width;
        let px = SkeletonPixels::of(skel);
        let n_px = px.list.len();
        let degree: Vec<u8> = (0..n_px).map(|k| px.neighbours(k).count() as u8).collect();
        let mut node_of = vec![NONE; n_px];
        let mut nodes: Vec<Node> = Vec::new();
        for k in 0..n_px {
            if degree[k] == 2 || node_of[k] != NONE {
                continue;
            }
            let id = nodes.len() as u32;
            let mut members = vec![k];
            node_of[k] = id;
            if degree[k] >= 3 {
                let mut m = 0;
                while m < members.len() {
                    for j in px.neighbours(members[m]) {
                        if degree[j] >= 3 && node_of[j] == NONE {
                            node_of[j] = id;
                            members.push(j);
                        }
                    }
                    m += 1;
                }
            }
            // Positions sort as the pixels do.
            members.sort_unstable();
            let members: Vec<usize> = members.iter().map(|&k| px.list[k]).collect();
            nodes.push(Node {
                centre: centre_of(&members, width),
                pixels: members,
            });
        }
        let mut g = SkeletonGraph {
            width,
            nodes,
            branches: Vec::new(),
        };
        let mut visited = vec![false; n_px];
        for n in 0..g.nodes.len() {
            for i in 0..g.nodes[n].pixels.len() {
                let p = px.position(g.nodes[n].pixels[i]);
                for q in px.neighbours(p) {
                    let m = node_of[q];
                    if m == NONE {
                        if !visited[q] {
                            g.branches.push(trace(n, q, &mut visited, &node_of, &px));
                        }
                    } else if m as usize > n
                        && (degree[p] <= 1 || degree[q] <= 1)
                        && !g.branches.iter().any(|b| b.ends == [n, m as usize])
                    {
                        g.branches.push(Branch {
                            pixels: Vec::new(),
                            ends: [n, m as usize],
                        });
                    }
                }
            }
        }
        // Closed curves without nodes: anchor each at its first pixel.
        for k in 0..n_px {
            if degree[k] != 2 || visited[k] || node_of[k] != NONE {
                continue;
            }
            let id = g.nodes.len();
            node_of[k] = id as u32;
            visited[k] = true;
            g.nodes.push(Node {
                pixels: vec![px.list[k]],
                centre: centre_of(&[px.list[k]], width),
            });
            if let Some(q) = px.neighbours(k).find(|&q| !visited[q]) {
                g.branches.push(trace(id, q, &mut visited, &node_of, &px));
            }
        }
        g.drop_tiny_loops();
        g.dissolve_degree_two();
        g
    }

    /// Tiny self-loops are artefacts of thick junction clusters (they enclose nothing).
    fn drop_tiny_loops(&mut self) {
        let nodes = &self.nodes;
        self.branches.retain(|b| {
            !(b.ends[0] == b.ends[1] && b.pixels.len() <= 3 && nodes[b.ends[0]].pixels.len() > 1)
        });
    }

    /// Number of branch ends at each node (a loop counts twice).
    pub(crate) fn degrees(&self) -> Vec<usize> {
        let mut d = vec![0; self.nodes.len()];
        for b in &self.branches {
            d[b.ends[0]] += 1;
            d[b.ends[1]] += 1;
        }
        d
    }

    /// The branch as a polyline in pixel coordinates [x, y], end node centres included.
    pub(crate) fn polyline(&self, b: &Branch) -> Vec<[f64; 2]> {
        let mut out = Vec::with_capacity(b.pixels.len() + 2);
        out.push(self.nodes[b.ends[0]].centre);
        out.extend(
            b.pixels
                .iter()
                .map(|&i| [(i % self.width) as f64, (i / self.width) as f64]),
        );
        out.push(self.nodes[b.ends[1]].centre);
        out
    }

    /// Arclength of a branch in pixels.
    pub(crate) fn length_px(&self, b: &Branch) -> f64 {
        crate::measure::contact_zone::polyline_length(&self.polyline(b))
    }

    /// Remove spurs (branches from an end point to a junction) shorter than
    /// `min_len_px`, repeatedly (up to `rounds` times), dissolving the
    /// nodes they leave behind. Returns the pixels removed.
    pub(crate) fn prune_spurs(&mut self, min_len_px: f64, rounds: usize) -> Vec<usize> {
        let mut removed = Vec::new();
        for _ in 0..rounds {
            let deg = self.degrees();
            let mut keep = Vec::with_capacity(self.branches.len());
            let mut changed = false;
            for b in std::mem::take(&mut self.branches) {
                let (d0, d1) = (deg[b.ends[0]], deg[b.ends[1]]);
                let spur_end = match (d0, d1) {
                    (1, d) if d >= 3 => Some(b.ends[0]),
                    (d, 1) if d >= 3 => Some(b.ends[1]),
                    _ => None,
                };
                match spur_end {
                    Some(end) if self.length_px(&b) < min_len_px => {
                        removed.extend_from_slice(&b.pixels);
                        removed.extend(std::mem::take(&mut self.nodes[end].pixels));
                        changed = true;
                    }
                    _ => keep.push(b),
                }
            }
            self.branches = keep;
            if !changed {
                break;
            }
            self.dissolve_degree_two();
        }
        removed
    }

    /// Merge the two branches meeting at every node of degree two.
    fn dissolve_degree_two(&mut self) {
        loop {
            let deg = self.degrees();
            let found = (0..self.nodes.len()).find_map(|n| {
                if deg[n] != 2 {
                    return None;
                }
                let at: Vec<usize> = (0..self.branches.len())
                    .filter(|&k| self.branches[k].ends.contains(&n))
                    .collect();
                (at.len() == 2).then(|| (n, at[0], at[1]))
            });
            let Some((n, a, b)) = found else { return };
            let mut first = self.branches[a].clone();
            let mut second = self.branches[b].clone();
            if first.ends[1] != n {
                first.pixels.reverse();
                first.ends.swap(0, 1);
            }
            if second.ends[0] != n {
                second.pixels.reverse();
                second.ends.swap(0, 1);
            }
            let mut pixels = first.pixels;
            let last = pixels.last().copied().unwrap_or(
                self.nodes[first.ends[0]]
                    .pixels
                    .first()
                    .copied()
                    .unwrap_or(0),
            );
            pixels.extend(order_greedy(&self.nodes[n].pixels, last, self.width));
            pixels.extend(second.pixels);
            let merged = Branch {
                pixels,
                ends: [first.ends[0], second.ends[1]],
            };
            self.nodes[n].pixels.clear();
            let (hi, lo) = (a.max(b), a.min(b));
            self.branches.remove(hi);
            self.branches[lo] = merged;
        }
    }
}

/// The skeleton's pixels in raster order, addressed by position in that
/// list: the per-pixel state of [`SkeletonGraph::build`] is then held in
/// vectors of the skeleton's size (a few thousand), not of the image's.
struct SkeletonPixels<'a> {
    skel: &'a Mask,
    list: Vec<usize>,
}

impl<'a> SkeletonPixels<'a> {
    fn of(skel: &'a Mask) -> Self {
        SkeletonPixels {
            skel,
            list: skel.foreground(),
        }
    }

    /// Position of skeleton pixel `i` (linear index).
    fn position(&self, i: usize) -> usize {
        self.list.binary_search(&i).unwrap_or(usize::MAX)
    }

    /// Positions of the skeleton 8-neighbours of the pixel at position `k`,
    /// in [`NEIGHBOURS_8`] order.
    fn neighbours(&self, k: usize) -> impl Iterator<Item = usize> + '_ {
        let (w, h) = (self.skel.width as i64, self.skel.height as i64);
        let i = self.list[k];
        let (x, y) = ((i % self.skel.width) as i64, (i / self.skel.width) as i64);
        NEIGHBOURS_8.iter().filter_map(move |&(dx, dy)| {
            let (nx, ny) = (x + dx, y + dy);
            let j = (ny * w + nx) as usize;
            (nx >= 0 && ny >= 0 && nx < w && ny < h && self.skel.data[j] != 0)
                .then(|| self.position(j))
        })
    }
}

/// Follow branch pixels from position `start` (a neighbour of node `from`) to the next node.
fn trace(
    from: usize,
    start: usize,
    visited: &mut [bool],
    node_of: &[u32],
    px: &SkeletonPixels,
) -> Branch {
    let mut path = vec![px.list[start]];
    visited[start] = true;
    let mut cur = start;
    loop {
        if let Some(next) = px
            .neighbours(cur)
            .find(|&q| node_of[q] == NONE && !visited[q])
        {
            visited[next] = true;
            path.push(px.list[next]);
            cur = next;
            continue;
        }
        let mut ends = px
            .neighbours(cur)
            .filter(|&q| node_of[q] != NONE)
            .map(|q| node_of[q] as usize);
        let first = ends.next();
        let other = std::iter::once(first)
            .flatten()
            .chain(ends)
            .find(|&m| m != from);
        let end = other.or(first).unwrap_or(from);
        return Branch {
            pixels: path,
            ends: [from, end],
        };
    }
}

/// Order pixels by repeatedly stepping to the nearest remaining one, starting near `from`.
fn order_greedy(pixels: &[usize], from: usize, width: usize) -> Vec<usize> {
    let xy = |i: usize| ((i % width) as f64, (i / width) as f64);
    let mut rest = pixels.to_vec();
    let mut out = Vec::with_capacity(rest.len());
    let mut cur = xy(from);
    while !rest.is_empty() {
        let k = (0..rest.len())
            .min_by(|&a, &b| {
                let (pa, pb) = (xy(rest[a]), xy(rest[b]));
                let da = (pa.0 - cur.0).powi(2) + (pa.1 - cur.1).powi(2);
                let db = (pb.0 - cur.0).powi(2) + (pb.1 - cur.1).powi(2);
                da.total_cmp(&db)
            })
            .unwrap_or(0);
        let p = rest.swap_remove(k);
        cur = xy(p);
        out.push(p);
    }
    out
}

fn centre_of(pixels: &[usize], width: usize) -> [f64; 2] {
    let n = pixels.len().max(1) as f64;
    let (sx, sy) = pixels.iter().fold((0.0, 0.0), |(a, b), &i| {
        (a + (i % width) as f64, b + (i / width) as f64)
    });
    [sx / n, sy / n]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The original build, over whole-image tables.
    fn build_reference(skel: &Mask) -> SkeletonGraph {
        let (w, h) = (skel.width as i64, skel.height as i64);
        let width = skel.width;
        let neighbours = |i: usize| {
            let (x, y) = ((i % width) as i64, (i / width) as i64);
            NEIGHBOURS_8.iter().filter_map(move |&(dx, dy)| {
                let (nx, ny) = (x + dx, y + dy);
                (nx >= 0 && ny >= 0 && nx < w && ny < h).then(|| (ny * w + nx) as usize)
            })
        };
        let pixels = skel.foreground();
        let mut degree = vec![0u8; skel.data.len()];
        for &i in &pixels {
            degree[i] = neighbours(i).filter(|&j| skel.data[j] != 0).count() as u8;
        }
        let mut node_of = vec![NONE; skel.data.len()];
        let mut nodes: Vec<Node> = Vec::new();
        for &i in &pixels {
            if degree[i] == 2 || node_of[i] != NONE {
                continue;
            }
            let id = nodes.len() as u32;
            let mut members = vec![i];
            node_of[i] = id;
            if degree[i] >= 3 {
                let mut k = 0;
                while k < members.len() {
                    let p = members[k];
                    for j in neighbours(p) {
                        if skel.data[j] != 0 && degree[j] >= 3 && node_of[j] == NONE {
                            node_of[j] = id;
                            members.push(j);
                        }
                    }
                    k += 1;
                }
            }
            members.sort_unstable();
            nodes.push(Node {
                centre: centre_of(&members, width),
                pixels: members,
            });
        }
        let mut g = SkeletonGraph {
            width,
            nodes,
            branches: Vec::new(),
        };
        let mut visited = vec![false; skel.data.len()];
        let on = |j: usize| skel.data[j] != 0;
        for n in 0..g.nodes.len() {
            for p in g.nodes[n].pixels.clone() {
                for q in neighbours(p) {
                    if !on(q) {
                        continue;
                    }
                    let m = node_of[q];
                    if m == NONE {
                        if !visited[q] {
                            let b = trace_reference(n, q, &mut visited, &node_of, &neighbours, &on);
                            g.branches.push(b);
                        }
                    } else if m as usize > n
                        && (degree[p] <= 1 || degree[q] <= 1)
                        && !g.branches.iter().any(|b| b.ends == [n, m as usize])
                    {
                        g.branches.push(Branch {
                            pixels: Vec::new(),
                            ends: [n, m as usize],
                        });
                    }
                }
            }
        }
        // Closed curves without nodes: anchor each at its first pixel.
        for &i in &pixels {
            if degree[i] != 2 || visited[i] || node_of[i] != NONE {
                continue;
            }
            let id = g.nodes.len();
            node_of[i] = id as u32;
            visited[i] = true;
            g.nodes.push(Node {
                pixels: vec![i],
                centre: centre_of(&[i], width),
            });
            if let Some(q) = neighbours(i).find(|&q| on(q) && !visited[q]) {
                let b = trace_reference(id, q, &mut visited, &node_of, &neighbours, &on);
                g.branches.push(b);
            }
        }
        // Tiny self-loops are artefacts of thick junction clusters (they enclose nothing).
        let tiny: Vec<bool> = g
            .branches
            .iter()
            .map(|b| {
                b.ends[0] == b.ends[1] && b.pixels.len() <= 3 && g.nodes[b.ends[0]].pixels.len() > 1
            })
            .collect();
        let mut k = 0;
        g.branches.retain(|_| {
            k += 1;
            !tiny[k - 1]
        });
        g.dissolve_degree_two();
        g
    }

    /// The original trace, over whole-image tables: follow branch pixels from `start` (a neighbour of node `from`) to the next node.
    fn trace_reference<I: Iterator<Item = usize>>(
        from: usize,
        start: usize,
        visited: &mut [bool],
        node_of: &[u32],
        neighbours: &impl Fn(usize) -> I,
        on: &impl Fn(usize) -> bool,
    ) -> Branch {
        let mut path = vec![start];
        visited[start] = true;
        let mut cur = start;
        loop {
            if let Some(next) =
                neighbours(cur).find(|&q| on(q) && node_of[q] == NONE && !visited[q])
            {
                visited[next] = true;
                path.push(next);
                cur = next;
                continue;
            }
            let mut ends = neighbours(cur)
                .filter(|&q| on(q) && node_of[q] != NONE)
                .map(|q| node_of[q] as usize);
            let first = ends.next();
            let other = std::iter::once(first)
                .flatten()
                .chain(ends)
                .find(|&m| m != from);
            let end = other.or(first).unwrap_or(from);
            return Branch {
                pixels: path,
                ends: [from, end],
            };
        }
    }

    #[test]
    fn build_equals_the_reference_on_random_skeletons() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(31);
        let (mut branches, mut loops) = (0, 0);
        for _ in 0..300 {
            let (w, h) = (rng.random_range(1..45), rng.random_range(1..45));
            let p: f64 = rng.random_range(0.2..0.9);
            let mut m = Mask::new(w, h);
            for v in m.data.iter_mut() {
                *v = rng.random_bool(p) as u8;
            }
            // Thinned masks (as the pipeline builds from), and raw ones for
            // thick junction clusters and isolated pixels.
            for skel in [crate::analysis::skeleton::skeletonize(&m), m.clone()] {
                let g = SkeletonGraph::build(&skel);
                assert_eq!(g, build_reference(&skel));
                branches += g.branches.len();
                loops += g.branches.iter().filter(|b| b.ends[0] == b.ends[1]).count();
            }
        }
        assert!(branches > 3_000 && loops > 100, "{branches} {loops}");
    }

    fn mask_from(rows: &[&str]) -> Mask {
        let mut m = Mask::new(rows[0].len(), rows.len());
        for (y, r) in rows.iter().enumerate() {
            for (x, c) in r.chars().enumerate() {
                m.set(x, y, c == '#');
            }
        }
        m
    }

    #[test]
    fn theta_shape_has_two_junctions_and_three_branches() {
        let m = crate::analysis::skeleton::skeletonize(&mask_from(&[
            "............",
            ".##########.",
            ".#........#.",
            ".#........#.",
            ".##########.",
            ".#........#.",
            ".#........#.",
            ".##########.",
            "............",
        ]));
        let g = SkeletonGraph::build(&m);
        let deg = g.degrees();
        assert_eq!(g.branches.len(), 3, "{:?}", g.branches);
        assert_eq!(deg.iter().filter(|&&d| d == 3).count(), 2);
        // Every branch pixel is a skeleton pixel, and no pixel is in two branches.
        let mut seen = vec![false; m.data.len()];
        for b in &g.branches {
            for &p in &b.pixels {
                assert!(m.data[p] != 0 && !seen[p]);
                seen[p] = true;
            }
        }
    }

    #[test]
    fn a_loop_is_one_branch_and_spurs_are_pruned() {
        let m = crate::analysis::skeleton::skeletonize(&mask_from(&[
            "............",
            "..######....",
            "..#....#....",
            "..#....#####",
            "..#....#....",
            "..######....",
            "............",
        ]));
        let mut g = SkeletonGraph::build(&m);
        assert_eq!(g.branches.len(), 2, "{:?}", g.branches);
        let removed = g.prune_spurs(6.0, 2);
        assert!(!removed.is_empty() && removed.len() <= 5, "{removed:?}");
        assert_eq!(g.branches.len(), 1);
        let b = &g.branches[0];
        assert_eq!(b.ends[0], b.ends[1]);
        let ring = b.pixels.len() + g.nodes[b.ends[0]].pixels.len();
        assert_eq!(
            ring + removed.len(),
            m.count(),
            "ring {ring}, skeleton {}",
            m.count()
        );
    }

    #[test]
    fn an_open_line_runs_end_to_end_in_order() {
        let m = mask_from(&["#....", ".#...", "..##.", "....#"]);
        let g = SkeletonGraph::build(&m);
        assert_eq!(g.branches.len(), 1);
        let p = g.polyline(&g.branches[0]);
        assert_eq!(p.len(), 5);
        for w in p.windows(2) {
            assert!((w[1][0] - w[0][0]).abs() <= 1.0 && (w[1][1] - w[0][1]).abs() <= 1.0);
        }
    }
}
