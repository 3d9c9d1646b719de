//! Deformed shapes of designs, like the paper's figures 11 and 12: each segment's layers drawn as
//! bands along the computed centre line, coloured by material — magnetised layers red, deeper with
//! remanence; electro-active layers green; passive layers blue — with the target dashed over them.
//! Thicknesses are exaggerated and not to scale, so bands of folded neighbours may overlap.

use serde_json::Value;

use super::target::target_polyline;
use super::writer::{flow, shade, text_width, wrap, Svg};

/// One design to draw: its complete simulation document and its computed shape.
pub struct BeamPicture<'a> {
    pub title: String,
    pub caption: String,
    pub document: &'a Value,
    pub shape: &'a [[f64; 2]],
}

/// The smallest cell; cells widen to hold their titles and captions.
const CELL_W: f64 = 360.0;
const CELL_H: f64 = 260.0;
const PER_ROW: usize = 3;
/// Remanence drawn at full red (the case study's upper bound).
const FULL_RED_REMANENCE: f64 = 0.6;
/// Space kept between text and the canvas's edges.
const PAD: f64 = 16.0;
const TITLE_SIZE: f64 = 15.0;
const CELL_TITLE_SIZE: f64 = 13.0;
const CAPTION_SIZE: f64 = 11.0;
const LEGEND_SIZE: f64 = 11.0;
/// The top strip holding the figure's title.
const HEADER_H: f64 = 30.0;

/// Renders the pictures in rows of three under `title`, the legend under them. All cells share
/// one scale, so the shapes can be compared. A cell's title that repeats the figure's (one design
/// drawn alone) is not printed twice.
pub fn render(pictures: &[BeamPicture], title: &str) -> String {
    let rows = pictures.len().div_ceil(PER_ROW).max(1);
    let columns = pictures.len().clamp(1, PER_ROW);
    let cell_w = pictures
        .iter()
        .map(|p| {
            (text_width(&p.title, CELL_TITLE_SIZE).max(text_width(&p.caption, CAPTION_SIZE)))
                + 2.0 * PAD
        })
        .fold(CELL_W, f64::max);
    let cells_w = columns as f64 * cell_w;
    let legend = Legend::new();
    let width = cells_w.max(text_width(title, TITLE_SIZE) + 2.0 * PAD).max(legend.min_width());
    let legend_top = HEADER_H + rows as f64 * CELL_H;
    let legend_h = legend.height(width);
    let mut svg = Svg::new(width, legend_top + legend_h);
    svg.text([width / 2.0, 20.0], title, TITLE_SIZE, "middle", 0.0);
    legend.draw(&mut svg, legend_top, width);
    let length = pictures.iter().map(|p| beam_length(p.document)).fold(0.0, f64::max);
    if length <= 0.0 {
        return svg.finish();
    }
    // One scale for all cells, fitted to the box holding every shape and target.
    let mut bounds = [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY];
    for picture in pictures {
        let target =
            target_polyline(picture.document, beam_length(picture.document)).unwrap_or_default();
        for p in picture.shape.iter().chain(&target).chain(std::iter::once(&[0.0, 0.0])) {
            bounds = [
                bounds[0].min(p[0]),
                bounds[1].max(p[0]),
                bounds[2].min(p[1]),
                bounds[3].max(p[1]),
            ];
        }
    }
    let margin = 0.08 * length;
    let (span_x, span_z) =
        (bounds[1] - bounds[0] + 2.0 * margin, bounds[3] - bounds[2] + 2.0 * margin);
    let scale = ((CELL_W - 40.0) / span_x).min((CELL_H - 70.0) / span_z);
    // Cells centred when the title or the legend made the canvas wider than they are.
    let cells_left = (width - cells_w) / 2.0;
    for (i, picture) in pictures.iter().enumerate() {
        let (row, col) = (i / PER_ROW, i % PER_ROW);
        let (left, top) = (cells_left + col as f64 * cell_w, HEADER_H + row as f64 * CELL_H);
        let centre = [left + cell_w / 2.0, top + 30.0 + (CELL_H - 70.0) / 2.0];
        let middle = [(bounds[0] + bounds[1]) / 2.0, (bounds[2] + bounds[3]) / 2.0];
        let origin = [centre[0] - middle[0] * scale, centre[1] + middle[1] * scale];
        draw_picture(&mut svg, picture, origin, scale, length);
        draw_axes(&mut svg, [left, top], cell_w, origin, scale, length);
        if picture.title != title {
            svg.text([centre[0], top + 16.0], &picture.title, CELL_TITLE_SIZE, "middle", 0.0);
        }
        svg.text([centre[0], top + CELL_H - 10.0], &picture.caption, CAPTION_SIZE, "middle", 0.0);
    }
    svg.finish()
}

/// The clamp's axes in a cell: x and z through the clamp, with a scale bar of a round length in
/// mm (about a quarter of the beam), so that shapes read in real units.
fn draw_axes(
    svg: &mut Svg,
    cell: [f64; 2],
    cell_w: f64,
    origin: [f64; 2],
    scale: f64,
    length: f64,
) {
    let (left, right) = (cell[0] + 12.0, cell[0] + cell_w - 12.0);
    let (top, bottom) = (cell[1] + 26.0, cell[1] + CELL_H - 34.0);
    if (left..right).contains(&origin[0]) {
        svg.line([origin[0], top], [origin[0], bottom], "#ddd", 0.8);
    }
    if (top..bottom).contains(&origin[1]) {
        svg.line([left, origin[1]], [right, origin[1]], "#ddd", 0.8);
    }
    let bar_mm = scale_bar_mm(length * 1e3 / 4.0);
    let bar = bar_mm * 1e-3 * scale;
    let y = bottom + 2.0;
    let x = right - bar - 4.0;
    svg.line([x, y], [x + bar, y], "black", 1.5);
    svg.line([x, y - 4.0], [x, y + 4.0], "black", 1.0);
    svg.line([x + bar, y - 4.0], [x + bar, y + 4.0], "black", 1.0);
    svg.text([x + bar / 2.0, y - 6.0], &format!("{} mm", short_mm(bar_mm)), 10.0, "middle", 0.0);
    svg.text([left, y + 4.0], "x →, z ↑ from the clamp", 10.0, "start", 0.0);
}

/// The largest of 1, 2, 5 × 10ᵏ mm not above `mm`.
fn scale_bar_mm(mm: f64) -> f64 {
    if !(mm.is_finite() && mm > 0.0) {
        return 1.0;
    }
    let decade = 10f64.powf(mm.log10().floor());
    [5.0, 2.0, 1.0].into_iter().map(|m| m * decade).find(|&v| v <= mm).unwrap_or(decade)
}

fn short_mm(mm: f64) -> String {
    if mm >= 1.0 {
        format!("{mm:.0}")
    } else {
        format!("{mm}")
    }
}

/// What the colours and the dashes mean, and that thickness is not to scale: swatches flowed
/// into as many lines as the canvas's width needs, the note wrapped under them.
struct Legend {
    /// Each swatch's colour (`None`: the target's dashes) and label.
    entries: Vec<(Option<String>, String)>,
}

const SWATCH_W: f64 = 22.0;
const SWATCH_GAP: f64 = 6.0;
const ENTRY_GAP: f64 = 14.0;
const LEGEND_LINE_H: f64 = 20.0;
const NOTE_LINE_H: f64 = 15.0;
const NOTE: &str = "Layer thicknesses are exaggerated (not to scale); lengths are to scale.";

impl Legend {
    fn new() -> Self {
        let swatch = |color: String, label: &str| (Some(color), label.to_string());
        Self {
            entries: vec![
                swatch("rgb(60,110,200)".into(), "passive layer"),
                swatch("rgb(60,170,60)".into(), "electro-active layer"),
                swatch(shade([200, 20, 20], 0.15), "magnetised, weak remanence"),
                swatch(
                    shade([200, 20, 20], 1.0),
                    &format!("magnetised, remanence ≥ {FULL_RED_REMANENCE} T"),
                ),
                (None, "target".to_string()),
            ],
        }
    }

    fn entry_widths(&self) -> Vec<f64> {
        let label_w = |label: &str| SWATCH_W + SWATCH_GAP + text_width(label, LEGEND_SIZE);
        self.entries.iter().map(|(_, label)| label_w(label)).collect()
    }

    /// The narrowest canvas on which every entry fits on a line.
    fn min_width(&self) -> f64 {
        self.entry_widths().into_iter().fold(0.0, f64::max) + 2.0 * PAD
    }

    fn layout(&self, width: f64) -> (Vec<(f64, usize)>, Vec<String>) {
        let placed = flow(&self.entry_widths(), PAD, width - PAD, ENTRY_GAP);
        (placed, wrap(NOTE, LEGEND_SIZE, width - 2.0 * PAD))
    }

    fn height(&self, width: f64) -> f64 {
        let (placed, note) = self.layout(width);
        let lines = placed.last().map_or(0, |p| p.1 + 1);
        lines as f64 * LEGEND_LINE_H + note.len() as f64 * NOTE_LINE_H + 12.0
    }

    fn draw(&self, svg: &mut Svg, top: f64, width: f64) {
        let (placed, note) = self.layout(width);
        for ((color, label), (x, line)) in self.entries.iter().zip(&placed) {
            let y = top + 10.0 + *line as f64 * LEGEND_LINE_H;
            match color {
                Some(color) => svg.line([*x, y], [x + SWATCH_W, y], color, 6.0),
                None => svg.polyline(&[[*x, y], [x + SWATCH_W, y]], "black", 1.5, "5 3"),
            }
            svg.text([x + SWATCH_W + SWATCH_GAP, y + 4.0], label, LEGEND_SIZE, "start", 0.0);
        }
        let lines = placed.last().map_or(0, |p| p.1 + 1);
        let note_top = top + 10.0 + lines as f64 * LEGEND_LINE_H;
        for (k, line) in note.iter().enumerate() {
            svg.text([PAD, note_top + k as f64 * NOTE_LINE_H], line, LEGEND_SIZE, "start", 0.0);
        }
    }
}

fn beam_length(document: &Value) -> f64 {
    segments(document).iter().map(|s| s.length).sum()
}

struct LayerView {
    thickness: f64,
    color: String,
}

struct SegmentView {
    length: f64,
    layers: Vec<LayerView>,
}

/// What the drawing needs of the beam, read leniently (the model has validated the document).
fn segments(document: &Value) -> Vec<SegmentView> {
    let beam = &document["beam"];
    let materials = &beam["materials"];
    let Some(list) = beam["segments"].as_array() else { return Vec::new() };
    list.iter()
        .map(|segment| SegmentView {
            length: segment["length"].as_f64().unwrap_or(0.0),
            layers: segment["layers"]
                .as_array()
                .map(|layers| {
                    layers
                        .iter()
                        .map(|layer| {
                            let material = layer["material"].as_str().map(|m| &materials[m]);
                            let remanence = layer["magnetization"]["remanence"].as_f64();
                            let electro =
                                material.is_some_and(|m| m.get("electrostriction").is_some());
                            let color = match remanence {
                                Some(b) => {
                                    shade([200, 20, 20], 0.15 + 0.85 * (b / FULL_RED_REMANENCE))
                                }
                                None if electro => "rgb(60,170,60)".to_string(),
                                None => "rgb(60,110,200)".to_string(),
                            };
                            LayerView {
                                thickness: layer["thickness"].as_f64().unwrap_or(0.0),
                                color,
                            }
                        })
                        .collect()
                })
                .unwrap_or_default(),
        })
        .collect()
}

fn draw_picture(
    svg: &mut Svg,
    picture: &BeamPicture,
    origin: [f64; 2],
    scale: f64,
    common_length: f64,
) {
    let to_screen = |p: [f64; 2]| [origin[0] + p[0] * scale, origin[1] - p[1] * scale];
    // The clamp.
    svg.rect([origin[0] - 8.0, origin[1] - 14.0], [8.0, 28.0], "#bbb", "#555");
    let views = segments(picture.document);
    let length: f64 = views.iter().map(|s| s.length).sum();
    let shape = picture.shape;
    if shape.len() >= 2 && length > 0.0 {
        let thinnest = views
            .iter()
            .flat_map(|s| s.layers.iter().map(|l| l.thickness))
            .filter(|t| *t > 0.0)
            .fold(f64::INFINITY, f64::min);
        // Band widths grow with the cube root of the thickness: a 520 µm patch reads as a patch,
        // a 30 µm film stays visible.
        let band = |t: f64| 0.008 * common_length * scale * (t / thinnest).cbrt();
        let mut start = 0.0;
        for segment in &views {
            let end = start + segment.length;
            if segment.length > 0.0 {
                let stack: f64 = segment.layers.iter().map(|l| band(l.thickness)).sum();
                let mut below = -stack / 2.0;
                for layer in &segment.layers {
                    let width = band(layer.thickness);
                    let offset = below + width / 2.0;
                    let points: Vec<[f64; 2]> = offset_piece(shape, length, start, end)
                        .into_iter()
                        .map(|(p, normal)| {
                            let s = to_screen(p);
                            // Screen y points down, so the upper normal flips its second component.
                            [s[0] + normal[0] * offset, s[1] - normal[1] * offset]
                        })
                        .collect();
                    svg.polyline(&points, &layer.color, width, "");
                    below += width;
                }
            }
            start = end;
        }
    }
    if let Some(target) = target_polyline(picture.document, length) {
        let points: Vec<[f64; 2]> = target.into_iter().map(to_screen).collect();
        svg.polyline(&points, "black", 1.5, "5 3");
    }
}

/// Points of the centre line between arc lengths `from` and `to`, with unit upper normals. The
/// shape has `n + 1` points at `s = k L / n`.
fn offset_piece(shape: &[[f64; 2]], length: f64, from: f64, to: f64) -> Vec<([f64; 2], [f64; 2])> {
    let n = shape.len() - 1;
    let at = |s: f64| -> ([f64; 2], [f64; 2]) {
        let u = (s / length * n as f64).clamp(0.0, n as f64);
        let k = (u.floor() as usize).min(n - 1);
        let f = u - k as f64;
        let (a, b) = (shape[k], shape[k + 1]);
        let point = [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])];
        let (dx, dz) = (b[0] - a[0], b[1] - a[1]);
        let norm = dx.hypot(dz).max(1e-300);
        (point, [-dz / norm, dx / norm])
    };
    let mut out = vec![at(from)];
    let first = (from / length * n as f64).floor() as usize + 1;
    for k in first..=n {
        let s = k as f64 * length / n as f64;
        if s >= to {
            break;
        }
        out.push(at(s));
    }
    out.push(at(to));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn document() -> Value {
        json!({
            "beam": {
                "materials": {"eap": {"electrostriction": {}}, "passive": {}, "mae": {}},
                "segments": [
                    {"length": 0.01, "layers": [{"material": "eap", "thickness": 3e-5}, {"material": "passive", "thickness": 6.2e-5}]},
                    {"length": 0.02, "layers": [{"material": "eap", "thickness": 3e-5},
                        {"material": "mae", "thickness": 5.2e-4, "magnetization": {"remanence": 0.6}}]}
                ]
            },
            "objectives": [{"kind": "shape", "target": "ramp"}]
        })
    }

    #[test]
    fn draws_one_band_per_layer_per_segment_and_the_target() {
        let doc = document();
        let shape: Vec<[f64; 2]> = (0..=30).map(|k| [k as f64 * 0.001, 0.0]).collect();
        let picture = BeamPicture {
            title: "design".into(),
            caption: "f_shape 0.3".into(),
            document: &doc,
            shape: &shape,
        };
        let out = render(&[picture], "shapes");
        // Four layer bands, the target, and the target's sample in the legend.
        assert_eq!(out.matches("<polyline").count(), 4 + 1 + 1);
        assert!(out.contains("rgb(60,170,60)") && out.contains("rgb(60,110,200)"));
        // A 30 mm beam gets a 5 mm scale bar (the round length below a quarter of it).
        assert!(out.contains(">5 mm</text>"), "{out}");
        assert!(out.contains("electro-active layer") && out.contains("not to scale"));
        assert!(out.contains("rgb(200,20,20)"), "a 0.6 T patch is full red");
        assert!(out.contains("stroke-dasharray"));
    }

    #[test]
    fn scale_bars_are_round_lengths() {
        assert_eq!(scale_bar_mm(7.5), 5.0);
        assert_eq!(scale_bar_mm(2.0), 2.0);
        assert_eq!(scale_bar_mm(0.3), 0.2);
        assert_eq!(scale_bar_mm(19.0), 10.0);
    }

    #[test]
    fn pieces_follow_the_arc_length() {
        let shape: Vec<[f64; 2]> = (0..=10).map(|k| [k as f64, 0.0]).collect();
        let piece = offset_piece(&shape, 10.0, 2.5, 5.0);
        let xs: Vec<f64> = piece.iter().map(|p| p.0[0]).collect();
        assert_eq!(xs, vec![2.5, 3.0, 4.0, 5.0]);
        assert!(piece.iter().all(|p| p.1 == [0.0, 1.0]), "upper normal of a straight beam is +z");
    }
}
