//! Checking a critical point before it is reported. The path mesh is coarse (the answer is solved
//! on finer ones), and near a critical load its discretisation error can decide the sign of the
//! lowest eigenvalue: a state the beam passes stably, close to critical, can be a limit point or a
//! loss of stability of the coarse discrete problem. So a critical point the path mesh finds at
//! the path's resolution is solved again on a mesh twice as fine before it becomes an event.

use super::refinement::MAX_REFINED_NODES;
use super::Path;
use crate::model::effects::Effect;
use crate::model::error::SolveError;
use crate::model::stability;

/// What the finer mesh said about a critical point of the path mesh.
pub(super) enum Verdict {
    /// The finer mesh has a stable equilibrium close to the last stable state at the new load:
    /// the path goes on from it, on that mesh (it stays installed).
    Passed,
    /// The finer mesh has none either: the critical point is the beam's.
    Confirmed,
    /// The mesh is at its size cap: the critical point could not be checked.
    Undecided,
}

impl Path<'_> {
    /// The path mesh found no stable equilibrium near `previous` (the last stable state) at the
    /// current loads. Solves them on the mesh halved once, by Newton from `previous` interpolated
    /// onto it: a converged, stable state within `max_step_angle` of it means the path passes
    /// there, and `previous` becomes that state (on the finer mesh, now the path's).
    pub(super) fn check_critical(
        &mut self,
        effects: &mut Vec<Box<dyn Effect>>,
        levels: &[f64; 5],
        previous: &mut Vec<f64>,
    ) -> Result<Verdict, SolveError> {
        let all: Vec<usize> = (0..self.mesh.elements.len()).collect();
        if self.mesh.node_count() + all.len() * self.mesh.degree > MAX_REFINED_NODES {
            return Ok(Verdict::Undecided);
        }
        let finer = self.mesh.split(&all);
        let tolerance = self.config.path_tolerance();
        let passed = self.solve_on(finer, effects, levels, previous, |path, trial, start| {
            let converged = path.newton(trial, start, false, tolerance)?;
            (converged.negative_pivots == 0 || path.is_marginally_stable(trial)).then_some(())
        })?;
        if passed.is_none() {
            return Ok(Verdict::Confirmed);
        }
        self.refinements += 1;
        Ok(Verdict::Passed)
    }

    /// The scale-free stability measure (`stability::stiffness_ratio`) of the softest mode of
    /// the tangent at `theta`, with that mode and its eigenvalue.
    pub(super) fn softest_mode(&mut self, theta: &[f64]) -> (f64, Vec<f64>, f64) {
        self.mesh.assemble(theta, &self.stiffness, &self.loads, false, &mut self.assembly);
        let (lambda, mode) = stability::lowest_eigenpair(&self.assembly.hessian);
        let ratio = stability::stiffness_ratio(&self.mesh, &self.stiffness, &mode, lambda);
        (ratio, mode, lambda)
    }
}
