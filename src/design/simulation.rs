//! Running one design: a complete simulation document goes to the model, and what the design layer
//! needs comes back — objective values in the problem's order, the tip and the deformed shape.
//!
//! The model's public result (`model::SimulationResult`) is mapped field by field; the names are
//! those of documents.md ("Simulation result").

use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::cancel::CancelToken;
use crate::limits::Limits;
use crate::model;
use crate::model::document::PreparedSimulation;
use crate::model::objectives::ObjectiveKind;

/// Names of the objective kinds, as they appear in documents and results.
pub const OBJECTIVE_KINDS: [&str; 3] =
    [ObjectiveKind::Shape.name(), ObjectiveKind::Cost.name(), ObjectiveKind::Work.name()];

/// The tip of the deformed beam.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Tip {
    pub x: f64,
    pub z: f64,
    pub angle_deg: f64,
}

/// What the design layer keeps of one simulation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimulatedDesign {
    pub tip: Tip,
    pub shape: Vec<[f64; 2]>,
    /// Values of every objective the model computed, by kind (`shape`, `cost`, `work`).
    pub objectives: std::collections::BTreeMap<String, Option<f64>>,
}

/// Why a design could not be simulated.
#[derive(Debug, Clone, PartialEq)]
pub enum SimulationFailure {
    /// The document is invalid: `path` names the model's field (`beam.segments[3].length`).
    Input { path: String, message: String },
    /// A value is over one of the [`Limits`]: `path` names the model's field.
    Limit { path: String, message: String },
    /// The solver found no equilibrium (or the result was unusable).
    Solve(String),
}

impl std::fmt::Display for SimulationFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Input { path, message } | Self::Limit { path, message } => {
                write!(f, "{path}: {message}")
            }
            Self::Solve(reason) => f.write_str(reason),
        }
    }
}

/// A function from a complete simulation document to its simulated design; the model's
/// [`simulate_with_model`] in production, something cheap and analytic in unit tests.
/// The token stops a solve early (its result is then discarded).
pub type Simulator = fn(&Value, &CancelToken) -> Result<SimulatedDesign, SimulationFailure>;

/// Checks a complete simulation document under limits without solving it; the model's
/// [`validate_with_model`] in production.
pub type Validator = fn(&Value, &Limits) -> Result<(), SimulationFailure>;

fn input_failure(input: model::InputError) -> SimulationFailure {
    if input.over_limit {
        SimulationFailure::Limit { path: input.path, message: input.message }
    } else {
        SimulationFailure::Input { path: input.path, message: input.message }
    }
}

/// Validates with the real model (no solve).
pub fn validate_with_model(document: &Value, limits: &Limits) -> Result<(), SimulationFailure> {
    model::document::Simulation::from_json_with(document, limits).map(|_| ()).map_err(input_failure)
}

/// Simulates with the real model.
pub fn simulate_with_model(
    document: &Value,
    cancel: &CancelToken,
) -> Result<SimulatedDesign, SimulationFailure> {
    model::simulate_json_cancellable(document, &Limits::default(), cancel)
        .map(design_of)
        .map_err(failure_of)
}

/// Simulates with the real model and analyses the document's `uncertainty` block: the nominal
/// design and the analysis (`model::uncertainty`).
pub fn analyse_with_model(
    document: &Value,
    cancel: &CancelToken,
) -> Result<(SimulatedDesign, model::uncertainty::Analysis), SimulationFailure> {
    model::uncertainty::analyse_json(document, &Limits::default(), cancel)
        .map(|(result, analysis)| (design_of(result), analysis))
        .map_err(failure_of)
}

/// Simulates a document prepared once for the problem (`model::document::PreparedSimulation`)
/// with the numbers `values` written at its pointers: the same as [`simulate_with_model`] on the
/// JSON document with those numbers, without the JSON round trip.
pub fn simulate_prepared(
    prepared: &PreparedSimulation,
    values: &[f64],
    cancel: &CancelToken,
) -> Result<SimulatedDesign, SimulationFailure> {
    prepared.simulate(values, &Limits::default(), cancel).map(design_of).map_err(failure_of)
}

fn failure_of(error: model::Error) -> SimulationFailure {
    match error {
        model::Error::Input(input) => input_failure(input),
        model::Error::Solve(solve) => SimulationFailure::Solve(solve.to_string()),
    }
}

/// What the design layer keeps of a model result.
fn design_of(result: model::SimulationResult) -> SimulatedDesign {
    let objectives = ObjectiveKind::ALL
        .into_iter()
        .filter_map(|kind| result.objectives.get(kind).map(|v| (kind.name().to_string(), Some(v))))
        .collect();
    let tip = Tip { x: result.tip.x, z: result.tip.z, angle_deg: result.tip.angle_deg };
    SimulatedDesign { tip, shape: result.shape, objectives }
}

impl SimulatedDesign {
    /// The values of `kinds`, in that order; an objective the model did not compute is an error.
    pub fn objective_values(&self, kinds: &[String]) -> Result<Vec<f64>, String> {
        kinds
            .iter()
            .map(|kind| match self.objectives.get(kind) {
                Some(Some(v)) if v.is_finite() => Ok(*v),
                Some(Some(v)) => Err(format!("objective {kind} is not finite ({v})")),
                _ => Err(format!("the simulation did not compute objective {kind}")),
            })
            .collect()
    }
}
