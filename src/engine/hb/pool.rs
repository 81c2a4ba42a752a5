//! The sample buffers of the HB-AFT problem ([`Hb`]), kept per thread between problems.

use super::{Hb, C64};
use crate::engine::contact::Samples;
use std::cell::RefCell;

/// The sample buffers of an [`Hb`]. A dropped `Hb` leaves them to its thread
/// ([`take_buffers`]): the next problem with the same `N` (a solve's coarse grid, the next
/// solve of a server worker, a homotopy step) reuses them instead of allocating and zeroing
/// ~90 kB at N = 1024. Every reader of a buffer follows a write of it in the same `Hb`
/// (`fresh` and `evaluated` start cleared), so stale contents are never seen.
pub(super) struct Buffers {
    pub(super) buf: Vec<C64>,
    pub(super) buf2: Vec<C64>,
    pub(super) scratch: Vec<C64>,
    pub(super) x: Vec<f64>,
    pub(super) y: Vec<f64>,
    pub(super) out: Samples,
}

/// Buffer sets kept per thread (a few sizes: a solve's fine, coarse and static grids).
const POOL_SETS: usize = 8;

thread_local! {
    static POOL: RefCell<Vec<Buffers>> = const { RefCell::new(Vec::new()) };
}

/// Buffers for `n` samples: a kept set of that size, or new ones.
pub(super) fn take_buffers(n: usize, scratch_len: usize) -> Buffers {
    let kept = POOL
        .try_with(|p| {
            let mut p = p.try_borrow_mut().ok()?;
            let i = p
                .iter()
                .position(|b| b.buf.len() == n && b.scratch.len() == scratch_len)?;
            Some(p.swap_remove(i))
        })
        .ok()
        .flatten();
    kept.unwrap_or_else(|| Buffers {
        buf: vec![C64::default(); n],
        buf2: vec![C64::default(); n],
        scratch: vec![C64::default(); scratch_len],
        x: vec![0.0; n],
        y: vec![0.0; n],
        out: Samples::new(n),
    })
}

impl Drop for Hb {
    /// Leaves the buffers to the thread for the next `Hb` ([`Buffers`]).
    fn drop(&mut self) {
        let b = Buffers {
            buf: std::mem::take(&mut self.buf),
            buf2: std::mem::take(&mut self.buf2),
            scratch: std::mem::take(&mut self.scratch),
            x: std::mem::take(&mut self.x),
            y: std::mem::take(&mut self.y),
            out: std::mem::take(&mut self.out),
        };
        let _ = POOL.try_with(|p| {
            if let Ok(mut p) = p.try_borrow_mut() {
                if p.len() < POOL_SETS {
                    p.push(b);
                }
            }
        });
    }
}
