//! The sweep's points on their way to the observer, and the work the continuation does not
//! wait for, on helper threads.
//!
//! Two kinds of a sweep's work depend on nothing the continuation does next, and the
//! continuation does not depend on them:
//! - **The requested speeds' solves** ([`Solve`]): Newton at fixed speed from the path
//!   interpolated there, then the orbit's stability from its monodromy, its truncation
//!   estimate, and, when it is unstable, the integration that confirms it
//!   ([`integration_from`]). Only the point's report uses them (the path is the
//!   continuation's own points).
//! - **The attractor characterisations** ([`Job`]) of the points without a stable periodic
//!   orbit: a time integration of hundreds to thousands of periods, most of a defective
//!   sweep's time. Each starts from its point's own state and is only reported.
//!
//! With more than one thread ([`Points::new`]) both run on helpers while the continuation
//! goes on. So do a pass's resonance refinements ([`Peak`], [`Points::refine`]): each peak's
//! Brent search depends only on its three path points, so the next pass starts at once, and
//! the sweep's thread, which waits for them at the sweep's end, takes its share itself. And a
//! jump's landing tries ([`Landing`], [`Points::land`]) go to a helper that is idle, while the
//! jump integrates on; the jump ends at the try's period whatever it integrated meanwhile.
//!
//! What does depend on the order (the period-doubling cascade followed from speed to
//! speed, the period switches) the sweep's own thread still does, point by point in the
//! sweep's order, as each solve comes back; and the points reach the observer in that order,
//! each once it and every point before it are complete. Every task is a pure function of its
//! inputs (a helper's HB problem set to the task's speed gives the same bits as the sweep's
//! own), so the points are the serial sweep's, bit for bit, in less wall time on more cores;
//! the CPU time is the same. With one thread everything runs in place, as it always did.

use super::resonance::Peak;
use super::{characterise_at, classify, integration_from, Prior, SweepAttractor, SweepPoint};
use crate::engine::cancel;
use crate::engine::hb::{Hb, NewtonOptions, NewtonOutcome};
use crate::engine::model::{Model, Nondim};
use crate::engine::solve::{lands_near, stability_from_monodromy, Stability};
use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, Receiver, Sender};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::Scope;

/// One characterisation: at `p` rpm from `start`, after the sweep's own integration `prior`
/// when one ended there.
#[derive(Clone, Copy)]
pub(super) struct Job {
    pub(super) p: f64,
    pub(super) start: [f64; 4],
    pub(super) prior: Option<Prior>,
}

/// What the sweep's HB problem is: the model, the branch's period ν, `K`, `N` and Newton's
/// options (a helper sets up its own problem from it).
#[derive(Clone, Copy)]
pub(super) struct Problem<'a> {
    pub(super) model: &'a Model,
    pub(super) period: usize,
    pub(super) k: usize,
    pub(super) n: usize,
    pub(super) opts: NewtonOptions,
}

impl Problem<'_> {
    pub(super) fn nd(&self, p: f64) -> Nondim {
        Nondim::new(self.model, p).with_period(self.period)
    }
}

/// A converged orbit's stability, its truncation estimate from the monodromy's evaluation,
/// and for an unstable one the confirming integration ([`integration_from`]).
pub(super) struct Checked {
    pub(super) stability: Option<Stability>,
    pub(super) truncation: Option<f64>,
    pub(super) left: Option<(bool, Option<[f64; 4]>)>,
}

/// The orbit `z` at `p` checked on `hb` (already at `p`'s speed, `nd`).
pub(super) fn check(hb: &mut Hb, nd: &Nondim, z: &[f64]) -> Checked {
    let stability = stability_from_monodromy(&hb.monodromy(z));
    let truncation = hb.last_truncation_estimate();
    let left = stability
        .as_ref()
        .and_then(classify)
        .map(|_| integration_from(nd, z, hb.harmonics()));
    Checked {
        stability,
        truncation,
        left,
    }
}

/// A requested speed's solve: Newton at `p` from `start`, and when it converges its
/// [`Checked`].
pub(super) struct Solved {
    pub(super) outcome: NewtonOutcome,
    pub(super) checked: Option<Checked>,
}

/// Solves `p` from `start` on `hb` (any speed; set here).
pub(super) fn solve_at(hb: &mut Hb, problem: &Problem<'_>, p: f64, start: &[f64]) -> Solved {
    let nd = problem.nd(p);
    hb.set_speed(&nd);
    let outcome = hb.newton(start, &problem.opts);
    let checked = outcome.converged().then(|| check(hb, &nd, &outcome.z));
    Solved { outcome, checked }
}

enum Task {
    Characterise(Job, Sender<Option<SweepAttractor>>),
    Solve(f64, Vec<f64>, Sender<Solved>),
    Peak(Peak, Sender<Option<(f64, f64)>>),
    Landing(Landing, Sender<Landed>),
}

/// A jump's landing try ([`super::transients::jump`]): HB Newton at `p` from `proj`, the
/// projection of the transient's next period, whose section moved by `change` over its last
/// period.
pub(super) struct Landing {
    pub(super) p: f64,
    pub(super) proj: Vec<f64>,
    pub(super) change: f64,
}

/// A landing try's answer: Newton's outcome, and whether the jump lands on it (converged near
/// the transient, or on a transient that has stopped moving, and stable).
pub(super) struct Landed {
    pub(super) outcome: NewtonOutcome,
    pub(super) lands: bool,
}

impl Landing {
    /// The try, by `newton` (Newton at a speed from a start) and `stable` (an orbit's
    /// stability at a speed, only asked of one that converged where the jump lands), both on
    /// the sweep's HB problem held in `on`.
    pub(super) fn run<T>(
        &self,
        on: &mut T,
        newton: impl FnOnce(&mut T, f64, &[f64]) -> NewtonOutcome,
        stable: impl FnOnce(&mut T, &[f64], f64) -> bool,
    ) -> Landed {
        let outcome = newton(on, self.p, &self.proj);
        let lands = outcome.converged()
            && (lands_near(&outcome.z, &self.proj) || self.change <= 1e-6)
            && stable(on, &outcome.z, self.p);
        Landed { outcome, lands }
    }
}

/// The tasks not yet taken, whether more can come, and how many helpers sleep.
#[derive(Default)]
struct Queue {
    /// The short tasks, first in, first out: the solves (tens of microseconds each), the peak
    /// refinements (~ten solves) and the landing tries. The sweep's thread waits for them
    /// where the order of its reports needs them (a stall, a pass's end, a jump's next try), so
    /// they go before any characterisation.
    solves: VecDeque<Task>,
    /// The characterisations, first in, first out.
    characterisations: VecDeque<Task>,
    closed: bool,
    /// Helpers waiting on [`Shared::more`]: a task is announced only when one is (a wake-up
    /// is a system call, ~one per requested speed otherwise, which on this VM cost the
    /// healthy sweep more than its solves saved).
    sleeping: usize,
}

#[derive(Default)]
struct Shared {
    queue: Mutex<Queue>,
    more: Condvar,
}

impl Shared {
    fn put(&self, t: Task) {
        let Ok(mut q) = self.queue.lock() else {
            return;
        };
        match t {
            Task::Solve(..) | Task::Peak(..) | Task::Landing(..) => q.solves.push_back(t),
            Task::Characterise(..) => q.characterisations.push_back(t),
        }
        if q.sleeping > 0 {
            drop(q);
            self.more.notify_one();
        }
    }

    /// The next task (a solve first), if any; only a solve with `solves_only`.
    fn take(&self, solves_only: bool) -> Option<Task> {
        let mut q = self.queue.lock().ok()?;
        q.solves.pop_front().or_else(|| {
            if solves_only {
                None
            } else {
                q.characterisations.pop_front()
            }
        })
    }

    /// Whether a helper is waiting for a task, with none queued.
    fn idle(&self) -> bool {
        self.queue
            .lock()
            .is_ok_and(|q| q.sleeping > 0 && q.solves.is_empty())
    }

    /// A helper's next task, waiting for one; `None` once the queue is closed.
    fn wait(&self) -> Option<Task> {
        let mut q = self.queue.lock().ok()?;
        loop {
            if q.closed {
                return None;
            }
            if let Some(t) = q.solves.pop_front() {
                return Some(t);
            }
            if let Some(t) = q.characterisations.pop_front() {
                return Some(t);
            }
            q.sleeping += 1;
            q = self.more.wait(q).ok()?;
            q.sleeping -= 1;
        }
    }

    fn close(&self) {
        if let Ok(mut q) = self.queue.lock() {
            q.closed = true;
            q.solves.clear();
            q.characterisations.clear();
        }
        self.more.notify_all();
    }
}

/// One thread's HB problem for the solves, set up at its first.
struct Worker<'a> {
    problem: Problem<'a>,
    hb: Option<Hb>,
}

impl Worker<'_> {
    /// Runs `task`, unless the sweep was cancelled meanwhile (its point is then never sent:
    /// dropping the reply says so).
    fn run(&mut self, cancel: &AtomicBool, task: Task) {
        if cancel.load(Ordering::Relaxed) || cancel::requested() {
            return;
        }
        match task {
            Task::Characterise(job, reply) => {
                let _ = reply.send(characterise_at(
                    self.problem.model,
                    job.p,
                    job.start,
                    job.prior,
                ));
            }
            Task::Solve(p, start, reply) => {
                let problem = self.problem;
                let _ = reply.send(solve_at(self.hb_at(p), &problem, p, &start));
            }
            Task::Peak(peak, reply) => {
                let k = self.problem.k;
                let _ = reply.send(peak.refine(k, &mut |p, z0| self.fixed(p, z0)));
            }
            Task::Landing(landing, reply) => {
                let landed =
                    landing.run(self, |w, p, z0| w.fixed(p, z0), |w, z, p| w.is_stable(z, p));
                let _ = reply.send(landed);
            }
        }
    }

    /// Its HB problem at `p`'s speed (set up on first use).
    fn hb_at(&mut self, p: f64) -> &mut Hb {
        let problem = self.problem;
        let nd = problem.nd(p);
        let hb = self
            .hb
            .get_or_insert_with(|| Hb::new(&nd, problem.k, problem.n));
        hb.set_speed(&nd);
        hb
    }

    /// Newton at `p` from `z0`: the sweep's own `Cont::fixed` on this helper's problem.
    fn fixed(&mut self, p: f64, z0: &[f64]) -> NewtonOutcome {
        let opts = self.problem.opts;
        self.hb_at(p).newton(z0, &opts)
    }

    /// Whether the orbit `z` at `p` is stable: the sweep's own `Cont::is_stable`.
    fn is_stable(&mut self, z: &[f64], p: f64) -> bool {
        stability_from_monodromy(&self.hb_at(p).monodromy(z)).is_some_and(|s| s.stable)
    }
}

/// The sweep's points in order, to the observer, and its helpers (module doc).
pub(super) struct Points<'a> {
    observer: &'a mut dyn FnMut(&SweepPoint),
    cancel: &'a AtomicBool,
    /// This thread's own problem for the tasks it takes while it waits.
    own: Worker<'a>,
    /// Points held back: each with its characterisation still to come, or behind one that
    /// has.
    held: VecDeque<(SweepPoint, Option<Receiver<Option<SweepAttractor>>>)>,
    /// The helpers' queue (`None`: one thread, everything in place).
    shared: Option<Arc<Shared>>,
}

impl<'a> Points<'a> {
    /// `threads` in all, this one included: `threads − 1` helpers spawned in `scope`, which
    /// end when this is dropped.
    pub(super) fn new<'scope>(
        scope: &'scope Scope<'scope, '_>,
        problem: Problem<'a>,
        observer: &'a mut dyn FnMut(&SweepPoint),
        cancel: &'a AtomicBool,
        threads: usize,
    ) -> Self
    where
        'a: 'scope,
    {
        let shared = (threads > 1).then(|| {
            let shared = Arc::new(Shared::default());
            let flag = cancel::current();
            for _ in 1..threads {
                let (shared, flag) = (shared.clone(), flag.clone());
                scope.spawn(move || {
                    let work = || {
                        let mut w = Worker { problem, hb: None };
                        while let Some(t) = shared.wait() {
                            w.run(cancel, t);
                        }
                    };
                    match flag {
                        Some(f) => cancel::with_flag(f, work),
                        None => work(),
                    }
                });
            }
            shared
        });
        Points {
            observer,
            cancel,
            own: Worker { problem, hb: None },
            held: VecDeque::new(),
            shared,
        }
    }

    /// Hands the solve of `p` from `start` to the helpers; without helpers, gives `start`
    /// back (nothing done).
    pub(super) fn solve(&mut self, p: f64, start: Vec<f64>) -> Result<Receiver<Solved>, Vec<f64>> {
        let Some(shared) = &self.shared else {
            return Err(start);
        };
        let (tx, rx) = channel();
        shared.put(Task::Solve(p, start, tx));
        Ok(rx)
    }

    /// The answer of a task handed out by [`Points::solve`], [`Points::refine`] or
    /// [`Points::land`], waiting for it (this thread taking the queued short tasks itself
    /// meanwhile, not a characterisation that would hold it up) when `wait`; `None` when it
    /// is not there yet, or will never be (the sweep cancelled).
    pub(super) fn solved<T>(&mut self, rx: &Receiver<T>, wait: bool) -> Option<T> {
        loop {
            match rx.try_recv() {
                Ok(s) => return Some(s),
                Err(std::sync::mpsc::TryRecvError::Disconnected) => return None,
                Err(_) if !wait => return None,
                Err(_) => {}
            }
            match self.shared.as_ref().and_then(|s| s.take(true)) {
                Some(t) => self.own.run(self.cancel, t),
                // Every queued solve is taken: this one is running on a helper.
                None => return rx.recv().ok(),
            }
        }
    }

    /// Hands the refinements of `peaks` ([`Peak::refine`]) to the helpers, in order (their
    /// answers by [`Points::solved`]: `None` for one that did not converge, or was not run,
    /// the sweep cancelled); without helpers, gives `peaks` back (nothing done). Each is a
    /// pure function of its peak and the sweep's HB problem (a helper's set to each probe's
    /// speed gives the sweep's own bits), so the answers are the same either way.
    #[allow(clippy::type_complexity)]
    pub(super) fn refine(
        &mut self,
        peaks: Vec<Peak>,
    ) -> Result<Vec<Receiver<Option<(f64, f64)>>>, Vec<Peak>> {
        let Some(shared) = &self.shared else {
            return Err(peaks);
        };
        Ok(peaks
            .into_iter()
            .map(|peak| {
                let (tx, rx) = channel();
                shared.put(Task::Peak(peak, tx));
                rx
            })
            .collect())
    }

    /// Hands a jump's landing try to the helpers when one of them is idle (so that it starts
    /// at once, while the jump integrates on); otherwise gives it back, to be run here.
    pub(super) fn land(&mut self, landing: Landing) -> Result<Receiver<Landed>, Landing> {
        let Some(shared) = self.shared.as_ref().filter(|s| s.idle()) else {
            return Err(landing);
        };
        let (tx, rx) = channel();
        shared.put(Task::Landing(landing, tx));
        Ok(rx)
    }

    /// The point `pt`, its attractor from `job` when it has one.
    pub(super) fn push(&mut self, mut pt: SweepPoint, job: Option<Job>) {
        let Some(shared) = &self.shared else {
            if let Some(job) = job {
                pt.attractor = characterise_at(self.own.problem.model, job.p, job.start, job.prior);
            }
            (self.observer)(&pt);
            return;
        };
        let reply = job.map(|job| {
            let (tx, rx) = channel();
            shared.put(Task::Characterise(job, tx));
            rx
        });
        self.held.push_back((pt, reply));
        self.send_ready(false);
    }

    /// Sends the held points that are complete, in order; with `wait`, all of them, this
    /// thread taking queued tasks itself while it waits. None once the sweep is cancelled
    /// (the observer itself may raise the flag): their characterisations may have been cut
    /// short, and a cancelled sweep sends nothing after the point that stopped it.
    fn send_ready(&mut self, wait: bool) {
        while let Some((_, reply)) = self.held.front() {
            if self.cancelled() {
                self.held.clear();
                return;
            }
            let answer = match reply {
                None => None,
                Some(rx) => match rx.try_recv() {
                    Ok(a) => a,
                    Err(_) if !wait => return,
                    Err(_) => {
                        if let Some(t) = self.shared.as_ref().and_then(|s| s.take(false)) {
                            self.own.run(self.cancel, t);
                            continue;
                        }
                        // Every queued task is taken: this point's is running on a helper.
                        rx.recv().ok().flatten()
                    }
                },
            };
            let Some((mut pt, reply)) = self.held.pop_front() else {
                return;
            };
            if reply.is_some() {
                pt.attractor = answer;
            }
            (self.observer)(&pt);
        }
    }

    /// Sends every held point (none once the sweep is cancelled).
    pub(super) fn finish(&mut self) {
        self.send_ready(true);
    }

    fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed) || cancel::requested()
    }
}

impl Drop for Points<'_> {
    /// Lets the helpers end (the scope then joins them).
    fn drop(&mut self) {
        if let Some(s) = &self.shared {
            s.close();
        }
    }
}
