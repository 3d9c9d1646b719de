//! The service under abuse: bounded resources, fair sharing between tenants, and malformed
//! input answered 4xx naming what is wrong. Most tests run the application in this process
//! (on 127.0.0.1, port 0) with small limits, so that each bound is reached in a few requests;
//! the metrics one runs the real binary, whose recorder it needs.

use crate::support::common::temp_dir;
use crate::support::server;

use std::sync::Arc;
use std::time::{Duration, Instant};

use beamopt::http::{AppState, ServiceLimits};
use beamopt::jobs::submit::JobLimits;
use serde_json::{json, Value};

const TOKENS: &str = "alice a-token\nbob b-token\n";

struct Service {
    base: String,
    state: AppState,
}

impl Service {
    /// The application on its own SQLite database, without workers: jobs stay queued.
    async fn start(name: &str, limits: ServiceLimits) -> Self {
        let state = server::app_state(&temp_dir(name), TOKENS, limits).await;
        let base = server::serve_app(state.clone()).await;
        Self { base, state }
    }

    fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    fn get(&self, path: &str, token: &str) -> reqwest::RequestBuilder {
        server::client().get(self.url(path)).bearer_auth(token)
    }

    fn post(&self, path: &str, token: &str) -> reqwest::RequestBuilder {
        server::client().post(self.url(path)).bearer_auth(token)
    }

    async fn submit(&self, token: &str, document: &Value) -> Value {
        let response = self.post("/v1/jobs", token).json(document).send().await.unwrap();
        assert_eq!(response.status(), 202);
        response.json().await.unwrap()
    }
}

/// Status, the problem's first field, and the problem.
async fn problem(response: reqwest::Response) -> (u16, String, Value) {
    let status = response.status().as_u16();
    let kind = response.headers()["content-type"].to_str().unwrap().to_string();
    assert_eq!(kind, "application/problem+json", "status {status}");
    let body: Value = response.json().await.unwrap();
    let field = body["errors"][0]["field"].as_str().unwrap_or("").to_string();
    (status, field, body)
}

fn design() -> Value {
    let path = format!("{}/examples/m-shape-design.json", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The case study solved finely and in many steps: tens of seconds, unless stopped.
fn slow_design() -> Value {
    let mut document = design();
    document["solver"] = json!({"preset": "accurate", "elements": 10000, "time_limit_ms": 600000});
    document["scene"]["sequence"] = json!([
        {"ramp": ["tip_force"], "steps": 1},
        {"ramp": ["magnetic_field"], "steps": 10000},
        {"ramp": ["electric_field"], "steps": 10000}
    ]);
    document
}

fn problem_document() -> Value {
    crate::support::common::small_problem(8, 2)
}

/// Polls `done` every 20 ms for at most `limit`.
async fn eventually(limit: Duration, done: impl Fn() -> bool) -> bool {
    let started = Instant::now();
    while started.elapsed() < limit {
        if done() {
            return true;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    done()
}

#[tokio::test(flavor = "multi_thread")]
async fn a_null_solver_gets_the_services_time_limit() {
    let limits = ServiceLimits { simulation_time: Duration::from_millis(1), ..Default::default() };
    let service = Service::start("null-solver", limits).await;
    let mut document = slow_design();
    document["solver"] = Value::Null;
    let response = service.post("/v1/simulations", "a-token").json(&document).send().await.unwrap();
    let (status, _, body) = problem(response).await;
    assert_eq!((status, body["kind"].as_str()), (422, Some("time_limit")), "{body}");
}

#[tokio::test(flavor = "multi_thread")]
async fn the_bearer_scheme_is_case_insensitive() {
    let service = Service::start("bearer", ServiceLimits::default()).await;
    let c = server::client();
    for scheme in ["Bearer", "bearer", "BEARER"] {
        let response = c
            .get(service.url("/v1/jobs"))
            .header("authorization", format!("{scheme} b-token"))
            .send()
            .await
            .unwrap();
        assert_eq!(response.status(), 200, "{scheme}");
    }
    let response = c.get(service.url("/v1/jobs")).header("authorization", "Basic b-token");
    assert_eq!(response.send().await.unwrap().status(), 401);
}

#[tokio::test(flavor = "multi_thread")]
async fn out_of_range_numbers_are_400_naming_the_parameter() {
    let service = Service::start("ranges", ServiceLimits::default()).await;
    let id =
        service.submit("a-token", &problem_document()).await["id"].as_str().unwrap().to_string();
    let huge = u64::MAX.to_string();
    let response = service
        .get(&format!("/v1/jobs/{id}/events"), "a-token")
        .header("Last-Event-ID", &huge)
        .send()
        .await
        .unwrap();
    assert_eq!(problem(response).await.1, "Last-Event-ID");
    for path in [
        format!("/v1/jobs/{id}/front?generation={huge}"),
        format!("/v1/jobs/{id}/front.svg?generation={huge}"),
    ] {
        let response = service.get(&path, "a-token").send().await.unwrap();
        let (status, field, body) = problem(response).await;
        assert_eq!((status, field.as_str()), (400, "generation"), "{path}: {body}");
    }
    for cursor in ["-1", "0", "7", "zz"] {
        let response =
            service.get(&format!("/v1/jobs?cursor={cursor}"), "a-token").send().await.unwrap();
        let (status, field, _) = problem(response).await;
        assert_eq!((status, field.as_str()), (400, "cursor"), "{cursor}");
    }
}

/// Generations are counted from 1 (the OpenAPI document's minimum): `generation=0` on any route
/// that takes one is malformed, a 400 naming `generation`, not a missing generation's 404.
#[tokio::test(flavor = "multi_thread")]
async fn generation_zero_is_400_naming_the_parameter() {
    let service = Service::start("generation-zero", ServiceLimits::default()).await;
    let id =
        service.submit("a-token", &problem_document()).await["id"].as_str().unwrap().to_string();
    for route in [
        "front",
        "front.csv",
        "front.svg",
        "designs/0",
        "designs/0/document",
        "designs/0/shape.svg",
    ] {
        let path = format!("/v1/jobs/{id}/{route}?generation=0");
        let response = service.get(&path, "a-token").send().await.unwrap();
        let (status, field, body) = problem(response).await;
        assert_eq!((status, field.as_str()), (400, "generation"), "{path}: {body}");
        assert!(
            body["errors"][0]["message"].as_str().unwrap_or_default().contains("1 to"),
            "{path}: {body}"
        );
    }
    // Generation 1 is well formed: the queued job has not stored it yet, so it is missing.
    let response = service.get(&format!("/v1/jobs/{id}/front?generation=1"), "a-token");
    assert_eq!(response.send().await.unwrap().status(), 404);
}

#[tokio::test(flavor = "multi_thread")]
async fn duplicate_keys_idempotency_keys_and_path_ids_are_named() {
    let service = Service::start("names", ServiceLimits::default()).await;
    let body = r#"{"algorithm": {"population": 8, "population": 16}}"#;
    let response = service
        .post("/v1/jobs", "a-token")
        .header("content-type", "application/json")
        .body(body)
        .send()
        .await
        .unwrap();
    let (status, field, detail) = problem(response).await;
    assert_eq!((status, field.as_str()), (400, "algorithm.population"), "{detail}");

    for key in ["a\tb".to_string(), "k".repeat(256), "with space".into()] {
        let response = service
            .post("/v1/jobs", "a-token")
            .header("Idempotency-Key", key.as_str())
            .json(&problem_document())
            .send()
            .await
            .unwrap();
        let (status, field, _) = problem(response).await;
        assert_eq!((status, field.as_str()), (400, "Idempotency-Key"), "{key:?}");
    }
    let response = service.get("/v1/jobs/%ff", "a-token").send().await.unwrap();
    let (status, field, _) = problem(response).await;
    assert_eq!((status, field.as_str()), (400, "id"));
}

#[tokio::test(flavor = "multi_thread")]
async fn one_label_rule_for_jobs_and_studies() {
    let service = Service::start("labels", ServiceLimits::default()).await;
    let long = "x".repeat(201);
    for path in ["/v1/jobs", "/v1/studies/accuracy?quick=true"] {
        let document = if path == "/v1/jobs" { problem_document() } else { design() };
        let join = if path.contains('?') { '&' } else { '?' };
        for label in [long.as_str(), "a%00b", "caf%FF"] {
            let url = format!("{path}{join}label={label}");
            let response = service.post(&url, "a-token").json(&document).send().await.unwrap();
            let (status, field, body) = problem(response).await;
            assert_eq!((status, field.as_str()), (400, "label"), "{url}: {body}");
        }
        let url = format!("{path}{join}label=r%C3%A9sum%C3%A9%201");
        let response = service.post(&url, "a-token").json(&document).send().await.unwrap();
        assert_eq!(response.status(), 202);
        let job: Value = response.json().await.unwrap();
        assert_eq!(job["label"], "résumé 1");
    }
}

#[tokio::test(flavor = "multi_thread")]
async fn cursors_are_opaque_and_belong_to_their_tenant() {
    let service = Service::start("cursors", ServiceLimits::default()).await;
    let mut ids = Vec::new();
    for _ in 0..3 {
        ids.push(service.submit("a-token", &problem_document()).await["id"].clone());
    }
    // Bob's jobs move the global sequence between Alice's.
    service.submit("b-token", &problem_document()).await;
    let mut seen = Vec::new();
    let mut cursors = Vec::new();
    let mut path = "/v1/jobs?limit=1".to_string();
    loop {
        let page: Value = service.get(&path, "a-token").send().await.unwrap().json().await.unwrap();
        seen.extend(page["jobs"].as_array().unwrap().iter().map(|j| j["id"].clone()));
        match page["next_cursor"].as_str() {
            Some(cursor) => {
                assert!(cursor.parse::<i64>().is_err(), "not a number: {cursor}");
                cursors.push(cursor.to_string());
                path = format!("/v1/jobs?limit=1&cursor={cursor}");
            }
            None => break,
        }
    }
    ids.reverse();
    assert_eq!(seen, ids, "every job once, newest first");
    let bobs = service.get(&format!("/v1/jobs?cursor={}", cursors[0]), "b-token");
    assert_eq!(problem(bobs.send().await.unwrap()).await.1, "cursor");
}

#[tokio::test(flavor = "multi_thread")]
async fn a_full_queue_is_429_with_retry_after() {
    let limits = ServiceLimits {
        jobs: JobLimits { queued_per_tenant: 1, ..Default::default() },
        ..Default::default()
    };
    let service = Service::start("queue", limits).await;
    service.submit("a-token", &problem_document()).await;
    for path in ["/v1/jobs", "/v1/studies/accuracy?quick=true"] {
        let document = if path == "/v1/jobs" { problem_document() } else { design() };
        let response = service.post(path, "a-token").json(&document).send().await.unwrap();
        let retry_after = response.headers().get("retry-after").cloned();
        let (status, _, body) = problem(response).await;
        assert_eq!(status, 429, "{path}: {body}");
        assert!(retry_after.unwrap().to_str().unwrap().parse::<u64>().unwrap() > 0);
    }
    // Bob's queue is his own.
    service.submit("b-token", &problem_document()).await;
}

#[tokio::test(flavor = "multi_thread")]
async fn responses_carry_security_headers_and_bounded_request_ids() {
    let service = Service::start("headers", ServiceLimits::default()).await;
    for path in ["/", "/v1/jobs", "/no/such/page"] {
        let response = service.get(path, "a-token").send().await.unwrap();
        let headers = response.headers();
        assert!(
            headers["content-security-policy"].to_str().unwrap().contains("frame-ancestors 'none'"),
            "{path}"
        );
        assert_eq!(headers["x-content-type-options"], "nosniff", "{path}");
    }
    let kept = service.get("/healthz", "a-token").header("x-request-id", "trace-42.a:b/c");
    assert_eq!(kept.send().await.unwrap().headers()["x-request-id"], "trace-42.a:b/c");
    for junk in ["x".repeat(65), "a b".into(), "<script>".into()] {
        let response =
            service.get("/healthz", "a-token").header("x-request-id", junk.as_str()).send().await;
        let id = response.unwrap().headers()["x-request-id"].to_str().unwrap().to_string();
        assert!(id != junk && id.len() <= 64, "{junk:?} became {id:?}");
    }
}

#[tokio::test(flavor = "multi_thread")]
async fn junk_methods_share_one_metric_label() {
    let dir = temp_dir("methods");
    let server = server::Server::start(&dir, &["--workers", "0"]);
    let c = server::client();
    let junk: Vec<String> = (0..40).map(|i| format!("JUNK{i}X")).collect();
    for method in &junk {
        let method = reqwest::Method::from_bytes(method.as_bytes()).unwrap();
        c.request(method, server.url("/v1/jobs")).send().await.unwrap();
    }
    let metrics = c.get(server.url("/metrics")).send().await.unwrap().text().await.unwrap();
    for method in &junk {
        assert!(!metrics.contains(method.as_str()), "{method} is a label");
    }
    assert!(metrics.contains("method=\"other\""), "{metrics}");
}

#[tokio::test(flavor = "multi_thread")]
async fn open_streams_are_capped_per_tenant_and_end_with_their_clients() {
    let limits = ServiceLimits { streams_per_tenant: 2, ..Default::default() };
    let service = Service::start("streams", limits).await;
    let id =
        service.submit("a-token", &problem_document()).await["id"].as_str().unwrap().to_string();
    let events = format!("/v1/jobs/{id}/events");
    for _round in 0..3 {
        let one = service.get(&events, "a-token").send().await.unwrap();
        let two = service.get(&events, "a-token").send().await.unwrap();
        assert_eq!((one.status().as_u16(), two.status().as_u16()), (200, 200));
        let third = service.get(&events, "a-token").send().await.unwrap();
        assert!(third.headers().contains_key("retry-after"));
        assert_eq!(problem(third).await.0, 429);
        let bobs = service.get(&events, "b-token").send().await.unwrap();
        assert_eq!(bobs.status(), 404, "Bob's cap is his own, and the job is Alice's");
        drop((one, two));
        let streams = service.state.admission.streams.clone();
        assert!(
            eventually(Duration::from_secs(10), || streams.in_use() == 0).await,
            "the streams end when their clients go ({} still open)",
            streams.in_use()
        );
    }
}

/// `(event, data)` of every event of a stream until the server closes it.
async fn read_events(response: reqwest::Response) -> Vec<(String, String)> {
    let text = response.text().await.unwrap();
    text.split("\n\n")
        .filter(|block| !block.trim().is_empty())
        .map(|block| {
            let field = |name: &str| {
                block.lines().find_map(|l| l.strip_prefix(&format!("{name}:"))).map(str::trim)
            };
            match field("event") {
                Some(event) => (event.to_string(), field("data").unwrap_or("").to_string()),
                None => (":".into(), block.trim().to_string()),
            }
        })
        .collect()
}

#[tokio::test(flavor = "multi_thread")]
async fn a_stream_ends_with_end_when_its_job_is_cancelled_and_deleted() {
    let service = Service::start("cancel-delete", ServiceLimits::default()).await;
    for _ in 0..20 {
        let id = service.submit("a-token", &problem_document()).await["id"]
            .as_str()
            .unwrap()
            .to_string();
        let stream = service.get(&format!("/v1/jobs/{id}/events"), "a-token").send().await.unwrap();
        let cancel = service.post(&format!("/v1/jobs/{id}/cancel"), "a-token").send().await;
        assert_eq!(cancel.unwrap().status(), 202);
        let delete = server::client()
            .delete(service.url(&format!("/v1/jobs/{id}")))
            .bearer_auth("a-token")
            .send()
            .await
            .unwrap();
        assert_eq!(delete.status(), 204);
        let events = tokio::time::timeout(Duration::from_secs(20), read_events(stream)).await;
        let events = events.expect("the stream ends");
        assert_eq!(events.last().map(|e| e.0.as_str()), Some("end"), "{events:?}");
    }
}

#[tokio::test(flavor = "multi_thread")]
async fn lean_streams_send_summaries_without_fronts() {
    let dir = temp_dir("lean");
    let server = server::Server::start(&dir, &[]);
    let (status, job) =
        server::post_json(&server.url("/v1/jobs"), &crate::support::common::small_problem(12, 4))
            .await;
    assert_eq!(status, 202, "{job}");
    let id = job["id"].as_str().unwrap();
    server::wait_for(&server, id, Duration::from_secs(120), server::finished).await;
    let c = server::client();
    let events_url = server.url(&format!("/v1/jobs/{id}/events"));
    let lean = read_events(c.get(format!("{events_url}?front=none")).send().await.unwrap()).await;
    let full = read_events(c.get(&events_url).send().await.unwrap()).await;
    let generations = |events: &[(String, String)]| -> Vec<Value> {
        events
            .iter()
            .filter(|e| e.0 == "generation")
            .map(|e| serde_json::from_str(&e.1).unwrap())
            .collect()
    };
    let (lean_generations, full_generations) = (generations(&lean), generations(&full));
    assert_eq!(lean_generations.len(), 4);
    assert_eq!(lean.last().unwrap().0, "end");
    for (summary, whole) in lean_generations.iter().zip(&full_generations) {
        assert!(summary.get("front").is_none(), "{summary}");
        assert_eq!(summary["generation"], whole["generation"]);
        assert_eq!(summary["hypervolume"], whole["hypervolume"]);
        assert_eq!(
            summary["front_size"].as_u64(),
            Some(whole["front"].as_array().unwrap().len() as u64)
        );
    }
    let lean_bytes: usize = lean.iter().map(|e| e.1.len()).sum();
    let full_bytes: usize = full.iter().map(|e| e.1.len()).sum();
    println!("events of a 12 x 4 job: {lean_bytes} bytes lean, {full_bytes} bytes with fronts");
    let response = c.get(format!("{events_url}?front=some")).send().await.unwrap();
    assert_eq!(problem(response).await.1, "front");
}

#[tokio::test(flavor = "multi_thread")]
async fn one_tenants_flood_of_simulations_leaves_another_tenant_answered() {
    let limits = ServiceLimits {
        simulations_per_tenant: 2,
        simulations_total: 4,
        simulation_time: Duration::from_secs(600),
        ..Default::default()
    };
    let service = Arc::new(Service::start("flood", limits).await);
    // Alice floods: six slow simulations at once; two are admitted, the others refused at once.
    let mut flood = Vec::new();
    for _ in 0..6 {
        let service = service.clone();
        flood.push(tokio::spawn(async move {
            let started = Instant::now();
            let response =
                service.post("/v1/simulations", "a-token").json(&slow_design()).send().await;
            (
                response.map(|r| (r.status().as_u16(), r.headers().contains_key("retry-after"))),
                started.elapsed(),
            )
        }));
    }
    let simulations = service.state.admission.simulations.clone();
    assert!(eventually(Duration::from_secs(20), || simulations.in_use() == 2).await);
    let answered = || flood.iter().filter(|task| task.is_finished()).count();
    assert!(eventually(Duration::from_secs(20), || answered() >= 4).await);
    let (refused, running): (Vec<_>, Vec<_>) = flood.into_iter().partition(|t| t.is_finished());
    assert_eq!(refused.len(), 4, "beyond Alice's two places");
    for task in refused {
        let (answer, waited) = task.await.unwrap();
        assert_eq!(answer.unwrap(), (429, true), "429 with Retry-After");
        println!("a refused simulation answered after {waited:?}");
    }
    // Bob's small simulation and his reads answer while Alice's run.
    for _ in 0..3 {
        let started = Instant::now();
        let response = service.post("/v1/simulations", "b-token").json(&design()).send().await;
        assert_eq!(response.unwrap().status(), 200);
        let simulated = started.elapsed();
        let started = Instant::now();
        assert_eq!(service.get("/v1/jobs", "b-token").send().await.unwrap().status(), 200);
        println!(
            "while Alice floods: Bob's simulation {simulated:?}, his list {:?}",
            started.elapsed()
        );
    }
    assert_eq!(simulations.in_use(), 2, "Alice's two are still running");
    for task in running {
        task.abort();
    }
}

#[tokio::test(flavor = "multi_thread")]
async fn an_abandoned_simulation_stops_and_gives_its_place_back() {
    let limits = ServiceLimits {
        simulations_per_tenant: 1,
        simulation_time: Duration::from_secs(600),
        ..Default::default()
    };
    let service = Service::start("abandoned", limits).await;
    let simulations = service.state.admission.simulations.clone();
    let client = reqwest::Client::builder().timeout(Duration::from_millis(500)).build().unwrap();
    let abandoned = client
        .post(service.url("/v1/simulations"))
        .bearer_auth("a-token")
        .json(&slow_design())
        .send()
        .await;
    assert!(abandoned.is_err(), "the client gave up waiting");
    let started = Instant::now();
    assert!(
        eventually(Duration::from_secs(30), || simulations.in_use() == 0).await,
        "the solve stopped when its request was dropped"
    );
    println!("the abandoned simulation stopped {:?} after its client left", started.elapsed());
    let response = service.post("/v1/simulations", "a-token").json(&design()).send().await;
    assert_eq!(response.unwrap().status(), 200);
}

#[tokio::test(flavor = "multi_thread")]
async fn a_tenants_jobs_together_fit_its_storage_quota() {
    let limits = ServiceLimits { storage_per_tenant: 8 << 20, ..Default::default() };
    let service = Service::start("tenant-storage", limits).await;
    // 100 designs × 200 generations project about 5 MB: one fits Alice's 8 MiB, two do not.
    let paper = crate::support::common::small_problem(100, 200);
    let first = service.submit("a-token", &paper).await;
    let response = service.post("/v1/jobs", "a-token").json(&paper).send().await.unwrap();
    let (status, field, body) = problem(response).await;
    assert_eq!((status, field.as_str()), (422, "(storage)"), "{body}");
    assert!(body["detail"].as_str().unwrap().contains("--max-tenant-storage-mb"), "{body}");
    // Bob's quota is his own; deleting Alice's job frees hers.
    service.submit("b-token", &paper).await;
    let job = |suffix: &str| format!("/v1/jobs/{}{suffix}", first["id"].as_str().unwrap());
    let cancelled = service.post(&job("/cancel"), "a-token").send().await.unwrap();
    assert_eq!(cancelled.status(), 202);
    let deleted = server::client().delete(service.url(&job(""))).bearer_auth("a-token");
    assert_eq!(deleted.send().await.unwrap().status(), 204);
    service.submit("a-token", &paper).await;
}

#[tokio::test(flavor = "multi_thread")]
async fn a_job_is_admitted_only_if_its_projected_storage_fits() {
    let limits = ServiceLimits { storage_per_job: 1 << 20, ..Default::default() };
    let service = Service::start("storage", limits).await;
    service.submit("a-token", &problem_document()).await;
    // 100 designs × 200 generations project about 5 MB: over this service's 1 MiB.
    let paper = crate::support::common::small_problem(100, 200);
    let response = service.post("/v1/jobs", "a-token").json(&paper).send().await.unwrap();
    let (status, field, body) = problem(response).await;
    assert_eq!((status, field.as_str()), (422, "(storage)"), "{body}");
    assert!(body["detail"].as_str().unwrap().contains("--max-job-storage-mb"), "{body}");
    // With the default bound the paper's job fits and the issue's 10⁸-evaluation one does not.
    let service = Service::start("storage-default", ServiceLimits::default()).await;
    service.submit("a-token", &paper).await;
    let huge = crate::support::common::small_problem(10_000, 10_000);
    let response = service.post("/v1/jobs", "a-token").json(&huge).send().await.unwrap();
    let (status, field, body) = problem(response).await;
    assert_eq!((status, field.as_str()), (422, "(storage)"), "{body}");
}
