//! Value checks shared by the document's sections and the objectives, and the formatting of
//! numbers in their messages. A check takes the field's name as anything `Display`, so that a
//! caller can pass `format_args!(…)` and pay for the formatting only when the check fails
//! (validation runs once per evaluation of an optimisation).

use std::fmt::Display;

use crate::limits::Limits;
use crate::model::error::InputError;

/// Turns a serde error at `path` into an `InputError` naming the field: a missing field is named
/// by its own path, the root by `(document)`.
pub(crate) fn parse_error(path: &str, message: String) -> InputError {
    let path = if path == "." { String::new() } else { path.to_owned() };
    if let Some(field) = message.strip_prefix("missing field `").and_then(|m| m.strip_suffix('`')) {
        let full = if path.is_empty() { field.to_owned() } else { format!("{path}.{field}") };
        return InputError::new(full, "missing required field");
    }
    let path = if path.is_empty() { "(document)".to_owned() } else { path };
    InputError::new(path, message)
}

pub(crate) fn check_finite(path: impl Display + Copy, value: f64) -> Result<f64, InputError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(InputError::new(path.to_string(), format!("must be a finite number (got {value})")))
    }
}

pub(crate) fn check_positive(path: impl Display + Copy, value: f64) -> Result<f64, InputError> {
    check_finite(path, value)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(InputError::new(path.to_string(), format!("must be > 0 (got {})", fmt_number(value))))
    }
}

pub(crate) fn check_non_negative(path: impl Display + Copy, value: f64) -> Result<f64, InputError> {
    check_finite(path, value)?;
    if value >= 0.0 {
        Ok(value)
    } else {
        Err(InputError::new(path.to_string(), format!("must be ≥ 0 (got {})", fmt_number(value))))
    }
}

pub(crate) fn check_at_least_one(
    path: impl Display + Copy,
    value: usize,
) -> Result<usize, InputError> {
    if value >= 1 {
        Ok(value)
    } else {
        Err(InputError::new(path.to_string(), format!("must be ≥ 1 (got {value})")))
    }
}

/// A count or size over its limit: `at most 10000 (got 20000)`, flagged as a limit.
pub(crate) fn check_at_most<T: PartialOrd + Display>(
    path: impl Display + Copy,
    value: T,
    limit: T,
) -> Result<T, InputError> {
    if value <= limit {
        Ok(value)
    } else {
        Err(InputError::limit(path.to_string(), Limits::message(limit, value)))
    }
}

pub(crate) fn check_pair(
    path: impl Display + Copy,
    value: [f64; 2],
) -> Result<[f64; 2], InputError> {
    check_finite(format_args!("{path}[0]"), value[0])?;
    check_finite(format_args!("{path}[1]"), value[1])?;
    Ok(value)
}

/// Formats a number for messages: plain for 1e-4 ≤ |v| < 1e6, else scientific with a two-digit
/// signed exponent (`-3e-05`, `5.67e+07`), always the shortest form that round-trips.
pub(crate) fn fmt_number(value: f64) -> String {
    let magnitude = value.abs();
    if value == 0.0 || !value.is_finite() || (1e-4..1e6).contains(&magnitude) {
        return format!("{value}");
    }
    let scientific = format!("{value:e}");
    match scientific.split_once('e') {
        Some((mantissa, exponent)) => {
            let (sign, digits) = match exponent.strip_prefix('-') {
                Some(d) => ('-', d),
                None => ('+', exponent),
            };
            format!("{mantissa}e{sign}{digits:0>2}")
        }
        None => scientific,
    }
}

/// What a JSON value is, for messages: `/beam/width names a string, not a number`.
pub(crate) fn kind_of(value: &serde_json::Value) -> &'static str {
    use serde_json::Value;
    match value {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_in_messages_look_like_their_source() {
        assert_eq!(fmt_number(-3e-5), "-3e-05");
        assert_eq!(fmt_number(5.67e7), "5.67e+07");
        assert_eq!(fmt_number(0.3), "0.3");
        assert_eq!(fmt_number(7e4), "70000");
        assert_eq!(fmt_number(1.5e-120), "1.5e-120");
        assert_eq!(fmt_number(0.0), "0");
    }
}
