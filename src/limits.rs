//! Upper bounds on what a document may ask for, so that no input can run unbounded or exhaust
//! memory. They are checked once, when a document is validated, and an excess is an input error
//! that names the field and the limit: `output.points: at most 10000 (got 20000)`.
//!
//! One plain struct, with documented defaults and serde support so that a service can read its
//! own values from configuration. The CLI uses the defaults.

use serde::{Deserialize, Serialize};

/// The limits of the documents. Every field has a default ([`Limits::default`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Limits {
    /// Largest document read, in bytes (the CLI's input; a service's request body). 4 MiB.
    pub input_bytes: usize,
    /// Largest `output.points` of a simulation, and `points` of a shape objective. 10,000.
    pub output_points: usize,
    /// Largest `steps` of one stage of `scene.sequence`. 10,000.
    pub steps_per_stage: usize,
    /// Largest number of `beam.segments`. 1,000.
    pub segments: usize,
    /// Largest number of layers of one segment. 100.
    pub layers_per_segment: usize,
    /// Largest `solver.elements`. 10,000: a cubic mesh of 30,001 nodes, a few MB of working
    /// memory, a few ms per Newton iteration.
    pub elements: usize,
    /// Largest `solver.time_limit_ms` a document may set. 600,000 (10 minutes).
    pub time_limit_ms: u64,
    /// Largest `algorithm.population`. 10,000.
    pub population: usize,
    /// Largest number of evaluations a run may ask for: population × generations, or
    /// `termination.evaluations`. 10⁸.
    pub evaluations: u64,
    /// Largest number of designs of a sweep (the product of the axes' value counts). 10⁶.
    pub sweep_designs: u64,
    /// Largest number of pointers in `output.sensitivities`. 1,000 (each costs a pass over the
    /// elements after the solve, outside the solver's time limit).
    pub sensitivities: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            input_bytes: 4 << 20,
            output_points: 10_000,
            steps_per_stage: 10_000,
            segments: 1_000,
            layers_per_segment: 100,
            elements: 10_000,
            time_limit_ms: 600_000,
            population: 10_000,
            evaluations: 100_000_000,
            sweep_designs: 1_000_000,
            sensitivities: 1_000,
        }
    }
}

impl Limits {
    /// The message of a value over its limit: `at most 10000 (got 20000)`.
    pub fn message(limit: impl std::fmt::Display, got: impl std::fmt::Display) -> String {
        format!("at most {limit} (got {got})")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_round_trip_and_partial_documents_fill_in() {
        let limits = Limits::default();
        let json = serde_json::to_value(limits).unwrap();
        assert_eq!(json["output_points"], 10_000);
        assert_eq!(serde_json::from_value::<Limits>(json).unwrap(), limits);
        let partial: Limits = serde_json::from_str(r#"{"population": 50}"#).unwrap();
        assert_eq!(partial, Limits { population: 50, ..Limits::default() });
        assert!(serde_json::from_str::<Limits>(r#"{"populaton": 50}"#).is_err());
    }
}
