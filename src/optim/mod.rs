//! Multi-objective optimisation: NSGA-II (Deb et al. 2002), quality indicators and test problems.
//!
//! Generic over [`Problem`]: nothing here knows about beams. Evaluations run in parallel on rayon;
//! all randomness is drawn on the coordinating thread, so results depend only on the seed.

pub mod problem;

pub use problem::{Evaluation, Problem, Variable};
