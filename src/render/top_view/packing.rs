//! Dense random packing of rigid objects (clusters, rouleaux, pairs, single
//! cells) in a rectangle, for fields up to the paper's ≈ 2.9 × 10⁴ cells/mm².
//!
//! Random sequential addition jams near 55 % cover for discs, far below a
//! sedimented bottom "almost fully covered"; so every object is dropped at
//! a random place at once and the overlaps are then relaxed away, as in
//! soft-disc jamming (O'Hern et al., Phys. Rev. E 68, 011306, 2003), which
//! reaches ≈ 84 % for discs. [`pack`] grows the objects from 40 % of their
//! size to full size in steps, relaxing after each (compression in the
//! manner of Lubachevsky and Stillinger, J. Stat. Phys. 60, 561, 1990), so
//! each relaxation starts nearly resolved. Each object is covered by discs (one per round
//! cell, a chain along the long axis of an elongated one), inflated by half
//! the clearance the objects must keep. Each sweep pushes every pair of
//! overlapping discs of two objects apart along their centre line, by their
//! overlap shared in inverse proportion to the objects' cell counts, the
//! step of an object capped at `max_step_um`; centres stay in the domain.
//! Sweeps stop when no overlap exceeds `tolerance_um` or after
//! `max_sweeps`. Objects still overlapping are reported: the caller drops
//! them after checking the exact outlines. Deterministic: fixed sweep
//! order, no randomness after the start positions.

/// A covering disc of an object, in the object's frame (µm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Probe {
    /// Centre relative to the object's origin (µm).
    pub(crate) offset_um: [f64; 2],
    /// Radius, clearance included (µm).
    pub(crate) radius_um: f64,
}

/// Settings of the relaxation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PackSettings {
    /// Domain [xmin, ymin, xmax, ymax] the objects' origins stay in (µm).
    pub(crate) domain_um: [f64; 4],
    /// Largest move of an object per sweep (µm).
    pub(crate) max_step_um: f64,
    /// Overlap accepted as resolved (µm).
    pub(crate) tolerance_um: f64,
    /// Sweep limit.
    pub(crate) max_sweeps: usize,
}

/// Relax the objects' positions (`positions`, updated in place) until
/// their probes no longer overlap. `probes[i]` and `weights[i]` belong to
/// object i. Returns the largest overlap left per object.
pub(crate) fn relax(
    positions: &mut [[f64; 2]],
    probes: &[Vec<Probe>],
    weights: &[f64],
    s: &PackSettings,
) -> Vec<f64> {
    let n = positions.len();
    let rmax = probes
        .iter()
        .flatten()
        .map(|p| p.radius_um)
        .fold(0.0f64, f64::max);
    let cell = (2.0 * rmax).max(1.0);
    let [x0, y0, x1, y1] = s.domain_um;
    let nx = (((x1 - x0) / cell).ceil() as usize).max(1) + 1;
    let ny = (((y1 - y0) / cell).ceil() as usize).max(1) + 1;
    let mut worst = vec![0.0; n];
    let mut grid: Vec<Vec<(usize, [f64; 2], f64)>> = vec![Vec::new(); nx * ny];
    let mut moves = vec![[0.0f64; 2]; n];
    for _ in 0..s.max_sweeps {
        for g in grid.iter_mut() {
            g.clear();
        }
        for (i, pr) in probes.iter().enumerate() {
            for p in pr {
                let c = [
                    positions[i][0] + p.offset_um[0],
                    positions[i][1] + p.offset_um[1],
                ];
                let gx = (((c[0] - x0) / cell).floor().max(0.0) as usize).min(nx - 1);
                let gy = (((c[1] - y0) / cell).floor().max(0.0) as usize).min(ny - 1);
                grid[gy * nx + gx].push((i, c, p.radius_um));
            }
        }
        moves.iter_mut().for_each(|m| *m = [0.0, 0.0]);
        worst.iter_mut().for_each(|w| *w = 0.0);
        let mut max_overlap = 0.0f64;
        for gy in 0..ny {
            for gx in 0..nx {
                let here = &grid[gy * nx + gx];
                for dy in 0..=1usize {
                    for dx in -1i64..=1 {
                        if dy == 0 && dx < 0 {
                            continue;
                        }
                        let (ox, oy) = (gx as i64 + dx, gy + dy);
                        if ox < 0 || ox as usize >= nx || oy >= ny {
                            continue;
                        }
                        let there = &grid[oy * nx + ox as usize];
                        let same = dy == 0 && dx == 0;
                        for (a, pa) in here.iter().enumerate() {
                            let start = if same { a + 1 } else { 0 };
                            for pb in &there[start..] {
                                if pa.0 == pb.0 {
                                    continue;
                                }
                                let d = [pb.1[0] - pa.1[0], pb.1[1] - pa.1[1]];
                                let reach = pa.2 + pb.2;
                                let d2 = d[0] * d[0] + d[1] * d[1];
                                if d2 >= reach * reach {
                                    continue;
                                }
                                let dist = d2.sqrt();
                                let ov = reach - dist;
                                max_overlap = max_overlap.max(ov);
                                worst[pa.0] = f64::max(worst[pa.0], ov);
                                worst[pb.0] = f64::max(worst[pb.0], ov);
                                // Coincident centres: push along a fixed, index-dependent direction.
                                let u = if dist > 1e-9 {
                                    [d[0] / dist, d[1] / dist]
                                } else {
                                    let t = (pa.0 * 7 + pb.0 * 13) as f64;
                                    [t.cos(), t.sin()]
                                };
                                let (wa, wb) = (weights[pa.0], weights[pb.0]);
                                let fa = wb / (wa + wb);
                                let fb = wa / (wa + wb);
                                moves[pa.0][0] -= ov * fa * u[0];
                                moves[pa.0][1] -= ov * fa * u[1];
                                moves[pb.0][0] += ov * fb * u[0];
                                moves[pb.0][1] += ov * fb * u[1];
                            }
                        }
                    }
                }
            }
        }
        if max_overlap <= s.tolerance_um {
            break;
        }
        for (p, m) in positions.iter_mut().zip(&moves) {
            let len = m[0].hypot(m[1]);
            let k = if len > s.max_step_um {
                s.max_step_um / len
            } else {
                1.0
            };
            p[0] = (p[0] + 0.6 * k * m[0]).clamp(x0, x1);
            p[1] = (p[1] + 0.6 * k * m[1]).clamp(y0, y1);
        }
    }
    worst
}

/// Grow the objects from 40 % of their size to full size in 12 steps,
/// relaxing after each ([`relax`], `s.max_sweeps` sweeps per step), then
/// relax at full size once more. Returns the largest overlap left per object.
pub(crate) fn pack(
    positions: &mut [[f64; 2]],
    probes: &[Vec<Probe>],
    weights: &[f64],
    s: &PackSettings,
) -> Vec<f64> {
    let steps = 12;
    for k in 0..steps {
        let f = 0.4 + 0.6 * k as f64 / steps as f64;
        let scaled: Vec<Vec<Probe>> = probes
            .iter()
            .map(|pr| {
                pr.iter()
                    .map(|p| Probe {
                        offset_um: [f * p.offset_um[0], f * p.offset_um[1]],
                        radius_um: f * p.radius_um,
                    })
                    .collect()
            })
            .collect();
        relax(positions, &scaled, weights, s);
    }
    relax(
        positions,
        probes,
        weights,
        &PackSettings {
            max_sweeps: 4 * s.max_sweeps,
            ..*s
        },
    )
}

/// Covering discs of an outline given relative to its object's origin:
/// one disc about the centroid for a round outline (long/short extent
/// below 1.3), else a chain along its principal axis, each disc as wide
/// as the farthest outline point from its nearest chain centre; radii
/// grown by `pad_um`. Every outline vertex is covered.
pub(crate) fn probes_of(outline: &[[f64; 2]], pad_um: f64) -> Vec<Probe> {
    let n = outline.len().max(1) as f64;
    let c = [
        outline.iter().map(|p| p[0]).sum::<f64>() / n,
        outline.iter().map(|p| p[1]).sum::<f64>() / n,
    ];
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for p in outline {
        let (x, y) = (p[0] - c[0], p[1] - c[1]);
        sxx += x * x;
        syy += y * y;
        sxy += x * y;
    }
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let (s, co) = angle.sin_cos();
    let (mut lo, mut hi, mut half) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
    for p in outline {
        let (x, y) = (p[0] - c[0], p[1] - c[1]);
        let u = co * x + s * y;
        let v = -s * x + co * y;
        lo = lo.min(u);
        hi = hi.max(u);
        half = half.max(v.abs());
    }
    let long = 0.5 * (hi - lo);
    if long < 1.3 * half {
        let r = outline
            .iter()
            .map(|p| (p[0] - c[0]).hypot(p[1] - c[1]))
            .fold(0.0f64, f64::max);
        return vec![Probe {
            offset_um: c,
            radius_um: r + pad_um,
        }];
    }
    let mid = 0.5 * (lo + hi);
    let reach = (long - half).max(0.0);
    let k = ((2.0 * reach / half).ceil() as usize).max(1);
    let centres: Vec<[f64; 2]> = (0..=k)
        .map(|i| {
            let u = mid - reach + 2.0 * reach * i as f64 / k as f64;
            [c[0] + co * u, c[1] + s * u]
        })
        .collect();
    // One radius for the chain: the farthest outline point from its nearest centre.
    let r = outline
        .iter()
        .map(|p| {
            centres
                .iter()
                .map(|q| (p[0] - q[0]).hypot(p[1] - q[1]))
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0f64, f64::max);
    centres
        .into_iter()
        .map(|offset_um| Probe {
            offset_um,
            radius_um: r + pad_um,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn discs_relax_to_no_overlap() {
        // 60 discs of radius 1 dropped into a 20 × 20 box (47 % cover).
        let mut pos: Vec<[f64; 2]> = (0..60)
            .map(|i| {
                let t = i as f64 * 2.399;
                [
                    10.0 + 0.1 * i as f64 * t.cos(),
                    10.0 + 0.1 * i as f64 * t.sin(),
                ]
            })
            .collect();
        let probes = vec![
            vec![Probe {
                offset_um: [0.0, 0.0],
                radius_um: 1.0
            }];
            60
        ];
        let s = PackSettings {
            domain_um: [1.0, 1.0, 19.0, 19.0],
            max_step_um: 0.5,
            tolerance_um: 1e-3,
            max_sweeps: 2000,
        };
        let worst = relax(&mut pos, &probes, &vec![1.0; 60], &s);
        assert!(worst.iter().all(|&w| w <= 2e-3), "{worst:?}");
        for i in 0..60 {
            for j in i + 1..60 {
                let d = (pos[i][0] - pos[j][0]).hypot(pos[i][1] - pos[j][1]);
                assert!(d >= 2.0 - 2e-3, "{i} {j} {d}");
            }
        }
    }

    #[test]
    fn elongated_outline_gets_a_chain_that_covers_it() {
        let o: Vec<[f64; 2]> = (0..200)
            .map(|i| {
                let t = 2.0 * std::f64::consts::PI * i as f64 / 200.0;
                [4.0 * t.cos(), 1.2 * t.sin()]
            })
            .collect();
        let p = probes_of(&o, 0.0);
        assert!(p.len() >= 3);
        for q in &o {
            let covered = p.iter().any(|d| {
                (q[0] - d.offset_um[0]).hypot(q[1] - d.offset_um[1]) <= d.radius_um + 1e-9
            });
            assert!(covered, "{q:?}");
        }
    }
}
