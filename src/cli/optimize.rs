//! `beamopt optimize`: NSGA-II on a problem document, locally, with a progress bar; writes the
//! result document (front with shapes, hypervolume history, failures, checkpoint) and optionally
//! SVG figures. `--resume` continues from a checkpoint.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use beamopt::cancel::CancelToken;
use beamopt::design::algorithm::Overrides;
use beamopt::design::run::{
    check_budget, parse_checkpoint, result_document, PreparedRun, ResultDocument,
};
use beamopt::design::{csv, figures, sensitivities, verify, DesignProblem};
use beamopt::limits::Limits;
use beamopt::optim::{Checkpoint, Control, Generation, Nsga2Config, Run};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::Value;

use super::checkpoint_writer::CheckpointWriter;
use super::sweep::{output_dir, with_threads, write_file};

use super::output::outln;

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
    /// Write front.csv (objectives, variables, tip of every front design) and generations.csv
    /// (the hypervolume history).
    #[arg(long)]
    pub csv: bool,
    /// Simulate every front design again at the accurate preset and flag those another design
    /// would then dominate.
    #[arg(long)]
    pub verify: bool,
    /// Give every front design the exact derivatives of its objectives and tip with respect to
    /// the problem's variables.
    #[arg(long)]
    pub sensitivities: bool,
}

pub fn run(args: Args) -> Result<(), String> {
    let limits = Limits::default();
    let text = super::input::read_document(&args.file)?;
    let document: Value = serde_json::from_str(&text).map_err(|e| format!("(document): {e}"))?;
    let overrides =
        Overrides { population: args.population, generations: args.generations, seed: args.seed };
    let PreparedRun { problem, config } =
        PreparedRun::from_json_with(&document, &overrides, &limits)?;
    let checkpoint = match &args.resume {
        Some(path) => Some(read_checkpoint(path)?),
        None => None,
    };
    if let Some(checkpoint) = &checkpoint {
        if args.population.is_some() || args.seed.is_some() {
            eprintln!(
                "warning: --population and --seed are taken from the checkpoint when resuming"
            );
        }
        let resumed = Nsga2Config {
            population: checkpoint.config.population,
            termination: config.termination.clone(),
            ..config.clone()
        };
        check_budget(&resumed, &limits)?;
    }
    // Where the result and the checkpoints go: --out; when resuming without it, the directory of
    // the checkpoint (the run continues where it was); with only --svg, the current directory.
    let out_dir = match (&args.out, &args.resume) {
        (Some(dir), _) => Some(dir.clone()),
        (None, Some(resume)) => {
            let dir = resume.parent().filter(|p| !p.as_os_str().is_empty());
            let dir = dir.map(PathBuf::from).unwrap_or_else(|| PathBuf::from("."));
            eprintln!("note: no --out given; writing the continued run to {}", dir.display());
            Some(dir)
        }
        (None, None) => None,
    };
    let out = output_dir(out_dir.as_deref(), args.svg || args.csv)?;
    if let Some(dir) = &out {
        check_writable(dir)?;
    }
    let interrupted = interrupt_token();
    let progress = progress_bar(args.json, &config, problem.objective_kinds());
    let started = Instant::now();
    let kinds = problem.objective_kinds().to_vec();
    let mut save_error: Option<String> = None;
    // Every generation, off the loop: the file is at most one generation behind the last
    // complete one, so a stopped run loses at most that one and the one in progress.
    let mut writer = out.as_ref().map(|dir| CheckpointWriter::spawn(dir.join("checkpoint.json")));
    let on_generation = |g: &Generation| {
        progress.set_position(g.generation as u64);
        progress.set_message(progress_message(g, &kinds));
        if let Some(writer) = writer.as_mut() {
            if let Err(e) = writer.write(g.checkpoint()) {
                save_error = Some(e);
                return Control::Stop;
            }
        }
        Control::Continue
    };
    let outcome = with_threads(args.threads, || {
        let run = match checkpoint {
            Some(checkpoint) => {
                Run::from_checkpoint(&problem, checkpoint, config.termination.clone())
            }
            None => Run::new(&problem, &config),
        };
        run.map(|run| run.with_cancel(interrupted.clone()).observe(on_generation))
    })?;
    progress.finish_and_clear();
    // Written before the final checkpoint below, which must not be overtaken.
    let flushed = writer.map_or(Ok(()), CheckpointWriter::finish);
    let result = outcome?;
    if let Some(error) = save_error.or(flushed.err()) {
        return Err(format!("writing the checkpoint: {error}"));
    }
    let elapsed = started.elapsed().as_secs_f64();
    let generations = result.generations;
    let mut document = with_threads(args.threads, || result_document(&problem, result, elapsed))?;
    if args.verify {
        let summary = with_threads(args.threads, || verify::verify_front(&problem, &mut document))?;
        eprintln!("{}", verify::describe(&summary));
    }
    if args.sensitivities {
        let seconds =
            with_threads(args.threads, || sensitivities::attach(&problem, &mut document))?;
        eprintln!("sensitivities of {} front designs in {seconds:.2} s", document.front.len());
    }
    let json = serde_json::to_string_pretty(&document).map_err(|e| e.to_string())?;
    if let Some(dir) = &out {
        write_file(&dir.join("result.json"), &json)?;
        let checkpoint = serde_json::to_string(&document.checkpoint).map_err(|e| e.to_string())?;
        write_file(&dir.join("checkpoint.json"), &checkpoint)?;
        if args.svg {
            write_file(&dir.join("front.svg"), &front_svg(&document))?;
            write_file(&dir.join("shapes.svg"), &shapes_svg(&problem, &document)?)?;
        }
        if args.csv {
            write_file(&dir.join("front.csv"), &front_csv(&document)?)?;
            write_file(
                &dir.join("generations.csv"),
                &csv::hypervolume_list(&document.hypervolume),
            )?;
        }
    }
    if interrupted.is_cancelled() {
        match &out {
            Some(dir) => eprintln!(
                "interrupted after generation {generations}: result and checkpoint written to {}; \
                 continue with --resume {}",
                dir.display(),
                dir.join("checkpoint.json").display()
            ),
            None => eprintln!(
                "interrupted after generation {generations} (no --out: nothing written to resume \
                 from)"
            ),
        }
    }
    if args.json {
        outln!("{json}");
    } else {
        print_summary(&document, out.as_deref());
    }
    Ok(())
}

/// Fails now, before any computation, if `dir` cannot take the result files.
fn check_writable(dir: &Path) -> Result<(), String> {
    let probe = dir.join(".beamopt-write-check");
    std::fs::write(&probe, b"")
        .and_then(|()| std::fs::remove_file(&probe))
        .map_err(|e| format!("--out {}: cannot write there: {e}", dir.display()))
}

/// Set on the first Ctrl-C (SIGINT): the run then stops at the end of the generation in
/// progress and writes its result and checkpoint. A second Ctrl-C quits at once.
/// Raised by Ctrl-C: the run stops within one Newton iteration and keeps its last complete
/// generation (whose checkpoint is written before the result).
fn interrupt_token() -> CancelToken {
    let token = CancelToken::new();
    let set = token.clone();
    let runtime = tokio::runtime::Builder::new_current_thread().enable_all().build();
    if let Ok(runtime) = runtime {
        std::thread::spawn(move || {
            runtime.block_on(async {
                if tokio::signal::ctrl_c().await.is_ok() {
                    set.cancel();
                    eprintln!(
                        "\ninterrupted: stopping; the result keeps the last complete generation \
                         (Ctrl-C again to quit at once)"
                    );
                    if tokio::signal::ctrl_c().await.is_ok() {
                        std::process::exit(130);
                    }
                }
            })
        });
    }
    token
}

fn read_checkpoint(path: &Path) -> Result<Checkpoint, String> {
    let text = super::input::read_limited(&path.to_string_lossy(), CHECKPOINT_BYTES)
        .map_err(|e| format!("--resume {e}"))?;
    let value: Value =
        serde_json::from_str(&text).map_err(|e| format!("--resume {}: {e}", path.display()))?;
    parse_checkpoint(value).map_err(|e| format!("--resume {}: {e}", path.display()))
}

/// Largest checkpoint read back (a population of 10,000 with its failures fits easily).
const CHECKPOINT_BYTES: usize = 512 << 20;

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

/// The front as CSV, `k` the design's index in the result's front.
fn front_csv(document: &ResultDocument) -> Result<String, String> {
    let mut designs = Vec::with_capacity(document.front.len());
    for (k, design) in document.front.iter().enumerate() {
        let mut value = serde_json::to_value(design).map_err(|e| e.to_string())?;
        value["k"] = k.into();
        designs.push(value);
    }
    Ok(csv::front(&document.objectives, &designs))
}

fn front_svg(document: &ResultDocument) -> String {
    let points: Vec<(Vec<f64>, String)> = document
        .front
        .iter()
        .map(|d| {
            let values = d.objective_vector(&document.objectives);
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
        let best =
            document.front.iter().enumerate().filter(|(_, d)| d.shape.is_some()).min_by(|a, b| {
                a.1.objective_vector(kinds)[k].total_cmp(&b.1.objective_vector(kinds)[k])
            });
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
        let simulated = design.shape.clone().unwrap_or_default();
        designs.push((
            title,
            design.objective_vector(kinds),
            problem.document(&x).map_err(|e| e.to_string())?,
            simulated,
        ));
    }
    Ok(figures::design_shapes(kinds, &designs, "Designs of the front"))
}

fn print_summary(document: &ResultDocument, out: Option<&Path>) {
    outln!(
        "{} generations, {} evaluations in {:.2} s (stopped by {}); {} designs on the front, {} failed evaluations",
        document.generations,
        document.evaluations,
        document.elapsed_seconds,
        document.stopped_by,
        document.front.len(),
        document.failed_evaluations
    );
    if let Some(hv) = document.hypervolume.last() {
        outln!("hypervolume {hv:.6e}");
    }
    for (k, kind) in document.objectives.iter().enumerate() {
        let best = document.front.iter().min_by(|a, b| {
            a.objective_vector(&document.objectives)[k]
                .total_cmp(&b.objective_vector(&document.objectives)[k])
        });
        if let Some(design) = best {
            let values = design.objective_vector(&document.objectives);
            outln!(
                "best {kind}: {}  {}",
                figures::caption(&document.objectives, &values),
                Value::Object(design.variables.clone())
            );
        }
    }
    if let Some(dir) = out {
        outln!("written to {}", dir.display());
    }
}
