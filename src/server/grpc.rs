//! gRPC (tonic): the `bearing.v1.BearingDynamics` service, one method per operation, each
//! decoding with [`convert`](super::convert), running [`ops`] and encoding the answer. Errors
//! become `tonic::Status` through the one mapping in [`ServerError`].

use super::error::ServerError;
use super::metrics::Transport;
use super::ops::{self, names};
use super::proto::v1 as pb;
use super::AppState;
use crate::api::attractor::{AttractorRequest, BifurcationRequest};
use crate::api::ops::{
    CompareRequest, DampingFitRequest, ResonanceRequest, SimulateRequest, SpectrumRequest,
    StiffnessFitRequest, SweepRequest,
};
use crate::api::SolveRequest;
use pb::bearing_dynamics_server::{BearingDynamics, BearingDynamicsServer};
use std::time::Duration;
use tonic::metadata::MetadataMap;
use tonic::{Request, Response, Status};

/// The tonic server type of the service.
pub type Server = BearingDynamicsServer<Service>;

/// The service, with the shared state.
#[derive(Debug, Clone)]
pub struct Service {
    state: AppState,
}

/// The tonic server, its message size bounded by the body limit.
pub fn server(state: AppState) -> Server {
    let limit = state.config.body_limit_bytes;
    BearingDynamicsServer::new(Service { state }).max_decoding_message_size(limit)
}

/// The `grpc-timeout` header (gRPC over HTTP/2: at most 8 digits and a unit `H M S m u n`).
pub fn grpc_timeout(md: &MetadataMap) -> Result<Option<Duration>, ServerError> {
    let Some(v) = md.get("grpc-timeout") else {
        return Ok(None);
    };
    let bad = || {
        ServerError::bad_request(
            Some("grpc-timeout".into()),
            "must be 1 to 8 digits followed by one of H, M, S, m, u, n",
        )
    };
    let s = v.to_str().map_err(|_| bad())?;
    if s.len() < 2 || s.len() > 9 {
        return Err(bad());
    }
    let (digits, unit) = s.split_at(s.len() - 1);
    if !digits.bytes().all(|b| b.is_ascii_digit()) {
        return Err(bad());
    }
    let n: u64 = digits.parse().map_err(|_| bad())?;
    let d = match unit {
        "H" => Duration::from_secs(n.saturating_mul(3600)),
        "M" => Duration::from_secs(n.saturating_mul(60)),
        "S" => Duration::from_secs(n),
        "m" => Duration::from_millis(n),
        "u" => Duration::from_micros(n),
        "n" => Duration::from_nanos(n),
        _ => return Err(bad()),
    };
    Ok(Some(d))
}

/// The response stream type of a server-streaming method.
pub type ResponseStream<U> =
    std::pin::Pin<Box<dyn futures_core::Stream<Item = Result<U, Status>> + Send + 'static>>;

/// A streaming job's items as a gRPC response stream: each item converted with `From`, a
/// failure mid-stream ending the call with its status. The client cancelling the call drops
/// the stream, which cancels the job. For a streaming operation (Sweep):
/// `type SweepStream = ResponseStream<pb::SweepEvent>;` and `Ok(Response::new(stream(job)))`.
pub fn stream<T, U>(job: super::pool::JobStream<T>) -> ResponseStream<U>
where
    T: Send + 'static,
    U: From<T> + Send + 'static,
{
    Box::pin(Converted {
        inner: job,
        _to: std::marker::PhantomData,
    })
}

struct Converted<T, U> {
    inner: super::pool::JobStream<T>,
    _to: std::marker::PhantomData<fn() -> U>,
}

impl<T, U: From<T>> futures_core::Stream for Converted<T, U> {
    type Item = Result<U, Status>;

    fn poll_next(
        mut self: std::pin::Pin<&mut Self>,
        cx: &mut std::task::Context<'_>,
    ) -> std::task::Poll<Option<Self::Item>> {
        std::pin::Pin::new(&mut self.inner)
            .poll_next(cx)
            .map(|o| o.map(|r| r.map(U::from).map_err(Status::from)))
    }
}

#[tonic::async_trait]
impl BearingDynamics for Service {
    async fn solve(
        &self,
        request: Request<pb::SolveRequest>,
    ) -> Result<Response<pb::SolveResponse>, Status> {
        let st = &self.state;
        let r = ops::track(st, names::SOLVE, Transport::Grpc, async {
            let timeout = grpc_timeout(request.metadata())?;
            let req = SolveRequest::from(request.into_inner());
            let deadline = ops::deadline(st, req.timeout_ms, timeout)?;
            ops::solve(st, req, deadline).await
        })
        .await?;
        Ok(Response::new(r.into()))
    }

    async fn frequencies(
        &self,
        request: Request<pb::FrequenciesRequest>,
    ) -> Result<Response<pb::CharacteristicFrequencies>, Status> {
        let st = &self.state;
        let r = ops::track(st, names::FREQUENCIES, Transport::Grpc, async {
            ops::frequencies(&request.into_inner().into())
        })
        .await?;
        Ok(Response::new(r.into()))
    }

    type SweepStream = ResponseStream<pb::SweepEvent>;

    async fn sweep(
        &self,
        request: Request<pb::SweepRequest>,
    ) -> Result<Response<Self::SweepStream>, Status> {
        let st = &self.state;
        let job = ops::track(st, names::SWEEP, Transport::Grpc, async {
            let timeout = grpc_timeout(request.metadata())?;
            let req = SweepRequest::from(request.into_inner());
            let deadline = ops::deadline(st, req.timeout_ms, timeout)?;
            ops::sweep(st, req, deadline).await
        })
        .await?;
        Ok(Response::new(stream(job)))
    }

    async fn spectrum(
        &self,
        request: Request<pb::SpectrumRequest>,
    ) -> Result<Response<pb::SpectrumResponse>, Status> {
        let st = &self.state;
        let r = ops::track(st, names::SPECTRUM, Transport::Grpc, async {
            let timeout = grpc_timeout(request.metadata())?;
            let req = SpectrumRequest::from(request.into_inner());
            let deadline = ops::deadline(st, req.timeout_ms, timeout)?;
            ops::spectrum(st, req, deadline).await
        })
        .await?;
        Ok(Response::new(r.into()))
    }

    async fn compare(
        &self,
        request: Request<pb::CompareRequest>,
    ) -> Result<Response<pb::CompareResponse>, Status> {
        let st = &self.state;
        let r = ops::track(st, names::COMPARE, Transport::Grpc, async {
            let timeout = grpc_timeout(request.metadata())?;
            let req = CompareRequest::from(request.into_inner());
            let deadline = ops::deadline(st, req.timeout_ms, timeout)?;
            ops::compare(st, req, deadline).await
        })
        .await?;
        Ok(Response::new(r.into()))
    }

    async fn resonance(
        &self,
        request: Request<pb::ResonanceRequest>,
    ) -> Result<Response<pb::ResonanceResponse>, Status> {
        let st = &self.state;
        let r = ops::track(st, names::RESONANCE, Transport::Grpc, async {
            let timeout = grpc_timeout(request.metadata())?;
            let req = ResonanceRequest::from(request.into_inner());
            let deadline = ops::deadline(st, req.timeout_ms, timeout)?;
            ops::resonance(st, req, deadline).await
        })
        .await?;
        Ok(Response::new(r.into()))
    }

    async fn fit_stiffness(
        &self,
        request: Request<pb::FitStiffnessRequest>,
    ) -> Result<Response<pb::FitStiffnessResponse>, Status> {
        let st = &self.state;
        let r = ops::track(st, names::FIT_STIFFNESS, Transport::Grpc, async {
            let timeout = grpc_timeout(request.metadata())?;
            let req = StiffnessFitRequest::from(request.into_inner());
            let deadline = ops::deadline(st, None, timeout)?;
            ops::fit_stiffness(st, req, deadline).await
        })
        .await?;
        Ok(Response::new(r.into()))
    }

    async fn fit_damping(
        &self,
        request: Request<pb::FitDampingRequest>,
    ) -> Result<Response<pb::FitDampingResponse>, Status> {
        let st = &self.state;
        let r = ops::track(st, names::FIT_DAMPING, Transport::Grpc, async {
            let timeout = grpc_timeout(request.metadata())?;
            let req = DampingFitRequest::from(request.into_inner());
            let deadline = ops::deadline(st, None, timeout)?;
            ops::fit_damping(st, req, deadline).await
        })
        .await?;
        Ok(Response::new(r.into()))
    }

    async fn simulate(
        &self,
        request: Request<pb::SimulateRequest>,
    ) -> Result<Response<pb::SimulateResponse>, Status> {
        let st = &self.state;
        let r = ops::track(st, names::SIMULATE, Transport::Grpc, async {
            let timeout = grpc_timeout(request.metadata())?;
            let req = SimulateRequest::from(request.into_inner());
            let deadline = ops::deadline(st, req.timeout_ms, timeout)?;
            ops::simulate(st, req, deadline).await
        })
        .await?;
        Ok(Response::new(r.into()))
    }

    async fn attractor(
        &self,
        request: Request<pb::AttractorRequest>,
    ) -> Result<Response<pb::AttractorResponse>, Status> {
        let st = &self.state;
        let r = ops::track(st, names::ATTRACTOR, Transport::Grpc, async {
            let timeout = grpc_timeout(request.metadata())?;
            let req = AttractorRequest::from(request.into_inner());
            let deadline = ops::deadline(st, req.timeout_ms, timeout)?;
            ops::attractor(st, req, deadline).await
        })
        .await?;
        Ok(Response::new(r.into()))
    }

    type BifurcationStream = ResponseStream<pb::BifurcationEvent>;

    async fn bifurcation(
        &self,
        request: Request<pb::BifurcationRequest>,
    ) -> Result<Response<Self::BifurcationStream>, Status> {
        let st = &self.state;
        let job = ops::track(st, names::BIFURCATION, Transport::Grpc, async {
            let timeout = grpc_timeout(request.metadata())?;
            let req = BifurcationRequest::from(request.into_inner());
            let deadline = ops::deadline(st, req.timeout_ms, timeout)?;
            ops::bifurcation(st, req, deadline).await
        })
        .await?;
        Ok(Response::new(stream(job)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn md(v: &str) -> MetadataMap {
        let mut m = MetadataMap::new();
        m.insert("grpc-timeout", v.parse().unwrap());
        m
    }

    /// A stand-in conversion for the stream test (a speed with the default model).
    impl From<f64> for pb::FrequenciesRequest {
        fn from(speed_rpm: f64) -> Self {
            pb::FrequenciesRequest {
                model: None,
                speed_rpm: Some(speed_rpm),
            }
        }
    }

    #[tokio::test]
    async fn a_job_stream_becomes_a_grpc_stream() {
        use crate::server::pool::{Deadline, Pool};
        let g = || prometheus::IntGauge::new("g", "g").unwrap();
        let pool = Pool::new(1, 0, g(), g()).unwrap();
        let job = pool
            .stream(Deadline::after(Duration::from_secs(5)), 2, |_, out| {
                out.send(4055.0);
                Err(ServerError::DeadlineExceeded(5))
            })
            .unwrap();
        let mut s = stream::<f64, pb::FrequenciesRequest>(job);
        async fn next<U>(s: &mut ResponseStream<U>) -> Option<Result<U, Status>> {
            std::future::poll_fn(|cx| s.as_mut().poll_next(cx)).await
        }
        assert_eq!(next(&mut s).await.unwrap().unwrap().speed_rpm, Some(4055.0));
        let e = next(&mut s).await.unwrap().unwrap_err();
        assert_eq!(e.code(), tonic::Code::DeadlineExceeded);
        assert!(next(&mut s).await.is_none());
    }

    #[test]
    fn grpc_timeout_units() {
        assert_eq!(grpc_timeout(&MetadataMap::new()), Ok(None));
        assert_eq!(
            grpc_timeout(&md("250m")),
            Ok(Some(Duration::from_millis(250)))
        );
        assert_eq!(grpc_timeout(&md("2S")), Ok(Some(Duration::from_secs(2))));
        assert_eq!(grpc_timeout(&md("1H")), Ok(Some(Duration::from_secs(3600))));
        assert_eq!(
            grpc_timeout(&md("99999u")),
            Ok(Some(Duration::from_micros(99_999)))
        );
        for bad in ["", "m", "123456789m", "12x", "-1m", "1.5S"] {
            assert!(grpc_timeout(&md(bad)).is_err(), "{bad:?}");
        }
    }
}
