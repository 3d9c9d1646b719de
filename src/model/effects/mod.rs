//! The effects a scene can call for. Each one adds its terms to the discrete problem only when the
//! scene has it: an absent effect is never constructed and costs nothing.
//!
//! An effect acts through one of three channels of [`LoadState`]: the eigen-curvature of each
//! element (electrostriction), the dead vector field `V(s)` dotted with the tangent (tip force,
//! gravity, magnetic couple), or the tip couple. Only the field depends on the deformed shape;
//! when no effect uses it the equilibrium is a chain of circular arcs (closed form).

mod electrostriction;
mod gravity;
mod magnetic;
mod tip_couple;
mod tip_force;

use crate::model::beam::{Beam, Section};
use crate::model::error::{SolveError, SolveErrorKind};
use crate::model::fem::{LoadState, Mesh};
use crate::model::scene::{Input, Scene};

/// What an effect needs to know of the discretised beam.
pub struct Context<'a> {
    pub mesh: &'a Mesh,
    /// Section of every segment (indexed like `Beam::segments`).
    pub sections: &'a [Section],
    /// Arc length of every quadrature point, element-major.
    pub quadrature_points: &'a [f64],
}

/// One physical effect, scaled by the level (0..1) of the input that ramps it.
pub trait Effect: Send + Sync {
    /// The scene input whose level scales this effect.
    fn input(&self) -> Input;
    /// True when the effect's terms depend on the deformed shape (it needs Newton).
    fn depends_on_shape(&self) -> bool;
    /// Adds the effect at `level` to `loads` (whose `field` is allocated when any effect depends
    /// on the shape).
    fn add_to(&self, level: f64, context: &Context, loads: &mut LoadState);
}

/// The effects present in `scene` for `beam`; loads that are zero, or act on no material, are
/// left out.
pub fn effects_of(
    beam: &Beam,
    scene: &Scene,
    context: &Context,
) -> Result<Vec<Box<dyn Effect>>, SolveError> {
    let mut effects: Vec<Box<dyn Effect>> = Vec::new();
    if scene.tip_force != [0.0, 0.0] {
        effects.push(Box::new(tip_force::TipForce::new(scene.tip_force)));
    }
    if scene.tip_moment != 0.0 {
        effects.push(Box::new(tip_couple::TipCouple::new(scene.tip_moment)));
    }
    if scene.gravity != [0.0, 0.0] {
        let effect = gravity::Gravity::new(scene.gravity, context).ok_or_else(|| SolveError {
            kind: SolveErrorKind::NonFinite,
            stage: 0,
            fraction: 0.0,
            reason: "gravity needs the density of every layer".into(),
        })?;
        if effect.is_active() {
            effects.push(Box::new(effect));
        }
    }
    if scene.magnetic_field.strength != 0.0 && beam.has_magnetization() {
        effects.push(Box::new(magnetic::MagneticCouple::new(scene.magnetic_field, context)));
    }
    if scene.electric_field != 0.0 && beam.has_electro_active() {
        let effect = electrostriction::Electrostriction::new(scene.electric_field, context);
        if effect.is_active() {
            effects.push(Box::new(effect));
        }
    }
    Ok(effects)
}

/// Loads with every input at `levels` (indexed by [`level_index`]).
pub fn load_state(
    effects: &[Box<dyn Effect>],
    levels: &[f64; 5],
    context: &Context,
    loads: &mut LoadState,
) {
    let elements = context.mesh.elements.len();
    loads.eigen_curvature.clear();
    loads.eigen_curvature.resize(elements, 0.0);
    loads.field.clear();
    if effects.iter().any(|e| e.depends_on_shape()) {
        loads.field.resize(context.quadrature_points.len(), [0.0, 0.0]);
    }
    loads.tip_moment = 0.0;
    for effect in effects {
        let level = levels[level_index(effect.input())];
        if level != 0.0 {
            effect.add_to(level, context, loads);
        }
    }
}

/// Position of an input in a levels array.
pub fn level_index(input: Input) -> usize {
    match input {
        Input::TipForce => 0,
        Input::TipMoment => 1,
        Input::Gravity => 2,
        Input::MagneticField => 3,
        Input::ElectricField => 4,
    }
}
