//! `beamopt serve`: the API node (and, by default, one worker using every core), and
//! `beamopt worker`: a worker that serves no HTTP. Both stop cleanly on SIGTERM or Ctrl-C:
//! running jobs go back to the queue with their last checkpoint.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use beamopt::http::{self, AppState, ServiceLimits, Tokens};
use beamopt::jobs::submit::JobLimits;
use beamopt::jobs::worker::default_name;
use beamopt::jobs::{Worker, WorkerConfig};
use beamopt::limits::Limits;
use beamopt::store::{self, Store};
use tokio::sync::Notify;
use tokio_util::sync::CancellationToken;

const DEFAULT_DATABASE: &str = "sqlite://beamopt.db";

/// Arguments of `beamopt serve`.
#[derive(clap::Args)]
pub struct ServeArgs {
    /// Address to listen on.
    #[arg(long, env = "BEAMOPT_BIND", default_value = "127.0.0.1:8080")]
    pub bind: SocketAddr,
    #[command(flatten)]
    pub database: DatabaseArgs,
    /// Workers in this process (each runs one job at a time); 0 makes a pure API node.
    #[arg(long, env = "BEAMOPT_WORKERS", default_value_t = 1)]
    pub workers: usize,
    #[command(flatten)]
    pub worker: WorkerArgs,
    /// `TENANT TOKEN` per line: requests then need `Authorization: Bearer TOKEN`.
    #[arg(long, env = "BEAMOPT_TOKENS", value_name = "FILE")]
    pub tokens: Option<PathBuf>,
    /// Serve without tokens on a non-loopback address.
    #[arg(long, env = "BEAMOPT_ALLOW_OPEN")]
    pub allow_open: bool,
    /// Largest request body, in bytes.
    #[arg(long, env = "BEAMOPT_MAX_BODY_BYTES", default_value_t = 4 << 20)]
    pub max_body_bytes: usize,
    /// Time limit of `POST /v1/simulations`, in milliseconds.
    #[arg(long, env = "BEAMOPT_SIMULATION_TIME_LIMIT_MS", default_value_t = 10_000)]
    pub simulation_time_limit_ms: u64,
    /// Queued jobs a tenant may have at once.
    #[arg(long, env = "BEAMOPT_MAX_QUEUED", default_value_t = 1_000)]
    pub max_queued_per_tenant: usize,
}

#[derive(clap::Args)]
pub struct DatabaseArgs {
    /// `sqlite://PATH` (created if missing) or `postgres://…`.
    #[arg(long, env = "DATABASE_URL", default_value = DEFAULT_DATABASE)]
    pub database_url: String,
}

#[derive(clap::Args)]
pub struct WorkerArgs {
    /// Threads per worker (default: every core).
    #[arg(long, env = "BEAMOPT_THREADS", value_name = "N")]
    pub threads: Option<usize>,
    /// Seconds a claim holds without renewal (renewed every third of it).
    #[arg(long, env = "BEAMOPT_LEASE_SECONDS", default_value_t = 30.0)]
    pub lease_seconds: f64,
    /// Attempts before a job that keeps failing ends `failed`.
    #[arg(long, env = "BEAMOPT_MAX_ATTEMPTS", default_value_t = 3)]
    pub max_attempts: u32,
}

/// Arguments of `beamopt worker`.
#[derive(clap::Args)]
pub struct WorkerCommandArgs {
    #[command(flatten)]
    pub database: DatabaseArgs,
    #[command(flatten)]
    pub worker: WorkerArgs,
}

pub fn serve(args: ServeArgs) -> Result<(), String> {
    runtime()?.block_on(serve_async(args))
}

pub fn worker(args: WorkerCommandArgs) -> Result<(), String> {
    runtime()?.block_on(async {
        init_tracing();
        let store = open_store(&args.database.database_url).await?;
        let shutdown = CancellationToken::new();
        tokio::spawn(stop_on_signal(shutdown.clone()));
        let config = worker_config(&args.worker, 0)?;
        let worker = Worker::new(store, config, Arc::new(Notify::new()))?;
        worker.run(shutdown).await;
        Ok(())
    })
}

fn runtime() -> Result<tokio::runtime::Runtime, String> {
    tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .thread_name("beamopt-http")
        .build()
        .map_err(|e| format!("starting the async runtime: {e}"))
}

fn init_tracing() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let _ =
        tracing_subscriber::fmt().with_env_filter(filter).with_writer(std::io::stderr).try_init();
}

async fn open_store(url: &str) -> Result<Arc<dyn Store>, String> {
    let store = store::open(url).await.map_err(|e| e.to_string())?;
    let orphans = store.reclaim_orphans().await.map_err(|e| e.to_string())?;
    if orphans > 0 {
        tracing::info!(
            orphans,
            "jobs left running by a previous process resume from their checkpoints"
        );
    }
    Ok(store)
}

fn worker_config(args: &WorkerArgs, n: usize) -> Result<WorkerConfig, String> {
    if !(args.lease_seconds.is_finite() && args.lease_seconds >= 0.3) {
        return Err(format!("--lease-seconds: must be at least 0.3 (got {})", args.lease_seconds));
    }
    if args.max_attempts == 0 {
        return Err("--max-attempts: must be at least 1".into());
    }
    Ok(WorkerConfig {
        name: default_name(n),
        threads: Some(
            args.threads.unwrap_or_else(|| {
                std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
            }),
        ),
        lease: Duration::from_secs_f64(args.lease_seconds),
        poll: Duration::from_secs(1),
    })
}

async fn serve_async(args: ServeArgs) -> Result<(), String> {
    init_tracing();
    let tokens = match &args.tokens {
        None => None,
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| format!("--tokens {}: {e}", path.display()))?;
            Some(Arc::new(Tokens::parse(&text, &path.display().to_string())?))
        }
    };
    if tokens.is_none() && !args.bind.ip().is_loopback() && !args.allow_open {
        return Err(format!(
            "--bind {}: refusing to serve without tokens on a non-loopback address; give --tokens FILE, or --allow-open",
            args.bind
        ));
    }
    let metrics = metrics_exporter_prometheus::PrometheusBuilder::new()
        .set_buckets_for_metric(
            metrics_exporter_prometheus::Matcher::Full(
                "beamopt_http_request_duration_seconds".into(),
            ),
            &[0.0005, 0.001, 0.002, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 10.0],
        )
        .map_err(|e| format!("metrics: {e}"))?
        .install_recorder()
        .map_err(|e| format!("metrics: {e}"))?;
    let store = open_store(&args.database.database_url).await?;
    let listener = tokio::net::TcpListener::bind(args.bind)
        .await
        .map_err(|e| format!("--bind {}: {e}", args.bind))?;
    let limits = ServiceLimits {
        jobs: JobLimits {
            documents: Limits { input_bytes: args.max_body_bytes, ..Limits::default() },
            queued_per_tenant: args.max_queued_per_tenant,
            max_attempts: args.worker.max_attempts,
        },
        simulation_time: Duration::from_millis(args.simulation_time_limit_ms.max(1)),
    };
    let shutdown = CancellationToken::new();
    let wake = Arc::new(Notify::new());
    let state = AppState {
        store: store.clone(),
        tokens,
        limits: Arc::new(limits),
        designs: Arc::default(),
        wake_workers: wake.clone(),
        shutdown: shutdown.clone(),
        metrics: Some(metrics),
    };
    let mut workers = Vec::new();
    for n in 0..args.workers {
        let worker = Worker::new(store.clone(), worker_config(&args.worker, n)?, wake.clone())?;
        workers.push(tokio::spawn(worker.run(shutdown.clone())));
    }
    tokio::spawn(stop_on_signal(shutdown.clone()));
    let address = listener.local_addr().map_err(|e| e.to_string())?;
    // The address on stdout, for scripts and tests that bind port 0.
    println!("listening on http://{address}");
    tracing::info!(%address, workers = args.workers, database = %redact(&args.database.database_url), "serving");
    let server = axum::serve(listener, http::app(state))
        .with_graceful_shutdown(shutdown.clone().cancelled_owned());
    server.await.map_err(|e| format!("serving: {e}"))?;
    for worker in workers {
        // Each finishes its generation and hands its job back; never wait forever.
        if tokio::time::timeout(Duration::from_secs(20), worker).await.is_err() {
            tracing::warn!("a worker did not stop in time");
        }
    }
    tracing::info!("stopped");
    Ok(())
}

/// The URL without a password, for logs.
fn redact(url: &str) -> String {
    match (url.find("://"), url.rfind('@')) {
        (Some(scheme), Some(at)) if at > scheme => match url[scheme + 3..at].split_once(':') {
            Some((user, _)) => format!("{}{user}:***{}", &url[..scheme + 3], &url[at..]),
            None => url.to_string(),
        },
        _ => url.to_string(),
    }
}

async fn stop_on_signal(shutdown: CancellationToken) {
    let ctrl_c = tokio::signal::ctrl_c();
    #[cfg(unix)]
    {
        let mut term =
            match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
                Ok(term) => term,
                Err(_) => {
                    let _ = ctrl_c.await;
                    shutdown.cancel();
                    return;
                }
            };
        tokio::select! {
            _ = ctrl_c => {}
            _ = term.recv() => {}
        }
    }
    #[cfg(not(unix))]
    let _ = ctrl_c.await;
    tracing::info!("stopping: running jobs go back to the queue with their last checkpoint");
    shutdown.cancel();
}

#[cfg(test)]
mod tests {
    #[test]
    fn passwords_stay_out_of_logs() {
        assert_eq!(super::redact("postgres://u:secret@h/db"), "postgres://u:***@h/db");
        assert_eq!(super::redact("sqlite://beamopt.db"), "sqlite://beamopt.db");
    }
}
