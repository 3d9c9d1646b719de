//! Sensitivities of a simulation (`output.sensitivities`) against central finite differences
//! through the whole path, at the `accurate` preset: the case study, the ramp design, the
//! elastica (with a polyline target) and the elastica under its own weight, for every kind of
//! pointer the solver differentiates. Plus the errors of pointers it does not.

use beamopt::model::{simulate_json, Error};
use serde_json::{json, Value};

fn example(name: &str) -> Value {
    let path = format!("{}/examples/{name}", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(path).expect("example exists")).expect("JSON")
}

fn accurate(mut doc: Value) -> Value {
    doc["solver"] = json!({"preset": "accurate"});
    doc
}

/// A 30 mm cantilever (two segments, one material) bent by a downward tip load of
/// `α = F L² / EI = 2`, then a tip couple lifting it (so the load does work), with a polyline
/// shape target and the work objective.
fn elastica() -> Value {
    let (width, thickness, modulus, length) = (0.01, 2e-4, 2e8, 0.03);
    let ei = modulus * width * thickness * thickness * thickness / 12.0;
    let force = 2.0 * ei / (length * length);
    json!({
        "beam": {
            "width": width,
            "materials": {"sheet": {"youngs_modulus": modulus, "density": 1200.0}},
            "segments": [
                {"length": 0.012, "layers": [{"material": "sheet", "thickness": thickness}]},
                {"length": 0.018, "layers": [{"material": "sheet", "thickness": thickness}]}
            ]
        },
        "scene": {
            "tip_force": [0.0, -force],
            "tip_moment": 0.5 * ei / length,
            "sequence": [{"ramp": ["tip_force"], "steps": 8}, {"ramp": ["tip_moment"], "steps": 4}]
        },
        "objectives": [
            {"kind": "shape", "target": {"points": [[0.0, 0.0], [0.02, 0.0], [0.02, -0.01]]}},
            {"kind": "work"}
        ]
    })
}

/// The elastica under its own weight as well (gravity ramped with the tip load).
fn heavy_elastica() -> Value {
    let mut doc = elastica();
    doc["scene"]["gravity"] = json!([0.0, -9.81]);
    doc["scene"]["sequence"][0]["ramp"] = json!(["tip_force", "gravity"]);
    doc["beam"]["materials"]["sheet"]["density"] = json!(8000.0);
    doc
}

/// The outputs a result carries, by name.
fn outputs(result: &Value) -> Vec<(String, f64)> {
    let mut out = vec![
        ("tip_x".to_string(), result["tip"]["x"].as_f64().unwrap()),
        ("tip_z".to_string(), result["tip"]["z"].as_f64().unwrap()),
        ("tip_angle_deg".to_string(), result["tip"]["angle_deg"].as_f64().unwrap()),
    ];
    if let Some(objectives) = result["objectives"].as_object() {
        for (name, value) in objectives {
            out.push((name.clone(), value.as_f64().unwrap()));
        }
    }
    out
}

fn simulate(doc: &Value) -> Value {
    serde_json::to_value(simulate_json(doc).expect("simulates")).expect("serialises")
}

/// Central differences of every output through the whole path at steps h, h/2 and h/4,
/// extrapolated for an error a·h + b·h² (error O(h³)). The linear term is real: the shape error's
/// samples s_i = iL/N sit on segment boundaries in the case study (L/8 segments, N = 100), where
/// the curvature jumps, so when L changes a sample crosses a boundary and the second derivative of
/// f_shape jumps at the design itself; plain central differences then converge only like h.
fn finite_differences(doc: &Value, pointer: &str, h: f64) -> Vec<(String, f64)> {
    let value = doc.pointer(pointer).and_then(Value::as_f64).expect("a number");
    let at = |v: f64| {
        let mut d = doc.clone();
        *d.pointer_mut(pointer).unwrap() = json!(v);
        outputs(&simulate(&d))
    };
    let central = |step: f64| {
        let (plus, minus) = (at(value + step), at(value - step));
        plus.iter().zip(&minus).map(|((_, p), (_, m))| (p - m) / (2.0 * step)).collect::<Vec<_>>()
    };
    let names: Vec<String> = at(value).into_iter().map(|(name, _)| name).collect();
    let (d1, d2, d4) = (central(h), central(0.5 * h), central(0.25 * h));
    names
        .into_iter()
        .enumerate()
        .map(|(k, name)| (name, (8.0 * d4[k] - 6.0 * d2[k] + d1[k]) / 3.0))
        .collect()
}

/// Checks every pointer's derivatives against finite differences: relative error ≤ 1e-5, with a
/// floor of 1e-5 · 1e-3 of the output's natural scale per unit of the parameter's (a derivative
/// a thousand times below that scale is compared absolutely).
fn check(name: &str, doc: Value, pointers: &[(&str, f64, f64)]) {
    let mut doc = accurate(doc);
    doc["output"] = json!({"sensitivities": pointers.iter().map(|p| p.0).collect::<Vec<_>>()});
    let result = simulate(&doc);
    let base = outputs(&result);
    let length = 0.03;
    let scale_of = |output: &str| -> f64 {
        match output {
            "tip_x" | "tip_z" => length,
            "tip_angle_deg" => 90.0,
            other => base.iter().find(|(n, _)| n == other).map(|(_, v)| v.abs()).unwrap(),
        }
    };
    let mut doc_fd = doc.clone();
    doc_fd["output"] = json!({});
    let mut worst = 0.0f64;
    for &(pointer, parameter_scale, step) in pointers {
        let analytic = &result["sensitivities"][pointer];
        assert!(analytic.is_object(), "{name}: no sensitivities for {pointer}: {result}");
        let keys = analytic.as_object().unwrap().len();
        assert_eq!(keys, base.len(), "{name} {pointer}: one derivative per output: {analytic}");
        for (output, fd) in finite_differences(&doc_fd, pointer, step) {
            let got = analytic[&output].as_f64().unwrap_or_else(|| panic!("{output} missing"));
            let floor = 1e-3 * scale_of(&output) / parameter_scale;
            let error = (got - fd).abs() / fd.abs().max(floor);
            worst = worst.max(error);
            assert!(
                error <= 1e-5,
                "{name}: d {output} / d {pointer}: exact {got:e}, finite differences {fd:e} \
                 (relative error {error:.2e})"
            );
        }
    }
    eprintln!("{name}: largest relative error {worst:.2e} over {} pointers", pointers.len());
}

/// (pointer, the parameter's natural scale, finite-difference step).
type Pointers = [(&'static str, f64, f64)];

const CASE_STUDY_POINTERS: &Pointers = &[
    ("/beam/segments/1/layers/2/magnetization/remanence", 0.3, 3e-4),
    ("/beam/segments/3/layers/2/magnetization/remanence", 0.3, 3e-4),
    ("/beam/segments/5/layers/2/magnetization/remanence", 0.3, 3e-4),
    ("/beam/segments/7/layers/2/magnetization/remanence", 0.3, 3e-4),
    ("/beam/segments/0/length", 0.00375, 4e-7),
    ("/beam/segments/1/length", 0.00375, 4e-7),
    ("/beam/segments/2/length", 0.00375, 4e-7),
    ("/beam/segments/3/length", 0.00375, 4e-7),
    ("/beam/segments/4/length", 0.00375, 4e-7),
    ("/beam/segments/5/length", 0.00375, 4e-7),
    ("/beam/segments/6/length", 0.00375, 4e-7),
    ("/beam/segments/7/length", 0.00375, 4e-7),
    ("/beam/segments/1/layers/2/thickness", 5.2e-4, 5e-7),
    ("/beam/segments/2/layers/1/thickness", 6.2e-5, 6e-8),
    ("/beam/segments/3/layers/2/magnetization/angle_deg", 90.0, 0.05),
    ("/beam/materials/eap/youngs_modulus", 2e8, 2e5),
    ("/beam/materials/passive/youngs_modulus", 2e7, 2e4),
    ("/beam/materials/mae/youngs_modulus", 3.5e6, 3.5e3),
    ("/beam/width", 0.01, 1e-5),
    ("/scene/magnetic_field/strength", 7e4, 70.0),
    ("/scene/magnetic_field/angle_deg", 90.0, 0.05),
    ("/scene/electric_field", 5e7, 5e4),
    ("/scene/tip_force/0", 0.01, 1e-5),
    ("/scene/tip_force/1", 0.01, 1e-5),
    ("/objectives/1/price_per_kg", 8000.0, 8.0),
];

fn with_price(mut doc: Value) -> Value {
    doc["objectives"][1]["price_per_kg"] = json!(8000.0);
    doc
}

#[test]
fn case_study_sensitivities_match_finite_differences_through_the_path() {
    check("m-shape", with_price(example("m-shape-design.json")), CASE_STUDY_POINTERS);
}

#[test]
fn ramp_sensitivities_match_finite_differences_through_the_path() {
    check("ramp", with_price(example("ramp-design.json")), CASE_STUDY_POINTERS);
}

#[test]
fn elastica_sensitivities_match_finite_differences_through_the_path() {
    let pointers: &Pointers = &[
        ("/beam/segments/0/length", 0.012, 1e-6),
        ("/beam/segments/1/length", 0.018, 1e-6),
        ("/beam/segments/1/layers/0/thickness", 2e-4, 2e-8),
        ("/beam/materials/sheet/youngs_modulus", 2e8, 2e4),
        ("/beam/width", 0.01, 1e-6),
        ("/scene/tip_force/0", 1e-3, 1e-7),
        ("/scene/tip_force/1", 1e-3, 1e-7),
        ("/scene/tip_moment", 1e-5, 1e-9),
    ];
    check("elastica", elastica(), pointers);
}

#[test]
fn elastica_under_gravity_sensitivities_match_finite_differences_through_the_path() {
    let pointers: &Pointers = &[
        ("/beam/segments/0/length", 0.012, 1e-6),
        ("/beam/segments/1/length", 0.018, 1e-6),
        ("/beam/segments/0/layers/0/thickness", 2e-4, 2e-8),
        ("/beam/materials/sheet/density", 8000.0, 0.8),
        ("/scene/gravity/0", 9.81, 1e-3),
        ("/scene/gravity/1", 9.81, 1e-3),
        ("/scene/tip_force/1", 1e-3, 1e-7),
    ];
    check("heavy elastica", heavy_elastica(), pointers);
}

fn input_error(doc: &Value) -> (String, String) {
    match simulate_json(doc) {
        Err(Error::Input(e)) => (e.path, e.message),
        other => panic!("expected an input error, got {other:?}"),
    }
}

#[test]
fn pointers_the_solver_does_not_differentiate_are_input_errors_naming_the_entry() {
    let mut doc = example("m-shape-design.json");
    let cases = [
        ("/beam/segments/42/length", "does not resolve"),
        ("/beam/segments/0/layers", "names an array, not a number"),
        ("/beam/materials/eap/electrostriction/law", "names a string, not a number"),
        ("/solver/elements", "does not resolve"),
        ("/output/points", "does not differentiate /output/points"),
        ("/objectives/0/points", "does not differentiate /objectives/0/points"),
        ("beam/width", "is not a JSON pointer"),
    ];
    for (pointer, fragment) in cases {
        doc["output"] = json!({"points": 100, "sensitivities": ["/beam/width", pointer]});
        let (path, message) = input_error(&doc);
        assert_eq!(path, "output.sensitivities[1]", "{pointer}: {message}");
        assert!(message.contains(fragment), "{pointer}: {message}");
    }
    doc["output"] = json!({"sensitivities": [3]});
    let (path, message) = input_error(&doc);
    assert_eq!(path, "output.sensitivities[0]", "{message}");
    // A zero-length segment has no elements to stretch.
    doc["beam"]["segments"][2]["length"] = json!(0.0);
    doc["beam"]["segments"][3]["length"] = json!(0.0075);
    doc["output"] = json!({"sensitivities": ["/beam/segments/2/length"]});
    let (path, message) = input_error(&doc);
    assert_eq!(path, "output.sensitivities[0]");
    assert!(message.contains("zero"), "{message}");
    // A load no stage ramps cannot change.
    let mut doc = elastica();
    doc["scene"]["gravity"] = json!([0.0, 0.0]);
    doc["output"] = json!({"sensitivities": ["/scene/gravity/1"]});
    let (path, message) = input_error(&doc);
    assert_eq!(path, "output.sensitivities[0]");
    assert!(message.contains("ramps gravity"), "{message}");
}

#[test]
fn results_carry_only_the_objectives_of_the_document_and_the_conditioning() {
    let mut doc = elastica();
    doc["objectives"] = json!([{"kind": "work"}]);
    doc["output"] = json!({"sensitivities": ["/beam/width"]});
    let result = simulate(&doc);
    let derivatives = result["sensitivities"]["/beam/width"].as_object().expect("an object");
    let mut keys: Vec<&str> = derivatives.keys().map(String::as_str).collect();
    keys.sort_unstable();
    assert_eq!(keys, ["tip_angle_deg", "tip_x", "tip_z", "work"]);
    let conditioning = &result["sensitivity_conditioning"];
    assert_eq!(conditioning["stable"], json!(true));
    assert_eq!(conditioning["nearly_singular"], json!(false));
    let ratio = conditioning["stiffness_ratio"].as_f64().unwrap();
    // A tip load can stiffen the beam as well as soften it: the ratio may exceed 1.
    assert!(ratio > 0.1, "{ratio}");
    // No sensitivities asked: no keys.
    doc["output"] = json!({});
    let plain = simulate(&doc);
    assert!(
        plain.get("sensitivities").is_none() && plain.get("sensitivity_conditioning").is_none()
    );
}

#[test]
fn sensitivities_leave_the_shape_and_the_objectives_bit_for_bit() {
    // The shape output and f_shape come from the sensitivities' own samples when the output and
    // the objective sample alike (the case study, the elastica), and are sampled apart otherwise.
    let mut coarse = elastica();
    coarse["objectives"][0]["points"] = json!(40);
    for (name, doc, pointer) in [
        ("case study", example("m-shape-design.json"), "/beam/segments/3/length"),
        ("elastica", elastica(), "/beam/segments/0/length"),
        ("elastica sampled apart", coarse, "/beam/width"),
    ] {
        let plain = simulate(&doc);
        let mut asked = doc.clone();
        asked["output"]["sensitivities"] = json!([pointer]);
        let with = simulate(&asked);
        assert!(with["sensitivities"][pointer].is_object(), "{name}: derivatives");
        for key in ["shape", "objectives", "tip"] {
            assert_eq!(with[key], plain[key], "{name}: {key}");
        }
    }
}

#[test]
fn a_column_close_to_buckling_is_flagged_nearly_singular() {
    // Straight cantilever under a compressive tip load P; it buckles at π²EI / (4L²).
    let mut doc = elastica();
    doc["objectives"] = json!([]);
    doc["scene"]["tip_moment"] = json!(0.0);
    let (width, thickness, modulus, length): (f64, f64, f64, f64) = (0.01, 2e-4, 2e8, 0.03);
    let ei = modulus * width * thickness.powi(3) / 12.0;
    let critical = std::f64::consts::PI.powi(2) * ei / (4.0 * length * length);
    doc["output"] = json!({"sensitivities": ["/scene/tip_force/0"]});
    let ratio_at = |fraction: f64| {
        let mut d = doc.clone();
        d["scene"]["tip_force"] = json!([-fraction * critical, 0.0]);
        let result = simulate(&d);
        let c = result["sensitivity_conditioning"].clone();
        (c["stiffness_ratio"].as_f64().unwrap(), c["nearly_singular"].as_bool().unwrap())
    };
    let (far, far_flag) = ratio_at(0.2);
    let (near, near_flag) = ratio_at(0.998);
    assert!(!far_flag && far > 0.5, "at 0.2 of the critical load: {far}");
    assert!(near_flag && near < 1e-2 && near > 0.0, "at 0.998 of the critical load: {near}");
}

/// A short optimisation of the case study, its front verified and differentiated.
#[test]
fn optimize_verify_and_sensitivities_annotate_every_front_design() {
    use beamopt::design::algorithm::Overrides;
    use beamopt::design::run::{result_document, PreparedRun};
    use beamopt::design::{sensitivities, verify};
    use beamopt::optim::{dominates, optimize, Control};

    let problem_doc = example("m-shape.json");
    let overrides = Overrides { population: Some(12), generations: Some(3), seed: Some(5) };
    let PreparedRun { problem, config } = PreparedRun::from_json(&problem_doc, &overrides).unwrap();
    let run = optimize(&problem, &config, |_| Control::Continue).unwrap();
    let mut document = result_document(&problem, run, 1.0);
    let summary = verify::verify_front(&problem, &mut document);
    assert_eq!(summary.designs, document.front.len());
    assert_eq!(summary.failures, 0);
    let kinds = document.objectives.clone();
    let verified: Vec<Vec<f64>> = document
        .front
        .iter()
        .map(|d| {
            let v = d.verified.as_ref().expect("every design verified");
            assert_eq!(v.preset, "accurate");
            kinds.iter().map(|k| v.objectives[k].as_f64().unwrap()).collect()
        })
        .collect();
    for (design, mine) in document.front.iter().zip(&verified) {
        // The accurate values are close to the ranked (balanced) ones, but not the same numbers.
        let ranked = design.objective_vector(&kinds);
        let shape_change = (mine[0] - ranked[0]).abs() / ranked[0].abs();
        assert!(shape_change < 1e-3, "{shape_change}");
        let dominated = verified.iter().any(|other| dominates(other, mine));
        assert_eq!(design.verified.as_ref().unwrap().dominated, dominated);
    }
    sensitivities::attach(&problem, &mut document);
    let labels: Vec<String> = ["M2", "M4", "M6", "M8"]
        .iter()
        .map(|s| s.to_string())
        .chain((0..8).map(|k| format!("lengths[{k}]")))
        .collect();
    let design = &document.front[0];
    let s = design.sensitivities.as_ref().expect("sensitivities");
    let mut keys: Vec<&String> = s.derivatives.keys().collect();
    keys.sort();
    let mut expected: Vec<&String> = labels.iter().collect();
    expected.sort();
    assert_eq!(keys, expected);
    // The same numbers as the simulation document of that design asks for directly.
    let x = problem.point_from_named(&Value::Object(design.variables.clone()), "front").unwrap();
    let mut doc = problem.document(&x).unwrap();
    doc["output"] = json!({"sensitivities": ["/beam/segments/3/layers/2/magnetization/remanence"]});
    let direct = simulate(&doc);
    assert_eq!(
        s.derivatives["M4"],
        direct["sensitivities"]["/beam/segments/3/layers/2/magnetization/remanence"]
    );
}
