//! The printed tables: a solution with its Fourier expression ([`print_solution`]), a sweep's
//! folds, jumps and resonance peaks beside the linearised estimates (E17–E20,
//! [`print_summary`]) and the characteristic frequencies (E1–E5, [`print_frequencies`]).

use crate::api::ops::SweepSummaryJson;
use crate::api::{FrequenciesJson, SolveResponse};

/// A sweep's summary: folds, jumps, the resonance peaks beside the linearised estimates.
pub(crate) fn print_summary(s: &SweepSummaryJson) {
    print!("{}", summary_text(s));
}

/// The text of [`print_summary`]: for a multi-base sweep (`multi_base`), its line resonances
/// (a line's amplitude peaking against speed, beside the nearer natural frequency) and the
/// speed intervals where the passes differ, in place of the d = 1 harmonic peaks it has none of.
pub(crate) fn summary_text(s: &SweepSummaryJson) -> String {
    use std::fmt::Write;
    let mut o = String::new();
    if !s.period_switches.is_empty() {
        o.push_str("\nperiod switches:\n");
        for p in &s.period_switches {
            let _ = writeln!(
                o,
                "  {:<4} {:>8.1} rpm: period {} -> {}: {}",
                p.direction, p.speed_rpm, p.from_period, p.to_period, p.reason
            );
        }
    }
    if !s.folds.is_empty() {
        let f: Vec<String> = s
            .folds
            .iter()
            .map(|f| format!("{:.1} ({})", f.speed_rpm, f.direction))
            .collect();
        let _ = writeln!(o, "\nfolds: {}", f.join(", "));
    }
    if !s.jumps.is_empty() {
        o.push_str("\njumps:\n");
        for j in &s.jumps {
            let _ = writeln!(o, "  {:<4} {:>8.1} -> {:>8.1} rpm, largest amplitude {:.3} -> {:.3} ({} periods integrated)",
                j.direction, j.from_rpm, j.to_rpm, j.amplitude_before, j.amplitude_after, j.periods_integrated);
        }
    }
    if let Some(m) = &s.multi_base {
        if !m.hysteresis.is_empty() {
            o.push_str("\nhysteresis (the up and down passes differ):\n");
            for h in &m.hysteresis {
                let _ = writeln!(
                    o,
                    "  {:>8.1} .. {:>8.1} rpm, largest RMS difference {:.4}",
                    h.from_rpm, h.to_rpm, h.max_difference
                );
            }
        }
        let _ = writeln!(
            o,
            "\nline resonances (a line's amplitude peaking against speed) beside the nearer linearised mode (E18):"
        );
        if m.resonances.is_empty() {
            o.push_str("  none (no line peaks at 3× its median over a pass and at least 1e-3)\n");
        } else {
            let _ = writeln!(
                o,
                "  {:<4} {:>9} {:<18} {:>9} {:>4} {:>9} {:>5} {:>10}",
                "pass", "rpm", "line", "Hz", "dir", "|amp|", "mode", "natural Hz"
            );
            for r in &m.resonances {
                let _ = writeln!(
                    o,
                    "  {:<4} {:>9.1} {:<18} {:>9.2} {:>4} {:>9.4} {:>5} {:>10.2}",
                    r.pass,
                    r.speed_rpm,
                    r.label,
                    r.line_hz,
                    r.direction,
                    r.amplitude,
                    r.mode,
                    r.natural_hz
                );
            }
        }
    } else {
        let _ = writeln!(
            o,
            "\nresonance peaks (nonlinear, on the stable branch) beside the linearised estimate (E20):"
        );
        let _ = writeln!(
            o,
            "  {:<4} {:>9} {:>4} {:>3} {:<14} {:>9} {:>10} {:>8}",
            "pass", "rpm", "dir", "k", "kind", "|amp|", "linear", "at fold"
        );
        for r in &s.resonances {
            let _ = writeln!(
                o,
                "  {:<4} {:>9.1} {:>4} {:>3} {:<14} {:>9.4} {:>10.1} {:>8}",
                r.pass,
                r.speed_rpm,
                r.direction,
                r.harmonic,
                r.kind,
                r.amplitude,
                r.linear_rpm,
                r.at_fold
            );
        }
    }
    for l in &s.linear_estimates {
        let _ = writeln!(o, "linearised {}: k = {:.4e} N/m, f_n = {:.2} Hz, primary {:.1} rpm, 2x {:.1} rpm, 3x {:.1} rpm",
            l.direction, l.mean_stiffness_n_per_m, l.natural_hz, l.primary_rpm, l.superharmonic_rpm[0], l.superharmonic_rpm[1]);
    }
    o
}

/// A table cell of `width` with `prec` decimals: `-` where the value is absent or not finite
/// (a sweep point without a converged answer has no multiplier; a failed one no amplitudes).
pub(crate) fn cell(v: Option<f64>, width: usize, prec: usize) -> String {
    match v.filter(|x| x.is_finite()) {
        Some(x) => format!("{x:>width$.prec$}"),
        None => format!("{:>width$}", "-"),
    }
}

/// A Fourier series as the study prints it: `X(t) = mean ± a cos(kΩt) ± b sin(kΩt) …`.
fn expression(name: &str, s: &crate::api::Series) -> String {
    // Terms below 1e-3 are dropped, as the study prints its solutions.
    let mut out = format!("{name}(t) = {:.4}", s.mean);
    for (k, (a, b)) in s.cos.iter().zip(&s.sin).enumerate() {
        let h = k + 1;
        let arg = if h == 1 {
            "Ωt".to_string()
        } else {
            format!("{h}Ωt")
        };
        for (v, f) in [(a, "cos"), (b, "sin")] {
            if v.abs() >= 1e-3 {
                let sign = if *v < 0.0 { '−' } else { '+' };
                out.push_str(&format!(" {sign} {:.4} {f}({arg})", v.abs()));
            }
        }
    }
    out
}

/// A steady state: status, the Fourier expressions, the harmonic amplitudes, the truncation
/// estimate, stability and the characteristic frequencies.
pub(crate) fn print_solution(r: &SolveResponse, unit: &str) {
    let status = if r.converged {
        "converged"
    } else {
        "NOT converged"
    };
    println!(
        "{status} ({}) in {} iterations ({} in all, route {}), residual {:.2e}, method {}",
        r.termination, r.iterations, r.total_iterations, r.route, r.residual_norm, r.method
    );
    let vc = if r.period > 1 {
        format!("VC/{}", r.period)
    } else {
        "VC".to_string()
    };
    if r.bases.len() > 1 {
        print_lines(r, unit);
    } else {
        print_harmonics(r, unit, &vc);
    }
    if let Some(te) = r.truncation_estimate {
        let hint = if te > 1e-2 {
            " — too few harmonics here: raise --harmonics"
        } else {
            ""
        };
        println!("\ntruncation estimate {te:.1e} (what harmonics above K would add){hint}");
    }
    if let Some(st) = &r.stability {
        println!(
            "\nstability: {} (max |Floquet multiplier| = {:.5})",
            if st.stable { "stable" } else { "UNSTABLE" },
            st.max_floquet_multiplier
        );
    }
    println!();
    print_frequency_table(&r.frequencies);
}

/// The one-base answer: the Fourier expressions and the table of harmonics of the fundamental.
fn print_harmonics(r: &SolveResponse, unit: &str, vc: &str) {
    println!(
        "speed {} rpm, fundamental Ω/2π = {vc} = {:.3} Hz; displacements in units of {} = {:.3e} m\n",
        r.speed_rpm, r.fundamental_hz, unit, r.length_scale_m
    );
    println!("{}", expression("X", &r.coefficients.x));
    println!("{}\n", expression("Y", &r.coefficients.y));
    println!(
        "{:>3} {:>10} {:>10} {:>10}",
        "k", "f [Hz]", "|X_k|", "|Y_k|"
    );
    for k in 0..r.harmonics {
        let ax = r.coefficients.x.cos[k].hypot(r.coefficients.x.sin[k]);
        let ay = r.coefficients.y.cos[k].hypot(r.coefficients.y.sin[k]);
        println!(
            "{:>3} {:>10.3} {:>10.4} {:>10.4}",
            k + 1,
            (k + 1) as f64 * r.fundamental_hz,
            ax,
            ay
        );
    }
}

/// Lines of a quasi-periodic answer listed (the largest, in frequency order).
const MAX_LISTED_LINES: usize = 24;

/// A multi-base answer (MODEL.md E27): its bases, mean, and its largest lines with their
/// combination labels.
fn print_lines(r: &SolveResponse, unit: &str) {
    let bases: Vec<String> = r
        .bases
        .iter()
        .map(|b| format!("{} = {:.3} Hz", b.name, b.hz))
        .collect();
    println!(
        "speed {} rpm, bases {}; displacements in units of {} = {:.3e} m\n",
        r.speed_rpm,
        bases.join(", "),
        unit,
        r.length_scale_m
    );
    println!("mean X = {:.4}, mean Y = {:.4}\n", r.mean.x, r.mean.y);
    let mut lines: Vec<_> = r.lines.iter().collect();
    lines.sort_by(|a, b| {
        let m = |l: &crate::api::LineJson| l.amplitude.x.max(l.amplitude.y);
        m(b).total_cmp(&m(a))
    });
    let shown = lines.len().min(MAX_LISTED_LINES);
    let mut top: Vec<_> = lines[..shown].to_vec();
    top.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
    println!(
        "{:>14} {:>10} {:>10} {:>10}  line",
        "k", "f [Hz]", "|X|", "|Y|"
    );
    for l in top {
        let k: Vec<String> = l.k.iter().map(|v| v.to_string()).collect();
        println!(
            "{:>14} {:>10.3} {:>10.4} {:>10.4}  {}",
            format!("[{}]", k.join(",")),
            l.frequency_hz,
            l.amplitude.x,
            l.amplitude.y,
            l.label
        );
    }
    if lines.len() > shown {
        println!(
            "({} smaller lines not listed; --json has them all)",
            lines.len() - shown
        );
    }
}

/// The cage ratio and the characteristic frequencies.
pub(crate) fn print_frequencies(f: &FrequenciesJson) {
    println!("cage ratio B = {:.6} ({})", f.cage_ratio, f.cage_ratio_form);
    print_frequency_table(f);
}

/// The characteristic frequencies in Hz and as orders of the shaft speed.
fn print_frequency_table(f: &FrequenciesJson) {
    println!("{:<6} {:>10} {:>8}", "", "Hz", "order");
    let order = |hz: f64| {
        if f.shaft_hz > 0.0 {
            hz / f.shaft_hz
        } else {
            0.0
        }
    };
    for (n, hz) in [
        ("1X", f.shaft_hz),
        ("FTF", f.cage_hz),
        ("VC", f.vc_hz),
        ("BPFO", f.bpfo_hz),
        ("BPFI", f.bpfi_hz),
        ("BSF", f.bsf_hz),
    ] {
        println!("{n:<6} {hz:>10.3} {:>8.4}", order(hz));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::api::ops::{HysteresisJson, LineResonanceJson, MultiBaseSummaryJson};

    #[test]
    fn a_missing_or_non_finite_cell_is_a_dash() {
        assert_eq!(cell(Some(0.92491), 8, 4), "  0.9249");
        assert_eq!(cell(None, 8, 4), "       -");
        assert_eq!(cell(Some(f64::NAN), 8, 4), "       -");
    }

    #[test]
    fn a_multi_base_summary_lists_its_line_resonances_and_hysteresis() {
        let mut s = SweepSummaryJson {
            multi_base: Some(MultiBaseSummaryJson {
                resonances: vec![LineResonanceJson {
                    pass: "up".into(),
                    speed_rpm: 3520.0,
                    label: "BPFI−1X".into(),
                    k: vec![-1, 8],
                    line_hz: 181.25,
                    direction: "x".into(),
                    amplitude: 0.0123,
                    mode: "x".into(),
                    natural_hz: 179.99,
                }],
                hysteresis: vec![HysteresisJson {
                    from_rpm: 1200.0,
                    to_rpm: 1250.0,
                    max_difference: 0.31,
                }],
            }),
            ..Default::default()
        };
        let t = summary_text(&s);
        let row = t
            .lines()
            .find(|l| l.contains("BPFI−1X"))
            .unwrap_or_else(|| panic!("no line-resonance row in:\n{t}"));
        for w in ["up", "3520.0", "181.25", "0.0123", "179.99"] {
            assert!(row.contains(w), "{w} missing from {row:?}");
        }
        assert!(
            t.contains("1200.0 ..   1250.0 rpm, largest RMS difference 0.3100"),
            "{t}"
        );
        // No d = 1 harmonic-peak header for a multi-base sweep.
        assert!(!t.contains("at fold"), "{t}");
        // Without resonances, the section says so instead of an empty table.
        s.multi_base.as_mut().unwrap().resonances.clear();
        assert!(summary_text(&s).contains("  none ("));
    }
}
