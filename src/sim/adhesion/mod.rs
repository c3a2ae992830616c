//! Lennard-Jones adhesion between the membranes of different cells (paper,
//! "Modelling and numerical methods", eqs. LJpotential–LJforce; docs/design.md,
//! "Numerics").
//!
//! E_adh = Σ_{a<b} ∮_a ∮_b φ(|X − Y|) dl dl, φ = 4ε[(σ/r)¹² − (σ/r)⁶]·S(r),
//! with a C² switch S that takes φ smoothly to zero between `r_switch` and
//! `r_cut` (defaults 5σ and 6σ: the flat-plate energy lost beyond them is
//! below 3e-4 of ε_ad, tested), so cells farther apart than r_cut cost
//! nothing (bounding-box and point pruning).
//!
//! Quadrature: the integrand varies on ~σ/12 ≈ 40 nm near contact, far
//! below the point spacing (~180 nm at N = 128), so it is evaluated on both
//! membranes upsampled `upsample`-fold: f sub-points per side, Z = X_k +
//! (j/f)(X_{k+1} − X_k), weight h/f each. On the fast path the membrane *is*
//! the equilateral polygon (its bending energy is the polygon's), so these
//! sub-points lie on the membrane exactly and are equispaced in arclength;
//! the map Z = U·X is fixed, linear and local (two vertices per sub-point),
//! so gradient and Hessian in the vertices are exact, ∂E/∂X = Uᵀ ∂E/∂Z,
//! ∂²E/∂X² = Uᵀ D U, and cost O(interacting pairs) — a global
//! (trigonometric) interpolant made every Hessian block dense and cost
//! ~10⁸ flops per Newton step. Convergence with f is tested
//! (`force_converges_with_upsampling`).
//!
//! Stokes path: [`adhesion_force_density`] gives the explicit force per unit
//! length f^φ = −(1/h) ∂E/∂X. The LJ well is stiff; [`lj_time_step`] states
//! the fully explicit limit dt = 0.2·µ·d0³/(ε_ad·h): with the single-layer
//! mobility ~1/(4πµ)·|ln h| and the well's force scale ε_ad/σ per area, a
//! membrane point then moves at most ~1/5 of the well's width σ/12 per
//! step. The Stokes aggregates (`aggregate::stokes`) avoid that limit by
//! taking the stiffness implicitly, with the Hessian of convexified pair
//! blocks ([`LjAdhesion::psd_pairs`]).
//!
//! Quadrature note: both membranes are upsampled (pairs of interpolant
//! points, weight h_a h_b/f²), so the energy is symmetric and the contact
//! line is not pinned to the coarse vertices.

use super::equilibrium::PositionTerm;
use super::geometry::Curve;
use super::lennard_jones::LjParams;
use nalgebra::DMatrix;

/// How the adhesion integral is evaluated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdhesionQuadrature {
    /// Upsampling factor f of the partner membrane (default 4: spacing
    /// ≈ 45 nm ≈ 0.1σ at N = 128).
    pub(crate) upsample: usize,
    /// Start of the switch, in units of σ (default 5).
    pub(crate) r_switch_sigma: f64,
    /// Cut-off, in units of σ (default 6).
    pub(crate) r_cut_sigma: f64,
}

impl Default for AdhesionQuadrature {
    fn default() -> Self {
        AdhesionQuadrature {
            upsample: 4,
            r_switch_sigma: 5.0,
            r_cut_sigma: 6.0,
        }
    }
}

/// The switched pair potential and its first two derivatives in r.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SwitchedLj {
    /// ε (energy per length³ in the caller's units).
    pub(crate) epsilon: f64,
    /// σ (caller's length unit).
    pub(crate) sigma: f64,
    /// Switch start.
    pub(crate) r_switch: f64,
    /// Cut-off.
    pub(crate) r_cut: f64,
}

impl SwitchedLj {
    /// From LJ parameters (SI) rescaled to lengths in `length_scale` (m) and
    /// energies (per length) in `energy_scale` (J/m): ε̃ = ε ℓ³/(E_unit ℓ).
    pub(crate) fn new(
        p: &LjParams,
        q: &AdhesionQuadrature,
        length_scale: f64,
        energy_per_length_scale: f64,
    ) -> Self {
        let sigma = p.sigma / length_scale;
        SwitchedLj {
            epsilon: p.epsilon * length_scale.powi(3) / (energy_per_length_scale * length_scale),
            sigma,
            r_switch: q.r_switch_sigma * sigma,
            r_cut: q.r_cut_sigma * sigma,
        }
    }

    /// (r, 1/r, φ, φ', φ'') at r = √`r2`, with one square root and one
    /// division (the pair loop's hot path; [`SwitchedLj::eval`] is the
    /// plain form it is tested against).
    #[inline]
    pub(crate) fn eval_r2(&self, r2: f64) -> (f64, f64, f64, f64, f64) {
        let r = r2.sqrt();
        let inv_r2 = 1.0 / r2;
        let inv_r = r * inv_r2;
        if r >= self.r_cut {
            return (r, inv_r, 0.0, 0.0, 0.0);
        }
        let s2 = self.sigma * self.sigma * inv_r2;
        let s6 = s2 * s2 * s2;
        let e4 = 4.0 * self.epsilon;
        let p = e4 * (s6 * s6 - s6);
        let p1 = e4 * (-12.0 * s6 * s6 + 6.0 * s6) * inv_r;
        let p2 = e4 * (156.0 * s6 * s6 - 42.0 * s6) * inv_r2;
        if r <= self.r_switch {
            return (r, inv_r, p, p1, p2);
        }
        let (f0, f1, f2) = self.switched(r, p, p1, p2);
        (r, inv_r, f0, f1, f2)
    }

    /// φ at r = √`r2` alone: the arithmetic of [`SwitchedLj::eval_r2`]'s
    /// φ, with the square root only where the switch needs r.
    #[inline]
    pub(crate) fn energy_r2(&self, r2: f64) -> f64 {
        if r2 >= self.r_cut * self.r_cut {
            return 0.0;
        }
        let inv_r2 = 1.0 / r2;
        let s2 = self.sigma * self.sigma * inv_r2;
        let s6 = s2 * s2 * s2;
        let p = 4.0 * self.epsilon * (s6 * s6 - s6);
        if r2 <= self.r_switch * self.r_switch {
            return p;
        }
        p * self.switch(r2.sqrt())
    }

    /// The switch S(r) = 1 − t³(10 − 15t + 6t²), t = (r − r_switch)/(r_cut − r_switch).
    fn switch(&self, r: f64) -> f64 {
        let t = (r - self.r_switch) / (self.r_cut - self.r_switch);
        1.0 - t * t * t * (10.0 - 15.0 * t + 6.0 * t * t)
    }

    /// The switch S(r) applied to (φ, φ', φ'') of the bare potential.
    fn switched(&self, r: f64, p: f64, p1: f64, p2: f64) -> (f64, f64, f64) {
        let w = self.r_cut - self.r_switch;
        let t = (r - self.r_switch) / w;
        let s = self.switch(r);
        let s1 = -30.0 * t * t * (1.0 - t) * (1.0 - t) / w;
        let s2 = -60.0 * t * (1.0 - t) * (1.0 - 2.0 * t) / (w * w);
        (p * s, p1 * s + p * s1, p2 * s + 2.0 * p1 * s1 + p * s2)
    }

    /// (φ, φ', φ'') at r.
    #[cfg(test)]
    pub(crate) fn eval(&self, r: f64) -> (f64, f64, f64) {
        if r >= self.r_cut {
            return (0.0, 0.0, 0.0);
        }
        let s6 = (self.sigma / r).powi(6);
        let e4 = 4.0 * self.epsilon;
        let p = e4 * (s6 * s6 - s6);
        let p1 = e4 * (-12.0 * s6 * s6 + 6.0 * s6) / r;
        let p2 = e4 * (156.0 * s6 * s6 - 42.0 * s6) / (r * r);
        if r <= self.r_switch {
            return (p, p1, p2);
        }
        self.switched(r, p, p1, p2)
    }
}

/// The vertices and weights of sub-point `p` of an n-gon upsampled f-fold
/// along its sides: Z_p = (1 − t) X_k + t X_{k+1}, p = k f + j, t = j/f.
pub(crate) fn sub_point_weights(n: usize, f: usize, p: usize) -> [(usize, f64); 2] {
    let (k, j) = (p / f, p % f);
    let t = j as f64 / f as f64;
    [(k, 1.0 - t), ((k + 1) % n, t)]
}

/// LJ adhesion between all pairs of cells, as a [`PositionTerm`] of the fast path.
pub(crate) struct LjAdhesion {
    /// The switched potential (assembly units).
    pub(crate) lj: SwitchedLj,
    /// Upsampling factor.
    pub(crate) upsample: usize,
    /// Side length (quadrature weight) of each cell, assembly units.
    pub(crate) sides: Vec<f64>,
    /// Hessian of the convexified pair potential: each sub-point pair's
    /// 2×2 block with its negative eigenvalues set to zero (the attractive
    /// tail beyond the inflection r ≈ 1.24σ), so the Hessian is positive
    /// semi-definite and still translation invariant. For the Stokes
    /// path's implicit stiffness; off (the true Hessian) on the fast path.
    pub(crate) psd_pairs: bool,
}

impl LjAdhesion {
    /// A term for cells with side lengths `sides[i]` (the vertex counts are
    /// taken from the positions at evaluation).
    pub(crate) fn new(lj: SwitchedLj, upsample: usize, sides: &[f64]) -> Self {
        LjAdhesion {
            lj,
            upsample: upsample.max(1),
            sides: sides.to_vec(),
            psd_pairs: false,
        }
    }

    fn upsampled(&self, pts: &[[f64; 2]]) -> Vec<[f64; 2]> {
        let (n, f) = (pts.len(), self.upsample);
        (0..n * f)
            .map(|p| {
                let [(k0, w0), (k1, w1)] = sub_point_weights(n, f, p);
                [
                    w0 * pts[k0][0] + w1 * pts[k1][0],
                    w0 * pts[k0][1] + w1 * pts[k1][1],
                ]
            })
            .collect()
    }

    /// Energy of pair (a, b), both upsampled: the loop of [`LjAdhesion::pair`]
    /// without derivatives (the line search's evaluations), same pairs in
    /// the same order.
    fn pair_energy(&self, a: usize, b: usize, za: &[[f64; 2]], zb: &[[f64; 2]]) -> f64 {
        let rc = self.lj.r_cut;
        let rc2 = rc * rc;
        let f = self.upsample;
        let chunks_a = Chunks::new(za, rc);
        let chunks_b = Chunks::new(zb, rc);
        let w = self.sides[a] * self.sides[b] / (f * f) as f64;
        let mut e = 0.0;
        let mut near: Vec<usize> = Vec::new();
        for (i, x) in za.iter().enumerate() {
            if i % CHUNK == 0 {
                chunks_b.near(&chunks_a.boxes[i / CHUNK], &mut near);
            }
            for run in chunks_b.runs_near(&near, x) {
                for z in &zb[run] {
                    let d = [x[0] - z[0], x[1] - z[1]];
                    let r2 = d[0] * d[0] + d[1] * d[1];
                    if r2 < rc2 {
                        e += w * self.lj.energy_r2(r2);
                    }
                }
            }
        }
        e
    }

    /// Energy of pair (a, b), both upsampled; adds derivatives.
    #[allow(clippy::too_many_arguments)]
    fn pair(
        &self,
        a: usize,
        b: usize,
        pos: &[Vec<[f64; 2]>],
        za: &[[f64; 2]],
        zb: &[[f64; 2]],
        offs: &[usize],
        grad: &mut Option<&mut [Vec<[f64; 2]>]>,
        hess: &mut Option<&mut DMatrix<f64>>,
    ) -> f64 {
        let rc = self.lj.r_cut;
        let rc2 = rc * rc;
        let f = self.upsample;
        let chunks_a = Chunks::new(za, rc);
        let chunks_b = Chunks::new(zb, rc);
        let w = self.sides[a] * self.sides[b] / (f * f) as f64;
        let (na, nb) = (pos[a].len(), pos[b].len());
        let want_h = hess.is_some();
        let want_d = grad.is_some() || want_h;
        let mut e = 0.0;
        let mut ga = vec![[0.0; 2]; if want_d { za.len() } else { 0 }];
        let mut gb = vec![[0.0; 2]; if want_d { zb.len() } else { 0 }];
        // Own blocks per sub-point: Σ over partners of the pair block.
        let mut da = vec![[0.0; 3]; if want_h { za.len() } else { 0 }];
        let mut db = vec![[0.0; 3]; if want_h { zb.len() } else { 0 }];
        // Cross block ∂²E/∂Z_a∂Z_b = −B, pulled back to b's vertices row by
        // row (a buffer per sub-point of a), then to a's two vertices.
        let mut row = vec![[0.0; 3]; if want_h { nb } else { 0 }];
        let mut row_used = vec![false; row.len()];
        // The partner's interpolation weights, once per sub-point (the same
        // values sub_point_weights gives, without its divisions per pair).
        let weights_b: Vec<[(usize, f64); 2]> = if want_h {
            (0..zb.len()).map(|p| sub_point_weights(nb, f, p)).collect()
        } else {
            Vec::new()
        };
        let mut row_list: Vec<usize> = Vec::new();
        // The rows of a's vertices k = i/f (cur) and k + 1 (next), summed
        // over the sub-points interpolating them before they go into the
        // Hessian.
        let mut cur = VertexRow::new(if want_h { nb } else { 0 });
        let mut next = VertexRow::new(if want_h { nb } else { 0 });
        let mut near: Vec<usize> = Vec::new();
        for (i, x) in za.iter().enumerate() {
            if let (true, Some(h)) = (i % f == 0 && i > 0, hess.as_deref_mut()) {
                // Vertex i/f − 1 has all its sub-points.
                cur.flush(h, offs[a] + 2 * (i / f - 1), offs[b]);
                std::mem::swap(&mut cur, &mut next);
            }
            if i % CHUNK == 0 {
                chunks_b.near(&chunks_a.boxes[i / CHUNK], &mut near);
            }
            let mut touched = false;
            for run in chunks_b.runs_near(&near, x) {
                for p in run {
                    let z = &zb[p];
                    let d = [x[0] - z[0], x[1] - z[1]];
                    let r2 = d[0] * d[0] + d[1] * d[1];
                    if r2 >= rc2 {
                        continue;
                    }
                    let (_, inv_r, f0, f1, f2) = self.lj.eval_r2(r2);
                    e += w * f0;
                    if !want_d {
                        continue;
                    }
                    let g = [w * f1 * d[0] * inv_r, w * f1 * d[1] * inv_r];
                    ga[i][0] += g[0];
                    ga[i][1] += g[1];
                    gb[p][0] -= g[0];
                    gb[p][1] -= g[1];
                    if !want_h {
                        continue;
                    }
                    let (ux, uy) = (d[0] * inv_r, d[1] * inv_r);
                    let (a2, a1) = (w * f2, w * f1 * inv_r);
                    let mut blk = [
                        a2 * ux * ux + a1 * (1.0 - ux * ux),
                        (a2 - a1) * ux * uy,
                        a2 * uy * uy + a1 * (1.0 - uy * uy),
                    ];
                    if self.psd_pairs {
                        blk = psd_part(blk);
                    }
                    for q in 0..3 {
                        da[i][q] += blk[q];
                        db[p][q] += blk[q];
                    }
                    for &(kb, wb) in &weights_b[p] {
                        for q in 0..3 {
                            row[kb][q] -= wb * blk[q];
                        }
                        if !row_used[kb] {
                            row_used[kb] = true;
                            row_list.push(kb);
                        }
                    }
                    touched = true;
                }
            }
            if let (true, Some(h)) = (touched, hess.as_deref_mut()) {
                // Only the partner vertices this sub-point reached: the row
                // is zero elsewhere.
                for (ka, wa) in sub_point_weights(na, f, i) {
                    if wa == 0.0 {
                        continue;
                    }
                    if ka == i / f {
                        cur.add(&row, &row_list, wa);
                    } else if ka > 0 {
                        next.add(&row, &row_list, wa);
                    } else {
                        // The last side's pull on vertex 0, whose row was
                        // flushed at the start: written directly, in the
                        // same order as the per-sub-point writes it replaces.
                        for &kb in &row_list {
                            add_block(h, offs[a], offs[b] + 2 * kb, &row[kb], wa, true);
                        }
                    }
                }
                for &kb in &row_list {
                    row[kb] = [0.0; 3];
                    row_used[kb] = false;
                }
                row_list.clear();
            }
        }
        if let Some(h) = hess.as_deref_mut() {
            cur.flush(h, offs[a] + 2 * (na - 1), offs[b]);
        }
        if let Some(g) = grad.as_deref_mut() {
            pull_gradient(&ga, f, &mut g[a]);
            pull_gradient(&gb, f, &mut g[b]);
        }
        if let Some(h) = hess.as_deref_mut() {
            add_own_blocks(h, &da, na, f, offs[a]);
            add_own_blocks(h, &db, nb, f, offs[b]);
        }
        e
    }

    /// Pairs of cells whose bounding boxes come within the cut-off.
    fn near_pairs(&self, pos: &[Vec<[f64; 2]>]) -> Vec<(usize, usize)> {
        let rc = self.lj.r_cut;
        let bbs: Vec<[f64; 4]> = pos.iter().map(|p| bounds(p)).collect();
        let mut out = Vec::new();
        for a in 0..pos.len() {
            for b in a + 1..pos.len() {
                let (p, q) = (bbs[a], bbs[b]);
                // Margin for the interpolant overshooting the vertices' box.
                let m = 2.0 * rc;
                if p[0] - m > q[1] || q[0] - m > p[1] || p[2] - m > q[3] || q[2] - m > p[3] {
                    continue;
                }
                out.push((a, b));
            }
        }
        out
    }
}

/// Sub-points per chunk of the neighbour search.
const CHUNK: usize = 16;

/// Runs of [`CHUNK`] consecutive sub-points of one membrane with their
/// bounding boxes: the membrane is a curve, so a run is spatially compact
/// and whole runs farther than the cut-off are skipped. Points are visited
/// in index order, so sums come out in the same order as a plain double loop.
struct Chunks {
    /// Per chunk [x_min, x_max, y_min, y_max].
    boxes: Vec<[f64; 4]>,
    len: usize,
    r_cut: f64,
}

impl Chunks {
    fn new(z: &[[f64; 2]], r_cut: f64) -> Self {
        Chunks {
            boxes: z.chunks(CHUNK).map(bounds).collect(),
            len: z.len(),
            r_cut,
        }
    }

    /// The chunks whose boxes come within the cut-off of box `b`.
    fn near(&self, b: &[f64; 4], out: &mut Vec<usize>) {
        out.clear();
        let rc = self.r_cut;
        out.extend(self.boxes.iter().enumerate().filter_map(|(k, q)| {
            let apart =
                b[0] - rc > q[1] || q[0] - rc > b[1] || b[2] - rc > q[3] || q[2] - rc > b[3];
            (!apart).then_some(k)
        }));
    }

    /// The index runs of the chunks `near` whose boxes reach `x`, in order
    /// (two plain nested loops over these are cheaper than one flattened
    /// iterator over their points).
    fn runs_near<'a>(
        &'a self,
        near: &'a [usize],
        x: &'a [f64; 2],
    ) -> impl Iterator<Item = std::ops::Range<usize>> + 'a {
        let rc = self.r_cut;
        near.iter()
            .filter(move |&&k| {
                let q = &self.boxes[k];
                !(x[0] < q[0] - rc || x[0] > q[1] + rc || x[1] < q[2] - rc || x[1] > q[3] + rc)
            })
            .map(move |&k| k * CHUNK..((k + 1) * CHUNK).min(self.len))
    }
}

/// One vertex's cross block row against the partner's vertices, summed
/// over its sub-points (at most 2f − 1 of them) and written into the
/// Hessian once: a scattered, mirrored write per entry and vertex instead
/// of per sub-point. Starting from zero, the sums are the ones the
/// per-sub-point writes formed in the Hessian itself, in the same order.
struct VertexRow {
    acc: Vec<[f64; 3]>,
    used: Vec<bool>,
    list: Vec<usize>,
}

impl VertexRow {
    fn new(nb: usize) -> Self {
        VertexRow {
            acc: vec![[0.0; 3]; nb],
            used: vec![false; nb],
            list: Vec::new(),
        }
    }

    /// acc[kb] += w·row[kb] for the partner vertices `list`.
    fn add(&mut self, row: &[[f64; 3]], list: &[usize], w: f64) {
        for &kb in list {
            let (a, r) = (&mut self.acc[kb], &row[kb]);
            for q in 0..3 {
                a[q] += w * r[q];
            }
            if !self.used[kb] {
                self.used[kb] = true;
                self.list.push(kb);
            }
        }
    }

    /// h[r.., c + 2kb..] += acc[kb] (and mirrored); then empty.
    fn flush(&mut self, h: &mut DMatrix<f64>, r: usize, c: usize) {
        for &kb in &self.list {
            add_block(h, r, c + 2 * kb, &self.acc[kb], 1.0, true);
            self.acc[kb] = [0.0; 3];
            self.used[kb] = false;
        }
        self.list.clear();
    }
}

fn pull_gradient(gz: &[[f64; 2]], f: usize, out: &mut [[f64; 2]]) {
    let n = out.len();
    for (p, gp) in gz.iter().enumerate() {
        for (k, w) in sub_point_weights(n, f, p) {
            out[k][0] += w * gp[0];
            out[k][1] += w * gp[1];
        }
    }
}

/// h[r.., c..] += s·B (2×2 symmetric block [xx, xy, yy]); with `mirror`
/// also the transposed position h[c.., r..].
fn add_block(h: &mut DMatrix<f64>, r: usize, c: usize, b: &[f64; 3], s: f64, mirror: bool) {
    let (bxx, bxy, byy) = (s * b[0], s * b[1], s * b[2]);
    h[(r, c)] += bxx;
    h[(r, c + 1)] += bxy;
    h[(r + 1, c)] += bxy;
    h[(r + 1, c + 1)] += byy;
    if mirror {
        h[(c, r)] += bxx;
        h[(c, r + 1)] += bxy;
        h[(c + 1, r)] += bxy;
        h[(c + 1, r + 1)] += byy;
    }
}

/// Own blocks Uᵀ diag(D) U of one cell from the per-sub-point blocks `d`.
fn add_own_blocks(h: &mut DMatrix<f64>, d: &[[f64; 3]], n: usize, f: usize, o: usize) {
    for (p, blk) in d.iter().enumerate() {
        if blk.iter().all(|v| *v == 0.0) {
            continue;
        }
        let ws = sub_point_weights(n, f, p);
        for &(k0, w0) in &ws {
            for &(k1, w1) in &ws {
                add_block(h, o + 2 * k0, o + 2 * k1, blk, w0 * w1, false);
            }
        }
    }
}

/// The positive semi-definite part of the symmetric 2×2 [a, b, c]
/// (negative eigenvalues set to zero).
pub(crate) fn psd_part([a, b, c]: [f64; 3]) -> [f64; 3] {
    let m = 0.5 * (a + c);
    let d = (0.25 * (a - c) * (a - c) + b * b).sqrt();
    let (l1, l2) = (m + d, m - d);
    if l2 >= 0.0 {
        return [a, b, c];
    }
    if l1 <= 0.0 {
        return [0.0; 3];
    }
    // Eigenvector of l1: (b, l1 − a) or (l1 − c, b), whichever is longer.
    let (v1, v2) = if (l1 - a).abs() >= (l1 - c).abs() {
        (b, l1 - a)
    } else {
        (l1 - c, b)
    };
    let nn = v1 * v1 + v2 * v2;
    [l1 * v1 * v1 / nn, l1 * v1 * v2 / nn, l1 * v2 * v2 / nn]
}

fn bounds(p: &[[f64; 2]]) -> [f64; 4] {
    p.iter().fold(
        [
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ],
        |b, q| {
            [
                b[0].min(q[0]),
                b[1].max(q[0]),
                b[2].min(q[1]),
                b[3].max(q[1]),
            ]
        },
    )
}

impl PositionTerm for LjAdhesion {
    fn evaluate(
        &self,
        pos: &[Vec<[f64; 2]>],
        mut grad: Option<&mut [Vec<[f64; 2]>]>,
        mut hess: Option<&mut DMatrix<f64>>,
    ) -> f64 {
        let mut offs = Vec::with_capacity(pos.len());
        let mut o = 0;
        for p in pos {
            offs.push(o);
            o += 2 * p.len();
        }
        let pairs = self.near_pairs(pos);
        let mut ups: Vec<Option<Vec<[f64; 2]>>> = vec![None; pos.len()];
        for &(a, b) in &pairs {
            for c in [a, b] {
                if ups[c].is_none() {
                    ups[c] = Some(self.upsampled(&pos[c]));
                }
            }
        }
        let mut e = 0.0;
        for &(a, b) in &pairs {
            let za = ups[a].as_deref().unwrap_or_default();
            let zb = ups[b].as_deref().unwrap_or_default();
            e += if grad.is_none() && hess.is_none() {
                self.pair_energy(a, b, za, zb)
            } else {
                self.pair(a, b, pos, za, zb, &offs, &mut grad, &mut hess)
            };
        }
        e
    }

    /// The cell pairs whose bounding boxes come within the cut-off: the
    /// only cross blocks [`LjAdhesion::evaluate`] writes.
    fn coupled_pairs(&self, pos: &[Vec<[f64; 2]>]) -> Option<Vec<(usize, usize)>> {
        Some(self.near_pairs(pos))
    }
}

/// Adhesion energy (J/m) of curves (m) with vertices equispaced in arclength.
pub(crate) fn adhesion_energy(curves: &[Curve], p: &LjParams, q: &AdhesionQuadrature) -> f64 {
    let (term, pos) = si_term(curves, p, q);
    term.evaluate(&pos, None, None)
}

/// Explicit adhesion force density (N/m², per unit length of membrane and
/// of the invariant direction) at every vertex of every curve (m):
/// f^φ = −(1/h) ∂E_adh/∂X, for the Stokes path (time step: [`lj_time_step`]).
#[cfg(test)]
pub(crate) fn adhesion_force_density(
    curves: &[Curve],
    p: &LjParams,
    q: &AdhesionQuadrature,
) -> Vec<Vec<[f64; 2]>> {
    let (term, pos) = si_term(curves, p, q);
    let mut g: Vec<Vec<[f64; 2]>> = pos.iter().map(|c| vec![[0.0; 2]; c.len()]).collect();
    term.evaluate(&pos, Some(&mut g), None);
    g.iter()
        .zip(&term.sides)
        .map(|(gc, h)| gc.iter().map(|v| [-v[0] / h, -v[1] / h]).collect())
        .collect()
}

/// A stable explicit time step (s) for the LJ force on the Stokes path:
/// dt = 0.2·µ·d0³/(ε_ad·h), see the module header. `h` is the point spacing (m).
#[cfg(test)]
pub(crate) fn lj_time_step(eps_ad_j_m2: f64, d0_m: f64, viscosity_pa_s: f64, h: f64) -> f64 {
    if eps_ad_j_m2 <= 0.0 {
        return f64::INFINITY;
    }
    0.2 * viscosity_pa_s * d0_m.powi(3) / (eps_ad_j_m2 * h)
}

fn si_term(
    curves: &[Curve],
    p: &LjParams,
    q: &AdhesionQuadrature,
) -> (LjAdhesion, Vec<Vec<[f64; 2]>>) {
    let lj = SwitchedLj::new(p, q, 1.0, 1.0);
    let sides: Vec<f64> = curves
        .iter()
        .map(|c| c.perimeter() / c.len() as f64)
        .collect();
    let pos = curves
        .iter()
        .map(|c| c.x.iter().zip(&c.y).map(|(x, y)| [*x, *y]).collect())
        .collect();
    (LjAdhesion::new(lj, q.upsample, &sides), pos)
}

#[cfg(test)]
mod tests;
