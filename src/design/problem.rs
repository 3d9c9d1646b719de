//! The problem document (documents.md, "Problem document"): a base simulation, design variables
//! bound into it by JSON Pointer, objectives and optional constraints, and algorithm settings.
//! Validated once into a [`DesignProblem`], which is an [`optim::Problem`] whose evaluations are
//! model simulations.

use serde::Deserialize;
use serde_json::{Map, Value};

use super::documents::DocumentPool;
use super::objectives::{Constraint, ConstraintDocument, ObjectiveList};
use super::pointer::dotted_path;
use super::simulation::{simulate_with_model, SimulatedDesign, SimulationFailure, Simulator};
use super::variables::{deserialize, VariableSet};
use crate::optim::{self, Evaluation, Variable};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ProblemDocument {
    base: Value,
    variables: Vec<Value>,
    objectives: Vec<Value>,
    #[serde(default)]
    constraints: Vec<Value>,
    /// NSGA-II settings; checked against the optimiser's configuration when the run starts.
    #[serde(default)]
    algorithm: Map<String, Value>,
}

/// A validated design problem.
#[derive(Debug, Clone)]
pub struct DesignProblem {
    base: Value,
    variables: VariableSet,
    objectives: ObjectiveList,
    constraints: Vec<Constraint>,
    /// The `algorithm` section without `initial`.
    pub algorithm: Map<String, Value>,
    /// `algorithm.initial` as flat points.
    pub initial: Vec<Vec<f64>>,
    simulator: Simulator,
    /// Base documents with the objectives set, reused between evaluations.
    documents: DocumentPool,
}

/// One design and everything the result documents report of it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DesignReport {
    pub variables: Map<String, Value>,
    pub objectives: Map<String, Value>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub constraints: Vec<f64>,
    pub tip: super::simulation::Tip,
    pub shape: Vec<[f64; 2]>,
}

impl DesignProblem {
    /// Parses and validates a problem document, with a trial simulation at the centre of the
    /// design space so that structural errors in `base` surface now rather than in every evaluation.
    pub fn from_json(document: &Value) -> Result<Self, String> {
        Self::with_simulator(document, simulate_with_model)
    }

    /// Parses a document given as text.
    pub fn from_text(text: &str) -> Result<Self, String> {
        let value: Value = serde_json::from_str(text).map_err(|e| format!("(document): {e}"))?;
        Self::from_json(&value)
    }

    /// As [`from_json`](Self::from_json), with another simulator (tests).
    pub fn with_simulator(document: &Value, simulator: Simulator) -> Result<Self, String> {
        let doc: ProblemDocument = deserialize(document, "")?;
        if !doc.base.is_object() {
            return Err("base: must be a simulation document (an object)".into());
        }
        let variables = VariableSet::parse(&doc.variables, &doc.base)?;
        let objectives = ObjectiveList::parse(&doc.objectives, "objectives")?;
        let constraints = doc
            .constraints
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let field = format!("constraints[{i}]");
                let parsed: ConstraintDocument = deserialize(c, &field)?;
                Constraint::validate(parsed, &field, &objectives)
            })
            .collect::<Result<Vec<_>, String>>()?;
        let mut algorithm = doc.algorithm;
        let initial = match algorithm.remove("initial") {
            None => Vec::new(),
            Some(Value::Array(entries)) => entries
                .iter()
                .enumerate()
                .map(|(i, entry)| {
                    variables.point_from_named(entry, &format!("algorithm.initial[{i}]"))
                })
                .collect::<Result<_, _>>()?,
            Some(_) => return Err("algorithm.initial: must be a list of designs".into()),
        };
        let problem = Self {
            base: doc.base,
            variables,
            objectives,
            constraints,
            algorithm,
            initial,
            simulator,
            documents: DocumentPool::default(),
        };
        problem.trial()?;
        Ok(problem)
    }

    /// Simulates the centre of the design space; input errors are fatal, a failed solve is not
    /// (other designs may well solve).
    fn trial(&self) -> Result<(), String> {
        match self.simulate(&self.variables.centre()) {
            Err(SimulationFailure::Input { path, message }) => Err(self.trace(&path, &message)),
            _ => Ok(()),
        }
    }

    /// Maps a model error path back to the problem document: objectives are set verbatim, so
    /// their paths already match; a field set by a variable names the variable; others are in base.
    fn trace(&self, path: &str, message: &str) -> String {
        if path.starts_with("objectives") {
            return format!("{path}: {message}");
        }
        for (i, pointers) in self.variables.pointers.iter().enumerate() {
            if let Some(pointer) = pointers.iter().find(|p| dotted_path(p) == path) {
                return format!("variables[{i}] ({pointer}): {message}");
            }
        }
        format!("base.{path}: {message}")
    }

    /// The complete simulation document of a design.
    pub fn document(&self, x: &[f64]) -> Result<Value, String> {
        let mut document = self.base.clone();
        self.variables.apply(x, &mut document)?;
        document["objectives"] = self.objectives.specs.clone();
        Ok(document)
    }

    fn simulate(&self, x: &[f64]) -> Result<SimulatedDesign, SimulationFailure> {
        // As `document(x)`, on a pooled copy of the base: every pointer is overwritten each time.
        self.documents.with(
            || self.base.clone(),
            |document| {
                self.variables.apply(x, document).map_err(SimulationFailure::Solve)?;
                document["objectives"] = self.objectives.specs.clone();
                (self.simulator)(document)
            },
        )
    }

    /// Objective kinds in order (`shape`, `cost`, `work`).
    pub fn objective_kinds(&self) -> &[String] {
        &self.objectives.kinds
    }

    /// `{"name": value}` of a point.
    pub fn named_variables(&self, x: &[f64]) -> Map<String, Value> {
        self.variables.named(x)
    }

    /// A flat point from a design given by name (`field` names it in errors).
    pub fn point_from_named(&self, named: &Value, field: &str) -> Result<Vec<f64>, String> {
        self.variables.point_from_named(named, field)
    }

    /// Simulates a design again for its report (tip, shape, objectives by name).
    pub fn report(&self, x: &[f64]) -> Result<DesignReport, String> {
        let design = self.simulate(x).map_err(|f| self.describe(f))?;
        let values = design.objective_values(&self.objectives.kinds)?;
        let mut constraints = Vec::new();
        for c in &self.constraints {
            c.evaluate(&design, &mut constraints)?;
        }
        Ok(DesignReport {
            variables: self.variables.named(x),
            objectives: self
                .objectives
                .kinds
                .iter()
                .cloned()
                .zip(values.into_iter().map(Value::from))
                .collect(),
            constraints,
            tip: design.tip,
            shape: design.shape,
        })
    }

    fn describe(&self, failure: SimulationFailure) -> String {
        match failure {
            SimulationFailure::Input { path, message } => self.trace(&path, &message),
            SimulationFailure::Solve(reason) => reason,
        }
    }
}

impl optim::Problem for DesignProblem {
    fn variables(&self) -> &[Variable] {
        &self.variables.variables
    }

    fn objective_count(&self) -> usize {
        self.objectives.kinds.len()
    }

    fn constraint_count(&self) -> usize {
        self.constraints.iter().map(Constraint::width).sum()
    }

    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, String> {
        let design = self.simulate(x).map_err(|f| self.describe(f))?;
        let objectives = design.objective_values(&self.objectives.kinds)?;
        let mut constraints = Vec::with_capacity(self.constraint_count());
        for c in &self.constraints {
            c.evaluate(&design, &mut constraints)?;
        }
        Ok(Evaluation { objectives, constraints })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::simulation::Tip;
    use crate::optim::Problem;
    use serde_json::json;

    /// An analytic stand-in for the model: tip x = total length, shape objective = remanence²,
    /// cost = remanence; refuses a negative length the way the model would.
    fn fake(document: &Value) -> Result<SimulatedDesign, SimulationFailure> {
        let segments = document["beam"]["segments"].as_array().unwrap();
        for (i, s) in segments.iter().enumerate() {
            if s["length"].as_f64().unwrap() < 0.0 {
                return Err(SimulationFailure::Input {
                    path: format!("beam.segments[{i}].length"),
                    message: "must be ≥ 0".into(),
                });
            }
        }
        if document["objectives"][0].get("target") == Some(&json!({"points": [[0, 0], [1, 0]]})) {
            return Err(SimulationFailure::Input {
                path: "objectives[0].target".into(),
                message: "the target is 1 m long, the beam 0.03 m".into(),
            });
        }
        let m = document["beam"]["segments"][1]["remanence"].as_f64().unwrap();
        if m > 0.55 {
            return Err(SimulationFailure::Solve("no equilibrium at stage 1".into()));
        }
        let length: f64 = segments.iter().map(|s| s["length"].as_f64().unwrap()).sum();
        Ok(SimulatedDesign {
            tip: Tip { x: length, z: 0.0, angle_deg: 0.0 },
            shape: vec![[0.0, 0.0], [length, 0.0]],
            objectives: [
                ("shape".to_string(), Some(m * m)),
                ("cost".to_string(), Some(m)),
                ("work".to_string(), None),
            ]
            .into_iter()
            .collect(),
        })
    }

    fn document() -> Value {
        json!({
            "base": {"beam": {"segments": [{"length": 0.015}, {"length": 0.015, "remanence": 0.3}]}},
            "variables": [
                {"name": "M", "path": "/beam/segments/1/remanence", "min": 0, "max": 0.6},
                {"name": "lengths", "simplex": ["/beam/segments/0/length", "/beam/segments/1/length"],
                 "total": 0.03, "min_fraction": 0.1}
            ],
            "objectives": [{"kind": "cost"}, {"kind": "shape", "target": "m-shape"}],
            "algorithm": {"population": 8, "initial": [{"M": 0.2, "lengths": [1, 1]}]}
        })
    }

    #[test]
    fn evaluates_in_the_problem_objective_order() {
        let problem = DesignProblem::with_simulator(&document(), fake).unwrap();
        assert_eq!(problem.objective_kinds(), ["cost", "shape"]);
        assert_eq!(problem.initial, vec![vec![0.2, 0.015, 0.015]]);
        assert_eq!(problem.algorithm.get("population"), Some(&json!(8)));
        let e = problem.evaluate(&[0.5, 0.01, 0.02]).unwrap();
        assert_eq!(e.objectives, vec![0.5, 0.25]);
        let report = problem.report(&[0.5, 0.01, 0.02]).unwrap();
        assert_eq!(report.tip.x, 0.03);
        assert_eq!(Value::Object(report.objectives), json!({"cost": 0.5, "shape": 0.25}));
    }

    #[test]
    fn failed_and_invalid_designs_are_errors_for_the_optimiser() {
        let problem = DesignProblem::with_simulator(&document(), fake).unwrap();
        assert_eq!(
            problem.evaluate(&[0.58, 0.015, 0.015]).unwrap_err(),
            "no equilibrium at stage 1"
        );
        let err = problem.evaluate(&[0.3, -0.01, 0.04]).unwrap_err();
        assert_eq!(err, "variables[1] (/beam/segments/0/length): must be ≥ 0");
    }

    #[test]
    fn an_objective_the_model_did_not_compute_fails_the_evaluation() {
        let mut doc = document();
        doc["objectives"] = json!([{"kind": "work"}]);
        let problem = DesignProblem::with_simulator(&doc, fake).unwrap();
        assert_eq!(
            problem.evaluate(&[0.3, 0.015, 0.015]).unwrap_err(),
            "the simulation did not compute objective work"
        );
    }

    #[test]
    fn the_trial_simulation_surfaces_model_input_errors_with_their_path() {
        let mut doc = document();
        doc["objectives"] = json!([{"kind": "shape", "target": {"points": [[0, 0], [1, 0]]}}]);
        let err = DesignProblem::with_simulator(&doc, fake).unwrap_err();
        assert_eq!(err, "objectives[0].target: the target is 1 m long, the beam 0.03 m");
        let mut doc = document();
        doc["base"]["beam"]["segments"][0]["length"] = json!(-1.0);
        doc["variables"].as_array_mut().unwrap().pop();
        doc["algorithm"] = json!({});
        let err = DesignProblem::with_simulator(&doc, fake).unwrap_err();
        assert_eq!(err, "base.beam.segments[0].length: must be ≥ 0");
    }

    #[test]
    fn unknown_fields_are_rejected() {
        let mut doc = document();
        doc["objective"] = json!([]);
        let err = DesignProblem::with_simulator(&doc, fake).unwrap_err();
        assert!(
            err.starts_with("objective: unknown field `objective`")
                || err.contains("unknown field `objective`"),
            "{err}"
        );
    }
}
