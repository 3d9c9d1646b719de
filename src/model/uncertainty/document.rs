//! The `uncertainty` block of a simulation document (documents.md, "Uncertainty"): serde types
//! and their validation into [`Uncertainty`], with errors that name the field
//! (`uncertainty.inputs[1].relative_std`). Pointers are checked against the JSON document, which
//! holds the nominal values.

use serde::Deserialize;
use serde_json::Value;

use super::distribution::{Distribution, Scale};
use super::draws::Sequence;
use crate::model::checks::kind_of;
use crate::model::error::InputError;

/// The most draws one sampling analysis takes: each is a full solve.
pub const MAX_SAMPLES: usize = 4096;
/// The most uncertain inputs (each is one dimension of the draws, one adjoint contraction).
pub const MAX_INPUTS: usize = 64;
/// The most quantiles asked for.
pub const MAX_QUANTILES: usize = 32;
/// Quantiles reported when the document names none.
pub const DEFAULT_QUANTILES: [f64; 2] = [0.05, 0.95];
/// Seed of the draws when `method.sampling.seed` is absent.
pub const DEFAULT_SEED: u64 = 1;

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UncertaintyDocument {
    pub inputs: Vec<InputDocument>,
    #[serde(default)]
    pub method: Option<MethodDocument>,
    #[serde(default)]
    pub quantiles: Option<Vec<f64>>,
}

/// One uncertain input: one draw shared by every pointer in `paths`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputDocument {
    /// The input's label in `contributions`; the first path when absent.
    #[serde(default)]
    pub name: Option<String>,
    pub paths: Vec<String>,
    pub distribution: DistributionName,
    #[serde(default)]
    pub std: Option<f64>,
    #[serde(default)]
    pub relative_std: Option<f64>,
    /// A normal distribution cut at ± this many standard deviations.
    #[serde(default)]
    pub truncation: Option<f64>,
    #[serde(default)]
    pub half_width: Option<f64>,
    #[serde(default)]
    pub relative_half_width: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DistributionName {
    Normal,
    Uniform,
    Lognormal,
}

/// `"first_order"` or `{"sampling": {...}}`.
#[derive(Debug, Clone, PartialEq)]
pub enum MethodDocument {
    FirstOrder,
    Sampling(SamplingDocument),
}

/// By hand: the documents' deserializer hands an object to an enum as a map, which derived
/// enums do not read.
impl<'de> Deserialize<'de> for MethodDocument {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        use serde::de::{Error, MapAccess, Visitor};
        struct MethodVisitor;
        const EXPECTED: &str = "\"first_order\" or {\"sampling\": {\"samples\": N, \"seed\": S}}";
        impl<'de> Visitor<'de> for MethodVisitor {
            type Value = MethodDocument;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(EXPECTED)
            }
            fn visit_str<E: Error>(self, name: &str) -> Result<MethodDocument, E> {
                match name {
                    "first_order" => Ok(MethodDocument::FirstOrder),
                    other => {
                        Err(E::custom(format!("unknown method {other:?}, expected {EXPECTED}")))
                    }
                }
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<MethodDocument, A::Error> {
                let method = match map.next_key::<String>()?.as_deref() {
                    Some("sampling") => MethodDocument::Sampling(map.next_value()?),
                    Some(other) => {
                        return Err(A::Error::custom(format!(
                            "unknown method {other:?}, expected {EXPECTED}"
                        )))
                    }
                    None => return Err(A::Error::custom(format!("expected {EXPECTED}"))),
                };
                if map.next_key::<String>()?.is_some() {
                    return Err(A::Error::custom(format!("one method only: {EXPECTED}")));
                }
                Ok(method)
            }
        }
        deserializer.deserialize_any(MethodVisitor)
    }
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SamplingDocument {
    pub samples: usize,
    #[serde(default)]
    pub seed: Option<u64>,
    /// `"latin_hypercube"` (the default) or `"sobol"`.
    #[serde(default)]
    pub sequence: Option<Sequence>,
}

/// A validated `uncertainty` block.
#[derive(Debug, Clone, PartialEq)]
pub struct Uncertainty {
    pub inputs: Vec<UncertainInput>,
    pub method: Method,
    /// Ascending, each in (0, 1).
    pub quantiles: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct UncertainInput {
    pub name: String,
    pub paths: Vec<String>,
    pub distribution: Distribution,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Mean = nominal, variance gᵀΣg from the adjoint sensitivities.
    FirstOrder,
    /// `samples` draws from `seed`, filling the cube as `sequence` does.
    Sampling { samples: usize, seed: u64, sequence: Sequence },
}

impl Method {
    /// The method as the document writes it (echoed in the result).
    pub fn to_json(self) -> Value {
        match self {
            Self::FirstOrder => Value::from("first_order"),
            Self::Sampling { samples, seed, sequence } => serde_json::json!({"sampling": {
                "samples": samples, "seed": seed, "sequence": sequence.name()
            }}),
        }
    }
}

impl UncertaintyDocument {
    /// Checks the block against `document`, the simulation document that holds it (its numbers
    /// are the nominal values).
    pub fn validate(&self, document: &Value) -> Result<Uncertainty, InputError> {
        const FIELD: &str = "uncertainty";
        if self.inputs.is_empty() {
            return Err(InputError::new("uncertainty.inputs", "name at least one input"));
        }
        if self.inputs.len() > MAX_INPUTS {
            return Err(InputError::limit(
                "uncertainty.inputs",
                format!("at most {MAX_INPUTS} inputs (got {})", self.inputs.len()),
            ));
        }
        let mut inputs: Vec<UncertainInput> = Vec::with_capacity(self.inputs.len());
        for (k, input) in self.inputs.iter().enumerate() {
            let field = format!("{FIELD}.inputs[{k}]");
            let validated = input.validate(&field, document)?;
            for (j, path) in validated.paths.iter().enumerate() {
                if let Some(other) = inputs.iter().position(|i| i.paths.contains(path)) {
                    return Err(InputError::new(
                        format!("{field}.paths[{j}]"),
                        format!("{path} is already uncertain in {FIELD}.inputs[{other}]"),
                    ));
                }
            }
            if let Some(other) = inputs.iter().position(|i| i.name == validated.name) {
                return Err(InputError::new(
                    format!("{field}.name"),
                    format!("{:?} already names {FIELD}.inputs[{other}]", validated.name),
                ));
            }
            inputs.push(validated);
        }
        let method = match &self.method {
            None | Some(MethodDocument::FirstOrder) => Method::FirstOrder,
            Some(MethodDocument::Sampling(s)) => {
                let field = "uncertainty.method.sampling.samples";
                if s.samples < 2 {
                    return Err(InputError::new(
                        field,
                        format!("at least 2 draws, for a spread (got {})", s.samples),
                    ));
                }
                if s.samples > MAX_SAMPLES {
                    return Err(InputError::limit(
                        field,
                        format!("at most {MAX_SAMPLES} draws (got {})", s.samples),
                    ));
                }
                Method::Sampling {
                    samples: s.samples,
                    seed: s.seed.unwrap_or(DEFAULT_SEED),
                    sequence: s.sequence.unwrap_or_default(),
                }
            }
        };
        let quantiles = match &self.quantiles {
            None => DEFAULT_QUANTILES.to_vec(),
            Some(list) => validate_quantiles(list, "uncertainty.quantiles")?,
        };
        Ok(Uncertainty { inputs, method, quantiles })
    }
}

/// Checks a list of quantile levels: each in (0, 1), none twice; returned ascending.
pub fn validate_quantiles(list: &[f64], field: &str) -> Result<Vec<f64>, InputError> {
    if list.len() > MAX_QUANTILES {
        return Err(InputError::limit(
            field,
            format!("at most {MAX_QUANTILES} quantiles (got {})", list.len()),
        ));
    }
    for (i, &q) in list.iter().enumerate() {
        if !(q > 0.0 && q < 1.0) {
            return Err(InputError::new(
                format!("{field}[{i}]"),
                format!("a quantile level must lie strictly between 0 and 1 (got {q})"),
            ));
        }
        if list[..i].contains(&q) {
            return Err(InputError::new(format!("{field}[{i}]"), format!("{q} is listed twice")));
        }
    }
    let mut sorted = list.to_vec();
    sorted.sort_by(f64::total_cmp);
    Ok(sorted)
}

impl InputDocument {
    fn validate(&self, field: &str, document: &Value) -> Result<UncertainInput, InputError> {
        if self.paths.is_empty() {
            return Err(InputError::new(format!("{field}.paths"), "name at least one pointer"));
        }
        for (j, path) in self.paths.iter().enumerate() {
            let at = format!("{field}.paths[{j}]");
            if self.paths[..j].contains(path) {
                return Err(InputError::new(at, format!("{path} is listed twice")));
            }
            check_pointer(document, path).map_err(|message| InputError::new(&at, message))?;
        }
        let positive = |name: &str, value: Option<f64>| -> Result<Option<f64>, InputError> {
            match value {
                Some(v) if !(v.is_finite() && v > 0.0) => Err(InputError::new(
                    format!("{field}.{name}"),
                    format!("must be a positive finite number (got {v})"),
                )),
                other => Ok(other),
            }
        };
        let std = positive("std", self.std)?;
        let relative_std = positive("relative_std", self.relative_std)?;
        let truncation = positive("truncation", self.truncation)?;
        let half_width = positive("half_width", self.half_width)?;
        let relative_half_width = positive("relative_half_width", self.relative_half_width)?;
        let refuse = |name: &str, why: &str| -> InputError {
            InputError::new(format!("{field}.{name}"), why.to_string())
        };
        let not_for = |name: &str, present: bool, kind: &str| -> Result<(), InputError> {
            if present {
                Err(refuse(name, &format!("does not apply to a {kind} distribution")))
            } else {
                Ok(())
            }
        };
        let distribution = match self.distribution {
            DistributionName::Normal => {
                not_for("half_width", half_width.is_some(), "normal")?;
                not_for("relative_half_width", relative_half_width.is_some(), "normal")?;
                let scale = one_of(field, ("std", std), ("relative_std", relative_std))?;
                Distribution::Normal { scale, truncation }
            }
            DistributionName::Uniform => {
                not_for("std", std.is_some(), "uniform")?;
                not_for("relative_std", relative_std.is_some(), "uniform")?;
                not_for("truncation", truncation.is_some(), "uniform")?;
                let half = one_of(
                    field,
                    ("half_width", half_width),
                    ("relative_half_width", relative_half_width),
                )?;
                Distribution::Uniform { half_width: half }
            }
            DistributionName::Lognormal => {
                not_for("std", std.is_some(), "lognormal (give relative_std)")?;
                not_for("truncation", truncation.is_some(), "lognormal")?;
                not_for("half_width", half_width.is_some(), "lognormal")?;
                not_for("relative_half_width", relative_half_width.is_some(), "lognormal")?;
                let relative_std = relative_std.ok_or_else(|| {
                    refuse("relative_std", "a lognormal distribution needs relative_std")
                })?;
                for (j, path) in self.paths.iter().enumerate() {
                    let nominal = document.pointer(path).and_then(Value::as_f64).unwrap_or(0.0);
                    if nominal <= 0.0 {
                        return Err(InputError::new(
                            format!("{field}.paths[{j}]"),
                            format!(
                                "a lognormal input must be positive ({path} is {nominal}); use \
                                 a normal or uniform distribution"
                            ),
                        ));
                    }
                }
                Distribution::Lognormal { relative_std }
            }
        };
        if let Some(name) = &self.name {
            if name.is_empty() {
                return Err(refuse("name", "must not be empty"));
            }
        }
        let name = self.name.clone().unwrap_or_else(|| self.paths[0].clone());
        Ok(UncertainInput { name, paths: self.paths.clone(), distribution })
    }
}

/// Exactly one of an absolute and a relative size.
fn one_of(
    field: &str,
    (absolute_name, absolute): (&str, Option<f64>),
    (relative_name, relative): (&str, Option<f64>),
) -> Result<Scale, InputError> {
    match (absolute, relative) {
        (Some(a), None) => Ok(Scale::Absolute(a)),
        (None, Some(r)) => Ok(Scale::Relative(r)),
        (Some(_), Some(_)) => Err(InputError::new(
            format!("{field}.{relative_name}"),
            format!("give {absolute_name} or {relative_name}, not both"),
        )),
        (None, None) => Err(InputError::new(
            format!("{field}.{relative_name}"),
            format!("give {absolute_name} or {relative_name}"),
        )),
    }
}

/// A pointer must name a number of the document other than the uncertainty block itself.
fn check_pointer(document: &Value, pointer: &str) -> Result<(), String> {
    if !pointer.starts_with('/') {
        return Err(format!("{pointer:?} is not a JSON pointer (it must start with '/')"));
    }
    if pointer == "/uncertainty" || pointer.starts_with("/uncertainty/") {
        return Err(format!("{pointer} is inside the uncertainty block itself"));
    }
    match document.pointer(pointer) {
        Some(Value::Number(_)) => Ok(()),
        Some(other) => Err(format!("{pointer} names {}, not a number", kind_of(other))),
        None => Err(format!("{pointer} does not resolve in the document")),
    }
}
