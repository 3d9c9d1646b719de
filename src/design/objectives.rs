//! The objectives and constraints of problem and sweep documents. Objective specifications are
//! passed through to the model verbatim (it validates targets, constants and lengths and names the
//! field); here only their kinds are checked, because results are keyed by kind.

use serde::Deserialize;
use serde_json::Value;

use super::error::Error;
use super::simulation::{SimulatedDesign, OBJECTIVE_KINDS};
use super::uncertainty::{ObjectiveStatistic, BRANCH_CHANGE};

/// The objectives list of a document, validated enough to key results by kind.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectiveList {
    /// The specifications as written, set verbatim at `/objectives` of every simulated document.
    pub specs: Value,
    /// Their kinds, in order: the order of objective values everywhere.
    pub kinds: Vec<String>,
}

impl ObjectiveList {
    /// Checks `objectives` (the field name used in errors): a non-empty list of objects with distinct
    /// `kind`s among `shape`, `cost`, `work`.
    pub fn parse(specs: &[Value], field: &str) -> Result<Self, Error> {
        if specs.is_empty() {
            return Err(Error::input(field, "at least one objective is needed"));
        }
        let mut kinds: Vec<String> = Vec::with_capacity(specs.len());
        for (i, spec) in specs.iter().enumerate() {
            let kind = spec.get("kind").and_then(Value::as_str).ok_or_else(|| {
                Error::input(
                    format!("{field}[{i}].kind"),
                    format!("missing (one of {})", OBJECTIVE_KINDS.join(", ")),
                )
            })?;
            if !OBJECTIVE_KINDS.contains(&kind) {
                return Err(Error::input(
                    format!("{field}[{i}].kind"),
                    format!(
                        "unknown objective {kind:?} (expected one of {})",
                        OBJECTIVE_KINDS.join(", ")
                    ),
                ));
            }
            if kinds.iter().any(|k| k == kind) {
                return Err(Error::input(
                    format!("{field}[{i}].kind"),
                    format!("objective {kind} is listed twice"),
                ));
            }
            kinds.push(kind.to_string());
        }
        Ok(Self { specs: Value::Array(specs.to_vec()), kinds })
    }

    /// As [`parse`](Self::parse), each objective allowed a `statistic` (a problem document's
    /// robust objectives): the specifications without it, and the statistics in order.
    pub fn parse_with_statistics(
        specs: &[Value],
        field: &str,
    ) -> Result<(Self, Vec<ObjectiveStatistic>), Error> {
        let mut plain = specs.to_vec();
        let mut statistics = Vec::with_capacity(specs.len());
        for (i, spec) in plain.iter_mut().enumerate() {
            let statistic = match spec.as_object_mut().and_then(|m| m.remove("statistic")) {
                Some(value) => {
                    ObjectiveStatistic::parse(&value, &format!("{field}[{i}].statistic"))?
                }
                None => ObjectiveStatistic::Nominal,
            };
            statistics.push(statistic);
        }
        Ok((Self::parse(&plain, field)?, statistics))
    }
}

/// A bound on an output of the simulation: `g = value − max ≤ 0` and `g = min − value ≤ 0`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConstraintDocument {
    /// `shape`, `cost` or `work` (one of the problem's objectives), or `tip.x`, `tip.z`, `tip.angle_deg`.
    pub quantity: String,
    #[serde(default)]
    pub min: Option<f64>,
    #[serde(default)]
    pub max: Option<f64>,
}

/// A validated constraint: one or two inequalities on one quantity.
#[derive(Debug, Clone, PartialEq)]
pub struct Constraint {
    pub quantity: String,
    pub min: Option<f64>,
    pub max: Option<f64>,
}

const TIP_QUANTITIES: [&str; 3] = ["tip.x", "tip.z", "tip.angle_deg"];

impl Constraint {
    pub fn validate(
        doc: ConstraintDocument,
        field: &str,
        objectives: &ObjectiveList,
    ) -> Result<Self, Error> {
        let known = TIP_QUANTITIES.contains(&doc.quantity.as_str())
            || objectives.kinds.contains(&doc.quantity)
            || doc.quantity == BRANCH_CHANGE;
        if !known {
            return Err(Error::input(
                format!("{field}.quantity"),
                format!(
                    "{:?} is neither one of the objectives ({}) nor tip.x, tip.z, \
                 tip.angle_deg, {BRANCH_CHANGE}",
                    doc.quantity,
                    objectives.kinds.join(", ")
                ),
            ));
        }
        match (doc.min, doc.max) {
            (None, None) => return Err(Error::input(field, "give min, max or both")),
            (Some(min), Some(max)) if min > max => {
                return Err(Error::input(
                    format!("{field}.max"),
                    format!("must be ≥ min (got min {min}, max {max})"),
                ))
            }
            _ => {}
        }
        for (name, bound) in [("min", doc.min), ("max", doc.max)] {
            if bound.is_some_and(|b| !b.is_finite()) {
                return Err(Error::input(format!("{field}.{name}"), "must be finite"));
            }
        }
        if doc.quantity == BRANCH_CHANGE {
            for (name, bound) in [("min", doc.min), ("max", doc.max)] {
                if bound.is_some_and(|b| !(0.0..=1.0).contains(&b)) {
                    return Err(Error::input(
                        format!("{field}.{name}"),
                        "a probability lies in [0, 1]",
                    ));
                }
            }
        }
        Ok(Self { quantity: doc.quantity, min: doc.min, max: doc.max })
    }

    /// Whether this constraint bounds the branch-change probability.
    pub fn bounds_branch_change(&self) -> bool {
        self.quantity == BRANCH_CHANGE
    }

    /// How many inequalities this constraint contributes.
    pub fn width(&self) -> usize {
        usize::from(self.min.is_some()) + usize::from(self.max.is_some())
    }

    /// Appends this constraint's `g` values (≤ 0 feasible) for a simulated design.
    pub fn evaluate(&self, design: &SimulatedDesign, into: &mut Vec<f64>) -> Result<(), String> {
        self.evaluate_with(design, None, into)
    }

    /// As [`evaluate`](Self::evaluate), with the branch-change probability of a robust
    /// evaluation.
    pub fn evaluate_with(
        &self,
        design: &SimulatedDesign,
        branch_change: Option<f64>,
        into: &mut Vec<f64>,
    ) -> Result<(), String> {
        let value = match self.quantity.as_str() {
            BRANCH_CHANGE => branch_change
                .ok_or_else(|| format!("{BRANCH_CHANGE}: the evaluation did not sample"))?,
            "tip.x" => design.tip.x,
            "tip.z" => design.tip.z,
            "tip.angle_deg" => design.tip.angle_deg,
            kind => design.objective_values(&[kind.to_string()])?[0],
        };
        if let Some(min) = self.min {
            into.push(min - value);
        }
        if let Some(max) = self.max {
            into.push(value - max);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn objective_kinds_must_be_known_and_distinct() {
        let list = ObjectiveList::parse(
            &[json!({"kind": "shape", "target": "ramp"}), json!({"kind": "cost"})],
            "objectives",
        )
        .unwrap();
        assert_eq!(list.kinds, ["shape", "cost"]);
        let err =
            ObjectiveList::parse(&[json!({"kind": "cost"}), json!({"kind": "cost"})], "objectives")
                .unwrap_err();
        assert_eq!(err.to_string(), "objectives[1].kind: objective cost is listed twice");
        let err = ObjectiveList::parse(&[json!({"kind": "speed"})], "objectives").unwrap_err();
        assert_eq!(err.field(), Some("objectives[0].kind"));
        assert!(err.message().starts_with("unknown objective \"speed\""), "{err}");
        assert!(ObjectiveList::parse(&[], "objectives").is_err());
    }

    #[test]
    fn constraints_give_one_inequality_per_bound() {
        let objectives = ObjectiveList::parse(&[json!({"kind": "cost"})], "objectives").unwrap();
        let doc =
            ConstraintDocument { quantity: "tip.z".into(), min: Some(-0.01), max: Some(0.02) };
        let c = Constraint::validate(doc, "constraints[0]", &objectives).unwrap();
        let design = SimulatedDesign {
            tip: super::super::simulation::Tip { x: 0.01, z: 0.03, angle_deg: 0.0 },
            shape: vec![],
            objectives: [("cost".to_string(), Some(2.0))].into_iter().collect(),
        };
        let mut g = vec![];
        c.evaluate(&design, &mut g).unwrap();
        assert_eq!(g.len(), 2);
        assert!((g[0] - (-0.04)).abs() < 1e-12 && (g[1] - 0.01).abs() < 1e-12, "{g:?}");
        let bad = ConstraintDocument { quantity: "work".into(), min: None, max: Some(0.0) };
        let err = Constraint::validate(bad, "constraints[1]", &objectives).unwrap_err();
        assert_eq!(err.field(), Some("constraints[1].quantity"));
    }
}
