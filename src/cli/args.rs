//! The command line: clap's derive structs, one per subcommand, and the shared argument groups
//! ([`TargetArgs`]: where the work runs, [`ModelArgs`]: which model). The doc comments are the
//! `--help` text.

use crate::api::{DefectJson, ModelJson};
use anyhow::{bail, Context};
use clap::{Args, Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "bearing",
    version,
    about = "Rotor–ball-bearing dynamics: HB-AFT steady states, RK reference, frequencies"
)]
pub(crate) struct Cli {
    #[command(subcommand)]
    pub(crate) command: Command,
}

/// Where the work runs: in-process (`--local`) or on a server (`--server URL`, REST or gRPC).
#[derive(Args, Clone)]
pub(crate) struct TargetArgs {
    /// Run the engine in-process.
    #[arg(long, conflicts_with = "server")]
    pub(crate) local: bool,
    /// The server's URL: http://HOST:PORT (REST) or grpc://HOST:PORT (gRPC), same port.
    /// `sweep --split` takes a comma-separated list.
    #[arg(long, env = "BEARING_SERVER", value_name = "URL")]
    pub(crate) server: Option<String>,
}

#[derive(Args, Clone)]
pub(crate) struct ModelArgs {
    /// The API's model JSON (API.md "The model"), or a preset: `healthy`, `outer` (the
    /// study's defect), `inner`, `ball` (span π/12), `unbalanced` (2.6e-4 kg·m); omitted: the
    /// study's 6312 case. `bearing compare` takes it 2..=6 times, each `[NAME=]FILE|PRESET`.
    #[arg(long, value_name = "FILE.json|PRESET")]
    model: Vec<String>,
    /// Add a defect: `outer` (the default when no value is given: the study's defect, bottom,
    /// span π/64, 100 µm deep), `inner` (E25, turns with the shaft) or `ball` (E26); repeatable.
    #[arg(long, value_name = "RACE", num_args = 0..=1, default_missing_value = "outer",
          value_parser = ["outer", "inner", "ball"])]
    defect: Vec<String>,
    /// Depth of the --defect(s) [m] (default 1e-4): once for all, or once per --defect in order.
    #[arg(long, value_name = "M")]
    defect_depth: Vec<f64>,
    /// Span of the --defect(s) [rad] (default π/64), on the race or seen from the ball's centre:
    /// once for all, or once per --defect.
    #[arg(long, value_name = "RAD")]
    defect_span: Vec<f64>,
    /// Centre of the --defect(s) [rad] from +x towards +y (default 3π/2, the bottom; for an
    /// inner-race defect its angle at t = 0): once for all, or once per --defect.
    #[arg(long, value_name = "RAD")]
    defect_center: Vec<f64>,
    /// The ball carrying a `ball` --defect (0..balls, default 0): once for all, or once per --defect.
    #[arg(long, value_name = "INDEX")]
    defect_ball: Vec<u32>,
    /// Spin phase ψ0 of a `ball` --defect [rad] (default 0, facing the outer race).
    #[arg(long, value_name = "RAD")]
    defect_spin_phase: Vec<f64>,
    /// The whole rotor's static unbalance m_u·e [kg·m] (E24).
    #[arg(long, value_name = "KG_M")]
    unbalance: Option<f64>,
    /// The unbalance's phase at t = 0 [rad] (default 0).
    #[arg(long, value_name = "RAD")]
    unbalance_phase: Option<f64>,
}

/// The presets `--model` names (MODEL.md §10–§11 at the study's values): the healthy 6312, the
/// study's outer-race defect, an inner-race defect, a ball defect of span π/12 and the ISO G2.5
/// unbalance 2.6e-4 kg·m.
pub(crate) const PRESETS: [(&str, &str); 5] = [
    ("healthy", "{}"),
    ("outer", r#"{"defect": {}}"#),
    ("inner", r#"{"defects": [{"race": "inner"}]}"#),
    (
        "ball",
        r#"{"defects": [{"race": "ball", "span_rad": 0.2617993877991494}]}"#,
    ),
    ("unbalanced", r#"{"rotor": {"unbalance_kg_m": 2.6e-4}}"#),
];

/// A model file, or a preset when no file of that name exists.
fn read_model(source: &str) -> anyhow::Result<ModelJson> {
    let p = std::path::Path::new(source);
    if !p.exists() {
        if let Some((_, json)) = PRESETS.iter().find(|(n, _)| *n == source) {
            return Ok(serde_json::from_str(json)?);
        }
    }
    let text = std::fs::read_to_string(p).with_context(|| {
        let names: Vec<&str> = PRESETS.iter().map(|(n, _)| *n).collect();
        format!(
            "reading {} (not a file, nor a preset: {})",
            p.display(),
            names.join(", ")
        )
    })?;
    serde_json::from_str(&text).with_context(|| format!("parsing model JSON {}", p.display()))
}

/// A model's default name in a comparison: the file's stem, or the preset's name.
fn model_name(source: &str) -> String {
    std::path::Path::new(source)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| source.to_string())
}

/// The i-th of `n` values of a per-defect flag: given once, it applies to every defect.
fn per_defect<T: Copy>(flag: &str, v: &[T], n: usize, i: usize) -> anyhow::Result<Option<T>> {
    match v.len() {
        0 => Ok(None),
        1 => Ok(Some(v[0])),
        l if l == n => Ok(Some(v[i])),
        l => anyhow::bail!(
            "--{flag}: given {l} times for {n} --defect(s); give it once or once per --defect"
        ),
    }
}

impl ModelArgs {
    /// The named models of `bearing compare --model A --model B ...` (2..=6), or `None` for
    /// fewer than two `--model`s; the per-defect and unbalance flags do not combine with them.
    pub(crate) fn named_models(&self) -> anyhow::Result<Option<Vec<(String, ModelJson)>>> {
        if self.model.len() < 2 {
            return Ok(None);
        }
        if !self.defect.is_empty() || self.unbalance.is_some() || self.unbalance_phase.is_some() {
            bail!(
                "--defect/--unbalance do not combine with several --model; put them in the \
                 model files or use the presets (healthy, outer, inner, ball, unbalanced)"
            );
        }
        self.model
            .iter()
            .map(|spec| {
                let (name, source) = match spec.split_once('=') {
                    Some((n, s)) if !n.is_empty() => (n.to_string(), s),
                    _ => (model_name(spec), spec.as_str()),
                };
                Ok((name, read_model(source)?))
            })
            .collect::<anyhow::Result<Vec<_>>>()
            .map(Some)
    }

    pub(crate) fn load(&self) -> anyhow::Result<ModelJson> {
        if self.model.len() > 1 {
            bail!(
                "--model: given {} times; only `bearing compare` takes several models",
                self.model.len()
            );
        }
        let mut m: ModelJson = match self.model.first() {
            Some(p) => read_model(p)?,
            None => ModelJson::default(),
        };
        let n = self.defect.len();
        let tuned = [
            self.defect_depth.len(),
            self.defect_span.len(),
            self.defect_center.len(),
            self.defect_ball.len(),
            self.defect_spin_phase.len(),
        ];
        if n == 0 && tuned.iter().any(|&l| l > 0) {
            bail!("--defect-*: give the defect with --defect outer|inner|ball");
        }
        let mut added = Vec::with_capacity(n);
        for (i, race) in self.defect.iter().enumerate() {
            added.push(DefectJson {
                race: Some(race.clone()),
                depth_m: per_defect("defect-depth", &self.defect_depth, n, i)?,
                span_rad: per_defect("defect-span", &self.defect_span, n, i)?,
                center_rad: per_defect("defect-center", &self.defect_center, n, i)?,
                ball: per_defect("defect-ball", &self.defect_ball, n, i)?,
                spin_phase_rad: per_defect("defect-spin-phase", &self.defect_spin_phase, n, i)?,
            });
        }
        let bare_study_defect =
            n == 1 && self.defect[0] == "outer" && tuned.iter().all(|&l| l == 0);
        let has_defect = m.defect.is_some() || m.defects.as_ref().is_some_and(|d| !d.is_empty());
        if bare_study_defect && has_defect {
            // A bare --defect on a model that already has one keeps the model's (as before).
        } else if added.len() == 1 && !has_defect {
            m.defect = added.pop();
        } else if !added.is_empty() {
            let mut list = m.defects.take().unwrap_or_default();
            if let Some(d) = m.defect.take() {
                list.insert(0, d);
            }
            list.extend(added);
            m.defects = Some(list);
        }
        if self.unbalance.is_some() || self.unbalance_phase.is_some() {
            let rotor = m.rotor.get_or_insert_with(Default::default);
            if let Some(u) = self.unbalance {
                rotor.unbalance_kg_m = Some(u);
            }
            if let Some(p) = self.unbalance_phase {
                rotor.unbalance_phase_rad = Some(p);
            }
        }
        Ok(m)
    }
}

#[derive(Subcommand)]
pub(crate) enum Command {
    /// Periodic steady state at one speed.
    Solve(SolveArgs),
    /// Run-up / run-down sweep by arclength continuation (folds, jumps, resonances).
    Sweep(SweepArgs),
    /// Spectrum of the steady state (line spectrum) or of a measured signal, with peaks
    /// labelled by the characteristic frequencies.
    Spectrum(SpectrumArgs),
    /// Healthy vs defective at one speed: amplitudes at VC = BPFO and 2VC = 2BPFO.
    Compare(CompareArgs),
    /// Linearised resonance estimates (E17–E20) beside the nonlinear peaks of a sweep.
    Resonance(ResonanceArgs),
    /// An RK time series at a sample rate.
    Simulate(SimulateArgs),
    /// Contact stiffness K_c from a static load test (E21), with E22 beside it. CSV columns
    /// load_n, displacement_m.
    FitStiffness(FitStiffnessArgs),
    /// Damping from a free decay (E23), over all peaks. CSV columns time_s, displacement_m.
    FitDamping(FitDampingArgs),
    /// Shell completions: `bearing completions bash > /etc/bash_completion.d/bearing`.
    Completions(CompletionsArgs),
    /// Is the server up and ready? Exit 0 when `/healthz` and `/readyz` both answer 200
    /// (used by the container's HEALTHCHECK), or for a grpc:// URL when the grpc.health.v1
    /// check answers SERVING for the server and for bearing.v1.BearingDynamics.
    Health(HealthArgs),
    /// Characteristic frequencies (E1–E5) at one speed: in-process unless `--server` (or
    /// BEARING_SERVER) names a server.
    Frequencies(FrequenciesArgs),
    /// The attractor at one speed by time integration: Poincaré section, class (period-p,
    /// quasi-periodic, chaotic or unknown with the reason), λ1, second frequency (MODEL.md §12).
    Attractor(AttractorArgs),
    /// The bifurcation diagram over a speed grid: each speed's attractor, started from the
    /// previous one (MODEL.md E33).
    Bifurcation(BifurcationArgs),
}

#[derive(Args)]
pub(crate) struct AttractorArgs {
    #[command(flatten)]
    pub(crate) target: TargetArgs,
    /// Shaft speed [rpm].
    #[arg(long)]
    pub(crate) rpm: f64,
    #[command(flatten)]
    pub(crate) model: ModelArgs,
    /// Also N seeded random starts, and report every distinct attractor.
    #[arg(long, value_name = "N")]
    pub(crate) multistart: Option<usize>,
    /// Seed of the random starts.
    #[arg(long, default_value_t = 1)]
    pub(crate) seed: u64,
    /// Print the /v1/attractor JSON response.
    #[arg(long)]
    pub(crate) json: bool,
    /// Draw the Poincaré section and the phase portrait to this SVG or PNG file.
    #[arg(long, value_name = "FILE.svg|FILE.png")]
    pub(crate) plot: Option<std::path::PathBuf>,
}

#[derive(Args)]
pub(crate) struct BifurcationArgs {
    #[command(flatten)]
    pub(crate) target: TargetArgs,
    /// First speed [rpm].
    #[arg(long)]
    pub(crate) from: f64,
    /// Last speed [rpm].
    #[arg(long)]
    pub(crate) to: f64,
    /// Grid step [rpm].
    #[arg(long)]
    pub(crate) step: f64,
    #[command(flatten)]
    pub(crate) model: ModelArgs,
    /// up, down or up_down.
    #[arg(long, default_value = "up", value_parser = ["up", "down", "up_down"])]
    pub(crate) direction: String,
    /// Poincaré points per speed.
    #[arg(long, default_value_t = 64)]
    pub(crate) points: usize,
    /// Draw the diagram (Poincaré Y against speed, coloured by class) to this SVG or PNG file.
    #[arg(long, value_name = "FILE.svg|FILE.png")]
    pub(crate) plot: Option<std::path::PathBuf>,
    /// Write speed, direction, class, period, λ1, f2 and the Poincaré points to this CSV file.
    #[arg(long, value_name = "FILE.csv")]
    pub(crate) csv: Option<std::path::PathBuf>,
    /// Show the progress bar also when stderr is not a terminal.
    #[arg(long)]
    pub(crate) progress: bool,
    /// Print each line as JSON (NDJSON, the summary last).
    #[arg(long)]
    pub(crate) json: bool,
}

#[derive(Args)]
pub(crate) struct SolveArgs {
    #[command(flatten)]
    pub(crate) target: TargetArgs,
    /// Shaft speed [rpm].
    #[arg(long)]
    pub(crate) rpm: f64,
    #[command(flatten)]
    pub(crate) model: ModelArgs,
    /// Harmonics K (default 8).
    #[arg(long)]
    pub(crate) harmonics: Option<usize>,
    /// AFT samples N (default 1024).
    #[arg(long)]
    pub(crate) samples: Option<usize>,
    /// Period of the orbit in VC periods (default 1; MODEL.md E30): the fundamental is
    /// VC/period and --harmonics counts its harmonics.
    #[arg(long)]
    pub(crate) period: Option<usize>,
    /// Raise K (from --harmonics, default 8) and N until the HB truncation estimate is at
    /// most this (units of the length scale, 1e-10..=1e-1); the answer names the K used.
    #[arg(long, value_name = "TOL")]
    pub(crate) truncation_tolerance: Option<f64>,
    /// hb (default), rk (brute-force Dormand–Prince) or shooting.
    #[arg(long, value_parser = ["hb", "rk", "shooting"])]
    pub(crate) method: Option<String>,
    /// Compute Floquet multipliers.
    #[arg(long)]
    pub(crate) stability: bool,
    /// Solve N times cold and report the timing.
    #[arg(long, value_name = "N")]
    pub(crate) repeat: Option<usize>,
    /// Print the /v1/solve JSON response.
    #[arg(long)]
    pub(crate) json: bool,
    /// Draw the orbit and the time response to this SVG or PNG file: from the coefficients
    /// over 3 VC periods for one base; from the lines over --window-periods VC periods for a
    /// several-base (quasi-periodic) answer, beside its line spectrum labelled by combination.
    #[arg(long, value_name = "FILE.svg|FILE.png")]
    pub(crate) plot: Option<std::path::PathBuf>,
    /// The time window of --plot for a several-base answer, in VC periods (1..=1000, default
    /// 20): a quasi-periodic response never repeats, so the window is stated.
    #[arg(long, value_name = "N", default_value_t = 20.0)]
    pub(crate) window_periods: f64,
    /// Write one row per line of the answer's line spectrum to this CSV file (k, label,
    /// frequency, amplitudes and cos/sin coefficients per direction, in δ0).
    #[arg(long, value_name = "FILE.csv")]
    pub(crate) csv: Option<std::path::PathBuf>,
}

#[derive(Args)]
pub(crate) struct SweepArgs {
    #[command(flatten)]
    pub(crate) target: TargetArgs,
    /// First speed [rpm].
    #[arg(long)]
    pub(crate) from: f64,
    /// Last speed [rpm].
    #[arg(long)]
    pub(crate) to: f64,
    /// Grid step [rpm].
    #[arg(long)]
    pub(crate) step: f64,
    /// up, down or up_down.
    #[arg(long, default_value = "up", value_parser = ["up", "down", "up_down"])]
    pub(crate) direction: String,
    #[command(flatten)]
    pub(crate) model: ModelArgs,
    /// Harmonics K (default 8).
    #[arg(long)]
    pub(crate) harmonics: Option<usize>,
    /// Period (in VC periods) of the branch to start on (default 1); the sweep switches to
    /// period 2, 4, … at period doublings by itself.
    #[arg(long)]
    pub(crate) period: Option<usize>,
    /// Each point's K raised (and lowered back) until its HB truncation estimate is at most
    /// this (1e-10..=1e-1); the continuation runs at --harmonics (default 8).
    #[arg(long, value_name = "TOL")]
    pub(crate) truncation_tolerance: Option<f64>,
    /// Print the API's NDJSON stream (one point per line, the summary last).
    #[arg(long)]
    pub(crate) json: bool,
    /// Write one row per point to this CSV file (units in the header).
    #[arg(long, value_name = "FILE.csv")]
    pub(crate) csv: Option<std::path::PathBuf>,
    /// Show a progress bar on stderr even when it is not a terminal.
    #[arg(long)]
    pub(crate) progress: bool,
    /// Cut the speed range into N contiguous chunks swept concurrently (one streamed
    /// request each, spread round-robin over a comma-separated `--server` list or by the
    /// gateway), then merge them in speed order, checking every seam.
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub(crate) split: usize,
    /// Draw the frequency–amplitude curves to this SVG or PNG file.
    #[arg(long, value_name = "FILE.svg|FILE.png")]
    pub(crate) plot: Option<std::path::PathBuf>,
    /// With --local, threads the sweep may use (1..=64; default: the number of cores): the
    /// attractor characterisations of a defective sweep's points without a stable periodic
    /// orbit run on the others while the continuation goes on. The same points either way.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..=64))]
    pub(crate) threads: Option<u16>,
}

#[derive(Args)]
pub(crate) struct SpectrumArgs {
    #[command(flatten)]
    pub(crate) target: TargetArgs,
    /// Shaft speed [rpm].
    #[arg(long)]
    pub(crate) rpm: f64,
    #[command(flatten)]
    pub(crate) model: ModelArgs,
    /// A measured signal: CSV with columns x and y.
    #[arg(long, value_name = "FILE.csv", requires = "sample_rate")]
    pub(crate) signal: Option<std::path::PathBuf>,
    /// Sample rate of --signal [Hz].
    #[arg(long, value_name = "HZ")]
    pub(crate) sample_rate: Option<f64>,
    /// hann (default), flat_top or rectangular.
    #[arg(long, value_parser = ["hann", "flat_top", "rectangular"])]
    pub(crate) window: Option<String>,
    /// Draw the spectrum with its labelled peaks to this SVG or PNG file.
    #[arg(long, value_name = "FILE.svg|FILE.png")]
    pub(crate) plot: Option<std::path::PathBuf>,
    /// Print JSON.
    #[arg(long)]
    pub(crate) json: bool,
    /// Write one row per frequency to this CSV file (amplitudes x and y with their units
    /// in the header, the peak label).
    #[arg(long, value_name = "FILE.csv")]
    pub(crate) csv: Option<std::path::PathBuf>,
}

#[derive(Args)]
pub(crate) struct CompareArgs {
    #[command(flatten)]
    pub(crate) target: TargetArgs,
    /// Shaft speed [rpm].
    #[arg(long)]
    pub(crate) rpm: f64,
    #[command(flatten)]
    pub(crate) model: ModelArgs,
    /// Print JSON.
    #[arg(long)]
    pub(crate) json: bool,
    /// Draw the amplitudes as grouped bars (healthy beside defective) to this SVG or PNG
    /// file; with several --model, each model's line spectrum with its telling lines labelled.
    #[arg(long, value_name = "FILE.svg|FILE.png")]
    pub(crate) plot: Option<std::path::PathBuf>,
    /// With several --model: lines reported per model (1..=200, default 12).
    #[arg(long, value_name = "N")]
    pub(crate) max_lines: Option<usize>,
}

#[derive(Args)]
pub(crate) struct ResonanceArgs {
    #[command(flatten)]
    pub(crate) target: TargetArgs,
    #[command(flatten)]
    pub(crate) model: ModelArgs,
    /// Sweep start [rpm].
    #[arg(long, default_value_t = 1000.0)]
    pub(crate) from: f64,
    /// Sweep end [rpm].
    #[arg(long, default_value_t = 6000.0)]
    pub(crate) to: f64,
    /// Sweep step [rpm].
    #[arg(long, default_value_t = 25.0)]
    pub(crate) step: f64,
    /// Print JSON.
    #[arg(long)]
    pub(crate) json: bool,
}

#[derive(Args)]
pub(crate) struct SimulateArgs {
    #[command(flatten)]
    pub(crate) target: TargetArgs,
    /// Shaft speed [rpm].
    #[arg(long)]
    pub(crate) rpm: f64,
    #[command(flatten)]
    pub(crate) model: ModelArgs,
    /// Output sample rate [Hz].
    #[arg(long, default_value_t = 16384.0)]
    pub(crate) sample_rate: f64,
    /// Duration [s].
    #[arg(long, default_value_t = 0.1)]
    pub(crate) duration: f64,
    /// steady (start on the HB orbit) or rest (static equilibrium, transient included).
    #[arg(long, default_value = "steady", value_parser = ["steady", "rest"])]
    pub(crate) start: String,
    /// Write t, x, y to this CSV file (else to stdout).
    #[arg(long, value_name = "FILE.csv")]
    pub(crate) csv: Option<std::path::PathBuf>,
    /// Print JSON.
    #[arg(long)]
    pub(crate) json: bool,
    /// Draw the time response and the orbit to this SVG or PNG file.
    #[arg(long, value_name = "FILE.svg|FILE.png")]
    pub(crate) plot: Option<std::path::PathBuf>,
}

#[derive(Args)]
pub(crate) struct FitStiffnessArgs {
    #[command(flatten)]
    pub(crate) target: TargetArgs,
    /// The measurements.
    pub(crate) file: std::path::PathBuf,
    /// Radial clearance [m].
    #[arg(long)]
    pub(crate) clearance: Option<f64>,
    /// Whole rotor weight W_r [N].
    #[arg(long)]
    pub(crate) rotor_weight: Option<f64>,
    /// Fit the clearance too.
    #[arg(long)]
    pub(crate) fit_clearance: bool,
    /// Print JSON.
    #[arg(long)]
    pub(crate) json: bool,
}

#[derive(Args)]
pub(crate) struct FitDampingArgs {
    #[command(flatten)]
    pub(crate) target: TargetArgs,
    /// The decay record.
    pub(crate) file: std::path::PathBuf,
    /// Mass M [kg].
    #[arg(long, default_value_t = 22.0)]
    pub(crate) mass: f64,
    /// Print JSON.
    #[arg(long)]
    pub(crate) json: bool,
}

#[derive(Args)]
pub(crate) struct CompletionsArgs {
    /// bash, zsh, fish, elvish or powershell.
    pub(crate) shell: clap_complete::Shell,
}

#[derive(Args)]
pub(crate) struct HealthArgs {
    /// The server's URL: http://HOST:PORT (REST) or grpc://HOST:PORT (gRPC).
    #[arg(long, env = "BEARING_SERVER", default_value = "http://127.0.0.1:8080")]
    pub(crate) server: String,
    /// Give up after this many milliseconds.
    #[arg(long, default_value_t = 2000)]
    pub(crate) timeout_ms: u64,
}

#[derive(Args)]
pub(crate) struct FrequenciesArgs {
    #[command(flatten)]
    pub(crate) target: TargetArgs,
    /// Shaft speed [rpm].
    #[arg(long)]
    pub(crate) rpm: f64,
    #[command(flatten)]
    pub(crate) model: ModelArgs,
    /// Print JSON.
    #[arg(long)]
    pub(crate) json: bool,
}
