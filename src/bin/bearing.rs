//! `bearing`: the command-line client. `--local` runs the engine in-process through the same
//! service layer the server uses.

use anyhow::{bail, Context};
use bearing::api::ops::*;
use bearing::api::{DefectJson, ModelJson, SolveRequest, SolveResponse};
use bearing::engine::kinematics::Frequencies;
use bearing::service;
use bearing::service::ops;
use clap::{Args, Parser, Subcommand};
use std::io::Write;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

#[derive(Parser)]
#[command(
    name = "bearing",
    version,
    about = "Rotor–ball-bearing dynamics: HB-AFT steady states, RK reference, frequencies"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Args, Clone)]
struct ModelArgs {
    /// The API's model JSON (API.md "The model"); omitted: the study's 6312 case.
    #[arg(long, value_name = "FILE.json")]
    model: Option<std::path::PathBuf>,
    /// Add the study's outer-race defect (bottom, span π/64, 100 µm deep).
    #[arg(long)]
    defect: bool,
}

impl ModelArgs {
    fn load(&self) -> anyhow::Result<ModelJson> {
        let mut m: ModelJson = match &self.model {
            Some(p) => {
                let text = std::fs::read_to_string(p)
                    .with_context(|| format!("reading {}", p.display()))?;
                serde_json::from_str(&text)
                    .with_context(|| format!("parsing model JSON {}", p.display()))?
            }
            None => ModelJson::default(),
        };
        if self.defect && m.defect.is_none() {
            m.defect = Some(DefectJson::default());
        }
        Ok(m)
    }
}

#[derive(Subcommand)]
enum Command {
    /// Periodic steady state at one speed.
    Solve {
        /// Run the engine in-process.
        #[arg(long)]
        local: bool,
        /// Shaft speed [rpm].
        #[arg(long)]
        rpm: f64,
        #[command(flatten)]
        model: ModelArgs,
        /// Harmonics K (default 8).
        #[arg(long)]
        harmonics: Option<usize>,
        /// AFT samples N (default 1024).
        #[arg(long)]
        samples: Option<usize>,
        /// hb (default), rk (brute-force Dormand–Prince) or shooting.
        #[arg(long, value_parser = ["hb", "rk", "shooting"])]
        method: Option<String>,
        /// Compute Floquet multipliers.
        #[arg(long)]
        stability: bool,
        /// Solve N times cold and report the timing.
        #[arg(long, value_name = "N")]
        repeat: Option<usize>,
        /// Print the /v1/solve JSON response.
        #[arg(long)]
        json: bool,
    },
    /// Run-up / run-down sweep by arclength continuation (folds, jumps, resonances).
    Sweep {
        /// Run the engine in-process.
        #[arg(long)]
        local: bool,
        /// First speed [rpm].
        #[arg(long)]
        from: f64,
        /// Last speed [rpm].
        #[arg(long)]
        to: f64,
        /// Grid step [rpm].
        #[arg(long)]
        step: f64,
        /// up, down or up_down.
        #[arg(long, default_value = "up", value_parser = ["up", "down", "up_down"])]
        direction: String,
        #[command(flatten)]
        model: ModelArgs,
        /// Harmonics K (default 8).
        #[arg(long)]
        harmonics: Option<usize>,
        /// Print the API's NDJSON stream (one point per line, the summary last).
        #[arg(long)]
        json: bool,
        /// Write one row per point to this CSV file (units in the header).
        #[arg(long, value_name = "FILE.csv")]
        csv: Option<std::path::PathBuf>,
    },
    /// Spectrum of the steady state (line spectrum) or of a measured signal, with peaks
    /// labelled by the characteristic frequencies.
    Spectrum {
        /// Run the engine in-process.
        #[arg(long)]
        local: bool,
        /// Shaft speed [rpm].
        #[arg(long)]
        rpm: f64,
        #[command(flatten)]
        model: ModelArgs,
        /// A measured signal: CSV with columns x and y.
        #[arg(long, value_name = "FILE.csv", requires = "sample_rate")]
        signal: Option<std::path::PathBuf>,
        /// Sample rate of --signal [Hz].
        #[arg(long, value_name = "HZ")]
        sample_rate: Option<f64>,
        /// hann (default), flat_top or rectangular.
        #[arg(long, value_parser = ["hann", "flat_top", "rectangular"])]
        window: Option<String>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Healthy vs defective at one speed: amplitudes at VC = BPFO and 2VC = 2BPFO.
    Compare {
        /// Run the engine in-process.
        #[arg(long)]
        local: bool,
        /// Shaft speed [rpm].
        #[arg(long)]
        rpm: f64,
        #[command(flatten)]
        model: ModelArgs,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Linearised resonance estimates (E17–E20) beside the nonlinear peaks of a sweep.
    Resonance {
        /// Run the engine in-process.
        #[arg(long)]
        local: bool,
        #[command(flatten)]
        model: ModelArgs,
        /// Sweep start [rpm].
        #[arg(long, default_value_t = 1000.0)]
        from: f64,
        /// Sweep end [rpm].
        #[arg(long, default_value_t = 6000.0)]
        to: f64,
        /// Sweep step [rpm].
        #[arg(long, default_value_t = 25.0)]
        step: f64,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// An RK time series at a sample rate.
    Simulate {
        /// Run the engine in-process.
        #[arg(long)]
        local: bool,
        /// Shaft speed [rpm].
        #[arg(long)]
        rpm: f64,
        #[command(flatten)]
        model: ModelArgs,
        /// Output sample rate [Hz].
        #[arg(long, default_value_t = 16384.0)]
        sample_rate: f64,
        /// Duration [s].
        #[arg(long, default_value_t = 0.1)]
        duration: f64,
        /// steady (start on the HB orbit) or rest (static equilibrium, transient included).
        #[arg(long, default_value = "steady", value_parser = ["steady", "rest"])]
        start: String,
        /// Write t, x, y to this CSV file (else to stdout).
        #[arg(long, value_name = "FILE.csv")]
        csv: Option<std::path::PathBuf>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Contact stiffness K_c from a static load test (E21), with E22 beside it. CSV columns
    /// load_n, displacement_m.
    FitStiffness {
        /// Run the engine in-process.
        #[arg(long)]
        local: bool,
        /// The measurements.
        file: std::path::PathBuf,
        /// Radial clearance [m].
        #[arg(long)]
        clearance: Option<f64>,
        /// Whole rotor weight W_r [N].
        #[arg(long)]
        rotor_weight: Option<f64>,
        /// Fit the clearance too.
        #[arg(long)]
        fit_clearance: bool,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Damping from a free decay (E23), over all peaks. CSV columns time_s, displacement_m.
    FitDamping {
        /// Run the engine in-process.
        #[arg(long)]
        local: bool,
        /// The decay record.
        file: std::path::PathBuf,
        /// Mass M [kg].
        #[arg(long, default_value_t = 22.0)]
        mass: f64,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Characteristic frequencies (E1–E5) at one speed.
    Frequencies {
        /// Shaft speed [rpm].
        #[arg(long)]
        rpm: f64,
        #[command(flatten)]
        model: ModelArgs,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
}

fn main() {
    let cli = Cli::parse();
    if let Err(e) = run(cli) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Solve {
            local,
            rpm,
            model,
            harmonics,
            samples,
            method,
            stability,
            repeat,
            json,
        } => {
            need_local(local)?;
            let req = SolveRequest {
                model: Some(model.load()?),
                speed_rpm: Some(rpm),
                harmonics,
                samples,
                method,
                stability: Some(stability),
                ..Default::default()
            };
            let resp = service::solve(&req)?;
            let timing = match repeat {
                Some(0) => bail!("--repeat: must be >= 1"),
                Some(n) => {
                    let mut times = Vec::with_capacity(n);
                    for _ in 0..n {
                        let t = Instant::now();
                        std::hint::black_box(service::solve(&req)?);
                        times.push(t.elapsed().as_secs_f64() * 1e6);
                    }
                    times.sort_by(|a, b| a.total_cmp(b));
                    Some((times[n / 2], times[0], n))
                }
                None => None,
            };
            if json {
                let mut v = serde_json::to_value(&resp)?;
                if let Some((med, min, runs)) = timing {
                    v["timing"] =
                        serde_json::json!({"median_us": med, "min_us": min, "runs": runs});
                }
                println!("{}", serde_json::to_string_pretty(&v)?);
            } else {
                print_solution(&resp);
                if let Some((med, min, runs)) = timing {
                    println!(
                        "\ntiming: median {med:.1} µs, min {min:.1} µs over {runs} cold solves"
                    );
                }
            }
            if !resp.converged {
                std::process::exit(2);
            }
            Ok(())
        }
        Command::Sweep {
            local,
            from,
            to,
            step,
            direction,
            model,
            harmonics,
            json,
            csv,
        } => {
            need_local(local)?;
            let req = SweepRequest {
                model: Some(model.load()?),
                from_rpm: Some(from),
                to_rpm: Some(to),
                step_rpm: Some(step),
                direction: Some(direction),
                harmonics,
                ..Default::default()
            };
            let mut points = Vec::new();
            let stdout = std::io::stdout();
            let cancel = AtomicBool::new(false);
            if !json {
                println!(
                    "{:>9} {:>4} {:>5} {:>6} {:>8} {:>8} {:>8} {:>8} {:>8}",
                    "rpm", "pass", "conv", "stable", "|X1|", "|Y1|", "|X2|", "|Y2|", "max|mu|"
                );
            }
            let summary = ops::sweep(
                &req,
                &mut |p: SweepPointJson| {
                    let mut out = stdout.lock();
                    if json {
                        let _ = writeln!(out, "{}", serde_json::to_string(&p).unwrap_or_default());
                    } else {
                        let a = |v: &Vec<f64>, i: usize| v.get(i).copied().unwrap_or(f64::NAN);
                        let _ = writeln!(
                            out,
                            "{:>9.1} {:>4} {:>5} {:>6} {:>8.4} {:>8.4} {:>8.4} {:>8.4} {:>8.4}{}",
                            p.speed_rpm,
                            p.direction,
                            p.converged,
                            p.stable.map_or("-".to_string(), |s| s.to_string()),
                            a(&p.amplitude.x, 0),
                            a(&p.amplitude.y, 0),
                            a(&p.amplitude.x, 1),
                            a(&p.amplitude.y, 1),
                            p.max_floquet_multiplier.unwrap_or(f64::NAN),
                            match (&p.instability, &p.reason) {
                                (Some(i), _) => format!("  unstable: {i}"),
                                (None, Some(r)) => format!("  {r}"),
                                _ => String::new(),
                            }
                        );
                    }
                    points.push(p);
                },
                &cancel,
            )?;
            if json {
                println!(
                    "{}",
                    serde_json::to_string(&SweepSummaryLine {
                        summary: summary.clone()
                    })?
                );
            } else {
                print_summary(&summary);
            }
            if let Some(path) = csv {
                write_sweep_csv(&path, &points)?;
                eprintln!("wrote {} rows to {}", points.len(), path.display());
            }
            Ok(())
        }
        Command::Spectrum {
            local,
            rpm,
            model,
            signal,
            sample_rate,
            window,
            json,
        } => {
            need_local(local)?;
            let signal = match signal {
                Some(path) => {
                    let text = std::fs::read_to_string(&path)
                        .with_context(|| format!("reading {}", path.display()))?;
                    let cols = bearing::api::csv::read_columns(
                        &text,
                        &["x", "y"],
                        &path.display().to_string(),
                    )?;
                    Some(SignalJson {
                        sample_rate_hz: sample_rate.unwrap_or(f64::NAN),
                        x: cols[0].clone(),
                        y: cols[1].clone(),
                    })
                }
                None => None,
            };
            let req = SpectrumRequest {
                model: Some(model.load()?),
                speed_rpm: Some(rpm),
                signal,
                window,
                ..Default::default()
            };
            let r = ops::spectrum(&req)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&r)?);
            } else {
                println!(
                    "{} spectrum at {rpm} rpm (resolution {:.4} Hz, amplitudes in {})",
                    r.source, r.resolution_hz, r.units
                );
                println!("{:>10} {:>4} {:>10}  label", "f [Hz]", "dir", "amplitude");
                for p in &r.peaks {
                    println!(
                        "{:>10.3} {:>4} {:>10.4}  {}",
                        p.frequency_hz,
                        p.direction,
                        p.amplitude,
                        p.label.as_deref().unwrap_or("-")
                    );
                }
            }
            Ok(())
        }
        Command::Compare {
            local,
            rpm,
            model,
            json,
        } => {
            need_local(local)?;
            let r = ops::compare(&CompareRequest {
                model: Some(model.load()?),
                speed_rpm: Some(rpm),
                ..Default::default()
            })?;
            if json {
                println!("{}", serde_json::to_string_pretty(&r)?);
            } else {
                println!(
                    "healthy vs defective at {rpm} rpm (VC = BPFO = {:.3} Hz), amplitudes in µm",
                    r.fundamental_hz
                );
                println!(
                    "{:<4} {:<11} {:>10} {:>10} {:>8}",
                    "dir", "line", "healthy", "defective", "ratio"
                );
                for (d, c) in [("x", &r.x), ("y", &r.y)] {
                    for h in [&c.basic, &c.second].into_iter().flatten() {
                        println!(
                            "{d:<4} {:<11} {:>10.4} {:>10.4} {:>8.2}",
                            h.label,
                            h.healthy_m * 1e6,
                            h.defective_m * 1e6,
                            h.ratio.unwrap_or(f64::NAN)
                        );
                    }
                }
            }
            Ok(())
        }
        Command::Resonance {
            local,
            model,
            from,
            to,
            step,
            json,
        } => {
            need_local(local)?;
            let req = ResonanceRequest {
                model: Some(model.load()?),
                from_rpm: Some(from),
                to_rpm: Some(to),
                step_rpm: Some(step),
                ..Default::default()
            };
            let r = ops::resonance(&req, &AtomicBool::new(false))?;
            if json {
                println!("{}", serde_json::to_string_pretty(&r)?);
            } else {
                print_summary(&SweepSummaryJson {
                    resonances: r.resonances,
                    jumps: r.jumps,
                    linear_estimates: r.linear_estimates,
                    ..Default::default()
                });
            }
            Ok(())
        }
        Command::Simulate {
            local,
            rpm,
            model,
            sample_rate,
            duration,
            start,
            csv,
            json,
        } => {
            need_local(local)?;
            let req = SimulateRequest {
                model: Some(model.load()?),
                speed_rpm: Some(rpm),
                sample_rate_hz: Some(sample_rate),
                duration_s: Some(duration),
                start: Some(start),
                ..Default::default()
            };
            let r = ops::simulate(&req)?;
            if json {
                println!("{}", serde_json::to_string(&r)?);
                return Ok(());
            }
            let mut w: Box<dyn Write> = match &csv {
                Some(p) => Box::new(std::io::BufWriter::new(
                    std::fs::File::create(p)
                        .with_context(|| format!("creating {}", p.display()))?,
                )),
                None => Box::new(std::io::stdout().lock()),
            };
            writeln!(w, "time_s,x_m,y_m")?;
            for i in 0..r.time_s.len() {
                writeln!(w, "{:.9},{:.6e},{:.6e}", r.time_s[i], r.x_m[i], r.y_m[i])?;
            }
            Ok(())
        }
        Command::FitStiffness {
            local,
            file,
            clearance,
            rotor_weight,
            fit_clearance,
            json,
        } => {
            need_local(local)?;
            let text = std::fs::read_to_string(&file)
                .with_context(|| format!("reading {}", file.display()))?;
            let cols = bearing::api::csv::read_columns(
                &text,
                &["load_n", "displacement_m"],
                &file.display().to_string(),
            )?;
            let req = StiffnessFitRequest {
                measurements: cols[0]
                    .iter()
                    .zip(&cols[1])
                    .map(|(&l, &d)| LoadPointJson {
                        load_n: l,
                        displacement_m: d,
                    })
                    .collect(),
                radial_clearance_m: clearance,
                rotor_weight_n: rotor_weight,
                fit_clearance: Some(fit_clearance),
                ..Default::default()
            };
            let r = ops::fit_stiffness(&req)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&r)?);
            } else {
                println!("K_c = {:.5e} N/m^1.5, 95 % interval [{:.5e}, {:.5e}] from {} points, rms residual {:.3} N",
                    r.contact_stiffness_n_per_m1_5, r.ci95[0], r.ci95[1], r.points, r.rms_residual_n);
                if let Some(ci) = r.clearance_ci95 {
                    println!(
                        "clearance = {:.4} µm, 95 % interval [{:.4}, {:.4}] µm",
                        r.radial_clearance_m * 1e6,
                        ci[0] * 1e6,
                        ci[1] * 1e6
                    );
                }
                println!(
                    "empirical radial stiffness (E22) {:.4e} N/m at {:.1} N",
                    r.radial_stiffness_n_per_m, r.radial_stiffness_load_n
                );
            }
            Ok(())
        }
        Command::FitDamping {
            local,
            file,
            mass,
            json,
        } => {
            need_local(local)?;
            let text = std::fs::read_to_string(&file)
                .with_context(|| format!("reading {}", file.display()))?;
            let cols = bearing::api::csv::read_columns(
                &text,
                &["time_s", "displacement_m"],
                &file.display().to_string(),
            )?;
            let r = ops::fit_damping(&DampingFitRequest {
                time_s: cols[0].clone(),
                displacement_m: cols[1].clone(),
                mass_kg: Some(mass),
            })?;
            if json {
                println!("{}", serde_json::to_string_pretty(&r)?);
            } else {
                println!("c = {:.4} N·s/m, 95 % interval [{:.4}, {:.4}] over {} peaks; damped frequency {:.3} Hz, damping ratio {:.5}",
                    r.damping_n_s_per_m, r.ci95[0], r.ci95[1], r.peaks, r.damped_frequency_hz, r.damping_ratio);
            }
            Ok(())
        }
        Command::Frequencies { rpm, model, json } => {
            let m = model.load()?.to_engine()?;
            bearing::engine::model::validate_speed("rpm", rpm)?;
            let f = Frequencies::new(&m.bearing, rpm);
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&bearing::api::FrequenciesJson::from(&f))?
                );
            } else {
                print_frequencies(&f);
            }
            Ok(())
        }
    }
}

fn need_local(local: bool) -> anyhow::Result<()> {
    if !local {
        bail!("no server given: pass --local to run the engine in-process");
    }
    Ok(())
}

fn print_summary(s: &SweepSummaryJson) {
    if !s.folds.is_empty() {
        let f: Vec<String> = s
            .folds
            .iter()
            .map(|f| format!("{:.1} ({})", f.speed_rpm, f.direction))
            .collect();
        println!("\nfolds: {}", f.join(", "));
    }
    if !s.jumps.is_empty() {
        println!("\njumps:");
        for j in &s.jumps {
            println!("  {:<4} {:>8.1} -> {:>8.1} rpm, largest amplitude {:.3} -> {:.3} ({} periods integrated)",
                j.direction, j.from_rpm, j.to_rpm, j.amplitude_before, j.amplitude_after, j.periods_integrated);
        }
    }
    println!(
        "\nresonance peaks (nonlinear, on the stable branch) beside the linearised estimate (E20):"
    );
    println!(
        "  {:<4} {:>9} {:>4} {:>3} {:<14} {:>9} {:>10} {:>8}",
        "pass", "rpm", "dir", "k", "kind", "|amp|", "linear", "at fold"
    );
    for r in &s.resonances {
        println!(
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
    for l in &s.linear_estimates {
        println!("linearised {}: k = {:.4e} N/m, f_n = {:.2} Hz, primary {:.1} rpm, 2x {:.1} rpm, 3x {:.1} rpm",
            l.direction, l.mean_stiffness_n_per_m, l.natural_hz, l.primary_rpm, l.superharmonic_rpm[0], l.superharmonic_rpm[1]);
    }
}

fn write_sweep_csv(path: &std::path::Path, points: &[SweepPointJson]) -> anyhow::Result<()> {
    let k = points.first().map_or(0, |p| p.amplitude.x.len());
    let mut w =
        csv::Writer::from_path(path).with_context(|| format!("creating {}", path.display()))?;
    let mut header: Vec<String> = [
        "speed_rpm",
        "pass",
        "converged",
        "stable",
        "max_floquet_multiplier",
        "branch",
        "mean_x_delta0",
        "mean_y_delta0",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for d in ["x", "y"] {
        for h in 1..=k {
            header.push(format!("amp_{d}{h}_delta0"));
        }
    }
    header.push("reason".into());
    w.write_record(&header)?;
    for p in points {
        let mut row = vec![
            p.speed_rpm.to_string(),
            p.direction.clone(),
            p.converged.to_string(),
            p.stable.map_or(String::new(), |s| s.to_string()),
            p.max_floquet_multiplier
                .map_or(String::new(), |v| v.to_string()),
            p.branch.to_string(),
            p.coefficients.x.mean.to_string(),
            p.coefficients.y.mean.to_string(),
        ];
        for a in p.amplitude.x.iter().chain(&p.amplitude.y) {
            row.push(a.to_string());
        }
        row.push(p.reason.clone().unwrap_or_default());
        w.write_record(&row)?;
    }
    w.flush()?;
    Ok(())
}

fn expression(name: &str, s: &bearing::api::Series) -> String {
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

fn print_solution(r: &SolveResponse) {
    let status = if r.converged {
        "converged"
    } else {
        "NOT converged"
    };
    println!(
        "{status} ({}) in {} iterations ({} in all, route {}), residual {:.2e}, method {}",
        r.termination, r.iterations, r.total_iterations, r.route, r.residual_norm, r.method
    );
    println!(
        "speed {} rpm, fundamental Ω/2π = VC = {:.3} Hz; displacements in units of δ0 = {:.3e} m\n",
        r.speed_rpm, r.fundamental_hz, r.length_scale_m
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
    if let Some(st) = &r.stability {
        println!(
            "\nstability: {} (max |Floquet multiplier| = {:.5})",
            if st.stable { "stable" } else { "UNSTABLE" },
            st.max_floquet_multiplier
        );
    }
    let f = &r.frequencies;
    println!("\n{:<6} {:>10} {:>8}", "", "Hz", "order");
    for (n, v) in [
        ("1X", f.shaft_hz),
        ("FTF", f.cage_hz),
        ("VC", f.vc_hz),
        ("BPFO", f.bpfo_hz),
        ("BPFI", f.bpfi_hz),
        ("BSF", f.bsf_hz),
    ] {
        println!("{n:<6} {v:>10.3} {:>8.4}", v / f.shaft_hz);
    }
}

fn print_frequencies(f: &Frequencies) {
    println!(
        "cage ratio B = {:.6} ({:?})",
        f.cage_ratio, f.cage_ratio_form
    );
    println!("{:<6} {:>10} {:>8}", "", "Hz", "order");
    for (n, hz, o) in f.table() {
        println!("{n:<6} {hz:>10.3} {o:>8.4}");
    }
}
