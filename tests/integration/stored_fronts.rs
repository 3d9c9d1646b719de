//! Fronts as the service serves them from what is stored: a finished job's fronts (keyframes and
//! deltas) rewritten in the layouts earlier versions stored (version 2, and the first one without
//! outputs) are served as before, and a delta whose keyframe is gone is a 500, not a panic.

use std::path::Path;
use std::time::Duration;

use beamopt::store::FrontMatrix;
use serde_json::Value;
use sqlx::{Connection, SqliteConnection};

use crate::support::common::{small_problem, temp_dir};
use crate::support::server::{finished, get_json, post_json, wait_for, Server};

fn runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap()
}

async fn connect(dir: &Path) -> SqliteConnection {
    let url = format!("sqlite://{}", dir.join("beamopt.db").display());
    SqliteConnection::connect(&url).await.unwrap()
}

/// Every stored generation of the one job: `(generation, front as stored)`.
async fn stored(connection: &mut SqliteConnection) -> Vec<(i64, Vec<u8>)> {
    sqlx::query_as("SELECT generation, front FROM generations ORDER BY generation")
        .fetch_all(connection)
        .await
        .unwrap()
}

/// The decoded fronts of `stored`, each after the one before it.
fn decoded(stored: &[(i64, Vec<u8>)]) -> Vec<FrontMatrix> {
    let mut fronts: Vec<FrontMatrix> = Vec::new();
    for (i, (generation, bytes)) in stored.iter().enumerate() {
        let previous = i.checked_sub(1).map(|j| (stored[j].0 as u64, &fronts[j]));
        let front = FrontMatrix::decode_after(bytes, *generation as u64, previous).unwrap();
        fronts.push(front);
    }
    fronts
}

/// The first layout: `[rows, width, objectives]` as u32, then points and objectives.
fn first_layout(front: &FrontMatrix) -> Vec<u8> {
    let first = &front.rows[0];
    let mut bytes = Vec::new();
    for n in [front.len(), first.x.len(), first.objectives.len()] {
        bytes.extend_from_slice(&(n as u32).to_le_bytes());
    }
    for row in &front.rows {
        for v in row.x.iter().chain(&row.objectives) {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
    }
    bytes
}

/// Rewrites every generation's front with `layout` (of the decoded front), as a whole front.
async fn rewrite(dir: &Path, layout: impl Fn(&FrontMatrix) -> Vec<u8>) {
    let mut connection = connect(dir).await;
    let stored = stored(&mut connection).await;
    for ((generation, _), front) in stored.iter().zip(decoded(&stored)) {
        sqlx::query("UPDATE generations SET front = $1, keyframe = NULL WHERE generation = $2")
            .bind(layout(&front))
            .bind(generation)
            .execute(&mut connection)
            .await
            .unwrap();
    }
}

async fn fronts(server: &Server, id: &str, generations: u64) -> Vec<Value> {
    let mut fronts = Vec::new();
    for k in 1..=generations {
        let (status, front) =
            get_json(&server.url(&format!("/v1/jobs/{id}/front?generation={k}"))).await;
        assert_eq!(status, 200, "generation {k}: {front}");
        fronts.push(front["designs"].clone());
    }
    fronts
}

/// What the first layout keeps of a design: its variables and objectives.
fn without_outputs(fronts: &[Value]) -> Vec<Vec<(Value, Value)>> {
    let essentials = |designs: &Value| {
        let designs = designs.as_array().unwrap().iter();
        designs.map(|d| (d["variables"].clone(), d["objectives"].clone())).collect()
    };
    fronts.iter().map(essentials).collect()
}

#[test]
fn fronts_in_every_stored_layout_are_served_and_a_lost_keyframe_is_a_500() {
    const GENERATIONS: u64 = 8;
    let dir = temp_dir("stored-fronts");
    let rt = runtime();
    let server = Server::in_process(&dir, |_| {});
    let (status, job) =
        rt.block_on(post_json(&server.url("/v1/jobs"), &small_problem(12, GENERATIONS)));
    assert_eq!(status, 202, "{job}");
    let id = job["id"].as_str().unwrap().to_string();
    let job = rt.block_on(wait_for(&server, &id, Duration::from_secs(300), finished));
    assert_eq!(job["status"], "succeeded", "{job}");
    let served = rt.block_on(fronts(&server, &id, GENERATIONS));
    server.stop().expect("a clean stop");

    // The job stored deltas (or the rewrites below would test nothing new).
    let kept = rt.block_on(async { stored(&mut connect(&dir).await).await });
    assert_eq!(kept.len() as u64, GENERATIONS);
    let deltas = kept.iter().filter(|(_, front)| FrontMatrix::is_delta(front)).count();
    assert!(deltas > 0, "no generation of {GENERATIONS} was stored as a delta");

    rt.block_on(rewrite(&dir, FrontMatrix::encode));
    let server = Server::in_process(&dir, |_| {});
    assert_eq!(rt.block_on(fronts(&server, &id, GENERATIONS)), served, "version 2");
    server.stop().expect("a clean stop");

    rt.block_on(rewrite(&dir, first_layout));
    let server = Server::in_process(&dir, |_| {});
    let old = rt.block_on(fronts(&server, &id, GENERATIONS));
    assert_eq!(without_outputs(&old), without_outputs(&served), "the first layout");
    server.stop().expect("a clean stop");

    // Generation 2 made a delta whose chain starts at itself: its keyframe is missing.
    rt.block_on(async {
        let mut connection = connect(&dir).await;
        let front = &decoded(&stored(&mut connection).await)[1];
        let delta = front.encode_delta(front, 1).expect("a front is a small delta of itself");
        sqlx::query("UPDATE generations SET front = $1, keyframe = 2 WHERE generation = 2")
            .bind(delta)
            .execute(&mut connection)
            .await
            .unwrap();
    });
    let server = Server::in_process(&dir, |_| {});
    let response = rt.block_on(async {
        let url = server.url(&format!("/v1/jobs/{id}/front?generation=2"));
        let response = reqwest::get(url).await.unwrap();
        let status = response.status().as_u16();
        let kind = response.headers()["content-type"].to_str().unwrap().to_string();
        (status, kind, response.text().await.unwrap())
    });
    assert_eq!(response.0, 500, "{response:?}");
    assert!(response.1.starts_with("application/problem+json"), "{response:?}");
    let (status, _) =
        rt.block_on(get_json(&server.url(&format!("/v1/jobs/{id}/front?generation=3"))));
    assert_eq!(status, 200, "the other generations are still served");
    server.stop().expect("a clean stop");
}
