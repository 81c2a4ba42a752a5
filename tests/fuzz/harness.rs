//! The bodies of the fuzz targets, shared by the cargo-fuzz binaries (`fuzz_targets/*.rs`) and
//! the corpus replay test (`tests/fuzz_replay.rs`), so CI checks every committed input through
//! exactly the code the fuzzer ran. Each function takes the raw input and panics (the fuzzer's
//! finding) when an invariant breaks:
//!
//! - [`request`]: a request body through the REST layer's decoder ([`rest::decode_json`]) and
//!   the validation every operation runs before any engine work (the service layer's
//!   `*_spec` functions, the solve cache's lookup, the `timeout_ms` check); the cheap
//!   operations (frequencies, both fits, a signal's spectrum) run whole. Ok, or an error that
//!   maps to a 4xx with a message, naming a real field when it is a field's fault; a decoded
//!   request re-encodes to itself.
//! - [`engine`]: an [`arbitrary`] model, options and operation through the service layer
//!   (solve with or without stability or a caller's guess, shooting, brute-force RK, line
//!   spectrum, compare, simulate, a short sweep). Ok or an error; a converged answer is finite.
//!   Each run is kept short by the caps below ([`caps`]).
//! - [`csv`]: text through `api::csv::read_columns` and what the CLI does after it (the
//!   stiffness fit, the damping fit, a signal's spectrum).

#![allow(dead_code)]

use arbitrary::{Arbitrary, Unstructured};
use bearing::api::attractor::{AttractorRequest, BifurcationRequest};
use bearing::api::csv::read_columns;
use bearing::api::ops::{
    CompareRequest, DampingFitRequest, LoadPointJson, NamedModelJson, ResonanceRequest, SignalJson,
    SimulateRequest, SpectrumRequest, StiffnessFitRequest, SweepRequest,
};
use bearing::api::{
    BearingJson, Coefficients, DefectJson, ModelJson, RotorJson, Series, SolveRequest,
    SolveResponse,
};
use bearing::engine::EngineError;
use bearing::server::convert::FrequenciesRequest;
use bearing::server::rest::decode_json;
use bearing::server::{ops as server_ops, ServerError};
use bearing::service::cache::{CacheConfig, SolveCache};
use bearing::service::{self, attractor as attractor_service, ops as service_ops};
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::fmt::Debug;
use std::sync::atomic::AtomicBool;
use std::sync::OnceLock;

// ------------------------------------------------------------------------------- requests

/// The request types, selected by the first input byte ([`request_kind`]).
pub const REQUEST_KINDS: [&str; 11] = [
    "solve",
    "sweep",
    "spectrum",
    "compare",
    "resonance",
    "simulate",
    "stiffness_fit",
    "damping_fit",
    "frequencies",
    "attractor",
    "bifurcation",
];

/// The request type of a first byte: `byte % 9` as before the attractor operations came (so
/// the committed corpora keep their meaning), except the bytes 250..=255, which no committed
/// input starts with: even ones select `attractor`, odd ones `bifurcation`.
pub fn request_kind(sel: u8) -> usize {
    if sel >= 250 {
        9 + usize::from(sel % 2)
    } else {
        usize::from(sel) % 9
    }
}

/// Every field name a request has (the segments of a valid error path).
pub const FIELDS: &[&str] = &[
    "model",
    "bearing",
    "rotor",
    "defect",
    "balls",
    "ball_diameter_m",
    "pitch_diameter_m",
    "inner_race_diameter_m",
    "outer_race_diameter_m",
    "contact_angle_rad",
    "contact_stiffness_n_per_m1_5",
    "radial_clearance_m",
    "mass_kg",
    "load_n",
    "damping_n_s_per_m",
    "extra_horizontal_stiffness_n_per_m",
    "race",
    "center_rad",
    "span_rad",
    "depth_m",
    "defects",
    "unbalance_kg_m",
    "unbalance_phase_rad",
    "ball",
    "spin_phase_rad",
    "speed_rpm",
    "harmonics",
    "samples",
    "tolerance",
    "max_iterations",
    "stability",
    "method",
    "initial_guess",
    "x",
    "y",
    "mean",
    "cos",
    "sin",
    "timeout_ms",
    "from_rpm",
    "to_rpm",
    "step_rpm",
    "direction",
    "signal",
    "sample_rate_hz",
    "window",
    "duration_s",
    "start",
    "measurements",
    "displacement_m",
    "rotor_weight_n",
    "space_angle_rad",
    "fit_clearance",
    "balls_in_contact",
    "time_s",
    "options",
    "multistart",
    "count",
    "size",
    "seed",
    "transient_periods_min",
    "transient_periods_max",
    "window_periods",
    "max_period",
    "lyapunov",
    "lyapunov_warmup_periods",
    "rtol",
    "max_points_per_speed",
    "models",
    "name",
    "max_lines",
    "floor",
    "ratio",
    "period",
    "lines",
    "line_orders",
    "line_cutoff_vc",
    "truncation_tolerance",
];

/// A dotted error path (`model.bearing.balls`, `measurements[3].load_n`) whose every segment is
/// a request field.
fn is_field_path(path: &str) -> bool {
    !path.is_empty()
        && path.split('.').all(|seg| {
            let name = seg.split('[').next().unwrap_or("");
            let indices_ok = seg[name.len()..].split_terminator(']').all(|ix| {
                ix.strip_prefix('[')
                    .is_some_and(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()))
            });
            FIELDS.contains(&name) && indices_ok
        })
}

/// The error contract: a 4xx with a message; an engine validation error names a real field.
/// `numerical_ok`: the operation ran an engine computation that may fail on valid input (422).
fn check_error(e: &ServerError, numerical_ok: bool, input: &dyn Debug) {
    let status = e.http_status().as_u16();
    assert!(
        (400..500).contains(&status),
        "status {status} for {e:?} on {input:?}"
    );
    assert!(!e.to_string().trim().is_empty(), "empty message: {e:?}");
    match e {
        ServerError::Engine(EngineError::InvalidInput { field, message }) => {
            assert!(
                is_field_path(field),
                "invalid-input error names no request field: {field:?} ({message}) on {input:?}"
            );
            assert!(!message.trim().is_empty());
        }
        ServerError::Engine(EngineError::Numerical(m)) => {
            assert!(
                numerical_ok,
                "numerical failure in validation: {m} on {input:?}"
            );
        }
        ServerError::BadRequest { field, message } => {
            assert!(!message.trim().is_empty());
            if let Some(f) = field {
                assert!(!f.is_empty());
            }
        }
        other => panic!("unexpected error kind {other:?} on {input:?}"),
    }
}

/// Decodes as the REST extractor does; a decoded request re-encodes to itself.
fn decode<T: DeserializeOwned + Serialize + PartialEq + Debug>(
    body: &[u8],
) -> Result<T, ServerError> {
    let req: T = decode_json(body)?;
    let again = serde_json::to_vec(&req).expect("a decoded request serializes");
    let back: T = decode_json(&again)
        .unwrap_or_else(|e| panic!("re-encoded request does not decode: {e}: {req:?}"));
    assert_eq!(back, req, "decode(encode(request)) != request");
    Ok(req)
}

fn cache() -> &'static SolveCache {
    static CACHE: OnceLock<SolveCache> = OnceLock::new();
    CACHE.get_or_init(|| {
        SolveCache::new(CacheConfig {
            enabled: false,
            ..CacheConfig::default()
        })
    })
}

fn finite(what: &str, v: f64, input: &dyn Debug) {
    assert!(v.is_finite(), "{what} = {v} on {input:?}");
}

/// One request body of kind `kind` (an index into [`REQUEST_KINDS`]) through decoding and
/// validation: `Ok(true)` valid, `Ok(false)` refused with a clear error.
pub fn check_request(kind: usize, body: &[u8]) -> bool {
    let r: Result<(), ServerError> = (|| {
        match kind % REQUEST_KINDS.len() {
            0 => {
                let req: SolveRequest = decode(body)?;
                server_ops::request_timeout(req.timeout_ms)?;
                cache().lookup(&req)?;
            }
            1 => {
                let req: SweepRequest = decode(body)?;
                server_ops::request_timeout(req.timeout_ms)?;
                let spec = service_ops::sweep_spec(&req)?;
                assert!(spec.grid().len() <= 20_002, "{req:?}");
            }
            2 => {
                let req: SpectrumRequest = decode(body)?;
                server_ops::request_timeout(req.timeout_ms)?;
                service_ops::validate_spectrum(&req)?;
                if req.signal.is_some() {
                    let s = service_ops::spectrum(&req)?;
                    for v in s.x.iter().chain(&s.y).chain(&s.frequency_hz) {
                        finite("spectrum value", *v, &req);
                    }
                }
            }
            3 => {
                let req: CompareRequest = decode(body)?;
                server_ops::request_timeout(req.timeout_ms)?;
                service_ops::validate_compare(&req)?;
            }
            4 => {
                let req: ResonanceRequest = decode(body)?;
                server_ops::request_timeout(req.timeout_ms)?;
                service_ops::validate_resonance(&req)?;
            }
            5 => {
                let req: SimulateRequest = decode(body)?;
                server_ops::request_timeout(req.timeout_ms)?;
                service_ops::validate_simulate(&req)?;
            }
            6 => {
                let req: StiffnessFitRequest = decode(body)?;
                check_stiffness_fit(&req)?;
            }
            7 => {
                let req: DampingFitRequest = decode(body)?;
                check_damping_fit(&req)?;
            }
            9 => {
                let req: AttractorRequest = decode(body)?;
                server_ops::request_timeout(req.timeout_ms)?;
                attractor_service::validate_attractor(&req)?;
            }
            10 => {
                let req: BifurcationRequest = decode(body)?;
                server_ops::request_timeout(req.timeout_ms)?;
                let spec = attractor_service::bifurcation_spec(&req)?;
                assert!(spec.grid().len() <= 2_002, "{req:?}");
            }
            _ => {
                let req: FrequenciesRequest = decode(body)?;
                let f = server_ops::frequencies(&req)?;
                for v in [f.shaft_hz, f.cage_hz, f.vc_hz, f.bpfi_hz, f.bsf_hz] {
                    finite("frequency", v, &req);
                }
            }
        }
        Ok(())
    })();
    match r {
        Ok(()) => true,
        Err(e) => {
            // Fits and signal spectra run whole and may fail numerically on valid input.
            check_error(
                &e,
                matches!(kind % 9, 2 | 6 | 7),
                &String::from_utf8_lossy(body),
            );
            false
        }
    }
}

fn check_stiffness_fit(req: &StiffnessFitRequest) -> Result<(), ServerError> {
    let f = service_ops::fit_stiffness(req)?;
    finite("K_c", f.contact_stiffness_n_per_m1_5, req);
    finite("rms residual", f.rms_residual_n, req);
    finite("clearance", f.radial_clearance_m, req);
    assert_eq!(f.residuals.len(), req.measurements.len());
    Ok(())
}

fn check_damping_fit(req: &DampingFitRequest) -> Result<(), ServerError> {
    let f = service_ops::fit_damping(req)?;
    finite("c", f.damping_n_s_per_m, req);
    finite("decay rate", f.decay_rate_per_s, req);
    finite("damped frequency", f.damped_frequency_hz, req);
    assert!(f.peaks >= 3, "{f:?}");
    Ok(())
}

/// Target `request`: byte 0 selects the request type, the rest is the body.
pub fn request(data: &[u8]) {
    if let Some((&sel, body)) = data.split_first() {
        check_request(request_kind(sel), body);
    }
}

// --------------------------------------------------------------------------------- engine

/// The caps that keep one engine execution short (well under 100 ms for HB on this machine's
/// release build; the integrators are sampled rarely, on tame models and short spans).
pub mod caps {
    /// Harmonics K: 1..=8 (the production default is 8).
    pub const MAX_HARMONICS: usize = 8;
    /// AFT samples N: 4K+2..=256 (production default 1024; the limit 65536 is only slower).
    pub const MAX_SAMPLES: usize = 256;
    /// Newton iteration cap: 1..=60 (default 50).
    pub const MAX_ITERATIONS: usize = 60;
    /// Sweep steps: at most 3 (2 to 4 points), each at most 500 rpm.
    pub const MAX_SWEEP_STEPS: f64 = 3.0;
    /// Simulate: at most 4 fundamental periods, at most 2000 output samples.
    pub const MAX_SIMULATE_PERIODS: f64 = 4.0;
    /// Output samples of a simulation.
    pub const MAX_SIMULATE_SAMPLES: f64 = 2000.0;
    /// The integrators (shooting, brute-force RK, simulate, stability, sweeps) run only when
    /// the nondimensional stiffness κ·Nb is at most this (the explicit integrator's steps per
    /// period grow like its square root) and the damping ζ at least `MIN_ZETA_RK` (brute force
    /// needs ~ln(1e9)/(πζ) periods).
    pub const MAX_KAPPA_RK: f64 = 50.0;
    /// See [`MAX_KAPPA_RK`].
    pub const MIN_ZETA_RK: f64 = 0.05;
}

/// A physical value from 16 bits: mostly log-uniform in `[lo, hi]`, sometimes a special value
/// (the default, zero, just outside the range, negative, non-finite).
#[derive(Debug, Clone, Copy, Arbitrary)]
pub struct Knob(pub u16);

impl Knob {
    /// `None` means "use the default".
    fn value(self, lo: f64, hi: f64) -> Option<f64> {
        let v = self.0;
        Some(match v {
            0xFFF0..=0xFFF7 => return None,
            0xFFF8 => 0.0,
            0xFFF9 => lo * 0.5,
            0xFFFA => hi * 2.0,
            0xFFFB => -lo,
            0xFFFC => f64::NAN,
            0xFFFD => f64::INFINITY,
            0xFFFE => lo,
            0xFFFF => hi,
            _ => {
                let t = f64::from(v) / f64::from(0xFFEFu16);
                if lo > 0.0 {
                    lo * (hi / lo).powf(t)
                } else {
                    lo + (hi - lo) * t
                }
            }
        })
    }

    /// Like [`Knob::value`] but zero for the codes below 0x1000 (a common physical value).
    fn value_or_zero(self, lo: f64, hi: f64) -> Option<f64> {
        if self.0 < 0x1000 {
            Some(0.0)
        } else {
            self.value(lo, hi)
        }
    }
}

/// What to run.
#[derive(Debug, Clone, Copy, Arbitrary)]
pub enum Op {
    /// HB solve.
    Solve,
    /// HB solve from the caller's guess.
    SolveGuess,
    /// HB solve with Floquet stability.
    SolveStability,
    /// Line spectrum (an HB solve).
    Spectrum,
    /// Healthy vs defective (two HB solves).
    Compare,
    /// Shooting.
    Shooting,
    /// Brute-force RK.
    Rk,
    /// A short RK time series.
    Simulate,
    /// A sweep of 2 to 4 points.
    Sweep,
}

/// The engine target's input.
#[derive(Debug, Clone, Arbitrary)]
pub struct EngineInput {
    /// The operation (the integrators only on tame models, see [`caps`]).
    pub op: Op,
    /// Bearing overrides; `None` keeps the study's bearing.
    pub bearing: Option<BearingKnobs>,
    /// Rotor overrides.
    pub rotor: Option<RotorKnobs>,
    /// A defect.
    pub defect: Option<DefectKnobs>,
    /// Speed, 1..100000 rpm.
    pub speed: Knob,
    /// Harmonics (mod the cap, 0 means the default).
    pub harmonics: u8,
    /// Samples above 4K+2 (mod the cap; 0 means the default, 1 means one too few).
    pub samples: u16,
    /// Tolerance, 1e-14..1e-3.
    pub tolerance: Knob,
    /// Iteration cap (mod the cap; 0 means the default).
    pub max_iterations: u8,
    /// A guess for [`Op::SolveGuess`]: its coefficients (−3..3, per knob).
    pub guess: Vec<Knob>,
    /// Sweep: step and direction; simulate: duration and start.
    pub extra: Knob,
    /// Sweep direction / simulate start.
    pub flag: u8,
    /// Beyond the study (MODEL.md §11): unbalance and a list of further defects. Last, so the
    /// older corpora decode their earlier fields as before (and this as `None`).
    pub excitation: Option<ExcitationKnobs>,
}

/// Unbalance and further defects (inner race, ball, outer).
#[derive(Debug, Clone, Arbitrary)]
pub struct ExcitationKnobs {
    unbalance: Knob,
    phase: Knob,
    /// Bit 0: also keep `defect` beside `defects` (a 400 naming `model.defect`). The torus
    /// line set ([`EngineInput::line_set`]): bit 1 names `line_orders` (two orders, three with
    /// bit 5, each `1 + (bits 2..=4)`; bit 7 makes the first 600, beyond the limit), bit 6 names
    /// `line_cutoff_vc` (`2 + 3·(bits 2..=4)` VC; with bit 7, −1).
    mode: u8,
    defects: Vec<ExtraDefectKnobs>,
}

/// One further defect.
#[derive(Debug, Clone, Copy, Arbitrary)]
pub struct ExtraDefectKnobs {
    /// 0: outer, 1: inner, 2: ball, 3: an unknown race.
    race: u8,
    center: Knob,
    span: Knob,
    depth: Knob,
    /// A ball index, out of range at times.
    ball: u8,
    spin: Knob,
}

/// Bearing knobs.
#[derive(Debug, Clone, Copy, Arbitrary)]
pub struct BearingKnobs {
    balls: u8,
    ball_diameter: Knob,
    pitch_ratio: Knob,
    races: Option<(Knob, Knob)>,
    contact_angle: Knob,
    stiffness: Knob,
    clearance: Knob,
}

/// Rotor knobs.
#[derive(Debug, Clone, Copy, Arbitrary)]
pub struct RotorKnobs {
    mass: Knob,
    load: Knob,
    damping: Knob,
    extra_stiffness: Knob,
}

/// Defect knobs.
#[derive(Debug, Clone, Copy, Arbitrary)]
pub struct DefectKnobs {
    center: Knob,
    span: Knob,
    depth: Knob,
}

impl EngineInput {
    /// The wire model.
    pub fn model(&self) -> ModelJson {
        let bearing = self.bearing.map(|b| {
            let d = b.ball_diameter.value(1e-3, 0.2);
            let ratio = b.pitch_ratio.value(1.05, 12.0);
            let pitch = match (d, ratio) {
                (Some(d), Some(r)) => Some(d * r),
                (None, Some(r)) => Some(0.02202 * r),
                _ => None,
            };
            let (di, d_o) = match (b.races, pitch) {
                (Some((a, c)), Some(p)) => {
                    let dd = d.unwrap_or(0.02202);
                    (
                        a.value(0.2, 1.5).map(|f| p - dd * f),
                        c.value(0.2, 1.5).map(|f| p + dd * f),
                    )
                }
                _ => (None, None),
            };
            BearingJson {
                balls: Some(match b.balls {
                    0 => 8,
                    250..=255 => u32::from(b.balls) % 4 + 1, // 1..=4: 3 and 4 valid, 1, 2 not
                    v => 3 + u32::from(v) % 62,
                }),
                ball_diameter_m: d,
                pitch_diameter_m: pitch,
                inner_race_diameter_m: di,
                outer_race_diameter_m: d_o,
                contact_angle_rad: b.contact_angle.value_or_zero(1e-3, 1.5),
                contact_stiffness_n_per_m1_5: b.stiffness.value(1e7, 1e13),
                radial_clearance_m: b.clearance.value_or_zero(1e-8, 1e-3),
            }
        });
        let mut rotor = self.rotor.map(|r| RotorJson {
            mass_kg: r.mass.value(0.1, 1e4),
            load_n: r.load.value_or_zero(1e-2, 1e6),
            damping_n_s_per_m: r.damping.value_or_zero(1e-1, 1e6),
            extra_horizontal_stiffness_n_per_m: r.extra_stiffness.value_or_zero(1e3, 1e10),
            unbalance_kg_m: None,
            unbalance_phase_rad: None,
        });
        let mut defect = self.defect.map(|d| DefectJson {
            race: None,
            center_rad: d.center.value(-7.0, 7.0),
            span_rad: d.span.value(1e-4, 3.1),
            depth_m: d.depth.value(1e-8, 1e-2),
            ..DefectJson::default()
        });
        let mut defects = None;
        if let Some(ex) = &self.excitation {
            let r = rotor.get_or_insert_with(RotorJson::default);
            r.unbalance_kg_m = ex.unbalance.value_or_zero(1e-6, 1.0);
            r.unbalance_phase_rad = ex.phase.value(-7.0, 7.0);
            if !ex.defects.is_empty() {
                let mut list: Vec<DefectJson> = defect.iter().cloned().collect();
                list.extend(ex.defects.iter().take(20).map(|d| DefectJson {
                    race: Some(["outer", "inner", "ball", "cage"][usize::from(d.race % 4)].into()),
                    center_rad: d.center.value(-7.0, 7.0),
                    span_rad: d.span.value(1e-4, 3.1),
                    depth_m: d.depth.value(1e-8, 1e-2),
                    ball: Some(u32::from(d.ball % 70)),
                    spin_phase_rad: d.spin.value(-7.0, 7.0),
                }));
                if ex.mode & 1 == 0 {
                    defect = None;
                }
                defects = Some(list);
            }
        }
        ModelJson {
            bearing,
            rotor,
            defect,
            defects,
        }
    }

    /// The torus line set options of `excitation.mode` (documented there): small sets, so that
    /// a several-base solve stays short, and the out-of-range values the validation must name.
    fn line_set(&self) -> (Option<Vec<i64>>, Option<f64>) {
        let Some(ex) = &self.excitation else {
            return (None, None);
        };
        let m = ex.mode;
        let order = 1 + i64::from((m >> 2) & 7);
        let orders = (m & 2 != 0).then(|| {
            let mut o = vec![order; 2 + usize::from((m >> 5) & 1)];
            if m & 0x80 != 0 {
                o[0] = 600;
            }
            o
        });
        let cutoff = (m & 0x40 != 0).then(|| {
            if m & 0x80 != 0 {
                -1.0
            } else {
                2.0 + 3.0 * f64::from((m >> 2) & 7)
            }
        });
        (orders, cutoff)
    }

    fn harmonics(&self) -> Option<usize> {
        (self.harmonics != 0).then(|| 1 + usize::from(self.harmonics) % caps::MAX_HARMONICS)
    }

    fn samples(&self) -> Option<usize> {
        let k = self.harmonics().unwrap_or(8);
        let min = 4 * k + 2;
        match self.samples {
            0 if k == 8 => Some(256),
            0 => None,
            1 => Some(min - 1),
            v => Some(min + usize::from(v) % (caps::MAX_SAMPLES - min + 1)),
        }
    }

    fn max_iterations(&self) -> Option<usize> {
        (self.max_iterations != 0)
            .then(|| 1 + usize::from(self.max_iterations) % caps::MAX_ITERATIONS)
    }

    /// The solve request of the HB-based operations.
    pub fn solve_request(&self) -> SolveRequest {
        let method = match self.op {
            Op::Shooting => Some("shooting".to_string()),
            Op::Rk => Some("rk".to_string()),
            _ => None,
        };
        let initial_guess = matches!(self.op, Op::SolveGuess).then(|| {
            let mut it = self.guess.iter().map(|g| g.value(-3.0, 3.0).unwrap_or(0.0));
            let mut next = || it.next().unwrap_or(0.0);
            // The guess's own K may differ from the request's (it is resized), at most 8.
            let kg = 1 + self.guess.len() % 8;
            let mut series = || Series {
                mean: next(),
                cos: (0..kg).map(|_| next()).collect(),
                sin: (0..kg).map(|_| next()).collect(),
            };
            let x = series();
            let y = series();
            Coefficients { x, y }
        });
        SolveRequest {
            model: Some(self.model()),
            speed_rpm: self.speed.value(1.0, 1e5),
            harmonics: self.harmonics(),
            samples: self.samples(),
            tolerance: self.tolerance.value(1e-14, 1e-3),
            max_iterations: self.max_iterations(),
            stability: matches!(self.op, Op::SolveStability).then_some(true),
            method,
            initial_guess,
            timeout_ms: None,
            period: None,
            line_orders: self.line_set().0,
            line_cutoff_vc: self.line_set().1,
            truncation_tolerance: None,
        }
    }
}

/// A solve response's invariants: a converged answer is finite; the shapes are right.
fn check_solve_response(r: &SolveResponse, req: &dyn Debug) {
    let k = r.harmonics;
    for s in [&r.coefficients.x, &r.coefficients.y] {
        assert_eq!(s.cos.len(), k, "{req:?}");
        assert_eq!(s.sin.len(), k, "{req:?}");
    }
    finite("length scale", r.length_scale_m, req);
    assert!(r.length_scale_m > 0.0, "{req:?}");
    finite("fundamental", r.fundamental_hz, req);
    if r.converged {
        finite("residual", r.residual_norm, req);
        for s in [&r.coefficients.x, &r.coefficients.y] {
            for v in std::iter::once(&s.mean).chain(&s.cos).chain(&s.sin) {
                finite("coefficient of a converged solution", *v, req);
            }
        }
        if let Some(t) = r.truncation_estimate {
            finite("truncation estimate", t, req);
        }
        if let Some(st) = &r.stability {
            finite("max Floquet multiplier", st.max_floquet_multiplier, req);
            for m in &st.multipliers {
                finite("multiplier", m[0], req);
                finite("multiplier", m[1], req);
            }
        }
    } else {
        assert_ne!(r.termination, "converged", "{req:?}");
    }
}

/// Whether the model is tame enough for the explicit integrator (see [`caps::MAX_KAPPA_RK`]).
fn integrable(req: &SolveRequest) -> bool {
    let Ok(spec) = service::solve_spec(req) else {
        return true; // refused before any integration
    };
    let nd = bearing::engine::model::Nondim::new(&spec.model, spec.speed_rpm);
    nd.kappa * nd.balls as f64 <= caps::MAX_KAPPA_RK && nd.zeta >= caps::MIN_ZETA_RK
}

/// Whether the request's model is beyond the study's form (unbalance, inner-race or ball
/// defects, several defects): its solve goes through the torus HB or the RK line fit, either of
/// which may fail on valid input (a 422).
fn beyond_study(req: &SolveRequest) -> bool {
    service::solve_spec(req).is_ok_and(|s| !s.model.is_study_form())
}

fn engine_error(e: EngineError, numerical_ok: bool, input: &dyn Debug) {
    match &e {
        EngineError::Cancelled => panic!("cancelled without a flag: {input:?}"),
        EngineError::Numerical(_) if numerical_ok => {}
        _ => check_error(&ServerError::Engine(e), numerical_ok, input),
    }
}

/// Runs one engine input; what ran (for the replay test's census).
pub fn run_engine(input: &EngineInput) -> &'static str {
    let req = input.solve_request();
    // A model beyond the study's form is solved by the integrator (the RK line fit) too.
    let uses_integrator = matches!(
        input.op,
        Op::Shooting | Op::Rk | Op::Simulate | Op::Sweep | Op::SolveStability
    ) || beyond_study(&req);
    if uses_integrator && !integrable(&req) {
        return "skipped";
    }
    match input.op {
        Op::Solve | Op::SolveGuess | Op::SolveStability | Op::Shooting | Op::Rk => {
            match service::solve(&req) {
                Ok(r) => check_solve_response(&r, &req),
                Err(e) => engine_error(
                    e,
                    matches!(input.op, Op::Shooting | Op::Rk) || beyond_study(&req),
                    &req,
                ),
            }
            "solve"
        }
        Op::Spectrum => {
            let sreq = SpectrumRequest {
                model: req.model.clone(),
                speed_rpm: req.speed_rpm,
                harmonics: req.harmonics,
                samples: req.samples,
                ..Default::default()
            };
            match service_ops::spectrum(&sreq) {
                Ok(s) => {
                    for v in s.x.iter().chain(&s.y) {
                        finite("line amplitude", *v, &sreq);
                    }
                    for p in &s.peaks {
                        finite("peak", p.amplitude, &sreq);
                        finite("peak frequency", p.frequency_hz, &sreq);
                    }
                }
                // Non-convergence is a 422 here.
                Err(e) => engine_error(e, true, &sreq),
            }
            "spectrum"
        }
        Op::Compare => {
            let creq = CompareRequest {
                model: req.model.clone(),
                speed_rpm: req.speed_rpm,
                harmonics: req.harmonics,
                samples: req.samples,
                ..Default::default()
            };
            match service_ops::compare(&creq) {
                Ok(c) => {
                    if c.converged {
                        for d in [&c.x, &c.y] {
                            for h in &d.harmonics {
                                finite("healthy amplitude", h.healthy_m, &creq);
                                finite("defective amplitude", h.defective_m, &creq);
                            }
                        }
                    }
                }
                Err(e) => engine_error(e, beyond_study(&req), &creq),
            }
            // The general form: the request's model against the healthy study case; every
            // reported amplitude and ratio finite, every telling line at or above the floor.
            let general = CompareRequest {
                models: Some(vec![
                    NamedModelJson {
                        name: "fuzzed".into(),
                        model: req.model.clone(),
                    },
                    NamedModelJson {
                        name: "healthy".into(),
                        model: None,
                    },
                ]),
                speed_rpm: req.speed_rpm,
                harmonics: req.harmonics,
                samples: req.samples,
                ..Default::default()
            };
            match service_ops::compare(&general) {
                Ok(c) => {
                    for m in &c.models {
                        for l in &m.lines {
                            finite("line amplitude", l.amplitude.x + l.amplitude.y, &general);
                        }
                        for t in &m.telling {
                            finite("telling amplitude", t.amplitude, &general);
                            assert!(t.amplitude >= c.floor, "{t:?} {general:?}");
                            if let Some(q) = t.ratio {
                                assert!(q >= c.ratio, "{t:?} {general:?}");
                            }
                        }
                    }
                }
                Err(e) => engine_error(e, beyond_study(&req), &general),
            }
            "compare"
        }
        Op::Simulate => {
            let rpm = req.speed_rpm.unwrap_or(4055.0);
            let model = req.model.clone();
            // The fundamental is about rpm/60·Nb·0.4 Hz; keep to a few periods.
            let f0 = service::frequencies(model.as_ref(), Some(rpm))
                .map(|f| f.vc_hz)
                .unwrap_or(200.0)
                .max(1e-3);
            let periods = input
                .extra
                .value(0.05, caps::MAX_SIMULATE_PERIODS)
                .unwrap_or(1.0);
            let duration = periods / f0;
            let fs = (caps::MAX_SIMULATE_SAMPLES / duration).min(16384.0);
            let sreq = SimulateRequest {
                model,
                speed_rpm: req.speed_rpm,
                sample_rate_hz: Some(fs),
                duration_s: Some(duration),
                start: Some(
                    if input.flag.is_multiple_of(2) {
                        "steady"
                    } else {
                        "rest"
                    }
                    .into(),
                ),
                timeout_ms: None,
            };
            match service_ops::simulate(&sreq) {
                Ok(s) => {
                    assert_eq!(s.time_s.len(), s.x_m.len());
                    assert_eq!(s.time_s.len(), s.y_m.len());
                    for v in s.time_s.iter().chain(&s.x_m).chain(&s.y_m) {
                        finite("simulated value", *v, &sreq);
                    }
                }
                Err(e) => engine_error(e, true, &sreq),
            }
            "simulate"
        }
        Op::Sweep => {
            let rpm = req.speed_rpm.unwrap_or(4055.0);
            let step = input.extra.value(1.0, 500.0).unwrap_or(50.0);
            let steps = 1.0 + f64::from(input.flag % 3).min(caps::MAX_SWEEP_STEPS - 1.0);
            let wreq = SweepRequest {
                model: req.model.clone(),
                from_rpm: Some(rpm),
                to_rpm: Some(rpm + step * steps),
                step_rpm: Some(step),
                direction: Some(["up", "down", "up_down"][usize::from(input.flag / 3) % 3].into()),
                harmonics: req.harmonics,
                samples: req.samples,
                tolerance: req.tolerance,
                max_iterations: req.max_iterations,
                timeout_ms: None,
                period: req.period,
                truncation_tolerance: req.truncation_tolerance,
                lines: None,
            };
            // A multi-base model's sweep is an RK line fit per speed (~0.3–1 s each, tested in
            // engine_torus_sweep.rs): the replay checks its validation only.
            if service_ops::sweep_spec(&wreq).is_ok_and(|s| !s.model.is_study_form()) {
                return "sweep";
            }
            let cancel = AtomicBool::new(false);
            let mut n = 0usize;
            // Two threads: the helper path (the points are the same as on one).
            let r = service_ops::sweep(
                &wreq,
                &mut |p| {
                    n += 1;
                    if p.converged {
                        for v in p.amplitude.x.iter().chain(&p.amplitude.y) {
                            finite("sweep amplitude", *v, &wreq);
                        }
                        if let Some(m) = p.max_floquet_multiplier {
                            finite("sweep multiplier", m, &wreq);
                        }
                    }
                },
                &cancel,
                2,
            );
            match r {
                Ok(s) => assert_eq!(s.points, n, "{wreq:?}"),
                Err(e) => engine_error(e, true, &wreq),
            }
            "sweep"
        }
    }
}

/// Target `engine`: the input as an [`EngineInput`].
pub fn engine(data: &[u8]) {
    if let Ok(input) = EngineInput::arbitrary_take_rest(Unstructured::new(data)) {
        run_engine(&input);
    }
}

// ------------------------------------------------------------------------------------ csv

/// Target `csv`: byte 0 picks the reader (stiffness, damping or signal columns) and its
/// options, the rest is the file's text.
pub fn csv(data: &[u8]) {
    let Some((&sel, rest)) = data.split_first() else {
        return;
    };
    // The CLI reads the file with `read_to_string`: invalid UTF-8 never reaches the parser.
    let Ok(text) = std::str::from_utf8(rest) else {
        return;
    };
    let source = "input.csv";
    let columns: &[&str] = match sel % 3 {
        0 => &["load_n", "displacement_m"],
        1 => &["time_s", "displacement_m"],
        _ => &["x", "y"],
    };
    let cols = match read_columns(text, columns, source) {
        Ok(c) => c,
        Err(e) => {
            assert_eq!(e.field(), Some(source), "{e}");
            let msg = e.to_string();
            // A bad header or row names its line; the one other refusal is an empty table.
            assert!(
                msg.contains("line ") || msg.ends_with("has a header but no data rows"),
                "no line number: {msg}"
            );
            return;
        }
    };
    assert_eq!(cols.len(), columns.len());
    let n = cols[0].len();
    assert!(n > 0);
    for c in &cols {
        assert_eq!(c.len(), n, "ragged columns");
        assert!(c.iter().all(|v| v.is_finite()));
    }
    let fit_error = |e: EngineError, what: &dyn Debug| match &e {
        EngineError::InvalidInput { field, .. } => assert!(is_field_path(field), "{e}: {what:?}"),
        EngineError::Numerical(_) => {}
        EngineError::Cancelled => panic!("cancelled: {what:?}"),
        _ => panic!("{e:?}"),
    };
    match sel % 3 {
        0 => {
            let req = StiffnessFitRequest {
                measurements: LoadPointJson::from_columns(&cols[0], &cols[1]),
                fit_clearance: Some(sel & 0x10 != 0),
                radial_clearance_m: (sel & 0x20 != 0).then_some(0.0),
                ..Default::default()
            };
            if let Err(e) = check_stiffness_fit(&req) {
                match e {
                    ServerError::Engine(e) => fit_error(e, &req),
                    other => panic!("{other:?}"),
                }
            }
        }
        1 => {
            let req = DampingFitRequest {
                time_s: cols[0].clone(),
                displacement_m: cols[1].clone(),
                mass_kg: Some(if sel & 0x10 != 0 { 1.0 } else { 22.0 }),
            };
            if let Err(e) = check_damping_fit(&req) {
                match e {
                    ServerError::Engine(e) => fit_error(e, &req),
                    other => panic!("{other:?}"),
                }
            }
        }
        _ => {
            let req = SpectrumRequest {
                speed_rpm: Some(4055.0),
                signal: Some(SignalJson {
                    sample_rate_hz: if sel & 0x10 != 0 { 16384.0 } else { 1000.0 },
                    x: cols[0].clone(),
                    y: cols[1].clone(),
                }),
                ..Default::default()
            };
            match service_ops::spectrum(&req) {
                Ok(s) => {
                    for v in s.x.iter().chain(&s.y) {
                        finite("spectrum amplitude", *v, &req);
                    }
                }
                Err(e) => fit_error(e, &req),
            }
        }
    }
}
