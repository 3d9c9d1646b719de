//! Adaptive refinement: the exact bending moment is continuous, so its jumps between neighbouring
//! elements estimate the discretisation error. Elements next to large jumps are split and the state
//! is solved again, until the estimate meets `refine_tolerance`.

use super::Path;
use crate::model::effects::{self, Effect};
use crate::model::error::SolveError;
use crate::model::fem::Mesh;

/// Most refinement rounds at the end of one stage.
const MAX_REFINEMENTS: usize = 12;
/// Refinement stops growing the mesh beyond this many nodes.
pub(super) const MAX_REFINED_NODES: usize = 8193;

/// A mesh and the effects built on it, taken out by [`Path::install`].
pub(super) struct Installed {
    mesh: Mesh,
    effects: Vec<Box<dyn Effect>>,
}

impl Path<'_> {
    /// Largest jump of the bending moment between neighbouring elements (and against M_tip at
    /// the tip) relative to the largest moment, and the elements next to jumps above tolerance.
    pub(super) fn moment_jumps(&self, theta: &[f64]) -> (f64, Vec<usize>) {
        let ends = self.mesh.end_moments(theta, &self.stiffness, &self.loads.eigen_curvature);
        let largest = ends.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
        // A floor keeps a beam with (nearly) no moment from amplifying round-off.
        let scale = largest + 1e-9 * self.moment_scale;
        let tolerance = self.config.refine_tolerance;
        let mut worst = 0.0f64;
        let mut flagged = Vec::new();
        for e in 0..ends.len() {
            let next = if e + 1 < ends.len() { ends[e + 1][0] } else { self.loads.tip_moment };
            let jump = (ends[e][1] - next).abs() / scale;
            worst = worst.max(jump);
            if jump > tolerance {
                flagged.push(e);
                if e + 1 < ends.len() {
                    flagged.push(e + 1);
                }
            }
        }
        flagged.dedup();
        (worst, flagged)
    }

    /// Refines the mesh where the moment jumps exceed `refine_tolerance` and re-solves the state
    /// at the current loads from the interpolated one, until the estimate is met, the mesh is at
    /// its size cap, or Newton no longer converges (the last good mesh is kept).
    pub(super) fn refine(
        &mut self,
        effects: &mut Vec<Box<dyn Effect>>,
        levels: &[f64; 5],
        theta: &mut Vec<f64>,
    ) -> Result<(), SolveError> {
        for _ in 0..MAX_REFINEMENTS {
            let (estimate, flagged) = self.moment_jumps(theta);
            self.discretisation_error = estimate;
            if flagged.is_empty()
                || self.mesh.node_count() + flagged.len() * self.mesh.degree > MAX_REFINED_NODES
            {
                return Ok(());
            }
            let mesh = self.mesh.split(&flagged);
            // Energy descent rather than Newton: on an unresolved layer the refined answer can
            // be far from the interpolated one, and descent stays in its basin.
            let descended =
                self.solve_on(mesh, effects, levels, theta, |path, trial, _| path.minimise(trial))?;
            if descended.is_none() {
                return Ok(());
            }
            self.refinements += 1;
        }
        self.discretisation_error = self.moment_jumps(theta).0;
        Ok(())
    }

    /// Halves every element up to `final_refinements` times and solves the current loads again
    /// on each finer mesh to `tolerance`, by Newton from the state interpolated from the coarser
    /// one. A halving whose Newton fails keeps the last good mesh and state; one that leaves the
    /// state within `tolerance` is the last. Without halvings, a path solved more loosely than
    /// `tolerance` is solved on to it. Returns how many halvings took and, when any did, the mesh
    /// as it was (for [`Path::restore`]).
    pub(super) fn halve_uniformly(
        &mut self,
        effects: &mut Vec<Box<dyn Effect>>,
        levels: &[f64; 5],
        theta: &mut Vec<f64>,
    ) -> Result<(usize, Option<Installed>), SolveError> {
        let tolerance = self.config.tolerance;
        if self.config.final_refinements == 0 && self.config.path_tolerance() > tolerance {
            let mut trial = theta.clone();
            if self.newton(&mut trial, theta, false, tolerance).is_some() {
                *theta = trial;
            }
        }
        let mut original = None;
        let mut halvings = 0;
        for _ in 0..self.config.final_refinements {
            let all: Vec<usize> = (0..self.mesh.elements.len()).collect();
            if self.mesh.node_count() + all.len() * self.mesh.degree > MAX_REFINED_NODES {
                break;
            }
            let mesh = self.mesh.split(&all);
            // Newton rather than descent: the halved mesh's answer lies within the coarser mesh's
            // discretisation error of the interpolated state, and Newton keeps a state that is
            // stable only marginally where descent could leave it.
            let solved =
                self.solve_on(mesh, effects, levels, theta, |path, trial, interpolated| {
                    path.newton(trial, interpolated, false, tolerance)
                })?;
            let Some((coarser, converged)) = solved else { break };
            halvings += 1;
            original.get_or_insert(coarser);
            if converged.iterations == 1 {
                // The interpolated state already met the tolerance: the answer did not change
                // with the mesh (a straight preload, say), and a finer one would not change it.
                break;
            }
        }
        Ok((halvings, original))
    }

    /// Puts `mesh` (a refinement of the current one) in place and solves the current loads on it
    /// with `solve`, from `theta` interpolated onto it (`solve` gets the trial state and the
    /// interpolated one). On success `theta` is the solved state and the replaced mesh is
    /// returned with what `solve` returned; otherwise the current mesh is put back.
    pub(super) fn solve_on<T>(
        &mut self,
        mesh: Mesh,
        effects: &mut Vec<Box<dyn Effect>>,
        levels: &[f64; 5],
        theta: &mut Vec<f64>,
        solve: impl FnOnce(&mut Self, &mut [f64], &[f64]) -> Option<T>,
    ) -> Result<Option<(Installed, T)>, SolveError> {
        let interpolated = self.mesh.angles_at(theta, &mesh.node_positions());
        let coarser = self.install(mesh, effects, levels)?;
        let mut trial = interpolated.clone();
        match solve(self, &mut trial, &interpolated) {
            Some(outcome) => {
                *theta = trial;
                Ok(Some((coarser, outcome)))
            }
            None => {
                self.restore(coarser, effects, levels);
                Ok(None)
            }
        }
    }

    /// Puts `mesh` in place of the current one, with the effects and loads at `levels` built on
    /// it; returns what it replaced.
    fn install(
        &mut self,
        mesh: Mesh,
        effects: &mut Vec<Box<dyn Effect>>,
        levels: &[f64; 5],
    ) -> Result<Installed, SolveError> {
        let mesh = std::mem::replace(&mut self.mesh, mesh);
        let replaced = Installed { mesh, effects: std::mem::take(effects) };
        self.install_mesh();
        *effects = effects::effects_of(self.beam, self.scene, &self.context())?;
        self.set_loads(effects, levels);
        Ok(replaced)
    }

    /// Puts back what [`Path::install`] replaced.
    pub(super) fn restore(
        &mut self,
        replaced: Installed,
        effects: &mut Vec<Box<dyn Effect>>,
        levels: &[f64; 5],
    ) {
        self.mesh = replaced.mesh;
        self.install_mesh();
        *effects = replaced.effects;
        self.set_loads(effects, levels);
    }

    /// Rebuilds everything that depends on the mesh.
    pub(super) fn install_mesh(&mut self) {
        self.quadrature_points = self.mesh.quadrature_points();
        self.stiffness =
            self.mesh.elements.iter().map(|e| self.sections[e.segment].bending_stiffness).collect();
        let min_h = self.mesh.elements.iter().map(|e| e.length).fold(f64::INFINITY, f64::min);
        let max_ei = self.stiffness.iter().copied().fold(0.0, f64::max);
        self.stiffness_scale = max_ei / min_h;
        self.moment_scale = max_ei / self.mesh.length;
        self.assembly = self.mesh.new_assembly();
        self.contraction = 0.0;
    }
}
