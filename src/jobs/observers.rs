//! What a running optimisation does at each generation, one small observer per concern: the
//! stored front (record), the job's progress, the evaluation metrics, the optimiser's
//! checkpoint, and the hand-over of all three to the async side that stores them and so wakes
//! the event streams (events). They run on the optimiser's coordinating thread, in this order,
//! and [`GenerationObservers::on_generation`] then says whether the run goes on. Whatever can
//! wait is left to the async side: the next generation waits for this thread, and at
//! population 10,000 the checkpoint is megabytes.

use std::time::Instant;

use serde_json::Value;
use tokio::sync::mpsc;

use super::RunError;
use crate::optim::{Checkpoint, Control, Generation};
use crate::store::{FrontMatrix, FrontRow, GenerationRecord, OptimizationProgress, Progress};

/// What the computation sends to the async side.
pub(super) enum Message {
    /// The checkpoint as the optimiser left it: encoded by the receiver, off this thread.
    Generation {
        record: GenerationRecord,
        checkpoint: Box<Checkpoint>,
        progress: OptimizationProgress,
    },
    Progress(Progress),
    Finished(Result<Value, RunError>),
}

/// The stored front of a generation: its feasible first-front designs, with their outputs
/// (the tips), so that reading the front simulates nothing.
pub(super) fn record(generation: &Generation) -> GenerationRecord {
    let rows = generation
        .front
        .iter()
        .filter(|i| i.failure.is_none())
        .map(|i| FrontRow {
            x: i.x.clone(),
            objectives: i.objectives.clone(),
            outputs: i.outputs.clone(),
        })
        .collect();
    GenerationRecord {
        generation: generation.generation as u64,
        evaluations: generation.evaluations as u64,
        hypervolume: generation.hypervolume,
        elapsed_seconds: generation.elapsed.as_secs_f64(),
        front: FrontMatrix::new(rows),
    }
}

/// The job's progress as clients read it.
pub(super) struct ProgressObserver {
    /// The run's generation budget, if it has one.
    pub generations: Option<usize>,
}

impl ProgressObserver {
    pub fn of(&self, generation: &Generation, state: &Checkpoint) -> OptimizationProgress {
        OptimizationProgress {
            evaluations: generation.evaluations as u64,
            failures: state.failed_evaluations as u64,
            generation: generation.generation as u64,
            generations: self.generations.map(|g| g as u64),
            hypervolume: Some(generation.hypervolume),
        }
    }
}

/// `beamopt_evaluations_total` and this attempt's `beamopt_evaluations_per_second`.
pub(super) struct EvaluationMetrics {
    started: Instant,
    /// Evaluations at the first generation this attempt saw, and at the last one; a fresh run
    /// starts from (0, 0): it evaluated its initial population itself.
    seen: Option<(usize, usize)>,
}

impl EvaluationMetrics {
    pub fn new(fresh: bool) -> Self {
        Self { started: Instant::now(), seen: fresh.then_some((0, 0)) }
    }

    pub fn observe(&mut self, generation: &Generation) {
        let now = generation.evaluations;
        let (first, last) = self.seen.unwrap_or((now, now));
        self.seen = Some((first, now));
        metrics::counter!("beamopt_evaluations_total").increment(now.saturating_sub(last) as u64);
        let seconds = self.started.elapsed().as_secs_f64();
        if seconds > 0.0 {
            metrics::gauge!("beamopt_evaluations_per_second")
                .set(now.saturating_sub(first) as f64 / seconds);
        }
    }
}

/// The hand-over to the async side; blocking is fine here (a rayon coordinating thread), and
/// bounds how far the computation runs ahead of the database.
pub(super) struct Outbox(pub mpsc::Sender<Message>);

impl Outbox {
    pub fn send(&self, message: Message) {
        // Closed: the async side gave up on the attempt (lost lease); the stop flag ends the run.
        let _ = self.0.blocking_send(message);
    }
}

/// The observers of one optimisation attempt, and whether it goes on.
pub(super) struct GenerationObservers {
    pub progress: ProgressObserver,
    pub metrics: EvaluationMetrics,
    pub outbox: Outbox,
    pub keep_going: Box<dyn Fn() -> bool + Send>,
}

impl GenerationObservers {
    pub fn on_generation(&mut self, generation: &Generation) -> Control {
        let state = generation.checkpoint();
        self.metrics.observe(generation);
        self.outbox.send(Message::Generation {
            record: record(generation),
            progress: self.progress.of(generation, &state),
            checkpoint: Box::new(state),
        });
        if (self.keep_going)() {
            Control::Continue
        } else {
            Control::Stop
        }
    }
}
