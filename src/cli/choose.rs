//! `beamopt choose`: ranks the front of a result document by the user's priorities (weights,
//! bounds, or knee points) and prints the short list, as a table, JSON or CSV; optionally draws
//! the chosen designs.

use std::path::PathBuf;

use beamopt::design::choose::{self, Priorities, PriorityText, Ranking};
use beamopt::design::run::ResultDocument;
use beamopt::design::{csv, figures, DesignProblem};
use serde_json::Value;

use super::output::outln;
use super::sweep::write_file;

/// Arguments of `beamopt choose`.
#[derive(clap::Args)]
pub struct Args {
    /// Result document of `beamopt optimize` (result.json), or `-` for standard input.
    pub file: String,
    /// How to rank: `asf` (weights through the achievement scalarising function),
    /// `pseudo-weights` (the designs whose pseudo-weights are nearest the weights) or `knee`
    /// (high trade-off designs, no weights).
    #[arg(long, default_value = "asf", value_name = "METHOD")]
    pub rank: String,
    /// Weight per objective, e.g. `shape:0.6,cost:0.2,work:0.2` (default: equal weights).
    #[arg(long, value_name = "OBJ:W,…")]
    pub weights: Option<String>,
    /// Upper bounds on objectives, e.g. `cost:1.0,shape:0.05`.
    #[arg(long, value_name = "OBJ:V,…")]
    pub max: Option<String>,
    /// Lower bounds on objectives.
    #[arg(long, value_name = "OBJ:V,…")]
    pub min: Option<String>,
    /// Keep the best N designs.
    #[arg(long, value_name = "N")]
    pub top: Option<usize>,
    /// Print the ranked front document (the ranking and the designs, best first) as JSON.
    #[arg(long, conflicts_with = "csv")]
    pub json: bool,
    /// Print the ranked designs as CSV (rank, score, trade-off, objectives, variables, tip).
    #[arg(long)]
    pub csv: bool,
    /// Draw the chosen designs' deformed shapes into this SVG file (needs --problem).
    #[arg(long, value_name = "FILE", requires = "problem")]
    pub svg: Option<PathBuf>,
    /// The problem document the result came from (to simulate the designs drawn by --svg).
    #[arg(long, value_name = "FILE")]
    pub problem: Option<String>,
}

pub fn run(args: Args) -> Result<(), String> {
    let text = super::input::read_document(&args.file)?;
    let result: ResultDocument = serde_json::from_str(&text)
        .map_err(|e| format!("{}: not a result document of beamopt optimize: {e}", args.file))?;
    let kinds = result.objectives.clone();
    let priorities = Priorities::parse(
        &PriorityText {
            rank: &args.rank,
            weights: args.weights.as_deref(),
            max: args.max.as_deref(),
            min: args.min.as_deref(),
            top: args.top,
        },
        &kinds,
    )
    .map_err(|e| format!("--{e}"))?;
    let feasible: Vec<usize> =
        (0..result.front.len()).filter(|&d| result.front[d].failure.is_none()).collect();
    let objectives: Vec<Vec<f64>> =
        feasible.iter().map(|&d| result.front[d].objective_vector(&kinds)).collect();
    let ranking =
        choose::rank(&objectives, &priorities).map_err(|e| format!("{}: {e}", args.file))?;
    let designs: Vec<Value> = feasible
        .iter()
        .map(|&d| {
            let mut design = serde_json::to_value(&result.front[d]).unwrap_or_default();
            design["k"] = d.into();
            if let Some(fields) = design.as_object_mut() {
                // The shape is for pictures; the short list is about numbers.
                fields.remove("shape");
            }
            design
        })
        .collect();
    let ranked = ranking.annotate(&kinds, &designs);
    if let Some(path) = &args.svg {
        let problem = args.problem.as_deref().unwrap_or_default();
        write_file(path, &chosen_svg(problem, &result, &ranking, &feasible)?)?;
    }
    if args.json {
        let document = serde_json::json!({
            "objectives": kinds,
            "ranking": ranking.summary(&kinds),
            "designs": ranked,
        });
        outln!("{}", serde_json::to_string_pretty(&document).map_err(|e| e.to_string())?);
    } else if args.csv {
        print!("{}", csv::front(&kinds, &ranked));
    } else {
        print_table(&kinds, &ranking, &ranked);
    }
    Ok(())
}

fn print_table(kinds: &[String], ranking: &Ranking, ranked: &[Value]) {
    if let Some(emptied) = &ranking.emptied_by {
        outln!("no design left: {}", emptied.message);
        return;
    }
    let weights = ranking.weights.as_ref().map(|w| {
        let parts: Vec<String> = kinds.iter().zip(w).map(|(k, w)| format!("{k} {w:.3}")).collect();
        format!(", weights {}", parts.join(" · "))
    });
    outln!(
        "{} of {} designs ({} within the bounds), ranked by {}{}:",
        ranked.len(),
        ranking.considered,
        ranking.within_bounds,
        ranking.method.name(),
        weights.unwrap_or_default()
    );
    for design in ranked {
        let values: Vec<f64> =
            kinds.iter().map(|k| design["objectives"][k].as_f64().unwrap_or(f64::NAN)).collect();
        let number = |v: &Value| v.as_f64().map_or("-".to_string(), |v| format!("{v:.4}"));
        outln!(
            "{:>3}. k={:<4} score {:<8} trade-off {:<8} {}  {}",
            design["rank"],
            design["k"],
            number(&design["score"]),
            number(&design["tradeoff"]),
            figures::caption(kinds, &values),
            design["variables"]
        );
    }
}

/// The chosen designs' deformed shapes, simulated again from the problem document.
fn chosen_svg(
    problem: &str,
    result: &ResultDocument,
    ranking: &Ranking,
    feasible: &[usize],
) -> Result<String, String> {
    let text = super::input::read_document(problem)?;
    let document: Value =
        serde_json::from_str(&text).map_err(|e| format!("--problem {problem}: {e}"))?;
    let problem = DesignProblem::from_json(&document).map_err(|e| format!("--problem: {e}"))?;
    let kinds = &result.objectives;
    let mut entries = Vec::new();
    for ranked in &ranking.designs {
        let design = &result.front[feasible[ranked.index]];
        let x = problem.point_from_named(&Value::Object(design.variables.clone()), "front")?;
        let report = problem.report(&x)?;
        let title = format!("{}. (k = {})", ranked.rank, feasible[ranked.index]);
        entries.push((
            title,
            design.objective_vector(kinds),
            problem.document(&x).map_err(|e| e.to_string())?,
            report.shape,
        ));
    }
    let title = format!("Ranked by {}", ranking.method.name());
    Ok(figures::design_shapes(kinds, &entries, &title))
}
