//! The standard test problems ZDT1–4, ZDT6 (Zitzler, Deb & Thiele 2000) and DTLZ2 (Deb et al.
//! 2002), with samplers of their analytic Pareto fronts (for IGD) and their exact hypervolumes
//! where a closed form is known.

use std::f64::consts::PI;

use super::error::Error;
use super::problem::{Evaluation, Problem, Variable};

/// A test problem with a known Pareto front.
pub trait TestProblem: Problem {
    fn name(&self) -> &'static str;
    /// About `count` points spread along the analytic Pareto front.
    fn pareto_front(&self, count: usize) -> Vec<Vec<f64>>;
    /// The exact hypervolume of the whole Pareto front for `reference`, where known in closed form
    /// (every coordinate of `reference` at least 1, beyond the front's nadir).
    fn exact_hypervolume(&self, reference: &[f64]) -> Option<f64>;
}

/// The test problem called `name` (`zdt1`, `zdt2`, `zdt3`, `zdt4`, `zdt6`, `dtlz2`) with
/// `variables` numbers, or its customary size: 30 for ZDT1–3, 10 for ZDT4 and ZDT6, 12 for DTLZ2.
pub fn test_problem(name: &str, variables: Option<usize>) -> Result<Box<dyn TestProblem>, String> {
    Ok(match name {
        "zdt1" => Box::new(Zdt1::new(variables.unwrap_or(30))?),
        "zdt2" => Box::new(Zdt2::new(variables.unwrap_or(30))?),
        "zdt3" => Box::new(Zdt3::new(variables.unwrap_or(30))?),
        "zdt4" => Box::new(Zdt4::new(variables.unwrap_or(10))?),
        "zdt6" => Box::new(Zdt6::new(variables.unwrap_or(10))?),
        "dtlz2" => Box::new(Dtlz2::new(variables.unwrap_or(12), 3)?),
        other => {
            return Err(format!(
                "problem: unknown test problem '{other}' (zdt1, zdt2, zdt3, zdt4, zdt6, dtlz2)"
            ))
        }
    })
}

/// The names [`test_problem`] knows.
pub const TEST_PROBLEMS: [&str; 6] = ["zdt1", "zdt2", "zdt3", "zdt4", "zdt6", "dtlz2"];

fn reals(count: usize, first: (f64, f64), rest: (f64, f64)) -> Vec<Variable> {
    (0..count)
        .map(|i| {
            let (min, max) = if i == 0 { first } else { rest };
            Variable::Real { name: format!("x{}", i + 1), min, max }
        })
        .collect()
}

fn check_size(problem: &str, variables: usize, minimum: usize) -> Result<(), Error> {
    if variables < minimum {
        return Err(Error::invalid(
            problem,
            format!("needs at least {minimum} variables, got {variables}"),
        ));
    }
    Ok(())
}

fn two_objectives(f1: f64, f2: f64) -> Result<Evaluation, String> {
    Ok(Evaluation { objectives: vec![f1, f2], constraints: vec![] })
}

fn linspace(from: f64, to: f64, count: usize) -> impl Iterator<Item = f64> {
    let count = count.max(2);
    (0..count).map(move |i| from + (to - from) * i as f64 / (count - 1) as f64)
}

/// Hypervolume of a 2-objective front `f2 = 1 − h(f1)` over `f1 ∈ [start, 1]`, with the area under
/// the curve given: everything in the reference box except the undominated part.
fn curve_hypervolume(reference: &[f64], start: f64, area_under: f64) -> Option<f64> {
    (reference.len() == 2 && reference.iter().all(|&r| r >= 1.0))
        .then(|| reference[0] * reference[1] - start * reference[1] - area_under)
}

/// The ZDT `g` of ZDT1–3: `1 + 9 · mean(x2..xn)`.
fn zdt_g(x: &[f64]) -> f64 {
    1.0 + 9.0 * x[1..].iter().sum::<f64>() / (x.len() - 1) as f64
}

macro_rules! zdt_struct {
    ($name:ident, $doc:literal, $first:expr, $rest:expr) => {
        #[doc = $doc]
        #[derive(Debug, Clone)]
        pub struct $name {
            variables: Vec<Variable>,
        }
        impl $name {
            pub fn new(variables: usize) -> Result<Self, Error> {
                check_size(stringify!($name), variables, 2)?;
                Ok(Self { variables: reals(variables, $first, $rest) })
            }
        }
    };
}

zdt_struct!(
    Zdt1,
    "ZDT1: convex front `f2 = 1 − √f1`; 30 variables in [0, 1] customarily.",
    (0.0, 1.0),
    (0.0, 1.0)
);
zdt_struct!(Zdt2, "ZDT2: concave front `f2 = 1 − f1²`.", (0.0, 1.0), (0.0, 1.0));
zdt_struct!(
    Zdt3,
    "ZDT3: five disconnected pieces of `f2 = 1 − √f1 − f1 sin(10π f1)`.",
    (0.0, 1.0),
    (0.0, 1.0)
);
zdt_struct!(
    Zdt4,
    "ZDT4: ZDT1's front behind 21⁹ local fronts; x1 in [0, 1], the rest in [−5, 5].",
    (0.0, 1.0),
    (-5.0, 5.0)
);
zdt_struct!(
    Zdt6,
    "ZDT6: non-uniform, concave `f2 = 1 − f1²` for f1 from about 0.2808.",
    (0.0, 1.0),
    (0.0, 1.0)
);

impl Problem for Zdt1 {
    fn variables(&self) -> &[Variable] {
        &self.variables
    }
    fn objective_count(&self) -> usize {
        2
    }
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, String> {
        let g = zdt_g(x);
        two_objectives(x[0], g * (1.0 - (x[0] / g).sqrt()))
    }
}
impl TestProblem for Zdt1 {
    fn name(&self) -> &'static str {
        "zdt1"
    }
    fn pareto_front(&self, count: usize) -> Vec<Vec<f64>> {
        linspace(0.0, 1.0, count).map(|f1| vec![f1, 1.0 - f1.sqrt()]).collect()
    }
    fn exact_hypervolume(&self, reference: &[f64]) -> Option<f64> {
        curve_hypervolume(reference, 0.0, 1.0 / 3.0)
    }
}

impl Problem for Zdt2 {
    fn variables(&self) -> &[Variable] {
        &self.variables
    }
    fn objective_count(&self) -> usize {
        2
    }
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, String> {
        let g = zdt_g(x);
        two_objectives(x[0], g * (1.0 - (x[0] / g).powi(2)))
    }
}
impl TestProblem for Zdt2 {
    fn name(&self) -> &'static str {
        "zdt2"
    }
    fn pareto_front(&self, count: usize) -> Vec<Vec<f64>> {
        linspace(0.0, 1.0, count).map(|f1| vec![f1, 1.0 - f1 * f1]).collect()
    }
    fn exact_hypervolume(&self, reference: &[f64]) -> Option<f64> {
        curve_hypervolume(reference, 0.0, 2.0 / 3.0)
    }
}

/// The f1 intervals of ZDT3's five Pareto-optimal pieces.
const ZDT3_PIECES: [(f64, f64); 5] = [
    (0.0, 0.083_001_534_9),
    (0.182_228_728_0, 0.257_762_363_4),
    (0.409_313_674_8, 0.453_882_104_1),
    (0.618_396_794_4, 0.652_511_703_8),
    (0.823_331_798_3, 0.851_832_865_4),
];

impl Problem for Zdt3 {
    fn variables(&self) -> &[Variable] {
        &self.variables
    }
    fn objective_count(&self) -> usize {
        2
    }
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, String> {
        let g = zdt_g(x);
        let ratio = x[0] / g;
        two_objectives(x[0], g * (1.0 - ratio.sqrt() - ratio * (10.0 * PI * x[0]).sin()))
    }
}
impl TestProblem for Zdt3 {
    fn name(&self) -> &'static str {
        "zdt3"
    }
    fn pareto_front(&self, count: usize) -> Vec<Vec<f64>> {
        let length: f64 = ZDT3_PIECES.iter().map(|(a, b)| b - a).sum();
        ZDT3_PIECES
            .iter()
            .flat_map(|&(a, b)| linspace(a, b, ((b - a) / length * count as f64).round() as usize))
            .map(|f1| vec![f1, 1.0 - f1.sqrt() - f1 * (10.0 * PI * f1).sin()])
            .collect()
    }
    fn exact_hypervolume(&self, _reference: &[f64]) -> Option<f64> {
        None
    }
}

impl Problem for Zdt4 {
    fn variables(&self) -> &[Variable] {
        &self.variables
    }
    fn objective_count(&self) -> usize {
        2
    }
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, String> {
        let rastrigin: f64 = x[1..].iter().map(|v| v * v - 10.0 * (4.0 * PI * v).cos()).sum();
        let g = 1.0 + 10.0 * (x.len() - 1) as f64 + rastrigin;
        two_objectives(x[0], g * (1.0 - (x[0] / g).sqrt()))
    }
}
impl TestProblem for Zdt4 {
    fn name(&self) -> &'static str {
        "zdt4"
    }
    fn pareto_front(&self, count: usize) -> Vec<Vec<f64>> {
        Zdt1 { variables: vec![] }.pareto_front(count)
    }
    fn exact_hypervolume(&self, reference: &[f64]) -> Option<f64> {
        curve_hypervolume(reference, 0.0, 1.0 / 3.0)
    }
}

fn zdt6_f1(x1: f64) -> f64 {
    1.0 - (-4.0 * x1).exp() * (6.0 * PI * x1).sin().powi(6)
}

/// The smallest f1 of ZDT6 (≈ 0.2807753191), found by a scan and golden-section refinement.
fn zdt6_f1_min() -> f64 {
    let samples = 10_000;
    let best = (0..=samples)
        .map(|i| i as f64 / samples as f64)
        .min_by(|a, b| zdt6_f1(*a).total_cmp(&zdt6_f1(*b)))
        .unwrap_or(0.0);
    let (mut lo, mut hi) = ((best - 1e-4).max(0.0), (best + 1e-4).min(1.0));
    let ratio = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..100 {
        let (a, b) = (hi - ratio * (hi - lo), lo + ratio * (hi - lo));
        if zdt6_f1(a) < zdt6_f1(b) {
            hi = b;
        } else {
            lo = a;
        }
    }
    zdt6_f1(0.5 * (lo + hi))
}

impl Problem for Zdt6 {
    fn variables(&self) -> &[Variable] {
        &self.variables
    }
    fn objective_count(&self) -> usize {
        2
    }
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, String> {
        let f1 = zdt6_f1(x[0]);
        let g = 1.0 + 9.0 * (x[1..].iter().sum::<f64>() / (x.len() - 1) as f64).powf(0.25);
        two_objectives(f1, g * (1.0 - (f1 / g).powi(2)))
    }
}
impl TestProblem for Zdt6 {
    fn name(&self) -> &'static str {
        "zdt6"
    }
    fn pareto_front(&self, count: usize) -> Vec<Vec<f64>> {
        linspace(zdt6_f1_min(), 1.0, count).map(|f1| vec![f1, 1.0 - f1 * f1]).collect()
    }
    fn exact_hypervolume(&self, reference: &[f64]) -> Option<f64> {
        let a = zdt6_f1_min();
        curve_hypervolume(reference, a, (1.0 - a) - (1.0 - a.powi(3)) / 3.0)
    }
}

/// DTLZ2: the front is the unit sphere's positive orthant; `variables − objectives + 1` distance
/// variables, all in [0, 1].
#[derive(Debug, Clone)]
pub struct Dtlz2 {
    variables: Vec<Variable>,
    objectives: usize,
}

impl Dtlz2 {
    pub fn new(variables: usize, objectives: usize) -> Result<Self, Error> {
        if objectives < 2 {
            return Err(Error::invalid(
                "dtlz2",
                format!("needs at least 2 objectives, got {objectives}"),
            ));
        }
        check_size("dtlz2", variables, objectives)?;
        Ok(Self { variables: reals(variables, (0.0, 1.0), (0.0, 1.0)), objectives })
    }
}

impl Problem for Dtlz2 {
    fn variables(&self) -> &[Variable] {
        &self.variables
    }
    fn objective_count(&self) -> usize {
        self.objectives
    }
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, String> {
        let m = self.objectives;
        let g: f64 = x[m - 1..].iter().map(|v| (v - 0.5).powi(2)).sum();
        let objectives = (0..m)
            .map(|i| {
                let cosines: f64 = x[..m - 1 - i].iter().map(|v| (v * PI / 2.0).cos()).product();
                let sine = if i == 0 { 1.0 } else { (x[m - 1 - i] * PI / 2.0).sin() };
                (1.0 + g) * cosines * sine
            })
            .collect();
        Ok(Evaluation { objectives, constraints: vec![] })
    }
}

impl TestProblem for Dtlz2 {
    fn name(&self) -> &'static str {
        "dtlz2"
    }
    /// Das–Dennis directions projected onto the sphere.
    fn pareto_front(&self, count: usize) -> Vec<Vec<f64>> {
        let m = self.objectives;
        let mut divisions = 1;
        while binomial(divisions + m - 1, m - 1) < count {
            divisions += 1;
        }
        let mut points = vec![];
        let mut current = vec![0usize; m];
        compositions(divisions, 0, &mut current, &mut points);
        points
            .into_iter()
            .map(|p| {
                let norm = p.iter().map(|&v| (v * v) as f64).sum::<f64>().sqrt();
                p.iter().map(|&v| v as f64 / norm).collect()
            })
            .collect()
    }
    fn exact_hypervolume(&self, reference: &[f64]) -> Option<f64> {
        // The box minus the unit ball's orthant: π^(m/2) / Γ(m/2 + 1) / 2^m.
        let m = self.objectives;
        let ball_orthant = match m {
            2 => PI / 4.0,
            3 => PI / 6.0,
            _ => return None,
        };
        (reference.len() == m && reference.iter().all(|&r| r >= 1.0))
            .then(|| reference.iter().product::<f64>() - ball_orthant)
    }
}

fn binomial(n: usize, k: usize) -> usize {
    (0..k).fold(1, |acc, i| acc * (n - i) / (i + 1))
}

/// Every way to write `left` as an ordered sum of the remaining `current.len() − index` parts.
fn compositions(left: usize, index: usize, current: &mut Vec<usize>, out: &mut Vec<Vec<usize>>) {
    if index == current.len() - 1 {
        current[index] = left;
        out.push(current.clone());
        return;
    }
    for v in 0..=left {
        current[index] = v;
        compositions(left - v, index + 1, current, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::hypervolume;

    #[test]
    fn fronts_are_reached_by_optimal_points() {
        // On the front, the distance variables take their optimal values (0 for ZDT, 0.5 for DTLZ2).
        for name in ["zdt1", "zdt2", "zdt4", "zdt6"] {
            let p = test_problem(name, None).unwrap();
            let f = p
                .evaluate(
                    &[0.49; 1]
                        .iter()
                        .copied()
                        .chain(std::iter::repeat(0.0))
                        .take(p.variables().len())
                        .collect::<Vec<_>>(),
                )
                .unwrap();
            let nearest = p
                .pareto_front(2001)
                .into_iter()
                .map(|q| (q[0] - f.objectives[0]).abs() + (q[1] - f.objectives[1]).abs())
                .fold(f64::INFINITY, f64::min);
            assert!(nearest < 1e-3, "{name}: {:?} off the front by {nearest}", f.objectives);
        }
        let d = Dtlz2::new(12, 3).unwrap();
        let mut x = vec![0.5; 12];
        x[0] = 0.3;
        x[1] = 0.8;
        let f = d.evaluate(&x).unwrap().objectives;
        assert!((f.iter().map(|v| v * v).sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn exact_hypervolumes_agree_with_dense_fronts() {
        let zdt1 = Zdt1::new(30).unwrap();
        assert!((zdt1.exact_hypervolume(&[1.1, 1.1]).unwrap() - (1.21 - 1.0 / 3.0)).abs() < 1e-15);
        for name in ["zdt1", "zdt2", "zdt4", "zdt6", "dtlz2"] {
            let p = test_problem(name, None).unwrap();
            let m = p.objective_count();
            let reference = vec![1.1; m];
            let exact = p.exact_hypervolume(&reference).unwrap();
            let sampled =
                hypervolume(&p.pareto_front(if m == 2 { 20_000 } else { 5_000 }), &reference);
            // A sampled front misses slivers between its points, so it sits just below.
            assert!(
                sampled <= exact + 1e-12 && exact - sampled < 2e-2,
                "{name}: exact {exact}, sampled {sampled}"
            );
        }
        assert!((zdt6_f1_min() - 0.280_775_319_1).abs() < 1e-9);
    }

    #[test]
    fn unknown_problem_is_named() {
        assert!(test_problem("zdt5", None).err().unwrap().contains("'zdt5'"));
        assert!(Zdt1::new(1).unwrap_err().message().contains("at least 2"));
    }
}
