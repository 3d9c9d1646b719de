//! How far the final state is from losing stability, which is how far its derivatives can be
//! trusted: dθ/dp grows like 1 / λ_min(H) and is infinite at a bifurcation or a limit point.
//!
//! The measure is the stiffness of the softest mode v of the tangent stiffness H relative to its
//! bending stiffness alone, `vᵀHv / vᵀKv` (K: no loads): a ratio of energies, so a property of the
//! state rather than of the mesh (1: the loads do not soften the beam along v; above 1 they stiffen
//! it; 0: critical). v comes from a few inverse iterations with the factor already computed.

use serde::Serialize;

use super::state::State;
use crate::model::banded::Ldlt;
use crate::model::beam::Beam;
use crate::model::scene::{Input, Scene};
use crate::model::solve::{EventKind, Solution};
use crate::model::stability;
use crate::model::trig::sin_cos;

/// Below this stiffness ratio the derivatives describe a nearly singular state.
pub const NEARLY_SINGULAR_RATIO: f64 = 1e-2;
/// An event within this fraction of the last stage's load from its end is "at the final load".
pub const NEAR_EVENT_DISTANCE: f64 = 1e-2;
/// Inverse iterations: the mode converges as (λ1/λ2)^k, its Rayleigh quotient as (λ1/λ2)^(2k).
const INVERSE_ITERATIONS: usize = 5;

/// Reported next to the sensitivities (documents.md, "Sensitivities").
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Conditioning {
    /// vᵀHv / vᵀKv for the softest mode v of the tangent stiffness H at the final state, K the
    /// bending stiffness alone.
    pub stiffness_ratio: f64,
    /// Whether the final state is stable (the tangent stiffness positive definite).
    pub stable: bool,
    /// The path's last bifurcation or snap, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub last_event: Option<LastEvent>,
    /// True when the state is unstable, the stiffness ratio is below 1e-2, or the last event lies
    /// within 1 % of the final load: the derivatives then hold only very close to this design.
    pub nearly_singular: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LastEvent {
    pub kind: EventKind,
    pub stage: usize,
    pub fraction: f64,
    /// 1 − fraction when the event happened in the last stage that changes a load (how much of
    /// that stage's ramp was left); absent when later stages changed the loads.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub load_distance: Option<f64>,
}

pub(super) fn conditioning(
    state: &State,
    beam: &Beam,
    scene: &Scene,
    solution: &Solution,
) -> Conditioning {
    let stable = state.factor.negative_pivots() == 0;
    // vᵀHv comes with the mode (the factor is of H itself, unshifted); H is over the free nodes.
    let (mode, loaded) = softest_mode(&state.factor, state.theta.len() - 1);
    let stiffness_ratio = stability::stiffness_ratio(state.mesh, &state.stiffness, &mode, loaded);
    let last_stage = last_loading_stage(beam, scene);
    let last_event = solution.events.last().map(|event| LastEvent {
        kind: event.kind,
        stage: event.stage,
        fraction: event.fraction,
        load_distance: (Some(event.stage) == last_stage).then_some(1.0 - event.fraction),
    });
    let near_event =
        last_event.as_ref().and_then(|e| e.load_distance).is_some_and(|d| d < NEAR_EVENT_DISTANCE);
    // A NaN ratio (spectrum not resolved) counts as singular.
    let nearly_singular = !stable
        || stiffness_ratio.is_nan()
        || stiffness_ratio < NEARLY_SINGULAR_RATIO
        || near_event;
    Conditioning { stiffness_ratio, stable, last_event, nearly_singular }
}

/// The last stage that ramps a load which is on (non-zero and acting on some material).
fn last_loading_stage(beam: &Beam, scene: &Scene) -> Option<usize> {
    let on = |input: Input| match input {
        Input::TipForce => scene.tip_force != [0.0, 0.0],
        Input::TipMoment => scene.tip_moment != 0.0,
        Input::Gravity => scene.gravity != [0.0, 0.0],
        Input::MagneticField => scene.magnetic_field.strength != 0.0 && beam.has_magnetization(),
        Input::ElectricField => scene.electric_field != 0.0 && beam.has_electro_active(),
    };
    scene.sequence.iter().rposition(|stage| stage.ramp.iter().any(|&i| on(i)))
}

/// The unit eigenvector of the eigenvalue nearest zero (the lowest, for a positive definite
/// matrix) by inverse iteration with the matrix's factor, and its Rayleigh quotient.
fn softest_mode(factor: &Ldlt, n: usize) -> (Vec<f64>, f64) {
    // The crate's polynomial sine: a few ulps from libm's and a fraction of its cost.
    let start = stability::generic_start(n, |x| sin_cos(x).0);
    stability::inverse_iteration_with_quotient(factor, start, INVERSE_ITERATIONS)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::banded::SymmetricBanded;

    #[test]
    fn inverse_iteration_finds_the_lowest_mode() {
        // Tridiagonal (2, −1): eigenvalues 2 − 2 cos(kπ/(n+1)), the lowest mode sin(iπ/(n+1)).
        let n = 30;
        let mut a = SymmetricBanded::zeros(n, 1);
        for i in 0..n {
            a.add(i, i, 2.0);
            if i > 0 {
                a.add(i, i - 1, -1.0);
            }
        }
        let factor = a.factor().expect("positive definite");
        let (v, quotient) = softest_mode(&factor, n);
        let mut av = vec![0.0; n];
        a.multiply(&v, &mut av);
        let rayleigh: f64 = v.iter().zip(&av).map(|(x, y)| x * y).sum();
        let exact = 2.0 - 2.0 * (std::f64::consts::PI / (n as f64 + 1.0)).cos();
        assert!((rayleigh - exact).abs() < 1e-6 * exact, "{rayleigh} vs {exact}");
        // The quotient from the last step is vᵀAv without the product.
        assert!((quotient - rayleigh).abs() < 1e-12 * exact, "{quotient} vs {rayleigh}");
    }
}
