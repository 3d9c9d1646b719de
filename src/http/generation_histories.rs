//! Serialised hypervolume histories (`GET /v1/jobs/{id}/generations`, JSON) by job, appended to
//! as generations are stored. A stored generation never changes, so a read asks the store only
//! for the generations after the last one cached, and none when the job's progress names that
//! one: a long job's history is thousands of rows (2,400 generations: 266 KB) whose re-reading
//! by every request took the read's p99 to 100 ms while the job ran. The bytes are those of the
//! whole list serialised at once. Bounded in bytes, the job cached first leaves first. Tenancy is
//! not the cache's concern: [`generations_body`] reads the caller's job before it asks.

use std::collections::{HashMap, VecDeque};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

use axum::body::Bytes;
use axum::http::header;
use axum::response::{IntoResponse, Response};
use uuid::Uuid;

use super::auth::Tenant;
use super::error::ApiError;
use super::jobs::{no_job, GenerationView};
use super::AppState;
use crate::store::{GenerationSummary, Progress};

/// What the cache holds at most, by default (a 2,400-generation history is 266 KB).
pub const DEFAULT_CAPACITY_BYTES: usize = 16 << 20;

pub struct GenerationHistories {
    capacity: usize,
    /// Off: every read serialises the whole history read afresh (as before the cache; for
    /// side-by-side measurements).
    enabled: AtomicBool,
    inner: Mutex<Entries>,
}

#[derive(Default)]
struct Entries {
    histories: HashMap<Uuid, History>,
    oldest_first: VecDeque<Uuid>,
    bytes: usize,
}

/// A job's history so far: `[` and its rows serialised, comma-separated, without the `]`.
struct History {
    last: u64,
    open_list: Vec<u8>,
}

impl History {
    fn answer(&self) -> Bytes {
        let mut body = Vec::with_capacity(self.open_list.len() + 1);
        body.extend_from_slice(&self.open_list);
        body.push(b']');
        Bytes::from(body)
    }
}

impl Default for GenerationHistories {
    fn default() -> Self {
        Self::with_capacity(DEFAULT_CAPACITY_BYTES)
    }
}

impl GenerationHistories {
    pub fn with_capacity(capacity: usize) -> Self {
        Self { capacity, enabled: AtomicBool::new(true), inner: Mutex::default() }
    }

    pub fn set_enabled(&self, enabled: bool) {
        self.enabled.store(enabled, Ordering::Relaxed);
        if !enabled {
            *self.inner.lock().expect("generation histories lock") = Entries::default();
        }
    }

    fn enabled(&self) -> bool {
        self.enabled.load(Ordering::Relaxed)
    }

    /// The last generation cached for `job` (0 for none).
    fn last(&self, job: Uuid) -> u64 {
        let entries = self.inner.lock().expect("generation histories lock");
        entries.histories.get(&job).map_or(0, |h| h.last)
    }

    /// The answer, if the cache holds `job`'s history up to `generation` at least.
    fn answer_through(&self, job: Uuid, generation: u64) -> Option<Bytes> {
        let entries = self.inner.lock().expect("generation histories lock");
        entries.histories.get(&job).filter(|h| h.last >= generation).map(History::answer)
    }

    /// Appends the `rows` read after generation `after` (those the cache holds already are
    /// skipped: another reader may have appended them meanwhile) and answers the whole history.
    fn extend(
        &self,
        job: Uuid,
        after: u64,
        rows: &[GenerationSummary],
    ) -> Result<Bytes, Unextended> {
        let mut entries = self.inner.lock().expect("generation histories lock");
        let Entries { histories, oldest_first, bytes } = &mut *entries;
        let history = match histories.get_mut(&job) {
            Some(history) => history,
            // Read from the start, or the rows before `after` are not here to build on.
            None if after == 0 => {
                oldest_first.push_back(job);
                *bytes += 1;
                histories.entry(job).or_insert(History { last: 0, open_list: vec![b'['] })
            }
            None => return Err(Unextended::Evicted),
        };
        let before = history.open_list.len();
        for row in rows {
            if row.generation <= history.last {
                continue;
            }
            if history.open_list.len() > 1 {
                history.open_list.push(b',');
            }
            serde_json::to_writer(&mut history.open_list, &GenerationView::from(row.clone()))
                .map_err(Unextended::Unserialisable)?;
            history.last = row.generation;
        }
        *bytes += history.open_list.len() - before;
        let answer = history.answer();
        self.evict_beyond_capacity(&mut entries, job);
        Ok(answer)
    }

    /// Lets the oldest histories but `keep`'s go until the rest fit (`keep`'s alone may not).
    fn evict_beyond_capacity(&self, entries: &mut Entries, keep: Uuid) {
        while entries.bytes > self.capacity {
            let Some(position) = entries.oldest_first.iter().position(|job| *job != keep) else {
                break;
            };
            let oldest = entries.oldest_first.remove(position).expect("a position found");
            if let Some(gone) = entries.histories.remove(&oldest) {
                entries.bytes -= gone.open_list.len();
            }
        }
    }

    pub fn bytes(&self) -> usize {
        self.inner.lock().expect("generation histories lock").bytes
    }
}

/// The caller's job's hypervolume history as JSON: from the cache, with the generations stored
/// since it was last read appended.
pub(super) async fn generations_body(
    state: &AppState,
    tenant: &Tenant,
    id: Uuid,
) -> Result<Response, ApiError> {
    let histories = &state.generation_histories;
    let store = state.store.tenant(&tenant.0);
    if !histories.enabled() {
        let generations = store.generations(id).await?.ok_or_else(|| no_job(id))?;
        let views: Vec<GenerationView> = generations.into_iter().map(Into::into).collect();
        let body = serde_json::to_vec(&views).map_err(|e| ApiError::Internal(e.to_string()))?;
        return Ok(json_body(Bytes::from(body)));
    }
    let job = store.job(id).await?.ok_or_else(|| no_job(id))?;
    // Written in the same transaction as the generation it names.
    let latest = match job.progress {
        Progress::Optimization(progress) => progress.generation,
        Progress::Count(_) => 0,
    };
    if latest > 0 {
        if let Some(body) = histories.answer_through(id, latest) {
            return Ok(json_body(body));
        }
    }
    let after = histories.last(id);
    let rows = store.summaries_after(id, after).await?;
    let unserialisable = |error| ApiError::Internal(format!("job {id}'s history: {error}"));
    let body = match histories.extend(id, after, &rows) {
        Ok(body) => body,
        // Evicted between the two looks: read it all again.
        Err(Unextended::Evicted) => {
            histories.extend(id, 0, &store.summaries_after(id, 0).await?).map_err(unserialisable)?
        }
        Err(error) => return Err(unserialisable(error)),
    };
    Ok(json_body(body))
}

/// Why a history was not extended.
#[derive(Debug)]
enum Unextended {
    /// Evicted between the look at its last generation and the extension.
    Evicted,
    Unserialisable(serde_json::Error),
}

impl std::fmt::Display for Unextended {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Evicted => f.write_str("evicted while read"),
            Self::Unserialisable(error) => write!(f, "not serialisable: {error}"),
        }
    }
}

fn json_body(body: Bytes) -> Response {
    ([(header::CONTENT_TYPE, "application/json")], body).into_response()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn summary(generation: u64) -> GenerationSummary {
        GenerationSummary {
            generation,
            evaluations: 100 * generation,
            hypervolume: 0.1 * generation as f64,
            front_size: generation + 3,
            elapsed_seconds: 1.0 / 3.0 * generation as f64,
        }
    }

    fn at_once(rows: &[GenerationSummary]) -> Vec<u8> {
        let views: Vec<GenerationView> = rows.iter().cloned().map(Into::into).collect();
        serde_json::to_vec(&views).unwrap()
    }

    #[test]
    fn appended_rows_are_the_list_serialised_at_once() {
        let cache = GenerationHistories::default();
        let job = Uuid::new_v4();
        let all: Vec<GenerationSummary> = (1..=5).map(summary).collect();
        assert_eq!(cache.extend(job, 0, &[]).unwrap(), &b"[]"[..]);
        assert_eq!(cache.extend(job, 0, &all[..2]).unwrap(), at_once(&all[..2]));
        // A reader that read after 1 brings generation 2 again: it is not repeated.
        assert_eq!(cache.extend(job, 1, &all[1..4]).unwrap(), at_once(&all[..4]));
        assert_eq!(cache.last(job), 4);
        assert_eq!(cache.answer_through(job, 4).unwrap(), at_once(&all[..4]));
        assert_eq!(cache.answer_through(job, 5), None);
        assert_eq!(cache.extend(job, 4, &all[4..]).unwrap(), at_once(&all));
        // Another job's history starts empty, and only from the start.
        let other = Uuid::new_v4();
        assert_eq!(cache.answer_through(other, 1), None);
        assert!(matches!(cache.extend(other, 3, &all[3..]), Err(Unextended::Evicted)));
    }

    #[test]
    fn keeps_within_its_bytes_and_lets_the_oldest_go_first() {
        let row = at_once(&[summary(1)]).len();
        let cache = GenerationHistories::with_capacity(2 * row + 2);
        let (first, second, third) = (Uuid::new_v4(), Uuid::new_v4(), Uuid::new_v4());
        cache.extend(first, 0, &[summary(1)]).unwrap();
        cache.extend(second, 0, &[summary(1)]).unwrap();
        assert!(cache.answer_through(first, 1).is_some());
        cache.extend(third, 0, &[summary(1)]).unwrap();
        assert_eq!(cache.answer_through(first, 1), None);
        assert!(cache.answer_through(second, 1).is_some());
        assert!(cache.answer_through(third, 1).is_some());
        assert!(cache.bytes() <= 2 * row + 2);
        // A history larger than the whole cache still answers, and stays alone.
        let long: Vec<GenerationSummary> = (1..=4).map(summary).collect();
        assert_eq!(cache.extend(third, 1, &long[1..]).unwrap(), at_once(&long));
        assert_eq!(cache.answer_through(second, 1), None);
    }

    #[test]
    fn off_it_holds_nothing() {
        let cache = GenerationHistories::default();
        let job = Uuid::new_v4();
        cache.extend(job, 0, &[summary(1)]).unwrap();
        cache.set_enabled(false);
        assert_eq!(cache.bytes(), 0);
        assert_eq!(cache.last(job), 0);
    }
}
