//! Hertzian contact forces and local stiffness with the outer-race defect: MODEL.md E7–E11
//! (in the nondimensional form E12) and E19.
//!
//! Two evaluators share one ball law:
//! - [`Grid`] evaluates at the `N` AFT samples of one period. A sample stands for the interval
//!   `[s_n − h/2, s_n + h/2)`; where a ball enters or leaves the defect inside that interval the
//!   sample's force is split by the exact fraction of the interval the ball spends in the pit
//!   (MODEL.md §3), so the defect's impulse is integrated exactly instead of point-sampled.
//! - [`PointForce`] evaluates at any time for the integrator, with the set of balls inside the
//!   defect fixed per integration segment; [`defect_edges`] gives the segment boundaries.

use super::model::{NdDefect, Nondim, MAX_BALLS};
use std::collections::HashMap;
use std::f64::consts::PI;
use std::sync::{Arc, Mutex, OnceLock};

const TAU: f64 = 2.0 * PI;

/// One ball's force `max(d,0)^{3/2}` and stiffness `1.5·max(d,0)^{1/2}` (E9, E19).
#[inline(always)]
pub fn ball(d: f64) -> (f64, f64) {
    if d > 0.0 {
        let r = d.sqrt();
        (d * r, 1.5 * r)
    } else {
        (0.0, 0.0)
    }
}

/// cos/sin of every ball angle at every AFT sample, `θ_j(s_n) = 2π(j−1)/Nb + ν·s_n/Nb` with
/// `s_n = 2πn/N` (E7 in the variable `s = Ωt/ν` of a period-ν orbit, E30; ν = 1 for E12).
/// Ball-major: one contiguous row of `N` samples per ball, so the force kernel reads four
/// consecutive samples of a row with one vector load.
#[derive(Debug)]
pub struct Trig {
    /// Samples per period.
    pub n: usize,
    /// Balls.
    pub nb: usize,
    /// `cos θ_j(s_n)` at `j·n + n`.
    pub cos: Vec<f64>,
    /// `sin θ_j(s_n)` at `j·n + n`.
    pub sin: Vec<f64>,
    /// Per ball, `[min cos, max cos, min sin, max sin]` over its row (the arc it covers).
    pub range: Vec<[f64; 4]>,
}

impl Trig {
    fn build(nb: usize, n: usize, nu: usize) -> Trig {
        // θ_j(s_n) = 2π(j·N + ν·n)/(N·Nb): one table of the N·Nb-th roots of unity (for ν = 1
        // the index is j·N + n itself).
        let total = n * nb;
        let mut cos = vec![0.0; total];
        let mut sin = vec![0.0; total];
        for s in 0..n {
            for j in 0..nb {
                let m = j * n + s;
                let root = (j * n + nu * s) % total;
                let a = TAU * (root as f64) / (total as f64);
                let (sn, cs) = a.sin_cos();
                cos[m] = cs;
                sin[m] = sn;
            }
        }
        let range = (0..nb)
            .map(|j| {
                let (c, s) = (&cos[j * n..(j + 1) * n], &sin[j * n..(j + 1) * n]);
                let lo = |v: &[f64]| v.iter().fold(f64::INFINITY, |m, &a| m.min(a));
                let hi = |v: &[f64]| v.iter().fold(f64::NEG_INFINITY, |m, &a| m.max(a));
                [lo(c), hi(c), lo(s), hi(s)]
            })
            .collect();
        Trig {
            n,
            nb,
            cos,
            sin,
            range,
        }
    }

    /// The shared table for `nb` balls and `n` samples (built once per process and size; the
    /// tables are pure functions of the two integers, like an FFT plan).
    pub fn shared(nb: usize, n: usize) -> Arc<Trig> {
        Trig::shared_period(nb, n, 1)
    }

    /// The shared table of a period-`nu` orbit (E30): `nu` VC periods over the `n` samples.
    pub fn shared_period(nb: usize, n: usize, nu: usize) -> Arc<Trig> {
        type Tables = Mutex<HashMap<(usize, usize, usize), Arc<Trig>>>;
        static CACHE: OnceLock<Tables> = OnceLock::new();
        let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
        let mut map = cache.lock().unwrap_or_else(|e| e.into_inner());
        if map.len() > 64 {
            map.clear();
        }
        map.entry((nb, n, nu))
            .or_insert_with(|| Arc::new(Trig::build(nb, n, nu)))
            .clone()
    }
}

/// The s-intervals (unwrapped, ball `j`'s own time line) during which ball `j` is inside the
/// defect, for every pass that can touch `[lo, lo + 2π)` with `lo ≥ −2π`: in the time of a
/// period-`nu` orbit (E30) ball `j`'s angle is `θ0 + nu·s/Nb`, so it meets the defect once per
/// `2π·Nb/nu` of `s` (more than once per period when `nu > Nb`).
fn defect_intervals(nb: usize, nu: usize, j: usize, def: &NdDefect) -> Vec<(f64, f64)> {
    let nbf = nb as f64;
    let rate = nbf / nu as f64;
    let theta0 = TAU * j as f64 / nbf;
    // Ball j's angle θ = θ0 + ν·s/Nb reaches φ − Δθ/2 at s = a (+ 2π·Nb/ν·m).
    let a = rate * (def.center - 0.5 * def.span - theta0).rem_euclid(TAU);
    let len = rate * def.span;
    let per = TAU * rate;
    // Passes m = −1 ..= ⌈2π/per⌉ + 1 cover [−2π + …, 2π]; for ν = 1 these are −1, 0, 1 (and an
    // empty 2), the three candidates of E12 in the same order.
    let last = (TAU / per).ceil() as i64 + 1;
    (-1..=last)
        .map(|m| (a + m as f64 * per, a + m as f64 * per + len))
        .collect()
}

/// The AFT samples a defect pass touches, with the covered fraction of each sample's interval.
#[derive(Debug, Clone, Default)]
pub struct Coverage {
    /// `(sample, ball, fraction in (0, 1])`.
    pub entries: Vec<(usize, usize, f64)>,
}

impl Coverage {
    /// Exact fractional coverage of the sample intervals `[s_n − h/2, s_n + h/2)`, `h = 2π/N`.
    pub fn new(nb: usize, n: usize, def: &NdDefect) -> Coverage {
        Coverage::with_period(nb, n, 1, def)
    }

    /// [`Coverage::new`] in the time `s = Ωt/ν` of a period-`nu` orbit (E30).
    pub fn with_period(nb: usize, n: usize, nu: usize, def: &NdDefect) -> Coverage {
        let h = TAU / n as f64;
        let lo = -0.5 * h;
        let hi = TAU - 0.5 * h;
        let mut entries = Vec::new();
        for j in 0..nb {
            for (p, q) in defect_intervals(nb, nu, j, def) {
                let (p, q) = (p.max(lo), q.min(hi));
                if q <= p {
                    continue;
                }
                let first = ((p - lo) / h).floor() as usize;
                let last = (((q - lo) / h).ceil() as usize).min(n);
                for s in first..last {
                    let w0 = lo + s as f64 * h;
                    let overlap = (q.min(w0 + h) - p.max(w0)).max(0.0) / h;
                    if overlap > 0.0 {
                        entries.push((s, j, overlap.min(1.0)));
                    }
                }
            }
        }
        Coverage { entries }
    }
}

/// Forces and stiffness at the AFT samples.
#[derive(Debug, Clone)]
pub struct Grid {
    /// The trigonometric table.
    pub trig: Arc<Trig>,
    /// The defect's coverage (empty when healthy).
    pub coverage: Coverage,
    kappa: f64,
    gap: f64,
    depth: f64,
}

/// Per-sample outputs of [`Grid::eval`]; stiffness arrays are only filled when requested.
#[derive(Debug, Clone, Default)]
pub struct Samples {
    /// `κ Σ Q_j cos θ_j` (the X force of E12).
    pub fx: Vec<f64>,
    /// `κ Σ Q_j sin θ_j`.
    pub fy: Vec<f64>,
    /// `∂f_x/∂X` (E19, nondimensional, without `k̄`).
    pub kxx: Vec<f64>,
    /// `∂f_x/∂Y = ∂f_y/∂X`.
    pub kxy: Vec<f64>,
    /// `∂f_y/∂Y`.
    pub kyy: Vec<f64>,
}

impl Samples {
    /// Buffers for `n` samples.
    pub fn new(n: usize) -> Samples {
        Samples {
            fx: vec![0.0; n],
            fy: vec![0.0; n],
            kxx: vec![0.0; n],
            kxy: vec![0.0; n],
            kyy: vec![0.0; n],
        }
    }
}

impl Grid {
    /// The evaluator for `nd` on `n` samples.
    pub fn new(nd: &Nondim, n: usize) -> Grid {
        assert!(
            nd.balls <= MAX_BALLS as usize,
            "{} balls: the model's validation allows at most {MAX_BALLS}",
            nd.balls
        );
        let trig = Trig::shared_period(nd.balls, n, nd.period);
        let coverage = nd
            .defect
            .map(|d| Coverage::with_period(nd.balls, n, nd.period, &d))
            .unwrap_or_default();
        Grid {
            trig,
            coverage,
            kappa: nd.kappa,
            gap: nd.gap,
            depth: nd.defect.map_or(0.0, |d| d.depth),
        }
    }

    /// Changes the contact scale `κ` (it varies with speed as `1/Ω²`; the tables do not).
    pub fn set_kappa(&mut self, kappa: f64) {
        self.kappa = kappa;
    }

    /// Forces (and with `stiffness`, the local stiffness) at each sample of `(x, y)`.
    pub fn eval(&self, x: &[f64], y: &[f64], out: &mut Samples, stiffness: bool) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
                // SAFETY: the CPU supports the features the function is compiled for.
                unsafe { self.eval_avx2(x, y, out, stiffness) };
                return;
            }
        }
        self.eval_generic(x, y, out, stiffness);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn eval_avx2(&self, x: &[f64], y: &[f64], out: &mut Samples, stiffness: bool) {
        self.eval_generic(x, y, out, stiffness);
    }

    #[inline(always)]
    fn eval_generic(&self, x: &[f64], y: &[f64], out: &mut Samples, stiffness: bool) {
        if stiffness {
            self.kernel::<true>(x, y, out);
        } else {
            self.kernel::<false>(x, y, out);
        }
    }

    #[inline(always)]
    fn kernel<const STIFF: bool>(&self, x: &[f64], y: &[f64], out: &mut Samples) {
        let t = &*self.trig;
        let n = t.n;
        let (x, y) = (&x[..n], &y[..n]);
        let (gap, kappa) = (self.gap, self.kappa);
        // The orbit's bounding box: with each ball's range of cos and sin it bounds the ball's
        // `X cos θ + Y sin θ` over the period, so most balls need no span search (below).
        // (NaN samples are ignored, as the search ignores them; without a finite box every
        // ball takes the search.)
        let (xlo, xhi) = range(x);
        let (ylo, yhi) = range(y);
        let boxed = xlo.is_finite() && xhi.is_finite() && ylo.is_finite() && yhi.is_finite();
        // Each ball that touches: its index and the samples `a..b` from its first contact to
        // its last (outside them its force and stiffness are exactly zero).
        // (At most `MAX_BALLS`, which the model's validation enforces.)
        let mut spans = [(0usize, 0usize, 0usize); MAX_BALLS as usize];
        let mut count = 0;
        for j in 0..t.nb {
            let cs = &t.cos[j * n..(j + 1) * n];
            let sn = &t.sin[j * n..(j + 1) * n];
            // `x·c` over the box and the ball's cos range is extreme at a corner; so is `y·s`.
            let [clo, chi, slo, shi] = t.range[j];
            let xc = [xlo * clo, xlo * chi, xhi * clo, xhi * chi];
            let ys = [ylo * slo, ylo * shi, yhi * slo, yhi * shi];
            let hi = xc.iter().fold(f64::NEG_INFINITY, |m, &a| m.max(a))
                + ys.iter().fold(f64::NEG_INFINITY, |m, &a| m.max(a));
            let lo = xc.iter().fold(f64::INFINITY, |m, &a| m.min(a))
                + ys.iter().fold(f64::INFINITY, |m, &a| m.min(a));
            // A margin far above the bound's round-off (a few ulps of its terms).
            let margin = 1e-9 * (1.0 + hi.abs().max(lo.abs()) + gap.abs());
            if boxed && hi < gap - margin {
                // Out of contact over the whole period: no pass at all.
                continue;
            }
            let (a, b) = if boxed && lo > gap + margin {
                (0, n)
            } else {
                // Possibly in contact somewhere: cheap tests (no roots) find the span. A ball
                // surely in contact skips them.
                match contact_span(x, y, cs, sn, gap) {
                    Some(span) => span,
                    None => continue,
                }
            };
            spans[count] = (j, a, b);
            count += 1;
        }
        let spans = &spans[..count];
        // The spans' ends cut the period into intervals on which the same balls touch.
        let mut cuts = [0usize; 2 * MAX_BALLS as usize + 2];
        cuts[0] = 0;
        cuts[1] = n;
        let mut nc = 2;
        for &(_, a, b) in spans {
            cuts[nc] = a;
            cuts[nc + 1] = b;
            nc += 2;
        }
        let cuts = &mut cuts[..nc];
        cuts.sort_unstable();
        let mut active = [0usize; MAX_BALLS as usize];
        for w in cuts.windows(2) {
            let (p, q) = (w[0], w[1]);
            if p == q {
                continue;
            }
            let mut na = 0;
            for &(j, a, b) in spans {
                if a <= p && q <= b {
                    active[na] = j;
                    na += 1;
                }
            }
            self.interval::<STIFF>(p, q, &active[..na], x, y, out);
        }
        // The defect: replace the fraction f of the sample by the ball with its deflection
        // reduced by the depth (E11).
        for &(s, j, f) in &self.coverage.entries {
            let idx = j * n + s;
            let (c, si) = (t.cos[idx], t.sin[idx]);
            let d = x[s].mul_add(c, y[s] * si) - gap;
            let (q1, k1) = ball(d);
            let (q2, k2) = ball(d - self.depth);
            let dq = kappa * (f * (q2 - q1));
            out.fx[s] += dq * c;
            out.fy[s] += dq * si;
            if STIFF {
                let dk = kappa * (f * (k2 - k1));
                out.kxx[s] += dk * c * c;
                out.kxy[s] += dk * c * si;
                out.kyy[s] += dk * si * si;
            }
        }
    }

    /// The forces (and with `STIFF` the stiffness) at samples `p..q`, where exactly the balls
    /// `active` (ascending) may touch: sample by sample, in blocks of four, the balls' terms
    /// summed in registers in ball order, the first ball's term written and each later one
    /// added by a fused multiply-add, so every sample gets the same bits as a pass per ball
    /// down its row would give (a ball out of contact adds an exact zero).
    #[inline(always)]
    fn interval<const STIFF: bool>(
        &self,
        p: usize,
        q: usize,
        active: &[usize],
        x: &[f64],
        y: &[f64],
        out: &mut Samples,
    ) {
        let t = &*self.trig;
        let (gap, kappa) = (self.gap, self.kappa);
        let k15 = 1.5 * kappa;
        let Some((&j0, rest)) = active.split_first() else {
            for v in [&mut out.fx, &mut out.fy] {
                v[p..q].fill(0.0);
            }
            if STIFF {
                for v in [&mut out.kxx, &mut out.kxy, &mut out.kyy] {
                    v[p..q].fill(0.0);
                }
            }
            return;
        };
        // One ball's terms at `L` samples: `[fx, fy, kxx, kxy, kyy]`, written to `acc`
        // (`set`) or added to it.
        #[inline(always)]
        fn terms<const L: usize, const STIFF: bool>(
            (c, s): (&[f64], &[f64]),
            (x, y): (&[f64], &[f64]),
            (gap, kappa, k15): (f64, f64, f64),
            acc: &mut [[f64; L]; 5],
            set: bool,
        ) {
            for l in 0..L {
                let (c, s) = (c[l], s[l]);
                let d = (x[l].mul_add(c, y[l] * s) - gap).max(0.0);
                let r = d.sqrt();
                let q = kappa * (d * r);
                let w =
                    |o: &mut f64, a: f64, b: f64| *o = if set { a * b } else { a.mul_add(b, *o) };
                w(&mut acc[0][l], q, c);
                w(&mut acc[1][l], q, s);
                if STIFF {
                    let k = k15 * r;
                    let (kc, ks) = (k * c, k * s);
                    w(&mut acc[2][l], kc, c);
                    w(&mut acc[3][l], kc, s);
                    w(&mut acc[4][l], ks, s);
                }
            }
        }
        #[inline(always)]
        fn block<const L: usize, const STIFF: bool>(
            t: &Trig,
            i: usize,
            (j0, rest): (usize, &[usize]),
            (x, y): (&[f64], &[f64]),
            k: (f64, f64, f64),
            out: &mut Samples,
        ) {
            let n = t.n;
            let row = |j: usize| {
                (
                    &t.cos[j * n + i..j * n + i + L],
                    &t.sin[j * n + i..j * n + i + L],
                )
            };
            let xy = (&x[i..i + L], &y[i..i + L]);
            let mut acc = [[0.0; L]; 5];
            terms::<L, STIFF>(row(j0), xy, k, &mut acc, true);
            for &j in rest {
                terms::<L, STIFF>(row(j), xy, k, &mut acc, false);
            }
            out.fx[i..i + L].copy_from_slice(&acc[0]);
            out.fy[i..i + L].copy_from_slice(&acc[1]);
            if STIFF {
                out.kxx[i..i + L].copy_from_slice(&acc[2]);
                out.kxy[i..i + L].copy_from_slice(&acc[3]);
                out.kyy[i..i + L].copy_from_slice(&acc[4]);
            }
        }
        let k = (gap, kappa, k15);
        let mut i = p;
        while i + 4 <= q {
            block::<4, STIFF>(t, i, (j0, rest), (x, y), k, out);
            i += 4;
        }
        while i < q {
            block::<1, STIFF>(t, i, (j0, rest), (x, y), k, out);
            i += 1;
        }
    }
}

/// The samples `a..b` from the first at which `x·cos + y·sin > gap` to the last (`None` when
/// there is none), scanned from each end in blocks of eight comparisons (an OR, which
/// vectorises) and then sample by sample inside the block that holds the end.
#[inline(always)]
fn contact_span(x: &[f64], y: &[f64], cs: &[f64], sn: &[f64], gap: f64) -> Option<(usize, usize)> {
    let n = x.len();
    let on = |i: usize| x[i].mul_add(cs[i], y[i] * sn[i]) > gap;
    let block = |i0: usize| (i0..i0 + 8).fold(false, |t, i| t | on(i));
    const B: usize = 8;
    let mut a = 0;
    while a + B <= n && !block(a) {
        a += B;
    }
    let a = (a..n).find(|&i| on(i))?;
    let mut b = n;
    while b >= a + B && !block(b - B) {
        b -= B;
    }
    let b = (a..b).rev().find(|&i| on(i)).map_or(a + 1, |i| i + 1);
    Some((a, b))
}

/// `(min, max)` of `v` ignoring NaN (`(∞, −∞)` when there is no other value), in four lanes
/// of compare-and-select, which compile to vector min/max.
#[inline(always)]
pub(crate) fn range(v: &[f64]) -> (f64, f64) {
    let mut lo = [f64::INFINITY; 4];
    let mut hi = [f64::NEG_INFINITY; 4];
    let mut chunks = v.chunks_exact(4);
    for c in &mut chunks {
        for l in 0..4 {
            lo[l] = if c[l] < lo[l] { c[l] } else { lo[l] };
            hi[l] = if c[l] > hi[l] { c[l] } else { hi[l] };
        }
    }
    for &a in chunks.remainder() {
        lo[0] = if a < lo[0] { a } else { lo[0] };
        hi[0] = if a > hi[0] { a } else { hi[0] };
    }
    (
        lo.iter().fold(f64::INFINITY, |m, &a| m.min(a)),
        hi.iter().fold(f64::NEG_INFINITY, |m, &a| m.max(a)),
    )
}

/// The contact force at an arbitrary time, for the time integrator.
#[derive(Debug, Clone)]
pub struct PointForce {
    nb: usize,
    /// `Nb/ν`: the ball angles advance `s/(Nb/ν)` (E7 in the time of a period-ν orbit, E30).
    rate: f64,
    kappa: f64,
    gap: f64,
    depth: f64,
    cos0: Vec<f64>,
    sin0: Vec<f64>,
    /// The CPU has AVX2 (the balls' gaps and roots four at a time, [`PointForce::eval`]).
    avx2: bool,
}

/// The sine and cosine of the cage angle at one instant ([`PointForce::cage`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CageAngle {
    /// Its sine.
    pub sin: f64,
    /// Its cosine.
    pub cos: f64,
}

/// The largest angle [`sin_cos_small`] takes.
pub const SMALL_ANGLE: f64 = 0.1;

/// `(sin b, cos b)` for `|b| ≤` [`SMALL_ANGLE`] by their Taylor series, to `b⁹` and `b⁸`:
/// the first terms left out, `b¹¹/11!` and `b¹⁰/10!`, are at most 2.5e-19 and 2.8e-17 at
/// `b = 0.1`, below half an ulp of the values (6.9e-18 for `sin b` near 0.1, 5.6e-17 for
/// `cos b ≥ 0.995`), so the result is libm's to the polynomials' round-off, an ulp or two
/// (test below). A polynomial in `b²` instead of `sin_cos`'s range reduction: a few
/// multiply-adds.
#[inline]
pub fn sin_cos_small(b: f64) -> (f64, f64) {
    let b2 = b * b;
    let s = b
        * (1.0
            + b2 * (-1.0 / 6.0
                + b2 * (1.0 / 120.0 + b2 * (-1.0 / 5040.0 + b2 * (1.0 / 362_880.0)))));
    let c = 1.0 + b2 * (-0.5 + b2 * (1.0 / 24.0 + b2 * (-1.0 / 720.0 + b2 * (1.0 / 40_320.0))));
    (s, c)
}

/// Force and stiffness at one instant.
#[derive(Debug, Clone, Copy, Default)]
pub struct PointOut {
    /// X force.
    pub fx: f64,
    /// Y force.
    pub fy: f64,
    /// ∂fx/∂X.
    pub kxx: f64,
    /// ∂fx/∂Y.
    pub kxy: f64,
    /// ∂fy/∂Y.
    pub kyy: f64,
}

impl PointForce {
    /// The evaluator for `nd`.
    pub fn new(nd: &Nondim) -> PointForce {
        let nb = nd.balls;
        let (sin0, cos0): (Vec<f64>, Vec<f64>) = (0..nb)
            .map(|j| (TAU * j as f64 / nb as f64).sin_cos())
            .unzip();
        PointForce {
            nb,
            rate: nb as f64 / nd.period as f64,
            kappa: nd.kappa,
            gap: nd.gap,
            depth: nd.defect.map_or(0.0, |d| d.depth),
            cos0,
            sin0,
            avx2: avx2_available(),
        }
    }

    /// Force at time `s` and position `(x, y)`; bit `j` of `in_defect` marks ball `j` inside the
    /// pit for the current segment. With `stiffness`, also the local stiffness.
    #[inline]
    pub fn eval(&self, s: f64, x: f64, y: f64, in_defect: u64, stiffness: bool) -> PointOut {
        self.eval_at(self.cage(s), x, y, in_defect, stiffness)
    }

    /// The sine and cosine of the cage angle `s/(Nb/ν)` at time `s` (E7).
    #[inline]
    pub fn cage(&self, s: f64) -> CageAngle {
        let (sin, cos) = (s / self.rate).sin_cos();
        CageAngle { sin, cos }
    }

    /// The cage angle at `s + ds` from `at`, its value at `s`: rotated by the small angle
    /// `ds/(Nb/ν)` ([`sin_cos_small`]) when that is at most [`SMALL_ANGLE`], else `None` (the
    /// caller takes [`PointForce::cage`] at `s + ds`). An integrator's stages lie a fraction
    /// of a step after the step's start, so one `sin_cos` a step serves all of them.
    #[inline]
    pub fn cage_after(&self, at: CageAngle, ds: f64) -> Option<CageAngle> {
        let b = ds / self.rate;
        (b.abs() <= SMALL_ANGLE).then(|| {
            let (sb, cb) = sin_cos_small(b);
            CageAngle {
                sin: at.sin * cb + at.cos * sb,
                cos: at.cos * cb - at.sin * sb,
            }
        })
    }

    /// [`PointForce::eval`] at the cage angle `at` ([`PointForce::cage`]).
    #[inline]
    pub fn eval_at(
        &self,
        at: CageAngle,
        x: f64,
        y: f64,
        in_defect: u64,
        stiffness: bool,
    ) -> PointOut {
        let (sa, ca) = (at.sin, at.cos);
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: the CPU supports AVX2 (checked in `new`).
            return unsafe { self.eval_avx2(sa, ca, x, y, in_defect, stiffness) };
        }
        self.eval_scalar(sa, ca, x, y, in_defect, stiffness)
    }

    /// [`PointForce::eval`] after the cage angle's sine and cosine, one ball at a time.
    #[inline]
    fn eval_scalar(
        &self,
        sa: f64,
        ca: f64,
        x: f64,
        y: f64,
        in_defect: u64,
        stiffness: bool,
    ) -> PointOut {
        let mut o = PointOut::default();
        for j in 0..self.nb {
            self.add_ball(&mut o, j, sa, ca, x, y, in_defect, stiffness);
        }
        self.scaled(o)
    }

    /// Adds ball `j`'s contact force (and stiffness) at the cage angle with sine `sa` and
    /// cosine `ca` to `o`, before the factor κ ([`PointForce::scaled`]).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn add_ball(
        &self,
        o: &mut PointOut,
        j: usize,
        sa: f64,
        ca: f64,
        x: f64,
        y: f64,
        in_defect: u64,
        stiffness: bool,
    ) {
        let c = self.cos0[j] * ca - self.sin0[j] * sa;
        let si = self.sin0[j] * ca + self.cos0[j] * sa;
        let mut d = x * c + y * si - self.gap;
        if in_defect >> j & 1 == 1 {
            d -= self.depth;
        }
        if d > 0.0 {
            let r = d.sqrt();
            let q = d * r;
            o.fx += q * c;
            o.fy += q * si;
            if stiffness {
                let k = 1.5 * r;
                o.kxx += k * c * c;
                o.kxy += k * c * si;
                o.kyy += k * si * si;
            }
        }
    }

    /// The sums of [`PointForce::add_ball`] times the contact constant κ.
    #[inline(always)]
    fn scaled(&self, mut o: PointOut) -> PointOut {
        o.fx *= self.kappa;
        o.fy *= self.kappa;
        o.kxx *= self.kappa;
        o.kxy *= self.kappa;
        o.kyy *= self.kappa;
        o
    }

    /// [`PointForce::eval_scalar`] with each ball's gap, root and products four balls at a
    /// time (a block with no ball in contact skipped), then summed ball by ball in the same
    /// order: the same operations on every value (no FMA), so the same bits. A ball out of
    /// contact in a block with one in contact adds `±0.0` instead of nothing, which leaves
    /// every sum as it was (a sum that starts at `+0.0` never becomes `−0.0`: `+0 + −0 = +0`).
    /// The defective 1000→2000 rpm up_down sweep's JSON is byte-identical, 8.0 → 7.7 s user.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn eval_avx2(
        &self,
        sa: f64,
        ca: f64,
        x: f64,
        y: f64,
        in_defect: u64,
        stiffness: bool,
    ) -> PointOut {
        use std::arch::x86_64::*;
        let nb = self.nb;
        let whole = nb / 4 * 4;
        let (cos0, sin0) = (&self.cos0[..nb], &self.sin0[..nb]);
        let (vsa, vca) = (_mm256_set1_pd(sa), _mm256_set1_pd(ca));
        let (vx, vy) = (_mm256_set1_pd(x), _mm256_set1_pd(y));
        let (vgap, vdepth) = (_mm256_set1_pd(self.gap), _mm256_set1_pd(self.depth));
        let zero = _mm256_setzero_pd();
        let three_halves = _mm256_set1_pd(1.5);
        let bits = _mm256_set_epi64x(8, 4, 2, 1);
        let mut o = PointOut::default();
        let mut lanes = [0.0f64; 4];
        let mut j = 0;
        while j < whole {
            let c0 = _mm256_loadu_pd(cos0.as_ptr().add(j));
            let s0 = _mm256_loadu_pd(sin0.as_ptr().add(j));
            let c = _mm256_sub_pd(_mm256_mul_pd(c0, vca), _mm256_mul_pd(s0, vsa));
            let si = _mm256_add_pd(_mm256_mul_pd(s0, vca), _mm256_mul_pd(c0, vsa));
            let d = _mm256_sub_pd(
                _mm256_add_pd(_mm256_mul_pd(vx, c), _mm256_mul_pd(vy, si)),
                vgap,
            );
            // d − depth for the balls in the pit, d − 0 (= d) for the others.
            let m = _mm256_set1_epi64x(((in_defect >> j) & 0xf) as i64);
            let pit = _mm256_cmpeq_epi64(_mm256_and_si256(m, bits), bits);
            let d = _mm256_sub_pd(d, _mm256_and_pd(_mm256_castsi256_pd(pit), vdepth));
            let on = _mm256_cmp_pd::<_CMP_GT_OQ>(d, zero);
            if _mm256_movemask_pd(on) != 0 {
                let r = _mm256_sqrt_pd(_mm256_max_pd(d, zero));
                let q = _mm256_and_pd(on, _mm256_mul_pd(d, r));
                let mut add = |v: __m256d, acc: &mut f64| {
                    _mm256_storeu_pd(lanes.as_mut_ptr(), v);
                    *acc += lanes[0];
                    *acc += lanes[1];
                    *acc += lanes[2];
                    *acc += lanes[3];
                };
                add(_mm256_mul_pd(q, c), &mut o.fx);
                add(_mm256_mul_pd(q, si), &mut o.fy);
                if stiffness {
                    let k = _mm256_and_pd(on, _mm256_mul_pd(three_halves, r));
                    let kc = _mm256_mul_pd(k, c);
                    let ks = _mm256_mul_pd(k, si);
                    add(_mm256_mul_pd(kc, c), &mut o.kxx);
                    add(_mm256_mul_pd(kc, si), &mut o.kxy);
                    add(_mm256_mul_pd(ks, si), &mut o.kyy);
                }
            }
            j += 4;
        }
        for j in whole..nb {
            self.add_ball(&mut o, j, sa, ca, x, y, in_defect, stiffness);
        }
        self.scaled(o)
    }
}

/// Whether the CPU has AVX2 (always `false` off x86-64).
fn avx2_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// The times in `(0, 2π)` at which some ball enters or leaves the defect, sorted, with `0` and
/// `2π` at the ends, and for each segment between consecutive boundaries the bit mask of the
/// balls inside. The right-hand side of E12 is 2π-periodic in `s` (the balls shift by one
/// place per period; by ν places in the time of a period-ν orbit, E30), so these segments serve
/// every period.
pub fn defect_edges(nd: &Nondim) -> (Vec<f64>, Vec<u64>) {
    let mut b = vec![0.0, TAU];
    if let Some(def) = nd.defect {
        for j in 0..nd.balls {
            for (p, q) in defect_intervals(nd.balls, nd.period, j, &def) {
                for e in [p, q] {
                    if e > 0.0 && e < TAU {
                        b.push(e);
                    }
                }
            }
        }
    }
    b.sort_by(|a, c| a.total_cmp(c));
    b.dedup_by(|a, c| (*a - *c).abs() < 1e-13);
    let masks = b
        .windows(2)
        .map(|w| defect_mask(nd, 0.5 * (w[0] + w[1])))
        .collect();
    (b, masks)
}

/// Bit mask of the balls inside the defect at time `s` (E11, with the wrapped distance).
pub fn defect_mask(nd: &Nondim, s: f64) -> u64 {
    let Some(def) = nd.defect else { return 0 };
    let nbf = nd.balls as f64;
    let rate = nbf / nd.period as f64;
    let mut m = 0u64;
    for j in 0..nd.balls {
        let theta = TAU * j as f64 / nbf + s / rate;
        let dist = (theta - def.center + PI).rem_euclid(TAU) - PI;
        if dist.abs() < 0.5 * def.span {
            m |= 1 << j;
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::model::Model;

    #[test]
    fn point_force_simd_path_is_bit_identical_to_the_scalar_one() {
        // The AVX2 path must give the scalar path's bits (the time integrator's trajectories and
        // every answer built on them depend on it): ball counts with and without a remainder
        // after the blocks of four, states in and out of contact and in the pit, both outputs.
        let nd = Nondim::new(&Model::study_defective(), 1500.0);
        let base = PointForce::new(&nd);
        if !base.avx2 {
            return;
        }
        let scale = nd.gap.abs() + base.depth + 1e-3;
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut uniform = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for nb in 3..=13usize {
            let mut pf = base.clone();
            pf.nb = nb;
            let (sin0, cos0): (Vec<f64>, Vec<f64>) = (0..nb)
                .map(|j| (TAU * j as f64 / nb as f64).sin_cos())
                .unzip();
            pf.sin0 = sin0;
            pf.cos0 = cos0;
            for _ in 0..2000 {
                let s = TAU * uniform();
                let (x, y) = (
                    scale * (4.0 * uniform() - 2.0),
                    scale * (4.0 * uniform() - 2.0),
                );
                let mask = (uniform() * (1u64 << nb) as f64) as u64;
                for stiffness in [false, true] {
                    let (sa, ca) = (s / pf.rate).sin_cos();
                    let a = pf.eval(s, x, y, mask, stiffness);
                    let b = pf.eval_scalar(sa, ca, x, y, mask, stiffness);
                    for (u, v) in [
                        (a.fx, b.fx),
                        (a.fy, b.fy),
                        (a.kxx, b.kxx),
                        (a.kxy, b.kxy),
                        (a.kyy, b.kyy),
                    ] {
                        assert_eq!(u.to_bits(), v.to_bits(), "nb {nb} s {s} x {x} y {y}");
                    }
                }
            }
        }
    }

    #[test]
    fn coverage_of_the_study_defect_is_one_sixteenth_of_the_period() {
        // Δθ = π/64 at Nb = 8: a ball needs Nb·Δθ = π/8 of s, 1/16 of the period, i.e. exactly
        // 64 sample intervals at N = 1024 — whatever the sample alignment.
        let nd = Nondim::new(&Model::study_defective(), 4055.0);
        for n in [1000usize, 1024, 1031] {
            let c = Coverage::new(nd.balls, n, &nd.defect.unwrap());
            let total: f64 = c.entries.iter().map(|e| e.2).sum();
            assert!((total - n as f64 / 16.0).abs() < 1e-9, "{n}: {total}");
        }
    }

    #[test]
    fn the_wrapped_distance_fires_at_minus_half_pi() {
        // MODEL.md §3: a literal mod(θ,2π) − φ test with φ = −π/2 never fires.
        let mut m = Model::study_defective();
        m.defect.as_mut().unwrap().center_rad = -0.5 * PI;
        let nd = Nondim::new(&m, 1000.0);
        let (b, masks) = defect_edges(&nd);
        assert!(masks.iter().any(|&x| x != 0));
        // Time in the defect over one period: π/8 (one pass of total length Nb·Δθ).
        let inside: f64 = b
            .windows(2)
            .zip(&masks)
            .map(|(w, &mk)| (w[1] - w[0]) * mk.count_ones() as f64)
            .sum();
        assert!((inside - PI / 8.0).abs() < 1e-12, "{inside}");
    }

    /// The orbit's bounding box only decides which balls skip work: the forces and stiffness
    /// equal a plain sum over every ball and sample of the ball law (E9, E19) with the defect's
    /// fractional coverage (E11), for orbits that leave balls out of contact, surely in
    /// contact and in between (a centred rotor, the loaded orbit, one grazing the clearance
    /// and one touching every ball). 1e-12 relative: the same operations summed in another
    /// order.
    #[test]
    fn ball_skipping_matches_the_plain_sum() {
        let nd = Nondim::new(&Model::study_defective(), 3000.0);
        let n = 256;
        let g = Grid::new(&nd, n);
        let t = &*g.trig;
        let wave =
            |a: f64, f: f64| -> Vec<f64> { (0..n).map(|i| a * (f * i as f64).sin()).collect() };
        let shift = |v: Vec<f64>, c: f64| -> Vec<f64> { v.into_iter().map(|e| e + c).collect() };
        let orbits = [
            (vec![0.0; n], vec![0.0; n]),
            (wave(0.3, 0.1), shift(wave(0.5, 0.07), -7.0)),
            (shift(wave(0.2, 0.05), 0.9), wave(0.15, 0.09)),
            (
                wave(3.0, TAU / n as f64),
                shift(wave(3.0, 2.0 * TAU / n as f64), 0.5),
            ),
        ];
        for (x, y) in orbits {
            let mut out = Samples::new(n);
            g.eval(&x, &y, &mut out, true);
            let mut plain = Samples::new(n);
            for s in 0..n {
                for j in 0..t.nb {
                    let (c, si) = (t.cos[j * n + s], t.sin[j * n + s]);
                    let (q, k) = ball(x[s] * c + y[s] * si - nd.gap);
                    plain.fx[s] += nd.kappa * q * c;
                    plain.fy[s] += nd.kappa * q * si;
                    plain.kxx[s] += nd.kappa * k * c * c;
                    plain.kxy[s] += nd.kappa * k * c * si;
                    plain.kyy[s] += nd.kappa * k * si * si;
                }
            }
            let depth = nd.defect.map_or(0.0, |d| d.depth);
            for &(s, j, f) in &g.coverage.entries {
                let (c, si) = (t.cos[j * n + s], t.sin[j * n + s]);
                let d = x[s] * c + y[s] * si - nd.gap;
                let ((q1, k1), (q2, k2)) = (ball(d), ball(d - depth));
                plain.fx[s] += nd.kappa * f * (q2 - q1) * c;
                plain.fy[s] += nd.kappa * f * (q2 - q1) * si;
                plain.kxx[s] += nd.kappa * f * (k2 - k1) * c * c;
                plain.kxy[s] += nd.kappa * f * (k2 - k1) * c * si;
                plain.kyy[s] += nd.kappa * f * (k2 - k1) * si * si;
            }
            for (a, b) in [
                (&out.fx, &plain.fx),
                (&out.fy, &plain.fy),
                (&out.kxx, &plain.kxx),
                (&out.kxy, &plain.kxy),
                (&out.kyy, &plain.kyy),
            ] {
                let scale = b.iter().fold(1.0f64, |m, v| m.max(v.abs()));
                for s in 0..n {
                    assert!(
                        (a[s] - b[s]).abs() <= 1e-12 * scale,
                        "sample {s}: {} vs {}",
                        a[s],
                        b[s]
                    );
                }
            }
        }
    }

    /// The sample-major kernel gives the bits of a pass per ball down its whole row (the first
    /// ball written, each later one added by a fused multiply-add, a ball out of contact adding
    /// an exact zero), on orbits whose balls touch on one stretch, on two separate stretches
    /// of their row (the span then holds samples out of contact) and everywhere, at a sample
    /// count that leaves a tail of odd samples after the blocks of four.
    #[test]
    fn the_sample_major_kernel_gives_the_ball_pass_bits() {
        let nd = Nondim::new(&Model::default(), 3000.0);
        let n = 203;
        let g = Grid::new(&nd, n);
        let t = &*g.trig;
        let wave = |a: f64, f: f64, c: f64| -> Vec<f64> {
            (0..n).map(|i| c + a * (f * i as f64).sin()).collect()
        };
        let w = TAU / n as f64;
        let orbits = [
            (wave(0.3, 0.1, 0.0), wave(0.5, 0.07, -7.0)),
            // Grazing: the row's deflection rises above the gap twice.
            (
                wave(0.0, 0.0, 0.0),
                wave(nd.gap * 0.2, 9.0 * w, -1.05 * nd.gap),
            ),
            (wave(3.0, w, 0.0), wave(3.0, 2.0 * w, 0.5)),
        ];
        let mut split = false;
        for (x, y) in orbits {
            let mut out = Samples::new(n);
            g.eval(&x, &y, &mut out, true);
            let mut rows = Samples::new(n);
            let mut first = true;
            for j in 0..t.nb {
                let on: Vec<bool> = (0..n)
                    .map(|i| x[i].mul_add(t.cos[j * n + i], y[i] * t.sin[j * n + i]) > nd.gap)
                    .collect();
                if !on.contains(&true) {
                    continue;
                }
                split |= on.windows(2).filter(|p| p[0] != p[1]).count() > 2;
                for i in 0..n {
                    let (c, s) = (t.cos[j * n + i], t.sin[j * n + i]);
                    let d = (x[i].mul_add(c, y[i] * s) - nd.gap).max(0.0);
                    let r = d.sqrt();
                    let q = nd.kappa * (d * r);
                    let k = 1.5 * nd.kappa * r;
                    let terms = [(q, c), (q, s), (k * c, c), (k * c, s), (k * s, s)];
                    let outs = [
                        &mut rows.fx[i],
                        &mut rows.fy[i],
                        &mut rows.kxx[i],
                        &mut rows.kxy[i],
                        &mut rows.kyy[i],
                    ];
                    for (o, (a, b)) in outs.into_iter().zip(terms) {
                        *o = if first { a * b } else { a.mul_add(b, *o) };
                    }
                }
                first = false;
            }
            assert_eq!(out.fx, rows.fx);
            assert_eq!(out.fy, rows.fy);
            assert_eq!(out.kxx, rows.kxx);
            assert_eq!(out.kxy, rows.kxy);
            assert_eq!(out.kyy, rows.kyy);
        }
        assert!(split, "no orbit touches a row on two stretches");
    }

    #[test]
    fn the_kernel_overwrites_its_outputs() {
        // The first ball in contact writes the outputs instead of adding to zeroed buffers:
        // stale values must not survive, with no ball in contact (the centred rotor inside
        // the clearance) or with some (the loaded orbit): a second evaluation into buffers
        // holding garbage equals one into fresh buffers, exactly.
        let nd = Nondim::new(&Model::study_defective(), 3000.0);
        let n = 256;
        let g = Grid::new(&nd, n);
        let centred = (vec![0.0; n], vec![0.0; n]);
        let loaded: (Vec<f64>, Vec<f64>) = (
            (0..n).map(|i| 0.3 * (i as f64 * 0.1).sin()).collect(),
            (0..n)
                .map(|i| -7.0 + 0.5 * (i as f64 * 0.07).cos())
                .collect(),
        );
        for (x, y) in [centred, loaded] {
            let mut fresh = Samples::new(n);
            g.eval(&x, &y, &mut fresh, true);
            let mut stale = Samples::new(n);
            for v in [
                &mut stale.fx,
                &mut stale.fy,
                &mut stale.kxx,
                &mut stale.kxy,
                &mut stale.kyy,
            ] {
                v.iter_mut().for_each(|e| *e = 1e3);
            }
            g.eval(&x, &y, &mut stale, true);
            assert_eq!(fresh.fx, stale.fx);
            assert_eq!(fresh.fy, stale.fy);
            assert_eq!(fresh.kxx, stale.kxx);
            assert_eq!(fresh.kxy, stale.kxy);
            assert_eq!(fresh.kyy, stale.kyy);
        }
    }

    #[test]
    fn grid_and_point_evaluators_agree_away_from_the_edges() {
        let nd = Nondim::new(&Model::study_defective(), 3000.0);
        let n = 256;
        let g = Grid::new(&nd, n);
        let p = PointForce::new(&nd);
        let x: Vec<f64> = (0..n).map(|i| 0.3 * (i as f64 * 0.1).sin()).collect();
        let y: Vec<f64> = (0..n)
            .map(|i| -7.0 + 0.5 * (i as f64 * 0.07).cos())
            .collect();
        let mut out = Samples::new(n);
        g.eval(&x, &y, &mut out, true);
        let partial: std::collections::HashSet<usize> = g
            .coverage
            .entries
            .iter()
            .filter(|e| e.2 < 1.0)
            .map(|e| e.0)
            .collect();
        for s in (0..n).filter(|s| !partial.contains(s)) {
            let t = TAU * s as f64 / n as f64;
            let o = p.eval(t, x[s], y[s], defect_mask(&nd, t), true);
            for (a, b) in [
                (o.fx, out.fx[s]),
                (o.fy, out.fy[s]),
                (o.kxx, out.kxx[s]),
                (o.kyy, out.kyy[s]),
            ] {
                assert!(
                    (a - b).abs() <= 1e-12 * (1.0 + a.abs()),
                    "sample {s}: {a} vs {b}"
                );
            }
        }
    }

    /// The small-angle series agrees with libm's `sin_cos` to 2 ulp of the values over its
    /// whole range (the series' truncation is below half an ulp, so what is left is the
    /// polynomials' round-off; without its last term, either series misses by ≥ 2.7e-15 at
    /// `b = 0.1`, and a term more would change nothing the test can see); the cage angle
    /// rotated by it agrees with the directly computed one at the later time to 4e-16 (two
    /// roundings in the rotation on values ≤ 1) plus two ulp of the angle (`(s + ds)/rate` is
    /// rounded differently from `s/rate + ds/rate`), and beyond [`SMALL_ANGLE`] the rotation
    /// is refused.
    #[test]
    fn the_small_angle_series_and_the_rotated_cage_angle_match_libm() {
        for i in -1000..=1000 {
            let b = SMALL_ANGLE * i as f64 / 1000.0;
            let (s, c) = sin_cos_small(b);
            let (s0, c0) = b.sin_cos();
            assert!(
                (s - s0).abs() <= 2.0 * f64::EPSILON * s0.abs(),
                "sin {b}: {s} vs {s0}"
            );
            assert!((c - c0).abs() <= 2.0 * f64::EPSILON, "cos {b}: {c} vs {c0}");
        }
        let nd = Nondim::new(&Model::study_defective(), 1500.0);
        let pf = PointForce::new(&nd);
        for i in 0..200 {
            let s = TAU * i as f64 / 200.0 * 2.3;
            let at = pf.cage(s);
            for ds in [0.0, 1e-6, 3e-3, 0.05, 0.2, -0.04] {
                let want = pf.cage(s + ds);
                let tol = 4e-16 + 2.0 * f64::EPSILON * ((s + ds) / pf.rate).abs();
                match pf.cage_after(at, ds) {
                    Some(got) => {
                        assert!((got.sin - want.sin).abs() <= tol, "{s} {ds}");
                        assert!((got.cos - want.cos).abs() <= tol, "{s} {ds}");
                    }
                    None => assert!((ds / pf.rate).abs() > SMALL_ANGLE),
                }
            }
        }
    }
}
