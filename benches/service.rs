//! The service's figures, measured side by side in one run (not a criterion benchmark: each
//! figure is one scenario against the service, started in-process from this optimised build;
//! the command line's figure runs the release binary). Prints a markdown table.
//!
//!     cargo build --release && cargo bench --bench service
//!
//! 1. A job through the service against `beamopt optimize` of the same document (wall time).
//! 2. GET /v1/jobs/{id} and /v1/jobs/{id}/front at 200 requests/s for 20 s while a job keeps
//!    every core busy: p50, p99, and any error (a "database is locked" would show as a 503).
//! 3. Event latency: a generation's completion to its SSE event at the client.
//! 4. POST /v1/simulations of examples/m-shape-design.json, sequentially: p50, p99.
//! 5. Database size of a population-100 × 200-generation job.

use std::process::Command;
use std::time::{Duration, Instant};

use futures_util::StreamExt;
use serde_json::Value;

/// The binary under test: `BEAMOPT_BIN`, or the release build.
fn bin() -> String {
    std::env::var("BEAMOPT_BIN").unwrap_or_else(|_| {
        concat!(env!("CARGO_MANIFEST_DIR"), "/target/release/beamopt").to_string()
    })
}

fn example(name: &str) -> Value {
    let path = format!("{}/examples/{name}", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The service in-process (`beamopt::service::run`, this bench's optimised build) on port 0;
/// stopped when dropped.
struct Server {
    base: String,
    shutdown: tokio_util::sync::CancellationToken,
}

impl Server {
    async fn start(database: &str) -> Self {
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let base = format!("http://{}", listener.local_addr().unwrap());
        let service = beamopt::service::Service::open(beamopt::service::Config::new(database))
            .await
            .expect("the service starts");
        let shutdown = tokio_util::sync::CancellationToken::new();
        tokio::spawn(service.run(listener, shutdown.clone()));
        Self { base, shutdown }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.shutdown.cancel();
    }
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

async fn submit(client: &reqwest::Client, base: &str, document: &Value) -> String {
    let job: Value = client
        .post(format!("{base}/v1/jobs"))
        .json(document)
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    job["id"].as_str().unwrap().to_string()
}

async fn wait_finished(client: &reqwest::Client, base: &str, id: &str) -> Value {
    loop {
        let job: Value =
            client.get(format!("{base}/v1/jobs/{id}")).send().await.unwrap().json().await.unwrap();
        if matches!(job["status"].as_str(), Some("succeeded" | "failed" | "cancelled")) {
            return job;
        }
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
}

fn seconds_between(job: &Value, from: &str, to: &str) -> f64 {
    let parse = |k: &str| chrono::DateTime::parse_from_rfc3339(job[k].as_str().unwrap()).unwrap();
    (parse(to) - parse(from)).num_microseconds().unwrap() as f64 * 1e-6
}

#[tokio::main]
async fn main() {
    let dir = std::env::temp_dir().join(format!("beamopt-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let database = format!("sqlite://{}", dir.join("bench.db").display());
    let server = Server::start(&database).await;
    let base = server.base.clone();
    let client = reqwest::Client::new();
    let mut rows: Vec<(String, String)> = Vec::new();

    // 1. Wall time: the CLI, then the same document through the service.
    let m_shape = example("m-shape.json");
    let started = Instant::now();
    let cli = Command::new(bin())
        .args(["optimize", "examples/m-shape.json", "--json"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(cli.status.success());
    let cli_seconds = started.elapsed().as_secs_f64();
    let started = Instant::now();
    let id = submit(&client, &base, &m_shape).await;
    let job = wait_finished(&client, &base, &id).await;
    let service_seconds = started.elapsed().as_secs_f64();
    rows.push((
        "M-shape (100 × 200), `beamopt optimize` wall time".into(),
        format!("{cli_seconds:.2} s"),
    ));
    rows.push((
        "same document through the service, submit → succeeded".into(),
        format!(
            "{service_seconds:.2} s ({:.3}×; queued → finished {:.2} s)",
            service_seconds / cli_seconds,
            seconds_between(&job, "created_at", "finished_at")
        ),
    ));

    // 5. Storage of that job.
    let size: u64 =
        std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().metadata().unwrap().len()).sum();
    rows.push((
        "database files after that job (SQLite + WAL)".into(),
        format!("{:.2} MB", size as f64 / 1e6),
    ));

    // 2 and 3: a long job keeps the cores busy; readers at 200 requests/s; an SSE client.
    let mut long = m_shape.clone();
    long["algorithm"]["generations"] = 100_000.into();
    let id = submit(&client, &base, &long).await;
    loop {
        let job: Value =
            client.get(format!("{base}/v1/jobs/{id}")).send().await.unwrap().json().await.unwrap();
        if job["progress"]["generation"].as_u64() >= Some(2) {
            break;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let job: Value =
        client.get(format!("{base}/v1/jobs/{id}")).send().await.unwrap().json().await.unwrap();
    let started_at =
        chrono::DateTime::parse_from_rfc3339(job["started_at"].as_str().unwrap()).unwrap();
    let events = {
        let client = client.clone();
        let url = format!("{base}/v1/jobs/{id}/events");
        tokio::spawn(async move {
            let response = client.get(url).header("Last-Event-ID", "2").send().await.unwrap();
            let mut stream = response.bytes_stream();
            let mut buffer = String::new();
            let mut latencies = Vec::new();
            let until = Instant::now() + Duration::from_secs(20);
            while let Some(Ok(chunk)) = stream.next().await {
                buffer.push_str(&String::from_utf8_lossy(&chunk));
                while let Some(end) = buffer.find("\n\n") {
                    let block: String = buffer.drain(..end + 2).collect();
                    if let Some(data) = block.lines().find_map(|l| l.strip_prefix("data: ")) {
                        if block.contains("event: generation") {
                            let data: Value = serde_json::from_str(data).unwrap();
                            let done = started_at
                                + chrono::Duration::microseconds(
                                    (data["elapsed_seconds"].as_f64().unwrap() * 1e6) as i64,
                                );
                            let latency = (chrono::Utc::now() - done.with_timezone(&chrono::Utc))
                                .num_microseconds()
                                .unwrap() as f64
                                * 1e-3;
                            latencies.push(latency);
                        }
                    }
                }
                if Instant::now() > until {
                    break;
                }
            }
            latencies
        })
    };
    let mut latencies = Vec::new();
    let mut errors = 0usize;
    let mut interval = tokio::time::interval(Duration::from_millis(5));
    let mut tasks = Vec::new();
    let until = Instant::now() + Duration::from_secs(20);
    let mut n = 0u64;
    while Instant::now() < until {
        interval.tick().await;
        n += 1;
        let url = if n.is_multiple_of(2) {
            format!("{base}/v1/jobs/{id}")
        } else {
            format!("{base}/v1/jobs/{id}/front")
        };
        let client = client.clone();
        tasks.push(tokio::spawn(async move {
            let sent = Instant::now();
            let response = client.get(url).send().await;
            let ok = match response {
                Ok(r) => r.status().is_success() && r.bytes().await.is_ok(),
                Err(_) => false,
            };
            (sent.elapsed().as_secs_f64() * 1e3, ok)
        }));
    }
    for task in tasks {
        let (ms, ok) = task.await.unwrap();
        latencies.push(ms);
        if !ok {
            errors += 1;
        }
    }
    latencies.sort_by(f64::total_cmp);
    rows.push((
        format!("GET job and front, 200 requests/s for 20 s while a job runs ({} requests, {errors} errors)", latencies.len()),
        format!("p50 {:.2} ms, p99 {:.2} ms", percentile(&latencies, 0.5), percentile(&latencies, 0.99)),
    ));
    let mut event_latencies = events.await.unwrap();
    event_latencies.sort_by(f64::total_cmp);
    rows.push((
        format!("generation done → SSE event at the client ({} events)", event_latencies.len()),
        format!(
            "p50 {:.2} ms, p99 {:.2} ms",
            percentile(&event_latencies, 0.5),
            percentile(&event_latencies, 0.99)
        ),
    ));
    let _ = client.post(format!("{base}/v1/jobs/{id}/cancel")).send().await;
    wait_finished(&client, &base, &id).await;

    // 4. Simulations, one at a time, on idle cores.
    let design = example("m-shape-design.json");
    let mut times = Vec::new();
    for i in 0..600 {
        let sent = Instant::now();
        let response =
            client.post(format!("{base}/v1/simulations")).json(&design).send().await.unwrap();
        assert!(response.status().is_success());
        response.bytes().await.unwrap();
        if i >= 100 {
            times.push(sent.elapsed().as_secs_f64() * 1e3);
        }
    }
    times.sort_by(f64::total_cmp);
    rows.push((
        "POST /v1/simulations of m-shape-design.json (500 sequential requests)".into(),
        format!("p50 {:.2} ms, p99 {:.2} ms", percentile(&times, 0.5), percentile(&times, 0.99)),
    ));

    println!("| measurement | result |\n|---|---|");
    for (what, result) in rows {
        println!("| {what} | {result} |");
    }
    drop(server);
    let _ = std::fs::remove_dir_all(&dir);
}
