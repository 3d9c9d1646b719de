//! `beamopt study accuracy --quick` end to end: the real binary prints a table per scene with all
//! three methods, marks a Pareto frontier, measures the presets and writes a well-formed SVG; a
//! bad document is an error that names the field.

use std::path::PathBuf;
use std::process::{Command, Output};

fn beamopt(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_beamopt")).args(args).output().expect("the binary runs")
}

/// A fresh directory under the system temp dir for this test.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("beamopt-study-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn quick_study_prints_every_method_and_writes_the_plot() {
    let dir = scratch("quick");
    let out = beamopt(&["study", "accuracy", "--quick", "--out", dir.to_str().unwrap()]);
    assert!(out.status.success(), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).expect("UTF-8");
    for needle in
        ["## case study", "## tip-load elastica", "| fem-p1 |", "| fem-p2 |", "| fem-p3 |"]
    {
        assert!(text.contains(needle), "missing {needle:?} in:\n{text}");
    }
    assert!(text.contains("exact (RK4 shooting"), "{text}");
    assert!(text.contains('★'), "no Pareto-optimal row marked:\n{text}");
    for preset in ["| fast |", "| balanced |", "| accurate |"] {
        assert!(text.contains(preset), "missing preset {preset}:\n{text}");
    }
    // What the presets' rows do not show, the path's tolerance and the final refinements.
    let balanced = "balanced: path at Newton tolerance 1e-4, answer on the mesh halved 2 times";
    assert!(text.contains(balanced), "{text}");
    // Three methods × two resolutions × two tolerances per scene, all solved.
    let rows = text.lines().filter(|l| l.starts_with("| fem-p")).count();
    assert_eq!(rows, 2 * 12, "{text}");
    assert!(!text.contains("failed:"), "{text}");
    let svg = std::fs::read_to_string(dir.join("accuracy.svg")).expect("accuracy.svg written");
    assert!(svg.starts_with("<svg xmlns=\"http://www.w3.org/2000/svg\""), "{}", &svg[..80]);
    assert!(svg.trim_end().ends_with("</svg>"));
    assert_eq!(svg.matches("<svg").count(), 1);
    assert!(svg.contains("<polyline"), "no method curve drawn");
    for method in ["fem-p1", "fem-p2", "fem-p3"] {
        assert!(svg.contains(method), "legend lacks {method}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn json_output_parses_and_has_one_row_per_cell() {
    let dir = scratch("json");
    let out = beamopt(&["study", "accuracy", "--quick", "--json", "--out", dir.to_str().unwrap()]);
    assert!(out.status.success(), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).expect("stdout is JSON");
    let studies = report["studies"].as_array().expect("studies");
    assert_eq!(studies.len(), 2);
    for study in studies {
        let rows = study["rows"].as_array().expect("rows");
        assert_eq!(rows.len(), 12);
        assert!(rows.iter().any(|r| r["pareto"] == true));
        assert!(rows.iter().all(|r| r["measured"]["errors"]["tip"].is_number()));
    }
    let presets = report["presets"].as_array().expect("presets");
    assert_eq!(presets.len(), 6);
    // Each preset says how its answer is solved, which its row's columns do not show.
    let balanced = presets.iter().find(|p| p["preset"] == "balanced").expect("balanced");
    assert_eq!(balanced["final_refinements"], 2);
    assert_eq!(balanced["path_tolerance"], 1e-4);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_bad_document_names_the_field() {
    let dir = scratch("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("bad.json");
    std::fs::write(&file, r#"{"beam": {"width": -1, "materials": {}, "segments": []}}"#).unwrap();
    let out = beamopt(&[
        "study",
        "accuracy",
        file.to_str().unwrap(),
        "--quick",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("beam."), "{stderr}");
    assert!(!dir.join("accuracy.svg").exists(), "no plot for a failed study");
    let _ = std::fs::remove_dir_all(&dir);
}
