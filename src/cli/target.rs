//! Where the work runs ([`Target`]): in-process through the service layer, or on a
//! `bearing-server` ([`Remote`]) over REST ([`Rest`]) or gRPC ([`Grpc`]), with the server's
//! errors as one line and the `health` check over gRPC.

use super::args::TargetArgs;
use super::progress::INTERRUPTED;
use crate::api::attractor::*;
use crate::api::ops::*;
use crate::api::{FrequenciesJson, SolveRequest, SolveResponse};
use crate::server::convert::FrequenciesRequest;
use crate::server::proto::v1 as pb;
use anyhow::{bail, Context};

pub(crate) enum Target {
    Local,
    Remote(Remote),
}

impl Target {
    /// One operation: in-process through the service layer, or sent to the server (POSTed
    /// to `path` over REST, the matching RPC over gRPC).
    pub(crate) fn call<Q: Rpc<R>, R: serde::de::DeserializeOwned>(
        &self,
        path: &str,
        req: &Q,
        local: impl FnOnce(&Q) -> crate::engine::Result<R>,
    ) -> anyhow::Result<R> {
        match self {
            Target::Local => Ok(local(req)?),
            Target::Remote(r) => r.post(path, req),
        }
    }
}

impl TargetArgs {
    pub(crate) fn resolve(&self) -> anyhow::Result<Target> {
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
pub(crate) enum Remote {
    Rest(Rest),
    // Boxed: the runtime makes it large.
    Grpc(Box<Grpc>),
}

impl Remote {
    pub(crate) fn new(url: &str) -> anyhow::Result<Remote> {
        match url.split_once("://").map(|(scheme, _)| scheme) {
            Some("http" | "https") => Ok(Remote::Rest(Rest::new(url)?)),
            Some("grpc") => Ok(Remote::Grpc(Box::new(Grpc::new(url)?))),
            _ => bail!(
                "--server: unsupported URL {url:?}: use http://HOST:PORT or https://HOST:PORT (REST) or grpc://HOST:PORT (gRPC)"
            ),
        }
    }

    /// One unary operation: POSTed to `path` (REST) or the matching RPC (gRPC).
    pub(crate) fn post<Q: Rpc<R>, R: serde::de::DeserializeOwned>(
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
    pub(crate) fn sweep(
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

impl Remote {
    /// A bifurcation diagram, each speed to `on_point` as it arrives; the summary at the end.
    pub(crate) fn bifurcation(
        &self,
        req: &BifurcationRequest,
        on_point: &mut dyn FnMut(BifurcationPointJson),
    ) -> anyhow::Result<BifurcationSummaryJson> {
        match self {
            Remote::Rest(r) => r.bifurcation(req, on_point),
            Remote::Grpc(g) => g.bifurcation(req, on_point),
        }
    }
}

impl Rest {
    /// Streams `/v1/bifurcation`: each NDJSON point line to `on_point` as it arrives.
    fn bifurcation(
        &self,
        req: &BifurcationRequest,
        on_point: &mut dyn FnMut(BifurcationPointJson),
    ) -> anyhow::Result<BifurcationSummaryJson> {
        let resp = self.send("/v1/bifurcation", req)?;
        read_ndjson(resp, ("bifurcation", "speeds"), on_point)
    }
}

/// Reads an NDJSON stream of the server's (API.md "Streams"): each point line to `on_point` as
/// it arrives, an `{"error": …}` line as the error it carries, the `{"summary": …}` line as the
/// answer. `what` names the stream and its items in the messages (`("sweep", "points")`).
fn read_ndjson<P, S>(
    resp: reqwest::blocking::Response,
    (what, items): (&str, &str),
    on_point: &mut dyn FnMut(P),
) -> anyhow::Result<S>
where
    P: serde::de::DeserializeOwned,
    S: serde::de::DeserializeOwned,
{
    use std::io::BufRead;
    let mut n = 0usize;
    for line in std::io::BufReader::new(resp).lines() {
        if INTERRUPTED.load(std::sync::atomic::Ordering::Relaxed) {
            bail!("interrupted");
        }
        let line = line.with_context(|| format!("reading the {what} stream"))?;
        if line.trim().is_empty() {
            continue;
        }
        let mut v: serde_json::Value =
            serde_json::from_str(&line).with_context(|| format!("a {what} line is not JSON"))?;
        if let Some(summary) = v.get_mut("summary") {
            return serde_json::from_value(summary.take())
                .with_context(|| format!("decoding the {what} summary"));
        }
        if v.get("error").is_some() {
            bail!(
                "the {what} stopped after {n} {items}: {}",
                server_error(200, &line)
            );
        }
        on_point(serde_json::from_value(v).with_context(|| format!("decoding a {what} point"))?);
        n += 1;
    }
    bail!("the {what} stream ended before its summary ({n} {items} received)")
}

/// One event of a server stream: a point, or the summary that ends it.
enum StreamEvent<P, S> {
    Point(P),
    Summary(S),
}

/// Reads a gRPC server stream like [`read_ndjson`]: each point to `on_point`, the summary as the
/// answer; `event` maps a message to its point or summary (`None`: a message with neither).
/// Checks for Ctrl-C every 100 ms while it waits.
async fn read_grpc_stream<E, P, S>(
    mut stream: tonic::Streaming<E>,
    (what, items): (&str, &str),
    on_point: &mut dyn FnMut(P),
    event: impl Fn(E) -> Option<StreamEvent<P, S>>,
) -> anyhow::Result<S> {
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
            Err(s) => bail!("the {what} stopped after {n} {items}: {}", grpc_error(&s)),
            Ok(None) => bail!("the {what} stream ended before its summary ({n} {items} received)"),
            Ok(Some(ev)) => match event(ev) {
                Some(StreamEvent::Point(p)) => {
                    on_point(p);
                    n += 1;
                }
                Some(StreamEvent::Summary(s)) => return Ok(s),
                None => bail!("a {what} event with neither a point nor a summary"),
            },
        }
    }
}
impl Grpc {
    /// The `Bifurcation` server stream, like [`Grpc::sweep`].
    fn bifurcation(
        &self,
        req: &BifurcationRequest,
        on_point: &mut dyn FnMut(BifurcationPointJson),
    ) -> anyhow::Result<BifurcationSummaryJson> {
        use crate::server::convert::BifurcationLine;
        let mut client = self.client.clone();
        self.rt.block_on(async {
            let stream = client
                .bifurcation(pb::BifurcationRequest::from(req.clone()))
                .await
                .map_err(|s| anyhow::anyhow!(grpc_error(&s)))?
                .into_inner();
            read_grpc_stream(stream, ("bifurcation", "speeds"), on_point, |ev| {
                match ev.event.map(BifurcationLine::from)? {
                    BifurcationLine::Point(p) => Some(StreamEvent::Point(*p)),
                    BifurcationLine::Summary(s) => Some(StreamEvent::Summary(s.summary)),
                }
            })
            .await
        })
    }
}

/// A REST client: JSON in, JSON out, server errors as one line.
pub(crate) struct Rest {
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
        let resp = self.send("/v1/sweep", req)?;
        read_ndjson(resp, ("sweep", "points"), on_point)
    }
}

pub(crate) type GrpcClient =
    pb::bearing_dynamics_client::BearingDynamicsClient<tonic::transport::Channel>;

/// The largest gRPC reply the CLI accepts [bytes]. tonic's default of 4 MiB is below a long
/// simulate reply (the server allows 400 000 samples, about 9.6 MB), so raise it well above.
const GRPC_MAX_MESSAGE_BYTES: usize = 64 << 20;

/// A gRPC client (`grpc://HOST:PORT`, plaintext HTTP/2) on a small tokio runtime of its own,
/// so the CLI stays synchronous. One worker thread drives the connection; the calls block on
/// it (`sweep --split` calls one client from several threads, which a current-thread runtime
/// would serialise).
pub(crate) struct Grpc {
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
        use crate::server::convert::SweepLine;
        let mut client = self.client.clone();
        self.rt.block_on(async {
            let stream = client
                .sweep(pb::SweepRequest::from(req.clone()))
                .await
                .map_err(|s| anyhow::anyhow!(grpc_error(&s)))?
                .into_inner();
            read_grpc_stream(stream, ("sweep", "points"), on_point, |ev| {
                match ev.event.map(SweepLine::from)? {
                    SweepLine::Point(p) => Some(StreamEvent::Point(p)),
                    SweepLine::Summary(s) => Some(StreamEvent::Summary(s.summary)),
                }
            })
            .await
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
pub(crate) trait Rpc<R>: serde::Serialize + Clone {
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
    AttractorRequest => pb::AttractorRequest, attractor -> AttractorResponse;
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
pub(crate) fn grpc_health(url: &str, timeout: std::time::Duration) -> anyhow::Result<()> {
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
