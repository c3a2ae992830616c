//! The pull-back of position-space terms ([`PositionTerm`](super::polygon::PositionTerm)) to the side
//! angles of an [`Assembly`]: g_θ = Jᵀ g_X and W += Jᵀ H_X J + Σ g_X·∂²X/∂θ²
//! (module header of [`super::polygon`] for the chain rule), with J applied
//! by suffix sums.
//!
//! H_X is block-sparse: a cell's vertices couple to its own and, through an
//! adhesion, to its neighbours' only. The terms say which cell pairs they
//! may couple ([`coupled_pairs`](super::polygon::PositionTerm::coupled_pairs)); the pull-back reads only
//! those blocks, and the np × np matrix H_X and the nv × np product
//! (H_X J)ᵀ are kept between evaluations ([`PullScratch`]) and set back to
//! zero where they were written, instead of being allocated zeroed anew
//! (26 and 13 MB for a 7-cell rouleau at N = 128: with the scan over every
//! block, a quarter of that run). The sums are the ones of the dense
//! pull-back, in the same order.

use super::polygon::Assembly;
use super::sqp::ConstrainedProblem;
use nalgebra::{DMatrix, DVector};

/// The position-space Hessian and (H_X J)ᵀ of [`Assembly`]'s pull-back,
/// all zero between evaluations.
pub(crate) struct PullScratch {
    hpos: DMatrix<f64>,
    mt: DMatrix<f64>,
}

impl Default for PullScratch {
    fn default() -> Self {
        PullScratch {
            hpos: DMatrix::zeros(0, 0),
            mt: DMatrix::zeros(0, 0),
        }
    }
}

impl Assembly {
    /// Energy of the terms at `pos`; adds their gradient and Hessian,
    /// pulled back to the variables, to `grad` and `hess`.
    pub(super) fn position_terms(
        &self,
        x: &[f64],
        pos: &[Vec<[f64; 2]>],
        gpos: &mut [Vec<[f64; 2]>],
        grad: &mut DVector<f64>,
        hess: &mut DMatrix<f64>,
    ) -> f64 {
        let (np, nv) = (self.n_positions(), self.dim());
        let allowed = self.allowed_blocks(pos);
        // A poisoned lock only means a panic elsewhere; the buffers are
        // rebuilt if their size is off, and zero otherwise.
        let mut guard = self.scratch.lock().unwrap_or_else(|e| e.into_inner());
        let s = &mut *guard;
        if s.hpos.nrows() != np || s.mt.nrows() != nv {
            s.hpos = DMatrix::zeros(np, np);
            s.mt = DMatrix::zeros(nv, np);
        }
        let mut e = 0.0;
        for t in &self.terms {
            e += t.evaluate(pos, Some(&mut *gpos), Some(&mut s.hpos));
        }
        self.pull_back(x, gpos, &mut s.hpos, &mut s.mt, &allowed, grad, hess);
        e
    }

    /// `allowed[j·nc + k]`: some term may couple cells j and k (always on the diagonal).
    fn allowed_blocks(&self, pos: &[Vec<[f64; 2]>]) -> Vec<bool> {
        let nc = self.cells.len();
        let mut b = vec![false; nc * nc];
        for i in 0..nc {
            b[i * nc + i] = true;
        }
        for t in &self.terms {
            let Some(pairs) = t.coupled_pairs(pos) else {
                return vec![true; nc * nc];
            };
            for (p, q) in pairs {
                b[p * nc + q] = true;
                b[q * nc + p] = true;
            }
        }
        b
    }

    /// Pull back position-space gradient and Hessian to the variables:
    /// g_θ = Jᵀ g_X and W += Jᵀ H_X J + Σ g_X·∂²X/∂θ², with J applied by
    /// suffix sums ([`Assembly::apply_jt`]) to the columns of H_X (symmetric,
    /// so its columns are its rows) and then to the columns of H_X J.
    ///
    /// `hpos` and `mt` are the scratch buffers, zero on entry outside the
    /// blocks `allowed[j·nc + k]` the terms may write; every segment read is
    /// set back to zero, so they are all zero again on return.
    #[allow(clippy::too_many_arguments)]
    fn pull_back(
        &self,
        x: &[f64],
        gpos: &[Vec<[f64; 2]>],
        hpos: &mut DMatrix<f64>,
        mt: &mut DMatrix<f64>,
        allowed: &[bool],
        grad: &mut DVector<f64>,
        hess: &mut DMatrix<f64>,
    ) {
        let nv = self.dim();
        let edges: Vec<Vec<[f64; 2]>> = (0..self.cells.len())
            .map(|i| {
                let h = self.cells[i].side;
                self.angles(x, i)
                    .iter()
                    .map(|t| {
                        let (s, c) = t.sin_cos();
                        [h * c, h * s]
                    })
                    .collect()
            })
            .collect();
        // M = H_X J as its transpose (nv × np): column r is Jᵀ H_X[:, r].
        // J is block diagonal (a cell's vertices depend on its own
        // variables only), so only the cells a column reaches are pulled back.
        // `coupled[j·nc + k]`: some position of cell j couples to cell k.
        let nc = self.cells.len();
        let mut col = vec![0.0; nv];
        let mut reached = vec![false; nc];
        let mut coupled = vec![false; nc * nc];
        for j in 0..nc {
            let po = self.pos_offset[j];
            for r in po..po + 2 * self.cells[j].n {
                let mut h_r = hpos.column_mut(r);
                let allowed_j = &allowed[j * nc..(j + 1) * nc];
                if !self.cells_reached(h_r.as_slice(), allowed_j, &mut reached) {
                    continue;
                }
                self.apply_jt_cells(&edges, h_r.as_slice(), &mut col, &reached);
                let mut m_r = mt.column_mut(r);
                for k in (0..nc).filter(|&k| reached[k]) {
                    coupled[j * nc + k] = true;
                    for v in self.var_range(k) {
                        m_r[v] = col[v];
                    }
                    // On the slice: a memset (the view's fill is element-wise).
                    h_r.as_mut_slice()[self.pos_range(k)].fill(0.0);
                }
            }
        }
        self.add_jt_columns(&edges, mt, &coupled, hess);
        // Back to zero: mt was written in the coupled blocks only.
        for j in 0..nc {
            for r in self.pos_range(j) {
                let mut m_r = mt.column_mut(r);
                for k in (0..nc).filter(|&k| coupled[j * nc + k]) {
                    m_r.as_mut_slice()[self.var_range(k)].fill(0.0);
                }
            }
        }
        let flat: Vec<f64> = gpos.iter().flatten().flat_map(|g| [g[0], g[1]]).collect();
        self.apply_jt(&edges, &flat, &mut col);
        for (g, v) in grad.iter_mut().zip(&col) {
            *g += v;
        }
        // ∂²X_k/∂θ_j² = −e_j for k > j: −e_j · Σ_{k>j} g_k on the diagonal.
        for (i, c) in self.cells.iter().enumerate() {
            let vo = self.var_offset[i];
            let (mut gx, mut gy) = (0.0, 0.0);
            for j in (0..c.n).rev() {
                if j + 1 < c.n {
                    gx += gpos[i][j + 1][0];
                    gy += gpos[i][j + 1][1];
                }
                let e = edges[i][j];
                hess[(vo + j, vo + j)] -= e[0] * gx + e[1] * gy;
            }
        }
    }

    /// Variable indices of cell `i`.
    pub(super) fn var_range(&self, i: usize) -> std::ops::Range<usize> {
        self.var_offset[i]..self.var_offset[i] + self.cells[i].n + 2
    }

    /// hess += Jᵀ M for M given as its transpose `mt` (nv × np): the suffix
    /// sums of [`Assembly::apply_jt`] taken over whole columns of `mt`
    /// (contiguous) into t = (Jᵀ M)ᵀ, then added transposed in tiles; only
    /// the rows of cells `coupled` to the column's cell are nonzero, and
    /// only those are touched. Entry by entry the same sums in the same
    /// order as applying Jᵀ to each column of M, so the result does not
    /// depend on this layout.
    fn add_jt_columns(
        &self,
        edges: &[Vec<[f64; 2]>],
        mt: &DMatrix<f64>,
        coupled: &[bool],
        hess: &mut DMatrix<f64>,
    ) {
        let (nv, nc) = (mt.nrows(), self.cells.len());
        // t's columns of one cell at a time (local column index), rows of
        // the coupled cells only: all written before they are read.
        let width = self.cells.iter().map(|c| c.n + 2).max().unwrap_or(0);
        let mut t = DMatrix::zeros(nv, width);
        let (mut sx, mut sy) = (vec![0.0; nv], vec![0.0; nv]);
        for (i, c) in self.cells.iter().enumerate() {
            let rows: Vec<std::ops::Range<usize>> = (0..nc)
                .filter(|&k| coupled[i * nc + k])
                .map(|k| self.var_range(k))
                .collect();
            let (vo, po) = (self.var_offset[i], self.pos_offset[i]);
            // On slices (column-major: column m is [m nv, (m + 1) nv)), so
            // the loops vectorise without bounds checks.
            let accumulate = |s: &mut [f64], m: usize| {
                let m_col = &mt.as_slice()[m * nv..(m + 1) * nv];
                for r in &rows {
                    for (sv, mv) in s[r.clone()].iter_mut().zip(&m_col[r.clone()]) {
                        *sv += mv;
                    }
                }
            };
            sx.fill(0.0);
            sy.fill(0.0);
            for j in (0..c.n).rev() {
                if j + 1 < c.n {
                    accumulate(&mut sx, po + 2 * (j + 1));
                    accumulate(&mut sy, po + 2 * (j + 1) + 1);
                }
                let e = edges[i][j];
                let t_j = &mut t.as_mut_slice()[j * nv..(j + 1) * nv];
                for r in &rows {
                    for ((tv, x), y) in t_j[r.clone()]
                        .iter_mut()
                        .zip(&sx[r.clone()])
                        .zip(&sy[r.clone()])
                    {
                        *tv = -e[1] * x + e[0] * y;
                    }
                }
            }
            sx.fill(0.0);
            sy.fill(0.0);
            for k in 0..c.n {
                accumulate(&mut sx, po + 2 * k);
                accumulate(&mut sy, po + 2 * k + 1);
            }
            for r in &rows {
                for v in r.clone() {
                    t[(v, c.n)] = sx[v];
                    t[(v, c.n + 1)] = sy[v];
                }
            }
            // hess[k, v] += t[v, k] for k in cell i, v in the coupled cells.
            const TILE: usize = 32;
            let own = self.var_range(i);
            for r in &rows {
                for v0 in r.clone().step_by(TILE) {
                    for k0 in own.clone().step_by(TILE) {
                        for v in v0..(v0 + TILE).min(r.end) {
                            for k in k0..(k0 + TILE).min(own.end) {
                                hess[(k, v)] += t[(v, k - vo)];
                            }
                        }
                    }
                }
            }
        }
    }

    /// Marks in `reached` the cells whose segment of the position vector `v`
    /// is nonzero; false when none is.
    /// Only the cells marked `allowed` are looked at (the others' segments
    /// are zero by the terms' [`coupled_pairs`](super::polygon::PositionTerm::coupled_pairs)).
    fn cells_reached(&self, v: &[f64], allowed: &[bool], reached: &mut [bool]) -> bool {
        let mut any = false;
        for i in 0..self.cells.len() {
            reached[i] = allowed[i] && any_nonzero(&v[self.pos_range(i)]);
            any |= reached[i];
        }
        any
    }

    /// Position indices of cell `i`.
    fn pos_range(&self, i: usize) -> std::ops::Range<usize> {
        self.pos_offset[i]..self.pos_offset[i] + 2 * self.cells[i].n
    }

    /// out = Jᵀ v for a position-space vector v (length [`Assembly::n_positions`]):
    /// ∂/∂θ_j = e_j^⊥ · Σ_{k>j} v_k, ∂/∂T = Σ_k v_k.
    fn apply_jt(&self, edges: &[Vec<[f64; 2]>], v: &[f64], out: &mut [f64]) {
        self.apply_jt_cells(edges, v, out, &vec![true; self.cells.len()]);
    }

    /// [`Assembly::apply_jt`] for the cells marked in `cells` only (the
    /// others' entries of `out` are set to zero: their segments of v are).
    fn apply_jt_cells(&self, edges: &[Vec<[f64; 2]>], v: &[f64], out: &mut [f64], cells: &[bool]) {
        for (i, c) in self.cells.iter().enumerate() {
            if !cells[i] {
                let vo = self.var_offset[i];
                out[vo..vo + c.n + 2].fill(0.0);
                continue;
            }
            let (vo, po) = (self.var_offset[i], self.pos_offset[i]);
            let (mut sx, mut sy) = (0.0, 0.0);
            for j in (0..c.n).rev() {
                if j + 1 < c.n {
                    sx += v[po + 2 * (j + 1)];
                    sy += v[po + 2 * (j + 1) + 1];
                }
                let e = edges[i][j];
                out[vo + j] = -e[1] * sx + e[0] * sy;
            }
            let (tx, ty) = (0..c.n).fold((0.0, 0.0), |a, k| {
                (a.0 + v[po + 2 * k], a.1 + v[po + 2 * k + 1])
            });
            out[vo + c.n] = tx;
            out[vo + c.n + 1] = ty;
        }
    }
}

/// Some entry of `v` is nonzero (NaN counts, as with `!= 0.0`): sixteen at
/// a time without a branch inside, so the comparisons are vectorised — an
/// element-by-element `any` over the mostly zero columns of a rouleau's H_X
/// was a third of the pull-back.
fn any_nonzero(v: &[f64]) -> bool {
    let mut chunks = v.chunks_exact(16);
    for c in &mut chunks {
        if c.iter().fold(false, |a, x| a | (*x != 0.0)) {
            return true;
        }
    }
    chunks.remainder().iter().any(|x| *x != 0.0)
}

#[cfg(test)]
mod tests {
    use super::any_nonzero;

    #[test]
    fn any_nonzero_is_any() {
        for n in [0, 1, 15, 16, 17, 40] {
            let mut v = vec![0.0; n];
            assert!(!any_nonzero(&v));
            for k in 0..n {
                v[k] = if k % 2 == 0 { -1e-300 } else { f64::NAN };
                assert!(any_nonzero(&v), "n {n} k {k}");
                v[k] = 0.0;
            }
            if n > 0 {
                v[n - 1] = -0.0;
                assert!(!any_nonzero(&v));
            }
        }
    }
}
