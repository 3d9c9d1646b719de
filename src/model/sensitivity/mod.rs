//! Exact sensitivities of a simulation (documents.md, "Sensitivities"; model.md, "Sensitivities").
//!
//! At the final converged equilibrium g(θ; p) = ∇Π(θ; p) = 0, so dθ/dp = −H⁻¹ ∂g/∂p and, for an
//! output y(θ, p), `dy/dp = ∂y/∂p − λᵀ ∂g/∂p` with the adjoint `λ = H⁻¹ ∂y/∂θ`: one
//! back-substitution per output with the tangent stiffness H factorised once, however many
//! parameters are asked for. `f_work` also depends on the preloaded state, an equilibrium of its
//! own: it gets a second adjoint there. The path enters only through the branch it ends on.
//!
//! [`parameter`] reads the pointers; [`inputs`] gives the section and load quantities a
//! parameter moves (central differences of closed-form section formulas, never of a solve);
//! [`channels`] contracts the residual's response to those quantities with λ; [`gradients`] and
//! [`explicit`] are ∂y/∂θ and ∂y/∂p; [`conditioning`] says how close the state is to singular.

mod basis;
mod channels;
mod conditioning;
mod explicit;
mod gradients;
mod inputs;
mod parameter;
mod state;

use serde::Serialize;

pub use conditioning::{Conditioning, LastEvent, NEARLY_SINGULAR_RATIO, NEAR_EVENT_DISTANCE};
pub(crate) use parameter::classify as parameter_of_pointer;
pub(crate) use parameter::request_for;
pub use parameter::{requests, CostField, Parameter, Request};

use channels::{channels, Channels};
use explicit::{weighted_position_partials, SegmentGeometry};
use gradients::{sample_positions, tip_gradients, SampledPositions};
use inputs::{At, InputDerivative, ModelInputs};
use state::{levels_after, Known, State};

use crate::model::beam::Section;
use crate::model::document::Simulation;
use crate::model::effects::level_index;
use crate::model::error::{Error, InputError};
use crate::model::objectives::{Objective, Target};
use crate::model::scene::Input;
use crate::model::solve::Solution;

/// Derivatives of the outputs with respect to one number of the document (per unit of that
/// number as written: per degree for an `_deg` field). Objectives only when the document has them.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct OutputDerivatives {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shape: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cost: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub work: Option<f64>,
    pub tip_x: f64,
    pub tip_z: f64,
    pub tip_angle_deg: f64,
}

impl OutputDerivatives {
    /// The derivative of the objective named `kind` (`shape`, `cost`, `work`), if computed.
    pub fn objective(&self, kind: &str) -> Option<f64> {
        match kind {
            "shape" => self.shape,
            "cost" => self.cost,
            "work" => self.work,
            _ => None,
        }
    }
}

/// Derivatives per request (in the order of the requests), and how far the state they describe
/// is from singular.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensitivities {
    pub derivatives: Vec<OutputDerivatives>,
    pub conditioning: Conditioning,
    /// The shape error's samples at the final state, which the result need not compute again.
    pub final_shape: Option<SampledShape>,
}

/// The positions at s_i = i L / N, i = 1..N, of the first shape objective (N its points) and
/// its value: the bits of `Mesh::positions_at` and `objectives::shape_error`.
#[derive(Debug, Clone, PartialEq)]
pub struct SampledShape {
    pub points: usize,
    pub positions: Vec<[f64; 2]>,
    pub shape_error: f64,
}

/// The sensitivities asked for by `requests` (from [`requests`]) of the solved `simulation`.
pub fn sensitivities(
    requests: &[Request],
    simulation: &Simulation,
    solution: &Solution,
) -> Result<Sensitivities, Error> {
    let Simulation { beam, scene, objectives, .. } = simulation;
    let lengths: Vec<f64> = beam.segments.iter().map(|s| s.length).collect();
    let total = solution.length();
    let (mesh, theta) = solution.final_state();
    let levels = levels_after(&scene.sequence);
    let sections: Vec<Section> = beam.segments.iter().map(|s| s.section(beam.width)).collect();
    let known = solution.final_tangent().map_or(Known::Nothing, Known::Tangent);
    let final_state = State::new(beam, &sections, scene, mesh, theta, levels, known)?;
    let preload_stage = scene.sequence.iter().position(|s| s.ramp.contains(&Input::TipForce));
    let preload_state = match (solution.preload_state(), preload_stage) {
        (Some((mesh, theta)), Some(k)) => {
            let levels = levels_after(&scene.sequence[..=k]);
            let known = solution.preload_loads().map_or(Known::Nothing, Known::Loads);
            Some(State::new(beam, &sections, scene, mesh, theta, levels, known)?)
        }
        _ => None,
    };
    let electric = level_index(Input::ElectricField);
    let electric_levels =
        [final_state.levels[electric], preload_state.as_ref().map_or(0.0, |s| s.levels[electric])];
    let cost_parameters = objectives.iter().find_map(|o| match o {
        Objective::Cost(c) => Some(*c),
        _ => None,
    });
    let shape_objective = objectives.iter().find_map(|o| match o {
        Objective::Shape { target, points } => Some((target, *points)),
        _ => None,
    });
    let has_work = objectives.iter().any(|o| matches!(o, Objective::Work));
    let base = ModelInputs::new(beam, &sections, scene, cost_parameters, electric_levels);

    // The shape error's samples at the final state; their pieces give the tip too.
    let sampled = shape_objective.map(|(_, points)| {
        // The samples of `objectives::shape_error`: s_i = i L / N.
        let samples: Vec<f64> = (1..=points).map(|i| i as f64 * total / points as f64).collect();
        let positions = sample_positions(mesh, theta, &samples);
        (samples, positions)
    });
    // Adjoints of the tip at the final state: one back-substitution each.
    let final_tip = match &sampled {
        Some((_, positions)) => positions.tip_gradients(mesh.elements.len(), theta.len()),
        None => tip_gradients(mesh, theta),
    };
    let tip = final_tip.tip;
    let lambda_x = final_state.adjoint(&final_tip.x);
    let lambda_z = final_state.adjoint(&final_tip.z);
    let mut angle_gradient = vec![0.0; theta.len()];
    angle_gradient[theta.len() - 1] = 1f64.to_degrees();
    let lambda_angle = final_state.adjoint(&angle_gradient);
    let final_geometry = SegmentGeometry::new(mesh, &final_tip.element_chords, &lengths);
    let final_tip_partials = final_geometry.tip_partials(&lengths);
    let shape = shape_objective.zip(sampled.as_ref()).map(|((target, _), (samples, sampled))| {
        ShapeAdjoint::new(theta.len(), &final_geometry, &lengths, target, samples, sampled, total)
    });
    // Handed to the result, which then samples the shape no second time.
    let final_shape = shape.as_ref().zip(sampled).map(|(shape, (samples, sampled))| SampledShape {
        points: samples.len(),
        positions: sampled.positions,
        shape_error: shape.value,
    });
    let lambda_shape = shape.as_ref().map(|s| final_state.adjoint(&s.gradient));
    let mut lambdas: Vec<&[f64]> = vec![&lambda_x, &lambda_z, &lambda_angle];
    if let Some(l) = &lambda_shape {
        lambdas.push(l);
    }
    let mut at_final =
        channels(mesh, theta, &final_state.stiffness, &final_state.loads, &lengths, &lambdas)
            .into_iter();
    let mut next = || at_final.next().expect("one set of channels per adjoint");
    let (tip_x, tip_z, tip_angle) = (next(), next(), next());
    let shape_channels = lambda_shape.as_ref().map(|_| next());
    // f_work = F · (r_tip − r_tip,preloaded): at the final state its adjoint is F · (λ_x, λ_z).
    let force = scene.tip_force;
    let work_final = Channels::combination(&tip_x, force[0], &tip_z, force[1]);

    let (preload_tip, preload_tip_partials, work_preload) = match &preload_state {
        Some(state) => {
            let gradients = tip_gradients(state.mesh, state.theta);
            let geometry = SegmentGeometry::new(state.mesh, &gradients.element_chords, &lengths);
            let work_preload = has_work.then(|| {
                // The preloaded tip enters with −F.
                let gradient: Vec<f64> = gradients
                    .x
                    .iter()
                    .zip(&gradients.z)
                    .map(|(x, z)| -force[0] * x - force[1] * z)
                    .collect();
                let lambda = state.adjoint(&gradient);
                let sets = channels(
                    state.mesh,
                    state.theta,
                    &state.stiffness,
                    &state.loads,
                    &lengths,
                    &[&lambda],
                );
                sets.into_iter().next().expect("one set")
            });
            (gradients.tip, geometry.tip_partials(&lengths), work_preload)
        }
        None => {
            let direction = [beam.clamp_angle.cos(), beam.clamp_angle.sin()];
            ([total * direction[0], total * direction[1]], vec![direction; lengths.len()], None)
        }
    };

    let final_levels = final_state.channel_levels();
    let preload_levels = preload_state.as_ref().map(State::channel_levels);
    let closed_form = solution.diagnostics.closed_form;
    let mut derivatives = Vec::with_capacity(requests.len());
    for request in requests {
        let d = base.derivative(beam, &request.parameter, request.value, request.step);
        check_admissible(request, &base, &d, &final_state, closed_form)?;
        // λᵀ ∂g/∂p at the final state.
        let response = |c: &Channels| c.contract(final_levels, &base, &d, At::Final);
        let tip_move = d.along_lengths(&final_tip_partials);
        let mut out = OutputDerivatives {
            tip_x: tip_move[0] - response(&tip_x),
            tip_z: tip_move[1] - response(&tip_z),
            tip_angle_deg: -response(&tip_angle),
            ..OutputDerivatives::default()
        };
        if let (Some(shape), Some(c)) = (&shape, &shape_channels) {
            let explicit = d.length_dot(&shape.length_partials);
            out.shape = Some(explicit - response(c));
        }
        if cost_parameters.is_some() {
            out.cost = Some(d.cost());
        }
        if has_work {
            let pre_move = d.along_lengths(&preload_tip_partials);
            let explicit = d.tip_force[0] * (tip[0] - preload_tip[0])
                + d.tip_force[1] * (tip[1] - preload_tip[1])
                + force[0] * (tip_move[0] - pre_move[0])
                + force[1] * (tip_move[1] - pre_move[1]);
            let at_preload = match (&work_preload, preload_levels) {
                (Some(c), Some(levels)) => c.contract(levels, &base, &d, At::Preload),
                _ => 0.0,
            };
            out.work = Some(explicit - response(&work_final) - at_preload);
        }
        derivatives.push(out);
    }
    let conditioning = conditioning::conditioning(&final_state, beam, scene, solution);
    Ok(Sensitivities { derivatives, conditioning, final_shape })
}

/// Refuses a parameter whose change the final discretisation cannot represent.
fn check_admissible(
    request: &Request,
    base: &ModelInputs,
    d: &InputDerivative,
    state: &State,
    closed_form: bool,
) -> Result<(), InputError> {
    let moves = |v: &[f64; 2]| *v != [0.0, 0.0];
    let shape_dependent = moves(&d.tip_force)
        || moves(&d.gravity)
        || d.segments.iter().any(|(_, s)| moves(&s.couple))
        || (moves(&base.gravity) && d.segments.iter().any(|(_, s)| s.mass != 0.0));
    if closed_form && shape_dependent {
        return Err(InputError::new(
            &*request.field,
            format!(
                "{}: the path has no shape-dependent load (it is solved in closed form, one \
                 element per segment), so the derivative with respect to a load that would \
                 make it shape-dependent is not computed",
                request.pointer
            ),
        ));
    }
    let unramped = |input: Input, changes: bool| changes && state.levels[level_index(input)] == 0.0;
    let not_ramped = [
        (Input::TipForce, moves(&d.tip_force)),
        (Input::TipMoment, d.tip_moment != 0.0),
        (Input::Gravity, moves(&d.gravity)),
        (Input::MagneticField, d.magnetic_field_moves),
        (Input::ElectricField, d.electric_field_moves),
    ]
    .into_iter()
    .find(|&(input, changes)| unramped(input, changes));
    if let Some((input, _)) = not_ramped {
        return Err(InputError::new(
            &*request.field,
            format!(
                "{}: no stage of scene.sequence ramps {}, so it cannot change",
                request.pointer,
                input.name()
            ),
        ));
    }
    let gravity_on = state.levels[level_index(Input::Gravity)] != 0.0
        && (moves(&base.gravity) || moves(&d.gravity));
    if gravity_on && base.segments.iter().any(|s| s.mass.is_none() && s.length > 0.0) {
        return Err(InputError::new(
            &*request.field,
            format!("{}: gravity needs the density of every layer", request.pointer),
        ));
    }
    Ok(())
}

/// The shape error's adjoint right-hand side and explicit length derivatives at the final state.
struct ShapeAdjoint {
    /// f_shape, as `objectives::shape_error_at` sums it.
    value: f64,
    /// ∂f_shape/∂θ over every node.
    gradient: Vec<f64>,
    /// ∂f_shape/∂l_k at fixed nodal angles.
    length_partials: Vec<f64>,
}

impl ShapeAdjoint {
    fn new(
        nodes: usize,
        geometry: &SegmentGeometry,
        lengths: &[f64],
        target: &Target,
        samples: &[f64],
        sampled: &SampledPositions,
        total: f64,
    ) -> Self {
        let positions = &sampled.positions;
        let wanted = target.points_at(total, samples);
        let scale = 2.0 / (total * total);
        let weights: Vec<[f64; 2]> = positions
            .iter()
            .zip(&wanted)
            .map(|(r, t)| [scale * (r[0] - t[0]), scale * (r[1] - t[1])])
            .collect();
        let value = crate::model::objectives::shape_error_of(positions, &wanted, total);
        let gradient = sampled.gradient(&weights, nodes);
        let tangents = &sampled.tangents;
        let mut length_partials =
            weighted_position_partials(geometry, lengths, samples, positions, tangents, &weights);
        // A panel target scales with L (r_t(s_i) = L ρ(i/N)); a polyline target is resampled at
        // i·(its length)/N, independent of L. And f has 1/L².
        let target_scales = !matches!(target, Target::Points(_));
        let target_term: f64 = if target_scales {
            weights.iter().zip(&wanted).map(|(w, t)| (w[0] * t[0] + w[1] * t[1]) / total).sum()
        } else {
            0.0
        };
        for (k, partial) in length_partials.iter_mut().enumerate() {
            if lengths[k] > 0.0 {
                *partial -= target_term + 2.0 * value / total;
            }
        }
        Self { value, gradient, length_partials }
    }
}
