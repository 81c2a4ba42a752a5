//! The models of issue 11's must-show list, shared by the engine tests of MODEL.md §11: the
//! study's 6312 with an inner-race pit, a ball pit, the ISO G2.5 unbalance, as MODEL.md §11
//! states them at t = 0 (pits 100 µm deep, span π/64 on a race, π/12 seen from a ball).
//! Each test crate uses what it needs of them.
#![allow(dead_code)]

use bearing::engine::attractor::state_from_section;
use bearing::engine::model::{Defect, Model, Nondim, Race};
use bearing::engine::rk::{self, Integrator, RkOptions};
use bearing::engine::solve::state_at_zero;
use std::f64::consts::PI;

/// ISO G2.5 for this rotor (issue 11) [kg·m].
pub const UNBALANCE: f64 = 2.6e-4;

/// An inner-race pit (E25) with the default centre, span and depth.
pub fn inner() -> Defect {
    Defect {
        race: Race::Inner,
        ..Defect::default()
    }
}

/// A pit on ball 0 (E26), span π/12 seen from the ball's centre.
pub fn ball() -> Defect {
    Defect {
        race: Race::Ball,
        span_rad: PI / 12.0,
        ..Defect::default()
    }
}

/// The study's model with these defects (the first as `defect`, the rest as `defects`, so
/// that the study's outer pit alone stays the study's form) and this unbalance [kg·m].
pub fn model(defects: Vec<Defect>, unbalance: f64) -> Model {
    let mut m = Model::default();
    m.rotor.unbalance_kg_m = unbalance;
    let mut it = defects.into_iter();
    m.defect = it.next();
    m.defects = it.collect();
    m
}

/// The inner-race pit with the ISO G2.5 unbalance (the multi-base sweep's case).
pub fn inner_unbalance() -> Model {
    model(vec![inner()], UNBALANCE)
}

/// A sweep jump's integration (rtol 1e-8, atol 1e-10, as `sweep.rs` runs it) of `model` at
/// `rpm`, started at s = 0 of the orbit with coefficients `z` of `k` harmonics: the integrator
/// and its state (the orbit's 4 states, then the variational part, zero).
pub fn jump_integration(model: &Model, rpm: f64, z: &[f64], k: usize) -> (Integrator, [f64; 20]) {
    let nd = Nondim::new(model, rpm);
    let it = Integrator::new(
        &nd,
        RkOptions {
            rtol: 1e-8,
            atol: 1e-10,
        },
    );
    let mut y = [0.0; 20];
    y[..4].copy_from_slice(&state_at_zero(z, k));
    (it, y)
}

/// The Floquet multipliers (largest modulus first) of the period-1 orbit that shooting
/// (Newton on the RK period map, 8 harmonics and 256 samples per period for its start, to
/// `tol` δ0 in at most `iterations`) polishes from the section point `z` (`[X, Y, X', Y']`) of
/// `model` at `rpm`: the independent figure an attractor's periodic λ1 or its Neimark–Sacker
/// angle is checked against. Panics when shooting does not converge.
pub fn shooting_multipliers(
    model: &Model,
    rpm: f64,
    z: [f64; 4],
    tol: f64,
    iterations: usize,
) -> Vec<nalgebra::Complex<f64>> {
    let nd = Nondim::new(model, rpm);
    let sh = rk::shooting(
        &nd,
        state_from_section(z),
        8,
        256,
        tol,
        iterations,
        RkOptions::default(),
    )
    .unwrap();
    assert!(sh.converged, "{sh:?}");
    rk::floquet_multipliers(&sh.monodromy).unwrap()
}

/// The largest absolute difference between two coefficient vectors, entry by entry.
pub fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
}
