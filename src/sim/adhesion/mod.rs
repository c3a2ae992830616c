//! Lennard-Jones adhesion between the membranes of different cells (paper,
//! "Modelling and numerical methods", eqs. LJpotential–LJforce; DESIGN.md,
//! "Numerics that work for this").
//!
//! E_adh = Σ_{a<b} ∮_a ∮_b φ(|X − Y|) dl dl, φ = 4ε[(σ/r)¹² − (σ/r)⁶]·S(r),
//! with a C² switch S that takes φ smoothly to zero between `r_switch` and
//! `r_cut` (defaults 5σ and 6σ: the flat-plate energy lost beyond them is
//! below 3e-4 of ε_ad, tested), so cells farther apart than r_cut cost
//! nothing (bounding-box and point pruning).
//!
//! Quadrature: the integrand varies on ~σ/12 ≈ 40 nm near contact, far
//! below the point spacing (~180 nm at N = 128), so it is evaluated on the
//! trigonometric interpolants of both membranes upsampled `upsample`-fold. The upsampling is a fixed linear map Z = U·Y (the
//! vertices of the fast path's polygons are equispaced in arclength by
//! construction, and the Stokes path keeps them so), so gradient and Hessian
//! in the vertex positions are exact: ∂E/∂Y = Uᵀ ∂E/∂Z, ∂²E/∂Y² = Uᵀ D U.
//! The length elements are the polygon's constant sides (exact on the fast
//! path). Convergence with f is tested (`force_converges_with_upsampling`).
//!
//! Stokes path: [`adhesion_force_density`] gives the explicit force per unit
//! length f^φ = −(1/h) ∂E/∂X. The LJ well is stiff; [`lj_time_step`] states
//! the rule dt = 0.2·µ·d0³/(ε_ad·h): with the single-layer mobility
//! ~1/(4πµ)·|ln h| and the well's force scale ε_ad/σ per area, a membrane
//! point then moves at most ~1/5 of the well's width σ/12 per explicit step.
//! (Not yet wired into `stepper`; the fast path is the production path.)
//!
//! Quadrature note: both membranes are upsampled (pairs of interpolant
//! points, weight h_a h_b/f²), so the energy is symmetric and the contact
//! line is not pinned to the coarse vertices.

use super::equilibrium::PositionTerm;
use super::geometry::{resample_periodic, Curve};
use super::lennard_jones::LjParams;
use nalgebra::DMatrix;

/// How the adhesion integral is evaluated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdhesionQuadrature {
    /// Upsampling factor f of the partner membrane (default 4: spacing
    /// ≈ 45 nm ≈ 0.1σ at N = 128).
    pub upsample: usize,
    /// Start of the switch, in units of σ (default 5).
    pub r_switch_sigma: f64,
    /// Cut-off, in units of σ (default 6).
    pub r_cut_sigma: f64,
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
pub struct SwitchedLj {
    /// ε (energy per length³ in the caller's units).
    pub epsilon: f64,
    /// σ (caller's length unit).
    pub sigma: f64,
    /// Switch start.
    pub r_switch: f64,
    /// Cut-off.
    pub r_cut: f64,
}

impl SwitchedLj {
    /// From LJ parameters (SI) rescaled to lengths in `length_scale` (m) and
    /// energies (per length) in `energy_scale` (J/m): ε̃ = ε ℓ³/(E_unit ℓ).
    pub fn new(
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

    /// (φ, φ', φ'') at r.
    pub fn eval(&self, r: f64) -> (f64, f64, f64) {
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
        let w = self.r_cut - self.r_switch;
        let t = (r - self.r_switch) / w;
        let s = 1.0 - t * t * t * (10.0 - 15.0 * t + 6.0 * t * t);
        let s1 = -30.0 * t * t * (1.0 - t) * (1.0 - t) / w;
        let s2 = -60.0 * t * (1.0 - t) * (1.0 - 2.0 * t) / (w * w);
        (p * s, p1 * s + p * s1, p2 * s + 2.0 * p1 * s1 + p * s2)
    }
}

/// The upsampling matrix U (m × n, row-major) of trigonometric interpolation
/// from n equispaced samples to m = f·n.
pub fn upsampling_matrix(n: usize, f: usize) -> Vec<f64> {
    let m = n * f;
    let mut u = vec![0.0; m * n];
    let mut e = vec![0.0; n];
    for j in 0..n {
        e.fill(0.0);
        e[j] = 1.0;
        let col = resample_periodic(&e, m);
        for p in 0..m {
            u[p * n + j] = col[p];
        }
    }
    u
}

/// LJ adhesion between all pairs of cells, as a [`PositionTerm`] of the fast path.
pub struct LjAdhesion {
    /// The switched potential (assembly units).
    pub lj: SwitchedLj,
    /// Upsampling factor.
    pub upsample: usize,
    /// Side length (quadrature weight) of each cell, assembly units.
    pub sides: Vec<f64>,
    /// Upsampling matrix per cell (see [`upsampling_matrix`]).
    mats: Vec<std::sync::Arc<DMatrix<f64>>>,
}

impl LjAdhesion {
    /// A term for cells with `points[i]` vertices and side lengths `sides[i]`.
    pub fn new(lj: SwitchedLj, upsample: usize, points: &[usize], sides: &[f64]) -> Self {
        let mut cache: Vec<(usize, std::sync::Arc<DMatrix<f64>>)> = Vec::new();
        let mats = points
            .iter()
            .map(|&n| {
                if let Some((_, m)) = cache.iter().find(|(k, _)| *k == n) {
                    return m.clone();
                }
                let f = upsample.max(1);
                let m = std::sync::Arc::new(DMatrix::from_row_slice(
                    n * f,
                    n,
                    &upsampling_matrix(n, f),
                ));
                cache.push((n, m.clone()));
                m
            })
            .collect();
        LjAdhesion {
            lj,
            upsample: upsample.max(1),
            sides: sides.to_vec(),
            mats,
        }
    }

    fn upsampled(&self, i: usize, pts: &[[f64; 2]]) -> Vec<[f64; 2]> {
        let n = pts.len();
        let m = n * self.upsample;
        let u = &self.mats[i];
        (0..m)
            .map(|p| {
                let mut z = [0.0, 0.0];
                for (w, q) in u.row(p).iter().zip(pts) {
                    z[0] += w * q[0];
                    z[1] += w * q[1];
                }
                z
            })
            .collect()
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
        let bb = bounds(zb);
        let f = self.upsample as f64;
        let w = self.sides[a] * self.sides[b] / (f * f);
        let (na, nb, ma, mb) = (pos[a].len(), pos[b].len(), za.len(), zb.len());
        let want_h = hess.is_some();
        let want_d = grad.is_some() || want_h;
        let mut e = 0.0;
        let mut ga = vec![[0.0; 2]; if want_d { ma } else { 0 }];
        let mut gb = vec![[0.0; 2]; if want_d { mb } else { 0 }];
        let (r, c) = if want_h { (ma, mb) } else { (0, 0) };
        let mut hxx = DMatrix::<f64>::zeros(r, c);
        let mut hxy = DMatrix::<f64>::zeros(r, c);
        let mut hyy = DMatrix::<f64>::zeros(r, c);
        let mut act_a = vec![false; ma];
        let mut act_b = vec![false; mb];
        for (i, x) in za.iter().enumerate() {
            if x[0] < bb[0] - rc || x[0] > bb[1] + rc || x[1] < bb[2] - rc || x[1] > bb[3] + rc {
                continue;
            }
            for (p, z) in zb.iter().enumerate() {
                let d = [x[0] - z[0], x[1] - z[1]];
                let r2 = d[0] * d[0] + d[1] * d[1];
                if r2 >= rc2 {
                    continue;
                }
                let r = r2.sqrt();
                let (f0, f1, f2) = self.lj.eval(r);
                e += w * f0;
                if !want_d {
                    continue;
                }
                let g = [w * f1 * d[0] / r, w * f1 * d[1] / r];
                ga[i][0] += g[0];
                ga[i][1] += g[1];
                gb[p][0] -= g[0];
                gb[p][1] -= g[1];
                if want_h {
                    act_a[i] = true;
                    act_b[p] = true;
                    let (ux, uy) = (d[0] / r, d[1] / r);
                    let a2 = w * f2;
                    let a1 = w * f1 / r;
                    hxx[(i, p)] = a2 * ux * ux + a1 * (1.0 - ux * ux);
                    hxy[(i, p)] = (a2 - a1) * ux * uy;
                    hyy[(i, p)] = a2 * uy * uy + a1 * (1.0 - uy * uy);
                }
            }
        }
        let (ua, ub) = (&self.mats[a], &self.mats[b]);
        if let Some(g) = grad.as_deref_mut() {
            pull_gradient(&ga, ua, &mut g[a]);
            pull_gradient(&gb, ub, &mut g[b]);
        }
        let Some(h) = hess.as_deref_mut() else {
            return e;
        };
        let ia: Vec<usize> = (0..ma).filter(|&p| act_a[p]).collect();
        let ib: Vec<usize> = (0..mb).filter(|&p| act_b[p]).collect();
        if ia.is_empty() {
            return e;
        }
        let uaa = ua.select_rows(ia.iter());
        let ubb = ub.select_rows(ib.iter());
        let sub = |m: &DMatrix<f64>| m.select_rows(ia.iter()).select_columns(ib.iter());
        let (sx, sy, sz) = (sub(&hxx), sub(&hyy), sub(&hxy));
        // Cross block: −U_aᵀ H U_b.
        let cross = |m: &DMatrix<f64>| -(uaa.transpose() * (m * &ubb));
        let (cx, cy, cz) = (cross(&sx), cross(&sy), cross(&sz));
        let (oa, ob) = (offs[a], offs[b]);
        for i in 0..na {
            let ri = oa + 2 * i;
            for j in 0..nb {
                let cj = ob + 2 * j;
                let (v0, v1, v2) = (cx[(i, j)], cz[(i, j)], cy[(i, j)]);
                h[(ri, cj)] += v0;
                h[(ri, cj + 1)] += v1;
                h[(ri + 1, cj)] += v1;
                h[(ri + 1, cj + 1)] += v2;
                h[(cj, ri)] += v0;
                h[(cj + 1, ri)] += v1;
                h[(cj, ri + 1)] += v1;
                h[(cj + 1, ri + 1)] += v2;
            }
        }
        // Own blocks: Uᵀ D U with D the row (a) or column (b) sums.
        let rows =
            |m: &DMatrix<f64>| -> Vec<f64> { (0..m.nrows()).map(|k| m.row(k).sum()).collect() };
        let cols =
            |m: &DMatrix<f64>| -> Vec<f64> { (0..m.ncols()).map(|k| m.column(k).sum()).collect() };
        add_own_block(h, &uaa, &rows(&sx), &rows(&sz), &rows(&sy), oa);
        add_own_block(h, &ubb, &cols(&sx), &cols(&sz), &cols(&sy), ob);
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

fn pull_gradient(gz: &[[f64; 2]], u: &DMatrix<f64>, out: &mut [[f64; 2]]) {
    for (p, gp) in gz.iter().enumerate() {
        if gp[0] == 0.0 && gp[1] == 0.0 {
            continue;
        }
        for (j, uj) in u.row(p).iter().enumerate() {
            out[j][0] += uj * gp[0];
            out[j][1] += uj * gp[1];
        }
    }
}

/// h[o.., o..] += Uᵀ diag(d) U for the three components (xx, xy, yy).
fn add_own_block(
    h: &mut DMatrix<f64>,
    u: &DMatrix<f64>,
    dxx: &[f64],
    dxy: &[f64],
    dyy: &[f64],
    o: usize,
) {
    let n = u.ncols();
    let blk = |d: &[f64]| {
        let mut m = u.clone();
        for (k, v) in d.iter().enumerate() {
            m.row_mut(k).scale_mut(*v);
        }
        u.transpose() * m
    };
    let (bx, bz, by) = (blk(dxx), blk(dxy), blk(dyy));
    for j in 0..n {
        let rj = o + 2 * j;
        for k in 0..n {
            let ck = o + 2 * k;
            h[(rj, ck)] += bx[(j, k)];
            h[(rj, ck + 1)] += bz[(j, k)];
            h[(rj + 1, ck)] += bz[(j, k)];
            h[(rj + 1, ck + 1)] += by[(j, k)];
        }
    }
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
                    ups[c] = Some(self.upsampled(c, &pos[c]));
                }
            }
        }
        let mut e = 0.0;
        for &(a, b) in &pairs {
            let za = ups[a].as_deref().unwrap_or_default();
            let zb = ups[b].as_deref().unwrap_or_default();
            e += self.pair(a, b, pos, za, zb, &offs, &mut grad, &mut hess);
        }
        e
    }
}

/// Adhesion energy (J/m) of curves (m) with vertices equispaced in arclength.
pub fn adhesion_energy(curves: &[Curve], p: &LjParams, q: &AdhesionQuadrature) -> f64 {
    let (term, pos) = si_term(curves, p, q);
    term.evaluate(&pos, None, None)
}

/// Explicit adhesion force density (N/m², per unit length of membrane and
/// of the invariant direction) at every vertex of every curve (m):
/// f^φ = −(1/h) ∂E_adh/∂X, for the Stokes path (time step: [`lj_time_step`]).
pub fn adhesion_force_density(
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
pub fn lj_time_step(eps_ad_j_m2: f64, d0_m: f64, viscosity_pa_s: f64, h: f64) -> f64 {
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
    let points: Vec<usize> = curves.iter().map(|c| c.len()).collect();
    let sides: Vec<f64> = curves
        .iter()
        .map(|c| c.perimeter() / c.len() as f64)
        .collect();
    let pos = curves
        .iter()
        .map(|c| c.x.iter().zip(&c.y).map(|(x, y)| [*x, *y]).collect())
        .collect();
    (LjAdhesion::new(lj, q.upsample, &points, &sides), pos)
}

#[cfg(test)]
mod tests;
