//! Issue 12's attractor checks (MODEL.md E31–E33), each against something independent:
//! the period-1 section against HB, a period-2 section against Newton on the twice-iterated
//! period map, a torus's second frequency against the Neimark–Sacker angle of the unstable
//! period-1 orbit and the response spectrum, λ1 of the Lorenz system by the same Benettin
//! code, λ1 of a periodic orbit against its Floquet multipliers, the integrator's own error
//! against the tolerance, multistart, hysteresis in the bifurcation diagram, and the bounds.

mod common;

use bearing::engine::attractor::{
    benettin, characterise, section_from_state, state_from_section, AttractorClass,
    AttractorOptions, TangentFlow, DEFAULT_TOLERANCE,
};
use bearing::engine::bifurcation::{
    bifurcation, multistart, same_attractor, BifurcationSpec, MultistartOptions, StartKind,
};
use bearing::engine::model::Nondim;
use bearing::engine::rk::{self, Integrator, RkOptions};
use bearing::engine::solve::{solve, SolveSpec};
use bearing::engine::sweep::Direction;
use bearing::engine::{EngineError, Model};
use nalgebra::{Matrix4, Vector4};

/// The Lorenz system with its variational equations, RK4 at a fixed step, one [`TangentFlow`]
/// step = `substeps` RK4 steps.
struct Lorenz {
    dt: f64,
    substeps: usize,
}

fn lorenz_rhs(u: &[f64; 6]) -> [f64; 6] {
    let (s, r, b) = (10.0, 28.0, 8.0 / 3.0);
    let (x, y, z, a, c, d) = (u[0], u[1], u[2], u[3], u[4], u[5]);
    [
        s * (y - x),
        x * (r - z) - y,
        x * y - b * z,
        s * (c - a),
        (r - z) * a - c - x * d,
        y * a + x * c - b * d,
    ]
}

impl TangentFlow for Lorenz {
    fn step(&mut self, state: &mut [f64], tangent: &mut [f64]) -> Option<f64> {
        let mut u = [
            state[0], state[1], state[2], tangent[0], tangent[1], tangent[2],
        ];
        let h = self.dt;
        for _ in 0..self.substeps {
            let add = |a: &[f64; 6], k: &[f64; 6], f: f64| std::array::from_fn(|i| a[i] + f * k[i]);
            let k1 = lorenz_rhs(&u);
            let k2 = lorenz_rhs(&add(&u, &k1, h / 2.0));
            let k3 = lorenz_rhs(&add(&u, &k2, h / 2.0));
            let k4 = lorenz_rhs(&add(&u, &k3, h));
            u = std::array::from_fn(|i| {
                u[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            });
        }
        state.copy_from_slice(&u[..3]);
        tangent.copy_from_slice(&u[3..]);
        Some(h * self.substeps as f64)
    }
}

/// λ1 of the Lorenz system (σ = 10, ρ = 28, β = 8/3) is 0.9056 per unit time (Sprott,
/// "Chaos and Time-Series Analysis", 2003, table A.1; quoted to 4 digits). The same
/// [`benettin`] the bearing uses, over 2000 time units (renormalised every 0.1), reproduces it
/// within 3 × its stated spread plus 0.005: the finite-time estimate of a chaotic flow
/// fluctuates by O(1/√T) ≈ 0.02 around the limit, which the spread over the last half bounds;
/// RK4 at dt = 0.005 adds an error ~dt⁴ far below that.
#[test]
fn lorenz_lyapunov_exponent_by_the_same_benettin() {
    let mut flow = Lorenz {
        dt: 0.005,
        substeps: 20,
    };
    let mut state = [1.0, 1.0, 20.0];
    let mut tangent = [1.0, 0.0, 0.0];
    let mut visited = 0usize;
    let est = benettin(&mut flow, &mut state, &mut tangent, 100, 20_000, |s| {
        assert!(s.iter().all(|v| v.is_finite() && v.abs() < 100.0));
        visited += 1;
    })
    .unwrap();
    assert_eq!(visited, 20_000);
    assert_eq!(est.running.len(), 20_000);
    let err = (est.exponent - 0.9056).abs();
    eprintln!("Lorenz λ1 = {:.4} ± {:.4}", est.exponent, est.spread);
    assert!(
        est.spread > 0.0 && est.spread < 0.05,
        "spread {}",
        est.spread
    );
    assert!(
        err <= 3.0 * est.spread + 0.005,
        "λ1 = {} ± {}",
        est.exponent,
        est.spread
    );
}

/// The healthy bearing at 4055 rpm is VC-periodic: the Poincaré section is one point, and it is
/// the HB orbit's state at s = 0 to within 5 × HB's truncation estimate (the amplitude of the
/// dropped harmonics bounds the state error of the truncated series, the velocity's too up to
/// a factor K+1 ≈ 9 from differentiating; we allow 5·(K+1)·estimate) plus the tolerance.
#[test]
fn period_one_section_is_the_hb_orbit() {
    let model = Model::default();
    let a = characterise(&model, 4055.0, None, &AttractorOptions::default()).unwrap();
    assert_eq!(a.class, AttractorClass::Periodic { period: 1 }, "{a:?}");
    assert!(a.reason.is_none());
    let sol = solve(&SolveSpec::new(model.clone(), 4055.0), None).unwrap();
    assert!(sol.converged);
    let hb = section_from_state(sol.initial_state());
    let trunc = sol.truncation_estimate.unwrap();
    let tol = 5.0 * 9.0 * trunc + DEFAULT_TOLERANCE;
    let d = (0..4).fold(0.0f64, |m, i| m.max((a.poincare[0][i] - hb[i]).abs()));
    eprintln!("4055: |section − HB| = {d:.2e}, truncation {trunc:.2e}");
    assert!(d <= tol, "{d} > {tol}");
    // A stable orbit: λ1 < 0 (its value is checked against the Floquet multipliers below).
    assert!(a.lyapunov_per_s.unwrap() < 0.0, "{:?}", a.lyapunov_per_s);
    // The response spectrum's largest peak is VC (1×, labelled).
    let sp = a.spectrum.unwrap();
    let top = sp
        .peaks
        .iter()
        .filter(|p| p.direction == bearing::engine::spectrum::Direction::Y)
        .max_by(|p, q| p.amplitude.total_cmp(&q.amplitude))
        .unwrap();
    assert!((top.frequency_hz - a.forcing_frequency_hz).abs() <= 2.0 * sp.resolution_hz);
}

/// λ1 of a stable periodic orbit is `ln|μ1| / T` with μ1 the largest Floquet multiplier of the
/// monodromy from the full variational equations (shooting), while Benettin pushes one tangent
/// vector: the running estimate converges like 1/n (the initial vector's projection), so we
/// allow 3 × its spread plus 0.1 1/s (the 1/n bias for n = 128 periods of T ≈ 20 ms).
#[test]
fn lyapunov_of_a_periodic_orbit_is_its_floquet_rate() {
    let model = Model::study_defective();
    let rpm = 1250.0;
    let a = characterise(&model, rpm, None, &AttractorOptions::default()).unwrap();
    assert_eq!(a.class, AttractorClass::Periodic { period: 1 }, "{a:?}");
    let mu = common::shooting_multipliers(&model, rpm, a.poincare[0], 1e-11, 20);
    let t = 1.0 / a.forcing_frequency_hz;
    let rate = mu[0].norm().ln() / t;
    let (l, s) = (a.lyapunov_per_s.unwrap(), a.lyapunov_spread.unwrap());
    eprintln!("{rpm}: λ1 = {l:.3} ± {s:.3}, ln|μ1|/T = {rate:.3}");
    assert!((l - rate).abs() <= 3.0 * s + 0.1, "λ1 {l} ± {s} vs {rate}");
}

/// Near the contact-loss speeds (1085 rpm with the study's defect, on the period-1 orbit the
/// static start reaches) the period map at the default rtol 1e-10 and at 1e-12 from the same
/// point differ by far less than the tolerance (measured 4e-9 δ0; we require a 20× margin; the
/// chaotic attractor's worse case is checked in `hysteresis_chaos_and_multistart`).
#[test]
fn period_map_error_sits_below_the_tolerance() {
    let model = Model::study_defective();
    let rpm = 1085.0;
    let a = characterise(&model, rpm, None, &AttractorOptions::default()).unwrap();
    let nd = Nondim::new(&model, rpm);
    let z = state_from_section(a.final_state);
    let map = |rtol: f64| {
        let mut it = Integrator::new(
            &nd,
            RkOptions {
                rtol,
                atol: rtol * 1e-2,
            },
        );
        rk::period_map(&mut it, z).unwrap().0
    };
    let (p10, p12) = (map(1e-10), map(1e-12));
    let err = (0..4).fold(0.0f64, |m, i| m.max((p10[i] - p12[i]).abs()));
    eprintln!("1085 rpm: period-map error at rtol 1e-10: {err:.2e} δ0");
    assert!(err * 20.0 <= DEFAULT_TOLERANCE, "{err}");
    // And the classification there is periodic, its defect far under the tolerance.
    assert!(a.class.period().is_some(), "{a:?}");
}

fn p2_map(it: &mut Integrator, z: [f64; 4]) -> ([f64; 4], Matrix4<f64>) {
    let (z1, m1) = rk::period_map(it, z).unwrap();
    let (z2, m2) = rk::period_map(it, z1).unwrap();
    (z2, m2 * m1)
}

/// The defective bearing at 1310 rpm is period-2 (the sweep reports period doubling there).
/// Its two section points are a fixed point of the twice-iterated period map: Newton on
/// `P²(z) − z` with the monodromy `M(P z)·M(z)` from the variational equations, started at the
/// section, converges to 1e-11 and lands within the tolerance of the section (the section's
/// own defect is ~1e-8); `P(z) ≠ z` by far more than the tolerance; and the multipliers of
/// `P²` (the orbit's Floquet multipliers) are inside the unit circle: a stable orbit.
#[test]
fn period_two_is_a_fixed_point_of_the_twice_iterated_map() {
    let model = Model::study_defective();
    let rpm = 1310.0;
    let a = characterise(&model, rpm, None, &AttractorOptions::default()).unwrap();
    assert_eq!(a.class, AttractorClass::Periodic { period: 2 }, "{a:?}");
    let nd = Nondim::new(&model, rpm);
    let mut it = Integrator::new(&nd, RkOptions::default());
    let mut z = state_from_section(a.poincare[0]);
    let mut res = f64::INFINITY;
    let mut m = Matrix4::identity();
    for _ in 0..10 {
        let (pz, mm) = p2_map(&mut it, z);
        m = mm;
        let g = Vector4::from_fn(|i, _| pz[i] - z[i]);
        res = g.amax();
        if res <= 1e-11 {
            break;
        }
        let step = (m - Matrix4::identity()).lu().solve(&g).unwrap();
        z = std::array::from_fn(|i| z[i] - step[i]);
    }
    assert!(res <= 1e-11, "Newton on P²: residual {res}");
    let sec = section_from_state(z);
    let d = (0..4).fold(0.0f64, |mx, i| mx.max((sec[i] - a.poincare[0][i]).abs()));
    assert!(d <= a.tolerance, "section vs P² fixed point: {d}");
    let (z1, _) = rk::period_map(&mut it, z).unwrap();
    let sep = (0..4).fold(0.0f64, |mx, i| mx.max((z1[i] - z[i]).abs()));
    assert!(sep > 100.0 * a.tolerance, "not a genuine period 2: {sep}");
    let mu = rk::floquet_multipliers(&m).unwrap();
    eprintln!("1310 rpm period-2 multipliers {mu:?}, separation {sep:.3e}");
    assert!(mu[0].norm() < 1.0, "{mu:?}");
}

fn bif(
    from: f64,
    to: f64,
    dir: Direction,
) -> (
    Vec<bearing::engine::bifurcation::BifurcationPoint>,
    bearing::engine::bifurcation::BifurcationSummary,
) {
    let mut spec = BifurcationSpec::new(Model::study_defective(), from, to, 10.0);
    spec.direction = dir;
    spec.max_points_per_speed = 128;
    let mut pts = Vec::new();
    let s = bifurcation(&spec, |p| {
        pts.push(p.clone());
        true
    })
    .unwrap();
    (pts, s)
}

/// Between 1060 and 1210 rpm the run-up stays on one period-1 orbit, while the run-down from
/// 1210 rpm follows another period-1 orbit, doubles at 1110 rpm and falls into a chaotic
/// attractor near 1070–1100 rpm (the rotor loses contact and strikes again): the diagram
/// reports hysteresis there, and every chaotic point has λ1 > 3 × spread. Independently of
/// the variational equations, two trajectories started 1e-9 δ0 apart on the chaotic attractor
/// separate at a rate of the same order as λ1 (a finite-time rate over 10 pairs, within a
/// factor 3 of λ1: single pairs fluctuate with the local stretching). At a speed where the
/// passes differ, a multistart search given the run-down's state finds at least the static
/// start's attractor and the given start's (of the run-down's class), says which start reached
/// which, and is reproducible by its seed.
#[test]
fn hysteresis_chaos_and_multistart() {
    let (pts, s) = bif(1060.0, 1210.0, Direction::UpDown);
    assert_eq!(pts.len(), 32);
    assert_eq!(s.points, 32);
    for p in &pts {
        eprintln!(
            "{} {} {} λ1 {:?} ± {:?}",
            p.pass.as_str(),
            p.speed_rpm,
            p.attractor.class.as_str(),
            p.attractor.lyapunov_per_s,
            p.attractor.lyapunov_spread
        );
    }
    eprintln!("hysteresis {:?}", s.hysteresis);
    assert!(!s.hysteresis.is_empty(), "{s:?}");
    let chaotic: Vec<_> = pts
        .iter()
        .filter(|p| p.attractor.class == AttractorClass::Chaotic)
        .collect();
    assert!(!chaotic.is_empty());
    for p in &chaotic {
        let (l, sp) = (
            p.attractor.lyapunov_per_s.unwrap(),
            p.attractor.lyapunov_spread.unwrap(),
        );
        assert!(l > 3.0 * sp && l > 0.0);
    }
    let c = chaotic[0];
    let nd = Nondim::new(&Model::study_defective(), c.speed_rpm);
    // The integrator's own error on the chaotic attractor, where the rotor loses contact and
    // strikes again: one period map at the diagram's rtol 1e-8 and at the default 1e-10 against
    // rtol 1e-12, over 20 section points, stays ≥ 50× under the tolerance (measured: 1.3e-6 and
    // 1.1e-8 δ0; 50× leaves room for other points of the attractor).
    for rtol in [1e-8, 1e-10] {
        let map = |r: f64, z: [f64; 4]| {
            let mut it = Integrator::new(
                &nd,
                RkOptions {
                    rtol: r,
                    atol: r * 1e-2,
                },
            );
            rk::period_map(&mut it, z).unwrap().0
        };
        let err = c.attractor.poincare[..20].iter().fold(0.0f64, |m, q| {
            let z = state_from_section(*q);
            let (a, b) = (map(rtol, z), map(1e-12, z));
            (0..4).fold(m, |m, i| m.max((a[i] - b[i]).abs()))
        });
        eprintln!(
            "{} rpm chaotic: period-map error at rtol {rtol:e}: {err:.2e}",
            c.speed_rpm
        );
        assert!(50.0 * err <= DEFAULT_TOLERANCE, "{err}");
    }
    let t = 1.0 / c.attractor.forcing_frequency_hz;
    let mut it = Integrator::new(&nd, RkOptions::default());
    let mut rates = Vec::new();
    let mut z = state_from_section(c.attractor.final_state);
    for _ in 0..10 {
        let mut w = z;
        w[0] += 1e-9;
        let mut n = 0;
        let mut d = 1e-9;
        while d < 1e-4 && n < 400 {
            z = rk::period_map(&mut it, z).unwrap().0;
            w = rk::period_map(&mut it, w).unwrap().0;
            d = (0..4).fold(0.0f64, |m, i| m.max((z[i] - w[i]).abs()));
            n += 1;
        }
        rates.push((d / 1e-9).ln() / (n as f64 * t));
    }
    let mean = rates.iter().sum::<f64>() / rates.len() as f64;
    let l = c.attractor.lyapunov_per_s.unwrap();
    eprintln!(
        "{} rpm: λ1 {l:.2}, pair separation rate {mean:.2} ({rates:?})",
        c.speed_rpm
    );
    assert!(mean > l / 3.0 && mean < 3.0 * l, "{mean} vs {l}");

    // Multistart where the passes differ: given the state of whichever pass's attractor the
    // static start does not reach.
    let h = &s.hysteresis[0];
    let model = Model::study_defective();
    let opts = AttractorOptions::default();
    let from_static = characterise(&model, h.speed_rpm, None, &opts).unwrap();
    let given_pt = pts
        .iter()
        .find(|p| p.speed_rpm == h.speed_rpm && !same_attractor(&p.attractor, &from_static))
        .unwrap();
    let ms = MultistartOptions {
        count: 3,
        size: 0.5,
        seed: 7,
    };
    let given = Some(given_pt.attractor.final_state);
    let found = multistart(&model, h.speed_rpm, given, &ms, &opts).unwrap();
    for f in &found {
        eprintln!(
            "{} rpm: {} {:?}",
            h.speed_rpm,
            f.attractor.class.as_str(),
            f.starts.iter().map(|s| s.kind).collect::<Vec<_>>()
        );
    }
    let total: usize = found.iter().map(|f| f.starts.len()).sum();
    assert_eq!(total, 2 + 3);
    let of = |k: StartKind| {
        found
            .iter()
            .position(|f| f.starts.iter().any(|s| s.kind == k))
            .unwrap()
    };
    let (is, ig) = (of(StartKind::Static), of(StartKind::Given));
    assert!(found.len() >= 2);
    assert_ne!(
        is, ig,
        "the static and the given start reach different attractors here"
    );
    assert_eq!(found[ig].attractor.class, given_pt.attractor.class);
    assert!(same_attractor(&found[is].attractor, &from_static));
    // Distinct entries are pairwise different attractors.
    for i in 0..found.len() {
        for j in i + 1..found.len() {
            assert!(!same_attractor(&found[i].attractor, &found[j].attractor));
        }
    }
    let again = multistart(&model, h.speed_rpm, given, &ms, &opts).unwrap();
    assert_eq!(again, found, "same seed, same answer");
}

/// At 1510 rpm the period-1 orbit has lost stability through a complex pair (Neimark–Sacker)
/// and the response is a torus: the section is a closed curve, λ1 ≈ 0 within its spread, and
/// the second frequency agrees with (a) the largest non-VC line of the response spectrum, f2
/// or VC − f2, within two resolution bins (the window's resolution), and (b) the angle of the
/// unstable period-1 orbit's complex multiplier pair, arg μ/(2π)·VC, within 10 %: close to the
/// bifurcation the torus rotates at the angle of the multipliers that left the unit circle,
/// the difference growing with the distance from it (1505–1525 rpm here).
#[test]
fn torus_second_frequency_matches_the_neimark_sacker_angle_and_the_spectrum() {
    let model = Model::study_defective();
    let rpm = 1510.0;
    let a = characterise(&model, rpm, None, &AttractorOptions::default()).unwrap();
    assert_eq!(a.class, AttractorClass::QuasiPeriodic, "{a:?}");
    let f2 = a.second_frequency_hz.unwrap();
    let vc = a.forcing_frequency_hz;
    let (l, s) = (a.lyapunov_per_s.unwrap(), a.lyapunov_spread.unwrap());
    assert!(l.abs() <= 3.0 * s, "λ1 {l} ± {s}");
    // The unstable period-1 orbit inside the invariant circle, by shooting from the section's
    // centroid (HB does not converge cold here).
    let n = a.poincare.len() as f64;
    let c: [f64; 4] = std::array::from_fn(|i| a.poincare.iter().map(|p| p[i]).sum::<f64>() / n);
    let mu = common::shooting_multipliers(&model, rpm, c, 1e-10, 30);
    assert!(
        mu[0].norm() > 1.0 && mu[0].im.abs() > 1e-6,
        "an unstable complex pair: {mu:?}"
    );
    let (re, im) = (mu[0].re, mu[0].im);
    let f_ns = im.atan2(re).abs() / (2.0 * std::f64::consts::PI) * vc;
    eprintln!("{rpm}: f2 {f2:.3} Hz, NS angle {f_ns:.3} Hz, VC {vc:.2}");
    assert!((f2 - f_ns).abs() <= 0.1 * f_ns, "{f2} vs {f_ns}");
    let sp = a.spectrum.unwrap();
    let hit = sp.peaks.iter().any(|p| {
        (p.frequency_hz - f2).abs() <= 2.0 * sp.resolution_hz
            || (p.frequency_hz - (vc - f2)).abs() <= 2.0 * sp.resolution_hz
    });
    assert!(hit, "no line at f2 or VC − f2: {:?}", sp.peaks);
}

/// Bad input is refused naming the field: a window too short to classify, a p limit out of
/// range, a grid too long, a bad start, bad multistart options.
#[test]
fn bad_input_names_the_field() {
    let m = Model::study_defective();
    let field = |e: EngineError| e.field().unwrap().to_string();
    let o = AttractorOptions {
        window_periods: 20,
        ..Default::default()
    };
    assert_eq!(
        field(characterise(&m, 1500.0, None, &o).unwrap_err()),
        "options.window_periods"
    );
    let o = AttractorOptions {
        max_period: 17,
        ..Default::default()
    };
    assert_eq!(
        field(characterise(&m, 1500.0, None, &o).unwrap_err()),
        "options.max_period"
    );
    let o = AttractorOptions::default();
    assert_eq!(
        field(characterise(&m, 1500.0, Some([0.0, f64::NAN, 0.0, 0.0]), &o).unwrap_err()),
        "start[1]"
    );
    assert_eq!(
        field(characterise(&m, 0.0, None, &o).unwrap_err()),
        "speed_rpm"
    );
    let spec = BifurcationSpec::new(m.clone(), 1000.0, 100_000.0, 1.0);
    assert_eq!(field(bifurcation(&spec, |_| true).unwrap_err()), "step_rpm");
    let mut spec = BifurcationSpec::new(m.clone(), 1000.0, 1100.0, 10.0);
    spec.max_points_per_speed = 0;
    assert_eq!(
        field(bifurcation(&spec, |_| true).unwrap_err()),
        "max_points_per_speed"
    );
    let ms = MultistartOptions {
        count: 65,
        ..Default::default()
    };
    assert_eq!(
        field(multistart(&m, 1500.0, None, &ms, &o).unwrap_err()),
        "multistart.count"
    );
}

/// The observer stops the diagram; a raised cancellation flag ends it with `Cancelled`.
#[test]
fn observer_stops_and_cancel_ends_the_diagram() {
    let spec = BifurcationSpec::new(Model::study_defective(), 1500.0, 1600.0, 10.0);
    let mut n = 0;
    let s = bifurcation(&spec, |_| {
        n += 1;
        n < 2
    })
    .unwrap();
    assert!(s.stopped);
    assert_eq!(s.points, 2);
    let flag = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(true));
    let r = bearing::engine::cancel::with_flag(flag, || bifurcation(&spec, |_| true));
    assert_eq!(r.unwrap_err(), EngineError::Cancelled);
}
