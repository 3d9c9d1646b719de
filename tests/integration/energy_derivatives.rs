//! The discrete energy's gradient and Hessian against central finite differences of the energy
//! itself, for linear, quadratic and cubic elements. Newton's convergence and the bifurcation
//! detection (inertia and lowest eigenvalue of the Hessian) both rest on them being exact.

use beamopt::model::fem::{LoadState, Mesh};

/// A deterministic pseudo-random sequence in [−1, 1] (no test may depend on luck).
fn sequence(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    move || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// A three-segment mesh with uneven stiffness, eigen-curvature, a non-uniform field V and a tip
/// couple, at a bent, non-trivial state θ.
fn problem(degree: usize, seed: u64) -> (Mesh, Vec<f64>, LoadState, Vec<f64>) {
    let mut random = sequence(seed);
    let lengths = [0.01, 0.004, 0.016];
    let mesh = Mesh::new(degree, 9, &lengths, &[1.0, 2.0, 1.0], 0.2);
    let stiffness: Vec<f64> = (0..mesh.elements.len()).map(|_| 1e-4 * (1.5 + random())).collect();
    let points = mesh.elements.len() * mesh.points_per_element();
    let loads = LoadState {
        eigen_curvature: (0..mesh.elements.len()).map(|_| 20.0 * random()).collect(),
        field: (0..points).map(|_| [0.05 * random(), 0.05 * random()]).collect(),
        tip_moment: 1e-4 * random(),
    };
    let theta: Vec<f64> =
        (0..mesh.node_count()).map(|k| 0.2 + 0.1 * k as f64 + 0.8 * random()).collect();
    (mesh, stiffness, loads, theta)
}

fn energy(mesh: &Mesh, stiffness: &[f64], loads: &LoadState, theta: &[f64]) -> f64 {
    let mut assembly = mesh.new_assembly();
    mesh.assemble(theta, stiffness, loads, true, &mut assembly);
    assembly.energy
}

#[test]
fn gradient_and_hessian_match_finite_differences_of_the_energy() {
    for degree in 1..=3 {
        for seed in 0..3 {
            let (mesh, stiffness, loads, theta) = problem(degree, seed);
            let mut assembly = mesh.new_assembly();
            mesh.assemble(&theta, &stiffness, &loads, true, &mut assembly);
            let n = theta.len() - 1;
            assert_eq!(assembly.gradient.len(), n);
            let h = 1e-5;
            let gradient_scale = assembly.gradient.iter().fold(0.0f64, |m, g| m.max(g.abs()));
            assert!(gradient_scale > 0.0);
            let hessian_scale = (0..n).fold(0.0f64, |m, i| m.max(assembly.hessian.get(i, i).abs()));
            for i in 0..n {
                let mut plus = theta.clone();
                let mut minus = theta.clone();
                plus[i + 1] += h;
                minus[i + 1] -= h;
                // ∂Π/∂θ_i by central differences of Π.
                let numeric = (energy(&mesh, &stiffness, &loads, &plus)
                    - energy(&mesh, &stiffness, &loads, &minus))
                    / (2.0 * h);
                let exact = assembly.gradient[i];
                assert!(
                    (numeric - exact).abs() <= 1e-6 * gradient_scale,
                    "P{degree} seed {seed}: dΠ/dθ_{i} {exact} vs finite difference {numeric}"
                );
                // Column i of the Hessian by central differences of the gradient.
                let mut at_plus = mesh.new_assembly();
                let mut at_minus = mesh.new_assembly();
                mesh.assemble(&plus, &stiffness, &loads, false, &mut at_plus);
                mesh.assemble(&minus, &stiffness, &loads, false, &mut at_minus);
                for j in 0..n {
                    let numeric = (at_plus.gradient[j] - at_minus.gradient[j]) / (2.0 * h);
                    let exact = assembly.hessian.get(j, i);
                    assert!(
                        (numeric - exact).abs() <= 1e-6 * hessian_scale,
                        "P{degree} seed {seed}: H[{j}][{i}] {exact} vs finite difference {numeric}"
                    );
                }
            }
        }
    }
}
