//! Linear contrast stretch of the denoised page onto 0..=65535, the scale of
//! the 16-bit Otsu (paper, S.I. "Contact zone contour extraction": the raw
//! images were contrast enhanced; docs/design.md, "The image side" step 2): the two
//! percentiles come from a 4096-bin histogram of a 1-in-4 subsample (every
//! other pixel of every other row), and the map is counted into the page's
//! 16-bit histogram as it goes. The map and the histogram's bin indices run
//! in SSE2 where the build allows (`crate::simd`); the portable forms here
//! are what the scalar build runs, and the tests hold the two together.

use super::threshold::Histogram16;
use crate::raster::Gray;

/// A linear contrast stretch onto the 16-bit range: `v ↦ clamp((v − lo)·k, 0, 65535)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Stretch {
    /// Intensity mapped to 0.
    pub(crate) lo: f32,
    /// Scale (65535 / (hi − lo)).
    pub(crate) k: f32,
}

impl Stretch {
    /// The stretch putting the `lo_pct` percentile at 0 and the `hi_pct`
    /// percentile at 65535, percentiles from a 4096-bin histogram of every
    /// other pixel of every other row. `None` for a constant image.
    pub(crate) fn of(img: &Gray, lo_pct: f64, hi_pct: f64) -> Option<Stretch> {
        let mut range = SubsampleRange::new();
        for y in (0..img.height).step_by(2) {
            range.add_row(&img.data[y * img.width..(y + 1) * img.width]);
        }
        Stretch::of_ranged(img, &range, lo_pct, hi_pct)
    }

    /// [`Stretch::of`] with the subsample's range already taken: `range`
    /// was given rows 0, 2, 4, … of `img` in that order.
    fn of_ranged(img: &Gray, range: &SubsampleRange, lo_pct: f64, hi_pct: f64) -> Option<Stretch> {
        // The subsample, read in place (no copy of it), row by row.
        let (w, h) = (img.width, img.height);
        let rows = || {
            (0..h)
                .step_by(2)
                .map(move |y| &img.data[y * w..(y + 1) * w])
        };
        let (min, max, count) = range.finish();
        if !(max > min) {
            return None;
        }
        const BINS: usize = 4096;
        let scale = (BINS - 1) as f32 / (max - min);
        let hist = subsample_histogram::<BINS>(rows(), min, scale);
        let at = |pct: f64| -> f32 {
            let target = (pct / 100.0 * count as f64) as usize;
            let mut acc = 0;
            for (i, &c) in hist.iter().enumerate() {
                acc += c;
                if acc > target {
                    return min + i as f32 / scale;
                }
            }
            max
        };
        let (lo, mut hi) = (at(lo_pct), at(hi_pct) + 1.0 / scale);
        if !(hi > lo) {
            hi = max;
        }
        (hi > lo).then(|| Stretch {
            lo,
            k: 65535.0 / (hi - lo),
        })
    }

    /// [`Stretch::apply`] to every value of `data`, counted into `hist`
    /// as it goes: a block is mapped, then counted while it is still in
    /// the L1 cache, so the stretched page is not read back a second time.
    pub(crate) fn apply_counting(&self, data: &[f32], hist: &mut Histogram16) -> Vec<u16> {
        const BLOCK: usize = 2048;
        let mut out = vec![0u16; data.len()];
        for (o, d) in out.chunks_mut(BLOCK).zip(data.chunks(BLOCK)) {
            self.apply_slice(d, o);
            hist.add(o);
        }
        out
    }

    /// [`Stretch::apply`] of `src` into `out` (the shorter length); eight
    /// values at a time in SSE2 where the build allows (`simd::stretch8`).
    pub(crate) fn apply_slice(&self, src: &[f32], out: &mut [u16]) {
        let n = src.len().min(out.len());
        let (src, out) = (&src[..n], &mut out[..n]);
        #[cfg(all(feature = "simd", target_arch = "x86_64"))]
        {
            let mut s = src.chunks_exact(8);
            let mut o = out.chunks_exact_mut(8);
            for (s8, o8) in (&mut s).zip(&mut o) {
                crate::simd::stretch8(
                    self.lo,
                    self.k,
                    s8.try_into().unwrap(),
                    o8.try_into().unwrap(),
                );
            }
            for (&v, o) in s.remainder().iter().zip(o.into_remainder()) {
                *o = self.apply(v);
            }
        }
        #[cfg(not(all(feature = "simd", target_arch = "x86_64")))]
        for (&v, o) in src.iter().zip(out) {
            *o = self.apply(v);
        }
    }

    /// The stretched value of `v` (non-finite values map to 0).
    #[inline]
    pub(crate) fn apply(&self, v: f32) -> u16 {
        if v.is_finite() {
            ((v - self.lo) * self.k).clamp(0.0, 65535.0) as u16
        } else {
            0
        }
    }
}

/// Lanes of [`SubsampleRange`].
const LANES: usize = 8;

/// Smallest and largest finite value, and how many are finite, over every
/// other value of each row given (columns 0, 2, 4, …), taken row by row.
/// Eight running minima and maxima, one per lane, so the loop vectorises;
/// min and max do not depend on the order they are taken in, so this
/// equals the one-by-one scan.
#[derive(Debug, Clone)]
pub(crate) struct SubsampleRange {
    lo: [f32; LANES],
    hi: [f32; LANES],
    count: [u32; LANES],
    tail: (f32, f32, usize),
}

impl Default for SubsampleRange {
    fn default() -> Self {
        Self::new()
    }
}

impl SubsampleRange {
    /// No rows yet.
    pub(crate) fn new() -> Self {
        SubsampleRange {
            lo: [f32::INFINITY; LANES],
            hi: [f32::NEG_INFINITY; LANES],
            count: [0; LANES],
            tail: (f32::INFINITY, f32::NEG_INFINITY, 0),
        }
    }

    /// Take in the even columns of `row`.
    #[inline]
    pub(crate) fn add_row(&mut self, row: &[f32]) {
        let (lo, hi, count) = (&mut self.lo, &mut self.hi, &mut self.count);
        let mut blocks = row.chunks_exact(2 * LANES);
        for b in blocks.by_ref() {
            for l in 0..LANES {
                let v = b[2 * l];
                let finite = v.is_finite();
                lo[l] = lo[l].min(if finite { v } else { f32::INFINITY });
                hi[l] = hi[l].max(if finite { v } else { f32::NEG_INFINITY });
                count[l] += finite as u32;
            }
        }
        for &v in blocks.remainder().iter().step_by(2) {
            if v.is_finite() {
                let t = &mut self.tail;
                *t = (t.0.min(v), t.1.max(v), t.2 + 1);
            }
        }
    }

    /// The smallest and largest finite value and how many there were.
    fn finish(&self) -> (f32, f32, usize) {
        let min = self.lo.iter().fold(self.tail.0, |a, &b| a.min(b));
        let max = self.hi.iter().fold(self.tail.1, |a, &b| a.max(b));
        let n = self.count.iter().map(|&c| c as usize).sum::<usize>() + self.tail.2;
        (min, max, n)
    }
}

/// [`SubsampleRange`] of `rows`, in order.
#[cfg(test)]
fn subsample_range<'a>(rows: impl Iterator<Item = &'a [f32]>) -> (f32, f32, usize) {
    let mut range = SubsampleRange::new();
    for row in rows {
        range.add_row(row);
    }
    range.finish()
}

/// `BINS`-bin histogram of `(v − min)·scale` over the same subsample as
/// [`subsample_range`] (finite values only; every finite v lies in
/// [min, max] and `scale` = (BINS − 1)/(max − min), so the bin is in range
/// up to rounding, which the last bin takes). Four tables filled in turn
/// and summed at the end: the background falls into a few bins, and
/// back-to-back increments of one counter would each wait on the last one's
/// store. Non-finite values go to a discarded extra bin, so there is no branch.
fn subsample_histogram<'a, const BINS: usize>(
    rows: impl Iterator<Item = &'a [f32]>,
    min: f32,
    scale: f32,
) -> Vec<usize> {
    let mut parts = vec![0u32; 4 * (BINS + 1)];
    let (a, rest) = parts.split_at_mut(BINS + 1);
    let (b, rest) = rest.split_at_mut(BINS + 1);
    let (c, d) = rest.split_at_mut(BINS + 1);
    let bin = |v: f32| {
        let i = (((v - min) * scale) as usize).min(BINS - 1);
        if v.is_finite() {
            i
        } else {
            BINS
        }
    };
    for row in rows {
        let mut blocks = row.chunks_exact(8);
        for q in blocks.by_ref() {
            let [i0, i1, i2, i3] = even_bins::<BINS>(q.try_into().unwrap(), min, scale);
            a[i0] += 1;
            b[i1] += 1;
            c[i2] += 1;
            d[i3] += 1;
        }
        for &v in blocks.remainder().iter().step_by(2) {
            a[bin(v)] += 1;
        }
    }
    (0..BINS)
        .map(|i| (a[i] + b[i] + c[i] + d[i]) as usize)
        .collect()
}

/// The bins of values 0, 2, 4 and 6 of `q` in [`subsample_histogram`]:
/// `min(trunc((v − min)·scale), BINS − 1)`, `BINS` for a non-finite v
/// (four at once in SSE2 where the build allows: `simd::even_bins`). Finite
/// values must be at or above `min`, as the histogram's are.
#[inline]
fn even_bins<const BINS: usize>(q: &[f32; 8], min: f32, scale: f32) -> [usize; 4] {
    #[cfg(all(feature = "simd", target_arch = "x86_64"))]
    {
        crate::simd::even_bins(q, min, scale, BINS)
    }
    #[cfg(not(all(feature = "simd", target_arch = "x86_64")))]
    {
        even_bins_portable::<BINS>(q, min, scale)
    }
}

/// [`even_bins`] one value at a time.
#[cfg_attr(
    all(feature = "simd", target_arch = "x86_64", not(test)),
    allow(dead_code)
)]
fn even_bins_portable<const BINS: usize>(q: &[f32; 8], min: f32, scale: f32) -> [usize; 4] {
    let bin = |v: f32| {
        let i = (((v - min) * scale) as usize).min(BINS - 1);
        if v.is_finite() {
            i
        } else {
            BINS
        }
    };
    [bin(q[0]), bin(q[2]), bin(q[4]), bin(q[6])]
}

/// Stretch linearly so the `lo_pct` percentile maps to 0 and the `hi_pct`
/// percentile to 65535 (clamped). Returns `None` for a constant image.
#[cfg(test)]
pub(crate) fn stretch_to_u16(img: &Gray, lo_pct: f64, hi_pct: f64) -> Option<Vec<u16>> {
    let s = Stretch::of(img, lo_pct, hi_pct)?;
    Some(img.data.iter().map(|&v| s.apply(v)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_stretch_equals_the_one_value_map() {
        let st = Stretch {
            lo: -37.25,
            k: 91.5,
        };
        let mut v = vec![
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            -0.0,
            0.0,
            f32::MIN_POSITIVE / 4.0,
            f32::MAX,
            f32::MIN,
            -37.25,
            -37.25 + 65535.0 / 91.5,
            -37.25 + 65534.999 / 91.5,
            -37.25 + 32768.0 / 91.5,
            -37.25 + 32767.9 / 91.5,
        ];
        let mut state = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..10_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            v.push(-200.0 + 1200.0 * (state >> 40) as f32 / (1u64 << 24) as f32);
        }
        for len in [v.len(), 7, 8, 9, 1, 0] {
            let mut out = vec![7u16; len];
            st.apply_slice(&v[..len], &mut out);
            let want: Vec<u16> = v[..len].iter().map(|&x| st.apply(x)).collect();
            assert_eq!(out, want, "{len}");
        }
        // Unequal lengths: the first min(len) values, the rest untouched.
        let mut out = vec![7u16; 9];
        st.apply_slice(&v[..20], &mut out);
        let want: Vec<u16> = v[..9].iter().map(|&x| st.apply(x)).collect();
        assert_eq!(out, want);
        let mut out = vec![7u16; 20];
        st.apply_slice(&v[..9], &mut out);
        assert_eq!(&out[..9], &want[..]);
        assert!(out[9..].iter().all(|&o| o == 7));
        let mut h = Histogram16::new();
        let out = st.apply_counting(&v, &mut h);
        assert_eq!(h.counts(), crate::analysis::threshold::histogram_u16(&out));
    }

    #[test]
    fn subsample_range_equals_the_one_by_one_scan() {
        // Seeded values with NaN and infinities sprinkled in, rows of odd
        // and even lengths around the block size.
        let mut state = 0x2545_f491_4f6c_dd1du64;
        for w in [1, 2, 15, 16, 17, 33, 40] {
            let data: Vec<f32> = (0..w * 5)
                .map(|_| {
                    state = state
                        .wrapping_mul(6_364_136_223_846_793_005)
                        .wrapping_add(1);
                    match state >> 60 {
                        0 => f32::NAN,
                        1 => f32::INFINITY,
                        2 => f32::NEG_INFINITY,
                        _ => (state >> 32) as f32 / 7.0 - 3e8,
                    }
                })
                .collect();
            let rows = || data.chunks(w);
            let (mut lo, mut hi, mut n) = (f32::INFINITY, f32::NEG_INFINITY, 0);
            for &v in rows().flat_map(|r| r.iter().step_by(2)) {
                if v.is_finite() {
                    (lo, hi, n) = (lo.min(v), hi.max(v), n + 1);
                }
            }
            assert_eq!(subsample_range(rows()), (lo, hi, n), "w {w}");
        }
    }

    #[test]
    fn subsample_histogram_equals_the_one_by_one_count() {
        let mut state = 0x0123_4567_89ab_cdefu64;
        for w in [1, 7, 8, 9, 30] {
            let data: Vec<f32> = (0..w * 6)
                .map(|_| {
                    state = state
                        .wrapping_mul(6_364_136_223_846_793_005)
                        .wrapping_add(1);
                    match state >> 61 {
                        0 => f32::NAN,
                        1 => f32::INFINITY,
                        2 => f32::NEG_INFINITY,
                        _ => ((state >> 40) % 1000) as f32 / 3.0,
                    }
                })
                .collect();
            let rows = || data.chunks(w);
            let (min, max, _) = subsample_range(rows());
            if !(max > min) {
                continue;
            }
            let scale = 63.0 / (max - min);
            let mut reference = vec![0usize; 64];
            for &v in rows().flat_map(|r| r.iter().step_by(2)) {
                if v.is_finite() {
                    reference[((v - min) * scale) as usize] += 1;
                }
            }
            assert_eq!(subsample_histogram::<64>(rows(), min, scale), reference);
            // A scale past the range: the top values are capped at the last bin.
            let scale = 90.0 / (max - min);
            let mut reference = vec![0usize; 64];
            for &v in rows().flat_map(|r| r.iter().step_by(2)) {
                if v.is_finite() {
                    reference[(((v - min) * scale) as usize).min(63)] += 1;
                }
            }
            assert_eq!(subsample_histogram::<64>(rows(), min, scale), reference);
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::test_runner::Config::with_cases(128))]

        /// The build's map and bins (SSE2 where allowed) against the
        /// one-value forms, on values around the range, beyond it, and
        /// non-finite.
        #[test]
        fn block_map_and_bins_match_the_one_value_forms(
            lo in -100.0f32..100.0, span in 0.5f32..1e4,
            v in proptest::collection::vec(
                proptest::prop_oneof![
                    8 => -2e4f32..2e4,
                    1 => proptest::prop_oneof![
                        proptest::strategy::Just(f32::NAN),
                        proptest::strategy::Just(f32::INFINITY),
                        proptest::strategy::Just(f32::NEG_INFINITY)
                    ]
                ],
                8..64
            )
        ) {
            let s = Stretch { lo, k: 65535.0 / span };
            let mut out = vec![0u16; v.len()];
            s.apply_slice(&v, &mut out);
            for (&x, &o) in v.iter().zip(&out) {
                proptest::prop_assert_eq!(o, s.apply(x), "{}", x);
            }
            // Bins are taken of values at or above the histogram's minimum
            // (the subsample's own minimum), or non-finite.
            let scale = 63.0 / span;
            let at_or_above: Vec<f32> = v.iter().map(|&x| if x.is_finite() { x.max(lo) } else { x }).collect();
            for q in at_or_above.chunks_exact(8) {
                let q: &[f32; 8] = q.try_into().unwrap();
                proptest::prop_assert_eq!(
                    even_bins::<64>(q, lo, scale),
                    even_bins_portable::<64>(q, lo, scale)
                );
            }
        }
    }

    #[test]
    fn stretch_maps_percentiles_and_rejects_constant() {
        let mut g = Gray::zeros(100, 1);
        for (i, v) in g.data.iter_mut().enumerate() {
            *v = i as f32;
        }
        let s = stretch_to_u16(&g, 0.0, 100.0).unwrap();
        assert_eq!(s[0], 0);
        assert!(s[99] > 65000);
        assert!(stretch_to_u16(&Gray::zeros(5, 5), 1.0, 99.0).is_none());
    }
}
