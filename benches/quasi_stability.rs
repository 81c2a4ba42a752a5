//! E29's exponent along a multi-base answer (quasi_stability.rs), one core
//! (`taskset -c 0 cargo bench --bench quasi_stability`): the inner-race pit + unbalance
//! 2.6e-4 kg·m at 4055 rpm, the torus answer solved once outside the timing, then the exponent
//! at the default options (50 + 400 VC periods, 512 RK4 steps a period). Target ≤ 0.1 s (issue
//! 11's 10 rpm sweep: one exponent per point).

use bearing::engine::model::{Defect, Model, Race};
use bearing::engine::quasi_stability::{self, QuasiOptions};
use bearing::engine::solve::{self, SolveSpec};
use criterion::{criterion_group, criterion_main, Criterion};

fn bench(c: &mut Criterion) {
    let mut m = Model::default();
    m.rotor.unbalance_kg_m = 2.6e-4;
    m.defect = Some(Defect {
        race: Race::Inner,
        ..Defect::default()
    });
    let sol = solve::solve(&SolveSpec::new(m, 4055.0), None).unwrap();
    assert!(sol.converged && sol.fit.is_some());
    let lines = sol.fit.as_deref().map_or(0, |f| f.1.k.len());
    let o = QuasiOptions::default();
    c.bench_function(&format!("e29_inner_unbalance_4055_{lines}_lines"), |b| {
        b.iter(|| quasi_stability::of_solution(&sol, &o).unwrap())
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench
}
criterion_main!(benches);
