//! The service's figures, measured side by side in one run (not a criterion benchmark: each
//! figure is one scenario against the service, started in-process from this optimised build on
//! its own async runtime; the command line's figures run the release binary). Prints a markdown
//! table and asserts no timing.
//!
//!     cargo build --release && cargo bench --bench service
//!
//! 1. The paper's job (examples/m-shape.json, 100 × 200) through `beamopt optimize` and through
//!    the service, alternating, wall time; the database after one such job.
//! 2. The same document at population 10,000 and a few generations: evaluations per second of
//!    the command line and of the service, alternating.
//! 3. Event streams of those finished jobs: bytes per generation of the default stream and of
//!    `?front=none`.
//! 4. Reads while a job keeps every core busy, at population 100 and at 10,000: GET job, front
//!    and generations, each at 100 requests/s for 10 s, rate-paced (a request goes out at its
//!    time whatever the answers before it; those sent late are counted), with the simulations
//!    the reads cost; during the population-100 reads, the latency of each generation's event.
//!    Front and generations are read with the API's read caches off (every read of a new front
//!    waits for its build; every history read whole) and on, alternating, twice each.
//! 5. POST /v1/simulations of examples/m-shape-design.json, sequentially: p50, p99.
//!
//! `BEAMOPT_BENCH_SCENARIOS` runs only the scenarios it lists, by number (`1,2`: the two
//! throughput comparisons; 3 needs 1 and 2). `BEAMOPT_BENCH_BASELINE=PATH` adds, in each round of
//! 1 and 2, a run through `PATH serve` (another build, e.g. main's, on its own database), so that
//! a change's before and after are measured side by side, alternating, in one run.
//! `BEAMOPT_BENCH_ROUNDS=N` runs N rounds of 1 and of 2 (default 3 and 2). The in-process
//! service's job threads take `BEAMOPT_BENCH_JOB_NICENESS` (nice steps) and
//! `BEAMOPT_BENCH_JOB_SLICE_MS` (their time slice; 0 for the kernel's) instead of the defaults.

use std::process::Command;
use std::sync::Arc;
use std::time::{Duration, Instant};

use beamopt::http::{FrontBodies, GenerationHistories};
use beamopt::jobs::designs::DesignCache;
use futures_util::StreamExt;
use serde_json::Value;

/// Rounds of each side-by-side wall-time comparison (command line, then service, per round), and
/// of the large job's (at most 2); `BEAMOPT_BENCH_ROUNDS` sets both.
fn rounds() -> (usize, usize) {
    match std::env::var("BEAMOPT_BENCH_ROUNDS") {
        Ok(n) => {
            let n = n.parse().expect("BEAMOPT_BENCH_ROUNDS: a number of rounds");
            (n, n)
        }
        Err(_) => (3, 2),
    }
}
/// The large job: population and generations (the initial population included).
const LARGE_POPULATION: u64 = 10_000;
const LARGE_GENERATIONS: u64 = 5;
/// Each read scenario: this many requests a second, for this long.
const READ_RATE: f64 = 100.0;
const READ_WINDOW: Duration = Duration::from_secs(10);
/// A request sent more than this after its scheduled time counts as late.
const LATE: Duration = Duration::from_millis(2);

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

/// Whether scenario `n` runs (`BEAMOPT_BENCH_SCENARIOS`; every one without it).
fn scenario(n: u32) -> bool {
    match std::env::var("BEAMOPT_BENCH_SCENARIOS") {
        Ok(list) => list.split(',').any(|s| s.trim() == n.to_string()),
        Err(_) => true,
    }
}

/// `PATH serve` of `BEAMOPT_BENCH_BASELINE` on a free port and a database of its own, as a
/// subprocess; killed when dropped.
struct BaselineServer {
    base: String,
    child: std::process::Child,
}

impl BaselineServer {
    fn start(bin: &str, dir: &std::path::Path) -> Self {
        let port = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
        // A directory of its own: the bench measures the size of the files in `dir`.
        let dir = dir.join("baseline");
        std::fs::create_dir_all(&dir).unwrap();
        let database = format!("sqlite://{}", dir.join("baseline.db").display());
        let child = Command::new(bin)
            .args(["serve", "--allow-open", "--bind", &format!("127.0.0.1:{port}")])
            .args(["--database-url", &database])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("the baseline binary starts");
        let base = format!("http://127.0.0.1:{port}");
        let started = Instant::now();
        while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
            assert!(started.elapsed() < Duration::from_secs(60), "the baseline never listened");
            std::thread::sleep(Duration::from_millis(50));
        }
        Self { base, child }
    }
}

impl Drop for BaselineServer {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The service (`beamopt::service`, this bench's optimised build) on port 0, on a runtime and
/// thread of its own, as `beamopt serve` runs it, so that the load generator (this bench's
/// single-threaded runtime) never waits behind the server's tasks; stopped when dropped.
struct Server {
    base: String,
    /// The cache the API reads designs through: its count of simulations is what reads cost.
    designs: Arc<DesignCache>,
    /// The API's read caches, to turn off and on between read scenarios.
    front_bodies: Arc<FrontBodies>,
    generation_histories: Arc<GenerationHistories>,
    shutdown: tokio_util::sync::CancellationToken,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Server {
    fn start(database: &str) -> Self {
        let designs = Arc::new(DesignCache::default());
        let front_bodies = Arc::new(FrontBodies::default());
        let generation_histories = Arc::new(GenerationHistories::default());
        let shutdown = tokio_util::sync::CancellationToken::new();
        let (send_base, base) = std::sync::mpsc::channel();
        let mut config = beamopt::service::Config::new(database);
        // As `beamopt serve` runs: a pool of every core whose threads yield to the API's
        // (`BEAMOPT_BENCH_JOB_NICENESS`: nice steps instead of the default).
        config.worker.threads = Some(std::thread::available_parallelism().unwrap().get());
        if let Ok(steps) = std::env::var("BEAMOPT_BENCH_JOB_NICENESS") {
            config.worker.job_niceness = steps.parse().expect("BEAMOPT_BENCH_JOB_NICENESS: 0-19");
        }
        // `BEAMOPT_BENCH_JOB_SLICE_MS`: the job threads' time slice, 0 for the kernel's own.
        if let Ok(ms) = std::env::var("BEAMOPT_BENCH_JOB_SLICE_MS") {
            let ms: u64 = ms.parse().expect("BEAMOPT_BENCH_JOB_SLICE_MS: milliseconds");
            config.worker.job_time_slice = (ms > 0).then(|| Duration::from_millis(ms));
        }
        config.designs = designs.clone();
        config.front_bodies = front_bodies.clone();
        config.generation_histories = generation_histories.clone();
        let stop = shutdown.clone();
        let thread = std::thread::spawn(move || {
            let runtime = tokio::runtime::Builder::new_multi_thread()
                .enable_all()
                .thread_name("beamopt-http")
                .build()
                .unwrap();
            runtime.block_on(async move {
                let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
                let address = listener.local_addr().unwrap();
                let service =
                    beamopt::service::Service::open(config).await.expect("the service starts");
                send_base.send(format!("http://{address}")).unwrap();
                service.run(listener, stop).await.expect("the service runs");
            });
        });
        let base = base.recv().expect("the service starts");
        Self { base, designs, front_bodies, generation_histories, shutdown, thread: Some(thread) }
    }

    /// Off: a running job's new front is waited for, a history read whole (as before the
    /// caches of both).
    fn set_read_caches(&self, on: bool) {
        self.front_bodies.set_serve_earlier_while_building(on);
        self.generation_histories.set_enabled(on);
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.shutdown.cancel();
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

fn median(values: &[f64]) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    percentile(&sorted, 0.5)
}

/// `median (min–max)` of a few runs.
fn spread(values: &[f64], digits: usize, unit: &str) -> String {
    let min = values.iter().copied().fold(f64::INFINITY, f64::min);
    let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    format!("{:.digits$}{unit} ({min:.digits$}–{max:.digits$})", median(values))
}

fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|l| l.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".into())
}

async fn get_json(client: &reqwest::Client, url: &str) -> Value {
    client.get(url).send().await.unwrap().json().await.unwrap()
}

async fn submit(client: &reqwest::Client, base: &str, document: &Value) -> String {
    let response = client.post(format!("{base}/v1/jobs")).json(document).send().await.unwrap();
    assert!(response.status().is_success(), "submitting: {}", response.text().await.unwrap());
    let job: Value = response.json().await.unwrap();
    job["id"].as_str().unwrap().to_string()
}

/// Polls the job until it ends, every 25 ms: often enough, yet cheap for the service, whose
/// cores the job being timed needs (the time a job ends is its `finished_at`, not the poll's).
async fn wait_finished(client: &reqwest::Client, base: &str, id: &str) -> Value {
    loop {
        let job = get_json(client, &format!("{base}/v1/jobs/{id}")).await;
        if matches!(job["status"].as_str(), Some("succeeded" | "failed" | "cancelled")) {
            return job;
        }
        tokio::time::sleep(Duration::from_millis(25)).await;
    }
}

/// Waits until the job has stored generation `generation`.
async fn wait_generation(client: &reqwest::Client, base: &str, id: &str, generation: u64) {
    loop {
        let job = get_json(client, &format!("{base}/v1/jobs/{id}")).await;
        if job["progress"]["generation"].as_u64() >= Some(generation) {
            return;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

fn seconds_between(job: &Value, from: &str, to: &str) -> f64 {
    let parse = |k: &str| chrono::DateTime::parse_from_rfc3339(job[k].as_str().unwrap()).unwrap();
    (parse(to) - parse(from)).num_microseconds().unwrap() as f64 * 1e-6
}

/// One `beamopt optimize --json` of `document`: wall seconds and the result document.
fn cli_run(document: &Value) -> (f64, Value) {
    let path = std::env::temp_dir().join(format!("beamopt-bench-{}.json", std::process::id()));
    std::fs::write(&path, document.to_string()).unwrap();
    let started = Instant::now();
    let cli = Command::new(bin()).arg("optimize").arg(&path).arg("--json").output().unwrap();
    let seconds = started.elapsed().as_secs_f64();
    assert!(cli.status.success(), "{}", String::from_utf8_lossy(&cli.stderr));
    let _ = std::fs::remove_file(&path);
    (seconds, serde_json::from_slice(&cli.stdout).unwrap())
}

/// One run of `document` through the service: seconds from sending the submission to the job's
/// `finished_at` (the bench and the service share this process's clock), the job and its result.
async fn service_run(client: &reqwest::Client, base: &str, document: &Value) -> ServiceRun {
    let submitted = chrono::Utc::now();
    let id = submit(client, base, document).await;
    let job = wait_finished(client, base, &id).await;
    assert_eq!(job["status"], "succeeded", "{job}");
    let finished = chrono::DateTime::parse_from_rfc3339(job["finished_at"].as_str().unwrap());
    let seconds = (finished.unwrap().with_timezone(&chrono::Utc) - submitted)
        .num_microseconds()
        .unwrap() as f64
        * 1e-6;
    let result = get_json(client, &format!("{base}/v1/jobs/{id}/result")).await;
    ServiceRun { id, seconds, job, result }
}

struct ServiceRun {
    id: String,
    seconds: f64,
    job: Value,
    result: Value,
}

/// What a rate-paced load measured.
struct Load {
    /// Milliseconds from sending to the whole answer read, sorted.
    latencies: Vec<f64>,
    errors: usize,
    /// Requests sent more than [`LATE`] after their scheduled time, and the worst delay.
    late: usize,
    worst_delay_ms: f64,
    /// Mean size of an answer's body.
    mean_bytes: f64,
    /// Designs the service simulated meanwhile.
    simulations: u64,
}

/// GETs `url` `rate` times a second for `window`: request n goes out at start + n / rate,
/// whether or not the answers before it came back, so that a slow answer does not lower the
/// load; a request the generator itself sent late is counted, not hidden.
async fn load(client: &reqwest::Client, server: &Server, url: &str, rate: f64) -> Load {
    let period = Duration::from_secs_f64(1.0 / rate);
    let count = (READ_WINDOW.as_secs_f64() * rate).round() as u32;
    let simulations = server.designs.simulations();
    let start = tokio::time::Instant::now();
    let (mut late, mut worst_delay) = (0usize, Duration::ZERO);
    let mut tasks = Vec::with_capacity(count as usize);
    for n in 0..count {
        let scheduled = start + period * n;
        tokio::time::sleep_until(scheduled).await;
        let delay = scheduled.elapsed();
        if delay > LATE {
            late += 1;
        }
        worst_delay = worst_delay.max(delay);
        let (client, url) = (client.clone(), url.to_string());
        tasks.push(tokio::spawn(async move {
            let sent = Instant::now();
            let body = match client.get(url).send().await {
                Ok(r) if r.status().is_success() => r.bytes().await.ok().map(|b| b.len()),
                _ => None,
            };
            (sent.elapsed().as_secs_f64() * 1e3, body)
        }));
    }
    let (mut latencies, mut errors, mut bytes) = (Vec::new(), 0usize, 0usize);
    for task in tasks {
        let (ms, body) = task.await.unwrap();
        latencies.push(ms);
        match body {
            Some(b) => bytes += b,
            None => errors += 1,
        }
    }
    latencies.sort_by(f64::total_cmp);
    let answered = (latencies.len() - errors).max(1);
    Load {
        mean_bytes: bytes as f64 / answered as f64,
        latencies,
        errors,
        late,
        worst_delay_ms: worst_delay.as_secs_f64() * 1e3,
        simulations: server.designs.simulations() - simulations,
    }
}

impl Load {
    fn row(&self, what: &str) -> (String, String) {
        (
            format!(
                "{what} ({} requests, {} errors, {} sent > {} ms late, worst {:.1} ms; \
                 answer {:.1} KB; {} simulations)",
                self.latencies.len(),
                self.errors,
                self.late,
                LATE.as_millis(),
                self.worst_delay_ms,
                self.mean_bytes / 1e3,
                self.simulations,
            ),
            format!(
                "p50 {:.2} ms, p99 {:.2} ms, max {:.2} ms",
                percentile(&self.latencies, 0.5),
                percentile(&self.latencies, 0.99),
                self.latencies.last().copied().unwrap_or(f64::NAN)
            ),
        )
    }
}

/// A finished job's event stream read to its end: generation events and their bytes, and the
/// whole stream's bytes.
async fn stream_size(client: &reqwest::Client, url: &str) -> (usize, usize, usize) {
    let response = client.get(url).send().await.unwrap();
    assert!(response.status().is_success());
    let mut stream = response.bytes_stream();
    let mut buffer = Vec::new();
    while let Some(chunk) = stream.next().await {
        buffer.extend_from_slice(&chunk.unwrap());
    }
    let text = String::from_utf8(buffer).unwrap();
    let (mut events, mut event_bytes) = (0, 0);
    for block in text.split_inclusive("\n\n") {
        if block.lines().any(|l| l == "event: generation") {
            events += 1;
            event_bytes += block.len();
        }
    }
    (events, event_bytes, text.len())
}

async fn stream_rows(
    client: &reqwest::Client,
    base: &str,
    id: &str,
    what: &str,
    rows: &mut Vec<(String, String)>,
) {
    let url = format!("{base}/v1/jobs/{id}/events");
    let (events, full, full_total) = stream_size(client, &url).await;
    let (lean_events, lean, lean_total) = stream_size(client, &format!("{url}?front=none")).await;
    assert_eq!(events, lean_events, "both streams carry every generation");
    let per = |bytes: usize| bytes as f64 / events.max(1) as f64;
    rows.push((
        format!("{what}: GET events, finished job ({events} generation events)"),
        format!(
            "default {:.1} KB per generation ({:.2} MB in all); `?front=none` {:.0} B per \
             generation ({:.1} KB in all); {:.0}× smaller",
            per(full) / 1e3,
            full_total as f64 / 1e6,
            per(lean),
            lean_total as f64 / 1e3,
            per(full) / per(lean)
        ),
    ));
}

/// Generation done → its SSE event at the client, for `window` (`started_at` is the job's).
async fn event_latencies(
    client: reqwest::Client,
    url: String,
    started_at: chrono::DateTime<chrono::FixedOffset>,
    window: Duration,
) -> Vec<f64> {
    let response = client.get(url).header("Last-Event-ID", "2").send().await.unwrap();
    let mut stream = response.bytes_stream();
    let mut buffer = String::new();
    let mut latencies = Vec::new();
    let until = Instant::now() + window;
    while let Some(Ok(chunk)) = stream.next().await {
        buffer.push_str(&String::from_utf8_lossy(&chunk));
        while let Some(end) = buffer.find("\n\n") {
            let block: String = buffer.drain(..end + 2).collect();
            if !block.contains("event: generation") {
                continue;
            }
            if let Some(data) = block.lines().find_map(|l| l.strip_prefix("data: ")) {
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
        if Instant::now() > until {
            break;
        }
    }
    latencies
}

/// GET job, front and generations of a running job that keeps every core busy, one after the
/// other, each at [`READ_RATE`] for [`READ_WINDOW`]; then the job is cancelled.
async fn reads_while_running(
    client: &reqwest::Client,
    server: &Server,
    document: &Value,
    what: &str,
    with_events: bool,
    rows: &mut Vec<(String, String)>,
) {
    let base = &server.base;
    let id = submit(client, base, document).await;
    wait_generation(client, base, &id, 2).await;
    let job = get_json(client, &format!("{base}/v1/jobs/{id}")).await;
    let started_at =
        chrono::DateTime::parse_from_rfc3339(job["started_at"].as_str().unwrap()).unwrap();
    let events = with_events.then(|| {
        tokio::spawn(event_latencies(
            client.clone(),
            format!("{base}/v1/jobs/{id}/events"),
            started_at,
            READ_WINDOW * 3,
        ))
    });
    let load_before = load_average();
    for endpoint in ["", "/front", "/generations"] {
        let url = format!("{base}/v1/jobs/{id}{endpoint}");
        let caches: &[Option<bool>] = match endpoint {
            "" => &[None],
            _ => &[Some(false), Some(true), Some(false), Some(true)],
        };
        for &on in caches {
            if let Some(on) = on {
                server.set_read_caches(on);
            }
            let measured = load(client, server, &url, READ_RATE).await;
            let caches = match on {
                None => String::new(),
                Some(on) => format!(", read caches {}", if on { "on" } else { "off" }),
            };
            rows.push(measured.row(&format!(
                "GET {{id}}{endpoint} at {READ_RATE} requests/s for {} s while {what} runs{caches}",
                READ_WINDOW.as_secs()
            )));
        }
    }
    server.set_read_caches(true);
    if let Some(events) = events {
        let mut latencies = events.await.unwrap();
        latencies.sort_by(f64::total_cmp);
        rows.push((
            format!(
                "generation done → SSE event at the client, {what} ({} events)",
                latencies.len()
            ),
            format!(
                "p50 {:.2} ms, p99 {:.2} ms",
                percentile(&latencies, 0.5),
                percentile(&latencies, 0.99)
            ),
        ));
    }
    let _ = client.post(format!("{base}/v1/jobs/{id}/cancel")).send().await;
    let job = wait_finished(client, base, &id).await;
    rows.push((
        format!("{what}: generations stored while read; load average before, after"),
        format!("{} generations; {load_before}; {}", job["progress"]["generation"], load_average()),
    ));
}

/// Scenario 4: reads while an M-shape job runs, at population 100 and at 10,000.
async fn reads_while_jobs_run(
    client: &reqwest::Client,
    server: &Server,
    m_shape: &Value,
    rows: &mut Vec<(String, String)>,
) {
    let mut long = m_shape.clone();
    // Long enough to outlast the reads; small enough for the tenant's storage quota.
    long["algorithm"]["generations"] = 20_000.into();
    reads_while_running(client, server, &long, "an M-shape 100 job", true, rows).await;
    let mut long = m_shape.clone();
    long["algorithm"]["population"] = LARGE_POPULATION.into();
    long["algorithm"]["generations"] = 100.into();
    let what = format!("an M-shape {LARGE_POPULATION} job");
    reads_while_running(client, server, &long, &what, false, rows).await;
}

fn print_table(rows: Vec<(String, String)>) {
    println!("| measurement | result |\n|---|---|");
    for (what, result) in rows {
        println!("| {what} | {result} |");
    }
}

#[tokio::main(flavor = "current_thread")]
async fn main() {
    let dir = std::env::temp_dir().join(format!("beamopt-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let database = format!("sqlite://{}", dir.join("bench.db").display());
    let server = Server::start(&database);
    let base = server.base.clone();
    // The service closes a keep-alive connection idle for 10 s (its header-read limit): the
    // client must not reuse one that old, or a request can meet the close (the CLI's runs
    // between requests last longer).
    let client =
        reqwest::Client::builder().pool_idle_timeout(Duration::from_secs(5)).build().unwrap();
    let mut rows: Vec<(String, String)> = Vec::new();
    rows.push(("load average (1, 5, 15 min) at the start".into(), load_average()));
    let baseline = std::env::var("BEAMOPT_BENCH_BASELINE")
        .ok()
        .map(|bin| (BaselineServer::start(&bin, &dir), bin));
    // Each round's baseline run (if any): its time or rate, and its ratio to the CLI's.
    let mut baseline_rows = Vec::new();
    let baseline_row = |what: &str, values: &[(f64, f64)], digits: usize, unit: &str| {
        let (values, ratios): (Vec<f64>, Vec<f64>) = values.iter().copied().unzip();
        (
            format!(
                "{what}, through the baseline build's service (alternating; its ÷ CLI per round)"
            ),
            format!(
                "{} ({})",
                spread(&values, digits, unit),
                ratios.iter().map(|r| format!("{r:.3}×")).collect::<Vec<_>>().join(", ")
            ),
        )
    };

    // 1. The paper's job: the CLI, then the service, alternating.
    let m_shape = example("m-shape.json");
    let (mut cli_times, mut service_times, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
    let mut baseline_times = Vec::new();
    let mut paper_job = None;
    let (rounds, large_rounds) = rounds();
    for round in 0..if scenario(1) { rounds } else { 0 } {
        let (cli_seconds, _) = cli_run(&m_shape);
        if let Some((server, _)) = &baseline {
            let run = service_run(&client, &server.base, &m_shape).await;
            baseline_times.push((run.seconds, run.seconds / cli_seconds));
        }
        let run = service_run(&client, &base, &m_shape).await;
        if round == 0 {
            let size: u64 = std::fs::read_dir(&dir)
                .unwrap()
                .map(|e| e.unwrap().metadata().unwrap())
                .filter(|m| m.is_file())
                .map(|m| m.len())
                .sum();
            rows.push((
                "database files after one M-shape job (SQLite + WAL)".into(),
                format!("{:.2} MB", size as f64 / 1e6),
            ));
            rows.push((
                "that job queued → finished (service clock)".into(),
                format!("{:.2} s", seconds_between(&run.job, "created_at", "finished_at")),
            ));
        }
        cli_times.push(cli_seconds);
        service_times.push(run.seconds);
        ratios.push(run.seconds / cli_seconds);
        paper_job.get_or_insert(run.id);
    }
    if !baseline_times.is_empty() {
        baseline_rows.push(baseline_row("M-shape (100 × 200) wall time", &baseline_times, 2, " s"));
    }
    if scenario(1) {
        rows.push((
            format!("M-shape (100 × 200), `beamopt optimize` wall time, {rounds} runs"),
            spread(&cli_times, 2, " s"),
        ));
        rows.push((
            "same document through the service, submit → succeeded, alternating with the CLI"
                .into(),
            spread(&service_times, 2, " s"),
        ));
        rows.push((
            "service ÷ CLI wall time, per round".into(),
            format!(
                "{} (median {:.3}×)",
                ratios.iter().map(|r| format!("{r:.3}×")).collect::<Vec<_>>().join(", "),
                median(&ratios)
            ),
        ));
    }

    // 2. Population 10,000: evaluations per second, the CLI, then the service, alternating.
    let mut large = m_shape.clone();
    large["algorithm"]["population"] = LARGE_POPULATION.into();
    large["algorithm"]["generations"] = LARGE_GENERATIONS.into();
    let (mut cli_rates, mut service_rates, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
    let (mut cli_loop_rates, mut service_loop_rates) = (Vec::new(), Vec::new());
    let mut baseline_rates = Vec::new();
    let mut large_job = None;
    for _ in 0..if scenario(2) { large_rounds } else { 0 } {
        let (cli_seconds, cli_result) = cli_run(&large);
        let evaluations = cli_result["evaluations"].as_f64().unwrap();
        cli_rates.push(evaluations / cli_seconds);
        if let Some((server, _)) = &baseline {
            let run = service_run(&client, &server.base, &large).await;
            let rate = run.result["evaluations"].as_f64().unwrap() / run.seconds;
            baseline_rates.push((rate, rate / (evaluations / cli_seconds)));
        }
        cli_loop_rates.push(evaluations / cli_result["elapsed_seconds"].as_f64().unwrap());
        let run = service_run(&client, &base, &large).await;
        let evaluations = run.result["evaluations"].as_f64().unwrap();
        service_rates.push(evaluations / run.seconds);
        service_loop_rates.push(evaluations / run.result["elapsed_seconds"].as_f64().unwrap());
        ratios.push((evaluations / run.seconds) / cli_rates.last().unwrap());
        large_job.get_or_insert(run.id);
    }
    let large_name = format!("M-shape {LARGE_POPULATION} × {LARGE_GENERATIONS}");
    if !baseline_rates.is_empty() {
        let what = format!("{large_name} evaluations/s (wall)");
        baseline_rows.push(baseline_row(&what, &baseline_rates, 0, ""));
    }
    if scenario(2) {
        rows.push((
            format!(
                "{large_name}, `beamopt optimize`: evaluations/s over its wall time (in its loop)"
            ),
            format!("{} ({})", spread(&cli_rates, 0, ""), spread(&cli_loop_rates, 0, "")),
        ));
        rows.push((
            format!(
                "{large_name} through the service: evaluations/s submit → succeeded (in its loop)"
            ),
            format!("{} ({})", spread(&service_rates, 0, ""), spread(&service_loop_rates, 0, "")),
        ));
        rows.push((
            "service ÷ CLI evaluations/s (wall), per round".into(),
            ratios.iter().map(|r| format!("{r:.3}×")).collect::<Vec<_>>().join(", "),
        ));
    }
    if let Some((_, bin)) = &baseline {
        rows.push(("baseline build".into(), format!("`{bin} serve`")));
    }
    rows.append(&mut baseline_rows);
    drop(baseline);

    // 3. Event streams of the finished jobs: the default and `?front=none`.
    if let (true, Some(paper_job), Some(large_job)) = (scenario(3), paper_job, large_job) {
        stream_rows(&client, &base, &paper_job, "M-shape 100 × 200", &mut rows).await;
        stream_rows(&client, &base, &large_job, &large_name, &mut rows).await;
    }

    // 4. Reads while a job keeps the cores busy, at population 100 and 10,000.
    if scenario(4) {
        reads_while_jobs_run(&client, &server, &m_shape, &mut rows).await;
    }

    // 5. Simulations, one at a time, on idle cores.
    if scenario(5) {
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
            format!(
                "p50 {:.2} ms, p99 {:.2} ms",
                percentile(&times, 0.5),
                percentile(&times, 0.99)
            ),
        ));
    }
    rows.push(("load average (1, 5, 15 min) at the end".into(), load_average()));

    print_table(rows);
    drop(server);
    let _ = std::fs::remove_dir_all(&dir);
}
