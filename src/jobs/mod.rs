//! Jobs: what a submitted document becomes ([`submit`]), how a worker claims and runs it
//! ([`worker`]), and how stored fronts get their names back ([`layout`]).
//!
//! CPU work (validation with its trial simulation, optimisations, sweeps, studies) runs on rayon,
//! never on the async runtime's threads: [`on_rayon`] hands a closure over and awaits its answer.

pub mod designs;
pub mod layout;
pub mod submit;
pub mod worker;

mod execute;
mod observers;

pub use layout::Layout;
pub use worker::{Worker, WorkerConfig};

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Arc;

/// Runs `work` on `pool` (rayon's global pool if `None`) and awaits its value. A panic becomes
/// an error instead of taking the service down.
pub async fn on_rayon<T: Send + 'static>(
    pool: Option<&Arc<rayon::ThreadPool>>,
    work: impl FnOnce() -> T + Send + 'static,
) -> Result<T, String> {
    let (send, receive) = tokio::sync::oneshot::channel();
    let job = move || {
        let _ = send.send(catch_unwind(AssertUnwindSafe(work)));
    };
    match pool {
        Some(pool) => pool.spawn(job),
        None => rayon::spawn(job),
    }
    match receive.await {
        Ok(Ok(value)) => Ok(value),
        Ok(Err(panic)) => Err(format!("internal error: {}", panic_message(&panic))),
        Err(_) => Err("internal error: the computation was dropped".into()),
    }
}

/// The message of a caught panic.
pub(crate) fn panic_message(panic: &(dyn std::any::Any + Send)) -> String {
    panic
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_else(|| "panic".into())
}
