//! The `beam` section: width, materials, segments and their layers, validated into a [`Beam`].

use std::collections::{BTreeMap, HashMap};

use serde::Deserialize;

use super::MIN_SEGMENT_FRACTION;
use crate::limits::Limits;
use crate::model::beam::{Beam, Layer, Magnetization, Segment};
use crate::model::checks::{
    check_at_most, check_finite, check_non_negative, check_positive, fmt_number,
};
use crate::model::electrostriction::{Electrostriction, Pchip};
use crate::model::error::InputError;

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
            check_positive(
                format_args!("beam.materials.{name}.youngs_modulus"),
                material.youngs_modulus,
            )?;
            if let Some(density) = material.density {
                check_positive(format_args!("beam.materials.{name}.density"), density)?;
            }
            let law = match &material.electrostriction {
                Some(e) => Some(e.validate(&format!("beam.materials.{name}.electrostriction"))?),
                None => None,
            };
            laws.insert(name.as_str(), law);
        }
        if self.segments.is_empty() {
            return Err(InputError::new("beam.segments", "must list at least one segment"));
        }
        let mut segments = Vec::with_capacity(self.segments.len());
        for (i, segment) in self.segments.iter().enumerate() {
            let path = format_args!("beam.segments[{i}]");
            let length = check_non_negative(format_args!("{path}.length"), segment.length)?;
            if segment.layers.is_empty() {
                return Err(InputError::new(
                    format!("{path}.layers"),
                    "must list at least one layer",
                ));
            }
            check_at_most(
                format_args!("{path}.layers"),
                segment.layers.len(),
                limits.layers_per_segment,
            )?;
            let mut layers = Vec::with_capacity(segment.layers.len());
            for (j, layer) in segment.layers.iter().enumerate() {
                let path = format_args!("beam.segments[{i}].layers[{j}]");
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
                let thickness = check_positive(format_args!("{path}.thickness"), layer.thickness)?;
                let magnetization = match &layer.magnetization {
                    Some(m) => Some(Magnetization {
                        remanence: check_non_negative(
                            format_args!("{path}.magnetization.remanence"),
                            m.remanence,
                        )?,
                        angle: check_finite(
                            format_args!("{path}.magnetization.angle_deg"),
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
