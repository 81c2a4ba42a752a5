//! Wire types of `POST /v1/compare`'s general form: any 2..=6 named models at one speed, each
//! answered with its largest lines and the lines that tell it from the others (MODEL.md §7,
//! §11; engine/compare.rs states the rule).

use super::{BaseJson, LineJson, MeanJson, ModelJson};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// Fewest models a general comparison takes.
pub const MIN_MODELS: usize = 2;
/// Most models a general comparison takes (each is a solve: bounded cost).
pub const MAX_MODELS: usize = 6;
/// Longest model name.
pub const MAX_NAME_CHARS: usize = 64;
/// Default and largest number of lines reported per model (`max_lines`).
pub const DEFAULT_MAX_LINES: usize = 12;
/// Largest `max_lines`.
pub const MAX_MAX_LINES: usize = 200;

/// One named model of a comparison.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct NamedModelJson {
    /// Its name in the answer (1..=64 characters, unique in the request).
    #[schema(min_length = 1, max_length = 64)]
    pub name: String,
    /// The model (omitted: the study's healthy 6312 case).
    pub model: Option<ModelJson>,
}

/// A line that tells its model from the others.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct TellingLineJson {
    /// Integer coefficients on the model's `bases`.
    pub k: Vec<i64>,
    /// Its frequency [Hz].
    pub frequency_hz: f64,
    /// Its combination (`BPFI`, `BPFI−1X`, `2BSF−FTF`, `1X`, `2VC/2BPFO`, …).
    pub label: String,
    /// `x` or `y`: the direction in which it tells (the larger ratio when both do).
    pub direction: String,
    /// Its amplitude in that direction [δ0 of this model].
    pub amplitude: f64,
    /// The largest amplitude any other model has at this frequency in that direction [δ0 of
    /// this model]; 0 when none has the line.
    pub others_amplitude: f64,
    /// The model with that largest amplitude (null: no other model has the line).
    pub closest_model: Option<String>,
    /// `amplitude / others_amplitude` (null: no other model has the line).
    pub ratio: Option<f64>,
}

/// One model's answer in a comparison.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ModelComparisonJson {
    /// The model's name from the request.
    pub name: String,
    /// Its solve converged.
    pub converged: bool,
    /// How it was solved (`cold`, `rk_fit`, …; as in solve).
    pub route: String,
    /// Its base frequencies (MODEL.md E27).
    pub bases: Vec<BaseJson>,
    /// δ0 [m]: the unit of its amplitudes.
    pub length_scale_m: f64,
    /// Its mean position [δ0].
    pub mean: MeanJson,
    /// Its largest lines (by the larger of the two directions' amplitudes), at most
    /// `max_lines`.
    pub lines: Vec<LineJson>,
    /// The lines that tell it from the others, largest first, at most `max_lines`.
    pub telling: Vec<TellingLineJson>,
    /// How many telling lines there are in all (before the `max_lines` cut).
    pub telling_total: usize,
}
