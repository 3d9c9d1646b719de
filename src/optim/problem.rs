//! What an optimiser needs to know of a problem: its variables, objectives and constraints.

use serde::{Deserialize, Serialize};

use crate::cancel::CancelToken;

/// A design variable. A point `x` handed to [`Problem::evaluate`] is the concatenation, in the
/// order of [`Problem::variables`], of one number per `Real` and `size` numbers per `Simplex`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Variable {
    /// A bounded real, `min ≤ x ≤ max`.
    Real { name: String, min: f64, max: f64 },
    /// `size` numbers, each ≥ `min_fraction · total`, summing to `total` (kept feasible by
    /// construction, never by penalty).
    Simplex { name: String, size: usize, total: f64, min_fraction: f64 },
}

impl Variable {
    pub fn name(&self) -> &str {
        match self {
            Self::Real { name, .. } | Self::Simplex { name, .. } => name,
        }
    }

    /// How many numbers of `x` this variable occupies.
    pub fn width(&self) -> usize {
        match self {
            Self::Real { .. } => 1,
            Self::Simplex { size, .. } => *size,
        }
    }
}

/// Objective values (minimised) and inequality constraints (`g ≤ 0` is feasible).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    pub objectives: Vec<f64>,
    pub constraints: Vec<f64>,
}

/// A multi-objective minimisation problem. `evaluate` must be pure (same `x`, same answer) and
/// thread-safe: it is called from rayon's pool.
pub trait Problem: Sync {
    fn variables(&self) -> &[Variable];
    fn objective_count(&self) -> usize;
    fn constraint_count(&self) -> usize {
        0
    }
    /// Evaluates a point; `Err(reason)` marks an evaluation that failed (e.g. no equilibrium):
    /// the optimiser records it as infeasible and carries on.
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, String>;
    /// As [`evaluate`](Self::evaluate), giving up early once `cancel` is raised (what it returns
    /// then is discarded). The default ignores the token: the optimiser still checks it between
    /// evaluations.
    fn evaluate_cancellable(&self, x: &[f64], cancel: &CancelToken) -> Result<Evaluation, String> {
        let _ = cancel;
        self.evaluate(x)
    }
    /// As [`evaluate_cancellable`](Self::evaluate_cancellable), with the design's outputs: a few
    /// numbers the problem wants kept with each design (stored with the fronts, so that reading
    /// them needs no evaluation). The default has none.
    fn evaluate_with_outputs(
        &self,
        x: &[f64],
        cancel: &CancelToken,
    ) -> Result<(Evaluation, Vec<f64>), String> {
        self.evaluate_cancellable(x, cancel).map(|e| (e, Vec::new()))
    }
    /// A fingerprint of the problem's definition, stored in checkpoints: a checkpoint is resumed
    /// only on a problem with the same fingerprint. `None` (the default) skips the check.
    fn fingerprint(&self) -> Option<String> {
        None
    }
}
