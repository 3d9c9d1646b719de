//! The settings of an NSGA-II run: population, operators, termination, initial designs and the
//! hypervolume reference, with their validation (errors name the document's field).

use serde::{Deserialize, Serialize};

use super::error::Error;
use super::operators::Layout;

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

/// Checks `config` against the problem's variable layout and objective count.
pub(crate) fn validate(
    config: &Nsga2Config,
    layout: &Layout,
    objectives: usize,
) -> Result<(), Error> {
    if objectives == 0 {
        return Err(Error::invalid("problem", "needs at least one objective"));
    }
    if config.population < 4 {
        return Err(Error::invalid(
            "algorithm.population",
            format!("must be at least 4, got {}", config.population),
        ));
    }
    let index = |name: &str, v: f64| {
        if v.is_finite() && v >= 0.0 {
            Ok(())
        } else {
            Err(Error::invalid(
                format!("algorithm.{name}"),
                format!("must be a finite number ≥ 0, got {v}"),
            ))
        }
    };
    let probability = |name: &str, v: f64| {
        if (0.0..=1.0).contains(&v) {
            Ok(())
        } else {
            Err(Error::invalid(format!("algorithm.{name}"), format!("must be in [0, 1], got {v}")))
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
        return Err(Error::invalid(
            "algorithm.termination",
            "set at least one of generations, evaluations, time_limit_seconds, stall",
        ));
    }
    if t.generations == Some(0) {
        return Err(Error::invalid("algorithm.termination.generations", "must be at least 1"));
    }
    if let Some(s) = t.time_limit_seconds {
        if !(s.is_finite() && s > 0.0) {
            return Err(Error::invalid(
                "algorithm.termination.time_limit_seconds",
                format!("must be positive, got {s}"),
            ));
        }
    }
    if let Some(stall) = &t.stall {
        if stall.generations == 0 {
            return Err(Error::invalid(
                "algorithm.termination.stall.generations",
                "must be at least 1",
            ));
        }
        if !(stall.tolerance.is_finite() && stall.tolerance >= 0.0) {
            return Err(Error::invalid(
                "algorithm.termination.stall.tolerance",
                format!("must be a finite number ≥ 0, got {}", stall.tolerance),
            ));
        }
    }
    if let Some(reference) = &config.hypervolume_reference {
        if reference.len() != objectives || reference.iter().any(|v| !v.is_finite()) {
            return Err(Error::invalid(
                "algorithm.hypervolume_reference",
                format!("expected {objectives} finite numbers, got {reference:?}"),
            ));
        }
    }
    if config.initial.len() > config.population {
        return Err(Error::invalid(
            "algorithm.initial",
            format!(
                "{} designs, more than the population of {}",
                config.initial.len(),
                config.population
            ),
        ));
    }
    for (i, x) in config.initial.iter().enumerate() {
        layout.check_point(x, &format!("algorithm.initial[{i}]"))?;
    }
    Ok(())
}
