//! Starting the real `beamopt serve` binary for integration tests: on port 0 with its own
//! database in a temporary directory; the address is read from its first line of output.
#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

pub struct Server {
    child: Child,
    pub base: String,
    pub dir: PathBuf,
}

/// A fresh temporary directory (removed by the OS's tmp cleaning; tests leave little behind).
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "beamopt-test-{name}-{}-{}",
        std::process::id(),
        rand_suffix()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn rand_suffix() -> u64 {
    use std::time::SystemTime;
    SystemTime::now().duration_since(SystemTime::UNIX_EPOCH).unwrap().as_nanos() as u64
        % 1_000_000_007
}

impl Server {
    /// Starts `beamopt serve` on a database in `dir` with extra `args`.
    pub fn start(dir: &Path, args: &[&str]) -> Self {
        let database = format!("sqlite://{}", dir.join("beamopt.db").display());
        let mut command = Command::new(env!("CARGO_BIN_EXE_beamopt"));
        command
            .args(["serve", "--bind", "127.0.0.1:0", "--database-url", &database])
            .args(args)
            .env("RUST_LOG", "warn")
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit());
        let mut child = command.spawn().expect("the server starts");
        let stdout = child.stdout.take().expect("stdout");
        let mut line = String::new();
        BufReader::new(stdout).read_line(&mut line).expect("the server prints its address");
        let base = line
            .trim()
            .strip_prefix("listening on ")
            .unwrap_or_else(|| panic!("unexpected first line {line:?}"))
            .to_string();
        Self { child, base, dir: dir.to_path_buf() }
    }

    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    pub fn signal(&self, signal: &str) {
        let status = Command::new("kill")
            .args([&format!("-{signal}"), &self.child.id().to_string()])
            .status()
            .unwrap();
        assert!(status.success());
    }

    /// SIGKILL: the process gets no chance to store anything.
    pub fn kill(mut self) {
        self.signal("KILL");
        let _ = self.child.wait();
    }

    /// SIGTERM and the exit status, within `limit`.
    pub fn terminate(mut self, limit: Duration) -> Option<std::process::ExitStatus> {
        self.signal("TERM");
        let started = Instant::now();
        while started.elapsed() < limit {
            if let Some(status) = self.child.try_wait().unwrap() {
                return Some(status);
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        None
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

pub fn client() -> reqwest::Client {
    reqwest::Client::builder().timeout(Duration::from_secs(60)).build().unwrap()
}

pub async fn post_json(url: &str, body: &Value) -> (u16, Value) {
    let response = client().post(url).json(body).send().await.unwrap();
    let status = response.status().as_u16();
    (status, response.json().await.unwrap_or(Value::Null))
}

pub async fn get_json(url: &str) -> (u16, Value) {
    let response = client().get(url).send().await.unwrap();
    let status = response.status().as_u16();
    (status, response.json().await.unwrap_or(Value::Null))
}

/// Polls the job until `done(job)` or `limit`; the last job seen.
pub async fn wait_for(
    server: &Server,
    id: &str,
    limit: Duration,
    done: impl Fn(&Value) -> bool,
) -> Value {
    let started = Instant::now();
    loop {
        let (_, job) = get_json(&server.url(&format!("/v1/jobs/{id}"))).await;
        if done(&job) || started.elapsed() > limit {
            return job;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

pub fn finished(job: &Value) -> bool {
    matches!(job["status"].as_str(), Some("succeeded" | "failed" | "cancelled"))
}

/// An example problem made small: `population` designs for `generations` generations.
pub fn small_problem(name: &str, population: u64, generations: u64) -> Value {
    let path = format!("{}/examples/{name}", env!("CARGO_MANIFEST_DIR"));
    let mut document: Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    document["algorithm"]["population"] = population.into();
    document["algorithm"]["generations"] = generations.into();
    if let Some(initial) = document["algorithm"]["initial"].as_array_mut() {
        initial.truncate(population as usize / 2);
    }
    document
}

/// `beamopt optimize --json` of `document`: the front the service must reproduce.
pub fn cli_front(document: &Value) -> Vec<Value> {
    use std::io::Write;
    let mut child = Command::new(env!("CARGO_BIN_EXE_beamopt"))
        .args(["optimize", "-", "--json"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(document.to_string().as_bytes()).unwrap();
    let output = child.wait_with_output().unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let result: Value = serde_json::from_slice(&output.stdout).unwrap();
    result["front"].as_array().unwrap().clone()
}

/// The variables and objectives of each front design, in order (what "the same front" means).
pub fn essentials(front: &[Value]) -> Vec<(Value, Value)> {
    front.iter().map(|d| (d["variables"].clone(), d["objectives"].clone())).collect()
}
