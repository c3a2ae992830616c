//! Clean-up of the thresholded mask before thinning: drop specks (noise
//! and small debris: 8-connected components below a pixel count) and fill
//! small holes (enclosed background below a pixel count, which would
//! otherwise become tiny skeleton loops). Cell interiors are far larger than
//! the hole limit and are kept.

use super::components::{components_8, LocalComplement, OUTSIDE, WALL};
use super::raster::Mask;

/// Remove 8-connected foreground components with fewer than `min_px` pixels.
/// Returns the components kept.
pub fn remove_small_components(mask: &mut Mask, min_px: usize) -> Vec<Vec<usize>> {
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
pub fn fill_small_holes(mask: &mut Mask, comps: &[Vec<usize>], max_px: usize) {
    for comp in comps {
        let lc = LocalComplement::new(comp, mask.width);
        for label in 2..lc.n_labels() as u32 {
            if lc.areas[label as usize] > max_px || label == OUTSIDE || label == WALL {
                continue;
            }
            for (x, y) in lc.pixels_of(label) {
                if x >= 0 && y >= 0 && (x as usize) < mask.width && (y as usize) < mask.height {
                    mask.set(x as usize, y as usize, true);
                }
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
}
