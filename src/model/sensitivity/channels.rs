//! λᵀ ∂g/∂(load) for an adjoint vector λ: how the contracted residual Λ = λᵀ ∇Π(θ) responds to
//! each channel through which a parameter enters the discrete problem, per segment, at a fixed
//! state θ. With these, the residual's derivative in any parameter is a short sum over segments
//! (`contract`), with no assembly per parameter.
//!
//! Per element (h its length, w_q the Gauss weights on [0, 1], θ' = dθ/ds, V the dead field):
//! `Λ_e = Σ_q w_q h [EI (θ'_q − K) λ'_q − v_n,q λ_q]`, `v_n = −V_x sin θ + V_z cos θ`,
//! so `∂Λ/∂EI = Σ w h (θ' − K) λ'`, `∂Λ/∂K = −EI Σ w h λ'`, `∂Λ/∂V_q = w_q h λ_q (sin θ, −cos θ)`,
//! and, with the nodal values held while the element is stretched, `∂Λ_e/∂h = −Σ w (EI θ' λ' + v_n λ)`.

use super::basis::ElementBasis;
use super::inputs::{magnetic_couple, ModelInputs};
use crate::model::fem::{LoadState, Mesh};

/// Responses of Λ per segment (indexed like `Beam::segments`).
pub(super) struct Channels {
    /// ∂Λ/∂EI_s.
    pub bending: Vec<f64>,
    /// ∂Λ/∂K_s (eigen-curvature).
    pub eigen_curvature: Vec<f64>,
    /// ∂Λ/∂V for a field V added uniformly over segment s (Σ of ∂Λ/∂V_q over its points).
    pub field: Vec<[f64; 2]>,
    /// ∂Λ/∂l_s through the element lengths (the field held at each point).
    pub length: Vec<f64>,
    /// Σ_q ∂Λ/∂V_q · (length of segment s outboard of q): gravity's V is g times the outboard mass.
    pub outboard: Vec<[f64; 2]>,
    /// ∂Λ/∂M_tip.
    pub tip_moment: f64,
}

/// The channels of `lambda` (free nodes) at the state `theta` on `mesh`.
pub(super) fn channels(
    mesh: &Mesh,
    theta: &[f64],
    stiffness: &[f64],
    loads: &LoadState,
    segment_lengths: &[f64],
    lambda: &[f64],
) -> Channels {
    let segments = segment_lengths.len();
    let mut out = Channels {
        bending: vec![0.0; segments],
        eigen_curvature: vec![0.0; segments],
        field: vec![[0.0; 2]; segments],
        length: vec![0.0; segments],
        outboard: vec![[0.0; 2]; segments],
        tip_moment: -lambda[lambda.len() - 1],
    };
    let mut segment_end = Vec::with_capacity(segments);
    let mut end = 0.0;
    for l in segment_lengths {
        end += l;
        segment_end.push(end);
    }
    let basis = ElementBasis::new(mesh.degree);
    let p = mesh.degree;
    let per = basis.points.len();
    let has_field = !loads.field.is_empty();
    // Σ_q c_q (end of its segment − s_q): the part of the outboard sum inside the segment.
    let mut inner = vec![[0.0; 2]; segments];
    // λ on every node, zero at the clamp (not an unknown).
    let node_lambda = |n: usize| if n == 0 { 0.0 } else { lambda[n - 1] };
    for (e, el) in mesh.elements.iter().enumerate() {
        let s = el.segment;
        let h = el.length;
        let ei = stiffness[e];
        let k_e = loads.eigen_curvature[e];
        let first = e * p;
        let mut length_response = 0.0;
        for q in 0..per {
            let (nv, ns) = (&basis.values[q], &basis.slopes[q]);
            let mut angle = 0.0;
            let mut slope = 0.0;
            let mut lam = 0.0;
            let mut lam_slope = 0.0;
            for k in 0..=p {
                angle += nv[k] * theta[first + k];
                slope += ns[k] * theta[first + k];
                let l = node_lambda(first + k);
                lam += nv[k] * l;
                lam_slope += ns[k] * l;
            }
            slope /= h;
            lam_slope /= h;
            let w = basis.weights[q];
            let (sin, cos) = angle.sin_cos();
            let vn = if has_field {
                let v = loads.field[e * per + q];
                -v[0] * sin + v[1] * cos
            } else {
                0.0
            };
            out.bending[s] += w * h * (slope - k_e) * lam_slope;
            out.eigen_curvature[s] -= ei * w * h * lam_slope;
            let c = [w * h * lam * sin, -w * h * lam * cos];
            out.field[s][0] += c[0];
            out.field[s][1] += c[1];
            let beyond = segment_end[s] - (el.start + basis.points[q] * h);
            inner[s][0] += c[0] * beyond;
            inner[s][1] += c[1] * beyond;
            length_response -= w * (ei * slope * lam_slope + vn * lam);
        }
        // Every element of a segment stretches with it: dh/dl = h / l.
        out.length[s] += length_response * h / segment_lengths[s];
    }
    let mut before = [0.0; 2];
    for s in 0..segments {
        out.outboard[s] = [
            segment_lengths[s] * before[0] + inner[s][0],
            segment_lengths[s] * before[1] + inner[s][1],
        ];
        before[0] += out.field[s][0];
        before[1] += out.field[s][1];
    }
    out
}

/// Which of the scene's loads are on at a state (the levels of its inputs, 0 or 1).
#[derive(Debug, Clone, Copy)]
pub(super) struct Levels {
    pub tip_force: f64,
    pub tip_moment: f64,
    pub gravity: f64,
    pub magnetic_field: f64,
}

impl Channels {
    /// λᵀ ∂g/∂p from the model inputs at p ± step (`plus`, `minus`); `base` at p. The
    /// eigen-curvatures compared are those of this state's electric level (`eigen` picks them).
    pub fn contract(
        &self,
        levels: Levels,
        base: &ModelInputs,
        plus: &ModelInputs,
        minus: &ModelInputs,
        step: f64,
        eigen: fn(&ModelInputs) -> &[f64],
    ) -> f64 {
        let d = |a: f64, b: f64| (a - b) / (2.0 * step);
        let force =
            [d(plus.tip_force[0], minus.tip_force[0]), d(plus.tip_force[1], minus.tip_force[1])];
        let gravity = [d(plus.gravity[0], minus.gravity[0]), d(plus.gravity[1], minus.gravity[1])];
        let mut total = self.tip_moment * levels.tip_moment * d(plus.tip_moment, minus.tip_moment);
        let (eigen_plus, eigen_minus) = (eigen(plus), eigen(minus));
        for s in 0..self.bending.len() {
            let q_plus = magnetic_couple(plus.field, plus.moment[s]);
            let q_minus = magnetic_couple(minus.field, minus.moment[s]);
            let field = [
                levels.magnetic_field * d(q_plus[0], q_minus[0]) + levels.tip_force * force[0],
                levels.magnetic_field * d(q_plus[1], q_minus[1]) + levels.tip_force * force[1],
            ];
            let dl = d(plus.length[s], minus.length[s]);
            total += self.bending[s] * d(plus.stiffness[s], minus.stiffness[s])
                + self.eigen_curvature[s] * d(eigen_plus[s], eigen_minus[s])
                + self.field[s][0] * field[0]
                + self.field[s][1] * field[1]
                + self.length[s] * dl;
            if levels.gravity != 0.0 {
                // V_q = g · m_q: the outboard mass responds to ρA and to stretched segments.
                let mass = base.mass[s].unwrap_or(0.0);
                let dmass = d(plus.mass[s].unwrap_or(0.0), minus.mass[s].unwrap_or(0.0));
                let stretch = if base.length[s] > 0.0 { mass * dl / base.length[s] } else { 0.0 };
                let o = self.outboard[s];
                total += levels.gravity
                    * (o[0] * (gravity[0] * mass + base.gravity[0] * (dmass + stretch))
                        + o[1] * (gravity[1] * mass + base.gravity[1] * (dmass + stretch)));
            }
        }
        total
    }
}
