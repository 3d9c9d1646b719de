//! Property tests over random designs far wider than the paper's ranges: every result is either a
//! finite, stable equilibrium whose moment balance is checked here independently of the solver
//! (integral form of model.md, evaluated on the returned shape), or a typed error.

use crate::support::common;

use std::f64::consts::PI;

use beamopt::model::beam::{Beam, Layer, Magnetization, Segment};
use beamopt::model::config::{Method, SolverConfig};
use beamopt::model::electrostriction::Electrostriction;
use beamopt::model::scene::{MagneticField, Scene};
use beamopt::model::solve::{solve, Solution};
use std::sync::atomic::{AtomicUsize, Ordering};

use proptest::prelude::*;

#[derive(Debug, Clone)]
struct Design {
    beam: Beam,
    scene: Scene,
}

fn layer_strategy() -> impl Strategy<Value = Layer> {
    (
        -3.0f64..3.0,     // log10 of the modulus ratio to 1 MPa
        10e-6f64..600e-6, // thickness
        prop::option::of((0.0f64..0.6, prop::bool::ANY, -180.0f64..180.0, prop::bool::ANY)),
        prop::option::of(0.0f64..1.0), // electrostriction strength (fraction of 2% at the field)
        1000.0f64..6000.0,
    )
        .prop_map(|(log_ratio, thickness, magnet, eap, density)| Layer {
            material: "random".into(),
            thickness,
            youngs_modulus: 1e6 * 10f64.powf(log_ratio),
            density: Some(density),
            electrostriction: eap
                .map(|f| Electrostriction::Quadratic { coefficient: 0.02 * f / 2.5e15 }),
            magnetization: magnet.map(|(remanence, axial, angle, backwards)| Magnetization {
                remanence,
                angle: if axial {
                    if backwards {
                        PI
                    } else {
                        0.0
                    }
                } else {
                    angle.to_radians()
                },
            }),
        })
}

fn segment_strategy() -> impl Strategy<Value = Segment> {
    (
        prop_oneof![1 => Just(0.0), 4 => 0.5e-3f64..10e-3],
        prop::collection::vec(layer_strategy(), 1..4),
    )
        .prop_map(|(length, layers)| Segment { length, layers })
}

fn design_strategy() -> impl Strategy<Value = Design> {
    (
        prop::collection::vec(segment_strategy(), 1..7),
        0.0f64..2.0e5,
        -180.0f64..180.0,
        0.0f64..5.0e7,
        (-10.0f64..10.0, -180.0f64..180.0),
        prop::bool::ANY,
    )
        .prop_filter("the beam needs some length", |(segments, ..)| {
            segments.iter().map(|s| s.length).sum::<f64>() > 1e-3
        })
        .prop_map(|(segments, h, h_angle, e, (force_ratio, force_angle), gravity)| {
            let beam = Beam { width: 0.01, clamp_angle: 0.0, segments };
            // Tip force scaled by the column's buckling load π² EI_eff / 4L², with the
            // flexibility-weighted stiffness 1/EI_eff = (1/L) ∫ ds / EI (soft hinges dominate).
            let length = beam.length();
            let flexibility: f64 = beam
                .segments
                .iter()
                .map(|s| s.length / s.section(beam.width).bending_stiffness)
                .sum();
            let ei = length / flexibility;
            let magnitude = force_ratio * PI * PI / 4.0 * ei / (length * length);
            let (sin, cos) = force_angle.to_radians().sin_cos();
            let scene = Scene {
                magnetic_field: MagneticField { strength: h, angle: h_angle.to_radians() },
                electric_field: e,
                tip_force: [magnitude * cos, magnitude * sin],
                tip_moment: 0.0,
                gravity: if gravity { [0.0, -9.81] } else { [0.0, 0.0] },
                sequence: Scene::default_sequence(),
            };
            Design { beam, scene }
        })
}

/// Largest mismatch between the bending moment of the returned shape, EI (θ' − K_e), and the
/// moment of the loads outboard of s (model.md, integral form), relative to the moment scale.
fn moment_balance_error(design: &Design, solution: &Solution) -> f64 {
    let Design { beam, scene } = design;
    let sections: Vec<_> = beam.segments.iter().map(|s| s.section(beam.width)).collect();
    // The grid: the solution's nodes (so that it is as fine as the mesh, refined or not) plus
    // three points inside every interval between them, segment by segment, with each segment
    // boundary present once per side. The balance is compared at the inside points only, where
    // the discrete curvature is two-sided.
    let (nodes, _) = solution.nodes();
    let mut grid = Vec::new();
    let mut seg_of = Vec::new();
    let mut compare = Vec::new();
    let mut start = 0.0;
    for (i, seg) in beam.segments.iter().enumerate() {
        if seg.length <= 0.0 {
            continue;
        }
        let end = start + seg.length;
        let inside: Vec<f64> = nodes
            .iter()
            .copied()
            .filter(|&x| x > start + 1e-12 * end && x < end - 1e-12 * end)
            .collect();
        let mut points = vec![start];
        points.extend(inside);
        points.push(end);
        for pair in points.windows(2) {
            for (k, t) in [0.0, 0.25, 0.5, 0.75].into_iter().enumerate() {
                grid.push(pair[0] + t * (pair[1] - pair[0]));
                seg_of.push(i);
                compare.push(k > 0);
            }
        }
        grid.push(end);
        seg_of.push(i);
        compare.push(false);
        start = end;
    }
    let r = solution.positions_at(&grid);
    let theta = solution.angles_at(&grid);
    let h = scene.magnetic_field.strength;
    let phi_h = scene.magnetic_field.angle;
    // Distributed couple q(s) = q_m + (moment of gravity handled through the outboard integral).
    let q: Vec<f64> = (0..grid.len())
        .map(|j| {
            beam.segments[seg_of[j]]
                .layers
                .iter()
                .filter_map(|l| l.magnetization.map(|m| (l.thickness, m)))
                .map(|(t, m)| beam.width * t * m.remanence * h * (phi_h - theta[j] - m.angle).sin())
                .sum()
        })
        .collect();
    let rho_a: Vec<f64> =
        seg_of.iter().map(|&i| sections[i].mass_per_length.unwrap_or(0.0)).collect();
    let g = scene.gravity;
    let f = scene.tip_force;
    let tip = r[r.len() - 1];
    let cross = |a: [f64; 2], b: [f64; 2]| a[0] * b[1] - a[1] * b[0];
    // Cumulative integrals from the tip (trapezoid; zero-width steps at boundaries add nothing):
    // Q(s) = ∫_s^L q, W(s) = ∫_s^L ρA, G(s) = ∫_s^L ρA r.
    let n = grid.len();
    let (mut big_q, mut big_w, mut big_g) = (vec![0.0; n], vec![0.0; n], vec![[0.0; 2]; n]);
    for j in (0..n - 1).rev() {
        let ds = grid[j + 1] - grid[j];
        big_q[j] = big_q[j + 1] + 0.5 * ds * (q[j] + q[j + 1]);
        // ρA is constant on a segment: use the value of the segment the interval lies in.
        let rho = rho_a[j + 1];
        big_w[j] = big_w[j + 1] + ds * rho;
        for c in 0..2 {
            big_g[j][c] = big_g[j + 1][c] + 0.5 * ds * rho * (r[j][c] + r[j + 1][c]);
        }
    }
    let curvature = solution.curvatures_at(&grid);
    let mut worst: f64 = 0.0;
    let mut scale: f64 = 0.0;
    let ei_max = sections.iter().map(|s| s.bending_stiffness).fold(0.0, f64::max);
    for j in 0..n {
        if !compare[j] {
            continue;
        }
        let s = &sections[seg_of[j]];
        let elastic =
            s.bending_stiffness * (curvature[j] - s.eigen_curvature(scene.electric_field));
        let arm = [tip[0] - r[j][0], tip[1] - r[j][1]];
        // ∫ (r(s') − r(s)) × ρA g ds' = (G − W r(s)) × g
        let lever = [big_g[j][0] - big_w[j] * r[j][0], big_g[j][1] - big_w[j] * r[j][1]];
        let loads = scene.tip_moment + big_q[j] + cross(arm, f) + cross(lever, g);
        worst = worst.max((elastic - loads).abs());
        scale = scale.max(loads.abs());
    }
    worst / (scale + ei_max / beam.length() * 1e-3)
}

/// Checks one design; `Ok(true)` when it solved, `Ok(false)` for a well-formed typed error.
fn check(design: &Design) -> Result<bool, TestCaseError> {
    let config = SolverConfig {
        method: Method::FemP3,
        elements: 96,
        refine_tolerance: 1e-4,
        time_limit_ms: 5_000,
        ..SolverConfig::default()
    };
    match solve(&design.beam, &design.scene, &config) {
        Ok(solution) => {
            let tip = solution.tip();
            prop_assert!(tip.x.is_finite() && tip.z.is_finite() && tip.angle_deg.is_finite());
            prop_assert!(solution.diagnostics.stable, "final state not stable");
            prop_assert!(
                solution.diagnostics.max_residual < 1e-6,
                "residual {}",
                solution.diagnostics.max_residual
            );
            let error = moment_balance_error(design, &solution);
            prop_assert!(error < 2e-3, "moment balance off by {error:e} of the moment scale");
            Ok(true)
        }
        Err(error) => {
            prop_assert!((0.0..=1.0).contains(&error.fraction) && !error.reason.is_empty());
            Ok(false)
        }
    }
}

/// Cases run and cases solved by the property test, for its success rate.
static CASES: AtomicUsize = AtomicUsize::new(0);
static SOLVED: AtomicUsize = AtomicUsize::new(0);

/// Smallest share of random designs that must solve: a typed error is an acceptable answer for
/// a hard design, not for most of them. The fixed-seed run solved all of its 96 when this was
/// written; fewer than nine in ten would be a regression of the solver.
const MIN_SUCCESS_RATE: f64 = 0.9;

/// CI runs a fixed seed so that it is reproducible; `BEAMOPT_PROPERTY_SEED=random` (or a number)
/// explores new cases, `BEAMOPT_PROPERTY_CASES` sets how many (6,000 random cases passed when
/// this was written). Failures found either way are kept in `properties.proptest-regressions`.
fn property_config() -> ProptestConfig {
    use proptest::test_runner::RngSeed;
    let seed = match std::env::var("BEAMOPT_PROPERTY_SEED").as_deref() {
        Ok("random") => RngSeed::Random,
        Ok(value) => {
            RngSeed::Fixed(value.parse().expect("BEAMOPT_PROPERTY_SEED: a number or `random`"))
        }
        Err(_) => RngSeed::Fixed(1),
    };
    let cases = std::env::var("BEAMOPT_PROPERTY_CASES")
        .ok()
        .map(|v| v.parse().expect("BEAMOPT_PROPERTY_CASES: a number"))
        .unwrap_or(96);
    ProptestConfig { cases, rng_seed: seed, ..ProptestConfig::default() }
}

proptest! {
    #![proptest_config(property_config())]
    #[test]
    fn random_designs_give_stable_equilibria_or_typed_errors(design in design_strategy()) {
        let solved = check(&design)?;
        let cases = CASES.fetch_add(1, Ordering::SeqCst) + 1;
        let solved = SOLVED.fetch_add(usize::from(solved), Ordering::SeqCst) + usize::from(solved);
        if cases == property_config().cases as usize {
            let rate = solved as f64 / cases as f64;
            prop_assert!(rate >= MIN_SUCCESS_RATE, "only {solved} of {cases} random designs solved");
        }
    }
}

#[test]
fn the_independent_moment_check_catches_a_wrong_answer() {
    // The checker must be able to fail: compare a solution against a scene with another force.
    let beam = common::uniform_beam(0.03, 1e-6);
    let mut scene = common::scene();
    scene.tip_force = [0.0, -5e-3];
    let design = Design { beam: beam.clone(), scene: scene.clone() };
    let solution = solve(&beam, &scene, &SolverConfig::default()).unwrap();
    assert!(moment_balance_error(&design, &solution) < 1e-4);
    let wrong = Design { beam, scene: Scene { tip_force: [0.0, -6e-3], ..scene } };
    assert!(moment_balance_error(&wrong, &solution) > 1e-2);
}
