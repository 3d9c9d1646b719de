//! The `algorithm` section of a problem document, with command-line overrides, as the optimiser's
//! configuration document: termination settings move under `termination`, named initial designs
//! become flat points, and a hypervolume reference given by objective becomes a list in the
//! problem's objective order. Everything else passes through, so the optimiser's own
//! `deny_unknown_fields` rejects typos.

use serde_json::{Map, Value};

use super::error::Error;
use super::problem::DesignProblem;

/// Settings the command line may override.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overrides {
    pub population: Option<usize>,
    pub generations: Option<usize>,
    pub seed: Option<u64>,
}

/// The termination settings, allowed at the top of `algorithm` as well as under `termination`.
pub const TERMINATION_KEYS: [&str; 4] =
    ["generations", "evaluations", "time_limit_seconds", "stall"];

/// The optimiser configuration (`optim::Nsga2Config` as JSON) for `problem`.
pub fn config_document(problem: &DesignProblem, overrides: &Overrides) -> Result<Value, Error> {
    let mut config: Map<String, Value> = problem.algorithm.clone();
    let mut termination = match config.remove("termination") {
        None => Map::new(),
        Some(Value::Object(map)) => map,
        Some(_) => return Err(Error::input("algorithm.termination", "must be an object")),
    };
    for key in TERMINATION_KEYS {
        if let Some(value) = config.remove(key) {
            termination.insert(key.to_string(), value);
        }
    }
    if let Some(generations) = overrides.generations {
        termination.insert("generations".into(), generations.into());
    }
    if let Some(population) = overrides.population {
        config.insert("population".into(), population.into());
    }
    if let Some(seed) = overrides.seed {
        config.insert("seed".into(), seed.into());
    }
    if let Some(reference) = config.remove("hypervolume_reference") {
        config.insert(
            "hypervolume_reference".into(),
            reference_in_order(problem.objective_kinds(), &reference)?,
        );
    }
    if !termination.is_empty() {
        config.insert("termination".into(), Value::Object(termination));
    }
    if !problem.initial.is_empty() {
        config.insert(
            "initial".into(),
            serde_json::to_value(&problem.initial).map_err(|e| {
                Error::Internal(format!("the initial designs do not serialise: {e}"))
            })?,
        );
    }
    Ok(Value::Object(config))
}

/// `{"shape": 100, "cost": 5, "work": 0}` or `[100, 5, 0]` → the list in objective order.
fn reference_in_order(kinds: &[String], reference: &Value) -> Result<Value, Error> {
    let field = "algorithm.hypervolume_reference";
    match reference {
        Value::Array(list) if list.len() == kinds.len() => Ok(reference.clone()),
        Value::Array(list) => Err(Error::input(
            field,
            format!("has {} numbers for {} objectives", list.len(), kinds.len()),
        )),
        Value::Object(map) => {
            if let Some(unknown) = map.keys().find(|k| !kinds.contains(k)) {
                return Err(Error::input(
                    format!("{field}.{unknown}"),
                    format!("not one of the objectives ({})", kinds.join(", ")),
                ));
            }
            kinds
                .iter()
                .map(|k| {
                    map.get(k)
                        .cloned()
                        .ok_or_else(|| Error::input(format!("{field}.{k}"), "missing"))
                })
                .collect::<Result<Vec<_>, _>>()
                .map(Value::Array)
        }
        _ => Err(Error::input(field, "must be an object by objective or a list")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cancel::CancelToken;
    use crate::design::simulation::{SimulatedDesign, SimulationFailure, Tip};
    use serde_json::json;

    fn flat(_: &Value, _: &CancelToken) -> Result<SimulatedDesign, SimulationFailure> {
        Ok(SimulatedDesign {
            tip: Tip { x: 0.0, z: 0.0, angle_deg: 0.0 },
            shape: vec![],
            objectives: Default::default(),
        })
    }

    fn problem(algorithm: Value) -> Result<DesignProblem, Error> {
        let doc = json!({
            "base": {"m": 0.1},
            "variables": [{"name": "m", "path": "/m", "min": 0, "max": 1}],
            "objectives": [{"kind": "shape"}, {"kind": "cost"}],
            "algorithm": algorithm
        });
        DesignProblem::with_simulator(&doc, flat)
    }

    #[test]
    fn moves_termination_applies_overrides_and_orders_the_reference() {
        let p =
            problem(json!({"population": 100, "generations": 200, "seed": 1, "crossover_eta": 15,
            "initial": [{"m": 0.5}], "hypervolume_reference": {"cost": 5, "shape": 100}}))
            .unwrap();
        let overrides = Overrides { population: Some(8), generations: Some(3), seed: None };
        let config = config_document(&p, &overrides).unwrap();
        assert_eq!(
            config,
            json!({"population": 8, "seed": 1, "crossover_eta": 15, "termination": {"generations": 3},
                   "initial": [[0.5]], "hypervolume_reference": [100, 5]})
        );
    }

    #[test]
    fn a_reference_must_cover_the_objectives() {
        let p = problem(json!({"hypervolume_reference": {"shape": 1, "work": 0}})).unwrap();
        let err = config_document(&p, &Overrides::default()).unwrap_err();
        assert_eq!(err.field(), Some("algorithm.hypervolume_reference.work"));
        assert_eq!(err.message(), "not one of the objectives (shape, cost)");
    }
}
