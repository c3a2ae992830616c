//! Global threshold of the stretched 16-bit page.
//!
//! Default: Otsu's method (maximum between-class variance) on the full
//! 65536-bin histogram — `imageproc::contrast::otsu_level` handles 8-bit
//! images only, and quantising to 8 bits first would throw away the faint
//! membranes of 16-bit data. Alternatives, and why they are not the default:
//! - triangle (Zack et al. 1977, [`triangle_level`]): suited to one dominant
//!   background peak with a long bright tail, i.e. sparse membranes on a
//!   dark field; offered as `Threshold::Triangle`. It depends on the tail's
//!   extent and so on hot pixels;
//! - adaptive/local thresholds (`imageproc::contrast::adaptive_threshold`):
//!   cope with uneven illumination but break membrane lines into pieces
//!   inside large bright regions; the background plane is removed before the
//!   threshold instead ([`super::enhance`]).

use serde::{Deserialize, Serialize};

/// Which global threshold to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Threshold {
    /// Otsu on the 16-bit histogram (default).
    #[default]
    Otsu,
    /// Triangle method on the 16-bit histogram.
    Triangle,
}

/// 65536-bin histogram of 16-bit values.
///
/// Counted in u32 and widened at the end: measured on a 576×576 page,
/// 0.25–0.35 ms against 0.9–1.0 ms counting straight into u64 (half the
/// cache footprint for the scattered increments). Slices longer than
/// `u32::MAX` are counted in chunks.
#[cfg(test)]
pub(crate) fn histogram_u16(values: &[u16]) -> Vec<u64> {
    let mut h = Histogram16::new();
    h.add(values);
    h.counts()
}

/// A 65536-bin histogram filled piece by piece, so a page can be counted
/// row by row while each row is still in the L1 cache (see [`histogram_u16`]
/// for why u32).
#[derive(Debug, Clone)]
pub(crate) struct Histogram16 {
    wide: Vec<u64>,
    /// A fixed-size table: a u16 index needs no bounds check.
    narrow: Box<[u32; 65536]>,
    /// Values added to `narrow` since it was last folded into `wide`.
    pending: u64,
    /// Most values `narrow` may hold before a fold (u32::MAX; small in tests).
    limit: u64,
}

impl Default for Histogram16 {
    fn default() -> Self {
        Self::new()
    }
}

impl Histogram16 {
    /// An empty histogram.
    pub(crate) fn new() -> Self {
        Histogram16 {
            wide: Vec::new(),
            narrow: vec![0u32; 65536]
                .into_boxed_slice()
                .try_into()
                .expect("65536 bins"),
            pending: 0,
            limit: u32::MAX as u64,
        }
    }

    /// Count `values`.
    pub(crate) fn add(&mut self, values: &[u16]) {
        for chunk in values.chunks(self.limit as usize) {
            if self.pending + chunk.len() as u64 > self.limit {
                self.fold();
            }
            let narrow = &mut *self.narrow;
            for &v in chunk {
                narrow[v as usize] += 1;
            }
            self.pending += chunk.len() as u64;
        }
    }

    /// Move the u32 counts into the u64 ones.
    fn fold(&mut self) {
        if self.wide.is_empty() {
            self.wide = vec![0u64; 65536];
        }
        for (hv, tv) in self.wide.iter_mut().zip(self.narrow.iter_mut()) {
            *hv += *tv as u64;
            *tv = 0;
        }
        self.pending = 0;
    }

    /// The u32 table as counted, unless it was ever folded into the u64
    /// counts (more than `u32::MAX` values): the counts without the
    /// widened copy, for [`level_and_background`] and the others, which
    /// take either.
    pub(crate) fn table(&self) -> Option<&[u32]> {
        self.wide.is_empty().then_some(&self.narrow[..])
    }

    /// The counts, bin by bin.
    pub(crate) fn counts(mut self) -> Vec<u64> {
        if self.wide.is_empty() {
            return self.narrow.iter().map(|&c| c as u64).collect();
        }
        self.fold();
        self.wide
    }
}

/// Otsu's level: pixels `> level` are foreground. `None` when the histogram
/// has fewer than two occupied bins. The counts may be `u32` (a
/// [`Histogram16`] table as counted, see [`Histogram16::table`]) or `u64`.
///
/// Only occupied bins can change the criterion (an empty bin leaves both
/// classes as they were); they are listed without a branch (a stretched
/// 16-bit histogram occupies about one bin in ten, at random, and skipping
/// the others bin by bin mispredicts), then visited with the arithmetic of
/// [`otsu_level_reference`], so the same level. The listing takes the
/// total and Σ i·c in the same single pass over the bins.
pub(crate) fn otsu_level<C: Copy + Into<u64>>(hist: &[C]) -> Option<u16> {
    // A 16-bit histogram's bins listed as u16: half the list to clear.
    if hist.len() <= 1 << 16 {
        otsu_listed(hist, |i| i as u16)
    } else {
        otsu_listed(hist, |i| i as u32)
    }
}

/// [`otsu_level`] with the occupied bins listed as `T` (`index` converts a
/// bin; it must not lose bits).
fn otsu_listed<C: Copy + Into<u64>, T: Copy + Default + Into<u64>>(
    hist: &[C],
    index: impl Fn(usize) -> T,
) -> Option<u16> {
    let mut occupied = vec![T::default(); hist.len()];
    let (mut n, mut total, mut wsum) = (0usize, 0u64, 0u64);
    for (i, &c) in hist.iter().enumerate() {
        let c: u64 = c.into();
        occupied[n] = index(i);
        n += (c != 0) as usize;
        total = total.wrapping_add(c);
        wsum = wsum.wrapping_add((i as u64).wrapping_mul(c));
    }
    let occupied = &occupied[..n];
    let sum_all = if exact_weighted_sum(total, hist.len()) {
        wsum as f64
    } else {
        weighted_sum(hist)
    };
    let total = total as f64;
    let (mut w0, mut sum0) = (0.0f64, 0.0f64);
    let mut best: Option<(f64, usize)> = None;
    for &t in occupied {
        let t = t.into() as usize;
        let c: u64 = hist[t].into();
        w0 += c as f64;
        sum0 += t as f64 * c as f64;
        let w1 = total - w0;
        if w0 == 0.0 || w1 == 0.0 {
            continue;
        }
        let (m0, m1) = (sum0 / w0, (sum_all - sum0) / w1);
        let between = w0 * w1 * (m0 - m1).powi(2);
        if best.is_none_or(|(b, _)| between > b) {
            best = Some((between, t));
        }
    }
    best.map(|(_, t)| t as u16)
}

/// Whether the f64 sum of i·hist[i] taken bin by bin is exact, so equal to
/// the integer sum: every partial sum is below total·len, which is below 2⁵³
/// (any image under 1.3·10¹¹ pixels). The integer sum then cannot overflow.
fn exact_weighted_sum(total: u64, len: usize) -> bool {
    (total as u128) * (len as u128) < (1u128 << 53)
}

/// Σ i·hist[i] as the f64 sum taken bin by bin. While every partial sum is
/// below 2⁵³ (any image under 1.3·10¹¹ pixels) that f64 sum is exact, so it
/// equals the integer sum, which has no chain of dependent float additions.
fn weighted_sum<C: Copy + Into<u64>>(hist: &[C]) -> f64 {
    let total: u64 = hist.iter().map(|&c| c.into()).sum();
    if exact_weighted_sum(total, hist.len()) {
        hist.iter()
            .enumerate()
            .map(|(i, &c)| i as u64 * c.into())
            .sum::<u64>() as f64
    } else {
        hist.iter()
            .enumerate()
            .map(|(i, &c)| i as f64 * c.into() as f64)
            .sum()
    }
}

/// Otsu's level one bin at a time (the reference [`otsu_level`] is tested
/// against).
#[cfg(test)]
fn otsu_level_reference(hist: &[u64]) -> Option<u16> {
    let total: f64 = hist.iter().sum::<u64>() as f64;
    let sum_all: f64 = hist
        .iter()
        .enumerate()
        .map(|(i, &c)| i as f64 * c as f64)
        .sum();
    let (mut w0, mut sum0) = (0.0f64, 0.0f64);
    let mut best: Option<(f64, usize)> = None;
    let first = hist.iter().position(|&c| c > 0)?;
    let last = hist.iter().rposition(|&c| c > 0)?;
    for (t, &c) in hist.iter().enumerate().take(last + 1).skip(first) {
        // An empty bin leaves both classes, and so the criterion, unchanged.
        if c == 0 {
            continue;
        }
        w0 += c as f64;
        sum0 += t as f64 * c as f64;
        let w1 = total - w0;
        if w0 == 0.0 || w1 == 0.0 {
            continue;
        }
        let (m0, m1) = (sum0 / w0, (sum_all - sum0) / w1);
        let between = w0 * w1 * (m0 - m1).powi(2);
        if best.is_none_or(|(b, _)| between > b) {
            best = Some((between, t));
        }
    }
    best.map(|(_, t)| t as u16)
}

/// Triangle level: the bin farthest from the line joining the histogram's
/// peak to its last occupied bin (bright side). Pixels `> level` are foreground.
pub(crate) fn triangle_level<C: Copy + Into<u64>>(hist: &[C]) -> Option<u16> {
    let len = hist.len();
    let hist = |i: usize| -> u64 { hist[i].into() };
    let peak = (0..len).max_by_key(|&i| (hist(i), std::cmp::Reverse(i)))?;
    let last = (0..len).rev().find(|&i| hist(i) > 0)?;
    if last <= peak {
        return None;
    }
    let (x0, y0, x1, y1) = (peak as f64, hist(peak) as f64, last as f64, 0.0);
    let (dx, dy) = (x1 - x0, y1 - y0);
    let norm = dx.hypot(dy);
    (peak..=last)
        .map(|i| {
            (
                ((i as f64 - x0) * dy - (hist(i) as f64 - y0) * dx).abs() / norm,
                i,
            )
        })
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, i)| i as u16)
}

/// The level of the chosen method.
pub(crate) fn level<C: Copy + Into<u64>>(method: Threshold, hist: &[C]) -> Option<u16> {
    match method {
        Threshold::Otsu => otsu_level(hist),
        Threshold::Triangle => triangle_level(hist),
    }
}

/// Median and robust standard deviation (1.4826 × median absolute
/// deviation) of the values counted in `hist`. The deviations are not
/// binned: the count within distance d of the median grows by the two bins
/// at median ± d, so the MAD is found by walking d outwards from 0 (a few
/// noise σ, not the whole histogram).
pub(crate) fn median_and_robust_sigma<C: Copy + Into<u64>>(hist: &[C]) -> Option<(f64, f64)> {
    let total: u64 = hist.iter().map(|&c| c.into()).sum();
    if total == 0 {
        return None;
    }
    let mut acc = 0;
    let med = hist
        .iter()
        .position(|&c| {
            acc += c.into();
            acc * 2 > total
        })
        .unwrap_or(hist.len() - 1);
    let mut within = 0;
    let mut mad = 0;
    loop {
        within += hist.get(med + mad).map_or(0, |&c| c.into());
        if mad > 0 && mad <= med {
            within += hist[med - mad].into();
        }
        if within * 2 > total || (mad >= med && med + mad >= hist.len()) {
            break;
        }
        mad += 1;
    }
    Some((med as f64, 1.4826 * mad.min(hist.len() - 1) as f64))
}

/// [`median_and_robust_sigma`] through a histogram of the deviations (the
/// reference it is tested against).
#[cfg(test)]
fn median_and_robust_sigma_reference(hist: &[u64]) -> Option<(f64, f64)> {
    let total: u64 = hist.iter().sum();
    if total == 0 {
        return None;
    }
    let quantile_bin = |h: &[u64], q: u64| {
        let mut acc = 0;
        h.iter()
            .position(|&c| {
                acc += c;
                acc * 2 > q
            })
            .unwrap_or(h.len() - 1)
    };
    let med = quantile_bin(hist, total);
    let mut dev = vec![0u64; hist.len()];
    for (i, &c) in hist.iter().enumerate() {
        dev[i.abs_diff(med)] += c;
    }
    let mad = quantile_bin(&dev, total);
    Some((med as f64, 1.4826 * mad as f64))
}

/// The level of `method`, floored at the background median + `k` robust σ.
///
/// Otsu's split assumes two populations of comparable weight; sparse faint
/// membranes (about 1% of the pixels) are not one, and it then cuts through
/// the background noise (measured here on the faint renders of the fixture
/// set: 40% of the pixels above Otsu's level). The floor keeps the
/// threshold above the noise whatever the method; on clean images Otsu's
/// level is above it and is used as is.
#[cfg(test)]
pub(crate) fn level_with_noise_floor<C: Copy + Into<u64>>(
    method: Threshold,
    hist: &[C],
    k: f64,
) -> Option<u16> {
    level_and_background(method, hist, k).map(|(level, _)| level)
}

/// [`level_with_noise_floor`] and the background median it used (bins).
pub(crate) fn level_and_background<C: Copy + Into<u64>>(
    method: Threshold,
    hist: &[C],
    k: f64,
) -> Option<(u16, f64)> {
    let base = level(method, hist)?;
    let (med, sigma) = median_and_robust_sigma(hist)?;
    let floor = (med + k * sigma).round().min(65534.0) as u16;
    Some((base.max(floor), med))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_by_pieces_equals_the_plain_count() {
        let values: Vec<u16> = (0..5000u64)
            .map(|i| ((i * 2_654_435_761) % 70_001).min(65_535) as u16)
            .collect();
        let mut plain = vec![0u64; 65536];
        for &v in &values {
            plain[v as usize] += 1;
        }
        assert_eq!(histogram_u16(&values), plain);
        // Pieces of uneven size, with the u32 table folded every 7 values.
        let mut h = Histogram16::new();
        h.limit = 7;
        for piece in values.chunks(13) {
            h.add(piece);
        }
        assert!(!h.wide.is_empty());
        assert!(h.table().is_none());
        assert_eq!(h.counts(), plain);
    }

    #[test]
    fn otsu_splits_two_clusters_between_them() {
        let mut v = vec![1000u16; 700];
        v.extend(std::iter::repeat_n(1010u16, 300));
        v.extend(std::iter::repeat_n(50_000u16, 400));
        v.extend(std::iter::repeat_n(50_020u16, 100));
        let t = otsu_level(&histogram_u16(&v)).unwrap();
        assert!((1010..50_000).contains(&t), "{t}");
        assert!(otsu_level(&histogram_u16(&[7, 7, 7])).is_none());
    }

    #[test]
    fn otsu_equals_brute_force_between_class_variance() {
        // Independent check: evaluate the criterion at every level directly.
        let v: Vec<u16> = (0..2000u32)
            .map(|i| ((i * 7919) % 1000) as u16 + if i % 5 == 0 { 3000 } else { 0 })
            .collect();
        let t = otsu_level(&histogram_u16(&v)).unwrap();
        let crit = |t: u16| {
            let (a, b): (Vec<f64>, Vec<f64>) = (
                v.iter().filter(|&&x| x <= t).map(|&x| x as f64).collect(),
                v.iter().filter(|&&x| x > t).map(|&x| x as f64).collect(),
            );
            let m = |s: &[f64]| s.iter().sum::<f64>() / s.len() as f64;
            a.len() as f64 * b.len() as f64 * (m(&a) - m(&b)).powi(2)
        };
        for probe in [500u16, 998, 1500, 2999, 3500] {
            assert!(crit(t) >= crit(probe) - 1e-6);
        }
    }

    /// Seeded histograms: sparse, dense, one-sided, spikes at both ends.
    fn random_histograms() -> Vec<Vec<u64>> {
        let mut state = 0x853c_49e6_748f_ea9bu64;
        let mut next = move || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1);
            state >> 33
        };
        let mut out = Vec::new();
        for case in 0..40 {
            let len = [4, 300, 1000, 65536][case % 4];
            let mut h = vec![0u64; len];
            let occupied = 1 + next() as usize % len.min(5000);
            let centre = next() as usize % len;
            for _ in 0..occupied {
                let spread = 1 + [3, 50, len][case % 3];
                let i = (centre + next() as usize % spread).min(len - 1);
                h[i] += 1 + next() % [1, 10, 100_000][case % 3];
            }
            if case % 5 == 0 {
                h[0] += 7;
                h[len - 1] += 3;
            }
            out.push(h);
        }
        out.push(vec![0; 10]);
        out.push(vec![5; 1]);
        out
    }

    #[test]
    fn otsu_over_listed_bins_equals_the_one_bin_loop() {
        for h in random_histograms() {
            assert_eq!(otsu_level(&h), otsu_level_reference(&h), "len {}", h.len());
            // The same counts as u32, as a `Histogram16` table holds them.
            let narrow: Vec<u32> = h.iter().map(|&c| c as u32).collect();
            assert_eq!(
                otsu_level(&narrow),
                otsu_level_reference(&h),
                "u32 len {}",
                h.len()
            );
        }
        // Wider than 16 bits: the bins listed as u32 (the level as u16,
        // truncated alike).
        for h in random_histograms().into_iter().filter(|h| h.len() == 65536) {
            let mut wide = vec![0u64; 70_000];
            wide[4464..].copy_from_slice(&h);
            assert_eq!(otsu_level(&wide), otsu_level_reference(&wide));
        }
    }

    #[test]
    fn levels_of_the_u32_table_equal_those_of_the_u64_counts() {
        // Counts up to 10⁵ a bin: all fit in u32.
        for h in random_histograms() {
            let narrow: Vec<u32> = h.iter().map(|&c| c as u32).collect();
            for method in [Threshold::Otsu, Threshold::Triangle] {
                for k in [0.0, 3.0] {
                    assert_eq!(
                        level_and_background(method, &narrow, k),
                        level_and_background(method, &h, k),
                        "len {}",
                        h.len()
                    );
                }
            }
        }
        let values: Vec<u16> = (0..5000u64)
            .map(|i| ((i * 2_654_435_761) % 70_001).min(65_535) as u16)
            .collect();
        let mut h = Histogram16::new();
        h.add(&values);
        let table: Vec<u64> = h.table().unwrap().iter().map(|&c| c as u64).collect();
        assert_eq!(table, h.counts());
    }

    #[test]
    fn walked_mad_equals_the_deviation_histogram() {
        for h in random_histograms() {
            assert_eq!(
                median_and_robust_sigma(&h),
                median_and_robust_sigma_reference(&h),
                "len {}",
                h.len()
            );
        }
    }

    #[test]
    fn robust_sigma_of_a_known_distribution_and_the_floor() {
        // Uniform on 1000..=1999: median 1499.5, MAD 250 → σ ≈ 370.7.
        let v: Vec<u16> = (1000..2000).collect();
        let (m, s) = median_and_robust_sigma(&histogram_u16(&v)).unwrap();
        assert!(
            (m - 1499.5).abs() <= 1.0 && (s - 370.65).abs() < 3.0,
            "{m} {s}"
        );
        // Noise-only image: Otsu splits it, the floor lifts the level above most of it.
        let noise: Vec<u16> = (0..10_000u32)
            .map(|i| (30_000 + (i * 7919) % 2000) as u16)
            .collect();
        let h = histogram_u16(&noise);
        let t = level_with_noise_floor(Threshold::Otsu, &h, 3.0).unwrap();
        assert!(t > otsu_level(&h).unwrap());
    }

    #[test]
    fn triangle_sits_on_the_tail() {
        let mut v = vec![100u16; 5000];
        for i in 0..600u16 {
            v.push(100 + i * 10);
        }
        let t = triangle_level(&histogram_u16(&v)).unwrap();
        assert!(t > 100 && t < 6100, "{t}");
    }
}
