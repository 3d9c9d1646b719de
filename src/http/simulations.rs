//! `POST /v1/simulations` (one design, now, time-limited) and `POST /v1/studies/accuracy` (what
//! accuracy costs in time for a design, as a job).

use axum::extract::State;
use axum::http::StatusCode;
use axum::response::Response;
use axum::Json;
use serde::Deserialize;
use serde_json::{json, Value};
use utoipa::IntoParams;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::auth::Tenant;
use super::body::JsonDocument;
use super::error::{ApiError, Problem};
use super::jobs::{created, queue_full, JobView};
use super::params::{self, QueryParams};
use super::AppState;
use crate::cancel::CancelToken;
use crate::jobs::on_rayon;
use crate::jobs::submit;
use crate::model::{self, Error as ModelError};
use crate::store::Created;

pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new().routes(routes!(simulate)).routes(routes!(accuracy_study))
}

/// Simulate one design: tip, shape, objectives, events, diagnostics.
#[utoipa::path(post, path = "/v1/simulations", tag = "simulations",
    request_body(content = Object, content_type = "application/json", description = "A simulation document"),
    responses(
        (status = 200, description = "The simulation result", body = Object),
        (status = 400, body = Problem, content_type = "application/problem+json"),
        (status = 401, body = Problem, content_type = "application/problem+json"),
        (status = 413, body = Problem, content_type = "application/problem+json"),
        (status = 415, body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid document, or no solution (kind: time_limit, no_convergence, …)", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "Too many simulations under way (per tenant or in all)", body = Problem, content_type = "application/problem+json", headers(("Retry-After" = u64, description = "Seconds to wait"))),
    ),
    security((), ("bearer" = []))
)]
async fn simulate(
    State(state): State<AppState>,
    tenant: Tenant,
    JsonDocument(mut document): JsonDocument,
) -> Result<Json<Value>, ApiError> {
    let limit_ms = state.limits.simulation_time.as_millis() as u64;
    if let Some(solver) = document.get_mut("solver").and_then(Value::as_object_mut) {
        match solver.get("time_limit_ms").and_then(Value::as_u64) {
            Some(asked) if asked > limit_ms => {
                return Err(ApiError::invalid(
                    "solver.time_limit_ms",
                    format!("at most {limit_ms} on this service (got {asked})"),
                ))
            }
            Some(_) => {}
            None => {
                solver.insert("time_limit_ms".into(), json!(limit_ms));
            }
        }
    } else if document.is_object() && document.get("solver").is_none_or(Value::is_null) {
        // `"solver": null` means the defaults, as an absent one does: with the time limit.
        document["solver"] = json!({"time_limit_ms": limit_ms});
    }
    // A place of this tenant's (429 at once beyond), held by the computation itself: it comes
    // back when the solve has stopped, not when the client stops waiting.
    let permit = state.admission.simulations.admit(&tenant.0)?;
    let cancel = CancelToken::new();
    // Dropped with this handler's future (the client went away, or the route's timeout): the
    // solve stops at its next limit check instead of burning a thread for nothing.
    let _stop_when_dropped = cancel.cancel_on_drop();
    let limits = state.limits.jobs.documents;
    let computation = cancel.clone();
    let solve = on_rayon(Some(&state.admission.simulation_pool), move || {
        let _permit = permit;
        model::simulate_json_cancellable(&document, &limits, &computation).map(serde_json::to_value)
    });
    // The time limit bounds the whole request: `solver.time_limit_ms` bounds each solve, and an
    // uncertainty analysis by sampling is many solves.
    let Ok(result) = tokio::time::timeout(state.limits.simulation_time, solve).await else {
        cancel.cancel();
        return Err(over_time_limit(limit_ms));
    };
    match result? {
        Ok(Ok(value)) => Ok(Json(value)),
        Ok(Err(e)) => Err(ApiError::Internal(e.to_string())),
        Err(ModelError::Input(input)) => Err(ApiError::invalid(input.path, input.message)),
        Err(ModelError::Solve(solve)) => {
            let kind =
                serde_json::to_value(solve.kind).ok().and_then(|v| v.as_str().map(String::from));
            Err(ApiError::Unsolved {
                kind: kind.unwrap_or_else(|| "no_solution".into()),
                detail: solve.to_string(),
            })
        }
    }
}

/// The answer of a simulation that ran past the service's time limit as a whole (a sampling
/// analysis's draws, each within its own limit, add up).
fn over_time_limit(limit_ms: u64) -> ApiError {
    ApiError::Unsolved {
        kind: "time_limit".into(),
        detail: format!(
            "the simulation took longer than this service's time limit of {limit_ms} ms for \
             POST /v1/simulations (--simulation-time-limit-ms), which bounds the whole request, \
             every draw of an uncertainty analysis included; ask for fewer samples, or run \
             `beamopt simulate` for a longer analysis"
        ),
    }
}

#[derive(Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub(super) struct StudyQuery {
    /// A small grid with one timing run per cell (seconds instead of minutes; times are not medians).
    quick: Option<bool>,
    label: Option<String>,
}

/// Queue an accuracy study of a design: error against time for every discretisation.
#[utoipa::path(post, path = "/v1/studies/accuracy", tag = "simulations", params(StudyQuery),
    request_body(content = Object, content_type = "application/json", description = "A simulation document"),
    responses(
        (status = 202, description = "Queued: a job of kind `accuracy`", body = JobView),
        (status = 400, body = Problem, content_type = "application/problem+json"),
        (status = 401, body = Problem, content_type = "application/problem+json"),
        (status = 413, body = Problem, content_type = "application/problem+json"),
        (status = 415, body = Problem, content_type = "application/problem+json"),
        (status = 422, body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "The tenant's queue is full", body = Problem, content_type = "application/problem+json", headers(("Retry-After" = u64, description = "Seconds to wait"))),
    ),
    security((), ("bearer" = []))
)]
async fn accuracy_study(
    State(state): State<AppState>,
    tenant: Tenant,
    QueryParams(query): QueryParams<StudyQuery>,
    JsonDocument(document): JsonDocument,
) -> Result<Response, ApiError> {
    let label = params::label(query.label)?;
    let submission = submit::accuracy_document(&document, query.quick.unwrap_or(false)).await?;
    let limits = &state.limits.jobs;
    let (projected, quota) = (submission.projected_bytes, state.limits.storage_per_tenant);
    let new_job = submission.into_new_job(document, label, None, limits, quota);
    match state.store.tenant(&tenant.0).create_job(new_job).await? {
        Created::New(job) | Created::Existing(job) => {
            state.wake_workers.notify_waiters();
            Ok(created(job, StatusCode::ACCEPTED))
        }
        Created::QueueFull => Err(queue_full(limits)),
        Created::OverQuota { stored } => Err(super::jobs::over_quota(stored, projected, quota)),
        Created::KeyReused => Err(ApiError::Internal("idempotency without a key".into())),
    }
}
