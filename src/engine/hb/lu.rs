//! The LU factorisation of the HB Jacobian (E16) for Newton: a small dense matrix (34×34 at
//! K = 8) factorised in buffers kept across iterations, with partial pivoting in the same order
//! of operations as `nalgebra::LU` (the largest modulus of the column is the pivot, the column
//! below it is scaled by the pivot's reciprocal, each trailing column updated by the same
//! multiply-and-subtract), so the steps agree with it to round-off. Column-major like `DMatrix`: every inner loop runs
//! down a contiguous column and vectorises, and no allocation happens after the first use.

use nalgebra::DMatrix;

/// A factorised square matrix `P·A = L·U` (unit `L`), in place.
#[derive(Debug, Clone, Default)]
pub(crate) struct Lu {
    dim: usize,
    /// Column-major `L` (below the diagonal) and `U` (on and above it).
    a: Vec<f64>,
    /// Row `k` was swapped with row `perm[k] ≥ k` at step `k`.
    perm: Vec<usize>,
    /// All pivots non-zero and finite.
    invertible: bool,
}

impl Lu {
    /// Factorises `m` into these buffers (reusing their allocation).
    pub(crate) fn factor(&mut self, m: &DMatrix<f64>) {
        debug_assert_eq!(m.nrows(), m.ncols());
        self.factor_with(m.nrows(), |a| a.copy_from_slice(m.as_slice()));
    }

    /// Factorises the column-major `n × n` matrix that `fill` writes into these buffers (all
    /// zero before it writes; no allocation once they are large enough).
    pub(crate) fn factor_with(&mut self, n: usize, fill: impl FnOnce(&mut [f64])) {
        self.dim = n;
        self.a.clear();
        self.a.resize(n * n, 0.0);
        fill(&mut self.a);
        self.perm.clear();
        self.invertible = factor_in_place(&mut self.a, &mut self.perm, n);
    }

    /// Whether every pivot is non-zero (and finite).
    pub(crate) fn is_invertible(&self) -> bool {
        self.invertible
    }

    /// Overwrites `b` with `A⁻¹b`; `false` when the matrix is singular.
    pub(crate) fn solve_mut(&self, b: &mut [f64]) -> bool {
        if !self.invertible || b.len() != self.dim {
            return false;
        }
        let (n, a) = (self.dim, &self.a);
        for (k, &p) in self.perm.iter().enumerate() {
            b.swap(k, p);
        }
        // L y = P b (unit diagonal), column by column.
        for k in 0..n {
            let bk = b[k];
            let col = &a[k * n..(k + 1) * n];
            for i in k + 1..n {
                b[i] -= col[i] * bk;
            }
        }
        // U x = y, column by column from the last.
        for k in (0..n).rev() {
            let col = &a[k * n..(k + 1) * n];
            b[k] /= col[k];
            let bk = b[k];
            for i in 0..k {
                b[i] -= col[i] * bk;
            }
        }
        true
    }
}

#[inline(always)]
fn factor_generic(a: &mut [f64], perm: &mut Vec<usize>, n: usize) -> bool {
    let mut ok = true;
    for k in 0..n {
        // Pivot: the first entry of largest modulus in column k, rows k.. .
        let col = &a[k * n..(k + 1) * n];
        let mut p = k;
        let mut best = col[k].abs();
        for (i, v) in col.iter().enumerate().skip(k + 1) {
            if v.abs() > best {
                best = v.abs();
                p = i;
            }
        }
        perm.push(p);
        let diag = col[p];
        if diag == 0.0 || !diag.is_finite() {
            ok = false;
            continue;
        }
        if p != k {
            for c in a.chunks_exact_mut(n) {
                c.swap(k, p);
            }
        }
        let inv = 1.0 / diag;
        let (left, right) = a.split_at_mut((k + 1) * n);
        let coeffs = &mut left[k * n + k + 1..(k + 1) * n];
        for v in coeffs.iter_mut() {
            *v *= inv;
        }
        let coeffs: &[f64] = coeffs;
        // Four trailing columns per pass (one load of the multipliers for four updates).
        let mut blocks = right.chunks_exact_mut(4 * n);
        for b in &mut blocks {
            let (c0, rest) = b.split_at_mut(n);
            let (c1, rest) = rest.split_at_mut(n);
            let (c2, c3) = rest.split_at_mut(n);
            let p = [c0[k], c1[k], c2[k], c3[k]];
            update4(
                &mut c0[k + 1..],
                &mut c1[k + 1..],
                &mut c2[k + 1..],
                &mut c3[k + 1..],
                coeffs,
                p,
            );
        }
        for c in blocks.into_remainder().chunks_exact_mut(n) {
            let pr = c[k];
            for (v, l) in c[k + 1..].iter_mut().zip(coeffs) {
                *v -= pr * l;
            }
        }
    }
    ok
}

/// `c_j ← c_j − p_j·l` for four columns. Separate slices as arguments: the compiler knows
/// they do not overlap and vectorises the loop (inline, it did not).
#[inline(always)]
fn update4(c0: &mut [f64], c1: &mut [f64], c2: &mut [f64], c3: &mut [f64], l: &[f64], p: [f64; 4]) {
    let m = l.len();
    let (c0, c1, c2, c3) = (&mut c0[..m], &mut c1[..m], &mut c2[..m], &mut c3[..m]);
    for i in 0..m {
        let li = l[i];
        c0[i] -= p[0] * li;
        c1[i] -= p[1] * li;
        c2[i] -= p[2] * li;
        c3[i] -= p[3] * li;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn factor_avx2(a: &mut [f64], perm: &mut Vec<usize>, n: usize) -> bool {
    factor_generic(a, perm, n)
}

fn factor_in_place(a: &mut [f64], perm: &mut Vec<usize>, n: usize) -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU supports the features the function is compiled for.
            return unsafe { factor_avx2(a, perm, n) };
        }
    }
    factor_generic(a, perm, n)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The factorisation solves like nalgebra's LU: on a Jacobian-like matrix (diagonally
    /// weighted, with row swaps forced by small diagonal entries) the two solutions agree to
    /// 1e-12 relative — both are backward stable with a condition number of ~1e2 here, so
    /// they differ by ~1e2·1e-16 — and the residual `‖Ax − b‖` is at round-off.
    #[test]
    fn solves_like_nalgebra_lu() {
        let n = 34;
        let m = DMatrix::from_fn(n, n, |i, j| {
            let x = ((i * 31 + j * 17) % 23) as f64 / 23.0 - 0.5;
            if i == j {
                x + if i % 5 == 0 { 0.0 } else { 3.0 }
            } else {
                x
            }
        });
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin()).collect();
        let mut lu = Lu::default();
        lu.factor(&m);
        assert!(lu.is_invertible());
        let mut x = b.clone();
        assert!(lu.solve_mut(&mut x));
        let reference = m
            .clone()
            .lu()
            .solve(&nalgebra::DVector::from_column_slice(&b))
            .unwrap();
        let scale = reference.amax();
        for i in 0..n {
            assert!((x[i] - reference[i]).abs() <= 1e-12 * scale, "{i}");
        }
        let ax = &m * nalgebra::DVector::from_column_slice(&x);
        for i in 0..n {
            assert!((ax[i] - b[i]).abs() <= 1e-13, "{i}");
        }
        // A singular matrix is reported, not solved.
        let mut lu2 = Lu::default();
        lu2.factor(&DMatrix::zeros(n, n));
        assert!(!lu2.is_invertible());
        assert!(!lu2.solve_mut(&mut x.clone()));
    }
}
