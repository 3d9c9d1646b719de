//! Constraints, failed evaluations and simplex groups in a whole run.

use beamopt::optim::{optimize, Control, Evaluation, Nsga2Config, Problem, Termination, Variable};

fn config() -> Nsga2Config {
    Nsga2Config {
        population: 60,
        termination: Termination { generations: Some(80), ..Default::default() },
        ..Default::default()
    }
}

/// Minimise (x, y) on [0, 1]² subject to x + y ≥ 1: the front is the segment x + y = 1.
struct Segment(Vec<Variable>);

impl Problem for Segment {
    fn variables(&self) -> &[Variable] {
        &self.0
    }
    fn objective_count(&self) -> usize {
        2
    }
    fn constraint_count(&self) -> usize {
        1
    }
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, String> {
        if x[0] > 0.9 {
            return Err(format!("no equilibrium at x = {}", x[0]));
        }
        Ok(Evaluation { objectives: x.to_vec(), constraints: vec![1.0 - x[0] - x[1]] })
    }
}

#[test]
fn constrained_front_with_failures() {
    let real = |name: &str| Variable::Real { name: name.into(), min: 0.0, max: 1.0 };
    let problem = Segment(vec![real("x"), real("y")]);
    let result = optimize(&problem, &config(), |_| Control::Continue).unwrap();
    assert_eq!(result.generations, 80);
    assert!(result.front.len() >= 30, "a well-spread front: {}", result.front.len());
    for i in &result.front {
        assert_eq!(i.violation, 0.0);
        assert!(i.failure.is_none());
        assert!((i.x[0] + i.x[1] - 1.0).abs() < 0.05, "on the segment: {:?}", i.x);
    }
    let mean_gap =
        result.front.iter().map(|i| i.x[0] + i.x[1] - 1.0).sum::<f64>() / result.front.len() as f64;
    assert!(
        (0.0..0.01).contains(&mean_gap),
        "feasible, and close to the segment on average: {mean_gap}"
    );
    assert!(result.failures.iter().any(|f| f.reason.starts_with("no equilibrium")));
    assert!(result.failures.iter().all(|f| f.x[0] > 0.9));
    let failed = result.population.iter().filter(|i| i.failure.is_some());
    assert!(failed.clone().all(|i| i.violation == f64::MAX), "failures rank as badly infeasible");
}

/// Two objectives over a simplex group of four lengths, each ≥ 5% of a total of 2.
struct Lengths(Vec<Variable>);

impl Problem for Lengths {
    fn variables(&self) -> &[Variable] {
        &self.0
    }
    fn objective_count(&self) -> usize {
        2
    }
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, String> {
        let sum: f64 = x[1..].iter().sum();
        if (sum - 2.0).abs() > 1e-9 || x[1..].iter().any(|&v| v < 0.1 - 1e-12) {
            return Err(format!("infeasible simplex reached evaluate: {x:?}"));
        }
        Ok(Evaluation { objectives: vec![x[1] + x[0], x[2] + x[3] - x[0]], constraints: vec![] })
    }
}

#[test]
fn simplex_groups_stay_feasible_by_construction() {
    let problem = Lengths(vec![
        Variable::Real { name: "a".into(), min: -1.0, max: 1.0 },
        Variable::Simplex { name: "l".into(), size: 4, total: 2.0, min_fraction: 0.05 },
    ]);
    let seed_design = vec![0.0, 0.5, 0.5, 0.5, 0.5];
    let c = Nsga2Config { initial: vec![seed_design], ..config() };
    let result = optimize(&problem, &c, |_| Control::Continue).unwrap();
    assert!(result.failures.is_empty(), "{:?}", result.failures.first());
    // f1 + f2 = l1 + l2 + l3 = 2 − l4: the front pushes l4 to its ceiling 2 − 3 · 0.1 (except
    // at the extremes, beyond the reach of a in [−1, 1]).
    let near_ceiling =
        result.front.iter().filter(|i| i.x[4] > 1.65 && i.x[4] <= 1.7 + 1e-12).count();
    assert!(
        near_ceiling * 10 >= result.front.len() * 8,
        "{near_ceiling} of {} near 1.7",
        result.front.len()
    );
    let bad = Nsga2Config { initial: vec![vec![0.0, 0.5, 0.5, 0.5, 0.4]], ..config() };
    let err = optimize(&problem, &bad, |_| Control::Continue).unwrap_err().to_string();
    assert!(err.starts_with("algorithm.initial[0]: simplex 'l' must sum to 2"), "{err}");
}
