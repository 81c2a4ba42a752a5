//! Issue 14's low-speed cuts in the defective sweep: a stalled point's jump integration stops
//! as soon as its Poincaré section has settled on a periodic cycle HB cannot polish, instead of
//! running its full 2500 periods, and the attractor characterisation goes on from there without
//! a second minimum transient. Checked against the brute-force run the sweep used to do: the
//! full 2500 periods of the same integration from the same state, then the same
//! characterisation with its own 200-period minimum transient.

mod common;

use bearing::engine::attractor::{self, AttractorClass, AttractorOptions};
use bearing::engine::sweep::{self, Direction, SweepPoint, SweepSpec};
use bearing::engine::{Model, SolverOptions};
use std::sync::atomic::AtomicBool;

/// The study's defective bearing, run up 1040→1080 rpm: the branch folds at ~1065 rpm, the
/// continuation stalls, and at 1070 rpm neither Newton from the last point nor the jump lands
/// on a stable VC-periodic orbit at K = 8, while the integration settles on a period-1 section.
#[test]
fn stalled_jump_stops_once_settled_and_agrees_with_the_long_run() {
    let model = Model::study_defective();
    let spec = SweepSpec {
        model: model.clone(),
        options: SolverOptions::default(),
        from_rpm: 1040.0,
        to_rpm: 1080.0,
        step_rpm: 10.0,
        direction: Direction::Up,
    };
    let cancel = AtomicBool::new(false);
    let mut pts: Vec<SweepPoint> = Vec::new();
    sweep::sweep(&spec, &mut |p: &SweepPoint| pts.push(p.clone()), &cancel).unwrap();
    let p = pts
        .iter()
        .find(|p| (p.speed_rpm - 1070.0).abs() < 1e-9)
        .unwrap();
    assert!(!p.converged);
    let why = p.reason.as_deref().unwrap();
    assert!(why.contains("settled after"), "{why}");
    let a = p.attractor.as_ref().unwrap();
    assert_eq!(a.class, AttractorClass::Periodic { period: 1 }, "{a:?}");
    // The early stop is the point of the change: far fewer periods than the 2500 of the long
    // run plus its 360 of characterisation.
    assert!(a.transient_periods < 1000, "{a:?}");

    // The long run: the jump's integration (rtol 1e-8, from the state at s = 0 of the last
    // converged orbit, whose coefficients the failed point carries) for the full 2500 periods.
    let (mut it, mut y) = common::jump_integration(&model, 1070.0, &p.coefficients, p.harmonics);
    for _ in 0..2500 {
        it.period(&mut y, 4, None).unwrap();
    }
    let long = attractor::characterise(
        &model,
        1070.0,
        Some(attractor::section_from_state([y[0], y[1], y[2], y[3]])),
        &AttractorOptions {
            spectrum: false,
            trajectory_periods: 0,
            periodic_lyapunov_from_monodromy: true,
            ..Default::default()
        },
    )
    .unwrap();
    // The same class, and the same λ1: both are the period-1 map's monodromy exponent of the
    // same settled orbit (a multiplier ≈ e^{λ1·T} ≈ 0.5 per period: converged to rounding
    // within the first block), so they agree to far better than 1e-2 relative, which still
    // leaves λ1 on another attractor out; and the orbit is elliptic, so λ1 is the closed form
    // −c/(2m) (the attractor module doc) to its own spread.
    assert_eq!(long.class, a.class);
    let bound = -model.rotor.damping_n_s_per_m / (2.0 * model.rotor.mass_kg);
    let (l, spread) = (a.lyapunov_per_s.unwrap(), a.lyapunov_spread.unwrap());
    assert!(
        (l - bound).abs() <= 1e-3 * bound.abs() + spread,
        "λ1 {l} ± {spread} vs −c/(2m) = {bound}"
    );
    let (l_long, l) = (long.lyapunov_per_s.unwrap(), a.lyapunov_per_s.unwrap());
    assert!(
        (l_long - l).abs() <= 1e-2 * l_long.abs(),
        "λ1 {l} vs the long run's {l_long}"
    );
}

/// Run up 1790→1820 rpm: past the ~1808 rpm fold the continuation stalls, and at 1820 rpm the
/// jump's integration (rtol 1e-8) settles on a period-p section that HB cannot polish. Its
/// section repeats there to within ~1e-6 δ0 but not under it — the size of that
/// integrator's own period-map error where the rotor loses contact — so the 1e-6 settle test
/// this replaced ran all 2500 periods; now the jump stops within a few hundred periods (by
/// the 1e-5 test or, first, by a chunk periodic within the classification tolerance: the next
/// test), and the characterisation from there finds the same class as from the end of the
/// long run.
#[test]
fn a_jump_settles_above_its_integrators_error_and_agrees_with_the_long_run() {
    let model = Model::study_defective();
    let spec = SweepSpec {
        model: model.clone(),
        options: SolverOptions::default(),
        from_rpm: 1790.0,
        to_rpm: 1820.0,
        step_rpm: 10.0,
        direction: Direction::Up,
    };
    let cancel = AtomicBool::new(false);
    let mut pts: Vec<SweepPoint> = Vec::new();
    sweep::sweep(&spec, &mut |p: &SweepPoint| pts.push(p.clone()), &cancel).unwrap();
    let p = pts
        .iter()
        .find(|p| (p.speed_rpm - 1820.0).abs() < 1e-9)
        .unwrap();
    assert!(!p.converged);
    let why = p.reason.as_deref().unwrap();
    assert!(why.contains("settled after"), "{why}");
    let a = p.attractor.as_ref().unwrap();
    assert!(a.transient_periods < 1000, "{a:?}");

    // The long run from the same state: its last 100 section points repeat at some lag
    // p ≤ 16 to within 1e-5, never within 1e-6.
    let (mut it, mut y) = common::jump_integration(&model, 1820.0, &p.coefficients, p.harmonics);
    let mut section = Vec::new();
    for _ in 0..2500 {
        it.period(&mut y, 4, None).unwrap();
        section.push([y[0], y[1], y[2], y[3]]);
    }
    let defect = lag_defect(&section[2400..]);
    assert!(
        defect > 1e-6 && defect <= 1e-5,
        "section defect {defect:.2e}"
    );
    let long = attractor::characterise(
        &model,
        1820.0,
        Some(attractor::section_from_state([y[0], y[1], y[2], y[3]])),
        &AttractorOptions {
            spectrum: false,
            trajectory_periods: 0,
            periodic_lyapunov_from_monodromy: true,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(long.class, a.class);
}

/// Run up 1000→1130 rpm: at 1130 rpm the continuation stalls and the jump's section wanders at
/// lag 1 by ~7e-5 δ0 for all its 2500 periods — above the 1e-5 settle test, under the
/// classification tolerance 1e-4 — so the jump now ends at its first failed landing test after
/// 200 periods on which the attractor's transient criterion ends the transient (a chunk
/// periodic within the tolerance), instead of running all 2500, and the characterisation from
/// there finds the class the one from the end of the long run finds.
#[test]
fn a_jump_ends_on_a_chunk_periodic_within_the_tolerance_and_agrees_with_the_long_run() {
    let model = Model::study_defective();
    let spec = SweepSpec {
        model: model.clone(),
        options: SolverOptions::default(),
        from_rpm: 1000.0,
        to_rpm: 1130.0,
        step_rpm: 10.0,
        direction: Direction::Up,
    };
    let cancel = AtomicBool::new(false);
    let mut pts: Vec<SweepPoint> = Vec::new();
    sweep::sweep(&spec, &mut |p: &SweepPoint| pts.push(p.clone()), &cancel).unwrap();
    let p = pts
        .iter()
        .find(|p| (p.speed_rpm - 1130.0).abs() < 1e-9)
        .unwrap();
    assert!(!p.converged);
    let why = p.reason.as_deref().unwrap();
    assert!(
        why.contains("by the attractor's transient criterion"),
        "{why}"
    );
    let a = p.attractor.as_ref().unwrap();
    assert!(a.transient_periods < 1000, "{a:?}");

    let (mut it, mut y) = common::jump_integration(&model, 1130.0, &p.coefficients, p.harmonics);
    let mut section = Vec::new();
    for _ in 0..2500 {
        it.period(&mut y, 4, None).unwrap();
        section.push([y[0], y[1], y[2], y[3]]);
    }
    let defect = lag_defect(&section[2400..]);
    assert!(
        defect > 1e-5 && defect <= 1e-4,
        "section defect {defect:.2e}"
    );
    let long = attractor::characterise(
        &model,
        1130.0,
        Some(attractor::section_from_state([y[0], y[1], y[2], y[3]])),
        &AttractorOptions {
            spectrum: false,
            trajectory_periods: 0,
            periodic_lyapunov_from_monodromy: true,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(long.class, a.class);
}

/// The smallest period defect of `pts` over the lags 1..=16 (max norm).
fn lag_defect(pts: &[[f64; 4]]) -> f64 {
    (1..=16)
        .map(|lag| {
            (lag..pts.len()).fold(0.0f64, |m, n| {
                (0..4).fold(m, |m, i| m.max((pts[n][i] - pts[n - lag][i]).abs()))
            })
        })
        .fold(f64::INFINITY, f64::min)
}
