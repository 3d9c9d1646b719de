//! `beamopt sweep`.

/// Arguments of `beamopt sweep`.
#[derive(clap::Args)]
pub struct Args {
    /// Document to read, or `-` for standard input.
    pub file: String,
}

pub fn run(args: Args) -> Result<(), String> {
    let _text = super::input::read_document(&args.file)?;
    Err("not implemented yet".into())
}
