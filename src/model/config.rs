//! Solver configuration: discretisation, resolution and continuation settings, with presets.

use serde::{Deserialize, Serialize};

use crate::cancel::CancelToken;

/// Discretisation of the energy in θ(s): Lagrange finite elements of degree 1, 2 or 3 with Gauss
/// quadrature, nodes on every segment boundary. Tip position converges as h², h⁴ and h⁶.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Linear elements: the three-node, second-order scheme (the paper's).
    FemP1,
    /// Quadratic elements: fourth order at nodes and in the tip position.
    FemP2,
    /// Cubic elements: sixth order.
    FemP3,
}

impl Method {
    pub fn name(self) -> &'static str {
        match self {
            Self::FemP1 => "fem-p1",
            Self::FemP2 => "fem-p2",
            Self::FemP3 => "fem-p3",
        }
    }

    pub fn degree(self) -> usize {
        match self {
            Self::FemP1 => 1,
            Self::FemP2 => 2,
            Self::FemP3 => 3,
        }
    }

    pub const ALL: [Method; 3] = [Self::FemP1, Self::FemP2, Self::FemP3];
}

/// Plain settings struct; see [`SolverConfig::preset`] for the documented defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolverConfig {
    pub method: Method,
    /// Number of elements over the whole length (distributed over segments by length, at least
    /// one per non-empty segment).
    pub elements: usize,
    /// Newton stops at the answer (the final state, and the preloaded one the work is measured
    /// from) when the largest angle update is below this (rad).
    pub tolerance: f64,
    /// The same along the path, where only the branch and the next start depend on the state
    /// (`None`: `tolerance`). Inside a stage (not its last increment) Newton also stops when the
    /// next update is predicted below this from the observed quadratic contraction: the next
    /// increment's Newton corrects the rest. Recorded steps (`every_step`) follow the same path,
    /// so recording changes no result.
    #[serde(default)]
    pub path_tolerance: Option<f64>,
    /// Newton iterations per increment before it counts as failed.
    pub max_iterations: usize,
    /// Largest change of any nodal angle within one increment (rad) before the increment is halved.
    pub max_step_angle: f64,
    /// Number of times an increment may be halved before a limit point is assumed.
    pub max_halvings: usize,
    /// Wall-clock budget for one simulation (ms).
    pub time_limit_ms: u64,
    /// Largest jump of the bending moment between neighbouring elements, relative to the largest
    /// moment, accepted at the end of a stage; elements next to larger jumps are split and the
    /// state re-solved (unresolved boundary layers at soft hinges). 0 disables refinement.
    #[serde(default)]
    pub refine_tolerance: f64,
    /// Uniform refinements of the answer: each halves every element and solves the final state
    /// (and the preloaded one the work is measured from) again from the interpolated state. The
    /// path, which decides the branch, runs on the coarser mesh; the objectives read only those
    /// two states.
    #[serde(default)]
    pub final_refinements: usize,
    /// Keep a record of every converged increment (`output.every_step`).
    #[serde(default)]
    pub record_steps: bool,
    /// Raised by whoever runs the solve (an optimiser being cancelled): every loop that checks
    /// the time limit stops at the same check, with [`SolveErrorKind::Cancelled`].
    ///
    /// [`SolveErrorKind::Cancelled`]: crate::model::error::SolveErrorKind::Cancelled
    #[serde(skip)]
    pub cancel: CancelToken,
}

impl SolverConfig {
    /// Named presets: `fast`, `balanced` (the default) and `accurate`.
    pub fn preset(name: &str) -> Option<Self> {
        // Chosen from `beamopt study accuracy` (docs/accuracy.md) on the case study, three
        // other length distributions and the ramp case. fast (cubic, one element per segment):
        // 6.5e-5·L on the case study, 1.2e-4·L on the ramp. balanced follows fast's path and
        // solves the final state (and the preloaded one, for the work) on a mesh halved twice:
        // only that state enters the objectives. accurate: the same path at a tighter Newton
        // tolerance, and the final state on a mesh halved four times.
        let balanced = Self {
            method: Method::FemP3,
            elements: 8,
            tolerance: 1e-6,
            path_tolerance: Some(1e-4),
            max_iterations: 30,
            max_step_angle: 0.6,
            max_halvings: 12,
            time_limit_ms: 10_000,
            refine_tolerance: 5e-2,
            final_refinements: 2,
            record_steps: false,
            cancel: CancelToken::default(),
        };
        match name {
            "fast" => Some(Self { tolerance: 1e-4, final_refinements: 0, ..balanced }),
            "balanced" => Some(balanced),
            "accurate" => Some(Self { tolerance: 1e-10, final_refinements: 4, ..balanced }),
            _ => None,
        }
    }

    /// Newton's tolerance along the path.
    pub fn path_tolerance(&self) -> f64 {
        self.path_tolerance.unwrap_or(self.tolerance)
    }

    pub const PRESETS: [&'static str; 3] = ["fast", "balanced", "accurate"];
}

impl Default for SolverConfig {
    fn default() -> Self {
        Self::preset("balanced").expect("balanced preset exists")
    }
}
