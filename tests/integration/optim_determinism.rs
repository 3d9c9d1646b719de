//! A seed fixes the run: the same front whatever rayon's thread count, and a run stopped after
//! generation k and resumed from its JSON checkpoint ends exactly where the uninterrupted one does.

use beamopt::optim::{
    optimize, resume, Checkpoint, Control, Evaluation, Individual, Initialization, Nsga2Config,
    Problem, Termination, Variable, Zdt1,
};

/// Mixed variables (a real and a simplex group), a constraint, and evaluations that fail.
struct Mixed {
    variables: Vec<Variable>,
}

impl Mixed {
    fn new() -> Self {
        Self {
            variables: vec![
                Variable::Real { name: "a".into(), min: 0.0, max: 1.0 },
                Variable::Simplex { name: "l".into(), size: 3, total: 2.0, min_fraction: 0.1 },
            ],
        }
    }
}

impl Problem for Mixed {
    fn variables(&self) -> &[Variable] {
        &self.variables
    }
    fn objective_count(&self) -> usize {
        2
    }
    fn constraint_count(&self) -> usize {
        1
    }
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, String> {
        if x[1] > 1.0 {
            return Err("no equilibrium".into());
        }
        Ok(Evaluation {
            objectives: vec![x[0] + x[1], 1.0 - x[0] + x[2] * x[3]],
            constraints: vec![0.3 - x[3]],
        })
    }
}

fn bits(population: &[Individual]) -> Vec<Vec<u64>> {
    population
        .iter()
        .map(|i| {
            i.x.iter()
                .chain(&i.objectives)
                .chain(&i.constraints)
                .chain([&i.crowding])
                .map(|v| v.to_bits())
                .collect()
        })
        .collect()
}

fn config(generations: usize) -> Nsga2Config {
    Nsga2Config {
        population: 40,
        seed: 7,
        termination: Termination { generations: Some(generations), ..Default::default() },
        ..Default::default()
    }
}

fn in_pool<T: Send>(threads: usize, run: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("a rayon pool").install(run)
}

#[test]
fn same_front_with_one_and_two_threads() {
    let zdt1 = Zdt1::new(30).unwrap();
    let mixed = Mixed::new();
    let lhs = Nsga2Config { initialization: Initialization::LatinHypercube, ..config(25) };
    let one = in_pool(1, || {
        (
            optimize(&zdt1, &config(25), |_| Control::Continue).unwrap(),
            optimize(&mixed, &lhs, |_| Control::Continue).unwrap(),
        )
    });
    let two = in_pool(2, || {
        (
            optimize(&zdt1, &config(25), |_| Control::Continue).unwrap(),
            optimize(&mixed, &lhs, |_| Control::Continue).unwrap(),
        )
    });
    assert_eq!(bits(&one.0.population), bits(&two.0.population));
    assert_eq!(bits(&one.0.front), bits(&two.0.front));
    assert_eq!(bits(&one.1.population), bits(&two.1.population));
    assert_eq!(one.1.failures, two.1.failures);
    assert!(!one.1.failures.is_empty(), "the mixed problem exercises failures");
    // A different seed gives a different run (the comparison above could not pass trivially).
    let other =
        optimize(&zdt1, &Nsga2Config { seed: 8, ..config(25) }, |_| Control::Continue).unwrap();
    assert_ne!(bits(&other.population), bits(&one.0.population));
}

fn stopped_and_resumed<P: Problem>(problem: &P, config: &Nsga2Config, k: usize, total: usize) {
    let whole =
        optimize(problem, &Nsga2Config { termination: gens(total), ..config.clone() }, |_| {
            Control::Continue
        })
        .unwrap();

    // Stopped by the termination at k, restored from JSON.
    let first = optimize(problem, &Nsga2Config { termination: gens(k), ..config.clone() }, |_| {
        Control::Continue
    })
    .unwrap();
    assert_eq!(first.generations, k);
    let json = serde_json::to_string(&first.checkpoint).unwrap();
    let restored: Checkpoint = serde_json::from_str(&json).unwrap();
    let mut resumed_generations = vec![];
    let resumed = resume(problem, restored, gens(total), |g| {
        resumed_generations.push(g.generation);
        Control::Continue
    })
    .unwrap();
    assert_eq!(resumed_generations, ((k + 1)..=total).collect::<Vec<_>>());
    assert_eq!(bits(&resumed.population), bits(&whole.population));
    assert_eq!(bits(&resumed.front), bits(&whole.front));
    assert_eq!(resumed.hypervolume_history, whole.hypervolume_history);
    assert_eq!(resumed.failures, whole.failures);
    assert_eq!(resumed.evaluations, whole.evaluations);

    // Stopped by the callback at k, from the checkpoint the callback took.
    let mut taken = None;
    let stopped =
        optimize(problem, &Nsga2Config { termination: gens(total), ..config.clone() }, |g| {
            if g.generation == k {
                taken = Some(g.checkpoint());
                Control::Stop
            } else {
                Control::Continue
            }
        })
        .unwrap();
    assert_eq!(stopped.generations, k);
    let checkpoint: Checkpoint =
        serde_json::from_str(&serde_json::to_string(&taken.unwrap()).unwrap()).unwrap();
    let resumed = resume(problem, checkpoint, gens(total), |_| Control::Continue).unwrap();
    assert_eq!(bits(&resumed.population), bits(&whole.population));
}

fn gens(n: usize) -> Termination {
    Termination { generations: Some(n), ..Default::default() }
}

#[test]
fn stop_and_resume_equals_uninterrupted() {
    stopped_and_resumed(&Zdt1::new(30).unwrap(), &config(0), 9, 30);
    stopped_and_resumed(&Mixed::new(), &config(0), 5, 20);
}

#[test]
fn resume_refuses_a_checkpoint_of_another_problem() {
    let first = optimize(&Zdt1::new(30).unwrap(), &config(2), |_| Control::Continue).unwrap();
    let err = resume(&Zdt1::new(10).unwrap(), first.checkpoint, gens(4), |_| Control::Continue)
        .unwrap_err()
        .to_string();
    assert!(err.starts_with("checkpoint.population[0]: expected 10 numbers"), "{err}");
}
