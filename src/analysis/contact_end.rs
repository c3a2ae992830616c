//! How far a contact zone can reach on an image: no farther than where the
//! double membrane of the interface has become single.
//!
//! In a confocal section both cells' membranes run along the interface, so
//! its ridge is brighter than a free membrane's (about twice, less when the
//! membranes sit d0 apart under the blur); where the two membranes separate
//! by more than the blur resolves, the ridge falls to a single membrane's
//! level (or to the background between two rims that diverge
//! symmetrically). The bound of an end is where the ridge intensity,
//! followed outwards along a parabola through the interface's last pixels,
//! first falls below the mean of the two levels, both measured on the same
//! image:
//! - the **double** level: median ridge peak of the interface's middle
//!   (points more than `END_MARGIN_PX` from either end),
//! - the **single** level: median ridge peak of the cells' outlines farther
//!   than `FREE_CLEARANCE_PX` from the interface (the free membranes).
//!
//! The ridge peak at a point is the largest bilinear sample across the
//! curve within ±`ACROSS_PX`, so the curve need not sit on the ridge
//! exactly (it is an extrapolation near the ends).
//!
//! Why a bound from intensity: where one membrane continues the interface
//! tangentially (S shapes, parachutes), the skeleton's junction and the
//! lines of the branches leaving it say little about where along that
//! continuing membrane the other one peeled off (the thinning of the wide
//! blob there moves the node by pixels), and an end placed by closeness to
//! those lines slides out along the continuing membrane. The intensity drop
//! is where the second membrane leaves, whatever the angles. It is a bound,
//! not the end itself: on the renderer's geometry (membranes leaving a
//! point at 55°) the half level falls about one pixel (≈ 0.8 σ of the blur)
//! beyond the geometric meeting point, which the junction refinement
//! ([`super::aggregate::refine_junction`]) finds better when nothing
//! misleads it.

use super::aggregate::MembraneCurve;
use super::raster::Gray;
use super::subpixel::bilinear;

/// Half-width of the across-curve window searched for the ridge peak (pixels).
pub const ACROSS_PX: f64 = 2.0;
/// Interface points this close to an end do not count towards the double level (pixels).
pub const END_MARGIN_PX: f64 = 5.0;
/// Outline pixels this close to the interface do not count towards the single level (pixels).
pub const FREE_CLEARANCE_PX: f64 = 5.0;
/// The profile must stay below the half level this far to count as the end (pixels).
const BELOW_RUN_PX: f64 = 0.75;
/// The double level must exceed the single one by this fraction of the
/// single level above the background, or the rule is not used (pixels too
/// faint to tell one membrane from two).
const MIN_CONTRAST: f64 = 0.15;

/// Largest bilinear sample of `img` on the segment `p ± ACROSS_PX·n` (pixels).
pub fn ridge_peak(img: &Gray, p: [f64; 2], n: [f64; 2]) -> Option<f64> {
    const STEPS: usize = 17;
    let mut best: Option<f64> = None;
    for k in 0..STEPS {
        let t = -ACROSS_PX + 2.0 * ACROSS_PX * k as f64 / (STEPS - 1) as f64;
        if let Some(v) = bilinear(img, p[0] + t * n[0], p[1] + t * n[1]) {
            best = Some(best.map_or(v, |b: f64| b.max(v)));
        }
    }
    best
}

/// The double and single ridge levels (and the mid level between them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RidgeLevels {
    /// Median ridge peak along the interface's middle.
    pub double: f64,
    /// Median ridge peak along the free membranes.
    pub single: f64,
}

impl RidgeLevels {
    /// Measure both levels: `interface` is the interface polyline and
    /// `outlines` the two cells' outlines (pixels). `None` when either is
    /// too short or the two levels are too close to tell apart.
    pub fn measure(
        img: &Gray,
        interface: &[[f64; 2]],
        outlines: &[&[[f64; 2]]],
        background: f64,
    ) -> Option<RidgeLevels> {
        let n = interface.len();
        if n < 5 {
            return None;
        }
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
        let near_interface =
            |p: &[f64; 2]| interface.iter().any(|q| dist(*p, *q) <= FREE_CLEARANCE_PX);
        // Outline pixels are unordered: the larger of the ridge peaks along
        // the two axes (a cross through the pixel) needs no normal.
        let mut single: Vec<f64> = outlines
            .iter()
            .flat_map(|o| o.iter())
            .filter(|p| !near_interface(p))
            .filter_map(|&p| {
                let h = ridge_peak(img, p, [1.0, 0.0])?;
                let v = ridge_peak(img, p, [0.0, 1.0])?;
                Some(h.max(v))
            })
            .collect();
        let double = median(&mut double)?;
        let single = median(&mut single)?;
        (double - single > MIN_CONTRAST * (single - background).max(0.0))
            .then_some(RidgeLevels { double, single })
    }

    /// The level whose crossing marks the end of the contact.
    pub fn half(&self) -> f64 {
        0.5 * (self.double + self.single)
    }
}

/// The first place along `curve(s)`, s from `s_in` (inside the interface)
/// towards `s_out` (beyond its end), where the ridge peak falls below the
/// half level and stays below for `BELOW_RUN_PX`; linear interpolation
/// between samples. `curve` gives pixels; `s` is in pixels of arclength
/// (approximately: the caller's parameter, sampled every `step` of it).
/// `None` if the profile never falls, or starts below the level.
pub fn end_along(
    img: &Gray,
    curve: &dyn Fn(f64) -> [f64; 2],
    s_in: f64,
    s_out: f64,
    step: f64,
    levels: &RidgeLevels,
) -> Option<f64> {
    let half = levels.half();
    let dir = if s_out >= s_in { 1.0 } else { -1.0 };
    let count = ((s_out - s_in).abs() / step).floor() as usize;
    let run = (BELOW_RUN_PX / step).ceil().max(1.0) as usize;
    let h = 0.5 * step;
    let at = |k: usize| -> Option<f64> {
        let s = s_in + dir * step * k as f64;
        let (p0, p1) = (curve(s - dir * h), curve(s + dir * h));
        ridge_peak(img, curve(s), normal(p0, p1)?)
    };
    let profile: Vec<Option<f64>> = (0..=count).map(at).collect();
    if !profile
        .first()
        .copied()
        .flatten()
        .is_some_and(|v| v >= half)
    {
        return None;
    }
    // run ≥ 1, so k + run ≤ len keeps the window inside the profile.
    for k in 1..=profile.len().saturating_sub(run) {
        let stays_below = (k..k + run).all(|j| profile[j].is_some_and(|v| v < half));
        if stays_below {
            let (v0, v1) = (profile[k - 1]?, profile[k]?);
            let f = if v0 > v1 {
                (v0 - half) / (v0 - v1)
            } else {
                1.0
            };
            return Some(s_in + dir * step * ((k - 1) as f64 + f.clamp(0.0, 1.0)));
        }
    }
    None
}

/// The search for an end starts this far inside the interface (pixels):
/// farther than a misplaced skeleton junction can be.
const END_INNER_PX: f64 = 7.0;
/// ... and reaches this far beyond the current end (pixels).
const END_REACH_PX: f64 = 5.0;
/// Sampling step of the search (pixels).
const END_STEP_PX: f64 = 0.25;
/// Interface points between these distances from an end define the local
/// curve the search follows (pixels): inside 2 px the thinning bends the
/// skeleton into the junction; 12 px is short enough for a parabola to
/// follow a sigmoid's turn near its end.
const END_CURVE_PX: [f64; 2] = [2.0, 12.0];

/// How far one end of an interface can reach: the place, along a parabola
/// through the interface's last pixels, where its ridge has become single.
/// A local curve, not the fitted sine: a simulated or real S shape is not a
/// sine near its ends, and the sine's extrapolation there runs along the
/// membrane that continues the interface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EndBound {
    curve: MembraneCurve,
    /// Abscissa of the interface's end on the curve.
    t_end: f64,
    /// +1 or −1: the direction of increasing abscissa that points outwards.
    out: f64,
    /// Farthest reach beyond `t_end` along `out` (pixels of abscissa; < 0 inside).
    s_max: f64,
}

impl EndBound {
    /// The bound of the first end of `poly` (pixels, ordered from that end).
    pub fn of(image: &Gray, poly: &[[f64; 2]], levels: &RidgeLevels) -> Option<EndBound> {
        let end = *poly.first()?;
        let near: Vec<[f64; 2]> = poly[1..]
            .iter()
            .copied()
            .take_while(|p| dist(*p, end) < END_CURVE_PX[1])
            .filter(|p| dist(*p, end) >= END_CURVE_PX[0])
            .collect();
        if near.len() < 4 {
            return None;
        }
        let curve = MembraneCurve::fit(&near)?;
        let (t_end, t_far) = (curve.param(end), curve.param(near[near.len() - 1]));
        let out = if t_end >= t_far { 1.0 } else { -1.0 };
        let inner = END_INNER_PX.min((t_end - t_far).abs());
        let path = |s: f64| curve.at(t_end + out * s);
        let s_max = end_along(image, &path, -inner, END_REACH_PX, END_STEP_PX, levels)?;
        Some(EndBound {
            curve,
            t_end,
            out,
            s_max,
        })
    }

    /// Whether `p` (pixels) lies beyond the bound.
    pub fn beyond(&self, p: [f64; 2]) -> bool {
        self.out * (self.curve.param(p) - self.t_end) > self.s_max + 1e-9
    }

    /// The bounding point itself (pixels).
    pub fn point(&self) -> [f64; 2] {
        self.curve.at(self.t_end + self.out * self.s_max)
    }
}

fn dist(p: [f64; 2], q: [f64; 2]) -> f64 {
    (p[0] - q[0]).hypot(p[1] - q[1])
}

/// Unit normal of the segment `a → b`.
fn normal(a: [f64; 2], b: [f64; 2]) -> Option<[f64; 2]> {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len = dx.hypot(dy);
    (len > 0.0).then(|| [-dy / len, dx / len])
}

fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(v[v.len() / 2])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A Gaussian line of peak `amp` along y = 20 for x ≤ x_end, and two
    /// lines of half that leaving (x_end, 20) at ±55° beyond it.
    fn junction_image(x_end: f64, sigma: f64) -> Gray {
        let (w, h) = (60, 40);
        let mut g = Gray::zeros(w, h);
        let seg = |p: [f64; 2], a: [f64; 2], b: [f64; 2]| {
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let t =
                (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
            dist(p, [a[0] + t * dx, a[1] + t * dy])
        };
        let (c, s) = (55f64.to_radians().cos(), 55f64.to_radians().sin());
        let j = [x_end, 20.0];
        let r1 = [x_end + 30.0 * c, 20.0 + 30.0 * s];
        let r2 = [x_end + 30.0 * c, 20.0 - 30.0 * s];
        for y in 0..h {
            for x in 0..w {
                let p = [x as f64, y as f64];
                let line = |d: f64| (-0.5 * (d / sigma).powi(2)).exp();
                let v = 2.0 * line(seg(p, [0.0, 20.0], j)).max(0.0)
                    + line(seg(p, j, r1))
                    + line(seg(p, j, r2));
                g.data[y * w + x] = (10.0 + 100.0 * v.min(2.0)) as f32;
            }
        }
        g
    }

    #[test]
    fn the_end_of_a_double_ridge_lies_within_two_sigma_beyond_the_meeting_point_at_any_sub_pixel_shift(
    ) {
        let sigma = 1.2;
        let levels = RidgeLevels {
            double: 210.0,
            single: 110.0,
        };
        let curve = |s: f64| [s, 20.0];
        let offsets: Vec<f64> = [30.0, 30.25, 30.5, 30.75]
            .iter()
            .map(|&x_end| {
                let g = junction_image(x_end, sigma);
                end_along(&g, &curve, 20.0, 40.0, 0.25, &levels).unwrap() - x_end
            })
            .collect();
        for o in &offsets {
            assert!(*o > 0.0 && *o < 2.0 * sigma, "{offsets:?}");
        }
        let spread = offsets.iter().cloned().fold(f64::MIN, f64::max)
            - offsets.iter().cloned().fold(f64::MAX, f64::min);
        // Bilinear samples of a pixelated ridge jitter by about a tenth of a pixel.
        assert!(spread < 0.25, "{offsets:?}");
    }

    #[test]
    fn a_profile_that_starts_below_the_level_gives_none() {
        let g = junction_image(30.0, 1.2);
        let levels = RidgeLevels {
            double: 210.0,
            single: 110.0,
        };
        let curve = |s: f64| [s, 20.0];
        assert!(end_along(&g, &curve, 36.0, 50.0, 0.25, &levels).is_none());
    }
}
