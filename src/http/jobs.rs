//! `/v1/jobs`: submit, list, read, cancel and delete jobs; their documents, hypervolume
//! history and final results.

use axum::extract::State;
use axum::http::{header, HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use chrono::{DateTime, Utc};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use sha2::{Digest, Sha256};
use utoipa::{IntoParams, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;
use uuid::Uuid;

use super::auth::Tenant;
use super::body::JsonDocument;
use super::error::{ApiError, Problem};
use super::params::{self, JobId, QueryParams};
use super::AppState;
use crate::jobs::submit::{self, JobLimits};
use crate::store::{
    Change, Created, GenerationSummary, Job, JobKind, JobQuery, JobStatus, Progress,
};

pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(submit_job, list_jobs))
        .routes(routes!(get_job, delete_job))
        .routes(routes!(get_document))
        .routes(routes!(get_generations))
        .routes(routes!(get_result))
        .routes(routes!(cancel_job))
}

/// A job as clients see it.
#[derive(Debug, Serialize, ToSchema)]
#[schema(as = Job)]
pub(super) struct JobView {
    id: Uuid,
    kind: JobKind,
    status: JobStatus,
    label: Option<String>,
    created_at: DateTime<Utc>,
    started_at: Option<DateTime<Utc>>,
    finished_at: Option<DateTime<Utc>>,
    /// How many times a worker has claimed the job.
    attempts: u32,
    /// Optimisations: `{generation, generations, evaluations, failures, hypervolume}`;
    /// sweeps: `{done, total, failures}`.
    #[schema(value_type = Object)]
    progress: Progress,
    error: Option<String>,
}

impl From<Job> for JobView {
    fn from(job: Job) -> Self {
        Self {
            id: job.id,
            kind: job.kind,
            status: job.status,
            label: job.label,
            created_at: job.created_at,
            started_at: job.started_at,
            finished_at: job.finished_at,
            attempts: job.attempts,
            progress: job.progress,
            error: job.error,
        }
    }
}

/// The hypervolume history entry of a generation, without its front.
#[derive(Serialize, ToSchema)]
#[schema(as = GenerationSummary)]
pub(super) struct GenerationView {
    generation: u64,
    evaluations: u64,
    hypervolume: f64,
    front_size: u64,
    elapsed_seconds: f64,
}

impl From<GenerationSummary> for GenerationView {
    fn from(summary: GenerationSummary) -> Self {
        let GenerationSummary { generation, evaluations, hypervolume, front_size, elapsed_seconds } =
            summary;
        Self { generation, evaluations, hypervolume, front_size, elapsed_seconds }
    }
}

/// The job, or 404 (also for another tenant's job: its existence is not revealed).
pub(super) async fn find_job(state: &AppState, tenant: &Tenant, id: Uuid) -> Result<Job, ApiError> {
    state.store.tenant(&tenant.0).job(id).await?.ok_or_else(|| no_job(id))
}

pub(super) fn no_job(id: Uuid) -> ApiError {
    ApiError::NotFound(format!("no job {id}"))
}

#[derive(Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub(super) struct SubmitQuery {
    /// A name to show in lists.
    label: Option<String>,
}

pub(super) fn created(job: Job, status: StatusCode) -> Response {
    let location = format!("/v1/jobs/{}", job.id);
    (status, [(header::LOCATION, location)], Json(JobView::from(job))).into_response()
}

/// Queue an optimisation (a problem document, with `variables`) or a sweep (with `axes`).
#[utoipa::path(post, path = "/v1/jobs", tag = "jobs",
    params(SubmitQuery, ("Idempotency-Key" = Option<String>, Header, description = "Repeat a submission safely: the same key and body give the same job")),
    request_body(content = Object, content_type = "application/json", description = "A problem or sweep document"),
    responses(
        (status = 202, description = "Queued", body = JobView, headers(("Location" = String, description = "The job's URL"))),
        (status = 200, description = "Already submitted with this Idempotency-Key", body = JobView),
        (status = 400, description = "Not JSON", body = Problem, content_type = "application/problem+json"),
        (status = 401, description = "No valid token", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "Idempotency-Key reused with another body", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "Body too large", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "Not JSON content", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid document or over a limit", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "The tenant's queue is full", body = Problem, content_type = "application/problem+json", headers(("Retry-After" = u64, description = "Seconds to wait"))),
    ),
    security((), ("bearer" = []))
)]
async fn submit_job(
    State(state): State<AppState>,
    tenant: Tenant,
    QueryParams(query): QueryParams<SubmitQuery>,
    headers: HeaderMap,
    JsonDocument(document): JsonDocument,
) -> Result<Response, ApiError> {
    let label = params::label(query.label)?;
    let idempotency = match headers.get("idempotency-key") {
        None => None,
        Some(key) => {
            let key = idempotency_key(key.as_bytes())?;
            let hash = Sha256::digest(document.to_string().as_bytes());
            Some((key.to_string(), format!("{hash:x}")))
        }
    };
    let limits = &state.limits.jobs;
    let submission = submit::job_document(&state.store, &tenant.0, &document, limits).await?;
    fits_storage(&submission, state.limits.storage_per_job)?;
    let projected = submission.projected_bytes;
    let quota = state.limits.storage_per_tenant;
    let new_job = submission.into_new_job(document, label, idempotency, limits, quota);
    match state.store.tenant(&tenant.0).create_job(new_job).await? {
        Created::New(job) => {
            state.wake_workers.notify_waiters();
            metrics::counter!("beamopt_jobs_submitted_total").increment(1);
            Ok(created(job, StatusCode::ACCEPTED))
        }
        Created::Existing(job) => Ok(created(job, StatusCode::OK)),
        Created::KeyReused => {
            Err(ApiError::Conflict("this Idempotency-Key was used for another body".into()))
        }
        Created::QueueFull => Err(queue_full(limits)),
        Created::OverQuota { stored } => Err(over_quota(stored, projected, quota)),
    }
}

/// A tenant's jobs together may store at most its quota, counted by their projections (what
/// each may store at most) until they are deleted. Waiting does not free space, deleting jobs
/// does: a 422, not a 429.
pub(super) fn over_quota(stored: u64, projected: u64, quota: u64) -> ApiError {
    let mb = |bytes: u64| bytes.div_ceil(1 << 20);
    ApiError::invalid(
        "(storage)",
        format!(
            "this job may store up to {} MB and this tenant's jobs up to {} MB already, over \
             the tenant's storage quota of {} MB (--max-tenant-storage-mb); delete finished \
             jobs, or ask for fewer generations or a smaller population",
            mb(projected),
            mb(stored),
            quota >> 20
        ),
    )
}

/// A job is admitted only if the storage it projects fits the service's bound: one job must
/// not be able to fill the disk.
pub(super) fn fits_storage(submission: &submit::Submission, limit: u64) -> Result<(), ApiError> {
    if submission.projected_bytes <= limit {
        return Ok(());
    }
    Err(ApiError::invalid(
        "(storage)",
        format!(
            "this job would store up to {} MB (fronts of every generation, at most population \
             × numbers per design × 16 bytes each), at most {} MB per job on this service \
             (--max-job-storage-mb); ask for fewer generations or a smaller population",
            submission.projected_bytes.div_ceil(1 << 20),
            limit / (1 << 20)
        ),
    ))
}

/// The longest `Idempotency-Key`.
const IDEMPOTENCY_KEY_BYTES: usize = 255;

/// An `Idempotency-Key`: 1 to 255 visible ASCII characters (`!` to `~`), else a 400 naming it.
fn idempotency_key(key: &[u8]) -> Result<&str, ApiError> {
    let visible = |b: &u8| (b'!'..=b'~').contains(b);
    if key.is_empty() || key.len() > IDEMPOTENCY_KEY_BYTES || !key.iter().all(visible) {
        return Err(ApiError::bad_parameter(
            "Idempotency-Key",
            format!(
                "1 to {IDEMPOTENCY_KEY_BYTES} visible ASCII characters, `!` to `~` (got {} bytes{})",
                key.len(),
                if key.iter().all(visible) { "" } else { " with others among them" }
            ),
        ));
    }
    Ok(std::str::from_utf8(key).expect("visible ASCII is UTF-8"))
}

/// How long a client over its queue limit waits before trying again: jobs leave the queue as
/// workers claim them, so soon, but not at once.
const QUEUE_RETRY_SECONDS: u64 = 10;

/// The answer to a submission over the tenant's queue limit: 429 with `Retry-After`.
pub(super) fn queue_full(limits: &JobLimits) -> ApiError {
    ApiError::TooMany {
        detail: format!(
            "queued jobs per tenant: at most {}; try again when some have started",
            limits.queued_per_tenant
        ),
        retry_after: QUEUE_RETRY_SECONDS,
    }
}

#[derive(Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub(super) struct ListQuery {
    /// Only jobs with this status.
    status: Option<JobStatus>,
    /// Jobs per page, 1 to 100 (default 20).
    #[param(minimum = 1, maximum = 100)]
    limit: Option<i64>,
    /// `next_cursor` of the previous page (opaque).
    cursor: Option<String>,
}

#[derive(Serialize, ToSchema)]
pub(super) struct JobList {
    jobs: Vec<JobView>,
    /// Pass as `cursor` for the next page; null on the last page.
    next_cursor: Option<String>,
}

/// The caller's jobs, newest first.
#[utoipa::path(get, path = "/v1/jobs", tag = "jobs", params(ListQuery),
    responses(
        (status = 200, body = JobList),
        (status = 400, description = "Malformed query", body = Problem, content_type = "application/problem+json"),
        (status = 401, body = Problem, content_type = "application/problem+json"),
    ),
    security((), ("bearer" = []))
)]
async fn list_jobs(
    State(state): State<AppState>,
    tenant: Tenant,
    QueryParams(query): QueryParams<ListQuery>,
) -> Result<Json<JobList>, ApiError> {
    let limit = query.limit.unwrap_or(20);
    if !(1..=100).contains(&limit) {
        return Err(ApiError::bad_parameter("limit", format!("must be 1 to 100 (got {limit})")));
    }
    let key = state.cursor_key();
    let before = match &query.cursor {
        None => None,
        Some(c) => Some(key.decode(&tenant.0, c).ok_or_else(|| {
            ApiError::bad_parameter("cursor", "not a cursor this service gave you")
        })?),
    };
    let job_query = JobQuery { status: query.status, limit: limit as usize, before };
    let (jobs, next) = state.store.tenant(&tenant.0).list_jobs(&job_query).await?;
    let jobs = jobs.into_iter().map(JobView::from).collect();
    Ok(Json(JobList { jobs, next_cursor: next.map(|n| key.encode(&tenant.0, n)) }))
}

/// A job: status, progress, attempts, times.
#[utoipa::path(get, path = "/v1/jobs/{id}", tag = "jobs", params(("id" = Uuid, Path)),
    responses(
        (status = 200, body = JobView),
        (status = 400, description = "Malformed id", body = Problem, content_type = "application/problem+json"),
        (status = 401, body = Problem, content_type = "application/problem+json"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
    ),
    security((), ("bearer" = []))
)]
async fn get_job(
    State(state): State<AppState>,
    tenant: Tenant,
    JobId(id): JobId,
) -> Result<Json<JobView>, ApiError> {
    Ok(Json(find_job(&state, &tenant, id).await?.into()))
}

/// Delete a finished or cancelled job and everything stored for it.
#[utoipa::path(delete, path = "/v1/jobs/{id}", tag = "jobs", params(("id" = Uuid, Path)),
    responses(
        (status = 204, description = "Deleted"),
        (status = 400, body = Problem, content_type = "application/problem+json"),
        (status = 401, body = Problem, content_type = "application/problem+json"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "Still queued or running", body = Problem, content_type = "application/problem+json"),
    ),
    security((), ("bearer" = []))
)]
async fn delete_job(
    State(state): State<AppState>,
    tenant: Tenant,
    JobId(id): JobId,
) -> Result<StatusCode, ApiError> {
    match state.store.tenant(&tenant.0).delete_job(id).await? {
        Change::Done(_) => {
            state.designs.forget(id);
            Ok(StatusCode::NO_CONTENT)
        }
        Change::NotFound => Err(no_job(id)),
        Change::Conflict(status) => Err(ApiError::Conflict(format!(
            "job {id} is {}: cancel it first, or wait until it has finished",
            status.as_str()
        ))),
    }
}

/// Stop a queued or running job (a running one at its next generation).
#[utoipa::path(post, path = "/v1/jobs/{id}/cancel", tag = "jobs", params(("id" = Uuid, Path)),
    responses(
        (status = 202, description = "Cancelled, or cancelling at the next generation", body = JobView),
        (status = 400, body = Problem, content_type = "application/problem+json"),
        (status = 401, body = Problem, content_type = "application/problem+json"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "Already finished", body = Problem, content_type = "application/problem+json"),
    ),
    security((), ("bearer" = []))
)]
async fn cancel_job(
    State(state): State<AppState>,
    tenant: Tenant,
    JobId(id): JobId,
) -> Result<Response, ApiError> {
    match state.store.tenant(&tenant.0).request_cancel(id).await? {
        Change::Done(job) => Ok((StatusCode::ACCEPTED, Json(JobView::from(job))).into_response()),
        Change::NotFound => Err(no_job(id)),
        Change::Conflict(status) => Err(ApiError::Conflict(format!(
            "job {id} has already {}",
            match status {
                JobStatus::Succeeded => "succeeded",
                JobStatus::Failed => "failed",
                _ => "been cancelled",
            }
        ))),
    }
}

/// The document as submitted.
#[utoipa::path(get, path = "/v1/jobs/{id}/document", tag = "jobs", params(("id" = Uuid, Path)),
    responses(
        (status = 200, body = Object),
        (status = 400, body = Problem, content_type = "application/problem+json"),
        (status = 401, body = Problem, content_type = "application/problem+json"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
    ),
    security((), ("bearer" = []))
)]
async fn get_document(
    State(state): State<AppState>,
    tenant: Tenant,
    JobId(id): JobId,
) -> Result<Json<Value>, ApiError> {
    let document = state.store.tenant(&tenant.0).document(id).await?;
    document.map(Json).ok_or_else(|| no_job(id))
}

/// Hypervolume history: one entry per stored generation.
#[utoipa::path(get, path = "/v1/jobs/{id}/generations", tag = "jobs", params(("id" = Uuid, Path)),
    responses(
        (status = 200, description = "One entry per stored generation; as CSV with `Accept: text/csv` (see `generations.csv`)", content(
            (Vec<GenerationView> = "application/json"),
            (String = "text/csv"),
        )),
        (status = 400, body = Problem, content_type = "application/problem+json"),
        (status = 401, body = Problem, content_type = "application/problem+json"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
    ),
    security((), ("bearer" = []))
)]
async fn get_generations(
    State(state): State<AppState>,
    tenant: Tenant,
    JobId(id): JobId,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    if super::exports::wants_csv(&headers) {
        return super::exports::generations_csv(&state, &tenant, id).await;
    }
    super::generation_histories::generations_body(&state, &tenant, id).await
}

/// The final result: as `beamopt optimize --json` (without the checkpoint), `beamopt sweep
/// --json`, or `beamopt study accuracy --json`.
#[utoipa::path(get, path = "/v1/jobs/{id}/result", tag = "jobs", params(("id" = Uuid, Path)),
    responses(
        (status = 200, body = Object),
        (status = 400, body = Problem, content_type = "application/problem+json"),
        (status = 401, body = Problem, content_type = "application/problem+json"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "Not finished, or finished without a result", body = Problem, content_type = "application/problem+json"),
    ),
    security((), ("bearer" = []))
)]
async fn get_result(
    State(state): State<AppState>,
    tenant: Tenant,
    JobId(id): JobId,
) -> Result<Json<Value>, ApiError> {
    let (_, result) = stored_result(&state, &tenant, id).await?;
    Ok(Json(result))
}

/// A finished job and its final result; a conflict before it finished or if it left none.
pub(super) async fn stored_result(
    state: &AppState,
    tenant: &Tenant,
    id: Uuid,
) -> Result<(Job, Value), ApiError> {
    let job = find_job(state, tenant, id).await?;
    if !job.status.is_finished() {
        return Err(ApiError::Conflict(format!(
            "job {id} is {}: no result yet",
            job.status.as_str()
        )));
    }
    match state.store.tenant(&tenant.0).result(id).await? {
        Some(result) => Ok((job, result)),
        None => Err(ApiError::Conflict(format!(
            "job {id} {} without a result{}",
            job.status.as_str(),
            job.error.map(|e| format!(": {e}")).unwrap_or_default()
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::idempotency_key;
    use crate::http::error::ApiError;

    #[test]
    fn idempotency_keys_are_visible_ascii_and_named_when_not() {
        assert_eq!(idempotency_key(b"k1-!~").unwrap(), "k1-!~");
        assert!(idempotency_key(&[b'a'; 255]).is_ok());
        for bad in [&b""[..], &[b'a'; 256], b"a\tb", b"a b", b"caf\xc3\xa9"] {
            match idempotency_key(bad) {
                Err(ApiError::BadParameter(e)) => assert_eq!(e.field, "Idempotency-Key"),
                other => panic!("{bad:?}: {other:?}"),
            }
        }
    }
}
