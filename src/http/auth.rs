//! Tenants and bearer tokens. With a tokens file (`TENANT TOKEN` per line, `#` comments) every
//! `/v1` request needs `Authorization: Bearer TOKEN`, and a tenant sees only its own jobs;
//! without one the service is open and everyone is the tenant `default`.

use axum::extract::FromRequestParts;
use axum::http::header;
use axum::http::request::Parts;
use sha2::{Digest, Sha256};

use super::error::ApiError;
use super::AppState;

/// The tenants and the SHA-256 digests of their tokens. A presented token is hashed and
/// compared with every digest in constant time, so neither a map lookup nor an early exit
/// tells how much of a guess was right.
#[derive(Debug, Clone, Default)]
pub struct Tokens {
    digests: Vec<([u8; 32], String)>,
    secret: [u8; 32],
}

/// A tokens file that cannot be used: `file` names it, `line` (1-based) the refused line.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TokensFileError {
    #[error("{file}:{line}: this token is given twice")]
    Duplicate { file: String, line: usize },
    #[error("{file}:{line}: expected `TENANT TOKEN` (a comment line starts with `#`)")]
    Malformed { file: String, line: usize },
    #[error("{file}: no `TENANT TOKEN` line")]
    Empty { file: String },
}

impl Tokens {
    /// Parses a tokens file. A line is `TENANT TOKEN` (blank-separated); a line whose first
    /// non-blank character is `#` is a comment. Anything else is refused with its line number:
    /// a `#` inside a line is part of a token, never the start of a comment.
    pub fn parse(text: &str, file: &str) -> Result<Self, TokensFileError> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut tokens: Vec<([u8; 32], String)> = Vec::new();
        for (n, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let mut words = line.split_whitespace();
            match (words.next(), words.next(), words.next()) {
                (Some(tenant), Some(token), None) => {
                    let digest = digest(token);
                    if tokens.iter().any(|(known, _)| *known == digest) {
                        return Err(TokensFileError::Duplicate { file: file.into(), line: n + 1 });
                    }
                    tokens.push((digest, tenant.to_string()));
                }
                _ => return Err(TokensFileError::Malformed { file: file.into(), line: n + 1 }),
            }
        }
        if tokens.is_empty() {
            return Err(TokensFileError::Empty { file: file.into() });
        }
        let secret = cursor_secret(&tokens);
        Ok(Self { digests: tokens, secret })
    }

    /// The tenant of `token`, comparing its digest with every known one.
    pub fn tenant(&self, token: &str) -> Option<&str> {
        let presented = digest(token);
        let mut found = None;
        for (known, tenant) in &self.digests {
            let difference = known.iter().zip(&presented).fold(0u8, |acc, (a, b)| acc | (a ^ b));
            if difference == 0 {
                found = Some(tenant.as_str());
            }
        }
        found
    }

    /// The key of the list cursors (see [`cursor_secret`]).
    pub(super) fn secret(&self) -> &[u8; 32] {
        &self.secret
    }
}

/// A secret only the whole set of tokens gives, the same on every API node reading the same
/// file: one tenant knows its own token, never the others'.
fn cursor_secret(tokens: &[([u8; 32], String)]) -> [u8; 32] {
    let mut hasher = Sha256::new();
    hasher.update(b"beamopt cursor key");
    for (token, tenant) in tokens {
        hasher.update(token);
        hasher.update(tenant.as_bytes());
    }
    hasher.finalize().into()
}

fn digest(token: &str) -> [u8; 32] {
    Sha256::digest(token.as_bytes()).into()
}

/// The token of an `Authorization` header: the scheme `Bearer` in any case (RFC 9110), then
/// the token.
fn bearer_token(value: &str) -> Option<&str> {
    let (scheme, token) = value.trim().split_once(' ')?;
    scheme.eq_ignore_ascii_case("bearer").then(|| token.trim()).filter(|t| !t.is_empty())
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
            .and_then(bearer_token);
        match presented.and_then(|t| tokens.tenant(t)) {
            Some(tenant) => Ok(Tenant(tenant.to_string())),
            None => Err(ApiError::Unauthorized),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{bearer_token, Tokens, TokensFileError};

    #[test]
    fn tokens_file_lines_comments_and_errors() {
        let tokens = Tokens::parse("# who\nalice s3cret\n\nbob  t0k\n  # indented\n", "t").unwrap();
        assert_eq!(tokens.tenant("s3cret"), Some("alice"));
        assert_eq!(tokens.tenant("t0k"), Some("bob"));
        assert_eq!(tokens.tenant("nope"), None);
        assert_eq!(tokens.tenant(""), None);
        let malformed = Tokens::parse("alice\n", "t").unwrap_err();
        assert_eq!(malformed, TokensFileError::Malformed { file: "t".into(), line: 1 });
        assert!(malformed.to_string().starts_with("t:1: expected `TENANT TOKEN`"), "{malformed}");
        let twice = Tokens::parse("a x\nb x\n", "t").unwrap_err();
        assert_eq!(twice.to_string(), "t:2: this token is given twice");
        assert_eq!(
            Tokens::parse("# nothing\n", "t").unwrap_err(),
            TokensFileError::Empty { file: "t".into() }
        );
    }

    #[test]
    fn a_hash_inside_a_line_is_part_of_the_token_or_refused() {
        let tokens = Tokens::parse("alice abc#def\n", "t").unwrap();
        assert_eq!(tokens.tenant("abc#def"), Some("alice"));
        assert_eq!(tokens.tenant("abc"), None);
        let error = Tokens::parse("alice abc # a trailing comment\n", "t").unwrap_err();
        assert_eq!(error, TokensFileError::Malformed { file: "t".into(), line: 1 });
    }

    #[test]
    fn a_byte_order_mark_is_not_part_of_the_first_tenant() {
        let tokens = Tokens::parse("\u{feff}alice a-token\n", "t").unwrap();
        assert_eq!(tokens.tenant("a-token"), Some("alice"));
    }

    #[test]
    fn the_bearer_scheme_is_case_insensitive() {
        assert_eq!(bearer_token("Bearer abc"), Some("abc"));
        assert_eq!(bearer_token("bearer abc"), Some("abc"));
        assert_eq!(bearer_token("BEARER  abc "), Some("abc"));
        assert_eq!(bearer_token("Basic abc"), None);
        assert_eq!(bearer_token("Bearer "), None);
        assert_eq!(bearer_token("Bearerabc"), None);
    }

    #[test]
    fn the_cursor_secret_depends_on_every_token() {
        let one = Tokens::parse("alice a\nbob b\n", "t").unwrap();
        let other = Tokens::parse("alice a\nbob c\n", "t").unwrap();
        assert_ne!(one.secret(), other.secret());
    }
}
