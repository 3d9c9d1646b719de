//! `beamopt study accuracy [FILE]`: what accuracy costs in time.
//!
//! Runs [`beamopt::model::accuracy`] on the case study and the tip-load elastica (or on the scene
//! of a simulation document), prints one markdown table per scene with the Pareto-optimal rows
//! marked, measures the named presets, suggests presets from the frontier, and plots error
//! against time to `DIR/accuracy.svg`.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::PathBuf;

use beamopt::design::accuracy_study::{study, subject_from_document, AccuracyReport};
use beamopt::model::accuracy::{Plan, Row, Subject, SubjectStudy};
use beamopt::model::config::SolverConfig;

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

fn accuracy_study(
    file: Option<String>,
    out: PathBuf,
    json: bool,
    quick: bool,
) -> Result<(), String> {
    let plan = if quick { Plan::quick() } else { Plan::full() };
    let subjects = match &file {
        Some(path) => vec![subject_from_file(path)?],
        None => vec![Subject::case_study(), Subject::elastica()],
    };
    let report = study(&subjects, quick, |_| {}).map_err(|e| e.to_string())?;
    let svg = beamopt::design::svg::accuracy::render(&report.studies);
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let svg_path = out.join("accuracy.svg");
    std::fs::write(&svg_path, svg).map_err(|e| format!("{}: {e}", svg_path.display()))?;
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
    subject_from_document(&value, path).map_err(|e| format!("{path}: {e}"))
}

fn sci(value: f64) -> String {
    format!("{value:.2e}")
}

fn optional(value: Option<f64>) -> String {
    value.map_or_else(|| "—".into(), sci)
}

fn markdown(report: &AccuracyReport, plan: &Plan, svg_path: &str) -> String {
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
    let _ = writeln!(s, "{}\n", preset_settings());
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

/// What the presets' rows do not show: the path's tolerance and the final refinements.
fn preset_settings() -> String {
    let described: Vec<String> = SolverConfig::PRESETS
        .iter()
        .filter_map(|&name| SolverConfig::preset(name).map(|c| (name, c)))
        .map(|(name, c)| {
            format!(
                "{name}: path at Newton tolerance {:e}, answer on the mesh halved {} times",
                c.path_tolerance(),
                c.final_refinements
            )
        })
        .collect();
    format!(
        "`elements` is the path's initial mesh and `tolerance` the answer's ({}).",
        described.join("; ")
    )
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
