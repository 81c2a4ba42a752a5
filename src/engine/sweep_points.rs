//! The sweep's points on their way to the observer, and their attractor characterisations off
//! the continuation's thread.
//!
//! A point without a stable periodic orbit is answered with the attractor its motion goes to
//! ([`characterise_at`]): a time integration of hundreds to thousands of periods, most of a
//! defective sweep's time. It depends on nothing the continuation does next (it starts from
//! the point's own state, and its result is only reported), and the continuation does not
//! depend on it. With more than one thread ([`Points::new`]) the characterisations run on
//! helper threads while the continuation goes on, and the points still reach the observer in
//! the sweep's order, each as soon as it and every point before it are complete. Each
//! characterisation is a pure function of its job, so the points are the serial sweep's, bit
//! for bit, in less wall time on more cores (the CPU time is the same). With one thread each
//! characterisation runs in place and each point goes out at once, as it always did.

use super::{characterise_at, Prior, SweepAttractor, SweepPoint};
use crate::engine::cancel;
use crate::engine::model::Model;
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

type Reply = Sender<Option<SweepAttractor>>;

/// The jobs not yet taken, and whether more can come.
#[derive(Default)]
struct Queue {
    jobs: VecDeque<(Job, Reply)>,
    closed: bool,
}

#[derive(Default)]
struct Shared {
    queue: Mutex<Queue>,
    more: Condvar,
}

impl Shared {
    fn take(&self) -> Option<(Job, Reply)> {
        self.queue.lock().ok()?.jobs.pop_front()
    }

    /// A helper's next job, waiting for one; `None` once the queue is closed and empty.
    fn wait(&self) -> Option<(Job, Reply)> {
        let mut q = self.queue.lock().ok()?;
        loop {
            if let Some(j) = q.jobs.pop_front() {
                return Some(j);
            }
            if q.closed {
                return None;
            }
            q = self.more.wait(q).ok()?;
        }
    }

    fn close(&self) {
        if let Ok(mut q) = self.queue.lock() {
            q.closed = true;
            q.jobs.clear();
        }
        self.more.notify_all();
    }
}

/// Runs `job`, unless the sweep was cancelled meanwhile (its point is then never sent).
fn run(model: &Model, cancel: &AtomicBool, job: Job) -> Option<SweepAttractor> {
    if cancel.load(Ordering::Relaxed) || cancel::requested() {
        return None;
    }
    characterise_at(model, job.p, job.start, job.prior)
}

/// The sweep's points in order, to the observer (module doc).
pub(super) struct Points<'a> {
    observer: &'a mut dyn FnMut(&SweepPoint),
    model: &'a Model,
    cancel: &'a AtomicBool,
    /// Points held back: each with its characterisation's answer still to come, or behind one
    /// that has.
    held: VecDeque<(SweepPoint, Option<Receiver<Option<SweepAttractor>>>)>,
    /// The helpers' queue (`None`: one thread, everything in place).
    shared: Option<Arc<Shared>>,
}

impl<'a> Points<'a> {
    /// `threads` in all, this one included: `threads − 1` helpers spawned in `scope`, which
    /// end when this is dropped.
    pub(super) fn new<'scope>(
        scope: &'scope Scope<'scope, '_>,
        model: &'a Model,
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
                        while let Some((job, reply)) = shared.wait() {
                            let _ = reply.send(run(model, cancel, job));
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
            model,
            cancel,
            held: VecDeque::new(),
            shared,
        }
    }

    /// The point `pt`, its attractor from `job` when it has one.
    pub(super) fn push(&mut self, mut pt: SweepPoint, job: Option<Job>) {
        let Some(shared) = &self.shared else {
            if let Some(job) = job {
                pt.attractor = characterise_at(self.model, job.p, job.start, job.prior);
            }
            (self.observer)(&pt);
            return;
        };
        let reply = job.map(|job| {
            let (tx, rx) = channel();
            if let Ok(mut q) = shared.queue.lock() {
                q.jobs.push_back((job, tx));
            }
            shared.more.notify_one();
            rx
        });
        self.held.push_back((pt, reply));
        self.send_ready(false);
    }

    /// Sends the held points that are complete, in order; with `wait`, all of them, this
    /// thread taking queued jobs itself while it waits. None once the sweep is cancelled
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
                        if let Some((job, tx)) = self.shared.as_ref().and_then(|s| s.take()) {
                            let _ = tx.send(run(self.model, self.cancel, job));
                            continue;
                        }
                        // Every queued job is taken: this point's is running on a helper.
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
