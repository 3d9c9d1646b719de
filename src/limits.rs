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

/// Bytes of a stored front row: each number of the design and each objective as an exact
/// 8-byte float, and about as much again for the row's keys and the database's overhead.
const BYTES_PER_NUMBER: u64 = 16;
/// A sweep's result keeps, per design, its point and its answer (tip, objectives, errors) as
/// JSON: about this much.
const BYTES_PER_SWEEP_DESIGN: u64 = 512;

/// The storage a job will take at most, in bytes, projected when it is submitted: an
/// optimisation stores a front (at most `population` designs of `numbers_per_design` numbers)
/// per generation, and keeps one checkpoint (the population and its offspring); a sweep
/// stores one answer per design.
pub fn projected_storage(job: ProjectedJob) -> u64 {
    match job {
        ProjectedJob::Optimization { population, evaluations, numbers_per_design } => {
            let population = population.max(1);
            let generations = evaluations.div_ceil(population);
            let front =
                population.saturating_mul(numbers_per_design).saturating_mul(BYTES_PER_NUMBER);
            generations.saturating_mul(front).saturating_add(front.saturating_mul(2))
        }
        ProjectedJob::Sweep { designs } => designs.saturating_mul(BYTES_PER_SWEEP_DESIGN),
    }
}

/// What [`projected_storage`] needs to know of a job.
#[derive(Debug, Clone, Copy)]
pub enum ProjectedJob {
    /// `evaluations`: the run's budget (population × generations, or its evaluation limit).
    Optimization {
        population: u64,
        evaluations: u64,
        numbers_per_design: u64,
    },
    Sweep {
        designs: u64,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projected_storage_grows_with_the_runs_size() {
        let paper = projected_storage(ProjectedJob::Optimization {
            population: 100,
            evaluations: 20_000,
            numbers_per_design: 15,
        });
        // 200 fronts of 100 designs of 15 numbers, 16 bytes each, and a checkpoint: 4.8 MB.
        assert_eq!(paper, 200 * 100 * 15 * 16 + 2 * 100 * 15 * 16);
        let huge = projected_storage(ProjectedJob::Optimization {
            population: 10_000,
            evaluations: 100_000_000,
            numbers_per_design: 15,
        });
        // 10,000 fronts of 10,000 designs: 24 GB, as the issue's 11 GB measured at 8 bytes.
        assert_eq!(huge, 10_000 * 10_000 * 15 * 16 + 2 * 10_000 * 15 * 16);
        assert_eq!(projected_storage(ProjectedJob::Sweep { designs: 10 }), 5120);
        let absurd = ProjectedJob::Optimization {
            population: u64::MAX,
            evaluations: u64::MAX,
            numbers_per_design: u64::MAX,
        };
        assert_eq!(projected_storage(absurd), u64::MAX, "saturates, never wraps");
    }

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
