//! The steady state of a model with several base frequencies (MODEL.md E27): the torus HB
//! (torus.rs, E28) first, and as its fallback and reference the time integrator: the RK transient from the static
//! equilibrium, then a least-squares fit of the response's line spectrum on the frequency set
//! `𝒦` of the model's bases (API.md's general line-spectrum form).
//!
//! - The line set ([`line_set`]): integer vectors `k` with `|k_i| ≤ K_i` per base and
//!   `0 < k·Ω ≤` a cut-off, one of each ± pair. Defaults ([`default_orders`]): VC and 1X: orders
//!   (K, max(K, Nb + 4)) (so BPFI ± 4X are in) and cut-off K·VC, K the request's harmonics (8); FTF, (1X,) BSF: orders (2·Nb, (2,) 4) and cut-off 3·VC.
//! - Stationarity ([`rk_fit`]): the record is taken in blocks of `block` VC periods; the fit of
//!   one block, continued in time, must predict the next block's once-per-VC-period section
//!   points `(X, Y)(2πn)` to `tol` (max norm), or to 4× the fit's RMS residual when that is
//!   larger, and not before the linear damping has decayed the transient by 1e-4. A quasi-periodic response never repeats on the
//!   section, but a stationary one is what its line spectrum predicts. Bounded by a period cap;
//!   the integrator honours the cancellation flag.
//! - Accuracy: the fit's RMS residual over its block (units of `L`), reported with the answer.
//!   The answer of [`rk_fit_general`] is `converged` only when the record was stationary and
//!   the residual is at most [`FIT_RESIDUAL_REL`] of the fit's RMS level ([`LineFit::level`]):
//!   a stationary record the line set cannot follow (e.g. a chaotic or subharmonic response)
//!   is not an answer on that set.

use super::error::{EngineError, Result};
use super::excitation::Base;
use super::hb::Termination;
use super::model::Nondim;
use super::rk::{Integrator, RkOptions};
use super::solve::{Method, Route, Solution, SolveSpec};
use nalgebra::DMatrix;
use std::f64::consts::PI;

const TAU: f64 = 2.0 * PI;
const MAXD: usize = 20;

/// The per-base orders and the frequency cut-off (in units of VC) of the line set.
#[derive(Debug, Clone, PartialEq)]
pub struct LineOrders {
    /// `K_i` per base.
    pub orders: Vec<i64>,
    /// Largest line frequency, in units of VC.
    pub cutoff_vc: f64,
}

/// The default line set of `bases` (names as [`super::excitation::bases`] gives them).
pub fn default_orders(bases: &[Base], balls: u32, harmonics: usize) -> LineOrders {
    let k = harmonics as i64;
    if bases.iter().any(|b| b.name == "BSF") {
        let orders = bases
            .iter()
            .map(|b| match b.name {
                "FTF" => 2 * i64::from(balls),
                "1X" => 2,
                _ => 4,
            })
            .collect();
        LineOrders {
            orders,
            cutoff_vc: 3.0,
        }
    } else {
        // 1X orders reach BPFI ± 4X (BPFI = Nb·1X − VC).
        let orders = bases
            .iter()
            .map(|b| {
                if b.name == "1X" {
                    k.max(i64::from(balls) + 4)
                } else {
                    k
                }
            })
            .collect();
        LineOrders {
            orders,
            cutoff_vc: harmonics as f64,
        }
    }
}

/// Most lines a fit takes (bounds the least-squares cost: 2·lines + 1 unknowns per direction).
pub const MAX_LINES: usize = 600;

/// The line set: every `k` with `|k_i| ≤ orders[i]` and `0 < Σ k_i·rates[i] ≤ cutoff` (rates
/// and cut-off in one unit), the representative of each ± pair with positive frequency, sorted
/// by frequency.
pub fn line_set(rates: &[f64], o: &LineOrders) -> Vec<Vec<i64>> {
    let d = rates.len();
    let mut out: Vec<(f64, Vec<i64>)> = Vec::new();
    let mut k = vec![0i64; d];
    let mut idx: Vec<i64> = o.orders.iter().map(|&m| -m).collect();
    loop {
        k.copy_from_slice(&idx);
        let f: f64 = k.iter().zip(rates).map(|(&a, &r)| a as f64 * r).sum();
        if f > 1e-9 && f <= o.cutoff_vc * (1.0 + 1e-12) {
            out.push((f, k.clone()));
        }
        // Next index vector (odometer).
        let mut i = 0;
        loop {
            if i == d {
                out.sort_by(|a, b| a.0.total_cmp(&b.0));
                return out.into_iter().map(|p| p.1).collect();
            }
            idx[i] += 1;
            if idx[i] > o.orders[i] {
                idx[i] = -o.orders[i];
                i += 1;
            } else {
                break;
            }
        }
    }
}

/// A fitted line spectrum (lengths in units of `L`, time `s = Ωt` from the model's t = 0).
#[derive(Debug, Clone, PartialEq)]
pub struct LineFit {
    /// The lines' integer vectors.
    pub k: Vec<Vec<i64>>,
    /// Their frequencies in units of Ω (`k·rates`).
    pub freq: Vec<f64>,
    /// Mean of X and Y.
    pub mean: [f64; 2],
    /// Per line `[x cos, x sin, y cos, y sin]`.
    pub coef: Vec<[f64; 4]>,
    /// RMS of the fit's residual over the record, max of the two directions.
    pub residual_rms: f64,
}

/// A fit is an answer on its line set only when its RMS residual is at most this fraction of
/// its RMS level: 1 % of the record's power outside the set. Measured on the study's bearing:
/// 1e-5–1e-3 for the responses the torus HB also finds (inner race + unbalance, 4055 rpm:
/// residual ~1e-5 δ0 beside a level ~0.1 δ0), ~5 where the response is not quasi-periodic on
/// the set (1000 rpm: 1.9 beside 0.34).
pub const FIT_RESIDUAL_REL: f64 = 0.1;

impl LineFit {
    /// RMS of `X − mean`, `Y − mean`: `√(Σ (c² + s²)/2)` per direction.
    pub fn rms(&self) -> [f64; 2] {
        let mut s = [0.0f64; 2];
        for c in &self.coef {
            s[0] += 0.5 * (c[0] * c[0] + c[1] * c[1]);
            s[1] += 0.5 * (c[2] * c[2] + c[3] * c[3]);
        }
        [s[0].sqrt(), s[1].sqrt()]
    }

    /// The larger of the two [`LineFit::rms`].
    pub fn level(&self) -> f64 {
        let r = self.rms();
        r[0].max(r[1])
    }

    /// Whether the residual is small against the level ([`FIT_RESIDUAL_REL`]).
    pub fn follows_response(&self) -> bool {
        self.residual_rms <= FIT_RESIDUAL_REL * self.level()
    }

    /// `(X, Y)` at time `s`.
    pub fn eval(&self, s: f64) -> [f64; 2] {
        let mut x = self.mean;
        for (f, c) in self.freq.iter().zip(&self.coef) {
            let (sn, cs) = (f * s).sin_cos();
            x[0] += c[0] * cs + c[1] * sn;
            x[1] += c[2] * cs + c[3] * sn;
        }
        x
    }

    /// `(X', Y')` (derivative in `s`) at time `s`.
    pub fn eval_rate(&self, s: f64) -> [f64; 2] {
        let mut v = [0.0; 2];
        for (f, c) in self.freq.iter().zip(&self.coef) {
            let (sn, cs) = (f * s).sin_cos();
            v[0] += f * (-c[0] * sn + c[1] * cs);
            v[1] += f * (-c[2] * sn + c[3] * cs);
        }
        v
    }
}

/// Least squares of `samples` (`(s, X, Y)`) on the mean and the lines of frequencies `freq`
/// (normal equations, Cholesky; `None` when they are singular, i.e. the record cannot resolve
/// two lines).
pub fn fit(samples: &[[f64; 3]], k: &[Vec<i64>], freq: &[f64]) -> Option<LineFit> {
    let p = 1 + 2 * freq.len();
    let mut ata = DMatrix::<f64>::zeros(p, p);
    let mut atb = DMatrix::<f64>::zeros(p, 2);
    let mut row = vec![0.0; p];
    for q in samples {
        row[0] = 1.0;
        for (i, f) in freq.iter().enumerate() {
            let (sn, cs) = (f * q[0]).sin_cos();
            row[1 + 2 * i] = cs;
            row[2 + 2 * i] = sn;
        }
        for a in 0..p {
            let ra = row[a];
            atb[(a, 0)] += ra * q[1];
            atb[(a, 1)] += ra * q[2];
            for b in a..p {
                ata[(a, b)] += ra * row[b];
            }
        }
    }
    for a in 0..p {
        for b in 0..a {
            ata[(a, b)] = ata[(b, a)];
        }
    }
    let ch = ata.cholesky()?;
    let sol = ch.solve(&atb);
    let coef = (0..freq.len())
        .map(|i| {
            [
                sol[(1 + 2 * i, 0)],
                sol[(2 + 2 * i, 0)],
                sol[(1 + 2 * i, 1)],
                sol[(2 + 2 * i, 1)],
            ]
        })
        .collect();
    let mut f = LineFit {
        k: k.to_vec(),
        freq: freq.to_vec(),
        mean: [sol[(0, 0)], sol[(0, 1)]],
        coef,
        residual_rms: 0.0,
    };
    let mut ss = [0.0f64; 2];
    for q in samples {
        let v = f.eval(q[0]);
        ss[0] += (q[1] - v[0]).powi(2);
        ss[1] += (q[2] - v[1]).powi(2);
    }
    let n = samples.len().max(1) as f64;
    f.residual_rms = (ss[0] / n).sqrt().max((ss[1] / n).sqrt());
    Some(f)
}

/// The result of [`rk_fit`].
#[derive(Debug, Clone, PartialEq)]
pub struct RkFit {
    /// The fitted line spectrum of the last block.
    pub fit: LineFit,
    /// VC periods integrated (transient and record).
    pub periods: usize,
    /// The last prediction error on the section (max norm, units of `L`).
    pub section_change: f64,
    /// Whether it met the tolerance.
    pub converged: bool,
    /// The state `[X, Y, X', Y']` at the end, and the period index it is at.
    pub end_state: ([f64; 4], u64),
}

/// Longest block [VC periods].
pub const MAX_BLOCK: usize = 2000;

/// Settings of [`rk_fit`].
#[derive(Debug, Clone, PartialEq)]
pub struct RkFitOptions {
    /// The line set.
    pub orders: LineOrders,
    /// VC periods per block (the record of one fit); 0: from the closest two lines.
    pub block: usize,
    /// Samples per VC period in a block.
    pub per_period: usize,
    /// Stationarity tolerance on the section prediction (units of `L`).
    pub tol: f64,
    /// Period cap (transient included).
    pub max_periods: usize,
    /// Integrator tolerances.
    pub rk: RkOptions,
    /// No stationarity test before the homogeneous solution has decayed by this factor at the
    /// linear damping rate: [`SETTLE_COLD`] from the static equilibrium, [`SETTLE_WARM`] from
    /// the end state of a nearby speed's RK answer.
    pub settle: f64,
}

/// [`RkFitOptions::settle`] from a start far from the attractor (the static equilibrium, or
/// the state a torus answer's lines give): the start's error, up to the response's level, decays
/// to 1e-4 of it.
pub const SETTLE_COLD: f64 = 1e-4;
/// [`RkFitOptions::settle`] from the end state of the RK answer at the previous speed of a
/// sweep, a state on its attractor: the attractor moves by ~1 % of its level over a 10 rpm step
/// (the forcing scales with the speed squared, 2·10/1000 at 1000 rpm), so a decay by 1e-2
/// leaves 1e-4 of the level, as [`SETTLE_COLD`] does from a cold start.
pub const SETTLE_WARM: f64 = 1e-2;

/// The steady state of `nd` (a general excitation) with the line set of `bases`: from `start`
/// at period `start_period`, blocks of `o.block` periods until a block's fit predicts the next
/// block's section points to `o.tol`. `None` when the integration fails (or is cancelled).
pub fn rk_fit(
    nd: &Nondim,
    bases: &[Base],
    start: [f64; 4],
    start_period: u64,
    o: &RkFitOptions,
) -> Option<RkFit> {
    rk_fit_predicted(nd, bases, start, start_period, o, None)
}

/// [`rk_fit`] whose first block is tested against `predictor`'s lines, continued in time, as a
/// later block is against its predecessor's fit: a sweep's fallback from the previous speed's
/// end state passes the predictor of the previous speed's last block (the lines' frequencies
/// in VC units are the same at every speed), so a record that is stationary at the fit's
/// accuracy needs one block instead of two.
pub fn rk_fit_predicted(
    nd: &Nondim,
    bases: &[Base],
    start: [f64; 4],
    start_period: u64,
    o: &RkFitOptions,
    predictor: Option<&LineFit>,
) -> Option<RkFit> {
    let vc = bases
        .iter()
        .find(|b| b.name == "VC")
        .map(|b| b.hz)
        .unwrap_or_else(|| {
            // VC = Nb·FTF.
            bases[0].hz * nd.balls as f64
        });
    let rates: Vec<f64> = bases.iter().map(|b| b.hz / vc).collect();
    let mut lines = line_set(&rates, &o.orders);
    lines.truncate(MAX_LINES);
    let freq: Vec<f64> = lines
        .iter()
        .map(|k| k.iter().zip(&rates).map(|(&a, &r)| a as f64 * r).sum())
        .collect();
    // A block must resolve the two closest lines (a record of 3/Δf periods separates lines Δf
    // apart well enough for the normal equations), within bounds.
    let block = if o.block > 0 {
        o.block
    } else {
        let mut f = freq.clone();
        f.insert(0, 0.0);
        f.sort_by(|a, b| a.total_cmp(b));
        let gap = f
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(f64::INFINITY, f64::min);
        ((3.0 / gap).ceil() as usize).clamp(16, MAX_BLOCK)
    };
    let o = &RkFitOptions { block, ..o.clone() };
    let mut it = Integrator::new(nd, o.rk);
    it.set_periods(start_period);
    let mut y = [0.0; MAXD];
    y[..4].copy_from_slice(&start);
    let times: Vec<f64> = (0..o.per_period)
        .map(|i| TAU * i as f64 / o.per_period as f64)
        .collect();
    let record = |it: &mut Integrator, y: &mut [f64; MAXD]| -> Option<Vec<[f64; 3]>> {
        let mut out = Vec::with_capacity(o.block * o.per_period);
        for _ in 0..o.block {
            let t0 = it.time();
            let pts = it.period_at(y, 4, &times)?;
            for (t, p) in times.iter().zip(pts) {
                out.push([t0 + t, p[0], p[1]]);
            }
        }
        Some(out)
    };
    // No stationarity test before the homogeneous solution has decayed by `settle` at the
    // linear damping rate (e^{−πζ} per VC period): a poor fit's 4×RMS limit must not pass a
    // transient.
    let min_periods = if nd.zeta > 0.0 {
        (((1.0 / o.settle).ln() / (PI * nd.zeta)).ceil() as usize).min(o.max_periods / 2)
    } else {
        o.max_periods / 2
    };
    let mut prev: Option<LineFit> = predictor.cloned();
    let mut periods = 0usize;
    let mut change = f64::INFINITY;
    loop {
        let rec = record(&mut it, &mut y)?;
        periods += o.block;
        if let Some(p) = &prev {
            change = rec
                .iter()
                .step_by(o.per_period)
                .map(|q| {
                    let v = p.eval(q[0]);
                    (v[0] - q[1]).abs().max((v[1] - q[2]).abs())
                })
                .fold(0.0, f64::max);
        }
        let f = fit(&rec, &lines, &freq)?;
        // Stationary when the previous block's lines predict this block's section to the
        // tolerance, or to 4× the fit's RMS residual when that is larger: a line set that
        // cannot follow the response to `tol` is stationary at its own accuracy, and the max
        // over a block's ~100 section points of a residual is 2.5–3 times its RMS (measured:
        // 2.7× for unbalance alone at 4055 rpm with the orders (8, 8)).
        let limit = o.tol.max(4.0 * f.residual_rms);
        if (periods >= min_periods && change <= limit) || periods + o.block > o.max_periods {
            return Some(RkFit {
                fit: f,
                periods,
                section_change: change,
                converged: change <= limit,
                // The period index counted, not `time / 2π` rounded down (which can lose one).
                end_state: ([y[0], y[1], y[2], y[3]], start_period + periods as u64),
            });
        }
        prev = Some(f);
    }
}

/// Stationarity tolerance of the solve's RK fit (units of `L`): the section points predicted
/// by one block's lines agree with the next block's to this.
pub const SOLVE_FIT_TOL: f64 = 1e-5;
/// Period cap of the solve's RK fit (bounds a request's cost).
pub const SOLVE_FIT_MAX_PERIODS: usize = 4000;

/// `Solve` for a model beyond the study's form: the torus HB (torus.rs, E28) first, answered
/// as `Method::Hb` with its lines, truncation estimate, residual norm and Newton iterations;
/// when its Newton does not converge (or its default set exceeds the limits) the RK fit below,
/// with `fallback_reason` saying why. A set the caller asked for (`line_orders`,
/// `line_cutoff_vc`) beyond the limits is a 422 naming the figure, not a fallback.
pub fn solve_general(
    spec: &SolveSpec,
    prev: Option<&Solution>,
) -> Result<(Solution, Vec<Base>, LineFit)> {
    let g = solve_general_with(spec, prev, &Retry::default())?;
    Ok((g.solution, g.bases, g.lines))
}

/// Where a sweep's RK fallback starts (torus_sweep.rs): the end state `[X, Y, X', Y']` of the
/// RK answer at the previous speed, a state on its attractor, at the start of VC period
/// `period`. The bases' phases at `s = 2π·period` are the same at every speed (their ratios to
/// VC are constants of the geometry), so the integration goes on at that period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RkStart {
    /// The state.
    pub state: [f64; 4],
    /// The VC period index it is at.
    pub period: u64,
    /// The speed it was reached at [rpm].
    pub from_rpm: f64,
}

/// How a sweep solves a speed (torus_sweep.rs): the RK fallback's start (`None`: from
/// `prev`'s lines at `t = 0`, or the static equilibrium). The torus route is a single solve's.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Retry {
    /// The RK fallback's start.
    pub rk_start: Option<RkStart>,
}

/// The answer of [`solve_general_with`].
#[derive(Debug, Clone, PartialEq)]
pub struct General {
    /// The answer.
    pub solution: Solution,
    /// Its bases.
    pub bases: Vec<Base>,
    /// Its lines.
    pub lines: LineFit,
    /// An RK answer's end state (the next speed's [`Retry::rk_start`]).
    pub end_state: Option<RkStart>,
}

/// [`solve_general`] with a sweep's [`Retry`].
pub fn solve_general_with(
    spec: &SolveSpec,
    prev: Option<&Solution>,
    retry: &Retry,
) -> Result<General> {
    let o = &spec.options;
    let topts = super::torus::TorusOptions {
        harmonics: o.harmonics,
        orders: o.line_orders.clone(),
        cutoff_vc: o.line_cutoff_vc,
        band: false,
    };
    let prev_lines = prev.and_then(|p| p.fit.as_deref()).map(|f| &f.1);
    let tr = super::torus::solve(&spec.model, spec.speed_rpm, &topts, prev_lines);
    let reason = match tr {
        Ok(ts) if ts.converged => {
            let (solution, bases, lines) = torus_answer(spec, ts);
            return Ok(General {
                solution,
                bases,
                lines,
                end_state: None,
            });
        }
        Ok(ts) => ts
            .reason
            .unwrap_or_else(|| "torus Newton did not converge".into()),
        Err(EngineError::Numerical(m)) if o.line_orders.is_none() && o.line_cutoff_vc.is_none() => {
            m
        }
        Err(e) => return Err(e),
    };
    let mut g = rk_fit_from(spec, prev, retry.rk_start.as_ref())?;
    g.solution.fallback_reason = Some(reason);
    Ok(g)
}

/// The mean and the pure VC harmonics (`h·VC`, `h = 1..K`) of `lines` in the HB layout.
fn vc_coefficients(bases: &[Base], balls: u32, k: usize, lines: &LineFit) -> Vec<f64> {
    // The VC direction: e_VC, or Nb·e_FTF with a ball defect.
    let vc_k: Vec<i64> = bases
        .iter()
        .map(|b| match b.name {
            "VC" => 1,
            "FTF" => i64::from(balls),
            _ => 0,
        })
        .collect();
    let per = 2 * k + 1;
    let mut z = vec![0.0; 2 * per];
    z[0] = lines.mean[0];
    z[per] = lines.mean[1];
    for h in 1..=k {
        let target: Vec<i64> = vc_k.iter().map(|&a| a * h as i64).collect();
        if let Some(i) = lines.k.iter().position(|kk| *kk == target) {
            let c = lines.coef[i];
            z[2 * h - 1] = c[0];
            z[2 * h] = c[1];
            z[per + 2 * h - 1] = c[2];
            z[per + 2 * h] = c[3];
        }
    }
    z
}

fn torus_answer(
    spec: &SolveSpec,
    ts: super::torus::TorusSolution,
) -> (Solution, Vec<Base>, LineFit) {
    let nd = Nondim::new(&spec.model, spec.speed_rpm);
    let k = spec.options.harmonics;
    let z = vc_coefficients(&ts.bases, spec.model.bearing.balls, k, &ts.lines);
    let sol = Solution {
        speed_rpm: spec.speed_rpm,
        nondim: nd,
        harmonics: k,
        coefficients: z,
        converged: true,
        termination: Termination::Converged,
        iterations: ts.iterations,
        total_iterations: ts.total_iterations,
        residual_norm: ts.residual_norm,
        route: if ts.continued {
            Route::DepthContinuation
        } else {
            Route::Static
        },
        method: Method::Hb,
        stability: None,
        truncation_estimate: Some(ts.truncation_estimate),
        fit: Some(Box::new((ts.bases.clone(), ts.lines.clone()))),
        fallback_reason: None,
        speed_slope: None,
    };
    (sol, ts.bases, ts.lines)
}

/// The RK route of a model beyond the study's form: [`rk_fit`] from the static equilibrium with
/// the default line set; `coefficients` hold the mean and the lines that are pure VC harmonics
/// (`k = h·VC`, `h = 1..K`), `residual_norm` the fit's RMS residual, `iterations` the VC
/// periods integrated, `converged` the stationarity test. With `prev` (the answer at a nearby
/// speed of the same model, e.g. a sweep's previous point) the integration starts from the state
/// its lines give at `t = 0` instead of the static equilibrium.
pub fn rk_fit_general(
    spec: &SolveSpec,
    prev: Option<&Solution>,
) -> Result<(Solution, Vec<Base>, LineFit)> {
    let g = rk_fit_from(spec, prev, None)?;
    Ok((g.solution, g.bases, g.lines))
}

/// [`rk_fit_general`], from `start` when given (a sweep's previous RK end state, with the
/// shorter settling [`SETTLE_WARM`]), else from `prev`'s lines or the static equilibrium.
fn rk_fit_from(
    spec: &SolveSpec,
    prev: Option<&Solution>,
    warm: Option<&RkStart>,
) -> Result<General> {
    let nd = Nondim::new(&spec.model, spec.speed_rpm);
    let kin = super::kinematics::Frequencies::new(&spec.model.bearing, spec.speed_rpm);
    let bases = super::excitation::bases(&spec.model, &kin);
    let k = spec.options.harmonics;
    let orders = default_orders(&bases, spec.model.bearing.balls, k);
    let cutoff = orders.cutoff_vc;
    let st = super::solve::static_equilibrium(&nd, spec.options.samples);
    let opts = RkFitOptions {
        orders,
        block: 0,
        per_period: ((4.0 * cutoff).ceil() as usize).max(16),
        tol: SOLVE_FIT_TOL,
        max_periods: SOLVE_FIT_MAX_PERIODS,
        rk: RkOptions::default(),
        settle: if warm.is_some() {
            SETTLE_WARM
        } else {
            SETTLE_COLD
        },
    };
    let (start, period) = match (warm, prev.and_then(|p| p.fit.as_deref())) {
        (Some(w), _) => (w.state, w.period),
        (None, Some((_, lf))) => {
            let (x, v) = (lf.eval(0.0), lf.eval_rate(0.0));
            ([x[0], x[1], v[0], v[1]], 0)
        }
        (None, None) => ([st.z[0], st.z[1], 0.0, 0.0], 0),
    };
    // From the previous fallback's end state, its last block's lines predict the first block.
    let predictor = warm
        .and(prev)
        .filter(|p| p.method == Method::RkFit)
        .and_then(|p| p.fit.as_deref())
        .map(|f| &f.1);
    let r = rk_fit_predicted(&nd, &bases, start, period, &opts, predictor);
    let r = r.ok_or_else(|| {
        super::cancel::check().err().unwrap_or_else(|| {
            EngineError::Numerical(
                "time integration or line fit failed (state not finite or lines unresolved)".into(),
            )
        })
    })?;
    let z = vc_coefficients(&bases, spec.model.bearing.balls, k, &r.fit);
    // Stationary and small residual against the level (module doc).
    let converged = r.converged && r.fit.follows_response();
    let sol = Solution {
        speed_rpm: spec.speed_rpm,
        nondim: nd,
        harmonics: k,
        coefficients: z,
        converged,
        termination: if converged {
            Termination::Converged
        } else {
            Termination::MaxIterations
        },
        iterations: r.periods,
        total_iterations: r.periods,
        residual_norm: r.fit.residual_rms,
        route: Route::Integration,
        method: Method::RkFit,
        stability: None,
        truncation_estimate: None,
        fit: Some(Box::new((bases.clone(), r.fit.clone()))),
        fallback_reason: None,
        speed_slope: None,
    };
    Ok(General {
        solution: sol,
        bases,
        lines: r.fit,
        end_state: Some(RkStart {
            state: r.end_state.0,
            period: r.end_state.1,
            from_rpm: spec.speed_rpm,
        }),
    })
}
