//! The JSON body of a request, with the errors of the contract: 415 without a JSON content
//! type, 413 over the size limit, 400 when it is not JSON or repeats a key of an object (the
//! document must be stored as sent, and "the last one wins" would silently drop a value).
//! Documents are then validated by the core (422).

use std::fmt;

use axum::body::Bytes;
use axum::extract::{FromRequest, Request};
use axum::http::header;
use serde::de::{self, DeserializeSeed, MapAccess, SeqAccess, Visitor};
use serde_json::{Map, Value};

use super::error::ApiError;

/// A request body parsed as JSON (any value; the handler validates it as a document).
pub struct JsonDocument(pub Value);

impl<S: Send + Sync> FromRequest<S> for JsonDocument {
    type Rejection = ApiError;

    async fn from_request(request: Request, state: &S) -> Result<Self, Self::Rejection> {
        let content_type = request
            .headers()
            .get(header::CONTENT_TYPE)
            .and_then(|v| v.to_str().ok())
            .unwrap_or("")
            .to_ascii_lowercase();
        let essence = content_type.split(';').next().unwrap_or("").trim().to_string();
        if !(essence == "application/json" || essence.ends_with("+json")) {
            return Err(ApiError::UnsupportedMediaType(format!(
                "the body must be JSON (Content-Type: application/json), got {:?}",
                if essence.is_empty() { "nothing" } else { essence.as_str() }
            )));
        }
        let bytes = Bytes::from_request(request, state).await.map_err(|rejection| {
            if rejection.status() == axum::http::StatusCode::PAYLOAD_TOO_LARGE {
                ApiError::TooLarge(format!(
                    "the request body is larger than the limit: {}",
                    rejection.body_text()
                ))
            } else {
                ApiError::BadRequest(format!(
                    "the request body could not be read: {}",
                    rejection.body_text()
                ))
            }
        })?;
        parse_document(&bytes).map(JsonDocument)
    }
}

/// Parses JSON, refusing an object that repeats a key: a 400 naming the key's path.
pub fn parse_document(bytes: &[u8]) -> Result<Value, ApiError> {
    let mut deserializer = serde_json::Deserializer::from_slice(bytes);
    let mut duplicate = None;
    let parsed = StrictValue { path: String::new(), duplicate: &mut duplicate }
        .deserialize(&mut deserializer)
        .and_then(|value| deserializer.end().map(|()| value));
    match (parsed, duplicate) {
        (_, Some(path)) => Err(ApiError::bad_parameter(
            path,
            "this key is given twice in its object; give each key once",
        )),
        (Ok(value), None) => Ok(value),
        (Err(e), None) => Err(ApiError::BadRequest(format!("the body is not valid JSON: {e}"))),
    }
}

/// A JSON value built as serde_json's own, but noting the first repeated key (its path, as
/// the core names fields: `algorithm.population`, `axes[1].values`).
struct StrictValue<'a> {
    path: String,
    duplicate: &'a mut Option<String>,
}

impl<'de> DeserializeSeed<'de> for StrictValue<'_> {
    type Value = Value;

    fn deserialize<D: de::Deserializer<'de>>(self, deserializer: D) -> Result<Value, D::Error> {
        deserializer.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for StrictValue<'_> {
    type Value = Value;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a JSON value")
    }

    fn visit_bool<E>(self, v: bool) -> Result<Value, E> {
        Ok(Value::Bool(v))
    }
    fn visit_i64<E>(self, v: i64) -> Result<Value, E> {
        Ok(v.into())
    }
    fn visit_u64<E>(self, v: u64) -> Result<Value, E> {
        Ok(v.into())
    }
    fn visit_f64<E>(self, v: f64) -> Result<Value, E> {
        Ok(serde_json::Number::from_f64(v).map_or(Value::Null, Value::Number))
    }
    fn visit_str<E>(self, v: &str) -> Result<Value, E> {
        Ok(Value::String(v.to_string()))
    }
    fn visit_string<E>(self, v: String) -> Result<Value, E> {
        Ok(Value::String(v))
    }
    fn visit_unit<E>(self) -> Result<Value, E> {
        Ok(Value::Null)
    }
    fn visit_none<E>(self) -> Result<Value, E> {
        Ok(Value::Null)
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Value, A::Error> {
        let mut items = Vec::new();
        loop {
            let path = format!("{}[{}]", self.path, items.len());
            match seq.next_element_seed(StrictValue { path, duplicate: self.duplicate })? {
                Some(item) => items.push(item),
                None => return Ok(Value::Array(items)),
            }
        }
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Value, A::Error> {
        let mut object = Map::new();
        while let Some(key) = map.next_key::<String>()? {
            let path =
                if self.path.is_empty() { key.clone() } else { format!("{}.{key}", self.path) };
            if object.contains_key(&key) {
                *self.duplicate = Some(path);
                return Err(de::Error::custom("duplicate key"));
            }
            let value = map.next_value_seed(StrictValue { path, duplicate: self.duplicate })?;
            object.insert(key, value);
        }
        Ok(Value::Object(object))
    }
}

#[cfg(test)]
mod tests {
    use super::parse_document;
    use crate::http::error::ApiError;

    fn duplicate_of(text: &str) -> Option<String> {
        match parse_document(text.as_bytes()) {
            Err(ApiError::BadParameter(error)) => Some(error.field),
            _ => None,
        }
    }

    #[test]
    fn documents_parse_as_serde_json_does() {
        let text = r#"{"a":[1,-2,3.5,1e300,"x",null,true,{"b":{}}],"c":18446744073709551615}"#;
        let strict = parse_document(text.as_bytes()).ok().unwrap();
        let plain: serde_json::Value = serde_json::from_str(text).unwrap();
        assert_eq!(strict, plain);
        assert!(matches!(parse_document(b"{\"a\":1} x"), Err(ApiError::BadRequest(_))));
        assert!(matches!(parse_document(b"{\"a\":"), Err(ApiError::BadRequest(_))));
    }

    #[test]
    fn a_repeated_key_is_named_by_its_path() {
        assert_eq!(duplicate_of(r#"{"a":1,"a":2}"#).as_deref(), Some("a"));
        assert_eq!(
            duplicate_of(r#"{"algorithm":{"population":8,"population":9}}"#).as_deref(),
            Some("algorithm.population")
        );
        assert_eq!(
            duplicate_of(r#"{"axes":[{"v":1},{"v":1,"v":2}]}"#).as_deref(),
            Some("axes[1].v")
        );
        assert_eq!(duplicate_of(r#"{"a":{"b":1},"c":{"b":1}}"#), None);
    }
}
