//! Robust design: the statistics of one design when the fabricated beam scatters around the
//! designed one (documents.md, "Uncertainty"; docs/robust-design.md).
//!
//! The document's `uncertainty` block names inputs by JSON pointer, each with a distribution
//! around the document's own value ([`document`], [`distribution`]). Two estimators:
//! - first order: mean = nominal, variance gᵀΣg from the adjoint sensitivities of the nominal
//!   solve (one solve with one contraction per input);
//! - sampling: Latin-hypercube draws ([`draws`]) solved in parallel on rayon, each draw's
//!   result placed by its index, so that the answer depends on the seed only; the branch census
//!   compares every draw's events and stability with the nominal's.
//!
//! Either way the contributions are each input's share of gᵀΣg, where the sensitivities exist.

mod distribution;
pub mod document;
mod draws;
mod normal;
mod statistics;

use std::collections::BTreeMap;
use std::sync::Arc;

use rayon::prelude::*;
use serde::Serialize;
use serde_json::Value;

pub use distribution::{Distribution, Scale};
pub use document::{Method, UncertainInput, Uncertainty, UncertaintyDocument};
pub use draws::Sequence;
pub use statistics::{quantile_key, Spread, StandardErrors, Statistic};

use crate::cancel::CancelToken;
use crate::limits::Limits;
use crate::model::document::{PreparedSimulation, Simulation};
use crate::model::error::{Error, InputError, SolveErrorKind};
use crate::model::sensitivity::{parameter_of_pointer, request_for, OutputDerivatives, Request};
use crate::model::simulate::{self, SimulationResult};
use crate::model::solve::EventKind;

/// The outputs the statistics cover, by name: the tip, then the objectives.
pub const OUTPUTS: [&str; 6] = ["tip.x", "tip.z", "tip.angle_deg", "shape", "cost", "work"];

/// Distinct failure reasons kept in a result.
const MAX_FAILURE_REASONS: usize = 5;

/// What an analysis found, with every draw's value kept so that any statistic can be read.
#[derive(Debug, Clone, PartialEq)]
pub struct Analysis {
    pub method: Method,
    /// By output name ([`OUTPUTS`]); an output the document does not compute, or that no draw
    /// gave, is absent.
    pub spreads: BTreeMap<&'static str, Spread>,
    /// First order alongside sampling, where the sensitivities exist.
    pub first_order: Option<BTreeMap<&'static str, Spread>>,
    /// Output → input name → share of gᵀΣg.
    pub contributions: BTreeMap<&'static str, BTreeMap<String, f64>>,
    /// Sampling only.
    pub census: Option<Census>,
}

/// The sampling's branch census.
#[derive(Debug, Clone, PartialEq)]
pub struct Census {
    pub samples: usize,
    /// Draws that did not solve (also branch changes).
    pub failed: usize,
    /// Draws that ended on another branch than the nominal, failed ones included.
    pub branch_changes: usize,
    /// The first few distinct reasons of failed draws.
    pub failures: Vec<String>,
}

impl Census {
    pub fn branch_change_probability(&self) -> f64 {
        self.branch_changes as f64 / self.samples as f64
    }
}

/// The result document's `uncertainty` block.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct UncertaintyResult {
    pub method: Value,
    /// `x`, `z`, `angle_deg`.
    pub tip: BTreeMap<String, Statistic>,
    pub objectives: BTreeMap<String, Statistic>,
    /// Sampling only (`null` for first order, which sees no branch).
    pub branch_change_probability: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub branch_change_standard_error: Option<f64>,
    pub contributions: BTreeMap<String, BTreeMap<String, f64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub failed: Option<usize>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub failures: Vec<String>,
    /// With sampling: the first-order statistics of the same inputs, to compare.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub first_order: Option<FirstOrderSummary>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FirstOrderSummary {
    pub tip: BTreeMap<String, Statistic>,
    pub objectives: BTreeMap<String, Statistic>,
}

impl Analysis {
    /// The block of the result document, quantiles at `levels`.
    pub fn to_result(&self, levels: &[f64]) -> UncertaintyResult {
        let (tip, objectives) = split(&self.spreads, levels);
        let census = self.census.as_ref();
        let probability = census.map(Census::branch_change_probability);
        UncertaintyResult {
            method: self.method.to_json(),
            tip,
            objectives,
            branch_change_probability: probability,
            branch_change_standard_error: census
                .zip(probability)
                .map(|(c, p)| (p * (1.0 - p) / c.samples as f64).sqrt()),
            contributions: self
                .contributions
                .iter()
                .map(|(output, shares)| (output.to_string(), shares.clone()))
                .collect(),
            failed: census.map(|c| c.failed),
            failures: census.map(|c| c.failures.clone()).unwrap_or_default(),
            first_order: self.first_order.as_ref().map(|spreads| {
                let (tip, objectives) = split(spreads, levels);
                FirstOrderSummary { tip, objectives }
            }),
        }
    }
}

/// Tip statistics (keyed `x`, `z`, `angle_deg`) and objective statistics.
fn split(
    spreads: &BTreeMap<&'static str, Spread>,
    levels: &[f64],
) -> (BTreeMap<String, Statistic>, BTreeMap<String, Statistic>) {
    let mut tip = BTreeMap::new();
    let mut objectives = BTreeMap::new();
    for (name, spread) in spreads {
        match name.strip_prefix("tip.") {
            Some(component) => tip.insert(component.to_string(), spread.statistic(levels)),
            None => objectives.insert(name.to_string(), spread.statistic(levels)),
        };
    }
    (tip, objectives)
}

/// The value of output `name` ([`OUTPUTS`]) in a result.
pub fn output_of(result: &SimulationResult, name: &str) -> Option<f64> {
    match name {
        "tip.x" => Some(result.tip.x),
        "tip.z" => Some(result.tip.z),
        "tip.angle_deg" => Some(result.tip.angle_deg),
        "shape" => result.objectives.shape,
        "cost" => result.objectives.cost,
        "work" => result.objectives.work,
        _ => None,
    }
    .filter(|v| v.is_finite())
}

fn derivative_of(d: &OutputDerivatives, name: &str) -> Option<f64> {
    match name {
        "tip.x" => Some(d.tip_x),
        "tip.z" => Some(d.tip_z),
        "tip.angle_deg" => Some(d.tip_angle_deg),
        kind => d.objective(kind),
    }
}

/// Which branch a solve ended on, as far as the result shows: the events it met on the way (kind
/// and stage) and whether the final state is stable.
#[derive(Debug, Clone, PartialEq)]
struct Branch {
    events: Vec<(EventKind, usize)>,
    stable: bool,
}

impl Branch {
    fn of(result: &SimulationResult) -> Self {
        Self {
            events: result.events.iter().map(|e| (e.kind, e.stage)).collect(),
            stable: result.diagnostics.stable,
        }
    }
}

/// Validates `document`, which must have an `uncertainty` block, and analyses it: the nominal
/// result and the analysis (what `simulate_json_cancellable` reports, kept as numbers).
pub fn analyse_json(
    document: &Value,
    limits: &Limits,
    cancel: &CancelToken,
) -> Result<(SimulationResult, Analysis), Error> {
    let mut simulation = Simulation::from_json_with(document, limits)?;
    simulation.solver.cancel = cancel.clone();
    let Some(spec) = simulation.uncertainty.clone() else {
        return Err(InputError::new("uncertainty", "the document has no uncertainty block").into());
    };
    let requests = crate::model::sensitivity::requests(document, &simulation)?;
    analyse(document, &simulation, &spec, &requests, limits, cancel)
}

/// Solves `simulation` (validated from `document`) with the sensitivities `user_requests` asks
/// for, and analyses its `uncertainty`: the nominal result and the analysis.
pub fn analyse(
    document: &Value,
    simulation: &Simulation,
    uncertainty: &Uncertainty,
    user_requests: &[Request],
    limits: &Limits,
    cancel: &CancelToken,
) -> Result<(SimulationResult, Analysis), Error> {
    let inputs = Inputs::of(document, uncertainty);
    let first_order_needed = uncertainty.method == Method::FirstOrder;
    // The nominal solve, with the sensitivities first order needs (sampling takes them where
    // they exist, for the contributions).
    let own = inputs.requests(simulation);
    let (nominal, gradients) = match own {
        Ok(own) => {
            let mut requests = user_requests.to_vec();
            requests.extend(own);
            match simulate::run_with_derivatives(simulation, &requests) {
                Ok((mut result, sensitivities)) => {
                    let mut derivatives = sensitivities.map(|s| {
                        let all = s.derivatives.clone();
                        simulate::attach_sensitivities(
                            &mut result,
                            &requests[..user_requests.len()],
                            s,
                        );
                        all
                    });
                    let own = derivatives.as_mut().map(|d| d.split_off(user_requests.len()));
                    (result, own)
                }
                // Sampling does without the contributions where the solver cannot give them.
                Err(Error::Input(_)) if !first_order_needed => {
                    (simulate::run_with_sensitivities(simulation, user_requests)?, None)
                }
                Err(e) => return Err(e),
            }
        }
        Err(e) if first_order_needed => return Err(e.into()),
        Err(_) => (simulate::run_with_sensitivities(simulation, user_requests)?, None),
    };
    let linear = gradients.map(|g| inputs.linearise(&nominal, &g));
    let (first_order, contributions) = match linear {
        Some((spreads, contributions)) => (Some(spreads), contributions),
        None => (None, BTreeMap::new()),
    };
    let analysis = match uncertainty.method {
        Method::FirstOrder => Analysis {
            method: uncertainty.method,
            spreads: first_order.expect("first order has its sensitivities"),
            first_order: None,
            contributions,
            census: None,
        },
        Method::Sampling { samples, seed, sequence } => {
            let draws = sequence.points(samples, uncertainty.inputs.len(), seed);
            let (spreads, census) = inputs.sample(document, &nominal, &draws, limits, cancel)?;
            Analysis { method: uncertainty.method, spreads, first_order, contributions, census }
        }
    };
    Ok((nominal, analysis))
}

/// The uncertain numbers, flattened: one entry per pointer, in the order of the inputs.
struct Inputs<'a> {
    uncertainty: &'a Uncertainty,
    pointers: Vec<Arc<str>>,
    /// `uncertainty.inputs[k].paths[j]`, for errors.
    fields: Vec<Arc<str>>,
    /// The input each pointer belongs to.
    input_of: Vec<usize>,
    nominals: Vec<f64>,
}

impl<'a> Inputs<'a> {
    fn of(document: &Value, uncertainty: &'a Uncertainty) -> Self {
        let mut inputs = Self {
            uncertainty,
            pointers: Vec::new(),
            fields: Vec::new(),
            input_of: Vec::new(),
            nominals: Vec::new(),
        };
        for (k, input) in uncertainty.inputs.iter().enumerate() {
            for (j, path) in input.paths.iter().enumerate() {
                inputs.pointers.push(Arc::from(path.as_str()));
                inputs.fields.push(Arc::from(format!("uncertainty.inputs[{k}].paths[{j}]")));
                inputs.input_of.push(k);
                // Validation checked that every pointer names a number.
                inputs.nominals.push(document.pointer(path).and_then(Value::as_f64).unwrap_or(0.0));
            }
        }
        inputs
    }

    fn distribution(&self, index: usize) -> &Distribution {
        &self.uncertainty.inputs[self.input_of[index]].distribution
    }

    /// The sensitivity requests of every pointer; an error names the pointer the solver does not
    /// differentiate.
    fn requests(&self, simulation: &Simulation) -> Result<Vec<Request>, InputError> {
        (0..self.pointers.len())
            .map(|i| {
                let (pointer, field) = (&self.pointers[i], &self.fields[i]);
                let parameter = parameter_of_pointer(pointer).ok_or_else(|| {
                    InputError::new(
                        &**field,
                        format!(
                            "first order needs the sensitivities, and the solver does not \
                             differentiate {pointer}; use \"method\": {{\"sampling\": …}}"
                        ),
                    )
                })?;
                request_for(simulation, pointer, field, parameter, self.nominals[i])
            })
            .collect()
    }

    /// First-order spreads and contributions from the derivatives of every pointer.
    #[allow(clippy::type_complexity)]
    fn linearise(
        &self,
        nominal: &SimulationResult,
        derivatives: &[OutputDerivatives],
    ) -> (BTreeMap<&'static str, Spread>, BTreeMap<&'static str, BTreeMap<String, f64>>) {
        let mut spreads = BTreeMap::new();
        let mut contributions = BTreeMap::new();
        for name in OUTPUTS {
            let Some(mean) = output_of(nominal, name) else { continue };
            // g_k = Σ over input k's pointers of dy/dv_p · std_p: the move per unit draw.
            let mut per_input = vec![0.0; self.uncertainty.inputs.len()];
            let mut complete = true;
            for (i, d) in derivatives.iter().enumerate() {
                match derivative_of(d, name) {
                    Some(g) => {
                        per_input[self.input_of[i]] +=
                            g * self.distribution(i).std(self.nominals[i])
                    }
                    None => complete = false,
                }
            }
            if !complete {
                continue;
            }
            let variance: f64 = per_input.iter().map(|g| g * g).sum();
            spreads.insert(name, Spread::FirstOrder { mean, std: variance.sqrt() });
            if variance > 0.0 {
                let shares = self
                    .uncertainty
                    .inputs
                    .iter()
                    .zip(&per_input)
                    .map(|(input, g)| (input.name.clone(), g * g / variance))
                    .collect();
                contributions.insert(name, shares);
            }
        }
        (spreads, contributions)
    }

    /// The values of every pointer for the uniform numbers `u` (one per input).
    fn values(&self, u: &[f64]) -> Vec<f64> {
        (0..self.pointers.len())
            .map(|i| self.distribution(i).value(self.nominals[i], u[self.input_of[i]]))
            .collect()
    }

    /// Solves the `draws` (uniform numbers, one per input) in parallel: the spreads of the outputs and the branch census.
    fn sample(
        &self,
        document: &Value,
        nominal: &SimulationResult,
        draws: &[Vec<f64>],
        limits: &Limits,
        cancel: &CancelToken,
    ) -> Result<(BTreeMap<&'static str, Spread>, Option<Census>), Error> {
        let samples = draws.len();
        let solver = DrawSolver::new(document, &self.pointers);
        let nominal_branch = Branch::of(nominal);
        let outcomes = draws
            .par_iter()
            .map(|u| solver.solve(&self.values(u), limits, cancel))
            .collect::<Result<Vec<_>, Error>>()?;
        let mut census = Census { samples, failed: 0, branch_changes: 0, failures: Vec::new() };
        let mut values: BTreeMap<&'static str, Vec<f64>> = BTreeMap::new();
        for outcome in outcomes {
            match outcome {
                Ok(result) => {
                    if Branch::of(&result) != nominal_branch {
                        census.branch_changes += 1;
                    }
                    for name in OUTPUTS {
                        if output_of(nominal, name).is_some() {
                            if let Some(v) = output_of(&result, name) {
                                values.entry(name).or_default().push(v);
                            }
                        }
                    }
                }
                Err(reason) => {
                    census.failed += 1;
                    census.branch_changes += 1;
                    if census.failures.len() < MAX_FAILURE_REASONS
                        && !census.failures.contains(&reason)
                    {
                        census.failures.push(reason);
                    }
                }
            }
        }
        let spreads = values
            .into_iter()
            .filter_map(|(name, v)| Spread::sampled(v).map(|s| (name, s)))
            .collect();
        Ok((spreads, Some(census)))
    }
}

/// Solves the document with the draw's numbers written in: on the typed document where it
/// covers the pointers, through the JSON document otherwise. The draws' document has no
/// `uncertainty` block and asks for no sensitivities.
struct DrawSolver {
    document: Value,
    prepared: Option<PreparedSimulation>,
    pointers: Vec<Arc<str>>,
}

impl DrawSolver {
    fn new(document: &Value, pointers: &[Arc<str>]) -> Self {
        let mut document = document.clone();
        if let Some(map) = document.as_object_mut() {
            map.remove("uncertainty");
        }
        if let Some(output) = document.get_mut("output").and_then(Value::as_object_mut) {
            output.remove("sensitivities");
            output.insert("every_step".into(), Value::Bool(false));
        }
        let list: Vec<String> = pointers.iter().map(|p| p.to_string()).collect();
        let prepared = PreparedSimulation::new(&document, &list);
        Self { document, prepared, pointers: pointers.to_vec() }
    }

    /// The draw's result, or why it failed; `Err` only when the analysis must stop (cancelled).
    fn solve(
        &self,
        values: &[f64],
        limits: &Limits,
        cancel: &CancelToken,
    ) -> Result<Result<SimulationResult, String>, Error> {
        let cancelled = || {
            Error::Solve(crate::model::error::SolveError {
                kind: SolveErrorKind::Cancelled,
                stage: 0,
                fraction: 0.0,
                reason: "cancelled".into(),
            })
        };
        if cancel.is_cancelled() {
            return Err(cancelled());
        }
        let outcome = match &self.prepared {
            Some(prepared) => prepared.simulate(values, limits, cancel),
            None => {
                let mut document = self.document.clone();
                for (pointer, &value) in self.pointers.iter().zip(values) {
                    if let (Some(slot), Some(number)) =
                        (document.pointer_mut(pointer), serde_json::Number::from_f64(value))
                    {
                        *slot = Value::Number(number);
                    }
                }
                simulate::simulate_json_cancellable(&document, limits, cancel)
            }
        };
        match outcome {
            Ok(result) => Ok(Ok(result)),
            Err(Error::Solve(e)) if e.kind == SolveErrorKind::Cancelled => Err(Error::Solve(e)),
            Err(e) => Ok(Err(e.to_string())),
        }
    }
}
