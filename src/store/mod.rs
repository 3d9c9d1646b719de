//! Storage of jobs, generations, checkpoints and attempts: one [`Store`] trait in the domain's
//! types, implemented by [`sqlite::SqliteStore`] (the embedded default) and
//! [`postgres::PostgresStore`] (several machines). Nothing outside this room writes SQL or
//! holds a database pool.
//!
//! Every write a worker makes after claiming a job carries its [`Lease`]; the store applies it
//! only while that lease is the job's current attempt (fencing), so a worker presumed dead can no
//! longer change a job that someone else has taken over.

use std::time::Duration;

use async_trait::async_trait;
use chrono::{DateTime, Utc};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use uuid::Uuid;

mod front;
pub mod postgres;
pub mod sqlite;
pub mod sqlite_file;

pub use front::{FrontMatrix, FrontRow};

/// What a job computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum JobKind {
    Optimization,
    Sweep,
    Accuracy,
}

/// Where a job is in its life: `queued → running → succeeded | failed | cancelled`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum JobStatus {
    Queued,
    Running,
    Succeeded,
    Failed,
    Cancelled,
}

impl JobKind {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Optimization => "optimization",
            Self::Sweep => "sweep",
            Self::Accuracy => "accuracy",
        }
    }

    pub fn parse(text: &str) -> Option<Self> {
        [Self::Optimization, Self::Sweep, Self::Accuracy].into_iter().find(|k| k.as_str() == text)
    }
}

impl JobStatus {
    pub const ALL: [Self; 5] =
        [Self::Queued, Self::Running, Self::Succeeded, Self::Failed, Self::Cancelled];

    pub fn as_str(self) -> &'static str {
        match self {
            Self::Queued => "queued",
            Self::Running => "running",
            Self::Succeeded => "succeeded",
            Self::Failed => "failed",
            Self::Cancelled => "cancelled",
        }
    }

    pub fn parse(text: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.as_str() == text)
    }

    /// Succeeded, failed or cancelled: nothing will change any more.
    pub fn is_finished(self) -> bool {
        matches!(self, Self::Succeeded | Self::Failed | Self::Cancelled)
    }
}

/// A job as clients see it.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct Job {
    pub id: Uuid,
    #[serde(skip)]
    pub tenant: String,
    pub kind: JobKind,
    pub status: JobStatus,
    pub label: Option<String>,
    pub created_at: DateTime<Utc>,
    pub started_at: Option<DateTime<Utc>>,
    pub finished_at: Option<DateTime<Utc>>,
    /// How many times a worker has claimed the job.
    pub attempts: u32,
    /// Optimisations: `{generation, generations, evaluations, failures, hypervolume}`;
    /// sweeps: `{done, total, failures}`.
    #[schema(value_type = Object)]
    pub progress: Value,
    pub error: Option<String>,
}

/// A job to create.
#[derive(Debug, Clone)]
pub struct NewJob {
    pub id: Uuid,
    pub tenant: String,
    pub kind: JobKind,
    pub label: Option<String>,
    /// The document as submitted.
    pub document: Value,
    /// The document the worker runs (the submitted one with references resolved).
    pub run_document: Value,
    /// Variables and objective names of an optimisation (to name stored fronts), else null.
    pub layout: Value,
    pub progress: Value,
    pub max_attempts: u32,
    /// `(Idempotency-Key, hash of the body)`.
    pub idempotency: Option<(String, String)>,
    /// The tenant's queue limit, checked in the same transaction as the insert.
    pub max_queued: usize,
}

/// The outcome of [`Store::create_job`].
#[derive(Debug, Clone)]
pub enum Created {
    New(Job),
    /// The same idempotency key with the same body: the job created the first time.
    Existing(Job),
    /// The same idempotency key with another body.
    KeyReused,
    /// The tenant already has `max_queued` queued jobs.
    QueueFull,
}

/// A worker's claim on one attempt of a job; every write of the worker carries it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Lease {
    pub job: Uuid,
    pub attempt: u32,
    pub worker: String,
}

/// A job handed to a worker.
#[derive(Debug, Clone)]
pub struct Claimed {
    pub lease: Lease,
    pub job: Job,
    pub run_document: Value,
    /// The optimiser's state after the last stored generation, if any.
    pub checkpoint: Option<Value>,
}

/// One stored generation of an optimisation.
#[derive(Debug, Clone, PartialEq)]
pub struct GenerationRecord {
    pub generation: u64,
    pub evaluations: u64,
    pub hypervolume: f64,
    pub elapsed_seconds: f64,
    pub front: FrontMatrix,
}

/// The hypervolume history entry of a generation, without its front.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct GenerationSummary {
    pub generation: u64,
    pub evaluations: u64,
    pub hypervolume: f64,
    pub front_size: u64,
    pub elapsed_seconds: f64,
}

/// What the job's record answers to a worker's write: whether a client asked to cancel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Ack {
    pub cancel_requested: bool,
}

/// How an attempt ended.
#[derive(Debug, Clone)]
pub enum Outcome {
    Succeeded {
        result: Value,
    },
    Cancelled {
        result: Option<Value>,
    },
    /// The run failed; the job is queued again until it has failed `max_attempts` times.
    Failed {
        error: String,
    },
    /// The worker is shutting down: back to `queued`, to resume from the last checkpoint.
    Released,
}

/// The outcome of a client's request to cancel or delete.
#[derive(Debug, Clone, PartialEq)]
pub enum Change {
    Done(Job),
    NotFound,
    /// The job's status does not allow it.
    Conflict(JobStatus),
}

/// One attempt of a job, as recorded (to check that attempts never overlapped).
#[derive(Debug, Clone, PartialEq)]
pub struct AttemptRecord {
    pub attempt: u32,
    pub worker: String,
    pub started_at: DateTime<Utc>,
    pub ended_at: Option<DateTime<Utc>>,
    pub outcome: Option<String>,
}

#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// The lease is no longer the job's current attempt: another worker took over, or the job
    /// was deleted.
    #[error("lease lost: the job was taken over or removed")]
    Fenced,
    #[error("database: {0}")]
    Database(String),
}

impl From<sqlx::Error> for StoreError {
    fn from(error: sqlx::Error) -> Self {
        Self::Database(error.to_string())
    }
}

pub type StoreResult<T> = Result<T, StoreError>;

/// What [`Store::changes`] sends when any job may have changed (the nil UUID, never a job's id).
pub const ANY_JOB: Uuid = Uuid::nil();

/// Filter and page of [`Store::list_jobs`].
#[derive(Debug, Clone, Default)]
pub struct JobQuery {
    pub status: Option<JobStatus>,
    pub limit: usize,
    /// Only jobs older than this cursor (from the previous page).
    pub before: Option<i64>,
}

/// Jobs by status and the queue, for `/metrics`.
#[derive(Debug, Clone, Default)]
pub struct Counts {
    pub by_status: Vec<(JobStatus, u64)>,
    pub active_leases: u64,
}

/// The storage of the service. Tenants see only their own jobs: every client-facing read takes
/// the tenant.
#[async_trait]
pub trait Store: Send + Sync + 'static {
    // Clients.
    async fn create_job(&self, job: NewJob) -> StoreResult<Created>;
    async fn job(&self, tenant: &str, id: Uuid) -> StoreResult<Option<Job>>;
    /// A page of jobs, newest first, and the cursor of the next page.
    async fn list_jobs(
        &self,
        tenant: &str,
        query: &JobQuery,
    ) -> StoreResult<(Vec<Job>, Option<i64>)>;
    async fn document(&self, tenant: &str, id: Uuid) -> StoreResult<Option<Value>>;
    /// The document the worker runs and the layout of its fronts.
    async fn run_document(&self, tenant: &str, id: Uuid) -> StoreResult<Option<(Value, Value)>>;
    async fn result(&self, tenant: &str, id: Uuid) -> StoreResult<Option<Value>>;
    async fn request_cancel(&self, tenant: &str, id: Uuid) -> StoreResult<Change>;
    async fn delete_job(&self, tenant: &str, id: Uuid) -> StoreResult<Change>;
    async fn generations(&self, job: Uuid) -> StoreResult<Vec<GenerationSummary>>;
    /// Generation `generation`, or the latest stored one.
    async fn front(
        &self,
        job: Uuid,
        generation: Option<u64>,
    ) -> StoreResult<Option<GenerationRecord>>;
    /// Stored generations after `after`, oldest first, at most `limit`.
    async fn generations_after(
        &self,
        job: Uuid,
        after: u64,
        limit: usize,
    ) -> StoreResult<Vec<GenerationRecord>>;

    // Workers.
    /// Claims the oldest queued job (or one whose lease expired) for `lease` seconds.
    async fn claim(&self, worker: &str, lease: Duration) -> StoreResult<Option<Claimed>>;
    /// Extends the lease; [`StoreError::Fenced`] if it was lost.
    async fn renew(&self, lease: &Lease, duration: Duration) -> StoreResult<Ack>;
    /// Stores a generation, the optimiser's checkpoint after it and the job's progress, in one
    /// transaction.
    async fn record_generation(
        &self,
        lease: &Lease,
        record: &GenerationRecord,
        checkpoint: &Value,
        progress: &Value,
    ) -> StoreResult<Ack>;
    async fn record_progress(&self, lease: &Lease, progress: &Value) -> StoreResult<Ack>;
    async fn finish(&self, lease: &Lease, outcome: Outcome) -> StoreResult<()>;
    async fn attempts(&self, job: Uuid) -> StoreResult<Vec<AttemptRecord>>;

    // Operations.
    /// At start: jobs that a previous process of this single-owner store left `running` are
    /// treated as expired (that process is gone), so they resume at once. Shared stores wait
    /// for leases to expire instead.
    async fn reclaim_orphans(&self) -> StoreResult<u64> {
        Ok(0)
    }
    async fn ready(&self) -> StoreResult<()>;
    /// Ends the store's connections at shutdown (SQLite: the write-ahead log is checkpointed into
    /// the database file and removed).
    async fn close(&self) {}
    async fn counts(&self) -> StoreResult<Counts>;
    /// Wakes on every stored change of a job (its id), to push events without polling.
    ///
    /// A wake-up is a hint, not an event: consumers read what changed from the tables. Two
    /// cases mean "anything may have changed", and every consumer then re-reads whatever it
    /// follows: receiving [`ANY_JOB`] (the store may have missed changes, e.g. PostgreSQL's
    /// listener lost its connection and reconnected), and `RecvError::Lagged` (the receiver fell
    /// behind). A change can also be signalled more than once.
    fn changes(&self) -> tokio::sync::broadcast::Receiver<Uuid>;
}

/// Opens the store a database URL names: `sqlite://PATH` (created if missing) or
/// `postgres://…` (or `postgresql://…`). Migrations are applied.
pub async fn open(url: &str) -> Result<std::sync::Arc<dyn Store>, String> {
    if url.starts_with("postgres://") || url.starts_with("postgresql://") {
        Ok(std::sync::Arc::new(postgres::PostgresStore::open(url).await?))
    } else if let Some(path) = url.strip_prefix("sqlite://").or_else(|| url.strip_prefix("sqlite:"))
    {
        Ok(std::sync::Arc::new(sqlite::SqliteStore::open(path).await?))
    } else {
        Err(format!("--database-url: expected sqlite://PATH or postgres://…, got {url:?}"))
    }
}
