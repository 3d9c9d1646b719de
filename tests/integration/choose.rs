//! Choosing a design and exporting: `beamopt choose` and `optimize --csv` on a result file, and
//! the service's ranked fronts and CSV exports, both on a small M-shape run.

use crate::support::common::{small_problem, temp_dir};
use crate::support::server;

use std::path::Path;
use std::process::{Command, Output};
use std::time::Duration;

use beamopt::design::csv;
use serde_json::{json, Value};
use server::*;

const LONG: Duration = Duration::from_secs(300);
const WEIGHTS: &str = "shape:0.6,cost:0.2,work:0.2";

fn beamopt(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_beamopt")).args(args).output().unwrap()
}

/// Runs a small M-shape optimisation into `dir` with `--csv`; its result document.
fn optimize_into(dir: &Path) -> Value {
    let problem = dir.join("problem.json");
    std::fs::write(&problem, small_problem(16, 6).to_string()).unwrap();
    let out = dir.join("run");
    let output =
        beamopt(&["optimize", problem.to_str().unwrap(), "--out", out.to_str().unwrap(), "--csv"]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    serde_json::from_str(&std::fs::read_to_string(out.join("result.json")).unwrap()).unwrap()
}

fn objectives(design: &Value, kinds: &[&str]) -> Vec<f64> {
    kinds.iter().map(|k| design["objectives"][k].as_f64().unwrap()).collect()
}

/// The augmented ASF of each design, computed here from its definition (documentation).
fn asf_scores(front: &[Vec<f64>], weights: &[f64]) -> Vec<f64> {
    let m = weights.len();
    let ideal: Vec<f64> =
        (0..m).map(|j| front.iter().map(|f| f[j]).fold(f64::MAX, f64::min)).collect();
    let nadir: Vec<f64> =
        (0..m).map(|j| front.iter().map(|f| f[j]).fold(f64::MIN, f64::max)).collect();
    front
        .iter()
        .map(|f| {
            let terms: Vec<f64> =
                (0..m).map(|j| weights[j] * (f[j] - ideal[j]) / (nadir[j] - ideal[j])).collect();
            terms.iter().cloned().fold(f64::MIN, f64::max) + 1e-4 * terms.iter().sum::<f64>()
        })
        .collect()
}

fn choose_json(result: &Path, args: &[&str]) -> Value {
    let mut all = vec!["choose", result.to_str().unwrap(), "--json"];
    all.extend_from_slice(args);
    let output = beamopt(&all);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    serde_json::from_slice(&output.stdout).unwrap()
}

#[test]
fn choose_ranks_a_result_file_and_optimize_writes_exact_csv() {
    let dir = temp_dir("choose-cli");
    let result = optimize_into(&dir);
    let result_path = dir.join("run/result.json");
    let kinds = ["shape", "cost", "work"];
    let front: Vec<Vec<f64>> =
        result["front"].as_array().unwrap().iter().map(|d| objectives(d, &kinds)).collect();
    assert!(front.len() >= 3, "a front to choose from: {}", front.len());

    // front.csv holds every design's objectives and variables to the bit.
    let rows = csv::read(&std::fs::read_to_string(dir.join("run/front.csv")).unwrap()).unwrap();
    let header = &rows[0];
    assert_eq!(&header[..4], ["k", "shape", "cost", "work"]);
    assert!(header.iter().any(|c| c == "lengths[7]"), "{header:?}");
    assert_eq!(rows.len(), 1 + front.len());
    for (row, design) in rows[1..].iter().zip(result["front"].as_array().unwrap()) {
        for (column, name) in header.iter().enumerate() {
            let expected = match (name.split_once('['), name.strip_prefix("tip.")) {
                _ if kinds.contains(&name.as_str()) => design["objectives"][name].clone(),
                (Some((variable, index)), _) => design["variables"][variable]
                    [index.trim_end_matches(']').parse::<usize>().unwrap()]
                .clone(),
                (_, Some(coordinate)) => design["tip"][coordinate].clone(),
                _ if name == "k" => continue,
                _ => design["variables"][name].clone(),
            };
            let got: f64 = row[column].parse().unwrap();
            assert_eq!(
                got.to_bits(),
                expected.as_f64().unwrap().to_bits(),
                "{name}: {}",
                row[column]
            );
        }
    }
    let history =
        csv::read(&std::fs::read_to_string(dir.join("run/generations.csv")).unwrap()).unwrap();
    assert_eq!(history.len(), 1 + 6);
    assert_eq!(history[6][1].parse::<f64>().unwrap(), result["hypervolume"][5].as_f64().unwrap());

    // Weights: the best first, by the ASF as documented, within the bound.
    let costs: Vec<f64> = front.iter().map(|f| f[1]).collect();
    let mut sorted = costs.clone();
    sorted.sort_by(f64::total_cmp);
    let bound = sorted[sorted.len() / 2];
    let ranked = choose_json(
        &result_path,
        &["--weights", WEIGHTS, "--max", &format!("cost:{bound}"), "--top", "3"],
    );
    let designs = ranked["designs"].as_array().unwrap();
    let within = costs.iter().filter(|&&c| c <= bound).count();
    assert_eq!(designs.len(), within.min(3));
    assert_eq!(ranked["ranking"]["within_bounds"], within);
    assert_eq!(ranked["ranking"]["weights"], json!({"shape": 0.6, "cost": 0.2, "work": 0.2}));
    let scores = asf_scores(&front, &[0.6, 0.2, 0.2]);
    let best =
        (0..front.len()).filter(|&d| costs[d] <= bound).map(|d| scores[d]).fold(f64::MAX, f64::min);
    assert!((designs[0]["score"].as_f64().unwrap() - best).abs() < 1e-12);
    for pair in designs.windows(2) {
        assert!(pair[0]["score"].as_f64() <= pair[1]["score"].as_f64());
    }
    for design in designs {
        let k = design["k"].as_u64().unwrap() as usize;
        assert!(costs[k] <= bound);
        assert!((design["score"].as_f64().unwrap() - scores[k]).abs() < 1e-12);
        assert_eq!(design["objectives"], result["front"][k]["objectives"]);
    }

    // Knee: trade-offs from the highest.
    let knee = choose_json(&result_path, &["--rank", "knee"]);
    let tradeoffs: Vec<f64> = knee["designs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| d["tradeoff"].as_f64().unwrap_or(f64::INFINITY))
        .collect();
    assert_eq!(tradeoffs.len(), front.len());
    assert!(tradeoffs.windows(2).all(|p| p[0] >= p[1]), "{tradeoffs:?}");

    // CSV of the short list, and the table.
    let output = beamopt(&[
        "choose",
        result_path.to_str().unwrap(),
        "--weights",
        WEIGHTS,
        "--top",
        "2",
        "--csv",
    ]);
    let rows = csv::read(&String::from_utf8(output.stdout).unwrap()).unwrap();
    assert_eq!(&rows[0][..4], ["rank", "score", "tradeoff", "k"]);
    assert_eq!(rows.len(), 3);
    let output = beamopt(&["choose", result_path.to_str().unwrap(), "--max", "cost:-1"]);
    assert!(output.status.success());
    let table = String::from_utf8(output.stdout).unwrap();
    assert!(table.contains("no design left") && table.contains("cost ≤ -1"), "{table}");

    // Bad priorities name their flag.
    for (args, flag) in [
        (vec!["--weights", "shape:0.5,mass:0.5"], "--weights"),
        (vec!["--max", "cost"], "--max"),
        (vec!["--rank", "best"], "--rank"),
        (vec!["--rank", "knee", "--weights", WEIGHTS], "--weights"),
    ] {
        let mut all = vec!["choose", result_path.to_str().unwrap()];
        all.extend(args);
        let output = beamopt(&all);
        assert!(!output.status.success());
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(stderr.contains(flag), "{stderr}");
    }
}

async fn get_text(url: &str, accept: Option<&str>) -> (u16, String, String) {
    let mut request = client().get(url);
    if let Some(accept) = accept {
        request = request.header("Accept", accept);
    }
    let response = request.send().await.unwrap();
    let status = response.status().as_u16();
    let content_type = response
        .headers()
        .get("content-type")
        .map(|v| v.to_str().unwrap().to_string())
        .unwrap_or_default();
    (status, content_type, response.text().await.unwrap())
}

#[tokio::test(flavor = "multi_thread")]
async fn the_service_ranks_fronts_and_exports_csv() {
    let dir = temp_dir("choose-http");
    let server = Server::in_process(&dir, |_| {});
    let (status, job) = post_json(&server.url("/v1/jobs"), &small_problem(16, 6)).await;
    assert_eq!(status, 202, "{job}");
    let id = job["id"].as_str().unwrap().to_string();
    let job = wait_for(&server, &id, LONG, finished).await;
    assert_eq!(job["status"], "succeeded", "{job}");
    let url = |path: &str| server.url(&format!("/v1/jobs/{id}{path}"));

    // Without rank nothing changes; with it, the same short list as `beamopt choose` gives on
    // the job's result (the stored last generation is the final front).
    let (_, plain) = get_json(&url("/front")).await;
    assert!(plain.get("ranking").is_none());
    let (status, ranked) =
        get_json(&url(&format!("/front?rank=asf&weights={WEIGHTS}&top=3"))).await;
    assert_eq!(status, 200, "{ranked}");
    let (_, result) = get_json(&url("/result")).await;
    let result_path = dir.join("result.json");
    std::fs::write(&result_path, result.to_string()).unwrap();
    let cli = choose_json(&result_path, &["--weights", WEIGHTS, "--top", "3"]);
    let essentials = |designs: &Value| -> Vec<(Value, Value)> {
        designs
            .as_array()
            .unwrap()
            .iter()
            .map(|d| (d["objectives"].clone(), d["score"].clone()))
            .collect()
    };
    assert_eq!(essentials(&ranked["designs"]), essentials(&cli["designs"]));
    assert_eq!(ranked["designs"][0]["rank"], 1);
    let k = ranked["designs"][0]["k"].as_u64().unwrap() as usize;
    assert_eq!(
        ranked["designs"][0]["variables"], plain["designs"][k]["variables"],
        "k names the stored design"
    );
    for key in ["normalized", "pseudo_weights"] {
        assert!(ranked["designs"][0][key]["shape"].is_f64(), "{key}");
    }

    let (_, knee) = get_json(&url("/front?rank=knee")).await;
    assert_eq!(knee["ranking"]["method"], "knee");
    assert_eq!(
        knee["designs"].as_array().unwrap().len(),
        plain["designs"].as_array().unwrap().len()
    );
    let (_, empty) = get_json(&url("/front?rank=asf&max=cost:-1")).await;
    assert_eq!(empty["designs"], json!([]));
    assert_eq!(empty["ranking"]["emptied_by"]["bound"]["objective"], "cost");

    for (query, field) in [
        ("rank=asf&weights=shape:1,mass:1", "weights"),
        ("rank=asf&weights=shape:-1", "weights"),
        ("rank=asf&max=cost:cheap", "max"),
        ("rank=asf&min=mass:1", "min"),
        ("rank=best", "rank"),
        ("rank=knee&weights=shape:1", "weights"),
        ("max=cost:1", "max"),
        ("rank=asf&top=0", "top"),
    ] {
        let response = client().get(url(&format!("/front?{query}"))).send().await.unwrap();
        assert_eq!(response.status(), 422, "{query}");
        assert_eq!(response.headers()["content-type"], "application/problem+json");
        let problem: Value = response.json().await.unwrap();
        assert_eq!(problem["errors"][0]["field"], field, "{query}: {problem}");
    }

    // The front as CSV: the same numbers, to the bit, by path or by Accept.
    let (status, content_type, text) = get_text(&url("/front.csv"), None).await;
    assert_eq!(status, 200);
    assert!(content_type.starts_with("text/csv"), "{content_type}");
    let (_, _, negotiated) = get_text(&url("/front"), Some("text/csv")).await;
    assert_eq!(negotiated, text);
    let rows = csv::read(&text).unwrap();
    let shape = rows[0].iter().position(|c| c == "shape").unwrap();
    for (row, design) in rows[1..].iter().zip(plain["designs"].as_array().unwrap()) {
        let got: f64 = row[shape].parse().unwrap();
        assert_eq!(got.to_bits(), design["objectives"]["shape"].as_f64().unwrap().to_bits());
    }
    let (_, _, ranked_csv) =
        get_text(&url(&format!("/front.csv?rank=asf&weights={WEIGHTS}&top=3")), None).await;
    assert_eq!(csv::read(&ranked_csv).unwrap().len(), 4);

    let (_, generations) = get_json(&url("/generations")).await;
    let (status, _, history) = get_text(&url("/generations.csv"), None).await;
    assert_eq!(status, 200);
    let (_, _, negotiated) = get_text(&url("/generations"), Some("text/csv")).await;
    assert_eq!(negotiated, history);
    let rows = csv::read(&history).unwrap();
    assert_eq!(
        rows[0],
        ["generation", "evaluations", "hypervolume", "front_size", "elapsed_seconds"]
    );
    assert_eq!(rows.len(), 1 + generations.as_array().unwrap().len());
    let last: f64 = rows[6][2].parse().unwrap();
    assert_eq!(last.to_bits(), generations[5]["hypervolume"].as_f64().unwrap().to_bits());

    let (status, _, final_front) = get_text(&url("/result.csv"), None).await;
    assert_eq!(status, 200);
    assert_eq!(
        csv::read(&final_front).unwrap().len(),
        1 + result["front"].as_array().unwrap().len()
    );

    // A sweep's designs.
    let mut sweep: Value = serde_json::from_str(
        &std::fs::read_to_string(format!(
            "{}/examples/parameter-study.json",
            env!("CARGO_MANIFEST_DIR")
        ))
        .unwrap(),
    )
    .unwrap();
    for axis in sweep["axes"].as_array_mut().unwrap() {
        for key in ["values", "labels"] {
            if let Some(list) = axis.get_mut(key).and_then(Value::as_array_mut) {
                list.truncate(2);
            }
        }
    }
    let (_, job) = post_json(&server.url("/v1/jobs"), &sweep).await;
    let sweep_id = job["id"].as_str().unwrap().to_string();
    wait_for(&server, &sweep_id, LONG, finished).await;
    let (_, sweep_result) = get_json(&server.url(&format!("/v1/jobs/{sweep_id}/result"))).await;
    let (status, _, designs) =
        get_text(&server.url(&format!("/v1/jobs/{sweep_id}/result.csv")), None).await;
    assert_eq!(status, 200);
    let rows = csv::read(&designs).unwrap();
    assert_eq!(rows[0][0], "label");
    assert!(rows[0].iter().any(|c| c == "upsilon[7]"), "{:?}", rows[0]);
    assert_eq!(rows.len(), 1 + sweep_result["designs"].as_array().unwrap().len());
    let shape = rows[0].iter().position(|c| c == "shape").unwrap();
    for (row, design) in rows[1..].iter().zip(sweep_result["designs"].as_array().unwrap()) {
        assert_eq!(row[0], design["label"].as_str().unwrap());
        if let Some(value) = design["objectives"]["shape"].as_f64() {
            assert_eq!(row[shape].parse::<f64>().unwrap().to_bits(), value.to_bits());
        }
    }
    let (status, _) = get_json(&server.url(&format!("/v1/jobs/{sweep_id}/front.csv"))).await;
    assert_eq!(status, 409, "a sweep has no front");
}
