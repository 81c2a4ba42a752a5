//! One-dimensional maximisation of a function that is costly to evaluate (a resonance peak's
//! amplitude, one HB Newton solve per value): Brent's method (R. P. Brent, *Algorithms for
//! Minimization without Derivatives*, 1973, ch. 5), parabolic interpolation through the three
//! best points with golden-section steps whenever the parabola's step is not trusted. On a
//! smooth peak it converges superlinearly; on any unimodal function it never needs more than
//! about twice golden section's evaluations.

/// `(3 − √5)/2`, the golden-section fraction.
const GOLDEN: f64 = 0.381_966_011_250_105_1;

/// Evaluations at most (far above the ~10 a smooth peak takes at `tol` ≈ 1e-3 of the bracket;
/// reached only by a function that is not unimodal).
const MAX_EVALUATIONS: usize = 100;

/// The maximum of `f` on `[lo, hi]` from `x0` inside it: `(x, f(x))` with `x` within `2·tol`
/// of the maximiser for a unimodal `f` (Brent's stop: the bracket around `x` is at most
/// `2·tol` on either side). `None` as soon as an evaluation is `None` (a solve that failed).
pub fn brent_max(
    lo: f64,
    hi: f64,
    x0: f64,
    tol: f64,
    mut f: impl FnMut(f64) -> Option<f64>,
) -> Option<(f64, f64)> {
    let (mut a, mut b) = (lo.min(hi), lo.max(hi));
    let mut x = x0.clamp(a, b);
    // Minimises g = −f; v, w, x are the three best points so far (x the best).
    let mut gx = -f(x)?;
    let mut count = 1;
    let (mut w, mut v, mut gw, mut gv) = (x, x, gx, gx);
    // d: the last step; e: the step before it (a parabolic step must be under half of it).
    let (mut d, mut e) = (0.0f64, 0.0f64);
    let tol2 = 2.0 * tol;
    while count < MAX_EVALUATIONS {
        let xm = 0.5 * (a + b);
        if (x - xm).abs() <= tol2 - 0.5 * (b - a) {
            break;
        }
        let mut parabolic = false;
        if e.abs() > tol {
            // The parabola through (v, gv), (w, gw), (x, gx): its vertex is at x + p/q.
            let r = (x - w) * (gx - gv);
            let mut q = (x - v) * (gx - gw);
            let mut p = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            }
            q = q.abs();
            let last = e;
            e = d;
            if p.abs() < (0.5 * q * last).abs() && p > q * (a - x) && p < q * (b - x) {
                d = p / q;
                let u = x + d;
                // Not within tol2 of an end of the bracket.
                if u - a < tol2 || b - u < tol2 {
                    d = tol.copysign(xm - x);
                }
                parabolic = true;
            }
        }
        if !parabolic {
            e = if x >= xm { a - x } else { b - x };
            d = GOLDEN * e;
        }
        // Never closer than tol to x (the function cannot tell points closer apart).
        let u = if d.abs() >= tol {
            x + d
        } else {
            x + tol.copysign(d)
        };
        let gu = -f(u)?;
        count += 1;
        if gu <= gx {
            if u >= x {
                a = x;
            } else {
                b = x;
            }
            (v, gv) = (w, gw);
            (w, gw) = (x, gx);
            (x, gx) = (u, gu);
        } else {
            if u < x {
                a = u;
            } else {
                b = u;
            }
            if gu <= gw || w == x {
                (v, gv) = (w, gw);
                (w, gw) = (u, gu);
            } else if gu <= gv || v == x || v == w {
                (v, gv) = (u, gu);
            }
        }
    }
    Some((x, -gx))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Golden section on `[lo, hi]` down to a bracket of `2·tol`, for the comparison: its
    /// midpoint and evaluations (the search the sweep's peak refinement used before).
    fn golden(lo: f64, hi: f64, tol: f64, f: impl Fn(f64) -> f64) -> (f64, usize) {
        let g = 0.5 * (5f64.sqrt() - 1.0);
        let (mut lo, mut hi) = (lo, hi);
        let (mut x1, mut x2) = (hi - g * (hi - lo), lo + g * (hi - lo));
        let (mut f1, mut f2) = (f(x1), f(x2));
        let mut n = 2;
        while hi - lo > 2.0 * tol {
            if f1 > f2 {
                hi = x2;
                (x2, f2) = (x1, f1);
                x1 = hi - g * (hi - lo);
                f1 = f(x1);
            } else {
                lo = x1;
                (x1, f1) = (x2, f2);
                x2 = lo + g * (hi - lo);
                f2 = f(x2);
            }
            n += 1;
        }
        (0.5 * (lo + hi), n + 1)
    }

    /// Peaks shaped like a resonance curve (a Lorentzian, skewed, and one with a flat top),
    /// maximised over a 20-unit bracket to tol 0.0125 from its middle: the maximiser is found
    /// within 2·tol (Brent's guarantee), with at most as many evaluations as golden section
    /// takes to the same accuracy, and fewer on the smooth ones.
    #[test]
    fn brent_finds_resonance_like_peaks_within_its_tolerance() {
        let tol = 0.0125;
        // Peaks near 3517.3 (the skewed one a little above; the scan below finds each one).
        let peaks: [fn(f64) -> f64; 3] = [
            |p| 1.0 / (1.0 + ((p - 3517.3) / 3.0).powi(2)),
            |p| {
                let u = (p - 3517.3) / 3.0;
                (1.0 + 0.4 * u.tanh()) / (1.0 + u * u)
            },
            |p| 2.0 - ((p - 3517.3) / 4.0).powi(4),
        ];
        for (i, f) in peaks.iter().enumerate() {
            // The maximiser by a fine scan (1e-4 units), the reference.
            let truth = (0..=200_000)
                .map(|j| 3507.0 + 1e-4 * j as f64)
                .max_by(|a, b| f(*a).total_cmp(&f(*b)))
                .unwrap();
            let mut n = 0;
            let (x, fx) = brent_max(3507.0, 3527.0, 3517.0, tol, |p| {
                n += 1;
                Some(f(p))
            })
            .unwrap();
            let (xg, ng) = golden(3507.0, 3527.0, tol, f);
            assert!((x - truth).abs() <= 2.0 * tol, "peak {i}: {x} vs {truth}");
            assert!(
                (xg - truth).abs() <= 2.0 * tol,
                "golden {i}: {xg} vs {truth}"
            );
            assert_eq!(fx, f(x));
            assert!(n <= ng, "peak {i}: Brent {n} evaluations, golden {ng}");
            if i < 2 {
                assert!(n < ng, "peak {i}: Brent {n} evaluations, golden {ng}");
            }
        }
    }

    /// A failed evaluation ends the search with `None`; a peak at the bracket's end is found
    /// there.
    #[test]
    fn brent_stops_on_a_failed_evaluation_and_finds_an_end_maximum() {
        let mut calls = 0;
        let r = brent_max(0.0, 10.0, 5.0, 1e-3, |p| {
            calls += 1;
            (calls < 3).then_some(-(p - 2.0) * (p - 2.0))
        });
        assert!(r.is_none());
        assert_eq!(calls, 3);
        let (x, _) = brent_max(0.0, 10.0, 5.0, 1e-3, Some).unwrap();
        assert!(x >= 10.0 - 2e-3, "{x}");
    }
}
