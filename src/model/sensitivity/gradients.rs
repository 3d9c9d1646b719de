//! Gradients of the positions the outputs are made of with respect to the nodal angles: the
//! right-hand sides of the adjoint solves. They differentiate exactly what `Mesh::positions_at`
//! computes (the closed-form arc chord of linear elements, the 5-point Gauss chord otherwise).

use crate::model::fem::{gauss_legendre, lagrange, Mesh};

/// ∂/∂θ of Σ_j weights_j · r(s_j) over every node (clamp first), for ascending `samples`.
pub(super) fn positions_gradient(
    mesh: &Mesh,
    theta: &[f64],
    samples: &[f64],
    weights: &[[f64; 2]],
) -> Vec<f64> {
    let elements = &mesh.elements;
    let mut out = vec![0.0; theta.len()];
    let chord = ChordGradient::new(mesh);
    // Weight of the samples whose last (partial) element is e; every element before it is whole.
    let mut partial_in = vec![[0.0; 2]; elements.len()];
    let mut e = 0;
    for (&target, w) in samples.iter().zip(weights) {
        let target = target.clamp(0.0, mesh.length);
        // The walk of `Mesh::positions_at`.
        while e + 1 < elements.len() && elements[e].start + elements[e].length <= target {
            e += 1;
        }
        let el = elements[e];
        partial_in[e][0] += w[0];
        partial_in[e][1] += w[1];
        chord.add(theta, e, el.start, target.min(el.start + el.length), *w, &mut out);
    }
    let mut whole = [0.0; 2];
    for e in (0..elements.len()).rev() {
        if whole != [0.0, 0.0] {
            let el = elements[e];
            chord.add(theta, e, el.start, el.start + el.length, whole, &mut out);
        }
        whole[0] += partial_in[e][0];
        whole[1] += partial_in[e][1];
    }
    out
}

/// Adds `weight · ∂chord(e, a, b)/∂θ` to `out` (every node).
struct ChordGradient<'m> {
    mesh: &'m Mesh,
    points: Vec<f64>,
    weights: Vec<f64>,
}

impl<'m> ChordGradient<'m> {
    fn new(mesh: &'m Mesh) -> Self {
        let (points, weights) = gauss_legendre(5);
        Self { mesh, points, weights }
    }

    fn add(&self, theta: &[f64], e: usize, a: f64, b: f64, weight: [f64; 2], out: &mut [f64]) {
        if b <= a {
            return;
        }
        let el = self.mesh.elements[e];
        let p = self.mesh.degree;
        let first = e * p;
        let xi = |s: f64| ((s - el.start) / el.length).clamp(0.0, 1.0);
        if p == 1 {
            let (xa, xb) = (xi(a), xi(b));
            let ta = theta[first] * (1.0 - xa) + theta[first + 1] * xa;
            let tb = theta[first] * (1.0 - xb) + theta[first + 1] * xb;
            let (da, db) = arc_chord_partials(ta, tb, b - a);
            let ga = weight[0] * da[0] + weight[1] * da[1];
            let gb = weight[0] * db[0] + weight[1] * db[1];
            out[first] += ga * (1.0 - xa) + gb * (1.0 - xb);
            out[first + 1] += ga * xa + gb * xb;
            return;
        }
        let mut values = [0.0; 4];
        let mut slopes = [0.0; 4];
        for (x, w) in self.points.iter().zip(&self.weights) {
            let s = a + x * (b - a);
            lagrange(p, xi(s), &mut values[..=p], &mut slopes[..=p]);
            let angle: f64 = (0..=p).map(|k| values[k] * theta[first + k]).sum();
            let (sin, cos) = angle.sin_cos();
            let c = (b - a) * w * (-weight[0] * sin + weight[1] * cos);
            for k in 0..=p {
                out[first + k] += c * values[k];
            }
        }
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
    let (sin_m, cos_m) = mid.sin_cos();
    let along_mid = [-l * sinc * sin_m, l * sinc * cos_m];
    let along_half = [l * sinc_slope * cos_m, l * sinc_slope * sin_m];
    let da = [0.5 * (along_mid[0] - along_half[0]), 0.5 * (along_mid[1] - along_half[1])];
    let db = [0.5 * (along_mid[0] + along_half[0]), 0.5 * (along_mid[1] + along_half[1])];
    (da, db)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central differences of `Mesh::positions_at` in every nodal angle.
    fn check(degree: usize) {
        let mesh = Mesh::new(degree, 7, &[0.01, 0.0, 0.02], &[1.0, 1.0, 2.0], 0.1);
        let theta: Vec<f64> =
            (0..mesh.node_count()).map(|k| 0.1 + 0.37 * (k as f64 * 1.3).sin()).collect();
        let samples = [0.004, 0.0101, 0.017, 0.03];
        let weights = [[0.3, -1.0], [1.0, 0.5], [-0.7, 0.2], [0.4, 0.9]];
        let value = |t: &[f64]| -> f64 {
            mesh.positions_at(t, &samples)
                .iter()
                .zip(&weights)
                .map(|(r, w)| r[0] * w[0] + r[1] * w[1])
                .sum()
        };
        let gradient = positions_gradient(&mesh, &theta, &samples, &weights);
        for k in 0..theta.len() {
            let h = 1e-6;
            let (mut plus, mut minus) = (theta.clone(), theta.clone());
            plus[k] += h;
            minus[k] -= h;
            let fd = (value(&plus) - value(&minus)) / (2.0 * h);
            assert!(
                (fd - gradient[k]).abs() < 1e-7 * (1e-3 + fd.abs()),
                "p{degree} node {k}: {fd} vs {}",
                gradient[k]
            );
        }
    }

    #[test]
    fn position_gradients_match_central_differences() {
        for degree in 1..=3 {
            check(degree);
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
