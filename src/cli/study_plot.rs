//! Hand-written SVG of the accuracy study: one log–log panel per scene, tip error / L against
//! time per evaluation. Colour = method, marker = tolerance, a line per method through the best
//! tolerance at each resolution, a black ring on the Pareto-optimal rows.

use std::fmt::Write as _;

use beamopt::model::accuracy::{Row, SubjectStudy};
use beamopt::model::config::Method;

/// Errors below this (round-off) are drawn at it: a log axis has no zero.
const ERROR_FLOOR: f64 = 1e-16;
const PANEL_WIDTH: f64 = 520.0;
const PANEL_HEIGHT: f64 = 420.0;
const MARGIN_LEFT: f64 = 70.0;
const MARGIN_RIGHT: f64 = 20.0;
const MARGIN_TOP: f64 = 40.0;
const MARGIN_BOTTOM: f64 = 50.0;
const LEGEND_HEIGHT: f64 = 60.0;

fn colour(method: Method) -> &'static str {
    match method {
        Method::FemP1 => "#1f77b4",
        Method::FemP2 => "#d95f02",
        Method::FemP3 => "#1b9e77",
    }
}

/// Escapes text for XML content and attributes.
fn escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// A decade range [lo, hi] (log10) covering `values`.
fn decades(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite() && *v > 0.0)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let (lo, hi) = (lo.log10().floor(), hi.log10().ceil());
    if hi > lo {
        (lo, hi)
    } else {
        (lo, lo + 1.0)
    }
}

/// Marker `index` (one per tolerance) centred at (x, y).
fn marker(index: usize, x: f64, y: f64, fill: &str) -> String {
    let r = 4.5;
    match index % 4 {
        0 => format!(r#"<circle cx="{x:.1}" cy="{y:.1}" r="{r}" fill="{fill}"/>"#),
        1 => format!(
            r#"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="{fill}"/>"#,
            x - r,
            y - r,
            2.0 * r,
            2.0 * r
        ),
        2 => format!(
            r#"<polygon points="{:.1},{:.1} {:.1},{:.1} {:.1},{:.1}" fill="{fill}"/>"#,
            x,
            y - 1.2 * r,
            x - 1.1 * r,
            y + 0.8 * r,
            x + 1.1 * r,
            y + 0.8 * r
        ),
        _ => format!(
            r#"<polygon points="{:.1},{:.1} {:.1},{:.1} {:.1},{:.1} {:.1},{:.1}" fill="{fill}"/>"#,
            x,
            y - 1.3 * r,
            x + 1.3 * r,
            y,
            x,
            y + 1.3 * r,
            x - 1.3 * r,
            y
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

/// The SVG document.
pub fn accuracy_svg(studies: &[SubjectStudy]) -> String {
    let panels = studies.len().max(1) as f64;
    let width = PANEL_WIDTH * panels;
    let height = PANEL_HEIGHT + LEGEND_HEIGHT;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(s, r#"<rect width="{width}" height="{height}" fill="white"/>"#);
    let tolerances: Vec<f64> = {
        let mut t: Vec<f64> =
            studies.iter().flat_map(|st| st.rows.iter().map(|r| r.tolerance)).collect();
        t.sort_by(|a, b| b.total_cmp(a));
        t.dedup();
        t
    };
    let tolerance_index = |tol: f64| tolerances.iter().position(|&t| t == tol).unwrap_or(0);
    for (k, study) in studies.iter().enumerate() {
        let left = k as f64 * PANEL_WIDTH + MARGIN_LEFT;
        let right = (k + 1) as f64 * PANEL_WIDTH - MARGIN_RIGHT;
        let (top, bottom) = (MARGIN_TOP, PANEL_HEIGHT - MARGIN_BOTTOM);
        let points: Vec<(f64, f64)> = study.rows.iter().filter_map(Row::point).collect();
        let (x_lo, x_hi) = decades(points.iter().map(|p| p.1));
        let (y_lo, y_hi) = decades(points.iter().map(|p| p.0.max(ERROR_FLOOR)));
        let x_of = |t: f64| left + (t.log10() - x_lo) / (x_hi - x_lo) * (right - left);
        let y_of =
            |e: f64| bottom - (e.max(ERROR_FLOOR).log10() - y_lo) / (y_hi - y_lo) * (bottom - top);
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="22" text-anchor="middle" font-size="13">{}</text>"#,
            0.5 * (left + right),
            escape(&study.name)
        );
        let _ = writeln!(
            s,
            r#"<rect x="{left:.1}" y="{top:.1}" width="{:.1}" height="{:.1}" fill="none" stroke="black"/>"#,
            right - left,
            bottom - top
        );
        for d in x_lo as i32..=x_hi as i32 {
            let x = x_of(10f64.powi(d));
            let _ = writeln!(
                s,
                r##"<line x1="{x:.1}" y1="{top:.1}" x2="{x:.1}" y2="{bottom:.1}" stroke="#ddd"/><text x="{x:.1}" y="{:.1}" text-anchor="middle">1e{d}</text>"##,
                bottom + 16.0
            );
        }
        let y_step = ((y_hi - y_lo) / 8.0).ceil().max(1.0) as i32;
        for d in (y_lo as i32..=y_hi as i32).step_by(y_step as usize) {
            let y = y_of(10f64.powi(d));
            let _ = writeln!(
                s,
                r##"<line x1="{left:.1}" y1="{y:.1}" x2="{right:.1}" y2="{y:.1}" stroke="#ddd"/><text x="{:.1}" y="{:.1}" text-anchor="end">1e{d}</text>"##,
                left - 6.0,
                y + 4.0
            );
        }
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">time per evaluation (µs)</text>"#,
            0.5 * (left + right),
            bottom + 36.0
        );
        let _ = writeln!(
            s,
            r#"<text transform="translate({:.1},{:.1}) rotate(-90)" text-anchor="middle">tip error / L</text>"#,
            left - 52.0,
            0.5 * (top + bottom)
        );
        for method in Method::ALL {
            let line = best_per_resolution(&study.rows, method);
            if line.len() > 1 {
                let path: Vec<String> =
                    line.iter().map(|&(e, t)| format!("{:.1},{:.1}", x_of(t), y_of(e))).collect();
                let _ = writeln!(
                    s,
                    r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="1.5"/>"#,
                    path.join(" "),
                    colour(method)
                );
            }
        }
        for row in &study.rows {
            let Some((error, time)) = row.point() else { continue };
            let (x, y) = (x_of(time), y_of(error));
            let _ =
                writeln!(s, "{}", marker(tolerance_index(row.tolerance), x, y, colour(row.method)));
            if row.pareto {
                let _ = writeln!(
                    s,
                    r#"<circle cx="{x:.1}" cy="{y:.1}" r="8" fill="none" stroke="black" stroke-width="1.2"/>"#
                );
            }
        }
    }
    // Legend: methods, tolerances, Pareto ring.
    let y = PANEL_HEIGHT + 10.0;
    let mut x = MARGIN_LEFT;
    for method in Method::ALL {
        let _ = writeln!(
            s,
            r#"<line x1="{x:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="{}" stroke-width="3"/><text x="{:.1}" y="{:.1}">{}</text>"#,
            x + 24.0,
            colour(method),
            x + 30.0,
            y + 4.0,
            method.name()
        );
        x += 100.0;
    }
    let _ = writeln!(
        s,
        r#"<circle cx="{:.1}" cy="{y:.1}" r="8" fill="none" stroke="black" stroke-width="1.2"/><text x="{:.1}" y="{:.1}">Pareto-optimal</text>"#,
        x + 8.0,
        x + 22.0,
        y + 4.0
    );
    let y = y + 24.0;
    let mut x = MARGIN_LEFT;
    for (i, tol) in tolerances.iter().enumerate() {
        let _ = writeln!(
            s,
            r#"{}<text x="{:.1}" y="{:.1}">tolerance {tol:e}</text>"#,
            marker(i, x + 8.0, y, "#555"),
            x + 20.0,
            y + 4.0
        );
        x += 130.0;
    }
    let _ = writeln!(
        s,
        r##"<text x="{:.1}" y="{:.1}" fill="#555">lines: best tolerance per resolution; errors below 1e-16 drawn at 1e-16</text>"##,
        MARGIN_LEFT,
        y + 22.0
    );
    s.push_str("</svg>\n");
    s
}
