//! `GET /v1/jobs/{id}/events`: Server-Sent Events read from what is stored, so any API node can
//! stream any job. A generation event carries its number as the event id; a client that
//! reconnects with `Last-Event-ID: 7` gets generation 8 onwards. `?front=none` sends each
//! generation's summary instead of its front (a few hundred bytes, for clients that fetch the
//! front they display).
//!
//! The stream is pulled by its reader: each event is read from the store when the connection
//! can take it (a few generations at a time), so a slow reader costs no memory, and a client
//! that leaves drops the stream and everything it holds, its place among the tenant's open
//! streams included. It wakes on the store's change feed and polls once a second besides
//! (missed wake-ups cost at most a second). It always ends with `end`, or with a comment at
//! shutdown.

use std::collections::VecDeque;
use std::convert::Infallible;
use std::time::Duration;

use axum::extract::State;
use axum::http::HeaderMap;
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use serde::Deserialize;
use serde_json::{json, Value};
use tokio::sync::broadcast;
use utoipa::{IntoParams, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;
use uuid::Uuid;

use super::admission::Permit;
use super::auth::Tenant;
use super::error::{ApiError, Problem};
use super::jobs::{find_job, GenerationView, JobView};
use super::params::{self, JobId, QueryParams};
use super::AppState;
use crate::jobs::Layout;
use crate::store::{Job, JobKind, Progress};

pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new().routes(routes!(job_events))
}

/// Generations read per query: what one stream holds at most besides the event being sent.
const BATCH: usize = 8;
const POLL: Duration = Duration::from_secs(1);

/// What a generation event carries.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub(super) enum FrontDetail {
    /// The front's designs (variables and objectives): the contract's default.
    #[default]
    Full,
    /// Only the summary: generation, evaluations, hypervolume, front size, elapsed seconds.
    None,
}

#[derive(Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub(super) struct EventsQuery {
    /// `none`: generation events carry the summary only (`front_size` instead of `front`).
    #[param(inline)]
    front: Option<FrontDetail>,
}

/// Events of a job: `generation` (optimisations), `progress` (sweeps, studies), `status`, and
/// last `end`.
#[utoipa::path(get, path = "/v1/jobs/{id}/events", tag = "jobs",
    params(("id" = Uuid, Path), EventsQuery, ("Last-Event-ID" = Option<u64>, Header, description = "Resume after this generation")),
    responses(
        (status = 200, description = "An event stream", content_type = "text/event-stream", body = String),
        (status = 400, body = Problem, content_type = "application/problem+json"),
        (status = 401, body = Problem, content_type = "application/problem+json"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "Too many open streams (per tenant or in all)", body = Problem, content_type = "application/problem+json", headers(("Retry-After" = u64, description = "Seconds to wait"))),
    ),
    security((), ("bearer" = []))
)]
async fn job_events(
    State(state): State<AppState>,
    tenant: Tenant,
    JobId(id): JobId,
    QueryParams(query): QueryParams<EventsQuery>,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    const LAST_EVENT_ID: &str = "Last-Event-ID";
    let after = match headers.get("last-event-id") {
        None => 0,
        Some(v) => params::generation_number(
            LAST_EVENT_ID,
            v.to_str().map_err(|_| {
                ApiError::bad_parameter(LAST_EVENT_ID, "must be a generation number")
            })?,
        )?,
    };
    let job = find_job(&state, &tenant, id).await?;
    let permit = state.admission.streams.admit(&tenant.0)?;
    let layout: Option<Layout> = match job.kind {
        JobKind::Optimization => {
            state.store.tenant(&tenant.0).run_document(id).await?.and_then(|run| run.layout)
        }
        _ => None,
    };
    let follower = Follower {
        changes: state.store.changes(),
        state,
        tenant,
        id,
        layout,
        detail: query.front.unwrap_or_default(),
        after,
        pending: VecDeque::new(),
        read_at_once: true,
        last_status: None,
        last_progress: None,
        last_seen: job,
        done: false,
        _permit: permit,
    };
    let stream = futures_util::stream::unfold(follower, |mut follower| async move {
        let event = follower.next_event().await?;
        Some((Ok::<_, Infallible>(event), follower))
    });
    Ok(Sse::new(stream)
        .keep_alive(KeepAlive::new().interval(Duration::from_secs(15)).text("keep-alive"))
        .into_response())
}

/// One client's view of a job: what it has been sent, and the events read but not yet sent.
struct Follower {
    state: AppState,
    tenant: Tenant,
    id: Uuid,
    layout: Option<Layout>,
    detail: FrontDetail,
    /// The last generation sent.
    after: u64,
    pending: VecDeque<Event>,
    /// Read the store without waiting for a change (at the start, and while catching up).
    read_at_once: bool,
    last_status: Option<crate::store::JobStatus>,
    last_progress: Option<(Progress, tokio::time::Instant)>,
    last_seen: Job,
    done: bool,
    changes: broadcast::Receiver<Uuid>,
    /// The stream's place among the tenant's open streams, given back when it is dropped.
    _permit: Permit,
}

impl Follower {
    /// The next event, reading the store (and waiting for changes) as needed; `None` once the
    /// stream has ended.
    async fn next_event(&mut self) -> Option<Event> {
        loop {
            if let Some(event) = self.pending.pop_front() {
                return Some(event);
            }
            if self.done {
                return None;
            }
            self.read().await;
        }
    }

    /// Waits for a change (unless catching up), then queues what is new.
    async fn read(&mut self) {
        if !std::mem::take(&mut self.read_at_once) && self.wait().await {
            self.finish(Event::default().comment("server shutting down"));
            return;
        }
        let job = match self.state.store.tenant(&self.tenant.0).job(self.id).await {
            Ok(Some(job)) => job,
            Ok(None) => {
                // Deleted (so it had finished) between two reads: say so, and end.
                let end = json!({"id": self.id, "status": self.last_seen.status, "deleted": true});
                self.pending.push_back(Event::default().comment("the job was deleted"));
                self.finish(event("end", &end));
                return;
            }
            Err(error) => {
                tracing::warn!(id = %self.id, %error, "event stream: reading the job failed");
                self.pending.push_back(Event::default().comment("storage unavailable; retrying"));
                return;
            }
        };
        if self.last_status != Some(job.status) {
            self.last_status = Some(job.status);
            self.pending.push_back(event("status", &JobView::from(job.clone())));
        }
        let caught_up = if self.layout.is_some() {
            self.read_generations().await
        } else {
            self.queue_progress(&job);
            true
        };
        if !caught_up {
            // More stored generations than one batch: read on before looking at the status.
            self.read_at_once = true;
        } else if job.status.is_finished() {
            self.finish(event("end", &JobView::from(job.clone())));
        }
        self.last_seen = job;
    }

    /// Queues generation events after the last one sent; false if there may be more.
    async fn read_generations(&mut self) -> bool {
        let store = self.state.store.tenant(&self.tenant.0);
        match self.detail {
            FrontDetail::None => {
                // Summaries are small: every one after the last sent, in one read of new rows.
                let Ok(summaries) = store.summaries_after(self.id, self.after).await else {
                    return true;
                };
                for summary in summaries {
                    self.after = summary.generation;
                    let generation = summary.generation.to_string();
                    let summary = GenerationView::from(summary);
                    self.pending.push_back(event("generation", &summary).id(generation));
                }
                true
            }
            FrontDetail::Full => {
                let Ok(records) = store.generations_after(self.id, self.after, BATCH).await else {
                    return true;
                };
                let layout = self.layout.as_ref().expect("an optimisation has a layout");
                for record in &records {
                    let front: Vec<Value> = record
                        .front
                        .rows
                        .iter()
                        .enumerate()
                        .map(|(k, row)| layout.design(k, row))
                        .collect();
                    let data = json!({
                        "generation": record.generation,
                        "evaluations": record.evaluations,
                        "hypervolume": record.hypervolume,
                        "elapsed_seconds": record.elapsed_seconds,
                        "front": front,
                    });
                    self.after = record.generation;
                    let id = record.generation.to_string();
                    self.pending.push_back(event("generation", &data).id(id));
                }
                records.len() < BATCH
            }
        }
    }

    /// A sweep's or study's progress: when it changes, and at least once a second.
    fn queue_progress(&mut self, job: &Job) {
        let due = match &self.last_progress {
            None => true,
            Some((progress, sent)) => *progress != job.progress || sent.elapsed() >= POLL,
        };
        if due {
            self.last_progress = Some((job.progress.clone(), tokio::time::Instant::now()));
            self.pending.push_back(event("progress", &job.progress));
        }
    }

    fn finish(&mut self, last: Event) {
        self.pending.push_back(last);
        self.done = true;
    }

    /// Waits for a change of the job (or any change after a lag), a poll tick, or shutdown
    /// (true).
    async fn wait(&mut self) -> bool {
        let deadline = tokio::time::sleep(POLL);
        tokio::pin!(deadline);
        loop {
            tokio::select! {
                _ = self.state.shutdown.cancelled() => return true,
                _ = &mut deadline => return false,
                changed = self.changes.recv() => match changed {
                    Ok(job) if job == self.id || job.is_nil() => return false,
                    Ok(_) => continue,
                    Err(broadcast::error::RecvError::Lagged(_)) => return false,
                    Err(broadcast::error::RecvError::Closed) => {
                        (&mut deadline).await;
                        return false;
                    }
                },
            }
        }
    }
}

/// An event of `kind` with `data` as JSON (which cannot fail for these values: a failure is a
/// bug, logged, and the event goes out as a comment).
fn event(kind: &str, data: &impl serde::Serialize) -> Event {
    Event::default().event(kind).json_data(data).unwrap_or_else(|error| {
        tracing::error!(%error, "event could not be encoded");
        Event::default().comment("an event could not be encoded")
    })
}
