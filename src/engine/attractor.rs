//! Attractors where no VC-periodic orbit is stable (MODEL.md §12, E31–E33): time integration
//! of E12 from a given or the static state, the transient removed, the Poincaré section once
//! per forcing period `2π/Ω` (`s = Ωt`), its classification, the largest Lyapunov exponent and
//! the spectrum of the simulated response; [`multistart`] for coexisting attractors and
//! [`bifurcation`] for the diagram E33. The Benettin routine ([`benettin`]) is generic over a
//! [`TangentFlow`] so the same code computes λ1 of the Lorenz system in the tests.
//!
//! # Transient criterion
//! The integration runs [`AttractorOptions::transient_periods_min`] periods, then blocks of
//! [`AttractorOptions::window_periods`] periods. After each block its *statistics* are formed:
//! the centroid of its Poincaré points, their RMS radius about it, and the period defect
//! `e = min_{p ≤ max_period} max_n ‖P_{n+p} − P_n‖∞`. The transient is over when `e ≤ tol`
//! (a periodic orbit reached), or when the centroid and the RMS radius moved by at most
//! `settle_relative` × the RMS radius (floor `tol`) since the previous block *and* `e` did not
//! shrink by more than that fraction (a slowly converging spiral keeps shrinking and is not
//! settled). If that has not happened within [`AttractorOptions::transient_periods_max`]
//! periods, the answer is `unknown` with the reason "transient not settled after N periods".
//!
//! # Classification of the window (E31, E32)
//! Over the `window_periods` Poincaré points `P_n` after the transient, with the max norm in
//! units of `L` (δ0) on the state `(X, X', Y, Y')`:
//! - **period-p**: the smallest `p ≤ max_period` with `max_n ‖P_{n+p} − P_n‖∞ ≤ tol` over the
//!   whole window;
//! - **quasi-periodic**: not periodic, λ1 not positive beyond its spread (see below), and the
//!   points on a closed curve: in the plane of their two principal axes, ordered by angle about
//!   the centroid, the polyline is short (no step above [`CURVE_MAX_STEP`] of the set's
//!   diameter, no angular gap above [`CURVE_MAX_GAP`]) and the map advances the angle by a
//!   steady rotation (every step turns the same way); the radius does not decay over the
//!   window (a converging spiral is not a torus). The second frequency is the rotation number
//!   `ρ ∈ (0, ½]` times the forcing frequency; it is checked against the largest peak of the
//!   spectrum of the Poincaré sequence (within two bins, or `unknown`);
//! - **chaotic**: not periodic and `λ1 > 3·spread` and `λ1 > lyapunov_floor_per_period / T`;
//! - otherwise **unknown** with the reason, never a guess.
//!
//! λ1 [1/s] (E32) by Benettin: a tangent vector integrated with the variational equations
//! along the orbit, renormalised every period; the estimate after `n` periods is
//! `Σ ln g_i / (n T)`, `T = 2π/Ω` seconds. The *spread* is `max − min` of that running
//! estimate over the last half of the window. The tangent is aligned over
//! `lyapunov_warmup_periods` periods before the window (those periods count as transient).
//!
//! # λ1 of a periodic attractor
//! With [`AttractorOptions::periodic_lyapunov_from_monodromy`] (the sweep's setting), a
//! window after a transient that ended on a periodic block is first integrated without the
//! tangent; when it is period-p within `tol`, λ1 is not estimated but computed: the Lyapunov
//! exponents of a periodic orbit are the logarithms of its Floquet multipliers per unit time,
//! so `λ1 = ln|μ_max| / (p·T)` of the period-p map's monodromy, from `p + 1` periods of the
//! 4×4 variational equations at the window's last point ([`monodromy_lyapunov`]). Its spread
//! is the difference between the values from two section points' monodromies (conjugate on an
//! exact orbit, so what differs is the integration error and the orbit's distance from exact
//! periodicity). No warm-up: `transient_periods` no longer counts one. When neither the
//! spectrum nor the trajectory is asked for (the sweep), the window is the transient's last
//! block itself, the `window_periods` section points that were just found periodic within
//! `tol` (the window's own test): `transient_periods` then also no longer counts that block.
//! A window that is not periodic after all is thrown away and the integration goes on from
//! the state before it as without the option (Benettin, bit-identical). [`characterise_settled`]
//! (a start the caller saw settle) does the same with its window, which it integrates (there
//! is no block before it). Cost: `w` periods of
//! 4 states (none when the block is the window) and `p + 1` of 20, against `warmup + w`
//! periods of 8 (2.3× a period of 4, measured on the defective sweep).
//! A closed form to check it by: E12's damping is scalar and its stiffness symmetric, so with
//! `x = e^{−ζs/2} u` the variational equations are `u'' + (K(s) − ζ²/4) u = 0`, a linear
//! Hamiltonian system whose monodromy is symplectic; Liouville gives `Π|μ_i| = e^{−2ζ·2πp}`,
//! hence `λ1 ≥ −ζΩ/2 = −c/(2m)` with equality when the orbit is elliptic (all four moduli
//! equal), which every periodic attractor of the study's defective sweep is (λ1 = −4.545 1/s;
//! Benettin's 128 periods scatter by ±0.4 about it).
//!
//! # Tolerance against the integrator's error
//! Where the rotor loses all contact and strikes again (1060–1100 rpm with the study's defect,
//! on the chaotic attractor of the run-down) one Dormand–Prince period map at rtol 1e-10
//! differs from one at rtol 1e-12 by ≤ 1.1e-8 δ0 over the attractor's section points, at rtol
//! 1e-8 by ≤ 1.3e-6 δ0 (the issue quotes ~2e-6 δ0; tests/engine_attractor.rs measures both).
//! The classification tolerance [`DEFAULT_TOLERANCE`] = 1e-4 δ0 sits ≥ 75× above the larger:
//! we keep the tolerance loose rather than tighten the integrator, and the bifurcation
//! diagram runs at rtol 1e-8 ([`super::bifurcation::BifurcationSpec::new`]). The second
//! frequency of a torus is resolved to about `VC / window_periods`. The transient keeps the
//! window's tolerances too: at rtol 1e-8 (~2.5× fewer steps; its block statistics are tested
//! against `tol`, 75× above that error) the defective sweep 1000→2000 rpm up and down changed
//! class at three of its 24 attractor points, all near the chaotic run-down (1800 rpm up
//! unknown → period-1, 1040 down chaotic → period-1, 1030 down unknown → chaotic): there the
//! attractor reached depends on the trajectory itself, not only on the error budget.
//!
//! The transient (the state alone, no samples) runs on DOP853 at those same tolerances
//! ([`Integrator::period_state`]; the window, λ1 and the monodromy keep DOP5 with its output
//! times): at rtol 1e-10 it is no less accurate than DOP5 (rk/dop853.rs's tests) and 1.5–3×
//! faster a period. The trajectory differs at the integrator's error, so the same kind of
//! points move: in the defective sweep 1000→6000 rpm up and down three of its 27 attractor
//! points (1800 rpm up period-1 → period-4, which the points up to 1820 rpm show; 1100 down
//! unknown → chaotic, λ1 10.8 ± 3.2 1/s; 1040 down chaotic → unknown, λ1 1.2 ± 0.6 1/s), in the bifurcation
//! diagram 1000→2000 rpm two of 101 (1800 rpm period-4 → chaotic, 1810 period-4 → period-1,
//! where period-1 and period-4 attractors coexist past the 1808 rpm fold).

use super::cancel;
use super::error::{EngineError, Result};
use super::model::{validate_speed, Model, Nondim};
use super::rk::{Integrator, RkOptions};
use super::spectrum::{signal_spectrum, Spectrum, Window};
use std::f64::consts::PI;

const TAU: f64 = 2.0 * PI;

/// Default classification tolerance [δ0] (module doc: ≥ 75× the integrator's error).
pub const DEFAULT_TOLERANCE: f64 = 1e-4;
/// Quasi-periodic test: the largest step of the angle-ordered polyline, as a fraction of the
/// point set's diameter.
pub const CURVE_MAX_STEP: f64 = 0.25;
/// Quasi-periodic test: the largest angular gap between angle-ordered points [rad].
pub const CURVE_MAX_GAP: f64 = PI / 4.0;
/// Most speeds in one bifurcation diagram.
pub const MAX_BIFURCATION_SPEEDS: usize = 2001;
/// Most periods of one transient.
pub const MAX_TRANSIENT_PERIODS: usize = 100_000;
/// Most periods of one window.
pub const MAX_WINDOW_PERIODS: usize = 8192;
/// Most random starts of a multistart search.
pub const MAX_MULTISTART: usize = 64;

/// Options of [`characterise`].
#[derive(Debug, Clone, PartialEq)]
pub struct AttractorOptions {
    /// Periods always discarded.
    pub transient_periods_min: usize,
    /// Most transient periods before the answer is `unknown`.
    pub transient_periods_max: usize,
    /// Poincaré points classified (also the transient's block length).
    pub window_periods: usize,
    /// Largest period `p` looked for (1..=16).
    pub max_period: usize,
    /// Compute λ1 (needed to call a point chaotic).
    pub lyapunov: bool,
    /// Periods aligning the tangent vector before the window.
    pub lyapunov_warmup_periods: usize,
    /// λ1 below `floor / T` is never called positive (per forcing period).
    pub lyapunov_floor_per_period: f64,
    /// Classification tolerance [δ0, max norm].
    pub tolerance: f64,
    /// Transient statistics' relative change allowed between blocks.
    pub settle_relative: f64,
    /// Compute the spectrum of the response over the window.
    pub spectrum: bool,
    /// Samples per forcing period of the response (spectrum, trajectory).
    pub samples_per_period: usize,
    /// Periods of `(X, Y)` trajectory kept for the phase portrait (≤ window).
    pub trajectory_periods: usize,
    /// Integrator tolerances (the window, λ1 and the monodromy).
    pub rk: RkOptions,
    /// λ1 of a periodic window from the monodromy of its period-p map instead of Benettin's
    /// run (module doc, "λ1 of a periodic attractor").
    pub periodic_lyapunov_from_monodromy: bool,
}

impl Default for AttractorOptions {
    fn default() -> Self {
        AttractorOptions {
            transient_periods_min: 200,
            transient_periods_max: 4000,
            window_periods: 128,
            max_period: 16,
            lyapunov: true,
            lyapunov_warmup_periods: 32,
            lyapunov_floor_per_period: 1e-3,
            tolerance: DEFAULT_TOLERANCE,
            settle_relative: 0.1,
            spectrum: true,
            samples_per_period: 32,
            trajectory_periods: 8,
            rk: RkOptions::default(),
            periodic_lyapunov_from_monodromy: false,
        }
    }
}

fn bad(field: &str, msg: String) -> EngineError {
    EngineError::invalid(field, msg)
}

fn range_usize(field: &str, v: usize, lo: usize, hi: usize) -> Result<()> {
    if v < lo || v > hi {
        return Err(bad(field, format!("must be in {lo}..={hi}, got {v}")));
    }
    Ok(())
}

fn range_f64(field: &str, v: f64, lo: f64, hi: f64) -> Result<()> {
    if !(v.is_finite() && v >= lo && v <= hi) {
        return Err(bad(field, format!("must be in [{lo}, {hi}], got {v}")));
    }
    Ok(())
}

impl AttractorOptions {
    /// The shortest window that can classify with `max_period`: every lag `p` seen at least
    /// twice over (`3·max_period`) and 32 points for the closed-curve and spectrum tests.
    pub fn min_window(&self) -> usize {
        (3 * self.max_period).max(32)
    }

    /// Checks every option (field names as in the API's `options` object).
    pub fn validate(&self) -> Result<()> {
        range_usize("options.max_period", self.max_period, 1, 16)?;
        range_usize(
            "options.transient_periods_min",
            self.transient_periods_min,
            0,
            MAX_TRANSIENT_PERIODS,
        )?;
        range_usize(
            "options.transient_periods_max",
            self.transient_periods_max,
            self.transient_periods_min,
            MAX_TRANSIENT_PERIODS,
        )?;
        if self.window_periods < self.min_window() {
            return Err(bad(
                "options.window_periods",
                format!(
                    "too short to classify: must be ≥ {} (32 and 3 × max_period), got {}",
                    self.min_window(),
                    self.window_periods
                ),
            ));
        }
        range_usize(
            "options.window_periods",
            self.window_periods,
            self.min_window(),
            MAX_WINDOW_PERIODS,
        )?;
        range_usize(
            "options.lyapunov_warmup_periods",
            self.lyapunov_warmup_periods,
            0,
            10_000,
        )?;
        range_f64(
            "options.lyapunov_floor_per_period",
            self.lyapunov_floor_per_period,
            0.0,
            1.0,
        )?;
        range_f64("options.tolerance", self.tolerance, 1e-9, 0.1)?;
        range_f64("options.settle_relative", self.settle_relative, 1e-3, 0.5)?;
        range_usize(
            "options.samples_per_period",
            self.samples_per_period,
            4,
            256,
        )?;
        range_usize(
            "options.trajectory_periods",
            self.trajectory_periods,
            0,
            self.window_periods.min(64),
        )?;
        range_f64("options.rtol", self.rk.rtol, 1e-13, 1e-6)?;
        range_f64("options.atol", self.rk.atol, 1e-15, 1e-6)?;
        Ok(())
    }
}

/// The class of an attractor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AttractorClass {
    /// A periodic orbit of `period` forcing periods.
    Periodic {
        /// `p` (1 = VC-periodic).
        period: usize,
    },
    /// A torus: the section is a closed curve.
    QuasiPeriodic,
    /// λ1 > 0 beyond its spread.
    Chaotic,
    /// Not classified (see the reason).
    Unknown,
}

impl AttractorClass {
    /// `"period-1"`, `"period-p"`, `"quasi-periodic"`, `"chaotic"`, `"unknown"` (API.md).
    pub fn as_str(self) -> &'static str {
        match self {
            AttractorClass::Periodic { period: 1 } => "period-1",
            AttractorClass::Periodic { .. } => "period-p",
            AttractorClass::QuasiPeriodic => "quasi-periodic",
            AttractorClass::Chaotic => "chaotic",
            AttractorClass::Unknown => "unknown",
        }
    }

    /// `p` of a periodic class.
    pub fn period(self) -> Option<usize> {
        match self {
            AttractorClass::Periodic { period } => Some(period),
            _ => None,
        }
    }
}

/// The attractor reached from one start.
#[derive(Debug, Clone, PartialEq)]
pub struct Attractor {
    /// Shaft speed [rpm].
    pub speed_rpm: f64,
    /// The class.
    pub class: AttractorClass,
    /// Why `unknown` (or a caveat), in words.
    pub reason: Option<String>,
    /// λ1 [1/s], if computed.
    pub lyapunov_per_s: Option<f64>,
    /// Spread of λ1 [1/s]: of Benettin's running estimate over the last half of the window,
    /// or, for λ1 from the monodromy, the difference between the values at two section points
    /// (module doc).
    pub lyapunov_spread: Option<f64>,
    /// The second frequency of a torus [Hz].
    pub second_frequency_hz: Option<f64>,
    /// Rotation number `ρ ∈ (0, ½]` of a torus (cycles per forcing period).
    pub rotation_number: Option<f64>,
    /// The window's Poincaré points `(X, X', Y, Y')` [δ0, nondimensional time `s`].
    pub poincare: Vec<[f64; 4]>,
    /// The state `(X, X', Y, Y')` after the window (the next speed's start).
    pub final_state: [f64; 4],
    /// Periods discarded as transient (warm-up included).
    pub transient_periods: usize,
    /// `min_p max_n ‖P_{n+p} − P_n‖∞` over the window [δ0].
    pub period_defect: f64,
    /// The classification tolerance used [δ0].
    pub tolerance: f64,
    /// The forcing (VC) frequency [Hz].
    pub forcing_frequency_hz: f64,
    /// The spectrum of `(X, Y)` over the window (amplitudes in δ0), if asked for.
    pub spectrum: Option<Spectrum>,
    /// `(X, Y)` samples of the last `trajectory_periods` periods [δ0], `samples_per_period`
    /// per period.
    pub trajectory: Vec<[f64; 2]>,
    /// Right-hand-side evaluations.
    pub evaluations: u64,
}

/// `[X, Y, X', Y']` (the integrator's layout) to `(X, X', Y, Y')`.
pub fn section_from_state(z: [f64; 4]) -> [f64; 4] {
    [z[0], z[2], z[1], z[3]]
}

/// `(X, X', Y, Y')` to the integrator's `[X, Y, X', Y']`.
pub fn state_from_section(p: [f64; 4]) -> [f64; 4] {
    [p[0], p[2], p[1], p[3]]
}

// ---------------------------------------------------------------------------------------------
// Benettin (E32), generic.

/// A flow (or map) with its tangent map, advanced one step at a time.
pub trait TangentFlow {
    /// Advances `state` by one step and `tangent` by the linearisation along it; returns the
    /// step's duration (in the exponent's time unit), `None` on failure.
    fn step(&mut self, state: &mut [f64], tangent: &mut [f64]) -> Option<f64>;
}

/// λ1 from [`benettin`].
#[derive(Debug, Clone, PartialEq)]
pub struct LyapunovEstimate {
    /// The final estimate.
    pub exponent: f64,
    /// `max − min` of the running estimate over the last half of the steps.
    pub spread: f64,
    /// The running estimate after each step.
    pub running: Vec<f64>,
}

fn norm2(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// The largest Lyapunov exponent by Benettin's method: `warmup` steps align `tangent` (not
/// counted), then over `steps` steps `λ(n) = Σ ln ‖v_i‖ / Σ Δt_i` with `v` renormalised after
/// each step. `on_step` sees the state after every counted step. `None` when the flow fails or
/// the tangent degenerates.
pub fn benettin<F: TangentFlow>(
    flow: &mut F,
    state: &mut [f64],
    tangent: &mut [f64],
    warmup: usize,
    steps: usize,
    mut on_step: impl FnMut(&[f64]),
) -> Option<LyapunovEstimate> {
    let n0 = norm2(tangent);
    if !(n0.is_finite() && n0 > 0.0) {
        return None;
    }
    tangent.iter_mut().for_each(|v| *v /= n0);
    let (mut sum, mut time) = (0.0, 0.0);
    let mut running = Vec::with_capacity(steps);
    for i in 0..warmup + steps {
        let dt = flow.step(state, tangent)?;
        let g = norm2(tangent);
        if !(g.is_finite() && g > 0.0) {
            return None;
        }
        tangent.iter_mut().for_each(|v| *v /= g);
        if i >= warmup {
            sum += g.ln();
            time += dt;
            running.push(sum / time);
            on_step(state);
        }
    }
    let exponent = *running.last()?;
    let tail = &running[running.len() / 2..];
    let (lo, hi) = tail
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    Some(LyapunovEstimate {
        exponent,
        spread: hi - lo,
        running,
    })
}

/// The bearing's period map as a [`TangentFlow`] (one step = one forcing period, duration in
/// seconds), sampling `(X, Y)` at `times` within each period into `samples`.
struct BearingFlow<'a> {
    it: &'a mut Integrator,
    period_s: f64,
    times: Vec<f64>,
    samples: Vec<[f64; 2]>,
}

impl BearingFlow<'_> {
    /// One period of the state alone (`tangent = None`) or with one tangent vector.
    fn advance(&mut self, state: &mut [f64], tangent: Option<&mut [f64]>) -> Option<()> {
        let mut y = [0.0; 20];
        y[..4].copy_from_slice(&state[..4]);
        // With dim 8 the integrator carries the first column of the variational equations
        // (y[4..8]) only: the tangent vector.
        let dim = if let Some(t) = &tangent {
            y[4..8].copy_from_slice(&t[..4]);
            8
        } else {
            4
        };
        // The state alone with no samples to take (the transient): DOP853, 1.5–3× faster a
        // period at rtol 1e-10 ([`Integrator::period_state`]).
        if tangent.is_none() && self.times.is_empty() {
            if !self.it.period_state(&mut y) {
                return None;
            }
        } else {
            let s = self.it.period_at(&mut y, dim, &self.times)?;
            self.samples.extend(s);
        }
        state[..4].copy_from_slice(&y[..4]);
        if let Some(t) = tangent {
            t[..4].copy_from_slice(&y[4..8]);
        }
        if cancel::requested() {
            return None;
        }
        Some(())
    }
}

impl TangentFlow for BearingFlow<'_> {
    fn step(&mut self, state: &mut [f64], tangent: &mut [f64]) -> Option<f64> {
        self.advance(state, Some(tangent))?;
        Some(self.period_s)
    }
}

/// The window of `w` periods from `state` without the tangent (or `block`, the `w` section
/// points that ended in `state`); when it is periodic (lag `p ≤ max_p` within `tol`), λ1 from
/// the monodromy of its period-p map ([`monodromy_lyapunov`]) at its last point. `None` when
/// it is not periodic or an integration fails (the caller then restores the integrator and
/// runs Benettin).
fn periodic_window(
    flow: &mut BearingFlow,
    state: &mut [f64; 4],
    w: usize,
    max_p: usize,
    tol: f64,
    block: Option<Vec<[f64; 4]>>,
) -> Option<(Vec<[f64; 4]>, LyapunovEstimate)> {
    let pts = match block {
        Some(b) => b,
        None => {
            let mut pts = Vec::with_capacity(w);
            for _ in 0..w {
                flow.advance(state, None)?;
                pts.push(section_from_state(*state));
            }
            pts
        }
    };
    let p = period_defect(&pts, max_p, tol).0?;
    // The monodromy on a copy: the window's end state and the samples stay the window's.
    let mut it = flow.it.clone();
    let (exponent, spread) = monodromy_lyapunov(&mut it, *state, p, flow.period_s)?;
    flow.it.evaluations = it.evaluations;
    Some((
        pts,
        LyapunovEstimate {
            exponent,
            spread,
            running: Vec::new(),
        },
    ))
}

/// λ1 [1/s] of a period-`p` orbit through `z` (`[X, Y, X', Y']` at a section point) from its
/// period-p map's monodromy `M_a`: `ln |μ_max(M_a)| / (p·T)`, `T = period_s` (E32 for a
/// periodic attractor: the Lyapunov exponents of a periodic orbit are the logarithms of its
/// Floquet multipliers per unit time). One integration of `p + 1` periods with the 4×4
/// variational equations gives `Φ_1` and `Φ_{p+1}`, so also the monodromy at the next section
/// point, `M_b = Φ_{p+1} Φ_1⁻¹`, conjugate to `M_a` on an exact periodic orbit: the second
/// value is `|λ(M_a) − λ(M_b)|`, the effect of the integration error and of the orbit's
/// distance from exact periodicity. Returns `(λ1, spread)`.
pub fn monodromy_lyapunov(
    it: &mut Integrator,
    z: [f64; 4],
    p: usize,
    period_s: f64,
) -> Option<(f64, f64)> {
    let mut y = [0.0; 20];
    y[..4].copy_from_slice(&z);
    for c in 0..4 {
        y[4 + 5 * c] = 1.0;
    }
    let phi = |y: &[f64; 20]| nalgebra::Matrix4::from_column_slice(&y[4..20]);
    let (mut phi1, mut ma) = (None, None);
    for i in 0..=p {
        it.period(&mut y, 20, None)?;
        if cancel::requested() {
            return None;
        }
        if i == 0 {
            phi1 = Some(phi(&y));
        }
        if i + 1 == p {
            ma = Some(phi(&y));
        }
    }
    let mb = phi(&y) * phi1?.try_inverse()?;
    let lam = |m: &nalgebra::Matrix4<f64>| -> Option<f64> {
        let mu = super::rk::floquet_multipliers(m)?.first()?.norm();
        (mu.is_finite() && mu > 0.0).then(|| mu.ln() / (p as f64 * period_s))
    };
    let (la, lb) = (lam(&ma?)?, lam(&mb)?);
    Some((la, (la - lb).abs()))
}

// ---------------------------------------------------------------------------------------------
// Section statistics.

fn dist(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    (0..4).fold(0.0f64, |m, i| m.max((a[i] - b[i]).abs()))
}

/// `(p, max_n ‖P_{n+p} − P_n‖∞)` for the smallest `p ≤ max_p` within `tol`, else the smallest
/// defect over all `p` (max norm over the four components, in either state layout).
pub(crate) fn period_defect(pts: &[[f64; 4]], max_p: usize, tol: f64) -> (Option<usize>, f64) {
    let mut best = f64::INFINITY;
    for p in 1..=max_p.min(pts.len().saturating_sub(1)) {
        let d = (0..pts.len() - p).fold(0.0f64, |m, n| m.max(dist(&pts[n + p], &pts[n])));
        if d <= tol {
            return (Some(p), d);
        }
        best = best.min(d);
    }
    (None, best)
}

fn centroid(pts: &[[f64; 4]]) -> [f64; 4] {
    let mut c = [0.0; 4];
    for p in pts {
        for i in 0..4 {
            c[i] += p[i];
        }
    }
    c.map(|v| v / pts.len().max(1) as f64)
}

fn rms_radius(pts: &[[f64; 4]], c: &[f64; 4]) -> f64 {
    let s: f64 = pts
        .iter()
        .map(|p| (0..4).map(|i| (p[i] - c[i]).powi(2)).sum::<f64>())
        .sum();
    (s / pts.len().max(1) as f64).sqrt()
}

/// The closed-curve test (module doc). `Ok(ρ)` or `Err(reason)`.
fn closed_curve(pts: &[[f64; 4]]) -> std::result::Result<f64, String> {
    let n = pts.len();
    let c = centroid(pts);
    // Principal axes of the centred points.
    let mut cov = nalgebra::Matrix4::<f64>::zeros();
    for p in pts {
        let d = nalgebra::Vector4::new(p[0] - c[0], p[1] - c[1], p[2] - c[2], p[3] - c[3]);
        cov += d * d.transpose();
    }
    let eig = nalgebra::SymmetricEigen::new(cov);
    let mut order: Vec<usize> = (0..4).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let (u, v) = (
        eig.eigenvectors.column(order[0]),
        eig.eigenvectors.column(order[1]),
    );
    let proj: Vec<(f64, f64)> = pts
        .iter()
        .map(|p| {
            let d = nalgebra::Vector4::new(p[0] - c[0], p[1] - c[1], p[2] - c[2], p[3] - c[3]);
            (d.dot(&u), d.dot(&v))
        })
        .collect();
    let ang: Vec<f64> = proj.iter().map(|(a, b)| b.atan2(*a)).collect();
    let rad: Vec<f64> = proj.iter().map(|(a, b)| a.hypot(*b)).collect();
    let rmax = rad.iter().cloned().fold(0.0, f64::max);
    if rmax <= 0.0 || rad.iter().any(|&r| r < 1e-3 * rmax) {
        return Err(
            "Poincaré points pass through their centroid (not a closed curve about it)".into(),
        );
    }
    // Steady rotation.
    let turns: Vec<f64> = ang
        .windows(2)
        .map(|w| (w[1] - w[0] + PI).rem_euclid(TAU) - PI)
        .collect();
    let pos = turns.iter().filter(|&&t| t > 0.0).count();
    if pos != 0 && pos != turns.len() {
        return Err(format!(
            "the section does not rotate steadily about its centroid ({pos} of {} steps turn one way)",
            turns.len()
        ));
    }
    let rho = (turns.iter().sum::<f64>() / turns.len() as f64).abs() / TAU;
    // Angle-ordered polyline.
    let mut idx: Vec<usize> = (0..n).collect();
    idx.sort_by(|&a, &b| ang[a].total_cmp(&ang[b]));
    let diameter = 2.0 * rmax;
    let mut max_step = 0.0f64;
    let mut max_gap = 0.0f64;
    for k in 0..n {
        let (a, b) = (idx[k], idx[(k + 1) % n]);
        max_step = max_step.max(dist(&pts[a], &pts[b]));
        let gap = (ang[b] - ang[a]).rem_euclid(TAU);
        max_gap = max_gap.max(if n == 1 { TAU } else { gap });
    }
    if max_step > CURVE_MAX_STEP * diameter || max_gap > CURVE_MAX_GAP {
        return Err(format!(
            "points not on a closed curve: largest step {:.3} of the diameter, largest angular gap {:.2} rad",
            max_step / diameter,
            max_gap
        ));
    }
    Ok(rho)
}

// ---------------------------------------------------------------------------------------------
// Characterisation.

/// The static state `(X, X', Y, Y')` at rest (the period-averaged equilibrium, zero velocity).
pub fn static_start(nd: &Nondim) -> [f64; 4] {
    let eq = super::solve::static_equilibrium(nd, 256);
    let (x, y) = (
        eq.z.first().copied().unwrap_or(0.0),
        eq.z.get(1).copied().unwrap_or(0.0),
    );
    [x, 0.0, y, 0.0]
}

/// Largest |component| of a start state (δ0, δ0 per unit of Ωt): far beyond any orbit inside
/// a bearing, and keeps the first steps finite.
pub const MAX_START_ABS: f64 = 1e3;

/// Checks a start state `field` component by component (each finite, within ±[`MAX_START_ABS`]).
pub fn validate_start(field: &str, s: &[f64; 4]) -> Result<()> {
    for (i, v) in s.iter().enumerate() {
        if !v.is_finite() || v.abs() > MAX_START_ABS {
            return Err(bad(
                &format!("{field}[{i}]"),
                format!("must be finite with |value| ≤ 1000 (δ0), got {v}"),
            ));
        }
    }
    Ok(())
}

fn block_stats(pts: &[[f64; 4]], max_p: usize, tol: f64) -> ([f64; 4], f64, f64) {
    let c = centroid(pts);
    let r = rms_radius(pts, &c);
    (c, r, period_defect(pts, max_p, tol).1)
}

/// The attractor reached from `start` (`(X, X', Y, Y')`; `None` = the static state) at
/// `speed_rpm`: transient, section, class, λ1, spectrum (module doc).
///
/// Errors: invalid model, speed, start (`start[i]`) or options; `Cancelled`.
pub fn characterise(
    model: &Model,
    speed_rpm: f64,
    start: Option<[f64; 4]>,
    opts: &AttractorOptions,
) -> Result<Attractor> {
    model.validate()?;
    validate_speed("speed_rpm", speed_rpm)?;
    opts.validate()?;
    if let Some(s) = &start {
        validate_start("start", s)?;
    }
    let nd = Nondim::new(model, speed_rpm);
    let z0 = start.unwrap_or_else(|| static_start(&nd));
    let out = run(&nd, model, speed_rpm, z0, opts, false);
    cancel::check()?;
    out
}

/// [`characterise`] from `start` (a Poincaré section point) of an integration the caller has
/// already seen settle: its Poincaré section repeating at some lag `p ≤ max_period` over at
/// least one window within a distance at most `opts.tolerance` (the sweep's jump:
/// [`super::sweep`]'s `SETTLED_SECTION`, 1e-5 δ0, 10× under [`DEFAULT_TOLERANCE`]). The
/// transient criterion's first test is then already passed — a block periodic within `tol`
/// ends the transient — so the minimum transient and the transient blocks are skipped and the
/// window (with λ1's warm-up) starts at `start`: the same classification, `window_periods`
/// periods of integration fewer. `transient_periods` counts only λ1's warm-up (none when λ1
/// comes from the monodromy of a periodic window,
/// [`AttractorOptions::periodic_lyapunov_from_monodromy`]).
pub fn characterise_settled(
    model: &Model,
    speed_rpm: f64,
    start: [f64; 4],
    opts: &AttractorOptions,
) -> Result<Attractor> {
    model.validate()?;
    validate_speed("speed_rpm", speed_rpm)?;
    opts.validate()?;
    validate_start("start", &start)?;
    let nd = Nondim::new(model, speed_rpm);
    let out = run(&nd, model, speed_rpm, start, opts, true);
    cancel::check()?;
    out
}

fn unknown(base: Attractor, reason: String) -> Attractor {
    Attractor {
        class: AttractorClass::Unknown,
        reason: Some(reason),
        ..base
    }
}

fn run(
    nd: &Nondim,
    model: &Model,
    speed_rpm: f64,
    z0: [f64; 4],
    opts: &AttractorOptions,
    settled_start: bool,
) -> Result<Attractor> {
    let tol = opts.tolerance;
    let w = opts.window_periods;
    let forcing_hz = nd.omega / TAU;
    let mut it = Integrator::new(nd, opts.rk);
    let mut state = state_from_section(z0);
    let mut base = Attractor {
        speed_rpm,
        class: AttractorClass::Unknown,
        reason: None,
        lyapunov_per_s: None,
        lyapunov_spread: None,
        second_frequency_hz: None,
        rotation_number: None,
        poincare: Vec::new(),
        final_state: z0,
        transient_periods: 0,
        period_defect: f64::INFINITY,
        tolerance: tol,
        forcing_frequency_hz: forcing_hz,
        spectrum: None,
        trajectory: Vec::new(),
        evaluations: 0,
    };
    let mut flow = BearingFlow {
        it: &mut it,
        period_s: TAU / nd.omega,
        times: Vec::new(),
        samples: Vec::new(),
    };
    let fail = |flow: &BearingFlow, base: Attractor, state: &[f64; 4], periods: usize| {
        cancel::check()?;
        Ok(unknown(
            Attractor {
                final_state: section_from_state(*state),
                transient_periods: periods,
                evaluations: flow.it.evaluations,
                ..base
            },
            format!("the time integration failed after {periods} periods (state left every bound or the step size collapsed)"),
        ))
    };
    // Transient (none when the caller saw the start settle: [`characterise_settled`]).
    let mut periods = 0usize;
    let transient_min = if settled_start {
        0
    } else {
        opts.transient_periods_min
    };
    for _ in 0..transient_min {
        if flow.advance(&mut state, None).is_none() {
            return fail(&flow, base, &state, periods);
        }
        periods += 1;
    }
    let mut prev: Option<([f64; 4], f64, f64)> = None;
    let mut settled = settled_start;
    // Whether the transient ended on a block periodic within `tol` (not a caller's settled
    // start: see the module doc).
    let mut periodic_end = false;
    let mut block = Vec::with_capacity(w);
    while !settled_start
        && periods
            < opts
                .transient_periods_max
                .max(opts.transient_periods_min + 1)
    {
        block.clear();
        for _ in 0..w {
            if flow.advance(&mut state, None).is_none() {
                return fail(&flow, base, &state, periods);
            }
            periods += 1;
            block.push(section_from_state(state));
        }
        let (c, r, e) = block_stats(&block, opts.max_period, tol);
        if e <= tol {
            settled = true;
            periodic_end = true;
            break;
        }
        if let Some((pc, pr, pe)) = prev {
            let scale = r.max(pr).max(tol);
            let moved = dist(&c, &pc).max((r - pr).abs());
            if moved <= opts.settle_relative * scale && e >= (1.0 - opts.settle_relative) * pe {
                settled = true;
                break;
            }
        }
        prev = Some((c, r, e));
        if periods >= opts.transient_periods_max {
            break;
        }
    }
    // The window (with the tangent's warm-up before it).
    flow.times = (0..opts.samples_per_period)
        .map(|i| TAU * i as f64 / opts.samples_per_period as f64)
        .collect();
    let mut pts: Vec<[f64; 4]> = Vec::with_capacity(w);
    let mut lyap = None;
    // λ1 of a periodic window from its monodromy: the window without the tangent, then, when
    // it is periodic, p + 1 periods of the variational equations; otherwise everything as if
    // this had not been tried (the integrator restored, Benettin's warm-up and window).
    let mut monodromy_window = None;
    if opts.lyapunov
        && opts.periodic_lyapunov_from_monodromy
        && (periodic_end || settled_start)
        && !nd.excitation.general
    {
        let saved = (flow.it.clone(), state, flow.samples.len());
        // Without spectrum and trajectory (no samples needed) the periodic block that ended
        // the transient is the window itself (a settled start has no such block: its window
        // is integrated).
        let reuse = periodic_end && !opts.spectrum && opts.trajectory_periods == 0;
        let block = reuse.then(|| std::mem::take(&mut block));
        monodromy_window = periodic_window(&mut flow, &mut state, w, opts.max_period, tol, block);
        if reuse && monodromy_window.is_some() {
            periods -= w;
        }
        if monodromy_window.is_none() {
            *flow.it = saved.0;
            state = saved.1;
            flow.samples.truncate(saved.2);
        }
    }
    if let Some((window, est)) = monodromy_window {
        pts = window;
        lyap = Some(est);
    } else if opts.lyapunov {
        let mut tangent = [1.0, 1.0, 1.0, 1.0];
        let mut st = state;
        let mut warm_samples = 0usize;
        let warm = opts.lyapunov_warmup_periods;
        let est = benettin(&mut flow, &mut st, &mut tangent, warm, w, |s| {
            pts.push(section_from_state([s[0], s[1], s[2], s[3]]));
            warm_samples += 1;
        });
        state = st;
        match est {
            Some(e) => {
                periods += warm;
                // Drop the warm-up's samples.
                let keep = w * opts.samples_per_period;
                let n = flow.samples.len();
                flow.samples.drain(..n.saturating_sub(keep));
                lyap = Some(e);
            }
            None => {
                base.poincare = pts;
                return fail(&flow, base, &state, periods);
            }
        }
    } else {
        for _ in 0..w {
            if flow.advance(&mut state, None).is_none() {
                base.poincare = pts;
                return fail(&flow, base, &state, periods);
            }
            pts.push(section_from_state(state));
        }
    }
    base.evaluations = flow.it.evaluations;
    base.transient_periods = periods;
    base.final_state = section_from_state(state);
    let samples = std::mem::take(&mut flow.samples);
    let spp = opts.samples_per_period;
    let keep_traj = opts.trajectory_periods * spp;
    base.trajectory = samples[samples.len().saturating_sub(keep_traj)..].to_vec();
    if opts.spectrum {
        let xs: Vec<f64> = samples.iter().map(|p| p[0]).collect();
        let ys: Vec<f64> = samples.iter().map(|p| p[1]).collect();
        base.spectrum = Some(signal_spectrum(
            &xs,
            &ys,
            forcing_hz * spp as f64,
            &model.bearing,
            speed_rpm,
            Window::Hann,
        )?);
    }
    if let Some(e) = &lyap {
        base.lyapunov_per_s = Some(e.exponent);
        base.lyapunov_spread = Some(e.spread);
    }
    let (p, defect) = period_defect(&pts, opts.max_period, tol);
    base.period_defect = defect;
    base.poincare = pts;
    if let Some(p) = p {
        return Ok(Attractor {
            class: AttractorClass::Periodic { period: p },
            ..base
        });
    }
    if !settled {
        return Ok(unknown(
            base,
            format!("transient not settled after {periods} periods"),
        ));
    }
    classify_aperiodic(base, lyap.as_ref(), opts, nd)
}

fn classify_aperiodic(
    base: Attractor,
    lyap: Option<&LyapunovEstimate>,
    opts: &AttractorOptions,
    nd: &Nondim,
) -> Result<Attractor> {
    let period_s = TAU / nd.omega;
    let floor = opts.lyapunov_floor_per_period / period_s;
    let pts = &base.poincare;
    if let Some(l) = lyap {
        let (lam, sp) = (l.exponent, l.spread);
        if lam > 3.0 * sp && lam > floor {
            return Ok(Attractor {
                class: AttractorClass::Chaotic,
                ..base
            });
        }
        if lam < -(3.0 * sp).max(floor) {
            let msg = format!(
                "no period ≤ {} within {:.1e} δ0 (defect {:.2e}) but λ1 = {:.3e} 1/s < 0 beyond its spread: still converging; raise transient_periods_max or the tolerance",
                opts.max_period, opts.tolerance, base.period_defect, lam
            );
            return Ok(unknown(base, msg));
        }
    }
    // Torus: closed curve, steady rotation, no decay, spectrum agreeing.
    let rho = match closed_curve(pts) {
        Ok(r) => r,
        Err(why) => {
            let msg = match lyap {
                Some(l) => format!(
                    "not periodic (p ≤ {}), λ1 = {:.3e} 1/s not positive beyond 3 × its spread {:.1e}, and {why}",
                    opts.max_period, l.exponent, l.spread
                ),
                None => format!("{why}; λ1 not computed (lyapunov: false), chaos not testable"),
            };
            return Ok(unknown(base, msg));
        }
    };
    let half = pts.len() / 2;
    let (r1, r2) = (
        rms_radius(&pts[..half], &centroid(pts)),
        rms_radius(&pts[half..], &centroid(pts)),
    );
    if r2 < (1.0 - opts.settle_relative) * r1 {
        let msg = format!(
            "the section spirals in (RMS radius {r1:.2e} → {r2:.2e} δ0 over the window): converging to a periodic orbit"
        );
        return Ok(unknown(base, msg));
    }
    let f_vc = base.forcing_frequency_hz;
    let f2 = rho * f_vc;
    // Spectrum of the Poincaré sequence: its largest peak should sit at ρ (cycles/period).
    let n = pts.len();
    let c = centroid(pts);
    let mut best = (0usize, 0.0f64);
    for k in 1..=n / 2 {
        let (mut re, mut im) = (0.0, 0.0);
        for (j, p) in pts.iter().enumerate() {
            let v = (p[0] - c[0]) + (p[2] - c[2]);
            let a = TAU * (k * j) as f64 / n as f64;
            re += v * a.cos();
            im -= v * a.sin();
        }
        let amp = re.hypot(im);
        if amp > best.1 {
            best = (k, amp);
        }
    }
    let rho_fft = best.0 as f64 / n as f64;
    if (rho_fft - rho).abs() > 2.0 / n as f64 {
        let msg = format!(
            "closed curve with rotation number {rho:.4} but the section's spectrum peaks at {rho_fft:.4} cycles/period"
        );
        return Ok(unknown(base, msg));
    }
    let reason = if lyap.is_none() {
        Some("λ1 not computed (lyapunov: false); classified by the closed-curve test alone".into())
    } else {
        None
    };
    Ok(Attractor {
        class: AttractorClass::QuasiPeriodic,
        second_frequency_hz: Some(f2),
        rotation_number: Some(rho),
        reason,
        ..base
    })
}
