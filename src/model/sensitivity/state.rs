//! An equilibrium the sensitivities are taken at: its mesh and nodal angles, the load levels it
//! was solved for, and its tangent stiffness H = ∇²Π, assembled and factorised once. Every adjoint
//! solve is one back-substitution with that factor.

use std::borrow::Cow;

use crate::model::banded::Ldlt;
use crate::model::beam::{Beam, Section};
use crate::model::effects::{self, level_index, Context};
use crate::model::error::{SolveError, SolveErrorKind};
use crate::model::fem::{LoadState, Mesh};
use crate::model::scene::{Input, Scene, Stage};
use crate::model::solution::FinalTangent;

use super::channels::Levels;

/// What the solver handed over about a state, so that it need not be rebuilt.
pub(super) enum Known<'a> {
    /// The tangent it assembled and factorised there (the final state).
    Tangent(&'a FinalTangent),
    /// The loads it held there (the preloaded state): the tangent is assembled from them.
    Loads(&'a LoadState),
    Nothing,
}

pub(super) struct State<'a> {
    pub mesh: &'a Mesh,
    pub theta: &'a [f64],
    pub levels: [f64; 5],
    /// EI per element.
    pub stiffness: Cow<'a, [f64]>,
    pub loads: Cow<'a, LoadState>,
    /// The LDLᵀ factor of H over the free nodes.
    pub factor: Cow<'a, Ldlt>,
}

impl<'a> State<'a> {
    /// The state `theta` on `mesh` at `levels`, with its tangent stiffness: the one the solver
    /// factorised there when it handed it over, assembled and factorised here otherwise, from the
    /// solver's loads when it handed those over (`sections`: those of `beam`'s segments).
    pub fn new(
        beam: &Beam,
        sections: &[Section],
        scene: &Scene,
        mesh: &'a Mesh,
        theta: &'a [f64],
        levels: [f64; 5],
        known: Known<'a>,
    ) -> Result<Self, SolveError> {
        let loads = match known {
            Known::Tangent(t) => {
                return Ok(Self {
                    mesh,
                    theta,
                    levels,
                    stiffness: Cow::Borrowed(&t.stiffness),
                    loads: Cow::Borrowed(&t.loads),
                    factor: Cow::Borrowed(&t.factor),
                });
            }
            Known::Loads(loads) => Cow::Borrowed(loads),
            Known::Nothing => {
                let quadrature_points = mesh.quadrature_points();
                let context = Context { mesh, sections, quadrature_points: &quadrature_points };
                let present = effects::effects_of(beam, scene, &context)?;
                let mut loads = LoadState::default();
                effects::load_state(&present, &levels, &context, &mut loads);
                Cow::Owned(loads)
            }
        };
        let stiffness: Vec<f64> =
            mesh.elements.iter().map(|e| sections[e.segment].bending_stiffness).collect();
        let mut assembly = mesh.new_assembly();
        mesh.assemble(theta, &stiffness, &loads, false, &mut assembly);
        let mut factor = Ldlt::empty();
        if !assembly.hessian.factor_shifted_into(0.0, &mut factor) {
            return Err(SolveError {
                kind: SolveErrorKind::Unstable,
                stage: scene.sequence.len().saturating_sub(1),
                fraction: 1.0,
                reason: "the tangent stiffness of the final state is singular: no sensitivities"
                    .into(),
            });
        }
        Ok(Self {
            mesh,
            theta,
            levels,
            stiffness: Cow::Owned(stiffness),
            loads,
            factor: Cow::Owned(factor),
        })
    }

    /// λ = H⁻¹ ∂y/∂θ for an output gradient over every node (the clamp's entry is dropped).
    pub fn adjoint(&self, gradient: &[f64]) -> Vec<f64> {
        let mut lambda = gradient[1..].to_vec();
        self.factor.solve_in_place(&mut lambda);
        lambda
    }

    pub fn channel_levels(&self) -> Levels {
        Levels {
            tip_force: self.levels[level_index(Input::TipForce)],
            tip_moment: self.levels[level_index(Input::TipMoment)],
            gravity: self.levels[level_index(Input::Gravity)],
            magnetic_field: self.levels[level_index(Input::MagneticField)],
        }
    }
}

/// The levels every input has reached after `stages`: a stage ramps its inputs to their final
/// value, so each input is at 1 once a stage has ramped it and at 0 before.
pub(super) fn levels_after(stages: &[Stage]) -> [f64; 5] {
    let mut levels = [0.0; 5];
    for stage in stages {
        for &input in &stage.ramp {
            levels[level_index(input)] = 1.0;
        }
    }
    levels
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::document::Simulation;

    /// The loads the solver hands over at the preloaded state are, bit for bit, the ones built
    /// here from the effects at the preload's levels, so the preloaded tangent is the same.
    #[test]
    fn the_solvers_preload_loads_are_the_ones_built_here() {
        let doc: serde_json::Value =
            serde_json::from_str(include_str!("../../../examples/m-shape-design.json"))
                .expect("JSON");
        let Simulation { beam, scene, solver, .. } = Simulation::from_json(&doc).expect("valid");
        let solution = crate::model::solve::solve(&beam, &scene, &solver).expect("solves");
        let (mesh, theta) = solution.preload_state().expect("a tip-force stage");
        let handed = solution.preload_loads().expect("the tip-force stage set loads");
        let stage = scene.sequence.iter().position(|s| s.ramp.contains(&Input::TipForce));
        let levels = levels_after(&scene.sequence[..=stage.expect("a tip-force stage")]);
        let sections: Vec<Section> = beam.segments.iter().map(|s| s.section(beam.width)).collect();
        let built = State::new(&beam, &sections, &scene, mesh, theta, levels, Known::Nothing)
            .expect("factorises");
        let given = State::new(&beam, &sections, &scene, mesh, theta, levels, Known::Loads(handed))
            .expect("factorises");
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let field =
            |l: &LoadState| l.field.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&built.loads.eigen_curvature), bits(&given.loads.eigen_curvature));
        assert_eq!(field(&built.loads), field(&given.loads));
        assert!(!built.loads.field.is_empty(), "the tip force is a field load");
        assert_eq!(built.loads.tip_moment.to_bits(), given.loads.tip_moment.to_bits());
        assert_eq!(bits(built.factor.pivots()), bits(given.factor.pivots()));
    }
}
