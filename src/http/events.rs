//! `GET /v1/jobs/{id}/events`: Server-Sent Events read from what is stored, so any API node can
//! stream any job. A generation event carries its number as the event id; a client that
//! reconnects with `Last-Event-ID: 7` gets generation 8 onwards. The stream wakes on the
//! store's change feed and polls once a second besides (missed wake-ups cost at most a second).

use std::convert::Infallible;
use std::time::Duration;

use axum::extract::State;
use axum::http::HeaderMap;
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use serde_json::{json, Value};
use tokio::sync::{broadcast, mpsc};
use tokio_stream::wrappers::ReceiverStream;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;
use uuid::Uuid;

use super::auth::Tenant;
use super::error::{ApiError, Problem};
use super::jobs::find_job;
use super::params::JobId;
use super::AppState;
use crate::jobs::Layout;
use crate::store::{Job, JobKind};

pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new().routes(routes!(job_events))
}

/// Generations read per query while catching up.
const BATCH: usize = 64;
const POLL: Duration = Duration::from_secs(1);

/// Events of a job: `generation` (optimisations), `progress` (sweeps, studies), `status`, and
/// last `end`.
#[utoipa::path(get, path = "/v1/jobs/{id}/events", tag = "jobs",
    params(("id" = Uuid, Path), ("Last-Event-ID" = Option<u64>, Header, description = "Resume after this generation")),
    responses(
        (status = 200, description = "An event stream", content_type = "text/event-stream", body = String),
        (status = 400, body = Problem, content_type = "application/problem+json"),
        (status = 401, body = Problem, content_type = "application/problem+json"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
    ),
    security((), ("bearer" = []))
)]
async fn job_events(
    State(state): State<AppState>,
    tenant: Tenant,
    JobId(id): JobId,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    let job = find_job(&state, &tenant, id).await?;
    let after = match headers.get("last-event-id") {
        None => 0,
        Some(v) => v.to_str().ok().and_then(|s| s.trim().parse::<u64>().ok()).ok_or_else(|| {
            ApiError::bad_parameter("Last-Event-ID", "must be a generation number")
        })?,
    };
    let layout = match job.kind {
        JobKind::Optimization => {
            let (_, layout) =
                state.store.tenant(&tenant.0).run_document(id).await?.unwrap_or_default();
            Layout::from_json(&layout)
        }
        _ => None,
    };
    let (send, receive) = mpsc::channel(16);
    let changes = state.store.changes();
    tokio::spawn(stream_job(state, tenant, job, layout, after, changes, send));
    let stream = ReceiverStream::new(receive);
    Ok(Sse::new(stream)
        .keep_alive(KeepAlive::new().interval(Duration::from_secs(15)).text("keep-alive"))
        .into_response())
}

type Sender = mpsc::Sender<Result<Event, Infallible>>;

/// Feeds one client until the job ends, the client leaves, or the server shuts down.
async fn stream_job(
    state: AppState,
    tenant: Tenant,
    first: Job,
    layout: Option<Layout>,
    mut after: u64,
    mut changes: broadcast::Receiver<Uuid>,
    send: Sender,
) {
    let id = first.id;
    let mut last_status = None;
    let mut last_progress = Value::Null;
    let mut last_progress_sent = tokio::time::Instant::now() - POLL;
    loop {
        let job = match state.store.tenant(&tenant.0).job(id).await {
            Ok(Some(job)) => job,
            Ok(None) => return, // deleted: nothing more to say
            Err(error) => {
                tracing::warn!(%id, %error, "event stream: reading the job failed");
                let _ =
                    send.send(Ok(Event::default().comment("storage unavailable; retrying"))).await;
                if wait(&state, &mut changes, id).await {
                    return;
                }
                continue;
            }
        };
        if last_status != Some(job.status) {
            last_status = Some(job.status);
            if !emit(&send, Event::default().event("status").json_data(&job)).await {
                return;
            }
        }
        if let Some(layout) = &layout {
            loop {
                let records =
                    match state.store.tenant(&tenant.0).generations_after(id, after, BATCH).await {
                        Ok(records) => records,
                        Err(_) => break,
                    };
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
                    let event = Event::default()
                        .event("generation")
                        .id(record.generation.to_string())
                        .json_data(&data);
                    if !emit(&send, event).await {
                        return;
                    }
                    after = record.generation;
                }
                if records.len() < BATCH {
                    break;
                }
            }
        } else if job.progress != last_progress || last_progress_sent.elapsed() >= POLL {
            last_progress = job.progress.clone();
            last_progress_sent = tokio::time::Instant::now();
            if !emit(&send, Event::default().event("progress").json_data(&job.progress)).await {
                return;
            }
        }
        if job.status.is_finished() {
            let _ = emit(&send, Event::default().event("end").json_data(&job)).await;
            return;
        }
        if wait(&state, &mut changes, id).await {
            let _ = send.send(Ok(Event::default().comment("server shutting down"))).await;
            return;
        }
    }
}

async fn emit(send: &Sender, event: Result<Event, axum::Error>) -> bool {
    match event {
        Ok(event) => send.send(Ok(event)).await.is_ok(),
        Err(error) => {
            tracing::error!(%error, "event could not be encoded");
            false
        }
    }
}

/// Waits for a change of the job (or any change after a lag), a poll tick, or shutdown (true).
async fn wait(state: &AppState, changes: &mut broadcast::Receiver<Uuid>, id: Uuid) -> bool {
    let deadline = tokio::time::sleep(POLL);
    tokio::pin!(deadline);
    loop {
        tokio::select! {
            _ = state.shutdown.cancelled() => return true,
            _ = &mut deadline => return false,
            changed = changes.recv() => match changed {
                Ok(job) if job == id || job.is_nil() => return false,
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
