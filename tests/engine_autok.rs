//! `truncation_tolerance` (src/engine/autok.rs): K raised until the HB truncation estimate is
//! below the tolerance, checked against the time integration (shooting on the RK period map,
//! an independent method), for one solve and along the defective sweep 1000→6000 rpm.

use bearing::engine::autok::next_harmonics;
use bearing::engine::model::{Model, SolverOptions, MAX_HARMONICS};
use bearing::engine::solve::{solve, Guess, Method, Solution, SolveSpec};
use bearing::engine::sweep::{sweep, Direction, SweepPoint, SweepSpec};
use bearing::engine::EngineError;
use std::sync::atomic::AtomicBool;

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
}

fn with_tolerance(rpm: f64, tol: Option<f64>) -> SolveSpec {
    let mut s = SolveSpec::new(Model::study_defective(), rpm);
    s.options.truncation_tolerance = tol;
    s
}

/// The RK reference of an HB orbit: shooting (Newton on the Dormand–Prince period map at rtol
/// 1e-10) from the orbit's state, its last period projected on the same `k` harmonics of
/// `Ω/ν`. Its own error is ~5e-8 (solve.rs `RK_STEADY_TOL`), far below the 1e-3 checked.
fn shooting(model: &Model, rpm: f64, k: usize, n: usize, period: usize, z: &[f64]) -> Solution {
    let mut s = SolveSpec::new(model.clone(), rpm);
    s.method = Method::Shooting;
    s.options = SolverOptions {
        harmonics: k,
        samples: n,
        period,
        ..Default::default()
    };
    let rk = solve(
        &s,
        Some(Guess {
            coefficients: z,
            harmonics: k,
            slope: None,
        }),
    )
    .unwrap();
    assert!(rk.converged, "shooting did not converge at {rpm} rpm");
    rk
}

/// The check the issue asks for: |HB − RK| over every coefficient within 3× the estimate.
/// The estimate is the amplitude of the first dropped harmonics; the error the retained ones
/// carry is their aliasing back through the contact force, of the same order or smaller. The
/// floor 1e-6 covers the reference's own error (≤ 5e-8) with room.
fn within_three_estimates(what: &str, d: f64, e: f64) {
    println!(
        "{what}: max |HB − RK| = {d:.3e}, estimate {e:.3e}, ratio {:.2}",
        d / e
    );
    assert!(d <= 3.0 * e.max(1e-6), "{what}: {d:.3e} > 3 × {e:.3e}");
}

#[test]
fn without_the_option_the_answer_is_the_studys_k8() {
    let a = solve(&with_tolerance(4055.0, None), None).unwrap();
    assert_eq!(a.harmonics, 8);
    // 4055 rpm: K = 8 leaves an estimate of ~4e-3 (README), so 1e-3 must raise K.
    assert!(a.truncation_estimate.unwrap() > 1e-3);
    let b = solve(&with_tolerance(4055.0, Some(1e-3)), None).unwrap();
    assert!(b.converged);
    assert!(b.harmonics > 8, "K {}", b.harmonics);
    let e = b.truncation_estimate.unwrap();
    assert!(e <= 1e-3, "{e}");
    // The first rung of the ladder that meets the tolerance: the one below it does not.
    let below = (8..b.harmonics)
        .filter(|&k| next_harmonics(k) == Some(b.harmonics))
        .max()
        .unwrap();
    let mut s = with_tolerance(4055.0, None);
    s.options.harmonics = below;
    let c = solve(&s, None).unwrap();
    assert!(c.truncation_estimate.unwrap() > 1e-3, "K {below}: {c:?}");
    // The route is the first rung's (how the branch was reached), stability on request.
    assert_eq!(b.route, a.route);
    let mut s = with_tolerance(4055.0, Some(1e-3));
    s.stability = true;
    let st = solve(&s, None).unwrap().stability.unwrap();
    assert!(st.stable, "{st:?}");
}

#[test]
fn solves_meet_the_rk_reference_within_three_estimates() {
    let model = Model::study_defective();
    // Below 2000 rpm (1200, 1700: estimates 1.5e-2 and 1.4e-2 at K = 8) and above.
    for rpm in [1200.0, 1700.0, 2500.0, 4055.0, 5500.0] {
        let sol = solve(&with_tolerance(rpm, Some(1e-3)), None).unwrap();
        assert!(sol.converged, "{rpm}: {:?}", sol.termination);
        let e = sol.truncation_estimate.unwrap();
        assert!(e <= 1e-3, "{rpm}: estimate {e}");
        let n = sol.nondim.period;
        let rk = shooting(
            &model,
            rpm,
            sol.harmonics,
            1024.max(16 * sol.harmonics),
            n,
            &sol.coefficients,
        );
        let d = max_diff(&sol.coefficients, &rk.coefficients);
        within_three_estimates(&format!("{rpm} rpm, K {}", sol.harmonics), d, e);
    }
}

#[test]
fn the_bound_and_bad_values_are_named() {
    // 1e-6 at 1000 rpm needs more than K = 128: a numerical failure (422) naming the figures.
    let e = solve(&with_tolerance(1000.0, Some(1e-6)), None).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, EngineError::Numerical(_)), "{e:?}");
    assert!(msg.contains("truncation_tolerance 1e-6"), "{msg}");
    assert!(msg.contains(&format!("harmonics {MAX_HARMONICS}")), "{msg}");
    assert!(msg.contains("MAX_HARMONICS"), "{msg}");
    for bad in [0.0, -1e-3, 0.5, 1e-12, f64::NAN, f64::INFINITY] {
        let e = solve(&with_tolerance(4055.0, Some(bad)), None).unwrap_err();
        assert_eq!(e.field(), Some("truncation_tolerance"), "{bad}: {e}");
    }
    let mut s = with_tolerance(4055.0, Some(1e-3));
    s.method = Method::Rk;
    let e = solve(&s, None).unwrap_err();
    assert_eq!(e.field(), Some("truncation_tolerance"), "{e}");
}

/// The must-show: the defective sweep 1000→6000 rpm at 10 rpm, up and down, with
/// `truncation_tolerance = 1e-3`: every converged point within it, K adapting along the range
/// (raised below ~4400 rpm, back to 8 where the estimate allows), and points spot-checked
/// against the RK reference at five speeds, two below 2000 rpm.
#[test]
fn the_defective_sweep_meets_the_tolerance_everywhere() {
    let tol = 1e-3;
    let mut spec = SweepSpec {
        model: Model::study_defective(),
        options: SolverOptions::default(),
        from_rpm: 1000.0,
        to_rpm: 6000.0,
        step_rpm: 10.0,
        direction: Direction::UpDown,
    };
    spec.options.truncation_tolerance = Some(tol);
    let mut pts: Vec<SweepPoint> = Vec::new();
    let cancel = AtomicBool::new(false);
    let summary = sweep(&spec, &mut |p| pts.push(p.clone()), &cancel).unwrap();
    assert_eq!(summary.points, 1002);
    let mut ks = Vec::new();
    for p in &pts {
        assert_eq!(p.coefficients.len(), 2 * (2 * p.harmonics + 1));
        if !p.converged {
            // No orbit: the attractor is the answer, there is nothing to truncate.
            assert!(p.attractor.is_some() || p.reason.is_some(), "{p:?}");
            continue;
        }
        let e = p
            .truncation_estimate
            .expect("a converged point has an estimate");
        assert!(
            e <= tol,
            "{} rpm {:?}: estimate {e:.3e} at K {} ({:?})",
            p.speed_rpm,
            p.pass,
            p.harmonics,
            p.reason
        );
        ks.push((p.speed_rpm, p.period, p.harmonics));
    }
    // K adapts: above 8 at low speed, 8 again somewhere in 4400–4700 rpm where the estimate
    // at K = 8 is below 1e-3 (~9e-4), and never more than needed: the most any point used.
    let kmax = ks.iter().map(|k| k.2).max().unwrap();
    println!("K used: up to {kmax}");
    assert!(ks.iter().any(|&(s, nu, k)| s < 2000.0 && nu == 1 && k > 8));
    assert!(ks
        .iter()
        .any(|&(s, nu, k)| (4400.0..4700.0).contains(&s) && nu == 1 && k == 8));
    assert!(kmax < MAX_HARMONICS);
    // Spot checks against the RK reference (shooting from the point's orbit).
    let checks = [1200.0, 1700.0, 2500.0, 4050.0, 5500.0];
    for s in checks {
        let p = pts
            .iter()
            .find(|p| (p.speed_rpm - s).abs() < 1e-9 && p.converged && p.stable())
            .unwrap_or_else(|| panic!("no stable point at {s} rpm"));
        let n = 1024 * p.period;
        let rk = shooting(
            &spec.model,
            s,
            p.harmonics,
            n.max(16 * p.harmonics),
            p.period,
            &p.coefficients,
        );
        let d = max_diff(&p.coefficients, &rk.coefficients);
        within_three_estimates(
            &format!(
                "sweep {s} rpm {:?}, period {}, K {}",
                p.pass, p.period, p.harmonics
            ),
            d,
            p.truncation_estimate.unwrap(),
        );
    }
}
