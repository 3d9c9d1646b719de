//! OpenAPI requires a `description` on every Response Object, and utoipa leaves it out when a
//! handler's `responses(...)` gives none. Rather than repeat the meaning of each status in every
//! handler, the document is completed once: a response without a description gets what that
//! status means in this service (service.md's error table).

use utoipa::openapi::{OpenApi, RefOr};

/// Gives every response of every operation that has no description its status's meaning.
pub(crate) fn describe_responses(openapi: &mut OpenApi) {
    for item in openapi.paths.paths.values_mut() {
        let operations = [
            &mut item.get,
            &mut item.put,
            &mut item.post,
            &mut item.delete,
            &mut item.options,
            &mut item.head,
            &mut item.patch,
            &mut item.trace,
        ];
        for operation in operations.into_iter().flatten() {
            for (status, response) in &mut operation.responses.responses {
                if let RefOr::T(response) = response {
                    if response.description.is_empty() {
                        response.description = meaning(status).to_string();
                    }
                }
            }
        }
    }
}

/// What a status says in this service.
fn meaning(status: &str) -> &'static str {
    match status {
        "200" => "OK",
        "201" => "Created",
        "202" => "Accepted",
        "204" => "No content",
        "400" => "Malformed request: a path, query or header parameter, or a body that is not JSON (named in errors[].field)",
        "401" => "No valid bearer token (tokens are configured)",
        "404" => "No such job (or another tenant's), generation, design or route",
        "409" => "The job's state does not allow it, or an Idempotency-Key reused with another body",
        "413" => "The body is larger than the limit",
        "415" => "The body is not sent as application/json",
        "422" => "The document is invalid or over a limit (errors[].field names the field)",
        "503" => "The database is unreachable",
        _ => "Response",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::{json, Value};

    /// `(path, method, status)` of every response without a description.
    fn undescribed(document: &OpenApi) -> Vec<(String, String, String)> {
        let document = serde_json::to_value(document).unwrap();
        let mut missing = Vec::new();
        for (path, item) in document["paths"].as_object().unwrap() {
            for (method, operation) in item.as_object().unwrap() {
                for (status, response) in operation["responses"].as_object().unwrap() {
                    if response.get("description").and_then(Value::as_str).unwrap_or("").is_empty()
                    {
                        missing.push((path.clone(), method.clone(), status.clone()));
                    }
                }
            }
        }
        missing
    }

    #[test]
    fn every_response_the_service_documents_has_a_description() {
        assert_eq!(undescribed(&crate::http::openapi()), vec![]);
    }

    #[test]
    fn fills_what_a_handler_left_out_and_keeps_what_it_wrote() {
        let mut document: OpenApi = serde_json::from_value(json!({
            "openapi": "3.1.0",
            "info": {"title": "t", "version": "1"},
            "paths": {"/x": {"get": {"responses": {
                "200": {"description": "the job"},
                "409": {"content": {"application/problem+json": {}}}
            }}}}
        }))
        .unwrap();
        assert_eq!(undescribed(&document).len(), 1);
        describe_responses(&mut document);
        assert_eq!(undescribed(&document), vec![]);
        let responses =
            &serde_json::to_value(&document).unwrap()["paths"]["/x"]["get"]["responses"];
        assert_eq!(responses["200"]["description"], "the job");
        assert_eq!(responses["409"]["description"], meaning("409"));
    }
}
