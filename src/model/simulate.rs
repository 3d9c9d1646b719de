//! A simulation document in, a result document out: validation, solve, objectives.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::cancel::CancelToken;
use crate::limits::Limits;
use crate::model::document::Simulation;
use crate::model::error::{Error, InputError, SolveError};
use crate::model::objectives::{self, Objective, ObjectiveValues};
use crate::model::sensitivity::{self, Conditioning, OutputDerivatives};
use crate::model::solve::{self, Diagnostics, Event, StepRecord, Tip};
use crate::model::uncertainty::{self, UncertaintyResult};

/// The result document (documents.md, "Simulation result").
#[derive(Debug, Clone, Serialize)]
pub struct SimulationResult {
    pub tip: Tip,
    /// Neutral-axis positions at `output.points + 1` arc lengths s = k L / points.
    pub shape: Vec<[f64; 2]>,
    /// The objectives asked for by the document; the others are omitted.
    pub objectives: ObjectiveValues,
    pub events: Vec<Event>,
    /// One record per converged increment, only when `output.every_step` is true.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub steps: Vec<StepRecord>,
    pub diagnostics: Diagnostics,
    /// Derivatives of the outputs by pointer, only when `output.sensitivities` asks for them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sensitivities: Option<BTreeMap<String, OutputDerivatives>>,
    /// How close the state the sensitivities describe is to singular (with `sensitivities`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sensitivity_conditioning: Option<Conditioning>,
    /// The statistics under the document's `uncertainty` block, when it has one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub uncertainty: Option<UncertaintyResult>,
}

/// Simulates a parsed JSON document under the default [`Limits`].
pub fn simulate_json(doc: &serde_json::Value) -> Result<SimulationResult, Error> {
    simulate_json_with(doc, &Limits::default())
}

/// Simulates a parsed JSON document; a value over one of `limits` is an input error.
pub fn simulate_json_with(
    doc: &serde_json::Value,
    limits: &Limits,
) -> Result<SimulationResult, Error> {
    simulate_json_cancellable(doc, limits, &CancelToken::default())
}

/// As [`simulate_json_with`]; raising `cancel` stops the solve at its next limit check with
/// [`SolveErrorKind::Cancelled`](crate::model::error::SolveErrorKind::Cancelled).
pub fn simulate_json_cancellable(
    doc: &serde_json::Value,
    limits: &Limits,
    cancel: &CancelToken,
) -> Result<SimulationResult, Error> {
    let mut simulation = Simulation::from_json_with(doc, limits)?;
    simulation.solver.cancel = cancel.clone();
    let requests = sensitivity::requests(doc, &simulation)?;
    match &simulation.uncertainty {
        None => run_with_sensitivities(&simulation, &requests),
        Some(spec) => {
            let (mut result, analysis) =
                uncertainty::analyse(doc, &simulation, spec, &requests, limits, cancel)?;
            result.uncertainty = Some(analysis.to_result(&spec.quantiles));
            Ok(result)
        }
    }
}

/// Solves a validated simulation, evaluates its objectives and, when `requests` is not empty,
/// the sensitivities it asks for.
pub fn run_with_sensitivities(
    simulation: &Simulation,
    requests: &[sensitivity::Request],
) -> Result<SimulationResult, Error> {
    let (mut result, sensitivities) = run_with_derivatives(simulation, requests)?;
    if let Some(s) = sensitivities {
        attach_sensitivities(&mut result, requests, s);
    }
    Ok(result)
}

/// Writes the derivatives of `requests` (the first of `sensitivities`, in order) into the
/// result by pointer; nothing when `requests` is empty.
pub(crate) fn attach_sensitivities(
    result: &mut SimulationResult,
    requests: &[sensitivity::Request],
    sensitivities: sensitivity::Sensitivities,
) {
    if requests.is_empty() {
        return;
    }
    let by_pointer =
        requests.iter().map(|r| r.pointer.to_string()).zip(sensitivities.derivatives).collect();
    result.sensitivities = Some(by_pointer);
    result.sensitivity_conditioning = Some(sensitivities.conditioning);
}

/// As [`run_with_sensitivities`], the derivatives kept apart in the order of `requests` (none
/// when `requests` is empty) rather than written into the result by pointer.
pub fn run_with_derivatives(
    simulation: &Simulation,
    requests: &[sensitivity::Request],
) -> Result<(SimulationResult, Option<sensitivity::Sensitivities>), Error> {
    let solution = solve::solve(&simulation.beam, &simulation.scene, &simulation.solver)?;
    let sensitivities = if requests.is_empty() {
        None
    } else {
        Some(sensitivity::sensitivities(requests, simulation, &solution)?)
    };
    let sampled = sensitivities.as_ref().and_then(|d| d.final_shape.as_ref());
    let result = result_of(simulation, solution, sampled);
    Ok((result, sensitivities))
}

/// Simulates a document given as text under the default [`Limits`].
pub fn simulate(text: &str) -> Result<SimulationResult, Error> {
    simulate_with(text, &Limits::default())
}

/// Simulates a document given as text; text longer than `limits.input_bytes` is refused unread.
pub fn simulate_with(text: &str, limits: &Limits) -> Result<SimulationResult, Error> {
    if text.len() > limits.input_bytes {
        return Err(InputError::limit(
            "(document)",
            format!("at most {} bytes (got {})", limits.input_bytes, text.len()),
        )
        .into());
    }
    let value: serde_json::Value = serde_json::from_str(text)
        .map_err(|e| InputError::new("(document)", format!("not valid JSON: {e}")))?;
    simulate_json_with(&value, limits)
}

/// Solves a validated simulation and evaluates its objectives.
pub fn run(simulation: &Simulation) -> Result<SimulationResult, SolveError> {
    let solution = solve::solve(&simulation.beam, &simulation.scene, &simulation.solver)?;
    Ok(result_of(simulation, solution, None))
}

/// The result document of `solution` of `simulation` (no sensitivities). `sampled`: the shape
/// objective's samples the sensitivities already took (the same bits as sampling here).
fn result_of(
    simulation: &Simulation,
    solution: solve::Solution,
    sampled: Option<&sensitivity::SampledShape>,
) -> SimulationResult {
    let Simulation { beam, scene, objectives, output, .. } = simulation;
    let length = solution.length();
    let s: Vec<f64> =
        (0..=output.points).map(|k| k as f64 * length / output.points as f64).collect();
    // Taken at s_i = i L / N, i ≥ 1; the clamp's position is the origin.
    let sampled = sampled.filter(|shape| shape.points == output.points && shape.points > 0);
    let shape = match sampled {
        Some(shape) => std::iter::once([0.0, 0.0]).chain(shape.positions.iter().copied()).collect(),
        None => solution.positions_at(&s),
    };
    let mut values = ObjectiveValues::default();
    for objective in objectives {
        let value = match (objective, sampled) {
            // The sensitivities sampled the shape objective (there is at most one).
            (Objective::Shape { points, .. }, Some(shape)) if shape.points == *points => {
                shape.shape_error
            }
            // The output shape samples the same arc lengths (k L / N): no second pass.
            (Objective::Shape { target, points }, _) if *points == output.points && *points > 0 => {
                objectives::shape_error_at(&shape[1..], &s[1..], target, length)
            }
            _ => objective.evaluate(beam, scene, &solution),
        };
        values.set(objective.kind(), value);
    }
    let steps = if output.every_step { solution.steps.clone() } else { Vec::new() };
    SimulationResult {
        tip: solution.tip(),
        shape,
        objectives: values,
        events: solution.events,
        steps,
        diagnostics: solution.diagnostics,
        sensitivities: None,
        sensitivity_conditioning: None,
        uncertainty: None,
    }
}

#[cfg(test)]
mod tests {
    use serde_json::{json, Value};

    use super::*;

    fn example() -> Value {
        serde_json::from_str(include_str!("../../examples/m-shape-design.json")).expect("JSON")
    }

    #[test]
    fn result_has_the_asked_shape_points_and_objectives() {
        let mut doc = example();
        doc["output"] = json!({"points": 4});
        doc["objectives"] = json!([{"kind": "cost"}]);
        let result = simulate_json(&doc).expect("simulates");
        assert_eq!(result.shape.len(), 5);
        assert_eq!(result.shape[0], [0.0, 0.0]);
        assert_eq!(result.objectives.shape, None);
        assert!(result.objectives.cost.is_some_and(|c| c > 0.0));
        let json = serde_json::to_value(&result).expect("serialises");
        assert_eq!(json["objectives"].as_object().map(|o| o.len()), Some(1));
        assert!(json.get("steps").is_none(), "steps only when output.every_step");
        for key in ["tip", "shape", "events", "diagnostics"] {
            assert!(json.get(key).is_some(), "missing {key}");
        }
    }

    #[test]
    fn the_shape_ends_at_the_tip() {
        let result = simulate_json(&example()).expect("simulates");
        let last = result.shape.last().copied().expect("points");
        assert!((last[0] - result.tip.x).abs() < 1e-12 && (last[1] - result.tip.z).abs() < 1e-12);
        assert_eq!(result.shape.len(), 101);
    }

    #[test]
    fn errors_come_back_as_input_errors() {
        let e = simulate("{\"beam\": ").expect_err("truncated");
        assert!(matches!(&e, Error::Input(i) if i.path == "(document)"), "{e}");
        let e = simulate("{}").expect_err("no beam");
        assert_eq!(e.to_string(), "beam: missing required field");
    }
}
