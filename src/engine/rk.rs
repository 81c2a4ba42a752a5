//! Time integration of E12, the reference for HB (MODEL.md §6): an adaptive Dormand–Prince 5(4)
//! integrator whose step grid is split at the known times a ball enters or leaves the defect
//! (the force is discontinuous in time there, continuous in the state everywhere else, so no
//! saltation is needed). On it:
//! - [`steady_state_brute_force`]: the transient from rest at the static equilibrium until the
//!   once-per-period (Poincaré) map is stationary;
//! - [`shooting`]: Newton on the period map, with the monodromy from the variational equations;
//! - [`monodromy`]: the monodromy matrix along an orbit, whose eigenvalues are the Floquet
//!   multipliers;
//! - [`orbit_samples`] and the projection of one period onto the harmonics.
//!
//! The general excitation of MODEL.md §11 (unbalance E24, inner-race and ball defects E25–E26,
//! several defects) is no longer periodic in one VC period: the integrator then keeps the
//! absolute time, and splits each period's step grid at the edge times the excitation gives in
//! closed form (excitation.rs). Its "period" is still one VC period `2π` of `s`, so the period
//! map is the once-per-VC-period section. The study's form keeps its own path: the same edges,
//! masks and numbers as always.
//!
//! A step takes the cage angle's `sin_cos` once, at its start; its stages, a fraction of the
//! step later, rotate it by their small angle ([`PointForce::cage_after`], within ~2 ulp of
//! `sin_cos`). That was the integration's largest single cost after the contact forces:
//! libm's `sin_cos` at every right-hand side, ~17 % of a characterisation's time.

use super::contact::{defect_edges, CageAngle, PointForce};
use super::excitation::Excitation;
use super::hb::project;
use super::model::Nondim;
use nalgebra::{Matrix4, Vector4};
use std::f64::consts::PI;

mod dop853;

const TAU: f64 = 2.0 * PI;
const MAXD: usize = 20;

/// Integrator tolerances.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RkOptions {
    /// Relative tolerance per step.
    pub rtol: f64,
    /// Absolute tolerance per step (in units of `L`).
    pub atol: f64,
}

impl Default for RkOptions {
    fn default() -> Self {
        RkOptions {
            rtol: 1e-10,
            atol: 1e-12,
        }
    }
}

/// The ODE E12 (with optional variational equations) on the defect-split grid. `Clone` keeps
/// everything, the step size too, so a clone continues bit-identically to the original.
#[derive(Clone)]
pub struct Integrator {
    nd: Nondim,
    pf: PointForce,
    edges: Vec<f64>,
    masks: Vec<u64>,
    opts: RkOptions,
    h: f64,
    /// The step size of [`Integrator::period_state`] (DOP853), kept apart from DOP5's.
    h8: f64,
    /// Right-hand-side evaluations so far.
    pub evaluations: u64,
    /// A DOP5 segment stops (fails) once [`Integrator::evaluations`] exceeds this, checked at
    /// its start and every 256 steps ([`Integrator::with_budget`]; unbounded by default).
    budget: u64,
    /// The general excitation (`None` for the study's form).
    general: Option<Excitation>,
    /// VC periods integrated so far (the absolute time of the next period is `2π·periods`).
    periods: u64,
    /// The general path's per-ball reductions in the current segment.
    red: Vec<f64>,
    /// The absolute time of the current period's start.
    t0: f64,
}

// Dormand–Prince 5(4) tableau.
const C: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

impl Integrator {
    /// The integrator for `nd`.
    pub fn new(nd: &Nondim, opts: RkOptions) -> Integrator {
        let (edges, masks) = defect_edges(nd);
        Integrator {
            nd: *nd,
            pf: PointForce::new(nd),
            edges,
            masks,
            opts,
            h: 1e-2,
            h8: 1e-2,
            evaluations: 0,
            budget: u64::MAX,
            general: nd.excitation.general.then_some(nd.excitation),
            periods: 0,
            red: vec![0.0; nd.balls],
            t0: 0.0,
        }
    }

    /// The integrator with a budget of `evaluations` right-hand sides: past it (checked at each
    /// segment's start and every 256 steps, as the cancel flag is) a period fails, so a
    /// caller's cost is bounded whatever the model's stiffness makes a period cost.
    pub fn with_budget(mut self, evaluations: u64) -> Integrator {
        self.budget = evaluations;
        self
    }

    /// The orbit the next period from the state `y` traces, sampled at `max(4k + 2, 256)`
    /// points and projected onto `k` harmonics, `y` itself left where it is: the HB start a
    /// transient offers (the sweep's jumps, the cold start's landing). `None` when the period
    /// fails.
    pub fn next_period_coefficients(&mut self, y: &[f64; MAXD], k: usize) -> Option<Vec<f64>> {
        let mut probe = *y;
        let samples = self.period(&mut probe, 4, Some((4 * k + 2).max(256)))?;
        Some(project_orbit(&samples, k))
    }

    /// The absolute time `s = Ωt` of the start of the next period (`2π` × periods done). Only
    /// the general excitation depends on it; the study's form is periodic in one period.
    pub fn time(&self) -> f64 {
        TAU * self.periods as f64
    }

    /// Sets the number of periods done, i.e. the absolute time `2π·periods` of the next period.
    pub fn set_periods(&mut self, periods: u64) {
        self.periods = periods;
    }

    /// The cage angle at time `s`, for [`Integrator::rhs`] ([`PointForce::cage`]); the general
    /// excitation reads the time itself, so it gets a placeholder.
    fn cage(&self, s: f64) -> CageAngle {
        match self.general {
            None => self.pf.cage(s),
            Some(_) => CageAngle { sin: 0.0, cos: 1.0 },
        }
    }

    /// The cage angle a time `ds` after the step's start `s`, where it is `base`: rotated from
    /// it ([`PointForce::cage_after`]; ~2 ulp from [`Integrator::cage`] at `s + ds`), or
    /// computed afresh where `ds` is too large a rotation for the series.
    fn cage_after(&self, base: CageAngle, s: f64, ds: f64) -> CageAngle {
        match self.general {
            None => self
                .pf
                .cage_after(base, ds)
                .unwrap_or_else(|| self.pf.cage(s + ds)),
            Some(_) => base,
        }
    }

    /// E12 (and with `dim > 4` its variational equations) at time `s`, where the cage angle is
    /// `cage` ([`Integrator::cage`], [`Integrator::cage_after`]).
    fn rhs(
        &mut self,
        s: f64,
        cage: CageAngle,
        y: &[f64; MAXD],
        dim: usize,
        mask: u64,
        dy: &mut [f64; MAXD],
    ) {
        self.evaluations += 1;
        let var = dim > 4;
        let (o, (ux, uy)) = match &self.general {
            None => (self.pf.eval_at(cage, y[0], y[1], mask, var), (0.0, 0.0)),
            Some(ex) => {
                let t = self.t0 + s;
                let o = ex.contact(t, y[0], y[1], &self.red, self.nd.gap, self.nd.kappa, var);
                (o, ex.unbalance_force(t))
            }
        };
        let (z, kb) = (self.nd.zeta, self.nd.kbar);
        dy[0] = y[2];
        dy[1] = y[3];
        dy[2] = -z * y[2] - o.fx - kb * y[0] + ux;
        dy[3] = -z * y[3] - o.fy - self.nd.load + uy;
        if var {
            // Φ' = A Φ, Φ column-major in y[4..20].
            for c in 0..4 {
                let p = &y[4 + 4 * c..8 + 4 * c];
                let (px, py, pvx, pvy) = (p[0], p[1], p[2], p[3]);
                dy[4 + 4 * c] = pvx;
                dy[5 + 4 * c] = pvy;
                dy[6 + 4 * c] = -(o.kxx + kb) * px - o.kxy * py - z * pvx;
                dy[7 + 4 * c] = -o.kxy * px - o.kyy * py - z * pvy;
            }
        }
    }

    /// Whether a segment's step loop must stop at its `guard`-th step: past 2 000 000 steps,
    /// or, checked every 256 steps, a raised cancel flag or the evaluation budget spent
    /// ([`Integrator::with_budget`]). Both pairs' segments use it.
    fn steps_end(&self, guard: u32) -> bool {
        guard > 2_000_000
            || (guard.is_multiple_of(256)
                && (super::cancel::requested() || self.evaluations > self.budget))
    }

    /// Integrates from `s0` to `s1` (both inside one defect segment with `mask`).
    fn segment(&mut self, y: &mut [f64; MAXD], dim: usize, s0: f64, s1: f64, mask: u64) -> bool {
        // The state alone gets its own copy with the loops' length known (the same operations
        // in the same order, unrolled).
        if dim == 4 {
            self.segment_dim::<4>(y, dim, s0, s1, mask)
        } else {
            self.segment_dim::<0>(y, dim, s0, s1, mask)
        }
    }

    /// [`Integrator::segment`] for dimension `D` (`0`: the run-time `dim`).
    fn segment_dim<const D: usize>(
        &mut self,
        y: &mut [f64; MAXD],
        dim: usize,
        s0: f64,
        s1: f64,
        mask: u64,
    ) -> bool {
        let dim = if D == 0 { dim } else { D };
        let mut s = s0;
        let mut k = [[0.0; MAXD]; 7];
        let mut tmp = [0.0; MAXD];
        let mut need_k1 = true;
        if self.evaluations > self.budget {
            return false;
        }
        // The cage angle at the step's start: one `sin_cos` a step, its stages rotated from it.
        let mut base = self.cage(s);
        let mut guard = 0u32;
        while s < s1 {
            guard += 1;
            if self.steps_end(guard) {
                return false;
            }
            let last = self.h >= s1 - s;
            let h = if last { s1 - s } else { self.h };
            if need_k1 {
                let (k0, _) = k.split_at_mut(1);
                self.rhs(s, base, y, dim, mask, &mut k0[0]);
                need_k1 = false;
            }
            let mut at = base;
            for st in 1..7 {
                for i in 0..dim {
                    let mut acc = y[i];
                    for (p, a) in A[st].iter().enumerate().take(st) {
                        acc += h * a * k[p][i];
                    }
                    tmp[i] = acc;
                }
                // Stages 6 and 7 share C = 1 and so the angle.
                if C[st] != C[st - 1] {
                    at = self.cage_after(base, s, C[st] * h);
                }
                // Straight into the stage's row (no temporary and copy: rhs writes every
                // component it computes, and only the first `dim` are read).
                let (_, rest) = k.split_at_mut(st);
                self.rhs(s + C[st] * h, at, &tmp, dim, mask, &mut rest[0]);
            }
            // tmp now holds the 5th-order solution (stage 7 is evaluated at it: FSAL).
            let mut err = 0.0;
            for i in 0..dim {
                let mut e = 0.0;
                for (p, ep) in E.iter().enumerate() {
                    e += ep * k[p][i];
                }
                let sc = self.opts.atol + self.opts.rtol * y[i].abs().max(tmp[i].abs());
                let q = h * e / sc;
                err += q * q;
            }
            let err = (err / dim as f64).sqrt();
            if !err.is_finite() {
                self.h = (0.1 * h).max(1e-12);
                if h <= 1e-12 {
                    return false;
                }
                continue;
            }
            // Below 1.88e-4, 0.9·err^(−1/5) > 5.005: the clamp's 5 by a margin far above
            // powf's error, so the same factor without the power.
            let fac = if err < 1.88e-4 {
                5.0
            } else {
                (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
            };
            if err <= 1.0 {
                s = if last { s1 } else { s + h };
                if !last {
                    base = self.cage(s);
                }
                y[..dim].copy_from_slice(&tmp[..dim]);
                let (first, rest) = k.split_at_mut(1);
                first[0][..dim].copy_from_slice(&rest[5][..dim]);
                if !last || fac < 1.0 {
                    self.h = h * fac;
                }
            } else {
                self.h = h * fac.min(1.0);
                if self.h < 1e-12 {
                    return false;
                }
            }
        }
        true
    }

    /// One period `s ∈ [0, 2π)` from state `y` (4 or 20 components). With `outputs = Some(n)`,
    /// also returns `(X, Y)` at `s = 2πi/n`, `i = 0..n`.
    pub fn period(
        &mut self,
        y: &mut [f64; MAXD],
        dim: usize,
        outputs: Option<usize>,
    ) -> Option<Vec<[f64; 2]>> {
        let times: Vec<f64> = match outputs {
            Some(n) => (0..n).map(|i| TAU * i as f64 / n as f64).collect(),
            None => Vec::new(),
        };
        self.period_at(y, dim, &times)
    }

    /// One period from state `y`, returning `(X, Y)` at each of the sorted local times
    /// `times ⊂ [0, 2π)`; the step grid is split at the defect edges and at those times.
    pub fn period_at(
        &mut self,
        y: &mut [f64; MAXD],
        dim: usize,
        times: &[f64],
    ) -> Option<Vec<[f64; 2]>> {
        if self.general.is_some() {
            return self.general_period_at(y, dim, times);
        }
        self.periods += 1;
        let mut samples = Vec::with_capacity(times.len());
        let mut bps: Vec<(f64, u64, bool)> = Vec::with_capacity(self.edges.len() + times.len());
        for (w, &m) in self.edges.windows(2).zip(&self.masks) {
            bps.push((w[0], m, false));
        }
        for &t in times {
            let seg = self.edges.partition_point(|&e| e <= t).saturating_sub(1);
            bps.push((t, self.masks[seg.min(self.masks.len() - 1)], true));
        }
        // Output points sort before an edge at the same time (both see the same state).
        bps.sort_by(|a, b| a.0.total_cmp(&b.0).then(b.2.cmp(&a.2)));
        for i in 0..bps.len() {
            let (s0, mask, out) = bps[i];
            if out {
                samples.push([y[0], y[1]]);
            }
            let s1 = if i + 1 < bps.len() { bps[i + 1].0 } else { TAU };
            if s1 > s0 && !self.segment(y, dim, s0, s1, mask) {
                return None;
            }
        }
        if y[..dim].iter().any(|v| !v.is_finite()) {
            return None;
        }
        Some(samples)
    }

    /// [`Integrator::period_at`] for the general excitation: the period `[t0, t0 + 2π)` of
    /// absolute time, split at the excitation's edges in it and at the output times.
    fn general_period_at(
        &mut self,
        y: &mut [f64; MAXD],
        dim: usize,
        times: &[f64],
    ) -> Option<Vec<[f64; 2]>> {
        let ex = self.general?;
        let t0 = TAU * self.periods as f64;
        self.t0 = t0;
        self.periods += 1;
        let edges: Vec<f64> = ex.edges(t0, t0 + TAU).iter().map(|e| e - t0).collect();
        // (local time, is an output)
        let mut bps: Vec<(f64, bool)> = Vec::with_capacity(edges.len() + times.len() + 1);
        bps.push((0.0, false));
        bps.extend(edges.iter().map(|&e| (e, false)));
        bps.extend(times.iter().map(|&t| (t, true)));
        bps.sort_by(|a, b| a.0.total_cmp(&b.0).then(b.1.cmp(&a.1)));
        let mut samples = Vec::with_capacity(times.len());
        let mut bounds = edges.clone();
        bounds.insert(0, 0.0);
        bounds.push(TAU);
        for i in 0..bps.len() {
            let (s0, out) = bps[i];
            if out {
                samples.push([y[0], y[1]]);
            }
            let s1 = if i + 1 < bps.len() { bps[i + 1].0 } else { TAU };
            if s1 > s0 {
                // The reductions are constant between consecutive edges: evaluate them at the
                // middle of the edge segment that holds this piece.
                let seg = bounds
                    .partition_point(|&e| e <= s0)
                    .clamp(1, bounds.len() - 1);
                let mid = t0 + 0.5 * (bounds[seg - 1] + bounds[seg]);
                for j in 0..self.nd.balls {
                    self.red[j] = ex.reduction(j, mid);
                }
                if !self.segment(y, dim, s0, s1, 0) {
                    return None;
                }
            }
        }
        if y[..dim].iter().any(|v| !v.is_finite()) {
            return None;
        }
        Some(samples)
    }
}

/// A simulated time response: `(t [s], X, Y)` samples at `sample_rate_hz` after
/// `transient_periods` VC periods from `start`, for `duration_s`. Lengths in units of `L`.
pub fn simulate(
    nd: &Nondim,
    start: [f64; 4],
    transient_periods: usize,
    duration_s: f64,
    sample_rate_hz: f64,
    opts: RkOptions,
) -> Option<Vec<[f64; 3]>> {
    let mut it = Integrator::new(nd, opts);
    let mut y = [0.0; MAXD];
    y[..4].copy_from_slice(&start);
    for _ in 0..transient_periods {
        it.period(&mut y, 4, None)?;
    }
    // Output k at t_k = k/fs, i.e. s_k = Ω t_k; period p covers s ∈ [2πp, 2π(p+1)).
    let n_out = (duration_s * sample_rate_hz).floor() as usize;
    let ds = nd.omega / sample_rate_hz;
    let mut out = Vec::with_capacity(n_out);
    let mut k = 0usize;
    let mut p = 0usize;
    while k < n_out {
        let base = TAU * p as f64;
        let mut local = Vec::new();
        while k < n_out {
            let s = k as f64 * ds - base;
            if s >= TAU {
                break;
            }
            local.push(s.max(0.0));
            k += 1;
        }
        let first = k - local.len();
        let pts = it.period_at(&mut y, 4, &local)?;
        for (i, q) in pts.iter().enumerate() {
            out.push([(first + i) as f64 / sample_rate_hz, q[0], q[1]]);
        }
        p += 1;
    }
    Some(out)
}

/// Why a time integration ended.
#[derive(Debug, Clone, PartialEq)]
pub struct SteadyState {
    /// Harmonic coefficients of the last period (the HB layout, `K` harmonics).
    pub coefficients: Vec<f64>,
    /// State `[X, Y, X', Y']` at `s = 0` of the last period.
    pub state: [f64; 4],
    /// Periods integrated (transient included).
    pub periods: usize,
    /// `‖P(z) − z‖∞` at the end.
    pub poincare_change: f64,
    /// Whether the change met the tolerance.
    pub converged: bool,
    /// Right-hand-side evaluations.
    pub evaluations: u64,
}

fn project_orbit(x: &[[f64; 2]], k: usize) -> Vec<f64> {
    let xs: Vec<f64> = x.iter().map(|p| p[0]).collect();
    let ys: Vec<f64> = x.iter().map(|p| p[1]).collect();
    let mut c = project(&xs, k);
    c.extend(project(&ys, k));
    c
}

/// The transient from `start` (`[X, Y, X', Y']` at `s = 0`) until the period map moves the
/// state by at most `tol` (max norm), at most `max_periods`; then one period sampled at
/// `n_out` points and projected onto `k` harmonics.
pub fn steady_state_brute_force(
    nd: &Nondim,
    start: [f64; 4],
    k: usize,
    n_out: usize,
    tol: f64,
    max_periods: usize,
    opts: RkOptions,
) -> Option<SteadyState> {
    let mut it = Integrator::new(nd, opts);
    let mut y = [0.0; MAXD];
    y[..4].copy_from_slice(&start);
    let mut change = f64::INFINITY;
    let mut periods = 0;
    while periods < max_periods {
        let prev = y;
        it.period(&mut y, 4, None)?;
        periods += 1;
        change = (0..4).fold(0.0f64, |m, i| m.max((y[i] - prev[i]).abs()));
        if change <= tol {
            break;
        }
    }
    let state = [y[0], y[1], y[2], y[3]];
    let samples = it.period(&mut y, 4, Some(n_out))?;
    Some(SteadyState {
        coefficients: project_orbit(&samples, k),
        state,
        periods,
        poincare_change: change,
        converged: change <= tol,
        evaluations: it.evaluations,
    })
}

/// The period map and its monodromy matrix at `z`.
pub fn period_map(it: &mut Integrator, z: [f64; 4]) -> Option<([f64; 4], Matrix4<f64>)> {
    let mut y = [0.0; MAXD];
    y[..4].copy_from_slice(&z);
    for c in 0..4 {
        y[4 + 5 * c] = 1.0;
    }
    it.period(&mut y, MAXD, None)?;
    let m = Matrix4::from_column_slice(&y[4..20]);
    Some(([y[0], y[1], y[2], y[3]], m))
}

/// The monodromy matrix along the orbit through `z` (one period, variational equations).
pub fn monodromy(nd: &Nondim, z: [f64; 4], opts: RkOptions) -> Option<Matrix4<f64>> {
    let mut it = Integrator::new(nd, opts);
    period_map(&mut it, z).map(|p| p.1)
}

/// The result of [`shooting`].
#[derive(Debug, Clone, PartialEq)]
pub struct Shooting {
    /// The periodic state at `s = 0`.
    pub state: [f64; 4],
    /// Harmonic coefficients of the orbit.
    pub coefficients: Vec<f64>,
    /// The monodromy matrix at the solution.
    pub monodromy: Matrix4<f64>,
    /// Newton iterations.
    pub iterations: usize,
    /// `‖P(z) − z‖∞` at the end.
    pub residual: f64,
    /// Whether `residual ≤ tol`.
    pub converged: bool,
}

/// Newton on `P(z) − z = 0` with the monodromy from the variational equations, backtracking on
/// the max-norm of the defect. Ends when the defect is at most `tol`.
pub fn shooting(
    nd: &Nondim,
    start: [f64; 4],
    k: usize,
    n_out: usize,
    tol: f64,
    max_iterations: usize,
    opts: RkOptions,
) -> Option<Shooting> {
    let mut it = Integrator::new(nd, opts);
    let mut z = start;
    let (mut pz, mut m) = period_map(&mut it, z)?;
    let defect =
        |a: &[f64; 4], b: &[f64; 4]| (0..4).fold(0.0f64, |mx, i| mx.max((a[i] - b[i]).abs()));
    let mut res = defect(&pz, &z);
    let mut iters = 0;
    while res > tol && iters < max_iterations {
        iters += 1;
        let g = Vector4::new(pz[0] - z[0], pz[1] - z[1], pz[2] - z[2], pz[3] - z[3]);
        let jm = m - Matrix4::identity();
        let step = jm.lu().solve(&g)?;
        let mut alpha = 1.0;
        let mut accepted = None;
        for _ in 0..12 {
            let zt = [
                z[0] - alpha * step[0],
                z[1] - alpha * step[1],
                z[2] - alpha * step[2],
                z[3] - alpha * step[3],
            ];
            if let Some((pt, mt)) = period_map(&mut it, zt) {
                let rt = defect(&pt, &zt);
                if rt < res {
                    accepted = Some((zt, pt, mt, rt));
                    break;
                }
            }
            alpha *= 0.5;
        }
        let (zt, pt, mt, rt) = accepted?;
        z = zt;
        pz = pt;
        m = mt;
        res = rt;
    }
    let mut y = [0.0; MAXD];
    y[..4].copy_from_slice(&z);
    let samples = it.period(&mut y, 4, Some(n_out))?;
    Some(Shooting {
        state: z,
        coefficients: project_orbit(&samples, k),
        monodromy: m,
        iterations: iters,
        residual: res,
        converged: res <= tol,
    })
}

/// Iteration cap of the Schur decomposition behind [`floquet_multipliers`] (a 4×4 matrix
/// needs a few dozen; nalgebra's plain `complex_eigenvalues` has none and never returns on a
/// matrix it cannot reduce).
const SCHUR_MAX_ITERATIONS: usize = 10_000;

/// Floquet multipliers: the eigenvalues of the monodromy matrix, sorted by decreasing modulus.
/// `None` when they cannot be determined: an entry that is not finite (the variational
/// equations grew without bound) or a Schur iteration that does not converge.
pub fn floquet_multipliers(m: &Matrix4<f64>) -> Option<Vec<nalgebra::Complex<f64>>> {
    if m.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let schur = nalgebra::Schur::try_new(*m, f64::EPSILON, SCHUR_MAX_ITERATIONS)?;
    let mut ev: Vec<_> = schur.complex_eigenvalues().iter().copied().collect();
    if ev.iter().any(|c| !(c.re.is_finite() && c.im.is_finite())) {
        return None;
    }
    ev.sort_by(|a, b| b.norm().total_cmp(&a.norm()));
    Some(ev)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression: nalgebra's uncapped `complex_eigenvalues` never returned on a monodromy with
    /// a NaN (a resonance request from schemathesis held two solve workers for good).
    #[test]
    fn floquet_multipliers_of_a_non_finite_monodromy_are_undetermined() {
        let mut m = Matrix4::<f64>::identity();
        m[(1, 2)] = f64::NAN;
        assert_eq!(floquet_multipliers(&m), None);
        m[(1, 2)] = f64::INFINITY;
        assert_eq!(floquet_multipliers(&m), None);
        // A finite one: diag(2, 0.5, 0.25, 0.1) rotated, sorted by modulus.
        let d = Matrix4::from_diagonal(&nalgebra::Vector4::new(0.5, 2.0, 0.1, 0.25));
        let q = nalgebra::Rotation3::from_euler_angles(0.3, -0.2, 0.7);
        let mut r = Matrix4::<f64>::identity();
        r.fixed_view_mut::<3, 3>(0, 0).copy_from(q.matrix());
        let ev = floquet_multipliers(&(r * d * r.transpose())).unwrap();
        let moduli: Vec<f64> = ev.iter().map(|c| c.norm()).collect();
        for (a, b) in moduli.iter().zip([2.0, 0.5, 0.25, 0.1]) {
            assert!((a - b).abs() < 1e-12, "{moduli:?}");
        }
    }

    /// A budget stops the integration once spent (the period fails) and changes nothing
    /// before: within it, the same bits as without one.
    #[test]
    fn a_budget_bounds_the_evaluations_and_leaves_the_steps_alone() {
        let model = crate::engine::Model::study_defective();
        let nd = Nondim::new(&model, 4055.0);
        let opts = RkOptions {
            rtol: 1e-8,
            atol: 1e-10,
        };
        let mut free = Integrator::new(&nd, opts);
        let mut y = [0.0; MAXD];
        y[1] = -1.0;
        let start = y;
        assert!(free.period(&mut y, 4, None).is_some());
        let per_period = free.evaluations;

        let mut roomy = Integrator::new(&nd, opts).with_budget(2 * per_period);
        let mut z = start;
        assert!(roomy.period(&mut z, 4, None).is_some());
        assert_eq!(y, z);
        assert_eq!(roomy.evaluations, per_period);

        let budget = per_period / 2;
        let mut tight = Integrator::new(&nd, opts).with_budget(budget);
        let mut w = start;
        assert!(tight.period(&mut w, 4, None).is_none());
        // Checked at each segment's start (the defect's edges split the period) and every 256
        // steps: the period stops before its end.
        assert!(tight.evaluations > budget && tight.evaluations < per_period);
    }
}
