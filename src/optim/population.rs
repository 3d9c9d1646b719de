//! Individuals and their evaluation: in parallel on rayon, in the order of the points whatever
//! the thread count, a failed or panicking evaluation kept as an infeasible individual.

use std::panic::{catch_unwind, AssertUnwindSafe};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::checkpoint::{Checkpoint, Failure};
use super::problem::{Evaluation, Problem};
use crate::cancel::CancelToken;

/// A design with its evaluation and its standing in the population.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Individual {
    pub x: Vec<f64>,
    pub objectives: Vec<f64>,
    pub constraints: Vec<f64>,
    /// [`Problem::evaluate_with_outputs`]'s outputs (empty for a failed evaluation, and in
    /// checkpoints written before they were kept).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub outputs: Vec<f64>,
    /// Σ max(g, 0) over the constraints; 0 is feasible, `f64::MAX` a failed evaluation.
    pub violation: f64,
    /// Why the evaluation failed; its objectives and constraints are then `f64::MAX`.
    pub failure: Option<String>,
    /// Non-dominated rank under constrained domination (0 = first front).
    pub rank: usize,
    /// Crowding distance in its front; `f64::MAX` for a front's extremes.
    pub crowding: f64,
}

/// Objective and constraint values of a failed evaluation (finite, so checkpoints stay JSON).
pub(crate) const FAILED: f64 = f64::MAX;

/// Failures kept with their design and reason in a checkpoint; later ones are only counted
/// (`Checkpoint::failed_evaluations`), so a run where most designs fail keeps a bounded state.
pub const KEPT_FAILURES: usize = 100;

/// An evaluation with its outputs, or why it failed.
type Outcome = Result<(Evaluation, Vec<f64>), String>;

/// Evaluates `points` of generation `generation` in parallel; results keep the order of
/// `points`. `None` when `cancel` was raised before every point was evaluated: the caller
/// abandons the generation. Failures are recorded in `state`.
pub(crate) fn evaluate<P: Problem>(
    problem: &P,
    points: Vec<Vec<f64>>,
    generation: usize,
    cancel: &CancelToken,
    state: &mut Checkpoint,
) -> Option<Vec<Individual>> {
    let results: Vec<Option<Outcome>> = points
        .par_iter()
        .map(|x| {
            if cancel.is_cancelled() {
                return None;
            }
            let result =
                catch_unwind(AssertUnwindSafe(|| problem.evaluate_with_outputs(x, cancel)))
                    .unwrap_or_else(|_| Err("the evaluation panicked".to_string()));
            // An evaluation the token interrupted failed for that reason only: not recorded.
            (!cancel.is_cancelled()).then_some(result)
        })
        .collect();
    let results: Vec<Outcome> = results.into_iter().collect::<Option<_>>()?;
    let individuals = points
        .into_iter()
        .zip(results)
        .map(|(x, result)| match result.and_then(|e| check_evaluation(problem, e)) {
            Ok((Evaluation { objectives, constraints }, outputs)) => {
                let violation = constraints.iter().map(|g| g.max(0.0)).sum::<f64>().min(FAILED);
                Individual {
                    x,
                    objectives,
                    constraints,
                    outputs,
                    violation,
                    failure: None,
                    rank: 0,
                    crowding: 0.0,
                }
            }
            Err(reason) => {
                record_failure(state, Failure { generation, x: x.clone(), reason: reason.clone() });
                Individual {
                    x,
                    objectives: vec![FAILED; problem.objective_count()],
                    constraints: vec![FAILED; problem.constraint_count()],
                    outputs: Vec::new(),
                    violation: FAILED,
                    failure: Some(reason),
                    rank: 0,
                    crowding: 0.0,
                }
            }
        })
        .collect();
    Some(individuals)
}

/// Counts a failure, and keeps it whole while fewer than [`KEPT_FAILURES`] are kept.
fn record_failure(state: &mut Checkpoint, failure: Failure) {
    state.failed_evaluations += 1;
    if state.failures.len() < KEPT_FAILURES {
        state.failures.push(failure);
    }
}

fn check_evaluation<P: Problem>(problem: &P, (e, outputs): (Evaluation, Vec<f64>)) -> Outcome {
    let (m, c) = (problem.objective_count(), problem.constraint_count());
    if e.objectives.len() != m || e.constraints.len() != c {
        return Err(format!(
            "expected {m} objectives and {c} constraints, got {} and {}",
            e.objectives.len(),
            e.constraints.len()
        ));
    }
    if let Some(k) = e.objectives.iter().position(|v| !v.is_finite()) {
        return Err(format!("objective {k} is not finite ({})", e.objectives[k]));
    }
    if let Some(k) = e.constraints.iter().position(|v| !v.is_finite()) {
        return Err(format!("constraint {k} is not finite ({})", e.constraints[k]));
    }
    // Outputs are stored and checkpointed as JSON numbers: finite too.
    if let Some(k) = outputs.iter().position(|v| !v.is_finite()) {
        return Err(format!("output {k} is not finite ({})", outputs[k]));
    }
    Ok((e, outputs))
}
