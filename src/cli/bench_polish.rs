//! `beamopt bench polish PROBLEM`: does a gradient polish of the front buy more than more
//! generations? Per seed, NSGA-II with the full budget against NSGA-II with half of it plus the
//! polish (design::polish) with the other half, where a simulation with sensitivities costs
//! `1 + overhead` evaluations and the overhead is measured here on the run's own front. Both
//! fronts' hypervolumes are taken against one reference point per seed: the worst value of each
//! objective over both results, plus 10 % of its range.

use std::time::Instant;

use beamopt::design::algorithm::Overrides;
use beamopt::design::polish::{polish, Point};
use beamopt::design::run::PreparedRun;
use beamopt::design::sensitivities::objectives_and_gradients as evaluate_with_gradient;
use beamopt::optim::{hypervolume, non_dominated_sort, optimize, Control, Problem};
use serde_json::Value;

use super::super::output::outln;

/// Arguments of `beamopt bench polish`.
#[derive(clap::Args)]
pub struct Args {
    /// Problem document.
    pub file: String,
    /// Seeds 1, 2, ..., N.
    #[arg(long, default_value_t = 10)]
    pub seeds: u64,
    /// The full run's evaluations (the polished run gets half as NSGA-II generations).
    #[arg(long, default_value_t = 20_000)]
    pub evaluations: usize,
}

pub fn run(args: Args) -> Result<(), String> {
    let text = super::super::input::read_document(&args.file)?;
    let document: Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: not JSON: {e}", args.file))?;
    if args.seeds == 0 {
        return Err("--seeds: must be at least 1".into());
    }
    let prepared = PreparedRun::from_json(&document, &Overrides::default())?;
    let population = prepared.config.population;
    let full_generations = args.evaluations / population;
    let half_generations = full_generations / 2;
    outln!(
        "{}: population {population}; full run {full_generations} generations, polished run \
         {half_generations} generations + polish",
        args.file
    );
    outln!(
        "| seed | HV full | HV half | HV half + polish | polish simulations | polish cost (evals) | \
         best f_shape full / polished |"
    );
    outln!("|---:|---:|---:|---:|---:|---:|---:|");
    let mut overhead = None;
    let mut ratios = Vec::new();
    for seed in 1..=args.seeds {
        let front_of = |generations: usize| -> Result<(Vec<Point>, usize), String> {
            let overrides =
                Overrides { generations: Some(generations), seed: Some(seed), population: None };
            let PreparedRun { problem, config } = PreparedRun::from_json(&document, &overrides)?;
            let result =
                optimize(&problem, &config, |_| Control::Continue).map_err(|e| e.to_string())?;
            let evaluations = result.evaluations;
            let front = result
                .front
                .into_iter()
                .filter(|i| i.failure.is_none())
                .map(|i| Point { x: i.x, objectives: i.objectives })
                .collect();
            Ok((front, evaluations))
        };
        let (full, full_evaluations) = front_of(full_generations)?;
        let (half, spent_by_nsga) = front_of(half_generations)?;
        let problem = &prepared.problem;
        let overhead = *overhead.get_or_insert_with(|| measure_overhead(problem, &half));
        let budget_evaluations = full_evaluations.saturating_sub(spent_by_nsga);
        let budget = (budget_evaluations as f64 / (1.0 + overhead)).floor() as usize;
        let polished = polish(problem, &half, budget);
        let polished_front = non_dominated(&polished.points);
        let reference = reference_point(&[&full, &half, &polished_front]);
        let hv = |front: &[Point]| {
            let points: Vec<Vec<f64>> = front.iter().map(|p| p.objectives.clone()).collect();
            hypervolume(&points, &reference)
        };
        let (hv_full, hv_half, hv_polished) = (hv(&full), hv(&half), hv(&polished_front));
        ratios.push(hv_polished / hv_full);
        let best_shape =
            |front: &[Point]| front.iter().map(|p| p.objectives[0]).fold(f64::INFINITY, f64::min);
        outln!(
            "| {seed} | {hv_full:.5e} | {hv_half:.5e} | {hv_polished:.5e} | {} | {:.0} | {:.4} / {:.4} |",
            polished.simulations,
            polished.simulations as f64 * (1.0 + overhead),
            best_shape(&full),
            best_shape(&polished_front)
        );
    }
    // Sorts `ratios` too (the range below reads its ends).
    let median = beamopt::model::accuracy::median(&mut ratios);
    let wins = ratios.iter().filter(|&&r| r >= 1.0).count();
    outln!(
        "\nsensitivity overhead {:.3} evaluations per simulation; HV(half + polish) / HV(full): \
         median {median:.4}, range {:.4}–{:.4}; polished run at least as good in {wins} of {} seeds",
        overhead.unwrap_or(f64::NAN),
        ratios[0],
        ratios[ratios.len() - 1],
        ratios.len()
    );
    Ok(())
}

/// Extra cost of a simulation with sensitivities over a plain evaluation, in evaluations, on up
/// to 20 designs of `front` (each timed both ways, 3 times, fastest kept).
fn measure_overhead(problem: &beamopt::design::DesignProblem, front: &[Point]) -> f64 {
    let designs: Vec<&Point> = front.iter().take(20).collect();
    let fastest = |f: &dyn Fn(&Point)| -> f64 {
        (0..3)
            .map(|_| {
                let started = Instant::now();
                designs.iter().for_each(|p| f(p));
                started.elapsed().as_secs_f64()
            })
            .fold(f64::INFINITY, f64::min)
    };
    let plain = fastest(&|p| drop(problem.evaluate(&p.x)));
    let with = fastest(&|p| drop(evaluate_with_gradient(problem, &p.x)));
    (with / plain - 1.0).max(0.0)
}

fn non_dominated(points: &[Point]) -> Vec<Point> {
    let objectives: Vec<Vec<f64>> = points.iter().map(|p| p.objectives.clone()).collect();
    non_dominated_sort(&objectives)
        .first()
        .map(|front| front.iter().map(|&i| points[i].clone()).collect())
        .unwrap_or_default()
}

fn reference_point(fronts: &[&Vec<Point>]) -> Vec<f64> {
    let all: Vec<&Point> = fronts.iter().flat_map(|f| f.iter()).collect();
    let k = all.first().map_or(0, |p| p.objectives.len());
    (0..k)
        .map(|j| {
            let lo = all.iter().map(|p| p.objectives[j]).fold(f64::INFINITY, f64::min);
            let hi = all.iter().map(|p| p.objectives[j]).fold(f64::NEG_INFINITY, f64::max);
            hi + 0.1 * (hi - lo).max(f64::MIN_POSITIVE)
        })
        .collect()
}
