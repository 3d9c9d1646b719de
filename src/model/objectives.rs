//! Objectives of a simulation (model.md, "Objectives"): shape error against a target, cost of the
//! magnetic material, work on the tip force. Targets live here too.
//!
//! [`ObjectiveSpec`] is an entry of an `objectives` array as written (shared by simulation,
//! problem and sweep documents); [`Objective::from_spec`] validates it into an [`Objective`],
//! which [`Objective::evaluate`] computes on a [`Solution`].

use std::fmt;

use serde::de::{self, Deserializer, MapAccess, Visitor};
use serde::{Deserialize, Serialize};

use crate::model::beam::Beam;
use crate::model::checks::{check_finite, check_positive, fmt_number};
use crate::model::error::InputError;
use crate::model::scene::Scene;
use crate::model::solve::Solution;

/// Default number of comparison points N of the shape error.
pub const DEFAULT_SHAPE_POINTS: usize = 100;
/// Relative tolerance on the length of a `points` target against the beam's length.
pub const POLYLINE_LENGTH_TOLERANCE: f64 = 1e-3;
/// Tolerance on the sum of a `panels` target's fractions.
pub const PANEL_SUM_TOLERANCE: f64 = 1e-9;

/// One entry of an `objectives` array, as written in a document.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectiveSpec {
    pub kind: ObjectiveKind,
    /// Shape only: the target curve.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target: Option<TargetSpec>,
    /// Shape only: number of comparison points N (default 100).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points: Option<usize>,
    /// Cost only: price of the magnetic particles ($/kg, default 8000).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub price_per_kg: Option<f64>,
    /// Cost only: density of the particle phase (kg/m³, default 5280).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub particle_density: Option<f64>,
    /// Cost only: remanence of the pure aligned particle phase (T, default 1.0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub remanence_full: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ObjectiveKind {
    Shape,
    Cost,
    Work,
}

impl ObjectiveKind {
    pub const ALL: [ObjectiveKind; 3] = [Self::Shape, Self::Cost, Self::Work];

    pub const fn name(self) -> &'static str {
        match self {
            Self::Shape => "shape",
            Self::Cost => "cost",
            Self::Work => "work",
        }
    }
}

/// A shape target as written: `"m-shape"`, `"ramp"`, `{"panels": [[fraction, angle_deg], ...]}`
/// or `{"points": [[x, z], ...]}`.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum TargetSpec {
    Named(String),
    Panels { panels: Vec<[f64; 2]> },
    Points { points: Vec<[f64; 2]> },
}

/// A validated objective.
#[derive(Debug, Clone, PartialEq)]
pub enum Objective {
    /// f_shape against `target` with `points` comparison points.
    Shape {
        target: Target,
        points: usize,
    },
    Cost(CostParameters),
    Work,
}

/// The constants of f_cost (model.md, "Objectives").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CostParameters {
    /// $/kg of particles.
    pub price_per_kg: f64,
    /// kg/m³ of the particle phase.
    pub particle_density: f64,
    /// B_r,full (T): the particle volume fraction is B_r / B_r,full.
    pub remanence_full: f64,
}

impl Default for CostParameters {
    /// The paper's barium hexaferrite: 8000 $/kg, 5280 kg/m³; B_r,full = 1 T.
    fn default() -> Self {
        Self { price_per_kg: 8000.0, particle_density: 5280.0, remanence_full: 1.0 }
    }
}

/// Objective values of one simulation; each is present only when asked for.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct ObjectiveValues {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shape: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cost: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub work: Option<f64>,
}

impl ObjectiveValues {
    pub fn get(&self, kind: ObjectiveKind) -> Option<f64> {
        match kind {
            ObjectiveKind::Shape => self.shape,
            ObjectiveKind::Cost => self.cost,
            ObjectiveKind::Work => self.work,
        }
    }

    pub fn set(&mut self, kind: ObjectiveKind, value: f64) {
        match kind {
            ObjectiveKind::Shape => self.shape = Some(value),
            ObjectiveKind::Cost => self.cost = Some(value),
            ObjectiveKind::Work => self.work = Some(value),
        }
    }
}

/// A validated target curve from the clamp, in the plane frame (angles from +x, not from the
/// clamp's tangent).
#[derive(Debug, Clone, PartialEq)]
pub enum Target {
    /// Four panels of L/4 at +60°, −60°, +60°, −60°.
    MShape,
    /// Three panels of L/3 at 0°, +45°, 0°.
    Ramp,
    /// Straight panels; fractions sum to 1.
    Panels(Vec<Panel>),
    /// A polyline from (0, 0) (m), resampled by arc length and scaled to the beam's length.
    Points(Vec<[f64; 2]>),
}

/// A straight panel of a target: a fraction of L at a fixed angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Panel {
    pub fraction: f64,
    /// Angle from +x towards +z (rad).
    pub angle: f64,
}

impl Objective {
    /// Validates `spec` (found at `path`, e.g. `objectives[2]`) for a beam of length
    /// `beam_length`. Fields that belong to another kind are errors, not ignored.
    pub fn from_spec(
        spec: &ObjectiveSpec,
        path: &str,
        beam_length: f64,
    ) -> Result<Self, InputError> {
        let foreign: [(&str, bool, ObjectiveKind); 5] = [
            ("target", spec.target.is_some(), ObjectiveKind::Shape),
            ("points", spec.points.is_some(), ObjectiveKind::Shape),
            ("price_per_kg", spec.price_per_kg.is_some(), ObjectiveKind::Cost),
            ("particle_density", spec.particle_density.is_some(), ObjectiveKind::Cost),
            ("remanence_full", spec.remanence_full.is_some(), ObjectiveKind::Cost),
        ];
        for (field, present, owner) in foreign {
            if present && owner != spec.kind {
                return Err(InputError::new(
                    format!("{path}.{field}"),
                    format!(
                        "belongs to a `{}` objective, not to a `{}` one",
                        owner.name(),
                        spec.kind.name()
                    ),
                ));
            }
        }
        match spec.kind {
            ObjectiveKind::Shape => {
                let target_path = format!("{path}.target");
                let target = match &spec.target {
                    Some(t) => Target::from_spec(t, &target_path, beam_length)?,
                    None => {
                        return Err(InputError::new(
                            target_path,
                            "a shape objective needs a target (\"m-shape\", \"ramp\", \
                             {\"panels\": ...} or {\"points\": ...})",
                        ))
                    }
                };
                let points = spec.points.unwrap_or(DEFAULT_SHAPE_POINTS);
                if points < 1 {
                    return Err(InputError::new(
                        format!("{path}.points"),
                        format!("must be ≥ 1 (got {points})"),
                    ));
                }
                Ok(Self::Shape { target, points })
            }
            ObjectiveKind::Cost => {
                let defaults = CostParameters::default();
                let price_per_kg = spec.price_per_kg.unwrap_or(defaults.price_per_kg);
                check_finite(&format!("{path}.price_per_kg"), price_per_kg)?;
                if price_per_kg < 0.0 {
                    return Err(InputError::new(
                        format!("{path}.price_per_kg"),
                        format!("must be ≥ 0 (got {})", fmt_number(price_per_kg)),
                    ));
                }
                let particle_density = check_positive(
                    &format!("{path}.particle_density"),
                    spec.particle_density.unwrap_or(defaults.particle_density),
                )?;
                let remanence_full = check_positive(
                    &format!("{path}.remanence_full"),
                    spec.remanence_full.unwrap_or(defaults.remanence_full),
                )?;
                Ok(Self::Cost(CostParameters { price_per_kg, particle_density, remanence_full }))
            }
            ObjectiveKind::Work => Ok(Self::Work),
        }
    }

    pub fn kind(&self) -> ObjectiveKind {
        match self {
            Self::Shape { .. } => ObjectiveKind::Shape,
            Self::Cost(_) => ObjectiveKind::Cost,
            Self::Work => ObjectiveKind::Work,
        }
    }

    /// The objective's value on `solution` of `beam` under `scene`.
    pub fn evaluate(&self, beam: &Beam, scene: &Scene, solution: &Solution) -> f64 {
        match self {
            Self::Shape { target, points } => shape_error(solution, target, *points),
            Self::Cost(parameters) => cost(beam, parameters),
            Self::Work => work(solution, scene.tip_force),
        }
    }
}

/// f_shape = Σ_{i=1..N} |r(s_i) − r_target(s_i)|² / L², s_i = i L / N.
pub fn shape_error(solution: &Solution, target: &Target, points: usize) -> f64 {
    let length = solution.length();
    if points == 0 || length <= 0.0 {
        return 0.0;
    }
    let s: Vec<f64> = (1..=points).map(|i| i as f64 * length / points as f64).collect();
    shape_error_at(&solution.positions_at(&s), &s, target, length)
}

/// f_shape from the positions `actual` already computed at the arc lengths `s` (those of
/// [`shape_error`]: s_i = i L / N, i = 1..N).
pub fn shape_error_at(actual: &[[f64; 2]], s: &[f64], target: &Target, length: f64) -> f64 {
    if s.is_empty() || length <= 0.0 {
        return 0.0;
    }
    shape_error_of(actual, &target.points_at(length, s), length)
}

/// f_shape from the positions `actual` and the target's points `wanted` at the same samples.
pub fn shape_error_of(actual: &[[f64; 2]], wanted: &[[f64; 2]], length: f64) -> f64 {
    let sum: f64 =
        actual.iter().zip(wanted).map(|(a, b)| (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sum();
    sum / (length * length)
}

/// f_cost = Σ_magnetised price_per_kg · ρ_particle · (B_r / B_r,full) · w l t.
pub fn cost(beam: &Beam, parameters: &CostParameters) -> f64 {
    let mut total = 0.0;
    for segment in &beam.segments {
        for layer in &segment.layers {
            if let Some(m) = layer.magnetization {
                let volume = beam.width * segment.length * layer.thickness;
                total += parameters.price_per_kg
                    * parameters.particle_density
                    * (m.remanence / parameters.remanence_full)
                    * volume;
            }
        }
    }
    total
}

/// f_work = F · (r_tip,final − r_tip,preloaded): negative when the beam worked against the load.
pub fn work(solution: &Solution, tip_force: [f64; 2]) -> f64 {
    let tip = solution.tip();
    tip_work(tip_force, solution.preload_tip(), [tip.x, tip.z])
}

/// Work of the dead load `force` when the tip moves from `from` to `to`.
pub fn tip_work(force: [f64; 2], from: [f64; 2], to: [f64; 2]) -> f64 {
    force[0] * (to[0] - from[0]) + force[1] * (to[1] - from[1])
}

impl Target {
    /// Names accepted as a string target.
    pub const NAMED: [&'static str; 2] = ["m-shape", "ramp"];

    /// Validates `spec` (at `path`) for a beam of length `beam_length` (a `points` target must
    /// have that length within 1e-3·L).
    pub fn from_spec(spec: &TargetSpec, path: &str, beam_length: f64) -> Result<Self, InputError> {
        match spec {
            TargetSpec::Named(name) => match name.as_str() {
                "m-shape" => Ok(Self::MShape),
                "ramp" => Ok(Self::Ramp),
                other => Err(InputError::new(
                    path,
                    format!(
                        "unknown target `{other}` (known: {}, or {{\"panels\": ...}} or \
                         {{\"points\": ...}})",
                        Self::NAMED.join(", ")
                    ),
                )),
            },
            TargetSpec::Panels { panels } => {
                let list_path = format!("{path}.panels");
                if panels.is_empty() {
                    return Err(InputError::new(list_path, "must list at least one panel"));
                }
                let mut validated = Vec::with_capacity(panels.len());
                for (k, [fraction, angle_deg]) in panels.iter().copied().enumerate() {
                    let fraction = check_positive(&format!("{list_path}[{k}][0]"), fraction)?;
                    let angle_deg = check_finite(&format!("{list_path}[{k}][1]"), angle_deg)?;
                    validated.push(Panel { fraction, angle: angle_deg.to_radians() });
                }
                let sum: f64 = validated.iter().map(|p| p.fraction).sum();
                if (sum - 1.0).abs() > PANEL_SUM_TOLERANCE {
                    return Err(InputError::new(
                        list_path,
                        format!("fractions must sum to 1 (got {sum})"),
                    ));
                }
                Ok(Self::Panels(validated))
            }
            TargetSpec::Points { points } => {
                let list_path = format!("{path}.points");
                if points.len() < 2 {
                    return Err(InputError::new(
                        list_path,
                        format!("needs at least 2 points (got {})", points.len()),
                    ));
                }
                for (k, p) in points.iter().enumerate() {
                    check_finite(&format!("{list_path}[{k}][0]"), p[0])?;
                    check_finite(&format!("{list_path}[{k}][1]"), p[1])?;
                }
                let tolerance = POLYLINE_LENGTH_TOLERANCE * beam_length;
                let start = points[0];
                if start[0].hypot(start[1]) > tolerance {
                    return Err(InputError::new(
                        format!("{list_path}[0]"),
                        format!(
                            "must start at the clamp [0, 0] (got [{}, {}])",
                            fmt_number(start[0]),
                            fmt_number(start[1])
                        ),
                    ));
                }
                let length = polyline_length(points);
                if (length - beam_length).abs() > tolerance {
                    return Err(InputError::new(
                        path,
                        format!(
                            "the polyline is {} m long but the beam is {} m (they must agree \
                             within 1e-3·L)",
                            fmt_number(length),
                            fmt_number(beam_length)
                        ),
                    ));
                }
                Ok(Self::Points(points.clone()))
            }
        }
    }

    /// The panels of a panel target (built-in ones included); `None` for a polyline.
    pub fn panels(&self) -> Option<Vec<Panel>> {
        let deg = |fraction: f64, angle_deg: f64| Panel { fraction, angle: angle_deg.to_radians() };
        match self {
            Self::MShape => {
                Some(vec![deg(0.25, 60.0), deg(0.25, -60.0), deg(0.25, 60.0), deg(0.25, -60.0)])
            }
            Self::Ramp => {
                Some(vec![deg(1.0 / 3.0, 0.0), deg(1.0 / 3.0, 45.0), deg(1.0 / 3.0, 0.0)])
            }
            Self::Panels(panels) => Some(panels.clone()),
            Self::Points(_) => None,
        }
    }

    /// Target positions at arc lengths `s` (clamped to [0, length]) for a beam of `length`.
    pub fn points_at(&self, length: f64, s: &[f64]) -> Vec<[f64; 2]> {
        match self {
            Self::Points(points) => {
                let scale = if length > 0.0 { polyline_length(points) / length } else { 0.0 };
                s.iter().map(|&si| polyline_point(points, si.clamp(0.0, length) * scale)).collect()
            }
            _ => {
                let panels = self.panels().unwrap_or_default();
                // Each panel's direction once, not once per sample.
                let directions: Vec<(f64, [f64; 2])> = panels
                    .iter()
                    .map(|p| (p.fraction * length, [p.angle.cos(), p.angle.sin()]))
                    .collect();
                s.iter().map(|&si| panel_point(&directions, si.clamp(0.0, length))).collect()
            }
        }
    }
}

/// The point at arc length `s` along panels given as (length, unit direction).
fn panel_point(panels: &[(f64, [f64; 2])], s: f64) -> [f64; 2] {
    let mut position = [0.0, 0.0];
    let mut start = 0.0;
    for &(panel_length, direction) in panels {
        let along = (s - start).clamp(0.0, panel_length);
        position[0] += along * direction[0];
        position[1] += along * direction[1];
        start += panel_length;
    }
    position
}

fn polyline_length(points: &[[f64; 2]]) -> f64 {
    points.windows(2).map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1])).sum()
}

/// The point at arc length `s` along the polyline (held at the ends).
fn polyline_point(points: &[[f64; 2]], s: f64) -> [f64; 2] {
    let mut walked = 0.0;
    for w in points.windows(2) {
        let piece = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
        if piece > 0.0 && s <= walked + piece {
            let t = ((s - walked) / piece).clamp(0.0, 1.0);
            return [w[0][0] + t * (w[1][0] - w[0][0]), w[0][1] + t * (w[1][1] - w[0][1])];
        }
        walked += piece;
    }
    points.last().copied().unwrap_or([0.0, 0.0])
}

impl<'de> Deserialize<'de> for TargetSpec {
    // By hand rather than `untagged`, so that errors inside `panels`/`points` keep their path.
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct TargetVisitor;
        impl<'de> Visitor<'de> for TargetVisitor {
            type Value = TargetSpec;

            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str(
                    "a target name (\"m-shape\", \"ramp\"), {\"panels\": [[fraction, angle_deg], \
                     ...]} or {\"points\": [[x, z], ...]}",
                )
            }

            fn visit_str<E: de::Error>(self, v: &str) -> Result<TargetSpec, E> {
                Ok(TargetSpec::Named(v.to_owned()))
            }

            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<TargetSpec, A::Error> {
                let key: Option<String> = map.next_key()?;
                let spec = match key.as_deref() {
                    Some("panels") => TargetSpec::Panels { panels: map.next_value()? },
                    Some("points") => TargetSpec::Points { points: map.next_value()? },
                    Some(other) => {
                        return Err(de::Error::unknown_field(other, &["panels", "points"]))
                    }
                    None => return Err(de::Error::invalid_length(0, &self)),
                };
                if let Some(extra) = map.next_key::<String>()? {
                    return Err(de::Error::custom(format!(
                        "a target has exactly one of `panels` and `points`, found also `{extra}`"
                    )));
                }
                Ok(spec)
            }
        }
        deserializer.deserialize_any(TargetVisitor)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::config::SolverConfig;
    use crate::model::document::Simulation;
    use crate::model::solve::solve;

    const L: f64 = 0.03;

    fn near(a: [f64; 2], b: [f64; 2]) -> bool {
        (a[0] - b[0]).abs() < 1e-15 && (a[1] - b[1]).abs() < 1e-15
    }

    fn example() -> Simulation {
        let doc = serde_json::from_str(include_str!("../../examples/m-shape-design.json"))
            .expect("valid JSON");
        Simulation::from_json(&doc).expect("valid example")
    }

    #[test]
    fn m_shape_folds_at_quarter_points() {
        let h = L / 4.0 * 60f64.to_radians().sin();
        let got = Target::MShape.points_at(L, &[0.0, L / 4.0, L / 2.0, 0.75 * L, L, 2.0 * L]);
        let want = [[0.0, 0.0], [L / 8.0, h], [L / 4.0, 0.0], [3.0 * L / 8.0, h], [L / 2.0, 0.0]];
        for (g, w) in got.iter().zip(want.iter().chain([&[L / 2.0, 0.0]])) {
            assert!(near(*g, *w), "{g:?} vs {w:?}");
        }
    }

    #[test]
    fn ramp_rises_in_its_middle_third() {
        let c = (L / 3.0) * std::f64::consts::FRAC_1_SQRT_2;
        let got = Target::Ramp.points_at(L, &[L / 3.0, 2.0 * L / 3.0, L]);
        assert!(near(got[0], [L / 3.0, 0.0]), "{:?}", got[0]);
        assert!(near(got[1], [L / 3.0 + c, c]), "{:?}", got[1]);
        assert!(near(got[2], [2.0 * L / 3.0 + c, c]), "{:?}", got[2]);
    }

    #[test]
    fn polyline_target_is_resampled_by_arc_length() {
        let spec = TargetSpec::Points { points: vec![[0.0, 0.0], [0.01, 0.0], [0.01, 0.02]] };
        let target = Target::from_spec(&spec, "t", L).expect("length 0.03");
        let got = target.points_at(L, &[0.005, 0.01, 0.015, L]);
        assert!(near(got[0], [0.005, 0.0]), "{:?}", got[0]);
        assert!(near(got[1], [0.01, 0.0]), "{:?}", got[1]);
        assert!(near(got[2], [0.01, 0.005]), "{:?}", got[2]);
        assert!(near(got[3], [0.01, 0.02]), "{:?}", got[3]);
    }

    #[test]
    fn custom_panels_in_degrees() {
        let spec = TargetSpec::Panels { panels: vec![[0.5, 90.0], [0.5, 180.0]] };
        let target = Target::from_spec(&spec, "t", L).expect("valid");
        let tip = target.points_at(L, &[L])[0];
        assert!((tip[0] + L / 2.0).abs() < 1e-15 && (tip[1] - L / 2.0).abs() < 1e-15, "{tip:?}");
    }

    /// The unloaded example: the straight beam whatever the solver.
    fn straight(sim: &Simulation) -> Solution {
        let mut scene = sim.scene.clone();
        scene.magnetic_field.strength = 0.0;
        scene.electric_field = 0.0;
        scene.tip_force = [0.0, 0.0];
        solve(&sim.beam, &scene, &SolverConfig::default()).expect("the unloaded beam solves")
    }

    #[test]
    fn shape_error_of_the_straight_beam_against_the_m_shape() {
        let sim = example();
        let solution = straight(&sim);
        // By hand: every m-shape panel has cos 60° = 1/2, so x_t(s) = s/2; z_t is a triangle
        // wave of slope ±sin 60° peaking at L/4 and 3L/4. The straight beam is r = (s, 0).
        let n = 100;
        let mut expected = 0.0;
        for i in 1..=n {
            let s = i as f64 * L / n as f64;
            let quarter = L / 4.0;
            let phase = s % (2.0 * quarter);
            let distance_up = if phase <= quarter { phase } else { 2.0 * quarter - phase };
            let z = distance_up * 3f64.sqrt() / 2.0;
            expected += ((s - s / 2.0).powi(2) + z * z) / (L * L);
        }
        let got = shape_error(&solution, &Target::MShape, n);
        assert!((got - expected).abs() < 1e-12 * expected, "{got} vs {expected}");
        // A straight target matches the straight beam.
        let flat = Target::Panels(vec![Panel { fraction: 1.0, angle: 0.0 }]);
        assert!(shape_error(&solution, &flat, n) < 1e-30);
    }

    #[test]
    fn cost_of_the_case_study_patches() {
        let beam = example().beam;
        // Four patches of 0.3 T, 10 mm × 3.75 mm × 520 µm at 8000 $/kg and 5280 kg/m³.
        let one = 8000.0 * 5280.0 * 0.3 * (0.01 * 0.00375 * 520e-6);
        let got = cost(&beam, &CostParameters::default());
        assert!((got - 4.0 * one).abs() < 1e-12, "{got}");
        let half_full = CostParameters { remanence_full: 0.5, ..CostParameters::default() };
        assert!((cost(&beam, &half_full) - 8.0 * one).abs() < 1e-12);
    }

    #[test]
    fn work_of_a_perfect_fold_is_the_papers_value() {
        // A fold retracting the 30 mm tip by L/2 against 10 mN along +x: −1.5e-4 J (model.md).
        let w = tip_work([0.01, 0.0], [L, 0.0], [L / 2.0, 0.002]);
        assert!((w + 1.5e-4).abs() < 1e-18, "{w}");
        assert!((tip_work([0.0, -0.01], [0.01, -0.02], [0.02, 0.0]) + 2e-4).abs() < 1e-18);
        // The unloaded beam never moves: no work.
        let sim = example();
        assert_eq!(work(&straight(&sim), [0.01, 0.0]), 0.0);
    }

    #[test]
    fn objectives_evaluate_by_kind() {
        let sim = example();
        let solution = straight(&sim);
        let kinds: Vec<ObjectiveKind> = sim.objectives.iter().map(Objective::kind).collect();
        assert_eq!(kinds, [ObjectiveKind::Shape, ObjectiveKind::Cost, ObjectiveKind::Work]);
        let mut values = ObjectiveValues::default();
        for o in &sim.objectives {
            values.set(o.kind(), o.evaluate(&sim.beam, &sim.scene, &solution));
        }
        // By hand: four MAE patches of 0.3 T (particle fraction 0.3 of B_r,full = 1 T), 10 mm ×
        // 3.75 mm × 520 µm, at 8000 $/kg and 5280 kg/m³.
        let by_hand = 4.0 * 8000.0 * 5280.0 * 0.3 * 0.01 * 0.00375 * 5.2e-4;
        let got = values.get(ObjectiveKind::Cost).expect("cost");
        assert!((got - by_hand).abs() < 1e-12 * by_hand, "{got} vs {by_hand}");
        // The straight beam against the m-shape: x_t = s/2, z_t a triangle wave of slope sin 60°.
        let mut by_hand = 0.0;
        for i in 1..=100 {
            let s = i as f64 * L / 100.0;
            let phase = s % (L / 2.0);
            let z = (if phase <= L / 4.0 { phase } else { L / 2.0 - phase }) * 3f64.sqrt() / 2.0;
            by_hand += ((s / 2.0).powi(2) + z * z) / (L * L);
        }
        let got = values.shape.expect("shape");
        assert!((got - by_hand).abs() < 1e-12 * by_hand, "{got} vs {by_hand}");
        // No load moves the straight beam: the tip force does no work.
        assert_eq!(values.work, Some(0.0));
        let json = serde_json::to_value(ObjectiveValues { cost: Some(1.0), ..Default::default() })
            .expect("serialises");
        assert_eq!(json, serde_json::json!({"cost": 1.0}));
    }

    #[test]
    fn objective_specs_parse_from_problem_documents() {
        let specs: Vec<ObjectiveSpec> = serde_json::from_value(serde_json::json!([
            {"kind": "shape", "target": {"panels": [[0.5, 30], [0.5, -30]]}, "points": 50},
            {"kind": "cost", "price_per_kg": 100},
            {"kind": "work"}
        ]))
        .expect("parses");
        assert_eq!(specs[0].points, Some(50));
        let Objective::Shape { target, points } =
            Objective::from_spec(&specs[0], "objectives[0]", L).expect("valid")
        else {
            panic!("a shape objective");
        };
        assert_eq!(points, 50);
        assert!((target.panels().expect("panels")[1].angle + 30f64.to_radians()).abs() < 1e-15);
        let Objective::Cost(c) = Objective::from_spec(&specs[1], "objectives[1]", L).expect("ok")
        else {
            panic!("a cost objective");
        };
        assert_eq!((c.price_per_kg, c.particle_density, c.remanence_full), (100.0, 5280.0, 1.0));
    }
}
