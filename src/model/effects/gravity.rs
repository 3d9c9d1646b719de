//! Gravity: the section at s carries the weight outboard of it, `g ∫_s^L ρA ds'`.

use super::{Context, Effect};
use crate::model::fem::LoadState;
use crate::model::scene::Input;

pub struct Gravity {
    gravity: [f64; 2],
    /// Mass outboard of every quadrature point (kg).
    outboard_mass: Vec<f64>,
}

impl Gravity {
    /// `None` when a segment's mass per length is unknown (a layer without density).
    pub fn new(gravity: [f64; 2], context: &Context) -> Option<Self> {
        let mesh = context.mesh;
        let rho_a: Vec<f64> = mesh
            .elements
            .iter()
            .map(|e| context.sections[e.segment].mass_per_length)
            .collect::<Option<_>>()?;
        // Mass beyond the end of each element, accumulated from the tip.
        let mut beyond = vec![0.0; mesh.elements.len()];
        let mut total = 0.0;
        for (e, el) in mesh.elements.iter().enumerate().rev() {
            beyond[e] = total;
            total += rho_a[e] * el.length;
        }
        let per = mesh.points_per_element();
        let outboard_mass = context
            .quadrature_points
            .iter()
            .enumerate()
            .map(|(q, &s)| {
                let e = q / per;
                let el = mesh.elements[e];
                beyond[e] + rho_a[e] * (el.start + el.length - s)
            })
            .collect();
        Some(Self { gravity, outboard_mass })
    }

    pub fn is_active(&self) -> bool {
        self.outboard_mass.iter().any(|&m| m > 0.0)
    }
}

impl Effect for Gravity {
    fn input(&self) -> Input {
        Input::Gravity
    }

    fn depends_on_shape(&self) -> bool {
        true
    }

    fn add_to(&self, level: f64, _context: &Context, loads: &mut LoadState) {
        for (v, m) in loads.field.iter_mut().zip(&self.outboard_mass) {
            v[0] += level * self.gravity[0] * m;
            v[1] += level * self.gravity[1] * m;
        }
    }
}
