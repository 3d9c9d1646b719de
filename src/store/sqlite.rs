//! The embedded store: one SQLite file in WAL mode, owned by one process. Every write
//! transaction opens with `BEGIN IMMEDIATE`, so it takes the write lock before it reads and waits
//! (busy_timeout) instead of failing with SQLITE_BUSY when it later wants to write; readers never
//! wait for the writer in WAL mode. Times are Unix milliseconds of SQLite's clock.

use std::str::FromStr;
use std::time::Duration;

use async_trait::async_trait;
use sqlx::sqlite::{
    SqliteAutoVacuum, SqliteConnectOptions, SqliteJournalMode, SqlitePool, SqlitePoolOptions,
    SqliteRow, SqliteSynchronous,
};
use sqlx::{Column, Row, Transaction, TypeInfo, ValueRef};
use tokio::sync::broadcast;
use uuid::Uuid;

use super::dialect::{fetch, statements, Arg, Cell, Codec, Dialect, On, Record, Rows, Statements};
use super::sqlite_file::{self, SqliteFile};
use super::{StoreError, StoreResult};

pub struct Sqlite {
    pool: SqlitePool,
    changes: broadcast::Sender<Uuid>,
    file: SqliteFile,
}

impl Sqlite {
    /// Opens (creating if missing) the database at `path` and applies `migrations/sqlite/`.
    pub async fn open(path: &str) -> StoreResult<Self> {
        let failed =
            |e: &dyn std::fmt::Display| StoreError::open(format!("database {path}"), e.to_string());
        if std::path::Path::new(path).is_dir() {
            return Err(failed(&"is a directory, not a database file"));
        }
        let options = SqliteConnectOptions::from_str(&format!("sqlite://{path}"))
            .map_err(|e| failed(&e))?
            .create_if_missing(true)
            .journal_mode(SqliteJournalMode::Wal)
            .synchronous(SqliteSynchronous::Normal)
            // A new file gives back its free pages at a clean stop (`SqliteFile::close`); one
            // made before keeps them for reuse (switching needs a VACUUM of the whole file).
            .auto_vacuum(SqliteAutoVacuum::Incremental)
            .busy_timeout(Duration::from_secs(10))
            .foreign_keys(true);
        // The one place the file is opened: its lock and integrity check come before the pool.
        let mut file = SqliteFile::prepare(path, &options)
            .await
            .map_err(|e| StoreError::open(format!("database {path}"), e))?;
        let pool = SqlitePoolOptions::new()
            .max_connections(8)
            .connect_with(options)
            .await
            .map_err(|e| failed(&e))?;
        sqlx::migrate!("./migrations/sqlite").run(&pool).await.map_err(|e| failed(&e))?;
        file.watch(pool.clone());
        let (changes, _) = broadcast::channel(1024);
        Ok(Self { pool, changes, file })
    }
}

/// Ids as their hyphenated text.
const CODEC: Codec<sqlx::Sqlite, String> = Codec { id: |id| id.to_string(), record };

/// A row's cells by their stored type (SQLite's types are the values', not the columns').
fn record(row: &SqliteRow) -> StoreResult<Record> {
    let mut columns = Vec::with_capacity(row.columns().len());
    for (i, column) in row.columns().iter().enumerate() {
        let raw = row.try_get_raw(i)?;
        let cell = if raw.is_null() {
            Cell::Null
        } else {
            match raw.type_info().name() {
                "INTEGER" => Cell::Int(row.try_get(i)?),
                "REAL" => Cell::Real(row.try_get(i)?),
                "TEXT" => Cell::Text(row.try_get(i)?),
                "BLOB" => Cell::Blob(row.try_get(i)?),
                other => return Err(StoreError::corrupt("row", format!("SQLite type {other}"))),
            }
        };
        columns.push((column.name().to_string(), cell));
    }
    Ok(Record { columns })
}

#[async_trait]
impl Dialect for Sqlite {
    type Tx = Transaction<'static, sqlx::Sqlite>;

    const STATEMENTS: &'static Statements = &statements!("sqlite");

    async fn begin(&self) -> StoreResult<Self::Tx> {
        Ok(self.pool.begin_with("BEGIN IMMEDIATE").await?)
    }

    async fn run(&self, on: On<'_, Self::Tx>, sql: &'static str, args: Vec<Arg>) -> Rows {
        match on {
            On::Pool => fetch(&self.pool, sql, args, &CODEC).await,
            On::Tx(tx) => fetch(&mut **tx, sql, args, &CODEC).await,
        }
    }

    async fn commit(&self, tx: Self::Tx, changed: &[Uuid]) -> StoreResult<()> {
        tx.commit().await?;
        for job in changed {
            // No receiver is fine: nobody is streaming.
            let _ = self.changes.send(*job);
        }
        Ok(())
    }

    async fn rollback(&self, tx: Self::Tx) -> StoreResult<()> {
        Ok(tx.rollback().await?)
    }

    /// `BEGIN IMMEDIATE` already holds the one write lock.
    async fn lock_tenant(&self, _tx: &mut Self::Tx, _tenant: &str) -> StoreResult<()> {
        Ok(())
    }

    /// This process owns the file: whatever is `running` was left by a previous one.
    async fn reclaim_orphans(&self) -> StoreResult<u64> {
        let mut tx = self.begin().await?;
        let done =
            sqlx::query(include_str!("sql/sqlite/reclaim_orphans.sql")).execute(&mut *tx).await?;
        tx.commit().await?;
        Ok(done.rows_affected())
    }

    async fn probe_writes(&self) -> StoreResult<()> {
        Ok(sqlite_file::probe_writes(&self.pool).await?)
    }

    async fn close(&self) {
        self.file.close(&self.pool).await;
    }

    fn changes(&self) -> broadcast::Receiver<Uuid> {
        self.changes.subscribe()
    }
}
