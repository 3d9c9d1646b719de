//! `beamopt bench ...`: benchmarks that print measured figures.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use beamopt::optim::{
    hypervolume, igd, optimize, test_problem, Control, Evaluation, Nsga2Config, Problem,
    Termination, TestProblem, Variable,
};
use serde::Serialize;

use super::output::outln;

#[derive(clap::Subcommand)]
pub enum Command {
    /// NSGA-II on the built-in test problems: final hypervolume, IGD, overhead per generation.
    Optimizer(OptimizerArgs),
    /// The solver on reference scenes.
    Solver(super::bench_solver::Args),
    /// One evaluation of a simulation or problem document, as a run pays it.
    Evaluate(evaluate::Args),
    /// NSGA-II with the full budget against half of it plus a gradient polish of the front.
    Polish(polish::Args),
}

#[path = "bench_evaluate.rs"]
mod evaluate;
#[path = "bench_polish.rs"]
mod polish;

/// Arguments of `beamopt bench optimizer`.
#[derive(clap::Args)]
pub struct OptimizerArgs {
    /// zdt1, zdt2, zdt3, zdt4, zdt6 or dtlz2.
    #[arg(long, default_value = "zdt1")]
    pub problem: String,
    /// Runs with seeds 1, 2, ..., N.
    #[arg(long, default_value_t = 10)]
    pub seeds: u64,
    #[arg(long, default_value_t = 100)]
    pub population: usize,
    /// Generations, the initial population included (pymoo's `n_gen`).
    #[arg(long, default_value_t = 250)]
    pub generations: usize,
    /// Number of variables (default: 30 for ZDT1–3, 10 for ZDT4 and ZDT6, 12 for DTLZ2).
    #[arg(long)]
    pub variables: Option<usize>,
    /// Evaluation threads; 1 (the default) measures the overhead on one core, as pymoo runs.
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(command: Command) -> Result<(), String> {
    match command {
        Command::Optimizer(args) => bench_optimizer(&args),
        Command::Solver(args) => super::bench_solver::run(args),
        Command::Evaluate(args) => evaluate::run(args),
        Command::Polish(args) => polish::run(args),
    }
}

/// Reference point of the reported hypervolume, in every objective.
const REFERENCE: f64 = 1.1;
/// Points sampled on the analytic front for IGD.
const FRONT_SAMPLES: usize = 1000;

#[derive(Serialize)]
struct Report {
    problem: String,
    variables: usize,
    population: usize,
    generations: usize,
    reference: Vec<f64>,
    /// The hypervolume of the whole analytic front, where known.
    exact_hypervolume: Option<f64>,
    runs: Vec<RunReport>,
}

#[derive(Serialize)]
struct RunReport {
    seed: u64,
    hypervolume: f64,
    igd: f64,
    evaluations: usize,
    seconds: f64,
    evaluation_seconds: f64,
    /// (total − time inside `evaluate`) / generations.
    overhead_seconds_per_generation: f64,
}

fn bench_optimizer(args: &OptimizerArgs) -> Result<(), String> {
    if args.seeds == 0 {
        return Err("--seeds: must be at least 1".into());
    }
    if args.threads == 0 {
        return Err("--threads: must be at least 1".into());
    }
    let problem = test_problem(&args.problem, args.variables)?;
    let m = problem.objective_count();
    let reference = vec![REFERENCE; m];
    let front = problem.pareto_front(FRONT_SAMPLES);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()
        .map_err(|e| format!("--threads: {e}"))?;
    let mut runs = vec![];
    for seed in 1..=args.seeds {
        let timed = Timed { inner: problem.as_ref(), nanos: AtomicU64::new(0) };
        let config = Nsga2Config {
            population: args.population,
            seed,
            termination: Termination { generations: Some(args.generations), ..Default::default() },
            hypervolume_reference: Some(reference.clone()),
            ..Default::default()
        };
        let started = Instant::now();
        let result = pool.install(|| optimize(&timed, &config, |_| Control::Continue))?;
        let seconds = started.elapsed().as_secs_f64();
        let evaluation_seconds = timed.nanos.load(Ordering::Relaxed) as f64 * 1e-9;
        let points: Vec<Vec<f64>> = result
            .front
            .iter()
            .filter(|i| i.violation == 0.0)
            .map(|i| i.objectives.clone())
            .collect();
        runs.push(RunReport {
            seed,
            hypervolume: hypervolume(&points, &reference),
            igd: igd(&points, &front),
            evaluations: result.evaluations,
            seconds,
            evaluation_seconds,
            overhead_seconds_per_generation: (seconds - evaluation_seconds)
                / result.generations as f64,
        });
    }
    let report = Report {
        problem: problem.name().to_string(),
        variables: problem.variables().len(),
        population: args.population,
        generations: args.generations,
        exact_hypervolume: problem.exact_hypervolume(&reference),
        reference,
        runs,
    };
    if args.json {
        let text = serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?;
        outln!("{text}");
    } else {
        print_table(&report);
    }
    Ok(())
}

fn print_table(report: &Report) {
    let exact = report.exact_hypervolume.map_or("unknown".to_string(), |v| format!("{v:.6}"));
    outln!(
        "{}: {} variables, population {}, {} generations; hypervolume reference {REFERENCE} (exact {exact})",
        report.problem, report.variables, report.population, report.generations
    );
    outln!("seed  hypervolume  igd        evaluations  overhead/generation");
    for r in &report.runs {
        outln!(
            "{:>4}  {:>11.6}  {:>9.6}  {:>11}  {:>10.1} µs",
            r.seed,
            r.hypervolume,
            r.igd,
            r.evaluations,
            r.overhead_seconds_per_generation * 1e6
        );
    }
}

/// Adds up the time spent inside `evaluate`, to subtract it from the run's time.
struct Timed<'a> {
    inner: &'a dyn TestProblem,
    nanos: AtomicU64,
}

impl Problem for Timed<'_> {
    fn variables(&self) -> &[Variable] {
        self.inner.variables()
    }
    fn objective_count(&self) -> usize {
        self.inner.objective_count()
    }
    fn constraint_count(&self) -> usize {
        self.inner.constraint_count()
    }
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, String> {
        let started = Instant::now();
        let result = self.inner.evaluate(x);
        self.nanos.fetch_add(started.elapsed().as_nanos() as u64, Ordering::Relaxed);
        result
    }
}
