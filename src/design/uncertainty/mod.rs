//! Robust objectives and constraints of a problem document (documents.md, "Uncertainty"): an
//! objective may ask for a statistic of its value under the base's `uncertainty` block instead
//! of the nominal value, and a constraint may bound the probability of a branch change. The
//! design problem then evaluates each design with `model::uncertainty`; sampling draws from the
//! block's seed for every design, so designs are compared on common random numbers and a run is
//! deterministic.

use serde_json::Value;

use super::error::Error;
use crate::model::uncertainty::{Analysis, Method, Spread};

/// The quantity a constraint names to bound the branch-change probability.
pub const BRANCH_CHANGE: &str = "branch_change_probability";

/// What an objective's value is.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum ObjectiveStatistic {
    /// The nominal design's value (no `statistic`).
    #[default]
    Nominal,
    Mean,
    /// mean + k·std.
    MeanPlusStd(f64),
    Quantile(f64),
}

impl ObjectiveStatistic {
    /// Parses `statistic` (reported as `field`): `"mean"`, `{"mean_plus_std": k}` or
    /// `{"quantile": q}`.
    pub fn parse(value: &Value, field: &str) -> Result<Self, Error> {
        const EXPECTED: &str = "\"mean\", {\"mean_plus_std\": k} or {\"quantile\": q}";
        let one_entry = value.as_object().filter(|map| map.len() == 1);
        match (value, one_entry.and_then(|m| m.iter().next())) {
            (Value::String(name), _) if name == "mean" => Ok(Self::Mean),
            (_, Some((key, k))) if key == "mean_plus_std" => match k.as_f64() {
                Some(k) if k.is_finite() => Ok(Self::MeanPlusStd(k)),
                _ => Err(Error::input(
                    format!("{field}.mean_plus_std"),
                    format!("must be a finite number (got {k})"),
                )),
            },
            (_, Some((key, q))) if key == "quantile" => match q.as_f64() {
                Some(q) if q > 0.0 && q < 1.0 => Ok(Self::Quantile(q)),
                _ => Err(Error::input(
                    format!("{field}.quantile"),
                    format!("a quantile level must lie strictly between 0 and 1 (got {q})"),
                )),
            },
            _ => Err(Error::input(field, format!("expected {EXPECTED} (got {value})"))),
        }
    }

    /// The statistic of `spread`; the nominal value for [`Nominal`](Self::Nominal).
    pub fn of(self, nominal: f64, spread: &Spread) -> f64 {
        match self {
            Self::Nominal => nominal,
            Self::Mean => spread.mean(),
            Self::MeanPlusStd(k) => spread.mean() + k * spread.std(),
            Self::Quantile(q) => spread.quantile(q),
        }
    }
}

/// What a problem asks of the analysis: the statistic of each objective, and whether a
/// constraint reads the branch-change probability.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RobustPlan {
    pub statistics: Vec<ObjectiveStatistic>,
    pub bounds_branch_change: bool,
}

impl RobustPlan {
    /// Whether evaluations need the analysis at all.
    pub fn is_robust(&self) -> bool {
        self.bounds_branch_change
            || self.statistics.iter().any(|s| *s != ObjectiveStatistic::Nominal)
    }

    /// Checks the plan against the base document: a statistic needs its `uncertainty` block, and
    /// a bound on branch changes needs sampling (first order sees no branch).
    pub fn check(&self, base: &Value, constraint_field: Option<&str>) -> Result<(), Error> {
        if !self.is_robust() {
            return Ok(());
        }
        let Some(block) = base.get("uncertainty") else {
            let field = match self.statistics.iter().position(|s| *s != ObjectiveStatistic::Nominal)
            {
                Some(i) => format!("objectives[{i}].statistic"),
                None => constraint_field.unwrap_or("constraints").to_string(),
            };
            return Err(Error::input(
                field,
                "a statistic needs base.uncertainty, the inputs that scatter",
            ));
        };
        if self.bounds_branch_change && block.pointer("/method/sampling").is_none() {
            let field = constraint_field.unwrap_or("constraints");
            return Err(Error::input(
                format!("{field}.quantity"),
                format!(
                    "{BRANCH_CHANGE} needs base.uncertainty.method to be \
                 {{\"sampling\": …}} (first order sees no branch)"
                ),
            ));
        }
        Ok(())
    }
}

/// The branch-change probability an analysis found (sampling only).
pub fn branch_change_probability(analysis: &Analysis) -> Result<f64, String> {
    match (&analysis.census, analysis.method) {
        (Some(census), _) => Ok(census.branch_change_probability()),
        (None, Method::FirstOrder) | (None, Method::Sampling { .. }) => {
            Err(format!("{BRANCH_CHANGE}: the analysis did not sample"))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn statistics_parse_and_name_their_field() {
        let parse = |v: Value| ObjectiveStatistic::parse(&v, "objectives[1].statistic");
        assert_eq!(parse(json!("mean")), Ok(ObjectiveStatistic::Mean));
        assert_eq!(parse(json!({"mean_plus_std": 2})), Ok(ObjectiveStatistic::MeanPlusStd(2.0)));
        assert_eq!(parse(json!({"quantile": 0.9})), Ok(ObjectiveStatistic::Quantile(0.9)));
        let err = parse(json!({"quantile": 1.5})).unwrap_err();
        assert_eq!(err.field(), Some("objectives[1].statistic.quantile"));
        assert!(err.message().starts_with("a quantile level must lie strictly"), "{err}");
        let err = parse(json!({"mean_plus_std": "2"})).unwrap_err();
        assert_eq!(err.field(), Some("objectives[1].statistic.mean_plus_std"));
        assert!(err.message().starts_with("must be a finite number"), "{err}");
        let err = parse(json!("median")).unwrap_err();
        assert_eq!(err.field(), Some("objectives[1].statistic"));
        assert!(err.message().starts_with("expected "), "{err}");
        let err = parse(json!({"quantile": 0.5, "mean": 1})).unwrap_err();
        assert_eq!(err.field(), Some("objectives[1].statistic"));
        assert!(err.message().starts_with("expected "), "{err}");
    }

    #[test]
    fn a_statistic_reads_the_spread() {
        let spread = Spread::FirstOrder { mean: 1.0, std: 0.5 };
        assert_eq!(ObjectiveStatistic::Nominal.of(0.9, &spread), 0.9);
        assert_eq!(ObjectiveStatistic::Mean.of(0.9, &spread), 1.0);
        assert_eq!(ObjectiveStatistic::MeanPlusStd(2.0).of(0.9, &spread), 2.0);
        assert!((ObjectiveStatistic::Quantile(0.5).of(0.9, &spread) - 1.0).abs() < 1e-9);
    }

    #[test]
    fn the_plan_needs_the_block_and_sampling_for_branch_bounds() {
        let plan = RobustPlan {
            statistics: vec![ObjectiveStatistic::Nominal, ObjectiveStatistic::Mean],
            bounds_branch_change: false,
        };
        let err = plan.check(&json!({}), None).unwrap_err();
        assert_eq!(err.field(), Some("objectives[1].statistic"));
        assert!(err.message().starts_with("a statistic needs base.uncertainty"));
        assert!(plan.check(&json!({"uncertainty": {"inputs": []}}), None).is_ok());
        let plan = RobustPlan { bounds_branch_change: true, ..plan };
        let err = plan.check(&json!({"uncertainty": {}}), Some("constraints[0]")).unwrap_err();
        assert_eq!(err.field(), Some("constraints[0].quantity"));
        assert!(err.message().starts_with("branch_change_probability needs"));
        assert!(!RobustPlan::default().is_robust());
    }
}
