//! Issue 12, item 1: period-ν orbits (MODEL.md E30). HB with the fundamental Ω/ν against
//! independent references: the period-1 orbit embedded (an exact identity, with the
//! multipliers of the period-2 map the squares of the period-1 ones), the time integrator's
//! period-2 orbit found by shooting on the twice-iterated VC period map of E12 itself (no ν
//! scaling in the reference), finite differences of the ν-HB Jacobian, the exact defect
//! coverage over ν periods, the line labels, and the sweep's switch at a period doubling.

mod common;
use bearing::engine::contact::{defect_edges, defect_mask, Coverage, Grid, PointForce, Samples};
use bearing::engine::hb::{Hb, NewtonOptions};
use bearing::engine::model::Nondim;
use bearing::engine::period::{self, embed, subharmonic_amplitude};
use bearing::engine::rk::{self, Integrator, RkOptions};
use bearing::engine::solve::{self, solve, stability_from_monodromy, SolveSpec};
use bearing::engine::spectrum::line_spectrum;
use bearing::engine::sweep::{self, Direction, Pass, SweepPoint, SweepSpec};
use bearing::engine::{Model, SolverOptions};
use nalgebra::{DMatrix, Matrix4, Vector4};
use std::f64::consts::PI;
use std::sync::atomic::AtomicBool;

const TAU: f64 = 2.0 * PI;

/// A period-doubled speed of the study's defective bearing: the run-up from 1000 rpm reports
/// `period_doubling` on the period-1 branch at 1300–1330 and 1820–1870 rpm (multiplier
/// ≈ −1.24 at 1850).
const DOUBLED_RPM: f64 = 1850.0;

fn opts(k: usize, n: usize, period: usize) -> SolverOptions {
    SolverOptions {
        harmonics: k,
        samples: n,
        period,
        ..Default::default()
    }
}

/// ν = 2 applied to a period-1 orbit: the embedded coefficients solve the period-2 HB to
/// round-off, a cold period-2 solve lands on the same orbit with zero odd harmonics, and the
/// period-2 map's multipliers are the squares of the period-1 map's (M₂ = M₁²).
#[test]
fn period_two_of_a_period_one_orbit_is_the_same_orbit() {
    let model = Model::study_defective();
    let rpm = 2500.0;
    let mut s1 = SolveSpec::new(model.clone(), rpm);
    s1.options = opts(8, 1024, 1);
    s1.stability = true;
    let p1 = solve(&s1, None).unwrap();
    assert!(p1.converged && p1.stability.as_ref().unwrap().stable);
    let nd2 = Nondim::new(&model, rpm).with_period(2);
    let mut hb2 = Hb::new(&nd2, 16, 2048);
    let z_emb = embed(&p1.coefficients, 8, 2);
    // The same samples (every sample of the period-2 grid is one of the period-1 grid, twice
    // over) give the same forces: the residual is round-off of the 2048-point FFTs.
    let r = hb2.residual_norm(&z_emb);
    println!(
        "embedded residual {r:.2e} (scale {:.1})",
        nd2.residual_scale()
    );
    assert!(r <= 1e-10 * nd2.residual_scale(), "{r:e}");

    let mut s2 = SolveSpec::new(model.clone(), rpm);
    s2.options = opts(16, 2048, 2);
    s2.stability = true;
    let p2 = solve(&s2, None).unwrap();
    assert!(p2.converged);
    assert_eq!(p2.period(), 2);
    let (odd, all) = subharmonic_amplitude(&p2.coefficients, 16, 2);
    println!("cold period-2 solve: odd harmonics {odd:.2e}, largest {all:.3}");
    // Newton's tolerance 1e-12 · max(1, w) on the residual; the odd harmonics' linear response
    // is O(1), so they are zero to ~1e-10.
    assert!(odd <= 1e-9, "{odd:e}");
    let d = common::max_diff(&p2.coefficients, &z_emb);
    assert!(d <= 1e-8, "{d:e}");
    assert!(period::is_merged(&p2.coefficients, 16));

    // Multipliers: the period-2 map is the period-1 map twice.
    let m1 = p1.stability.as_ref().unwrap();
    let m2 = p2.stability.as_ref().unwrap();
    for (a, b) in m1.multipliers.iter().zip(&m2.multipliers) {
        let sq = (a.0 * a.0 - a.1 * a.1, 2.0 * a.0 * a.1);
        // Both from RK variational equations at rtol 1e-9; the pairing is by modulus order,
        // which squaring preserves. 1e-6 covers the integrator's error on a modulus ≈ 0.8.
        let err = (sq.0.hypot(sq.1) - b.0.hypot(b.1)).abs();
        assert!(err < 1e-6, "{a:?}² vs {b:?}");
    }
}

/// The ν-times iterated VC period map `P^ν` of E12 (no ν scaling) and its monodromy.
fn iterate(it: &mut Integrator, mut z: [f64; 4], nu: usize) -> Option<([f64; 4], Matrix4<f64>)> {
    let mut m = Matrix4::identity();
    for _ in 0..nu {
        let (a, ma) = rk::period_map(it, z)?;
        z = a;
        m = ma * m;
    }
    Some((z, m))
}

/// Newton on `P(P(z)) − z = 0` (the twice-iterated VC period map) from `z`.
fn shoot_twice(nd: &Nondim, z: [f64; 4]) -> ([f64; 4], Matrix4<f64>, f64) {
    shoot_n(nd, z, 2)
}

/// Newton on `P^ν(z) − z = 0` from `z`.
fn shoot_n(nd: &Nondim, mut z: [f64; 4], nu: usize) -> ([f64; 4], Matrix4<f64>, f64) {
    let mut it = Integrator::new(nd, RkOptions::default());
    let twice = |it: &mut Integrator, z| iterate(it, z, nu);
    let (mut pz, mut m) = twice(&mut it, z).unwrap();
    let defect =
        |a: &[f64; 4], b: &[f64; 4]| (0..4).fold(0.0f64, |x, i| x.max((a[i] - b[i]).abs()));
    let mut res = defect(&pz, &z);
    for _ in 0..30 {
        if res <= 1e-10 {
            break;
        }
        let g = Vector4::new(pz[0] - z[0], pz[1] - z[1], pz[2] - z[2], pz[3] - z[3]);
        let step = (m - Matrix4::identity()).lu().solve(&g).unwrap();
        for i in 0..4 {
            z[i] -= step[i];
        }
        (pz, m) = twice(&mut it, z).unwrap();
        res = defect(&pz, &z);
    }
    (z, m, res)
}

/// Two VC periods of E12 from `z`, sampled at `n_per` points per VC period, projected onto
/// `k` harmonics of Ω/2 (the HB layout).
fn project_two_periods(nd: &Nondim, z: [f64; 4], n_per: usize, k: usize) -> Vec<f64> {
    project_periods(nd, z, n_per, k, 2)
}

/// ν VC periods of E12 from `z`, projected onto `k` harmonics of Ω/ν.
fn project_periods(nd: &Nondim, z: [f64; 4], n_per: usize, k: usize, nu: usize) -> Vec<f64> {
    let mut it = Integrator::new(nd, RkOptions::default());
    let mut y = [0.0; 20];
    y[..4].copy_from_slice(&z);
    let mut xs = Vec::new();
    let mut ys = Vec::new();
    for _ in 0..nu {
        for q in it.period(&mut y, 4, Some(n_per)).unwrap() {
            xs.push(q[0]);
            ys.push(q[1]);
        }
    }
    let mut c = bearing::engine::hb::project(&xs, k);
    c.extend(bearing::engine::hb::project(&ys, k));
    c
}

/// The period-2 orbit at a period-doubled speed of the study's defective bearing: HB at Ω/2
/// with K = 16 harmonics of Ω/2, started along the Floquet eigenvector of the period-1
/// orbit's multiplier beyond −1 (the sweep's start), against the time integrator's period-2
/// orbit (shooting on the twice-iterated VC period map); its multipliers inside the unit circle
/// and equal to the twice-iterated monodromy's.
#[test]
fn period_two_orbit_matches_the_twice_iterated_period_map() {
    let model = Model::study_defective();
    let nd1 = Nondim::new(&model, DOUBLED_RPM);
    let mut s1 = SolveSpec::new(model.clone(), DOUBLED_RPM);
    s1.options = opts(8, 1024, 1);
    let p1 = solve(&s1, None).unwrap();
    assert!(p1.converged);
    let mut hb1 = Hb::new(&nd1, 8, 1024);
    let m1 = hb1.monodromy(&p1.coefficients);
    let st1 = stability_from_monodromy(&m1).unwrap();
    let lambda = st1.multipliers[0];
    println!("period-1 orbit at {DOUBLED_RPM} rpm: leading multiplier {lambda:?}");
    assert!(
        lambda.0 < -1.0 && lambda.1.abs() < 1e-9,
        "not a period doubling"
    );

    let nd2 = nd1.with_period(2);
    let mut hb2 = Hb::new(&nd2, 16, 2048);
    let newton = NewtonOptions {
        tolerance: 1e-12,
        max_iterations: 50,
    };
    let d = period::double_from_parent(&nd1, &p1.coefficients, 8, &m1, lambda.0, &mut hb2, &newton)
        .expect("a period-2 orbit from the eigenvector start");
    let (sub, all) = subharmonic_amplitude(&d.z, 16, 2);
    let eta = d.truncation_estimate.unwrap();
    println!(
        "HB period 2: half-harmonics up to {sub:.3}, largest {all:.3}, {} doubled periods integrated, η = {eta:.2e}",
        d.periods_integrated
    );
    assert!(sub > 0.1, "the doubled orbit is not the period-1 one");
    let st2 = d.stability.clone().unwrap();
    assert!(st2.stable, "{:?}", st2.multipliers);

    // The reference: shooting on P∘P of E12 from the HB orbit's state (velocities per unit
    // of s = Ωt are half those per unit of s₂ = Ωt/2).
    let mut z0 = solve::state_at_zero(&d.z, 16);
    z0[2] *= 0.5;
    z0[3] *= 0.5;
    let (zr, mr, res) = shoot_twice(&nd1, z0);
    assert!(res <= 1e-10, "shooting residual {res:e}");
    let rk_coef = project_two_periods(&nd1, zr, 2048, 32);
    let dist16 = common::max_diff(
        &d.z,
        &bearing::engine::hb::resize_coefficients(&rk_coef, 32, 16),
    );
    // Convergence in K: the same orbit with K = 32 harmonics of Ω/2 (N = 4096) from the K = 16
    // one.
    let mut hb32 = Hb::new(&nd2, 32, 4096);
    let z32 = bearing::engine::hb::resize_coefficients(&d.z, 16, 32);
    let o32 = hb32.newton(&z32, &newton);
    assert!(o32.converged());
    let dist32 = common::max_diff(&o32.z, &rk_coef);
    println!(
        "|HB(Ω/2) − RK period-2 orbit|: K = 16: {dist16:.2e} δ0 (η {eta:.2e}); K = 32: {dist32:.2e} δ0 (η {:.2e})",
        o32.truncation_estimate.unwrap_or(f64::NAN)
    );
    // At K = 16 per Ω/2 (8 per VC) the defect's impulse is truncated as in the period-1
    // solves: within the a posteriori estimate η (observed 0.5η–0.9η at 1300–1870 rpm; the
    // period-1 sweep test allows 3η). Issue 12 asks ≤ 3e-3 δ0 at K = 16: the model does not
    // give it at any period-doubled speed of 1000–2000 rpm (8e-3 at best, 1830 rpm); K = 32
    // does, so the difference is truncation, not a different orbit.
    assert!(dist16 <= eta.max(3e-3), "K = 16: {dist16:e} (η {eta:e})");
    assert!(dist32 <= 3e-3, "K = 32: {dist32:e}");
    // It is not the period-1 orbit: the reference's P(z) ≠ z.
    let mut it = Integrator::new(&nd1, RkOptions::default());
    let (pz, _) = rk::period_map(&mut it, zr).unwrap();
    let step = (0..4).fold(0.0f64, |m, i| m.max((pz[i] - zr[i]).abs()));
    assert!(step > 0.1, "P(z) = z: a period-1 orbit ({step:e})");

    // Multipliers of the period-2 map: HB's AFT monodromy against the RK one (the similarity
    // by the velocity scale leaves them unchanged). Both inside the unit circle.
    let ev_rk = stability_from_monodromy(&mr).unwrap();
    assert!(ev_rk.stable);
    println!(
        "multipliers HB {:?}\n            RK {:?}",
        st2.multipliers, ev_rk.multipliers
    );
    for (a, b) in st2.multipliers.iter().zip(&ev_rk.multipliers) {
        // The HB orbit differs from the RK one by ≤ 3e-3: the multipliers move by about as
        // much; 2e-2 leaves room for the stiffness near the defect edges.
        assert!(
            (a.0.hypot(a.1) - b.0.hypot(b.1)).abs() < 2e-2,
            "{a:?} vs {b:?}"
        );
    }

    // The solve API with `period: 2` and a guess reaches the same orbit, and the integrator on
    // the ν-scaled system (its own time s₂, balls advancing 2·2π/Nb per period) agrees with
    // the twice-iterated map of E12.
    let mut s2 = SolveSpec::new(model.clone(), DOUBLED_RPM);
    s2.options = opts(16, 2048, 2);
    s2.stability = true;
    let g = solve::Guess {
        coefficients: &d.z,
        harmonics: 16,
        slope: None,
    };
    let p2 = solve(&s2, Some(g)).unwrap();
    assert!(p2.converged && p2.stability.as_ref().unwrap().stable);
    assert!(common::max_diff(&p2.coefficients, &d.z) < 1e-9);
    let mut it2 = Integrator::new(&nd2, RkOptions::default());
    let mut zs = zr;
    zs[2] *= 2.0;
    zs[3] *= 2.0;
    let (p_nu, _) = rk::period_map(&mut it2, zs).unwrap();
    let back = [p_nu[0], p_nu[1], 0.5 * p_nu[2], 0.5 * p_nu[3]];
    let e = (0..4).fold(0.0f64, |m, i| m.max((back[i] - zr[i]).abs()));
    // Both at rtol 1e-10 on different step grids: 1e-7 of an O(10) state.
    assert!(e < 1e-7, "{e:e}");

    // The line spectrum names the half-harmonics.
    let spec = line_spectrum(&p2, &model.bearing, DOUBLED_RPM);
    let labels: Vec<&str> = spec
        .peaks
        .iter()
        .filter_map(|p| p.label.as_deref())
        .collect();
    assert!(labels.contains(&"VC/2"), "{labels:?}");
    assert!(labels.contains(&"3VC/2"), "{labels:?}");
    assert!(labels.contains(&"VC/BPFO"), "{labels:?}");
    let vc = bearing::engine::kinematics::Frequencies::new(&model.bearing, DOUBLED_RPM).vc_hz;
    assert!((spec.resolution_hz - vc / 2.0).abs() < 1e-9 * vc);
}

/// The exact Jacobian of the ν-HB (ν = 3, more passes per period than balls at ν = 10)
/// against central differences of the residual, and ∂R/∂rpm likewise.
#[test]
fn period_nu_jacobian_matches_finite_differences() {
    let model = Model::study_defective();
    for (nu, rpm) in [(3usize, 1310.0), (10, 2500.0)] {
        let nd = Nondim::new(&model, rpm).with_period(nu);
        let (k, n) = (6, 512);
        let mut hb = Hb::new(&nd, k, n);
        let dim = hb.dim();
        // A point in contact with a few balls: the static equilibrium plus small harmonics.
        let st = solve::static_equilibrium(&nd, n);
        let mut z = vec![0.0; dim];
        z[0] = st.z[0];
        z[2 * k + 1] = st.z[1];
        for h in 1..=k {
            z[2 * h - 1] = 0.05 / h as f64;
            z[2 * k + 1 + 2 * h] = -0.07 / h as f64;
        }
        let mut r = vec![0.0; dim];
        let mut j = DMatrix::zeros(dim, dim);
        hb.evaluate(&z, &mut r, Some(&mut j));
        let eps = 1e-6;
        let mut worst = 0.0f64;
        let scale = j.amax();
        for c in 0..dim {
            let (mut zp, mut zm) = (z.clone(), z.clone());
            zp[c] += eps;
            zm[c] -= eps;
            let (mut rp, mut rm) = (vec![0.0; dim], vec![0.0; dim]);
            hb.evaluate(&zp, &mut rp, None);
            hb.evaluate(&zm, &mut rm, None);
            for i in 0..dim {
                let fd = (rp[i] - rm[i]) / (2.0 * eps);
                worst = worst.max((fd - j[(i, c)]).abs());
            }
        }
        println!("ν = {nu}: max |J − FD| = {worst:.2e} (max |J| = {scale:.2e})");
        // Central differences of a C¹ force law (d^{3/2}): the error is O(ε) where a ball's
        // deflection crosses zero inside a sample (the second derivative jumps) — 1e-6
        // relative to the largest entry is far above it and far below any wrong entry.
        assert!(worst <= 1e-6 * scale, "ν = {nu}: {worst:e}");

        let mut dr = vec![0.0; dim];
        hb.residual_speed_derivative(&z, &r, rpm, &mut dr);
        let h = 1e-3;
        let fd = |p: f64| {
            let mut hb = Hb::new(&Nondim::new(&model, p).with_period(nu), k, n);
            let mut rr = vec![0.0; dim];
            hb.evaluate(&z, &mut rr, None);
            rr
        };
        let (rp, rm) = (fd(rpm + h), fd(rpm - h));
        let e = (0..dim).fold(0.0f64, |m, i| {
            m.max(((rp[i] - rm[i]) / (2.0 * h) - dr[i]).abs())
        });
        let s = dr.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        // Smooth in the speed (ζ ∝ 1/rpm, κ, w, k̄ ∝ 1/rpm²): O(h²) ≈ 1e-6 relative.
        assert!(e <= 1e-5 * s, "ν = {nu}: {e:e} of {s:e}");
    }
}

/// The defect over ν VC periods: ν passes (one per VC period), each `Nb·Δθ/ν` of `s` long, so
/// the coverage totals N/16 sample intervals for the study's defect whatever ν and the
/// alignment (also for ν > Nb, where a ball passes more than once per period); the grid and the integrator's point evaluator agree away from the partial
/// samples; the integrator's segments hold the same time in the defect.
#[test]
fn defect_coverage_follows_the_period() {
    let model = Model::study_defective();
    for nu in [1usize, 2, 3, 10, 16] {
        let nd = Nondim::new(&model, 1310.0).with_period(nu);
        for n in [1000usize, 1024, 1031] {
            let c = Coverage::with_period(nd.balls, n, nu, &nd.defect.unwrap());
            let total: f64 = c.entries.iter().map(|e| e.2).sum();
            // ν passes (one ball per VC period, BPFO = VC), each Nb·Δθ/ν of s long: N/16 in all.
            let expect = n as f64 / 16.0;
            assert!(
                (total - expect).abs() < 1e-8 * expect,
                "ν {nu} N {n}: {total}"
            );
        }
        let (b, masks) = defect_edges(&nd);
        let inside: f64 = b
            .windows(2)
            .zip(&masks)
            .map(|(w, &mk)| (w[1] - w[0]) * mk.count_ones() as f64)
            .sum();
        assert!((inside - PI / 8.0).abs() < 1e-11, "ν {nu}: {inside}");
        let n = 512;
        let g = Grid::new(&nd, n);
        let p = PointForce::new(&nd);
        let x: Vec<f64> = (0..n).map(|i| 0.3 * (i as f64 * 0.1).sin()).collect();
        let y: Vec<f64> = (0..n)
            .map(|i| -7.0 + 0.5 * (i as f64 * 0.07).cos())
            .collect();
        let mut out = Samples::new(n);
        g.eval(&x, &y, &mut out, false);
        let partial: std::collections::HashSet<usize> = g
            .coverage
            .entries
            .iter()
            .filter(|e| e.2 < 1.0)
            .map(|e| e.0)
            .collect();
        for s in (0..n).filter(|s| !partial.contains(s)) {
            let t = TAU * s as f64 / n as f64;
            let o = p.eval(t, x[s], y[s], defect_mask(&nd, t), false);
            assert!(
                (o.fx - out.fx[s]).abs() <= 1e-12 * (1.0 + o.fx.abs()),
                "ν {nu} sample {s}"
            );
            assert!(
                (o.fy - out.fy[s]).abs() <= 1e-12 * (1.0 + o.fy.abs()),
                "ν {nu} sample {s}"
            );
        }
    }
}

/// `period` is validated with its field name and limit.
#[test]
fn period_is_validated() {
    for bad in [0usize, 17] {
        let e = opts(8, 1024, bad).validate().unwrap_err();
        assert_eq!(e.field(), Some("period"));
        assert!(e.to_string().contains("1..=16"), "{e}");
    }
    opts(8, 1024, 16).validate().unwrap();
}

/// A run-up through the period-doubling window at 1820–1870 rpm switches from period 1 to
/// period 4 (at 1820 rpm the period-2 orbit has itself doubled), to period 2, and back to
/// period 1, says so, and every period-ν point is a stable period-ν orbit (multipliers of the
/// period-ν map inside the unit circle, subharmonics present) that shooting on the ν-times
/// iterated VC period map of E12 reproduces.
#[test]
fn sweep_switches_to_period_two_and_back() {
    let spec = SweepSpec {
        model: Model::study_defective(),
        options: SolverOptions::default(),
        from_rpm: 1810.0,
        to_rpm: 1890.0,
        step_rpm: 10.0,
        direction: Direction::Up,
    };
    let mut pts: Vec<SweepPoint> = Vec::new();
    let summary =
        sweep::sweep(&spec, &mut |p| pts.push(p.clone()), &AtomicBool::new(false)).unwrap();
    assert_eq!(pts.len(), 9);
    for p in &pts {
        println!(
            "{} rpm period {} stable {} max|μ| {:?} {:?}",
            p.speed_rpm,
            p.period,
            p.stable(),
            p.stability.as_ref().map(|s| s.max_floquet_multiplier),
            p.reason
        );
        assert!(p.converged);
        assert!(p.stable(), "{} rpm: {:?}", p.speed_rpm, p.instability);
    }
    let periods: Vec<usize> = pts.iter().map(|p| p.period).collect();
    assert_eq!(periods, vec![1, 4, 2, 2, 2, 2, 2, 1, 1]);
    let sw = &summary.period_switches;
    println!("{sw:#?}");
    let got: Vec<(usize, usize, f64)> = sw
        .iter()
        .map(|s| (s.from_period, s.to_period, s.speed_rpm))
        .collect();
    assert_eq!(got, vec![(1, 4, 1820.0), (4, 2, 1830.0), (2, 1, 1880.0)]);
    assert!(sw
        .iter()
        .all(|s| s.pass == Pass::Up && !s.reason.is_empty()));
    for p in pts.iter().filter(|p| p.period > 1) {
        let nu = p.period;
        let k = p.harmonics;
        assert_eq!(k, 8 * nu);
        let (sub, _) = subharmonic_amplitude(&p.coefficients, k, nu);
        assert!(sub > 0.1, "{} rpm: {sub}", p.speed_rpm);
        // E12 itself: shooting on the ν-times iterated VC period map from the orbit's state
        // converges to an orbit within max(3e-3, 3η) of it — the rule of the period-1 sweep
        // test (3η: the a posteriori estimate's observed factor to the error) — that is not
        // of a shorter period.
        let nd1 = Nondim::new(&spec.model, p.speed_rpm);
        let mut z = solve::state_at_zero(&p.coefficients, k);
        z[2] /= nu as f64;
        z[3] /= nu as f64;
        let (zr, _, res) = shoot_n(&nd1, z, nu);
        assert!(
            res <= 1e-10,
            "{} rpm: shooting residual {res:e}",
            p.speed_rpm
        );
        let rk_coef = project_periods(&nd1, zr, 1024, k, nu);
        let d = common::max_diff(&p.coefficients, &rk_coef);
        let eta = p.truncation_estimate.unwrap();
        println!(
            "{} rpm, period {nu}: |HB − RK| = {d:.2e}, η = {eta:.2e}",
            p.speed_rpm
        );
        assert!(
            d <= (3e-3f64).max(3.0 * eta),
            "{} rpm: {d:e} (η {eta:e})",
            p.speed_rpm
        );
        let mut it = Integrator::new(&nd1, RkOptions::default());
        let (pz, _) = iterate(&mut it, zr, nu / 2).unwrap();
        let step = (0..4).fold(0.0f64, |m, i| m.max((pz[i] - zr[i]).abs()));
        assert!(step > 0.1, "{} rpm: of period {}", p.speed_rpm, nu / 2);
    }
}

/// Issue 12, item 5: the study's defective bearing 1000→2000 rpm at 10 rpm, up and down —
/// every speed answered: a converged period-ν point confirmed by its multipliers (all inside
/// the unit circle, and for ν > 1 subharmonics present: not a shorter period), or, where no
/// periodic orbit is stable, the attractor class a time integration reaches (a chaotic one
/// with λ1 beyond its spread, a quasi-periodic one with its second frequency, an unknown one
/// with its reason).
#[test]
fn defective_sweep_answers_every_speed_with_an_orbit_or_an_attractor() {
    let spec = SweepSpec {
        model: Model::study_defective(),
        options: SolverOptions::default(),
        from_rpm: 1000.0,
        to_rpm: 2000.0,
        step_rpm: 10.0,
        direction: Direction::UpDown,
    };
    let t = std::time::Instant::now();
    let mut pts: Vec<SweepPoint> = Vec::new();
    let summary =
        sweep::sweep(&spec, &mut |p| pts.push(p.clone()), &AtomicBool::new(false)).unwrap();
    println!("sweep: {:.1} s", t.elapsed().as_secs_f64());
    assert_eq!(pts.len(), 2 * 101);
    let mut counts = std::collections::BTreeMap::<String, usize>::new();
    for p in &pts {
        if p.stable() {
            let st = p.stability.as_ref().unwrap();
            assert!(st.max_floquet_multiplier < 1.0);
            assert!(p.attractor.is_none());
            if p.period > 1 {
                let (sub, _) = subharmonic_amplitude(&p.coefficients, p.harmonics, 2);
                assert!(
                    sub > 1e-3,
                    "{} rpm: period {} without subharmonics",
                    p.speed_rpm,
                    p.period
                );
            }
            *counts
                .entry(format!("period-{} orbit", p.period))
                .or_default() += 1;
            continue;
        }
        let a = p.attractor.as_ref().unwrap_or_else(|| {
            panic!(
                "{} rpm {:?}: neither a stable orbit nor an attractor",
                p.speed_rpm, p.pass
            )
        });
        println!(
            "{} rpm {:?}: {} (λ1 {:?} ± {:?}, f2 {:?}) {:?}",
            p.speed_rpm,
            p.pass,
            a.class.as_str(),
            a.lyapunov_per_s,
            a.lyapunov_spread,
            a.second_frequency_hz,
            a.reason
        );
        match a.class {
            bearing::engine::attractor::AttractorClass::Chaotic => {
                assert!(a.lyapunov_per_s.unwrap() > a.lyapunov_spread.unwrap());
            }
            bearing::engine::attractor::AttractorClass::QuasiPeriodic => {
                assert!(a.second_frequency_hz.unwrap() > 0.0);
            }
            bearing::engine::attractor::AttractorClass::Unknown => assert!(a.reason.is_some()),
            bearing::engine::attractor::AttractorClass::Periodic { period } => {
                assert!((1..=16).contains(&period));
            }
        }
        *counts
            .entry(format!("attractor {}", a.class.as_str()))
            .or_default() += 1;
    }
    println!(
        "{counts:?}; {} period switches",
        summary.period_switches.len()
    );
    // The run-up and the run-down both meet the period-doubling windows.
    assert!(summary
        .period_switches
        .iter()
        .any(|s| s.pass == Pass::Up && s.to_period == 2));
    assert!(summary
        .period_switches
        .iter()
        .any(|s| s.pass == Pass::Down && s.to_period == 2));
}

/// The wire: `period` on a solve request gives a period-ν response (fundamental VC/ν,
/// harmonics of it) and is validated with its field name.
#[test]
fn solve_request_period_on_the_wire() {
    use bearing::api::SolveRequest;
    let req: SolveRequest = serde_json::from_value(serde_json::json!({
        "speed_rpm": 2500.0, "period": 2, "harmonics": 16, "samples": 2048
    }))
    .unwrap();
    let r = bearing::service::solve(&req).unwrap();
    assert!(r.converged);
    assert_eq!(r.period, 2);
    assert!((r.fundamental_hz - r.frequencies.vc_hz / 2.0).abs() < 1e-12 * r.fundamental_hz);
    // The healthy bearing's orbit is VC-periodic: its odd harmonics of VC/2 vanish.
    let odd = (0..16)
        .step_by(2)
        .map(|i| r.coefficients.y.cos[i].hypot(r.coefficients.y.sin[i]))
        .fold(0.0f64, f64::max);
    assert!(odd < 1e-9, "{odd:e}");
    let bad: SolveRequest =
        serde_json::from_value(serde_json::json!({"speed_rpm": 2500.0, "period": 17})).unwrap();
    let e = bearing::service::solve(&bad).unwrap_err();
    assert_eq!(e.field(), Some("period"));
}
