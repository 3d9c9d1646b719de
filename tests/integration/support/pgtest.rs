//! Fresh PostgreSQL databases for tests, shared by `store.rs` and `scale_out.rs`.
//!
//! PostgreSQL is found at `BEAMOPT_TEST_POSTGRES` (default
//! `postgres://postgres@127.0.0.1:5432/test`, a database to connect to while creating the
//! test's own). When it cannot be reached, a test that asked for a database writes to the
//! terminal that it did NOT run, and why, and passes; with `BEAMOPT_REQUIRE_POSTGRES=1` (CI) it
//! fails instead.

use std::io::Write;
use std::time::Duration;

use sqlx::Connection;
use uuid::Uuid;

/// A database `beamopt_test_<random>`, dropped (with its connections) when this is dropped.
pub struct TestDatabase {
    pub url: String,
    pub name: String,
    admin: String,
}

pub fn admin_url() -> String {
    std::env::var("BEAMOPT_TEST_POSTGRES")
        .unwrap_or_else(|_| "postgres://postgres@127.0.0.1:5432/test".to_string())
}

impl TestDatabase {
    /// A fresh database, or `None` (said on the terminal) when PostgreSQL is not reachable and
    /// not required; `test` names the test in that message.
    pub async fn create(test: &str) -> Option<Self> {
        let admin = admin_url();
        let reached = tokio::time::timeout(Duration::from_secs(10), async {
            sqlx::PgConnection::connect(&admin).await.map_err(|e| e.to_string())
        })
        .await
        .unwrap_or_else(|_| Err("no answer within 10 s".to_string()));
        let mut connection = match reached {
            Ok(connection) => connection,
            Err(why) => {
                let required = std::env::var("BEAMOPT_REQUIRE_POSTGRES").is_ok_and(|v| v == "1");
                if required {
                    panic!(
                        "BEAMOPT_REQUIRE_POSTGRES=1 but PostgreSQL at {admin} is unreachable: {why}"
                    );
                }
                // Straight to the terminal: the test harness hides what passing tests print.
                let _ = writeln!(
                    std::io::stderr(),
                    "NOT RUN: {test}: PostgreSQL at {admin} is unreachable ({why}); set \
                     BEAMOPT_TEST_POSTGRES to point elsewhere, BEAMOPT_REQUIRE_POSTGRES=1 to fail"
                );
                return None;
            }
        };
        let name = format!("beamopt_test_{}", Uuid::new_v4().simple());
        let sql = format!("CREATE DATABASE \"{name}\"");
        sqlx::query(sqlx::AssertSqlSafe(sql))
            .execute(&mut connection)
            .await
            .expect("the test database is created");
        let base = admin.rsplit_once('/').map_or(admin.as_str(), |(base, _)| base);
        let url = format!("{base}/{name}");
        Some(Self { url, name, admin })
    }
}

impl Drop for TestDatabase {
    fn drop(&mut self) {
        // On a thread of its own: this may run inside the test's runtime, even while a failed
        // test unwinds.
        let (admin, name) = (self.admin.clone(), self.name.clone());
        let dropped = std::thread::spawn(move || {
            let runtime = tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .build()
                .expect("a runtime");
            runtime.block_on(async {
                let mut connection = sqlx::PgConnection::connect(&admin).await?;
                let sql = format!("DROP DATABASE IF EXISTS \"{name}\" WITH (FORCE)");
                sqlx::query(sqlx::AssertSqlSafe(sql)).execute(&mut connection).await?;
                Ok::<_, sqlx::Error>(())
            })
        })
        .join();
        if !matches!(dropped, Ok(Ok(()))) {
            eprintln!("test database {} not dropped: {dropped:?}", self.name);
        }
    }
}
