//! The bounded solve pool: `workers` dedicated OS threads run the CPU work, taking jobs from
//! one queue; at most `queue_depth` jobs wait beyond the running ones, and past that a request is
//! shed at once ([`ServerError::Overloaded`], 503 + `Retry-After` / `RESOURCE_EXHAUSTED`).
//! (Dedicated threads rather than `spawn_blocking` behind a semaphore: a worker that finishes a
//! job takes the next queued one without a round trip through the async runtime, which on two
//! cores was worth twice the throughput.)
//!
//! Every job gets a [`JobCtx`] whose cancellation flag (an `Arc<AtomicBool>`, the form the
//! engine's long operations take) is raised when the deadline passes or when the caller stops
//! waiting (its future or stream is dropped: the client disconnected). A unary job is
//! [`Pool::run`]; a job that streams results as it goes (a sweep) is [`Pool::stream`], whose
//! [`Emitter::send`] returns `false` once the client has left, so the work stops within one
//! item.
//!
//! A job that has not started when its caller gives up frees its queue place at once and is
//! skipped. A running job keeps its worker until its closure returns (the engine checks the flag
//! where it can): the bound on CPU use holds, and a shed answer tells the truth about the load.
//!
//! # Inline unary jobs (`--inline-solves`, [`Pool::with_inline`])
//! Handing a job to a pool thread and its answer back costs two thread wake-ups per request,
//! and on a busy core each is a context switch (with one core for the I/O thread and the
//! worker, 13 % of the server's samples in the scheduler and 12 % in reschedule interrupts
//! per cold solve; ~7 % less CPU per request without the hand-off: README, "Performance").
//! With `inline`, a unary job ([`Pool::run`]) called from a multi-thread runtime runs on the
//! caller's own thread when one of the `workers` running places is free and no admitted job
//! waits for one; otherwise it is queued as usual. What holds, as for a job on a pool thread:
//! - the bound: the running places (`slots`) are shared: a pool thread takes one before it
//!   starts a job (so at most `workers` jobs run, inline or not), and an inline job also holds
//!   one of the `workers + queue_depth` admission permits (the count that sheds);
//! - order: an inline job never overtakes a job already waiting (none may wait);
//! - the deadline: a watchdog thread raises the job's flag at its deadline (no runtime timer
//!   can be counted on: the thread that would fire it may be the one running the job), and an
//!   answer after the deadline is `DeadlineExceeded`, as from the queue;
//! - the flag is installed for the engine ([`crate::engine::cancel::with_flag`]), a panic is an
//!   internal error, the gauges count the job.
//!
//! What does not: the caller's thread does nothing else until the job returns (the runtime's
//! other threads take over its other tasks; with one I/O thread nothing does, so requests
//! arriving meanwhile wait unread in the socket instead of being queued or shed, and health
//! checks wait too), and a client that disconnects meanwhile cannot stop it, because the
//! future that would be dropped is the one running it (the deadline still does). So it is off
//! by default: it pays on a core given to the server alone, or with `--io-threads` above
//! `--workers`. (`tokio::task::block_in_place` instead keeps the runtime going, but moves the
//! runtime's core to another thread at every job: measured at 15–25 % more CPU per solve than
//! the hand-off, so not offered.)
mod inline;

use super::error::ServerError;
use crate::engine::EngineError;
use inline::{Slots, Watchdog};
use prometheus::IntGauge;
use std::future::Future;
use std::pin::Pin;
use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};
use std::sync::{Arc, Mutex};
use std::task::{Context, Poll};
use std::time::{Duration, Instant};
use tokio::sync::{mpsc, oneshot, OwnedSemaphorePermit, Semaphore};

/// What a running job can see: its cancellation flag and its deadline.
#[derive(Debug, Clone)]
pub struct JobCtx {
    cancel: Arc<AtomicBool>,
    deadline: Instant,
}

impl JobCtx {
    /// The flag to hand to engine code that checks it between steps (`EngineError::Cancelled`).
    pub fn cancel_flag(&self) -> Arc<AtomicBool> {
        self.cancel.clone()
    }

    /// Whether the job should stop: the flag is raised or the deadline has passed.
    pub fn is_cancelled(&self) -> bool {
        if self.cancel.load(Ordering::Relaxed) {
            return true;
        }
        if Instant::now() >= self.deadline {
            self.cancel.store(true, Ordering::Relaxed);
            return true;
        }
        false
    }

    /// The deadline.
    pub fn deadline(&self) -> Instant {
        self.deadline
    }
}

const QUEUED: u8 = 0;
const RUNNING: u8 = 1;
const ABANDONED: u8 = 2;

/// A queued job, run by a pool thread, which hands it the running places to take one from.
type Task = Box<dyn FnOnce(&Slots) + Send>;

/// The shared state of one job: started or abandoned, its queue place, its flag.
struct JobState {
    state: AtomicU8,
    permit: Mutex<Option<OwnedSemaphorePermit>>,
    cancel: Arc<AtomicBool>,
    queued: IntGauge,
}

impl JobState {
    fn release_permit(&self) {
        drop(self.permit.lock().unwrap_or_else(|e| e.into_inner()).take());
    }

    /// The caller stopped waiting: raise the flag; a job not yet started is skipped and its
    /// queue place freed now.
    fn abandon(&self) {
        self.cancel.store(true, Ordering::Relaxed);
        if self
            .state
            .compare_exchange(QUEUED, ABANDONED, Ordering::AcqRel, Ordering::Acquire)
            .is_ok()
        {
            self.queued.dec();
            self.release_permit();
        }
    }
}

/// Abandons the job when the caller's future or stream is dropped (a no-op once it ran).
struct Waiting(Arc<JobState>);

impl Drop for Waiting {
    fn drop(&mut self) {
        self.0.abandon();
    }
}

/// The pool. Cheap to clone (shared state); the worker threads stop when the last clone is
/// dropped (after their current job).
#[derive(Clone)]
pub struct Pool {
    inner: Arc<Inner>,
}

struct Inner {
    workers: usize,
    queue_depth: usize,
    /// `workers + queue_depth` permits: one per admitted job, running or waiting.
    admission: Arc<Semaphore>,
    tx: crossbeam_channel::Sender<Task>,
    in_flight: IntGauge,
    queued: IntGauge,
    /// `workers` running places, shared by the pool threads and the inline jobs.
    slots: Arc<Slots>,
    /// Raises an inline job's flag at its deadline; `None`: no job runs inline.
    watchdog: Option<Watchdog>,
}

impl std::fmt::Debug for Pool {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Pool")
            .field("workers", &self.inner.workers)
            .field("queue_depth", &self.inner.queue_depth)
            .field("in_flight", &self.inner.in_flight.get())
            .field("queued", &self.inner.queued.get())
            .finish()
    }
}

/// When a request's answer is due, and the budget it was given (for the error message).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Deadline {
    at: Instant,
    budget: Duration,
}

impl Deadline {
    /// `budget` from now (saturating far in the future).
    pub fn after(budget: Duration) -> Deadline {
        let now = Instant::now();
        let at = now
            .checked_add(budget)
            .unwrap_or_else(|| now + Duration::from_secs(86_400 * 365));
        Deadline { at, budget }
    }

    /// The instant.
    pub fn at(&self) -> Instant {
        self.at
    }

    /// The budget [ms].
    pub fn budget_ms(&self) -> u64 {
        u64::try_from(self.budget.as_millis()).unwrap_or(u64::MAX)
    }
}

/// A job that stopped on its flag because the deadline passed reports the deadline.
fn settle(e: ServerError, deadline: Deadline) -> ServerError {
    match e {
        ServerError::Engine(EngineError::Cancelled) if Instant::now() >= deadline.at() => {
            ServerError::DeadlineExceeded(deadline.budget_ms())
        }
        e => e,
    }
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "panic".into())
}

impl Pool {
    /// A pool of `workers` (≥ 1) threads and `queue_depth` waiting places; `in_flight` and
    /// `queued` are the gauges it keeps up to date. Every job runs on a pool thread.
    pub fn new(
        workers: usize,
        queue_depth: usize,
        in_flight: IntGauge,
        queued: IntGauge,
    ) -> std::io::Result<Pool> {
        Pool::with_inline(workers, queue_depth, false, in_flight, queued)
    }

    /// [`Pool::new`], and with `inline` a unary job ([`Pool::run`]) called from a
    /// multi-thread runtime runs on the caller's thread when a running place is free and no
    /// job waits (see the module docs).
    pub fn with_inline(
        workers: usize,
        queue_depth: usize,
        inline: bool,
        in_flight: IntGauge,
        queued: IntGauge,
    ) -> std::io::Result<Pool> {
        let workers = workers.max(1);
        let (tx, rx) = crossbeam_channel::unbounded::<Task>();
        let slots = Arc::new(Slots::new(workers));
        for i in 0..workers {
            let (rx, slots) = (rx.clone(), slots.clone());
            std::thread::Builder::new()
                .name(format!("bearing-solve-{i}"))
                .spawn(move || {
                    while let Ok(task) = rx.recv() {
                        task(&slots);
                    }
                })?;
        }
        Ok(Pool {
            inner: Arc::new(Inner {
                workers,
                queue_depth,
                admission: Arc::new(Semaphore::new(workers + queue_depth)),
                tx,
                in_flight,
                queued,
                slots,
                watchdog: if inline { Some(Watchdog::new()?) } else { None },
            }),
        })
    }

    /// Number of workers.
    pub fn workers(&self) -> usize {
        self.inner.workers
    }

    /// Admits `body` (or sheds), queues it, and returns its state. `body` runs on a worker
    /// with the context (or `Cancelled` when the flag was raised before it started) unless the
    /// job was abandoned first; it returns the delivery of its result, which runs after the
    /// job's place is released (so a client that sends its next request on the answer finds
    /// the place free).
    fn submit<B, D>(
        &self,
        deadline: Deadline,
        body: B,
    ) -> Result<(Arc<JobState>, JobCtx), ServerError>
    where
        B: FnOnce(Result<&JobCtx, ServerError>) -> D + Send + 'static,
        D: FnOnce(),
    {
        let inner = &self.inner;
        let permit =
            inner
                .admission
                .clone()
                .try_acquire_owned()
                .map_err(|_| ServerError::Overloaded {
                    workers: inner.workers,
                    queued: inner.queue_depth,
                })?;
        let ctx = JobCtx {
            cancel: Arc::new(AtomicBool::new(false)),
            deadline: deadline.at(),
        };
        let st = Arc::new(JobState {
            state: AtomicU8::new(QUEUED),
            permit: Mutex::new(Some(permit)),
            cancel: ctx.cancel.clone(),
            queued: inner.queued.clone(),
        });
        inner.queued.inc();
        let (job, job_ctx, in_flight) = (st.clone(), ctx.clone(), inner.in_flight.clone());
        let task: Task = Box::new(move |slots| {
            if job.state.load(Ordering::Acquire) != QUEUED {
                return; // abandoned while queued: its place is already free
            }
            // A running place (an inline job may hold the last one), then the job starts
            // unless it was abandoned meanwhile.
            let slot = slots.acquire();
            if job
                .state
                .compare_exchange(QUEUED, RUNNING, Ordering::AcqRel, Ordering::Acquire)
                .is_err()
            {
                return;
            }
            job.queued.dec();
            in_flight.inc();
            let deliver = if job_ctx.is_cancelled() {
                body(Err(ServerError::Engine(
                    crate::engine::EngineError::Cancelled,
                )))
            } else {
                // The engine's long loops watch the job's flag (deadline, client gone).
                crate::engine::cancel::with_flag(job_ctx.cancel.clone(), || body(Ok(&job_ctx)))
            };
            in_flight.dec();
            job.release_permit();
            drop(slot);
            deliver();
        });
        inner
            .tx
            .send(task)
            .map_err(|_| ServerError::Internal("solve pool stopped".into()))?;
        Ok((st, ctx))
    }

    /// Runs `f` on the pool and waits for its result. Sheds at once when the queue is full;
    /// `DeadlineExceeded` at `deadline`; dropping the returned future (the client left) raises
    /// the job's cancellation flag (and skips it if it has not started).
    pub async fn run<T, F>(&self, deadline: Deadline, f: F) -> Result<T, ServerError>
    where
        F: FnOnce(&JobCtx) -> Result<T, ServerError> + Send + 'static,
        T: Send + 'static,
    {
        let inner = &self.inner;
        if let Some(watchdog) = inner.watchdog.as_ref().filter(|_| multi_thread_runtime()) {
            if let Some(slot) = inner.slots.try_acquire(|| inner.queued.get() == 0) {
                return self.run_inline(deadline, f, slot, watchdog);
            }
        }
        let (tx, rx) = oneshot::channel::<Result<T, ServerError>>();
        let (st, _) = self.submit(deadline, move |ctx| {
            let r = match ctx {
                Ok(ctx) => std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(ctx)))
                    .unwrap_or_else(|p| {
                        Err(ServerError::Internal(format!(
                            "solve worker panicked: {}",
                            panic_message(p.as_ref())
                        )))
                    }),
                Err(e) => Err(e),
            };
            move || {
                let _ = tx.send(r);
            }
        })?;
        let _waiting = Waiting(st);
        match tokio::time::timeout_at(tokio::time::Instant::from_std(deadline.at()), rx).await {
            Ok(Ok(r)) => r.map_err(|e| settle(e, deadline)),
            Ok(Err(_)) => Err(ServerError::Internal("solve worker stopped".into())),
            Err(_) => Err(ServerError::DeadlineExceeded(deadline.budget_ms())),
        }
    }

    /// Runs `f` on this thread, holding `slot` (see the module docs).
    fn run_inline<T, F>(
        &self,
        deadline: Deadline,
        f: F,
        slot: inline::Slot<'_>,
        watchdog: &Watchdog,
    ) -> Result<T, ServerError>
    where
        F: FnOnce(&JobCtx) -> Result<T, ServerError>,
    {
        let inner = &self.inner;
        let Ok(permit) = inner.admission.try_acquire() else {
            return Err(ServerError::Overloaded {
                workers: inner.workers,
                queued: inner.queue_depth,
            });
        };
        let ctx = JobCtx {
            cancel: Arc::new(AtomicBool::new(false)),
            deadline: deadline.at(),
        };
        let watched = watchdog.watch(deadline.at(), ctx.cancel.clone());
        inner.in_flight.inc();
        let r = crate::engine::cancel::with_flag(ctx.cancel.clone(), || {
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(&ctx))).unwrap_or_else(|p| {
                Err(ServerError::Internal(format!(
                    "solve worker panicked: {}",
                    panic_message(p.as_ref())
                )))
            })
        });
        inner.in_flight.dec();
        drop(watched);
        drop(permit);
        drop(slot);
        match r {
            Ok(_) if Instant::now() >= deadline.at() => {
                Err(ServerError::DeadlineExceeded(deadline.budget_ms()))
            }
            r => r.map_err(|e| settle(e, deadline)),
        }
    }

    /// Starts `f` on the pool and returns the stream of what it emits (at most `buffer` items
    /// ahead of the client). Sheds at once when the queue is full. The stream ends after the
    /// job returns; if the job fails or the deadline passes, its last item is the error.
    /// Dropping the stream (the client disconnected) raises the job's flag and makes every
    /// further [`Emitter::send`] return `false`.
    pub fn stream<T, F>(
        &self,
        deadline: Deadline,
        buffer: usize,
        f: F,
    ) -> Result<JobStream<T>, ServerError>
    where
        F: FnOnce(&JobCtx, &Emitter<T>) -> Result<(), ServerError> + Send + 'static,
        T: Send + 'static,
    {
        let (tx, rx) = mpsc::channel(buffer.max(1));
        // The runtime's timer bounds the worker's waits for a client that stops reading.
        let rt = tokio::runtime::Handle::try_current().ok();
        let due = deadline.at();
        let undelivered: Arc<Mutex<Option<ServerError>>> = Arc::default();
        let slot = undelivered.clone();
        let (st, _) = self.submit(deadline, move |ctx| {
            let r = match ctx {
                Ok(ctx) => {
                    let out = Emitter {
                        tx: tx.clone(),
                        cancel: ctx.cancel.clone(),
                        deadline: due,
                        rt: rt.clone(),
                    };
                    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(ctx, &out)))
                        .unwrap_or_else(|p| {
                            Err(ServerError::Internal(format!(
                                "solve worker panicked: {}",
                                panic_message(p.as_ref())
                            )))
                        })
                }
                Err(e) => Err(e),
            };
            move || {
                // The error must be the stream's last item even when the channel is full (a
                // client reading slowly, the deadline passed): then it waits in `slot`, which
                // the stream yields once the items ahead of it are read (it is written before
                // `tx` drops, so before the stream can see the channel closed). No waiting
                // here: a client that stopped reading must not hold the worker. A client that
                // has gone reads nothing.
                if let Err(e) = r {
                    if let Err(mpsc::error::TrySendError::Full(Err(e))) = tx.try_send(Err(e)) {
                        *slot.lock().unwrap_or_else(|p| p.into_inner()) = Some(e);
                    }
                }
            }
        })?;
        Ok(JobStream {
            rx,
            waiting: Waiting(st),
            deadline: Box::pin(tokio::time::sleep_until(tokio::time::Instant::from_std(
                deadline.at(),
            ))),
            budget_ms: deadline.budget_ms(),
            due: deadline.at(),
            undelivered,
            done: false,
            head: None,
            last: None,
        })
    }
}

/// Whether this thread is in a multi-thread tokio runtime (whose other threads take over the
/// tasks of one that runs an inline job).
fn multi_thread_runtime() -> bool {
    tokio::runtime::Handle::try_current()
        .is_ok_and(|h| h.runtime_flavor() == tokio::runtime::RuntimeFlavor::MultiThread)
}

/// Sends `item` from a worker thread, waiting for room in the channel at most until
/// `deadline` (with the runtime's timer; without a runtime, as long as it takes). `false` when
/// the receiver is gone or the deadline passed with the channel still full.
fn send_until<T>(
    tx: &mpsc::Sender<T>,
    item: T,
    deadline: Instant,
    rt: Option<&tokio::runtime::Handle>,
) -> bool {
    match rt {
        Some(rt) => rt.block_on(async {
            let at = tokio::time::Instant::from_std(deadline);
            matches!(tokio::time::timeout_at(at, tx.send(item)).await, Ok(Ok(())))
        }),
        None => tx.blocking_send(item).is_ok(),
    }
}

/// The sending side of a streaming job (used on its worker thread).
#[derive(Debug)]
pub struct Emitter<T> {
    tx: mpsc::Sender<Result<T, ServerError>>,
    cancel: Arc<AtomicBool>,
    deadline: Instant,
    rt: Option<tokio::runtime::Handle>,
}

impl<T> Emitter<T> {
    /// Sends one item, waiting while the client is slow (back-pressure), but not past the
    /// deadline (a client that stops reading does not hold the worker beyond it). Returns
    /// `false` when the client has gone or the deadline passed (the flag is then raised): stop
    /// the work.
    pub fn send(&self, item: T) -> bool {
        if self.cancel.load(Ordering::Relaxed) {
            return false;
        }
        if send_until(&self.tx, Ok(item), self.deadline, self.rt.as_ref()) {
            true
        } else {
            self.cancel.store(true, Ordering::Relaxed);
            false
        }
    }
}

/// What a streaming job emits, as a [`futures_core::Stream`] of `Result<T, ServerError>`; at
/// the deadline it yields `DeadlineExceeded` and ends. Dropping it cancels the job.
pub struct JobStream<T> {
    rx: mpsc::Receiver<Result<T, ServerError>>,
    waiting: Waiting,
    deadline: Pin<Box<tokio::time::Sleep>>,
    budget_ms: u64,
    /// The deadline's instant (the timer above only knows it has passed once it was polled).
    due: Instant,
    /// The job's error when the channel was full as it ended: the last item.
    undelivered: Arc<Mutex<Option<ServerError>>>,
    done: bool,
    /// The first item, taken by [`JobStream::started`] and yielded first.
    head: Option<T>,
    /// Which item ends the stream ([`JobStream::ends_with`]): nothing is yielded after it.
    last: Option<fn(&T) -> bool>,
}

// Nothing is pinned in place (the item is only moved in and out of `head`).
impl<T> Unpin for JobStream<T> {}

impl<T> JobStream<T> {
    /// The stream ends with the first item for which `last` holds (a sweep's summary): it was
    /// the job's answer, so neither the deadline passing nor anything else is reported after
    /// it. (Without this, a summary read just before the deadline, while the worker was still
    /// returning, was followed by a deadline error line.)
    pub fn ends_with(mut self, last: fn(&T) -> bool) -> Self {
        self.last = Some(last);
        self
    }

    /// Marks the stream done when `item` is its last.
    fn mark(&mut self, item: T) -> T {
        if self.last.is_some_and(|f| f(&item)) {
            self.done = true;
        }
        item
    }

    /// Waits for the first item. A failure before it (a check on the worker, the deadline,
    /// cancellation) is returned as the error, so the transport can still answer with a plain
    /// status (REST 400 / 504 instead of a 200 stream whose only line is an error); otherwise
    /// the stream, which yields that item first.
    pub async fn started(mut self) -> Result<JobStream<T>, ServerError> {
        match std::future::poll_fn(|cx| futures_core::Stream::poll_next(Pin::new(&mut self), cx))
            .await
        {
            Some(Ok(item)) => {
                self.head = Some(item);
                Ok(self)
            }
            Some(Err(e)) => Err(e),
            None => Ok(self),
        }
    }
}

impl<T> std::fmt::Debug for JobStream<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("JobStream")
            .field("done", &self.done)
            .finish_non_exhaustive()
    }
}

impl<T> JobStream<T> {
    /// A job stopped on its flag after the deadline reports the deadline.
    fn settle(&self, e: ServerError) -> ServerError {
        match e {
            ServerError::Engine(EngineError::Cancelled) if Instant::now() >= self.due => {
                ServerError::DeadlineExceeded(self.budget_ms)
            }
            e => e,
        }
    }
}

impl<T> futures_core::Stream for JobStream<T> {
    type Item = Result<T, ServerError>;

    fn poll_next(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<Option<Self::Item>> {
        if let Some(item) = self.head.take() {
            return Poll::Ready(Some(Ok(item)));
        }
        if self.done {
            return Poll::Ready(None);
        }
        match self.rx.poll_recv(cx) {
            Poll::Ready(Some(Ok(item))) => return Poll::Ready(Some(Ok(self.mark(item)))),
            Poll::Ready(Some(Err(e))) => {
                self.done = true;
                return Poll::Ready(Some(Err(self.settle(e))));
            }
            Poll::Ready(None) => {
                self.done = true;
                let last = self
                    .undelivered
                    .lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .take();
                return Poll::Ready(last.map(|e| Err(self.settle(e))));
            }
            Poll::Pending => {}
        }
        if self.deadline.as_mut().poll(cx).is_ready() {
            self.done = true;
            self.waiting.0.abandon();
            return Poll::Ready(Some(Err(ServerError::DeadlineExceeded(self.budget_ms))));
        }
        Poll::Pending
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use futures_core::Stream;
    use std::sync::atomic::AtomicUsize;

    fn pool(workers: usize, queue: usize) -> Pool {
        let g = || IntGauge::new("g", "g").unwrap();
        Pool::new(workers, queue, g(), g()).unwrap()
    }

    async fn next<T>(s: &mut JobStream<T>) -> Option<Result<T, ServerError>> {
        std::future::poll_fn(|cx| Pin::new(&mut *s).poll_next(cx)).await
    }

    #[tokio::test]
    async fn run_returns_the_result_and_sheds_when_full() {
        let p = pool(1, 0);
        let far = Deadline::after(Duration::from_secs(10));
        let slow = {
            let p = p.clone();
            tokio::spawn(async move {
                p.run(far, |_| {
                    std::thread::sleep(Duration::from_millis(300));
                    Ok(7)
                })
                .await
            })
        };
        tokio::time::sleep(Duration::from_millis(50)).await;
        let shed = p.run(far, |_| Ok(1)).await;
        assert!(
            matches!(shed, Err(ServerError::Overloaded { .. })),
            "{shed:?}"
        );
        assert_eq!(slow.await.unwrap(), Ok(7));
        assert_eq!(p.run(far, |_| Ok(2)).await, Ok(2));
    }

    #[tokio::test]
    async fn a_queued_job_whose_caller_left_frees_its_place() {
        let p = pool(1, 1);
        let far = Deadline::after(Duration::from_secs(10));
        let ran = Arc::new(AtomicBool::new(false));
        let busy = {
            let p = p.clone();
            tokio::spawn(async move {
                p.run(far, |_| {
                    std::thread::sleep(Duration::from_millis(200));
                    Ok(())
                })
                .await
            })
        };
        tokio::time::sleep(Duration::from_millis(30)).await;
        let queued = {
            let (p, ran) = (p.clone(), ran.clone());
            tokio::spawn(async move {
                p.run(far, move |_| {
                    ran.store(true, Ordering::SeqCst);
                    Ok(())
                })
                .await
            })
        };
        tokio::time::sleep(Duration::from_millis(30)).await;
        queued.abort();
        let _ = queued.await;
        // Its place is free at once: this one is admitted (queued), not shed.
        let again = p.run(far, |_| Ok(5)).await;
        assert_eq!(again, Ok(5));
        assert!(busy.await.unwrap().is_ok());
        assert!(!ran.load(Ordering::SeqCst), "the abandoned job ran");
    }

    #[tokio::test]
    async fn a_panicking_job_is_an_internal_error_and_the_worker_survives() {
        let p = pool(1, 0);
        let far = Deadline::after(Duration::from_secs(10));
        let r: Result<(), _> = p.run(far, |_| panic!("boom")).await;
        assert!(
            matches!(r, Err(ServerError::Internal(ref m)) if m.contains("boom")),
            "{r:?}"
        );
        assert_eq!(p.run(far, |_| Ok(1)).await, Ok(1));
    }

    #[tokio::test]
    async fn deadline_raises_the_flag() {
        let p = pool(1, 1);
        let seen = Arc::new(AtomicBool::new(false));
        let s2 = seen.clone();
        let r = p
            .run(Deadline::after(Duration::from_millis(20)), move |ctx| {
                // Only the flag (not the clock): the waiting side must raise it.
                let flag = ctx.cancel_flag();
                while !flag.load(Ordering::Relaxed) {
                    std::thread::sleep(Duration::from_millis(1));
                }
                s2.store(true, Ordering::SeqCst);
                Ok(())
            })
            .await;
        assert!(matches!(r, Err(ServerError::DeadlineExceeded(_))), "{r:?}");
        tokio::time::sleep(Duration::from_millis(50)).await;
        assert!(seen.load(Ordering::SeqCst));
    }

    #[tokio::test]
    async fn dropping_a_stream_stops_the_job_within_one_item() {
        let p = pool(1, 0);
        let sent = Arc::new(AtomicUsize::new(0));
        let s2 = sent.clone();
        let mut s = p
            .stream(
                Deadline::after(Duration::from_secs(10)),
                1,
                move |_, out| {
                    for i in 0..1000 {
                        if !out.send(i) {
                            return Ok(());
                        }
                        s2.fetch_add(1, Ordering::SeqCst);
                        std::thread::sleep(Duration::from_millis(2));
                    }
                    Ok(())
                },
            )
            .unwrap();
        assert_eq!(next(&mut s).await.unwrap().unwrap(), 0);
        assert_eq!(next(&mut s).await.unwrap().unwrap(), 1);
        drop(s);
        tokio::time::sleep(Duration::from_millis(100)).await;
        let n = sent.load(Ordering::SeqCst);
        assert!(n <= 4, "job went on after the client left: {n} items");
        // The worker is free again.
        assert_eq!(
            p.run(Deadline::after(Duration::from_secs(1)), |_| Ok(3))
                .await,
            Ok(3)
        );
    }

    #[tokio::test]
    async fn started_returns_an_early_failure_and_keeps_the_first_item() {
        let p = pool(1, 0);
        let far = Deadline::after(Duration::from_secs(10));
        let early = p
            .stream(far, 2, |_, _out: &Emitter<i32>| {
                Err(ServerError::Internal("before".into()))
            })
            .unwrap()
            .started()
            .await;
        assert!(matches!(early, Err(ServerError::Internal(_))), "{early:?}");
        let mut s = p
            .stream(far, 2, |_, out| {
                out.send(1);
                out.send(2);
                Ok(())
            })
            .unwrap()
            .started()
            .await
            .unwrap();
        assert_eq!(next(&mut s).await.unwrap().unwrap(), 1);
        assert_eq!(next(&mut s).await.unwrap().unwrap(), 2);
        assert!(next(&mut s).await.is_none());
    }

    #[tokio::test]
    async fn a_client_that_stops_reading_holds_the_worker_only_until_the_deadline() {
        let p = pool(1, 0);
        let sent = Arc::new(AtomicUsize::new(0));
        let s2 = sent.clone();
        let s = p
            .stream(
                Deadline::after(Duration::from_millis(100)),
                1,
                move |_, out| {
                    while out.send(0u8) {
                        s2.fetch_add(1, Ordering::SeqCst);
                    }
                    Ok(())
                },
            )
            .unwrap();
        // Never polled: the channel fills at once, then the job waits, until the deadline.
        tokio::time::sleep(Duration::from_millis(300)).await;
        assert!(sent.load(Ordering::SeqCst) <= 2);
        // The worker is free again although the stream is still held.
        assert_eq!(
            p.run(Deadline::after(Duration::from_secs(1)), |_| Ok(3))
                .await,
            Ok(3)
        );
        drop(s);
    }

    /// Regression (schemathesis, a sweep with `timeout_ms: 1`): the job stopped on a full
    /// channel at its deadline and its final error, sent at once, was dropped, so the stream
    /// ended after its points with neither summary nor error.
    #[tokio::test]
    async fn the_final_error_follows_the_items_a_slow_client_has_yet_to_read() {
        let p = pool(1, 0);
        let mut s = p
            .stream(Deadline::after(Duration::from_millis(50)), 2, |_, out| {
                let mut n = 0u8;
                while out.send(n) {
                    n += 1;
                }
                Err(ServerError::DeadlineExceeded(50))
            })
            .unwrap();
        // Not read until well past the deadline: the channel is full when the job ends.
        tokio::time::sleep(Duration::from_millis(200)).await;
        let mut items = 0;
        let last = loop {
            match next(&mut s).await {
                Some(Ok(_)) => items += 1,
                other => break other,
            }
        };
        assert_eq!(items, 2);
        assert_eq!(last, Some(Err(ServerError::DeadlineExceeded(50))));
        assert!(next(&mut s).await.is_none());
    }

    #[tokio::test]
    async fn a_stream_job_failing_with_the_channel_full_still_ends_with_its_error() {
        // The job fills the channel, the deadline passes, it returns its error: the stream,
        // read only then, yields the item and then the error (it used to end without it, so a
        // sweep past its deadline could end with neither summary nor error line).
        let p = pool(1, 0);
        let mut s = p
            .stream(Deadline::after(Duration::from_millis(30)), 1, |_, out| {
                out.send(1);
                std::thread::sleep(Duration::from_millis(60));
                Err(ServerError::DeadlineExceeded(30))
            })
            .unwrap();
        std::thread::sleep(Duration::from_millis(150));
        assert_eq!(next(&mut s).await.unwrap().unwrap(), 1);
        let last = next(&mut s).await;
        assert!(
            matches!(last, Some(Err(ServerError::DeadlineExceeded(30)))),
            "{last:?}"
        );
        assert!(next(&mut s).await.is_none());
    }

    #[tokio::test]
    async fn nothing_follows_the_last_item_even_past_the_deadline() {
        // The job sends its last item (a sweep's summary) and is still returning when the
        // deadline passes: the stream ends with that item (it yielded a deadline error after
        // it, a line schemathesis found after a sweep's summary).
        let p = pool(1, 0);
        let mut s = p
            .stream(Deadline::after(Duration::from_millis(30)), 4, |_, out| {
                out.send(1);
                out.send(-1);
                std::thread::sleep(Duration::from_millis(100));
                Ok(())
            })
            .unwrap()
            .ends_with(|v: &i32| *v < 0);
        assert_eq!(next(&mut s).await.unwrap().unwrap(), 1);
        assert_eq!(next(&mut s).await.unwrap().unwrap(), -1);
        tokio::time::sleep(Duration::from_millis(50)).await;
        let after = next(&mut s).await;
        assert!(after.is_none(), "{after:?}");
    }

    #[tokio::test]
    async fn a_stream_job_that_starts_after_its_deadline_reports_the_deadline() {
        // Queued behind a busy worker past its deadline, never polled meanwhile (so its timer
        // never fired): the job is skipped with `Cancelled`, which the stream must report as
        // the deadline (it reported `Cancelled`, a REST 499).
        let p = pool(1, 1);
        let busy = {
            let p = p.clone();
            tokio::spawn(async move {
                p.run(Deadline::after(Duration::from_secs(10)), |_| {
                    std::thread::sleep(Duration::from_millis(100));
                    Ok(())
                })
                .await
            })
        };
        tokio::time::sleep(Duration::from_millis(20)).await;
        let s = p
            .stream(Deadline::after(Duration::from_millis(10)), 1, |_, out| {
                out.send(1);
                Ok(())
            })
            .unwrap();
        std::thread::sleep(Duration::from_millis(200));
        let r = s.started().await;
        assert!(matches!(r, Err(ServerError::DeadlineExceeded(10))), "{r:?}");
        assert!(busy.await.unwrap().is_ok());
    }

    fn inline_pool(workers: usize, queue: usize) -> Pool {
        let g = || IntGauge::new("g", "g").unwrap();
        Pool::with_inline(workers, queue, true, g(), g()).unwrap()
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn an_inline_job_runs_on_the_callers_thread_and_a_pool_job_does_not() {
        let far = Deadline::after(Duration::from_secs(10));
        for (p, inline) in [(inline_pool(1, 0), true), (pool(1, 0), false)] {
            let here = std::thread::current().id();
            let there = p.run(far, |_| Ok(std::thread::current().id())).await;
            assert_eq!(there.unwrap() == here, inline);
        }
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn an_inline_jobs_flag_is_raised_at_its_deadline() {
        let p = inline_pool(1, 0);
        let t0 = Instant::now();
        let r: Result<(), _> = p
            .run(Deadline::after(Duration::from_millis(20)), |ctx| {
                // Only the flag: the watchdog must raise it (no runtime timer runs this job).
                let flag = ctx.cancel_flag();
                while !flag.load(Ordering::Relaxed) {
                    std::thread::sleep(Duration::from_millis(1));
                }
                Err(ServerError::Engine(EngineError::Cancelled))
            })
            .await;
        assert!(matches!(r, Err(ServerError::DeadlineExceeded(20))), "{r:?}");
        // 20 ms plus the watchdog's wake-up; 1 s is far beyond any scheduling delay here.
        assert!(t0.elapsed() < Duration::from_secs(1), "{:?}", t0.elapsed());
        // The next one runs (its place was given back).
        assert_eq!(
            p.run(Deadline::after(Duration::from_secs(1)), |_| Ok(4))
                .await,
            Ok(4)
        );
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn inline_and_pool_jobs_share_the_bound_and_the_queue() {
        // One place, one queue place: a job inline, one queued behind it (run by the pool thread
        // once the inline one gave its place back), a third shed; never two running at once.
        let p = inline_pool(1, 1);
        let far = Deadline::after(Duration::from_secs(10));
        let running = Arc::new(AtomicUsize::new(0));
        let most = Arc::new(AtomicUsize::new(0));
        let job = |ms: u64| {
            let (running, most) = (running.clone(), most.clone());
            move |_: &JobCtx| {
                let now = running.fetch_add(1, Ordering::SeqCst) + 1;
                most.fetch_max(now, Ordering::SeqCst);
                std::thread::sleep(Duration::from_millis(ms));
                running.fetch_sub(1, Ordering::SeqCst);
                Ok(std::thread::current().name().map(str::to_owned))
            }
        };
        let first = {
            let (p, job) = (p.clone(), job(200));
            tokio::spawn(async move { p.run(far, job).await })
        };
        tokio::time::sleep(Duration::from_millis(50)).await;
        let second = {
            let (p, job) = (p.clone(), job(10));
            tokio::spawn(async move { p.run(far, job).await })
        };
        tokio::time::sleep(Duration::from_millis(50)).await;
        let shed = p.run(far, job(1)).await;
        assert!(
            matches!(shed, Err(ServerError::Overloaded { .. })),
            "{shed:?}"
        );
        let first = first.await.unwrap().unwrap();
        let second = second.await.unwrap().unwrap();
        assert_ne!(
            first.as_deref(),
            Some("bearing-solve-0"),
            "the first ran inline"
        );
        assert_eq!(
            second.as_deref(),
            Some("bearing-solve-0"),
            "the second was queued"
        );
        assert_eq!(most.load(Ordering::SeqCst), 1);
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn a_panicking_inline_job_is_an_internal_error_and_frees_its_place() {
        let p = inline_pool(1, 0);
        let far = Deadline::after(Duration::from_secs(10));
        let r: Result<(), _> = p.run(far, |_| panic!("inline boom")).await;
        assert!(
            matches!(r, Err(ServerError::Internal(ref m)) if m.contains("inline boom")),
            "{r:?}"
        );
        assert_eq!(p.run(far, |_| Ok(1)).await, Ok(1));
    }

    #[tokio::test]
    async fn a_failing_stream_job_ends_with_its_error() {
        let p = pool(1, 0);
        let mut s = p
            .stream(Deadline::after(Duration::from_secs(10)), 4, |_, out| {
                out.send(1);
                Err(ServerError::Internal("boom".into()))
            })
            .unwrap();
        assert_eq!(next(&mut s).await.unwrap().unwrap(), 1);
        assert!(next(&mut s).await.unwrap().is_err());
        assert!(next(&mut s).await.is_none());
    }
}
