//! The service for integration tests, on port 0 with its own SQLite database in a temporary
//! directory: in-process (`beamopt::service`, the usual way) or as the real `beamopt serve`
//! binary where the binary is the point (signals, kill -9, its output); the binary's address is
//! read from its first line of output.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use std::sync::Arc;

use beamopt::http::{self, Admissions, AppState, ServiceLimits, Tokens};
use beamopt::service::{Config, Service};
use serde_json::Value;
use tokio::sync::Notify;
use tokio_util::sync::CancellationToken;

pub struct Server {
    running: Running,
    pub base: String,
}

enum Running {
    Binary(Child),
    /// The service on a runtime of its own, in its own thread (as in the binary, workers and
    /// requests never share the test's runtime).
    InProcess {
        shutdown: CancellationToken,
        thread: Option<std::thread::JoinHandle<Result<(), String>>>,
    },
}

/// The SQLite URL of the database in `dir`.
pub fn database_url(dir: &Path) -> String {
    format!("sqlite://{}", dir.join("beamopt.db").display())
}

impl Server {
    /// Starts `beamopt serve` on a database in `dir` with extra `args`.
    pub fn start(dir: &Path, args: &[&str]) -> Self {
        let mut command = Command::new(env!("CARGO_BIN_EXE_beamopt"));
        command
            .args(["serve", "--bind", "127.0.0.1:0", "--database-url", &database_url(dir)])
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
        Self { running: Running::Binary(child), base }
    }

    /// Starts the service in-process on the database in `dir`: one worker with one thread,
    /// then `configure`d.
    pub fn in_process(dir: &Path, configure: impl FnOnce(&mut Config)) -> Self {
        Self::try_in_process(dir, configure).unwrap_or_else(|e| panic!("the service starts: {e}"))
    }

    /// [`Server::in_process`], or why the service refused to start.
    pub fn try_in_process(dir: &Path, configure: impl FnOnce(&mut Config)) -> Result<Self, String> {
        let mut config = Config::new(database_url(dir));
        config.worker.threads = Some(1);
        configure(&mut config);
        let shutdown = CancellationToken::new();
        let (started, start) = std::sync::mpsc::channel();
        let stop = shutdown.clone();
        let thread = std::thread::spawn(move || {
            let runtime = tokio::runtime::Builder::new_multi_thread()
                .worker_threads(2)
                .enable_all()
                .build()
                .expect("a runtime");
            runtime.block_on(async move {
                let opened = async {
                    let service = Service::open(config).await.map_err(|e| e.to_string())?;
                    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
                        .await
                        .map_err(|e| e.to_string())?;
                    let address = listener.local_addr().map_err(|e| e.to_string())?;
                    Ok::<_, String>((service, listener, address))
                };
                match opened.await {
                    Ok((service, listener, address)) => {
                        let _ = started.send(Ok(address));
                        service.run(listener, stop).await.map_err(|e| e.to_string())
                    }
                    Err(error) => {
                        let _ = started.send(Err(error.clone()));
                        Err(error)
                    }
                }
            })
        });
        let address = start.recv().map_err(|_| "the service thread ended".to_string())??;
        Ok(Self {
            running: Running::InProcess { shutdown, thread: Some(thread) },
            base: format!("http://{address}"),
        })
    }

    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    /// Stops an in-process service as SIGTERM stops the binary, and returns how it ended.
    pub fn stop(mut self) -> Result<(), String> {
        match &mut self.running {
            Running::InProcess { shutdown, thread } => {
                shutdown.cancel();
                thread.take().expect("running").join().expect("the service thread")
            }
            Running::Binary(_) => panic!("stop() is for in-process services"),
        }
    }

    fn child(&mut self) -> &mut Child {
        match &mut self.running {
            Running::Binary(child) => child,
            Running::InProcess { .. } => panic!("signals are for the binary (Server::start)"),
        }
    }

    pub fn signal(&mut self, signal: &str) {
        let id = self.child().id();
        let status =
            Command::new("kill").args([&format!("-{signal}"), &id.to_string()]).status().unwrap();
        assert!(status.success());
    }

    /// SIGKILL: the process gets no chance to store anything.
    pub fn kill(mut self) {
        self.signal("KILL");
        let _ = self.child().wait();
    }

    /// SIGTERM and the exit status, within `limit`.
    pub fn terminate(mut self, limit: Duration) -> Option<std::process::ExitStatus> {
        self.signal("TERM");
        let started = Instant::now();
        while started.elapsed() < limit {
            if let Some(status) = self.child().try_wait().unwrap() {
                return Some(status);
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        None
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        match &mut self.running {
            Running::Binary(child) => {
                let _ = child.kill();
                let _ = child.wait();
            }
            Running::InProcess { shutdown, thread } => {
                shutdown.cancel();
                if let Some(thread) = thread.take() {
                    let _ = thread.join();
                }
            }
        }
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

/// The application's state on its own SQLite database in `dir`, with `tokens` (lines of
/// `tenant token`) and `limits`, and no workers: jobs stay queued unless the test claims them.
pub async fn app_state(dir: &Path, tokens: &str, limits: ServiceLimits) -> AppState {
    AppState {
        store: beamopt::store::open(&database_url(dir)).await.unwrap(),
        tokens: Some(Arc::new(Tokens::parse(tokens, "tokens").unwrap())),
        admission: Arc::new(Admissions::new(&limits).unwrap()),
        limits: Arc::new(limits),
        designs: Arc::default(),
        front_bodies: Arc::default(),
        generation_histories: Arc::default(),
        wake_workers: Arc::new(Notify::new()),
        shutdown: CancellationToken::new(),
        metrics: None,
    }
}

/// Serves `state`'s application on 127.0.0.1, port 0, on the test's runtime: its base URL.
pub async fn serve_app(state: AppState) -> String {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let base = format!("http://{}", listener.local_addr().unwrap());
    tokio::spawn(std::future::IntoFuture::into_future(axum::serve(listener, http::app(state))));
    base
}
