//! `beamopt simulate` end to end: the real binary on the example, on stdin, and on bad documents
//! whose errors must name the field.

use std::process::Output;

use serde_json::{json, Value};

use crate::support::common;

fn beamopt(args: &[&str], stdin: Option<&str>) -> Output {
    common::run_beamopt(args, stdin.unwrap_or(""))
}

fn example() -> Value {
    common::example_document("m-shape-design.json")
}

const EXAMPLE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/m-shape-design.json");

fn assert_result_document(out: &Output) -> Value {
    assert!(out.status.success(), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    let result: Value = serde_json::from_slice(&out.stdout).expect("stdout is JSON");
    for key in ["x", "z", "angle_deg"] {
        assert!(result["tip"][key].is_number(), "tip.{key}: {result}");
    }
    assert_eq!(result["shape"].as_array().map(Vec::len), Some(101));
    for key in ["shape", "cost", "work"] {
        assert!(result["objectives"][key].is_number(), "objectives.{key}");
    }
    assert!(result["diagnostics"]["method"].is_string());
    result
}

#[test]
fn simulates_the_example_file() {
    let result = assert_result_document(&beamopt(&["simulate", EXAMPLE], None));
    // Cost depends on the design only: four 0.3 T patches, 10 × 3.75 × 0.52 mm, 8000 $/kg,
    // 5280 kg/m³.
    let cost = 4.0 * 8000.0 * 5280.0 * 0.3 * (0.01 * 0.00375 * 520e-6);
    let got = result["objectives"]["cost"].as_f64().expect("number");
    assert!((got - cost).abs() < 1e-12, "{got} vs {cost}");
}

#[test]
fn simulates_standard_input_compactly() {
    let text = std::fs::read_to_string(EXAMPLE).expect("example");
    let out = beamopt(&["simulate", "-", "--compact"], Some(&text));
    assert_result_document(&out);
    assert_eq!(String::from_utf8_lossy(&out.stdout).trim_end().lines().count(), 1);
}

/// Runs `doc` through stdin and returns stderr, asserting failure and an empty stdout.
fn error_for(doc: &Value) -> String {
    let out = beamopt(&["simulate", "-"], Some(&doc.to_string()));
    assert!(!out.status.success(), "accepted: {}", String::from_utf8_lossy(&out.stdout));
    assert!(out.stdout.is_empty());
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn negative_thickness_is_named() {
    let mut doc = example();
    doc["beam"]["segments"][3]["layers"][1]["thickness"] = json!(-3e-5);
    assert_eq!(
        error_for(&doc).trim_end(),
        "error: beam.segments[3].layers[1].thickness: must be > 0 (got -3e-05)"
    );
}

#[test]
fn unknown_material_is_named() {
    let mut doc = example();
    doc["beam"]["segments"][5]["layers"][2]["material"] = json!("ferrite");
    let stderr = error_for(&doc);
    let expected = "error: beam.segments[5].layers[2].material: unknown material `ferrite` \
                    (known: eap, mae, passive)";
    assert!(stderr.starts_with(expected), "{stderr}");
}

#[test]
fn unknown_field_is_named() {
    let mut doc = example();
    doc["beam"]["segments"][0]["layers"][0]["thikness"] = json!(3e-5);
    let stderr = error_for(&doc);
    assert!(
        stderr.starts_with("error: beam.segments[0].layers[0].thikness: unknown field `thikness`"),
        "{stderr}"
    );
}

#[test]
fn field_outside_the_strain_table_is_named() {
    let mut doc = example();
    doc["beam"]["materials"]["eap"]["electrostriction"] =
        json!({"law": "table", "points": [[0, 0], [2e7, 1e-3], [4e7, 4e-3]]});
    let stderr = error_for(&doc);
    assert!(stderr.starts_with("error: scene.electric_field: 5e+07 V/m is outside"), "{stderr}");
    assert!(stderr.contains("covers 0 to 4e+07 V/m"), "{stderr}");
}

#[test]
fn missing_file_is_an_error_not_a_panic() {
    let out = beamopt(&["simulate", "/nonexistent/design.json"], None);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.starts_with("error: /nonexistent/design.json:"), "{stderr}");
}
