//! The REST API: one router per resource, merged here with the OpenAPI document built from the
//! same handlers (utoipa-axum), problem+json errors, request ids, tracing, metrics, and the
//! body limit. Handlers only read and write through the store and hand CPU work to rayon.

use std::sync::Arc;
use std::time::Duration;

use axum::http::StatusCode;
use axum::Router;
use tokio::sync::Notify;
use tokio_util::sync::CancellationToken;
use tower_http::compression::CompressionLayer;
use tower_http::limit::RequestBodyLimitLayer;
use tower_http::request_id::{MakeRequestUuid, PropagateRequestIdLayer, SetRequestIdLayer};
use tower_http::timeout::TimeoutLayer;
use tower_http::trace::TraceLayer;
use utoipa::OpenApi;
use utoipa_axum::router::OpenApiRouter;

pub mod admission;
pub mod auth;
pub mod body;
mod body_deadline;
mod cursor;
pub mod dashboard;
pub mod error;
mod events;
mod exports;
mod front_bodies;
mod fronts;
mod generation_histories;
mod health;
mod job_schemas;
mod jobs;
mod params;
mod response_descriptions;
mod security;
mod simulations;

pub use auth::Tokens;
pub use front_bodies::FrontBodies;
pub use generation_histories::GenerationHistories;

use crate::jobs::designs::DesignCache;
use crate::jobs::submit::JobLimits;
use crate::store::Store;

/// Limits of the service (defaults of the contract; configurable).
#[derive(Debug, Clone)]
pub struct ServiceLimits {
    pub jobs: JobLimits,
    /// Time limit of `POST /v1/simulations`.
    pub simulation_time: Duration,
    /// How long a request's body may take to arrive once its head has (408 beyond).
    pub body_read: Duration,
    /// `POST /v1/simulations` under way at once, per tenant and in all (the threads of the
    /// simulations' own pool, apart from the workers'): beyond, 429 at once.
    pub simulations_per_tenant: usize,
    pub simulations_total: usize,
    /// Open event streams, per tenant and in all: beyond, 429.
    pub streams_per_tenant: usize,
    pub streams_total: usize,
    /// Bytes one job may store, as projected when it is submitted (422 on `(storage)`
    /// beyond).
    pub storage_per_job: u64,
    /// Bytes all of one tenant's jobs may store, counted by their projections until they are
    /// deleted (422 on `(storage)` beyond).
    pub storage_per_tenant: u64,
}

impl Default for ServiceLimits {
    fn default() -> Self {
        Self {
            jobs: JobLimits::default(),
            simulation_time: Duration::from_secs(10),
            body_read: Duration::from_secs(30),
            simulations_per_tenant: 2,
            simulations_total: 8,
            streams_per_tenant: 64,
            streams_total: 1024,
            storage_per_job: 4 << 30,
            storage_per_tenant: 16 << 30,
        }
    }
}

/// The admission control of the service's request-time work, built from its limits.
#[derive(Debug)]
pub struct Admissions {
    pub simulations: Arc<admission::Admission>,
    pub streams: Arc<admission::Admission>,
    /// Where `POST /v1/simulations` runs: one thread per place, apart from the workers' pool
    /// and the async runtime, so a flood of simulations starves neither jobs nor the API.
    pub simulation_pool: Arc<rayon::ThreadPool>,
}

impl Admissions {
    pub fn new(limits: &ServiceLimits) -> Result<Self, rayon::ThreadPoolBuildError> {
        let places = limits.simulations_total.max(1);
        let simulation_pool = rayon::ThreadPoolBuilder::new()
            .num_threads(places)
            .thread_name(|n| format!("beamopt-simulate-{n}"))
            .build()?;
        Ok(Self {
            simulations: Arc::new(admission::Admission::new(
                "simulations",
                limits.simulations_per_tenant.max(1),
                places,
                1,
            )),
            streams: Arc::new(admission::Admission::new(
                "event streams",
                limits.streams_per_tenant.max(1),
                limits.streams_total.max(1),
                5,
            )),
            simulation_pool: Arc::new(simulation_pool),
        })
    }
}

/// What every handler gets.
#[derive(Clone)]
pub struct AppState {
    pub store: Arc<dyn Store>,
    pub tokens: Option<Arc<Tokens>>,
    pub limits: Arc<ServiceLimits>,
    pub designs: Arc<DesignCache>,
    /// Plain fronts already serialised, by job and generation.
    pub front_bodies: Arc<FrontBodies>,
    /// Hypervolume histories already serialised, by job.
    pub generation_histories: Arc<GenerationHistories>,
    /// Wakes this process's workers when a job is queued.
    pub wake_workers: Arc<Notify>,
    /// Ends event streams at shutdown.
    pub shutdown: CancellationToken,
    pub metrics: Option<metrics_exporter_prometheus::PrometheusHandle>,
    /// Bounds on simulations and event streams under way.
    pub admission: Arc<Admissions>,
}

impl AppState {
    /// The key of this service's list cursors.
    fn cursor_key(&self) -> cursor::CursorKey<'_> {
        cursor::CursorKey(self.tokens.as_ref().map_or(&cursor::OPEN_KEY, |t| t.secret()))
    }
}

#[derive(OpenApi)]
#[openapi(
    info(
        title = "beamopt",
        description = "Optimisation jobs for multi-field actuated, multilayered, segmented flexible beams: \
                       simulations, NSGA-II optimisations, parameter sweeps and accuracy studies, with \
                       Pareto fronts stored per generation and streamed as Server-Sent Events.",
        license(name = "MIT")
    ),
    components(schemas(error::Problem, error::FieldError)),
    modifiers(&BearerAuth)
)]
struct ApiDoc;

struct BearerAuth;

impl utoipa::Modify for BearerAuth {
    fn modify(&self, openapi: &mut utoipa::openapi::OpenApi) {
        use utoipa::openapi::security::{HttpAuthScheme, HttpBuilder, SecurityScheme};
        let components = openapi.components.get_or_insert_with(Default::default);
        components.add_security_scheme(
            "bearer",
            SecurityScheme::Http(HttpBuilder::new().scheme(HttpAuthScheme::Bearer).build()),
        );
    }
}

/// The API's routes and its OpenAPI document; `simulation_time` is the simulations' own limit.
fn api(simulation_time: Duration) -> (Router<AppState>, utoipa::openapi::OpenApi) {
    // Every route but the event stream answers within a minute; a simulation stops at its own
    // time limit first (with a 422 that names it), however long the operator made it.
    let limit =
        |duration| TimeoutLayer::with_status_code(StatusCode::SERVICE_UNAVAILABLE, duration);
    let minute = Duration::from_secs(60);
    let timeout = || limit(minute);
    let simulation_timeout = limit(minute.max(simulation_time + Duration::from_secs(5)));
    let (routes, mut openapi) = OpenApiRouter::with_openapi(ApiDoc::openapi())
        .merge(jobs::router().layer(timeout()))
        .merge(fronts::router().layer(timeout()))
        .merge(exports::router().layer(timeout()))
        .merge(simulations::router().layer(simulation_timeout))
        .merge(health::router().layer(timeout()))
        .merge(events::router())
        .split_for_parts();
    response_descriptions::describe_responses(&mut openapi);
    (routes, openapi)
}

/// The OpenAPI document, as served at `/openapi.json` and committed in `openapi/openapi.json`.
pub fn openapi() -> utoipa::openapi::OpenApi {
    api(Duration::ZERO).1
}

/// The whole application.
pub fn app(state: AppState) -> Router {
    let (routes, openapi) = api(state.limits.simulation_time);
    // Request bodies are documents: one limit for both.
    let body_limit = state.limits.jobs.documents.input_bytes;
    let docs = utoipa_swagger_ui::SwaggerUi::new("/docs").url("/openapi.json", openapi);
    routes
        .merge(docs)
        .merge(dashboard::router())
        .layer(axum::middleware::from_fn_with_state(state.clone(), health::track_requests))
        .layer(axum::extract::DefaultBodyLimit::max(body_limit))
        .layer(axum::middleware::from_fn_with_state(
            state.limits.body_read,
            body_deadline::read_within,
        ))
        .layer(RequestBodyLimitLayer::new(body_limit))
        .layer(axum::middleware::from_fn(error::problem_responses))
        // Gzip when asked for; never on event streams (tower-http's default predicate).
        .layer(CompressionLayer::new())
        .layer(axum::middleware::from_fn(security::security_headers))
        .layer(PropagateRequestIdLayer::x_request_id())
        .layer(TraceLayer::new_for_http())
        .layer(SetRequestIdLayer::x_request_id(MakeRequestUuid))
        .layer(axum::middleware::from_fn(security::bound_request_id))
        .with_state(state)
}
