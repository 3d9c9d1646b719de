//! The element basis at the assembly's Gauss points (the same rule as `Mesh::assemble`: degree + 1
//! points on [0, 1]).

use crate::model::fem::{gauss_legendre, lagrange};

pub(super) struct ElementBasis {
    pub points: Vec<f64>,
    pub weights: Vec<f64>,
    /// values[q][k] = N_k(ξ_q)
    pub values: Vec<Vec<f64>>,
    /// slopes[q][k] = dN_k/dξ (ξ_q)
    pub slopes: Vec<Vec<f64>>,
}

impl ElementBasis {
    pub fn new(degree: usize) -> Self {
        let (points, weights) = gauss_legendre(degree + 1);
        let mut values = Vec::with_capacity(points.len());
        let mut slopes = Vec::with_capacity(points.len());
        for &xi in &points {
            let mut v = vec![0.0; degree + 1];
            let mut d = vec![0.0; degree + 1];
            lagrange(degree, xi, &mut v, &mut d);
            values.push(v);
            slopes.push(d);
        }
        Self { points, weights, values, slopes }
    }
}
