//! `beamopt bench solver`: the cost of the effects a scene calls for, side by side — an
//! electric-only scene (closed form), a magnetic-only scene and the full case study — on one core.

use std::time::Instant;

use beamopt::model::config::SolverConfig;
use beamopt::model::reference::CaseStudy;
use beamopt::model::solve::solve;
use serde::Serialize;

use super::output::outln;

/// Arguments of `beamopt bench solver`.
#[derive(clap::Args)]
pub struct Args {
    /// Solver preset.
    #[arg(long, default_value = "balanced")]
    pub preset: String,
    /// Minimum measuring time per scene (ms).
    #[arg(long, default_value_t = 500)]
    pub millis: u64,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct Row {
    scene: &'static str,
    method: String,
    newton_iterations: usize,
    increments: usize,
    runs: usize,
    median_us: f64,
    p10_us: f64,
    p90_us: f64,
    tip_error_over_length: f64,
}

pub fn run(args: Args) -> Result<(), String> {
    let config = SolverConfig::preset(&args.preset)
        .ok_or_else(|| format!("--preset: unknown preset `{}`", args.preset))?;
    let case = CaseStudy::default();
    let beam = case.beam();
    let full = case.scene();
    let (electric, magnetic) = (case.electric_only_scene(), case.magnetic_only_scene());
    let reference_config = SolverConfig {
        elements: 512,
        tolerance: 1e-12,
        path_tolerance: None,
        refine_tolerance: 1e-4,
        final_refinements: 0,
        ..SolverConfig::preset("accurate").expect("preset exists")
    };
    let mut rows = Vec::new();
    for (name, scene) in
        [("electric only", &electric), ("magnetic only", &magnetic), ("case study (full)", &full)]
    {
        let reference = solve(&beam, scene, &reference_config).map_err(|e| e.to_string())?.tip();
        let mut times = Vec::new();
        let started = Instant::now();
        let mut last = None;
        while started.elapsed().as_millis() < args.millis as u128 || times.len() < 5 {
            let t = Instant::now();
            let solution = solve(&beam, scene, &config).map_err(|e| e.to_string())?;
            times.push(t.elapsed().as_secs_f64() * 1e6);
            last = Some(solution);
        }
        let solution = last.expect("at least one run");
        times.sort_by(f64::total_cmp);
        let pick = |q: f64| times[((times.len() - 1) as f64 * q).round() as usize];
        let tip = solution.tip();
        rows.push(Row {
            scene: name,
            method: solution.diagnostics.method.clone(),
            newton_iterations: solution.diagnostics.newton_iterations,
            increments: solution.diagnostics.steps,
            runs: times.len(),
            median_us: pick(0.5),
            p10_us: pick(0.1),
            p90_us: pick(0.9),
            tip_error_over_length: ((tip.x - reference.x).powi(2) + (tip.z - reference.z).powi(2))
                .sqrt()
                / solution.length(),
        });
    }
    if args.json {
        let text = serde_json::to_string_pretty(&rows).map_err(|e| e.to_string())?;
        outln!("{text}");
        return Ok(());
    }
    outln!(
        "preset `{}` ({} elements, tolerance {:e}), one thread",
        args.preset,
        config.elements,
        config.tolerance
    );
    outln!();
    outln!("| scene | method | Newton iterations | increments | median µs | p10–p90 µs | tip error / L |");
    outln!("|---|---|---:|---:|---:|---:|---:|");
    for r in &rows {
        outln!(
            "| {} | {} | {} | {} | {:.1} | {:.1}–{:.1} | {:.1e} |",
            r.scene,
            r.method,
            r.newton_iterations,
            r.increments,
            r.median_us,
            r.p10_us,
            r.p90_us,
            r.tip_error_over_length
        );
    }
    Ok(())
}
