//! Errors of the design layer: an invalid problem or sweep document (naming the field), a value
//! over one of the [`Limits`](crate::limits::Limits), or an internal failure (a bug, never bad
//! input). `Display` prints `field.path: message`, the text the CLI shows after `error: `.

use crate::model;
use crate::optim;

/// Why a problem, sweep or run could not be prepared.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// The document is invalid at `field` (`variables[1].max`, `base.beam.width`).
    #[error("{field}: {message}")]
    Input { field: String, message: String },
    /// A value at `field` is over one of the limits; `message` names the limit.
    #[error("{field}: {message}")]
    Limit { field: String, message: String },
    /// Something that valid input cannot cause.
    #[error("internal error: {0}")]
    Internal(String),
}

impl Error {
    pub fn input(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self::Input { field: field.into(), message: message.into() }
    }

    pub fn limit(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self::Limit { field: field.into(), message: message.into() }
    }

    /// The field the error is about (`None` for internal errors).
    pub fn field(&self) -> Option<&str> {
        match self {
            Self::Input { field, .. } | Self::Limit { field, .. } => Some(field),
            Self::Internal(_) => None,
        }
    }

    /// The message without the field.
    pub fn message(&self) -> &str {
        match self {
            Self::Input { message, .. } | Self::Limit { message, .. } => message,
            Self::Internal(message) => message,
        }
    }

    /// True for errors of the input (invalid or over a limit): a client's fault, HTTP 422.
    pub fn is_input(&self) -> bool {
        !matches!(self, Self::Internal(_))
    }

    /// True for a value over one of the limits.
    pub fn is_limit(&self) -> bool {
        matches!(self, Self::Limit { .. })
    }

    /// The same error about `prefix` + its field (`base.` + `beam.width`).
    pub fn within(self, prefix: &str) -> Self {
        match self {
            Self::Input { field, message } => {
                Self::Input { field: prefix_field(prefix, &field), message }
            }
            Self::Limit { field, message } => {
                Self::Limit { field: prefix_field(prefix, &field), message }
            }
            internal => internal,
        }
    }
}

fn prefix_field(prefix: &str, field: &str) -> String {
    if field.starts_with('[') {
        format!("{prefix}{field}")
    } else {
        format!("{prefix}.{field}")
    }
}

impl From<model::InputError> for Error {
    fn from(error: model::InputError) -> Self {
        if error.over_limit {
            Self::Limit { field: error.path, message: error.message }
        } else {
            Self::Input { field: error.path, message: error.message }
        }
    }
}

impl From<optim::Error> for Error {
    fn from(error: optim::Error) -> Self {
        match error {
            optim::Error::Invalid { field, message } => Self::Input { field, message },
        }
    }
}

/// For callers that still speak in strings: the same text as `Display`.
impl From<Error> for String {
    fn from(error: Error) -> Self {
        error.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_is_field_colon_message_and_parts_are_separate() {
        let e = Error::input("variables[1].max", "must be > min (got min 0.6, max 0.1)");
        assert_eq!(e.to_string(), "variables[1].max: must be > min (got min 0.6, max 0.1)");
        assert_eq!(e.field(), Some("variables[1].max"));
        assert_eq!(e.message(), "must be > min (got min 0.6, max 0.1)");
        assert!(e.is_input() && !e.is_limit());
        let e = Error::limit("algorithm.population", "at most 10000 (got 20000)");
        assert!(e.is_input() && e.is_limit());
        assert_eq!(e.within("x").field(), Some("x.algorithm.population"));
        let e = Error::Internal("a bug".into());
        assert!(!e.is_input() && e.field().is_none());
        let from_model: Error = model::InputError::limit("output.points", "at most 1").into();
        assert!(from_model.is_limit());
    }
}
