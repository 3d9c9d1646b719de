//! λᵀ ∂g/∂(load) for an adjoint vector λ: how the contracted residual Λ = λᵀ ∇Π(θ) responds to
//! each channel through which a parameter enters the discrete problem, per segment, at a fixed
//! state θ. With these, the residual's derivative in any parameter is a short sum over segments
//! (`contract`), with no assembly per parameter.
//!
//! Per element (h its length, w_q the Gauss weights on [0, 1], θ' = dθ/ds, V the dead field):
//! `Λ_e = Σ_q w_q h [EI (θ'_q − K) λ'_q − v_n,q λ_q]`, `v_n = −V_x sin θ + V_z cos θ`,
//! so `∂Λ/∂EI = Σ w h (θ' − K) λ'`, `∂Λ/∂K = −EI Σ w h λ'`, `∂Λ/∂V_q = w_q h λ_q (sin θ, −cos θ)`,
//! and, with the nodal values held while the element is stretched, `∂Λ_e/∂h = −Σ w (EI θ' λ' + v_n λ)`.

// Index loops mirror the quadrature formulas (as in fem.rs).
#![allow(clippy::needless_range_loop)]

use super::basis::ElementBasis;
use super::inputs::{At, InputDerivative, ModelInputs};
use crate::model::fem::{LoadState, Mesh};
#[cfg(target_arch = "x86_64")]
use crate::model::trig::Avx2;
use crate::model::trig::{Baseline, Lanes};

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

/// The channels of each adjoint vector of `lambdas` (free nodes) at the state `theta` on
/// `mesh`, in one pass over the elements.
pub(super) fn channels(
    mesh: &Mesh,
    theta: &[f64],
    stiffness: &[f64],
    loads: &LoadState,
    segment_lengths: &[f64],
    lambdas: &[&[f64]],
) -> Vec<Channels> {
    let pass = Pass { mesh, theta, stiffness, loads, segment_lengths };
    #[cfg(target_arch = "x86_64")]
    if let Some(avx2) = Avx2::detect() {
        // SAFETY: the CPU has AVX2 (detected just above).
        return unsafe { by_degree_avx2(avx2, pass, lambdas) };
    }
    by_degree(Baseline, pass, lambdas)
}

/// What a pass reads: the state, its bending stiffness and loads per element, the segments.
#[derive(Clone, Copy)]
struct Pass<'a> {
    mesh: &'a Mesh,
    theta: &'a [f64],
    stiffness: &'a [f64],
    loads: &'a LoadState,
    segment_lengths: &'a [f64],
}

/// [`by_degree`] compiled for AVX2: a degree-3 element's four nodes fill one vector register.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn by_degree_avx2(avx2: Avx2, pass: Pass, lambdas: &[&[f64]]) -> Vec<Channels> {
    by_degree(avx2, pass, lambdas)
}

#[inline(always)]
fn by_degree(lanes: impl Lanes, pass: Pass, lambdas: &[&[f64]]) -> Vec<Channels> {
    match pass.mesh.degree {
        1 => channels_fixed::<2>(lanes, pass, lambdas),
        2 => channels_fixed::<3>(lanes, pass, lambdas),
        _ => channels_fixed::<4>(lanes, pass, lambdas),
    }
}

/// [`channels`] for `NP` = degree + 1 nodes and as many Gauss points per element.
#[inline(always)]
fn channels_fixed<const NP: usize>(
    lanes: impl Lanes,
    Pass { mesh, theta, stiffness, loads, segment_lengths }: Pass,
    lambdas: &[&[f64]],
) -> Vec<Channels> {
    let segments = segment_lengths.len();
    let mut out: Vec<Channels> = lambdas
        .iter()
        .map(|lambda| Channels {
            bending: vec![0.0; segments],
            eigen_curvature: vec![0.0; segments],
            field: vec![[0.0; 2]; segments],
            length: vec![0.0; segments],
            outboard: vec![[0.0; 2]; segments],
            tip_moment: -lambda[lambda.len() - 1],
        })
        .collect();
    let mut segment_end = Vec::with_capacity(segments);
    let mut end = 0.0;
    for l in segment_lengths {
        end += l;
        segment_end.push(end);
    }
    let basis = ElementBasis::<NP>::of(mesh);
    let p = NP - 1;
    let has_field = !loads.field.is_empty();
    // Σ_q c_q (end of its segment − s_q): the part of the outboard sum inside the segment.
    let mut inner = vec![vec![[0.0; 2]; segments]; lambdas.len()];
    for (e, el) in mesh.elements.iter().enumerate() {
        let s = el.segment;
        let h = el.length;
        let ei = stiffness[e];
        let k_e = loads.eigen_curvature[e];
        let first = e * p;
        let nodal_theta: [f64; NP] = theta[first..first + NP].try_into().expect("NP nodes");
        // Per Gauss point: θ', sin θ, cos θ, v_n and the segment length beyond it.
        let mut slope = [0.0; NP];
        let mut angles = [0.0; NP];
        let mut vn = [0.0; NP];
        let mut beyond = [0.0; NP];
        for q in 0..NP {
            let (nv, ns) = (&basis.values[q], &basis.slopes[q]);
            let mut rate = 0.0;
            for k in 0..NP {
                angles[q] += nv[k] * nodal_theta[k];
                rate += ns[k] * nodal_theta[k];
            }
            slope[q] = rate / h;
            beyond[q] = segment_end[s] - (el.start + basis.points[q] * h);
        }
        let (sin, cos) = lanes.sin_cos(angles);
        if has_field {
            let field = &loads.field[e * NP..(e + 1) * NP];
            for q in 0..NP {
                vn[q] = -field[q][0] * sin[q] + field[q][1] * cos[q];
            }
        }
        for (i, lambda) in lambdas.iter().enumerate() {
            // λ on the element's nodes, zero at the clamp (not an unknown).
            let mut nodal = [0.0; NP];
            if first == 0 {
                nodal[1..].copy_from_slice(&lambda[..NP - 1]);
            } else {
                nodal.copy_from_slice(&lambda[first - 1..first - 1 + NP]);
            }
            let (mut bending, mut eigen, mut length) = (0.0, 0.0, 0.0);
            let (mut field, mut within) = ([0.0; 2], [0.0; 2]);
            for q in 0..NP {
                let (nv, ns) = (&basis.values[q], &basis.slopes[q]);
                let mut lam = 0.0;
                let mut lam_slope = 0.0;
                for k in 0..NP {
                    lam += nv[k] * nodal[k];
                    lam_slope += ns[k] * nodal[k];
                }
                lam_slope /= h;
                let wh = basis.weights[q] * h;
                bending += wh * (slope[q] - k_e) * lam_slope;
                eigen -= ei * wh * lam_slope;
                let cq = [wh * lam * sin[q], -wh * lam * cos[q]];
                field[0] += cq[0];
                field[1] += cq[1];
                within[0] += cq[0] * beyond[q];
                within[1] += cq[1] * beyond[q];
                length -= basis.weights[q] * (ei * slope[q] * lam_slope + vn[q] * lam);
            }
            let c = &mut out[i];
            c.bending[s] += bending;
            c.eigen_curvature[s] += eigen;
            c.field[s][0] += field[0];
            c.field[s][1] += field[1];
            inner[i][s][0] += within[0];
            inner[i][s][1] += within[1];
            // Every element of a segment stretches with it: dh/dl = h / l.
            c.length[s] += length * h / segment_lengths[s];
        }
    }
    for (c, inner) in out.iter_mut().zip(&inner) {
        let mut before = [0.0; 2];
        for s in 0..segments {
            c.outboard[s] = [
                segment_lengths[s] * before[0] + inner[s][0],
                segment_lengths[s] * before[1] + inner[s][1],
            ];
            before[0] += c.field[s][0];
            before[1] += c.field[s][1];
        }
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
    /// The channels of `a·λ_x + b·λ_z` from those of λ_x and λ_z (they are linear in λ).
    pub fn combination(x: &Self, a: f64, z: &Self, b: f64) -> Self {
        let mix = |u: &[f64], v: &[f64]| -> Vec<f64> {
            u.iter().zip(v).map(|(u, v)| a * u + b * v).collect()
        };
        let mix2 = |u: &[[f64; 2]], v: &[[f64; 2]]| -> Vec<[f64; 2]> {
            u.iter().zip(v).map(|(u, v)| [a * u[0] + b * v[0], a * u[1] + b * v[1]]).collect()
        };
        Self {
            bending: mix(&x.bending, &z.bending),
            eigen_curvature: mix(&x.eigen_curvature, &z.eigen_curvature),
            field: mix2(&x.field, &z.field),
            length: mix(&x.length, &z.length),
            outboard: mix2(&x.outboard, &z.outboard),
            tip_moment: a * x.tip_moment + b * z.tip_moment,
        }
    }

    /// λᵀ ∂g/∂p from the derivative `d` of the model inputs, at a state with `levels` whose
    /// eigen-curvatures are those `at`; `base` at p (for the gravity terms, products of two
    /// inputs). Only the segments the parameter touches enter.
    pub fn contract(&self, levels: Levels, base: &ModelInputs, d: &InputDerivative, at: At) -> f64 {
        let mut total = self.tip_moment * levels.tip_moment * d.tip_moment;
        let g = base.gravity;
        if d.tip_force != [0.0, 0.0] && levels.tip_force != 0.0 {
            // The tip force acts as a field added uniformly over every segment.
            let field: [f64; 2] =
                self.field.iter().fold([0.0, 0.0], |acc, f| [acc[0] + f[0], acc[1] + f[1]]);
            total += levels.tip_force * (field[0] * d.tip_force[0] + field[1] * d.tip_force[1]);
        }
        if d.gravity != [0.0, 0.0] && levels.gravity != 0.0 {
            // V_q = g · m_q: the outboard mass times a changed g.
            for (o, segment) in self.outboard.iter().zip(&base.segments) {
                let mass = segment.mass.unwrap_or(0.0);
                total += levels.gravity * mass * (o[0] * d.gravity[0] + o[1] * d.gravity[1]);
            }
        }
        for &(s, ref sd) in &d.segments {
            let couple =
                [levels.magnetic_field * sd.couple[0], levels.magnetic_field * sd.couple[1]];
            total += self.bending[s] * sd.stiffness
                + self.eigen_curvature[s] * sd.eigen_curvature(at)
                + self.field[s][0] * couple[0]
                + self.field[s][1] * couple[1]
                + self.length[s] * sd.length;
            if levels.gravity != 0.0 {
                // The outboard mass responds to ρA and to stretched segments.
                let segment = &base.segments[s];
                let mass = segment.mass.unwrap_or(0.0);
                let stretch =
                    if segment.length > 0.0 { mass * sd.length / segment.length } else { 0.0 };
                let o = self.outboard[s];
                total += levels.gravity * (o[0] * g[0] + o[1] * g[1]) * (sd.mass + stretch);
            }
        }
        total
    }
}
