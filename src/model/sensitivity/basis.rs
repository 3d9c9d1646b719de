//! The element basis at the assembly's Gauss points (the same rule as `Mesh::assemble`: degree + 1
//! points on [0, 1]), for `NP` = degree + 1 nodes, in fixed-size arrays so that the loops over
//! nodes and points unroll.

use crate::model::fem::{gauss_legendre, lagrange};

pub(super) struct ElementBasis<const NP: usize> {
    pub points: [f64; NP],
    pub weights: [f64; NP],
    /// values[q][k] = N_k(ξ_q)
    pub values: [[f64; NP]; NP],
    /// slopes[q][k] = dN_k/dξ (ξ_q)
    pub slopes: [[f64; NP]; NP],
}

impl<const NP: usize> ElementBasis<NP> {
    pub fn new() -> Self {
        let (points, weights) = gauss_legendre(NP);
        let mut values = [[0.0; NP]; NP];
        let mut slopes = [[0.0; NP]; NP];
        for (q, &xi) in points.iter().enumerate() {
            lagrange(NP - 1, xi, &mut values[q], &mut slopes[q]);
        }
        Self {
            points: points.try_into().expect("NP points"),
            weights: weights.try_into().expect("NP weights"),
            values,
            slopes,
        }
    }
}
