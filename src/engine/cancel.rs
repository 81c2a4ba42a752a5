//! Cooperative cancellation of the engine's long loops.
//!
//! A caller that runs engine work on a thread of its own (the server's solve pool) installs its
//! job's flag with [`with_flag`] for the duration of the work; the innermost loops that can run
//! long — each Newton iteration ([`crate::engine::hb::Hb::newton`]) and every 256 steps of the
//! Dormand–Prince integrator ([`crate::engine::rk`]) — ask [`requested`] and stop early when it
//! is raised, and the top-level operations ([`crate::engine::solve::solve`],
//! [`crate::engine::sweep::sweep`], the time series) then return [`EngineError::Cancelled`]
//! instead of a result. So a request's deadline bounds the work it causes, not only the wait of
//! its client. The flag is per thread (scoped, restored on return), which keeps the numerical
//! signatures free of it; without a flag installed (the CLI, the tests) nothing is ever
//! cancelled.

use super::error::{EngineError, Result};
use std::cell::RefCell;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

thread_local! {
    static FLAG: RefCell<Option<Arc<AtomicBool>>> = const { RefCell::new(None) };
}

/// Restores the previous flag when the scope ends (also on unwind).
struct Restore(Option<Arc<AtomicBool>>);

impl Drop for Restore {
    fn drop(&mut self) {
        let prev = self.0.take();
        FLAG.with(|f| *f.borrow_mut() = prev);
    }
}

/// Runs `f` with `flag` as this thread's cancellation flag.
pub fn with_flag<R>(flag: Arc<AtomicBool>, f: impl FnOnce() -> R) -> R {
    let prev = FLAG.with(|c| c.borrow_mut().replace(flag));
    let _restore = Restore(prev);
    f()
}

/// This thread's flag, if one is installed: a helper thread that does part of this thread's
/// work installs it too ([`with_flag`]), so the same request's flag stops it.
pub fn current() -> Option<Arc<AtomicBool>> {
    FLAG.with(|f| f.borrow().clone())
}

/// Whether this thread's flag is raised (never, without one).
pub fn requested() -> bool {
    FLAG.with(|f| {
        f.borrow()
            .as_ref()
            .is_some_and(|a| a.load(Ordering::Relaxed))
    })
}

/// `Err(Cancelled)` when this thread's flag is raised.
pub fn check() -> Result<()> {
    if requested() {
        Err(EngineError::Cancelled)
    } else {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_flag_is_scoped_and_restored() {
        assert!(!requested());
        let outer = Arc::new(AtomicBool::new(false));
        let inner = Arc::new(AtomicBool::new(true));
        with_flag(outer.clone(), || {
            assert!(!requested());
            with_flag(inner, || assert_eq!(check(), Err(EngineError::Cancelled)));
            assert!(!requested());
            outer.store(true, Ordering::Relaxed);
            assert!(requested());
        });
        assert!(!requested());
    }

    #[test]
    fn a_raised_flag_stops_a_long_integration() {
        use crate::engine::model::{Model, Nondim};
        use crate::engine::solve::{self, Method, SolveSpec};
        // Brute-force RK at 10 rpm without damping runs for many minutes uncancelled (the
        // transient never decays); with the flag raised it must stop at once.
        let mut model = Model::default();
        model.rotor.damping_n_s_per_m = 0.0;
        let mut spec = SolveSpec::new(model.clone(), 10.0);
        spec.method = Method::Rk;
        let flag = Arc::new(AtomicBool::new(true));
        let r = with_flag(flag, || solve::solve(&spec, None));
        assert_eq!(r.unwrap_err(), EngineError::Cancelled);
        let nd = Nondim::new(&model, 10.0);
        let flag = Arc::new(AtomicBool::new(true));
        let out = with_flag(flag, || {
            crate::engine::rk::simulate(&nd, [0.0; 4], 0, 1.0, 1000.0, Default::default())
        });
        assert!(out.is_none());
    }
}
