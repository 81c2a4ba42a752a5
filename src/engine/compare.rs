//! Which lines tell each of several models from the others at one speed (MODEL.md §7, §11).
//!
//! The study's conclusion is that the amplitude at the basic BPFO alone cannot tell a defect
//! (VC and BPFO coincide, E4); what tells one model from another is a line it has and the others
//! lack, or carry much weaker: BPFI and its 1X sidebands for an inner-race defect (E25), 2BSF
//! with its FTF sidebands for a ball defect (E26), 1X for unbalance (E24), 2VC/2BPFO for the
//! study's outer-race defect. Each model's response is a line spectrum on its own bases (E27);
//! different bases can share a frequency (`8·FTF = VC`, `Nb·1X − VC = BPFI`), so lines are
//! matched by frequency, not by their integer vectors.
//!
//! The rule ([`telling_lines`]): a line of model `i` in direction `x` or `y` tells `i` from the
//! others when
//! - its amplitude is at least `floor` (in `i`'s length unit, δ0 for a positive clearance), and
//! - at that frequency (matched to [`FREQUENCY_MATCH_RELATIVE`]) every other model either has no
//!   line or one at most `amplitude / ratio` in the same direction (amplitudes compared in
//!   metres, so models with different clearances compare physically).

use super::spectrum::Direction;

/// Two lines of different models are at the same frequency when they agree to this relative
/// tolerance: the frequencies are exact integer combinations of bases computed from one
/// kinematics, so they agree to round-off (~1e-14) or differ by at least the smallest
/// combination frequency, far above 1e-9.
pub const FREQUENCY_MATCH_RELATIVE: f64 = 1e-9;
/// Default presence floor of a telling line, in δ0 (MODEL.md §5 drops terms below 1e-3 when
/// printing a solution; a line below it is not a feature a measurement would show).
pub const DEFAULT_FLOOR: f64 = 1e-3;
/// Default ratio by which a telling line must exceed every other model's line at its
/// frequency (3×, ≈ 10 dB: clear of the scatter of a measured spectrum).
pub const DEFAULT_RATIO: f64 = 3.0;

/// One line of a model's response.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line {
    /// Frequency \[Hz\], > 0.
    pub frequency_hz: f64,
    /// Amplitudes `√(cos² + sin²)` in x and y, in the model's length unit.
    pub amplitude: [f64; 2],
}

/// One model's lines and its length unit \[m\].
#[derive(Debug, Clone, PartialEq)]
pub struct ModelLines {
    /// The lines, any order.
    pub lines: Vec<Line>,
    /// The length unit of the amplitudes \[m\] (δ0).
    pub length_scale_m: f64,
}

/// A line that tells its model from the others.
#[derive(Debug, Clone, PartialEq)]
pub struct Telling {
    /// Index of the line in its model's `lines`.
    pub line: usize,
    /// The direction that qualifies (the one with the larger ratio when both do).
    pub direction: Direction,
    /// Its amplitude in that direction (the model's unit).
    pub amplitude: f64,
    /// The largest amplitude any other model has at that frequency in that direction,
    /// converted to this model's unit; 0 when no other model has the line.
    pub others_amplitude: f64,
    /// The other model with that largest amplitude (`None` when no other model has the line).
    pub closest_model: Option<usize>,
    /// `amplitude / others_amplitude` (`None` when no other model has the line).
    pub ratio: Option<f64>,
}

fn same_frequency(a: f64, b: f64) -> bool {
    (a - b).abs() <= FREQUENCY_MATCH_RELATIVE * a.abs().max(b.abs())
}

/// Per model, its telling lines (rule of the module docs), largest amplitude first. Lines with
/// a non-finite frequency or amplitude are skipped; a non-positive `length_scale_m` is treated
/// as 1.
pub fn telling_lines(models: &[ModelLines], floor: f64, ratio: f64) -> Vec<Vec<Telling>> {
    let scale = |m: &ModelLines| {
        if m.length_scale_m.is_finite() && m.length_scale_m > 0.0 {
            m.length_scale_m
        } else {
            1.0
        }
    };
    // Every model's lines sorted by frequency, for a binary search of a frequency's matches.
    let sorted: Vec<Vec<Line>> = models
        .iter()
        .map(|m| {
            let mut l: Vec<Line> = m
                .lines
                .iter()
                .copied()
                .filter(|l| l.frequency_hz.is_finite())
                .collect();
            l.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
            l
        })
        .collect();
    // The largest amplitude [m] of model `j` at `f` in direction `d`, if it has a line there.
    let at = |j: usize, f: f64, d: usize| -> Option<f64> {
        let l = &sorted[j];
        let lo = f * (1.0 - 2.0 * FREQUENCY_MATCH_RELATIVE);
        let start = l.partition_point(|x| x.frequency_hz < lo);
        l[start..]
            .iter()
            .take_while(|x| x.frequency_hz <= f * (1.0 + 2.0 * FREQUENCY_MATCH_RELATIVE))
            .filter(|x| same_frequency(x.frequency_hz, f))
            .map(|x| x.amplitude[d] * scale(&models[j]))
            .filter(|a| a.is_finite())
            .reduce(f64::max)
    };
    models
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let si = scale(m);
            let mut out: Vec<Telling> = Vec::new();
            for (li, line) in m.lines.iter().enumerate() {
                if !(line.frequency_hz.is_finite() && line.frequency_hz > 0.0) {
                    continue;
                }
                let mut best: Option<Telling> = None;
                for (d, direction) in [(0, Direction::X), (1, Direction::Y)] {
                    let a = line.amplitude[d];
                    if !(a.is_finite() && a >= floor) {
                        continue;
                    }
                    let mut others = 0.0;
                    let mut closest = None;
                    for j in (0..models.len()).filter(|&j| j != i) {
                        if let Some(o) = at(j, line.frequency_hz, d) {
                            if closest.is_none() || o / si > others {
                                others = o / si;
                                closest = Some(j);
                            }
                        }
                    }
                    if closest.is_some() && a < ratio * others {
                        continue;
                    }
                    let r = closest.map(|_| a / others);
                    let t = Telling {
                        line: li,
                        direction,
                        amplitude: a,
                        others_amplitude: others,
                        closest_model: closest,
                        ratio: r,
                    };
                    // Absent elsewhere (∞) beats any finite ratio.
                    let key = |t: &Telling| t.ratio.unwrap_or(f64::INFINITY);
                    if best.as_ref().is_none_or(|b| key(&t) > key(b)) {
                        best = Some(t);
                    }
                }
                out.extend(best);
            }
            out.sort_by(|a, b| b.amplitude.total_cmp(&a.amplitude));
            out
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(f: f64, x: f64, y: f64) -> Line {
        Line {
            frequency_hz: f,
            amplitude: [x, y],
        }
    }

    fn model(lines: Vec<Line>, scale: f64) -> ModelLines {
        ModelLines {
            lines,
            length_scale_m: scale,
        }
    }

    #[test]
    fn absent_or_three_times_larger_lines_tell_a_model() {
        let a = model(
            vec![
                line(100.0, 0.5, 0.5),    // shared, equal: tells nobody
                line(200.0, 0.31, 0.0),   // 3.1× b's 0.1 in x: tells a
                line(300.0, 0.02, 0.0),   // absent from b: tells a
                line(400.0, 0.0009, 0.0), // below the floor
            ],
            1.0,
        );
        // b's 200 Hz line differs from a's by 5e-10 relative: the same line.
        let b = model(
            vec![line(100.0, 0.5, 0.5), line(200.0 * (1.0 + 5e-10), 0.1, 0.0)],
            1.0,
        );
        let t = telling_lines(&[a, b], 1e-3, 3.0);
        assert_eq!(t[0].len(), 2, "{:?}", t[0]);
        assert_eq!(t[0][0].line, 1);
        assert!((t[0][0].ratio.unwrap() - 3.1).abs() < 1e-12);
        assert_eq!(t[0][0].closest_model, Some(1));
        assert_eq!(t[0][1].line, 2);
        assert_eq!(t[0][1].ratio, None);
        assert!(t[1].is_empty(), "{:?}", t[1]);
    }

    #[test]
    fn amplitudes_compare_in_metres_and_per_direction() {
        // a: 0.31 δ0 with δ0 = 1 µm; b: 0.2 in its δ0 = 0.5 µm, i.e. 0.1 µm: a is 3.1× b in x.
        let a = model(vec![line(50.0, 0.31, 0.01)], 1e-6);
        let b = model(vec![line(50.0, 0.2, 0.5)], 0.5e-6);
        let t = telling_lines(&[a, b], 1e-3, 3.0);
        assert_eq!(t[0].len(), 1);
        assert_eq!(t[0][0].direction, Direction::X);
        assert!((t[0][0].others_amplitude - 0.1).abs() < 1e-12);
        // b tells itself in y: 0.25 µm against a's 0.01 µm.
        assert_eq!(t[1].len(), 1);
        assert_eq!(t[1][0].direction, Direction::Y);
        assert!((t[1][0].ratio.unwrap() - 25.0).abs() < 1e-9);
        // Frequencies 2e-9 apart relative are different lines: each is absent from the other.
        let a = model(vec![line(50.0, 0.3, 0.0)], 1.0);
        let b = model(vec![line(50.0 * (1.0 + 2e-9), 0.3, 0.0)], 1.0);
        let t = telling_lines(&[a, b], 1e-3, 3.0);
        assert_eq!((t[0][0].ratio, t[1][0].ratio), (None, None));
    }

    #[test]
    fn the_largest_other_model_decides() {
        let a = model(vec![line(10.0, 1.0, 0.0)], 1.0);
        let b = model(vec![line(10.0, 0.1, 0.0)], 1.0);
        let c = model(vec![line(10.0, 0.4, 0.0)], 1.0);
        let t = telling_lines(&[a.clone(), b.clone(), c.clone()], 1e-3, 3.0);
        // 1.0 / 0.4 = 2.5 < 3: a is not told by it, though 10× b.
        assert!(t[0].is_empty());
        let t = telling_lines(&[a, b, c], 1e-3, 2.0);
        assert_eq!(t[0][0].closest_model, Some(2));
    }
}
