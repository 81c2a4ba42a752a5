//! The README's bifurcation diagram: the study's defective 6312, 1000→2000 rpm at 10 rpm, run
//! up and run down (the diagram's defaults), drawn to `tests/figures/bifurcation.png` (or the
//! path given), with a one-line-per-speed table on stdout.
//!
//!     cargo run --release --example bifurcation_figure [FILE.png|svg]

use bearing::engine::bifurcation::BifurcationSpec;
use bearing::engine::sweep::Direction;
use bearing::engine::Model;
use bearing::service::attractor::point_json;
use std::path::PathBuf;

fn main() {
    let out = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("tests/figures/bifurcation.png"));
    let model = Model::study_defective();
    let mut spec = BifurcationSpec::new(model.clone(), 1000.0, 2000.0, 10.0);
    spec.direction = Direction::UpDown;
    spec.max_points_per_speed = 32;
    let mut points = Vec::new();
    let t0 = std::time::Instant::now();
    let s = bearing::engine::bifurcation::bifurcation(&spec, |p| {
        println!(
            "{:4} {:7.1} {:15} p={:?} λ1={:?} f2={:?}",
            p.pass.as_str(),
            p.speed_rpm,
            p.attractor.class.as_str(),
            p.attractor.class.period(),
            p.attractor.lyapunov_per_s,
            p.attractor.second_frequency_hz
        );
        points.push(point_json(p, &model));
        true
    })
    .expect("the diagram");
    println!(
        "{} points in {:.1} s: {} periodic, {} quasi-periodic, {} chaotic, {} unknown; hysteresis at {:?} rpm",
        s.points,
        t0.elapsed().as_secs_f64(),
        s.periodic,
        s.quasi_periodic,
        s.chaotic,
        s.unknown,
        s.hysteresis.iter().map(|h| h.speed_rpm).collect::<Vec<_>>()
    );
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir).expect("the figure's directory");
    }
    bearing::plot::attractor::bifurcation(&out, &points).expect("the plot");
    println!("wrote {}", out.display());
}
