//! The physical model (MODEL.md §1–§4, §10, §11): bearing geometry, rotor (with its unbalance,
//! E24), local defects on the outer race (E11), the inner race (E25) or a ball (E26), solver
//! options, their validation, and the nondimensional form E12 the solvers use.
//!
//! Every `Default` is the study's 6312 test case (MODEL.md §10). Validation names the field in
//! the API's dotted JSON form and the limit it broke; it never panics.

use super::error::{EngineError, Result};
use std::f64::consts::PI;

/// Largest ball count `Nb` (and so the bound of a ball index).
pub const MAX_BALLS: u32 = 64;

/// Standard gravity used for the study's load `W = M·g/2` (MODEL.md §10).
pub const GRAVITY: f64 = 9.80665;

/// Deep-groove ball bearing geometry and contact law (MODEL.md §1, E9).
#[derive(Debug, Clone, PartialEq)]
pub struct Bearing {
    /// Number of balls `Nb` (3..=64).
    pub balls: u32,
    /// Ball diameter `d` [m].
    pub ball_diameter_m: f64,
    /// Pitch diameter `D` [m].
    pub pitch_diameter_m: f64,
    /// Inner raceway diameter `Di` [m]; with `Do` it gives the cage ratio E1 `Di/(Di+Do)`.
    pub inner_race_diameter_m: Option<f64>,
    /// Outer raceway diameter `Do` [m].
    pub outer_race_diameter_m: Option<f64>,
    /// Contact angle `α` [rad] (0 for a deep-groove bearing).
    pub contact_angle_rad: f64,
    /// Hertzian contact stiffness `K_c` [N/m^1.5] (E9).
    pub contact_stiffness_n_per_m1_5: f64,
    /// Radial clearance `2·δ0` [m].
    pub radial_clearance_m: f64,
}

impl Default for Bearing {
    fn default() -> Self {
        Bearing {
            balls: 8,
            ball_diameter_m: 0.02202,
            pitch_diameter_m: 0.09565,
            inner_race_diameter_m: Some(0.07362),
            outer_race_diameter_m: Some(0.11767),
            contact_angle_rad: 0.0,
            contact_stiffness_n_per_m1_5: 7.26e9,
            radial_clearance_m: 2e-6,
        }
    }
}

/// The rotor as carried by the one modelled bearing (half the rotor, MODEL.md E6).
#[derive(Debug, Clone, PartialEq)]
pub struct Rotor {
    /// Mass carried by the bearing `m` [kg].
    pub mass_kg: f64,
    /// Load carried by the bearing `W` [N], along −y.
    pub load_n: f64,
    /// Bearing damping `c` [N·s/m].
    pub damping_n_s_per_m: f64,
    /// Extra horizontal spring `k_bar` [N/m] (E19; a loading device's guide bar).
    pub extra_horizontal_stiffness_n_per_m: f64,
    /// The whole rotor's static unbalance `U = m_u·e` [kg·m] (E24; shared by the two bearings).
    pub unbalance_kg_m: f64,
    /// Its phase `φ_u` [rad] at t = 0, from +x towards +y.
    pub unbalance_phase_rad: f64,
}

impl Default for Rotor {
    fn default() -> Self {
        Rotor {
            mass_kg: 22.0,
            load_n: 44.0 * GRAVITY / 2.0,
            damping_n_s_per_m: 200.0,
            extra_horizontal_stiffness_n_per_m: 0.0,
            unbalance_kg_m: 0.0,
            unbalance_phase_rad: 0.0,
        }
    }
}

/// Which part carries a defect (MODEL.md §3, §11).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Race {
    /// The fixed outer race (E11).
    Outer,
    /// The inner race, turning with the shaft (E25).
    Inner,
    /// A rolling element (E26).
    Ball,
}

impl Race {
    /// The wire name (`outer`, `inner`, `ball`).
    pub fn name(self) -> &'static str {
        match self {
            Race::Outer => "outer",
            Race::Inner => "inner",
            Race::Ball => "ball",
        }
    }
}

/// A rectangular pit (MODEL.md E11, E25, E26).
#[derive(Debug, Clone, PartialEq)]
pub struct Defect {
    /// The part it is on.
    pub race: Race,
    /// Outer race: the centre angle `φ` [rad], from +x towards +y (3π/2 is the bottom). Inner
    /// race: the centre's angle at t = 0 (`φ_i0`, E25; it turns with the shaft). Unused for a
    /// ball.
    pub center_rad: f64,
    /// Angular span [rad], in (0, π): `Δθ` on a race, `Δψ` seen from the ball's centre.
    pub span_rad: f64,
    /// Depth `δ_d` [m].
    pub depth_m: f64,
    /// Ball defect: the ball's index `j_d` in `0..Nb` (ball 0 is at θ = 0 at t = 0).
    pub ball: u32,
    /// Ball defect: the spin phase `ψ0` [rad] at t = 0 (0 faces the outer race, π the inner).
    pub spin_phase_rad: f64,
}

impl Default for Defect {
    /// The study's defect: bottom of the load zone, span π/64, 100 µm deep.
    fn default() -> Self {
        Defect {
            race: Race::Outer,
            center_rad: 1.5 * PI,
            span_rad: PI / 64.0,
            depth_m: 1e-4,
            ball: 0,
            spin_phase_rad: 0.0,
        }
    }
}

/// Most defects in one model (bounds the cost of a right-hand-side evaluation).
pub const MAX_DEFECTS: usize = 16;
/// Largest static unbalance [kg·m]: far beyond any balancing grade (the study's rotor at ISO
/// G2.5 carries 2.6e-4), and keeps the excitation of a random valid request bounded.
pub const MAX_UNBALANCE_KG_M: f64 = 1.0;

/// Bearing, rotor and defects.
///
/// The model's defects are `defect` followed by `defects`. The single `defect` is the study's
/// form (the d = 1 harmonic balance of §5 handles exactly one outer-race defect on a balanced
/// rotor); `defects` holds any further ones (the wire's `model.defects` list). Use
/// [`Model::all_defects`] to see all of them.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Model {
    /// Geometry and contact.
    pub bearing: Bearing,
    /// Mass, load, damping, unbalance.
    pub rotor: Rotor,
    /// The first defect; `None` with `defects` empty: a healthy bearing.
    pub defect: Option<Defect>,
    /// Further defects (their reductions add, MODEL.md §11).
    pub defects: Vec<Defect>,
}

impl Model {
    /// The study's case with its defect.
    pub fn study_defective() -> Self {
        Model {
            defect: Some(Defect::default()),
            ..Model::default()
        }
    }

    /// Every defect: `defect`, then `defects`.
    pub fn all_defects(&self) -> impl Iterator<Item = &Defect> {
        self.defect.iter().chain(self.defects.iter())
    }

    /// Whether this is the study's form of the model: a balanced rotor with at most one defect,
    /// on the outer race. Then the d = 1 harmonic balance (§5) solves it as it always has.
    pub fn is_study_form(&self) -> bool {
        self.rotor.unbalance_kg_m == 0.0
            && self.defects.is_empty()
            && self.defect.as_ref().is_none_or(|d| d.race == Race::Outer)
    }

    /// Removes every defect (the healthy bearing of the same rotor).
    pub fn clear_defects(&mut self) {
        self.defect = None;
        self.defects.clear();
    }
}

/// Harmonic-balance options (MODEL.md §5 defaults: K = 8, N = 1024, residual ≤ 1e-12).
#[derive(Debug, Clone, PartialEq)]
pub struct SolverOptions {
    /// Number of harmonics `K` (1..=128).
    pub harmonics: usize,
    /// AFT time samples per period `N` (4K+2..=65536).
    pub samples: usize,
    /// Newton stops when the residual norm, relative to `max(1, w)`, is at or below this.
    pub tolerance: f64,
    /// Newton iteration cap (1..=1000).
    pub max_iterations: usize,
    /// The orbit's period in VC periods, `ν` (1..=[`MAX_PERIOD`]; MODEL.md E30): HB runs with
    /// the fundamental `Ω/ν` and `harmonics` counts harmonics of `Ω/ν`. 1 is the VC-periodic
    /// response of E12–E16.
    pub period: usize,
    /// A model with several base frequencies: the torus line set's per-base orders `K_i`
    /// (each 0..=[`MAX_LINE_ORDER`], one per base of E27), replacing the defaults of
    /// torus/set.rs.
    pub line_orders: Option<Vec<i64>>,
    /// A model with several base frequencies: the line set's frequency cut-off in units of VC
    /// (in (0, [`MAX_LINE_CUTOFF_VC`]]), replacing the default.
    pub line_cutoff_vc: Option<f64>,
    /// Accuracy by default: raise `harmonics` (and `samples` with them) until the HB
    /// truncation estimate is at or below this (units of `L`;
    /// [`MIN_TRUNCATION_TOLERANCE`]..=[`MAX_TRUNCATION_TOLERANCE`]); `harmonics` is then the
    /// lowest K tried. `None`: K as given (the study's K = 8 by default). See
    /// [`super::autok`].
    pub truncation_tolerance: Option<f64>,
}

/// Upper bound on a per-base order of the torus line set.
pub const MAX_LINE_ORDER: i64 = 512;
/// Upper bound on the torus line set's cut-off [VC].
pub const MAX_LINE_CUTOFF_VC: f64 = 256.0;

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions {
            harmonics: 8,
            samples: 1024,
            tolerance: 1e-12,
            max_iterations: 50,
            period: 1,
            line_orders: None,
            line_cutoff_vc: None,
            truncation_tolerance: None,
        }
    }
}

/// Lowest shaft speed [rpm]: below it the "periodic" steady state is a quasi-static creep whose
/// period holds ~10^4 contact oscillations (κ ∝ 1/Ω² beyond 10^8), far outside what HB with
/// K ≤ 128 or the integrator's step budget can resolve.
pub const MIN_SPEED_RPM: f64 = 1.0;
/// Highest shaft speed [rpm].
pub const MAX_SPEED_RPM: f64 = 100_000.0;
/// Smallest diameter of a ball, pitch circle or raceway [m] (0.1 mm): far below any rolling
/// bearing, and keeps the kinematics (`D/d`) finite.
pub const MIN_DIAMETER_M: f64 = 1e-4;
/// Smallest positive radial clearance [m] (1 nm; 0 itself is allowed): `δ0` is the length unit
/// of a positive clearance, and below this the nondimensional load `W/(mΩ²δ0)` overflows.
pub const MIN_POSITIVE_CLEARANCE_M: f64 = 1e-9;
/// Smallest contact stiffness [N/m^1.5]: at zero clearance the length unit is `(W/K_c)^{2/3}`,
/// which must stay finite.
pub const MIN_CONTACT_STIFFNESS: f64 = 1e6;
/// Smallest rotor mass [kg] (1 g).
pub const MIN_MASS_KG: f64 = 1e-3;
/// Upper bound on `K`.
pub const MAX_HARMONICS: usize = 128;
/// Upper bound on `N`.
pub const MAX_SAMPLES: usize = 65_536;
/// Upper bound on the period `ν` of a period-ν orbit (in VC periods, E30): the period-doubling
/// cascade's 1, 2, 4, 8, 16 and the small subharmonics; beyond it the attractor
/// characterisation (E31–E32) is the tool.
pub const MAX_PERIOD: usize = 16;
/// Smallest `truncation_tolerance` [units of `L`]: four orders above the Newton residual's
/// effect on the coefficients, and reachable within [`MAX_HARMONICS`] for smooth orbits.
pub const MIN_TRUNCATION_TOLERANCE: f64 = 1e-10;
/// Largest `truncation_tolerance` [units of `L`]: above it the estimate (an amplitude of
/// the dropped harmonics) no longer describes a small correction.
pub const MAX_TRUNCATION_TOLERANCE: f64 = 1e-1;

/// A field's JSON path `prefix.name`, formatted only when an error names it: validation runs
/// on every request, and the success path builds no strings.
#[derive(Clone, Copy)]
struct FieldPath<'a>(&'a str, &'a str);

impl std::fmt::Display for FieldPath<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}.{}", self.0, self.1)
    }
}

impl From<FieldPath<'_>> for String {
    fn from(p: FieldPath<'_>) -> String {
        p.to_string()
    }
}

fn finite(field: impl std::fmt::Display + Copy, v: f64) -> Result<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(EngineError::invalid(
            field.to_string(),
            format!("must be a finite number, got {v}"),
        ))
    }
}

fn positive(field: impl std::fmt::Display + Copy, v: f64) -> Result<f64> {
    finite(field, v)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(EngineError::invalid(
            field.to_string(),
            format!("must be > 0, got {v}"),
        ))
    }
}

fn non_negative(field: impl std::fmt::Display + Copy, v: f64) -> Result<f64> {
    finite(field, v)?;
    if v >= 0.0 {
        Ok(v)
    } else {
        Err(EngineError::invalid(
            field.to_string(),
            format!("must be >= 0, got {v}"),
        ))
    }
}

fn at_least(field: impl std::fmt::Display + Copy, v: f64, min: f64, unit: &str) -> Result<f64> {
    if v >= min {
        Ok(v)
    } else {
        Err(EngineError::invalid(
            field.to_string(),
            format!("must be >= {min} {unit}, got {v}"),
        ))
    }
}

fn at_most(field: impl std::fmt::Display + Copy, v: f64, max: f64, unit: &str) -> Result<f64> {
    if v <= max {
        Ok(v)
    } else {
        Err(EngineError::invalid(
            field.to_string(),
            format!("must be <= {max} {unit}, got {v}"),
        ))
    }
}

impl Bearing {
    /// Checks every field; `prefix` is the JSON path of the bearing object.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        let f = |name: &'static str| FieldPath(prefix, name);
        if !(3..=64).contains(&self.balls) {
            return Err(EngineError::invalid(
                f("balls"),
                format!("must be in 3..=64, got {}", self.balls),
            ));
        }
        let d = positive(f("ball_diameter_m"), self.ball_diameter_m)?;
        at_least(f("ball_diameter_m"), d, MIN_DIAMETER_M, "m")?;
        at_most(f("ball_diameter_m"), d, 1.0, "m")?;
        let pd = positive(f("pitch_diameter_m"), self.pitch_diameter_m)?;
        at_least(f("pitch_diameter_m"), pd, MIN_DIAMETER_M, "m")?;
        at_most(f("pitch_diameter_m"), pd, 10.0, "m")?;
        if pd <= d {
            return Err(EngineError::invalid(
                f("pitch_diameter_m"),
                format!("must exceed ball_diameter_m ({d}), got {pd}"),
            ));
        }
        match (self.inner_race_diameter_m, self.outer_race_diameter_m) {
            (None, None) => {}
            (Some(di), Some(d_o)) => {
                positive(f("inner_race_diameter_m"), di)?;
                at_least(f("inner_race_diameter_m"), di, MIN_DIAMETER_M, "m")?;
                positive(f("outer_race_diameter_m"), d_o)?;
                at_least(f("outer_race_diameter_m"), d_o, MIN_DIAMETER_M, "m")?;
                at_most(f("outer_race_diameter_m"), d_o, 10.0, "m")?;
                if d_o <= di {
                    return Err(EngineError::invalid(
                        f("outer_race_diameter_m"),
                        format!("must exceed inner_race_diameter_m ({di}), got {d_o}"),
                    ));
                }
            }
            (Some(_), None) => {
                return Err(EngineError::invalid(
                    f("outer_race_diameter_m"),
                    "must be given together with inner_race_diameter_m",
                ))
            }
            (None, Some(_)) => {
                return Err(EngineError::invalid(
                    f("inner_race_diameter_m"),
                    "must be given together with outer_race_diameter_m",
                ))
            }
        }
        let a = non_negative(f("contact_angle_rad"), self.contact_angle_rad)?;
        if a >= PI / 2.0 {
            return Err(EngineError::invalid(
                f("contact_angle_rad"),
                format!("must be in [0, pi/2), got {a}"),
            ));
        }
        let kc = positive(
            f("contact_stiffness_n_per_m1_5"),
            self.contact_stiffness_n_per_m1_5,
        )?;
        at_least(
            f("contact_stiffness_n_per_m1_5"),
            kc,
            MIN_CONTACT_STIFFNESS,
            "N/m^1.5",
        )?;
        at_most(f("contact_stiffness_n_per_m1_5"), kc, 1e14, "N/m^1.5")?;
        let cl = non_negative(f("radial_clearance_m"), self.radial_clearance_m)?;
        if cl > 0.0 && cl < MIN_POSITIVE_CLEARANCE_M {
            return Err(EngineError::invalid(
                f("radial_clearance_m"),
                format!("must be 0 or >= {MIN_POSITIVE_CLEARANCE_M} m, got {cl}"),
            ));
        }
        at_most(f("radial_clearance_m"), cl, 1e-3, "m")?;
        Ok(())
    }
}

impl Rotor {
    /// Checks every field; `prefix` is the JSON path of the rotor object.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        let f = |name: &'static str| FieldPath(prefix, name);
        let m = positive(f("mass_kg"), self.mass_kg)?;
        at_least(f("mass_kg"), m, MIN_MASS_KG, "kg")?;
        at_most(f("mass_kg"), m, 1e6, "kg")?;
        let w = non_negative(f("load_n"), self.load_n)?;
        at_most(f("load_n"), w, 1e8, "N")?;
        let c = non_negative(f("damping_n_s_per_m"), self.damping_n_s_per_m)?;
        at_most(f("damping_n_s_per_m"), c, 1e8, "N s/m")?;
        let kb = non_negative(
            f("extra_horizontal_stiffness_n_per_m"),
            self.extra_horizontal_stiffness_n_per_m,
        )?;
        at_most(f("extra_horizontal_stiffness_n_per_m"), kb, 1e12, "N/m")?;
        let u = non_negative(f("unbalance_kg_m"), self.unbalance_kg_m)?;
        at_most(f("unbalance_kg_m"), u, MAX_UNBALANCE_KG_M, "kg m")?;
        let p = finite(f("unbalance_phase_rad"), self.unbalance_phase_rad)?;
        if p.abs() > 100.0 {
            return Err(EngineError::invalid(
                f("unbalance_phase_rad"),
                format!("must be in [-100, 100] rad, got {p}"),
            ));
        }
        Ok(())
    }
}

impl Defect {
    /// Checks every field of a defect on a bearing with `balls` balls; `prefix` is the JSON path
    /// of the defect object.
    ///
    /// The span is in (0, π) on every part: on a race a wider pit would hold several balls of
    /// the study's bearing at once and the rectangular model stops describing a local defect;
    /// on a ball (E26) the windows about ψ = 0 and ψ = π merge at Δψ = π, and the pit would be
    /// in contact all the time.
    pub fn validate(&self, prefix: &str, balls: u32) -> Result<()> {
        let f = |name: &'static str| FieldPath(prefix, name);
        let c = finite(f("center_rad"), self.center_rad)?;
        if c.abs() > 100.0 {
            return Err(EngineError::invalid(
                f("center_rad"),
                format!("must be in [-100, 100] rad, got {c}"),
            ));
        }
        let s = positive(f("span_rad"), self.span_rad)?;
        if s >= PI {
            return Err(EngineError::invalid(
                f("span_rad"),
                format!("must be in (0, pi), got {s}"),
            ));
        }
        let p = finite(f("spin_phase_rad"), self.spin_phase_rad)?;
        if p.abs() > 100.0 {
            return Err(EngineError::invalid(
                f("spin_phase_rad"),
                format!("must be in [-100, 100] rad, got {p}"),
            ));
        }
        // Any race: the index is bounded like the ball count (3..=64) even where it is unused.
        if self.ball >= MAX_BALLS {
            return Err(EngineError::invalid(
                f("ball"),
                format!("must be in 0..{MAX_BALLS}, got {}", self.ball),
            ));
        }
        if self.race == Race::Ball && self.ball >= balls {
            return Err(EngineError::invalid(
                f("ball"),
                format!("must be in 0..{balls}, got {}", self.ball),
            ));
        }
        let d = positive(f("depth_m"), self.depth_m)?;
        at_most(f("depth_m"), d, 0.1, "m")?;
        Ok(())
    }
}

impl Model {
    /// Checks the whole model; field paths start with `model.`.
    pub fn validate(&self) -> Result<()> {
        self.bearing.validate("model.bearing")?;
        self.rotor.validate("model.rotor")?;
        let nb = self.bearing.balls;
        if let Some(d) = &self.defect {
            d.validate("model.defect", nb)?;
        }
        if self.defects.len() + usize::from(self.defect.is_some()) > MAX_DEFECTS {
            return Err(EngineError::invalid(
                "model.defects",
                format!(
                    "must hold at most {MAX_DEFECTS} defects, got {}",
                    self.defects.len() + usize::from(self.defect.is_some())
                ),
            ));
        }
        for (i, d) in self.defects.iter().enumerate() {
            d.validate(&format!("model.defects[{i}]"), nb)?;
        }
        Ok(())
    }

    /// Half the radial clearance `δ0` [m].
    pub fn delta0(&self) -> f64 {
        self.bearing.radial_clearance_m / 2.0
    }
}

impl SolverOptions {
    /// Checks the options; field names are the request's top-level names.
    pub fn validate(&self) -> Result<()> {
        if !(1..=MAX_HARMONICS).contains(&self.harmonics) {
            return Err(EngineError::invalid(
                "harmonics",
                format!("must be in 1..={MAX_HARMONICS}, got {}", self.harmonics),
            ));
        }
        let min_n = 4 * self.harmonics + 2;
        if self.samples < min_n || self.samples > MAX_SAMPLES {
            return Err(EngineError::invalid(
                "samples",
                format!(
                    "must be in {min_n}..={MAX_SAMPLES} (at least 4*harmonics+2), got {}",
                    self.samples
                ),
            ));
        }
        let t = positive("tolerance", self.tolerance)?;
        if !(1e-15..=1e-2).contains(&t) {
            return Err(EngineError::invalid(
                "tolerance",
                format!("must be in [1e-15, 1e-2], got {t}"),
            ));
        }
        if !(1..=1000).contains(&self.max_iterations) {
            return Err(EngineError::invalid(
                "max_iterations",
                format!("must be in 1..=1000, got {}", self.max_iterations),
            ));
        }
        if !(1..=MAX_PERIOD).contains(&self.period) {
            return Err(EngineError::invalid(
                "period",
                format!("must be in 1..={MAX_PERIOD}, got {}", self.period),
            ));
        }
        if let Some(o) = &self.line_orders {
            if o.is_empty() || o.len() > 3 {
                return Err(EngineError::invalid(
                    "line_orders",
                    format!("must hold 1 to 3 orders (one per base), got {}", o.len()),
                ));
            }
            for (i, &k) in o.iter().enumerate() {
                if !(0..=MAX_LINE_ORDER).contains(&k) {
                    return Err(EngineError::invalid(
                        format!("line_orders[{i}]"),
                        format!("must be in 0..={MAX_LINE_ORDER}, got {k}"),
                    ));
                }
            }
        }
        if let Some(c) = self.line_cutoff_vc {
            let c = positive("line_cutoff_vc", c)?;
            at_most("line_cutoff_vc", c, MAX_LINE_CUTOFF_VC, "VC")?;
        }
        if let Some(t) = self.truncation_tolerance {
            if !(MIN_TRUNCATION_TOLERANCE..=MAX_TRUNCATION_TOLERANCE).contains(&t) {
                return Err(EngineError::invalid(
                    "truncation_tolerance",
                    format!(
                        "must be in [{MIN_TRUNCATION_TOLERANCE:e}, {MAX_TRUNCATION_TOLERANCE:e}] (units of the length scale), got {t}"
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// Checks a shaft speed [rpm] for the field `field`: in [`MIN_SPEED_RPM`, `MAX_SPEED_RPM`].
pub fn validate_speed(field: &str, rpm: f64) -> Result<f64> {
    let v = finite(field, rpm)?;
    if (MIN_SPEED_RPM..=MAX_SPEED_RPM).contains(&v) {
        Ok(v)
    } else {
        Err(EngineError::invalid(
            field,
            format!("must be in [{MIN_SPEED_RPM}, {MAX_SPEED_RPM}] rpm, got {v}"),
        ))
    }
}

/// The defect in the solver's nondimensional terms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NdDefect {
    /// Centre angle `φ`, wrapped to [0, 2π).
    pub center: f64,
    /// Span `Δθ`.
    pub span: f64,
    /// Depth `δ_d / L`.
    pub depth: f64,
}

/// The nondimensional system E12 at one speed.
///
/// Lengths are in units of `length_scale_m` (`L`): `L = δ0` when the clearance is positive, as in
/// MODEL.md §4, so coefficients are "displacement / δ0"; at zero clearance (where δ0 cannot
/// scale anything) `L = (W/K_c)^{2/3}`, or 1 µm when the load is zero too. Then
/// `d_j = X cos θ_j + Y sin θ_j − gap`, `gap = δ0/L`, `κ = K_c L^{1/2}/(mΩ²)`,
/// `w = W/(mΩ²L)`, `ζ = c/(mΩ)`, `k̄ = k_bar/(mΩ²)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nondim {
    /// Number of balls.
    pub balls: usize,
    /// `ζ = c/(mΩ)`.
    pub zeta: f64,
    /// `κ = K_c L^{1/2}/(mΩ²)`.
    pub kappa: f64,
    /// `w = W/(mΩ²L)`.
    pub load: f64,
    /// `δ0/L` (1 for a positive clearance).
    pub gap: f64,
    /// `k_bar/(mΩ²)`.
    pub kbar: f64,
    /// The study's single outer-race defect, if any: `Some` only for a model in the study's
    /// form ([`Model::is_study_form`]), the one the d = 1 HB path (contact.rs `Grid`) models.
    pub defect: Option<NdDefect>,
    /// The whole excitation (MODEL.md §11): every defect and the unbalance. When
    /// `excitation.general` the d = 1 HB path does not apply and the time integrator uses it.
    pub excitation: super::excitation::Excitation,
    /// `L` [m].
    pub length_scale_m: f64,
    /// The fundamental `Ω = ω_vc/ν` [rad/s].
    pub omega: f64,
    /// The period `ν` in VC periods (E30): the time variable is `s = (ω_vc/ν)·t`, so over one
    /// period of `s` the balls advance `ν·2π/Nb` and `ζ, κ, w, k̄` carry the factors `ν, ν², ν², ν²`
    /// of [`Nondim::with_period`]. 1 for E12 itself.
    pub period: usize,
}

impl Nondim {
    /// Builds E12's parameters for `model` at `rpm`. The model must be valid.
    pub fn new(model: &Model, rpm: f64) -> Nondim {
        let kin = super::kinematics::Frequencies::new(&model.bearing, rpm);
        let omega = 2.0 * PI * kin.vc_hz;
        let m = model.rotor.mass_kg;
        let kc = model.bearing.contact_stiffness_n_per_m1_5;
        let w = model.rotor.load_n;
        let d0 = model.delta0();
        let l = if d0 > 0.0 {
            d0
        } else if w > 0.0 {
            (w / kc).powf(2.0 / 3.0)
        } else {
            1e-6
        };
        let mo2 = m * omega * omega;
        Nondim {
            balls: model.bearing.balls as usize,
            zeta: model.rotor.damping_n_s_per_m / (m * omega),
            kappa: kc * l.sqrt() / mo2,
            load: w / (mo2 * l),
            gap: d0 / l,
            kbar: model.rotor.extra_horizontal_stiffness_n_per_m / mo2,
            excitation: super::excitation::Excitation::new(model, &kin, l),
            defect: model
                .defect
                .as_ref()
                .filter(|_| model.is_study_form())
                .map(|d| NdDefect {
                    center: d.center_rad.rem_euclid(2.0 * PI),
                    span: d.span_rad,
                    depth: d.depth_m / l,
                }),
            length_scale_m: l,
            omega,
            period: 1,
        }
    }

    /// The same system in the time `s = (ω_vc/ν)·t` of a period-ν orbit (E30): with
    /// `d/ds_ν = ν·d/ds`, E12 becomes `X'' + νζX' + ν²κΣ… + ν²k̄X = 0`, `… = −ν²w`, and the ball
    /// angles `θ_j = 2π(j−1)/Nb + ν·s/Nb`. `self` is taken as it stands (its own period
    /// multiplies: `with_period(2)` of a period-2 system is period 4).
    pub fn with_period(&self, nu: usize) -> Nondim {
        let f = nu as f64;
        Nondim {
            zeta: self.zeta * f,
            kappa: self.kappa * f * f,
            load: self.load * f * f,
            kbar: self.kbar * f * f,
            omega: self.omega / f,
            period: self.period * nu,
            ..*self
        }
    }

    /// The scale residuals are measured against: `max(1, w)`.
    pub fn residual_scale(&self) -> f64 {
        self.load.max(1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_the_study_case() {
        let m = Model::study_defective();
        m.validate().unwrap();
        assert!((m.rotor.load_n - 215.7463).abs() < 1e-4);
        SolverOptions::default().validate().unwrap();
    }

    #[test]
    fn validation_names_field_and_limit() {
        let mut m = Model::default();
        m.bearing.balls = 2;
        let e = m.validate().unwrap_err();
        assert_eq!(e.field(), Some("model.bearing.balls"));
        assert!(e.to_string().contains("3..=64"), "{e}");

        let mut m = Model::default();
        m.bearing.radial_clearance_m = 1e-12;
        let e = m.validate().unwrap_err();
        assert_eq!(e.field(), Some("model.bearing.radial_clearance_m"));
        assert!(e.to_string().contains("0 or >= 0.000000001 m"), "{e}");
        m.bearing.radial_clearance_m = 0.0;
        m.validate().unwrap();
        m.bearing.contact_stiffness_n_per_m1_5 = 5e-324;
        let e = m.validate().unwrap_err();
        assert_eq!(
            e.field(),
            Some("model.bearing.contact_stiffness_n_per_m1_5")
        );

        let mut m = Model::default();
        m.rotor.mass_kg = f64::NAN;
        assert_eq!(
            m.validate().unwrap_err().field(),
            Some("model.rotor.mass_kg")
        );

        let mut m = Model::study_defective();
        m.defect.as_mut().unwrap().span_rad = 4.0;
        let e = m.validate().unwrap_err();
        assert_eq!(e.field(), Some("model.defect.span_rad"));
        assert!(e.to_string().contains("(0, pi)"));

        let o = SolverOptions {
            harmonics: 8,
            samples: 33,
            ..Default::default()
        };
        let e = o.validate().unwrap_err();
        assert_eq!(e.field(), Some("samples"));
        assert!(e.to_string().contains("34..=65536"), "{e}");
        let o = SolverOptions {
            harmonics: 129,
            ..Default::default()
        };
        assert_eq!(o.validate().unwrap_err().field(), Some("harmonics"));
        assert_eq!(
            validate_speed("speed_rpm", -1.0).unwrap_err().field(),
            Some("speed_rpm")
        );
        assert!(validate_speed("speed_rpm", f64::INFINITY).is_err());
        let e = validate_speed("speed_rpm", 0.5).unwrap_err();
        assert!(e.to_string().contains("[1, 100000] rpm"), "{e}");
        assert!(validate_speed("speed_rpm", MIN_SPEED_RPM).is_ok());
        assert!(validate_speed("speed_rpm", MAX_SPEED_RPM).is_ok());
    }

    #[test]
    fn nondimensional_parameters_at_4055() {
        let nd = Nondim::new(&Model::default(), 4055.0);
        // Ω = 8·B·ω_s with B = Di/(Di+Do); API.md quotes 208.08 Hz.
        assert!(
            (nd.omega / (2.0 * PI) - 208.08).abs() < 0.01,
            "{}",
            nd.omega
        );
        // exp(-π ζ) ≈ 0.978 (MODEL.md §6).
        assert!(((-PI * nd.zeta).exp() - 0.978).abs() < 1e-3);
        assert_eq!(nd.gap, 1.0);
    }
}
