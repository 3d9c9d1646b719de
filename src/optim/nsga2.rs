//! NSGA-II (Deb et al. 2002), real-coded: the configuration, the generation loop, termination,
//! and resuming from a [`Checkpoint`].
//!
//! One generation: binary tournament → SBX → polynomial mutation (of 90% of the children, as in
//! pymoo) → parallel evaluation → (μ+λ) survival by constrained non-dominated rank and crowding
//! (crowding ties broken at random). Every random draw happens here, on the calling thread, in a
//! fixed order; rayon only evaluates, and results are collected in order, so a seed gives the same
//! run whatever the number of threads.

use std::collections::HashSet;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::{Duration, Instant};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::checkpoint::CHECKPOINT_VERSION;
pub use super::checkpoint::{Checkpoint, Failure};
use super::error::Error;
use super::hypervolume::hypervolume_of;
use super::operators::{polynomial_mutation, sbx, Layout, MUTATED_CHILDREN};
use super::problem::{Evaluation, Problem};
use super::survival::{tournament, Survival};

/// Settings of a run; every field has a default (see [`Nsga2Config::default`]).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Nsga2Config {
    /// Individuals kept per generation, and offspring made per generation (≥ 4). Default 100.
    pub population: usize,
    /// Seed of the ChaCha8 generator. Default 1.
    pub seed: u64,
    /// When to stop; whichever criterion is met first. Default: 100 generations.
    pub termination: Termination,
    /// SBX distribution index η_c. Default 15.
    pub crossover_eta: f64,
    /// Probability that a pair of parents is crossed. Default 0.9.
    pub crossover_probability: f64,
    /// Polynomial mutation distribution index η_m. Default 20.
    pub mutation_eta: f64,
    /// Per-gene mutation probability in a mutated child (nine children in ten are, as with
    /// pymoo's `PM`); `None` is 1/n for n numbers in a point. Default `None`.
    pub mutation_probability: Option<f64>,
    /// How the rest of the initial population (after `initial`) is drawn. Default random.
    pub initialization: Initialization,
    /// Designs to start from (flattened points); they count towards the population.
    pub initial: Vec<Vec<f64>>,
    /// Reference point of the reported hypervolume; `None`: the initial feasible population's worst
    /// value in each objective plus a tenth of its range, chosen once and kept in the checkpoint.
    pub hypervolume_reference: Option<Vec<f64>>,
}

impl Default for Nsga2Config {
    fn default() -> Self {
        Self {
            population: 100,
            seed: 1,
            termination: Termination { generations: Some(100), ..Termination::default() },
            crossover_eta: 15.0,
            crossover_probability: 0.9,
            mutation_eta: 20.0,
            mutation_probability: None,
            initialization: Initialization::Random,
            initial: vec![],
            hypervolume_reference: None,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Initialization {
    #[default]
    Random,
    LatinHypercube,
}

/// Stopping criteria; at least one must be set. Counters are totals over resumed runs.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Termination {
    /// Stop after this many generations (the initial population is generation 1).
    pub generations: Option<usize>,
    /// Stop once this many evaluations are done (checked after each generation).
    pub evaluations: Option<usize>,
    /// Stop once this much wall-clock time has passed (checked after each generation).
    pub time_limit_seconds: Option<f64>,
    pub stall: Option<Stall>,
}

/// Stop when the hypervolume has gained at most `tolerance` over the last `generations`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stall {
    pub generations: usize,
    pub tolerance: f64,
}

/// A design with its evaluation and its standing in the population.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Individual {
    pub x: Vec<f64>,
    pub objectives: Vec<f64>,
    pub constraints: Vec<f64>,
    /// Σ max(g, 0) over the constraints; 0 is feasible, `f64::MAX` a failed evaluation.
    pub violation: f64,
    /// Why the evaluation failed; its objectives and constraints are then `f64::MAX`.
    pub failure: Option<String>,
    /// Non-dominated rank under constrained domination (0 = first front).
    pub rank: usize,
    /// Crowding distance in its front; `f64::MAX` for a front's extremes.
    pub crowding: f64,
}

/// What the callback sees after each generation.
pub struct Generation<'a> {
    pub generation: usize,
    pub evaluations: usize,
    pub population: &'a [Individual],
    /// The first front (rank 0): feasible designs if there are any.
    pub front: Vec<&'a Individual>,
    /// Hypervolume of the feasible first front against the run's reference point.
    pub hypervolume: f64,
    pub elapsed: Duration,
    state: &'a Checkpoint,
}

impl Generation<'_> {
    /// The state after this generation, to store and later [`resume`] from.
    pub fn checkpoint(&self) -> Checkpoint {
        self.state.clone()
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Control {
    Continue,
    Stop,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    Generations,
    Evaluations,
    TimeLimit,
    Stall,
    Callback,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunResult {
    /// The final first front (rank 0).
    pub front: Vec<Individual>,
    pub population: Vec<Individual>,
    pub hypervolume_history: Vec<f64>,
    pub failures: Vec<Failure>,
    pub evaluations: usize,
    pub generations: usize,
    pub stopped_by: StopReason,
    pub checkpoint: Checkpoint,
}

/// Checks `config` against `problem` as [`optimize`] would before its first evaluation:
/// variables, population, operators, termination, reference point and initial designs.
pub fn check<P: Problem>(problem: &P, config: &Nsga2Config) -> Result<(), Error> {
    Engine::new(problem, config).map(|_| ()).map_err(Error::from_text)
}

/// Runs NSGA-II on `problem`, calling `on_generation` after every generation (the initial
/// population first). `Err` only for an invalid configuration or problem, naming the field.
pub fn optimize<P: Problem>(
    problem: &P,
    config: &Nsga2Config,
    on_generation: impl FnMut(&Generation) -> Control,
) -> Result<RunResult, Error> {
    let started = Instant::now();
    let mut engine = Engine::new(problem, config).map_err(Error::from_text)?;
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let points = engine.initial_points(config, &mut rng);
    let mut failures = vec![];
    let evaluated = engine.evaluate(points, 1, &mut failures);
    let mut state = Checkpoint {
        version: CHECKPOINT_VERSION,
        problem: problem.fingerprint(),
        config: config.clone(),
        generation: 1,
        evaluations: evaluated.len(),
        population: vec![],
        rng,
        hypervolume_reference: config.hypervolume_reference.clone(),
        hypervolume_history: vec![],
        failures,
        elapsed_seconds: 0.0,
    };
    state.population = engine.survival.select(evaluated, config.population, &mut state.rng);
    record_hypervolume(&mut state);
    engine.run(state, &config.termination, started, true, on_generation).map_err(Error::from_text)
}

/// Continues a run from `checkpoint` (of the same problem) until `termination`, which replaces
/// the stored one (e.g. more generations). Stopping after generation k and resuming gives exactly
/// the run that was never stopped.
pub fn resume<P: Problem>(
    problem: &P,
    checkpoint: Checkpoint,
    termination: Termination,
    on_generation: impl FnMut(&Generation) -> Control,
) -> Result<RunResult, Error> {
    resume_checked(problem, checkpoint, termination, on_generation).map_err(Error::from_text)
}

fn resume_checked<P: Problem>(
    problem: &P,
    checkpoint: Checkpoint,
    termination: Termination,
    on_generation: impl FnMut(&Generation) -> Control,
) -> Result<RunResult, String> {
    let started = Instant::now();
    if checkpoint.version != CHECKPOINT_VERSION {
        return Err(format!(
            "checkpoint.version: this checkpoint has layout version {}, this beamopt reads \
             version {CHECKPOINT_VERSION} only (start the run again)",
            checkpoint.version
        ));
    }
    if let (Some(stored), Some(current)) = (&checkpoint.problem, problem.fingerprint()) {
        if *stored != current {
            return Err(format!(
                "checkpoint.problem: the checkpoint belongs to another problem (fingerprint \
                 {stored}, this problem's is {current}): resume with the problem document it was \
                 made from"
            ));
        }
    }
    let mut config = checkpoint.config.clone();
    config.termination = termination.clone();
    config.initial.clear(); // already part of the population
    let mut engine = Engine::new(problem, &config)?;
    let (width, objectives) = (engine.layout.width(), problem.objective_count());
    if checkpoint.population.len() != config.population {
        return Err(format!(
            "checkpoint.population: expected {} individuals, got {}",
            config.population,
            checkpoint.population.len()
        ));
    }
    for (i, individual) in checkpoint.population.iter().enumerate() {
        if individual.x.len() != width || individual.objectives.len() != objectives {
            return Err(format!(
                "checkpoint.population[{i}]: expected {width} numbers and {objectives} objectives, got {} and {}",
                individual.x.len(),
                individual.objectives.len()
            ));
        }
    }
    let mut state = checkpoint;
    state.config.termination = termination.clone();
    engine.run(state, &termination, started, false, on_generation)
}

/// Rounds of mating spent trying to make children unlike any parent or earlier child.
const MAX_MATING_ROUNDS: usize = 10;

fn bit_pattern(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

/// Objective and constraint values of a failed evaluation (finite, so checkpoints stay JSON).
const FAILED: f64 = f64::MAX;

struct Engine<'p, P: Problem> {
    problem: &'p P,
    layout: Layout,
    survival: Survival,
    mutation_probability: f64,
    /// Gene buffers of the two parents being crossed.
    genes: [Vec<f64>; 2],
}

impl<'p, P: Problem> Engine<'p, P> {
    fn new(problem: &'p P, config: &Nsga2Config) -> Result<Self, String> {
        let layout = Layout::new(problem.variables())?;
        validate(config, &layout, problem.objective_count())?;
        let width = layout.width();
        Ok(Self {
            problem,
            mutation_probability: config.mutation_probability.unwrap_or(1.0 / width.max(1) as f64),
            layout,
            survival: Survival::default(),
            genes: [vec![0.0; width], vec![0.0; width]],
        })
    }

    /// The supplied designs, then random or Latin-hypercube ones up to the population size.
    fn initial_points(&self, config: &Nsga2Config, rng: &mut ChaCha8Rng) -> Vec<Vec<f64>> {
        let missing = config.population - config.initial.len();
        let mut genomes = match config.initialization {
            Initialization::LatinHypercube => self.layout.latin_hypercube(missing, rng),
            Initialization::Random => (0..missing)
                .map(|_| {
                    let mut genes = vec![0.0; self.layout.width()];
                    self.layout.random_genes(rng, &mut genes);
                    genes
                })
                .collect(),
        };
        let mut points = config.initial.clone();
        for genes in &mut genomes {
            let mut x = vec![0.0; self.layout.width()];
            self.layout.to_point(genes, &mut x);
            points.push(x);
        }
        points
    }

    fn run(
        &mut self,
        mut state: Checkpoint,
        termination: &Termination,
        started: Instant,
        announce_current: bool,
        mut on_generation: impl FnMut(&Generation) -> Control,
    ) -> Result<RunResult, String> {
        let before = state.elapsed_seconds;
        let elapsed = || Duration::from_secs_f64(before) + started.elapsed();
        let mut announce = announce_current;
        let stopped_by = loop {
            if announce {
                state.elapsed_seconds = elapsed().as_secs_f64();
                let view = Generation {
                    generation: state.generation,
                    evaluations: state.evaluations,
                    population: &state.population,
                    front: state.population.iter().filter(|i| i.rank == 0).collect(),
                    hypervolume: state.hypervolume_history.last().copied().unwrap_or(0.0),
                    elapsed: elapsed(),
                    state: &state,
                };
                if on_generation(&view) == Control::Stop {
                    break StopReason::Callback;
                }
            }
            announce = true;
            if let Some(reason) = reached(termination, &state, elapsed()) {
                break reason;
            }
            self.next_generation(&mut state);
        };
        state.elapsed_seconds = elapsed().as_secs_f64();
        Ok(RunResult {
            front: state.population.iter().filter(|i| i.rank == 0).cloned().collect(),
            population: state.population.clone(),
            hypervolume_history: state.hypervolume_history.clone(),
            failures: state.failures.clone(),
            evaluations: state.evaluations,
            generations: state.generation,
            stopped_by,
            checkpoint: state,
        })
    }

    fn next_generation(&mut self, state: &mut Checkpoint) {
        let config = &state.config;
        let size = config.population;
        // Like pymoo, children identical to a parent or an earlier child are discarded and
        // mating continues, for at most `MAX_MATING_ROUNDS` rounds (then copies are accepted).
        let mut seen: HashSet<Vec<u64>> =
            state.population.iter().map(|i| bit_pattern(&i.x)).collect();
        let mut children = Vec::with_capacity(size);
        let [a, b] = &mut self.genes;
        for round in 1.. {
            if children.len() >= size {
                break;
            }
            let parents = tournament(&state.population, size.div_ceil(2) * 2, &mut state.rng);
            for pair in parents.chunks_exact(2) {
                if children.len() >= size {
                    break;
                }
                self.layout.to_genes(&state.population[pair[0]].x, a);
                self.layout.to_genes(&state.population[pair[1]].x, b);
                let (lower, upper) = (&self.layout.lower, &self.layout.upper);
                sbx(
                    a,
                    b,
                    lower,
                    upper,
                    config.crossover_eta,
                    config.crossover_probability,
                    &mut state.rng,
                );
                for genes in [&mut *a, &mut *b] {
                    polynomial_mutation(
                        genes,
                        lower,
                        upper,
                        config.mutation_eta,
                        MUTATED_CHILDREN,
                        self.mutation_probability,
                        &mut state.rng,
                    );
                    let mut x = vec![0.0; genes.len()];
                    self.layout.to_point(genes, &mut x);
                    let fresh = seen.insert(bit_pattern(&x));
                    if children.len() < size && (fresh || round >= MAX_MATING_ROUNDS) {
                        children.push(x);
                    }
                }
            }
        }
        let generation = state.generation + 1;
        state.evaluations += children.len();
        let offspring = self.evaluate(children, generation, &mut state.failures);
        let mut candidates = std::mem::take(&mut state.population);
        candidates.extend(offspring);
        state.population = self.survival.select(candidates, size, &mut state.rng);
        state.generation = generation;
        record_hypervolume(state);
    }

    /// Evaluates in parallel; results keep the order of `points`, whatever the thread count.
    fn evaluate(
        &self,
        points: Vec<Vec<f64>>,
        generation: usize,
        failures: &mut Vec<Failure>,
    ) -> Vec<Individual> {
        let problem = self.problem;
        let results: Vec<Result<Evaluation, String>> = points
            .par_iter()
            .map(|x| {
                catch_unwind(AssertUnwindSafe(|| problem.evaluate(x)))
                    .unwrap_or_else(|_| Err("the evaluation panicked".to_string()))
            })
            .collect();
        points
            .into_iter()
            .zip(results)
            .map(|(x, result)| {
                let checked = result.and_then(|e| self.check_evaluation(e));
                match checked {
                    Ok(Evaluation { objectives, constraints }) => {
                        let violation =
                            constraints.iter().map(|g| g.max(0.0)).sum::<f64>().min(FAILED);
                        Individual {
                            x,
                            objectives,
                            constraints,
                            violation,
                            failure: None,
                            rank: 0,
                            crowding: 0.0,
                        }
                    }
                    Err(reason) => {
                        failures.push(Failure { generation, x: x.clone(), reason: reason.clone() });
                        Individual {
                            x,
                            objectives: vec![FAILED; problem.objective_count()],
                            constraints: vec![FAILED; problem.constraint_count()],
                            violation: FAILED,
                            failure: Some(reason),
                            rank: 0,
                            crowding: 0.0,
                        }
                    }
                }
            })
            .collect()
    }

    fn check_evaluation(&self, e: Evaluation) -> Result<Evaluation, String> {
        let (m, c) = (self.problem.objective_count(), self.problem.constraint_count());
        if e.objectives.len() != m || e.constraints.len() != c {
            return Err(format!(
                "expected {m} objectives and {c} constraints, got {} and {}",
                e.objectives.len(),
                e.constraints.len()
            ));
        }
        if let Some(k) = e.objectives.iter().position(|v| !v.is_finite()) {
            return Err(format!("objective {k} is not finite ({})", e.objectives[k]));
        }
        if let Some(k) = e.constraints.iter().position(|v| !v.is_finite()) {
            return Err(format!("constraint {k} is not finite ({})", e.constraints[k]));
        }
        Ok(e)
    }
}

fn validate(config: &Nsga2Config, layout: &Layout, objectives: usize) -> Result<(), String> {
    if objectives == 0 {
        return Err("problem: needs at least one objective".into());
    }
    if config.population < 4 {
        return Err(format!("algorithm.population: must be at least 4, got {}", config.population));
    }
    let index = |name: &str, v: f64| {
        if v.is_finite() && v >= 0.0 {
            Ok(())
        } else {
            Err(format!("algorithm.{name}: must be a finite number ≥ 0, got {v}"))
        }
    };
    let probability = |name: &str, v: f64| {
        if (0.0..=1.0).contains(&v) {
            Ok(())
        } else {
            Err(format!("algorithm.{name}: must be in [0, 1], got {v}"))
        }
    };
    index("crossover_eta", config.crossover_eta)?;
    index("mutation_eta", config.mutation_eta)?;
    probability("crossover_probability", config.crossover_probability)?;
    if let Some(p) = config.mutation_probability {
        probability("mutation_probability", p)?;
    }
    let t = &config.termination;
    if t.generations.is_none()
        && t.evaluations.is_none()
        && t.time_limit_seconds.is_none()
        && t.stall.is_none()
    {
        return Err("algorithm.termination: set at least one of generations, evaluations, time_limit_seconds, stall".into());
    }
    if t.generations == Some(0) {
        return Err("algorithm.termination.generations: must be at least 1".into());
    }
    if let Some(s) = t.time_limit_seconds {
        if !(s.is_finite() && s > 0.0) {
            return Err(format!(
                "algorithm.termination.time_limit_seconds: must be positive, got {s}"
            ));
        }
    }
    if let Some(stall) = &t.stall {
        if stall.generations == 0 {
            return Err("algorithm.termination.stall.generations: must be at least 1".into());
        }
        if !(stall.tolerance.is_finite() && stall.tolerance >= 0.0) {
            return Err(format!(
                "algorithm.termination.stall.tolerance: must be a finite number ≥ 0, got {}",
                stall.tolerance
            ));
        }
    }
    if let Some(reference) = &config.hypervolume_reference {
        if reference.len() != objectives || reference.iter().any(|v| !v.is_finite()) {
            return Err(format!(
                "algorithm.hypervolume_reference: expected {objectives} finite numbers, got {reference:?}"
            ));
        }
    }
    if config.initial.len() > config.population {
        return Err(format!(
            "algorithm.initial: {} designs, more than the population of {}",
            config.initial.len(),
            config.population
        ));
    }
    for (i, x) in config.initial.iter().enumerate() {
        layout.check_point(x, &format!("algorithm.initial[{i}]"))?;
    }
    Ok(())
}

fn reached(termination: &Termination, state: &Checkpoint, elapsed: Duration) -> Option<StopReason> {
    if termination.generations.is_some_and(|g| state.generation >= g) {
        return Some(StopReason::Generations);
    }
    if termination.evaluations.is_some_and(|e| state.evaluations >= e) {
        return Some(StopReason::Evaluations);
    }
    if termination.time_limit_seconds.is_some_and(|s| elapsed.as_secs_f64() >= s) {
        return Some(StopReason::TimeLimit);
    }
    if let Some(stall) = &termination.stall {
        let history = &state.hypervolume_history;
        if history.len() > stall.generations {
            let gain = history[history.len() - 1] - history[history.len() - 1 - stall.generations];
            if gain <= stall.tolerance {
                return Some(StopReason::Stall);
            }
        }
    }
    None
}

/// Appends the hypervolume of the feasible first front, choosing the reference point first if
/// the run has none yet.
fn record_hypervolume(state: &mut Checkpoint) {
    if state.hypervolume_reference.is_none() {
        state.hypervolume_reference = default_reference(&state.population);
    }
    let hypervolume = match &state.hypervolume_reference {
        Some(reference) => {
            let front: Vec<&[f64]> = state
                .population
                .iter()
                .filter(|i| i.rank == 0 && i.violation == 0.0)
                .map(|i| i.objectives.as_slice())
                .collect();
            hypervolume_of(&front, reference)
        }
        None => 0.0,
    };
    state.hypervolume_history.push(hypervolume);
}

/// The worst value of each objective plus a tenth of its range (or of its magnitude, or 1, when
/// the range is zero), over the feasible designs, else over every successful one.
fn default_reference(population: &[Individual]) -> Option<Vec<f64>> {
    let successful: Vec<&Individual> = population.iter().filter(|i| i.failure.is_none()).collect();
    let feasible: Vec<&Individual> =
        successful.iter().copied().filter(|i| i.violation == 0.0).collect();
    let pool = if feasible.is_empty() { successful } else { feasible };
    let width = pool.first()?.objectives.len();
    Some(
        (0..width)
            .map(|m| {
                let (lo, hi) =
                    pool.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), i| {
                        (lo.min(i.objectives[m]), hi.max(i.objectives[m]))
                    });
                let margin = if hi > lo { 0.1 * (hi - lo) } else { 0.1 * hi.abs().max(1.0) };
                hi + margin
            })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::problems::{TestProblem, Zdt1};

    fn config(generations: usize) -> Nsga2Config {
        Nsga2Config {
            population: 20,
            termination: Termination { generations: Some(generations), ..Default::default() },
            ..Default::default()
        }
    }

    #[test]
    fn invalid_configurations_name_the_field() {
        let p = Zdt1::new(3).unwrap();
        let run = |c: Nsga2Config| optimize(&p, &c, |_| Control::Continue).unwrap_err().to_string();
        assert_eq!(
            run(Nsga2Config { population: 3, ..config(2) }),
            "algorithm.population: must be at least 4, got 3"
        );
        let bad_width =
            Nsga2Config { initial: vec![vec![0.5; 3], vec![0.5; 3], vec![0.5; 2]], ..config(2) };
        assert_eq!(run(bad_width), "algorithm.initial[2]: expected 3 numbers, got 2");
        let out_of_bounds = Nsga2Config { initial: vec![vec![0.5, 2.0, 0.0]], ..config(2) };
        assert!(
            run(out_of_bounds).starts_with("algorithm.initial[0][1]: 'x2' = 2 is outside [0, 1]")
        );
        let no_stop = Nsga2Config { termination: Termination::default(), ..config(2) };
        assert!(run(no_stop).starts_with("algorithm.termination:"));
        let eta = Nsga2Config { crossover_eta: f64::NAN, ..config(2) };
        assert!(run(eta).starts_with("algorithm.crossover_eta:"));
        let json = r#"{"population": 10, "crossover": 3}"#;
        assert!(serde_json::from_str::<Nsga2Config>(json)
            .unwrap_err()
            .to_string()
            .contains("unknown field `crossover`"));
    }

    #[test]
    fn supplied_designs_start_the_run() {
        let p = Zdt1::new(3).unwrap();
        let optimal = vec![0.25, 0.0, 0.0];
        let c = Nsga2Config { initial: vec![optimal.clone()], ..config(1) };
        let result = optimize(&p, &c, |_| Control::Continue).unwrap();
        assert_eq!(result.evaluations, 20);
        assert!(
            result.front.iter().any(|i| i.x == optimal),
            "an optimal seed survives in the front"
        );
    }

    #[test]
    fn terminations_and_callback() {
        let p = Zdt1::new(5).unwrap();
        let by_evaluations = Nsga2Config {
            termination: Termination { evaluations: Some(70), ..Default::default() },
            ..config(1)
        };
        let r = optimize(&p, &by_evaluations, |_| Control::Continue).unwrap();
        assert_eq!((r.stopped_by, r.evaluations, r.generations), (StopReason::Evaluations, 80, 4));
        let mut seen = vec![];
        let r = optimize(&p, &config(50), |g| {
            seen.push((g.generation, g.evaluations, g.hypervolume));
            if g.generation == 3 {
                Control::Stop
            } else {
                Control::Continue
            }
        })
        .unwrap();
        assert_eq!(r.stopped_by, StopReason::Callback);
        assert_eq!(seen.iter().map(|s| s.0).collect::<Vec<_>>(), vec![1, 2, 3]);
        assert_eq!(r.hypervolume_history, seen.iter().map(|s| s.2).collect::<Vec<_>>());
        let stall = Nsga2Config {
            termination: Termination {
                stall: Some(Stall { generations: 2, tolerance: 1e9 }),
                ..Default::default()
            },
            ..config(1)
        };
        let r = optimize(&p, &stall, |_| Control::Continue).unwrap();
        assert_eq!((r.stopped_by, r.generations), (StopReason::Stall, 3));
        let timed = Nsga2Config {
            termination: Termination { time_limit_seconds: Some(1e-9), ..Default::default() },
            ..config(1)
        };
        assert_eq!(
            optimize(&p, &timed, |_| Control::Continue).unwrap().stopped_by,
            StopReason::TimeLimit
        );
    }

    /// Panics only for its third point; quietly, so as not to flood the test log.
    struct Fragile;
    impl Problem for Fragile {
        fn variables(&self) -> &[crate::optim::Variable] {
            &[]
        }
        fn objective_count(&self) -> usize {
            1
        }
        fn evaluate(&self, x: &[f64]) -> Result<Evaluation, String> {
            if x[0] == 2.0 {
                std::panic::resume_unwind(Box::new("a solver bug"));
            }
            Ok(Evaluation { objectives: vec![x[0]], constraints: vec![] })
        }
    }

    #[test]
    fn a_panicking_evaluation_is_a_failure() {
        let problem = Fragile;
        let engine = Engine::new(&problem, &config(1)).unwrap();
        let mut failures = vec![];
        let points = (0..4).map(|i| vec![i as f64]).collect();
        let evaluated = engine.evaluate(points, 1, &mut failures);
        assert_eq!(
            failures,
            vec![Failure { generation: 1, x: vec![2.0], reason: "the evaluation panicked".into() }]
        );
        assert_eq!(evaluated[2].violation, FAILED);
        assert_eq!(evaluated[3].objectives, vec![3.0]);
    }

    #[test]
    fn hypervolume_never_drops_much_and_approaches_the_exact_value() {
        let p = Zdt1::new(30).unwrap();
        let c = Nsga2Config {
            population: 100,
            hypervolume_reference: Some(vec![1.1, 1.1]),
            termination: Termination { generations: Some(200), ..Default::default() },
            ..Default::default()
        };
        let r = optimize(&p, &c, |_| Control::Continue).unwrap();
        let exact = p.exact_hypervolume(&[1.1, 1.1]).unwrap();
        let last = *r.hypervolume_history.last().unwrap();
        assert!(last > exact - 0.03 && last < exact, "hypervolume {last}, exact {exact}");
        // Survival keeps the first front's extremes and thins its crowded middle, so the
        // hypervolume may dip between generations: by at most 8.6e-4 here (seed 1, measured),
        // a thousandth of the total.
        let worst_drop =
            r.hypervolume_history.windows(2).map(|w| w[0] - w[1]).fold(0.0f64, f64::max);
        assert!(worst_drop < 2e-3 * exact, "the hypervolume dropped by {worst_drop}");
    }
}
