//! Multi-objective optimisation: NSGA-II (Deb et al. 2002), quality indicators and test problems.
//!
//! Generic over [`Problem`]: nothing here knows about beams. Evaluations run in parallel on rayon;
//! all randomness is drawn on the coordinating thread, so results depend only on the seed.
//!
//! Files: `nsga2` (configuration and the generation loop), `operators` (SBX, polynomial mutation,
//! sampling, simplex genes), `sorting` (non-dominated sorting), `survival` (crowding, survival,
//! tournament), `checkpoint` (the resumable state), `hypervolume`, `igd`, `problems`.

mod checkpoint;
pub mod error;
pub mod hypervolume;
pub mod igd;
pub mod nsga2;
mod operators;
pub mod problem;
pub mod problems;
pub mod sorting;
mod survival;

pub use checkpoint::CHECKPOINT_VERSION;
pub use error::Error;
pub use hypervolume::hypervolume;
pub use igd::{igd, igd_plus};
pub use nsga2::{
    check, optimize, resume, Checkpoint, Control, Failure, Generation, Individual, Initialization,
    Nsga2Config, RunResult, Stall, StopReason, Termination,
};
pub use problem::{Evaluation, Problem, Variable};
pub use problems::{test_problem, Dtlz2, TestProblem, Zdt1, Zdt2, Zdt3, Zdt4, Zdt6, TEST_PROBLEMS};
pub use sorting::{dominates, non_dominated_sort};
