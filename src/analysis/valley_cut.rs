//! Re-opening thin cell interiors that the threshold closed (docs/design.md,
//! "The image side" step 3, after the global threshold and the mask clean-up: run
//! before the hole fill, a cut joining two noise holes of a closed interior
//! would only be filled again).
//!
//! Where two membranes run closer than about twice the blurred membrane
//! width — the lobe of a steep sigmoid near its tip cell's far rim, the thin
//! middle cells of a rouleau — the dark gap between them stays above a
//! global threshold, the two membranes merge in the mask, and the skeleton
//! splits one cell interior into two faces (one cell too many, interfaces
//! lost or cut in pieces). The gap is still a *valley* of the intensity: a
//! dark line between two bright ones. A foreground pixel is on such a
//! valley when, in the direction of the largest curvature of the intensity
//! (the Hessian's largest eigenvalue λ₁ > 0, with its eigenvector v):
//! - the valley is a line, not a pit or a saddle on a membrane: the other
//!   eigenvalue λ₂ ≥ −`MAX_RIDGE_RATIO`·λ₁ (on a membrane's centre line the
//!   across-membrane curvature is strongly negative);
//! - the profile's minimum lies within `MAX_OFFSET_PX` of the pixel
//!   (|∇I·v| / λ₁, the Newton step to the minimum);
//! - both sides, up to `SIDE_REACH_PX` along ±v, rise to a membrane: the
//!   lower of the two side maxima exceeds the pixel by at least
//!   `MIN_RELATIVE_DEPTH` of that maximum's height above the background
//!   median (a dip, relative to the membranes it separates, that noise along
//!   one membrane does not make).
//!
//! Valley pixels are joined 4-connectedly (a diagonal step gets the darker
//! of its two 4-neighbours), since the cell interiors behind them are
//! 4-connected regions. A valley component is cut out of the mask only when
//! it joins two different background regions — the one thing a cut is for:
//! a nibble at a mask edge or a pit inside a membrane changes nothing and
//! is left alone, so the cut never changes the mask except to re-open a
//! closed interior. Written here: no crate offers valley (dark-line) cuts of
//! a binary mask.

use super::components::{LocalComplement, WALL};
use crate::raster::Mask;

/// Largest |λ₂| / λ₁ for negative λ₂ (see the module header).
pub(crate) const MAX_RIDGE_RATIO: f32 = 0.5;
/// Farthest the profile's minimum may be from the pixel (pixels).
pub(crate) const MAX_OFFSET_PX: f32 = 0.7;
/// Smallest dip relative to the lower side membrane's height above background.
pub(crate) const MIN_RELATIVE_DEPTH: f32 = 0.3;

/// Intensity image the valleys are read from (the denoised, stretched page).
pub(crate) struct Intensity<'a> {
    /// Width in pixels.
    pub(crate) width: usize,
    /// Height in pixels.
    pub(crate) height: usize,
    /// Row-major values.
    pub(crate) data: &'a [u16],
}

impl Intensity<'_> {
    fn at(&self, x: usize, y: usize) -> f32 {
        self.data[y * self.width + x] as f32
    }

    /// Bilinear value, coordinates clamped to the image.
    fn bilinear(&self, x: f32, y: f32) -> f32 {
        let x = x.clamp(0.0, (self.width - 1) as f32);
        let y = y.clamp(0.0, (self.height - 1) as f32);
        let (x0, y0) = (x.floor() as usize, y.floor() as usize);
        let (x1, y1) = ((x0 + 1).min(self.width - 1), (y0 + 1).min(self.height - 1));
        let (fx, fy) = (x - x0 as f32, y - y0 as f32);
        let top = self.at(x0, y0) * (1.0 - fx) + self.at(x1, y0) * fx;
        let bottom = self.at(x0, y1) * (1.0 - fx) + self.at(x1, y1) * fx;
        top * (1.0 - fy) + bottom * fy
    }
}

/// Whether the interior pixel (x, y) lies on a valley (module header).
fn is_valley(img: &Intensity, x: usize, y: usize, background: f32) -> bool {
    if x == 0 || y == 0 || x + 1 >= img.width || y + 1 >= img.height {
        return false;
    }
    let c = img.at(x, y);
    let (l, r, u, d) = (
        img.at(x - 1, y),
        img.at(x + 1, y),
        img.at(x, y - 1),
        img.at(x, y + 1),
    );
    let (gx, gy) = (0.5 * (r - l), 0.5 * (d - u));
    let (hxx, hyy) = (r - 2.0 * c + l, d - 2.0 * c + u);
    let hxy = 0.25
        * (img.at(x + 1, y + 1) - img.at(x - 1, y + 1) - img.at(x + 1, y - 1)
            + img.at(x - 1, y - 1));
    let half_trace = 0.5 * (hxx + hyy);
    let disc = (0.25 * (hxx - hyy).powi(2) + hxy * hxy).sqrt();
    let (l1, l2) = (half_trace + disc, half_trace - disc);
    if !(l1 > 0.0) || l2 < -MAX_RIDGE_RATIO * l1 {
        return false;
    }
    let (mut vx, mut vy) = (hxy, l1 - hxx);
    if vx.abs() + vy.abs() < 1e-9 {
        (vx, vy) = (1.0, 0.0);
    }
    let n = vx.hypot(vy);
    (vx, vy) = (vx / n, vy / n);
    if (gx * vx + gy * vy).abs() > MAX_OFFSET_PX * l1 {
        return false;
    }
    let side_max = |sign: f32| {
        (0..=6)
            .map(|k| {
                let t = sign * (1.0 + 0.5 * k as f32);
                img.bilinear(x as f32 + t * vx, y as f32 + t * vy)
            })
            .fold(f32::NEG_INFINITY, f32::max)
    };
    let side = side_max(1.0).min(side_max(-1.0));
    side - c >= MIN_RELATIVE_DEPTH * (side - background)
}

/// Cut the valleys of `img` out of the foreground components `comps` of
/// `mask` where they re-open a closed interior (module header); `background`
/// is the background median on `img`'s scale. Cut pixels are removed from
/// the mask and from their component's list. Returns the number cut.
pub(crate) fn cut_valleys(
    mask: &mut Mask,
    comps: &mut [Vec<usize>],
    img: &Intensity,
    background: f32,
) -> usize {
    let w = mask.width;
    let mut cut_total = 0;
    for comp in comps.iter_mut() {
        let candidates: Vec<usize> = comp
            .iter()
            .copied()
            .filter(|&i| is_valley(img, i % w, i / w, background))
            .collect();
        if candidates.is_empty() {
            continue;
        }
        let lc = LocalComplement::new(comp, w);
        let cut = join_4_connected(&candidates, &lc, img);
        let mut removed = Vec::new();
        for group in groups_4(&cut, &lc) {
            if background_regions_touched(&group, &lc, &cut) >= 2 {
                removed.extend(group);
            }
        }
        if removed.is_empty() {
            continue;
        }
        for &(x, y) in &removed {
            mask.data[y as usize * w + x as usize] = 0;
        }
        comp.retain(|&i| mask.data[i] != 0);
        cut_total += removed.len();
    }
    cut_total
}

/// Local-box flags of the candidates, with the 4-neighbour added at every
/// diagonal step to another candidate or to the background (the darker of
/// the two), in candidate order.
fn join_4_connected(candidates: &[usize], lc: &LocalComplement, img: &Intensity) -> Vec<bool> {
    let w = img.width;
    let mut cut = vec![false; lc.w * lc.h];
    let local = |x: i64, y: i64| ((y - lc.y0) as usize) * lc.w + (x - lc.x0) as usize;
    for &i in candidates {
        cut[local((i % w) as i64, (i / w) as i64)] = true;
    }
    let inside =
        |x: i64, y: i64| x >= 0 && y >= 0 && (x as usize) < img.width && (y as usize) < img.height;
    for &i in candidates {
        let (x, y) = ((i % w) as i64, (i / w) as i64);
        for (dx, dy) in [(1, 1), (1, -1), (-1, 1), (-1, -1)] {
            let (qx, qy) = (x + dx, y + dy);
            if !inside(qx, qy) {
                continue;
            }
            let free = |cut: &[bool], x: i64, y: i64| lc.label_at(x, y) != WALL || cut[local(x, y)];
            if free(&cut, qx, qy) && !free(&cut, qx, y) && !free(&cut, x, qy) {
                let a = img.at(qx as usize, y as usize);
                let b = img.at(x as usize, qy as usize);
                if a < b {
                    cut[local(qx, y)] = true;
                } else {
                    cut[local(x, qy)] = true;
                }
            }
        }
    }
    cut
}

/// 4-connected groups of flagged pixels, image coordinates, raster order of first pixel.
fn groups_4(cut: &[bool], lc: &LocalComplement) -> Vec<Vec<(i64, i64)>> {
    let mut seen = vec![false; cut.len()];
    let mut out = Vec::new();
    for start in 0..cut.len() {
        if !cut[start] || seen[start] {
            continue;
        }
        seen[start] = true;
        let mut stack = vec![start];
        let mut group = Vec::new();
        while let Some(i) = stack.pop() {
            let (x, y) = (i % lc.w, i / lc.w);
            group.push((x as i64 + lc.x0, y as i64 + lc.y0));
            let mut visit = |j: usize| {
                if cut[j] && !seen[j] {
                    seen[j] = true;
                    stack.push(j);
                }
            };
            if x > 0 {
                visit(i - 1);
            }
            if x + 1 < lc.w {
                visit(i + 1);
            }
            if y > 0 {
                visit(i - lc.w);
            }
            if y + 1 < lc.h {
                visit(i + lc.w);
            }
        }
        out.push(group);
    }
    out
}

/// Number of distinct background regions 4-adjacent to a group.
fn background_regions_touched(group: &[(i64, i64)], lc: &LocalComplement, cut: &[bool]) -> usize {
    let mut labels: Vec<u32> = Vec::new();
    for &(x, y) in group {
        for (dx, dy) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
            let (qx, qy) = (x + dx, y + dy);
            let l = lc.label_at(qx, qy);
            let lx = qx - lc.x0;
            let ly = qy - lc.y0;
            let in_box = lx >= 0 && ly >= 0 && (lx as usize) < lc.w && (ly as usize) < lc.h;
            if l == WALL || (in_box && cut[ly as usize * lc.w + lx as usize]) {
                continue;
            }
            if !labels.contains(&l) {
                labels.push(l);
            }
        }
    }
    labels.len()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn segment_distance(p: [f32; 2], a: [f32; 2], b: [f32; 2]) -> f32 {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let t = (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
        (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
    }

    /// A box of Gaussian membranes (σ 1.4 px) with a smooth lobe rising
    /// from its floor to `gap` pixels below its ceiling: the interior above
    /// the lobe is a neck joining the parts left and right of it.
    fn box_with_lobe(gap: f32) -> (Vec<u16>, usize, usize) {
        let (w, h) = (60usize, 40usize);
        let walls = [
            ([10.0, 10.0], [50.0, 10.0]),
            ([10.0, 30.0], [50.0, 30.0]),
            ([10.0, 10.0], [10.0, 30.0]),
            ([50.0, 10.0], [50.0, 30.0]),
        ];
        let lobe: Vec<[f32; 2]> = (14..=46)
            .map(|x| {
                let x = x as f32;
                [x, 30.0 - (20.0 - gap) * (-(x - 30.0).powi(2) / 50.0).exp()]
            })
            .collect();
        let profile = |d: f32| (-0.5 * d * d / 1.96).exp();
        let mut data = vec![0u16; w * h];
        for y in 0..h {
            for x in 0..w {
                let p = [x as f32, y as f32];
                let lobe_d = lobe
                    .windows(2)
                    .map(|s| segment_distance(p, s[0], s[1]))
                    .fold(f32::INFINITY, f32::min);
                let v = walls
                    .iter()
                    .map(|&(a, b)| profile(segment_distance(p, a, b)))
                    .sum::<f32>()
                    + profile(lobe_d);
                data[y * w + x] = (1000.0 + 20000.0 * v.min(1.5)) as u16;
            }
        }
        (data, w, h)
    }

    fn mask_of(data: &[u16], w: usize, h: usize, level: u16) -> Mask {
        Mask {
            width: w,
            height: h,
            data: data.iter().map(|&v| (v > level) as u8).collect(),
        }
    }

    fn run(gap: f32) -> (Mask, Mask, usize, usize) {
        let (data, w, h) = box_with_lobe(gap);
        let mut mask = mask_of(&data, w, h, 1000 + 8000);
        let before = mask.clone();
        let mut comps = crate::analysis::components::components_8(&mask);
        let img = Intensity {
            width: w,
            height: h,
            data: &data,
        };
        let n = cut_valleys(&mut mask, &mut comps, &img, 1000.0);
        // The lists still hold the foreground exactly (the pipeline thins
        // from them).
        let mut listed = comps.concat();
        listed.sort_unstable();
        assert_eq!(listed, mask.foreground());
        (before, mask, n, w)
    }

    #[test]
    fn a_closed_neck_is_reopened_and_nothing_else_changes() {
        // 4.5 px from the ceiling: the gap stays above a threshold at 40% of
        // the membrane height, so the mask closes the neck.
        let (before, after, n, w) = run(4.5);
        let neck = 12 * w + 30;
        assert_eq!(before.data[neck], 1, "the test needs a closed neck");
        assert!(n > 0);
        assert_eq!(after.data[neck], 0);
        // Membrane centre lines stay whole; nothing is added.
        for x in 10..=50 {
            assert_eq!(after.data[10 * w + x], 1, "ceiling at x = {x}");
        }
        assert_eq!(after.data[15 * w + 30], 1, "lobe apex");
        for (i, (&a, &b)) in before.data.iter().zip(&after.data).enumerate() {
            assert!(b <= a, "pixel {i} added");
        }
        // The cut is a thin line across the neck, not a hole.
        assert!(n <= 12, "{n} pixels cut");
    }

    #[test]
    fn an_open_neck_is_left_alone() {
        // 9 px: the neck is open in the mask already, nothing to cut.
        let (before, after, n, _) = run(9.0);
        assert_eq!(n, 0);
        assert_eq!(after, before);
    }
}
