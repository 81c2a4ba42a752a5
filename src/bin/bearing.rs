//! `bearing`: the command-line client. `--local` runs the engine in-process through the same
//! service layer the server uses.

use anyhow::{bail, Context};
use bearing::api::ops::*;
use bearing::api::{DefectJson, FrequenciesJson, ModelJson, SolveRequest, SolveResponse};
use bearing::server::convert::FrequenciesRequest;
use bearing::server::proto::v1 as pb;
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

/// Where the work runs: in-process (`--local`) or on a server (`--server URL`, REST or gRPC).
#[derive(Args, Clone)]
struct TargetArgs {
    /// Run the engine in-process.
    #[arg(long, conflicts_with = "server")]
    local: bool,
    /// The server's URL: http://HOST:PORT (REST) or grpc://HOST:PORT (gRPC), same port.
    /// `sweep --split` takes a comma-separated list.
    #[arg(long, env = "BEARING_SERVER", value_name = "URL")]
    server: Option<String>,
}

enum Target {
    Local,
    Remote(Remote),
}

impl Target {
    /// One operation: in-process through the service layer, or sent to the server (POSTed
    /// to `path` over REST, the matching RPC over gRPC).
    fn call<Q: Rpc<R>, R: serde::de::DeserializeOwned>(
        &self,
        path: &str,
        req: &Q,
        local: impl FnOnce(&Q) -> bearing::engine::Result<R>,
    ) -> anyhow::Result<R> {
        match self {
            Target::Local => Ok(local(req)?),
            Target::Remote(r) => r.post(path, req),
        }
    }
}

impl TargetArgs {
    fn resolve(&self) -> anyhow::Result<Target> {
        match (&self.server, self.local) {
            (_, true) => Ok(Target::Local),
            // A comma-separated list (for `sweep --split`) serves single requests by its first.
            (Some(url), false) => Ok(Target::Remote(Remote::new(
                url.split(',').next().unwrap_or_default().trim(),
            )?)),
            (None, false) => bail!("no server given: pass --server URL (or set BEARING_SERVER), or --local to run the engine in-process"),
        }
    }
}

/// A client of `bearing-server`: REST for `http://` and `https://` URLs, gRPC for `grpc://`
/// ones. Either way it takes and returns the API's wire (JSON) types, so every table, JSON and
/// CSV output is the same whichever transport; server errors come back as one line.
enum Remote {
    Rest(Rest),
    // Boxed: the runtime makes it large.
    Grpc(Box<Grpc>),
}

impl Remote {
    fn new(url: &str) -> anyhow::Result<Remote> {
        match url.split_once("://").map(|(scheme, _)| scheme) {
            Some("http" | "https") => Ok(Remote::Rest(Rest::new(url)?)),
            Some("grpc") => Ok(Remote::Grpc(Box::new(Grpc::new(url)?))),
            _ => bail!(
                "--server: unsupported URL {url:?}: use http://HOST:PORT or https://HOST:PORT (REST) or grpc://HOST:PORT (gRPC)"
            ),
        }
    }

    /// One unary operation: POSTed to `path` (REST) or the matching RPC (gRPC).
    fn post<Q: Rpc<R>, R: serde::de::DeserializeOwned>(
        &self,
        path: &str,
        req: &Q,
    ) -> anyhow::Result<R> {
        match self {
            Remote::Rest(r) => r.post(path, req),
            Remote::Grpc(g) => g.call(req.clone()),
        }
    }

    /// A sweep, each point to `on_point` as it arrives; the summary at the end.
    fn sweep(
        &self,
        req: &SweepRequest,
        on_point: &mut dyn FnMut(SweepPointJson),
    ) -> anyhow::Result<SweepSummaryJson> {
        match self {
            Remote::Rest(r) => r.sweep(req, on_point),
            Remote::Grpc(g) => g.sweep(req, on_point),
        }
    }
}

/// A REST client: JSON in, JSON out, server errors as one line.
struct Rest {
    base: String,
    http: reqwest::blocking::Client,
}

impl Rest {
    fn new(url: &str) -> anyhow::Result<Rest> {
        let base = url.trim_end_matches('/').to_string();
        let http = reqwest::blocking::Client::builder().timeout(None).build()?;
        Ok(Rest { base, http })
    }

    fn send(
        &self,
        path: &str,
        body: &impl serde::Serialize,
    ) -> anyhow::Result<reqwest::blocking::Response> {
        let url = format!("{}{path}", self.base);
        let resp = self
            .http
            .post(&url)
            .json(body)
            .send()
            .with_context(|| format!("POST {url}"))?;
        if resp.status().is_success() {
            return Ok(resp);
        }
        let status = resp.status();
        let text = resp.text().unwrap_or_default();
        bail!("{}", server_error(status.as_u16(), &text))
    }

    fn post<R: serde::de::DeserializeOwned>(
        &self,
        path: &str,
        body: &impl serde::Serialize,
    ) -> anyhow::Result<R> {
        let resp = self.send(path, body)?;
        resp.json()
            .with_context(|| format!("decoding the answer of {path}"))
    }

    /// Streams `/v1/sweep`: each NDJSON point line to `on_point` as it arrives.
    fn sweep(
        &self,
        req: &SweepRequest,
        on_point: &mut dyn FnMut(SweepPointJson),
    ) -> anyhow::Result<SweepSummaryJson> {
        use std::io::BufRead;
        let resp = self.send("/v1/sweep", req)?;
        let mut n = 0usize;
        for line in std::io::BufReader::new(resp).lines() {
            if INTERRUPTED.load(std::sync::atomic::Ordering::Relaxed) {
                bail!("interrupted");
            }
            let line = line.context("reading the sweep stream")?;
            if line.trim().is_empty() {
                continue;
            }
            let v: serde_json::Value =
                serde_json::from_str(&line).context("a sweep line is not JSON")?;
            if v.get("summary").is_some() {
                let s: SweepSummaryLine = serde_json::from_value(v)?;
                return Ok(s.summary);
            }
            if v.get("error").is_some() {
                bail!(
                    "the sweep stopped after {n} points: {}",
                    server_error(200, &line)
                );
            }
            on_point(serde_json::from_value(v).context("decoding a sweep point")?);
            n += 1;
        }
        bail!("the sweep stream ended before its summary ({n} points received)")
    }
}

type GrpcClient = pb::bearing_dynamics_client::BearingDynamicsClient<tonic::transport::Channel>;

/// The largest gRPC reply the CLI accepts [bytes]. tonic's default of 4 MiB is below a long
/// simulate reply (the server allows 400 000 samples, about 9.6 MB), so raise it well above.
const GRPC_MAX_MESSAGE_BYTES: usize = 64 << 20;

/// A gRPC client (`grpc://HOST:PORT`, plaintext HTTP/2) on a small tokio runtime of its own,
/// so the CLI stays synchronous. One worker thread drives the connection; the calls block on
/// it (`sweep --split` calls one client from several threads, which a current-thread runtime
/// would serialise).
struct Grpc {
    rt: tokio::runtime::Runtime,
    client: GrpcClient,
}

/// `grpc://HOST:PORT` as the `http://HOST:PORT` endpoint tonic dials.
fn grpc_endpoint(url: &str) -> anyhow::Result<tonic::transport::Endpoint> {
    let authority = url
        .strip_prefix("grpc://")
        .unwrap_or(url)
        .trim_end_matches('/');
    if authority.is_empty() || authority.contains('/') {
        bail!("--server: a gRPC URL is grpc://HOST:PORT (no path), got {url:?}");
    }
    tonic::transport::Endpoint::from_shared(format!("http://{authority}"))
        .with_context(|| format!("--server: {url:?} is not a valid grpc://HOST:PORT URL"))
}

fn grpc_runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .context("starting the gRPC client's runtime")
}

impl Grpc {
    fn new(url: &str) -> anyhow::Result<Grpc> {
        let endpoint = grpc_endpoint(url)?.connect_timeout(std::time::Duration::from_secs(10));
        let rt = grpc_runtime()?;
        let channel = rt
            .block_on(endpoint.connect())
            .map_err(|e| anyhow::anyhow!("connecting to {url}: {}", error_chain(&e)))?;
        let client = GrpcClient::new(channel).max_decoding_message_size(GRPC_MAX_MESSAGE_BYTES);
        Ok(Grpc { rt, client })
    }

    fn call<Q: Rpc<R>, R>(&self, req: Q) -> anyhow::Result<R> {
        self.rt
            .block_on(req.rpc(self.client.clone()))
            .map_err(|s| anyhow::anyhow!(grpc_error(&s)))
    }

    /// The `Sweep` server stream: each point to `on_point` as it arrives. Ctrl-C (checked at
    /// least every 100 ms) drops the stream, which cancels the call; the points kept are the
    /// caller's.
    fn sweep(
        &self,
        req: &SweepRequest,
        on_point: &mut dyn FnMut(SweepPointJson),
    ) -> anyhow::Result<SweepSummaryJson> {
        use bearing::server::convert::SweepLine;
        let mut client = self.client.clone();
        self.rt.block_on(async {
            let mut stream = client
                .sweep(pb::SweepRequest::from(req.clone()))
                .await
                .map_err(|s| anyhow::anyhow!(grpc_error(&s)))?
                .into_inner();
            let mut n = 0usize;
            loop {
                if INTERRUPTED.load(std::sync::atomic::Ordering::Relaxed) {
                    bail!("interrupted");
                }
                let next = tokio::select! {
                    m = stream.message() => m,
                    () = tokio::time::sleep(std::time::Duration::from_millis(100)) => continue,
                };
                match next {
                    Err(s) => bail!("the sweep stopped after {n} points: {}", grpc_error(&s)),
                    Ok(None) => {
                        bail!("the sweep stream ended before its summary ({n} points received)")
                    }
                    Ok(Some(ev)) => match ev.event.map(SweepLine::from) {
                        Some(SweepLine::Point(p)) => {
                            on_point(p);
                            n += 1;
                        }
                        Some(SweepLine::Summary(s)) => return Ok(s.summary),
                        None => bail!("a sweep event with neither a point nor a summary"),
                    },
                }
            }
        })
    }
}

/// An error and its sources as one line, each message once (tonic's transport errors repeat
/// theirs: "tcp connect error: tcp connect error: Connection refused").
fn error_chain(e: &dyn std::error::Error) -> String {
    let mut parts: Vec<String> = Vec::new();
    let mut next = Some(e);
    while let Some(err) = next {
        let m = err.to_string();
        if parts.last() != Some(&m) {
            parts.push(m);
        }
        next = err.source();
    }
    parts.join(": ")
}

/// A request type with its gRPC method: the wire request converted to proto, the reply back to
/// the wire response `R` (src/server/convert.rs holds both directions).
trait Rpc<R>: serde::Serialize + Clone {
    async fn rpc(self, client: GrpcClient) -> Result<R, tonic::Status>;
}

macro_rules! rpcs {
    ($($req:ty => $pb:ty, $method:ident -> $resp:ty;)*) => {$(
        impl Rpc<$resp> for $req {
            async fn rpc(self, mut client: GrpcClient) -> Result<$resp, tonic::Status> {
                Ok(client.$method(<$pb>::from(self)).await?.into_inner().into())
            }
        }
    )*};
}

rpcs! {
    SolveRequest => pb::SolveRequest, solve -> SolveResponse;
    FrequenciesRequest => pb::FrequenciesRequest, frequencies -> FrequenciesJson;
    SpectrumRequest => pb::SpectrumRequest, spectrum -> SpectrumResponse;
    CompareRequest => pb::CompareRequest, compare -> CompareResponse;
    ResonanceRequest => pb::ResonanceRequest, resonance -> ResonanceResponse;
    SimulateRequest => pb::SimulateRequest, simulate -> SimulateResponse;
    StiffnessFitRequest => pb::FitStiffnessRequest, fit_stiffness -> StiffnessFitResponse;
    DampingFitRequest => pb::FitDampingRequest, fit_damping -> DampingFitResponse;
}

/// A gRPC status as one line, like the REST errors: the server puts `"field: message"` in the
/// status message and the field in the `x-error-field` metadata (src/server/error.rs).
fn grpc_error(s: &tonic::Status) -> String {
    let message = s.message().replace(['\r', '\n'], " ");
    let code = grpc_code_name(s.code());
    match s
        .metadata()
        .get("x-error-field")
        .and_then(|v| v.to_str().ok())
    {
        Some(f) => {
            let m = message
                .strip_prefix(f)
                .and_then(|m| m.strip_prefix(": "))
                .unwrap_or(&message);
            format!("{f}: {m} (gRPC {code})")
        }
        None if message.is_empty() => format!("gRPC {code}"),
        None => format!("{message} (gRPC {code})"),
    }
}

/// The canonical name of a gRPC status code (as grpc-status documents them).
fn grpc_code_name(c: tonic::Code) -> &'static str {
    use tonic::Code;
    match c {
        Code::Ok => "OK",
        Code::Cancelled => "CANCELLED",
        Code::Unknown => "UNKNOWN",
        Code::InvalidArgument => "INVALID_ARGUMENT",
        Code::DeadlineExceeded => "DEADLINE_EXCEEDED",
        Code::NotFound => "NOT_FOUND",
        Code::AlreadyExists => "ALREADY_EXISTS",
        Code::PermissionDenied => "PERMISSION_DENIED",
        Code::ResourceExhausted => "RESOURCE_EXHAUSTED",
        Code::FailedPrecondition => "FAILED_PRECONDITION",
        Code::Aborted => "ABORTED",
        Code::OutOfRange => "OUT_OF_RANGE",
        Code::Unimplemented => "UNIMPLEMENTED",
        Code::Internal => "INTERNAL",
        Code::Unavailable => "UNAVAILABLE",
        Code::DataLoss => "DATA_LOSS",
        Code::Unauthenticated => "UNAUTHENTICATED",
    }
}

/// `bearing health` over gRPC: the standard `grpc.health.v1` check of the server as a whole
/// and of the `BearingDynamics` service, each within `timeout`.
fn grpc_health(url: &str, timeout: std::time::Duration) -> anyhow::Result<()> {
    use tonic_health::pb::HealthCheckRequest;
    use tonic_health::pb::{health_check_response::ServingStatus, health_client::HealthClient};
    let endpoint = grpc_endpoint(url)?
        .connect_timeout(timeout)
        .timeout(timeout);
    let rt = grpc_runtime()?;
    rt.block_on(async {
        let channel = endpoint
            .connect()
            .await
            .map_err(|e| anyhow::anyhow!("connecting to {url}: {}", error_chain(&e)))?;
        let mut health = HealthClient::new(channel);
        for service in ["", pb::bearing_dynamics_server::SERVICE_NAME] {
            let name = if service.is_empty() {
                "the server"
            } else {
                service
            };
            let r = health
                .check(HealthCheckRequest {
                    service: service.to_string(),
                })
                .await
                .map_err(|s| {
                    anyhow::anyhow!("{url}: health check of {name}: {}", grpc_error(&s))
                })?;
            let status = r.into_inner().status();
            if status != ServingStatus::Serving {
                bail!("{url}: {name} is {}", status.as_str_name());
            }
        }
        Ok(())
    })
}

/// `--plot FILE`: refuse an unknown extension before any computation.
fn check_plot_path(path: Option<&std::path::Path>) -> anyhow::Result<()> {
    if let Some(p) = path {
        bearing::plot::check_path(p)?;
    }
    Ok(())
}

/// Half the radial clearance [m] of the model, for the plots' clearance circle (`None` at zero
/// clearance, without a plot, or for a model the engine rejects: the solve reports that).
fn plot_delta0(plot: Option<&std::path::Path>, model: &ModelJson) -> Option<f64> {
    plot?;
    let d = model.to_engine().ok()?.delta0();
    (d > 0.0).then_some(d)
}

/// `{"error": {"code", "message", "field"}}` as one line.
fn server_error(status: u16, body: &str) -> String {
    let v: serde_json::Value = serde_json::from_str(body).unwrap_or(serde_json::Value::Null);
    let e = &v["error"];
    match (e["field"].as_str(), e["message"].as_str()) {
        (Some(f), Some(m)) => format!("{f}: {m} (HTTP {status})"),
        (None, Some(m)) => format!("{m} (HTTP {status})"),
        _ => format!("HTTP {status}: {}", body.trim()),
    }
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
        #[command(flatten)]
        target: TargetArgs,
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
        /// Period of the orbit in VC periods (default 1; MODEL.md E30): the fundamental is
        /// VC/period and --harmonics counts its harmonics.
        #[arg(long)]
        period: Option<usize>,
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
        /// Draw the orbit and the time response (from the coefficients) to this SVG or PNG file.
        #[arg(long, value_name = "FILE.svg|FILE.png")]
        plot: Option<std::path::PathBuf>,
    },
    /// Run-up / run-down sweep by arclength continuation (folds, jumps, resonances).
    Sweep {
        #[command(flatten)]
        target: TargetArgs,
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
        /// Period (in VC periods) of the branch to start on (default 1); the sweep switches to
        /// period 2, 4, … at period doublings by itself.
        #[arg(long)]
        period: Option<usize>,
        /// Print the API's NDJSON stream (one point per line, the summary last).
        #[arg(long)]
        json: bool,
        /// Write one row per point to this CSV file (units in the header).
        #[arg(long, value_name = "FILE.csv")]
        csv: Option<std::path::PathBuf>,
        /// Show a progress bar on stderr even when it is not a terminal.
        #[arg(long)]
        progress: bool,
        /// Cut the speed range into N contiguous chunks swept concurrently (one streamed
        /// request each, spread round-robin over a comma-separated `--server` list or by the
        /// gateway), then merge them in speed order, checking every seam.
        #[arg(long, default_value_t = 1, value_name = "N")]
        split: usize,
        /// Draw the frequency–amplitude curves to this SVG or PNG file.
        #[arg(long, value_name = "FILE.svg|FILE.png")]
        plot: Option<std::path::PathBuf>,
    },
    /// Spectrum of the steady state (line spectrum) or of a measured signal, with peaks
    /// labelled by the characteristic frequencies.
    Spectrum {
        #[command(flatten)]
        target: TargetArgs,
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
        /// Draw the spectrum with its labelled peaks to this SVG or PNG file.
        #[arg(long, value_name = "FILE.svg|FILE.png")]
        plot: Option<std::path::PathBuf>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
        /// Write one row per frequency to this CSV file (amplitudes x and y with their units
        /// in the header, the peak label).
        #[arg(long, value_name = "FILE.csv")]
        csv: Option<std::path::PathBuf>,
    },
    /// Healthy vs defective at one speed: amplitudes at VC = BPFO and 2VC = 2BPFO.
    Compare {
        #[command(flatten)]
        target: TargetArgs,
        /// Shaft speed [rpm].
        #[arg(long)]
        rpm: f64,
        #[command(flatten)]
        model: ModelArgs,
        /// Print JSON.
        #[arg(long)]
        json: bool,
        /// Draw the amplitudes as grouped bars (healthy beside defective) to this SVG or PNG
        /// file.
        #[arg(long, value_name = "FILE.svg|FILE.png")]
        plot: Option<std::path::PathBuf>,
    },
    /// Linearised resonance estimates (E17–E20) beside the nonlinear peaks of a sweep.
    Resonance {
        #[command(flatten)]
        target: TargetArgs,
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
        #[command(flatten)]
        target: TargetArgs,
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
        /// Draw the time response and the orbit to this SVG or PNG file.
        #[arg(long, value_name = "FILE.svg|FILE.png")]
        plot: Option<std::path::PathBuf>,
    },
    /// Contact stiffness K_c from a static load test (E21), with E22 beside it. CSV columns
    /// load_n, displacement_m.
    FitStiffness {
        #[command(flatten)]
        target: TargetArgs,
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
        #[command(flatten)]
        target: TargetArgs,
        /// The decay record.
        file: std::path::PathBuf,
        /// Mass M [kg].
        #[arg(long, default_value_t = 22.0)]
        mass: f64,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Shell completions: `bearing completions bash > /etc/bash_completion.d/bearing`.
    Completions {
        /// bash, zsh, fish, elvish or powershell.
        shell: clap_complete::Shell,
    },
    /// Is the server up and ready? Exit 0 when `/healthz` and `/readyz` both answer 200
    /// (used by the container's HEALTHCHECK), or for a grpc:// URL when the grpc.health.v1
    /// check answers SERVING for the server and for bearing.v1.BearingDynamics.
    Health {
        /// The server's URL: http://HOST:PORT (REST) or grpc://HOST:PORT (gRPC).
        #[arg(long, env = "BEARING_SERVER", default_value = "http://127.0.0.1:8080")]
        server: String,
        /// Give up after this many milliseconds.
        #[arg(long, default_value_t = 2000)]
        timeout_ms: u64,
    },
    /// Characteristic frequencies (E1–E5) at one speed: in-process unless `--server` (or
    /// BEARING_SERVER) names a server.
    Frequencies {
        #[command(flatten)]
        target: TargetArgs,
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
    // Behave like a Unix filter: `bearing … | head` ends quietly instead of panicking on EPIPE.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    if let Err(e) = run(cli) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Solve {
            target,
            rpm,
            model,
            harmonics,
            samples,
            period,
            method,
            stability,
            repeat,
            json,
            plot,
        } => {
            let target = target.resolve()?;
            check_plot_path(plot.as_deref())?;
            let model = model.load()?;
            let delta0 = plot_delta0(plot.as_deref(), &model);
            // The length unit: δ0, or at zero clearance (W/K_c)^(2/3) (engine model.rs).
            let unit = match model.to_engine() {
                Ok(m) if m.delta0() == 0.0 => "L = (W/K_c)^(2/3)",
                _ => "δ0",
            };
            let req = SolveRequest {
                model: Some(model),
                speed_rpm: Some(rpm),
                harmonics,
                samples,
                period,
                method,
                stability: Some(stability),
                ..Default::default()
            };
            let run = |req: &SolveRequest| -> anyhow::Result<SolveResponse> {
                target.call("/v1/solve", req, service::solve)
            };
            let resp = run(&req)?;
            let timing = match repeat {
                Some(0) => bail!("--repeat: must be >= 1"),
                Some(n) => {
                    let mut times = Vec::with_capacity(n);
                    for _ in 0..n {
                        let t = Instant::now();
                        std::hint::black_box(run(&req)?);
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
                print_solution(&resp, unit);
                if let Some((med, min, runs)) = timing {
                    println!(
                        "\ntiming: median {med:.1} µs, min {min:.1} µs over {runs} cold solves"
                    );
                }
            }
            if let Some(path) = &plot {
                bearing::plot::solve(path, &resp, delta0)?;
                eprintln!("wrote {}", path.display());
            }
            if !resp.converged {
                std::process::exit(2);
            }
            Ok(())
        }
        Command::Sweep {
            target,
            from,
            to,
            step,
            direction,
            model,
            harmonics,
            period,
            json,
            csv,
            progress,
            split,
            plot,
        } => {
            check_plot_path(plot.as_deref())?;
            let passes = if direction == "up_down" { 2 } else { 1 };
            let req = SweepRequest {
                model: Some(model.load()?),
                from_rpm: Some(from),
                to_rpm: Some(to),
                step_rpm: Some(step),
                direction: Some(direction),
                harmonics,
                period,
                ..Default::default()
            };
            if split > 1 {
                let Some(servers) = target.server.clone().filter(|_| !target.local) else {
                    bail!("--split: needs --server URL[,URL…] (the chunks run on servers)");
                };
                let (points, summary, reports) = split_sweep(&servers, &req, split)?;
                let summary_for_plot = summary.clone();
                for r in &reports {
                    eprintln!("{r}");
                }
                if json {
                    for p in &points {
                        println!("{}", serde_json::to_string(p)?);
                    }
                    println!("{}", serde_json::to_string(&SweepSummaryLine { summary })?);
                } else {
                    for p in &points {
                        println!(
                            "{:>9.1} {:>4} {:>5} {:>6}",
                            p.speed_rpm,
                            p.direction,
                            p.converged,
                            p.stable.map_or("-".to_string(), |s| s.to_string())
                        );
                    }
                    print_summary(&summary);
                }
                if let Some(path) = csv {
                    write_sweep_csv(&path, &points)?;
                }
                if let Some(path) = &plot {
                    bearing::plot::sweep(path, &points, &summary_for_plot)?;
                }
                return Ok(());
            }
            let target = target.resolve()?;
            let per_pass = if step > 0.0 && to > from {
                ((to - from) / step + 1e-9).floor() as u64 + 1
            } else {
                0
            };
            let bar = progress_bar(per_pass * passes, progress);
            let mut points = Vec::new();
            let stdout = std::io::stdout();
            let cancel = &INTERRUPTED;
            on_interrupt_cancel();
            if !json {
                println!(
                    "{:>9} {:>4} {:>5} {:>6} {:>8} {:>8} {:>8} {:>8} {:>8}",
                    "rpm", "pass", "conv", "stable", "|X1|", "|Y1|", "|X2|", "|Y2|", "max|mu|"
                );
            }
            let mut on_point = |p: SweepPointJson| {
                bar.inc(1);
                bar.set_message(format!("{:.1} rpm ({})", p.speed_rpm, p.direction));
                // The bar is cleared while a line is written, then redrawn below it.
                bar.suspend(|| {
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
                            } + &if p.period > 1 {
                                format!("  period {} (harmonics of VC/{})", p.period, p.period)
                            } else {
                                String::new()
                            } + &p.attractor.as_ref().map_or(String::new(), |a| {
                                format!(
                                    "  attractor: {}{}",
                                    a.class,
                                    a.lyapunov_per_s
                                        .map_or(String::new(), |l| format!(" (λ1 {l:.3} /s)"))
                                )
                            })
                        );
                    }
                });
                points.push(p);
            };
            let summary = match &target {
                Target::Local => {
                    ops::sweep(&req, &mut on_point, cancel).map_err(anyhow::Error::from)
                }
                Target::Remote(r) => r.sweep(&req, &mut on_point),
            };
            bar.finish_and_clear();
            if cancel.load(std::sync::atomic::Ordering::Relaxed) {
                // Ctrl-C: keep what has arrived.
                if let Some(path) = &csv {
                    write_sweep_csv(path, &points)?;
                }
                eprintln!(
                    "interrupted: {} points kept{}",
                    points.len(),
                    csv.as_ref()
                        .map_or(String::new(), |p| format!(" in {}", p.display()))
                );
                std::process::exit(130);
            }
            let summary = summary?;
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
            if let Some(path) = &plot {
                bearing::plot::sweep(path, &points, &summary)?;
                eprintln!("wrote {}", path.display());
            }
            Ok(())
        }
        Command::Spectrum {
            target,
            rpm,
            model,
            signal,
            sample_rate,
            window,
            json,
            plot,
            csv,
        } => {
            let target = target.resolve()?;
            check_plot_path(plot.as_deref())?;
            let signal = match signal {
                Some(path) => {
                    let cols = read_csv(&path, &["x", "y"])?;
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
            let r: SpectrumResponse = target.call("/v1/spectrum", &req, ops::spectrum)?;
            if let Some(path) = &csv {
                write_spectrum_csv(path, &r)?;
                eprintln!("wrote {} rows to {}", r.frequency_hz.len(), path.display());
            }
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
            if let Some(path) = &plot {
                let title = format!("{} spectrum at {rpm} rpm", r.source);
                bearing::plot::spectrum(path, &r, &title)?;
                eprintln!("wrote {}", path.display());
            }
            Ok(())
        }
        Command::Compare {
            target,
            rpm,
            model,
            json,
            plot,
        } => {
            let target = target.resolve()?;
            check_plot_path(plot.as_deref())?;
            let req = CompareRequest {
                model: Some(model.load()?),
                speed_rpm: Some(rpm),
                ..Default::default()
            };
            let r: CompareResponse = target.call("/v1/compare", &req, ops::compare)?;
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
            if let Some(path) = &plot {
                bearing::plot::compare(path, &r)?;
                eprintln!("wrote {}", path.display());
            }
            Ok(())
        }
        Command::Resonance {
            target,
            model,
            from,
            to,
            step,
            json,
        } => {
            let target = target.resolve()?;
            let req = ResonanceRequest {
                model: Some(model.load()?),
                from_rpm: Some(from),
                to_rpm: Some(to),
                step_rpm: Some(step),
                ..Default::default()
            };
            let r: ResonanceResponse = target.call("/v1/resonance", &req, |q| {
                ops::resonance(q, &AtomicBool::new(false))
            })?;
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
            target,
            rpm,
            model,
            sample_rate,
            duration,
            start,
            csv,
            json,
            plot,
        } => {
            let target = target.resolve()?;
            check_plot_path(plot.as_deref())?;
            let model = model.load()?;
            let delta0 = plot_delta0(plot.as_deref(), &model);
            let req = SimulateRequest {
                model: Some(model),
                speed_rpm: Some(rpm),
                sample_rate_hz: Some(sample_rate),
                duration_s: Some(duration),
                start: Some(start),
                ..Default::default()
            };
            let r: SimulateResponse = target.call("/v1/simulate", &req, ops::simulate)?;
            if let Some(path) = &plot {
                bearing::plot::simulate(path, &r, rpm, delta0)?;
                eprintln!("wrote {}", path.display());
            }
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
            target,
            file,
            clearance,
            rotor_weight,
            fit_clearance,
            json,
        } => {
            let target = target.resolve()?;
            let cols = read_csv(&file, &["load_n", "displacement_m"])?;
            let req = StiffnessFitRequest {
                measurements: LoadPointJson::from_columns(&cols[0], &cols[1]),
                radial_clearance_m: clearance,
                rotor_weight_n: rotor_weight,
                fit_clearance: Some(fit_clearance),
                ..Default::default()
            };
            let r: StiffnessFitResponse =
                target.call("/v1/stiffness/fit", &req, ops::fit_stiffness)?;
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
            target,
            file,
            mass,
            json,
        } => {
            let target = target.resolve()?;
            let cols = read_csv(&file, &["time_s", "displacement_m"])?;
            let req = DampingFitRequest {
                time_s: cols[0].clone(),
                displacement_m: cols[1].clone(),
                mass_kg: Some(mass),
            };
            let r: DampingFitResponse = target.call("/v1/damping/fit", &req, ops::fit_damping)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&r)?);
            } else {
                println!("c = {:.4} N·s/m, 95 % interval [{:.4}, {:.4}] over {} peaks; damped frequency {:.3} Hz, damping ratio {:.5}",
                    r.damping_n_s_per_m, r.ci95[0], r.ci95[1], r.peaks, r.damped_frequency_hz, r.damping_ratio);
            }
            Ok(())
        }
        Command::Completions { shell } => {
            use clap::CommandFactory;
            clap_complete::generate(
                shell,
                &mut Cli::command(),
                "bearing",
                &mut std::io::stdout(),
            );
            Ok(())
        }
        Command::Health { server, timeout_ms } => {
            let timeout = std::time::Duration::from_millis(timeout_ms);
            match server.split_once("://").map(|(scheme, _)| scheme) {
                Some("grpc") => {
                    grpc_health(&server, timeout)?;
                    println!("{server}: serving (grpc.health.v1)");
                    return Ok(());
                }
                Some("http" | "https") => {}
                _ => bail!("--server: unsupported URL {server:?}: use http://HOST:PORT or https://HOST:PORT (REST) or grpc://HOST:PORT (gRPC)"),
            }
            let base = server.trim_end_matches('/');
            let http = reqwest::blocking::Client::builder()
                .timeout(timeout)
                .build()?;
            for path in ["/healthz", "/readyz"] {
                let url = format!("{base}{path}");
                let r = http
                    .get(&url)
                    .send()
                    .with_context(|| format!("GET {url}"))?;
                if !r.status().is_success() {
                    bail!("{url}: HTTP {}", r.status().as_u16());
                }
            }
            println!("{base}: healthy and ready");
            Ok(())
        }
        Command::Frequencies {
            target,
            rpm,
            model,
            json,
        } => {
            // A closed-form result: without a server it runs in-process, as it always has.
            let target = match (&target.server, target.local) {
                (Some(_), false) => target.resolve()?,
                _ => Target::Local,
            };
            let req = FrequenciesRequest {
                model: Some(model.load()?),
                speed_rpm: Some(rpm),
            };
            let f: FrequenciesJson = target.call("/v1/frequencies", &req, |q| {
                service::frequencies(q.model.as_ref(), q.speed_rpm)
            })?;
            if json {
                println!("{}", serde_json::to_string_pretty(&f)?);
            } else {
                print_frequencies(&f);
            }
            Ok(())
        }
    }
}

/// `bearing sweep --split N`: N contiguous chunks of the grid, swept concurrently on the
/// servers (round-robin), merged in speed order. Each chunk after the first starts from a cold
/// solve at its first speed, so every seam is checked: the first point of a chunk is re-solved
/// from the last point of the chunk before it (`initial_guess`); when the two orbits differ
/// (another branch: the cold start landed elsewhere), the two chunks are swept again as one,
/// sequentially, which is what a single run-up would have done. Returns the points, the merged
/// summary and one line per chunk/seam for stderr.
fn split_sweep(
    servers: &str,
    req: &SweepRequest,
    split: usize,
) -> anyhow::Result<(Vec<SweepPointJson>, SweepSummaryJson, Vec<String>)> {
    let remotes: Vec<Remote> = servers
        .split(',')
        .map(|u| Remote::new(u.trim()))
        .collect::<anyhow::Result<_>>()?;
    let (from, to, step) = (
        req.from_rpm.unwrap_or(0.0),
        req.to_rpm.unwrap_or(0.0),
        req.step_rpm.unwrap_or(0.0),
    );
    let dir = req.direction.clone().unwrap_or_else(|| "up".into());
    if dir == "up_down" {
        bail!("--split: use --direction up or down (an up_down pass must run in one piece)");
    }
    if !(step > 0.0 && to > from && from > 0.0) {
        bail!("--split: needs 0 < from < to and step > 0");
    }
    let n = ((to - from) / step + 1e-9).floor() as usize + 1;
    let split = split.min(n.div_ceil(2)).max(1);
    // Chunk k: grid indices [k·n/split, (k+1)·n/split), in the pass's own order.
    let mut ranges: Vec<(usize, usize)> = (0..split)
        .map(|k| (k * n / split, (k + 1) * n / split))
        .collect();
    if dir == "down" {
        ranges.reverse();
    }
    let speed = |i: usize| from + i as f64 * step;
    let chunk_req = |(i0, i1): (usize, usize)| SweepRequest {
        from_rpm: Some(speed(i0)),
        to_rpm: Some(speed(i1 - 1)),
        ..req.clone()
    };
    let run =
        |k: usize, r: &SweepRequest| -> anyhow::Result<(Vec<SweepPointJson>, SweepSummaryJson)> {
            let mut pts = Vec::new();
            let s = remotes[k % remotes.len()].sweep(r, &mut |p| pts.push(p))?;
            Ok((pts, s))
        };
    let results: Vec<anyhow::Result<(Vec<SweepPointJson>, SweepSummaryJson)>> =
        std::thread::scope(|sc| {
            let handles: Vec<_> = ranges
                .iter()
                .enumerate()
                .map(|(k, &rg)| {
                    let r = chunk_req(rg);
                    let run = &run;
                    sc.spawn(move || run(k, &r))
                })
                .collect();
            handles
                .into_iter()
                .map(|h| {
                    h.join()
                        .unwrap_or_else(|_| Err(anyhow::anyhow!("a chunk's thread panicked")))
                })
                .collect()
        });
    let mut chunks: Vec<((usize, usize), Vec<SweepPointJson>, SweepSummaryJson)> = Vec::new();
    for (rg, r) in ranges.iter().zip(results) {
        let (p, s) = r?;
        chunks.push((*rg, p, s));
    }
    let mut reports = Vec::new();
    let mut k = 1;
    while k < chunks.len() {
        let last = chunks[k - 1].1.last().cloned();
        let first = chunks[k].1.first().cloned();
        let joined = match (last, first) {
            (Some(a), Some(b)) if a.converged && b.converged => {
                let warm: SolveResponse = remotes[0].post(
                    "/v1/solve",
                    &SolveRequest {
                        model: req.model.clone(),
                        speed_rpm: Some(b.speed_rpm),
                        harmonics: req.harmonics,
                        initial_guess: Some(a.coefficients.clone()),
                        ..Default::default()
                    },
                )?;
                let dist = warm
                    .coefficients
                    .to_vector()
                    .iter()
                    .zip(b.coefficients.to_vector())
                    .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
                reports.push(format!("seam at {:.1} rpm: continuation from the previous chunk differs from the chunk's cold start by {dist:.2e}", b.speed_rpm));
                warm.converged && dist <= 1e-6
            }
            _ => false,
        };
        if joined {
            k += 1;
            continue;
        }
        // Different branches (or a failed end): sweep the two chunks again as one.
        let rg = match dir.as_str() {
            "down" => (chunks[k].0 .0, chunks[k - 1].0 .1),
            _ => (chunks[k - 1].0 .0, chunks[k].0 .1),
        };
        reports.push(format!(
            "seam at chunk {k}: not on the same branch; re-sweeping {:.1}..{:.1} rpm in one piece",
            speed(rg.0),
            speed(rg.1 - 1)
        ));
        let (p, s) = run(k - 1, &chunk_req(rg))?;
        chunks.splice(k - 1..=k, [(rg, p, s)]);
        k = k.max(2) - 1;
    }
    let mut points = Vec::new();
    let mut summary = SweepSummaryJson::default();
    for (i, (_, p, s)) in chunks.into_iter().enumerate() {
        points.extend(p);
        if i == 0 {
            summary.linear_estimates = s.linear_estimates.clone();
        }
        summary.resonances.extend(s.resonances);
        summary.jumps.extend(s.jumps);
        summary.folds.extend(s.folds);
        summary.continuation_steps += s.continuation_steps;
        summary.failed_points += s.failed_points;
    }
    summary.points = points.len();
    Ok((points, summary, reports))
}

/// The named columns of a CSV file (header row required; bad rows name their line).
fn read_csv(path: &std::path::Path, columns: &[&str]) -> anyhow::Result<Vec<Vec<f64>>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    Ok(bearing::api::csv::read_columns(
        &text,
        columns,
        &path.display().to_string(),
    )?)
}

/// Raised by SIGINT during a sweep: the local engine stops between points, the remote stream is
/// dropped (the server then stops the sweep), and the points that arrived are kept.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

extern "C" fn interrupted(_: libc::c_int) {
    INTERRUPTED.store(true, std::sync::atomic::Ordering::Relaxed);
}

fn on_interrupt_cancel() {
    #[cfg(unix)]
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    unsafe {
        libc::signal(libc::SIGINT, interrupted as *const () as libc::sighandler_t);
    }
}

/// A progress bar on stderr: drawn only on a terminal, or everywhere with `--progress` (in a
/// pipe or a log as plain lines, at most one a second: indicatif's own stderr target hides
/// itself when stderr is not a terminal).
fn progress_bar(total: u64, force: bool) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    let target = if std::io::stderr().is_terminal() {
        indicatif::ProgressDrawTarget::stderr()
    } else if force {
        indicatif::ProgressDrawTarget::term_like(Box::new(LineTerm::default()))
    } else {
        indicatif::ProgressDrawTarget::hidden()
    };
    let bar = indicatif::ProgressBar::with_draw_target(Some(total), target);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{bar:30} {pos}/{len} points  {msg}  elapsed {elapsed}, ETA {eta}",
    ) {
        bar.set_style(style);
    }
    bar
}

/// A "terminal" for the progress bar on a stderr that is not one: a redraw is one plain line,
/// at most one a second (the bar is redrawn around every point written to stdout); cursor
/// moves and clears do nothing.
#[derive(Debug, Default)]
struct LineTerm {
    last: std::sync::Mutex<Option<Instant>>,
}

impl indicatif::TermLike for LineTerm {
    fn width(&self) -> u16 {
        120
    }
    fn move_cursor_up(&self, _: usize) -> std::io::Result<()> {
        Ok(())
    }
    fn move_cursor_down(&self, _: usize) -> std::io::Result<()> {
        Ok(())
    }
    fn move_cursor_right(&self, _: usize) -> std::io::Result<()> {
        Ok(())
    }
    fn move_cursor_left(&self, _: usize) -> std::io::Result<()> {
        Ok(())
    }
    fn write_line(&self, s: &str) -> std::io::Result<()> {
        self.write_str(s)
    }
    fn write_str(&self, s: &str) -> std::io::Result<()> {
        let mut last = self.last.lock().unwrap_or_else(|e| e.into_inner());
        if s.trim().is_empty() || last.is_some_and(|t| t.elapsed().as_secs_f64() < 1.0) {
            return Ok(());
        }
        *last = Some(Instant::now());
        writeln!(std::io::stderr(), "{}", s.trim_end())
    }
    fn clear_line(&self) -> std::io::Result<()> {
        Ok(())
    }
    fn flush(&self) -> std::io::Result<()> {
        std::io::stderr().flush()
    }
}

fn print_summary(s: &SweepSummaryJson) {
    if !s.period_switches.is_empty() {
        println!("\nperiod switches:");
        for p in &s.period_switches {
            println!(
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

fn print_solution(r: &SolveResponse, unit: &str) {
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

fn print_frequencies(f: &FrequenciesJson) {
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

/// A spectrum as CSV: one row per frequency of the spectrum arrays, the amplitudes in the
/// response's units (`delta0` for a line spectrum, `signal` — the signal's own units — for a
/// measured one), and the label of each peak on the row of the frequency nearest to it.
fn write_spectrum_csv(path: &std::path::Path, r: &SpectrumResponse) -> anyhow::Result<()> {
    let mut labels: Vec<Vec<&str>> = vec![Vec::new(); r.frequency_hz.len()];
    for p in &r.peaks {
        let nearest = r
            .frequency_hz
            .iter()
            .enumerate()
            .min_by(|a, b| {
                (a.1 - p.frequency_hz)
                    .abs()
                    .total_cmp(&(b.1 - p.frequency_hz).abs())
            })
            .map(|(i, _)| i);
        if let (Some(label), Some(i)) = (p.label.as_deref(), nearest) {
            if !labels[i].contains(&label) {
                labels[i].push(label);
            }
        }
    }
    let mut w =
        csv::Writer::from_path(path).with_context(|| format!("creating {}", path.display()))?;
    w.write_record([
        "frequency_hz".to_string(),
        format!("amp_x_{}", r.units),
        format!("amp_y_{}", r.units),
        "label".to_string(),
    ])?;
    let value = |v: &[f64], i: usize| v.get(i).map_or(String::new(), f64::to_string);
    for (i, f) in r.frequency_hz.iter().enumerate() {
        w.write_record([
            f.to_string(),
            value(&r.x, i),
            value(&r.y, i),
            labels[i].join(" "),
        ])?;
    }
    w.flush()?;
    Ok(())
}
