//! Errors as `application/problem+json` (RFC 9457). Handlers return [`ApiError`]; a middleware
//! ([`problem_responses`]) fills in `instance` with the request's path and turns every other
//! error response (axum's own 404/405, the body limit's 413, …) into a problem too, so clients
//! meet one format. Internal errors are logged and hidden.

use axum::body::Body;
use axum::extract::Request;
use axum::http::{header, HeaderValue, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use serde::Serialize;

use crate::jobs::designs::DesignsError;
use crate::jobs::submit::Refusal;
use crate::jobs::ComputeError;
use crate::store::StoreError;

pub const PROBLEM_JSON: &str = "application/problem+json";

/// One invalid field of a document, with the same path as the CLI prints.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct FieldError {
    pub field: String,
    pub message: String,
}

/// The problem document of every error response.
#[derive(Debug, Clone, Serialize, utoipa::ToSchema)]
pub struct Problem {
    /// A URI naming the kind of problem.
    #[serde(rename = "type")]
    pub kind_uri: String,
    pub title: String,
    pub status: u16,
    pub detail: String,
    /// The request path the problem is about.
    pub instance: String,
    /// For invalid documents and malformed parameters: the fields (or parameters) and what is
    /// wrong with each.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub errors: Vec<FieldError>,
    /// For failed simulations: how the solver failed (`time_limit`, `no_convergence`, …).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kind: Option<String>,
}

#[derive(Debug)]
pub enum ApiError {
    /// 400: the body is not JSON, or the request is malformed in a way no one field explains.
    BadRequest(String),
    /// 400: a path, query or header parameter is malformed (named in `errors[]`).
    BadParameter(FieldError),
    /// 401: no valid bearer token.
    Unauthorized,
    NotFound(String),
    /// 409: the job's state does not allow it.
    Conflict(String),
    /// 413
    TooLarge(String),
    /// 415
    UnsupportedMediaType(String),
    /// 422: the document is invalid or over a limit.
    Invalid(Vec<FieldError>),
    /// 422: the simulation ran but found no answer (`kind`: time_limit, no_convergence, …).
    Unsolved {
        kind: String,
        detail: String,
    },
    /// 429: over a rate or concurrency limit; try again after `retry_after` seconds.
    TooMany {
        detail: String,
        retry_after: u64,
    },
    /// 503: the database is unreachable or busy.
    Unavailable(String),
    /// 500: a bug. Logged, never shown.
    Internal(String),
}

impl ApiError {
    pub fn invalid(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self::Invalid(vec![FieldError { field: field.into(), message: message.into() }])
    }

    pub fn bad_parameter(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self::BadParameter(FieldError { field: field.into(), message: message.into() })
    }

    fn parts(self) -> (StatusCode, &'static str, String, Vec<FieldError>, Option<String>) {
        match self {
            Self::BadRequest(d) => (StatusCode::BAD_REQUEST, "bad-request", d, vec![], None),
            Self::BadParameter(error) => {
                let detail = format!("{}: {}", error.field, error.message);
                (StatusCode::BAD_REQUEST, "bad-request", detail, vec![error], None)
            }
            Self::Unauthorized => (
                StatusCode::UNAUTHORIZED,
                "unauthorized",
                "a valid bearer token is required: Authorization: Bearer TOKEN".into(),
                vec![],
                None,
            ),
            Self::NotFound(d) => (StatusCode::NOT_FOUND, "not-found", d, vec![], None),
            Self::Conflict(d) => (StatusCode::CONFLICT, "conflict", d, vec![], None),
            Self::TooLarge(d) => (StatusCode::PAYLOAD_TOO_LARGE, "too-large", d, vec![], None),
            Self::UnsupportedMediaType(d) => {
                (StatusCode::UNSUPPORTED_MEDIA_TYPE, "unsupported-media-type", d, vec![], None)
            }
            Self::Invalid(errors) => {
                let detail = errors
                    .iter()
                    .map(|e| format!("{}: {}", e.field, e.message))
                    .collect::<Vec<_>>()
                    .join("; ");
                (StatusCode::UNPROCESSABLE_ENTITY, "invalid-document", detail, errors, None)
            }
            Self::Unsolved { kind, detail } => {
                (StatusCode::UNPROCESSABLE_ENTITY, "no-solution", detail, vec![], Some(kind))
            }
            Self::TooMany { detail, .. } => {
                (StatusCode::TOO_MANY_REQUESTS, "too-many-requests", detail, vec![], None)
            }
            Self::Unavailable(d) => {
                tracing::error!(detail = %d, "service unavailable");
                (
                    StatusCode::SERVICE_UNAVAILABLE,
                    "unavailable",
                    "the database is unreachable".into(),
                    vec![],
                    None,
                )
            }
            Self::Internal(d) => {
                tracing::error!(detail = %d, "internal error");
                (
                    StatusCode::INTERNAL_SERVER_ERROR,
                    "internal",
                    "an internal error occurred; it has been logged".into(),
                    vec![],
                    None,
                )
            }
        }
    }
}

impl From<StoreError> for ApiError {
    fn from(error: StoreError) -> Self {
        match error {
            StoreError::Unavailable(_) | StoreError::Open { .. } => {
                Self::Unavailable(error.to_string())
            }
            StoreError::Conflict(_) => Self::Conflict(error.to_string()),
            StoreError::Corrupt { .. } | StoreError::Database(_) => {
                Self::Internal(error.to_string())
            }
            StoreError::Fenced => Self::Internal("a client request hit a worker fence".into()),
        }
    }
}

impl From<Refusal> for ApiError {
    fn from(refusal: Refusal) -> Self {
        match refusal {
            Refusal::Invalid { field, message } => Self::invalid(field, message),
            Refusal::Store(error) => error.into(),
            Refusal::Internal(d) => Self::Internal(d),
        }
    }
}

/// A computation that panicked or was dropped: a bug.
impl From<ComputeError> for ApiError {
    fn from(error: ComputeError) -> Self {
        Self::Internal(error.to_string())
    }
}

/// A stored job whose designs no longer validate or simulate: a bug, not the client's fault.
impl From<DesignsError> for ApiError {
    fn from(error: DesignsError) -> Self {
        Self::Internal(error.to_string())
    }
}

/// The problem travels in the response's extensions until [`problem_responses`] writes it
/// with the request's path.
impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let unauthorized = matches!(self, Self::Unauthorized);
        let retry_after = match &self {
            Self::TooMany { retry_after, .. } => Some(*retry_after),
            _ => None,
        };
        let (status, slug, detail, errors, kind) = self.parts();
        let problem = Problem {
            kind_uri: format!("urn:beamopt:problem:{slug}"),
            title: status.canonical_reason().unwrap_or("Error").to_string(),
            status: status.as_u16(),
            detail,
            instance: String::new(),
            errors,
            kind,
        };
        let mut response = status.into_response();
        if unauthorized {
            response
                .headers_mut()
                .insert(header::WWW_AUTHENTICATE, HeaderValue::from_static("Bearer"));
        }
        if let Some(seconds) = retry_after {
            response.headers_mut().insert(header::RETRY_AFTER, HeaderValue::from(seconds));
        }
        response.extensions_mut().insert(problem);
        response
    }
}

/// Writes problems: those of [`ApiError`], and a generic one for any other error response
/// that is not one already.
pub async fn problem_responses(request: Request, next: Next) -> Response {
    let instance = request.uri().path().to_string();
    let mut response = next.run(request).await;
    let problem = match response.extensions_mut().remove::<Problem>() {
        Some(problem) => problem,
        None => {
            let status = response.status();
            let is_problem = response
                .headers()
                .get(header::CONTENT_TYPE)
                .is_some_and(|v| v.as_bytes().starts_with(PROBLEM_JSON.as_bytes()));
            if !(status.is_client_error() || status.is_server_error()) || is_problem {
                return response;
            }
            let (parts, body) = response.into_parts();
            // axum's rejections explain themselves in a short text body ("Invalid URL: …").
            let text = axum::body::to_bytes(body, 8 << 10).await.unwrap_or_default();
            let text = String::from_utf8_lossy(&text).trim().to_string();
            response = Response::from_parts(parts, Body::empty());
            let (slug, fallback) = match status {
                StatusCode::NOT_FOUND => ("not-found", "no such resource"),
                StatusCode::METHOD_NOT_ALLOWED => {
                    ("method-not-allowed", "this method is not allowed on this resource")
                }
                StatusCode::PAYLOAD_TOO_LARGE => {
                    ("too-large", "the request body is larger than the limit")
                }
                StatusCode::BAD_REQUEST => ("bad-request", "malformed request"),
                _ => ("error", status.canonical_reason().unwrap_or("error")),
            };
            Problem {
                kind_uri: format!("urn:beamopt:problem:{slug}"),
                title: status.canonical_reason().unwrap_or("Error").to_string(),
                status: status.as_u16(),
                detail: if text.is_empty() { fallback.to_string() } else { text },
                instance: String::new(),
                errors: vec![],
                kind: None,
            }
        }
    };
    let problem = Problem { instance, ..problem };
    let body = serde_json::to_vec(&problem).unwrap_or_default();
    let (mut parts, _) = response.into_parts();
    parts.headers.insert(header::CONTENT_TYPE, HeaderValue::from_static(PROBLEM_JSON));
    parts.headers.remove(header::CONTENT_LENGTH);
    Response::from_parts(parts, Body::from(body))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn status(error: StoreError) -> StatusCode {
        ApiError::from(error).parts().0
    }

    #[test]
    fn store_errors_say_unavailable_conflict_or_internal() {
        assert_eq!(status(StoreError::Unavailable(sqlx::Error::PoolTimedOut)), 503);
        assert_eq!(status(StoreError::Conflict(sqlx::Error::RowNotFound)), 409);
        assert_eq!(status(StoreError::corrupt("front", "truncated header")), 500);
        assert_eq!(status(StoreError::Database(sqlx::Error::Protocol("odd".into()))), 500);
        assert_eq!(status(StoreError::Fenced), 500);
        let refused = ApiError::from(Refusal::Store(StoreError::corrupt("progress", "not JSON")));
        assert_eq!(refused.parts().0, 500);
    }
}
