//! Multi-objective optimisation: NSGA-II (Deb et al. 2002), quality indicators and test problems.
//!
//! Generic over [`Problem`]: nothing here knows about beams. Evaluations run in parallel on rayon;
//! all randomness is drawn on the coordinating thread, so results depend only on the seed.
//!
//! Files, in dependency order: `problem` (what a problem is), `config` (a run's settings),
//! `operators` (SBX, polynomial mutation, sampling, simplex genes), `sorting` (non-dominated
//! sorting), `population` (individuals and their parallel evaluation), `survival` (crowding,
//! survival, tournament), `checkpoint` (the resumable state), `termination` (stop criteria),
//! `run` (the generation loop, step by step), and `hypervolume`, `igd`, `problems`.

mod checkpoint;
mod config;
pub mod error;
pub mod hypervolume;
pub mod igd;
mod operators;
mod population;
pub mod problem;
pub mod problems;
mod run;
pub mod sorting;
mod survival;
mod termination;

pub use checkpoint::{Checkpoint, Failure, CHECKPOINT_VERSION};
pub use config::{Initialization, Nsga2Config, Stall, Termination};
pub use error::Error;
pub use hypervolume::hypervolume;
pub use igd::{igd, igd_plus};
pub use population::{Individual, KEPT_FAILURES};
pub use problem::{Evaluation, Problem, Variable};
pub use problems::{test_problem, Dtlz2, TestProblem, Zdt1, Zdt2, Zdt3, Zdt4, Zdt6, TEST_PROBLEMS};
pub use run::{check, optimize, resume, Control, Generation, Run, RunResult, Step};
pub use sorting::{dominates, non_dominated_sort};
pub use termination::StopReason;
