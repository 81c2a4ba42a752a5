//! Issue 3's sweep benchmark: the healthy 6312 run-up 1500→6000 rpm at 10 rpm (451 points,
//! folds, jumps by time integration and Floquet stability at every point included), on this
//! thread alone and on two (the requested speeds' solves on a helper, `sweep_on`).

use bearing::engine::sweep::{sweep, sweep_on, Direction, SweepPoint, SweepSpec};
use bearing::engine::{Model, SolverOptions};
use criterion::{criterion_group, criterion_main, Criterion};
use std::sync::atomic::AtomicBool;

fn bench(c: &mut Criterion) {
    let spec = SweepSpec {
        model: Model::default(),
        options: SolverOptions::default(),
        from_rpm: 1500.0,
        to_rpm: 6000.0,
        step_rpm: 10.0,
        direction: Direction::Up,
    };
    let cancel = AtomicBool::new(false);
    let mut g = c.benchmark_group("sweep");
    g.sample_size(10);
    g.bench_function("healthy 1500-6000 rpm step 10 (451 points)", |b| {
        b.iter(|| {
            let mut n = 0;
            let s = sweep(&spec, &mut |_p: &SweepPoint| n += 1, &cancel).unwrap();
            assert_eq!(n, 451);
            s
        })
    });
    g.bench_function(
        "healthy 1500-6000 rpm step 10 (451 points), 2 threads",
        |b| {
            b.iter(|| {
                let mut n = 0;
                let s = sweep_on(&spec, &mut |_p: &SweepPoint| n += 1, &cancel, 2).unwrap();
                assert_eq!(n, 451);
                s
            })
        },
    );
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
