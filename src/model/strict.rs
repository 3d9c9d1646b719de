//! A strict deserializer over `serde_json::Value` for documents: like serde_json's own, except
//! that a struct must be written as a JSON object. serde's derived structs also accept a sequence
//! and read its entries by position, so `"magnetization": [0.3, 0]` would be taken as
//! `{"remanence": 0.3, "angle_deg": 0}` and `[0, 0.3]` silently as another design; here it is an
//! error at that field ("must be an object with named fields, not an array").
//!
//! Everything else behaves as `serde_json::Value` does (numbers, strings, options, unit enums,
//! maps, tuples and lists), so wrapping it in `serde_path_to_error` keeps the field paths.

use serde::de::{self, DeserializeSeed, IntoDeserializer, MapAccess, SeqAccess, Visitor};
use serde::forward_to_deserialize_any;
use serde_json::{Map, Value};

/// The error of a strict deserialisation: serde_json's, so messages read the same.
pub type Error = serde_json::Error;

/// Deserialises `value` into `T` strictly (structs only from objects).
pub fn from_value<T: de::DeserializeOwned>(value: &Value) -> Result<T, Error> {
    T::deserialize(Strict(value))
}

/// A `serde::Deserializer` over a borrowed JSON value that refuses arrays for structs.
#[derive(Clone, Copy)]
pub struct Strict<'a>(pub &'a Value);

const NOT_AN_ARRAY: &str = "must be an object with named fields, not an array";

impl<'de, 'a> de::Deserializer<'de> for Strict<'a> {
    type Error = Error;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Error> {
        match self.0 {
            Value::Null => visitor.visit_unit(),
            Value::Bool(b) => visitor.visit_bool(*b),
            Value::Number(n) => {
                if let Some(u) = n.as_u64() {
                    visitor.visit_u64(u)
                } else if let Some(i) = n.as_i64() {
                    visitor.visit_i64(i)
                } else {
                    visitor.visit_f64(n.as_f64().unwrap_or(f64::NAN))
                }
            }
            Value::String(s) => visitor.visit_str(s),
            Value::Array(items) => visitor.visit_seq(Seq { items: items.iter(), len: items.len() }),
            Value::Object(map) => visitor.visit_map(Entries::new(map)),
        }
    }

    fn deserialize_option<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Error> {
        match self.0 {
            Value::Null => visitor.visit_none(),
            _ => visitor.visit_some(self),
        }
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        _fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, Error> {
        match self.0 {
            Value::Array(_) => Err(de::Error::custom(NOT_AN_ARRAY)),
            _ => self.deserialize_any(visitor),
        }
    }

    fn deserialize_newtype_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        visitor: V,
    ) -> Result<V::Value, Error> {
        visitor.visit_newtype_struct(self)
    }

    fn deserialize_enum<V: Visitor<'de>>(
        self,
        _name: &'static str,
        _variants: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, Error> {
        match self.0 {
            // Unit variants by name, the only externally tagged enums of the documents.
            Value::String(s) => visitor.visit_enum(s.as_str().into_deserializer()),
            _ => self.deserialize_any(visitor),
        }
    }

    forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string
        bytes byte_buf unit unit_struct seq tuple tuple_struct map identifier ignored_any
    }
}

struct Seq<'a> {
    items: std::slice::Iter<'a, Value>,
    len: usize,
}

impl<'de, 'a> SeqAccess<'de> for Seq<'a> {
    type Error = Error;

    fn next_element_seed<T: DeserializeSeed<'de>>(
        &mut self,
        seed: T,
    ) -> Result<Option<T::Value>, Error> {
        match self.items.next() {
            Some(value) => seed.deserialize(Strict(value)).map(Some),
            None => Ok(None),
        }
    }

    fn size_hint(&self) -> Option<usize> {
        Some(self.len)
    }
}

struct Entries<'a> {
    entries: serde_json::map::Iter<'a>,
    value: Option<&'a Value>,
}

impl<'a> Entries<'a> {
    fn new(map: &'a Map<String, Value>) -> Self {
        Self { entries: map.iter(), value: None }
    }
}

impl<'de, 'a> MapAccess<'de> for Entries<'a> {
    type Error = Error;

    fn next_key_seed<K: DeserializeSeed<'de>>(
        &mut self,
        seed: K,
    ) -> Result<Option<K::Value>, Error> {
        match self.entries.next() {
            Some((key, value)) => {
                self.value = Some(value);
                seed.deserialize(key.as_str().into_deserializer()).map(Some)
            }
            None => Ok(None),
        }
    }

    fn next_value_seed<V: DeserializeSeed<'de>>(&mut self, seed: V) -> Result<V::Value, Error> {
        match self.value.take() {
            Some(value) => seed.deserialize(Strict(value)),
            None => Err(de::Error::custom("a value was asked for before its key")),
        }
    }
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use serde::Deserialize;
    use serde_json::json;

    use super::*;

    #[derive(Debug, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Inner {
        a: f64,
        #[serde(default)]
        b: Option<usize>,
    }

    #[derive(Debug, PartialEq, Deserialize)]
    #[serde(rename_all = "kebab-case")]
    enum Kind {
        FemP1,
        Other,
    }

    #[derive(Debug, PartialEq, Deserialize)]
    struct Outer {
        inner: Inner,
        list: Vec<[f64; 2]>,
        kind: Kind,
        map: BTreeMap<String, Inner>,
        name: String,
        flag: Option<bool>,
    }

    #[test]
    fn reads_what_serde_json_reads() {
        let doc = json!({"inner": {"a": 1, "b": 3}, "list": [[0, 1.5]], "kind": "fem-p1",
                         "map": {"x": {"a": -2.5}}, "name": "n", "flag": null});
        let strict: Outer = from_value(&doc).unwrap();
        assert_eq!(strict.inner, Inner { a: 1.0, b: Some(3) });
        assert_eq!(strict.list, vec![[0.0, 1.5]]);
        assert_eq!(strict.kind, Kind::FemP1);
        assert_eq!(strict.map["x"], Inner { a: -2.5, b: None });
        assert_eq!(strict.flag, None);
        let _ = Kind::Other;
    }

    #[test]
    fn an_array_for_a_struct_is_an_error_at_that_field() {
        let doc = json!({"inner": [0.3, 0], "list": [], "kind": "fem-p1", "map": {}, "name": "",
                         "flag": true});
        // serde_json itself reads the struct by position.
        let lax: Outer = serde_json::from_value(doc.clone()).unwrap();
        assert_eq!(lax.inner.a, 0.3);
        let e = serde_path_to_error::deserialize::<_, Outer>(Strict(&doc)).unwrap_err();
        assert_eq!(e.path().to_string(), "inner");
        assert!(e.inner().to_string().contains("not an array"), "{e}");
        let doc = json!({"inner": {"a": 1}, "list": [], "kind": "fem-p1",
                         "map": {"k": [1, 2]}, "name": "", "flag": true});
        let e = serde_path_to_error::deserialize::<_, Outer>(Strict(&doc)).unwrap_err();
        assert_eq!(e.path().to_string(), "map.k");
    }

    #[test]
    fn wrong_types_unknown_fields_and_variants_are_named() {
        let e = from_value::<Inner>(&json!({"a": "x"})).unwrap_err().to_string();
        assert!(e.contains("invalid type: string \"x\""), "{e}");
        let e = from_value::<Inner>(&json!({"a": 1, "c": 2})).unwrap_err().to_string();
        assert!(e.contains("unknown field `c`"), "{e}");
        let e = from_value::<Kind>(&json!("fem-p4")).unwrap_err().to_string();
        assert!(e.contains("unknown variant `fem-p4`"), "{e}");
        let e = from_value::<Inner>(&json!({"a": 1, "b": -1})).unwrap_err().to_string();
        assert!(e.contains("invalid value: integer `-1`"), "{e}");
    }
}
