//! `beamopt study ...`: studies of the solver.

#[derive(clap::Subcommand)]
pub enum Command {
    /// Error against time for every discretisation, resolution and tolerance.
    Accuracy {
        /// Simulation document (default: the case study and the tip-load elastica).
        file: Option<String>,
    },
}

pub fn run(command: Command) -> Result<(), String> {
    match command {
        Command::Accuracy { .. } => Err("not implemented yet".into()),
    }
}
