//! The OpenAPI descriptions of the store's job enums. They travel on the wire under their storage
//! names, so the values are taken from the enums themselves; the description lives here, with
//! the other wire types, so that the storage room knows nothing of utoipa.

use std::borrow::Cow;

use utoipa::openapi::schema::{ObjectBuilder, Schema, Type};
use utoipa::openapi::RefOr;
use utoipa::{PartialSchema, ToSchema};

use crate::store::{JobKind, JobStatus};

fn names(description: &str, values: impl IntoIterator<Item = &'static str>) -> RefOr<Schema> {
    ObjectBuilder::new()
        .schema_type(Type::String)
        .description(Some(description))
        .enum_values(Some(values))
        .into()
}

impl PartialSchema for JobKind {
    fn schema() -> RefOr<Schema> {
        names("What a job computes.", JobKind::ALL.map(JobKind::as_str))
    }
}

impl ToSchema for JobKind {
    fn name() -> Cow<'static, str> {
        Cow::Borrowed("JobKind")
    }
}

impl PartialSchema for JobStatus {
    fn schema() -> RefOr<Schema> {
        names(
            "Where a job is in its life: `queued → running → succeeded | failed | cancelled`.",
            JobStatus::ALL.map(JobStatus::as_str),
        )
    }
}

impl ToSchema for JobStatus {
    fn name() -> Cow<'static, str> {
        Cow::Borrowed("JobStatus")
    }
}
