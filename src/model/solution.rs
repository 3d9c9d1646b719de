//! What a solve returns: the final configuration with its tip, events, per-step records and
//! diagnostics. Its own file so that the path-following code and the solver's public face both
//! depend on it, not on each other.

use serde::Serialize;

use crate::model::banded::Ldlt;
use crate::model::fem::{LoadState, Mesh};

/// Tip position and angle of a configuration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Tip {
    pub x: f64,
    pub z: f64,
    pub angle_deg: f64,
}

/// Something the path did that a converged Newton step alone would not show.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Event {
    pub kind: EventKind,
    /// Stage index (0-based).
    pub stage: usize,
    /// Fraction of the stage's ramp at which it happened.
    pub fraction: f64,
    pub detail: String,
    /// The scale-free stability measure vᵀHv / vᵀKv of the tangent's softest mode v where the
    /// path lost stability (K the bending stiffness alone; 1: the loads do not soften the beam
    /// along v, 0: critical): at the unstable state that was left (negative), or at the last
    /// stable state before a limit point (small and positive).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stiffness_ratio: Option<f64>,
    /// True when the solver could not decide at the path's resolution: the critical point was
    /// seen on the path's mesh but could not be checked on one twice as fine (the node cap).
    /// Every other event was seen on both.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub near_critical: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    /// The branch followed became unstable and the beam moved continuously (within
    /// `max_step_angle`) onto a stable branch.
    Bifurcation,
    /// The path passed a limit point (or a subcritical bifurcation): no stable equilibrium near
    /// the last stable state, at the path's resolution, and the beam jumped to a distant one.
    Snap,
}

/// One converged increment.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepRecord {
    pub stage: usize,
    pub fraction: f64,
    pub tip: Tip,
    /// Lowest eigenvalue of the discrete tangent stiffness (the second variation of the energy
    /// in the nodal angles) at this state: positive for the stable states the path records, and
    /// near zero just before a bifurcation or a snap. Its size depends on the mesh; its trend
    /// along the path shows how close the beam is to losing stability. `None` for closed-form
    /// paths (no shape-dependent load: always stable).
    pub stability_margin: Option<f64>,
    pub newton_iterations: usize,
}

/// How the answer was obtained.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Diagnostics {
    pub method: String,
    pub nodes: usize,
    pub newton_iterations: usize,
    /// Largest nodal residual of the discrete equilibrium, relative to the bending-moment scale.
    pub max_residual: f64,
    /// Number of times an increment was halved.
    pub subdivisions: usize,
    /// Mesh refinement rounds (elements split where the moment jumped between elements).
    pub refinements: usize,
    /// Largest jump of the bending moment between neighbouring elements relative to the largest
    /// moment: an estimate of the discretisation error (0 for closed forms).
    pub discretisation_error: f64,
    pub elapsed_us: u64,
    /// Converged increments (including subdivisions).
    pub steps: usize,
    /// True when the equilibrium was computed in closed form (piecewise circular arcs).
    pub closed_form: bool,
    /// Stability of the final state (second variation positive definite).
    pub stable: bool,
}

/// The final configuration and the record of the path to it.
#[derive(Debug, Clone)]
pub struct Solution {
    pub events: Vec<Event>,
    pub steps: Vec<StepRecord>,
    pub diagnostics: Diagnostics,
    mesh: Mesh,
    /// Nodal angles (rad, unwrapped), clamp first.
    theta: Vec<f64>,
    preload_tip: [f64; 2],
    /// The state when `preload_tip` was taken (for sensitivities of `f_work`).
    preload_state: Option<PreloadState>,
    /// r(L), integrated once: the result, `f_work` and the benchmarks all ask for it.
    tip_position: [f64; 2],
    /// The tangent stiffness the solver assembled and factorised at the final state, handed to
    /// the sensitivities so that they need not assemble it again.
    final_tangent: Option<FinalTangent>,
}

/// The preloaded state: mesh, nodal angles and, when a stage had set them, the loads the solver
/// held there (the sensitivities assemble its tangent from them instead of rebuilding them).
#[derive(Debug, Clone)]
pub(crate) struct PreloadState {
    pub mesh: Mesh,
    pub theta: Vec<f64>,
    pub loads: Option<LoadState>,
}

/// The factor of H = ∇²Π at the final state with what H was assembled from.
#[derive(Debug, Clone)]
pub(crate) struct FinalTangent {
    /// EI per element.
    pub stiffness: Vec<f64>,
    pub loads: LoadState,
    pub factor: Ldlt,
}

impl Solution {
    pub(crate) fn new(
        mesh: Mesh,
        theta: Vec<f64>,
        events: Vec<Event>,
        steps: Vec<StepRecord>,
        diagnostics: Diagnostics,
        preload_tip: [f64; 2],
    ) -> Self {
        let tip_position = mesh.positions_at(&theta, &[mesh.length])[0];
        Self {
            events,
            steps,
            diagnostics,
            mesh,
            theta,
            preload_tip,
            preload_state: None,
            tip_position,
            final_tangent: None,
        }
    }

    pub(crate) fn with_final_tangent(mut self, tangent: Option<FinalTangent>) -> Self {
        self.final_tangent = tangent;
        self
    }

    /// The solver's factorised tangent stiffness at the final state (not for closed forms).
    pub(crate) fn final_tangent(&self) -> Option<&FinalTangent> {
        self.final_tangent.as_ref()
    }

    pub(crate) fn with_preload_state(mut self, state: Option<PreloadState>) -> Self {
        self.preload_state = state;
        self
    }

    /// The final discretisation and its nodal angles (clamp first).
    pub fn final_state(&self) -> (&Mesh, &[f64]) {
        (&self.mesh, &self.theta)
    }

    /// The discretisation and nodal angles of the preloaded state; `None` when no stage ramps a
    /// tip force (the preload tip is then the undeformed one).
    pub fn preload_state(&self) -> Option<(&Mesh, &[f64])> {
        self.preload_state.as_ref().map(|state| (&state.mesh, state.theta.as_slice()))
    }

    /// The loads the solver held at the preloaded state, if a stage had set any.
    pub(crate) fn preload_loads(&self) -> Option<&LoadState> {
        self.preload_state.as_ref().and_then(|state| state.loads.as_ref())
    }

    pub fn length(&self) -> f64 {
        self.mesh.length
    }

    pub fn tip(&self) -> Tip {
        let [x, z] = self.tip_position;
        Tip { x, z, angle_deg: self.theta[self.theta.len() - 1].to_degrees() }
    }

    /// Tip position when the tip force had reached its final value (for `f_work`); the undeformed
    /// tip if no stage ramps a tip force.
    pub fn preload_tip(&self) -> [f64; 2] {
        self.preload_tip
    }

    /// Positions r(s) of the neutral axis at arc lengths `s` (ascending, clamped into [0, L]).
    pub fn positions_at(&self, s: &[f64]) -> Vec<[f64; 2]> {
        self.mesh.positions_at(&self.theta, s)
    }

    /// Tangent angle θ(s) (rad, unwrapped) at arc lengths `s` (ascending, within [0, L]).
    pub fn angles_at(&self, s: &[f64]) -> Vec<f64> {
        self.mesh.angles_at(&self.theta, s)
    }

    /// Curvature θ'(s) of the discrete solution at arc lengths `s` (ascending, within [0, L]).
    pub fn curvatures_at(&self, s: &[f64]) -> Vec<f64> {
        self.mesh.curvatures_at(&self.theta, s)
    }

    /// Arc lengths of the discretisation's nodes and the angles there.
    pub fn nodes(&self) -> (Vec<f64>, &[f64]) {
        (self.mesh.node_positions(), &self.theta)
    }
}
