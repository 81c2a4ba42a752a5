//! Accuracy by default: the harmonics `K` of an HB answer (MODEL.md E13–E16, E30) chosen so
//! that its truncation estimate ([`Hb::truncation_estimate`], the amplitude the dropped
//! harmonics `K+1..2K` would have, from the force harmonics the AFT already computes) is at or
//! below the request's `truncation_tolerance`.
//!
//! # The rule
//! Start at the request's `K` (the study's K = 8 by default: a request without the option is
//! answered exactly as before). While the estimate exceeds the tolerance, go up the ladder
//! [`next_harmonics`] (`K + max(4, K/2)`: 8, 12, 18, 27, 40, 60, 90, 128), each rung solved by
//! Newton from the previous rung's orbit resized with [`resize_coefficients`] (the new
//! harmonics start at zero; they are the small ones). The samples follow with
//! [`samples_for`]: never fewer than requested (the request's grid is what resolves the
//! defect's edges, E11), and at least `16·K` (the Jacobian and the estimate use the force
//! harmonics up to `2K`, so `N > 4K + 1` is the aliasing floor; the contact force is not
//! band-limited, so four times that floor keeps the folded-back energy of the
//! `N/2`-and-above harmonics out of the retained ones). At [`MAX_HARMONICS`] with the estimate
//! still above the tolerance a solve is a 422 ([`EngineError::Numerical`]) naming the estimate,
//! the tolerance and the bound.
//!
//! # Sweeps
//! The continuation (sweep.rs) runs at the request's `K`: its path, folds, jumps and period
//! switches are those of the study's discretisation. Each answered point whose estimate is above
//! the tolerance is then re-solved up the ladder at its own speed and period (a period-ν point
//! starts from its own `K`, harmonics of `Ω/ν`, with the samples of its level); its stability
//! is recomputed from the refined orbit (the monodromy of its AFT stiffness, as in the sweep).
//! Along the speed range the `K` adapts: a point starts one rung below the `K` its neighbour
//! needed (so `K` comes back down where the estimate allows), from the neighbour's orbit when
//! that rung matches, and a point whose base estimate is already within the tolerance keeps
//! the base `K`. A point that cannot reach the tolerance within [`MAX_HARMONICS`] is answered
//! with its best `K` and a `reason` saying so (a sweep does not abort mid-stream).

use super::error::{EngineError, Result};
use super::hb::{resize_coefficients, Hb, NewtonOptions};
use super::model::{Nondim, MAX_HARMONICS, MAX_SAMPLES};
use super::solve::{self, stability_from_monodromy, Guess, Method, Solution, SolveSpec};
use super::sweep::{self, SweepPoint, SweepSpec, SweepSummary};
use std::sync::atomic::AtomicBool;

/// The rung above `k` on the ladder: `k + max(4, k/2)`, capped at [`MAX_HARMONICS`]; `None`
/// at the cap.
pub fn next_harmonics(k: usize) -> Option<usize> {
    (k < MAX_HARMONICS).then(|| (k + (k / 2).max(4)).min(MAX_HARMONICS))
}

/// The samples for `k` harmonics when `requested` were asked for at the lowest rung: at least
/// the request's (the defect's resolution) and at least `16·k` rounded up to a power of two
/// (module doc), capped at [`MAX_SAMPLES`].
pub fn samples_for(k: usize, requested: usize) -> usize {
    requested.max((16 * k).next_power_of_two()).min(MAX_SAMPLES)
}

/// Solves `spec` (whose `options.truncation_tolerance` is `tol`) raising `K` until the
/// truncation estimate is at most `tol` (module doc). The answer's `harmonics` is the `K`
/// used; its `route` and `total_iterations` are those of the whole ladder (the first rung's
/// route: how the branch was reached).
pub fn solve_to_tolerance(
    spec: &SolveSpec,
    guess: Option<Guess<'_>>,
    tol: f64,
) -> Result<Solution> {
    if spec.method != Method::Hb || !spec.model.is_study_form() {
        return Err(EngineError::invalid(
            "truncation_tolerance",
            "applies to harmonic balance of a one-base model only (method hb; the rk, shooting and rk_fit answers carry no truncation estimate)",
        ));
    }
    let mut s = spec.clone();
    s.options.truncation_tolerance = None;
    s.stability = false;
    let requested_n = s.options.samples;
    let mut sol = solve::solve(&s, guess)?;
    let (route, mut total) = (sol.route, sol.total_iterations);
    loop {
        if !sol.converged {
            break;
        }
        let e = sol.truncation_estimate.unwrap_or(f64::INFINITY);
        if e <= tol {
            break;
        }
        let Some(k2) = next_harmonics(sol.harmonics) else {
            return Err(EngineError::Numerical(format!(
                "truncation_tolerance {tol:e} not reached: the truncation estimate is {e:.3e} at harmonics {} (the most allowed, MAX_HARMONICS = {MAX_HARMONICS}) with samples {}; raise truncation_tolerance",
                sol.harmonics, s.options.samples
            )));
        };
        s.options.harmonics = k2;
        s.options.samples = samples_for(k2, requested_n);
        let prev = sol;
        let g = Guess {
            coefficients: &prev.coefficients,
            harmonics: prev.harmonics,
            // The same speed: nothing to predict.
            slope: None,
        };
        sol = solve::solve(&s, Some(g))?;
        total += sol.total_iterations;
    }
    sol.route = route;
    sol.total_iterations = total;
    if spec.stability && sol.converged {
        sol.stability = solve::stability(&sol);
    }
    super::cancel::check()?;
    Ok(sol)
}

/// The last refined point of a sweep: where the next point starts its ladder.
struct Last {
    speed_rpm: f64,
    period: usize,
    k: usize,
    z: Vec<f64>,
}

/// Re-solves the points of a sweep up the ladder (module doc).
struct Refiner<'a> {
    spec: &'a SweepSpec,
    tol: f64,
    opts: NewtonOptions,
    /// One HB problem per (period, K), moved from speed to speed.
    problems: Vec<((usize, usize), Hb)>,
    last: Option<Last>,
    /// How far a neighbour's orbit is trusted as the start [rpm].
    reach: f64,
}

impl Refiner<'_> {
    fn problem(&mut self, nd: &Nondim, k: usize, n: usize) -> &mut Hb {
        let key = (nd.period, k);
        let i = match self.problems.iter().position(|(q, _)| *q == key) {
            Some(i) => i,
            None => {
                self.problems.push((key, Hb::new(nd, k, n)));
                self.problems.len() - 1
            }
        };
        let hb = &mut self.problems[i].1;
        hb.set_speed(nd);
        hb
    }

    fn refine(&mut self, pt: &mut SweepPoint) {
        if !pt.converged {
            return;
        }
        let e0 = pt.truncation_estimate.unwrap_or(f64::INFINITY);
        if e0 <= self.tol {
            self.last = None;
            return;
        }
        let (p, nu, base_k) = (pt.speed_rpm, pt.period, pt.harmonics);
        let o = &self.spec.options;
        // A period-ν level of the sweep has ν/ν₀ times the request's samples (period.rs
        // doubles K and N together).
        let base_n = (o.samples * nu / o.period.max(1)).min(MAX_SAMPLES);
        let nd = Nondim::new(&self.spec.model, p).with_period(nu);
        let first = match next_harmonics(base_k) {
            Some(k) => k,
            None => {
                pt.reason = Some(self.not_reached(e0, base_k, base_n));
                return;
            }
        };
        // One rung below the neighbour's K (never below the first rung): K comes back down
        // along the range where the estimate allows it.
        let near = self
            .last
            .as_ref()
            .filter(|l| l.period == nu && (l.speed_rpm - p).abs() <= self.reach);
        let mut k = match near {
            Some(l) if l.k > first => {
                let mut r = first;
                while let Some(n) = next_harmonics(r).filter(|&n| n < l.k) {
                    r = n;
                }
                r
            }
            _ => first,
        };
        let mut best: (usize, Vec<f64>, f64, usize, f64) = (
            base_k,
            pt.coefficients.clone(),
            e0,
            pt.iterations,
            pt.residual_norm,
        );
        let opts = self.opts;
        loop {
            let n = samples_for(k, base_n);
            let from_last = self
                .last
                .as_ref()
                .filter(|l| l.period == nu && l.k == k && (l.speed_rpm - p).abs() <= self.reach)
                .map(|l| l.z.clone());
            let resized = resize_coefficients(&best.1, best.0, k);
            let hb = self.problem(&nd, k, n);
            let mut out = hb.newton(from_last.as_deref().unwrap_or(&resized), &opts);
            if !out.converged() && from_last.is_some() {
                out = hb.newton(&resized, &opts);
            }
            if !out.converged() {
                pt.reason = Some(format!(
                    "truncation_tolerance {:e}: Newton at harmonics {k} stopped ({}); answered with harmonics {} (estimate {:.3e})",
                    self.tol,
                    out.termination.as_str(),
                    best.0,
                    best.2
                ));
                break;
            }
            let e = out
                .truncation_estimate
                .unwrap_or_else(|| hb.truncation_estimate(&out.z));
            best = (k, out.z, e, out.iterations, out.residual_norm);
            if e <= self.tol {
                break;
            }
            match next_harmonics(k) {
                Some(k2) => k = k2,
                None => {
                    pt.reason = Some(self.not_reached(e, k, n));
                    break;
                }
            }
        }
        let (k, z, e, its, rn) = best;
        if k == base_k {
            return;
        }
        let n = samples_for(k, base_n);
        let hb = self.problem(&nd, k, n);
        let st = stability_from_monodromy(&hb.monodromy(&z));
        let was_stable = pt.stability.as_ref().map(|s| s.stable);
        let now_stable = st.as_ref().map(|s| s.stable);
        if was_stable != now_stable {
            let note = format!(
                "at harmonics {k} the orbit is {} (at the sweep's harmonics {base_k}: {}); the branch, jumps and attractor are the continuation's",
                stable_word(now_stable),
                stable_word(was_stable)
            );
            pt.reason = Some(match pt.reason.take() {
                Some(r) => format!("{r}; {note}"),
                None => note,
            });
        }
        pt.instability = st.as_ref().and_then(sweep::classify);
        pt.stability = st;
        pt.harmonics = k;
        pt.coefficients = z.clone();
        pt.truncation_estimate = Some(e);
        pt.iterations = its;
        pt.residual_norm = rn;
        self.last = Some(Last {
            speed_rpm: p,
            period: nu,
            k,
            z,
        });
    }

    fn not_reached(&self, e: f64, k: usize, n: usize) -> String {
        format!(
            "truncation_tolerance {:e} not reached: the truncation estimate is {e:.3e} at harmonics {k} (the most allowed, MAX_HARMONICS = {MAX_HARMONICS}) with samples {n}",
            self.tol
        )
    }
}

fn stable_word(s: Option<bool>) -> &'static str {
    match s {
        Some(true) => "stable",
        Some(false) => "unstable",
        None => "of undetermined stability",
    }
}

/// The sweep of `spec` with `options.truncation_tolerance = Some(tol)`: the continuation at
/// the request's `K`, each point refined up the ladder before the observer sees it (module
/// doc).
pub fn sweep_to_tolerance(
    spec: &SweepSpec,
    tol: f64,
    observer: &mut dyn FnMut(&SweepPoint),
    cancel: &AtomicBool,
    threads: usize,
) -> Result<SweepSummary> {
    let mut base = spec.clone();
    base.options.truncation_tolerance = None;
    let mut r = Refiner {
        spec: &base,
        tol,
        opts: NewtonOptions {
            tolerance: spec.options.tolerance,
            max_iterations: spec.options.max_iterations,
        },
        problems: Vec::new(),
        last: None,
        reach: 2.5 * spec.step_rpm,
    };
    // `r` borrows `base` for the whole sweep; the continuation reads its own copy.
    let cont = base.clone();
    sweep::sweep_on(
        &cont,
        &mut |pt: &SweepPoint| {
            let mut q = pt.clone();
            r.refine(&mut q);
            observer(&q);
        },
        cancel,
        threads,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ladder_climbs_to_the_cap_and_stops() {
        let mut k = 8;
        let mut rungs = vec![k];
        while let Some(n) = next_harmonics(k) {
            assert!(n > k);
            k = n;
            rungs.push(k);
        }
        assert_eq!(rungs, [8, 12, 18, 27, 40, 60, 90, 128]);
        assert_eq!(next_harmonics(1), Some(5));
    }

    #[test]
    fn samples_keep_the_request_and_the_aliasing_margin() {
        assert_eq!(samples_for(8, 1024), 1024);
        assert_eq!(samples_for(60, 1024), 1024);
        assert_eq!(samples_for(90, 1024), 2048);
        assert_eq!(samples_for(128, 256), 2048);
        for k in 1..=MAX_HARMONICS {
            assert!(samples_for(k, 6) > 4 * k + 1);
        }
    }
}
