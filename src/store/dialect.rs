//! The seam between the job lifecycle (`lifecycle.rs`, written once) and a database: a
//! dialect runs its own SQL (the files under `sql/<dialect>/`, one statement each, parameters
//! `$1, $2, …` in the same order in both dialects) with dialect-neutral [`Arg`]s and returns
//! dialect-neutral [`Record`]s, which `rows.rs` decodes into the domain's types. What only one
//! database has (PostgreSQL's advisory lock and LISTEN relay, SQLite's single owner) is a
//! method of the dialect, not a branch of the lifecycle.

use async_trait::async_trait;
use chrono::{DateTime, Utc};
use tokio::sync::broadcast;
use uuid::Uuid;

use super::StoreResult;

/// A value bound to a statement's parameter.
#[derive(Debug, Clone)]
pub(super) enum Arg {
    /// A job's id: `uuid` in PostgreSQL, its hyphenated text in SQLite.
    Id(Uuid),
    Text(Option<String>),
    Int(Option<i64>),
    Real(f64),
    Blob(Vec<u8>),
}

/// One column's value as a dialect read it.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Cell {
    Null,
    Int(i64),
    Real(f64),
    Text(String),
    Blob(Vec<u8>),
    Bool(bool),
    Id(Uuid),
    Time(DateTime<Utc>),
}

/// One row: its columns by name.
#[derive(Debug, Clone, Default)]
pub(super) struct Record {
    pub columns: Vec<(String, Cell)>,
}

/// The statements of a dialect, one SQL file each (`sql/<dialect>/<name>.sql`).
pub(super) struct Statements {
    pub job: &'static str,
    pub job_to_change: &'static str,
    pub list_jobs: &'static str,
    pub document: &'static str,
    pub run_document: &'static str,
    pub result: &'static str,
    pub idempotent_job: &'static str,
    pub queued_of_tenant: &'static str,
    pub projected_of_tenant: &'static str,
    pub insert_job: &'static str,
    pub cancel_queued: &'static str,
    pub ask_to_cancel: &'static str,
    pub delete_job: &'static str,
    pub generations: &'static str,
    pub front: &'static str,
    pub generations_after: &'static str,
    pub reapable: &'static str,
    pub settle: &'static str,
    pub end_attempt: &'static str,
    pub claim_next: &'static str,
    pub start_attempt: &'static str,
    pub leased: &'static str,
    pub renew: &'static str,
    pub record_progress: &'static str,
    pub record_checkpoint: &'static str,
    pub insert_generation: &'static str,
    pub latest_chain: &'static str,
    pub attempts: &'static str,
    pub migrations_applied: &'static str,
    pub jobs_by_status: &'static str,
    pub live_leases: &'static str,
}

/// The [`Statements`] of the dialect whose files are in `sql/$dialect/`.
macro_rules! statements {
    ($dialect:literal) => {
        statements!($dialect; job, job_to_change, list_jobs, document, run_document, result,
            idempotent_job, queued_of_tenant, projected_of_tenant, insert_job, cancel_queued, ask_to_cancel,
            delete_job, generations, front, generations_after, reapable, settle, end_attempt,
            claim_next, start_attempt, leased, renew, record_progress, record_checkpoint,
            insert_generation, latest_chain, attempts, migrations_applied, jobs_by_status, live_leases)
    };
    ($dialect:literal; $($name:ident),*) => {
        $crate::store::dialect::Statements {
            $($name: include_str!(concat!("sql/", $dialect, "/", stringify!($name), ".sql")),)*
        }
    };
}
pub(super) use statements;

/// Where a statement runs: on the pool (a read of its own), or inside a transaction.
pub(super) enum On<'a, T> {
    Pool,
    Tx(&'a mut T),
}

/// How a dialect writes a job's id and reads a row.
pub(super) struct Codec<DB: sqlx::Database, I> {
    pub id: fn(Uuid) -> I,
    pub record: fn(&DB::Row) -> StoreResult<Record>,
}

/// Runs `sql` with `args` on `executor` and reads its rows with the dialect's codec.
pub(super) async fn fetch<'c, DB, E, I>(
    executor: E,
    sql: &'static str,
    args: Vec<Arg>,
    codec: &Codec<DB, I>,
) -> StoreResult<Vec<Record>>
where
    DB: sqlx::Database,
    E: sqlx::Executor<'c, Database = DB>,
    DB::Arguments: sqlx::IntoArguments<DB>,
    for<'t> I: sqlx::Encode<'t, DB> + sqlx::Type<DB>,
    for<'t> Option<String>: sqlx::Encode<'t, DB> + sqlx::Type<DB>,
    for<'t> Option<i64>: sqlx::Encode<'t, DB> + sqlx::Type<DB>,
    for<'t> f64: sqlx::Encode<'t, DB> + sqlx::Type<DB>,
    for<'t> Vec<u8>: sqlx::Encode<'t, DB> + sqlx::Type<DB>,
{
    let mut query = sqlx::query::<DB>(sql);
    for arg in args {
        query = match arg {
            Arg::Id(id) => query.bind((codec.id)(id)),
            Arg::Text(text) => query.bind(text),
            Arg::Int(int) => query.bind(int),
            Arg::Real(real) => query.bind(real),
            Arg::Blob(blob) => query.bind(blob),
        };
    }
    let rows = query.fetch_all(executor).await?;
    rows.iter().map(codec.record).collect()
}

/// What a statement returns.
pub(super) type Rows = StoreResult<Vec<Record>>;

/// A database the lifecycle can run on.
#[async_trait]
pub(super) trait Dialect: Send + Sync + 'static {
    /// A transaction.
    type Tx: Send;

    const STATEMENTS: &'static Statements;

    /// Opens a transaction that will write: it keeps concurrent writers of the same rows apart
    /// (SQLite: the write lock at once; PostgreSQL: row locks as statements take them).
    async fn begin(&self) -> StoreResult<Self::Tx>;

    /// Runs one statement.
    async fn run(&self, on: On<'_, Self::Tx>, sql: &'static str, args: Vec<Arg>) -> Rows;

    /// Runs one reading statement outside any transaction.
    async fn read(&self, sql: &'static str, args: Vec<Arg>) -> StoreResult<Vec<Record>> {
        self.run(On::Pool, sql, args).await
    }

    /// Commits and tells [`changes`](Self::changes) subscribers (on every node) about `changed`.
    async fn commit(&self, tx: Self::Tx, changed: &[Uuid]) -> StoreResult<()>;

    /// Ends a transaction that changed nothing. A dropped transaction rolls back only when its
    /// connection is next used, and until then keeps its locks.
    async fn rollback(&self, tx: Self::Tx) -> StoreResult<()>;

    /// Keeps other job creations of `tenant` out until `tx` ends, so that the queue limit and
    /// the idempotency key hold under concurrent submissions.
    async fn lock_tenant(&self, tx: &mut Self::Tx, tenant: &str) -> StoreResult<()>;

    /// See [`Store::reclaim_orphans`](super::Store::reclaim_orphans).
    async fn reclaim_orphans(&self) -> StoreResult<u64> {
        Ok(0)
    }

    /// Whether the database takes writes now (readiness); without a cheap probe, reads prove it.
    async fn probe_writes(&self) -> StoreResult<()> {
        Ok(())
    }

    /// Ends the connections at shutdown.
    async fn close(&self) {}

    fn changes(&self) -> broadcast::Receiver<Uuid>;
}
