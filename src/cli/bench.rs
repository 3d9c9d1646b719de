//! `beamopt bench ...`: benchmarks that print measured figures.

#[derive(clap::Subcommand)]
pub enum Command {
    /// NSGA-II on the built-in test problems.
    Optimizer {},
    /// The solver on reference scenes.
    Solver(super::bench_solver::Args),
}

pub fn run(command: Command) -> Result<(), String> {
    match command {
        Command::Optimizer {} => Err("not implemented yet".into()),
        Command::Solver(args) => super::bench_solver::run(args),
    }
}
