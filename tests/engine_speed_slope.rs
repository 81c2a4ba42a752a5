//! The speed slope `dz/drpm` a converged HB solve keeps (`Solution::speed_slope`, the implicit
//! function theorem with Newton's last factorisation) against central differences of cold
//! solves, and the warm start from the first-order predictor it gives (`Guess::slope`, the
//! server cache's warm start) against the cold answer.

use bearing::engine::solve::{solve, Guess, SolveSpec};
use bearing::engine::Model;

fn cold(model: &Model, rpm: f64) -> bearing::engine::solve::Solution {
    let s = solve(&SolveSpec::new(model.clone(), rpm), None).expect("solves");
    assert!(s.converged, "{rpm} rpm converges cold");
    s
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// `dz/drpm` against `(z(p + h) − z(p − h)) / 2h`, h = 1 rpm. The slope is solved with the
/// factorisation Newton held at its end, which after a cold two-grid start is the coarse grid's
/// Jacobian (its stiffness harmonics alias at ~1e-3 relative, `Hb::newton_two_grid`), so the
/// slope is good to ~1e-3 of its size, not to round-off: 1e-3 of its largest entry is the bound
/// (observed 1.5e-5 – 1.1e-4; the central difference's own error is smaller: between h = 0.25 and
/// 1 rpm that difference moves by at most 12 %, at 5200 rpm). A slope with a wrong sign, scale or
/// harmonic ordering misses by O(1).
#[test]
fn speed_slope_matches_central_differences_of_cold_solves() {
    for (name, model, rpm) in [
        ("defective", Model::study_defective(), 4055.0),
        ("healthy", Model::default(), 3000.0),
        ("defective", Model::study_defective(), 5200.0),
    ] {
        let mid = cold(&model, rpm);
        let slope = mid
            .speed_slope
            .clone()
            .expect("an HB solve keeps its slope");
        let (lo, hi) = (cold(&model, rpm - 1.0), cold(&model, rpm + 1.0));
        let fd: Vec<f64> = hi
            .coefficients
            .iter()
            .zip(&lo.coefficients)
            .map(|(a, b)| (a - b) / 2.0)
            .collect();
        let scale = slope.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let d = max_diff(&slope, &fd);
        assert!(
            scale > 1e-6,
            "{name} {rpm}: the orbit moves with the speed ({scale:e})"
        );
        assert!(
            d <= 1e-3 * scale,
            "{name} {rpm} rpm: slope vs central difference {d:e} (largest slope entry {scale:e})"
        );
    }
}

/// From the 10 rpm neighbour with its slope, Newton lands on the cold solve's orbit (to the
/// solves' own round-off, cond(J) × 1e-13 ≈ 1e-9; observed ~1e-13) in fewer iterations than
/// from the neighbour's orbit alone; a neighbour 300 rpm away (the predictor's residual beyond
/// the warm bound) falls back to the plain warm start and still lands.
#[test]
fn a_warm_start_from_the_slope_lands_on_the_cold_orbit() {
    let model = Model::study_defective();
    let target = SolveSpec::new(model.clone(), 4055.0);
    let reference = cold(&model, 4055.0);
    for (from, fewer) in [(4045.0, true), (4065.0, true), (3755.0, false)] {
        let prev = cold(&model, from);
        let plain = Guess {
            coefficients: &prev.coefficients,
            harmonics: prev.harmonics,
            slope: None,
        };
        let a = solve(&target, Some(plain)).expect("solves");
        let b = solve(&target, Some(Guess::from_solution(&prev))).expect("solves");
        for (what, s) in [("plain", &a), ("slope", &b)] {
            assert!(s.converged, "from {from}, {what}: converged");
            let d = max_diff(&s.coefficients, &reference.coefficients);
            assert!(d <= 1e-9, "from {from}, {what}: {d:e} from the cold orbit");
        }
        if fewer {
            assert!(
                b.iterations < a.iterations,
                "from {from}: {} iterations with the slope, {} without",
                b.iterations,
                a.iterations
            );
        }
        assert!(b.speed_slope.is_some(), "a warm solve keeps its own slope");
    }
}
