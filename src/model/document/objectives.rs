//! The `objectives` array of a simulation document.

use std::collections::HashMap;

use crate::model::checks::{check_at_most, fmt_number};

use crate::limits::Limits;
use crate::model::beam::Beam;
use crate::model::error::InputError;
use crate::model::objectives::{Objective, ObjectiveKind, ObjectiveSpec};

/// Validates the `objectives` array of a simulation document: each entry, and at most one
/// objective of each kind (the result has one value per kind).
pub(super) fn validate_objectives(
    specs: &[ObjectiveSpec],
    beam: &Beam,
    limits: &Limits,
) -> Result<Vec<Objective>, InputError> {
    let mut seen: HashMap<ObjectiveKind, usize> = HashMap::new();
    let mut objectives = Vec::with_capacity(specs.len());
    for (k, spec) in specs.iter().enumerate() {
        let path = format!("objectives[{k}]");
        if let Some(first) = seen.insert(spec.kind, k) {
            return Err(InputError::new(
                format!("{path}.kind"),
                format!(
                    "a second `{}` objective (the first is objectives[{first}])",
                    spec.kind.name()
                ),
            ));
        }
        if let Some(points) = spec.points {
            check_at_most(&format!("{path}.points"), points, limits.output_points)?;
        }
        let objective = Objective::from_spec(spec, &path, beam.length())?;
        if let Objective::Cost(cost) = &objective {
            check_remanence_below_full(beam, cost.remanence_full, &path)?;
        }
        objectives.push(objective);
    }
    Ok(objectives)
}

/// The cost objective prices a layer by its particle fraction `B_r / B_r,full`: a remanence above
/// `remanence_full` would be a fraction above 1.
fn check_remanence_below_full(
    beam: &Beam,
    remanence_full: f64,
    objective_path: &str,
) -> Result<(), InputError> {
    for (i, segment) in beam.segments.iter().enumerate() {
        for (j, layer) in segment.layers.iter().enumerate() {
            if let Some(m) = &layer.magnetization {
                if m.remanence > remanence_full {
                    return Err(InputError::new(
                        format!("beam.segments[{i}].layers[{j}].magnetization.remanence"),
                        format!(
                            "must be ≤ {objective_path}.remanence_full = {} T, the remanence of \
                             the pure particle phase (got {})",
                            fmt_number(remanence_full),
                            fmt_number(m.remanence)
                        ),
                    ));
                }
            }
        }
    }
    Ok(())
}
