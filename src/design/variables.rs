//! Design variables bound into a simulation document by JSON Pointer: a bounded real at one
//! pointer, or a simplex group — several numbers that stay positive and sum to a total (the
//! segment lengths, `Σ l_i = L`). Parsing with errors that name the field, and the map between an
//! optimiser's flat point `x` and the document.

use serde::Deserialize;
use serde_json::{Map, Value};

use super::error::Error;
use super::pointer::{check_writable, resolve_number, write_number, PointerError};
use crate::model::strict::Strict;
use crate::optim::Variable;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RealDocument {
    name: String,
    path: String,
    min: f64,
    max: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SimplexDocument {
    name: String,
    simplex: Vec<String>,
    /// Defaults to the sum of the numbers at the pointers in the base document.
    #[serde(default)]
    total: Option<f64>,
    /// Smallest share of the total each member may take.
    #[serde(default)]
    min_fraction: f64,
}

/// The design variables of a problem: what the optimiser sees and where each number goes.
#[derive(Debug, Clone, PartialEq)]
pub struct VariableSet {
    pub variables: Vec<Variable>,
    /// The pointers of each variable (one for a real, `size` for a simplex), in order.
    pub pointers: Vec<Vec<String>>,
}

/// Value of one variable in a design, as written in result documents.
pub fn named_value(variable: &Variable, values: &[f64]) -> Value {
    match variable {
        Variable::Real { .. } => Value::from(values[0]),
        Variable::Simplex { .. } => Value::from(values.to_vec()),
    }
}

impl VariableSet {
    /// Parses `variables` against `base`: every pointer must resolve to a number in it.
    pub fn parse(documents: &[Value], base: &Value) -> Result<Self, Error> {
        let mut set = Self { variables: Vec::new(), pointers: Vec::new() };
        for (i, document) in documents.iter().enumerate() {
            let field = format!("variables[{i}]");
            let (variable, pointers) = if document.get("simplex").is_some() {
                parse_simplex(document, base, &field)?
            } else {
                parse_real(document, base, &field)?
            };
            if set.variables.iter().any(|v| v.name() == variable.name()) {
                return Err(Error::input(
                    format!("{field}.name"),
                    format!("{:?} is used by another variable", variable.name()),
                ));
            }
            for pointer in &pointers {
                if set.pointers.iter().flatten().any(|p| p == pointer) {
                    return Err(Error::input(
                        field,
                        format!("{pointer} is already bound by another variable"),
                    ));
                }
            }
            set.variables.push(variable);
            set.pointers.push(pointers);
        }
        if set.variables.is_empty() {
            return Err(Error::input("variables", "at least one variable is needed"));
        }
        Ok(set)
    }

    /// Length of a flat point `x`.
    pub fn width(&self) -> usize {
        self.variables.iter().map(Variable::width).sum()
    }

    /// Writes the point `x` into `document`.
    pub fn apply(&self, x: &[f64], document: &mut Value) -> Result<(), PointerError> {
        self.check(x)?;
        for (pointer, value) in self.pointers.iter().flatten().zip(x) {
            write_number(document, pointer, *value)?;
        }
        Ok(())
    }

    /// What [`apply`](Self::apply) refuses, without a document: a point of the wrong width or
    /// with a number JSON cannot hold.
    pub fn check(&self, x: &[f64]) -> Result<(), PointerError> {
        if x.len() != self.width() {
            return Err(PointerError::Width { got: x.len(), expected: self.width() });
        }
        for (pointer, value) in self.pointers.iter().flatten().zip(x) {
            check_writable(pointer, *value)?;
        }
        Ok(())
    }

    /// `{"name": value or [values]}` for a point `x`.
    pub fn named(&self, x: &[f64]) -> Map<String, Value> {
        let mut out = Map::new();
        let mut offset = 0;
        for variable in &self.variables {
            let width = variable.width();
            out.insert(
                variable.name().to_string(),
                named_value(variable, &x[offset..offset + width]),
            );
            offset += width;
        }
        out
    }

    /// The centre of the design space: reals at mid-range, simplex groups in equal shares.
    pub fn centre(&self) -> Vec<f64> {
        let mut x = Vec::with_capacity(self.width());
        for variable in &self.variables {
            match variable {
                Variable::Real { min, max, .. } => x.push(0.5 * (min + max)),
                Variable::Simplex { size, total, .. } => {
                    x.extend(std::iter::repeat_n(total / *size as f64, *size))
                }
            }
        }
        x
    }

    /// The designs at which the model must accept the variables: for each real, its min and its
    /// max with every other variable at mid-range; for each simplex, each member at its largest
    /// share (the others at their smallest); then the centre.
    pub fn extremes(&self) -> Vec<Vec<f64>> {
        let centre = self.centre();
        let mut designs = Vec::new();
        let mut offset = 0;
        for variable in &self.variables {
            match variable {
                Variable::Real { min, max, .. } => {
                    for bound in [*min, *max] {
                        let mut x = centre.clone();
                        x[offset] = bound;
                        designs.push(x);
                    }
                }
                Variable::Simplex { size, total, min_fraction, .. } => {
                    let smallest = total * min_fraction;
                    let largest = total - (*size as f64 - 1.0) * smallest;
                    for k in 0..*size {
                        let mut x = centre.clone();
                        x[offset..offset + size].iter_mut().for_each(|v| *v = smallest);
                        x[offset + k] = largest;
                        designs.push(x);
                    }
                }
            }
            offset += variable.width();
        }
        designs.push(centre);
        designs
    }

    /// A design given by name (`{"M2": 0.3, "lengths": [1, 3, 1, 3]}`) as a flat point. Simplex
    /// entries are proportions, rescaled to the total, so fractions and lengths both work.
    pub fn point_from_named(&self, named: &Value, field: &str) -> Result<Vec<f64>, Error> {
        let object = named
            .as_object()
            .ok_or_else(|| Error::input(field, "must be an object of variable values"))?;
        if let Some(unknown) =
            object.keys().find(|k| !self.variables.iter().any(|v| v.name() == k.as_str()))
        {
            return Err(Error::input(format!("{field}.{unknown}"), "no variable of that name"));
        }
        let mut x = Vec::with_capacity(self.width());
        for variable in &self.variables {
            let name = variable.name();
            let value = object
                .get(name)
                .ok_or_else(|| Error::input(format!("{field}.{name}"), "missing"))?;
            match variable {
                Variable::Real { min, max, .. } => {
                    let v = value.as_f64().ok_or_else(|| {
                        Error::input(format!("{field}.{name}"), "must be a number")
                    })?;
                    if !(*min..=*max).contains(&v) {
                        return Err(Error::input(
                            format!("{field}.{name}"),
                            format!("{v} is outside [{min}, {max}]"),
                        ));
                    }
                    x.push(v);
                }
                Variable::Simplex { size, total, min_fraction, .. } => {
                    let shares: Vec<f64> = value
                        .as_array()
                        .and_then(|a| a.iter().map(Value::as_f64).collect::<Option<Vec<_>>>())
                        .ok_or_else(|| {
                            Error::input(
                                format!("{field}.{name}"),
                                format!("must be a list of {size} numbers"),
                            )
                        })?;
                    if shares.len() != *size {
                        return Err(Error::input(
                            format!("{field}.{name}"),
                            format!("has {} numbers, the simplex has {size}", shares.len()),
                        ));
                    }
                    let sum: f64 = shares.iter().sum();
                    if shares.iter().any(|s| !s.is_finite() || *s < 0.0) || sum <= 0.0 {
                        return Err(Error::input(
                            format!("{field}.{name}"),
                            "shares must be ≥ 0 with a positive sum",
                        ));
                    }
                    for (k, share) in shares.iter().enumerate() {
                        let fraction = share / sum;
                        if fraction < min_fraction * (1.0 - 1e-9) {
                            return Err(Error::input(format!("{field}.{name}[{k}]"), format!("share {fraction:.4} of the total is below min_fraction {min_fraction}"
                            )));
                        }
                        x.push(fraction * total);
                    }
                }
            }
        }
        Ok(x)
    }
}

fn parse_real(
    document: &Value,
    base: &Value,
    field: &str,
) -> Result<(Variable, Vec<String>), Error> {
    let doc: RealDocument = deserialize(document, field)?;
    if !doc.min.is_finite() || !doc.max.is_finite() {
        return Err(Error::input(
            format!("{field}.min"),
            format!("bounds must be finite (got min {}, max {})", doc.min, doc.max),
        ));
    }
    if doc.max <= doc.min {
        return Err(Error::input(
            format!("{field}.max"),
            format!("must be > min (got min {}, max {})", doc.min, doc.max),
        ));
    }
    if !(doc.max - doc.min).is_finite() {
        return Err(Error::input(
            format!("{field}.max"),
            format!(
                "the range max − min must be a finite number (got min {}, max {})",
                doc.min, doc.max
            ),
        ));
    }
    resolve_number(base, &doc.path)
        .map_err(|e| Error::input(format!("{field}.path"), e.to_string()))?;
    Ok((Variable::Real { name: doc.name, min: doc.min, max: doc.max }, vec![doc.path]))
}

fn parse_simplex(
    document: &Value,
    base: &Value,
    field: &str,
) -> Result<(Variable, Vec<String>), Error> {
    let doc: SimplexDocument = deserialize(document, field)?;
    let size = doc.simplex.len();
    if size < 2 {
        return Err(Error::input(
            format!("{field}.simplex"),
            format!("needs at least two pointers (got {size})"),
        ));
    }
    let mut base_sum = 0.0;
    for (k, pointer) in doc.simplex.iter().enumerate() {
        base_sum += resolve_number(base, pointer)
            .map_err(|e| Error::input(format!("{field}.simplex[{k}]"), e.to_string()))?;
    }
    let total = doc.total.unwrap_or(base_sum);
    if !(total.is_finite() && total > 0.0) {
        return Err(Error::input(format!("{field}.total"), format!("must be > 0 (got {total})")));
    }
    let min_fraction = doc.min_fraction;
    if !(min_fraction.is_finite() && min_fraction >= 0.0) {
        return Err(Error::input(
            format!("{field}.min_fraction"),
            format!("must be ≥ 0 (got {min_fraction})"),
        ));
    }
    let reserved = size as f64 * min_fraction;
    if reserved >= 1.0 {
        let verb = if reserved > 1.0 { "exceed" } else { "use up" };
        return Err(Error::input(
            format!("{field}.min_fraction"),
            format!(
                "the minimum fractions ({size} × {min_fraction} = {}) {verb} the total 1",
                round_for_display(reserved)
            ),
        ));
    }
    Ok((Variable::Simplex { name: doc.name, size, total, min_fraction }, doc.simplex))
}

/// `8 × 0.2` prints as 1.6, not 1.6000000000000001.
fn round_for_display(value: f64) -> f64 {
    (value * 1e9).round() / 1e9
}

/// Deserialises `value` with errors prefixed by `field` and the path inside it.
pub fn deserialize<T: serde::de::DeserializeOwned>(value: &Value, field: &str) -> Result<T, Error> {
    serde_path_to_error::deserialize(Strict(value)).map_err(|e| {
        let inner = e.path().to_string();
        let message = e.into_inner().to_string();
        if inner == "." || inner.is_empty() {
            Error::input(field, message)
        } else if field.is_empty() {
            Error::input(inner, message)
        } else {
            Error::input(format!("{field}.{inner}"), message)
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn base() -> Value {
        json!({"beam": {"segments": [
            {"length": 0.01, "layers": [{"thickness": 1e-4, "magnetization": {"remanence": 0.3}}]},
            {"length": 0.02, "layers": [{"thickness": 1e-4}]}
        ]}})
    }

    #[test]
    fn errors_name_the_field() {
        let cases = [
            (
                json!({"name": "a", "path": "/beam/segments/9/length", "min": 0, "max": 1}),
                "variables[0].path: /beam/segments/9/length does not resolve to a number in base",
            ),
            (
                json!({"name": "a", "path": "/beam/segments/0/length", "min": 0.6, "max": 0.1}),
                "variables[0].max: must be > min (got min 0.6, max 0.1)",
            ),
            (
                json!({"name": "l", "simplex": ["/beam/segments/0/length", "/beam/segments/1/length"], "min_fraction": 0.8}),
                "variables[0].min_fraction: the minimum fractions (2 × 0.8 = 1.6) exceed the total 1",
            ),
            (
                json!({"name": "a", "path": "/beam/segments/0/length", "min": 0, "max": 1, "step": 2}),
                "variables[0].step: unknown field `step`",
            ),
        ];
        for (doc, expected) in cases {
            let err = VariableSet::parse(&[doc], &base()).unwrap_err().to_string();
            assert!(err.starts_with(expected), "{err}\n  expected {expected}");
        }
    }

    #[test]
    fn maps_points_to_documents_and_names() {
        let docs = [
            json!({"name": "M", "path": "/beam/segments/0/layers/0/magnetization/remanence", "min": 0, "max": 0.6}),
            json!({"name": "l", "simplex": ["/beam/segments/0/length", "/beam/segments/1/length"]}),
        ];
        let set = VariableSet::parse(&docs, &base()).unwrap();
        assert_eq!(set.width(), 3);
        // The total defaults to the base's sum, 0.03.
        assert_eq!(set.centre(), vec![0.3, 0.015, 0.015]);
        let x =
            set.point_from_named(&json!({"M": 0.5, "l": [1, 2]}), "algorithm.initial[0]").unwrap();
        assert!((x[1] - 0.01).abs() < 1e-15 && (x[2] - 0.02).abs() < 1e-15, "{x:?}");
        let mut doc = base();
        set.apply(&[0.5, 0.005, 0.025], &mut doc).unwrap();
        assert_eq!(doc["beam"]["segments"][1]["length"], json!(0.025));
        assert_eq!(
            doc["beam"]["segments"][0]["layers"][0]["magnetization"]["remanence"],
            json!(0.5)
        );
        assert_eq!(
            Value::Object(set.named(&[0.5, 0.005, 0.025])),
            json!({"M": 0.5, "l": [0.005, 0.025]})
        );
        let err = set
            .point_from_named(&json!({"M": 0.9, "l": [1, 1]}), "algorithm.initial[1]")
            .unwrap_err();
        assert_eq!(err.field(), Some("algorithm.initial[1].M"));
        assert_eq!(err.to_string(), "algorithm.initial[1].M: 0.9 is outside [0, 0.6]");
        let err = set.point_from_named(&json!({"M": 0.1}), "algorithm.initial[0]").unwrap_err();
        assert_eq!(err.to_string(), "algorithm.initial[0].l: missing");
    }

    #[test]
    fn names_and_pointers_are_bound_once() {
        let p = "/beam/segments/0/length";
        let docs = [
            json!({"name": "a", "path": p, "min": 0, "max": 1}),
            json!({"name": "b", "path": p, "min": 0, "max": 1}),
        ];
        let err = VariableSet::parse(&docs, &base()).unwrap_err();
        assert_eq!(err.field(), Some("variables[1]"));
        assert!(err.message().starts_with("/beam/segments/0/length is already bound"), "{err}");
    }
}
