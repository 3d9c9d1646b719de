//! Dead tip force F: the section at s carries F, so it adds F to the field V everywhere.

use super::{Context, Effect};
use crate::model::fem::LoadState;
use crate::model::scene::Input;

pub struct TipForce {
    force: [f64; 2],
}

impl TipForce {
    pub fn new(force: [f64; 2]) -> Self {
        Self { force }
    }
}

impl Effect for TipForce {
    fn input(&self) -> Input {
        Input::TipForce
    }

    fn depends_on_shape(&self) -> bool {
        true
    }

    fn add_to(&self, level: f64, _context: &Context, loads: &mut LoadState) {
        for v in &mut loads.field {
            v[0] += level * self.force[0];
            v[1] += level * self.force[1];
        }
    }
}
