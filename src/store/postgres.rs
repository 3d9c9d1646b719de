//! PostgreSQL: the store shared by API nodes and workers on several machines. The behaviour is
//! the SQLite store's (`sqlite.rs`), with what many processes need on top:
//! - Claiming locks the candidate row with `FOR UPDATE SKIP LOCKED`, so concurrent claimers
//!   never wait on each other and never take the same job; the other worker writes re-check their
//!   fence on the row's latest version (READ COMMITTED), so a lease that was taken over is refused.
//! - Sessions idle inside a transaction for 10 s are ended by the server, so a worker stopped
//!   mid-transaction cannot hold its job's row lock (and keep it from being taken over) forever.
//! - Leases and attempt times come from the database's clock (`now()`), so machines whose clocks
//!   disagree still agree on when a lease expired.
//! - Creating a job takes a transaction-scoped advisory lock on its tenant, so the queue limit
//!   and the idempotency key hold under concurrent submissions, as `BEGIN IMMEDIATE` gives SQLite.
//! - [`Store::changes`] comes from `LISTEN beamopt_jobs`: every writing transaction sends
//!   `pg_notify` with the job's id, delivered to every node on commit. A background task relays
//!   the notifications into a broadcast channel; when its connection is lost it reconnects and
//!   then sends [`ANY_JOB`], because notifications sent meanwhile are gone.

use std::str::FromStr;
use std::time::Duration;

use async_trait::async_trait;
use serde_json::Value;
use sqlx::postgres::{PgConnectOptions, PgListener, PgPool, PgPoolOptions, PgRow};
use sqlx::{ConnectOptions, Connection, Postgres, Row, Transaction};
use tokio::sync::broadcast;
use tokio::task::JoinHandle;
use uuid::Uuid;

use super::{
    Ack, AttemptRecord, Change, Claimed, Counts, Created, FrontMatrix, GenerationRecord,
    GenerationSummary, Job, JobKind, JobQuery, JobStatus, Lease, NewJob, Outcome, Store,
    StoreError, StoreResult, ANY_JOB,
};

/// The notification channel; each payload is one job id.
pub const CHANNEL: &str = "beamopt_jobs";

/// The `application_name` of the connection that listens (to find it in `pg_stat_activity`).
pub const LISTENER_APPLICATION: &str = "beamopt-listener";

pub struct PostgresStore {
    pool: PgPool,
    changes: broadcast::Sender<Uuid>,
    relay: JoinHandle<()>,
}

const JOB_COLUMNS: &str = "id, tenant, kind, status, label, created_at, started_at, finished_at, \
                           attempts, progress, error";

/// The fence of every worker write, on `$1..$3`: the lease must still be the job's current
/// attempt. The update's own values are `$4` onwards.
const FENCE: &str = "id = $1 AND attempts = $2 AND lease_owner = $3 AND status = 'running'";

/// How long the server lets a session sit idle inside a transaction before ending it.
const IDLE_IN_TRANSACTION: &str = "10s";

/// Advisory lock class of job creation (the second key is the tenant's hash).
const CREATE_LOCK: i32 = 0x6265_616d; // "beam"

impl PostgresStore {
    /// Connects to the database `url` names and applies `migrations/postgres/`. Errors name the
    /// database without its password.
    pub async fn open(url: &str) -> Result<Self, String> {
        let options = PgConnectOptions::from_str(url)
            .map_err(|e| format!("database {}: {e}", redact(url)))?
            // A process stopped inside a transaction (SIGSTOP, a frozen VM) would hold its job's
            // row lock, and so its job, for as long as it stays stopped; the server ends such
            // sessions instead. Every transaction here is a few statements with no computation
            // between them.
            .options([("idle_in_transaction_session_timeout", IDLE_IN_TRANSACTION)]);
        let failed = |e: &dyn std::fmt::Display| format!("database {}: {e}", describe(&options));
        // One direct connection first: it fails at once with the reason (refused, unknown
        // database, authentication), where a pool would retry until its timeout.
        let probe = options.connect().await.map_err(|e| failed(&e))?;
        probe.close().await.map_err(|e| failed(&e))?;
        let pool = PgPoolOptions::new()
            .max_connections(8)
            .acquire_timeout(Duration::from_secs(30))
            .connect_with(options.clone())
            .await
            .map_err(|e| failed(&e))?;
        sqlx::migrate!("./migrations/postgres").run(&pool).await.map_err(|e| failed(&e))?;
        let (changes, _) = broadcast::channel(1024);
        // Listening before `open` returns: no write made after it is missed.
        let listener = listen(&options).await.map_err(|e| failed(&e))?;
        let relay = tokio::spawn(relay(listener, options, changes.clone()));
        Ok(Self { pool, changes, relay })
    }

    async fn write(&self) -> StoreResult<Transaction<'static, Postgres>> {
        Ok(self.pool.begin().await?)
    }

    /// Tells every node that the job changed, when the transaction commits.
    async fn notify(tx: &mut Transaction<'static, Postgres>, job: Uuid) -> StoreResult<()> {
        sqlx::query("SELECT pg_notify($1, $2)")
            .bind(CHANNEL)
            .bind(job.to_string())
            .execute(&mut **tx)
            .await?;
        Ok(())
    }

    /// The job, its row locked until the transaction ends.
    async fn job_for_update(
        tx: &mut Transaction<'static, Postgres>,
        id: Uuid,
    ) -> StoreResult<Option<Job>> {
        let sql = format!("SELECT {JOB_COLUMNS} FROM jobs WHERE id = $1 FOR UPDATE");
        let row = sqlx::query(sqlx::AssertSqlSafe(sql)).bind(id).fetch_optional(&mut **tx).await?;
        row.map(|r| job_from_row(&r)).transpose()
    }

    async fn job_in(tx: &mut Transaction<'static, Postgres>, id: Uuid) -> StoreResult<Option<Job>> {
        let sql = format!("SELECT {JOB_COLUMNS} FROM jobs WHERE id = $1");
        let row = sqlx::query(sqlx::AssertSqlSafe(sql)).bind(id).fetch_optional(&mut **tx).await?;
        row.map(|r| job_from_row(&r)).transpose()
    }

    /// Ends the job's open attempt row.
    async fn end_attempt(
        tx: &mut Transaction<'static, Postgres>,
        job: Uuid,
        attempt: u32,
        outcome: &str,
    ) -> StoreResult<()> {
        sqlx::query(
            "UPDATE attempts SET ended_at = now(), outcome = $1 \
             WHERE job_id = $2 AND attempt = $3 AND ended_at IS NULL",
        )
        .bind(outcome)
        .bind(job)
        .bind(attempt as i32)
        .execute(&mut **tx)
        .await?;
        Ok(())
    }

    /// Applies a fenced update; `Fenced` if the lease is no longer current.
    async fn fenced(
        tx: &mut Transaction<'static, Postgres>,
        set: &str,
        binds: Vec<Bind>,
        lease: &Lease,
    ) -> StoreResult<Ack> {
        let sql = format!("UPDATE jobs SET {set} WHERE {FENCE} RETURNING cancel_requested");
        let mut query = sqlx::query(sqlx::AssertSqlSafe(sql))
            .bind(lease.job)
            .bind(lease.attempt as i32)
            .bind(lease.worker.clone());
        for bind in binds {
            query = match bind {
                Bind::Text(t) => query.bind(t),
                Bind::Jsonb(v) => query.bind(v),
                Bind::Seconds(s) => query.bind(s),
            };
        }
        let row = query.fetch_optional(&mut **tx).await?;
        match row {
            Some(row) => Ok(Ack { cancel_requested: row.try_get::<bool, _>(0)? }),
            None => Err(StoreError::Fenced),
        }
    }
}

impl Drop for PostgresStore {
    fn drop(&mut self) {
        self.relay.abort();
    }
}

enum Bind {
    /// Text, or `json` written as `$n::text::json` (kept exactly as serialised).
    Text(Option<String>),
    Jsonb(Value),
    Seconds(f64),
}

/// A dedicated connection listening on [`CHANNEL`].
async fn listen(options: &PgConnectOptions) -> Result<PgListener, sqlx::Error> {
    let pool = PgPoolOptions::new()
        .max_connections(1)
        .max_lifetime(None)
        .idle_timeout(None)
        .acquire_timeout(Duration::from_secs(10))
        .connect_with(options.clone().application_name(LISTENER_APPLICATION))
        .await?;
    let mut listener = PgListener::connect_with(&pool).await?;
    // A lost connection is reported at once; `relay` reconnects and tells the subscribers.
    listener.eager_reconnect(false);
    listener.listen(CHANNEL).await?;
    Ok(listener)
}

/// Relays notifications into `changes` until the store is dropped; after a lost connection,
/// reconnects (backing off up to 5 s) and sends [`ANY_JOB`].
async fn relay(
    mut listener: PgListener,
    options: PgConnectOptions,
    changes: broadcast::Sender<Uuid>,
) {
    loop {
        match listener.try_recv().await {
            Ok(Some(notification)) => match Uuid::parse_str(notification.payload()) {
                Ok(id) => {
                    let _ = changes.send(id);
                }
                Err(_) => {
                    tracing::warn!(payload = notification.payload(), "unexpected notification")
                }
            },
            Ok(None) | Err(_) => {
                tracing::warn!("database notifications: connection lost, reconnecting");
                let mut delay = Duration::from_millis(100);
                listener = loop {
                    match listen(&options).await {
                        Ok(listener) => break listener,
                        Err(error) => {
                            tracing::warn!(%error, "database notifications: reconnecting failed");
                            tokio::time::sleep(delay).await;
                            delay = (delay * 2).min(Duration::from_secs(5));
                        }
                    }
                };
                // Whatever was notified while nobody listened is lost: everything may have changed.
                let _ = changes.send(ANY_JOB);
            }
        }
    }
}

/// `postgres://user@host:port/database`: the URL without its password.
fn describe(options: &PgConnectOptions) -> String {
    format!(
        "postgres://{}@{}:{}/{}",
        options.get_username(),
        options.get_host(),
        options.get_port(),
        options.get_database().unwrap_or("")
    )
}

/// A URL that did not parse, without anything between `://` and `@` past the first `:`.
fn redact(url: &str) -> String {
    let Some((scheme, rest)) = url.split_once("://") else { return url.to_string() };
    let authority_end = rest.find('/').unwrap_or(rest.len());
    let (authority, path) = rest.split_at(authority_end);
    let path = path.split_once('?').map_or(path, |(p, _)| p);
    match authority.rsplit_once('@') {
        Some((user, host)) => {
            let user = user.split_once(':').map_or(user, |(u, _)| u);
            format!("{scheme}://{user}@{host}{path}")
        }
        None => format!("{scheme}://{authority}{path}"),
    }
}

fn decode_error(what: &str, detail: impl std::fmt::Display) -> StoreError {
    StoreError::Database(format!("stored {what} unreadable: {detail}"))
}

fn json(text: &str, what: &str) -> StoreResult<Value> {
    serde_json::from_str(text).map_err(|e| decode_error(what, e))
}

fn job_from_row(row: &PgRow) -> StoreResult<Job> {
    let kind: String = row.try_get("kind")?;
    let status: String = row.try_get("status")?;
    Ok(Job {
        id: row.try_get("id")?,
        tenant: row.try_get("tenant")?,
        kind: JobKind::parse(&kind).ok_or_else(|| decode_error("job kind", &kind))?,
        status: JobStatus::parse(&status).ok_or_else(|| decode_error("job status", &status))?,
        label: row.try_get("label")?,
        created_at: row.try_get("created_at")?,
        started_at: row.try_get("started_at")?,
        finished_at: row.try_get("finished_at")?,
        attempts: row.try_get::<i32, _>("attempts")? as u32,
        progress: row.try_get("progress")?,
        error: row.try_get("error")?,
    })
}

const GENERATION_COLUMNS: &str = "generation, evaluations, hypervolume, elapsed_seconds, front";

fn generation_from_row(row: &PgRow) -> StoreResult<GenerationRecord> {
    let blob: Vec<u8> = row.try_get("front")?;
    Ok(GenerationRecord {
        generation: row.try_get::<i64, _>("generation")? as u64,
        evaluations: row.try_get::<i64, _>("evaluations")? as u64,
        hypervolume: row.try_get("hypervolume")?,
        elapsed_seconds: row.try_get("elapsed_seconds")?,
        front: FrontMatrix::decode(&blob).map_err(|e| decode_error("front", e))?,
    })
}

/// Ends a transaction that changed nothing before returning: a dropped transaction rolls back
/// only when its connection is next used, and until then it keeps its locks (rows that claimers
/// would skip; SQLite's write lock).
async fn finish_early<T>(
    tx: Transaction<'static, Postgres>,
    value: StoreResult<T>,
) -> StoreResult<T> {
    tx.rollback().await?;
    value
}
#[async_trait]
impl Store for PostgresStore {
    async fn create_job(&self, job: NewJob) -> StoreResult<Created> {
        let mut tx = self.write().await?;
        // One creation per tenant at a time: the count and the key below stay true until commit.
        sqlx::query("SELECT pg_advisory_xact_lock($1, hashtext($2))")
            .bind(CREATE_LOCK)
            .bind(&job.tenant)
            .execute(&mut *tx)
            .await?;
        if let Some((key, hash)) = &job.idempotency {
            let existing = sqlx::query(
                "SELECT id, body_hash FROM jobs WHERE tenant = $1 AND idempotency_key = $2",
            )
            .bind(&job.tenant)
            .bind(key)
            .fetch_optional(&mut *tx)
            .await?;
            if let Some(row) = existing {
                let stored_hash: Option<String> = row.try_get("body_hash")?;
                if stored_hash.as_deref() != Some(hash.as_str()) {
                    return finish_early(tx, Ok(Created::KeyReused)).await;
                }
                let found = Self::job_in(&mut tx, row.try_get("id")?).await?;
                return finish_early(tx, Ok(found.map_or(Created::KeyReused, Created::Existing)))
                    .await;
            }
        }
        let queued: i64 =
            sqlx::query_scalar("SELECT COUNT(*) FROM jobs WHERE tenant = $1 AND status = 'queued'")
                .bind(&job.tenant)
                .fetch_one(&mut *tx)
                .await?;
        if queued as usize >= job.max_queued {
            return finish_early(tx, Ok(Created::QueueFull)).await;
        }
        let (key, hash) = job.idempotency.clone().unzip();
        sqlx::query(
            "INSERT INTO jobs (id, tenant, kind, status, label, document, run_document, layout, \
             max_attempts, progress, idempotency_key, body_hash) \
             VALUES ($1, $2, $3, 'queued', $4, $5::text::json, $6::text::json, $7, $8, $9, $10, $11)",
        )
        .bind(job.id)
        .bind(&job.tenant)
        .bind(job.kind.as_str())
        .bind(&job.label)
        .bind(job.document.to_string())
        .bind(job.run_document.to_string())
        .bind(&job.layout)
        .bind(job.max_attempts as i32)
        .bind(&job.progress)
        .bind(key)
        .bind(hash)
        .execute(&mut *tx)
        .await?;
        let created = Self::job_in(&mut tx, job.id).await?;
        Self::notify(&mut tx, job.id).await?;
        tx.commit().await?;
        created.map(Created::New).ok_or_else(|| decode_error("new job", "missing after insert"))
    }

    async fn job(&self, tenant: &str, id: Uuid) -> StoreResult<Option<Job>> {
        let sql = format!("SELECT {JOB_COLUMNS} FROM jobs WHERE id = $1 AND tenant = $2");
        let row = sqlx::query(sqlx::AssertSqlSafe(sql))
            .bind(id)
            .bind(tenant)
            .fetch_optional(&self.pool)
            .await?;
        row.map(|r| job_from_row(&r)).transpose()
    }

    async fn list_jobs(
        &self,
        tenant: &str,
        query: &JobQuery,
    ) -> StoreResult<(Vec<Job>, Option<i64>)> {
        let sql = format!(
            "SELECT seq, {JOB_COLUMNS} FROM jobs WHERE tenant = $1 \
             AND ($2::text IS NULL OR status = $2) AND ($3::bigint IS NULL OR seq < $3) \
             ORDER BY seq DESC LIMIT $4"
        );
        let rows = sqlx::query(sqlx::AssertSqlSafe(sql))
            .bind(tenant)
            .bind(query.status.map(JobStatus::as_str))
            .bind(query.before)
            .bind(query.limit as i64 + 1)
            .fetch_all(&self.pool)
            .await?;
        let mut jobs = Vec::with_capacity(rows.len());
        let mut last_seq = None;
        for row in rows.iter().take(query.limit) {
            jobs.push(job_from_row(row)?);
            last_seq = Some(row.try_get::<i64, _>("seq")?);
        }
        let next = if rows.len() > query.limit { last_seq } else { None };
        Ok((jobs, next))
    }

    async fn document(&self, tenant: &str, id: Uuid) -> StoreResult<Option<Value>> {
        let text: Option<String> =
            sqlx::query_scalar("SELECT document::text FROM jobs WHERE id = $1 AND tenant = $2")
                .bind(id)
                .bind(tenant)
                .fetch_optional(&self.pool)
                .await?;
        text.map(|t| json(&t, "document")).transpose()
    }

    async fn run_document(&self, tenant: &str, id: Uuid) -> StoreResult<Option<(Value, Value)>> {
        let row = sqlx::query(
            "SELECT run_document::text AS run_document, layout FROM jobs \
             WHERE id = $1 AND tenant = $2",
        )
        .bind(id)
        .bind(tenant)
        .fetch_optional(&self.pool)
        .await?;
        match row {
            None => Ok(None),
            Some(row) => Ok(Some((
                json(&row.try_get::<String, _>("run_document")?, "run document")?,
                row.try_get("layout")?,
            ))),
        }
    }

    async fn result(&self, tenant: &str, id: Uuid) -> StoreResult<Option<Value>> {
        let text: Option<Option<String>> =
            sqlx::query_scalar("SELECT result::text FROM jobs WHERE id = $1 AND tenant = $2")
                .bind(id)
                .bind(tenant)
                .fetch_optional(&self.pool)
                .await?;
        text.flatten().map(|t| json(&t, "result")).transpose()
    }

    async fn request_cancel(&self, tenant: &str, id: Uuid) -> StoreResult<Change> {
        let mut tx = self.write().await?;
        let Some(job) = Self::job_for_update(&mut tx, id).await?.filter(|j| j.tenant == tenant)
        else {
            return finish_early(tx, Ok(Change::NotFound)).await;
        };
        match job.status {
            JobStatus::Queued => {
                sqlx::query(
                    "UPDATE jobs SET status = 'cancelled', finished_at = now() WHERE id = $1",
                )
                .bind(id)
                .execute(&mut *tx)
                .await?;
            }
            JobStatus::Running => {
                sqlx::query("UPDATE jobs SET cancel_requested = true WHERE id = $1")
                    .bind(id)
                    .execute(&mut *tx)
                    .await?;
            }
            finished => return finish_early(tx, Ok(Change::Conflict(finished))).await,
        }
        let job = Self::job_in(&mut tx, id).await?;
        Self::notify(&mut tx, id).await?;
        tx.commit().await?;
        Ok(job.map_or(Change::NotFound, Change::Done))
    }

    async fn delete_job(&self, tenant: &str, id: Uuid) -> StoreResult<Change> {
        let mut tx = self.write().await?;
        let Some(job) = Self::job_for_update(&mut tx, id).await?.filter(|j| j.tenant == tenant)
        else {
            return finish_early(tx, Ok(Change::NotFound)).await;
        };
        if !job.status.is_finished() {
            return finish_early(tx, Ok(Change::Conflict(job.status))).await;
        }
        // Generations and attempts go with it (ON DELETE CASCADE).
        sqlx::query("DELETE FROM jobs WHERE id = $1").bind(id).execute(&mut *tx).await?;
        Self::notify(&mut tx, id).await?;
        tx.commit().await?;
        Ok(Change::Done(job))
    }

    async fn generations(&self, job: Uuid) -> StoreResult<Vec<GenerationSummary>> {
        let rows = sqlx::query(
            "SELECT generation, evaluations, hypervolume, front_size, elapsed_seconds \
             FROM generations WHERE job_id = $1 ORDER BY generation",
        )
        .bind(job)
        .fetch_all(&self.pool)
        .await?;
        rows.iter()
            .map(|row| {
                Ok(GenerationSummary {
                    generation: row.try_get::<i64, _>("generation")? as u64,
                    evaluations: row.try_get::<i64, _>("evaluations")? as u64,
                    hypervolume: row.try_get("hypervolume")?,
                    front_size: row.try_get::<i64, _>("front_size")? as u64,
                    elapsed_seconds: row.try_get("elapsed_seconds")?,
                })
            })
            .collect()
    }

    async fn front(
        &self,
        job: Uuid,
        generation: Option<u64>,
    ) -> StoreResult<Option<GenerationRecord>> {
        let sql = format!(
            "SELECT {GENERATION_COLUMNS} FROM generations \
             WHERE job_id = $1 AND ($2::bigint IS NULL OR generation = $2) \
             ORDER BY generation DESC LIMIT 1"
        );
        let row = sqlx::query(sqlx::AssertSqlSafe(sql))
            .bind(job)
            .bind(generation.map(|g| g as i64))
            .fetch_optional(&self.pool)
            .await?;
        row.map(|r| generation_from_row(&r)).transpose()
    }

    async fn generations_after(
        &self,
        job: Uuid,
        after: u64,
        limit: usize,
    ) -> StoreResult<Vec<GenerationRecord>> {
        let sql = format!(
            "SELECT {GENERATION_COLUMNS} FROM generations \
             WHERE job_id = $1 AND generation > $2 ORDER BY generation LIMIT $3"
        );
        let rows = sqlx::query(sqlx::AssertSqlSafe(sql))
            .bind(job)
            .bind(after as i64)
            .bind(limit as i64)
            .fetch_all(&self.pool)
            .await?;
        rows.iter().map(generation_from_row).collect()
    }

    async fn claim(&self, worker: &str, lease: Duration) -> StoreResult<Option<Claimed>> {
        let mut tx = self.write().await?;
        let claimed = loop {
            // The oldest claimable job nobody else is claiming right now. Under READ COMMITTED
            // the lock re-checks the condition on the row's latest version, so a job another
            // claimer just took is passed over, never taken twice.
            let row = sqlx::query(
                "SELECT id, status, attempts, failed_attempts, max_attempts, cancel_requested \
                 FROM jobs \
                 WHERE status = 'queued' OR (status = 'running' AND lease_expires_at < now()) \
                 ORDER BY seq LIMIT 1 FOR UPDATE SKIP LOCKED",
            )
            .fetch_optional(&mut *tx)
            .await?;
            let Some(row) = row else { break None };
            let id: Uuid = row.try_get("id")?;
            let attempts = row.try_get::<i32, _>("attempts")?;
            let mut failed = row.try_get::<i32, _>("failed_attempts")?;
            let max_attempts = row.try_get::<i32, _>("max_attempts")?;
            Self::notify(&mut tx, id).await?;
            if row.try_get::<String, _>("status")? == "running" {
                // Its worker stopped renewing the lease: that attempt failed.
                Self::end_attempt(&mut tx, id, attempts as u32, "lease expired").await?;
                failed += 1;
                sqlx::query("UPDATE jobs SET failed_attempts = $1 WHERE id = $2")
                    .bind(failed)
                    .bind(id)
                    .execute(&mut *tx)
                    .await?;
                if failed >= max_attempts {
                    sqlx::query(
                        "UPDATE jobs SET status = 'failed', finished_at = now(), \
                         lease_owner = NULL, lease_expires_at = NULL, error = $1 WHERE id = $2",
                    )
                    .bind(format!(
                        "the worker running this job stopped responding {failed} times \
                         (max_attempts {max_attempts})"
                    ))
                    .bind(id)
                    .execute(&mut *tx)
                    .await?;
                    continue;
                }
            }
            if row.try_get::<bool, _>("cancel_requested")? {
                sqlx::query(
                    "UPDATE jobs SET status = 'cancelled', finished_at = now(), \
                     lease_owner = NULL, lease_expires_at = NULL WHERE id = $1",
                )
                .bind(id)
                .execute(&mut *tx)
                .await?;
                continue;
            }
            let attempt = attempts + 1;
            let row = sqlx::query(
                "UPDATE jobs SET status = 'running', attempts = $1, lease_owner = $2, \
                 lease_expires_at = now() + make_interval(secs => $3), \
                 started_at = COALESCE(started_at, now()) WHERE id = $4 \
                 RETURNING run_document::text AS run_document, checkpoint::text AS checkpoint",
            )
            .bind(attempt)
            .bind(worker)
            .bind(lease.as_secs_f64())
            .bind(id)
            .fetch_one(&mut *tx)
            .await?;
            sqlx::query(
                "INSERT INTO attempts (job_id, attempt, worker, started_at) \
                 VALUES ($1, $2, $3, now())",
            )
            .bind(id)
            .bind(attempt)
            .bind(worker)
            .execute(&mut *tx)
            .await?;
            let checkpoint: Option<String> = row.try_get("checkpoint")?;
            let job =
                Self::job_in(&mut tx, id).await?.ok_or_else(|| decode_error("job", "vanished"))?;
            break Some(Claimed {
                lease: Lease { job: id, attempt: attempt as u32, worker: worker.to_string() },
                job,
                run_document: json(&row.try_get::<String, _>("run_document")?, "run document")?,
                checkpoint: checkpoint.map(|c| json(&c, "checkpoint")).transpose()?,
            });
        };
        tx.commit().await?;
        Ok(claimed)
    }

    async fn renew(&self, lease: &Lease, duration: Duration) -> StoreResult<Ack> {
        let mut tx = self.write().await?;
        let ack = Self::fenced(
            &mut tx,
            "lease_expires_at = now() + make_interval(secs => $4)",
            vec![Bind::Seconds(duration.as_secs_f64())],
            lease,
        )
        .await?;
        tx.commit().await?;
        Ok(ack)
    }

    async fn record_generation(
        &self,
        lease: &Lease,
        record: &GenerationRecord,
        checkpoint: &Value,
        progress: &Value,
    ) -> StoreResult<Ack> {
        let mut tx = self.write().await?;
        let ack = Self::fenced(
            &mut tx,
            "checkpoint = $4::text::json, progress = $5",
            vec![Bind::Text(Some(checkpoint.to_string())), Bind::Jsonb(progress.clone())],
            lease,
        )
        .await?;
        sqlx::query(
            "INSERT INTO generations (job_id, generation, evaluations, hypervolume, front_size, \
             elapsed_seconds, front) VALUES ($1, $2, $3, $4, $5, $6, $7)",
        )
        .bind(lease.job)
        .bind(record.generation as i64)
        .bind(record.evaluations as i64)
        .bind(record.hypervolume)
        .bind(record.front.len() as i64)
        .bind(record.elapsed_seconds)
        .bind(record.front.encode())
        .execute(&mut *tx)
        .await?;
        Self::notify(&mut tx, lease.job).await?;
        tx.commit().await?;
        Ok(ack)
    }

    async fn record_progress(&self, lease: &Lease, progress: &Value) -> StoreResult<Ack> {
        let mut tx = self.write().await?;
        let ack =
            Self::fenced(&mut tx, "progress = $4", vec![Bind::Jsonb(progress.clone())], lease)
                .await?;
        Self::notify(&mut tx, lease.job).await?;
        tx.commit().await?;
        Ok(ack)
    }

    async fn finish(&self, lease: &Lease, outcome: Outcome) -> StoreResult<()> {
        let mut tx = self.write().await?;
        let release = "lease_owner = NULL, lease_expires_at = NULL";
        let (set, binds, ended) = match outcome {
            Outcome::Succeeded { result } => (
                format!(
                    "status = 'succeeded', finished_at = now(), result = $4::text::json, \
                     error = NULL, {release}"
                ),
                vec![Bind::Text(Some(result.to_string()))],
                "succeeded".to_string(),
            ),
            Outcome::Cancelled { result } => (
                format!(
                    "status = 'cancelled', finished_at = now(), result = $4::text::json, {release}"
                ),
                vec![Bind::Text(result.map(|r| r.to_string()))],
                "cancelled".to_string(),
            ),
            Outcome::Released => {
                (format!("status = 'queued', {release}"), vec![], "released".to_string())
            }
            Outcome::Failed { error } => (
                format!(
                    "failed_attempts = failed_attempts + 1, error = $4, \
                     status = CASE WHEN failed_attempts + 1 >= max_attempts THEN 'failed' \
                     ELSE 'queued' END, \
                     finished_at = CASE WHEN failed_attempts + 1 >= max_attempts THEN now() \
                     ELSE NULL END, {release}"
                ),
                vec![Bind::Text(Some(error.clone()))],
                format!("failed: {error}"),
            ),
        };
        Self::fenced(&mut tx, &set, binds, lease).await?;
        Self::end_attempt(&mut tx, lease.job, lease.attempt, &ended).await?;
        Self::notify(&mut tx, lease.job).await?;
        tx.commit().await?;
        Ok(())
    }

    async fn attempts(&self, job: Uuid) -> StoreResult<Vec<AttemptRecord>> {
        let rows = sqlx::query(
            "SELECT attempt, worker, started_at, ended_at, outcome FROM attempts \
             WHERE job_id = $1 ORDER BY attempt",
        )
        .bind(job)
        .fetch_all(&self.pool)
        .await?;
        rows.iter()
            .map(|row| {
                Ok(AttemptRecord {
                    attempt: row.try_get::<i32, _>("attempt")? as u32,
                    worker: row.try_get("worker")?,
                    started_at: row.try_get("started_at")?,
                    ended_at: row.try_get("ended_at")?,
                    outcome: row.try_get("outcome")?,
                })
            })
            .collect()
    }

    async fn ready(&self) -> StoreResult<()> {
        let applied: i64 =
            sqlx::query_scalar("SELECT COUNT(*) FROM _sqlx_migrations WHERE success")
                .fetch_one(&self.pool)
                .await?;
        if applied == 0 {
            return Err(StoreError::Database("no migration applied".into()));
        }
        Ok(())
    }

    async fn counts(&self) -> StoreResult<Counts> {
        let rows = sqlx::query("SELECT status, COUNT(*) AS n FROM jobs GROUP BY status")
            .fetch_all(&self.pool)
            .await?;
        let mut counts = Counts::default();
        for row in rows {
            let status: String = row.try_get("status")?;
            if let Some(status) = JobStatus::parse(&status) {
                counts.by_status.push((status, row.try_get::<i64, _>("n")? as u64));
            }
        }
        counts.active_leases = sqlx::query_scalar::<_, i64>(
            "SELECT COUNT(*) FROM jobs WHERE status = 'running' AND lease_expires_at >= now()",
        )
        .fetch_one(&self.pool)
        .await? as u64;
        Ok(counts)
    }

    fn changes(&self) -> broadcast::Receiver<Uuid> {
        self.changes.subscribe()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn urls_in_errors_lose_their_password() {
        let options = PgConnectOptions::from_str("postgres://ann:s3cret@db.example:6543/jobs")
            .expect("a valid URL");
        assert_eq!(describe(&options), "postgres://ann@db.example:6543/jobs");
        assert_eq!(
            redact("postgres://ann:s3cret@db.example:bad/jobs?password=x"),
            "postgres://ann@db.example:bad/jobs"
        );
        assert_eq!(redact("postgresql://db/jobs"), "postgresql://db/jobs");
    }
}
