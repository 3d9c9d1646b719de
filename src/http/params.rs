//! Path and query parameters parsed with errors that name the parameter (`errors[]` of the
//! problem), as the body's fields are named, rather than axum's plain-text rejections.

use axum::extract::{FromRequestParts, Path};
use axum::http::request::Parts;
use serde::de::DeserializeOwned;
use uuid::Uuid;

use super::error::ApiError;

/// `{id}` of `/v1/jobs/{id}/…`: a job's UUID.
pub struct JobId(pub Uuid);

/// `{id}` and `{k}` of `/v1/jobs/{id}/designs/{k}/…`: a job and the index of a design in its
/// front.
pub struct DesignIndex(pub Uuid, pub usize);

impl<S: Send + Sync> FromRequestParts<S> for JobId {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, Self::Rejection> {
        let raw = raw_parameters(parts, state).await?;
        Ok(Self(job_id(&raw)?))
    }
}

impl<S: Send + Sync> FromRequestParts<S> for DesignIndex {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, Self::Rejection> {
        let raw = raw_parameters(parts, state).await?;
        let k = value_of(&raw, "k")?;
        let k = k.parse().map_err(|_| {
            ApiError::bad_parameter(
                "k",
                format!("must be a design's index in the front (got `{k}`)"),
            )
        })?;
        Ok(Self(job_id(&raw)?, k))
    }
}

async fn raw_parameters<S: Send + Sync>(
    parts: &mut Parts,
    state: &S,
) -> Result<Vec<(String, String)>, ApiError> {
    let Path(raw) = Path::<Vec<(String, String)>>::from_request_parts(parts, state)
        .await
        .map_err(|rejection| ApiError::BadRequest(rejection.body_text()))?;
    Ok(raw)
}

fn value_of<'a>(raw: &'a [(String, String)], name: &str) -> Result<&'a str, ApiError> {
    raw.iter()
        .find(|(key, _)| key == name)
        .map(|(_, value)| value.as_str())
        .ok_or_else(|| ApiError::Internal(format!("route without a `{name}` parameter")))
}

fn job_id(raw: &[(String, String)]) -> Result<Uuid, ApiError> {
    let id = value_of(raw, "id")?;
    Uuid::parse_str(id).map_err(|_| {
        ApiError::bad_parameter("id", format!("must be a job id, a UUID (got `{id}`)"))
    })
}

/// A query string deserialised into `T`, with a malformed parameter named in `errors[]`
/// (`?limit=ten` → `limit`), where axum's `Query` answers in plain text.
pub struct QueryParams<T>(pub T);

impl<T: DeserializeOwned, S: Send + Sync> FromRequestParts<S> for QueryParams<T> {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, _state: &S) -> Result<Self, Self::Rejection> {
        let query = parts.uri.query().unwrap_or_default();
        let deserializer =
            serde_urlencoded::Deserializer::new(form_urlencoded::parse(query.as_bytes()));
        serde_path_to_error::deserialize(deserializer).map(Self).map_err(|error| {
            let field = error.path().to_string();
            // The path is "." when no one parameter is to blame.
            let field = if field == "." { "query".to_string() } else { field };
            ApiError::bad_parameter(field, error.inner().to_string())
        })
    }
}
