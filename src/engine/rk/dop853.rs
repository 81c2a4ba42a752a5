//! The Dormand–Prince 8(5,3) pair (DOP853: Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.10;
//! the coefficients are the published tableau) for the state alone, over the same
//! defect-split grid as DOP5 (the force jumps in time at a defect edge and is smooth in time
//! between edges; the healthy period is one segment `[0, 2π)`). Its users: the healthy
//! sweep's jumps (rtol 1e-8) and the attractor characterisation's transient (rtol 1e-10,
//! healthy or defective). At the jump transients' tolerances it takes 12 evaluations a step
//! (the last one the next step's first)
//! against DOP5's 6, and ~2.5× fewer steps once the motion is near an orbit: over 100 periods
//! from a displaced state 53 135–76 746 evaluations against 57 514–121 330 (1800–4640 rpm),
//! over the healthy sweep's three jumps (600 periods) 329 762 against ~416 000. In the first
//! periods of a large transient it needs more than DOP5 (the contact's onset, `δ^{3/2}`, is
//! only C¹ and limits both to short steps there). On the defective bearing at rtol 1e-10, one
//! period on its attractor took 212 / 94 / 43 / 22 µs against DOP5's 324 / 190 / 90 / 67 µs at
//! 1100 / 1510 / 3050 / 4060 rpm (6239 / 2630 / 1209 / 653 evaluations against 6712 / 3923 /
//! 1899 / 1421: at 1100 rpm, where balls leave and meet the race many times a period, 192 of
//! its 520 steps a period are rejected at those onsets). The error estimate is the pair's own, the
//! 5th-order error scaled by the 3rd-order one, `‖e5‖² / √(‖e5‖² + 0.01‖e3‖²)`, with the
//! step factor `0.9·err^(−1/8)` clamped to `[0.2, 10]` (no growth after a rejection).

// The published coefficients as printed (30 digits), rounded to f64 by the compiler.
#![allow(clippy::excessive_precision)]

use super::{Integrator, MAXD};

/// The state's dimension.
const D: usize = 4;

/// The stages' nodes `c_i`, `i < 12` (stage 11 at `s + h`).
const C8: [f64; 12] = [
    0.0,
    0.526001519587677318785587544488e-01,
    0.789002279381515978178381316732e-01,
    0.118350341907227396726757197510,
    0.281649658092772603273242802490,
    0.333333333333333333333333333333,
    0.25,
    0.307692307692307692307692307692,
    0.651282051282051282051282051282,
    0.6,
    0.857142857142857142857142857142,
    1.0,
];

/// The stages' coefficients `a_ij`, `j < i < 12`.
const A8: [[f64; 12]; 12] = [
    [0.0; 12],
    [
        5.26001519587677318785587544488e-2,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        1.97250569845378994544595329183e-2,
        5.91751709536136983633785987549e-2,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        2.95875854768068491816892993775e-2,
        0.0,
        8.87627564304205475450678981324e-2,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        2.41365134159266685502369798665e-1,
        0.0,
        -8.84549479328286085344864962717e-1,
        9.24834003261792003115737966543e-1,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        3.7037037037037037037037037037e-2,
        0.0,
        0.0,
        1.70828608729473871279604482173e-1,
        1.25467687566822425016691814123e-1,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        3.7109375e-2,
        0.0,
        0.0,
        1.70252211019544039314978060272e-1,
        6.02165389804559606850219397283e-2,
        -1.7578125e-2,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        3.70920001185047927108779319836e-2,
        0.0,
        0.0,
        1.70383925712239993810214054705e-1,
        1.07262030446373284651809199168e-1,
        -1.53194377486244017527936158236e-2,
        8.27378916381402288758473766002e-3,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        6.24110958716075717114429577812e-1,
        0.0,
        0.0,
        -3.36089262944694129406857109825,
        -8.68219346841726006818189891453e-1,
        2.75920996994467083049415600797e1,
        2.01540675504778934086186788979e1,
        -4.34898841810699588477366255144e1,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        4.77662536438264365890433908527e-1,
        0.0,
        0.0,
        -2.48811461997166764192642586468,
        -5.90290826836842996371446475743e-1,
        2.12300514481811942347288949897e1,
        1.52792336328824235832596922938e1,
        -3.32882109689848629194453265587e1,
        -2.03312017085086261358222928593e-2,
        0.0,
        0.0,
        0.0,
    ],
    [
        -9.3714243008598732571704021658e-1,
        0.0,
        0.0,
        5.18637242884406370830023853209,
        1.09143734899672957818500254654,
        -8.14978701074692612513997267357,
        -1.85200656599969598641566180701e1,
        2.27394870993505042818970056734e1,
        2.49360555267965238987089396762,
        -3.0467644718982195003823669022,
        0.0,
        0.0,
    ],
    [
        2.27331014751653820792359768449,
        0.0,
        0.0,
        -1.05344954667372501984066689879e1,
        -2.00087205822486249909675718444,
        -1.79589318631187989172765950534e1,
        2.79488845294199600508499808837e1,
        -2.85899827713502369474065508674,
        -8.87285693353062954433549289258,
        1.23605671757943030647266201528e1,
        6.43392746015763530355970484046e-1,
        0.0,
    ],
];

/// The 8th-order weights `b_i`, `i < 12`.
const B8: [f64; 12] = [
    5.42937341165687622380535766363e-2,
    0.0,
    0.0,
    0.0,
    0.0,
    4.45031289275240888144113950566,
    1.89151789931450038304281599044,
    -5.8012039600105847814672114227,
    3.1116436695781989440891606237e-1,
    -1.52160949662516078556178806805e-1,
    2.01365400804030348374776537501e-1,
    4.47106157277725905176885569043e-2,
];

/// `b_i − b̂_i` of the embedded 3rd-order solution (`b̂` non-zero at 0, 8, 11).
const E3: [f64; 12] = [
    B8[0] - 0.244094488188976377952755905512,
    B8[1],
    B8[2],
    B8[3],
    B8[4],
    B8[5],
    B8[6],
    B8[7],
    B8[8] - 0.733846688281611857341361741547,
    B8[9],
    B8[10],
    B8[11] - 0.220588235294117647058823529412e-1,
];

/// The 5th-order error's weights.
const E5: [f64; 12] = [
    0.1312004499419488073250102996e-1,
    0.0,
    0.0,
    0.0,
    0.0,
    -0.1225156446376204440720569753e1,
    -0.4957589496572501915214079952,
    0.1664377182454986536961530415e1,
    -0.3503288487499736816886487290,
    0.3341791187130174790297318841,
    0.8192320648511571246570742613e-1,
    -0.2235530786388629525884427845e-1,
];

impl Integrator {
    /// Whether the force is smooth in time over the period: no defect (so no edges) and the
    /// study's form (no general excitation).
    pub fn is_smooth(&self) -> bool {
        self.general.is_none() && self.nd.defect.is_none()
    }

    /// One period `s ∈ [0, 2π)` of the state alone (`y[..4]`), with DOP853's own step size
    /// (the DOP5 steps of [`Integrator::period`] keep theirs): on the study's form by DOP853
    /// over the defect-split grid of [`Integrator::period_at`] (the healthy force: one
    /// segment), on the general excitation by DOP5 ([`Integrator::period`]). `false` when the
    /// step size collapses, the budget is spent or the state is not finite.
    pub fn period_state(&mut self, y: &mut [f64; MAXD]) -> bool {
        if self.general.is_some() {
            return self.period(y, D, None).is_some();
        }
        self.periods += 1;
        for i in 0..self.masks.len() {
            let (s0, s1, mask) = (self.edges[i], self.edges[i + 1], self.masks[i]);
            if !self.segment8(y, s0, s1, mask) {
                return false;
            }
        }
        true
    }

    /// DOP853 on the state from `s0` to `s1` (inside one defect segment with `mask`).
    fn segment8(&mut self, y: &mut [f64; MAXD], s0: f64, s1: f64, mask: u64) -> bool {
        if self.evaluations > self.budget {
            return false;
        }
        let mut s = s0;
        let mut k = [[0.0; MAXD]; 13];
        let mut tmp = [0.0; MAXD];
        // The cage angle at the step's start: one `sin_cos` a step, its stages rotated from it.
        let mut base = self.cage(s);
        {
            let (k0, _) = k.split_at_mut(1);
            self.rhs(s, base, y, D, mask, &mut k0[0]);
        }
        let mut guard = 0u32;
        let mut rejected = false;
        while s < s1 {
            guard += 1;
            if self.steps_end(guard) {
                return false;
            }
            let last = self.h8 >= s1 - s;
            let h = if last { s1 - s } else { self.h8 };
            // Each component's sums in the coefficients' order (the zero ones skipped: adding
            // `0·k` changes nothing), the four components side by side.
            for st in 1..12 {
                let mut acc = [0.0; D];
                for (p, &a) in A8[st].iter().enumerate().take(st) {
                    if a != 0.0 {
                        for i in 0..D {
                            acc[i] += a * k[p][i];
                        }
                    }
                }
                for i in 0..D {
                    tmp[i] = y[i] + h * acc[i];
                }
                let at = self.cage_after(base, s, C8[st] * h);
                let (_, rest) = k.split_at_mut(st);
                self.rhs(s + C8[st] * h, at, &tmp, D, mask, &mut rest[0]);
            }
            let (mut acc, mut a5, mut a3) = ([0.0; D], [0.0; D], [0.0; D]);
            for p in 0..12 {
                for i in 0..D {
                    let kp = k[p][i];
                    acc[i] += B8[p] * kp;
                    a5[i] += E5[p] * kp;
                    a3[i] += E3[p] * kp;
                }
            }
            let mut ynew = [0.0; MAXD];
            let (mut e5, mut e3) = (0.0, 0.0);
            for i in 0..D {
                ynew[i] = y[i] + h * acc[i];
                let sc = self.opts.atol + self.opts.rtol * y[i].abs().max(ynew[i].abs());
                e5 += (a5[i] / sc) * (a5[i] / sc);
                e3 += (a3[i] / sc) * (a3[i] / sc);
            }
            let denom = e5 + 0.01 * e3;
            let err = if denom > 0.0 {
                h * e5 / (denom * D as f64).sqrt()
            } else {
                0.0
            };
            if !err.is_finite() {
                self.h8 = (0.1 * h).max(1e-12);
                if h <= 1e-12 {
                    return false;
                }
                rejected = true;
                continue;
            }
            let fac = if err == 0.0 {
                10.0
            } else {
                (0.9 * err.powf(-0.125)).clamp(0.2, 10.0)
            };
            if err <= 1.0 {
                s = if last { s1 } else { s + h };
                y[..D].copy_from_slice(&ynew[..D]);
                if !last {
                    base = self.cage(s);
                    let (first, _) = k.split_at_mut(1);
                    self.rhs(s, base, y, D, mask, &mut first[0]);
                }
                let fac = if rejected { fac.min(1.0) } else { fac };
                rejected = false;
                if !last || fac < 1.0 {
                    self.h8 = h * fac;
                }
            } else {
                self.h8 = h * fac.min(1.0);
                rejected = true;
                if self.h8 < 1e-12 {
                    return false;
                }
            }
        }
        y[..D].iter().all(|v| v.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::super::RkOptions;
    use super::*;
    use crate::engine::model::{Model, Nondim};

    /// From a displaced state at 3000 rpm: at rtol 1e-12 DOP853 agrees with DOP5 to 1e-7 after
    /// 5 periods; at `opts` DOP853's error against that DOP5 reference is at most twice DOP5's
    /// (or `floor`), and over 100 periods it needs fewer evaluations.
    fn matches_dop5(nd: &Nondim, opts: RkOptions, floor: f64) {
        let start = [0.3, 1.2, 0.05, -0.1];
        let run = |opts: RkOptions, eight: bool, n: usize| {
            let mut it = Integrator::new(nd, opts);
            let mut y = [0.0; MAXD];
            y[..4].copy_from_slice(&start);
            for _ in 0..n {
                if eight {
                    assert!(it.period_state(&mut y));
                } else {
                    it.period(&mut y, 4, None).unwrap();
                }
            }
            (y, it.evaluations)
        };
        let tight = RkOptions {
            rtol: 1e-12,
            atol: 1e-14,
        };
        let dist = |a: &[f64; MAXD], b: &[f64; MAXD]| {
            (0..4).fold(0.0f64, |m, i| m.max((a[i] - b[i]).abs()))
        };
        let (reference, _) = run(tight, false, 5);
        let (y8t, _) = run(tight, true, 5);
        assert!(dist(&y8t, &reference) <= 1e-7, "{y8t:?} {reference:?}");
        let (y8, _) = run(opts, true, 5);
        let (y5, _) = run(opts, false, 5);
        let (e8, e5) = (dist(&y8, &reference), dist(&y5, &reference));
        assert!(e8 <= 2.0 * e5.max(floor), "DOP853 {e8:e}, DOP5 {e5:e}");
        let (_, n8) = run(opts, true, 100);
        let (_, n5) = run(opts, false, 100);
        assert!(n8 < n5, "DOP853 {n8} evaluations, DOP5 {n5}");
    }

    /// The healthy bearing, one segment: at rtol 1e-12 the two agree to 5e-9 (measured); at
    /// the jump transients' rtol 1e-8 DOP853's error is 1.3e-5 against DOP5's 1.6e-5 after 5
    /// periods, with 63 610 against 77 014 evaluations over 100. A wrong coefficient costs the
    /// order, and with it the accuracy or the steps.
    #[test]
    fn dop853_matches_dop5_on_the_healthy_bearing() {
        let loose = RkOptions {
            rtol: 1e-8,
            atol: 1e-10,
        };
        let nd = Nondim::new(&Model::default(), 3000.0);
        assert!(Integrator::new(&nd, loose).is_smooth());
        matches_dop5(&nd, loose, 1e-7);
        assert!(
            !Integrator::new(&Nondim::new(&Model::study_defective(), 3000.0), loose).is_smooth()
        );
    }

    /// The defective bearing, over the defect-split grid (the force jumps at the edges, so no
    /// step may straddle one): at rtol 1e-12 the two agree to 4.8e-9 (measured); at the
    /// characterisation's rtol 1e-10 DOP853's error is 1.3e-7 against DOP5's 4.4e-7, with
    /// 171 699 against 218 280 evaluations over 100 periods. A wrong edge or mask would cost
    /// far more than 1e-7 (with every mask dropped this test fails).
    #[test]
    fn dop853_matches_dop5_on_the_defective_bearing() {
        let nd = Nondim::new(&Model::study_defective(), 3000.0);
        matches_dop5(&nd, RkOptions::default(), 1e-9);
    }
}
