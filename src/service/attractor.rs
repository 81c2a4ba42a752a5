//! `Attractor` and `Bifurcation` (MODEL.md §12, E31–E33): the wire requests checked (naming
//! fields), the engine's [`crate::engine::attractor`] and [`crate::engine::bifurcation`] run,
//! the answers shaped for the wire. Both transports and the CLI's `--local` mode call these.

use super::ops::{model_of, parse_direction, required, spectrum_json};
use crate::api::attractor::*;
use crate::engine::attractor::{self, Attractor, AttractorOptions};
use crate::engine::bifurcation::{
    self, BifurcationPoint, BifurcationSpec, BifurcationSummary, FoundAttractor, MultistartOptions,
    StartKind,
};
use crate::engine::kinematics::Frequencies;
use crate::engine::model::{validate_speed, Model};
use crate::engine::sweep::Direction;
use crate::engine::{EngineError, Result};

/// Most random starts over the wire (each is a full characterisation).
pub const MAX_WIRE_MULTISTART: usize = 16;
/// Most transient periods over the wire.
pub const MAX_WIRE_TRANSIENT: usize = 20_000;
/// Most window periods over the wire.
pub const MAX_WIRE_WINDOW: usize = 2048;

fn start_of(field: &str, s: &Option<Vec<f64>>) -> Result<Option<[f64; 4]>> {
    match s {
        None => Ok(None),
        Some(v) if v.len() == 4 => Ok(Some([v[0], v[1], v[2], v[3]])),
        Some(v) => Err(EngineError::invalid(
            field,
            format!("must hold 4 numbers [x, x', y, y'], got {}", v.len()),
        )),
    }
}

/// The engine's options from the wire's over `base`, checked (fields `options.*`).
pub fn options_of(
    o: &Option<AttractorOptionsJson>,
    base: AttractorOptions,
) -> Result<AttractorOptions> {
    let mut a = base;
    if let Some(o) = o {
        let cap = |field: &str, v: Option<usize>, max: usize, d: usize| -> Result<usize> {
            match v {
                Some(v) if v > max => Err(EngineError::invalid(
                    field,
                    format!("must be at most {max}, got {v}"),
                )),
                Some(v) => Ok(v),
                None => Ok(d),
            }
        };
        a.transient_periods_min = cap(
            "options.transient_periods_min",
            o.transient_periods_min,
            MAX_WIRE_TRANSIENT,
            a.transient_periods_min,
        )?;
        a.transient_periods_max = cap(
            "options.transient_periods_max",
            o.transient_periods_max,
            MAX_WIRE_TRANSIENT,
            a.transient_periods_max.max(a.transient_periods_min),
        )?;
        a.window_periods = cap(
            "options.window_periods",
            o.window_periods,
            MAX_WIRE_WINDOW,
            a.window_periods,
        )?;
        a.max_period = o.max_period.unwrap_or(a.max_period);
        a.lyapunov = o.lyapunov.unwrap_or(a.lyapunov);
        a.lyapunov_warmup_periods = o
            .lyapunov_warmup_periods
            .unwrap_or(a.lyapunov_warmup_periods);
        a.tolerance = o.tolerance.unwrap_or(a.tolerance);
        if let Some(r) = o.rtol {
            a.rk.rtol = r;
            a.rk.atol = (r * 1e-2).max(1e-15);
        }
    }
    a.validate()?;
    Ok(a)
}

type AttractorInputs = (
    Model,
    f64,
    Option<[f64; 4]>,
    AttractorOptions,
    Option<MultistartOptions>,
);

fn attractor_inputs(req: &AttractorRequest) -> Result<AttractorInputs> {
    let model = model_of(&req.model)?;
    let rpm = required("speed_rpm", req.speed_rpm, "shaft speed in rpm")?;
    validate_speed("speed_rpm", rpm)?;
    let start = start_of("start", &req.start)?;
    if let Some(s) = &start {
        attractor::validate_start("start", s)?;
    }
    let opts = options_of(&req.options, AttractorOptions::default())?;
    let ms = match &req.multistart {
        None => None,
        Some(m) => {
            let d = MultistartOptions::default();
            let ms = MultistartOptions {
                count: m.count.unwrap_or(d.count),
                size: m.size.unwrap_or(d.size),
                seed: m.seed.unwrap_or(d.seed),
            };
            if ms.count > MAX_WIRE_MULTISTART {
                return Err(EngineError::invalid(
                    "multistart.count",
                    format!("must be in 0..={MAX_WIRE_MULTISTART}, got {}", ms.count),
                ));
            }
            ms.validate()?;
            Some(ms)
        }
    };
    Ok((model, rpm, start, opts, ms))
}

/// The checks of [`attractor`] that need no integration.
pub fn validate_attractor(req: &AttractorRequest) -> Result<()> {
    attractor_inputs(req).map(|_| ())
}

/// An engine attractor on the wire.
pub fn attractor_json(a: &Attractor, model: &Model) -> AttractorJson {
    let f = Frequencies::new(&model.bearing, a.speed_rpm);
    let spp = if a.trajectory.is_empty() {
        0.0
    } else {
        // The trajectory is sampled like the spectrum's signal.
        a.forcing_frequency_hz * AttractorOptions::default().samples_per_period as f64
    };
    AttractorJson {
        speed_rpm: a.speed_rpm,
        class: a.class.as_str().into(),
        period: a.class.period(),
        lyapunov_per_s: a.lyapunov_per_s,
        lyapunov_spread: a.lyapunov_spread,
        second_frequency_hz: a.second_frequency_hz,
        rotation_number: a.rotation_number,
        poincare: a.poincare.clone(),
        final_state: a.final_state,
        transient_periods: a.transient_periods,
        period_defect: a.period_defect.is_finite().then_some(a.period_defect),
        tolerance: a.tolerance,
        forcing_frequency_hz: a.forcing_frequency_hz,
        length_scale_m: crate::engine::model::Nondim::new(model, a.speed_rpm).length_scale_m,
        reason: a.reason.clone(),
        spectrum: a
            .spectrum
            .as_ref()
            .map(|s| spectrum_json(s, "signal", "delta0", &f)),
        trajectory: (!a.trajectory.is_empty()).then(|| TrajectoryJson {
            sample_rate_hz: spp,
            x: a.trajectory.iter().map(|p| p[0]).collect(),
            y: a.trajectory.iter().map(|p| p[1]).collect(),
        }),
    }
}

fn found_json(f: &FoundAttractor, model: &Model) -> FoundAttractorJson {
    FoundAttractorJson {
        attractor: attractor_json(&f.attractor, model),
        starts: f
            .starts
            .iter()
            .map(|s| StartJson {
                kind: s.kind.as_str().into(),
                index: match s.kind {
                    StartKind::Random { index } => Some(index),
                    _ => None,
                },
                state: s.state,
            })
            .collect(),
    }
}

/// `Attractor`: the attractor from `start` (or the static state); with `multistart` also every
/// distinct attractor of the search (the first entry's starts include the one answered).
pub fn attractor(req: &AttractorRequest) -> Result<AttractorResponse> {
    let (model, rpm, start, opts, ms) = attractor_inputs(req)?;
    match ms {
        None => {
            let a = attractor::characterise(&model, rpm, start, &opts)?;
            Ok(AttractorResponse {
                attractor: attractor_json(&a, &model),
                attractors: Vec::new(),
            })
        }
        Some(ms) => {
            let found = bifurcation::multistart(&model, rpm, start, &ms, &opts)?;
            // The answer's own attractor: the given start's, else the static start's.
            let want = if start.is_some() {
                StartKind::Given
            } else {
                StartKind::Static
            };
            let main = found
                .iter()
                .find(|f| f.starts.iter().any(|s| s.kind == want))
                .ok_or_else(|| EngineError::Numerical("multistart lost its own start".into()))?;
            Ok(AttractorResponse {
                attractor: attractor_json(&main.attractor, &model),
                attractors: found.iter().map(|f| found_json(f, &model)).collect(),
            })
        }
    }
}

/// The engine's diagram spec for a request, validated.
pub fn bifurcation_spec(req: &BifurcationRequest) -> Result<BifurcationSpec> {
    let model = model_of(&req.model)?;
    let mut spec = BifurcationSpec::new(
        model,
        required("from_rpm", req.from_rpm, "first speed in rpm")?,
        required("to_rpm", req.to_rpm, "last speed in rpm")?,
        required("step_rpm", req.step_rpm, "grid step in rpm")?,
    );
    spec.direction = parse_direction("direction", req.direction.as_deref(), Direction::Up)?;
    spec.options = options_of(&req.options, spec.options.clone())?;
    spec.max_points_per_speed = req
        .max_points_per_speed
        .unwrap_or(spec.max_points_per_speed);
    spec.start = start_of("start", &req.start)?;
    spec.validate()?;
    Ok(spec)
}

/// A diagram point on the wire.
pub fn point_json(p: &BifurcationPoint, model: &Model) -> BifurcationPointJson {
    BifurcationPointJson {
        index: p.index,
        direction: p.pass.as_str().into(),
        attractor: attractor_json(&p.attractor, model),
    }
}

/// The diagram's summary on the wire.
pub fn summary_json(s: &BifurcationSummary) -> BifurcationSummaryJson {
    BifurcationSummaryJson {
        points: s.points,
        periodic: s.periodic,
        quasi_periodic: s.quasi_periodic,
        chaotic: s.chaotic,
        unknown: s.unknown,
        hysteresis: s
            .hysteresis
            .iter()
            .map(|h| HysteresisJson {
                speed_rpm: h.speed_rpm,
                up: h.up.as_str().into(),
                down: h.down.as_str().into(),
                distance: h.distance,
            })
            .collect(),
    }
}

/// `Bifurcation`: each speed goes to `on_point` as soon as it is characterised (`false` stops
/// the diagram); the summary is returned. The thread's cancellation flag
/// ([`crate::engine::cancel`]) ends it with `Cancelled`.
pub fn bifurcation(
    req: &BifurcationRequest,
    on_point: &mut dyn FnMut(BifurcationPointJson) -> bool,
) -> Result<BifurcationSummaryJson> {
    let spec = bifurcation_spec(req)?;
    let s = bifurcation::bifurcation(&spec, |p| on_point(point_json(p, &spec.model)))?;
    Ok(summary_json(&s))
}
