//! Magnetic couple of magnetised layers in a uniform field:
//! `q_m = Σ w t B_r H sin(φ_H − θ − φ_M) = t × Q` with `Q = H e^{iφ_H} conj(μ)` per segment, where
//! μ is the section's body-frame moment per unit length (see `Section::magnetic_moment`). So it
//! enters the field V exactly like a dead force, segment by segment.

use super::{Context, Effect};
use crate::model::fem::LoadState;
use crate::model::scene::{Input, MagneticField};

pub struct MagneticCouple {
    /// Q of every element at full field.
    per_element: Vec<[f64; 2]>,
}

impl MagneticCouple {
    pub fn new(field: MagneticField, context: &Context) -> Self {
        let (sin_h, cos_h) = field.angle.sin_cos();
        let per_element = context
            .mesh
            .elements
            .iter()
            .map(|e| {
                let [mx, mz] = context.sections[e.segment].magnetic_moment;
                // H e^{iφ_H} (mx − i mz)
                let h = field.strength;
                [h * (cos_h * mx + sin_h * mz), h * (sin_h * mx - cos_h * mz)]
            })
            .collect();
        Self { per_element }
    }
}

impl Effect for MagneticCouple {
    fn input(&self) -> Input {
        Input::MagneticField
    }

    fn depends_on_shape(&self) -> bool {
        true
    }

    fn add_to(&self, level: f64, context: &Context, loads: &mut LoadState) {
        let per = context.mesh.points_per_element();
        for (e, q) in self.per_element.iter().enumerate() {
            for v in &mut loads.field[e * per..(e + 1) * per] {
                v[0] += level * q[0];
                v[1] += level * q[1];
            }
        }
    }
}
