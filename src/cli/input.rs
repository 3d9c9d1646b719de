//! Reading input documents from a file or standard input (`-`), never more than
//! [`Limits::input_bytes`](beamopt::limits::Limits): `simulate /dev/zero` stops after the limit
//! with a message, instead of growing without bound.

use std::io::Read;

use beamopt::limits::Limits;

/// Reads `path`, or standard input when `path` is `-`, up to the default input limit.
pub fn read_document(path: &str) -> Result<String, String> {
    read_limited(path, Limits::default().input_bytes)
}

/// Reads at most `limit` bytes of `path` (or standard input for `-`); more is an error.
pub fn read_limited(path: &str, limit: usize) -> Result<String, String> {
    let name = if path == "-" { "standard input" } else { path };
    let source: Box<dyn Read> = if path == "-" {
        Box::new(std::io::stdin().lock())
    } else {
        Box::new(std::fs::File::open(path).map_err(|e| format!("{path}: {e}"))?)
    };
    let mut bytes = Vec::new();
    source.take(limit as u64 + 1).read_to_end(&mut bytes).map_err(|e| format!("{name}: {e}"))?;
    if bytes.len() > limit {
        return Err(format!(
            "{name}: the document is larger than the input limit of {limit} bytes"
        ));
    }
    String::from_utf8(bytes).map_err(|e| format!("{name}: not UTF-8 text: {e}"))
}
