//! Marker-controlled watershed by priority flooding (Meyer, Signal
//! Processing 38, 113, 1994): unlabelled pixels are taken lowest level
//! first from the labelled ones, each getting the label of the neighbour
//! it was reached from, 4-connected. On the smoothed page, with the cells'
//! insides and the background as markers, the labels meet on the crests of
//! the membranes: two cells sharing a line split on it, and a cell's label
//! ends at its membrane's centre line. Ties are broken first in, first
//! out, so the result is fixed by the input alone. Written here because
//! `imageproc` has no marker watershed.

/// Flood every 0 in `labels` (row-major, `width` wide) from the non-zero
/// labels, by increasing `level` (a bucket index below `n_levels`);
/// pixels labelled `wall` neither flood nor are flooded. Pixels no label
/// can reach stay 0. A hierarchical queue (one first-in first-out bucket
/// per level): a pixel reached from a higher level than its own waits at
/// that level, so floods spread over a plateau in the order they reach it.
pub(crate) fn flood(
    labels: &mut [u32],
    level: &[u32],
    n_levels: usize,
    width: usize,
    wall: Option<u32>,
) {
    let n = labels.len();
    if n == 0 || width == 0 {
        return;
    }
    let height = n / width;
    let mut buckets: Vec<Vec<(u32, u32)>> = vec![Vec::new(); n_levels.max(1)];
    let top = n_levels.max(1) - 1;
    let neighbours = |i: usize| {
        let (x, y) = (i % width, i / width);
        [
            (x + 1 < width).then(|| i + 1),
            (y + 1 < height).then(|| i + width),
            (x > 0).then(|| i - 1),
            (y > 0).then(|| i - width),
        ]
    };
    let source = |l: u32| l != 0 && Some(l) != wall;
    for i in 0..n {
        if labels[i] != 0 {
            continue;
        }
        if let Some(j) = neighbours(i)
            .into_iter()
            .flatten()
            .find(|&j| source(labels[j]))
        {
            buckets[(level[i] as usize).min(top)].push((i as u32, labels[j]));
        }
    }
    for cur in 0..=top {
        let mut k = 0;
        while k < buckets[cur].len() {
            let (i, lab) = buckets[cur][k];
            k += 1;
            let i = i as usize;
            if labels[i] != 0 {
                continue;
            }
            labels[i] = lab;
            for j in neighbours(i).into_iter().flatten() {
                if labels[j] == 0 {
                    let l = (level[j] as usize).clamp(cur, top);
                    buckets[l].push((j as u32, lab));
                }
            }
        }
        buckets[cur] = Vec::new();
    }
}

/// Levels of `v` quantised to `n` buckets between its smallest and largest value.
pub(crate) fn quantise(v: &[f32], n: usize) -> Vec<u32> {
    let (lo, hi) = v
        .iter()
        .filter(|x| x.is_finite())
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    if !(hi > lo) {
        return vec![0; v.len()];
    }
    let scale = (n - 1) as f32 / (hi - lo);
    v.iter()
        .map(|&x| {
            if x.is_finite() {
                (((x - lo) * scale).round() as u32).min(n as u32 - 1)
            } else {
                0
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantise_keeps_the_order() {
        let v = [-3.5f32, 0.0, 1.0, 2.0, 7.5];
        let q = quantise(&v, 1024);
        assert_eq!(q[0], 0);
        assert_eq!(q[4], 1023);
        assert!(q.windows(2).all(|w| w[0] < w[1]));
    }

    #[test]
    fn two_basins_split_on_the_ridge() {
        // A bright vertical ridge at x = 6 between two dark basins seeded at x = 1 and x = 11.
        let (w, h) = (13, 5);
        let level: Vec<u32> = (0..w * h)
            .map(|i| 10 - ((i % w) as i32 - 6).unsigned_abs())
            .collect();
        let mut labels = vec![0u32; w * h];
        labels[2 * w + 1] = 1;
        labels[2 * w + 11] = 2;
        flood(&mut labels, &level, 11, w, None);
        for y in 0..h {
            for x in 0..w {
                let l = labels[y * w + x];
                if x < 6 {
                    assert_eq!(l, 1);
                } else if x > 6 {
                    assert_eq!(l, 2);
                } else {
                    assert!(l == 1 || l == 2);
                }
            }
        }
    }
}
