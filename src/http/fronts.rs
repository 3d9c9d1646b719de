//! Stored fronts and their designs: the front of a generation (with tips, and shapes on
//! request), as a picture, and each design simulated in full, as a document and as a picture.

use std::sync::Arc;

use axum::body::Bytes;
use axum::extract::State;
use axum::http::{header, HeaderMap};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use utoipa::{IntoParams, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;
use uuid::Uuid;

use super::auth::Tenant;
use super::error::{ApiError, Problem};
use super::exports;
use super::jobs::no_job;
use super::params::{DesignIndex, JobId, QueryParams};
use super::AppState;
use crate::design::choose::{self, Method, Priorities, PriorityText};
use crate::design::simulation::Tip;
use crate::design::{self, csv, figures};
use crate::jobs::designs::JobDesigns;
use crate::jobs::{on_rayon, Layout};
use crate::store::{GenerationRecord, Progress, RunDocument, StoredRun};

pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(get_front))
        .routes(routes!(get_front_csv))
        .routes(routes!(get_front_svg))
        .routes(routes!(get_design))
        .routes(routes!(get_design_document))
        .routes(routes!(get_design_svg))
}

#[derive(Deserialize, IntoParams, Default)]
#[into_params(parameter_in = Query)]
pub(super) struct FrontQuery {
    /// A stored generation (default: the latest).
    #[param(minimum = 1)]
    #[serde(default, deserialize_with = "super::params::optional_generation")]
    generation: Option<u64>,
    /// `shape` adds each design's deformed shape.
    include: Option<String>,
    /// Rank the designs, best first: `asf` (weights through the augmented achievement
    /// scalarising function on objectives normalised by the front's ideal and nadir),
    /// `pseudo-weights` (pseudo-weights nearest the weights) or `knee` (high trade-off first).
    /// Without it the front is as stored.
    rank: Option<String>,
    /// With `rank=asf` or `pseudo-weights`: `objective:weight,…`, e.g.
    /// `shape:0.6,cost:0.2,work:0.2` (default: equal weights; an objective not named weighs 0).
    weights: Option<String>,
    /// With `rank`: upper bounds, `objective:value,…` (e.g. `cost:1.0`).
    max: Option<String>,
    /// With `rank`: lower bounds, `objective:value,…`.
    min: Option<String>,
    /// With `rank`: the best `top` designs only.
    #[param(minimum = 1)]
    top: Option<usize>,
}

#[derive(Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub(super) struct GenerationQuery {
    /// A stored generation (default: the latest).
    #[param(minimum = 1)]
    #[serde(default, deserialize_with = "super::params::optional_generation")]
    generation: Option<u64>,
}

/// A stored front.
#[derive(Serialize, ToSchema)]
pub(super) struct Front {
    generation: u64,
    evaluations: u64,
    /// Objective kinds, in order.
    objectives: Vec<String>,
    hypervolume: f64,
    /// Ordered by the first objective: `k` is stable for a stored generation. With `rank`: the
    /// designs within the bounds, best first, each also with `rank` (1 for the best), `score`
    /// (the ranking's measure: ASF value or pseudo-weight distance, lower is better; trade-off
    /// for `knee`, higher is better, `null` for infinite), `normalized` and `pseudo_weights` (by
    /// objective) and `tradeoff` (against its nearest neighbours on the front; `null` if none
    /// is better in any objective).
    #[schema(value_type = Vec<Object>)]
    designs: Vec<Value>,
    /// With `rank`: `{"method", "weights", "ideal", "nadir", "bounds", "considered",
    /// "within_bounds", "emptied_by"}`; `emptied_by` names the bound that left no design
    /// (`{"bound", "remaining_before", "closest", "message"}`), or is `null`.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<Object>)]
    ranking: Option<Value>,
}

/// A job's stored front: its layout, the generation, and the job's problem.
struct StoredFront {
    layout: Layout,
    record: GenerationRecord,
    designs: Arc<JobDesigns>,
}

async fn stored_front(
    state: &AppState,
    tenant: &Tenant,
    id: Uuid,
    generation: Option<u64>,
) -> Result<StoredFront, ApiError> {
    let store = state.store.tenant(&tenant.0);
    let run = store.run_document(id).await?.ok_or_else(|| no_job(id))?;
    let (problem, layout) = match run {
        StoredRun { document: RunDocument::Optimization(problem), layout: Some(layout) } => {
            (problem, layout)
        }
        other => {
            return Err(ApiError::Conflict(format!(
                "job {id} is a {}: only optimisations have fronts; see /v1/jobs/{id}/result",
                other.document.kind().as_str()
            )))
        }
    };
    let record = store.front(id, generation).await?.ok_or_else(|| {
        ApiError::NotFound(match generation {
            Some(g) => format!("job {id} has no stored generation {g}"),
            None => format!("job {id} has no stored generation yet"),
        })
    })?;
    let designs = state.designs.job(id, &problem).await?;
    Ok(StoredFront { layout, record, designs })
}

/// The latest stored front, or an earlier generation's; ranked by priorities with `rank`.
#[utoipa::path(get, path = "/v1/jobs/{id}/front", tag = "fronts", params(("id" = Uuid, Path), FrontQuery),
    responses(
        (status = 200, description = "The front; as CSV with `Accept: text/csv` (see `front.csv`)", content(
            (Front = "application/json"),
            (String = "text/csv"),
        )),
        (status = 400, body = Problem, content_type = "application/problem+json"),
        (status = 401, body = Problem, content_type = "application/problem+json"),
        (status = 404, description = "No such job or generation", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "Not an optimisation", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "A weight, bound or ranking that cannot be used", body = Problem, content_type = "application/problem+json"),
    ),
    security((), ("bearer" = []))
)]
async fn get_front(
    State(state): State<AppState>,
    tenant: Tenant,
    JobId(id): JobId,
    headers: HeaderMap,
    QueryParams(query): QueryParams<FrontQuery>,
) -> Result<Response, ApiError> {
    let csv = exports::wants_csv(&headers);
    if !csv && query.is_plain() {
        return plain_front(&state, &tenant, id, query).await;
    }
    let front = front_document(&state, &tenant, id, query).await?;
    Ok(if csv {
        exports::csv_response(csv::front(&front.objectives, &front.designs))
    } else {
        Json(front).into_response()
    })
}

impl FrontQuery {
    /// As stored: no ranking (nor its parameters) and no shapes.
    fn is_plain(&self) -> bool {
        let FrontQuery { generation: _, include, rank, weights, max, min, top } = self;
        matches!(include.as_deref(), None | Some(""))
            && rank.is_none()
            && weights.is_none()
            && max.is_none()
            && min.is_none()
            && top.is_none()
    }
}

/// A plain front, serialised once per stored generation (`FrontBodies`). The caller's job is
/// read first, so another tenant's cached front is never served; its progress names the latest
/// stored generation, written in the same transaction as the generation itself.
///
/// A running job's latest front, not yet built, is the one of the generation before if that is
/// built (its `generation` says which) while one build of the new one runs in the background: the job moves on anyway, and
/// the readers that met a population-10,000 front's build (100 ms under load) each waited it
/// out. A generation asked for by number, or a finished job's latest, is always that one.
async fn plain_front(
    state: &AppState,
    tenant: &Tenant,
    id: Uuid,
    query: FrontQuery,
) -> Result<Response, ApiError> {
    let job = state.store.tenant(&tenant.0).job(id).await?.ok_or_else(|| no_job(id))?;
    let running_latest = query.generation.is_none() && !job.status.is_finished();
    let generation = match (query.generation, job.progress) {
        (Some(asked), _) => Some(asked),
        (None, Progress::Optimization(progress)) if progress.generation > 0 => {
            Some(progress.generation)
        }
        _ => None,
    };
    let cached = || generation.and_then(|g| state.front_bodies.get(id, g));
    if let Some(body) = cached() {
        return Ok(json_body(body));
    }
    if let (true, Some(new)) = (running_latest, generation) {
        if let Some(earlier) = earlier_while_building(state, tenant, id, new) {
            return Ok(json_body(earlier));
        }
    }
    let _building = state.front_bodies.building(id).await;
    if let Some(body) = cached() {
        return Ok(json_body(body)); // built while this reader waited
    }
    Ok(json_body(build_plain_front(state, tenant, id, query).await?))
}

/// The body of generation `new - 1`, if it is built, and a build of generation `new` under way
/// (started here unless one is). Only the one just before: a reader that comes back after many
/// generations waits for the new one rather than get a front far behind the job's progress.
fn earlier_while_building(state: &AppState, tenant: &Tenant, id: Uuid, new: u64) -> Option<Bytes> {
    if !state.front_bodies.serves_earlier_while_building() {
        return None;
    }
    let (held, earlier) = state.front_bodies.latest(id)?;
    if held + 1 != new {
        return None;
    }
    if let Some(building) = state.front_bodies.try_building(id) {
        let (state, tenant) = (state.clone(), tenant.clone());
        tokio::spawn(async move {
            let _building = building;
            if state.front_bodies.get(id, new).is_some() {
                return; // built before this task took the lock
            }
            let query = FrontQuery { generation: Some(new), ..FrontQuery::default() };
            if let Err(error) = build_plain_front(&state, &tenant, id, query).await {
                tracing::warn!(%id, generation = new, ?error, "building a front body failed");
            }
        });
    }
    Some(earlier)
}

/// Serialises a plain front and keeps it for the next readers.
async fn build_plain_front(
    state: &AppState,
    tenant: &Tenant,
    id: Uuid,
    query: FrontQuery,
) -> Result<Bytes, ApiError> {
    let front = front_document(state, tenant, id, query).await?;
    let generation = front.generation;
    let body = off_runtime(move || serde_json::to_vec(&front))
        .await?
        .map_err(|e| ApiError::Internal(format!("job {id}: {e}")))?;
    let body = Bytes::from(body);
    state.front_bodies.insert(id, generation, body.clone());
    Ok(body)
}

/// Runs CPU work that is not a simulation (building and serialising documents) on the
/// runtime's blocking threads, so that the async threads keep answering meanwhile.
async fn off_runtime<T: Send + 'static>(
    work: impl FnOnce() -> T + Send + 'static,
) -> Result<T, ApiError> {
    tokio::task::spawn_blocking(work)
        .await
        .map_err(|e| ApiError::Internal(format!("building a document: {e}")))
}

fn json_body(body: Bytes) -> Response {
    ([(header::CONTENT_TYPE, "application/json")], body).into_response()
}

/// The front as CSV: one row per design (ranked first with `rank`), one column per objective,
/// per variable (a simplex group as its entries, `lengths[0]`, …) and per tip coordinate;
/// numbers in full precision. The same parameters as the front.
#[utoipa::path(get, path = "/v1/jobs/{id}/front.csv", tag = "fronts", params(("id" = Uuid, Path), FrontQuery),
    responses(
        (status = 200, content_type = "text/csv", body = String),
        (status = 400, body = Problem, content_type = "application/problem+json"),
        (status = 401, body = Problem, content_type = "application/problem+json"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "A weight, bound or ranking that cannot be used", body = Problem, content_type = "application/problem+json"),
    ),
    security((), ("bearer" = []))
)]
async fn get_front_csv(
    State(state): State<AppState>,
    tenant: Tenant,
    JobId(id): JobId,
    QueryParams(query): QueryParams<FrontQuery>,
) -> Result<Response, ApiError> {
    let front = front_document(&state, &tenant, id, query).await?;
    Ok(exports::csv_response(csv::front(&front.objectives, &front.designs)))
}

/// The front document: the stored generation's designs with their tips (and shapes), ranked by
/// the query's priorities when it has `rank`.
async fn front_document(
    state: &AppState,
    tenant: &Tenant,
    id: Uuid,
    query: FrontQuery,
) -> Result<Front, ApiError> {
    let with_shape = match query.include.as_deref() {
        None | Some("") => false,
        Some("shape") => true,
        Some(other) => {
            return Err(ApiError::bad_parameter(
                "include",
                format!("only `shape` is known (got {other:?})"),
            ))
        }
    };
    if query.rank.is_none() {
        let ranking_only = [
            ("weights", query.weights.is_some()),
            ("max", query.max.is_some()),
            ("min", query.min.is_some()),
            ("top", query.top.is_some()),
        ];
        if let Some((parameter, _)) = ranking_only.iter().find(|(_, given)| *given) {
            return Err(ApiError::invalid(
                *parameter,
                format!("needs `rank` ({})", Method::NAMES.join(", ")),
            ));
        }
    }
    let front = stored_front(state, tenant, id, query.generation).await?;
    let kinds = front.layout.objectives.clone();
    let priorities = match &query.rank {
        None => None,
        Some(rank) => Some(
            Priorities::parse(
                &PriorityText {
                    rank,
                    weights: query.weights.as_deref(),
                    max: query.max.as_deref(),
                    min: query.min.as_deref(),
                    top: query.top,
                },
                &kinds,
            )
            .map_err(|e| ApiError::invalid(e.parameter, e.message))?,
        ),
    };
    let rows = &front.record.front.rows;
    let simulate = || {
        let points = rows.iter().map(|r| r.x.clone()).collect();
        front.designs.reports(points)
    };
    // Tips are stored with the front: only shapes, and fronts stored before tips were, simulate.
    let mut reports = None;
    let tips: Vec<Tip> = match rows.iter().map(|r| design::tip_from_outputs(&r.outputs)).collect() {
        Some(stored) => stored,
        None => {
            let simulated = reports.insert(simulate().await?);
            simulated.iter().map(|r| r.tip).collect()
        }
    };
    let shapes = match (with_shape, reports) {
        (false, _) => None,
        (true, Some(simulated)) => Some(simulated),
        (true, None) => Some(simulate().await?),
    };
    // Ten thousand designs are tens of milliseconds of JSON building: not on the async threads.
    let (front, mut designs) = off_runtime(move || {
        let designs: Vec<Value> = front
            .record
            .front
            .rows
            .iter()
            .zip(tips)
            .enumerate()
            .map(|(k, (row, tip))| {
                let mut design = front.layout.design(k, row);
                design["tip"] = json!(tip);
                if let Some(shapes) = &shapes {
                    design["shape"] = json!(shapes[k].shape);
                }
                design
            })
            .collect();
        (front, designs)
    })
    .await?;
    let mut ranking = None;
    if let Some(priorities) = priorities {
        let objectives: Vec<Vec<f64>> =
            front.record.front.rows.iter().map(|r| r.objectives.clone()).collect();
        // Knee points compare every design with every other: CPU work, off the runtime.
        let ranked = on_rayon(None, move || choose::rank(&objectives, &priorities))
            .await?
            .map_err(|e| ApiError::Internal(format!("job {id}: stored front: {e}")))?;
        designs = ranked.annotate(&kinds, &designs);
        ranking = Some(ranked.summary(&kinds));
    }
    Ok(Front {
        generation: front.record.generation,
        evaluations: front.record.evaluations,
        objectives: kinds,
        hypervolume: front.record.hypervolume,
        designs,
        ranking,
    })
}

fn svg(body: String) -> Response {
    ([(header::CONTENT_TYPE, "image/svg+xml")], body).into_response()
}

/// The front as a picture: one panel per pair of objectives.
#[utoipa::path(get, path = "/v1/jobs/{id}/front.svg", tag = "fronts", params(("id" = Uuid, Path), GenerationQuery),
    responses(
        (status = 200, content_type = "image/svg+xml", body = String),
        (status = 400, body = Problem, content_type = "application/problem+json"),
        (status = 401, body = Problem, content_type = "application/problem+json"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, body = Problem, content_type = "application/problem+json"),
    ),
    security((), ("bearer" = []))
)]
async fn get_front_svg(
    State(state): State<AppState>,
    tenant: Tenant,
    JobId(id): JobId,
    QueryParams(query): QueryParams<GenerationQuery>,
) -> Result<Response, ApiError> {
    let front = stored_front(&state, &tenant, id, query.generation).await?;
    let kinds = front.layout.objectives.clone();
    let points: Vec<(Vec<f64>, String)> = front
        .record
        .front
        .rows
        .iter()
        .map(|r| (r.objectives.clone(), figures::caption(&kinds, &r.objectives)))
        .collect();
    let title =
        format!("Pareto front of generation {}: {} designs", front.record.generation, points.len());
    Ok(svg(figures::front_projections(&kinds, &points, &title)))
}

/// Design `k` of a front and its complete simulation document.
async fn design_document(
    state: &AppState,
    tenant: &Tenant,
    id: Uuid,
    k: usize,
    generation: Option<u64>,
) -> Result<(StoredFront, usize, Value), ApiError> {
    let front = stored_front(state, tenant, id, generation).await?;
    let count = front.record.front.len();
    let Some(row) = front.record.front.rows.get(k) else {
        return Err(ApiError::NotFound(format!(
            "generation {} of job {id} has {count} designs (k = 0 to {})",
            front.record.generation,
            count.saturating_sub(1)
        )));
    };
    let document =
        front.designs.problem.document(&row.x).map_err(|e| ApiError::Internal(e.to_string()))?;
    Ok((front, k, document))
}

/// A design simulated in full: tip, shape, objectives, events and every load step.
#[utoipa::path(get, path = "/v1/jobs/{id}/designs/{k}", tag = "fronts",
    params(("id" = Uuid, Path), ("k" = usize, Path, description = "Index in the front"), GenerationQuery),
    responses(
        (status = 200, body = Object),
        (status = 400, body = Problem, content_type = "application/problem+json"),
        (status = 401, body = Problem, content_type = "application/problem+json"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, body = Problem, content_type = "application/problem+json"),
    ),
    security((), ("bearer" = []))
)]
async fn get_design(
    State(state): State<AppState>,
    tenant: Tenant,
    DesignIndex(id, k): DesignIndex,
    QueryParams(query): QueryParams<GenerationQuery>,
) -> Result<Json<Value>, ApiError> {
    let (front, k, mut document) =
        design_document(&state, &tenant, id, k, query.generation).await?;
    document["output"]["every_step"] = json!(true);
    let simulated =
        on_rayon(None, move || crate::model::simulate_json(&document).map(serde_json::to_value))
            .await?
            .map_err(|e| {
                ApiError::Internal(format!("design {k} of job {id} no longer simulates: {e}"))
            })?
            .map_err(|e| ApiError::Internal(e.to_string()))?;
    let row = &front.record.front.rows[k];
    let mut design = front.layout.design(k, row);
    design["generation"] = json!(front.record.generation);
    if let (Some(design), Value::Object(fields)) = (design.as_object_mut(), simulated) {
        for (key, value) in fields {
            // The stored objectives are the ones the optimiser ranked; the simulation's are equal.
            design.entry(key).or_insert(value);
        }
    }
    Ok(Json(design))
}

/// A design's simulation document, to run with `beamopt simulate`.
#[utoipa::path(get, path = "/v1/jobs/{id}/designs/{k}/document", tag = "fronts",
    params(("id" = Uuid, Path), ("k" = usize, Path), GenerationQuery),
    responses(
        (status = 200, body = Object),
        (status = 400, body = Problem, content_type = "application/problem+json"),
        (status = 401, body = Problem, content_type = "application/problem+json"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, body = Problem, content_type = "application/problem+json"),
    ),
    security((), ("bearer" = []))
)]
async fn get_design_document(
    State(state): State<AppState>,
    tenant: Tenant,
    DesignIndex(id, k): DesignIndex,
    QueryParams(query): QueryParams<GenerationQuery>,
) -> Result<Json<Value>, ApiError> {
    let (_, _, document) = design_document(&state, &tenant, id, k, query.generation).await?;
    Ok(Json(document))
}

/// A design's deformed shape over the target.
#[utoipa::path(get, path = "/v1/jobs/{id}/designs/{k}/shape.svg", tag = "fronts",
    params(("id" = Uuid, Path), ("k" = usize, Path), GenerationQuery),
    responses(
        (status = 200, content_type = "image/svg+xml", body = String),
        (status = 400, body = Problem, content_type = "application/problem+json"),
        (status = 401, body = Problem, content_type = "application/problem+json"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, body = Problem, content_type = "application/problem+json"),
    ),
    security((), ("bearer" = []))
)]
async fn get_design_svg(
    State(state): State<AppState>,
    tenant: Tenant,
    DesignIndex(id, k): DesignIndex,
    QueryParams(query): QueryParams<GenerationQuery>,
) -> Result<Response, ApiError> {
    let (front, k, document) = design_document(&state, &tenant, id, k, query.generation).await?;
    let row = front.record.front.rows[k].clone();
    let report = front.designs.reports(vec![row.x.clone()]).await?;
    let kinds = front.layout.objectives.clone();
    let title = format!("Design {k} of generation {}", front.record.generation);
    let entry = (title.clone(), row.objectives.clone(), document, report[0].shape.clone());
    Ok(svg(figures::design_shapes(&kinds, &[entry], &title)))
}
