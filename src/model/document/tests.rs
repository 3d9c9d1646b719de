//! Validation of simulation documents: each class of bad input names its field.

use serde_json::{json, Value};

use super::*;
use crate::model::config::Method;
use crate::model::scene::{Input, Stage};

fn example() -> Value {
    serde_json::from_str(include_str!("../../../examples/m-shape-design.json"))
        .expect("the example is valid JSON")
}

/// The example with the value at `pointer` set (its parent object must exist).
fn with(pointer: &str, value: Value) -> Value {
    let mut doc = example();
    let (parent, key) = pointer.rsplit_once('/').expect("a pointer with a key");
    match doc.pointer_mut(parent) {
        Some(Value::Object(map)) => {
            map.insert(key.to_owned(), value);
        }
        Some(Value::Array(list)) => {
            let index: usize = key.parse().expect("an index");
            list[index] = value;
        }
        _ => panic!("no object or array at {parent} in the example"),
    }
    doc
}

/// The example with the key at the end of `pointer` removed.
fn without(pointer: &str) -> Value {
    let mut doc = example();
    let (parent, key) = pointer.rsplit_once('/').expect("a pointer with a key");
    doc.pointer_mut(parent).and_then(Value::as_object_mut).expect("parent object").remove(key);
    doc
}

/// Asserts that `doc` fails validation at `path` with a message containing `fragment`.
fn fails(doc: &Value, path: &str, fragment: &str) {
    match Simulation::from_json(doc) {
        Ok(_) => panic!("expected an error at {path}, the document validated"),
        Err(e) => {
            assert_eq!(e.path, path, "message: {}", e.message);
            assert!(e.message.contains(fragment), "{path}: `{}` lacks `{fragment}`", e.message);
        }
    }
}

#[test]
fn the_example_validates_into_model_units() {
    let sim = Simulation::from_json(&example()).expect("valid");
    assert_eq!(sim.beam.segments.len(), 8);
    assert!((sim.beam.length() - 0.03).abs() < 1e-15);
    let patch = sim.beam.segments[3].layers[2].magnetization.expect("segment 4 has a patch");
    assert!((patch.angle - std::f64::consts::PI).abs() < 1e-15);
    assert_eq!(patch.remanence, 0.3);
    assert!((sim.scene.magnetic_field.angle - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    assert_eq!(sim.scene.sequence, Scene::default_sequence());
    assert_eq!(sim.scene.tip_force, [0.01, 0.0]);
    assert_eq!(sim.solver, SolverConfig::default());
    assert_eq!(sim.objectives.len(), 3);
    assert_eq!(sim.output, OutputSpec { points: 100, every_step: false });
    assert!(sim.beam.segments[0].layers[0].electrostriction.is_some());
    assert!(sim.beam.segments[0].layers[1].electrostriction.is_none());
}

#[test]
fn the_ramp_example_validates() {
    let doc = serde_json::from_str(include_str!("../../../examples/ramp-design.json"))
        .expect("the example is valid JSON");
    let sim = Simulation::from_json(&doc).expect("valid");
    assert_eq!(sim.scene.tip_force, [0.0, -0.01]);
    assert!(matches!(
        sim.objectives.first(),
        Some(Objective::Shape { target: crate::model::objectives::Target::Ramp, points: 100 })
    ));
}

#[test]
fn negative_thickness_names_the_layer() {
    let doc = with("/beam/segments/3/layers/1/thickness", json!(-3e-5));
    let e = Simulation::from_json(&doc).expect_err("negative thickness");
    assert_eq!(e.to_string(), "beam.segments[3].layers[1].thickness: must be > 0 (got -3e-05)");
}

#[test]
fn geometry_rules() {
    fails(&with("/beam/width", json!(0.0)), "beam.width", "must be > 0 (got 0)");
    fails(&with("/beam/segments/2/length", json!(-1e-3)), "beam.segments[2].length", "≥ 0");
    let mut doc = example();
    for i in 0..8 {
        doc["beam"]["segments"][i]["length"] = json!(0.0);
    }
    fails(&doc, "beam.segments", "total length must be > 0 (got 0)");
    fails(&with("/beam/segments", json!([])), "beam.segments", "at least one segment");
    fails(&with("/beam/segments/0/layers", json!([])), "beam.segments[0].layers", "at least one");
    fails(
        &with("/beam/segments/2/length", json!(1e-200)),
        "beam.segments[2].length",
        "must be 0 (an absent segment) or at least 1e-12 of the beam's length",
    );
    // A zero-length segment is allowed.
    let sim = Simulation::from_json(&with("/beam/segments/0/length", json!(0.0))).expect("ok");
    assert!((sim.beam.length() - 0.02625).abs() < 1e-15);
}

#[test]
fn material_rules() {
    let doc = with("/beam/segments/1/layers/2/material", json!("rubber"));
    fails(&doc, "beam.segments[1].layers[2].material", "unknown material `rubber`");
    fails(&doc, "beam.segments[1].layers[2].material", "known: eap, mae, passive");
    let doc = with("/beam/materials/passive/youngs_modulus", json!(-2e7));
    fails(&doc, "beam.materials.passive.youngs_modulus", "must be > 0 (got -2e+07)");
    let doc = with("/beam/materials/mae/density", json!(0.0));
    fails(&doc, "beam.materials.mae.density", "must be > 0");
    let doc = with("/beam/segments/5/layers/2/magnetization/remanence", json!(-0.1));
    fails(&doc, "beam.segments[5].layers[2].magnetization.remanence", "must be ≥ 0 (got -0.1)");
}

#[test]
fn gravity_needs_densities_of_layers_in_use() {
    let doc = with("/scene/gravity", json!([0.0, -9.81]));
    fails(&doc, "beam.materials.eap.density", "required because scene.gravity is non-zero");
    fails(&doc, "beam.materials.eap.density", "beam.segments[0].layers[0]");
    let mut doc = doc;
    for name in ["eap", "passive", "mae"] {
        doc["beam"]["materials"][name]["density"] = json!(1200.0);
    }
    let sim = Simulation::from_json(&doc).expect("densities given");
    assert_eq!(sim.scene.gravity, [0.0, -9.81]);
    // Zero gravity needs no density.
    Simulation::from_json(&with("/scene/gravity", json!([0.0, 0.0]))).expect("no gravity");
}

#[test]
fn electrostriction_rules() {
    let law = "/beam/materials/eap/electrostriction";
    let at = "beam.materials.eap.electrostriction";
    fails(&with(&format!("{law}/strain_sat"), json!(-0.01)), &format!("{at}.strain_sat"), "≥ 0");
    fails(&with(&format!("{law}/field_sat"), json!(0.0)), &format!("{at}.field_sat"), "> 0");
    let doc = with(law, json!({"law": "quadratic", "coefficient": -1e-18}));
    fails(&doc, &format!("{at}.coefficient"), "must be ≥ 0 (got -1e-18)");
    let doc = with(law, json!({"law": "saturating", "strain_sat": 0.01}));
    fails(&doc, &format!("{at}.field_sat"), "missing required field of the `saturating` law");
    let doc = with(law, json!({"law": "quadratic", "coefficient": 1e-18, "field_sat": 1e7}));
    fails(&doc, &format!("{at}.field_sat"), "not a parameter of the `quadratic` law");
    let doc = with(law, json!({"law": "table", "points": [[0.0, 0.0]]}));
    fails(&doc, &format!("{at}.points"), "at least 2 points (got 1)");
    let doc = with(law, json!({"law": "table", "points": [[1e6, 0.0], [6e7, 0.01]]}));
    fails(&doc, &format!("{at}.points[0]"), "starts at [0, 0] (got [1e+06, 0])");
    let doc = with(law, json!({"law": "table", "points": [[0, 0], [3e7, 1e-3], [3e7, 2e-3]]}));
    fails(&doc, &format!("{at}.points[2][0]"), "strictly increasing (got 3e+07 after 3e+07)");
    let doc = with(law, json!({"law": "table", "points": [[0, 0], [3e7, 2e-3], [6e7, 1e-3]]}));
    fails(&doc, &format!("{at}.points[2][1]"), "non-decreasing (got 0.001 after 0.002)");
    let doc = with(law, json!({"law": "linear"}));
    fails(&doc, &format!("{at}.law"), "unknown variant `linear`");
}

#[test]
fn electric_field_must_lie_inside_tables() {
    let law = "/beam/materials/eap/electrostriction";
    let doc = with(law, json!({"law": "table", "points": [[0, 0], [2e7, 1e-3], [4e7, 4e-3]]}));
    fails(&doc, "scene.electric_field", "5e+07 V/m is outside the strain table of material `eap`");
    fails(&doc, "scene.electric_field", "covers 0 to 4e+07 V/m");
    let mut doc = doc;
    doc["scene"]["electric_field"] = json!(-4e7);
    let sim = Simulation::from_json(&doc).expect("|E| at the table's end is inside");
    let strain = sim.beam.segments[0].layers[0].electrostriction.as_ref().map(|l| l.strain(-4e7));
    assert_eq!(strain, Some(4e-3));
}

#[test]
fn sequence_rules() {
    let stages = |v: Value| with("/scene/sequence", v);
    // The example has no `sequence`: an explicit one needs adding.
    fails(&with_sequence(json!([])), "scene.sequence", "at least one stage");
    let doc = stages(json!([{"ramp": ["tip_force", "magnetc_field"], "steps": 2}]));
    fails(&doc, "scene.sequence[0].ramp[1]", "unknown input `magnetc_field`");
    fails(&doc, "scene.sequence[0].ramp[1]", "known: tip_force, tip_moment, gravity");
    let doc = stages(json!([{"ramp": ["tip_force"], "steps": 0}]));
    fails(&doc, "scene.sequence[0].steps", "must be ≥ 1 (got 0)");
    let doc = stages(json!([
        {"ramp": ["tip_force", "magnetic_field"], "steps": 1},
        {"ramp": ["electric_field", "magnetic_field"], "steps": 15}
    ]));
    fails(
        &doc,
        "scene.sequence[1].ramp[1]",
        "`magnetic_field` is already ramped by scene.sequence[0]",
    );
    let doc = stages(json!([{"ramp": ["tip_force", "magnetic_field"], "steps": 3}]));
    fails(&doc, "scene.sequence", "scene.electric_field is non-zero but no stage ramps it");
    let doc = stages(json!([{"ramp": [], "steps": 3}]));
    fails(&doc, "scene.sequence[0].ramp", "at least one input");
    // A zero input need not be ramped; a valid custom order is kept as written.
    let doc = stages(json!([
        {"ramp": ["electric_field"], "steps": 4},
        {"ramp": ["magnetic_field", "tip_force"], "steps": 7}
    ]));
    let sim = Simulation::from_json(&doc).expect("valid custom sequence");
    assert_eq!(
        sim.scene.sequence,
        vec![
            Stage { ramp: vec![Input::ElectricField], steps: 4 },
            Stage { ramp: vec![Input::MagneticField, Input::TipForce], steps: 7 },
        ]
    );
}

fn with_sequence(v: Value) -> Value {
    let mut doc = example();
    doc["scene"]["sequence"] = v;
    doc
}

#[test]
fn solver_rules() {
    let solver = |v: Value| with("/solver", v);
    fails(
        &solver(json!({"preset": "quick"})),
        "solver.preset",
        "unknown preset `quick` (known: fast, balanced, accurate)",
    );
    fails(&solver(json!({"elements": 0})), "solver.elements", "must be ≥ 1 (got 0)");
    fails(&solver(json!({"tolerance": 0.0})), "solver.tolerance", "must be > 0");
    fails(&solver(json!({"max_step_angle_deg": -5.0})), "solver.max_step_angle_deg", "> 0");
    fails(&solver(json!({"time_limit_ms": 0})), "solver.time_limit_ms", "≥ 1");
    fails(&solver(json!({"method": "fem-p4"})), "solver.method", "unknown variant `fem-p4`");
    let doc = solver(json!({"preset": "fast", "method": "fem-p3", "max_step_angle_deg": 18.0,
                            "max_halvings": 3, "elements": 40}));
    let config = Simulation::from_json(&doc).expect("valid").solver;
    let fast = SolverConfig::preset("fast").expect("preset");
    assert_eq!(config.method, Method::FemP3);
    assert_eq!(config.elements, 40);
    assert_eq!(config.max_halvings, 3);
    assert!((config.max_step_angle - 0.1 * std::f64::consts::PI).abs() < 1e-15);
    assert_eq!(config.tolerance, fast.tolerance);
    let config = Simulation::from_json(&without("/solver")).expect("valid").solver;
    assert_eq!(config, SolverConfig::default());
}

#[test]
fn refine_tolerance_override() {
    let solver = |v: Value| with("/solver", v);
    fails(&solver(json!({"refine_tolerance": -1e-3})), "solver.refine_tolerance", "≥ 0");
    let config = |v: Value| Simulation::from_json(&solver(v)).expect("valid").solver;
    let accurate = SolverConfig::preset("accurate").expect("preset");
    assert_eq!(config(json!({"preset": "accurate"})).refine_tolerance, accurate.refine_tolerance);
    assert_eq!(
        config(json!({"preset": "accurate", "refine_tolerance": 0.0})).refine_tolerance,
        0.0
    );
    assert_eq!(config(json!({"refine_tolerance": 2e-3})).refine_tolerance, 2e-3);
    let check = SolverDocument { refine_tolerance: Some(f64::NAN), ..Default::default() };
    assert_eq!(check.validate().expect_err("NaN").path, "solver.refine_tolerance");
}

#[test]
fn final_refinements_override() {
    let solver = |v: Value| with("/solver", v);
    fails(&solver(json!({"final_refinements": 5})), "solver.final_refinements", "(got 5)");
    fails(&solver(json!({"final_refinements": -1})), "solver.final_refinements", "");
    let config = |v: Value| Simulation::from_json(&solver(v)).expect("valid").solver;
    assert_eq!(config(json!({"final_refinements": 0})).final_refinements, 0);
    assert_eq!(config(json!({"preset": "fast", "final_refinements": 3})).final_refinements, 3);
    let balanced = SolverConfig::preset("balanced").expect("preset");
    assert_eq!(config(json!({})).final_refinements, balanced.final_refinements);
}

#[test]
fn path_tolerance_override() {
    let solver = |v: Value| with("/solver", v);
    fails(&solver(json!({"path_tolerance": 0.0})), "solver.path_tolerance", "must be > 0");
    let config = |v: Value| Simulation::from_json(&solver(v)).expect("valid").solver;
    let balanced = SolverConfig::preset("balanced").expect("preset");
    assert_eq!(config(json!({})).path_tolerance(), balanced.path_tolerance());
    assert_eq!(config(json!({"path_tolerance": 1e-7})).path_tolerance(), 1e-7);
    // The answer's tolerance alone leaves the path's as the preset has it.
    let tighter = config(json!({"tolerance": 1e-9}));
    assert_eq!((tighter.tolerance, tighter.path_tolerance()), (1e-9, balanced.path_tolerance()));
}

#[test]
fn output_rules() {
    fails(&with("/output", json!({"points": 0})), "output.points", "must be ≥ 1 (got 0)");
    let sim = Simulation::from_json(&with("/output", json!({"every_step": true}))).expect("ok");
    assert_eq!(sim.output, OutputSpec { points: 100, every_step: true });
    let pointers = vec![json!("/scene/tip_force/1"); 1001];
    fails(
        &with("/output", json!({"sensitivities": pointers})),
        "output.sensitivities",
        "at most 1000 (got 1001)",
    );
}

#[test]
fn parse_errors_name_the_field() {
    let mut doc = example();
    doc["beam"]["segments"][0]["layers"][0]["thikness"] = json!(3e-5);
    let e = Simulation::from_json(&doc).expect_err("unknown field");
    assert_eq!(e.path, "beam.segments[0].layers[0].thikness", "{e}");
    assert!(e.message.contains("unknown field `thikness`"), "{e}");
    fails(&with("/beam/width", json!("wide")), "beam.width", "invalid type: string \"wide\"");
    let doc = without("/beam/segments/2/layers/1/thickness");
    fails(&doc, "beam.segments[2].layers[1].thickness", "missing required field");
    fails(&without("/beam"), "beam", "missing required field");
    fails(&with("/scene/tip_force", json!([0.01])), "scene.tip_force", "invalid length 1");
    fails(
        &with("/objectives/0/kind", json!("speed")),
        "objectives[0].kind",
        "unknown variant `speed`",
    );
    fails(&json!([1, 2]), "(document)", "must be a JSON object");
}

#[test]
fn non_finite_numbers_are_rejected() {
    // JSON cannot spell them, but documents built in code can.
    let mut doc: SimulationDocument = from_value(&example()).expect("parses");
    doc.beam.segments[1].layers[0].thickness = f64::INFINITY;
    let e = Simulation::from_document(&doc).expect_err("infinite thickness");
    assert_eq!(e.path, "beam.segments[1].layers[0].thickness");
    assert!(e.message.contains("finite"), "{e}");
    let mut doc: SimulationDocument = from_value(&example()).expect("parses");
    doc.scene.as_mut().expect("scene").electric_field = Some(f64::NAN);
    let e = Simulation::from_document(&doc).expect_err("NaN field");
    assert_eq!(e.path, "scene.electric_field");
}

#[test]
fn objective_rules() {
    let objectives = |v: Value| with("/objectives", v);
    let doc = objectives(json!([{"kind": "cost"}, {"kind": "cost", "price_per_kg": 1}]));
    fails(&doc, "objectives[1].kind", "a second `cost` objective (the first is objectives[0])");
    let doc = objectives(json!([{"kind": "cost", "target": "ramp"}]));
    fails(&doc, "objectives[0].target", "belongs to a `shape` objective, not to a `cost` one");
    fails(&objectives(json!([{"kind": "shape"}])), "objectives[0].target", "needs a target");
    let doc = objectives(json!([{"kind": "shape", "target": "w-shape"}]));
    fails(&doc, "objectives[0].target", "unknown target `w-shape` (known: m-shape, ramp");
    let doc = objectives(json!([{"kind": "shape", "target": {"panels": [[0.5, 10], [0.4, 0]]}}]));
    fails(&doc, "objectives[0].target.panels", "fractions must sum to 1 (got 0.9)");
    let doc = objectives(json!([{"kind": "shape", "target": {"panels": [[1.5, 0], [-0.5, 0]]}}]));
    fails(&doc, "objectives[0].target.panels[1][0]", "must be > 0 (got -0.5)");
    let doc = objectives(json!([{"kind": "shape", "target": {"points": [[0, 0], [0.02, 0]]}}]));
    fails(&doc, "objectives[0].target", "the polyline is 0.02 m long but the beam is 0.03 m");
    let doc =
        objectives(json!([{"kind": "shape", "target": {"points": [[0.001, 0], [0.031, 0]]}}]));
    fails(&doc, "objectives[0].target.points[0]", "must start at the clamp [0, 0]");
    let doc = objectives(json!([{"kind": "shape", "target": {"pionts": [[0, 0], [0.03, 0]]}}]));
    fails(&doc, "objectives[0].target", "unknown field `pionts`");
    let doc = objectives(json!([{"kind": "shape", "target": {"panels": [[1.0, "up"]]}}]));
    fails(&doc, "objectives[0].target.panels[0][1]", "invalid type: string \"up\"");
    let doc = objectives(json!([{"kind": "cost", "remanence_full": 0}]));
    fails(&doc, "objectives[0].remanence_full", "must be > 0");
    let doc = objectives(json!([{"kind": "shape", "target": "ramp", "points": 0}]));
    fails(&doc, "objectives[0].points", "must be ≥ 1 (got 0)");
    // Within 1e-3·L the polyline's length is accepted.
    let doc = objectives(json!([{"kind": "shape", "target": {"points": [[0, 0], [0.03002, 0]]}}]));
    Simulation::from_json(&doc).expect("length within tolerance");
}
