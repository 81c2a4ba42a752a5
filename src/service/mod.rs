//! One function per operation: validate the wire request, call the engine, shape the answer.
//! The CLI's `--local` mode and (later) both transports call only this layer.

use crate::api::{
    method_name, parse_method, BaseJson, Coefficients, CosSin, FrequenciesJson, LineJson, MeanJson,
    ModelJson, SolveRequest, SolveResponse, StabilityJson,
};
use crate::engine::kinematics::Frequencies;
use crate::engine::model::validate_speed;
use crate::engine::solve::{self, Guess, Solution, SolveSpec};
use crate::engine::{EngineError, Result};

pub mod attractor;
pub mod cache;
pub mod compare;
pub mod ops;

/// Builds the engine's spec from a solve request.
pub fn solve_spec(req: &SolveRequest) -> Result<SolveSpec> {
    let model = req.model.clone().unwrap_or_default().to_engine()?;
    let rpm = req.speed_rpm.ok_or_else(|| {
        EngineError::invalid("speed_rpm", "is required (shaft speed in rpm, 1 to 100000)")
    })?;
    validate_speed("speed_rpm", rpm)?;
    let options = req.solver().to_engine()?;
    let method = parse_method("method", req.method.as_deref())?;
    Ok(SolveSpec {
        model,
        speed_rpm: rpm,
        options,
        method,
        stability: req.stability.unwrap_or(false),
    })
}

/// The response for an engine solution.
pub fn solve_response(spec: &SolveSpec, s: &Solution, warm_start: &str) -> SolveResponse {
    let f = Frequencies::new(&spec.model.bearing, spec.speed_rpm);
    let mut r = SolveResponse {
        converged: s.converged,
        termination: s.termination.as_str().into(),
        iterations: s.iterations,
        total_iterations: s.total_iterations,
        residual_norm: s.residual_norm,
        speed_rpm: s.speed_rpm,
        fundamental_hz: f.vc_hz / s.period() as f64,
        period: s.period(),
        length_scale_m: s.nondim.length_scale_m,
        harmonics: s.harmonics,
        method: method_name(s.method).into(),
        route: s.route.as_str().into(),
        coefficients: Coefficients::from_solution(s),
        frequencies: FrequenciesJson::from(&f),
        stability: s.stability.as_ref().map(StabilityJson::from_engine),
        warm_start: warm_start.into(),
        truncation_estimate: s.truncation_estimate,
        bases: Vec::new(),
        mean: MeanJson::default(),
        lines: Vec::new(),
        fallback_reason: s.fallback_reason.clone(),
    };
    let (bases, lines) = line_spectrum(spec, s);
    r.bases = bases;
    r.lines = lines;
    r.mean = MeanJson {
        x: s.direction(0).0,
        y: s.direction(1).0,
    };
    r
}

/// The base's name of a period-ν orbit's line spectrum, ν = 1..=16 (E30).
const SUBHARMONIC_BASE: [&str; crate::engine::model::MAX_PERIOD] = [
    "VC", "VC/2", "VC/3", "VC/4", "VC/5", "VC/6", "VC/7", "VC/8", "VC/9", "VC/10", "VC/11",
    "VC/12", "VC/13", "VC/14", "VC/15", "VC/16",
];

/// The general line-spectrum form of a solution (API.md): the fitted lines of an `rk_fit`
/// answer, or the K harmonics of VC of every other.
pub(crate) fn line_spectrum(spec: &SolveSpec, s: &Solution) -> (Vec<BaseJson>, Vec<LineJson>) {
    use crate::engine::excitation::{label, Base};
    let f = Frequencies::new(&spec.model.bearing, spec.speed_rpm);
    let balls = spec.model.bearing.balls;
    let line = |bases: &[Base], k: Vec<i64>, hz: f64, c: [f64; 4]| LineJson {
        label: label(bases, &k, balls),
        k,
        frequency_hz: hz,
        x: CosSin {
            cos: c[0],
            sin: c[1],
        },
        y: CosSin {
            cos: c[2],
            sin: c[3],
        },
        amplitude: MeanJson {
            x: c[0].hypot(c[1]),
            y: c[2].hypot(c[3]),
        },
    };
    let json = |b: &[Base]| {
        b.iter()
            .map(|b| BaseJson {
                name: b.name.into(),
                hz: b.hz,
            })
            .collect()
    };
    match &s.fit {
        Some(fit) => {
            let (bases, lf) = &**fit;
            let lines =
                lf.k.iter()
                    .zip(&lf.freq)
                    .zip(&lf.coef)
                    .map(|((k, fr), c)| line(bases, k.clone(), fr * f.vc_hz, *c))
                    .collect();
            (json(bases), lines)
        }
        None => {
            // A period-ν orbit (E30) has the one base VC/ν; its lines that are harmonics of VC
            // keep their VC labels, the others read `VC/2`, `3VC/2`, … (period::fractional_label).
            let nu = s.period();
            let vc = [Base {
                name: "VC",
                hz: f.vc_hz,
            }];
            let bases = [Base {
                name: SUBHARMONIC_BASE
                    .get(nu.saturating_sub(1))
                    .copied()
                    .unwrap_or("VC/ν"),
                hz: f.vc_hz / nu as f64,
            }];
            let (_, xc, xs) = s.direction(0);
            let (_, yc, ys) = s.direction(1);
            let lines = (0..s.harmonics)
                .map(|h| {
                    let c = [xc[h], xs[h], yc[h], ys[h]];
                    let hz = (h + 1) as f64 * f.vc_hz / nu as f64;
                    let mut l = line(&vc, vec![h as i64 + 1], hz, c);
                    if nu > 1 {
                        l.label = crate::engine::period::fractional_label(h + 1, nu)
                            .unwrap_or_else(|| label(&vc, &[((h + 1) / nu) as i64], balls));
                    }
                    l
                })
                .collect();
            (json(if nu > 1 { &bases } else { &vc }), lines)
        }
    }
}

/// `Solve`: one steady state. A caller-supplied `initial_guess` is Newton's start
/// (`warm_start: "request"`), with a cold start if Newton fails from it.
pub fn solve(req: &SolveRequest) -> Result<SolveResponse> {
    let spec = solve_spec(req)?;
    let guess_vec;
    let guess = match &req.initial_guess {
        Some(g) => {
            let k = g.harmonics("initial_guess")?;
            guess_vec = g.to_vector();
            Some(Guess {
                coefficients: &guess_vec,
                harmonics: k,
                slope: None,
            })
        }
        None => None,
    };
    let s = solve::solve(&spec, guess)?;
    let warm = if guess.is_some() && s.route == solve::Route::Guess {
        "request"
    } else {
        "none"
    };
    Ok(solve_response(&spec, &s, warm))
}

/// `Frequencies`: the characteristic frequencies (E1–E5) of a model's bearing at a shaft speed.
pub fn frequencies(model: Option<&ModelJson>, speed_rpm: Option<f64>) -> Result<FrequenciesJson> {
    let model = match model {
        Some(m) => m.to_engine()?,
        None => ModelJson::default().to_engine()?,
    };
    let rpm = speed_rpm.ok_or_else(|| {
        EngineError::invalid("speed_rpm", "is required (shaft speed in rpm, 1 to 100000)")
    })?;
    validate_speed("speed_rpm", rpm)?;
    Ok(FrequenciesJson::from(&Frequencies::new(
        &model.bearing,
        rpm,
    )))
}
