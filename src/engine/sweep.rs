//! Run-up / run-down sweeps by pseudo-arclength continuation in speed (MODEL.md §5, §8),
//! with fold detection, jumps found by time integration, Floquet stability along the branch,
//! resonance peaks refined between grid speeds, and the linearised estimate E17–E20.
//!
//! A pass (up or down) follows the branch it starts on with a tangent predictor and a Newton
//! corrector on the extended system `[R(z, p) = 0, tᵀ(u − u_pred) = 0]`, `u = (z, p/ρ)`; the
//! step adapts to the corrector's effort. Every requested speed the branch crosses is solved
//! exactly (Newton at fixed speed from the interpolated path) and handed to the observer at
//! once. When `dp/ds` changes sign the branch has folded: a real run-up or run-down cannot
//! follow it back, so the pass integrates E12 in time from the state at the fold, just past
//! the fold speed, and continues on the branch the transient lands on, reporting the jump.
//! A point whose orbit is unstable without a fold (a multiplier leaving through −1: period
//! doubling; a complex pair: a torus) is reported as such, after a time integration from it
//! confirms that the transient leaves the orbit.
//!
//! At a period doubling the pass switches to the period-2 branch (MODEL.md E30, [`super::period`])
//! instead of stopping there: the speed is answered with the period-2ν orbit (`period` 2ν, its
//! coefficients harmonics of `Ω/2ν`, its multipliers those of the 2ν-period map), found from
//! the period-ν orbit along the Floquet eigenvector of its multiplier beyond −1 and followed
//! from speed to speed by Newton from the previous period-2ν orbit; if it doubles again, on to
//! period 4ν (up to [`super::model::MAX_PERIOD`]). The continuation itself stays on the
//! period-ν branch, so the pass comes back to period ν exactly where the period-ν orbit is
//! stable again (its multiplier back inside the unit circle through −1), which is where the
//! doubled branch merges into it (its half-harmonics vanish, [`super::period::is_merged`]: a
//! merged period-2ν solution is never reported as one). Every switch is in the summary's
//! `period_switches` with its trigger.

use super::attractor::{self, AttractorClass};
use super::contact::Grid;
use super::error::{EngineError, Result};
use super::hb::lu::Lu;
use super::hb::{norm, Hb, NewtonOptions};
use super::model::{validate_speed, Model, Nondim, SolverOptions};
use super::period::{self, Doubled};
use super::solve::{self, stability_from_monodromy, state_at_zero, SolveSpec, Stability};
use nalgebra::DMatrix;
use std::cell::RefCell;
use std::sync::atomic::{AtomicBool, Ordering};

/// Sweep direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// Run-up: increasing speed.
    Up,
    /// Run-down.
    Down,
    /// Run-up then run-down from where the run-up ended.
    UpDown,
}

/// One pass's direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pass {
    /// Increasing speed.
    Up,
    /// Decreasing speed.
    Down,
}

impl Pass {
    /// `"up"` / `"down"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Pass::Up => "up",
            Pass::Down => "down",
        }
    }
    fn sign(self) -> f64 {
        match self {
            Pass::Up => 1.0,
            Pass::Down => -1.0,
        }
    }
}

/// What to sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepSpec {
    /// The model.
    pub model: Model,
    /// HB options.
    pub options: SolverOptions,
    /// First speed [rpm].
    pub from_rpm: f64,
    /// Last speed [rpm].
    pub to_rpm: f64,
    /// Grid step [rpm] (> 0).
    pub step_rpm: f64,
    /// Direction.
    pub direction: Direction,
}

/// Why a point's orbit is not a stable VC-periodic response.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Instability {
    /// A real multiplier beyond +1 (the middle branch between two folds).
    Fold,
    /// A real multiplier beyond −1: period doubling.
    PeriodDoubling,
    /// A complex pair outside the unit circle: a torus (quasi-periodic response).
    Torus,
}

impl Instability {
    /// Stable lower-case name.
    pub fn as_str(self) -> &'static str {
        match self {
            Instability::Fold => "fold",
            Instability::PeriodDoubling => "period_doubling",
            Instability::Torus => "torus",
        }
    }
}

/// One answered speed.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPoint {
    /// Speed [rpm].
    pub speed_rpm: f64,
    /// The pass it belongs to.
    pub pass: Pass,
    /// Newton met the tolerance.
    pub converged: bool,
    /// Floquet stability of the orbit (None when not converged).
    pub stability: Option<Stability>,
    /// Why the orbit is unstable, when it is.
    pub instability: Option<Instability>,
    /// For an unstable orbit: whether a time integration from it left it (confirmation).
    pub confirmed_by_integration: Option<bool>,
    /// The branch number within the pass (0, then +1 after each jump).
    pub branch: usize,
    /// HB coefficients (K harmonics, HB layout).
    pub coefficients: Vec<f64>,
    /// Harmonics K.
    pub harmonics: usize,
    /// Newton iterations at this speed.
    pub iterations: usize,
    /// Residual norm.
    pub residual_norm: f64,
    /// An explanation when not converged.
    pub reason: Option<String>,
    /// HB truncation estimate of the orbit (see `Hb::truncation_estimate`); above 1e-2 the
    /// point deserves more harmonics.
    pub truncation_estimate: Option<f64>,
    /// The orbit's period ν in VC periods (E30): `coefficients` are `harmonics` harmonics of
    /// `Ω/ν`, `stability` is the period-ν map's.
    pub period: usize,
    /// Where no periodic orbit is stable here (not converged, or converged but unstable with
    /// no stable period-2ν orbit above it): the attractor a time integration goes to (E31–E32,
    /// [`attractor::characterise`]), from the state the sweep's own integration reached.
    pub attractor: Option<SweepAttractor>,
}

/// The attractor of a sweep point without a stable periodic orbit.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepAttractor {
    /// Period-p, quasi-periodic, chaotic or unknown.
    pub class: AttractorClass,
    /// λ1 [1/s].
    pub lyapunov_per_s: Option<f64>,
    /// The spread of λ1's running estimate [1/s].
    pub lyapunov_spread: Option<f64>,
    /// The second frequency of a torus [Hz].
    pub second_frequency_hz: Option<f64>,
    /// Why `unknown`, or a caveat.
    pub reason: Option<String>,
    /// VC periods discarded as transient: the characterisation's, plus those of the sweep's
    /// jump integration it went on from (when that one had already settled on a periodic
    /// section its transient is skipped; when not, those periods count towards its minimum).
    pub transient_periods: usize,
}

/// The state at `s = 0` of the period-ν orbit `z` (`k` harmonics) in E12's time `s = Ωt`.
fn vc_state(z: &[f64], k: usize, nu: usize) -> [f64; 4] {
    let mut st = state_at_zero(z, k);
    st[2] /= nu as f64;
    st[3] /= nu as f64;
    st
}

impl SweepPoint {
    /// Stable and converged.
    pub fn stable(&self) -> bool {
        self.converged && self.stability.as_ref().is_some_and(|s| s.stable)
    }
    /// Amplitude of harmonic `k` (1-based) of direction `d`.
    pub fn amplitude(&self, d: usize, k: usize) -> f64 {
        amplitude(&self.coefficients, self.harmonics, d, k)
    }
}

fn max_amplitude(z: &[f64], k: usize) -> f64 {
    (0..2)
        .flat_map(|d| (1..=k).map(move |h| (d, h)))
        .fold(0.0f64, |m, (d, h)| m.max(amplitude(z, k, d, h)))
}

fn amplitude(z: &[f64], kk: usize, d: usize, k: usize) -> f64 {
    let per = 2 * kk + 1;
    z[d * per + 2 * k - 1].hypot(z[d * per + 2 * k])
}

/// A switch of the reported orbit between a period-ν and a period-ν' branch.
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodSwitch {
    /// The pass.
    pub pass: Pass,
    /// The first speed answered on the new branch [rpm].
    pub speed_rpm: f64,
    /// Period before (VC periods).
    pub from_period: usize,
    /// Period after.
    pub to_period: usize,
    /// What triggered it.
    pub reason: String,
}

/// A fold (saddle-node) of the branch.
#[derive(Debug, Clone, PartialEq)]
pub struct Fold {
    /// Speed of the turning point [rpm].
    pub speed_rpm: f64,
    /// The pass that met it.
    pub pass: Pass,
}

/// A jump at a fold to the branch the transient lands on.
#[derive(Debug, Clone, PartialEq)]
pub struct Jump {
    /// The pass.
    pub pass: Pass,
    /// Fold speed where the branch ended [rpm].
    pub from_rpm: f64,
    /// Speed where the new branch was picked up [rpm].
    pub to_rpm: f64,
    /// Largest harmonic amplitude (either direction) before the jump.
    pub amplitude_before: f64,
    /// Largest harmonic amplitude after.
    pub amplitude_after: f64,
    /// Periods of the time integration that found the new branch.
    pub periods_integrated: usize,
}

/// The kind of a resonance peak.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ResonanceKind {
    /// Harmonic 1 of VC meets a natural frequency.
    Primary,
    /// Harmonic k ≥ 2 of VC meets a natural frequency (k-times super-harmonic).
    Superharmonic,
}

/// A resonance peak on the stable branch.
#[derive(Debug, Clone, PartialEq)]
pub struct Resonance {
    /// Refined speed of the peak [rpm].
    pub speed_rpm: f64,
    /// 0 = x, 1 = y.
    pub direction: usize,
    /// The harmonic of VC (1-based).
    pub harmonic: usize,
    /// Primary or super-harmonic.
    pub kind: ResonanceKind,
    /// Peak amplitude of that harmonic (units of `L`).
    pub amplitude: f64,
    /// The pass it was seen on.
    pub pass: Pass,
    /// Whether the peak is the end of a branch at a fold (a leaning resonance).
    pub at_fold: bool,
    /// The mode (0 = x, 1 = y) whose linearised resonance (E20) it was matched to.
    pub mode: usize,
    /// That linearised estimate [rpm]: `primary_rpm / harmonic`.
    pub linear_rpm: f64,
}

/// The linearised estimate E17–E20 for one direction.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearEstimate {
    /// 0 = x, 1 = y.
    pub direction: usize,
    /// Mean stiffness over a period [N/m] (E17, with k̄ on x).
    pub mean_stiffness_n_per_m: f64,
    /// Period-averaged natural frequency `⟨√(k(t)/m)⟩/2π` [Hz] (E18).
    pub natural_hz: f64,
    /// Shaft speed where VC meets it [rpm] (E20).
    pub primary_rpm: f64,
    /// Where 2·VC, 3·VC, … meet it: `primary_rpm / k`, k = 2..=4.
    pub superharmonic_rpm: Vec<f64>,
}

/// The summary of a sweep.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SweepSummary {
    /// Points handed to the observer.
    pub points: usize,
    /// Peaks along the stable branch, per pass.
    pub resonances: Vec<Resonance>,
    /// Jumps at folds.
    pub jumps: Vec<Jump>,
    /// All folds met.
    pub folds: Vec<Fold>,
    /// E17–E20 beside the nonlinear peaks.
    pub linear_estimates: Vec<LinearEstimate>,
    /// Continuation steps taken (all passes).
    pub continuation_steps: usize,
    /// Points not answered with a converged orbit.
    pub failed_points: usize,
    /// Switches between period-ν branches (period doublings and their reversals), in order.
    pub period_switches: Vec<PeriodSwitch>,
}

/// Checks a speed grid `from..=to` by `step` (a sweep's, or a bifurcation diagram's, E33): both
/// speeds in range, a positive step, `from < to`, and at most `max` speeds, the count's error
/// reading "gives n {unit}; at most max per {of}".
pub fn validate_grid(
    from: f64,
    to: f64,
    step: f64,
    max: usize,
    unit: &str,
    of: &str,
) -> Result<()> {
    validate_speed("from_rpm", from)?;
    validate_speed("to_rpm", to)?;
    if !step.is_finite() || step <= 0.0 {
        return Err(EngineError::invalid(
            "step_rpm",
            format!("must be > 0, got {step}"),
        ));
    }
    if from >= to {
        return Err(EngineError::invalid(
            "to_rpm",
            format!("must exceed from_rpm ({from}), got {to}"),
        ));
    }
    let n = ((to - from) / step).floor() + 1.0;
    if n > max as f64 {
        return Err(EngineError::invalid(
            "step_rpm",
            format!("gives {n} {unit}; at most {max} per {of}"),
        ));
    }
    Ok(())
}

/// The speeds of a valid grid, ascending: `from, from + step, …` up to `to` (included).
pub fn speed_grid(from: f64, to: f64, step: f64) -> Vec<f64> {
    let n = ((to - from) / step + 1e-9).floor() as usize;
    let mut g: Vec<f64> = (0..=n).map(|i| from + i as f64 * step).collect();
    if (g[g.len() - 1] - to).abs() > 1e-9 * to {
        g.push(to);
    }
    g
}

impl SweepSpec {
    /// Validates the sweep: speeds, step, point count (≤ 20 001), model, options.
    pub fn validate(&self) -> Result<()> {
        self.model.validate()?;
        super::excitation::require_study_form(&self.model, "a sweep")?;
        self.options.validate()?;
        validate_grid(
            self.from_rpm,
            self.to_rpm,
            self.step_rpm,
            20_001,
            "points",
            "sweep",
        )?;
        Ok(())
    }

    /// The requested speeds, ascending: `from, from + step, …` up to `to` (included).
    pub fn grid(&self) -> Vec<f64> {
        speed_grid(self.from_rpm, self.to_rpm, self.step_rpm)
    }
}

/// Where a pass ended: the orbit and its speed (the next pass starts there).
type PassEnd = (Vec<f64>, f64);

/// Parameter scale: continuation runs in `p/ρ` so a speed step weighs like a coefficient.
const RHO: f64 = 100.0;

struct Cont<'a> {
    model: &'a Model,
    k: usize,
    /// AFT samples of the continued branch.
    n: usize,
    /// Period ν of the continued branch (the request's `period`).
    period: usize,
    /// The doubled levels 2ν, 4ν, … followed above it where it is period-doubling unstable.
    levels: Vec<Level>,
    /// The period of the orbit last reported in the pass (for [`PeriodSwitch`]).
    shown: usize,
    hb: Hb,
    dim: usize,
    tol: f64,
    opts: NewtonOptions,
    steps: usize,
    /// The last two path points' tangents (the requested speeds' Hermite starts).
    tangents: Option<continuation::Tangents>,
    /// The extended system's factorisation (corrector and tangent), in kept buffers.
    ext: Lu,
}

#[path = "continuation.rs"]
mod continuation;
#[path = "resonance.rs"]
mod resonance;
#[path = "sweep_points.rs"]
mod sweep_points;
#[path = "sweep_transients.rs"]
mod transients;
use super::hb::NewtonOutcome;
use std::collections::VecDeque;
use std::sync::mpsc::Receiver;
use sweep_points::{check, Checked, Job, Points, Problem, Solved};
use transients::{
    characterise_at, integration_from, jump, Prior, JUMP_CHUNK, JUMP_PERIODS,
    JUMP_SECTION_MAX_PERIOD, SETTLED_SECTION,
};

/// One doubled level of the cascade: its HB problem and its last orbit (the next speed's
/// Newton start).
struct Level {
    hb: Hb,
    last: Option<(Vec<f64>, f64)>,
}

/// One converged point of the continuation path.
#[derive(Clone)]
struct PathPoint {
    z: Vec<f64>,
    p: f64,
    /// `None` until asked: only the peak search ([`find_resonances`]) needs a path point's
    /// stability, at its few peak candidates, so it is evaluated there.
    stable: Option<bool>,
    /// The branch's turning point (the end of the branch for this pass).
    fold: bool,
    /// Branch number within the pass.
    branch: usize,
}

impl<'a> Cont<'a> {
    fn nd(&self, p: f64) -> Nondim {
        Nondim::new(self.model, p).with_period(self.period)
    }

    /// The stable orbit of the period-doubling cascade above the period-ν orbit `z` at `p`
    /// (unstable through −1 with stability `st`): level by level, Newton from that level's
    /// orbit at the previous speed (within `reach` rpm), else the start from the parent
    /// ([`period::double_from_parent`]); on to the next level while the orbit found is itself
    /// period-doubling unstable. Returns `(ν', K', orbit)` of the stable level, or the error
    /// naming what the cascade found instead.
    #[allow(clippy::type_complexity)]
    fn follow_doubling(
        &mut self,
        p: f64,
        z: &[f64],
        st: &Stability,
        reach: f64,
    ) -> std::result::Result<(usize, usize, Doubled), String> {
        let mut parent_z = z.to_vec();
        let (mut pk, mut pn) = (self.k, self.n);
        let mut lambda = st.multipliers[0].0;
        let mut parent_nd = self.nd(p);
        let mut best = Err(format!(
            "no period-{} orbit found from it (Floquet-eigenvector start, up to {} periods of the doubled map, then HB)",
            2 * self.period,
            period::DOUBLING_PERIODS
        ));
        let mut level = 0;
        while let Some((k2, n2)) = period::doubled_size(pk, pn) {
            if parent_nd.period * 2 > super::model::MAX_PERIOD {
                break;
            }
            let nd2 = parent_nd.with_period(2);
            if self.levels.len() <= level {
                self.levels.push(Level {
                    hb: Hb::new(&nd2, k2, n2),
                    last: None,
                });
            }
            let opts = self.opts;
            let prev = self.levels[level]
                .last
                .take()
                .filter(|(_, pl)| (pl - p).abs() <= reach);
            self.levels[level].hb.set_speed(&nd2);
            let mut found = prev
                .and_then(|(zl, _)| period::solve_doubled(&mut self.levels[level].hb, &zl, &opts));
            if found.is_none() {
                let m = if level == 0 {
                    self.at(p);
                    self.hb.monodromy(&parent_z)
                } else {
                    self.levels[level - 1].hb.monodromy(&parent_z)
                };
                found = period::double_from_parent(
                    &parent_nd,
                    &parent_z,
                    pk,
                    &m,
                    lambda,
                    &mut self.levels[level].hb,
                    &opts,
                );
            }
            let Some(d) = found else {
                if level > 0 {
                    best = Err(format!(
                        "{}; no period-{} orbit found from that one",
                        best.err().unwrap_or_default(),
                        nd2.period
                    ));
                }
                break;
            };
            self.levels[level].last = Some((d.z.clone(), p));
            let inst = d.stability.as_ref().and_then(classify);
            let next_lambda = d.stability.as_ref().map(|s| s.multipliers[0].0);
            let m = d
                .stability
                .as_ref()
                .map_or(f64::NAN, |s| s.max_floquet_multiplier);
            parent_z = d.z.clone();
            if d.stability.as_ref().is_some_and(|s| s.stable) {
                best = Ok((nd2.period, k2, d));
                break;
            }
            best = Err(format!(
                "the period-{} orbit found from it is unstable ({}, largest multiplier {m:.4})",
                nd2.period,
                inst.map_or("multipliers undetermined", |i| i.as_str())
            ));
            if inst != Some(Instability::PeriodDoubling) {
                break;
            }
            lambda = next_lambda.unwrap_or(-1.0);
            (pk, pn) = (k2, n2);
            parent_nd = nd2;
            level += 1;
        }
        for l in self.levels.iter_mut().skip(level + 1) {
            l.last = None;
        }
        best
    }

    fn at(&mut self, p: f64) {
        let nd = self.nd(p);
        self.hb.set_speed(&nd);
    }

    /// Newton at fixed speed.
    fn fixed(&mut self, p: f64, z0: &[f64]) -> super::hb::NewtonOutcome {
        self.at(p);
        self.hb.newton(z0, &self.opts)
    }

    /// Residual, Jacobian and ∂R/∂(p/ρ) at (z, p).
    fn linearise(&mut self, z: &[f64], p: f64) -> (Vec<f64>, DMatrix<f64>, Vec<f64>) {
        self.at(p);
        let mut r = vec![0.0; self.dim];
        let mut j = DMatrix::zeros(self.dim, self.dim);
        self.hb.evaluate(z, &mut r, Some(&mut j));
        let mut rp = vec![0.0; self.dim];
        self.hb.residual_speed_derivative(z, &r, p, &mut rp);
        rp.iter_mut().for_each(|v| *v *= RHO);
        (r, j, rp)
    }

    /// The unit tangent at a converged (z, p), oriented along `prev` (or with dp > 0).
    fn tangent(&mut self, z: &[f64], p: f64, prev: Option<&[f64]>) -> Option<Vec<f64>> {
        let (_, j, rp) = self.linearise(z, p);
        self.tangent_from(&j, &rp, p, prev)
    }

    /// Corrector on the extended system from the predictor `(zp, pp)` with tangent `t`: the
    /// converged `(z, p)`, the iterations, and the Jacobian and `∂R/∂(p/ρ)` evaluated at the
    /// converged point by the last convergence test (the tangent there reuses them).
    #[allow(clippy::type_complexity)]
    fn correct(
        &mut self,
        zp: &[f64],
        pp: f64,
        t: &[f64],
    ) -> Option<(Vec<f64>, f64, usize, DMatrix<f64>, Vec<f64>)> {
        let n = self.dim;
        let (mut z, mut p) = (zp.to_vec(), pp);
        // Path points need not be exact (every requested speed is re-solved at fixed speed to
        // the full tolerance): 1e-10 relative is plenty for the tangent and the fold test.
        let tol = self.tol.max(1e-10);
        let mut last_step = f64::INFINITY;
        for it in 0..10 {
            let (r, j, rp) = self.linearise(&z, p);
            let rn = norm(&r);
            let scale = self.nd(p).residual_scale();
            if !rn.is_finite() {
                return None;
            }
            let zmax = z.iter().fold(1.0f64, |m, v| m.max(v.abs()));
            if rn <= tol * scale || (last_step <= 1e-13 * zmax && rn <= 1e3 * tol * scale) {
                return Some((z, p, it, j, rp));
            }
            let mut b = vec![0.0; n + 1];
            for i in 0..n {
                b[i] = -r[i];
            }
            let g: f64 = (0..n).map(|i| t[i] * (z[i] - zp[i])).sum::<f64>() + t[n] * (p - pp) / RHO;
            b[n] = -g;
            let dx = self.solve_extended(&j, &rp, t, b)?;
            last_step = dx.amax();
            for i in 0..n {
                z[i] += dx[i];
            }
            p += dx[n] * RHO;
            if p.is_nan() || p <= 0.0 || z.iter().any(|v| !v.is_finite()) {
                return None;
            }
        }
        None
    }

    /// `None` when the multipliers cannot be determined (a non-finite monodromy).
    fn stability(&mut self, z: &[f64], p: f64) -> Option<Stability> {
        self.at(p);
        stability_from_monodromy(&self.hb.monodromy(z))
    }

    fn is_stable(&mut self, z: &[f64], p: f64) -> bool {
        self.stability(z, p).is_some_and(|s| s.stable)
    }
}

/// Why an orbit with stability `st` is unstable (`None` when stable).
pub(crate) fn classify(st: &Stability) -> Option<Instability> {
    if st.stable {
        return None;
    }
    let (re, im) = st.multipliers[0];
    if im.abs() > 1e-9 * re.hypot(im) {
        Some(Instability::Torus)
    } else if re < 0.0 {
        Some(Instability::PeriodDoubling)
    } else {
        Some(Instability::Fold)
    }
}

/// Answers a period-doubling point `pt` of the period-ν branch with the orbit of the cascade
/// above it ([`Cont::follow_doubling`]) and forgets the cascade at any other point. Returns
/// what a switch of the reported period at this point means.
fn doubling(c: &mut Cont<'_>, pt: &mut SweepPoint, reach: f64) -> Option<String> {
    let nu = c.period;
    let pd = pt.instability == Some(Instability::PeriodDoubling)
        && pt.confirmed_by_integration == Some(true);
    let largest = |s: &Option<Stability>| s.as_ref().map_or(f64::NAN, |s| s.max_floquet_multiplier);
    if !pd {
        c.levels.iter_mut().for_each(|l| l.last = None);
        let m = largest(&pt.stability);
        return Some(match pt.instability {
            None => format!(
                "the period-{nu} orbit is stable again (largest multiplier {m:.4}): the doubled branch merged back into it"
            ),
            Some(i) => format!(
                "the period-{nu} orbit is no longer period-doubling unstable ({}, largest multiplier {m:.4})",
                i.as_str()
            ),
        });
    }
    let st = pt.stability.clone()?;
    let lambda = st.multipliers[0].0;
    match c.follow_doubling(pt.speed_rpm, &pt.coefficients, &st, reach) {
        Ok((nu2, k2, d)) => {
            let (sub, _) = period::subharmonic_amplitude(&d.z, k2, 2);
            let m2 = largest(&d.stability);
            pt.period = nu2;
            pt.harmonics = k2;
            pt.coefficients = d.z;
            pt.stability = d.stability;
            pt.instability = None;
            pt.confirmed_by_integration = None;
            pt.iterations = d.iterations;
            pt.residual_norm = d.residual_norm;
            pt.truncation_estimate = d.truncation_estimate;
            Some(format!(
                "period doubling: the period-{nu} orbit has the multiplier {lambda:.4} beyond -1; the period-{nu2} orbit found from it has half-harmonics up to {sub:.3e} (units of L) and largest multiplier {m2:.4}"
            ))
        }
        Err(why) => {
            pt.reason = Some(format!(
                "period doubling (multiplier {lambda:.4}) without a stable period-2^n orbit above it: {why}"
            ));
            None
        }
    }
}

/// The linearised estimate E17–E20 from the static equilibrium (speed-independent).
pub fn linear_estimates(model: &Model, samples: usize) -> Vec<LinearEstimate> {
    let rpm_ref = 1000.0;
    let nd = Nondim::new(model, rpm_ref);
    let st = solve::static_equilibrium(&nd, samples);
    let n = samples.max(64);
    let grid = Grid::new(&nd, n);
    let x = vec![st.z[0]; n];
    let y = vec![st.z[1]; n];
    let mut out = super::contact::Samples::new(n);
    grid.eval(&x, &y, &mut out, true);
    // Nondimensional stiffness k·L/(mΩ²)... back to N/m: k = k_nd · mΩ².
    let m = model.rotor.mass_kg;
    let mo2 = m * nd.omega * nd.omega;
    let kin = super::kinematics::Frequencies::new(&model.bearing, rpm_ref);
    let vc_per_rpm = kin.vc_hz / rpm_ref;
    let kbar = model.rotor.extra_horizontal_stiffness_n_per_m;
    [(0usize, &out.kxx, kbar), (1usize, &out.kyy, 0.0)]
        .into_iter()
        .map(|(d, ks, extra)| {
            let kd: Vec<f64> = ks.iter().map(|k| k * mo2 + extra).collect();
            let mean = kd.iter().sum::<f64>() / n as f64;
            let wn = kd.iter().map(|k| (k.max(0.0) / m).sqrt()).sum::<f64>() / n as f64;
            let fn_hz = wn / (2.0 * std::f64::consts::PI);
            let primary = fn_hz / vc_per_rpm;
            LinearEstimate {
                direction: d,
                mean_stiffness_n_per_m: mean,
                natural_hz: fn_hz,
                primary_rpm: primary,
                superharmonic_rpm: (2..=4).map(|k| primary / k as f64).collect(),
            }
        })
        .collect()
}

/// Runs the sweep, handing each point to `observer` as soon as it is solved; stops with
/// [`EngineError::Cancelled`] between points when `cancel` is raised. On this thread alone:
/// [`sweep_on`] with one thread.
pub fn sweep(
    spec: &SweepSpec,
    observer: &mut dyn FnMut(&SweepPoint),
    cancel: &AtomicBool,
) -> Result<SweepSummary> {
    sweep_on(spec, observer, cancel, 1)
}

/// [`sweep`] on `threads` threads (this one included, at least one): the requested speeds'
/// fixed-speed solves and the attractor characterisations of the points without a stable
/// periodic orbit run on the others while the continuation goes on (`sweep_points.rs`). The
/// same points in the same order and the same summary, bit for bit, whatever `threads`; each
/// point reaches `observer` once it and every point before it are complete.
pub fn sweep_on(
    spec: &SweepSpec,
    observer: &mut dyn FnMut(&SweepPoint),
    cancel: &AtomicBool,
    threads: usize,
) -> Result<SweepSummary> {
    spec.validate()?;
    if let Some(tol) = spec.options.truncation_tolerance {
        return super::autok::sweep_to_tolerance(spec, tol, observer, cancel, threads);
    }
    std::thread::scope(|scope| {
        let o = &spec.options;
        let problem = Problem {
            model: &spec.model,
            period: o.period,
            k: o.harmonics,
            n: o.samples,
            opts: NewtonOptions {
                tolerance: o.tolerance,
                max_iterations: o.max_iterations,
            },
        };
        let mut points = Points::new(scope, problem, observer, cancel, threads);
        let summary = passes(spec, problem, &mut points, cancel);
        points.finish();
        let summary = summary?;
        // A flag raised during the last point or the peak search cut their loops short.
        if cancel.load(Ordering::Relaxed) {
            return Err(EngineError::Cancelled);
        }
        super::cancel::check()?;
        Ok(summary)
    })
}

/// The sweep's passes and their peak searches on `problem` (the helpers' too), each point to
/// `points`.
fn passes(
    spec: &SweepSpec,
    problem: Problem<'_>,
    points: &mut Points<'_>,
    cancel: &AtomicBool,
) -> Result<SweepSummary> {
    let grid = spec.grid();
    let mut summary = SweepSummary {
        linear_estimates: linear_estimates(&spec.model, problem.n),
        ..Default::default()
    };
    let (k, n) = (problem.k, problem.n);
    let mut c = Cont {
        model: &spec.model,
        k,
        n,
        period: problem.period,
        levels: Vec::new(),
        shown: problem.period,
        hb: Hb::new(&problem.nd(grid[0]), k, n),
        dim: 2 * (2 * k + 1),
        tol: problem.opts.tolerance,
        opts: problem.opts,
        steps: 0,
        tangents: None,
        ext: Lu::default(),
    };
    let passes: Vec<Pass> = match spec.direction {
        Direction::Up => vec![Pass::Up],
        Direction::Down => vec![Pass::Down],
        Direction::UpDown => vec![Pass::Up, Pass::Down],
    };
    let mut carry: Option<PassEnd> = None;
    // Each pass's resonances, refined while the next pass runs (on the helpers).
    let mut found = Vec::new();
    for pass in passes {
        let speeds: Vec<f64> = match pass {
            Pass::Up => grid.clone(),
            Pass::Down => grid.iter().rev().copied().collect(),
        };
        let (path, end) = run_pass(
            &mut c,
            spec,
            pass,
            &speeds,
            carry.take(),
            points,
            cancel,
            &mut summary,
        )?;
        let lin = summary.linear_estimates.clone();
        found.push(resonance::find_resonances(
            &mut c, &path, pass, &lin, points,
        ));
        carry = end;
    }
    for f in found {
        summary.resonances.extend(f.resonances(&mut c, points));
    }
    summary.continuation_steps = c.steps;
    Ok(summary)
}

#[allow(clippy::too_many_arguments)]
fn run_pass(
    c: &mut Cont<'_>,
    spec: &SweepSpec,
    pass: Pass,
    speeds: &[f64],
    start: Option<PassEnd>,
    observer: &mut Points<'_>,
    cancel: &AtomicBool,
    summary: &mut SweepSummary,
) -> Result<(Vec<PathPoint>, Option<PassEnd>)> {
    let sigma = pass.sign();
    let k = c.k;
    let step = spec.step_rpm;
    let mut branch = 0usize;
    let mut path: Vec<PathPoint> = Vec::new();
    c.shown = c.period;
    c.levels.iter_mut().for_each(|l| l.last = None);
    let period = c.period;
    // Start: from the previous pass's end (same speed) or a cold solve.
    let p0 = speeds[0];
    let z0 = match start {
        Some((z, p)) if (p - p0).abs() < 1e-9 * p0 => {
            let o = c.fixed(p0, &z);
            if o.converged() {
                Some(o.z)
            } else {
                None
            }
        }
        _ => None,
    };
    let z0 = match z0 {
        Some(z) => z,
        None => {
            let mut s = SolveSpec::new(spec.model.clone(), p0);
            s.options = spec.options.clone();
            let sol = solve::solve(&s, None)?;
            if !sol.converged {
                // Report every point: the pass cannot start.
                for &p in speeds {
                    emit_failure(observer, summary, pass, p, (k, period), &sol.coefficients, sol.iterations, sol.residual_norm,
                        format!("the cold solve at the first speed did not converge ({}); the pass could not start", sol.termination.as_str()), None);
                }
                return Ok((path, None));
            }
            sol.coefficients
        }
    };
    // The orbit answered at the pass's last speed: where the next pass starts (the
    // continuation's own last point lies up to a step beyond it).
    let last_answer: RefCell<Option<PassEnd>> = RefCell::new(None);
    let p_last = speeds[speeds.len() - 1];
    let emit = |c: &mut Cont<'_>,
                summary: &mut SweepSummary,
                observer: &mut Points<'_>,
                p: f64,
                z: Vec<f64>,
                it: usize,
                rn: f64,
                branch: usize,
                checked: Option<Checked>| {
        if p == p_last {
            *last_answer.borrow_mut() = Some((z.clone(), p));
        }
        // The stability, the truncation estimate (from the monodromy's evaluation of the
        // orbit's forces and stiffness) and the confirming integration: a helper's, or here.
        let Checked {
            stability: st,
            truncation,
            left,
        } = checked.unwrap_or_else(|| {
            let nd = c.nd(p);
            c.at(p);
            check(&mut c.hb, &nd, &z)
        });
        let stable = st.as_ref().is_some_and(|s| s.stable);
        let instability = st.as_ref().and_then(classify);
        let confirmed = left.map(|l| l.0);
        let fallback = vc_state(&z, k, c.period);
        let mut pt = SweepPoint {
            speed_rpm: p,
            pass,
            converged: true,
            stability: st,
            instability,
            confirmed_by_integration: confirmed,
            branch,
            coefficients: z,
            harmonics: k,
            iterations: it,
            residual_norm: rn,
            reason: None,
            truncation_estimate: truncation,
            period: c.period,
            attractor: None,
        };
        let switch = doubling(c, &mut pt, 2.5 * step);
        let mut job = None;
        if !pt.stable() {
            // No stable periodic orbit here: where the motion goes, from where the confirming
            // integration left the orbit (its periods count towards the transient).
            let start = match left {
                Some((_, Some(st))) => {
                    let nu = c.period as f64;
                    [st[0], st[1], st[2] / nu, st[3] / nu]
                }
                _ => fallback,
            };
            job = Some(Job {
                p,
                start,
                prior: None,
            });
        }
        if pt.period != c.shown {
            summary.period_switches.push(PeriodSwitch {
                pass,
                speed_rpm: p,
                from_period: c.shown,
                to_period: pt.period,
                reason: switch.unwrap_or_default(),
            });
            c.shown = pt.period;
        }
        summary.points += 1;
        observer.push(pt, job);
        stable
    };
    // At the pass's first speed: a cold start leaves `c.hb` wherever the last pass's peak
    // search put it.
    c.at(p0);
    let r0 = c.hb.residual_norm(&z0);
    let st0 = emit(c, summary, observer, p0, z0.clone(), 0, r0, branch, None);
    path.push(PathPoint {
        z: z0.clone(),
        p: p0,
        stable: Some(st0),
        fold: false,
        branch,
    });
    let mut next = 1usize;
    let mut u_z = z0;
    let mut u_p = p0;
    let Some(mut t) = c.tangent(&u_z, u_p, None).map(|mut t| {
        if t[c.dim] * sigma < 0.0 {
            t.iter_mut().for_each(|v| *v = -*v);
        }
        t
    }) else {
        return Err(EngineError::Numerical(
            "singular tangent at the first point".into(),
        ));
    };
    let ds_max = 2.0 * step / RHO;
    let ds_min = 1e-6;
    let mut ds = 0.5 * step / RHO;
    let max_steps = 200 * speeds.len() + 2000;
    let mut local_steps = 0usize;
    let passed = |p: f64, target: f64| (p - target) * sigma >= -1e-9 * target;
    // Answers the requested speeds the path crossed between `a` and `b` (exclusive of the
    // ones already answered): Newton at each speed from the path interpolated there.
    // Reports a requested speed's solve (`checked` when a helper made it).
    let settle = |c: &mut Cont<'_>,
                  summary: &mut SweepSummary,
                  observer: &mut Points<'_>,
                  q: Requested,
                  o: NewtonOutcome,
                  checked: Option<Checked>| {
        if o.converged() {
            emit(
                c,
                summary,
                observer,
                q.p,
                o.z,
                o.iterations,
                o.residual_norm,
                q.branch,
                checked,
            );
        } else {
            let att = Some(Job {
                p: q.p,
                start: q.fallback,
                prior: None,
            });
            emit_failure(
                observer,
                summary,
                pass,
                q.p,
                (k, period),
                &o.z,
                o.iterations,
                o.residual_norm,
                format!("{}: {}", q.what, o.termination.as_str()),
                att,
            );
        }
    };
    // Reports the solves the helpers have made, in order; with `wait`, all of them (none
    // come back once the sweep is cancelled).
    let drain = |c: &mut Cont<'_>,
                 summary: &mut SweepSummary,
                 observer: &mut Points<'_>,
                 pending: &mut VecDeque<(Requested, Receiver<Solved>)>,
                 wait: bool| {
        while let Some((_, rx)) = pending.front() {
            let Some(s) = observer.solved(rx, wait) else {
                if wait {
                    pending.clear();
                }
                return;
            };
            let Some((q, _)) = pending.pop_front() else {
                return;
            };
            settle(c, summary, observer, q, s.outcome, s.checked);
        }
    };
    let mut pending = VecDeque::new();
    #[allow(clippy::too_many_arguments)]
    let answer_between = |c: &mut Cont<'_>,
                          summary: &mut SweepSummary,
                          observer: &mut Points<'_>,
                          pending: &mut VecDeque<(Requested, Receiver<Solved>)>,
                          next: &mut usize,
                          a: (&[f64], f64),
                          b: (&[f64], f64),
                          branch: usize,
                          what: &'static str| {
        while *next < speeds.len() && passed(b.1, speeds[*next]) && !cancel.load(Ordering::Relaxed)
        {
            let p = speeds[*next];
            let start = c.between(p, a, b);
            let q = Requested {
                p,
                branch,
                fallback: vc_state(&interpolate(a.0, a.1, b.0, b.1, p), k, period),
                what,
            };
            match observer.solve(p, start) {
                Ok(rx) => pending.push_back((q, rx)),
                Err(start) => {
                    let o = c.fixed(p, &start);
                    settle(c, summary, observer, q, o, None);
                }
            }
            *next += 1;
        }
        drain(c, summary, observer, pending, false);
    };
    while next < speeds.len() {
        if cancel.load(Ordering::Relaxed) {
            return Err(EngineError::Cancelled);
        }
        local_steps += 1;
        c.steps += 1;
        if local_steps > max_steps {
            drain(c, summary, observer, &mut pending, true);
            while next < speeds.len() {
                emit_failure(
                    observer,
                    summary,
                    pass,
                    speeds[next],
                    (k, period),
                    &u_z,
                    0,
                    f64::NAN,
                    format!("continuation step budget ({max_steps}) exhausted before this speed"),
                    None,
                );
                next += 1;
            }
            break;
        }
        if ds < ds_min {
            // The continuation stalled (a corner of the non-smooth branch, or its end). A real
            // run-up or run-down goes on from the last state: Newton at the next requested
            // speed from the last point, else a time integration from the last state. (The
            // speeds before it are reported first.)
            drain(c, summary, observer, &mut pending, true);
            let p = speeds[next];
            let n = c.dim;
            let o = c.fixed(p, &u_z);
            let mut reached = None;
            let landing = if o.converged() {
                Ok((o.z, o.iterations, o.residual_norm, None))
            } else {
                jump(c, &u_z, p, observer).map(|(z, periods)| {
                    let rn = c.hb.residual_norm(&z);
                    (z, 0, rn, Some(periods))
                })
            };
            match landing {
                Ok((z, its, rn, periods)) => {
                    if let Some(periods) = periods {
                        summary.jumps.push(Jump {
                            pass,
                            from_rpm: u_p,
                            to_rpm: p,
                            amplitude_before: max_amplitude(&u_z, k),
                            amplitude_after: max_amplitude(&z, k),
                            periods_integrated: periods,
                        });
                        branch += 1;
                    }
                    let st = emit(c, summary, observer, p, z.clone(), its, rn, branch, None);
                    path.push(PathPoint {
                        z: z.clone(),
                        p,
                        stable: Some(st),
                        fold: false,
                        branch,
                    });
                    u_z = z;
                    u_p = p;
                    if let Some(mut tt) = c.tangent(&u_z, u_p, None) {
                        if tt[n] * sigma < 0.0 {
                            tt.iter_mut().for_each(|v| *v = -*v);
                        }
                        t = tt;
                    }
                }
                Err(end) => {
                    reached = end.state;
                    // The attractor the run goes to, from where the jump's integration ended
                    // (its periods are the transient: the cost does not double).
                    let att = reached.map(|start| Job {
                        p,
                        start,
                        prior: Some(end.prior()),
                    });
                    let why = match end.settled {
                        Some(q) => format!(
                            "a time integration from the last state settled after {} periods (its Poincaré section repeating at a lag of {q} periods within {SETTLED_SECTION:.0e} units of L over {JUMP_CHUNK} periods) on a motion HB Newton from it does not polish into a stable VC-periodic orbit (subharmonic response, or an orbit beyond K = {k})",
                            end.periods
                        ),
                        None if end.chunk_periodic => format!(
                            "a time integration from the last state settled after {} periods by the attractor's transient criterion (its last {JUMP_CHUNK} Poincaré points repeating at a lag of at most {JUMP_SECTION_MAX_PERIOD} periods within the classification tolerance, {:.0e} units of L) on a motion HB Newton from it does not polish into a stable VC-periodic orbit",
                            end.periods,
                            attractor::DEFAULT_TOLERANCE
                        ),
                        None => format!(
                            "a time integration from the last state did not settle within {JUMP_PERIODS} periods (quasi-periodic, subharmonic or chaotic response)"
                        ),
                    };
                    emit_failure(observer, summary, pass, p, (k, period), &u_z, o.iterations, o.residual_norm, format!(
                        "no VC-periodic steady state: the continuation stalled at {u_p:.1} rpm, Newton from the last point stopped ({}), and {why}",
                        o.termination.as_str()), att);
                }
            }
            let _ = reached;
            next += 1;
            ds = 0.25 * step / RHO;
            continue;
        }
        let n = c.dim;
        let zp: Vec<f64> = (0..n).map(|i| u_z[i] + ds * t[i]).collect();
        let pp = u_p + ds * t[n] * RHO;
        let Some((z_new, p_new, its, j_new, rp_new)) = c.correct(&zp, pp, &t) else {
            ds *= 0.5;
            continue;
        };
        let Some(t_new) = c.tangent_from(&j_new, &rp_new, p_new, Some(&t)) else {
            ds *= 0.5;
            continue;
        };
        if t_new[n] * sigma <= 0.0 {
            // Fold: the branch turns back. Locate it on the parabola through the last three
            // path speeds (in arclength), then jump.
            let p_fold = if (p_new - u_p) * sigma > 0.0 {
                p_new
            } else {
                u_p
            };
            let z_fold = if (p_new - u_p) * sigma > 0.0 {
                z_new.clone()
            } else {
                u_z.clone()
            };
            // A stalled retry can meet the same turning point again: record it once.
            if !summary
                .folds
                .iter()
                .any(|f| f.pass == pass && (f.speed_rpm - p_fold).abs() <= 1e-6 * p_fold)
            {
                summary.folds.push(Fold {
                    speed_rpm: p_fold,
                    pass,
                });
            }
            path.push(PathPoint {
                z: z_fold.clone(),
                p: p_fold,
                stable: Some(true),
                fold: true,
                branch,
            });
            // Requested speeds up to the fold belong to this branch.
            answer_between(
                c,
                summary,
                observer,
                &mut pending,
                &mut next,
                (&u_z, u_p),
                (&z_fold, p_fold),
                branch,
                "Newton at the fold",
            );
            if cancel.load(Ordering::Relaxed) {
                return Err(EngineError::Cancelled);
            }
            if next >= speeds.len() {
                break;
            }
            let dp = (0.25 * step)
                .min(0.5 * (speeds[next] - p_fold).abs())
                .max(1e-3 * step);
            let p_j = p_fold + sigma * dp;
            match jump(c, &z_fold, p_j, observer) {
                Ok((z_j, periods)) => {
                    summary.jumps.push(Jump {
                        pass,
                        from_rpm: p_fold,
                        to_rpm: p_j,
                        amplitude_before: max_amplitude(&z_fold, k),
                        amplitude_after: max_amplitude(&z_j, k),
                        periods_integrated: periods,
                    });
                    branch += 1;
                    path.push(PathPoint {
                        z: z_j.clone(),
                        p: p_j,
                        stable: None,
                        fold: false,
                        branch,
                    });
                    u_z = z_j;
                    u_p = p_j;
                    t = match c.tangent(&u_z, u_p, None) {
                        Some(mut tt) => {
                            if tt[n] * sigma < 0.0 {
                                tt.iter_mut().for_each(|v| *v = -*v);
                            }
                            tt
                        }
                        None => {
                            ds = 0.0;
                            continue;
                        }
                    };
                    ds = 0.25 * step / RHO;
                }
                Err(_) => {
                    ds = 0.0; // falls to the stalled branch above with the last point
                    u_z = z_fold;
                    u_p = p_fold;
                }
            }
            continue;
        }
        // Requested speeds crossed by this step.
        answer_between(
            c,
            summary,
            observer,
            &mut pending,
            &mut next,
            (&u_z, u_p),
            (&z_new, p_new),
            branch,
            "Newton at fixed speed from the continuation path",
        );
        if cancel.load(Ordering::Relaxed) {
            return Err(EngineError::Cancelled);
        }
        path.push(PathPoint {
            z: z_new.clone(),
            p: p_new,
            stable: None,
            fold: false,
            branch,
        });
        u_z = z_new;
        u_p = p_new;
        t = t_new;
        if its <= 2 {
            ds = (ds * 1.6).min(ds_max);
        } else if its >= 5 {
            ds *= 0.6;
        }
    }
    drain(c, summary, observer, &mut pending, true);
    if cancel.load(Ordering::Relaxed) {
        return Err(EngineError::Cancelled);
    }
    let end = last_answer.into_inner().or(Some((u_z, u_p)));
    Ok((path, end))
}

#[allow(clippy::too_many_arguments)]
fn emit_failure(
    observer: &mut Points<'_>,
    summary: &mut SweepSummary,
    pass: Pass,
    p: f64,
    (k, period): (usize, usize),
    z: &[f64],
    it: usize,
    rn: f64,
    reason: String,
    attractor: Option<Job>,
) {
    summary.points += 1;
    summary.failed_points += 1;
    let pt = SweepPoint {
        speed_rpm: p,
        pass,
        converged: false,
        stability: None,
        instability: None,
        confirmed_by_integration: None,
        branch: 0,
        coefficients: z.to_vec(),
        harmonics: k,
        iterations: it,
        residual_norm: rn,
        reason: Some(reason),
        truncation_estimate: None,
        period,
        attractor: None,
    };
    observer.push(pt, attractor);
}

fn interpolate(z0: &[f64], p0: f64, z1: &[f64], p1: f64, p: f64) -> Vec<f64> {
    let l = if (p1 - p0).abs() > 0.0 {
        (p - p0) / (p1 - p0)
    } else {
        0.0
    };
    z0.iter().zip(z1).map(|(a, b)| a + l * (b - a)).collect()
}

/// A requested speed handed to a helper's solve: what its report needs besides the solve.
struct Requested {
    p: f64,
    branch: usize,
    /// The characterisation's start if the solve fails (the path's state there).
    fallback: [f64; 4],
    /// Where the start came from (a failure's reason).
    what: &'static str,
}
