//! Bad and extreme inputs to the real binary, by class: each must end in bounded time with a
//! non-zero exit code and a message that names the field (and the limit, for limits), never hang,
//! panic, abort or grow without bound. The wall-clock ceilings are generous (they detect hangs,
//! not speed).

use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use serde_json::{json, Value};

use crate::support::common;
use common::{example_document as example, stderr_of as stderr, temp_dir};

/// Runs `beamopt ARGS -` with `document` on stdin; the output and the wall-clock time.
fn timed(args: &[&str], document: &Value) -> (Output, Duration) {
    let started = Instant::now();
    let output = common::run(&[args, &["-"]].concat(), document);
    (output, started.elapsed())
}

/// The command fails, within `ceiling`, with `field: ...` containing `message` on stderr.
fn fails(args: &[&str], document: &Value, field: &str, message: &str) {
    let (output, elapsed) = timed(args, document);
    let err = stderr(&output);
    assert!(!output.status.success(), "{args:?} succeeded; stderr: {err}");
    assert_eq!(output.status.code(), Some(1), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.contains(&format!("error: {field}: ")), "expected field {field}: {err}");
    assert!(err.contains(message), "expected {message:?}: {err}");
    assert!(elapsed < Duration::from_secs(60), "took {elapsed:?}");
}

fn design() -> Value {
    example("m-shape-design.json")
}

fn with(mut doc: Value, pointer: &str, value: Value) -> Value {
    *doc.pointer_mut(pointer).unwrap_or_else(|| panic!("{pointer} in the example")) = value;
    doc
}

/// The small problem on the fast preset.
fn small_problem() -> Value {
    let mut doc = common::small_problem(8, 2);
    doc["base"]["solver"] = json!({"preset": "fast"});
    doc
}

const HUGE: u64 = u64::MAX;

#[test]
fn counts_over_their_limits_name_the_field_and_the_limit() {
    let sim = ["simulate"];
    fails(
        &sim,
        &with(design(), "/output", json!({"points": HUGE})),
        "output.points",
        "at most 10000 (got 18446744073709551615)",
    );
    fails(
        &sim,
        &with(design(), "/output", json!({"points": 20000})),
        "output.points",
        "at most 10000 (got 20000)",
    );
    let doc = with(
        design(),
        "/objectives",
        json!([{"kind": "shape", "target": "m-shape", "points": HUGE}]),
    );
    fails(&sim, &doc, "objectives[0].points", "at most 10000");
    fails(
        &sim,
        &with(design(), "/solver", json!({"elements": 10_000_000})),
        "solver.elements",
        "at most 10000 (got 10000000)",
    );
    let mut doc = design();
    doc["scene"]["sequence"] = json!([
        {"ramp": ["tip_force"], "steps": 1u64 << 40},
        {"ramp": ["magnetic_field"], "steps": 15}
    ]);
    doc["scene"]["electric_field"] = json!(0.0);
    fails(&sim, &doc, "scene.sequence[0].steps", "at most 10000 (got 1099511627776)");
    let mut doc = design();
    let segment = doc["beam"]["segments"][0].clone();
    doc["beam"]["segments"] = Value::Array(vec![segment; 1001]);
    fails(&sim, &doc, "beam.segments", "at most 1000 (got 1001)");
}

#[test]
fn an_array_where_an_object_belongs_is_refused() {
    let doc = with(design(), "/beam/segments/1/layers/2/magnetization", json!([0.3, 0]));
    fails(&["simulate"], &doc, "beam.segments[1].layers[2].magnetization", "must be an object");
    let doc = with(design(), "/solver", json!(["fast"]));
    fails(&["simulate"], &doc, "solver", "must be an object");
    let mut problem = small_problem();
    problem["variables"][0] =
        json!(["M2", "/beam/segments/1/layers/2/magnetization/remanence", 0, 1]);
    fails(&["optimize"], &problem, "variables[0]", "must be an object");
}

#[test]
fn a_remanence_above_the_pure_particle_phase_is_refused() {
    let mut doc = with(design(), "/beam/segments/1/layers/2/magnetization/remanence", json!(1.2));
    doc["objectives"] = json!([{"kind": "cost", "remanence_full": 1.0}]);
    fails(
        &["simulate"],
        &doc,
        "beam.segments[1].layers[2].magnetization.remanence",
        "must be ≤ objectives[0].remanence_full = 1 T",
    );
}

#[test]
fn variable_bounds_are_checked_at_the_bounds_themselves() {
    let mut problem = small_problem();
    problem["variables"][0]["min"] = json!(-1.0);
    fails(
        &["optimize"],
        &problem,
        "variables[0] (/beam/segments/1/layers/2/magnetization/remanence)",
        "(got -1)",
    );
    let mut problem = small_problem();
    problem["variables"][0]["max"] = json!(1.5);
    problem["objectives"][1] = json!({"kind": "cost", "remanence_full": 1.0});
    fails(
        &["optimize"],
        &problem,
        "variables[0] (/beam/segments/1/layers/2/magnetization/remanence)",
        "(got 1.5)",
    );
    let mut problem = small_problem();
    problem["variables"][0]["min"] = json!(-1e308);
    problem["variables"][0]["max"] = json!(1e308);
    fails(&["optimize"], &problem, "variables[0].max", "must be a finite number");
}

#[test]
fn algorithm_settings_deny_unknown_fields_and_respect_the_limits() {
    let mut problem = small_problem();
    problem["algorithm"]["termination"] = json!({"generatoins": 3});
    fails(&["optimize"], &problem, "algorithm.generatoins", "unknown field `generatoins`");
    let mut problem = small_problem();
    problem["algorithm"]["stall"] = json!({"generations": 3, "tolerance": 0, "window": 2});
    fails(&["optimize"], &problem, "algorithm.stall.window", "unknown field `window`");
    let mut problem = small_problem();
    problem["algorithm"]["population"] = json!(20000);
    fails(&["optimize"], &problem, "algorithm.population", "at most 10000 (got 20000)");
    let mut problem = small_problem();
    problem["algorithm"]["population"] = json!(1000);
    problem["algorithm"]["generations"] = json!(1_000_000);
    fails(&["optimize"], &problem, "algorithm.generations", "at most 100000000 evaluations");
    fails(
        &["optimize", "--population", "5000", "--generations", "100000"],
        &small_problem(),
        "algorithm.generations",
        "at most 100000000 evaluations",
    );
}

#[test]
fn a_sweep_over_its_size_or_with_a_bad_value_is_refused_before_it_runs() {
    let mut sweep = example("parameter-study.json");
    let values: Vec<Value> = (0..1001).map(|k| json!(0.1 + 1e-4 * k as f64)).collect();
    sweep["axes"][1]["values"] = Value::Array(values.clone());
    sweep["axes"][2]["values"] = Value::Array(values);
    sweep["axes"][2].as_object_mut().unwrap().remove("labels");
    fails(&["sweep"], &sweep, "axes", "at most 1000000 designs (got 5010005");
    let mut sweep = example("parameter-study.json");
    sweep["axes"][1]["values"][3] = json!(-0.2);
    let (output, _) = timed(&["sweep"], &sweep);
    let err = stderr(&output);
    assert!(!output.status.success());
    assert!(err.contains("error: axes[1] (") && err.contains("must be ≥ 0 (got -0.2)"), "{err}");
    assert!(err.contains("at axes[1].values[3]"), "{err}");
}

#[test]
fn endless_input_is_cut_at_the_input_limit() {
    let started = Instant::now();
    let output = Command::new(env!("CARGO_BIN_EXE_beamopt"))
        .args(["simulate", "/dev/zero"])
        .stdin(Stdio::null())
        .output()
        .expect("runs");
    let err = stderr(&output);
    assert!(!output.status.success());
    assert!(
        err.contains("/dev/zero: the document is larger than the input limit of 4194304 bytes"),
        "{err}"
    );
    assert!(started.elapsed() < Duration::from_secs(30), "{:?}", started.elapsed());
}

#[test]
fn degenerate_and_huge_designs_end_within_the_time_limit() {
    // A segment of 1e-200 m once looped forever in the stability check: now refused by name.
    let doc = with(design(), "/beam/segments/2/length", json!(1e-200));
    fails(&["simulate"], &doc, "beam.segments[2].length", "at least 1e-12 of the beam's length");
    // The shortest accepted segment, and 10,000 elements under a 500 ms limit, must finish or
    // stop near the limit; a hang is not an outcome.
    let cases = [
        with(design(), "/beam/segments/2/length", json!(0.03 * 1e-12)),
        with(design(), "/solver", json!({"elements": 10_000, "time_limit_ms": 500})),
        with(
            with(design(), "/beam/segments/0/length", json!(0.03 * 1e-12)),
            "/solver",
            json!({"time_limit_ms": 500, "preset": "accurate"}),
        ),
    ];
    for doc in cases {
        let (output, elapsed) = timed(&["simulate"], &doc);
        let err = stderr(&output);
        assert!(!err.contains("panicked"), "{err}");
        assert!(elapsed < Duration::from_secs(20), "took {elapsed:?}: {err}");
        if !output.status.success() {
            assert!(err.starts_with("error: no equilibrium"), "{err}");
        }
    }
}

#[test]
fn a_closed_pipe_ends_quietly() {
    use std::io::Read;
    let mut child = Command::new(env!("CARGO_BIN_EXE_beamopt"))
        .args(["optimize", "-", "--json"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starts");
    {
        use std::io::Write;
        let mut stdin = child.stdin.take().unwrap();
        stdin.write_all(small_problem().to_string().as_bytes()).unwrap();
    }
    let mut stdout = child.stdout.take().unwrap();
    let mut first = [0u8; 10];
    stdout.read_exact(&mut first).expect("ten bytes");
    drop(stdout);
    let output = child.wait_with_output().expect("ends");
    let err = stderr(&output);
    assert!(!err.contains("panicked"), "{err}");
    assert!(output.status.success(), "{err}");
}

#[test]
fn an_unwritable_out_fails_before_the_run() {
    let dir = temp_dir("unwritable");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("a-file");
    std::fs::write(&file, "").unwrap();
    let out = file.join("sub");
    let mut problem = small_problem();
    problem["algorithm"]["generations"] = json!(100_000);
    let (output, elapsed) = timed(&["optimize", "--out", out.to_str().unwrap()], &problem);
    let err = stderr(&output);
    assert!(!output.status.success());
    assert!(err.contains("error: --out "), "{err}");
    assert!(elapsed < Duration::from_secs(30), "ran before failing: {elapsed:?}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_checkpoint_of_another_problem_is_refused() {
    let dir = temp_dir("mismatch");
    let out = dir.to_str().unwrap();
    let (output, _) = timed(&["optimize", "--out", out], &small_problem());
    assert!(output.status.success(), "{}", stderr(&output));
    let checkpoint = dir.join("checkpoint.json");
    let mut other = small_problem();
    other["base"]["scene"]["magnetic_field"]["strength"] = json!(50000.0);
    let args = ["optimize", "--resume", checkpoint.to_str().unwrap(), "--generations", "3"];
    fails(&args, &other, "checkpoint.problem", "the checkpoint belongs to another problem");
    // The same problem with more generations resumes, and without --out it writes beside the
    // checkpoint.
    let (output, _) = timed(&args, &small_problem());
    assert!(output.status.success(), "{}", stderr(&output));
    let result: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("result.json")).unwrap()).unwrap();
    assert_eq!(result["generations"], json!(3));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn ctrl_c_cancels_the_generation_under_way_and_keeps_the_last_whole_one() {
    let dir = temp_dir("interrupt");
    let mut problem = small_problem();
    problem["algorithm"]["generations"] = json!(10_000);
    let mut child = Command::new(env!("CARGO_BIN_EXE_beamopt"))
        .args(["optimize", "-", "--out", dir.to_str().unwrap()])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starts");
    {
        use std::io::Write;
        let mut stdin = child.stdin.take().unwrap();
        stdin.write_all(problem.to_string().as_bytes()).unwrap();
    }
    let checkpoint = dir.join("checkpoint.json");
    let started = Instant::now();
    while !checkpoint.exists() {
        assert!(started.elapsed() < Duration::from_secs(60), "no checkpoint written");
        std::thread::sleep(Duration::from_millis(50));
    }
    let status = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(status.success());
    let output = child.wait_with_output().expect("ends");
    let err = stderr(&output);
    assert!(output.status.success(), "{err}");
    assert!(err.contains("interrupted after generation"), "{err}");
    let result: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("result.json")).unwrap()).unwrap();
    assert_eq!(result["stopped_by"], json!("cancelled"));
    let generations = result["generations"].as_u64().unwrap();
    assert_eq!(result["evaluations"].as_u64(), Some(generations * 8), "whole generations only");
    assert!((1..10_000).contains(&generations), "{generations}");
    let saved: Value =
        serde_json::from_str(&std::fs::read_to_string(&checkpoint).unwrap()).unwrap();
    assert_eq!(saved["generation"].as_u64(), Some(generations));
    std::fs::remove_dir_all(&dir).ok();
}
