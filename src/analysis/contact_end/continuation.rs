//! A contact that goes on past the skeleton's junction, along a membrane
//! that continues it tangentially.
//!
//! On a steep S shape (amplitude a sizeable fraction of the contact
//! length, up to the sine's drawable limit A ≈ 0.28 λ) one cell wraps a thin
//! tongue over its partner near each end of the contact: between the
//! interface and the tongue's own outer membrane its interior narrows to
//! nothing within the blur, the threshold closes it, and the skeleton
//! shows one line (interface and outer membrane fused) that the face
//! labelling sees as the partner's free membrane. The skeleton's junction
//! sits where the tongue opens, pixels short of where the two membranes
//! really part, and the interface's sides alone cannot tell.
//!
//! The ridge can: two membranes under the blur are about twice as bright
//! as one ([`super`]). So at each end every branch leaving the junction
//! that is not itself an interface is followed (the fused line may leave
//! at any angle: a steep S hooks at its ends). Its ridge is first read
//! where the ridge window clears the interface and the junction's blur
//! (`ACROSS_PX` + `CLEAR_SIGMAS` σ from every interface point); if it is
//! still above the half level there, the membranes have not parted yet,
//! and the contact extends to where the ridge first falls below the half
//! level ([`super::end_along`]), or, when every sample from there to the
//! branch's far end stays above it and the branch ends at the skeleton's
//! next node (not at the continuation's 30 px cut), to that node, where the
//! lines leaving the fused one begin (on the steepest S the fused line runs
//! from one node to the next); the longest such extension is taken.
//! There the arriving double membrane continues as one single membrane (the
//! partner's outer membrane; the tongue folds back onto itself), and on that
//! model the crossing is the meeting point itself: at the meeting point the
//! double membrane shows half its level and the continuing single one half
//! of its own, which sum to the half level (the model of
//! [`super::crossing_offset`] with one membrane leaving straight on).
//!
//! A free membrane leaving an ordinary junction is single: clear of the
//! junction its ridge is below the half level, and nothing changes.

use super::{end_along, normal, ridge_peak, RidgeLevels, ACROSS_PX};
use crate::analysis::aggregate::Continuation;
use crate::raster::Gray;

/// The ridge is first read this many blur σ (beyond the ridge window's
/// half width) from every interface point.
const CLEAR_SIGMAS: f64 = 2.0;
/// Interface points, from the end, that the clearance is measured from.
const NEAR_POINTS: usize = 40;
/// Sampling step along the continuation (pixels).
const STEP_PX: f64 = 0.25;
/// Continuation points this close to the interface's end are the
/// junction's distorted thinning and are skipped (pixels).
const SKIP_PX: f64 = 1.5;

/// The points that extend the interface at its first end: `poly` is the
/// interface (pixels, ordered from that end), `continuation` the branch
/// continuing it.
/// Returned ordered outwards, the last being the new end; `None` when the
/// ridge is below the half level once clear of the junction.
pub(crate) fn extension(
    image: &Gray,
    poly: &[[f64; 2]],
    continuation: &Continuation,
    levels: &RidgeLevels,
) -> Option<Vec<[f64; 2]>> {
    let end = *poly.first()?;
    let mut path = vec![end];
    path.extend(
        continuation
            .points_px
            .iter()
            .copied()
            .skip_while(|p| dist(*p, end) < SKIP_PX),
    );
    if path.len() < 3 {
        return None;
    }
    let cum: Vec<f64> = std::iter::once(0.0)
        .chain(path.windows(2).scan(0.0, |s, w| {
            *s += dist(w[0], w[1]);
            Some(*s)
        }))
        .collect();
    let total = *cum.last()?;
    let at = |s: f64| point_at(&path, &cum, s);
    // Clear of the junction: the ridge window there still sees the
    // interface's own double ridge and its blur.
    let clear = ACROSS_PX + CLEAR_SIGMAS * levels.sigma_px;
    let near = &poly[..poly.len().min(NEAR_POINTS)];
    let s_clear = (0..)
        .map(|k| k as f64 * STEP_PX)
        .take_while(|&s| s <= total)
        .find(|&s| near.iter().all(|&q| dist(at(s), q) >= clear))?;
    let s_half = match end_along(image, &at, s_clear, total, STEP_PX, levels) {
        Some(s) => s,
        // Still double where the branch meets the skeleton's next node:
        // the membranes part there (the node is where the lines leaving
        // the fused one begin), so the contact runs to it.
        None if continuation.reaches_node && fused_along(image, &at, s_clear, total, levels) => {
            total
        }
        None => return None,
    };
    let mut out: Vec<[f64; 2]> = path
        .iter()
        .zip(&cum)
        .skip(1)
        .take_while(|(_, &s)| s < s_half - 0.5)
        .map(|(p, _)| *p)
        .collect();
    out.push(at(s_half));
    Some(out)
}

/// Whether the ridge of the path `at` is above the half level at every
/// sample from `s_from` to `s_to` (a sample that cannot be read is not).
fn fused_along(
    image: &Gray,
    at: &dyn Fn(f64) -> [f64; 2],
    s_from: f64,
    s_to: f64,
    levels: &RidgeLevels,
) -> bool {
    let h = 0.5 * STEP_PX;
    let steps = ((s_to - s_from) / STEP_PX).floor().max(0.0) as usize;
    (0..=steps).all(|k| {
        let s = (s_from + k as f64 * STEP_PX).min(s_to);
        normal(at((s - h).max(0.0)), at(s + h))
            .and_then(|n| ridge_peak(image, at(s), n))
            .is_some_and(|v| v >= levels.half())
    })
}

/// The point at arclength `s` along `path` (cumulative lengths `cum`),
/// clamped to its ends.
fn point_at(path: &[[f64; 2]], cum: &[f64], s: f64) -> [f64; 2] {
    let k = cum.partition_point(|&c| c <= s).clamp(1, path.len() - 1);
    let (a, b) = (path[k - 1], path[k]);
    let len = cum[k] - cum[k - 1];
    let f = if len > 0.0 {
        ((s - cum[k - 1]) / len).clamp(0.0, 1.0)
    } else {
        0.0
    };
    [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])]
}

fn dist(p: [f64; 2], q: [f64; 2]) -> f64 {
    (p[0] - q[0]).hypot(p[1] - q[1])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Membranes as line integrals of a Gaussian PSF (splats every 0.05 px,
    /// as a renderer draws them): each segment `(a, b, peak)` with its peak
    /// in units of a single membrane's. Background 10, single peak ≈ 100.
    fn image(segments: &[([f64; 2], [f64; 2], f64)], sigma: f64) -> Gray {
        let (w, h) = (50, 50);
        let mut g = Gray::zeros(w, h);
        let ds = 0.05;
        let norm = ds / ((2.0 * std::f64::consts::PI).sqrt() * sigma);
        for y in 0..h {
            for x in 0..w {
                let p = [x as f64, y as f64];
                let mut v = 0.0;
                for &(a, b, peak) in segments {
                    let len = dist(a, b);
                    for k in 0..(len / ds) as usize {
                        let t = (k as f64 + 0.5) * ds / len;
                        let q = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
                        let r2 = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
                        v += peak * norm * (-0.5 * r2 / (sigma * sigma)).exp();
                    }
                }
                g.data[y * w + x] = (10.0 + 100.0 * v) as f32;
            }
        }
        g
    }

    fn points(a: [f64; 2], b: [f64; 2]) -> Vec<[f64; 2]> {
        let n = (dist(a, b) / 0.5) as usize;
        (0..=n)
            .map(|k| {
                let t = k as f64 / n as f64;
                [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
            })
            .collect()
    }

    /// A branch from `a` to `b` that ends at its node.
    fn branch(a: [f64; 2], b: [f64; 2]) -> Continuation {
        Continuation {
            points_px: points(a, b),
            reaches_node: true,
        }
    }

    const LEVELS: RidgeLevels = RidgeLevels {
        double: 210.0,
        single: 110.0,
        background: 10.0,
        sigma_px: 1.3,
    };

    /// A steep S's end: the interface (double) runs along y = 30 to the
    /// skeleton's junction at (30, 30), hooks up at a right angle still
    /// double (the closed tongue) to the meeting point (30, y_m), and goes
    /// on single; the partner's free membrane leaves the junction at 60°.
    /// The image, the interface from its end, and the two branches at the junction.
    type Hook = (Gray, Vec<[f64; 2]>, Continuation, Continuation);

    fn hook(y_m: f64) -> Hook {
        let j = [30.0, 30.0];
        let free_end = [30.0 + 15.0 * 0.5, 30.0 + 15.0 * 0.866];
        let g = image(
            &[
                ([2.0, 30.0], j, 2.0),
                (j, [30.0, y_m], 2.0),
                ([30.0, y_m], [30.0, 2.0], 1.0),
                (j, free_end, 1.0),
            ],
            LEVELS.sigma_px,
        );
        let poly = points(j, [5.0, 30.0]);
        (g, poly, branch(j, [30.0, 2.0]), branch(j, free_end))
    }

    #[test]
    fn a_fused_membrane_carries_the_contact_to_where_the_membranes_part() {
        for y_m in [20.0, 21.5, 23.25] {
            let (g, poly, up, _) = hook(y_m);
            let ext = extension(&g, &poly, &up, &LEVELS).unwrap();
            let end = ext[ext.len() - 1];
            // The meeting point by construction, within a quarter pixel
            // across and half a pixel (≈ 0.4 σ) along.
            assert!((end[0] - 30.0).abs() < 0.25, "{y_m}: {end:?}");
            assert!((end[1] - y_m).abs() < 0.5, "{y_m}: {end:?}");
            // Ordered outwards from the old end.
            assert!(ext.windows(2).all(|w| w[1][1] <= w[0][1] + 1e-9), "{ext:?}");
        }
    }

    #[test]
    fn a_single_free_membrane_is_no_continuation() {
        let (g, poly, _, free) = hook(20.0);
        assert!(extension(&g, &poly, &free, &LEVELS).is_none());
        // Nor a single membrane continuing the interface straight on (a bulge's rim).
        let j = [30.0, 30.0];
        let g = image(
            &[
                ([2.0, 30.0], j, 2.0),
                (j, [48.0, 30.0], 1.0),
                (j, [30.0, 48.0], 1.0),
            ],
            LEVELS.sigma_px,
        );
        let poly = points(j, [5.0, 30.0]);
        assert!(extension(&g, &poly, &branch(j, [48.0, 30.0]), &LEVELS).is_none());
    }

    /// The skeleton's branch stops (at its next node) while the membranes
    /// are still fused: the contact runs to the branch's end, not nowhere.
    #[test]
    fn a_branch_that_stays_fused_carries_the_contact_to_its_end() {
        let (g, poly, _, free) = hook(12.0);
        let j = [30.0, 30.0];
        let short = branch(j, [30.0, 19.0]);
        let ext = extension(&g, &poly, &short, &LEVELS).unwrap();
        let end = ext[ext.len() - 1];
        assert!(
            (end[0] - 30.0).abs() < 1e-9 && (end[1] - 19.0).abs() < 1e-9,
            "{end:?}"
        );
        // The same branch cut short of its node (the continuation's length
        // limit): where the membranes part is unknown, so no extension.
        let cut = Continuation {
            reaches_node: false,
            ..short
        };
        assert!(extension(&g, &poly, &cut, &LEVELS).is_none());
        // The free membrane at the same junction still is none.
        assert!(extension(&g, &poly, &free, &LEVELS).is_none());
    }
}
