//! Contrast enhancement and denoising before the threshold (paper, S.I.
//! "Contact zone contour extraction": the raw images were contrast
//! enhanced; docs/design.md, "The image side" step 2).
//!
//! - [`subtract_background_plane`]: removes an illumination gradient by a
//!   least-squares plane through a 1-in-16 subsample of the pixels, refitted
//!   once on those at or below the first plane (membranes are bright and
//!   sparse, so the refit sees background only).
//! - [`gaussian_blur`]: separable Gaussian, kernel truncated at 3σ, edges
//!   clamped. Written here rather than taken from `imageproc` because it runs
//!   on the page's `Vec<f32>` (no `ImageBuffer` copies) and sits in the hot
//!   path of a page's analysis; the horizontal pass feeds the vertical one
//!   through a ring of 2r + 1 rows, so the half-blurred image is never
//!   written out whole. The page's plane removal and blur
//!   ([`plane_free_blur`]) run compiled for AVX2 where the CPU has it
//!   (`crate::simd`), and there the plane fit sums four rows at once, one
//!   row per lane; the portable form is what the scalar build runs.
//!
//! The contrast stretch that follows is in [`super::stretch`].

use crate::raster::Gray;
use crate::simd;

/// Subtract the least-squares plane a + b·x + c·y fitted to the background.
#[cfg(test)]
pub(crate) fn subtract_background_plane(img: &mut Gray) {
    if img.width < 2 || img.height < 2 {
        return;
    }
    let Some(first) = fit_plane(img, None) else {
        return;
    };
    let plane = fit_plane(img, Some(first)).unwrap_or(first);
    let [a, b, c] = plane;
    for y in 0..img.height {
        let row = &mut img.data[y * img.width..(y + 1) * img.width];
        let base = a + c * y as f64;
        for (x, v) in row.iter_mut().enumerate() {
            *v -= (base + b * x as f64) as f32;
        }
    }
}

/// Subsampling stride (both axes) of the background fit: a plane has three
/// parameters, and every 4th pixel of every 4th row is plenty.
const PLANE_STRIDE: usize = 4;

/// Plane through the (subsampled) pixels, or (with `below`) through those at
/// or below that plane, with the portable [`lane_sums`].
#[inline(always)]
#[cfg(test)]
fn fit_plane(img: &Gray, below: Option<[f64; 3]>) -> Option<[f64; 3]> {
    fit_plane_with(img, below, lane_sums::<4>)
}

/// Four rows of the page (see [`fit_plane_with`]).
type Rows4<'a> = [&'a [f32]; 4];

/// The sums of four rows' columns: see [`lane_sums`].
type Sums4 = [[f64; 4]; 5];

/// [`fit_plane`] with the sums of four rows at a time taken by `sums4`
/// ([`lane_sums`], or `simd::Avx2::plane_sums4`). Branch-free
/// weights: the below/above test is a coin toss on noisy background and
/// would defeat branch prediction. Each row's sums are serial chains of
/// dependent additions, so four rows are summed side by side (lane l of
/// each sum is row l, so one vector addition advances all four chains),
/// each in its own x order, and added to the normal equations in row order,
/// as [`fit_plane_reference`] adds them.
#[inline(always)]
fn fit_plane_with(
    img: &Gray,
    below: Option<[f64; 3]>,
    sums4: impl Fn(Rows4, [usize; 4], Option<[f64; 3]>) -> Sums4,
) -> Option<[f64; 3]> {
    let w = img.width;
    let mut eq = NormalEquations::default();
    let rows: Vec<usize> = (0..img.height).step_by(PLANE_STRIDE).collect();
    let mut blocks = rows.chunks_exact(4);
    let row = |y: usize| &img.data[y * w..(y + 1) * w];
    for block in blocks.by_ref() {
        let ys: [usize; 4] = std::array::from_fn(|l| block[l]);
        let sums = sums4(ys.map(row), ys, below);
        for (l, y) in ys.iter().enumerate() {
            eq.add_row(*y as f64, std::array::from_fn(|k| sums[k][l]));
        }
    }
    for &y in blocks.remainder() {
        let sums = lane_sums::<1>([row(y)], [y], below);
        eq.add_row(y as f64, std::array::from_fn(|k| sums[k][0]));
    }
    eq.solve()
}

/// The weighted sums n, Σx, Σx², Σv, Σxv (outer index) of the rows `rows`,
/// numbered `ys` (inner index), over every `PLANE_STRIDE`th pixel (weights:
/// finite, and at or below the plane `below`). The rows' subsampled pixels
/// are first gathered side by side, so the sums read `L` neighbouring
/// values per column.
#[inline(always)]
fn lane_sums<const L: usize>(
    rows: [&[f32]; L],
    ys: [usize; L],
    below: Option<[f64; 3]>,
) -> [[f64; L]; 5] {
    let w = rows[0].len();
    let mut cols = vec![[0f32; L]; w.div_ceil(PLANE_STRIDE)];
    for (l, row) in rows.iter().enumerate() {
        for (col, &v) in cols.iter_mut().zip(row.iter().step_by(PLANE_STRIDE)) {
            col[l] = v;
        }
    }
    let [a, b, c] = below.unwrap_or([f64::INFINITY, 0.0, 0.0]);
    let cy: [f64; L] = std::array::from_fn(|l| c * ys[l] as f64);
    let [mut n, mut sx, mut sxx, mut sv, mut sxv] = [[0.0f64; L]; 5];
    for (i, col) in cols.iter().enumerate() {
        let xf = (i * PLANE_STRIDE) as f64;
        let ax = a + b * xf;
        for l in 0..L {
            let v = col[l] as f64;
            let limit = if below.is_some() {
                ax + cy[l]
            } else {
                f64::INFINITY
            };
            let wt = ((v <= limit) & v.is_finite()) as u8 as f64;
            let v = if v.is_finite() { v } else { 0.0 };
            n[l] += wt;
            sx[l] += wt * xf;
            sxx[l] += wt * xf * xf;
            sv[l] += wt * v;
            sxv[l] += wt * xf * v;
        }
    }
    [n, sx, sxx, sv, sxv]
}

/// The normal equations of the plane a + b·x + c·y, summed row by row.
#[derive(Default)]
struct NormalEquations {
    m: nalgebra::Matrix3<f64>,
    r: nalgebra::Vector3<f64>,
}

impl NormalEquations {
    /// Add one row's sums n, Σx, Σx², Σv, Σxv (row `yf`).
    fn add_row(&mut self, yf: f64, [n, sx, sxx, sv, sxv]: [f64; 5]) {
        let (m, r) = (&mut self.m, &mut self.r);
        m[(0, 0)] += n;
        m[(0, 1)] += sx;
        m[(0, 2)] += n * yf;
        m[(1, 1)] += sxx;
        m[(1, 2)] += sx * yf;
        m[(2, 2)] += n * yf * yf;
        r[0] += sv;
        r[1] += sxv;
        r[2] += sv * yf;
    }

    /// The least-squares plane [a, b, c], if the equations are regular.
    fn solve(mut self) -> Option<[f64; 3]> {
        let m = &mut self.m;
        m[(1, 0)] = m[(0, 1)];
        m[(2, 0)] = m[(0, 2)];
        m[(2, 1)] = m[(1, 2)];
        let s = m.lu().solve(&self.r)?;
        s.iter().all(|v| v.is_finite()).then(|| [s[0], s[1], s[2]])
    }
}

/// [`subtract_background_plane`] then [`gaussian_blur`] of `page`, without
/// copying the page first: the plane is subtracted as the horizontal pass
/// reads each row.
pub(crate) fn plane_free_blur(page: &Gray, sigma_px: f64) -> Gray {
    match simd::avx2() {
        Some(avx2) => avx2.run(|| {
            plane_free_blur_any(page, sigma_px, |rows, ys, below| {
                avx2.plane_sums4(rows, ys, below, PLANE_STRIDE)
            })
        }),
        None => plane_free_blur_any(page, sigma_px, lane_sums::<4>),
    }
}

/// [`plane_free_blur`] for whatever the build targets, the plane fitted
/// with `sums4` (see [`fit_plane_with`]).
#[inline(always)]
fn plane_free_blur_any(
    page: &Gray,
    sigma_px: f64,
    sums4: impl Fn(Rows4, [usize; 4], Option<[f64; 3]>) -> Sums4,
) -> Gray {
    let plane = if page.width < 2 || page.height < 2 {
        None
    } else {
        fit_plane_with(page, None, &sums4)
            .map(|first| fit_plane_with(page, Some(first), &sums4).unwrap_or(first))
    };
    let (w, h) = (page.width, page.height);
    // b·x once per column: the integer-to-float conversion does not
    // vectorise, the f64 add and the narrowing to f32 do (same bits).
    let bx: Vec<f64> = match plane {
        Some([_, b, _]) => (0..w).map(|x| b * x as f64).collect(),
        None => Vec::new(),
    };
    let fill = |y: usize, out: &mut [f32]| {
        let row = &page.data[y * w..(y + 1) * w];
        match plane {
            Some([a, _, c]) => {
                let base = a + c * y as f64;
                for ((o, &v), &bx) in out.iter_mut().zip(row).zip(&bx) {
                    *o = v - (base + bx) as f32;
                }
            }
            None => out.copy_from_slice(row),
        }
    };
    if !(sigma_px > 0.0) || page.data.is_empty() {
        let mut out = Gray::zeros(w, h);
        for y in 0..h {
            fill(y, &mut out.data[y * w..(y + 1) * w]);
        }
        return out;
    }
    let kernel = gaussian_kernel(sigma_px);
    Gray {
        width: w,
        height: h,
        data: separable_blur(w, h, &kernel, fill),
    }
}

/// Blur `img` with a Gaussian of standard deviation `sigma_px` (no-op for σ ≤ 0).
pub fn gaussian_blur(img: &mut Gray, sigma_px: f64) {
    if !(sigma_px > 0.0) || img.data.is_empty() {
        return;
    }
    let (w, h) = (img.width, img.height);
    let kernel = gaussian_kernel(sigma_px);
    img.data = separable_blur(w, h, &kernel, |y, out| {
        out.copy_from_slice(&img.data[y * w..(y + 1) * w])
    });
}

/// Normalised Gaussian kernel of standard deviation `sigma_px`, truncated at 3σ.
fn gaussian_kernel(sigma_px: f64) -> Vec<f32> {
    let r = (3.0 * sigma_px).ceil() as usize;
    let k: Vec<f64> = (0..=2 * r)
        .map(|i| {
            let d = i as f64 - r as f64;
            (-0.5 * d * d / (sigma_px * sigma_px)).exp()
        })
        .collect();
    let sum: f64 = k.iter().sum();
    k.iter().map(|v| (v / sum) as f32).collect()
}

/// The separable blur of the rows `fill(y, row)` writes (edges clamped,
/// symmetric taps paired). The horizontal pass runs one row ahead of the
/// vertical one into a ring of 2r + 1 rows, so the intermediate image never
/// leaves the L1 cache: the same sums in the same order as a full
/// horizontal pass followed by a full vertical one ([`two_pass_blur`]).
/// The taps' rows are picked by a closure, not listed on the heap (two
/// allocations a row otherwise). The vertical pass zero-extends the output
/// by a row and sums into it: appending the sums through `Vec::extend`
/// instead does not vectorise (measured 3× slower), and the zeroing of a
/// row in the L1 cache costs little.
#[inline(always)]
fn separable_blur(
    w: usize,
    h: usize,
    kernel: &[f32],
    mut fill: impl FnMut(usize, &mut [f32]),
) -> Vec<f32> {
    let r = (kernel.len() - 1) / 2;
    let taps = 2 * r + 1;
    let mut ring = vec![0f32; taps * w];
    let mut padded = vec![0f32; w + 2 * r];
    let mut done = 0; // rows of the input blurred horizontally so far
    let mut out = Vec::with_capacity(w * h);
    for y in 0..h {
        while done < (y + r + 1).min(h) {
            fill(done, &mut padded[r..r + w]);
            let slot = done % taps;
            horizontal_row(&mut padded, kernel, &mut ring[slot * w..(slot + 1) * w]);
            done += 1;
        }
        let src = |d: i64| {
            let s = (y as i64 + d).clamp(0, h as i64 - 1) as usize % taps;
            &ring[s * w..(s + 1) * w]
        };
        symmetric_taps(Sink::Append(&mut out), w, kernel, src(0), |j| {
            [src(-(j as i64)), src(j as i64)]
        });
    }
    out
}

/// Horizontal pass of one row: `padded` holds the row at `r..r + w`; its
/// margins are filled by clamping here.
#[inline(always)]
fn horizontal_row(padded: &mut [f32], kernel: &[f32], out: &mut [f32]) {
    let r = (kernel.len() - 1) / 2;
    let w = out.len();
    let (first, last) = (padded[r], padded[r + w - 1]);
    padded[..r].fill(first);
    padded[r + w..].fill(last);
    let padded = &*padded;
    symmetric_taps(Sink::Slice(out), w, kernel, &padded[r..r + w], |j| {
        [&padded[r - j..r - j + w], &padded[r + j..r + j + w]]
    });
}

/// Where [`symmetric_taps`] puts its `w` values.
enum Sink<'a> {
    /// Over a row of that length.
    Slice(&'a mut [f32]),
    /// Appended.
    Append(&'a mut Vec<f32>),
}

/// `out[x] = k[r]·centre[x] + Σ_j k[r+j]·(pair(j)[0][x] + pair(j)[1][x])`,
/// summed in the order j = 1, 2, … For the short kernels of the default σ
/// every tap is summed in one pass over x (the partial sums stay in
/// registers); longer kernels add one tap per pass. The same operations in
/// the same order either way, so the same bits.
#[inline(always)]
fn symmetric_taps<'a>(
    out: Sink,
    w: usize,
    kernel: &[f32],
    centre: &'a [f32],
    pair: impl Fn(usize) -> [&'a [f32]; 2],
) {
    let r = (kernel.len() - 1) / 2;
    match r {
        1 => taps_fixed::<1>(out, w, kernel, centre, pair),
        2 => taps_fixed::<2>(out, w, kernel, centre, pair),
        3 => taps_fixed::<3>(out, w, kernel, centre, pair),
        4 => taps_fixed::<4>(out, w, kernel, centre, pair),
        r => {
            let out = match out {
                Sink::Slice(out) => &mut out[..w],
                Sink::Append(out) => {
                    let start = out.len();
                    out.resize(start + w, 0.0);
                    &mut out[start..]
                }
            };
            for (o, &p) in out.iter_mut().zip(centre) {
                *o = kernel[r] * p;
            }
            for j in 1..=r {
                let [a, b] = pair(j);
                for ((o, &a), &b) in out.iter_mut().zip(a).zip(b) {
                    *o += kernel[r + j] * (a + b);
                }
            }
        }
    }
}

/// [`symmetric_taps`] for a kernel radius `R` known at compile time.
#[inline(always)]
fn taps_fixed<'a, const R: usize>(
    out: Sink,
    w: usize,
    kernel: &[f32],
    centre: &'a [f32],
    pair: impl Fn(usize) -> [&'a [f32]; 2],
) {
    let centre = &centre[..w];
    let k: [f32; R] = std::array::from_fn(|j| kernel[R + 1 + j]);
    let a: [&[f32]; R] = std::array::from_fn(|j| &pair(j + 1)[0][..w]);
    let b: [&[f32]; R] = std::array::from_fn(|j| &pair(j + 1)[1][..w]);
    let k0 = kernel[R];
    let tap = |x: usize| {
        let mut v = k0 * centre[x];
        for j in 0..R {
            v += k[j] * (a[j][x] + b[j][x]);
        }
        v
    };
    match out {
        Sink::Slice(out) => {
            for (x, o) in out[..w].iter_mut().enumerate() {
                *o = tap(x);
            }
        }
        Sink::Append(out) => {
            let start = out.len();
            out.resize(start + w, 0.0);
            for (x, o) in out[start..].iter_mut().enumerate() {
                *o = tap(x);
            }
        }
    }
}

/// Reference for [`separable_blur`]: a whole horizontal pass, then a whole
/// vertical one, each tap read with clamped indices.
#[cfg(test)]
fn two_pass_blur(img: &Gray, kernel: &[f32]) -> Vec<f32> {
    let (w, h) = (img.width as i64, img.height as i64);
    let r = (kernel.len() - 1) as i64 / 2;
    let at = |d: &[f32], x: i64, y: i64| d[(y.clamp(0, h - 1) * w + x.clamp(0, w - 1)) as usize];
    let pass = |d: &[f32], dx: i64, dy: i64| -> Vec<f32> {
        (0..h * w)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                let mut v = kernel[r as usize] * at(d, x, y);
                for j in 1..=r {
                    let pair = at(d, x - j * dx, y - j * dy) + at(d, x + j * dx, y + j * dy);
                    v += kernel[(r + j) as usize] * pair;
                }
                v
            })
            .collect()
    };
    pass(&pass(&img.data, 1, 0), 0, 1)
}

#[cfg(test)]
/// [`fit_plane`] one row at a time, one pixel at a time (the reference it
/// is tested against).
fn fit_plane_reference(img: &Gray, below: Option<[f64; 3]>) -> Option<[f64; 3]> {
    let mut m = nalgebra::Matrix3::<f64>::zeros();
    let mut r = nalgebra::Vector3::<f64>::zeros();
    let [a, b, c] = below.unwrap_or([f64::INFINITY, 0.0, 0.0]);
    for y in (0..img.height).step_by(PLANE_STRIDE) {
        let row = &img.data[y * img.width..(y + 1) * img.width];
        let yf = y as f64;
        let (mut n, mut sx, mut sxx, mut sv, mut sxv) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for x in (0..img.width).step_by(PLANE_STRIDE) {
            let v = row[x] as f64;
            let xf = x as f64;
            let limit = if below.is_some() {
                a + b * xf + c * yf
            } else {
                f64::INFINITY
            };
            let w = ((v <= limit) & v.is_finite()) as u8 as f64;
            let v = if v.is_finite() { v } else { 0.0 };
            n += w;
            sx += w * xf;
            sxx += w * xf * xf;
            sv += w * v;
            sxv += w * xf * v;
        }
        m[(0, 0)] += n;
        m[(0, 1)] += sx;
        m[(0, 2)] += n * yf;
        m[(1, 1)] += sxx;
        m[(1, 2)] += sx * yf;
        m[(2, 2)] += n * yf * yf;
        r[0] += sv;
        r[1] += sxv;
        r[2] += sv * yf;
    }
    m[(1, 0)] = m[(0, 1)];
    m[(2, 0)] = m[(0, 2)];
    m[(2, 1)] = m[(1, 2)];
    let s = m.lu().solve(&r)?;
    s.iter().all(|v| v.is_finite()).then(|| [s[0], s[1], s[2]])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plane_is_removed_exactly() {
        let mut g = Gray::zeros(30, 20);
        for y in 0..20 {
            for x in 0..30 {
                g.data[y * 30 + x] = 100.0 + 2.0 * x as f32 - 1.5 * y as f32;
            }
        }
        subtract_background_plane(&mut g);
        assert!(g.data.iter().all(|v| v.abs() < 1e-2), "{:?}", g.range());
    }

    /// A tilted background, bright lines, seeded noise and (optionally) a
    /// few non-finite pixels, on a `w`×`h` page.
    fn test_page(w: usize, h: usize, seed: u64, non_finite: bool) -> Gray {
        let mut state = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
        let mut g = Gray::zeros(w, h);
        for (i, v) in g.data.iter_mut().enumerate() {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            let (x, y) = ((i % w) as f32, (i / w) as f32);
            let noise = (state >> 40) as f32 / 1.6e5;
            let line = if ((x + 0.4 * y) as usize).is_multiple_of(11) {
                90.0
            } else {
                0.0
            };
            *v = 150.0 + 0.9 * x - 1.7 * y + line + noise;
        }
        if non_finite {
            // Non-finite pixels the subsample reads, in different lanes.
            for (x, y, v) in [
                (0, h / 2, f32::NAN),
                (4, 4, f32::NAN),
                (8, 8, f32::NEG_INFINITY),
                (0, 12, f32::INFINITY),
            ] {
                if x < w && y < h {
                    g.data[y * w + x] = v;
                }
            }
        }
        g
    }

    /// Planes agree to `tol` relative to the page's intensity scale.
    fn planes_close(a: Option<[f64; 3]>, b: Option<[f64; 3]>, tol: f64) -> bool {
        match (a, b) {
            (None, None) => true,
            (Some(a), Some(b)) => (0..3).all(|i| (a[i] - b[i]).abs() <= tol * (1.0 + b[i].abs())),
            _ => false,
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::test_runner::Config::with_cases(64))]

        /// The four-rows-at-a-time plane fit (portable and AVX2) against the
        /// plain one row, one pixel at a time; heights leave 0–3 rows after
        /// the 4-row blocks.
        #[test]
        fn plane_fit_matches_the_row_by_row_reference(
            w in 3usize..80, h in 2usize..70, seed in 0u64..1_000_000, non_finite: bool
        ) {
            let g = test_page(w, h, seed, non_finite);
            let first = fit_plane(&g, None);
            proptest::prop_assert!(planes_close(first, fit_plane_reference(&g, None), 1e-12));
            if let Some(p) = first {
                proptest::prop_assert!(planes_close(
                    fit_plane(&g, Some(p)),
                    fit_plane_reference(&g, Some(p)),
                    1e-12
                ));
            }
            if let Some(avx2) = crate::simd::avx2() {
                let sums4 = |r: Rows4, ys, b| avx2.plane_sums4(r, ys, b, PLANE_STRIDE);
                proptest::prop_assert!(planes_close(fit_plane_with(&g, None, sums4), first, 1e-12));
                if let Some(p) = first {
                    proptest::prop_assert!(planes_close(
                        fit_plane_with(&g, Some(p), sums4),
                        fit_plane_reference(&g, Some(p)),
                        1e-12
                    ));
                }
            }
        }

        /// The fused plane removal and blur (the build's fastest form)
        /// against the plane removed and the blur run on a copy.
        #[test]
        fn plane_free_blur_matches_plane_then_blur_on_a_copy(
            w in 2usize..60, h in 2usize..50, seed in 0u64..1_000_000, sigma in 0.0f64..3.0
        ) {
            let g = test_page(w, h, seed, false);
            let fast = plane_free_blur(&g, sigma);
            let mut reference = g.clone();
            subtract_background_plane(&mut reference);
            gaussian_blur(&mut reference, sigma);
            for (a, b) in fast.data.iter().zip(&reference.data) {
                proptest::prop_assert!((a - b).abs() <= 1e-4 * (1.0 + b.abs()), "{a} vs {b}");
            }
        }

        /// The ring blur against a whole horizontal pass, then a whole
        /// vertical one, on sizes around the kernel's length (edge rows
        /// clamp into the ring) and wider.
        #[test]
        fn ring_blur_matches_two_full_passes(
            w in 1usize..70, h in 1usize..45, seed in 0u64..1_000_000, sigma in 0.3f64..3.0
        ) {
            let mut g = test_page(w, h, seed, false);
            let reference = two_pass_blur(&g, &gaussian_kernel(sigma));
            gaussian_blur(&mut g, sigma);
            for (a, b) in g.data.iter().zip(&reference) {
                proptest::prop_assert!((a - b).abs() <= 1e-5 * (1.0 + b.abs()), "{a} vs {b}");
            }
        }
    }

    #[test]
    fn blur_keeps_mass_and_spreads_a_point_like_a_gaussian() {
        let mut g = Gray::zeros(41, 41);
        g.data[20 * 41 + 20] = 1.0;
        gaussian_blur(&mut g, 2.0);
        let sum: f32 = g.data.iter().sum();
        assert!((sum - 1.0).abs() < 1e-4);
        // Second moment along x equals σ² (truncation at 3σ removes < 1%).
        let var: f32 = (0..41)
            .flat_map(|y| (0..41).map(move |x| (x, y)))
            .map(|(x, y)| g.at(x, y) * (x as f32 - 20.0).powi(2))
            .sum();
        assert!((var - 4.0).abs() < 0.15, "var {var}");
    }
}
