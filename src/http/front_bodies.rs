//! Serialised plain fronts (no ranking, no shapes, JSON) by job and generation. A stored
//! generation never changes, so a front serialised once serves every later read of it: a
//! population-10,000 front is a megabyte of JSON whose building took most of a read. Bounded in
//! bytes, the oldest entry leaves first. Readers of a generation not yet serialised wait for one
//! build (`building`) instead of each building it. Tenancy is not the cache's concern: a handler
//! reads the caller's job before it asks.

use std::collections::{HashMap, VecDeque};
use std::sync::Mutex;

use axum::body::Bytes;
use uuid::Uuid;

/// What the cache holds at most, by default.
pub const DEFAULT_CAPACITY_BYTES: usize = 64 << 20;

/// Build locks, shared by jobs whose ids hash alike: bounded, and enough that one job's slow
/// build seldom holds up another's.
const BUILD_LOCKS: usize = 16;

pub struct FrontBodies {
    capacity: usize,
    inner: Mutex<Entries>,
    build_locks: [tokio::sync::Mutex<()>; BUILD_LOCKS],
}

#[derive(Default)]
struct Entries {
    bodies: HashMap<(Uuid, u64), Bytes>,
    oldest_first: VecDeque<(Uuid, u64)>,
    bytes: usize,
}

impl Default for FrontBodies {
    fn default() -> Self {
        Self::with_capacity(DEFAULT_CAPACITY_BYTES)
    }
}

impl FrontBodies {
    pub fn with_capacity(capacity: usize) -> Self {
        Self { capacity, inner: Mutex::default(), build_locks: Default::default() }
    }

    /// Held while one of `job`'s bodies is built; look again once it is held.
    pub async fn building(&self, job: Uuid) -> tokio::sync::MutexGuard<'_, ()> {
        let stripe = job.as_u128() as usize % BUILD_LOCKS;
        self.build_locks[stripe].lock().await
    }

    pub fn get(&self, job: Uuid, generation: u64) -> Option<Bytes> {
        self.inner.lock().expect("front bodies lock").bodies.get(&(job, generation)).cloned()
    }

    /// Keeps `body` unless it alone is larger than the whole cache.
    pub fn insert(&self, job: Uuid, generation: u64, body: Bytes) {
        if body.len() > self.capacity {
            return;
        }
        let mut entries = self.inner.lock().expect("front bodies lock");
        let key = (job, generation);
        if entries.bodies.contains_key(&key) {
            return;
        }
        while entries.bytes + body.len() > self.capacity {
            let Some(oldest) = entries.oldest_first.pop_front() else { break };
            if let Some(gone) = entries.bodies.remove(&oldest) {
                entries.bytes -= gone.len();
            }
        }
        entries.bytes += body.len();
        entries.oldest_first.push_back(key);
        entries.bodies.insert(key, body);
    }

    pub fn bytes(&self) -> usize {
        self.inner.lock().expect("front bodies lock").bytes
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_within_its_bytes_and_lets_the_oldest_go_first() {
        let cache = FrontBodies::with_capacity(10);
        let job = Uuid::new_v4();
        cache.insert(job, 1, Bytes::from_static(b"aaaa"));
        cache.insert(job, 2, Bytes::from_static(b"bbbb"));
        cache.insert(job, 3, Bytes::from_static(b"cccc"));
        assert_eq!(cache.get(job, 1), None);
        assert_eq!(cache.get(job, 2).as_deref(), Some(&b"bbbb"[..]));
        assert_eq!(cache.get(job, 3).as_deref(), Some(&b"cccc"[..]));
        assert_eq!(cache.bytes(), 8);
        // Larger than the whole cache: not kept, nothing evicted for it.
        cache.insert(job, 4, Bytes::from(vec![0; 11]));
        assert_eq!(cache.get(job, 4), None);
        assert_eq!(cache.bytes(), 8);
        // Another job's generation 2 is another entry.
        assert_eq!(cache.get(Uuid::new_v4(), 2), None);
    }
}
