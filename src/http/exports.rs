//! CSV exports of what a job stored: its hypervolume history (`generations.csv`, or
//! `Accept: text/csv` on `generations`) and its result's designs (`result.csv`: a sweep's
//! designs, or an optimisation's final front). Fronts of a generation are in `fronts`.

use axum::extract::State;
use axum::http::{header, HeaderMap};
use axum::response::{IntoResponse, Response};
use serde_json::Value;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;
use uuid::Uuid;

use super::auth::Tenant;
use super::error::{ApiError, Problem};
use super::jobs::{no_job, stored_result, GenerationView};
use super::params::JobId;
use super::AppState;
use crate::design::csv;
use crate::store::JobKind;

pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new().routes(routes!(get_generations_csv)).routes(routes!(get_result_csv))
}

/// Whether the client prefers CSV: `Accept` names `text/csv` before any JSON type.
pub(super) fn wants_csv(headers: &HeaderMap) -> bool {
    let accept = headers.get_all(header::ACCEPT).iter().filter_map(|v| v.to_str().ok());
    let mut types = accept.flat_map(|v| v.split(',')).map(|t| {
        let t = t.split(';').next().unwrap_or_default().trim();
        t.to_ascii_lowercase()
    });
    types
        .find(|t| t == "text/csv" || t == "application/json" || t == "application/*")
        .is_some_and(|t| t == "text/csv")
}

pub(super) fn csv_response(body: String) -> Response {
    ([(header::CONTENT_TYPE, csv::MEDIA_TYPE)], body).into_response()
}

/// The hypervolume history as CSV: `generation`, `evaluations`, `hypervolume`, `front_size`,
/// `elapsed_seconds`.
pub(super) async fn generations_csv(
    state: &AppState,
    tenant: &Tenant,
    id: Uuid,
) -> Result<Response, ApiError> {
    let generations =
        state.store.tenant(&tenant.0).generations(id).await?.ok_or_else(|| no_job(id))?;
    let rows: Vec<Value> = generations
        .into_iter()
        .map(|summary| serde_json::to_value(GenerationView::from(summary)))
        .collect::<Result<_, _>>()
        .map_err(|e| ApiError::Internal(e.to_string()))?;
    Ok(csv_response(csv::hypervolume_history(&rows)))
}

/// The hypervolume history as CSV, one row per stored generation.
#[utoipa::path(get, path = "/v1/jobs/{id}/generations.csv", tag = "jobs", params(("id" = Uuid, Path)),
    responses(
        (status = 200, content_type = "text/csv", body = String),
        (status = 400, body = Problem, content_type = "application/problem+json"),
        (status = 401, body = Problem, content_type = "application/problem+json"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
    ),
    security((), ("bearer" = []))
)]
async fn get_generations_csv(
    State(state): State<AppState>,
    tenant: Tenant,
    JobId(id): JobId,
) -> Result<Response, ApiError> {
    generations_csv(&state, &tenant, id).await
}

/// The final result's designs as CSV: a sweep's designs (label, axis values, objectives,
/// non-dominated, tip, failure), or an optimisation's final front (`k` its index in the
/// result's `front`).
#[utoipa::path(get, path = "/v1/jobs/{id}/result.csv", tag = "jobs", params(("id" = Uuid, Path)),
    responses(
        (status = 200, content_type = "text/csv", body = String),
        (status = 400, body = Problem, content_type = "application/problem+json"),
        (status = 401, body = Problem, content_type = "application/problem+json"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "Not finished, finished without a result, or an accuracy study", body = Problem, content_type = "application/problem+json"),
    ),
    security((), ("bearer" = []))
)]
async fn get_result_csv(
    State(state): State<AppState>,
    tenant: Tenant,
    JobId(id): JobId,
) -> Result<Response, ApiError> {
    let (job, result) = stored_result(&state, &tenant, id).await?;
    let body = match job.kind {
        JobKind::Sweep => csv::sweep(&result),
        JobKind::Optimization => {
            let kinds: Vec<String> = serde_json::from_value(result["objectives"].clone())
                .map_err(|e| ApiError::Internal(format!("job {id}: stored result: {e}")))?;
            let designs: Vec<Value> = result["front"]
                .as_array()
                .into_iter()
                .flatten()
                .enumerate()
                .map(|(k, design)| {
                    let mut design = design.clone();
                    design["k"] = k.into();
                    design
                })
                .collect();
            csv::front(&kinds, &designs)
        }
        other => {
            return Err(ApiError::Conflict(format!(
                "job {id} is a {}: only sweeps and optimisations have designs to export",
                other.as_str()
            )))
        }
    };
    Ok(csv_response(body))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_is_sent_when_asked_for_before_json() {
        let accept = |value: &str| {
            let mut headers = HeaderMap::new();
            headers.insert(header::ACCEPT, value.parse().unwrap());
            wants_csv(&headers)
        };
        assert!(accept("text/csv"));
        assert!(accept("Text/CSV; charset=utf-8, application/json;q=0.5"));
        assert!(!accept("application/json, text/csv"));
        assert!(!accept("*/*"));
        assert!(!wants_csv(&HeaderMap::new()));
    }
}
