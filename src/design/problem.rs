//! The problem document (documents.md, "Problem document"): a base simulation, design variables
//! bound into it by JSON Pointer, objectives and optional constraints, and algorithm settings.
//! Validated once into a [`DesignProblem`], which is an [`optim::Problem`] whose evaluations are
//! model simulations.

use std::sync::Arc;

use serde::Deserialize;
use serde_json::{Map, Value};

use super::algorithm::TERMINATION_KEYS;
use super::documents::DocumentPool;
use super::error::Error;
use super::objectives::{Constraint, ConstraintDocument, ObjectiveList};
use super::pointer::{dotted_path, PointerError};
use super::simulation::{
    analyse_with_model, simulate_prepared, simulate_with_model, validate_with_model,
    SimulatedDesign, SimulationFailure, Simulator, Tip, Validator,
};
use super::uncertainty::{branch_change_probability, RobustPlan};
use super::variables::{deserialize, VariableSet};
use crate::cancel::CancelToken;
use crate::limits::Limits;
use crate::model::document::PreparedSimulation;
use crate::model::sensitivity::Sensitivities;
use crate::model::{self, SimulationResult};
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
    /// The statistics the objectives and constraints ask of `base.uncertainty`.
    robust: RobustPlan,
    /// The `algorithm` section without `initial`.
    pub algorithm: Map<String, Value>,
    /// `algorithm.initial` as flat points.
    pub initial: Vec<Vec<f64>>,
    simulator: Simulator,
    /// The base with the objectives, parsed once for the model (`None` with another simulator,
    /// or when a variable names a number the typed path does not write): evaluations then skip
    /// the JSON document.
    prepared: Option<Arc<PreparedSimulation>>,
    fingerprint: String,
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
    /// Parses and validates a problem document under the default [`Limits`].
    pub fn from_json(document: &Value) -> Result<Self, Error> {
        Self::from_json_with(document, &Limits::default())
    }

    /// Parses and validates a problem document under `limits`. Every design variable is checked
    /// at its bounds (each bound with the others at mid-range, each simplex member at its largest
    /// share), so a bound the model refuses surfaces now rather than in every evaluation.
    pub fn from_json_with(document: &Value, limits: &Limits) -> Result<Self, Error> {
        let mut problem =
            Self::build(document, simulate_with_model, Some(validate_with_model), limits)?;
        let mut base = problem.base.clone();
        base["objectives"] = problem.objectives.specs.clone();
        let pointers: Vec<String> = problem.variables.pointers.iter().flatten().cloned().collect();
        problem.prepared = PreparedSimulation::new(&base, &pointers).map(Arc::new);
        Ok(problem)
    }

    /// Parses a document given as text.
    pub fn from_text(text: &str) -> Result<Self, Error> {
        let value: Value =
            serde_json::from_str(text).map_err(|e| Error::input("(document)", e.to_string()))?;
        Self::from_json(&value)
    }

    /// As [`from_json`](Self::from_json), with another simulator (tests); designs are checked
    /// by simulating them.
    pub fn with_simulator(document: &Value, simulator: Simulator) -> Result<Self, Error> {
        Self::build(document, simulator, None, &Limits::default())
    }

    fn build(
        document: &Value,
        simulator: Simulator,
        validator: Option<Validator>,
        limits: &Limits,
    ) -> Result<Self, Error> {
        let doc: ProblemDocument = deserialize(document, "")?;
        if !doc.base.is_object() {
            return Err(Error::input("base", "must be a simulation document (an object)"));
        }
        let variables = VariableSet::parse(&doc.variables, &doc.base)?;
        let (objectives, statistics) =
            ObjectiveList::parse_with_statistics(&doc.objectives, "objectives")?;
        let constraints = doc
            .constraints
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let field = format!("constraints[{i}]");
                let parsed: ConstraintDocument = deserialize(c, &field)?;
                Constraint::validate(parsed, &field, &objectives)
            })
            .collect::<Result<Vec<_>, Error>>()?;
        let branch_bound = constraints.iter().position(Constraint::bounds_branch_change);
        let robust = RobustPlan { statistics, bounds_branch_change: branch_bound.is_some() };
        let bound_field = branch_bound.map(|i| format!("constraints[{i}]"));
        robust.check(&doc.base, bound_field.as_deref())?;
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
            Some(_) => return Err(Error::input("algorithm.initial", "must be a list of designs")),
        };
        let fingerprint = fingerprint(document);
        let problem = Self {
            base: doc.base,
            variables,
            objectives,
            constraints,
            robust,
            algorithm,
            initial,
            simulator,
            prepared: None,
            fingerprint,
            documents: DocumentPool::default(),
        };
        for x in problem.variables.extremes() {
            problem.check_design(&x, validator, limits)?;
        }
        for x in &problem.initial {
            problem.check_design(x, validator, limits)?;
        }
        Ok(problem)
    }

    /// Checks one design with the model's validation (or, in tests, by simulating it): input
    /// errors are fatal, a failed solve is not (other designs may well solve).
    fn check_design(
        &self,
        x: &[f64],
        validator: Option<Validator>,
        limits: &Limits,
    ) -> Result<(), Error> {
        let document = self.document(x).map_err(|e| Error::input("(document)", e.to_string()))?;
        let outcome = match validator {
            Some(validate) => validate(&document, limits),
            None => (self.simulator)(&document, &CancelToken::default()).map(|_| ()),
        };
        match outcome {
            Err(SimulationFailure::Input { path, message }) => {
                Err(Error::input(self.trace_field(&path), message))
            }
            Err(SimulationFailure::Limit { path, message }) => {
                Err(Error::limit(self.trace_field(&path), message))
            }
            _ => Ok(()),
        }
    }

    /// Maps a model error path back to the problem document: objectives are set verbatim, so
    /// their paths already match; a field set by a variable names the variable; others are in base.
    fn trace_field(&self, path: &str) -> String {
        if path.starts_with("objectives") {
            return path.to_string();
        }
        for (i, pointers) in self.variables.pointers.iter().enumerate() {
            if let Some(pointer) = pointers.iter().find(|p| dotted_path(p) == path) {
                return format!("variables[{i}] ({pointer})");
            }
        }
        if path == "(document)" {
            return "base".to_string();
        }
        format!("base.{path}")
    }

    fn trace(&self, path: &str, message: &str) -> String {
        format!("{}: {message}", self.trace_field(path))
    }

    /// The complete simulation document of a design.
    pub fn document(&self, x: &[f64]) -> Result<Value, PointerError> {
        let mut document = self.base.clone();
        self.variables.apply(x, &mut document)?;
        document["objectives"] = self.objectives.specs.clone();
        Ok(document)
    }

    #[cfg(test)]
    fn simulate(&self, x: &[f64]) -> Result<SimulatedDesign, SimulationFailure> {
        self.simulate_cancellable(x, &CancelToken::default())
    }

    fn simulate_cancellable(
        &self,
        x: &[f64],
        cancel: &CancelToken,
    ) -> Result<SimulatedDesign, SimulationFailure> {
        if let Some(prepared) = &self.prepared {
            self.variables.check(x).map_err(|e| SimulationFailure::Solve(e.to_string()))?;
            return simulate_prepared(prepared, x, cancel);
        }
        // As `document(x)`, on a pooled copy of the base: every pointer is overwritten each time.
        self.documents.with(
            || self.base.clone(),
            |document| {
                self.variables
                    .apply(x, document)
                    .map_err(|e| SimulationFailure::Solve(e.to_string()))?;
                document["objectives"] = self.objectives.specs.clone();
                (self.simulator)(document, cancel)
            },
        )
    }

    /// The simulation result of design `x` and the sensitivities of its outputs with respect to
    /// every variable's number, in the order of [`variable_pointers`](Self::variable_pointers)
    /// (`output.sensitivities` set to the variables' pointers): on the typed document when the
    /// problem has one, through the JSON document otherwise.
    pub fn simulate_with_sensitivities(
        &self,
        x: &[f64],
    ) -> Result<(SimulationResult, Sensitivities), String> {
        if let Some(prepared) = &self.prepared {
            self.variables.check(x).map_err(|e| e.to_string())?;
            return prepared
                .simulate_with_sensitivities(x, &Limits::default(), &CancelToken::default())
                .map_err(|e| e.to_string());
        }
        let pointers: Vec<String> = self.variables.pointers.iter().flatten().cloned().collect();
        let mut document = self.document(x).map_err(|e| e.to_string())?;
        if !document.get("output").is_some_and(Value::is_object) {
            document["output"] = Value::Object(Map::new());
        }
        document["output"]["sensitivities"] = Value::from(pointers.clone());
        let mut result = model::simulate_json(&document).map_err(|e| e.to_string())?;
        let by_pointer = result.sensitivities.take().unwrap_or_default();
        let derivatives = pointers
            .iter()
            .map(|p| by_pointer.get(p).copied().ok_or_else(|| format!("no derivatives for {p}")))
            .collect::<Result<Vec<_>, String>>()?;
        let conditioning =
            result.sensitivity_conditioning.take().ok_or("the simulation gave no conditioning")?;
        Ok((result, Sensitivities { derivatives, conditioning, final_shape: None }))
    }

    /// Objective kinds in order (`shape`, `cost`, `work`).
    pub fn objective_kinds(&self) -> &[String] {
        &self.objectives.kinds
    }

    /// The pointers of each variable (one for a real, one per member of a simplex), in order.
    pub fn variable_pointers(&self) -> &[Vec<String>] {
        &self.variables.pointers
    }

    /// `{"name": value}` of a point.
    pub fn named_variables(&self, x: &[f64]) -> Map<String, Value> {
        self.variables.named(x)
    }

    /// A flat point from a design given by name (`field` names it in errors).
    pub fn point_from_named(&self, named: &Value, field: &str) -> Result<Vec<f64>, Error> {
        self.variables.point_from_named(named, field)
    }

    /// Simulates a design again for its report (tip, shape, objectives by name).
    pub fn report(&self, x: &[f64]) -> Result<DesignReport, String> {
        let (design, Evaluation { objectives: values, constraints }) =
            self.outcome(x, &CancelToken::default())?;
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

    /// The design `x` simulated, and its objective and constraint values: nominal, or the
    /// statistics the problem asks of `base.uncertainty`.
    fn outcome(
        &self,
        x: &[f64],
        cancel: &CancelToken,
    ) -> Result<(SimulatedDesign, Evaluation), String> {
        if !self.robust.is_robust() {
            let design = self.simulate_cancellable(x, cancel).map_err(|f| self.describe(f))?;
            let objectives = design.objective_values(&self.objectives.kinds)?;
            let mut constraints = Vec::with_capacity(optim::Problem::constraint_count(self));
            for c in &self.constraints {
                c.evaluate(&design, &mut constraints)?;
            }
            return Ok((design, Evaluation { objectives, constraints }));
        }
        self.variables.check(x).map_err(|e| e.to_string())?;
        let document = self.document(x).map_err(|e| e.to_string())?;
        let (design, analysis) =
            analyse_with_model(&document, cancel).map_err(|f| self.describe(f))?;
        let nominal = design.objective_values(&self.objectives.kinds)?;
        let objectives = self
            .objectives
            .kinds
            .iter()
            .zip(&self.robust.statistics)
            .zip(nominal)
            .map(|((kind, statistic), nominal)| {
                let spread = analysis
                    .spreads
                    .get(kind.as_str())
                    .ok_or_else(|| format!("no draw gave objective {kind}"))?;
                Ok(statistic.of(nominal, spread))
            })
            .collect::<Result<Vec<f64>, String>>()?;
        let branch_change = if self.robust.bounds_branch_change {
            Some(branch_change_probability(&analysis)?)
        } else {
            None
        };
        let mut constraints = Vec::with_capacity(optim::Problem::constraint_count(self));
        for c in &self.constraints {
            c.evaluate_with(&design, branch_change, &mut constraints)?;
        }
        Ok((design, Evaluation { objectives, constraints }))
    }

    fn describe(&self, failure: SimulationFailure) -> String {
        match failure {
            SimulationFailure::Input { path, message }
            | SimulationFailure::Limit { path, message } => self.trace(&path, &message),
            SimulationFailure::Solve(reason) => reason,
        }
    }
}

/// The problem's fingerprint: SHA-256 (first 16 hex digits) of its document in canonical form
/// (object keys sorted, no whitespace) without the termination settings (`generations`,
/// `evaluations`, `time_limit_seconds`, `stall`, `termination`), which a resumed run may change.
fn fingerprint(document: &Value) -> String {
    use sha2::{Digest, Sha256};
    let mut document = document.clone();
    if let Some(algorithm) = document.get_mut("algorithm").and_then(Value::as_object_mut) {
        for key in TERMINATION_KEYS.iter().chain(&["termination"]) {
            algorithm.remove(*key);
        }
    }
    let mut text = String::new();
    canonical(&document, &mut text);
    let digest = Sha256::digest(text.as_bytes());
    digest.iter().take(8).map(|b| format!("{b:02x}")).collect()
}

/// JSON with object keys sorted, whatever the map's own order.
fn canonical(value: &Value, out: &mut String) {
    match value {
        Value::Object(map) => {
            let mut keys: Vec<&String> = map.keys().collect();
            keys.sort();
            out.push('{');
            for (k, key) in keys.into_iter().enumerate() {
                if k > 0 {
                    out.push(',');
                }
                out.push_str(&Value::String(key.clone()).to_string());
                out.push(':');
                canonical(&map[key], out);
            }
            out.push('}');
        }
        Value::Array(items) => {
            out.push('[');
            for (k, item) in items.iter().enumerate() {
                if k > 0 {
                    out.push(',');
                }
                canonical(item, out);
            }
            out.push(']');
        }
        scalar => out.push_str(&scalar.to_string()),
    }
}

impl optim::Problem for DesignProblem {
    fn fingerprint(&self) -> Option<String> {
        Some(self.fingerprint.clone())
    }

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
        self.evaluate_cancellable(x, &CancelToken::default())
    }

    /// The token reaches the solver's own limit checks: a cancelled run stops within one
    /// Newton iteration, not one evaluation.
    fn evaluate_cancellable(&self, x: &[f64], cancel: &CancelToken) -> Result<Evaluation, String> {
        self.outcome(x, cancel).map(|(_, evaluation)| evaluation)
    }

    /// The tip, as [`tip_outputs`] lays it out: what a front's design shows without simulating.
    fn evaluate_with_outputs(
        &self,
        x: &[f64],
        cancel: &CancelToken,
    ) -> Result<(Evaluation, Vec<f64>), String> {
        self.outcome(x, cancel).map(|(design, evaluation)| (evaluation, tip_outputs(&design.tip)))
    }
}

/// The outputs a design problem keeps with each evaluated design: its tip `[x, z, angle_deg]`
/// (the layout [`tip_from_outputs`] reads).
pub fn tip_outputs(tip: &Tip) -> Vec<f64> {
    vec![tip.x, tip.z, tip.angle_deg]
}

/// The tip kept in a design's outputs, if they hold one.
pub fn tip_from_outputs(outputs: &[f64]) -> Option<Tip> {
    match *outputs {
        [x, z, angle_deg] => Some(Tip { x, z, angle_deg }),
        _ => None,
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
    fn fake(document: &Value, _: &CancelToken) -> Result<SimulatedDesign, SimulationFailure> {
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
        assert_eq!(
            err,
            Error::input("objectives[0].target", "the target is 1 m long, the beam 0.03 m")
        );
        let mut doc = document();
        doc["base"]["beam"]["segments"][0]["length"] = json!(-1.0);
        doc["variables"].as_array_mut().unwrap().pop();
        doc["algorithm"] = json!({});
        let err = DesignProblem::with_simulator(&doc, fake).unwrap_err();
        assert_eq!(err, Error::input("base.beam.segments[0].length", "must be ≥ 0"));
    }

    #[test]
    fn unknown_fields_are_rejected() {
        let mut doc = document();
        doc["objective"] = json!([]);
        let err = DesignProblem::with_simulator(&doc, fake).unwrap_err();
        assert_eq!(err.field(), Some("objective"), "{err}");
        assert!(err.message().starts_with("unknown field `objective`"), "{err}");
    }

    #[test]
    fn the_model_evaluates_the_typed_document_exactly_as_the_json_one() {
        let text = include_str!("../../examples/m-shape.json");
        let doc: Value = serde_json::from_str(text).unwrap();
        let typed = DesignProblem::from_json(&doc).unwrap();
        assert!(typed.prepared.is_some(), "the M-shape's variables are all typed");
        let json_path = DesignProblem::with_simulator(&doc, simulate_with_model).unwrap();
        assert!(json_path.prepared.is_none());
        let centre = typed.variables.centre();
        let mut corner = centre.clone();
        corner[0] = 0.6;
        for x in [centre, corner] {
            assert_eq!(typed.simulate(&x), json_path.simulate(&x));
        }
        let wrong_width = typed.simulate(&[0.1]).unwrap_err();
        assert_eq!(wrong_width, json_path.simulate(&[0.1]).unwrap_err());
    }

    #[test]
    fn sensitivities_of_the_typed_document_are_those_of_the_json_one() {
        let text = include_str!("../../examples/m-shape.json");
        let doc: Value = serde_json::from_str(text).unwrap();
        let typed = DesignProblem::from_json(&doc).unwrap();
        let json_path = DesignProblem::with_simulator(&doc, simulate_with_model).unwrap();
        let x = typed.variables.centre();
        let (typed_result, from_typed) = typed.simulate_with_sensitivities(&x).unwrap();
        let (json_result, from_json) = json_path.simulate_with_sensitivities(&x).unwrap();
        assert_eq!(from_typed.derivatives.len(), 12, "every variable's pointer");
        assert_eq!(from_typed.derivatives, from_json.derivatives);
        assert_eq!(from_typed.conditioning, from_json.conditioning);
        assert_eq!(typed_result.objectives, json_result.objectives);
        assert_eq!(typed_result.shape, json_result.shape);
        let wrong_width = typed.simulate_with_sensitivities(&[0.1]).unwrap_err();
        assert_eq!(wrong_width, json_path.simulate_with_sensitivities(&[0.1]).unwrap_err());
    }
}
