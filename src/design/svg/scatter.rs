//! Scatter plots of objective values: one or more panels side by side, each with its own axes,
//! series in categorical colours and a legend. An axis whose values are all positive and span more
//! than two decades is drawn on a log scale (shape errors range from 0.01 to 100).

use super::writer::Svg;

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

const PANEL_W: f64 = 380.0;
const PANEL_H: f64 = 320.0;
const MARGIN_L: f64 = 70.0;
const MARGIN_B: f64 = 50.0;
const MARGIN_T: f64 = 40.0;
const LEGEND_W: f64 = 150.0;

/// Renders `panels` in a row under `title`.
pub fn render(panels: &[Panel], title: &str) -> String {
    let legend_needed = panels.iter().any(|p| p.series.len() > 1);
    let width = panels.len() as f64 * PANEL_W + if legend_needed { LEGEND_W } else { 0.0 };
    let mut svg = Svg::new(width, PANEL_H + 30.0);
    svg.text([width / 2.0, 20.0], title, 15.0, "middle", 0.0);
    for (i, panel) in panels.iter().enumerate() {
        draw_panel(&mut svg, panel, i as f64 * PANEL_W);
    }
    if legend_needed {
        let x = panels.len() as f64 * PANEL_W + 10.0;
        for (k, series) in panels[0].series.iter().enumerate() {
            let y = MARGIN_T + 20.0 + 20.0 * k as f64;
            if series.ring {
                svg.ring([x + 6.0, y - 4.0], 5.0, &series.color, "");
            } else {
                svg.circle([x + 6.0, y - 4.0], 5.0, &series.color, "");
            }
            svg.text([x + 16.0, y], &series.label, 12.0, "start", 0.0);
        }
    }
    svg.finish()
}

fn draw_panel(svg: &mut Svg, panel: &Panel, left: f64) {
    let all: Vec<[f64; 2]> =
        panel.series.iter().flat_map(|s| s.points.iter().map(|p| p.0)).collect();
    let x_axis = Scale::fit(all.iter().map(|p| p[0]), left + MARGIN_L, left + PANEL_W - 20.0);
    let y_axis = Scale::fit(all.iter().map(|p| p[1]), PANEL_H - MARGIN_B + 30.0, MARGIN_T);
    let (x0, x1) = (left + MARGIN_L, left + PANEL_W - 20.0);
    let (y0, y1) = (PANEL_H - MARGIN_B + 30.0, MARGIN_T);
    svg.rect([x0, y1], [x1 - x0, y0 - y1], "none", "#444");
    for (value, text) in x_axis.ticks() {
        let x = x_axis.map(value);
        svg.line([x, y0], [x, y0 + 5.0], "#444", 1.0);
        svg.text([x, y0 + 18.0], &text, 11.0, "middle", 0.0);
    }
    for (value, text) in y_axis.ticks() {
        let y = y_axis.map(value);
        svg.line([x0 - 5.0, y], [x0, y], "#444", 1.0);
        svg.text([x0 - 8.0, y + 4.0], &text, 11.0, "end", 0.0);
    }
    let x_label =
        if x_axis.log { format!("{} (log)", panel.x_label) } else { panel.x_label.clone() };
    let y_label =
        if y_axis.log { format!("{} (log)", panel.y_label) } else { panel.y_label.clone() };
    svg.text([(x0 + x1) / 2.0, y0 + 38.0], &x_label, 13.0, "middle", 0.0);
    svg.text([left + 16.0, (y0 + y1) / 2.0], &y_label, 13.0, "middle", -90.0);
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
