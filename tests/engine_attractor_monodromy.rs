//! λ1 of a periodic attractor from the monodromy of its period-p map
//! (`AttractorOptions::periodic_lyapunov_from_monodromy`, the sweep's setting; MODEL.md E32),
//! checked against independent figures: the closed form `−c/(2m)` of an elliptic orbit
//! (Liouville on E12's variational equations, attractor.rs module doc), Benettin's estimate
//! within its spread on the same period-2 attractor (1830 rpm, as in the defective sweep's
//! run-up), the Floquet rate of the orbit polished by shooting, and a non-periodic window left
//! exactly as Benettin's run gives it.

mod common;

use bearing::engine::attractor::{
    characterise, monodromy_lyapunov, state_from_section, AttractorClass, AttractorOptions,
};
use bearing::engine::model::Nondim;
use bearing::engine::rk::{Integrator, RkOptions};
use bearing::engine::Model;

fn options(monodromy: bool) -> AttractorOptions {
    AttractorOptions {
        spectrum: false,
        trajectory_periods: 0,
        periodic_lyapunov_from_monodromy: monodromy,
        ..Default::default()
    }
}

/// `−c/(2m)` [1/s]: the mean of E12's four Lyapunov exponents (the trace of its Jacobian is
/// `−2c/m` per second whatever the contact stiffness), the lower bound of λ1.
fn mean_exponent(model: &Model) -> f64 {
    -model.rotor.damping_n_s_per_m / (2.0 * model.rotor.mass_kg)
}

/// The period-2 attractor the static start reaches at 1830 rpm: the same class and transient
/// with either λ1; the monodromy's λ1 within Benettin's spread of Benettin's, and equal to the
/// closed form `−c/(2m)` of an elliptic orbit to 1e-7 relative (the multipliers' moduli come
/// from an rtol 1e-10 integration of 3 periods; the two section points' values differ by
/// ~3e-10 1/s, so 1e-7 × 4.5 1/s leaves a 1000× margin), with a spread below 1e-6 1/s.
#[test]
fn period_two_lyapunov_from_the_monodromy_agrees_with_benettin_and_the_closed_form() {
    let model = Model::study_defective();
    let rpm = 1830.0;
    let b = characterise(&model, rpm, None, &options(false)).unwrap();
    let m = characterise(&model, rpm, None, &options(true)).unwrap();
    assert_eq!(b.class, AttractorClass::Periodic { period: 2 }, "{b:?}");
    assert_eq!(m.class, b.class);
    // The same transient; Benettin's warm-up is no longer counted, nor the periodic block
    // that ended the transient (it is the window: no spectrum and no trajectory asked for).
    let d = AttractorOptions::default();
    let (warmup, w) = (d.lyapunov_warmup_periods, d.window_periods);
    assert_eq!(m.transient_periods + w + warmup, b.transient_periods);
    assert_eq!(m.poincare.len(), w);
    // With the spectrum asked for, the window is integrated after the block (samples).
    let ms = characterise(
        &model,
        rpm,
        None,
        &AttractorOptions {
            spectrum: true,
            ..options(true)
        },
    )
    .unwrap();
    assert_eq!(ms.class, b.class);
    assert_eq!(ms.transient_periods + warmup, b.transient_periods);
    assert!(ms.spectrum.is_some());
    assert!((ms.lyapunov_per_s.unwrap() - m.lyapunov_per_s.unwrap()).abs() <= 1e-7 * 4.6);
    let (lb, sb) = (b.lyapunov_per_s.unwrap(), b.lyapunov_spread.unwrap());
    let (lm, sm) = (m.lyapunov_per_s.unwrap(), m.lyapunov_spread.unwrap());
    let exact = mean_exponent(&model);
    eprintln!("{rpm}: Benettin {lb:.5} ± {sb:.3}, monodromy {lm:.9} ± {sm:.1e}, −c/2m {exact:.9}");
    assert!(
        (lm - lb).abs() <= sb,
        "monodromy {lm} vs Benettin {lb} ± {sb}"
    );
    assert!((lm - exact).abs() <= 1e-7 * exact.abs(), "{lm} vs {exact}");
    assert!(sm <= 1e-6, "spread {sm}");
    // The window's section points agree with Benettin's run to the classification tolerance
    // (Benettin's starts 160 periods later, a multiple of p = 2; the integrations differ only
    // in the step sizes the tangent's error control chose).
    for (p, q) in m.poincare.iter().zip(&b.poincare) {
        for i in 0..4 {
            assert!((p[i] - q[i]).abs() <= b.tolerance, "{p:?} vs {q:?}");
        }
    }
}

/// A period-1 attractor (1250 rpm): λ1 from the monodromy at the window's last point against
/// `ln|μ1|/T` of the orbit polished by shooting (Newton on the period map to 1e-11 δ0) from the
/// window's first point, to 1e-6 1/s (the window's point is within its period defect, below
/// 1e-4 δ0 and in practice ~1e-9 δ0, of the orbit; the multipliers' moduli move by far less
/// than 1e-6 per period for such a shift), and not below the bound `−c/(2m)`.
#[test]
fn period_one_lyapunov_from_the_monodromy_is_the_shooting_orbits_floquet_rate() {
    let model = Model::study_defective();
    let rpm = 1250.0;
    let a = characterise(&model, rpm, None, &options(true)).unwrap();
    assert_eq!(a.class, AttractorClass::Periodic { period: 1 }, "{a:?}");
    let mu = common::shooting_multipliers(&model, rpm, a.poincare[0], 1e-11, 20);
    let t = 1.0 / a.forcing_frequency_hz;
    let rate = mu[0].norm().ln() / t;
    let l = a.lyapunov_per_s.unwrap();
    eprintln!("{rpm}: monodromy λ1 {l:.9}, shooting ln|μ1|/T {rate:.9}");
    assert!((l - rate).abs() <= 1e-6, "{l} vs {rate}");
    // The bound up to the integration error (measured 4e-9 1/s under it: the orbit is elliptic
    // here too), as in the period-2 test.
    let bound = mean_exponent(&model);
    assert!(l >= bound - 1e-7 * bound.abs(), "{l} below {bound}");
}

/// `monodromy_lyapunov` on a period-1 orbit integrated as a period-2 one: the period-2 map's
/// monodromy is the square of the period-1 map's, so λ1 is the same (to the integration error,
/// 1e-8 1/s here against ~1e-10 measured).
#[test]
fn lyapunov_of_the_twice_iterated_map_is_the_same() {
    let model = Model::study_defective();
    let rpm = 1250.0;
    let a = characterise(&model, rpm, None, &options(true)).unwrap();
    let nd = Nondim::new(&model, rpm);
    let z = state_from_section(a.final_state);
    let t = 1.0 / a.forcing_frequency_hz;
    let mut it = Integrator::new(&nd, RkOptions::default());
    let (l1, s1) = monodromy_lyapunov(&mut it, z, 1, t).unwrap();
    let mut it = Integrator::new(&nd, RkOptions::default());
    let (l2, s2) = monodromy_lyapunov(&mut it, z, 2, t).unwrap();
    eprintln!("p = 1: {l1:.10} ± {s1:.1e}; p = 2: {l2:.10} ± {s2:.1e}");
    assert!((l1 - l2).abs() <= 1e-8, "{l1} vs {l2}");
    assert!((l1 - a.lyapunov_per_s.unwrap()).abs() <= 1e-8);
}

/// A torus (1510 rpm from the static start): its transient does not end on a periodic block,
/// so the option changes nothing; the whole answer is identical, λ1 by Benettin.
#[test]
fn a_non_periodic_attractor_is_answered_exactly_as_without_the_option() {
    let model = Model::study_defective();
    let rpm = 1510.0;
    let b = characterise(&model, rpm, None, &options(false)).unwrap();
    let m = characterise(&model, rpm, None, &options(true)).unwrap();
    assert_eq!(b.class, AttractorClass::QuasiPeriodic, "{b:?}");
    assert_eq!(m, b);
}
