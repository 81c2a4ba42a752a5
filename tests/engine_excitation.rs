//! The general excitation of MODEL.md §11 through the time integrator (E24–E27) and the RK
//! line fit (linefit.rs), against independent references: the study's own integrator path,
//! closed-form kinematics, a linearised 2-DOF response, and independent RK runs.

use bearing::engine::excitation::{bases, label};
use bearing::engine::kinematics::Frequencies;
use bearing::engine::linefit::{self, LineFit};
use bearing::engine::model::{Model, Nondim};
use bearing::engine::rk::{Integrator, RkOptions};
use bearing::engine::solve::{static_equilibrium, SolveSpec};
mod common;

use common::{ball, inner, model};
use std::f64::consts::PI;

const TAU: f64 = 2.0 * PI;

/// `periods` VC periods from the static equilibrium; the state after each.
fn run(nd: &Nondim, periods: usize, opts: RkOptions) -> Vec<[f64; 4]> {
    let st = static_equilibrium(nd, 1024);
    let mut it = Integrator::new(nd, opts);
    let mut y = [0.0; 20];
    y[0] = st.z[0];
    y[1] = st.z[1];
    (0..periods)
        .map(|_| {
            it.period(&mut y, 4, None).unwrap();
            [y[0], y[1], y[2], y[3]]
        })
        .collect()
}

fn max_diff(a: &[[f64; 4]], b: &[[f64; 4]]) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(p, q)| (0..4).map(move |i| (p[i] - q[i]).abs()))
        .fold(0.0, f64::max)
}

const OPTS: RkOptions = RkOptions {
    rtol: 1e-10,
    atol: 1e-12,
};

/// The general path on the study's defective model (forced general) reproduces the study's
/// own integrator path: same physics, the same edges from a different formula.
#[test]
fn the_general_path_reproduces_the_study_path() {
    let nd = Nondim::new(&Model::study_defective(), 4055.0);
    assert!(!nd.excitation.general);
    let mut g = nd;
    g.excitation.general = true;
    let (a, b) = (run(&nd, 30, OPTS), run(&g, 30, OPTS));
    // Both runs take the same edges to ~1e-13 and the same tolerances; what remains is the
    // step-size control's round-off, far below the 1e-10 relative tolerance times |Y| ≈ 8.
    let d = max_diff(&a, &b);
    assert!(d < 1e-8, "{d}");
}

/// Zero depth and zero unbalance are the healthy model exactly (through the general path);
/// a phase turned by 2π is the same run.
#[test]
fn zero_sources_and_full_turns_change_nothing() {
    // Tight tolerances: the two paths split the step grid differently, so they differ by the
    // integration error itself (6e-8 at rtol 1e-10 over 20 periods; ~100x less here).
    const TIGHT: RkOptions = RkOptions {
        rtol: 1e-12,
        atol: 1e-14,
    };
    let healthy = run(&Nondim::new(&Model::default(), 4055.0), 20, TIGHT);
    for d in [inner(), ball()] {
        let race = d.race;
        let mut nd = Nondim::new(&model(vec![d], 0.0), 4055.0);
        assert!(nd.excitation.general);
        nd.excitation.sources[0].depth = 0.0;
        let r = run(&nd, 20, TIGHT);
        assert!(
            max_diff(&r, &healthy) < 2e-9,
            "{race:?} {}",
            max_diff(&r, &healthy)
        );
    }
    let base = model(vec![inner(), ball()], 2.6e-4);
    let mut turned = base.clone();
    turned.defect.as_mut().unwrap().center_rad += TAU;
    turned.defects[0].spin_phase_rad += TAU;
    turned.rotor.unbalance_phase_rad += TAU;
    let (a, b) = (
        run(&Nondim::new(&base, 4055.0), 10, OPTS),
        run(&Nondim::new(&turned, 4055.0), 10, OPTS),
    );
    // rem_euclid of a 2π shift rounds at 1e-15 rad: the runs agree to round-off.
    assert!(max_diff(&a, &b) < 1e-8, "{}", max_diff(&a, &b));
}

/// A ball enters the inner-race pit at BPFI intervals, the ball pit meets a race at 2·BSF
/// intervals (E5 kinematics, independent of the edge formulas).
#[test]
fn impacts_come_at_bpfi_and_twice_bsf() {
    for (d, rate) in [(inner(), "bpfi"), (ball(), "2bsf")] {
        let m = model(vec![d], 0.0);
        let kin = Frequencies::new(&m.bearing, 4055.0);
        let nd = Nondim::new(&m, 4055.0);
        let ex = nd.excitation;
        let edges = ex.edges(0.0, 40.0 * TAU);
        // Entries: the total reduction rises across the edge.
        let total = |s: f64| (0..nd.balls).map(|j| ex.reduction(j, s)).sum::<f64>();
        let entries: Vec<f64> = edges
            .iter()
            .copied()
            .filter(|&e| total(e + 1e-9) > total(e - 1e-9))
            .collect();
        let f = if rate == "bpfi" {
            kin.bpfi_hz
        } else {
            2.0 * kin.bsf_hz
        };
        // In s = Ωt, an interval 1/f seconds is 2π·VC/f.
        let expect = TAU * kin.vc_hz / f;
        assert!(entries.len() > 20, "{rate}");
        for w in entries.windows(2) {
            assert!(
                (w[1] - w[0] - expect).abs() < 1e-9,
                "{rate}: {} vs {expect}",
                w[1] - w[0]
            );
        }
    }
}

fn amp(f: &LineFit, i: usize) -> (f64, f64) {
    let c = f.coef[i];
    (c[0].hypot(c[1]), c[2].hypot(c[3]))
}

fn line(f: &LineFit, k: &[i64]) -> usize {
    f.k.iter().position(|x| x == k).unwrap()
}

/// Unbalance alone on the healthy bearing at 4055 rpm: the fitted 1X line against the
/// linearised 2-DOF system (E19's stiffness at the static state, averaged over a VC period),
/// whose 1X response is `u/|k − r² + iζr|` per direction; and the fitted spectrum,
/// re-synthesised, against an independent RK run (other tolerances, longer). The RK fit
/// (`rk_fit_general`) is the torus HB's fallback; engine_torus.rs checks the HB itself.
#[test]
fn unbalance_alone_against_the_linear_estimate_and_an_independent_run() {
    let m = model(vec![], 2.6e-4);
    let spec = SolveSpec::new(m.clone(), 4055.0);
    let (sol, b, fit) = linefit::rk_fit_general(&spec, None).unwrap();
    assert_eq!(b.iter().map(|x| x.name).collect::<Vec<_>>(), ["VC", "1X"]);
    assert!(sol.converged, "{}", sol.residual_norm);
    let nd = Nondim::new(&m, 4055.0);
    let st = static_equilibrium(&nd, 1024);
    let n = 1024;
    let g = bearing::engine::contact::Grid::new(&nd, n);
    let mut out = bearing::engine::contact::Samples::new(n);
    g.eval(&vec![st.z[0]; n], &vec![st.z[1]; n], &mut out, true);
    let kxx = out.kxx.iter().sum::<f64>() / n as f64 + nd.kbar;
    let kyy = out.kyy.iter().sum::<f64>() / n as f64;
    let (u, r, z) = (nd.excitation.unbalance, nd.excitation.shaft_rate, nd.zeta);
    let lin = |k: f64| u / ((k - r * r).powi(2) + (z * r).powi(2)).sqrt();
    let (ax, ay) = amp(&fit, line(&fit, &[0, 1]));
    println!(
        "1X: fit {ax:.4} {ay:.4}, linear {:.4} {:.4}",
        lin(kxx),
        lin(kyy)
    );
    // Measured 1.028/0.520 against 0.963/0.505 (7 % and 3 %). The orbit's 1X amplitude (~1 δ0)
    // against the static deflection (~6.8 δ0) moves the Hertz stiffness by about
    // ±(1 ± 1/6.8)^½ ≈ ±7 %, and the VC modulation couples the lines: 10 % is what the
    // nonlinearity allows.
    assert!((ax / lin(kxx) - 1.0).abs() < 0.10, "{ax} vs {}", lin(kxx));
    assert!((ay / lin(kyy) - 1.0).abs() < 0.10, "{ay} vs {}", lin(kyy));
    let l = |k: &[i64]| label(&b, k, 8);
    assert_eq!(l(&[0, 1]), "1X");
    let ind = RkOptions {
        rtol: 1e-9,
        atol: 1e-11,
    };
    let mut it = Integrator::new(&nd, ind);
    let mut y = [0.0; 20];
    y[0] = st.z[0] + 0.1;
    y[1] = st.z[1];
    let total = sol.iterations + 200;
    let mut worst = 0.0f64;
    for p in 0..total {
        let times: Vec<f64> = (0..16).map(|i| TAU * i as f64 / 16.0).collect();
        let t0 = it.time();
        let pts = it.period_at(&mut y, 4, &times).unwrap();
        if p + 200 >= total {
            for (t, q) in times.iter().zip(pts) {
                let v = fit.eval(t0 + t);
                worst = worst.max((v[0] - q[0]).abs()).max((v[1] - q[1]).abs());
            }
        }
    }
    println!(
        "resynthesis vs independent RK over 200 VC periods: {worst:e}, fit rms {:e}",
        sol.residual_norm
    );
    // Max over 3200 points of a residual whose RMS is the fit's (measured 1.2e-4 against an
    // RMS of 5.5e-5, 2.1×): 4× RMS.
    assert!(
        worst <= 4.0 * sol.residual_norm,
        "{worst} vs {}",
        sol.residual_norm
    );
}

/// The spectra tell the excitations apart (MODEL.md E25–E27): the inner-race defect shows
/// BPFI with sidebands at ±1X and ±2X, labelled; the ball defect 2BSF with ±FTF sidebands;
/// unbalance 1X and its combinations with VC. "Shows" means an amplitude above 1e-3 δ0 (the
/// unbalance fit's RMS residual is 5.5e-5; the defects' up to 7e-2, spread over the impacts'
/// broadband, so 1e-2 there).
#[test]
fn the_spectra_show_the_labelled_lines() {
    let cases: [(Model, &[&str], f64); 3] = [
        (
            model(vec![inner()], 0.0),
            &["BPFI", "BPFI−1X", "BPFI+1X", "BPFI−2X", "BPFI+2X"],
            1e-2,
        ),
        (
            model(vec![ball()], 0.0),
            &["2BSF", "2BSF−FTF", "2BSF+FTF"],
            1e-2,
        ),
        (
            model(vec![], 2.6e-4),
            &["1X", "VC/BPFO", "VC/BPFO−1X", "VC/BPFO+1X"],
            1e-3,
        ),
    ];
    for (m, want, floor) in cases {
        let (sol, b, fit) = linefit::solve_general(&SolveSpec::new(m, 4055.0), None).unwrap();
        assert!(sol.converged);
        for w in want {
            let i = fit
                .k
                .iter()
                .position(|k| label(&b, k, 8) == *w)
                .unwrap_or_else(|| panic!("no line {w}"));
            let (ax, ay) = amp(&fit, i);
            assert!(ax.max(ay) > floor, "{w}: {ax:e} {ay:e}");
        }
        let _ = bases;
    }
}

/// The wire form (API.md): every solve answer carries its line spectrum; with one base,
/// `lines[k−1]` is harmonic k of `coefficients`; a model with several bases answers with
/// `method: "hb"` (the torus HB, E28), its bases and labelled lines.
#[test]
fn every_solve_answer_carries_its_line_spectrum() {
    use bearing::api::SolveRequest;
    let r = bearing::service::solve(&SolveRequest {
        speed_rpm: Some(4055.0),
        ..Default::default()
    })
    .unwrap();
    assert_eq!(r.method, "hb");
    assert_eq!(r.bases.len(), 1);
    assert_eq!(r.bases[0].name, "VC");
    assert_eq!(r.lines.len(), r.harmonics);
    for (i, l) in r.lines.iter().enumerate() {
        assert_eq!(l.k, [i as i64 + 1]);
        assert_eq!(l.x.cos, r.coefficients.x.cos[i]);
        assert_eq!(l.y.sin, r.coefficients.y.sin[i]);
        assert!((l.frequency_hz - (i + 1) as f64 * r.fundamental_hz).abs() < 1e-9);
    }
    assert_eq!(r.lines[1].label, "2VC/2BPFO");
    assert_eq!(r.mean.y, r.coefficients.y.mean);
    let req: SolveRequest = serde_json::from_str(
        r#"{"speed_rpm": 4055, "model": {"rotor": {"unbalance_kg_m": 2.6e-4},
            "defects": [{"race": "inner"}]}}"#,
    )
    .unwrap();
    let r = bearing::service::solve(&req).unwrap();
    assert_eq!(r.method, "hb");
    assert!(r.fallback_reason.is_none(), "{:?}", r.fallback_reason);
    assert!(r.converged);
    let names: Vec<&str> = r.bases.iter().map(|b| b.name.as_str()).collect();
    assert_eq!(names, ["VC", "1X"]);
    let bpfi = r.lines.iter().find(|l| l.label == "BPFI").unwrap();
    assert!((bpfi.frequency_hz - r.frequencies.bpfi_hz).abs() < 1e-9);
    assert_eq!(bpfi.k, [-1, 8]);
}

/// Sweeps of a model with several bases are refused (422) with the bases named, until the
/// multi-frequency HB exists; the study's sweeps validate as before.
#[test]
fn sweeps_beyond_the_study_are_a_422_naming_the_bases() {
    use bearing::engine::sweep::{Direction, SweepSpec};
    use bearing::engine::EngineError;
    let spec = |m: Model| SweepSpec {
        model: m,
        options: Default::default(),
        from_rpm: 1000.0,
        to_rpm: 2000.0,
        step_rpm: 100.0,
        direction: Direction::Up,
    };
    spec(Model::study_defective()).validate().unwrap();
    match spec(model(vec![inner()], 2.6e-4)).validate() {
        Err(EngineError::Numerical(msg)) => assert!(msg.contains("VC, 1X"), "{msg}"),
        other => panic!("{other:?}"),
    }
    match spec(model(vec![ball()], 0.0)).validate() {
        Err(EngineError::Numerical(msg)) => assert!(msg.contains("FTF, BSF"), "{msg}"),
        other => panic!("{other:?}"),
    }
}
