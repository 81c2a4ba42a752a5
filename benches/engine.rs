//! Engine benchmarks (issue 2): residual, Jacobian, the monodromy product, cold and warm HB
//! solves at the defective 4055 rpm case, the brute-force RK steady state and shooting; issue
//! 12: the period-2 orbit at the period-doubled 1850 rpm (HB at Ω/2, K = 16, N = 2048) warm
//! from its neighbour and found from the period-1 orbit (Floquet-eigenvector start). Figures
//! only; no assertions.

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
    // The Floquet product alone: the orbit's stiffness samples are still in the buffers from
    // the first call, so each later call is the product over the N samples.
    hb.monodromy(&sol.coefficients);
    c.bench_function("monodromy product K=8 N=1024 defective 4055", |b| {
        b.iter(|| hb.monodromy(black_box(&sol.coefficients)))
    });
    c.bench_function("cold solve defective 4055", |b| {
        b.iter(|| solve(black_box(&spec), None).unwrap())
    });
    // Warm: started from the neighbouring speed's solution (a 10 rpm sweep step).
    let prev = solve(&SolveSpec::new(model.clone(), 4045.0), None).unwrap();
    // Its coefficients alone (Newton from the neighbour's orbit) …
    let guess = Guess {
        coefficients: &prev.coefficients,
        harmonics: prev.harmonics,
        slope: None,
    };
    c.bench_function("warm solve defective 4055 from 4045", |b| {
        b.iter(|| solve(black_box(&spec), Some(guess)).unwrap())
    });
    // … and with its speed slope (Newton from the first-order predictor; the server's cache
    // starts so).
    let predicted = Guess::from_solution(&prev);
    assert!(
        predicted.slope.is_some(),
        "the 4045 rpm solve keeps its slope"
    );
    c.bench_function("warm solve defective 4055 from 4045 with its slope", |b| {
        b.iter(|| solve(black_box(&spec), Some(predicted)).unwrap())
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

fn period_two(c: &mut Criterion) {
    use bearing::engine::hb::NewtonOptions;
    use bearing::engine::period;
    use bearing::engine::solve::stability_from_monodromy;
    use bearing::engine::SolverOptions;
    let model = Model::study_defective();
    let (rpm, k, n) = (1850.0, 16, 2048);
    let nd1 = Nondim::new(&model, rpm);
    let p1 = solve(&SolveSpec::new(model.clone(), rpm), None).unwrap();
    let m1 = Hb::new(&nd1, 8, 1024).monodromy(&p1.coefficients);
    let lambda = stability_from_monodromy(&m1).unwrap().multipliers[0].0;
    let newton = NewtonOptions {
        tolerance: 1e-12,
        max_iterations: 50,
    };
    let nd2 = nd1.with_period(2);
    let mut hb2 = Hb::new(&nd2, k, n);
    let mut g = c.benchmark_group("period 2");
    g.sample_size(10);
    g.bench_function(
        "period-2 orbit from the period-1 orbit, defective 1850",
        |b| {
            b.iter(|| {
                period::double_from_parent(
                    &nd1,
                    &p1.coefficients,
                    8,
                    &m1,
                    lambda,
                    &mut hb2,
                    &newton,
                )
                .unwrap()
            })
        },
    );
    // Warm: the period-2 orbit of the neighbouring speed 1840 rpm (a 10 rpm sweep step).
    let nd_prev = Nondim::new(&model, 1840.0);
    let p_prev = solve(&SolveSpec::new(model.clone(), 1840.0), None).unwrap();
    let m_prev = Hb::new(&nd_prev, 8, 1024).monodromy(&p_prev.coefficients);
    let l_prev = stability_from_monodromy(&m_prev).unwrap().multipliers[0].0;
    let mut hb_prev = Hb::new(&nd_prev.with_period(2), k, n);
    let prev = period::double_from_parent(
        &nd_prev,
        &p_prev.coefficients,
        8,
        &m_prev,
        l_prev,
        &mut hb_prev,
        &newton,
    )
    .unwrap();
    let mut spec = SolveSpec::new(model.clone(), rpm);
    spec.options = SolverOptions {
        harmonics: k,
        samples: n,
        period: 2,
        ..Default::default()
    };
    let guess = Guess {
        coefficients: &prev.z,
        harmonics: k,
        slope: None,
    };
    g.bench_function("warm period-2 solve defective 1850 from 1840", |b| {
        b.iter(|| solve(black_box(&spec), Some(guess)).unwrap())
    });
    g.finish();
}

criterion_group!(benches, engine, period_two);
criterion_main!(benches);
