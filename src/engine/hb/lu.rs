//! The LU factorisation of the HB Jacobian (E16) for Newton: a small dense matrix (34×34 at
//! K = 8) factorised in buffers kept across iterations, with partial pivoting in the same order
//! of operations as `nalgebra::LU` (the largest modulus of the column is the pivot, the column
//! below it is scaled by the pivot's reciprocal, each trailing column updated by the same
//! multiply-and-subtract), so the steps agree with it to round-off. Column-major like
//! `DMatrix`: every inner loop runs down a contiguous column and vectorises, and no allocation
//! happens after the first use. The steps go in pairs, one pass over the trailing columns for
//! both, with each entry's operations in the one-step-a-pass order (the same bits; test).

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
    let mut k = 0;
    while k < n {
        let Some(inv) = pivot(a, perm, n, k) else {
            // A zero or non-finite pivot: the matrix is singular (the factors go unused); the
            // step is skipped, as nalgebra does.
            ok = false;
            k += 1;
            continue;
        };
        scale(a, n, k, inv);
        if k + 1 == n {
            break;
        }
        // Two steps in one pass over the trailing columns: column k + 1 takes step k's update
        // first (its pivot needs it), then every later column takes step k's and step k + 1's
        // updates entry by entry in that order — the same operations on the same values as
        // two passes, so the same bits, for half the loads and stores.
        let j1 = k + 1;
        {
            let (left, right) = a.split_at_mut(j1 * n);
            update_column(&mut right[..n], &left[k * n + k + 1..j1 * n], k);
        }
        let Some(inv1) = pivot(a, perm, n, j1) else {
            ok = false;
            update_one(a, n, k);
            k += 2;
            continue;
        };
        scale(a, n, j1, inv1);
        let (left, right) = a.split_at_mut((j1 + 1) * n);
        let l0 = &left[k * n + k + 1..j1 * n];
        let l1 = &left[j1 * n + j1 + 1..(j1 + 1) * n];
        // Row k + 1 of column j takes step k's update alone (u₁ = the result); rows below
        // take both.
        let (l0a, l0) = (l0[0], &l0[1..]);
        let mut blocks = right.chunks_exact_mut(4 * n);
        for b in &mut blocks {
            let [c0, c1, c2, c3] = columns4(b, n);
            let u0 = [c0[k], c1[k], c2[k], c3[k]];
            c0[j1] -= u0[0] * l0a;
            c1[j1] -= u0[1] * l0a;
            c2[j1] -= u0[2] * l0a;
            c3[j1] -= u0[3] * l0a;
            let u1 = [c0[j1], c1[j1], c2[j1], c3[j1]];
            update4x2(
                &mut c0[j1 + 1..],
                &mut c1[j1 + 1..],
                &mut c2[j1 + 1..],
                &mut c3[j1 + 1..],
                (l0, l1),
                u0,
                u1,
            );
        }
        for c in blocks.into_remainder().chunks_exact_mut(n) {
            let u0 = c[k];
            c[j1] -= u0 * l0a;
            let u1 = c[j1];
            for ((v, x0), x1) in c[j1 + 1..].iter_mut().zip(l0).zip(l1) {
                *v -= u0 * x0;
                *v -= u1 * x1;
            }
        }
        k += 2;
    }
    ok
}

/// Step `k`'s pivot: the first entry of largest modulus in column `k`, rows `k..`, recorded
/// in `perm` and swapped into row `k` of every column; the reciprocal of the pivot, `None`
/// (nothing swapped) when it is zero or not finite.
#[inline(always)]
fn pivot(a: &mut [f64], perm: &mut Vec<usize>, n: usize, k: usize) -> Option<f64> {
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
        return None;
    }
    if p != k {
        for c in a.chunks_exact_mut(n) {
            c.swap(k, p);
        }
    }
    Some(1.0 / diag)
}

/// Scales column `k` below the diagonal by the pivot's reciprocal (the multipliers of `L`).
#[inline(always)]
fn scale(a: &mut [f64], n: usize, k: usize, inv: f64) {
    for v in a[k * n + k + 1..(k + 1) * n].iter_mut() {
        *v *= inv;
    }
}

/// Step `k`'s update alone of the columns after `k + 1` (whose own pivot was singular).
#[inline(always)]
fn update_one(a: &mut [f64], n: usize, k: usize) {
    let (left, right) = a.split_at_mut((k + 2) * n);
    let l0 = &left[k * n + k + 1..(k + 1) * n];
    for c in right.chunks_exact_mut(n) {
        update_column(c, l0, k);
    }
}

/// Step `k`'s update of one later column `c`: rows below `k` less `c[k]` times the step's
/// multipliers `l` (rows `k + 1..` of column `k`).
#[inline(always)]
fn update_column(c: &mut [f64], l: &[f64], k: usize) {
    let pr = c[k];
    for (v, l) in c[k + 1..].iter_mut().zip(l) {
        *v -= pr * l;
    }
}

/// The four consecutive columns of a block of `4·n` entries.
#[inline(always)]
fn columns4(b: &mut [f64], n: usize) -> [&mut [f64]; 4] {
    let (c0, rest) = b.split_at_mut(n);
    let (c1, rest) = rest.split_at_mut(n);
    let (c2, c3) = rest.split_at_mut(n);
    [c0, c1, c2, c3]
}

/// `c_j ← (c_j − u0_j·l0) − u1_j·l1` for four columns, entry by entry in that order.
#[inline(always)]
fn update4x2(
    c0: &mut [f64],
    c1: &mut [f64],
    c2: &mut [f64],
    c3: &mut [f64],
    (l0, l1): (&[f64], &[f64]),
    u0: [f64; 4],
    u1: [f64; 4],
) {
    let m = l0.len();
    let (c0, c1, c2, c3, l1) = (
        &mut c0[..m],
        &mut c1[..m],
        &mut c2[..m],
        &mut c3[..m],
        &l1[..m],
    );
    for i in 0..m {
        let (x0, x1) = (l0[i], l1[i]);
        c0[i] = (c0[i] - u0[0] * x0) - u1[0] * x1;
        c1[i] = (c1[i] - u0[1] * x0) - u1[1] * x1;
        c2[i] = (c2[i] - u0[2] * x0) - u1[2] * x1;
        c3[i] = (c3[i] - u0[3] * x0) - u1[3] * x1;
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

    /// The factorisation before its steps were paired (nalgebra's order, one pass over the
    /// trailing columns a step, with the same pivot and scaling): the reference the paired
    /// one must match bit for bit.
    fn factor_sequential(a: &mut [f64], perm: &mut Vec<usize>, n: usize) -> bool {
        let mut ok = true;
        for k in 0..n {
            let Some(inv) = pivot(a, perm, n, k) else {
                ok = false;
                continue;
            };
            scale(a, n, k, inv);
            let (left, right) = a.split_at_mut((k + 1) * n);
            let coeffs = &left[k * n + k + 1..(k + 1) * n];
            // Four trailing columns per pass (one load of the multipliers for four updates).
            let mut blocks = right.chunks_exact_mut(4 * n);
            for b in &mut blocks {
                let [c0, c1, c2, c3] = columns4(b, n);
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
                update_column(c, coeffs, k);
            }
        }
        ok
    }

    /// `c_j ← c_j − p_j·l` for four columns.
    fn update4(
        c0: &mut [f64],
        c1: &mut [f64],
        c2: &mut [f64],
        c3: &mut [f64],
        l: &[f64],
        p: [f64; 4],
    ) {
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

    /// The paired steps give the sequential factorisation's bits: every factor entry and
    /// every pivot row the same, on matrices of every size from 1 to 40 (odd and even counts
    /// of steps, remainders of 0–3 columns after the blocks of four), with pivots forced off
    /// the diagonal, and on singular ones (a zero column at an even or an odd step, a NaN),
    /// which both report. A single differing operation would change some entry's last bits.
    #[test]
    fn paired_steps_give_the_sequential_bits() {
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut rnd = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for n in 1..=40usize {
            for case in 0..5 {
                let mut m = vec![0.0; n * n];
                for (i, v) in m.iter_mut().enumerate() {
                    let (r, c) = (i % n, i / n);
                    *v = rnd() + if r == c && case == 1 { 4.0 } else { 0.0 };
                }
                match case {
                    2 => m[(n / 2) * n..(n / 2 + 1) * n].fill(0.0),
                    3 if n > 1 => m[((n / 2) | 1).min(n - 1) * n..][..n].fill(0.0),
                    4 => m[n * n / 3] = f64::NAN,
                    _ => {}
                }
                let (mut a, mut pa) = (m.clone(), Vec::new());
                let (mut b, mut pb) = (m.clone(), Vec::new());
                let oa = factor_in_place(&mut a, &mut pa, n);
                let ob = factor_sequential(&mut b, &mut pb, n);
                assert_eq!(oa, ob, "n {n} case {case}: invertibility");
                let singular = case == 2 || case == 4 || (case == 3 && n > 1);
                assert_eq!(oa, !singular, "n {n} case {case}");
                assert_eq!(pa, pb, "n {n} case {case}: pivots");
                for (i, (x, y)) in a.iter().zip(&b).enumerate() {
                    assert_eq!(x.to_bits(), y.to_bits(), "n {n} case {case}: entry {i}");
                }
            }
        }
    }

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
