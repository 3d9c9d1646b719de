//! Explicit derivatives of the positions in the segment lengths at fixed nodal angles: a segment
//! stretches with its nodes' angles held, so every material point beyond it moves by the
//! segment's chord per unit length, and a point inside it by its part of the chord.
//!
//! For a sample at arc length s_j = j L / N in segment i (σ_j = (s_j − start_i) / l_i), with
//! ΔR_k the chord of segment k and τ_j the tangent at s_j:
//! `∂r(s_j)/∂l_k = ΔR_k / l_k − τ_j` (k < i), `(r_j − r(start_i)) / l_i − σ_j τ_j` (k = i),
//! `0` (k > i), plus `τ_j s_j / L` for every k (the sample itself moves with L).

use crate::model::fem::Mesh;

/// Positions at the start of every segment and at the tip, and each segment's chord ΔR.
pub(super) struct SegmentGeometry {
    pub starts: Vec<f64>,
    pub start_positions: Vec<[f64; 2]>,
    pub chords: Vec<[f64; 2]>,
}

impl SegmentGeometry {
    /// From the chord of every element of `mesh` (`gradients::tip_gradients`).
    pub fn new(mesh: &Mesh, element_chords: &[[f64; 2]], lengths: &[f64]) -> Self {
        let mut starts = Vec::with_capacity(lengths.len() + 1);
        let mut s = 0.0;
        for l in lengths {
            starts.push(s);
            s += l;
        }
        starts.push(s);
        let mut chords = vec![[0.0; 2]; lengths.len()];
        for (el, c) in mesh.elements.iter().zip(element_chords) {
            chords[el.segment][0] += c[0];
            chords[el.segment][1] += c[1];
        }
        let mut start_positions = Vec::with_capacity(lengths.len() + 1);
        let mut r = [0.0, 0.0];
        start_positions.push(r);
        for c in &chords {
            r = [r[0] + c[0], r[1] + c[1]];
            start_positions.push(r);
        }
        Self { starts, start_positions, chords }
    }

    /// ∂r_tip/∂l_k at fixed angles: the chord per unit length of segment k.
    pub fn tip_partials(&self, lengths: &[f64]) -> Vec<[f64; 2]> {
        self.chords
            .iter()
            .zip(lengths)
            .map(|(c, &l)| if l > 0.0 { [c[0] / l, c[1] / l] } else { [0.0, 0.0] })
            .collect()
    }
}

/// ∂/∂l_k of Σ_j weights_j · r(s_j) at fixed nodal angles, for ascending samples s_j = j L / N
/// (which move with L); `positions` and `tangents` at the samples.
pub(super) fn weighted_position_partials(
    geometry: &SegmentGeometry,
    lengths: &[f64],
    samples: &[f64],
    positions: &[[f64; 2]],
    tangents: &[[f64; 2]],
    weights: &[[f64; 2]],
) -> Vec<f64> {
    let total = *geometry.starts.last().unwrap_or(&0.0);
    let segments = lengths.len();
    // Per segment i: Σ w_j and Σ w_j·τ_j over its samples, and their own term (k = i); the
    // terms of the segments before a sample (k < i) are then suffix sums: O(samples + segments).
    let mut weight_in = vec![[0.0; 2]; segments];
    let mut along_in = vec![0.0; segments];
    let mut own = vec![0.0; segments];
    let mut moving_with_length = 0.0;
    let next_non_empty = |from: usize| (from..segments).find(|&k| lengths[k] > 0.0);
    let mut i = next_non_empty(0).unwrap_or(0);
    for j in 0..samples.len() {
        let s = samples[j];
        // The segment holding s_j: the last non-empty one starting at or before it (on a
        // boundary either side gives the same derivative).
        while let Some(next) = next_non_empty(i + 1) {
            if geometry.starts[next] > s {
                break;
            }
            i = next;
        }
        let w = weights[j];
        let t = tangents[j];
        let w_dot_t = w[0] * t[0] + w[1] * t[1];
        moving_with_length += w_dot_t * s / total;
        let l = lengths[i];
        if l > 0.0 {
            weight_in[i][0] += w[0];
            weight_in[i][1] += w[1];
            along_in[i] += w_dot_t;
            let r0 = geometry.start_positions[i];
            let sigma = ((s - geometry.starts[i]) / l).clamp(0.0, 1.0);
            let r = positions[j];
            own[i] += (w[0] * (r[0] - r0[0]) + w[1] * (r[1] - r0[1])) / l - sigma * w_dot_t;
        }
    }
    let mut out = vec![moving_with_length; segments];
    let (mut weight_beyond, mut along_beyond) = ([0.0; 2], 0.0);
    for k in (0..segments).rev() {
        let l = lengths[k];
        if l > 0.0 {
            let c = geometry.chords[k];
            out[k] +=
                (weight_beyond[0] * c[0] + weight_beyond[1] * c[1]) / l - along_beyond + own[k];
        }
        weight_beyond[0] += weight_in[k][0];
        weight_beyond[1] += weight_in[k][1];
        along_beyond += along_in[k];
    }
    out
}
