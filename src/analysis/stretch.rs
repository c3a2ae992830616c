//! Linear contrast stretch of the denoised page onto 0..=65535, the scale of
//! the 16-bit Otsu (paper, S.I. "Contact zone contour extraction": the raw
//! images were contrast enhanced; DESIGN.md pipeline step 2): the two
//! percentiles come from a 4096-bin histogram of a 1-in-4 subsample (every
//! other pixel of every other row; its range can be taken as the blur
//! writes the rows, [`Stretch::of_ranged`]), and the map is counted into the page's
//! 16-bit histogram as it goes. The hot loops are written for SSE2, part of
//! the x86-64 baseline (the compiler keeps the clamp and the float-to-int
//! casts scalar); elsewhere the scalar forms run. Both give the same bits.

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
    #[cfg(test)]
    pub(crate) fn of(img: &Gray, lo_pct: f64, hi_pct: f64) -> Option<Stretch> {
        let mut range = SubsampleRange::new();
        for y in (0..img.height).step_by(2) {
            range.add_row(&img.data[y * img.width..(y + 1) * img.width]);
        }
        Stretch::of_ranged(img, &range, lo_pct, hi_pct)
    }

    /// [`Stretch::of`] with the subsample's range already taken: `range`
    /// was given rows 0, 2, 4, … of `img` in that order (by the blur, say,
    /// as each row came out, so the page is not read once more for it).
    pub(crate) fn of_ranged(
        img: &Gray,
        range: &SubsampleRange,
        lo_pct: f64,
        hi_pct: f64,
    ) -> Option<Stretch> {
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

    /// [`Stretch::apply`] of `src` into `out` (the shorter length). On
    /// x86-64, eight values at a time in SSE2: the compiler keeps the
    /// clamp and the float-to-u16 conversion scalar (≈1 ns a pixel).
    pub(crate) fn apply_slice(&self, src: &[f32], out: &mut [u16]) {
        let n = src.len().min(out.len());
        let (src, out) = (&src[..n], &mut out[..n]);
        #[cfg(target_arch = "x86_64")]
        {
            let mut s = src.chunks_exact(8);
            let mut o = out.chunks_exact_mut(8);
            for (s8, o8) in (&mut s).zip(&mut o) {
                self.apply8(s8.try_into().unwrap(), o8.try_into().unwrap());
            }
            for (&v, o) in s.remainder().iter().zip(o.into_remainder()) {
                *o = self.apply(v);
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        for (&v, o) in src.iter().zip(out) {
            *o = self.apply(v);
        }
    }

    /// [`Stretch::apply`] of eight values, the same IEEE operations:
    /// `maxps` returns its second operand for a NaN (0, as the clamp's
    /// NaN does after the cast), non-finite inputs are masked to 0,
    /// truncation is the cast's, and the u16 packing goes through a signed
    /// pack of the values less 32768 (SSE2 has no unsigned 32→16 pack).
    #[cfg(target_arch = "x86_64")]
    #[inline]
    fn apply8(&self, v: &[f32; 8], out: &mut [u16; 8]) {
        use std::arch::x86_64::*;
        // SAFETY: SSE2 is part of the x86-64 baseline, so every intrinsic
        // here is available; the loads read the eight values of `v` and the
        // store writes the eight of `out`, all unaligned.
        unsafe {
            let (lo, k) = (_mm_set1_ps(self.lo), _mm_set1_ps(self.k));
            let (zero, top) = (_mm_setzero_ps(), _mm_set1_ps(65535.0));
            let abs = _mm_castsi128_ps(_mm_set1_epi32(0x7fff_ffff));
            let inf = _mm_set1_ps(f32::INFINITY);
            let four = |x: __m128| {
                let t = _mm_min_ps(_mm_max_ps(_mm_mul_ps(_mm_sub_ps(x, lo), k), zero), top);
                let finite = _mm_cmplt_ps(_mm_and_ps(x, abs), inf);
                let i = _mm_cvttps_epi32(_mm_and_ps(t, finite));
                _mm_sub_epi32(i, _mm_set1_epi32(32768))
            };
            let a = four(_mm_loadu_ps(v.as_ptr()));
            let b = four(_mm_loadu_ps(v.as_ptr().add(4)));
            let packed = _mm_xor_si128(_mm_packs_epi32(a, b), _mm_set1_epi16(i16::MIN));
            _mm_storeu_si128(out.as_mut_ptr().cast::<__m128i>(), packed);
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
/// `min(trunc((v − min)·scale), BINS − 1)`, `BINS` for a non-finite v. On
/// x86-64 in SSE2, the four at once (the scalar float-to-usize casts
/// saturate, six instructions each); the cap is taken on the float before
/// the truncation, which is the same for the non-negative values of finite v.
#[inline]
fn even_bins<const BINS: usize>(q: &[f32; 8], min: f32, scale: f32) -> [usize; 4] {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::*;
        // SAFETY: SSE2 is part of the x86-64 baseline; the loads read the
        // eight values of `q`, the store writes the four of `out`.
        unsafe {
            let x0 = _mm_loadu_ps(q.as_ptr());
            let x1 = _mm_loadu_ps(q.as_ptr().add(4));
            let ev = _mm_shuffle_ps::<0b10_00_10_00>(x0, x1);
            let t = _mm_mul_ps(_mm_sub_ps(ev, _mm_set1_ps(min)), _mm_set1_ps(scale));
            let t = _mm_min_ps(t, _mm_set1_ps((BINS - 1) as f32));
            let abs = _mm_and_ps(ev, _mm_castsi128_ps(_mm_set1_epi32(0x7fff_ffff)));
            let finite = _mm_castps_si128(_mm_cmplt_ps(abs, _mm_set1_ps(f32::INFINITY)));
            let i = _mm_cvttps_epi32(t);
            let i = _mm_or_si128(
                _mm_and_si128(finite, i),
                _mm_andnot_si128(finite, _mm_set1_epi32(BINS as i32)),
            );
            let mut out = [0i32; 4];
            _mm_storeu_si128(out.as_mut_ptr().cast::<__m128i>(), i);
            out.map(|v| v as usize)
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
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

    #[test]
    fn range_taken_as_the_blur_writes_equals_the_stretch_of_the_page() {
        // Seeded noise on a tilt with a few non-finite pixels, odd sizes.
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        for (w, h) in [(37, 23), (64, 41), (17, 16)] {
            let mut g = Gray::zeros(w, h);
            for (i, v) in g.data.iter_mut().enumerate() {
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1);
                *v = 0.3 * (i % w) as f32 + (state >> 40) as f32 / 1e4;
            }
            g.data[w + 2] = f32::NAN;
            for sigma in [0.0, 1.0] {
                let mut range = SubsampleRange::new();
                let mut next = 0;
                let img = crate::analysis::enhance::plane_free_blur_rows(&g, sigma, |y, row| {
                    assert_eq!(y, next);
                    next += 1;
                    if y.is_multiple_of(2) {
                        range.add_row(row);
                    }
                });
                assert_eq!(next, h);
                // Bit for bit (the NaN spreads, and NaN != NaN).
                let bits = |g: &Gray| g.data.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                let plain = crate::analysis::enhance::plane_free_blur(&g, sigma);
                assert_eq!(bits(&img), bits(&plain));
                let rows = || img.data.chunks(w).step_by(2);
                assert_eq!(range.finish(), subsample_range(rows()), "{w}x{h}");
                assert_eq!(
                    Stretch::of_ranged(&img, &range, 0.5, 99.9),
                    Stretch::of(&img, 0.5, 99.9)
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
