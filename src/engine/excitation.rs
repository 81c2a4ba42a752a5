//! The general excitation of MODEL.md §11 in the solver's nondimensional time `s = Ωt`
//! (`Ω = ω_vc`): shaft unbalance (E24), defects on the outer race (E11), the inner race (E25) and
//! a ball (E26), any number of them, their reductions adding; the base frequencies a model needs
//! (E27).
//!
//! Every source is a function of three angles that advance linearly in `s`: the cage
//! `θ_c = s/Nb` (ball `j` at `θ_j = 2πj/Nb + θ_c`), the shaft `θ_s = r_s·s` with
//! `r_s = ω_s/Ω = 1/(Nb·B)`, and a ball's spin `ψ = ψ0 + r_b·s` with `r_b = ω_b/Ω = BSF/VC`.
//! So each defect's edge times (a ball entering or leaving a pit) are the solutions of a linear
//! equation modulo 2π, known in closed form ([`Excitation::edges`]); between two edges the
//! deflection reductions are constant, and the force is smooth in time and state. The time
//! integrator (rk.rs) splits its step grid at these edges, as §6 asks.
//!
//! The study's form (a balanced rotor with at most one outer-race defect) keeps its own code
//! path in contact.rs/rk.rs (same step grid, same numbers); this module serves every other model.

use super::contact::{ball, PointOut};
use super::error::{EngineError, Result};
use super::kinematics::Frequencies;
use super::model::{Model, Race, MAX_DEFECTS};
use std::f64::consts::PI;

const TAU: f64 = 2.0 * PI;

/// The wrapped angular distance of `a` from `b`, in `[−π, π)`.
#[inline]
pub fn wrapped(a: f64, b: f64) -> f64 {
    (a - b + PI).rem_euclid(TAU) - PI
}

/// One defect in the solver's terms (lengths in units of `L`, angles wrapped to [0, 2π)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NdSource {
    /// The part it is on.
    pub race: Race,
    /// Outer: the centre `φ`; inner: the centre at `s = 0`, `φ_i0`. Unused for a ball.
    pub center: f64,
    /// Span (`Δθ` or `Δψ`).
    pub span: f64,
    /// Depth `δ_d/L`.
    pub depth: f64,
    /// Ball defect: the ball's index.
    pub ball: usize,
    /// Ball defect: the spin phase `ψ0`.
    pub spin_phase: f64,
}

const NO_SOURCE: NdSource = NdSource {
    race: Race::Outer,
    center: 0.0,
    span: 0.0,
    depth: 0.0,
    ball: 0,
    spin_phase: 0.0,
};

/// The excitation of a model at one speed, nondimensional.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Excitation {
    /// `false` for the study's form (a balanced rotor with at most one outer-race defect), which
    /// the d = 1 code paths handle; `true` for every other model.
    pub general: bool,
    /// The defects, `count` of them.
    pub sources: [NdSource; MAX_DEFECTS],
    /// How many of `sources` are used.
    pub count: usize,
    /// `u = (U/2)·ω_s²/(m Ω² L)` (E24; constant in speed).
    pub unbalance: f64,
    /// `φ_u`.
    pub unbalance_phase: f64,
    /// `r_s = ω_s/Ω`.
    pub shaft_rate: f64,
    /// `r_b = ω_b/Ω` (ω_b = 2π·BSF, a ball's spin relative to the cage).
    pub spin_rate: f64,
    /// Number of balls.
    pub balls: usize,
}

impl Excitation {
    /// The excitation of `model` (valid) with the length unit `l` [m], at the kinematics `kin`.
    pub fn new(model: &Model, kin: &Frequencies, l: f64) -> Excitation {
        let mut sources = [NO_SOURCE; MAX_DEFECTS];
        let mut count = 0;
        for d in model.all_defects().take(MAX_DEFECTS) {
            sources[count] = NdSource {
                race: d.race,
                center: d.center_rad.rem_euclid(TAU),
                span: d.span_rad,
                depth: d.depth_m / l,
                ball: d.ball as usize,
                spin_phase: d.spin_phase_rad.rem_euclid(TAU),
            };
            count += 1;
        }
        let ratio = kin.shaft_hz / kin.vc_hz;
        let m = model.rotor.mass_kg;
        // u = (U/2) ω_s² / (m Ω² L) = (U/2) (ω_s/Ω)² / (m L).
        let unbalance = 0.5 * model.rotor.unbalance_kg_m * ratio * ratio / (m * l);
        Excitation {
            general: !model.is_study_form(),
            sources,
            count,
            unbalance,
            unbalance_phase: model.rotor.unbalance_phase_rad,
            shaft_rate: ratio,
            spin_rate: kin.bsf_hz / kin.vc_hz,
            balls: model.bearing.balls as usize,
        }
    }

    /// The defects in use.
    pub fn sources(&self) -> &[NdSource] {
        &self.sources[..self.count]
    }

    /// Ball `j`'s angle `θ_j(s)` (E7).
    #[inline]
    pub fn ball_angle(&self, j: usize, s: f64) -> f64 {
        let nb = self.balls as f64;
        TAU * j as f64 / nb + s / nb
    }

    /// The deflection reduction of ball `j` at time `s` (the sum of the depths of the pits it is
    /// in), by the wrapped distances of E11, E25, E26 directly.
    pub fn reduction(&self, j: usize, s: f64) -> f64 {
        let theta = self.ball_angle(j, s);
        let mut r = 0.0;
        for d in self.sources() {
            let inside = match d.race {
                Race::Outer => wrapped(theta, d.center).abs() < 0.5 * d.span,
                Race::Inner => {
                    let phi = d.center + self.shaft_rate * s;
                    wrapped(theta, phi).abs() < 0.5 * d.span
                }
                Race::Ball => {
                    let psi = d.spin_phase + self.spin_rate * s;
                    j == d.ball
                        && (wrapped(psi, 0.0).abs() < 0.5 * d.span
                            || wrapped(psi, PI).abs() < 0.5 * d.span)
                }
            };
            if inside {
                r += d.depth;
            }
        }
        r
    }

    /// The unbalance force `u·(cos, sin)(r_s s + φ_u)` at time `s` (E24).
    #[inline]
    pub fn unbalance_force(&self, s: f64) -> (f64, f64) {
        if self.unbalance == 0.0 {
            return (0.0, 0.0);
        }
        let (sn, cs) = (self.shaft_rate * s + self.unbalance_phase).sin_cos();
        (self.unbalance * cs, self.unbalance * sn)
    }

    /// Every time in the open interval `(s0, s1)` at which some ball enters or leaves some pit,
    /// sorted and without duplicates. Each pit's window is an interval of a phase that moves
    /// linearly in `s`: for ball `j` and an outer pit the phase `θ_j − φ` at rate `1/Nb`; for an
    /// inner pit `θ_j − φ_i(s)` at rate `1/Nb − r_s` (= (ω_c − ω_s)/Ω); for a ball pit `ψ(s)` at
    /// `r_b`, with windows about 0 and π.
    pub fn edges(&self, s0: f64, s1: f64) -> Vec<f64> {
        let nb = self.balls as f64;
        let mut out = Vec::new();
        for d in self.sources() {
            let h = 0.5 * d.span;
            match d.race {
                Race::Outer | Race::Inner => {
                    let rate = if d.race == Race::Outer {
                        1.0 / nb
                    } else {
                        1.0 / nb - self.shaft_rate
                    };
                    for j in 0..self.balls {
                        let p0 = TAU * j as f64 / nb - d.center;
                        for b in [-h, h] {
                            crossings(p0, rate, b, s0, s1, &mut out);
                        }
                    }
                }
                Race::Ball => {
                    for c in [0.0, PI] {
                        for b in [c - h, c + h] {
                            crossings(d.spin_phase, self.spin_rate, b, s0, s1, &mut out);
                        }
                    }
                }
            }
        }
        out.sort_by(|a, b| a.total_cmp(b));
        out.dedup_by(|a, b| (*a - *b).abs() < 1e-13 * (1.0 + b.abs()));
        out
    }

    /// Force and stiffness (E8–E10 with the reductions `red[j]`, scaled by `kappa`) at time
    /// `s`, position `(x, y)`, clearance `gap`.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub fn contact(
        &self,
        s: f64,
        x: f64,
        y: f64,
        red: &[f64],
        gap: f64,
        kappa: f64,
        stiffness: bool,
    ) -> PointOut {
        let nb = self.balls as f64;
        let mut o = PointOut::default();
        for (j, r) in red.iter().enumerate().take(self.balls) {
            let (si, c) = (TAU * j as f64 / nb + s / nb).sin_cos();
            let (q, k) = ball(x * c + y * si - gap - r);
            if q > 0.0 || k > 0.0 {
                o.fx += q * c;
                o.fy += q * si;
                if stiffness {
                    o.kxx += k * c * c;
                    o.kxy += k * c * si;
                    o.kyy += k * si * si;
                }
            }
        }
        o.fx *= kappa;
        o.fy *= kappa;
        o.kxx *= kappa;
        o.kxy *= kappa;
        o.kyy *= kappa;
        o
    }
}

/// Pushes every `s ∈ (s0, s1)` with `p0 + rate·s ≡ b (mod 2π)`.
fn crossings(p0: f64, rate: f64, b: f64, s0: f64, s1: f64, out: &mut Vec<f64>) {
    if rate == 0.0 {
        return;
    }
    // p0 + rate·s = b + 2πm  ⇔  s = (b + 2πm − p0)/rate.
    let m_at = |s: f64| (p0 + rate * s - b) / TAU;
    let (ma, mb) = (m_at(s0), m_at(s1));
    let (lo, hi) = (ma.min(mb).floor() as i64, ma.max(mb).ceil() as i64);
    for m in lo..=hi {
        let s = (b + TAU * m as f64 - p0) / rate;
        if s > s0 && s < s1 {
            out.push(s);
        }
    }
}

/// One base frequency of a model's excitation (E27).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Base {
    /// `VC`, `1X`, `FTF` or `BSF`.
    pub name: &'static str,
    /// Its frequency [Hz].
    pub hz: f64,
}

/// The base frequencies the response of `model` at `kin` needs (E27): VC alone for a balanced
/// rotor with outer-race defects only (the study's case); VC and 1X with unbalance or inner-race
/// defects; FTF and BSF (with 1X between them when there is unbalance or an inner-race defect)
/// with a ball defect. Lines are `Σ k_i·bases[i]`.
pub fn bases(model: &Model, kin: &Frequencies) -> Vec<Base> {
    let shaft =
        model.rotor.unbalance_kg_m > 0.0 || model.all_defects().any(|d| d.race == Race::Inner);
    let spin = model.all_defects().any(|d| d.race == Race::Ball);
    let one_x = Base {
        name: "1X",
        hz: kin.shaft_hz,
    };
    if spin {
        let mut b = vec![Base {
            name: "FTF",
            hz: kin.cage_hz,
        }];
        if shaft {
            b.push(one_x);
        }
        b.push(Base {
            name: "BSF",
            hz: kin.bsf_hz,
        });
        b
    } else {
        let mut b = vec![Base {
            name: "VC",
            hz: kin.vc_hz,
        }];
        if shaft {
            b.push(one_x);
        }
        b
    }
}

/// `Ok` for a model in the study's form; for any other a [`EngineError::Numerical`] (422) that
/// names the model's bases and says that `what` (e.g. "a sweep") has no route for it yet.
pub fn require_study_form(model: &Model, what: &str) -> Result<()> {
    if model.is_study_form() {
        return Ok(());
    }
    let kin = Frequencies::new(&model.bearing, 1000.0);
    let names: Vec<&str> = bases(model, &kin).iter().map(|b| b.name).collect();
    Err(EngineError::Numerical(format!(
        "model: {what} of a model with unbalance, inner-race or ball defects or several \
         defects (base frequencies {}) needs the multi-frequency harmonic balance, which is not \
         available yet; /v1/simulate integrates it in time",
        names.join(", ")
    )))
}

pub use super::label::label;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::model::Defect;

    fn model_with(defects: Vec<Defect>, unbalance: f64) -> Model {
        let mut m = Model::default();
        m.rotor.unbalance_kg_m = unbalance;
        m.defects = defects;
        m
    }

    fn inner() -> Defect {
        Defect {
            race: Race::Inner,
            center_rad: 1.0,
            ..Defect::default()
        }
    }

    fn ball_defect() -> Defect {
        Defect {
            race: Race::Ball,
            span_rad: PI / 12.0,
            ball: 3,
            spin_phase_rad: 0.4,
            ..Defect::default()
        }
    }

    fn excitation(m: &Model, rpm: f64) -> Excitation {
        let kin = Frequencies::new(&m.bearing, rpm);
        Excitation::new(m, &kin, m.delta0())
    }

    /// The closed-form edges against a brute-force scan of the reductions: every change of
    /// some ball's reduction between two scan points has one edge between them, and every edge
    /// lies where a reduction changes.
    #[test]
    fn edges_match_a_brute_force_scan_of_the_mask() {
        let m = model_with(
            vec![
                Defect::default(),
                inner(),
                ball_defect(),
                Defect {
                    center_rad: 0.3,
                    span_rad: 0.2,
                    ..Defect::default()
                },
            ],
            0.0,
        );
        let ex = excitation(&m, 3000.0);
        let (s0, s1) = (7.3, 7.3 + 4.0 * TAU);
        let edges = ex.edges(s0, s1);
        assert!(edges.len() > 20, "{}", edges.len());
        let n = 400_000;
        let h = (s1 - s0) / n as f64;
        let state = |s: f64| -> Vec<f64> { (0..ex.balls).map(|j| ex.reduction(j, s)).collect() };
        let mut prev = state(s0 + 1e-12);
        let mut scanned = Vec::new();
        for i in 1..=n {
            let s = s0 + h * i as f64 - 1e-12;
            let cur = state(s);
            if cur != prev {
                scanned.push(s - 0.5 * h);
            }
            prev = cur;
        }
        // Two edges closer than a scan step would merge; the study-sized spans keep them apart
        // (the scan step 6e-5 is far below any gap between edges here, checked below).
        let min_gap = edges
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(f64::MAX, f64::min);
        assert!(min_gap > 4.0 * h, "{min_gap}");
        assert_eq!(scanned.len(), edges.len());
        for (a, b) in scanned.iter().zip(&edges) {
            // The scan locates a change to within half a step.
            assert!((a - b).abs() <= 0.5 * h + 1e-9, "{a} vs {b}");
        }
    }

    #[test]
    fn bases_follow_e27() {
        let kin = Frequencies::new(&Model::default().bearing, 4055.0);
        let names = |m: &Model| bases(m, &kin).iter().map(|b| b.name).collect::<Vec<_>>();
        assert_eq!(names(&Model::default()), ["VC"]);
        assert_eq!(names(&Model::study_defective()), ["VC"]);
        assert_eq!(names(&model_with(vec![Defect::default(); 3], 0.0)), ["VC"]);
        assert_eq!(names(&model_with(vec![], 2.6e-4)), ["VC", "1X"]);
        assert_eq!(names(&model_with(vec![inner()], 0.0)), ["VC", "1X"]);
        assert_eq!(names(&model_with(vec![ball_defect()], 0.0)), ["FTF", "BSF"]);
        assert_eq!(
            names(&model_with(vec![ball_defect()], 2.6e-4)),
            ["FTF", "1X", "BSF"]
        );
    }

    #[test]
    fn labels_name_the_combinations() {
        let kin = Frequencies::new(&Model::default().bearing, 4055.0);
        let two = bases(&model_with(vec![inner()], 0.0), &kin);
        let l = |k: &[i64]| label(&two, k, 8);
        assert_eq!(l(&[-1, 8]), "BPFI");
        assert_eq!(l(&[-1, 7]), "BPFI−1X");
        assert_eq!(l(&[-1, 9]), "BPFI+1X");
        assert_eq!(l(&[-2, 17]), "2BPFI+1X");
        assert_eq!(l(&[-1, 6]), "BPFI−2X");
        assert_eq!(l(&[0, 1]), "1X");
        assert_eq!(l(&[0, 2]), "2X");
        assert_eq!(l(&[1, 0]), "VC/BPFO");
        assert_eq!(l(&[2, 0]), "2VC/2BPFO");
        assert_eq!(l(&[1, -1]), "VC/BPFO−1X");
        // BPFI is the raceway rate Nb·(f_s − f_c) (E5): the line (−1, 8) sits on it.
        let f = -two[0].hz + 8.0 * two[1].hz;
        assert!((f - kin.bpfi_hz).abs() < 1e-9, "{f} vs {}", kin.bpfi_hz);
        let three = bases(&model_with(vec![ball_defect()], 2.6e-4), &kin);
        let l = |k: &[i64]| label(&three, k, 8);
        assert_eq!(l(&[0, 0, 2]), "2BSF");
        assert_eq!(l(&[-1, 0, 2]), "2BSF−FTF");
        assert_eq!(l(&[1, -1, 2]), "2BSF+FTF−1X");
        assert_eq!(l(&[0, 1, 0]), "1X");
        assert_eq!(l(&[1, 0, 0]), "FTF");
    }

    #[test]
    fn unbalance_is_constant_in_speed_and_matches_e24() {
        let m = model_with(vec![], 2.6e-4);
        let (a, b) = (excitation(&m, 1000.0), excitation(&m, 6000.0));
        assert!((a.unbalance - b.unbalance).abs() < 1e-12 * a.unbalance);
        // Direct: (U/2) ω_s² / (m Ω² δ0) at 4055 rpm.
        let kin = Frequencies::new(&m.bearing, 4055.0);
        let (ws, om) = (TAU * kin.shaft_hz, TAU * kin.vc_hz);
        let direct = 1.3e-4 * ws * ws / (22.0 * om * om * 1e-6);
        assert!((a.unbalance - direct).abs() < 1e-12 * direct);
        // Its force turns once per shaft revolution: at s = 2π/r_s it is back at the start.
        let p = TAU / a.shaft_rate;
        let (f0, f1) = (a.unbalance_force(0.0), a.unbalance_force(p));
        assert!((f0.0 - f1.0).abs() < 1e-12 && (f0.1 - f1.1).abs() < 1e-12);
        assert!((f0.0 - direct).abs() < 1e-12 && f0.1.abs() < 1e-12);
    }
}
