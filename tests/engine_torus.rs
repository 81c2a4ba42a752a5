//! The torus HB (MODEL.md E28) against the time integrator (E29), issue 11's must-show list:
//! the 6312 at 4055 rpm, pits 100 µm deep, span π/64 unless said, all angles as MODEL.md §11
//! gives them at t = 0. The RK runs (rk.rs, the step grid split at every pit edge) are the
//! reference; the torus answer is evaluated at the same absolute times.

use bearing::engine::excitation::label;
use bearing::engine::linefit::LineFit;
use bearing::engine::model::{Defect, Model, Nondim};
use bearing::engine::rk::{Integrator, RkOptions};
use bearing::engine::solve::{self, Method, SolveSpec};
use bearing::engine::torus::{self, TorusOptions, TorusSolution};
use bearing::engine::EngineError;
mod common;

use common::{ball, inner, model, UNBALANCE};
use std::f64::consts::PI;

const TAU: f64 = 2.0 * PI;
/// The integrator's tolerances for the reference: 1e-11 per step keeps its own error over
/// 200 periods ~1e-7, far below every tolerance here.
const RK: RkOptions = RkOptions {
    rtol: 1e-11,
    atol: 1e-13,
};

/// Max |X − X_torus|, |Y − Y_torus| over `periods` VC periods of an RK run from `start` at
/// `s = 0`, after skipping `skip` periods, sampled 32 times per period at absolute times.
fn rk_vs(nd: &Nondim, lf: &LineFit, start: [f64; 4], skip: usize, periods: usize) -> f64 {
    let mut it = Integrator::new(nd, RK);
    let mut y = [0.0; 20];
    y[..4].copy_from_slice(&start);
    let times: Vec<f64> = (0..32).map(|i| TAU * i as f64 / 32.0).collect();
    let mut worst = 0.0f64;
    for p in 0..skip + periods {
        let t0 = it.time();
        let pts = it.period_at(&mut y, 4, &times).expect("rk");
        if p < skip {
            continue;
        }
        for (t, q) in times.iter().zip(pts) {
            let v = lf.eval(t0 + t);
            worst = worst.max((v[0] - q[0]).abs()).max((v[1] - q[1]).abs());
        }
    }
    worst
}

fn state0(lf: &LineFit) -> [f64; 4] {
    let (x, v) = (lf.eval(0.0), lf.eval_rate(0.0));
    [x[0], x[1], v[0], v[1]]
}

fn solve_default(m: &Model, rpm: f64) -> TorusSolution {
    let o = TorusOptions {
        harmonics: 8,
        ..TorusOptions::default()
    };
    let s = torus::solve(m, rpm, &o, None).expect("torus");
    assert!(s.converged, "{:?}", s.reason);
    s
}

/// The must-show check of one case: the torus answer followed by RK from its state for 200 VC
/// periods within `tol`, and an RK run from the static equilibrium reaching the same signal
/// (after a transient of `transient` periods) within `tol` as well. Returns (error, estimate).
fn must_show(name: &str, m: &Model, rpm: f64, tol: f64, transient: usize) -> (f64, f64) {
    let s = solve_default(m, rpm);
    let nd = Nondim::new(m, rpm);
    let e = rk_vs(&nd, &s.lines, state0(&s.lines), 0, 200);
    let st = solve::static_equilibrium(&nd, 256);
    let e_long = rk_vs(&nd, &s.lines, [st.z[0], st.z[1], 0.0, 0.0], transient, 50);
    eprintln!(
        "{name}: {} lines, grid {:?}, Newton {} (GMRES {}), ‖R‖ {:.1e}: max|RK − torus| over 200 \
         periods {e:.2e} δ0, truncation estimate {:.2e}; from rest after {transient} periods \
         {e_long:.2e}",
        s.lines.k.len(),
        s.grid,
        s.total_iterations,
        s.gmres_iterations,
        s.residual_norm,
        s.truncation_estimate
    );
    assert!(e <= tol, "{name}: {e:e} > {tol:e}");
    assert!(e_long <= tol, "{name} from rest: {e_long:e} > {tol:e}");
    // The estimate is of the same order as the true error (it bounds the dropped lines'
    // signal): within a factor 20 either way at every case measured.
    assert!(
        s.truncation_estimate < 20.0 * e.max(1e-6) && e < 20.0 * s.truncation_estimate,
        "{name}: estimate {:e} vs error {e:e}",
        s.truncation_estimate
    );
    (e, s.truncation_estimate)
}

// Transients: the linear damping decays a start error by e^{−πζ} ≈ 0.978 per VC period at
// 4055 rpm (ζ ≈ 7e-3), so 600 periods take an O(1) δ0 start error to ~1e-6 δ0 (below each
// tolerance by two decades); at 2345 rpm ζ ≈ 1.2e-2 decays faster.

/// Issue 11: unbalance alone, ≤ 1e-4 δ0.
#[test]
fn unbalance_alone_follows_rk() {
    must_show("unbalance", &model(vec![], UNBALANCE), 4055.0, 1e-4, 700);
}

/// Issue 11: the inner-race pit, ≤ 5e-3 δ0.
#[test]
fn inner_race_follows_rk() {
    must_show("inner", &model(vec![inner()], 0.0), 4055.0, 5e-3, 600);
}

/// Issue 11: the inner-race pit with the unbalance, ≤ 5e-3 δ0.
#[test]
fn inner_race_with_unbalance_follows_rk() {
    must_show(
        "inner+unbalance",
        &model(vec![inner()], UNBALANCE),
        4055.0,
        5e-3,
        600,
    );
}

/// Issue 11: a ball pit of span π/12, ≤ 2e-2 δ0.
#[test]
fn ball_defect_follows_rk() {
    must_show("ball", &model(vec![ball()], 0.0), 4055.0, 2e-2, 600);
}

/// Issue 11: the study's outer pit with the unbalance at 2345 rpm, ≤ 5e-3 δ0.
#[test]
fn outer_with_unbalance_at_2345_follows_rk() {
    must_show(
        "outer+unbalance 2345",
        &model(vec![Defect::default()], UNBALANCE),
        2345.0,
        5e-3,
        600,
    );
}

/// The amplitude `max(|x|, |y|)` of the line labelled `name`.
fn line_amp(s: &TorusSolution, name: &str) -> f64 {
    let i = s
        .lines
        .k
        .iter()
        .position(|k| label(&s.bases, k, 8) == name)
        .unwrap_or_else(|| panic!("no line {name}"));
    let c = s.lines.coef[i];
    c[0].hypot(c[1]).max(c[2].hypot(c[3]))
}

/// Issue 11's spectra: the inner-race answer has BPFI with ±1X and ±2X sidebands; the ball
/// pit 2BSF with ±FTF; unbalance 1X and its combinations with VC. Each named line carries
/// more than 1e-4 δ0, fifty times the unbalance case's error and above every case's
/// truncation estimate's share per line, so it is response, not numerical noise.
#[test]
fn spectra_carry_the_labelled_lines() {
    let s = solve_default(&model(vec![inner()], 0.0), 4055.0);
    for l in ["BPFI", "BPFI−1X", "BPFI+1X", "BPFI−2X", "BPFI+2X"] {
        let a = line_amp(&s, l);
        assert!(a > 1e-4, "{l}: {a:e}");
    }
    let s = solve_default(&model(vec![ball()], 0.0), 4055.0);
    for l in ["2BSF", "2BSF−FTF", "2BSF+FTF"] {
        let a = line_amp(&s, l);
        assert!(a > 1e-4, "{l}: {a:e}");
    }
    let s = solve_default(&model(vec![], UNBALANCE), 4055.0);
    for l in ["1X", "VC/BPFO", "VC/BPFO−1X", "VC/BPFO+1X"] {
        let a = line_amp(&s, l);
        assert!(a > 1e-4, "{l}: {a:e}");
    }
}

/// The torus of the default set solved at `rpm`, and its solution's coefficients (the
/// unknowns' layout: the means, then each line's four).
fn torus_at_its_solution(m: &Model, rpm: f64, o: &TorusOptions) -> (torus::Torus, Vec<f64>) {
    let s = torus::solve(m, rpm, o, None).unwrap();
    assert!(s.converged);
    let nd = Nondim::new(m, rpm);
    let kin = bearing::engine::kinematics::Frequencies::new(&m.bearing, rpm);
    let (roles, _) = torus::axes(&s.bases, kin.vc_hz, 8);
    let t = torus::Torus::new(
        &nd,
        &nd.excitation,
        &roles,
        s.lines.k.clone(),
        s.lines.freq.clone(),
        &s.grid,
    );
    let mut z = vec![s.lines.mean[0], s.lines.mean[1]];
    for c in &s.lines.coef {
        z.extend_from_slice(c);
    }
    (t, z)
}

/// Pseudo-random numbers in [−0.5, 0.5) from `seed` (a 64-bit LCG: reproducible directions).
fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
    move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    }
}

/// `J·v` (pushed through the AFT with the grid's stiffness) against central differences of
/// the residual, for a random direction at a point near the inner+unbalance orbit. The force
/// is C¹ in the state away from contact onsets and pit edges are fixed in the grid's
/// coverage, so the difference converges as h²: at h = 1e-6 the relative error is ~1e-8
/// (round-off 1e-16/h² · ‖R‖ dominates below); 1e-5 leaves a margin.
#[test]
fn jacobian_matches_finite_differences() {
    let m = model(vec![inner()], UNBALANCE);
    let rpm = 4055.0;
    let o = TorusOptions {
        harmonics: 8,
        orders: Some(vec![6, 20]),
        cutoff_vc: Some(6.0),
        band: false,
    };
    let (mut t, mut z) = torus_at_its_solution(&m, rpm, &o);
    let n = t.dim();
    // A point off the orbit (so R ≠ 0), and a pseudo-random direction.
    let mut rnd = uniform(12345);
    for v in z.iter_mut() {
        *v += 1e-3 * rnd();
    }
    let dir: Vec<f64> = (0..n).map(|_| rnd()).collect();
    let mut r = vec![0.0; n];
    t.residual(&z, &mut r, true);
    let mut jv = vec![0.0; n];
    t.jv(&dir, &mut jv);
    let h = 1e-6;
    let zp: Vec<f64> = z.iter().zip(&dir).map(|(a, b)| a + h * b).collect();
    let zm: Vec<f64> = z.iter().zip(&dir).map(|(a, b)| a - h * b).collect();
    let (mut rp, mut rm) = (vec![0.0; n], vec![0.0; n]);
    t.residual(&zp, &mut rp, false);
    t.residual(&zm, &mut rm, false);
    let fd: Vec<f64> = rp
        .iter()
        .zip(&rm)
        .map(|(a, b)| (a - b) / (2.0 * h))
        .collect();
    let err = fd
        .iter()
        .zip(&jv)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let scale = jv.iter().map(|a| a.abs()).fold(0.0, f64::max);
    assert!(err <= 1e-5 * scale, "{err:e} vs {scale:e}");
}

/// The exact coverage: summed over the grid, a pit's covered fraction of one ball equals the
/// analytic time share of the pit (span/2π of the phase for a ball pit, two windows per turn),
/// at any grid size; and for one cell the fraction is the exact overlap.
#[test]
fn coverage_integrates_exactly() {
    for n in [16usize, 64, 256, 1000] {
        let h = TAU / n as f64;
        for (c, half) in [(0.0, PI / 24.0), (PI, PI / 24.0), (1.234, 0.3)] {
            let sum: f64 = (0..n)
                .map(|i| {
                    let p = 0.37 + h * i as f64;
                    torus::window_fraction(p - 0.5 * h, p + 0.5 * h, c, half)
                })
                .sum::<f64>()
                * h;
            // Exact up to round-off of n additions.
            assert!((sum - 2.0 * half).abs() < 1e-12, "{n} {c} {half}: {sum}");
        }
    }
    let f = torus::window_fraction(0.0, 1.0, 0.9, 0.2);
    assert!((f - 0.3).abs() < 1e-15, "{f}");
}

/// Through the solve: a model beyond the study's form is answered by the torus HB (`hb`, no
/// fallback); a line set beyond the limits is a 422 naming the figure; orders of the wrong
/// count name the field.
#[test]
fn solve_answers_hb_and_limits_are_stated() {
    let m = model(vec![inner()], UNBALANCE);
    let spec = SolveSpec::new(m.clone(), 4055.0);
    let s = solve::solve(&spec, None).unwrap();
    assert_eq!(s.method, Method::Hb);
    assert!(s.converged && s.fallback_reason.is_none());
    assert!(s.truncation_estimate.unwrap() < 5e-3);
    let mut big = SolveSpec::new(m.clone(), 4055.0);
    big.options.line_orders = Some(vec![200, 400]);
    big.options.line_cutoff_vc = Some(200.0);
    match solve::solve(&big, None) {
        Err(EngineError::Numerical(msg)) => assert!(msg.contains("lines"), "{msg}"),
        other => panic!("{other:?}"),
    }
    let mut bad = SolveSpec::new(m, 4055.0);
    bad.options.line_orders = Some(vec![8, 8, 8]);
    match solve::solve(&bad, None) {
        Err(e) => assert_eq!(e.field(), Some("line_orders"), "{e}"),
        other => panic!("{other:?}"),
    }
    let mut neg = SolveSpec::new(model(vec![], UNBALANCE), 4055.0);
    neg.options.line_orders = Some(vec![8, -1]);
    match solve::solve(&neg, None) {
        Err(e) => assert_eq!(e.field(), Some("line_orders[1]"), "{e}"),
        other => panic!("{other:?}"),
    }
}

/// The truncation estimate tracks the true error across set sizes: the inner-race pit at
/// `K` = 6, 8, 10 (the default orders scale with `K`: VC order and cut-off 2.5K, 1X order
/// `Nb·n + Nb`; 1403, 2460, 3808 lines). The estimate sums the amplitudes the lines just
/// outside the set would carry (a bound on their signal's max norm when the force the AFT
/// sees there is right), so the true error (the max over 100 periods of an RK run from the
/// torus state) is of its size but below it by the lines' phases, and above it by the in-set
/// error it does not see. Measured: error/estimate = 1.01, 0.47, 0.78 (errors 4.2e-3, 7.5e-4,
/// 8.6e-4 δ0: beyond K = 8 the error levels off at ~8e-4, a floor of the grid's sampling of
/// the pit along the shaft axis that no line outside the set carries); the band [0.2, 2] is
/// those ratios widened by 2× either way, ten times tighter than must_show's factor 20. The
/// estimate must fall as the set grows.
#[test]
fn truncation_estimate_tracks_the_error() {
    let m = model(vec![inner()], 0.0);
    let rpm = 4055.0;
    let nd = Nondim::new(&m, rpm);
    let mut rows = Vec::new();
    for k in [6usize, 8, 10] {
        let o = TorusOptions {
            harmonics: k,
            ..TorusOptions::default()
        };
        let s = torus::solve(&m, rpm, &o, None).expect("torus");
        assert!(s.converged, "K = {k}: {:?}", s.reason);
        let e = rk_vs(&nd, &s.lines, state0(&s.lines), 0, 100);
        eprintln!(
            "K = {k}: {} lines, grid {:?}: error {e:.2e} δ0, estimate {:.2e}, ratio {:.2}",
            s.lines.k.len(),
            s.grid,
            s.truncation_estimate,
            e / s.truncation_estimate
        );
        rows.push((e, s.truncation_estimate));
    }
    for (i, (e, te)) in rows.iter().enumerate() {
        let ratio = e / te;
        assert!(
            (0.2..=2.0).contains(&ratio),
            "set {i}: error {e:e} / estimate {te:e} = {ratio}"
        );
    }
    for w in rows.windows(2) {
        assert!(w[1].1 < w[0].1, "{rows:?}");
    }
}

/// GMRES's single-precision Krylov product against the f64 `J·v` at a point near the
/// inner+unbalance orbit (the default set on 128×512): its relative error (max norm) is f32
/// round-off through two FFTs against a product whose f64 linear part dominates the high lines
/// (measured 9.3e-10); 1e-5 stays well below the inexact Newton's forcing term (1e-4).
#[test]
fn single_precision_jv_matches_f64() {
    let m = model(vec![inner()], UNBALANCE);
    let rpm = 4055.0;
    let o = TorusOptions {
        harmonics: 8,
        ..TorusOptions::default()
    };
    let (mut t, z) = torus_at_its_solution(&m, rpm, &o);
    let n = t.dim();
    let mut rnd = uniform(777);
    let mut r = vec![0.0; n];
    t.residual(&z, &mut r, true);
    let mut worst: f64 = 0.0;
    for _ in 0..3 {
        let dir: Vec<f64> = (0..n).map(|_| rnd()).collect();
        let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
        t.jv(&dir, &mut a);
        t.jv32(&dir, &mut b);
        let err = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        let scale = a.iter().map(|x| x.abs()).fold(0.0, f64::max);
        worst = worst.max(err / scale);
    }
    eprintln!("f32 J·v relative error (max norm): {worst:.2e}");
    assert!(worst <= 1e-5, "{worst:e}");
}
