//! The solver against exact solutions: circular arcs, Timoshenko's bimetal, the Bisshopp–Drucker
//! elastica (tip load and its magnetic twin), and the measured order of every discretisation.

use crate::support::common;

use beamopt::model::beam::{Beam, Segment};
use beamopt::model::config::Method;
use beamopt::model::electrostriction::Electrostriction;
use beamopt::model::scene::MagneticField;
use beamopt::model::solve::solve;
use common::*;

#[test]
fn tip_couple_gives_the_exact_circular_arc_in_closed_form() {
    let (length, ei, moment) = (0.03, 2e-5, 1e-3);
    let beam = uniform_beam(length, ei);
    let mut scene = scene();
    scene.tip_moment = moment;
    let solution = solve(&beam, &scene, &config(Method::FemP2, 16)).unwrap();
    let kappa = moment / ei;
    let tip = solution.tip();
    assert!(solution.diagnostics.closed_form);
    assert_eq!(solution.diagnostics.newton_iterations, 0);
    assert!((tip.x - (kappa * length).sin() / kappa).abs() < 1e-15);
    assert!((tip.z - (1.0 - (kappa * length).cos()) / kappa).abs() < 1e-15);
    assert!((tip.angle_deg - (kappa * length).to_degrees()).abs() < 1e-12);
    // Every point lies on the circle of radius 1/κ centred at (0, 1/κ).
    let s: Vec<f64> = (0..=50).map(|k| k as f64 * length / 50.0).collect();
    for p in solution.positions_at(&s) {
        let r = (p[0].powi(2) + (p[1] - 1.0 / kappa).powi(2)).sqrt();
        assert!((r - 1.0 / kappa).abs() < 1e-12 / kappa);
    }
}

#[test]
fn two_layer_electrostriction_matches_timoshenkos_bimetal() {
    // Bottom layer expands by ε (electro-active), top layer passive.
    let (t1, t2, y1, y2, strain) = (30e-6, 62e-6, 2e8, 2e7, 0.004);
    let coefficient = strain / (5e7f64).powi(2);
    let mut bottom = layer(y1, t1);
    bottom.electrostriction = Some(Electrostriction::Quadratic { coefficient });
    let length = 0.02;
    let beam = Beam {
        width: 0.01,
        clamp_angle: 0.0,
        segments: vec![Segment { length, layers: vec![bottom, layer(y2, t2)] }],
    };
    let mut scene = scene();
    scene.electric_field = 5e7;
    let solution = solve(&beam, &scene, &config(Method::FemP1, 8)).unwrap();
    // Timoshenko (1925): κ = 6 Δε (1+m)² / (h [3(1+m)² + (1+mn)(m² + 1/(mn))]), m = t1/t2, n = Y1/Y2.
    let (m, n, h) = (t1 / t2, y1 / y2, t1 + t2);
    let kappa = 6.0 * strain * (1.0 + m).powi(2)
        / (h * (3.0 * (1.0 + m).powi(2) + (1.0 + m * n) * (m * m + 1.0 / (m * n))));
    let section = beam.segments[0].section(beam.width);
    assert!((section.eigen_curvature(5e7) - kappa).abs() < 1e-12 * kappa);
    let tip = solution.tip();
    assert!(solution.diagnostics.closed_form);
    assert!((tip.angle_deg.to_radians() - kappa * length).abs() < 1e-12);
    assert!((tip.z - (1.0 - (kappa * length).cos()) / kappa).abs() < 1e-15);
}

/// Tip of the unit cantilever under a downward tip load `alpha` = PL²/EI.
fn tip_load_tip(alpha: f64, method: Method, elements: usize) -> (f64, f64) {
    let beam = uniform_beam(1.0, 1.0);
    let mut scene = scene();
    scene.tip_force = [0.0, -alpha];
    let solution = solve(&beam, &staged(scene, 10), &config(method, elements)).unwrap();
    assert!(solution.diagnostics.stable);
    let tip = solution.tip();
    (tip.x, tip.z)
}

#[test]
fn reference_elastica_reproduces_bisshopp_drucker() {
    for (alpha, v, h) in [(1.0, 0.30172, 0.05643), (10.0, 0.81061, 0.55500)] {
        let (x, z, _) = elastica_tip(alpha);
        assert!((-z - v).abs() < 5e-6, "v/L {} vs {v}", -z);
        assert!((1.0 - x - h).abs() < 5e-6, "h/L {} vs {h}", 1.0 - x);
    }
}

#[test]
fn tip_load_elastica_to_1e_minus_6() {
    for alpha in [1.0, 10.0] {
        let (x_ref, z_ref, _) = elastica_tip(alpha);
        for (method, elements) in [(Method::FemP2, 16), (Method::FemP3, 8)] {
            let (x, z) = tip_load_tip(alpha, method, elements);
            let error = ((x - x_ref).powi(2) + (z - z_ref).powi(2)).sqrt();
            assert!(error < 1e-6, "{method:?} α={alpha}: tip error {error:e}");
        }
        let (x, z) = tip_load_tip(alpha, Method::FemP1, 500);
        let error = ((x - x_ref).powi(2) + (z - z_ref).powi(2)).sqrt();
        assert!(error < 1e-6, "fem-p1 α={alpha}: tip error {error:e}");
    }
}

#[test]
fn axially_magnetised_cantilever_in_a_perpendicular_field_is_the_elastica() {
    // q_m = A B_r H sin(φ_H − θ) with φ_H = −90°: m' = A B_r H cos θ, as for a downward tip
    // load P = A B_r H. Choose A B_r H L²/EI = 10.
    let (ei, remanence) = (1.0, 0.5);
    let beam = magnetised_beam(1.0, ei, remanence, 0.0);
    let area = beam.width * beam.segments[0].layers[0].thickness;
    let mut scene = scene();
    scene.magnetic_field =
        MagneticField { strength: 10.0 * ei / (area * remanence), angle: -90f64.to_radians() };
    let solution = solve(&beam, &scene, &config(Method::FemP3, 8)).unwrap();
    let (x_ref, z_ref, phi) = elastica_tip(10.0);
    let tip = solution.tip();
    assert!(((tip.x - x_ref).powi(2) + (tip.z - z_ref).powi(2)).sqrt() < 1e-6);
    assert!((tip.angle_deg.to_radians() - phi).abs() < 1e-6);
}

#[test]
fn measured_convergence_order_of_each_discretisation() {
    let (x_ref, z_ref, _) = elastica_tip(10.0);
    for (method, coarse, expected) in
        [(Method::FemP1, 8, 2.0), (Method::FemP2, 4, 4.0), (Method::FemP3, 6, 6.0)]
    {
        let errors: Vec<f64> = [coarse, 2 * coarse, 4 * coarse]
            .iter()
            .map(|&n| {
                let (x, z) = tip_load_tip(10.0, method, n);
                ((x - x_ref).powi(2) + (z - z_ref).powi(2)).sqrt()
            })
            .collect();
        for pair in errors.windows(2) {
            let order = (pair[0] / pair[1]).log2();
            assert!(
                (order - expected).abs() < 0.5,
                "{method:?}: errors {errors:?}, measured order {order:.2}, expected {expected}"
            );
        }
    }
}

/// Tip (x, z) and the three objectives of `document` solved with `solver`.
fn tip_and_objectives(document: &serde_json::Value, solver: serde_json::Value) -> [f64; 5] {
    let mut document = document.clone();
    document["solver"] = solver;
    let result = beamopt::model::simulate::simulate_json(&document).unwrap();
    let result = serde_json::to_value(&result).unwrap();
    let number = |pointer: &str| result.pointer(pointer).and_then(|v| v.as_f64()).unwrap();
    ["/tip/x", "/tip/z", "/objectives/shape", "/objectives/cost", "/objectives/work"].map(number)
}

/// The final refinements solve the final state, and the preloaded one the work is measured
/// from, on the mesh halved twice: on the ramp (a 10 mN preload) the coarse path's tip and
/// objectives come within what the halved mesh resolves, the work included.
#[test]
fn final_refinements_resolve_the_final_and_the_preloaded_state() {
    let document = example_document("ramp-design.json");
    let reference = tip_and_objectives(
        &document,
        serde_json::json!({"method": "fem-p3", "elements": 512, "tolerance": 1e-12,
                           "refine_tolerance": 0}),
    );
    let length = 0.03;
    let errors = |solver| {
        let got = tip_and_objectives(&document, solver);
        let tip = (got[0] - reference[0]).hypot(got[1] - reference[1]) / length;
        let relative = |k: usize| (got[k] - reference[k]).abs() / reference[k].abs();
        [tip, relative(2), relative(4)]
    };
    let path_only = errors(serde_json::json!({"elements": 8, "final_refinements": 0}));
    let refined = errors(serde_json::json!({"elements": 8, "final_refinements": 2}));
    assert!(path_only.iter().all(|&e| e > 1e-5), "{path_only:?}");
    assert!(refined.iter().all(|&e| e < 3e-7), "{refined:?}");
}
