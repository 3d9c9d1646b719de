//! The worker loop: claim a job, run it (see `execute`), repeat; wake on a new job or poll. One
//! worker runs one job at a time on its rayon pool; the lease is renewed by a heartbeat task
//! while rayon computes.

use std::sync::Arc;
use std::time::Duration;

use tokio::sync::Notify;
use tokio_util::sync::CancellationToken;

use super::{execute, thread_priority};
use crate::store::Store;

/// How a worker runs.
#[derive(Debug, Clone)]
pub struct WorkerConfig {
    /// Written into the lease and the attempts table (host, process and worker number).
    pub name: String,
    /// Threads of its rayon pool; `None`: rayon's global pool (every core).
    pub threads: Option<usize>,
    /// Nice steps its own pool's threads run below the process, and the time slice they ask
    /// for (see [`thread_priority`]); the global pool's threads are left as they are.
    pub job_niceness: u8,
    pub job_time_slice: Option<Duration>,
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
            job_niceness: thread_priority::DEFAULT_JOB_NICENESS,
            job_time_slice: Some(thread_priority::DEFAULT_JOB_TIME_SLICE),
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
            Some(n) => {
                let (niceness, slice) = (config.job_niceness, config.job_time_slice);
                let yield_to_the_api = move |_| {
                    if let Some(slice) = slice {
                        thread_priority::ask_for_time_slice(slice);
                    }
                    thread_priority::lower_this_thread(niceness);
                };
                Some(Arc::new(
                    rayon::ThreadPoolBuilder::new()
                        .num_threads(n)
                        .thread_name(|i| format!("beamopt-worker-{i}"))
                        .start_handler(yield_to_the_api)
                        .build()?,
                ))
            }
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

#[cfg(all(test, target_os = "linux"))]
mod tests {
    use super::*;
    use crate::jobs::thread_priority::{this_thread_nice, this_thread_time_slice};

    #[tokio::test]
    async fn its_pool_threads_run_below_the_process() {
        let dir = std::env::temp_dir().join(format!("beamopt-nice-{}", uuid::Uuid::new_v4()));
        std::fs::create_dir_all(&dir).unwrap();
        let store = crate::store::open(&format!("sqlite://{}", dir.join("jobs.db").display()))
            .await
            .unwrap();
        let ours = this_thread_nice().unwrap();
        let pool_threads = |job_niceness, job_time_slice| {
            let config = WorkerConfig {
                threads: Some(1),
                job_niceness,
                job_time_slice,
                ..WorkerConfig::default()
            };
            let worker = Worker::new(store.clone(), config, Arc::new(Notify::new())).unwrap();
            worker.pool.unwrap().install(|| (this_thread_nice(), this_thread_time_slice()))
        };
        let slice = Duration::from_millis(30);
        assert_eq!(pool_threads(4, Some(slice)), (Some((ours + 4).min(19)), Some(slice)));
        let (nice, unasked) = pool_threads(0, None);
        assert_eq!(nice, Some(ours));
        assert_ne!(unasked, Some(slice));
        store.close().await;
        let _ = std::fs::remove_dir_all(&dir);
    }
}
