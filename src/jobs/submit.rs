//! A submitted document becomes a job: its kind is read from its shape (a problem document has
//! `variables`, a sweep document `axes`), it is validated in full (with the trial simulation, on
//! rayon) so that a bad document is refused at once with the fields named, never failed later,
//! and references to other jobs (`algorithm.initial: {"job": id}`) are resolved.

use std::sync::Arc;

use serde_json::Value;
use uuid::Uuid;

use super::{on_rayon, ComputeError, Layout};
use crate::design::accuracy_study::subject_from_document;
use crate::design::algorithm::Overrides;
use crate::design::error::Error as DesignError;
use crate::design::run::PreparedRun;
use crate::design::Sweep;
use crate::limits::{projected_storage, Limits, ProjectedJob};
use crate::model::InputError;
use crate::store::{
    AccuracyRun, CountProgress, JobKind, JobStatus, NewJob, OptimizationProgress, Progress,
    RunDocument, Store, StoreError,
};

/// Bounds on what jobs may ask for: the documents' limits (population, evaluations, sweep
/// size, output points, …, checked by the core) and the queue's.
#[derive(Debug, Clone, PartialEq)]
pub struct JobLimits {
    pub documents: Limits,
    pub queued_per_tenant: usize,
    pub max_attempts: u32,
}

impl Default for JobLimits {
    fn default() -> Self {
        Self { documents: Limits::default(), queued_per_tenant: 1_000, max_attempts: 3 }
    }
}

/// Why a document was refused.
#[derive(Debug)]
pub enum Refusal {
    /// 422: the document is invalid or over a limit; `field` as in the CLI's messages.
    Invalid { field: String, message: String },
    /// The store could not be read (unavailable: 503; corrupt: 500).
    Store(StoreError),
    /// A bug: valid-looking input broke something.
    Internal(String),
}

impl Refusal {
    fn invalid(field: &str, message: impl Into<String>) -> Self {
        Self::Invalid { field: field.to_string(), message: message.into() }
    }
}

/// The design layer's typed error: input and limit errors are the client's (422); an internal
/// one is not.
impl From<DesignError> for Refusal {
    fn from(error: DesignError) -> Self {
        match error {
            DesignError::Input { field, message } | DesignError::Limit { field, message } => {
                Self::Invalid { field, message }
            }
            internal @ DesignError::Internal(_) => Self::Internal(internal.to_string()),
        }
    }
}

/// The model's input error (a simulation document), over a limit or not: 422.
impl From<InputError> for Refusal {
    fn from(error: InputError) -> Self {
        Self::Invalid { field: error.path, message: error.message }
    }
}

impl From<ComputeError> for Refusal {
    fn from(error: ComputeError) -> Self {
        Self::Internal(error.to_string())
    }
}

impl From<StoreError> for Refusal {
    fn from(error: StoreError) -> Self {
        Self::Store(error)
    }
}

/// A validated job, ready to store.
pub struct Submission {
    pub run_document: RunDocument,
    /// An optimisation's layout (to name its stored fronts).
    pub layout: Option<Layout>,
    pub progress: Progress,
    /// The storage the job will take at most ([`projected_storage`]).
    pub projected_bytes: u64,
}

impl Submission {
    pub fn into_new_job(
        self,
        document: Value,
        label: Option<String>,
        idempotency: Option<(String, String)>,
        limits: &JobLimits,
        max_tenant_bytes: u64,
    ) -> NewJob {
        NewJob {
            id: Uuid::new_v4(),
            label,
            document,
            run_document: self.run_document,
            layout: self.layout,
            progress: self.progress,
            max_attempts: limits.max_attempts,
            idempotency,
            max_queued: limits.queued_per_tenant,
            projected_bytes: self.projected_bytes,
            max_tenant_bytes,
        }
    }
}

/// Validates a job document (an optimisation or a sweep) of `tenant`.
pub async fn job_document(
    store: &Arc<dyn Store>,
    tenant: &str,
    document: &Value,
    limits: &JobLimits,
) -> Result<Submission, Refusal> {
    let Some(object) = document.as_object() else {
        return Err(Refusal::invalid(
            "(document)",
            "must be an object (a problem or sweep document)",
        ));
    };
    if object.contains_key("variables") {
        let run_document = resolve_initial(store, tenant, document).await?;
        optimization(run_document, limits.clone()).await
    } else if object.contains_key("axes") {
        sweep(document.clone(), limits.clone()).await
    } else {
        Err(Refusal::invalid(
            "(document)",
            "a job needs a problem document (with `variables`) or a sweep document (with `axes`)",
        ))
    }
}

/// Validates a simulation document for an accuracy study; `quick` runs the small grid.
pub async fn accuracy_document(document: &Value, quick: bool) -> Result<Submission, Refusal> {
    let run_document = RunDocument::Accuracy(AccuracyRun { quick, simulation: document.clone() });
    let checked = document.clone();
    on_rayon(None, move || subject_from_document(&checked, "design").map(|_| ())).await??;
    Ok(Submission {
        run_document,
        layout: None,
        progress: CountProgress::start(1).into(),
        projected_bytes: 0,
    })
}

async fn optimization(run_document: Value, limits: JobLimits) -> Result<Submission, Refusal> {
    let max_evaluations = limits.documents.evaluations;
    let checked = run_document.clone();
    let prepared = on_rayon(None, move || {
        PreparedRun::from_json_with(&checked, &Overrides::default(), &limits.documents)
    })
    .await??;
    let config = &prepared.config;
    let names = Layout::of(&prepared.problem);
    let population = config.population as u64;
    let by_generations = config.termination.generations.map(|g| population * g as u64);
    let numbers = names.variables.iter().map(|v| v.width()).sum::<usize>() + names.objectives.len();
    let projected_bytes = projected_storage(ProjectedJob::Optimization {
        population,
        evaluations: match (by_generations, config.termination.evaluations) {
            (Some(g), Some(e)) => g.min(e as u64),
            (g, e) => g.or(e.map(|e| e as u64)).unwrap_or(max_evaluations),
        },
        numbers_per_design: numbers as u64,
    });
    let generations = config.termination.generations.map(|g| g as u64);
    Ok(Submission {
        run_document: RunDocument::Optimization(run_document),
        layout: Some(names),
        progress: OptimizationProgress::start(generations).into(),
        projected_bytes,
    })
}

async fn sweep(document: Value, limits: JobLimits) -> Result<Submission, Refusal> {
    let checked = document.clone();
    let sweep =
        on_rayon(None, move || Sweep::from_json_with(&checked, &limits.documents)).await??;
    let total = sweep.size();
    Ok(Submission {
        run_document: RunDocument::Sweep(document),
        layout: None,
        progress: CountProgress::start(total as u64).into(),
        projected_bytes: projected_storage(ProjectedJob::Sweep { designs: total as u64 }),
    })
}

/// `algorithm.initial: {"job": id}`: the final front of one of the tenant's own optimisations
/// becomes the list of initial designs.
async fn resolve_initial(
    store: &Arc<dyn Store>,
    tenant: &str,
    document: &Value,
) -> Result<Value, Refusal> {
    const FIELD: &str = "algorithm.initial.job";
    let Some(reference) = document.pointer("/algorithm/initial").and_then(Value::as_object) else {
        return Ok(document.clone());
    };
    if reference.len() != 1 || !reference.contains_key("job") {
        return Err(Refusal::invalid(
            "algorithm.initial",
            "must be a list of designs or {\"job\": ID}",
        ));
    }
    let id = reference["job"]
        .as_str()
        .and_then(|s| Uuid::parse_str(s).ok())
        .ok_or_else(|| Refusal::invalid(FIELD, "must be a job id (a UUID)"))?;
    let job = store
        .tenant(tenant)
        .job(id)
        .await?
        .ok_or_else(|| Refusal::invalid(FIELD, format!("no job {id}")))?;
    if job.kind != JobKind::Optimization || job.status != JobStatus::Succeeded {
        return Err(Refusal::invalid(
            FIELD,
            format!(
                "job {id} is a {} that is {}: only a succeeded optimisation has a final front",
                job.kind.as_str(),
                job.status.as_str()
            ),
        ));
    }
    let result = store.tenant(tenant).result(id).await?.unwrap_or(Value::Null);
    let designs: Vec<Value> = result["front"]
        .as_array()
        .map(|front| front.iter().map(|d| d["variables"].clone()).collect())
        .unwrap_or_default();
    let mut resolved = document.clone();
    resolved["algorithm"]["initial"] = Value::Array(designs);
    Ok(resolved)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    /// The base simulation of the ramp example, with `edit` applied.
    fn ramp_simulation(edit: impl FnOnce(&mut Value)) -> Value {
        let example: Value =
            serde_json::from_str(include_str!("../../examples/ramp.json")).unwrap();
        let mut simulation = example["base"].clone();
        edit(&mut simulation);
        simulation
    }

    fn refused_field(refusal: Refusal) -> (String, String) {
        match refusal {
            Refusal::Invalid { field, message } => (field, message),
            other => panic!("expected an invalid document, got {other:?}"),
        }
    }

    #[tokio::test]
    async fn a_bad_accuracy_document_names_the_models_field() {
        let document = ramp_simulation(|s| s["beam"]["segments"][1]["length"] = json!(-0.001));
        let refusal = accuracy_document(&document, true).await.err().expect("refused");
        let (field, message) = refused_field(refusal);
        assert_eq!(field, "beam.segments[1].length");
        assert!(message.contains("-0.001"), "{message}");
    }

    #[tokio::test]
    async fn a_field_with_spaces_in_its_message_keeps_its_message_whole() {
        // The message is never split at a `: ` of its own.
        let document = ramp_simulation(|s| s["beam"]["width"] = json!("wide"));
        let (field, message) =
            refused_field(accuracy_document(&document, true).await.err().expect("refused"));
        assert_eq!(field, "beam.width");
        assert!(!message.is_empty() && !message.starts_with("beam.width"), "{message}");
    }

    #[test]
    fn design_errors_keep_their_field_and_internal_ones_are_not_the_clients() {
        let refusal = Refusal::from(DesignError::limit("algorithm.population", "at most 10"));
        assert_eq!(refused_field(refusal), ("algorithm.population".into(), "at most 10".into()));
        let refusal =
            Refusal::from(DesignError::input("variables[0] (/beam/x)", "must be ≥ 0: got -1"));
        assert_eq!(
            refused_field(refusal),
            ("variables[0] (/beam/x)".into(), "must be ≥ 0: got -1".into())
        );
        assert!(matches!(
            Refusal::from(DesignError::Internal("a bug".into())),
            Refusal::Internal(_)
        ));
    }
}
