//! Thinning of a binary mask to a one-pixel-wide skeleton, equal pixel for
//! pixel to scikit-image 0.26 `skimage.morphology.skeletonize` (2D default,
//! "Zhang" method). No crate does this (docs/design.md, "Dependencies"), so it is
//! written here.
//!
//! Method: scikit-image's `_fast_skeletonize` is a lookup-table thinning, not
//! textbook Zhang–Suen. Each foreground pixel's 8 neighbours give an index
//! NW·1 + N·2 + NE·4 + E·8 + SE·16 + S·32 + SW·64 + W·128 (N = row above),
//! outside the image counting as background. Passes alternate: pass 0
//! deletes pixels whose table value is 1 or 3, pass 1 those with 2 or 3;
//! each pass reads the state left by the previous pass (deletions within a
//! pass do not affect each other); the two passes repeat until a round
//! deletes nothing. [`LUT`] is a port of scikit-image's 256-entry table
//! (`skimage/morphology/_skeletonize_various_cy.pyx`, v0.26), checked against
//! the installed scikit-image on the committed masks in `fixtures/skeleton/`.
//!
//! Speed: only the current foreground pixels are visited (a shrinking list),
//! never whole-image passes, and the thinning works in the output mask
//! (no padded copy).

use crate::raster::Mask;

/// scikit-image's thinning table: 0 keep, 1 delete in pass 0, 2 delete in
/// pass 1, 3 delete in either.
pub(crate) const LUT: [u8; 256] = [
    0, 0, 0, 1, 0, 0, 1, 3, 0, 0, 3, 1, 1, 0, 1, 3, 0, 0, 0, 0, 0, 0, 0, 0, 2, 0, 2, 0, 3, 0, 3, 3,
    0, 0, 0, 0, 0, 0, 0, 0, 3, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 2, 0, 0, 0, 3, 0, 2, 2,
    0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
    2, 0, 0, 0, 0, 0, 0, 0, 2, 0, 0, 0, 2, 0, 0, 0, 3, 0, 0, 0, 0, 0, 0, 0, 3, 0, 0, 0, 3, 0, 2, 0,
    0, 0, 3, 1, 0, 0, 1, 3, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1,
    3, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 2, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
    2, 3, 1, 3, 0, 0, 1, 3, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
    2, 3, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 3, 3, 0, 1, 0, 0, 0, 0, 2, 2, 0, 0, 2, 0, 0, 0,
];

/// Neighbourhood index of the pixel at linear index `i`, not on the image's
/// edge (row stride `s`).
#[inline]
fn neighbourhood(buf: &[u8], i: usize, s: usize) -> usize {
    buf[i - s - 1] as usize
        + 2 * buf[i - s] as usize
        + 4 * buf[i - s + 1] as usize
        + 8 * buf[i + 1] as usize
        + 16 * buf[i + s + 1] as usize
        + 32 * buf[i + s] as usize
        + 64 * buf[i + s - 1] as usize
        + 128 * buf[i - 1] as usize
}

/// Neighbourhood index of any pixel, outside the image counting as background.
fn edge_neighbourhood(m: &Mask, i: usize) -> usize {
    let (x, y) = ((i % m.width) as i64, (i / m.width) as i64);
    [
        (-1, -1),
        (0, -1),
        (1, -1),
        (1, 0),
        (1, 1),
        (0, 1),
        (-1, 1),
        (-1, 0),
    ]
    .iter()
    .enumerate()
    .filter(|(_, &(dx, dy))| m.get(x + dx, y + dy))
    .map(|(k, _)| 1 << k)
    .sum()
}

/// Whether table value `v` deletes a pixel in pass `pass`.
fn deletes(v: u8, pass: u8) -> bool {
    v == 3 || (v == 1 && pass == 0) || (v == 2 && pass == 1)
}

/// The skeleton of `mask` (same size), as scikit-image's `skeletonize` gives it.
/// The thinning runs in the output mask itself: pixels off the image's edge
/// read their neighbours directly, the few on it through bounds checks.
pub fn skeletonize(mask: &Mask) -> Mask {
    let mut out = Mask::new(mask.width, mask.height);
    let alive = mask.foreground();
    for &i in &alive {
        out.data[i] = 1;
    }
    thin(&mut out, alive);
    out
}

/// [`skeletonize`] of a mask no longer needed, thinned in place (no
/// page-size allocation and clear), given the list of its foreground pixels
/// (each exactly once, in any order), as the component lists at hand hold
/// them: no scan of the page for them.
pub(crate) fn skeletonize_listed(mut mask: Mask, alive: Vec<usize>) -> Mask {
    debug_assert_eq!(alive.len(), mask.count());
    for &i in &alive {
        mask.data[i] = 1;
    }
    thin(&mut mask, alive);
    mask
}

/// Thin `out` (bytes 0 or 1), whose foreground pixels are `alive`. The
/// order of `alive` does not matter: each pass reads the state left by the
/// previous one, and a pass only clears the pixels it marked.
fn thin(out: &mut Mask, alive: Vec<usize>) {
    let (w, h) = (out.width, out.height);
    let on_edge = |i: usize| {
        let x = i % w;
        x == 0 || x == w - 1 || i < w || i + w >= w * h
    };
    let (mut edge, mut inner): (Vec<usize>, Vec<usize>) =
        alive.into_iter().partition(|&i| on_edge(i));
    let mut doomed: Vec<usize> = Vec::new();
    loop {
        let mut removed = false;
        for pass in 0..2u8 {
            doomed.clear();
            for &i in &inner {
                if deletes(LUT[neighbourhood(&out.data, i, w)], pass) {
                    doomed.push(i);
                }
            }
            for &i in &edge {
                if deletes(LUT[edge_neighbourhood(out, i)], pass) {
                    doomed.push(i);
                }
            }
            if !doomed.is_empty() {
                removed = true;
                for &i in &doomed {
                    out.data[i] = 0;
                }
                inner.retain(|&i| out.data[i] != 0);
                edge.retain(|&i| out.data[i] != 0);
            }
        }
        if !removed {
            break;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Obviously-correct reference: whole-image snapshot per pass, bounds
    /// checked neighbour reads, straight from the description of the method.
    fn skeletonize_reference(mask: &Mask) -> Mask {
        let mut cur = mask.clone();
        loop {
            let mut changed = false;
            for pass in 0..2 {
                let snap = cur.clone();
                for y in 0..mask.height as i64 {
                    for x in 0..mask.width as i64 {
                        if !snap.get(x, y) {
                            continue;
                        }
                        let n = [
                            (-1, -1, 1),
                            (0, -1, 2),
                            (1, -1, 4),
                            (1, 0, 8),
                            (1, 1, 16),
                            (0, 1, 32),
                            (-1, 1, 64),
                            (-1, 0, 128),
                        ];
                        let idx: usize = n
                            .iter()
                            .filter(|(dx, dy, _)| snap.get(x + dx, y + dy))
                            .map(|(_, _, w)| *w)
                            .sum();
                        let v = LUT[idx];
                        if v == 3 || (v == 1 && pass == 0) || (v == 2 && pass == 1) {
                            cur.set(x as usize, y as usize, false);
                            changed = true;
                        }
                    }
                }
            }
            if !changed {
                return cur;
            }
        }
    }

    #[test]
    fn fast_equals_reference_on_random_masks() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..200 {
            let w = rng.random_range(1..40);
            let h = rng.random_range(1..40);
            let p: f64 = rng.random_range(0.2..0.95);
            let mut m = Mask::new(w, h);
            for v in m.data.iter_mut() {
                *v = rng.random_bool(p) as u8;
            }
            assert_eq!(skeletonize(&m), skeletonize_reference(&m));
        }
    }

    #[test]
    fn in_place_equals_reference_on_random_masks() {
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        for _ in 0..200 {
            let w = rng.random_range(1..40);
            let h = rng.random_range(1..40);
            let p: f64 = rng.random_range(0.2..0.95);
            let mut m = Mask::new(w, h);
            for v in m.data.iter_mut() {
                // Any non-zero byte counts as foreground.
                if rng.random_bool(p) {
                    *v = [1, 2, 0x80, 0xff][rng.random_range(0..4)];
                }
            }
            // The reference keeps the bytes it does not clear; the in-place
            // thinning writes 1, as `skeletonize` does.
            let mut want = skeletonize_reference(&m);
            want.data.iter_mut().for_each(|v| *v = (*v != 0) as u8);
            assert_eq!(skeletonize(&m), want);
            let mut alive = m.foreground();
            // Any order of the list: reversed, then rotated.
            alive.reverse();
            let k = rng.random_range(0..=alive.len());
            alive.rotate_left(k);
            assert_eq!(skeletonize_listed(m.clone(), alive), want);
            let alive = m.foreground();
            assert_eq!(skeletonize_listed(m, alive), want);
        }
    }

    #[test]
    fn a_filled_rectangle_thins_to_a_line_and_a_line_stays() {
        let mut m = Mask::new(20, 9);
        for y in 2..7 {
            for x in 2..18 {
                m.set(x, y, true);
            }
        }
        let s = skeletonize(&m);
        // One pixel wide: no 2x2 block of foreground remains.
        for y in 0..8 {
            for x in 0..19 {
                let block = [(x, y), (x + 1, y), (x, y + 1), (x + 1, y + 1)]
                    .iter()
                    .all(|&(a, b)| s.get(a as i64, b as i64));
                assert!(!block);
            }
        }
        assert!(s.count() >= 10);
        assert_eq!(skeletonize(&s), s);
    }
}
