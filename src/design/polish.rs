//! Gradient polish of a final front: a few projected steps per design on an achievement
//! scalarisation, with the exact derivatives of `model::sensitivity`.
//!
//! For a design with objectives r (its own values, the reference point) and the front's ranges
//! as weights w_k = 1 / (max_k − min_k), the step descends
//! `s(x) = max_k w_k (f_k(x) − r_k) + ρ Σ_k w_k (f_k(x) − r_k)`: a decrease below 0 moves the
//! design to dominate (ρ = 0: weakly; ρ > 0 allows a small trade) where it stood. Steps are scaled
//! by each variable's range, projected back onto the bounds and the simplex, and backtracked
//! until s decreases. Every trial point is one simulation with sensitivities (its cost is
//! counted as `1 + sensitivity overhead` evaluations by the caller).

use rayon::prelude::*;

use super::problem::DesignProblem;
use super::sensitivities::objectives_and_gradients as evaluate_with_gradient;
use crate::optim::Variable;

/// Augmentation ρ of the achievement scalarisation.
const AUGMENTATION: f64 = 0.05;
/// First trial step: the largest variable moves by this fraction of its range.
const FIRST_STEP: f64 = 0.05;
/// Halvings of a step before the design's polish stops.
const MAX_BACKTRACKS: usize = 3;

/// A design and its objectives (problem order).
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    pub x: Vec<f64>,
    pub objectives: Vec<f64>,
}

/// What polishing a front produced.
#[derive(Debug, Clone, PartialEq)]
pub struct Polished {
    /// Every design simulated, the starting front included: its non-dominated set is the result.
    pub points: Vec<Point>,
    /// Simulations with sensitivities made.
    pub simulations: usize,
}

/// Polishes the designs of `front` in rounds of one projected step each (in parallel) until no
/// design can improve or the next round could exceed `budget` simulations.
pub fn polish(problem: &DesignProblem, front: &[Point], budget: usize) -> Polished {
    let k = front.first().map_or(0, |p| p.objectives.len());
    let lowest: Vec<f64> = (0..k)
        .map(|j| front.iter().map(|p| p.objectives[j]).fold(f64::INFINITY, f64::min))
        .collect();
    let highest: Vec<f64> = (0..k)
        .map(|j| front.iter().map(|p| p.objectives[j]).fold(f64::NEG_INFINITY, f64::max))
        .collect();
    let weights: Vec<f64> = lowest
        .iter()
        .zip(&highest)
        .map(|(lo, hi)| 1.0 / (hi - lo).max(1e-12 * hi.abs().max(1e-300)))
        .collect();
    let variables = crate::optim::Problem::variables(problem);
    let scales = variable_scales(variables);
    let context = Walk { problem, variables, weights: &weights, scales: &scales };
    let mut points = front.to_vec();
    let mut simulations = 0;
    // Starting gradients: one simulation per design.
    let mut walkers: Vec<Walker> = front
        .iter()
        .take(budget)
        .collect::<Vec<_>>()
        .par_iter()
        .filter_map(|start| Walker::new(&context, start))
        .collect();
    simulations += front.len().min(budget);
    loop {
        let active = walkers.iter().filter(|w| !w.done).count();
        if active == 0 || simulations + active * (MAX_BACKTRACKS + 1) > budget {
            break;
        }
        let outcomes: Vec<(Vec<Point>, usize)> =
            walkers.par_iter_mut().filter(|w| !w.done).map(|w| w.step(&context)).collect();
        for (visited, count) in outcomes {
            points.extend(visited);
            simulations += count;
        }
    }
    Polished { points, simulations }
}

/// What every walker shares.
struct Walk<'a> {
    problem: &'a DesignProblem,
    variables: &'a [Variable],
    weights: &'a [f64],
    scales: &'a [f64],
}

/// One design being polished: where it is, its objectives and gradients, and its reference point.
struct Walker {
    reference: Vec<f64>,
    x: Vec<f64>,
    objectives: Vec<f64>,
    gradients: Vec<Vec<f64>>,
    done: bool,
}

impl Walker {
    fn new(walk: &Walk, start: &Point) -> Option<Self> {
        let (objectives, gradients) = evaluate_with_gradient(walk.problem, &start.x).ok()?;
        Some(Self {
            reference: start.objectives.clone(),
            x: start.x.clone(),
            objectives,
            gradients,
            done: false,
        })
    }

    fn terms(&self, walk: &Walk, f: &[f64]) -> Vec<f64> {
        f.iter().zip(&self.reference).zip(walk.weights).map(|((v, r), w)| w * (v - r)).collect()
    }

    fn score(&self, walk: &Walk, f: &[f64]) -> f64 {
        let terms = self.terms(walk, f);
        terms.iter().copied().fold(f64::NEG_INFINITY, f64::max)
            + AUGMENTATION * terms.iter().sum::<f64>()
    }

    /// One projected, backtracked step; the points it simulated and how many simulations.
    fn step(&mut self, walk: &Walk) -> (Vec<Point>, usize) {
        let terms = self.terms(walk, &self.objectives);
        // Subgradient of the max (its active term) plus the augmentation, scaled by the ranges.
        let active = (0..terms.len()).max_by(|&a, &b| terms[a].total_cmp(&terms[b])).unwrap_or(0);
        let direction: Vec<f64> = (0..self.x.len())
            .map(|j| {
                let mut g = walk.weights[active] * self.gradients[active][j];
                for (k, w) in walk.weights.iter().enumerate() {
                    g += AUGMENTATION * w * self.gradients[k][j];
                }
                -g * walk.scales[j] * walk.scales[j]
            })
            .collect();
        let largest =
            direction.iter().zip(walk.scales).map(|(d, s)| (d / s).abs()).fold(0.0, f64::max);
        if largest.is_nan() || largest <= 0.0 {
            self.done = true;
            return (Vec::new(), 0);
        }
        let current = self.score(walk, &self.objectives);
        let mut length = FIRST_STEP / largest;
        let mut visited = Vec::new();
        let mut count = 0;
        for _ in 0..=MAX_BACKTRACKS {
            count += 1;
            let trial: Vec<f64> =
                self.x.iter().zip(&direction).map(|(x, d)| x + length * d).collect();
            let trial = project(walk.variables, &trial);
            if let Ok((f, gradients)) = evaluate_with_gradient(walk.problem, &trial) {
                visited.push(Point { x: trial.clone(), objectives: f.clone() });
                if self.score(walk, &f) < current {
                    self.x = trial;
                    self.objectives = f;
                    self.gradients = gradients;
                    return (visited, count);
                }
            }
            length *= 0.5;
        }
        self.done = true;
        (visited, count)
    }
}

/// The range of each number of x: max − min of a real, the total of a simplex.
fn variable_scales(variables: &[Variable]) -> Vec<f64> {
    variables
        .iter()
        .flat_map(|v| match v {
            Variable::Real { min, max, .. } => vec![max - min],
            Variable::Simplex { size, total, .. } => vec![*total; *size],
        })
        .collect()
}

/// x projected onto the bounds of the reals and onto each simplex (Euclidean projection).
pub fn project(variables: &[Variable], x: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(x.len());
    let mut offset = 0;
    for v in variables {
        match v {
            Variable::Real { min, max, .. } => {
                out.push(x[offset].clamp(*min, *max));
                offset += 1;
            }
            Variable::Simplex { size, total, min_fraction, .. } => {
                let floor = min_fraction * total;
                let free = total - floor * *size as f64;
                let shifted: Vec<f64> =
                    x[offset..offset + size].iter().map(|v| v - floor).collect();
                out.extend(project_onto_simplex(&shifted, free).into_iter().map(|v| v + floor));
                offset += size;
            }
        }
    }
    out
}

/// Euclidean projection of `y` onto {v ≥ 0, Σ v = total} (sort-based, Held et al.).
fn project_onto_simplex(y: &[f64], total: f64) -> Vec<f64> {
    let mut sorted = y.to_vec();
    sorted.sort_by(|a, b| b.total_cmp(a));
    let mut sum = 0.0;
    let mut shift = 0.0;
    for (i, v) in sorted.iter().enumerate() {
        sum += v;
        let candidate = (sum - total) / (i + 1) as f64;
        if v - candidate > 0.0 {
            shift = candidate;
        }
    }
    y.iter().map(|v| (v - shift).max(0.0)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projection_keeps_bounds_and_simplex_sums() {
        let variables = vec![
            Variable::Real { name: "a".into(), min: 0.0, max: 0.6 },
            Variable::Simplex { name: "l".into(), size: 3, total: 0.03, min_fraction: 0.01 },
        ];
        let x = project(&variables, &[0.7, 0.02, -0.01, 0.025]);
        assert_eq!(x[0], 0.6);
        let sum: f64 = x[1..].iter().sum();
        assert!((sum - 0.03).abs() < 1e-15, "{x:?}");
        assert!(x[1..].iter().all(|&v| v >= 0.01 * 0.03 - 1e-18), "{x:?}");
        // A point already inside stays put.
        let inside = [0.3, 0.01, 0.01, 0.01];
        let y = project(&variables, &inside);
        assert!(y.iter().zip(&inside).all(|(a, b)| (a - b).abs() < 1e-15), "{y:?}");
    }
}
