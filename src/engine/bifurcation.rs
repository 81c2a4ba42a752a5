//! Coexisting attractors and the bifurcation diagram (MODEL.md §12, E31–E33), on top of
//! [`super::attractor::characterise`].
//!
//! - [`multistart`]: several starts at one speed — the static state, an optional given state
//!   (the previous speed's attractor) and `count` seeded random perturbations of the static
//!   state, each component drawn uniformly from `[−size, size]` (δ0 for `X`, `Y`; δ0 per unit
//!   of `s` for `X'`, `Y'`) with a PCG-64 generator seeded by `seed` — and every distinct
//!   attractor they reach, with the starts that reached it. Two attractors are the same when
//!   [`same_attractor`] says so: the same class (and period) and Poincaré sets within the
//!   Hausdorff distance `10·tol` (periodic) or `10·tol + 10 %` of the larger set's diameter
//!   (the finite samples of one torus or chaotic set differ by about their spacing).
//! - [`bifurcation`] (E33): over a speed grid, up, down or up then down, each speed started
//!   from the previous speed's final state; one [`BifurcationPoint`] per speed to an observer
//!   (which may stop the diagram), then a [`BifurcationSummary`] with the speeds where a run-up
//!   and a run-down reached different attractors (hysteresis).

use super::attractor::{
    characterise, static_start, validate_start, Attractor, AttractorClass, AttractorOptions,
};
use super::cancel;
use super::error::{EngineError, Result};
use super::model::{validate_speed, Model, Nondim};
use super::sweep::{speed_grid, validate_grid, Direction, Pass};
use rand::{RngExt, SeedableRng};

/// Options of the multistart search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MultistartOptions {
    /// Random starts (0..=64) besides the static and the given one.
    pub count: usize,
    /// Half-width of the uniform perturbation of each state component [δ0], in (0, 10].
    pub size: f64,
    /// Seed of the PCG-64 generator.
    pub seed: u64,
}

impl Default for MultistartOptions {
    fn default() -> Self {
        MultistartOptions {
            count: 8,
            size: 1.0,
            seed: 1,
        }
    }
}

impl MultistartOptions {
    /// Checks `multistart.count` and `multistart.size`.
    pub fn validate(&self) -> Result<()> {
        if self.count > super::attractor::MAX_MULTISTART {
            return Err(EngineError::invalid(
                "multistart.count",
                format!(
                    "must be in 0..={}, got {}",
                    super::attractor::MAX_MULTISTART,
                    self.count
                ),
            ));
        }
        if !(self.size.is_finite() && self.size > 0.0 && self.size <= 10.0) {
            return Err(EngineError::invalid(
                "multistart.size",
                format!("must be in (0, 10] δ0, got {}", self.size),
            ));
        }
        Ok(())
    }
}

/// Where a start came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StartKind {
    /// The static equilibrium at rest.
    Static,
    /// The caller's start (e.g. the previous speed's attractor).
    Given,
    /// The `index`-th random perturbation of the static state.
    Random {
        /// 0-based.
        index: usize,
    },
}

impl StartKind {
    /// `"static"`, `"given"`, `"random"`.
    pub fn as_str(self) -> &'static str {
        match self {
            StartKind::Static => "static",
            StartKind::Given => "given",
            StartKind::Random { .. } => "random",
        }
    }
}

/// One start of a multistart search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Start {
    /// Its origin.
    pub kind: StartKind,
    /// `(X, X', Y, Y')` at `s = 0`.
    pub state: [f64; 4],
}

/// A distinct attractor and the starts that reached it.
#[derive(Debug, Clone, PartialEq)]
pub struct FoundAttractor {
    /// The attractor (of the first start that reached it).
    pub attractor: Attractor,
    /// Every start that reached it, in the order tried.
    pub starts: Vec<Start>,
}

fn hausdorff(a: &[[f64; 4]], b: &[[f64; 4]]) -> f64 {
    let d = |p: &[f64; 4], q: &[f64; 4]| (0..4).fold(0.0f64, |m, i| m.max((p[i] - q[i]).abs()));
    let one = |a: &[[f64; 4]], b: &[[f64; 4]]| {
        a.iter()
            .map(|p| b.iter().map(|q| d(p, q)).fold(f64::INFINITY, f64::min))
            .fold(0.0f64, f64::max)
    };
    one(a, b).max(one(b, a))
}

fn diameter(a: &[[f64; 4]]) -> f64 {
    let mut lo = [f64::INFINITY; 4];
    let mut hi = [f64::NEG_INFINITY; 4];
    for p in a {
        for i in 0..4 {
            lo[i] = lo[i].min(p[i]);
            hi[i] = hi[i].max(p[i]);
        }
    }
    (0..4).fold(0.0f64, |m, i| m.max(hi[i] - lo[i]))
}

/// Whether two attractors at the same speed are the same one (module doc).
pub fn same_attractor(a: &Attractor, b: &Attractor) -> bool {
    if a.class != b.class || a.poincare.is_empty() || b.poincare.is_empty() {
        return false;
    }
    let tol = a.tolerance.max(b.tolerance);
    let limit = match a.class {
        AttractorClass::Periodic { .. } => 10.0 * tol,
        _ => 10.0 * tol + 0.1 * diameter(&a.poincare).max(diameter(&b.poincare)),
    };
    hausdorff(&a.poincare, &b.poincare) <= limit
}

/// Every distinct attractor reached at `speed_rpm` from the static state, `given` (if any)
/// and `ms.count` random perturbations (module doc), in the order first reached.
pub fn multistart(
    model: &Model,
    speed_rpm: f64,
    given: Option<[f64; 4]>,
    ms: &MultistartOptions,
    opts: &AttractorOptions,
) -> Result<Vec<FoundAttractor>> {
    model.validate()?;
    validate_speed("speed_rpm", speed_rpm)?;
    opts.validate()?;
    ms.validate()?;
    let nd = Nondim::new(model, speed_rpm);
    let st = static_start(&nd);
    let mut starts = vec![Start {
        kind: StartKind::Static,
        state: st,
    }];
    if let Some(g) = given {
        starts.push(Start {
            kind: StartKind::Given,
            state: g,
        });
    }
    let mut rng = rand_pcg::Pcg64::seed_from_u64(ms.seed);
    for index in 0..ms.count {
        let mut s = st;
        for v in s.iter_mut() {
            *v += rng.random_range(-ms.size..=ms.size);
        }
        starts.push(Start {
            kind: StartKind::Random { index },
            state: s,
        });
    }
    let mut found: Vec<FoundAttractor> = Vec::new();
    for s in starts {
        cancel::check()?;
        let a = characterise(model, speed_rpm, Some(s.state), opts)?;
        match found.iter_mut().find(|f| same_attractor(&f.attractor, &a)) {
            Some(f) => f.starts.push(s),
            None => found.push(FoundAttractor {
                attractor: a,
                starts: vec![s],
            }),
        }
    }
    Ok(found)
}

/// What to draw.
#[derive(Debug, Clone, PartialEq)]
pub struct BifurcationSpec {
    /// The model.
    pub model: Model,
    /// First speed [rpm].
    pub from_rpm: f64,
    /// Last speed [rpm] (> from).
    pub to_rpm: f64,
    /// Grid step [rpm].
    pub step_rpm: f64,
    /// Up, down, or up then down.
    pub direction: Direction,
    /// Per-speed characterisation options.
    pub options: AttractorOptions,
    /// Poincaré points kept per speed (1..=256).
    pub max_points_per_speed: usize,
    /// The first speed's start `(X, X', Y, Y')` (`None`: the static state).
    pub start: Option<[f64; 4]>,
}

impl BifurcationSpec {
    /// `from → to` at `step` with the diagram's defaults: up, 64 points per speed, and the
    /// per-speed options of [`AttractorOptions::default`] except: no spectrum or trajectory,
    /// 100 transient periods at least (each speed starts on the previous attractor), and the
    /// integrator at rtol 1e-8 / atol 1e-10 — its period-map error on the chaotic attractor at
    /// 1080–1100 rpm is ≤ 1.3e-6 δ0 (tests/engine_attractor.rs), 75× under the tolerance
    /// 1e-4 δ0 — which makes the 101-speed diagram 1000→2000 rpm about 2.5× cheaper.
    pub fn new(model: Model, from_rpm: f64, to_rpm: f64, step_rpm: f64) -> Self {
        BifurcationSpec {
            model,
            from_rpm,
            to_rpm,
            step_rpm,
            direction: Direction::Up,
            options: AttractorOptions {
                spectrum: false,
                trajectory_periods: 0,
                transient_periods_min: 100,
                rk: super::rk::RkOptions {
                    rtol: 1e-8,
                    atol: 1e-10,
                },
                ..AttractorOptions::default()
            },
            max_points_per_speed: 64,
            start: None,
        }
    }

    /// Checks the grid (≤ [`super::attractor::MAX_BIFURCATION_SPEEDS`] speeds per pass), the
    /// options, the model and the start.
    pub fn validate(&self) -> Result<()> {
        self.model.validate()?;
        validate_grid(
            self.from_rpm,
            self.to_rpm,
            self.step_rpm,
            super::attractor::MAX_BIFURCATION_SPEEDS,
            "speeds",
            "diagram",
        )?;
        if !(1..=256).contains(&self.max_points_per_speed) {
            return Err(EngineError::invalid(
                "max_points_per_speed",
                format!("must be in 1..=256, got {}", self.max_points_per_speed),
            ));
        }
        if let Some(s) = &self.start {
            validate_start("start", s)?;
        }
        self.options.validate()
    }

    /// The speeds, ascending: `from, from + step, …` up to `to` (included).
    pub fn grid(&self) -> Vec<f64> {
        speed_grid(self.from_rpm, self.to_rpm, self.step_rpm)
    }
}

/// One speed of the diagram.
#[derive(Debug, Clone, PartialEq)]
pub struct BifurcationPoint {
    /// 0-based position in the stream.
    pub index: usize,
    /// The pass.
    pub pass: Pass,
    /// Speed [rpm].
    pub speed_rpm: f64,
    /// The attractor (its Poincaré points cut to `max_points_per_speed`).
    pub attractor: Attractor,
}

/// A speed where the run-up and the run-down reached different attractors.
#[derive(Debug, Clone, PartialEq)]
pub struct Hysteresis {
    /// Speed [rpm].
    pub speed_rpm: f64,
    /// The run-up's class.
    pub up: AttractorClass,
    /// The run-down's class.
    pub down: AttractorClass,
    /// Hausdorff distance between their Poincaré sets [δ0].
    pub distance: f64,
}

/// The end of a diagram.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BifurcationSummary {
    /// Points handed to the observer.
    pub points: usize,
    /// Periodic points (any p).
    pub periodic: usize,
    /// Quasi-periodic points.
    pub quasi_periodic: usize,
    /// Chaotic points.
    pub chaotic: usize,
    /// Unknown points.
    pub unknown: usize,
    /// Speeds where up and down differ (direction `up_down` only).
    pub hysteresis: Vec<Hysteresis>,
    /// The observer stopped the diagram early.
    pub stopped: bool,
    /// Right-hand-side evaluations.
    pub evaluations: u64,
}

/// The bifurcation diagram E33 (module doc). `on_point` returns `false` to stop.
///
/// Errors: invalid spec; `Cancelled`.
pub fn bifurcation(
    spec: &BifurcationSpec,
    mut on_point: impl FnMut(&BifurcationPoint) -> bool,
) -> Result<BifurcationSummary> {
    spec.validate()?;
    let grid = spec.grid();
    let passes: Vec<Pass> = match spec.direction {
        Direction::Up => vec![Pass::Up],
        Direction::Down => vec![Pass::Down],
        Direction::UpDown => vec![Pass::Up, Pass::Down],
    };
    let mut sum = BifurcationSummary::default();
    let mut state = spec.start;
    let mut up_points: Vec<(f64, Attractor)> = Vec::new();
    'passes: for pass in passes {
        let speeds: Vec<f64> = match pass {
            Pass::Up => grid.clone(),
            Pass::Down => grid.iter().rev().copied().collect(),
        };
        for rpm in speeds {
            cancel::check()?;
            let mut a = characterise(&spec.model, rpm, state, &spec.options)?;
            state = Some(a.final_state);
            sum.evaluations += a.evaluations;
            if spec.direction == Direction::UpDown {
                match pass {
                    Pass::Up => up_points.push((rpm, a.clone())),
                    Pass::Down => {
                        if let Some((_, u)) = up_points.iter().find(|(s, _)| *s == rpm) {
                            if !same_attractor(u, &a) {
                                sum.hysteresis.push(Hysteresis {
                                    speed_rpm: rpm,
                                    up: u.class,
                                    down: a.class,
                                    distance: hausdorff(&u.poincare, &a.poincare),
                                });
                            }
                        }
                    }
                }
            }
            a.poincare.truncate(spec.max_points_per_speed);
            match a.class {
                AttractorClass::Periodic { .. } => sum.periodic += 1,
                AttractorClass::QuasiPeriodic => sum.quasi_periodic += 1,
                AttractorClass::Chaotic => sum.chaotic += 1,
                AttractorClass::Unknown => sum.unknown += 1,
            }
            let point = BifurcationPoint {
                index: sum.points,
                pass,
                speed_rpm: rpm,
                attractor: a,
            };
            sum.points += 1;
            if !on_point(&point) {
                sum.stopped = true;
                break 'passes;
            }
        }
    }
    Ok(sum)
}
