//! Headers of every response that keep the dashboard safe in a browser, and the bound on a
//! client's own `x-request-id` (it goes into every log line of the request).

use axum::extract::Request;
use axum::http::{HeaderName, HeaderValue};
use axum::middleware::Next;
use axum::response::Response;

/// Scripts and styles only from this origin (Plotly's WebGL traces compile their shaders with
/// `Function`, hence `'unsafe-eval'`; its styles are set inline), connections to this origin
/// only, and no framing by any page (clickjacking).
pub const CONTENT_SECURITY_POLICY: &str = "default-src 'self'; script-src 'self' 'unsafe-eval'; \
     style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; font-src 'self' data:; \
     connect-src 'self'; worker-src 'self' blob:; object-src 'none'; base-uri 'none'; \
     form-action 'self'; frame-ancestors 'none'";

/// Adds the security headers to every response that does not set its own.
pub async fn security_headers(request: Request, next: Next) -> Response {
    let mut response = next.run(request).await;
    let headers = response.headers_mut();
    for (name, value) in [
        ("content-security-policy", CONTENT_SECURITY_POLICY),
        ("x-content-type-options", "nosniff"),
        ("x-frame-options", "DENY"),
        ("referrer-policy", "no-referrer"),
    ] {
        headers
            .entry(HeaderName::from_static(name))
            .or_insert_with(|| HeaderValue::from_static(value));
    }
    response
}

/// The longest `x-request-id` a client may choose.
pub const REQUEST_ID_BYTES: usize = 64;

/// A client's `x-request-id` is kept when it is 1 to 64 characters of `A-Z a-z 0-9 - _ . : /`;
/// otherwise it is removed, and the service gives the request an id of its own.
pub async fn bound_request_id(mut request: Request, next: Next) -> Response {
    let fits = |value: &HeaderValue| {
        let bytes = value.as_bytes();
        !bytes.is_empty()
            && bytes.len() <= REQUEST_ID_BYTES
            && bytes.iter().all(|b| b.is_ascii_alphanumeric() || b"-_.:/".contains(b))
    };
    if request.headers().get("x-request-id").is_some_and(|v| !fits(v)) {
        request.headers_mut().remove("x-request-id");
    }
    next.run(request).await
}
