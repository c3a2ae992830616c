//! Bilinear samples along a straight segment with the bounds decided once
//! for the whole segment: the samples of `p + t·n` at increasing `t` are
//! monotone in each coordinate (rounding is monotone), so when both end
//! samples are inside the image every sample is, and each one is then the
//! same arithmetic as [`bilinear`] without its checks and without `floor`
//! (a libm call on this target; for x ≥ 0 the truncating cast is floor).

use super::super::subpixel::{self, bilinear};
use crate::raster::Gray;

/// Whether [`bilinear`] gives a value at `q`.
#[inline]
pub(super) fn inside(img: &Gray, q: [f64; 2]) -> bool {
    subpixel::in_image(img, q[0], q[1])
}

/// [`bilinear`] at a point where [`inside`] holds, without its checks: the
/// same expression, so the same bits.
#[inline(always)]
pub(super) fn bilinear_inside(img: &Gray, q: [f64; 2]) -> f64 {
    subpixel::bilinear_inside(img, q[0], q[1])
}

/// The samples of `img` at `at(k)` for k in `0..count`, `at` affine in k
/// with a monotone parameter; `None` where a sample is outside the image.
/// Calls `each(k, value)` in order.
pub(super) fn along(
    img: &Gray,
    count: usize,
    at: impl Fn(usize) -> [f64; 2],
    mut each: impl FnMut(usize, Option<f64>),
) {
    if count == 0 {
        return;
    }
    if inside(img, at(0)) && inside(img, at(count - 1)) {
        for k in 0..count {
            each(k, Some(bilinear_inside(img, at(k))));
        }
    } else {
        for k in 0..count {
            let q = at(k);
            each(k, bilinear(img, q[0], q[1]));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_equal_bilinear_inside_and_across_the_border() {
        let (w, h) = (13, 9);
        let mut g = Gray::zeros(w, h);
        for (i, v) in g.data.iter_mut().enumerate() {
            *v = ((i * 7919) % 113) as f32 * 1.37 - 20.0;
        }
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut inside_segments = 0;
        for _ in 0..20_000 {
            let p = [next() * 16.0 - 1.5, next() * 12.0 - 1.5];
            let a = next() * 6.3;
            let n = [a.cos(), a.sin()];
            let at = |k: usize| {
                let t = -2.0 + 4.0 * k as f64 / 16.0;
                [p[0] + t * n[0], p[1] + t * n[1]]
            };
            inside_segments += (inside(&g, at(0)) && inside(&g, at(16))) as usize;
            along(&g, 17, at, |k, v| {
                let q = at(k);
                assert_eq!(
                    v.map(f64::to_bits),
                    bilinear(&g, q[0], q[1]).map(f64::to_bits)
                );
            });
        }
        assert!(inside_segments > 1000 && inside_segments < 19_000);
    }
}
