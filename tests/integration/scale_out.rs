//! Scale-out with real processes on one PostgreSQL database: an API node
//! (`beamopt serve --workers 0`) and `beamopt worker` processes, each test on a fresh database.
//! Workers die (SIGKILL) and pause (SIGSTOP past their lease); jobs still end `succeeded` once,
//! with the front `beamopt optimize --json` gives for the same document, and no two attempts of a
//! job ever overlap. Without a reachable PostgreSQL these tests say that they did not run (see
//! `pgtest`).

use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use beamopt::store::{self, AttemptRecord, JobStatus, Store};
use serde_json::{json, Value};
use uuid::Uuid;

use crate::support::common;
use crate::support::pgtest;
use pgtest::TestDatabase;

/// A child process, SIGKILLed when dropped; its standard error goes to a file.
struct Process {
    child: Child,
    log: PathBuf,
}

impl Process {
    fn pid(&self) -> u32 {
        self.child.id()
    }

    fn signal(&self, signal: &str) {
        let status = Command::new("kill")
            .args([signal, &self.pid().to_string()])
            .status()
            .expect("kill runs");
        assert!(status.success(), "kill {signal} {}", self.pid());
    }

    fn log(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }
}

impl Drop for Process {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_file(&self.log);
    }
}

fn beamopt(args: &[&str], stdout: Stdio) -> Process {
    let log = std::env::temp_dir().join(format!("beamopt-scale-out-{}.log", Uuid::new_v4()));
    let child = Command::new(env!("CARGO_BIN_EXE_beamopt"))
        .args(args)
        .env("HOSTNAME", "node")
        .env_remove("DATABASE_URL")
        .env("RUST_LOG", "info")
        .stdin(Stdio::null())
        .stdout(stdout)
        .stderr(File::create(&log).expect("a log file"))
        .spawn()
        .expect("beamopt starts");
    Process { child, log }
}

/// `beamopt serve --workers 0` on a free port, and its base URL.
fn api_node(url: &str) -> (Process, String) {
    let mut node = beamopt(
        &["serve", "--bind", "127.0.0.1:0", "--database-url", url, "--workers", "0"],
        Stdio::piped(),
    );
    let mut lines = BufReader::new(node.child.stdout.take().expect("stdout")).lines();
    let base = loop {
        match lines.next() {
            Some(Ok(line)) => {
                if let Some(address) = line.strip_prefix("listening on ") {
                    break address.trim().to_string();
                }
            }
            _ => panic!("the API node did not start: {}", node.log()),
        }
    };
    (node, base)
}

fn worker(url: &str, lease_seconds: &str) -> Process {
    beamopt(
        &["worker", "--database-url", url, "--threads", "1", "--lease-seconds", lease_seconds],
        Stdio::null(),
    )
}

/// The worker name a process writes into its leases.
fn worker_name(process: &Process) -> String {
    format!("node:{}:0", process.pid())
}

/// The M-shape problem, smaller, with its own seed.
fn problem(population: u64, generations: u64, seed: u64) -> Value {
    let mut document = common::example_document("m-shape.json");
    let algorithm = &mut document["algorithm"];
    algorithm["population"] = json!(population);
    algorithm["generations"] = json!(generations);
    algorithm["seed"] = json!(seed);
    document
}

async fn submit(http: &reqwest::Client, base: &str, document: &Value) -> Uuid {
    let response = http.post(format!("{base}/v1/jobs")).json(document).send().await.unwrap();
    assert_eq!(response.status(), 202, "POST /v1/jobs");
    let job: Value = response.json().await.unwrap();
    job["id"].as_str().and_then(|id| id.parse().ok()).expect("the job's id")
}

async fn get(http: &reqwest::Client, url: String) -> Value {
    let response = http.get(&url).send().await.unwrap();
    assert_eq!(response.status(), 200, "GET {url}");
    response.json().await.unwrap()
}

/// Waits (polling the API; at most `limit`, else fails) until `done` holds for the job.
async fn wait_for(
    http: &reqwest::Client,
    base: &str,
    id: Uuid,
    limit: Duration,
    what: &str,
    done: impl Fn(&Value) -> bool,
) -> Value {
    let deadline = tokio::time::Instant::now() + limit;
    loop {
        let job = get(http, format!("{base}/v1/jobs/{id}")).await;
        if done(&job) {
            return job;
        }
        assert!(tokio::time::Instant::now() < deadline, "{what}: still {job}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

fn stored_generation(job: &Value) -> u64 {
    job["progress"]["generation"].as_u64().unwrap_or(0)
}

/// What `beamopt optimize --json` prints for the document, without what depends on the clock
/// (elapsed time) or belongs to resuming (the checkpoint).
fn reference(document: &Value) -> Value {
    let output =
        common::run_beamopt(&["optimize", "-", "--json", "--threads", "1"], &document.to_string());
    assert!(output.status.success(), "optimize: {}", common::stderr_of(&output));
    comparable(serde_json::from_slice(&output.stdout).expect("the result document"))
}

fn comparable(mut result: Value) -> Value {
    let object = result.as_object_mut().expect("a result object");
    object.remove("elapsed_seconds");
    object.remove("checkpoint");
    result
}

fn assert_sequential(attempts: &[AttemptRecord]) {
    for pair in attempts.windows(2) {
        let ended =
            pair[0].ended_at.unwrap_or_else(|| panic!("an attempt still open: {attempts:?}"));
        assert!(pair[1].started_at >= ended, "attempts overlap: {attempts:?}");
    }
}

/// Checks what every finished job must be: succeeded, each generation stored once, the CLI's
/// result, attempts one after another with exactly one success.
async fn assert_done_once(
    http: &reqwest::Client,
    base: &str,
    store: &dyn Store,
    id: Uuid,
    document: &Value,
    generations: u64,
) -> Vec<AttemptRecord> {
    let job = get(http, format!("{base}/v1/jobs/{id}")).await;
    assert_eq!(job["status"], "succeeded", "{job}");
    let numbers: Vec<u64> = store
        .tenant("default")
        .generations(id)
        .await
        .unwrap()
        .expect("the job")
        .iter()
        .map(|g| g.generation)
        .collect();
    let first = *numbers.first().expect("generations stored");
    assert!(first <= 1, "{numbers:?}");
    assert_eq!(numbers, (first..=generations).collect::<Vec<_>>(), "each generation once");
    let history = get(http, format!("{base}/v1/jobs/{id}/generations")).await;
    assert_eq!(history.as_array().map(Vec::len), Some(numbers.len()));
    let result = comparable(get(http, format!("{base}/v1/jobs/{id}/result")).await);
    assert_eq!(result, reference(document), "job {id}: the service's result is the CLI's");
    let attempts = store.attempts(id).await.unwrap();
    assert_sequential(&attempts);
    let successes = attempts.iter().filter(|a| a.outcome.as_deref() == Some("succeeded")).count();
    assert_eq!(successes, 1, "succeeded exactly once: {attempts:?}");
    attempts
}

/// One API node, two workers, a dozen jobs; one worker is SIGKILLed mid-job and the other
/// finishes everything, the killed job from its last checkpoint.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_killed_worker_costs_at_most_its_current_generation() {
    let Some(database) = TestDatabase::create("scale_out::a_killed_worker_…").await else {
        return;
    };
    let store = store::open(&database.url).await.expect("the store");
    let (_api, base) = api_node(&database.url);
    let http = reqwest::Client::new();
    const GENERATIONS: u64 = 40;
    let documents: Vec<Value> = (1..=12).map(|seed| problem(24, GENERATIONS, seed)).collect();
    let mut ids = Vec::new();
    for document in &documents {
        ids.push(submit(&http, &base, document).await);
    }
    let victim = worker(&database.url, "2");
    let survivor = worker(&database.url, "2");

    // The victim, mid-job: it has stored a few generations of a job, far from its end.
    let victim_name = worker_name(&victim);
    let deadline = tokio::time::Instant::now() + Duration::from_secs(300);
    let killed_job = 'found: loop {
        for id in &ids {
            let attempts = store.attempts(*id).await.unwrap();
            let Some(current) = attempts.last() else { continue };
            if current.worker != victim_name || current.ended_at.is_some() {
                continue;
            }
            let job = get(&http, format!("{base}/v1/jobs/{id}")).await;
            let generation = stored_generation(&job);
            if job["status"] == "running" && (2..GENERATIONS / 2).contains(&generation) {
                victim.signal("-KILL");
                break 'found *id;
            }
        }
        assert!(tokio::time::Instant::now() < deadline, "the victim never got mid-job");
        tokio::time::sleep(Duration::from_millis(10)).await;
    };

    for id in &ids {
        let finished = |job: &Value| {
            JobStatus::parse(job["status"].as_str().unwrap_or("")).is_some_and(|s| s.is_finished())
        };
        wait_for(&http, &base, *id, Duration::from_secs(600), "job to finish", finished).await;
    }
    for (id, document) in ids.iter().zip(&documents) {
        let attempts = assert_done_once(&http, &base, &*store, *id, document, GENERATIONS).await;
        if *id == killed_job {
            assert_eq!(attempts.len(), 2, "{attempts:?}");
            assert_eq!(attempts[0].worker, victim_name);
            assert_eq!(attempts[0].outcome.as_deref(), Some("lease expired"));
            assert_eq!(attempts[1].worker, worker_name(&survivor));
        } else {
            assert_eq!(attempts.len(), 1, "{attempts:?}");
        }
    }
}

/// A worker paused (SIGSTOP) past its lease, its job taken over, then resumed (SIGCONT): its
/// late writes are refused and the job's stored history is the taker's.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_paused_workers_late_writes_are_refused() {
    let Some(database) = TestDatabase::create("scale_out::a_paused_worker…").await else {
        return;
    };
    let store = store::open(&database.url).await.expect("the store");
    let (_api, base) = api_node(&database.url);
    let http = reqwest::Client::new();
    const GENERATIONS: u64 = 60;
    let document = problem(24, GENERATIONS, 7);
    let paused = worker(&database.url, "1");
    let id = submit(&http, &base, &document).await;
    let mid_job = |job: &Value| job["status"] == "running" && stored_generation(job) >= 2;
    let job = wait_for(&http, &base, id, Duration::from_secs(300), "mid-job", mid_job).await;
    assert!(stored_generation(&job) < GENERATIONS / 2, "the job ran too fast to pause: {job}");
    paused.signal("-STOP");

    // Another worker takes the job over once the lease has run out.
    let taker = worker(&database.url, "1");
    let deadline = tokio::time::Instant::now() + Duration::from_secs(120);
    while store.attempts(id).await.unwrap().len() < 2 {
        assert!(tokio::time::Instant::now() < deadline, "nobody took the job over");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    paused.signal("-CONT");

    let finished = |job: &Value| job["status"] != "running" && job["status"] != "queued";
    wait_for(&http, &base, id, Duration::from_secs(600), "job to finish", finished).await;
    let attempts = assert_done_once(&http, &base, &*store, id, &document, GENERATIONS).await;
    assert_eq!(attempts.len(), 2, "{attempts:?}");
    assert_eq!(attempts[0].worker, worker_name(&paused));
    assert_eq!(attempts[0].outcome.as_deref(), Some("lease expired"));
    assert_eq!(attempts[1].worker, worker_name(&taker));
    // The resumed worker learnt that its lease was gone (its next write or heartbeat was fenced).
    let deadline = tokio::time::Instant::now() + Duration::from_secs(60);
    while !paused.log().contains("lease lost") {
        assert!(tokio::time::Instant::now() < deadline, "paused worker's log: {}", paused.log());
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}
