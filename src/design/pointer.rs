//! JSON Pointer bindings into a simulation document: checking that a pointer names a number in the
//! base document, writing numbers through pointers, and translating pointers to the model's field
//! names so that model errors can be traced back to the variable that set them.

use serde_json::Value;

use crate::model::checks::kind_of;

/// Why a number could not be read or written through a pointer. The field that holds the
/// pointer is the caller's to name.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PointerError {
    #[error("{0} is not a JSON pointer (it must start with '/')")]
    NotAPointer(String),
    #[error("{0} is not a finite number")]
    NotFinite(String),
    #[error("{pointer} does not resolve to a number in base (found {found})")]
    NotANumber { pointer: String, found: &'static str },
    #[error("{0} does not resolve to a number in base")]
    Missing(String),
    #[error("{pointer}: cannot write the non-finite value {value}")]
    NonFiniteValue { pointer: String, value: f64 },
    #[error("{0} does not resolve in the document")]
    Unresolved(String),
    #[error("a point has {got} numbers, the variables need {expected}")]
    Width { got: usize, expected: usize },
}

/// Checks that `pointer` resolves to a number in `base`; the error says what was found instead.
pub fn resolve_number(base: &Value, pointer: &str) -> Result<f64, PointerError> {
    if !pointer.is_empty() && !pointer.starts_with('/') {
        return Err(PointerError::NotAPointer(pointer.to_string()));
    }
    match base.pointer(pointer) {
        Some(Value::Number(n)) => {
            n.as_f64().ok_or_else(|| PointerError::NotFinite(pointer.to_string()))
        }
        Some(other) => {
            Err(PointerError::NotANumber { pointer: pointer.to_string(), found: kind_of(other) })
        }
        None => Err(PointerError::Missing(pointer.to_string())),
    }
}

/// Writes `value` at `pointer`, which was checked by [`resolve_number`] on the same base.
pub fn write_number(document: &mut Value, pointer: &str, value: f64) -> Result<(), PointerError> {
    check_writable(pointer, value)?;
    let number = serde_json::Number::from_f64(value).expect("a finite number");
    match document.pointer_mut(pointer) {
        Some(slot) => {
            *slot = Value::Number(number);
            Ok(())
        }
        None => Err(PointerError::Unresolved(pointer.to_string())),
    }
}

/// Refuses a number JSON cannot hold (what [`write_number`] would refuse at `pointer`).
pub fn check_writable(pointer: &str, value: f64) -> Result<(), PointerError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(PointerError::NonFiniteValue { pointer: pointer.to_string(), value })
    }
}

/// The model's dotted field name for a pointer: `/beam/segments/1/length` → `beam.segments[1].length`.
pub fn dotted_path(pointer: &str) -> String {
    let mut out = String::new();
    for token in pointer.split('/').skip(1) {
        let token = token.replace("~1", "/").replace("~0", "~");
        if !token.is_empty() && token.bytes().all(|b| b.is_ascii_digit()) {
            out.push_str(&format!("[{token}]"));
        } else {
            if !out.is_empty() {
                out.push('.');
            }
            out.push_str(&token);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn resolves_numbers_and_names_what_else_it_found() {
        let base = json!({"beam": {"segments": [{"length": 0.01, "layers": []}]}});
        assert_eq!(resolve_number(&base, "/beam/segments/0/length"), Ok(0.01));
        let err = resolve_number(&base, "/beam/segments/0/layers").unwrap_err();
        assert!(err.to_string().contains("found an array"), "{err}");
        let err = resolve_number(&base, "/beam/segments/9/length").unwrap_err();
        assert_eq!(err.to_string(), "/beam/segments/9/length does not resolve to a number in base");
        assert!(resolve_number(&base, "beam")
            .unwrap_err()
            .to_string()
            .contains("must start with '/'"));
    }

    #[test]
    fn writes_through_pointers() {
        let mut doc = json!({"a": [1.0, {"b": 2.0}]});
        write_number(&mut doc, "/a/1/b", 5.5).unwrap();
        assert_eq!(doc, json!({"a": [1.0, {"b": 5.5}]}));
        assert!(write_number(&mut doc, "/a/0", f64::NAN).is_err());
    }

    #[test]
    fn dotted_paths_match_the_model_field_names() {
        assert_eq!(
            dotted_path("/beam/segments/1/layers/2/magnetization/remanence"),
            "beam.segments[1].layers[2].magnetization.remanence"
        );
        assert_eq!(
            dotted_path("/beam/materials/a~1b/youngs_modulus"),
            "beam.materials.a/b.youngs_modulus"
        );
    }
}
