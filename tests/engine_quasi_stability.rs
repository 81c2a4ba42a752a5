//! E29: the largest Lyapunov exponent along an answer's signal (quasi_stability.rs), against
//! independent references: the Floquet multipliers of the study's d = 1 orbits (monodromy of
//! the RK variational equations, rk.rs) and, for a multi-base answer, two nearby RK
//! trajectories of the full nonlinear system (a finite-difference Benettin).

mod common;

use bearing::engine::model::Model;
use bearing::engine::quasi_stability::{self, QuasiOptions, Verdict, START_TANGENT};
use bearing::engine::rk::{Integrator, RkOptions};
use bearing::engine::solve::{self, SolveSpec};
use common::inner_unbalance;
use std::f64::consts::PI;

const TAU: f64 = 2.0 * PI;

/// The same estimator as quasi_stability (least-squares slope of the cumulative log growth).
fn slope(y: &[f64]) -> f64 {
    let n = y.len() as f64;
    let mx = (n - 1.0) / 2.0;
    let my = y.iter().sum::<f64>() / n;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (i, v) in y.iter().enumerate() {
        sxy += (i as f64 - mx) * (v - my);
        sxx += (i as f64 - mx).powi(2);
    }
    sxy / sxx
}

#[test]
fn d1_exponent_is_the_floquet_multiplier() {
    for (defective, rpm) in [(false, 4055.0), (true, 4055.0), (true, 2345.0)] {
        let model = if defective {
            Model::study_defective()
        } else {
            Model::default()
        };
        let mut spec = SolveSpec::new(model, rpm);
        spec.stability = true;
        let sol = solve::solve(&spec, None).unwrap();
        assert!(sol.converged);
        let mu = sol.stability.as_ref().unwrap().max_floquet_multiplier;
        let q = quasi_stability::of_solution(&sol, &QuasiOptions::default()).unwrap();
        let t_vc = TAU / sol.nondim.omega;
        let (want, got, spread) = (mu.ln(), q.lyapunov_per_s * t_vc, q.spread_per_s * t_vc);
        eprintln!(
            "defective {defective} {rpm} rpm: ln|μ| {want:.6e}, λ1·T {got:.6e}, spread·T {spread:.2e}"
        );
        // The estimate is within its own stated spread of the exact multiplier, plus 1e-4·|ln μ|
        // for the two integrations (RK4 on 512 steps a period here, DP5 at rtol 1e-9 there).
        assert!(
            (got - want).abs() <= spread + 1e-4 * want.abs(),
            "{got} vs {want} (spread {spread})"
        );
        // With the defect the leading multiplier is well separated: measured agreement 3e-5
        // (4055) and 4e-4 (2345) relative, so 2e-3 relative must hold.
        if defective {
            assert!((got - want).abs() <= 2e-3 * want.abs(), "{got} vs {want}");
        }
        assert_eq!(q.verdict, Verdict::Stable);
        assert!((q.growth_per_vc_period - mu).abs() <= spread.max(2e-3 * want.abs()));
    }
}

/// Two RK trajectories of the nonlinear system from the answer's state at t = 0 and from it
/// displaced by `eps·START_TANGENT`, the displacement renormalised to `eps` after each VC
/// period: the per-period log growth, `warmup + periods` of them.
fn finite_difference_growth(
    sol: &bearing::engine::solve::Solution,
    eps: f64,
    n: usize,
) -> Vec<f64> {
    let (_, lf) = sol.fit.as_deref().unwrap();
    let (x, v) = (lf.eval(0.0), lf.eval_rate(0.0));
    let base = [x[0], x[1], v[0], v[1]];
    let opts = RkOptions {
        rtol: 1e-12,
        atol: 1e-14,
    };
    let mut a = Integrator::new(&sol.nondim, opts);
    let mut b = Integrator::new(&sol.nondim, opts);
    let mut ya = [0.0; 20];
    let mut yb = [0.0; 20];
    for i in 0..4 {
        ya[i] = base[i];
        yb[i] = base[i] + eps * START_TANGENT[i];
    }
    let mut logs = Vec::with_capacity(n);
    for _ in 0..n {
        a.period(&mut ya, 4, None).unwrap();
        b.period(&mut yb, 4, None).unwrap();
        let d = (0..4).map(|i| (yb[i] - ya[i]).powi(2)).sum::<f64>().sqrt();
        logs.push((d / eps).ln());
        for i in 0..4 {
            yb[i] = ya[i] + (yb[i] - ya[i]) * eps / d;
        }
    }
    logs
}

#[test]
fn multi_base_exponent_matches_two_nearby_trajectories() {
    let mut spec = SolveSpec::new(inner_unbalance(), 4055.0);
    spec.stability = true;
    let sol = solve::solve(&spec, None).unwrap();
    assert!(sol.converged);
    let st = sol.stability.clone().unwrap();
    let q = st.lyapunov.clone().unwrap();
    let t_vc = TAU / sol.nondim.omega;
    assert!(st.multipliers.is_empty());
    assert_eq!(st.max_floquet_multiplier, (q.lyapunov_per_s * t_vc).exp());
    // The same window as the default options: 50 warm-up periods, 400 counted.
    let o = QuasiOptions::default();
    let logs = finite_difference_growth(&sol, 1e-6, o.warmup + o.periods);
    let mut cum = Vec::new();
    let mut acc = 0.0;
    for l in &logs[o.warmup..] {
        acc += l;
        cum.push(acc);
    }
    let fd = slope(&cum) / t_vc;
    eprintln!(
        "λ1 {:.6e} /s (spread {:.2e}), finite differences {fd:.6e} /s",
        q.lyapunov_per_s, q.spread_per_s
    );
    // Same window and estimator, so only the RK trajectory vs the fitted signal (fit RMS ~1e-5
    // δ0), the linearisation at eps = 1e-6 and the two integrators differ: measured 3.3e-4
    // relative (-4.5987 vs -4.5972 /s); 2e-3 relative leaves room for the fit's scatter.
    assert!(
        (fd - q.lyapunov_per_s).abs() <= 2e-3 * fd.abs(),
        "{fd} vs {}",
        q.lyapunov_per_s
    );
    assert_eq!(q.verdict, Verdict::Stable);
    assert!(st.stable);
    // The answer is genuinely multi-base: the torus HB's (E28) lines.
    assert_eq!(sol.method, solve::Method::Hb);
    assert!(sol.fit.as_ref().is_some_and(|f| f.0.len() == 2));
}
