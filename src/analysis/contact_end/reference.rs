//! The straightforward forms of the end bound's measurements (every
//! sample bounds-checked, all-pairs scans, profiles read in full), kept to
//! test the fast ones against: they must give the same numbers.

use super::super::subpixel::bilinear;
use super::*;
use crate::raster::Gray;

fn ridge_peak_slow(img: &Gray, p: [f64; 2], n: [f64; 2]) -> Option<f64> {
    ridge_peak_of(&|q| bilinear(img, q[0], q[1]), p, n)
}

fn measure_slow(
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
    let far_from_ends = |p: &[f64; 2]| dist(*p, a) > END_MARGIN_PX && dist(*p, b) > END_MARGIN_PX;
    let mut double: Vec<f64> = (1..n - 1)
        .filter(|&i| far_from_ends(&interface[i]))
        .filter_map(|i| {
            ridge_peak_slow(
                img,
                interface[i],
                normal(interface[i - 1], interface[i + 1])?,
            )
        })
        .collect();
    let free = |p: &[f64; 2]| !interface.iter().any(|q| within(*p, *q, FREE_CLEARANCE_PX));
    let mut single: Vec<f64> = outlines
        .iter()
        .flat_map(|o| o.iter())
        .filter(|p| free(p))
        .filter_map(|&p| {
            let h = ridge_peak_slow(img, p, [1.0, 0.0])?;
            let v = ridge_peak_slow(img, p, [0.0, 1.0])?;
            Some(h.max(v))
        })
        .collect();
    let mut sigmas: Vec<f64> = outlines
        .iter()
        .flat_map(|o| membrane_sigmas_slow(img, o, &free, background))
        .collect();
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

fn membrane_sigmas_slow(
    img: &Gray,
    outline: &[[f64; 2]],
    keep: &dyn Fn(&[f64; 2]) -> bool,
    background: f64,
) -> Vec<f64> {
    let half_n = (PROFILE_PX / PROFILE_STEP_PX) as i32;
    let mut out = Vec::new();
    for &p in outline.iter().filter(|p| keep(p)) {
        let near: Vec<[f64; 2]> = outline
            .iter()
            .copied()
            .filter(|q| within(p, *q, NORMAL_RADIUS_PX))
            .collect();
        let Some(n) = principal_normal(&near) else {
            continue;
        };
        let at = |k: i32| {
            let t = k as f64 * PROFILE_STEP_PX;
            bilinear(img, p[0] + t * n[0], p[1] + t * n[1])
        };
        let Some(prof) = (-half_n..=half_n).map(at).collect::<Option<Vec<f64>>>() else {
            continue;
        };
        if let Some(hw) = half_width_slow(&prof, background) {
            out.push(hw / HWHM_PER_SIGMA);
        }
    }
    out
}

/// Half width at half maximum above `background` of a profile sampled
/// every `PROFILE_STEP_PX` and centred on its middle sample (pixels): the
/// peak searched within `PEAK_SEARCH_PX` of the middle, each side's fall to
/// the half level interpolated linearly. `None` unless both sides fall
/// inside the profile.
fn half_width_slow(prof: &[f64], background: f64) -> Option<f64> {
    let c = prof.len() / 2;
    let peak_n = ((PEAK_SEARCH_PX / PROFILE_STEP_PX) as usize).min(c);
    let pk = (c - peak_n..=c + peak_n).max_by(|&i, &j| prof[i].total_cmp(&prof[j]))?;
    if prof[pk] <= background {
        return None;
    }
    let half = 0.5 * (prof[pk] + background);
    let side = |dir: isize| -> Option<f64> {
        let mut i = pk as isize;
        loop {
            let j = i + dir;
            let v = *prof.get(usize::try_from(j).ok()?)?;
            if v < half {
                let f = (prof[i as usize] - half) / (prof[i as usize] - v);
                return Some((i as f64 + dir as f64 * f - pk as f64).abs() * PROFILE_STEP_PX);
            }
            i = j;
        }
    };
    Some(0.5 * (side(-1)? + side(1)?))
}

fn crossing_slow(
    sample: Sampler,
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
        ridge_peak_of(sample, curve(s), normal(p0, p1)?)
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

/// Seeded uniform numbers in [0, 1).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Two overlapping cells: rims of radius `r` (single membranes) around
/// `c0` and `c1`, a double membrane on their common chord, noise; their
/// outlines (rim pixels in raster order, or shuffled) and the interface
/// (sub-pixel points along the chord).
struct Scene {
    img: Gray,
    outlines: Vec<Vec<[f64; 2]>>,
    interface: Vec<[f64; 2]>,
    background: f64,
}

fn scene(rng: &mut Rng) -> Scene {
    let (w, h) = (
        40 + (rng.next() * 20.0) as usize,
        36 + (rng.next() * 20.0) as usize,
    );
    let r = 7.0 + 4.0 * rng.next();
    // Near the border sometimes, so that samples fall outside.
    let cy = if rng.next() < 0.3 {
        r * 0.5
    } else {
        h as f64 * (0.35 + 0.3 * rng.next())
    };
    let cx = w as f64 * (0.45 + 0.1 * rng.next());
    let half_gap = r * (0.6 + 0.2 * rng.next());
    let centres = [[cx - half_gap, cy], [cx + half_gap, cy]];
    let chord_half = (r * r - half_gap * half_gap).sqrt();
    let sigma = 0.9 + 0.8 * rng.next();
    let background = 10.0 + 20.0 * rng.next();
    let double_amp = 1.3 + 0.9 * rng.next();
    let mut img = Gray::zeros(w, h);
    for y in 0..h {
        for x in 0..w {
            let p = [x as f64, y as f64];
            let g = |d: f64| (-0.5 * (d / sigma).powi(2)).exp();
            let mut v = 0.0;
            for (k, c) in centres.iter().enumerate() {
                let other = centres[1 - k];
                let rim = (dist(p, *c) - r).abs();
                // Rims end where they enter the other cell.
                if dist(p, other) > r {
                    v += g(rim);
                }
            }
            let along = (p[1] - cy).abs();
            if along <= chord_half {
                v += double_amp * g(p[0] - cx);
            }
            let noise = 6.0 * (rng.next() - 0.5);
            img.data[y * w + x] = (background + 100.0 * v + noise) as f32;
        }
    }
    let mut outlines: Vec<Vec<[f64; 2]>> = centres
        .iter()
        .map(|c| {
            let mut o = Vec::new();
            for y in 0..h {
                for x in 0..w {
                    let p = [x as f64, y as f64];
                    if (dist(p, *c) - r).abs() < 0.75 {
                        o.push(p);
                    }
                }
            }
            o
        })
        .collect();
    if rng.next() < 0.25 {
        // Out of raster order: the scans' fallback.
        for o in &mut outlines {
            for i in (1..o.len()).rev() {
                o.swap(i, (rng.next() * (i + 1) as f64) as usize);
            }
        }
    }
    let n = (2.0 * chord_half) as usize + 1;
    let interface = (0..=n)
        .map(|i| {
            let y = cy - chord_half + 2.0 * chord_half * i as f64 / n as f64;
            [cx + 0.6 * (rng.next() - 0.5), y + 0.3 * (rng.next() - 0.5)]
        })
        .collect();
    Scene {
        img,
        outlines,
        interface,
        background,
    }
}

#[test]
fn the_levels_equal_the_all_pairs_measurement() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut measured = 0;
    for _ in 0..300 {
        let s = scene(&mut rng);
        let refs: Vec<&[[f64; 2]]> = s.outlines.iter().map(|o| o.as_slice()).collect();
        let slow = measure_slow(&s.img, &s.interface, &refs, s.background);
        assert_eq!(
            RidgeLevels::measure(&s.img, &s.interface, &refs, s.background),
            slow
        );
        // One memo serving several interfaces (a rouleau's inner cells):
        // a shortened interface, then the first again, cells swapped.
        let shared = FreeMembranes::new(&s.img, refs.iter().copied(), s.background);
        let short = &s.interface[1..s.interface.len() - 1];
        assert_eq!(
            shared.levels(short, &[0, 1]),
            measure_slow(&s.img, short, &refs, s.background)
        );
        assert_eq!(shared.levels(&s.interface, &[1, 0]), slow);
        measured += slow.is_some() as usize;
    }
    assert!(measured > 100, "{measured} of 300 measured");
}

#[test]
fn ridge_peaks_and_crossings_equal_the_full_profiles() {
    let mut rng = Rng(0xd1b5_4a32_d192_ed03);
    let mut found = 0;
    for _ in 0..300 {
        let s = scene(&mut rng);
        // Outwards from the top end of the interface, with a little bend.
        let [x, top] = s.interface[0];
        let bend = 0.02 * (rng.next() - 0.5);
        let curve = move |t: f64| [x + bend * t * t, top - t];
        let reach = [-7.0 + 2.0 * rng.next(), 5.0];
        let half = 0.5 * (s.background + 100.0) + 100.0 * rng.next();
        let fast = crossing(&|p, n| ridge_peak(&s.img, p, n), &curve, reach, 0.25, half);
        let slow = crossing_slow(&|q| bilinear(&s.img, q[0], q[1]), &curve, reach, 0.25, half);
        assert_eq!(fast, slow);
        found += fast.is_some() as usize;
        for p in s.outlines[0].iter().take(40) {
            let n = [rng.next() - 0.5, rng.next() - 0.5];
            assert_eq!(ridge_peak(&s.img, *p, n), ridge_peak_slow(&s.img, *p, n));
        }
    }
    assert!(found > 50, "{found} of 300 crossings");
    // The model's crossing too.
    for k in 0..50 {
        let levels = RidgeLevels {
            double: 200.0 + k as f64,
            single: 110.0,
            background: 10.0,
            sigma_px: 0.8 + 0.03 * k as f64,
        };
        let a = (30.0 + k as f64).to_radians();
        let leaving = [[a.cos(), a.sin()], [a.cos(), -a.sin()]];
        let fast = crossing_offset(&levels, &leaving, [-7.0, 5.0], 0.25);
        let (d, si, b, sg) = (
            levels.double,
            levels.single,
            levels.background,
            levels.sigma_px,
        );
        let model = |p: [f64; 2]| -> Option<f64> {
            let free: f64 = leaving.iter().map(|&v| ray(p, v, sg)).sum();
            Some(b + (d - b) * ray(p, [-1.0, 0.0], sg) + (si - b) * free)
        };
        let slow = crossing_slow(&model, &|t| [t, 0.0], [-7.0, 5.0], 0.25, levels.half());
        assert!(fast.is_some());
        assert_eq!(fast, slow);
    }
}
