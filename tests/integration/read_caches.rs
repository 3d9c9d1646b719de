//! The API's caches of what reads answer, against answers built afresh: the application runs in
//! this process without workers, and the test stores a job's generations itself, as a worker
//! would, so that it knows what each read should see.

use std::sync::Arc;
use std::time::Duration;

use beamopt::http::{AppState, GenerationHistories, ServiceLimits};
use beamopt::store::{
    Claimed, FrontMatrix, FrontRow, GenerationRecord, Lease, OptimizationProgress, Outcome, Store,
};
use serde_json::{json, Value};
use uuid::Uuid;

use crate::support::common::{small_problem, temp_dir};
use crate::support::server::{app_state, client, serve_app as serve};

async fn state(name: &str) -> AppState {
    app_state(&temp_dir(name), "alice a-token\nbob b-token\n", ServiceLimits::default()).await
}

async fn get(base: &str, path: &str, token: &str) -> (u16, Vec<u8>) {
    let response = client().get(format!("{base}{path}")).bearer_auth(token).send().await.unwrap();
    (response.status().as_u16(), response.bytes().await.unwrap().to_vec())
}

async fn submit(base: &str, token: &str) -> Uuid {
    let response = client()
        .post(format!("{base}/v1/jobs"))
        .bearer_auth(token)
        .json(&small_problem(8, 50))
        .send()
        .await
        .unwrap();
    assert_eq!(response.status(), 202);
    let job: Value = response.json().await.unwrap();
    job["id"].as_str().unwrap().parse().unwrap()
}

/// Stores generation `k` of the claimed job, as a worker does.
async fn record(store: &Arc<dyn Store>, lease: &Lease, k: u64) {
    let front = FrontMatrix::new(vec![FrontRow {
        x: vec![0.1 * k as f64, 1.0 / 3.0],
        objectives: vec![0.5, 2.0 / k as f64],
        // A tip stored with the front: reading it simulates nothing.
        outputs: vec![1.0, 0.25 * k as f64, 10.0],
    }]);
    let record = GenerationRecord {
        generation: k,
        evaluations: 8 * k,
        hypervolume: 1.0 - 1.0 / (k as f64 + 0.7),
        elapsed_seconds: 0.1 * k as f64 + 1e-9,
        front,
    };
    let progress = OptimizationProgress { generation: k, ..OptimizationProgress::start(Some(50)) };
    store
        .record_generation(
            lease,
            &record,
            json!({"generation": k}).to_string().as_bytes(),
            &progress,
        )
        .await
        .unwrap();
}

/// The generations a cached answer lists, as read afresh (with the cache off) and as the
/// cached service answers them: equal bytes, after each new generation, and never for another
/// tenant.
#[tokio::test(flavor = "multi_thread")]
async fn cached_generations_are_the_fresh_ones_grow_and_stay_with_their_tenant() {
    let cached_state = state("generation-histories").await;
    let store = cached_state.store.clone();
    let histories = cached_state.generation_histories.clone();
    let uncached = GenerationHistories::default();
    uncached.set_enabled(false);
    let fresh_state = AppState { generation_histories: Arc::new(uncached), ..cached_state.clone() };
    let (cached, fresh) = (serve(cached_state).await, serve(fresh_state).await);

    let id = submit(&cached, "a-token").await;
    let path = format!("/v1/jobs/{id}/generations");
    let (status, none_yet) = get(&cached, &path, "a-token").await;
    assert_eq!((status, &none_yet[..]), (200, &b"[]"[..]));
    let Claimed { lease, .. } =
        store.claim("test-worker", Duration::from_secs(60)).await.unwrap().unwrap();
    assert_eq!(lease.job, id);

    let mut answers: Vec<Vec<u8>> = Vec::new();
    for (from, to) in [(1, 2), (3, 3), (4, 7)] {
        for k in from..=to {
            record(&store, &lease, k).await;
        }
        let (status, answer) = get(&cached, &path, "a-token").await;
        assert_eq!(status, 200);
        let (_, afresh) = get(&fresh, &path, "a-token").await;
        assert_eq!(
            String::from_utf8_lossy(&answer),
            String::from_utf8_lossy(&afresh),
            "through generation {to}"
        );
        let listed: Vec<Value> = serde_json::from_slice(&answer).unwrap();
        assert_eq!(listed.len() as u64, to);
        assert_eq!(listed.last().unwrap()["generation"], to);
        // Read again without a new generation: the same bytes, from the cache alone.
        assert_eq!(get(&cached, &path, "a-token").await.1, answer);
        answers.push(answer);
    }
    assert!(answers.windows(2).all(|pair| pair[0].len() < pair[1].len()), "it grows");
    assert!(histories.bytes() >= answers.last().unwrap().len() - 1);

    // Cached for alice, still no job of bob's; the CSV lists the same generations.
    let (status, body) = get(&cached, &path, "b-token").await;
    assert_eq!(status, 404, "{}", String::from_utf8_lossy(&body));
    let (status, _) = get(&cached, &format!("{path}.csv"), "b-token").await;
    assert_eq!(status, 404);
    let (status, csv) = get(&cached, &format!("{path}.csv"), "a-token").await;
    assert_eq!(status, 200);
    assert_eq!(String::from_utf8(csv).unwrap().lines().count(), 1 + 7, "a header and 7 rows");

    // Another job of alice's has a history of its own.
    let other = submit(&cached, "a-token").await;
    let (_, other_history) =
        get(&cached, &format!("/v1/jobs/{other}/generations"), "a-token").await;
    assert_eq!(other_history, b"[]");
}

fn generation_of(body: &[u8]) -> u64 {
    let front: Value = serde_json::from_slice(body).unwrap();
    front["generation"].as_u64().unwrap()
}

/// A running job's latest front may be the one built before while the new one builds, and says
/// so in its `generation`; the new one follows. A generation asked for by number, and a finished
/// job's latest, are always that one.
#[tokio::test(flavor = "multi_thread")]
async fn a_running_jobs_front_names_its_generation_and_a_finished_jobs_is_the_last() {
    let state = state("front-bodies").await;
    let store = state.store.clone();
    let base = serve(state).await;
    let id = submit(&base, "a-token").await;
    let Claimed { lease, .. } =
        store.claim("test-worker", Duration::from_secs(60)).await.unwrap().unwrap();
    let front = format!("/v1/jobs/{id}/front");

    record(&store, &lease, 1).await;
    let (status, first) = get(&base, &front, "a-token").await;
    assert_eq!(status, 200, "{}", String::from_utf8_lossy(&first));
    assert_eq!(generation_of(&first), 1, "nothing built before: the reader waits for it");

    record(&store, &lease, 2).await;
    let (_, meanwhile) = get(&base, &front, "a-token").await;
    match generation_of(&meanwhile) {
        1 => assert_eq!(meanwhile, first, "generation 1's body while 2's builds"),
        2 => {}
        other => panic!("generation {other} of 2"),
    }
    let deadline = std::time::Instant::now() + Duration::from_secs(30);
    while generation_of(&get(&base, &front, "a-token").await.1) != 2 {
        assert!(std::time::Instant::now() < deadline, "generation 2 was never served");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let (_, asked) = get(&base, &format!("{front}?generation=1"), "a-token").await;
    assert_eq!(asked, first);
    let (status, _) = get(&base, &front, "b-token").await;
    assert_eq!(status, 404, "another tenant's job");

    // Generations 3 and 4 stored unread: the reader gets 4, not 2 (two generations behind).
    record(&store, &lease, 3).await;
    record(&store, &lease, 4).await;
    let (_, caught_up) = get(&base, &front, "a-token").await;
    assert_eq!(generation_of(&caught_up), 4, "only the generation just before is served early");
    let (_, asked) = get(&base, &format!("{front}?generation=3"), "a-token").await;
    assert_eq!(generation_of(&asked), 3);
    // Generation 5, never read while running: once the job ends, its latest is generation 5.
    record(&store, &lease, 5).await;
    let result = json!({"front": [], "generations": 5});
    store.finish(&lease, Outcome::Succeeded { result }).await.unwrap();
    let (_, last) = get(&base, &front, "a-token").await;
    assert_eq!(generation_of(&last), 5, "a finished job's latest is its last generation");
}
