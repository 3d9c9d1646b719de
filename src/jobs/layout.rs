//! The names of a stored front: fronts are stored as bare numbers (see `store::FrontMatrix`);
//! the job's layout — its variables and objective kinds, fixed when it is submitted, stored as
//! [`Layout`] — turns a row back into `{"k", "variables": {name: value}, "objectives": {kind:
//! value}}`.

use serde_json::{json, Map, Value};

use crate::design::variables::named_value;
use crate::design::DesignProblem;
use crate::optim::Problem;
use crate::store::FrontRow;
pub use crate::store::Layout;

impl Layout {
    pub fn of(problem: &DesignProblem) -> Self {
        Self {
            variables: problem.variables().to_vec(),
            objectives: problem.objective_kinds().to_vec(),
        }
    }

    /// Variables of a flat point, by name.
    pub fn named_variables(&self, x: &[f64]) -> Map<String, Value> {
        let mut named = Map::new();
        let mut offset = 0;
        for variable in &self.variables {
            let width = variable.width();
            if let Some(values) = x.get(offset..offset + width) {
                named.insert(variable.name().to_string(), named_value(variable, values));
            }
            offset += width;
        }
        named
    }

    pub fn named_objectives(&self, values: &[f64]) -> Map<String, Value> {
        self.objectives.iter().cloned().zip(values.iter().map(|&v| Value::from(v))).collect()
    }

    /// Design `k` of a stored front, named.
    pub fn design(&self, k: usize, row: &FrontRow) -> Value {
        json!({
            "k": k,
            "variables": self.named_variables(&row.x),
            "objectives": self.named_objectives(&row.objectives),
        })
    }
}
