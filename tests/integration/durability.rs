//! The SQLite file as an operator sees it: after a stop the database file alone holds every
//! job, the log reaches the file while serving too, a damaged file is refused at start, one
//! process owns a file, `/readyz` fails while writes fail, and `beamopt backup` copies it live.

use std::path::Path;
use std::time::{Duration, Instant};

use serde_json::Value;
use sqlx::{Connection, SqliteConnection};

use crate::support::common::{run_beamopt, small_problem, stderr_of, temp_dir};
use crate::support::server::{client, post_json, Server};

/// Queues `n` jobs (the service has no workers: they stay queued).
async fn queue(server: &Server, n: usize) {
    for _ in 0..n {
        let (status, job) = post_json(&server.url("/v1/jobs"), &small_problem(8, 2)).await;
        assert_eq!(status, 202, "{job}");
    }
}

fn no_workers(config: &mut beamopt::service::Config) {
    config.workers = 0;
}

/// Jobs in a copy of the database file made without its `-wal` and `-shm` files (what a user
/// who copies `beamopt.db` gets); `None` if the copy has no jobs table.
async fn jobs_in_the_file_alone(file: &Path) -> Option<i64> {
    let copy = temp_dir("copy").join("beamopt.db");
    std::fs::copy(file, &copy).unwrap();
    let mut connection =
        SqliteConnection::connect(&format!("sqlite://{}", copy.display())).await.unwrap();
    sqlx::query_scalar("SELECT COUNT(*) FROM jobs").fetch_one(&mut connection).await.ok()
}

fn runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap()
}

#[test]
fn after_a_stop_the_database_file_alone_holds_every_job() {
    let dir = temp_dir("stopped-file");
    let server = Server::in_process(&dir, no_workers);
    runtime().block_on(queue(&server, 3));
    server.stop().expect("a clean stop");
    assert!(!dir.join("beamopt.db-wal").exists(), "the write-ahead log is left beside the file");
    assert_eq!(runtime().block_on(jobs_in_the_file_alone(&dir.join("beamopt.db"))), Some(3));
}

#[test]
fn while_serving_the_log_reaches_the_database_file() {
    let dir = temp_dir("serving-file");
    let server = Server::in_process(&dir, no_workers);
    let rt = runtime();
    rt.block_on(queue(&server, 2));
    // The periodic checkpoint (every few seconds) copies the log into the file.
    let started = Instant::now();
    let jobs = loop {
        let jobs = rt.block_on(jobs_in_the_file_alone(&dir.join("beamopt.db")));
        if jobs == Some(2) || started.elapsed() > Duration::from_secs(60) {
            break jobs;
        }
        std::thread::sleep(Duration::from_millis(250));
    };
    assert_eq!(jobs, Some(2), "the database file alone still lacks the queued jobs");
    drop(server);
}

#[test]
fn a_damaged_database_is_refused_at_start_with_a_clear_message() {
    let dir = temp_dir("damaged");
    let server = Server::in_process(&dir, no_workers);
    runtime().block_on(queue(&server, 12));
    server.stop().unwrap();
    let file = dir.join("beamopt.db");
    let length = std::fs::metadata(&file).unwrap().len();
    assert!(length > 4 * 4096, "a database of several pages ({length} bytes)");
    std::fs::OpenOptions::new().write(true).open(&file).unwrap().set_len(length / 2).unwrap();

    let refused = Server::try_in_process(&dir, no_workers).err().expect("refused to start");
    assert!(refused.contains("Restore it from a backup"), "{refused}");
    assert!(refused.contains("beamopt.db"), "names the file: {refused}");
    // The binary says so on stderr and exits 1.
    let database = format!("sqlite://{}", file.display());
    let output = run_beamopt(&["serve", "--bind", "127.0.0.1:0", "--database-url", &database], "");
    assert_eq!(output.status.code(), Some(1), "{}", stderr_of(&output));
    assert!(stderr_of(&output).contains("Restore it from a backup"), "{}", stderr_of(&output));
}

#[test]
fn a_second_service_on_the_same_file_refuses_to_start() {
    let dir = temp_dir("two-owners");
    let first = Server::in_process(&dir, no_workers);
    let refused = Server::try_in_process(&dir, no_workers).err().expect("the second is refused");
    assert!(refused.contains("in use by another beamopt process"), "{refused}");
    // The first goes on serving; once it has stopped the file is free again.
    runtime().block_on(queue(&first, 1));
    first.stop().unwrap();
    Server::in_process(&dir, no_workers).stop().unwrap();
}

#[test]
fn readyz_fails_while_the_database_refuses_writes() {
    let dir = temp_dir("readyz-writes");
    let server = Server::in_process(&dir, no_workers);
    let rt = runtime();
    let ready = |rt: &tokio::runtime::Runtime| {
        rt.block_on(async {
            let response = client().get(server.url("/readyz")).send().await.unwrap();
            let status = response.status().as_u16();
            (status, response.json::<Value>().await.unwrap_or(Value::Null))
        })
    };
    assert_eq!(ready(&rt).0, 200);
    // Another program holds the database's write lock: every write of the service fails.
    let url = format!("sqlite://{}", dir.join("beamopt.db").display());
    let mut holder = rt.block_on(SqliteConnection::connect(&url)).unwrap();
    rt.block_on(sqlx::query("BEGIN EXCLUSIVE").execute(&mut holder)).unwrap();
    let (status, problem) = ready(&rt);
    assert_eq!(status, 503, "{problem}");
    rt.block_on(sqlx::query("ROLLBACK").execute(&mut holder)).unwrap();
    assert_eq!(ready(&rt).0, 200);
}

#[test]
fn backup_copies_a_served_database_into_one_file() {
    let dir = temp_dir("backup");
    let server = Server::in_process(&dir, no_workers);
    runtime().block_on(queue(&server, 2));
    let copy = dir.join("copy.db");
    let database = format!("sqlite://{}", dir.join("beamopt.db").display());
    let output = run_beamopt(&["backup", "--database-url", &database, copy.to_str().unwrap()], "");
    assert!(output.status.success(), "{}", stderr_of(&output));
    assert_eq!(runtime().block_on(jobs_in_the_file_alone(&copy)), Some(2));
    // Never over an existing file.
    let again = run_beamopt(&["backup", "--database-url", &database, copy.to_str().unwrap()], "");
    assert_eq!(again.status.code(), Some(1));
    assert!(stderr_of(&again).contains("exists already"), "{}", stderr_of(&again));
    drop(server);
}
