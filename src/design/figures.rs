//! The figures of a study, composed from results: a sweep's f_shape–f_cost scatter coloured by an
//! axis (the paper's figure 10), an optimisation front's pairwise projections (figure 12), and the
//! deformed shapes of chosen designs with their targets (figures 11 and 12).

use serde_json::Value;

use super::svg::beam::{self, BeamPicture};
use super::svg::scatter::{self, Panel, Series};
use super::svg::writer::PALETTE;
use super::sweep::{Sweep, SweepResult};

/// The sweep's scatter of the first two objectives (f_shape against f_cost when both are
/// asked for), coloured by the values of `color_by` (default: the first axis).
pub fn sweep_front(result: &SweepResult, color_by: Option<&str>) -> Result<String, String> {
    let axis_index = match color_by {
        None => 0,
        Some(name) => result.axes.iter().position(|a| a.name == name).ok_or_else(|| {
            let names: Vec<&str> = result.axes.iter().map(|a| a.name.as_str()).collect();
            format!("--color-by: no axis named {name:?} (axes: {})", names.join(", "))
        })?,
    };
    let kinds = &result.objectives;
    let (x, y) =
        match (kinds.iter().position(|k| k == "cost"), kinds.iter().position(|k| k == "shape")) {
            (Some(c), Some(s)) => (c, s),
            _ if kinds.len() >= 2 => (0, 1),
            _ => (0, 0),
        };
    let axis = &result.axes[axis_index];
    let series = axis
        .labels
        .iter()
        .enumerate()
        .map(|(v, label)| Series {
            label: format!("{}={label}", axis.name),
            color: PALETTE[v % PALETTE.len()].to_string(),
            ring: false,
            points: result
                .designs
                .iter()
                .filter(|d| d.index[axis_index] == v)
                .filter_map(|d| {
                    let values = d.objective_values.as_ref()?;
                    let mark = if d.non_dominated { " (non-dominated)" } else { "" };
                    Some(([values[x], values[y]], format!("{}{mark}", d.label)))
                })
                .collect(),
        })
        .collect::<Vec<Series>>();
    // The non-dominated designs again, ringed in black around their coloured dots.
    let mut series = series;
    series.push(Series {
        label: "non-dominated".into(),
        color: "black".into(),
        ring: true,
        points: result
            .designs
            .iter()
            .filter(|d| d.non_dominated)
            .filter_map(|d| {
                let values = d.objective_values.as_ref()?;
                Some(([values[x], values[y]], format!("{} (non-dominated)", d.label)))
            })
            .collect(),
    });
    let panel =
        Panel { x_label: objective_label(&kinds[x]), y_label: objective_label(&kinds[y]), series };
    Ok(scatter::render(
        &[panel],
        &format!("Sweep: {} designs, coloured by {}", result.designs.len(), axis.name),
    ))
}

/// Pairwise projections of a front: one panel per pair of objectives.
pub fn front_projections(kinds: &[String], points: &[(Vec<f64>, String)], title: &str) -> String {
    let mut panels = Vec::new();
    for i in 0..kinds.len() {
        for j in i + 1..kinds.len() {
            panels.push(Panel {
                x_label: objective_label(&kinds[i]),
                y_label: objective_label(&kinds[j]),
                series: vec![Series {
                    label: "front".into(),
                    color: PALETTE[0].into(),
                    ring: false,
                    points: points.iter().map(|(v, tip)| ([v[i], v[j]], tip.clone())).collect(),
                }],
            });
        }
    }
    if panels.is_empty() {
        // A single objective: its values against the design's rank in the list.
        panels.push(Panel {
            x_label: "design".into(),
            y_label: objective_label(&kinds[0]),
            series: vec![Series {
                label: "front".into(),
                color: PALETTE[0].into(),
                ring: false,
                points: points
                    .iter()
                    .enumerate()
                    .map(|(k, (v, tip))| ([k as f64, v[0]], tip.clone()))
                    .collect(),
            }],
        });
    }
    scatter::render(&panels, title)
}

/// The `count` best designs of a sweep by its first objective, drawn with their target.
pub fn sweep_shapes(sweep: &Sweep, result: &SweepResult, count: usize) -> Result<String, String> {
    let mut ranked: Vec<_> =
        result.designs.iter().filter(|d| d.objective_values.is_some()).collect();
    ranked.sort_by(|a, b| {
        a.objective_values.as_ref().unwrap()[0].total_cmp(&b.objective_values.as_ref().unwrap()[0])
    });
    ranked.truncate(count);
    let documents: Vec<Value> = ranked
        .iter()
        .map(|d| sweep.document(&d.index))
        .collect::<Result<_, _>>()
        .map_err(|e| e.to_string())?;
    // The result keeps the shapes of non-dominated designs only; the others are simulated again.
    let shapes: Vec<Vec<[f64; 2]>> = ranked
        .iter()
        .map(|d| match &d.shape {
            Some(shape) => Ok(shape.clone()),
            None => sweep.shape_of(&d.index),
        })
        .collect::<Result<_, _>>()?;
    let pictures: Vec<BeamPicture> = ranked
        .iter()
        .zip(&documents)
        .zip(&shapes)
        .map(|((d, document), shape)| BeamPicture {
            title: d.label.clone(),
            caption: caption(&result.objectives, d.objective_values.as_deref().unwrap_or_default()),
            document,
            shape,
        })
        .collect();
    Ok(beam::render(
        &pictures,
        &format!("Best {} designs by {}", pictures.len(), result.objectives[0]),
    ))
}

/// A design to draw: title, objective values, complete simulation document, computed shape.
pub type ShapeEntry = (String, Vec<f64>, Value, Vec<[f64; 2]>);

/// Deformed shapes of given designs.
pub fn design_shapes(kinds: &[String], designs: &[ShapeEntry], title: &str) -> String {
    let pictures: Vec<BeamPicture> = designs
        .iter()
        .map(|(name, values, document, shape)| BeamPicture {
            title: name.clone(),
            caption: caption(kinds, values),
            document,
            shape,
        })
        .collect();
    beam::render(&pictures, title)
}

/// `f_shape 0.12 · f_cost 1.6 · f_work -1.5e-4`.
pub fn caption(kinds: &[String], values: &[f64]) -> String {
    kinds
        .iter()
        .zip(values)
        .map(|(k, v)| format!("f_{k} {}", short(*v)))
        .collect::<Vec<_>>()
        .join(" · ")
}

fn short(v: f64) -> String {
    if v != 0.0 && (v.abs() < 1e-2 || v.abs() >= 1e4) {
        format!("{v:.2e}")
    } else {
        format!("{v:.3}")
    }
}

fn objective_label(kind: &str) -> String {
    match kind {
        "shape" => "f_shape".into(),
        "cost" => "f_cost ($)".into(),
        "work" => "f_work (J)".into(),
        other => other.into(),
    }
}
