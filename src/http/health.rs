//! Liveness, readiness and Prometheus metrics; and the middleware that counts requests and
//! times them by route.

use std::time::Instant;

use axum::extract::{MatchedPath, Request, State};
use axum::http::{header, Method, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde_json::{json, Value};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::error::{ApiError, Problem};
use super::AppState;

pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(healthz))
        .routes(routes!(readyz))
        .routes(routes!(metrics_text))
}

/// The process is up.
#[utoipa::path(get, path = "/healthz", tag = "operations", responses((status = 200, body = Object)))]
async fn healthz() -> Json<Value> {
    Json(json!({"status": "ok"}))
}

/// The database is reachable and its migrations are applied.
#[utoipa::path(get, path = "/readyz", tag = "operations",
    responses(
        (status = 200, body = Object),
        (status = 503, body = Problem, content_type = "application/problem+json"),
    )
)]
async fn readyz(State(state): State<AppState>) -> Result<Json<Value>, ApiError> {
    state.store.ready().await.map_err(|e| ApiError::Unavailable(e.to_string()))?;
    Ok(Json(json!({"status": "ready"})))
}

/// Prometheus text: jobs by status, queue depth, evaluations, requests by route and latency.
#[utoipa::path(get, path = "/metrics", tag = "operations",
    responses(
        (status = 200, content_type = "text/plain", body = String),
        (status = 503, body = Problem, content_type = "application/problem+json"),
    )
)]
async fn metrics_text(State(state): State<AppState>) -> Result<Response, ApiError> {
    let counts = state.store.counts().await?;
    for status in crate::store::JobStatus::ALL {
        let n = counts.by_status.iter().find(|(s, _)| *s == status).map_or(0, |(_, n)| *n);
        metrics::gauge!("beamopt_jobs", "status" => status.as_str()).set(n as f64);
    }
    let queued = counts
        .by_status
        .iter()
        .find(|(s, _)| *s == crate::store::JobStatus::Queued)
        .map_or(0, |(_, n)| *n);
    metrics::gauge!("beamopt_queue_depth").set(queued as f64);
    metrics::gauge!("beamopt_worker_leases").set(counts.active_leases as f64);
    let text = state.metrics.as_ref().map(|h| h.render()).unwrap_or_default();
    Ok(([(header::CONTENT_TYPE, "text/plain; version=0.0.4")], text).into_response())
}

/// The metric label of a method: the standard ones by name, every other one as `other`, so
/// that junk methods cannot grow the label set (and `/metrics`) without end.
fn method_label(method: &Method) -> &'static str {
    const KNOWN: [Method; 9] = [
        Method::GET,
        Method::POST,
        Method::PUT,
        Method::DELETE,
        Method::PATCH,
        Method::HEAD,
        Method::OPTIONS,
        Method::TRACE,
        Method::CONNECT,
    ];
    KNOWN.iter().find(|known| *known == method).map_or("other", Method::as_str)
}

/// Counts and times every request by its route pattern (not its path: ids would explode the
/// label set) and method (see [`method_label`]).
pub async fn track_requests(
    State(_state): State<AppState>,
    request: Request,
    next: Next,
) -> Response {
    let started = Instant::now();
    let route = request
        .extensions()
        .get::<MatchedPath>()
        .map(|p| p.as_str().to_string())
        .unwrap_or_else(|| "unmatched".into());
    let method = method_label(request.method());
    let response = next.run(request).await;
    let status = response.status();
    let class = match status.as_u16() {
        s if s < 400 => "ok",
        s if s < 500 => "client_error",
        _ => "server_error",
    };
    metrics::counter!("beamopt_http_requests_total", "route" => route.clone(), "method" => method, "class" => class)
        .increment(1);
    metrics::histogram!("beamopt_http_request_duration_seconds", "route" => route, "method" => method)
        .record(started.elapsed().as_secs_f64());
    if status == StatusCode::INTERNAL_SERVER_ERROR {
        metrics::counter!("beamopt_http_internal_errors_total").increment(1);
    }
    response
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_standard_methods_are_labels() {
        assert_eq!(method_label(&Method::GET), "GET");
        assert_eq!(method_label(&Method::DELETE), "DELETE");
        let junk = Method::from_bytes(b"XJUNK42").unwrap();
        assert_eq!(method_label(&junk), "other");
    }
}
