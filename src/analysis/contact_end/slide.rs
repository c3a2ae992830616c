//! The ends of an interface on an image, after the skeleton's junctions:
//! the meeting-point bounds of [`super::EndBound`] clip the interface, then
//! each end slides along the fitted sine (λ of the first fit) to the point
//! closest to the other membranes leaving its junction, clamped to the
//! bound, for a few rounds. The sine uses every interface point, so it
//! extrapolates the last pixels into the junction, where the thinning is
//! distorted, better than any local fit.

use super::continuation::extension;
use super::{EndBound, FreeMembranes, RidgeLevels};
use crate::analysis::aggregate::{lines_cost, FoundInterface, Line};
use crate::analysis::grid_search::first_minimum;
use crate::measure::contact_zone::{fitted_wavelength_um, MeasureSettings};
use crate::measure::frame::Frame;
use crate::measure::sine_fit::SineFitter;
use crate::raster::Gray;

/// Rounds of sliding the interface's ends along the fitted sine to the
/// membranes leaving its junctions.
const END_ROUNDS: usize = 8;
/// Farthest an end may slide from its refined junction (pixels).
const END_SLIDE_PX: f64 = 3.0;
/// Steps of a slide's search over its interval (candidates: one more).
const SLIDE_STEPS: usize = 120;
/// Every how many candidates the slide's coarse pass takes (see
/// [`first_minimum`]: the lines' cost is smooth on this scale, 0.2 px).
const SLIDE_COARSE_STRIDE: usize = 4;

/// The ends of one interface (µm). They start at the refined junctions; then,
/// a few times, each end slides along the fitted sine to the point closest
/// to the other membranes leaving that junction (the sine uses every
/// interface point, so it extrapolates the last pixels into the junction,
/// where the thinning is distorted, better than any local fit), and the fit
/// is redone. With `bound_on` (the denoised page and its cells' free membranes),
/// no end goes beyond the meeting point of the interface's two membranes
/// ([`EndBound`]): points beyond it are dropped, and a slide that ends
/// beyond it is clamped to it. Where one membrane continues the interface
/// tangentially, nothing else stops the slide along it.
pub(crate) fn place_ends(
    f: &FoundInterface,
    refs: &[&[[f64; 2]]],
    bound_on: Option<(&Gray, &FreeMembranes)>,
    pixel_um: f64,
    diameter_um: f64,
    settings: &MeasureSettings,
) -> Option<Vec<[f64; 2]>> {
    let to_um = |p: &[f64; 2]| [p[0] * pixel_um, p[1] * pixel_um];
    let to_px = |p: &[f64; 2]| [p[0] / pixel_um, p[1] / pixel_um];
    let mut poly_px = f.polyline_px.clone();
    let mut lines_px: [&[Line]; 2] = [&f.end_lines_px[0], &f.end_lines_px[1]];
    let levels = bound_on.and_then(|(image, free)| {
        free.levels(&f.polyline_px, &f.cells)
            .map(|levels| (image, levels))
    });
    let mut bounds = match levels {
        Some((image, levels)) => end_bounds(image, f, &levels),
        None => [None, None],
    };
    // Where the contact goes on along a fused membrane, the end found there
    // is the meeting point: neither bounded nor slid to the skeleton's lines.
    if let Some((image, levels)) = levels {
        for k in 0..2 {
            if k == 1 {
                poly_px.reverse();
            }
            let longest = f.continuations[k]
                .iter()
                .filter_map(|c| extension(image, &poly_px, c, &levels))
                .max_by_key(|e| e.len());
            if let Some(ext) = longest {
                poly_px.splice(0..0, ext.into_iter().rev());
                lines_px[k] = &[];
                bounds[k] = None;
            }
            if k == 1 {
                poly_px.reverse();
            }
        }
    }
    let mut points: Vec<[f64; 2]> = poly_px.iter().map(to_um).collect();
    clip_to_bounds(&mut points, &bounds, pixel_um);
    if points.len() < 4 {
        return Some(points);
    }
    // The slides use the first fit's wavelength (one linear solve per round);
    // the final measurement redoes the full fit.
    let wavelength = fitted_wavelength_um(&points, refs, diameter_um, settings).ok()?;
    let start = [points[0], points[points.len() - 1]];
    // The candidates' abscissae and curve heights, reused across rounds.
    let mut xs: Vec<f64> = Vec::with_capacity(SLIDE_STEPS + 1);
    let mut ys_buf = [0.0f64; SLIDE_STEPS + 1];
    for _ in 0..END_ROUNDS {
        let Some(frame) = Frame::of(&points, settings.frame) else {
            break;
        };
        let Some(fitter) = SineFitter::new(&frame.localize(&points)) else {
            break;
        };
        let fit = fitter.fit_fixed(wavelength);
        let n = points.len();
        let mut moved: f64 = 0.0;
        for (k, lines) in lines_px.iter().enumerate() {
            if lines.len() < 2 {
                continue;
            }
            let (end, inner) = if k == 0 { (0, 1) } else { (n - 1, n - 2) };
            let x_end = frame.to_local(points[end])[0];
            let x_inner = frame.to_local(points[inner])[0];
            let reach = END_SLIDE_PX * pixel_um;
            // Stay on the end's side of its inner neighbour.
            let (lo, hi) = if x_end <= x_inner {
                (
                    x_end - reach,
                    x_end.max(x_inner - 0.1 * pixel_um).min(x_end + reach),
                )
            } else {
                (
                    x_end.min(x_inner + 0.1 * pixel_um).max(x_end - reach),
                    x_end + reach,
                )
            };
            let lo = lo.min(hi);
            // Never farther than the slide reach from where the end started.
            let s0 = start[k];
            // A candidate's distance from s0 is at least its distance along
            // the frame's axis: those too far along it are dropped before
            // the sine is evaluated (the margin covers rounding).
            let x_s0 = frame.to_local(s0)[0];
            xs.clear();
            xs.extend(
                (0..=SLIDE_STEPS)
                    .map(|i| lo + (hi - lo) * i as f64 / SLIDE_STEPS as f64)
                    .filter(|x| (x - x_s0).abs() <= reach * (1.0 + 1e-9)),
            );
            let ys = &mut ys_buf[..xs.len()];
            fit.eval_each(&xs, ys);
            let at = |j: usize| frame.to_global([xs[j], ys[j]]);
            let cost = |j: usize| {
                let p = at(j);
                within(p[0] - s0[0], p[1] - s0[1], reach).then(|| lines_cost(to_px(&p), lines))
            };
            let best = xs
                .len()
                .checked_sub(1)
                .and_then(|last| first_minimum(last, SLIDE_COARSE_STRIDE, cost))
                .map_or(points[end], |(j, _)| at(j));
            // Clamped, not constrained: the slide's minimum, wherever it
            // is, and the meeting point if that lies beyond it. A minimum
            // searched only short of the meeting point lands, when the
            // lines' cost is not unimodal (a membrane continuing the
            // interface), a pixel or two inside it.
            let best = match bounds[k] {
                Some(b) if b.beyond(to_px(&best)) => {
                    let q = b.point();
                    [q[0] * pixel_um, q[1] * pixel_um]
                }
                _ => best,
            };
            moved = moved.max((best[0] - points[end][0]).hypot(best[1] - points[end][1]));
            points[end] = best;
        }
        if moved < 0.01 * pixel_um {
            break;
        }
    }
    Some(points)
}

/// `dx.hypot(dy) <= reach`, with the square root and hypot's scaling
/// skipped unless the squared distance is within 1e-9 of the squared reach
/// (the squares' rounding is ~1e-16, so outside that band they decide as
/// hypot does; non-finite values fall through to hypot).
fn within(dx: f64, dy: f64, reach: f64) -> bool {
    let (d2, r2) = (dx * dx + dy * dy, reach * reach);
    if d2 < r2 * (1.0 - 1e-9) {
        true
    } else if d2 > r2 * (1.0 + 1e-9) {
        false
    } else {
        dx.hypot(dy) <= reach
    }
}

/// The bounds of the interface's two ends ([`EndBound`]), when the image
/// tells the interface's double membrane from the free ones.
fn end_bounds(image: &Gray, f: &FoundInterface, levels: &RidgeLevels) -> [Option<EndBound>; 2] {
    let mut rev = f.polyline_px.clone();
    rev.reverse();
    [
        EndBound::of(image, &f.polyline_px, levels, &f.end_lines_px[0]),
        EndBound::of(image, &rev, levels, &f.end_lines_px[1]),
    ]
}

/// Ends beyond their bound are moved onto it, and the points beyond it
/// dropped (points µm, bounds pixels); kept as they are when too few would remain.
fn clip_to_bounds(points: &mut Vec<[f64; 2]>, bounds: &[Option<EndBound>; 2], pixel_um: f64) {
    let to_px = |p: &[f64; 2]| [p[0] / pixel_um, p[1] / pixel_um];
    for (k, b) in bounds.iter().enumerate() {
        let Some(b) = b else { continue };
        if !b.beyond(to_px(&points[if k == 0 { 0 } else { points.len() - 1 }])) {
            continue;
        }
        let mut q: Vec<[f64; 2]> = points.clone();
        if k == 1 {
            q.reverse();
        }
        let inside: Vec<[f64; 2]> = q
            .iter()
            .copied()
            .skip_while(|p| b.beyond(to_px(p)))
            .collect();
        let bp = b.point();
        let mut new = vec![[bp[0] * pixel_um, bp[1] * pixel_um]];
        new.extend(inside);
        if new.len() >= 4 {
            if k == 1 {
                new.reverse();
            }
            *points = new;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn within_decides_as_hypot_does() {
        // Seeded offsets, many of them on the circle's edge to the last bits.
        let mut state = 0x4d59_5df4_d0f3_3173u64;
        let mut next = move || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..100_000 {
            let reach = 0.1 + 2.0 * next();
            let angle = 6.3 * next();
            let r = reach * (1.0 + (next() - 0.5) * [1.0, 1e-8, 1e-15][(next() * 3.0) as usize]);
            let (dx, dy) = (r * angle.cos(), r * angle.sin());
            assert_eq!(
                within(dx, dy, reach),
                dx.hypot(dy) <= reach,
                "{dx} {dy} {reach}"
            );
        }
        for (dx, dy) in [(f64::NAN, 0.0), (f64::INFINITY, 1.0), (0.0, 0.0)] {
            assert_eq!(within(dx, dy, 1.0), dx.hypot(dy) <= 1.0);
        }
    }
}
