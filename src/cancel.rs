//! A cancellation token: whoever runs a computation raises it, and the loops inside (the
//! optimiser between evaluations, the solver at its own limit checks) stop at their next check.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Cheap to clone (one shared flag); the default token can never be raised and costs nothing to
/// check. Tokens are not settings: any two compare equal, so a configuration that carries one
/// still compares by its settings.
#[derive(Debug, Clone, Default)]
pub struct CancelToken(Option<Arc<AtomicBool>>);

impl CancelToken {
    /// A token that [`cancel`](Self::cancel) can raise.
    pub fn new() -> Self {
        Self(Some(Arc::new(AtomicBool::new(false))))
    }

    /// Raises the token for every clone of it.
    pub fn cancel(&self) {
        if let Some(flag) = &self.0 {
            flag.store(true, Ordering::Release);
        }
    }

    pub fn is_cancelled(&self) -> bool {
        self.0.as_ref().is_some_and(|flag| flag.load(Ordering::Acquire))
    }

    /// A guard that raises the token when dropped: held by a request's future, it stops the
    /// computation the request started when the request is abandoned.
    pub fn cancel_on_drop(&self) -> CancelOnDrop {
        CancelOnDrop(self.clone())
    }
}

/// See [`CancelToken::cancel_on_drop`].
#[derive(Debug)]
pub struct CancelOnDrop(CancelToken);

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        self.0.cancel();
    }
}

impl PartialEq for CancelToken {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_raised_token_is_seen_by_its_clones_only() {
        let token = CancelToken::new();
        let clone = token.clone();
        let other = CancelToken::new();
        assert!(!clone.is_cancelled());
        token.cancel();
        assert!(clone.is_cancelled());
        assert!(!other.is_cancelled());
        let never = CancelToken::default();
        never.cancel();
        assert!(!never.is_cancelled(), "the default token cannot be raised");
    }

    #[test]
    fn a_drop_guard_raises_its_token_when_dropped() {
        let token = CancelToken::new();
        let guard = token.cancel_on_drop();
        assert!(!token.is_cancelled());
        drop(guard);
        assert!(token.is_cancelled());
    }
}
