//! Electrostriction: the field E strains the electro-active layers, which gives each section its
//! stress-free curvature K_e(E) (model.md). It never depends on the shape.

use super::{Context, Effect};
use crate::model::beam::Section;
use crate::model::fem::LoadState;
use crate::model::scene::Input;

pub struct Electrostriction {
    field: f64,
    /// Segment of every element, and the sections to evaluate K_e(level · E) on.
    segment_of_element: Vec<usize>,
    sections: Vec<Section>,
}

impl Electrostriction {
    pub fn new(field: f64, context: &Context) -> Self {
        Self {
            field,
            segment_of_element: context.mesh.elements.iter().map(|e| e.segment).collect(),
            sections: context.sections.to_vec(),
        }
    }

    pub fn is_active(&self) -> bool {
        self.sections.iter().any(|s| s.eigen_curvature(self.field) != 0.0)
    }
}

impl Effect for Electrostriction {
    fn input(&self) -> Input {
        Input::ElectricField
    }

    fn depends_on_shape(&self) -> bool {
        false
    }

    fn add_to(&self, level: f64, _context: &Context, loads: &mut LoadState) {
        let per_segment: Vec<f64> =
            self.sections.iter().map(|s| s.eigen_curvature(level * self.field)).collect();
        for (k, &seg) in loads.eigen_curvature.iter_mut().zip(&self.segment_of_element) {
            *k += per_segment[seg];
        }
    }
}
