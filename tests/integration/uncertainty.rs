//! Robust design's statistics of one design (documents.md, "Uncertainty"): first order against
//! sampling, a closed-form linear case, determinism across thread counts, the branch census near
//! buckling, and validation of every field of the `uncertainty` block.

use crate::support::common;

use std::f64::consts::PI;

use beamopt::model::uncertainty::{Statistic, UncertaintyResult};
use beamopt::model::{simulate_json, Error};
use serde_json::{json, Value};

fn analyse(document: &Value) -> UncertaintyResult {
    simulate_json(document).expect("simulates").uncertainty.expect("an uncertainty block")
}

fn error_of(document: &Value) -> (String, String) {
    match simulate_json(document) {
        Err(Error::Input(e)) => (e.path, e.message),
        other => panic!("expected an input error, got {other:?}"),
    }
}

/// The standard normal distribution function, by the series of erf (plenty for |z| < 5).
fn normal_cdf(z: f64) -> f64 {
    let x = z / 2f64.sqrt();
    let (mut term, mut sum) = (x, x);
    for n in 1..200 {
        term *= -x * x / n as f64;
        sum += term / (2 * n + 1) as f64;
    }
    0.5 + sum / PI.sqrt()
}

fn standard_error(statistic: &Statistic) -> &beamopt::model::uncertainty::StandardErrors {
    statistic.standard_error.as_ref().expect("sampling gives standard errors")
}

/// An EAP/passive bilayer under the electric field alone: piecewise circular, solved in closed
/// form, with the tip angle κ* L linear in the quadratic law's coefficient.
fn electric_arc(coefficient: f64) -> Value {
    json!({
        "beam": {
            "width": 0.01,
            "materials": {
                "eap": {"youngs_modulus": 2.0e8,
                        "electrostriction": {"law": "quadratic", "coefficient": coefficient}},
                "passive": {"youngs_modulus": 2.0e7}
            },
            "segments": [{"length": 0.02, "layers": [
                {"material": "eap", "thickness": 3.0e-5},
                {"material": "passive", "thickness": 6.2e-5}]}]
        },
        "scene": {"electric_field": 4.0e7}
    })
}

#[test]
fn the_electric_arc_has_the_closed_form_spread() {
    let nominal = simulate_json(&electric_arc(2.0e-18)).expect("solves");
    assert!(nominal.diagnostics.closed_form, "the case is the closed-form arc");
    let angle = nominal.tip.angle_deg;
    assert!(angle.abs() > 5.0, "a visible bend ({angle}°)");
    // The angle is linear in the coefficient: exactly the coefficient's normal, scaled.
    let relative = 0.05;
    let mut document = electric_arc(2.0e-18);
    document["uncertainty"] = json!({
        "inputs": [{"paths": ["/beam/materials/eap/electrostriction/coefficient"],
                    "distribution": "normal", "relative_std": relative}],
        "method": {"sampling": {"samples": 200, "seed": 3}},
        "quantiles": [0.1, 0.5, 0.9]
    });
    let result = analyse(&document);
    let tip = &result.tip["angle_deg"];
    let errors = standard_error(tip);
    let exact_std = relative * angle.abs();
    assert!((tip.mean - angle).abs() < 3.0 * errors.mean, "mean {} vs {angle}", tip.mean);
    assert!((tip.std - exact_std).abs() < 3.0 * errors.std, "std {} vs {exact_std}", tip.std);
    for (q, z) in [("0.1", -1.281_551_565_5), ("0.5", 0.0), ("0.9", 1.281_551_565_5)] {
        let exact = angle + z * angle.signum() * exact_std;
        let got = tip.quantiles[q];
        assert!((got - exact).abs() < 3.0 * errors.quantiles[q], "q{q}: {got} vs {exact}");
    }
    assert_eq!(result.branch_change_probability, Some(0.0));
    assert_eq!(result.failed, Some(0));

    // First order in the field: θ ∝ E², so std = 2 θ σ_E/E exactly at first order.
    let mut document = electric_arc(2.0e-18);
    document["uncertainty"] = json!({
        "inputs": [{"paths": ["/scene/electric_field"], "distribution": "normal",
                    "relative_std": 0.01}]
    });
    let result = analyse(&document);
    let tip = &result.tip["angle_deg"];
    assert_eq!(tip.mean, angle);
    assert!((tip.std / (2.0 * 0.01 * angle.abs()) - 1.0).abs() < 1e-6, "std {}", tip.std);
    assert!(tip.standard_error.is_none(), "first order has no sampling error");
    assert_eq!(result.branch_change_probability, None);
    assert_eq!(result.contributions["tip.angle_deg"]["/scene/electric_field"], 1.0);
}

fn m_shape_with(uncertainty: Value) -> Value {
    let mut document = common::example_document("m-shape-design.json");
    document["uncertainty"] = uncertainty;
    document
}

fn small_scatter(method: Value) -> Value {
    json!({
        "inputs": [
            {"paths": ["/beam/materials/eap/youngs_modulus"], "distribution": "normal",
             "relative_std": 0.01},
            {"name": "passive", "paths": ["/beam/materials/passive/youngs_modulus"],
             "distribution": "lognormal", "relative_std": 0.01},
            {"paths": ["/beam/segments/1/layers/2/magnetization/remanence"],
             "distribution": "uniform", "relative_half_width": 0.015}
        ],
        "method": method
    })
}

#[test]
fn first_order_agrees_with_sampling_at_small_scatter() {
    let first = analyse(&m_shape_with(small_scatter(json!("first_order"))));
    let sampled = analyse(&m_shape_with(small_scatter(json!({"sampling": {"samples": 96}}))));
    assert_eq!(sampled.failed, Some(0));
    assert_eq!(sampled.branch_change_probability, Some(0.0), "small scatter keeps the branch");
    let pairs = first.tip.iter().chain(&first.objectives).map(|(name, f)| {
        let s = sampled.tip.get(name).or_else(|| sampled.objectives.get(name)).expect("both");
        (name, f, s)
    });
    let mut compared = 0;
    for (name, f, s) in pairs {
        let errors = standard_error(s);
        assert!(f.std > 0.0 || name == "cost", "{name} spreads");
        assert!((f.mean - s.mean).abs() <= 3.0 * errors.mean + 1e-12, "{name} mean");
        assert!(
            (f.std - s.std).abs() <= 3.0 * errors.std + 1e-12,
            "{name}: {} vs {}",
            f.std,
            s.std
        );
        compared += 1;
    }
    assert_eq!(compared, 6, "the tip's three and the three objectives");
    // Sampling reports first order beside it, the same numbers.
    let beside = sampled.first_order.as_ref().expect("first order beside sampling");
    assert_eq!(beside.tip, first.tip);
    // The contributions are shares: each output's sum to 1.
    for (output, shares) in &first.contributions {
        let total: f64 = shares.values().sum();
        assert!((total - 1.0).abs() < 1e-12, "{output}: {total}");
        assert!(shares.contains_key("passive"), "named inputs keep their name");
    }
    assert_eq!(
        first.contributions["cost"]["/beam/segments/1/layers/2/magnetization/remanence"],
        1.0
    );
}

#[test]
fn sampling_is_the_same_whatever_the_number_of_threads() {
    for sequence in ["latin_hypercube", "sobol"] {
        let document = m_shape_with(small_scatter(
            json!({"sampling": {"samples": 24, "seed": 9, "sequence": sequence}}),
        ));
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
            pool.install(|| serde_json::to_value(analyse(&document)).expect("JSON"))
        };
        let one = run(1);
        assert_eq!(one["method"]["sampling"]["sequence"], json!(sequence), "echoed");
        assert_eq!(one, run(3), "{sequence}");
        assert_eq!(one, run(2), "{sequence}");
        let mut other_seed = document.clone();
        other_seed["uncertainty"]["method"]["sampling"]["seed"] = json!(10);
        assert_ne!(serde_json::to_value(analyse(&other_seed)).expect("JSON"), one, "{sequence}");
    }
}

#[test]
fn sobol_estimates_the_linear_mean_at_least_as_well_as_the_latin_hypercube() {
    // The arc's angle is linear in the coefficient, so its mean is the nominal angle exactly.
    // Over several seeds, the root-mean-square error of each sequence's 64-draw mean: both must
    // beat plain Monte Carlo (σ/√N) by far, and Sobol' must not lose to the Latin hypercube.
    let angle = simulate_json(&electric_arc(2.0e-18)).expect("solves").tip.angle_deg;
    let (relative, samples) = (0.05, 64);
    let rms_error = |sequence: &str| {
        let squares: f64 = (1..=8)
            .map(|seed| {
                let mut document = electric_arc(2.0e-18);
                document["uncertainty"] = json!({
                    "inputs": [{"paths": ["/beam/materials/eap/electrostriction/coefficient"],
                                "distribution": "normal", "relative_std": relative}],
                    "method": {"sampling": {"samples": samples, "seed": seed,
                                            "sequence": sequence}}
                });
                (analyse(&document).tip["angle_deg"].mean - angle).powi(2)
            })
            .sum();
        (squares / 8.0).sqrt()
    };
    let monte_carlo = relative * angle.abs() / (samples as f64).sqrt();
    let (sobol, latin) = (rms_error("sobol"), rms_error("latin_hypercube"));
    assert!(sobol > 0.0, "the draws are not the nominal");
    assert!(sobol < 0.25 * monte_carlo, "sobol {sobol} vs Monte Carlo {monte_carlo}");
    assert!(latin < 0.25 * monte_carlo, "latin {latin} vs Monte Carlo {monte_carlo}");
    assert!(sobol <= 1.5 * latin, "sobol {sobol} vs latin hypercube {latin}");
}

/// One MAE layer along the beam in an antiparallel field at `fraction` of the buckling field
/// of the nominal modulus (column: H_cr A B_r = π² EI / 4L²).
fn antiparallel(fraction: f64, modulus: f64) -> Value {
    let (length, thickness, remanence, width): (f64, f64, f64, f64) = (0.02, 5.0e-4, 0.3, 0.01);
    let ei = modulus * width * thickness.powi(3) / 12.0;
    let critical = PI * PI / 4.0 * ei / (length * length * width * thickness * remanence);
    json!({
        "beam": {
            "width": width,
            "materials": {"mae": {"youngs_modulus": modulus}},
            "segments": [{"length": length, "layers": [{"material": "mae", "thickness": thickness,
                "magnetization": {"remanence": remanence, "angle_deg": 0}}]}]
        },
        "scene": {"magnetic_field": {"strength": fraction * critical, "angle_deg": 180}}
    })
}

#[test]
fn the_branch_census_near_buckling_matches_the_mass_beyond_the_critical_modulus() {
    // The field is 97 % of the nominal modulus' buckling field: a draw whose modulus is below
    // 0.97 of the nominal buckles (a bifurcation the nominal does not take).
    let (fraction, relative_std, samples) = (0.97, 0.05, 256);
    let nominal = simulate_json(&antiparallel(fraction, 2.0e6)).expect("solves");
    assert!(nominal.events.is_empty() && nominal.diagnostics.stable, "{:?}", nominal.events);
    let mut document = antiparallel(fraction, 2.0e6);
    document["uncertainty"] = json!({
        "inputs": [{"paths": ["/beam/materials/mae/youngs_modulus"], "distribution": "normal",
                    "relative_std": relative_std}],
        "method": {"sampling": {"samples": samples, "seed": 5}}
    });
    let result = analyse(&document);
    let expected = normal_cdf((fraction - 1.0) / relative_std);
    let got = result.branch_change_probability.expect("sampling counts branches");
    let error = result.branch_change_standard_error.expect("with its error");
    assert!(expected > 0.2 && expected < 0.4, "a hard case: {expected}");
    assert!((got - expected).abs() < 3.0 * error + 0.02, "census {got} vs mass {expected}");
    // The buckled draws spread the tip far beyond what the straight nominal's slope says.
    let angle = &result.tip["angle_deg"];
    assert!(angle.std > 1.0, "buckled draws bend: {}", angle.std);
    let first_order = result.first_order.as_ref().expect("first order beside");
    assert!(first_order.tip["angle_deg"].std < 1e-6, "first order sees a straight beam");
}

#[test]
fn a_draw_that_fails_counts_as_a_branch_change_and_is_reported() {
    // A modulus scattered by 60 % goes negative in some draws: those are refused, not solved.
    let mut document = electric_arc(2.0e-18);
    document["uncertainty"] = json!({
        "inputs": [{"paths": ["/beam/materials/passive/youngs_modulus"], "distribution": "normal",
                    "relative_std": 0.6}],
        "method": {"sampling": {"samples": 64, "seed": 2}}
    });
    let result = analyse(&document);
    let failed = result.failed.expect("sampling counts failures");
    assert!(failed > 0 && failed < 64, "{failed}");
    assert_eq!(result.branch_change_probability, Some(failed as f64 / 64.0));
    assert!(result.failures.iter().any(|f| f.contains("youngs_modulus")), "{:?}", result.failures);
}

#[test]
fn every_field_of_the_block_is_validated_by_name() {
    let input = json!({"paths": ["/beam/materials/eap/youngs_modulus"], "distribution": "normal",
                       "relative_std": 0.05});
    let with = |uncertainty: Value| {
        let mut document = electric_arc(2.0e-18);
        document["uncertainty"] = uncertainty;
        error_of(&document)
    };
    let with_input = |changes: Value| {
        let mut entry = input.clone();
        for (k, v) in changes.as_object().expect("object") {
            if v.is_null() {
                entry.as_object_mut().expect("object").remove(k);
            } else {
                entry[k] = v.clone();
            }
        }
        with(json!({"inputs": [entry]}))
    };
    let cases: Vec<((String, String), &str, &str)> = vec![
        (with(json!({"inputs": []})), "uncertainty.inputs", "at least one"),
        (
            with(json!({"inputs": [input], "extra": 1})),
            "uncertainty.extra",
            "unknown field `extra`",
        ),
        (with_input(json!({"paths": []})), "uncertainty.inputs[0].paths", "at least one"),
        (with_input(json!({"paths": ["beam"]})), "uncertainty.inputs[0].paths[0]", "JSON pointer"),
        (
            with_input(json!({"paths": ["/beam/segments"]})),
            "uncertainty.inputs[0].paths[0]",
            "an array, not a number",
        ),
        (
            with_input(json!({"paths": ["/beam/nothing"]})),
            "uncertainty.inputs[0].paths[0]",
            "does not resolve",
        ),
        (
            with_input(json!({"paths": ["/scene/electric_field", "/scene/electric_field"]})),
            "uncertainty.inputs[0].paths[1]",
            "twice",
        ),
        (
            with_input(json!({"distribution": "cauchy"})),
            "uncertainty.inputs[0].distribution",
            "unknown variant",
        ),
        (
            with_input(json!({"relative_std": -0.1})),
            "uncertainty.inputs[0].relative_std",
            "positive",
        ),
        (with_input(json!({"std": 1.0e6})), "uncertainty.inputs[0].relative_std", "not both"),
        (
            with_input(json!({"relative_std": null})),
            "uncertainty.inputs[0].relative_std",
            "give std or relative_std",
        ),
        (with_input(json!({"truncation": 0})), "uncertainty.inputs[0].truncation", "positive"),
        (
            with_input(json!({"half_width": 1.0})),
            "uncertainty.inputs[0].half_width",
            "does not apply to a normal",
        ),
        (
            with_input(json!({"distribution": "uniform"})),
            "uncertainty.inputs[0].relative_std",
            "does not apply to a uniform",
        ),
        (
            with_input(json!({"distribution": "uniform", "relative_std": null})),
            "uncertainty.inputs[0].relative_half_width",
            "give half_width or relative_half_width",
        ),
        (
            with_input(json!({"distribution": "uniform", "relative_std": null, "half_width": "1"})),
            "uncertainty.inputs[0].half_width",
            "invalid type",
        ),
        (
            with_input(json!({"distribution": "lognormal", "relative_std": null, "std": 1.0})),
            "uncertainty.inputs[0].std",
            "give relative_std",
        ),
        (
            with_input(json!({"distribution": "lognormal", "paths": ["/scene/electric_field"],
                           "relative_std": 0.1, "truncation": 2})),
            "uncertainty.inputs[0].truncation",
            "does not apply to a lognormal",
        ),
        (with_input(json!({"name": ""})), "uncertainty.inputs[0].name", "empty"),
        (
            with_input(json!({"paths": ["/uncertainty/quantiles/0"]})),
            "uncertainty.inputs[0].paths[0]",
            "inside the uncertainty block",
        ),
        (
            with(json!({"inputs": [input, input]})),
            "uncertainty.inputs[1].paths[0]",
            "already uncertain in uncertainty.inputs[0]",
        ),
        (
            with(json!({"inputs": [input, {"name": "/beam/materials/eap/youngs_modulus",
                     "paths": ["/scene/electric_field"], "distribution": "normal", "std": 1.0}]})),
            "uncertainty.inputs[1].name",
            "already names",
        ),
        (
            with(json!({"inputs": [input], "method": "second_order"})),
            "uncertainty.method",
            "unknown method",
        ),
        (
            with(json!({"inputs": [input], "method": {"sampling": {"samples": 1}}})),
            "uncertainty.method.sampling.samples",
            "at least 2",
        ),
        (
            with(json!({"inputs": [input], "method": {"sampling": {"samples": 100000}}})),
            "uncertainty.method.sampling.samples",
            "at most 4096",
        ),
        (
            with(json!({"inputs": [input], "method": {"sampling": {"samples": 8, "seeds": 1}}})),
            "uncertainty.method.sampling.seeds",
            "unknown field `seeds`",
        ),
        (
            with(json!({"inputs": [input],
                        "method": {"sampling": {"samples": 8, "sequence": "halton"}}})),
            "uncertainty.method.sampling.sequence",
            "unknown variant `halton`",
        ),
        (
            with(json!({"inputs": [input], "method": {"sampling": {"samples": 8}, "x": 1}})),
            "uncertainty.method",
            "one method only",
        ),
        (
            with(json!({"inputs": [input], "quantiles": [0.5, 1.0]})),
            "uncertainty.quantiles[1]",
            "strictly between 0 and 1",
        ),
        (
            with(json!({"inputs": [input], "quantiles": [0.5, 0.5]})),
            "uncertainty.quantiles[1]",
            "twice",
        ),
    ];
    let wrong: Vec<String> = cases
        .into_iter()
        .filter(|((path, message), want_path, want_message)| {
            path != want_path || !message.contains(want_message)
        })
        .map(|((path, message), want_path, want_message)| {
            format!("{path}: {message:?}, wanted {want_path}: …{want_message:?}…")
        })
        .collect();
    assert!(wrong.is_empty(), "{wrong:#?}");
    // Lognormal needs a positive nominal.
    let mut document = electric_arc(2.0e-18);
    document["scene"]["tip_moment"] = json!(-1.0e-6);
    document["uncertainty"] = json!({"inputs": [{"paths": ["/scene/tip_moment"],
        "distribution": "lognormal", "relative_std": 0.1}]});
    let (path, message) = error_of(&document);
    assert_eq!(path, "uncertainty.inputs[0].paths[0]");
    assert!(message.contains("must be positive"), "{message}");
    // First order needs sensitivities: an input the solver does not differentiate is refused
    // with its path and the way out.
    let mut document = electric_arc(2.0e-18);
    document["uncertainty"] = json!({"inputs": [{"paths":
        ["/beam/materials/eap/electrostriction/coefficient"], "distribution": "normal",
        "relative_std": 0.1}]});
    let (path, message) = error_of(&document);
    assert_eq!(path, "uncertainty.inputs[0].paths[0]");
    assert!(message.contains("sampling"), "{message}");
}

#[test]
fn the_cli_prints_the_uncertainty_block() {
    let document = m_shape_with(small_scatter(json!("first_order")));
    let output = common::run_beamopt(&["simulate", "--compact", "-"], &document.to_string());
    assert!(output.status.success(), "{}", common::stderr_of(&output));
    let result: Value = serde_json::from_slice(&output.stdout).expect("JSON");
    let block = &result["uncertainty"];
    assert_eq!(block["method"], json!("first_order"));
    for component in ["x", "z", "angle_deg"] {
        assert!(block["tip"][component]["std"].as_f64().is_some_and(|s| s > 0.0), "{component}");
        assert!(block["tip"][component]["quantiles"]["0.05"].is_number(), "{component}");
    }
    assert!(block["objectives"]["shape"]["mean"].is_number());
    assert!(block["branch_change_probability"].is_null());
}

/// The paper's M-shape problem with `statistic` on f_shape and `uncertainty` in its base.
fn robust_problem(statistic: Value, method: Value) -> Value {
    let mut problem = common::example_document("m-shape.json");
    problem["base"]["uncertainty"] = json!({
        "inputs": [
            {"paths": ["/beam/materials/eap/youngs_modulus"], "distribution": "lognormal",
             "relative_std": 0.05},
            {"paths": ["/beam/segments/1/layers/2/magnetization/remanence",
                       "/beam/segments/3/layers/2/magnetization/remanence"],
             "distribution": "uniform", "relative_half_width": 0.05}
        ],
        "method": method
    });
    problem["objectives"][0]["statistic"] = statistic;
    problem
}

fn centre(problem: &beamopt::design::DesignProblem) -> Vec<f64> {
    let named = json!({"M2": 0.45, "M4": 0.45, "M6": 0.45, "M8": 0.45,
                       "lengths": [1, 1, 1, 1, 1, 1, 1, 1]});
    problem.point_from_named(&named, "test").expect("a design")
}

#[test]
fn a_robust_objective_is_the_statistic_of_the_designs_analysis() {
    use beamopt::design::DesignProblem;
    use beamopt::optim::Problem;
    let document = robust_problem(json!({"mean_plus_std": 2}), json!("first_order"));
    let problem = DesignProblem::from_json(&document).expect("valid");
    let x = centre(&problem);
    let robust = problem.evaluate(&x).expect("evaluates");
    let analysis = analyse(&problem.document(&x).expect("document"));
    let shape = &analysis.objectives["shape"];
    assert!(shape.std > 0.0);
    assert_eq!(robust.objectives[0], shape.mean + 2.0 * shape.std);
    // The other objectives stay nominal, as without a statistic.
    let mut nominal_document = document.clone();
    nominal_document["objectives"][0].as_object_mut().expect("object").remove("statistic");
    let nominal = DesignProblem::from_json(&nominal_document).expect("valid").evaluate(&x);
    let nominal = nominal.expect("evaluates");
    assert_eq!(robust.objectives[1..], nominal.objectives[1..]);
    assert_eq!(nominal.objectives[0], shape.mean, "first order's mean is the nominal");
}

#[test]
fn sampled_robust_evaluations_share_their_draws_and_bound_branch_changes() {
    use beamopt::design::DesignProblem;
    use beamopt::optim::Problem;
    let mut document =
        robust_problem(json!({"quantile": 0.9}), json!({"sampling": {"samples": 12, "seed": 4}}));
    document["base"]["uncertainty"]["quantiles"] = json!([0.9]);
    document["constraints"] = json!([{"quantity": "branch_change_probability", "max": 0.01}]);
    let problem = DesignProblem::from_json(&document).expect("valid");
    let x = centre(&problem);
    let first = problem.evaluate(&x).expect("evaluates");
    assert_eq!(first, problem.evaluate(&x).expect("evaluates"), "deterministic");
    let analysis = analyse(&problem.document(&x).expect("document"));
    assert_eq!(first.objectives[0], analysis.objectives["shape"].quantiles["0.9"]);
    let probability = analysis.branch_change_probability.expect("sampled");
    assert_eq!(first.constraints, vec![probability - 0.01]);
    // Common random numbers: the problem's draws are the document's, from its seed, for
    // every design; the same design analysed alone gives the same numbers.
    let mut other = x.clone();
    other[0] = 0.3;
    let other_analysis = analyse(&problem.document(&other).expect("document"));
    let other_value = problem.evaluate(&other).expect("evaluates").objectives[0];
    assert_eq!(other_value, other_analysis.objectives["shape"].quantiles["0.9"]);
    assert_ne!(other_value, first.objectives[0], "another design, another value");
}

#[test]
fn robust_objectives_and_constraints_are_validated_by_name() {
    use beamopt::design::DesignProblem;
    let error =
        |document: &Value| DesignProblem::from_json(document).expect_err("refused").to_string();
    let mut document = common::example_document("m-shape.json");
    document["objectives"][0]["statistic"] = json!("mean");
    let err = error(&document);
    assert!(
        err.starts_with("objectives[0].statistic: a statistic needs base.uncertainty"),
        "{err}"
    );
    let document = robust_problem(json!({"quantile": 0}), json!("first_order"));
    assert!(error(&document).starts_with("objectives[0].statistic.quantile: "));
    let document = robust_problem(json!("median"), json!("first_order"));
    assert!(error(&document).starts_with("objectives[0].statistic: expected "));
    let mut document = robust_problem(json!("mean"), json!("first_order"));
    document["constraints"] = json!([{"quantity": "branch_change_probability", "max": 0.01}]);
    let err = error(&document);
    assert!(err.starts_with("constraints[0].quantity: branch_change_probability needs"), "{err}");
    document["constraints"] = json!([{"quantity": "branch_change_probability", "max": 2}]);
    assert!(error(&document).starts_with("constraints[0].max: a probability lies in [0, 1]"));
    let mut document = robust_problem(json!("mean"), json!("first_order"));
    document["base"]["uncertainty"]["inputs"][0]["relative_std"] = json!(-1);
    let err = error(&document);
    assert!(err.starts_with("base.uncertainty.inputs[0].relative_std: "), "{err}");
}

#[tokio::test(flavor = "multi_thread")]
async fn the_services_time_limit_bounds_the_whole_sampling() {
    use crate::support::server::{self, Server};
    // Each draw solves within the limit; 4,096 of them do not. One simulation at a time, so the
    // place coming back shows that the draws stopped with the answer.
    let limit_ms = 400;
    let dir = common::temp_dir("uncertainty-time-limit");
    let service = Server::in_process(&dir, |config| {
        config.limits.simulation_time = std::time::Duration::from_millis(limit_ms);
        config.limits.simulations_per_tenant = 1;
        config.limits.simulations_total = 1;
    });
    let url = service.url("/v1/simulations");
    let long =
        m_shape_with(small_scatter(json!({"sampling": {"samples": 4096, "sequence": "sobol"}})));
    let (status, problem) = server::post_json(&url, &long).await;
    assert_eq!((status, problem["kind"].as_str()), (422, Some("time_limit")), "{problem}");
    let detail = problem["detail"].as_str().expect("a detail");
    assert!(detail.contains(&format!("{limit_ms} ms")), "names the limit: {detail}");
    assert!(detail.contains("fewer samples"), "says what to do: {detail}");
    // The place comes back once the draws have stopped: a small analysis is then admitted.
    let mut short = electric_arc(2.0e-18);
    short["uncertainty"] = json!({
        "inputs": [{"paths": ["/scene/electric_field"], "distribution": "normal",
                    "relative_std": 0.01}],
        "method": {"sampling": {"samples": 2}}
    });
    let mut answer = server::post_json(&url, &short).await;
    for _ in 0..100 {
        if answer.0 != 429 {
            break;
        }
        tokio::time::sleep(std::time::Duration::from_millis(100)).await;
        answer = server::post_json(&url, &short).await;
    }
    assert_eq!(answer.0, 200, "the stopped analysis gave its place back: {}", answer.1);
    assert_eq!(answer.1["uncertainty"]["method"]["sampling"]["samples"], json!(2));
    service.stop().expect("stops");
}
