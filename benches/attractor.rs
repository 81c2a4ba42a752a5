//! Issue 12's benchmarks: attractor characterisation at one speed (the study's defect at
//! 1310 rpm, period 2, and at 1510 rpm, a torus; default options: transient, 128-period window,
//! λ1, spectrum), and the bifurcation diagram 1000→2000 rpm at 10 rpm (101 speeds, one
//! direction, the diagram's defaults; target ≤ 10 s on one core).

use bearing::engine::attractor::{characterise, AttractorOptions};
use bearing::engine::bifurcation::{bifurcation, BifurcationSpec};
use bearing::engine::Model;
use criterion::{criterion_group, criterion_main, Criterion};

fn bench(c: &mut Criterion) {
    let model = Model::study_defective();
    let opts = AttractorOptions::default();
    let mut g = c.benchmark_group("attractor");
    g.sample_size(10);
    for rpm in [1310.0, 1510.0] {
        g.bench_function(format!("characterise defective {rpm} rpm"), |b| {
            b.iter(|| characterise(&model, rpm, None, &opts).unwrap())
        });
    }
    g.finish();
    let mut g = c.benchmark_group("bifurcation");
    g.sample_size(10);
    let spec = BifurcationSpec::new(model.clone(), 1000.0, 2000.0, 10.0);
    g.bench_function("defective 1000-2000 rpm step 10 up (101 speeds)", |b| {
        b.iter(|| {
            let s = bifurcation(&spec, |_| true).unwrap();
            assert_eq!(s.points, 101);
            s
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
