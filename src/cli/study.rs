//! `beamopt study accuracy [FILE]`: what accuracy costs in time.
//!
//! Runs [`beamopt::model::accuracy`] on the case study and the tip-load elastica (or on the scene
//! of a simulation document), prints one markdown table per scene with the Pareto-optimal rows
//! marked, measures the named presets, suggests presets from the frontier, and plots error
//! against time to `DIR/accuracy.svg`.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use serde::Serialize;

use beamopt::model::accuracy::{self, Plan, Row, Subject, SubjectStudy, SHAPE_POINTS};
use beamopt::model::config::SolverConfig;
use beamopt::model::document::Simulation;
use beamopt::model::objectives::{Objective, Target};

#[path = "study_plot.rs"]
mod plot;

#[derive(clap::Subcommand)]
pub enum Command {
    /// Error against time for every discretisation, resolution and tolerance.
    Accuracy {
        /// Simulation document, or `-` for standard input (default: the case study and the
        /// tip-load elastica).
        file: Option<String>,
        /// Directory for `accuracy.svg`.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Print the study as JSON instead of markdown.
        #[arg(long)]
        json: bool,
        /// A small grid with one timing run per cell (a smoke test; times are not medians).
        #[arg(long)]
        quick: bool,
    },
}

pub fn run(command: Command) -> Result<(), String> {
    match command {
        Command::Accuracy { file, out, json, quick } => accuracy_study(file, out, json, quick),
    }
}

/// Tip-error bounds (relative to L) the suggested presets must meet.
const PRESET_BOUNDS: [(&str, f64); 3] = [("fast", 1e-4), ("balanced", 1e-6), ("accurate", 1e-9)];

#[derive(Serialize)]
struct Report {
    studies: Vec<SubjectStudy>,
    presets: Vec<PresetRow>,
    suggestions: Vec<Suggestion>,
    quick: bool,
    elapsed_s: f64,
}

#[derive(Serialize)]
struct PresetRow {
    subject: String,
    preset: &'static str,
    row: Row,
}

#[derive(Serialize)]
struct Suggestion {
    subject: String,
    preset: &'static str,
    tip_bound: f64,
    /// The fastest measured row within the bound, if any.
    row: Option<Row>,
}

fn accuracy_study(
    file: Option<String>,
    out: PathBuf,
    json: bool,
    quick: bool,
) -> Result<(), String> {
    let started = Instant::now();
    let plan = if quick { Plan::quick() } else { Plan::full() };
    let subjects = match &file {
        Some(path) => vec![subject_from_file(path)?],
        None => vec![Subject::case_study(), Subject::elastica()],
    };
    let mut studies = Vec::new();
    let mut presets = Vec::new();
    let mut suggestions = Vec::new();
    for subject in &subjects {
        let study = accuracy::run(subject, &plan)
            .map_err(|e| format!("{}: the reference solution failed: {e}", subject.name))?;
        for name in SolverConfig::PRESETS {
            let Some(preset) = SolverConfig::preset(name) else { continue };
            let row = accuracy::measure_preset(subject, &preset, &study.reference, plan.timing);
            presets.push(PresetRow { subject: subject.name.clone(), preset: name, row });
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
    }
    let svg = plot::accuracy_svg(&studies);
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let svg_path = out.join("accuracy.svg");
    std::fs::write(&svg_path, svg).map_err(|e| format!("{}: {e}", svg_path.display()))?;
    let report =
        Report { studies, presets, suggestions, quick, elapsed_s: started.elapsed().as_secs_f64() };
    let text = if json {
        serde_json::to_string_pretty(&report).map_err(|e| format!("writing the study: {e}"))?
    } else {
        markdown(&report, &plan, &svg_path.display().to_string())
    };
    // Not `println!`: a closed pipe (`| head`) is an error to report, not a panic.
    let mut stdout = std::io::stdout().lock();
    writeln!(stdout, "{text}").map_err(|e| format!("writing the study: {e}"))
}

/// The subject of a simulation document: its beam, scene and solver settings, and its shape
/// objective's target (the M-shape with 100 points if it has none).
fn subject_from_file(path: &str) -> Result<Subject, String> {
    let text = super::input::read_document(path)?;
    let value: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{path}: not JSON: {e}"))?;
    let simulation = Simulation::from_json(&value).map_err(|e| format!("{path}: {e}"))?;
    let (target, shape_points) = simulation
        .objectives
        .iter()
        .find_map(|o| match o {
            Objective::Shape { target, points } => Some((target.clone(), *points)),
            _ => None,
        })
        .unwrap_or((Target::MShape, SHAPE_POINTS));
    Ok(Subject {
        name: path.to_string(),
        beam: simulation.beam,
        scene: simulation.scene,
        base: simulation.solver,
        target,
        shape_points,
        exact: None,
    })
}

fn sci(value: f64) -> String {
    format!("{value:.2e}")
}

fn optional(value: Option<f64>) -> String {
    value.map_or_else(|| "—".into(), sci)
}

fn markdown(report: &Report, plan: &Plan, svg_path: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Accuracy against time{}\n", if report.quick { " (quick)" } else { "" });
    let _ = writeln!(
        s,
        "Tip error: distance from the reference tip over L. f_shape and f_work errors: relative \
         to the reference values. Time: median of ≥ {} repetitions and ≥ {} ms per cell, one \
         evaluation = solve + objectives. ★ = Pareto-optimal in (tip error, time) within the \
         scene.\n",
        plan.timing.min_repetitions,
        plan.timing.min_total.as_millis()
    );
    for study in &report.studies {
        write_study(&mut s, study);
    }
    let _ = writeln!(s, "## Presets (measured)\n");
    let _ = writeln!(
        s,
        "| scene | preset | method | elements | tolerance | tip error / L | f_shape rel. error \
         | f_work rel. error | Newton it. | time (µs) |"
    );
    let _ = writeln!(s, "|---|---|---|---:|---:|---:|---:|---:|---:|---:|");
    for p in &report.presets {
        let _ = writeln!(s, "| {} | {} | {} |", p.subject, p.preset, row_cells(&p.row));
    }
    let _ = writeln!(s, "\n## Fastest measured row within each preset's tip-error bound\n");
    let _ = writeln!(
        s,
        "| scene | preset | bound | method | elements | tolerance | tip error / L | f_shape rel. \
         error | f_work rel. error | Newton it. | time (µs) |"
    );
    let _ = writeln!(s, "|---|---|---:|---|---:|---:|---:|---:|---:|---:|---:|");
    for g in &report.suggestions {
        let cells = g.row.as_ref().map_or_else(|| "none | | | | | | | |".to_string(), row_cells);
        let _ = writeln!(s, "| {} | {} | {:e} | {} |", g.subject, g.preset, g.tip_bound, cells);
    }
    let _ = writeln!(s, "\nPlot: {svg_path}. Study run time: {:.1} s.", report.elapsed_s);
    s
}

fn write_study(s: &mut String, study: &SubjectStudy) {
    let r = &study.reference;
    let _ = writeln!(s, "## {}\n", study.name);
    let _ = writeln!(
        s,
        "Reference: {}; tip ({:.12e}, {:.12e}) m, f_shape {:.12e}, f_work {}.",
        r.description,
        r.tip[0],
        r.tip[1],
        r.shape,
        r.work.map_or_else(|| "0 (not compared)".into(), |w| format!("{w:.12e} J"))
    );
    let _ = writeln!(
        s,
        "Converged solution fem-p3/{} against fem-p3/{} (tolerance {:e}): tip {} L, f_shape {}, \
         f_work {}.",
        r.converged.elements,
        r.converged.check_elements,
        r.converged.tolerance,
        sci(r.check.tip),
        optional(r.check.shape),
        optional(r.check.work)
    );
    if let Some(exact) = &r.versus_exact {
        let _ = writeln!(
            s,
            "Converged fem-p3/{} against the exact solution: tip {} L, f_shape {}.",
            r.converged.elements,
            sci(exact.tip),
            optional(exact.shape)
        );
    }
    if r.closed_form {
        let _ = writeln!(
            s,
            "No load depends on the shape: every cell is the exact closed-form solution."
        );
    }
    let _ = writeln!(
        s,
        "\n| method | elements | tolerance | tip error / L | f_shape rel. error | f_work rel. error \
         | Newton it. | time (µs) | Pareto |"
    );
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|---:|---:|:-:|");
    for row in &study.rows {
        let mark = if row.pareto { "★" } else { "" };
        let _ = writeln!(s, "| {} | {mark} |", row_cells(row));
    }
    let _ = writeln!(s);
}

/// method | elements | tolerance | tip | shape | work | iterations | time (no outer pipes).
fn row_cells(row: &Row) -> String {
    let head = format!("{} | {} | {:e}", row.method.name(), row.elements, row.tolerance);
    match (&row.measured, &row.failure) {
        (Some(m), _) => format!(
            "{head} | {} | {} | {} | {} | {:.0}",
            sci(m.errors.tip),
            optional(m.errors.shape),
            optional(m.errors.work),
            m.newton_iterations,
            m.time_us
        ),
        (None, failure) => format!(
            "{head} | failed: {} | | | |",
            failure.as_deref().unwrap_or("no result").replace('|', "/")
        ),
    }
}
