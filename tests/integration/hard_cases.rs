//! Hard cases stay numerically stable: buckling past a bifurcation, snapping past a limit point,
//! curling through more than 2π, and the case study's stiff contrast.

use crate::support::common;

use std::f64::consts::PI;

use beamopt::model::config::Method;
use beamopt::model::reference::CaseStudy;
use beamopt::model::scene::{Input, MagneticField, Stage};
use beamopt::model::solve::{solve, EventKind};
use common::*;

/// Complete elliptic integral of the first kind K(k), by the arithmetic–geometric mean.
fn elliptic_k(k: f64) -> f64 {
    let (mut a, mut b) = (1.0, (1.0 - k * k).sqrt());
    for _ in 0..30 {
        (a, b) = (0.5 * (a + b), (a * b).sqrt());
    }
    PI / (2.0 * a)
}

#[test]
fn post_buckling_load_for_a_90_degree_tip_angle_is_1_3932() {
    // Cantilever column: P/P_cr = (2 K(sin(α/2)) / π)²; α = 90° gives 1.3932.
    let ratio = (2.0 * elliptic_k((PI / 4.0).sin()) / PI).powi(2);
    assert!((ratio - 1.3932).abs() < 5e-5, "{ratio}");
}

fn column_load_ratio_for_90_degrees() -> f64 {
    (2.0 * elliptic_k((PI / 4.0).sin()) / PI).powi(2)
}

#[test]
fn compressive_tip_force_buckles_onto_the_stable_elastica() {
    let critical = PI * PI / 4.0; // F L² / EI
    let ratio = column_load_ratio_for_90_degrees();
    let beam = uniform_beam(1.0, 1.0);
    let mut scene = scene();
    scene.tip_force = [-ratio * critical, 0.0];
    let solution = solve(&beam, &staged(scene, 15), &config(Method::FemP3, 16)).unwrap();
    let bifurcations: Vec<_> =
        solution.events.iter().filter(|e| e.kind == EventKind::Bifurcation).collect();
    assert_eq!(bifurcations.len(), 1, "{:?}", solution.events);
    // Located by halving to just past the critical load, F/F_cr = 1 at fraction 1/ratio.
    let f = bifurcations[0].fraction;
    assert!(f >= 1.0 / ratio && f - 1.0 / ratio < 1e-3, "fraction {f}");
    // Seen on a mesh twice as fine too; the straight column it left was just past critical:
    // its softest mode's stiffness ratio, 1 − F/F_cr, is slightly negative.
    let event = bifurcations[0];
    assert!(!event.near_critical, "{event:?}");
    let stiffness_ratio = event.stiffness_ratio.expect("a loss of stability has a ratio");
    assert!(stiffness_ratio < 0.0 && stiffness_ratio > -1e-3, "{event:?}");
    assert!(solution.diagnostics.stable);
    assert!((solution.tip().angle_deg.abs() - 90.0).abs() < 1e-3, "{}", solution.tip().angle_deg);
}

#[test]
fn below_the_critical_load_the_column_stays_straight_and_stable() {
    // Below the critical load the straight column is stable and no event is reported.
    let beam = uniform_beam(1.0, 1.0);
    let mut scene = scene();
    scene.tip_force = [-0.9 * PI * PI / 4.0, 0.0];
    let solution = solve(&beam, &staged(scene, 5), &config(Method::FemP2, 16)).unwrap();
    assert!(solution.events.is_empty());
    assert!(solution.tip().z.abs() < 1e-12 && solution.diagnostics.stable);
}

#[test]
fn antiparallel_field_buckles_like_the_column() {
    let ratio = column_load_ratio_for_90_degrees();
    let (ei, remanence) = (1.0, 0.4);
    let beam = magnetised_beam(1.0, ei, remanence, 0.0);
    let area = beam.width * beam.segments[0].layers[0].thickness;
    let mut scene = scene();
    let strength = ratio * PI * PI / 4.0 * ei / (area * remanence);
    scene.magnetic_field = MagneticField { strength, angle: PI };
    let solution = solve(&beam, &scene, &config(Method::FemP3, 16)).unwrap();
    assert!(solution.events.iter().any(|e| e.kind == EventKind::Bifurcation && e.stage == 1));
    assert!((solution.tip().angle_deg.abs() - 90.0).abs() < 1e-3);
}

#[test]
fn buckled_beam_pushed_sideways_snaps_through() {
    // Stage 1: antiparallel field beyond critical buckles the beam to one side. Stage 2: a
    // lateral tip force pushes it back until the buckled branch folds and the beam snaps.
    let beam = magnetised_beam(1.0, 1.0, 0.5, 0.0);
    let area = beam.width * beam.segments[0].layers[0].thickness;
    let mut scene = scene();
    scene.magnetic_field = MagneticField { strength: 4.0 / (area * 0.5), angle: PI };
    let solution_buckled = solve(&beam, &scene, &config(Method::FemP3, 16)).unwrap();
    let side = solution_buckled.tip().z.signum();
    scene.tip_force = [0.0, -side * 3.0];
    scene.sequence = vec![
        Stage { ramp: vec![Input::MagneticField], steps: 15 },
        Stage { ramp: vec![Input::TipForce], steps: 30 },
    ];
    let solution = solve(&beam, &scene, &config(Method::FemP3, 16)).unwrap();
    let snaps: Vec<_> = solution.events.iter().filter(|e| e.kind == EventKind::Snap).collect();
    assert_eq!(snaps.len(), 1, "{:?}", solution.events);
    assert_eq!(snaps[0].stage, 1);
    // The fold at 55.426 % of the push (an independent collocation solver's reference).
    assert!((snaps[0].fraction - 0.55426).abs() < 2e-4, "{:?}", snaps[0]);
    // Checked on a mesh twice as fine; the last stable state before the fold was close to
    // critical.
    assert!(!snaps[0].near_critical, "{:?}", snaps[0]);
    let margin = snaps[0].stiffness_ratio.expect("a limit point has the ratio before it");
    assert!(margin.abs() < 0.1, "{:?}", snaps[0]);
    assert!(solution.diagnostics.stable);
    assert!(solution.tip().z * side < 0.0, "snapped to the other side");
    assert!(solution.diagnostics.max_residual < 1e-8);
}

#[test]
fn electro_active_bilayer_curls_through_more_than_two_pi_without_wrapping() {
    use beamopt::model::beam::{Beam, Segment};
    use beamopt::model::electrostriction::Electrostriction;
    let mut bottom = layer(2e8, 30e-6);
    bottom.electrostriction = Some(Electrostriction::Quadratic { coefficient: 0.01 / 2.5e15 });
    let beam = Beam {
        width: 0.01,
        clamp_angle: 0.0,
        segments: vec![Segment { length: 0.2, layers: vec![bottom, layer(2e7, 62e-6)] }],
    };
    let mut scene = scene();
    scene.electric_field = 5e7;
    // A tiny tip force makes it a Newton problem rather than a closed form; it bends the tip by
    // about F L² / EI ≈ 4e-6 rad, and cubic elements hold the constant curvature exactly.
    scene.tip_force = [0.0, 1e-12];
    let solution = solve(&beam, &scene, &config(Method::FemP3, 64)).unwrap();
    let kappa = beam.segments[0].section(beam.width).eigen_curvature(5e7);
    assert!(kappa * 0.2 > 2.0 * PI);
    let angle = solution.tip().angle_deg.to_radians();
    assert!((angle - kappa * 0.2).abs() < 1e-5 * kappa * 0.2, "{angle} vs {}", kappa * 0.2);
    assert!(solution.diagnostics.stable);
}

#[test]
fn case_study_is_stable_and_converges_under_refinement() {
    let case = CaseStudy::default();
    let (beam, scene) = (case.beam(), case.scene());
    let fine = solve(&beam, &scene, &config(Method::FemP3, 128)).unwrap();
    let coarse = solve(&beam, &scene, &config(Method::FemP3, 16)).unwrap();
    let (a, b) = (fine.tip(), coarse.tip());
    assert!(((a.x - b.x).powi(2) + (a.z - b.z).powi(2)).sqrt() < 1e-6 * 0.03);
    assert!(fine.diagnostics.stable && fine.events.is_empty());
    // The patches turn to about ±77°: the first patch's mid-span angle, 77.9° by finite
    // differences of the accurate preset's shape of examples/m-shape-design.json (same design).
    let angles = fine.angles_at(&[0.0075 * 0.75]);
    assert!((angles[0].to_degrees().abs() - 77.9).abs() < 1.0, "{}", angles[0].to_degrees());
}

/// Found by the property test: a 10 µm, 1 MPa hinge at the root of a stiff beam under a
/// compressive load ten thousand times its buckling load. The hinge folds through 180° inside a
/// boundary layer of ~15 µm; refinement resolves it and every resolution agrees.
#[test]
fn soft_hinge_folding_under_huge_compression_agrees_across_resolutions() {
    use beamopt::model::beam::{Beam, Segment};
    use beamopt::model::config::SolverConfig;
    let layer = |t: f64| common::layer(1e6, t);
    let beam = Beam {
        width: 0.01,
        clamp_angle: 0.0,
        segments: vec![
            Segment { length: 0.0005, layers: vec![layer(1e-5)] },
            Segment {
                length: 0.006_368_137_267_978_16,
                layers: vec![layer(2.533_862_704_333_83e-4)],
            },
        ],
    };
    let mut scene = scene();
    scene.tip_force = [-0.003_693_013_064_224_595_5, 0.0];
    let tip_at = |config: SolverConfig| {
        let solution = solve(&beam, &scene, &config).unwrap();
        assert!(solution.diagnostics.stable);
        assert!(solution.events.iter().any(|e| e.kind == EventKind::Snap));
        solution.tip()
    };
    // Refinement at a moment-jump tolerance of 1e-2 resolves the layer from any start.
    let tips: Vec<_> = [16, 96, 400]
        .into_iter()
        .map(|elements| {
            tip_at(SolverConfig { elements, refine_tolerance: 1e-2, ..SolverConfig::default() })
        })
        .collect();
    for tip in &tips {
        assert!((tip.angle_deg - 180.0).abs() < 1e-6, "{tip:?}");
        assert!((tip.x - tips[0].x).abs() < 1e-9 && (tip.z - tips[0].z).abs() < 1e-9);
    }
    // The default preset (coarser refinement, then the final state on the mesh halved twice)
    // lands within its 1e-6·L of them.
    let default = tip_at(SolverConfig::default());
    let length = 0.0005 + 0.006_368_137_267_978_16;
    let off = (default.x - tips[2].x).hypot(default.z - tips[2].z) / length;
    assert!(off < 1e-6, "{off:e}·L");
}

#[test]
fn a_curl_beyond_double_precision_is_a_typed_error_not_noise() {
    let beam = uniform_beam(0.01, 1e-9);
    let mut scene = scene();
    scene.tip_moment = 1e9;
    let error = solve(&beam, &scene, &config(Method::FemP2, 8)).unwrap_err();
    assert_eq!(error.stage, 0);
    assert!(error.reason.contains("double precision"), "{error}");
}

/// The ramp's preload asks for one increment, but its linearised answer lies about 140 times
/// beyond `max_step_angle`: the failed increment is cut at once by the eight halvings that bring
/// it within reach (not one at a time, solving every level in between only to fail again).
#[test]
fn a_preload_far_beyond_one_increment_is_cut_in_one_rejection() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/ramp-design.json");
    let mut doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    doc["output"]["every_step"] = serde_json::json!(true);
    let result = beamopt::model::simulate::simulate_json(&doc).unwrap();
    let result = serde_json::to_value(&result).unwrap();
    let steps = result["steps"].as_array().unwrap();
    let first = &steps[0];
    assert_eq!(first["stage"], 0);
    assert_eq!(first["fraction"].as_f64().unwrap(), 1.0 / 256.0, "{first}");
    assert!(result["diagnostics"]["subdivisions"].as_u64().unwrap() >= 8);
    // The preload still ends at its full load.
    let last_of_stage = steps.iter().rfind(|s| s["stage"] == 0).unwrap();
    assert_eq!(last_of_stage["fraction"].as_f64().unwrap(), 1.0);
}
