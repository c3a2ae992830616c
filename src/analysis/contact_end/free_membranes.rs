//! The free membranes' measures behind the single level and the blur σ
//! ([`RidgeLevels`]): per outline pixel, its ridge peak and the σ of its
//! cross profile. Neither depends on the interface (only which pixels are
//! free does), so each is computed once, when an interface first asks for
//! it: an inner cell of a rouleau serves two interfaces.
//!
//! The searches among points use the outlines' raster order (a y window
//! found by binary search holds, in the same order, the points an all-pairs
//! scan finds) and the interface's points sorted by y; an outline out of
//! raster order falls back to the scan.

use super::sampling::{bilinear_inside, inside};
use super::{
    dist, half_width, median, normal, principal_normal, ridge_peak, within, Profile, RidgeLevels,
    END_MARGIN_PX, FREE_CLEARANCE_PX, HWHM_PER_SIGMA, MIN_CONTRAST, NORMAL_RADIUS_PX, PROFILE_PX,
    PROFILE_STEP_PX,
};
use crate::raster::Gray;
use std::cell::OnceCell;

/// Widening of the binary searches' windows over the exact distance test
/// they feed, far above the coordinates' rounding.
const WINDOW_SLACK_PX: f64 = 1e-6;

/// Samples in a membrane's cross profile (±`PROFILE_PX` every `PROFILE_STEP_PX`).
const PROFILE_LEN: usize = 2 * (PROFILE_PX / PROFILE_STEP_PX) as usize + 1;

/// The cells' outlines on one image, with their pixels' measures filled in on demand.
pub(crate) struct FreeMembranes<'a> {
    img: &'a Gray,
    background: f64,
    outlines: Vec<Outline<'a>>,
}

struct Outline<'a> {
    pts: &'a [[f64; 2]],
    /// y never decreases along `pts`.
    by_rows: bool,
    memo: Vec<OnceCell<PixelMeasures>>,
}

#[derive(Debug, Clone, Copy)]
struct PixelMeasures {
    peak: Option<f64>,
    sigma: Option<f64>,
}

impl<'a> FreeMembranes<'a> {
    /// The outlines (pixels) of the cells on `img`, whose background level is `background`.
    pub(crate) fn new(
        img: &'a Gray,
        outlines: impl IntoIterator<Item = &'a [[f64; 2]]>,
        background: f64,
    ) -> Self {
        let outlines = outlines
            .into_iter()
            .map(|pts| Outline {
                pts,
                by_rows: pts.windows(2).all(|w| w[0][1] <= w[1][1]),
                memo: vec![OnceCell::new(); pts.len()],
            })
            .collect();
        FreeMembranes {
            img,
            background,
            outlines,
        }
    }

    /// [`RidgeLevels::measure`] of `interface` between the cells `cells`
    /// (indices into the outlines given to [`Self::new`]).
    pub(crate) fn levels(&self, interface: &[[f64; 2]], cells: &[usize]) -> Option<RidgeLevels> {
        let n = interface.len();
        if n < 5 {
            return None;
        }
        let img = self.img;
        let (a, b) = (interface[0], interface[n - 1]);
        let far_from_ends =
            |p: &[f64; 2]| dist(*p, a) > END_MARGIN_PX && dist(*p, b) > END_MARGIN_PX;
        let mut double: Vec<f64> = (1..n - 1)
            .filter(|&i| far_from_ends(&interface[i]))
            .filter_map(|i| {
                ridge_peak(
                    img,
                    interface[i],
                    normal(interface[i - 1], interface[i + 1])?,
                )
            })
            .collect();
        let near_interface = ByRows::new(interface);
        let free_max: usize = cells.iter().map(|&c| self.outlines[c].pts.len()).sum();
        let (mut single, mut sigmas) = (Vec::with_capacity(free_max), Vec::with_capacity(free_max));
        for &c in cells {
            let o = &self.outlines[c];
            for (i, p) in o.pts.iter().enumerate() {
                if near_interface.any_within(*p, FREE_CLEARANCE_PX) {
                    continue;
                }
                let m = o.memo[i].get_or_init(|| self.pixel_measures(o, i));
                single.extend(m.peak);
                sigmas.extend(m.sigma);
            }
        }
        let background = self.background;
        let double = median(&mut double)?;
        let single = median(&mut single)?;
        let sigma_px = median(&mut sigmas)?;
        (double - single > MIN_CONTRAST * (single - background).max(0.0)).then_some(RidgeLevels {
            double,
            single,
            background,
            sigma_px,
        })
    }

    fn pixel_measures(&self, o: &Outline, i: usize) -> PixelMeasures {
        let p = o.pts[i];
        PixelMeasures {
            peak: pixel_ridge_peak(self.img, p),
            sigma: self.membrane_sigma(o, p),
        }
    }

    /// The blur σ read at the outline point `p` (pixels): the half width at
    /// half maximum of the cross profile along the outline's local normal,
    /// over √(2 ln 2) (see [`half_width`]).
    fn membrane_sigma(&self, o: &Outline, p: [f64; 2]) -> Option<f64> {
        let candidates = if o.by_rows {
            rows_window(o.pts, p[1], NORMAL_RADIUS_PX)
        } else {
            o.pts
        };
        // Distinct pixels within 2.5 px are at most 21: no allocation then.
        let mut buf = [[0.0f64; 2]; 32];
        let mut heap = Vec::new();
        let mut len = 0;
        for q in candidates
            .iter()
            .filter(|q| within(p, **q, NORMAL_RADIUS_PX))
        {
            if len < buf.len() {
                buf[len] = *q;
            } else {
                if heap.is_empty() {
                    heap.extend_from_slice(&buf);
                }
                heap.push(*q);
            }
            len += 1;
        }
        let near = if heap.is_empty() {
            &buf[..len]
        } else {
            &heap[..]
        };
        let n = principal_normal(near)?;
        // A profile leaving the image is not read; inside, the samples
        // are taken as the half width's search reaches them (about 26 of
        // the 33 on outlines). Taking all 33 in one loop, or keeping the
        // taken ones as one run extended in a loop, cost more.
        if !(inside(self.img, profile_point(p, n, 0))
            && inside(self.img, profile_point(p, n, PROFILE_LEN - 1)))
        {
            return None;
        }
        let mut prof = CrossProfile {
            img: self.img,
            p,
            n,
            taken: [None; PROFILE_LEN],
        };
        Some(half_width(PROFILE_LEN, &mut prof, self.background)? / HWHM_PER_SIGMA)
    }
}

/// The `k`-th point of the cross profile through `p` along the unit normal `n`.
#[inline(always)]
fn profile_point(p: [f64; 2], n: [f64; 2], k: usize) -> [f64; 2] {
    let half_n = (PROFILE_PX / PROFILE_STEP_PX) as i32;
    let t = (k as i32 - half_n) as f64 * PROFILE_STEP_PX;
    [p[0] + t * n[0], p[1] + t * n[1]]
}

/// A cross profile whose points are all inside the image, each sample
/// taken when first asked for.
struct CrossProfile<'a> {
    img: &'a Gray,
    p: [f64; 2],
    n: [f64; 2],
    taken: [Option<f64>; PROFILE_LEN],
}

impl Profile for CrossProfile<'_> {
    #[inline(always)]
    fn sample(&mut self, k: usize) -> f64 {
        if let Some(v) = self.taken[k] {
            return v;
        }
        let v = bilinear_inside(self.img, profile_point(self.p, self.n, k));
        self.taken[k] = Some(v);
        v
    }
}

/// Largest ridge peak along the two axes through the pixel `p` (the
/// larger of [`ridge_peak`] along x and along y). At a pixel centre the
/// axes' samples include every pixel within ±2 of it, and each sample
/// between two of them is a convex combination of the two (exact products
/// of an f32 with quarters, one rounding of their sum), which cannot exceed
/// the larger: the peak is the largest of the pixels in the image. (A
/// sample at a pixel is the pixel plus zero products, which can only turn a
/// −0 into +0: the same number.)
fn pixel_ridge_peak(img: &Gray, p: [f64; 2]) -> Option<f64> {
    // Whole numbers by a round trip through i64 rather than `fract` (a
    // libm `trunc` call here); they disagree only beyond 2⁶³ or at
    // non-finite values, which are not inside the image either way.
    let whole = |c: f64| c == (c as i64) as f64;
    if !(whole(p[0]) && whole(p[1]) && inside(img, p)) {
        let h = ridge_peak(img, p, [1.0, 0.0])?;
        let v = ridge_peak(img, p, [0.0, 1.0])?;
        return Some(h.max(v));
    }
    let (x, y) = (p[0] as usize, p[1] as usize);
    let (w, h) = (img.width, img.height);
    // The row's pixels, then the column's, read through slices so the
    // loops carry no bounds checks.
    let (x0, y0) = (x.saturating_sub(2), y.saturating_sub(2));
    let row = &img.data[y * w + x0..=y * w + (x + 2).min(w - 1)];
    let column = img.data[y0 * w + x..]
        .iter()
        .step_by(w)
        .take((y + 2).min(h - 1) + 1 - y0);
    let best = row
        .iter()
        .chain(column)
        .fold(f64::NEG_INFINITY, |best, &v| best.max(v as f64));
    Some(best)
}

/// The points of `pts` (y never decreasing) whose y is within `r` of `y`, and a little more.
fn rows_window(pts: &[[f64; 2]], y: f64, r: f64) -> &[[f64; 2]] {
    let lo = pts.partition_point(|q| q[1] < y - r - WINDOW_SLACK_PX);
    let hi = pts.partition_point(|q| q[1] <= y + r + WINDOW_SLACK_PX);
    &pts[lo..hi.max(lo)]
}

/// Points sorted by y, for "is any within r" asked of many points.
struct ByRows(Vec<[f64; 2]>);

impl ByRows {
    fn new(pts: &[[f64; 2]]) -> Self {
        // A point with a non-finite coordinate is never within reach.
        let mut v: Vec<[f64; 2]> = pts
            .iter()
            .copied()
            .filter(|q| q[0].is_finite() && q[1].is_finite())
            .collect();
        // Only "is any within" is asked, so the order among equal y does not matter.
        v.sort_unstable_by(|a, b| a[1].total_cmp(&b[1]));
        ByRows(v)
    }

    /// Whether any point is [`within`] `r` of `p`.
    fn any_within(&self, p: [f64; 2], r: f64) -> bool {
        rows_window(&self.0, p[1], r)
            .iter()
            .any(|q| within(p, *q, r))
    }
}
