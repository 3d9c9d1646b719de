//! `openapi/openapi.json` is the OpenAPI document the service builds from its handlers; this
//! test keeps the committed copy equal to it. `BEAMOPT_UPDATE_OPENAPI=1 cargo test --test
//! integration openapi` rewrites it after an API change.

#[test]
fn committed_openapi_document_matches_the_handlers() {
    let built = serde_json::to_string_pretty(&beamopt::http::openapi()).unwrap() + "\n";
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/openapi/openapi.json");
    if std::env::var_os("BEAMOPT_UPDATE_OPENAPI").is_some() {
        std::fs::write(path, &built).unwrap();
    }
    let committed = std::fs::read_to_string(path).unwrap_or_default();
    assert!(
        committed == built,
        "openapi/openapi.json is stale: run BEAMOPT_UPDATE_OPENAPI=1 cargo test --test integration openapi"
    );
    let document: serde_json::Value = serde_json::from_str(&built).unwrap();
    assert!(document["openapi"].as_str().unwrap().starts_with("3.1"));
    for path in
        ["/v1/jobs", "/v1/jobs/{id}/events", "/v1/simulations", "/v1/studies/accuracy", "/readyz"]
    {
        assert!(document["paths"].get(path).is_some(), "{path} is not documented");
    }
}
