//! The positions the outputs are made of, and their gradients with respect to the nodal angles
//! (the right-hand sides of the adjoint solves), in one quadrature pass each.
//!
//! The positions are the solver's (`Mesh::positions_at`), bit for bit: a sample's position is
//! the sum of the whole chords of the elements before it plus the chord from its element's start
//! to it, each `∫_a^b (cos θ, sin θ) ds` integrated as the solver does (in closed form for linear
//! elements, a circular arc; by 5-point Gauss otherwise). A chord's derivative in the element's
//! nodal angles is `∫_a^b (−sin θ, cos θ) N_k ds` by the same rule, from the same sines and
//! cosines. So `∂/∂θ_k Σ_j d_j · r(s_j)` is a sum over the pieces: a sample's own piece with its
//! weight d_j, a whole element with the sum of the weights of the samples beyond it.

// Index loops mirror the quadrature formulas (as in fem.rs).
#![allow(clippy::needless_range_loop)]

use crate::model::fem::Mesh;
#[cfg(target_arch = "x86_64")]
use crate::model::trig::Avx2;
use crate::model::trig::{sin_cos, Baseline, Lanes};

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

/// Which samples' weights a piece's chord enters with.
#[derive(Clone, Copy)]
enum Weight {
    /// A sample's own piece (from its element's start to it): that sample's weight.
    Sample(usize),
    /// A whole element: the weights of the samples from this one on (all beyond the element).
    From(usize),
}

// Inlined into the AVX2 build of the sample pass, like the solver's chords.
#[inline(always)]
fn piece(lanes: impl Lanes, mesh: &Mesh, theta: &[f64], e: usize, a: f64, b: f64) -> Piece {
    let p = mesh.degree;
    let first_node = e * p;
    let mut out = Piece {
        element: e,
        first_node,
        chord: [0.0; 2],
        end_tangent: [0.0; 2],
        moments: [[0.0; 2]; 4],
    };
    if p == 1 {
        // As `Mesh::chord`: the arc between the angles at a and b.
        let (xa, xb) = (mesh.xi_in(e, a), mesh.xi_in(e, b));
        let ta = mesh.angle_in(theta, e, a);
        let tb = mesh.angle_in(theta, e, b);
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
    match p {
        2 => gauss_piece::<3>(lanes, mesh, theta, e, [a, b], &mut out),
        _ => gauss_piece::<4>(lanes, mesh, theta, e, [a, b], &mut out),
    }
    out
}

/// The Gauss part of [`piece`] for `NP` = degree + 1 nodes (fixed-size loops unroll): the
/// solver's chord, and its moments from the same sines and cosines.
#[inline(always)]
fn gauss_piece<const NP: usize>(
    lanes: impl Lanes,
    mesh: &Mesh,
    theta: &[f64],
    e: usize,
    [a, b]: [f64; 2],
    out: &mut Piece,
) {
    let gauss = mesh.gauss_chord::<NP>(lanes, theta, e, a, b);
    out.chord = gauss.chord;
    out.end_tangent = [gauss.cosines[5], gauss.sines[5]];
    if b <= a {
        return;
    }
    let length = b - a;
    // Accumulated in registers, stored once.
    let mut moments = [[0.0; 2]; NP];
    for q in 0..5 {
        let weight = gauss.weights[q] * length;
        let (along_sin, along_cos) = (weight * gauss.sines[q], weight * gauss.cosines[q]);
        for k in 0..NP {
            moments[k][0] -= along_sin * gauss.values[q][k];
            moments[k][1] += along_cos * gauss.values[q][k];
        }
    }
    out.moments[..NP].copy_from_slice(&moments);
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
    /// `Mesh::positions_at` at the samples, the same bits.
    pub positions: Vec<[f64; 2]>,
    pub tangents: Vec<[f64; 2]>,
    /// Every sample's own piece and every whole element, in order, with the weights each enters
    /// with.
    pieces: Vec<(Weight, Piece)>,
}

pub(super) fn sample_positions(mesh: &Mesh, theta: &[f64], samples: &[f64]) -> SampledPositions {
    #[cfg(target_arch = "x86_64")]
    if let Some(avx2) = Avx2::detect() {
        // SAFETY: the CPU has AVX2 (detected just above).
        return unsafe { sample_positions_avx2(avx2, mesh, theta, samples) };
    }
    sample_positions_with(Baseline, mesh, theta, samples)
}

/// [`sample_positions`] compiled for AVX2, as `Mesh::positions_at`: the same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn sample_positions_avx2(
    avx2: Avx2,
    mesh: &Mesh,
    theta: &[f64],
    samples: &[f64],
) -> SampledPositions {
    sample_positions_with(avx2, mesh, theta, samples)
}

/// The walk of `Mesh::positions_at_portable`, keeping every chord's moments.
#[inline(always)]
fn sample_positions_with(
    lanes: impl Lanes,
    mesh: &Mesh,
    theta: &[f64],
    samples: &[f64],
) -> SampledPositions {
    let elements = &mesh.elements;
    let mut out = SampledPositions {
        positions: Vec::with_capacity(samples.len()),
        tangents: Vec::with_capacity(samples.len()),
        pieces: Vec::with_capacity(samples.len() + elements.len()),
    };
    let whole = |out: &mut SampledPositions, origin: &mut [f64; 2], e: usize, beyond: usize| {
        let el = elements[e];
        let chord = piece(lanes, mesh, theta, e, el.start, el.start + el.length);
        *origin = [origin[0] + chord.chord[0], origin[1] + chord.chord[1]];
        out.pieces.push((Weight::From(beyond), chord));
    };
    let mut e = 0;
    let mut origin = [0.0, 0.0];
    for (j, &target) in samples.iter().enumerate() {
        let target = target.clamp(0.0, mesh.length);
        while e + 1 < elements.len() && elements[e].start + elements[e].length <= target {
            whole(&mut out, &mut origin, e, j);
            e += 1;
        }
        let el = elements[e];
        let end = target.min(el.start + el.length);
        let own = piece(lanes, mesh, theta, e, el.start, end);
        out.positions.push([origin[0] + own.chord[0], origin[1] + own.chord[1]]);
        out.tangents.push(own.end_tangent);
        out.pieces.push((Weight::Sample(j), own));
    }
    for e in e..elements.len() {
        whole(&mut out, &mut origin, e, samples.len());
    }
    out
}

impl SampledPositions {
    /// The tip and its gradients, from the whole elements' pieces (which tile the beam), without
    /// integrating the elements again.
    pub fn tip_gradients(&self, elements: usize, nodes: usize) -> TipGradients {
        let mut out = TipGradients {
            tip: [0.0; 2],
            x: vec![0.0; nodes],
            z: vec![0.0; nodes],
            element_chords: vec![[0.0; 2]; elements],
        };
        for (_, piece) in self.pieces.iter().filter(|(w, _)| matches!(w, Weight::From(_))) {
            out.tip[0] += piece.chord[0];
            out.tip[1] += piece.chord[1];
            out.element_chords[piece.element] = piece.chord;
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
        // The weights of samples j, j + 1, ...
        let mut beyond = vec![[0.0; 2]; weights.len() + 1];
        for j in (0..weights.len()).rev() {
            beyond[j] = [beyond[j + 1][0] + weights[j][0], beyond[j + 1][1] + weights[j][1]];
        }
        let mut out = vec![0.0; nodes];
        for (weight, piece) in &self.pieces {
            let w = match *weight {
                Weight::Sample(j) => weights[j],
                Weight::From(j) => beyond[j],
            };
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
            // The clamp, inside elements, a segment boundary (a node) and the tip.
            let samples = [0.0, 0.004, 0.01, 0.0101, 0.017, 0.03];
            let weights =
                [[0.2, 0.1], [0.3, -1.0], [-0.5, 0.8], [1.0, 0.5], [-0.7, 0.2], [0.4, 0.9]];
            let sampled = sample_positions(&mesh, &theta, &samples);
            // The solver's positions, bit for bit (the shape output reuses them).
            assert_eq!(sampled.positions, mesh.positions_at(&theta, &samples), "degree {degree}");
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
