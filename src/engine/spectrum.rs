//! Spectra and defect indicators, MODEL.md §7, labelled with the characteristic frequencies of
//! §1 (E1–E5).
//!
//! Three ways to a [`Spectrum`]:
//! - [`line_spectrum`]: straight from a harmonic-balance [`Solution`] (E13). The response is
//!   periodic with the fundamental `Ω = ω_vc` (E3, §4), so its spectrum is a set of exact lines
//!   at `k·VC`, `k = 1..K`, of height `√(a_k² + b_k²)`.
//! - [`signal_spectrum`]: the windowed FFT of a sampled time series (measured, or simulated),
//!   single-sided and amplitude-correct, with interpolated peaks.
//! - [`compare`]: the study's indicator (§7): VC and BPFO coincide (E4), so the amplitude at the
//!   basic BPFO cannot tell a defect; the second harmonic `2VC/2BPFO`, healthy against
//!   defective at the same speed, can.
//!
//! Peaks are named by [`label_frequency`] (`1X`…`10X`, `FTF`, `VC/BPFO`, `2VC/2BPFO`…`16VC/16BPFO`,
//! `BPFI`, `2BPFI`, `BSF`, `2BSF`).
//!
//! Amplitude convention: a sinusoid `A·cos(2πft + φ)` shows a peak of height `A` (not `A/√2`,
//! not peak-to-peak).

use super::error::{EngineError, Result};
use super::kinematics::Frequencies;
use super::model::{validate_speed, Bearing};
use super::solve::Solution;
use rustfft::num_complex::Complex;
use rustfft::FftPlanner;
use std::f64::consts::PI;

/// Highest shaft harmonic `kX` that [`label_frequency`] names.
pub const MAX_SHAFT_ORDER: u32 = 10;
/// Highest harmonic `kVC/kBPFO` that [`label_frequency`] names.
pub const MAX_VC_HARMONIC: u32 = 16;
/// Fewest samples [`signal_spectrum`] accepts per direction.
pub const MIN_SIGNAL_SAMPLES: usize = 16;
/// Most samples [`signal_spectrum`] accepts per direction (2^22: 256 s at 16384 Hz).
pub const MAX_SIGNAL_SAMPLES: usize = 1 << 22;
/// Largest magnitude of a signal sample: the spectra's sums of squares and window gains stay
/// finite far below `f64::MAX` (any physical unit fits).
pub const MAX_SIGNAL_ABS: f64 = 1e100;
/// A local maximum of a signal spectrum is a peak when its bin is at least this fraction of the
/// largest bin of the same direction (1 %, i.e. −40 dB).
pub const SIGNAL_PEAK_RELATIVE: f64 = 0.01;
/// At most this many peaks (the largest) are reported per direction of a signal spectrum.
pub const MAX_SIGNAL_PEAKS: usize = 32;
/// A signal-spectrum peak is labelled when it lies within `max(SIGNAL_LABEL_BINS · resolution,
/// SIGNAL_LABEL_RELATIVE · f)` of a characteristic frequency.
pub const SIGNAL_LABEL_BINS: f64 = 2.0;
/// Relative floor of the label tolerance of signal peaks (0.5 %: the usual uncertainty of a
/// speed reading; it matters only above 400 bins, i.e. at high orders).
pub const SIGNAL_LABEL_RELATIVE: f64 = 0.005;
/// A line of a [`line_spectrum`] is a peak when its amplitude is at least
/// `LINE_PEAK_FLOOR · max(1, largest line)`: MODEL.md §5 drops terms below 1e-3 when printing a
/// solution; for large orbits (|X1| > 1) the floor becomes relative (1e-3 of the largest line).
pub const LINE_PEAK_FLOOR: f64 = 1e-3;
/// Relative label tolerance of lines: they sit exactly on `k·VC`, so only round-off is allowed.
pub const LINE_LABEL_RELATIVE: f64 = 1e-6;

/// A response direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Direction {
    /// Horizontal, `x`.
    X,
    /// Vertical, `y` (gravity along −y).
    Y,
}

impl Direction {
    /// Stable lower-case name for the API (`"x"`, `"y"`).
    pub fn as_str(self) -> &'static str {
        match self {
            Direction::X => "x",
            Direction::Y => "y",
        }
    }

    /// The index used by [`Solution::direction`]: 0 for X, 1 for Y.
    pub fn index(self) -> usize {
        match self {
            Direction::X => 0,
            Direction::Y => 1,
        }
    }
}

/// One spectral peak.
#[derive(Debug, Clone, PartialEq)]
pub struct Peak {
    /// Frequency \[Hz\] (interpolated between bins for a signal spectrum, exact for a line).
    pub frequency_hz: f64,
    /// Amplitude, in the units of the spectrum it belongs to (see [`Spectrum`]).
    pub amplitude: f64,
    /// The direction whose spectrum it is in.
    pub direction: Direction,
    /// The characteristic frequency it sits on ([`label_frequency`]), if any.
    pub label: Option<String>,
}

/// A single-sided, amplitude-correct amplitude spectrum of both directions.
///
/// Units: a [`line_spectrum`] is in the solution's length unit (`nondim.length_scale_m`, i.e.
/// displacement/δ0 for a positive clearance, like the API's coefficients); a
/// [`signal_spectrum`] is in the unit of the samples.
#[derive(Debug, Clone, PartialEq)]
pub struct Spectrum {
    /// Frequency of each entry \[Hz\]: `k·VC`, `k = 1..K` for lines; the FFT bins `k·fs/n`,
    /// `k = 0..=n/2`, for a signal.
    pub frequency_hz: Vec<f64>,
    /// Amplitude of the horizontal direction at each frequency.
    pub x: Vec<f64>,
    /// Amplitude of the vertical direction at each frequency.
    pub y: Vec<f64>,
    /// Peaks: X first, then Y; each direction by increasing frequency.
    pub peaks: Vec<Peak>,
    /// Spacing of `frequency_hz` \[Hz\]: `fs/n` for a signal, the fundamental VC for lines.
    pub resolution_hz: f64,
}

/// The FFT window of [`signal_spectrum`]. All are periodic ("DFT-even") cosine sums.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Window {
    /// Hann, `½ − ½cos(2πi/n)`: the default; sidelobes −31 dB falling 18 dB/octave.
    #[default]
    Hann,
    /// Five-term flat-top (the ISO 18431-2 / MATLAB `flattopwin` coefficients): the least
    /// scalloping, wide main lobe (±5 bins).
    FlatTop,
    /// No window. Leakage falls only as 1/f: use it for signals holding an integer number of
    /// periods of every component, or expect spurious side peaks.
    Rectangular,
}

impl Window {
    /// Stable lower-case name for the API (`"hann"`, `"flat_top"`, `"rectangular"`).
    pub fn as_str(self) -> &'static str {
        match self {
            Window::Hann => "hann",
            Window::FlatTop => "flat_top",
            Window::Rectangular => "rectangular",
        }
    }

    /// Coefficients `a_m` of `w_i = Σ_m (−1)^m a_m cos(2π m i/n)`.
    fn terms(self) -> &'static [f64] {
        match self {
            Window::Hann => &[0.5, 0.5],
            Window::FlatTop => &[
                0.215_578_95,
                0.416_631_58,
                0.277_263_158,
                0.083_578_947,
                0.006_947_368,
            ],
            Window::Rectangular => &[1.0],
        }
    }

    /// The `n` window samples.
    pub fn samples(self, n: usize) -> Vec<f64> {
        let a = self.terms();
        let nf = n as f64;
        (0..n)
            .map(|i| {
                let phase = 2.0 * PI * i as f64 / nf;
                a.iter()
                    .enumerate()
                    .map(|(m, am)| sign(m) * am * (m as f64 * phase).cos())
                    .sum()
            })
            .collect()
    }

    /// Coherent gain `Σw/n` (`a_0` for these windows): the factor a windowed sinusoid's bin is
    /// scaled by when it sits exactly on the bin.
    pub fn coherent_gain(self) -> f64 {
        self.terms()[0]
    }

    /// `|W(ν)| / W(0)`: the window's normalised spectral kernel at `ν` bins from a tone, for
    /// length `n` (exact, from the Dirichlet kernel; 1 at `ν = 0`).
    pub fn kernel(self, nu: f64, n: usize) -> f64 {
        let a = self.terms();
        let mut w = Complex::new(a[0], 0.0) * dirichlet(nu, n);
        for (m, am) in a.iter().enumerate().skip(1) {
            let mf = m as f64;
            w += (dirichlet(nu - mf, n) + dirichlet(nu + mf, n)) * (0.5 * sign(m) * am);
        }
        w.norm() / (a[0] * n as f64)
    }
}

fn sign(m: usize) -> f64 {
    if m.is_multiple_of(2) {
        1.0
    } else {
        -1.0
    }
}

/// `D(μ) = Σ_{i<n} e^{−2πiμi/n} = e^{−iπμ(n−1)/n} sin(πμ)/sin(πμ/n)` (μ in bins, |μ| < n).
fn dirichlet(mu: f64, n: usize) -> Complex<f64> {
    let nf = n as f64;
    let den = (PI * mu / nf).sin();
    let mag = if den.abs() < 1e-300 || mu.abs() < 1e-12 {
        nf
    } else {
        (PI * mu).sin() / den
    };
    Complex::from_polar(mag, -PI * mu * (nf - 1.0) / nf)
}

/// Names the characteristic frequency that `f_hz` sits on, within `tolerance_hz`.
///
/// Candidates, in order of precedence: `VC/BPFO`, `2VC/2BPFO`, … `16VC/16BPFO` (VC and BPFO
/// coincide by E4, so they carry one label), then the shaft harmonics `1X` … `10X`, then `FTF`,
/// `BPFI`, `2BPFI`, `BSF`, `2BSF`. The closest candidate within the tolerance (inclusive) wins;
/// when two candidates are equally close (they coincide, e.g. `3X` and `VC` for a bearing with
/// `Nb·B = 3`), the one earlier in that order wins, so the varying-compliance family, the point
/// of the study, is never hidden behind a shaft harmonic.
///
/// Returns `None` when nothing is within the tolerance, and for a non-finite or non-positive
/// `f_hz` or a non-finite or negative `tolerance_hz`. Candidates that are not positive and
/// finite (e.g. at zero speed) are skipped.
pub fn label_frequency(freqs: &Frequencies, f_hz: f64, tolerance_hz: f64) -> Option<String> {
    if !(f_hz.is_finite() && f_hz > 0.0 && tolerance_hz.is_finite() && tolerance_hz >= 0.0) {
        return None;
    }
    let mut best: Option<(f64, String)> = None;
    let mut consider = |fc: f64, name: &dyn Fn() -> String| {
        if !(fc.is_finite() && fc > 0.0) {
            return;
        }
        let dist = (f_hz - fc).abs();
        if dist <= tolerance_hz && best.as_ref().is_none_or(|(d, _)| dist < *d) {
            best = Some((dist, name()));
        }
    };
    for k in 1..=MAX_VC_HARMONIC {
        let kf = f64::from(k);
        consider(kf * freqs.vc_hz, &|| {
            if k == 1 {
                "VC/BPFO".to_string()
            } else {
                format!("{k}VC/{k}BPFO")
            }
        });
    }
    for k in 1..=MAX_SHAFT_ORDER {
        consider(f64::from(k) * freqs.shaft_hz, &|| format!("{k}X"));
    }
    consider(freqs.cage_hz, &|| "FTF".to_string());
    consider(freqs.bpfi_hz, &|| "BPFI".to_string());
    consider(2.0 * freqs.bpfi_hz, &|| "2BPFI".to_string());
    consider(freqs.bsf_hz, &|| "BSF".to_string());
    consider(2.0 * freqs.bsf_hz, &|| "2BSF".to_string());
    best.map(|(_, name)| name)
}

/// Per-direction harmonic amplitudes `√(cos² + sin²)`, k = 1..K, or `None` when the solution's
/// coefficient vector does not have the layout its `harmonics` promise (so nothing can panic).
fn solution_amplitudes(sol: &Solution) -> Option<[Vec<f64>; 2]> {
    let per = sol.harmonics.checked_mul(2)?.checked_add(1)?;
    if sol.coefficients.len() != per.checked_mul(2)? {
        return None;
    }
    Some([sol.amplitudes(0), sol.amplitudes(1)])
}

/// The solution's fundamental \[Hz\]: `nondim.omega / 2π`, or VC from the kinematics when that is
/// not a positive finite number.
fn fundamental_hz(sol: &Solution, freqs: &Frequencies) -> f64 {
    let f = sol.nondim.omega / (2.0 * PI);
    if f.is_finite() && f > 0.0 {
        f
    } else {
        freqs.vc_hz
    }
}

/// The line spectrum of a harmonic-balance solution (MODEL.md §7 from E13).
///
/// Lines at `k·f1`, `k = 1..K`, where `f1 = sol.nondim.omega/2π` is the solution's fundamental
/// (VC, E3; VC/ν for a period-ν orbit, E30, whose lines off the VC harmonics are labelled
/// `VC/2`, `3VC/2`, `VC/3`, … by [`super::period::fractional_label`]); heights `√(cos_k² + sin_k²)` in the solution's length unit
/// (`sol.nondim.length_scale_m`: displacement/δ0 for a positive clearance, as in the API's
/// coefficients; multiply by `length_scale_m` for metres). The mean (DC) is not a line.
///
/// Peaks: every line of at least [`LINE_PEAK_FLOOR`]`·max(1, largest line of either
/// direction)`, labelled by [`label_frequency`] with the characteristic frequencies of
/// `bearing` at `speed_rpm` and a tolerance of [`LINE_LABEL_RELATIVE`] of the line's frequency
/// (lines are exact). `resolution_hz` is `f1`.
///
/// Never fails: a solution whose coefficient vector does not match its `harmonics` gives an
/// empty spectrum; a bad speed only makes the labels `None`.
pub fn line_spectrum(sol: &Solution, bearing: &Bearing, speed_rpm: f64) -> Spectrum {
    let freqs = Frequencies::new(bearing, speed_rpm);
    let f1 = fundamental_hz(sol, &freqs);
    let [ax, ay] = solution_amplitudes(sol).unwrap_or_default();
    let frequency_hz: Vec<f64> = (1..=ax.len()).map(|k| k as f64 * f1).collect();
    // A period-ν orbit (E30): harmonic h of VC/ν that is not a harmonic of VC is a fraction of
    // VC and named as one (`VC/2`, `3VC/2`, `VC/3`, …); the others are labelled as usual.
    let nu = sol.nondim.period;
    let largest = ax
        .iter()
        .chain(&ay)
        .copied()
        .filter(|a| a.is_finite())
        .fold(0.0, f64::max);
    let threshold = LINE_PEAK_FLOOR * largest.max(1.0);
    let mut peaks = Vec::new();
    for (direction, amps) in [(Direction::X, &ax), (Direction::Y, &ay)] {
        for (h, (f, a)) in frequency_hz.iter().zip(amps.iter()).enumerate() {
            if a.is_finite() && *a >= threshold && *a > 0.0 {
                peaks.push(Peak {
                    frequency_hz: *f,
                    amplitude: *a,
                    direction,
                    label: super::period::fractional_label(h + 1, nu)
                        .or_else(|| label_frequency(&freqs, *f, LINE_LABEL_RELATIVE * f)),
                });
            }
        }
    }
    Spectrum {
        frequency_hz,
        x: ax,
        y: ay,
        peaks,
        resolution_hz: f1,
    }
}

fn check_signal(field: &str, v: &[f64]) -> Result<()> {
    if v.len() < MIN_SIGNAL_SAMPLES || v.len() > MAX_SIGNAL_SAMPLES {
        return Err(EngineError::invalid(
            field,
            format!(
                "must have {MIN_SIGNAL_SAMPLES}..={MAX_SIGNAL_SAMPLES} samples, got {}",
                v.len()
            ),
        ));
    }
    if let Some((i, s)) = v.iter().enumerate().find(|(_, s)| !s.is_finite()) {
        return Err(EngineError::invalid(
            field,
            format!("must contain only finite numbers, got {s} at index {i}"),
        ));
    }
    if let Some((i, s)) = v.iter().enumerate().find(|(_, s)| s.abs() > MAX_SIGNAL_ABS) {
        return Err(EngineError::invalid(
            field,
            format!("samples must be within ±{MAX_SIGNAL_ABS:e}, got {s} at index {i}"),
        ));
    }
    Ok(())
}

/// Single-sided amplitude spectrum (length `n/2 + 1`) of `v` with its mean removed, windowed by
/// `w` (with `Σw = wsum`), and amplitude-correct for a sinusoid centred on a bin.
fn amplitude_spectrum(planner: &mut FftPlanner<f64>, v: &[f64], w: &[f64], wsum: f64) -> Vec<f64> {
    let n = v.len();
    let mean = v.iter().sum::<f64>() / n as f64;
    let mut buf: Vec<Complex<f64>> = v
        .iter()
        .zip(w)
        .map(|(s, wi)| Complex::new((s - mean) * wi, 0.0))
        .collect();
    planner.plan_fft_forward(n).process(&mut buf);
    let half = n / 2;
    buf.iter()
        .take(half + 1)
        .enumerate()
        .map(|(k, c)| {
            // DC and (even n) Nyquist have no mirror image; every other bin has one.
            let one_sided = if k == 0 || (n.is_multiple_of(2) && k == half) {
                1.0
            } else {
                2.0
            };
            one_sided * c.norm() / wsum
        })
        .collect()
}

/// A peak at bin `k` (1 ≤ k ≤ len−2) refined to `(bin offset, amplitude)` of an isolated tone.
///
/// First estimate: quadratic interpolation of the log-magnitude across the three bins `k−1, k,
/// k+1` (Gaussian interpolation). It is biased for these windows (worst case over the bin, by
/// 0.016 bin for Hann, 0.14 for flat-top, 0.17 for Rectangular), so it is then polished to the
/// offset `δ` at which the window's exact kernel reproduces the measured ratio of the peak bin
/// to its larger neighbour, `|W(1−δ)|/|W(δ)|` (monotone on `[0, ½]` for all three windows;
/// bisection from the first estimate's bracket). The amplitude is the bin divided by
/// `|W(δ)|/W(0)`, which removes the scalloping loss (up to 15 % for Hann, 36 % for Rectangular,
/// 0.11 % for flat-top). Exact for a single tone apart from the leakage of other
/// components and of the negative-frequency image.
fn refine_peak(amps: &[f64], k: usize, window: Window, n: usize) -> (f64, f64) {
    let (a, b, c) = (amps[k - 1], amps[k], amps[k + 1]);
    if b.is_nan() || b <= 0.0 {
        return (0.0, b);
    }
    let s = if c >= a { 1.0 } else { -1.0 };
    let neighbour = if c >= a { c } else { a };
    let ratio = (neighbour / b).clamp(0.0, 1.0);
    let g = |d: f64| window.kernel(1.0 - d, n) / window.kernel(d, n);
    // First estimate (quadratic in log magnitude), used to bracket the polish.
    let first = if a > 0.0 && c > 0.0 {
        let (la, lb, lc) = (a.ln(), b.ln(), c.ln());
        let den = la - 2.0 * lb + lc;
        if den < 0.0 {
            (0.5 * (la - lc) / den).abs().min(0.5)
        } else {
            0.0
        }
    } else {
        0.0
    };
    let delta = if ratio <= g(0.0) {
        0.0
    } else if ratio >= g(0.5) {
        0.5
    } else {
        // g is increasing on [0, 1/2]; start from a bracket around the first estimate.
        let (mut lo, mut hi) = (0.0, 0.5);
        let probe = first.clamp(0.0, 0.5);
        if g(probe) < ratio {
            lo = probe;
        } else {
            hi = probe;
        }
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if g(mid) < ratio {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    };
    let gain = window.kernel(delta, n);
    let amp = if gain > 0.0 { b / gain } else { b };
    (s * delta, amp)
}

/// Peaks of one direction's amplitude spectrum: local maxima (strictly above the lower
/// neighbour, at least the upper one) of at least [`SIGNAL_PEAK_RELATIVE`] of the largest bin
/// (DC excluded), the [`MAX_SIGNAL_PEAKS`] largest, refined by [`refine_peak`], labelled.
fn signal_peaks(
    amps: &[f64],
    direction: Direction,
    window: Window,
    n: usize,
    df: f64,
    freqs: &Frequencies,
) -> Vec<Peak> {
    let largest = amps.iter().skip(1).copied().fold(0.0, f64::max);
    if largest.is_nan() || largest <= 0.0 {
        return Vec::new();
    }
    let threshold = SIGNAL_PEAK_RELATIVE * largest;
    let mut bins: Vec<usize> = (1..amps.len().saturating_sub(1))
        .filter(|&k| amps[k] >= threshold && amps[k] > amps[k - 1] && amps[k] >= amps[k + 1])
        .collect();
    bins.sort_by(|&i, &j| amps[j].total_cmp(&amps[i]));
    bins.truncate(MAX_SIGNAL_PEAKS);
    let mut peaks: Vec<Peak> = bins
        .into_iter()
        .map(|k| {
            let (delta, amplitude) = refine_peak(amps, k, window, n);
            let f = (k as f64 + delta) * df;
            let tol = (SIGNAL_LABEL_BINS * df).max(SIGNAL_LABEL_RELATIVE * f);
            Peak {
                frequency_hz: f,
                amplitude,
                direction,
                label: label_frequency(freqs, f, tol),
            }
        })
        .collect();
    peaks.sort_by(|p, q| p.frequency_hz.total_cmp(&q.frequency_hz));
    peaks
}

/// The checks [`signal_spectrum`] makes of its signal (lengths, finite samples, sample rate),
/// on their own so that a caller can make them before queueing the work.
pub fn validate_signal(x: &[f64], y: &[f64], sample_rate_hz: f64) -> Result<()> {
    check_signal("signal.x", x)?;
    if y.len() != x.len() {
        return Err(EngineError::invalid(
            "signal.y",
            format!(
                "must have the same length as signal.x ({}), got {}",
                x.len(),
                y.len()
            ),
        ));
    }
    check_signal("signal.y", y)?;
    if !(sample_rate_hz.is_finite() && sample_rate_hz > 0.0) {
        return Err(EngineError::invalid(
            "signal.sample_rate_hz",
            format!("must be a finite number > 0, got {sample_rate_hz}"),
        ));
    }
    Ok(())
}

/// The amplitude spectrum of a sampled time series of both directions (MODEL.md §7).
///
/// Steps: remove each direction's mean; multiply by `window`; FFT (any length); single-sided
/// amplitudes `2|X_k|/Σw` (DC and Nyquist `|X_k|/Σw`), i.e. corrected by the window's coherent
/// gain, so a sinusoid of amplitude `A` centred on a bin shows height `A`. The arrays hold bins
/// `k = 0..=n/2` at `k·fs/n`; `resolution_hz = fs/n`.
///
/// Peaks per direction: local maxima of at least [`SIGNAL_PEAK_RELATIVE`] (1 %) of that
/// direction's largest bin (DC excluded), the [`MAX_SIGNAL_PEAKS`] (32) largest; each one's
/// frequency and amplitude are refined across the neighbouring bins (three-bin quadratic-log
/// interpolation polished against the window's exact kernel, so the amplitude is corrected
/// for scalloping as well), and it is labelled by [`label_frequency`] with the tolerance
/// `max(2·resolution, 0.5 %·f)` ([`SIGNAL_LABEL_BINS`], [`SIGNAL_LABEL_RELATIVE`]) using the
/// characteristic frequencies of `bearing` at `speed_rpm`.
///
/// Errors (`InvalidInput`): `signal.x` / `signal.y` with fewer than 16 or more than 2^22 samples
/// or a non-finite sample; `signal.y` of a different length from `signal.x`;
/// `signal.sample_rate_hz` not a positive finite number; `speed_rpm` outside [1, 100000];
/// an invalid bearing (`model.bearing.*`).
pub fn signal_spectrum(
    x: &[f64],
    y: &[f64],
    sample_rate_hz: f64,
    bearing: &Bearing,
    speed_rpm: f64,
    window: Window,
) -> Result<Spectrum> {
    validate_signal(x, y, sample_rate_hz)?;
    validate_speed("speed_rpm", speed_rpm)?;
    bearing.validate("model.bearing")?;

    let n = x.len();
    let df = sample_rate_hz / n as f64;
    let w = window.samples(n);
    let wsum: f64 = w.iter().sum();
    let mut planner = FftPlanner::new();
    let ax = amplitude_spectrum(&mut planner, x, &w, wsum);
    let ay = amplitude_spectrum(&mut planner, y, &w, wsum);
    let freqs = Frequencies::new(bearing, speed_rpm);
    let mut peaks = signal_peaks(&ax, Direction::X, window, n, df, &freqs);
    peaks.extend(signal_peaks(&ay, Direction::Y, window, n, df, &freqs));
    Ok(Spectrum {
        frequency_hz: (0..ax.len()).map(|k| k as f64 * df).collect(),
        x: ax,
        y: ay,
        peaks,
        resolution_hz: df,
    })
}

/// One harmonic, healthy against defective.
#[derive(Debug, Clone, PartialEq)]
pub struct HarmonicComparison {
    /// The harmonic `k` of the fundamental VC (1 is VC = BPFO, 2 is 2VC = 2BPFO).
    pub harmonic: usize,
    /// Its frequency `k·VC` \[Hz\] (of the healthy solution).
    pub frequency_hz: f64,
    /// Its label, `VC/BPFO`, `2VC/2BPFO`, `kVC/kBPFO`.
    pub label: String,
    /// Healthy amplitude `√(cos² + sin²)` \[m\].
    pub healthy_m: f64,
    /// Defective amplitude \[m\].
    pub defective_m: f64,
    /// `defective_m / healthy_m`; `None` when the healthy amplitude is zero or either is not
    /// finite.
    pub ratio: Option<f64>,
}

/// One direction of a [`Comparison`].
#[derive(Debug, Clone, PartialEq)]
pub struct DirectionComparison {
    /// The direction.
    pub direction: Direction,
    /// Harmonic 1, VC = BPFO (`harmonics[0]`); `None` when a solution has no harmonics.
    pub basic: Option<HarmonicComparison>,
    /// Harmonic 2, 2VC = 2BPFO (`harmonics[1]`): the defect indicator of MODEL.md §7;
    /// `None` when a solution has fewer than 2 harmonics.
    pub second: Option<HarmonicComparison>,
    /// Every harmonic `1..=K` (K the smaller of the two solutions' harmonics).
    pub harmonics: Vec<HarmonicComparison>,
}

/// Healthy against defective bearing at the same speed (MODEL.md §7).
///
/// The amplitude at the basic BPFO (= VC, E4) is present without a defect, so it alone cannot
/// tell one; the second harmonic `2BPFO` against `2VC` of the healthy bearing can.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// Harmonics compared: the smaller `K` of the two solutions.
    pub harmonics: usize,
    /// Speed of the healthy solution \[rpm\].
    pub healthy_speed_rpm: f64,
    /// Speed of the defective solution \[rpm\].
    pub defective_speed_rpm: f64,
    /// Whether the two fundamentals agree to 1e-9 relative (the comparison is only meaningful
    /// at the same speed).
    pub same_speed: bool,
    /// The healthy solution's fundamental VC \[Hz\].
    pub fundamental_hz: f64,
    /// Horizontal direction.
    pub x: DirectionComparison,
    /// Vertical direction.
    pub y: DirectionComparison,
}

/// Compares the harmonic amplitudes of a healthy and a defective solution (MODEL.md §7).
///
/// Amplitudes are converted to metres with each solution's `length_scale_m`, so the ratio is
/// physical even if the two were scaled differently. Only the first `min(K_healthy,
/// K_defective)` harmonics are compared. A solution whose coefficient vector does not match its
/// `harmonics` contributes no harmonics (K = 0). Never fails; check
/// [`Comparison::same_speed`].
pub fn compare(healthy: &Solution, defective: &Solution) -> Comparison {
    let scale = |s: &Solution| s.nondim.length_scale_m;
    let h = solution_amplitudes(healthy).unwrap_or_default();
    let d = solution_amplitudes(defective).unwrap_or_default();
    let k = h[0].len().min(d[0].len());
    let f_h = healthy.nondim.omega / (2.0 * PI);
    let f_d = defective.nondim.omega / (2.0 * PI);
    let same_speed = f_h.is_finite() && f_d.is_finite() && (f_h - f_d).abs() <= 1e-9 * f_h.abs();
    let direction = |dir: Direction| {
        let i = dir.index();
        let harmonics: Vec<HarmonicComparison> = (0..k)
            .map(|j| {
                let hm = h[i][j] * scale(healthy);
                let dm = d[i][j] * scale(defective);
                let ratio = (hm.is_finite() && dm.is_finite() && hm > 0.0).then(|| dm / hm);
                let kk = j + 1;
                HarmonicComparison {
                    harmonic: kk,
                    frequency_hz: kk as f64 * f_h,
                    label: if kk == 1 {
                        "VC/BPFO".to_string()
                    } else {
                        format!("{kk}VC/{kk}BPFO")
                    },
                    healthy_m: hm,
                    defective_m: dm,
                    ratio,
                }
            })
            .collect();
        DirectionComparison {
            direction: dir,
            basic: harmonics.first().cloned(),
            second: harmonics.get(1).cloned(),
            harmonics,
        }
    };
    Comparison {
        harmonics: k,
        healthy_speed_rpm: healthy.speed_rpm,
        defective_speed_rpm: defective.speed_rpm,
        same_speed,
        fundamental_hz: f_h,
        x: direction(Direction::X),
        y: direction(Direction::Y),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::model::Model;
    use crate::engine::solve::{solve, SolveSpec};

    const RPM: f64 = 4055.0;
    const FS: f64 = 16384.0;

    fn freqs() -> Frequencies {
        Frequencies::new(&Bearing::default(), RPM)
    }

    /// `A1 cos(2π VC t + 0.3) + A2 cos(2π 2VC t − 1.1)` in x, the same tones swapped in y.
    fn two_tone(n: usize, a1: f64, a2: f64) -> (Vec<f64>, Vec<f64>) {
        let vc = freqs().vc_hz;
        let t = |i: usize| i as f64 / FS;
        let x = (0..n)
            .map(|i| {
                a1 * (2.0 * PI * vc * t(i) + 0.3).cos()
                    + a2 * (2.0 * PI * 2.0 * vc * t(i) - 1.1).cos()
                    + 5.0
            })
            .collect();
        let y = (0..n)
            .map(|i| {
                a2 * (2.0 * PI * vc * t(i)).sin() + a1 * (2.0 * PI * 2.0 * vc * t(i) + 2.0).cos()
            })
            .collect();
        (x, y)
    }

    fn peak<'a>(s: &'a Spectrum, d: Direction, label: &str) -> &'a Peak {
        s.peaks
            .iter()
            .find(|p| p.direction == d && p.label.as_deref() == Some(label))
            .unwrap_or_else(|| panic!("no {label} peak in {d:?}: {:?}", s.peaks))
    }

    #[test]
    fn window_kernel_matches_a_direct_dtft() {
        // The closed-form kernel against the brute-force DTFT of the window samples; both are
        // exact, so they must agree to round-off (1e-12 relative after a sum of n = 256 terms).
        let n = 256;
        for window in [Window::Hann, Window::FlatTop, Window::Rectangular] {
            let w = window.samples(n);
            let w0: f64 = w.iter().sum();
            assert!((w0 / n as f64 - window.coherent_gain()).abs() < 1e-12);
            for nu in [0.0, 0.13, 0.5, 0.77, 1.0, 2.4, 6.3] {
                let direct: Complex<f64> = w
                    .iter()
                    .enumerate()
                    .map(|(i, wi)| Complex::from_polar(*wi, -2.0 * PI * nu * i as f64 / n as f64))
                    .sum();
                let got = window.kernel(nu, n);
                assert!(
                    (got - direct.norm() / w0).abs() < 1e-12,
                    "{window:?} ν={nu}: {got} vs {}",
                    direct.norm() / w0
                );
            }
        }
    }

    #[test]
    fn two_tone_signal_flat_top_and_hann() {
        // 0.7 at VC and 0.2 at 2VC of the 6312 at 4055 rpm (208.08 Hz, 416.16 Hz: 0.08 and 0.16
        // bin off the 1 Hz grid), 16384 Hz for 1 s. The brief allows 1 % (flat-top) and ~2 %
        // (Hann after interpolation: raw Hann bins lose up to 15 % to scalloping, a parabola
        // through three bins still up to ~4 %). The kernel polish makes both exact for an
        // isolated tone, leaving only the leakage of the other tone and of the negative-
        // frequency image: Hann sidelobes at 208 bins are ~1e-7, flat-top's below 1e-8, so 1e-4
        // relative is a safe bound. Frequencies: the brief's 0.5 Hz, we hold 1e-3 Hz.
        let (x, y) = two_tone(16384, 0.7, 0.2);
        let vc = freqs().vc_hz;
        for window in [Window::FlatTop, Window::Hann] {
            let s = signal_spectrum(&x, &y, FS, &Bearing::default(), RPM, window).unwrap();
            assert!((s.resolution_hz - 1.0).abs() < 1e-15);
            assert_eq!(s.frequency_hz.len(), 8193);
            for (d, a1, a2) in [(Direction::X, 0.7, 0.2), (Direction::Y, 0.2, 0.7)] {
                let p1 = peak(&s, d, "VC/BPFO");
                let p2 = peak(&s, d, "2VC/2BPFO");
                eprintln!(
                    "{window:?} {d:?}: VC {:.6} Hz amp {:.7}; 2VC {:.6} Hz amp {:.7}",
                    p1.frequency_hz, p1.amplitude, p2.frequency_hz, p2.amplitude
                );
                assert!((p1.amplitude / a1 - 1.0).abs() < 1e-4, "{window:?} {p1:?}");
                assert!((p2.amplitude / a2 - 1.0).abs() < 1e-4, "{window:?} {p2:?}");
                assert!((p1.frequency_hz - vc).abs() < 1e-3, "{p1:?}");
                assert!((p2.frequency_hz - 2.0 * vc).abs() < 1e-3, "{p2:?}");
            }
            // Nothing else is a peak: a single tone's leakage sampled at whole bins decreases
            // monotonically away from it, so it makes no local maxima.
            assert_eq!(s.peaks.len(), 4, "{window:?}: {:?}", s.peaks);
        }
    }

    #[test]
    fn interpolation_across_a_bin_for_every_window() {
        // A single tone swept across one bin (offsets 0..0.5 in steps of 0.05) with no other
        // component: the polished estimate is exact up to the image's leakage. Bounds: frequency
        // 1e-3 bin, amplitude 1e-4 relative (Hann, flat-top) — and 2e-3 for Rectangular, whose
        // image leakage (1/f) at ~200 bins is ~1.5e-3 of the tone. Also checks that without
        // the correction the raw Hann bin would lose up to 15 % (so the correction matters).
        let n = 4096;
        let fs = 4096.0;
        let mut worst_raw_hann: f64 = 0.0;
        for window in [Window::Hann, Window::FlatTop, Window::Rectangular] {
            for step in 0..=10 {
                let f0 = 200.0 + 0.05 * step as f64;
                let x: Vec<f64> = (0..n)
                    .map(|i| 1.3 * (2.0 * PI * f0 * i as f64 / fs + 0.4).cos())
                    .collect();
                let s = signal_spectrum(&x, &x, fs, &Bearing::default(), RPM, window).unwrap();
                let p = s
                    .peaks
                    .iter()
                    .filter(|p| p.direction == Direction::X)
                    .max_by(|a, b| a.amplitude.total_cmp(&b.amplitude))
                    .unwrap();
                let tol_a = if window == Window::Rectangular {
                    2e-3
                } else {
                    1e-4
                };
                assert!((p.frequency_hz - f0).abs() < 1e-3, "{window:?} {f0}: {p:?}");
                assert!(
                    (p.amplitude / 1.3 - 1.0).abs() < tol_a,
                    "{window:?} {f0}: {p:?}"
                );
                if window == Window::Hann {
                    let raw = s.x.iter().copied().fold(0.0, f64::max) / 1.3;
                    worst_raw_hann = worst_raw_hann.max(1.0 - raw);
                }
            }
        }
        assert!(
            worst_raw_hann > 0.14 && worst_raw_hann < 0.16,
            "{worst_raw_hann}"
        );
    }

    #[test]
    fn label_frequency_names_and_boundaries() {
        let f = freqs();
        let tol = 0.5;
        assert_eq!(
            label_frequency(&f, f.vc_hz, tol).as_deref(),
            Some("VC/BPFO")
        );
        assert_eq!(
            label_frequency(&f, 2.0 * f.vc_hz, tol).as_deref(),
            Some("2VC/2BPFO")
        );
        assert_eq!(
            label_frequency(&f, 16.0 * f.vc_hz, tol).as_deref(),
            Some("16VC/16BPFO")
        );
        assert_eq!(label_frequency(&f, 17.0 * f.vc_hz, tol), None);
        assert_eq!(label_frequency(&f, f.shaft_hz, tol).as_deref(), Some("1X"));
        assert_eq!(
            label_frequency(&f, 10.0 * f.shaft_hz, tol).as_deref(),
            Some("10X")
        );
        assert_eq!(label_frequency(&f, 11.0 * f.shaft_hz, tol), None);
        assert_eq!(label_frequency(&f, f.cage_hz, tol).as_deref(), Some("FTF"));
        assert_eq!(label_frequency(&f, f.bpfi_hz, tol).as_deref(), Some("BPFI"));
        assert_eq!(
            label_frequency(&f, 2.0 * f.bpfi_hz, tol).as_deref(),
            Some("2BPFI")
        );
        assert_eq!(label_frequency(&f, f.bsf_hz, tol).as_deref(), Some("BSF"));
        assert_eq!(
            label_frequency(&f, 2.0 * f.bsf_hz, tol).as_deref(),
            Some("2BSF")
        );
        // The tolerance is inclusive; just outside it nothing is named (the nearest other
        // candidate to VC, 3X, is 5.3 Hz away).
        assert_eq!(
            label_frequency(&f, f.vc_hz + 0.999 * tol, tol).as_deref(),
            Some("VC/BPFO")
        );
        assert_eq!(
            label_frequency(&f, f.vc_hz - 0.999 * tol, tol).as_deref(),
            Some("VC/BPFO")
        );
        assert_eq!(label_frequency(&f, f.vc_hz + 1.001 * tol, tol), None);
        assert_eq!(
            label_frequency(&f, f.vc_hz, 0.0).as_deref(),
            Some("VC/BPFO")
        );
        // Closest wins: 205 Hz is 2.25 Hz from 3X (202.75) and 3.08 Hz from VC (208.08).
        assert!((3.0 * f.shaft_hz - 202.75).abs() < 0.01 && (f.vc_hz - 208.08).abs() < 0.01);
        assert_eq!(label_frequency(&f, 205.0, 10.0).as_deref(), Some("3X"));
        assert_eq!(label_frequency(&f, 206.0, 10.0).as_deref(), Some("VC/BPFO"));
        // Exact coincidence: the VC family takes precedence over the shaft harmonics.
        let mut c = f;
        c.shaft_hz = 10.0;
        c.vc_hz = 30.0;
        c.bpfo_hz = 30.0;
        assert_eq!(label_frequency(&c, 30.0, 0.1).as_deref(), Some("VC/BPFO"));
        // Degenerate inputs give None, never a panic.
        assert_eq!(label_frequency(&f, f64::NAN, tol), None);
        assert_eq!(label_frequency(&f, -f.vc_hz, tol), None);
        assert_eq!(label_frequency(&f, f.vc_hz, -1.0), None);
        assert_eq!(label_frequency(&f, f.vc_hz, f64::INFINITY), None);
        let zero = Frequencies::new(&Bearing::default(), 0.0);
        assert_eq!(label_frequency(&zero, 1e-300, 1.0), None);
    }

    #[test]
    fn bad_signal_input_names_the_field() {
        let b = Bearing::default();
        let (x, y) = two_tone(64, 1.0, 0.5);
        let field = |r: Result<Spectrum>| r.unwrap_err().field().map(str::to_owned);
        let e = signal_spectrum(&[], &[], FS, &b, RPM, Window::Hann).unwrap_err();
        assert_eq!(e.field(), Some("signal.x"));
        assert!(e.to_string().contains("16..=4194304"), "{e}");
        assert_eq!(
            field(signal_spectrum(
                &x[..15],
                &y[..15],
                FS,
                &b,
                RPM,
                Window::Hann
            ))
            .as_deref(),
            Some("signal.x")
        );
        let e = signal_spectrum(&x, &y[..63], FS, &b, RPM, Window::Hann).unwrap_err();
        assert_eq!(e.field(), Some("signal.y"));
        assert!(
            e.to_string()
                .contains("same length as signal.x (64), got 63"),
            "{e}"
        );
        let mut bad = y.clone();
        bad[7] = f64::NAN;
        let e = signal_spectrum(&x, &bad, FS, &b, RPM, Window::Hann).unwrap_err();
        assert_eq!(e.field(), Some("signal.y"));
        assert!(e.to_string().contains("index 7"), "{e}");
        let mut bad = x.clone();
        bad[0] = f64::INFINITY;
        assert_eq!(
            field(signal_spectrum(&bad, &y, FS, &b, RPM, Window::Hann)).as_deref(),
            Some("signal.x")
        );
        for fs in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let e = signal_spectrum(&x, &y, fs, &b, RPM, Window::Hann).unwrap_err();
            assert_eq!(e.field(), Some("signal.sample_rate_hz"));
            assert!(e.to_string().contains("> 0"), "{e}");
        }
        let e = signal_spectrum(&x, &y, FS, &b, -1.0, Window::Hann).unwrap_err();
        assert_eq!(e.field(), Some("speed_rpm"));
        assert!(
            e.to_string().contains("must be in [1, 100000] rpm, got -1"),
            "{e}"
        );
        let mut big = x.clone();
        big[3] = 2e100;
        let e = signal_spectrum(&big, &y, FS, &b, RPM, Window::Hann).unwrap_err();
        assert_eq!(e.field(), Some("signal.x"));
        assert!(
            e.to_string().contains("±1e100") && e.to_string().contains("index 3"),
            "{e}"
        );
        let mut bb = b.clone();
        bb.balls = 1;
        assert_eq!(
            field(signal_spectrum(&x, &y, FS, &bb, RPM, Window::Hann)).as_deref(),
            Some("model.bearing.balls")
        );
        // A constant signal is valid and has no peaks (the mean is removed).
        let c = vec![3.0; 32];
        let s = signal_spectrum(&c, &c, FS, &b, RPM, Window::Rectangular).unwrap();
        assert!(s.peaks.is_empty());
        assert!(s.x.iter().all(|a| a.abs() < 1e-12));
    }

    #[test]
    fn at_most_32_peaks_per_direction() {
        // 40 tones of equal amplitude, well separated (every 50 bins): only the 32 largest,
        // i.e. 32 of them, are kept, sorted by frequency.
        let n = 4096;
        let x: Vec<f64> = (0..n)
            .map(|i| {
                (1..=40)
                    .map(|j| {
                        (2.0 * PI * (50 * j) as f64 * i as f64 / n as f64).cos()
                            * (1.0 + 0.001 * j as f64)
                    })
                    .sum()
            })
            .collect();
        let s = signal_spectrum(&x, &x, n as f64, &Bearing::default(), RPM, Window::Hann).unwrap();
        let px: Vec<&Peak> = s
            .peaks
            .iter()
            .filter(|p| p.direction == Direction::X)
            .collect();
        assert_eq!(px.len(), MAX_SIGNAL_PEAKS);
        assert!(px.windows(2).all(|w| w[0].frequency_hz < w[1].frequency_hz));
        // The largest 32 are tones 9..=40 (amplitude grows with j).
        assert!((px[0].frequency_hz - 450.0).abs() < 1e-6, "{:?}", px[0]);
    }

    fn solved(model: Model) -> Solution {
        let sol = solve(&SolveSpec::new(model, RPM), None).unwrap();
        assert!(sol.converged, "{:?}", sol.termination);
        sol
    }

    #[test]
    fn line_spectrum_agrees_with_the_fft_of_the_synthesised_orbit() {
        // Independent check of both paths: synthesise X(t), Y(t) from the HB coefficients
        // (E13) at 16384 Hz for 1 s, take the flat-top signal spectrum, and compare its peaks
        // with the exact lines. Tolerance 1e-3 of the largest line plus 1e-4 relative: the
        // lines' mutual leakage through flat-top sidelobes (< −90 dB at 200 bins) and the
        // interpolation are far below it.
        let model = Model::study_defective();
        let sol = solved(model.clone());
        let lines = line_spectrum(&sol, &model.bearing, RPM);
        let k = sol.harmonics;
        assert_eq!(lines.frequency_hz.len(), k);
        let vc = freqs().vc_hz;
        assert!((lines.resolution_hz - vc).abs() < 1e-9 * vc);
        for (j, f) in lines.frequency_hz.iter().enumerate() {
            assert!((f - (j + 1) as f64 * vc).abs() < 1e-9 * f);
        }
        assert_eq!(lines.x, sol.amplitudes(0));
        // Lines are labelled with their VC harmonic.
        for p in &lines.peaks {
            let h = (p.frequency_hz / vc).round() as usize;
            let want = if h == 1 {
                "VC/BPFO".to_string()
            } else {
                format!("{h}VC/{h}BPFO")
            };
            assert_eq!(p.label.as_deref(), Some(want.as_str()));
            assert!(p.amplitude >= LINE_PEAK_FLOOR);
        }
        let omega = sol.nondim.omega;
        let n = 16384;
        let mut xs = vec![0.0; n];
        let mut ys = vec![0.0; n];
        for (d, out) in [(0, &mut xs), (1, &mut ys)] {
            let (mean, c, s) = sol.direction(d);
            for (i, v) in out.iter_mut().enumerate() {
                let t = i as f64 / FS;
                *v = mean
                    + (1..=k)
                        .map(|h| {
                            let a = h as f64 * omega * t;
                            c[h - 1] * a.cos() + s[h - 1] * a.sin()
                        })
                        .sum::<f64>();
            }
        }
        let spec = signal_spectrum(&xs, &ys, FS, &model.bearing, RPM, Window::FlatTop).unwrap();
        let largest = lines.x.iter().chain(&lines.y).copied().fold(0.0, f64::max);
        for d in [Direction::X, Direction::Y] {
            let amps = if d == Direction::X {
                &lines.x
            } else {
                &lines.y
            };
            for (j, a) in amps.iter().enumerate() {
                if *a < SIGNAL_PEAK_RELATIVE * largest * 2.0 {
                    continue;
                }
                let f = lines.frequency_hz[j];
                let p = spec
                    .peaks
                    .iter()
                    .filter(|p| p.direction == d)
                    .min_by(|p, q| {
                        (p.frequency_hz - f)
                            .abs()
                            .total_cmp(&(q.frequency_hz - f).abs())
                    })
                    .unwrap();
                eprintln!(
                    "{d:?} {}: line {a:.6}, fft {:.6} at {:.4} Hz ({:?})",
                    j + 1,
                    p.amplitude,
                    p.frequency_hz,
                    p.label
                );
                assert!((p.frequency_hz - f).abs() < 1e-3, "{p:?} vs {f}");
                assert!(
                    (p.amplitude - a).abs() < 1e-3 * largest + 1e-4 * a,
                    "{p:?} vs {a}"
                );
                assert_eq!(p.label, label_frequency(&freqs(), f, 1e-6 * f));
            }
        }
    }

    #[test]
    fn line_spectrum_of_a_malformed_solution_is_empty() {
        let mut sol = solved(Model::default());
        sol.coefficients.truncate(5);
        let s = line_spectrum(&sol, &Bearing::default(), RPM);
        assert!(s.frequency_hz.is_empty() && s.peaks.is_empty());
        sol.harmonics = usize::MAX;
        let s = line_spectrum(&sol, &Bearing::default(), f64::NAN);
        assert!(s.x.is_empty());
        let c = compare(&sol, &sol);
        assert_eq!(c.harmonics, 0);
        assert!(c.x.basic.is_none() && c.y.second.is_none());
    }

    #[test]
    fn healthy_against_defective_at_4055_rpm() {
        // The comparison must reproduce the amplitudes of each solution (an exact identity,
        // 1e-15 relative) and pick the smaller K. Printed: the study's indicator.
        let healthy = solved(Model::default());
        let defective = solved(Model::study_defective());
        let c = compare(&healthy, &defective);
        assert!(c.same_speed);
        assert_eq!(c.harmonics, 8);
        let l = healthy.nondim.length_scale_m;
        for (dc, i) in [(&c.x, 0), (&c.y, 1)] {
            let b = dc.basic.as_ref().unwrap();
            let s = dc.second.as_ref().unwrap();
            assert_eq!(b.label, "VC/BPFO");
            assert_eq!(s.label, "2VC/2BPFO");
            assert_eq!(dc.harmonics.len(), 8);
            assert!((s.frequency_hz - 2.0 * freqs().vc_hz).abs() < 1e-9);
            let (ha, da) = (healthy.amplitudes(i), defective.amplitudes(i));
            assert!((b.healthy_m - ha[0] * l).abs() <= 1e-15 * b.healthy_m);
            assert!((s.defective_m - da[1] * l).abs() <= 1e-15 * s.defective_m);
            let r = s.ratio.unwrap();
            assert!((r - da[1] / ha[1]).abs() < 1e-12 * r);
            eprintln!(
                "{:?}: VC healthy {:.4e} m defective {:.4e} m ratio {:.3}; 2VC healthy {:.4e} m defective {:.4e} m ratio {:.3}",
                dc.direction, b.healthy_m, b.defective_m, b.ratio.unwrap(), s.healthy_m, s.defective_m, r
            );
        }
        // Fewer harmonics on one side: the smaller K is used.
        let mut spec = SolveSpec::new(Model::study_defective(), RPM);
        spec.options.harmonics = 1;
        spec.options.samples = 256;
        let short = solve(&spec, None).unwrap();
        let c = compare(&healthy, &short);
        assert_eq!(c.harmonics, 1);
        assert!(c.y.basic.is_some() && c.y.second.is_none());
        // Different speeds are flagged.
        let other = solve(&SolveSpec::new(Model::study_defective(), 2345.0), None).unwrap();
        assert!(!compare(&healthy, &other).same_speed);
    }
}
