//! The simulation document (docs/documents.md): serde types, and validation into model types with
//! errors that name the field.
//!
//! Two passes, both reporting an [`InputError`] whose `path` is the field
//! (`beam.segments[3].layers[1].thickness`): [`from_value`] deserialises with
//! `serde_path_to_error` (unknown fields, wrong types, missing fields), then
//! [`Simulation::from_document`] checks the values and resolves materials into a [`Beam`], a
//! [`Scene`], a [`SolverConfig`], the objectives and the output settings. Angles are degrees in
//! documents (`_deg`) and radians in the model types.

use std::collections::{BTreeMap, HashMap};

use serde::de::DeserializeOwned;
use serde::Deserialize;

use crate::limits::Limits;
use crate::model::beam::{Beam, Layer, Magnetization, Segment};
use crate::model::config::{Method, SolverConfig};
use crate::model::electrostriction::{Electrostriction, Pchip};
use crate::model::error::InputError;
use crate::model::objectives::{Objective, ObjectiveKind, ObjectiveSpec};
use crate::model::scene::{Input, MagneticField, Scene, Stage};
use crate::model::strict::Strict;

/// Default number of intervals of the output shape (`output.points`).
pub const DEFAULT_OUTPUT_POINTS: usize = 100;

/// Shortest non-zero segment, relative to the beam's length: below it the element stiffness
/// EI/h overflows the scale of the others and no factorisation resolves the spectrum (a segment
/// of 1e-20·L already fails to converge; 1e-16·L still solves).
pub const MIN_SEGMENT_FRACTION: f64 = 1e-12;

/// A validated simulation document, ready to solve.
#[derive(Debug, Clone, PartialEq)]
pub struct Simulation {
    pub beam: Beam,
    pub scene: Scene,
    pub solver: SolverConfig,
    /// In document order; at most one of each kind.
    pub objectives: Vec<Objective>,
    pub output: OutputSpec,
}

/// What the result document contains besides the tip.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OutputSpec {
    /// The shape is sampled at `points + 1` arc lengths s = k L / points.
    pub points: usize,
    /// Include one record per converged increment.
    pub every_step: bool,
}

impl Default for OutputSpec {
    fn default() -> Self {
        Self { points: DEFAULT_OUTPUT_POINTS, every_step: false }
    }
}

impl Simulation {
    /// Parses and validates a simulation document under the default [`Limits`].
    pub fn from_json(doc: &serde_json::Value) -> Result<Self, InputError> {
        Self::from_json_with(doc, &Limits::default())
    }

    /// Parses and validates a simulation document; a value over one of `limits` is an input
    /// error naming the field and the limit.
    pub fn from_json_with(doc: &serde_json::Value, limits: &Limits) -> Result<Self, InputError> {
        if !doc.is_object() {
            return Err(InputError::new("(document)", "must be a JSON object"));
        }
        Self::from_document_with(&from_value::<SimulationDocument>(doc)?, limits)
    }

    /// Validates a deserialised simulation document under the default [`Limits`].
    pub fn from_document(doc: &SimulationDocument) -> Result<Self, InputError> {
        Self::from_document_with(doc, &Limits::default())
    }

    /// Validates a deserialised simulation document under `limits`.
    pub fn from_document_with(
        doc: &SimulationDocument,
        limits: &Limits,
    ) -> Result<Self, InputError> {
        let beam = doc.beam.validate_with(limits)?;
        let scene =
            doc.scene.clone().unwrap_or_default().validate_with(&doc.beam, &beam, limits)?;
        let mut solver = match &doc.solver {
            Some(s) => s.validate_with(limits)?,
            None => SolverConfig::default(),
        };
        let objectives =
            validate_objectives(doc.objectives.as_deref().unwrap_or(&[]), &beam, limits)?;
        let output = match &doc.output {
            Some(o) => o.validate_with(limits)?,
            None => OutputSpec::default(),
        };
        solver.record_steps = output.every_step;
        Ok(Self { beam, scene, solver, objectives, output })
    }
}

/// Deserialises `value` into `T`, naming the offending field on failure: unknown fields, wrong
/// types, missing fields and an array where an object is expected all come back as
/// `InputError { path, message }`.
pub fn from_value<T: DeserializeOwned>(value: &serde_json::Value) -> Result<T, InputError> {
    serde_path_to_error::deserialize(Strict(value)).map_err(|error| {
        let path = error.path().to_string();
        let message = error.inner().to_string();
        parse_error(&path, message)
    })
}

// ---------------------------------------------------------------------------------------------
// Document types (field names are the contract of documents.md).

/// The whole simulation document.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationDocument {
    pub beam: BeamDocument,
    #[serde(default)]
    pub scene: Option<SceneDocument>,
    #[serde(default)]
    pub objectives: Option<Vec<ObjectiveSpec>>,
    #[serde(default)]
    pub solver: Option<SolverDocument>,
    #[serde(default)]
    pub output: Option<OutputDocument>,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BeamDocument {
    pub width: f64,
    #[serde(default)]
    pub clamp_angle_deg: f64,
    /// By name; sorted so that error messages list them in a stable order.
    pub materials: BTreeMap<String, MaterialDocument>,
    pub segments: Vec<SegmentDocument>,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialDocument {
    pub youngs_modulus: f64,
    #[serde(default)]
    pub density: Option<f64>,
    #[serde(default)]
    pub electrostriction: Option<ElectrostrictionDocument>,
}

/// `{"law": "quadratic", "coefficient"}`, `{"law": "saturating", "strain_sat", "field_sat"}` or
/// `{"law": "table", "points"}`. One flat struct (not a tagged enum) so that errors keep the
/// field's path.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ElectrostrictionDocument {
    pub law: LawName,
    #[serde(default)]
    pub coefficient: Option<f64>,
    #[serde(default)]
    pub strain_sat: Option<f64>,
    #[serde(default)]
    pub field_sat: Option<f64>,
    #[serde(default)]
    pub points: Option<Vec<[f64; 2]>>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LawName {
    Quadratic,
    Saturating,
    Table,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmentDocument {
    pub length: f64,
    pub layers: Vec<LayerDocument>,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LayerDocument {
    pub material: String,
    pub thickness: f64,
    #[serde(default)]
    pub magnetization: Option<MagnetizationDocument>,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MagnetizationDocument {
    pub remanence: f64,
    pub angle_deg: f64,
}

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

/// `{"preset": ...}` plus optional overrides of single settings.
#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverDocument {
    #[serde(default)]
    pub preset: Option<String>,
    #[serde(default)]
    pub method: Option<Method>,
    #[serde(default)]
    pub elements: Option<usize>,
    #[serde(default)]
    pub tolerance: Option<f64>,
    #[serde(default)]
    pub max_iterations: Option<usize>,
    #[serde(default)]
    pub max_step_angle_deg: Option<f64>,
    #[serde(default)]
    pub max_halvings: Option<usize>,
    #[serde(default)]
    pub time_limit_ms: Option<u64>,
    /// Largest accepted jump of the bending moment between elements (relative); 0 disables
    /// adaptive refinement.
    #[serde(default)]
    pub refine_tolerance: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputDocument {
    #[serde(default)]
    pub points: Option<usize>,
    #[serde(default)]
    pub every_step: Option<bool>,
    /// JSON pointers to differentiate the outputs by (read by `model::sensitivity::requests`).
    #[serde(default)]
    pub sensitivities: Option<Vec<String>>,
}

// ---------------------------------------------------------------------------------------------
// Validation.

impl BeamDocument {
    /// The beam with materials resolved into its layers, under the default [`Limits`].
    pub fn validate(&self) -> Result<Beam, InputError> {
        self.validate_with(&Limits::default())
    }

    /// The beam with materials resolved into its layers.
    pub fn validate_with(&self, limits: &Limits) -> Result<Beam, InputError> {
        check_at_most("beam.segments", self.segments.len(), limits.segments)?;
        let width = check_positive("beam.width", self.width)?;
        let clamp_angle_deg = check_finite("beam.clamp_angle_deg", self.clamp_angle_deg)?;
        let mut laws: HashMap<&str, Option<Electrostriction>> = HashMap::new();
        for (name, material) in &self.materials {
            let path = format!("beam.materials.{name}");
            check_positive(&format!("{path}.youngs_modulus"), material.youngs_modulus)?;
            if let Some(density) = material.density {
                check_positive(&format!("{path}.density"), density)?;
            }
            let law = match &material.electrostriction {
                Some(e) => Some(e.validate(&format!("{path}.electrostriction"))?),
                None => None,
            };
            laws.insert(name.as_str(), law);
        }
        if self.segments.is_empty() {
            return Err(InputError::new("beam.segments", "must list at least one segment"));
        }
        let mut segments = Vec::with_capacity(self.segments.len());
        for (i, segment) in self.segments.iter().enumerate() {
            let path = format!("beam.segments[{i}]");
            let length = check_non_negative(&format!("{path}.length"), segment.length)?;
            if segment.layers.is_empty() {
                return Err(InputError::new(
                    format!("{path}.layers"),
                    "must list at least one layer",
                ));
            }
            check_at_most(
                &format!("{path}.layers"),
                segment.layers.len(),
                limits.layers_per_segment,
            )?;
            let mut layers = Vec::with_capacity(segment.layers.len());
            for (j, layer) in segment.layers.iter().enumerate() {
                let path = format!("{path}.layers[{j}]");
                let (Some(material), Some(law)) =
                    (self.materials.get(&layer.material), laws.get(layer.material.as_str()))
                else {
                    let known: Vec<&str> = self.materials.keys().map(String::as_str).collect();
                    let known =
                        if known.is_empty() { "none defined".into() } else { known.join(", ") };
                    return Err(InputError::new(
                        format!("{path}.material"),
                        format!("unknown material `{}` (known: {known})", layer.material),
                    ));
                };
                let thickness = check_positive(&format!("{path}.thickness"), layer.thickness)?;
                let magnetization = match &layer.magnetization {
                    Some(m) => Some(Magnetization {
                        remanence: check_non_negative(
                            &format!("{path}.magnetization.remanence"),
                            m.remanence,
                        )?,
                        angle: check_finite(
                            &format!("{path}.magnetization.angle_deg"),
                            m.angle_deg,
                        )?
                        .to_radians(),
                    }),
                    None => None,
                };
                layers.push(Layer {
                    material: layer.material.clone(),
                    thickness,
                    youngs_modulus: material.youngs_modulus,
                    density: material.density,
                    electrostriction: law.clone(),
                    magnetization,
                });
            }
            segments.push(Segment { length, layers });
        }
        let beam = Beam { width, clamp_angle: clamp_angle_deg.to_radians(), segments };
        let total = beam.length();
        if !(total > 0.0 && total.is_finite()) {
            return Err(InputError::new(
                "beam.segments",
                format!("total length must be > 0 (got {})", fmt_number(total)),
            ));
        }
        for (i, segment) in beam.segments.iter().enumerate() {
            if segment.length > 0.0 && segment.length < MIN_SEGMENT_FRACTION * total {
                return Err(InputError::new(
                    format!("beam.segments[{i}].length"),
                    format!(
                        "must be 0 (an absent segment) or at least {} of the beam's length {} m \
                         (got {}): a shorter segment is below what double precision resolves",
                        fmt_number(MIN_SEGMENT_FRACTION),
                        fmt_number(total),
                        fmt_number(segment.length)
                    ),
                ));
            }
        }
        Ok(beam)
    }
}

impl ElectrostrictionDocument {
    /// The law, checked; `path` is the `electrostriction` object's.
    pub fn validate(&self, path: &str) -> Result<Electrostriction, InputError> {
        let given = [
            ("coefficient", self.coefficient.is_some()),
            ("strain_sat", self.strain_sat.is_some()),
            ("field_sat", self.field_sat.is_some()),
            ("points", self.points.is_some()),
        ];
        let (law_name, wanted): (&str, &[&str]) = match self.law {
            LawName::Quadratic => ("quadratic", &["coefficient"]),
            LawName::Saturating => ("saturating", &["strain_sat", "field_sat"]),
            LawName::Table => ("table", &["points"]),
        };
        for (field, present) in given {
            if present && !wanted.contains(&field) {
                return Err(InputError::new(
                    format!("{path}.{field}"),
                    format!(
                        "not a parameter of the `{law_name}` law (it takes {})",
                        wanted.join(", ")
                    ),
                ));
            }
            if !present && wanted.contains(&field) {
                return Err(InputError::new(
                    format!("{path}.{field}"),
                    format!("missing required field of the `{law_name}` law"),
                ));
            }
        }
        let required = |v: Option<f64>| v.unwrap_or(f64::NAN);
        match self.law {
            LawName::Quadratic => Ok(Electrostriction::Quadratic {
                coefficient: check_non_negative(
                    &format!("{path}.coefficient"),
                    required(self.coefficient),
                )?,
            }),
            LawName::Saturating => Ok(Electrostriction::Saturating {
                strain_sat: check_non_negative(
                    &format!("{path}.strain_sat"),
                    required(self.strain_sat),
                )?,
                field_sat: check_positive(&format!("{path}.field_sat"), required(self.field_sat))?,
            }),
            LawName::Table => {
                let points = self.points.as_deref().unwrap_or(&[]);
                validate_table(&format!("{path}.points"), points)
            }
        }
    }
}

fn validate_table(path: &str, points: &[[f64; 2]]) -> Result<Electrostriction, InputError> {
    if points.len() < 2 {
        return Err(InputError::new(
            path,
            format!("a table needs at least 2 points (got {})", points.len()),
        ));
    }
    for (k, p) in points.iter().enumerate() {
        check_finite(&format!("{path}[{k}][0]"), p[0])?;
        check_finite(&format!("{path}[{k}][1]"), p[1])?;
    }
    if points[0] != [0.0, 0.0] {
        return Err(InputError::new(
            format!("{path}[0]"),
            format!(
                "a table starts at [0, 0] (got [{}, {}])",
                fmt_number(points[0][0]),
                fmt_number(points[0][1])
            ),
        ));
    }
    for k in 1..points.len() {
        let (previous, point) = (points[k - 1], points[k]);
        if point[0] <= previous[0] {
            return Err(InputError::new(
                format!("{path}[{k}][0]"),
                format!(
                    "fields must be strictly increasing (got {} after {})",
                    fmt_number(point[0]),
                    fmt_number(previous[0])
                ),
            ));
        }
        if point[1] < previous[1] {
            return Err(InputError::new(
                format!("{path}[{k}][1]"),
                format!(
                    "strains must be non-decreasing (got {} after {})",
                    fmt_number(point[1]),
                    fmt_number(previous[1])
                ),
            ));
        }
    }
    let (x, y) = points.iter().map(|p| (p[0], p[1])).unzip();
    Ok(Electrostriction::Table(Pchip::new(x, y)))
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

impl SolverDocument {
    /// The preset (default `balanced`) with the overrides applied, under the default [`Limits`].
    pub fn validate(&self) -> Result<SolverConfig, InputError> {
        self.validate_with(&Limits::default())
    }

    /// The preset (default `balanced`) with the overrides applied; `solver.elements` and
    /// `solver.time_limit_ms` bounded by `limits`.
    pub fn validate_with(&self, limits: &Limits) -> Result<SolverConfig, InputError> {
        let preset = self.preset.as_deref().unwrap_or("balanced");
        let Some(mut config) = SolverConfig::preset(preset) else {
            return Err(InputError::new(
                "solver.preset",
                format!("unknown preset `{preset}` (known: {})", SolverConfig::PRESETS.join(", ")),
            ));
        };
        if let Some(method) = self.method {
            config.method = method;
        }
        if let Some(elements) = self.elements {
            config.elements = check_at_least_one("solver.elements", elements)?;
            check_at_most("solver.elements", elements, limits.elements)?;
        }
        if let Some(tolerance) = self.tolerance {
            config.tolerance = check_positive("solver.tolerance", tolerance)?;
        }
        if let Some(max_iterations) = self.max_iterations {
            config.max_iterations = check_at_least_one("solver.max_iterations", max_iterations)?;
        }
        if let Some(angle_deg) = self.max_step_angle_deg {
            config.max_step_angle =
                check_positive("solver.max_step_angle_deg", angle_deg)?.to_radians();
        }
        if let Some(max_halvings) = self.max_halvings {
            config.max_halvings = max_halvings;
        }
        if let Some(time_limit_ms) = self.time_limit_ms {
            if time_limit_ms == 0 {
                return Err(InputError::new("solver.time_limit_ms", "must be ≥ 1 (got 0)"));
            }
            check_at_most("solver.time_limit_ms", time_limit_ms, limits.time_limit_ms)?;
            config.time_limit_ms = time_limit_ms;
        }
        if let Some(refine_tolerance) = self.refine_tolerance {
            config.refine_tolerance =
                check_non_negative("solver.refine_tolerance", refine_tolerance)?;
        }
        Ok(config)
    }
}

impl OutputDocument {
    pub fn validate(&self) -> Result<OutputSpec, InputError> {
        self.validate_with(&Limits::default())
    }

    /// The output settings; `output.points` bounded by `limits`.
    pub fn validate_with(&self, limits: &Limits) -> Result<OutputSpec, InputError> {
        let defaults = OutputSpec::default();
        let points = check_at_least_one("output.points", self.points.unwrap_or(defaults.points))?;
        check_at_most("output.points", points, limits.output_points)?;
        Ok(OutputSpec { points, every_step: self.every_step.unwrap_or(defaults.every_step) })
    }
}

/// Validates the `objectives` array of a simulation document: each entry, and at most one
/// objective of each kind (the result has one value per kind).
fn validate_objectives(
    specs: &[ObjectiveSpec],
    beam: &Beam,
    limits: &Limits,
) -> Result<Vec<Objective>, InputError> {
    let mut seen: HashMap<ObjectiveKind, usize> = HashMap::new();
    let mut objectives = Vec::with_capacity(specs.len());
    for (k, spec) in specs.iter().enumerate() {
        let path = format!("objectives[{k}]");
        if let Some(first) = seen.insert(spec.kind, k) {
            return Err(InputError::new(
                format!("{path}.kind"),
                format!(
                    "a second `{}` objective (the first is objectives[{first}])",
                    spec.kind.name()
                ),
            ));
        }
        if let Some(points) = spec.points {
            check_at_most(&format!("{path}.points"), points, limits.output_points)?;
        }
        let objective = Objective::from_spec(spec, &path, beam.length())?;
        if let Objective::Cost(cost) = &objective {
            check_remanence_below_full(beam, cost.remanence_full, &path)?;
        }
        objectives.push(objective);
    }
    Ok(objectives)
}

/// The cost objective prices a layer by its particle fraction `B_r / B_r,full`: a remanence above
/// `remanence_full` would be a fraction above 1.
fn check_remanence_below_full(
    beam: &Beam,
    remanence_full: f64,
    objective_path: &str,
) -> Result<(), InputError> {
    for (i, segment) in beam.segments.iter().enumerate() {
        for (j, layer) in segment.layers.iter().enumerate() {
            if let Some(m) = &layer.magnetization {
                if m.remanence > remanence_full {
                    return Err(InputError::new(
                        format!("beam.segments[{i}].layers[{j}].magnetization.remanence"),
                        format!(
                            "must be ≤ {objective_path}.remanence_full = {} T, the remanence of \
                             the pure particle phase (got {})",
                            fmt_number(remanence_full),
                            fmt_number(m.remanence)
                        ),
                    ));
                }
            }
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Helpers shared with the objectives.

/// Turns a serde error at `path` into an `InputError` naming the field: a missing field is named
/// by its own path, the root by `(document)`.
fn parse_error(path: &str, message: String) -> InputError {
    let path = if path == "." { String::new() } else { path.to_owned() };
    if let Some(field) = message.strip_prefix("missing field `").and_then(|m| m.strip_suffix('`')) {
        let full = if path.is_empty() { field.to_owned() } else { format!("{path}.{field}") };
        return InputError::new(full, "missing required field");
    }
    let path = if path.is_empty() { "(document)".to_owned() } else { path };
    InputError::new(path, message)
}

pub(crate) fn check_finite(path: &str, value: f64) -> Result<f64, InputError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(InputError::new(path, format!("must be a finite number (got {value})")))
    }
}

pub(crate) fn check_positive(path: &str, value: f64) -> Result<f64, InputError> {
    check_finite(path, value)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(InputError::new(path, format!("must be > 0 (got {})", fmt_number(value))))
    }
}

pub(crate) fn check_non_negative(path: &str, value: f64) -> Result<f64, InputError> {
    check_finite(path, value)?;
    if value >= 0.0 {
        Ok(value)
    } else {
        Err(InputError::new(path, format!("must be ≥ 0 (got {})", fmt_number(value))))
    }
}

fn check_at_least_one(path: &str, value: usize) -> Result<usize, InputError> {
    if value >= 1 {
        Ok(value)
    } else {
        Err(InputError::new(path, format!("must be ≥ 1 (got {value})")))
    }
}

/// A count or size over its limit: `at most 10000 (got 20000)`, flagged as a limit.
pub(crate) fn check_at_most<T: PartialOrd + std::fmt::Display>(
    path: &str,
    value: T,
    limit: T,
) -> Result<T, InputError> {
    if value <= limit {
        Ok(value)
    } else {
        Err(InputError::limit(path, Limits::message(limit, value)))
    }
}

fn check_pair(path: &str, value: [f64; 2]) -> Result<[f64; 2], InputError> {
    check_finite(&format!("{path}[0]"), value[0])?;
    check_finite(&format!("{path}[1]"), value[1])?;
    Ok(value)
}

/// Formats a number for messages: plain for 1e-4 ≤ |v| < 1e6, else scientific with a two-digit
/// signed exponent (`-3e-05`, `5.67e+07`), always the shortest form that round-trips.
pub(crate) fn fmt_number(value: f64) -> String {
    let magnitude = value.abs();
    if value == 0.0 || !value.is_finite() || (1e-4..1e6).contains(&magnitude) {
        return format!("{value}");
    }
    let scientific = format!("{value:e}");
    match scientific.split_once('e') {
        Some((mantissa, exponent)) => {
            let (sign, digits) = match exponent.strip_prefix('-') {
                Some(d) => ('-', d),
                None => ('+', exponent),
            };
            format!("{mantissa}e{sign}{digits:0>2}")
        }
        None => scientific,
    }
}

#[cfg(test)]
mod tests {
    use serde_json::{json, Value};

    use super::*;

    fn example() -> Value {
        serde_json::from_str(include_str!("../../examples/m-shape-design.json"))
            .expect("the example is valid JSON")
    }

    /// The example with the value at `pointer` set (its parent object must exist).
    fn with(pointer: &str, value: Value) -> Value {
        let mut doc = example();
        let (parent, key) = pointer.rsplit_once('/').expect("a pointer with a key");
        match doc.pointer_mut(parent) {
            Some(Value::Object(map)) => {
                map.insert(key.to_owned(), value);
            }
            Some(Value::Array(list)) => {
                let index: usize = key.parse().expect("an index");
                list[index] = value;
            }
            _ => panic!("no object or array at {parent} in the example"),
        }
        doc
    }

    /// The example with the key at the end of `pointer` removed.
    fn without(pointer: &str) -> Value {
        let mut doc = example();
        let (parent, key) = pointer.rsplit_once('/').expect("a pointer with a key");
        doc.pointer_mut(parent).and_then(Value::as_object_mut).expect("parent object").remove(key);
        doc
    }

    /// Asserts that `doc` fails validation at `path` with a message containing `fragment`.
    fn fails(doc: &Value, path: &str, fragment: &str) {
        match Simulation::from_json(doc) {
            Ok(_) => panic!("expected an error at {path}, the document validated"),
            Err(e) => {
                assert_eq!(e.path, path, "message: {}", e.message);
                assert!(e.message.contains(fragment), "{path}: `{}` lacks `{fragment}`", e.message);
            }
        }
    }

    #[test]
    fn the_example_validates_into_model_units() {
        let sim = Simulation::from_json(&example()).expect("valid");
        assert_eq!(sim.beam.segments.len(), 8);
        assert!((sim.beam.length() - 0.03).abs() < 1e-15);
        let patch = sim.beam.segments[3].layers[2].magnetization.expect("segment 4 has a patch");
        assert!((patch.angle - std::f64::consts::PI).abs() < 1e-15);
        assert_eq!(patch.remanence, 0.3);
        assert!((sim.scene.magnetic_field.angle - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert_eq!(sim.scene.sequence, Scene::default_sequence());
        assert_eq!(sim.scene.tip_force, [0.01, 0.0]);
        assert_eq!(sim.solver, SolverConfig::default());
        assert_eq!(sim.objectives.len(), 3);
        assert_eq!(sim.output, OutputSpec { points: 100, every_step: false });
        assert!(sim.beam.segments[0].layers[0].electrostriction.is_some());
        assert!(sim.beam.segments[0].layers[1].electrostriction.is_none());
    }

    #[test]
    fn the_ramp_example_validates() {
        let doc = serde_json::from_str(include_str!("../../examples/ramp-design.json"))
            .expect("the example is valid JSON");
        let sim = Simulation::from_json(&doc).expect("valid");
        assert_eq!(sim.scene.tip_force, [0.0, -0.01]);
        assert!(matches!(
            sim.objectives.first(),
            Some(Objective::Shape { target: crate::model::objectives::Target::Ramp, points: 100 })
        ));
    }

    #[test]
    fn negative_thickness_names_the_layer() {
        let doc = with("/beam/segments/3/layers/1/thickness", json!(-3e-5));
        let e = Simulation::from_json(&doc).expect_err("negative thickness");
        assert_eq!(e.to_string(), "beam.segments[3].layers[1].thickness: must be > 0 (got -3e-05)");
    }

    #[test]
    fn geometry_rules() {
        fails(&with("/beam/width", json!(0.0)), "beam.width", "must be > 0 (got 0)");
        fails(&with("/beam/segments/2/length", json!(-1e-3)), "beam.segments[2].length", "≥ 0");
        let mut doc = example();
        for i in 0..8 {
            doc["beam"]["segments"][i]["length"] = json!(0.0);
        }
        fails(&doc, "beam.segments", "total length must be > 0 (got 0)");
        fails(&with("/beam/segments", json!([])), "beam.segments", "at least one segment");
        fails(
            &with("/beam/segments/0/layers", json!([])),
            "beam.segments[0].layers",
            "at least one",
        );
        fails(
            &with("/beam/segments/2/length", json!(1e-200)),
            "beam.segments[2].length",
            "must be 0 (an absent segment) or at least 1e-12 of the beam's length",
        );
        // A zero-length segment is allowed.
        let sim = Simulation::from_json(&with("/beam/segments/0/length", json!(0.0))).expect("ok");
        assert!((sim.beam.length() - 0.02625).abs() < 1e-15);
    }

    #[test]
    fn material_rules() {
        let doc = with("/beam/segments/1/layers/2/material", json!("rubber"));
        fails(&doc, "beam.segments[1].layers[2].material", "unknown material `rubber`");
        fails(&doc, "beam.segments[1].layers[2].material", "known: eap, mae, passive");
        let doc = with("/beam/materials/passive/youngs_modulus", json!(-2e7));
        fails(&doc, "beam.materials.passive.youngs_modulus", "must be > 0 (got -2e+07)");
        let doc = with("/beam/materials/mae/density", json!(0.0));
        fails(&doc, "beam.materials.mae.density", "must be > 0");
        let doc = with("/beam/segments/5/layers/2/magnetization/remanence", json!(-0.1));
        fails(&doc, "beam.segments[5].layers[2].magnetization.remanence", "must be ≥ 0 (got -0.1)");
    }

    #[test]
    fn gravity_needs_densities_of_layers_in_use() {
        let doc = with("/scene/gravity", json!([0.0, -9.81]));
        fails(&doc, "beam.materials.eap.density", "required because scene.gravity is non-zero");
        fails(&doc, "beam.materials.eap.density", "beam.segments[0].layers[0]");
        let mut doc = doc;
        for name in ["eap", "passive", "mae"] {
            doc["beam"]["materials"][name]["density"] = json!(1200.0);
        }
        let sim = Simulation::from_json(&doc).expect("densities given");
        assert_eq!(sim.scene.gravity, [0.0, -9.81]);
        // Zero gravity needs no density.
        Simulation::from_json(&with("/scene/gravity", json!([0.0, 0.0]))).expect("no gravity");
    }

    #[test]
    fn electrostriction_rules() {
        let law = "/beam/materials/eap/electrostriction";
        let at = "beam.materials.eap.electrostriction";
        fails(
            &with(&format!("{law}/strain_sat"), json!(-0.01)),
            &format!("{at}.strain_sat"),
            "≥ 0",
        );
        fails(&with(&format!("{law}/field_sat"), json!(0.0)), &format!("{at}.field_sat"), "> 0");
        let doc = with(law, json!({"law": "quadratic", "coefficient": -1e-18}));
        fails(&doc, &format!("{at}.coefficient"), "must be ≥ 0 (got -1e-18)");
        let doc = with(law, json!({"law": "saturating", "strain_sat": 0.01}));
        fails(&doc, &format!("{at}.field_sat"), "missing required field of the `saturating` law");
        let doc = with(law, json!({"law": "quadratic", "coefficient": 1e-18, "field_sat": 1e7}));
        fails(&doc, &format!("{at}.field_sat"), "not a parameter of the `quadratic` law");
        let doc = with(law, json!({"law": "table", "points": [[0.0, 0.0]]}));
        fails(&doc, &format!("{at}.points"), "at least 2 points (got 1)");
        let doc = with(law, json!({"law": "table", "points": [[1e6, 0.0], [6e7, 0.01]]}));
        fails(&doc, &format!("{at}.points[0]"), "starts at [0, 0] (got [1e+06, 0])");
        let doc = with(law, json!({"law": "table", "points": [[0, 0], [3e7, 1e-3], [3e7, 2e-3]]}));
        fails(&doc, &format!("{at}.points[2][0]"), "strictly increasing (got 3e+07 after 3e+07)");
        let doc = with(law, json!({"law": "table", "points": [[0, 0], [3e7, 2e-3], [6e7, 1e-3]]}));
        fails(&doc, &format!("{at}.points[2][1]"), "non-decreasing (got 0.001 after 0.002)");
        let doc = with(law, json!({"law": "linear"}));
        fails(&doc, &format!("{at}.law"), "unknown variant `linear`");
    }

    #[test]
    fn electric_field_must_lie_inside_tables() {
        let law = "/beam/materials/eap/electrostriction";
        let doc = with(law, json!({"law": "table", "points": [[0, 0], [2e7, 1e-3], [4e7, 4e-3]]}));
        fails(
            &doc,
            "scene.electric_field",
            "5e+07 V/m is outside the strain table of material `eap`",
        );
        fails(&doc, "scene.electric_field", "covers 0 to 4e+07 V/m");
        let mut doc = doc;
        doc["scene"]["electric_field"] = json!(-4e7);
        let sim = Simulation::from_json(&doc).expect("|E| at the table's end is inside");
        let strain =
            sim.beam.segments[0].layers[0].electrostriction.as_ref().map(|l| l.strain(-4e7));
        assert_eq!(strain, Some(4e-3));
    }

    #[test]
    fn sequence_rules() {
        let stages = |v: Value| with("/scene/sequence", v);
        // The example has no `sequence`: an explicit one needs adding.
        fails(&with_sequence(json!([])), "scene.sequence", "at least one stage");
        let doc = stages(json!([{"ramp": ["tip_force", "magnetc_field"], "steps": 2}]));
        fails(&doc, "scene.sequence[0].ramp[1]", "unknown input `magnetc_field`");
        fails(&doc, "scene.sequence[0].ramp[1]", "known: tip_force, tip_moment, gravity");
        let doc = stages(json!([{"ramp": ["tip_force"], "steps": 0}]));
        fails(&doc, "scene.sequence[0].steps", "must be ≥ 1 (got 0)");
        let doc = stages(json!([
            {"ramp": ["tip_force", "magnetic_field"], "steps": 1},
            {"ramp": ["electric_field", "magnetic_field"], "steps": 15}
        ]));
        fails(
            &doc,
            "scene.sequence[1].ramp[1]",
            "`magnetic_field` is already ramped by scene.sequence[0]",
        );
        let doc = stages(json!([{"ramp": ["tip_force", "magnetic_field"], "steps": 3}]));
        fails(&doc, "scene.sequence", "scene.electric_field is non-zero but no stage ramps it");
        let doc = stages(json!([{"ramp": [], "steps": 3}]));
        fails(&doc, "scene.sequence[0].ramp", "at least one input");
        // A zero input need not be ramped; a valid custom order is kept as written.
        let doc = stages(json!([
            {"ramp": ["electric_field"], "steps": 4},
            {"ramp": ["magnetic_field", "tip_force"], "steps": 7}
        ]));
        let sim = Simulation::from_json(&doc).expect("valid custom sequence");
        assert_eq!(
            sim.scene.sequence,
            vec![
                Stage { ramp: vec![Input::ElectricField], steps: 4 },
                Stage { ramp: vec![Input::MagneticField, Input::TipForce], steps: 7 },
            ]
        );
    }

    fn with_sequence(v: Value) -> Value {
        let mut doc = example();
        doc["scene"]["sequence"] = v;
        doc
    }

    #[test]
    fn solver_rules() {
        let solver = |v: Value| with("/solver", v);
        fails(
            &solver(json!({"preset": "quick"})),
            "solver.preset",
            "unknown preset `quick` (known: fast, balanced, accurate)",
        );
        fails(&solver(json!({"elements": 0})), "solver.elements", "must be ≥ 1 (got 0)");
        fails(&solver(json!({"tolerance": 0.0})), "solver.tolerance", "must be > 0");
        fails(&solver(json!({"max_step_angle_deg": -5.0})), "solver.max_step_angle_deg", "> 0");
        fails(&solver(json!({"time_limit_ms": 0})), "solver.time_limit_ms", "≥ 1");
        fails(&solver(json!({"method": "fem-p4"})), "solver.method", "unknown variant `fem-p4`");
        let doc = solver(json!({"preset": "fast", "method": "fem-p3", "max_step_angle_deg": 18.0,
                                "max_halvings": 3, "elements": 40}));
        let config = Simulation::from_json(&doc).expect("valid").solver;
        let fast = SolverConfig::preset("fast").expect("preset");
        assert_eq!(config.method, Method::FemP3);
        assert_eq!(config.elements, 40);
        assert_eq!(config.max_halvings, 3);
        assert!((config.max_step_angle - 0.1 * std::f64::consts::PI).abs() < 1e-15);
        assert_eq!(config.tolerance, fast.tolerance);
        let config = Simulation::from_json(&without("/solver")).expect("valid").solver;
        assert_eq!(config, SolverConfig::default());
    }

    #[test]
    fn refine_tolerance_override() {
        let solver = |v: Value| with("/solver", v);
        fails(&solver(json!({"refine_tolerance": -1e-3})), "solver.refine_tolerance", "≥ 0");
        let config = |v: Value| Simulation::from_json(&solver(v)).expect("valid").solver;
        let accurate = SolverConfig::preset("accurate").expect("preset");
        assert_eq!(
            config(json!({"preset": "accurate"})).refine_tolerance,
            accurate.refine_tolerance
        );
        assert_eq!(
            config(json!({"preset": "accurate", "refine_tolerance": 0.0})).refine_tolerance,
            0.0
        );
        assert_eq!(config(json!({"refine_tolerance": 2e-3})).refine_tolerance, 2e-3);
        let check = SolverDocument { refine_tolerance: Some(f64::NAN), ..Default::default() };
        assert_eq!(check.validate().expect_err("NaN").path, "solver.refine_tolerance");
    }

    #[test]
    fn output_rules() {
        fails(&with("/output", json!({"points": 0})), "output.points", "must be ≥ 1 (got 0)");
        let sim = Simulation::from_json(&with("/output", json!({"every_step": true}))).expect("ok");
        assert_eq!(sim.output, OutputSpec { points: 100, every_step: true });
    }

    #[test]
    fn parse_errors_name_the_field() {
        let mut doc = example();
        doc["beam"]["segments"][0]["layers"][0]["thikness"] = json!(3e-5);
        let e = Simulation::from_json(&doc).expect_err("unknown field");
        assert_eq!(e.path, "beam.segments[0].layers[0].thikness", "{e}");
        assert!(e.message.contains("unknown field `thikness`"), "{e}");
        fails(&with("/beam/width", json!("wide")), "beam.width", "invalid type: string \"wide\"");
        let doc = without("/beam/segments/2/layers/1/thickness");
        fails(&doc, "beam.segments[2].layers[1].thickness", "missing required field");
        fails(&without("/beam"), "beam", "missing required field");
        fails(&with("/scene/tip_force", json!([0.01])), "scene.tip_force", "invalid length 1");
        fails(
            &with("/objectives/0/kind", json!("speed")),
            "objectives[0].kind",
            "unknown variant `speed`",
        );
        fails(&json!([1, 2]), "(document)", "must be a JSON object");
    }

    #[test]
    fn non_finite_numbers_are_rejected() {
        // JSON cannot spell them, but documents built in code can.
        let mut doc: SimulationDocument = from_value(&example()).expect("parses");
        doc.beam.segments[1].layers[0].thickness = f64::INFINITY;
        let e = Simulation::from_document(&doc).expect_err("infinite thickness");
        assert_eq!(e.path, "beam.segments[1].layers[0].thickness");
        assert!(e.message.contains("finite"), "{e}");
        let mut doc: SimulationDocument = from_value(&example()).expect("parses");
        doc.scene.as_mut().expect("scene").electric_field = Some(f64::NAN);
        let e = Simulation::from_document(&doc).expect_err("NaN field");
        assert_eq!(e.path, "scene.electric_field");
    }

    #[test]
    fn objective_rules() {
        let objectives = |v: Value| with("/objectives", v);
        let doc = objectives(json!([{"kind": "cost"}, {"kind": "cost", "price_per_kg": 1}]));
        fails(&doc, "objectives[1].kind", "a second `cost` objective (the first is objectives[0])");
        let doc = objectives(json!([{"kind": "cost", "target": "ramp"}]));
        fails(&doc, "objectives[0].target", "belongs to a `shape` objective, not to a `cost` one");
        fails(&objectives(json!([{"kind": "shape"}])), "objectives[0].target", "needs a target");
        let doc = objectives(json!([{"kind": "shape", "target": "w-shape"}]));
        fails(&doc, "objectives[0].target", "unknown target `w-shape` (known: m-shape, ramp");
        let doc =
            objectives(json!([{"kind": "shape", "target": {"panels": [[0.5, 10], [0.4, 0]]}}]));
        fails(&doc, "objectives[0].target.panels", "fractions must sum to 1 (got 0.9)");
        let doc =
            objectives(json!([{"kind": "shape", "target": {"panels": [[1.5, 0], [-0.5, 0]]}}]));
        fails(&doc, "objectives[0].target.panels[1][0]", "must be > 0 (got -0.5)");
        let doc = objectives(json!([{"kind": "shape", "target": {"points": [[0, 0], [0.02, 0]]}}]));
        fails(&doc, "objectives[0].target", "the polyline is 0.02 m long but the beam is 0.03 m");
        let doc =
            objectives(json!([{"kind": "shape", "target": {"points": [[0.001, 0], [0.031, 0]]}}]));
        fails(&doc, "objectives[0].target.points[0]", "must start at the clamp [0, 0]");
        let doc = objectives(json!([{"kind": "shape", "target": {"pionts": [[0, 0], [0.03, 0]]}}]));
        fails(&doc, "objectives[0].target", "unknown field `pionts`");
        let doc = objectives(json!([{"kind": "shape", "target": {"panels": [[1.0, "up"]]}}]));
        fails(&doc, "objectives[0].target.panels[0][1]", "invalid type: string \"up\"");
        let doc = objectives(json!([{"kind": "cost", "remanence_full": 0}]));
        fails(&doc, "objectives[0].remanence_full", "must be > 0");
        let doc = objectives(json!([{"kind": "shape", "target": "ramp", "points": 0}]));
        fails(&doc, "objectives[0].points", "must be ≥ 1 (got 0)");
        // Within 1e-3·L the polyline's length is accepted.
        let doc =
            objectives(json!([{"kind": "shape", "target": {"points": [[0, 0], [0.03002, 0]]}}]));
        Simulation::from_json(&doc).expect("length within tolerance");
    }

    #[test]
    fn numbers_in_messages_look_like_their_source() {
        assert_eq!(fmt_number(-3e-5), "-3e-05");
        assert_eq!(fmt_number(5.67e7), "5.67e+07");
        assert_eq!(fmt_number(0.3), "0.3");
        assert_eq!(fmt_number(7e4), "70000");
        assert_eq!(fmt_number(1.5e-120), "1.5e-120");
        assert_eq!(fmt_number(0.0), "0");
    }
}
