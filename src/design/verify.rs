//! `beamopt optimize --verify`: every design of the final front simulated again at the `accurate`
//! preset. Each design gets its verified objectives, and a flag when, at those values, another
//! front design dominates it (the front as ranked at the run's preset would change).

use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::{json, Map, Value};

use super::problem::DesignProblem;
use super::run::ResultDocument;
use crate::model;
use crate::optim::dominates;

/// The preset designs are verified at.
pub const VERIFY_PRESET: &str = "accurate";

/// One front design's objectives at the verification preset.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Verified {
    pub objectives: Map<String, Value>,
    pub preset: String,
    /// At the verified values another front design dominates this one.
    #[serde(default)]
    pub dominated: bool,
    /// Set if the design could not be simulated at the verification preset.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub failure: Option<String>,
}

/// What the verification found and cost.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VerificationSummary {
    pub preset: String,
    pub designs: usize,
    /// Designs another front design dominates at the verified values.
    pub dominated: usize,
    pub failures: usize,
    /// Largest |verified − ranked| / |ranked| of each objective over the front.
    pub largest_relative_change: Map<String, Value>,
    pub elapsed_seconds: f64,
    /// `elapsed_seconds` over the run's `elapsed_seconds`.
    pub relative_cost: f64,
}

/// Verifies every front design of `document` (in parallel) and records the summary in it.
pub fn verify_front(problem: &DesignProblem, document: &mut ResultDocument) -> VerificationSummary {
    let started = Instant::now();
    let kinds = problem.objective_kinds().to_vec();
    let verified: Vec<Verified> = document
        .front
        .par_iter()
        .map(|design| {
            let values = problem
                .point_from_named(&Value::Object(design.variables.clone()), "front")
                .map_err(|e| e.to_string())
                .and_then(|x| problem.document(&x).map_err(|e| e.to_string()))
                .and_then(|doc| simulate_at_preset(doc, &kinds));
            match values {
                Ok(objectives) => Verified {
                    objectives,
                    preset: VERIFY_PRESET.into(),
                    dominated: false,
                    failure: None,
                },
                Err(reason) => Verified {
                    objectives: Map::new(),
                    preset: VERIFY_PRESET.into(),
                    dominated: false,
                    failure: Some(reason),
                },
            }
        })
        .collect();
    let vectors: Vec<Option<Vec<f64>>> = verified
        .iter()
        .map(|v| {
            v.failure.is_none().then(|| {
                kinds.iter().map(|k| v.objectives[k].as_f64().unwrap_or(f64::NAN)).collect()
            })
        })
        .collect();
    let mut largest = vec![0.0f64; kinds.len()];
    for ((design, v), vector) in document.front.iter_mut().zip(verified).zip(&vectors) {
        let mut v = v;
        if let Some(mine) = vector {
            v.dominated = vectors.iter().flatten().any(|other| dominates(other, mine));
            let ranked = design.objective_vector(&kinds);
            for (k, (a, b)) in mine.iter().zip(&ranked).enumerate() {
                let change = (a - b).abs() / b.abs().max(f64::MIN_POSITIVE);
                largest[k] = largest[k].max(change);
            }
        }
        design.verified = Some(v);
    }
    let elapsed = started.elapsed().as_secs_f64();
    let count = |f: &dyn Fn(&Verified) -> bool| {
        document.front.iter().filter_map(|d| d.verified.as_ref()).filter(|v| f(v)).count()
    };
    let summary = VerificationSummary {
        preset: VERIFY_PRESET.into(),
        designs: document.front.len(),
        dominated: count(&|v| v.dominated),
        failures: count(&|v| v.failure.is_some()),
        largest_relative_change: kinds
            .iter()
            .cloned()
            .zip(largest.into_iter().map(Value::from))
            .collect(),
        elapsed_seconds: elapsed,
        relative_cost: elapsed / document.elapsed_seconds.max(f64::MIN_POSITIVE),
    };
    document.verification = Some(summary.clone());
    summary
}

/// The objectives `kinds` of a design document simulated at the verification preset (its time
/// limit, if it sets one, kept).
fn simulate_at_preset(mut doc: Value, kinds: &[String]) -> Result<Map<String, Value>, String> {
    let time_limit = doc.pointer("/solver/time_limit_ms").cloned();
    doc["solver"] = json!({"preset": VERIFY_PRESET});
    if let Some(limit) = time_limit {
        doc["solver"]["time_limit_ms"] = limit;
    }
    let result = model::simulate_json(&doc).map_err(|e| e.to_string())?;
    kinds
        .iter()
        .map(|kind| {
            let value = match kind.as_str() {
                "shape" => result.objectives.shape,
                "cost" => result.objectives.cost,
                "work" => result.objectives.work,
                _ => None,
            };
            value
                .map(|v| (kind.clone(), Value::from(v)))
                .ok_or_else(|| format!("the simulation did not compute objective {kind}"))
        })
        .collect()
}

/// One line for the command line: what changed and what it cost.
pub fn describe(summary: &VerificationSummary) -> String {
    let changes: Vec<String> = summary
        .largest_relative_change
        .iter()
        .map(|(k, v)| format!("{k} {:.1e}", v.as_f64().unwrap_or(f64::NAN)))
        .collect();
    format!(
        "verified {} front designs at {}: {} dominated at the verified values, {} failed; largest \
         relative change {}; {:.2} s ({:.1} % of the run)",
        summary.designs,
        summary.preset,
        summary.dominated,
        summary.failures,
        changes.join(", "),
        summary.elapsed_seconds,
        100.0 * summary.relative_cost
    )
}
