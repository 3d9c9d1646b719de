//! The target curve of a shape objective, as a polyline to draw over a deformed beam: the model's
//! own target (`model::objectives::Target`), sampled densely. Drawing only: the model computes the
//! objective itself.

use serde_json::Value;

use crate::model::objectives::{ObjectiveSpec, Target};

/// Samples along the target: enough for its corners to look sharp at figure size.
const SAMPLES: usize = 240;

/// The target polyline of the first shape objective in `document`, for a beam of `length`.
pub fn target_polyline(document: &Value, length: f64) -> Option<Vec<[f64; 2]>> {
    let objectives = document.get("objectives")?.as_array()?;
    let spec =
        objectives.iter().find(|o| o.get("kind").and_then(Value::as_str) == Some("shape"))?;
    let spec: ObjectiveSpec = serde_json::from_value(spec.clone()).ok()?;
    let target = Target::from_spec(spec.target.as_ref()?, "objectives", length).ok()?;
    let s: Vec<f64> = (0..=SAMPLES).map(|k| k as f64 * length / SAMPLES as f64).collect();
    Some(target.points_at(length, &s))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn the_m_shape_retracts_the_tip_by_half_the_length() {
        let doc = json!({"objectives": [{"kind": "cost"}, {"kind": "shape", "target": "m-shape"}]});
        let points = target_polyline(&doc, 0.03).unwrap();
        let tip = points[points.len() - 1];
        assert!((tip[0] - 0.015).abs() < 1e-12 && tip[1].abs() < 1e-12, "{tip:?}");
    }

    #[test]
    fn ramp_and_custom_targets() {
        let ramp =
            target_polyline(&json!({"objectives": [{"kind": "shape", "target": "ramp"}]}), 0.03)
                .unwrap();
        let tip = ramp[ramp.len() - 1];
        assert!((tip[1] - 0.01 * 45f64.to_radians().sin()).abs() < 1e-12, "{tip:?}");
        let doc =
            json!({"objectives": [{"kind": "shape", "target": {"points": [[0, 0], [0.03, 0]]}}]});
        let line = target_polyline(&doc, 0.03).unwrap();
        assert!((line[line.len() - 1][0] - 0.03).abs() < 1e-12);
        assert!(target_polyline(&json!({"objectives": [{"kind": "cost"}]}), 0.03).is_none());
    }
}
