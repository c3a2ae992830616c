//! Each cell's closed sub-pixel membrane outline and its reduced area
//! τ = 4π·area/perimeter² (the 2D section's reduced area, as the simulator
//! defines it; paper Methods "Simulations").
//!
//! Method:
//! 1. The cell's interior (a face of the skeleton) is traced (Moore
//!    neighbour tracing, Jacob's stop) into an ordered closed chain.
//! 2. Each chain pixel is moved outwards along the chain's normal onto the
//!    membrane's centre line: the intensity-weighted centroid across the
//!    ridge ([`super::subpixel::centre_along`]). Free membranes and each
//!    cell's share of its interfaces lie on the same ridge, so two cells in
//!    contact share the centre line of their interface.
//! 3. x(t) and y(t) (t the chain's normalised length) are fitted by a
//!    truncated Fourier series — least squares, harmonics up to a shortest
//!    wavelength of [`SHORTEST_WAVELENGTH_UM`] and at most one per
//!    [`POINTS_PER_HARMONIC`] chain points — a careful hand's smoothing
//!    of the ridge: pixel steps and noise above that scale are gone, corners
//!    of the contact's junctions are kept to that scale.
//!    Where the ridge lies on one of the cell's interfaces, it may hold two
//!    membranes a gap g apart (the simulator keeps them near d0 ≈ 0.5 µm),
//!    and the cell's own membrane is taken g/2 inside the shared ridge.
//!    The blur σ² is a least-squares fit of a Gaussian plus a constant to
//!    the cell's mean profile across its free membrane (each profile
//!    centred on its ridge point), g/2 a fit of two such Gaussians ±g/2
//!    apart to the mean profile across its contacts; averaging before the
//!    fit keeps the noise out (the second moment of single profiles, used
//!    before, read σ² 15% low on clean pages and up to 1.9× high on noisy
//!    ones).
//! 4. Blur moves a curved ridge towards its centre of curvature, and bends
//!    junctions and contacts in ways no formula gives: the outlines of all
//!    an aggregate's cells are deblurred together by matching their
//!    rendered ridges to the page's ([`super::outline_deblur`]); area and
//!    perimeter are taken on the dense deblurred outline
//!    ([`CellGeometry::of_polygon`]). (The first-order shift σ²κ/2 used
//!    before amplified the fit's noise and pixel steps by 1 + σ²ω²/2 per
//!    harmonic and left simulated doublets' τ 0.007 low, rouleaux' 0.016.)
//! 5. Noise, bias and spread: the residuals of the fit are resampled
//!    (bootstrap, seeded, [`BOOTSTRAP`] draws), each draw's change of the
//!    page fit passed to the outline with the deblurring's per-harmonic
//!    gain. A wiggle lengthens an outline whatever its sign, so the draws'
//!    mean area and perimeter exceed the estimate's by the noise's bias,
//!    which is taken off (Efron & Tibshirani, "An Introduction to the
//!    Bootstrap", 1993, ch. 10); their spread of τ is the statistical part
//!    of `tau_err` (1σ). The deblurring's own uncertainty (a third of its
//!    change of τ) and the method's residual spread [`METHOD_TAU_SIGMA`]
//!    are added in quadrature; the latter is set so that `tau_err` covers
//!    68% of the errors on rendered sets no test uses (`render --set`
//!    seed 7 standard, seed 8 rouleaux, seed 9 steep-noisy; `--design-set`
//!    seed 11, τ 0.55–0.70: 0.008, 72% of their 355 cells; see
//!    `examples/evaluate_image.rs`). One constant for all: the simulated
//!    doublets' errors are covered more often than that (80–90%), the
//!    parametric renders' with their sharp junction corners less
//!    (58–71%).
//!
//! Written by hand: the trace and a small dense least-squares fit; no crate
//! does ridge-fitted closed contours.

use super::outline_deblur::{deblur, Deblurred};
use super::subpixel::{bilinear, centre_along};
use crate::measure::reduced_area::{
    polygon_area, polygon_perimeter, reduced_area, signed_polygon_area, CellGeometry,
};
use crate::raster::Gray;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;
use std::f64::consts::PI;

/// Shortest wavelength kept by the Fourier fit of an outline (µm): well
/// below a rim's radius of curvature (≈ 1 µm) times 2π; 2 µm measured worse
/// (junction corners cut: τ +0.02 to +0.05 on rendered sets).
pub(crate) const SHORTEST_WAVELENGTH_UM: f64 = 1.0;
/// Points of the dense outline the geometry is taken on.
const DENSE_POINTS: usize = 512;
/// Bootstrap draws of the τ error.
const BOOTSTRAP: usize = 40;
/// The method's own spread of τ (1σ) beyond the bootstrap and the
/// deblurring term: junction corners rounded to the fit's shortest
/// wavelength, the blur and the contact's gap read from mean profiles
/// (module header, step 5).
const METHOD_TAU_SIGMA: f64 = 0.008;
/// Chain points per fitted harmonic at least.
const POINTS_PER_HARMONIC: usize = 4;
/// Distance (pixels) within which a ridge point belongs to an interface.
const CONTACT_PX: f64 = 1.5;
/// Fewest chain pixels a cell needs for an outline.
const MIN_CHAIN: usize = 16;
/// Fewest free-membrane profiles the blur is read from.
const MIN_PROFILES: usize = 8;

/// One cell's measured outline.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CellOutline {
    /// Index of the cell in its aggregate (the interfaces' `cells` refer to it).
    pub index: usize,
    /// Area, perimeter, τ, diameter, thickness of the fitted outline.
    #[serde(flatten)]
    pub geometry: CellGeometry,
    /// 1σ error of τ.
    pub tau_err: f64,
    /// Whether the outline comes within the border margin of the image edge.
    pub touches_border: bool,
    /// The fitted outline (pixels, closed, for overlays).
    #[serde(skip)]
    pub(crate) points_px: Vec<[f64; 2]>,
}

impl CellOutline {
    /// Area centroid of the fitted outline (pixels).
    pub fn centroid_px(&self) -> [f64; 2] {
        crate::measure::reduced_area::polygon_centroid(&self.points_px)
    }
}

/// The ordered outer boundary of the region `label` in a label grid of
/// width `w` and height `h` (local coordinates), starting at its first
/// pixel in raster order; each boundary pixel once per visit.
pub(crate) fn trace_region(labels: &[u32], w: usize, h: usize, label: u32) -> Vec<[i64; 2]> {
    let inside = |x: i64, y: i64| {
        x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h && {
            labels[y as usize * w + x as usize] == label
        }
    };
    let Some(first) = labels.iter().position(|&l| l == label) else {
        return Vec::new();
    };
    let start = [(first % w) as i64, (first / w) as i64];
    // Clockwise on screen (y down), starting west.
    const DIRS: [[i64; 2]; 8] = [
        [-1, 0],
        [-1, -1],
        [0, -1],
        [1, -1],
        [1, 0],
        [1, 1],
        [0, 1],
        [-1, 1],
    ];
    let mut out = vec![start];
    let (mut p, mut back) = (start, 0usize); // entered from the west
    let limit = 4 * labels.len() + 8;
    for _ in 0..limit {
        let mut next = None;
        for k in 1..=8 {
            let d = (back + k) % 8;
            let q = [p[0] + DIRS[d][0], p[1] + DIRS[d][1]];
            if inside(q[0], q[1]) {
                next = Some((q, d));
                break;
            }
        }
        let Some((q, d)) = next else {
            return out; // a single pixel
        };
        // Radial sweep: the next search starts just past the direction
        // pointing from q back at p.
        back = (d + 4) % 8;
        if q == start && out.len() > 1 {
            break;
        }
        out.push(q);
        p = q;
    }
    out
}

/// What a cell's chain alone fixes: each chain pixel's outward normal and
/// the Fourier basis over the chain's normalised length. The page's fit and
/// every fit of the deblurring's drawings share it.
pub(crate) struct ChainFrame {
    normals: Vec<[f64; 2]>,
    basis: DMatrix<f64>,
    chol: nalgebra::linalg::Cholesky<f64, nalgebra::Dyn>,
    /// Highest harmonic fitted.
    pub(crate) k_max: usize,
}

impl ChainFrame {
    /// The frame of `chain` (ordered interior boundary, pixels); `None`
    /// for a chain too short to fit.
    pub(crate) fn new(chain: &[[f64; 2]], pixel_um: f64) -> Option<ChainFrame> {
        let n = chain.len();
        if n < MIN_CHAIN {
            return None;
        }
        // Orientation: outward normal is the tangent turned towards the outside.
        let ccw_screen = signed_polygon_area(chain) > 0.0;
        let mut t = Vec::with_capacity(n);
        let mut total = 0.0;
        for i in 0..n {
            t.push(total);
            let (a, b) = (chain[i], chain[(i + 1) % n]);
            total += (b[0] - a[0]).hypot(b[1] - a[1]);
        }
        let t: Vec<f64> = t.iter().map(|v| v / total).collect();
        let normals = (0..n)
            .map(|i| {
                let (a, b) = (chain[(i + n - 3) % n], chain[(i + 3) % n]);
                let (tx, ty) = (b[0] - a[0], b[1] - a[1]);
                let l = tx.hypot(ty).max(1e-9);
                // Screen coordinates (y down): for a counter-clockwise chain
                // in the shoelace sense the outside is to the right of the
                // tangent.
                if ccw_screen {
                    [ty / l, -tx / l]
                } else {
                    [-ty / l, tx / l]
                }
            })
            .collect();
        // Harmonics: down to the shortest wavelength, and no more than one
        // per POINTS_PER_HARMONIC chain points, so the fit stays a
        // smoothing of the pixel chain, never its interpolation.
        let k_max = ((total * pixel_um / SHORTEST_WAVELENGTH_UM).round() as usize)
            .min(n / POINTS_PER_HARMONIC)
            .clamp(3, (n - 1) / 2 - 1);
        let basis = fourier_basis(&t, k_max);
        let chol = (basis.transpose() * &basis).cholesky()?;
        Some(ChainFrame {
            normals,
            basis,
            chol,
            k_max,
        })
    }

    /// Least-squares Fourier coefficients of the values `v` at the chain's points.
    fn solve(&self, v: &DVector<f64>) -> DVector<f64> {
        self.chol.solve(&(self.basis.transpose() * v))
    }
}

/// The ridge fit of one cell's outline: the Fourier coefficients of x(t),
/// y(t) (in its [`ChainFrame`]), their residuals and the blur.
pub(crate) struct RidgeFit {
    /// Fourier coefficients of x(t) and y(t) (constant, then cos, sin per harmonic).
    pub(crate) cx: DVector<f64>,
    pub(crate) cy: DVector<f64>,
    rx: DVector<f64>,
    ry: DVector<f64>,
    /// Blur σ² of the free membrane's mean profile (pixels²; 0 without one).
    pub(crate) blur_sigma2_px2: f64,
}

/// Steps 2–3 of the module header on one cell: `chain` its ordered
/// interior boundary (pixels; `frame` its frame), `contacts_px` its
/// interfaces' polylines, both in `image`'s coordinates.
pub(crate) fn ridge_fit(
    frame: &ChainFrame,
    chain: &[[f64; 2]],
    contacts_px: &[&[[f64; 2]]],
    image: &Gray,
) -> RidgeFit {
    let n = chain.len();
    let mut ridge = Vec::with_capacity(n);
    let mut on_contacts = Vec::with_capacity(n);
    // Sums of the profiles across the ridge, free membrane and contact.
    let (mut free, mut contact_sum) = (ProfileSum::default(), ProfileSum::default());
    for (q, nrm) in chain.iter().zip(&frame.normals) {
        let p0 = [q[0] + nrm[0], q[1] + nrm[1]];
        let p = centre_along(image, p0, *nrm).unwrap_or(p0);
        let contact = on_contact(p, contacts_px);
        if let (Some(v), Some(c)) = (ridge_profile(image, p, *nrm), contact) {
            if c {
                contact_sum.add(&v)
            } else {
                free.add(&v)
            }
        }
        ridge.push(p);
        on_contacts.push(contact == Some(true));
    }
    // The blur σ² from the mean free-membrane profile, the half gap of
    // two membranes under one ridge from the mean contact profile (each a
    // least-squares fit of the model profile plus a constant: averaging
    // first keeps the noise out of the width).
    let blur_sigma2_px2 = free
        .mean()
        .filter(|_| free.count >= MIN_PROFILES)
        .map_or(0.0, |v| fit_blur(&v));
    // Each cell's own membrane lies g/2 inside the shared ridge.
    let half_gap_px = contact_sum
        .mean()
        .filter(|_| blur_sigma2_px2 > 0.0)
        .map_or(0.0, |v| fit_half_gap(&v, blur_sigma2_px2));
    for ((p, nrm), contact) in ridge.iter_mut().zip(&frame.normals).zip(&on_contacts) {
        if *contact {
            p[0] -= half_gap_px * nrm[0];
            p[1] -= half_gap_px * nrm[1];
        }
    }
    let xs = DVector::from_iterator(n, ridge.iter().map(|p| p[0]));
    let ys = DVector::from_iterator(n, ridge.iter().map(|p| p[1]));
    let (cx, cy) = (frame.solve(&xs), frame.solve(&ys));
    let (rx, ry) = (&xs - &frame.basis * &cx, &ys - &frame.basis * &cy);
    RidgeFit {
        cx,
        cy,
        rx,
        ry,
        blur_sigma2_px2,
    }
}

/// One cell of an aggregate fitted on the page: its inputs, frame and fit.
pub(crate) struct PageCell<'a> {
    pub(crate) input: &'a CellInput<'a>,
    pub(crate) frame: ChainFrame,
    pub(crate) fit: RidgeFit,
}

/// What one cell's outline needs: its index in the aggregate, its ordered
/// interior boundary (pixels) and its interfaces' polylines (pixels).
pub(crate) struct CellInput<'a> {
    pub(crate) index: usize,
    pub(crate) chain: &'a [[f64; 2]],
    pub(crate) contacts_px: Vec<&'a [[f64; 2]]>,
}

/// The outlines of one aggregate's cells (module header): `image` the
/// denoised page, `pixel_um` the pixel size. A cell whose ridge cannot be
/// fitted gets no outline.
pub(crate) fn fit_outlines(
    cells: &[CellInput<'_>],
    image: &Gray,
    pixel_um: f64,
    border_margin_px: usize,
) -> Vec<CellOutline> {
    let page: Vec<PageCell> = cells
        .iter()
        .filter_map(|input| {
            let frame = ChainFrame::new(input.chain, pixel_um)?;
            let fit = ridge_fit(&frame, input.chain, &input.contacts_px, image);
            Some(PageCell { input, frame, fit })
        })
        .collect();
    let deblurred = deblur(&page);
    page.iter()
        .zip(deblurred)
        .filter_map(|(c, d)| outline_of(c, &d, image, pixel_um, border_margin_px))
        .collect()
}

/// One cell's outline from its page fit and its deblurred coefficients:
/// the geometry, its noise bias and spread by the bootstrap (step 5).
fn outline_of(
    cell: &PageCell<'_>,
    d: &Deblurred,
    image: &Gray,
    pixel_um: f64,
    border_margin_px: usize,
) -> Option<CellOutline> {
    let (frame, fit) = (&cell.frame, &cell.fit);
    let n = cell.input.chain.len();
    let dense = dense_outline(&d.cx, &d.cy, frame.k_max);
    let estimate = CellGeometry::of_polygon(&to_um(&dense, pixel_um))?;
    // Bootstrap of the residuals (a fixed LCG: seeded, thread-independent);
    // each draw's change of the page fit passes the deblurring with its
    // per-harmonic gain.
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15 ^ (n as u64);
    let mut draw = || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((state >> 33) as usize) % n
    };
    let fitted_x = &frame.basis * &fit.cx;
    let fitted_y = &frame.basis * &fit.cy;
    // The raw residuals, each coordinate drawn on its own. (Drawing each
    // point's residual vector whole and inflating it by √(n/(n − p)) for
    // the p fitted coefficients is the textbook bootstrap; it takes twice
    // the noise bias off, which leaves simulated doublets' τ unbiased
    // (+0.001) but parametric renders' +0.010 high and moves the
    // posterior's threshold groups low enough that the shipped 110 mg/ml
    // interval misses its truth: docs/analysis.md.)
    let mut areas = Vec::with_capacity(BOOTSTRAP);
    let mut perimeters = Vec::with_capacity(BOOTSTRAP);
    let gained = |b: DVector<f64>, page: &DVector<f64>, out: &DVector<f64>| {
        DVector::from_iterator(
            out.len(),
            (0..out.len()).map(|j| out[j] + d.gain[j.div_ceil(2)] * (b[j] - page[j])),
        )
    };
    for _ in 0..BOOTSTRAP {
        let bx = DVector::from_iterator(n, (0..n).map(|i| fitted_x[i] + fit.rx[draw()]));
        let by = DVector::from_iterator(n, (0..n).map(|i| fitted_y[i] + fit.ry[draw()]));
        let x = gained(frame.solve(&bx), &fit.cx, &d.cx);
        let y = gained(frame.solve(&by), &fit.cy, &d.cy);
        let p = to_um(&dense_outline(&x, &y, frame.k_max), pixel_um);
        areas.push(polygon_area(&p));
        perimeters.push(polygon_perimeter(&p));
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    // Noise lengthens an outline (a wiggle adds length whatever its sign):
    // the bootstrap's mean excess over the estimate is taken off.
    let mut area = estimate.area_um2 - (mean(&areas) - estimate.area_um2);
    let mut perimeter = estimate.perimeter_um - (mean(&perimeters) - estimate.perimeter_um);
    if !(area > 0.0 && perimeter > 0.0) {
        // Only on a degenerate outline; the estimate is all there is.
        (area, perimeter) = (estimate.area_um2, estimate.perimeter_um);
    }
    let taus: Vec<f64> = areas
        .iter()
        .zip(&perimeters)
        .map(|(a, p)| reduced_area(*a, *p))
        .collect();
    let tau_mean = mean(&taus);
    let var = taus.iter().map(|v| (v - tau_mean).powi(2)).sum::<f64>() / (BOOTSTRAP - 1) as f64;
    let geometry = CellGeometry {
        area_um2: area,
        perimeter_um: perimeter,
        tau: reduced_area(area, perimeter),
        ..estimate
    };
    let plain = dense_outline(&fit.cx, &fit.cy, frame.k_max);
    let tau_plain = reduced_area(polygon_area(&plain), polygon_perimeter(&plain));
    let correction = estimate.tau - tau_plain;
    let tau_err = (var + (correction / 3.0).powi(2) + METHOD_TAU_SIGMA.powi(2)).sqrt();
    let m = border_margin_px as f64;
    let touches_border = dense.iter().any(|p| {
        p[0] < m
            || p[1] < m
            || p[0] > (image.width - 1) as f64 - m
            || p[1] > (image.height - 1) as f64 - m
    });
    Some(CellOutline {
        index: cell.input.index,
        geometry,
        tau_err,
        touches_border,
        points_px: dense,
    })
}

/// Pixel points to µm.
fn to_um(pts: &[[f64; 2]], pixel_um: f64) -> Vec<[f64; 2]> {
    pts.iter()
        .map(|p| [p[0] * pixel_um, p[1] * pixel_um])
        .collect()
}

/// Whether the ridge point `p` lies on one of the cell's interfaces
/// (within [`CONTACT_PX`] of a point of its polyline and 2·[`CONTACT_PX`] clear of its
/// junctions, where a third membrane joins); `None` near a junction.
fn on_contact(p: [f64; 2], contacts_px: &[&[[f64; 2]]]) -> Option<bool> {
    let mut found = false;
    for line in contacts_px {
        let near_end = [line.first(), line.last()]
            .into_iter()
            .flatten()
            .any(|q| (p[0] - q[0]).hypot(p[1] - q[1]) < 2.0 * CONTACT_PX);
        // The polylines are pixel-dense: their points stand for their segments.
        let near = line
            .iter()
            .any(|q| (p[0] - q[0]).hypot(p[1] - q[1]) < CONTACT_PX);
        if near && near_end {
            return None;
        }
        found |= near;
    }
    Some(found)
}

/// Half length (pixels) and samples of the profiles across a ridge.
const PROFILE_HALF_PX: f64 = 4.0;
const PROFILE_STEPS: usize = 33;
/// Half length (pixels) of the profile the model is fitted over: the blur's
/// ±2σ and a contact's two membranes, not the next cell's rim.
const FIT_HALF_PX: f64 = 3.0;

/// Abscissa (pixels) of profile sample `k`.
fn profile_s(k: usize) -> f64 {
    -PROFILE_HALF_PX + 2.0 * PROFILE_HALF_PX * k as f64 / (PROFILE_STEPS - 1) as f64
}

/// The page's profile across the ridge at `p` along `n`.
fn ridge_profile(image: &Gray, p: [f64; 2], n: [f64; 2]) -> Option<[f64; PROFILE_STEPS]> {
    let mut vs = [0.0f64; PROFILE_STEPS];
    for (k, v) in vs.iter_mut().enumerate() {
        let s = profile_s(k);
        *v = bilinear(image, p[0] + s * n[0], p[1] + s * n[1])?;
    }
    Some(vs)
}

/// A running sum of profiles.
#[derive(Default)]
struct ProfileSum {
    sum: Option<[f64; PROFILE_STEPS]>,
    count: usize,
}

impl ProfileSum {
    fn add(&mut self, v: &[f64; PROFILE_STEPS]) {
        let s = self.sum.get_or_insert([0.0; PROFILE_STEPS]);
        for (a, b) in s.iter_mut().zip(v) {
            *a += b;
        }
        self.count += 1;
    }

    fn mean(&self) -> Option<[f64; PROFILE_STEPS]> {
        let mut s = self.sum?;
        s.iter_mut().for_each(|v| *v /= self.count as f64);
        Some(s)
    }
}

/// Residual sum of squares of the best `a·model + b` over the fitted part
/// of the profile `v` (`model(s)` at each abscissa s).
fn shape_misfit(v: &[f64; PROFILE_STEPS], model: impl Fn(f64) -> f64) -> f64 {
    let (mut n, mut sm, mut sv, mut smm, mut smv, mut svv) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for (k, y) in v.iter().enumerate() {
        let s = profile_s(k);
        if s.abs() > FIT_HALF_PX + 1e-9 {
            continue;
        }
        let m = model(s);
        n += 1.0;
        sm += m;
        sv += y;
        smm += m * m;
        smv += m * y;
        svv += y * y;
    }
    let det = n * smm - sm * sm;
    if det.abs() < 1e-12 {
        return f64::INFINITY;
    }
    let a = (n * smv - sm * sv) / det;
    let b = (sv - a * sm) / n;
    // Σ (y − a m − b)², expanded.
    svv + a * a * smm + b * b * n - 2.0 * a * smv - 2.0 * b * sv + 2.0 * a * b * sm
}

/// The value on `grid` with the smallest `misfit`, refined by a parabola
/// through it and its two neighbours; `None` at the grid's last point (no
/// minimum inside; the first is a valid answer, e.g. no gap).
fn best_on_grid(grid: &[f64], misfit: impl Fn(f64) -> f64) -> Option<f64> {
    let e: Vec<f64> = grid.iter().map(|&x| misfit(x)).collect();
    let i = (0..e.len()).min_by(|&a, &b| e[a].total_cmp(&e[b]))?;
    if !e[i].is_finite() || i + 1 == e.len() {
        return None;
    }
    if i == 0 {
        return Some(grid[0]);
    }
    let (x0, x1, x2) = (grid[i - 1], grid[i], grid[i + 1]);
    let (e0, e1, e2) = (e[i - 1], e[i], e[i + 1]);
    let den = (x0 - x1) * (x0 - x2) * (x1 - x2);
    let a = (x2 * (e1 - e0) + x1 * (e0 - e2) + x0 * (e2 - e1)) / den;
    let b = (x2 * x2 * (e0 - e1) + x1 * x1 * (e2 - e0) + x0 * x0 * (e1 - e2)) / den;
    Some(if a > 0.0 {
        (-b / (2.0 * a)).clamp(x0, x2)
    } else {
        x1
    })
}

/// Largest blur σ² (pixels²) read from a profile: σ = 3 px, the profile's
/// fitted half length.
pub(crate) const MAX_BLUR_SIGMA2_PX2: f64 = 9.0;

/// Blur σ² (pixels²) of a single membrane's mean profile (grid 0.2 to
/// [`MAX_BLUR_SIGMA2_PX2`] px² in steps of 3%); 0 when the best fit is at the
/// grid's top or the first point (no membrane-like profile).
fn fit_blur(v: &[f64; PROFILE_STEPS]) -> f64 {
    let grid: Vec<f64> = (0..)
        .map(|k| 0.2 * 1.03f64.powi(k))
        .take_while(|s2| *s2 <= MAX_BLUR_SIGMA2_PX2)
        .collect();
    match best_on_grid(&grid, |s2| shape_misfit(v, |s| (-s * s / (2.0 * s2)).exp())) {
        Some(s2) if s2 > grid[0] => s2,
        _ => 0.0,
    }
}

/// Half gap (pixels) of two membranes blurred by `sigma2` under the mean
/// contact profile `v` (0 when one membrane fits best).
fn fit_half_gap(v: &[f64; PROFILE_STEPS], sigma2: f64) -> f64 {
    let grid: Vec<f64> = (0..=120).map(|k| 0.02 * k as f64).collect();
    best_on_grid(&grid, |h| {
        shape_misfit(v, |s| {
            (-(s - h) * (s - h) / (2.0 * sigma2)).exp()
                + (-(s + h) * (s + h) / (2.0 * sigma2)).exp()
        })
    })
    // No minimum below 2.4 px: not two membranes this profile can tell.
    .unwrap_or(0.0)
}

fn fourier_basis(t: &[f64], k_max: usize) -> DMatrix<f64> {
    DMatrix::from_fn(t.len(), 2 * k_max + 1, |i, j| {
        if j == 0 {
            1.0
        } else {
            let k = j.div_ceil(2) as f64;
            let a = 2.0 * PI * k * t[i];
            if j % 2 == 1 {
                a.cos()
            } else {
                a.sin()
            }
        }
    })
}

/// The outline of Fourier coefficients `cx`, `cy` (harmonics 1..=`k_max`)
/// at [`DENSE_POINTS`] parameters (pixels).
pub(crate) fn dense_outline(cx: &DVector<f64>, cy: &DVector<f64>, k_max: usize) -> Vec<[f64; 2]> {
    (0..DENSE_POINTS)
        .map(|i| {
            let t = i as f64 / DENSE_POINTS as f64;
            let mut p = [cx[0], cy[0]];
            for k in 1..=k_max {
                let (s, c) = (2.0 * PI * k as f64 * t).sin_cos();
                p[0] += cx[2 * k - 1] * c + cx[2 * k] * s;
                p[1] += cy[2 * k - 1] * c + cy[2 * k] * s;
            }
            p
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trace_visits_the_boundary_of_a_square_once() {
        let (w, h) = (6, 5);
        let mut labels = vec![0u32; w * h];
        for y in 1..4 {
            for x in 1..5 {
                labels[y * w + x] = 7;
            }
        }
        let chain = trace_region(&labels, w, h, 7);
        // A 4×3 block: 10 boundary pixels, each once.
        assert_eq!(chain.len(), 10, "{chain:?}");
        let mut sorted = chain.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), 10);
        assert_eq!(chain[0], [1, 1]);
    }

    /// The mean-profile fits on profiles drawn here: a Gaussian (σ² 1.9 px²)
    /// and two of them ±1 px apart, on a background of 0.3, with seeded
    /// noise of ±0.04 (uniform, a tenth of what one profile of a noisy page
    /// holds: the fits see means of tens of profiles).
    #[test]
    fn mean_profile_fits_recover_blur_and_gap() {
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        let mut noise = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            0.08 * ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
        };
        let (s2, h) = (1.9, 1.0);
        let g = |s: f64, c: f64| (-(s - c) * (s - c) / (2.0 * s2)).exp();
        let mut free = [0.0; PROFILE_STEPS];
        let mut contact = [0.0; PROFILE_STEPS];
        for k in 0..PROFILE_STEPS {
            let s = profile_s(k);
            free[k] = 0.3 + g(s, 0.0) + noise();
            contact[k] = 0.3 + g(s, h) + g(s, -h) + noise();
        }
        let blur = fit_blur(&free);
        assert!((blur - s2).abs() < 0.05 * s2, "σ² {blur}");
        let gap = fit_half_gap(&contact, blur);
        assert!((gap - h).abs() < 0.05, "half gap {gap}");
        // One membrane under a contact's ridge: no gap.
        let none = fit_half_gap(&free, blur);
        assert!(none < 0.2, "half gap of one membrane {none}");
    }

    /// A drawn ring (a thin line blurred by a Gaussian of σ = 1.6 px, so
    /// σκ ≈ 0.7 at the tips, where the first-order shift σ²κ/2 read τ 0.628
    /// for 0.716): τ and the diameter of an ellipse recovered, on a page
    /// drawn by hand here, evenly along the ellipse's length (not by the
    /// renderer the deblurring uses). Reads 0.7099 for 0.7164 (the tips'
    /// radius of curvature, 2.25 px, is near the fit's shortest wavelength).
    #[test]
    fn blurred_ellipse_outline_recovers_tau() {
        let (a, b, sigma) = (16.0, 6.0, 1.6); // pixels
        let (w, h) = (48usize, 28usize);
        let (cx0, cy0) = (24.3, 13.7);
        let poly: Vec<[f64; 2]> = (0..2000)
            .map(|k| {
                let t = 2.0 * PI * k as f64 / 2000.0;
                [cx0 + a * t.cos(), cy0 + b * t.sin()]
            })
            .collect();
        let mut data = vec![0.0f32; w * h];
        for y in 0..h {
            for x in 0..w {
                let mut v = 0.0;
                for (i, q) in poly.iter().enumerate() {
                    // Weighted by the segment's length: even along the line.
                    let r = &poly[(i + 1) % poly.len()];
                    let ds = (r[0] - q[0]).hypot(r[1] - q[1]);
                    let d2 = (x as f64 - q[0]).powi(2) + (y as f64 - q[1]).powi(2);
                    v += ds * (-d2 / (2.0 * sigma * sigma)).exp();
                }
                data[y * w + x] = v as f32;
            }
        }
        let image = Gray {
            width: w,
            height: h,
            data,
        };
        // The interior chain: pixels inside the ellipse shrunk by 2 px.
        let mut labels = vec![0u32; w * h];
        for y in 0..h {
            for x in 0..w {
                let (u, v) = ((x as f64 - cx0) / (a - 2.0), (y as f64 - cy0) / (b - 2.0));
                if u * u + v * v < 1.0 {
                    labels[y * w + x] = 1;
                }
            }
        }
        let chain: Vec<[f64; 2]> = trace_region(&labels, w, h, 1)
            .iter()
            .map(|p| [p[0] as f64, p[1] as f64])
            .collect();
        let input = CellInput {
            index: 0,
            chain: &chain,
            contacts_px: Vec::new(),
        };
        let o = fit_outlines(&[input], &image, 0.25, 0).remove(0);
        let truth = CellGeometry::of_polygon(&poly).unwrap().tau;
        assert!(
            (o.geometry.tau - truth).abs() < 0.01,
            "{} vs {truth}",
            o.geometry.tau
        );
        assert!((o.geometry.diameter_um - 2.0 * a * 0.25).abs() < 0.05);
    }
}
