//! The engine's one error type.
//!
//! Invalid input names the offending field (in the API's dotted JSON path form, e.g.
//! `model.bearing.balls`) and the limit it broke. Non-convergence is *not* an error: it is a
//! result with `converged: false`, its residual and its iteration count (see [`crate::engine::hb`]).

use thiserror::Error;

/// Everything the engine can refuse or fail with.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum EngineError {
    /// A request value is outside its documented domain.
    #[error("{field}: {message}")]
    InvalidInput {
        /// Dotted path of the field, as in the API's JSON (`model.rotor.mass_kg`).
        field: String,
        /// What is wrong, with the limit (`must be in 3..=64, got 2`).
        message: String,
    },
    /// The caller's cancellation flag was raised (a sweep stopped between points).
    #[error("cancelled")]
    Cancelled,
    /// A numerical failure that is not a plain non-convergence, e.g. a time integration that
    /// left every bound (the state grew without limit).
    #[error("numerical failure: {0}")]
    Numerical(String),
}

impl EngineError {
    /// Shorthand for [`EngineError::InvalidInput`].
    pub fn invalid(field: impl Into<String>, message: impl Into<String>) -> Self {
        EngineError::InvalidInput {
            field: field.into(),
            message: message.into(),
        }
    }

    /// The field an invalid-input error names, if any.
    pub fn field(&self) -> Option<&str> {
        match self {
            EngineError::InvalidInput { field, .. } => Some(field),
            _ => None,
        }
    }
}

/// Result alias used throughout the engine.
pub type Result<T> = std::result::Result<T, EngineError>;
