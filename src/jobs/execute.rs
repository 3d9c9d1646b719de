//! Running one claimed attempt of a job. The computation runs on rayon; its per-generation (or
//! per-batch) callback hands records to this async side through a bounded channel, which stores
//! them, fenced by the lease (the per-generation work is in `observers`). A heartbeat guard
//! renews the lease meanwhile. Whatever stops the run —
//! a client's cancel, shutdown, a lost lease — is raised in one flag that the callback reads at
//! the next generation boundary.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use serde_json::Value;
use tokio::sync::{broadcast, mpsc};
use tokio_util::sync::CancellationToken;
use uuid::Uuid;

use super::checkpoint_compact::{self, decode_stored};
use super::observers::{EvaluationMetrics, GenerationObservers, Message, Outbox, ProgressObserver};
use super::{panic_message, ComputeError, RunError};
use crate::cancel::CancelToken;
use crate::design::accuracy_study::{study, subject_from_document};
use crate::design::algorithm::Overrides;
use crate::design::run::{result_document, PreparedRun};
use crate::design::{Sweep, SweepProgress};
use crate::optim::Run;
use crate::store::{
    AccuracyRun, Ack, Claimed, CountProgress, Lease, Outcome, RunDocument, Store, StoreError,
    ANY_JOB,
};

pub(super) struct Context {
    pub store: Arc<dyn Store>,
    pub pool: Option<Arc<rayon::ThreadPool>>,
    pub lease_duration: Duration,
    pub shutdown: CancellationToken,
}

/// Why a run is being stopped (0: it is not).
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Debug)]
#[repr(u8)]
enum Stop {
    Running = 0,
    Cancelled = 1,
    Shutdown = 2,
    /// The lease was lost: write nothing more.
    Lost = 3,
}

/// The reason, and a token raised with any reason: the optimiser and the solver check it, so a
/// stop takes effect within one Newton iteration, not at the end of the generation.
#[derive(Clone)]
struct StopFlag(Arc<AtomicU8>, CancelToken);

impl Default for StopFlag {
    fn default() -> Self {
        Self(Arc::default(), CancelToken::new())
    }
}

impl StopFlag {
    fn get(&self) -> Stop {
        match self.0.load(Ordering::Acquire) {
            0 => Stop::Running,
            1 => Stop::Cancelled,
            2 => Stop::Shutdown,
            _ => Stop::Lost,
        }
    }

    /// Raises the flag; a stronger reason (lost > shutdown > cancelled) is never lowered.
    fn raise(&self, stop: Stop) {
        self.0.fetch_max(stop as u8, Ordering::AcqRel);
        self.1.cancel();
    }

    fn token(&self) -> CancelToken {
        self.1.clone()
    }
}

/// Runs the attempt to its end and records the outcome.
pub(super) async fn run(context: &Context, claimed: Claimed) {
    let lease = claimed.lease.clone();
    let stop = StopFlag::default();
    let (send, receive) = mpsc::channel(8);
    let spawned = match &claimed.run_document {
        RunDocument::Optimization(problem) => {
            spawn_optimization(context, problem, &claimed, stop.clone(), send)
        }
        RunDocument::Sweep(sweep) => spawn_sweep(context, sweep, stop.clone(), send),
        RunDocument::Accuracy(study) => spawn_accuracy(context, study, send),
    };
    if let Err(error) = spawned {
        finish(context, &lease, Outcome::Failed { error: error.to_string() }).await;
        return;
    }
    let heartbeat = Heartbeat::start(
        context.store.clone(),
        lease.clone(),
        context.lease_duration,
        stop.clone(),
    );
    let finished = record(context, &lease, &stop, receive).await;
    drop(heartbeat);
    let outcome = match (stop.get(), finished) {
        (Stop::Lost, _) => {
            tracing::warn!(job = %lease.job, attempt = lease.attempt, "lease lost; the attempt's results are dropped");
            return;
        }
        (Stop::Shutdown, _) => Outcome::Released,
        (Stop::Cancelled, Ok(result)) => {
            Outcome::Cancelled { result: Some(mark_cancelled(result)) }
        }
        (Stop::Cancelled, Err(_)) => Outcome::Cancelled { result: None },
        (Stop::Running, Ok(result)) => Outcome::Succeeded { result },
        (Stop::Running, Err(error)) => Outcome::Failed { error: error.to_string() },
    };
    finish(context, &lease, outcome).await;
}

/// How long after a change of the job (seen on the store's change feed) the worker asks whether
/// it was a cancel, unless a write of its own answered that first: its own writes are changes
/// too, and a run storing a generation every few milliseconds must not pay a second
/// transaction for each.
const CHANGE_CHECK_DELAY: Duration = Duration::from_millis(200);

/// The most generations one write stores (they queue up behind a slow write; the computation's
/// channel holds 8 of them).
const MAX_GENERATIONS_PER_WRITE: usize = 32;

/// Stores what the computation sends until it finishes; shutdown raises the stop flag. A cancel
/// is heard from every write's acknowledgement, from the heartbeat, and from the change feed
/// (within [`CHANGE_CHECK_DELAY`], however long a generation takes).
async fn record(
    context: &Context,
    lease: &Lease,
    stop: &StopFlag,
    mut receive: mpsc::Receiver<Message>,
) -> Result<Value, RunError> {
    let mut changes = Some(context.store.changes());
    let mut check_at: Option<tokio::time::Instant> = None;
    // A message taken from the channel behind a batch of generations, handled next.
    let mut pending: Option<Message> = None;
    loop {
        let message = if let Some(message) = pending.take() {
            Some(message)
        } else {
            tokio::select! {
            message = receive.recv() => message,
            _ = context.shutdown.cancelled(), if stop.get() < Stop::Shutdown => {
                stop.raise(Stop::Shutdown);
                continue;
            }
            changed = next_change(&mut changes) => {
                let ours = match changed {
                    Ok(job) => job == lease.job || job == ANY_JOB,
                    Err(broadcast::error::RecvError::Lagged(_)) => true,
                    Err(broadcast::error::RecvError::Closed) => {
                        changes = None;
                        false
                    }
                };
                if ours && check_at.is_none() {
                    check_at = Some(tokio::time::Instant::now() + CHANGE_CHECK_DELAY);
                }
                continue;
            }
            _ = sleep_until(check_at) => {
                check_at = None;
                if stop.get() < Stop::Lost {
                    acknowledge(context.store.renew(lease, context.lease_duration).await, stop, lease);
                }
                continue;
            }
            }
        };
        let Some(message) = message else {
            return Err(RunError::Internal("the computation ended without a result".into()));
        };
        let written = match message {
            Message::Finished(result) => return result,
            Message::Generation { record, mut checkpoint, mut progress } => {
                if stop.get() == Stop::Lost {
                    continue;
                }
                // Generations that queued up while the last one was stored go in one
                // transaction, with the latest checkpoint only: one commit (and one fsync) and
                // one checkpoint's encoding for all of them.
                let mut records = vec![record];
                while records.len() < MAX_GENERATIONS_PER_WRITE {
                    match receive.try_recv() {
                        Ok(Message::Generation { record, checkpoint: c, progress: p }) => {
                            records.push(record);
                            (checkpoint, progress) = (c, p);
                        }
                        Ok(other) => {
                            pending = Some(other);
                            break;
                        }
                        Err(_) => break,
                    }
                }
                let latest = records.last().expect("one record at least");
                metrics::gauge!("beamopt_generation_front_size").set(latest.front.len() as f64);
                // Megabytes at large populations: CPU work, not for the async threads.
                let encoded =
                    tokio::task::spawn_blocking(move || checkpoint_compact::encode(*checkpoint));
                match encoded.await {
                    Ok(Ok(checkpoint)) => {
                        context
                            .store
                            .record_generations(lease, &records, &checkpoint, &progress)
                            .await
                    }
                    Ok(Err(error)) => Err(StoreError::corrupt("checkpoint", error)),
                    Err(panicked) => Err(StoreError::corrupt("checkpoint", panicked)),
                }
            }
            Message::Progress(progress) => {
                if stop.get() == Stop::Lost {
                    continue;
                }
                context.store.record_progress(lease, &progress).await
            }
        };
        // The acknowledgement says whether the job was cancelled: no separate check needed.
        check_at = None;
        acknowledge(written, stop, lease);
    }
}

/// The next change on the feed; never, once it is closed.
async fn next_change(
    feed: &mut Option<broadcast::Receiver<Uuid>>,
) -> Result<Uuid, broadcast::error::RecvError> {
    match feed {
        Some(feed) => feed.recv().await,
        None => std::future::pending().await,
    }
}

/// Sleeps until `at`; never, without one.
async fn sleep_until(at: Option<tokio::time::Instant>) {
    match at {
        Some(at) => tokio::time::sleep_until(at).await,
        None => std::future::pending().await,
    }
}

fn acknowledge(written: Result<Ack, StoreError>, stop: &StopFlag, lease: &Lease) {
    match written {
        Ok(ack) if ack.cancel_requested => stop.raise(Stop::Cancelled),
        Ok(_) => {}
        Err(StoreError::Fenced) => stop.raise(Stop::Lost),
        Err(error) => {
            // The database is unreachable: stop; the lease expires and the job resumes from
            // its last stored checkpoint elsewhere or later.
            tracing::error!(job = %lease.job, %error, "storing failed; giving the attempt up");
            stop.raise(Stop::Lost);
        }
    }
}

/// The lease's heartbeat: renews it every third of its duration and hears a cancel or a lost
/// lease meanwhile. It stops when the guard is dropped, however the attempt ends.
struct Heartbeat(tokio::task::JoinHandle<()>);

impl Heartbeat {
    fn start(store: Arc<dyn Store>, lease: Lease, duration: Duration, stop: StopFlag) -> Self {
        Self(tokio::spawn(async move {
            let mut interval = tokio::time::interval(duration / 3);
            interval.tick().await;
            loop {
                interval.tick().await;
                match store.renew(&lease, duration).await {
                    Ok(ack) if ack.cancel_requested => stop.raise(Stop::Cancelled),
                    Ok(_) => {}
                    Err(StoreError::Fenced) => {
                        stop.raise(Stop::Lost);
                        return;
                    }
                    Err(error) => {
                        tracing::warn!(job = %lease.job, %error, "lease renewal failed; retrying")
                    }
                }
            }
        }))
    }
}

impl Drop for Heartbeat {
    fn drop(&mut self) {
        self.0.abort();
    }
}

async fn finish(context: &Context, lease: &Lease, outcome: Outcome) {
    let name = match &outcome {
        Outcome::Succeeded { .. } => "succeeded",
        Outcome::Cancelled { .. } => "cancelled",
        Outcome::Failed { .. } => "failed",
        Outcome::Released => "released",
    };
    if let Outcome::Failed { error } = &outcome {
        tracing::warn!(job = %lease.job, %error, "attempt failed");
    }
    match context.store.finish(lease, outcome).await {
        Ok(()) => {
            tracing::info!(job = %lease.job, attempt = lease.attempt, outcome = name, "attempt ended")
        }
        Err(error) => {
            tracing::warn!(job = %lease.job, %error, "could not record the attempt's end")
        }
    }
}

fn mark_cancelled(mut result: Value) -> Value {
    if result.get("stopped_by").is_some() {
        result["stopped_by"] = "cancelled".into();
    }
    result
}

fn spawn_on(pool: &Option<Arc<rayon::ThreadPool>>, work: impl FnOnce() + Send + 'static) {
    match pool {
        Some(pool) => pool.spawn(work),
        None => rayon::spawn(work),
    }
}

/// Runs `work` on the pool and sends its answer (a panic becomes an error).
fn spawn_computation(
    context: &Context,
    send: mpsc::Sender<Message>,
    work: impl FnOnce(&mpsc::Sender<Message>) -> Result<Value, RunError> + Send + 'static,
) {
    spawn_on(&context.pool, move || {
        let result = catch_unwind(AssertUnwindSafe(|| work(&send)))
            .unwrap_or_else(|panic| Err(ComputeError::Panicked(panic_message(&*panic)).into()));
        let _ = send.blocking_send(Message::Finished(result));
    });
}

fn spawn_optimization(
    context: &Context,
    problem: &Value,
    claimed: &Claimed,
    stop: StopFlag,
    send: mpsc::Sender<Message>,
) -> Result<(), RunError> {
    let document = problem.clone();
    let checkpoint = claimed.checkpoint.as_deref().map(decode_stored).transpose()?;
    let fresh = checkpoint.is_none();
    spawn_computation(context, send, move |send| {
        let PreparedRun { problem, config } =
            PreparedRun::from_json(&document, &Overrides::default())?;
        let started = Instant::now();
        let running = stop.clone();
        let mut observers = GenerationObservers {
            progress: ProgressObserver { generations: config.termination.generations },
            metrics: EvaluationMetrics::new(fresh),
            outbox: Outbox(send.clone()),
            keep_going: Box::new(move || running.get() == Stop::Running),
        };
        let run = match checkpoint {
            Some(state) => Run::from_checkpoint(&problem, state, config.termination.clone())?,
            None => Run::new(&problem, &config)?,
        };
        let run = run.with_cancel(stop.token()).observe(|g| observers.on_generation(g));
        if stop.get() == Stop::Lost || stop.get() == Stop::Shutdown {
            return Ok(Value::Null); // not recorded: the job resumes from its checkpoint
        }
        let elapsed = run.checkpoint.elapsed_seconds.max(started.elapsed().as_secs_f64());
        let mut document = result_document(&problem, run, elapsed);
        document.checkpoint = None;
        serde_json::to_value(&document).map_err(|e| RunError::Internal(e.to_string()))
    });
    Ok(())
}

fn spawn_sweep(
    context: &Context,
    sweep: &Value,
    stop: StopFlag,
    send: mpsc::Sender<Message>,
) -> Result<(), RunError> {
    let document = sweep.clone();
    spawn_computation(context, send, move |send| {
        let sweep = Sweep::from_json(&document)?;
        let mut last_sent = Instant::now();
        let on_progress = |p: SweepProgress| {
            // Progress at most every 0.5 s: events go out every second at the latest.
            if last_sent.elapsed() >= Duration::from_millis(500) || p.done == p.total {
                last_sent = Instant::now();
                let progress = CountProgress {
                    done: p.done as u64,
                    failures: p.failures as u64,
                    total: p.total as u64,
                };
                let _ = send.blocking_send(Message::Progress(progress.into()));
            }
        };
        match sweep.run_with(on_progress, &stop.token()) {
            Some(result) => {
                serde_json::to_value(&result).map_err(|e| RunError::Internal(e.to_string()))
            }
            None => Err(RunError::Stopped),
        }
    });
    Ok(())
}

fn spawn_accuracy(
    context: &Context,
    run: &AccuracyRun,
    send: mpsc::Sender<Message>,
) -> Result<(), RunError> {
    let AccuracyRun { quick, simulation } = run.clone();
    spawn_computation(context, send, move |send| {
        let subject = subject_from_document(&simulation, "design")?;
        let report = study(std::slice::from_ref(&subject), quick, |done| {
            let progress = CountProgress { done: done as u64, failures: 0, total: 1 };
            let _ = send.blocking_send(Message::Progress(progress.into()));
        })?;
        serde_json::to_value(&report).map_err(|e| RunError::Internal(e.to_string()))
    });
    Ok(())
}
