//! Tenants and bearer tokens. With a tokens file (`TENANT TOKEN` per line, `#` comments) every
//! `/v1` request needs `Authorization: Bearer TOKEN`, and a tenant sees only its own jobs;
//! without one the service is open and everyone is the tenant `default`.

use std::collections::HashMap;

use axum::extract::FromRequestParts;
use axum::http::header;
use axum::http::request::Parts;

use super::error::ApiError;
use super::AppState;

/// Token → tenant.
#[derive(Debug, Clone, Default)]
pub struct Tokens(HashMap<String, String>);

impl Tokens {
    pub fn parse(text: &str, file: &str) -> Result<Self, String> {
        let mut tokens = HashMap::new();
        for (n, line) in text.lines().enumerate() {
            let line = line.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let mut words = line.split_whitespace();
            match (words.next(), words.next(), words.next()) {
                (Some(tenant), Some(token), None) => {
                    if tokens.insert(token.to_string(), tenant.to_string()).is_some() {
                        return Err(format!("{file}:{}: this token is given twice", n + 1));
                    }
                }
                _ => return Err(format!("{file}:{}: expected `TENANT TOKEN`", n + 1)),
            }
        }
        if tokens.is_empty() {
            return Err(format!("{file}: no `TENANT TOKEN` line"));
        }
        Ok(Self(tokens))
    }

    pub fn tenant(&self, token: &str) -> Option<&str> {
        self.0.get(token).map(String::as_str)
    }
}

/// The tenant a request acts for.
#[derive(Debug, Clone)]
pub struct Tenant(pub String);

pub const OPEN_TENANT: &str = "default";

impl FromRequestParts<AppState> for Tenant {
    type Rejection = ApiError;

    async fn from_request_parts(
        parts: &mut Parts,
        state: &AppState,
    ) -> Result<Self, Self::Rejection> {
        let Some(tokens) = &state.tokens else {
            return Ok(Tenant(OPEN_TENANT.into()));
        };
        let presented = parts
            .headers
            .get(header::AUTHORIZATION)
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.strip_prefix("Bearer "))
            .map(str::trim);
        match presented.and_then(|t| tokens.tenant(t)) {
            Some(tenant) => Ok(Tenant(tenant.to_string())),
            None => Err(ApiError::Unauthorized),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Tokens;

    #[test]
    fn tokens_file_lines_comments_and_errors() {
        let tokens = Tokens::parse("# who\nalice s3cret\n\nbob  t0k # trailing\n", "t").unwrap();
        assert_eq!(tokens.tenant("s3cret"), Some("alice"));
        assert_eq!(tokens.tenant("t0k"), Some("bob"));
        assert_eq!(tokens.tenant("nope"), None);
        assert!(Tokens::parse("alice\n", "t").unwrap_err().contains("t:1"));
        assert!(Tokens::parse("a x\nb x\n", "t").unwrap_err().contains("twice"));
        assert!(Tokens::parse("# nothing\n", "t").is_err());
    }
}
