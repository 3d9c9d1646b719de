//! The element basis at the assembly's Gauss points (the same rule as `Mesh::assemble`: degree + 1
//! points on [0, 1]), for `NP` = degree + 1 nodes, in fixed-size arrays so that the loops over
//! nodes and points unroll.

use crate::model::fem::Mesh;

pub(super) struct ElementBasis<const NP: usize> {
    pub points: [f64; NP],
    pub weights: [f64; NP],
    /// values[q][k] = N_k(ξ_q)
    pub values: [[f64; NP]; NP],
    /// slopes[q][k] = dN_k/dξ (ξ_q)
    pub slopes: [[f64; NP]; NP],
}

impl<const NP: usize> ElementBasis<NP> {
    /// The mesh's own rule (computed once with the mesh), copied into arrays; `NP` must be its
    /// degree + 1.
    pub fn of(mesh: &Mesh) -> Self {
        let (points, weights, values, slopes) = mesh.reference_rule();
        let table = |flat: &[f64]| -> [[f64; NP]; NP] {
            std::array::from_fn(|q| std::array::from_fn(|k| flat[q * NP + k]))
        };
        Self {
            points: points.try_into().expect("degree + 1 points"),
            weights: weights.try_into().expect("degree + 1 weights"),
            values: table(values),
            slopes: table(slopes),
        }
    }
}
