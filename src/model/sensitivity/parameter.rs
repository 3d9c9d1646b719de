//! The numbers of a simulation document the solver differentiates, named by JSON pointer, and
//! how each one changes the model. A pointer that names anything else is an input error that
//! names its entry of `output.sensitivities`.

use std::borrow::Cow;
use std::sync::Arc;

use serde_json::Value;

use crate::model::checks::kind_of;
use crate::model::document::Simulation;
use crate::model::error::InputError;
use crate::model::objectives::Objective;

/// Relative step of the central differences of section properties (smooth in every parameter):
/// truncation ~1e-12, round-off ~1e-10 relative.
const RELATIVE_STEP: f64 = 1e-6;
/// Absolute step for a parameter whose value is zero (loads and remanences enter linearly, so
/// any step is exact; an even electrostriction law has zero slope at E = 0 either way).
const ZERO_STEP: f64 = 1e-6;
/// Step of an angle (degrees): 1.7e-6 rad keeps both errors of sin/cos below 1e-10.
const ANGLE_STEP_DEG: f64 = 1e-4;

/// What a pointer names.
#[derive(Debug, Clone, PartialEq)]
pub enum Parameter {
    SegmentLength {
        segment: usize,
    },
    LayerThickness {
        segment: usize,
        layer: usize,
    },
    Remanence {
        segment: usize,
        layer: usize,
    },
    MagnetizationAngle {
        segment: usize,
        layer: usize,
    },
    YoungsModulus {
        material: String,
    },
    Density {
        material: String,
    },
    Width,
    MagneticFieldStrength,
    MagneticFieldAngle,
    ElectricField,
    TipForce {
        component: usize,
    },
    TipMoment,
    Gravity {
        component: usize,
    },
    /// A constant of the cost objective (`objectives[k]`).
    CostConstant {
        field: CostField,
    },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CostField {
    PricePerKg,
    ParticleDensity,
    RemanenceFull,
}

/// One entry of `output.sensitivities`, checked against the document.
#[derive(Debug, Clone, PartialEq)]
pub struct Request {
    /// Shared, not copied: a prepared simulation makes its requests once per solve.
    pub pointer: Arc<str>,
    /// `output.sensitivities[k]`, for errors.
    pub field: Arc<str>,
    pub parameter: Parameter,
    /// The number in the document (document units: degrees for `_deg`).
    pub value: f64,
    /// Step of the central differences, in document units.
    pub step: f64,
}

/// What can be differentiated, for error messages.
const SUPPORTED: &str = "segment lengths, layer thicknesses, remanences and magnetisation angles, \
     material moduli and densities, the width, the magnetic field's strength and angle, the \
     electric field, the tip force, the tip moment, gravity and the cost objective's constants";

/// The `output.sensitivities` entries of `doc` (validated as `simulation`), in order; empty when
/// the document asks for none.
pub fn requests(doc: &Value, simulation: &Simulation) -> Result<Vec<Request>, InputError> {
    let Some(list) = doc.pointer("/output/sensitivities") else {
        return Ok(Vec::new());
    };
    let Some(entries) = list.as_array() else {
        return Err(InputError::new("output.sensitivities", "must be an array of JSON pointers"));
    };
    entries
        .iter()
        .enumerate()
        .map(|(k, entry)| {
            let field = format!("output.sensitivities[{k}]");
            let pointer = entry.as_str().ok_or_else(|| {
                InputError::new(
                    &field,
                    "must be a JSON pointer (a string such as \"/scene/electric_field\")",
                )
            })?;
            request(doc, simulation, pointer, field)
        })
        .collect()
}

fn request(
    doc: &Value,
    simulation: &Simulation,
    pointer: &str,
    field: String,
) -> Result<Request, InputError> {
    let value = number_at(doc, pointer).map_err(|message| InputError::new(&field, message))?;
    let parameter = classify(pointer).ok_or_else(|| {
        InputError::new(
            &field,
            format!("the solver does not differentiate {pointer} (it differentiates {SUPPORTED})"),
        )
    })?;
    request_for(simulation, &Arc::from(pointer), &Arc::from(field), parameter, value)
}

/// The request for `parameter` (named by `pointer`, reported as `field`) at the document's
/// `value`, checked against `simulation`: a typed document that was written the number directly
/// (`document::PreparedSimulation`) asks through this, without a JSON tree.
pub(crate) fn request_for(
    simulation: &Simulation,
    pointer: &Arc<str>,
    field: &Arc<str>,
    parameter: Parameter,
    value: f64,
) -> Result<Request, InputError> {
    match &parameter {
        Parameter::SegmentLength { segment }
            if simulation.beam.segments[*segment].length <= 0.0 =>
        {
            return Err(InputError::new(
                &**field,
                format!(
                    "{pointer} is zero: an absent segment has no elements, so the derivative \
                     along its length is not defined on this discretisation"
                ),
            ));
        }
        Parameter::CostConstant { .. } => {
            let index = pointer.split('/').nth(2).and_then(|t| t.parse::<usize>().ok());
            let is_cost = index
                .and_then(|i| simulation.objectives.get(i))
                .is_some_and(|o| matches!(o, Objective::Cost(_)));
            if !is_cost {
                return Err(InputError::new(
                    &**field,
                    format!("{pointer} is not in a cost objective"),
                ));
            }
        }
        _ => {}
    }
    let step = if is_angle(&parameter) {
        ANGLE_STEP_DEG
    } else if value != 0.0 {
        RELATIVE_STEP * value.abs()
    } else {
        ZERO_STEP
    };
    Ok(Request { pointer: pointer.clone(), field: field.clone(), parameter, value, step })
}

/// The number `pointer` names in `doc`. (The design layer's `resolve_number` does the same for a
/// problem's base; the model does not depend on the design layer.)
fn number_at(doc: &Value, pointer: &str) -> Result<f64, String> {
    if !pointer.starts_with('/') {
        return Err(format!("{pointer:?} is not a JSON pointer (it must start with '/')"));
    }
    let mut target = doc;
    for token in tokens(pointer) {
        let next = match target {
            Value::Object(map) => map.get(token.as_ref()),
            Value::Array(list) => token.parse::<usize>().ok().and_then(|i| list.get(i)),
            _ => None,
        };
        target = next.ok_or_else(|| format!("{pointer} does not resolve in the document"))?;
    }
    match target {
        Value::Number(n) => n.as_f64().ok_or_else(|| format!("{pointer} is not a finite number")),
        other => Err(format!("{pointer} names {}, not a number", kind_of(other))),
    }
}

/// The reference tokens of a pointer, RFC 6901 escapes decoded (allocating only for those).
fn tokens(pointer: &str) -> impl Iterator<Item = Cow<'_, str>> {
    pointer.split('/').skip(1).map(|t| {
        if t.contains('~') {
            Cow::Owned(t.replace("~1", "/").replace("~0", "~"))
        } else {
            Cow::Borrowed(t)
        }
    })
}

fn is_angle(parameter: &Parameter) -> bool {
    matches!(parameter, Parameter::MagnetizationAngle { .. } | Parameter::MagneticFieldAngle)
}

/// The parameter a pointer names, from its tokens (RFC 6901 escapes decoded).
pub(crate) fn classify(pointer: &str) -> Option<Parameter> {
    // A differentiable number is at most seven tokens deep; the tokens borrow from the pointer
    // unless they hold escapes (no allocation for the usual pointer).
    let mut owned: [Cow<str>; 8] = Default::default();
    let mut count = 0;
    for token in tokens(pointer) {
        *owned.get_mut(count)? = token;
        count += 1;
    }
    let borrowed: [&str; 8] = std::array::from_fn(|i| owned[i].as_ref());
    classify_tokens(&borrowed[..count])
}

fn classify_tokens(tokens: &[&str]) -> Option<Parameter> {
    let index = |t: &str| t.parse::<usize>().ok();
    let component = |t: &str| index(t).filter(|&c| c < 2);
    Some(match tokens {
        ["beam", "width"] => Parameter::Width,
        ["beam", "segments", s, "length"] => Parameter::SegmentLength { segment: index(s)? },
        ["beam", "segments", s, "layers", l, "thickness"] => {
            Parameter::LayerThickness { segment: index(s)?, layer: index(l)? }
        }
        ["beam", "segments", s, "layers", l, "magnetization", "remanence"] => {
            Parameter::Remanence { segment: index(s)?, layer: index(l)? }
        }
        ["beam", "segments", s, "layers", l, "magnetization", "angle_deg"] => {
            Parameter::MagnetizationAngle { segment: index(s)?, layer: index(l)? }
        }
        ["beam", "materials", m, "youngs_modulus"] => {
            Parameter::YoungsModulus { material: (*m).to_owned() }
        }
        ["beam", "materials", m, "density"] => Parameter::Density { material: (*m).to_owned() },
        ["scene", "magnetic_field", "strength"] => Parameter::MagneticFieldStrength,
        ["scene", "magnetic_field", "angle_deg"] => Parameter::MagneticFieldAngle,
        ["scene", "electric_field"] => Parameter::ElectricField,
        ["scene", "tip_force", c] => Parameter::TipForce { component: component(c)? },
        ["scene", "tip_moment"] => Parameter::TipMoment,
        ["scene", "gravity", c] => Parameter::Gravity { component: component(c)? },
        ["objectives", k, name] => {
            index(k)?;
            let field = match *name {
                "price_per_kg" => CostField::PricePerKg,
                "particle_density" => CostField::ParticleDensity,
                "remanence_full" => CostField::RemanenceFull,
                _ => return None,
            };
            Parameter::CostConstant { field }
        }
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pointers_name_their_parameters() {
        assert_eq!(
            classify("/beam/segments/1/layers/2/magnetization/remanence"),
            Some(Parameter::Remanence { segment: 1, layer: 2 })
        );
        assert_eq!(
            classify("/beam/materials/a~1b/youngs_modulus"),
            Some(Parameter::YoungsModulus { material: "a/b".into() })
        );
        assert_eq!(classify("/scene/tip_force/1"), Some(Parameter::TipForce { component: 1 }));
        assert_eq!(classify("/scene/tip_force/2"), None);
        assert_eq!(classify("/solver/elements"), None);
        assert_eq!(classify("/output/points"), None);
        assert_eq!(classify("/scene/sequence/1/steps"), None);
    }
}
