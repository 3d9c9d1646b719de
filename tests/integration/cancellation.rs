//! A raised cancellation token stops a solve at the solver's own limit checks (inside Newton,
//! not at the end of the path), and a design problem's evaluation with it.

use crate::support::common;

use std::thread;
use std::time::Duration;

use beamopt::cancel::CancelToken;
use beamopt::design::DesignProblem;
use beamopt::model::document::Simulation;
use beamopt::model::error::SolveErrorKind;
use beamopt::model::simulate;
use beamopt::optim::Problem;
use serde_json::json;

use common::example_document;

/// The case study at a resolution and in steps that take seconds to solve: a cancel 50 ms in
/// lands inside it.
fn slow_case_study() -> Simulation {
    let mut document = example_document("m-shape-design.json");
    document["solver"] = json!({"preset": "accurate", "elements": 10000, "time_limit_ms": 600000});
    document["scene"]["sequence"] = json!([
        {"ramp": ["tip_force"], "steps": 1},
        {"ramp": ["magnetic_field"], "steps": 1000},
        {"ramp": ["electric_field"], "steps": 1000}
    ]);
    Simulation::from_json(&document).expect("a valid document")
}

#[test]
fn a_token_raised_before_the_solve_stops_it_at_the_first_check() {
    let mut simulation = slow_case_study();
    let token = CancelToken::new();
    token.cancel();
    simulation.solver.cancel = token;
    let error = simulate::run(&simulation).expect_err("cancelled");
    assert_eq!(error.kind, SolveErrorKind::Cancelled, "{error}");
    assert_eq!(error.stage, 0, "stopped in the first stage: {error}");
    assert!(error.reason.contains("cancelled"), "{error}");
}

#[test]
fn a_token_raised_during_the_solve_stops_it_inside_the_path() {
    let mut simulation = slow_case_study();
    let token = CancelToken::new();
    simulation.solver.cancel = token.clone();
    let raiser = thread::spawn(move || {
        thread::sleep(Duration::from_millis(50));
        token.cancel();
    });
    let error = simulate::run(&simulation).expect_err("cancelled mid-path");
    raiser.join().unwrap();
    assert_eq!(error.kind, SolveErrorKind::Cancelled, "{error}");
    assert!(error.reason.contains("cancelled"), "{error}");
}

#[test]
fn a_design_problem_passes_its_token_to_the_solver() {
    let problem =
        DesignProblem::from_json(&example_document("m-shape.json")).expect("a valid problem");
    let x: Vec<f64> = problem.initial.first().cloned().unwrap_or_else(|| {
        // The centre of the design space.
        problem
            .variables()
            .iter()
            .flat_map(|v| match v {
                beamopt::optim::Variable::Real { min, max, .. } => vec![0.5 * (min + max)],
                beamopt::optim::Variable::Simplex { size, total, .. } => {
                    vec![total / *size as f64; *size]
                }
            })
            .collect()
    });
    assert!(problem.evaluate(&x).is_ok(), "the design solves without a token");
    let token = CancelToken::new();
    token.cancel();
    let error = problem.evaluate_cancellable(&x, &token).expect_err("cancelled");
    assert!(error.contains("cancelled"), "{error}");
}
