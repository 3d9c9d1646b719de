//! Reading input documents from a file or standard input (`-`).

use std::io::Read;

/// Reads `path`, or standard input when `path` is `-`.
pub fn read_document(path: &str) -> Result<String, String> {
    if path == "-" {
        let mut text = String::new();
        std::io::stdin()
            .read_to_string(&mut text)
            .map_err(|e| format!("reading standard input: {e}"))?;
        Ok(text)
    } else {
        std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))
    }
}
