//! One steady-state solve: validation, the starting point, the method (HB-AFT, brute-force RK or
//! shooting), the cold-start strategy and the stability of the result.
//!
//! A cold HB solve starts from the period-averaged static equilibrium (E6 without dynamics;
//! computed as HB with zero harmonics, the same code path). If Newton fails there, it continues
//! to the requested point along a path where it succeeds: first in damping (heavily damped
//! systems have no folds; the damping is lowered back to the model's value), then, for a
//! defective bearing, in defect depth from the healthy solution. The route taken is reported,
//! so a caller knows how the branch was reached (MODEL.md §5).

use super::error::{EngineError, Result};
use super::hb::{resize_coefficients, Hb, NewtonOptions, NewtonOutcome, Termination};
use super::model::{validate_speed, Model, Nondim, SolverOptions};
use super::rk::{self, RkOptions};
use nalgebra::Complex;

/// Steady-state test of the integrators: `‖P(z) − z‖∞` per period. With the slowest multiplier
/// near 0.98 the distance to the fixed point is about `change/(1 − 0.98) ≈ 50·change`, so 1e-9
/// leaves ~5e-8, well inside every HB comparison; tighter values stall on the adaptive step
/// controller's own noise (rtol 1e-10 per step).
pub const RK_STEADY_TOL: f64 = 1e-9;

/// The solution method.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Harmonic balance (the default).
    Hb,
    /// Brute-force Dormand–Prince transient to the steady state.
    Rk,
    /// Shooting: Newton on the period map.
    Shooting,
    /// A model with several base frequencies: the RK steady state's line spectrum, fitted by
    /// least squares on the model's line set (linefit.rs). Chosen by the engine, never asked.
    RkFit,
}

/// How the solution was reached.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Route {
    /// Newton from the caller's initial guess.
    Guess,
    /// Newton from the static equilibrium.
    Static,
    /// Continuation in damping from a heavily damped system.
    DampingContinuation,
    /// Continuation in defect depth from the healthy bearing.
    DepthContinuation,
    /// Time integration (RK or shooting) from the static equilibrium; for HB, the orbit HB
    /// Newton polishes from such an integration's transient, where the continuations from
    /// the static equilibrium all fail (just past a resonance's fold).
    Integration,
}

impl Route {
    /// Stable lower-case name for the API.
    pub fn as_str(self) -> &'static str {
        match self {
            Route::Guess => "guess",
            Route::Static => "static",
            Route::DampingContinuation => "damping_continuation",
            Route::DepthContinuation => "depth_continuation",
            Route::Integration => "integration",
        }
    }
}

/// Floquet stability of a periodic solution.
#[derive(Debug, Clone, PartialEq)]
pub struct Stability {
    /// All multipliers inside the unit circle.
    pub stable: bool,
    /// Largest multiplier modulus.
    pub max_floquet_multiplier: f64,
    /// The multipliers `(re, im)`, by decreasing modulus (empty for a multi-base answer).
    pub multipliers: Vec<(f64, f64)>,
    /// A multi-base answer (E29): the largest Lyapunov exponent along its signal; then
    /// `max_floquet_multiplier` is `exp(λ1·T_VC)`, the growth per VC period, and `stable` is
    /// the verdict `stable` ([`super::quasi_stability`]).
    pub lyapunov: Option<Box<super::quasi_stability::QuasiStability>>,
}

/// A steady-state solution. For a period-ν orbit (E30, `nondim.period = ν`) the coefficients
/// are harmonics of `Ω/ν` and the stability is that of the period-ν map (ν VC periods).
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// Shaft speed [rpm].
    pub speed_rpm: f64,
    /// The nondimensional parameters it was solved with.
    pub nondim: Nondim,
    /// Harmonics `K` of `coefficients`.
    pub harmonics: usize,
    /// HB layout: per direction `[a0, a1, b1, …, aK, bK]`, X then Y, in units of `L`.
    pub coefficients: Vec<f64>,
    /// Whether the method met its tolerance.
    pub converged: bool,
    /// Why the (last) Newton run stopped; for RK, `Converged` or `MaxIterations`.
    pub termination: Termination,
    /// Iterations of the final run (Newton iterations, or periods for brute-force RK).
    pub iterations: usize,
    /// Newton iterations over the whole route (continuation steps included).
    pub total_iterations: usize,
    /// Final residual: `‖R‖₂` for HB, `‖P(z) − z‖∞` for RK and shooting.
    pub residual_norm: f64,
    /// How the solution was reached.
    pub route: Route,
    /// The method used.
    pub method: Method,
    /// Floquet stability, when requested.
    pub stability: Option<Stability>,
    /// HB only: the a posteriori truncation estimate ([`Hb::truncation_estimate`]), the
    /// amplitude the dropped harmonics `K+1..2K` would have (units of `L`); for a torus
    /// solution (E28) the summed amplitude of the lines just outside its set (torus.rs).
    pub truncation_estimate: Option<f64>,
    /// A model with several base frequencies: its bases and line spectrum (the torus HB's
    /// lines, or `rk_fit`'s fitted lines).
    pub fit: Option<Box<(Vec<super::excitation::Base>, super::linefit::LineFit)>>,
    /// A model with several base frequencies answered by the RK fit: why the torus HB (E28)
    /// did not answer (Newton's failure, or a default set beyond the limits).
    pub fallback_reason: Option<String>,
    /// HB (d = 1) only: `d coefficients / d rpm` at this orbit ([`Hb::speed_slope`], one
    /// back-substitution with Newton's last factorisation), the first-order predictor a solve
    /// at a neighbouring speed starts from ([`Guess::slope`]); `None` where the route kept no
    /// factorisation (the continuation routes of a cold start, RK, shooting).
    pub speed_slope: Option<Vec<f64>>,
}

impl Solution {
    /// `(mean, cos[K], sin[K])` of direction 0 (X) or 1 (Y).
    pub fn direction(&self, d: usize) -> (f64, Vec<f64>, Vec<f64>) {
        let per = 2 * self.harmonics + 1;
        let z = &self.coefficients[d * per..(d + 1) * per];
        let cos = (1..=self.harmonics).map(|h| z[2 * h - 1]).collect();
        let sin = (1..=self.harmonics).map(|h| z[2 * h]).collect();
        (z[0], cos, sin)
    }

    /// Amplitude `√(a² + b²)` of each harmonic of direction `d`.
    pub fn amplitudes(&self, d: usize) -> Vec<f64> {
        let (_, c, s) = self.direction(d);
        c.iter().zip(&s).map(|(a, b)| a.hypot(*b)).collect()
    }

    /// The state `[X, Y, X', Y']` at `s = 0` (velocities per unit of the solution's own time
    /// `s = Ωt/ν`).
    pub fn initial_state(&self) -> [f64; 4] {
        state_at_zero(&self.coefficients, self.harmonics)
    }

    /// The period `ν` in VC periods (E30).
    pub fn period(&self) -> usize {
        self.nondim.period
    }
}

/// `[X, Y, X', Y']` at `s = 0` of an HB coefficient vector with `k` harmonics.
pub fn state_at_zero(z: &[f64], k: usize) -> [f64; 4] {
    let per = 2 * k + 1;
    let mut st = [0.0; 4];
    for d in 0..2 {
        st[d] = z[d * per];
        for h in 1..=k {
            st[d] += z[d * per + 2 * h - 1];
            st[2 + d] += h as f64 * z[d * per + 2 * h];
        }
    }
    st
}

/// What to solve.
#[derive(Debug, Clone, PartialEq)]
pub struct SolveSpec {
    /// The model.
    pub model: Model,
    /// Shaft speed [rpm].
    pub speed_rpm: f64,
    /// HB options (also the harmonics and samples of the RK projection).
    pub options: SolverOptions,
    /// The method.
    pub method: Method,
    /// Compute Floquet stability.
    pub stability: bool,
}

impl SolveSpec {
    /// HB at `rpm` with default options.
    pub fn new(model: Model, rpm: f64) -> SolveSpec {
        SolveSpec {
            model,
            speed_rpm: rpm,
            options: SolverOptions::default(),
            method: Method::Hb,
            stability: false,
        }
    }

    /// Validates every input.
    pub fn validate(&self) -> Result<()> {
        self.model.validate()?;
        validate_speed("speed_rpm", self.speed_rpm)?;
        self.options.validate()
    }
}

/// An initial guess: HB coefficients with their number of harmonics.
#[derive(Debug, Clone, Copy)]
pub struct Guess<'a> {
    /// Coefficients in the HB layout.
    pub coefficients: &'a [f64],
    /// Their harmonics.
    pub harmonics: usize,
    /// The guess' own speed slope and speed, `(dz/drpm, rpm)` ([`Solution::speed_slope`]):
    /// with it an HB solve starts from the first-order predictor
    /// `z + dz/drpm·(rpm_new − rpm)` (when its residual is small; else from `z` itself).
    pub slope: Option<(&'a [f64], f64)>,
}

impl<'a> Guess<'a> {
    /// A solution as the guess for a solve at another speed, with its speed slope when it has
    /// one.
    pub fn from_solution(s: &'a Solution) -> Guess<'a> {
        Guess {
            coefficients: &s.coefficients,
            harmonics: s.harmonics,
            slope: s.speed_slope.as_deref().map(|d| (d, s.speed_rpm)),
        }
    }
}

/// The period-averaged static equilibrium `(X0, Y0)` (HB with zero harmonics, the same residual
/// and Newton as the dynamic problem), with its Newton outcome.
pub fn static_equilibrium(nd: &Nondim, samples: usize) -> NewtonOutcome {
    // The mean problem needs no fine grid: 16 samples per ball pass (ν·Nb passes in the
    // period of a period-ν system, E30), at least 64.
    let n = samples.min((16 * nd.balls * nd.period).max(64)).max(16);
    let mut hb = Hb::new(nd, 0, n);
    // Deflection guess from roughly two loaded balls.
    let defl = if nd.kappa > 0.0 {
        (nd.load / (2.0 * nd.kappa)).powf(2.0 / 3.0)
    } else {
        0.0
    };
    let z0 = [0.0, -(nd.gap + defl.max(1e-3))];
    hb.newton(
        &z0,
        &NewtonOptions {
            tolerance: 1e-13,
            max_iterations: 100,
        },
    )
}

/// The quasi-static equilibrium `(X, Y)` at one instant `s` (ball set frozen), by Newton on
/// the 2×2 static problem with the integrator's force law. Used for closed-form checks.
pub fn quasi_static_at(nd: &Nondim, s: f64) -> Option<(f64, f64)> {
    let pf = super::contact::PointForce::new(nd);
    let mask = super::contact::defect_mask(nd, s);
    let defl = (nd.load / nd.kappa.max(1e-300)).powf(2.0 / 3.0);
    let (mut x, mut y) = (0.0, -(nd.gap + defl.max(1e-3)));
    for _ in 0..200 {
        let o = pf.eval(s, x, y, mask, true);
        let (rx, ry) = (o.fx + nd.kbar * x, o.fy + nd.load);
        if rx.abs().max(ry.abs()) <= 1e-14 * nd.load.max(1.0) {
            return Some((x, y));
        }
        let (a, b, c) = (o.kxx + nd.kbar, o.kxy, o.kyy);
        let det = a * c - b * b;
        let (dx, dy) = if det.abs() > 1e-300 {
            ((c * rx - b * ry) / det, (a * ry - b * rx) / det)
        } else if c > 0.0 {
            (0.0, ry / c)
        } else {
            (0.0, -0.5 * nd.gap.max(1e-3))
        };
        x -= dx;
        y -= dy;
    }
    None
}

fn newton_opts(o: &SolverOptions) -> NewtonOptions {
    NewtonOptions {
        tolerance: o.tolerance,
        max_iterations: o.max_iterations,
    }
}

struct Run {
    out: NewtonOutcome,
    total: usize,
    route: Route,
    /// [`Solution::speed_slope`], when the route's last Newton run kept its factorisation.
    slope: Option<Vec<f64>>,
}

/// Natural-parameter continuation of `hb` problems built by `at(t)` from `t = 0` (solution
/// `z`) to `t = 1`, with secant prediction and step halving. Returns the outcome at `t = 1`.
fn homotopy(
    mut at: impl FnMut(f64) -> Hb,
    mut z: Vec<f64>,
    opts: &NewtonOptions,
    total: &mut usize,
) -> Option<NewtonOutcome> {
    let (mut t, mut dt) = (0.0f64, 0.1f64);
    let mut prev: Option<(f64, Vec<f64>)> = None;
    let mut steps = 0;
    let local = NewtonOptions {
        tolerance: opts.tolerance.max(1e-10),
        max_iterations: 30,
    };
    while t < 1.0 {
        steps += 1;
        if steps > 400 || dt < 1e-5 {
            return None;
        }
        let t_new = (t + dt).min(1.0);
        let guess: Vec<f64> = match &prev {
            Some((tp, zp)) if t - tp > 0.0 => {
                let r = (t_new - t) / (t - tp);
                z.iter().zip(zp).map(|(a, b)| a + r * (a - b)).collect()
            }
            _ => z.clone(),
        };
        let mut hb = at(t_new);
        let o = if t_new >= 1.0 {
            hb.newton(&guess, opts)
        } else {
            hb.newton(&guess, &local)
        };
        *total += o.iterations;
        if o.converged() {
            prev = Some((t, std::mem::replace(&mut z, o.z.clone())));
            t = t_new;
            if t >= 1.0 {
                return Some(o);
            }
            if o.iterations <= 4 {
                dt *= 1.5;
            }
        } else {
            dt *= 0.5;
        }
    }
    None
}

fn hb_cold(nd: &Nondim, o: &SolverOptions, rpm: f64) -> Run {
    let (k, n) = (o.harmonics, o.samples);
    let nopts = newton_opts(o);
    let st = static_equilibrium(nd, n);
    let mut total = st.iterations;
    let z0 = resize_coefficients(&st.z, 0, k);
    let mut hb = Hb::new(nd, k, n);
    let first = hb.newton_two_grid(&z0, &nopts);
    total += first.iterations;
    if first.converged() {
        let slope = hb.speed_slope(&first.z, rpm);
        return Run {
            out: first,
            total,
            route: Route::Static,
            slope,
        };
    }
    // Continuation in damping: ζ_hi has no folds to cross; lower it geometrically.
    let zeta_hi = (30.0 * nd.zeta).max(0.5);
    let mut hi = *nd;
    hi.zeta = zeta_hi;
    let mut hb_hi = Hb::new(&hi, k, n);
    let start = hb_hi.newton(&z0, &nopts);
    total += start.iterations;
    if start.converged() && nd.zeta > 0.0 {
        let ratio = nd.zeta / zeta_hi;
        let base = *nd;
        let res = homotopy(
            |t| {
                let mut p = base;
                p.zeta = zeta_hi * ratio.powf(t);
                Hb::new(&p, k, n)
            },
            start.z.clone(),
            &nopts,
            &mut total,
        );
        if let Some(out) = res {
            return Run {
                out,
                total,
                route: Route::DampingContinuation,
                slope: None,
            };
        }
    }
    // Continuation in defect depth from the healthy bearing at the same speed.
    if let Some(def) = nd.defect {
        let mut healthy = *nd;
        healthy.defect = None;
        let h = hb_cold(&healthy, o, rpm);
        total += h.total;
        if h.out.converged() {
            let base = *nd;
            let res = homotopy(
                |t| {
                    let mut p = base;
                    let mut d = def;
                    d.depth = def.depth * t.powi(2).max(1e-6);
                    p.defect = Some(d);
                    Hb::new(&p, k, n)
                },
                h.out.z.clone(),
                &nopts,
                &mut total,
            );
            if let Some(out) = res {
                return Run {
                    out,
                    total,
                    route: Route::DepthContinuation,
                    slope: None,
                };
            }
        }
    }
    // Where a resonance's upper branch is the only stable orbit (just past a run-up's fold),
    // every continuation above ends on a fold of its own: go where the motion from rest goes.
    let from_rest = [st.z[0], st.z[1], 0.0, 0.0];
    if let Some((out, slope)) = landing_from_rest(nd, o, rpm, from_rest, &mut total) {
        return Run {
            out,
            total,
            route: Route::Integration,
            slope,
        };
    }
    Run {
        out: first,
        total,
        route: Route::Static,
        slope: None,
    }
}

/// Whether Newton's orbit `z` lies within 5 % of the projection `proj` of a transient it
/// started from (max norm, relative to the projection's largest coefficient or 1): the
/// transient is then inside the orbit's basin and would only creep closer. The landing test
/// of the sweep's jumps and of the cold start's [`landing_from_rest`].
pub(crate) fn lands_near(z: &[f64], proj: &[f64]) -> bool {
    let dist = z
        .iter()
        .zip(proj)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    let size = proj.iter().fold(1.0f64, |m, v| m.max(v.abs()));
    dist <= 0.05 * size
}

/// Periods between the landing tries of [`landing_from_rest`] (the sweep's jumps use the same).
const LANDING_CHUNK: usize = 100;

/// The most periods [`landing_from_rest`] integrates (3000 land no more of the study's
/// defective 1000→6000 rpm grid than 1000 do).
const LANDING_PERIODS: usize = 1000;

/// The most right-hand-side evaluations [`landing_from_rest`] spends, whatever the model's
/// stiffness makes a period cost: the 21 landings of the study's defective 1000→6000 rpm grid
/// take 100–200 periods, at most 386 436 evaluations (1480 rpm).
const LANDING_EVALUATIONS: u64 = 1_000_000;

/// The cold start's last route: a Dormand–Prince transient from `start` (rtol 1e-8, the
/// sweep's jumps' setting), and every [`LANDING_CHUNK`] periods HB Newton from the
/// projection of the next period onto the harmonics. A landing counts when Newton converges
/// near the transient ([`lands_near`]) on a stable orbit (not one the transient is passing):
/// the sweep's jump test. `None` after [`LANDING_PERIODS`] periods or [`LANDING_EVALUATIONS`]
/// evaluations, a failed integration or a cancel; else the orbit and its
/// [`Solution::speed_slope`] at `rpm`.
fn landing_from_rest(
    nd: &Nondim,
    o: &SolverOptions,
    rpm: f64,
    start: [f64; 4],
    total: &mut usize,
) -> Option<(NewtonOutcome, Option<Vec<f64>>)> {
    let (k, n) = (o.harmonics, o.samples);
    let nopts = newton_opts(o);
    let mut it = rk::Integrator::new(
        nd,
        RkOptions {
            rtol: 1e-8,
            atol: 1e-10,
        },
    )
    .with_budget(LANDING_EVALUATIONS);
    let mut hb = Hb::new(nd, k, n);
    let mut y = [0.0; 20];
    y[..4].copy_from_slice(&start);
    for periods in 1..=LANDING_PERIODS {
        it.period(&mut y, 4, None)?;
        if !periods.is_multiple_of(LANDING_CHUNK) {
            continue;
        }
        let proj = it.next_period_coefficients(&y, k)?;
        let out = hb.newton(&proj, &nopts);
        *total += out.iterations;
        if !out.converged() || !lands_near(&out.z, &proj) {
            continue;
        }
        // Before the monodromy, from the factorisation Newton ended with.
        let slope = hb.speed_slope(&out.z, rpm);
        if stability_from_monodromy(&hb.monodromy(&out.z)).is_some_and(|s| s.stable) {
            return Some((out, slope));
        }
    }
    None
}

/// Solves the steady state of `spec` starting from `prev`, a solution of the same model at a
/// nearby speed (a sweep's previous point): its coefficients are Newton's guess for the
/// study's form, its lines the start of a model with several base frequencies.
pub fn solve_from(spec: &SolveSpec, prev: Option<&Solution>) -> Result<Solution> {
    if spec.model.is_study_form() {
        let guess = prev.map(Guess::from_solution);
        return solve(spec, guess);
    }
    spec.validate()?;
    if spec.options.period != 1 {
        return solve(spec, None);
    }
    solve_multi_base(spec, prev)
}

/// Solves the periodic steady state of `spec`, from `guess` if given (falling back to a cold
/// start when Newton fails from it).
pub fn solve(spec: &SolveSpec, guess: Option<Guess<'_>>) -> Result<Solution> {
    spec.validate()?;
    if let Some(tol) = spec.options.truncation_tolerance {
        return super::autok::solve_to_tolerance(spec, guess, tol);
    }
    if !spec.model.is_study_form() {
        if spec.options.period != 1 {
            return Err(EngineError::invalid(
                "period",
                format!(
                    "must be 1 for a model with more than one base frequency (unbalance, inner-race or ball defects), got {}",
                    spec.options.period
                ),
            ));
        }
        return solve_multi_base(spec, None);
    }
    // A period-ν orbit (E30) is solved in its own time s = Ωt/ν; ν = 1 is E12 unchanged.
    let nd = Nondim::new(&spec.model, spec.speed_rpm).with_period(spec.options.period);
    let o = &spec.options;
    let (k, n) = (o.harmonics, o.samples);
    let mut sol = match spec.method {
        Method::Hb => {
            let run = solve_hb(&nd, o, guess, spec.speed_rpm);
            Solution {
                speed_rpm: spec.speed_rpm,
                nondim: nd,
                harmonics: k,
                converged: run.out.converged(),
                termination: run.out.termination,
                iterations: run.out.iterations,
                total_iterations: run.total,
                residual_norm: run.out.residual_norm,
                coefficients: run.out.z,
                route: run.route,
                method: Method::Hb,
                stability: None,
                truncation_estimate: run.out.truncation_estimate,
                fit: None,
                fallback_reason: None,
                speed_slope: run.slope,
            }
        }
        // Only models beyond the study's form take this route, and they returned above.
        Method::RkFit => return solve_multi_base(spec, None),
        Method::Rk | Method::Shooting => {
            let st = static_equilibrium(&nd, n);
            let start = match guess {
                Some(g) => state_at_zero(g.coefficients, g.harmonics),
                None => [st.z[0], st.z[1], 0.0, 0.0],
            };
            let n_out = n.max(4 * k + 2);
            let rk_opts = RkOptions::default();
            let (coefficients, converged, iterations, residual) = if spec.method == Method::Rk {
                let ss = rk::steady_state_brute_force(
                    &nd,
                    start,
                    k,
                    n_out,
                    RK_STEADY_TOL,
                    20_000,
                    rk_opts,
                )
                .ok_or_else(|| {
                    super::cancel::check().err().unwrap_or_else(|| {
                        EngineError::Numerical("time integration failed (state not finite)".into())
                    })
                })?;
                (
                    ss.coefficients,
                    ss.converged,
                    ss.periods,
                    ss.poincare_change,
                )
            } else {
                let sh = rk::shooting(
                    &nd,
                    start,
                    k,
                    n_out,
                    RK_STEADY_TOL,
                    o.max_iterations,
                    rk_opts,
                )
                .ok_or_else(|| {
                    super::cancel::check().err().unwrap_or_else(|| {
                        EngineError::Numerical(
                            "shooting failed (singular period map or state not finite)".into(),
                        )
                    })
                })?;
                (sh.coefficients, sh.converged, sh.iterations, sh.residual)
            };
            Solution {
                speed_rpm: spec.speed_rpm,
                nondim: nd,
                harmonics: k,
                coefficients,
                converged,
                termination: if converged {
                    Termination::Converged
                } else {
                    Termination::MaxIterations
                },
                iterations,
                total_iterations: iterations,
                residual_norm: residual,
                route: if guess.is_some() {
                    Route::Guess
                } else {
                    Route::Integration
                },
                method: spec.method,
                stability: None,
                truncation_estimate: None,
                fit: None,
                fallback_reason: None,
                speed_slope: None,
            }
        }
    };
    if sol.method == Method::Hb && sol.converged && sol.truncation_estimate.is_none() {
        let mut hb = Hb::new(&nd, k, n);
        sol.truncation_estimate = Some(hb.truncation_estimate(&sol.coefficients));
    }
    if spec.stability && sol.converged {
        sol.stability = stability(&sol);
    }
    // A raised flag (the job's deadline) cut a loop short: the result is not one.
    super::cancel::check()?;
    Ok(sol)
}

fn solve_hb(nd: &Nondim, o: &SolverOptions, guess: Option<Guess<'_>>, rpm: f64) -> Run {
    let (k, n) = (o.harmonics, o.samples);
    if nd.load == 0.0 {
        // No load: the centred rotor touches no ball (or, at zero clearance, touches them with
        // zero force) — an exact solution of E12. Newton would see a singular mean block.
        let z = vec![0.0; 2 * (2 * k + 1)];
        let mut hb = Hb::new(nd, k, n);
        let rn = hb.residual_norm(&z);
        return Run {
            out: NewtonOutcome {
                z,
                termination: Termination::Converged,
                iterations: 0,
                residual_norm: rn,
                truncation_estimate: None,
            },
            total: 0,
            route: Route::Static,
            slope: None,
        };
    }
    if let Some(g) = guess {
        let per = 2 * g.harmonics + 1;
        if g.coefficients.len() == 2 * per && g.coefficients.iter().all(|v| v.is_finite()) {
            let z0 = resize_coefficients(g.coefficients, g.harmonics, k);
            let mut hb = Hb::new(nd, k, n);
            // The first-order predictor from the guess' own speed slope, when it has one.
            let predicted = g.slope.filter(|(d, _)| d.len() == 2 * per).map(|(d, p0)| {
                let d = resize_coefficients(d, g.harmonics, k);
                let dp = rpm - p0;
                z0.iter()
                    .zip(&d)
                    .map(|(z, d)| z + d * dp)
                    .collect::<Vec<f64>>()
            });
            let out = match &predicted {
                Some(zp) => hb.newton_predicted(zp, &z0, &newton_opts(o)),
                None => hb.newton_warm(&z0, &newton_opts(o)),
            };
            if out.converged() {
                let total = out.iterations;
                let slope = hb.speed_slope(&out.z, rpm);
                return Run {
                    out,
                    total,
                    route: Route::Guess,
                    slope,
                };
            }
        }
    }
    hb_cold(nd, o, rpm)
}

/// Floquet multipliers of a converged solution: the monodromy along the orbit through its
/// state at `s = 0` (variational equations on the RK grid).
pub fn stability(sol: &Solution) -> Option<Stability> {
    let m = rk::monodromy(
        &sol.nondim,
        sol.initial_state(),
        RkOptions {
            rtol: 1e-9,
            atol: 1e-11,
        },
    )?;
    stability_from_monodromy(&m)
}

/// Stability from a monodromy matrix; `None` when its multipliers cannot be determined
/// ([`rk::floquet_multipliers`]).
pub fn stability_from_monodromy(m: &nalgebra::Matrix4<f64>) -> Option<Stability> {
    let ev: Vec<Complex<f64>> = rk::floquet_multipliers(m)?;
    let max = ev.first().map_or(0.0, |c| c.norm());
    Some(Stability {
        stable: max < 1.0,
        max_floquet_multiplier: max,
        multipliers: ev.iter().map(|c| (c.re, c.im)).collect(),
        lyapunov: None,
    })
}

/// A model beyond the study's form: the RK line fit ([`super::linefit::solve_general`]) from
/// `prev`, with the stability of E29 ([`super::quasi_stability`]) when asked and converged.
pub fn solve_multi_base(spec: &SolveSpec, prev: Option<&Solution>) -> Result<Solution> {
    let mut sol = super::linefit::solve_general(spec, prev)?.0;
    if spec.stability {
        attach_lyapunov(&mut sol)?;
    }
    Ok(sol)
}

/// A multi-base answer's stability (E29, [`super::quasi_stability`]), when it converged: a
/// fit that does not follow its record has no signal to linearise about.
pub(crate) fn attach_lyapunov(sol: &mut Solution) -> Result<()> {
    if !sol.converged {
        return Ok(());
    }
    let q =
        super::quasi_stability::of_solution(sol, &super::quasi_stability::QuasiOptions::default())?;
    sol.stability = Some(Stability {
        stable: q.verdict == super::quasi_stability::Verdict::Stable,
        max_floquet_multiplier: q.growth_per_vc_period,
        multipliers: Vec::new(),
        lyapunov: Some(Box::new(q)),
    });
    Ok(())
}
