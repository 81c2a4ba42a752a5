//! Stability of a quasi-periodic answer (MODEL.md E29, by E32's method): the largest Lyapunov
//! exponent λ1 of the variational equations
//! `δx'' + ζ δx' + K(s) δx = 0` (E12 linearised, `K` the contact stiffness E19 plus `k̄`)
//! along the answer's own signal `(X, Y)(s)` — the fitted line spectrum of a multi-base answer
//! ([`super::linefit::LineFit`]), or the HB harmonics of a d = 1 answer — by Benettin's routine
//! ([`super::attractor::benettin`]) renormalised once per VC period.
//!
//! - `K(s)` is [`super::excitation::Excitation::contact`] at `(X(s), Y(s))` with the deflection
//!   reductions of the defects at time `s`. The defect edge times do not depend on the state, so
//!   the tangent needs no saltation: each VC period is split at the edges
//!   ([`super::excitation::Excitation::edges`]) and each piece integrated by classical RK4 with
//!   equal steps of at most `2π/steps_per_period`; the signal is evaluated on the half-step grid
//!   of a piece by rotating each line's phasor (one `sin_cos` per line and piece).
//! - Time unit: the exponent is reported per second, `λ1 = λ_s·Ω` (`λ_s` per unit of `s = Ωt`,
//!   `Ω = 2π·VC`); the growth per VC period is `exp(λ1·T_VC)` with `T_VC = 1/VC`, which is the
//!   answer's `max_floquet_multiplier` (for a d = 1 orbit it is `|μ_max|`, the Floquet
//!   multiplier, when the run is long enough).
//! - Estimate: the least-squares slope of the cumulative log growth `Σ ln‖v‖` against time
//!   over the counted periods (the Benettin sums; a slope, not `sum/time`, so the bounded
//!   oscillation of one vector's norm under a complex pair of multipliers does not bias it by
//!   O(1/periods)). Spread: `|slope over the first half − slope over the second half|` [1/s].
//! - Verdict ([`Verdict`]): `stable` when `λ1 < −spread`, `unstable` when `λ1 > spread`,
//!   otherwise `unknown` (|λ1| not clear of its spread).

use super::attractor::{benettin, TangentFlow};
use super::error::{EngineError, Result};
use super::linefit::LineFit;
use super::model::Nondim;
use super::solve::Solution;
use std::f64::consts::PI;

const TAU: f64 = 2.0 * PI;

/// Settings of [`lyapunov`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuasiOptions {
    /// VC periods discarded while the tangent aligns with the leading direction.
    pub warmup: usize,
    /// VC periods counted.
    pub periods: usize,
    /// Most RK4 steps per VC period (each defect piece takes at least one).
    pub steps_per_period: usize,
}

impl Default for QuasiOptions {
    /// 50 + 400 periods, 512 steps a period: the measured agreement with the Floquet multiplier
    /// of the study's orbits is in the tests (quasi_stability tests).
    fn default() -> Self {
        QuasiOptions {
            warmup: 50,
            periods: 400,
            steps_per_period: 512,
        }
    }
}

/// The verdict of [`QuasiStability`] (module doc: the rule).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// `λ1 < −spread`.
    Stable,
    /// `λ1 > spread`.
    Unstable,
    /// `|λ1| ≤ spread`.
    Unknown,
}

impl Verdict {
    /// Stable lower-case name for the API.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Stable => "stable",
            Verdict::Unstable => "unstable",
            Verdict::Unknown => "unknown",
        }
    }

    fn of(lambda: f64, spread: f64) -> Verdict {
        if lambda < -spread {
            Verdict::Stable
        } else if lambda > spread {
            Verdict::Unstable
        } else {
            Verdict::Unknown
        }
    }
}

/// λ1 of an answer with its spread.
#[derive(Debug, Clone, PartialEq)]
pub struct QuasiStability {
    /// λ1 [1/s].
    pub lyapunov_per_s: f64,
    /// Spread of the running estimate over the last half [1/s].
    pub spread_per_s: f64,
    /// `exp(λ1·T_VC)`: the growth of a perturbation per VC period.
    pub growth_per_vc_period: f64,
    /// VC periods counted.
    pub periods: usize,
    /// The verdict.
    pub verdict: Verdict,
}

/// A d = 1 answer's harmonics of VC as a line spectrum (frequencies `h` in units of Ω).
pub fn harmonics_as_lines(sol: &Solution) -> LineFit {
    let (mx, xc, xs) = sol.direction(0);
    let (my, yc, ys) = sol.direction(1);
    LineFit {
        k: (1..=sol.harmonics).map(|h| vec![h as i64]).collect(),
        freq: (1..=sol.harmonics).map(|h| h as f64).collect(),
        mean: [mx, my],
        coef: (0..sol.harmonics)
            .map(|h| [xc[h], xs[h], yc[h], ys[h]])
            .collect(),
        residual_rms: 0.0,
    }
}

/// The answer's signal along which to linearise: its fitted lines, or its VC harmonics.
pub fn signal_of(sol: &Solution) -> LineFit {
    match sol.fit.as_deref() {
        Some((_, lf)) => lf.clone(),
        None => harmonics_as_lines(sol),
    }
}

/// The tangent flow along a signal: one step = one VC period (duration `T_VC` in seconds).
pub struct SignalFlow<'a> {
    nd: &'a Nondim,
    signal: &'a LineFit,
    steps: usize,
    period_s: f64,
    /// Per-ball reductions of the current piece.
    red: Vec<f64>,
    /// Scratch: `(X, Y)` on the half-step grid of a piece.
    xy: Vec<[f64; 2]>,
    /// VC periods done.
    pub periods: u64,
}

impl<'a> SignalFlow<'a> {
    /// The flow of `nd` along `signal`, at most `steps` RK4 steps a VC period.
    pub fn new(nd: &'a Nondim, signal: &'a LineFit, steps: usize) -> SignalFlow<'a> {
        SignalFlow {
            nd,
            signal,
            steps: steps.max(16),
            // Ω = 2π·VC/ν: one period of s lasts 2π/Ω seconds.
            period_s: TAU / nd.omega,
            red: vec![0.0; nd.balls],
            xy: Vec::new(),
            periods: 0,
        }
    }

    /// Fills `self.xy` with the signal at `a + i·dh`, `i = 0..=m`, by phasor rotation.
    fn sample(&mut self, a: f64, dh: f64, m: usize) {
        let sig = self.signal;
        self.xy.clear();
        self.xy.resize(m + 1, sig.mean);
        for (f, c) in sig.freq.iter().zip(&sig.coef) {
            let (mut zs, mut zc) = (f * a).sin_cos();
            let (ws, wc) = (f * dh).sin_cos();
            for p in self.xy.iter_mut() {
                p[0] += c[0] * zc + c[1] * zs;
                p[1] += c[2] * zc + c[3] * zs;
                let nc = zc * wc - zs * ws;
                zs = zs * wc + zc * ws;
                zc = nc;
            }
        }
    }

    /// `A(s)·v` for the tangent `v = [δX, δY, δX', δY']` at sample `i` of the piece.
    fn deriv(&self, s: f64, i: usize, v: &[f64; 4]) -> [f64; 4] {
        let nd = self.nd;
        let p = self.xy[i];
        let o = nd
            .excitation
            .contact(s, p[0], p[1], &self.red, nd.gap, nd.kappa, true);
        let (kxx, kxy, kyy) = (o.kxx + nd.kbar, o.kxy, o.kyy);
        [
            v[2],
            v[3],
            -kxx * v[0] - kxy * v[1] - nd.zeta * v[2],
            -kxy * v[0] - kyy * v[1] - nd.zeta * v[3],
        ]
    }

    /// Advances the tangent over `[a, b]` (reductions constant) in equal RK4 steps.
    fn piece(&mut self, a: f64, b: f64, v: &mut [f64; 4]) {
        let n = ((b - a) * self.steps as f64 / TAU).ceil().max(1.0) as usize;
        let h = (b - a) / n as f64;
        for (j, r) in self.red.iter_mut().enumerate() {
            *r = self.nd.excitation.reduction(j, 0.5 * (a + b));
        }
        self.sample(a, 0.5 * h, 2 * n);
        let add = |x: &[f64; 4], k: &[f64; 4], c: f64| {
            [
                x[0] + c * k[0],
                x[1] + c * k[1],
                x[2] + c * k[2],
                x[3] + c * k[3],
            ]
        };
        for i in 0..n {
            let s = a + i as f64 * h;
            let k1 = self.deriv(s, 2 * i, v);
            let k2 = self.deriv(s + 0.5 * h, 2 * i + 1, &add(v, &k1, 0.5 * h));
            let k3 = self.deriv(s + 0.5 * h, 2 * i + 1, &add(v, &k2, 0.5 * h));
            let k4 = self.deriv(s + h, 2 * i + 2, &add(v, &k3, h));
            for c in 0..4 {
                v[c] += h / 6.0 * (k1[c] + 2.0 * k2[c] + 2.0 * k3[c] + k4[c]);
            }
        }
    }

    /// Advances the tangent over one VC period.
    pub fn advance(&mut self, v: &mut [f64; 4]) {
        let t0 = TAU * self.periods as f64;
        let t1 = t0 + TAU;
        let mut cuts = self.nd.excitation.edges(t0, t1);
        cuts.insert(0, t0);
        cuts.push(t1);
        for w in cuts.windows(2) {
            if w[1] > w[0] {
                self.piece(w[0], w[1], v);
            }
        }
        self.periods += 1;
    }
}

impl TangentFlow for SignalFlow<'_> {
    fn step(&mut self, _state: &mut [f64], tangent: &mut [f64]) -> Option<f64> {
        if super::cancel::requested() {
            return None;
        }
        let mut v = [tangent[0], tangent[1], tangent[2], tangent[3]];
        self.advance(&mut v);
        if v.iter().any(|c| !c.is_finite()) {
            return None;
        }
        tangent[..4].copy_from_slice(&v);
        Some(self.period_s)
    }
}

/// The initial tangent: a unit displacement in X and Y with no velocity (any start not
/// orthogonal to the leading direction aligns during the warm-up).
pub const START_TANGENT: [f64; 4] = [0.6, 0.8, 0.0, 0.0];

/// λ1 of `nd` linearised along `signal` (time from the model's t = 0), module doc.
pub fn lyapunov(nd: &Nondim, signal: &LineFit, o: &QuasiOptions) -> Result<QuasiStability> {
    if nd.period != 1 {
        return Err(EngineError::invalid(
            "period",
            format!(
                "the Lyapunov exponent along an answer needs period 1, got {}",
                nd.period
            ),
        ));
    }
    if o.periods < 2 {
        return Err(EngineError::invalid(
            "lyapunov.periods",
            format!("must be at least 2, got {}", o.periods),
        ));
    }
    let mut flow = SignalFlow::new(nd, signal, o.steps_per_period);
    let mut state = [0.0f64; 1];
    let mut tangent = START_TANGENT;
    let est = benettin(
        &mut flow,
        &mut state,
        &mut tangent,
        o.warmup,
        o.periods,
        |_| {},
    );
    super::cancel::check()?;
    let est = est.ok_or_else(|| {
        EngineError::Numerical("the variational equations along the answer degenerated".into())
    })?;
    // The cumulative log growth after period n+1 is running[n]·(n+1)·T (equal steps).
    let t = flow.period_s;
    let cum: Vec<f64> = est
        .running
        .iter()
        .enumerate()
        .map(|(n, r)| r * (n + 1) as f64 * t)
        .collect();
    let h = cum.len() / 2;
    let lambda = slope(&cum, t);
    let spread = (slope(&cum[..h], t) - slope(&cum[h..], t)).abs();
    let t_vc = TAU / nd.omega;
    Ok(QuasiStability {
        lyapunov_per_s: lambda,
        spread_per_s: spread,
        growth_per_vc_period: (lambda * t_vc).exp(),
        periods: o.periods,
        verdict: Verdict::of(lambda, spread),
    })
}

/// Least-squares slope of `y[i]` against `i·dt`.
fn slope(y: &[f64], dt: f64) -> f64 {
    let n = y.len() as f64;
    let mx = (n - 1.0) / 2.0;
    let my = y.iter().sum::<f64>() / n;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (i, v) in y.iter().enumerate() {
        let dx = i as f64 - mx;
        sxy += dx * (v - my);
        sxx += dx * dx;
    }
    sxy / sxx / dt
}

/// λ1 along a converged answer's signal (its fitted lines, or its HB harmonics for d = 1).
pub fn of_solution(sol: &Solution, o: &QuasiOptions) -> Result<QuasiStability> {
    let sig = signal_of(sol);
    lyapunov(&sol.nondim, &sig, o)
}
