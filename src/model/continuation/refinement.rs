//! Adaptive refinement: the exact bending moment is continuous, so its jumps between neighbouring
//! elements estimate the discretisation error. Elements next to large jumps are split and the state
//! is solved again, until the estimate meets `refine_tolerance`.

use super::Path;
use crate::model::beam::Beam;
use crate::model::effects::{self, Effect};
use crate::model::error::SolveError;
use crate::model::scene::Scene;

/// Most refinement rounds at the end of one stage.
const MAX_REFINEMENTS: usize = 12;
/// Refinement stops growing the mesh beyond this many nodes.
const MAX_REFINED_NODES: usize = 8193;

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
        beam: &Beam,
        scene: &Scene,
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
            let interpolated = self.mesh.angles_at(theta, &mesh.node_positions());
            let previous_mesh = std::mem::replace(&mut self.mesh, mesh);
            let previous_effects = std::mem::take(effects);
            self.install_mesh();
            *effects = effects::effects_of(beam, scene, &self.context())?;
            self.set_loads(effects, levels);
            // Energy descent rather than Newton: on an unresolved layer the refined answer can
            // be far from the interpolated one, and descent stays in its basin.
            let mut trial = interpolated;
            match self.minimise(&mut trial) {
                Some(_) => {
                    *theta = trial;
                    self.refinements += 1;
                }
                None => {
                    self.mesh = previous_mesh;
                    self.install_mesh();
                    *effects = previous_effects;
                    self.set_loads(effects, levels);
                    return Ok(());
                }
            }
        }
        self.discretisation_error = self.moment_jumps(theta).0;
        Ok(())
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
