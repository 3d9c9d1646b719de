//! The `scene` section: the magnetic field, tip loads, gravity and the load stages, validated
//! into a [`Scene`].

use std::collections::HashMap;

use serde::Deserialize;

use super::beam::BeamDocument;
use crate::limits::Limits;
use crate::model::beam::Beam;
use crate::model::checks::{
    check_at_most, check_finite, check_non_negative, check_pair, fmt_number,
};
use crate::model::error::InputError;
use crate::model::scene::{Input, MagneticField, Scene, Stage};

#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneDocument {
    #[serde(default)]
    pub magnetic_field: Option<MagneticFieldDocument>,
    #[serde(default)]
    pub electric_field: Option<f64>,
    #[serde(default)]
    pub tip_force: Option<[f64; 2]>,
    #[serde(default)]
    pub tip_moment: Option<f64>,
    #[serde(default)]
    pub gravity: Option<[f64; 2]>,
    #[serde(default)]
    pub sequence: Option<Vec<StageDocument>>,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MagneticFieldDocument {
    pub strength: f64,
    pub angle_deg: f64,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StageDocument {
    pub ramp: Vec<String>,
    pub steps: usize,
}

impl SceneDocument {
    /// The scene; `document` and `beam` are needed for the checks that couple the two (gravity
    /// needs densities, the electric field must lie inside every strain table in use).
    pub fn validate(self, document: &BeamDocument, beam: &Beam) -> Result<Scene, InputError> {
        self.validate_with(document, beam, &Limits::default())
    }

    /// As [`validate`](Self::validate), with the steps of each stage bounded by `limits`.
    pub fn validate_with(
        self,
        document: &BeamDocument,
        beam: &Beam,
        limits: &Limits,
    ) -> Result<Scene, InputError> {
        let magnetic_field = match &self.magnetic_field {
            Some(h) => MagneticField {
                strength: check_non_negative("scene.magnetic_field.strength", h.strength)?,
                angle: check_finite("scene.magnetic_field.angle_deg", h.angle_deg)?.to_radians(),
            },
            None => MagneticField::default(),
        };
        let electric_field =
            check_finite("scene.electric_field", self.electric_field.unwrap_or(0.0))?;
        let tip_force = check_pair("scene.tip_force", self.tip_force.unwrap_or([0.0; 2]))?;
        let tip_moment = check_finite("scene.tip_moment", self.tip_moment.unwrap_or(0.0))?;
        let gravity = check_pair("scene.gravity", self.gravity.unwrap_or([0.0; 2]))?;

        let in_use = || {
            document.segments.iter().enumerate().filter(|(_, s)| s.length > 0.0).flat_map(
                |(i, s)| s.layers.iter().enumerate().map(move |(j, l)| (i, j, l.material.as_str())),
            )
        };
        if gravity != [0.0, 0.0] {
            for (i, j, name) in in_use() {
                if document.materials.get(name).is_some_and(|m| m.density.is_none()) {
                    return Err(InputError::new(
                        format!("beam.materials.{name}.density"),
                        format!(
                            "required because scene.gravity is non-zero (material used by \
                             beam.segments[{i}].layers[{j}])"
                        ),
                    ));
                }
            }
        }
        for segment in beam.segments.iter().filter(|s| s.length > 0.0) {
            for layer in &segment.layers {
                if let Some(law) = &layer.electrostriction {
                    let max = law.max_field();
                    if electric_field.abs() > max {
                        return Err(InputError::new(
                            "scene.electric_field",
                            format!(
                                "{} V/m is outside the strain table of material `{}` \
                                 (beam.materials.{}.electrostriction.points covers 0 to {} V/m)",
                                fmt_number(electric_field),
                                layer.material,
                                layer.material,
                                fmt_number(max)
                            ),
                        ));
                    }
                }
            }
        }

        let non_zero = |input: Input| match input {
            Input::TipForce => tip_force != [0.0, 0.0],
            Input::TipMoment => tip_moment != 0.0,
            Input::Gravity => gravity != [0.0, 0.0],
            Input::MagneticField => magnetic_field.strength != 0.0,
            Input::ElectricField => electric_field != 0.0,
        };
        let sequence = match &self.sequence {
            None => Scene::default_sequence(),
            Some(stages) => validate_sequence(stages, non_zero, limits)?,
        };
        Ok(Scene { magnetic_field, electric_field, tip_force, tip_moment, gravity, sequence })
    }
}

fn validate_sequence(
    stages: &[StageDocument],
    non_zero: impl Fn(Input) -> bool,
    limits: &Limits,
) -> Result<Vec<Stage>, InputError> {
    if stages.is_empty() {
        return Err(InputError::new(
            "scene.sequence",
            "must list at least one stage (omit `sequence` for the default order)",
        ));
    }
    let mut ramped_by: HashMap<Input, usize> = HashMap::new();
    let mut sequence = Vec::with_capacity(stages.len());
    for (k, stage) in stages.iter().enumerate() {
        let path = format!("scene.sequence[{k}]");
        if stage.ramp.is_empty() {
            return Err(InputError::new(format!("{path}.ramp"), "must name at least one input"));
        }
        let mut ramp = Vec::with_capacity(stage.ramp.len());
        for (r, name) in stage.ramp.iter().enumerate() {
            let input_path = format!("{path}.ramp[{r}]");
            let Some(input) = Input::from_name(name) else {
                let known: Vec<&str> = Input::ALL.iter().map(|i| i.name()).collect();
                return Err(InputError::new(
                    input_path,
                    format!("unknown input `{name}` (known: {})", known.join(", ")),
                ));
            };
            if let Some(previous) = ramped_by.insert(input, k) {
                return Err(InputError::new(
                    input_path,
                    format!("`{name}` is already ramped by scene.sequence[{previous}]"),
                ));
            }
            ramp.push(input);
        }
        if stage.steps < 1 {
            return Err(InputError::new(
                format!("{path}.steps"),
                format!("must be ≥ 1 (got {})", stage.steps),
            ));
        }
        check_at_most(&format!("{path}.steps"), stage.steps, limits.steps_per_stage)?;
        sequence.push(Stage { ramp, steps: stage.steps });
    }
    for input in Input::ALL {
        if non_zero(input) && !ramped_by.contains_key(&input) {
            return Err(InputError::new(
                "scene.sequence",
                format!("scene.{} is non-zero but no stage ramps it", input.name()),
            ));
        }
    }
    Ok(sequence)
}
