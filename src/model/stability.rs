//! Stability of an equilibrium: the lowest eigenpair of the discrete tangent stiffness (the second
//! variation of the energy), by Sturm bisection on LDLᵀ inertia and inverse iteration.

use crate::model::banded::{Ldlt, SymmetricBanded};
use crate::model::fem::Mesh;

/// Most bisection steps of [`lowest_eigenvalue`]: 200 halve any finite interval to round-off.
const MAX_BISECTIONS: usize = 200;
/// Most nudges of a shift that hits an exactly singular (or non-finite) factorisation.
const MAX_NUDGES: usize = 60;

/// Lowest eigenvalue of `a` and its unit eigenvector (sign fixed: largest component positive).
/// Every loop is bounded: on a matrix whose spectrum double precision cannot resolve (entries
/// near overflow, non-finite entries) the eigenvalue is NaN, which every caller reads as "not
/// stable".
pub fn lowest_eigenpair(a: &SymmetricBanded) -> (f64, Vec<f64>) {
    let lambda = lowest_eigenvalue(a);
    let n = a.size();
    let (lo, hi) = a.gershgorin();
    let scale = hi.abs().max(lo.abs()).max(f64::MIN_POSITIVE);
    let mut work = Ldlt::empty();
    // Shift just below the eigenvalue so that A − σI is positive definite and nearly singular.
    let mut gap = 1e-10 * scale;
    let mut shift = lambda - gap;
    let mut factored = lambda.is_finite() && a.factor_shifted_into(shift, &mut work);
    for _ in 0..MAX_NUDGES {
        if factored || !shift.is_finite() {
            break;
        }
        gap *= 2.0;
        shift = lambda - gap;
        factored = a.factor_shifted_into(shift, &mut work);
    }
    if !factored {
        return (f64::NAN, vec![0.0; n]);
    }
    let mut v = inverse_iteration(&work, n, 4);
    let largest = v.iter().copied().fold(0.0f64, |m, x| if x.abs() > m.abs() { x } else { m });
    if largest < 0.0 {
        v.iter_mut().for_each(|x| *x = -*x);
    }
    (lambda, v)
}

/// The unit vector after `iterations` steps of inverse iteration with `factor` (of A − σI): it
/// converges to the eigenvector of the eigenvalue of A nearest σ, as (|λ₁ − σ| / |λ₂ − σ|)^k.
pub fn inverse_iteration(factor: &Ldlt, n: usize, iterations: usize) -> Vec<f64> {
    inverse_iteration_with_quotient(factor, generic_start(n, f64::sin), iterations).0
}

/// [`inverse_iteration`] from `start` (consumed), with the Rayleigh quotient vᵀAv of its result
/// for A the factored matrix (unshifted), from the last step alone: with w = A⁻¹u and v = w/|w|,
/// vᵀAv = wᵀAw / wᵀw = wᵀu / wᵀw, so no product with A is needed.
pub fn inverse_iteration_with_quotient(
    factor: &Ldlt,
    start: Vec<f64>,
    iterations: usize,
) -> (Vec<f64>, f64) {
    let mut v = start;
    let mut quotient = f64::NAN;
    for i in 0..iterations {
        // Only the last step's quotient is kept: only it keeps a copy of its start.
        let start = (i + 1 == iterations).then(|| v.clone());
        factor.solve_in_place(&mut v);
        let squared = v.iter().map(|x| x * x).sum::<f64>();
        if let Some(u) = start {
            quotient = v.iter().zip(&u).map(|(w, u)| w * u).sum::<f64>() / squared;
        }
        let norm = squared.sqrt();
        v.iter_mut().for_each(|x| *x /= norm);
    }
    (v, quotient)
}

/// A start with a component along every mode (a constant vector can be orthogonal to one):
/// `1 + 0.1 sin(0.7 i)`, the sine from `sine` (libm's for the solver, whose paths depend on
/// its bits).
pub fn generic_start(n: usize, sine: impl Fn(f64) -> f64) -> Vec<f64> {
    (0..n).map(|i| 1.0 + 0.1 * sine(i as f64 * 0.7)).collect()
}

/// Whether every eigenvalue of `a` lies above `bound`: one Sturm count (the inertia of
/// A − bound·I) where [`lowest_eigenvalue`] bisects with some forty. False when A − bound·I is
/// exactly singular (the lowest eigenvalue is `bound`) or its factorisation is not finite, as a
/// NaN eigenvalue compares.
pub fn lowest_eigenvalue_above(a: &SymmetricBanded, bound: f64) -> bool {
    a.count_below(bound, &mut Ldlt::empty()) == Some(0)
}

/// The scale-free stability measure of a mode v of the tangent stiffness H: `vᵀHv / vᵀKv`, K
/// the bending stiffness alone. A ratio of energies, so a property of the state rather than of
/// the mesh or of the units: 1 where the loads do not soften the beam along v, 0 at a critical
/// state, negative past one. `loaded` is vᵀHv (for an eigenpair, the eigenvalue: |v| = 1).
pub fn stiffness_ratio(mesh: &Mesh, stiffness: &[f64], mode: &[f64], loaded: f64) -> f64 {
    loaded / bending_energy(mesh, stiffness, mode)
}

/// vᵀ K v of the bending stiffness alone, `∫ EI (v')² ds`, element by element, for a mode `v` of
/// the free nodes (the clamp's value is zero), with the assembly's quadrature rule.
pub fn bending_energy(mesh: &Mesh, stiffness: &[f64], mode: &[f64]) -> f64 {
    let (_, weights, _, slopes) = mesh.reference_rule();
    let np = weights.len();
    let p = np - 1;
    let node = |n: usize| if n == 0 { 0.0 } else { mode[n - 1] };
    let mut total = 0.0;
    for (e, el) in mesh.elements.iter().enumerate() {
        for (q, w) in weights.iter().enumerate() {
            let slope: f64 =
                (0..np).map(|k| slopes[q * np + k] * node(e * p + k)).sum::<f64>() / el.length;
            total += w * el.length * stiffness[e] * slope * slope;
        }
    }
    total
}

/// Lowest eigenvalue by bisection on the count of eigenvalues below a shift.
/// NaN when the spectrum cannot be bracketed in finite numbers.
pub fn lowest_eigenvalue(a: &SymmetricBanded) -> f64 {
    let (mut lo, mut hi) = a.gershgorin();
    if !(lo.is_finite() && hi.is_finite() && (hi - lo).is_finite()) {
        return f64::NAN;
    }
    let scale = hi.abs().max(lo.abs()).max(f64::MIN_POSITIVE);
    let mut work = Ldlt::empty();
    for _ in 0..MAX_BISECTIONS {
        if hi - lo <= 1e-13 * scale {
            break;
        }
        let mut mid = 0.5 * (lo + hi);
        // An exactly zero pivot says nothing about the spectrum: nudge the shift, by a growing
        // step that cannot fall below the spacing of doubles near `mid`.
        let mut nudge = (1e-3 * (hi - lo)).max(4.0 * f64::EPSILON * mid.abs());
        let mut count = None;
        for _ in 0..MAX_NUDGES {
            count = a.count_below(mid, &mut work);
            if count.is_some() || mid >= hi {
                break;
            }
            mid += nudge;
            nudge *= 2.0;
        }
        let Some(count) = count else {
            return f64::NAN;
        };
        if count == 0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lowest_eigenpair_of_the_discrete_laplacian() {
        // tridiag(−1, 2, −1): λ_min = 2 − 2 cos(π/(n+1)), v_k ∝ sin(kπ/(n+1)).
        let n = 30;
        let mut a = SymmetricBanded::zeros(n, 1);
        for i in 0..n {
            a.add(i, i, 2.0);
            if i > 0 {
                a.add(i, i - 1, -1.0);
            }
        }
        let (lambda, v) = lowest_eigenpair(&a);
        let exact = 2.0 - 2.0 * (std::f64::consts::PI / (n as f64 + 1.0)).cos();
        assert!((lambda - exact).abs() < 1e-11, "{lambda} vs {exact}");
        let norm: f64 = (1..=n)
            .map(|k| (k as f64 * std::f64::consts::PI / (n as f64 + 1.0)).sin().powi(2))
            .sum::<f64>()
            .sqrt();
        for (k, vk) in v.iter().enumerate() {
            let e = ((k + 1) as f64 * std::f64::consts::PI / (n as f64 + 1.0)).sin() / norm;
            assert!((vk - e).abs() < 1e-6);
        }
    }

    fn scale_of(eigenvalue: f64) -> f64 {
        eigenvalue.abs().max(1.0)
    }

    /// Random symmetric banded matrices, definite and indefinite, against nalgebra's dense
    /// symmetric eigen-decomposition: bifurcation detection rests on this value's sign.
    #[test]
    fn lowest_eigenvalue_matches_a_dense_eigendecomposition() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for case in 0..40 {
            let n = rng.gen_range(3..40);
            let bandwidth = rng.gen_range(1..4).min(n - 1);
            let shift = [0.0, 2.0, 5.0][case % 3]; // more or fewer negative eigenvalues
            let mut a = SymmetricBanded::zeros(n, bandwidth);
            let mut dense = nalgebra::DMatrix::<f64>::zeros(n, n);
            for i in 0..n {
                for j in i.saturating_sub(bandwidth)..=i {
                    let value: f64 =
                        rng.gen_range(-1.0..1.0) + if i == j { 3.0 - shift } else { 0.0 };
                    a.add(i, j, value);
                    dense[(i, j)] = value;
                    dense[(j, i)] = value;
                }
            }
            let exact = dense.clone().symmetric_eigen().eigenvalues.min();
            let lambda = lowest_eigenvalue(&a);
            // The one-count test agrees with the bisection on either side of the eigenvalue.
            for offset in [-1e-6, -1e-3, 1e-3, 1e-6] {
                let bound = exact + offset * scale_of(exact);
                assert_eq!(lowest_eigenvalue_above(&a, bound), offset < 0.0, "case {case}");
                assert_eq!(lowest_eigenvalue_above(&a, bound), lambda > bound, "case {case}");
            }
            let (pair, vector) = lowest_eigenpair(&a);
            let scale = scale_of(exact);
            assert!((lambda - exact).abs() < 1e-9 * scale, "case {case}: {lambda} vs {exact}");
            assert!((pair - exact).abs() < 1e-9 * scale, "case {case}: {pair} vs {exact}");
            // The vector is an eigenvector: ‖A v − λ v‖ small against ‖v‖ = 1.
            let v = nalgebra::DVector::from_vec(vector);
            let residual = (&dense * &v - &v * pair).norm();
            assert!(residual < 1e-6 * scale, "case {case}: residual {residual}");
        }
    }

    #[test]
    fn unresolvable_spectra_give_nan_in_bounded_time() {
        // Entries near overflow (a 1e-200 m element) and non-finite entries once made the
        // nudging loops spin forever.
        for big in [1e300, f64::MAX, f64::INFINITY, f64::NAN] {
            let mut a = SymmetricBanded::zeros(4, 1);
            for i in 0..4 {
                a.add(i, i, if i == 1 { big } else { 1.0 });
                if i > 0 {
                    a.add(i, i - 1, -0.5 * big.min(1e300));
                }
            }
            let lambda = lowest_eigenvalue(&a);
            let (pair, v) = lowest_eigenpair(&a);
            assert!(lambda.is_nan() || lambda.is_finite(), "{lambda}");
            if !lambda.is_finite() {
                assert!(!lowest_eigenvalue_above(&a, -1e300), "{big}: unresolvable is not stable");
            }
            assert_eq!(v.len(), 4);
            assert!(pair.is_nan() || pair.is_finite());
        }
    }
}
