//! `beamopt optimize --sensitivities`: the exact derivatives of every front design's objectives
//! and tip with respect to the problem's variables (model::sensitivity). A simplex member's
//! derivative is along that one length with the others fixed (the total changes with it); a move
//! inside the simplex is a combination of them, e.g. `d/dl_i − d/dl_j` for length traded from j
//! to i.

use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use super::problem::DesignProblem;
use super::run::ResultDocument;
use crate::optim::Variable;

/// A front design's derivatives, by variable: `"M2"` for a real, `"lengths[3]"` for the fourth
/// member of a simplex.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DesignSensitivities {
    pub derivatives: Map<String, Value>,
    /// How close the design's final state is to singular (model::sensitivity::Conditioning).
    pub conditioning: Value,
}

/// Labels of every number of a design, in the order of the problem's pointers.
pub fn variable_labels(variables: &[Variable]) -> Vec<String> {
    variables
        .iter()
        .flat_map(|v| match v {
            Variable::Real { name, .. } => vec![name.clone()],
            Variable::Simplex { name, size, .. } => {
                (0..*size).map(|k| format!("{name}[{k}]")).collect()
            }
        })
        .collect()
}

/// The derivatives of one design `x`.
pub fn design_sensitivities(
    problem: &DesignProblem,
    x: &[f64],
) -> Result<DesignSensitivities, String> {
    let labels = variable_labels(optim_variables(problem));
    let (_, sensitivities) = problem.simulate_with_sensitivities(x)?;
    let mut derivatives = Map::new();
    for (label, value) in labels.into_iter().zip(&sensitivities.derivatives) {
        derivatives.insert(label, serde_json::to_value(value).map_err(|e| e.to_string())?);
    }
    Ok(DesignSensitivities {
        derivatives,
        conditioning: serde_json::to_value(&sensitivities.conditioning)
            .map_err(|e| e.to_string())?,
    })
}

/// Objectives (problem order) and their gradients in x at design `x`.
pub fn objectives_and_gradients(
    problem: &DesignProblem,
    x: &[f64],
) -> Result<(Vec<f64>, Vec<Vec<f64>>), String> {
    let (result, sensitivities) = problem.simulate_with_sensitivities(x)?;
    let kinds = problem.objective_kinds();
    let mut objectives = Vec::with_capacity(kinds.len());
    let mut gradients = Vec::with_capacity(kinds.len());
    for kind in kinds {
        let value = match kind.as_str() {
            "shape" => result.objectives.shape,
            "cost" => result.objectives.cost,
            "work" => result.objectives.work,
            _ => None,
        };
        objectives.push(value.ok_or_else(|| format!("the simulation did not compute {kind}"))?);
        let gradient = sensitivities
            .derivatives
            .iter()
            .map(|d| d.objective(kind).ok_or_else(|| format!("no derivative of {kind}")))
            .collect::<Result<Vec<f64>, String>>()?;
        gradients.push(gradient);
    }
    Ok((objectives, gradients))
}

fn optim_variables(problem: &DesignProblem) -> &[Variable] {
    crate::optim::Problem::variables(problem)
}

/// Adds the derivatives to every front design of `document` (in parallel); returns the seconds
/// it took. A design whose derivatives fail keeps none and gets the reason in `failure`.
pub fn attach(problem: &DesignProblem, document: &mut ResultDocument) -> f64 {
    let started = Instant::now();
    let results: Vec<Result<DesignSensitivities, String>> = document
        .front
        .par_iter()
        .map(|design| {
            let x = problem.point_from_named(&Value::Object(design.variables.clone()), "front")?;
            design_sensitivities(problem, &x)
        })
        .collect();
    for (design, result) in document.front.iter_mut().zip(results) {
        match result {
            Ok(s) => design.sensitivities = Some(s),
            Err(reason) => {
                design.failure.get_or_insert(format!("sensitivities: {reason}"));
            }
        }
    }
    started.elapsed().as_secs_f64()
}
