//! PostgreSQL: the dialect of the store shared by API nodes and workers on several machines. The
//! lifecycle is the one of `lifecycle.rs`; its SQL (`sql/postgres/`) and this file add what many
//! processes need:
//! - The reaper and the claim lock their rows with `FOR UPDATE SKIP LOCKED`, so concurrent
//!   claimers never wait on each other and never take the same job; the other worker writes
//!   re-check their fence on the row's latest version (READ COMMITTED), so a lease that was
//!   taken over is refused.
//! - Sessions idle inside a transaction for 10 s are ended by the server, so a worker stopped
//!   mid-transaction cannot hold its job's row lock (and keep it from being taken over) forever.
//! - Leases and attempt times come from the database's clock (`now()`), so machines whose clocks
//!   disagree still agree on when a lease expired.
//! - Creating a job takes a transaction-scoped advisory lock on its tenant, so the queue limit
//!   and the idempotency key hold under concurrent submissions, as `BEGIN IMMEDIATE` gives SQLite.
//! - [`Store::changes`](super::Store::changes) comes from `LISTEN beamopt_jobs`: every writing transaction sends
//!   `pg_notify` with the job's id, delivered to every node on commit. A background task relays
//!   the notifications into a broadcast channel; when its connection is lost it reconnects and
//!   then sends [`ANY_JOB`], because notifications sent meanwhile are gone.

use std::str::FromStr;
use std::time::Duration;

use async_trait::async_trait;
use chrono::{DateTime, Utc};
use sqlx::postgres::{PgConnectOptions, PgListener, PgPool, PgPoolOptions, PgRow};
use sqlx::{Column, ConnectOptions, Connection, Row, Transaction, TypeInfo, ValueRef};
use tokio::sync::broadcast;
use tokio::task::JoinHandle;
use uuid::Uuid;

use super::dialect::{fetch, statements, Arg, Cell, Codec, Dialect, On, Record, Rows, Statements};
use super::{StoreError, StoreResult, ANY_JOB};

/// The notification channel; each payload is one job id.
pub const CHANNEL: &str = "beamopt_jobs";

/// The `application_name` of the connection that listens (to find it in `pg_stat_activity`).
pub const LISTENER_APPLICATION: &str = "beamopt-listener";

pub struct Postgres {
    pool: PgPool,
    changes: broadcast::Sender<Uuid>,
    relay: JoinHandle<()>,
}

/// How long the server lets a session sit idle inside a transaction before ending it.
const IDLE_IN_TRANSACTION: &str = "10s";

/// Advisory lock class of job creation (the second key is the tenant's hash).
const CREATE_LOCK: i32 = 0x6265_616d; // "beam"

impl Postgres {
    /// Connects to the database `url` names and applies `migrations/postgres/`. Errors name the
    /// database without its password.
    pub async fn open(url: &str) -> StoreResult<Self> {
        let options = PgConnectOptions::from_str(url)
            .map_err(|e| StoreError::open(format!("database {}", redact(url)), e))?
            // A process stopped inside a transaction (SIGSTOP, a frozen VM) would hold its job's
            // row lock, and so its job, for as long as it stays stopped; the server ends such
            // sessions instead. Every transaction here is a few statements with no computation
            // between them.
            .options([("idle_in_transaction_session_timeout", IDLE_IN_TRANSACTION)]);
        let database = format!("database {}", describe(&options));
        let failed = |e: &dyn std::fmt::Display| StoreError::open(database.clone(), e.to_string());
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
}

impl Drop for Postgres {
    fn drop(&mut self) {
        self.relay.abort();
    }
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

/// Ids as uuid.
const CODEC: Codec<sqlx::Postgres, Uuid> = Codec { id: |id| id, record };

/// A row's cells by their column types (JSON columns are selected as text).
fn record(row: &PgRow) -> StoreResult<Record> {
    let mut columns = Vec::with_capacity(row.columns().len());
    for (i, column) in row.columns().iter().enumerate() {
        let cell = if row.try_get_raw(i)?.is_null() {
            Cell::Null
        } else {
            match column.type_info().name() {
                "INT2" => Cell::Int(row.try_get::<i16, _>(i)?.into()),
                "INT4" => Cell::Int(row.try_get::<i32, _>(i)?.into()),
                "INT8" => Cell::Int(row.try_get(i)?),
                "FLOAT8" => Cell::Real(row.try_get(i)?),
                "BOOL" => Cell::Bool(row.try_get(i)?),
                "TEXT" | "VARCHAR" => Cell::Text(row.try_get(i)?),
                "BYTEA" => Cell::Blob(row.try_get(i)?),
                "UUID" => Cell::Id(row.try_get(i)?),
                "TIMESTAMPTZ" => Cell::Time(row.try_get::<DateTime<Utc>, _>(i)?),
                other => {
                    return Err(StoreError::corrupt("row", format!("PostgreSQL type {other}")))
                }
            }
        };
        columns.push((column.name().to_string(), cell));
    }
    Ok(Record { columns })
}

#[async_trait]
impl Dialect for Postgres {
    type Tx = Transaction<'static, sqlx::Postgres>;

    const STATEMENTS: &'static Statements = &statements!("postgres");

    async fn begin(&self) -> StoreResult<Self::Tx> {
        Ok(self.pool.begin().await?)
    }

    async fn run(&self, on: On<'_, Self::Tx>, sql: &'static str, args: Vec<Arg>) -> Rows {
        match on {
            On::Pool => fetch(&self.pool, sql, args, &CODEC).await,
            On::Tx(tx) => fetch(&mut **tx, sql, args, &CODEC).await,
        }
    }

    /// Notifies every node (on commit) of each changed job.
    async fn commit(&self, mut tx: Self::Tx, changed: &[Uuid]) -> StoreResult<()> {
        for job in changed {
            sqlx::query("SELECT pg_notify($1, $2)")
                .bind(CHANNEL)
                .bind(job.to_string())
                .execute(&mut *tx)
                .await?;
        }
        Ok(tx.commit().await?)
    }

    async fn rollback(&self, tx: Self::Tx) -> StoreResult<()> {
        Ok(tx.rollback().await?)
    }

    /// A transaction-scoped advisory lock on the tenant: released at commit or rollback.
    async fn lock_tenant(&self, tx: &mut Self::Tx, tenant: &str) -> StoreResult<()> {
        sqlx::query("SELECT pg_advisory_xact_lock($1, hashtext($2))")
            .bind(CREATE_LOCK)
            .bind(tenant)
            .execute(&mut **tx)
            .await?;
        Ok(())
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
