//! What accuracy costs in time, as `beamopt study accuracy --json` prints it and the service's
//! accuracy jobs return it: the error/time grid of every discretisation for each subject, the
//! named presets measured, and the fastest row within each preset's tip-error bound.

use std::time::Instant;

use serde::Serialize;
use serde_json::Value;

use crate::model::accuracy::{self, Plan, Row, Subject, SubjectStudy, SHAPE_POINTS};
use crate::model::config::SolverConfig;
use crate::model::document::Simulation;
use crate::model::error::{InputError, SolveError};
use crate::model::objectives::{Objective, Target};

/// Tip-error bounds (relative to L) the suggested presets must meet.
pub const PRESET_BOUNDS: [(&str, f64); 3] =
    [("fast", 1e-4), ("balanced", 1e-6), ("accurate", 1e-9)];

#[derive(Debug, Serialize)]
pub struct AccuracyReport {
    pub studies: Vec<SubjectStudy>,
    pub presets: Vec<PresetRow>,
    pub suggestions: Vec<Suggestion>,
    pub quick: bool,
    pub elapsed_s: f64,
}

#[derive(Debug, Serialize)]
pub struct PresetRow {
    pub subject: String,
    pub preset: &'static str,
    /// What `row` does not show: the path's Newton tolerance (`row.tolerance` is the answer's)
    /// and how often the answer's mesh is the path's halved.
    pub path_tolerance: f64,
    pub final_refinements: usize,
    pub row: Row,
}

#[derive(Debug, Serialize)]
pub struct Suggestion {
    pub subject: String,
    pub preset: &'static str,
    pub tip_bound: f64,
    /// The fastest measured row within the bound, if any.
    pub row: Option<Row>,
}

/// A subject whose reference solution the solver could not find.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{subject}: the reference solution failed: {source}")]
pub struct StudyError {
    pub subject: String,
    #[source]
    pub source: SolveError,
}

/// Runs the study on every subject: the full grid, or with `quick` a small one with one timing
/// run per cell (a smoke test; times are not medians). `progress` is called after each subject.
pub fn study(
    subjects: &[Subject],
    quick: bool,
    mut progress: impl FnMut(usize),
) -> Result<AccuracyReport, StudyError> {
    let started = Instant::now();
    let plan = if quick { Plan::quick() } else { Plan::full() };
    let mut studies = Vec::new();
    let mut presets = Vec::new();
    let mut suggestions = Vec::new();
    for (done, subject) in subjects.iter().enumerate() {
        let study = accuracy::run(subject, &plan)
            .map_err(|source| StudyError { subject: subject.name.clone(), source })?;
        for name in SolverConfig::PRESETS {
            let Some(preset) = SolverConfig::preset(name) else { continue };
            let row = accuracy::measure_preset(subject, &preset, &study.reference, plan.timing);
            presets.push(PresetRow {
                subject: subject.name.clone(),
                preset: name,
                path_tolerance: preset.path_tolerance(),
                final_refinements: preset.final_refinements,
                row,
            });
        }
        for (preset, tip_bound) in PRESET_BOUNDS {
            suggestions.push(Suggestion {
                subject: subject.name.clone(),
                preset,
                tip_bound,
                row: accuracy::fastest_within(&study.rows, tip_bound).cloned(),
            });
        }
        studies.push(study);
        progress(done + 1);
    }
    Ok(AccuracyReport {
        studies,
        presets,
        suggestions,
        quick,
        elapsed_s: started.elapsed().as_secs_f64(),
    })
}

/// The subject of a simulation document: its beam, scene and solver settings, and its shape
/// objective's target (the M-shape with 100 points if it has none). Errors name the field.
pub fn subject_from_document(document: &Value, name: &str) -> Result<Subject, InputError> {
    let simulation = Simulation::from_json(document)?;
    let (target, shape_points) = simulation
        .objectives
        .iter()
        .find_map(|o| match o {
            Objective::Shape { target, points } => Some((target.clone(), *points)),
            _ => None,
        })
        .unwrap_or((Target::MShape, SHAPE_POINTS));
    Ok(Subject {
        name: name.to_string(),
        beam: simulation.beam,
        scene: simulation.scene,
        base: simulation.solver,
        target,
        shape_points,
        exact: None,
    })
}
