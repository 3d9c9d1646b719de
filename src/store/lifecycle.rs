//! The job's lifecycle, written once over a [`Dialect`]: creating (queue limit, idempotency),
//! claiming (a reaper, then one claiming statement), fencing every worker write by its lease,
//! finishing, cancelling and deleting. Each rule below is the only place it is written.

use std::time::Duration;

use async_trait::async_trait;
use serde_json::Value;
use tokio::sync::broadcast;
use uuid::Uuid;

use super::dialect::{Arg, Dialect, On, Record};
use super::front::CHAIN_WEIGHT;
use super::tenancy::Scoped;
use super::values::stored_json;
use super::{
    rows, Ack, AttemptRecord, Change, Claimed, Counts, Created, GenerationRecord,
    GenerationSummary, Job, JobQuery, JobStatus, Lease, NewJob, OptimizationProgress, Outcome,
    Progress, Store, StoreError, StoreResult, StoredRun, TenantStore, WorkQueue,
};

/// The store over one database dialect.
pub(super) struct SqlStore<D> {
    pub(super) db: D,
}

/// Where a job goes when its attempt ends: the job's columns the lifecycle sets.
struct Settlement {
    status: JobStatus,
    failed_attempts: i64,
    error: Option<String>,
    result: Option<Value>,
    /// The attempt's recorded outcome.
    outcome: String,
}

/// How an attempt ended, as far as the job's next status is concerned.
enum Ending {
    Worker(Outcome),
    /// The worker stopped renewing its lease: the attempt failed.
    LeaseExpired,
}

/// The job's record a settlement starts from.
struct Leased {
    failed_attempts: i64,
    max_attempts: i64,
    cancel_requested: bool,
    error: Option<String>,
}

impl Leased {
    fn read(row: &Record) -> StoreResult<Self> {
        Ok(Self {
            failed_attempts: row.int("failed_attempts")?,
            max_attempts: row.int("max_attempts")?,
            cancel_requested: row.flag("cancel_requested")?,
            error: row.opt_text("error")?,
        })
    }

    /// Where an ending attempt leaves the job. A failure (the run's own, or a lost lease)
    /// queues it again until it has failed `max_attempts` times; a release queues it again
    /// and is no failure.
    fn settle(self, ending: Ending) -> Settlement {
        let keep = |status, result, outcome: &str| Settlement {
            status,
            failed_attempts: self.failed_attempts,
            error: self.error.clone(),
            result,
            outcome: outcome.to_string(),
        };
        match ending {
            Ending::Worker(Outcome::Succeeded { result }) => {
                Settlement { error: None, ..keep(JobStatus::Succeeded, Some(result), "succeeded") }
            }
            Ending::Worker(Outcome::Cancelled { result }) => {
                keep(JobStatus::Cancelled, result, "cancelled")
            }
            Ending::Worker(Outcome::Released) => keep(JobStatus::Queued, None, "released"),
            Ending::Worker(Outcome::Failed { error }) => {
                let outcome = format!("failed: {error}");
                self.failure(Some(error), outcome)
            }
            Ending::LeaseExpired => {
                let count = self.failed_attempts + 1;
                let error = (count >= self.max_attempts).then(|| {
                    format!(
                        "the worker running this job stopped responding {count} times \
                         (max_attempts {})",
                        self.max_attempts
                    )
                });
                self.failure(error, "lease expired".into())
            }
        }
    }

    /// One more failed attempt; `error` replaces the job's error if given.
    fn failure(self, error: Option<String>, outcome: String) -> Settlement {
        let failed_attempts = self.failed_attempts + 1;
        let status = if failed_attempts >= self.max_attempts {
            JobStatus::Failed
        } else {
            JobStatus::Queued
        };
        Settlement { status, failed_attempts, error: error.or(self.error), result: None, outcome }
    }

    /// What the reaper does with a job whose lease expired (`running`) or that waits queued
    /// after a client asked to cancel it: a job asked to stop is not run again.
    fn reap(self, running: bool) -> Settlement {
        let cancel = self.cancel_requested;
        let settled = if running {
            self.settle(Ending::LeaseExpired)
        } else {
            // Its attempt already ended (released or failed): nothing to record for it.
            self.settle(Ending::Worker(Outcome::Released))
        };
        match settled.status {
            JobStatus::Queued if cancel => Settlement { status: JobStatus::Cancelled, ..settled },
            _ => settled,
        }
    }
}

fn id(job: Uuid) -> Arg {
    Arg::Id(job)
}

fn text(value: impl Into<String>) -> Arg {
    Arg::Text(Some(value.into()))
}

/// Counts past `i64::MAX` (none in practice) saturate rather than wrap.
fn int(value: impl TryInto<i64>) -> Arg {
    Arg::Int(Some(value.try_into().unwrap_or(i64::MAX)))
}

/// A JSON document's text, as submitted.
fn raw_json(value: &Value) -> Arg {
    text(value.to_string())
}

/// A typed JSON column's value; `what` names it should it not serialise (a bug: 500).
fn json(what: &'static str, value: &impl serde::Serialize) -> StoreResult<Arg> {
    stored_json(value).map(text).map_err(|e| StoreError::corrupt(what, e))
}

/// `$1..$3` of every fenced statement: the lease must still be the job's current attempt.
fn fence(lease: &Lease) -> Vec<Arg> {
    vec![id(lease.job), int(lease.attempt), text(&lease.worker)]
}

fn first<T>(
    rows: Vec<Record>,
    decode: impl Fn(&Record) -> StoreResult<T>,
) -> StoreResult<Option<T>> {
    rows.first().map(decode).transpose()
}

fn all<T>(rows: Vec<Record>, decode: impl Fn(&Record) -> StoreResult<T>) -> StoreResult<Vec<T>> {
    rows.iter().map(decode).collect()
}

fn acknowledged(rows: Vec<Record>) -> StoreResult<Ack> {
    let row = rows.first().ok_or(StoreError::Fenced)?;
    Ok(Ack { cancel_requested: row.flag("cancel_requested")? })
}

impl<D: Dialect> SqlStore<D> {
    async fn job_in(&self, tx: &mut D::Tx, tenant: &str, job: Uuid) -> StoreResult<Option<Job>> {
        let sql = D::STATEMENTS.job_to_change;
        first(self.db.run(On::Tx(tx), sql, vec![id(job), text(tenant)]).await?, rows::job)
    }

    /// Commits when `changed` is set, else rolls back (nothing was written); returns `value`.
    async fn end<T>(&self, tx: D::Tx, changed: Option<Uuid>, value: T) -> StoreResult<T> {
        match changed {
            Some(job) => self.db.commit(tx, &[job]).await?,
            None => self.db.rollback(tx).await?,
        }
        Ok(value)
    }

    /// Writes where `job`'s attempt `attempt` left it.
    async fn settle(
        &self,
        tx: &mut D::Tx,
        job: Uuid,
        attempt: u32,
        settled: Settlement,
    ) -> StoreResult<()> {
        let sql = D::STATEMENTS;
        let finished = settled.status.is_finished();
        let args = vec![
            id(job),
            text(settled.status.as_str()),
            int(settled.failed_attempts),
            Arg::Text(settled.error),
            Arg::Text(settled.result.as_ref().map(Value::to_string)),
            int(finished as i64),
        ];
        self.db.run(On::Tx(tx), sql.settle, args).await?;
        let args = vec![id(job), int(attempt), text(settled.outcome)];
        self.db.run(On::Tx(tx), sql.end_attempt, args).await?;
        Ok(())
    }

    /// The reaper: ends or re-queues every job whose lease expired (its attempt failed) and
    /// every queued job a client asked to cancel. Returns the jobs it changed.
    async fn reap(&self, tx: &mut D::Tx) -> StoreResult<Vec<Uuid>> {
        let sql = D::STATEMENTS;
        let mut reaped = Vec::new();
        for row in self.db.run(On::Tx(tx), sql.reapable, vec![]).await? {
            let job = row.id("id")?;
            let attempt = rows::attempt(&row, "attempts")?;
            let running = row.text("status")? == JobStatus::Running.as_str();
            self.settle(tx, job, attempt, Leased::read(&row)?.reap(running)).await?;
            reaped.push(job);
        }
        Ok(reaped)
    }

    /// How `record`'s front is stored: as a delta after the job's latest front (and the
    /// generation of the keyframe its chain starts from) while the chain's deltas weigh at most
    /// `CHAIN_WEIGHT` keyframes, else whole (a new keyframe). A chain that does not decode
    /// (a damaged row) is not continued: the front starts a new one.
    async fn stored_front(
        &self,
        tx: &mut D::Tx,
        record: &GenerationRecord,
        job: Uuid,
    ) -> StoreResult<(Vec<u8>, Option<u64>)> {
        let whole = || (record.front.encode(), None);
        let rows = self.db.run(On::Tx(tx), D::STATEMENTS.latest_chain, vec![id(job)]).await?;
        let Some(first) = rows.first() else {
            return Ok(whole());
        };
        let Ok(chain) = rows::generations(&rows) else { return Ok(whole()) };
        let Some(latest) = chain.last() else { return Ok(whole()) };
        let deltas = rows[1..].iter().map(|r| r.blob("front").map(<[u8]>::len));
        let deltas = deltas.sum::<StoreResult<usize>>()?;
        let budget = CHAIN_WEIGHT * first.blob("front")?.len();
        match record.front.encode_delta(&latest.front, latest.generation) {
            Some(delta)
                if latest.generation < record.generation && deltas + delta.len() <= budget =>
            {
                Ok((delta, Some(first.count("generation")?)))
            }
            _ => Ok(whole()),
        }
    }

    /// A fenced write of the worker holding `lease`: `Fenced` if it no longer does.
    async fn fenced(&self, sql: &'static str, lease: &Lease, values: Vec<Arg>) -> StoreResult<Ack> {
        let mut tx = self.db.begin().await?;
        let args = fence(lease).into_iter().chain(values).collect();
        let ack = acknowledged(self.db.run(On::Tx(&mut tx), sql, args).await?);
        match ack {
            Ok(ack) => self.end(tx, Some(lease.job), ack).await,
            Err(error) => {
                self.db.rollback(tx).await?;
                Err(error)
            }
        }
    }
}

#[async_trait]
impl<D: Dialect> Scoped for SqlStore<D> {
    async fn create_job(&self, tenant: &str, job: NewJob) -> StoreResult<Created> {
        let sql = D::STATEMENTS;
        let mut tx = self.db.begin().await?;
        self.db.lock_tenant(&mut tx, tenant).await?;
        if let Some((key, hash)) = &job.idempotency {
            let found =
                self.db.run(On::Tx(&mut tx), sql.idempotent_job, vec![text(tenant), text(key)]);
            if let Some(row) = found.await?.first() {
                let existing = match row.opt_text("body_hash")? {
                    Some(stored) if stored == *hash => {
                        self.job_in(&mut tx, tenant, row.id("id")?).await?
                    }
                    _ => None,
                };
                let created = existing.map_or(Created::KeyReused, Created::Existing);
                return self.end(tx, None, created).await;
            }
        }
        let queued = self.db.run(On::Tx(&mut tx), sql.queued_of_tenant, vec![text(tenant)]).await?;
        if first(queued, |row| row.count("n"))?.unwrap_or(0) >= job.max_queued as u64 {
            return self.end(tx, None, Created::QueueFull).await;
        }
        let projected =
            self.db.run(On::Tx(&mut tx), sql.projected_of_tenant, vec![text(tenant)]).await?;
        let stored = first(projected, |row| row.count("n"))?.unwrap_or(0);
        if stored.saturating_add(job.projected_bytes) > job.max_tenant_bytes {
            return self.end(tx, None, Created::OverQuota { stored }).await;
        }
        let (key, hash) = job.idempotency.clone().unzip();
        let args = vec![
            id(job.id),
            text(tenant),
            text(job.kind().as_str()),
            Arg::Text(job.label.clone()),
            raw_json(&job.document),
            json("run_document", &job.run_document)?,
            json("layout", &job.layout)?,
            int(job.max_attempts),
            json("progress", &job.progress)?,
            Arg::Text(key),
            Arg::Text(hash),
            int(job.projected_bytes),
        ];
        self.db.run(On::Tx(&mut tx), sql.insert_job, args).await?;
        let created = self.job_in(&mut tx, tenant, job.id).await?;
        let created = created.ok_or_else(|| StoreError::corrupt("jobs", "missing after insert"))?;
        self.end(tx, Some(job.id), Created::New(created)).await
    }

    async fn job(&self, tenant: &str, job: Uuid) -> StoreResult<Option<Job>> {
        let sql = D::STATEMENTS.job;
        first(self.db.read(sql, vec![id(job), text(tenant)]).await?, rows::job)
    }

    async fn list_jobs(
        &self,
        tenant: &str,
        query: &JobQuery,
    ) -> StoreResult<(Vec<Job>, Option<i64>)> {
        let args = vec![
            text(tenant),
            Arg::Text(query.status.map(|s| s.as_str().to_string())),
            Arg::Int(query.before),
            int(query.limit + 1),
        ];
        let found = self.db.read(D::STATEMENTS.list_jobs, args).await?;
        let page = &found[..found.len().min(query.limit)];
        let jobs = page.iter().map(rows::job).collect::<StoreResult<Vec<_>>>()?;
        let next = match page.last() {
            Some(last) if found.len() > query.limit => Some(last.int("seq")?),
            _ => None,
        };
        Ok((jobs, next))
    }

    async fn document(&self, tenant: &str, job: Uuid) -> StoreResult<Option<Value>> {
        let sql = D::STATEMENTS.document;
        first(self.db.read(sql, vec![id(job), text(tenant)]).await?, |r| r.json("document"))
    }

    async fn run_document(&self, tenant: &str, job: Uuid) -> StoreResult<Option<StoredRun>> {
        let sql = D::STATEMENTS.run_document;
        first(self.db.read(sql, vec![id(job), text(tenant)]).await?, rows::stored_run)
    }

    async fn result(&self, tenant: &str, job: Uuid) -> StoreResult<Option<Value>> {
        let sql = D::STATEMENTS.result;
        let found =
            first(self.db.read(sql, vec![id(job), text(tenant)]).await?, |r| r.opt_json("result"))?;
        Ok(found.flatten())
    }

    /// A queued job is cancelled at once; a running one is asked to stop (its worker sees it
    /// in the answer to its next write, and a reaper ends it should the worker vanish).
    async fn request_cancel(&self, tenant: &str, job: Uuid) -> StoreResult<Change> {
        let sql = D::STATEMENTS;
        let mut tx = self.db.begin().await?;
        let Some(found) = self.job_in(&mut tx, tenant, job).await? else {
            return self.end(tx, None, Change::NotFound).await;
        };
        let change = match found.status {
            JobStatus::Queued => sql.cancel_queued,
            JobStatus::Running => sql.ask_to_cancel,
            finished => return self.end(tx, None, Change::Conflict(finished)).await,
        };
        self.db.run(On::Tx(&mut tx), change, vec![id(job)]).await?;
        let changed = self.job_in(&mut tx, tenant, job).await?;
        self.end(tx, Some(job), changed.map_or(Change::NotFound, Change::Done)).await
    }

    /// Only a finished job is deleted, with its generations and attempts.
    async fn delete_job(&self, tenant: &str, job: Uuid) -> StoreResult<Change> {
        let mut tx = self.db.begin().await?;
        let Some(found) = self.job_in(&mut tx, tenant, job).await? else {
            return self.end(tx, None, Change::NotFound).await;
        };
        if !found.status.is_finished() {
            return self.end(tx, None, Change::Conflict(found.status)).await;
        }
        self.db.run(On::Tx(&mut tx), D::STATEMENTS.delete_job, vec![id(job)]).await?;
        self.end(tx, Some(job), Change::Done(found)).await
    }

    async fn generations(
        &self,
        tenant: &str,
        job: Uuid,
        after: u64,
    ) -> StoreResult<Vec<GenerationSummary>> {
        let args = vec![id(job), text(tenant), int(after)];
        all(self.db.read(D::STATEMENTS.generations, args).await?, rows::generation_summary)
    }

    async fn front(
        &self,
        tenant: &str,
        job: Uuid,
        generation: Option<u64>,
    ) -> StoreResult<Option<GenerationRecord>> {
        let args = vec![id(job), text(tenant), generation.map_or(Arg::Int(None), int)];
        Ok(rows::generations(&self.db.read(D::STATEMENTS.front, args).await?)?.pop())
    }

    async fn generations_after(
        &self,
        tenant: &str,
        job: Uuid,
        after: u64,
        limit: usize,
    ) -> StoreResult<Vec<GenerationRecord>> {
        let args = vec![id(job), text(tenant), int(after), int(limit)];
        let chains =
            rows::generations(&self.db.read(D::STATEMENTS.generations_after, args).await?)?;
        Ok(chains.into_iter().filter(|g| g.generation > after).collect())
    }
}

#[async_trait]
impl<D: Dialect> WorkQueue for SqlStore<D> {
    /// Reaps, then claims the oldest queued job in one statement, and opens its attempt.
    async fn claim(&self, worker: &str, lease: Duration) -> StoreResult<Option<Claimed>> {
        let sql = D::STATEMENTS;
        let mut tx = self.db.begin().await?;
        let mut changed = self.reap(&mut tx).await?;
        let args = vec![text(worker), Arg::Real(lease.as_secs_f64())];
        let claimed = match self.db.run(On::Tx(&mut tx), sql.claim_next, args).await?.first() {
            None => None,
            Some(row) => {
                let job = rows::job(row)?;
                let lease = Lease { job: job.id, attempt: job.attempts, worker: worker.into() };
                let args = vec![id(job.id), int(job.attempts), text(worker)];
                self.db.run(On::Tx(&mut tx), sql.start_attempt, args).await?;
                changed.push(job.id);
                Some(Claimed {
                    lease,
                    job,
                    run_document: rows::run_document(row)?,
                    checkpoint: row.opt_bytes("checkpoint")?,
                })
            }
        };
        if changed.is_empty() {
            self.db.rollback(tx).await?;
        } else {
            self.db.commit(tx, &changed).await?;
        }
        Ok(claimed)
    }

    async fn renew(&self, lease: &Lease, duration: Duration) -> StoreResult<Ack> {
        let sql = D::STATEMENTS.renew;
        self.fenced(sql, lease, vec![Arg::Real(duration.as_secs_f64())]).await
    }

    async fn record_generations(
        &self,
        lease: &Lease,
        records: &[GenerationRecord],
        checkpoint: &[u8],
        progress: &OptimizationProgress,
    ) -> StoreResult<Ack> {
        let sql = D::STATEMENTS;
        let progress = json("progress", &Progress::Optimization(*progress))?;
        let values = [Arg::Blob(checkpoint.to_vec()), progress];
        let mut tx = self.db.begin().await?;
        let args = fence(lease).into_iter().chain(values).collect();
        let ack =
            match acknowledged(self.db.run(On::Tx(&mut tx), sql.record_checkpoint, args).await?) {
                Ok(ack) => ack,
                Err(error) => {
                    self.db.rollback(tx).await?;
                    return Err(error);
                }
            };
        for record in records {
            // Each front's delta is taken after the one inserted just before, in this
            // transaction.
            let (front, keyframe) = self.stored_front(&mut tx, record, lease.job).await?;
            let args = vec![
                id(lease.job),
                int(record.generation),
                int(record.evaluations),
                Arg::Real(record.hypervolume),
                int(record.front.len()),
                Arg::Real(record.elapsed_seconds),
                Arg::Blob(front),
                keyframe.map_or(Arg::Int(None), int),
            ];
            self.db.run(On::Tx(&mut tx), sql.insert_generation, args).await?;
        }
        self.end(tx, Some(lease.job), ack).await
    }

    async fn record_progress(&self, lease: &Lease, progress: &Progress) -> StoreResult<Ack> {
        let progress = json("progress", progress)?;
        self.fenced(D::STATEMENTS.record_progress, lease, vec![progress]).await
    }

    async fn finish(&self, lease: &Lease, outcome: Outcome) -> StoreResult<()> {
        let mut tx = self.db.begin().await?;
        let found = self.db.run(On::Tx(&mut tx), D::STATEMENTS.leased, fence(lease)).await?;
        let Some(leased) = first(found, Leased::read)? else {
            self.db.rollback(tx).await?;
            return Err(StoreError::Fenced);
        };
        let settled = leased.settle(Ending::Worker(outcome));
        self.settle(&mut tx, lease.job, lease.attempt, settled).await?;
        self.end(tx, Some(lease.job), ()).await
    }

    async fn attempts(&self, job: Uuid) -> StoreResult<Vec<AttemptRecord>> {
        all(self.db.read(D::STATEMENTS.attempts, vec![id(job)]).await?, rows::attempt_record)
    }
}

#[async_trait]
impl<D: Dialect> Store for SqlStore<D> {
    fn tenant<'a>(&'a self, tenant: &'a str) -> TenantStore<'a> {
        TenantStore::new(self, tenant)
    }

    async fn reclaim_orphans(&self) -> StoreResult<u64> {
        self.db.reclaim_orphans().await
    }

    async fn ready(&self) -> StoreResult<()> {
        let found = self.db.read(D::STATEMENTS.migrations_applied, vec![]).await?;
        match first(found, |row| row.count("n"))? {
            Some(applied) if applied > 0 => {}
            _ => return Err(StoreError::corrupt("_sqlx_migrations", "no migration applied")),
        }
        self.db.probe_writes().await
    }

    async fn close(&self) {
        self.db.close().await
    }

    async fn counts(&self) -> StoreResult<Counts> {
        let sql = D::STATEMENTS;
        let mut counts = Counts::default();
        for row in self.db.read(sql.jobs_by_status, vec![]).await? {
            if let Some(status) = JobStatus::parse(&row.text("status")?) {
                counts.by_status.push((status, row.count("n")?));
            }
        }
        let live = self.db.read(sql.live_leases, vec![]).await?;
        counts.active_leases = first(live, |row| row.count("n"))?.unwrap_or(0);
        Ok(counts)
    }

    fn changes(&self) -> broadcast::Receiver<Uuid> {
        self.db.changes()
    }
}
