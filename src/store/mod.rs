//! Storage of jobs, generations, checkpoints and attempts, in the domain's types. Clients reach
//! jobs through one tenant's handle ([`Store::tenant`] → [`TenantStore`]); workers speak the
//! [`WorkQueue`] protocol. Nothing outside this room writes SQL or holds a database pool.
//!
//! The job's lifecycle is written once (`lifecycle.rs`) over a small dialect seam
//! (`dialect.rs`), spoken by SQLite (`sqlite.rs`, the embedded default) and PostgreSQL
//! (`postgres.rs`, several machines), each with its SQL in `sql/<dialect>/`.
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

mod dialect;
mod front;
mod lifecycle;
pub mod postgres;
mod rows;
pub mod sqlite;
pub mod sqlite_file;
mod tenancy;
mod values;

pub use front::{FrontError, FrontMatrix, FrontRow};
pub use tenancy::TenantStore;
pub use values::{
    AccuracyRun, CountProgress, Layout, OptimizationProgress, Progress, RunDocument, StoredRun,
};

/// What a job computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JobKind {
    Optimization,
    Sweep,
    Accuracy,
}

/// Where a job is in its life: `queued → running → succeeded | failed | cancelled`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JobStatus {
    Queued,
    Running,
    Succeeded,
    Failed,
    Cancelled,
}

impl JobKind {
    pub const ALL: [Self; 3] = [Self::Optimization, Self::Sweep, Self::Accuracy];

    pub fn as_str(self) -> &'static str {
        match self {
            Self::Optimization => "optimization",
            Self::Sweep => "sweep",
            Self::Accuracy => "accuracy",
        }
    }

    pub fn parse(text: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.as_str() == text)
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

/// A job as stored (what clients see of it is `http`'s).
#[derive(Debug, Clone, PartialEq)]
pub struct Job {
    pub id: Uuid,
    pub tenant: String,
    pub kind: JobKind,
    pub status: JobStatus,
    pub label: Option<String>,
    pub created_at: DateTime<Utc>,
    pub started_at: Option<DateTime<Utc>>,
    pub finished_at: Option<DateTime<Utc>>,
    /// How many times a worker has claimed the job.
    pub attempts: u32,
    pub progress: Progress,
    pub error: Option<String>,
}

/// A job to create.
#[derive(Debug, Clone)]
pub struct NewJob {
    pub id: Uuid,
    pub label: Option<String>,
    /// The document as submitted.
    pub document: Value,
    /// The document the worker runs (the submitted one with references resolved); the job's
    /// kind is its kind.
    pub run_document: RunDocument,
    /// An optimisation's variables and objective kinds (to name stored fronts); `None` for
    /// other kinds.
    pub layout: Option<Layout>,
    pub progress: Progress,
    pub max_attempts: u32,
    /// `(Idempotency-Key, hash of the body)`.
    pub idempotency: Option<(String, String)>,
    /// The tenant's queue limit, checked in the same transaction as the insert.
    pub max_queued: usize,
    /// What the job may store at most, as projected at submission.
    pub projected_bytes: u64,
    /// The tenant's storage quota: the projections of all its jobs, this one included, must
    /// fit (checked in the same transaction as the insert).
    pub max_tenant_bytes: u64,
}

impl NewJob {
    pub fn kind(&self) -> JobKind {
        self.run_document.kind()
    }
}

/// The outcome of [`TenantStore::create_job`].
#[derive(Debug, Clone)]
pub enum Created {
    New(Job),
    /// The same idempotency key with the same body: the job created the first time.
    Existing(Job),
    /// The same idempotency key with another body.
    KeyReused,
    /// The tenant already has `max_queued` queued jobs.
    QueueFull,
    /// The tenant's jobs already project `stored` bytes: this one would take them over
    /// `max_tenant_bytes`.
    OverQuota {
        stored: u64,
    },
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
    pub run_document: RunDocument,
    /// The optimiser's state after the last stored generation, if any, as it was stored (the
    /// store does not read it: the worker's compact form, or an earlier version's JSON text).
    pub checkpoint: Option<Vec<u8>>,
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
#[derive(Debug, Clone, PartialEq)]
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

type BoxError = Box<dyn std::error::Error + Send + Sync>;

/// Why the store did not do what it was asked, by what the caller can do about it.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// The lease is no longer the job's current attempt: another worker took over, or the job
    /// was deleted.
    #[error("lease lost: the job was taken over or removed")]
    Fenced,
    /// The database cannot be reached or is busy (connection lost, pool exhausted, a lock or
    /// session timed out): worth trying again later (HTTP 503).
    #[error("database unavailable: {0}")]
    Unavailable(#[source] sqlx::Error),
    /// The write contradicts what is stored (a unique key: a generation stored twice).
    #[error("conflicts with what is stored: {0}")]
    Conflict(#[source] sqlx::Error),
    /// What is stored cannot be read back (a corrupt row, an undecodable front): a bug or a
    /// damaged database, never the client's fault (HTTP 500).
    #[error("stored {what} unreadable: {detail}")]
    Corrupt { what: &'static str, detail: String },
    /// Any other error of the database (HTTP 500).
    #[error("database: {0}")]
    Database(#[source] sqlx::Error),
    /// The store could not be opened (`subject` names the database, without a password).
    #[error("{subject}: {source}")]
    Open {
        subject: String,
        #[source]
        source: BoxError,
    },
}

impl StoreError {
    pub(crate) fn corrupt(what: &'static str, detail: impl std::fmt::Display) -> Self {
        Self::Corrupt { what, detail: detail.to_string() }
    }

    pub(crate) fn open(subject: impl Into<String>, source: impl Into<BoxError>) -> Self {
        Self::Open { subject: subject.into(), source: source.into() }
    }
}

impl From<sqlx::Error> for StoreError {
    fn from(error: sqlx::Error) -> Self {
        use sqlx::error::ErrorKind;
        match &error {
            sqlx::Error::Io(_)
            | sqlx::Error::Tls(_)
            | sqlx::Error::PoolTimedOut
            | sqlx::Error::PoolClosed
            | sqlx::Error::WorkerCrashed => Self::Unavailable(error),
            sqlx::Error::Decode(_)
            | sqlx::Error::ColumnDecode { .. }
            | sqlx::Error::ColumnNotFound(_)
            | sqlx::Error::TypeNotFound { .. } => {
                Self::Corrupt { what: "row", detail: error.to_string() }
            }
            sqlx::Error::Database(db) => match db.kind() {
                ErrorKind::UniqueViolation => Self::Conflict(error),
                _ if is_transient(
                    db.code().as_deref(),
                    db.try_downcast_ref::<sqlx::sqlite::SqliteError>().is_some(),
                ) =>
                {
                    Self::Unavailable(error)
                }
                _ => Self::Database(error),
            },
            _ => Self::Database(error),
        }
    }
}

/// Database error codes that pass: SQLite's BUSY and LOCKED (with their extended codes),
/// PostgreSQL's connection exceptions (08…), serialization failures and deadlocks (40…),
/// lock timeouts (55P03), shutdowns (57P…) and idle-session timeouts (25P03).
fn is_transient(code: Option<&str>, sqlite: bool) -> bool {
    match code {
        None => false,
        Some(code) if sqlite => code.parse::<i32>().is_ok_and(|c| matches!(c & 0xff, 5 | 6)),
        Some(code) => {
            ["08", "40", "57P"].iter().any(|class| code.starts_with(class))
                || matches!(code, "55P03" | "25P03")
        }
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

/// The storage of the service. Clients reach jobs only through [`Store::tenant`]; workers
/// through the [`WorkQueue`] protocol; the rest is for operations.
#[async_trait]
pub trait Store: WorkQueue {
    /// The handle through which every client-facing read and write of `tenant` goes.
    fn tenant<'a>(&'a self, tenant: &'a str) -> TenantStore<'a>;

    /// At start: jobs that a previous process of this single-owner store left `running` are
    /// treated as expired (that process is gone), so they resume at once. Shared stores wait
    /// for leases to expire instead.
    async fn reclaim_orphans(&self) -> StoreResult<u64>;
    async fn ready(&self) -> StoreResult<()>;
    /// Ends the store's connections at shutdown (SQLite: the write-ahead log is checkpointed into
    /// the database file and removed).
    async fn close(&self);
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

/// The worker's side: claim a job, hold its lease, record what it computes, end the attempt.
#[async_trait]
pub trait WorkQueue: Send + Sync + 'static {
    /// Claims the oldest queued job for `lease`, after ending or re-queueing the jobs whose
    /// lease expired.
    async fn claim(&self, worker: &str, lease: Duration) -> StoreResult<Option<Claimed>>;
    /// Extends the lease; [`StoreError::Fenced`] if it was lost.
    async fn renew(&self, lease: &Lease, duration: Duration) -> StoreResult<Ack>;
    /// Stores generations in the order given, the optimiser's checkpoint after the last (bytes
    /// the store keeps as they are) and the job's progress, in one transaction: a worker that
    /// fell behind stores what queued up in one commit, with one checkpoint.
    async fn record_generations(
        &self,
        lease: &Lease,
        records: &[GenerationRecord],
        checkpoint: &[u8],
        progress: &OptimizationProgress,
    ) -> StoreResult<Ack>;
    /// [`record_generations`](Self::record_generations) of one generation.
    async fn record_generation(
        &self,
        lease: &Lease,
        record: &GenerationRecord,
        checkpoint: &[u8],
        progress: &OptimizationProgress,
    ) -> StoreResult<Ack> {
        self.record_generations(lease, std::slice::from_ref(record), checkpoint, progress).await
    }
    async fn record_progress(&self, lease: &Lease, progress: &Progress) -> StoreResult<Ack>;
    async fn finish(&self, lease: &Lease, outcome: Outcome) -> StoreResult<()>;
    async fn attempts(&self, job: Uuid) -> StoreResult<Vec<AttemptRecord>>;
}

/// Opens the store a database URL names: `sqlite://PATH` (created if missing) or
/// `postgres://…` (or `postgresql://…`). Migrations are applied.
pub async fn open(url: &str) -> StoreResult<std::sync::Arc<dyn Store>> {
    if url.starts_with("postgres://") || url.starts_with("postgresql://") {
        Ok(std::sync::Arc::new(lifecycle::SqlStore { db: postgres::Postgres::open(url).await? }))
    } else if let Some(path) = url.strip_prefix("sqlite://").or_else(|| url.strip_prefix("sqlite:"))
    {
        Ok(std::sync::Arc::new(lifecycle::SqlStore { db: sqlite::Sqlite::open(path).await? }))
    } else {
        Err(StoreError::open(
            "--database-url",
            format!("expected sqlite://PATH or postgres://…, got {url:?}"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn database_errors_are_told_apart_by_what_the_caller_can_do() {
        assert!(matches!(StoreError::from(sqlx::Error::PoolTimedOut), StoreError::Unavailable(_)));
        let io = std::io::Error::new(std::io::ErrorKind::ConnectionReset, "reset");
        assert!(matches!(StoreError::from(sqlx::Error::Io(io)), StoreError::Unavailable(_)));
        let missing = sqlx::Error::ColumnNotFound("front".into());
        assert!(matches!(StoreError::from(missing), StoreError::Corrupt { .. }));
        let other = sqlx::Error::Protocol("unexpected message".into());
        let other = StoreError::from(other);
        assert!(matches!(other, StoreError::Database(_)));
        // The source travels with it.
        assert!(std::error::Error::source(&other).is_some());
    }

    #[test]
    fn busy_and_lost_sessions_pass_other_codes_do_not() {
        for code in ["5", "517", "6", "262"] {
            assert!(is_transient(Some(code), true), "SQLite {code}");
        }
        for code in ["2067", "19", "11", "26"] {
            assert!(!is_transient(Some(code), true), "SQLite {code}");
        }
        for code in ["08006", "40001", "40P01", "55P03", "57P01", "25P03"] {
            assert!(is_transient(Some(code), false), "PostgreSQL {code}");
        }
        // 42501 (insufficient privilege) & 0xff is 5, SQLite's BUSY: the backends are apart.
        for code in ["23505", "42P01", "42501"] {
            assert!(!is_transient(Some(code), false), "PostgreSQL {code}");
        }
        assert!(!is_transient(None, true));
    }
}
