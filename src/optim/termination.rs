//! When a run stops, and the hypervolume history that the stall criterion reads.

use std::time::Duration;

use serde::{Deserialize, Serialize};

use super::checkpoint::Checkpoint;
use super::config::Termination;
use super::hypervolume::hypervolume_of;
use super::population::Individual;

/// Why a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// `termination.generations` reached.
    Generations,
    /// `termination.evaluations` reached.
    Evaluations,
    /// `termination.time_limit_seconds` reached.
    TimeLimit,
    /// The hypervolume stalled (`termination.stall`).
    Stall,
    /// The observer asked to stop after a generation.
    Callback,
    /// The run's cancellation token was raised; the generation under way was abandoned, so the
    /// state is the last complete generation.
    Cancelled,
}

/// The first criterion of `termination` that `state` meets, if any.
pub(crate) fn reached(
    termination: &Termination,
    state: &Checkpoint,
    elapsed: Duration,
) -> Option<StopReason> {
    if termination.generations.is_some_and(|g| state.generation >= g) {
        return Some(StopReason::Generations);
    }
    if termination.evaluations.is_some_and(|e| state.evaluations >= e) {
        return Some(StopReason::Evaluations);
    }
    if termination.time_limit_seconds.is_some_and(|s| elapsed.as_secs_f64() >= s) {
        return Some(StopReason::TimeLimit);
    }
    if let Some(stall) = &termination.stall {
        let history = &state.hypervolume_history;
        if history.len() > stall.generations {
            let gain = history[history.len() - 1] - history[history.len() - 1 - stall.generations];
            if gain <= stall.tolerance {
                return Some(StopReason::Stall);
            }
        }
    }
    None
}

/// Appends the hypervolume of the feasible first front, choosing the reference point first if
/// the run has none yet.
pub(crate) fn record_hypervolume(state: &mut Checkpoint) {
    if state.hypervolume_reference.is_none() {
        state.hypervolume_reference = default_reference(&state.population);
    }
    let hypervolume = match &state.hypervolume_reference {
        Some(reference) => {
            let front: Vec<&[f64]> = state
                .population
                .iter()
                .filter(|i| i.rank == 0 && i.violation == 0.0)
                .map(|i| i.objectives.as_slice())
                .collect();
            hypervolume_of(&front, reference)
        }
        None => 0.0,
    };
    state.hypervolume_history.push(hypervolume);
}

/// The worst value of each objective plus a tenth of its range (or of its magnitude, or 1, when
/// the range is zero), over the feasible designs, else over every successful one.
fn default_reference(population: &[Individual]) -> Option<Vec<f64>> {
    let successful: Vec<&Individual> = population.iter().filter(|i| i.failure.is_none()).collect();
    let feasible: Vec<&Individual> =
        successful.iter().copied().filter(|i| i.violation == 0.0).collect();
    let pool = if feasible.is_empty() { successful } else { feasible };
    let width = pool.first()?.objectives.len();
    Some(
        (0..width)
            .map(|m| {
                let (lo, hi) =
                    pool.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), i| {
                        (lo.min(i.objectives[m]), hi.max(i.objectives[m]))
                    });
                let margin = if hi > lo { 0.1 * (hi - lo) } else { 0.1 * hi.abs().max(1.0) };
                hi + margin
            })
            .collect(),
    )
}
