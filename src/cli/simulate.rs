//! `beamopt simulate FILE|-`: validates and simulates one design, prints the result document.

use beamopt::model;

use super::output::outln;

/// Arguments of `beamopt simulate`.
#[derive(clap::Args)]
pub struct Args {
    /// Document to read, or `-` for standard input.
    pub file: String,
    /// Print the result on one line instead of pretty-printed.
    #[arg(long)]
    pub compact: bool,
}

/// Prints the result JSON on stdout; an error becomes `<path>: <message>` for the caller to
/// print after `error: `.
pub fn run(args: Args) -> Result<(), String> {
    let text = super::input::read_document(&args.file)?;
    let result = model::simulate(&text).map_err(|e| e.to_string())?;
    let json = if args.compact {
        serde_json::to_string(&result)
    } else {
        serde_json::to_string_pretty(&result)
    }
    .map_err(|e| format!("writing the result: {e}"))?;
    // A closed pipe (`| head`) ends quietly, not with a panic.
    outln!("{json}");
    Ok(())
}
