//! Cholesky factorisation of a symmetric positive-definite matrix with a
//! profile (envelope): row i is stored from its first nonzero column
//! `first[i]` to the diagonal, and the fill stays inside the profile, so a
//! block-banded matrix (a rouleau's reduced Hessian: each cell couples to
//! its neighbours only) costs O(n b²) instead of O(n³).
//!
//! Method: the row-oriented (Cholesky–Banachiewicz) form L_ij = (A_ij −
//! Σ_{k<j} L_ik L_jk)/L_jj on contiguous rows (Golub & Van Loan, "Matrix
//! Computations", 4th ed., §4.2). Two rows whose profiles start together
//! (the rows of one block; all rows of a dense matrix) are factored
//! together, two columns at a time: the four inner products of such a 2×2
//! tile share their loads, half the memory traffic of one product at a
//! time, which bounds this loop (without FMA the arithmetic is one
//! instruction per term either way). The sums are grouped differently from
//! a one-at-a-time factorisation, so factors agree to rounding.
//!
//! Written by hand: nalgebra has no profile Cholesky. The tiles took a
//! 7-cell rouleau from 3.68 to 3.42 s (one core). Tested against nalgebra's
//! dense Cholesky on banded, ragged and dense matrices.

use nalgebra::{DMatrix, DVector};

/// Cholesky factor L of a symmetric matrix with a profile.
pub(super) struct Envelope {
    first: Vec<usize>,
    start: Vec<usize>,
    data: Vec<f64>,
}

impl Envelope {
    /// First nonzero column of each row's lower triangle (the diagonal at least).
    pub(super) fn profile(h: &DMatrix<f64>) -> Vec<usize> {
        let n = h.nrows();
        let mut first: Vec<usize> = (0..n).collect();
        // Column-major: scan each column j below the diagonal once.
        for j in 0..n {
            let col = h.column(j);
            for i in j + 1..n {
                if col[i] != 0.0 && first[i] > j {
                    first[i] = j;
                }
            }
        }
        first
    }

    /// Factor h + μI with the profile `first`; `None` when not positive
    /// definite. Reads the upper triangle of h (its columns, contiguous).
    pub(super) fn factor(h: &DMatrix<f64>, mu: f64, first: &[usize]) -> Option<Self> {
        let n = h.nrows();
        let mut start = Vec::with_capacity(n + 1);
        let mut len = 0;
        for (i, &f) in first.iter().enumerate() {
            start.push(len);
            len += i + 1 - f;
        }
        start.push(len);
        let mut env = Envelope {
            first: first.to_vec(),
            start,
            data: vec![0.0; len],
        };
        let mut i = 0;
        while i < n {
            if i + 1 < n && first[i + 1] == first[i] {
                env.two_rows(h, mu, i)?;
                i += 2;
            } else {
                env.one_row(h, mu, i)?;
                i += 1;
            }
        }
        Some(env)
    }

    /// Row i's stored entries in columns f..f + len (f ≥ first[i]).
    fn seg(&self, i: usize, f: usize, len: usize) -> &[f64] {
        let s = self.start[i] + f - self.first[i];
        &self.data[s..s + len]
    }

    fn set(&mut self, i: usize, j: usize, v: f64) {
        self.data[self.start[i] + j - self.first[i]] = v;
    }

    fn at(&self, i: usize, j: usize) -> f64 {
        self.data[self.start[i] + j - self.first[i]]
    }

    fn diag(&self, j: usize) -> f64 {
        self.data[self.start[j + 1] - 1]
    }

    /// Row i alone.
    fn one_row(&mut self, h: &DMatrix<f64>, mu: f64, i: usize) -> Option<()> {
        let fi = self.first[i];
        for j in fi..i {
            let f = fi.max(self.first[j]);
            let d = dot(self.seg(i, f, j - f), self.seg(j, f, j - f));
            self.set(i, j, (h[(j, i)] - d) / self.diag(j));
        }
        self.set_diagonal(h, mu, i)
    }

    /// L_ii from the rest of row i; `None` when the pivot is not positive.
    fn set_diagonal(&mut self, h: &DMatrix<f64>, mu: f64, i: usize) -> Option<()> {
        let fi = self.first[i];
        let r = self.seg(i, fi, i - fi);
        let s = h[(i, i)] + mu - dot(r, r);
        if !(s > 0.0 && s.is_finite()) {
            return None;
        }
        self.set(i, i, s.sqrt());
        Some(())
    }

    /// Rows i and i + 1, whose profiles both start at first[i].
    fn two_rows(&mut self, h: &DMatrix<f64>, mu: f64, i: usize) -> Option<()> {
        let (fi, i1) = (self.first[i], i + 1);
        let mut j = fi;
        while j < i {
            let f = fi.max(self.first[j]);
            let k = j - f;
            if j + 1 < i && self.first[j + 1] == self.first[j] {
                // Columns j and j + 1: the products over f..j, then column
                // j + 1's last term L_{x,j} L_{j+1,j} with the fresh L_{x,j}.
                let [s00, s10, s01, s11] = dot2x2(
                    self.seg(i, f, k),
                    self.seg(i1, f, k),
                    self.seg(j, f, k),
                    self.seg(j + 1, f, k),
                );
                let (ljj, l10, l11) = (self.diag(j), self.at(j + 1, j), self.diag(j + 1));
                let (a0, a1) = ((h[(j, i)] - s00) / ljj, (h[(j, i1)] - s10) / ljj);
                self.set(i, j, a0);
                self.set(i1, j, a1);
                self.set(i, j + 1, (h[(j + 1, i)] - s01 - a0 * l10) / l11);
                self.set(i1, j + 1, (h[(j + 1, i1)] - s11 - a1 * l10) / l11);
                j += 2;
            } else {
                let [s0, s1] = dot2(self.seg(i, f, k), self.seg(i1, f, k), self.seg(j, f, k));
                let ljj = self.diag(j);
                self.set(i, j, (h[(j, i)] - s0) / ljj);
                self.set(i1, j, (h[(j, i1)] - s1) / ljj);
                j += 1;
            }
        }
        self.set_diagonal(h, mu, i)?;
        let k = i - fi;
        let d = dot(self.seg(i1, fi, k), self.seg(i, fi, k));
        self.set(i1, i, (h[(i, i1)] - d) / self.diag(i));
        self.set_diagonal(h, mu, i1)
    }

    /// Solve L Lᵀ x = b.
    pub(super) fn solve(&self, b: &DVector<f64>) -> DVector<f64> {
        let n = b.len();
        let mut y = b.clone();
        for i in 0..n {
            let (fi, si) = (self.first[i], self.start[i]);
            let row = &self.data[si..si + i - fi];
            let s: f64 = row
                .iter()
                .zip(y.rows(fi, i - fi).iter())
                .map(|(a, b)| a * b)
                .sum();
            y[i] = (y[i] - s) / self.data[si + i - fi];
        }
        for i in (0..n).rev() {
            let (fi, si) = (self.first[i], self.start[i]);
            y[i] /= self.data[si + i - fi];
            let xi = y[i];
            for (k, l) in self.data[si..si + i - fi].iter().enumerate() {
                y[fi + k] -= l * xi;
            }
        }
        y
    }
}

/// Σ a_k b_k with four partial sums (vectorisable; a plain fold is not,
/// floating-point addition being ordered).
pub(super) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for k in 0..4 {
            acc[k] += x[k] * y[k];
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// acc[l] += x[l]·y[l] over two lanes: one SSE2 multiply and add. Two
/// lanes, not four: with four the compiler paired lanes of different
/// products and spent as many shuffles as multiplies.
#[inline(always)]
fn step(acc: &mut [f64; 2], x: &[f64], y: &[f64]) {
    for l in 0..2 {
        acc[l] += x[l] * y[l];
    }
}

/// [a·c, b·c] in one pass (two partial sums each).
fn dot2(a: &[f64], b: &[f64], c: &[f64]) -> [f64; 2] {
    let n2 = c.len() / 2 * 2;
    let (mut s0, mut s1) = ([0.0; 2], [0.0; 2]);
    for ((x, y), z) in a[..n2]
        .chunks_exact(2)
        .zip(b[..n2].chunks_exact(2))
        .zip(c[..n2].chunks_exact(2))
    {
        step(&mut s0, x, z);
        step(&mut s1, y, z);
    }
    let mut out = [s0[0] + s0[1], s1[0] + s1[1]];
    if n2 < c.len() {
        out[0] += a[n2] * c[n2];
        out[1] += b[n2] * c[n2];
    }
    out
}

/// [a·c, b·c, a·d, b·d] in one pass (two partial sums each): the 2×2 tile.
fn dot2x2(a: &[f64], b: &[f64], c: &[f64], d: &[f64]) -> [f64; 4] {
    let n2 = c.len() / 2 * 2;
    let mut s = [[0.0; 2]; 4];
    for (((x, y), z), w) in a[..n2]
        .chunks_exact(2)
        .zip(b[..n2].chunks_exact(2))
        .zip(c[..n2].chunks_exact(2))
        .zip(d[..n2].chunks_exact(2))
    {
        let [s0, s1, s2, s3] = &mut s;
        step(s0, x, z);
        step(s1, y, z);
        step(s2, x, w);
        step(s3, y, w);
    }
    let mut out = s.map(|v| v[0] + v[1]);
    if n2 < c.len() {
        let k = n2;
        out[0] += a[k] * c[k];
        out[1] += b[k] * c[k];
        out[2] += a[k] * d[k];
        out[3] += b[k] * d[k];
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A symmetric positive-definite block-tridiagonal matrix (blocks of 5).
    pub(crate) fn banded(nb: usize) -> DMatrix<f64> {
        let n = 5 * nb;
        let mut h = DMatrix::zeros(n, n);
        for i in 0..n {
            for j in 0..n {
                if i / 5 == j / 5 || (i / 5).abs_diff(j / 5) == 1 {
                    h[(i, j)] = ((i * 7 + j * 7 + i * j) % 11) as f64 * 0.01;
                }
            }
        }
        let hs = (&h + h.transpose()) * 0.5;
        hs + DMatrix::identity(n, n) * 3.0
    }

    /// x of (h + μI) x = b by the envelope and by nalgebra's dense Cholesky.
    fn both(h: &DMatrix<f64>, first: &[usize], mu: f64) -> (DVector<f64>, DVector<f64>) {
        let b = DVector::from_fn(h.nrows(), |i, _| (i as f64 * 0.37).sin());
        let x = Envelope::factor(h, mu, first).unwrap().solve(&b);
        let shifted = h + DMatrix::identity(h.nrows(), h.nrows()) * mu;
        (x, shifted.cholesky().unwrap().solve(&b))
    }

    #[test]
    fn envelope_cholesky_matches_dense() {
        let h = banded(6);
        let first = Envelope::profile(&h);
        assert_eq!(first[12], 5, "row 12 (block 2) starts at block 1");
        let (x, want) = both(&h, &first, 0.25);
        assert!((x - want).amax() < 1e-12);
    }

    /// A dense matrix of odd size (single rows and columns at the ends of
    /// the tiles), with all profiles at 0 and with a ragged profile.
    #[test]
    fn tiled_factor_matches_dense_cholesky() {
        for n in [1, 2, 3, 8, 37] {
            let a = DMatrix::from_fn(n, n, |i, j| ((i * 5 + j * 11) % 23) as f64 * 0.05 - 0.5);
            let h = &a * a.transpose() + DMatrix::identity(n, n) * 0.5;
            let (x, want) = both(&h, &vec![0; n], 0.1);
            assert!(
                (&x - &want).amax() <= 1e-10 * want.amax().max(1.0),
                "n = {n}"
            );
        }
        let mut h = banded(7);
        // Rows of one block starting at different columns.
        for j in 10..13 {
            h[(17, j)] = 0.0;
            h[(j, 17)] = 0.0;
        }
        let first = Envelope::profile(&h);
        assert_eq!((first[16], first[17], first[18]), (10, 13, 10));
        let (x, want) = both(&h, &first, 0.0);
        assert!((x - want).amax() < 1e-12);
    }

    #[test]
    fn envelope_cholesky_refuses_an_indefinite_matrix() {
        let mut h = banded(3);
        h[(7, 7)] = -5.0;
        assert!(Envelope::factor(&h, 0.0, &Envelope::profile(&h)).is_none());
        assert!(Envelope::factor(&h, 20.0, &Envelope::profile(&h)).is_some());
        let d = DMatrix::from_fn(4, 4, |i, j| if i == j { 1.0 - i as f64 } else { 0.1 });
        assert!(Envelope::factor(&d, 0.0, &[0; 4]).is_none());
    }
}
