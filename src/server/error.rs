//! The server's one error type: the engine's errors plus the transport's own refusals, mapped
//! once to an HTTP status ([`ServerError::http_status`]) and once to a gRPC code
//! ([`ServerError::grpc_code`]), each by an exhaustive `match`.
//!
//! REST bodies are `{"error": {"code": "invalid_argument", "message": "...", "field": "..."}}`;
//! gRPC statuses carry `"field: message"` and, when a field is known, an `x-error-field`
//! metadata entry.

use crate::engine::EngineError;
use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use serde::Serialize;

/// Seconds a shed client is asked to wait (`Retry-After`).
pub const RETRY_AFTER_SECS: u64 = 1;

/// Everything a request can fail with.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ServerError {
    /// The engine refused or failed (invalid input names its field).
    #[error(transparent)]
    Engine(#[from] EngineError),
    /// A request the transport could not decode: malformed JSON, a bad query, a bad proto
    /// value. `field` is the dotted path when the decoder names one.
    #[error("{}", with_field(field.as_deref(), message))]
    BadRequest {
        /// Dotted path of the offending field, if known.
        field: Option<String>,
        /// What is wrong.
        message: String,
    },
    /// A body that is not `application/json`.
    #[error("{0}")]
    UnsupportedMediaType(String),
    /// A body over `--body-limit-bytes`.
    #[error("request body is larger than the limit of {limit} bytes")]
    PayloadTooLarge {
        /// The limit [bytes].
        limit: usize,
    },
    /// No such route.
    #[error("no route for {0}")]
    NotFound(String),
    /// The route exists but not with this method.
    #[error("method {0} is not allowed here")]
    MethodNotAllowed(String),
    /// The solve queue is full (load shedding): retry after [`RETRY_AFTER_SECS`].
    #[error("the server is busy: {workers} solves running and {queued} queued; retry later")]
    Overloaded {
        /// Pool size.
        workers: usize,
        /// Queue depth.
        queued: usize,
    },
    /// The request's deadline passed before its answer was ready.
    #[error("deadline of {0} ms exceeded")]
    DeadlineExceeded(u64),
    /// The server began shutting down; a stream in flight ends with this after its current
    /// item (retry on another instance).
    #[error("the server is shutting down; retry elsewhere or later")]
    ShuttingDown,
    /// A server bug (a panicked worker); never caused by what a client sends.
    #[error("internal error: {0}")]
    Internal(String),
}

fn with_field(field: Option<&str>, message: &str) -> String {
    match field {
        Some(f) => format!("{f}: {message}"),
        None => message.to_string(),
    }
}

impl ServerError {
    /// A [`ServerError::BadRequest`].
    pub fn bad_request(field: Option<String>, message: impl Into<String>) -> Self {
        ServerError::BadRequest {
            field,
            message: message.into(),
        }
    }

    /// The stable snake_case code of the JSON error body (the gRPC code's name where one fits).
    pub fn code(&self) -> &'static str {
        match self {
            ServerError::Engine(EngineError::InvalidInput { .. }) => "invalid_argument",
            ServerError::Engine(EngineError::Cancelled) => "cancelled",
            ServerError::Engine(EngineError::Numerical(_)) => "numerical_failure",
            ServerError::BadRequest { .. } => "invalid_argument",
            ServerError::UnsupportedMediaType(_) => "unsupported_media_type",
            ServerError::PayloadTooLarge { .. } => "payload_too_large",
            ServerError::NotFound(_) => "not_found",
            ServerError::MethodNotAllowed(_) => "method_not_allowed",
            ServerError::Overloaded { .. } => "resource_exhausted",
            ServerError::DeadlineExceeded(_) => "deadline_exceeded",
            ServerError::ShuttingDown => "unavailable",
            ServerError::Internal(_) => "internal",
        }
    }

    /// The HTTP status (the one place it is decided).
    pub fn http_status(&self) -> StatusCode {
        match self {
            ServerError::Engine(EngineError::InvalidInput { .. }) => StatusCode::BAD_REQUEST,
            // Only raised when the client went away or its deadline passed; nobody reads it.
            ServerError::Engine(EngineError::Cancelled) => {
                StatusCode::from_u16(499).unwrap_or(StatusCode::BAD_REQUEST)
            }
            // A valid request whose model defeats the integrator (the state grew without
            // bound): the request, not the server, is the cause.
            ServerError::Engine(EngineError::Numerical(_)) => StatusCode::UNPROCESSABLE_ENTITY,
            ServerError::BadRequest { .. } => StatusCode::BAD_REQUEST,
            ServerError::UnsupportedMediaType(_) => StatusCode::UNSUPPORTED_MEDIA_TYPE,
            ServerError::PayloadTooLarge { .. } => StatusCode::PAYLOAD_TOO_LARGE,
            ServerError::NotFound(_) => StatusCode::NOT_FOUND,
            ServerError::MethodNotAllowed(_) => StatusCode::METHOD_NOT_ALLOWED,
            ServerError::Overloaded { .. } => StatusCode::SERVICE_UNAVAILABLE,
            ServerError::DeadlineExceeded(_) => StatusCode::GATEWAY_TIMEOUT,
            ServerError::ShuttingDown => StatusCode::SERVICE_UNAVAILABLE,
            ServerError::Internal(_) => StatusCode::INTERNAL_SERVER_ERROR,
        }
    }

    /// The gRPC status code (the one place it is decided).
    pub fn grpc_code(&self) -> tonic::Code {
        match self {
            ServerError::Engine(EngineError::InvalidInput { .. }) => tonic::Code::InvalidArgument,
            ServerError::Engine(EngineError::Cancelled) => tonic::Code::Cancelled,
            ServerError::Engine(EngineError::Numerical(_)) => tonic::Code::FailedPrecondition,
            ServerError::BadRequest { .. } => tonic::Code::InvalidArgument,
            ServerError::UnsupportedMediaType(_) => tonic::Code::InvalidArgument,
            ServerError::PayloadTooLarge { .. } => tonic::Code::ResourceExhausted,
            ServerError::NotFound(_) => tonic::Code::NotFound,
            ServerError::MethodNotAllowed(_) => tonic::Code::Unimplemented,
            ServerError::Overloaded { .. } => tonic::Code::ResourceExhausted,
            ServerError::DeadlineExceeded(_) => tonic::Code::DeadlineExceeded,
            ServerError::ShuttingDown => tonic::Code::Unavailable,
            ServerError::Internal(_) => tonic::Code::Internal,
        }
    }

    /// The offending field's dotted path, when known.
    pub fn field(&self) -> Option<&str> {
        match self {
            ServerError::Engine(e) => e.field(),
            ServerError::BadRequest { field, .. } => field.as_deref(),
            _ => None,
        }
    }

    /// The message without the field prefix (the JSON body has the field separately).
    pub fn message(&self) -> String {
        match self {
            ServerError::Engine(EngineError::InvalidInput { message, .. }) => message.clone(),
            ServerError::BadRequest { message, .. } => message.clone(),
            other => other.to_string(),
        }
    }

    /// The JSON error body.
    pub fn body(&self) -> ErrorBody {
        ErrorBody {
            error: ErrorDetail {
                code: self.code().to_string(),
                message: self.message(),
                field: self.field().map(str::to_string),
            },
        }
    }
}

/// `{"error": {...}}`: the body of every REST error.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize, utoipa::ToSchema)]
pub struct ErrorBody {
    /// The error.
    pub error: ErrorDetail,
}

/// One error.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize, utoipa::ToSchema)]
pub struct ErrorDetail {
    /// `invalid_argument`, `unsupported_media_type`, `payload_too_large`, `not_found`,
    /// `method_not_allowed`, `resource_exhausted`, `deadline_exceeded`, `cancelled`,
    /// `numerical_failure`, `unavailable` (shutting down) or `internal`.
    pub code: String,
    /// What is wrong, with the limit broken.
    pub message: String,
    /// Dotted path of the offending field (`model.bearing.balls`), when there is one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
}

impl IntoResponse for ServerError {
    fn into_response(self) -> Response {
        let status = self.http_status();
        let mut res = (status, axum::Json(self.body())).into_response();
        if let ServerError::Overloaded { .. } = self {
            res.headers_mut()
                .insert(header::RETRY_AFTER, HeaderValue::from(RETRY_AFTER_SECS));
        }
        res
    }
}

impl From<ServerError> for tonic::Status {
    fn from(e: ServerError) -> Self {
        let mut status = tonic::Status::new(e.grpc_code(), e.to_string());
        if let Some(f) = e.field().and_then(|f| f.parse().ok()) {
            status.metadata_mut().insert("x-error-field", f);
        }
        if let ServerError::Overloaded { .. } = e {
            status
                .metadata_mut()
                .insert("retry-after", RETRY_AFTER_SECS.into());
        }
        status
    }
}
