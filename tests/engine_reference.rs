//! Issue 2's reference checks: HB-AFT against the project's own Runge–Kutta steady state,
//! convergence in K and N, closed forms, Floquet multipliers, and the exact Jacobian.

use bearing::engine::hb::{Hb, Termination};
use bearing::engine::model::Nondim;
use bearing::engine::solve::{self, quasi_static_at, solve, Method, SolveSpec};
use bearing::engine::{Model, SolverOptions};
use proptest::prelude::*;
use std::f64::consts::PI;

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
}

fn hb_and_rk(model: Model, rpm: f64, k: usize, n: usize) -> (solve::Solution, solve::Solution) {
    let mut spec = SolveSpec::new(model, rpm);
    spec.options = SolverOptions {
        harmonics: k,
        samples: n,
        ..Default::default()
    };
    let hb = solve(&spec, None).unwrap();
    assert!(
        hb.converged,
        "HB did not converge at {rpm}: {:?}",
        hb.termination
    );
    spec.method = Method::Rk;
    let rk = solve(&spec, None).unwrap();
    assert!(rk.converged, "RK did not reach a steady state at {rpm}");
    (hb, rk)
}

/// Healthy bearing: both methods resolve the smooth response; K = 8 truncation leaves terms of
/// order 1e-5 of the 9th harmonic, so 1e-4 (in δ0) is the bound with room.
#[test]
fn hb_matches_rk_healthy() {
    for rpm in [2345.0, 3600.0, 4055.0] {
        let (hb, rk) = hb_and_rk(Model::default(), rpm, 8, 1024);
        let d = max_diff(&hb.coefficients, &rk.coefficients);
        println!("healthy {rpm} rpm: max |HB − RK| = {d:.3e}");
        assert!(d < 1e-4, "healthy {rpm}: {d:e}");
    }
}

/// Defective bearing: the defect's impulse excites every harmonic (they decay like 1/k), so at
/// K = 8 the truncation costs ~2e-3 (MODEL.md §3); the bound is 3e-3.
#[test]
fn hb_matches_rk_defective() {
    for rpm in [2345.0, 4055.0] {
        let (hb, rk) = hb_and_rk(Model::study_defective(), rpm, 8, 1024);
        let d = max_diff(&hb.coefficients, &rk.coefficients);
        println!("defective {rpm} rpm: max |HB − RK| = {d:.3e}");
        assert!(d < 3e-3, "defective {rpm}: {d:e}");
        // The physical branch, not the coexisting large orbit with |X1| ≈ 10 (MODEL.md §5).
        assert!(hb.amplitudes(0)[0] < 1.0);
    }
}

/// With K = 32, N = 4096 the truncation error of the defective response falls below 1e-4.
#[test]
fn hb_matches_rk_defective_fine() {
    let (hb, rk) = hb_and_rk(Model::study_defective(), 4055.0, 32, 4096);
    let d = max_diff(&hb.coefficients, &rk.coefficients);
    println!("defective 4055 rpm, K=32 N=4096: max |HB − RK| = {d:.3e}");
    assert!(d < 1e-4, "{d:e}");
}

fn solve_kn(model: &Model, rpm: f64, k: usize, n: usize) -> solve::Solution {
    let mut spec = SolveSpec::new(model.clone(), rpm);
    spec.options = SolverOptions {
        harmonics: k,
        samples: n,
        ..Default::default()
    };
    let s = solve(&spec, None).unwrap();
    assert!(s.converged);
    s
}

/// The change of the first 4 harmonics from K to 2K, and from N to 2N, shrinks as K and N grow.
#[test]
fn convergence_in_harmonics_and_samples() {
    let model = Model::study_defective();
    let common = |a: &solve::Solution, b: &solve::Solution| {
        let k = 4;
        let ca = bearing::engine::hb::resize_coefficients(&a.coefficients, a.harmonics, k);
        let cb = bearing::engine::hb::resize_coefficients(&b.coefficients, b.harmonics, k);
        max_diff(&ca, &cb)
    };
    let ks = [4usize, 8, 16, 32];
    let sols: Vec<_> = ks
        .iter()
        .map(|&k| solve_kn(&model, 4055.0, k, 4096))
        .collect();
    let dk: Vec<f64> = sols.windows(2).map(|w| common(&w[0], &w[1])).collect();
    println!("K→2K changes: {dk:?}");
    assert!(dk.windows(2).all(|w| w[1] < w[0]), "{dk:?}");
    let ns = [256usize, 512, 1024, 2048, 4096];
    let sols: Vec<_> = ns.iter().map(|&n| solve_kn(&model, 4055.0, 8, n)).collect();
    let dn: Vec<f64> = sols.windows(2).map(|w| common(&w[0], &w[1])).collect();
    println!("N→2N changes: {dn:?}");
    assert!(dn.windows(2).all(|w| w[1] < w[0]), "{dn:?}");
}

/// Zero clearance, frozen ball set with a ball on the load line (ψ = 0, ±π/4, the ±π/2 pair
/// carries nothing): `y = (W/(K_c Σ cos^{5/2}ψ_j))^{2/3}` in closed form. Newton stops at a
/// residual of 1e-14 relative, so 1e-10 relative on y is round-off only.
#[test]
fn zero_clearance_static_equilibrium_closed_form() {
    let mut m = Model::default();
    m.bearing.radial_clearance_m = 0.0;
    let nd = Nondim::new(&m, 1000.0);
    // Ball j sits at 2π j/8 + s/8; s = 2π·6 puts ball 0 at 3π/2 (the load line, −y).
    let (x, y) = quasi_static_at(&nd, 2.0 * PI * 6.0).unwrap();
    let sum = 1.0 + 2.0 * (PI / 4.0).cos().powf(2.5);
    let y_exact = (m.rotor.load_n / (m.bearing.contact_stiffness_n_per_m1_5 * sum)).powf(2.0 / 3.0);
    let y_m = -y * nd.length_scale_m;
    assert!(
        (y_m - y_exact).abs() <= 1e-10 * y_exact,
        "{y_m} vs {y_exact}"
    );
    assert!(x.abs() * nd.length_scale_m < 1e-12 * y_exact);
}

/// With the contact switched off (κ = 0) and the guide-bar spring k̄ as the only stiffness, the
/// HB residual of a harmonic X(s) is that of a linear oscillator: for the response
/// `A cos ks + B sin ks` of `X'' + ζX' + k̄X = F cos ks` the residual is exactly `F` on cos k.
#[test]
fn linear_part_matches_a_linear_oscillator() {
    let mut nd = Nondim::new(&Model::default(), 3000.0);
    nd.kappa = 0.0;
    nd.load = 0.0;
    nd.kbar = 2.7;
    let (k, hk) = (4usize, 3usize);
    let mut hb = Hb::new(&nd, k, 64);
    let f = 0.8;
    // Complex response F / (k̄ − h² + iζh) = A − iB for X = Re((A − iB) e^{ihs}).
    let h = hk as f64;
    let (re, im) = (nd.kbar - h * h, nd.zeta * h);
    let den = re * re + im * im;
    let (a, b) = (f * re / den, f * im / den);
    let per = 2 * k + 1;
    let mut z = vec![0.0; 2 * per];
    z[2 * hk - 1] = a;
    z[2 * hk] = b;
    let mut r = vec![0.0; 2 * per];
    hb.evaluate(&z, &mut r, None);
    for (i, v) in r.iter().enumerate() {
        let expect = if i == 2 * hk - 1 { f } else { 0.0 };
        assert!((v - expect).abs() < 1e-13, "row {i}: {v} vs {expect}");
    }
}

/// Healthy 4055 rpm: stable. Liouville: the product of the four multipliers is
/// exp(−∮ tr A) = exp(−4πζ) exactly (to the integrator's 1e-9 tolerance). Where the
/// two modes do not interact every multiplier has modulus exp(−πζ) (3000 rpm: to 1e-6). At
/// 4055 rpm ω_x + ω_y ≈ 2Ω (3564 + 4695 ≈ 2·4055 rpm-equivalents): a combination resonance
/// splits the moduli to 0.988 / 0.969 around exp(−πζ) = 0.978 — checked to 1.5 %.
#[test]
fn floquet_multipliers_healthy() {
    for (rpm, tol_max) in [(4055.0, 0.015), (3000.0, 1e-6)] {
        let mut spec = SolveSpec::new(Model::default(), rpm);
        spec.stability = true;
        let s = solve(&spec, None).unwrap();
        let st = s.stability.unwrap();
        let e = (-PI * s.nondim.zeta).exp();
        let prod: f64 = st.multipliers.iter().map(|(a, b)| a.hypot(*b)).product();
        println!(
            "{rpm} rpm: max multiplier {:.5}, exp(-πζ) = {e:.5}, product {prod:.6}",
            st.max_floquet_multiplier
        );
        assert!(st.stable);
        assert!((prod - e.powi(4)).abs() < 1e-6, "{prod}");
        assert!((st.max_floquet_multiplier - e).abs() <= tol_max * e);
    }
}

/// A run stopped early says so, with its residual and iteration count. At 1080 rpm no cold
/// route lands (the motion from rest is not VC-periodic); at 2345 rpm the cold start's last
/// route, HB Newton from a settled time integration, converges within one iteration.
#[test]
fn non_convergence_is_reported() {
    let mut spec = SolveSpec::new(Model::study_defective(), 1080.0);
    spec.options.max_iterations = 1;
    let s = solve(&spec, None).unwrap();
    assert!(!s.converged);
    assert_eq!(s.termination, Termination::MaxIterations);
    assert_eq!(s.iterations, 1);
    assert!(s.residual_norm > 1e-12 && s.residual_norm.is_finite());
}

/// Shooting lands on the same orbit as brute-force RK at healthy 4055 rpm (both integrate the
/// same ODE at rtol 1e-10; 1e-6 allows for the projection and the steady-state test).
#[test]
fn shooting_matches_brute_force() {
    let mut spec = SolveSpec::new(Model::default(), 4055.0);
    spec.method = Method::Rk;
    let rk = solve(&spec, None).unwrap();
    spec.method = Method::Shooting;
    let sh = solve(&spec, None).unwrap();
    assert!(sh.converged && rk.converged);
    assert!(max_diff(&rk.coefficients, &sh.coefficients) < 1e-6);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// The exact Jacobian against central differences (h = 1e-6) at random states around the
    /// static equilibrium. Central differences err by O(h²·|f'''|) ≈ 1e-10 where the contact is
    /// smooth; a ball within h of contact onset (d^{1/2} stiffness) or a defect edge costs up to
    /// O(h^{1/2}) on a few entries, so the bound is 1e-5 of the largest entry.
    #[test]
    fn jacobian_matches_finite_differences(
        rpm in 1500.0f64..6000.0,
        defective in any::<bool>(),
        seed in proptest::collection::vec(-1.0f64..1.0, 14),
    ) {
        let model = if defective { Model::study_defective() } else { Model::default() };
        let nd = Nondim::new(&model, rpm);
        let k = 3;
        let mut hb = Hb::new(&nd, k, 128);
        let mut z: Vec<f64> = seed.iter().map(|v| 0.5 * v).collect();
        z[7] -= 7.5;
        let dim = z.len();
        let mut r = vec![0.0; dim];
        let mut j = nalgebra::DMatrix::zeros(dim, dim);
        hb.evaluate(&z, &mut r, Some(&mut j));
        let scale = j.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let h = 1e-6;
        for q in 0..dim {
            let mut zp = z.clone();
            zp[q] += h;
            let mut zm = z.clone();
            zm[q] -= h;
            let (mut rp, mut rm) = (vec![0.0; dim], vec![0.0; dim]);
            hb.evaluate(&zp, &mut rp, None);
            hb.evaluate(&zm, &mut rm, None);
            for p in 0..dim {
                let fd = (rp[p] - rm[p]) / (2.0 * h);
                prop_assert!((fd - j[(p, q)]).abs() <= 1e-5 * scale,
                    "J[{p},{q}] = {} vs FD {fd}", j[(p, q)]);
            }
        }
    }
}

/// The a-posteriori truncation estimate follows the true truncation error: at defective
/// 4055 rpm it is of the size of |HB(K=8) − RK| (1.9e-3: within a factor 5 either way) and
/// falls with K; at 1000 rpm, where the natural frequencies sit near harmonic 4–5 of VC and the
/// defect excites them, it flags K = 8 as too few (> 1e-2).
#[test]
fn truncation_estimate_tracks_the_truncation_error() {
    let (hb, rk) = hb_and_rk(Model::study_defective(), 4055.0, 8, 1024);
    let err = max_diff(&hb.coefficients, &rk.coefficients);
    let eta = hb.truncation_estimate.unwrap();
    println!("4055 rpm: η = {eta:.2e}, |HB − RK| = {err:.2e}");
    assert!(eta > err / 5.0 && eta < err * 5.0);
    let fine = solve_kn(&Model::study_defective(), 4055.0, 32, 4096);
    assert!(fine.truncation_estimate.unwrap() < eta / 5.0);
    let low = solve_kn(&Model::study_defective(), 1000.0, 8, 1024);
    assert!(low.truncation_estimate.unwrap() > 1e-2);
}
