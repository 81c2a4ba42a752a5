//! `bearing`: the command-line client. `--local` runs the engine in-process through the same
//! service layer the server uses.

use anyhow::{bail, Context};
use bearing::api::{DefectJson, ModelJson, SolveRequest, SolveResponse};
use bearing::engine::kinematics::Frequencies;
use bearing::service;
use clap::{Args, Parser, Subcommand};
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
            if !local {
                bail!("no server given: pass --local to run the engine in-process");
            }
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
