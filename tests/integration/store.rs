//! The storage contract, written once and run against both stores: every behaviour below is
//! one `async fn` taking an `Arc<dyn Store>`, and `on_both_stores!` makes a `sqlite::NAME` test
//! (a fresh file in a temporary directory) and a `postgres::NAME` test (a fresh database
//! `beamopt_test_<random>` on the machine's PostgreSQL, dropped afterwards) of each.
//!
//! Without a reachable PostgreSQL the `postgres::` tests say on the terminal that they did not
//! run, and pass, unless `BEAMOPT_REQUIRE_POSTGRES=1` (see `pgtest`).

use std::collections::HashSet;
use std::sync::Arc;
use std::time::Duration;

use beamopt::optim::Variable;
use beamopt::store::{
    self, AccuracyRun, AttemptRecord, Change, Claimed, CountProgress, Created, FrontMatrix,
    FrontRow, GenerationRecord, Job, JobKind, JobQuery, JobStatus, Layout, Lease, NewJob,
    OptimizationProgress, Outcome, Progress, RunDocument, Store, StoreError, StoredRun, ANY_JOB,
};
use serde_json::json;
use sqlx::Connection;
use uuid::Uuid;

use crate::support::pgtest;
use pgtest::{admin_url, TestDatabase};

/// A lease that outlives every test.
const LONG: Duration = Duration::from_secs(600);
/// A lease that has expired once [`outlive`] returns.
const SHORT: Duration = Duration::from_millis(1);

/// Waits until a [`SHORT`] lease taken before the call has expired on any clock.
async fn outlive() {
    tokio::time::sleep(Duration::from_millis(50)).await;
}

// ---------------------------------------------------------------------------------------------
// The two backends.

struct Backend {
    store: Arc<dyn Store>,
    /// The database's URL (PostgreSQL: to open a second node on it).
    url: String,
    _cleanup: Cleanup,
}

enum Cleanup {
    Directory(std::path::PathBuf),
    /// Dropped with the backend (see `pgtest`).
    Database {
        _database: TestDatabase,
    },
}

impl Drop for Cleanup {
    fn drop(&mut self) {
        if let Cleanup::Directory(path) = self {
            let _ = std::fs::remove_dir_all(path);
        }
    }
}

impl Backend {
    async fn sqlite() -> Self {
        let dir = std::env::temp_dir().join(format!("beamopt-store-{}", Uuid::new_v4().simple()));
        std::fs::create_dir_all(&dir).expect("a temporary directory");
        let url = format!("sqlite://{}", dir.join("jobs.db").display());
        let store = store::open(&url).await.expect("the SQLite store opens");
        Self { store, url, _cleanup: Cleanup::Directory(dir) }
    }

    /// A store on a fresh database, or `None` (said on the terminal) when PostgreSQL is not
    /// reachable and not required.
    async fn postgres(test: &str) -> Option<Self> {
        let database = TestDatabase::create(&format!("store postgres::{test}")).await?;
        let url = database.url.clone();
        let store = store::open(&url).await.expect("the PostgreSQL store opens");
        Some(Self { store, url, _cleanup: Cleanup::Database { _database: database } })
    }
}

macro_rules! on_both_stores {
    ($($name:ident),* $(,)?) => {
        mod sqlite {
            $(
                #[tokio::test(flavor = "multi_thread", worker_threads = 4)]
                async fn $name() {
                    let backend = super::Backend::sqlite().await;
                    super::$name(backend.store.clone()).await;
                }
            )*
        }
        mod postgres {
            $(
                #[tokio::test(flavor = "multi_thread", worker_threads = 4)]
                async fn $name() {
                    let Some(backend) = super::Backend::postgres(stringify!($name)).await else {
                        return;
                    };
                    super::$name(backend.store.clone()).await;
                }
            )*
        }
    };
}

on_both_stores!(
    create_get_and_list_with_cursor_and_status,
    documents_round_trip_exactly,
    every_kind_round_trips_its_run_document_and_progress,
    tenants_see_only_their_own_jobs,
    idempotency_key_returns_the_job_or_refuses_another_body,
    concurrent_submissions_with_one_key_create_one_job,
    queue_limit_counts_queued_jobs_of_the_tenant,
    storage_quota_counts_the_tenants_projections_until_deleted,
    concurrent_submissions_respect_the_queue_limit,
    claims_oldest_first_with_a_new_attempt,
    concurrent_claimers_never_share_a_job,
    takeover_fences_the_old_lease,
    expired_lease_is_reclaimed_and_resumes_from_the_checkpoint,
    expired_leases_count_towards_max_attempts,
    failures_requeue_until_max_attempts,
    released_job_is_queued_and_resumes,
    cancel_queued_running_and_finished,
    cancel_requested_before_release_ends_the_job_at_the_next_claim,
    delete_only_finished_jobs_and_everything_stored,
    succeeded_job_keeps_its_result,
    record_generation_round_trips_front_checkpoint_and_progress,
    a_generation_is_stored_once,
    generations_after_pages_in_order,
    drifting_fronts_come_back_bit_for_bit_across_keyframes_and_takeovers,
    generations_stored_together_read_as_stored_one_by_one,
    summaries_after_read_only_newer_generations,
    changes_wake_on_writes,
    counts_jobs_by_status_and_live_leases,
    killed_workers_jobs_are_finished_by_the_others_exactly_once,
    paused_workers_late_writes_are_refused,
);

// ---------------------------------------------------------------------------------------------
// Helpers.

fn layout() -> Layout {
    Layout {
        variables: vec![Variable::Real { name: "t".into(), min: 1e-5, max: 2e-4 }],
        objectives: vec!["f_shape".into(), "f_energy".into()],
    }
}

/// An optimisation's progress at generation `k` (of 10).
fn progress_at(k: u64) -> OptimizationProgress {
    OptimizationProgress {
        generation: k,
        evaluations: 100 * k,
        ..OptimizationProgress::start(Some(10))
    }
}

fn new_job() -> NewJob {
    NewJob {
        id: Uuid::new_v4(),
        label: None,
        document: json!({"variables": [{"name": "t"}], "submitted": true}),
        run_document: RunDocument::Optimization(
            json!({"variables": [{"name": "t"}], "resolved": true}),
        ),
        layout: Some(layout()),
        progress: OptimizationProgress::start(Some(10)).into(),
        max_attempts: 3,
        idempotency: None,
        max_queued: 1000,
        projected_bytes: 0,
        max_tenant_bytes: u64::MAX,
    }
}

async fn create(store: &Arc<dyn Store>, tenant: &str, job: NewJob) -> Job {
    match store.tenant(tenant).create_job(job).await.expect("create_job") {
        Created::New(job) => job,
        other => panic!("expected a new job, got {other:?}"),
    }
}

async fn create_for(store: &Arc<dyn Store>, tenant: &str) -> Job {
    create(store, tenant, new_job()).await
}

async fn claim(store: &Arc<dyn Store>, worker: &str, lease: Duration) -> Claimed {
    store.claim(worker, lease).await.expect("claim").expect("a job to claim")
}

async fn job(store: &Arc<dyn Store>, tenant: &str, id: Uuid) -> Job {
    store.tenant(tenant).job(id).await.expect("job").expect("the job exists")
}

fn front(seed: f64) -> FrontMatrix {
    FrontMatrix::new(vec![
        FrontRow { x: vec![seed, 1.0 / 3.0], objectives: vec![0.5 + seed, 2.0], outputs: vec![] },
        FrontRow { x: vec![-0.0, 1e-300], objectives: vec![0.25 + seed, 4.0], outputs: vec![] },
    ])
}

fn generation(k: u64) -> GenerationRecord {
    GenerationRecord {
        generation: k,
        evaluations: 100 * k,
        hypervolume: 0.1 * k as f64,
        elapsed_seconds: 0.5 * k as f64,
        front: front(k as f64 / 7.0),
    }
}

/// A checkpoint as the store sees one: bytes it keeps as they are (not UTF-8: a 0xFF and a 0),
/// then the generation.
fn checkpoint(k: u64) -> Vec<u8> {
    [&[0xff, 0x00, b'B', b'C'][..], &k.to_le_bytes(), &(-0.0f64).to_le_bytes()].concat()
}

fn checkpoint_generation(bytes: &[u8]) -> u64 {
    u64::from_le_bytes(bytes[4..12].try_into().unwrap())
}

async fn record(store: &Arc<dyn Store>, lease: &Lease, k: u64) -> Result<bool, StoreError> {
    store
        .record_generation(lease, &generation(k), &checkpoint(k), &progress_at(k))
        .await
        .map(|ack| ack.cancel_requested)
}

fn succeeded() -> Outcome {
    Outcome::Succeeded { result: json!({"front": [[-0.0, 0.1]], "generations": 10}) }
}

fn ids(jobs: &[Job]) -> Vec<Uuid> {
    jobs.iter().map(|j| j.id).collect()
}

fn assert_fenced<T: std::fmt::Debug>(result: Result<T, StoreError>, what: &str) {
    assert!(matches!(result, Err(StoreError::Fenced)), "{what}: expected Fenced, got {result:?}");
}

/// Attempts of one job, in order, never overlapped: each started when (or after) the previous
/// one ended, and only the last may still be open.
fn assert_sequential(attempts: &[AttemptRecord]) {
    for (i, pair) in attempts.windows(2).enumerate() {
        let ended = pair[0].ended_at.unwrap_or_else(|| panic!("attempt {} still open", i + 1));
        assert!(pair[1].started_at >= ended, "attempts overlap: {attempts:?}");
    }
    for (i, attempt) in attempts.iter().enumerate() {
        assert_eq!(attempt.attempt as usize, i + 1, "attempt numbers: {attempts:?}");
    }
}

// ---------------------------------------------------------------------------------------------
// Clients.

async fn create_get_and_list_with_cursor_and_status(store: Arc<dyn Store>) {
    let mut created = Vec::new();
    for i in 0..5 {
        let mut new = new_job();
        new.label = Some(format!("job {i}"));
        if i == 4 {
            new.run_document = RunDocument::Sweep(json!({"axes": [], "i": i}));
            new.layout = None;
            new.progress = CountProgress::start(12).into();
        }
        let progress = new.progress.clone();
        let job = create(&store, "acme", new).await;
        assert_eq!(job.status, JobStatus::Queued);
        assert_eq!(job.attempts, 0);
        assert_eq!(job.label.as_deref(), Some(format!("job {i}").as_str()));
        assert!(job.started_at.is_none() && job.finished_at.is_none());
        assert_eq!(job.progress, progress);
        created.push(job);
    }
    assert_eq!(job(&store, "acme", created[2].id).await, created[2]);
    assert_eq!(created[4].kind, JobKind::Sweep);
    assert!(store.tenant("acme").job(Uuid::new_v4()).await.unwrap().is_none());

    // Newest first, two a page, the cursor until the last page.
    let mut pages = Vec::new();
    let mut before = None;
    loop {
        let query = JobQuery { status: None, limit: 2, before };
        let (jobs, next) = store.tenant("acme").list_jobs(&query).await.unwrap();
        pages.push(ids(&jobs));
        match next {
            Some(cursor) => before = Some(cursor),
            None => break,
        }
    }
    let newest_first: Vec<Uuid> = created.iter().rev().map(|j| j.id).collect();
    assert_eq!(
        pages,
        vec![newest_first[..2].to_vec(), newest_first[2..4].to_vec(), vec![newest_first[4]]]
    );

    // The oldest is claimed: the status filter sees it running and the rest queued.
    let claimed = claim(&store, "w", LONG).await;
    assert_eq!(claimed.lease.job, created[0].id);
    let by_status = |status| {
        let store = store.clone();
        async move {
            let query = JobQuery { status: Some(status), limit: 100, before: None };
            ids(&store.tenant("acme").list_jobs(&query).await.unwrap().0)
        }
    };
    assert_eq!(by_status(JobStatus::Running).await, vec![created[0].id]);
    assert_eq!(by_status(JobStatus::Queued).await, newest_first[..4].to_vec());
    assert!(by_status(JobStatus::Succeeded).await.is_empty());
    // A page exactly as long as what is left has no next cursor.
    let query = JobQuery { status: None, limit: 5, before: None };
    assert_eq!(store.tenant("acme").list_jobs(&query).await.unwrap().1, None);
}

async fn documents_round_trip_exactly(store: Arc<dyn Store>) {
    let mut new = new_job();
    new.document =
        json!({"z": -0.0, "a": [0.1, 1e-300, 5e-324, f64::MAX, u64::MAX, -7], "s": "é\"\\"});
    let run_document = json!({"resolved": [-0.0, 1.0, 2.5e-10]});
    new.run_document = RunDocument::Optimization(run_document.clone());
    let document = new.document.clone();
    let id = create(&store, "acme", new).await.id;
    // As text, so -0.0 and every digit count (Value's == says -0.0 == 0.0).
    let stored = store.tenant("acme").document(id).await.unwrap().expect("the document");
    assert_eq!(stored.to_string(), document.to_string());
    let StoredRun { document: run, layout: stored_layout } =
        store.tenant("acme").run_document(id).await.unwrap().expect("run document");
    let RunDocument::Optimization(run) = run else { panic!("{run:?}") };
    assert_eq!(run.to_string(), run_document.to_string());
    assert_eq!(stored_layout, Some(layout()));
    let claimed = claim(&store, "w", LONG).await;
    let RunDocument::Optimization(claimed) = claimed.run_document else {
        panic!("not an optimisation")
    };
    assert_eq!(claimed.to_string(), run_document.to_string());
    assert!(store.tenant("acme").document(Uuid::new_v4()).await.unwrap().is_none());
}

/// A sweep's and an accuracy study's run documents and progress come back as they went in, to
/// the worker and to the client; neither has a layout.
async fn every_kind_round_trips_its_run_document_and_progress(store: Arc<dyn Store>) {
    let simulation = json!({"beam": {"length": 0.1}, "load": [-0.0, 5e-324]});
    let kinds = [
        (RunDocument::Sweep(json!({"axes": [{"pointer": "/beam/length"}]})), 12),
        (RunDocument::Accuracy(AccuracyRun { quick: true, simulation }), 1),
    ];
    for (run_document, total) in kinds {
        let kind = run_document.kind();
        let new = NewJob {
            run_document: run_document.clone(),
            layout: None,
            progress: CountProgress::start(total).into(),
            ..new_job()
        };
        let created = create(&store, "acme", new).await;
        assert_eq!(created.kind, kind);
        assert_eq!(created.progress, Progress::Count(CountProgress::start(total)));
        let stored = store.tenant("acme").run_document(created.id).await.unwrap().unwrap();
        assert_eq!(stored, StoredRun { document: run_document.clone(), layout: None });

        let claimed = claim(&store, "w", LONG).await;
        assert_eq!((claimed.job.id, &claimed.run_document), (created.id, &run_document));
        let done = CountProgress { done: total, failures: 1, total };
        store.record_progress(&claimed.lease, &done.into()).await.unwrap();
        assert_eq!(job(&store, "acme", created.id).await.progress, Progress::Count(done));
        store.finish(&claimed.lease, succeeded()).await.unwrap();
        // Not an optimisation: no generations, but the job is there.
        assert_eq!(store.tenant("acme").generations(created.id).await.unwrap(), Some(vec![]));
    }
}

async fn tenants_see_only_their_own_jobs(store: Arc<dyn Store>) {
    let theirs = create_for(&store, "acme").await;
    let ours = create_for(&store, "other").await;
    let id = theirs.id;
    assert!(store.tenant("other").job(id).await.unwrap().is_none());
    assert!(store.tenant("other").document(id).await.unwrap().is_none());
    assert!(store.tenant("other").run_document(id).await.unwrap().is_none());
    let all = JobQuery { status: None, limit: 100, before: None };
    assert_eq!(ids(&store.tenant("other").list_jobs(&all).await.unwrap().0), vec![ours.id]);
    assert_eq!(ids(&store.tenant("acme").list_jobs(&all).await.unwrap().0), vec![id]);
    assert_eq!(store.tenant("other").request_cancel(id).await.unwrap(), Change::NotFound);
    assert_eq!(job(&store, "acme", id).await.status, JobStatus::Queued);

    // Finished, it is still theirs alone.
    let lease = claim(&store, "w", LONG).await.lease;
    assert_eq!(lease.job, id);
    // Its generations and fronts too.
    record(&store, &lease, 1).await.unwrap();
    let other = store.tenant("other");
    assert!(other.generations(id).await.unwrap().is_none(), "not even an empty history");
    assert!(other.front(id, None).await.unwrap().is_none());
    assert!(other.front(id, Some(1)).await.unwrap().is_none());
    assert!(other.generations_after(id, 0, 10).await.unwrap().is_empty());
    assert_eq!(store.tenant("acme").generations(id).await.unwrap().map(|g| g.len()), Some(1));
    assert!(store.tenant("acme").front(id, Some(1)).await.unwrap().is_some());
    store.finish(&lease, succeeded()).await.unwrap();
    assert!(store.tenant("other").result(id).await.unwrap().is_none());
    assert!(store.tenant("acme").result(id).await.unwrap().is_some());
    assert_eq!(store.tenant("other").delete_job(id).await.unwrap(), Change::NotFound);
    assert_eq!(job(&store, "acme", id).await.status, JobStatus::Succeeded);
}

async fn idempotency_key_returns_the_job_or_refuses_another_body(store: Arc<dyn Store>) {
    let keyed = |hash: &str| {
        let mut new = new_job();
        new.idempotency = Some(("key-1".to_string(), hash.to_string()));
        new
    };
    let first = create(&store, "acme", keyed("body-a")).await;
    match store.tenant("acme").create_job(keyed("body-a")).await.unwrap() {
        Created::Existing(job) => assert_eq!(job.id, first.id),
        other => panic!("the same key and body: expected Existing, got {other:?}"),
    }
    assert!(matches!(
        store.tenant("acme").create_job(keyed("body-b")).await.unwrap(),
        Created::KeyReused
    ));
    // Keys belong to a tenant.
    let elsewhere = create(&store, "other", keyed("body-b")).await;
    assert_ne!(elsewhere.id, first.id);
    let all = JobQuery { status: None, limit: 100, before: None };
    assert_eq!(ids(&store.tenant("acme").list_jobs(&all).await.unwrap().0), vec![first.id]);
    // Still the same job once it runs.
    claim(&store, "w", LONG).await;
    match store.tenant("acme").create_job(keyed("body-a")).await.unwrap() {
        Created::Existing(job) => {
            assert_eq!((job.id, job.status), (first.id, JobStatus::Running))
        }
        other => panic!("expected Existing, got {other:?}"),
    }
}

async fn concurrent_submissions_with_one_key_create_one_job(store: Arc<dyn Store>) {
    let tasks: Vec<_> = (0..16)
        .map(|_| {
            let store = store.clone();
            tokio::spawn(async move {
                let mut new = new_job();
                new.idempotency = Some(("retry".to_string(), "same body".to_string()));
                store.tenant("acme").create_job(new).await.expect("create_job")
            })
        })
        .collect();
    let mut new = Vec::new();
    let mut existing = Vec::new();
    for task in tasks {
        match task.await.unwrap() {
            Created::New(job) => new.push(job.id),
            Created::Existing(job) => existing.push(job.id),
            other => panic!("expected New or Existing, got {other:?}"),
        }
    }
    assert_eq!(new.len(), 1, "one submission creates the job");
    assert!(existing.iter().all(|id| *id == new[0]), "the others get it");
    let all = JobQuery { status: None, limit: 100, before: None };
    assert_eq!(store.tenant("acme").list_jobs(&all).await.unwrap().0.len(), 1);
}

async fn queue_limit_counts_queued_jobs_of_the_tenant(store: Arc<dyn Store>) {
    let limited = || NewJob { max_queued: 2, ..new_job() };
    let first = create(&store, "acme", limited()).await;
    create(&store, "acme", limited()).await;
    assert!(matches!(
        store.tenant("acme").create_job(limited()).await.unwrap(),
        Created::QueueFull
    ));
    // Another tenant's queue is its own.
    create(&store, "other", limited()).await;
    // A running job no longer counts.
    assert_eq!(claim(&store, "w", LONG).await.lease.job, first.id);
    create(&store, "acme", limited()).await;
    assert!(matches!(
        store.tenant("acme").create_job(limited()).await.unwrap(),
        Created::QueueFull
    ));
}

async fn storage_quota_counts_the_tenants_projections_until_deleted(store: Arc<dyn Store>) {
    let sized = |bytes: u64| NewJob { projected_bytes: bytes, max_tenant_bytes: 100, ..new_job() };
    let first = create(&store, "acme", sized(60)).await;
    create(&store, "acme", sized(40)).await;
    // 60 + 40 + 1 is over 100, whatever the jobs' status.
    match store.tenant("acme").create_job(sized(1)).await.unwrap() {
        Created::OverQuota { stored } => assert_eq!(stored, 100),
        other => panic!("expected OverQuota, got {other:?}"),
    }
    assert_eq!(claim(&store, "w", LONG).await.lease.job, first.id, "running still counts");
    assert!(matches!(
        store.tenant("acme").create_job(sized(1)).await.unwrap(),
        Created::OverQuota { stored: 100 }
    ));
    // Another tenant's quota is its own; a deleted job frees its share.
    create(&store, "other", sized(100)).await;
    let second = create(&store, "acme", NewJob { max_tenant_bytes: 140, ..sized(40) }).await;
    store.tenant("acme").request_cancel(second.id).await.unwrap();
    let deleted = store.tenant("acme").delete_job(second.id).await.unwrap();
    assert!(matches!(deleted, Change::Done(_)), "{deleted:?}");
    create(&store, "acme", NewJob { max_tenant_bytes: 140, ..sized(40) }).await;
}

async fn concurrent_submissions_respect_the_queue_limit(store: Arc<dyn Store>) {
    let tasks: Vec<_> = (0..20)
        .map(|_| {
            let store = store.clone();
            tokio::spawn(async move {
                store
                    .tenant("acme")
                    .create_job(NewJob { max_queued: 5, ..new_job() })
                    .await
                    .unwrap()
            })
        })
        .collect();
    let mut accepted = 0;
    for task in tasks {
        match task.await.unwrap() {
            Created::New(_) => accepted += 1,
            Created::QueueFull => {}
            other => panic!("expected New or QueueFull, got {other:?}"),
        }
    }
    assert_eq!(accepted, 5);
    let queued = JobQuery { status: Some(JobStatus::Queued), limit: 100, before: None };
    assert_eq!(store.tenant("acme").list_jobs(&queued).await.unwrap().0.len(), 5);
}

// ---------------------------------------------------------------------------------------------
// Workers.

async fn claims_oldest_first_with_a_new_attempt(store: Arc<dyn Store>) {
    assert!(store.claim("w", LONG).await.unwrap().is_none(), "nothing to claim yet");
    let mut created = Vec::new();
    for tenant in ["acme", "other", "acme"] {
        created.push(create_for(&store, tenant).await);
    }
    for (i, expected) in created.iter().enumerate() {
        let worker = format!("worker-{i}");
        let claimed = claim(&store, &worker, LONG).await;
        assert_eq!(claimed.lease, Lease { job: expected.id, attempt: 1, worker });
        assert_eq!(claimed.job.status, JobStatus::Running);
        assert_eq!(claimed.job.attempts, 1);
        assert!(claimed.job.started_at.is_some());
        assert_eq!(claimed.run_document, new_job().run_document);
        assert!(claimed.checkpoint.is_none());
        assert_eq!(job(&store, &expected.tenant, expected.id).await, claimed.job);
        let attempts = store.attempts(expected.id).await.unwrap();
        assert_eq!(attempts.len(), 1);
        assert_eq!(attempts[0].worker, format!("worker-{i}"));
        assert!(attempts[0].ended_at.is_none() && attempts[0].outcome.is_none());
    }
    assert!(store.claim("w", LONG).await.unwrap().is_none(), "every job is running");
}

async fn concurrent_claimers_never_share_a_job(store: Arc<dyn Store>) {
    let mut created = HashSet::new();
    for _ in 0..60 {
        created.insert(create_for(&store, "acme").await.id);
    }
    let claimers: Vec<_> = (0..12)
        .map(|w| {
            let store = store.clone();
            tokio::spawn(async move {
                let mut mine = Vec::new();
                while let Some(claimed) = store.claim(&format!("w{w}"), LONG).await.unwrap() {
                    mine.push(claimed.lease);
                }
                mine
            })
        })
        .collect();
    let mut claimed = Vec::new();
    for claimer in claimers {
        claimed.extend(claimer.await.unwrap());
    }
    let distinct: HashSet<Uuid> = claimed.iter().map(|l| l.job).collect();
    assert_eq!(claimed.len(), 60, "one claim per job");
    assert_eq!(distinct, created);
    for lease in &claimed {
        assert_eq!(lease.attempt, 1);
        let attempts = store.attempts(lease.job).await.unwrap();
        assert_eq!(attempts.len(), 1);
        assert_eq!(attempts[0].worker, lease.worker);
    }
}

async fn takeover_fences_the_old_lease(store: Arc<dyn Store>) {
    let id = create_for(&store, "acme").await.id;
    let old = claim(&store, "old", SHORT).await.lease;
    // Until someone takes over, the lease still writes (expired or not).
    assert!(!record(&store, &old, 1).await.unwrap());
    outlive().await;
    let new = claim(&store, "new", LONG).await.lease;
    assert_eq!((new.job, new.attempt), (id, 2));

    assert_fenced(store.renew(&old, LONG).await, "renew");
    assert_fenced(record(&store, &old, 2).await, "record_generation");
    let late = progress_at(9).into();
    assert_fenced(store.record_progress(&old, &late).await, "record_progress");
    assert_fenced(store.finish(&old, succeeded()).await, "finish");
    assert_fenced(store.finish(&old, Outcome::Released).await, "release");
    // The right attempt with another worker's name is no lease either.
    let forged = Lease { worker: "old".to_string(), ..new.clone() };
    assert_fenced(store.renew(&forged, LONG).await, "forged renew");

    // Nothing of the old lease's late writes is stored.
    let stored: Vec<u64> = store
        .tenant("acme")
        .generations(id)
        .await
        .unwrap()
        .unwrap()
        .iter()
        .map(|g| g.generation)
        .collect();
    assert_eq!(stored, vec![1]);
    let current = job(&store, "acme", id).await;
    assert_eq!((current.status, current.attempts), (JobStatus::Running, 2));
    assert_eq!(current.progress, Progress::from(progress_at(1)));

    // The new lease works.
    store.renew(&new, LONG).await.unwrap();
    assert!(!record(&store, &new, 2).await.unwrap());
    store.finish(&new, succeeded()).await.unwrap();
    assert_eq!(job(&store, "acme", id).await.status, JobStatus::Succeeded);
    // After the end, even the lease that finished the job is fenced.
    assert_fenced(store.renew(&new, LONG).await, "renew after finish");
}

async fn expired_lease_is_reclaimed_and_resumes_from_the_checkpoint(store: Arc<dyn Store>) {
    let id = create_for(&store, "acme").await.id;
    let first = claim(&store, "a", SHORT).await.lease;
    record(&store, &first, 1).await.unwrap();
    record(&store, &first, 2).await.unwrap();
    // A live lease is not claimable.
    let other = create_for(&store, "acme").await.id;
    store.renew(&first, LONG).await.unwrap();
    assert_eq!(claim(&store, "b", LONG).await.lease.job, other);
    assert!(store.claim("b", LONG).await.unwrap().is_none());
    // Once it expires, the job is claimed again, from the checkpoint of generation 2.
    store.renew(&first, SHORT).await.unwrap();
    outlive().await;
    let again = claim(&store, "b", LONG).await;
    assert_eq!((again.lease.job, again.lease.attempt), (id, 2));
    assert_eq!(again.job.attempts, 2);
    assert_eq!(again.checkpoint.expect("the checkpoint"), checkpoint(2));
    let attempts = store.attempts(id).await.unwrap();
    assert_eq!(attempts.len(), 2);
    assert_eq!((attempts[0].worker.as_str(), attempts[1].worker.as_str()), ("a", "b"));
    assert_eq!(attempts[0].outcome.as_deref(), Some("lease expired"));
    assert!(attempts[1].ended_at.is_none());
    assert_sequential(&attempts);
    assert_eq!(job(&store, "acme", id).await.status, JobStatus::Running);
}

async fn expired_leases_count_towards_max_attempts(store: Arc<dyn Store>) {
    let id = create(&store, "acme", NewJob { max_attempts: 2, ..new_job() }).await.id;
    claim(&store, "a", SHORT).await;
    outlive().await;
    assert_eq!(claim(&store, "b", SHORT).await.lease.attempt, 2);
    outlive().await;
    // The second expiry is the second failure: the job ends, and nothing is left to claim.
    assert!(store.claim("c", LONG).await.unwrap().is_none());
    let failed = job(&store, "acme", id).await;
    assert_eq!(failed.status, JobStatus::Failed);
    assert!(failed.finished_at.is_some());
    assert!(failed.error.as_deref().unwrap_or("").contains("stopped responding"), "{failed:?}");
    let attempts = store.attempts(id).await.unwrap();
    let outcomes: Vec<_> = attempts.iter().map(|a| a.outcome.as_deref()).collect();
    assert_eq!(outcomes, vec![Some("lease expired"), Some("lease expired")]);
    assert_sequential(&attempts);
}

async fn failures_requeue_until_max_attempts(store: Arc<dyn Store>) {
    let id = create(&store, "acme", NewJob { max_attempts: 2, ..new_job() }).await.id;
    let first = claim(&store, "a", LONG).await.lease;
    store.finish(&first, Outcome::Failed { error: "boom".into() }).await.unwrap();
    let requeued = job(&store, "acme", id).await;
    assert_eq!(requeued.status, JobStatus::Queued);
    assert_eq!(requeued.error.as_deref(), Some("boom"));
    assert!(requeued.finished_at.is_none());

    let second = claim(&store, "b", LONG).await.lease;
    assert_eq!((second.job, second.attempt), (id, 2));
    store.finish(&second, Outcome::Failed { error: "boom again".into() }).await.unwrap();
    let failed = job(&store, "acme", id).await;
    assert_eq!(failed.status, JobStatus::Failed);
    assert_eq!(failed.error.as_deref(), Some("boom again"));
    assert!(failed.finished_at.is_some());
    assert!(store.claim("c", LONG).await.unwrap().is_none());
    let outcomes: Vec<_> =
        store.attempts(id).await.unwrap().into_iter().map(|a| a.outcome).collect();
    assert_eq!(outcomes, vec![Some("failed: boom".into()), Some("failed: boom again".into())]);
}

async fn released_job_is_queued_and_resumes(store: Arc<dyn Store>) {
    let id = create(&store, "acme", NewJob { max_attempts: 1, ..new_job() }).await.id;
    let first = claim(&store, "a", LONG).await.lease;
    record(&store, &first, 1).await.unwrap();
    store.finish(&first, Outcome::Released).await.unwrap();
    assert_eq!(job(&store, "acme", id).await.status, JobStatus::Queued);
    // A release is no failure: max_attempts 1 still gets its second claim.
    let again = claim(&store, "b", LONG).await;
    assert_eq!(again.lease.attempt, 2);
    assert_eq!(again.checkpoint.expect("checkpoint"), checkpoint(1));
    let attempts = store.attempts(id).await.unwrap();
    assert_eq!(attempts[0].outcome.as_deref(), Some("released"));
    assert_sequential(&attempts);
}

async fn cancel_queued_running_and_finished(store: Arc<dyn Store>) {
    // Queued: cancelled at once, never claimed.
    let queued = create_for(&store, "acme").await.id;
    match store.tenant("acme").request_cancel(queued).await.unwrap() {
        Change::Done(job) => {
            assert_eq!(job.status, JobStatus::Cancelled);
            assert!(job.finished_at.is_some());
        }
        other => panic!("expected Done, got {other:?}"),
    }
    assert!(store.claim("w", LONG).await.unwrap().is_none());
    assert_eq!(
        store.tenant("acme").request_cancel(queued).await.unwrap(),
        Change::Conflict(JobStatus::Cancelled)
    );

    // Running: the worker hears of it on its next write and ends the job.
    let running = create_for(&store, "acme").await.id;
    let lease = claim(&store, "w", LONG).await.lease;
    assert!(!store.renew(&lease, LONG).await.unwrap().cancel_requested);
    match store.tenant("acme").request_cancel(running).await.unwrap() {
        Change::Done(job) => assert_eq!(job.status, JobStatus::Running),
        other => panic!("expected Done, got {other:?}"),
    }
    assert!(store.renew(&lease, LONG).await.unwrap().cancel_requested);
    assert!(record(&store, &lease, 1).await.unwrap(), "record_generation acks the cancel");
    let ack = store.record_progress(&lease, &progress_at(1).into()).await.unwrap();
    assert!(ack.cancel_requested);
    let partial = json!({"front": [[0.5, -0.0]], "cancelled": true});
    store.finish(&lease, Outcome::Cancelled { result: Some(partial.clone()) }).await.unwrap();
    assert_eq!(job(&store, "acme", running).await.status, JobStatus::Cancelled);
    let stored = store.tenant("acme").result(running).await.unwrap().expect("the partial result");
    assert_eq!(stored.to_string(), partial.to_string());

    // Succeeded: nothing to cancel.
    let done = create_for(&store, "acme").await.id;
    let lease = claim(&store, "w", LONG).await.lease;
    store.finish(&lease, succeeded()).await.unwrap();
    assert_eq!(
        store.tenant("acme").request_cancel(done).await.unwrap(),
        Change::Conflict(JobStatus::Succeeded)
    );
    assert_eq!(
        store.tenant("acme").request_cancel(Uuid::new_v4()).await.unwrap(),
        Change::NotFound
    );
}

async fn cancel_requested_before_release_ends_the_job_at_the_next_claim(store: Arc<dyn Store>) {
    let id = create_for(&store, "acme").await.id;
    let lease = claim(&store, "w", LONG).await.lease;
    store.tenant("acme").request_cancel(id).await.unwrap();
    store.finish(&lease, Outcome::Released).await.unwrap();
    assert!(store.claim("w", LONG).await.unwrap().is_none());
    let cancelled = job(&store, "acme", id).await;
    assert_eq!(cancelled.status, JobStatus::Cancelled);
    assert!(cancelled.finished_at.is_some());
}

async fn delete_only_finished_jobs_and_everything_stored(store: Arc<dyn Store>) {
    let id = create_for(&store, "acme").await.id;
    assert_eq!(
        store.tenant("acme").delete_job(id).await.unwrap(),
        Change::Conflict(JobStatus::Queued)
    );
    let lease = claim(&store, "w", LONG).await.lease;
    record(&store, &lease, 1).await.unwrap();
    assert_eq!(
        store.tenant("acme").delete_job(id).await.unwrap(),
        Change::Conflict(JobStatus::Running)
    );
    store.finish(&lease, succeeded()).await.unwrap();
    match store.tenant("acme").delete_job(id).await.unwrap() {
        Change::Done(job) => assert_eq!((job.id, job.status), (id, JobStatus::Succeeded)),
        other => panic!("expected Done, got {other:?}"),
    }
    assert!(store.tenant("acme").job(id).await.unwrap().is_none());
    assert!(store.tenant("acme").document(id).await.unwrap().is_none());
    assert!(store.tenant("acme").generations(id).await.unwrap().is_none());
    assert!(store.tenant("acme").front(id, None).await.unwrap().is_none());
    assert!(store.attempts(id).await.unwrap().is_empty());
    assert_eq!(store.tenant("acme").delete_job(id).await.unwrap(), Change::NotFound);
    assert_fenced(store.renew(&lease, LONG).await, "renew of a deleted job");
}

async fn succeeded_job_keeps_its_result(store: Arc<dyn Store>) {
    let id = create_for(&store, "acme").await.id;
    assert!(store.tenant("acme").result(id).await.unwrap().is_none());
    let lease = claim(&store, "w", LONG).await.lease;
    store.finish(&lease, succeeded()).await.unwrap();
    let done = job(&store, "acme", id).await;
    assert_eq!(done.status, JobStatus::Succeeded);
    assert!(done.finished_at.is_some() && done.error.is_none());
    let result = store.tenant("acme").result(id).await.unwrap().expect("the result");
    let Outcome::Succeeded { result: expected } = succeeded() else { unreachable!() };
    assert_eq!(result.to_string(), expected.to_string());
    let attempts = store.attempts(id).await.unwrap();
    assert_eq!(attempts.len(), 1);
    assert_eq!(attempts[0].outcome.as_deref(), Some("succeeded"));
    assert!(attempts[0].ended_at.unwrap() >= attempts[0].started_at);
}

async fn record_generation_round_trips_front_checkpoint_and_progress(store: Arc<dyn Store>) {
    let id = create_for(&store, "acme").await.id;
    let lease = claim(&store, "w", LONG).await.lease;
    let tricky = GenerationRecord {
        generation: 1,
        evaluations: 100,
        hypervolume: 0.123_456_789_012_345_67,
        elapsed_seconds: 1.0 / 3.0,
        front: FrontMatrix::new(vec![
            FrontRow {
                x: vec![-0.0, 5e-324, f64::MAX],
                objectives: vec![0.1, -1e-300],
                outputs: vec![1.5, -0.0, 45.0],
            },
            FrontRow {
                x: vec![1.0 / 3.0, f64::MIN_POSITIVE, -2.5],
                objectives: vec![0.3, 7.0],
                outputs: vec![5e-324, 2.0, -90.0],
            },
        ]),
    };
    let state = checkpoint(1);
    let progress = OptimizationProgress {
        hypervolume: Some(0.123_456_789_012_345_67),
        failures: 3,
        ..progress_at(1)
    };
    let ack = store.record_generation(&lease, &tricky, &state, &progress).await.unwrap();
    assert!(!ack.cancel_requested);

    let bits = |g: &GenerationRecord| -> Vec<u64> {
        let rows = g.front.rows.iter();
        rows.flat_map(|r| {
            let numbers = r.x.iter().chain(&r.objectives).chain(&r.outputs);
            numbers.map(|v| v.to_bits()).collect::<Vec<_>>()
        })
        .chain([g.hypervolume.to_bits(), g.elapsed_seconds.to_bits()])
        .collect()
    };
    let latest = store.tenant("acme").front(id, None).await.unwrap().expect("the latest front");
    assert_eq!(latest, tricky);
    assert_eq!(bits(&latest), bits(&tricky));
    assert_eq!(
        bits(&store.tenant("acme").front(id, Some(1)).await.unwrap().unwrap()),
        bits(&tricky)
    );
    assert!(store.tenant("acme").front(id, Some(2)).await.unwrap().is_none());
    let summaries = store.tenant("acme").generations(id).await.unwrap().expect("the job");
    assert_eq!(summaries.len(), 1);
    assert_eq!(
        (summaries[0].generation, summaries[0].evaluations, summaries[0].front_size),
        (1, 100, 2)
    );
    assert_eq!(summaries[0].hypervolume.to_bits(), tricky.hypervolume.to_bits());
    assert_eq!(summaries[0].elapsed_seconds.to_bits(), tricky.elapsed_seconds.to_bits());
    let stored = job(&store, "acme", id).await.progress;
    assert_eq!(stored, Progress::Optimization(progress));
    let Progress::Optimization(stored) = stored else { unreachable!() };
    assert_eq!(stored.hypervolume.map(f64::to_bits), progress.hypervolume.map(f64::to_bits));
    // The checkpoint comes back, to the bit, to whoever claims next.
    store.finish(&lease, Outcome::Released).await.unwrap();
    let resumed = claim(&store, "w", LONG).await.checkpoint.expect("the checkpoint");
    assert_eq!(resumed, state);
}

/// The designs `window` of a drifting front, with NaN payloads, -0.0 and infinities among them.
fn drifting_front(window: std::ops::Range<u64>) -> FrontMatrix {
    let design = |s: u64| FrontRow {
        x: vec![s as f64 / 3.0, -0.0, f64::from_bits(0x7ff8_0000_0000_0000 | s)],
        objectives: vec![s as f64, f64::INFINITY],
        outputs: vec![-(s as f64) * 1e-300, 5e-324],
    };
    FrontMatrix::new(window.map(design).collect())
}

fn front_bits(front: &FrontMatrix) -> Vec<u64> {
    let numbers = |r: &FrontRow| -> Vec<u64> {
        r.x.iter().chain(&r.objectives).chain(&r.outputs).map(|v| v.to_bits()).collect()
    };
    front.rows.iter().flat_map(numbers).collect()
}

/// Fronts that drift as an optimiser's do (each generation drops two designs and brings two
/// new ones, and once jumps to new designs altogether), stored by two workers in turn: every
/// generation comes back bit for bit, alone, as the latest, and in pages.
async fn drifting_fronts_come_back_bit_for_bit_across_keyframes_and_takeovers(
    store: Arc<dyn Store>,
) {
    const GENERATIONS: u64 = 30;
    let window = |k: u64| {
        let start = 2 * k + if k >= 13 { 1000 } else { 0 };
        start..start + 20
    };
    let id = create_for(&store, "acme").await.id;
    let mut lease = claim(&store, "w1", LONG).await.lease;
    for k in 1..=GENERATIONS {
        if k == 16 {
            store.finish(&lease, Outcome::Released).await.unwrap();
            lease = claim(&store, "w2", LONG).await.lease;
        }
        let record = GenerationRecord { front: drifting_front(window(k)), ..generation(k) };
        let state = checkpoint(k);
        store.record_generation(&lease, &record, &state, &progress_at(k)).await.unwrap();
    }
    let tenant = store.tenant("acme");
    for k in 1..=GENERATIONS {
        let stored = tenant.front(id, Some(k)).await.unwrap().expect("the generation");
        assert_eq!(stored.generation, k);
        assert_eq!(front_bits(&stored.front), front_bits(&drifting_front(window(k))), "{k}");
    }
    let latest = tenant.front(id, None).await.unwrap().expect("the latest");
    assert_eq!(front_bits(&latest.front), front_bits(&drifting_front(window(GENERATIONS))));
    let mut after = 0;
    loop {
        let page = tenant.generations_after(id, after, 7).await.unwrap();
        let Some(last) = page.last() else { break };
        for record in &page {
            let expected = drifting_front(window(record.generation));
            assert_eq!(front_bits(&record.front), front_bits(&expected), "{}", record.generation);
        }
        after = last.generation;
    }
    assert_eq!(after, GENERATIONS);
}

/// A worker that fell behind stores the generations queued up in one write: they read back as
/// if stored one by one (fronts bit for bit, deltas after each other across keyframes), the
/// checkpoint is the last one, and a batch holding a generation already stored is refused whole.
async fn generations_stored_together_read_as_stored_one_by_one(store: Arc<dyn Store>) {
    const GENERATIONS: u64 = 30;
    let window = |k: u64| 2 * k..2 * k + 20;
    let record_of = |k: u64| GenerationRecord { front: drifting_front(window(k)), ..generation(k) };
    let one_by_one = create_for(&store, "acme").await.id;
    let lease = claim(&store, "w1", LONG).await.lease;
    for k in 1..=GENERATIONS {
        let state = checkpoint(k);
        store.record_generation(&lease, &record_of(k), &state, &progress_at(k)).await.unwrap();
    }
    let together = create_for(&store, "acme").await.id;
    let lease = claim(&store, "w2", LONG).await.lease;
    let mut next = 1;
    for size in [1, 3, 7, 2, 9, 8] {
        let records: Vec<_> = (next..next + size).map(record_of).collect();
        let last = next + size - 1;
        let state = checkpoint(last);
        store.record_generations(&lease, &records, &state, &progress_at(last)).await.unwrap();
        next += size;
    }
    assert_eq!(next, GENERATIONS + 1);
    let tenant = store.tenant("acme");
    let summaries_of_together = tenant.generations(together).await.unwrap().unwrap();
    assert_eq!(summaries_of_together, tenant.generations(one_by_one).await.unwrap().unwrap());
    for k in 1..=GENERATIONS {
        let stored = tenant.front(together, Some(k)).await.unwrap().expect("the generation");
        assert_eq!(front_bits(&stored.front), front_bits(&drifting_front(window(k))), "{k}");
    }
    let records = vec![record_of(GENERATIONS + 1), record_of(GENERATIONS)];
    let state = checkpoint(99);
    let again = store.record_generations(&lease, &records, &state, &progress_at(99)).await;
    assert!(matches!(again, Err(StoreError::Conflict(_))), "{again:?}");
    let kept = tenant.generations(together).await.unwrap().unwrap();
    assert_eq!(kept.len() as u64, GENERATIONS, "nothing of it kept");
    store.finish(&lease, Outcome::Released).await.unwrap();
    let resumed = claim(&store, "w2", LONG).await;
    assert_eq!(resumed.job.id, together);
    assert_eq!(resumed.checkpoint.unwrap(), checkpoint(GENERATIONS));
}

async fn a_generation_is_stored_once(store: Arc<dyn Store>) {
    let id = create_for(&store, "acme").await.id;
    let lease = claim(&store, "w", LONG).await.lease;
    record(&store, &lease, 1).await.unwrap();
    let again =
        store.record_generation(&lease, &generation(1), &checkpoint(7), &progress_at(7)).await;
    assert!(matches!(again, Err(StoreError::Conflict(_))), "{again:?}");
    // Refused as a whole: neither the checkpoint nor the progress of the duplicate was kept.
    assert_eq!(store.tenant("acme").generations(id).await.unwrap().map(|g| g.len()), Some(1));
    assert_eq!(job(&store, "acme", id).await.progress, Progress::from(progress_at(1)));
    store.finish(&lease, Outcome::Released).await.unwrap();
    let resumed = claim(&store, "w", LONG).await.checkpoint.unwrap();
    assert_eq!(resumed, checkpoint(1));
}

async fn generations_after_pages_in_order(store: Arc<dyn Store>) {
    let id = create_for(&store, "acme").await.id;
    let lease = claim(&store, "w", LONG).await.lease;
    for k in 1..=5 {
        record(&store, &lease, k).await.unwrap();
    }
    let numbers = |records: Vec<GenerationRecord>| -> Vec<u64> {
        records.iter().map(|r| r.generation).collect()
    };
    assert_eq!(
        numbers(store.tenant("acme").generations_after(id, 2, 2).await.unwrap()),
        vec![3, 4]
    );
    assert_eq!(
        numbers(store.tenant("acme").generations_after(id, 0, 100).await.unwrap()),
        vec![1, 2, 3, 4, 5]
    );
    assert!(store.tenant("acme").generations_after(id, 5, 100).await.unwrap().is_empty());
    assert_eq!(
        store.tenant("acme").generations_after(id, 3, 1).await.unwrap(),
        vec![generation(4)]
    );
    assert_eq!(store.tenant("acme").front(id, None).await.unwrap().unwrap().generation, 5);
    assert!(store
        .tenant("acme")
        .generations_after(Uuid::new_v4(), 0, 100)
        .await
        .unwrap()
        .is_empty());
}

/// Waits (at most 30 s, else fails) until `changes` names `id`.
async fn woken_for(changes: &mut tokio::sync::broadcast::Receiver<Uuid>, id: Uuid, what: &str) {
    let wait = async {
        loop {
            match changes.recv().await {
                Ok(changed) if changed == id => return,
                Ok(_) | Err(tokio::sync::broadcast::error::RecvError::Lagged(_)) => {}
                Err(closed) => panic!("{what}: changes closed: {closed}"),
            }
        }
    };
    tokio::time::timeout(Duration::from_secs(30), wait)
        .await
        .unwrap_or_else(|_| panic!("{what}: no wake-up for the job"));
}

async fn changes_wake_on_writes(store: Arc<dyn Store>) {
    let mut changes = store.changes();
    let id = create_for(&store, "acme").await.id;
    woken_for(&mut changes, id, "create").await;
    let lease = claim(&store, "w", LONG).await.lease;
    woken_for(&mut changes, id, "claim").await;
    record(&store, &lease, 1).await.unwrap();
    woken_for(&mut changes, id, "record_generation").await;
    store.record_progress(&lease, &progress_at(1).into()).await.unwrap();
    woken_for(&mut changes, id, "record_progress").await;
    store.tenant("acme").request_cancel(id).await.unwrap();
    woken_for(&mut changes, id, "request_cancel").await;
    store.finish(&lease, Outcome::Cancelled { result: None }).await.unwrap();
    woken_for(&mut changes, id, "finish").await;
    store.tenant("acme").delete_job(id).await.unwrap();
    woken_for(&mut changes, id, "delete").await;
}

async fn counts_jobs_by_status_and_live_leases(store: Arc<dyn Store>) {
    for _ in 0..3 {
        create_for(&store, "acme").await;
    }
    let done = claim(&store, "w", LONG).await.lease;
    store.finish(&done, succeeded()).await.unwrap();
    claim(&store, "w", LONG).await;
    let counts = store.counts().await.unwrap();
    let count = |status| counts.by_status.iter().find(|(s, _)| *s == status).map_or(0, |c| c.1);
    assert_eq!(count(JobStatus::Queued), 1);
    assert_eq!(count(JobStatus::Running), 1);
    assert_eq!(count(JobStatus::Succeeded), 1);
    assert_eq!(count(JobStatus::Failed), 0);
    assert_eq!(counts.active_leases, 1);
    store.ready().await.unwrap();
}

// ---------------------------------------------------------------------------------------------
// Workers dying and pausing, at the store level: a SIGKILLed worker is one that stops writing
// and whose lease runs out; a SIGSTOPped one comes back after that and tries to go on.

/// One simulated worker: claims, runs `generations` generations recording each, finishes; a
/// worker told to die stops after recording `die_after` generations of its first job, leaving
/// the lease to expire.
async fn simulated_worker(
    store: Arc<dyn Store>,
    name: String,
    generations: u64,
    die_after: Option<u64>,
) -> Vec<Lease> {
    let mut leases = Vec::new();
    loop {
        let lease_time = if die_after.is_some() { SHORT } else { LONG };
        let Some(claimed) = store.claim(&name, lease_time).await.unwrap() else {
            return leases;
        };
        leases.push(claimed.lease.clone());
        let start = claimed.checkpoint.as_deref().map_or(0, checkpoint_generation);
        for k in start + 1..=generations {
            if die_after.is_some_and(|n| k > n) {
                return leases; // killed: no more writes, the lease runs out
            }
            record(&store, &claimed.lease, k).await.expect("a live lease records");
            tokio::task::yield_now().await;
        }
        store.finish(&claimed.lease, succeeded()).await.expect("a live lease finishes");
    }
}

async fn killed_workers_jobs_are_finished_by_the_others_exactly_once(store: Arc<dyn Store>) {
    let mut created = Vec::new();
    for _ in 0..12 {
        created.push(create_for(&store, "acme").await.id);
    }
    // The doomed worker claims first, so it surely holds a job when it dies.
    let doomed = simulated_worker(store.clone(), "doomed".into(), 5, Some(2)).await;
    assert_eq!(doomed.len(), 1);
    outlive().await;
    let survivors: Vec<_> = (0..3)
        .map(|w| tokio::spawn(simulated_worker(store.clone(), format!("w{w}"), 5, None)))
        .collect();
    let mut leases = doomed.clone();
    for survivor in survivors {
        leases.extend(survivor.await.unwrap());
    }
    for id in &created {
        let done = job(&store, "acme", *id).await;
        assert_eq!(done.status, JobStatus::Succeeded, "{done:?}");
        let numbers: Vec<u64> = store
            .tenant("acme")
            .generations(*id)
            .await
            .unwrap()
            .expect("the job")
            .iter()
            .map(|g| g.generation)
            .collect();
        assert_eq!(numbers, vec![1, 2, 3, 4, 5], "each generation stored once");
        let attempts = store.attempts(*id).await.unwrap();
        assert_sequential(&attempts);
        let succeeded: Vec<_> =
            attempts.iter().filter(|a| a.outcome.as_deref() == Some("succeeded")).collect();
        assert_eq!(succeeded.len(), 1, "succeeded exactly once: {attempts:?}");
    }
    let killed = &doomed[0];
    let attempts = store.attempts(killed.job).await.unwrap();
    assert_eq!(attempts.len(), 2);
    assert_eq!(attempts[0].outcome.as_deref(), Some("lease expired"));
    assert_eq!(attempts[0].worker, "doomed");
    assert_eq!(leases.len(), 13, "12 jobs, one of them twice");
}

async fn paused_workers_late_writes_are_refused(store: Arc<dyn Store>) {
    let id = create_for(&store, "acme").await.id;
    let paused = claim(&store, "paused", SHORT).await.lease;
    record(&store, &paused, 1).await.unwrap();
    // Paused past its lease: another worker takes over and goes on from generation 1.
    outlive().await;
    let taker = claim(&store, "taker", LONG).await;
    assert_eq!(checkpoint_generation(&taker.checkpoint.unwrap()), 1);
    record(&store, &taker.lease, 2).await.unwrap();
    // Resumed, the paused worker tries to go on where it was.
    assert_fenced(store.renew(&paused, LONG).await, "late heartbeat");
    assert_fenced(record(&store, &paused, 2).await, "late generation");
    assert_fenced(store.finish(&paused, succeeded()).await, "late finish");
    store.finish(&taker.lease, succeeded()).await.unwrap();
    let numbers: Vec<u64> = store
        .tenant("acme")
        .generations(id)
        .await
        .unwrap()
        .unwrap()
        .iter()
        .map(|g| g.generation)
        .collect();
    assert_eq!(numbers, vec![1, 2]);
    let attempts = store.attempts(id).await.unwrap();
    assert_sequential(&attempts);
    let outcomes: Vec<_> = attempts.iter().map(|a| a.outcome.as_deref()).collect();
    assert_eq!(outcomes, vec![Some("lease expired"), Some("succeeded")]);
}

// ---------------------------------------------------------------------------------------------
// PostgreSQL only: several nodes on one database, and the listener's reconnection.

mod postgres_only {
    use super::*;

    /// Two stores on one database are two nodes: a write through one wakes the other, and
    /// claimers on both never share a job.
    #[tokio::test(flavor = "multi_thread", worker_threads = 4)]
    async fn two_nodes_share_jobs_and_changes() {
        let Some(backend) = Backend::postgres("two_nodes_share_jobs_and_changes").await else {
            return;
        };
        let first = backend.store.clone();
        let second = store::open(&backend.url).await.expect("a second node");
        let mut changes = second.changes();
        let id = create_for(&first, "acme").await.id;
        woken_for(&mut changes, id, "a job created on the other node").await;
        assert_eq!(job(&second, "acme", id).await.id, id);

        for _ in 0..39 {
            create_for(&first, "acme").await;
        }
        let claimers: Vec<_> = (0..8)
            .map(|w| {
                let store = if w % 2 == 0 { first.clone() } else { second.clone() };
                tokio::spawn(async move {
                    let mut mine = Vec::new();
                    while let Some(claimed) = store.claim(&format!("w{w}"), LONG).await.unwrap() {
                        mine.push(claimed.lease.job);
                    }
                    mine
                })
            })
            .collect();
        let mut claimed = Vec::new();
        for claimer in claimers {
            claimed.extend(claimer.await.unwrap());
        }
        let distinct: HashSet<Uuid> = claimed.iter().copied().collect();
        assert_eq!((claimed.len(), distinct.len()), (40, 40));
    }

    /// When the listening connection dies, the store reconnects and says "anything may have
    /// changed" ([`ANY_JOB`]); notifications flow again afterwards.
    #[tokio::test(flavor = "multi_thread", worker_threads = 4)]
    async fn listener_reconnects_and_wakes_everyone() {
        let Some(backend) = Backend::postgres("listener_reconnects_and_wakes_everyone").await
        else {
            return;
        };
        let store = backend.store.clone();
        let mut changes = store.changes();
        let database = backend.url.rsplit_once('/').unwrap().1.to_string();
        let mut admin = sqlx::PgConnection::connect(&admin_url()).await.unwrap();
        let terminated: Vec<bool> = sqlx::query_scalar(
            "SELECT pg_terminate_backend(pid) FROM pg_stat_activity \
             WHERE application_name = $1 AND datname = $2",
        )
        .bind(store::postgres::LISTENER_APPLICATION)
        .bind(&database)
        .fetch_all(&mut admin)
        .await
        .unwrap();
        assert_eq!(terminated, vec![true], "one listening connection");
        woken_for(&mut changes, ANY_JOB, "after the reconnect").await;
        let id = create_for(&store, "acme").await.id;
        woken_for(&mut changes, id, "a write after the reconnect").await;
    }
}

/// A database that cannot be reached is named in the error, without the password.
#[tokio::test]
async fn unreachable_postgres_is_named_without_password() {
    let error = match store::open("postgres://ann:s3cret@127.0.0.1:1/jobs").await {
        Ok(_) => panic!("nothing listens on port 1"),
        Err(error) => error.to_string(),
    };
    assert!(error.contains("postgres://ann@127.0.0.1:1/jobs"), "{error}");
    assert!(!error.contains("s3cret"), "{error}");
}

async fn summaries_after_read_only_newer_generations(store: Arc<dyn Store>) {
    let id = create_for(&store, "acme").await.id;
    let lease = claim(&store, "w", LONG).await.lease;
    for k in 1..=4 {
        record(&store, &lease, k).await.unwrap();
    }
    let numbers = |after: u64| {
        let store = store.clone();
        async move {
            let summaries = store.tenant("acme").summaries_after(id, after).await.unwrap();
            summaries.iter().map(|s| s.generation).collect::<Vec<u64>>()
        }
    };
    assert_eq!(numbers(0).await, vec![1, 2, 3, 4]);
    assert_eq!(numbers(2).await, vec![3, 4]);
    assert!(numbers(4).await.is_empty());
    // The same rows as the whole history, from where the reader stopped.
    let all = store.tenant("acme").generations(id).await.unwrap().expect("the job");
    assert_eq!(store.tenant("acme").summaries_after(id, 3).await.unwrap(), all[3..]);
    assert!(store.tenant("other").summaries_after(id, 0).await.unwrap().is_empty());
}
