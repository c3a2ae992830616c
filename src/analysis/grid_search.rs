//! The first minimum of a cost over an evenly spaced grid of candidates,
//! searched coarse to fine: every `stride`-th candidate first, then every
//! candidate within `stride − 1` of each coarse local minimum. The end
//! slides of the measurement (pipeline, "Measure one interface") search
//! 121 candidates of a sum of squared distances to the membrane curves,
//! which was the largest single cost of a page's measurement.
//!
//! The result is the full scan's whenever the full scan's first minimum
//! lies within `stride − 1` candidates of a coarse local minimum: true for
//! a cost that is smooth on the scale of `stride` candidates, whatever its
//! number of basins (each basin of the fine grid wider than the coarse
//! spacing holds a coarse local minimum next to its bottom). A basin
//! narrower than the coarse spacing can be missed; the tests compare the
//! two searches on costs of the measurement's kind.

/// Index and cost of the first smallest `cost(i)` over i = 0..=`last`,
/// where `None` excludes a candidate, by the coarse-to-fine search
/// (`stride` ≥ 1; 1 is the full scan). `None` if every candidate is
/// excluded. A coarse candidate whose coarse neighbour is excluded counts
/// as a local minimum on that side; when every coarse candidate is
/// excluded, the full scan is made.
pub(crate) fn first_minimum(
    last: usize,
    stride: usize,
    mut cost: impl FnMut(usize) -> Option<f64>,
) -> Option<(usize, f64)> {
    let stride = stride.max(1);
    let mut coarse: Vec<(usize, f64)> = Vec::with_capacity(last / stride + 2);
    let mut i = 0;
    loop {
        if let Some(c) = cost(i) {
            coarse.push((i, c));
        }
        if i == last {
            break;
        }
        i = (i + stride).min(last);
    }
    if stride == 1 {
        return first_of(coarse.into_iter());
    }
    if coarse.is_empty() {
        // Nothing to refine around: what the coarse pass missed, if
        // anything, only the full scan finds.
        return first_of((0..=last).filter_map(|i| cost(i).map(|c| (i, c))));
    }
    // A coarse neighbour that is excluded (not the next coarse candidate
    // in the list) or absent counts as higher; costs compare as the full
    // scan orders them (a NaN above every number).
    let below = |(at, c): (usize, f64), neighbour: Option<&(usize, f64)>| {
        neighbour.is_none_or(|&(i, cn)| i.abs_diff(at) > stride || c.total_cmp(&cn).is_le())
    };
    let mut fine = Vec::new();
    for k in 0..coarse.len() {
        let prev = k.checked_sub(1).map(|p| &coarse[p]);
        if !(below(coarse[k], prev) && below(coarse[k], coarse.get(k + 1))) {
            continue;
        }
        let at = coarse[k].0;
        let window = at.saturating_sub(stride - 1)..=(at + stride - 1).min(last);
        for j in window.filter(|&j| j % stride != 0 && j != last) {
            fine.extend(cost(j).map(|c| (j, c)));
        }
    }
    first_of(coarse.into_iter().chain(fine))
}

/// The candidate of least cost, the lower index among equal costs (the
/// full scan's "first minimum", whatever order they come in).
fn first_of(candidates: impl Iterator<Item = (usize, f64)>) -> Option<(usize, f64)> {
    candidates.min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The full scan, as `Iterator::min_by` gives it.
    fn full_scan(last: usize, cost: impl Fn(usize) -> Option<f64>) -> Option<(usize, f64)> {
        (0..=last)
            .filter_map(|i| cost(i).map(|c| (i, c)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
    }

    #[test]
    fn equals_the_full_scan_on_distances_to_curves() {
        // The slides' kind of cost, in pixels: a point moving along the
        // fitted sine (amplitude up to 10 px, λ from 40 px: curvature at
        // most 0.25 px⁻¹, so the disc of the reach cuts one arc of it),
        // its squared distances to two or three random lines summed,
        // candidates beyond the reach excluded.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(17);
        let mut evaluated = 0usize;
        for trial in 0..3000 {
            let (a, lambda, phi) = (
                rng.random_range(0.0..10.0),
                rng.random_range(40.0..200.0),
                rng.random_range(-3.0..3.0),
            );
            let lines: Vec<([f64; 2], [f64; 2])> = (0..rng.random_range(2..=3))
                .map(|_| {
                    let t: f64 = rng.random_range(0.0..std::f64::consts::PI);
                    let o = [rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0)];
                    (o, [t.cos(), t.sin()])
                })
                .collect();
            let (lo, hi) = (-3.0, 3.0);
            let reach = rng.random_range(1.0..3.5);
            let cost = |i: usize| {
                let x = lo + (hi - lo) * i as f64 / 120.0;
                let p = [x, a * (2.0 * std::f64::consts::PI * x / lambda + phi).sin()];
                if p[0].hypot(p[1] - a * phi.sin()) > reach {
                    return None;
                }
                Some(
                    lines
                        .iter()
                        .map(|(o, d)| ((p[0] - o[0]) * d[1] - (p[1] - o[1]) * d[0]).powi(2))
                        .sum(),
                )
            };
            let mut count = 0;
            let got = first_minimum(120, 4, |i| {
                count += 1;
                cost(i)
            });
            evaluated += count;
            assert_eq!(got, full_scan(120, cost), "trial {trial}");
        }
        // The point of it: about a third of the full scan's 121 per search.
        assert!(evaluated < 3000 * 50, "{} per search", evaluated / 3000);
    }

    #[test]
    fn stride_one_is_the_full_scan_and_ties_keep_the_first() {
        let flat = |_: usize| Some(1.0);
        assert_eq!(first_minimum(10, 1, flat), Some((0, 1.0)));
        assert_eq!(first_minimum(10, 4, flat), Some((0, 1.0)));
        let two = |i: usize| Some(((i as f64 - 3.0).abs()).min((i as f64 - 9.0).abs()));
        assert_eq!(first_minimum(12, 4, two), Some((3, 0.0)));
        assert_eq!(first_minimum(12, 1, two), full_scan(12, two));
        assert_eq!(first_minimum(5, 4, |_| None), None);
        // NaN costs order above every number, as in the full scan.
        let nan_edge = |i: usize| Some(if i < 8 { f64::NAN } else { i as f64 });
        assert_eq!(first_minimum(20, 4, nan_edge), full_scan(20, nan_edge));
        let nan_dip = |i: usize| {
            Some(if i == 8 {
                f64::NAN
            } else {
                (i as f64 - 6.0).abs()
            })
        };
        assert_eq!(first_minimum(20, 4, nan_dip), full_scan(20, nan_dip));
        // The last candidate is always among the coarse ones.
        assert_eq!(first_minimum(7, 4, |i| Some(-(i as f64))), Some((7, -7.0)));
        // A lone admissible candidate between two coarse ones: the full scan.
        let lone = |i: usize| (i == 6).then_some(0.0);
        assert_eq!(first_minimum(12, 4, lone), Some((6, 0.0)));
        // A region's edge next to an excluded coarse candidate is refined.
        let edge = |i: usize| (i <= 9).then_some(10.0 - i as f64);
        assert_eq!(first_minimum(20, 4, edge), Some((9, 1.0)));
    }
}
