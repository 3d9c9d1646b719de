//! Error types of the model: input errors name the offending field, solve errors say why and at
//! which load the solver gave up.

use serde::Serialize;

/// A document that cannot be simulated: `path` names the field (`beam.segments[3].layers[1].thickness`).
#[derive(Debug, Clone, PartialEq, thiserror::Error, Serialize)]
#[error("{path}: {message}")]
pub struct InputError {
    pub path: String,
    pub message: String,
    /// The value is over one of the [`Limits`](crate::limits::Limits) rather than invalid.
    #[serde(skip)]
    pub over_limit: bool,
}

impl InputError {
    pub fn new(path: impl Into<String>, message: impl Into<String>) -> Self {
        Self { path: path.into(), message: message.into(), over_limit: false }
    }

    /// A value over one of the [`Limits`](crate::limits::Limits): `message` names the limit.
    pub fn limit(path: impl Into<String>, message: impl Into<String>) -> Self {
        Self { path: path.into(), message: message.into(), over_limit: true }
    }
}

/// Why the solver found no equilibrium. Always carries the load at which it happened.
#[derive(Debug, Clone, PartialEq, thiserror::Error, Serialize)]
#[error("no equilibrium at stage {stage}, fraction {fraction:.6} of the stage: {reason}")]
pub struct SolveError {
    pub kind: SolveErrorKind,
    /// Index of the actuation stage (0-based) during which the solver gave up.
    pub stage: usize,
    /// Fraction of that stage's ramp reached, in [0, 1].
    pub fraction: f64,
    pub reason: String,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SolveErrorKind {
    /// Newton did not converge even at the smallest allowed increment and no stable state was found.
    NoConvergence,
    /// The time budget (`solver.time_limit_ms`) ran out.
    TimeLimit,
    /// The caller raised the solve's cancellation token (`SolverConfig::cancel`).
    Cancelled,
    /// A value became non-finite (overflowing input).
    NonFinite,
    /// The minimiser ended in a state that is not a stable equilibrium.
    Unstable,
    /// Mesh refinement could not bring the discretisation error estimate below
    /// `solver.refine_tolerance` (e.g. a boundary layer at an extremely soft hinge).
    Unresolved,
}

/// Any failure of a simulation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    Input(#[from] InputError),
    #[error(transparent)]
    Solve(#[from] SolveError),
}
