//! A minimal SVG writer: the handful of elements the plots need, with text escaped and numbers
//! printed short. Coordinates are screen pixels, y down.

use std::fmt::Write;

/// An SVG document being built.
pub struct Svg {
    width: f64,
    height: f64,
    body: String,
}

impl Svg {
    pub fn new(width: f64, height: f64) -> Self {
        Self { width, height, body: String::new() }
    }

    pub fn line(&mut self, from: [f64; 2], to: [f64; 2], stroke: &str, width: f64) {
        let _ = writeln!(
            self.body,
            r#"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="{stroke}" stroke-width="{}"/>"#,
            n(from[0]),
            n(from[1]),
            n(to[0]),
            n(to[1]),
            n(width)
        );
    }

    /// An open polyline; `dash` like `"6 4"` or empty for solid.
    pub fn polyline(&mut self, points: &[[f64; 2]], stroke: &str, width: f64, dash: &str) {
        if points.len() < 2 {
            return;
        }
        let coords: Vec<String> =
            points.iter().map(|p| format!("{},{}", n(p[0]), n(p[1]))).collect();
        let dash =
            if dash.is_empty() { String::new() } else { format!(r#" stroke-dasharray="{dash}""#) };
        let _ = writeln!(
            self.body,
            r#"<polyline points="{}" fill="none" stroke="{stroke}" stroke-width="{}" stroke-linejoin="round"{dash}/>"#,
            coords.join(" "),
            n(width)
        );
    }

    pub fn circle(&mut self, centre: [f64; 2], radius: f64, fill: &str, title: &str) {
        let _ = write!(
            self.body,
            r#"<circle cx="{}" cy="{}" r="{}" fill="{fill}""#,
            n(centre[0]),
            n(centre[1]),
            n(radius)
        );
        if title.is_empty() {
            self.body.push_str("/>\n");
        } else {
            let _ = writeln!(self.body, "><title>{}</title></circle>", escape(title));
        }
    }

    /// A hollow circle: a ring of colour `stroke` around `centre`.
    pub fn ring(&mut self, centre: [f64; 2], radius: f64, stroke: &str, title: &str) {
        let _ = write!(
            self.body,
            r#"<circle cx="{}" cy="{}" r="{}" fill="none" stroke="{stroke}" stroke-width="1.5""#,
            n(centre[0]),
            n(centre[1]),
            n(radius)
        );
        if title.is_empty() {
            self.body.push_str("/>\n");
        } else {
            let _ = writeln!(self.body, "><title>{}</title></circle>", escape(title));
        }
    }

    /// A filled polygon through `points`.
    pub fn polygon(&mut self, points: &[[f64; 2]], fill: &str) {
        let coords: Vec<String> =
            points.iter().map(|p| format!("{},{}", n(p[0]), n(p[1]))).collect();
        let _ = writeln!(self.body, r#"<polygon points="{}" fill="{fill}"/>"#, coords.join(" "));
    }

    pub fn rect(&mut self, corner: [f64; 2], size: [f64; 2], fill: &str, stroke: &str) {
        let _ = writeln!(
            self.body,
            r#"<rect x="{}" y="{}" width="{}" height="{}" fill="{fill}" stroke="{stroke}"/>"#,
            n(corner[0]),
            n(corner[1]),
            n(size[0]),
            n(size[1])
        );
    }

    /// Text at `at`; `anchor` is `start`, `middle` or `end`; `rotate` in degrees about `at`.
    pub fn text(&mut self, at: [f64; 2], content: &str, size: f64, anchor: &str, rotate: f64) {
        let transform = if rotate == 0.0 {
            String::new()
        } else {
            format!(r#" transform="rotate({} {} {})""#, n(rotate), n(at[0]), n(at[1]))
        };
        let _ = writeln!(
            self.body,
            r#"<text x="{}" y="{}" font-size="{}" text-anchor="{anchor}"{transform}>{}</text>"#,
            n(at[0]),
            n(at[1]),
            n(size),
            escape(content)
        );
    }

    /// The finished document.
    pub fn finish(self) -> String {
        format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" \
             font-family=\"sans-serif\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n{}</svg>\n",
            self.body,
            w = n(self.width),
            h = n(self.height)
        )
    }
}

/// A colour `rgb(r,g,b)` blended from white (`t = 0`) to `full` (`t = 1`).
pub fn shade(full: [u8; 3], t: f64) -> String {
    let t = t.clamp(0.0, 1.0);
    let mix = |c: u8| (255.0 + (f64::from(c) - 255.0) * t).round() as u8;
    format!("rgb({},{},{})", mix(full[0]), mix(full[1]), mix(full[2]))
}

/// Ten distinguishable colours for categories.
pub const PALETTE: [&str; 10] = [
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
    "#bcbd22", "#17becf",
];

fn n(value: f64) -> String {
    let rounded = (value * 100.0).round() / 100.0;
    if rounded == rounded.trunc() {
        format!("{}", rounded as i64)
    } else {
        format!("{rounded}")
    }
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_well_formed_elements() {
        let mut svg = Svg::new(100.0, 50.0);
        svg.polyline(&[[0.0, 0.0], [10.5, 3.333]], "red", 1.0, "4 2");
        svg.text([5.0, 5.0], "f < 1 & g", 10.0, "middle", 0.0);
        let out = svg.finish();
        assert!(out
            .starts_with("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"100\" height=\"50\""));
        assert!(
            out.contains(r#"points="0,0 10.5,3.33""#) && out.contains("stroke-dasharray=\"4 2\"")
        );
        assert!(out.contains("f &lt; 1 &amp; g"));
        assert!(out.trim_end().ends_with("</svg>"));
    }

    #[test]
    fn shades_blend_from_white() {
        assert_eq!(shade([200, 0, 0], 0.0), "rgb(255,255,255)");
        assert_eq!(shade([200, 0, 0], 1.0), "rgb(200,0,0)");
        assert_eq!(shade([200, 0, 0], 2.0), "rgb(200,0,0)");
    }
}
