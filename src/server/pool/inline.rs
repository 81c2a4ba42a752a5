//! The pool's running places and the inline path of unary jobs (see the module docs of
//! [`super`]): [`Slots`] bounds the jobs running at once, wherever they run (a pool thread or
//! the caller's runtime thread); [`Watchdog`] raises the flag of an inline job at its deadline
//! (no runtime timer can be counted on: the runtime thread that would fire it may be the one
//! running the job).

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// The running places: `workers` of them, taken by a pool thread before it starts a job and by
/// an inline job before it runs.
#[derive(Debug)]
pub(super) struct Slots {
    state: Mutex<SlotState>,
    freed: Condvar,
}

#[derive(Debug)]
struct SlotState {
    free: usize,
    /// Pool threads waiting in [`Slots::acquire`] (so a release wakes one only when there is one).
    waiting: usize,
}

/// One running place, given back on drop.
#[derive(Debug)]
pub(super) struct Slot<'a>(&'a Slots);

impl Drop for Slot<'_> {
    fn drop(&mut self) {
        let mut s = lock(&self.0.state);
        s.free += 1;
        if s.waiting > 0 {
            self.0.freed.notify_one();
        }
    }
}

impl Slots {
    pub(super) fn new(workers: usize) -> Slots {
        Slots {
            state: Mutex::new(SlotState {
                free: workers,
                waiting: 0,
            }),
            freed: Condvar::new(),
        }
    }

    /// Waits for a free place (a pool thread, which has a job to run).
    pub(super) fn acquire(&self) -> Slot<'_> {
        let mut s = lock(&self.state);
        while s.free == 0 {
            s.waiting += 1;
            s = self.freed.wait(s).unwrap_or_else(|e| e.into_inner());
            s.waiting -= 1;
        }
        s.free -= 1;
        Slot(self)
    }

    /// A free place if there is one and `no_one_waits()` (checked under the lock: a job admitted
    /// before this one is not overtaken).
    pub(super) fn try_acquire(&self, no_one_waits: impl FnOnce() -> bool) -> Option<Slot<'_>> {
        let mut s = lock(&self.state);
        if s.free == 0 || s.waiting > 0 || !no_one_waits() {
            return None;
        }
        s.free -= 1;
        Some(Slot(self))
    }
}

/// Raises the flags of inline jobs whose deadline has passed, from a thread of its own. It
/// sleeps until the earliest deadline it watches (for [`Watchdog::LINGER`] once it watches
/// nothing, then until the next registration), and a registration wakes it only when it sleeps
/// for good or the new deadline is earlier than its wake-up: a stream of requests with the
/// usual deadline costs no wake-up per request.
#[derive(Debug)]
pub(super) struct Watchdog {
    shared: Arc<WatchShared>,
}

#[derive(Debug, Default)]
struct WatchShared {
    state: Mutex<WatchState>,
    wake: Condvar,
}

#[derive(Debug, Default)]
struct WatchState {
    jobs: BTreeMap<(Instant, u64), Arc<AtomicBool>>,
    next_id: u64,
    /// When the thread wakes next (`None`: only when notified).
    wakes_at: Option<Instant>,
    stopped: bool,
}

/// A registration, removed on drop.
pub(super) struct Watched<'a> {
    dog: &'a Watchdog,
    key: (Instant, u64),
}

impl Drop for Watched<'_> {
    fn drop(&mut self) {
        lock(&self.dog.shared.state).jobs.remove(&self.key);
    }
}

impl Drop for Watchdog {
    fn drop(&mut self) {
        lock(&self.shared.state).stopped = true;
        self.shared.wake.notify_one();
    }
}

impl Watchdog {
    /// How long the thread keeps its pace after its last job (then it sleeps until notified).
    const LINGER: Duration = Duration::from_secs(1);

    pub(super) fn new() -> std::io::Result<Watchdog> {
        let shared = Arc::new(WatchShared::default());
        let s = shared.clone();
        std::thread::Builder::new()
            .name("bearing-deadline".into())
            .spawn(move || s.run())?;
        Ok(Watchdog { shared })
    }

    /// Watches `flag` until the returned registration is dropped: raised at `deadline`.
    pub(super) fn watch(&self, deadline: Instant, flag: Arc<AtomicBool>) -> Watched<'_> {
        let mut s = lock(&self.shared.state);
        let key = (deadline, s.next_id);
        s.next_id += 1;
        s.jobs.insert(key, flag);
        if s.wakes_at.is_none_or(|w| deadline < w) {
            s.wakes_at = Some(deadline);
            self.shared.wake.notify_one();
        }
        Watched { dog: self, key }
    }
}

impl WatchShared {
    fn run(&self) {
        let mut s = lock(&self.state);
        let mut idle_since: Option<Instant> = None;
        loop {
            if s.stopped {
                return;
            }
            let now = Instant::now();
            while let Some(e) = s.jobs.first_entry() {
                if e.key().0 > now {
                    break;
                }
                e.remove().store(true, Ordering::Relaxed);
            }
            let next = match s.jobs.keys().next() {
                Some(&(at, _)) => {
                    idle_since = None;
                    Some(at)
                }
                None => {
                    let since = *idle_since.get_or_insert(now);
                    Some(since + Watchdog::LINGER).filter(|&end| now < end)
                }
            };
            s.wakes_at = next;
            s = match next {
                Some(at) => {
                    let d = at.saturating_duration_since(Instant::now());
                    self.wake
                        .wait_timeout(s, d)
                        .unwrap_or_else(|e| e.into_inner())
                        .0
                }
                None => self.wake.wait(s).unwrap_or_else(|e| e.into_inner()),
            };
        }
    }
}
