//! The worker loop: claim a job, run it (see `execute`), repeat; wake on a new job or poll. One
//! worker runs one job at a time on its rayon pool; the lease is renewed by a heartbeat task
//! while rayon computes.

use std::sync::Arc;
use std::time::Duration;

use tokio::sync::Notify;
use tokio_util::sync::CancellationToken;

use super::execute;
use crate::store::Store;

/// How a worker runs.
#[derive(Debug, Clone)]
pub struct WorkerConfig {
    /// Written into the lease and the attempts table (host, process and worker number).
    pub name: String,
    /// Threads of its rayon pool; `None`: rayon's global pool (every core).
    pub threads: Option<usize>,
    /// How long a claim holds without renewal; renewed every third of it.
    pub lease: Duration,
    /// How often to look for work when nothing wakes the worker.
    pub poll: Duration,
}

impl Default for WorkerConfig {
    fn default() -> Self {
        Self {
            name: default_name(0),
            threads: None,
            lease: Duration::from_secs(30),
            poll: Duration::from_secs(1),
        }
    }
}

/// `host:pid:n`, unique among live workers.
pub fn default_name(n: usize) -> String {
    let host = std::env::var("HOSTNAME").unwrap_or_else(|_| "localhost".into());
    format!("{host}:{}:{n}", std::process::id())
}

/// A worker that cannot be set up: its `--threads`.
#[derive(Debug, thiserror::Error)]
pub enum WorkerError {
    #[error("--threads: must be at least 1")]
    NoThreads,
    #[error("--threads: {0}")]
    Pool(#[from] rayon::ThreadPoolBuildError),
}

pub struct Worker {
    store: Arc<dyn Store>,
    config: WorkerConfig,
    pool: Option<Arc<rayon::ThreadPool>>,
    wake: Arc<Notify>,
}

impl Worker {
    pub fn new(
        store: Arc<dyn Store>,
        config: WorkerConfig,
        wake: Arc<Notify>,
    ) -> Result<Self, WorkerError> {
        let pool = match config.threads {
            None => None,
            Some(0) => return Err(WorkerError::NoThreads),
            Some(n) => Some(Arc::new(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .thread_name(|i| format!("beamopt-worker-{i}"))
                    .build()?,
            )),
        };
        Ok(Self { store, config, pool, wake })
    }

    /// Claims and runs jobs until `shutdown`; a running job is then stopped at its next
    /// generation and handed back to the queue with its last checkpoint.
    pub async fn run(self, shutdown: CancellationToken) {
        tracing::info!(worker = %self.config.name, "worker started");
        while !shutdown.is_cancelled() {
            match self.store.claim(&self.config.name, self.config.lease).await {
                Ok(Some(claimed)) => {
                    let job = claimed.job.id;
                    tracing::info!(%job, attempt = claimed.lease.attempt, kind = claimed.job.kind.as_str(), "claimed");
                    let context = execute::Context {
                        store: self.store.clone(),
                        pool: self.pool.clone(),
                        lease_duration: self.config.lease,
                        shutdown: shutdown.clone(),
                    };
                    execute::run(&context, claimed).await;
                    metrics::counter!("beamopt_jobs_run_total").increment(1);
                }
                Ok(None) => {
                    tokio::select! {
                        _ = self.wake.notified() => {}
                        _ = tokio::time::sleep(self.config.poll) => {}
                        _ = shutdown.cancelled() => {}
                    }
                }
                Err(error) => {
                    tracing::warn!(%error, "claiming failed; retrying");
                    tokio::select! {
                        _ = tokio::time::sleep(self.config.poll) => {}
                        _ = shutdown.cancelled() => {}
                    }
                }
            }
        }
        tracing::info!(worker = %self.config.name, "worker stopped");
    }
}
