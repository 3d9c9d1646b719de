//! What a job carries besides its status, typed: its progress, the document its worker runs and
//! the layout of its stored fronts. Each is stored as JSON text, written as the store has always
//! written it ([`stored_json`]: keys in alphabetical order), so rows written before these types
//! existed read back unchanged and new rows are byte for byte what they were.

use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::JobKind;
use crate::optim::Variable;

/// How far a job has come, as clients read it.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Progress {
    Optimization(OptimizationProgress),
    /// Sweeps and accuracy studies.
    Count(CountProgress),
}

/// An optimisation's progress. Fields in alphabetical order: the order in which clients have
/// always received them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OptimizationProgress {
    /// Evaluations so far, the initial population's included.
    pub evaluations: u64,
    /// Evaluations that failed.
    pub failures: u64,
    /// The last stored generation (0 before the first).
    pub generation: u64,
    /// The run's generation budget, if it has one.
    pub generations: Option<u64>,
    /// Of the last stored generation's front; null before the first.
    pub hypervolume: Option<f64>,
}

/// A sweep's designs (an accuracy study: its one study) done of the total. Fields in
/// alphabetical order, as for [`OptimizationProgress`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct CountProgress {
    pub done: u64,
    pub failures: u64,
    pub total: u64,
}

impl OptimizationProgress {
    /// Before the first generation, of a run with this generation budget.
    pub fn start(generations: Option<u64>) -> Self {
        Self { evaluations: 0, failures: 0, generation: 0, generations, hypervolume: None }
    }
}

impl CountProgress {
    /// Nothing done of `total`.
    pub fn start(total: u64) -> Self {
        Self { done: 0, failures: 0, total }
    }
}

impl From<OptimizationProgress> for Progress {
    fn from(progress: OptimizationProgress) -> Self {
        Self::Optimization(progress)
    }
}

impl From<CountProgress> for Progress {
    fn from(progress: CountProgress) -> Self {
        Self::Count(progress)
    }
}

impl Progress {
    /// Decodes the stored progress of a job of `kind`.
    pub(super) fn read(kind: JobKind, text: &str) -> serde_json::Result<Self> {
        Ok(match kind {
            JobKind::Optimization => Self::Optimization(serde_json::from_str(text)?),
            JobKind::Sweep | JobKind::Accuracy => Self::Count(serde_json::from_str(text)?),
        })
    }
}

/// The document a job's worker runs; its variant is the job's kind.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum RunDocument {
    /// The problem document, with references to other jobs resolved.
    Optimization(Value),
    /// The sweep document.
    Sweep(Value),
    Accuracy(AccuracyRun),
}

/// An accuracy study of one simulation document.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AccuracyRun {
    /// The small grid of discretisations instead of the full one.
    pub quick: bool,
    pub simulation: Value,
}

impl RunDocument {
    pub fn kind(&self) -> JobKind {
        match self {
            Self::Optimization(_) => JobKind::Optimization,
            Self::Sweep(_) => JobKind::Sweep,
            Self::Accuracy(_) => JobKind::Accuracy,
        }
    }

    /// Decodes the stored run document of a job of `kind`.
    pub(super) fn read(kind: JobKind, text: &str) -> serde_json::Result<Self> {
        Ok(match kind {
            JobKind::Optimization => Self::Optimization(serde_json::from_str(text)?),
            JobKind::Sweep => Self::Sweep(serde_json::from_str(text)?),
            JobKind::Accuracy => Self::Accuracy(serde_json::from_str(text)?),
        })
    }
}

/// The names of an optimisation's stored fronts: its variables and objective kinds, fixed when
/// it is submitted (fronts are stored as bare numbers; `jobs::layout` names them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Layout {
    pub variables: Vec<Variable>,
    pub objectives: Vec<String>,
}

/// What reading a job's fronts needs: the document its worker runs (and so its kind) and, for an
/// optimisation, the layout of its fronts.
#[derive(Debug, Clone, PartialEq)]
pub struct StoredRun {
    pub document: RunDocument,
    /// Present exactly for an optimisation.
    pub layout: Option<Layout>,
}

/// JSON text as the store has always written it: through [`Value`], whose objects keep their
/// keys in alphabetical order (serde_json without `preserve_order`).
pub(super) fn stored_json(value: &impl Serialize) -> serde_json::Result<String> {
    serde_json::to_value(value).map(|value| value.to_string())
}

#[cfg(test)]
mod tests {
    use serde_json::json;

    use super::*;

    /// The progress JSON the service wrote before it was typed, as it built it.
    fn untyped_optimization(generations: Value, hypervolume: Value) -> String {
        json!({
            "generation": 3,
            "generations": generations,
            "evaluations": 120,
            "failures": 2,
            "hypervolume": hypervolume,
        })
        .to_string()
    }

    #[test]
    fn old_progress_rows_read_back_and_are_written_byte_for_byte() {
        for (generations, hypervolume) in
            [(json!(10), json!(0.123_456_789_012_345_67)), (json!(null), json!(null))]
        {
            let old = untyped_optimization(generations.clone(), hypervolume.clone());
            let read = Progress::read(JobKind::Optimization, &old).unwrap();
            let Progress::Optimization(progress) = &read else { panic!("{read:?}") };
            assert_eq!(progress.generations, generations.as_u64());
            assert_eq!(progress.hypervolume, hypervolume.as_f64());
            assert_eq!((progress.generation, progress.evaluations, progress.failures), (3, 120, 2));
            // Stored and sent to clients as the same text.
            assert_eq!(stored_json(&read).unwrap(), old);
            assert_eq!(serde_json::to_string(&read).unwrap(), old);
        }
        let old = json!({"done": 4, "total": 9, "failures": 1}).to_string();
        for kind in [JobKind::Sweep, JobKind::Accuracy] {
            let read = Progress::read(kind, &old).unwrap();
            assert_eq!(read, Progress::Count(CountProgress { done: 4, failures: 1, total: 9 }));
            assert_eq!(serde_json::to_string(&read).unwrap(), old);
        }
    }

    #[test]
    fn a_progress_of_another_kind_is_refused_naming_the_field() {
        let count = json!({"done": 0, "total": 1, "failures": 0}).to_string();
        let error = Progress::read(JobKind::Optimization, &count).unwrap_err();
        assert!(error.to_string().contains("evaluations"), "{error}");
    }

    #[test]
    fn starts_are_the_progress_submissions_always_stored() {
        let optimization = Progress::from(OptimizationProgress::start(None));
        let old = json!({"generation": 0, "generations": null, "evaluations": 0, "failures": 0,
                         "hypervolume": null});
        assert_eq!(stored_json(&optimization).unwrap(), old.to_string());
        let sweep = Progress::from(CountProgress::start(12));
        assert_eq!(
            stored_json(&sweep).unwrap(),
            json!({"done": 0, "total": 12, "failures": 0}).to_string()
        );
    }

    #[test]
    fn old_run_documents_and_layouts_read_back_unchanged() {
        let simulation = json!({"beam": {"segments": [{"length": 0.1}]}, "load": [-0.0, 1e-300]});
        let old = json!({"simulation": simulation, "quick": true}).to_string();
        let read = RunDocument::read(JobKind::Accuracy, &old).unwrap();
        assert_eq!(read, RunDocument::Accuracy(AccuracyRun { quick: true, simulation }));
        assert_eq!(stored_json(&read).unwrap(), old);

        let problem = json!({"variables": [{"name": "t", "pointer": "/beam/t"}], "z": -0.0});
        for kind in [JobKind::Optimization, JobKind::Sweep] {
            let read = RunDocument::read(kind, &problem.to_string()).unwrap();
            assert_eq!(read.kind(), kind);
            assert_eq!(stored_json(&read).unwrap(), problem.to_string());
        }

        let variables = json!([
            {"kind": "real", "name": "t", "min": 1e-5, "max": 2e-4},
            {"kind": "simplex", "name": "lengths", "size": 3, "total": 0.3, "min_fraction": 0.1},
        ]);
        let layout = Layout {
            variables: serde_json::from_value(variables.clone()).unwrap(),
            objectives: vec!["f_shape".into(), "f_energy".into()],
        };
        let old = serde_json::to_value(&layout).unwrap().to_string();
        assert_eq!(serde_json::from_str::<Layout>(&old).unwrap(), layout);
        assert_eq!(stored_json(&layout).unwrap(), old);
    }
}
