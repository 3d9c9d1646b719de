//! The quantities through which a document's numbers reach the discrete problem and the cost:
//! per segment its section (EI, eigen-curvature, magnetic moment, mass per length), length and
//! cost, and the scene's loads. A parameter's derivative is the central difference of these
//! (cheap: only the segments a parameter touches are recomputed, and only they enter the
//! contraction), never of a solve.

use super::parameter::{CostField, Parameter};
use crate::model::beam::{Beam, Section, Segment};
use crate::model::objectives::CostParameters;
use crate::model::scene::{MagneticField, Scene};

/// The model inputs at the document's values.
#[derive(Debug, Clone)]
pub(super) struct ModelInputs {
    pub segments: Vec<SegmentInputs>,
    pub gravity: [f64; 2],
    settings: Settings,
}

/// What one segment contributes to the discrete problem and the cost.
#[derive(Debug, Clone, Copy)]
pub(super) struct SegmentInputs {
    pub stiffness: f64,
    /// K_s at the final state's electric field and at the preloaded state's.
    pub eigen_final: f64,
    pub eigen_preload: f64,
    /// Body-frame magnetic moment per unit length and unit H (`Section::magnetic_moment`).
    pub moment: [f64; 2],
    /// The magnetic couple field Q at full field strength.
    pub couple: [f64; 2],
    /// ρA; `None` when some layer has no density.
    pub mass: Option<f64>,
    pub length: f64,
    /// f_cost of the segment (zero without a cost objective).
    pub cost: f64,
}

/// The numbers shared by every segment's inputs.
#[derive(Debug, Clone, Copy)]
struct Settings {
    width: f64,
    field: MagneticField,
    electric_field: f64,
    /// Levels of the electric field at the final and the preloaded state.
    electric_levels: [f64; 2],
    cost_parameters: Option<CostParameters>,
}

/// The derivative of the model inputs in one parameter: the segments it touches, with the
/// derivatives of their quantities, and the derivatives of the scene's loads.
#[derive(Debug, Clone, Default)]
pub(super) struct InputDerivative {
    pub segments: Vec<(usize, SegmentDerivative)>,
    pub tip_force: [f64; 2],
    pub tip_moment: f64,
    pub gravity: [f64; 2],
    /// Whether the parameter is the magnetic field (strength or angle) or the electric field:
    /// those move only if some stage ramps them.
    pub magnetic_field_moves: bool,
    pub electric_field_moves: bool,
}

/// Derivatives of one segment's [`SegmentInputs`] (a missing density counts as zero mass).
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct SegmentDerivative {
    pub stiffness: f64,
    pub eigen_final: f64,
    pub eigen_preload: f64,
    pub couple: [f64; 2],
    pub mass: f64,
    pub length: f64,
    pub cost: f64,
}

/// Which state's eigen-curvature a contraction uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum At {
    Final,
    Preload,
}

impl SegmentDerivative {
    pub fn eigen_curvature(&self, at: At) -> f64 {
        match at {
            At::Final => self.eigen_final,
            At::Preload => self.eigen_preload,
        }
    }
}

impl InputDerivative {
    /// d f_cost / dp.
    pub fn cost(&self) -> f64 {
        self.segments.iter().map(|(_, d)| d.cost).sum()
    }

    /// Σ over the touched segments of `d.length · per_segment[s]`: the move of a point whose
    /// partial derivatives in the segment lengths are `per_segment`.
    pub fn along_lengths(&self, per_segment: &[[f64; 2]]) -> [f64; 2] {
        self.segments.iter().fold([0.0, 0.0], |acc, (s, d)| {
            [acc[0] + d.length * per_segment[*s][0], acc[1] + d.length * per_segment[*s][1]]
        })
    }

    /// Σ over the touched segments of `d.length · per_segment[s]`, for a scalar.
    pub fn length_dot(&self, per_segment: &[f64]) -> f64 {
        self.segments.iter().map(|(s, d)| d.length * per_segment[*s]).sum()
    }
}

impl ModelInputs {
    /// The inputs of `beam` (whose segments have `sections`) under `scene`.
    pub fn new(
        beam: &Beam,
        sections: &[Section],
        scene: &Scene,
        cost_parameters: Option<CostParameters>,
        electric_levels: [f64; 2],
    ) -> Self {
        let settings = Settings {
            width: beam.width,
            field: scene.magnetic_field,
            electric_field: scene.electric_field,
            electric_levels,
            cost_parameters,
        };
        let segments = beam
            .segments
            .iter()
            .zip(sections)
            .map(|(s, section)| settings.segment_with(s, section, s.length))
            .collect();
        Self { segments, gravity: scene.gravity, settings }
    }

    /// The central-difference derivative of the inputs in `parameter` at `value` (document
    /// units), with `step`.
    pub fn derivative(
        &self,
        beam: &Beam,
        parameter: &Parameter,
        value: f64,
        step: f64,
    ) -> InputDerivative {
        let central = |a: f64, b: f64| (a - b) / (2.0 * step);
        let unit = central(value + step, value - step);
        let mut out = InputDerivative {
            magnetic_field_moves: matches!(
                parameter,
                Parameter::MagneticFieldStrength | Parameter::MagneticFieldAngle
            ),
            electric_field_moves: matches!(parameter, Parameter::ElectricField),
            ..InputDerivative::default()
        };
        match parameter {
            Parameter::TipForce { component } => out.tip_force[*component] = unit,
            Parameter::TipMoment => out.tip_moment = unit,
            Parameter::Gravity { component } => out.gravity[*component] = unit,
            _ => {
                for s in self.touched_segments(beam, parameter) {
                    let plus = self.perturbed(beam, s, parameter, value + step);
                    let minus = self.perturbed(beam, s, parameter, value - step);
                    let mass = |i: &SegmentInputs| i.mass.unwrap_or(0.0);
                    let derivative = SegmentDerivative {
                        stiffness: central(plus.stiffness, minus.stiffness),
                        eigen_final: central(plus.eigen_final, minus.eigen_final),
                        eigen_preload: central(plus.eigen_preload, minus.eigen_preload),
                        couple: [
                            central(plus.couple[0], minus.couple[0]),
                            central(plus.couple[1], minus.couple[1]),
                        ],
                        mass: central(mass(&plus), mass(&minus)),
                        length: central(plus.length, minus.length),
                        cost: central(plus.cost, minus.cost),
                    };
                    out.segments.push((s, derivative));
                }
            }
        }
        out
    }

    /// The segments whose inputs `parameter` can change.
    fn touched_segments(&self, beam: &Beam, parameter: &Parameter) -> Vec<usize> {
        match parameter {
            Parameter::SegmentLength { segment }
            | Parameter::LayerThickness { segment, .. }
            | Parameter::Remanence { segment, .. }
            | Parameter::MagnetizationAngle { segment, .. } => vec![*segment],
            Parameter::YoungsModulus { material } | Parameter::Density { material } => {
                (0..beam.segments.len())
                    .filter(|&s| beam.segments[s].layers.iter().any(|l| &l.material == material))
                    .collect()
            }
            Parameter::Width
            | Parameter::ElectricField
            | Parameter::MagneticFieldStrength
            | Parameter::MagneticFieldAngle
            | Parameter::CostConstant { .. } => (0..beam.segments.len()).collect(),
            Parameter::TipForce { .. } | Parameter::TipMoment | Parameter::Gravity { .. } => {
                Vec::new()
            }
        }
    }

    /// Segment `s`'s inputs with `parameter` set to `value`.
    fn perturbed(&self, beam: &Beam, s: usize, parameter: &Parameter, value: f64) -> SegmentInputs {
        let base = self.segments[s];
        let mut settings = self.settings;
        let original = &beam.segments[s];
        match parameter {
            // The section does not depend on these: only the length, the couple or the cost do.
            Parameter::SegmentLength { .. } => {
                return SegmentInputs {
                    length: value,
                    cost: settings.segment_cost(original, value),
                    ..base
                };
            }
            Parameter::MagneticFieldStrength | Parameter::MagneticFieldAngle => {
                if matches!(parameter, Parameter::MagneticFieldStrength) {
                    settings.field.strength = value;
                } else {
                    settings.field.angle = value.to_radians();
                }
                return SegmentInputs {
                    couple: magnetic_couple(settings.field, base.moment),
                    ..base
                };
            }
            Parameter::CostConstant { field } => {
                if let Some(c) = settings.cost_parameters.as_mut() {
                    match field {
                        CostField::PricePerKg => c.price_per_kg = value,
                        CostField::ParticleDensity => c.particle_density = value,
                        CostField::RemanenceFull => c.remanence_full = value,
                    }
                }
                return SegmentInputs {
                    cost: settings.segment_cost(original, base.length),
                    ..base
                };
            }
            Parameter::Width | Parameter::ElectricField => {
                if matches!(parameter, Parameter::Width) {
                    settings.width = value;
                } else {
                    settings.electric_field = value;
                }
                return settings.segment(original, base.length);
            }
            Parameter::TipForce { .. } | Parameter::TipMoment | Parameter::Gravity { .. } => {
                return base
            }
            _ => {}
        }
        // The rest change a layer: the section is recomputed from a modified copy.
        let mut segment = original.clone();
        match parameter {
            Parameter::LayerThickness { layer, .. } => segment.layers[*layer].thickness = value,
            // Only the magnetic moment (and the cost) depend on the magnetisation.
            Parameter::Remanence { layer, .. } | Parameter::MagnetizationAngle { layer, .. } => {
                if let Some(m) = segment.layers[*layer].magnetization.as_mut() {
                    if matches!(parameter, Parameter::Remanence { .. }) {
                        m.remanence = value;
                    } else {
                        m.angle = value.to_radians();
                    }
                }
                let moment = segment.magnetic_moment(settings.width);
                return SegmentInputs {
                    moment,
                    couple: magnetic_couple(settings.field, moment),
                    cost: settings.segment_cost(&segment, base.length),
                    ..base
                };
            }
            Parameter::YoungsModulus { material } | Parameter::Density { material } => {
                let modulus = matches!(parameter, Parameter::YoungsModulus { .. });
                for l in segment.layers.iter_mut().filter(|l| &l.material == material) {
                    if modulus {
                        l.youngs_modulus = value;
                    } else {
                        l.density = Some(value);
                    }
                }
            }
            _ => {}
        }
        settings.segment(&segment, base.length)
    }
}

impl Settings {
    /// The inputs of `segment` with length `length`.
    fn segment(&self, segment: &Segment, length: f64) -> SegmentInputs {
        self.segment_with(segment, &segment.section(self.width), length)
    }

    /// [`segment`](Self::segment) with the segment's section already computed.
    fn segment_with(&self, segment: &Segment, section: &Section, length: f64) -> SegmentInputs {
        SegmentInputs {
            stiffness: section.bending_stiffness,
            eigen_final: section.eigen_curvature(self.electric_levels[0] * self.electric_field),
            eigen_preload: section.eigen_curvature(self.electric_levels[1] * self.electric_field),
            moment: section.magnetic_moment,
            couple: magnetic_couple(self.field, section.magnetic_moment),
            mass: section.mass_per_length,
            length,
            cost: self.segment_cost(segment, length),
        }
    }

    /// f_cost of one segment of length `length` (`objectives::cost`, segment by segment).
    fn segment_cost(&self, segment: &Segment, length: f64) -> f64 {
        let Some(c) = self.cost_parameters else { return 0.0 };
        segment
            .layers
            .iter()
            .filter_map(|layer| {
                layer.magnetization.map(|m| {
                    c.price_per_kg
                        * c.particle_density
                        * (m.remanence / c.remanence_full)
                        * self.width
                        * length
                        * layer.thickness
                })
            })
            .sum()
    }
}

/// The magnetic couple's field Q = H e^{iφ_H} conj(μ) of a segment (effects/magnetic.rs).
pub(super) fn magnetic_couple(field: MagneticField, [mx, mz]: [f64; 2]) -> [f64; 2] {
    let (sin_h, cos_h) = field.angle.sin_cos();
    let h = field.strength;
    [h * (cos_h * mx + sin_h * mz), h * (sin_h * mx - cos_h * mz)]
}
