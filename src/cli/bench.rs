//! `beamopt bench ...`: benchmarks that print measured figures.

#[derive(clap::Subcommand)]
pub enum Command {
    /// NSGA-II on the built-in test problems.
    Optimizer {},
    /// The solver on reference scenes.
    Solver {},
}

pub fn run(command: Command) -> Result<(), String> {
    match command {
        Command::Optimizer {} | Command::Solver {} => Err("not implemented yet".into()),
    }
}
