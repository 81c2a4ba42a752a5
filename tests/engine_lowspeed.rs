//! Issue 14's low-speed cuts in the defective sweep: a stalled point's jump integration stops
//! as soon as its Poincaré section has settled on a periodic cycle HB cannot polish, instead of
//! running its full 2500 periods, and the attractor characterisation goes on from there without
//! a second minimum transient. Checked against the brute-force run the sweep used to do: the
//! full 2500 periods of the same integration from the same state, then the same
//! characterisation with its own 200-period minimum transient.

mod common;

use bearing::engine::attractor::{self, AttractorClass, AttractorOptions};
use bearing::engine::sweep::{self, Direction, SweepAttractor, SweepPoint, SweepSpec};
use bearing::engine::{Model, SolverOptions};
use std::sync::atomic::AtomicBool;

/// The failed point at `rpm` of the study's defective bearing swept up from `from_rpm` at
/// 10 rpm steps (it must not converge), with its attractor.
fn stalled_point(from_rpm: f64, rpm: f64) -> (SweepPoint, SweepAttractor) {
    let spec = SweepSpec {
        model: Model::study_defective(),
        options: SolverOptions::default(),
        from_rpm,
        to_rpm: rpm,
        step_rpm: 10.0,
        direction: Direction::Up,
    };
    let cancel = AtomicBool::new(false);
    let mut pts: Vec<SweepPoint> = Vec::new();
    sweep::sweep(&spec, &mut |p: &SweepPoint| pts.push(p.clone()), &cancel).unwrap();
    let p = pts
        .into_iter()
        .find(|p| (p.speed_rpm - rpm).abs() < 1e-9)
        .unwrap();
    assert!(!p.converged);
    let a = p.attractor.clone().unwrap();
    // The early stop is the point of the changes: far fewer periods than the 2500 of the long
    // run plus its characterisation.
    assert!(a.transient_periods < 1000, "{a:?}");
    (p, a)
}

/// The long run the sweep used to do from `p`: the jump's integration (rtol 1e-8, from the
/// state at s = 0 of the last converged orbit, whose coefficients the failed point carries)
/// for all 2500 periods, then the characterisation with the sweep's options. Returns that
/// characterisation's class and λ1 (with its spread), and the smallest period defect (lags
/// 1..=16, max norm) of the integration's last 100 section points.
fn long_run(p: &SweepPoint) -> (AttractorClass, f64, f64, f64) {
    let model = Model::study_defective();
    let (mut it, mut y) =
        common::jump_integration(&model, p.speed_rpm, &p.coefficients, p.harmonics);
    let mut section = Vec::new();
    for _ in 0..2500 {
        it.period(&mut y, 4, None).unwrap();
        section.push([y[0], y[1], y[2], y[3]]);
    }
    let last = &section[2400..];
    let defect = (1..=16)
        .map(|lag| {
            (lag..last.len()).fold(0.0f64, |m, n| {
                (0..4).fold(m, |m, i| m.max((last[n][i] - last[n - lag][i]).abs()))
            })
        })
        .fold(f64::INFINITY, f64::min);
    let long = attractor::characterise(
        &model,
        p.speed_rpm,
        Some(attractor::section_from_state([y[0], y[1], y[2], y[3]])),
        &AttractorOptions {
            spectrum: false,
            trajectory_periods: 0,
            periodic_lyapunov_from_monodromy: true,
            ..Default::default()
        },
    )
    .unwrap();
    (
        long.class,
        long.lyapunov_per_s.unwrap(),
        long.lyapunov_spread.unwrap(),
        defect,
    )
}

/// λ1 of an elliptic periodic orbit, −c/(2m) (the attractor module doc), within `spread`.
fn assert_elliptic(l: f64, spread: f64) {
    let m = Model::study_defective();
    let bound = -m.rotor.damping_n_s_per_m / (2.0 * m.rotor.mass_kg);
    assert!(
        (l - bound).abs() <= 1e-3 * bound.abs() + spread,
        "λ1 {l} ± {spread} vs −c/(2m) = {bound}"
    );
}

/// The study's defective bearing, run up 1040→1070 rpm: the branch folds at ~1065 rpm, the
/// continuation stalls, and at 1070 rpm neither Newton from the last point nor the jump lands
/// on a stable VC-periodic orbit at K = 8, while the integration settles on a period-1 section.
#[test]
fn stalled_jump_stops_once_settled_and_agrees_with_the_long_run() {
    let (p, a) = stalled_point(1040.0, 1070.0);
    let why = p.reason.as_deref().unwrap();
    assert!(why.contains("settled after"), "{why}");
    assert_eq!(a.class, AttractorClass::Periodic { period: 1 }, "{a:?}");
    // The same class, and the same λ1: both are the period-1 map's monodromy exponent of the
    // same settled orbit (a multiplier ≈ e^{λ1·T} ≈ 0.5 per period: converged to rounding
    // within the first block), so they agree to far better than 1e-2 relative, which still
    // leaves λ1 on another attractor out; and the orbit is elliptic, so λ1 is the closed form.
    let (class, l_long, _, _) = long_run(&p);
    assert_eq!(class, a.class);
    let (l, spread) = (a.lyapunov_per_s.unwrap(), a.lyapunov_spread.unwrap());
    assert_elliptic(l, spread);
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
    let (p, a) = stalled_point(1790.0, 1820.0);
    let why = p.reason.as_deref().unwrap();
    assert!(why.contains("settled after"), "{why}");
    let (class, _, _, defect) = long_run(&p);
    assert!(
        defect > 1e-6 && defect <= 1e-5,
        "section defect {defect:.2e}"
    );
    assert_eq!(class, a.class);
}

/// Run up 1040→1130 rpm (from 1040, as the first test: the run from 1000 lands its 1065 rpm
/// jump on one of two stable K = 8 orbits ~1 % apart by the last bits of the integration, and
/// on one of them the branch passes 1130 rpm without stalling): at 1130 rpm the continuation
/// stalls and the jump's section wanders at lag 1 by ~7e-5 δ0 for all its 2500 periods —
/// above the 1e-5 settle test, under the classification tolerance 1e-4 — so the jump now ends
/// at its first failed landing test after 200 periods on which the attractor's transient
/// criterion ends the transient (a chunk periodic within the tolerance), instead of running
/// all 2500, and the characterisation from there finds the class the one from the end of the
/// long run finds, with the same exact λ1.
#[test]
fn a_jump_ends_on_a_chunk_periodic_within_the_tolerance_and_agrees_with_the_long_run() {
    let (p, a) = stalled_point(1040.0, 1130.0);
    let why = p.reason.as_deref().unwrap();
    assert!(
        why.contains("by the attractor's transient criterion"),
        "{why}"
    );
    let (class, l_long, spread_long, defect) = long_run(&p);
    assert!(
        defect > 1e-5 && defect <= 1e-4,
        "section defect {defect:.2e}"
    );
    assert_eq!(class, a.class);
    assert_elliptic(l_long, spread_long);
    assert_elliptic(a.lyapunov_per_s.unwrap(), a.lyapunov_spread.unwrap());
}
