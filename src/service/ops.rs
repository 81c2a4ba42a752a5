//! The operations beyond `solve`: sweep, spectrum, compare, resonance, stiffness and damping
//! fits, simulate, frequencies. Each validates its wire request (naming fields), calls the
//! engine, and shapes the wire answer; both transports and the CLI's `--local` mode call these.

use crate::api::ops::*;
use crate::api::{Coefficients, FrequenciesJson, ModelJson, SolverJson};
use crate::engine::identify::{self, DecayFitSpec, LoadPoint, StiffnessFitSpec};
use crate::engine::kinematics::Frequencies;
use crate::engine::model::{validate_speed, Model};
use crate::engine::solve::{self, SolveSpec};
use crate::engine::spectrum::{self, HarmonicComparison, Window};
use crate::engine::sweep::{
    self, Direction, Pass, ResonanceKind, SweepPoint, SweepSpec, SweepSummary,
};
use crate::engine::torus_sweep::{self, TorusPoint, TorusSummary};
use crate::engine::{rk, EngineError, Result};
use std::sync::atomic::AtomicBool;

pub(crate) fn required(field: &str, v: Option<f64>, what: &str) -> Result<f64> {
    v.ok_or_else(|| EngineError::invalid(field, format!("is required ({what})")))
}

pub(crate) fn model_of(m: &Option<ModelJson>) -> Result<Model> {
    m.clone().unwrap_or_default().to_engine()
}

fn xy(d: usize) -> String {
    if d == 0 {
        "x".into()
    } else {
        "y".into()
    }
}

/// Parses a sweep direction.
pub fn parse_direction(field: &str, d: Option<&str>, default: Direction) -> Result<Direction> {
    match d {
        None => Ok(default),
        Some("up") => Ok(Direction::Up),
        Some("down") => Ok(Direction::Down),
        Some("up_down") => Ok(Direction::UpDown),
        Some(o) => Err(EngineError::invalid(
            field,
            format!("must be one of \"up\", \"down\", \"up_down\", got {o:?}"),
        )),
    }
}

/// The engine's sweep spec for a request, validated (a multi-base model by
/// [`torus_sweep::validate`], every other by [`SweepSpec::validate`]).
pub fn sweep_spec(req: &SweepRequest) -> Result<SweepSpec> {
    let spec = sweep_spec_unchecked(req)?;
    if spec.model.is_study_form() {
        spec.validate()?;
    } else {
        torus_sweep::validate(&spec, req.lines.unwrap_or(torus_sweep::DEFAULT_LINES))?;
    }
    Ok(spec)
}

fn sweep_spec_unchecked(req: &SweepRequest) -> Result<SweepSpec> {
    let spec = SweepSpec {
        model: model_of(&req.model)?,
        options: SolverJson {
            harmonics: req.harmonics,
            samples: req.samples,
            tolerance: req.tolerance,
            max_iterations: req.max_iterations,
            period: req.period,
            truncation_tolerance: req.truncation_tolerance,
            ..Default::default()
        }
        .to_engine()?,
        from_rpm: required("from_rpm", req.from_rpm, "first speed in rpm")?,
        to_rpm: required("to_rpm", req.to_rpm, "last speed in rpm")?,
        step_rpm: required("step_rpm", req.step_rpm, "grid step in rpm")?,
        direction: parse_direction("direction", req.direction.as_deref(), Direction::Up)?,
    };
    Ok(spec)
}

/// A sweep point on the wire.
pub fn point_json(p: &SweepPoint) -> SweepPointJson {
    let k = p.harmonics;
    let per = 2 * k + 1;
    let dir = |d: usize| {
        let z = &p.coefficients[d * per..(d + 1) * per];
        crate::api::Series {
            mean: z[0],
            cos: (1..=k).map(|h| z[2 * h - 1]).collect(),
            sin: (1..=k).map(|h| z[2 * h]).collect(),
        }
    };
    SweepPointJson {
        speed_rpm: p.speed_rpm,
        direction: p.pass.as_str().into(),
        converged: p.converged,
        stable: p.stability.as_ref().map(|s| s.stable),
        max_floquet_multiplier: p.stability.as_ref().map(|s| s.max_floquet_multiplier),
        instability: p.instability.map(|i| i.as_str().into()),
        confirmed_by_integration: p.confirmed_by_integration,
        branch: p.branch,
        amplitude: Amplitudes {
            x: (1..=k).map(|h| p.amplitude(0, h)).collect(),
            y: (1..=k).map(|h| p.amplitude(1, h)).collect(),
        },
        coefficients: Coefficients {
            x: dir(0),
            y: dir(1),
        },
        iterations: p.iterations,
        residual_norm: p.residual_norm.is_finite().then_some(p.residual_norm),
        truncation_estimate: p.truncation_estimate,
        harmonics: p.harmonics,
        reason: p.reason.clone(),
        period: p.period,
        multi_base: None,
        attractor: p.attractor.as_ref().map(|a| {
            Box::new(SweepAttractorJson {
                class: a.class.as_str().into(),
                period: a.class.period(),
                lyapunov_per_s: a.lyapunov_per_s,
                lyapunov_spread: a.lyapunov_spread,
                second_frequency_hz: a.second_frequency_hz,
                reason: a.reason.clone(),
                transient_periods: a.transient_periods,
            })
        }),
    }
}

fn pass_str(p: Pass) -> String {
    p.as_str().into()
}

/// The summary on the wire.
pub fn summary_json(s: &SweepSummary) -> SweepSummaryJson {
    SweepSummaryJson {
        points: s.points,
        resonances: s
            .resonances
            .iter()
            .map(|r| ResonanceJson {
                speed_rpm: r.speed_rpm,
                direction: xy(r.direction),
                harmonic: r.harmonic,
                kind: match r.kind {
                    ResonanceKind::Primary => "primary".into(),
                    ResonanceKind::Superharmonic => "superharmonic".into(),
                },
                amplitude: r.amplitude,
                pass: pass_str(r.pass),
                at_fold: r.at_fold,
                mode: xy(r.mode),
                linear_rpm: r.linear_rpm,
            })
            .collect(),
        jumps: s
            .jumps
            .iter()
            .map(|j| JumpJson {
                direction: pass_str(j.pass),
                from_rpm: j.from_rpm,
                to_rpm: j.to_rpm,
                amplitude_before: j.amplitude_before,
                amplitude_after: j.amplitude_after,
                periods_integrated: j.periods_integrated,
            })
            .collect(),
        folds: s
            .folds
            .iter()
            .map(|f| FoldJson {
                speed_rpm: f.speed_rpm,
                direction: pass_str(f.pass),
            })
            .collect(),
        linear_estimates: s.linear_estimates.iter().map(linear_json).collect(),
        continuation_steps: s.continuation_steps,
        failed_points: s.failed_points,
        period_switches: s
            .period_switches
            .iter()
            .map(|p| PeriodSwitchJson {
                direction: pass_str(p.pass),
                speed_rpm: p.speed_rpm,
                from_period: p.from_period,
                to_period: p.to_period,
                reason: p.reason.clone(),
            })
            .collect(),
        multi_base: None,
    }
}

fn linear_json(l: &sweep::LinearEstimate) -> LinearEstimateJson {
    LinearEstimateJson {
        direction: xy(l.direction),
        mean_stiffness_n_per_m: l.mean_stiffness_n_per_m,
        natural_hz: l.natural_hz,
        primary_rpm: l.primary_rpm,
        superharmonic_rpm: l.superharmonic_rpm.clone(),
    }
}

/// `Sweep`: each point goes to `on_point` as soon as it is solved; `cancel` stops the sweep
/// between points (the transport raises it when the client leaves or the deadline passes).
/// `threads`: how many threads a study-form sweep may use, this one included (its attractor
/// characterisations run on the others, [`sweep::sweep_on`]; the points are the same).
pub fn sweep(
    req: &SweepRequest,
    on_point: &mut dyn FnMut(SweepPointJson),
    cancel: &AtomicBool,
    threads: usize,
) -> Result<SweepSummaryJson> {
    let spec = sweep_spec(req)?;
    if !spec.model.is_study_form() {
        let lines = req.lines.unwrap_or(torus_sweep::DEFAULT_LINES);
        let s = torus_sweep::sweep(
            &spec,
            lines,
            &mut |p: &TorusPoint| on_point(torus_point_json(p)),
            cancel,
        )?;
        return Ok(torus_summary_json(&s));
    }
    let s = sweep::sweep_on(
        &spec,
        &mut |p: &SweepPoint| on_point(point_json(p)),
        cancel,
        threads,
    )?;
    Ok(summary_json(&s))
}

/// A multi-base sweep point on the wire: the d = 1 fields of [`point_json`] (the VC harmonics
/// of its lines) and `multi_base`; a point without a signal (its solve failed: `reason` says
/// why) has no `multi_base`, rather than NaN levels.
pub fn torus_point_json(p: &TorusPoint) -> SweepPointJson {
    let mut j = point_json(&p.point);
    if !(p.rms[0].is_finite() && p.rms[1].is_finite()) {
        return j;
    }
    let q = p
        .point
        .stability
        .as_ref()
        .and_then(|s| s.lyapunov.as_deref());
    j.multi_base = Some(Box::new(MultiBasePointJson {
        bases: p
            .bases
            .iter()
            .map(|b| crate::api::BaseJson {
                name: b.name.into(),
                hz: b.hz,
            })
            .collect(),
        lines: p
            .lines
            .iter()
            .map(|l| SweepLineJson {
                k: l.k.clone(),
                label: l.label.clone(),
                frequency_hz: l.hz,
                amplitude: crate::api::MeanJson {
                    x: l.amplitude[0],
                    y: l.amplitude[1],
                },
            })
            .collect(),
        rms: crate::api::MeanJson {
            x: p.rms[0],
            y: p.rms[1],
        },
        lyapunov_per_s: q.map(|q| q.lyapunov_per_s),
        lyapunov_spread: q.map(|q| q.spread_per_s),
        verdict: q.map(|q| q.verdict.as_str().into()),
    }));
    j
}

/// A multi-base sweep's summary on the wire.
pub fn torus_summary_json(s: &TorusSummary) -> SweepSummaryJson {
    let base = SweepSummary {
        points: s.points,
        jumps: s.jumps.clone(),
        folds: s.folds.clone(),
        linear_estimates: s.linear_estimates.clone(),
        failed_points: s.failed_points,
        ..Default::default()
    };
    let mut j = summary_json(&base);
    j.multi_base = Some(MultiBaseSummaryJson {
        resonances: s
            .resonances
            .iter()
            .map(|r| LineResonanceJson {
                pass: pass_str(r.pass),
                speed_rpm: r.speed_rpm,
                label: r.label.clone(),
                k: r.k.clone(),
                line_hz: r.line_hz,
                direction: xy(r.direction),
                amplitude: r.amplitude,
                mode: xy(r.mode),
                natural_hz: r.natural_hz,
            })
            .collect(),
        hysteresis: s
            .hysteresis
            .iter()
            .map(|h| HysteresisJson {
                from_rpm: h.from_rpm,
                to_rpm: h.to_rpm,
                max_difference: h.max_difference,
            })
            .collect(),
    });
    j
}

fn parse_window(w: Option<&str>) -> Result<Window> {
    match w {
        None | Some("hann") => Ok(Window::Hann),
        Some("flat_top") => Ok(Window::FlatTop),
        Some("rectangular") => Ok(Window::Rectangular),
        Some(o) => Err(EngineError::invalid(
            "window",
            format!("must be one of \"hann\", \"flat_top\", \"rectangular\", got {o:?}"),
        )),
    }
}

pub(crate) fn spectrum_json(
    s: &spectrum::Spectrum,
    source: &str,
    units: &str,
    f: &Frequencies,
) -> SpectrumResponse {
    SpectrumResponse {
        source: source.into(),
        peaks: s
            .peaks
            .iter()
            .map(|p| PeakJson {
                frequency_hz: p.frequency_hz,
                amplitude: p.amplitude,
                direction: p.direction.as_str().into(),
                label: p.label.clone(),
            })
            .collect(),
        frequency_hz: s.frequency_hz.clone(),
        x: s.x.clone(),
        y: s.y.clone(),
        resolution_hz: s.resolution_hz,
        units: units.into(),
        frequencies: FrequenciesJson::from(f),
    }
}

/// The checks of [`spectrum`] that need no solve (the transports make them before queueing it,
/// so a bad request is a 400 even when the server is busy).
pub fn validate_spectrum(req: &SpectrumRequest) -> Result<()> {
    let model = model_of(&req.model)?;
    let rpm = required("speed_rpm", req.speed_rpm, "shaft speed in rpm")?;
    validate_speed("speed_rpm", rpm)?;
    parse_window(req.window.as_deref())?;
    match &req.signal {
        Some(sig) => spectrum::validate_signal(&sig.x, &sig.y, sig.sample_rate_hz),
        None => {
            let mut spec = SolveSpec::new(model, rpm);
            spec.options = line_options(req)?;
            spec.validate()
        }
    }
}

fn line_options(req: &SpectrumRequest) -> Result<crate::engine::model::SolverOptions> {
    SolverJson {
        harmonics: req.harmonics,
        samples: req.samples,
        ..Default::default()
    }
    .to_engine()
}

/// A signal spectrum's peaks relabelled by the line combinations of a model beyond the study's
/// form (its bases, E27, and the default line set of linefit.rs at `harmonics`): each peak takes
/// the label of the nearest line within the spectral resolution, or none.
fn label_by_lines(r: &mut SpectrumResponse, model: &Model, f: &Frequencies, harmonics: usize) {
    use crate::engine::{excitation, label, linefit};
    let bases = excitation::bases(model, f);
    let balls = model.bearing.balls;
    let rates: Vec<f64> = bases.iter().map(|b| b.hz / f.vc_hz).collect();
    let set = linefit::line_set(&rates, &linefit::default_orders(&bases, balls, harmonics));
    for p in &mut r.peaks {
        p.label = label::nearest_line(&bases, &set, balls, p.frequency_hz, r.resolution_hz);
    }
}

/// `Spectrum`: of a measured signal, or the line spectrum of the HB steady state. With a
/// measured signal and a model beyond the study's form (unbalance, inner-race or ball defects),
/// the peaks are labelled by that model's line combinations (`BPFI−1X`, `2BSF−FTF`, …) within
/// the spectral resolution.
pub fn spectrum(req: &SpectrumRequest) -> Result<SpectrumResponse> {
    let model = model_of(&req.model)?;
    let rpm = required("speed_rpm", req.speed_rpm, "shaft speed in rpm")?;
    validate_speed("speed_rpm", rpm)?;
    let f = Frequencies::new(&model.bearing, rpm);
    let window = parse_window(req.window.as_deref())?;
    match &req.signal {
        Some(sig) => {
            let s = spectrum::signal_spectrum(
                &sig.x,
                &sig.y,
                sig.sample_rate_hz,
                &model.bearing,
                rpm,
                window,
            )?;
            let mut r = spectrum_json(&s, "signal", "signal", &f);
            if !model.is_study_form() {
                label_by_lines(&mut r, &model, &f, line_options(req)?.harmonics);
            }
            Ok(r)
        }
        None => {
            let mut spec = SolveSpec::new(model, rpm);
            spec.options = line_options(req)?;
            let sol = solve::solve(&spec, None)?;
            if !sol.converged {
                return Err(EngineError::Numerical(format!(
                    "the steady state did not converge ({}, residual {:.3e} after {} iterations); no spectrum",
                    sol.termination.as_str(), sol.residual_norm, sol.iterations
                )));
            }
            let s = spectrum::line_spectrum(&sol, &spec.model.bearing, rpm);
            Ok(spectrum_json(&s, "line", "delta0", &f))
        }
    }
}

fn harmonic_json(h: &HarmonicComparison) -> HarmonicComparisonJson {
    HarmonicComparisonJson {
        harmonic: h.harmonic,
        frequency_hz: h.frequency_hz,
        label: h.label.clone(),
        healthy_m: h.healthy_m,
        defective_m: h.defective_m,
        ratio: h.ratio,
    }
}

/// The inputs of [`compare`], checked: the defective model, the speed, the options.
fn compare_inputs(
    req: &CompareRequest,
) -> Result<(Model, f64, crate::engine::model::SolverOptions)> {
    let mut defective = model_of(&req.model)?;
    if defective.all_defects().next().is_none() {
        defective.defect = Some(crate::engine::Defect::default());
    }
    let rpm = required("speed_rpm", req.speed_rpm, "shaft speed in rpm")?;
    validate_speed("speed_rpm", rpm)?;
    let options = SolverJson {
        harmonics: req.harmonics,
        samples: req.samples,
        ..Default::default()
    }
    .to_engine()?;
    Ok((defective, rpm, options))
}

/// The general form's options are refused without `models`.
fn legacy_form(req: &CompareRequest) -> Result<()> {
    for (field, given) in [
        ("max_lines", req.max_lines.is_some()),
        ("floor", req.floor.is_some()),
        ("ratio", req.ratio.is_some()),
    ] {
        if given {
            return Err(EngineError::invalid(
                field,
                "applies only to the comparison of models (give models)",
            ));
        }
    }
    Ok(())
}

/// The checks of [`compare`] that need no solve.
pub fn validate_compare(req: &CompareRequest) -> Result<()> {
    if req.models.is_some() {
        return super::compare::validate(req);
    }
    legacy_form(req)?;
    let (model, rpm, options) = compare_inputs(req)?;
    let mut spec = SolveSpec::new(model, rpm);
    spec.options = options;
    spec.validate()
}

/// `Compare`: healthy vs defective at one speed.
pub fn compare(req: &CompareRequest) -> Result<CompareResponse> {
    if req.models.is_some() {
        return super::compare::compare_models(req);
    }
    legacy_form(req)?;
    let (defective, rpm, options) = compare_inputs(req)?;
    let mut healthy = defective.clone();
    healthy.clear_defects();
    let run = |m: Model| {
        let mut s = SolveSpec::new(m, rpm);
        s.options = options.clone();
        solve::solve(&s, None)
    };
    let (h, d) = (run(healthy)?, run(defective)?);
    let c = spectrum::compare(&h, &d);
    let dir = |x: &spectrum::DirectionComparison| DirectionComparisonJson {
        basic: x.basic.as_ref().map(harmonic_json),
        second: x.second.as_ref().map(harmonic_json),
        harmonics: x.harmonics.iter().map(harmonic_json).collect(),
    };
    Ok(CompareResponse {
        speed_rpm: rpm,
        fundamental_hz: c.fundamental_hz,
        harmonics: c.harmonics,
        converged: h.converged && d.converged,
        x: dir(&c.x),
        y: dir(&c.y),
        ..Default::default()
    })
}

/// The sweep of [`resonance`], checked.
fn resonance_spec(req: &ResonanceRequest) -> Result<SweepSpec> {
    sweep_spec(&SweepRequest {
        model: req.model.clone(),
        from_rpm: Some(req.from_rpm.unwrap_or(1000.0)),
        to_rpm: Some(req.to_rpm.unwrap_or(6000.0)),
        step_rpm: Some(req.step_rpm.unwrap_or(25.0)),
        direction: Some(req.direction.clone().unwrap_or_else(|| "up_down".into())),
        ..Default::default()
    })
}

/// The checks of [`resonance`] that need no solve.
pub fn validate_resonance(req: &ResonanceRequest) -> Result<()> {
    resonance_spec(req).map(|_| ())
}

/// `Resonance`: E17–E20 and the nonlinear peaks of a sweep (default 1000→6000 rpm, 25 rpm,
/// up and down), on `threads` threads as [`sweep`].
pub fn resonance(
    req: &ResonanceRequest,
    cancel: &AtomicBool,
    threads: usize,
) -> Result<ResonanceResponse> {
    let spec = resonance_spec(req)?;
    let s = sweep::sweep_on(&spec, &mut |_p: &SweepPoint| {}, cancel, threads)?;
    let j = summary_json(&s);
    Ok(ResonanceResponse {
        linear_estimates: j.linear_estimates,
        resonances: j.resonances,
        jumps: j.jumps,
    })
}

/// The checks of [`fit_stiffness`] that need no fit.
pub fn validate_fit_stiffness(req: &StiffnessFitRequest) -> Result<()> {
    stiffness_spec(req).validate()
}

fn stiffness_spec(req: &StiffnessFitRequest) -> StiffnessFitSpec {
    let d = StiffnessFitSpec::default();
    StiffnessFitSpec {
        measurements: req
            .measurements
            .iter()
            .map(|m| LoadPoint {
                load_n: m.load_n,
                displacement_m: m.displacement_m,
            })
            .collect(),
        radial_clearance_m: req.radial_clearance_m.unwrap_or(d.radial_clearance_m),
        rotor_weight_n: req.rotor_weight_n.unwrap_or(d.rotor_weight_n),
        space_angle_rad: req.space_angle_rad.unwrap_or(d.space_angle_rad),
        fit_clearance: req.fit_clearance.unwrap_or(false),
        balls_in_contact: req.balls_in_contact.unwrap_or(d.balls_in_contact),
        ball_diameter_m: req.ball_diameter_m.unwrap_or(d.ball_diameter_m),
        contact_angle_rad: req.contact_angle_rad.unwrap_or(d.contact_angle_rad),
    }
}

/// `FitStiffness`: E21 least squares with E22 beside it.
pub fn fit_stiffness(req: &StiffnessFitRequest) -> Result<StiffnessFitResponse> {
    let f = identify::fit_stiffness(&stiffness_spec(req))?;
    Ok(StiffnessFitResponse {
        contact_stiffness_n_per_m1_5: f.contact_stiffness_n_per_m1_5,
        ci95: f.ci95,
        residuals: f.residuals,
        rms_residual_n: f.rms_residual_n,
        radial_clearance_m: f.radial_clearance_m,
        clearance_ci95: f.clearance_ci95,
        radial_stiffness_n_per_m: f.radial_stiffness_n_per_m,
        radial_stiffness_load_n: f.radial_stiffness_load_n,
        points: f.points,
    })
}

fn decay_spec(req: &DampingFitRequest) -> DecayFitSpec {
    DecayFitSpec {
        time_s: req.time_s.clone(),
        displacement_m: req.displacement_m.clone(),
        mass_kg: req.mass_kg.unwrap_or(22.0),
    }
}

/// The checks of [`fit_damping`] that need no peak search.
pub fn validate_fit_damping(req: &DampingFitRequest) -> Result<()> {
    decay_spec(req).validate()
}

/// `FitDamping`: E23 over all peaks of a free decay.
pub fn fit_damping(req: &DampingFitRequest) -> Result<DampingFitResponse> {
    let f = identify::fit_decay(&decay_spec(req))?;
    Ok(DampingFitResponse {
        damping_n_s_per_m: f.damping_n_s_per_m,
        ci95: f.ci95,
        decay_rate_per_s: f.decay_rate_per_s,
        damped_frequency_hz: f.damped_frequency_hz,
        damping_ratio: f.damping_ratio,
        peaks: f.peaks,
        rms_log_residual: f.rms_log_residual,
    })
}

/// Output samples a simulation may return (20 s at 16384 Hz, x and y).
pub const MAX_SIMULATE_SAMPLES: f64 = 400_000.0;

/// The inputs of [`simulate`], checked: model, speed, sample rate, duration, and whether it
/// starts from the steady state (`start: "steady"`, the default) or from rest.
fn simulate_inputs(req: &SimulateRequest) -> Result<(Model, f64, f64, f64, bool)> {
    let model = model_of(&req.model)?;
    let rpm = required("speed_rpm", req.speed_rpm, "shaft speed in rpm")?;
    validate_speed("speed_rpm", rpm)?;
    let fs = req.sample_rate_hz.unwrap_or(16384.0);
    if !fs.is_finite() || fs <= 0.0 || fs > 1e6 {
        return Err(EngineError::invalid(
            "sample_rate_hz",
            format!("must be in (0, 1e6] Hz, got {fs}"),
        ));
    }
    let dur = req.duration_s.unwrap_or(0.25);
    if !dur.is_finite() || dur <= 0.0 || dur > 20.0 {
        return Err(EngineError::invalid(
            "duration_s",
            format!("must be in (0, 20] s, got {dur}"),
        ));
    }
    if dur * fs > MAX_SIMULATE_SAMPLES {
        return Err(EngineError::invalid(
            "duration_s",
            format!(
                "duration × sample rate must be at most {MAX_SIMULATE_SAMPLES} samples, got {}",
                dur * fs
            ),
        ));
    }
    let from_steady = match req.start.as_deref() {
        None | Some("steady") => true,
        Some("rest") => false,
        Some(o) => {
            return Err(EngineError::invalid(
                "start",
                format!("must be \"steady\" or \"rest\", got {o:?}"),
            ))
        }
    };
    Ok((model, rpm, fs, dur, from_steady))
}

/// The checks of [`simulate`] that need no integration.
pub fn validate_simulate(req: &SimulateRequest) -> Result<()> {
    simulate_inputs(req).map(|_| ())
}

/// `Simulate`: an RK time series at the requested sample rate (the integrator's own steps are
/// adaptive; output times are step boundaries, so no interpolation error is added).
pub fn simulate(req: &SimulateRequest) -> Result<SimulateResponse> {
    let (model, rpm, fs, dur, from_steady) = simulate_inputs(req)?;
    let spec = SolveSpec::new(model, rpm);
    let nd = crate::engine::model::Nondim::new(&spec.model, rpm);
    let rest = || {
        let st = solve::static_equilibrium(&nd, 1024);
        [st.z[0], st.z[1], 0.0, 0.0]
    };
    // A model outside the study's form has no periodic steady state to start on: it starts at
    // rest (the static equilibrium), like `start: "rest"`.
    let start = if from_steady && spec.model.is_study_form() {
        let s = solve::solve(&spec, None)?;
        if s.converged {
            s.initial_state()
        } else {
            rest()
        }
    } else {
        rest()
    };
    let out = rk::simulate(
        &nd,
        start,
        0,
        dur,
        fs,
        rk::RkOptions {
            rtol: 1e-9,
            atol: 1e-11,
        },
    )
    .ok_or_else(|| {
        crate::engine::cancel::check().err().unwrap_or_else(|| {
            EngineError::Numerical("the time integration failed (state not finite)".into())
        })
    })?;
    let l = nd.length_scale_m;
    Ok(SimulateResponse {
        sample_rate_hz: fs,
        time_s: out.iter().map(|q| q[0]).collect(),
        x_m: out.iter().map(|q| q[1] * l).collect(),
        y_m: out.iter().map(|q| q[2] * l).collect(),
        fundamental_hz: nd.omega / (2.0 * std::f64::consts::PI),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::api::tests::names;

    #[test]
    fn the_documented_choices_are_the_accepted_ones() {
        use crate::api::{DirectionName, StartName, WindowName};
        for d in names(&[
            DirectionName::Up,
            DirectionName::Down,
            DirectionName::UpDown,
        ]) {
            parse_direction("direction", Some(&d), Direction::Up).unwrap();
        }
        assert!(parse_direction("direction", Some("sideways"), Direction::Up).is_err());
        for w in names(&[
            WindowName::Hann,
            WindowName::FlatTop,
            WindowName::Rectangular,
        ]) {
            parse_window(Some(&w)).unwrap();
        }
        assert!(parse_window(Some("kaiser")).is_err());
        // `start` is matched inside `simulate`; an unknown one is refused before any work,
        // the documented ones get past that check (a short run from rest).
        let req = |start: &str| SimulateRequest {
            speed_rpm: Some(4055.0),
            duration_s: Some(0.001),
            start: Some(start.into()),
            ..Default::default()
        };
        for s in names(&[StartName::Steady, StartName::Rest]) {
            simulate(&req(&s)).unwrap();
        }
        assert_eq!(simulate(&req("later")).unwrap_err().field(), Some("start"));
    }
}
