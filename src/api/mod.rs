//! Wire types of the API (API.md): the JSON shapes of REST, which the gRPC messages mirror
//! field for field, and their conversions to and from the engine's types.
//!
//! Every request field is optional where API.md gives a default; a given field overrides the
//! study's default (MODEL.md §10). Unknown fields are rejected, so a typo is a 400 naming it
//! rather than a silently ignored value.

use crate::engine::kinematics::Frequencies;
use crate::engine::model::{Bearing, Defect, Model, Race, Rotor, SolverOptions};
use crate::engine::solve::{Method, Solution};
use crate::engine::{EngineError, Result};
use serde::{Deserialize, Serialize};

pub mod csv;
pub mod ops;

/// Bearing overrides (API.md "The model").
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct BearingJson {
    /// Number of balls (3..=64).
    pub balls: Option<u32>,
    /// Ball diameter [m].
    pub ball_diameter_m: Option<f64>,
    /// Pitch diameter [m].
    pub pitch_diameter_m: Option<f64>,
    /// Inner raceway diameter [m].
    pub inner_race_diameter_m: Option<f64>,
    /// Outer raceway diameter [m].
    pub outer_race_diameter_m: Option<f64>,
    /// Contact angle [rad].
    pub contact_angle_rad: Option<f64>,
    /// Hertzian contact stiffness [N/m^1.5].
    pub contact_stiffness_n_per_m1_5: Option<f64>,
    /// Radial clearance 2·δ0 [m].
    pub radial_clearance_m: Option<f64>,
}

/// Rotor overrides.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RotorJson {
    /// Mass carried by the bearing [kg].
    pub mass_kg: Option<f64>,
    /// Load carried by the bearing [N].
    pub load_n: Option<f64>,
    /// Bearing damping [N·s/m].
    pub damping_n_s_per_m: Option<f64>,
    /// Extra horizontal spring [N/m].
    pub extra_horizontal_stiffness_n_per_m: Option<f64>,
}

/// A local defect; absent fields take the study's defect.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct DefectJson {
    /// `"outer"` (the only race modelled).
    pub race: Option<String>,
    /// Centre angle [rad] from +x towards +y.
    pub center_rad: Option<f64>,
    /// Angular span [rad], in (0, π).
    pub span_rad: Option<f64>,
    /// Depth [m].
    pub depth_m: Option<f64>,
}

/// The model; omitted parts are the study's 6312 case without defect.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ModelJson {
    /// Geometry overrides.
    pub bearing: Option<BearingJson>,
    /// Rotor overrides.
    pub rotor: Option<RotorJson>,
    /// `null` or absent: healthy.
    pub defect: Option<DefectJson>,
}

impl ModelJson {
    /// The engine model, validated; field paths start at `model.`.
    pub fn to_engine(&self) -> Result<Model> {
        let mut m = Model::default();
        if let Some(b) = &self.bearing {
            let d = Bearing::default();
            m.bearing = Bearing {
                balls: b.balls.unwrap_or(d.balls),
                ball_diameter_m: b.ball_diameter_m.unwrap_or(d.ball_diameter_m),
                pitch_diameter_m: b.pitch_diameter_m.unwrap_or(d.pitch_diameter_m),
                inner_race_diameter_m: b.inner_race_diameter_m.or(d.inner_race_diameter_m),
                outer_race_diameter_m: b.outer_race_diameter_m.or(d.outer_race_diameter_m),
                contact_angle_rad: b.contact_angle_rad.unwrap_or(d.contact_angle_rad),
                contact_stiffness_n_per_m1_5: b
                    .contact_stiffness_n_per_m1_5
                    .unwrap_or(d.contact_stiffness_n_per_m1_5),
                radial_clearance_m: b.radial_clearance_m.unwrap_or(d.radial_clearance_m),
            };
        }
        if let Some(r) = &self.rotor {
            let d = Rotor::default();
            m.rotor = Rotor {
                mass_kg: r.mass_kg.unwrap_or(d.mass_kg),
                load_n: r.load_n.unwrap_or(d.load_n),
                damping_n_s_per_m: r.damping_n_s_per_m.unwrap_or(d.damping_n_s_per_m),
                extra_horizontal_stiffness_n_per_m: r
                    .extra_horizontal_stiffness_n_per_m
                    .unwrap_or(d.extra_horizontal_stiffness_n_per_m),
            };
        }
        if let Some(df) = &self.defect {
            let d = Defect::default();
            let race = match df.race.as_deref() {
                None | Some("outer") => Race::Outer,
                Some(other) => {
                    return Err(EngineError::invalid(
                        "model.defect.race",
                        format!("must be \"outer\" (the only race modelled), got {other:?}"),
                    ))
                }
            };
            m.defect = Some(Defect {
                race,
                center_rad: df.center_rad.unwrap_or(d.center_rad),
                span_rad: df.span_rad.unwrap_or(d.span_rad),
                depth_m: df.depth_m.unwrap_or(d.depth_m),
            });
        }
        m.validate()?;
        Ok(m)
    }

    /// The full model as JSON (every field filled), e.g. to echo what was solved.
    pub fn from_engine(m: &Model) -> ModelJson {
        let b = &m.bearing;
        let r = &m.rotor;
        ModelJson {
            bearing: Some(BearingJson {
                balls: Some(b.balls),
                ball_diameter_m: Some(b.ball_diameter_m),
                pitch_diameter_m: Some(b.pitch_diameter_m),
                inner_race_diameter_m: b.inner_race_diameter_m,
                outer_race_diameter_m: b.outer_race_diameter_m,
                contact_angle_rad: Some(b.contact_angle_rad),
                contact_stiffness_n_per_m1_5: Some(b.contact_stiffness_n_per_m1_5),
                radial_clearance_m: Some(b.radial_clearance_m),
            }),
            rotor: Some(RotorJson {
                mass_kg: Some(r.mass_kg),
                load_n: Some(r.load_n),
                damping_n_s_per_m: Some(r.damping_n_s_per_m),
                extra_horizontal_stiffness_n_per_m: Some(r.extra_horizontal_stiffness_n_per_m),
            }),
            defect: m.defect.as_ref().map(|d| DefectJson {
                race: Some("outer".into()),
                center_rad: Some(d.center_rad),
                span_rad: Some(d.span_rad),
                depth_m: Some(d.depth_m),
            }),
        }
    }
}

/// Solver options shared by solve and sweep requests.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct SolverJson {
    /// Harmonics K (default 8, 1..=128).
    pub harmonics: Option<usize>,
    /// AFT samples N (default 1024, 4K+2..=65536).
    pub samples: Option<usize>,
    /// Newton tolerance on ‖R‖₂ / max(1, w) (default 1e-12).
    pub tolerance: Option<f64>,
    /// Newton iteration cap (default 50).
    pub max_iterations: Option<usize>,
}

impl SolverJson {
    /// Engine options, validated.
    pub fn to_engine(&self) -> Result<SolverOptions> {
        let d = SolverOptions::default();
        let o = SolverOptions {
            harmonics: self.harmonics.unwrap_or(d.harmonics),
            samples: self.samples.unwrap_or(d.samples),
            tolerance: self.tolerance.unwrap_or(d.tolerance),
            max_iterations: self.max_iterations.unwrap_or(d.max_iterations),
        };
        o.validate()?;
        Ok(o)
    }
}

/// `POST /v1/solve`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SolveRequest {
    /// The model (default: the study's healthy 6312).
    #[serde(default)]
    pub model: Option<ModelJson>,
    /// Shaft speed [rpm], required.
    pub speed_rpm: Option<f64>,
    /// Harmonics K.
    pub harmonics: Option<usize>,
    /// AFT samples N.
    pub samples: Option<usize>,
    /// Newton tolerance.
    pub tolerance: Option<f64>,
    /// Newton iteration cap.
    pub max_iterations: Option<usize>,
    /// Compute Floquet stability.
    pub stability: Option<bool>,
    /// `hb` (default), `rk` or `shooting`.
    pub method: Option<String>,
    /// Newton's starting point (coefficients as in the response); `warm_start: "request"`.
    pub initial_guess: Option<Coefficients>,
    /// Per-request deadline [ms] (server only; default 60 000).
    pub timeout_ms: Option<u64>,
}

impl SolveRequest {
    /// The solver options of the request.
    pub fn solver(&self) -> SolverJson {
        SolverJson {
            harmonics: self.harmonics,
            samples: self.samples,
            tolerance: self.tolerance,
            max_iterations: self.max_iterations,
        }
    }
}

/// Parses a method name.
pub fn parse_method(field: &str, m: Option<&str>) -> Result<Method> {
    match m {
        None | Some("hb") => Ok(Method::Hb),
        Some("rk") => Ok(Method::Rk),
        Some("shooting") => Ok(Method::Shooting),
        Some(other) => Err(EngineError::invalid(
            field,
            format!("must be one of \"hb\", \"rk\", \"shooting\", got {other:?}"),
        )),
    }
}

/// Name of a method.
pub fn method_name(m: Method) -> &'static str {
    match m {
        Method::Hb => "hb",
        Method::Rk => "rk",
        Method::Shooting => "shooting",
    }
}

/// One direction's coefficients: `X(t) = mean + Σ_k (cos[k−1]·cos(kΩt) + sin[k−1]·sin(kΩt))`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Series {
    /// Mean.
    pub mean: f64,
    /// Cosine coefficients, harmonics 1..K.
    pub cos: Vec<f64>,
    /// Sine coefficients (plus sign), harmonics 1..K.
    pub sin: Vec<f64>,
}

/// Both directions' coefficients, in units of `length_scale_m` (δ0).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Coefficients {
    /// Horizontal.
    pub x: Series,
    /// Vertical (gravity along −y).
    pub y: Series,
}

impl Coefficients {
    /// From an engine solution.
    pub fn from_solution(s: &Solution) -> Coefficients {
        let dir = |d| {
            let (mean, cos, sin) = s.direction(d);
            Series { mean, cos, sin }
        };
        Coefficients {
            x: dir(0),
            y: dir(1),
        }
    }

    /// Harmonics K, checked: both directions must have equal-length `cos` and `sin`.
    pub fn harmonics(&self, field: &str) -> Result<usize> {
        let k = self.x.cos.len();
        for (name, s) in [("x", &self.x), ("y", &self.y)] {
            if s.cos.len() != k || s.sin.len() != k {
                return Err(EngineError::invalid(
                    format!("{field}.{name}"),
                    format!("cos and sin must both have {k} entries (as x.cos)"),
                ));
            }
        }
        if k == 0 || k > crate::engine::model::MAX_HARMONICS {
            return Err(EngineError::invalid(
                format!("{field}.x.cos"),
                format!(
                    "must have 1..={} entries, got {k}",
                    crate::engine::model::MAX_HARMONICS
                ),
            ));
        }
        if !self.to_vector().iter().all(|v| v.is_finite()) {
            return Err(EngineError::invalid(
                field,
                "must contain finite numbers only",
            ));
        }
        Ok(k)
    }

    /// The HB layout `[a0, a1, b1, …]` X then Y.
    pub fn to_vector(&self) -> Vec<f64> {
        let mut v = Vec::new();
        for s in [&self.x, &self.y] {
            v.push(s.mean);
            for (a, b) in s.cos.iter().zip(&s.sin) {
                v.push(*a);
                v.push(*b);
            }
        }
        v
    }
}

/// Characteristic frequencies [Hz] (E1–E5).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct FrequenciesJson {
    /// 1X.
    pub shaft_hz: f64,
    /// FTF.
    pub cage_hz: f64,
    /// VC.
    pub vc_hz: f64,
    /// BPFO (= VC).
    pub bpfo_hz: f64,
    /// BPFI.
    pub bpfi_hz: f64,
    /// BSF.
    pub bsf_hz: f64,
    /// The cage ratio B (E1).
    pub cage_ratio: f64,
    /// `"raceways"` (Di/(Di+Do)) or `"textbook"` (½(1 − d/D cos α)).
    pub cage_ratio_form: String,
}

impl From<&Frequencies> for FrequenciesJson {
    fn from(f: &Frequencies) -> Self {
        FrequenciesJson {
            shaft_hz: f.shaft_hz,
            cage_hz: f.cage_hz,
            vc_hz: f.vc_hz,
            bpfo_hz: f.bpfo_hz,
            bpfi_hz: f.bpfi_hz,
            bsf_hz: f.bsf_hz,
            cage_ratio: f.cage_ratio,
            cage_ratio_form: match f.cage_ratio_form {
                crate::engine::kinematics::CageRatio::Raceways => "raceways".into(),
                crate::engine::kinematics::CageRatio::Textbook => "textbook".into(),
            },
        }
    }
}

/// Floquet stability.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct StabilityJson {
    /// All multipliers inside the unit circle.
    pub stable: bool,
    /// Largest multiplier modulus.
    pub max_floquet_multiplier: f64,
    /// Multipliers `[re, im]` by decreasing modulus.
    pub multipliers: Vec<[f64; 2]>,
}

/// `POST /v1/solve` response.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct SolveResponse {
    /// Whether the method met its tolerance.
    pub converged: bool,
    /// `converged`, `max_iterations`, `singular`, `diverged` or `stagnated`.
    pub termination: String,
    /// Iterations of the final run (Newton iterations; periods for `rk`).
    pub iterations: usize,
    /// Newton iterations over the whole route, continuation included.
    pub total_iterations: usize,
    /// Final residual (‖R‖₂ for HB; ‖P(z) − z‖∞ for rk/shooting).
    pub residual_norm: f64,
    /// Shaft speed [rpm].
    pub speed_rpm: f64,
    /// The fundamental Ω/2π = VC [Hz].
    pub fundamental_hz: f64,
    /// The length unit of the coefficients [m] (δ0 for a positive clearance).
    pub length_scale_m: f64,
    /// Harmonics K.
    pub harmonics: usize,
    /// `hb`, `rk` or `shooting`.
    pub method: String,
    /// How the solution was reached: `guess`, `static`, `damping_continuation`,
    /// `depth_continuation`, `integration`.
    pub route: String,
    /// The coefficients.
    pub coefficients: Coefficients,
    /// The characteristic frequencies.
    pub frequencies: FrequenciesJson,
    /// Present when requested.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stability: Option<StabilityJson>,
    /// `none`, `cache` or `request`.
    pub warm_start: String,
    /// HB only: the amplitude the dropped harmonics K+1..2K would have (units of
    /// `length_scale_m`); above ~1e-2, raise `harmonics`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truncation_estimate: Option<f64>,
}
