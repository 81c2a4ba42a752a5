//! The physics and numerics of the rotor–ball-bearing system (MODEL.md). Pure: no async, no
//! network, no serialisation framework.
//!
//! # Layout
//! - [`model`]: parameters, defaults (the study's 6312 case), validation, the nondimensional form (§4)
//! - [`kinematics`]: characteristic frequencies E1–E5
//! - [`contact`]: Hertzian forces and stiffness with the defect, E7–E11, E19
//! - [`excitation`]: unbalance, inner-race and ball defects, several defects, base frequencies
//!   and line labels, E24–E27
//! - [`label`]: one canonical label per line (`BPFI−1X`, `2BSF−FTF`, `VC/BPFO`), §7, E27
//! - [`compare`]: which lines tell each of several models from the others (§7)
//! - [`hb`]: HB-AFT residual, exact Jacobian and Newton, E12–E16
//! - [`rk`]: Dormand–Prince reference, shooting, monodromy (§6)
//! - [`linefit`]: the RK steady state of a several-base model and its fitted line spectrum
//! - [`torus`]: multi-frequency HB-AFT on a d-torus for those models, E28
//! - [`solve`]: the cold/warm solve strategy, static equilibrium, stability
//! - [`autok`]: accuracy by default: K (and N) raised until the truncation estimate meets
//!   `truncation_tolerance`, for solves and along sweeps (E13–E16, E30)
//! - [`period`]: period-ν orbits and the switch at a period doubling, E30
//! - [`spectrum`]: line and FFT spectra, peak labels, healthy-vs-defective comparison (§7)
//! - [`identify`]: contact stiffness, clearance and damping from measurements, E21–E23 (§9)
//! - [`attractor`]: attractors by time integration: Poincaré section, class, Lyapunov exponent
//!   (Benettin, generic), E31–E32 (§12)
//! - [`quasi_stability`]: the Lyapunov exponent along a multi-base answer, E29
//! - [`torus_sweep`]: run-up/run-down of a multi-base model (jumps, hysteresis, line resonances)
//! - [`bifurcation`]: multistart search for coexisting attractors, bifurcation diagram E33
//! - [`maximise`]: Brent's one-dimensional maximisation (the resonance peaks' refinement)
//! - [`cancel`]: cooperative cancellation of the long loops (a job's deadline)
//! - [`error`]: the one error type

pub mod attractor;
pub mod autok;
pub mod bifurcation;
pub mod cancel;
pub mod compare;
pub mod contact;
pub mod error;
pub mod excitation;
pub mod hb;
pub mod identify;
pub mod kinematics;
pub mod label;
pub mod linefit;
pub mod maximise;
pub mod model;
pub mod period;
pub mod quasi_stability;
pub mod rk;
pub mod solve;
pub mod spectrum;
pub mod sweep;
pub mod torus;
pub mod torus_sweep;

pub use error::{EngineError, Result};
pub use model::{Bearing, Defect, Model, Race, Rotor, SolverOptions};
