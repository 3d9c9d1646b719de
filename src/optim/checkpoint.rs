//! The whole state of a run after a generation: enough to resume it bit for bit. Serialises to
//! plain JSON (every number finite; the RNG's state included).

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::config::Nsga2Config;
use super::population::Individual;

/// Bumped when the layout changes, so old checkpoints are refused rather than misread.
/// Version 2 added the problem's fingerprint.
pub const CHECKPOINT_VERSION: u32 = 2;

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Checkpoint {
    pub version: u32,
    /// [`Problem::fingerprint`](super::Problem::fingerprint) of the problem the run belongs to.
    #[serde(default)]
    pub problem: Option<String>,
    pub config: Nsga2Config,
    /// Generations done; generation 1 is the initial population (pymoo's `n_gen` convention).
    pub generation: usize,
    pub evaluations: usize,
    /// The survivors, with their rank and crowding distance (the next tournament uses them).
    pub population: Vec<Individual>,
    pub rng: ChaCha8Rng,
    /// `None` until some evaluation succeeds.
    pub hypervolume_reference: Option<Vec<f64>>,
    /// One value per generation, of the feasible first front.
    pub hypervolume_history: Vec<f64>,
    /// The first [`KEPT_FAILURES`](super::population::KEPT_FAILURES) failed evaluations.
    pub failures: Vec<Failure>,
    /// Failed evaluations in all, kept or not (0 in checkpoints written before it was counted:
    /// then `failures` holds them all).
    #[serde(default)]
    pub failed_evaluations: usize,
    /// Wall-clock time spent so far, over every run that led here.
    pub elapsed_seconds: f64,
}

/// An evaluation that failed (or returned malformed values), kept with its reason.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Failure {
    pub generation: usize,
    pub x: Vec<f64>,
    pub reason: String,
}
