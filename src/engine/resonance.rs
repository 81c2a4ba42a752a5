//! The resonance peaks of a sweep's passes (MODEL.md §8, E20): a child of [`super`] (the
//! sweep), for its `Cont` and path. Each local maximum of a harmonic's amplitude along the
//! stable path is refined by Brent's method ([`crate::engine::maximise`]) and matched to the
//! linearised estimate it belongs to.

use super::{
    amplitude, interpolate, Cont, LinearEstimate, Pass, PathPoint, Resonance, ResonanceKind,
};
use crate::engine::maximise;

/// Local maxima of each harmonic's amplitude along the stable part of the path (per branch),
/// refined by Brent's method in speed between the neighbouring path points (Newton at
/// fixed speed from the path, so the refinement stays on the branch). A maximum at a branch
/// end — the fold before a jump down, or the landing after a jump up — is the peak a run-up or
/// run-down really shows, and is reported there (`at_fold`). Each peak is matched to the
/// nearest linearised resonance `primary_rpm(mode)/m` (E20); only peaks of the harmonic that
/// is resonant there (`h = m`, within 15 % of the estimate: the contact softens it) are kept,
/// which drops the bumps other harmonics show through the coupling.
pub(super) fn find_resonances(
    c: &mut Cont<'_>,
    path: &[PathPoint],
    pass: Pass,
    lin: &[LinearEstimate],
) -> Vec<Resonance> {
    let k = c.k;
    let mut out = Vec::new();
    let len = path.len();
    if len < 3 {
        return out;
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
                let (sp, amp) = if at_fold {
                    (q.p, amps[i])
                } else {
                    refine_peak(c, &path[i - 1], q, &path[i + 1], d, h).unwrap_or((q.p, amps[i]))
                };
                out.push(Resonance {
                    speed_rpm: sp,
                    direction: d,
                    harmonic: h,
                    kind: if h == 1 {
                        ResonanceKind::Primary
                    } else {
                        ResonanceKind::Superharmonic
                    },
                    amplitude: amp,
                    pass,
                    at_fold,
                    mode,
                    linear_rpm: lin_rpm,
                });
            }
        }
    }
    out.sort_by(|a, b| a.speed_rpm.total_cmp(&b.speed_rpm));
    out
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

fn refine_peak(
    c: &mut Cont<'_>,
    q0: &PathPoint,
    q1: &PathPoint,
    q2: &PathPoint,
    d: usize,
    h: usize,
) -> Option<(f64, f64)> {
    let k = c.k;
    let (lo, hi) = (q0.p.min(q2.p), q0.p.max(q2.p));
    // Each probe's Newton starts from the path interpolated there, shifted by the last
    // probe's own correction to it where that probe is nearer than the middle point.
    let path_at = |p: f64| {
        if (p - q1.p) * (q2.p - q1.p) >= 0.0 {
            interpolate(&q1.z, q1.p, &q2.z, q2.p, p)
        } else {
            interpolate(&q0.z, q0.p, &q1.z, q1.p, p)
        }
    };
    // The last probe: its speed and its correction to the interpolated path.
    let mut near: Option<(f64, Vec<f64>)> = None;
    let mut eval = |c: &mut Cont<'_>, p: f64| -> Option<f64> {
        let base = path_at(p);
        let mut guess = base.clone();
        if let Some((_, dz)) = near
            .as_ref()
            .filter(|(pn, _)| (pn - p).abs() <= (q1.p - p).abs())
        {
            guess.iter_mut().zip(dz).for_each(|(g, d)| *g += d);
        }
        let o = c.fixed(p, &guess);
        if !o.converged() {
            return None;
        }
        near = Some((p, o.z.iter().zip(&base).map(|(a, b)| a - b).collect()));
        Some(amplitude(&o.z, k, d, h))
    };
    // Brent from the path's own maximum, to within PEAK_TOLERANCE_RPM of the peak (its stop
    // leaves the maximiser within 2·tol of the answer, so tol is half the bound; the golden
    // section it replaces stopped at a 0.05 rpm bracket and took its middle: the same bound,
    // in ~half the probes).
    maximise::brent_max(lo, hi, q1.p, 0.5 * PEAK_TOLERANCE_RPM, |p| eval(c, p))
}

/// A refined peak speed is within this of the amplitude's maximum on the branch [rpm].
const PEAK_TOLERANCE_RPM: f64 = 0.025;
