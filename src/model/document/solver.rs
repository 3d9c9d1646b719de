//! The `solver` and `output` sections: a preset with single overrides, and what the result
//! contains.

use serde::Deserialize;

use super::OutputSpec;
use crate::limits::Limits;
use crate::model::checks::{check_at_least_one, check_at_most, check_non_negative, check_positive};
use crate::model::config::{Method, SolverConfig};
use crate::model::error::InputError;

/// `{"preset": ...}` plus optional overrides of single settings.
#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverDocument {
    #[serde(default)]
    pub preset: Option<String>,
    #[serde(default)]
    pub method: Option<Method>,
    #[serde(default)]
    pub elements: Option<usize>,
    #[serde(default)]
    pub tolerance: Option<f64>,
    #[serde(default)]
    pub path_tolerance: Option<f64>,
    #[serde(default)]
    pub max_iterations: Option<usize>,
    #[serde(default)]
    pub max_step_angle_deg: Option<f64>,
    #[serde(default)]
    pub max_halvings: Option<usize>,
    #[serde(default)]
    pub time_limit_ms: Option<u64>,
    /// Largest accepted jump of the bending moment between elements (relative); 0 disables
    /// adaptive refinement.
    #[serde(default)]
    pub refine_tolerance: Option<f64>,
    /// Uniform refinements of the final state (each halves every element); 0 keeps the path's
    /// mesh.
    #[serde(default)]
    pub final_refinements: Option<usize>,
}

#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputDocument {
    #[serde(default)]
    pub points: Option<usize>,
    #[serde(default)]
    pub every_step: Option<bool>,
    /// JSON pointers to differentiate the outputs by (read by `model::sensitivity::requests`).
    #[serde(default)]
    pub sensitivities: Option<Vec<String>>,
}

impl SolverDocument {
    /// The preset (default `balanced`) with the overrides applied, under the default [`Limits`].
    pub fn validate(&self) -> Result<SolverConfig, InputError> {
        self.validate_with(&Limits::default())
    }

    /// The preset (default `balanced`) with the overrides applied; `solver.elements` and
    /// `solver.time_limit_ms` bounded by `limits`.
    pub fn validate_with(&self, limits: &Limits) -> Result<SolverConfig, InputError> {
        let preset = self.preset.as_deref().unwrap_or("balanced");
        let Some(mut config) = SolverConfig::preset(preset) else {
            return Err(InputError::new(
                "solver.preset",
                format!("unknown preset `{preset}` (known: {})", SolverConfig::PRESETS.join(", ")),
            ));
        };
        if let Some(method) = self.method {
            config.method = method;
        }
        if let Some(elements) = self.elements {
            config.elements = check_at_least_one("solver.elements", elements)?;
            check_at_most("solver.elements", elements, limits.elements)?;
        }
        if let Some(tolerance) = self.tolerance {
            config.tolerance = check_positive("solver.tolerance", tolerance)?;
        }
        if let Some(path_tolerance) = self.path_tolerance {
            config.path_tolerance = Some(check_positive("solver.path_tolerance", path_tolerance)?);
        }
        if let Some(max_iterations) = self.max_iterations {
            config.max_iterations = check_at_least_one("solver.max_iterations", max_iterations)?;
        }
        if let Some(angle_deg) = self.max_step_angle_deg {
            config.max_step_angle =
                check_positive("solver.max_step_angle_deg", angle_deg)?.to_radians();
        }
        if let Some(max_halvings) = self.max_halvings {
            config.max_halvings = max_halvings;
        }
        if let Some(time_limit_ms) = self.time_limit_ms {
            if time_limit_ms == 0 {
                return Err(InputError::new("solver.time_limit_ms", "must be ≥ 1 (got 0)"));
            }
            check_at_most("solver.time_limit_ms", time_limit_ms, limits.time_limit_ms)?;
            config.time_limit_ms = time_limit_ms;
        }
        if let Some(refine_tolerance) = self.refine_tolerance {
            config.refine_tolerance =
                check_non_negative("solver.refine_tolerance", refine_tolerance)?;
        }
        if let Some(final_refinements) = self.final_refinements {
            // A rule of the document, not one of the service's limits.
            if final_refinements > MAX_FINAL_REFINEMENTS {
                return Err(InputError::new(
                    "solver.final_refinements",
                    format!("must be ≤ {MAX_FINAL_REFINEMENTS} (got {final_refinements})"),
                ));
            }
            config.final_refinements = final_refinements;
        }
        Ok(config)
    }
}

/// Each final refinement doubles the mesh; the solver also stops at its node cap.
const MAX_FINAL_REFINEMENTS: usize = 4;

impl OutputDocument {
    pub fn validate(&self) -> Result<OutputSpec, InputError> {
        self.validate_with(&Limits::default())
    }

    /// The output settings; `output.points` bounded by `limits`.
    pub fn validate_with(&self, limits: &Limits) -> Result<OutputSpec, InputError> {
        let defaults = OutputSpec::default();
        let points = check_at_least_one("output.points", self.points.unwrap_or(defaults.points))?;
        check_at_most("output.points", points, limits.output_points)?;
        if let Some(pointers) = &self.sensitivities {
            check_at_most("output.sensitivities", pointers.len(), limits.sensitivities)?;
        }
        Ok(OutputSpec { points, every_step: self.every_step.unwrap_or(defaults.every_step) })
    }
}
