//! The validated beam: segments of layer stacks and the section properties the solver needs.
//!
//! Values here are trusted: [`crate::model::document`] builds them only from valid input.

use crate::model::electrostriction::Electrostriction;

/// A planar cantilever of constant width, clamped at s = 0.
#[derive(Debug, Clone, PartialEq)]
pub struct Beam {
    /// Width w (m), > 0.
    pub width: f64,
    /// Clamp angle θ0 (rad).
    pub clamp_angle: f64,
    /// Segments from the clamp to the tip; zero-length segments are allowed and simply absent.
    pub segments: Vec<Segment>,
}

/// A stretch of beam with one layer stack.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// Length l_i (m), ≥ 0.
    pub length: f64,
    /// Layers from the bottom (j = 1) up; at least one.
    pub layers: Vec<Layer>,
}

/// One layer of a stack, with its material's properties resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct Layer {
    /// Name of the material in the document (for rendering and cost).
    pub material: String,
    /// Thickness t (m), > 0.
    pub thickness: f64,
    /// Young's modulus Y (Pa), > 0.
    pub youngs_modulus: f64,
    /// Density ρ (kg/m³), needed only for gravity.
    pub density: Option<f64>,
    /// Electrostriction law, if the material is electro-active.
    pub electrostriction: Option<Electrostriction>,
    /// Remanent magnetisation, if the layer is magnetised.
    pub magnetization: Option<Magnetization>,
}

/// Remanent magnetisation of a layer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Magnetization {
    /// B_r (T), ≥ 0.
    pub remanence: f64,
    /// φ_M (rad), in the body frame from the local tangent towards the upper normal.
    pub angle: f64,
}

/// Section properties of one segment (model.md, "Section properties").
#[derive(Debug, Clone, PartialEq)]
pub struct Section {
    /// z_c: modulus-weighted centroid above the bottom face (m).
    pub neutral_axis: f64,
    /// EI (N·m²).
    pub bending_stiffness: f64,
    /// ρA (kg/m); `None` when some layer has no density.
    pub mass_per_length: Option<f64>,
    /// K_e(E) = Σ coefficient · ε_law(E) over electro-active layers.
    pub eigen_curvature_terms: Vec<(f64, Electrostriction)>,
    /// Σ w t_j B_r,j (cos φ_M,j, sin φ_M,j): the magnetic moment per unit length and per unit H,
    /// in the body frame (tangent, upper normal). The couple per unit length is
    /// q_m = H · (this rotated by θ) × (field direction).
    pub magnetic_moment: [f64; 2],
}

impl Segment {
    /// Section properties for a beam of width `width` (model.md formulas).
    pub fn section(&self, width: f64) -> Section {
        let mut bottom = 0.0;
        let mut centres = Vec::with_capacity(self.layers.len());
        for layer in &self.layers {
            centres.push(bottom + 0.5 * layer.thickness);
            bottom += layer.thickness;
        }
        let axial: f64 = self.layers.iter().map(|l| l.youngs_modulus * l.thickness).sum();
        let first: f64 =
            self.layers.iter().zip(&centres).map(|(l, z)| l.youngs_modulus * l.thickness * z).sum();
        let neutral_axis = first / axial;
        let bending_stiffness = width
            * self
                .layers
                .iter()
                .zip(&centres)
                .map(|(l, z)| {
                    let d = z - neutral_axis;
                    l.youngs_modulus * (l.thickness.powi(3) / 12.0 + l.thickness * d * d)
                })
                .sum::<f64>();
        let mass_per_length = self
            .layers
            .iter()
            .map(|l| l.density.map(|rho| rho * l.thickness))
            .sum::<Option<f64>>()
            .map(|m| m * width);
        let eigen_curvature_terms = self
            .layers
            .iter()
            .zip(&centres)
            .filter_map(|(l, z)| {
                l.electrostriction.as_ref().map(|law| {
                    let coefficient = -width / bending_stiffness
                        * l.youngs_modulus
                        * l.thickness
                        * (z - neutral_axis);
                    (coefficient, law.clone())
                })
            })
            .collect();
        Section {
            neutral_axis,
            bending_stiffness,
            mass_per_length,
            eigen_curvature_terms,
            magnetic_moment: self.magnetic_moment(width),
        }
    }

    /// The section's magnetic moment per unit length, Σ w t B_r (cos φ, sin φ) over the
    /// magnetised layers: [`Section::magnetic_moment`], without the rest of the section.
    pub fn magnetic_moment(&self, width: f64) -> [f64; 2] {
        let mut magnetic_moment = [0.0; 2];
        for l in &self.layers {
            if let Some(m) = l.magnetization {
                let a = width * l.thickness * m.remanence;
                magnetic_moment[0] += a * m.angle.cos();
                magnetic_moment[1] += a * m.angle.sin();
            }
        }
        magnetic_moment
    }
}

impl Section {
    /// Stress-free curvature K_e at electric field `field` (V/m).
    pub fn eigen_curvature(&self, field: f64) -> f64 {
        self.eigen_curvature_terms.iter().map(|(c, law)| c * law.strain(field)).sum()
    }
}

impl Beam {
    /// Total length L (m).
    pub fn length(&self) -> f64 {
        self.segments.iter().map(|s| s.length).sum()
    }

    /// True when any layer is electro-active.
    pub fn has_electro_active(&self) -> bool {
        self.segments
            .iter()
            .any(|s| s.length > 0.0 && s.layers.iter().any(|l| l.electrostriction.is_some()))
    }

    /// True when any layer of a non-empty segment carries a non-zero remanence.
    pub fn has_magnetization(&self) -> bool {
        self.segments.iter().any(|s| {
            s.length > 0.0
                && s.layers.iter().any(|l| l.magnetization.is_some_and(|m| m.remanence != 0.0))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layer(y: f64, t: f64) -> Layer {
        Layer {
            material: "m".into(),
            thickness: t,
            youngs_modulus: y,
            density: Some(1000.0),
            electrostriction: None,
            magnetization: None,
        }
    }

    #[test]
    fn homogeneous_section_is_rectangular() {
        let seg = Segment { length: 1.0, layers: vec![layer(2e9, 1e-3), layer(2e9, 1e-3)] };
        let s = seg.section(0.01);
        assert!((s.neutral_axis - 1e-3).abs() < 1e-15);
        let exact = 2e9 * 0.01 * (2e-3f64).powi(3) / 12.0;
        assert!((s.bending_stiffness - exact).abs() < 1e-12 * exact);
        assert!((s.mass_per_length.unwrap() - 1000.0 * 2e-3 * 0.01).abs() < 1e-15);
    }
}
