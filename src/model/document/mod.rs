//! The simulation document (docs/documents.md): serde types, and validation into model types with
//! errors that name the field.
//!
//! Two passes, both reporting an [`InputError`] whose `path` is the field
//! (`beam.segments[3].layers[1].thickness`): [`from_value`] deserialises with
//! `serde_path_to_error` (unknown fields, wrong types, missing fields), then
//! [`Simulation::from_document`] checks the values and resolves materials into a [`Beam`], a
//! [`Scene`], a [`SolverConfig`], the objectives and the output settings. Angles are degrees in
//! documents (`_deg`) and radians in the model types.
//!
//! One file per part of the document: `beam` (beam, materials, segments, layers), `scene`
//! (field, loads, stages), `solver` (solver settings and output) and `objectives` (the
//! objectives array); the value checks they share are in `model::checks`.

use serde::de::DeserializeOwned;
use serde::Deserialize;

use crate::limits::Limits;
use crate::model::beam::Beam;
use crate::model::config::SolverConfig;
use crate::model::error::InputError;
use crate::model::objectives::{Objective, ObjectiveSpec};
use crate::model::scene::Scene;
use crate::model::strict::Strict;
use crate::model::uncertainty::{Uncertainty, UncertaintyDocument};

mod beam;
mod objectives;
mod prepared;
mod scene;
mod solver;
#[cfg(test)]
mod tests;

pub use beam::{
    BeamDocument, ElectrostrictionDocument, LawName, LayerDocument, MagnetizationDocument,
    MaterialDocument, SegmentDocument,
};
pub use prepared::PreparedSimulation;
pub use scene::{MagneticFieldDocument, SceneDocument, StageDocument};
pub use solver::{OutputDocument, SolverDocument};

use crate::model::checks::parse_error;
use objectives::validate_objectives;

/// Default number of intervals of the output shape (`output.points`).
pub const DEFAULT_OUTPUT_POINTS: usize = 100;

/// Shortest non-zero segment, relative to the beam's length: below it the element stiffness
/// EI/h overflows the scale of the others and no factorisation resolves the spectrum (a segment
/// of 1e-20·L already fails to converge; 1e-16·L still solves).
pub const MIN_SEGMENT_FRACTION: f64 = 1e-12;

/// A validated simulation document, ready to solve.
#[derive(Debug, Clone, PartialEq)]
pub struct Simulation {
    pub beam: Beam,
    pub scene: Scene,
    pub solver: SolverConfig,
    /// In document order; at most one of each kind.
    pub objectives: Vec<Objective>,
    pub output: OutputSpec,
    /// The `uncertainty` block, validated against the JSON document (`None` from a typed
    /// document, whose solves are the draws).
    pub uncertainty: Option<Uncertainty>,
}

/// What the result document contains besides the tip.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OutputSpec {
    /// The shape is sampled at `points + 1` arc lengths s = k L / points.
    pub points: usize,
    /// Include one record per converged increment.
    pub every_step: bool,
}

impl Default for OutputSpec {
    fn default() -> Self {
        Self { points: DEFAULT_OUTPUT_POINTS, every_step: false }
    }
}

impl Simulation {
    /// Parses and validates a simulation document under the default [`Limits`].
    pub fn from_json(doc: &serde_json::Value) -> Result<Self, InputError> {
        Self::from_json_with(doc, &Limits::default())
    }

    /// Parses and validates a simulation document; a value over one of `limits` is an input
    /// error naming the field and the limit.
    pub fn from_json_with(doc: &serde_json::Value, limits: &Limits) -> Result<Self, InputError> {
        if !doc.is_object() {
            return Err(InputError::new("(document)", "must be a JSON object"));
        }
        let document = from_value::<SimulationDocument>(doc)?;
        let mut simulation = Self::from_document_with(&document, limits)?;
        simulation.uncertainty = document.uncertainty.map(|u| u.validate(doc)).transpose()?;
        Ok(simulation)
    }

    /// Validates a deserialised simulation document under the default [`Limits`].
    pub fn from_document(doc: &SimulationDocument) -> Result<Self, InputError> {
        Self::from_document_with(doc, &Limits::default())
    }

    /// Validates a deserialised simulation document under `limits`.
    pub fn from_document_with(
        doc: &SimulationDocument,
        limits: &Limits,
    ) -> Result<Self, InputError> {
        let beam = doc.beam.validate_with(limits)?;
        let scene =
            doc.scene.clone().unwrap_or_default().validate_with(&doc.beam, &beam, limits)?;
        let mut solver = match &doc.solver {
            Some(s) => s.validate_with(limits)?,
            None => SolverConfig::default(),
        };
        let objectives =
            validate_objectives(doc.objectives.as_deref().unwrap_or(&[]), &beam, limits)?;
        let output = match &doc.output {
            Some(o) => o.validate_with(limits)?,
            None => OutputSpec::default(),
        };
        solver.record_steps = output.every_step;
        Ok(Self { beam, scene, solver, objectives, output, uncertainty: None })
    }
}

/// Deserialises `value` into `T`, naming the offending field on failure: unknown fields, wrong
/// types, missing fields and an array where an object is expected all come back as
/// `InputError { path, message }`.
pub fn from_value<T: DeserializeOwned>(value: &serde_json::Value) -> Result<T, InputError> {
    serde_path_to_error::deserialize(Strict(value)).map_err(|error| {
        let path = error.path().to_string();
        let message = error.inner().to_string();
        parse_error(&path, message)
    })
}

/// The whole simulation document.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationDocument {
    pub beam: BeamDocument,
    #[serde(default)]
    pub scene: Option<SceneDocument>,
    #[serde(default)]
    pub objectives: Option<Vec<ObjectiveSpec>>,
    #[serde(default)]
    pub solver: Option<SolverDocument>,
    #[serde(default)]
    pub output: Option<OutputDocument>,
    /// Which inputs scatter and how (model::uncertainty).
    #[serde(default)]
    pub uncertainty: Option<UncertaintyDocument>,
}
