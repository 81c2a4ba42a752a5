//! Wire types of the operations beyond `solve` (API.md `/v1/sweep`, `/v1/spectrum`,
//! `/v1/stiffness/fit`, and the additions: compare, resonance, damping fit, simulate).

pub use super::compare::{ModelComparisonJson, NamedModelJson, TellingLineJson};
use super::{Coefficients, DirectionName, FrequenciesJson, ModelJson, StartName, WindowName};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// `POST /v1/sweep`: a run-up, run-down or both, streamed point by point.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SweepRequest {
    /// The model (default: the study's healthy 6312).
    pub model: Option<ModelJson>,
    /// First speed [rpm].
    #[schema(required = true, value_type = f64, minimum = 1.0, maximum = 100000.0)]
    pub from_rpm: Option<f64>,
    /// Last speed [rpm].
    #[schema(required = true, value_type = f64, minimum = 1.0, maximum = 100000.0)]
    pub to_rpm: Option<f64>,
    /// Grid step [rpm].
    #[schema(required = true, value_type = f64, exclusive_minimum = 0.0)]
    pub step_rpm: Option<f64>,
    /// `up` (default), `down` or `up_down`.
    #[schema(value_type = Option<DirectionName>)]
    pub direction: Option<String>,
    /// Harmonics K.
    #[schema(minimum = 1, maximum = 128)]
    #[serde(default, deserialize_with = "crate::api::integral::option")]
    pub harmonics: Option<usize>,
    /// AFT samples N.
    #[schema(minimum = 6, maximum = 65536)]
    #[serde(default, deserialize_with = "crate::api::integral::option")]
    pub samples: Option<usize>,
    /// Newton tolerance.
    #[schema(minimum = 1e-15, maximum = 1e-2)]
    pub tolerance: Option<f64>,
    /// Newton iteration cap.
    #[schema(minimum = 1, maximum = 1000)]
    #[serde(default, deserialize_with = "crate::api::integral::option")]
    pub max_iterations: Option<usize>,
    /// Per-request deadline [ms] (server only).
    #[schema(minimum = 1, maximum = 3600000)]
    #[serde(default, deserialize_with = "crate::api::integral::option")]
    pub timeout_ms: Option<u64>,
    /// Period ν (in VC periods) of the branch the sweep starts on (default 1; MODEL.md E30).
    /// The sweep switches to period 2ν at a period doubling and back where it reverses.
    #[schema(minimum = 1, maximum = 16)]
    #[serde(default, deserialize_with = "crate::api::integral::option")]
    pub period: Option<usize>,
    /// Accuracy by default along the sweep: each point's K (and N) raised until its HB
    /// truncation estimate is at most this (1e-10..=1e-1), lowered back where the estimate
    /// allows; each point reports its `harmonics`. Absent: K as given (8) everywhere.
    #[schema(minimum = 1e-10, maximum = 0.1)]
    pub truncation_tolerance: Option<f64>,
    /// A multi-base model (unbalance, inner-race or ball defects, several defects): the largest
    /// lines reported per point (default 24, at most 200). Such a sweep takes at most 1002
    /// speeds over all passes (each is an RK line fit, ~0.3–1 s).
    #[schema(minimum = 1, maximum = 200)]
    #[serde(default, deserialize_with = "crate::api::integral::option")]
    pub lines: Option<usize>,
}

/// One line of a multi-base sweep point.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SweepLineJson {
    /// Integer coefficients on the point's `bases`.
    pub k: Vec<i64>,
    /// Its combination (`BPFI−1X`, `1X`, `2BSF−FTF`, …).
    pub label: String,
    /// Frequency [Hz].
    pub frequency_hz: f64,
    /// `√(cos² + sin²)` per direction (units of `length_scale_m`).
    pub amplitude: crate::api::MeanJson,
}

/// The part of a sweep point that only a multi-base model has (MODEL.md E27–E29).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct MultiBasePointJson {
    /// The base frequencies.
    pub bases: Vec<crate::api::BaseJson>,
    /// The largest lines, by the larger of the two amplitudes (at most the request's `lines`).
    pub lines: Vec<SweepLineJson>,
    /// Amplitude of the whole signal per direction: the RMS of `X − mean` (of `Y − mean`),
    /// `√(Σ_lines (cos² + sin²)/2)` (units of `length_scale_m`).
    pub rms: crate::api::MeanJson,
    /// λ1 [1/s] along the answer (E29); `max_floquet_multiplier` is `exp(λ1·T_VC)`.
    pub lyapunov_per_s: Option<f64>,
    /// Its spread [1/s].
    pub lyapunov_spread: Option<f64>,
    /// `stable`, `unstable` or `unknown` (|λ1| ≤ spread); null when not converged.
    pub verdict: Option<String>,
}

/// A resonance of a multi-base sweep: a peak of one line's amplitude against speed.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct LineResonanceJson {
    /// The pass: `up` or `down`.
    pub pass: String,
    /// Speed of the peak (grid point) [rpm].
    pub speed_rpm: f64,
    /// The line's label.
    pub label: String,
    /// The line's integer vector.
    pub k: Vec<i64>,
    /// Its frequency there [Hz].
    pub line_hz: f64,
    /// `x` or `y`: the direction of the larger amplitude.
    pub direction: String,
    /// Peak amplitude (units of `length_scale_m`).
    pub amplitude: f64,
    /// The nearer linearised mode (`x` or `y`, E18) …
    pub mode: String,
    /// … and its natural frequency [Hz].
    pub natural_hz: f64,
}

/// A speed interval where the run-up and the run-down of a multi-base sweep differ.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct HysteresisJson {
    /// Lowest speed [rpm].
    pub from_rpm: f64,
    /// Highest speed [rpm].
    pub to_rpm: f64,
    /// Largest RMS difference in it (units of `length_scale_m`).
    pub max_difference: f64,
}

/// The part of a sweep summary that only a multi-base model has.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct MultiBaseSummaryJson {
    /// Peaks of line amplitudes against speed (a line over 3× its median over the pass and at
    /// least 1e-3, the 32 largest per pass).
    pub resonances: Vec<LineResonanceJson>,
    /// Speed intervals where the up and down passes' RMS differ by > 20 % and > 0.05.
    pub hysteresis: Vec<HysteresisJson>,
}

/// `amplitude.x[k−1] = √(cos² + sin²)` of harmonic k.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Amplitudes {
    /// Horizontal.
    pub x: Vec<f64>,
    /// Vertical.
    pub y: Vec<f64>,
}

/// One line of the sweep stream: an answered speed.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SweepPointJson {
    /// Speed [rpm].
    pub speed_rpm: f64,
    /// The pass: `up` or `down`.
    pub direction: String,
    /// Newton met the tolerance.
    pub converged: bool,
    /// Floquet-stable (null when not converged, or when the multipliers cannot be determined:
    /// a monodromy with non-finite entries).
    pub stable: Option<bool>,
    /// Largest Floquet multiplier modulus.
    pub max_floquet_multiplier: Option<f64>,
    /// Why the orbit is unstable: `fold`, `period_doubling`, `torus`.
    pub instability: Option<String>,
    /// For an unstable orbit: a time integration started on it left it.
    pub confirmed_by_integration: Option<bool>,
    /// Branch number within the pass (+1 after each jump).
    pub branch: usize,
    /// Harmonic amplitudes.
    pub amplitude: Amplitudes,
    /// Coefficients as in solve.
    pub coefficients: Coefficients,
    /// Newton iterations at this speed.
    pub iterations: usize,
    /// Residual norm (null if not computed).
    pub residual_norm: Option<f64>,
    /// HB truncation estimate (amplitude of the dropped harmonics; > 1e-2: raise harmonics).
    pub truncation_estimate: Option<f64>,
    /// Harmonics K of this point's coefficients and amplitudes (the request's, its period
    /// level's, or the one `truncation_tolerance` chose).
    #[serde(default)]
    pub harmonics: usize,
    /// Why the point is not a converged orbit.
    pub reason: Option<String>,
    /// Period ν of the orbit in VC periods (1: VC-periodic; 2 after a period doubling, …):
    /// the coefficients and amplitudes are harmonics of VC/ν and the multipliers those of the
    /// period map over ν VC periods.
    #[serde(default = "one")]
    pub period: usize,
    /// Where no periodic orbit is stable here (not converged, or unstable without a stable
    /// period-2ν orbit above it): the attractor a time integration goes to (MODEL.md E31–E32).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub attractor: Option<Box<SweepAttractorJson>>,
    /// A multi-base model: the bases, the largest lines, the RMS per direction, λ1. Then
    /// `coefficients`/`amplitude` hold the lines that are harmonics of VC, `iterations` the VC
    /// periods integrated, `residual_norm` the fit's RMS residual, and jumps raise `branch`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub multi_base: Option<Box<MultiBasePointJson>>,
}

/// The attractor of a sweep point without a stable periodic orbit.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SweepAttractorJson {
    /// `period-1`, `period-p`, `quasi-periodic`, `chaotic` or `unknown`.
    pub class: String,
    /// `p` of a periodic class (VC periods).
    pub period: Option<usize>,
    /// Largest Lyapunov exponent λ1 [1/s]: of a periodic class, exact, from the monodromy of
    /// its period-p map; otherwise Benettin's estimate.
    pub lyapunov_per_s: Option<f64>,
    /// The spread of λ1 [1/s]: of Benettin's running estimate (chaotic means λ1 > 0 beyond
    /// it), or of the monodromy value between two section points.
    pub lyapunov_spread: Option<f64>,
    /// The second frequency of a torus [Hz].
    pub second_frequency_hz: Option<f64>,
    /// Why `unknown`, or a caveat.
    pub reason: Option<String>,
    /// VC periods discarded as transient, the sweep's own integration before the
    /// characterisation (a jump that found no orbit to land on) included.
    pub transient_periods: usize,
}

fn one() -> usize {
    1
}

/// A switch between a period-n and a period-m branch.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct PeriodSwitchJson {
    /// The pass: `up` or `down`.
    pub direction: String,
    /// The first speed answered on the new branch [rpm].
    pub speed_rpm: f64,
    /// Period before (in VC periods).
    pub from_period: usize,
    /// Period after.
    pub to_period: usize,
    /// What triggered it.
    pub reason: String,
}

/// A resonance peak on the stable branch.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ResonanceJson {
    /// Refined peak speed [rpm].
    pub speed_rpm: f64,
    /// Response direction `x` or `y`.
    pub direction: String,
    /// Harmonic of VC (1-based).
    pub harmonic: usize,
    /// `primary` (harmonic 1) or `superharmonic`.
    pub kind: String,
    /// Peak amplitude of that harmonic (units of δ0).
    pub amplitude: f64,
    /// The pass: `up` or `down`.
    pub pass: String,
    /// The peak is a branch end at a fold (leaning resonance; the run jumps there).
    pub at_fold: bool,
    /// The mode (`x` or `y`) whose linearised resonance it matches.
    pub mode: String,
    /// That linearised estimate (E20) [rpm].
    pub linear_rpm: f64,
}

/// A jump at a fold.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct JumpJson {
    /// The pass: `up` or `down`.
    pub direction: String,
    /// Where the branch ended [rpm].
    pub from_rpm: f64,
    /// Where the new branch was picked up [rpm].
    pub to_rpm: f64,
    /// Largest harmonic amplitude before.
    pub amplitude_before: f64,
    /// Largest harmonic amplitude after.
    pub amplitude_after: f64,
    /// Periods of the time integration that found the landing.
    pub periods_integrated: usize,
}

/// A fold (turning point).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct FoldJson {
    /// Speed [rpm].
    pub speed_rpm: f64,
    /// The pass.
    pub direction: String,
}

/// The linearised estimate E17–E20 of one direction.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct LinearEstimateJson {
    /// `x` or `y`.
    pub direction: String,
    /// Mean stiffness [N/m].
    pub mean_stiffness_n_per_m: f64,
    /// Period-averaged natural frequency [Hz].
    pub natural_hz: f64,
    /// Primary resonance speed (VC meets it) [rpm].
    pub primary_rpm: f64,
    /// 2×, 3×, 4× super-harmonic resonance speeds [rpm].
    pub superharmonic_rpm: Vec<f64>,
}

/// The sweep's last line.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SweepSummaryJson {
    /// Points streamed.
    pub points: usize,
    /// Resonance peaks per pass.
    pub resonances: Vec<ResonanceJson>,
    /// Jumps at folds.
    pub jumps: Vec<JumpJson>,
    /// Folds met.
    pub folds: Vec<FoldJson>,
    /// E17–E20 beside the peaks.
    pub linear_estimates: Vec<LinearEstimateJson>,
    /// Continuation steps taken.
    pub continuation_steps: usize,
    /// Points without a converged orbit.
    pub failed_points: usize,
    /// Switches between period-ν branches (period doubling and its reversal), in order.
    #[serde(default)]
    pub period_switches: Vec<PeriodSwitchJson>,
    /// A multi-base model: line resonances and hysteresis (its `jumps` are step changes of the
    /// RMS between neighbours, > 1.5× and > 0.05; `folds` stay empty).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub multi_base: Option<MultiBaseSummaryJson>,
}

/// The summary line wrapper `{"summary": {...}}`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SweepSummaryLine {
    /// The summary.
    pub summary: SweepSummaryJson,
}

/// `signal.x`, `signal.y`: 16 to 2^22 samples, each within ±1e100 (the engine's limits).
fn signal_samples() -> utoipa::openapi::schema::Schema {
    use crate::engine::spectrum::{MAX_SIGNAL_ABS, MAX_SIGNAL_SAMPLES, MIN_SIGNAL_SAMPLES};
    use utoipa::openapi::schema::{ArrayBuilder, ObjectBuilder, Type};
    use utoipa::openapi::{KnownFormat, SchemaFormat};
    let sample = ObjectBuilder::new()
        .schema_type(Type::Number)
        .format(Some(SchemaFormat::KnownFormat(KnownFormat::Double)))
        .minimum(Some(-MAX_SIGNAL_ABS))
        .maximum(Some(MAX_SIGNAL_ABS));
    ArrayBuilder::new()
        .items(sample)
        .min_items(Some(MIN_SIGNAL_SAMPLES))
        .max_items(Some(MAX_SIGNAL_SAMPLES))
        .into()
}

/// A measured or simulated signal.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SignalJson {
    /// Sample rate [Hz].
    #[schema(exclusive_minimum = 0.0)]
    pub sample_rate_hz: f64,
    /// Horizontal samples.
    #[schema(schema_with = signal_samples)]
    pub x: Vec<f64>,
    /// Vertical samples (same length).
    #[schema(schema_with = signal_samples)]
    pub y: Vec<f64>,
}

/// `POST /v1/spectrum`: of the computed steady state (a line spectrum), or of a `signal`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SpectrumRequest {
    /// The model (its bearing geometry labels the peaks).
    pub model: Option<ModelJson>,
    /// Shaft speed [rpm], required.
    #[schema(required = true, value_type = f64, minimum = 1.0, maximum = 100000.0)]
    pub speed_rpm: Option<f64>,
    /// A measured signal; absent: the HB steady state's line spectrum.
    pub signal: Option<SignalJson>,
    /// `hann` (default), `flat_top` or `rectangular` (signals only).
    #[schema(value_type = Option<WindowName>)]
    pub window: Option<String>,
    /// Harmonics K (steady state only).
    #[schema(minimum = 1, maximum = 128)]
    #[serde(default, deserialize_with = "crate::api::integral::option")]
    pub harmonics: Option<usize>,
    /// AFT samples N (steady state only).
    #[schema(minimum = 6, maximum = 65536)]
    #[serde(default, deserialize_with = "crate::api::integral::option")]
    pub samples: Option<usize>,
    /// Per-request deadline [ms] (server only).
    #[schema(minimum = 1, maximum = 3600000)]
    #[serde(default, deserialize_with = "crate::api::integral::option")]
    pub timeout_ms: Option<u64>,
}

/// A labelled spectral peak.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct PeakJson {
    /// Frequency [Hz].
    pub frequency_hz: f64,
    /// Amplitude (units of δ0 for a line spectrum; the signal's units otherwise).
    pub amplitude: f64,
    /// `x` or `y`.
    pub direction: String,
    /// Characteristic frequency it sits on (`VC/BPFO`, `2VC/2BPFO`, `1X`, …) or null.
    pub label: Option<String>,
}

/// `POST /v1/spectrum` response.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SpectrumResponse {
    /// `line` (from HB coefficients) or `signal` (windowed FFT).
    pub source: String,
    /// Labelled peaks.
    pub peaks: Vec<PeakJson>,
    /// Frequencies of the spectrum arrays [Hz].
    pub frequency_hz: Vec<f64>,
    /// Horizontal amplitude spectrum.
    pub x: Vec<f64>,
    /// Vertical amplitude spectrum.
    pub y: Vec<f64>,
    /// Bin spacing / labelling resolution [Hz].
    pub resolution_hz: f64,
    /// `delta0` (nondimensional) or `signal`.
    pub units: String,
    /// Characteristic frequencies at the speed.
    pub frequencies: FrequenciesJson,
}

/// `POST /v1/compare`: healthy vs defective at one speed (MODEL.md §7), or any 2..=6 named
/// `models` with the lines that tell each from the others.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CompareRequest {
    /// The model; its `defect` (default: the study's) is the defective case, the same model
    /// without it the healthy one. Not together with `models`.
    pub model: Option<ModelJson>,
    /// The general form: 2..=6 named models (names unique) compared at `speed_rpm`.
    #[schema(min_items = 2, max_items = 6)]
    pub models: Option<Vec<NamedModelJson>>,
    /// General form: lines reported per model, 1..=200 (default 12).
    #[schema(minimum = 1, maximum = 200)]
    #[serde(default, deserialize_with = "crate::api::integral::option")]
    pub max_lines: Option<usize>,
    /// General form: a telling line's amplitude floor [δ0] (default 1e-3).
    #[schema(minimum = 1e-12, maximum = 1.0)]
    pub floor: Option<f64>,
    /// General form: the ratio by which a telling line must exceed every other model's line at
    /// its frequency (default 3).
    #[schema(minimum = 1.0, maximum = 1e6)]
    pub ratio: Option<f64>,
    /// Shaft speed [rpm], required.
    #[schema(required = true, value_type = f64, minimum = 1.0, maximum = 100000.0)]
    pub speed_rpm: Option<f64>,
    /// Harmonics K.
    #[schema(minimum = 1, maximum = 128)]
    #[serde(default, deserialize_with = "crate::api::integral::option")]
    pub harmonics: Option<usize>,
    /// AFT samples N.
    #[schema(minimum = 6, maximum = 65536)]
    #[serde(default, deserialize_with = "crate::api::integral::option")]
    pub samples: Option<usize>,
    /// Per-request deadline [ms] (server only).
    #[schema(minimum = 1, maximum = 3600000)]
    #[serde(default, deserialize_with = "crate::api::integral::option")]
    pub timeout_ms: Option<u64>,
}

/// One harmonic, healthy vs defective.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct HarmonicComparisonJson {
    /// Harmonic of VC.
    pub harmonic: usize,
    /// Its frequency [Hz].
    pub frequency_hz: f64,
    /// Label (`VC/BPFO`, `2VC/2BPFO`, …).
    pub label: String,
    /// Healthy amplitude [m].
    pub healthy_m: f64,
    /// Defective amplitude [m].
    pub defective_m: f64,
    /// defective / healthy (null when healthy is 0).
    pub ratio: Option<f64>,
}

/// One direction of the comparison.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct DirectionComparisonJson {
    /// At VC = BPFO.
    pub basic: Option<HarmonicComparisonJson>,
    /// At 2VC = 2BPFO: the indicator that tells a defect.
    pub second: Option<HarmonicComparisonJson>,
    /// Every harmonic.
    pub harmonics: Vec<HarmonicComparisonJson>,
}

/// `POST /v1/compare` response.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct CompareResponse {
    /// Speed [rpm].
    pub speed_rpm: f64,
    /// VC = BPFO [Hz].
    pub fundamental_hz: f64,
    /// Harmonics compared.
    pub harmonics: usize,
    /// Both solves converged.
    pub converged: bool,
    /// Horizontal.
    pub x: DirectionComparisonJson,
    /// Vertical.
    pub y: DirectionComparisonJson,
    /// The general form's answer, one per requested model in order (empty for the
    /// healthy-vs-defective form, whose answer is `x`, `y`).
    pub models: Vec<ModelComparisonJson>,
    /// The general form's amplitude floor of a telling line [δ0] (0 otherwise).
    pub floor: f64,
    /// The general form's ratio of a telling line (0 otherwise).
    pub ratio: f64,
}

/// `POST /v1/resonance`: the linearised estimate, and the nonlinear peaks of a sweep.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ResonanceRequest {
    /// The model.
    pub model: Option<ModelJson>,
    /// Sweep start [rpm] (default 1000).
    #[schema(minimum = 1.0, maximum = 100000.0)]
    pub from_rpm: Option<f64>,
    /// Sweep end [rpm] (default 6000).
    #[schema(minimum = 1.0, maximum = 100000.0)]
    pub to_rpm: Option<f64>,
    /// Sweep step [rpm] (default 25).
    #[schema(exclusive_minimum = 0.0)]
    pub step_rpm: Option<f64>,
    /// `up`, `down` or `up_down` (default).
    #[schema(value_type = Option<DirectionName>)]
    pub direction: Option<String>,
    /// Per-request deadline [ms] (server only).
    #[schema(minimum = 1, maximum = 3600000)]
    #[serde(default, deserialize_with = "crate::api::integral::option")]
    pub timeout_ms: Option<u64>,
}

/// `POST /v1/resonance` response.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ResonanceResponse {
    /// E17–E20.
    pub linear_estimates: Vec<LinearEstimateJson>,
    /// Nonlinear peaks along the stable branch.
    pub resonances: Vec<ResonanceJson>,
    /// Jumps at folds.
    pub jumps: Vec<JumpJson>,
}

/// One static load-test point.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct LoadPointJson {
    /// Applied load F_r [N].
    #[schema(minimum = 0.0, maximum = 1e8)]
    pub load_n: f64,
    /// Measured vertical rotor displacement δ_r [m].
    #[schema(minimum = 0.0, maximum = 1e-2)]
    pub displacement_m: f64,
}

impl LoadPointJson {
    /// The points of a load test given as two columns (`load_n`, `displacement_m`), pairwise;
    /// a longer column's extra entries are dropped.
    pub fn from_columns(load_n: &[f64], displacement_m: &[f64]) -> Vec<LoadPointJson> {
        load_n
            .iter()
            .zip(displacement_m)
            .map(|(&load_n, &displacement_m)| LoadPointJson {
                load_n,
                displacement_m,
            })
            .collect()
    }
}

/// `POST /v1/stiffness/fit` (MODEL.md E21, E22).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct StiffnessFitRequest {
    /// (load, displacement) pairs.
    #[schema(min_items = 2)]
    pub measurements: Vec<LoadPointJson>,
    /// Radial clearance [m] (default 2e-6).
    #[schema(minimum = 0.0, maximum = 1e-3)]
    pub radial_clearance_m: Option<f64>,
    /// Whole rotor weight W_r [N] (default 44 kg · g).
    #[schema(minimum = 0.0, maximum = 1e8)]
    pub rotor_weight_n: Option<f64>,
    /// Space angle θ_s [rad] (default π/4).
    #[schema(schema_with = super::space_angle_schema)]
    pub space_angle_rad: Option<f64>,
    /// Fit δ0 too (default false).
    pub fit_clearance: Option<bool>,
    /// Balls in contact Z for E22 (default 3).
    #[schema(minimum = 1, maximum = 64)]
    #[serde(default, deserialize_with = "crate::api::integral::option")]
    pub balls_in_contact: Option<u32>,
    /// Ball diameter for E22 [m] (default 0.02202).
    #[schema(exclusive_minimum = 0.0, maximum = 1.0)]
    pub ball_diameter_m: Option<f64>,
    /// Contact angle for E22 [rad] (default 0).
    #[schema(schema_with = super::contact_angle_schema)]
    pub contact_angle_rad: Option<f64>,
}

/// `POST /v1/stiffness/fit` response.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct StiffnessFitResponse {
    /// Fitted K_c [N/m^1.5].
    pub contact_stiffness_n_per_m1_5: f64,
    /// 95 % interval of K_c.
    pub ci95: [f64; 2],
    /// Residual per point [N].
    pub residuals: Vec<f64>,
    /// RMS residual [N].
    pub rms_residual_n: f64,
    /// Clearance (fitted or given) [m].
    pub radial_clearance_m: f64,
    /// 95 % interval of the fitted clearance [m].
    pub clearance_ci95: Option<[f64; 2]>,
    /// Empirical radial stiffness E22 [N/m].
    pub radial_stiffness_n_per_m: f64,
    /// The load E22 is evaluated at [N].
    pub radial_stiffness_load_n: f64,
    /// Points fitted.
    pub points: usize,
}

/// `POST /v1/damping/fit` (MODEL.md E23).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct DampingFitRequest {
    /// Sample times [s], strictly increasing.
    #[schema(min_items = 3)]
    pub time_s: Vec<f64>,
    /// Displacement [m] of the free decay.
    #[schema(min_items = 3)]
    pub displacement_m: Vec<f64>,
    /// Mass M [kg] (default 22).
    #[schema(exclusive_minimum = 0.0)]
    pub mass_kg: Option<f64>,
}

/// `POST /v1/damping/fit` response.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct DampingFitResponse {
    /// Damping c [N·s/m].
    pub damping_n_s_per_m: f64,
    /// 95 % interval of c.
    pub ci95: [f64; 2],
    /// Decay rate σ = c/(2M) [1/s].
    pub decay_rate_per_s: f64,
    /// Damped frequency [Hz].
    pub damped_frequency_hz: f64,
    /// Damping ratio.
    pub damping_ratio: f64,
    /// Peaks used.
    pub peaks: usize,
    /// RMS residual of ln A.
    pub rms_log_residual: f64,
}

/// `POST /v1/simulate`: an RK time series at a requested sample rate.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SimulateRequest {
    /// The model.
    pub model: Option<ModelJson>,
    /// Shaft speed [rpm], required.
    #[schema(required = true, value_type = f64, minimum = 1.0, maximum = 100000.0)]
    pub speed_rpm: Option<f64>,
    /// Output sample rate [Hz] (default 16384, the study's probes).
    #[schema(exclusive_minimum = 0.0, maximum = 1e6)]
    pub sample_rate_hz: Option<f64>,
    /// Duration of the output [s] (default 0.25, at most 20).
    #[schema(exclusive_minimum = 0.0, maximum = 20.0)]
    pub duration_s: Option<f64>,
    /// `steady` (default: start on the HB steady state) or `rest` (from the static
    /// equilibrium at rest, so the transient is part of the output).
    #[schema(value_type = Option<StartName>)]
    pub start: Option<String>,
    /// Per-request deadline [ms] (server only).
    #[schema(minimum = 1, maximum = 3600000)]
    #[serde(default, deserialize_with = "crate::api::integral::option")]
    pub timeout_ms: Option<u64>,
}

/// `POST /v1/simulate` response.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SimulateResponse {
    /// Sample rate [Hz].
    pub sample_rate_hz: f64,
    /// Times [s].
    pub time_s: Vec<f64>,
    /// Horizontal displacement [m].
    pub x_m: Vec<f64>,
    /// Vertical displacement [m].
    pub y_m: Vec<f64>,
    /// VC = BPFO [Hz].
    pub fundamental_hz: f64,
}
