//! Proto <-> wire conversions, in one place. The wire types of [`crate::api`] are the source of
//! truth (the JSON); each proto message converts to and from its wire twin field for field
//! (both directions: the server decodes requests and encodes responses, clients the reverse).
//! proto3 `optional` scalars are `Option`s on both sides; counts are `uint32` in the proto and
//! `usize` in the wire types (a count past `u32::MAX` saturates, and the engine's limits are far
//! below it).

use super::proto::v1 as pb;
use crate::api::{
    BearingJson, Coefficients, DefectJson, FrequenciesJson, ModelJson, RotorJson, Series,
    SolveRequest, SolveResponse, StabilityJson,
};

fn to_u32(n: usize) -> u32 {
    u32::try_from(n).unwrap_or(u32::MAX)
}

fn to_usize(n: u32) -> usize {
    usize::try_from(n).unwrap_or(usize::MAX)
}

// ------------------------------------------------------------------ the model

impl From<pb::Bearing> for BearingJson {
    fn from(b: pb::Bearing) -> Self {
        BearingJson {
            balls: b.balls,
            ball_diameter_m: b.ball_diameter_m,
            pitch_diameter_m: b.pitch_diameter_m,
            inner_race_diameter_m: b.inner_race_diameter_m,
            outer_race_diameter_m: b.outer_race_diameter_m,
            contact_angle_rad: b.contact_angle_rad,
            contact_stiffness_n_per_m1_5: b.contact_stiffness_n_per_m1_5,
            radial_clearance_m: b.radial_clearance_m,
        }
    }
}

impl From<BearingJson> for pb::Bearing {
    fn from(b: BearingJson) -> Self {
        pb::Bearing {
            balls: b.balls,
            ball_diameter_m: b.ball_diameter_m,
            pitch_diameter_m: b.pitch_diameter_m,
            inner_race_diameter_m: b.inner_race_diameter_m,
            outer_race_diameter_m: b.outer_race_diameter_m,
            contact_angle_rad: b.contact_angle_rad,
            contact_stiffness_n_per_m1_5: b.contact_stiffness_n_per_m1_5,
            radial_clearance_m: b.radial_clearance_m,
        }
    }
}

impl From<pb::Rotor> for RotorJson {
    fn from(r: pb::Rotor) -> Self {
        RotorJson {
            mass_kg: r.mass_kg,
            load_n: r.load_n,
            damping_n_s_per_m: r.damping_n_s_per_m,
            extra_horizontal_stiffness_n_per_m: r.extra_horizontal_stiffness_n_per_m,
        }
    }
}

impl From<RotorJson> for pb::Rotor {
    fn from(r: RotorJson) -> Self {
        pb::Rotor {
            mass_kg: r.mass_kg,
            load_n: r.load_n,
            damping_n_s_per_m: r.damping_n_s_per_m,
            extra_horizontal_stiffness_n_per_m: r.extra_horizontal_stiffness_n_per_m,
        }
    }
}

impl From<pb::Defect> for DefectJson {
    fn from(d: pb::Defect) -> Self {
        DefectJson {
            race: d.race,
            center_rad: d.center_rad,
            span_rad: d.span_rad,
            depth_m: d.depth_m,
        }
    }
}

impl From<DefectJson> for pb::Defect {
    fn from(d: DefectJson) -> Self {
        pb::Defect {
            race: d.race,
            center_rad: d.center_rad,
            span_rad: d.span_rad,
            depth_m: d.depth_m,
        }
    }
}

impl From<pb::Model> for ModelJson {
    fn from(m: pb::Model) -> Self {
        ModelJson {
            bearing: m.bearing.map(Into::into),
            rotor: m.rotor.map(Into::into),
            defect: m.defect.map(Into::into),
        }
    }
}

impl From<ModelJson> for pb::Model {
    fn from(m: ModelJson) -> Self {
        pb::Model {
            bearing: m.bearing.map(Into::into),
            rotor: m.rotor.map(Into::into),
            defect: m.defect.map(Into::into),
        }
    }
}

// ------------------------------------------------------------------ shared results

impl From<pb::Series> for Series {
    fn from(s: pb::Series) -> Self {
        Series {
            mean: s.mean,
            cos: s.cos,
            sin: s.sin,
        }
    }
}

impl From<Series> for pb::Series {
    fn from(s: Series) -> Self {
        pb::Series {
            mean: s.mean,
            cos: s.cos,
            sin: s.sin,
        }
    }
}

impl From<pb::Coefficients> for Coefficients {
    fn from(c: pb::Coefficients) -> Self {
        Coefficients {
            x: c.x.map(Into::into).unwrap_or_default(),
            y: c.y.map(Into::into).unwrap_or_default(),
        }
    }
}

impl From<Coefficients> for pb::Coefficients {
    fn from(c: Coefficients) -> Self {
        pb::Coefficients {
            x: Some(c.x.into()),
            y: Some(c.y.into()),
        }
    }
}

impl From<FrequenciesJson> for pb::CharacteristicFrequencies {
    fn from(f: FrequenciesJson) -> Self {
        pb::CharacteristicFrequencies {
            shaft_hz: f.shaft_hz,
            cage_hz: f.cage_hz,
            vc_hz: f.vc_hz,
            bpfo_hz: f.bpfo_hz,
            bpfi_hz: f.bpfi_hz,
            bsf_hz: f.bsf_hz,
            cage_ratio: f.cage_ratio,
            cage_ratio_form: f.cage_ratio_form,
        }
    }
}

impl From<pb::CharacteristicFrequencies> for FrequenciesJson {
    fn from(f: pb::CharacteristicFrequencies) -> Self {
        FrequenciesJson {
            shaft_hz: f.shaft_hz,
            cage_hz: f.cage_hz,
            vc_hz: f.vc_hz,
            bpfo_hz: f.bpfo_hz,
            bpfi_hz: f.bpfi_hz,
            bsf_hz: f.bsf_hz,
            cage_ratio: f.cage_ratio,
            cage_ratio_form: f.cage_ratio_form,
        }
    }
}

impl From<StabilityJson> for pb::Stability {
    fn from(s: StabilityJson) -> Self {
        pb::Stability {
            stable: s.stable,
            max_floquet_multiplier: s.max_floquet_multiplier,
            multipliers: s
                .multipliers
                .into_iter()
                .map(|[re, im]| pb::Complex { re, im })
                .collect(),
        }
    }
}

impl From<pb::Stability> for StabilityJson {
    fn from(s: pb::Stability) -> Self {
        StabilityJson {
            stable: s.stable,
            max_floquet_multiplier: s.max_floquet_multiplier,
            multipliers: s.multipliers.into_iter().map(|c| [c.re, c.im]).collect(),
        }
    }
}

// ------------------------------------------------------------------ Solve

impl From<pb::SolveRequest> for SolveRequest {
    fn from(r: pb::SolveRequest) -> Self {
        SolveRequest {
            model: r.model.map(Into::into),
            speed_rpm: r.speed_rpm,
            harmonics: r.harmonics.map(to_usize),
            samples: r.samples.map(to_usize),
            tolerance: r.tolerance,
            max_iterations: r.max_iterations.map(to_usize),
            stability: r.stability,
            method: r.method,
            initial_guess: r.initial_guess.map(Into::into),
            timeout_ms: r.timeout_ms,
        }
    }
}

impl From<SolveRequest> for pb::SolveRequest {
    fn from(r: SolveRequest) -> Self {
        pb::SolveRequest {
            model: r.model.map(Into::into),
            speed_rpm: r.speed_rpm,
            harmonics: r.harmonics.map(to_u32),
            samples: r.samples.map(to_u32),
            tolerance: r.tolerance,
            max_iterations: r.max_iterations.map(to_u32),
            stability: r.stability,
            method: r.method,
            initial_guess: r.initial_guess.map(Into::into),
            timeout_ms: r.timeout_ms,
        }
    }
}

impl From<SolveResponse> for pb::SolveResponse {
    fn from(r: SolveResponse) -> Self {
        pb::SolveResponse {
            converged: r.converged,
            termination: r.termination,
            iterations: to_u32(r.iterations),
            total_iterations: to_u32(r.total_iterations),
            residual_norm: r.residual_norm,
            speed_rpm: r.speed_rpm,
            fundamental_hz: r.fundamental_hz,
            length_scale_m: r.length_scale_m,
            harmonics: to_u32(r.harmonics),
            method: r.method,
            route: r.route,
            coefficients: Some(r.coefficients.into()),
            frequencies: Some(r.frequencies.into()),
            stability: r.stability.map(Into::into),
            warm_start: r.warm_start,
        }
    }
}

impl From<pb::SolveResponse> for SolveResponse {
    fn from(r: pb::SolveResponse) -> Self {
        SolveResponse {
            converged: r.converged,
            termination: r.termination,
            iterations: to_usize(r.iterations),
            total_iterations: to_usize(r.total_iterations),
            residual_norm: r.residual_norm,
            speed_rpm: r.speed_rpm,
            fundamental_hz: r.fundamental_hz,
            length_scale_m: r.length_scale_m,
            harmonics: to_usize(r.harmonics),
            method: r.method,
            route: r.route,
            coefficients: r.coefficients.map(Into::into).unwrap_or_default(),
            frequencies: r.frequencies.map(Into::into).unwrap_or_default(),
            stability: r.stability.map(Into::into),
            warm_start: r.warm_start,
        }
    }
}

// ------------------------------------------------------------------ Frequencies

/// The request of `Frequencies` (REST `POST /v1/frequencies`; `GET` takes `speed_rpm` from the
/// query and the default model).
#[derive(
    Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize, utoipa::ToSchema,
)]
#[serde(deny_unknown_fields)]
pub struct FrequenciesRequest {
    /// The model (default: the study's 6312); only the bearing's geometry matters.
    #[serde(default)]
    pub model: Option<ModelJson>,
    /// Shaft speed [rpm], required.
    pub speed_rpm: Option<f64>,
}

impl From<pb::FrequenciesRequest> for FrequenciesRequest {
    fn from(r: pb::FrequenciesRequest) -> Self {
        FrequenciesRequest {
            model: r.model.map(Into::into),
            speed_rpm: r.speed_rpm,
        }
    }
}

impl From<FrequenciesRequest> for pb::FrequenciesRequest {
    fn from(r: FrequenciesRequest) -> Self {
        pb::FrequenciesRequest {
            model: r.model.map(Into::into),
            speed_rpm: r.speed_rpm,
        }
    }
}
