//! Clean-up of the thresholded mask before thinning: drop specks (noise
//! and small debris: 8-connected components below a pixel count) and fill
//! small holes (enclosed background below a pixel count, which would
//! otherwise become tiny skeleton loops). Cell interiors are far larger than
//! the hole limit and are kept.

use super::components::{components_8, LocalComplement, OUTSIDE, WALL};
use crate::raster::Mask;

/// Remove 8-connected foreground components with fewer than `min_px` pixels.
/// Returns the components kept.
pub(crate) fn remove_small_components(mask: &mut Mask, min_px: usize) -> Vec<Vec<usize>> {
    let mut kept = Vec::new();
    for comp in components_8(mask) {
        if comp.len() < min_px {
            for &i in &comp {
                mask.data[i] = 0;
            }
        } else {
            kept.push(comp);
        }
    }
    kept
}

/// Fill the holes of each component in `comps` that hold at most `max_px` pixels.
pub(crate) fn fill_small_holes(mask: &mut Mask, comps: &[Vec<usize>], max_px: usize) {
    for comp in comps {
        fill_holes_of(mask, comp, max_px, |_| {});
    }
}

/// [`fill_small_holes`], the filled pixels added to their component's list,
/// so that `comps` ends as [`components_8`] of the filled mask would give it
/// (each list sorted; the lists' order is kept, as a hole pixel never comes
/// before its enclosing component's first pixel). That holds when every
/// component holds more than `max_px` pixels: a hole's pixels are then all
/// background (a component inside a hole would be no larger than the hole),
/// and a filled hole touches no other component (its pixels' 8 neighbours
/// are its own or its component's). Returns false, with `mask` and `comps`
/// untouched, when some component is not larger than `max_px`.
pub(crate) fn fill_small_holes_listed(
    mask: &mut Mask,
    comps: &mut [Vec<usize>],
    max_px: usize,
) -> bool {
    if comps.iter().any(|c| c.len() <= max_px) {
        return false;
    }
    for comp in comps.iter_mut() {
        let mut filled = Vec::new();
        fill_holes_of(mask, comp, max_px, |i| filled.push(i));
        if !filled.is_empty() {
            comp.extend(filled);
            comp.sort_unstable();
        }
    }
    true
}

/// Fill the holes of one component up to `max_px` pixels, passing each
/// filled pixel's index to `on_fill`.
fn fill_holes_of(mask: &mut Mask, comp: &[usize], max_px: usize, mut on_fill: impl FnMut(usize)) {
    let lc = LocalComplement::new(comp, mask.width);
    for label in 2..lc.n_labels() as u32 {
        if lc.areas[label as usize] > max_px || label == OUTSIDE || label == WALL {
            continue;
        }
        for (x, y) in lc.pixels_of(label) {
            if x >= 0 && y >= 0 && (x as usize) < mask.width && (y as usize) < mask.height {
                let i = y as usize * mask.width + x as usize;
                if mask.data[i] == 0 {
                    on_fill(i);
                }
                mask.data[i] = 1;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specks_go_small_holes_fill_big_holes_stay() {
        let mut m = Mask::new(30, 20);
        m.set(1, 1, true); // speck
                           // Ring with a 1-pixel hole.
        for (x, y) in [
            (4, 4),
            (5, 4),
            (6, 4),
            (4, 5),
            (6, 5),
            (4, 6),
            (5, 6),
            (6, 6),
        ] {
            m.set(x, y, true);
        }
        // Ring with a 6x6 hole.
        for x in 10..18 {
            m.set(x, 10, true);
            m.set(x, 17, true);
        }
        for y in 10..18 {
            m.set(10, y, true);
            m.set(17, y, true);
        }
        let comps = remove_small_components(&mut m, 3);
        assert_eq!(comps.len(), 2);
        assert!(!m.get(1, 1));
        fill_small_holes(&mut m, &comps, 4);
        assert!(m.get(5, 5));
        assert!(!m.get(13, 13));
    }

    #[test]
    fn listed_fill_equals_fill_then_components() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(29);
        let mut listed_runs = 0;
        for _ in 0..400 {
            let (w, h) = (rng.random_range(1..40), rng.random_range(1..30));
            let p: f64 = rng.random_range(0.3..0.8);
            let mut m = Mask::new(w, h);
            for v in m.data.iter_mut() {
                *v = rng.random_bool(p) as u8;
            }
            let (min_px, max_px) = (rng.random_range(1..12), rng.random_range(0..8));
            let mut comps = remove_small_components(&mut m, min_px);
            let mut want = m.clone();
            fill_small_holes(&mut want, &comps, max_px);
            let before = m.clone();
            if fill_small_holes_listed(&mut m, &mut comps, max_px) {
                listed_runs += 1;
                assert_eq!(m, want);
                assert_eq!(comps, components_8(&want));
            } else {
                assert_eq!(m, before);
            }
        }
        // Both branches are exercised.
        assert!((50..350).contains(&listed_runs), "{listed_runs}");
    }
}
