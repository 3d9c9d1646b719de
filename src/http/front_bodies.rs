//! Serialised plain fronts (no ranking, no shapes, JSON) by job and generation. A stored
//! generation never changes, so a front serialised once serves every later read of it: a
//! population-10,000 front is a megabyte of JSON whose building took most of a read. Bounded in
//! bytes, the oldest entry leaves first. Readers of a generation not yet serialised wait for one
//! build (`building`) instead of each building it; a reader of a running job's latest front may
//! instead get the job's latest body already built (`latest`) while one build runs in the
//! background (`try_building`). Tenancy is not the cache's concern: a handler reads the caller's
//! job before it asks.

use std::collections::{HashMap, VecDeque};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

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
    build_locks: [Arc<tokio::sync::Mutex<()>>; BUILD_LOCKS],
    /// Off: readers of a running job's new front wait for its build (for side-by-side
    /// measurements).
    serve_earlier_while_building: AtomicBool,
}

#[derive(Default)]
struct Entries {
    bodies: HashMap<(Uuid, u64), Bytes>,
    oldest_first: VecDeque<(Uuid, u64)>,
    /// Each job's latest generation held.
    latest: HashMap<Uuid, u64>,
    bytes: usize,
}

impl Default for FrontBodies {
    fn default() -> Self {
        Self::with_capacity(DEFAULT_CAPACITY_BYTES)
    }
}

impl FrontBodies {
    pub fn with_capacity(capacity: usize) -> Self {
        Self {
            capacity,
            inner: Mutex::default(),
            build_locks: Default::default(),
            serve_earlier_while_building: AtomicBool::new(true),
        }
    }

    fn build_lock(&self, job: Uuid) -> &Arc<tokio::sync::Mutex<()>> {
        &self.build_locks[job.as_u128() as usize % BUILD_LOCKS]
    }

    /// Held while one of `job`'s bodies is built; look again once it is held.
    pub async fn building(&self, job: Uuid) -> tokio::sync::MutexGuard<'_, ()> {
        self.build_lock(job).lock().await
    }

    /// The build lock if no build holds it, for a build of its own (in a task of its own).
    pub fn try_building(&self, job: Uuid) -> Option<tokio::sync::OwnedMutexGuard<()>> {
        self.build_lock(job).clone().try_lock_owned().ok()
    }

    pub fn serves_earlier_while_building(&self) -> bool {
        self.serve_earlier_while_building.load(Ordering::Relaxed)
    }

    pub fn set_serve_earlier_while_building(&self, serve: bool) {
        self.serve_earlier_while_building.store(serve, Ordering::Relaxed);
    }

    /// `job`'s latest generation held, and its body.
    pub fn latest(&self, job: Uuid) -> Option<(u64, Bytes)> {
        let entries = self.inner.lock().expect("front bodies lock");
        let generation = *entries.latest.get(&job)?;
        entries.bodies.get(&(job, generation)).map(|body| (generation, body.clone()))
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
            if entries.latest.get(&oldest.0) == Some(&oldest.1) {
                entries.latest.remove(&oldest.0);
            }
        }
        entries.bytes += body.len();
        entries.oldest_first.push_back(key);
        entries.bodies.insert(key, body);
        let latest = entries.latest.entry(job).or_insert(generation);
        *latest = (*latest).max(generation);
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

    #[test]
    fn the_latest_is_the_highest_generation_held() {
        let cache = FrontBodies::with_capacity(10);
        let job = Uuid::new_v4();
        assert_eq!(cache.latest(job), None);
        cache.insert(job, 2, Bytes::from_static(b"bbbb"));
        cache.insert(job, 1, Bytes::from_static(b"aaaa"));
        assert_eq!(cache.latest(job), Some((2, Bytes::from_static(b"bbbb"))));
        assert_eq!(cache.latest(Uuid::new_v4()), None);
        // Generation 2 leaves first: no latest until another is held.
        cache.insert(job, 3, Bytes::from_static(b"cccc"));
        cache.insert(job, 4, Bytes::from_static(b"dddd"));
        assert_eq!(cache.latest(job), Some((4, Bytes::from_static(b"dddd"))));
        let mut small = FrontBodies::with_capacity(4);
        small.insert(job, 5, Bytes::from_static(b"eeee"));
        small.insert(job, 6, Bytes::from_static(b"ffff"));
        assert_eq!(small.latest(job), Some((6, Bytes::from_static(b"ffff"))));
        small = FrontBodies::with_capacity(4);
        small.insert(job, 7, Bytes::from_static(b"gggg"));
        small.insert(Uuid::new_v4(), 1, Bytes::from_static(b"hhhh"));
        assert_eq!(small.latest(job), None, "its only body left");
    }

    #[tokio::test]
    async fn one_build_at_a_time_per_job() {
        let cache = FrontBodies::default();
        let job = Uuid::new_v4();
        let building = cache.try_building(job).expect("nothing builds yet");
        assert!(cache.try_building(job).is_none());
        drop(building);
        assert!(cache.try_building(job).is_some());
    }
}
