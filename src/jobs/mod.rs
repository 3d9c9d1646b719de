//! Jobs: what a submitted document becomes ([`submit`]), how a worker claims and runs it
//! ([`worker`]), and how stored fronts get their names back ([`layout`]).
//!
//! CPU work (validation with its trial simulation, optimisations, sweeps, studies) runs on rayon,
//! never on the async runtime's threads: [`on_rayon`] hands a closure over and awaits its answer.

pub mod designs;
pub mod layout;
pub mod submit;
pub mod thread_priority;
pub mod worker;

mod checkpoint_compact;
mod execute;
mod observers;

pub use layout::Layout;
pub use worker::{Worker, WorkerConfig};

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Arc;

use crate::design::accuracy_study::StudyError;
use crate::design::run::CheckpointError;
use crate::{design, model, optim};

/// Why a computation handed to rayon gave no value: always a bug, never the input's fault.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ComputeError {
    #[error("internal error: {0}")]
    Panicked(String),
    #[error("internal error: the computation was dropped")]
    Dropped,
}

/// Why a job's attempt ended without a result. `Display` is the text stored as the job's
/// `error` (and logged): `field: message` for a refused document, as the CLI prints it.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The run document was refused when the run started (submission validated it, so this
    /// takes a document stored by another version of beamopt).
    #[error(transparent)]
    Input(#[from] design::Error),
    /// The stored checkpoint cannot be resumed from.
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    #[error(transparent)]
    StoredCheckpoint(#[from] checkpoint_compact::CompactCheckpointError),
    /// The solver found no answer the run needs (an accuracy study's reference solution).
    #[error(transparent)]
    Unsolved(#[from] StudyError),
    /// A bug, never the input's fault.
    #[error(transparent)]
    Compute(#[from] ComputeError),
    #[error("internal error: {0}")]
    Internal(String),
    /// A sweep stopped before its end (cancel, shutdown or a lost lease).
    #[error("stopped")]
    Stopped,
}

impl From<optim::Error> for RunError {
    fn from(error: optim::Error) -> Self {
        Self::Input(error.into())
    }
}

impl From<model::InputError> for RunError {
    fn from(error: model::InputError) -> Self {
        Self::Input(error.into())
    }
}

/// Runs `work` on `pool` (rayon's global pool if `None`) and awaits its value. A panic becomes
/// an error instead of taking the service down.
pub async fn on_rayon<T: Send + 'static>(
    pool: Option<&Arc<rayon::ThreadPool>>,
    work: impl FnOnce() -> T + Send + 'static,
) -> Result<T, ComputeError> {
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
        Ok(Err(panic)) => Err(ComputeError::Panicked(panic_message(&panic))),
        Err(_) => Err(ComputeError::Dropped),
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
