//! The accuracy study's figure: one log–log panel per scene, tip error / L against time per
//! evaluation. Colour = method, marker = tolerance, a line per method through the best tolerance
//! at each resolution, a black ring on the Pareto-optimal rows.

use super::scatter::Scale;
use super::writer::{flow, text_width, wrap, Svg};
use crate::model::accuracy::{Row, SubjectStudy};
use crate::model::config::Method;

/// Errors below this (round-off) are drawn at it: a log axis has no zero.
const ERROR_FLOOR: f64 = 1e-16;
const PANEL_WIDTH: f64 = 520.0;
const PANEL_HEIGHT: f64 = 420.0;
const MARGIN_LEFT: f64 = 70.0;
const MARGIN_RIGHT: f64 = 20.0;
const MARGIN_TOP: f64 = 40.0;
const MARGIN_BOTTOM: f64 = 50.0;
const LEGEND_SIZE: f64 = 12.0;
const LEGEND_LINE_H: f64 = 24.0;
const NOTE_LINE_H: f64 = 16.0;
const NOTE: &str = "lines: best tolerance per resolution; errors below 1e-16 drawn at 1e-16";
const GRID: &str = "#ddd";

/// The SVG document of `studies`.
pub fn render(studies: &[SubjectStudy]) -> String {
    let panels = studies.len().max(1) as f64;
    let tolerances: Vec<f64> = {
        let mut t: Vec<f64> =
            studies.iter().flat_map(|st| st.rows.iter().map(|r| r.tolerance)).collect();
        t.sort_by(|a, b| b.total_cmp(a));
        t.dedup();
        t
    };
    let legend = Legend::new(&tolerances);
    let titles_w = studies.iter().map(|st| text_width(&st.name, 13.0) + 2.0 * MARGIN_RIGHT);
    let width = (titles_w.fold(PANEL_WIDTH, f64::max) * panels).max(legend.min_width());
    let panel_width = width / panels;
    let mut svg = Svg::new(width, PANEL_HEIGHT + legend.height(width));
    let tolerance_index = |tol: f64| tolerances.iter().position(|&t| t == tol).unwrap_or(0);
    for (k, study) in studies.iter().enumerate() {
        let left = k as f64 * panel_width + MARGIN_LEFT;
        let right = (k + 1) as f64 * panel_width - MARGIN_RIGHT;
        let (top, bottom) = (MARGIN_TOP, PANEL_HEIGHT - MARGIN_BOTTOM);
        let points: Vec<(f64, f64)> = study.rows.iter().filter_map(Row::point).collect();
        let x_axis = Scale::decades(points.iter().map(|p| p.1), left, right);
        let y_axis = Scale::decades(points.iter().map(|p| p.0.max(ERROR_FLOOR)), bottom, top);
        let x_of = |t: f64| x_axis.map(t);
        let y_of = |e: f64| y_axis.map(e.max(ERROR_FLOOR));
        let at = |(error, time): (f64, f64)| [x_of(time), y_of(error)];
        svg.text([0.5 * (left + right), 22.0], &study.name, 13.0, "middle", 0.0);
        svg.rect([left, top], [right - left, bottom - top], "none", "black");
        for d in x_axis.exponents() {
            let x = x_of(10f64.powi(d));
            svg.line([x, top], [x, bottom], GRID, 1.0);
            svg.text([x, bottom + 16.0], &format!("1e{d}"), 12.0, "middle", 0.0);
        }
        let decades = y_axis.exponents();
        let y_step = ((decades.end() - decades.start()) as f64 / 8.0).ceil().max(1.0) as usize;
        for d in decades.step_by(y_step) {
            let y = y_of(10f64.powi(d));
            svg.line([left, y], [right, y], GRID, 1.0);
            svg.text([left - 6.0, y + 4.0], &format!("1e{d}"), 12.0, "end", 0.0);
        }
        let axis_x = [0.5 * (left + right), bottom + 36.0];
        svg.text(axis_x, "time per evaluation (µs)", 12.0, "middle", 0.0);
        svg.text([left - 52.0, 0.5 * (top + bottom)], "tip error / L", 12.0, "middle", -90.0);
        for method in Method::ALL {
            let line = best_per_resolution(&study.rows, method);
            if line.len() > 1 {
                let path: Vec<[f64; 2]> = line.into_iter().map(at).collect();
                svg.polyline(&path, colour(method), 1.5, "");
            }
        }
        for row in &study.rows {
            let Some(point) = row.point() else { continue };
            let centre = at(point);
            marker(&mut svg, tolerance_index(row.tolerance), centre, colour(row.method));
            if row.pareto {
                svg.ring(centre, 8.0, "black", "");
            }
        }
    }
    legend.draw(&mut svg, width);
    svg.finish()
}

/// Methods and the Pareto ring on the first lines, the tolerances' markers on the next, the note
/// under them; each group flowed into as many lines as the width needs.
struct Legend {
    /// Per group, each entry's swatch and label.
    groups: [Vec<(Swatch, String)>; 2],
}

#[derive(Clone, Copy)]
enum Swatch {
    Method(Method),
    Pareto,
    Tolerance(usize),
}

const SWATCH_W: f64 = 24.0;
const SWATCH_GAP: f64 = 6.0;
const ENTRY_GAP: f64 = 18.0;

impl Legend {
    fn new(tolerances: &[f64]) -> Self {
        let mut methods: Vec<(Swatch, String)> =
            Method::ALL.iter().map(|&m| (Swatch::Method(m), m.name().to_string())).collect();
        methods.push((Swatch::Pareto, "Pareto-optimal".to_string()));
        let tolerances = tolerances
            .iter()
            .enumerate()
            .map(|(i, tol)| (Swatch::Tolerance(i), format!("tolerance {tol:e}")))
            .collect();
        Self { groups: [methods, tolerances] }
    }

    fn widths(group: &[(Swatch, String)]) -> Vec<f64> {
        group
            .iter()
            .map(|(_, label)| SWATCH_W + SWATCH_GAP + text_width(label, LEGEND_SIZE))
            .collect()
    }

    /// The narrowest canvas on which every entry fits on a line.
    fn min_width(&self) -> f64 {
        self.groups.iter().flat_map(|g| Self::widths(g)).fold(0.0, f64::max)
            + MARGIN_LEFT
            + MARGIN_RIGHT
    }

    /// Each entry's place as `(x, line)`, lines counted over both groups, and the note's lines.
    fn layout(&self, width: f64) -> (Vec<Vec<(f64, usize)>>, Vec<String>) {
        let mut first_line = 0;
        let placed = self
            .groups
            .iter()
            .map(|group| {
                let lines =
                    flow(&Self::widths(group), MARGIN_LEFT, width - MARGIN_RIGHT, ENTRY_GAP);
                let lines: Vec<(f64, usize)> =
                    lines.into_iter().map(|(x, line)| (x, first_line + line)).collect();
                first_line = lines.last().map_or(first_line, |p| p.1 + 1);
                lines
            })
            .collect();
        (placed, wrap(NOTE, LEGEND_SIZE, width - MARGIN_LEFT - MARGIN_RIGHT))
    }

    fn lines(placed: &[Vec<(f64, usize)>]) -> usize {
        placed.iter().flatten().map(|p| p.1 + 1).max().unwrap_or(0)
    }

    fn height(&self, width: f64) -> f64 {
        let (placed, note) = self.layout(width);
        10.0 + Self::lines(&placed) as f64 * LEGEND_LINE_H + note.len() as f64 * NOTE_LINE_H
    }

    fn draw(&self, svg: &mut Svg, width: f64) {
        let (placed, note) = self.layout(width);
        let line_y = |line: usize| PANEL_HEIGHT + 10.0 + line as f64 * LEGEND_LINE_H;
        for (group, places) in self.groups.iter().zip(&placed) {
            for ((swatch, label), &(x, line)) in group.iter().zip(places) {
                let y = line_y(line);
                match *swatch {
                    Swatch::Method(method) => {
                        svg.line([x, y], [x + SWATCH_W, y], colour(method), 3.0)
                    }
                    Swatch::Pareto => svg.ring([x + 8.0, y], 8.0, "black", ""),
                    Swatch::Tolerance(i) => marker(svg, i, [x + 8.0, y], "#555"),
                }
                svg.text([x + SWATCH_W + SWATCH_GAP, y + 4.0], label, LEGEND_SIZE, "start", 0.0);
            }
        }
        let note_top = line_y(Self::lines(&placed)) - 2.0;
        for (k, line) in note.iter().enumerate() {
            let y = note_top + k as f64 * NOTE_LINE_H;
            svg.text([MARGIN_LEFT, y], line, LEGEND_SIZE, "start", 0.0);
        }
    }
}

fn colour(method: Method) -> &'static str {
    match method {
        Method::FemP1 => "#1f77b4",
        Method::FemP2 => "#d95f02",
        Method::FemP3 => "#1b9e77",
    }
}

/// Marker `index` (one per tolerance: circle, square, triangle, diamond) centred at `[x, y]`.
fn marker(svg: &mut Svg, index: usize, [x, y]: [f64; 2], fill: &str) {
    let r = 4.5;
    match index % 4 {
        0 => svg.circle([x, y], r, fill, ""),
        1 => svg.rect([x - r, y - r], [2.0 * r, 2.0 * r], fill, "none"),
        2 => svg.polygon(
            &[[x, y - 1.2 * r], [x - 1.1 * r, y + 0.8 * r], [x + 1.1 * r, y + 0.8 * r]],
            fill,
        ),
        _ => svg.polygon(
            &[[x, y - 1.3 * r], [x + 1.3 * r, y], [x, y + 1.3 * r], [x - 1.3 * r, y]],
            fill,
        ),
    }
}

/// At each (method, elements): the fastest row whose error is within 1.5× of the least error
/// there — the tolerance at which the tolerance stops mattering.
fn best_per_resolution(rows: &[Row], method: Method) -> Vec<(f64, f64)> {
    let mut resolutions: Vec<usize> =
        rows.iter().filter(|r| r.method == method).map(|r| r.elements).collect();
    resolutions.dedup();
    resolutions
        .into_iter()
        .filter_map(|n| {
            let points: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| r.method == method && r.elements == n)
                .filter_map(Row::point)
                .collect();
            let least = points.iter().map(|p| p.0.max(ERROR_FLOOR)).fold(f64::INFINITY, f64::min);
            points
                .into_iter()
                .filter(|p| p.0.max(ERROR_FLOOR) <= 1.5 * least)
                .min_by(|a, b| a.1.total_cmp(&b.1))
        })
        .collect()
}
