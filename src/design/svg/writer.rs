//! A minimal SVG writer: the handful of elements the plots need, with text escaped and numbers
//! printed short, and the text measures layouts size themselves by ([`text_width`], [`wrap`],
//! [`flow`]). Coordinates are screen pixels, y down.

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

/// The estimated advance width of `text` at font size `size`, in pixels. The figures name no font
/// beyond `sans-serif`; the widths are DejaVu Sans's (the Linux default and the widest of the
/// common ones), so text measured here fits where Helvetica or Arial is drawn instead.
pub fn text_width(text: &str, size: f64) -> f64 {
    text.chars().map(char_em).sum::<f64>() * size
}

/// How far glyphs reach above and below the baseline, as fractions of the font size (DejaVu
/// Sans: capitals and digits 0.73 up, descenders 0.24 down).
pub const ASCENT: f64 = 0.76;
pub const DESCENT: f64 = 0.24;

/// `text` broken at spaces into lines no wider than `max_width` at `size` (a word wider than that
/// stands on a line of its own).
pub fn wrap(text: &str, size: f64, max_width: f64) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    for word in text.split(' ').filter(|w| !w.is_empty()) {
        match lines.last_mut() {
            Some(line) if text_width(&format!("{line} {word}"), size) <= max_width => {
                line.push(' ');
                line.push_str(word);
            }
            _ => lines.push(word.to_string()),
        }
    }
    lines
}

/// Left-to-right placement of items `widths` wide from `left`, starting a new line whenever the
/// next one would pass `right`: each item's `[x, line]`, lines counted from 0.
pub fn flow(widths: &[f64], left: f64, right: f64, gap: f64) -> Vec<(f64, usize)> {
    let mut placed = Vec::with_capacity(widths.len());
    let (mut x, mut line) = (left, 0);
    for &width in widths {
        if x > left && x + width > right {
            (x, line) = (left, line + 1);
        }
        placed.push((x, line));
        x += width + gap;
    }
    placed
}

/// Advance widths of DejaVu Sans in em; anything outside ASCII gets the width of its arrows and
/// relations (≥, →), wider than its letters.
// 0.318 (a space, 651/2048 em) is a font metric that happens to be close to 1/π.
#[allow(clippy::approx_constant)]
fn char_em(c: char) -> f64 {
    match c {
        ' ' | ',' | '.' | '·' => 0.318,
        '\'' => 0.275,
        'i' | 'j' | 'l' => 0.278,
        'I' | 'J' => 0.295,
        '/' | ':' | ';' | '|' => 0.337,
        'f' => 0.352,
        '-' => 0.361,
        '(' | ')' | '[' | ']' => 0.390,
        't' => 0.392,
        '!' => 0.401,
        'r' => 0.411,
        '"' => 0.460,
        '*' | '_' => 0.500,
        's' => 0.521,
        'z' => 0.525,
        '?' => 0.531,
        'c' => 0.550,
        'L' => 0.557,
        'F' => 0.575,
        'k' => 0.579,
        'v' | 'x' | 'y' => 0.592,
        'P' => 0.603,
        'T' | 'Y' => 0.611,
        'o' => 0.612,
        'a' => 0.613,
        'e' => 0.615,
        'E' => 0.632,
        'h' | 'n' | 'u' => 0.634,
        'b' | 'd' | 'g' | 'p' | 'q' | 'S' | '$' | '{' | '}' | 'µ' => 0.636,
        '0'..='9' => 0.636,
        'K' => 0.656,
        'A' | 'V' | 'X' | 'Z' | 'B' => 0.686,
        'R' => 0.695,
        'C' => 0.698,
        'U' => 0.732,
        'H' | 'N' => 0.752,
        'D' | 'G' => 0.775,
        '&' => 0.780,
        'O' | 'Q' => 0.787,
        'w' => 0.818,
        '#' | '+' | '<' | '=' | '>' | '~' => 0.838,
        'M' => 0.863,
        '%' => 0.950,
        'm' => 0.974,
        'W' => 0.989,
        '@' => 1.0,
        _ if c.is_ascii() => 0.636,
        _ => 0.838,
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
    fn text_widths_grow_with_size_and_letters() {
        assert_eq!(text_width("", 12.0), 0.0);
        assert!((text_width("ab", 20.0) - 2.0 * text_width("ab", 10.0)).abs() < 1e-12);
        assert!(text_width("mmmm", 10.0) > 3.0 * text_width("iiii", 10.0));
        // "passive layer" in DejaVu Sans at 11 px: 72.6 px (its hmtx table, read with fontTools).
        assert!((text_width("passive layer", 11.0) - 72.6).abs() < 0.1);
    }

    #[test]
    fn wrapping_keeps_lines_within_the_width() {
        let text =
            "target. Layer thicknesses are exaggerated (not to scale); lengths are to scale.";
        let lines = wrap(text, 11.0, 200.0);
        assert!(lines.len() >= 3, "{lines:?}");
        assert!(lines.iter().all(|l| text_width(l, 11.0) <= 200.0), "{lines:?}");
        assert_eq!(lines.join(" "), text);
        assert_eq!(wrap("unbreakable", 11.0, 5.0), vec!["unbreakable".to_string()]);
    }

    #[test]
    fn flow_starts_a_line_when_the_next_item_would_overflow() {
        let placed = flow(&[40.0, 40.0, 40.0, 200.0], 10.0, 110.0, 5.0);
        assert_eq!(placed, vec![(10.0, 0), (55.0, 0), (10.0, 1), (10.0, 2)]);
    }

    #[test]
    fn shades_blend_from_white() {
        assert_eq!(shade([200, 0, 0], 0.0), "rgb(255,255,255)");
        assert_eq!(shade([200, 0, 0], 1.0), "rgb(200,0,0)");
        assert_eq!(shade([200, 0, 0], 2.0), "rgb(200,0,0)");
    }
}
