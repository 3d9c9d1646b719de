//! Admission control: how many of a kind of request (simulations, event streams) may be under
//! way at once, per tenant and in all. Beyond either bound the request is refused at once with
//! 429 and `Retry-After`, never queued: a flood from one tenant must not delay another's
//! requests. A [`Permit`] holds one place until it is dropped.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use super::error::ApiError;

/// Places of one kind of request.
#[derive(Debug)]
pub struct Admission {
    what: &'static str,
    per_tenant: usize,
    total: usize,
    retry_after: u64,
    in_use: Mutex<Places>,
}

#[derive(Debug, Default)]
struct Places {
    total: usize,
    by_tenant: HashMap<String, usize>,
}

/// One admitted request's place; given back when dropped.
#[derive(Debug)]
pub struct Permit {
    admission: Arc<Admission>,
    tenant: String,
}

impl Admission {
    /// `what` names the requests in the 429's detail ("simulations", "event streams");
    /// `retry_after` is the seconds the 429 suggests waiting.
    pub fn new(what: &'static str, per_tenant: usize, total: usize, retry_after: u64) -> Self {
        Self { what, per_tenant, total, retry_after, in_use: Mutex::default() }
    }

    /// A place for `tenant`, or the 429 saying which bound is reached.
    pub fn admit(self: &Arc<Self>, tenant: &str) -> Result<Permit, ApiError> {
        let mut places = self.places();
        let mine = places.by_tenant.get(tenant).copied().unwrap_or(0);
        let refusal = if mine >= self.per_tenant {
            Some(format!("{}: at most {} at once per tenant", self.what, self.per_tenant))
        } else if places.total >= self.total {
            Some(format!("{}: at most {} at once on this server", self.what, self.total))
        } else {
            None
        };
        if let Some(detail) = refusal {
            metrics::counter!("beamopt_admission_refused_total", "what" => self.what).increment(1);
            return Err(ApiError::TooMany {
                detail: format!("{detail}; try again later"),
                retry_after: self.retry_after,
            });
        }
        places.total += 1;
        *places.by_tenant.entry(tenant.to_string()).or_default() += 1;
        Ok(Permit { admission: self.clone(), tenant: tenant.to_string() })
    }

    /// Places in use, in all.
    pub fn in_use(&self) -> usize {
        self.places().total
    }

    fn places(&self) -> std::sync::MutexGuard<'_, Places> {
        // The counts stay consistent even if a holder panicked: every change is one statement.
        self.in_use.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }
}

impl Drop for Permit {
    fn drop(&mut self) {
        let mut places = self.admission.places();
        places.total -= 1;
        if let Some(n) = places.by_tenant.get_mut(&self.tenant) {
            *n -= 1;
            if *n == 0 {
                places.by_tenant.remove(&self.tenant);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn retry_after(result: Result<Permit, ApiError>) -> u64 {
        match result {
            Err(ApiError::TooMany { retry_after, .. }) => retry_after,
            other => panic!("expected a 429, got {other:?}"),
        }
    }

    #[test]
    fn places_are_bounded_per_tenant_and_in_all_and_come_back() {
        let admission = Arc::new(Admission::new("simulations", 2, 3, 1));
        let a1 = admission.admit("a").unwrap();
        let _a2 = admission.admit("a").unwrap();
        assert_eq!(retry_after(admission.admit("a")), 1, "a's own bound");
        let _b1 = admission.admit("b").unwrap();
        assert_eq!(retry_after(admission.admit("b")), 1, "the server's bound");
        assert_eq!(admission.in_use(), 3);
        drop(a1);
        let _b2 = admission.admit("b").unwrap();
        assert_eq!(admission.in_use(), 3);
        assert_eq!(admission.places().by_tenant.len(), 2);
    }
}
