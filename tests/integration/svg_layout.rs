//! Every SVG figure the CLI and the service draw keeps its text on the canvas: the one design of
//! `GET /v1/jobs/{id}/designs/{k}/shape.svg`, the three-panel `shapes.svg` of `beamopt optimize
//! --svg`, the fronts of both (`front.svg`), a sweep's scatter and shapes, and the accuracy
//! study's figure. Text width is estimated from the font size (DejaVu Sans's advance widths, the
//! widest of the common sans-serif fonts), so a label that passes here shows whole in a browser.
//!
//! `BEAMOPT_SVG_DIR=dir` also writes the figures there, to look at them.

use beamopt::design::figures::{self, ShapeEntry};
use beamopt::design::svg::accuracy;
use beamopt::design::svg::writer::{text_width, ASCENT, DESCENT};
use beamopt::design::sweep::Sweep;
use beamopt::design::DesignProblem;
use beamopt::model::accuracy::{self as study, Plan, Subject};
use beamopt::optim::problem::{Problem, Variable};
use serde_json::{json, Value};

fn example(name: &str) -> Value {
    let path = format!("{}/examples/{name}", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap()
}

/// The M-shape problem on the fast preset.
fn m_shape() -> DesignProblem {
    let mut document = example("m-shape.json");
    document["base"]["solver"] = json!({"preset": "fast"});
    DesignProblem::from_json(&document).unwrap()
}

/// A point of `problem` with every bounded real at fraction `t` of its range and equal lengths.
fn point(problem: &DesignProblem, t: f64) -> Vec<f64> {
    problem
        .variables()
        .iter()
        .flat_map(|v| match v {
            Variable::Real { min, max, .. } => vec![min + t * (max - min)],
            Variable::Simplex { size, total, .. } => vec![total / *size as f64; *size],
        })
        .collect()
}

/// Designs of `problem` at the fractions `ts`, titled, with their objectives, documents, shapes.
fn designs(problem: &DesignProblem, ts: &[f64], titles: &[&str]) -> Vec<ShapeEntry> {
    ts.iter()
        .zip(titles)
        .map(|(&t, title)| {
            let x = point(problem, t);
            let report = problem.report(&x).unwrap();
            let values = problem.evaluate(&x).unwrap().objectives;
            (title.to_string(), values, problem.document(&x).unwrap(), report.shape)
        })
        .collect()
}

/// The parameter study cut to two values on each axis, on the fast preset.
fn small_sweep() -> Sweep {
    let mut document = example("parameter-study.json");
    for axis in document["axes"].as_array_mut().unwrap() {
        axis["values"].as_array_mut().unwrap().truncate(2);
        if let Some(labels) = axis["labels"].as_array_mut() {
            labels.truncate(2);
        }
    }
    document["base"]["solver"] = json!({"preset": "fast"});
    Sweep::from_json(&document).unwrap()
}

/// A text element as drawn: where its anchor is, how it is anchored and turned, its size.
#[derive(Debug)]
struct Text {
    content: String,
    x: f64,
    y: f64,
    size: f64,
    anchor: String,
    rotate: f64,
}

impl Text {
    /// The box the glyphs cover, `[left, top, right, bottom]`, turned about the anchor point.
    fn bounds(&self) -> [f64; 4] {
        let width = text_width(&self.content, self.size);
        let start = match self.anchor.as_str() {
            "middle" => -width / 2.0,
            "end" => -width,
            _ => 0.0,
        };
        let corners = [
            [start, -ASCENT * self.size],
            [start + width, -ASCENT * self.size],
            [start, DESCENT * self.size],
            [start + width, DESCENT * self.size],
        ];
        let (sin, cos) = self.rotate.to_radians().sin_cos();
        let turned = corners.map(|[u, v]| [self.x + u * cos - v * sin, self.y + u * sin + v * cos]);
        let fold = |k: usize, pick: fn(f64, f64) -> f64, from: f64| {
            turned.iter().map(|p| p[k]).fold(from, pick)
        };
        [
            fold(0, f64::min, f64::INFINITY),
            fold(1, f64::min, f64::INFINITY),
            fold(0, f64::max, f64::NEG_INFINITY),
            fold(1, f64::max, f64::NEG_INFINITY),
        ]
    }
}

fn attribute(tag: &str, name: &str) -> Option<String> {
    let start = tag.find(&format!(" {name}=\""))? + name.len() + 3;
    Some(tag[start..].split('"').next()?.to_string())
}

fn number(tag: &str, name: &str) -> f64 {
    attribute(tag, name).unwrap_or_else(|| panic!("no {name} in {tag}")).parse().unwrap()
}

/// The `viewBox` size and every `<text>` of an SVG document as the figures write it.
fn parse(svg: &str) -> ([f64; 2], Vec<Text>) {
    let root = &svg[..svg.find('>').unwrap()];
    let view: Vec<f64> = attribute(root, "viewBox")
        .expect("a viewBox")
        .split(' ')
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(&view[..2], &[0.0, 0.0]);
    let texts = svg
        .split("<text")
        .skip(1)
        .map(|element| {
            let (tag, rest) = element.split_once('>').unwrap();
            let content = rest.split("</text>").next().unwrap();
            let rotate = attribute(tag, "transform").map_or(0.0, |t| {
                t.trim_start_matches("rotate(").split(' ').next().unwrap().parse().unwrap()
            });
            Text {
                content: content.replace("&lt;", "<").replace("&gt;", ">").replace("&amp;", "&"),
                x: number(tag, "x"),
                y: number(tag, "y"),
                size: number(tag, "font-size"),
                anchor: attribute(tag, "text-anchor").unwrap_or_else(|| "start".into()),
                rotate,
            }
        })
        .collect();
    ([view[2], view[3]], texts)
}

/// Asserts that every text of `svg` lies inside its viewBox and that no two texts overlap.
fn assert_text_fits(name: &str, svg: &str) {
    if let Ok(dir) = std::env::var("BEAMOPT_SVG_DIR") {
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(format!("{dir}/{name}.svg"), svg).unwrap();
    }
    let ([width, height], texts) = parse(svg);
    assert!(!texts.is_empty(), "{name}: no text at all");
    let boxes: Vec<[f64; 4]> = texts.iter().map(Text::bounds).collect();
    for (text, b) in texts.iter().zip(&boxes) {
        assert!(
            b[0] >= 0.0 && b[1] >= 0.0 && b[2] <= width && b[3] <= height,
            "{name}: {:?} covers {b:?}, outside the {width}×{height} canvas",
            text.content
        );
    }
    for (i, (a, box_a)) in texts.iter().zip(&boxes).enumerate() {
        for (b, box_b) in texts.iter().zip(&boxes).skip(i + 1) {
            let overlap = (box_a[2].min(box_b[2]) - box_a[0].max(box_b[0]))
                .min(box_a[3].min(box_b[3]) - box_a[1].max(box_b[1]));
            assert!(
                overlap <= 0.5,
                "{name}: {:?} {box_a:?} and {:?} {box_b:?} overlap",
                a.content,
                b.content
            );
        }
    }
}

#[test]
fn the_one_design_picture_has_one_title_and_its_whole_legend() {
    let problem = m_shape();
    // The service's title for a design, as GET /v1/jobs/{id}/designs/{k}/shape.svg gives it.
    let title = "Design 0 of generation 200";
    let entries = designs(&problem, &[0.5], &[title]);
    let svg = figures::design_shapes(problem.objective_kinds(), &entries, title);
    assert_eq!(svg.matches(&format!(">{title}</text>")).count(), 1, "{svg}");
    assert!(svg.contains("remanence ≥ 0.6 T</text>"), "{svg}");
    assert_text_fits("one-design", &svg);
}

#[test]
fn the_three_design_picture_fits() {
    let problem = m_shape();
    let titles = ["best shape", "best cost", "best work"];
    let entries = designs(&problem, &[0.9, 0.0, 0.4], &titles);
    let svg = figures::design_shapes(problem.objective_kinds(), &entries, "Designs of the front");
    for title in titles {
        assert_eq!(svg.matches(&format!(">{title}</text>")).count(), 1, "{svg}");
    }
    assert_text_fits("three-designs", &svg);
    // Four designs wrap to a second row.
    let entries = designs(&problem, &[0.9, 0.0, 0.4, 0.7], &["a", "b", "c", "d"]);
    let svg = figures::design_shapes(problem.objective_kinds(), &entries, "Designs of the front");
    assert_text_fits("four-designs", &svg);
}

#[test]
fn fronts_fit_with_one_two_and_three_objectives() {
    let problem = m_shape();
    let kinds: Vec<String> = problem.objective_kinds().to_vec();
    let points: Vec<(Vec<f64>, String)> =
        designs(&problem, &[0.0, 0.3, 0.6, 1.0], &["", "", "", ""])
            .into_iter()
            .map(|(_, values, _, _)| {
                let tip = figures::caption(&kinds, &values);
                (values, tip)
            })
            .collect();
    // The service's and the CLI's titles.
    let svg =
        figures::front_projections(&kinds, &points, "Pareto front of generation 200: 4 designs");
    assert_eq!(svg.matches(r#"text-anchor="middle" transform="rotate(-90"#).count(), 3);
    assert_text_fits("front-three-objectives", &svg);
    let two: Vec<(Vec<f64>, String)> =
        points.iter().map(|(v, tip)| (v[..2].to_vec(), tip.clone())).collect();
    let svg = figures::front_projections(
        &kinds[..2],
        &two,
        "Pareto front: 4 designs after 200 generations",
    );
    assert_text_fits("front-two-objectives", &svg);
    let one: Vec<(Vec<f64>, String)> =
        points.iter().map(|(v, tip)| (vec![v[2]], tip.clone())).collect();
    let svg =
        figures::front_projections(&kinds[2..], &one, "Pareto front of generation 3: 4 designs");
    assert_text_fits("front-one-objective", &svg);
}

#[test]
fn sweep_figures_fit() {
    let sweep = small_sweep();
    let result = sweep.run();
    assert_eq!(result.designs.len(), 8, "two values on each of three axes");
    for axis in &result.axes {
        let svg = figures::sweep_front(&result, Some(&axis.name)).unwrap();
        assert!(svg.contains(">non-dominated</text>"));
        assert_text_fits(&format!("sweep-front-{}", axis.name), &svg);
    }
    let svg = figures::sweep_shapes(&sweep, &result, 3).unwrap();
    assert_text_fits("sweep-shapes", &svg);
}

#[test]
fn the_accuracy_figure_fits_with_one_and_two_scenes() {
    let plan = Plan::quick();
    let studies: Vec<_> = [Subject::case_study(), Subject::elastica()]
        .iter()
        .map(|subject| study::run(subject, &plan).unwrap())
        .collect();
    let svg = accuracy::render(&studies);
    assert!(svg.contains(">Pareto-optimal</text>"));
    assert_text_fits("accuracy-two-scenes", &svg);
    assert_text_fits("accuracy-one-scene", &accuracy::render(&studies[..1]));
}

#[test]
fn the_checker_sees_text_that_leaves_the_canvas() {
    let svg = r#"<svg xmlns="http://www.w3.org/2000/svg" width="100" height="50" viewBox="0 0 100 50">
<text x="60" y="20" font-size="11" text-anchor="start">magnetised</text>
</svg>"#;
    let ([width, _], texts) = parse(svg);
    assert!(texts[0].bounds()[2] > width, "{:?}", texts[0].bounds());
    let turned = r#"<svg viewBox="0 0 100 200"><text x="16" y="100" font-size="13" text-anchor="middle" transform="rotate(-90 16 100)">f_shape (log)</text></svg>"#;
    let (_, texts) = parse(turned);
    let b = texts[0].bounds();
    // Turned a quarter: as tall as the text is wide, as wide as it is high.
    assert!((b[3] - b[1] - text_width("f_shape (log)", 13.0)).abs() < 1e-9, "{b:?}");
    assert!((b[2] - b[0] - 13.0).abs() < 1e-9 && b[0] < 16.0 && b[2] > 16.0, "{b:?}");
}
