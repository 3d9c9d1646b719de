//! The sweep document (documents.md, "Sweep document"): axes over numbers of a base simulation,
//! whose Cartesian product is evaluated in parallel; every design's objectives, with the
//! non-dominated ones marked.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use super::error::Error;
use super::objectives::ObjectiveList;
use super::pointer::{dotted_path, resolve_number, write_number, PointerError};
use super::simulation::{
    simulate_with_model, validate_with_model, SimulatedDesign, SimulationFailure, Simulator, Tip,
    Validator,
};
use super::variables::deserialize;
use crate::cancel::CancelToken;
use crate::limits::Limits;
use crate::pareto::dominates;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepDocument {
    base: Value,
    axes: Vec<Value>,
    objectives: Vec<Value>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct AxisDocument {
    name: String,
    paths: Vec<String>,
    /// A number sets every path; a list sets each path to its own entry.
    values: Vec<Value>,
    /// Display names of the values (legends, design labels); default: the values as written.
    #[serde(default)]
    labels: Option<Vec<String>>,
}

/// A validated axis: for each value, the numbers to write at its paths.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Axis {
    pub name: String,
    pub paths: Vec<String>,
    /// The values as written in the document.
    pub values: Vec<Value>,
    pub labels: Vec<String>,
    #[serde(skip)]
    numbers: Vec<Vec<f64>>,
}

/// A validated sweep.
#[derive(Debug, Clone)]
pub struct Sweep {
    base: Value,
    pub axes: Vec<Axis>,
    objectives: ObjectiveList,
    simulator: Simulator,
}

/// One design of the grid.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepDesign {
    /// Index of the value on each axis.
    pub index: Vec<usize>,
    /// `{"axis": value as written}`.
    pub values: Map<String, Value>,
    /// `axis=label` joined by spaces, e.g. `M=0.6 Yp=0.1 upsilon=3`.
    pub label: String,
    /// Objective values by kind; absent when the simulation failed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub objectives: Option<Map<String, Value>>,
    pub non_dominated: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub failure: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tip: Option<Tip>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shape: Option<Vec<[f64; 2]>>,
    /// Objective values in the sweep's order (for sorting and plotting).
    #[serde(skip)]
    pub objective_values: Option<Vec<f64>>,
}

/// How far a sweep has come.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct SweepProgress {
    pub done: usize,
    pub total: usize,
    pub failures: usize,
}

/// The sweep's result document.
#[derive(Debug, Clone, Serialize)]
pub struct SweepResult {
    pub objectives: Vec<String>,
    pub axes: Vec<Axis>,
    pub designs: Vec<SweepDesign>,
    pub evaluated: usize,
    pub failed: usize,
    pub elapsed_seconds: f64,
}

impl Sweep {
    /// Parses and validates a sweep document under the default [`Limits`].
    pub fn from_json(document: &Value) -> Result<Self, Error> {
        Self::from_json_with(document, &Limits::default())
    }

    /// Parses and validates a sweep document under `limits`: at most `limits.sweep_designs`
    /// designs, and every value of every axis accepted by the model (with the other axes at
    /// their first value), so that a bad value surfaces before the sweep runs.
    pub fn from_json_with(document: &Value, limits: &Limits) -> Result<Self, Error> {
        Self::build(document, simulate_with_model, Some(validate_with_model), limits)
    }

    pub fn from_text(text: &str) -> Result<Self, Error> {
        let value: Value =
            serde_json::from_str(text).map_err(|e| Error::input("(document)", e.to_string()))?;
        Self::from_json(&value)
    }

    /// As [`from_json`](Self::from_json), with another simulator (tests); designs are checked by
    /// simulating them.
    pub fn with_simulator(document: &Value, simulator: Simulator) -> Result<Self, Error> {
        Self::build(document, simulator, None, &Limits::default())
    }

    fn build(
        document: &Value,
        simulator: Simulator,
        validator: Option<Validator>,
        limits: &Limits,
    ) -> Result<Self, Error> {
        let doc: SweepDocument = deserialize(document, "")?;
        if !doc.base.is_object() {
            return Err(Error::input("base", "must be a simulation document (an object)"));
        }
        if doc.axes.is_empty() {
            return Err(Error::input("axes", "at least one axis is needed"));
        }
        let objectives = ObjectiveList::parse(&doc.objectives, "objectives")?;
        let mut axes: Vec<Axis> = Vec::with_capacity(doc.axes.len());
        for (i, axis) in doc.axes.iter().enumerate() {
            let axis = parse_axis(axis, &doc.base, &format!("axes[{i}]"))?;
            if axes.iter().any(|a| a.name == axis.name) {
                return Err(Error::input(
                    format!("axes[{i}].name"),
                    format!("{:?} is used by another axis", axis.name),
                ));
            }
            if let Some(p) = axis.paths.iter().find(|p| axes.iter().any(|a| a.paths.contains(p))) {
                return Err(Error::input(
                    format!("axes[{i}].paths"),
                    format!("{p} is already set by another axis"),
                ));
            }
            axes.push(axis);
        }
        let size = axes.iter().fold(1u64, |n, a| n.saturating_mul(a.values.len() as u64));
        if size > limits.sweep_designs {
            return Err(Error::limit(
                "axes",
                format!(
                    "at most {} designs (got {size}, the product of the axes' value counts)",
                    limits.sweep_designs
                ),
            ));
        }
        let sweep = Self { base: doc.base, axes, objectives, simulator };
        let first = vec![0; sweep.axes.len()];
        sweep.check_design(&first, " (in the first design)", validator, limits)?;
        for (i, axis) in sweep.axes.iter().enumerate() {
            for k in 1..axis.values.len() {
                let mut index = first.clone();
                index[i] = k;
                let at =
                    format!(" (at axes[{i}].values[{k}], the other axes at their first value)");
                sweep.check_design(&index, &at, validator, limits)?;
            }
        }
        Ok(sweep)
    }

    /// Checks the design at `index` with the model's validation (or, in tests, by simulating
    /// it); only input errors are fatal.
    fn check_design(
        &self,
        index: &[usize],
        at: &str,
        validator: Option<Validator>,
        limits: &Limits,
    ) -> Result<(), Error> {
        let document =
            self.document(index).map_err(|e| Error::input("(document)", e.to_string()))?;
        let outcome = match validator {
            Some(validate) => validate(&document, limits),
            None => (self.simulator)(&document, &CancelToken::default()).map(|_| ()),
        };
        match outcome {
            Err(SimulationFailure::Input { path, message }) => {
                Err(Error::input(self.trace_field(&path), format!("{message}{at}")))
            }
            Err(SimulationFailure::Limit { path, message }) => {
                Err(Error::limit(self.trace_field(&path), format!("{message}{at}")))
            }
            _ => Ok(()),
        }
    }

    /// Number of designs in the grid.
    pub fn size(&self) -> usize {
        self.axes.iter().fold(1usize, |n, a| n.saturating_mul(a.values.len()))
    }

    pub fn objective_kinds(&self) -> &[String] {
        &self.objectives.kinds
    }

    /// Evaluates every design of the grid on rayon's pool; designs come back in grid order (the
    /// last axis varying fastest).
    pub fn run(&self) -> SweepResult {
        self.run_with(|_| {}, &CancelToken::default()).expect("never cancelled")
    }

    /// As [`run`](Self::run), in batches: `progress` sees the counts after each batch, and a
    /// raised `cancel` stops the solves under way and returns `None`. The result does not depend
    /// on the batch size or the number of threads.
    ///
    /// Memory stays bounded by the front, not the grid: a design's shape is kept only while no
    /// design evaluated so far dominates it, so the result has the shapes of the non-dominated
    /// designs (any other shape is one simulation of [`document`](Self::document) away).
    pub fn run_with(
        &self,
        mut progress: impl FnMut(SweepProgress),
        cancel: &CancelToken,
    ) -> Option<SweepResult> {
        let started = std::time::Instant::now();
        let total = self.size();
        let batch = (rayon::current_num_threads() * 8).max(1);
        let mut designs: Vec<SweepDesign> = Vec::with_capacity(total);
        let mut failures = 0;
        let mut front_so_far: Vec<usize> = Vec::new();
        for first in (0..total).step_by(batch) {
            let end = (first + batch).min(total);
            let done: Vec<SweepDesign> = (first..end)
                .into_par_iter()
                .map(|k| self.evaluate(&self.grid_index(k), cancel))
                .collect();
            if cancel.is_cancelled() {
                return None;
            }
            failures += done.iter().filter(|d| d.failure.is_some()).count();
            designs.extend(done);
            for k in first..end {
                keep_shape_if_non_dominated(&mut designs, &mut front_so_far, k);
            }
            progress(SweepProgress { done: designs.len(), total, failures });
        }
        mark_non_dominated(&mut designs);
        Some(SweepResult {
            objectives: self.objectives.kinds.clone(),
            axes: self.axes.clone(),
            evaluated: designs.len(),
            failed: failures,
            designs,
            elapsed_seconds: started.elapsed().as_secs_f64(),
        })
    }

    fn grid_index(&self, mut k: usize) -> Vec<usize> {
        let mut index = vec![0; self.axes.len()];
        for (slot, axis) in index.iter_mut().zip(&self.axes).rev() {
            *slot = k % axis.values.len();
            k /= axis.values.len();
        }
        index
    }

    /// The complete simulation document of the design at `index`.
    pub fn document(&self, index: &[usize]) -> Result<Value, PointerError> {
        let mut document = self.base.clone();
        for (axis, &i) in self.axes.iter().zip(index) {
            for (path, value) in axis.paths.iter().zip(&axis.numbers[i]) {
                write_number(&mut document, path, *value)?;
            }
        }
        document["objectives"] = self.objectives.specs.clone();
        Ok(document)
    }

    /// The shape of the design at `index`, simulated again (a result keeps the shapes of its
    /// non-dominated designs only).
    pub fn shape_of(&self, index: &[usize]) -> Result<Vec<[f64; 2]>, String> {
        self.simulate(index, &CancelToken::default()).map(|d| d.shape).map_err(|f| f.to_string())
    }

    fn simulate(
        &self,
        index: &[usize],
        cancel: &CancelToken,
    ) -> Result<SimulatedDesign, SimulationFailure> {
        let document = self.document(index).map_err(|e| SimulationFailure::Solve(e.to_string()))?;
        (self.simulator)(&document, cancel)
    }

    fn evaluate(&self, index: &[usize], cancel: &CancelToken) -> SweepDesign {
        let values = self
            .axes
            .iter()
            .zip(index)
            .map(|(a, &i)| (a.name.clone(), a.values[i].clone()))
            .collect();
        let label = self
            .axes
            .iter()
            .zip(index)
            .map(|(a, &i)| format!("{}={}", a.name, a.labels[i]))
            .collect::<Vec<_>>();
        let mut design = SweepDesign {
            index: index.to_vec(),
            values,
            label: label.join(" "),
            objectives: None,
            non_dominated: false,
            failure: None,
            tip: None,
            shape: None,
            objective_values: None,
        };
        let outcome = self.simulate(index, cancel).map_err(|f| match f {
            SimulationFailure::Input { path, message }
            | SimulationFailure::Limit { path, message } => self.trace(&path, &message),
            SimulationFailure::Solve(reason) => reason,
        });
        match outcome.and_then(|d| d.objective_values(&self.objectives.kinds).map(|v| (d, v))) {
            Ok((simulated, objective_values)) => {
                design.objectives = Some(
                    self.objectives
                        .kinds
                        .iter()
                        .cloned()
                        .zip(objective_values.iter().map(|&v| Value::from(v)))
                        .collect(),
                );
                design.objective_values = Some(objective_values);
                design.tip = Some(simulated.tip);
                design.shape = Some(simulated.shape);
            }
            Err(reason) => design.failure = Some(reason),
        }
        design
    }

    fn trace_field(&self, path: &str) -> String {
        if path.starts_with("objectives") {
            return path.to_string();
        }
        for (i, axis) in self.axes.iter().enumerate() {
            if let Some(p) = axis.paths.iter().find(|p| dotted_path(p) == path) {
                return format!("axes[{i}] ({p})");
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
}

fn parse_axis(document: &Value, base: &Value, field: &str) -> Result<Axis, Error> {
    let doc: AxisDocument = deserialize(document, field)?;
    if doc.paths.is_empty() {
        return Err(Error::input(format!("{field}.paths"), "at least one path is needed"));
    }
    if doc.values.is_empty() {
        return Err(Error::input(format!("{field}.values"), "at least one value is needed"));
    }
    for (k, path) in doc.paths.iter().enumerate() {
        resolve_number(base, path)
            .map_err(|e| Error::input(format!("{field}.paths[{k}]"), e.to_string()))?;
    }
    let mut numbers = Vec::with_capacity(doc.values.len());
    for (k, value) in doc.values.iter().enumerate() {
        let entry = match value {
            Value::Number(n) => vec![n.as_f64().unwrap_or(f64::NAN); doc.paths.len()],
            Value::Array(list) => {
                if list.len() != doc.paths.len() {
                    return Err(Error::input(
                        format!("{field}.values[{k}]"),
                        format!("has {} entries for {} paths", list.len(), doc.paths.len()),
                    ));
                }
                list.iter()
                    .map(|v| {
                        v.as_f64().ok_or_else(|| {
                            Error::input(format!("{field}.values[{k}]"), "entries must be numbers")
                        })
                    })
                    .collect::<Result<_, _>>()?
            }
            _ => {
                return Err(Error::input(
                    format!("{field}.values[{k}]"),
                    "must be a number or a list of numbers",
                ))
            }
        };
        if entry.iter().any(|v| !v.is_finite()) {
            return Err(Error::input(format!("{field}.values[{k}]"), "must be finite"));
        }
        numbers.push(entry);
    }
    let labels = match doc.labels {
        Some(labels) if labels.len() != doc.values.len() => {
            return Err(Error::input(
                format!("{field}.labels"),
                format!("has {} labels for {} values", labels.len(), doc.values.len()),
            ))
        }
        Some(labels) => labels,
        None => doc.values.iter().map(Value::to_string).collect(),
    };
    Ok(Axis { name: doc.name, paths: doc.paths, values: doc.values, labels, numbers })
}

/// Updates the non-dominated designs so far with design `k`: the shape of a dominated design is
/// dropped, whether `k` is dominated or dominates some of them.
fn keep_shape_if_non_dominated(designs: &mut [SweepDesign], front: &mut Vec<usize>, k: usize) {
    fn values(design: &SweepDesign) -> &[f64] {
        design.objective_values.as_deref().unwrap_or_default()
    }
    if designs[k].objective_values.is_none() {
        return;
    }
    if front.iter().any(|&j| dominates(values(&designs[j]), values(&designs[k]))) {
        designs[k].shape = None;
        return;
    }
    let mut kept = Vec::with_capacity(front.len() + 1);
    for &j in front.iter() {
        if dominates(values(&designs[k]), values(&designs[j])) {
            designs[j].shape = None;
        } else {
            kept.push(j);
        }
    }
    kept.push(k);
    *front = kept;
}

/// Marks the designs no other successful design dominates (all objectives ≤, one <). Designs
/// are visited in lexicographic order of their objectives, so a design can only be dominated by
/// one visited before it, and only the non-dominated ones so far need comparing: O(n log n + n·f)
/// for a front of f designs, not O(n²) (a sweep may hold a million designs).
fn mark_non_dominated(designs: &mut [SweepDesign]) {
    let mut order: Vec<usize> =
        (0..designs.len()).filter(|&i| designs[i].objective_values.is_some()).collect();
    let values = |i: usize| designs[i].objective_values.as_deref().unwrap_or_default();
    order.sort_by(|&a, &b| {
        values(a)
            .iter()
            .zip(values(b))
            .map(|(x, y)| x.total_cmp(y))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let mut front: Vec<usize> = Vec::new();
    for &i in &order {
        if !front.iter().any(|&j| dominates(values(j), values(i))) {
            front.push(i);
        }
    }
    for i in front {
        designs[i].non_dominated = true;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    /// Stand-in model: shape = (a − 1)², cost = a + b; b = 3 fails to solve.
    fn fake(document: &Value, _: &CancelToken) -> Result<SimulatedDesign, SimulationFailure> {
        let a = document["a"].as_f64().unwrap();
        let b = document["b"][0].as_f64().unwrap();
        if b == 3.0 {
            return Err(SimulationFailure::Solve("no equilibrium".into()));
        }
        Ok(SimulatedDesign {
            tip: Tip { x: a, z: b, angle_deg: 0.0 },
            shape: vec![[0.0, 0.0]],
            objectives: [
                ("shape".to_string(), Some((a - 1.0).powi(2))),
                ("cost".to_string(), Some(a + b)),
            ]
            .into_iter()
            .collect(),
        })
    }

    fn document() -> Value {
        json!({
            "base": {"a": 0.0, "b": [0.0, 0.0]},
            "axes": [
                {"name": "a", "paths": ["/a"], "values": [0, 1, 2]},
                {"name": "b", "paths": ["/b/0", "/b/1"], "values": [[0, 5], 1, [3, 3]], "labels": ["zero", "one", "three"]}
            ],
            "objectives": [{"kind": "shape"}, {"kind": "cost"}]
        })
    }

    #[test]
    fn evaluates_the_cartesian_product_and_marks_the_front() {
        let sweep = Sweep::with_simulator(&document(), fake).unwrap();
        assert_eq!(sweep.size(), 9);
        let result = sweep.run();
        assert_eq!(result.designs.len(), 9);
        assert_eq!(result.failed, 3);
        assert_eq!(result.designs[1].index, vec![0, 1]);
        assert_eq!(result.designs[1].label, "a=0 b=one");
        let front: Vec<&str> =
            result.designs.iter().filter(|d| d.non_dominated).map(|d| d.label.as_str()).collect();
        // (a=0,b=0): shape 1, cost 0; (a=1,b=0): shape 0, cost 1. Everything else is dominated.
        assert_eq!(front, ["a=0 b=zero", "a=1 b=zero"]);
        // Only the non-dominated designs keep their shapes.
        let shaped: Vec<&str> =
            result.designs.iter().filter(|d| d.shape.is_some()).map(|d| d.label.as_str()).collect();
        assert_eq!(shaped, front);
        // The figure rings exactly those two (plus the legend's ring).
        let svg = crate::design::figures::sweep_front(&result, None).unwrap();
        assert_eq!(svg.matches(r#"fill="none" stroke="black""#).count(), 2 + 1);
        assert_eq!(result.designs[2].failure.as_deref(), Some("no equilibrium"));
        assert!(!result.designs[2].non_dominated);
        let json = serde_json::to_value(&result).unwrap();
        assert_eq!(json["designs"][4]["values"], json!({"a": 1, "b": 1}));
        assert_eq!(json["designs"][4]["objectives"], json!({"shape": 0.0, "cost": 2.0}));
    }

    #[test]
    fn axis_errors_name_the_field() {
        let mut doc = document();
        doc["axes"][1]["values"][0] = json!([1, 2, 3]);
        assert_eq!(
            Sweep::with_simulator(&doc, fake).unwrap_err(),
            Error::input("axes[1].values[0]", "has 3 entries for 2 paths")
        );
        let mut doc = document();
        doc["axes"][0]["paths"][0] = json!("/c");
        assert_eq!(
            Sweep::with_simulator(&doc, fake).unwrap_err(),
            Error::input("axes[0].paths[0]", "/c does not resolve to a number in base")
        );
        let mut doc = document();
        doc["axes"][0]["steps"] = json!(3);
        let err = Sweep::with_simulator(&doc, fake).unwrap_err();
        assert_eq!(err.field(), Some("axes[0].steps"));
        assert!(err.message().starts_with("unknown field"), "{err}");
    }
}
