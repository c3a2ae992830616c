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
//! level ([`super::end_along`]); the longest such extension is taken.
//! There the arriving double membrane continues as one single membrane (the
//! partner's outer membrane; the tongue folds back onto itself), and on that
//! model the crossing is the meeting point itself: at the meeting point the
//! double membrane shows half its level and the continuing single one half
//! of its own, which sum to the half level (the model of
//! [`super::crossing_offset`] with one membrane leaving straight on).
//!
//! A free membrane leaving an ordinary junction is single: clear of the
//! junction its ridge is below the half level, and nothing changes.

use super::{end_along, RidgeLevels, ACROSS_PX};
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
/// interface (pixels, ordered from that end), `continuation` the refined
/// pixels of the branch continuing it (ordered away from the junction).
/// Returned ordered outwards, the last being the new end; `None` when the
/// ridge is below the half level once clear of the junction.
pub(crate) fn extension(
    image: &Gray,
    poly: &[[f64; 2]],
    continuation: &[[f64; 2]],
    levels: &RidgeLevels,
) -> Option<Vec<[f64; 2]>> {
    let end = *poly.first()?;
    let mut path = vec![end];
    path.extend(
        continuation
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
    let s_half = end_along(image, &at, s_clear, total, STEP_PX, levels)?;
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
