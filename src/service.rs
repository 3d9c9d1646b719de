//! The HTTP job service as a library: [`run`] opens the store, starts this process's workers and
//! serves the API on a listener the caller bound, until `shutdown` is cancelled; then running
//! jobs go back to the queue with their last checkpoint and the store is closed. `beamopt serve`
//! parses flags into a [`Config`] and calls it; tests call it in-process on port 0.
//!
//! Connections are bounded here (see [`connections`]): each request's head and body must
//! arrive within their time limits, idle keep-alive connections are closed, and at most
//! [`ConnectionLimits::max_connections`] are open at once.

use std::sync::{Arc, OnceLock};
use std::time::Duration;

use tokio::net::TcpListener;
use tokio::sync::Notify;
use tokio_util::sync::CancellationToken;

use crate::http::{self, AppState, FrontBodies, GenerationHistories, ServiceLimits, Tokens};
use crate::jobs::designs::DesignCache;
use crate::jobs::worker::{default_name, WorkerError};
use crate::jobs::{Worker, WorkerConfig};
use crate::store::{self, Store, StoreError};

mod connections;

pub use connections::ConnectionLimits;

/// Everything a service needs; [`Config::new`] gives the contract's defaults.
#[derive(Clone)]
pub struct Config {
    /// `sqlite://PATH` (created if missing) or `postgres://…`.
    pub database_url: String,
    /// Workers in this process (each runs one job at a time); 0 makes a pure API node.
    pub workers: usize,
    /// Each worker's settings (its name is made per worker).
    pub worker: WorkerConfig,
    /// Tenants and their tokens; `None` serves without authentication.
    pub tokens: Option<Arc<Tokens>>,
    pub limits: ServiceLimits,
    pub connections: ConnectionLimits,
    /// The cache of simulated designs the API reads through (shared, so that a caller can see
    /// how many simulations reads cost).
    pub designs: Arc<DesignCache>,
    /// The API's caches of serialised fronts and hypervolume histories (shared, so that a
    /// caller can turn them off to measure them).
    pub front_bodies: Arc<FrontBodies>,
    pub generation_histories: Arc<GenerationHistories>,
}

impl Config {
    pub fn new(database_url: impl Into<String>) -> Self {
        Self {
            database_url: database_url.into(),
            workers: 1,
            worker: WorkerConfig::default(),
            tokens: None,
            limits: ServiceLimits::default(),
            connections: ConnectionLimits::default(),
            designs: Arc::default(),
            front_bodies: Arc::default(),
            generation_histories: Arc::default(),
        }
    }
}

/// Why a service did not start or stopped early.
#[derive(Debug, thiserror::Error)]
pub enum ServiceError {
    /// The store could not be opened (unreachable, corrupt, locked by another process, …).
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error(transparent)]
    Worker(#[from] WorkerError),
    #[error("the simulations' thread pool: {0}")]
    SimulationPool(#[source] rayon::ThreadPoolBuildError),
    #[error("{0}")]
    Config(String),
    #[error("serving: {0}")]
    Serve(#[from] std::io::Error),
}

/// Opens the store and serves until `shutdown`: [`Service::open`] then [`Service::run`].
pub async fn run(
    config: Config,
    listener: TcpListener,
    shutdown: CancellationToken,
) -> Result<(), ServiceError> {
    Service::open(config).await?.run(listener, shutdown).await
}

/// A service whose store is open and ready, not yet serving.
pub struct Service {
    config: Config,
    store: Arc<dyn Store>,
}

impl Service {
    /// Opens the store (migrations, integrity, lock) and takes back the jobs a previous process
    /// of a single-owner store left running.
    pub async fn open(config: Config) -> Result<Self, ServiceError> {
        if config.worker.threads == Some(0) {
            return Err(ServiceError::Config("--threads: must be at least 1".into()));
        }
        let store = open_store(&config.database_url).await?;
        Ok(Self { config, store })
    }

    pub fn store(&self) -> &Arc<dyn Store> {
        &self.store
    }

    /// Serves the API on `listener` with this process's workers until `shutdown`; then waits
    /// for open requests and for each worker to hand its job back, and closes the store.
    pub async fn run(
        self,
        listener: TcpListener,
        shutdown: CancellationToken,
    ) -> Result<(), ServiceError> {
        let Self { config, store } = self;
        let wake = Arc::new(Notify::new());
        let state = AppState {
            store: store.clone(),
            tokens: config.tokens.clone(),
            limits: Arc::new(config.limits.clone()),
            designs: config.designs.clone(),
            front_bodies: config.front_bodies.clone(),
            generation_histories: config.generation_histories.clone(),
            wake_workers: wake.clone(),
            shutdown: shutdown.clone(),
            metrics: metrics_handle(),
            admission: Arc::new(
                http::Admissions::new(&config.limits).map_err(ServiceError::SimulationPool)?,
            ),
        };
        let mut workers = Vec::new();
        for n in 0..config.workers {
            let worker_config = WorkerConfig { name: default_name(n), ..config.worker.clone() };
            let worker = Worker::new(store.clone(), worker_config, wake.clone())?;
            workers.push(tokio::spawn(worker.run(shutdown.clone())));
        }
        let served =
            connections::serve(listener, http::app(state), config.connections, shutdown.clone())
                .await;
        // Whatever ended the serving, the workers stop too.
        shutdown.cancel();
        for worker in workers {
            // Each finishes its generation and hands its job back; never wait forever.
            if tokio::time::timeout(Duration::from_secs(20), worker).await.is_err() {
                tracing::warn!("a worker did not stop in time");
            }
        }
        store.close().await;
        served?;
        Ok(())
    }
}

/// Opens the store at `url` and takes back the jobs a previous process left running.
pub async fn open_store(url: &str) -> Result<Arc<dyn Store>, StoreError> {
    let store = store::open(url).await?;
    let orphans = store.reclaim_orphans().await?;
    if orphans > 0 {
        tracing::info!(
            orphans,
            "jobs left running by a previous process resume from their checkpoints"
        );
    }
    Ok(store)
}

/// The process's Prometheus recorder, installed by the first service (metrics are global to a
/// process: several services in one process share it). `None` if another recorder was
/// installed first.
fn metrics_handle() -> Option<metrics_exporter_prometheus::PrometheusHandle> {
    static HANDLE: OnceLock<Option<metrics_exporter_prometheus::PrometheusHandle>> =
        OnceLock::new();
    HANDLE
        .get_or_init(|| {
            let installed = metrics_exporter_prometheus::PrometheusBuilder::new()
                .set_buckets_for_metric(
                    metrics_exporter_prometheus::Matcher::Full(
                        "beamopt_http_request_duration_seconds".into(),
                    ),
                    &[
                        0.0005, 0.001, 0.002, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5,
                        10.0,
                    ],
                )
                .and_then(|builder| builder.install_recorder());
            match installed {
                Ok(handle) => Some(handle),
                Err(error) => {
                    tracing::warn!(%error, "metrics are not recorded");
                    None
                }
            }
        })
        .clone()
}
