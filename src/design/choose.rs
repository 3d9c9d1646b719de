//! Choosing a design from a front: the user's priorities (weights, bounds on objectives, or none
//! at all) turn a front into a ranked short list, each design with the numbers that explain its
//! place. Shared by `beamopt choose` and `GET /v1/jobs/{id}/front?rank=…`.
//!
//! Objectives are first normalised by the front's ideal and nadir points (`0` = the best value on
//! the front, `1` = the worst), so that a ranking does not depend on the units of an objective.
//! Then, as pymoo's multi-criteria decision making does:
//! - `asf`: compromise programming, the augmented achievement scalarising function
//!   `max_j w_j f̂_j + ρ Σ_j w_j f̂_j` (lower is better; the small augmentation `ρ` keeps a
//!   dominated design from tying with the design that dominates it);
//! - `pseudo-weights`: each design's pseudo-weights, `(1 − f̂_j) / Σ_m (1 − f̂_m)` — how much of its
//!   distance from the worst value each objective accounts for — ranked by their distance to the
//!   user's weights;
//! - `knee`: high trade-off designs, for a user without weights: a design's trade-off is, over its
//!   nearest neighbours on the front, the smallest ratio of what moving to the neighbour
//!   sacrifices to what it gains (`Σ max(0, f̂_n − f̂_d) / Σ max(0, f̂_d − f̂_n)`); a large one means
//!   every way away from the design costs much more than it brings.

use std::cmp::Ordering;

use rayon::prelude::*;
use serde::Serialize;
use serde_json::{json, Value};

/// How designs are ranked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    Asf,
    PseudoWeights,
    Knee,
}

/// Which side of a bound a design must be on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// The objective must be at most the value (`max=cost:1.0`).
    Max,
    /// The objective must be at least the value (`min=shape:0.01`).
    Min,
}

/// A bound on one objective.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Bound {
    pub side: Side,
    pub objective: String,
    pub value: f64,
    /// The objective's position in the front's objectives.
    #[serde(skip)]
    pub index: usize,
}

/// What the user asked for, checked against the front's objectives.
#[derive(Debug, Clone, PartialEq)]
pub struct Priorities {
    pub method: Method,
    /// One weight per objective of the front, in its order, summing to 1 (`asf` and
    /// `pseudo-weights`; equal weights when none are given).
    pub weights: Option<Vec<f64>>,
    pub bounds: Vec<Bound>,
    /// Keep only the best `top` designs.
    pub top: Option<usize>,
}

/// A priority that cannot be used, naming its parameter (`weights`, `max`, `min`, `rank`, `top`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{parameter}: {message}")]
pub struct ChoiceError {
    pub parameter: &'static str,
    pub message: String,
}

/// The textual form of the priorities, as the command line and the query string write them.
#[derive(Debug, Clone, Default)]
pub struct PriorityText<'a> {
    /// `asf`, `pseudo-weights` or `knee`.
    pub rank: &'a str,
    /// `shape:0.6,cost:0.2,work:0.2`
    pub weights: Option<&'a str>,
    /// `cost:1.0,shape:0.05`: objectives at most these values.
    pub max: Option<&'a str>,
    /// Objectives at least these values.
    pub min: Option<&'a str>,
    pub top: Option<usize>,
}

/// A ranked front.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Ranking {
    pub method: Method,
    /// The weights used, per objective, summing to 1 (`asf`, `pseudo-weights`).
    pub weights: Option<Vec<f64>>,
    /// Best and worst value of each objective on the whole front (before the bounds).
    pub ideal: Vec<f64>,
    pub nadir: Vec<f64>,
    pub bounds: Vec<Bound>,
    /// Designs of the front.
    pub considered: usize,
    /// Designs within every bound (before `top`).
    pub within_bounds: usize,
    /// Set when the bounds leave no design: the one that removed the last of them.
    pub emptied_by: Option<EmptiedBy>,
    /// Best first.
    pub designs: Vec<RankedDesign>,
}

/// The bound that left no design, and how far the designs before it were from it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EmptiedBy {
    pub bound: Bound,
    /// Designs within the bounds applied before this one.
    pub remaining_before: usize,
    /// The value of the bounded objective closest to the bound among those designs.
    pub closest: f64,
    pub message: String,
}

/// One design of the short list.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RankedDesign {
    /// Its index in the front that was ranked.
    pub index: usize,
    /// 1 for the best.
    pub rank: usize,
    /// The method's measure: the ASF value (`asf`, lower is better), the distance of the
    /// pseudo-weights to the weights (`pseudo-weights`, lower is better), or the trade-off
    /// (`knee`, higher is better; infinite when no neighbour is better in any objective).
    pub score: f64,
    /// Objectives normalised by the front's ideal and nadir: 0 best, 1 worst on the front.
    pub normalized: Vec<f64>,
    pub pseudo_weights: Vec<f64>,
    /// Trade-off against its nearest neighbours on the front (see the module); `None` when no
    /// neighbour is better in any objective (a front of one design, or duplicates).
    pub tradeoff: Option<f64>,
}

/// The augmentation of the achievement scalarising function: small enough not to change which
/// design the max term prefers, large enough to order designs the max term ties.
pub const ASF_AUGMENTATION: f64 = 1e-4;

impl Method {
    pub const NAMES: [&'static str; 3] = ["asf", "pseudo-weights", "knee"];

    pub fn parse(text: &str) -> Result<Self, ChoiceError> {
        match text {
            "asf" => Ok(Self::Asf),
            "pseudo-weights" => Ok(Self::PseudoWeights),
            "knee" => Ok(Self::Knee),
            other => Err(ChoiceError::new(
                "rank",
                format!("`{other}` is not a ranking (known: {})", Self::NAMES.join(", ")),
            )),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Asf => "asf",
            Self::PseudoWeights => "pseudo-weights",
            Self::Knee => "knee",
        }
    }
}

impl Side {
    fn parameter(self) -> &'static str {
        match self {
            Self::Max => "max",
            Self::Min => "min",
        }
    }

    fn admits(self, limit: f64, value: f64) -> bool {
        match self {
            Self::Max => value <= limit,
            Self::Min => value >= limit,
        }
    }
}

impl std::fmt::Display for Bound {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let relation = match self.side {
            Side::Max => "≤",
            Side::Min => "≥",
        };
        write!(f, "{} {relation} {}", self.objective, self.value)
    }
}

impl ChoiceError {
    fn new(parameter: &'static str, message: impl Into<String>) -> Self {
        Self { parameter, message: message.into() }
    }
}

impl Priorities {
    /// Parses and checks `text` against the front's objective kinds.
    pub fn parse(text: &PriorityText, kinds: &[String]) -> Result<Self, ChoiceError> {
        let method = Method::parse(text.rank)?;
        let weights = match (method, text.weights) {
            (Method::Knee, Some(_)) => {
                return Err(ChoiceError::new(
                    "weights",
                    "a knee ranking takes no weights (use rank=asf or rank=pseudo-weights)",
                ))
            }
            (Method::Knee, None) => None,
            (_, Some(weights)) => Some(parse_weights(weights, kinds)?),
            (_, None) => Some(vec![1.0 / kinds.len().max(1) as f64; kinds.len()]),
        };
        let mut bounds = Vec::new();
        for (side, list) in [(Side::Max, text.max), (Side::Min, text.min)] {
            let Some(list) = list else { continue };
            for (objective, value) in parse_pairs(side.parameter(), list, kinds)? {
                bounds.push(Bound {
                    side,
                    objective: kinds[objective].clone(),
                    value,
                    index: objective,
                });
            }
        }
        if text.top == Some(0) {
            return Err(ChoiceError::new("top", "must be at least 1"));
        }
        Ok(Self { method, weights, bounds, top: text.top })
    }
}

/// `kind:weight,…`: non-negative, at least one positive; objectives not named weigh 0.
fn parse_weights(text: &str, kinds: &[String]) -> Result<Vec<f64>, ChoiceError> {
    let mut weights = vec![0.0; kinds.len()];
    for (objective, weight) in parse_pairs("weights", text, kinds)? {
        if weight < 0.0 {
            let kind = &kinds[objective];
            return Err(ChoiceError::new(
                "weights",
                format!("{kind}: a weight must not be negative (got {weight})"),
            ));
        }
        weights[objective] = weight;
    }
    let total: f64 = weights.iter().sum();
    if !(total > 0.0 && total.is_finite()) {
        return Err(ChoiceError::new("weights", "at least one weight must be positive"));
    }
    Ok(weights.iter().map(|w| w / total).collect())
}

/// `kind:number,…` with every kind an objective of the front, each named once.
fn parse_pairs(
    parameter: &'static str,
    text: &str,
    kinds: &[String],
) -> Result<Vec<(usize, f64)>, ChoiceError> {
    let mut pairs: Vec<(usize, f64)> = Vec::new();
    for item in text.split(',') {
        let item = item.trim();
        let Some((kind, number)) = item.split_once(':') else {
            return Err(ChoiceError::new(
                parameter,
                format!("`{item}` is not `objective:number` (as in `cost:0.5`)"),
            ));
        };
        let kind = kind.trim();
        let Some(objective) = kinds.iter().position(|k| k == kind) else {
            return Err(ChoiceError::new(
                parameter,
                format!("`{kind}` is not an objective of this front ({})", kinds.join(", ")),
            ));
        };
        let value: f64 =
            number.trim().parse().ok().filter(|v: &f64| v.is_finite()).ok_or_else(|| {
                ChoiceError::new(parameter, format!("{kind}: `{}` is not a number", number.trim()))
            })?;
        if pairs.iter().any(|&(o, _)| o == objective) {
            return Err(ChoiceError::new(parameter, format!("{kind} is named twice")));
        }
        pairs.push((objective, value));
    }
    Ok(pairs)
}

/// The front's ideal (best) and nadir (worst) value of each objective.
#[derive(Debug, Clone, PartialEq)]
pub struct Normalization {
    pub ideal: Vec<f64>,
    pub nadir: Vec<f64>,
}

impl Normalization {
    pub fn of(front: &[Vec<f64>]) -> Self {
        let m = front.first().map_or(0, Vec::len);
        let mut ideal = vec![f64::INFINITY; m];
        let mut nadir = vec![f64::NEG_INFINITY; m];
        for design in front {
            for (j, &value) in design.iter().enumerate() {
                ideal[j] = ideal[j].min(value);
                nadir[j] = nadir[j].max(value);
            }
        }
        Self { ideal, nadir }
    }

    /// 0 at the ideal, 1 at the nadir; 0 for an objective with one value on the whole front.
    pub fn apply(&self, objectives: &[f64]) -> Vec<f64> {
        objectives
            .iter()
            .zip(self.ideal.iter().zip(&self.nadir))
            .map(
                |(&f, (&best, &worst))| {
                    if worst > best {
                        (f - best) / (worst - best)
                    } else {
                        0.0
                    }
                },
            )
            .collect()
    }
}

/// The augmented achievement scalarising function of normalised objectives.
pub fn asf(normalized: &[f64], weights: &[f64]) -> f64 {
    let terms = normalized.iter().zip(weights).map(|(f, w)| w * f);
    let (max, sum) = terms.fold((f64::NEG_INFINITY, 0.0), |(max, sum), t| (max.max(t), sum + t));
    max + ASF_AUGMENTATION * sum
}

/// Pseudo-weights of normalised objectives; equal shares for a design at the nadir everywhere.
pub fn pseudo_weights(normalized: &[f64], normalization: &Normalization) -> Vec<f64> {
    let shares: Vec<f64> = normalized
        .iter()
        .zip(normalization.ideal.iter().zip(&normalization.nadir))
        .map(|(f, (best, worst))| if worst > best { 1.0 - f } else { 0.0 })
        .collect();
    let total: f64 = shares.iter().sum();
    if total > 0.0 {
        shares.iter().map(|s| s / total).collect()
    } else {
        vec![1.0 / shares.len().max(1) as f64; shares.len()]
    }
}

/// How many nearest neighbours a design's trade-off is measured against: two per objective.
pub fn neighbour_count(objectives: usize) -> usize {
    2 * objectives
}

/// The trade-off of design `d` of a normalised front (see the module).
pub fn tradeoff(normalized: &[Vec<f64>], d: usize) -> Option<f64> {
    let here = &normalized[d];
    let distance = |other: &[f64]| -> f64 {
        here.iter().zip(other).map(|(a, b)| (a - b) * (a - b)).sum::<f64>()
    };
    let mut others: Vec<(f64, usize)> =
        (0..normalized.len()).filter(|&n| n != d).map(|n| (distance(&normalized[n]), n)).collect();
    let count = neighbour_count(here.len()).min(others.len());
    if count == 0 {
        return None;
    }
    others.select_nth_unstable_by(count - 1, |a, b| a.0.total_cmp(&b.0));
    // Designs as near as the last neighbour count too, so that rounding cannot choose among them.
    let reach = others[count - 1].0 * (1.0 + 1e-9);
    others
        .iter()
        .filter(|&&(squared, _)| squared <= reach)
        .filter_map(|&(_, n)| {
            let (mut sacrifice, mut gain) = (0.0, 0.0);
            for (mine, theirs) in here.iter().zip(&normalized[n]) {
                sacrifice += (theirs - mine).max(0.0);
                gain += (mine - theirs).max(0.0);
            }
            (gain > 0.0).then(|| sacrifice / gain)
        })
        .min_by(f64::total_cmp)
}

/// Ranks `front` (one objective vector per design, in the order of `kinds`) by `priorities`.
pub fn rank(front: &[Vec<f64>], priorities: &Priorities) -> Result<Ranking, ChoiceError> {
    let m = front.first().map_or(0, Vec::len);
    for (d, design) in front.iter().enumerate() {
        if design.len() != m || design.iter().any(|v| !v.is_finite()) {
            return Err(ChoiceError::new(
                "front",
                format!("design {d} has no finite value for every objective"),
            ));
        }
    }
    let weights_fit = priorities.weights.as_ref().is_none_or(|w| w.len() == m);
    if !front.is_empty() && (!weights_fit || priorities.bounds.iter().any(|b| b.index >= m)) {
        return Err(ChoiceError::new(
            "front",
            format!("the priorities are not for a front of {m} objectives"),
        ));
    }
    let normalization = Normalization::of(front);
    let normalized: Vec<Vec<f64>> = front.iter().map(|f| normalization.apply(f)).collect();
    let (within, emptied_by) = within_bounds(front, &priorities.bounds);
    let within_count = within.len();

    let weights = priorities.weights.as_deref();
    let score_of = |d: usize| -> f64 {
        let weights = weights.unwrap_or(&[]);
        match priorities.method {
            Method::Asf => asf(&normalized[d], weights),
            Method::PseudoWeights => {
                distance(&pseudo_weights(&normalized[d], &normalization), weights)
            }
            Method::Knee => f64::NAN, // filled in from the trade-off below
        }
    };
    let mut scored: Vec<(usize, f64, Option<f64>)> = match priorities.method {
        Method::Knee => within
            .par_iter()
            .map(|&d| {
                let t = tradeoff(&normalized, d);
                (d, t.unwrap_or(f64::INFINITY), t)
            })
            .collect(),
        _ => within.iter().map(|&d| (d, score_of(d), None)).collect(),
    };
    scored.sort_by(|a, b| match priorities.method {
        Method::Knee => b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)),
        _ => {
            a.1.total_cmp(&b.1)
                .then_with(|| lexicographic(&front[a.0], &front[b.0]))
                .then(a.0.cmp(&b.0))
        }
    });
    scored.truncate(priorities.top.unwrap_or(usize::MAX));
    let designs = scored
        .into_par_iter()
        .enumerate()
        .map(|(position, (d, score, knee_tradeoff))| RankedDesign {
            index: d,
            rank: position + 1,
            score,
            pseudo_weights: pseudo_weights(&normalized[d], &normalization),
            tradeoff: match priorities.method {
                Method::Knee => knee_tradeoff,
                _ => tradeoff(&normalized, d),
            },
            normalized: normalized[d].clone(),
        })
        .collect();
    Ok(Ranking {
        method: priorities.method,
        weights: priorities.weights.clone(),
        ideal: normalization.ideal,
        nadir: normalization.nadir,
        bounds: priorities.bounds.clone(),
        considered: front.len(),
        within_bounds: within_count,
        emptied_by,
        designs,
    })
}

impl Ranking {
    /// The ranking's facts in JSON, objectives by kind: `{"method", "weights", "ideal", "nadir",
    /// "bounds", "considered", "within_bounds", "emptied_by"}`.
    pub fn summary(&self, kinds: &[String]) -> Value {
        let by_kind = |values: &[f64]| -> Value {
            Value::Object(kinds.iter().cloned().zip(values.iter().map(|&v| json!(v))).collect())
        };
        json!({
            "method": self.method.name(),
            "weights": self.weights.as_deref().map(by_kind),
            "ideal": by_kind(&self.ideal),
            "nadir": by_kind(&self.nadir),
            "bounds": self.bounds,
            "considered": self.considered,
            "within_bounds": self.within_bounds,
            "emptied_by": self.emptied_by,
        })
    }

    /// The ranked designs, best first: each of `designs` (the JSON form of the ranked front, in
    /// its order) with its `rank`, `score`, `normalized` objectives, `pseudo_weights` and
    /// `tradeoff` (a score or trade-off with no finite value is `null`).
    pub fn annotate(&self, kinds: &[String], designs: &[Value]) -> Vec<Value> {
        let by_kind = |values: &[f64]| -> Value {
            Value::Object(kinds.iter().cloned().zip(values.iter().map(|&v| json!(v))).collect())
        };
        self.designs
            .iter()
            .map(|ranked| {
                let mut design = designs.get(ranked.index).cloned().unwrap_or_else(|| json!({}));
                design["rank"] = json!(ranked.rank);
                design["score"] = json!(ranked.score);
                design["normalized"] = by_kind(&ranked.normalized);
                design["pseudo_weights"] = by_kind(&ranked.pseudo_weights);
                design["tradeoff"] = json!(ranked.tradeoff);
                design
            })
            .collect()
    }
}

/// The designs within every bound, the bounds applied in order; the bound that removed the last
/// of them, if one did.
fn within_bounds(front: &[Vec<f64>], bounds: &[Bound]) -> (Vec<usize>, Option<EmptiedBy>) {
    let mut within: Vec<usize> = (0..front.len()).collect();
    for bound in bounds {
        let objective = bound.index;
        let kept: Vec<usize> = within
            .iter()
            .copied()
            .filter(|&d| bound.side.admits(bound.value, front[d][objective]))
            .collect();
        if kept.is_empty() && !within.is_empty() {
            let values = within.iter().map(|&d| front[d][objective]);
            let closest = match bound.side {
                Side::Max => values.fold(f64::INFINITY, f64::min),
                Side::Min => values.fold(f64::NEG_INFINITY, f64::max),
            };
            let (side, nearest) = match bound.side {
                Side::Max => ("max", "smallest"),
                Side::Min => ("min", "largest"),
            };
            let message = format!(
                "no design has {bound} ({side}={}:{}): of the {} designs within the bounds \
                 before it, the {nearest} {} is {closest}",
                bound.objective,
                bound.value,
                within.len(),
                bound.objective
            );
            let remaining_before = within.len();
            return (
                kept,
                Some(EmptiedBy { bound: bound.clone(), remaining_before, closest, message }),
            );
        }
        within = kept;
    }
    (within, None)
}

fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt()
}

/// Objective vectors in lexicographic order: a design that dominates another comes first.
fn lexicographic(a: &[f64], b: &[f64]) -> Ordering {
    a.iter().zip(b).map(|(x, y)| x.total_cmp(y)).find(|o| o.is_ne()).unwrap_or(Ordering::Equal)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn kinds() -> Vec<String> {
        vec!["shape".into(), "cost".into()]
    }

    /// A(0, 1), B(0.2, 0.3), C(1, 0): the ideal is (0, 0) and the nadir (1, 1), so the
    /// normalised objectives are the objectives themselves.
    fn front() -> Vec<Vec<f64>> {
        vec![vec![0.0, 1.0], vec![0.2, 0.3], vec![1.0, 0.0]]
    }

    fn ranked(text: PriorityText) -> Ranking {
        rank(&front(), &Priorities::parse(&text, &kinds()).unwrap()).unwrap()
    }

    fn order(ranking: &Ranking) -> Vec<usize> {
        ranking.designs.iter().map(|d| d.index).collect()
    }

    #[test]
    fn weights_rank_by_the_augmented_asf() {
        // Equal weights: B max(0.1, 0.15) = 0.15; A and C 0.5 each, A first (lexicographic).
        let equal = ranked(PriorityText { rank: "asf", ..Default::default() });
        assert_eq!(order(&equal), [1, 0, 2]);
        assert!((equal.designs[0].score - (0.15 + ASF_AUGMENTATION * 0.25)).abs() < 1e-15);
        assert_eq!(equal.ideal, [0.0, 0.0]);
        assert_eq!(equal.nadir, [1.0, 1.0]);
        // Shape matters most: A max(0, 0.1) = 0.1, B max(0.18, 0.03) = 0.18, C 0.9.
        let shape = ranked(PriorityText {
            rank: "asf",
            weights: Some("shape:0.9,cost:0.1"),
            ..Default::default()
        });
        assert_eq!(order(&shape), [0, 1, 2]);
        assert!((shape.designs[1].score - (0.18 + ASF_AUGMENTATION * 0.21)).abs() < 1e-15);
        // Weights are normalised to sum 1, and an unnamed objective weighs nothing.
        let cost =
            ranked(PriorityText { rank: "asf", weights: Some("cost:4"), ..Default::default() });
        assert_eq!(cost.weights, Some(vec![0.0, 1.0]));
        assert_eq!(order(&cost), [2, 1, 0]);
    }

    #[test]
    fn pseudo_weights_say_where_a_design_sits() {
        let ranking = ranked(PriorityText {
            rank: "pseudo-weights",
            weights: Some("shape:0.5,cost:0.5"),
            ..Default::default()
        });
        let b = &ranking.designs[0];
        assert_eq!(b.index, 1);
        // (1 - 0.2, 1 - 0.3) / 1.5
        assert!((b.pseudo_weights[0] - 0.8 / 1.5).abs() < 1e-15);
        assert!((b.pseudo_weights[1] - 0.7 / 1.5).abs() < 1e-15);
        let a = ranking.designs.iter().find(|d| d.index == 0).unwrap();
        assert_eq!(a.pseudo_weights, [1.0, 0.0]);
    }

    #[test]
    fn the_knee_is_the_design_that_costs_most_to_leave() {
        // A: to B sacrifices 0.2 for 0.7, to C 1 for 1 → 0.2/0.7. B: to A 0.7/0.2, to C 0.8/0.3
        // → 0.8/0.3. C: to B 0.3/0.8, to A 1 → 0.3/0.8.
        let knee = ranked(PriorityText { rank: "knee", ..Default::default() });
        assert_eq!(order(&knee), [1, 2, 0]);
        let expected = [0.8 / 0.3, 0.3 / 0.8, 0.2 / 0.7];
        for (design, expected) in knee.designs.iter().zip(expected) {
            assert!((design.score - expected).abs() < 1e-12, "{design:?}");
            assert_eq!(design.tradeoff, Some(design.score));
        }
        // Every ranking carries the trade-off too.
        let asf = ranked(PriorityText { rank: "asf", ..Default::default() });
        assert!((asf.designs[0].tradeoff.unwrap() - 0.8 / 0.3).abs() < 1e-12);
        // One design has no neighbour to trade against.
        let single = rank(
            &[vec![1.0, 2.0]],
            &Priorities::parse(&PriorityText { rank: "knee", ..Default::default() }, &kinds())
                .unwrap(),
        )
        .unwrap();
        assert_eq!(single.designs[0].tradeoff, None);
        assert_eq!(single.designs[0].normalized, [0.0, 0.0]);
    }

    #[test]
    fn bounds_filter_and_name_the_one_that_emptied_the_list() {
        let max = ranked(PriorityText {
            rank: "asf",
            max: Some("shape:0.5"),
            top: Some(1),
            ..Default::default()
        });
        assert_eq!((max.within_bounds, order(&max)), (2, vec![1]));
        assert_eq!(max.ideal, [0.0, 0.0], "the front is normalised before the bounds");
        let both = ranked(PriorityText {
            rank: "knee",
            max: Some("shape:0.5"),
            min: Some("cost:0.5"),
            ..Default::default()
        });
        assert_eq!(order(&both), [0]);
        let empty = ranked(PriorityText {
            rank: "asf",
            max: Some("shape:0.5, cost:0.2"),
            ..Default::default()
        });
        assert!(empty.designs.is_empty());
        let emptied = empty.emptied_by.expect("named");
        assert_eq!((emptied.bound.objective.as_str(), emptied.bound.side), ("cost", Side::Max));
        assert_eq!((emptied.remaining_before, emptied.closest), (2, 0.3));
        assert!(emptied.message.contains("cost ≤ 0.2"), "{}", emptied.message);
        assert!(ranked(PriorityText { rank: "asf", max: Some("cost:5"), ..Default::default() })
            .emptied_by
            .is_none());
    }

    #[test]
    fn bad_priorities_name_their_parameter() {
        let error = |text: PriorityText| Priorities::parse(&text, &kinds()).unwrap_err();
        let asf =
            |weights| PriorityText { rank: "asf", weights: Some(weights), ..Default::default() };
        assert_eq!(error(PriorityText { rank: "best", ..Default::default() }).parameter, "rank");
        for weights in [
            "shape:0.5,mass:0.5",
            "shape:-1,cost:2",
            "shape:0,cost:0",
            "shape",
            "shape:x",
            "shape:1,shape:2",
            "shape:inf",
        ] {
            assert_eq!(error(asf(weights)).parameter, "weights", "{weights}");
        }
        assert!(error(asf("mass:1")).message.contains("`mass` is not an objective"));
        assert_eq!(
            error(PriorityText { rank: "knee", weights: Some("shape:1"), ..Default::default() })
                .parameter,
            "weights"
        );
        assert_eq!(
            error(PriorityText { rank: "asf", max: Some("cost"), ..Default::default() }).parameter,
            "max"
        );
        assert_eq!(
            error(PriorityText { rank: "asf", min: Some("work:1"), ..Default::default() })
                .parameter,
            "min"
        );
        assert_eq!(
            error(PriorityText { rank: "asf", top: Some(0), ..Default::default() }).parameter,
            "top"
        );
        let priorities =
            Priorities::parse(&PriorityText { rank: "asf", ..Default::default() }, &kinds())
                .unwrap();
        assert_eq!(rank(&[vec![0.0, f64::NAN]], &priorities).unwrap_err().parameter, "front");
        assert_eq!(rank(&[vec![0.0, 1.0, 2.0]], &priorities).unwrap_err().parameter, "front");
    }

    fn fronts() -> impl Strategy<Value = (Vec<Vec<f64>>, Vec<f64>)> {
        (2usize..=4).prop_flat_map(|m| {
            let design = proptest::collection::vec(-10.0f64..10.0, m);
            // Coarse values make ties and dominated designs common.
            let coarse = design.prop_map(|d| d.iter().map(|v| (v * 2.0).round() / 2.0).collect());
            (proptest::collection::vec(coarse, 1..40), proptest::collection::vec(0.0f64..1.0, m))
        })
    }

    fn priorities_for(weights: &[f64], method: Method) -> Priorities {
        let total: f64 = weights.iter().sum::<f64>() + 1e-3;
        let weights = weights.iter().map(|w| (w + 1e-3 / weights.len() as f64) / total).collect();
        Priorities { method, weights: Some(weights), bounds: vec![], top: None }
    }

    proptest! {
        #[test]
        fn asf_never_ranks_a_dominated_design_above_its_dominator((front, weights) in fronts(), zero in 0usize..4) {
            let mut weights = weights;
            // A zero weight is allowed, and is where only the tie-break keeps the order.
            if let Some(w) = weights.get_mut(zero) { *w = 0.0; }
            let ranking = rank(&front, &priorities_for(&weights, Method::Asf)).unwrap();
            let position: Vec<usize> = {
                let mut p = vec![0; front.len()];
                for d in &ranking.designs { p[d.index] = d.rank; }
                p
            };
            for a in 0..front.len() {
                for b in 0..front.len() {
                    if crate::pareto::dominates(&front[a], &front[b]) {
                        prop_assert!(position[a] < position[b], "{:?} dominates {:?}", front[a], front[b]);
                    }
                }
            }
        }

        #[test]
        fn rescaling_an_objective_does_not_change_the_ranking(
            (front, weights) in fronts(),
            objective in 0usize..4,
            scale in 1e-3f64..1e3,
            method in prop_oneof![Just(Method::Asf), Just(Method::PseudoWeights), Just(Method::Knee)],
        ) {
            let objective = objective % weights.len();
            let scaled: Vec<Vec<f64>> = front.iter().map(|d| {
                let mut d = d.clone();
                d[objective] *= scale;
                d
            }).collect();
            let priorities = priorities_for(&weights, method);
            let original = rank(&front, &priorities).unwrap();
            let rescaled = rank(&scaled, &priorities).unwrap();
            let by_index = |r: &Ranking, d: usize| r.designs.iter().find(|x| x.index == d).unwrap().clone();
            for d in 0..front.len() {
                let (a, b) = (by_index(&original, d), by_index(&rescaled, d));
                for (x, y) in a.normalized.iter().zip(&b.normalized) {
                    prop_assert!((x - y).abs() <= 1e-12, "normalised {x} against {y}");
                }
            }
            // Read in the rescaled order, the original scores never get better beyond rounding:
            // the two rankings differ only among designs whose scores tie.
            let tolerance = 1e-9;
            for pair in rescaled.designs.windows(2) {
                let (first, second) = (by_index(&original, pair[0].index), by_index(&original, pair[1].index));
                match method {
                    // Equal scores pass first: two infinite trade-offs would make NaN below.
                    Method::Knee => prop_assert!(
                        first.score == second.score
                            || first.score >= second.score - tolerance * second.score.abs().max(1.0),
                        "{} then {}", first.score, second.score
                    ),
                    _ => prop_assert!(first.score <= second.score + tolerance, "{} then {}", first.score, second.score),
                }
            }
        }
    }
}
