//! Issue 11's torus benchmarks (one core: `taskset -c 0 cargo bench --bench torus`), each beside
//! the RK route on the same case in the same run: a cold 2-base solve (inner-race pit +
//! unbalance 2.6e-4 kg·m, 4055 rpm; target ≤ 50 ms and ≥ 10× faster than the RK steady state)
//! and a 3-base solve (ball pit + unbalance; its default set exceeds the line limit, so the
//! bench takes the reduced set of orders (24, 2, 8) and cut-off 3 VC it states).

use bearing::engine::excitation::bases;
use bearing::engine::kinematics::Frequencies;
use bearing::engine::linefit::{
    default_orders, rk_fit, RkFitOptions, SETTLE_COLD, SOLVE_FIT_MAX_PERIODS,
};
use bearing::engine::model::{Defect, Model, Nondim, Race};
use bearing::engine::rk::RkOptions;
use bearing::engine::solve::static_equilibrium;
use bearing::engine::torus::{self, TorusOptions};
use criterion::{criterion_group, criterion_main, Criterion};
use std::f64::consts::PI;

fn model(defect: Race, span: f64) -> Model {
    let mut m = Model::default();
    m.rotor.unbalance_kg_m = 2.6e-4;
    m.defects = vec![Defect {
        race: defect,
        span_rad: span,
        ..Defect::default()
    }];
    m
}

fn rk_route(m: &Model, rpm: f64) -> usize {
    let nd = Nondim::new(m, rpm);
    let kin = Frequencies::new(&m.bearing, rpm);
    let b = bases(m, &kin);
    let orders = default_orders(&b, m.bearing.balls, 8);
    let per = ((4.0 * orders.cutoff_vc).ceil() as usize).max(16);
    let st = static_equilibrium(&nd, 1024);
    let o = RkFitOptions {
        orders,
        block: 0,
        per_period: per,
        tol: 1e-5,
        max_periods: SOLVE_FIT_MAX_PERIODS,
        rk: RkOptions::default(),
        settle: SETTLE_COLD,
    };
    rk_fit(&nd, &b, [st.z[0], st.z[1], 0.0, 0.0], 0, &o)
        .expect("rk")
        .periods
}

fn bench(c: &mut Criterion) {
    let rpm = 4055.0;
    let two = model(Race::Inner, PI / 64.0);
    let three = model(Race::Ball, PI / 12.0);
    let o2 = TorusOptions {
        harmonics: 8,
        ..TorusOptions::default()
    };
    let o3 = TorusOptions {
        harmonics: 8,
        orders: Some(vec![24, 2, 8]),
        cutoff_vc: Some(3.0),
        band: false,
    };
    let mut g = c.benchmark_group("torus");
    g.sample_size(10);
    g.bench_function(
        "2-base cold torus solve (inner + unbalance, 4055 rpm)",
        |b| {
            b.iter(|| {
                let s = torus::solve(&two, rpm, &o2, None).unwrap();
                assert!(s.converged);
                s
            })
        },
    );
    g.bench_function("2-base RK steady state + line fit (same case)", |b| {
        b.iter(|| rk_route(&two, rpm))
    });
    g.bench_function(
        "3-base torus solve (ball + unbalance, orders 24,2,8, cut-off 3)",
        |b| b.iter(|| torus::solve(&three, rpm, &o3, None).unwrap()),
    );
    g.bench_function("3-base RK steady state + line fit (same case)", |b| {
        b.iter(|| rk_route(&three, rpm))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
