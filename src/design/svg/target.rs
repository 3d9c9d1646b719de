//! The target curve of a shape objective, as a polyline to draw over a deformed beam. Built-in
//! targets are the panels of model.md ("Objectives"); custom panels and points are drawn as given.
//! Drawing only: the model computes the objective itself.

use serde_json::Value;

/// The target polyline of the first shape objective in `document`, for a beam of `length`.
pub fn target_polyline(document: &Value, length: f64) -> Option<Vec<[f64; 2]>> {
    let objectives = document.get("objectives")?.as_array()?;
    let spec =
        objectives.iter().find(|o| o.get("kind").and_then(Value::as_str) == Some("shape"))?;
    let target = spec.get("target")?;
    let panels: Vec<(f64, f64)> = match target {
        Value::String(name) if name == "m-shape" => {
            vec![(0.25, 60.0), (0.25, -60.0), (0.25, 60.0), (0.25, -60.0)]
        }
        Value::String(name) if name == "ramp" => {
            vec![(1.0 / 3.0, 0.0), (1.0 / 3.0, 45.0), (1.0 / 3.0, 0.0)]
        }
        Value::Object(map) if map.contains_key("panels") => map["panels"]
            .as_array()?
            .iter()
            .map(|p| Some((p.get(0)?.as_f64()?, p.get(1)?.as_f64()?)))
            .collect::<Option<_>>()?,
        Value::Object(map) if map.contains_key("points") => {
            return map["points"]
                .as_array()?
                .iter()
                .map(|p| Some([p.get(0)?.as_f64()?, p.get(1)?.as_f64()?]))
                .collect();
        }
        _ => return None,
    };
    let mut points = vec![[0.0, 0.0]];
    for (fraction, angle_deg) in panels {
        let last = *points.last()?;
        let (sin, cos) = angle_deg.to_radians().sin_cos();
        points.push([last[0] + fraction * length * cos, last[1] + fraction * length * sin]);
    }
    Some(points)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn the_m_shape_retracts_the_tip_by_half_the_length() {
        let doc = json!({"objectives": [{"kind": "cost"}, {"kind": "shape", "target": "m-shape"}]});
        let points = target_polyline(&doc, 0.03).unwrap();
        assert_eq!(points.len(), 5);
        let tip = points[4];
        assert!((tip[0] - 0.015).abs() < 1e-12 && tip[1].abs() < 1e-12, "{tip:?}");
    }

    #[test]
    fn ramp_and_custom_targets() {
        let ramp =
            target_polyline(&json!({"objectives": [{"kind": "shape", "target": "ramp"}]}), 0.03)
                .unwrap();
        assert!((ramp[3][1] - 0.01 * 45f64.to_radians().sin()).abs() < 1e-12);
        let doc = json!({"objectives": [{"kind": "shape", "target": {"points": [[0, 0], [0.01, 0.01]]}}]});
        assert_eq!(target_polyline(&doc, 0.03).unwrap(), vec![[0.0, 0.0], [0.01, 0.01]]);
        assert!(target_polyline(&json!({"objectives": [{"kind": "cost"}]}), 0.03).is_none());
    }
}
