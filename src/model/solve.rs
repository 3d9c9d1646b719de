//! The equilibrium path: public face of the solver.
//!
//! `solve` ramps the scene's stages, solving each increment, and returns the final configuration
//! with events, per-step records and diagnostics.

use crate::model::beam::Beam;
use crate::model::config::SolverConfig;
use crate::model::error::SolveError;
use crate::model::scene::Scene;
pub use crate::model::solution::{Diagnostics, Event, EventKind, Solution, StepRecord, Tip};

/// Equilibrium path of `beam` under `scene`. Never panics on validated input; failures are typed
/// errors that say why and at which load.
pub fn solve(beam: &Beam, scene: &Scene, config: &SolverConfig) -> Result<Solution, SolveError> {
    crate::model::continuation::follow(beam, scene, config)
}
