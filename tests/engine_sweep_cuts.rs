//! Issue 14's cuts in the defective sweep's low-speed work, each checked against the full
//! computation it replaces: the capped Newton trials of the period-doubling start
//! ([`period::try_doubled`] against [`period::solve_doubled`]), and the characterisation from
//! an integration already seen settled ([`attractor::characterise_settled`] against
//! [`attractor::characterise`] with its own transient).

mod common;
use bearing::engine::attractor::{self, AttractorClass, AttractorOptions};
use bearing::engine::hb::{Hb, NewtonOptions};
use bearing::engine::model::Nondim;
use bearing::engine::period;
use bearing::engine::solve::{solve, stability_from_monodromy, SolveSpec};
use bearing::engine::{Model, SolverOptions};

/// Period-doubled speed of the study's defective bearing (engine_period.rs: multiplier ≈ −1.24).
const DOUBLED_RPM: f64 = 1850.0;

fn newton() -> NewtonOptions {
    NewtonOptions {
        tolerance: 1e-12,
        max_iterations: 50,
    }
}

/// The period-2 orbit at 1850 rpm found by the eigenvector start (whose Newton trials are now
/// capped), then both Newtons from that orbit perturbed by 1 % of its largest coefficient in
/// every coefficient: the trial converges within its cap to the orbit the uncapped Newton
/// finds. Tolerance 1e-8 × (1 + max |z|): both stop at ‖R‖ ≤ 1e-12 × scale on a
/// well-conditioned orbit (largest multiplier ≈ 0.91, far from 1), so they agree to round-off
/// amplified by the Jacobian's condition; any other orbit (the phase-shifted twin differs in
/// its half-harmonics by O(0.1–1)) fails it.
#[test]
fn capped_trial_lands_on_the_uncapped_newtons_orbit() {
    let model = Model::study_defective();
    let nd1 = Nondim::new(&model, DOUBLED_RPM);
    let mut s1 = SolveSpec::new(model.clone(), DOUBLED_RPM);
    s1.options = SolverOptions {
        harmonics: 8,
        samples: 1024,
        ..Default::default()
    };
    let p1 = solve(&s1, None).unwrap();
    assert!(p1.converged);
    let mut hb1 = Hb::new(&nd1, 8, 1024);
    let m1 = hb1.monodromy(&p1.coefficients);
    let lambda = stability_from_monodromy(&m1).unwrap().multipliers[0].0;
    assert!(lambda < -1.0, "not a period doubling: {lambda}");
    let mut hb2 = Hb::new(&nd1.with_period(2), 16, 2048);
    let d = period::double_from_parent(&nd1, &p1.coefficients, 8, &m1, lambda, &mut hb2, &newton())
        .expect("a period-2 orbit from the eigenvector start");
    assert!(d.stability.as_ref().unwrap().stable);

    let big = d.z.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let guess: Vec<f64> =
        d.z.iter()
            .enumerate()
            .map(|(i, v)| v + 1e-2 * big * if i % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
    let full = period::solve_doubled(&mut hb2, &guess, &newton()).expect("uncapped Newton");
    let trial = period::try_doubled(&mut hb2, &guess, &newton()).expect("capped trial");
    println!(
        "uncapped {} iterations, trial {} (cap {})",
        full.iterations,
        trial.iterations,
        period::TRIAL_ITERATIONS
    );
    assert!(trial.iterations <= period::TRIAL_ITERATIONS);
    let diff = common::max_diff(&full.z, &trial.z);
    assert!(diff <= 1e-8 * (1.0 + big), "orbits differ by {diff:.3e}");
    let diff_d = common::max_diff(&d.z, &trial.z);
    assert!(
        diff_d <= 1e-8 * (1.0 + big),
        "not the start's orbit: {diff_d:.3e}"
    );

    // A start far from it (the orbit's coefficients tripled): whatever the trial returns, the
    // uncapped Newton from the same start finds an orbit too (the cap only gives up early).
    let far: Vec<f64> = d.z.iter().map(|v| 3.0 * v).collect();
    if period::try_doubled(&mut hb2, &far, &newton()).is_some() {
        assert!(
            period::solve_doubled(&mut hb2, &far, &newton()).is_some(),
            "the trial found an orbit the uncapped Newton does not"
        );
    }
}

/// At 1880 rpm the defective bearing's period-1 orbit is stable (largest multiplier ≈ 0.954):
/// 400 periods of E12 from the HB orbit's state settle its Poincaré section to within 1e-6 δ0,
/// under the sweep's 1e-5 (the precondition, asserted). From there the settled characterisation
/// (no transient blocks) and the full one (200-period minimum transient, then blocks) give the
/// same class and the same λ1: both Benettin runs follow the same settled orbit over 128
/// periods from the same tangent start, the state differing by less than the 1e-6 left, and
/// agree to far better than 1e-2 relative, which still leaves λ1 of another attractor out.
#[test]
fn settled_characterisation_agrees_with_the_full_one() {
    let model = Model::study_defective();
    let rpm = 1880.0;
    let s = SolveSpec::new(model.clone(), rpm);
    let sol = solve(&s, None).unwrap();
    assert!(sol.converged);
    let (mut it, mut y) = common::jump_integration(&model, rpm, &sol.coefficients, sol.harmonics);
    let mut worst = 0.0f64;
    for n in 0..400 {
        let prev = y;
        it.period(&mut y, 4, None).unwrap();
        if n >= 300 {
            worst = worst.max((0..4).fold(0.0f64, |m, i| m.max((y[i] - prev[i]).abs())));
        }
    }
    assert!(worst <= 1e-6, "section not settled: {worst:.2e}");

    let opts = AttractorOptions {
        spectrum: false,
        trajectory_periods: 0,
        ..Default::default()
    };
    let start = attractor::section_from_state([y[0], y[1], y[2], y[3]]);
    let quick = attractor::characterise_settled(&model, rpm, start, &opts).unwrap();
    let full = attractor::characterise(&model, rpm, Some(start), &opts).unwrap();
    println!(
        "settled: {:?} λ1 {:?} after {} periods; full: {:?} λ1 {:?} after {}",
        quick.class,
        quick.lyapunov_per_s,
        quick.transient_periods,
        full.class,
        full.lyapunov_per_s,
        full.transient_periods
    );
    assert_eq!(quick.class, AttractorClass::Periodic { period: 1 });
    assert_eq!(full.class, quick.class);
    let (lq, lf) = (quick.lyapunov_per_s.unwrap(), full.lyapunov_per_s.unwrap());
    assert!(lq < 0.0);
    assert!((lq - lf).abs() <= 1e-2 * lf.abs(), "λ1 {lq} vs {lf}");
    // Only λ1's warm-up precedes the window.
    assert_eq!(quick.transient_periods, opts.lyapunov_warmup_periods);
    assert!(full.transient_periods >= quick.transient_periods + opts.transient_periods_min);
}

/// With the sweep's option `periodic_lyapunov_from_monodromy`, the settled characterisation
/// of the same 1880 rpm start takes λ1 of its periodic window from the period map's monodromy
/// like the full one (no Benettin warm-up, so no transient period at all), and both give the
/// closed form of an elliptic orbit, λ1 = −c/(2m) (the attractor module doc), within their
/// spread; Benettin's estimate of the same orbit scatters by ±0.4 1/s about it.
#[test]
fn settled_characterisation_takes_a_periodic_windows_exponent_from_its_monodromy() {
    let model = Model::study_defective();
    let rpm = 1880.0;
    let sol = solve(&SolveSpec::new(model.clone(), rpm), None).unwrap();
    let (mut it, mut y) = common::jump_integration(&model, rpm, &sol.coefficients, sol.harmonics);
    for _ in 0..400 {
        it.period(&mut y, 4, None).unwrap();
    }
    let opts = AttractorOptions {
        spectrum: false,
        trajectory_periods: 0,
        periodic_lyapunov_from_monodromy: true,
        ..Default::default()
    };
    let start = attractor::section_from_state([y[0], y[1], y[2], y[3]]);
    let quick = attractor::characterise_settled(&model, rpm, start, &opts).unwrap();
    let full = attractor::characterise(&model, rpm, Some(start), &opts).unwrap();
    assert_eq!(quick.class, AttractorClass::Periodic { period: 1 });
    assert_eq!(full.class, quick.class);
    assert_eq!(quick.transient_periods, 0);
    let bound = -model.rotor.damping_n_s_per_m / (2.0 * model.rotor.mass_kg);
    for a in [&quick, &full] {
        let (l, spread) = (a.lyapunov_per_s.unwrap(), a.lyapunov_spread.unwrap());
        assert!(
            (l - bound).abs() <= 1e-3 * bound.abs() + spread,
            "λ1 {l} ± {spread} vs −c/(2m) = {bound}"
        );
    }
}

/// The settled characterisation validates its input like the full one.
#[test]
fn settled_characterisation_names_a_bad_start() {
    let model = Model::study_defective();
    let e = attractor::characterise_settled(
        &model,
        1880.0,
        [f64::NAN, 0.0, 0.0, 0.0],
        &AttractorOptions::default(),
    )
    .unwrap_err();
    assert_eq!(e.field(), Some("start[0]"));
}
