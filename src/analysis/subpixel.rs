//! Sub-pixel membrane centreline. Skeleton pixels sit on the integer grid,
//! which alone quantises a contact-zone shape by up to half a pixel (0.125 µm
//! at the paper's 4 px/µm, above the 0.1 µm the amplitude must be good to).
//! Each point is moved along the local normal of the polyline to the
//! intensity-weighted centroid of the denoised image across the membrane
//! (profile ±`HALF_WIDTH_PX`, bilinear samples, minimum subtracted), the
//! window re-centred a few times — the usual centroid line-centre estimator.

use super::raster::Gray;

/// Half-length of the profile across the membrane (pixels).
pub const HALF_WIDTH_PX: f64 = 2.0;
const STEPS: usize = 9;
/// Re-centring iterations of the centroid window.
const ITERATIONS: usize = 4;
/// Largest accepted move from the skeleton pixel (pixels).
const MAX_SHIFT_PX: f64 = 1.5;

/// Bilinear intensity at (x, y); `None` outside the image.
pub fn bilinear(img: &Gray, x: f64, y: f64) -> Option<f64> {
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

/// Centre of the membrane through `p` along the unit normal `n` (pixels).
pub fn centre_along(img: &Gray, p: [f64; 2], n: [f64; 2]) -> Option<[f64; 2]> {
    let mut ts = [0.0f64; STEPS];
    let mut vs = [0.0f64; STEPS];
    for k in 0..STEPS {
        let t = -HALF_WIDTH_PX + 2.0 * HALF_WIDTH_PX * k as f64 / (STEPS - 1) as f64;
        ts[k] = t;
        vs[k] = bilinear(img, p[0] + t * n[0], p[1] + t * n[1])?;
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

/// Refine the interior points of `poly` (the two end points are kept).
pub fn refine_polyline(img: &Gray, poly: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let n = poly.len();
    (0..n)
        .map(|i| {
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
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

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
