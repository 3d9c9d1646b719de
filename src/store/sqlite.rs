//! The embedded store: one SQLite file in WAL mode, owned by one process. Every write
//! transaction opens with `BEGIN IMMEDIATE`, so it takes the write lock before it reads and waits
//! (busy_timeout) instead of failing with SQLITE_BUSY when it later wants to write; readers never
//! wait for the writer in WAL mode.

use std::str::FromStr;
use std::time::Duration;

use async_trait::async_trait;
use chrono::{DateTime, Utc};
use serde_json::Value;
use sqlx::sqlite::{
    SqliteConnectOptions, SqliteJournalMode, SqlitePool, SqlitePoolOptions, SqliteRow,
    SqliteSynchronous,
};
use sqlx::{Row, Sqlite, Transaction};
use tokio::sync::broadcast;
use uuid::Uuid;

use super::sqlite_file::{self, SqliteFile};
use super::{
    Ack, AttemptRecord, Change, Claimed, Counts, Created, FrontMatrix, GenerationRecord,
    GenerationSummary, Job, JobKind, JobQuery, JobStatus, Lease, NewJob, Outcome, Store,
    StoreError, StoreResult,
};

pub struct SqliteStore {
    pool: SqlitePool,
    changes: broadcast::Sender<Uuid>,
    file: SqliteFile,
}

const JOB_COLUMNS: &str = "id, tenant, kind, status, label, created_at, started_at, finished_at, \
                           attempts, progress, error";

/// The fence of every worker write: the lease must still be the job's current attempt.
const FENCE: &str = "id = ? AND attempts = ? AND lease_owner = ? AND status = 'running'";

impl SqliteStore {
    /// Opens (creating if missing) the database at `path` and applies `migrations/sqlite/`.
    pub async fn open(path: &str) -> Result<Self, String> {
        let describe = |e: &dyn std::fmt::Display| format!("database {path}: {e}");
        if std::path::Path::new(path).is_dir() {
            return Err(describe(&"is a directory, not a database file"));
        }
        let options = SqliteConnectOptions::from_str(&format!("sqlite://{path}"))
            .map_err(|e| describe(&e))?
            .create_if_missing(true)
            .journal_mode(SqliteJournalMode::Wal)
            .synchronous(SqliteSynchronous::Normal)
            .busy_timeout(Duration::from_secs(10))
            .foreign_keys(true);
        let mut file = SqliteFile::prepare(path, &options).await?;
        let pool = SqlitePoolOptions::new()
            .max_connections(8)
            .connect_with(options)
            .await
            .map_err(|e| describe(&e))?;
        sqlx::migrate!("./migrations/sqlite").run(&pool).await.map_err(|e| describe(&e))?;
        file.watch(pool.clone());
        let (changes, _) = broadcast::channel(1024);
        Ok(Self { pool, changes, file })
    }

    async fn write(&self) -> StoreResult<Transaction<'static, Sqlite>> {
        Ok(self.pool.begin_with("BEGIN IMMEDIATE").await?)
    }

    fn changed(&self, job: Uuid) {
        // No receiver is fine: nobody is streaming.
        let _ = self.changes.send(job);
    }

    async fn job_in(tx: &mut Transaction<'static, Sqlite>, id: Uuid) -> StoreResult<Option<Job>> {
        let sql = format!("SELECT {JOB_COLUMNS} FROM jobs WHERE id = ?");
        let row = sqlx::query(sqlx::AssertSqlSafe(sql))
            .bind(id.to_string())
            .fetch_optional(&mut **tx)
            .await?;
        row.map(|r| job_from_row(&r)).transpose()
    }

    /// Ends the job's open attempt row at `now` (the transaction's one clock reading, so an
    /// attempt taken over ends exactly when the next one starts).
    async fn end_attempt(
        tx: &mut Transaction<'static, Sqlite>,
        job: Uuid,
        attempt: u32,
        outcome: &str,
        now: i64,
    ) -> StoreResult<()> {
        sqlx::query(
            "UPDATE attempts SET ended_at = ?, outcome = ? WHERE job_id = ? AND attempt = ? AND ended_at IS NULL",
        )
        .bind(now)
        .bind(outcome)
        .bind(job.to_string())
        .bind(attempt as i64)
        .execute(&mut **tx)
        .await?;
        Ok(())
    }

    /// Applies a fenced update; `Fenced` if the lease is no longer current.
    async fn fenced(
        tx: &mut Transaction<'static, Sqlite>,
        set: &str,
        binds: Vec<Bind>,
        lease: &Lease,
    ) -> StoreResult<Ack> {
        let sql = format!("UPDATE jobs SET {set} WHERE {FENCE} RETURNING cancel_requested");
        let mut query = sqlx::query(sqlx::AssertSqlSafe(sql));
        for bind in binds {
            query = match bind {
                Bind::Text(t) => query.bind(t),
                Bind::Int(i) => query.bind(i),
            };
        }
        let row = query
            .bind(lease.job.to_string())
            .bind(lease.attempt as i64)
            .bind(lease.worker.clone())
            .fetch_optional(&mut **tx)
            .await?;
        match row {
            Some(row) => Ok(Ack { cancel_requested: row.try_get::<i64, _>(0)? != 0 }),
            None => Err(StoreError::Fenced),
        }
    }
}

enum Bind {
    Text(Option<String>),
    Int(i64),
}

/// Ends a transaction that changed nothing before returning: a dropped transaction rolls back
/// only when its connection is next used, and until then it keeps its locks (rows that claimers
/// would skip; SQLite's write lock).
async fn finish_early<T>(
    tx: Transaction<'static, Sqlite>,
    value: StoreResult<T>,
) -> StoreResult<T> {
    tx.rollback().await?;
    value
}
fn now_ms() -> i64 {
    Utc::now().timestamp_millis()
}

fn time(ms: Option<i64>) -> Option<DateTime<Utc>> {
    ms.and_then(DateTime::from_timestamp_millis)
}

fn decode_error(what: &str, detail: impl std::fmt::Display) -> StoreError {
    StoreError::Database(format!("stored {what} unreadable: {detail}"))
}

fn json(text: &str, what: &str) -> StoreResult<Value> {
    serde_json::from_str(text).map_err(|e| decode_error(what, e))
}

fn job_from_row(row: &SqliteRow) -> StoreResult<Job> {
    let id: String = row.try_get("id")?;
    let kind: String = row.try_get("kind")?;
    let status: String = row.try_get("status")?;
    let progress: String = row.try_get("progress")?;
    Ok(Job {
        id: Uuid::parse_str(&id).map_err(|e| decode_error("job id", e))?,
        tenant: row.try_get("tenant")?,
        kind: JobKind::parse(&kind).ok_or_else(|| decode_error("job kind", &kind))?,
        status: JobStatus::parse(&status).ok_or_else(|| decode_error("job status", &status))?,
        label: row.try_get("label")?,
        created_at: time(Some(row.try_get("created_at")?)).unwrap_or_default(),
        started_at: time(row.try_get("started_at")?),
        finished_at: time(row.try_get("finished_at")?),
        attempts: row.try_get::<i64, _>("attempts")? as u32,
        progress: json(&progress, "progress")?,
        error: row.try_get("error")?,
    })
}

fn generation_from_row(row: &SqliteRow) -> StoreResult<GenerationRecord> {
    let blob: Vec<u8> = row.try_get("front")?;
    Ok(GenerationRecord {
        generation: row.try_get::<i64, _>("generation")? as u64,
        evaluations: row.try_get::<i64, _>("evaluations")? as u64,
        hypervolume: row.try_get("hypervolume")?,
        elapsed_seconds: row.try_get("elapsed_seconds")?,
        front: FrontMatrix::decode(&blob).map_err(|e| decode_error("front", e))?,
    })
}

#[async_trait]
impl Store for SqliteStore {
    async fn create_job(&self, job: NewJob) -> StoreResult<Created> {
        let mut tx = self.write().await?;
        if let Some((key, hash)) = &job.idempotency {
            let existing = sqlx::query(
                "SELECT id, body_hash FROM jobs WHERE tenant = ? AND idempotency_key = ?",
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
                let id: String = row.try_get("id")?;
                let id = Uuid::parse_str(&id).map_err(|e| decode_error("job id", e))?;
                let found = Self::job_in(&mut tx, id).await?;
                return finish_early(tx, Ok(found.map_or(Created::KeyReused, Created::Existing)))
                    .await;
            }
        }
        let queued: i64 =
            sqlx::query_scalar("SELECT COUNT(*) FROM jobs WHERE tenant = ? AND status = 'queued'")
                .bind(&job.tenant)
                .fetch_one(&mut *tx)
                .await?;
        if queued as usize >= job.max_queued {
            return finish_early(tx, Ok(Created::QueueFull)).await;
        }
        let (key, hash) = job.idempotency.clone().unzip();
        sqlx::query(
            "INSERT INTO jobs (id, tenant, kind, status, label, document, run_document, layout, \
             created_at, max_attempts, progress, idempotency_key, body_hash) \
             VALUES (?, ?, ?, 'queued', ?, ?, ?, ?, ?, ?, ?, ?, ?)",
        )
        .bind(job.id.to_string())
        .bind(&job.tenant)
        .bind(job.kind.as_str())
        .bind(&job.label)
        .bind(job.document.to_string())
        .bind(job.run_document.to_string())
        .bind(job.layout.to_string())
        .bind(now_ms())
        .bind(job.max_attempts as i64)
        .bind(job.progress.to_string())
        .bind(key)
        .bind(hash)
        .execute(&mut *tx)
        .await?;
        let created = Self::job_in(&mut tx, job.id).await?;
        tx.commit().await?;
        self.changed(job.id);
        created.map(Created::New).ok_or_else(|| decode_error("new job", "missing after insert"))
    }

    async fn job(&self, tenant: &str, id: Uuid) -> StoreResult<Option<Job>> {
        let sql = format!("SELECT {JOB_COLUMNS} FROM jobs WHERE id = ? AND tenant = ?");
        let row = sqlx::query(sqlx::AssertSqlSafe(sql))
            .bind(id.to_string())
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
            "SELECT seq, {JOB_COLUMNS} FROM jobs WHERE tenant = ? AND (? IS NULL OR status = ?) \
             AND (? IS NULL OR seq < ?) ORDER BY seq DESC LIMIT ?"
        );
        let status = query.status.map(JobStatus::as_str);
        let rows = sqlx::query(sqlx::AssertSqlSafe(sql))
            .bind(tenant)
            .bind(status)
            .bind(status)
            .bind(query.before)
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
            sqlx::query_scalar("SELECT document FROM jobs WHERE id = ? AND tenant = ?")
                .bind(id.to_string())
                .bind(tenant)
                .fetch_optional(&self.pool)
                .await?;
        text.map(|t| json(&t, "document")).transpose()
    }

    async fn run_document(&self, tenant: &str, id: Uuid) -> StoreResult<Option<(Value, Value)>> {
        let row = sqlx::query("SELECT run_document, layout FROM jobs WHERE id = ? AND tenant = ?")
            .bind(id.to_string())
            .bind(tenant)
            .fetch_optional(&self.pool)
            .await?;
        match row {
            None => Ok(None),
            Some(row) => Ok(Some((
                json(&row.try_get::<String, _>("run_document")?, "run document")?,
                json(&row.try_get::<String, _>("layout")?, "layout")?,
            ))),
        }
    }

    async fn result(&self, tenant: &str, id: Uuid) -> StoreResult<Option<Value>> {
        let text: Option<Option<String>> =
            sqlx::query_scalar("SELECT result FROM jobs WHERE id = ? AND tenant = ?")
                .bind(id.to_string())
                .bind(tenant)
                .fetch_optional(&self.pool)
                .await?;
        text.flatten().map(|t| json(&t, "result")).transpose()
    }

    async fn request_cancel(&self, tenant: &str, id: Uuid) -> StoreResult<Change> {
        let mut tx = self.write().await?;
        let Some(job) = Self::job_in(&mut tx, id).await?.filter(|j| j.tenant == tenant) else {
            return finish_early(tx, Ok(Change::NotFound)).await;
        };
        match job.status {
            JobStatus::Queued => {
                sqlx::query("UPDATE jobs SET status = 'cancelled', finished_at = ? WHERE id = ?")
                    .bind(now_ms())
                    .bind(id.to_string())
                    .execute(&mut *tx)
                    .await?;
            }
            JobStatus::Running => {
                sqlx::query("UPDATE jobs SET cancel_requested = 1 WHERE id = ?")
                    .bind(id.to_string())
                    .execute(&mut *tx)
                    .await?;
            }
            finished => return finish_early(tx, Ok(Change::Conflict(finished))).await,
        }
        let job = Self::job_in(&mut tx, id).await?;
        tx.commit().await?;
        self.changed(id);
        Ok(job.map_or(Change::NotFound, Change::Done))
    }

    async fn delete_job(&self, tenant: &str, id: Uuid) -> StoreResult<Change> {
        let mut tx = self.write().await?;
        let Some(job) = Self::job_in(&mut tx, id).await?.filter(|j| j.tenant == tenant) else {
            return finish_early(tx, Ok(Change::NotFound)).await;
        };
        if !job.status.is_finished() {
            return finish_early(tx, Ok(Change::Conflict(job.status))).await;
        }
        for sql in [
            "DELETE FROM generations WHERE job_id = ?",
            "DELETE FROM attempts WHERE job_id = ?",
            "DELETE FROM jobs WHERE id = ?",
        ] {
            sqlx::query(sql).bind(id.to_string()).execute(&mut *tx).await?;
        }
        tx.commit().await?;
        self.changed(id);
        Ok(Change::Done(job))
    }

    async fn generations(&self, job: Uuid) -> StoreResult<Vec<GenerationSummary>> {
        let rows = sqlx::query(
            "SELECT generation, evaluations, hypervolume, front_size, elapsed_seconds \
             FROM generations WHERE job_id = ? ORDER BY generation",
        )
        .bind(job.to_string())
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
        let row = sqlx::query(
            "SELECT generation, evaluations, hypervolume, elapsed_seconds, front FROM generations \
             WHERE job_id = ? AND (? IS NULL OR generation = ?) ORDER BY generation DESC LIMIT 1",
        )
        .bind(job.to_string())
        .bind(generation.map(|g| g as i64))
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
        let rows = sqlx::query(
            "SELECT generation, evaluations, hypervolume, elapsed_seconds, front FROM generations \
             WHERE job_id = ? AND generation > ? ORDER BY generation LIMIT ?",
        )
        .bind(job.to_string())
        .bind(after as i64)
        .bind(limit as i64)
        .fetch_all(&self.pool)
        .await?;
        rows.iter().map(generation_from_row).collect()
    }

    async fn claim(&self, worker: &str, lease: Duration) -> StoreResult<Option<Claimed>> {
        let mut tx = self.write().await?;
        let now = now_ms();
        let mut touched = Vec::new();
        let claimed = loop {
            let row = sqlx::query(
                "SELECT id, status, attempts, failed_attempts, max_attempts, cancel_requested FROM jobs \
                 WHERE status = 'queued' OR (status = 'running' AND lease_expires_at < ?) \
                 ORDER BY seq LIMIT 1",
            )
            .bind(now)
            .fetch_optional(&mut *tx)
            .await?;
            let Some(row) = row else { break None };
            let id_text: String = row.try_get("id")?;
            let id = Uuid::parse_str(&id_text).map_err(|e| decode_error("job id", e))?;
            let attempts = row.try_get::<i64, _>("attempts")?;
            let mut failed = row.try_get::<i64, _>("failed_attempts")?;
            let max_attempts = row.try_get::<i64, _>("max_attempts")?;
            touched.push(id);
            if row.try_get::<String, _>("status")? == "running" {
                // Its worker stopped renewing the lease: that attempt failed.
                Self::end_attempt(&mut tx, id, attempts as u32, "lease expired", now).await?;
                failed += 1;
                sqlx::query("UPDATE jobs SET failed_attempts = ? WHERE id = ?")
                    .bind(failed)
                    .bind(&id_text)
                    .execute(&mut *tx)
                    .await?;
                if failed >= max_attempts {
                    sqlx::query(
                        "UPDATE jobs SET status = 'failed', finished_at = ?, lease_owner = NULL, \
                         lease_expires_at = NULL, error = ? WHERE id = ?",
                    )
                    .bind(now)
                    .bind(format!(
                        "the worker running this job stopped responding {failed} times (max_attempts {max_attempts})"
                    ))
                    .bind(&id_text)
                    .execute(&mut *tx)
                    .await?;
                    continue;
                }
            }
            if row.try_get::<i64, _>("cancel_requested")? != 0 {
                sqlx::query(
                    "UPDATE jobs SET status = 'cancelled', finished_at = ?, lease_owner = NULL, \
                     lease_expires_at = NULL WHERE id = ?",
                )
                .bind(now)
                .bind(&id_text)
                .execute(&mut *tx)
                .await?;
                continue;
            }
            let attempt = attempts + 1;
            sqlx::query(
                "UPDATE jobs SET status = 'running', attempts = ?, lease_owner = ?, lease_expires_at = ?, \
                 started_at = COALESCE(started_at, ?) WHERE id = ?",
            )
            .bind(attempt)
            .bind(worker)
            .bind(now + lease.as_millis() as i64)
            .bind(now)
            .bind(&id_text)
            .execute(&mut *tx)
            .await?;
            sqlx::query(
                "INSERT INTO attempts (job_id, attempt, worker, started_at) VALUES (?, ?, ?, ?)",
            )
            .bind(&id_text)
            .bind(attempt)
            .bind(worker)
            .bind(now)
            .execute(&mut *tx)
            .await?;
            let row = sqlx::query("SELECT run_document, checkpoint FROM jobs WHERE id = ?")
                .bind(&id_text)
                .fetch_one(&mut *tx)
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
        for id in touched {
            self.changed(id);
        }
        Ok(claimed)
    }

    async fn renew(&self, lease: &Lease, duration: Duration) -> StoreResult<Ack> {
        let mut tx = self.write().await?;
        let expires = now_ms() + duration.as_millis() as i64;
        let ack =
            Self::fenced(&mut tx, "lease_expires_at = ?", vec![Bind::Int(expires)], lease).await?;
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
            "checkpoint = ?, progress = ?",
            vec![Bind::Text(Some(checkpoint.to_string())), Bind::Text(Some(progress.to_string()))],
            lease,
        )
        .await?;
        sqlx::query(
            "INSERT INTO generations (job_id, generation, evaluations, hypervolume, front_size, \
             elapsed_seconds, front) VALUES (?, ?, ?, ?, ?, ?, ?)",
        )
        .bind(lease.job.to_string())
        .bind(record.generation as i64)
        .bind(record.evaluations as i64)
        .bind(record.hypervolume)
        .bind(record.front.len() as i64)
        .bind(record.elapsed_seconds)
        .bind(record.front.encode())
        .execute(&mut *tx)
        .await?;
        tx.commit().await?;
        self.changed(lease.job);
        Ok(ack)
    }

    async fn record_progress(&self, lease: &Lease, progress: &Value) -> StoreResult<Ack> {
        let mut tx = self.write().await?;
        let ack = Self::fenced(
            &mut tx,
            "progress = ?",
            vec![Bind::Text(Some(progress.to_string()))],
            lease,
        )
        .await?;
        tx.commit().await?;
        self.changed(lease.job);
        Ok(ack)
    }

    async fn finish(&self, lease: &Lease, outcome: Outcome) -> StoreResult<()> {
        let mut tx = self.write().await?;
        let now = now_ms();
        let release = "lease_owner = NULL, lease_expires_at = NULL";
        let (set, binds, ended) = match outcome {
            Outcome::Succeeded { result } => (
                format!("status = 'succeeded', finished_at = ?, result = ?, error = NULL, {release}"),
                vec![Bind::Int(now), Bind::Text(Some(result.to_string()))],
                "succeeded".to_string(),
            ),
            Outcome::Cancelled { result } => (
                format!("status = 'cancelled', finished_at = ?, result = ?, {release}"),
                vec![Bind::Int(now), Bind::Text(result.map(|r| r.to_string()))],
                "cancelled".to_string(),
            ),
            Outcome::Released => (format!("status = 'queued', {release}"), vec![], "released".to_string()),
            Outcome::Failed { error } => (
                format!(
                    "failed_attempts = failed_attempts + 1, error = ?, \
                     status = CASE WHEN failed_attempts + 1 >= max_attempts THEN 'failed' ELSE 'queued' END, \
                     finished_at = CASE WHEN failed_attempts + 1 >= max_attempts THEN ? ELSE NULL END, {release}"
                ),
                vec![Bind::Text(Some(error.clone())), Bind::Int(now)],
                format!("failed: {error}"),
            ),
        };
        Self::fenced(&mut tx, &set, binds, lease).await?;
        Self::end_attempt(&mut tx, lease.job, lease.attempt, &ended, now).await?;
        tx.commit().await?;
        self.changed(lease.job);
        Ok(())
    }

    async fn attempts(&self, job: Uuid) -> StoreResult<Vec<AttemptRecord>> {
        let rows = sqlx::query(
            "SELECT attempt, worker, started_at, ended_at, outcome FROM attempts WHERE job_id = ? ORDER BY attempt",
        )
        .bind(job.to_string())
        .fetch_all(&self.pool)
        .await?;
        rows.iter()
            .map(|row| {
                Ok(AttemptRecord {
                    attempt: row.try_get::<i64, _>("attempt")? as u32,
                    worker: row.try_get("worker")?,
                    started_at: time(Some(row.try_get("started_at")?)).unwrap_or_default(),
                    ended_at: time(row.try_get("ended_at")?),
                    outcome: row.try_get("outcome")?,
                })
            })
            .collect()
    }

    async fn reclaim_orphans(&self) -> StoreResult<u64> {
        let mut tx = self.write().await?;
        let done = sqlx::query("UPDATE jobs SET lease_expires_at = 0 WHERE status = 'running'")
            .execute(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok(done.rows_affected())
    }

    async fn ready(&self) -> StoreResult<()> {
        let applied: i64 =
            sqlx::query_scalar("SELECT COUNT(*) FROM _sqlx_migrations WHERE success = 1")
                .fetch_one(&self.pool)
                .await?;
        if applied == 0 {
            return Err(StoreError::Database("no migration applied".into()));
        }
        sqlite_file::probe_writes(&self.pool).await?;
        Ok(())
    }

    async fn close(&self) {
        self.file.close(&self.pool).await;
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
            "SELECT COUNT(*) FROM jobs WHERE status = 'running' AND lease_expires_at >= ?",
        )
        .bind(now_ms())
        .fetch_one(&self.pool)
        .await? as u64;
        Ok(counts)
    }

    fn changes(&self) -> broadcast::Receiver<Uuid> {
        self.changes.subscribe()
    }
}
