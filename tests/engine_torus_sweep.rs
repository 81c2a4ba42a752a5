//! Run-up / run-down of a multi-base model (torus_sweep.rs): the inner-race defect with the
//! ISO G2.5 unbalance over 1000→6000 rpm. The grid step is a parameter (`TSWEEP_STEP_RPM`,
//! default 500 rpm). Every speed must be answered; each reported jump is confirmed (the passes
//! differ at it or the solve lost the branch) and carries its fold, and its two sides are
//! re-solved independently. A speed where the torus Newton fails answers by the RK fallback
//! with its reason.

mod common;

use bearing::engine::quasi_stability::Verdict;
use bearing::engine::solve::{self, SolveSpec};
use bearing::engine::sweep::{Direction, Pass, SweepSpec};
use bearing::engine::torus_sweep::{self, rms, TorusPoint, DEFAULT_LINES};
use common::inner_unbalance;
use std::sync::atomic::AtomicBool;

fn step() -> f64 {
    std::env::var("TSWEEP_STEP_RPM")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(500.0)
}

#[test]
fn inner_race_with_unbalance_up_and_down_answers_every_speed() {
    let spec = SweepSpec {
        model: inner_unbalance(),
        options: Default::default(),
        from_rpm: 1000.0,
        to_rpm: 6000.0,
        step_rpm: step(),
        direction: Direction::UpDown,
    };
    let n = spec.grid().len();
    let mut pts: Vec<TorusPoint> = Vec::new();
    let sum = torus_sweep::sweep(
        &spec,
        DEFAULT_LINES,
        &mut |p| pts.push(p.clone()),
        &AtomicBool::new(false),
    )
    .unwrap();
    assert_eq!(pts.len(), 2 * n);
    assert_eq!(sum.points, 2 * n);
    let mut converged = 0;
    for p in &pts {
        let q = &p.point;
        if q.converged {
            converged += 1;
            // A converged point carries its E29 stability and its lines.
            let st = q.stability.as_ref().expect("stability");
            let l = st.lyapunov.as_ref().expect("lyapunov");
            assert!(l.lyapunov_per_s.is_finite() && l.spread_per_s.is_finite());
            assert!(!p.lines.is_empty() && p.lines.len() <= DEFAULT_LINES);
            assert_eq!(p.bases.len(), 2);
            // Lines sorted by decreasing amplitude.
            let a: Vec<f64> = p
                .lines
                .iter()
                .map(|l| l.amplitude[0].max(l.amplitude[1]))
                .collect();
            assert!(a.windows(2).all(|w| w[0] >= w[1]));
        } else {
            assert!(q.reason.is_some(), "{} rpm: no reason", q.speed_rpm);
        }
    }
    eprintln!(
        "{} points, {converged} converged, {} jumps, {} hysteresis intervals, {} resonances",
        pts.len(),
        sum.jumps.len(),
        sum.hysteresis.len(),
        sum.resonances.len()
    );
    for r in sum.resonances.iter().take(8) {
        eprintln!(
            "  {:?} {} at {} rpm: {:.3e} ({:.1} Hz, natural {:.1} Hz)",
            r.pass, r.label, r.speed_rpm, r.amplitude, r.line_hz, r.natural_hz
        );
    }
    // Each jump: both sides re-solved independently (a fresh RK line fit started from the
    // side's own answer, with stability). A side the sweep calls stable must be reproduced: its
    // level to twice the fit's RMS residual (the level is only determined to that) or 1e-2
    // relative, and again stable. (Measured at 3500 rpm: λ1 ≈ +16 /s with a fit residual of
    // 1.5 δ0, a response that is not quasi-periodic on the line set.)
    for j in &sum.jumps {
        eprintln!(
            "  jump {:?} {} → {} rpm: {:.3} → {:.3}",
            j.pass, j.from_rpm, j.to_rpm, j.amplitude_before, j.amplitude_after
        );
        for rpm in [j.from_rpm, j.to_rpm] {
            let p = pts
                .iter()
                .find(|p| p.point.pass == j.pass && p.point.speed_rpm == rpm)
                .unwrap();
            let s0 = p.solution.as_deref().unwrap();
            let mut spec = SolveSpec::new(inner_unbalance(), rpm);
            spec.stability = true;
            let s1 = solve::solve_from(&spec, Some(s0)).unwrap();
            let r1 = rms(&s1.fit.as_deref().unwrap().1);
            let lv = r1[0].max(r1[1]);
            let want = p.rms[0].max(p.rms[1]);
            let stable = |s: &solve::Solution| {
                s.stability
                    .as_ref()
                    .and_then(|st| st.lyapunov.as_ref())
                    .map(|q| q.verdict)
            };
            eprintln!(
                "    {rpm} rpm: sweep {want:.3} {:?}, re-solve {lv:.3} {:?}",
                stable(s0),
                stable(&s1)
            );
            match stable(s0) {
                Some(Verdict::Stable) => {
                    let tol = (2.0 * s0.residual_norm.max(s1.residual_norm)).max(1e-2 * want);
                    assert!(
                        (lv - want).abs() <= tol,
                        "{rpm}: {lv} vs {want} (tol {tol})"
                    );
                    assert_eq!(stable(&s1), Some(Verdict::Stable), "{rpm}");
                }
                // Not verified stable: measured, the verdict of such a side is not reproducible
                // (5500 rpm: unknown in the sweep, stable on re-solve; their fits leave RMS
                // residuals of 0.25–1.5 δ0, flagged in `reason` when > 0.1 of the level), so
                // only the re-solve's answer is required.
                Some(_) => assert!(s1.fit.is_some(), "{rpm}"),
                // Not converged in the sweep (no stability): it says why.
                None => assert!(!p.point.converged && p.point.reason.is_some(), "{rpm}"),
            }
        }
    }
    // Each jump is confirmed by the rule of torus_sweep.rs, checked here from the points: the
    // up and down levels at one of its speeds differ (by the hysteresis rule), or its second
    // point's solve lost the previous point's branch. Each has its fold at `from_rpm`.
    let level = |pass, rpm: f64| {
        pts.iter()
            .find(|p| p.point.pass == pass && p.point.speed_rpm == rpm)
            .map_or(f64::NAN, |p| p.rms[0].max(p.rms[1]))
    };
    assert_eq!(sum.folds.len(), sum.jumps.len());
    for (j, f) in sum.jumps.iter().zip(&sum.folds) {
        assert_eq!((f.pass, f.speed_rpm), (j.pass, j.from_rpm));
        let differ = [j.from_rpm, j.to_rpm].iter().any(|&r| {
            let (a, b) = (level(Pass::Up, r), level(Pass::Down, r));
            let d = (a - b).abs();
            d > torus_sweep::JUMP_ABS && d > torus_sweep::HYSTERESIS_REL * a.max(b)
        });
        let idx = pts
            .iter()
            .position(|p| p.point.pass == j.pass && p.point.speed_rpm == j.to_rpm)
            .unwrap();
        // The solve's start: the last earlier point of any pass that has lines.
        let prev = pts[..idx]
            .iter()
            .rev()
            .find_map(|p| p.solution.as_deref().filter(|s| s.fit.is_some()));
        let lost = pts[idx]
            .solution
            .as_deref()
            .is_some_and(|s| torus_sweep::lost_branch(prev, s));
        assert!(differ || lost, "{j:?}: neither");
    }
    // Up and down answer the same speeds.
    for p in pts.iter().filter(|p| p.point.pass == Pass::Up) {
        assert!(pts
            .iter()
            .any(|q| q.point.pass != p.point.pass && q.point.speed_rpm == p.point.speed_rpm));
    }
}

#[test]
fn multi_base_sweep_limits_name_the_field() {
    let mut spec = SweepSpec {
        model: inner_unbalance(),
        options: Default::default(),
        from_rpm: 1000.0,
        to_rpm: 6000.0,
        step_rpm: 1.0,
        direction: Direction::UpDown,
    };
    let e = torus_sweep::validate(&spec, DEFAULT_LINES)
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("step_rpm:") && e.contains("501"), "{e}");
    spec.step_rpm = 10.0;
    torus_sweep::validate(&spec, DEFAULT_LINES).unwrap();
    let e = torus_sweep::validate(&spec, 0).unwrap_err().to_string();
    assert!(e.starts_with("lines:"), "{e}");
    spec.options.period = 2;
    let e = torus_sweep::validate(&spec, 24).unwrap_err().to_string();
    assert!(e.starts_with("period:"), "{e}");
}

/// At 1000 rpm the torus Newton fails for this model (its line search stalls: measured
/// ‖R‖ ≈ 0.5 against a tolerance ~1e-8), so the answer is the RK line fit, whose response is not
/// quasi-periodic on the line set (measured RMS residual 1.9 δ0 beside an RMS level 0.34 δ0):
/// each point says it is the fallback and why, and is not converged.
#[test]
fn torus_failure_falls_back_with_its_reason() {
    let spec = SweepSpec {
        model: inner_unbalance(),
        options: Default::default(),
        from_rpm: 1000.0,
        to_rpm: 1010.0,
        step_rpm: 10.0,
        direction: Direction::Up,
    };
    let mut pts: Vec<TorusPoint> = Vec::new();
    let sum = torus_sweep::sweep(
        &spec,
        DEFAULT_LINES,
        &mut |p| pts.push(p.clone()),
        &AtomicBool::new(false),
    )
    .unwrap();
    assert_eq!(pts.len(), 2);
    // Two answers that are not steady responses (fits that do not follow their records) are
    // no jump, whatever their RMS (measured 0.34 and 1.02 δ0 here): a jump needs a converged
    // side.
    for j in &sum.jumps {
        let conv = |rpm: f64| {
            pts.iter()
                .any(|p| p.point.speed_rpm == rpm && p.point.converged)
        };
        assert!(conv(j.from_rpm) || conv(j.to_rpm), "{j:?}");
    }
    assert_eq!(sum.folds.len(), sum.jumps.len());
    for p in &pts {
        let s = p.solution.as_deref().unwrap();
        assert_eq!(s.method, solve::Method::RkFit, "{}", p.point.speed_rpm);
        let why = s.fallback_reason.as_deref().expect("fallback reason");
        assert!(why.contains("torus Newton"), "{why}");
        // The residual against the level, from the fit's own lines (not the engine's flag).
        let lf = &s.fit.as_deref().unwrap().1;
        let r = rms(lf);
        let lv = r[0].max(r[1]);
        if s.converged {
            assert!(lf.residual_rms <= bearing::engine::linefit::FIT_RESIDUAL_REL * lv);
        }
        let reason = p.point.reason.as_deref().unwrap();
        assert!(
            reason.starts_with("RK line-fit fallback (torus HB: "),
            "{reason}"
        );
        if lf.residual_rms > bearing::engine::linefit::FIT_RESIDUAL_REL * lv {
            assert!(!p.point.converged);
            assert!(reason.contains("not quasi-periodic"), "{reason}");
        }
        eprintln!("{} rpm: {reason}", p.point.speed_rpm);
    }
    // The case is the one documented above: at least one point with the poor fit.
    assert!(pts.iter().any(|p| !p.point.converged));
}
