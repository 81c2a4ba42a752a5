//! The harmonic set `𝒦` of the torus HB (MODEL.md E28) and the grid it needs.
//!
//! `𝒦` is the union of
//! - the *box*: every `k` with `|k_i| ≤ K_i` per base and `0 < k·Ω ≤` the cut-off, one of each
//!   ± pair (linefit.rs [`line_set`](super::super::linefit::line_set));
//! - the *resonance band*: every `k` with `|k_i| ≤ R·K_i` (R = [`BAND_ORDER_FACTOR`]) whose
//!   frequency lies within [`BAND_VC`] of a natural frequency of the rotor (the linear estimate
//!   from the mean contact stiffness at the static equilibrium, E17–E18). Light damping
//!   amplifies such lines ~1/(2ζ) ≈ 100×, so a set chosen by order alone misses response that
//!   matters (issue 11).
//!
//! Defaults ([`default_orders`]), with `K` the request's harmonics (8), chosen from the errors
//! against RK measured in tests/engine_torus.rs (6312, 4055 rpm unless said):
//! - VC, 1X: VC order and cut-off (in VC) 3K with unbalance alone (error 1.6e-5 δ0; 2K with 1X
//!   order 3K gave 1.4e-4), 2.5K with an inner-race pit (1.9e-3; 2K: 4.0e-3), 5K with an
//!   outer-race pit (the study's pit plus unbalance at 2345 rpm: 4K gave 4.7e-3); 1X order
//!   `Nb·n + Nb` with an inner-race pit, `n` the BPFI harmonics below the cut-off (so every
//!   `n·BPFI ± Nb·1X` is in), 2K with an outer-race pit, 3K with unbalance alone.
//! - FTF, (1X,) BSF (a ball pit): cut-off 1.5K VC, FTF order `Nb·⌈cut-off⌉ + Nb` (VC
//!   harmonics with their cage sidebands), BSF order 3K, 1X order 2K (cut-off 1.25K with BSF
//!   order 2K: 2.3e-2 δ0 over 200 periods for the ball pit alone). With unbalance the 3-base default exceeds
//!   [`MAX_TORUS_LINES`]: the solve falls back to the RK fit and says so.
//!
//! The grid: per axis the next power of two at least 4× the largest order in the set, at least
//! 8 (so products of two lines alias nowhere inside the set's own range). Smaller grids were
//! measured and not kept: the smallest `2^a` or `3·2^a` ≥ 4× the order (96×512 for inner +
//! unbalance at 4055 rpm, 25% fewer points; its answer moved by 1.3e-5 δ0 and RK still agreed
//! to 7.4e-4 δ0) raised the error against RK of unbalance alone from 1.6e-5 to 5.6e-5 δ0
//! (96×96) and of the outer pit with unbalance at 2345 rpm from 9.3e-4 to 1.8e-3 (192×64), and
//! took the inner pit's truncation estimate at K = 6 (64×384) from 4.1e-3 to 0.20 (aliasing at
//! the estimate's orders next to the Nyquist order); 80×432 (exactly 4×, 5-smooth) moved one
//! line by 1.6e-3 δ0.

use super::super::linefit::{line_set, LineOrders};

/// Width of the resonance band either side of a natural frequency, in units of VC.
pub const BAND_VC: f64 = 0.06;
/// The band's orders are this multiple of the box orders.
pub const BAND_ORDER_FACTOR: i64 = 3;

/// Most lines a torus takes (bounds the unknowns `4·lines + 2` and the Krylov memory).
pub const MAX_TORUS_LINES: usize = 6000;
/// Most integer vectors the box `Π(2K_i + 1)` may span (bounds the set's enumeration; the
/// resonance band's box is 3^d times larger and only enumerated when asked for).
pub const MAX_BOX_CELLS: usize = 4_000_000;
/// Most grid points of a torus AFT (bounds the cost of one residual).
pub const MAX_TORUS_GRID: usize = 1 << 20;

/// The set's parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct SetSpec {
    /// The box orders and cut-off (VC units).
    pub orders: LineOrders,
    /// Natural frequencies (VC units) whose band is added; empty for none.
    pub naturals: Vec<f64>,
}

/// The lines of the set: integer vectors and their frequencies (VC units), sorted by frequency.
pub fn lines(rates: &[f64], spec: &SetSpec) -> (Vec<Vec<i64>>, Vec<f64>) {
    let freq_of = |k: &[i64]| -> f64 { k.iter().zip(rates).map(|(&a, &r)| a as f64 * r).sum() };
    let mut ks = line_set(rates, &spec.orders);
    if !spec.naturals.is_empty() {
        let hi = spec.naturals.iter().fold(0.0f64, |a, &b| a.max(b)) + BAND_VC;
        let big = LineOrders {
            orders: spec
                .orders
                .orders
                .iter()
                .map(|&o| BAND_ORDER_FACTOR * o.max(1))
                .collect(),
            cutoff_vc: hi,
        };
        for k in line_set(rates, &big) {
            let f = freq_of(&k);
            if spec.naturals.iter().any(|&w| (f - w).abs() <= BAND_VC) {
                ks.push(k);
            }
        }
        ks.sort();
        ks.dedup();
    }
    let mut pairs: Vec<(f64, Vec<i64>)> = ks.into_iter().map(|k| (freq_of(&k), k)).collect();
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    pairs.into_iter().map(|(f, k)| (k, f)).unzip()
}

/// The grid sizes for `lines`: per axis the next power of two ≥ 4× the largest order, ≥ 8.
pub fn grid(d: usize, lines: &[Vec<i64>]) -> Vec<usize> {
    (0..d)
        .map(|i| {
            let m = lines.iter().map(|k| k[i].unsigned_abs()).max().unwrap_or(0) as usize;
            (4 * m).next_power_of_two().max(8)
        })
        .collect()
}

/// The default box of `bases` (names as excitation.rs gives them), `harmonics` K, `inner`
/// and `outer` whether the model has inner- or outer-race pits, `bpfi_vc` BPFI in VC units.
/// The table of the module doc; each row is the smallest of the sets tried (tests/engine_torus.rs
/// measures the error of each against RK) that meets issue 11's accuracy with a margin.
pub fn default_orders(
    names: &[&str],
    balls: u32,
    harmonics: usize,
    inner: bool,
    outer: bool,
    bpfi_vc: f64,
) -> LineOrders {
    let k = harmonics as i64;
    let nb = i64::from(balls);
    if names.contains(&"BSF") {
        // Cut-off 1.5·K VC; FTF reaches Nb·cut-off (VC harmonics) plus Nb cage sidebands.
        let cutoff = 1.5 * k as f64;
        let orders = names
            .iter()
            .map(|n| match *n {
                "FTF" => nb * (cutoff.ceil() as i64) + nb,
                "1X" => 2 * k,
                _ => 3 * k,
            })
            .collect();
        LineOrders {
            orders,
            cutoff_vc: cutoff.max(1.0),
        }
    } else {
        let vc = if outer {
            5 * k
        } else if inner {
            (5 * k) / 2
        } else {
            3 * k
        };
        let n_bpfi = if bpfi_vc > 0.0 {
            (vc as f64 / bpfi_vc).floor() as i64
        } else {
            0
        };
        let orders = names
            .iter()
            .map(|n| match *n {
                "1X" if inner => nb * n_bpfi + nb,
                "1X" if outer => 2 * k,
                "1X" => 3 * k,
                _ => vc,
            })
            .collect();
        LineOrders {
            orders,
            cutoff_vc: vc as f64,
        }
    }
}
