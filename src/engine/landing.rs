//! Where a sweep's jump lands (MODEL.md §8, E12 in time, E15–E16 for the polish): a child of
//! [`super`] (the sweep), for its `Cont`.
//!
//! Past a fold (or where the continuation stalled) the pass integrates E12 in time from the
//! last orbit's state, one VC period at a time, and polishes the transient into an HB orbit
//! by Newton ([`jump`]). The landing is the orbit of the first polish that converges close to
//! the transient onto a stable orbit; those polishes are tried every [`JUMP_CHUNK`] periods
//! and when the Poincaré section has settled ([`SETTLED_SECTION`]).
//!
//! # Early landing by extrapolation of the section
//! Once the transient is inside the basin of a stable orbit and close enough for its period
//! map to be linear, its section points `x_n` contract geometrically:
//! `Δ_{n+1} = M Δ_n` for the increments `Δ_n = x_n − x_{n−1}`, with `M` the orbit's
//! monodromy, and `x_n → x_∞ = x_n + (I − M)⁻¹ M Δ_n`. Every period, [`extrapolate`] fits `M`
//! by least squares to the last [`FIT_WINDOW`] increments (on the subspace they span) and
//! accepts the fit when it reproduces every one of them within [`FIT_RESIDUAL`] of its size
//! (the sequence *is* linear: no slow passage past the fold's ghost, which drifts with a
//! changing speed, and no nonlinear swing) and contracts (spectral radius ≤ [`FIT_RADIUS`]:
//! a period-2 or slower cycle is not extrapolated). The orbit is then polished from `x_∞`
//! (one period integrated from it for the samples, the same Newton and the same acceptance
//! test as the chunk polishes) and is the landing when, besides, the transient's deviations
//! from `x_∞` (or from HB's section point) follow that orbit's own monodromy over the window
//! ([`ORBIT_LINEAR`]): the transient is then in the orbit's linear neighbourhood, contracting
//! onto it, so every later chunk polish would converge to the same orbit (and no earlier one
//! landed: they are all still tried, at the same periods). The integration of the transient
//! itself is untouched (a separate integrator runs the extrapolated period), so when the
//! early polish does not land, everything after it is bit for bit what it was.
//!
//! Not tried: skipping the slow passage past the fold's ghost (the first 35–130 periods of
//! the healthy run-up's jumps, where the section drifts with a multiplier ~1.01–1.07). A
//! skipped transient is another trajectory, so its landing would need its own proof.

use super::{
    attractor, rk, stability_from_monodromy, state_at_zero, Cont, NewtonOptions, RkOptions,
};
use nalgebra::{DMatrix, Matrix4, Vector4};

/// Periods a jump's time integration may take to settle (the slowest multiplier ≈ 0.98 needs
/// ~700 periods from an O(1) distance to 1e-6; slow passage just past a fold takes longer).
pub(super) const JUMP_PERIODS: usize = 2500;

/// Periods of a jump's integration between its landing tests.
pub(super) const JUMP_CHUNK: usize = 100;

/// A jump's Poincaré section is settled when, over a whole chunk of [`JUMP_CHUNK`] periods, it
/// repeats with some period `p ≤` [`JUMP_SECTION_MAX_PERIOD`] within this [units of L, max
/// norm]: the jump's own stationarity test (`change ≤ 1e-6`) applied at lag `p`, and 100× below
/// the attractor classification tolerance ([`attractor::DEFAULT_TOLERANCE`]). An integration
/// settled there stays there: integrating on only adds periods of the same section, so when HB
/// Newton from it found no stable VC-periodic orbit, it never will.
pub(super) const SETTLED_SECTION: f64 = 1e-6;

/// Largest section period a jump's early stop looks for (the attractor classification's
/// `max_period`).
const JUMP_SECTION_MAX_PERIOD: usize = 16;

/// Periods between the tests of whether a jump's last [`JUMP_CHUNK`] section points have
/// settled ([`SETTLED_SECTION`]): the test is cheap (a lag search over 100 points), so it runs
/// more often than once a chunk and the integration stops within 10 periods of settling.
const JUMP_SETTLE_STRIDE: usize = 10;

/// Section increments the linear fit of [`extrapolate`] uses: 12 four-vectors, 48 equations
/// for the at most 16 entries of `M`, so a fit that reproduces them all is a real test of
/// linearity.
const FIT_WINDOW: usize = 12;

/// Largest residual of the fit, relative to the increment it predicts (max norm): the gate
/// for trying an early polish at all. The nonlinear part of the period map at a distance `d`
/// from the orbit is `O(d)` relative to the linear one, so this bounds the distance to the
/// linear regime; the RK period map's own noise (rtol 1e-8) keeps the fit from passing once
/// the increments fall below ~1e-6, where the chunk polish and its `change ≤ 1e-6` test take
/// over.
const FIT_RESIDUAL: f64 = 5e-2;

/// Largest spectral radius of the fitted `M`: the extrapolation `(I − M)⁻¹` amplifies the
/// fit's error by at most `1/(1 − 0.99) = 100`.
const FIT_RADIUS: f64 = 0.99;

/// An early polish lands only when the transient's deviations `e_j` from the extrapolated
/// limit `x_∞`, or from HB's own section point of the polished orbit, follow that orbit's
/// monodromy `M` (from HB, E16) over the fit's window: `‖e_{j+1} − M e_j‖ ≤ 0.05 ‖e_j‖` (max
/// norm). The transient then contracts by that
/// orbit's Floquet map (not only by some map fitted to it) onto a point whose period projects
/// onto the orbit (the polish's 5 % test), or onto the orbit itself: it is in the orbit's
/// linear neighbourhood, not passing by. Either point may pass where the other does not: HB's
/// section point is off the true orbit by HB's truncation error (~0.2 of the deviations at
/// 3629 rpm with the study's defect at K = 8), `x_∞` by the extrapolation's error (~0.07 of
/// them just past the healthy 1786 rpm fold, where HB's point passes).
const ORBIT_LINEAR: f64 = 0.05;

/// Newton iterations an early polish may take: it starts from a period that is, when it can
/// land, within ~1e-2 of the orbit, where Newton converges in 3–5; one that has not
/// converged by then would not land (and a failing one costs up to 50 iterations, ~16 periods
/// of RK). Newton's iterates do not depend on the cap, so a polish that converges within it
/// is the uncapped one.
const EARLY_NEWTON: usize = 10;

/// Periods to wait after an early polish that did not land, doubling after each up to
/// [`EARLY_BACKOFF_MAX`]: the fit passes again soon, but the polish costs a period, a Newton
/// solve and a monodromy (~3 healthy periods of RK; a defective period costs 20× a healthy
/// one, the polish about the same, so there it is cheaper still).
const EARLY_BACKOFF: usize = 8;

/// Longest wait between early polishes: a slow approach (multiplier 0.98) shrinks by only
/// half over 32 periods, so the landing is found at most ~32 periods late.
const EARLY_BACKOFF_MAX: usize = 32;

/// Why a jump found no stable VC-periodic orbit to land on.
pub(super) struct NoLanding {
    /// The state the integration reached (`None` if it failed).
    pub(super) state: Option<[f64; 4]>,
    /// VC periods integrated.
    pub(super) periods: usize,
    /// `Some(p)` when the integration stopped early on a section of period `p` settled within
    /// [`SETTLED_SECTION`]; `None` after [`JUMP_PERIODS`] periods or a failure.
    pub(super) settled: Option<usize>,
}

#[cfg(test)]
thread_local! {
    /// Test switch: `false` runs the jump without its early landings (the reference).
    static EARLY: std::cell::Cell<bool> = const { std::cell::Cell::new(true) };
}

fn early_enabled() -> bool {
    #[cfg(test)]
    {
        EARLY.with(|e| e.get())
    }
    #[cfg(not(test))]
    {
        true
    }
}

/// The limit `x_∞` of the section sequence `section` when its last [`FIT_WINDOW`] increments
/// follow one contracting linear map (module doc), else `None`. Also returns the fit's
/// largest relative residual and spectral radius.
pub(super) fn extrapolate(section: &[[f64; 4]]) -> (Option<[f64; 4]>, f64, f64) {
    let n = section.len();
    if n < FIT_WINDOW + 2 {
        return (None, f64::NAN, f64::NAN);
    }
    let d =
        |i: usize| -> Vector4<f64> { Vector4::from_fn(|r, _| section[i][r] - section[i - 1][r]) };
    // Columns: X = [Δ_{n−W} … Δ_{n−1}], Y = [Δ_{n−W+1} … Δ_n] (indices into `section`).
    let last = n - 1;
    let mut x = DMatrix::zeros(4, FIT_WINDOW);
    let mut y = DMatrix::zeros(4, FIT_WINDOW);
    for j in 0..FIT_WINDOW {
        let i = last - FIT_WINDOW + j;
        x.set_column(j, &d(i));
        y.set_column(j, &d(i + 1));
    }
    let svd = x.clone().svd(true, true);
    let smax = svd.singular_values.max();
    if !(smax.is_finite() && smax > 0.0) {
        return (None, f64::NAN, f64::NAN);
    }
    let Ok(pinv) = svd.pseudo_inverse(1e-9 * smax) else {
        return (None, f64::NAN, f64::NAN);
    };
    let m_dyn = &y * pinv;
    let m = Matrix4::from_fn(|r, c| m_dyn[(r, c)]);
    let mut worst = 0.0f64;
    for j in 0..FIT_WINDOW {
        let xj = Vector4::from_fn(|r, _| x[(r, j)]);
        let yj = Vector4::from_fn(|r, _| y[(r, j)]);
        let scale = yj.amax().max(xj.amax() * 1e-3);
        worst = worst.max((yj - m * xj).amax() / scale);
    }
    let radius = rk::floquet_multipliers(&m)
        .and_then(|ev| ev.first().map(|c| c.norm()))
        .unwrap_or(f64::INFINITY);
    if !(worst <= FIT_RESIDUAL && radius <= FIT_RADIUS) {
        return (None, worst, radius);
    }
    let dn = d(last);
    let Some(step) = (Matrix4::identity() - m).lu().solve(&(m * dn)) else {
        return (None, worst, radius);
    };
    let xs = section[last];
    let lim = [
        xs[0] + step[0],
        xs[1] + step[1],
        xs[2] + step[2],
        xs[3] + step[3],
    ];
    if lim.iter().any(|v| !v.is_finite()) {
        return (None, worst, radius);
    }
    (Some(lim), worst, radius)
}

/// How a polish went.
enum Polish {
    /// A stable orbit close to the transient (the landing).
    Landed(Vec<f64>),
    /// No landing from here.
    Rejected,
    /// The probe period's integration failed.
    Failed,
}

/// Polishes the period from state `from` (integrated by `it`) into an HB orbit at `p`:
/// accepted when Newton converges close to the period's projection (`dist ≤ 5 %` of its
/// largest coefficient, or the transient has stopped moving, `change ≤ 1e-6`) onto a stable
/// orbit, and, with `early = Some((w, x))` (an early polish from the extrapolated limit `x`),
/// the transient's last section points `w` contract onto `x` with that orbit's own
/// linearisation ([`follows_linearisation`]).
fn polish(
    c: &mut Cont<'_>,
    it: &mut rk::Integrator,
    from: [f64; 4],
    p: f64,
    change: f64,
    early: Option<(&[[f64; 4]], [f64; 4])>,
) -> Polish {
    let k = c.k;
    let n_out = (4 * k + 2).max(256);
    let mut probe = [0.0; 20];
    probe[..4].copy_from_slice(&from);
    let Some(samples) = it.period(&mut probe, 4, Some(n_out)) else {
        return Polish::Failed;
    };
    let xs: Vec<f64> = samples.iter().map(|q| q[0]).collect();
    let ys: Vec<f64> = samples.iter().map(|q| q[1]).collect();
    let mut proj = super::super::hb::project(&xs, k);
    proj.extend(super::super::hb::project(&ys, k));
    let o = if early.is_some() {
        c.at(p);
        let opts = NewtonOptions {
            max_iterations: c.opts.max_iterations.min(EARLY_NEWTON),
            ..c.opts
        };
        c.hb.newton(&proj, &opts)
    } else {
        c.fixed(p, &proj)
    };
    if !o.converged() {
        return Polish::Rejected;
    }
    let dist =
        o.z.iter()
            .zip(&proj)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    let size = proj.iter().fold(1.0f64, |m, v| m.max(v.abs()));
    if !(dist <= 0.05 * size || change <= 1e-6) {
        return Polish::Rejected;
    }
    let landed = match early {
        None => c.is_stable(&o.z, p),
        Some((w, x)) => {
            c.at(p);
            let m = c.hb.monodromy(&o.z);
            let stable = stability_from_monodromy(&m).is_some_and(|s| s.stable);
            // Contracting onto the extrapolated limit or onto HB's own section point.
            let onto = |x| follows_linearisation(w, x, &m) <= ORBIT_LINEAR;
            stable && (onto(x) || onto(state_at_zero(&o.z, k)))
        }
    };
    if landed {
        Polish::Landed(o.z)
    } else {
        Polish::Rejected
    }
}

/// How far the section points `w` are from contracting onto `xs` by the monodromy `m`: the
/// largest `‖e_{j+1} − M e_j‖∞ / ‖e_j‖∞` over the deviations `e_j = w_j − xs`, or infinity
/// when the deviations do not shrink over the window.
fn follows_linearisation(w: &[[f64; 4]], xs: [f64; 4], m: &Matrix4<f64>) -> f64 {
    let e: Vec<Vector4<f64>> = w
        .iter()
        .map(|q| Vector4::from_fn(|r, _| q[r] - xs[r]))
        .collect();
    let (first, last) = (e[0].amax(), e[e.len() - 1].amax());
    if last.partial_cmp(&first) != Some(std::cmp::Ordering::Less) {
        return f64::INFINITY;
    }
    e.windows(2).fold(0.0f64, |worst, pair| {
        let scale = pair[0].amax();
        if scale > 0.0 {
            worst.max((pair[1] - m * pair[0]).amax() / scale)
        } else {
            f64::INFINITY
        }
    })
}

/// Integrates E12 at `p` from the orbit `z` (the state at the fold) until the period map
/// settles, then polishes the landing orbit by HB Newton. Returns it and the periods used, or
/// why there is none: the state the integration reached (`None` if it failed) when it found no
/// stable orbit within [`JUMP_PERIODS`] periods, or as soon as its section settled on a period-p
/// cycle ([`SETTLED_SECTION`]) that Newton does not turn into one.
///
/// Newton is tried from the projection of the transient's last period every [`JUMP_CHUNK`]
/// periods, and whenever the section is found settled (tested every [`JUMP_SETTLE_STRIDE`]
/// periods over the last [`JUMP_CHUNK`] points; when that Newton does not land either, the
/// jump ends there); in between, from the section's extrapolated limit when the transient
/// contracts linearly onto it (module doc). Tried earlier within a chunk from the transient's
/// own state with the same acceptance test, Newton can land on a stable orbit the transient is
/// only passing: just past the defective run-up's 1808 rpm fold it lands on the stable
/// period-1 orbit after 70 periods, while the full integration goes on to the period-4 section
/// the points up to 1820 rpm show.
pub(super) fn jump(
    c: &mut Cont<'_>,
    z: &[f64],
    p: f64,
) -> std::result::Result<(Vec<f64>, usize), NoLanding> {
    let nd = c.nd(p);
    let k = c.k;
    let opts = RkOptions {
        rtol: 1e-8,
        atol: 1e-10,
    };
    let mut it = rk::Integrator::new(&nd, opts);
    let mut y = [0.0; 20];
    y[..4].copy_from_slice(&state_at_zero(z, k));
    let failed = |periods| NoLanding {
        state: None,
        periods,
        settled: None,
    };
    let early = early_enabled();
    let mut next_early = FIT_WINDOW + 2;
    let mut backoff = EARLY_BACKOFF;
    // Every section point of the transient (at most JUMP_PERIODS of 4 numbers).
    let mut section: Vec<[f64; 4]> = Vec::with_capacity(JUMP_CHUNK);
    for periods in 1..=JUMP_PERIODS {
        let prev = y;
        it.period(&mut y, 4, None).ok_or(failed(periods - 1))?;
        let change = (0..4).fold(0.0f64, |m, i| m.max((y[i] - prev[i]).abs()));
        section.push([y[0], y[1], y[2], y[3]]);
        let settled = if periods >= JUMP_CHUNK && periods.is_multiple_of(JUMP_SETTLE_STRIDE) {
            attractor::period_defect(
                &section[periods - JUMP_CHUNK..],
                JUMP_SECTION_MAX_PERIOD,
                SETTLED_SECTION,
            )
            .0
        } else {
            None
        };
        let chunk = periods.is_multiple_of(JUMP_CHUNK);
        if early && !chunk && settled.is_none() && periods >= next_early {
            if let (Some(lim), ..) = extrapolate(&section) {
                // A separate integrator for the extrapolated period: the transient's own
                // (its step size) stays as it was.
                let mut side = rk::Integrator::new(&nd, opts);
                let w = &section[section.len() - FIT_WINDOW - 1..];
                match polish(c, &mut side, lim, p, change, Some((w, lim))) {
                    Polish::Landed(z) => return Ok((z, periods)),
                    Polish::Rejected | Polish::Failed => {
                        next_early = periods + backoff;
                        backoff = (2 * backoff).min(EARLY_BACKOFF_MAX);
                    }
                }
            }
        }
        if !(chunk || settled.is_some()) {
            continue;
        }
        // Try to polish the transient's last period into an HB orbit. Accept it when Newton
        // converges close to where the transient is and the orbit is stable — the transient
        // is then inside its basin and would only creep closer.
        match polish(c, &mut it, [y[0], y[1], y[2], y[3]], p, change, None) {
            Polish::Landed(z) => return Ok((z, periods)),
            Polish::Failed => return Err(failed(periods)),
            Polish::Rejected => {}
        }
        if settled.is_some() {
            return Err(NoLanding {
                state: Some([y[0], y[1], y[2], y[3]]),
                periods,
                settled,
            });
        }
    }
    // The transient did not settle on a stable VC-periodic orbit (quasi-periodic,
    // subharmonic or chaotic response): there is no periodic branch to land on here. The
    // state reached is where the attractor characterisation goes on from.
    Err(NoLanding {
        state: Some([y[0], y[1], y[2], y[3]]),
        periods: JUMP_PERIODS,
        settled: None,
    })
}

#[cfg(test)]
mod tests {
    use super::super::{sweep, Direction, SweepPoint, SweepSpec};
    use super::*;
    use crate::engine::model::{Model, SolverOptions};
    use std::sync::atomic::AtomicBool;

    /// A contraction with a complex pair `0.95 e^{±0.3i}` and the real multipliers 0.9 and
    /// 0.5, in a skewed basis, and its fixed point.
    fn affine() -> (Matrix4<f64>, Vector4<f64>) {
        let (a, b) = (0.95 * 0.3f64.cos(), 0.95 * 0.3f64.sin());
        let d = Matrix4::new(
            a, -b, 0.0, 0.0, //
            b, a, 0.0, 0.0, //
            0.0, 0.0, 0.9, 0.0, //
            0.0, 0.0, 0.0, 0.5,
        );
        let t = Matrix4::new(
            1.0, 0.3, -0.2, 0.1, //
            0.0, 1.0, 0.4, -0.3, //
            0.2, 0.0, 1.0, 0.5, //
            -0.1, 0.2, 0.0, 1.0,
        );
        let m = t * d * t.try_inverse().unwrap();
        (m, Vector4::new(0.3, -1.2, 0.7, 2.0))
    }

    fn orbit_of(
        map: impl Fn(Vector4<f64>) -> Vector4<f64>,
        x0: Vector4<f64>,
        n: usize,
    ) -> Vec<[f64; 4]> {
        let mut x = x0;
        (0..n)
            .map(|_| {
                x = map(x);
                [x[0], x[1], x[2], x[3]]
            })
            .collect()
    }

    #[test]
    fn extrapolation_finds_the_limit_of_a_linear_contraction() {
        let (m, xs) = affine();
        let pts = orbit_of(
            |x| xs + m * (x - xs),
            xs + Vector4::new(0.5, 0.2, -0.4, 0.3),
            30,
        );
        let (lim, fit, radius) = extrapolate(&pts);
        let lim = lim.expect("an exactly affine contraction is extrapolated");
        // The data are affine to rounding (~1e-16 of the increments ≥ 1e-2): the fit's
        // residual and the limit's error are rounding amplified by (I − M)⁻¹ (≤ 20×) and the
        // pseudo-inverse's conditioning; 1e-10 leaves four orders for that.
        assert!(fit < 1e-10, "{fit}");
        assert!((radius - 0.95).abs() < 1e-8, "{radius}");
        for i in 0..4 {
            assert!((lim[i] - xs[i]).abs() < 1e-10, "{lim:?} vs {xs:?}");
        }
        // The section points themselves are still ~0.95^30 ≈ 0.2 of the start away.
        assert!((pts[29][0] - xs[0]).abs() > 1e-2);
        // The orbit's own linearisation describes them; another does not.
        let w = &pts[pts.len() - FIT_WINDOW - 1..];
        let x = [xs[0], xs[1], xs[2], xs[3]];
        assert!(follows_linearisation(w, x, &m) < 1e-10);
        assert!(follows_linearisation(w, x, &(m * 0.8)) > ORBIT_LINEAR);
    }

    #[test]
    fn extrapolation_refuses_cycles_drifts_and_nonlinear_sequences() {
        // A period-2 cycle of the section: increments alternate, the fitted map is −I.
        let cycle: Vec<[f64; 4]> = (0..30)
            .map(|i| {
                if i % 2 == 0 {
                    [1.0, 0.0, 0.5, 0.0]
                } else {
                    [0.0, 1.0, 0.0, -0.5]
                }
            })
            .collect();
        assert!(extrapolate(&cycle).0.is_none());
        // The slow passage past a fold's ghost: the drift speeds up (multiplier > 1).
        let ghost = orbit_of(
            |x| Vector4::new(x[0] + 0.01 + 0.5 * x[0] * x[0], 0.5 * x[1], x[2], x[3]),
            Vector4::new(-0.1, 0.1, 0.0, 0.0),
            30,
        );
        let (lim, _, radius) = extrapolate(&ghost);
        assert!(lim.is_none() && radius > FIT_RADIUS, "{radius}");
        // A contraction far from its linear regime: the ratio of successive increments runs
        // from ~0.7 to ~0.9 over the window, so no single map reproduces them within 5 %.
        let nonlinear = orbit_of(
            |x| Vector4::new(0.9 * x[0] - 3.0 * x[0] * x[0], 0.0, 0.0, 0.0),
            Vector4::new(0.03, 0.0, 0.0, 0.0),
            14,
        );
        let (lim, fit, _) = extrapolate(&nonlinear);
        assert!(lim.is_none() && fit > FIT_RESIDUAL, "{fit}");
    }

    fn run(from: f64, to: f64, early: bool) -> (Vec<SweepPoint>, super::super::SweepSummary) {
        EARLY.with(|e| e.set(early));
        let spec = SweepSpec {
            model: Model::default(),
            options: SolverOptions::default(),
            from_rpm: from,
            to_rpm: to,
            step_rpm: 10.0,
            direction: Direction::Up,
        };
        let mut pts = Vec::new();
        let s = sweep(
            &spec,
            &mut |p: &SweepPoint| pts.push(p.clone()),
            &AtomicBool::new(false),
        )
        .unwrap();
        EARLY.with(|e| e.set(true));
        (pts, s)
    }

    /// The early landing is the one the full transient reaches: the healthy run-up's jumps
    /// past the 1786 and 4630 rpm folds (the first and the longest of its three; sweeps from
    /// 1700 and 4600 rpm) land, with and without the early polishes, on the same orbit, and
    /// every point after them is the same; the early ones integrate no more periods, and
    /// fewer in all (past 1786 rpm 58 against 100; past 4630 rpm from this start the early
    /// polishes do not land before the chunk polish at 200).
    #[test]
    fn early_landing_is_the_full_transients_landing() {
        let (mut early, mut reference) = (0, 0);
        for (from, to) in [(1700.0, 1800.0), (4600.0, 4660.0)] {
            let (pe, se) = run(from, to, true);
            let (pr, sr) = run(from, to, false);
            assert_eq!(se.jumps.len(), 1, "{from}–{to}: {:?}", se.jumps);
            assert_eq!(sr.jumps.len(), 1, "{from}–{to}: {:?}", sr.jumps);
            let (je, jr) = (&se.jumps[0], &sr.jumps[0]);
            println!("{from}–{to}: early {je:?}\nreference {jr:?}");
            // The path up to the fold is untouched: the same fold and jump speeds, bit for bit.
            assert_eq!((je.from_rpm, je.to_rpm), (jr.from_rpm, jr.to_rpm));
            assert_eq!(se.folds, sr.folds);
            early += je.periods_integrated;
            reference += jr.periods_integrated;
            assert!(
                je.periods_integrated <= jr.periods_integrated,
                "{} vs {}",
                je.periods_integrated,
                jr.periods_integrated
            );
            // Both landings are Newton solutions of the same orbit from different starts,
            // each to the Newton tolerance (1e-10 of the residual scale; the orbits' own
            // coefficients then agree to ~1e-12). The points after the jump are Newton
            // solutions from paths continued from either landing: 1e-8 is the brief's bound
            // on any coefficient and still 1e-6 of the jump's amplitude change.
            assert!((je.amplitude_after - jr.amplitude_after).abs() < 1e-8);
            assert_eq!(pe.len(), pr.len());
            for (a, b) in pe.iter().zip(&pr) {
                assert_eq!(
                    (a.speed_rpm, a.branch, a.converged),
                    (b.speed_rpm, b.branch, b.converged)
                );
                assert_eq!(
                    a.stability.as_ref().map(|s| s.stable),
                    b.stability.as_ref().map(|s| s.stable)
                );
                let d = a
                    .coefficients
                    .iter()
                    .zip(&b.coefficients)
                    .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
                assert!(d < 1e-8, "{} rpm: {d}", a.speed_rpm);
            }
        }
        assert!(early < reference, "{early} vs {reference}");
    }
}
