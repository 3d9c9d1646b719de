//! Running an optimisation of a problem document, shared by `beamopt optimize` and the service:
//! the optimiser's configuration from the document (with overrides), checkpoints read back, and
//! the result document that `optimize --json` prints and `GET /v1/jobs/{id}/result` returns.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use super::algorithm::{config_document, Overrides};
use super::error::Error;
use super::problem::DesignProblem;
use super::simulation::Tip;
use crate::limits::Limits;
use crate::model::strict::Strict;
use crate::optim::{self, Checkpoint, Individual, Nsga2Config, RunResult, StopReason};

/// A problem document made ready to run: the validated problem and its optimiser settings.
pub struct PreparedRun {
    pub problem: DesignProblem,
    pub config: Nsga2Config,
}

impl PreparedRun {
    /// Validates `document` and builds the optimiser configuration from its `algorithm` section,
    /// under the default [`Limits`].
    pub fn from_json(document: &Value, overrides: &Overrides) -> Result<Self, Error> {
        Self::from_json_with(document, overrides, &Limits::default())
    }

    /// Validates `document` under `limits` and builds the optimiser configuration, checked in
    /// full (population, operators, termination, initial designs) and against the limits on the
    /// population and the number of evaluations, so that nothing fails after the run started.
    pub fn from_json_with(
        document: &Value,
        overrides: &Overrides,
        limits: &Limits,
    ) -> Result<Self, Error> {
        let problem = DesignProblem::from_json_with(document, limits)?;
        let config_document = config_document(&problem, overrides)?;
        let config = parse_config(&config_document)?;
        check_budget(&config, limits)?;
        optim::check(&problem, &config)?;
        Ok(Self { problem, config })
    }
}

/// Checks a run's population and evaluation budget against `limits`: `algorithm.population` at
/// most `limits.population`, and population × generations (or `termination.evaluations`, if
/// smaller) at most `limits.evaluations`. A run bounded only by time or stall is refused.
pub fn check_budget(config: &Nsga2Config, limits: &Limits) -> Result<(), Error> {
    if config.population > limits.population {
        return Err(Error::limit(
            "algorithm.population",
            Limits::message(limits.population, config.population),
        ));
    }
    let population = config.population as u64;
    let t = &config.termination;
    let by_generations = t.generations.map(|g| (g as u64).saturating_mul(population));
    let by_evaluations = t.evaluations.map(|e| e as u64);
    let (field, budget) = match (by_generations, by_evaluations) {
        (Some(g), Some(e)) if e < g => ("algorithm.evaluations", e),
        (Some(g), _) => ("algorithm.generations", g),
        (None, Some(e)) => ("algorithm.evaluations", e),
        (None, None) => {
            return Err(Error::limit(
                "algorithm.generations",
                format!(
                    "needed (or algorithm.evaluations): a run may make at most {} evaluations, \
                     and time or stall alone do not bound them",
                    limits.evaluations
                ),
            ))
        }
    };
    if budget > limits.evaluations {
        return Err(Error::limit(
            field,
            format!(
                "at most {} evaluations in all (got {budget}: population {} × generations, or \
                 evaluations if fewer)",
                limits.evaluations, config.population
            ),
        ));
    }
    Ok(())
}

/// The optimiser configuration from its JSON form, errors named as in the problem document.
pub fn parse_config(config: &Value) -> Result<Nsga2Config, Error> {
    serde_path_to_error::deserialize(Strict(config)).map_err(|e| {
        let path = e.path().to_string();
        let path = path.strip_prefix("termination.").unwrap_or(&path).to_string();
        let message = e.into_inner().to_string();
        if path == "." || path.is_empty() {
            Error::input("algorithm", message)
        } else {
            Error::input(format!("algorithm.{path}"), message)
        }
    })
}

/// Why a stored or given checkpoint cannot be resumed from.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// Written by another layout version of beamopt.
    #[error(
        "checkpoint.version: this checkpoint has layout version {found}, this beamopt reads \
         version {} only (start the run again)",
        optim::CHECKPOINT_VERSION
    )]
    Version { found: u64 },
    #[error("not a checkpoint: {0}")]
    Malformed(#[source] serde_json::Error),
}

/// A checkpoint from JSON: a checkpoint itself, or a result document that carries one. A
/// checkpoint of another layout version is refused with a message that says so.
pub fn parse_checkpoint(mut value: Value) -> Result<Checkpoint, CheckpointError> {
    if let Some(inner) = value.get_mut("checkpoint") {
        value = inner.take();
    }
    let version = value.get("version").and_then(Value::as_u64);
    if let Some(found) = version.filter(|&v| v != u64::from(optim::CHECKPOINT_VERSION)) {
        return Err(CheckpointError::Version { found });
    }
    serde_json::from_value(value).map_err(CheckpointError::Malformed)
}

/// The result document of an optimisation.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ResultDocument {
    pub objectives: Vec<String>,
    pub front: Vec<FrontDesign>,
    /// Hypervolume of the front after each generation.
    pub hypervolume: Vec<f64>,
    /// The first failed evaluations with their reasons (at most
    /// [`KEPT_FAILURES`](crate::optim::KEPT_FAILURES)).
    pub failures: Vec<FailureRecord>,
    /// Failed evaluations in all, kept in `failures` or not.
    #[serde(default)]
    pub failed_evaluations: usize,
    pub evaluations: usize,
    pub generations: usize,
    pub stopped_by: String,
    pub elapsed_seconds: f64,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub checkpoint: Option<Checkpoint>,
    /// `optimize --verify`: the front simulated again at the accurate preset.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub verification: Option<super::verify::VerificationSummary>,
}

/// One design of a front: its variables by name, its objectives by kind, and (when simulated
/// again for the report) its tip and shape.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrontDesign {
    pub variables: Map<String, Value>,
    pub objectives: Map<String, Value>,
    #[serde(skip_serializing_if = "Vec::is_empty", default)]
    pub constraints: Vec<f64>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub tip: Option<Tip>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub shape: Option<Vec<[f64; 2]>>,
    /// Set if the design could not be simulated again (never expected: evaluations are pure).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub failure: Option<String>,
    /// `optimize --verify`: the objectives at the accurate preset.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub verified: Option<super::verify::Verified>,
    /// `optimize --sensitivities`: derivatives with respect to the problem's variables.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub sensitivities: Option<super::sensitivities::DesignSensitivities>,
}

/// A failed evaluation, by generation.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FailureRecord {
    pub generation: usize,
    pub variables: Map<String, Value>,
    pub reason: String,
}

impl FrontDesign {
    /// The design's objective values in the order of `kinds` (NaN where one is missing).
    pub fn objective_vector(&self, kinds: &[String]) -> Vec<f64> {
        kinds
            .iter()
            .map(|k| self.objectives.get(k).and_then(Value::as_f64).unwrap_or(f64::NAN))
            .collect()
    }
}

/// A front design from an individual, without simulating it again.
pub fn front_design(problem: &DesignProblem, individual: &Individual) -> FrontDesign {
    FrontDesign {
        variables: problem.named_variables(&individual.x),
        objectives: problem
            .objective_kinds()
            .iter()
            .cloned()
            .zip(individual.objectives.iter().map(|&v| Value::from(v)))
            .collect(),
        constraints: individual.constraints.clone(),
        tip: None,
        shape: None,
        failure: None,
        verified: None,
        sensitivities: None,
    }
}

/// The name of a stop reason as the documents write it (`time_limit`, `cancelled`, …).
pub fn stop_reason_name(reason: StopReason) -> String {
    match serde_json::to_value(reason) {
        Ok(Value::String(name)) => name,
        _ => format!("{reason:?}"),
    }
}

/// The result document of a finished run. The feasible front is simulated again, in parallel,
/// for tips and shapes (cheap and exact: evaluations are pure).
pub fn result_document(problem: &DesignProblem, result: RunResult, elapsed: f64) -> ResultDocument {
    let feasible: Vec<&Individual> = result.front.iter().filter(|i| i.failure.is_none()).collect();
    let front = feasible
        .par_iter()
        .map(|individual| {
            let mut design = front_design(problem, individual);
            match problem.report(&individual.x) {
                Ok(report) => {
                    design.tip = Some(report.tip);
                    design.shape = Some(report.shape);
                }
                Err(reason) => design.failure = Some(reason),
            }
            design
        })
        .collect();
    let failures = result
        .failures
        .iter()
        .map(|f| FailureRecord {
            generation: f.generation,
            variables: problem.named_variables(&f.x),
            reason: f.reason.clone(),
        })
        .collect();
    ResultDocument {
        objectives: problem.objective_kinds().to_vec(),
        front,
        hypervolume: result.hypervolume_history,
        failures,
        failed_evaluations: result.failed_evaluations,
        evaluations: result.evaluations,
        generations: result.generations,
        stopped_by: stop_reason_name(result.stopped_by),
        elapsed_seconds: elapsed,
        checkpoint: Some(result.checkpoint),
        verification: None,
    }
}
