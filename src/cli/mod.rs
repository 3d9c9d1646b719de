//! Command-line front end: one file per subcommand; errors map to a message on stderr and a
//! non-zero exit code.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod backup;
mod bench;
mod bench_solver;
mod checkpoint_writer;
mod choose;
mod input;
mod optimize;
mod output;
mod serve;
mod simulate;
mod study;
mod sweep;

#[derive(Parser)]
#[command(
    name = "beamopt",
    version,
    about = "Equilibrium and multi-objective optimisation of multi-field actuated segmented beams"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The REST service: job queue, workers, stored and streamed Pareto fronts.
    Serve(serve::ServeArgs),
    /// A worker that runs queued jobs from a shared database and serves no HTTP.
    Worker(serve::WorkerCommandArgs),
    /// Copy a SQLite database into a new file, also while it is being served.
    Backup(backup::Args),
    /// Simulate one design: prints the result document.
    Simulate(simulate::Args),
    /// Optimise a problem document with NSGA-II.
    Optimize(optimize::Args),
    /// Evaluate a parameter sweep (Cartesian product of axes).
    Sweep(sweep::Args),
    /// Rank the front of a result by priorities (weights, bounds) or trade-off: a short list.
    Choose(choose::Args),
    /// Studies of the solver (accuracy against time).
    #[command(subcommand)]
    Study(study::Command),
    /// Benchmarks (solver, optimiser).
    #[command(subcommand)]
    Bench(bench::Command),
}

/// Runs the command line; the process exit code.
pub fn run() -> ExitCode {
    let cli = Cli::parse();
    let outcome = match cli.command {
        Command::Serve(args) => serve::serve(args),
        Command::Worker(args) => serve::worker(args),
        Command::Backup(args) => backup::run(args),
        Command::Simulate(args) => simulate::run(args),
        Command::Optimize(args) => optimize::run(args),
        Command::Sweep(args) => sweep::run(args),
        Command::Choose(args) => choose::run(args),
        Command::Study(cmd) => study::run(cmd),
        Command::Bench(cmd) => bench::run(cmd),
    };
    match outcome {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}
