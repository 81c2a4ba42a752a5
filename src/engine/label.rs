//! One canonical, readable label per line of a line spectrum (MODEL.md §7, E27): a line
//! `Σ k_i·bases[i]` named by its combination of characteristic frequencies (E1–E5).
//!
//! The families. With the bases VC (and 1X) a line `a·VC + b·1X` has two readings, since
//! `BPFI = Nb·1X − VC` (E5, E27): `aVC/aBPFO ± b·1X` and `nBPFI ± c·1X` with `n = −a`,
//! `c = b + a·Nb`. With a ball defect the bases are FTF (1X) BSF; a multiple of `Nb·FTF` is a
//! multiple of VC (`8FTF` reads `VC/BPFO` for the 6312's eight balls) and, with 1X, may again
//! read as BPFI; any other FTF count stays FTF.
//!
//! The rule ([`label`]): among the readings, the one with the fewest nonzero terms; then the
//! smallest sum of |coefficients|; then the fewest negative terms; a remaining tie goes to the
//! VC reading. So `(−1, 8)` is `BPFI` (one term), `(−1, 7)` is `BPFI−1X` (sum 2, not
//! `−VC/BPFO+7X`, sum 8), `(2, −6)` at 10.66 Hz (4055 rpm) is `2VC/2BPFO−6X` (sum 8, not
//! `10X−2BPFI`, sum 12), `(−2, 7)` at 56.9 Hz is `7X−2VC/2BPFO` (sum 9, not `2BPFI−9X`,
//! sum 11); the tie `(−1, 4)` reads `4X−VC/BPFO`, not `BPFI−4X`. Terms print positive ones first (no leading negative term when a positive one
//! exists), each group in the order BSF, VC/BPFO, BPFI, FTF, X; a unit coefficient is omitted
//! except on the shaft (`1X`, `2X`, …).

use super::excitation::Base;

/// The terms of one reading, in print order: BSF, VC/BPFO, BPFI, FTF, X.
type Reading = [(i64, Term); 5];

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Term {
    Bsf,
    Vc,
    Bpfi,
    Ftf,
    Shaft,
}

fn write_term(n: i64, t: Term, out: &mut String) {
    let a = n.unsigned_abs();
    let m = if a == 1 { String::new() } else { a.to_string() };
    match t {
        Term::Bsf => out.push_str(&format!("{m}BSF")),
        Term::Vc => out.push_str(&format!("{m}VC/{m}BPFO")),
        Term::Bpfi => out.push_str(&format!("{m}BPFI")),
        Term::Ftf => out.push_str(&format!("{m}FTF")),
        Term::Shaft => out.push_str(&format!("{a}X")),
    }
}

/// The sort key of [`label`]'s rule: (terms, Σ|coef|, negative terms).
fn score(r: &Reading) -> (usize, u64, usize) {
    let nz = r.iter().filter(|(n, _)| *n != 0);
    (
        nz.clone().count(),
        nz.clone().map(|(n, _)| n.unsigned_abs()).sum(),
        nz.filter(|(n, _)| *n < 0).count(),
    )
}

fn print(r: &Reading) -> String {
    let mut s = String::new();
    for positive in [true, false] {
        for &(n, t) in r.iter().filter(|(n, _)| *n != 0 && (*n > 0) == positive) {
            if n < 0 {
                s.push('−');
            } else if !s.is_empty() {
                s.push('+');
            }
            write_term(n, t, &mut s);
        }
    }
    if s.is_empty() {
        s.push('0');
    }
    s
}

/// The label of the line `Σ k_i·bases[i]` by the rule of the module docs; `balls` is Nb.
/// Bases other than `VC`, `1X`, `FTF`, `BSF` (and missing entries of `k`) count as zero.
pub fn label(bases: &[Base], k: &[i64], balls: u32) -> String {
    let nb = i64::from(balls.max(1));
    let has = |name: &str| bases.iter().any(|b| b.name == name);
    let get = |name: &str| {
        bases
            .iter()
            .position(|b| b.name == name)
            .map_or(0, |i| k.get(i).copied().unwrap_or(0))
    };
    let (m, x) = (get("BSF"), get("1X"));
    let vc = if has("VC") {
        Some(get("VC"))
    } else {
        let f = get("FTF");
        if f % nb == 0 {
            Some(f / nb)
        } else {
            None
        }
    };
    let zero = (0, Term::Vc);
    let mut readings: Vec<Reading> = Vec::with_capacity(2);
    match vc {
        Some(a) => {
            readings.push([(m, Term::Bsf), (a, Term::Vc), zero, zero, (x, Term::Shaft)]);
            if has("1X") && a != 0 {
                readings.push([
                    (m, Term::Bsf),
                    zero,
                    (-a, Term::Bpfi),
                    zero,
                    (x + a * nb, Term::Shaft),
                ]);
            }
        }
        None => readings.push([
            (m, Term::Bsf),
            zero,
            zero,
            (get("FTF"), Term::Ftf),
            (x, Term::Shaft),
        ]),
    }
    // `min_by_key` keeps the first of equal keys: the VC reading on a tie.
    let best = readings
        .iter()
        .min_by_key(|r| score(r))
        .expect("at least one reading");
    print(best)
}

/// The label of the line of `lines` (integer vectors on `bases`) whose frequency is nearest to
/// `f_hz`, if it is within `tolerance_hz` (a signal spectrum's peak is labelled by the
/// combination within the spectral resolution); `None` when no line is that close.
pub fn nearest_line(
    bases: &[Base],
    lines: &[Vec<i64>],
    balls: u32,
    f_hz: f64,
    tolerance_hz: f64,
) -> Option<String> {
    let freq = |k: &[i64]| -> f64 { k.iter().zip(bases).map(|(&a, b)| a as f64 * b.hz).sum() };
    lines
        .iter()
        .map(|k| ((freq(k) - f_hz).abs(), k))
        .filter(|(d, _)| d.is_finite() && *d <= tolerance_hz)
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, k)| label(bases, k, balls))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vc_x() -> Vec<Base> {
        vec![
            Base {
                name: "VC",
                hz: 208.08,
            },
            Base {
                name: "1X",
                hz: 67.58,
            },
        ]
    }

    fn ball(shaft: bool) -> Vec<Base> {
        let mut b = vec![Base {
            name: "FTF",
            hz: 26.01,
        }];
        if shaft {
            b.push(Base {
                name: "1X",
                hz: 67.58,
            });
        }
        b.push(Base {
            name: "BSF",
            hz: 88.0,
        });
        b
    }

    #[test]
    fn vc_and_shaft_lines_take_the_shortest_reading() {
        let b = vc_x();
        let l = |k: &[i64]| label(&b, k, 8);
        assert_eq!(l(&[-1, 8]), "BPFI");
        assert_eq!(l(&[-1, 7]), "BPFI−1X");
        assert_eq!(l(&[-1, 9]), "BPFI+1X");
        assert_eq!(l(&[-1, 6]), "BPFI−2X");
        assert_eq!(l(&[-1, 10]), "BPFI+2X");
        assert_eq!(l(&[-2, 16]), "2BPFI");
        assert_eq!(l(&[-2, 17]), "2BPFI+1X");
        assert_eq!(l(&[2, -6]), "2VC/2BPFO−6X");
        // A negative leading term never comes first: 7X−2VC/2BPFO, not −2VC/2BPFO+7X; and it
        // beats 2BPFI−9X by the sum of coefficients (9 < 11).
        assert_eq!(l(&[-2, 7]), "7X−2VC/2BPFO");
        assert_eq!(l(&[1, 0]), "VC/BPFO");
        assert_eq!(l(&[2, 0]), "2VC/2BPFO");
        assert_eq!(l(&[1, -1]), "VC/BPFO−1X");
        assert_eq!(l(&[1, 1]), "VC/BPFO+1X");
        assert_eq!(l(&[0, 1]), "1X");
        assert_eq!(l(&[0, 3]), "3X");
        // An exact tie, 4X−VC/BPFO vs BPFI−4X (2 terms, sum 5, one negative each; 62.2 Hz at
        // 4055 rpm), goes to the VC reading.
        assert_eq!(l(&[-1, 4]), "4X−VC/BPFO");
    }

    #[test]
    fn ball_lines_read_vc_for_multiples_of_nb_ftf() {
        let b = ball(false);
        let l = |k: &[i64]| label(&b, k, 8);
        assert_eq!(l(&[0, 2]), "2BSF");
        assert_eq!(l(&[-1, 2]), "2BSF−FTF");
        assert_eq!(l(&[1, 2]), "2BSF+FTF");
        assert_eq!(l(&[8, 0]), "VC/BPFO");
        assert_eq!(l(&[16, 0]), "2VC/2BPFO");
        assert_eq!(l(&[-8, 4]), "4BSF−VC/BPFO");
        assert_eq!(l(&[7, 0]), "7FTF");
        assert_eq!(l(&[1, 0]), "FTF");
        // No leading negative term: FTF first when BSF's coefficient is negative.
        assert_eq!(l(&[9, -1]), "9FTF−BSF");
        let b = ball(true);
        let l = |k: &[i64]| label(&b, k, 8);
        assert_eq!(l(&[1, -1, 2]), "2BSF+FTF−1X");
        assert_eq!(l(&[0, 1, 0]), "1X");
        assert_eq!(l(&[-8, 8, 0]), "BPFI");
        assert_eq!(l(&[-8, 7, 0]), "BPFI−1X");
        assert_eq!(l(&[8, 0, 2]), "2BSF+VC/BPFO");
        assert_eq!(l(&[8, -1, 0]), "VC/BPFO−1X");
    }

    #[test]
    fn the_vc_base_alone_reads_harmonics() {
        let b = [Base {
            name: "VC",
            hz: 208.08,
        }];
        assert_eq!(label(&b, &[1], 8), "VC/BPFO");
        assert_eq!(label(&b, &[5], 8), "5VC/5BPFO");
        assert_eq!(label(&b, &[0], 8), "0");
    }
}
