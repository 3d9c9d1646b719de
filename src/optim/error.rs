//! The optimiser's error: an invalid configuration, problem or checkpoint, naming the field
//! (`algorithm.population`, `checkpoint.population[3]`). `Display` prints `field: message`.

/// Why a run could not start.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Error {
    #[error("{field}: {message}")]
    Invalid { field: String, message: String },
}

impl Error {
    pub fn invalid(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self::Invalid { field: field.into(), message: message.into() }
    }

    pub fn field(&self) -> &str {
        match self {
            Self::Invalid { field, .. } => field,
        }
    }

    pub fn message(&self) -> &str {
        match self {
            Self::Invalid { message, .. } => message,
        }
    }
}

/// For callers that still speak in strings: the same text as `Display`.
impl From<Error> for String {
    fn from(error: Error) -> Self {
        error.to_string()
    }
}
