//! Scatter plots of objective values: one or more panels side by side, each with its own axes,
//! series in categorical colours and a legend. An axis whose values are all positive and span more
//! than two decades is drawn on a log scale (shape errors range from 0.01 to 100).

use super::writer::{text_width, Svg};

/// Points of one colour.
pub struct Series {
    pub label: String,
    pub color: String,
    /// Drawn as rings around the points (to mark points of other series) instead of dots.
    pub ring: bool,
    /// Each point with a tooltip.
    pub points: Vec<([f64; 2], String)>,
}

/// One panel: two axes and its series.
pub struct Panel {
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
}

/// The plotting area of a panel; each panel adds margins as wide as its tick labels need.
const PLOT_W: f64 = 290.0;
const PANEL_H: f64 = 320.0;
const MARGIN_B: f64 = 50.0;
const MARGIN_T: f64 = 40.0;
const TITLE_SIZE: f64 = 15.0;
const LABEL_SIZE: f64 = 13.0;
const TICK_SIZE: f64 = 11.0;
const LEGEND_SIZE: f64 = 12.0;
const LEGEND_LINE_H: f64 = 20.0;
/// Space kept between text and the canvas's edges.
const PAD: f64 = 10.0;

/// Renders `panels` in a row under `title`, the legend (when any panel has several series) to the
/// right. The canvas is as wide as the panels, the title and the legend's labels need, and as
/// tall as the panels or the legend.
pub fn render(panels: &[Panel], title: &str) -> String {
    let frames: Vec<Frame> = {
        let mut left = 0.0;
        panels
            .iter()
            .map(|panel| {
                let frame = Frame::new(panel, left);
                left += frame.width;
                frame
            })
            .collect()
    };
    let panels_w: f64 = frames.iter().map(|f| f.width).sum();
    let legend: &[Series] = match panels.iter().any(|p| p.series.len() > 1) {
        true => &panels[0].series,
        false => &[],
    };
    let legend_w = legend
        .iter()
        .map(|s| 16.0 + text_width(&s.label, LEGEND_SIZE) + 2.0 * PAD)
        .fold(0.0, f64::max);
    let width = (panels_w + legend_w).max(text_width(title, TITLE_SIZE) + 2.0 * PAD);
    let legend_bottom = MARGIN_T + 20.0 + LEGEND_LINE_H * legend.len() as f64;
    let mut svg = Svg::new(width, (PANEL_H + 30.0).max(legend_bottom));
    svg.text([width / 2.0, 20.0], title, TITLE_SIZE, "middle", 0.0);
    for (panel, frame) in panels.iter().zip(frames) {
        draw_panel(&mut svg, panel, frame);
    }
    let x = panels_w + PAD;
    for (k, series) in legend.iter().enumerate() {
        let y = MARGIN_T + 20.0 + LEGEND_LINE_H * k as f64;
        if series.ring {
            svg.ring([x + 6.0, y - 4.0], 5.0, &series.color, "");
        } else {
            svg.circle([x + 6.0, y - 4.0], 5.0, &series.color, "");
        }
        svg.text([x + 16.0, y], &series.label, LEGEND_SIZE, "start", 0.0);
    }
    svg.finish()
}

/// Where a panel stands: its scales fitted to its points, and margins wide enough for the y tick
/// labels and the rotated y label on the left and half the last x tick label on the right.
struct Frame {
    x_axis: Scale,
    y_axis: Scale,
    left: f64,
    width: f64,
}

impl Frame {
    fn new(panel: &Panel, left: f64) -> Self {
        let all: Vec<[f64; 2]> =
            panel.series.iter().flat_map(|s| s.points.iter().map(|p| p.0)).collect();
        let mut x_axis = Scale::fit(all.iter().map(|p| p[0]), 0.0, 1.0);
        let y_axis = Scale::fit(all.iter().map(|p| p[1]), PANEL_H - MARGIN_B + 30.0, MARGIN_T);
        let widest = |axis: &Scale| {
            axis.ticks().iter().map(|(_, t)| text_width(t, TICK_SIZE)).fold(0.0, f64::max)
        };
        // The y label's line (LABEL_SIZE high, centred 16 px in), a gap, the tick labels, the tick.
        let margin_left = (widest(&y_axis) + 34.0).max(70.0);
        let margin_right = (widest(&x_axis) / 2.0 + 4.0).max(20.0);
        let plot_w =
            PLOT_W.max(text_width(&axis_label(&panel.x_label, &x_axis), LABEL_SIZE) + 40.0);
        (x_axis.from, x_axis.to) = (left + margin_left, left + margin_left + plot_w);
        Self { x_axis, y_axis, left, width: margin_left + plot_w + margin_right }
    }
}

fn draw_panel(svg: &mut Svg, panel: &Panel, frame: Frame) {
    let Frame { x_axis, y_axis, left, .. } = frame;
    let (x0, x1) = (x_axis.from, x_axis.to);
    let (y0, y1) = (y_axis.from, y_axis.to);
    svg.rect([x0, y1], [x1 - x0, y0 - y1], "none", "#444");
    for (value, text) in x_axis.ticks() {
        let x = x_axis.map(value);
        svg.line([x, y0], [x, y0 + 5.0], "#444", 1.0);
        svg.text([x, y0 + 18.0], &text, TICK_SIZE, "middle", 0.0);
    }
    for (value, text) in y_axis.ticks() {
        let y = y_axis.map(value);
        svg.line([x0 - 5.0, y], [x0, y], "#444", 1.0);
        svg.text([x0 - 8.0, y + 4.0], &text, TICK_SIZE, "end", 0.0);
    }
    let (x_label, y_label) =
        (axis_label(&panel.x_label, &x_axis), axis_label(&panel.y_label, &y_axis));
    svg.text([(x0 + x1) / 2.0, y0 + 38.0], &x_label, LABEL_SIZE, "middle", 0.0);
    svg.text([left + 16.0, (y0 + y1) / 2.0], &y_label, LABEL_SIZE, "middle", -90.0);
    for series in &panel.series {
        for (point, tip) in &series.points {
            if point[0].is_finite() && point[1].is_finite() {
                let at = [x_axis.map(point[0]), y_axis.map(point[1])];
                if series.ring {
                    svg.ring(at, 6.0, &series.color, tip);
                } else {
                    svg.circle(at, 3.5, &series.color, tip);
                }
            }
        }
    }
}

/// An axis's label, saying so when its scale is logarithmic.
fn axis_label(label: &str, axis: &Scale) -> String {
    if axis.log {
        format!("{label} (log)")
    } else {
        label.to_string()
    }
}

/// A linear or logarithmic map from data to screen; a logarithmic one spans whole decades.
pub(super) struct Scale {
    lo: f64,
    hi: f64,
    log: bool,
    from: f64,
    to: f64,
}

impl Scale {
    fn fit(values: impl Iterator<Item = f64>, from: f64, to: f64) -> Self {
        let finite: Vec<f64> = values.filter(|v| v.is_finite()).collect();
        let (mut lo, mut hi) = finite
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
        if finite.is_empty() {
            (lo, hi) = (0.0, 1.0);
        }
        let log = lo > 0.0 && hi / lo > 100.0;
        if log {
            (lo, hi) = (lo.log10().floor(), hi.log10().ceil());
        } else {
            let pad = if hi > lo { 0.05 * (hi - lo) } else { 0.5 * lo.abs().max(1e-12) };
            (lo, hi) = (lo - pad, hi + pad);
        }
        Self { lo, hi, log, from, to }
    }

    /// A logarithmic scale over the whole decades that hold the positive finite `values` (one
    /// decade when they span less, [1, 10] when there are none).
    pub(super) fn decades(values: impl Iterator<Item = f64>, from: f64, to: f64) -> Self {
        let (lo, hi) = values
            .filter(|v| v.is_finite() && *v > 0.0)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
        if !lo.is_finite() {
            return Self { lo: 0.0, hi: 1.0, log: true, from, to };
        }
        let (lo, hi) = (lo.log10().floor(), hi.log10().ceil());
        Self { lo, hi: if hi > lo { hi } else { lo + 1.0 }, log: true, from, to }
    }

    /// The exponents of the decades a logarithmic scale spans.
    pub(super) fn exponents(&self) -> std::ops::RangeInclusive<i32> {
        self.lo as i32..=self.hi as i32
    }

    pub(super) fn map(&self, value: f64) -> f64 {
        let v = if self.log { value.log10() } else { value };
        self.from + (v - self.lo) / (self.hi - self.lo) * (self.to - self.from)
    }

    /// Tick values with their labels.
    fn ticks(&self) -> Vec<(f64, String)> {
        if self.log {
            return self.exponents().map(|e| (10f64.powi(e), format!("1e{e}"))).collect();
        }
        let step = nice_step((self.hi - self.lo) / 5.0);
        let mut ticks = Vec::new();
        let mut t = (self.lo / step).ceil() * step;
        while t <= self.hi + 1e-9 * step {
            ticks.push((t, format_tick(t, step)));
            t += step;
        }
        ticks
    }
}

fn nice_step(raw: f64) -> f64 {
    let magnitude = 10f64.powf(raw.log10().floor());
    let fraction = raw / magnitude;
    let nice = if fraction < 1.5 {
        1.0
    } else if fraction < 3.5 {
        2.0
    } else if fraction < 7.5 {
        5.0
    } else {
        10.0
    };
    nice * magnitude
}

fn format_tick(value: f64, step: f64) -> String {
    let value = if value.abs() < step * 1e-9 { 0.0 } else { value };
    if (1.0..1e5).contains(&step) {
        format!("{value:.0}")
    } else if (1e-3..1.0).contains(&step) {
        let digits = (-step.log10()).ceil() as usize;
        format!("{value:.digits$}")
    } else {
        format!("{value:.1e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decade_scales_span_whole_decades() {
        let wide = Scale::decades([3e-7, f64::NAN, 0.0, 2e-3].into_iter(), 0.0, 100.0);
        assert_eq!(wide.exponents(), -7..=-2);
        assert!((wide.map(1e-7) - 0.0).abs() < 1e-12 && (wide.map(1e-2) - 100.0).abs() < 1e-12);
        assert_eq!(Scale::decades([5.0].into_iter(), 0.0, 1.0).exponents(), 0..=1);
        assert_eq!(Scale::decades(std::iter::empty(), 0.0, 1.0).exponents(), 0..=1);
    }

    #[test]
    fn scales_choose_log_for_wide_positive_ranges() {
        let linear = Scale::fit([1.0, 2.0, 3.0].into_iter(), 0.0, 100.0);
        assert!(!linear.log);
        assert!(linear.map(1.0) < linear.map(3.0));
        let log = Scale::fit([0.04, 95.0].into_iter(), 0.0, 100.0);
        assert!(log.log);
        assert_eq!(log.ticks().first().map(|t| t.1.clone()), Some("1e-2".to_string()));
        let work = Scale::fit([-1.5e-4, -1.0e-5].into_iter(), 0.0, 100.0);
        assert!(!work.log && work.ticks().len() >= 3);
    }

    #[test]
    fn renders_a_point_per_finite_value_and_a_legend() {
        let series = |label: &str, color: &str| Series {
            label: label.into(),
            color: color.into(),
            ring: false,
            points: vec![([1.0, 2.0], "a".into()), ([f64::NAN, 1.0], "skipped".into())],
        };
        let panel = Panel {
            x_label: "f_cost".into(),
            y_label: "f_shape".into(),
            series: vec![series("U=0", "red"), series("U=1", "blue")],
        };
        let out = render(&[panel], "front");
        assert_eq!(out.matches("<circle").count(), 2 + 2, "two points and two legend markers");
        assert!(out.contains(">U=1</text>"));
    }
}
