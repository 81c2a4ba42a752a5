//! Engine benchmarks (issue 2): residual, Jacobian, cold and warm HB solves at the defective
//! 4055 rpm case, the brute-force RK steady state and shooting. Figures only; no assertions.

use bearing::engine::hb::Hb;
use bearing::engine::model::Nondim;
use bearing::engine::solve::{solve, Guess, Method, SolveSpec};
use bearing::engine::Model;
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

fn engine(c: &mut Criterion) {
    let model = Model::study_defective();
    let spec = SolveSpec::new(model.clone(), 4055.0);
    let sol = solve(&spec, None).unwrap();
    let nd = Nondim::new(&model, 4055.0);
    let mut hb = Hb::new(&nd, 8, 1024);
    let dim = hb.dim();
    let mut r = vec![0.0; dim];
    let mut j = nalgebra::DMatrix::zeros(dim, dim);
    c.bench_function("residual K=8 N=1024 defective 4055", |b| {
        b.iter(|| hb.evaluate(black_box(&sol.coefficients), &mut r, None))
    });
    c.bench_function("residual+jacobian K=8 N=1024 defective 4055", |b| {
        b.iter(|| hb.evaluate(black_box(&sol.coefficients), &mut r, Some(&mut j)))
    });
    c.bench_function("cold solve defective 4055", |b| {
        b.iter(|| solve(black_box(&spec), None).unwrap())
    });
    // Warm: started from the neighbouring speed's solution (a 10 rpm sweep step).
    let prev = solve(&SolveSpec::new(model.clone(), 4045.0), None).unwrap();
    let guess = Guess {
        coefficients: &prev.coefficients,
        harmonics: prev.harmonics,
    };
    c.bench_function("warm solve defective 4055 from 4045", |b| {
        b.iter(|| solve(black_box(&spec), Some(guess)).unwrap())
    });
    let mut g = c.benchmark_group("time integration");
    g.sample_size(10);
    let mut rk = spec.clone();
    rk.method = Method::Rk;
    g.bench_function("rk brute-force steady state defective 4055", |b| {
        b.iter(|| solve(black_box(&rk), None).unwrap())
    });
    let mut sh = spec.clone();
    sh.method = Method::Shooting;
    g.bench_function("shooting defective 4055", |b| {
        b.iter(|| solve(black_box(&sh), None).unwrap())
    });
    g.finish();
}

criterion_group!(benches, engine);
criterion_main!(benches);
