//! `beamopt bench evaluate FILE`: the cost of one evaluation of a document, as a run pays it.
//!
//! A simulation document is timed two ways: from its JSON (`simulate_json`: parse, validate,
//! solve, objectives, output) and from the validated simulation (`simulate::run`: solve,
//! objectives, output). A problem document is timed through `DesignProblem::evaluate` at its
//! `algorithm.initial` designs (or the centre of the design space), one thread. A fixed `--runs`
//! makes the work repeatable for `valgrind --tool=callgrind`.

use std::time::Instant;

use beamopt::design::sensitivities::objectives_and_gradients as evaluate_with_gradient;
use beamopt::design::DesignProblem;
use beamopt::model::document::Simulation;
use beamopt::optim::{Problem, Variable};
use serde_json::Value;

/// Arguments of `beamopt bench evaluate`.
#[derive(clap::Args)]
pub struct Args {
    /// Simulation or problem document, or `-` for standard input.
    pub file: String,
    /// Minimum number of evaluations per row.
    #[arg(long, default_value_t = 20)]
    pub runs: usize,
    /// Minimum measuring time per row (ms); 0 for exactly `--runs` evaluations.
    #[arg(long, default_value_t = 500)]
    pub millis: u64,
    /// For a problem document, also time each design with the sensitivities of its objectives
    /// with respect to every variable (`output.sensitivities`).
    #[arg(long)]
    pub sensitivities: bool,
}

pub fn run(args: Args) -> Result<(), String> {
    let text = super::super::input::read_document(&args.file)?;
    let value: Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: not JSON: {e}", args.file))?;
    println!("| evaluation | runs | median µs | p10–p90 µs |");
    println!("|---|---:|---:|---:|");
    if value.get("variables").is_some() {
        let problem =
            DesignProblem::from_json(&value).map_err(|e| format!("{}: {e}", args.file))?;
        let points = if problem.initial.is_empty() {
            vec![centre(problem.variables())]
        } else {
            problem.initial.clone()
        };
        for (i, x) in points.iter().enumerate() {
            let label = format!("problem design {i}");
            time(&label, &args, || problem.evaluate(x).map(drop))?;
            if args.sensitivities {
                let label = format!("problem design {i} with sensitivities");
                time(&label, &args, || evaluate_with_gradient(&problem, x).map(drop))?;
            }
        }
    } else {
        let simulation =
            Simulation::from_json(&value).map_err(|e| format!("{}: {e}", args.file))?;
        time("document (simulate_json)", &args, || {
            beamopt::model::simulate_json(&value).map(drop).map_err(|e| e.to_string())
        })?;
        time("validated (simulate::run)", &args, || {
            beamopt::model::simulate::run(&simulation).map(drop).map_err(|e| e.to_string())
        })?;
    }
    Ok(())
}

/// Reals at mid-range, simplex groups in equal shares.
fn centre(variables: &[Variable]) -> Vec<f64> {
    let mut x = Vec::new();
    for variable in variables {
        match variable {
            Variable::Real { min, max, .. } => x.push(0.5 * (min + max)),
            Variable::Simplex { size, total, .. } => {
                x.extend(std::iter::repeat_n(total / *size as f64, *size))
            }
        }
    }
    x
}

fn time(
    label: &str,
    args: &Args,
    mut evaluate: impl FnMut() -> Result<(), String>,
) -> Result<(), String> {
    let mut times = Vec::new();
    let started = Instant::now();
    while times.len() < args.runs.max(1) || started.elapsed().as_millis() < args.millis as u128 {
        let t = Instant::now();
        evaluate().map_err(|e| format!("{label}: {e}"))?;
        times.push(t.elapsed().as_secs_f64() * 1e6);
    }
    times.sort_by(f64::total_cmp);
    let pick = |q: f64| times[((times.len() - 1) as f64 * q).round() as usize];
    println!(
        "| {label} | {} | {:.1} | {:.1}–{:.1} |",
        times.len(),
        pick(0.5),
        pick(0.1),
        pick(0.9)
    );
    Ok(())
}
