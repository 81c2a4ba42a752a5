//! Issue 7's numerical robustness table: the study's 6312 case pushed to the ends of its ranges —
//! speeds 10..20 000 rpm, radial clearance 0..50 µm, load 0..100× the default, defect depth
//! 1 µm..1 mm — and some corners. Every HB answer is either converged and checked against the
//! Runge–Kutta integrator, or says it did not converge (with its termination, residual and
//! iteration count). `cargo test --release --test engine_robustness -- --nocapture` prints the
//! table.
//!
//! The cross-check is shooting (Newton on the RK period map) started from the HB orbit's state at
//! t = 0: it converges to the exact periodic orbit of E6–E11 nearest to the HB one, stable or not,
//! so the difference measures HB's own error (truncation at K harmonics, aliasing at N samples);
//! where shooting fails, a brute-force transient from that state (bounded: 300 periods). A
//! converged HB answer fails the test when its error exceeds what its truncation estimate η
//! announces. Where η flags K = 8 as too few (η > 1e-2) HB is solved again with K = 32,
//! N = 4096, which must come closer to its own RK reference or say it did not converge. Where
//! no RK steady state exists near the HB orbit, the HB orbit must be flagged (η > 1e-2) or
//! unstable (its Floquet multipliers say so): the response there is not a stable VC-periodic
//! orbit and HB's answer is honest only with that caveat, which the row prints.

use bearing::engine::model::Nondim;
use bearing::engine::rk::{self, RkOptions};
use bearing::engine::solve::{self, solve, state_at_zero, Solution, SolveSpec, RK_STEADY_TOL};
use bearing::engine::{Model, SolverOptions};
use std::time::Instant;

/// One row of the table.
struct Case {
    label: String,
    model: Model,
    rpm: f64,
}

fn case(label: &str, rpm: f64, edit: impl FnOnce(&mut Model)) -> Case {
    let mut model = Model::default();
    edit(&mut model);
    Case {
        label: label.to_string(),
        model,
        rpm,
    }
}

fn defect(depth_m: f64) -> impl FnOnce(&mut Model) {
    move |m: &mut Model| {
        let mut d = Model::study_defective().defect.unwrap();
        d.depth_m = depth_m;
        m.defect = Some(d);
    }
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
}

fn hb(model: &Model, rpm: f64, k: usize, n: usize) -> Solution {
    let mut spec = SolveSpec::new(model.clone(), rpm);
    spec.options = SolverOptions {
        harmonics: k,
        samples: n,
        ..Default::default()
    };
    solve(&spec, None).expect("a valid model")
}

/// An RK steady state near an HB orbit: its coefficients (HB layout), how it was found, and the
/// largest Floquet multiplier modulus where shooting gives the monodromy.
struct Reference {
    coefficients: Vec<f64>,
    by: &'static str,
    max_multiplier: Option<f64>,
}

/// Shooting from the HB orbit's state at t = 0, else a brute-force transient from it.
fn rk_reference(model: &Model, sol: &Solution, n: usize) -> Option<Reference> {
    let nd = Nondim::new(model, sol.speed_rpm);
    let start = state_at_zero(&sol.coefficients, sol.harmonics);
    let (k, opts) = (sol.harmonics, RkOptions::default());
    if let Some(sh) = rk::shooting(&nd, start, k, n, RK_STEADY_TOL, 30, opts) {
        if sh.converged {
            return Some(Reference {
                coefficients: sh.coefficients,
                by: "shooting",
                max_multiplier: solve::stability_from_monodromy(&sh.monodromy)
                    .map(|s| s.max_floquet_multiplier),
            });
        }
    }
    rk::steady_state_brute_force(&nd, start, k, n, RK_STEADY_TOL, 300, opts)
        .filter(|ss| ss.converged)
        .map(|ss| Reference {
            coefficients: ss.coefficients,
            by: "transient",
            max_multiplier: None,
        })
}

/// The bound on |HB − RK| for a converged HB answer: 3× the truncation estimate η (the
/// amplitude the harmonics above K would add; it over-estimated the true error by ~2× at the
/// study's defect, tests/engine_reference.rs), never below 1e-6 of the orbit's size (the RK
/// steady-state tolerance 1e-9 and the HB residual 1e-13 leave ~1e-8; the rest is room for
/// N = 1024 aliasing, measured at ~1e-6 on the healthy orbit at 2345 rpm).
fn bound(sol: &Solution) -> f64 {
    let eta = sol.truncation_estimate.unwrap_or(0.0);
    (3.0 * eta).max(1e-6 * max_abs(&sol.coefficients).max(1.0))
}

/// Where η exceeds this (README's advice), K = 8 is flagged as too few and K = 32 is tried.
const FLAG: f64 = 1e-2;

fn cases() -> Vec<Case> {
    let w = Model::default().rotor.load_n;
    let mut v = Vec::new();
    for rpm in [10.0, 100.0, 1000.0, 4055.0, 10_000.0, 20_000.0] {
        v.push(case("healthy", rpm, |_| {}));
        v.push(case("defect 100 µm", rpm, defect(100e-6)));
    }
    for c in [0.0, 0.5e-6, 10e-6, 20e-6, 50e-6] {
        for rpm in [1000.0, 4055.0] {
            v.push(case(&format!("clearance {:.1} µm", c * 1e6), rpm, |m| {
                m.bearing.radial_clearance_m = c
            }));
        }
    }
    for f in [0.0, 0.01, 10.0, 100.0] {
        for rpm in [1000.0, 4055.0] {
            v.push(case(&format!("load {f}×"), rpm, |m| {
                m.rotor.load_n = f * w
            }));
        }
    }
    for d in [1e-6, 3e-6, 10e-6, 1e-3] {
        for rpm in [1000.0, 4055.0] {
            v.push(case(&format!("defect {:.0} µm", d * 1e6), rpm, defect(d)));
        }
    }
    // Corners.
    v.push(case("clearance 0, load 0", 4055.0, |m| {
        m.bearing.radial_clearance_m = 0.0;
        m.rotor.load_n = 0.0;
    }));
    v.push(case("clearance 50 µm, load 0, defect", 4055.0, |m| {
        m.bearing.radial_clearance_m = 50e-6;
        m.rotor.load_n = 0.0;
        defect(100e-6)(m);
    }));
    v.push(case("load 100×, defect 1 mm", 20_000.0, |m| {
        m.rotor.load_n = 100.0 * w;
        defect(1e-3)(m);
    }));
    v.push(case("clearance 50 µm, defect 1 mm", 10.0, |m| {
        m.bearing.radial_clearance_m = 50e-6;
        defect(1e-3)(m);
    }));
    v.push(case("clearance 0, load 100×", 20_000.0, |m| {
        m.bearing.radial_clearance_m = 0.0;
        m.rotor.load_n = 100.0 * w;
    }));
    v
}

#[test]
fn robustness_table() {
    let mut failures = Vec::new();
    println!(
        "{:<31} {:>6} | {:<26} {:>7} {:>7} | {:>7} {:>9} {:>8} {:>7} | {:>9} | {:>6}",
        "case",
        "rpm",
        "HB K=8: end, iter, resid",
        "|z|max",
        "eta",
        "|HB-RK|",
        "RK by",
        "max|mu|",
        "K=32",
        "verdict",
        "ms"
    );
    for c in cases() {
        let t0 = Instant::now();
        let sol = hb(&c.model, c.rpm, 8, 1024);
        let eta = sol.truncation_estimate.unwrap_or(0.0);
        let head = format!(
            "{:<31} {:>6} | {:<26} {:>7.3} {:>7.1e}",
            c.label,
            c.rpm,
            format!(
                "{:?}, {}, {:.0e}",
                sol.termination, sol.total_iterations, sol.residual_norm
            ),
            max_abs(&sol.coefficients),
            eta
        );
        let ms = || t0.elapsed().as_millis();
        if !sol.converged {
            // Honest non-convergence: the termination, residual and count are reported.
            println!("{head} | not converged, reported {:>34} | {:>6}", "", ms());
            if !sol.residual_norm.is_finite() {
                failures.push(format!("{}: not converged without a residual", c.label));
            }
            continue;
        }
        if !sol.coefficients.iter().all(|v| v.is_finite()) {
            failures.push(format!(
                "{} {}: converged with a non-finite value",
                c.label, c.rpm
            ));
            continue;
        }
        let reference = rk_reference(&c.model, &sol, 1024);
        let d = reference
            .as_ref()
            .map(|r| max_diff(&sol.coefficients, &r.coefficients));
        let mut k32 = String::from("-");
        let verdict = match d {
            Some(d) if d <= bound(&sol) && eta <= FLAG => "agrees",
            Some(d) if d > bound(&sol) => "WRONG",
            _ if eta > FLAG => {
                // Flagged: K = 32 must come closer to its RK reference than K = 8, or say it
                // did not converge.
                let fine = hb(&c.model, c.rpm, 32, 4096);
                if !fine.converged {
                    k32 = "no conv.".into();
                    "flagged"
                } else if let Some(r) = rk_reference(&c.model, &fine, 4096) {
                    let d32 = max_diff(&fine.coefficients, &r.coefficients);
                    k32 = format!("{d32:.1e}");
                    if d.is_none_or(|d| d32 < d) || d32 <= bound(&fine) {
                        "flagged"
                    } else {
                        "WRONG"
                    }
                } else {
                    k32 = "no RK".into();
                    "flagged"
                }
            }
            _ => {
                // No RK steady state near an unflagged HB orbit: it must be unstable.
                let mut s = sol.clone();
                s.stability = None;
                match solve::stability(&s) {
                    Some(st) if !st.stable => "unstable",
                    _ => "WRONG",
                }
            }
        };
        println!(
            "{head} | {:>7} {:>9} {:>8} {:>7} | {:>9} | {:>6}",
            d.map_or("-".into(), |d| format!("{d:.1e}")),
            reference.as_ref().map_or("none", |r| r.by),
            reference
                .as_ref()
                .and_then(|r| r.max_multiplier)
                .map_or("-".into(), |m| format!("{m:.3}")),
            k32,
            verdict,
            ms()
        );
        if verdict == "WRONG" {
            failures.push(format!(
                "{} {} rpm: |HB − RK| = {d:?}, eta = {eta:.2e}, K=32: {k32}",
                c.label, c.rpm
            ));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
