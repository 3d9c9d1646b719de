//! A pool of simulation documents, one per worker in use: an evaluation writes its variables into a
//! pooled copy of the base instead of cloning (and dropping) the whole JSON tree every time. The
//! variables overwrite the same pointers on every use, so a pooled document always equals base
//! plus the current point.

use std::sync::Mutex;

use serde_json::Value;

#[derive(Default)]
pub struct DocumentPool {
    free: Mutex<Vec<Value>>,
}

impl DocumentPool {
    /// Runs `work` on a document from the pool, or on `fresh()` when none is free; the document
    /// returns to the pool afterwards.
    pub fn with<R>(&self, fresh: impl FnOnce() -> Value, work: impl FnOnce(&mut Value) -> R) -> R {
        let pooled = self.free.lock().map(|mut free| free.pop()).unwrap_or(None);
        let mut document = pooled.unwrap_or_else(fresh);
        let result = work(&mut document);
        if let Ok(mut free) = self.free.lock() {
            free.push(document);
        }
        result
    }
}

impl Clone for DocumentPool {
    /// A clone starts with an empty pool (documents are a cache, not state).
    fn clone(&self) -> Self {
        Self::default()
    }
}

impl std::fmt::Debug for DocumentPool {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("DocumentPool")
    }
}
