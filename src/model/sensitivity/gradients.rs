//! The positions the outputs are made of, and their gradients with respect to the nodal angles
//! (the right-hand sides of the adjoint solves), in one quadrature pass each.
//!
//! A chord `∫_a^b (cos θ, sin θ) ds` inside an element is integrated as the solver does: in closed
//! form for linear elements (a circular arc), by 5-point Gauss otherwise, and its derivative in the
//! element's nodal angles is `∫_a^b (−sin θ, cos θ) N_k ds` by the same rule. The shape error's
//! samples cut the elements into sub-intervals; a sample's position is the sum of the chords
//! before it, so `∂/∂θ_k Σ_j d_j · r(s_j) = Σ_intervals W · ∂chord/∂θ_k` with W the sum of the
//! weights d_j of the samples at or beyond the interval.

// Index loops mirror the quadrature formulas (as in fem.rs).
#![allow(clippy::needless_range_loop)]

use crate::model::fem::{gauss_legendre, Mesh};
#[cfg(target_arch = "x86_64")]
use crate::model::trig::Avx2;
use crate::model::trig::{sin_cos, Baseline, Lanes};

/// Lagrange basis of the mesh's degree at arbitrary ξ without divisions, and the 5-point Gauss
/// rule of the chords (the solver's).
struct ChordRule {
    points: [f64; 5],
    weights: [f64; 5],
    inverse_denominators: [f64; 4],
}

impl ChordRule {
    fn new(degree: usize) -> Self {
        let (points, weights) = gauss_legendre(5);
        let node = |k: usize| k as f64 / degree as f64;
        let mut inverse_denominators = [0.0; 4];
        for (k, inverse) in inverse_denominators.iter_mut().enumerate().take(degree + 1) {
            *inverse =
                1.0 / (0..=degree).filter(|&m| m != k).map(|m| node(k) - node(m)).product::<f64>();
        }
        Self {
            points: points.try_into().expect("5 points"),
            weights: weights.try_into().expect("5 weights"),
            inverse_denominators,
        }
    }

    /// N_k(ξ) for k < `NP` = degree + 1 nodes (fixed-size loops unroll).
    #[inline]
    fn basis_fixed<const NP: usize>(&self, xi: f64) -> [f64; NP] {
        let p = (NP - 1) as f64;
        let mut differences = [0.0; NP];
        for (m, d) in differences.iter_mut().enumerate() {
            *d = xi - m as f64 / p;
        }
        let mut out = [0.0; NP];
        for k in 0..NP {
            let mut product = self.inverse_denominators[k];
            for (m, d) in differences.iter().enumerate() {
                if m != k {
                    product *= d;
                }
            }
            out[k] = product;
        }
        out
    }
}

/// The chord of [a, b] inside element `e` and, per node k of the element, the two components of
/// its derivative in θ_k (`moments[k] = ∂chord/∂θ_k`).
struct Piece {
    element: usize,
    first_node: usize,
    chord: [f64; 2],
    /// The unit tangent (cos θ, sin θ) at the piece's end.
    end_tangent: [f64; 2],
    moments: [[f64; 2]; 4],
}

fn piece(
    lanes: impl Lanes,
    mesh: &Mesh,
    rule: &ChordRule,
    theta: &[f64],
    e: usize,
    a: f64,
    b: f64,
) -> Piece {
    let el = mesh.elements[e];
    let p = mesh.degree;
    let first_node = e * p;
    let xi = |s: f64| ((s - el.start) / el.length).clamp(0.0, 1.0);
    let mut out = Piece {
        element: e,
        first_node,
        chord: [0.0; 2],
        end_tangent: [0.0; 2],
        moments: [[0.0; 2]; 4],
    };
    if p == 1 {
        let (xa, xb) = (xi(a), xi(b));
        let ta = theta[first_node] * (1.0 - xa) + theta[first_node + 1] * xa;
        let tb = theta[first_node] * (1.0 - xb) + theta[first_node + 1] * xb;
        let (sin, cos) = sin_cos(tb);
        out.end_tangent = [cos, sin];
        if b > a {
            out.chord = crate::model::fem::arc_chord(ta, tb, b - a);
            let (da, db) = arc_chord_partials(ta, tb, b - a);
            for c in 0..2 {
                out.moments[0][c] = da[c] * (1.0 - xa) + db[c] * (1.0 - xb);
                out.moments[1][c] = da[c] * xa + db[c] * xb;
            }
        }
        return out;
    }
    let nodal = &theta[first_node..=first_node + p];
    let length = (b - a).max(0.0);
    match p {
        2 => gauss_piece::<3>(lanes, rule, nodal, [xi(a), xi(b)], length, &mut out),
        _ => gauss_piece::<4>(lanes, rule, nodal, [xi(a), xi(b)], length, &mut out),
    }
    out
}

/// The Gauss part of [`piece`] for `NP` = degree + 1 nodes (fixed-size loops unroll): the piece
/// is [xa, xb] in the element's coordinate, `length` long. Six lanes: the five Gauss points and
/// the end, for its tangent.
#[inline]
fn gauss_piece<const NP: usize>(
    lanes: impl Lanes,
    rule: &ChordRule,
    nodal: &[f64],
    [xa, xb]: [f64; 2],
    length: f64,
    out: &mut Piece,
) {
    let nodal: [f64; NP] = nodal.try_into().expect("one angle per node");
    let mut values = [[0.0; NP]; 6];
    let mut angles = [0.0; 6];
    for q in 0..6 {
        let xi = if q < 5 { xa + rule.points[q] * (xb - xa) } else { xb };
        values[q] = rule.basis_fixed::<NP>(xi);
        for k in 0..NP {
            angles[q] += values[q][k] * nodal[k];
        }
    }
    let (sin, cos) = lanes.sin_cos(angles);
    // Accumulated in registers, stored once.
    let mut chord = [0.0; 2];
    let mut moments = [[0.0; 2]; NP];
    for q in 0..5 {
        let weight = rule.weights[q] * length;
        let (along_sin, along_cos) = (weight * sin[q], weight * cos[q]);
        chord[0] += along_cos;
        chord[1] += along_sin;
        for k in 0..NP {
            moments[k][0] -= along_sin * values[q][k];
            moments[k][1] += along_cos * values[q][k];
        }
    }
    out.chord = chord;
    out.moments[..NP].copy_from_slice(&moments);
    out.end_tangent = [cos[5], sin[5]];
}

/// The tip and its gradients: r_tip, ∂x_tip/∂θ and ∂z_tip/∂θ over every node, and the chord of
/// every element.
pub(super) struct TipGradients {
    pub tip: [f64; 2],
    pub x: Vec<f64>,
    pub z: Vec<f64>,
    pub element_chords: Vec<[f64; 2]>,
}

pub(super) fn tip_gradients(mesh: &Mesh, theta: &[f64]) -> TipGradients {
    // With no samples the pieces are the whole elements.
    sample_positions(mesh, theta, &[]).tip_gradients(mesh.elements.len(), theta.len())
}

/// Positions and tangents at ascending sample arc lengths, with what is needed to differentiate
/// any weighted sum of the positions afterwards.
pub(super) struct SampledPositions {
    pub positions: Vec<[f64; 2]>,
    pub tangents: Vec<[f64; 2]>,
    /// The sub-intervals between element ends and samples, in order: the first sample at or
    /// beyond each, and its chord derivatives.
    pieces: Vec<(usize, Piece)>,
}

pub(super) fn sample_positions(mesh: &Mesh, theta: &[f64], samples: &[f64]) -> SampledPositions {
    #[cfg(target_arch = "x86_64")]
    if let Some(avx2) = Avx2::detect() {
        return sample_positions_with(avx2, mesh, theta, samples);
    }
    sample_positions_with(Baseline, mesh, theta, samples)
}

fn sample_positions_with(
    lanes: impl Lanes,
    mesh: &Mesh,
    theta: &[f64],
    samples: &[f64],
) -> SampledPositions {
    let rule = ChordRule::new(mesh.degree);
    let mut out = SampledPositions {
        positions: Vec::with_capacity(samples.len()),
        tangents: Vec::with_capacity(samples.len()),
        pieces: Vec::with_capacity(samples.len() + mesh.elements.len()),
    };
    let mut origin = [0.0, 0.0];
    let mut j = 0;
    for (e, el) in mesh.elements.iter().enumerate() {
        let end = el.start + el.length;
        let last = e + 1 == mesh.elements.len();
        let mut a = el.start;
        // Samples inside this element (every remaining one in the last element).
        while j < samples.len() && (samples[j].clamp(0.0, mesh.length) <= end || last) {
            let s = samples[j].clamp(0.0, mesh.length).max(a);
            let cut = piece(lanes, mesh, &rule, theta, e, a, s);
            origin[0] += cut.chord[0];
            origin[1] += cut.chord[1];
            out.positions.push(origin);
            out.tangents.push(cut.end_tangent);
            out.pieces.push((j, cut));
            a = s;
            j += 1;
        }
        // The rest of the element (beyond the last sample too: the pieces tile the beam).
        if a < end {
            let rest = piece(lanes, mesh, &rule, theta, e, a, end);
            origin[0] += rest.chord[0];
            origin[1] += rest.chord[1];
            out.pieces.push((j, rest));
        }
    }
    out
}

impl SampledPositions {
    /// The tip and its gradients, from the pieces (which tile the beam): the same as
    /// [`tip_gradients`] up to quadrature error, without integrating the elements again.
    pub fn tip_gradients(&self, elements: usize, nodes: usize) -> TipGradients {
        let mut out = TipGradients {
            tip: [0.0; 2],
            x: vec![0.0; nodes],
            z: vec![0.0; nodes],
            element_chords: vec![[0.0; 2]; elements],
        };
        for (_, piece) in &self.pieces {
            out.tip[0] += piece.chord[0];
            out.tip[1] += piece.chord[1];
            let chord = &mut out.element_chords[piece.element];
            chord[0] += piece.chord[0];
            chord[1] += piece.chord[1];
            for (k, m) in piece.moments.iter().enumerate() {
                if piece.first_node + k < nodes {
                    out.x[piece.first_node + k] += m[0];
                    out.z[piece.first_node + k] += m[1];
                }
            }
        }
        out
    }

    /// ∂/∂θ over every node of Σ_j weights_j · r(s_j).
    pub fn gradient(&self, weights: &[[f64; 2]], nodes: usize) -> Vec<f64> {
        // W of the pieces ending at or before sample j: the weights of samples j, j + 1, ...
        let mut beyond = vec![[0.0; 2]; weights.len() + 1];
        for j in (0..weights.len()).rev() {
            beyond[j] = [beyond[j + 1][0] + weights[j][0], beyond[j + 1][1] + weights[j][1]];
        }
        let mut out = vec![0.0; nodes];
        for (j, piece) in &self.pieces {
            let w = beyond[*j];
            for (k, m) in piece.moments.iter().enumerate() {
                if piece.first_node + k < nodes {
                    out[piece.first_node + k] += w[0] * m[0] + w[1] * m[1];
                }
            }
        }
        out
    }
}

/// Partial derivatives of `fem::arc_chord(ta, tb, l)` in `ta` and `tb`, with the same small-angle
/// branch.
fn arc_chord_partials(ta: f64, tb: f64, l: f64) -> ([f64; 2], [f64; 2]) {
    let mid = 0.5 * (ta + tb);
    let half = 0.5 * (tb - ta);
    let (sinc, sinc_slope) = if half.abs() < 1e-4 {
        (1.0 - half * half / 6.0, -half / 3.0)
    } else {
        let (s, c) = half.sin_cos();
        (s / half, (half * c - s) / (half * half))
    };
    let (sin_m, cos_m) = crate::model::trig::sin_cos(mid);
    let along_mid = [-l * sinc * sin_m, l * sinc * cos_m];
    let along_half = [l * sinc_slope * cos_m, l * sinc_slope * sin_m];
    let da = [0.5 * (along_mid[0] - along_half[0]), 0.5 * (along_mid[1] - along_half[1])];
    let db = [0.5 * (along_mid[0] + along_half[0]), 0.5 * (along_mid[1] + along_half[1])];
    (da, db)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mesh_and_state(degree: usize) -> (Mesh, Vec<f64>) {
        let mesh = Mesh::new(degree, 7, &[0.01, 0.0, 0.02], &[1.0, 1.0, 2.0], 0.1);
        let theta: Vec<f64> = (0..mesh.node_count())
            .map(|k| 0.1 + 0.08 * k as f64 + 0.05 * (k as f64 * 1.3).sin())
            .collect();
        (mesh, theta)
    }

    /// Central differences of `value` in every nodal angle against `gradient`.
    fn check_gradient(theta: &[f64], gradient: &[f64], value: &dyn Fn(&[f64]) -> f64) {
        for k in 0..theta.len() {
            let h = 1e-6;
            let (mut plus, mut minus) = (theta.to_vec(), theta.to_vec());
            plus[k] += h;
            minus[k] -= h;
            let fd = (value(&plus) - value(&minus)) / (2.0 * h);
            assert!(
                (fd - gradient[k]).abs() < 1e-7 * (1e-3 + fd.abs()),
                "node {k}: {fd} vs {}",
                gradient[k]
            );
        }
    }

    #[test]
    fn positions_match_the_solvers_and_their_gradients_match_central_differences() {
        for degree in 1..=3 {
            let (mesh, theta) = mesh_and_state(degree);
            let samples = [0.004, 0.0101, 0.017, 0.03];
            let weights = [[0.3, -1.0], [1.0, 0.5], [-0.7, 0.2], [0.4, 0.9]];
            let sampled = sample_positions(&mesh, &theta, &samples);
            let solver = mesh.positions_at(&theta, &samples);
            // The same 5-point rule on the sub-intervals between samples rather than on
            // [element start, sample]: equal to quadrature error (6e-12 m here, on 7 elements).
            for (mine, theirs) in sampled.positions.iter().zip(&solver) {
                let gap = (mine[0] - theirs[0]).abs().max((mine[1] - theirs[1]).abs());
                assert!(gap < 1e-9 * 0.03, "degree {degree}: positions differ by {gap:e} m");
            }
            // The gradient is exact for these positions (not for the solver's rule on other
            // intervals, which differs by the quadrature error above).
            let value = |t: &[f64]| -> f64 {
                sample_positions(&mesh, t, &samples)
                    .positions
                    .iter()
                    .zip(&weights)
                    .map(|(r, w)| r[0] * w[0] + r[1] * w[1])
                    .sum()
            };
            check_gradient(&theta, &sampled.gradient(&weights, theta.len()), &value);
            let tip = tip_gradients(&mesh, &theta);
            let at_tip = |t: &[f64], c: usize| mesh.positions_at(t, &[0.03])[0][c];
            check_gradient(&theta, &tip.x, &|t| at_tip(t, 0));
            check_gradient(&theta, &tip.z, &|t| at_tip(t, 1));
            let angles = mesh.angles_at(&theta, &samples);
            for (t, a) in sampled.tangents.iter().zip(angles) {
                assert!((t[0] - a.cos()).abs() < 1e-14 && (t[1] - a.sin()).abs() < 1e-14);
            }
        }
    }

    #[test]
    fn arc_chord_partials_match_central_differences_on_both_branches() {
        for (ta, tb) in [(0.3, 1.7), (0.5, 0.5 + 1e-5)] {
            let (da, db) = arc_chord_partials(ta, tb, 0.02);
            let h = 1e-7;
            let fd = |f: &dyn Fn(f64) -> [f64; 2]| {
                let (p, m) = (f(h), f(-h));
                [(p[0] - m[0]) / (2.0 * h), (p[1] - m[1]) / (2.0 * h)]
            };
            let fa = fd(&|d| crate::model::fem::arc_chord(ta + d, tb, 0.02));
            let fb = fd(&|d| crate::model::fem::arc_chord(ta, tb + d, 0.02));
            for c in 0..2 {
                assert!((fa[c] - da[c]).abs() < 1e-8 * 0.02, "{fa:?} {da:?}");
                assert!((fb[c] - db[c]).abs() < 1e-8 * 0.02, "{fb:?} {db:?}");
            }
        }
    }
}
