//! Sub-pixel membrane centreline. Skeleton pixels sit on the integer grid,
//! which alone quantises a contact-zone shape by up to half a pixel (0.125 µm
//! at the paper's 4 px/µm, above the 0.1 µm the amplitude must be good to).
//! Each point is moved along the local normal of the polyline to the
//! intensity-weighted centroid of the denoised image across the membrane
//! (profile ±`HALF_WIDTH_PX`, bilinear samples, minimum subtracted), the
//! window re-centred a few times — the usual centroid line-centre estimator.

use crate::raster::Gray;

/// Half-length of the profile across the membrane (pixels).
pub(crate) const HALF_WIDTH_PX: f64 = 2.0;
const STEPS: usize = 9;
/// Re-centring iterations of the centroid window.
const ITERATIONS: usize = 4;
/// Largest accepted move from the skeleton pixel (pixels).
const MAX_SHIFT_PX: f64 = 1.5;

/// Bilinear intensity at (x, y); `None` outside the image.
#[inline]
pub(crate) fn bilinear(img: &Gray, x: f64, y: f64) -> Option<f64> {
    in_image(img, x, y).then(|| bilinear_inside(img, x, y))
}

/// Whether (x, y) is within the image's pixel centres (NaN is not).
#[inline]
pub(crate) fn in_image(img: &Gray, x: f64, y: f64) -> bool {
    x >= 0.0 && y >= 0.0 && x <= (img.width - 1) as f64 && y <= (img.height - 1) as f64
}

/// [`bilinear`] for a point known to be inside the image. Truncation to
/// `i32` is the floor for non-negative coordinates (images are far
/// narrower than 2³¹ pixels; no libm call, and a
/// cheaper conversion than to `usize` and back), and the four weights are
/// applied in the original order, so the result is the same to the last bit.
#[inline(always)]
pub(crate) fn bilinear_inside(img: &Gray, x: f64, y: f64) -> f64 {
    let (x0, y0) = (x as i32, y as i32);
    let (fx, fy) = (x - x0 as f64, y - y0 as f64);
    let (x0, y0) = (x0 as usize, y0 as usize);
    let step_x = usize::from(x0 + 1 < img.width);
    let step_y = if y0 + 1 < img.height { img.width } else { 0 };
    let i = y0 * img.width + x0;
    let d = &img.data;
    d[i] as f64 * (1.0 - fx) * (1.0 - fy)
        + d[i + step_x] as f64 * fx * (1.0 - fy)
        + d[i + step_y] as f64 * (1.0 - fx) * fy
        + d[i + step_y + step_x] as f64 * fx * fy
}

/// Centre of the membrane through `p` along the unit normal `n` (pixels).
pub(crate) fn centre_along(img: &Gray, p: [f64; 2], n: [f64; 2]) -> Option<[f64; 2]> {
    let mut vs = [0.0f64; STEPS];
    // The sample coordinates are monotone in t, so when both ends of the
    // profile are inside the image every sample is.
    let inside = |t: f64| in_image(img, p[0] + t * n[0], p[1] + t * n[1]);
    if !(inside(PROFILE_T[0]) && inside(PROFILE_T[STEPS - 1])) {
        return None;
    }
    for (v, t) in vs.iter_mut().zip(PROFILE_T) {
        *v = bilinear_inside(img, p[0] + t * n[0], p[1] + t * n[1]);
    }
    centroid_shift(&vs).map(|t| [p[0] + t * n[0], p[1] + t * n[1]])
}

/// Abscissae of the profile samples, −`HALF_WIDTH_PX` to `HALF_WIDTH_PX`.
const PROFILE_T: [f64; STEPS] = {
    let mut t = [0.0; STEPS];
    let mut k = 0;
    while k < STEPS {
        t[k] = -HALF_WIDTH_PX + 2.0 * HALF_WIDTH_PX * k as f64 / (STEPS - 1) as f64;
        k += 1;
    }
    t
};

/// Intensity-weighted centroid of a profile (minimum subtracted), clamped to ±1 px.
fn centroid_shift(vs: &[f64; STEPS]) -> Option<f64> {
    let lo = vs.iter().copied().fold(f64::INFINITY, f64::min);
    let (mut sw, mut st) = (0.0, 0.0);
    for k in 0..STEPS {
        let w = vs[k] - lo;
        sw += w;
        st += w * PROFILE_T[k];
    }
    if !(sw > 0.0) {
        return None;
    }
    Some((st / sw).clamp(-1.0, 1.0))
}

/// Refine the interior points of `poly` (the two end points are kept).
pub(crate) fn refine_polyline(img: &Gray, poly: &[[f64; 2]]) -> Vec<[f64; 2]> {
    (0..poly.len())
        .map(|i| refine_point(img, poly, i))
        .collect()
}

/// Point `i` of [`refine_polyline`]`(img, poly)`: each point depends only
/// on the unrefined polyline, so a caller that needs a prefix refines just that.
pub(crate) fn refine_point(img: &Gray, poly: &[[f64; 2]], i: usize) -> [f64; 2] {
    let n = poly.len();
    if i == 0 || i + 1 == n {
        return poly[i];
    }
    let (a, b) = (poly[i.saturating_sub(2)], poly[(i + 2).min(n - 1)]);
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len = dx.hypot(dy);
    if !(len > 0.0) {
        return poly[i];
    }
    let n = [-dy / len, dx / len];
    // Re-centre the window: a truncated centroid is pulled towards its start.
    let mut p = poly[i];
    for _ in 0..ITERATIONS {
        match centre_along(img, p, n) {
            Some(q) => p = q,
            None => break,
        }
    }
    let shift = (p[0] - poly[i][0]).hypot(p[1] - poly[i][1]);
    if shift <= MAX_SHIFT_PX {
        p
    } else {
        poly[i]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The original bilinear sampler (floor, clamped corner indices).
    fn bilinear_reference(img: &Gray, x: f64, y: f64) -> Option<f64> {
        if !(x >= 0.0 && y >= 0.0) || x > (img.width - 1) as f64 || y > (img.height - 1) as f64 {
            return None;
        }
        let (x0, y0) = (x.floor() as usize, y.floor() as usize);
        let (x1, y1) = ((x0 + 1).min(img.width - 1), (y0 + 1).min(img.height - 1));
        let (fx, fy) = (x - x0 as f64, y - y0 as f64);
        let v = |x: usize, y: usize| img.at(x, y) as f64;
        Some(
            v(x0, y0) * (1.0 - fx) * (1.0 - fy)
                + v(x1, y0) * fx * (1.0 - fy)
                + v(x0, y1) * (1.0 - fx) * fy
                + v(x1, y1) * fx * fy,
        )
    }

    /// The original centre estimate: every sample through the checked sampler.
    fn centre_along_reference(img: &Gray, p: [f64; 2], n: [f64; 2]) -> Option<[f64; 2]> {
        let mut ts = [0.0f64; STEPS];
        let mut vs = [0.0f64; STEPS];
        for k in 0..STEPS {
            let t = -HALF_WIDTH_PX + 2.0 * HALF_WIDTH_PX * k as f64 / (STEPS - 1) as f64;
            ts[k] = t;
            vs[k] = bilinear_reference(img, p[0] + t * n[0], p[1] + t * n[1])?;
        }
        let lo = vs.iter().copied().fold(f64::INFINITY, f64::min);
        let (mut sw, mut st) = (0.0, 0.0);
        for k in 0..STEPS {
            let w = vs[k] - lo;
            sw += w;
            st += w * ts[k];
        }
        if !(sw > 0.0) {
            return None;
        }
        let t = (st / sw).clamp(-1.0, 1.0);
        Some([p[0] + t * n[0], p[1] + t * n[1]])
    }

    fn random_image(rng: &mut ChaCha8Rng) -> Gray {
        let (w, h) = (rng.random_range(1..12), rng.random_range(1..12));
        let mut g = Gray::zeros(w, h);
        for v in g.data.iter_mut() {
            *v = rng.random_range(0.0..1000.0f32).round();
        }
        g
    }

    #[test]
    fn bilinear_is_bit_identical_to_the_reference() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut inside = 0;
        for _ in 0..300 {
            let g = random_image(&mut rng);
            let (w, h) = (g.width as f64, g.height as f64);
            for _ in 0..200 {
                // Integers, the last column and row, and just outside them, often.
                let mut coord = |extent: f64| match rng.random_range(0..4) {
                    0 => rng.random_range(0..=extent as usize) as f64 - 1.0,
                    1 => extent - 1.0 + rng.random_range(-1e-12..1e-12),
                    _ => rng.random_range(-1.0..extent + 0.5),
                };
                let (x, y) = (coord(w), coord(h));
                let (a, b) = (bilinear(&g, x, y), bilinear_reference(&g, x, y));
                assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "{x} {y}");
                inside += usize::from(a.is_some());
            }
        }
        assert!(inside > 10_000, "{inside}");
        let g = Gray::zeros(4, 4);
        for (x, y) in [(f64::NAN, 1.0), (1.0, f64::INFINITY), (-0.0, 3.0)] {
            assert_eq!(bilinear(&g, x, y), bilinear_reference(&g, x, y));
        }
    }

    #[test]
    fn centre_along_is_bit_identical_to_the_reference() {
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        let (mut some, mut none) = (0, 0);
        for _ in 0..200 {
            let g = random_image(&mut rng);
            for _ in 0..100 {
                let p = [
                    rng.random_range(-1.0..g.width as f64 + 1.0),
                    rng.random_range(-1.0..g.height as f64 + 1.0),
                ];
                let a: f64 = rng.random_range(0.0..std::f64::consts::TAU);
                let n = [a.cos(), a.sin()];
                let (x, y) = (centre_along(&g, p, n), centre_along_reference(&g, p, n));
                assert_eq!(
                    x.map(|q| q.map(f64::to_bits)),
                    y.map(|q| q.map(f64::to_bits))
                );
                if x.is_some() {
                    some += 1;
                } else {
                    none += 1;
                }
            }
        }
        assert!(some > 1000 && none > 1000, "{some} {none}");
    }

    #[test]
    fn finds_the_centre_of_a_gaussian_line_between_pixels() {
        // A horizontal line at y = 10.3.
        let mut g = Gray::zeros(30, 21);
        for y in 0..21 {
            for x in 0..30 {
                g.data[y * 30 + x] = (-0.5 * ((y as f64 - 10.3) / 0.8).powi(2)).exp() as f32;
            }
        }
        let poly: Vec<[f64; 2]> = (5..25).map(|x| [x as f64, 10.0]).collect();
        let r = refine_polyline(&g, &poly);
        for p in &r[1..r.len() - 1] {
            assert!((p[1] - 10.3).abs() < 0.03, "{p:?}");
        }
    }
}
