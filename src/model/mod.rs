//! The beam model: documents and validation at the edge, then a pure solver over validated types.
//!
//! Flow: [`document`] parses and validates a simulation document (errors name the field) into a
//! [`beam::Beam`], a [`scene::Scene`] and a [`config::SolverConfig`]; [`solve::solve`] computes the
//! equilibrium path; [`objectives`] evaluates the shape, cost and work objectives on the solution;
//! [`simulate`] glues the three into the result document.

pub mod accuracy;
pub mod banded;
pub mod beam;
pub(crate) mod checks;
pub mod config;
mod continuation;
pub mod document;
pub mod effects;
pub mod electrostriction;
pub mod error;
pub mod fem;
pub mod objectives;
pub mod reference;
pub mod scene;
pub mod sensitivity;
pub mod simulate;
pub mod solution;
pub mod solve;
pub mod stability;
pub mod strict;
pub mod trig;
pub mod uncertainty;

pub use crate::limits::Limits;
pub use error::{Error, InputError, SolveError};
pub use simulate::{
    simulate, simulate_json, simulate_json_cancellable, simulate_json_with, simulate_with,
    SimulationResult,
};
