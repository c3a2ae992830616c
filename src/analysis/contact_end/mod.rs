//! Where a contact zone ends on an image: the meeting point of the
//! interface's two membranes, read off the ridge intensity and the blur.
//!
//! In a confocal section both cells' membranes run along the interface, so
//! its ridge is brighter than a free membrane's (about twice, less when the
//! membranes sit d0 apart under the blur); beyond the meeting point each
//! membrane leaves on its own. Two levels are measured on the same image:
//! - the **double** level: median ridge peak of the interface's middle
//!   (points more than `END_MARGIN_PX` from either end),
//! - the **single** level: median ridge peak of the cells' outlines farther
//!   than `FREE_CLEARANCE_PX` from the interface (the free membranes),
//!
//! and the **blur σ**: the median half width at half maximum of the free
//! membranes' cross profiles, over √(2 ln 2) (it includes the pipeline's
//! own denoise). The ridge peak at a point is the largest bilinear sample
//! across the curve within ±`ACROSS_PX`, so the curve need not sit on the
//! ridge exactly (it is an extrapolation near the ends).
//!
//! The end is found in two steps:
//! 1. **crossing**: followed outwards along a parabola through the
//!    interface's last pixels, the ridge peak first falls below the mean of
//!    the two levels at `s_half`;
//! 2. **meeting point**: the crossing is not the meeting point. Under a
//!    blur σ, at the meeting point itself the arriving double membrane
//!    shows half its level and each leaving membrane half of its own, and
//!    where the leaving membranes go decides how fast the ridge falls
//!    beyond it: for two membranes leaving at ±55° the crossing lies about
//!    0.8 σ beyond, for one continuing straight on and one leaving at a
//!    right angle about 0.95 σ — a pixel or more at confocal blurs. So the same measurement
//!    (same window, samples and level) is made on a model of the meeting —
//!    the double membrane arriving along the path, one single membrane
//!    leaving along each direction measured on the image (the membranes
//!    fitted at the junction, seen from the crossing `LEAVING_SIGMAS` σ
//!    out), each a line integral of a Gaussian PSF of the measured σ,
//!    which is closed-form ([`ray`]) — and its crossing, the offset of the
//!    measurement from the model's known meeting point, is taken off
//!    `s_half`.
//!
//! σ, the levels and the angles are read on each image, and the model is
//! the optics every confocal image shares (a Gaussian-blurred line). Its
//! assumption: the membranes are straight over about 2 σ from the meeting
//! point. On straight blurred lines the meeting point comes out within
//! 0.25 σ beyond the true one, at any blur and sub-pixel shift (the tests
//! below; the residual is the directions' view from the crossing, see
//! [`leaving_direction`]); the crossing alone lies 0.8–1 σ beyond.
//!
//! The pipeline ([`super::pipeline`]) drops interface points beyond the
//! meeting point and clamps the ends' slide to it.
//!
//! Why intensity at all: where one membrane continues the interface
//! tangentially (S shapes, parachutes), the skeleton's junction and the
//! lines of the branches leaving it say little about where along that
//! continuing membrane the other one peeled off (the thinning of the wide
//! blob there moves the node by pixels), and an end placed by closeness to
//! those lines slides out along the continuing membrane.

use super::aggregate::{fit_line, MembraneCurve};
use crate::raster::Gray;

/// Half-width of the across-curve window searched for the ridge peak (pixels).
pub(crate) const ACROSS_PX: f64 = 2.0;
/// Interface points this close to an end do not count towards the double level (pixels).
pub(crate) const END_MARGIN_PX: f64 = 5.0;
/// Outline pixels this close to the interface do not count towards the single level (pixels).
pub(crate) const FREE_CLEARANCE_PX: f64 = 5.0;
/// The profile must stay below the half level this far to count as the end (pixels).
const BELOW_RUN_PX: f64 = 0.75;
/// The double level must exceed the single one by this fraction of the
/// single level above the background, or the rule is not used (pixels too
/// faint to tell one membrane from two).
const MIN_CONTRAST: f64 = 0.15;

pub(crate) mod continuation;
mod free_membranes;
#[cfg(test)]
mod reference;
mod sampling;
mod slide;

pub(crate) use free_membranes::FreeMembranes;
pub(crate) use slide::place_ends;

/// Intensity at a sub-pixel position (pixels); `None` outside the image.
type Sampler<'a> = &'a dyn Fn([f64; 2]) -> Option<f64>;
/// The ridge peak at a point across a unit normal ([`ridge_peak`] or [`ridge_peak_of`]).
type Peak<'a> = &'a dyn Fn([f64; 2], [f64; 2]) -> Option<f64>;

/// Samples across the curve in a ridge peak's window.
const ACROSS_STEPS: usize = 17;

/// The `k`-th of the `ACROSS_STEPS` sample points on `p ± ACROSS_PX·n`.
fn across(p: [f64; 2], n: [f64; 2], k: usize) -> [f64; 2] {
    let t = -ACROSS_PX + 2.0 * ACROSS_PX * k as f64 / (ACROSS_STEPS - 1) as f64;
    [p[0] + t * n[0], p[1] + t * n[1]]
}

/// Largest bilinear sample of `img` on the segment `p ± ACROSS_PX·n` (pixels).
pub(crate) fn ridge_peak(img: &Gray, p: [f64; 2], n: [f64; 2]) -> Option<f64> {
    let mut best: Option<f64> = None;
    sampling::along(
        img,
        ACROSS_STEPS,
        |k| across(p, n, k),
        |_, v| {
            if let Some(v) = v {
                best = Some(best.map_or(v, |b: f64| b.max(v)));
            }
        },
    );
    best
}

/// [`ridge_peak`] of any intensity (the model of a meeting).
fn ridge_peak_of(sample: Sampler, p: [f64; 2], n: [f64; 2]) -> Option<f64> {
    let mut best: Option<f64> = None;
    for k in 0..ACROSS_STEPS {
        if let Some(v) = sample(across(p, n, k)) {
            best = Some(best.map_or(v, |b: f64| b.max(v)));
        }
    }
    best
}

/// The ridge levels of an interface and its cells, and the blur.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct RidgeLevels {
    /// Median ridge peak along the interface's middle.
    pub(crate) double: f64,
    /// Median ridge peak along the free membranes.
    pub(crate) single: f64,
    /// Background level of the image.
    pub(crate) background: f64,
    /// Gaussian σ of a single membrane's cross profile (pixels).
    pub(crate) sigma_px: f64,
}

impl RidgeLevels {
    /// Measure the levels and the blur: `interface` is the interface
    /// polyline and `outlines` the two cells' outlines (pixels). `None`
    /// when either is too short, the blur cannot be measured, or the two
    /// levels are too close to tell apart.
    #[cfg(test)]
    pub(crate) fn measure(
        img: &Gray,
        interface: &[[f64; 2]],
        outlines: &[&[[f64; 2]]],
        background: f64,
    ) -> Option<RidgeLevels> {
        let cells: Vec<usize> = (0..outlines.len()).collect();
        FreeMembranes::new(img, outlines.iter().copied(), background).levels(interface, &cells)
    }

    /// The level whose crossing marks the end of the contact.
    pub(crate) fn half(&self) -> f64 {
        0.5 * (self.double + self.single)
    }
}

/// Outline points within this distance define the local normal (pixels).
const NORMAL_RADIUS_PX: f64 = 2.5;
/// Half-length of the cross profile a membrane's width is read on (pixels).
const PROFILE_PX: f64 = 4.0;
/// Sampling step of that profile (pixels).
const PROFILE_STEP_PX: f64 = 0.25;
/// The profile's peak is searched this close to the outline point (pixels).
const PEAK_SEARCH_PX: f64 = 1.5;
/// Half width at half maximum of a unit Gaussian: √(2 ln 2).
const HWHM_PER_SIGMA: f64 = 1.177_410_022_515_474_7;

/// Half width at half maximum above `background` of a profile of `len`
/// samples taken every `PROFILE_STEP_PX` and centred on its middle sample
/// (pixels), `value(i)` the i-th sample: the peak searched within
/// `PEAK_SEARCH_PX` of the middle, each side's fall to the half level
/// interpolated linearly. `None` unless both sides fall inside the profile.
/// Only the samples the search reaches are asked for.
fn half_width(len: usize, prof: &mut impl Profile, background: f64) -> Option<f64> {
    let c = len / 2;
    let peak_n = ((PEAK_SEARCH_PX / PROFILE_STEP_PX) as usize).min(c);
    // The last of equal maxima, as `Iterator::max_by` picks.
    let mut peak: Option<(usize, f64)> = None;
    for i in c - peak_n..=c + peak_n {
        let v = prof.sample(i);
        if peak.is_none_or(|(_, b)| v.total_cmp(&b).is_ge()) {
            peak = Some((i, v));
        }
    }
    let (pk, v_pk) = peak?;
    if v_pk <= background {
        return None;
    }
    let half = 0.5 * (v_pk + background);
    let mut side = |dir: isize| -> Option<f64> {
        let (mut i, mut v_i) = (pk as isize, v_pk);
        loop {
            let j = i + dir;
            let j_index = usize::try_from(j).ok().filter(|&j| j < len)?;
            let v = prof.sample(j_index);
            if v < half {
                let f = (v_i - half) / (v_i - v);
                return Some((i as f64 + dir as f64 * f - pk as f64).abs() * PROFILE_STEP_PX);
            }
            (i, v_i) = (j, v);
        }
    };
    let left = side(-1)?;
    Some(0.5 * (left + side(1)?))
}

/// The samples of a profile, by index, for [`half_width`]: a trait rather
/// than a closure so that the sampling is inlined into the search (a
/// closure taking a bilinear sample was called, not inlined, at each of
/// its three call sites there).
trait Profile {
    /// The `i`-th sample.
    fn sample(&mut self, i: usize) -> f64;
}

/// Unit normal of the principal axis of `pts` (at least 3).
fn principal_normal(pts: &[[f64; 2]]) -> Option<[f64; 2]> {
    if pts.len() < 3 {
        return None;
    }
    let (_, [c, s]) = fit_line(pts);
    Some([-s, c])
}

/// The first place along `curve(s)`, s from `s_in` (inside the interface)
/// towards `s_out` (beyond its end), where the ridge peak falls below the
/// half level and stays below for `BELOW_RUN_PX`; linear interpolation
/// between samples. `curve` gives pixels; `s` is in pixels of arclength
/// (approximately: the caller's parameter, sampled every `step` of it).
/// `None` if the profile never falls, or starts below the level.
pub(crate) fn end_along(
    img: &Gray,
    curve: &dyn Fn(f64) -> [f64; 2],
    s_in: f64,
    s_out: f64,
    step: f64,
    levels: &RidgeLevels,
) -> Option<f64> {
    crossing(
        &|p, n| ridge_peak(img, p, n),
        curve,
        [s_in, s_out],
        step,
        levels.half(),
    )
}

/// [`end_along`] on any ridge peak, for the level `half`. The profile is
/// sampled as the scan reaches it: nothing beyond the first run below the
/// level is read.
fn crossing(
    peak: Peak,
    curve: &dyn Fn(f64) -> [f64; 2],
    [s_in, s_out]: [f64; 2],
    step: f64,
    half: f64,
) -> Option<f64> {
    let dir = if s_out >= s_in { 1.0 } else { -1.0 };
    let count = ((s_out - s_in).abs() / step).floor() as usize;
    let run = (BELOW_RUN_PX / step).ceil().max(1.0) as usize;
    let h = 0.5 * step;
    let at = |k: usize| -> Option<f64> {
        let s = s_in + dir * step * k as f64;
        let (p0, p1) = (curve(s - dir * h), curve(s + dir * h));
        peak(curve(s), normal(p0, p1)?)
    };
    let mut profile: Vec<Option<Option<f64>>> = vec![None; count + 1];
    let mut value = |k: usize| *profile[k].get_or_insert_with(|| at(k));
    if !value(0).is_some_and(|v| v >= half) {
        return None;
    }
    // run ≥ 1, so k + run ≤ len keeps the window inside the profile.
    for k in 1..=(count + 1).saturating_sub(run) {
        let stays_below = (k..k + run).all(|j| value(j).is_some_and(|v| v < half));
        if stays_below {
            let (v0, v1) = (value(k - 1)?, value(k)?);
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

/// A blurred membrane along the ray from the origin in the unit direction
/// `d`, peak 1 far from its start (pixels): the line integral of a Gaussian
/// PSF of `sigma` over the ray — a Gaussian across it, times the fraction
/// of the ray's length behind the point, ½ erfc(−t/(√2 σ)).
fn ray(p: [f64; 2], d: [f64; 2], sigma: f64) -> f64 {
    let t = p[0] * d[0] + p[1] * d[1];
    let across = p[0] * d[1] - p[1] * d[0];
    (-0.5 * (across / sigma).powi(2)).exp() * 0.5 * erfc(-t / (std::f64::consts::SQRT_2 * sigma))
}

/// Complementary error function (Abramowitz & Stegun 7.1.26, |error| < 1.5e-7).
pub(crate) fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.327_591_1 * z);
    let poly = t
        * (0.254_829_592
            + t * (-0.284_496_736
                + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    let e = poly * (-z * z).exp();
    if x >= 0.0 {
        e
    } else {
        2.0 - e
    }
}

/// Where the half-level crossing falls beyond the meeting point, on the
/// model of the meeting: in the frame of the path (along +x, the meeting
/// point at the origin), the double membrane arrives along −x at the double
/// level and a single membrane leaves along each of `leaving` (unit
/// vectors) at the single level, all blurred by the measured σ. The model
/// is measured exactly as the image is ([`crossing`]: same ridge window,
/// same samples, same level), so the offset carries the measurement's own
/// bias (0.8–1 σ for the angles of the tests below).
pub(crate) fn crossing_offset(
    levels: &RidgeLevels,
    leaving: &[[f64; 2]],
    reach: [f64; 2],
    step: f64,
) -> Option<f64> {
    let sigma = levels.sigma_px;
    if !(sigma > 0.0) {
        return None;
    }
    let (d, s, b) = (levels.double, levels.single, levels.background);
    let model = |p: [f64; 2]| -> Option<f64> {
        let arriving = (d - b) * ray(p, [-1.0, 0.0], sigma);
        let free: f64 = leaving.iter().map(|&v| ray(p, v, sigma)).sum();
        Some(b + arriving + (s - b) * free)
    };
    crossing(
        &|p, n| ridge_peak_of(&model, p, n),
        &|t| [t, 0.0],
        reach,
        step,
        levels.half(),
    )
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
/// A leaving membrane's direction is read this many blur σ from the
/// crossing, within `LEAVING_PX` (pixels).
const LEAVING_SIGMAS: f64 = 2.0;
const LEAVING_PX: [f64; 2] = [2.0, 6.0];

/// The meeting point of one end of an interface with the two membranes
/// leaving it: the half-level crossing along a parabola through the
/// interface's last pixels, moved back by the model's [`crossing_offset`].
/// A local curve, not the fitted sine: a simulated or real S shape is not a
/// sine near its ends, and the sine's extrapolation there runs along the
/// membrane that continues the interface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct EndBound {
    curve: MembraneCurve,
    /// Abscissa of the interface's end on the curve.
    t_end: f64,
    /// +1 or −1: the direction of increasing abscissa that points outwards.
    out: f64,
    /// The meeting point's abscissa beyond `t_end` along `out` (pixels; < 0 inside).
    s_max: f64,
}

impl EndBound {
    /// The meeting point at the first end of `poly` (pixels, ordered from
    /// that end), where the membranes `leaving` (fitted near the junction)
    /// leave; `None` unless two or more of them give a direction.
    pub(crate) fn of(
        image: &Gray,
        poly: &[[f64; 2]],
        levels: &RidgeLevels,
        leaving: &[MembraneCurve],
    ) -> Option<EndBound> {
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
        let reach = [-inner, END_REACH_PX];
        let s_half = end_along(image, &path, reach[0], reach[1], END_STEP_PX, levels)?;
        // The directions as seen from the crossing, where the ridge splits.
        let at = path(s_half);
        let u = unit(sub(path(s_half + 0.5), path(s_half - 0.5)))?;
        let r = (LEAVING_SIGMAS * levels.sigma_px).clamp(LEAVING_PX[0], LEAVING_PX[1]);
        let local: Vec<[f64; 2]> = leaving
            .iter()
            .filter_map(|m| leaving_direction(m, at, r))
            .map(|v| [v[0] * u[0] + v[1] * u[1], v[1] * u[0] - v[0] * u[1]])
            .collect();
        if local.len() < 2 {
            return None;
        }
        let offset = crossing_offset(levels, &local, reach, END_STEP_PX)?;
        Some(EndBound {
            curve,
            t_end,
            out,
            s_max: s_half - offset,
        })
    }

    /// Whether `p` (pixels) lies beyond the bound.
    pub(crate) fn beyond(&self, p: [f64; 2]) -> bool {
        self.out * (self.curve.param(p) - self.t_end) > self.s_max + 1e-9
    }

    /// The bounding point itself (pixels).
    pub(crate) fn point(&self) -> [f64; 2] {
        self.curve.at(self.t_end + self.out * self.s_max)
    }
}

/// Unit direction from `from` (the crossing) to the point of the membrane
/// `m` about `r` away, searched over its fitted span extended 3 px towards
/// the node. Seen from the crossing, which lies beyond the meeting point,
/// membranes look steeper than they leave, so the model's offset comes out
/// short by about 0.2 σ on straight membranes (the tests below). Read from
/// the meeting point itself (a fixed point), or with the fitted curves
/// themselves in the model, the offset is right on straight blurred lines
/// (±0.1 px) but overshoots by 0.5–1 px on the renderer's fixtures, whose
/// rims curve within a pixel or two of the junction and whose branch fits
/// there are pulled towards the bright interface by the sub-pixel centroid
/// (sigmoids 9–13/16 instead of 15/16): the crossing's view is the
/// measured compromise.
fn leaving_direction(m: &MembraneCurve, from: [f64; 2], r: f64) -> Option<[f64; 2]> {
    let [a, b] = m.span();
    let a = a - 3.0 * (b - a).signum();
    let q = (0..=40)
        .map(|k| m.at(a + (b - a) * k as f64 / 40.0))
        .min_by(|p, q| {
            (dist(*p, from) - r)
                .abs()
                .total_cmp(&(dist(*q, from) - r).abs())
        })?;
    unit(sub(q, from))
}

fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

fn unit(v: [f64; 2]) -> Option<[f64; 2]> {
    let l = v[0].hypot(v[1]);
    (l > 0.0).then(|| [v[0] / l, v[1] / l])
}

fn dist(p: [f64; 2], q: [f64; 2]) -> f64 {
    (p[0] - q[0]).hypot(p[1] - q[1])
}

/// `dist(p, q) <= r` without the root, for the all-pairs scans over
/// outline pixels (which made these scans the costliest part of the end
/// bound). Equal to it wherever d² and r² are exact, as they are for the
/// pixel-centre coordinates these scans see.
fn within(p: [f64; 2], q: [f64; 2], r: f64) -> bool {
    let (dx, dy) = (p[0] - q[0], p[1] - q[1]);
    dx.abs() <= r && dy.abs() <= r && dx * dx + dy * dy <= r * r
}

/// Unit normal of the segment `a → b`.
fn normal(a: [f64; 2], b: [f64; 2]) -> Option<[f64; 2]> {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len = dx.hypot(dy);
    (len > 0.0).then(|| [-dy / len, dx / len])
}

/// The element at index n / 2 of `v` ordered by `total_cmp` (the upper of
/// the two middle ones for even n), found by selection: elements equal
/// under `total_cmp` have the same bits, so it is the sort's element.
/// Reorders `v`.
fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mid = v.len() / 2;
    Some(*v.select_nth_unstable_by(mid, f64::total_cmp).1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_is_the_sorted_middle_bit_for_bit() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let specials = [0.0, -0.0, f64::NAN, -f64::NAN, f64::INFINITY, 1.0, 1.0];
        for _ in 0..3000 {
            let n = (next() % 40) as usize;
            let v: Vec<f64> = (0..n)
                .map(|_| match next() % 4 {
                    0 => specials[(next() % specials.len() as u64) as usize],
                    1 => (next() % 5) as f64,
                    _ => f64::from_bits(next() >> 2) - 1.0,
                })
                .collect();
            let mut sorted = v.clone();
            sorted.sort_by(f64::total_cmp);
            let reference = sorted.get(n / 2).copied();
            let mut w = v.clone();
            assert_eq!(
                median(&mut w).map(f64::to_bits),
                reference.map(f64::to_bits)
            );
        }
    }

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
            background: 10.0,
            sigma_px: 1.2,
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
            background: 10.0,
            sigma_px: 1.2,
        };
        let curve = |s: f64| [s, 20.0];
        assert!(end_along(&g, &curve, 36.0, 50.0, 0.25, &levels).is_none());
    }

    /// Membranes as line integrals of a Gaussian PSF (splats every 0.05 px,
    /// the way a renderer draws them, independent of the closed form the
    /// model uses): a double membrane along y = 30 from x = 0 to the meeting
    /// point (x_m, 30), and single ones leaving it at the angles `leaving`
    /// (degrees from +x). Background 10, single peak 100.
    fn meeting_image(x_m: f64, sigma: f64, leaving: &[f64]) -> Gray {
        let (w, h) = (70, 60);
        let mut g = Gray::zeros(w, h);
        let m = [x_m, 30.0];
        let mut segs = vec![([0.0, 30.0], [-1.0, 0.0], x_m, 2.0)];
        segs.extend(leaving.iter().map(|a| {
            let a = a.to_radians();
            (m, [a.cos(), a.sin()], 40.0, 1.0)
        }));
        let ds = 0.05;
        let norm = ds / (2.0 * std::f64::consts::PI).sqrt() / sigma;
        for y in 0..h {
            for x in 0..w {
                let p = [x as f64, y as f64];
                let mut v = 0.0;
                for &(_, d, len, amp) in &segs {
                    // Every segment starts at the meeting point.
                    for k in 0..(len / ds) as usize {
                        let t = (k as f64 + 0.5) * ds;
                        let q = [m[0] + t * d[0], m[1] + t * d[1]];
                        let r2 = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
                        v += amp * norm / sigma * (-0.5 * r2 / (sigma * sigma)).exp() * sigma;
                    }
                }
                g.data[y * w + x] = (10.0 + 100.0 * v) as f32;
            }
        }
        g
    }

    /// Points along a leaving membrane between `from` and `to` px from the meeting point.
    fn along(x_m: f64, angle: f64, from: f64, to: f64) -> Vec<[f64; 2]> {
        let a = angle.to_radians();
        let n = ((to - from) / 0.5) as usize;
        (0..=n)
            .map(|k| from + 0.5 * k as f64)
            .map(|r| [x_m + r * a.cos(), 30.0 + r * a.sin()])
            .collect()
    }

    /// (meeting point found − true, crossing − true) along x, and the measured σ.
    fn find_meeting(x_m: f64, sigma: f64, leaving: &[f64]) -> (f64, f64, f64) {
        let g = meeting_image(x_m, sigma, leaving);
        // The interface from its end inwards, on the pixel grid's columns.
        let mut poly = vec![[x_m, 30.0]];
        poly.extend((2..x_m.floor() as usize).rev().map(|x| [x as f64, 30.0]));
        let outlines: Vec<Vec<[f64; 2]>> =
            leaving.iter().map(|&a| along(x_m, a, 6.0, 22.0)).collect();
        let refs: Vec<&[[f64; 2]]> = outlines.iter().map(|o| o.as_slice()).collect();
        let levels = RidgeLevels::measure(&g, &poly, &refs, 10.0).unwrap();
        // The membranes as the junction's branch fits see them (2–8 px out).
        let lines: Vec<MembraneCurve> = leaving
            .iter()
            .map(|&a| MembraneCurve::fit(&along(x_m, a, 2.0, 8.0)).unwrap())
            .collect();
        let b = EndBound::of(&g, &poly, &levels, &lines).unwrap();
        let half = end_along(&g, &|s| [s, 30.0], x_m - 7.0, x_m + 5.0, 0.25, &levels).unwrap();
        assert!((b.point()[1] - 30.0).abs() < 0.05, "{:?}", b.point());
        (b.point()[0] - x_m, half - x_m, levels.sigma_px)
    }

    #[test]
    fn the_blur_is_read_off_the_free_membranes() {
        for sigma in [1.0, 1.4, 1.8] {
            let (_, _, s) = find_meeting(30.0, sigma, &[55.0, -55.0]);
            assert!((s / sigma - 1.0).abs() < 0.1, "σ {sigma}: measured {s}");
        }
    }

    #[test]
    fn the_meeting_point_of_membranes_leaving_at_55_degrees_is_found_at_any_blur_and_shift() {
        for sigma in [1.0, 1.4, 1.8] {
            for x_m in [30.0, 30.25, 30.5, 30.75] {
                let (found, crossing, _) = find_meeting(x_m, sigma, &[55.0, -55.0]);
                // The crossing alone lies most of a σ beyond: the correction matters.
                assert!(
                    crossing > 0.6 * sigma,
                    "σ {sigma} x {x_m}: crossing {crossing}"
                );
                // What is left is the directions' bias (see `leaving_direction`).
                assert!(
                    found > -0.1 && found < 0.25 * sigma,
                    "σ {sigma} x {x_m}: {found} (crossing {crossing})"
                );
            }
        }
    }

    #[test]
    fn the_meeting_point_is_found_where_one_membrane_continues_the_interface() {
        for sigma in [1.0, 1.4, 1.8] {
            for leaving in [[0.0, 90.0], [15.0, -100.0]] {
                let (found, crossing, _) = find_meeting(30.25, sigma, &leaving);
                assert!(
                    crossing > 0.6 * sigma,
                    "σ {sigma} {leaving:?}: crossing {crossing}"
                );
                assert!(
                    found > -0.1 && found < 0.25 * sigma,
                    "σ {sigma} {leaving:?}: {found} (crossing {crossing})"
                );
            }
        }
    }
}
