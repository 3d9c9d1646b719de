//! A simulation document in, a result document out: validation, solve, objectives.

use serde::Serialize;

/// The result document (documents.md, "Simulation result").
#[derive(Debug, Clone, Serialize)]
pub struct SimulationResult {}

/// Simulates a parsed JSON document.
pub fn simulate_json(_doc: &serde_json::Value) -> Result<SimulationResult, crate::model::Error> {
    Ok(SimulationResult {})
}

/// Simulates a document given as text.
pub fn simulate(text: &str) -> Result<SimulationResult, crate::model::Error> {
    let value: serde_json::Value = serde_json::from_str(text)
        .map_err(|e| crate::model::InputError::new("(document)", e.to_string()))?;
    simulate_json(&value)
}
