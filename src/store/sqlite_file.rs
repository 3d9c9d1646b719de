//! The care of the SQLite file itself, apart from what is stored in it: one process at a time
//! (an exclusive lock beside the file), an integrity check before serving, WAL checkpoints while
//! running and at close (so the database file alone holds every committed job), a write probe
//! for readiness, and online backups (`VACUUM INTO`).

use std::fs::{File, OpenOptions, TryLockError};
use std::path::Path;
use std::time::Duration;

use sqlx::sqlite::{SqliteConnectOptions, SqlitePool};
use sqlx::{ConnectOptions, Connection};

/// How often committed pages are copied from the write-ahead log into the database file while
/// running (a passive checkpoint: it never waits for readers or writers).
pub const CHECKPOINT_INTERVAL: Duration = Duration::from_secs(5);

/// How long the readiness probe waits for the write lock before saying writes fail.
const PROBE_TIMEOUT: Duration = Duration::from_secs(2);

/// Why the SQLite file cannot be served: its lock, or what the integrity check found.
#[derive(Debug, thiserror::Error)]
pub enum SqliteFileError {
    #[error("cannot open its lock file {lock_path}: {source}")]
    LockFile {
        lock_path: String,
        #[source]
        source: std::io::Error,
    },
    #[error(
        "in use by another beamopt process (it holds {lock_path}); one process owns a SQLite \
         file: stop the other, or use PostgreSQL for several"
    )]
    InUse { lock_path: String },
    #[error("locking {lock_path}: {source}")]
    Locking {
        lock_path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot be read ({0}); {RESTORE_ADVICE}")]
    Unreadable(#[source] sqlx::Error),
    /// `findings`: the first lines of `PRAGMA quick_check`.
    #[error("corrupt (PRAGMA quick_check: {findings}); refusing to serve it. {RESTORE_ADVICE}")]
    Corrupt { findings: String },
}

/// Why a backup was not made.
#[derive(Debug, thiserror::Error)]
pub enum BackupError {
    #[error("database {0}: an in-memory database has nothing to back up")]
    InMemory(String),
    #[error("{0}: exists already; give a new file")]
    DestinationExists(String),
    #[error("database {0}: no such file")]
    NoSuchFile(String),
    #[error("{0}: not a UTF-8 path")]
    NotUtf8(String),
    #[error("database {path}: {source}")]
    Open {
        path: String,
        #[source]
        source: sqlx::Error,
    },
    #[error("backing {path} up into {target}: {source}")]
    Copy {
        path: String,
        target: String,
        #[source]
        source: sqlx::Error,
    },
}

/// The file's guard: holds the process's exclusive lock and runs the periodic checkpoints; both
/// end when it is dropped.
pub struct SqliteFile {
    _lock: Option<File>,
    checkpoints: Option<tokio::task::JoinHandle<()>>,
}

impl SqliteFile {
    /// Takes the lock on `path` and checks the file's integrity, before any pool or migration
    /// touches it. An in-memory database has neither file nor lock.
    pub async fn prepare(
        path: &str,
        options: &SqliteConnectOptions,
    ) -> Result<Self, SqliteFileError> {
        let lock = if is_in_memory(path) { None } else { Some(lock(path)?) };
        check_integrity(options).await?;
        Ok(Self { _lock: lock, checkpoints: None })
    }

    /// Starts the periodic checkpoints of `pool`.
    pub fn watch(&mut self, pool: SqlitePool) {
        self.checkpoints = Some(tokio::spawn(async move {
            let mut interval = tokio::time::interval(CHECKPOINT_INTERVAL);
            interval.tick().await;
            loop {
                interval.tick().await;
                if let Err(error) =
                    sqlx::query("PRAGMA wal_checkpoint(PASSIVE)").execute(&pool).await
                {
                    tracing::warn!(%error, "checkpointing the write-ahead log failed");
                }
            }
        }));
    }

    /// Checkpoints the whole log into the database file and closes every connection; SQLite
    /// then removes the `-wal` and `-shm` files, and the database file alone is the database.
    pub async fn close(&self, pool: &SqlitePool) {
        if let Some(checkpoints) = &self.checkpoints {
            checkpoints.abort();
        }
        // Free pages (rewritten checkpoints, deleted jobs) leave the file; a no-op unless the
        // file was made with `auto_vacuum = INCREMENTAL`.
        if let Err(error) = sqlx::query("PRAGMA incremental_vacuum").execute(pool).await {
            tracing::warn!(%error, "giving back free pages failed; the file keeps them for reuse");
        }
        if let Err(error) = sqlx::query("PRAGMA wal_checkpoint(TRUNCATE)").execute(pool).await {
            tracing::warn!(%error, "the final checkpoint failed; the -wal file keeps the rest");
        }
        pool.close().await;
    }
}

impl Drop for SqliteFile {
    fn drop(&mut self) {
        if let Some(checkpoints) = &self.checkpoints {
            checkpoints.abort();
        }
    }
}

fn is_in_memory(path: &str) -> bool {
    path.is_empty() || path.starts_with(":memory:") || path.contains("mode=memory")
}

/// The lock file beside the database (`beamopt.db-lock`): SQLite's own locks are POSIX locks,
/// which a process loses when it closes *any* descriptor of the file, so the guard never opens
/// the database file itself.
fn lock(path: &str) -> Result<File, SqliteFileError> {
    let file_path = path.split('?').next().unwrap_or(path);
    let lock_path = format!("{file_path}-lock");
    let file = OpenOptions::new()
        .create(true)
        .truncate(false)
        .read(true)
        .write(true)
        .open(&lock_path)
        .map_err(|source| SqliteFileError::LockFile { lock_path: lock_path.clone(), source })?;
    match file.try_lock() {
        Ok(()) => Ok(file),
        Err(TryLockError::WouldBlock) => Err(SqliteFileError::InUse { lock_path }),
        Err(TryLockError::Error(source)) => Err(SqliteFileError::Locking { lock_path, source }),
    }
}

/// `PRAGMA quick_check` on its own connection: a damaged file is refused at start rather than
/// served (and written into).
async fn check_integrity(options: &SqliteConnectOptions) -> Result<(), SqliteFileError> {
    let mut connection = options.connect().await.map_err(SqliteFileError::Unreadable)?;
    let findings: Vec<String> = sqlx::query_scalar("PRAGMA quick_check")
        .fetch_all(&mut connection)
        .await
        .map_err(SqliteFileError::Unreadable)?;
    let _ = connection.close().await;
    if findings.len() == 1 && findings[0] == "ok" {
        return Ok(());
    }
    let shown: Vec<&str> = findings.iter().take(3).map(String::as_str).collect();
    Err(SqliteFileError::Corrupt { findings: shown.join("; ") })
}

const RESTORE_ADVICE: &str =
    "Restore it from a backup (`beamopt backup`, see docs/deployment.md) or move it aside";

/// Whether the database takes writes now: a write statement that changes nothing, in a
/// transaction that holds the write lock. A read-only or immutable file, a full lock or a
/// vanished directory all fail it; it writes nothing to the file.
pub async fn probe_writes(pool: &SqlitePool) -> Result<(), sqlx::Error> {
    let probe = async {
        let mut tx = pool.begin_with("BEGIN IMMEDIATE").await?;
        sqlx::query("UPDATE _sqlx_migrations SET version = version WHERE 0")
            .execute(&mut *tx)
            .await?;
        tx.rollback().await
    };
    match tokio::time::timeout(PROBE_TIMEOUT, probe).await {
        Ok(probed) => probed,
        Err(_) => Err(sqlx::Error::PoolTimedOut),
    }
}

/// Copies the database at `path` into a new file `destination` while it may be in use
/// (`VACUUM INTO`: a consistent snapshot, compacted, without a log beside it).
pub async fn backup(path: &str, destination: &Path) -> Result<(), BackupError> {
    if is_in_memory(path) {
        return Err(BackupError::InMemory(path.to_string()));
    }
    if destination.exists() {
        return Err(BackupError::DestinationExists(destination.display().to_string()));
    }
    if !Path::new(path.split('?').next().unwrap_or(path)).is_file() {
        return Err(BackupError::NoSuchFile(path.to_string()));
    }
    let target = destination
        .to_str()
        .ok_or_else(|| BackupError::NotUtf8(destination.display().to_string()))?;
    let opening = |source| BackupError::Open { path: path.to_string(), source };
    let options: SqliteConnectOptions = format!("sqlite://{path}")
        .parse::<SqliteConnectOptions>()
        .map_err(opening)?
        .read_only(true)
        .busy_timeout(Duration::from_secs(10));
    let mut connection = options.connect().await.map_err(opening)?;
    sqlx::query("VACUUM INTO ?").bind(target).execute(&mut connection).await.map_err(|source| {
        BackupError::Copy { path: path.to_string(), target: target.to_string(), source }
    })?;
    let _ = connection.close().await;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_path(name: &str) -> std::path::PathBuf {
        let dir =
            std::env::temp_dir().join(format!("beamopt-sqlite-file-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir.join("beamopt.db")
    }

    #[test]
    fn a_second_lock_on_the_same_file_is_refused_until_the_first_is_dropped() {
        let path = temp_path("lock");
        let path = path.to_str().unwrap();
        let first = lock(path).expect("the first lock");
        let refused = lock(path).expect_err("a second lock");
        assert!(matches!(refused, SqliteFileError::InUse { .. }), "{refused}");
        assert!(refused.to_string().contains("in use by another beamopt process"), "{refused}");
        drop(first);
        lock(path).expect("the lock is free again");
    }

    #[test]
    fn in_memory_databases_have_no_file() {
        assert!(is_in_memory(":memory:"));
        assert!(!is_in_memory("/tmp/beamopt.db"));
    }
}
