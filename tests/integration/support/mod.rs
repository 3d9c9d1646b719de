//! Helpers of the integration tests: `common` (beams, scenes, reference solutions, running the
//! command line, example documents, scratch directories), `server` (the service in-process or
//! as the real binary, and an HTTP client), `pgtest` (fresh PostgreSQL databases).

pub mod common;
pub mod pgtest;
pub mod server;
