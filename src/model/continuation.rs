//! Following the equilibrium path: load stages, increments, stability and events.
//!
//! Each increment starts from an extrapolation of the accepted states (secant, or quadratic where
//! the path is smooth; see [`Predictor`]). An increment is halved when Newton fails, when any
//! nodal angle would move by more than `max_step_angle` (a jump to a far branch), or when the
//! converged state is unstable: halving locates the critical load. A failed increment whose
//! linearised answer lay far beyond reach is cut by several halvings at once, and a subdivided one
//! grows back faster after easy increments. Once `max_halvings` are used up and the increment is
//! down to their resolution, the critical point is solved again on the mesh halved ([`critical`]):
//! where that mesh passes stably the path goes on, on it; otherwise the solver leaves the unstable
//! branch along the critical mode, or (no nearby equilibrium: a limit point) minimises the energy
//! at that load, and reports a bifurcation or a snap. The correctors are in [`newton`]; mesh
//! refinement at the end of each stage in [`refinement`].

use std::time::Instant;

use crate::model::banded::Ldlt;
use crate::model::beam::{Beam, Section};
use crate::model::config::SolverConfig;
use crate::model::effects::{self, Context, Effect};
use crate::model::error::{SolveError, SolveErrorKind};
use crate::model::fem::{Assembly, LoadState, Mesh};
use crate::model::scene::{Input, Scene};
use crate::model::solution::{
    Diagnostics, Event, EventKind, FinalTangent, PreloadState, Solution, StepRecord,
};
use crate::model::stability;

mod critical;
mod newton;
mod refinement;

use critical::Verdict;

/// Hard cap on accepted plus rejected increments of one simulation, beyond the steps the stages
/// ask for.
const MAX_INCREMENTS: usize = 20_000;
/// Amplitude of the perturbation along the critical mode (rad, largest nodal value).
const MODE_PERTURBATION: f64 = 0.05;
/// Newton iterations up to which a subdivided increment counts as easy and may grow fourfold.
const EASY_ITERATIONS: usize = 3;

/// Solves the path of `scene` on `beam` (validated input).
pub fn follow(beam: &Beam, scene: &Scene, config: &SolverConfig) -> Result<Solution, SolveError> {
    let started = Instant::now();
    follow_from(beam, scene, config, started).map_err(|error| {
        // The correctors give up as soon as the time is out or the solve is cancelled; whatever
        // failure that caused is reported as what it was.
        match out_of_budget(started, config) {
            Some((kind, reason)) if error.kind != kind => SolveError { kind, reason, ..error },
            _ => error,
        }
    })
}

/// Whether the simulation started at `started` must stop: `solver.time_limit_ms` used up, or
/// its cancellation token raised (with the error kind and reason to report).
fn out_of_budget(started: Instant, config: &SolverConfig) -> Option<(SolveErrorKind, String)> {
    if config.cancel.is_cancelled() {
        Some((SolveErrorKind::Cancelled, "the simulation was cancelled".to_string()))
    } else if started.elapsed().as_millis() >= u128::from(config.time_limit_ms) {
        let reason = format!("time limit of {} ms reached", config.time_limit_ms);
        Some((SolveErrorKind::TimeLimit, reason))
    } else {
        None
    }
}

fn follow_from(
    beam: &Beam,
    scene: &Scene,
    config: &SolverConfig,
    started: Instant,
) -> Result<Solution, SolveError> {
    let sections: Vec<Section> = beam.segments.iter().map(|s| s.section(beam.width)).collect();
    let lengths: Vec<f64> = beam.segments.iter().map(|s| s.length).collect();
    let density = mesh_density(&sections);
    let fine =
        Mesh::new(config.method.degree(), config.elements, &lengths, &density, beam.clamp_angle);
    let fine_points = fine.quadrature_points();
    let probe = Context { mesh: &fine, sections: &sections, quadrature_points: &fine_points };
    let closed_form =
        !effects::effects_of(beam, scene, &probe)?.iter().any(|e| e.depends_on_shape());
    // Without shape-dependent effects θ' = K_e + M_tip/EI is constant per segment: one linear
    // element per segment holds the exact solution.
    let mesh =
        if closed_form { Mesh::new(1, 0, &lengths, &density, beam.clamp_angle) } else { fine };
    let path = Path::new(beam, scene, mesh, sections, config, started);
    let effects = {
        let context = path.context();
        effects::effects_of(beam, scene, &context)?
    };
    path.run(effects, closed_form)
}

/// Grading of the initial mesh towards flexible segments. Measured on case-study designs (P3, 16
/// elements): 0 leaves 2.1e-6·L tip error at Υ = 1/3, 0.25 brings all three tested length
/// distributions to ≤ 2.9e-7·L at the same node count; 0.5 is no better.
const MESH_GRADING: f64 = 0.25;

/// Elements per unit length of each segment, relative: flexible segments (the creases) carry the
/// curvature, so they get more, as (EI_max / EI)^MESH_GRADING.
fn mesh_density(sections: &[Section]) -> Vec<f64> {
    let stiffest = sections.iter().map(|s| s.bending_stiffness).fold(0.0, f64::max);
    sections.iter().map(|s| (stiffest / s.bending_stiffness).powf(MESH_GRADING)).collect()
}

/// Largest |θ| (rad) of an answer: beyond it an angle's rounding error exceeds 1e-10 rad.
const MAX_ANGLE: f64 = 1e6;

/// The discrete problem and the state of the path.
struct Path<'c> {
    /// What is solved; the effects are built again from them whenever the mesh changes.
    beam: &'c Beam,
    scene: &'c Scene,
    mesh: Mesh,
    sections: Vec<Section>,
    quadrature_points: Vec<f64>,
    stiffness: Vec<f64>,
    config: &'c SolverConfig,
    started: Instant,
    assembly: Assembly,
    factor: Ldlt,
    loads: LoadState,
    /// max EI / L: the scale of bending moments, for the reported residual.
    moment_scale: f64,
    /// max EI / h: the scale of the tangent stiffness, for eigenvalue tolerances.
    stiffness_scale: f64,
    newton_iterations: usize,
    subdivisions: usize,
    refinements: usize,
    /// Last estimate of the relative moment jump between elements (`moment_jumps`).
    discretisation_error: f64,
    increments: usize,
    /// `MAX_INCREMENTS` plus the steps asked for by every stage.
    max_increments: usize,
    /// The stage being (or last) solved, for errors raised after the path.
    last_stage: usize,
    events: Vec<Event>,
    steps: Vec<StepRecord>,
    /// Newton's update, reused between solves.
    step: Vec<f64>,
    /// Largest observed |δ_{k+1}| / |δ_k|² of Newton in this stage on this mesh (0: none yet).
    contraction: f64,
    /// Size of the first update of the last Newton solve (rad): how far the linearised answer
    /// lies, which sizes the next increment after a failure.
    first_update: f64,
}

/// Outcome of a Newton solve that converged.
struct Converged {
    iterations: usize,
    negative_pivots: usize,
}

impl<'c> Path<'c> {
    fn new(
        beam: &'c Beam,
        scene: &'c Scene,
        mesh: Mesh,
        sections: Vec<Section>,
        config: &'c SolverConfig,
        started: Instant,
    ) -> Self {
        let mut path = Self {
            beam,
            scene,
            moment_scale: 0.0,
            stiffness_scale: 0.0,
            assembly: mesh.new_assembly(),
            mesh,
            sections,
            quadrature_points: Vec::new(),
            stiffness: Vec::new(),
            config,
            started,
            factor: Ldlt::empty(),
            loads: LoadState::default(),
            newton_iterations: 0,
            subdivisions: 0,
            refinements: 0,
            discretisation_error: 0.0,
            increments: 0,
            max_increments: MAX_INCREMENTS,
            last_stage: 0,
            events: Vec::new(),
            steps: Vec::new(),
            step: Vec::new(),
            contraction: 0.0,
            first_update: 0.0,
        };
        path.install_mesh();
        path
    }

    /// True once the time limit is used up or the solve cancelled: every loop of the solver
    /// checks it.
    fn out_of_time(&self) -> bool {
        out_of_budget(self.started, self.config).is_some()
    }

    fn context(&self) -> Context<'_> {
        Context {
            mesh: &self.mesh,
            sections: &self.sections,
            quadrature_points: &self.quadrature_points,
        }
    }

    fn set_loads(&mut self, effects: &[Box<dyn Effect>], levels: &[f64; 5]) {
        let mut loads = std::mem::take(&mut self.loads);
        effects::load_state(effects, levels, &self.context(), &mut loads);
        self.loads = loads;
    }

    fn run(
        mut self,
        mut effects: Vec<Box<dyn Effect>>,
        closed_form: bool,
    ) -> Result<Solution, SolveError> {
        let scene = self.scene;
        let n = self.mesh.node_count();
        let mut theta = vec![self.mesh.clamp_angle; n];
        self.max_increments = scene
            .sequence
            .iter()
            .fold(MAX_INCREMENTS, |total, stage| total.saturating_add(stage.steps));
        let mut levels = [0.0; 5];
        let mut preload_tip = None;
        let mut preload_state = None;
        let present: Vec<Input> = effects.iter().map(|e| e.input()).collect();
        let present = |input: Input| present.contains(&input);
        for (stage_index, stage) in scene.sequence.iter().enumerate() {
            let active: Vec<usize> = stage
                .ramp
                .iter()
                .filter(|&&i| present(i))
                .map(|&i| effects::level_index(i))
                .filter(|&i| levels[i] < 1.0)
                .collect();
            if active.is_empty() {
                // A stage whose inputs change nothing is skipped.
                if stage.ramp.contains(&Input::TipForce) && preload_tip.is_none() {
                    let (tip, state) =
                        self.capture_preload(&mut effects, &levels, &theta, closed_form)?;
                    (preload_tip, preload_state) = (Some(tip), Some(state));
                }
                continue;
            }
            self.last_stage = stage_index;
            let start: Vec<f64> = active.iter().map(|&i| levels[i]).collect();
            let level_at = |fraction: f64, levels: &mut [f64; 5]| {
                for (&i, &s) in active.iter().zip(&start) {
                    levels[i] = s + fraction * (1.0 - s);
                }
            };
            let steps = stage.steps.max(1);
            if closed_form {
                let record_from = if self.config.record_steps { 1 } else { steps };
                for k in record_from..=steps {
                    let fraction = k as f64 / steps as f64;
                    level_at(fraction, &mut levels);
                    self.set_loads(&effects, &levels);
                    self.exact_arcs(&mut theta);
                    self.record(stage_index, fraction, &theta, true, 0);
                }
            } else {
                self.follow_stage(
                    stage_index,
                    steps,
                    &mut effects,
                    &mut levels,
                    &level_at,
                    &mut theta,
                )?;
                if self.config.refine_tolerance > 0.0 {
                    self.refine(&mut effects, &levels, &mut theta)?;
                    if self.discretisation_error > self.config.refine_tolerance {
                        return Err(SolveError {
                            kind: SolveErrorKind::Unresolved,
                            stage: stage_index,
                            fraction: 1.0,
                            reason: format!(
                                "the moment still jumps by {:.2e} of its largest value between \
                                 elements after {} refinements ({} nodes); solver.refine_tolerance \
                                 is {:.1e}",
                                self.discretisation_error,
                                self.refinements,
                                self.mesh.node_count(),
                                self.config.refine_tolerance
                            ),
                        });
                    }
                }
            }
            if stage.ramp.contains(&Input::TipForce) && preload_tip.is_none() {
                let (tip, state) =
                    self.capture_preload(&mut effects, &levels, &theta, closed_form)?;
                (preload_tip, preload_state) = (Some(tip), Some(state));
            }
        }
        if !closed_form {
            let (halvings, _) = self.halve_uniformly(&mut effects, &levels, &mut theta)?;
            self.refinements += halvings;
        }
        Ok(self.finish(theta, preload_tip, closed_form)?.with_preload_state(preload_state))
    }

    /// The preloaded state (the end of the tip force's stage) and its tip, solved as the final
    /// state is (to `tolerance`, on the finer meshes of `final_refinements`), so that the work's
    /// displacement is as accurate as the final state; the path goes on on its own mesh.
    fn capture_preload(
        &mut self,
        effects: &mut Vec<Box<dyn Effect>>,
        levels: &[f64; 5],
        theta: &[f64],
        closed_form: bool,
    ) -> Result<([f64; 2], PreloadState), SolveError> {
        // Before any stage has set loads the beam is straight, exact on every mesh; so is a
        // closed-form solution.
        let loads_set = self.loads.eigen_curvature.len() == self.mesh.elements.len();
        let answer_is_the_path = self.config.final_refinements == 0
            && self.config.path_tolerance() <= self.config.tolerance;
        if closed_form || !loads_set || answer_is_the_path {
            return Ok((self.tip_position(theta), self.preload_state(theta)));
        }
        let mut refined = theta.to_vec();
        let (_, path_mesh) = self.halve_uniformly(effects, levels, &mut refined)?;
        let captured = (self.tip_position(&refined), self.preload_state(&refined));
        if let Some(path_mesh) = path_mesh {
            self.restore(path_mesh, effects, levels);
        }
        Ok(captured)
    }

    /// The state at `theta` with the loads set on the current mesh. Before any stage has set
    /// loads they are empty, and the sensitivities build them.
    fn preload_state(&self, theta: &[f64]) -> PreloadState {
        let set = self.loads.eigen_curvature.len() == self.mesh.elements.len();
        PreloadState {
            mesh: self.mesh.clone(),
            theta: theta.to_vec(),
            loads: set.then(|| self.loads.clone()),
        }
    }

    /// θ of the exact piecewise-circular solution (linear elements, one per segment).
    fn exact_arcs(&self, theta: &mut [f64]) {
        for (e, el) in self.mesh.elements.iter().enumerate() {
            let curvature =
                self.loads.eigen_curvature[e] + self.loads.tip_moment / self.stiffness[e];
            theta[e + 1] = theta[e] + el.length * curvature;
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn follow_stage(
        &mut self,
        stage: usize,
        steps: usize,
        effects: &mut Vec<Box<dyn Effect>>,
        levels: &mut [f64; 5],
        level_at: &dyn Fn(f64, &mut [f64; 5]),
        theta: &mut Vec<f64>,
    ) -> Result<(), SolveError> {
        let nominal = 1.0 / steps as f64;
        // The smallest increment the halvings reach from a full one. A critical point is located
        // once the halvings are used up *and* the increment is down to it: halvings counted over
        // several increments (a path that takes less than a full increment all along, as a fast
        // curl does) locate nothing, and a "jump" across a larger increment closes when it is
        // halved further.
        let max_halvings = self.config.max_halvings;
        let resolution = nominal * 0.5f64.powi(max_halvings.min(1000) as i32);
        let may_halve = |halvings: usize, increment: f64| {
            halvings < max_halvings || increment > resolution * (1.0 + 1e-9)
        };
        let mut fraction = 0.0;
        let mut increment = nominal;
        let mut halvings = 0;
        let mut trial = theta.clone();
        let mut predictor = Predictor::default();
        // The contraction of Newton changes with the loads a stage ramps.
        self.contraction = 0.0;
        while fraction < 1.0 - 1e-12 {
            self.increments += 1;
            let target =
                if fraction + increment > 1.0 - 1e-12 { 1.0 } else { fraction + increment };
            let fail = |kind, reason: String| SolveError { kind, stage, fraction: target, reason };
            if let Some((kind, reason)) = out_of_budget(self.started, self.config) {
                return Err(fail(kind, reason));
            }
            if self.increments > self.max_increments {
                return Err(fail(
                    SolveErrorKind::NoConvergence,
                    format!("more than {} increments", self.max_increments),
                ));
            }
            level_at(target, levels);
            self.set_loads(effects, levels);
            let step = target - fraction;
            predictor.predict(&mut trial, theta, step);
            // The same criterion whether or not steps are recorded: a design simulated again with
            // `output.every_step` (the service's design pages) must end in the same state, bit
            // for bit, as the evaluation that ranked it.
            let intermediate = target < 1.0;
            let tolerance = self.config.path_tolerance();
            let mut outcome = self.newton(&mut trial, theta, intermediate, tolerance);
            if outcome.is_none() && predictor.extrapolates() {
                // The predictor can overshoot near a turning point: retry from the last state.
                trial.copy_from_slice(theta);
                outcome = self.newton(&mut trial, theta, intermediate, tolerance);
            }
            let stable = matches!(&outcome, Some(converged)
                if converged.negative_pivots == 0 || self.is_marginally_stable(&trial));
            let can_halve = may_halve(halvings, increment);
            // A stable state reached by moving against the path's direction, far: Newton went
            // past a stretch the path swings through fast onto a neighbouring branch. Smaller
            // increments follow the swing (tests/integration/true_events.rs, design 41).
            let turned_back = stable
                && predictor.turned_back(
                    theta,
                    &trial,
                    TURN_BACK_SWING * self.config.max_step_angle,
                );
            // Stability lost (an unstable state, or none) with the increment at its resolution:
            // is the loss the beam's, or only the path mesh's?
            let verdict = if stable || can_halve {
                None
            } else {
                Some(self.check_critical(effects, levels, theta)?)
            };
            if let Some(Verdict::Passed) = verdict {
                // The path mesh's loss of stability (or limit point), not the beam's.
                self.passed_on_finer_mesh(stage, target, theta, &mut trial);
                (predictor, fraction) = (Predictor::default(), target);
                increment = (2.0 * increment).min(nominal);
                continue;
            }
            let undecided = matches!(verdict, Some(Verdict::Undecided));
            match outcome {
                Some(_) if can_halve && (turned_back || !stable) => {
                    // Converged onto an unstable branch (halve to locate the critical load), or
                    // back onto a neighbouring one (halve to follow the swing).
                    halvings += 1;
                    self.subdivisions += 1;
                    increment *= 0.5;
                }
                Some(converged) if stable => {
                    let step_angle = max_difference(&trial, theta);
                    let last = std::mem::replace(theta, trial.clone());
                    let smooth = self.first_update < SMOOTH_UPDATE * self.config.max_step_angle;
                    predictor.accept(last, step, smooth);
                    fraction = target;
                    self.record(stage, fraction, theta, false, converged.iterations);
                    // Halvings are forgiven only once a full increment succeeds again: near a
                    // critical load the count must grow, or the steps would creep towards it
                    // forever.
                    if increment >= nominal {
                        halvings = 0;
                    }
                    increment =
                        (increment * self.growth(converged.iterations, step_angle)).min(nominal);
                }
                Some(converged) => {
                    let kind = self.leave_unstable_branch(
                        &mut trial, stage, fraction, target, theta, undecided,
                    )?;
                    std::mem::swap(theta, &mut trial);
                    predictor = Predictor::default();
                    fraction = target;
                    self.record(stage, fraction, theta, false, converged.iterations);
                    halvings = 0;
                    // Just past a bifurcation the new branch is still close to the unstable one
                    // (a supercritical branch grows as the root of the excess load): a full
                    // increment's Newton could fall back onto the old branch. The increments grow
                    // back from here instead.
                    if kind == EventKind::Snap {
                        increment = nominal;
                    }
                }
                None if can_halve => {
                    let allowed = self
                        .config
                        .max_halvings
                        .saturating_sub(halvings)
                        .max((increment / resolution).log2().round() as usize);
                    let cuts = self.cuts_after_failure(allowed);
                    halvings += cuts;
                    self.subdivisions += cuts;
                    increment *= 0.5f64.powi(cuts as i32);
                }
                None => {
                    // Limit point: no equilibrium near the last state at this load, on the path
                    // mesh nor on the finer one (or the finer one could not be built).
                    let (margin, _, _) = self.softest_mode(theta);
                    trial.copy_from_slice(theta);
                    let iterations = self.minimise(&mut trial).ok_or_else(|| {
                        fail(
                            SolveErrorKind::NoConvergence,
                            format!(
                                "Newton failed {} times with halved increments and energy \
                                 minimisation found no stable state",
                                self.config.max_halvings + 1
                            ),
                        )
                    })?;
                    let jump = max_difference(&trial, theta);
                    if jump > self.config.max_step_angle {
                        let before = self.tip_position(theta);
                        let after = self.tip_position(&trial);
                        self.events.push(Event {
                            kind: EventKind::Snap,
                            stage,
                            fraction: target,
                            detail: format!(
                                "no equilibrium near the previous state past fraction {:.6}{}: \
                                 snapped to a stable state (largest rotation {:.1}°, tip moved by \
                                 {:.3e} m; stiffness ratio {margin:.3e} before)",
                                fraction,
                                if undecided {
                                    " on the path's mesh (a finer one was beyond the node cap)"
                                } else {
                                    ", on the path's mesh and on one twice as fine"
                                },
                                jump.to_degrees(),
                                ((after[0] - before[0]).powi(2) + (after[1] - before[1]).powi(2))
                                    .sqrt()
                            ),
                            stiffness_ratio: Some(margin),
                            near_critical: undecided,
                        });
                    }
                    std::mem::swap(theta, &mut trial);
                    predictor = Predictor::default();
                    fraction = target;
                    self.record(stage, fraction, theta, false, iterations);
                    halvings = 0;
                    increment = nominal;
                }
            }
        }
        Ok(())
    }

    /// Halvings of an increment whose Newton failed, at most `allowed`: one, or as many as bring
    /// the linearised answer (the first update) back within `max_step_angle` when it lay beyond:
    /// halving one at a time would solve every level in between only to fail again.
    fn cuts_after_failure(&self, allowed: usize) -> usize {
        let overshoot = self.first_update / self.config.max_step_angle;
        let cuts = if overshoot > 2.0 && overshoot.is_finite() {
            overshoot.log2().ceil() as usize
        } else {
            1
        };
        cuts.clamp(1, allowed.max(1))
    }

    /// Factor for the increment after one that converged in `iterations` with its largest
    /// angle change `step_angle`: four when Newton found it easy (few iterations, a quarter of
    /// `max_step_angle` or less), else two.
    fn growth(&self, iterations: usize, step_angle: f64) -> f64 {
        if iterations <= EASY_ITERATIONS && step_angle <= 0.25 * self.config.max_step_angle {
            4.0
        } else {
            2.0
        }
    }

    /// `theta` is an unstable equilibrium found within the smallest increment past the stable
    /// `previous` state: perturb it along the critical mode and minimise onto a stable branch.
    /// The event is a bifurcation when the stable state stays near `previous` (the new branch
    /// grows continuously from the critical point) and a snap when it is far (a limit point, or
    /// a subcritical bifurcation: the beam jumps).
    fn leave_unstable_branch(
        &mut self,
        theta: &mut [f64],
        stage: usize,
        previous_fraction: f64,
        fraction: f64,
        previous: &[f64],
        near_critical: bool,
    ) -> Result<EventKind, SolveError> {
        let (ratio, mode, lambda) = self.softest_mode(theta);
        let peak = mode.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (t, v) in theta[1..].iter_mut().zip(&mode) {
            *t += MODE_PERTURBATION * v / peak;
        }
        self.minimise(theta).ok_or_else(|| SolveError {
            kind: SolveErrorKind::Unstable,
            stage,
            fraction,
            reason: "left an unstable equilibrium but found no stable state nearby".into(),
        })?;
        let jump = max_difference(theta, previous);
        let (before, after) = (self.tip_position(previous), self.tip_position(theta));
        let moved = ((after[0] - before[0]).powi(2) + (after[1] - before[1]).powi(2)).sqrt();
        let kind = if jump > self.config.max_step_angle {
            EventKind::Snap
        } else {
            EventKind::Bifurcation
        };
        self.events.push(Event {
            kind,
            stage,
            fraction,
            detail: format!(
                "the equilibrium lost stability between fractions {previous_fraction:.6} and \
                 {fraction:.6} (lowest tangent-stiffness eigenvalue {lambda:.3e}, stiffness ratio \
                 {ratio:.3e}; {}); left along the critical mode for the stable branch: largest \
                 rotation {:.1}°, tip moved by {moved:.3e} m",
                if near_critical {
                    "seen on the path's mesh only: a finer one was beyond the node cap"
                } else {
                    "also on a mesh twice as fine"
                },
                jump.to_degrees()
            ),
            stiffness_ratio: Some(ratio),
            near_critical,
        });
        Ok(kind)
    }

    /// After [`Path::check_critical`] passed: `theta` is the state at `fraction` on the finer
    /// mesh, now the path's; `trial` is resized to it.
    fn passed_on_finer_mesh(
        &mut self,
        stage: usize,
        fraction: f64,
        theta: &[f64],
        trial: &mut Vec<f64>,
    ) {
        trial.clear();
        trial.extend_from_slice(theta);
        self.record(stage, fraction, theta, false, 0);
    }

    fn tip_position(&self, theta: &[f64]) -> [f64; 2] {
        self.mesh.positions_at(theta, &[self.mesh.length])[0]
    }

    fn record(
        &mut self,
        stage: usize,
        fraction: f64,
        theta: &[f64],
        closed_form: bool,
        iterations: usize,
    ) {
        if !self.config.record_steps {
            return;
        }
        let stability_margin = (!closed_form).then(|| {
            self.mesh.assemble(theta, &self.stiffness, &self.loads, false, &mut self.assembly);
            stability::lowest_eigenvalue(&self.assembly.hessian)
        });
        let tip = self.tip_position(theta);
        self.steps.push(StepRecord {
            stage,
            fraction,
            tip: crate::model::solution::Tip {
                x: tip[0],
                z: tip[1],
                angle_deg: theta[theta.len() - 1].to_degrees(),
            },
            stability_margin,
            newton_iterations: iterations,
        });
    }

    /// Final residual and stability from one more assembly at the answer.
    fn finish(
        mut self,
        theta: Vec<f64>,
        preload_tip: Option<[f64; 2]>,
        closed_form: bool,
    ) -> Result<Solution, SolveError> {
        let largest = theta.iter().fold(0.0f64, |m, t| m.max(t.abs()));
        if theta.iter().any(|t| !t.is_finite()) || largest > MAX_ANGLE {
            return Err(SolveError {
                kind: SolveErrorKind::NonFinite,
                stage: self.last_stage,
                fraction: 1.0,
                reason: format!(
                    "the beam turns through {largest:.3e} rad: beyond {MAX_ANGLE:.0e} rad double \
                     precision cannot place the shape (check the loads and stiffnesses)"
                ),
            });
        }
        if !closed_form {
            // Reported whether or not refinement is on.
            self.discretisation_error = self.moment_jumps(&theta).0;
        }
        let mut final_tangent = None;
        let (max_residual, stable) = if closed_form {
            (0.0, true)
        } else {
            self.mesh.assemble(&theta, &self.stiffness, &self.loads, false, &mut self.assembly);
            let residual = self.assembly.gradient.iter().fold(0.0f64, |m, g| m.max(g.abs()))
                / self.moment_scale;
            let stable = if self.assembly.hessian.factor_shifted_into(0.0, &mut self.factor) {
                let stable = self.factor.negative_pivots() == 0
                    || stability::lowest_eigenvalue_above(
                        &self.assembly.hessian,
                        -1e-9 * self.stiffness_scale,
                    );
                final_tangent = Some(FinalTangent {
                    stiffness: std::mem::take(&mut self.stiffness),
                    loads: std::mem::take(&mut self.loads),
                    // `finish` is the last use of the path's buffers: moved, not copied.
                    factor: std::mem::replace(&mut self.factor, Ldlt::empty()),
                });
                stable
            } else {
                false
            };
            (residual, stable)
        };
        let diagnostics = Diagnostics {
            method: if closed_form {
                "closed-form".into()
            } else {
                self.config.method.name().into()
            },
            nodes: self.mesh.node_count(),
            newton_iterations: self.newton_iterations,
            max_residual,
            subdivisions: self.subdivisions,
            refinements: self.refinements,
            discretisation_error: self.discretisation_error,
            elapsed_us: self.started.elapsed().as_micros() as u64,
            steps: self.increments,
            closed_form,
            stable,
        };
        let undeformed = [
            self.mesh.length * self.mesh.clamp_angle.cos(),
            self.mesh.length * self.mesh.clamp_angle.sin(),
        ];
        Ok(Solution::new(
            self.mesh,
            theta,
            self.events,
            self.steps,
            diagnostics,
            preload_tip.unwrap_or(undeformed),
        )
        .with_final_tangent(final_tangent))
    }
}

/// Nodal rotation (relative to `max_step_angle`) beyond which a step back against the path's
/// direction is taken for a jump to a neighbouring branch rather than the path turning.
const TURN_BACK_SWING: f64 = 0.25;
/// First Newton update (relative to `max_step_angle`) below which an increment counts as smooth.
/// After a smooth increment the predictor extrapolates quadratically: on the case-study
/// designs that saves 6–14 % of the Newton iterations; where the path turns fast (the ramp's
/// magnetic stage) the quadratic overshoots and costs more than it saves, so it is kept to
/// smooth stretches.
const SMOOTH_UPDATE: f64 = 0.05;

/// Extrapolates the accepted states of a stage to the start of the next increment.
#[derive(Default)]
struct Predictor {
    /// The last accepted state before the current one, with the increment that left it.
    last: Option<(Vec<f64>, f64)>,
    /// The one before.
    older: Option<(Vec<f64>, f64)>,
    /// Whether the last increment's Newton started close (its first update was small).
    smooth: bool,
}

impl Predictor {
    /// Whether a prediction moves away from the current state (there is a history).
    fn extrapolates(&self) -> bool {
        self.last.is_some()
    }

    /// Records that the path moved on from `state` by an increment `step`; `smooth` says
    /// whether that increment's Newton started close.
    fn accept(&mut self, state: Vec<f64>, step: f64, smooth: bool) {
        self.older = self.last.take();
        self.last = Some((state, step));
        self.smooth = smooth;
    }

    /// Whether `converged` lies against the direction the path came from into `theta` (the
    /// secant of the last increment), by more than `swing` in some nodal angle.
    fn turned_back(&self, theta: &[f64], converged: &[f64], swing: f64) -> bool {
        let Some((last, _)) = &self.last else { return false };
        let along: f64 = theta
            .iter()
            .zip(last)
            .zip(converged)
            .map(|((now, before), next)| (now - before) * (next - now))
            .sum();
        along < 0.0 && max_difference(converged, theta) > swing
    }

    /// Start of the next increment `step` from the current state `theta`: the quadratic through
    /// the last three states on a smooth stretch, the secant through the last two otherwise.
    fn predict(&self, trial: &mut [f64], theta: &[f64], step: f64) {
        match (&self.last, &self.older) {
            (Some((last, last_step)), Some((older, older_step)))
                if self.smooth && *last_step > 0.0 && *older_step > 0.0 =>
            {
                // Lagrange weights at the load levels −(h₁ + h₀), −h₁, 0 for the target `step`.
                let (x0, x1, x) = (-(last_step + older_step), -last_step, step);
                let w0 = (x - x1) * x / ((x0 - x1) * x0);
                let w1 = (x - x0) * x / ((x1 - x0) * x1);
                let w2 = (x - x0) * (x - x1) / (x0 * x1);
                for (((t, now), before), first) in trial.iter_mut().zip(theta).zip(last).zip(older)
                {
                    *t = w0 * first + w1 * before + w2 * now;
                }
            }
            (Some((last, last_step)), _) if *last_step > 0.0 => {
                let ratio = step / last_step;
                for ((t, now), before) in trial.iter_mut().zip(theta).zip(last) {
                    *t = now + ratio * (now - before);
                }
            }
            _ => trial.copy_from_slice(theta),
        }
    }
}

fn max_difference(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Nodal states along θ(λ) = a + b λ + c λ² at the given load levels.
    fn states(levels: &[f64]) -> Vec<Vec<f64>> {
        let path = |l: f64| vec![0.0, 0.1 + 2.0 * l - 3.0 * l * l, -1.0 + 0.5 * l + 4.0 * l * l];
        levels.iter().map(|&l| path(l)).collect()
    }

    #[test]
    fn a_smooth_stretch_is_extrapolated_exactly_on_a_quadratic_path() {
        // Unequal increments 0.1 and 0.05, then a step of 0.2.
        let s = states(&[0.0, 0.1, 0.15, 0.35]);
        let mut predictor = Predictor::default();
        predictor.accept(s[0].clone(), 0.1, true);
        predictor.accept(s[1].clone(), 0.05, true);
        let mut trial = vec![0.0; 3];
        predictor.predict(&mut trial, &s[2], 0.2);
        for (t, exact) in trial.iter().zip(&s[3]) {
            assert!((t - exact).abs() < 1e-14, "{t} against {exact}");
        }
    }

    #[test]
    fn after_a_rough_increment_the_prediction_is_the_secant() {
        let s = states(&[0.0, 0.1, 0.15, 0.35]);
        let mut predictor = Predictor::default();
        predictor.accept(s[0].clone(), 0.1, true);
        predictor.accept(s[1].clone(), 0.05, false);
        let mut trial = vec![0.0; 3];
        predictor.predict(&mut trial, &s[2], 0.2);
        for i in 0..3 {
            let secant = s[2][i] + 4.0 * (s[2][i] - s[1][i]);
            assert_eq!(trial[i], secant);
        }
        // No history: the prediction is the current state.
        let fresh = Predictor::default();
        assert!(!fresh.extrapolates());
        fresh.predict(&mut trial, &s[2], 0.2);
        assert_eq!(trial, s[2]);
    }
}
