//! PostgreSQL: the store shared by API nodes and workers on several machines (being built).

/// Why a `postgres://` URL is refused until this backend lands.
pub fn unsupported(url: &str) -> String {
    let scheme = url.split("://").next().unwrap_or(url);
    format!("--database-url: {scheme}:// is not supported by this build yet; use sqlite://PATH")
}
