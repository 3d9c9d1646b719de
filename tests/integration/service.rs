//! The service end to end on its own SQLite database, driven over HTTP: in-process, and as the
//! real binary where signals, kill -9 or its output are the point.

use crate::support::server;

use std::time::Duration;

use crate::support::common::{example_document, small_problem, temp_dir};
use serde_json::{json, Value};
use server::*;

const LONG: Duration = Duration::from_secs(120);

async fn submit(server: &Server, document: &Value) -> String {
    let (status, job) = post_json(&server.url("/v1/jobs"), document).await;
    assert_eq!(status, 202, "{job}");
    job["id"].as_str().unwrap().to_string()
}

#[tokio::test(flavor = "multi_thread")]
async fn a_job_gives_the_front_of_the_command_line_bit_for_bit() {
    let dir = temp_dir("front");
    let server = Server::in_process(&dir, |_| {});
    let document = small_problem(16, 6);
    let id = submit(&server, &document).await;
    let job = wait_for(&server, &id, LONG, finished).await;
    assert_eq!(job["status"], "succeeded", "{job}");
    assert_eq!(job["progress"]["generation"], 6);

    let (status, result) = get_json(&server.url(&format!("/v1/jobs/{id}/result"))).await;
    assert_eq!(status, 200);
    assert!(result.get("checkpoint").is_none());
    let expected = cli_front(&document);
    assert_eq!(essentials(result["front"].as_array().unwrap()), essentials(&expected));

    // The stored last generation is the same front, ordered by the first objective.
    let (_, front) = get_json(&server.url(&format!("/v1/jobs/{id}/front"))).await;
    assert_eq!(front["generation"], 6);
    let mut stored = essentials(front["designs"].as_array().unwrap());
    let mut final_front = essentials(&expected);
    let key = |d: &(Value, Value)| d.1.to_string() + &d.0.to_string();
    stored.sort_by_key(key);
    final_front.sort_by_key(key);
    assert_eq!(stored, final_front);
    let shapes = front["designs"].as_array().unwrap();
    assert!(shapes.iter().all(|d| d["tip"]["x"].is_f64() && d.get("shape").is_none()));

    let (_, generations) = get_json(&server.url(&format!("/v1/jobs/{id}/generations"))).await;
    let numbers: Vec<u64> =
        generations.as_array().unwrap().iter().map(|g| g["generation"].as_u64().unwrap()).collect();
    assert_eq!(numbers, (1..=6).collect::<Vec<_>>());
}

#[tokio::test(flavor = "multi_thread")]
async fn a_job_killed_mid_run_resumes_from_its_checkpoint_with_the_same_front() {
    let dir = temp_dir("kill");
    let document = small_problem(16, 300);
    let server = Server::start(&dir, &["--threads", "1"]);
    let id = submit(&server, &document).await;
    let seen =
        wait_for(&server, &id, LONG, |j| j["progress"]["generation"].as_u64() >= Some(4)).await;
    assert!(
        seen["progress"]["generation"].as_u64().unwrap() < 300,
        "the job ended before the kill: {seen}"
    );
    server.kill();

    let server = Server::start(&dir, &[]);
    let job = wait_for(&server, &id, LONG, finished).await;
    assert_eq!(job["status"], "succeeded", "{job}");
    assert_eq!(job["attempts"], 2, "one attempt killed, one resumed: {job}");
    let (_, generations) = get_json(&server.url(&format!("/v1/jobs/{id}/generations"))).await;
    let numbers: Vec<u64> =
        generations.as_array().unwrap().iter().map(|g| g["generation"].as_u64().unwrap()).collect();
    assert_eq!(numbers, (1..=300).collect::<Vec<_>>(), "every generation stored exactly once");
    let (_, result) = get_json(&server.url(&format!("/v1/jobs/{id}/result"))).await;
    assert_eq!(essentials(result["front"].as_array().unwrap()), essentials(&cli_front(&document)));
}

#[tokio::test(flavor = "multi_thread")]
async fn sigterm_hands_the_running_job_back_and_exits_zero() {
    let dir = temp_dir("term");
    // Long enough to be running still when it is cancelled after the restart: the readers' two
    // seconds alone can take a few hundred generations (400 in all once finished before the
    // cancel, in a CI run).
    let document = small_problem(16, 3000);
    let server = Server::start(&dir, &["--threads", "1"]);
    let id = submit(&server, &document).await;
    wait_for(&server, &id, LONG, |j| j["progress"]["generation"].as_u64() >= Some(2)).await;
    readers_never_fail_while_a_job_writes(&server, &id).await;
    let status = server.terminate(Duration::from_secs(10)).expect("exits within 10 s of SIGTERM");
    assert!(status.success(), "{status:?}");

    let api_only = Server::start(&dir, &["--workers", "0"]);
    let (_, job) = get_json(&api_only.url(&format!("/v1/jobs/{id}"))).await;
    assert_eq!(job["status"], "queued", "back in the queue: {job}");
    let stored = job["progress"]["generation"].as_u64().unwrap();
    assert!(stored >= 2);
    drop(api_only);

    let server = Server::start(&dir, &[]);
    let job =
        wait_for(&server, &id, LONG, |j| j["progress"]["generation"].as_u64() > Some(stored + 1))
            .await;
    assert_eq!(job["attempts"], 2, "{job}");
    let (status, cancelled) =
        post_json(&server.url(&format!("/v1/jobs/{id}/cancel")), &json!({})).await;
    assert_eq!(status, 202, "{cancelled}");
    let job = wait_for(&server, &id, LONG, finished).await;
    assert_eq!(job["status"], "cancelled");
    let (_, result) = get_json(&server.url(&format!("/v1/jobs/{id}/result"))).await;
    assert_eq!(result["stopped_by"], "cancelled");
}

/// SQLite under a writer: eight concurrent readers for two seconds, every answer a 200 (a
/// "database is locked" would surface as a 503).
async fn readers_never_fail_while_a_job_writes(server: &Server, id: &str) {
    let paths = [
        format!("/v1/jobs/{id}"),
        format!("/v1/jobs/{id}/front"),
        format!("/v1/jobs/{id}/generations"),
        "/v1/jobs".to_string(),
    ];
    let before =
        get_json(&server.url(&format!("/v1/jobs/{id}"))).await.1["progress"]["generation"].as_u64();
    let mut readers = Vec::new();
    for reader in 0..8 {
        let url = server.url(&paths[reader % paths.len()]);
        readers.push(tokio::spawn(async move {
            let client = client();
            let until = std::time::Instant::now() + Duration::from_secs(2);
            let mut statuses = Vec::new();
            while std::time::Instant::now() < until {
                statuses.push(client.get(&url).send().await.unwrap().status().as_u16());
            }
            statuses
        }));
    }
    let mut count = 0;
    for reader in readers {
        let statuses = reader.await.unwrap();
        count += statuses.len();
        assert!(statuses.iter().all(|&s| s == 200), "{statuses:?}");
    }
    let after =
        get_json(&server.url(&format!("/v1/jobs/{id}"))).await.1["progress"]["generation"].as_u64();
    assert!(after > before, "the job kept writing while read ({before:?} → {after:?})");
    assert!(count > 100, "{count} reads");
}

#[test]
fn a_bad_database_path_is_a_clear_error_at_start() {
    let dir = temp_dir("baddb");
    let not_a_database = dir.join("notes.db");
    std::fs::write(&not_a_database, vec![b'x'; 4096]).unwrap();
    let cases = [
        (format!("sqlite://{}", dir.display()), "is a directory"),
        ("sqlite:///proc/beamopt/missing/dir.db".to_string(), "database"),
        (format!("sqlite://{}", not_a_database.display()), "database"),
        ("mysql://localhost/x".to_string(), "--database-url"),
    ];
    for (url, expected) in cases {
        let output = std::process::Command::new(env!("CARGO_BIN_EXE_beamopt"))
            .args(["serve", "--bind", "127.0.0.1:0", "--database-url", &url])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(!output.status.success(), "{url}: started");
        assert!(stderr.contains(expected), "{url}: {stderr}");
        assert!(!stderr.contains("panicked"), "{url}: {stderr}");
    }
}

async fn problem_of(response: reqwest::Response) -> (u16, Value) {
    let status = response.status().as_u16();
    let content_type =
        response.headers()[reqwest::header::CONTENT_TYPE].to_str().unwrap().to_string();
    assert_eq!(content_type, "application/problem+json", "status {status}");
    let problem: Value = response.json().await.unwrap();
    assert_eq!(problem["status"], status);
    for key in ["type", "title", "detail", "instance"] {
        assert!(problem[key].is_string(), "{key} missing in {problem}");
    }
    (status, problem)
}

#[tokio::test(flavor = "multi_thread")]
async fn every_error_class_is_problem_json_with_its_status() {
    let dir = temp_dir("errors");
    let server = Server::in_process(&dir, |config| {
        config.limits.jobs.documents.input_bytes = 200_000;
        config.workers = 0;
    });
    let c = client();
    let jobs = server.url("/v1/jobs");

    let (status, p) = problem_of(
        c.post(&jobs)
            .header("content-type", "application/json")
            .body("{not json")
            .send()
            .await
            .unwrap(),
    )
    .await;
    assert_eq!(status, 400, "{p}");
    let (status, _) = problem_of(c.post(&jobs).body("{}").send().await.unwrap()).await;
    assert_eq!(status, 415);
    // The server answers 413 before reading the whole body and closes that connection: a client
    // of its own, so that the pooled connection of `c` is not the one closed under it.
    let big = json!({"variables": [], "padding": "x".repeat(300_000)});
    let (status, _) = problem_of(client().post(&jobs).json(&big).send().await.unwrap()).await;
    assert_eq!(status, 413);
    let (status, p) = problem_of(
        c.get(server.url("/v1/jobs/4a7f0e1c-2c1d-4f43-9a0e-58f0d7f5f2a1")).send().await.unwrap(),
    )
    .await;
    assert_eq!(status, 404);
    assert_eq!(p["instance"], "/v1/jobs/4a7f0e1c-2c1d-4f43-9a0e-58f0d7f5f2a1");
    // Malformed parameters are named in `errors[]`, as the fields of a document are.
    let (status, p) =
        problem_of(c.get(server.url("/v1/jobs/not-a-uuid")).send().await.unwrap()).await;
    assert_eq!(status, 400);
    assert_eq!(p["errors"][0]["field"], "id", "{p}");
    let (status, p) = problem_of(
        c.get(server.url("/v1/jobs/4a7f0e1c-2c1d-4f43-9a0e-58f0d7f5f2a1/designs/first"))
            .send()
            .await
            .unwrap(),
    )
    .await;
    assert_eq!(status, 400);
    assert_eq!(p["errors"][0]["field"], "k", "{p}");
    let (status, _) = problem_of(c.get(server.url("/v1/nothing-here")).send().await.unwrap()).await;
    assert_eq!(status, 404);
    let (status, _) = problem_of(c.put(&jobs).send().await.unwrap()).await;
    assert_eq!(status, 405);
    let (status, p) =
        problem_of(c.get(server.url("/v1/jobs?limit=1000")).send().await.unwrap()).await;
    assert_eq!(status, 400);
    assert_eq!(p["errors"][0]["field"], "limit", "{p}");
    let (status, p) =
        problem_of(c.get(server.url("/v1/jobs?limit=ten")).send().await.unwrap()).await;
    assert_eq!(status, 400);
    assert_eq!(p["errors"][0]["field"], "limit", "{p}");

    // Invalid documents: 422 naming the field, as the CLI does.
    let mut bad = small_problem(16, 4);
    bad["base"]["beam"]["segments"][3]["layers"][1]["thickness"] = json!(-3e-5);
    let (status, p) = problem_of(c.post(&jobs).json(&bad).send().await.unwrap()).await;
    assert_eq!(status, 422, "{p}");
    assert_eq!(p["errors"][0]["field"], "base.beam.segments[3].layers[1].thickness", "{p}");
    let over = small_problem(20_000, 4);
    let (status, p) = problem_of(c.post(&jobs).json(&over).send().await.unwrap()).await;
    assert_eq!(status, 422);
    assert_eq!(p["errors"][0]["field"], "algorithm.population", "{p}");
    assert!(p["errors"][0]["message"].as_str().unwrap().contains("10000"), "{p}");
    let (status, p) =
        problem_of(c.post(&jobs).json(&json!({"hello": 1})).send().await.unwrap()).await;
    assert_eq!(status, 422, "{p}");

    // A simulation over its time limit.
    let mut heavy = example_document("m-shape-design.json");
    heavy["solver"] = json!({"preset": "accurate", "time_limit_ms": 1, "elements": 4000});
    let (status, p) =
        problem_of(c.post(server.url("/v1/simulations")).json(&heavy).send().await.unwrap()).await;
    assert_eq!(status, 422, "{p}");
    assert_eq!(p["kind"], "time_limit", "{p}");
    heavy["solver"]["time_limit_ms"] = json!(60_000);
    let (status, p) =
        problem_of(c.post(server.url("/v1/simulations")).json(&heavy).send().await.unwrap()).await;
    assert_eq!(
        (status, p["errors"][0]["field"].clone()),
        (422, json!("solver.time_limit_ms")),
        "{p}"
    );

    // State conflicts on a queued job (no workers here).
    let id = submit(&server, &small_problem(16, 4)).await;
    let (status, _) =
        problem_of(c.delete(server.url(&format!("/v1/jobs/{id}"))).send().await.unwrap()).await;
    assert_eq!(status, 409);
    let (status, _) =
        problem_of(c.get(server.url(&format!("/v1/jobs/{id}/result"))).send().await.unwrap()).await;
    assert_eq!(status, 409);
    let (status, _) =
        problem_of(c.get(server.url(&format!("/v1/jobs/{id}/front"))).send().await.unwrap()).await;
    assert_eq!(status, 404);
    let (status, job) = post_json(&server.url(&format!("/v1/jobs/{id}/cancel")), &json!({})).await;
    assert_eq!((status, job["status"].clone()), (202, json!("cancelled")));
    let (status, _) =
        problem_of(c.post(server.url(&format!("/v1/jobs/{id}/cancel"))).send().await.unwrap())
            .await;
    assert_eq!(status, 409);
    let response = c.delete(server.url(&format!("/v1/jobs/{id}"))).send().await.unwrap();
    assert_eq!(response.status(), 204);
    let (status, _) =
        problem_of(c.get(server.url(&format!("/v1/jobs/{id}"))).send().await.unwrap()).await;
    assert_eq!(status, 404);
}

#[tokio::test(flavor = "multi_thread")]
async fn tokens_separate_tenants_and_idempotency_keys_repeat_safely() {
    let dir = temp_dir("tenants");
    let tokens = dir.join("tokens");
    std::fs::write(&tokens, "# tenants\nalice a-token\nbob b-token\n").unwrap();
    let server = Server::start(&dir, &["--tokens", tokens.to_str().unwrap(), "--workers", "0"]);
    let c = client();
    let jobs = server.url("/v1/jobs");
    let document = small_problem(16, 4);

    let response = c.post(&jobs).json(&document).send().await.unwrap();
    assert_eq!(response.headers()["www-authenticate"], "Bearer");
    assert_eq!(problem_of(response).await.0, 401);
    let response = c.get(&jobs).bearer_auth("wrong").send().await.unwrap();
    assert_eq!(response.status(), 401);
    assert_eq!(c.get(server.url("/healthz")).send().await.unwrap().status(), 200);

    let first = c
        .post(&jobs)
        .bearer_auth("a-token")
        .header("Idempotency-Key", "k1")
        .json(&document)
        .send()
        .await
        .unwrap();
    assert_eq!(first.status(), 202);
    let location = first.headers()["location"].to_str().unwrap().to_string();
    let first: Value = first.json().await.unwrap();
    assert_eq!(location, format!("/v1/jobs/{}", first["id"].as_str().unwrap()));
    let again = c
        .post(&jobs)
        .bearer_auth("a-token")
        .header("Idempotency-Key", "k1")
        .json(&document)
        .send()
        .await
        .unwrap();
    assert_eq!(again.status(), 200);
    let again: Value = again.json().await.unwrap();
    assert_eq!(again["id"], first["id"]);
    let mut other = document.clone();
    other["algorithm"]["seed"] = json!(2);
    let conflict = c
        .post(&jobs)
        .bearer_auth("a-token")
        .header("Idempotency-Key", "k1")
        .json(&other)
        .send()
        .await
        .unwrap();
    assert_eq!(problem_of(conflict).await.0, 409);

    // Bob sees none of Alice's jobs, and cannot seed from them.
    let job_url = server.url(&format!("/v1/jobs/{}", first["id"].as_str().unwrap()));
    assert_eq!(c.get(&job_url).bearer_auth("b-token").send().await.unwrap().status(), 404);
    assert_eq!(c.get(&job_url).bearer_auth("a-token").send().await.unwrap().status(), 200);
    let list: Value =
        c.get(&jobs).bearer_auth("b-token").send().await.unwrap().json().await.unwrap();
    assert_eq!(list["jobs"].as_array().unwrap().len(), 0);
    let mut seeded = document.clone();
    seeded["algorithm"]["initial"] = json!({"job": first["id"]});
    let refused = c.post(&jobs).bearer_auth("b-token").json(&seeded).send().await.unwrap();
    let (status, p) = problem_of(refused).await;
    assert_eq!(
        (status, p["errors"][0]["field"].clone()),
        (422, json!("algorithm.initial.job")),
        "{p}"
    );
    // The same key is Bob's own.
    let bobs = c
        .post(&jobs)
        .bearer_auth("b-token")
        .header("Idempotency-Key", "k1")
        .json(&other)
        .send()
        .await
        .unwrap();
    assert_eq!(bobs.status(), 202);
}

#[tokio::test(flavor = "multi_thread")]
async fn events_replay_every_generation_once_and_resume_after_last_event_id() {
    let dir = temp_dir("events");
    let server = Server::in_process(&dir, |_| {});
    let id = submit(&server, &small_problem(12, 5)).await;
    wait_for(&server, &id, LONG, finished).await;
    let events_url = server.url(&format!("/v1/jobs/{id}/events"));

    let all = read_events(client().get(&events_url)).await;
    let generations: Vec<&str> =
        all.iter().filter(|e| e.0 == "generation").map(|e| e.1.as_str()).collect();
    assert_eq!(generations, ["1", "2", "3", "4", "5"]);
    assert_eq!(all.last().unwrap().0, "end");
    let data: Value =
        serde_json::from_str(&all.iter().find(|e| e.0 == "generation").unwrap().2).unwrap();
    assert!(data["front"][0]["variables"]["M2"].is_f64(), "{data}");

    let rest = read_events(client().get(&events_url).header("Last-Event-ID", "3")).await;
    let generations: Vec<&str> =
        rest.iter().filter(|e| e.0 == "generation").map(|e| e.1.as_str()).collect();
    assert_eq!(generations, ["4", "5"]);

    // Seeding a new job from this one's final front.
    let mut seeded = small_problem(12, 2);
    seeded["algorithm"]["initial"] = json!({"job": id});
    let (status, job) = post_json(&server.url("/v1/jobs"), &seeded).await;
    assert_eq!(status, 202, "{job}");
    let (_, document) =
        get_json(&server.url(&format!("/v1/jobs/{}/document", job["id"].as_str().unwrap()))).await;
    assert_eq!(document["algorithm"]["initial"], json!({"job": id}), "the document as submitted");
}

/// `(event, id, data)` of every event until the server closes the stream.
async fn read_events(request: reqwest::RequestBuilder) -> Vec<(String, String, String)> {
    let text = request.send().await.unwrap().text().await.unwrap();
    text.split("\n\n")
        .filter(|block| !block.trim().is_empty() && !block.starts_with(':'))
        .map(|block| {
            let field = |name: &str| {
                block
                    .lines()
                    .find_map(|l| {
                        l.strip_prefix(&format!("{name}: "))
                            .or_else(|| l.strip_prefix(&format!("{name}:")))
                    })
                    .unwrap_or("")
                    .to_string()
            };
            (field("event"), field("id"), field("data"))
        })
        .collect()
}

#[tokio::test(flavor = "multi_thread")]
async fn designs_simulations_sweeps_and_pictures() {
    let dir = temp_dir("designs");
    let server = Server::in_process(&dir, |_| {});
    let design = example_document("m-shape-design.json");
    let (status, simulated) = post_json(&server.url("/v1/simulations"), &design).await;
    assert_eq!(status, 200, "{simulated}");
    let cli = std::process::Command::new(env!("CARGO_BIN_EXE_beamopt"))
        .args(["simulate", &format!("{}/examples/m-shape-design.json", env!("CARGO_MANIFEST_DIR"))])
        .output()
        .unwrap();
    let cli: Value = serde_json::from_slice(&cli.stdout).unwrap();
    assert_eq!(simulated["tip"], cli["tip"]);
    assert_eq!(simulated["objectives"], cli["objectives"]);

    let id = submit(&server, &small_problem(12, 3)).await;
    wait_for(&server, &id, LONG, finished).await;
    let (status, full) = get_json(&server.url(&format!("/v1/jobs/{id}/designs/0"))).await;
    assert_eq!(status, 200, "{full}");
    assert!(full["steps"].as_array().unwrap().len() > 1, "every load step");
    assert_eq!(full["shape"].as_array().unwrap().len(), 101);
    let (_, front) = get_json(&server.url(&format!("/v1/jobs/{id}/front?include=shape"))).await;
    assert_eq!(front["designs"][0]["shape"].as_array().unwrap().len(), 101);
    assert_eq!(full["tip"], front["designs"][0]["tip"]);
    let (_, document) = get_json(&server.url(&format!("/v1/jobs/{id}/designs/0/document"))).await;
    let (_, again) = post_json(&server.url("/v1/simulations"), &document).await;
    assert_eq!(
        again["objectives"], front["designs"][0]["objectives"],
        "the document reproduces the design"
    );
    for picture in ["front.svg", "designs/0/shape.svg"] {
        let response =
            client().get(server.url(&format!("/v1/jobs/{id}/{picture}"))).send().await.unwrap();
        assert_eq!(response.headers()["content-type"], "image/svg+xml");
        assert!(response.text().await.unwrap().contains("<svg"));
    }
    let (status, _) = get_json(&server.url(&format!("/v1/jobs/{id}/designs/999"))).await;
    assert_eq!(status, 404);

    let mut sweep = example_document("parameter-study.json");
    for axis in sweep["axes"].as_array_mut().unwrap() {
        for key in ["values", "labels"] {
            if let Some(list) = axis.get_mut(key).and_then(Value::as_array_mut) {
                list.truncate(2);
            }
        }
    }
    let id = submit(&server, &sweep).await;
    let events = read_events(client().get(server.url(&format!("/v1/jobs/{id}/events")))).await;
    assert!(events.iter().any(|e| e.0 == "progress"), "{events:?}");
    assert_eq!(events.last().unwrap().0, "end");
    let (status, result) = get_json(&server.url(&format!("/v1/jobs/{id}/result"))).await;
    assert_eq!(status, 200);
    assert_eq!(result["evaluated"], 8);
    let (status, _) = get_json(&server.url(&format!("/v1/jobs/{id}/front"))).await;
    assert_eq!(status, 409, "a sweep has no front");
}

/// The worker stores each front design's tip with its generation: reading fronts simulates
/// nothing, and the stored tips are those a new simulation of the design gives, bit for bit.
/// Shapes are not stored: asking for them simulates each design once.
#[tokio::test(flavor = "multi_thread")]
async fn stored_fronts_are_read_without_simulating_and_keep_the_simulated_tips() {
    use beamopt::design::DesignProblem;
    use beamopt::jobs::designs::DesignCache;
    use std::sync::Arc;

    let dir = temp_dir("stored-tips");
    let cache = Arc::new(DesignCache::default());
    let served = cache.clone();
    let server = Server::in_process(&dir, move |config| config.designs = served);
    let document = small_problem(12, 3);
    let id = submit(&server, &document).await;
    let job = wait_for(&server, &id, LONG, finished).await;
    assert_eq!(job["status"], "succeeded", "{job}");

    let mut fronts = Vec::new();
    for generation in 1..=3 {
        let url = server.url(&format!("/v1/jobs/{id}/front?generation={generation}"));
        let (status, front) = get_json(&url).await;
        assert_eq!(status, 200, "{front}");
        let (_, generations) = get_json(&server.url(&format!("/v1/jobs/{id}/generations"))).await;
        assert_eq!(generations.as_array().unwrap().len(), 3);
        fronts.push(front);
    }
    assert_eq!(cache.simulations(), 0, "reading stored fronts simulated designs");

    let url = server.url(&format!("/v1/jobs/{id}/front?include=shape"));
    let (status, front) = get_json(&url).await;
    assert_eq!(status, 200, "{front}");
    let count = front["designs"].as_array().unwrap().len() as u64;
    assert_eq!(cache.simulations(), count, "each shape simulated once");
    let _ = get_json(&url).await;
    assert_eq!(cache.simulations(), count, "shapes seen before come from the cache");
    server.stop().unwrap();

    // Each served tip is what simulating the stored point again gives.
    let store = beamopt::store::open(&database_url(&dir)).await.unwrap();
    let problem = DesignProblem::from_json(&document).expect("a valid problem");
    let job_id: uuid::Uuid = id.parse().unwrap();
    let mut designs_compared = 0;
    for (generation, front) in (1..=3).zip(&fronts) {
        let stored = store.tenant("default").front(job_id, Some(generation)).await.unwrap();
        let rows = stored.expect("a stored generation").front.rows;
        let designs = front["designs"].as_array().unwrap();
        assert_eq!(designs.len(), rows.len());
        for (design, row) in designs.iter().zip(&rows) {
            let simulated = problem.report(&row.x).unwrap().tip;
            let served = &design["tip"];
            let bits = |v: &Value| v.as_f64().expect("a number").to_bits();
            assert_eq!(bits(&served["x"]), simulated.x.to_bits(), "{design}");
            assert_eq!(bits(&served["z"]), simulated.z.to_bits(), "{design}");
            assert_eq!(bits(&served["angle_deg"]), simulated.angle_deg.to_bits(), "{design}");
            designs_compared += 1;
        }
    }
    assert!(designs_compared > 0);
    store.close().await;
}

/// A plain front is serialised once per stored generation; the cached body is what a fresh
/// service builds, the latest is still the latest after an earlier one was cached, and another
/// tenant never gets it.
#[tokio::test(flavor = "multi_thread")]
async fn cached_fronts_are_the_built_ones_and_stay_with_their_tenant() {
    use beamopt::http::Tokens;
    use std::sync::Arc;

    let dir = temp_dir("cached-fronts");
    let tokens =
        || Some(Arc::new(Tokens::parse("alice a-token\nbob b-token\n", "tokens").unwrap()));
    let get = |server: &Server, path: String, token: &'static str| {
        let request = client().get(server.url(&path)).bearer_auth(token);
        async move {
            let response = request.send().await.unwrap();
            (response.status().as_u16(), response.bytes().await.unwrap())
        }
    };

    let server = Server::in_process(&dir, |config| config.tokens = tokens());
    let submitted = client()
        .post(server.url("/v1/jobs"))
        .bearer_auth("a-token")
        .json(&small_problem(12, 3))
        .send()
        .await
        .unwrap();
    assert_eq!(submitted.status(), 202);
    let id = submitted.json::<Value>().await.unwrap()["id"].as_str().unwrap().to_string();
    let deadline = std::time::Instant::now() + LONG;
    loop {
        let (_, job) = get(&server, format!("/v1/jobs/{id}"), "a-token").await;
        let job: Value = serde_json::from_slice(&job).unwrap();
        if finished(&job) {
            assert_eq!(job["status"], "succeeded", "{job}");
            break;
        }
        assert!(std::time::Instant::now() < deadline, "the job did not finish: {job}");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }

    let (status, second) =
        get(&server, format!("/v1/jobs/{id}/front?generation=2"), "a-token").await;
    assert_eq!(status, 200);
    let (_, latest) = get(&server, format!("/v1/jobs/{id}/front"), "a-token").await;
    let latest_front: Value = serde_json::from_slice(&latest).unwrap();
    assert_eq!(latest_front["generation"], 3, "the latest, not the generation cached before it");
    let (_, again) = get(&server, format!("/v1/jobs/{id}/front"), "a-token").await;
    assert_eq!(again, latest);
    for path in [format!("/v1/jobs/{id}/front"), format!("/v1/jobs/{id}/front?generation=2")] {
        let (status, body) = get(&server, path.clone(), "b-token").await;
        assert_eq!(status, 404, "{path} for another tenant: {}", String::from_utf8_lossy(&body));
    }
    server.stop().unwrap();

    // A fresh service (nothing cached) builds the same bytes.
    let server = Server::in_process(&dir, |config| {
        config.tokens = tokens();
        config.workers = 0;
    });
    let (_, fresh_second) =
        get(&server, format!("/v1/jobs/{id}/front?generation=2"), "a-token").await;
    let (_, fresh_latest) = get(&server, format!("/v1/jobs/{id}/front"), "a-token").await;
    assert_eq!(fresh_second, second);
    assert_eq!(fresh_latest, latest);
    server.stop().unwrap();
}
