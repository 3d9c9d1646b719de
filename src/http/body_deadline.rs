//! The body-read time limit: a request's body is read in full here, within
//! [`ServiceLimits::body_read`](super::ServiceLimits) of its head, before any handler sees it.
//! A client that sends half a body and waits is answered 408 at once instead of holding a
//! handler (and its connection) until the route's own time limit.

use std::time::Duration;

use axum::body::Body;
use axum::extract::{Request, State};
use axum::http::StatusCode;
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

/// Reads the body within `limit` and hands the request on with the bytes. The body was already
/// wrapped by the size limit, whose error becomes 413 as before.
pub async fn read_within(State(limit): State<Duration>, request: Request, next: Next) -> Response {
    let (parts, body) = request.into_parts();
    let bytes = match tokio::time::timeout(limit, axum::body::to_bytes(body, usize::MAX)).await {
        Ok(Ok(bytes)) => bytes,
        Ok(Err(error)) => {
            let too_large =
                std::iter::successors(Some(&error as &(dyn std::error::Error + 'static)), |e| {
                    e.source()
                })
                .any(|e| e.is::<http_body_util::LengthLimitError>());
            return if too_large {
                (
                    StatusCode::PAYLOAD_TOO_LARGE,
                    format!("the request body is larger than the limit: {error}"),
                )
                    .into_response()
            } else {
                (StatusCode::BAD_REQUEST, format!("the request body could not be read: {error}"))
                    .into_response()
            };
        }
        Err(_) => {
            return (
                StatusCode::REQUEST_TIMEOUT,
                format!(
                    "the request body did not arrive within {} s of the request's head",
                    limit.as_secs_f64()
                ),
            )
                .into_response()
        }
    };
    next.run(Request::from_parts(parts, Body::from(bytes))).await
}
