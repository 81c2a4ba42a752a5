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
//!   equal steps of at most `2π/steps_per_period`; the stiffness is evaluated twice a step
//!   (the two RK4 midpoint stages share it), the ball angles `2πj/Nb + s/Nb` by rotating one
//!   cage phasor.
//! - The signal ([`SignalGrid`]) is not summed over its lines at every sample. One base `b`
//!   (the one that leaves the fewest groups) splits each line `c·e^{ifs}`, `f = k_b·r_b + r`,
//!   into `e^{i·r·s}` times a function of period `2π/r_b`; the lines sharing `r` (all other
//!   coefficients equal) form a group whose periodic part is tabulated on `M` nodes a period
//!   by one inverse FFT (exact at the nodes: `e^{i·k_b·2πm/M}` folds `k_b` mod `M`). On the
//!   uniform nodes `s_j = j·2π/(r_b·M)` the signal is then `mean + Re Σ_groups T_g[j mod M]·
//!   e^{i·r_g·s_j}`, the group phasors advanced by one complex product a node (re-seeded
//!   every 512 nodes): the cost per node is the number of groups (~25 for VC and 1X), not of
//!   lines (~2500). Between nodes, degree-5 Lagrange interpolation on six nodes; a line of
//!   frequency `f` is reproduced to `INTERP_C·(f·h)^6` of its amplitude
//!   (`INTERP_C = 3.515625/6! = 4.9e-3`), `h` at most half an RK4 step and at most
//!   `0.2/f_max` (so at most 3.1e-7 of each line), and the sum of the bounds over the lines
//!   is kept with the grid. The signal is a finite sum of lines, analytic across the defect
//!   edges, so the interpolation needs no special care there (the stiffness is discontinuous
//!   there and stays split at the edges).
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
use rustfft::{num_complex::Complex, FftPlanner};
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
    grid: SignalGrid,
    steps: usize,
    period_s: f64,
    /// Per-ball reductions of the current piece.
    red: Vec<f64>,
    /// `(cos, sin)` of the ball offsets `2πj/Nb`.
    offsets: Vec<(f64, f64)>,
    /// Scratch: `(X, Y)` on the half-step grid of a piece.
    xy: Vec<[f64; 2]>,
    /// Scratch: `(cos, sin)(s/Nb)` on the same grid.
    cage: Vec<(f64, f64)>,
    /// VC periods done.
    pub periods: u64,
}

impl<'a> SignalFlow<'a> {
    /// The flow of `nd` along `signal`, at most `steps` RK4 steps a VC period.
    pub fn new(nd: &'a Nondim, signal: &LineFit, steps: usize) -> SignalFlow<'a> {
        let steps = steps.max(16);
        let nb = nd.balls as f64;
        SignalFlow {
            nd,
            // Nodes at most half an RK4 step apart.
            grid: SignalGrid::new(signal, PI / steps as f64),
            steps,
            // Ω = 2π·VC/ν: one period of s lasts 2π/Ω seconds.
            period_s: TAU / nd.omega,
            red: vec![0.0; nd.balls],
            offsets: (0..nd.balls)
                .map(|j| {
                    let (sn, c) = (TAU * j as f64 / nb).sin_cos();
                    (c, sn)
                })
                .collect(),
            xy: Vec::new(),
            cage: Vec::new(),
            periods: 0,
        }
    }

    /// The bound of the signal's interpolation error (units of `L`, [`SignalGrid`]).
    pub fn interp_bound(&self) -> f64 {
        self.grid.interp_bound
    }

    /// Fills the scratch with the signal and the cage phasor at `a + i·dh`, `i = 0..=m`.
    fn sample(&mut self, a: f64, dh: f64, m: usize) {
        self.grid.sample(a, dh, m, &mut self.xy);
        let nb = self.nd.balls as f64;
        let (mut zs, mut zc) = (a / nb).sin_cos();
        let (ws, wc) = (dh / nb).sin_cos();
        self.cage.clear();
        for _ in 0..=m {
            self.cage.push((zc, zs));
            let nc = zc * wc - zs * ws;
            zs = zs * wc + zc * ws;
            zc = nc;
        }
    }

    /// The contact stiffness plus `k̄` at sample `i` of the piece: the stiffness part of
    /// [`super::excitation::Excitation::contact`] (E19) with the ball angles
    /// `θ_j = 2πj/Nb + s/Nb` from the cage phasor rotated by the fixed offsets.
    fn stiffness(&self, i: usize) -> (f64, f64, f64) {
        let nd = self.nd;
        let p = self.xy[i];
        let (cc, cs) = self.cage[i];
        let (mut kxx, mut kxy, mut kyy) = (0.0, 0.0, 0.0);
        for (&(oc, os), r) in self.offsets.iter().zip(&self.red) {
            let c = cc * oc - cs * os;
            let sn = cs * oc + cc * os;
            let d = p[0] * c + p[1] * sn - nd.gap - r;
            if d > 0.0 {
                let k = 1.5 * d.sqrt();
                kxx += k * c * c;
                kxy += k * c * sn;
                kyy += k * sn * sn;
            }
        }
        (nd.kappa * kxx + nd.kbar, nd.kappa * kxy, nd.kappa * kyy)
    }

    /// `A(s)·v` for the tangent `v = [δX, δY, δX', δY']` with the stiffness `k`.
    fn deriv(&self, k: (f64, f64, f64), v: &[f64; 4]) -> [f64; 4] {
        let (kxx, kxy, kyy) = k;
        let z = self.nd.zeta;
        [
            v[2],
            v[3],
            -kxx * v[0] - kxy * v[1] - z * v[2],
            -kxy * v[0] - kyy * v[1] - z * v[3],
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
        let mut k_lo = self.stiffness(0);
        for i in 0..n {
            let k_mid = self.stiffness(2 * i + 1);
            let k_hi = self.stiffness(2 * i + 2);
            let k1 = self.deriv(k_lo, v);
            let k2 = self.deriv(k_mid, &add(v, &k1, 0.5 * h));
            let k3 = self.deriv(k_mid, &add(v, &k2, 0.5 * h));
            let k4 = self.deriv(k_hi, &add(v, &k3, h));
            for c in 0..4 {
                v[c] += h / 6.0 * (k1[c] + 2.0 * k2[c] + 2.0 * k3[c] + k4[c]);
            }
            k_lo = k_hi;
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

/// Degree-5 Lagrange interpolation on the nodes `j − 2 … j + 3` around a point in `[j, j + 1)`.
const STENCIL_LO: i64 = 2;
const STENCIL: usize = 6;
/// `1/Π_{r≠q}(x_q − x_r)` on the nodes −2..3.
const INV_DEN: [f64; STENCIL] = [
    -1.0 / 120.0,
    1.0 / 24.0,
    -1.0 / 12.0,
    1.0 / 12.0,
    -1.0 / 24.0,
    1.0 / 120.0,
];
/// `max_{t∈[0,1]} |Π_{m=−2..3}(t − m)| / 6!` (at t = 1/2: 2.5·1.5·0.5·0.5·1.5·2.5 = 3.515625):
/// a line `c·e^{ifs}` is interpolated to within `INTERP_C·(f·h)^6·|c|`.
const INTERP_C: f64 = 3.515625 / 720.0;
/// Largest `f·h` over the lines: with it a line's interpolation error is at most
/// `INTERP_C·0.2^6 = 3.1e-7` of its amplitude (the bound actually reached is reported).
const FH_MAX: f64 = 0.2;
/// Nodes between exact re-seeds of the phasors (bounds their rounding drift to ~1e-13).
const RESEED: i64 = 512;

/// Lines sharing every coefficient but the grid base's: `e^{i·rate·s}·g(s)`, `g` periodic with
/// the grid base's period and tabulated at the nodes of one period (one inverse FFT).
struct Group {
    rate: f64,
    tx: Vec<Complex<f64>>,
    ty: Vec<Complex<f64>>,
    z: Complex<f64>,
    w: Complex<f64>,
}

/// The signal of a [`LineFit`] on a uniform grid in `s` (node spacing `h`), exact at the nodes
/// (module doc) and Lagrange-interpolated between them.
pub struct SignalGrid {
    h: f64,
    m: usize,
    mean: [f64; 2],
    groups: Vec<Group>,
    /// Index of `vals[0]`.
    lo: i64,
    vals: Vec<[f64; 2]>,
    /// Bound of the interpolation error, `Σ INTERP_C·(f·h)^6·max(|c_x|, |c_y|)` (units of `L`).
    pub interp_bound: f64,
}

impl SignalGrid {
    /// The grid of `sig` with spacing at most `max_h` (and at most `FH_MAX / f_max`).
    pub fn new(sig: &LineFit, max_h: f64) -> SignalGrid {
        let d = sig.k.first().map_or(0, Vec::len);
        // The grid base: the one leaving the fewest groups (the per-node cost), ties to the
        // faster base (the shorter table).
        let tail = |k: &[i64], b: usize| -> Vec<i64> {
            k.iter()
                .enumerate()
                .filter(|(i, _)| *i != b)
                .map(|(_, v)| *v)
                .collect()
        };
        let mut best: Option<(usize, usize)> = None;
        for b in 0..d {
            let mut tails: Vec<Vec<i64>> = sig.k.iter().map(|k| tail(k, b)).collect();
            tails.sort();
            tails.dedup();
            if best.is_none_or(|(g, _)| tails.len() < g) {
                best = Some((tails.len(), b));
            }
        }
        let b = best.map_or(0, |x| x.1);
        // The grid base's rate: within a group, f = k_b·r_b + rate; the pair of lines with the
        // largest |Δk_b| gives r_b = Δf/Δk_b. Without any pair the split is exact for any r_b.
        let mut by_tail: std::collections::BTreeMap<Vec<i64>, Vec<usize>> = Default::default();
        for (l, k) in sig.k.iter().enumerate() {
            by_tail.entry(tail(k, b)).or_default().push(l);
        }
        let mut rb = 1.0;
        let mut dk_best = 0;
        for ls in by_tail.values() {
            let (mut lo, mut hi) = (ls[0], ls[0]);
            for &l in ls {
                if sig.k[l][b] < sig.k[lo][b] {
                    lo = l;
                }
                if sig.k[l][b] > sig.k[hi][b] {
                    hi = l;
                }
            }
            let dk = sig.k[hi][b] - sig.k[lo][b];
            if dk > dk_best {
                dk_best = dk;
                rb = (sig.freq[hi] - sig.freq[lo]) / dk as f64;
            }
        }
        let sign: i64 = if rb < 0.0 { -1 } else { 1 };
        let rb = rb.abs();
        let f_max = sig.freq.iter().fold(0.0f64, |a, f| a.max(f.abs()));
        let mut h = max_h;
        if f_max > 0.0 {
            h = h.min(FH_MAX / f_max);
        }
        let period = TAU / rb;
        let m = ((period / h).ceil() as usize).max(8);
        let h = period / m as f64;
        let fft = FftPlanner::new().plan_fft_inverse(m);
        let mut groups = Vec::with_capacity(by_tail.len());
        let mut bound = 0.0;
        for ls in by_tail.values() {
            let mut tx = vec![Complex::new(0.0, 0.0); m];
            let mut ty = tx.clone();
            let l0 = ls[0];
            let rate = sig.freq[l0] - (sign * sig.k[l0][b]) as f64 * rb;
            for &l in ls {
                let c = sig.coef[l];
                let i = (sign * sig.k[l][b]).rem_euclid(m as i64) as usize;
                // c·cos + s·sin = Re[(c − i s)·e^{ifs}].
                tx[i] += Complex::new(c[0], -c[1]);
                ty[i] += Complex::new(c[2], -c[3]);
                bound +=
                    INTERP_C * (sig.freq[l] * h).powi(6) * c[0].hypot(c[1]).max(c[2].hypot(c[3]));
            }
            fft.process(&mut tx);
            fft.process(&mut ty);
            let (ws, wc) = (rate * h).sin_cos();
            groups.push(Group {
                rate,
                tx,
                ty,
                z: Complex::new(1.0, 0.0),
                w: Complex::new(wc, ws),
            });
        }
        SignalGrid {
            h,
            m,
            mean: sig.mean,
            groups,
            lo: 0,
            vals: Vec::new(),
            interp_bound: bound,
        }
    }

    /// Node spacing.
    pub fn spacing(&self) -> f64 {
        self.h
    }

    /// Keeps the nodes `j0..=j1` (drops those before `j0`, generates up to `j1`).
    fn ensure(&mut self, j0: i64, j1: i64) {
        let end = self.lo + self.vals.len() as i64;
        if self.vals.is_empty() || j0 < self.lo || j0 > end {
            self.lo = j0;
            self.vals.clear();
        } else {
            self.vals.drain(..(j0 - self.lo) as usize);
            self.lo = j0;
        }
        let mut j = self.lo + self.vals.len() as i64;
        while j <= j1 {
            if self.vals.is_empty() || j.rem_euclid(RESEED) == 0 {
                let s = j as f64 * self.h;
                for g in &mut self.groups {
                    let (zs, zc) = (g.rate * s).sin_cos();
                    g.z = Complex::new(zc, zs);
                }
            }
            let i = j.rem_euclid(self.m as i64) as usize;
            let mut p = self.mean;
            for g in &mut self.groups {
                let (a, b) = (g.tx[i], g.ty[i]);
                p[0] += a.re * g.z.re - a.im * g.z.im;
                p[1] += b.re * g.z.re - b.im * g.z.im;
                g.z *= g.w;
            }
            self.vals.push(p);
            j += 1;
        }
    }

    /// Fills `out` with the signal at `a + i·dh`, `i = 0..=n` (`dh ≥ 0`).
    pub fn sample(&mut self, a: f64, dh: f64, n: usize, out: &mut Vec<[f64; 2]>) {
        let b = a + dh * n as f64;
        let j0 = (a / self.h).floor() as i64 - STENCIL_LO;
        let j1 = (b / self.h).floor() as i64 + STENCIL as i64 - STENCIL_LO;
        self.ensure(j0, j1);
        out.clear();
        for i in 0..=n {
            let u = (a + dh * i as f64) / self.h;
            let j = u.floor();
            let t = u - j;
            let base = (j as i64 - STENCIL_LO - self.lo) as usize;
            // Lagrange weights on the nodes −2..3 at t: prefix and suffix products of t − x_r.
            let mut pre = [1.0; STENCIL + 1];
            let mut suf = [1.0; STENCIL + 1];
            for r in 0..STENCIL {
                pre[r + 1] = pre[r] * (t - (r as f64 - STENCIL_LO as f64));
                let q = STENCIL - 1 - r;
                suf[q] = suf[q + 1] * (t - (q as f64 - STENCIL_LO as f64));
            }
            let mut p = [0.0; 2];
            for (q, v) in self.vals[base..base + STENCIL].iter().enumerate() {
                let wq = pre[q] * suf[q + 1] * INV_DEN[q];
                p[0] += wq * v[0];
                p[1] += wq * v[1];
            }
            out.push(p);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::model::{Defect, Model, Race};

    /// A two-base line spectrum (`f = k1 + k2·ρ`) with coefficients decaying like a response's.
    fn two_base_signal() -> LineFit {
        let rho = 0.6093;
        let mut lf = LineFit {
            k: Vec::new(),
            freq: Vec::new(),
            mean: [0.3, -0.2],
            coef: Vec::new(),
            residual_rms: 0.0,
        };
        for k1 in -12i64..=12 {
            for k2 in -10i64..=10 {
                let f = k1 as f64 + k2 as f64 * rho;
                if f <= 0.0 || f > 12.0 {
                    continue;
                }
                let a = 0.05 / (1.0 + f * f);
                let p = (k1 * 7 + k2 * 3) as f64;
                lf.k.push(vec![k1, k2]);
                lf.freq.push(f);
                lf.coef
                    .push([a * p.cos(), a * p.sin(), a * (p + 1.0).sin(), -a * p.cos()]);
            }
        }
        lf
    }

    #[test]
    fn grid_follows_the_line_sum() {
        let lf = two_base_signal();
        let mut g = SignalGrid::new(&lf, PI / 512.0);
        let mut out = Vec::new();
        let mut worst = 0.0f64;
        // Pieces of increasing start over 30 VC periods, as the flow asks for them.
        let mut a = 0.37;
        while a < 30.0 * TAU {
            let dh = 0.0041;
            g.sample(a, dh, 40, &mut out);
            for (i, p) in out.iter().enumerate() {
                let want = lf.eval(a + dh * i as f64);
                worst = worst.max((p[0] - want[0]).abs().max((p[1] - want[1]).abs()));
            }
            a += 1.3;
        }
        // The interpolation bound (module doc) plus rounding of the phasor recurrences and
        // the sums (~1e-13 against a level ~0.1).
        assert!(
            worst <= g.interp_bound + 1e-12,
            "{worst:.3e} vs bound {:.3e}",
            g.interp_bound
        );
        assert!(g.interp_bound < 1e-8, "{:.3e}", g.interp_bound);
    }

    #[test]
    fn stiffness_is_the_contact_stiffness() {
        let mut m = Model::default();
        m.rotor.unbalance_kg_m = 2.6e-4;
        m.defect = Some(Defect {
            race: Race::Inner,
            ..Defect::default()
        });
        let nd = Nondim::new(&m, 4055.0);
        let mut lf = two_base_signal();
        // Centre the orbit where several balls are in contact.
        lf.mean = [1.2, 0.4];
        let mut flow = SignalFlow::new(&nd, &lf, 512);
        let (a, dh, n) = (3.1, 0.013, 200);
        for (j, r) in flow.red.iter_mut().enumerate() {
            *r = nd.excitation.reduction(j, a);
        }
        flow.sample(a, dh, n);
        let mut contacts = 0;
        for i in 0..=n {
            let s = a + dh * i as f64;
            let p = flow.xy[i];
            let o = nd
                .excitation
                .contact(s, p[0], p[1], &flow.red, nd.gap, nd.kappa, true);
            let (kxx, kxy, kyy) = flow.stiffness(i);
            let scale = o.kxx.abs() + o.kyy.abs() + nd.kbar;
            // The same sums with the ball angles from a rotated phasor instead of one sin_cos
            // each: rounding only.
            for (got, want) in [(kxx, o.kxx + nd.kbar), (kxy, o.kxy), (kyy, o.kyy)] {
                assert!(
                    (got - want).abs() <= 1e-12 * scale,
                    "{got} vs {want} at {s}"
                );
            }
            if o.kxx > 0.0 {
                contacts += 1;
            }
        }
        assert!(contacts > 0, "{contacts}");
    }
}
