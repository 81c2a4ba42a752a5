//! `Compare`'s general form: any 2..=6 named models at one speed, each solved (HB for the
//! study's form, the RK line fit for a several-base model), answered with its largest lines and
//! the lines that tell it from the others (engine/compare.rs, MODEL.md §7, §11).

use crate::api::compare::{
    ModelComparisonJson, TellingLineJson, DEFAULT_MAX_LINES, MAX_MAX_LINES, MAX_MODELS,
    MAX_NAME_CHARS, MIN_MODELS,
};
use crate::api::ops::{CompareRequest, CompareResponse};
use crate::api::{MeanJson, SolverJson};
use crate::engine::compare::{self, Line, ModelLines, DEFAULT_FLOOR, DEFAULT_RATIO};
use crate::engine::kinematics::Frequencies;
use crate::engine::model::{validate_speed, Model, SolverOptions};
use crate::engine::solve::{self, SolveSpec};
use crate::engine::{cancel, EngineError, Result};

/// Smallest and largest `floor` [δ0].
const FLOOR_RANGE: (f64, f64) = (1e-12, 1.0);
/// Smallest and largest `ratio`.
const RATIO_RANGE: (f64, f64) = (1.0, 1e6);

/// The checked inputs of the general form.
struct Inputs {
    models: Vec<(String, Model)>,
    rpm: f64,
    options: SolverOptions,
    max_lines: usize,
    floor: f64,
    ratio: f64,
}

/// `e` with its field put under `prefix` (`model.defects[0].span_rad` →
/// `models[2].model.defects[0].span_rad`).
fn under(prefix: &str, e: EngineError) -> EngineError {
    match e {
        EngineError::InvalidInput { field, message } => EngineError::InvalidInput {
            field: format!("{prefix}.{field}"),
            message,
        },
        other => other,
    }
}

fn bounded(field: &str, v: Option<f64>, default: f64, (lo, hi): (f64, f64)) -> Result<f64> {
    let v = v.unwrap_or(default);
    if !(v.is_finite() && (lo..=hi).contains(&v)) {
        return Err(EngineError::invalid(
            field,
            format!("must be a number in [{lo:e}, {hi:e}], got {v}"),
        ));
    }
    Ok(v)
}

fn inputs(req: &CompareRequest) -> Result<Inputs> {
    let list = req.models.as_deref().unwrap_or_default();
    if req.model.is_some() {
        return Err(EngineError::invalid(
            "model",
            "must not be given together with models (give each model as models[i].model)",
        ));
    }
    if !(MIN_MODELS..=MAX_MODELS).contains(&list.len()) {
        return Err(EngineError::invalid(
            "models",
            format!(
                "must hold {MIN_MODELS}..={MAX_MODELS} models, got {}",
                list.len()
            ),
        ));
    }
    let mut models: Vec<(String, Model)> = Vec::with_capacity(list.len());
    for (i, nm) in list.iter().enumerate() {
        let field = format!("models[{i}].name");
        let chars = nm.name.chars().count();
        if nm.name.trim().is_empty() || chars > MAX_NAME_CHARS {
            return Err(EngineError::invalid(
                field,
                format!(
                    "must be 1..={MAX_NAME_CHARS} characters, not blank, got {chars} characters"
                ),
            ));
        }
        if let Some(j) = models.iter().position(|(n, _)| *n == nm.name) {
            return Err(EngineError::invalid(
                field,
                format!("must be unique: {:?} is also models[{j}].name", nm.name),
            ));
        }
        let m = nm
            .model
            .clone()
            .unwrap_or_default()
            .to_engine()
            .map_err(|e| under(&format!("models[{i}]"), e))?;
        models.push((nm.name.clone(), m));
    }
    let rpm = req.speed_rpm.ok_or_else(|| {
        EngineError::invalid("speed_rpm", "is required (shaft speed in rpm, 1 to 100000)")
    })?;
    validate_speed("speed_rpm", rpm)?;
    let options = SolverJson {
        harmonics: req.harmonics,
        samples: req.samples,
        ..Default::default()
    }
    .to_engine()?;
    let max_lines = req.max_lines.unwrap_or(DEFAULT_MAX_LINES);
    if !(1..=MAX_MAX_LINES).contains(&max_lines) {
        return Err(EngineError::invalid(
            "max_lines",
            format!("must be in 1..={MAX_MAX_LINES}, got {max_lines}"),
        ));
    }
    Ok(Inputs {
        models,
        rpm,
        options,
        max_lines,
        floor: bounded("floor", req.floor, DEFAULT_FLOOR, FLOOR_RANGE)?,
        ratio: bounded("ratio", req.ratio, DEFAULT_RATIO, RATIO_RANGE)?,
    })
}

fn spec(inp: &Inputs, i: usize) -> SolveSpec {
    let mut s = SolveSpec::new(inp.models[i].1.clone(), inp.rpm);
    s.options = inp.options.clone();
    s
}

/// The checks of the general form that need no solve.
pub fn validate(req: &CompareRequest) -> Result<()> {
    let inp = inputs(req)?;
    for i in 0..inp.models.len() {
        spec(&inp, i).validate().map_err(|e| match e.field() {
            Some(f) if f.starts_with("model") => under(&format!("models[{i}]"), e),
            _ => e,
        })?;
    }
    Ok(())
}

/// The general form of `Compare`: one solve per model (the cancellation flag is checked
/// between them and inside each), then [`compare::telling_lines`].
pub fn compare_models(req: &CompareRequest) -> Result<CompareResponse> {
    validate(req)?;
    let inp = inputs(req)?;
    let mut answers = Vec::with_capacity(inp.models.len());
    for i in 0..inp.models.len() {
        cancel::check()?;
        let sp = spec(&inp, i);
        let sol = solve::solve(&sp, None)?;
        let (bases, lines) = super::line_spectrum(&sp, &sol);
        answers.push((sol, bases, lines));
    }
    let engine_lines: Vec<ModelLines> = answers
        .iter()
        .map(|(sol, _, lines)| ModelLines {
            lines: lines
                .iter()
                .map(|l| Line {
                    frequency_hz: l.frequency_hz,
                    amplitude: [l.amplitude.x, l.amplitude.y],
                })
                .collect(),
            length_scale_m: sol.nondim.length_scale_m,
        })
        .collect();
    let telling = compare::telling_lines(&engine_lines, inp.floor, inp.ratio);
    let f = Frequencies::new(&inp.models[0].1.bearing, inp.rpm);
    let models = answers
        .iter()
        .zip(&telling)
        .zip(&inp.models)
        .map(|(((sol, bases, lines), tell), (name, _))| {
            let mut largest = lines.clone();
            largest.sort_by(|a, b| {
                let m = |l: &crate::api::LineJson| l.amplitude.x.max(l.amplitude.y);
                m(b).total_cmp(&m(a))
            });
            largest.truncate(inp.max_lines);
            ModelComparisonJson {
                name: name.clone(),
                converged: sol.converged,
                route: sol.route.as_str().into(),
                bases: bases.clone(),
                length_scale_m: sol.nondim.length_scale_m,
                mean: MeanJson {
                    x: sol.direction(0).0,
                    y: sol.direction(1).0,
                },
                lines: largest,
                telling: tell
                    .iter()
                    .take(inp.max_lines)
                    .map(|t| {
                        let l = &lines[t.line];
                        TellingLineJson {
                            k: l.k.clone(),
                            frequency_hz: l.frequency_hz,
                            label: l.label.clone(),
                            direction: t.direction.as_str().into(),
                            amplitude: t.amplitude,
                            others_amplitude: t.others_amplitude,
                            closest_model: t.closest_model.map(|j| inp.models[j].0.clone()),
                            ratio: t.ratio,
                        }
                    })
                    .collect(),
                telling_total: tell.len(),
            }
        })
        .collect();
    Ok(CompareResponse {
        speed_rpm: inp.rpm,
        fundamental_hz: f.vc_hz,
        harmonics: inp.options.harmonics,
        converged: answers.iter().all(|(s, _, _)| s.converged),
        models,
        floor: inp.floor,
        ratio: inp.ratio,
        ..Default::default()
    })
}
