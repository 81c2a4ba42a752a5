//! The resonance peaks of a sweep's passes (MODEL.md §8, E20): a child of [`super`] (the
//! sweep), for its `Cont` and path. Each local maximum of a harmonic's amplitude along the
//! stable path is refined by Brent's method ([`crate::engine::maximise`]) and matched to the
//! linearised estimate it belongs to.

use super::sweep_points::Points;
use super::{
    amplitude, interpolate, Cont, LinearEstimate, Pass, PathPoint, Resonance, ResonanceKind,
};
use crate::engine::hb::NewtonOutcome;
use crate::engine::maximise;
use std::sync::mpsc::Receiver;

/// Local maxima of each harmonic's amplitude along the stable part of the path (per branch),
/// refined by Brent's method in speed between the neighbouring path points (Newton at
/// fixed speed from the path, so the refinement stays on the branch). A maximum at a branch
/// end — the fold before a jump down, or the landing after a jump up — is the peak a run-up or
/// run-down really shows, and is reported there (`at_fold`). Each peak is matched to the
/// nearest linearised resonance `primary_rpm(mode)/m` (E20); only peaks of the harmonic that
/// is resonant there (`h = m`, within 15 % of the estimate: the contact softens it) are kept,
/// which drops the bumps other harmonics show through the coupling.
///
/// The refinements go to `points`' helpers when it has some ([`Points::refine`]) and are
/// collected by [`Found::resonances`]; the peaks, their stability tests and their order are
/// this thread's.
pub(super) fn find_resonances(
    c: &mut Cont<'_>,
    path: &[PathPoint],
    pass: Pass,
    lin: &[LinearEstimate],
    points: &mut Points<'_>,
) -> Found {
    let mut out = Vec::new();
    // Per peak of `out` not at a fold, its index there and what its refinement needs.
    let mut peaks: Vec<(usize, Peak)> = Vec::new();
    let len = path.len();
    let k = c.k;
    if len < 3 {
        return Found::new(out, peaks, points);
    }
    let mut known: Vec<Option<bool>> = path.iter().map(|q| q.stable).collect();
    for d in 0..2 {
        for h in 1..=k.min(4) {
            let amps: Vec<f64> = path.iter().map(|q| amplitude(&q.z, k, d, h)).collect();
            for i in 0..len {
                let q = &path[i];
                if amps[i] < 1e-3 {
                    continue;
                }
                let prev = (i > 0 && path[i - 1].branch == q.branch).then(|| amps[i - 1]);
                let next =
                    (i + 1 < len && path[i + 1].branch == q.branch && !q.fold).then(|| amps[i + 1]);
                // Across a jump only the higher side is a peak: the fold before a jump down,
                // the landing after a jump up.
                let across = |j: usize| amps.get(j).copied().unwrap_or(0.0);
                let (peak, at_fold) = match (prev, next) {
                    (Some(a0), Some(a2)) => (amps[i] > a0 && amps[i] >= a2, false),
                    (Some(a0), None) => (q.fold && amps[i] > a0 && amps[i] > across(i + 1), true),
                    (None, Some(a2)) => (
                        q.branch > 0 && amps[i] > a2 && amps[i] > across(i - 1),
                        true,
                    ),
                    (None, None) => (false, false),
                };
                if !peak {
                    continue;
                }
                let Some((mode, m, lin_rpm)) = nearest_linear(lin, q.p) else {
                    continue;
                };
                if m != h {
                    continue;
                }
                // Only stable path points are peaks (the test is independent of the ones
                // above, so asking it last only saves the monodromies of non-peaks).
                let stable = *known[i].get_or_insert_with(|| c.is_stable(&q.z, q.p));
                if !stable {
                    continue;
                }
                if !at_fold {
                    let at = |j: usize| (path[j].p, path[j].z.clone());
                    peaks.push((
                        out.len(),
                        Peak {
                            q: [at(i - 1), at(i), at(i + 1)],
                            d,
                            h,
                        },
                    ));
                }
                // The path's own maximum: the answer where the refinement fails.
                out.push(Resonance {
                    speed_rpm: q.p,
                    direction: d,
                    harmonic: h,
                    kind: if h == 1 {
                        ResonanceKind::Primary
                    } else {
                        ResonanceKind::Superharmonic
                    },
                    amplitude: amps[i],
                    pass,
                    at_fold,
                    mode,
                    linear_rpm: lin_rpm,
                });
            }
        }
    }
    Found::new(out, peaks, points)
}

/// A pass's resonances as found, each at its path maximum, with their refinements under way
/// ([`find_resonances`]).
pub(super) struct Found {
    out: Vec<Resonance>,
    /// The index in `out` of each refinement's peak.
    at: Vec<usize>,
    refining: Refining,
}

/// Where a pass's refinements run.
enum Refining {
    /// On this thread, when [`Found::resonances`] asks (no helpers).
    Here(Vec<Peak>),
    /// On the helpers (and this thread while it waits): their answers.
    Queued(Vec<Receiver<Option<(f64, f64)>>>),
}

impl Found {
    fn new(out: Vec<Resonance>, peaks: Vec<(usize, Peak)>, points: &mut Points<'_>) -> Found {
        let (at, peaks): (Vec<usize>, Vec<Peak>) = peaks.into_iter().unzip();
        let refining = match points.refine(peaks) {
            Ok(replies) => Refining::Queued(replies),
            Err(peaks) => Refining::Here(peaks),
        };
        Found { out, at, refining }
    }

    /// The resonances, refined where the refinement converged, by speed.
    pub(super) fn resonances(self, c: &mut Cont<'_>, points: &mut Points<'_>) -> Vec<Resonance> {
        let Found {
            mut out,
            at,
            refining,
        } = self;
        let k = c.k;
        let refined: Vec<Option<(f64, f64)>> = match refining {
            Refining::Here(peaks) => peaks
                .iter()
                .map(|peak| peak.refine(k, &mut |p, z0| c.fixed(p, z0)))
                .collect(),
            Refining::Queued(replies) => replies
                .iter()
                .map(|rx| points.solved(rx, true).flatten())
                .collect(),
        };
        for (i, r) in at.into_iter().zip(refined) {
            if let Some((sp, amp)) = r {
                out[i].speed_rpm = sp;
                out[i].amplitude = amp;
            }
        }
        out.sort_by(|a, b| a.speed_rpm.total_cmp(&b.speed_rpm));
        out
    }
}

/// The linearised resonance `(mode, order m, speed)` nearest to `p` (within 15 %).
fn nearest_linear(lin: &[LinearEstimate], p: f64) -> Option<(usize, usize, f64)> {
    let mut best: Option<(usize, usize, f64, f64)> = None;
    for l in lin {
        for m in 1..=4usize {
            let r = l.primary_rpm / m as f64;
            let dist = (p - r).abs() / r;
            if best.is_none_or(|b| dist < b.3) {
                best = Some((l.direction, m, r, dist));
            }
        }
    }
    best.filter(|b| b.3 <= 0.15).map(|b| (b.0, b.1, b.2))
}

/// A peak of a harmonic's amplitude along the path, to refine: its path points before, at and
/// after it (speed, orbit), the direction `d` and the harmonic `h`.
pub(super) struct Peak {
    q: [(f64, Vec<f64>); 3],
    d: usize,
    h: usize,
}

impl Peak {
    /// The peak's speed and amplitude to within [`PEAK_TOLERANCE_RPM`], by Brent's method
    /// between the neighbouring path points, each probe Newton at fixed speed by `fixed`
    /// (speed, start) on the sweep's HB problem of `k` harmonics; `None` when a probe does not
    /// converge.
    pub(super) fn refine(
        &self,
        k: usize,
        fixed: &mut dyn FnMut(f64, &[f64]) -> NewtonOutcome,
    ) -> Option<(f64, f64)> {
        let (d, h) = (self.d, self.h);
        let [(p0, z0), (p1, z1), (p2, z2)] = &self.q;
        let (p0, p1, p2) = (*p0, *p1, *p2);
        let (lo, hi) = (p0.min(p2), p0.max(p2));
        // Each probe's Newton starts from the path interpolated there, shifted by the last
        // probe's own correction to it where that probe is nearer than the middle point.
        let path_at = |p: f64| {
            if (p - p1) * (p2 - p1) >= 0.0 {
                interpolate(z1, p1, z2, p2, p)
            } else {
                interpolate(z0, p0, z1, p1, p)
            }
        };
        // The last probe: its speed and its correction to the interpolated path.
        let mut near: Option<(f64, Vec<f64>)> = None;
        let eval = |p: f64| -> Option<f64> {
            let base = path_at(p);
            let mut guess = base.clone();
            if let Some((_, dz)) = near
                .as_ref()
                .filter(|(pn, _)| (pn - p).abs() <= (p1 - p).abs())
            {
                guess.iter_mut().zip(dz).for_each(|(g, d)| *g += d);
            }
            let o = fixed(p, &guess);
            if !o.converged() {
                return None;
            }
            near = Some((p, o.z.iter().zip(&base).map(|(a, b)| a - b).collect()));
            Some(amplitude(&o.z, k, d, h))
        };
        // Brent from the path's own maximum, to within PEAK_TOLERANCE_RPM of the peak (its
        // stop leaves the maximiser within 2·tol of the answer, so tol is half the bound; the
        // golden section it replaces stopped at a 0.05 rpm bracket and took its middle: the
        // same bound, in ~half the probes).
        maximise::brent_max(lo, hi, p1, 0.5 * PEAK_TOLERANCE_RPM, eval)
    }
}

/// A refined peak speed is within this of the amplitude's maximum on the branch [rpm].
const PEAK_TOLERANCE_RPM: f64 = 0.025;
