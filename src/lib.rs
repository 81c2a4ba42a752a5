//! Nonlinear dynamics of a rotor on a deep-groove ball bearing (MODEL.md): harmonic balance
//! with alternating frequency/time, a Runge–Kutta reference, characteristic frequencies.
//!
//! # Layout
//! - [`engine`]: the physics and numerics, pure (no async, no I/O, no serialisation)
//! - [`api`]: the JSON wire types of API.md and their conversions
//! - [`service`]: one function per operation, shared by the CLI and the transports
//! - [`cli`]: the command-line client (`bearing`): arguments, the REST/gRPC/in-process target,
//!   tables, CSV, one file per subcommand group
//! - [`server`]: the gRPC + REST server (`bearing-server`): transports, pool, cache, metrics

pub mod api;
pub mod cli;
pub mod engine;
pub mod plot;
pub mod server;
pub mod service;
