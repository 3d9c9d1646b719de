//! `beamopt sweep` end to end: the real binary on a 2×2 grid cut from the parameter-study
//! example, and the error paths of sweep documents.

use serde_json::{json, Value};

use crate::support::common;
use common::{example_document as example, run, stderr_of as stderr};

/// The parameter study cut to M ∈ {0.1, 0.6} × Υ ∈ {1, 1/3}.
fn small_sweep() -> Value {
    let mut doc = example("parameter-study.json");
    let axes = doc["axes"].as_array().unwrap().clone();
    let mut upsilon = axes[0].clone();
    upsilon["values"] = json!([axes[0]["values"][2], axes[0]["values"][3]]);
    upsilon["labels"] = json!(["1", "1/3"]);
    let mut m = axes[1].clone();
    m["values"] = json!([0.1, 0.6]);
    doc["axes"] = json!([upsilon, m]);
    doc["base"]["solver"] = json!({"preset": "fast"});
    doc
}

#[test]
fn a_two_by_two_sweep_reports_every_design_and_marks_the_front() {
    let out_dir = std::env::temp_dir().join(format!("beamopt-sweep-{}", std::process::id()));
    let output = run(
        &[
            "sweep",
            "-",
            "--json",
            "--svg",
            "--out",
            out_dir.to_str().unwrap(),
            "--color-by",
            "M",
            "--threads",
            "2",
        ],
        &small_sweep(),
    );
    assert!(output.status.success(), "{}", stderr(&output));
    let result: Value = serde_json::from_slice(&output.stdout).unwrap();
    let designs = result["designs"].as_array().unwrap();
    assert_eq!(designs.len(), 4);
    assert_eq!(result["objectives"], json!(["shape", "cost"]));
    assert_eq!(designs[1]["values"]["M"], json!(0.6));
    assert_eq!(designs[1]["label"], json!("upsilon=1 M=0.6"));
    for design in designs {
        let objectives = &design["objectives"];
        assert!(objectives["shape"].as_f64().unwrap() >= 0.0, "{design}");
        assert!(objectives["cost"].as_f64().unwrap() > 0.0, "{design}");
    }
    // Same lengths, more remanence: costlier. So the cheapest design of each length is on the front
    // only if it is not dominated; at least one design is, and the marks agree with dominance.
    let points: Vec<[f64; 2]> = designs
        .iter()
        .map(|d| {
            [d["objectives"]["shape"].as_f64().unwrap(), d["objectives"]["cost"].as_f64().unwrap()]
        })
        .collect();
    assert!(points[1][1] > points[0][1], "M = 0.6 costs more than M = 0.1");
    for (i, d) in designs.iter().enumerate() {
        let dominated =
            points.iter().any(|q| q[0] <= points[i][0] && q[1] <= points[i][1] && q != &points[i]);
        assert_eq!(d["non_dominated"], json!(!dominated), "design {i}");
        // Shapes are kept for the non-dominated designs only (memory bounded by the front).
        match d["shape"].as_array() {
            Some(shape) => assert!(!dominated && shape.len() == 101, "design {i}"),
            None => assert!(dominated, "design {i} lost its shape"),
        }
    }
    let written: Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("result.json")).unwrap())
            .unwrap();
    assert_eq!(written["designs"], result["designs"]);
    let front = std::fs::read_to_string(out_dir.join("front.svg")).unwrap();
    assert!(front.starts_with("<svg") && front.contains(">M=0.6</text>"));
    let shapes = std::fs::read_to_string(out_dir.join("shapes.svg")).unwrap();
    assert_eq!(
        shapes.matches("stroke-dasharray").count(),
        3 + 1,
        "three best designs, each with its target, and the legend's sample of a target"
    );
    assert!(shapes.contains(" mm</text>") && shapes.contains("not to scale"));
    std::fs::remove_dir_all(out_dir).ok();
}

#[test]
fn sweep_errors_name_the_field() {
    let mut doc = small_sweep();
    doc["axes"][0]["values"][1] = json!([0.01, 0.02]);
    let output = run(&["sweep", "-"], &doc);
    assert!(!output.status.success());
    assert!(
        stderr(&output).contains("axes[0].values[1]: has 2 entries for 8 paths"),
        "{}",
        stderr(&output)
    );

    let mut doc = small_sweep();
    doc["axes"][1]["paths"][0] = json!("/beam/segments/1/layers/7/magnetization/remanence");
    let output = run(&["sweep", "-"], &doc);
    assert!(
        stderr(&output).contains(
            "axes[1].paths[0]: /beam/segments/1/layers/7/magnetization/remanence does not resolve to a number in base"
        ),
        "{}",
        stderr(&output)
    );

    let output = run(&["sweep", "-", "--color-by", "Yp"], &small_sweep());
    assert!(
        stderr(&output).contains("--color-by: no axis named \"Yp\" (axes: upsilon, M)"),
        "{}",
        stderr(&output)
    );

    let mut doc = small_sweep();
    doc["base"]["beam"]["segments"][0]["layers"][0]["thickness"] = json!(-1.0);
    let output = run(&["sweep", "-"], &doc);
    assert!(!output.status.success());
    assert!(
        stderr(&output).contains("base.beam.segments[0].layers[0].thickness"),
        "{}",
        stderr(&output)
    );
}
