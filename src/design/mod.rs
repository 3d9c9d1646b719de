//! The bridge between documents and the optimiser: problem and sweep documents become
//! [`crate::optim::Problem`]s and grids over model simulations; SVG rendering of shapes and fronts.
//!
//! A design is a base simulation document with numbers replaced at JSON pointers
//! ([`variables`], [`pointer`]); [`simulation`] runs it through the model; [`problem`] and
//! [`sweep`] validate their documents once, with errors that name the field.

pub mod accuracy_study;
pub mod algorithm;
pub mod choose;
pub mod csv;
mod documents;
pub mod error;
pub mod figures;
pub mod objectives;
pub mod pointer;
pub mod polish;
pub mod problem;
pub mod run;
pub mod sensitivities;
pub mod simulation;
pub mod svg;
pub mod sweep;
pub mod uncertainty;
pub mod variables;
pub mod verify;

pub use error::Error;
pub use problem::{tip_from_outputs, tip_outputs, DesignProblem, DesignReport};
pub use simulation::{SimulatedDesign, SimulationFailure, Tip};
pub use sweep::{Sweep, SweepDesign, SweepProgress, SweepResult};
