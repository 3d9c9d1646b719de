//! Rows decoded into the domain's types, once for both dialects: a [`Record`]'s cells are read
//! by what they mean (an id, a time, a JSON document), whichever way the dialect stored them.

use chrono::{DateTime, Utc};
use serde_json::Value;
use uuid::Uuid;

use super::dialect::{Cell, Record};
use super::{
    AttemptRecord, FrontMatrix, GenerationRecord, GenerationSummary, Job, JobKind, JobStatus,
    Layout, Progress, RunDocument, StoreError, StoreResult, StoredRun,
};

impl Record {
    fn cell(&self, name: &'static str) -> StoreResult<&Cell> {
        self.columns
            .iter()
            .find(|(column, _)| column == name)
            .map(|(_, cell)| cell)
            .ok_or_else(|| StoreError::corrupt(name, "column missing"))
    }

    fn wrong(name: &'static str, cell: &Cell) -> StoreError {
        StoreError::corrupt(name, format!("unexpected value {cell:?}"))
    }

    pub fn int(&self, name: &'static str) -> StoreResult<i64> {
        match self.cell(name)? {
            Cell::Int(i) => Ok(*i),
            other => Err(Self::wrong(name, other)),
        }
    }

    pub fn count(&self, name: &'static str) -> StoreResult<u64> {
        u64::try_from(self.int(name)?).map_err(|e| StoreError::corrupt(name, e))
    }

    pub fn real(&self, name: &'static str) -> StoreResult<f64> {
        match self.cell(name)? {
            Cell::Real(r) => Ok(*r),
            Cell::Int(i) => Ok(*i as f64),
            other => Err(Self::wrong(name, other)),
        }
    }

    pub fn flag(&self, name: &'static str) -> StoreResult<bool> {
        match self.cell(name)? {
            Cell::Bool(b) => Ok(*b),
            Cell::Int(i) => Ok(*i != 0),
            other => Err(Self::wrong(name, other)),
        }
    }

    pub fn opt_text(&self, name: &'static str) -> StoreResult<Option<String>> {
        match self.cell(name)? {
            Cell::Null => Ok(None),
            Cell::Text(t) => Ok(Some(t.clone())),
            other => Err(Self::wrong(name, other)),
        }
    }

    pub fn text(&self, name: &'static str) -> StoreResult<String> {
        self.opt_text(name)?.ok_or_else(|| StoreError::corrupt(name, "null"))
    }

    pub fn id(&self, name: &'static str) -> StoreResult<Uuid> {
        match self.cell(name)? {
            Cell::Id(id) => Ok(*id),
            Cell::Text(t) => Uuid::parse_str(t).map_err(|e| StoreError::corrupt(name, e)),
            other => Err(Self::wrong(name, other)),
        }
    }

    /// A time: PostgreSQL's `timestamptz`, SQLite's Unix milliseconds.
    pub fn opt_time(&self, name: &'static str) -> StoreResult<Option<DateTime<Utc>>> {
        match self.cell(name)? {
            Cell::Null => Ok(None),
            Cell::Time(t) => Ok(Some(*t)),
            Cell::Int(ms) => DateTime::from_timestamp_millis(*ms)
                .map(Some)
                .ok_or_else(|| StoreError::corrupt(name, format!("time {ms} out of range"))),
            other => Err(Self::wrong(name, other)),
        }
    }

    pub fn time(&self, name: &'static str) -> StoreResult<DateTime<Utc>> {
        self.opt_time(name)?.ok_or_else(|| StoreError::corrupt(name, "null"))
    }

    /// A JSON document, read from its text (so that its floats come back bit for bit).
    pub fn opt_json(&self, name: &'static str) -> StoreResult<Option<Value>> {
        self.opt_text(name)?
            .map(|text| serde_json::from_str(&text).map_err(|e| StoreError::corrupt(name, e)))
            .transpose()
    }

    /// Bytes as stored: a blob, or the UTF-8 of text an earlier version stored in the column.
    pub fn opt_bytes(&self, name: &'static str) -> StoreResult<Option<Vec<u8>>> {
        match self.cell(name)? {
            Cell::Null => Ok(None),
            Cell::Blob(b) => Ok(Some(b.clone())),
            Cell::Text(t) => Ok(Some(t.clone().into_bytes())),
            other => Err(Self::wrong(name, other)),
        }
    }

    pub fn json(&self, name: &'static str) -> StoreResult<Value> {
        self.opt_json(name)?.ok_or_else(|| StoreError::corrupt(name, "null"))
    }

    /// A JSON column decoded into a domain type by `decode`.
    pub fn decoded<T>(
        &self,
        name: &'static str,
        decode: impl FnOnce(&str) -> serde_json::Result<T>,
    ) -> StoreResult<T> {
        decode(&self.text(name)?).map_err(|e| StoreError::corrupt(name, e))
    }

    pub fn blob(&self, name: &'static str) -> StoreResult<&[u8]> {
        match self.cell(name)? {
            Cell::Blob(b) => Ok(b),
            other => Err(Self::wrong(name, other)),
        }
    }
}

fn kind(row: &Record) -> StoreResult<JobKind> {
    let kind = row.text("kind")?;
    JobKind::parse(&kind).ok_or_else(|| StoreError::corrupt("kind", &kind))
}

pub(super) fn job(row: &Record) -> StoreResult<Job> {
    let kind = kind(row)?;
    let status = row.text("status")?;
    Ok(Job {
        id: row.id("id")?,
        tenant: row.text("tenant")?,
        kind,
        status: JobStatus::parse(&status).ok_or_else(|| StoreError::corrupt("status", &status))?,
        label: row.opt_text("label")?,
        created_at: row.time("created_at")?,
        started_at: row.opt_time("started_at")?,
        finished_at: row.opt_time("finished_at")?,
        attempts: attempt(row, "attempts")?,
        progress: row.decoded("progress", |text| Progress::read(kind, text))?,
        error: row.opt_text("error")?,
    })
}

/// The run document of a job (of its kind) and, for an optimisation, its layout.
pub(super) fn run_document(row: &Record) -> StoreResult<RunDocument> {
    let kind = kind(row)?;
    row.decoded("run_document", |text| RunDocument::read(kind, text))
}

pub(super) fn stored_run(row: &Record) -> StoreResult<StoredRun> {
    let document = run_document(row)?;
    let layout: Option<Layout> = row.decoded("layout", |text| serde_json::from_str(text))?;
    if layout.is_none() && document.kind() == JobKind::Optimization {
        return Err(StoreError::corrupt("layout", "null for an optimisation"));
    }
    Ok(StoredRun { document, layout })
}

pub(super) fn attempt(row: &Record, name: &'static str) -> StoreResult<u32> {
    u32::try_from(row.int(name)?).map_err(|e| StoreError::corrupt(name, e))
}

/// Generations in order with their fronts' chains (see `front.rs`): each front decodes after
/// the one before it, from a keyframe on.
pub(super) fn generations(rows: &[Record]) -> StoreResult<Vec<GenerationRecord>> {
    let mut records: Vec<GenerationRecord> = Vec::with_capacity(rows.len());
    for row in rows {
        let generation = row.count("generation")?;
        let previous = records.last().map(|r| (r.generation, &r.front));
        let front = FrontMatrix::decode_after(row.blob("front")?, generation, previous)
            .map_err(|e| StoreError::corrupt("front", e))?;
        records.push(GenerationRecord {
            generation,
            evaluations: row.count("evaluations")?,
            hypervolume: row.real("hypervolume")?,
            elapsed_seconds: row.real("elapsed_seconds")?,
            front,
        });
    }
    Ok(records)
}

pub(super) fn generation_summary(row: &Record) -> StoreResult<GenerationSummary> {
    Ok(GenerationSummary {
        generation: row.count("generation")?,
        evaluations: row.count("evaluations")?,
        hypervolume: row.real("hypervolume")?,
        front_size: row.count("front_size")?,
        elapsed_seconds: row.real("elapsed_seconds")?,
    })
}

pub(super) fn attempt_record(row: &Record) -> StoreResult<AttemptRecord> {
    Ok(AttemptRecord {
        attempt: attempt(row, "attempt")?,
        worker: row.text("worker")?,
        started_at: row.time("started_at")?,
        ended_at: row.opt_time("ended_at")?,
        outcome: row.opt_text("outcome")?,
    })
}

#[cfg(test)]
mod tests {
    use serde_json::json;

    use super::*;
    use crate::store::OptimizationProgress;

    fn record(cells: Vec<(&str, Cell)>) -> Record {
        Record { columns: cells.into_iter().map(|(name, cell)| (name.to_string(), cell)).collect() }
    }

    fn text(value: &str) -> Cell {
        Cell::Text(value.to_string())
    }

    /// A job row as an earlier beamopt wrote it into SQLite, its progress built with `json!`.
    fn old_job_row(kind: &str, progress: &str) -> Record {
        record(vec![
            ("id", text("6f1c1a52-4a8e-4f59-9d4b-0a3c1e2b7d10")),
            ("tenant", text("acme")),
            ("kind", text(kind)),
            ("status", text("running")),
            ("label", Cell::Null),
            ("created_at", Cell::Int(1_765_000_000_000)),
            ("started_at", Cell::Int(1_765_000_001_000)),
            ("finished_at", Cell::Null),
            ("attempts", Cell::Int(1)),
            ("progress", text(progress)),
            ("error", Cell::Null),
        ])
    }

    /// A checkpoint is bytes: a blob as stored, an earlier version's JSON text as its UTF-8.
    #[test]
    fn a_checkpoint_reads_as_bytes_whichever_way_it_was_stored() {
        let row = record(vec![
            ("blob", Cell::Blob(vec![0xff, 0, 1])),
            ("old", text(r#"{"version":2}"#)),
            ("none", Cell::Null),
            ("number", Cell::Int(1)),
        ]);
        assert_eq!(row.opt_bytes("blob").unwrap(), Some(vec![0xff, 0, 1]));
        assert_eq!(row.opt_bytes("old").unwrap(), Some(br#"{"version":2}"#.to_vec()));
        assert_eq!(row.opt_bytes("none").unwrap(), None);
        assert!(matches!(row.opt_bytes("number"), Err(StoreError::Corrupt { what: "number", .. })));
    }

    #[test]
    fn an_old_job_row_decodes_into_typed_progress() {
        let old = json!({"generation": 4, "generations": 50, "evaluations": 400, "failures": 1,
                         "hypervolume": 0.75});
        let job = job(&old_job_row("optimization", &old.to_string())).unwrap();
        let expected = OptimizationProgress {
            evaluations: 400,
            failures: 1,
            generation: 4,
            generations: Some(50),
            hypervolume: Some(0.75),
        };
        assert_eq!(job.progress, Progress::Optimization(expected));
        // A sweep's row whose progress is an optimisation's is corrupt, and says which column.
        match super::job(&old_job_row("sweep", &old.to_string())) {
            Err(StoreError::Corrupt { what: "progress", .. }) => {}
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn an_old_run_row_decodes_and_an_optimisation_needs_its_layout() {
        let layout = json!({"objectives": ["f_shape"],
                            "variables": [{"kind": "real", "max": 2e-4, "min": 1e-5, "name": "t"}]});
        let problem = json!({"variables": [{"name": "t"}]});
        let row = |kind: &str, layout: &Value| {
            record(vec![
                ("kind", text(kind)),
                ("run_document", text(&problem.to_string())),
                ("layout", text(&layout.to_string())),
            ])
        };
        let run = stored_run(&row("optimization", &layout)).unwrap();
        assert_eq!(run.document, RunDocument::Optimization(problem.clone()));
        assert_eq!(run.layout.map(|l| l.objectives), Some(vec!["f_shape".to_string()]));
        assert_eq!(stored_run(&row("sweep", &Value::Null)).unwrap().layout, None);
        match stored_run(&row("optimization", &Value::Null)) {
            Err(StoreError::Corrupt { what: "layout", .. }) => {}
            other => panic!("{other:?}"),
        }
    }
}
