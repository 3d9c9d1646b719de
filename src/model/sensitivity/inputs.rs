//! The quantities through which a document's numbers reach the discrete problem and the cost:
//! per segment its section (EI, eigen-curvature, magnetic moment, mass per length), length and
//! cost, and the scene's loads. A parameter's derivative is the central difference of these
//! (cheap: a perturbed parameter recomputes only the sections it touches), never of a solve.

use super::parameter::{CostField, Parameter};
use crate::model::beam::{Beam, Segment};
use crate::model::objectives::CostParameters;
use crate::model::scene::{MagneticField, Scene};

#[derive(Debug, Clone)]
pub(super) struct ModelInputs {
    pub stiffness: Vec<f64>,
    /// K_s at the final state's electric field and at the preloaded state's.
    pub eigen_final: Vec<f64>,
    pub eigen_preload: Vec<f64>,
    /// Body-frame magnetic moment per unit length and unit H (`Section::magnetic_moment`).
    pub moment: Vec<[f64; 2]>,
    /// The magnetic couple field Q of each segment at full field strength.
    pub couple: Vec<[f64; 2]>,
    pub mass: Vec<Option<f64>>,
    pub length: Vec<f64>,
    /// f_cost of each segment (zero without a cost objective).
    pub cost: Vec<f64>,
    pub width: f64,
    pub field: MagneticField,
    pub electric_field: f64,
    pub tip_force: [f64; 2],
    pub tip_moment: f64,
    pub gravity: [f64; 2],
    pub cost_parameters: Option<CostParameters>,
    /// Levels of the electric field at the final and the preloaded state.
    electric_levels: [f64; 2],
}

impl ModelInputs {
    pub fn new(
        beam: &Beam,
        scene: &Scene,
        cost_parameters: Option<CostParameters>,
        electric_levels: [f64; 2],
    ) -> Self {
        let n = beam.segments.len();
        let mut inputs = Self {
            stiffness: vec![0.0; n],
            eigen_final: vec![0.0; n],
            eigen_preload: vec![0.0; n],
            moment: vec![[0.0; 2]; n],
            couple: vec![[0.0; 2]; n],
            mass: vec![None; n],
            length: beam.segments.iter().map(|s| s.length).collect(),
            cost: vec![0.0; n],
            width: beam.width,
            field: scene.magnetic_field,
            electric_field: scene.electric_field,
            tip_force: scene.tip_force,
            tip_moment: scene.tip_moment,
            gravity: scene.gravity,
            cost_parameters,
            electric_levels,
        };
        for (s, segment) in beam.segments.iter().enumerate() {
            inputs.set_segment(s, segment);
        }
        inputs
    }

    /// Recomputes segment `s` from `segment` (its length taken from `self.length`).
    fn set_segment(&mut self, s: usize, segment: &Segment) {
        let section = segment.section(self.width);
        self.stiffness[s] = section.bending_stiffness;
        self.eigen_final[s] =
            section.eigen_curvature(self.electric_levels[0] * self.electric_field);
        self.eigen_preload[s] =
            section.eigen_curvature(self.electric_levels[1] * self.electric_field);
        self.moment[s] = section.magnetic_moment;
        self.couple[s] = magnetic_couple(self.field, section.magnetic_moment);
        self.mass[s] = section.mass_per_length;
        self.cost[s] = self.segment_cost(segment, self.length[s]);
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

    /// These inputs with `parameter` set to `value` (document units) in `beam` and `scene`.
    pub fn with(&self, beam: &Beam, parameter: &Parameter, value: f64) -> Self {
        let mut out = self.clone();
        let resegment = |out: &mut Self, s: usize, change: &dyn Fn(&mut Segment)| {
            let mut segment = beam.segments[s].clone();
            change(&mut segment);
            out.set_segment(s, &segment);
        };
        match parameter {
            Parameter::SegmentLength { segment } => {
                out.length[*segment] = value;
                out.cost[*segment] = out.segment_cost(&beam.segments[*segment], value);
            }
            Parameter::LayerThickness { segment, layer } => {
                resegment(&mut out, *segment, &|s| s.layers[*layer].thickness = value)
            }
            Parameter::Remanence { segment, layer } => resegment(&mut out, *segment, &|s| {
                if let Some(m) = s.layers[*layer].magnetization.as_mut() {
                    m.remanence = value;
                }
            }),
            Parameter::MagnetizationAngle { segment, layer } => {
                resegment(&mut out, *segment, &|s| {
                    if let Some(m) = s.layers[*layer].magnetization.as_mut() {
                        m.angle = value.to_radians();
                    }
                })
            }
            Parameter::YoungsModulus { material } | Parameter::Density { material } => {
                let modulus = matches!(parameter, Parameter::YoungsModulus { .. });
                for (s, segment) in beam.segments.iter().enumerate() {
                    if segment.layers.iter().any(|l| &l.material == material) {
                        resegment(&mut out, s, &|seg| {
                            for l in seg.layers.iter_mut().filter(|l| &l.material == material) {
                                if modulus {
                                    l.youngs_modulus = value;
                                } else {
                                    l.density = Some(value);
                                }
                            }
                        });
                    }
                }
            }
            Parameter::Width => {
                out.width = value;
                for (s, segment) in beam.segments.iter().enumerate() {
                    out.set_segment(s, segment);
                }
            }
            Parameter::ElectricField => {
                out.electric_field = value;
                for (s, segment) in beam.segments.iter().enumerate() {
                    out.set_segment(s, segment);
                }
            }
            Parameter::MagneticFieldStrength | Parameter::MagneticFieldAngle => {
                if matches!(parameter, Parameter::MagneticFieldStrength) {
                    out.field.strength = value;
                } else {
                    out.field.angle = value.to_radians();
                }
                let (sin_h, cos_h) = out.field.angle.sin_cos();
                for (q, m) in out.couple.iter_mut().zip(&out.moment) {
                    *q = couple_of(out.field.strength, sin_h, cos_h, *m);
                }
            }
            Parameter::TipForce { component } => out.tip_force[*component] = value,
            Parameter::TipMoment => out.tip_moment = value,
            Parameter::Gravity { component } => out.gravity[*component] = value,
            Parameter::CostConstant { field } => {
                if let Some(c) = out.cost_parameters.as_mut() {
                    match field {
                        CostField::PricePerKg => c.price_per_kg = value,
                        CostField::ParticleDensity => c.particle_density = value,
                        CostField::RemanenceFull => c.remanence_full = value,
                    }
                }
                for (s, segment) in beam.segments.iter().enumerate() {
                    out.cost[s] = out.segment_cost(segment, out.length[s]);
                }
            }
        }
        out
    }
}

/// The magnetic couple's field Q = H e^{iφ_H} conj(μ) of a segment (effects/magnetic.rs).
pub(super) fn magnetic_couple(field: MagneticField, moment: [f64; 2]) -> [f64; 2] {
    let (sin_h, cos_h) = field.angle.sin_cos();
    couple_of(field.strength, sin_h, cos_h, moment)
}

fn couple_of(h: f64, sin_h: f64, cos_h: f64, [mx, mz]: [f64; 2]) -> [f64; 2] {
    [h * (cos_h * mx + sin_h * mz), h * (sin_h * mx - cos_h * mz)]
}
