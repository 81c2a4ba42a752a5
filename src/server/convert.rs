//! Proto <-> wire conversions, in one place. The wire types of [`crate::api`] are the source of
//! truth (the JSON); each proto message converts to and from its wire twin field for field
//! (both directions: the server decodes requests and encodes responses, clients the reverse).
//! proto3 `optional` scalars are `Option`s on both sides; counts are `uint32` in the proto and
//! `usize` in the wire types (a count past `u32::MAX` saturates, and the engine's limits are far
//! below it). An interval `[lo, hi]` (`[f64; 2]`) is a `repeated double` of 2 entries, an
//! optional one empty when absent; a malformed one from a peer reads as `NaN`s (only responses
//! carry intervals, so only clients read them).

use super::proto::v1 as pb;

mod attractor;
mod compare;
use crate::api::ops::{
    Amplitudes, DampingFitRequest, DampingFitResponse, FoldJson, HysteresisJson, JumpJson,
    LineResonanceJson, LinearEstimateJson, LoadPointJson, MultiBasePointJson, MultiBaseSummaryJson,
    PeakJson, PeriodSwitchJson, ResonanceJson, ResonanceRequest, ResonanceResponse, SignalJson,
    SimulateRequest, SimulateResponse, SpectrumRequest, SpectrumResponse, StiffnessFitRequest,
    StiffnessFitResponse, SweepAttractorJson, SweepLineJson, SweepPointJson, SweepRequest,
    SweepSummaryJson, SweepSummaryLine,
};
use crate::api::{
    BearingJson, Coefficients, DefectJson, FrequenciesJson, ModelJson, RotorJson, Series,
    SolveRequest, SolveResponse, StabilityJson,
};
pub use attractor::BifurcationLine;

pub(crate) fn to_u32(n: usize) -> u32 {
    u32::try_from(n).unwrap_or(u32::MAX)
}

pub(crate) fn to_usize(n: u32) -> usize {
    usize::try_from(n).unwrap_or(usize::MAX)
}

fn interval(v: &[f64]) -> [f64; 2] {
    match v {
        [lo, hi] => [*lo, *hi],
        _ => [f64::NAN, f64::NAN],
    }
}

fn opt_interval(v: &[f64]) -> Option<[f64; 2]> {
    (!v.is_empty()).then(|| interval(v))
}

pub(crate) fn map<A, B: From<A>>(v: Vec<A>) -> Vec<B> {
    v.into_iter().map(Into::into).collect()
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
            unbalance_kg_m: r.unbalance_kg_m,
            unbalance_phase_rad: r.unbalance_phase_rad,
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
            unbalance_kg_m: r.unbalance_kg_m,
            unbalance_phase_rad: r.unbalance_phase_rad,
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
            ball: d.ball,
            spin_phase_rad: d.spin_phase_rad,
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
            ball: d.ball,
            spin_phase_rad: d.spin_phase_rad,
        }
    }
}

impl From<pb::Model> for ModelJson {
    fn from(m: pb::Model) -> Self {
        ModelJson {
            bearing: m.bearing.map(Into::into),
            rotor: m.rotor.map(Into::into),
            defect: m.defect.map(Into::into),
            // proto3 cannot tell an empty repeated field from an absent one: empty is absent.
            defects: (!m.defects.is_empty())
                .then(|| m.defects.into_iter().map(Into::into).collect()),
        }
    }
}

impl From<ModelJson> for pb::Model {
    fn from(m: ModelJson) -> Self {
        pb::Model {
            bearing: m.bearing.map(Into::into),
            rotor: m.rotor.map(Into::into),
            defect: m.defect.map(Into::into),
            defects: m
                .defects
                .unwrap_or_default()
                .into_iter()
                .map(Into::into)
                .collect(),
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
            lyapunov_per_s: s.lyapunov_per_s,
            lyapunov_spread: s.lyapunov_spread,
            lyapunov_periods: s.lyapunov_periods.map(|p| p as u32),
            verdict: s.verdict,
        }
    }
}

impl From<pb::Stability> for StabilityJson {
    fn from(s: pb::Stability) -> Self {
        StabilityJson {
            stable: s.stable,
            max_floquet_multiplier: s.max_floquet_multiplier,
            multipliers: s.multipliers.into_iter().map(|c| [c.re, c.im]).collect(),
            lyapunov_per_s: s.lyapunov_per_s,
            lyapunov_spread: s.lyapunov_spread,
            lyapunov_periods: s.lyapunov_periods.map(|p| p as usize),
            verdict: s.verdict,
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
            period: r.period.map(to_usize),
            line_orders: (!r.line_orders.is_empty()).then_some(r.line_orders),
            line_cutoff_vc: r.line_cutoff_vc,
            truncation_tolerance: r.truncation_tolerance,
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
            period: r.period.map(to_u32),
            line_orders: r.line_orders.unwrap_or_default(),
            line_cutoff_vc: r.line_cutoff_vc,
            truncation_tolerance: r.truncation_tolerance,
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
            truncation_estimate: r.truncation_estimate,
            period: to_u32(r.period),
            bases: r.bases.into_iter().map(pb::Base::from).collect(),
            mean_x: r.mean.x,
            mean_y: r.mean.y,
            lines: r.lines.into_iter().map(pb::Line::from).collect(),
            fallback_reason: r.fallback_reason,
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
            truncation_estimate: r.truncation_estimate,
            period: to_usize(r.period),
            bases: r
                .bases
                .into_iter()
                .map(|b| crate::api::BaseJson {
                    name: b.name,
                    hz: b.hz,
                })
                .collect(),
            mean: crate::api::MeanJson {
                x: r.mean_x,
                y: r.mean_y,
            },
            lines: r.lines.into_iter().map(Into::into).collect(),
            fallback_reason: r.fallback_reason,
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
    #[schema(required = true, value_type = f64, minimum = 1.0, maximum = 100000.0)]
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

// ------------------------------------------------------------------ Sweep

impl From<pb::SweepRequest> for SweepRequest {
    fn from(r: pb::SweepRequest) -> Self {
        SweepRequest {
            model: r.model.map(Into::into),
            from_rpm: r.from_rpm,
            to_rpm: r.to_rpm,
            step_rpm: r.step_rpm,
            direction: r.direction,
            harmonics: r.harmonics.map(to_usize),
            samples: r.samples.map(to_usize),
            tolerance: r.tolerance,
            max_iterations: r.max_iterations.map(to_usize),
            timeout_ms: r.timeout_ms,
            period: r.period.map(to_usize),
            truncation_tolerance: r.truncation_tolerance,
            lines: r.lines.map(to_usize),
        }
    }
}

impl From<SweepRequest> for pb::SweepRequest {
    fn from(r: SweepRequest) -> Self {
        pb::SweepRequest {
            model: r.model.map(Into::into),
            from_rpm: r.from_rpm,
            to_rpm: r.to_rpm,
            step_rpm: r.step_rpm,
            direction: r.direction,
            harmonics: r.harmonics.map(to_u32),
            samples: r.samples.map(to_u32),
            tolerance: r.tolerance,
            max_iterations: r.max_iterations.map(to_u32),
            timeout_ms: r.timeout_ms,
            period: r.period.map(to_u32),
            truncation_tolerance: r.truncation_tolerance,
            lines: r.lines.map(to_u32),
        }
    }
}

impl From<Amplitudes> for pb::Amplitudes {
    fn from(a: Amplitudes) -> Self {
        pb::Amplitudes { x: a.x, y: a.y }
    }
}

impl From<pb::Amplitudes> for Amplitudes {
    fn from(a: pb::Amplitudes) -> Self {
        Amplitudes { x: a.x, y: a.y }
    }
}

impl From<SweepPointJson> for pb::SweepPoint {
    fn from(p: SweepPointJson) -> Self {
        pb::SweepPoint {
            speed_rpm: p.speed_rpm,
            direction: p.direction,
            converged: p.converged,
            stable: p.stable,
            max_floquet_multiplier: p.max_floquet_multiplier,
            instability: p.instability,
            confirmed_by_integration: p.confirmed_by_integration,
            branch: to_u32(p.branch),
            amplitude: Some(p.amplitude.into()),
            coefficients: Some(p.coefficients.into()),
            iterations: to_u32(p.iterations),
            residual_norm: p.residual_norm,
            truncation_estimate: p.truncation_estimate,
            reason: p.reason,
            period: to_u32(p.period),
            harmonics: to_u32(p.harmonics),
            attractor: p.attractor.map(|a| pb::SweepAttractor {
                class: a.class,
                period: a.period.map(to_u32),
                lyapunov_per_s: a.lyapunov_per_s,
                lyapunov_spread: a.lyapunov_spread,
                second_frequency_hz: a.second_frequency_hz,
                reason: a.reason,
                transient_periods: to_u32(a.transient_periods),
            }),
            multi_base: p.multi_base.map(|m| (*m).into()),
        }
    }
}

impl From<pb::SweepPoint> for SweepPointJson {
    fn from(p: pb::SweepPoint) -> Self {
        SweepPointJson {
            speed_rpm: p.speed_rpm,
            direction: p.direction,
            converged: p.converged,
            stable: p.stable,
            max_floquet_multiplier: p.max_floquet_multiplier,
            instability: p.instability,
            confirmed_by_integration: p.confirmed_by_integration,
            branch: to_usize(p.branch),
            amplitude: p.amplitude.map(Into::into).unwrap_or_default(),
            coefficients: p.coefficients.map(Into::into).unwrap_or_default(),
            iterations: to_usize(p.iterations),
            residual_norm: p.residual_norm,
            truncation_estimate: p.truncation_estimate,
            reason: p.reason,
            harmonics: to_usize(p.harmonics),
            period: to_usize(p.period).max(1),
            attractor: p.attractor.map(|a| {
                Box::new(SweepAttractorJson {
                    class: a.class,
                    period: a.period.map(to_usize),
                    lyapunov_per_s: a.lyapunov_per_s,
                    lyapunov_spread: a.lyapunov_spread,
                    second_frequency_hz: a.second_frequency_hz,
                    reason: a.reason,
                    transient_periods: to_usize(a.transient_periods),
                })
            }),
            multi_base: p.multi_base.map(|m| Box::new(m.into())),
        }
    }
}

impl From<MultiBasePointJson> for pb::MultiBasePoint {
    fn from(m: MultiBasePointJson) -> Self {
        pb::MultiBasePoint {
            bases: m.bases.into_iter().map(pb::Base::from).collect(),
            lines: m
                .lines
                .into_iter()
                .map(|l| pb::SweepLine {
                    k: l.k,
                    label: l.label,
                    frequency_hz: l.frequency_hz,
                    amplitude_x: l.amplitude.x,
                    amplitude_y: l.amplitude.y,
                })
                .collect(),
            rms_x: m.rms.x,
            rms_y: m.rms.y,
            lyapunov_per_s: m.lyapunov_per_s,
            lyapunov_spread: m.lyapunov_spread,
            verdict: m.verdict,
        }
    }
}

impl From<pb::MultiBasePoint> for MultiBasePointJson {
    fn from(m: pb::MultiBasePoint) -> Self {
        MultiBasePointJson {
            bases: m
                .bases
                .into_iter()
                .map(|b| crate::api::BaseJson {
                    name: b.name,
                    hz: b.hz,
                })
                .collect(),
            lines: m
                .lines
                .into_iter()
                .map(|l| SweepLineJson {
                    k: l.k,
                    label: l.label,
                    frequency_hz: l.frequency_hz,
                    amplitude: crate::api::MeanJson {
                        x: l.amplitude_x,
                        y: l.amplitude_y,
                    },
                })
                .collect(),
            rms: crate::api::MeanJson {
                x: m.rms_x,
                y: m.rms_y,
            },
            lyapunov_per_s: m.lyapunov_per_s,
            lyapunov_spread: m.lyapunov_spread,
            verdict: m.verdict,
        }
    }
}

impl From<MultiBaseSummaryJson> for pb::MultiBaseSummary {
    fn from(m: MultiBaseSummaryJson) -> Self {
        pb::MultiBaseSummary {
            resonances: m
                .resonances
                .into_iter()
                .map(|r| pb::LineResonance {
                    pass: r.pass,
                    speed_rpm: r.speed_rpm,
                    label: r.label,
                    k: r.k,
                    line_hz: r.line_hz,
                    direction: r.direction,
                    amplitude: r.amplitude,
                    mode: r.mode,
                    natural_hz: r.natural_hz,
                })
                .collect(),
            hysteresis: m
                .hysteresis
                .into_iter()
                .map(|h| pb::HysteresisInterval {
                    from_rpm: h.from_rpm,
                    to_rpm: h.to_rpm,
                    max_difference: h.max_difference,
                })
                .collect(),
        }
    }
}

impl From<pb::MultiBaseSummary> for MultiBaseSummaryJson {
    fn from(m: pb::MultiBaseSummary) -> Self {
        MultiBaseSummaryJson {
            resonances: m
                .resonances
                .into_iter()
                .map(|r| LineResonanceJson {
                    pass: r.pass,
                    speed_rpm: r.speed_rpm,
                    label: r.label,
                    k: r.k,
                    line_hz: r.line_hz,
                    direction: r.direction,
                    amplitude: r.amplitude,
                    mode: r.mode,
                    natural_hz: r.natural_hz,
                })
                .collect(),
            hysteresis: m
                .hysteresis
                .into_iter()
                .map(|h| HysteresisJson {
                    from_rpm: h.from_rpm,
                    to_rpm: h.to_rpm,
                    max_difference: h.max_difference,
                })
                .collect(),
        }
    }
}

impl From<PeriodSwitchJson> for pb::PeriodSwitch {
    fn from(p: PeriodSwitchJson) -> Self {
        pb::PeriodSwitch {
            direction: p.direction,
            speed_rpm: p.speed_rpm,
            from_period: to_u32(p.from_period),
            to_period: to_u32(p.to_period),
            reason: p.reason,
        }
    }
}

impl From<pb::PeriodSwitch> for PeriodSwitchJson {
    fn from(p: pb::PeriodSwitch) -> Self {
        PeriodSwitchJson {
            direction: p.direction,
            speed_rpm: p.speed_rpm,
            from_period: to_usize(p.from_period),
            to_period: to_usize(p.to_period),
            reason: p.reason,
        }
    }
}

impl From<ResonanceJson> for pb::Resonance {
    fn from(r: ResonanceJson) -> Self {
        pb::Resonance {
            speed_rpm: r.speed_rpm,
            direction: r.direction,
            harmonic: to_u32(r.harmonic),
            kind: r.kind,
            amplitude: r.amplitude,
            pass: r.pass,
            at_fold: r.at_fold,
            mode: r.mode,
            linear_rpm: r.linear_rpm,
        }
    }
}

impl From<pb::Resonance> for ResonanceJson {
    fn from(r: pb::Resonance) -> Self {
        ResonanceJson {
            speed_rpm: r.speed_rpm,
            direction: r.direction,
            harmonic: to_usize(r.harmonic),
            kind: r.kind,
            amplitude: r.amplitude,
            pass: r.pass,
            at_fold: r.at_fold,
            mode: r.mode,
            linear_rpm: r.linear_rpm,
        }
    }
}

impl From<JumpJson> for pb::Jump {
    fn from(j: JumpJson) -> Self {
        pb::Jump {
            direction: j.direction,
            from_rpm: j.from_rpm,
            to_rpm: j.to_rpm,
            amplitude_before: j.amplitude_before,
            amplitude_after: j.amplitude_after,
            periods_integrated: to_u32(j.periods_integrated),
        }
    }
}

impl From<pb::Jump> for JumpJson {
    fn from(j: pb::Jump) -> Self {
        JumpJson {
            direction: j.direction,
            from_rpm: j.from_rpm,
            to_rpm: j.to_rpm,
            amplitude_before: j.amplitude_before,
            amplitude_after: j.amplitude_after,
            periods_integrated: to_usize(j.periods_integrated),
        }
    }
}

impl From<FoldJson> for pb::Fold {
    fn from(f: FoldJson) -> Self {
        pb::Fold {
            speed_rpm: f.speed_rpm,
            direction: f.direction,
        }
    }
}

impl From<pb::Fold> for FoldJson {
    fn from(f: pb::Fold) -> Self {
        FoldJson {
            speed_rpm: f.speed_rpm,
            direction: f.direction,
        }
    }
}

impl From<LinearEstimateJson> for pb::LinearEstimate {
    fn from(l: LinearEstimateJson) -> Self {
        pb::LinearEstimate {
            direction: l.direction,
            mean_stiffness_n_per_m: l.mean_stiffness_n_per_m,
            natural_hz: l.natural_hz,
            primary_rpm: l.primary_rpm,
            superharmonic_rpm: l.superharmonic_rpm,
        }
    }
}

impl From<pb::LinearEstimate> for LinearEstimateJson {
    fn from(l: pb::LinearEstimate) -> Self {
        LinearEstimateJson {
            direction: l.direction,
            mean_stiffness_n_per_m: l.mean_stiffness_n_per_m,
            natural_hz: l.natural_hz,
            primary_rpm: l.primary_rpm,
            superharmonic_rpm: l.superharmonic_rpm,
        }
    }
}

impl From<SweepSummaryJson> for pb::SweepSummary {
    fn from(s: SweepSummaryJson) -> Self {
        pb::SweepSummary {
            points: to_u32(s.points),
            resonances: map(s.resonances),
            jumps: map(s.jumps),
            folds: map(s.folds),
            linear_estimates: map(s.linear_estimates),
            continuation_steps: to_u32(s.continuation_steps),
            failed_points: to_u32(s.failed_points),
            period_switches: map(s.period_switches),
            multi_base: s.multi_base.map(Into::into),
        }
    }
}

impl From<pb::SweepSummary> for SweepSummaryJson {
    fn from(s: pb::SweepSummary) -> Self {
        SweepSummaryJson {
            points: to_usize(s.points),
            resonances: map(s.resonances),
            jumps: map(s.jumps),
            folds: map(s.folds),
            linear_estimates: map(s.linear_estimates),
            continuation_steps: to_usize(s.continuation_steps),
            failed_points: to_usize(s.failed_points),
            period_switches: map(s.period_switches),
            multi_base: s.multi_base.map(Into::into),
        }
    }
}

/// One item of the sweep stream: a point per solved speed, the summary last. REST writes each
/// as one NDJSON line (the point object itself, or `{"summary": {...}}`); gRPC sends each as a
/// `SweepEvent`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, utoipa::ToSchema)]
#[serde(untagged)]
pub enum SweepLine {
    /// The last line.
    Summary(SweepSummaryLine),
    /// A solved speed.
    Point(SweepPointJson),
}

impl From<SweepLine> for pb::SweepEvent {
    fn from(l: SweepLine) -> Self {
        use pb::sweep_event::Event;
        pb::SweepEvent {
            event: Some(match l {
                SweepLine::Point(p) => Event::Point(p.into()),
                SweepLine::Summary(s) => Event::Summary(s.summary.into()),
            }),
        }
    }
}

impl From<pb::sweep_event::Event> for SweepLine {
    fn from(e: pb::sweep_event::Event) -> Self {
        use pb::sweep_event::Event;
        match e {
            Event::Point(p) => SweepLine::Point(p.into()),
            Event::Summary(s) => SweepLine::Summary(SweepSummaryLine { summary: s.into() }),
        }
    }
}

// ------------------------------------------------------------------ Spectrum

impl From<pb::Signal> for SignalJson {
    fn from(s: pb::Signal) -> Self {
        SignalJson {
            sample_rate_hz: s.sample_rate_hz,
            x: s.x,
            y: s.y,
        }
    }
}

impl From<SignalJson> for pb::Signal {
    fn from(s: SignalJson) -> Self {
        pb::Signal {
            sample_rate_hz: s.sample_rate_hz,
            x: s.x,
            y: s.y,
        }
    }
}

impl From<pb::SpectrumRequest> for SpectrumRequest {
    fn from(r: pb::SpectrumRequest) -> Self {
        SpectrumRequest {
            model: r.model.map(Into::into),
            speed_rpm: r.speed_rpm,
            signal: r.signal.map(Into::into),
            window: r.window,
            harmonics: r.harmonics.map(to_usize),
            samples: r.samples.map(to_usize),
            timeout_ms: r.timeout_ms,
        }
    }
}

impl From<SpectrumRequest> for pb::SpectrumRequest {
    fn from(r: SpectrumRequest) -> Self {
        pb::SpectrumRequest {
            model: r.model.map(Into::into),
            speed_rpm: r.speed_rpm,
            signal: r.signal.map(Into::into),
            window: r.window,
            harmonics: r.harmonics.map(to_u32),
            samples: r.samples.map(to_u32),
            timeout_ms: r.timeout_ms,
        }
    }
}

impl From<PeakJson> for pb::Peak {
    fn from(p: PeakJson) -> Self {
        pb::Peak {
            frequency_hz: p.frequency_hz,
            amplitude: p.amplitude,
            direction: p.direction,
            label: p.label,
        }
    }
}

impl From<pb::Peak> for PeakJson {
    fn from(p: pb::Peak) -> Self {
        PeakJson {
            frequency_hz: p.frequency_hz,
            amplitude: p.amplitude,
            direction: p.direction,
            label: p.label,
        }
    }
}

impl From<SpectrumResponse> for pb::SpectrumResponse {
    fn from(r: SpectrumResponse) -> Self {
        pb::SpectrumResponse {
            source: r.source,
            peaks: map(r.peaks),
            frequency_hz: r.frequency_hz,
            x: r.x,
            y: r.y,
            resolution_hz: r.resolution_hz,
            units: r.units,
            frequencies: Some(r.frequencies.into()),
        }
    }
}

impl From<pb::SpectrumResponse> for SpectrumResponse {
    fn from(r: pb::SpectrumResponse) -> Self {
        SpectrumResponse {
            source: r.source,
            peaks: map(r.peaks),
            frequency_hz: r.frequency_hz,
            x: r.x,
            y: r.y,
            resolution_hz: r.resolution_hz,
            units: r.units,
            frequencies: r.frequencies.map(Into::into).unwrap_or_default(),
        }
    }
}

// ------------------------------------------------------------------ Resonance

impl From<pb::ResonanceRequest> for ResonanceRequest {
    fn from(r: pb::ResonanceRequest) -> Self {
        ResonanceRequest {
            model: r.model.map(Into::into),
            from_rpm: r.from_rpm,
            to_rpm: r.to_rpm,
            step_rpm: r.step_rpm,
            direction: r.direction,
            timeout_ms: r.timeout_ms,
        }
    }
}

impl From<ResonanceRequest> for pb::ResonanceRequest {
    fn from(r: ResonanceRequest) -> Self {
        pb::ResonanceRequest {
            model: r.model.map(Into::into),
            from_rpm: r.from_rpm,
            to_rpm: r.to_rpm,
            step_rpm: r.step_rpm,
            direction: r.direction,
            timeout_ms: r.timeout_ms,
        }
    }
}

impl From<ResonanceResponse> for pb::ResonanceResponse {
    fn from(r: ResonanceResponse) -> Self {
        pb::ResonanceResponse {
            linear_estimates: map(r.linear_estimates),
            resonances: map(r.resonances),
            jumps: map(r.jumps),
        }
    }
}

impl From<pb::ResonanceResponse> for ResonanceResponse {
    fn from(r: pb::ResonanceResponse) -> Self {
        ResonanceResponse {
            linear_estimates: map(r.linear_estimates),
            resonances: map(r.resonances),
            jumps: map(r.jumps),
        }
    }
}

// ------------------------------------------------------------------ FitStiffness

impl From<pb::LoadPoint> for LoadPointJson {
    fn from(p: pb::LoadPoint) -> Self {
        LoadPointJson {
            load_n: p.load_n,
            displacement_m: p.displacement_m,
        }
    }
}

impl From<LoadPointJson> for pb::LoadPoint {
    fn from(p: LoadPointJson) -> Self {
        pb::LoadPoint {
            load_n: p.load_n,
            displacement_m: p.displacement_m,
        }
    }
}

impl From<pb::FitStiffnessRequest> for StiffnessFitRequest {
    fn from(r: pb::FitStiffnessRequest) -> Self {
        StiffnessFitRequest {
            measurements: map(r.measurements),
            radial_clearance_m: r.radial_clearance_m,
            rotor_weight_n: r.rotor_weight_n,
            space_angle_rad: r.space_angle_rad,
            fit_clearance: r.fit_clearance,
            balls_in_contact: r.balls_in_contact,
            ball_diameter_m: r.ball_diameter_m,
            contact_angle_rad: r.contact_angle_rad,
        }
    }
}

impl From<StiffnessFitRequest> for pb::FitStiffnessRequest {
    fn from(r: StiffnessFitRequest) -> Self {
        pb::FitStiffnessRequest {
            measurements: map(r.measurements),
            radial_clearance_m: r.radial_clearance_m,
            rotor_weight_n: r.rotor_weight_n,
            space_angle_rad: r.space_angle_rad,
            fit_clearance: r.fit_clearance,
            balls_in_contact: r.balls_in_contact,
            ball_diameter_m: r.ball_diameter_m,
            contact_angle_rad: r.contact_angle_rad,
        }
    }
}

impl From<StiffnessFitResponse> for pb::FitStiffnessResponse {
    fn from(r: StiffnessFitResponse) -> Self {
        pb::FitStiffnessResponse {
            contact_stiffness_n_per_m1_5: r.contact_stiffness_n_per_m1_5,
            ci95: r.ci95.to_vec(),
            residuals: r.residuals,
            rms_residual_n: r.rms_residual_n,
            radial_clearance_m: r.radial_clearance_m,
            clearance_ci95: r.clearance_ci95.map(|c| c.to_vec()).unwrap_or_default(),
            radial_stiffness_n_per_m: r.radial_stiffness_n_per_m,
            radial_stiffness_load_n: r.radial_stiffness_load_n,
            points: to_u32(r.points),
        }
    }
}

impl From<pb::FitStiffnessResponse> for StiffnessFitResponse {
    fn from(r: pb::FitStiffnessResponse) -> Self {
        StiffnessFitResponse {
            contact_stiffness_n_per_m1_5: r.contact_stiffness_n_per_m1_5,
            ci95: interval(&r.ci95),
            residuals: r.residuals,
            rms_residual_n: r.rms_residual_n,
            radial_clearance_m: r.radial_clearance_m,
            clearance_ci95: opt_interval(&r.clearance_ci95),
            radial_stiffness_n_per_m: r.radial_stiffness_n_per_m,
            radial_stiffness_load_n: r.radial_stiffness_load_n,
            points: to_usize(r.points),
        }
    }
}

// ------------------------------------------------------------------ FitDamping

impl From<pb::FitDampingRequest> for DampingFitRequest {
    fn from(r: pb::FitDampingRequest) -> Self {
        DampingFitRequest {
            time_s: r.time_s,
            displacement_m: r.displacement_m,
            mass_kg: r.mass_kg,
        }
    }
}

impl From<DampingFitRequest> for pb::FitDampingRequest {
    fn from(r: DampingFitRequest) -> Self {
        pb::FitDampingRequest {
            time_s: r.time_s,
            displacement_m: r.displacement_m,
            mass_kg: r.mass_kg,
        }
    }
}

impl From<DampingFitResponse> for pb::FitDampingResponse {
    fn from(r: DampingFitResponse) -> Self {
        pb::FitDampingResponse {
            damping_n_s_per_m: r.damping_n_s_per_m,
            ci95: r.ci95.to_vec(),
            decay_rate_per_s: r.decay_rate_per_s,
            damped_frequency_hz: r.damped_frequency_hz,
            damping_ratio: r.damping_ratio,
            peaks: to_u32(r.peaks),
            rms_log_residual: r.rms_log_residual,
        }
    }
}

impl From<pb::FitDampingResponse> for DampingFitResponse {
    fn from(r: pb::FitDampingResponse) -> Self {
        DampingFitResponse {
            damping_n_s_per_m: r.damping_n_s_per_m,
            ci95: interval(&r.ci95),
            decay_rate_per_s: r.decay_rate_per_s,
            damped_frequency_hz: r.damped_frequency_hz,
            damping_ratio: r.damping_ratio,
            peaks: to_usize(r.peaks),
            rms_log_residual: r.rms_log_residual,
        }
    }
}

// ------------------------------------------------------------------ Simulate

impl From<pb::SimulateRequest> for SimulateRequest {
    fn from(r: pb::SimulateRequest) -> Self {
        SimulateRequest {
            model: r.model.map(Into::into),
            speed_rpm: r.speed_rpm,
            sample_rate_hz: r.sample_rate_hz,
            duration_s: r.duration_s,
            start: r.start,
            timeout_ms: r.timeout_ms,
        }
    }
}

impl From<SimulateRequest> for pb::SimulateRequest {
    fn from(r: SimulateRequest) -> Self {
        pb::SimulateRequest {
            model: r.model.map(Into::into),
            speed_rpm: r.speed_rpm,
            sample_rate_hz: r.sample_rate_hz,
            duration_s: r.duration_s,
            start: r.start,
            timeout_ms: r.timeout_ms,
        }
    }
}

impl From<SimulateResponse> for pb::SimulateResponse {
    fn from(r: SimulateResponse) -> Self {
        pb::SimulateResponse {
            sample_rate_hz: r.sample_rate_hz,
            time_s: r.time_s,
            x_m: r.x_m,
            y_m: r.y_m,
            fundamental_hz: r.fundamental_hz,
        }
    }
}

impl From<pb::SimulateResponse> for SimulateResponse {
    fn from(r: pb::SimulateResponse) -> Self {
        SimulateResponse {
            sample_rate_hz: r.sample_rate_hz,
            time_s: r.time_s,
            x_m: r.x_m,
            y_m: r.y_m,
            fundamental_hz: r.fundamental_hz,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intervals_are_two_doubles_and_an_absent_one_is_empty() {
        let r = StiffnessFitResponse {
            ci95: [1.0, 2.0],
            clearance_ci95: None,
            ..Default::default()
        };
        let p = pb::FitStiffnessResponse::from(r.clone());
        assert_eq!(p.ci95, vec![1.0, 2.0]);
        assert!(p.clearance_ci95.is_empty());
        assert_eq!(StiffnessFitResponse::from(p), r);
        let with = StiffnessFitResponse {
            clearance_ci95: Some([3.0, 4.0]),
            ..r
        };
        let p = pb::FitStiffnessResponse::from(with.clone());
        assert_eq!(p.clearance_ci95, vec![3.0, 4.0]);
        assert_eq!(StiffnessFitResponse::from(p), with);
        assert!(interval(&[1.0]).iter().all(|v| v.is_nan()));
    }

    #[test]
    fn sweep_lines_serialize_as_the_point_or_the_summary_wrapper() {
        let p = SweepLine::Point(SweepPointJson {
            speed_rpm: 2300.0,
            ..Default::default()
        });
        let v = serde_json::to_value(&p).unwrap();
        assert_eq!(v["speed_rpm"], 2300.0);
        assert_eq!(serde_json::from_value::<SweepLine>(v).unwrap(), p);
        let s = SweepLine::Summary(SweepSummaryLine {
            summary: SweepSummaryJson {
                points: 5,
                ..Default::default()
            },
        });
        let v = serde_json::to_value(&s).unwrap();
        assert_eq!(v["summary"]["points"], 5);
        assert_eq!(serde_json::from_value::<SweepLine>(v).unwrap(), s);
        let e = pb::SweepEvent::from(s.clone());
        assert_eq!(SweepLine::from(e.event.unwrap()), s);
    }
}
