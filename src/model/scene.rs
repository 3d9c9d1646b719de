//! The validated scene: final values of the loads and the actuation sequence that ramps them.

/// Loads at their final values; an absent load is zero. Angles in radians.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// Uniform magnetic field: strength H (A/m) and direction φ_H (rad from +x towards +z).
    pub magnetic_field: MagneticField,
    /// Electric field E (V/m) applied to every electro-active layer.
    pub electric_field: f64,
    /// Dead tip force F = (F_x, F_z) (N).
    pub tip_force: [f64; 2],
    /// Tip couple M_tip (N·m), positive towards +θ.
    pub tip_moment: f64,
    /// Gravity g = (g_x, g_z) (m/s²).
    pub gravity: [f64; 2],
    /// Stages in order; every non-zero input is ramped by exactly one stage.
    pub sequence: Vec<Stage>,
}

#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MagneticField {
    pub strength: f64,
    pub angle: f64,
}

/// A load a stage can ramp.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Input {
    TipForce,
    TipMoment,
    Gravity,
    MagneticField,
    ElectricField,
}

impl Input {
    /// The name used in documents (`scene.sequence[].ramp`).
    pub fn name(self) -> &'static str {
        match self {
            Self::TipForce => "tip_force",
            Self::TipMoment => "tip_moment",
            Self::Gravity => "gravity",
            Self::MagneticField => "magnetic_field",
            Self::ElectricField => "electric_field",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|i| i.name() == name)
    }

    pub const ALL: [Input; 5] =
        [Self::TipForce, Self::TipMoment, Self::Gravity, Self::MagneticField, Self::ElectricField];
}

/// One stage of the actuation path: ramps `ramp` linearly from their current to their final value
/// in `steps` equal increments (the solver may subdivide, never coarsen).
#[derive(Debug, Clone, PartialEq)]
pub struct Stage {
    pub ramp: Vec<Input>,
    pub steps: usize,
}

impl Scene {
    /// The paper's order (model.md, "Actuation path"): mechanical loads in one step, then the
    /// magnetic field in 15 steps, then the electric field in 15 steps.
    pub fn default_sequence() -> Vec<Stage> {
        vec![
            Stage { ramp: vec![Input::TipForce, Input::TipMoment, Input::Gravity], steps: 1 },
            Stage { ramp: vec![Input::MagneticField], steps: 15 },
            Stage { ramp: vec![Input::ElectricField], steps: 15 },
        ]
    }
}
