//! Issue 3's sweep checks: continuation through the folds of the healthy 6312 run-up and
//! run-down, jumps and hysteresis, resonance peaks refined between grid speeds, the linearised
//! estimate E17–E20, honest reports for the defective bearing, the cheap AFT monodromy against
//! the RK variational equations, ∂R/∂speed against finite differences, observer and cancel.

mod common;
use bearing::engine::hb::Hb;
use bearing::engine::model::Nondim;
use bearing::engine::rk::{self, RkOptions};
use bearing::engine::solve::{self, solve, stability_from_monodromy, SolveSpec};
use bearing::engine::sweep::{self, Direction, Pass, ResonanceKind, SweepPoint, SweepSpec};
use bearing::engine::{EngineError, Model, SolverOptions};
use std::sync::atomic::{AtomicBool, Ordering};

fn run(
    model: Model,
    from: f64,
    to: f64,
    step: f64,
    dir: Direction,
) -> (Vec<SweepPoint>, sweep::SweepSummary) {
    let spec = SweepSpec {
        model,
        options: SolverOptions::default(),
        from_rpm: from,
        to_rpm: to,
        step_rpm: step,
        direction: dir,
    };
    let cancel = AtomicBool::new(false);
    let mut pts = Vec::new();
    let s = sweep::sweep(&spec, &mut |p: &SweepPoint| pts.push(p.clone()), &cancel).unwrap();
    (pts, s)
}

/// Every requested speed of both passes is answered in order; the healthy bearing's three
/// leaning resonances (2× horizontal, primary horizontal, primary vertical) give a fold pair
/// each, and the up and down passes jump at different speeds (hysteresis).
#[test]
fn healthy_run_up_and_down_through_the_folds() {
    let (pts, s) = run(Model::default(), 1000.0, 6000.0, 25.0, Direction::UpDown);
    let n = 201;
    assert_eq!(pts.len(), 2 * n);
    assert_eq!(s.points, 2 * n);
    for (i, p) in pts.iter().enumerate() {
        let expect = if i < n {
            1000.0 + 25.0 * i as f64
        } else {
            6000.0 - 25.0 * (i - n) as f64
        };
        assert!((p.speed_rpm - expect).abs() < 1e-9);
        assert_eq!(p.pass, if i < n { Pass::Up } else { Pass::Down });
        assert!(
            p.converged,
            "{} rpm {:?}: {:?}",
            p.speed_rpm, p.pass, p.reason
        );
        let st = p.stability.as_ref().unwrap();
        // Unstable points are explained and confirmed by time integration.
        if !st.stable {
            assert!(p.instability.is_some());
            assert_eq!(
                p.confirmed_by_integration,
                Some(true),
                "{} rpm",
                p.speed_rpm
            );
        }
    }
    // The only unstable grid speed is 1425 rpm, inside the narrow period-doubling tongue
    // where ω_x ≈ 2.5·Ω (3508/1425 = 2.46).
    let unstable: Vec<f64> = pts
        .iter()
        .filter(|p| !p.stable())
        .map(|p| p.speed_rpm)
        .collect();
    assert!(unstable.iter().all(|&v| v == 1425.0), "{unstable:?}");
    let folds = |pass| s.folds.iter().filter(|f| f.pass == pass).count();
    assert!(
        folds(Pass::Up) >= 3 && folds(Pass::Down) >= 3,
        "{:?}",
        s.folds
    );
    let jumps = |pass| {
        s.jumps
            .iter()
            .filter(|j| j.pass == pass)
            .map(|j| j.from_rpm)
            .collect::<Vec<_>>()
    };
    let (up, down) = (jumps(Pass::Up), jumps(Pass::Down));
    println!("up jumps {up:?}\ndown jumps {down:?}");
    assert!(up.len() >= 3 && down.len() >= 3);
    // Hysteresis: each up jump has a down jump of the same resonance at a lower speed
    // (softening contact: the resonances lean towards lower speeds).
    for u in &up {
        assert!(down.iter().any(|d| d < u && u - d < 0.1 * u), "{u}");
    }
}

/// The vertical twice super-harmonic peak of the healthy bearing sits at the study's 2345 rpm
/// (±2 rpm, refined between 25 rpm grid speeds) with |Y2| ≈ 0.97; the linearised estimates
/// are within 2 % of 4695 rpm (vertical) and 3564 rpm (horizontal).
#[test]
fn resonances_and_linear_estimates() {
    let (_, s) = run(Model::default(), 2000.0, 2700.0, 25.0, Direction::Up);
    let y2: Vec<_> = s
        .resonances
        .iter()
        .filter(|r| r.direction == 1 && r.harmonic == 2)
        .collect();
    assert_eq!(y2.len(), 1, "{:?}", s.resonances);
    let r = y2[0];
    println!(
        "Y2 peak: {:.2} rpm, |Y2| = {:.4}, linearised {:.1} rpm",
        r.speed_rpm, r.amplitude, r.linear_rpm
    );
    assert!((r.speed_rpm - 2345.0).abs() <= 2.0);
    assert!((r.amplitude - 0.97).abs() < 0.01);
    assert_eq!(r.kind, ResonanceKind::Superharmonic);
    let lin = &s.linear_estimates;
    let (x, y) = (&lin[0], &lin[1]);
    println!(
        "linearised: x {:.1} rpm ({:.3e} N/m), y {:.1} rpm ({:.3e} N/m)",
        x.primary_rpm, x.mean_stiffness_n_per_m, y.primary_rpm, y.mean_stiffness_n_per_m
    );
    assert!((y.primary_rpm / 4695.0 - 1.0).abs() < 0.02);
    assert!((x.primary_rpm / 3564.0 - 1.0).abs() < 0.02);
    // MODEL.md §10: horizontal ≈ 2.9e7 N/m, vertical ≈ 5.0e7 N/m (3 % for the rounding).
    assert!((x.mean_stiffness_n_per_m / 2.9e7 - 1.0).abs() < 0.03);
    assert!((y.mean_stiffness_n_per_m / 5.0e7 - 1.0).abs() < 0.03);
}

/// The refined peak is the amplitude's maximum on the branch to the refinement's bound: a scan
/// of |Y2| by fixed-speed solves every 0.002 rpm over ±0.2 rpm around the reported 2345 rpm
/// peak puts its largest value within 0.025 rpm (the bound) + one scan step of the reported
/// speed, and the reported amplitude is at least the scan's lowest within 0.025 rpm of the
/// scan's maximum (what a speed within the bound guarantees on a single peak).
#[test]
fn the_refined_peak_is_the_branch_maximum() {
    let model = Model::default();
    let (_, s) = run(model.clone(), 2000.0, 2700.0, 25.0, Direction::Up);
    let r = s
        .resonances
        .iter()
        .find(|r| r.direction == 1 && r.harmonic == 2)
        .expect("the Y2 peak");
    let scan: Vec<(f64, f64)> = (0..=200)
        .map(|i| {
            let p = r.speed_rpm - 0.2 + 0.002 * i as f64;
            let sol = solve(&SolveSpec::new(model.clone(), p), None).unwrap();
            assert!(sol.converged, "{p}");
            (p, sol.amplitudes(1)[1])
        })
        .collect();
    let best = scan
        .iter()
        .copied()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    let floor = scan
        .iter()
        .filter(|q| (q.0 - best.0).abs() <= 0.025)
        .fold(f64::INFINITY, |m, q| m.min(q.1));
    println!(
        "reported {:.4} rpm |Y2| {:.10}; scan {:.4} rpm |Y2| {:.10}, {floor:.10} within 0.025 rpm",
        r.speed_rpm, r.amplitude, best.0, best.1
    );
    assert!((best.0 - r.speed_rpm).abs() <= 0.025 + 0.002, "{best:?}");
    assert!(
        r.amplitude >= floor * (1.0 - 1e-10),
        "{} < {floor}",
        r.amplitude
    );
}

/// The defective bearing: every requested speed is answered; a converged unstable point says
/// why (with a time integration confirming it leaves the orbit), a non-converged one says why;
/// and converged stable points are real attractors — the RK transient from them stays on them.
#[test]
fn defective_sweep_is_honest() {
    let (pts, s) = run(
        Model::study_defective(),
        1000.0,
        6000.0,
        25.0,
        Direction::UpDown,
    );
    assert_eq!(pts.len(), 402);
    let mut stable = Vec::new();
    for p in &pts {
        if !p.converged {
            let why = p.reason.as_deref().unwrap();
            assert!(
                why.contains("no VC-periodic steady state") || why.contains("Newton"),
                "{why}"
            );
        } else if !p.stable() {
            assert!(p.instability.is_some());
        } else {
            stable.push(p);
        }
    }
    println!(
        "defective: {} stable, {} unstable, {} unanswered; {} folds, {} jumps",
        stable.len(),
        pts.iter().filter(|p| p.converged && !p.stable()).count(),
        s.failed_points,
        s.folds.len(),
        s.jumps.len()
    );
    assert!(stable.len() > 300);
    // Spot checks against the integrator. Where the a posteriori truncation estimate is small
    // the HB orbit must be the attractor: 3000 periods of RK from it (≈ e^{-66} of any
    // transient) stay within max(3e-3, 3η) of it (3e-3: the K = 8 truncation of the defect's
    // impulse, as in the solve test; 3η: the estimate's observed factor to the true error).
    let mut checked = 0;
    for p in stable.iter().step_by(23) {
        let eta = p.truncation_estimate.unwrap();
        if eta > 5e-3 {
            continue;
        }
        let nd = Nondim::new(&Model::study_defective(), p.speed_rpm);
        let st = solve::state_at_zero(&p.coefficients, p.harmonics);
        let ss = rk::steady_state_brute_force(
            &nd,
            st,
            p.harmonics,
            1024,
            1e-10,
            3000,
            RkOptions::default(),
        )
        .unwrap();
        let d = p
            .coefficients
            .iter()
            .zip(&ss.coefficients)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        println!("{} rpm: η = {eta:.2e}, |HB − RK| = {d:.2e}", p.speed_rpm);
        assert!(
            d < (3e-3f64).max(3.0 * eta),
            "{} rpm: {d:e} (η {eta:e})",
            p.speed_rpm
        );
        checked += 1;
    }
    assert!(checked >= 8, "{checked}");
}

/// The AFT-sampled monodromy (used along sweeps) against the RK variational equations at
/// rtol 1e-10: the sample-and-hold stiffness differs from the exact one by O(h²) ≈ 4e-5 in
/// the multipliers; 2e-4 bounds it.
#[test]
fn aft_monodromy_matches_rk_variational() {
    for model in [Model::default(), Model::study_defective()] {
        for rpm in [2345.0, 4055.0] {
            let s = solve(&SolveSpec::new(model.clone(), rpm), None).unwrap();
            let mut hb = Hb::new(&s.nondim, 8, 1024);
            let a = stability_from_monodromy(&hb.monodromy(&s.coefficients)).unwrap();
            let m = rk::monodromy(&s.nondim, s.initial_state(), RkOptions::default()).unwrap();
            let b = stability_from_monodromy(&m).unwrap();
            let d = (a.max_floquet_multiplier - b.max_floquet_multiplier).abs();
            println!(
                "{rpm} rpm defect={}: AFT {:.6} RK {:.6}",
                model.defect.is_some(),
                a.max_floquet_multiplier,
                b.max_floquet_multiplier
            );
            assert!(d < 2e-4, "{d}");
        }
    }
}

/// ∂R/∂rpm (analytic, from the scaling of ζ, κ, w with speed) against a central difference
/// of the residual in speed (step 1e-3 rpm: truncation ~1e-9, round-off ~1e-11).
#[test]
fn speed_derivative_matches_finite_difference() {
    let model = Model::study_defective();
    let rpm = 3300.0;
    let s = solve(&SolveSpec::new(model.clone(), rpm), None).unwrap();
    let z = &s.coefficients;
    let mut hb = Hb::new(&Nondim::new(&model, rpm), 8, 1024);
    let dim = z.len();
    let mut r = vec![0.0; dim];
    hb.evaluate(z, &mut r, None);
    let mut d = vec![0.0; dim];
    hb.residual_speed_derivative(z, &r, rpm, &mut d);
    let h = 1e-3;
    let mut rp = vec![0.0; dim];
    let mut rm = vec![0.0; dim];
    hb.set_speed(&Nondim::new(&model, rpm + h));
    hb.evaluate(z, &mut rp, None);
    hb.set_speed(&Nondim::new(&model, rpm - h));
    hb.evaluate(z, &mut rm, None);
    for i in 0..dim {
        let fd = (rp[i] - rm[i]) / (2.0 * h);
        assert!(
            (fd - d[i]).abs() < 1e-7 * (1.0 + d[i].abs()),
            "{i}: {fd} vs {}",
            d[i]
        );
    }
}

/// The observer sees each point as it is solved; raising the flag stops the sweep between
/// points with `Cancelled`.
#[test]
fn observer_and_cancellation() {
    let spec = SweepSpec {
        model: Model::default(),
        options: SolverOptions::default(),
        from_rpm: 3000.0,
        to_rpm: 4000.0,
        step_rpm: 10.0,
        direction: Direction::Up,
    };
    let cancel = AtomicBool::new(false);
    let mut seen = 0;
    let r = sweep::sweep(
        &spec,
        &mut |_p: &SweepPoint| {
            seen += 1;
            if seen == 3 {
                cancel.store(true, Ordering::Relaxed);
            }
        },
        &cancel,
    );
    assert!(matches!(r, Err(EngineError::Cancelled)));
    assert!((3..=4).contains(&seen), "{seen}");
}

/// On more threads (the requested speeds' solves, the resonance refinements and the attractor
/// characterisations on helpers) a sweep hands the observer the same points in the same order,
/// bit for bit, and the same summary, as on one: the healthy up_down sweep through its folds,
/// jumps and refined peaks, and the defective one through its 3040–3070 rpm points without a
/// stable periodic orbit (characterised: the helpers did that work too). Raising the flag
/// while the helpers hold characterisations stops the sweep with `Cancelled`, without a hang,
/// and no point after the flag's reaches the observer.
#[test]
fn helper_threads_change_nothing_but_the_wall_time() {
    let spec = SweepSpec {
        model: Model::study_defective(),
        options: SolverOptions::default(),
        from_rpm: 3000.0,
        to_rpm: 3100.0,
        step_rpm: 10.0,
        direction: Direction::UpDown,
    };
    let on = |spec: &SweepSpec, threads: usize| {
        let cancel = AtomicBool::new(false);
        let mut pts = Vec::new();
        let s = sweep::sweep_on(
            spec,
            &mut |p: &SweepPoint| pts.push(p.clone()),
            &cancel,
            threads,
        )
        .unwrap();
        (pts, s)
    };
    // The healthy run-up and run-down through their folds, jumps and peaks: the helpers
    // solve the requested speeds.
    let healthy = SweepSpec {
        model: Model::default(),
        from_rpm: 1500.0,
        to_rpm: 6000.0,
        ..spec.clone()
    };
    let (h1, hs1) = on(&healthy, 1);
    let (h2, hs2) = on(&healthy, 2);
    assert_eq!(h1.len(), 902);
    assert!(hs1.jumps.len() >= 4 && hs1.resonances.len() >= 4, "{hs1:?}");
    assert_eq!(h1, h2);
    assert_eq!(hs1, hs2);

    let (one, s1) = on(&spec, 1);
    let (three, s3) = on(&spec, 3);
    let characterised = one.iter().filter(|p| p.attractor.is_some()).count();
    assert!(characterised >= 4, "{characterised} points characterised");
    assert_eq!(one.len(), 22);
    assert_eq!(s1.points, one.len());
    // `PartialEq` on f64 fields: bit for bit (no NaN among the compared values, or the
    // points would differ from themselves; checked first).
    assert_eq!(one, one.clone());
    assert_eq!(one, three);
    assert_eq!(s1, s3);

    let cancel = AtomicBool::new(false);
    let mut seen = Vec::new();
    let r = sweep::sweep_on(
        &spec,
        &mut |p: &SweepPoint| {
            seen.push(p.speed_rpm);
            if p.attractor.is_some() {
                cancel.store(true, Ordering::Relaxed);
            }
        },
        &cancel,
        3,
    );
    assert!(matches!(r, Err(EngineError::Cancelled)), "{r:?}");
    let first = one.iter().position(|p| p.attractor.is_some()).unwrap();
    assert_eq!(seen.len(), first + 1, "{seen:?}");
}

#[test]
fn sweep_validation_names_fields() {
    let mut spec = SweepSpec {
        model: Model::default(),
        options: SolverOptions::default(),
        from_rpm: 3000.0,
        to_rpm: 2000.0,
        step_rpm: 10.0,
        direction: Direction::Up,
    };
    assert_eq!(spec.validate().unwrap_err().field(), Some("to_rpm"));
    spec.to_rpm = 4000.0;
    spec.step_rpm = 0.0;
    assert_eq!(spec.validate().unwrap_err().field(), Some("step_rpm"));
    spec.step_rpm = 1e-3;
    assert_eq!(spec.validate().unwrap_err().field(), Some("step_rpm"));
}

fn all_converged(pts: &[SweepPoint]) {
    for p in pts {
        assert!(
            p.converged,
            "{:?} {} rpm: {:?}",
            p.pass, p.speed_rpm, p.reason
        );
    }
}

/// Just past the defective run-up's 4310.7 rpm fold the resonance's upper branch is the only
/// stable orbit, and each continuation of the cold start (from the static equilibrium, in
/// damping, in defect depth) ends on a fold of its own: the cold solve lands by a time
/// integration from rest instead (route `integration`; it used to answer "not converged" at
/// 4320–4400 rpm). Checked three ways: it is the orbit the run-up reaches by continuation and
/// its jump (an independent path), the RK period map's fixed point by shooting from its state
/// lies within the robustness table's bound of it, and its Floquet multipliers are inside the
/// unit circle. The up_down sweep's run-down starts from the run-up's answer at the top
/// speed: it used to take the continuation's last point, a step beyond the top speed, so it
/// fell back to a cold solve there, which fails at 1500 rpm (and failed at 4320–4400) and so
/// lost the whole run-down.
#[test]
fn cold_solve_past_a_fold_lands_by_integration_and_the_run_down_starts_from_the_run_up() {
    let model = Model::study_defective();
    let (pts, _) = run(model.clone(), 4300.0, 4350.0, 10.0, Direction::UpDown);
    assert_eq!(pts.len(), 12);
    all_converged(&pts);
    let at = |pass: Pass| {
        pts.iter()
            .find(|p| p.pass == pass && p.speed_rpm == 4350.0)
            .unwrap()
    };
    let (up, down) = (at(Pass::Up), at(Pass::Down));
    let size = up.coefficients.iter().fold(1.0f64, |m, v| m.max(v.abs()));
    // The run-down's first point is Newton (tolerance 1e-12 relative) from the run-up's orbit.
    assert!(common::max_diff(&up.coefficients, &down.coefficients) <= 1e-10 * size);

    let sol = solve(&SolveSpec::new(model.clone(), 4350.0), None).unwrap();
    assert!(sol.converged, "{:?}", sol.termination);
    assert_eq!(sol.route, solve::Route::Integration);
    // Both are Newton-converged to 1e-12 relative on the same orbit; the lower branch at
    // 4300 rpm is O(1) away (|Y1| 3.2 against 7.1).
    let d = common::max_diff(&sol.coefficients, &up.coefficients);
    assert!(d <= 1e-8 * size, "cold landing vs run-up: {d:e}");
    let nd = Nondim::new(&model, 4350.0);
    let sh = rk::shooting(
        &nd,
        sol.initial_state(),
        sol.harmonics,
        1024,
        solve::RK_STEADY_TOL,
        30,
        RkOptions::default(),
    )
    .unwrap();
    assert!(sh.converged);
    let eta = sol.truncation_estimate.unwrap();
    let d = common::max_diff(&sh.coefficients, &sol.coefficients);
    // The robustness table's bound: 3 η, at least 1e-6 of the orbit's size.
    assert!(
        d <= (3.0 * eta).max(1e-6 * size),
        "HB vs shooting: {d:e}, eta {eta:e}"
    );
    let st = stability_from_monodromy(&sh.monodromy).unwrap();
    assert!(st.stable, "max |mu| {}", st.max_floquet_multiplier);

    // At 1500 rpm no cold route lands (the motion from rest goes elsewhere): the run-down of
    // 1470→1500 rpm has the run-up's answer at 1500 rpm to start from, or nothing.
    let cold = solve(&SolveSpec::new(model.clone(), 1500.0), None).unwrap();
    assert!(!cold.converged);
    let (pts, _) = run(model, 1470.0, 1500.0, 10.0, Direction::UpDown);
    assert_eq!(pts.len(), 8);
    all_converged(&pts);
    let (up, down) = (&pts[3], &pts[4]);
    assert_eq!(
        (up.pass, up.speed_rpm, down.pass, down.speed_rpm),
        (Pass::Up, 1500.0, Pass::Down, 1500.0)
    );
    let size = up.coefficients.iter().fold(1.0f64, |m, v| m.max(v.abs()));
    assert!(common::max_diff(&up.coefficients, &down.coefficients) <= 1e-10 * size);
}
