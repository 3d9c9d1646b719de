//! `beamopt serve`: the API node (and, by default, one worker using every core), and
//! `beamopt worker`: a worker that serves no HTTP. Both stop cleanly on SIGTERM or Ctrl-C:
//! running jobs go back to the queue with their last checkpoint. The service itself is the
//! library's (`beamopt::service`); this file turns flags into its configuration.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use beamopt::http::{ServiceLimits, Tokens};
use beamopt::jobs::submit::JobLimits;
use beamopt::jobs::worker::default_name;
use beamopt::jobs::{Worker, WorkerConfig};
use beamopt::limits::Limits;
use beamopt::service::{self, Config, ConnectionLimits, Service};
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
    /// Seconds for a request's head to arrive; a keep-alive connection idle this long is closed.
    #[arg(
        long,
        env = "BEAMOPT_HEADER_READ_TIMEOUT",
        default_value_t = 10.0,
        value_name = "SECONDS"
    )]
    pub header_read_timeout: f64,
    /// Seconds for a request's body to arrive after its head (408 beyond).
    #[arg(long, env = "BEAMOPT_BODY_READ_TIMEOUT", default_value_t = 30.0, value_name = "SECONDS")]
    pub body_read_timeout: f64,
    /// Open client connections at once; more wait for one to close (keep it below `ulimit -n`).
    #[arg(long, env = "BEAMOPT_MAX_CONNECTIONS", default_value_t = 512)]
    pub max_connections: usize,
    #[command(flatten)]
    pub admission: AdmissionArgs,
}

/// Bounds on request-time work: beyond them, 429 with `Retry-After` (or 422 for storage).
#[derive(clap::Args)]
pub struct AdmissionArgs {
    /// `POST /v1/simulations` under way at once per tenant.
    #[arg(long, env = "BEAMOPT_MAX_SIMULATIONS_PER_TENANT", default_value_t = ServiceLimits::default().simulations_per_tenant)]
    pub max_simulations_per_tenant: usize,
    /// `POST /v1/simulations` under way at once in all (the threads of their own pool).
    #[arg(long, env = "BEAMOPT_MAX_SIMULATIONS", default_value_t = ServiceLimits::default().simulations_total)]
    pub max_simulations: usize,
    /// Open event streams per tenant.
    #[arg(long, env = "BEAMOPT_MAX_STREAMS_PER_TENANT", default_value_t = ServiceLimits::default().streams_per_tenant)]
    pub max_streams_per_tenant: usize,
    /// Open event streams in all.
    #[arg(long, env = "BEAMOPT_MAX_STREAMS", default_value_t = ServiceLimits::default().streams_total)]
    pub max_streams: usize,
    /// Storage one job may take, as projected at submission, in MiB.
    #[arg(long, env = "BEAMOPT_MAX_JOB_STORAGE_MB", default_value_t = ServiceLimits::default().storage_per_job >> 20)]
    pub max_job_storage_mb: u64,
    /// Storage all of one tenant's jobs may take, as projected at submission, in MiB.
    #[arg(long, env = "BEAMOPT_MAX_TENANT_STORAGE_MB", default_value_t = ServiceLimits::default().storage_per_tenant >> 20)]
    pub max_tenant_storage_mb: u64,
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
    /// Nice steps the job threads run below the API's (0–19; 0: the same priority): on a machine
    /// that runs beamopt alone, requests are then answered sooner while jobs keep every core busy.
    #[arg(long, env = "BEAMOPT_JOB_NICENESS", value_name = "STEPS",
          default_value_t = beamopt::jobs::thread_priority::DEFAULT_JOB_NICENESS,
          value_parser = clap::value_parser!(u8).range(0..=19))]
    pub job_niceness: u8,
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
        let store =
            service::open_store(&args.database.database_url).await.map_err(|e| e.to_string())?;
        let shutdown = CancellationToken::new();
        tokio::spawn(stop_on_signal(shutdown.clone()));
        let config = worker_config(&args.worker)?;
        let worker = Worker::new(store.clone(), config, Arc::new(Notify::new()))
            .map_err(|e| e.to_string())?;
        worker.run(shutdown).await;
        store.close().await;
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

fn worker_config(args: &WorkerArgs) -> Result<WorkerConfig, String> {
    if !(args.lease_seconds.is_finite() && args.lease_seconds >= 0.3) {
        return Err(format!("--lease-seconds: must be at least 0.3 (got {})", args.lease_seconds));
    }
    if args.max_attempts == 0 {
        return Err("--max-attempts: must be at least 1".into());
    }
    Ok(WorkerConfig {
        name: default_name(0),
        threads: Some(
            args.threads.unwrap_or_else(|| {
                std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
            }),
        ),
        job_niceness: args.job_niceness,
        job_time_slice: Some(beamopt::jobs::thread_priority::DEFAULT_JOB_TIME_SLICE),
        lease: Duration::from_secs_f64(args.lease_seconds),
        poll: Duration::from_secs(1),
    })
}

/// The service's configuration from the flags.
fn config(args: &ServeArgs) -> Result<Config, String> {
    let tokens = match &args.tokens {
        None => None,
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| format!("--tokens {}: {e}", path.display()))?;
            Some(Arc::new(
                Tokens::parse(&text, &path.display().to_string()).map_err(|e| e.to_string())?,
            ))
        }
    };
    if tokens.is_none() && !args.bind.ip().is_loopback() && !args.allow_open {
        return Err(format!(
            "--bind {}: refusing to serve without tokens on a non-loopback address; give --tokens FILE, or --allow-open",
            args.bind
        ));
    }
    if args.max_connections == 0 {
        return Err("--max-connections: must be at least 1".into());
    }
    let positive = |flag: &str, seconds: f64| {
        if seconds.is_finite() && seconds > 0.0 {
            Ok(Duration::from_secs_f64(seconds))
        } else {
            Err(format!("{flag}: must be a positive number of seconds (got {seconds})"))
        }
    };
    Ok(Config {
        database_url: args.database.database_url.clone(),
        workers: args.workers,
        worker: worker_config(&args.worker)?,
        tokens,
        limits: ServiceLimits {
            jobs: JobLimits {
                documents: Limits { input_bytes: args.max_body_bytes, ..Limits::default() },
                queued_per_tenant: args.max_queued_per_tenant,
                max_attempts: args.worker.max_attempts,
            },
            simulation_time: Duration::from_millis(args.simulation_time_limit_ms.max(1)),
            body_read: positive("--body-read-timeout", args.body_read_timeout)?,
            simulations_per_tenant: args.admission.max_simulations_per_tenant,
            simulations_total: args.admission.max_simulations,
            streams_per_tenant: args.admission.max_streams_per_tenant,
            streams_total: args.admission.max_streams,
            storage_per_job: args.admission.max_job_storage_mb.saturating_mul(1 << 20),
            storage_per_tenant: args.admission.max_tenant_storage_mb.saturating_mul(1 << 20),
        },
        connections: ConnectionLimits {
            header_read: positive("--header-read-timeout", args.header_read_timeout)?,
            max_connections: args.max_connections,
            ..ConnectionLimits::default()
        },
        designs: Default::default(),
        front_bodies: Default::default(),
        generation_histories: Default::default(),
    })
}

async fn serve_async(args: ServeArgs) -> Result<(), String> {
    init_tracing();
    let config = config(&args)?;
    let service = Service::open(config).await.map_err(|e| e.to_string())?;
    let listener = tokio::net::TcpListener::bind(args.bind)
        .await
        .map_err(|e| format!("--bind {}: {e}", args.bind))?;
    let shutdown = CancellationToken::new();
    tokio::spawn(stop_on_signal(shutdown.clone()));
    let address = listener.local_addr().map_err(|e| e.to_string())?;
    // The address on stdout, for scripts and tests that bind port 0.
    println!("listening on http://{address}");
    tracing::info!(%address, workers = args.workers, database = %redact(&args.database.database_url), "serving");
    service.run(listener, shutdown).await.map_err(|e| e.to_string())?;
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
