//! NSGA-II (Deb et al. 2002), real-coded: a run that advances one generation per
//! [`Run::step`], its checkpoints, and the [`optimize`] / [`resume`] loops built on it.
//!
//! One generation: binary tournament → SBX → polynomial mutation (of 90% of the children, as in
//! pymoo) → parallel evaluation → (μ+λ) survival by constrained non-dominated rank and crowding
//! (crowding ties broken at random). Every random draw happens here, on the calling thread, in a
//! fixed order; rayon only evaluates, and results are collected in order, so a seed gives the same
//! run whatever the number of threads. A cancelled generation is abandoned whole (the random
//! generator put back), so its state is the last complete generation and resuming from it gives
//! the run that was never interrupted.

use std::collections::HashSet;
use std::time::{Duration, Instant};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::checkpoint::{Checkpoint, Failure, CHECKPOINT_VERSION};
use super::config::{validate, Initialization, Nsga2Config, Termination};
use super::error::Error;
use super::operators::{polynomial_mutation, sbx, Layout, MUTATED_CHILDREN};
use super::population::{self, Individual};
use super::problem::Problem;
use super::survival::{tournament, Survival};
use super::termination::{reached, record_hypervolume, StopReason};
use crate::cancel::CancelToken;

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

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunResult {
    /// The final first front (rank 0).
    pub front: Vec<Individual>,
    pub population: Vec<Individual>,
    pub hypervolume_history: Vec<f64>,
    /// The first [`KEPT_FAILURES`](super::population::KEPT_FAILURES) failed evaluations.
    pub failures: Vec<Failure>,
    /// Failed evaluations in all.
    pub failed_evaluations: usize,
    pub evaluations: usize,
    pub generations: usize,
    pub stopped_by: StopReason,
    pub checkpoint: Checkpoint,
}

/// Checks `config` against `problem` as [`optimize`] would before its first evaluation:
/// variables, population, operators, termination, reference point and initial designs.
pub fn check<P: Problem>(problem: &P, config: &Nsga2Config) -> Result<(), Error> {
    Run::new(problem, config).map(|_| ())
}

/// Runs NSGA-II on `problem`, calling `on_generation` after every generation (the initial
/// population first). `Err` only for an invalid configuration or problem, naming the field.
pub fn optimize<P: Problem>(
    problem: &P,
    config: &Nsga2Config,
    on_generation: impl FnMut(&Generation) -> Control,
) -> Result<RunResult, Error> {
    Ok(Run::new(problem, config)?.observe(on_generation))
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
    Ok(Run::from_checkpoint(problem, checkpoint, termination)?.observe(on_generation))
}

/// What one [`Run::step`] did.
pub enum Step<'a> {
    /// A generation was made (or, first, the initial population evaluated).
    Generation(Generation<'a>),
    /// The run is over: a termination criterion was met, or it was cancelled.
    Stopped(StopReason),
}

/// A run of NSGA-II, advanced one generation at a time by [`step`](Self::step); its
/// [`checkpoint`](Self::checkpoint) after any step resumes it exactly.
pub struct Run<'p, P: Problem> {
    problem: &'p P,
    layout: Layout,
    survival: Survival,
    mutation_probability: f64,
    /// Gene buffers of the two parents being crossed.
    genes: [Vec<f64>; 2],
    state: Checkpoint,
    termination: Termination,
    /// Points of a fresh run's initial population, until its first step evaluates them.
    initial: Option<Vec<Vec<f64>>>,
    cancel: CancelToken,
    started: Instant,
    /// Wall-clock time of the runs that led to the checkpoint this run started from.
    elapsed_before: f64,
}

impl<'p, P: Problem> Run<'p, P> {
    /// A fresh run of `config` on `problem`, validated in full; nothing is evaluated until the
    /// first [`step`](Self::step).
    pub fn new(problem: &'p P, config: &Nsga2Config) -> Result<Self, Error> {
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let mut run = Self::unstarted(
            problem,
            config,
            Checkpoint {
                version: CHECKPOINT_VERSION,
                problem: problem.fingerprint(),
                config: config.clone(),
                generation: 0,
                evaluations: 0,
                population: vec![],
                rng: rng.clone(),
                hypervolume_reference: config.hypervolume_reference.clone(),
                hypervolume_history: vec![],
                failures: vec![],
                failed_evaluations: 0,
                elapsed_seconds: 0.0,
            },
        )?;
        run.initial = Some(run.initial_points(config, &mut rng));
        run.state.rng = rng;
        Ok(run)
    }

    /// Continues from `checkpoint` (of the same problem) until `termination`, which replaces
    /// the stored one. The checkpoint is checked against the problem: layout version, the
    /// problem's fingerprint, population size and widths.
    pub fn from_checkpoint(
        problem: &'p P,
        checkpoint: Checkpoint,
        termination: Termination,
    ) -> Result<Self, Error> {
        check_checkpoint(problem, &checkpoint)?;
        let mut config = checkpoint.config.clone();
        config.termination = termination.clone();
        config.initial.clear(); // already part of the population
        let mut state = checkpoint;
        state.config.termination = termination;
        // Checkpoints written before the count kept every failure.
        state.failed_evaluations = state.failed_evaluations.max(state.failures.len());
        let run = Self::unstarted(problem, &config, state)?;
        let (width, objectives) = (run.layout.width(), problem.objective_count());
        if run.state.population.len() != config.population {
            return Err(Error::invalid(
                "checkpoint.population",
                format!(
                    "expected {} individuals, got {}",
                    config.population,
                    run.state.population.len()
                ),
            ));
        }
        for (i, individual) in run.state.population.iter().enumerate() {
            if individual.x.len() != width || individual.objectives.len() != objectives {
                return Err(Error::invalid(
                    format!("checkpoint.population[{i}]"),
                    format!(
                        "expected {width} numbers and {objectives} \
                     objectives, got {} and {}",
                        individual.x.len(),
                        individual.objectives.len()
                    ),
                ));
            }
        }
        Ok(run)
    }

    /// Stops the run at its next check once `cancel` is raised: between evaluations, and (for a
    /// problem that passes it on, as beamopt's design problems do) inside an evaluation.
    pub fn with_cancel(mut self, cancel: CancelToken) -> Self {
        self.cancel = cancel;
        self
    }

    /// Makes the next generation (first the initial population), or says why the run is over.
    /// Once it has said so, it says so again.
    pub fn step(&mut self) -> Step<'_> {
        if self.cancel.is_cancelled() {
            return Step::Stopped(StopReason::Cancelled);
        }
        if let Some(points) = self.initial.take() {
            if !self.evaluate_initial(points) {
                return Step::Stopped(StopReason::Cancelled);
            }
        } else {
            if let Some(reason) = reached(&self.termination, &self.state, self.elapsed()) {
                return Step::Stopped(reason);
            }
            if !self.next_generation() {
                return Step::Stopped(StopReason::Cancelled);
            }
        }
        self.state.elapsed_seconds = self.elapsed().as_secs_f64();
        Step::Generation(self.view())
    }

    /// The state after the last complete generation (generation 0, empty, before a fresh run's
    /// first step).
    pub fn checkpoint(&self) -> &Checkpoint {
        &self.state
    }

    /// Steps until the run stops or `on_generation` says stop, then [`finish`](Self::finish)es.
    pub fn observe(mut self, mut on_generation: impl FnMut(&Generation) -> Control) -> RunResult {
        let stopped_by = loop {
            match self.step() {
                Step::Stopped(reason) => break reason,
                Step::Generation(generation) => {
                    if on_generation(&generation) == Control::Stop {
                        break StopReason::Callback;
                    }
                }
            }
        };
        self.finish(stopped_by)
    }

    /// The result of the run as it stands.
    pub fn finish(mut self, stopped_by: StopReason) -> RunResult {
        self.state.elapsed_seconds = self.elapsed().as_secs_f64();
        let state = self.state;
        RunResult {
            front: state.population.iter().filter(|i| i.rank == 0).cloned().collect(),
            population: state.population.clone(),
            hypervolume_history: state.hypervolume_history.clone(),
            failures: state.failures.clone(),
            failed_evaluations: state.failed_evaluations,
            evaluations: state.evaluations,
            generations: state.generation,
            stopped_by,
            checkpoint: state,
        }
    }

    fn unstarted(problem: &'p P, config: &Nsga2Config, state: Checkpoint) -> Result<Self, Error> {
        let layout = Layout::new(problem.variables())?;
        validate(config, &layout, problem.objective_count())?;
        let width = layout.width();
        Ok(Self {
            problem,
            mutation_probability: config.mutation_probability.unwrap_or(1.0 / width.max(1) as f64),
            layout,
            survival: Survival::default(),
            genes: [vec![0.0; width], vec![0.0; width]],
            termination: config.termination.clone(),
            elapsed_before: state.elapsed_seconds,
            state,
            initial: None,
            cancel: CancelToken::default(),
            started: Instant::now(),
        })
    }

    fn elapsed(&self) -> Duration {
        Duration::from_secs_f64(self.elapsed_before) + self.started.elapsed()
    }

    fn view(&self) -> Generation<'_> {
        let state = &self.state;
        Generation {
            generation: state.generation,
            evaluations: state.evaluations,
            population: &state.population,
            front: state.population.iter().filter(|i| i.rank == 0).collect(),
            hypervolume: state.hypervolume_history.last().copied().unwrap_or(0.0),
            elapsed: self.elapsed(),
            state,
        }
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

    /// Generation 1; `false` (and the points kept for a later step) when cancelled.
    fn evaluate_initial(&mut self, points: Vec<Vec<f64>>) -> bool {
        let mut state = self.state.clone();
        let Some(evaluated) =
            population::evaluate(self.problem, points.clone(), 1, &self.cancel, &mut state)
        else {
            self.initial = Some(points);
            return false;
        };
        state.generation = 1;
        state.evaluations = evaluated.len();
        let size = state.config.population;
        state.population = self.survival.select(evaluated, size, &mut state.rng);
        record_hypervolume(&mut state);
        self.state = state;
        true
    }

    /// Mating, evaluation and survival of one generation; `false` (the state untouched) when
    /// cancelled.
    fn next_generation(&mut self) -> bool {
        let rng_before = self.state.rng.clone();
        let children = self.mate();
        let generation = self.state.generation + 1;
        let failures_before = (self.state.failures.len(), self.state.failed_evaluations);
        let evaluated =
            population::evaluate(self.problem, children, generation, &self.cancel, &mut self.state);
        let Some(offspring) = evaluated else {
            self.state.rng = rng_before;
            self.state.failures.truncate(failures_before.0);
            self.state.failed_evaluations = failures_before.1;
            return false;
        };
        let state = &mut self.state;
        state.evaluations += offspring.len();
        let size = state.config.population;
        let mut candidates = std::mem::take(&mut state.population);
        candidates.extend(offspring);
        state.population = self.survival.select(candidates, size, &mut state.rng);
        state.generation = generation;
        record_hypervolume(state);
        true
    }

    /// The children of one generation. Like pymoo, children identical to a parent or an earlier
    /// child are discarded and mating continues, for at most `MAX_MATING_ROUNDS` rounds (then
    /// copies are accepted).
    fn mate(&mut self) -> Vec<Vec<f64>> {
        let state = &mut self.state;
        let config = &state.config;
        let size = config.population;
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
        children
    }
}

/// The checks of a checkpoint that need no engine: layout version and the problem it belongs to.
fn check_checkpoint<P: Problem>(problem: &P, checkpoint: &Checkpoint) -> Result<(), Error> {
    if checkpoint.version != CHECKPOINT_VERSION {
        return Err(Error::invalid(
            "checkpoint.version",
            format!(
                "this checkpoint has layout version {}, this beamopt reads \
             version {CHECKPOINT_VERSION} only (start the run again)",
                checkpoint.version
            ),
        ));
    }
    if let (Some(stored), Some(current)) = (&checkpoint.problem, problem.fingerprint()) {
        if *stored != current {
            return Err(Error::invalid(
                "checkpoint.problem",
                format!(
                    "the checkpoint belongs to another problem (fingerprint \
                 {stored}, this problem's is {current}): resume with the problem document it was \
                 made from"
                ),
            ));
        }
    }
    Ok(())
}

/// Rounds of mating spent trying to make children unlike any parent or earlier child.
const MAX_MATING_ROUNDS: usize = 10;

fn bit_pattern(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::config::Stall;
    use crate::optim::population::{FAILED, KEPT_FAILURES};
    use crate::optim::problem::Evaluation;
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
        let mut state = Run::new(&problem, &config(1)).unwrap().checkpoint().clone();
        let points = (0..4).map(|i| vec![i as f64]).collect();
        let evaluated =
            population::evaluate(&problem, points, 1, &CancelToken::default(), &mut state)
                .expect("not cancelled");
        assert_eq!(
            state.failures,
            vec![Failure { generation: 1, x: vec![2.0], reason: "the evaluation panicked".into() }]
        );
        assert_eq!(state.failed_evaluations, 1);
        assert_eq!(evaluated[2].violation, FAILED);
        assert_eq!(evaluated[3].objectives, vec![3.0]);
    }

    /// Zdt1 whose evaluations fail for x₀ < 0.9, and which raises a token at its n-th call.
    struct Failing {
        inner: Zdt1,
        calls: std::sync::atomic::AtomicUsize,
        cancel_at: usize,
        token: CancelToken,
    }
    impl Failing {
        fn new(cancel_at: usize, token: CancelToken) -> Self {
            Self { inner: Zdt1::new(3).unwrap(), calls: Default::default(), cancel_at, token }
        }
    }
    impl Problem for Failing {
        fn variables(&self) -> &[crate::optim::Variable] {
            self.inner.variables()
        }
        fn objective_count(&self) -> usize {
            2
        }
        fn evaluate(&self, x: &[f64]) -> Result<Evaluation, String> {
            let call = self.calls.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
            if call == self.cancel_at {
                self.token.cancel();
            }
            if x[0] < 0.9 {
                return Err(format!("x0 = {} is too small", x[0]));
            }
            self.inner.evaluate(x)
        }
    }

    #[test]
    fn failures_are_counted_in_full_and_kept_up_to_a_bound() {
        let problem = Failing::new(usize::MAX, CancelToken::default());
        let r = optimize(&problem, &config(30), |_| Control::Continue).unwrap();
        assert!(r.failed_evaluations > KEPT_FAILURES, "{} failures", r.failed_evaluations);
        assert_eq!(r.failures.len(), KEPT_FAILURES);
        assert_eq!(r.checkpoint.failed_evaluations, r.failed_evaluations);
        assert!(
            r.failures.windows(2).all(|w| w[0].generation <= w[1].generation),
            "the first ones"
        );
    }

    #[test]
    fn stepping_is_the_same_run_as_optimize() {
        let p = Zdt1::new(5).unwrap();
        let whole = optimize(&p, &config(12), |_| Control::Continue).unwrap();
        let mut run = Run::new(&p, &config(12)).unwrap();
        assert_eq!(run.checkpoint().generation, 0, "nothing evaluated before the first step");
        let mut generations = vec![];
        let stopped = loop {
            match run.step() {
                Step::Generation(g) => generations.push(g.generation),
                Step::Stopped(reason) => break reason,
            }
        };
        assert_eq!(stopped, StopReason::Generations);
        assert_eq!(generations, (1..=12).collect::<Vec<_>>());
        assert!(matches!(run.step(), Step::Stopped(StopReason::Generations)), "stays stopped");
        let stepped = run.finish(stopped);
        assert_eq!(bits(&stepped.population), bits(&whole.population));
        assert_eq!(stepped.hypervolume_history, whole.hypervolume_history);
    }

    #[test]
    fn a_cancelled_generation_is_abandoned_and_resuming_gives_the_uninterrupted_run() {
        // The token is raised inside the 5th generation's evaluations (20 per generation).
        let token = CancelToken::new();
        let problem = Failing::new(4 * 20 + 7, token.clone());
        let r = Run::new(&problem, &config(8))
            .unwrap()
            .with_cancel(token)
            .observe(|_| Control::Continue);
        assert_eq!(r.stopped_by, StopReason::Cancelled);
        assert_eq!(
            (r.generations, r.evaluations),
            (4, 80),
            "the state of the last whole generation"
        );
        let never = Failing::new(usize::MAX, CancelToken::default());
        let resumed =
            resume(&never, r.checkpoint, config(8).termination, |_| Control::Continue).unwrap();
        let fresh = optimize(&never, &config(8), |_| Control::Continue).unwrap();
        assert_eq!(bits(&resumed.population), bits(&fresh.population));
        assert_eq!(resumed.failed_evaluations, fresh.failed_evaluations);
        assert_eq!(resumed.hypervolume_history, fresh.hypervolume_history);
    }

    #[test]
    fn a_token_raised_before_the_first_step_evaluates_nothing() {
        let p = Zdt1::new(3).unwrap();
        let token = CancelToken::new();
        token.cancel();
        let mut run = Run::new(&p, &config(3)).unwrap().with_cancel(token);
        assert!(matches!(run.step(), Step::Stopped(StopReason::Cancelled)));
        assert_eq!(run.checkpoint().evaluations, 0);
    }

    /// Zdt1 that keeps, as outputs, the sum of its objectives and its first variable.
    struct WithOutputs(Zdt1);
    impl Problem for WithOutputs {
        fn variables(&self) -> &[crate::optim::Variable] {
            self.0.variables()
        }
        fn objective_count(&self) -> usize {
            2
        }
        fn evaluate(&self, x: &[f64]) -> Result<Evaluation, String> {
            self.0.evaluate(x)
        }
        fn evaluate_with_outputs(
            &self,
            x: &[f64],
            _: &CancelToken,
        ) -> Result<(Evaluation, Vec<f64>), String> {
            let e = self.0.evaluate(x)?;
            let outputs = vec![e.objectives[0] + e.objectives[1], x[0]];
            Ok((e, outputs))
        }
    }

    #[test]
    fn outputs_follow_their_designs_through_survival_and_a_resumed_checkpoint() {
        let problem = WithOutputs(Zdt1::new(3).unwrap());
        let expected = |i: &Individual| vec![i.objectives[0] + i.objectives[1], i.x[0]];
        let stopped = optimize(&problem, &config(3), |_| Control::Continue).unwrap();
        assert!(stopped.population.iter().all(|i| i.outputs == expected(i)));
        // Through the checkpoint's JSON, as the service stores it.
        let text = serde_json::to_string(&stopped.checkpoint).unwrap();
        let checkpoint: Checkpoint = serde_json::from_str(&text).unwrap();
        let resumed =
            resume(&problem, checkpoint, config(6).termination, |_| Control::Continue).unwrap();
        let fresh = optimize(&problem, &config(6), |_| Control::Continue).unwrap();
        let with_outputs = |population: &[Individual]| -> Vec<Vec<u64>> {
            population.iter().map(|i| i.outputs.iter().map(|v| v.to_bits()).collect()).collect()
        };
        assert_eq!(with_outputs(&resumed.population), with_outputs(&fresh.population));
        assert!(resumed.front.iter().all(|i| i.outputs == expected(i)));
    }

    fn bits(population: &[Individual]) -> Vec<Vec<u64>> {
        population
            .iter()
            .map(|i| i.x.iter().chain(&i.objectives).map(|v| v.to_bits()).collect())
            .collect()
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
