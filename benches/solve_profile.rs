//! A profiling harness for the single d = 1 solve (issue 14): the defective 4055 rpm case,
//! K = 8, N = 1024, solved `REPEAT` times cold, warm (from the 4045 rpm neighbour, a 10 rpm
//! sweep step) or `slope` (warm from the neighbour's first-order predictor), with the Newton iterations of the last solve on stderr. Instruction counts per
//! solve: the difference of two callgrind runs with different `REPEAT`, e.g.
//!
//!     cargo bench --locked --bench solve_profile --no-run   # prints the binary's path
//!     valgrind --tool=callgrind target/release/deps/solve_profile-<hash> warm 30
//!     valgrind --tool=callgrind target/release/deps/solve_profile-<hash> warm 10
//!
//! (their totals' difference ÷ 20). `cargo bench --bench solve_profile -- warm 30` runs it
//! (cargo appends `--bench`, which is ignored). Timings belong to `benches/engine.rs`.

use bearing::engine::solve::{solve, Guess, SolveSpec};
use bearing::engine::Model;
use std::hint::black_box;

fn main() {
    let mut args = std::env::args().skip(1);
    let mode = args.next().unwrap_or_else(|| "cold".into());
    let repeat: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(10);
    let model = Model::study_defective();
    let spec = SolveSpec::new(model.clone(), 4055.0);
    let prev = solve(&SolveSpec::new(model, 4045.0), None).expect("4045 rpm solves");
    let guess = match mode.as_str() {
        "warm" => Some(Guess {
            coefficients: &prev.coefficients,
            harmonics: prev.harmonics,
            slope: None,
        }),
        // From the first-order predictor with the neighbour's speed slope.
        "slope" => Some(Guess::from_solution(&prev)),
        _ => None,
    };
    let mut last = None;
    for _ in 0..repeat {
        last = Some(solve(black_box(&spec), guess).expect("4055 rpm solves"));
    }
    if mode == "residual" {
        // The warm start's residual on the full grid, relative to the residual scale, for
        // neighbours 10, 50 and 200 rpm below.
        for step in [10.0, 50.0, 200.0] {
            let p = solve(
                &SolveSpec::new(Model::study_defective(), 4055.0 - step),
                None,
            )
            .expect("solves");
            let nd = bearing::engine::model::Nondim::new(&spec.model, 4055.0);
            let mut hb = bearing::engine::hb::Hb::new(&nd, 8, 1024);
            let rn = hb.residual_norm(&p.coefficients);
            eprintln!(
                "from {} rpm: |R|/scale = {:.3e}",
                4055.0 - step,
                rn / nd.residual_scale()
            );
        }
    }
    if let Some(s) = last {
        eprintln!(
            "{mode}: route {} iterations {} total {} residual {:.3e} truncation {:?}",
            s.route.as_str(),
            s.iterations,
            s.total_iterations,
            s.residual_norm,
            s.truncation_estimate
        );
    }
}
