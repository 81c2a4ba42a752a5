//! The sweep's time integrations (a child module of [`super`]): the jump from a fold to the
//! branch it lands on ([`jump`], E12 integrated until the period map settles, then HB
//! Newton), the integration that confirms an unstable orbit ([`integration_from`]), and the
//! attractor characterisation of a point without a stable periodic orbit
//! ([`characterise_at`]), which goes on from where those integrations ended.

use super::sweep_points::{Landed, Landing, Points};
use super::{Cont, SweepAttractor};
use crate::engine::attractor::{self, AttractorOptions};
use crate::engine::model::{Model, Nondim};
use crate::engine::rk::{self, RkOptions};
use crate::engine::solve::state_at_zero;
use std::sync::mpsc::Receiver;

/// The characterisation's options in a sweep: the defaults (transient criterion, 128-point
/// window at rtol 1e-10, λ1 by Benettin where the window is not periodic) without the
/// response spectrum and the trajectory the point does not carry; a periodic window's λ1
/// exact, from its monodromy ([`attractor::monodromy_lyapunov`]), not estimated.
fn sweep_attractor_options() -> AttractorOptions {
    AttractorOptions {
        spectrum: false,
        trajectory_periods: 0,
        periodic_lyapunov_from_monodromy: true,
        ..Default::default()
    }
}

/// The attractor reached at `p` from `start` (`[X, Y, X', Y']` in E12's time `s = Ωt`), or
/// `None` when the characterisation fails (a non-finite state or a raised deadline flag).
/// `jump`: how the sweep's own integration that ended in `start` ended, when there was one
/// ([`NoLanding`]).
/// - Its Poincaré section already periodic within [`SETTLED_SECTION`] (a jump that stopped
///   early, [`NoLanding::settled`]): that integration was the transient, so the
///   characterisation's transient is skipped ([`attractor::characterise_settled`]: its first
///   transient block would only re-test the section periodic within the classification
///   tolerance, 10× looser; the window is still classified by itself).
/// - Not settled: its periods count towards the characterisation's minimum transient (the
///   periods always discarded; all [`JUMP_PERIODS`] of them are more than its 200), so the
///   transient's blocks and their test start at once.
///
/// Either way those periods count in `transient_periods`.
pub(super) fn characterise_at(
    model: &Model,
    p: f64,
    start: [f64; 4],
    jump: Option<Prior>,
) -> Option<SweepAttractor> {
    let mut opts = sweep_attractor_options();
    let section = attractor::section_from_state(start);
    let prior = jump.map_or(0, |j| j.periods);
    let a = match jump {
        Some(j) if j.settled => attractor::characterise_settled(model, p, section, &opts),
        _ => {
            opts.transient_periods_min = opts.transient_periods_min.saturating_sub(prior);
            attractor::characterise(model, p, Some(section), &opts)
        }
    }
    .ok()?;
    Some(SweepAttractor {
        class: a.class,
        lyapunov_per_s: a.lyapunov_per_s,
        lyapunov_spread: a.lyapunov_spread,
        second_frequency_hz: a.second_frequency_hz,
        reason: a.reason,
        transient_periods: a.transient_periods + prior,
    })
}

/// Whether a time integration started on the orbit leaves it: 200 periods from the HB state
/// at s = 0 perturbed by 1e-6; an unstable orbit's perturbation grows (multiplier > 1), a
/// numerically-marginal one's does not.
/// Also returns the state the integration ended in (`None` if it failed).
pub(super) fn integration_from(nd: &Nondim, z: &[f64], k: usize) -> (bool, Option<[f64; 4]>) {
    let mut st = state_at_zero(z, k);
    st[0] += 1e-6;
    st[1] += 1e-6;
    let mut it = rk::Integrator::new(
        nd,
        RkOptions {
            rtol: 1e-9,
            atol: 1e-11,
        },
    );
    let mut y = [0.0; 20];
    y[..4].copy_from_slice(&st);
    let z0 = state_at_zero(z, k);
    for _ in 0..200 {
        if it.period(&mut y, 4, None).is_none() {
            return (true, None);
        }
        let d = (0..4).fold(0.0f64, |m, i| m.max((y[i] - z0[i]).abs()));
        if d > 1e-3 {
            return (true, Some([y[0], y[1], y[2], y[3]]));
        }
    }
    (false, Some([y[0], y[1], y[2], y[3]]))
}

/// Periods a jump's time integration may take to settle (the slowest multiplier ≈ 0.98 needs
/// ~700 periods from an O(1) distance to 1e-6; slow passage just past a fold takes longer).
pub(super) const JUMP_PERIODS: usize = 2500;

/// Periods of a jump's integration between its landing tests.
pub(super) const JUMP_CHUNK: usize = 100;

/// A jump's Poincaré section is settled when, over a whole chunk of [`JUMP_CHUNK`] periods, it
/// repeats with some period `p ≤` [`JUMP_SECTION_MAX_PERIOD`] within this [units of L, max
/// norm]: 10× below the attractor classification tolerance ([`attractor::DEFAULT_TOLERANCE`])
/// and ~8× above the error of the jump's own integrator, whose period map at rtol 1e-8 is off
/// by up to 1.3e-6 δ0 where the rotor loses contact (the attractor module doc;
/// tests/engine_attractor.rs). At 1e-6, under that error, the test could not pass there: on
/// the defective 1000→6000 rpm up_down sweep six jumps (1810–1830 and 1850 up, 1300 and 1010
/// down) ran all [`JUMP_PERIODS`] and then the characterisation's own transient, and at 1e-5
/// every point's route, orbit and class came out the same (README, tenth round). An
/// integration settled there stays there: integrating on only adds periods of the same
/// section, so when HB Newton from it found no stable VC-periodic orbit, it never will.
pub(super) const SETTLED_SECTION: f64 = 1e-5;

/// Largest section period a jump's early stop looks for (the attractor classification's
/// `max_period`).
pub(super) const JUMP_SECTION_MAX_PERIOD: usize = 16;

/// Why a jump found no stable VC-periodic orbit to land on.
pub(super) struct NoLanding {
    /// The state the integration reached (`None` if it failed).
    pub(super) state: Option<[f64; 4]>,
    /// VC periods integrated.
    pub(super) periods: usize,
    /// `Some(p)` when the integration stopped early on a section of period `p` settled within
    /// [`SETTLED_SECTION`]; `None` after [`JUMP_PERIODS`] periods or a failure.
    pub(super) settled: Option<usize>,
    /// Whether the integration stopped early by the attractor's transient criterion, its
    /// first test (the last chunk of section points periodic within the classification
    /// tolerance), after at least the characterisation's minimum transient.
    pub(super) chunk_periodic: bool,
}

/// What the characterisation after a jump needs of its [`NoLanding`].
#[derive(Clone, Copy)]
pub(super) struct Prior {
    /// [`NoLanding::periods`].
    pub(super) periods: usize,
    /// Whether [`NoLanding::settled`] is `Some`.
    pub(super) settled: bool,
}

impl NoLanding {
    pub(super) fn prior(&self) -> Prior {
        Prior {
            periods: self.periods,
            settled: self.settled.is_some(),
        }
    }
}

/// Periods between the tests of whether a jump's last [`JUMP_CHUNK`] section points have
/// settled ([`SETTLED_SECTION`]): the test is cheap (a lag search over 100 points), so it runs
/// more often than once a chunk and the integration stops within 10 periods of settling.
const JUMP_SETTLE_STRIDE: usize = 10;

/// Integrates E12 at `p` from the orbit `z` (the state at the fold) until the period map
/// settles, then polishes the landing orbit by HB Newton. Returns it and the periods used, or
/// why there is none: the state the integration reached (`None` if it failed) when it found no
/// stable orbit within [`JUMP_PERIODS`] periods, or as soon as its section settled on a period-p
/// cycle ([`SETTLED_SECTION`]) that Newton does not turn into one.
///
/// It also ends, once it has run the characterisation's minimum transient (200 periods), at a
/// landing test that fails on a chunk the attractor's transient criterion ends the transient
/// on: its [`JUMP_CHUNK`] section points periodic at a lag ≤ [`JUMP_SECTION_MAX_PERIOD`]
/// within the classification tolerance (the settle test's own lag search, whose smallest
/// defect over the lags it reuses). The characterisation the
/// sweep then runs from there would have stopped its own transient on that chunk; it tests its
/// own blocks again (at its tighter rtol 1e-10), with those periods counted towards its
/// minimum. Where the section wanders by more than [`SETTLED_SECTION`] but under the
/// tolerance (7e-5 δ0 at lag 1 over all 2500 periods at 1130 rpm up, tests/engine_lowspeed.rs)
/// the jump used to run all [`JUMP_PERIODS`] for nothing. Only this first test of the
/// criterion is used: its second (block statistics stationary within 10 %) ended the 4073 rpm
/// down jump after 200 periods, which lands on a stable orbit after 1400.
///
/// Newton is tried from the projection of the transient's last period every [`JUMP_CHUNK`]
/// periods, and whenever the section is found settled (tested every [`JUMP_SETTLE_STRIDE`]
/// periods over the last [`JUMP_CHUNK`] points; when that Newton does not land either, the
/// jump ends there). Tried earlier within a chunk with the same acceptance test, Newton can
/// land on a stable orbit the transient is only passing: just past the defective run-up's
/// 1808 rpm fold it lands on the stable period-1 orbit after 70 periods, while the full
/// integration goes on to the period-4 section the points up to 1820 rpm show.
///
/// A landing try runs on an idle helper of `points` when there is one ([`Points::land`]),
/// while this thread integrates on: its answer is taken at the first period it is there, and
/// at the next try at the latest; the jump then ends at the try's period as it would have
/// without helpers (the periods integrated past it are dropped), so the answer is the same.
pub(super) fn jump(
    c: &mut Cont<'_>,
    z: &[f64],
    p: f64,
    points: &mut Points<'_>,
) -> std::result::Result<(Vec<f64>, usize), NoLanding> {
    let nd = c.nd(p);
    let k = c.k;
    let mut it = rk::Integrator::new(
        &nd,
        RkOptions {
            rtol: 1e-8,
            atol: 1e-10,
        },
    );
    let smooth = it.is_smooth();
    let mut y = [0.0; 20];
    y[..4].copy_from_slice(&state_at_zero(z, k));
    let failed = |periods| NoLanding {
        state: None,
        periods,
        settled: None,
        chunk_periodic: false,
    };
    // Every section point of the transient (at most JUMP_PERIODS of 4 numbers).
    let mut section: Vec<[f64; 4]> = Vec::with_capacity(JUMP_CHUNK);
    // The characterisation's minimum transient and classification tolerance (the chunk
    // test below).
    let transient = sweep_attractor_options();
    // The try under way on a helper, if any.
    let mut pending: Option<(Try, Receiver<Landed>)> = None;
    for periods in 1..=JUMP_PERIODS {
        let prev = y;
        // The healthy force is smooth in time: DOP853 takes far fewer evaluations per period
        // at these tolerances (the probes below keep DOP5 and its output times); the
        // defective jumps keep DOP5: on DOP853 their landings moved (the 1000→6000 rpm
        // up_down sweep failed at 12 speeds instead of 5).
        let stepped = if smooth {
            it.period_state(&mut y)
        } else {
            it.period(&mut y, 4, None).is_some()
        };
        if !stepped {
            // A try before the failure ends the jump as it would have without helpers.
            if let Some((t, rx)) = pending.take() {
                if let Some(end) = points.solved(&rx, true).and_then(|l| t.end(l, &transient)) {
                    return end;
                }
            }
            return Err(failed(periods - 1));
        }
        let change = (0..4).fold(0.0f64, |m, i| m.max((y[i] - prev[i]).abs()));
        section.push([y[0], y[1], y[2], y[3]]);
        // `defect`: when not settled, the smallest over all the lags (the chunk test's).
        let (settled, defect) =
            if periods >= JUMP_CHUNK && periods.is_multiple_of(JUMP_SETTLE_STRIDE) {
                attractor::period_defect(
                    &section[periods - JUMP_CHUNK..],
                    JUMP_SECTION_MAX_PERIOD,
                    SETTLED_SECTION,
                )
            } else {
                (None, f64::INFINITY)
            };
        let trying = periods.is_multiple_of(JUMP_CHUNK) || settled.is_some();
        // The try under way: its answer if there, waited for before the next try.
        if let Some((t, rx)) = pending.take() {
            match points.solved(&rx, trying) {
                Some(l) => {
                    if let Some(end) = t.end(l, &transient) {
                        return end;
                    }
                }
                None if trying => return Err(failed(periods)),
                None => pending = Some((t, rx)),
            }
        }
        if !trying {
            continue;
        }
        // Try to polish the transient's last period into an HB orbit. Accept it when Newton
        // converges close to where the transient is and the orbit is stable — the transient
        // is then inside its basin and would only creep closer.
        let proj = it.next_period_coefficients(&y, k).ok_or(failed(periods))?;
        let t = Try {
            periods,
            state: [y[0], y[1], y[2], y[3]],
            settled,
            defect,
        };
        match points.land(Landing { p, proj, change }) {
            Ok(rx) => pending = Some((t, rx)),
            Err(landing) => {
                let l = landing.run(c, |c, p, z0| c.fixed(p, z0), |c, z, p| c.is_stable(z, p));
                if let Some(end) = t.end(l, &transient) {
                    return end;
                }
            }
        }
    }
    if let Some((t, rx)) = pending.take() {
        match points.solved(&rx, true) {
            Some(l) => {
                if let Some(end) = t.end(l, &transient) {
                    return end;
                }
            }
            None => return Err(failed(JUMP_PERIODS)),
        }
    }
    // The transient did not settle on a stable VC-periodic orbit (quasi-periodic,
    // subharmonic or chaotic response): there is no periodic branch to land on here. The
    // state reached is where the attractor characterisation goes on from.
    Err(NoLanding {
        state: Some([y[0], y[1], y[2], y[3]]),
        periods: JUMP_PERIODS,
        settled: None,
        chunk_periodic: false,
    })
}

/// A jump's landing try, as the integration stood when it was made.
struct Try {
    periods: usize,
    state: [f64; 4],
    /// The settle test's answer at this period.
    settled: Option<usize>,
    /// The smallest period defect over the lags at this period (the chunk test's).
    defect: f64,
}

impl Try {
    /// How the jump ends on this try's answer `l`, if it does: on the orbit it landed on; at
    /// a settled section Newton did not turn into a stable orbit; or once the characterisation's
    /// minimum transient has run, at a chunk its transient criterion ends the transient on.
    /// `None`: the jump goes on.
    #[allow(clippy::type_complexity)]
    fn end(
        self,
        l: Landed,
        transient: &AttractorOptions,
    ) -> Option<std::result::Result<(Vec<f64>, usize), NoLanding>> {
        if l.lands {
            return Some(Ok((l.outcome.z, self.periods)));
        }
        if self.settled.is_some() {
            return Some(Err(NoLanding {
                state: Some(self.state),
                periods: self.periods,
                settled: self.settled,
                chunk_periodic: false,
            }));
        }
        let chunk_periodic = self.periods.is_multiple_of(JUMP_CHUNK)
            && self.periods >= transient.transient_periods_min
            && self.defect <= transient.tolerance;
        chunk_periodic.then_some(Err(NoLanding {
            state: Some(self.state),
            periods: self.periods,
            settled: None,
            chunk_periodic: true,
        }))
    }
}
