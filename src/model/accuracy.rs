//! The accuracy study: what accuracy costs in time.
//!
//! Every discretisation × resolution × Newton tolerance of a [`Plan`] solves one [`Subject`] (a
//! beam, a scene and a shape target); each cell is compared with a reference and timed. The
//! reference is exact where one is known (the tip-load elastica, by RK4 shooting) and otherwise a
//! converged solution (cubic elements, many of them, a tight tolerance), whose own convergence is
//! reported against half its resolution. Errors are the tip's distance from the reference tip
//! over `L`, and the relative errors of `f_shape` and `f_work`. Time is the median wall-clock
//! time of one evaluation (solve plus objectives) over enough repetitions to fill a minimum time.
//! Rows that no other row beats in both tip error and time are marked Pareto-optimal.
//!
//! No I/O: the CLI (`beamopt study accuracy`) prints and plots the result.

use std::time::{Duration, Instant};

use serde::Serialize;

use crate::model::beam::Beam;
use crate::model::config::{Method, SolverConfig};
use crate::model::error::SolveError;
use crate::model::objectives::{self, Target};
use crate::model::reference::{CaseStudy, TipLoadElastica};
use crate::model::scene::Scene;
use crate::model::solve::solve;

/// Default number of points of the shape objective (model.md: N = 100).
pub const SHAPE_POINTS: usize = 100;

/// What to run: the grid of cells, how to time them and how to build the converged reference.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Each method with its resolutions (elements over the whole length), ascending.
    pub resolutions: Vec<(Method, Vec<usize>)>,
    /// Newton tolerances (rad), loosest first.
    pub tolerances: Vec<f64>,
    pub timing: Timing,
    pub reference: ReferenceSettings,
}

/// How long each cell is timed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    /// Repeat until at least this much time is spent on the cell...
    pub min_total: Duration,
    /// ...and at least this many times...
    pub min_repetitions: usize,
    /// ...but never more than this.
    pub max_repetitions: usize,
}

/// The converged reference: cubic elements at `elements`, checked against `check_elements`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReferenceSettings {
    pub elements: usize,
    pub check_elements: usize,
    pub tolerance: f64,
}

impl Plan {
    /// The full study: P1 at 8…1024 elements, P2 and P3 at 8…256, tolerances 1e-4…1e-10, each
    /// cell timed for ≥ 30 ms; reference P3 with 512 elements at 1e-12, checked against 256.
    pub fn full() -> Self {
        let doubling = |to: usize| (3..).map(|k| 1usize << k).take_while(|&n| n <= to).collect();
        Self {
            resolutions: vec![
                (Method::FemP1, doubling(1024)),
                (Method::FemP2, doubling(256)),
                (Method::FemP3, doubling(256)),
            ],
            tolerances: vec![1e-4, 1e-6, 1e-8, 1e-10],
            timing: Timing {
                min_total: Duration::from_millis(30),
                min_repetitions: 5,
                max_repetitions: 10_000,
            },
            reference: ReferenceSettings { elements: 512, check_elements: 256, tolerance: 1e-12 },
        }
    }

    /// A smoke-test study that runs in well under a second in release: every method at 8 and 16
    /// elements, two tolerances, one timing run per cell, a coarser reference.
    pub fn quick() -> Self {
        Self {
            resolutions: Method::ALL.iter().map(|&m| (m, vec![8, 16])).collect(),
            tolerances: vec![1e-6, 1e-10],
            timing: Timing { min_total: Duration::ZERO, min_repetitions: 1, max_repetitions: 1 },
            reference: ReferenceSettings { elements: 128, check_elements: 64, tolerance: 1e-12 },
        }
    }

    /// Number of cells.
    pub fn cells(&self) -> usize {
        self.resolutions.iter().map(|(_, r)| r.len()).sum::<usize>() * self.tolerances.len()
    }
}

/// One scene to study.
#[derive(Debug, Clone, PartialEq)]
pub struct Subject {
    pub name: String,
    pub beam: Beam,
    pub scene: Scene,
    /// Settings other than method, elements and tolerance (iteration limits, time limit...).
    pub base: SolverConfig,
    /// Target of `f_shape`, sampled at `shape_points` points.
    pub target: Target,
    pub shape_points: usize,
    /// Exact tip and positions at s_i = i L / shape_points (i = 1..=shape_points), if known.
    pub exact: Option<Exact>,
}

/// An exact solution: tip position and the positions where `f_shape` samples the beam.
#[derive(Debug, Clone, PartialEq)]
pub struct Exact {
    pub description: String,
    pub tip: [f64; 2],
    pub shape_positions: Vec<[f64; 2]>,
}

impl Subject {
    /// The paper's case study (M-shape load case, M = 0.3 T, equal lengths), M-shape target.
    pub fn case_study() -> Self {
        let case = CaseStudy::default();
        Self {
            name: "case study (eight segments, M-shape load case)".into(),
            beam: case.beam(),
            scene: case.scene(),
            base: SolverConfig::default(),
            target: Target::MShape,
            shape_points: SHAPE_POINTS,
            exact: None,
        }
    }

    /// The tip-load elastica, PL²/EI = 10, L = 1, 10 load steps; exact reference by shooting.
    pub fn elastica() -> Self {
        let elastica = TipLoadElastica::default();
        let exact = elastica.exact(SHAPE_POINTS);
        Self {
            name: format!(
                "tip-load elastica (PL²/EI = {}, L = 1, {} load steps)",
                elastica.alpha, elastica.steps
            ),
            beam: elastica.beam(),
            scene: elastica.scene(),
            base: SolverConfig::default(),
            target: Target::MShape,
            shape_points: SHAPE_POINTS,
            exact: Some(Exact {
                description: "exact (RK4 shooting, 20 000 steps)".into(),
                tip: exact.tip,
                shape_positions: exact.positions[1..].to_vec(),
            }),
        }
    }

    pub fn length(&self) -> f64 {
        self.beam.segments.iter().map(|s| s.length).sum()
    }

    /// A grid cell: the mesh is fixed (no adaptive refinement), so that each row measures one
    /// discretisation at one resolution; the presets rows use the presets as they are.
    fn config(&self, method: Method, elements: usize, tolerance: f64) -> SolverConfig {
        SolverConfig {
            method,
            elements,
            tolerance,
            path_tolerance: None,
            refine_tolerance: 0.0,
            final_refinements: 0,
            record_steps: false,
            ..self.base.clone()
        }
    }

    fn shape_samples(&self) -> Vec<f64> {
        let (length, n) = (self.length(), self.shape_points);
        (1..=n).map(|i| i as f64 * length / n as f64).collect()
    }
}

/// The quantities compared, from one evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Evaluation {
    pub tip: [f64; 2],
    pub shape: f64,
    pub work: f64,
    pub newton_iterations: usize,
    /// The solver used the exact piecewise-arc solution (no shape-dependent load).
    pub closed_form: bool,
}

/// Solves `subject` with `config` and evaluates tip, `f_shape` and `f_work`.
pub fn evaluate(subject: &Subject, config: &SolverConfig) -> Result<Evaluation, SolveError> {
    let solution = solve(&subject.beam, &subject.scene, config)?;
    let tip = solution.tip();
    Ok(Evaluation {
        tip: [tip.x, tip.z],
        shape: objectives::shape_error(&solution, &subject.target, subject.shape_points),
        work: objectives::work(&solution, subject.scene.tip_force),
        newton_iterations: solution.diagnostics.newton_iterations,
        closed_form: solution.diagnostics.closed_form,
    })
}

/// The values cells are measured against, and how far they can be trusted.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Reference {
    /// Where the tip and `f_shape` come from.
    pub description: String,
    pub tip: [f64; 2],
    pub shape: f64,
    /// `None` when the reference work is zero (no tip force, or the tip force is the only load,
    /// so the preloaded state is the final one): a relative error is then undefined.
    pub work: Option<f64>,
    /// The converged FEM solution behind `work` (and behind everything when nothing is exact).
    pub converged: ReferenceSettings,
    /// Converged solution against its half-resolution check: tip distance / L, relative
    /// `f_shape` and `f_work` differences.
    pub check: Differences,
    /// Converged solution against the exact one, when there is one.
    pub versus_exact: Option<Differences>,
    pub closed_form: bool,
}

/// Differences between two evaluations (tip distance over L; relative objective differences).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Differences {
    pub tip: f64,
    pub shape: Option<f64>,
    pub work: Option<f64>,
}

fn relative(value: f64, reference: f64) -> Option<f64> {
    (reference != 0.0).then(|| (value - reference).abs() / reference.abs())
}

fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

impl Reference {
    /// Builds the reference of `subject`: the converged solution, its check, and the exact
    /// solution if the subject has one.
    pub fn build(subject: &Subject, settings: ReferenceSettings) -> Result<Self, SolveError> {
        let length = subject.length();
        let at = |elements| {
            evaluate(subject, &subject.config(Method::FemP3, elements, settings.tolerance))
        };
        let converged = at(settings.elements)?;
        let check = at(settings.check_elements)?;
        let differences = |a: &Evaluation, tip: [f64; 2], shape: f64, work: f64| Differences {
            tip: distance(a.tip, tip) / length,
            shape: relative(a.shape, shape),
            work: relative(a.work, work),
        };
        let check_differences = differences(&check, converged.tip, converged.shape, converged.work);
        let work = (converged.work != 0.0).then_some(converged.work);
        Ok(match &subject.exact {
            Some(exact) => {
                let shape = shape_from_positions(subject, &exact.shape_positions);
                Self {
                    description: exact.description.clone(),
                    tip: exact.tip,
                    shape,
                    work,
                    converged: settings,
                    check: check_differences,
                    versus_exact: Some(Differences {
                        work: None,
                        ..differences(&converged, exact.tip, shape, 0.0)
                    }),
                    closed_form: converged.closed_form,
                }
            }
            None => Self {
                description: format!(
                    "fem-p3, {} elements, tolerance {:e}",
                    settings.elements, settings.tolerance
                ),
                tip: converged.tip,
                shape: converged.shape,
                work,
                converged: settings,
                check: check_differences,
                versus_exact: None,
                closed_form: converged.closed_form,
            },
        })
    }

    /// Errors of `evaluation` against this reference.
    pub fn errors(&self, evaluation: &Evaluation, length: f64) -> Differences {
        Differences {
            tip: distance(evaluation.tip, self.tip) / length,
            shape: relative(evaluation.shape, self.shape),
            work: self.work.and_then(|w| relative(evaluation.work, w)),
        }
    }
}

/// f_shape of exact positions at the subject's sample points.
fn shape_from_positions(subject: &Subject, positions: &[[f64; 2]]) -> f64 {
    let length = subject.length();
    let wanted = subject.target.points_at(length, &subject.shape_samples());
    let sum: f64 = positions
        .iter()
        .zip(&wanted)
        .map(|(a, b)| (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2))
        .sum();
    sum / (length * length)
}

/// One cell of the study.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    pub method: Method,
    pub elements: usize,
    pub tolerance: f64,
    /// `None` when the solver failed; see `failure`.
    pub measured: Option<Measured>,
    pub failure: Option<String>,
    /// No other row has both a smaller-or-equal tip error and a smaller-or-equal time (and one
    /// of them strictly smaller).
    pub pareto: bool,
}

/// Errors and cost of a cell that solved.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Measured {
    pub errors: Differences,
    pub newton_iterations: usize,
    /// Median wall-clock time of one evaluation (µs).
    pub time_us: f64,
    pub repetitions: usize,
}

impl Row {
    /// (tip error, time) of a row that solved.
    pub fn point(&self) -> Option<(f64, f64)> {
        self.measured.map(|m| (m.errors.tip, m.time_us))
    }
}

/// Solves and times one configuration against `reference`.
pub fn measure(
    subject: &Subject,
    config: &SolverConfig,
    reference: &Reference,
    timing: Timing,
) -> Row {
    let mut row = Row {
        method: config.method,
        elements: config.elements,
        tolerance: config.tolerance,
        measured: None,
        failure: None,
        pareto: false,
    };
    let mut times = Vec::new();
    let mut spent = Duration::ZERO;
    let mut evaluation = None;
    while times.len() < timing.max_repetitions.max(1)
        && (times.len() < timing.min_repetitions.max(1) || spent < timing.min_total)
    {
        let started = Instant::now();
        let outcome = evaluate(subject, config);
        let elapsed = started.elapsed();
        match outcome {
            Ok(e) => evaluation = Some(e),
            Err(e) => {
                row.failure = Some(e.to_string());
                return row;
            }
        }
        spent += elapsed;
        times.push(elapsed.as_secs_f64() * 1e6);
    }
    if let Some(evaluation) = evaluation {
        row.measured = Some(Measured {
            errors: reference.errors(&evaluation, subject.length()),
            newton_iterations: evaluation.newton_iterations,
            time_us: median(&mut times),
            repetitions: times.len(),
        });
    }
    row
}

/// The median of `values` (sorted in place): the mean of the two middle values for an even
/// count, NaN for none.
pub fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

/// The study of one subject.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SubjectStudy {
    pub name: String,
    pub length: f64,
    pub reference: Reference,
    pub rows: Vec<Row>,
}

/// Runs every cell of `plan` on `subject`. Fails only when the reference cannot be computed;
/// a cell that fails is a row with its failure.
pub fn run(subject: &Subject, plan: &Plan) -> Result<SubjectStudy, SolveError> {
    let reference = Reference::build(subject, plan.reference)?;
    let mut rows = Vec::with_capacity(plan.cells());
    for (method, resolutions) in &plan.resolutions {
        for &elements in resolutions {
            for &tolerance in &plan.tolerances {
                let config = subject.config(*method, elements, tolerance);
                rows.push(measure(subject, &config, &reference, plan.timing));
            }
        }
    }
    mark_pareto(&mut rows);
    Ok(SubjectStudy { name: subject.name.clone(), length: subject.length(), reference, rows })
}

/// Measures a named preset on `subject` against `reference` (with the subject's base settings).
pub fn measure_preset(
    subject: &Subject,
    preset: &SolverConfig,
    reference: &Reference,
    timing: Timing,
) -> Row {
    let config = SolverConfig {
        path_tolerance: preset.path_tolerance,
        refine_tolerance: preset.refine_tolerance,
        final_refinements: preset.final_refinements,
        ..subject.config(preset.method, preset.elements, preset.tolerance)
    };
    measure(subject, &config, reference, timing)
}

/// True when `a` is at least as good as `b` in both error and time and better in one.
pub fn dominates(a: (f64, f64), b: (f64, f64)) -> bool {
    crate::pareto::dominates(&[a.0, a.1], &[b.0, b.1])
}

/// Marks the rows no other row dominates in (tip error, time); failed rows are never marked.
pub fn mark_pareto(rows: &mut [Row]) {
    let points: Vec<Option<(f64, f64)>> = rows.iter().map(Row::point).collect();
    for (row, own) in rows.iter_mut().zip(&points) {
        row.pareto = match own {
            Some(p) => !points.iter().flatten().any(|q| dominates(*q, *p)),
            None => false,
        };
    }
}

/// The fastest row whose tip error is at most `tip_bound` (relative to L).
pub fn fastest_within(rows: &[Row], tip_bound: f64) -> Option<&Row> {
    rows.iter().filter(|r| r.point().is_some_and(|(e, _)| e <= tip_bound)).min_by(|a, b| {
        let time = |r: &Row| r.point().map_or(f64::INFINITY, |p| p.1);
        time(a).total_cmp(&time(b))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_median_of_an_even_count_is_the_mean_of_the_middle_two() {
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), 2.5);
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert!(median(&mut []).is_nan());
    }

    fn tiny_plan() -> Plan {
        Plan {
            resolutions: vec![(Method::FemP1, vec![8, 32]), (Method::FemP2, vec![4, 16])],
            tolerances: vec![1e-10],
            timing: Timing { min_total: Duration::ZERO, min_repetitions: 1, max_repetitions: 1 },
            reference: ReferenceSettings { elements: 64, check_elements: 32, tolerance: 1e-12 },
        }
    }

    #[test]
    fn errors_fall_with_resolution_on_the_exact_elastica() {
        let study = run(&Subject::elastica(), &tiny_plan()).unwrap();
        assert_eq!(study.rows.len(), 4);
        // The converged FEM reference agrees with the exact shooting solution.
        let versus_exact = study.reference.versus_exact.unwrap();
        assert!(versus_exact.tip < 1e-10, "{versus_exact:?}");
        assert!(versus_exact.shape.unwrap() < 1e-9, "{versus_exact:?}");
        // The tip force is the only load: f_work is identically zero and not compared.
        assert_eq!(study.reference.work, None);
        for pair in study.rows.chunks(2) {
            let (coarse, fine) = (pair[0].measured.unwrap(), pair[1].measured.unwrap());
            assert!(pair[0].elements < pair[1].elements);
            // Four times the elements: P1 gains ~16×, P2 ~256×; ask for a clear 10×.
            assert!(fine.errors.tip < 0.1 * coarse.errors.tip, "{pair:?}");
            assert!(fine.errors.shape.unwrap() < 0.1 * coarse.errors.shape.unwrap(), "{pair:?}");
        }
        // The higher order wins at equal work: P2 with 16 elements beats P1 with 32.
        let error = |i: usize| study.rows[i].measured.unwrap().errors.tip;
        assert!(error(3) < error(1));
    }

    #[test]
    fn marked_rows_are_dominated_by_no_row() {
        let mut study = run(&Subject::elastica(), &tiny_plan()).unwrap();
        // Add synthetic rows to make the frontier non-trivial and to include a failed row.
        let template = study.rows[0].clone();
        let synthetic = |error: f64, time: f64| Row {
            measured: Some(Measured {
                errors: Differences { tip: error, shape: None, work: None },
                newton_iterations: 0,
                time_us: time,
                repetitions: 1,
            }),
            ..template.clone()
        };
        study.rows.push(synthetic(1e-20, 1e12)); // most accurate, slowest: on the frontier
        study.rows.push(synthetic(1.0, 1e12)); // dominated by everything
        study.rows.push(Row { measured: None, failure: Some("failed".into()), ..template.clone() });
        mark_pareto(&mut study.rows);
        let n = study.rows.len();
        assert!(study.rows[n - 3].pareto);
        assert!(!study.rows[n - 2].pareto);
        assert!(!study.rows[n - 1].pareto);
        let marked: Vec<&Row> = study.rows.iter().filter(|r| r.pareto).collect();
        assert!(marked.len() >= 2);
        for row in &study.rows {
            let Some(p) = row.point() else { continue };
            let dominated = study.rows.iter().filter_map(Row::point).any(|q| dominates(q, p));
            assert_eq!(row.pareto, !dominated, "{row:?}");
        }
        // The fastest row overall is always on the frontier (unless tied in time).
        let fastest = fastest_within(&study.rows, f64::INFINITY).unwrap();
        assert!(fastest.pareto);
    }

    #[test]
    fn the_median_of_an_even_count_is_the_midpoint() {
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), 2.5);
        assert_eq!(median(&mut [5.0, 1.0, 3.0]), 3.0);
    }
}
