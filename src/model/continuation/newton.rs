//! The two correctors of the path: plain Newton on ∇Π = 0 (follows any equilibrium, stable or
//! not, and reports the inertia), and a damped descent of the energy to a stable minimum (used to
//! leave unstable branches, to snap past limit points and after refinement).

use super::{max_difference, Converged, Path, MODE_PERTURBATION};
use crate::model::stability;

/// Largest angle update of one Newton iteration (rad); larger steps are scaled down.
const NEWTON_STEP_CAP: f64 = 1.0;
/// Updates (rad) below which Newton is taken to contract quadratically: the contraction estimate
/// and the predicted convergence of intermediate states use only these.
const CONTRACTION_RANGE: f64 = 1e-2;

impl Path<'_> {
    /// Newton on ∇Π = 0 from `theta` (changed in place). `None` when it fails to converge, yields
    /// non-finite values, or wanders more than twice `max_step_angle` from `start`.
    ///
    /// Converged: the last update is below `tolerance`. On an `intermediate` state (not the end of
    /// a stage: only its successor's start depends on it) also when the update *after* this one is
    /// predicted below `tolerance` from the observed quadratic contraction (|δ_{k+1}| ≤ C |δ_k|²,
    /// C the largest ratio seen in this stage): that skips the confirming iteration, and the next
    /// increment's Newton removes the remaining error. Stage ends always take the full criterion.
    pub(super) fn newton(
        &mut self,
        theta: &mut [f64],
        start: &[f64],
        intermediate: bool,
        tolerance: f64,
    ) -> Option<Converged> {
        let mut step = std::mem::take(&mut self.step);
        step.resize(theta.len() - 1, 0.0);
        let outcome = self.newton_with(theta, start, intermediate, tolerance, &mut step);
        self.step = step;
        outcome
    }

    fn newton_with(
        &mut self,
        theta: &mut [f64],
        start: &[f64],
        intermediate: bool,
        tolerance: f64,
        step: &mut [f64],
    ) -> Option<Converged> {
        let cfg = self.config;
        let mut previous_size = f64::NAN;
        for iteration in 1..=cfg.max_iterations {
            if self.out_of_time() {
                return None;
            }
            let factored = self.mesh.assemble_factored(
                theta,
                &self.stiffness,
                &self.loads,
                &mut self.assembly,
                &mut self.factor,
            );
            if !factored {
                return None;
            }
            for (s, g) in step.iter_mut().zip(&self.assembly.gradient) {
                *s = -g;
            }
            self.factor.solve_in_place(step);
            let size = step.iter().fold(0.0f64, |m, s| m.max(s.abs()));
            if iteration == 1 {
                self.first_update = size;
            }
            if !size.is_finite() {
                return None;
            }
            let scale = if size > NEWTON_STEP_CAP { NEWTON_STEP_CAP / size } else { 1.0 };
            for (t, s) in theta[1..].iter_mut().zip(step.iter()) {
                *t += scale * s;
            }
            self.newton_iterations += 1;
            if max_difference(theta, start) > 2.0 * cfg.max_step_angle {
                return None;
            }
            if scale == 1.0 && previous_size > 0.0 && previous_size < CONTRACTION_RANGE {
                // Only full steps in the quadratic range say anything about the contraction.
                self.contraction = self.contraction.max(size / (previous_size * previous_size));
            }
            // No estimate yet (contraction 0): the full criterion only.
            let predicted_converged = intermediate
                && self.contraction > 0.0
                && size < CONTRACTION_RANGE
                && self.contraction * size * size < tolerance;
            if size < tolerance || predicted_converged {
                if max_difference(theta, start) > cfg.max_step_angle {
                    return None;
                }
                return Some(Converged {
                    iterations: iteration,
                    negative_pivots: self.factor.negative_pivots(),
                });
            }
            previous_size = if scale == 1.0 { size } else { f64::NAN };
        }
        None
    }

    /// True when the lowest eigenvalue of the tangent stiffness at `theta` is negative only by
    /// round-off.
    pub(super) fn is_marginally_stable(&mut self, theta: &[f64]) -> bool {
        self.mesh.assemble(theta, &self.stiffness, &self.loads, false, &mut self.assembly);
        stability::lowest_eigenvalue_above(&self.assembly.hessian, -1e-9 * self.stiffness_scale)
    }

    /// Damped Newton descent of the energy at the current loads to a stable minimum: the Hessian
    /// is shifted to positive definite where it is not, steps are capped and backtracked until the
    /// energy decreases. Returns the iterations, or `None` if no stable minimum was reached.
    pub(super) fn minimise(&mut self, theta: &mut [f64]) -> Option<usize> {
        let n = theta.len() - 1;
        let mut step = vec![0.0; n];
        let mut candidate = theta.to_vec();
        for iteration in 1..=400 {
            if self.out_of_time() {
                return None;
            }
            self.mesh.assemble(theta, &self.stiffness, &self.loads, true, &mut self.assembly);
            let energy = self.assembly.energy;
            if !energy.is_finite() {
                return None;
            }
            let positive_definite =
                self.assembly.hessian.factor_shifted_into(0.0, &mut self.factor)
                    && self.factor.negative_pivots() == 0;
            let mut saddle_mode = None;
            if !positive_definite {
                let (lambda, mode) = stability::lowest_eigenpair(&self.assembly.hessian);
                // Just enough shift to make the model convex: a larger one would crawl.
                let shift = -2.0 * lambda + 1e-12 * self.stiffness_scale;
                if !self.assembly.hessian.factor_shifted_into(-shift, &mut self.factor) {
                    return None;
                }
                saddle_mode = Some(mode);
            }
            for (s, g) in step.iter_mut().zip(&self.assembly.gradient) {
                *s = -g;
            }
            self.factor.solve_in_place(&mut step);
            let mut size = step.iter().fold(0.0f64, |m, s| m.max(s.abs()));
            if !size.is_finite() {
                return None;
            }
            if positive_definite && size < self.config.path_tolerance() {
                for (t, s) in theta[1..].iter_mut().zip(&step) {
                    *t += s;
                }
                self.newton_iterations += iteration;
                return Some(iteration);
            }
            if let (Some(mode), true) = (&saddle_mode, size < 1e-6) {
                // At (or next to) a saddle the gradient vanishes: descend along negative curvature.
                let peak = mode.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                step.iter_mut().zip(mode).for_each(|(s, v)| *s = MODE_PERTURBATION * v / peak);
                size = MODE_PERTURBATION;
            }
            if size > 0.5 {
                step.iter_mut().for_each(|s| *s *= 0.5 / size);
                size = 0.5;
            }
            if positive_definite && size < 1e-4 {
                for (t, s) in theta[1..].iter_mut().zip(&step) {
                    *t += s;
                }
                continue;
            }
            let slope: f64 = step.iter().zip(&self.assembly.gradient).map(|(s, g)| s * g).sum();
            let mut t = 1.0;
            loop {
                candidate[0] = theta[0];
                for i in 0..n {
                    candidate[i + 1] = theta[i + 1] + t * step[i];
                }
                self.mesh.assemble(
                    &candidate,
                    &self.stiffness,
                    &self.loads,
                    true,
                    &mut self.assembly,
                );
                let trial = self.assembly.energy;
                if trial.is_finite() && trial <= energy + 1e-4 * t * slope.min(0.0) {
                    break;
                }
                t *= 0.5;
                if t < 1e-10 || self.out_of_time() {
                    return None;
                }
            }
            theta.copy_from_slice(&candidate);
        }
        None
    }
}
