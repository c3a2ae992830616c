//! Sine and cosine of many arguments at once, for the sine fit's fixed-λ
//! solves and the contact-end slides (docs/design.md, "Measuring a contact
//! zone"): a page's fits take some 20 000 of them, and libm's `sincos`, one
//! call per argument, was the largest single item of the measurement.
//!
//! Method (the textbook one): n = round(x·2/π) by the 1.5·2⁵² trick (no
//! rounding instruction is needed on baseline x86-64), Cody–Waite
//! reduction r = x − n·π/2 with π/2 split into a 33-bit head (n·head is
//! exact for |n| < 2²⁰) and a 53-bit tail, then sin r and cos r by their
//! Taylor series on |r| ≤ π/4 (truncated where the next term is below
//! 10⁻¹⁹, summed by Estrin's scheme), and the quadrant n mod 4 swaps and
//! signs the two by bit operations. No branch depends on the argument, so the loop over a
//! slice vectorises: SSE2 in the baseline build, AVX2 where the CPU has it
//! and the build allows (`crate::simd`). It is within 2 ulp of libm, the
//! slow reference it is tested against.
//! Arguments beyond ±[`FAST_LIMIT`] or not finite go to libm.
//!
//! Written by hand rather than taken from `wide` (`f64x4::sin_cos`, the
//! same method): in the baseline build its four lanes run as SSE2 pairs,
//! ≈2.8 times this kernel's instructions on a page's
//! fits (callgrind), and a build with FMA enabled changes its bits.

/// Largest |x| given to the branch-free kernel (|n| < 2²⁰ keeps n·head exact).
pub(crate) const FAST_LIMIT: f64 = 1.0e5;

/// 1.5·2⁵²: adding it rounds to an integer, kept in the low mantissa bits.
const ROUNDER: f64 = 6_755_399_441_055_744.0;
/// 2/π.
const TWO_OVER_PI: f64 = std::f64::consts::FRAC_2_PI;
/// π/2 to 33 significant bits (0x3FF921FB54400000).
const PIO2_HEAD: f64 = f64::from_bits(0x3ff9_21fb_5440_0000);
/// π/2 − [`PIO2_HEAD`] to 53 bits (0x3DD0B4611A626331).
const PIO2_TAIL: f64 = f64::from_bits(0x3dd0_b461_1a62_6331);

/// (−1)ᵏ/(2k+1)! for k = 1…8: sin r = r + r³·Σ Sₖ r^(2k−2).
const SIN_TAYLOR: [f64; 8] = [
    -1.0 / 6.0,
    1.0 / 120.0,
    -1.0 / 5_040.0,
    1.0 / 362_880.0,
    -1.0 / 39_916_800.0,
    1.0 / 6_227_020_800.0,
    -1.0 / 1_307_674_368_000.0,
    1.0 / 355_687_428_096_000.0,
];
/// (−1)ᵏ/(2k)! for k = 2…9: cos r = 1 − r²/2 + r⁴·Σ Cₖ r^(2k−4).
const COS_TAYLOR: [f64; 8] = [
    1.0 / 24.0,
    -1.0 / 720.0,
    1.0 / 40_320.0,
    -1.0 / 3_628_800.0,
    1.0 / 479_001_600.0,
    -1.0 / 87_178_291_200.0,
    1.0 / 20_922_789_888_000.0,
    -1.0 / 6_402_373_705_728_000.0,
];

/// sin(k·uᵢ) into `sin[i]` and cos(k·uᵢ) into `cos[i]` for every i (the
/// three slices have the same length).
pub(crate) fn sin_cos_scaled(k: f64, u: &[f64], sin: &mut [f64], cos: &mut [f64]) {
    assert!(u.len() == sin.len() && u.len() == cos.len());
    match crate::simd::avx2() {
        Some(avx2) => avx2.run(|| sin_cos_scaled_any(k, u, sin, cos)),
        None => sin_cos_scaled_any(k, u, sin, cos),
    }
}

/// [`sin_cos_scaled`] for whatever the build targets.
#[inline(always)]
fn sin_cos_scaled_any(k: f64, u: &[f64], sin: &mut [f64], cos: &mut [f64]) {
    for ((&u, s), c) in u.iter().zip(sin.iter_mut()).zip(cos.iter_mut()) {
        (*s, *c) = sin_cos_reduced(k * u);
    }
    // Rare: libm where the kernel's reduction does not hold.
    for ((&u, s), c) in u.iter().zip(sin.iter_mut()).zip(cos.iter_mut()) {
        let x = k * u;
        if !(x.abs() <= FAST_LIMIT) {
            (*s, *c) = x.sin_cos();
        }
    }
}

/// Each value of `x` replaced by its sine, as [`sin`] gives it: a loop
/// without dependencies between values, where the one-value call is bound
/// by its polynomial's chain of multiply-adds.
pub(crate) fn sin_in_place(x: &mut [f64]) {
    match crate::simd::avx2() {
        Some(avx2) => avx2.run(|| sin_in_place_any(x)),
        None => sin_in_place_any(x),
    }
}

/// [`sin_in_place`] for whatever the build targets.
#[inline(always)]
fn sin_in_place_any(x: &mut [f64]) {
    // Arguments out of range are rare: listed first, so that the kernel's
    // loop has no branch and vectorises.
    let mut far = [(0usize, 0.0f64); 8];
    let mut n_far = 0;
    let mut far_heap = Vec::new();
    for (i, &v) in x.iter().enumerate() {
        if !(v.abs() <= FAST_LIMIT) {
            if n_far < far.len() {
                far[n_far] = (i, v);
            } else {
                far_heap.push((i, v));
            }
            n_far += 1;
        }
    }
    for v in x.iter_mut() {
        *v = sin_cos_reduced(*v).0;
    }
    for &(i, v) in far[..n_far.min(far.len())].iter().chain(&far_heap) {
        x[i] = v.sin();
    }
}

/// (sin x, cos x) for one argument, the same bits as [`sin_cos_scaled`].
#[cfg(test)]
pub(crate) fn sin_cos(x: f64) -> (f64, f64) {
    if x.abs() <= FAST_LIMIT {
        sin_cos_reduced(x)
    } else {
        x.sin_cos()
    }
}

/// sin x, the same bits as [`sin_cos`]'s first value (without the cosine's work).
#[cfg(test)]
pub(crate) fn sin(x: f64) -> f64 {
    if !(x.abs() <= FAST_LIMIT) {
        return x.sin();
    }
    let (r, quadrant) = reduce(x);
    let z = r * r;
    let v = if quadrant & 1 == 0 {
        sin_poly(r, z)
    } else {
        cos_poly(z)
    };
    f64::from_bits(v.to_bits() ^ ((quadrant & 2) << 62))
}

/// The branch-free kernel, valid for |x| ≤ [`FAST_LIMIT`].
#[inline(always)]
fn sin_cos_reduced(x: f64) -> (f64, f64) {
    let (r, quadrant) = reduce(x);
    let z = r * r;
    let (s, c) = (sin_poly(r, z), cos_poly(z));
    // Quadrant q: (sin, cos) = (s, c), (c, −s), (−s, −c), (−c, s).
    let swap = 0u64.wrapping_sub(quadrant & 1);
    let (sb, cb) = (s.to_bits(), c.to_bits());
    let first = (sb & !swap) | (cb & swap);
    let second = (cb & !swap) | (sb & swap);
    let sin_sign = (quadrant & 2) << 62;
    let cos_sign = ((quadrant + 1) & 2) << 62;
    (
        f64::from_bits(first ^ sin_sign),
        f64::from_bits(second ^ cos_sign),
    )
}

/// r = x − n·π/2 with |r| ≤ π/4 (a hair more at the ties), and n mod 4.
#[inline(always)]
fn reduce(x: f64) -> (f64, u64) {
    let t = x * TWO_OVER_PI + ROUNDER;
    let n = t - ROUNDER;
    ((x - n * PIO2_HEAD) - n * PIO2_TAIL, t.to_bits() & 3)
}

/// sin r for |r| ≤ π/4, given z = r².
#[inline(always)]
fn sin_poly(r: f64, z: f64) -> f64 {
    r + (r * z) * estrin8(&SIN_TAYLOR, z)
}

/// cos r for |r| ≤ π/4, given z = r².
#[inline(always)]
fn cos_poly(z: f64) -> f64 {
    (1.0 - 0.5 * z) + (z * z) * estrin8(&COS_TAYLOR, z)
}

/// Σ cᵢ zⁱ by Estrin's scheme: pairs, then pairs of pairs, so the chain of
/// dependent multiply-adds is 3 long instead of Horner's 7 (the loops of
/// one-value calls are bound by that chain). The terms fall off by ≥ 20
/// times each, so the grouping costs no accuracy.
#[inline(always)]
fn estrin8(c: &[f64; 8], z: f64) -> f64 {
    let z2 = z * z;
    let z4 = z2 * z2;
    let p01 = c[0] + c[1] * z;
    let p23 = c[2] + c[3] * z;
    let p45 = c[4] + c[5] * z;
    let p67 = c[6] + c[7] * z;
    (p01 + p23 * z2) + (p45 + p67 * z2) * z4
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Distance in units of the last place of the reference (0 when equal).
    fn ulps(got: f64, want: f64) -> f64 {
        if got == want {
            return 0.0;
        }
        let ulp = if want == 0.0 {
            f64::MIN_POSITIVE
        } else {
            f64::from_bits(want.abs().to_bits() + 1) - want.abs()
        };
        (got - want).abs() / ulp
    }

    #[test]
    fn sin_and_cos_are_within_two_ulp_of_libm_or_1e_16_absolute() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let mut worst = 0.0f64;
        for i in 0..200_000 {
            let x = match i % 4 {
                0 => rng.random_range(-4.0..4.0),
                1 => rng.random_range(-60.0..60.0),
                2 => rng.random_range(-FAST_LIMIT..FAST_LIMIT),
                _ => rng.random_range(-1e-6..1e-6),
            };
            let (s, c) = sin_cos(x);
            assert_eq!(sin(x).to_bits(), s.to_bits(), "{x}");
            let (ws, wc) = x.sin_cos();
            // Near a zero of the function the reduction's absolute error
            // (≈1e-20 at the range's end) is what counts, not its ulps.
            for (got, want) in [(s, ws), (c, wc)] {
                let err = ulps(got, want);
                assert!(
                    err <= 2.0 || (got - want).abs() <= 1e-16,
                    "x = {x:e}: {got:e} vs libm {want:e} ({err} ulp)"
                );
                if want.abs() > 1e-3 {
                    worst = worst.max(err);
                }
            }
        }
        assert!(worst <= 2.0, "worst {worst} ulp");
    }

    #[test]
    fn quadrant_boundaries_and_exact_points() {
        use std::f64::consts::{FRAC_PI_2, PI};
        for (x, s, c) in [
            (0.0, 0.0, 1.0),
            (FRAC_PI_2, 1.0, 0.0),
            (PI, 0.0, -1.0),
            (-FRAC_PI_2, -1.0, 0.0),
            (3.0 * FRAC_PI_2, -1.0, 0.0),
            (2.0 * PI, 0.0, 1.0),
        ] {
            let (gs, gc) = sin_cos(x);
            assert!(
                (gs - s).abs() < 5e-16 && (gc - c).abs() < 5e-16,
                "{x}: {gs} {gc}"
            );
        }
        // Either side of each multiple of π/4, where the quadrant changes.
        for m in -40..=40 {
            let at = m as f64 * std::f64::consts::FRAC_PI_4;
            for x in [at.next_down(), at, at.next_up(), at - 1e-9, at + 1e-9] {
                let (gs, gc) = sin_cos(x);
                let (ws, wc) = x.sin_cos();
                assert!(
                    (gs - ws).abs() <= 2.3e-16 && (gc - wc).abs() <= 2.3e-16,
                    "{x}"
                );
            }
        }
    }

    /// Equal within 2e-16 absolute (values are at most 1 in size), or both NaN.
    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 2e-16 || (a.is_nan() && b.is_nan())
    }

    #[test]
    fn slices_match_the_one_value_kernel_and_take_libm_out_of_range() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let u: Vec<f64> = (0..257).map(|_| rng.random_range(-1.0..1.0)).collect();
        for k in [0.0, 1e-9, 0.7, 3.1, 47.0, 2e5, f64::INFINITY, f64::NAN] {
            let (mut s, mut c) = (vec![0.0; u.len()], vec![0.0; u.len()]);
            sin_cos_scaled(k, &u, &mut s, &mut c);
            for i in 0..u.len() {
                let (ws, wc) = sin_cos(k * u[i]);
                assert!(close(s[i], ws), "k {k} i {i}: {} vs {ws}", s[i]);
                assert!(close(c[i], wc), "k {k} i {i}: {} vs {wc}", c[i]);
            }
            // The build's fastest form (AVX2 where allowed) against the
            // portable one.
            let (mut s2, mut c2) = (vec![0.0; u.len()], vec![0.0; u.len()]);
            sin_cos_scaled_any(k, &u, &mut s2, &mut c2);
            assert!(s.iter().zip(&s2).all(|(&a, &b)| close(a, b)));
            assert!(c.iter().zip(&c2).all(|(&a, &b)| close(a, b)));
        }
        for x in [-7.3, -0.4, 0.0, 1.1, 2.5, 4.0, 5.9, 1e4, 1e7] {
            assert_eq!(sin(x).to_bits(), sin_cos(x).0.to_bits(), "{x}");
        }
        let far = [
            1e6,
            f64::NAN,
            -2e5,
            f64::INFINITY,
            3e5,
            4e5,
            5e5,
            6e5,
            7e5,
            8e5,
        ];
        let mut xs: Vec<f64> = u.iter().map(|v| v * 40.0).chain(far).collect();
        let want: Vec<f64> = xs.iter().map(|&x| sin(x)).collect();
        sin_in_place(&mut xs);
        for (&got, &want) in xs.iter().zip(&want) {
            assert!(close(got, want), "{got} vs {want}");
        }
        let (s, c) = sin_cos(1e7);
        assert_eq!((s, c), 1e7f64.sin_cos());
        assert!(sin(f64::NAN).is_nan() && sin_cos(f64::INFINITY).1.is_nan());
    }
}
