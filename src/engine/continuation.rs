//! Warm starts for the sweep's fixed-speed solves (MODEL.md §5, E15–E16): a child of
//! [`super`] (the sweep), for its `Cont`.
//!
//! A requested speed between two path points starts its Newton solve from the cubic Hermite
//! interpolant of the path in `p`: both points' unit tangents `t = (t_z, t_p)` in
//! `u = (z, p/ρ)` give `dz/dp = t_z/(ρ t_p)` at the ends (where a tangent is nearly vertical,
//! near a fold, the linear interpolant as before). Its error is `O(Δp⁴)` against the linear
//! one's `O(Δp²)`, so Newton starts closer and takes fewer iterations. The tangents are the
//! ones the continuation computes anyway; the path itself (predictor, corrector, step
//! control) is unchanged, so its points, folds and jumps are bit for bit those it had.

use super::{interpolate, Cont, RHO};
use nalgebra::{DMatrix, DVector};

/// The last two path points' tangents and speeds (the Hermite interpolant's ends).
pub(super) struct Tangents {
    /// The tangent at the path point before the last one and its speed (`None` after a
    /// restart of the path: a jump, a stall, the pass's start).
    prev: Option<(Vec<f64>, f64)>,
    /// The last path point's tangent and speed.
    last: (Vec<f64>, f64),
}

/// The Hermite interpolant needs `dp/ds` at least this at both ends (unit tangents in
/// `u = (z, p/ρ)`): `dz/dp = t_z/(ρ t_p)` is then bounded by ~10 coefficient units per ρ rpm.
const HERMITE_SLOPE: f64 = 0.1;

impl<'a> Cont<'a> {
    /// The unit tangent from the Jacobian `j` and `∂R/∂(p/ρ)` `rp` at a converged point at
    /// speed `p`, oriented along `prev` (or with dp > 0); kept with the one before it for
    /// [`Cont::between`].
    pub(super) fn tangent_from(
        &mut self,
        j: &DMatrix<f64>,
        rp: &[f64],
        p: f64,
        prev: Option<&[f64]>,
    ) -> Option<Vec<f64>> {
        let n = self.dim;
        let mut last = vec![0.0; n + 1];
        match prev {
            Some(t) => last.copy_from_slice(&t[..=n]),
            None => last[n] = 1.0,
        }
        let mut b = vec![0.0; n + 1];
        b[n] = 1.0;
        let x = self.solve_extended(j, rp, &last, b)?;
        let nx = x.norm();
        if !nx.is_finite() || nx == 0.0 {
            return None;
        }
        let mut t: Vec<f64> = x.iter().map(|v| v / nx).collect();
        let dot = match prev {
            Some(pt) => pt.iter().zip(&t).map(|(a, b)| a * b).sum::<f64>(),
            None => t[n],
        };
        if dot < 0.0 {
            t.iter_mut().for_each(|v| *v = -*v);
        }
        // A tangent continuing the last one (`prev`) keeps it as the previous end.
        let before = self.tangents.take().and_then(|l| {
            prev.filter(|pt| {
                pt.len() == l.last.0.len()
                    && pt
                        .iter()
                        .zip(&l.last.0)
                        .all(|(a, b)| a.to_bits() == b.to_bits())
            })
            .map(|_| l.last)
        });
        self.tangents = Some(Tangents {
            prev: before,
            last: (t.clone(), p),
        });
        Some(t)
    }

    /// The solution of the extended system `[J  r_p; lᵀ] x = b` (`J` the `n × n` Jacobian,
    /// `r_p` its last column, `l` its last row), factorised in the kept buffers
    /// ([`crate::engine::hb::lu`]: nalgebra's pivots and operations, so the same bits as
    /// `DMatrix::lu().solve`, without its clone and allocations); `None` when singular.
    pub(super) fn solve_extended(
        &mut self,
        j: &DMatrix<f64>,
        rp: &[f64],
        last: &[f64],
        mut b: Vec<f64>,
    ) -> Option<DVector<f64>> {
        let n = self.dim;
        let m = n + 1;
        let js = j.as_slice();
        self.ext.factor_with(m, |a| {
            for c in 0..n {
                a[c * m..c * m + n].copy_from_slice(&js[c * n..(c + 1) * n]);
                a[c * m + n] = last[c];
            }
            a[n * m..n * m + n].copy_from_slice(&rp[..n]);
            a[n * m + n] = last[n];
        });
        self.ext.solve_mut(&mut b).then(|| DVector::from_vec(b))
    }

    /// Newton's start at the requested speed `p` between the path points `a` and `b` (the
    /// last two, when their tangents are kept): the Hermite interpolant, else the linear one.
    pub(super) fn between(&self, p: f64, a: (&[f64], f64), b: (&[f64], f64)) -> Vec<f64> {
        let n = self.dim;
        let dir = (b.1 - a.1).signum();
        let slopes = self.tangents.as_ref().and_then(|tg| {
            let (ta, pa) = tg.prev.as_ref()?;
            let (tb, pb) = &tg.last;
            let ok = pa.to_bits() == a.1.to_bits()
                && pb.to_bits() == b.1.to_bits()
                && ta[n] * dir >= HERMITE_SLOPE
                && tb[n] * dir >= HERMITE_SLOPE;
            ok.then(|| {
                let d = |t: &[f64]| (0..n).map(|i| t[i] / (t[n] * RHO)).collect::<Vec<f64>>();
                (d(ta), d(tb))
            })
        });
        match slopes {
            Some((da, db)) => hermite(a, &da, b, &db, p),
            None => interpolate(a.0, a.1, b.0, b.1, p),
        }
    }
}

/// The cubic Hermite interpolant at `p` of the path between `a` and `b` with slopes `dz/dp`
/// `da`, `db` there.
fn hermite(a: (&[f64], f64), da: &[f64], b: (&[f64], f64), db: &[f64], p: f64) -> Vec<f64> {
    let h = b.1 - a.1;
    let s = (p - a.1) / h;
    let (s2, s3) = (s * s, s * s * s);
    let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
    let h10 = s3 - 2.0 * s2 + s;
    let h01 = -2.0 * s3 + 3.0 * s2;
    let h11 = s3 - s2;
    (0..a.0.len())
        .map(|i| h00 * a.0[i] + h10 * h * da[i] + h01 * b.0[i] + h11 * h * db[i])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::hermite;

    /// The cubic Hermite interpolant from values and slopes at two ends is exact for a cubic:
    /// each component of `z(p) = c0 + c1 (p − 3000) + c2 (p − 3000)² + c3 (p − 3000)³` (rpm,
    /// a 17.5 rpm interval like two sweep steps) is reproduced at interior speeds to rounding
    /// (values of order 1: 1e-12 is ~1e4 ulps, the basis polynomials' own cancellation), and
    /// the linear interpolant (what the sweep started from before) is off by the cubic's
    /// curvature, far above that — so the test tells the two apart.
    #[test]
    fn hermite_is_exact_for_a_cubic() {
        let cs = [
            [0.3, 1e-2, -4e-4, 2e-6],
            [-1.2, -3e-2, 1e-3, -5e-5],
            [0.05, 0.0, 2e-3, 1e-5],
        ];
        let z = |p: f64| -> Vec<f64> {
            let x = p - 3000.0;
            cs.iter()
                .map(|c| c[0] + c[1] * x + c[2] * x * x + c[3] * x * x * x)
                .collect()
        };
        let dz = |p: f64| -> Vec<f64> {
            let x = p - 3000.0;
            cs.iter()
                .map(|c| c[1] + 2.0 * c[2] * x + 3.0 * c[3] * x * x)
                .collect()
        };
        let (pa, pb) = (2995.0, 3012.5);
        let (za, zb) = (z(pa), z(pb));
        let mut linear_worst = 0.0f64;
        for p in [2995.0, 2999.0, 3003.75, 3010.0, 3012.5] {
            let h = hermite((&za, pa), &dz(pa), (&zb, pb), &dz(pb), p);
            let exact = z(p);
            for (a, b) in h.iter().zip(&exact) {
                assert!((a - b).abs() <= 1e-12, "Hermite at {p}: {a} vs {b}");
            }
            let l = (p - pa) / (pb - pa);
            for i in 0..exact.len() {
                let lin = za[i] + l * (zb[i] - za[i]);
                linear_worst = linear_worst.max((lin - exact[i]).abs());
            }
        }
        assert!(
            linear_worst > 1e-3,
            "the linear interpolant is off by {linear_worst}"
        );
    }
}
