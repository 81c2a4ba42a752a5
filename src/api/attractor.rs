//! Wire types of `/v1/attractor` and `/v1/bifurcation` (API.md, MODEL.md §12 E31–E33).

use super::ops::SpectrumResponse;
use super::{DirectionName, ModelJson};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// Per-speed characterisation options (all optional; engine defaults otherwise).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct AttractorOptionsJson {
    /// Forcing periods always discarded (default 200; 100 in a diagram).
    #[schema(minimum = 0, maximum = 20000)]
    #[serde(default, deserialize_with = "crate::api::integral::option")]
    pub transient_periods_min: Option<usize>,
    /// Most transient periods before the answer is `unknown` (default 4000).
    #[schema(minimum = 0, maximum = 20000)]
    #[serde(default, deserialize_with = "crate::api::integral::option")]
    pub transient_periods_max: Option<usize>,
    /// Poincaré points classified (default 128; at least 32 and 3 × max_period).
    #[schema(minimum = 32, maximum = 2048)]
    #[serde(default, deserialize_with = "crate::api::integral::option")]
    pub window_periods: Option<usize>,
    /// Largest period p looked for (default 16).
    #[schema(minimum = 1, maximum = 16)]
    #[serde(default, deserialize_with = "crate::api::integral::option")]
    pub max_period: Option<usize>,
    /// Compute λ1 (default true; needed to call a point chaotic).
    pub lyapunov: Option<bool>,
    /// Periods aligning the tangent vector before the window (default 32).
    #[schema(minimum = 0, maximum = 10000)]
    #[serde(default, deserialize_with = "crate::api::integral::option")]
    pub lyapunov_warmup_periods: Option<usize>,
    /// Classification tolerance [δ0] (default 1e-4).
    #[schema(minimum = 1e-9, maximum = 0.1)]
    pub tolerance: Option<f64>,
    /// Integrator relative tolerance (default 1e-10; 1e-8 in a diagram).
    #[schema(minimum = 1e-13, maximum = 1e-6)]
    pub rtol: Option<f64>,
}

/// Multistart: random perturbations of the static state besides it and `start`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct MultistartJson {
    /// Random starts (default 8).
    #[schema(minimum = 0, maximum = 16)]
    #[serde(default, deserialize_with = "crate::api::integral::option")]
    pub count: Option<usize>,
    /// Half-width of the uniform perturbation of each component [δ0] (default 1).
    #[schema(exclusive_minimum = 0.0, maximum = 10.0)]
    pub size: Option<f64>,
    /// Seed of the PCG-64 generator (default 1).
    #[schema(minimum = 0)]
    #[serde(default, deserialize_with = "crate::api::integral::option")]
    pub seed: Option<u64>,
}

/// `POST /v1/attractor`: the attractor at one speed by time integration.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct AttractorRequest {
    /// The model (default: the study's healthy 6312).
    pub model: Option<ModelJson>,
    /// Shaft speed [rpm], required.
    #[schema(required = true, value_type = f64, minimum = 1.0, maximum = 100000.0)]
    pub speed_rpm: Option<f64>,
    /// Start state `[x, x', y, y']` (nondimensional: δ0 and δ0 per unit of `Ωt`) at `Ωt = 0`;
    /// default the static equilibrium at rest.
    #[schema(schema_with = start_schema)]
    pub start: Option<Vec<f64>>,
    /// Characterisation options.
    pub options: Option<AttractorOptionsJson>,
    /// Search several starts and return every distinct attractor.
    pub multistart: Option<MultistartJson>,
    /// Per-request deadline [ms] (server only).
    #[schema(minimum = 1, maximum = 3600000)]
    #[serde(default, deserialize_with = "crate::api::integral::option")]
    pub timeout_ms: Option<u64>,
}

/// `(X, Y)` samples of the last periods (the phase portrait).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct TrajectoryJson {
    /// Samples per second [Hz].
    pub sample_rate_hz: f64,
    /// Horizontal [δ0].
    pub x: Vec<f64>,
    /// Vertical [δ0].
    pub y: Vec<f64>,
}

/// One attractor (MODEL.md E31, E32).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct AttractorJson {
    /// Shaft speed [rpm].
    pub speed_rpm: f64,
    /// `period-1`, `period-p`, `quasi-periodic`, `chaotic` or `unknown`.
    pub class: String,
    /// p of a periodic attractor.
    pub period: Option<usize>,
    /// Largest Lyapunov exponent λ1 [1/s] (Benettin).
    pub lyapunov_per_s: Option<f64>,
    /// `max − min` of λ1's running estimate over the last half of the window [1/s].
    pub lyapunov_spread: Option<f64>,
    /// Second frequency of a torus [Hz] (rotation number × VC).
    pub second_frequency_hz: Option<f64>,
    /// Rotation number of a torus, cycles per forcing period, in (0, ½].
    pub rotation_number: Option<f64>,
    /// Poincaré points `[x, x', y, y']` (nondimensional), once per forcing period.
    pub poincare: Vec<[f64; 4]>,
    /// State `[x, x', y, y']` after the window (a start for the next speed).
    pub final_state: [f64; 4],
    /// Periods discarded as transient.
    pub transient_periods: usize,
    /// `min_p max_n |P_{n+p} − P_n|∞` over the window [δ0] (null if not computed).
    pub period_defect: Option<f64>,
    /// Classification tolerance used [δ0].
    pub tolerance: f64,
    /// Forcing frequency VC [Hz].
    pub forcing_frequency_hz: f64,
    /// `δ0` [m] (the unit of the states).
    pub length_scale_m: f64,
    /// Why `unknown`, or a caveat.
    pub reason: Option<String>,
    /// Spectrum of the simulated response over the window (units δ0), if computed.
    pub spectrum: Option<SpectrumResponse>,
    /// The last periods of `(X, Y)`, if kept.
    pub trajectory: Option<TrajectoryJson>,
}

/// A start of a multistart search.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct StartJson {
    /// `static`, `given` or `random`.
    pub kind: String,
    /// Index of a random start (0-based).
    pub index: Option<usize>,
    /// `[x, x', y, y']`.
    pub state: [f64; 4],
}

/// A distinct attractor of a multistart search and the starts that reached it.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct FoundAttractorJson {
    /// The attractor.
    pub attractor: AttractorJson,
    /// The starts that reached it.
    pub starts: Vec<StartJson>,
}

/// `POST /v1/attractor` response: the attractor from `start` (or the static state), and with
/// `multistart` every distinct attractor found.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct AttractorResponse {
    /// The attractor reached from `start` (or the static state).
    #[serde(flatten)]
    pub attractor: AttractorJson,
    /// With `multistart`: every distinct attractor (empty otherwise).
    pub attractors: Vec<FoundAttractorJson>,
}

/// `POST /v1/bifurcation`: the diagram E33 over a speed grid, streamed speed by speed.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct BifurcationRequest {
    /// The model (default: the study's healthy 6312).
    pub model: Option<ModelJson>,
    /// First speed [rpm].
    #[schema(required = true, value_type = f64, minimum = 1.0, maximum = 100000.0)]
    pub from_rpm: Option<f64>,
    /// Last speed [rpm] (> from_rpm).
    #[schema(required = true, value_type = f64, minimum = 1.0, maximum = 100000.0)]
    pub to_rpm: Option<f64>,
    /// Grid step [rpm] (at most 2001 speeds).
    #[schema(required = true, value_type = f64, exclusive_minimum = 0.0)]
    pub step_rpm: Option<f64>,
    /// `up` (default), `down` or `up_down`.
    #[schema(value_type = Option<DirectionName>)]
    pub direction: Option<String>,
    /// Per-speed options.
    pub options: Option<AttractorOptionsJson>,
    /// Poincaré points per speed (default 64).
    #[schema(minimum = 1, maximum = 256)]
    #[serde(default, deserialize_with = "crate::api::integral::option")]
    pub max_points_per_speed: Option<usize>,
    /// The first speed's start `[x, x', y, y']` (default the static state).
    #[schema(schema_with = start_schema)]
    pub start: Option<Vec<f64>>,
    /// Deadline [ms] of the whole stream (server only).
    #[schema(minimum = 1, maximum = 3600000)]
    #[serde(default, deserialize_with = "crate::api::integral::option")]
    pub timeout_ms: Option<u64>,
}

/// One line of the diagram: a speed's attractor.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct BifurcationPointJson {
    /// 0-based position in the stream.
    pub index: usize,
    /// The pass: `up` or `down`.
    pub direction: String,
    /// The attractor (Poincaré points cut to `max_points_per_speed`).
    #[serde(flatten)]
    pub attractor: AttractorJson,
}

/// A speed where the run-up and the run-down reached different attractors.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct HysteresisJson {
    /// Speed [rpm].
    pub speed_rpm: f64,
    /// The run-up's class.
    pub up: String,
    /// The run-down's class.
    pub down: String,
    /// Hausdorff distance of their Poincaré sets [δ0].
    pub distance: f64,
}

/// The diagram's last line.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct BifurcationSummaryJson {
    /// Points streamed.
    pub points: usize,
    /// Periodic points (any p).
    pub periodic: usize,
    /// Quasi-periodic points.
    pub quasi_periodic: usize,
    /// Chaotic points.
    pub chaotic: usize,
    /// Unknown points.
    pub unknown: usize,
    /// Speeds where up and down differ (`up_down`).
    pub hysteresis: Vec<HysteresisJson>,
}

/// The summary line wrapper `{"summary": {...}}`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct BifurcationSummaryLine {
    /// The summary.
    pub summary: BifurcationSummaryJson,
}

/// `start`: null, or four numbers within ±[`MAX_START_ABS`](crate::engine::attractor::MAX_START_ABS).
fn start_schema() -> utoipa::openapi::schema::Schema {
    use crate::engine::attractor::MAX_START_ABS;
    use utoipa::openapi::schema::{ArrayBuilder, ObjectBuilder, OneOfBuilder, Type};
    use utoipa::openapi::{KnownFormat, SchemaFormat};
    let component = ObjectBuilder::new()
        .schema_type(Type::Number)
        .format(Some(SchemaFormat::KnownFormat(KnownFormat::Double)))
        .minimum(Some(-MAX_START_ABS))
        .maximum(Some(MAX_START_ABS));
    OneOfBuilder::new()
        .item(ObjectBuilder::new().schema_type(Type::Null))
        .item(
            ArrayBuilder::new()
                .items(component)
                .min_items(Some(4))
                .max_items(Some(4)),
        )
        .description(Some(
            "State [x, x', y, y'] (nondimensional: δ0 and δ0 per unit of Ωt) at Ωt = 0, each within ±1000.",
        ))
        .into()
}
