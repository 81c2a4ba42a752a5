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

pub mod attractor;
pub mod compare;
pub mod csv;
pub mod ops;

/// Serde for the optional integer fields of the requests. JSON Schema's `integer` includes
/// numbers written with a zero fraction (`64.0`), so those are accepted as the integer they
/// denote; a fraction, a negative number or one beyond the type's range is refused, naming the
/// field (a 400).
pub mod integral {
    use serde::de::{self, Deserializer, Unexpected, Visitor};
    use std::fmt;
    use std::marker::PhantomData;

    struct Int<T>(PhantomData<T>);

    impl<T: TryFrom<u64>> Visitor<'_> for Int<T> {
        type Value = T;

        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str("a non-negative integer within the field's range")
        }

        fn visit_u64<E: de::Error>(self, v: u64) -> Result<T, E> {
            T::try_from(v).map_err(|_| E::invalid_value(Unexpected::Unsigned(v), &self))
        }

        fn visit_i64<E: de::Error>(self, v: i64) -> Result<T, E> {
            match u64::try_from(v) {
                Ok(u) => self.visit_u64(u),
                Err(_) => Err(E::invalid_value(Unexpected::Signed(v), &self)),
            }
        }

        fn visit_f64<E: de::Error>(self, v: f64) -> Result<T, E> {
            // 2^64 is exact in f64; below it an integral value converts exactly.
            if v.fract() == 0.0 && (0.0..18_446_744_073_709_551_616.0).contains(&v) {
                self.visit_u64(v as u64)
            } else {
                Err(E::invalid_value(Unexpected::Float(v), &self))
            }
        }
    }

    struct Opt<T>(PhantomData<T>);

    impl<'de, T: TryFrom<u64>> Visitor<'de> for Opt<T> {
        type Value = Option<T>;

        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str("null or a non-negative integer")
        }

        fn visit_none<E: de::Error>(self) -> Result<Option<T>, E> {
            Ok(None)
        }

        fn visit_unit<E: de::Error>(self) -> Result<Option<T>, E> {
            Ok(None)
        }

        fn visit_some<D: Deserializer<'de>>(self, d: D) -> Result<Option<T>, D::Error> {
            d.deserialize_any(Int(PhantomData)).map(Some)
        }
    }

    /// `#[serde(default, deserialize_with = "crate::api::integral::option")]`.
    pub fn option<'de, D, T>(d: D) -> Result<Option<T>, D::Error>
    where
        D: Deserializer<'de>,
        T: TryFrom<u64>,
    {
        d.deserialize_option(Opt(PhantomData))
    }
}

/// The string choices of the requests as the document's `enum`s. The wire fields stay strings
/// (the service layer checks them and names the field in its 400); these types only describe
/// them (`#[schema(value_type = ...)]`), and a test keeps them and the parsers in step.
macro_rules! choice {
    ($(#[$doc:meta])* $name:ident { $($(#[$vdoc:meta])* $variant:ident),+ $(,)? }) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
        #[serde(rename_all = "snake_case")]
        pub enum $name { $($(#[$vdoc])* $variant),+ }
    };
}

choice!(
    /// A solve method.
    MethodName {
        /// Harmonic balance (HB-AFT), the default.
        Hb,
        /// Brute-force Dormand–Prince until the period map is stationary.
        Rk,
        /// Newton on the RK period map.
        Shooting,
    }
);
choice!(
    /// A sweep direction.
    DirectionName {
        /// Ascending speed.
        Up,
        /// Descending speed.
        Down,
        /// Up, then down from the end of the up pass.
        UpDown,
    }
);
choice!(
    /// A spectrum window (signals only).
    WindowName {
        /// Hann, the default.
        Hann,
        /// Flat top (amplitude-accurate).
        FlatTop,
        /// No window.
        Rectangular,
    }
);
choice!(
    /// Where a simulation starts.
    StartName {
        /// On the HB steady state (the default).
        Steady,
        /// At the static equilibrium at rest.
        Rest,
    }
);
choice!(
    /// The race carrying a defect.
    RaceName {
        /// The fixed outer race (E11).
        Outer,
        /// The inner race, turning with the shaft (E25).
        Inner,
        /// A rolling element (E26).
        Ball,
    }
);

/// A nullable angle [rad] with its bounds (utoipa's `minimum = ...` takes literals only, and
/// π written out trips `clippy::approx_constant`).
fn angle_schema(
    minimum: Option<f64>,
    exclusive_minimum: Option<f64>,
    exclusive_maximum: f64,
    description: &str,
) -> utoipa::openapi::schema::Schema {
    use utoipa::openapi::schema::{ObjectBuilder, OneOfBuilder, Type};
    use utoipa::openapi::{KnownFormat, SchemaFormat};
    OneOfBuilder::new()
        .item(ObjectBuilder::new().schema_type(Type::Null))
        .item(
            ObjectBuilder::new()
                .schema_type(Type::Number)
                .format(Some(SchemaFormat::KnownFormat(KnownFormat::Double)))
                .minimum(minimum)
                .exclusive_minimum(exclusive_minimum)
                .exclusive_maximum(Some(exclusive_maximum)),
        )
        .description(Some(description))
        .into()
}

/// `contact_angle_rad` of a bearing or a stiffness fit: in [0, π/2).
pub(crate) fn contact_angle_schema() -> utoipa::openapi::schema::Schema {
    angle_schema(
        Some(0.0),
        None,
        std::f64::consts::FRAC_PI_2,
        "Contact angle [rad], in [0, π/2).",
    )
}

/// `span_rad` of a defect: in (0, π).
fn defect_span_schema() -> utoipa::openapi::schema::Schema {
    angle_schema(
        None,
        Some(0.0),
        std::f64::consts::PI,
        "Angular span [rad], in (0, π).",
    )
}

/// `space_angle_rad` of a stiffness fit: in (0, π/2).
pub(crate) fn space_angle_schema() -> utoipa::openapi::schema::Schema {
    angle_schema(
        None,
        Some(0.0),
        std::f64::consts::FRAC_PI_2,
        "Space angle θ_s [rad], in (0, π/2) (default π/4).",
    )
}

/// `radial_clearance_m`: null, 0, or in [1e-9, 1e-3] m (see [`crate::engine::model`]).
fn clearance_schema() -> utoipa::openapi::schema::Schema {
    use utoipa::openapi::schema::{ObjectBuilder, OneOfBuilder, Type};
    let number = || {
        ObjectBuilder::new().schema_type(Type::Number).format(Some(
            utoipa::openapi::SchemaFormat::KnownFormat(utoipa::openapi::KnownFormat::Double),
        ))
    };
    OneOfBuilder::new()
        .item(ObjectBuilder::new().schema_type(Type::Null))
        .item(number().enum_values(Some([0.0])))
        .item(
            number()
                .minimum(Some(crate::engine::model::MIN_POSITIVE_CLEARANCE_M))
                .maximum(Some(1e-3)),
        )
        .description(Some(
            "Radial clearance 2·δ0 [m]: 0 (line-to-line) or 1 nm to 1 mm.",
        ))
        .into()
}

/// Bearing overrides (API.md "The model").
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct BearingJson {
    /// Number of balls (3..=64).
    #[schema(minimum = 3, maximum = 64)]
    #[serde(default, deserialize_with = "crate::api::integral::option")]
    pub balls: Option<u32>,
    /// Ball diameter [m].
    #[schema(minimum = 1e-4, maximum = 1.0)]
    pub ball_diameter_m: Option<f64>,
    /// Pitch diameter [m].
    #[schema(minimum = 1e-4, maximum = 10.0)]
    pub pitch_diameter_m: Option<f64>,
    /// Inner raceway diameter [m].
    #[schema(minimum = 1e-4, exclusive_maximum = 10.0)]
    pub inner_race_diameter_m: Option<f64>,
    /// Outer raceway diameter [m].
    #[schema(minimum = 1e-4, maximum = 10.0)]
    pub outer_race_diameter_m: Option<f64>,
    /// Contact angle [rad].
    #[schema(schema_with = contact_angle_schema)]
    pub contact_angle_rad: Option<f64>,
    /// Hertzian contact stiffness [N/m^1.5].
    #[schema(minimum = 1e6, maximum = 1e14)]
    pub contact_stiffness_n_per_m1_5: Option<f64>,
    /// Radial clearance 2·δ0 [m]: 0 (line-to-line) or 1 nm to 1 mm.
    #[schema(schema_with = clearance_schema)]
    pub radial_clearance_m: Option<f64>,
}

/// Rotor overrides.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RotorJson {
    /// Mass carried by the bearing [kg].
    #[schema(minimum = 1e-3, maximum = 1e6)]
    pub mass_kg: Option<f64>,
    /// Load carried by the bearing [N].
    #[schema(minimum = 0.0, maximum = 1e8)]
    pub load_n: Option<f64>,
    /// Bearing damping [N·s/m].
    #[schema(minimum = 0.0, maximum = 1e8)]
    pub damping_n_s_per_m: Option<f64>,
    /// Extra horizontal spring [N/m].
    #[schema(minimum = 0.0, maximum = 1e12)]
    pub extra_horizontal_stiffness_n_per_m: Option<f64>,
    /// The whole rotor's static unbalance m_u·e [kg·m] (MODEL.md E24; default 0).
    #[schema(minimum = 0.0, maximum = 1.0)]
    pub unbalance_kg_m: Option<f64>,
    /// The unbalance's phase at t = 0 [rad], from +x towards +y (default 0).
    #[schema(minimum = -100.0, maximum = 100.0)]
    pub unbalance_phase_rad: Option<f64>,
}

/// A local defect; absent fields take the study's defect.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct DefectJson {
    /// `"outer"` (default), `"inner"` or `"ball"` (MODEL.md E11, E25, E26).
    #[schema(value_type = Option<RaceName>)]
    pub race: Option<String>,
    /// Centre angle [rad] from +x towards +y; for an inner-race defect its angle at t = 0 (it
    /// turns with the shaft); unused for a ball.
    #[schema(minimum = -100.0, maximum = 100.0)]
    pub center_rad: Option<f64>,
    /// Angular span [rad], in (0, π): on the race, or seen from the ball's centre.
    #[schema(schema_with = defect_span_schema)]
    pub span_rad: Option<f64>,
    /// Depth [m].
    #[schema(exclusive_minimum = 0.0, maximum = 0.1)]
    pub depth_m: Option<f64>,
    /// Ball defect: the ball, 0..balls (ball 0 is at θ = 0 at t = 0; default 0).
    #[schema(minimum = 0, maximum = 63)]
    #[serde(default, deserialize_with = "crate::api::integral::option")]
    pub ball: Option<u32>,
    /// Ball defect: spin phase ψ0 at t = 0 [rad] (0 faces the outer race; default 0).
    #[schema(minimum = -100.0, maximum = 100.0)]
    pub spin_phase_rad: Option<f64>,
}

impl DefectJson {
    /// The engine defect (absent fields: the study's defect); `field` is its JSON path.
    fn to_engine(&self, field: &str) -> Result<Defect> {
        let d = Defect::default();
        let race = match self.race.as_deref() {
            None | Some("outer") => Race::Outer,
            Some("inner") => Race::Inner,
            Some("ball") => Race::Ball,
            Some(other) => {
                return Err(EngineError::invalid(
                    format!("{field}.race"),
                    format!("must be one of \"outer\", \"inner\", \"ball\", got {other:?}"),
                ))
            }
        };
        Ok(Defect {
            race,
            center_rad: self.center_rad.unwrap_or(d.center_rad),
            span_rad: self.span_rad.unwrap_or(d.span_rad),
            depth_m: self.depth_m.unwrap_or(d.depth_m),
            ball: self.ball.unwrap_or(d.ball),
            spin_phase_rad: self.spin_phase_rad.unwrap_or(d.spin_phase_rad),
        })
    }

    fn from_engine(d: &Defect) -> DefectJson {
        DefectJson {
            race: Some(d.race.name().into()),
            center_rad: Some(d.center_rad),
            span_rad: Some(d.span_rad),
            depth_m: Some(d.depth_m),
            ball: (d.race == Race::Ball).then_some(d.ball),
            spin_phase_rad: (d.race == Race::Ball).then_some(d.spin_phase_rad),
        }
    }
}

/// The model; omitted parts are the study's 6312 case without defect.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ModelJson {
    /// Geometry overrides.
    pub bearing: Option<BearingJson>,
    /// Rotor overrides.
    pub rotor: Option<RotorJson>,
    /// One defect (the study's form); `null` or absent with no `defects`: healthy. Means the
    /// same as a one-element `defects`; not together with it.
    pub defect: Option<DefectJson>,
    /// Any list of defects (at most 16; MODEL.md §11); their reductions add.
    #[schema(max_items = 16)]
    pub defects: Option<Vec<DefectJson>>,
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
                unbalance_kg_m: r.unbalance_kg_m.unwrap_or(d.unbalance_kg_m),
                unbalance_phase_rad: r.unbalance_phase_rad.unwrap_or(d.unbalance_phase_rad),
            };
        }
        let listed: Vec<(String, &DefectJson)> = match (&self.defect, &self.defects) {
            (Some(_), Some(_)) => {
                return Err(EngineError::invalid(
                    "model.defect",
                    "must not be given together with model.defects (a single defect is a \
                     one-element defects list)",
                ))
            }
            (Some(d), None) => vec![("model.defect".into(), d)],
            (None, Some(list)) => {
                if list.len() > crate::engine::model::MAX_DEFECTS {
                    return Err(EngineError::invalid(
                        "model.defects",
                        format!(
                            "must hold at most {} defects, got {}",
                            crate::engine::model::MAX_DEFECTS,
                            list.len()
                        ),
                    ));
                }
                list.iter()
                    .enumerate()
                    .map(|(i, d)| (format!("model.defects[{i}]"), d))
                    .collect()
            }
            (None, None) => Vec::new(),
        };
        // Each defect is checked under its own wire path before the list is stored as the
        // engine's `defect` (the first) and `defects` (the rest).
        m.bearing.validate("model.bearing")?;
        let mut all = Vec::with_capacity(listed.len());
        for (field, d) in &listed {
            let e = d.to_engine(field)?;
            e.validate(field, m.bearing.balls)?;
            all.push(e);
        }
        let mut it = all.into_iter();
        m.defect = it.next();
        m.defects = it.collect();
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
                unbalance_kg_m: Some(r.unbalance_kg_m),
                unbalance_phase_rad: Some(r.unbalance_phase_rad),
            }),
            // One defect stays the single `defect` (the study's form, as before); several are
            // the `defects` list.
            defect: if m.defects.is_empty() {
                m.defect.as_ref().map(DefectJson::from_engine)
            } else {
                None
            },
            defects: if m.defects.is_empty() {
                None
            } else {
                Some(m.all_defects().map(DefectJson::from_engine).collect())
            },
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
    /// Period ν of the orbit in VC periods (default 1, 1..=16; MODEL.md E30).
    pub period: Option<usize>,
    /// Torus line set: per-base orders (several-base models only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub line_orders: Option<Vec<i64>>,
    /// Torus line set: cut-off [VC] (several-base models only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub line_cutoff_vc: Option<f64>,
    /// Raise K (and N) until the truncation estimate is at most this (1e-10..=1e-1).
    pub truncation_tolerance: Option<f64>,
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
            period: self.period.unwrap_or(d.period),
            line_orders: self.line_orders.clone(),
            line_cutoff_vc: self.line_cutoff_vc,
            truncation_tolerance: self.truncation_tolerance,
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
    /// Newton tolerance.
    #[schema(minimum = 1e-15, maximum = 1e-2)]
    pub tolerance: Option<f64>,
    /// Newton iteration cap.
    #[schema(minimum = 1, maximum = 1000)]
    #[serde(default, deserialize_with = "crate::api::integral::option")]
    pub max_iterations: Option<usize>,
    /// Period ν of the orbit in VC periods (default 1; MODEL.md E30): HB with the fundamental
    /// VC/ν, `harmonics` counting harmonics of VC/ν, and the stability of the period-ν map.
    #[schema(minimum = 1, maximum = 16)]
    #[serde(default, deserialize_with = "crate::api::integral::option")]
    pub period: Option<usize>,
    /// Accuracy by default: raise `harmonics` (K, from the given or default 8 up to 128) and
    /// `samples` with it until the HB truncation estimate is at most this (units of
    /// `length_scale_m`; 1e-10..=1e-1). The answer's `harmonics` is the K used; 422 when K = 128
    /// does not reach it. Absent: K as given (the study's K = 8).
    #[schema(minimum = 1e-10, maximum = 0.1)]
    pub truncation_tolerance: Option<f64>,
    /// Compute Floquet stability.
    pub stability: Option<bool>,
    /// `hb` (default), `rk` or `shooting`.
    #[schema(value_type = Option<MethodName>)]
    pub method: Option<String>,
    /// Newton's starting point (coefficients as in the response); `warm_start: "request"`.
    pub initial_guess: Option<Coefficients>,
    /// Per-request deadline [ms] (server only; default 60 000).
    #[schema(minimum = 1, maximum = 3600000)]
    #[serde(default, deserialize_with = "crate::api::integral::option")]
    pub timeout_ms: Option<u64>,
    /// A model with several base frequencies (MODEL.md E27–E28): the torus line set's
    /// per-base orders `K_i`, one per base in the order of `bases` (each 0..=512), replacing
    /// the defaults (README, "Multi-base models"). A set beyond the limits (6000 lines, 2^20
    /// grid points) is a 422 naming the figure.
    #[schema(schema_with = line_orders_schema)]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub line_orders: Option<Vec<i64>>,
    /// A model with several base frequencies: the line set's frequency cut-off in units of VC.
    #[schema(exclusive_minimum = 0.0, maximum = 256.0)]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub line_cutoff_vc: Option<f64>,
}

/// `line_orders`: null, or one to three integers in `0..=MAX_LINE_ORDER` (the engine's bound;
/// the schema states it so that generated clients and schemathesis keep to it).
fn line_orders_schema() -> utoipa::openapi::schema::Schema {
    use crate::engine::model::MAX_LINE_ORDER;
    use utoipa::openapi::schema::{ArrayBuilder, ObjectBuilder, SchemaType, Type};
    use utoipa::openapi::{KnownFormat, SchemaFormat};
    let item = ObjectBuilder::new()
        .schema_type(Type::Integer)
        .format(Some(SchemaFormat::KnownFormat(KnownFormat::Int64)))
        .minimum(Some(0))
        .maximum(Some(MAX_LINE_ORDER));
    ArrayBuilder::new()
        .schema_type(SchemaType::from_iter([Type::Array, Type::Null]))
        .items(item)
        .min_items(Some(1))
        .max_items(Some(3))
        .description(Some(
            "A model with several base frequencies (MODEL.md E27–E28): the torus line set's \
             per-base orders `K_i`, one per base in the order of `bases` (each 0..=512), \
             replacing the defaults (README, \"Multi-base models\"). A set beyond the limits \
             (6000 lines, 2^20 grid points) is a 422 naming the figure.",
        ))
        .into()
}

impl SolveRequest {
    /// The solver options of the request.
    pub fn solver(&self) -> SolverJson {
        SolverJson {
            harmonics: self.harmonics,
            samples: self.samples,
            tolerance: self.tolerance,
            max_iterations: self.max_iterations,
            period: self.period,
            line_orders: self.line_orders.clone(),
            line_cutoff_vc: self.line_cutoff_vc,
            truncation_tolerance: self.truncation_tolerance,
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
        Method::RkFit => "rk_fit",
    }
}

/// One direction's coefficients: `X(t) = mean + Σ_k (cos[k−1]·cos(kΩt) + sin[k−1]·sin(kΩt))`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Series {
    /// Mean.
    pub mean: f64,
    /// Cosine coefficients, harmonics 1..K.
    #[schema(min_items = 1, max_items = 128)]
    pub cos: Vec<f64>,
    /// Sine coefficients (plus sign), harmonics 1..K.
    #[schema(min_items = 1, max_items = 128)]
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

/// Floquet stability of a periodic answer; for a multi-base (quasi-periodic) answer the largest
/// Lyapunov exponent along its signal (MODEL.md E29).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct StabilityJson {
    /// All multipliers inside the unit circle; for a multi-base answer: `verdict` is `stable`.
    pub stable: bool,
    /// Largest multiplier modulus; for a multi-base answer `exp(λ1·T_VC)`, the growth of a
    /// perturbation per VC period (`T_VC = 1/VC`).
    pub max_floquet_multiplier: f64,
    /// Multipliers `[re, im]` by decreasing modulus (empty for a multi-base answer).
    pub multipliers: Vec<[f64; 2]>,
    /// Multi-base answer: λ1 [1/s], the largest Lyapunov exponent of the variational equations
    /// along the answer's signal (Benettin, renormalised each VC period; the least-squares slope
    /// of the log growth over `lyapunov_periods` VC periods after a warm-up of 50).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lyapunov_per_s: Option<f64>,
    /// Multi-base answer: the spread of λ1 [1/s], `|slope of the first half − slope of the
    /// second half|` of the counted periods.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lyapunov_spread: Option<f64>,
    /// Multi-base answer: VC periods counted.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lyapunov_periods: Option<usize>,
    /// Multi-base answer: `stable` (λ1 < −spread), `unstable` (λ1 > spread) or `unknown`
    /// (|λ1| ≤ spread: not clear of its spread).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub verdict: Option<String>,
}

impl StabilityJson {
    /// The wire form of an engine stability.
    pub fn from_engine(st: &crate::engine::solve::Stability) -> StabilityJson {
        let q = st.lyapunov.as_ref();
        StabilityJson {
            stable: st.stable,
            max_floquet_multiplier: st.max_floquet_multiplier,
            multipliers: st.multipliers.iter().map(|&(a, b)| [a, b]).collect(),
            lyapunov_per_s: q.map(|q| q.lyapunov_per_s),
            lyapunov_spread: q.map(|q| q.spread_per_s),
            lyapunov_periods: q.map(|q| q.periods),
            verdict: q.map(|q| q.verdict.as_str().into()),
        }
    }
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
    /// The fundamental Ω/2π = VC/ν [Hz].
    pub fundamental_hz: f64,
    /// Period ν of the orbit in VC periods (1: VC-periodic); the coefficients are harmonics of
    /// `fundamental_hz`.
    pub period: usize,
    /// The length unit of the coefficients [m] (δ0 for a positive clearance).
    pub length_scale_m: f64,
    /// Harmonics K.
    pub harmonics: usize,
    /// `hb`, `rk` or `shooting`; `rk_fit` for a model with several base frequencies (MODEL.md
    /// E27: unbalance, inner-race or ball defects, several defects): the RK steady state's
    /// line spectrum fitted by least squares on the model's line set, `residual_norm` then
    /// being the fit's RMS residual (units of `length_scale_m`) and `iterations` the VC periods
    /// integrated.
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
    /// The base frequencies of the line spectrum (MODEL.md E27): `VC` alone in the study's
    /// form; `VC`, `1X`; or `FTF`, (`1X`,) `BSF`.
    #[serde(default)]
    pub bases: Vec<BaseJson>,
    /// The mean of X and Y (units of `length_scale_m`).
    #[serde(default)]
    pub mean: MeanJson,
    /// Every line of the solution's harmonic set: `X(t) = mean.x + Σ (x.cos·cos 2πft +
    /// x.sin·sin 2πft)`, t in seconds from the model's t = 0. With one base, `lines[k−1]` is
    /// harmonic k of `coefficients`.
    #[serde(default)]
    pub lines: Vec<LineJson>,
    /// A model with several base frequencies answered by the RK fit (`method: "rk_fit"`): why
    /// the torus HB did not answer (Newton's failure, or its default set beyond the limits).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fallback_reason: Option<String>,
}

/// One base frequency.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct BaseJson {
    /// `VC`, `1X`, `FTF` or `BSF`.
    pub name: String,
    /// [Hz].
    pub hz: f64,
}

/// The mean of the two directions.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct MeanJson {
    /// X.
    pub x: f64,
    /// Y.
    pub y: f64,
}

/// One direction's cos/sin coefficient of a line.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct CosSin {
    /// Of `cos(2πft)`.
    pub cos: f64,
    /// Of `sin(2πft)`.
    pub sin: f64,
}

/// One line `Σ k_i·bases[i]` of a line spectrum.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct LineJson {
    /// Integer coefficients on `bases`.
    pub k: Vec<i64>,
    /// Its frequency [Hz].
    pub frequency_hz: f64,
    /// Its combination (`BPFI`, `BPFI−1X`, `2VC/2BPFO`, `2BSF−FTF`, …).
    pub label: String,
    /// X coefficients.
    pub x: CosSin,
    /// Y coefficients.
    pub y: CosSin,
    /// `√(cos² + sin²)` per direction.
    pub amplitude: MeanJson,
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The JSON strings the values serialize to (the wire names of an enum's variants).
    pub(crate) fn names<T: Serialize>(v: &[T]) -> Vec<String> {
        v.iter()
            .map(|x| {
                serde_json::to_value(x)
                    .unwrap()
                    .as_str()
                    .unwrap()
                    .to_string()
            })
            .collect()
    }

    /// JSON Schema's `integer` includes `64.0`; schemathesis sends it, and it means 64.
    #[test]
    fn integer_fields_accept_an_integral_float_and_refuse_a_fraction() {
        let r: SolveRequest =
            serde_json::from_str(r#"{"harmonics": 64.0, "timeout_ms": 1688.0, "samples": 300}"#)
                .unwrap();
        assert_eq!(
            (r.harmonics, r.timeout_ms, r.samples),
            (Some(64), Some(1688), Some(300))
        );
        let r: SolveRequest = serde_json::from_str(r#"{"harmonics": null}"#).unwrap();
        assert_eq!(r.harmonics, None);
        for bad in [
            r#"{"harmonics": 8.5}"#,
            r#"{"harmonics": -1}"#,
            r#"{"timeout_ms": 1e300}"#,
        ] {
            let e = serde_json::from_str::<SolveRequest>(bad).unwrap_err();
            assert!(e.to_string().contains("non-negative integer"), "{bad}: {e}");
        }
        let b: BearingJson = serde_json::from_str(r#"{"balls": 8.0}"#).unwrap();
        assert_eq!(b.balls, Some(8));
        assert!(serde_json::from_str::<BearingJson>(r#"{"balls": 4294967296}"#).is_err());
    }

    #[test]
    fn the_documented_choices_are_the_accepted_ones() {
        use MethodName::*;
        for m in names(&[Hb, Rk, Shooting]) {
            parse_method("method", Some(&m)).unwrap();
        }
        assert!(parse_method("method", Some("newton")).is_err());
        for r in names(&[RaceName::Outer, RaceName::Inner, RaceName::Ball]) {
            let m = ModelJson {
                defect: Some(DefectJson {
                    race: Some(r),
                    ..Default::default()
                }),
                ..Default::default()
            };
            m.to_engine().unwrap();
        }
    }

    /// MODEL.md §11 on the wire: `defects` lists, `defect` beside it refused, each error naming
    /// its element's path; a one-element list is the study's single defect.
    #[test]
    fn defect_lists_and_unbalance_are_validated_by_path() {
        let parse = |j: &str| serde_json::from_str::<ModelJson>(j).unwrap().to_engine();
        let one = parse(r#"{"defects": [{"race": "outer"}]}"#).unwrap();
        assert_eq!(one, Model::study_defective());
        assert!(one.is_study_form());
        let e = parse(r#"{"defect": {}, "defects": [{}]}"#).unwrap_err();
        assert_eq!(e.field(), Some("model.defect"));
        let e = parse(r#"{"defects": [{}, {}, {"race": "ball", "ball": 9}]}"#).unwrap_err();
        assert_eq!(e.field(), Some("model.defects[2].ball"));
        assert!(e.to_string().contains("must be in 0..8, got 9"), "{e}");
        let e = parse(r#"{"defects": [{"race": "cage"}]}"#).unwrap_err();
        assert_eq!(e.field(), Some("model.defects[0].race"));
        let e = parse(r#"{"defects": [{}, {"span_rad": 0.0}]}"#).unwrap_err();
        assert_eq!(e.field(), Some("model.defects[1].span_rad"));
        let e = parse(r#"{"defects": [{"race": "inner", "depth_m": -1e-5}]}"#).unwrap_err();
        assert_eq!(e.field(), Some("model.defects[0].depth_m"));
        let e = parse(r#"{"rotor": {"unbalance_kg_m": -1e-4}}"#).unwrap_err();
        assert_eq!(e.field(), Some("model.rotor.unbalance_kg_m"));
        let e = parse(r#"{"rotor": {"unbalance_kg_m": 2.0}}"#).unwrap_err();
        assert!(e.to_string().contains("<= 1 kg m"), "{e}");
        let e = parse(&format!(r#"{{"defects": [{}]}}"#, vec!["{}"; 17].join(","))).unwrap_err();
        assert_eq!(e.field(), Some("model.defects"));
        // Several defects and unbalance survive the round trip through the full echo.
        let m = parse(
            r#"{"rotor": {"unbalance_kg_m": 2.6e-4, "unbalance_phase_rad": 0.5},
                "defects": [{"race": "inner", "center_rad": 1.0},
                            {"race": "ball", "ball": 3, "spin_phase_rad": 0.2, "span_rad": 0.26}]}"#,
        )
        .unwrap();
        assert!(!m.is_study_form());
        assert_eq!(m.all_defects().count(), 2);
        assert_eq!(ModelJson::from_engine(&m).to_engine().unwrap(), m);
    }
}
