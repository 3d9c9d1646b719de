//! Path and query parameters parsed with errors that name the parameter (`errors[]` of the
//! problem), as the body's fields are named, rather than axum's plain-text rejections.

use axum::extract::path::ErrorKind;
use axum::extract::rejection::PathRejection;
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
    let Path(raw) = Path::<Vec<(String, String)>>::from_request_parts(parts, state).await.map_err(
        |rejection| {
            // A segment that is not UTF-8 once decoded (`/v1/jobs/%ff`) is named; other
            // rejections are about the whole path.
            let field = match &rejection {
                PathRejection::FailedToDeserializePathParams(error) => match error.kind() {
                    ErrorKind::InvalidUtf8InPathParam { key } => key.clone(),
                    _ => "(path)".into(),
                },
                _ => "(path)".into(),
            };
            ApiError::bad_parameter(field, "must be UTF-8 text once percent-decoded")
        },
    )?;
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
        refuse_invalid_utf8(query)?;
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

/// Query values are text: one that is not UTF-8 once percent-decoded is a 400 naming its
/// parameter, where `form_urlencoded` would replace the bytes and store a value never sent.
fn refuse_invalid_utf8(query: &str) -> Result<(), ApiError> {
    for pair in query.split('&') {
        let (name, value) = pair.split_once('=').unwrap_or((pair, ""));
        for part in [name, value] {
            if std::str::from_utf8(&percent_decoded(part)).is_err() {
                let name = String::from_utf8_lossy(&percent_decoded(name)).into_owned();
                return Err(ApiError::bad_parameter(
                    name,
                    "must be UTF-8 text once percent-decoded",
                ));
            }
        }
    }
    Ok(())
}

fn percent_decoded(text: &str) -> Vec<u8> {
    let bytes = text.as_bytes();
    let mut decoded = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = |b: u8| (b as char).to_digit(16);
        match bytes[i] {
            b'%' if i + 2 < bytes.len() => match (hex(bytes[i + 1]), hex(bytes[i + 2])) {
                (Some(high), Some(low)) => {
                    decoded.push((high * 16 + low) as u8);
                    i += 3;
                    continue;
                }
                _ => decoded.push(b'%'),
            },
            b'+' => decoded.push(b' '),
            b => decoded.push(b),
        }
        i += 1;
    }
    decoded
}

/// The longest label, in characters.
pub const LABEL_CHARACTERS: usize = 200;

/// `?label=` of every submission, one rule: empty is none; at most
/// [`LABEL_CHARACTERS`] characters; no control characters (a label is shown in lists and
/// logs). Anything else is a 400 naming `label`, never a label cut or changed silently.
pub fn label(raw: Option<String>) -> Result<Option<String>, ApiError> {
    let Some(label) = raw.filter(|l| !l.is_empty()) else {
        return Ok(None);
    };
    let characters = label.chars().count();
    if characters > LABEL_CHARACTERS {
        return Err(ApiError::bad_parameter(
            "label",
            format!("at most {LABEL_CHARACTERS} characters (got {characters})"),
        ));
    }
    if let Some(c) = label.chars().find(|c| c.is_control()) {
        return Err(ApiError::bad_parameter(
            "label",
            format!("must not contain control characters (got U+{:04X})", c as u32),
        ));
    }
    Ok(Some(label))
}

/// A generation number, as `?generation=` and `Last-Event-ID` give it: the store counts
/// generations in a signed 64-bit integer, so a larger number is malformed, not a wrapped one.
pub fn generation_number(name: &str, text: &str) -> Result<u64, ApiError> {
    text.trim().parse::<u64>().ok().filter(|&n| n <= i64::MAX as u64).ok_or_else(|| {
        ApiError::bad_parameter(
            name,
            format!("must be a generation number, 0 to {} (got `{text}`)", i64::MAX),
        )
    })
}

/// Deserialises an optional stored generation for query structs
/// (`#[serde(default, deserialize_with = "params::optional_generation")]`): 1 to the store's
/// bound, as the OpenAPI document says. Generations are counted from 1, so 0 is malformed (a 400
/// naming `generation`), not a generation that is missing (404).
pub fn optional_generation<'de, D: serde::Deserializer<'de>>(
    deserializer: D,
) -> Result<Option<u64>, D::Error> {
    let n = <Option<u64> as serde::Deserialize>::deserialize(deserializer)?;
    match n {
        Some(n) if n == 0 || n > i64::MAX as u64 => Err(serde::de::Error::custom(format!(
            "must be a stored generation's number, 1 to {} (got {n})",
            i64::MAX
        ))),
        n => Ok(n),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field_of(error: ApiError) -> String {
        match error {
            ApiError::BadParameter(e) => e.field,
            other => panic!("not a named parameter: {other:?}"),
        }
    }

    #[test]
    fn labels_follow_one_rule() {
        assert_eq!(label(None).unwrap(), None);
        assert_eq!(label(Some(String::new())).unwrap(), None);
        assert_eq!(label(Some("run 1 · ünï".into())).unwrap().as_deref(), Some("run 1 · ünï"));
        assert_eq!(label(Some("é".repeat(200))).unwrap().map(|l| l.chars().count()), Some(200));
        assert_eq!(field_of(label(Some("x".repeat(201))).unwrap_err()), "label");
        assert_eq!(field_of(label(Some("a\0b".into())).unwrap_err()), "label");
        assert_eq!(field_of(label(Some("a\tb".into())).unwrap_err()), "label");
    }

    #[test]
    fn query_values_must_be_utf8() {
        assert!(refuse_invalid_utf8("label=ok%20%C3%A9&quick=true").is_ok());
        assert!(refuse_invalid_utf8("").is_ok());
        assert!(refuse_invalid_utf8("a=%").is_ok(), "a lone % is kept as it is");
        assert_eq!(field_of(refuse_invalid_utf8("quick=1&label=%FF").unwrap_err()), "label");
        assert_eq!(field_of(refuse_invalid_utf8("label=%C3").unwrap_err()), "label");
    }

    #[test]
    fn generation_numbers_stop_at_the_stores_range() {
        assert_eq!(generation_number("g", " 7 ").unwrap(), 7);
        assert_eq!(generation_number("g", &i64::MAX.to_string()).unwrap(), i64::MAX as u64);
        assert_eq!(
            field_of(generation_number("Last-Event-ID", "18446744073709551615").unwrap_err()),
            "Last-Event-ID"
        );
        assert!(generation_number("g", "-1").is_err());
        assert!(generation_number("g", "x").is_err());
    }

    #[test]
    fn stored_generations_start_at_one() {
        #[derive(serde::Deserialize)]
        struct Query {
            #[serde(default, deserialize_with = "optional_generation")]
            generation: Option<u64>,
        }
        let parse = |q: &str| serde_urlencoded::from_str::<Query>(q).map(|q| q.generation);
        assert_eq!(parse("").unwrap(), None);
        assert_eq!(parse("generation=1").unwrap(), Some(1));
        assert!(parse("generation=0").unwrap_err().to_string().contains("1 to"));
        assert!(parse(&format!("generation={}", i64::MAX as u64 + 1)).is_err());
    }
}
