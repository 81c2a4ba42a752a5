//! Run-up / run-down of a model with several base frequencies (MODEL.md E27–E29: unbalance,
//! inner-race or ball defects, several defects). The frequency ratios are constants of the
//! geometry, so the line set is the same at every speed and continuation in speed works as for
//! d = 1: each speed is solved from the previous answer ([`solve::solve_from`]: today the RK line
//! fit from the state its lines give at t = 0; the multi-frequency HB when it lands), with the
//! stability of E29 ([`super::quasi_stability`]).
//!
//! - Every speed of the grid ([`super::sweep::speed_grid`]) is answered: a converged answer with
//!   its stability, or the failure with its reason (the next speed then starts from the last
//!   answer that has lines). The cancellation flag is checked between speeds and inside the
//!   integrator (a request's deadline).
//! - Retries (cost of the fallback points): the torus route of every speed runs with a solve's
//!   whole budget, from the previous answer's lines (as a single solve).
//!   Cheaper routes were measured and not kept: half the GMRES budget after a torus point, a
//!   quarter after a fallback, a Newton run stopped once `‖R‖₂` has not halved over 3
//!   iterations, and the d = 1 start after a fallback made the 1000→1100 rpm up pass cost half
//!   the CPU, but over 735 points of the whole 10 rpm grid they turned 30 torus points into
//!   fallbacks (29 of them after a fallback, 17 of those at 4640–4930 rpm up, each Newton
//!   stopped while `‖R‖₂` still fell) and 7 fallbacks into torus points. A fallback goes on
//!   from the previous fallback's end state at its VC period index (the bases' phases there are
//!   the same at every speed), with the shorter settling of [`linefit::SETTLE_WARM`], and the
//!   previous fit predicts its first block ([`linefit::rk_fit_predicted`]); the point's reason
//!   says so.
//!   The fallback is still `converged` only by its stationarity and
//!   [`linefit::FIT_RESIDUAL_REL`].
//! - Amplitude of a point per direction: the RMS of `X − mean` over the whole signal,
//!   `√(Σ_lines (c² + s²)/2)` of its fitted lines ([`rms`]).
//! - Jumps: neighbours of a pass whose RMS (the larger of x and y) differ by more than
//!   [`JUMP_RATIO`]× and by more than [`JUMP_ABS`] (units of `L`), at least one of them a
//!   converged answer (two fallback fits that do not follow their records describe one record
//!   each, not a steady response), are a candidate; a steep but
//!   continuous flank of a coarse grid is one too, so a candidate is a jump only when
//!   (a) the solve of its second point lost the previous branch ([`lost_branch`]: the torus
//!   Newton from the previous answer failed and a restart or the depth continuation or the RK
//!   fallback answered, or the RK transient from the previous state decided), the branch number
//!   then rising by one at once, or (b) in an up_down sweep the two passes differ
//!   (the hysteresis rule below) at either of its speeds, found after both passes (the points,
//!   already streamed, keep their branch number).
//! - Folds: natural-parameter continuation meets a turning point of the amplitude-vs-speed
//!   branch as a jump: the branch it followed ends between the jump's two speeds. Each jump is
//!   reported with a fold at its `from_rpm` (the last speed of the ended branch), as d = 1
//!   folds are (`Fold`); the growth per VC period there (E29) is on the wire.
//! - Hysteresis (up_down): maximal runs of grid speeds where the up and down RMS of converged
//!   answers differ by more than [`HYSTERESIS_REL`] of the larger and [`JUMP_ABS`].
//! - Resonances: over the converged points of a pass (a fit that does not follow its response
//!   has no line spectrum to scan), interior local maxima of a line's amplitude (the larger of
//!   x and y) that are at least [`PEAK_OVER_MEDIAN`]× the line's median over the pass and at least
//!   [`PEAK_MIN`] (units of `L`), for the lines among the largest of some point, named by the
//!   line's label (excitation::label) and matched to the nearer linearised natural frequency
//!   (E18, [`super::sweep::linear_estimates`]).

use super::error::{EngineError, Result};
use super::excitation::{label, Base};
use super::linefit::{self, Retry, RkStart};
use super::solve::{self, Method, Route, Solution, SolveSpec};
use super::sweep::{self, Direction, Fold, Jump, LinearEstimate, Pass, SweepPoint, SweepSpec};
use std::sync::atomic::{AtomicBool, Ordering};

/// Most speeds of a multi-base sweep (over all passes). Each costs an RK line fit (~0.3–1 s on
/// one core) until the multi-frequency HB lands: the 10 rpm run-up and run-down over
/// 1000→6000 rpm (2 × 501 speeds) fits.
pub const MAX_MULTI_BASE_POINTS: usize = 1002;
/// Default count of largest lines per point on the wire.
pub const DEFAULT_LINES: usize = 24;
/// Most lines per point on the wire.
pub const MAX_LINES_PER_POINT: usize = 200;
/// A jump: the RMS of neighbours differ by this factor …
pub const JUMP_RATIO: f64 = 1.5;
/// … and by this much (units of `L`, = δ0 for the study's bearing).
pub const JUMP_ABS: f64 = 0.05;
/// Hysteresis: up and down RMS differ by this fraction of the larger (and by [`JUMP_ABS`]).
pub const HYSTERESIS_REL: f64 = 0.2;
/// A resonance peak is this many times the line's median over the pass …
pub const PEAK_OVER_MEDIAN: f64 = 3.0;
/// … and at least this (units of `L`).
pub const PEAK_MIN: f64 = 1e-3;
/// A point whose fit's RMS residual exceeds this fraction of its RMS level carries a `reason`
/// saying its response is not quasi-periodic on the line set (the RK fit is then not
/// converged, [`super::linefit::FIT_RESIDUAL_REL`]).
pub const POOR_FIT: f64 = super::linefit::FIT_RESIDUAL_REL;
/// Most resonances reported per pass (the largest).
pub const MAX_RESONANCES: usize = 32;
/// One line of a point.
#[derive(Debug, Clone, PartialEq)]
pub struct PointLine {
    /// Integer coefficients on the bases.
    pub k: Vec<i64>,
    /// Label (`BPFI−1X`, `1X`, …).
    pub label: String,
    /// Frequency [Hz].
    pub hz: f64,
    /// Amplitude `√(c² + s²)` in x and y (units of `L`).
    pub amplitude: [f64; 2],
}

/// One answered speed of a multi-base sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct TorusPoint {
    /// The d = 1 fields that still make sense: the VC harmonics as `coefficients`, converged,
    /// stability (E29), branch, iterations (VC periods integrated), residual (the fit's RMS), reason.
    pub point: SweepPoint,
    /// The bases.
    pub bases: Vec<Base>,
    /// The largest lines (by the larger of the two amplitudes), at most the request's count.
    pub lines: Vec<PointLine>,
    /// RMS of `X − mean` and `Y − mean` over the signal (units of `L`); NaN when unanswered.
    pub rms: [f64; 2],
    /// The engine's answer (for a caller that restarts from it, e.g. a check).
    pub solution: Option<Box<Solution>>,
}

/// A resonance peak of one line.
#[derive(Debug, Clone, PartialEq)]
pub struct LineResonance {
    /// The pass.
    pub pass: Pass,
    /// Speed of the peak (grid point) [rpm].
    pub speed_rpm: f64,
    /// The line's label.
    pub label: String,
    /// The line's integer vector.
    pub k: Vec<i64>,
    /// The line's frequency there [Hz].
    pub line_hz: f64,
    /// 0 = x, 1 = y: the direction of the larger amplitude.
    pub direction: usize,
    /// Peak amplitude (units of `L`).
    pub amplitude: f64,
    /// The nearer linearised mode (0 = x, 1 = y) and its natural frequency [Hz] (E18).
    pub mode: usize,
    /// That natural frequency [Hz].
    pub natural_hz: f64,
}

/// A speed interval where the run-up and the run-down answer differently.
#[derive(Debug, Clone, PartialEq)]
pub struct Hysteresis {
    /// Lowest speed of the run [rpm].
    pub from_rpm: f64,
    /// Highest speed [rpm].
    pub to_rpm: f64,
    /// Largest RMS difference in it (units of `L`).
    pub max_difference: f64,
}

/// The summary of a multi-base sweep.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TorusSummary {
    /// Points answered.
    pub points: usize,
    /// Points without a converged answer.
    pub failed_points: usize,
    /// Jumps (step changes of RMS between neighbours where the branch was lost or the passes
    /// differ; module doc).
    pub jumps: Vec<Jump>,
    /// The turning points those jumps leave (module doc).
    pub folds: Vec<Fold>,
    /// Where up and down differ.
    pub hysteresis: Vec<Hysteresis>,
    /// Peaks of line amplitudes.
    pub resonances: Vec<LineResonance>,
    /// E17–E20 (from the static equilibrium of the model).
    pub linear_estimates: Vec<LinearEstimate>,
}

/// RMS of `X − mean`, `Y − mean` of a line spectrum: `√(Σ (c² + s²)/2)` per direction.
pub fn rms(lf: &super::linefit::LineFit) -> [f64; 2] {
    lf.rms()
}

/// Validates a multi-base sweep: the model, options, and a grid of at most
/// [`MAX_MULTI_BASE_POINTS`] speeds over all passes; `lines` in `1..=MAX_LINES_PER_POINT`.
pub fn validate(spec: &SweepSpec, lines: usize) -> Result<()> {
    spec.model.validate()?;
    spec.options.validate()?;
    if spec.options.period != 1 {
        return Err(EngineError::invalid(
            "period",
            format!(
                "must be 1 for a model with more than one base frequency, got {}",
                spec.options.period
            ),
        ));
    }
    let passes = if spec.direction == Direction::UpDown {
        2
    } else {
        1
    };
    sweep::validate_grid(
        spec.from_rpm,
        spec.to_rpm,
        spec.step_rpm,
        MAX_MULTI_BASE_POINTS / passes,
        "speeds",
        if passes == 2 {
            "pass of an up_down sweep of a multi-base model"
        } else {
            "sweep of a multi-base model"
        },
    )?;
    if lines == 0 || lines > MAX_LINES_PER_POINT {
        return Err(EngineError::invalid(
            "lines",
            format!("must be in 1..={MAX_LINES_PER_POINT}, got {lines}"),
        ));
    }
    Ok(())
}

fn point_of(
    spec: &SweepSpec,
    rpm: f64,
    pass: Pass,
    branch: usize,
    r: &std::result::Result<Solution, EngineError>,
    lines: usize,
    warm_from: Option<f64>,
) -> TorusPoint {
    let k = spec.options.harmonics;
    let mut p = SweepPoint {
        speed_rpm: rpm,
        pass,
        converged: false,
        stability: None,
        instability: None,
        confirmed_by_integration: None,
        branch,
        coefficients: vec![0.0; 2 * (2 * k + 1)],
        harmonics: k,
        iterations: 0,
        residual_norm: f64::NAN,
        reason: None,
        truncation_estimate: None,
        period: 1,
        attractor: None,
    };
    let mut out = TorusPoint {
        point: p.clone(),
        bases: Vec::new(),
        lines: Vec::new(),
        rms: [f64::NAN; 2],
        solution: None,
    };
    match r {
        Err(e) => {
            p.reason = Some(e.to_string());
        }
        Ok(s) => {
            p.converged = s.converged;
            p.stability = s.stability.clone();
            p.coefficients = s.coefficients.clone();
            p.harmonics = s.harmonics;
            p.iterations = s.iterations;
            p.residual_norm = s.residual_norm;
            // The torus part first (`RK line-fit fallback (torus HB: …)`), then where the RK
            // started when it went on from the previous fallback's end state.
            let fallback = s.fallback_reason.as_deref().map_or(String::new(), |f| {
                let from = warm_from.map_or(String::new(), |r| {
                    format!(
                        "RK from the end state of the RK answer at {r} rpm (where responses \
                         coexist, it can reach another than a start from rest); "
                    )
                });
                format!("RK line-fit fallback (torus HB: {f}); {from}")
            });
            if !s.converged {
                p.reason = Some(format!(
                    "{fallback}the RK line fit did not become stationary within {} VC periods (fit RMS residual {:.2e})",
                    s.iterations, s.residual_norm
                ));
            } else if !fallback.is_empty() {
                p.reason = Some(format!(
                    "{fallback}fit RMS residual {:.2e}",
                    s.residual_norm
                ));
            }
            if let Some((bases, lf)) = s.fit.as_deref() {
                let vc = s.nondim.omega / std::f64::consts::TAU;
                let mut all: Vec<PointLine> =
                    lf.k.iter()
                        .zip(&lf.freq)
                        .zip(&lf.coef)
                        .map(|((kk, f), c)| PointLine {
                            label: label(bases, kk, spec.model.bearing.balls),
                            k: kk.clone(),
                            hz: f * vc,
                            amplitude: [c[0].hypot(c[1]), c[2].hypot(c[3])],
                        })
                        .collect();
                all.sort_by(|a, b| {
                    let (x, y) = (
                        a.amplitude[0].max(a.amplitude[1]),
                        b.amplitude[0].max(b.amplitude[1]),
                    );
                    y.total_cmp(&x)
                });
                all.truncate(lines);
                out.lines = all;
                out.bases = bases.clone();
                out.rms = rms(lf);
                let lv = out.rms[0].max(out.rms[1]);
                if lf.residual_rms > POOR_FIT * lv {
                    p.reason = Some(format!(
                        "{fallback}the line fit leaves an RMS residual of {:.3e} beside an RMS level of {lv:.3e} \
                         (more than {POOR_FIT}×): the response is not quasi-periodic on the model's line set",
                        lf.residual_rms
                    ));
                }
            }
            out.solution = Some(Box::new(s.clone()));
        }
    }
    out.point = p;
    out
}

/// Whether `s`, solved from `prev`, lost `prev`'s branch: the torus Newton from `prev`'s lines
/// failed (a second Newton from the d = 1 start, so more iterations in all than in the last
/// Newton, or the depth continuation answered), or the answer is the RK fallback (the transient
/// from `prev`'s state decides the branch).
pub fn lost_branch(prev: Option<&Solution>, s: &Solution) -> bool {
    prev.is_some()
        && (s.method == Method::RkFit
            || s.route == Route::DepthContinuation
            || s.total_iterations > s.iterations)
}

/// Whether the up and down levels `a`, `b` at one speed differ (the hysteresis rule).
fn passes_differ(a: f64, b: f64) -> bool {
    let d = (a - b).abs();
    a.is_finite() && b.is_finite() && d > JUMP_ABS && d > HYSTERESIS_REL * a.max(b)
}

fn level(p: &TorusPoint) -> f64 {
    p.rms[0].max(p.rms[1])
}

/// Per pass: for each line index, its amplitude at each point of the pass (NaN when the point
/// has no lines), and the set of indices among some point's largest.
struct PassLines {
    pass: Pass,
    speeds: Vec<f64>,
    /// `[point][line]` → (larger amplitude, its direction, hz), `None` where the point's line
    /// set lacks the line (an RK-fit fallback point has its own set).
    amp: Vec<Vec<Option<(f64, usize, f64)>>>,
    /// Line vectors and labels, in order of first appearance along the pass.
    names: Vec<(Vec<i64>, String)>,
    /// The index of each line vector in `names`.
    index: std::collections::HashMap<Vec<i64>, usize>,
    top: std::collections::BTreeSet<usize>,
}

/// Runs the sweep of a multi-base model, handing each point to `observer` as soon as it is
/// solved; [`EngineError::Cancelled`] when `cancel` is raised. `lines`: lines per point.
pub fn sweep(
    spec: &SweepSpec,
    lines: usize,
    observer: &mut dyn FnMut(&TorusPoint),
    cancel: &AtomicBool,
) -> Result<TorusSummary> {
    validate(spec, lines)?;
    let grid = spec.grid();
    let mut summary = TorusSummary {
        linear_estimates: sweep::linear_estimates(&spec.model, spec.options.samples),
        ..Default::default()
    };
    let passes: Vec<Pass> = match spec.direction {
        Direction::Up => vec![Pass::Up],
        Direction::Down => vec![Pass::Down],
        Direction::UpDown => vec![Pass::Up, Pass::Down],
    };
    let mut prev: Option<Solution> = None;
    // The end state of `prev` when it is an RK answer (the next fallback's start).
    let mut prev_end: Option<RkStart> = None;
    // Candidate jumps not confirmed in their pass (module doc), checked after both passes.
    let mut candidates: Vec<Jump> = Vec::new();
    let mut levels: Vec<(Pass, Vec<(f64, f64)>)> = Vec::new();
    let mut pass_lines: Vec<PassLines> = Vec::new();
    for pass in passes {
        let speeds: Vec<f64> = match pass {
            Pass::Up => grid.clone(),
            Pass::Down => grid.iter().rev().copied().collect(),
        };
        let mut branch = 0;
        let mut last: Option<TorusPoint> = None;
        let mut lv = Vec::new();
        let mut pl = PassLines {
            pass,
            speeds: Vec::new(),
            amp: Vec::new(),
            names: Vec::new(),
            index: Default::default(),
            top: Default::default(),
        };
        for &rpm in &speeds {
            if cancel.load(Ordering::Relaxed) {
                return Err(EngineError::Cancelled);
            }
            let mut ss = SolveSpec::new(spec.model.clone(), rpm);
            ss.options = spec.options.clone();
            ss.stability = true;
            let retry = Retry { rk_start: prev_end };
            let (r, end) = match solve_point(&ss, prev.as_ref(), &retry) {
                Ok((s, e)) => (Ok(s), e),
                Err(e) => (Err(e), None),
            };
            let warm_from = match &r {
                Ok(s) if s.method == Method::RkFit => prev_end.map(|w| w.from_rpm),
                _ => None,
            };
            if matches!(r, Err(EngineError::Cancelled)) || cancel.load(Ordering::Relaxed) {
                return Err(EngineError::Cancelled);
            }
            if let Err(e @ EngineError::InvalidInput { .. }) = &r {
                return Err(e.clone());
            }
            let mut tp = point_of(spec, rpm, pass, branch, &r, lines, warm_from);
            if let (Some(l), true) = (&last, tp.rms[0].is_finite()) {
                let (a, b) = (level(l), level(&tp));
                // Between two answers neither of which is a steady response (fallback fits that
                // do not follow their records: not quasi-periodic on the line set), the RMS
                // describes one record each, and a step between them is not a jump.
                if (l.point.converged || tp.point.converged)
                    && l.rms[0].is_finite()
                    && (a - b).abs() > JUMP_ABS
                    && a.max(b) > JUMP_RATIO * a.min(b)
                {
                    let jump = Jump {
                        pass,
                        from_rpm: l.point.speed_rpm,
                        to_rpm: rpm,
                        amplitude_before: a,
                        amplitude_after: b,
                        periods_integrated: tp.point.iterations,
                    };
                    let lost = r.as_ref().is_ok_and(|s| lost_branch(prev.as_ref(), s));
                    if lost {
                        branch += 1;
                        tp.point.branch = branch;
                        summary.jumps.push(jump);
                    } else {
                        candidates.push(jump);
                    }
                }
            }
            summary.points += 1;
            if !tp.point.converged {
                summary.failed_points += 1;
            }
            if let Ok(s) = &r {
                // Only an answer's lines enter the resonance scan: the lines of a fit that does
                // not follow its response (not converged) are not the response's spectrum.
                if let Some((bases, lf)) = s.fit.as_deref().filter(|_| s.converged) {
                    // The line set can differ between points (the torus set and an RK-fit
                    // fallback's): amplitudes are kept by line vector.
                    let vc = s.nondim.omega / std::f64::consts::TAU;
                    let mut row = vec![None; pl.names.len()];
                    for ((k, c), f) in lf.k.iter().zip(&lf.coef).zip(&lf.freq) {
                        let i = *pl.index.entry(k.clone()).or_insert_with(|| {
                            pl.names
                                .push((k.clone(), label(bases, k, spec.model.bearing.balls)));
                            pl.names.len() - 1
                        });
                        if row.len() <= i {
                            row.resize(i + 1, None);
                        }
                        let (x, y) = (c[0].hypot(c[1]), c[2].hypot(c[3]));
                        row[i] = Some((x.max(y), usize::from(y > x), f * vc));
                    }
                    pl.speeds.push(rpm);
                    pl.amp.push(row);
                    for l in &tp.lines {
                        if let Some(&i) = pl.index.get(&l.k) {
                            pl.top.insert(i);
                        }
                    }
                }
                if s.fit.is_some() {
                    prev = Some(s.clone());
                    prev_end = end;
                }
            }
            // The hysteresis rule compares steady responses only: a point that is not one
            // (a fallback fit that does not follow its record) has no level to compare.
            lv.push((
                rpm,
                if tp.point.converged {
                    level(&tp)
                } else {
                    f64::NAN
                },
            ));
            observer(&tp);
            last = Some(tp);
        }
        levels.push((pass, lv));
        pass_lines.push(pl);
    }
    for pl in &pass_lines {
        summary
            .resonances
            .extend(resonances(pl, &summary.linear_estimates));
    }
    if let [(Pass::Up, up), (Pass::Down, down)] = &levels[..] {
        summary.hysteresis = hysteresis(up, down);
        for j in candidates {
            if [j.from_rpm, j.to_rpm]
                .iter()
                .any(|&x| passes_differ(level_at(up, x), level_at(down, x)))
            {
                summary.jumps.push(j);
            }
        }
        summary.jumps.sort_by(|a, b| {
            (a.pass == Pass::Down)
                .cmp(&(b.pass == Pass::Down))
                .then(if a.pass == Pass::Down {
                    b.from_rpm.total_cmp(&a.from_rpm)
                } else {
                    a.from_rpm.total_cmp(&b.from_rpm)
                })
        });
    }
    summary.folds = summary
        .jumps
        .iter()
        .map(|j| Fold {
            speed_rpm: j.from_rpm,
            pass: j.pass,
        })
        .collect();
    Ok(summary)
}

/// One speed of the sweep: [`solve::solve_multi_base`] with the sweep's [`Retry`], and the RK
/// answer's end state.
fn solve_point(
    ss: &SolveSpec,
    prev: Option<&Solution>,
    retry: &Retry,
) -> Result<(Solution, Option<RkStart>)> {
    if ss.model.is_study_form() {
        return Ok((solve::solve_from(ss, prev)?, None));
    }
    ss.validate()?;
    let g = linefit::solve_general_with(ss, prev, retry)?;
    let mut sol = g.solution;
    if ss.stability {
        solve::attach_lyapunov(&mut sol)?;
    }
    let end = if sol.method == Method::RkFit {
        g.end_state
    } else {
        None
    };
    Ok((sol, end))
}

fn resonances(pl: &PassLines, lin: &[LinearEstimate]) -> Vec<LineResonance> {
    // Ascending speed order.
    let mut idx: Vec<usize> = (0..pl.speeds.len()).collect();
    idx.sort_by(|&a, &b| pl.speeds[a].total_cmp(&pl.speeds[b]));
    let mut out = Vec::new();
    for &i in &pl.top {
        // The points whose line set has line i, in ascending speed.
        let (pts, series): (Vec<usize>, Vec<(f64, usize, f64)>) = idx
            .iter()
            .filter_map(|&p| pl.amp[p].get(i).copied().flatten().map(|a| (p, a)))
            .unzip();
        if series.len() < 3 {
            continue;
        }
        let mut sorted: Vec<f64> = series.iter().map(|s| s.0).collect();
        sorted.sort_by(|a, b| a.total_cmp(b));
        let median = sorted[sorted.len() / 2];
        for j in 1..series.len() - 1 {
            let (a, dir, hz) = series[j];
            if a > series[j - 1].0
                && a > series[j + 1].0
                && a >= PEAK_MIN
                && a >= PEAK_OVER_MEDIAN * median
            {
                let (mode, natural_hz) = lin
                    .iter()
                    .map(|l| (l.direction, l.natural_hz))
                    .min_by(|x, y| (x.1 - hz).abs().total_cmp(&(y.1 - hz).abs()))
                    .unwrap_or((dir, f64::NAN));
                out.push(LineResonance {
                    pass: pl.pass,
                    speed_rpm: pl.speeds[pts[j]],
                    label: pl.names[i].1.clone(),
                    k: pl.names[i].0.clone(),
                    line_hz: hz,
                    direction: dir,
                    amplitude: a,
                    mode,
                    natural_hz,
                });
            }
        }
    }
    out.sort_by(|a, b| b.amplitude.total_cmp(&a.amplitude));
    out.truncate(MAX_RESONANCES);
    out
}

/// The level of a pass's `(speed, level)` list at `rpm` (NaN where the pass has no such speed).
fn level_at(pass: &[(f64, f64)], rpm: f64) -> f64 {
    pass.iter()
        .find(|d| (d.0 - rpm).abs() <= 1e-9 * rpm)
        .map_or(f64::NAN, |d| d.1)
}

fn hysteresis(up: &[(f64, f64)], down: &[(f64, f64)]) -> Vec<Hysteresis> {
    let mut out: Vec<Hysteresis> = Vec::new();
    let mut open: Option<Hysteresis> = None;
    for &(rpm, a) in up {
        let b = level_at(down, rpm);
        let d = (a - b).abs();
        if !passes_differ(a, b) {
            out.extend(open.take());
            continue;
        }
        let h = open.get_or_insert(Hysteresis {
            from_rpm: rpm,
            to_rpm: rpm,
            max_difference: d,
        });
        h.to_rpm = rpm;
        h.max_difference = h.max_difference.max(d);
    }
    out.extend(open);
    out
}
