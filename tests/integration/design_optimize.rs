//! `beamopt optimize` end to end: the real binary on the M-shape example cut to population 8 ×
//! 3 generations, stop-and-resume against an uninterrupted run, and the error paths of problem
//! documents.

use std::path::Path;
use std::process::Output;

use serde_json::{json, Value};

use crate::support::common;
use common::{run, stderr_of as stderr, temp_dir};

/// The small problem on the fast preset, one initial design.
fn small_problem() -> Value {
    let mut doc = common::small_problem(8, 4);
    doc["base"]["solver"] = json!({"preset": "fast"});
    doc["algorithm"]["initial"] = json!([doc["algorithm"]["initial"][0]]);
    doc
}

fn json_of(output: &Output) -> Value {
    assert!(output.status.success(), "{}", stderr(output));
    serde_json::from_slice(&output.stdout).unwrap()
}

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn a_small_run_writes_the_front_with_shapes_and_the_checkpoint() {
    let dir = temp_dir("optimize");
    let args =
        ["optimize", "-", "--json", "--population", "8", "--generations", "3", "--seed", "7"];
    let out = dir.to_str().unwrap();
    let result = json_of(&run(
        &[&args[..], &["--out", out, "--svg", "--threads", "2"]].concat(),
        &small_problem(),
    ));
    assert_eq!(result["objectives"], json!(["shape", "cost", "work"]));
    assert_eq!(result["generations"], json!(3));
    assert_eq!(result["evaluations"], json!(24));
    assert_eq!(result["stopped_by"], json!("generations"));
    assert_eq!(result["hypervolume"].as_array().unwrap().len(), 3);
    let front = result["front"].as_array().unwrap();
    assert!(!front.is_empty() && front.len() <= 8);
    for design in front {
        let lengths: Vec<f64> = design["variables"]["lengths"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert_eq!(lengths.len(), 8);
        assert!(
            (lengths.iter().sum::<f64>() - 0.03).abs() < 1e-12,
            "lengths sum to the total: {lengths:?}"
        );
        for m in ["M2", "M4", "M6", "M8"] {
            let value = design["variables"][m].as_f64().unwrap();
            assert!((0.0..=0.6).contains(&value), "{m} = {value}");
        }
        assert!(design["objectives"]["shape"].as_f64().unwrap() >= 0.0);
        assert!(design["objectives"]["cost"].as_f64().unwrap() >= 0.0);
        assert!(design["objectives"]["work"].is_number());
        assert_eq!(design["shape"].as_array().unwrap().len(), 101);
        let tip = design["shape"][100].clone();
        assert_eq!(
            tip,
            json!([design["tip"]["x"], design["tip"]["z"]]),
            "tip is the shape's last point"
        );
    }
    // The front is mutually non-dominated.
    let point = |d: &Value| -> Vec<f64> {
        ["shape", "cost", "work"].iter().map(|k| d["objectives"][k].as_f64().unwrap()).collect()
    };
    for a in front {
        for b in front {
            let (pa, pb) = (point(a), point(b));
            let dominates =
                pa.iter().zip(&pb).all(|(x, y)| x <= y) && pa.iter().zip(&pb).any(|(x, y)| x < y);
            assert!(!dominates, "{pa:?} dominates {pb:?}");
        }
    }
    assert_eq!(read_json(&dir.join("result.json"))["front"], result["front"]);
    assert_eq!(read_json(&dir.join("checkpoint.json")), result["checkpoint"]);
    let shapes = std::fs::read_to_string(dir.join("shapes.svg")).unwrap();
    assert!(shapes.contains("best shape") && shapes.contains("stroke-dasharray"));
    let projections = std::fs::read_to_string(dir.join("front.svg")).unwrap();
    assert!(projections.contains("f_shape") && projections.contains("f_work (J)"));
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn stopping_and_resuming_gives_the_uninterrupted_front() {
    let problem = small_problem();
    let common = ["optimize", "-", "--json", "--population", "8", "--seed", "3"];
    let whole = json_of(&run(&[&common[..], &["--generations", "4"]].concat(), &problem));

    let dir = temp_dir("resume");
    let out = dir.to_str().unwrap();
    let first =
        json_of(&run(&[&common[..], &["--generations", "2", "--out", out]].concat(), &problem));
    assert_eq!(first["generations"], json!(2));
    let checkpoint = dir.join("checkpoint.json");
    let resumed = json_of(&run(
        &[
            "optimize",
            "-",
            "--json",
            "--generations",
            "4",
            "--resume",
            checkpoint.to_str().unwrap(),
        ],
        &problem,
    ));
    assert_eq!(resumed["generations"], json!(4));
    assert_eq!(resumed["evaluations"], whole["evaluations"]);
    assert_eq!(resumed["front"], whole["front"]);
    assert_eq!(resumed["hypervolume"], whole["hypervolume"]);

    // A result document is accepted as a checkpoint too.
    let result_file = dir.join("result.json");
    let again = json_of(&run(
        &[
            "optimize",
            "-",
            "--json",
            "--generations",
            "4",
            "--resume",
            result_file.to_str().unwrap(),
        ],
        &problem,
    ));
    assert_eq!(again["front"], whole["front"]);
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn problem_errors_name_the_field() {
    let expect = |doc: Value, message: &str| {
        let output = run(&["optimize", "-", "--population", "8", "--generations", "1"], &doc);
        assert!(!output.status.success(), "expected failure for {message}");
        assert!(
            stderr(&output).contains(message),
            "stderr: {}\nexpected: {message}",
            stderr(&output)
        );
    };
    let mut doc = small_problem();
    doc["variables"][2]["path"] = json!("/beam/segments/9/length");
    expect(doc, "variables[2].path: /beam/segments/9/length does not resolve to a number in base");

    let mut doc = small_problem();
    doc["variables"][0]["min"] = json!(0.6);
    doc["variables"][0]["max"] = json!(0.1);
    expect(doc, "variables[0].max: must be > min (got min 0.6, max 0.1)");

    let mut doc = small_problem();
    doc["variables"][4]["min_fraction"] = json!(0.2);
    doc["algorithm"].as_object_mut().unwrap().remove("initial");
    expect(
        doc,
        "variables[4].min_fraction: the minimum fractions (8 × 0.2 = 1.6) exceed the total 1",
    );

    let mut doc = small_problem();
    doc["objectives"][0]["target"] = json!({"points": [[0.0, 0.0], [0.01, 0.0]]});
    expect(doc, "objectives[0].target");

    let mut doc = small_problem();
    doc["algorithm"]["popsize"] = json!(8);
    expect(doc, "algorithm.popsize: unknown field `popsize`");

    let mut doc = small_problem();
    doc["algorithm"]["initial"][0]["M2"] = json!(0.9);
    expect(doc, "algorithm.initial[0].M2: 0.9 is outside [0, 0.6]");

    let mut doc = small_problem();
    doc["base"]["beam"]["segments"][1]["layers"][0]["material"] = json!("steel");
    expect(doc, "base.beam.segments[1].layers[0].material");

    let output =
        run(&["optimize", "-", "--resume", "/nonexistent/checkpoint.json"], &small_problem());
    assert!(
        stderr(&output).contains("--resume /nonexistent/checkpoint.json"),
        "{}",
        stderr(&output)
    );
}
