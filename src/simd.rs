//! Every piece of CPU-specific code in one place, behind the default-on
//! cargo feature `simd` (docs/design.md, "Architecture").
//!
//! Each function here speeds up a portable form that lives with its
//! algorithm and that the scalar build (`--no-default-features`, or a CPU
//! without the instructions) runs instead; the tests compare the two by
//! tolerance (`analysis::enhance`, `analysis::stretch`, `measure::trig`).
//!
//! - [`Avx2`]: a token that exists only where the CPU has AVX2 (checked at
//!   run time, once, by the standard library's cached detection). With it,
//!   [`Avx2::run`] runs a closure compiled for AVX2 — the portable loops of
//!   the blur and the trigonometric kernel are written without branches on
//!   the data, so the compiler vectorises them twice as wide — and
//!   [`Avx2::plane_sums4`] sums four rows of the background-plane fit at
//!   once, one row per lane.
//! - [`stretch8`] and [`even_bins`]: the contrast stretch's map and its
//!   histogram's bin indices, eight and four values at a time in SSE2 (part
//!   of the x86-64 baseline: the compiler keeps the clamp and the
//!   float-to-int casts of the portable form scalar).
//!
//! Written by hand: the portable SIMD of the standard library is not
//! stable, and crates that wrap it (`wide`) run four f64 lanes as SSE2
//! pairs in the baseline build.

/// Proof that the CPU has AVX2 (and the `simd` feature is on).
#[cfg(all(feature = "simd", target_arch = "x86_64"))]
#[derive(Debug, Clone, Copy)]
pub(crate) struct Avx2(());

/// Proof that the CPU has AVX2: never, in this build.
#[cfg(not(all(feature = "simd", target_arch = "x86_64")))]
#[derive(Debug, Clone, Copy)]
pub(crate) enum Avx2 {}

/// The AVX2 token, where the CPU has AVX2 and the build allows it.
#[inline]
pub(crate) fn avx2() -> Option<Avx2> {
    #[cfg(all(feature = "simd", target_arch = "x86_64"))]
    if std::arch::is_x86_feature_detected!("avx2") {
        return Some(Avx2(()));
    }
    None
}

#[cfg(all(feature = "simd", target_arch = "x86_64"))]
impl Avx2 {
    /// Run `f` compiled for AVX2: `f` and what it inlines (mark the hot
    /// loops `#[inline(always)]`) are code generated with AVX2 enabled.
    #[inline]
    pub(crate) fn run<R>(self, f: impl FnOnce() -> R) -> R {
        // SAFETY: the token exists only where the CPU has AVX2.
        unsafe { in_avx2(f) }
    }

    /// The background plane's weighted sums n, Σx, Σx², Σv, Σxv (outer
    /// index) of four rows (inner index: row l in lane l), over every
    /// `stride`th pixel, weight 1 where the value is finite and (with
    /// `below` = [a, b, c]) at or below the plane a + b·x + c·y, else 0.
    /// The same IEEE operations lane by lane as the portable form (a
    /// non-finite value masked to +0; Rust does not fuse multiply and add).
    pub(crate) fn plane_sums4(
        self,
        rows: [&[f32]; 4],
        ys: [usize; 4],
        below: Option<[f64; 3]>,
        stride: usize,
    ) -> [[f64; 4]; 5] {
        // SAFETY: the token exists only where the CPU has AVX2.
        unsafe { plane_sums4_avx2(rows, ys, below, stride) }
    }
}

#[cfg(not(all(feature = "simd", target_arch = "x86_64")))]
impl Avx2 {
    /// Unreachable: no token exists in this build.
    pub(crate) fn run<R>(self, _f: impl FnOnce() -> R) -> R {
        match self {}
    }

    /// Unreachable: no token exists in this build.
    pub(crate) fn plane_sums4(
        self,
        _rows: [&[f32]; 4],
        _ys: [usize; 4],
        _below: Option<[f64; 3]>,
        _stride: usize,
    ) -> [[f64; 4]; 5] {
        match self {}
    }
}

#[cfg(all(feature = "simd", target_arch = "x86_64"))]
#[target_feature(enable = "avx2")]
unsafe fn in_avx2<R>(f: impl FnOnce() -> R) -> R {
    f()
}

#[cfg(all(feature = "simd", target_arch = "x86_64"))]
#[target_feature(enable = "avx2")]
fn plane_sums4_avx2(
    rows: [&[f32]; 4],
    ys: [usize; 4],
    below: Option<[f64; 3]>,
    stride: usize,
) -> [[f64; 4]; 5] {
    use std::arch::x86_64::*;
    let [a, b, c] = below.unwrap_or([f64::INFINITY, 0.0, 0.0]);
    let cy = _mm256_set_pd(
        c * ys[3] as f64,
        c * ys[2] as f64,
        c * ys[1] as f64,
        c * ys[0] as f64,
    );
    let abs = _mm256_castsi256_pd(_mm256_set1_epi64x(0x7fff_ffff_ffff_ffff));
    let (inf, one) = (_mm256_set1_pd(f64::INFINITY), _mm256_set1_pd(1.0));
    let mut acc = [_mm256_setzero_pd(); 5];
    let [r0, r1, r2, r3] = rows;
    let w = r0.len().min(r1.len()).min(r2.len()).min(r3.len());
    for x in (0..w).step_by(stride.max(1)) {
        let xf = x as f64;
        let v = _mm256_cvtps_pd(_mm_set_ps(r3[x], r2[x], r1[x], r0[x]));
        let xv = _mm256_set1_pd(xf);
        let finite = _mm256_cmp_pd::<_CMP_LT_OQ>(_mm256_and_pd(v, abs), inf);
        let keep = if below.is_some() {
            let limit = _mm256_add_pd(_mm256_set1_pd(a + b * xf), cy);
            _mm256_and_pd(_mm256_cmp_pd::<_CMP_LE_OQ>(v, limit), finite)
        } else {
            finite
        };
        let wt = _mm256_and_pd(keep, one);
        let v = _mm256_and_pd(finite, v);
        let wx = _mm256_mul_pd(wt, xv);
        acc[0] = _mm256_add_pd(acc[0], wt);
        acc[1] = _mm256_add_pd(acc[1], wx);
        acc[2] = _mm256_add_pd(acc[2], _mm256_mul_pd(wx, xv));
        acc[3] = _mm256_add_pd(acc[3], _mm256_mul_pd(wt, v));
        acc[4] = _mm256_add_pd(acc[4], _mm256_mul_pd(wx, v));
    }
    acc.map(|v| {
        let mut out = [0.0f64; 4];
        // SAFETY: `out` holds four f64, the unaligned store writes them.
        unsafe { _mm256_storeu_pd(out.as_mut_ptr(), v) };
        out
    })
}

/// `clamp((v − lo)·k, 0, 65535)` truncated to u16 for eight values, 0 for
/// a non-finite one, in SSE2: `maxps` returns its second operand for a NaN
/// (0, as the clamp's NaN does after the cast), truncation is the cast's,
/// and the packing to u16 goes through a signed pack of the values less
/// 32768 (SSE2 has no unsigned 32→16 pack).
#[cfg(all(feature = "simd", target_arch = "x86_64"))]
#[inline]
pub(crate) fn stretch8(lo: f32, k: f32, v: &[f32; 8], out: &mut [u16; 8]) {
    use std::arch::x86_64::*;
    // SAFETY: SSE2 is part of the x86-64 baseline; the loads read the eight
    // values of `v` and the store writes the eight of `out`, unaligned.
    unsafe {
        let (lo, k) = (_mm_set1_ps(lo), _mm_set1_ps(k));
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

/// The histogram bins of values 0, 2, 4 and 6 of `q`:
/// `min(trunc((v − min)·scale), bins − 1)`, and `bins` for a non-finite v,
/// in SSE2 (the cap is taken on the float before the truncation, the same
/// for the non-negative values of a finite v).
#[cfg(all(feature = "simd", target_arch = "x86_64"))]
#[inline]
pub(crate) fn even_bins(q: &[f32; 8], min: f32, scale: f32, bins: usize) -> [usize; 4] {
    use std::arch::x86_64::*;
    // SAFETY: SSE2 is part of the x86-64 baseline; the loads read the eight
    // values of `q`, the store writes the four of `out`.
    unsafe {
        let x0 = _mm_loadu_ps(q.as_ptr());
        let x1 = _mm_loadu_ps(q.as_ptr().add(4));
        let ev = _mm_shuffle_ps::<0b10_00_10_00>(x0, x1);
        let t = _mm_mul_ps(_mm_sub_ps(ev, _mm_set1_ps(min)), _mm_set1_ps(scale));
        let t = _mm_min_ps(t, _mm_set1_ps((bins - 1) as f32));
        let abs = _mm_and_ps(ev, _mm_castsi128_ps(_mm_set1_epi32(0x7fff_ffff)));
        let finite = _mm_castps_si128(_mm_cmplt_ps(abs, _mm_set1_ps(f32::INFINITY)));
        let i = _mm_cvttps_epi32(t);
        let i = _mm_or_si128(
            _mm_and_si128(finite, i),
            _mm_andnot_si128(finite, _mm_set1_epi32(bins as i32)),
        );
        let mut out = [0i32; 4];
        _mm_storeu_si128(out.as_mut_ptr().cast::<__m128i>(), i);
        out.map(|v| v as usize)
    }
}
