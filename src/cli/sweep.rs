//! `beamopt sweep`: evaluates the Cartesian product of a sweep document's axes in parallel and
//! writes every design's objectives, the non-dominated ones marked; optionally SVG figures.

use std::path::{Path, PathBuf};

use beamopt::design::{csv, figures, Sweep, SweepResult};
use beamopt::limits::Limits;

use super::output::outln;

/// Arguments of `beamopt sweep`.
#[derive(clap::Args)]
pub struct Args {
    /// Sweep document to read, or `-` for standard input.
    pub file: String,
    /// Print the result document on standard output instead of a summary.
    #[arg(long)]
    pub json: bool,
    /// Directory for result.json (and the SVG figures with --svg).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Write front.svg (f_shape against f_cost) and shapes.svg (the three best designs by the first objective).
    #[arg(long)]
    pub svg: bool,
    /// Write designs.csv: every design's axis values, objectives, tip and failure.
    #[arg(long)]
    pub csv: bool,
    /// Axis whose values colour the front (default: the first axis).
    #[arg(long, value_name = "AXIS")]
    pub color_by: Option<String>,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "T")]
    pub threads: Option<usize>,
}

pub fn run(args: Args) -> Result<(), String> {
    let text = super::input::read_document(&args.file)?;
    let document: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("(document): {e}"))?;
    let sweep = Sweep::from_json_with(&document, &Limits::default())?;
    if let Some(name) = &args.color_by {
        if !sweep.axes.iter().any(|a| &a.name == name) {
            let names: Vec<&str> = sweep.axes.iter().map(|a| a.name.as_str()).collect();
            return Err(format!("--color-by: no axis named {name:?} (axes: {})", names.join(", ")));
        }
    }
    let out = output_dir(args.out.as_deref(), args.svg || args.csv)?;
    if let Some(dir) = &out {
        let probe = dir.join(".beamopt-write-check");
        std::fs::write(&probe, b"")
            .and_then(|()| std::fs::remove_file(&probe))
            .map_err(|e| format!("--out {}: cannot write there: {e}", dir.display()))?;
    }
    let result = with_threads(args.threads, || sweep.run())?;
    let json = serde_json::to_string_pretty(&result).map_err(|e| e.to_string())?;
    if let Some(dir) = &out {
        write_file(&dir.join("result.json"), &json)?;
        if args.svg {
            write_file(
                &dir.join("front.svg"),
                &figures::sweep_front(&result, args.color_by.as_deref())?,
            )?;
            write_file(&dir.join("shapes.svg"), &figures::sweep_shapes(&sweep, &result, 3)?)?;
        }
        if args.csv {
            let document = serde_json::to_value(&result).map_err(|e| e.to_string())?;
            write_file(&dir.join("designs.csv"), &csv::sweep(&document))?;
        }
    }
    if args.json {
        outln!("{json}");
    } else {
        print_summary(&result, out.as_deref());
    }
    Ok(())
}

fn print_summary(result: &SweepResult, out: Option<&Path>) {
    outln!(
        "{} designs in {:.2} s, {} failed; non-dominated:",
        result.evaluated,
        result.elapsed_seconds,
        result.failed
    );
    for design in result.designs.iter().filter(|d| d.non_dominated) {
        let values = design.objective_values.as_deref().unwrap_or_default();
        outln!("  {:<40} {}", design.label, figures::caption(&result.objectives, values));
    }
    for design in result.designs.iter().filter(|d| d.failure.is_some()).take(5) {
        outln!("  failed: {}: {}", design.label, design.failure.as_deref().unwrap_or_default());
    }
    if let Some(dir) = out {
        outln!("written to {}", dir.display());
    }
}

/// Runs `work` on a rayon pool of `threads` workers, or on the global pool.
pub(super) fn with_threads<T: Send>(
    threads: Option<usize>,
    work: impl FnOnce() -> T + Send,
) -> Result<T, String> {
    match threads {
        None => Ok(work()),
        Some(0) => Err("--threads: must be at least 1".into()),
        Some(n) => {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| format!("--threads: {e}"))?;
            Ok(pool.install(work))
        }
    }
}

/// The directory to write into: `--out`, or the current directory when only files (`--svg`,
/// `--csv`) are asked for.
pub(super) fn output_dir(out: Option<&Path>, files: bool) -> Result<Option<PathBuf>, String> {
    let dir = match (out, files) {
        (Some(dir), _) => dir.to_path_buf(),
        (None, true) => PathBuf::from("."),
        (None, false) => return Ok(None),
    };
    std::fs::create_dir_all(&dir).map_err(|e| format!("--out {}: {e}", dir.display()))?;
    Ok(Some(dir))
}

/// Writes `content` to `path` atomically: into a temporary file beside it, then renamed over
/// it, so that a reader (or a run stopped half-way) never sees a half-written file.
pub(super) fn write_file(path: &Path, content: &str) -> Result<(), String> {
    let mut temporary = path.as_os_str().to_owned();
    temporary.push(".tmp");
    let temporary = PathBuf::from(temporary);
    std::fs::write(&temporary, content)
        .and_then(|()| std::fs::rename(&temporary, path))
        .map_err(|e| format!("{}: {e}", path.display()))
}
