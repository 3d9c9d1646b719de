//! The simulation document (documents.md): serde types, and validation into model types with
//! errors that name the field.
