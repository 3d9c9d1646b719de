//! `beamopt optimize`: NSGA-II on a problem document, locally, with a progress bar; writes the
//! result document (front with shapes, hypervolume history, failures, checkpoint) and optionally
//! SVG figures. `--resume` continues from a checkpoint.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

use beamopt::design::algorithm::{config_document, Overrides};
use beamopt::design::{figures, DesignProblem, DesignReport};
use beamopt::optim::{self, Checkpoint, Control, Generation, Individual, Nsga2Config, RunResult};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use serde_json::{Map, Value};

use super::sweep::{output_dir, with_threads, write_file};

/// Arguments of `beamopt optimize`.
#[derive(clap::Args)]
pub struct Args {
    /// Problem document to read, or `-` for standard input.
    pub file: String,
    /// Continue the run saved in this checkpoint (a checkpoint.json or a result.json).
    #[arg(long, value_name = "CHECKPOINT")]
    pub resume: Option<PathBuf>,
    /// Print the result document on standard output (and hide the progress bar).
    #[arg(long)]
    pub json: bool,
    /// Population size (overrides algorithm.population).
    #[arg(long, value_name = "P")]
    pub population: Option<usize>,
    /// Generations to run (overrides algorithm.generations; with --resume, the total to reach).
    #[arg(long, value_name = "G")]
    pub generations: Option<usize>,
    /// Random seed (overrides algorithm.seed).
    #[arg(long, value_name = "S")]
    pub seed: Option<u64>,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "T")]
    pub threads: Option<usize>,
    /// Directory for result.json and checkpoint.json (and the SVG figures with --svg).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Write front.svg (pairwise projections) and shapes.svg (the best design of each objective).
    #[arg(long)]
    pub svg: bool,
}

/// The result document of an optimisation.
#[derive(Serialize)]
struct ResultDocument {
    objectives: Vec<String>,
    front: Vec<FrontDesign>,
    /// Hypervolume of the front after each generation.
    hypervolume: Vec<f64>,
    failures: Vec<FailureRecord>,
    evaluations: usize,
    generations: usize,
    stopped_by: String,
    elapsed_seconds: f64,
    checkpoint: Checkpoint,
}

#[derive(Serialize)]
struct FrontDesign {
    variables: Map<String, Value>,
    objectives: Map<String, Value>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    constraints: Vec<f64>,
    #[serde(flatten)]
    simulated: Option<Simulated>,
    /// Set if the design could not be simulated again for its shape (never expected: evaluations are pure).
    #[serde(skip_serializing_if = "Option::is_none")]
    failure: Option<String>,
}

#[derive(Serialize)]
struct Simulated {
    tip: beamopt::design::Tip,
    shape: Vec<[f64; 2]>,
}

#[derive(Serialize)]
struct FailureRecord {
    generation: usize,
    variables: Map<String, Value>,
    reason: String,
}

pub fn run(args: Args) -> Result<(), String> {
    let text = super::input::read_document(&args.file)?;
    let problem = DesignProblem::from_text(&text)?;
    let overrides =
        Overrides { population: args.population, generations: args.generations, seed: args.seed };
    let config_json = config_document(&problem, &overrides)?;
    let config: Nsga2Config = parse_config(&config_json)?;
    let checkpoint = match &args.resume {
        Some(path) => Some(read_checkpoint(path)?),
        None => None,
    };
    if checkpoint.is_some() && (args.population.is_some() || args.seed.is_some()) {
        eprintln!("warning: --population and --seed are taken from the checkpoint when resuming");
    }
    let progress = progress_bar(args.json, &config, problem.objective_kinds());
    let started = Instant::now();
    let kinds = problem.objective_kinds().to_vec();
    let on_generation = |g: &Generation| {
        progress.set_position(g.generation as u64);
        progress.set_message(progress_message(g, &kinds));
        Control::Continue
    };
    let outcome = with_threads(args.threads, || match checkpoint {
        Some(checkpoint) => {
            optim::resume(&problem, checkpoint, config.termination.clone(), on_generation)
        }
        None => optim::optimize(&problem, &config, on_generation),
    })?;
    progress.finish_and_clear();
    let result = outcome?;
    let elapsed = started.elapsed().as_secs_f64();
    let document = with_threads(args.threads, || result_document(&problem, result, elapsed))?;
    let json = serde_json::to_string_pretty(&document).map_err(|e| e.to_string())?;
    let out = output_dir(args.out.as_deref(), args.svg)?;
    if let Some(dir) = &out {
        write_file(&dir.join("result.json"), &json)?;
        let checkpoint = serde_json::to_string(&document.checkpoint).map_err(|e| e.to_string())?;
        write_file(&dir.join("checkpoint.json"), &checkpoint)?;
        if args.svg {
            write_file(&dir.join("front.svg"), &front_svg(&document))?;
            write_file(&dir.join("shapes.svg"), &shapes_svg(&problem, &document)?)?;
        }
    }
    if args.json {
        println!("{json}");
    } else {
        print_summary(&document, out.as_deref());
    }
    Ok(())
}

fn parse_config(config: &Value) -> Result<Nsga2Config, String> {
    serde_path_to_error::deserialize(config.clone()).map_err(|e| {
        let path = e.path().to_string();
        let path = path.strip_prefix("termination.").unwrap_or(&path).to_string();
        format!("algorithm.{path}: {}", e.into_inner())
    })
}

fn read_checkpoint(path: &std::path::Path) -> Result<Checkpoint, String> {
    let text =
        std::fs::read_to_string(path).map_err(|e| format!("--resume {}: {e}", path.display()))?;
    let mut value: Value =
        serde_json::from_str(&text).map_err(|e| format!("--resume {}: {e}", path.display()))?;
    // A result document carries its checkpoint; accept either.
    if let Some(inner) = value.get_mut("checkpoint") {
        value = inner.take();
    }
    serde_json::from_value(value)
        .map_err(|e| format!("--resume {}: not a checkpoint: {e}", path.display()))
}

fn progress_bar(json: bool, config: &Nsga2Config, _kinds: &[String]) -> ProgressBar {
    if json || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = match config.termination.generations {
        Some(g) => ProgressBar::new(g as u64),
        None => ProgressBar::new_spinner(),
    };
    let template = "gen {pos}/{len} [{bar:24}] {msg} · ETA {eta}";
    if let Ok(style) = ProgressStyle::with_template(template) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar
}

fn progress_message(g: &Generation, kinds: &[String]) -> String {
    let mut parts = vec![format!("{} evals", g.evaluations), format!("HV {:.4e}", g.hypervolume)];
    for (k, kind) in kinds.iter().enumerate() {
        let best = g
            .population
            .iter()
            .filter(|i| i.failure.is_none())
            .map(|i| i.objectives[k])
            .fold(f64::INFINITY, f64::min);
        parts.push(format!("{kind} {best:.3e}"));
    }
    parts.join(" · ")
}

fn result_document(problem: &DesignProblem, result: RunResult, elapsed: f64) -> ResultDocument {
    use rayon::prelude::*;
    let kinds = problem.objective_kinds().to_vec();
    let feasible: Vec<&Individual> = result.front.iter().filter(|i| i.failure.is_none()).collect();
    // Shapes are not part of an evaluation's answer; simulating the front again is cheap and exact.
    let front = feasible
        .par_iter()
        .map(|individual| {
            let report: Result<DesignReport, String> = problem.report(&individual.x);
            let (simulated, failure) = match report {
                Ok(r) => (Some(Simulated { tip: r.tip, shape: r.shape }), None),
                Err(reason) => (None, Some(reason)),
            };
            FrontDesign {
                variables: problem.named_variables(&individual.x),
                objectives: kinds
                    .iter()
                    .cloned()
                    .zip(individual.objectives.iter().map(|&v| Value::from(v)))
                    .collect(),
                constraints: individual.constraints.clone(),
                simulated,
                failure,
            }
        })
        .collect();
    let failures = result
        .failures
        .iter()
        .map(|f| FailureRecord {
            generation: f.generation,
            variables: problem.named_variables(&f.x),
            reason: f.reason.clone(),
        })
        .collect();
    ResultDocument {
        objectives: kinds,
        front,
        hypervolume: result.hypervolume_history,
        failures,
        evaluations: result.evaluations,
        generations: result.generations,
        stopped_by: format!("{:?}", result.stopped_by).to_lowercase(),
        elapsed_seconds: elapsed,
        checkpoint: result.checkpoint,
    }
}

fn objective_vector(design: &FrontDesign, kinds: &[String]) -> Vec<f64> {
    kinds
        .iter()
        .map(|k| design.objectives.get(k).and_then(Value::as_f64).unwrap_or(f64::NAN))
        .collect()
}

fn front_svg(document: &ResultDocument) -> String {
    let points: Vec<(Vec<f64>, String)> = document
        .front
        .iter()
        .map(|d| {
            let values = objective_vector(d, &document.objectives);
            let tip = figures::caption(&document.objectives, &values);
            (values, tip)
        })
        .collect();
    let title = format!(
        "Pareto front: {} designs after {} generations",
        points.len(),
        document.generations
    );
    figures::front_projections(&document.objectives, &points, &title)
}

/// The best design of each objective (the paper's highlighted designs), each drawn once.
fn shapes_svg(problem: &DesignProblem, document: &ResultDocument) -> Result<String, String> {
    let kinds = &document.objectives;
    let mut chosen: Vec<(String, usize)> = Vec::new();
    for (k, kind) in kinds.iter().enumerate() {
        let best = document.front.iter().enumerate().filter(|(_, d)| d.simulated.is_some()).min_by(
            |a, b| objective_vector(a.1, kinds)[k].total_cmp(&objective_vector(b.1, kinds)[k]),
        );
        if let Some((index, _)) = best {
            match chosen.iter_mut().find(|(_, i)| *i == index) {
                Some((title, _)) => title.push_str(&format!(", {kind}")),
                None => chosen.push((format!("best {kind}"), index)),
            }
        }
    }
    let mut designs = Vec::new();
    for (title, index) in chosen {
        let design = &document.front[index];
        let x = problem.point_from_named(&Value::Object(design.variables.clone()), "front")?;
        let simulated = design.simulated.as_ref().map(|s| s.shape.clone()).unwrap_or_default();
        designs.push((title, objective_vector(design, kinds), problem.document(&x)?, simulated));
    }
    Ok(figures::design_shapes(kinds, &designs, "Designs of the front"))
}

fn print_summary(document: &ResultDocument, out: Option<&std::path::Path>) {
    println!(
        "{} generations, {} evaluations in {:.2} s (stopped by {}); {} designs on the front, {} failed evaluations",
        document.generations,
        document.evaluations,
        document.elapsed_seconds,
        document.stopped_by,
        document.front.len(),
        document.failures.len()
    );
    if let Some(hv) = document.hypervolume.last() {
        println!("hypervolume {hv:.6e}");
    }
    for (k, kind) in document.objectives.iter().enumerate() {
        let best = document.front.iter().min_by(|a, b| {
            objective_vector(a, &document.objectives)[k]
                .total_cmp(&objective_vector(b, &document.objectives)[k])
        });
        if let Some(design) = best {
            let values = objective_vector(design, &document.objectives);
            println!(
                "best {kind}: {}  {}",
                figures::caption(&document.objectives, &values),
                Value::Object(design.variables.clone())
            );
        }
    }
    if let Some(dir) = out {
        println!("written to {}", dir.display());
    }
}
