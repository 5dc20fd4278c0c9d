//! The experiment pipeline, the one place an experiment is assembled: load
//! the demonstration, resample and fit it (docs/method.md §2.3, §2.6),
//! build the target on the reference trajectory (§2.5: the recording by
//! default), the mode, the plant and the task of the config; [`crate::run`] then runs
//! RWR with checkpoints and writes the run directory (§5).

use crate::checkpoint::{GoalRecord, GoalStep, SteerRecord, SteerStep, WarmRecord};
use crate::config::{Init, LoadedConfig, Method, Mode, Reference};
use crate::demonstration::Demonstration;
use crate::error::{Error, core};
use crate::mode::{AnyParam, WarmPhase, multi_phase_settings, param};
use crate::plant::{Execution, Extension, Plant, PlantContext, WarmGoal};
use crate::registry::Registry;
use crate::task::{self, Task, TaskContext};
use nalgebra::{DMatrix, DVector};
use phasemp_core::crossing::CrossingCounter;
use phasemp_core::phase::PhaseCache;
use phasemp_core::plan::{Plan, PlanProblem};
use phasemp_core::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Everything a run needs, built from a config and its demonstration.
pub struct Setup {
    /// The config.
    pub loaded: LoadedConfig,
    /// The demonstration.
    pub demo: Demonstration,
    /// 0-based joint of interest of the first target.
    pub joint: usize,
    /// The first target (docs/method.md §2.5): `target.ratio` times the
    /// original crossing velocity of the joint of interest, measured on
    /// `target.reference`, the original velocities of the others.
    pub target: Target,
    /// Every target, the first one first (`[[target]]`; one for `[target]`).
    pub targets: Vec<Target>,
    /// The original crossing velocities on the recording and on the
    /// primitive's reproduction, of the first target.
    pub original_velocity: OriginalVelocity,
    /// The same, of every target.
    pub original_velocities: Vec<OriginalVelocity>,
    /// What the user should know about the setup (e.g. a reproduction that
    /// misses the recording's crossing velocity).
    pub warnings: Vec<String>,
    /// The configured mode.
    pub param: AnyParam,
    /// The plant of `rollout.kind`.
    pub plant: Box<dyn Plant>,
    /// The task of `[task]`, which rewards what the plant measured.
    pub task: Box<dyn Task>,
    /// `optimizer.init = "convex"`: the plan `mu_0` comes from.
    pub planned: Option<Planned>,
}

/// The original crossing velocity of every joint, measured on the
/// recording at its own rate and on the primitive's reproduction at the
/// primitive's step (`null` where the trajectory never crosses).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OriginalVelocity {
    /// On the recording.
    pub recording: Option<Vec<f64>>,
    /// On the reproduction.
    pub reproduction: Option<Vec<f64>>,
}

/// A convex plan for a run's targets (`phasemp_core::plan`).
#[derive(Debug, Clone)]
pub struct Planned {
    /// What was planned: [`plan_problem`] of the run's targets.
    pub problem: PlanProblem,
    /// The plan.
    pub plan: Plan,
}

impl Planned {
    /// The first target the plan meets (0-based joint; the plan constrains
    /// the velocity of that joint, `velocity[joint]`).
    pub fn target(&self) -> &Target {
        &self.problem.targets[0]
    }
}

/// The plan problem of `targets` (docs/method.md §4.1): the fitted
/// demonstration's path at amplitude 1 (the paper's `mu_0`), fitted to
/// `[phase]`'s multi-phase mode; the warm start's base problem too.
pub fn plan_problem(loaded: &LoadedConfig, demo: &Demonstration, targets: &[Target]) -> PlanProblem {
    let mode = multi_phase_settings(loaded);
    PlanProblem { demo: demo.fitted.clone(), targets: targets.to_vec(), lambda: 1.0, mode }
}

/// Plans the timing that meets every target's joint velocity under ideal
/// tracking, with the config's `[plan]` settings; errors name the target.
pub fn plan_target(
    loaded: &LoadedConfig,
    demo: &Demonstration,
    targets: &[Target],
) -> Result<Planned, Error> {
    let settings = &loaded.config.plan;
    let names = demo.names();
    if let Some((key, limits)) =
        [("plan.speed_limits", &settings.speed_limits), ("plan.accel_limits", &settings.accel_limits)]
            .into_iter()
            .find_map(|(k, l)| l.as_ref().filter(|l| l.len() != names.len()).map(|l| (k, l)))
    {
        let message = format!(
            "has {} entries, expected one per joint ({}: {})",
            limits.len(),
            names.len(),
            names.join(", ")
        );
        return Err(loaded.error_at(key, message).into());
    }
    let described: Vec<String> = targets
        .iter()
        .map(|t| {
            format!(
                "joint {} ({}) through {} rad at {} rad/s",
                t.joint + 1,
                names[t.joint],
                t.position,
                t.velocity[t.joint]
            )
        })
        .collect();
    let what = match described.as_slice() {
        [one] => format!("planning the timing for the target: {one}"),
        many => format!("planning the timing for the targets: {}", many.join("; ")),
    };
    let problem = plan_problem(loaded, demo, targets);
    let plan = phasemp_core::plan::plan(&problem, settings).map_err(core(&what))?;
    Ok(Planned { problem, plan })
}

impl Setup {
    /// Loads the demonstration and builds the target, mode and the built-in
    /// plant of `rollout.kind`.
    pub fn new(loaded: LoadedConfig) -> Result<Self, Error> {
        Self::with_registry(loaded, &Registry::builtin())
    }

    /// As [`Setup::new`], with the plant kinds of `plants`. A multi-phase
    /// mode's phase bases for the first iterations' likely `T` are built
    /// while the demonstration is read, on another thread of the current
    /// pool (docs/method.md §2.4).
    pub fn with_registry(loaded: LoadedConfig, registry: &Registry) -> Result<Self, Error> {
        // Before any basis is warmed: the bases of the phase range are bounded too.
        crate::bounds::check(&loaded)?;
        let warm = WarmPhase::of(&loaded);
        let read = std::sync::atomic::AtomicBool::new(false);
        let (demo, ()) = rayon::join(
            || {
                let demo = Demonstration::load(&loaded);
                read.store(true, std::sync::atomic::Ordering::Relaxed);
                demo
            },
            || warm.iter().for_each(|w| w.cache.warm(w.steps(), &read)),
        );
        let demo = demo?;
        crate::bounds::check_run(&loaded, demo.recorded())?;
        Self::build(loaded, demo, registry, warm.map(|w| w.cache))
    }

    fn build(
        loaded: LoadedConfig,
        demo: Demonstration,
        registry: &Registry,
        cache: Option<Arc<PhaseCache>>,
    ) -> Result<Self, Error> {
        let c = &loaded.config;
        // The targets and the mode's tables are independent of each other.
        let (built, param) = rayon::join(
            || -> Result<_, Error> {
                let mut built = Vec::new();
                let mut warnings = Vec::new();
                for index in 0..c.target.all().len() {
                    let t = built_target(&loaded, &demo, index)?;
                    warnings.extend(reproduction_warning(&loaded, &demo, &t.original_velocity, &t.target)?);
                    built.push(t);
                }
                Ok((built, warnings))
            },
            || param(&loaded, &demo, cache),
        );
        let ((mut built, mut warnings), param) = (built?, param?);
        warnings.extend(underflow_warning(&loaded, &built));
        warnings.extend(demo.warnings());
        let targets: Vec<Target> = built.iter().map(|t| t.target.clone()).collect();
        let original_velocities: Vec<OriginalVelocity> =
            built.iter().map(|t| t.original_velocity.clone()).collect();
        let BuiltTarget { joint, target, original_velocity, .. } = built.swap_remove(0);
        let context = PlantContext {
            loaded: &loaded,
            demo: &demo,
            param: param.clone(),
            target: &target,
            targets: &targets,
            whole: task::rewards_whole_movement(c),
        };
        let plant = registry.build_plant(&context)?;
        let task = registry.build_task(&TaskContext {
            loaded: &loaded,
            targets: &targets,
            param: &param,
            plant: &*plant,
        })?;
        let planned = match c.optimizer.init {
            Init::Convex => Some(plan_target(&loaded, &demo, &warm_targets(&targets, &*plant))?),
            Init::Paper => None,
        };
        Ok(Self {
            loaded,
            demo,
            joint,
            target,
            targets,
            original_velocity,
            original_velocities,
            warnings,
            param,
            plant,
            task,
            planned,
        })
    }

    /// The parameterization.
    pub fn param(&self) -> &AnyParam {
        &self.param
    }

    /// The trajectory the target's original velocities are measured on
    /// (`target.reference`), with its step.
    pub fn reference(&self) -> (&DMatrix<f64>, f64) {
        reference_trajectory(&self.demo, self.loaded.config.target.first().reference)
    }

    /// The cold start's covariance diagonal: `[optimizer.variance]` for the mode.
    fn cold_variance(&self) -> Vec<f64> {
        let o = &self.loaded.config.optimizer;
        let v = &o.variance;
        let phase = || {
            let mut var = vec![v.alpha; self.loaded.config.phase.m - 1];
            var.extend([v.t, v.lambda]);
            var
        };
        match o.mode {
            Mode::MultiPhase => phase(),
            Mode::UniformPhase => vec![v.t],
            Mode::ShapeOnly => vec![v.w; self.param().dim()],
            Mode::MultiPhaseShape => {
                let mut var = phase();
                var.resize(self.param().dim(), v.offset);
                var
            }
        }
    }

    /// `optimizer.init = "convex"`: corrects the plan on the run's plant
    /// and measures the initial covariance there (`phasemp_core::warm`), on
    /// the current rayon pool; `None` for the paper's initialization.
    pub fn warm_start(&self) -> Result<Option<WarmRecord>, Error> {
        if self.loaded.config.optimizer.init != Init::Convex {
            return Ok(None);
        }
        let mut settings = self.loaded.config.warm_start.clone();
        let phase_parameters = self.loaded.config.phase.m + 1;
        settings.max_variance.get_or_insert_with(|| self.cold_variance()[..phase_parameters].to_vec());
        let targets = warm_targets(&self.targets, &*self.plant);
        let problem = plan_problem(&self.loaded, &self.demo, &targets);
        let start = WarmStart::new(problem.clone(), self.loaded.config.plan.clone(), settings)
            .map_err(core("starting the warm start"))?;
        // The plan sets the phase parameters; a shape offset stays at 0.
        let rollouts = ZeroOffset { rollouts: self, dim: self.param().dim() };
        let mut result = warm_start(start, &rollouts).map_err(core("warm-starting from the plan"))?;
        let goal = match self.plant.warm_goal() {
            Some(goal) => Some(self.towards_goal(goal, &problem, &mut result)?),
            None => None,
        };
        Ok(Some(WarmRecord { result, flags: self.plant.take_flags(), goal }))
    }

    /// Secant steps from the corrected plan `result` towards the plant's
    /// `goal` (docs/arm.md §5, the warm start): the planned velocity scaled by `s`,
    /// replanned at the corrected amplitude and ratio, one rollout a step,
    /// until the measured quantity is within [`GOAL_TOLERANCE`] of the
    /// wanted one or [`GOAL_STEPS`] steps have run; `result` then holds
    /// the step nearest the goal and counts their rollouts.
    fn towards_goal(
        &self,
        goal: &dyn WarmGoal,
        problem: &PlanProblem,
        result: &mut WarmStartResult,
    ) -> Result<GoalRecord, Error> {
        let wanted = goal.wanted();
        let dim = self.param().dim();
        // Each step's steered quantity too, where the steering starts.
        let steered = std::cell::RefCell::new(Vec::new());
        let measure = |theta: &[f64]| {
            let mut padded = theta.to_vec();
            padded.resize(dim.max(theta.len()), 0.0);
            let measured = self.plant.rollout(&padded);
            steered.borrow_mut().push(goal.steer(&measured));
            goal.measure(&measured)
        };
        let scaled = |scale: f64| {
            let mut problem = problem.clone();
            for v in problem.targets[0].velocity.iter_mut() {
                *v *= scale;
            }
            result.replanned(&problem, &self.loaded.config.plan).map_err(core("replanning for the goal"))
        };
        let mut thetas = vec![result.theta.clone()];
        let mut steps = vec![GoalStep { scale: 1.0, measured: measure(&result.theta) }];
        while steps.len() <= GOAL_STEPS {
            let last = &steps[steps.len() - 1];
            let Some(m) = last.measured else { break };
            if (m / wanted - 1.0).abs() < GOAL_TOLERANCE {
                break;
            }
            // The quantity grows with the scale: proportional at first,
            // then along the secant of the last two measured steps.
            let previous = steps.iter().rev().nth(1).and_then(|p| p.measured.map(|pm| (p.scale, pm)));
            let next = match previous {
                Some((ps, pm)) if (m - pm).abs() > 1e-9 * wanted => {
                    last.scale + (wanted - m) * (last.scale - ps) / (m - pm)
                }
                _ => last.scale * wanted / m,
            };
            if !(next.is_finite() && next > 0.0) {
                break;
            }
            let theta = scaled(next)?;
            steps.push(GoalStep { scale: next, measured: measure(&theta) });
            thetas.push(theta);
        }
        let miss = |s: &GoalStep| s.measured.map_or(f64::INFINITY, |m| (m / wanted - 1.0).abs());
        let chosen =
            (0..steps.len()).min_by(|&a, &b| miss(&steps[a]).total_cmp(&miss(&steps[b]))).unwrap_or(0);
        result.theta = thetas.swap_remove(chosen);
        result.rollouts += steps.len();
        let (_, estimate) = goal.velocity();
        let first = steered.borrow()[chosen];
        let steer = self.steer(goal, result, first)?;
        Ok(GoalRecord { estimate, wanted, steps, chosen, steer })
    }

    /// The weight of a one-joint shape offset around the target
    /// (`shape.around_target`, the last entry of `theta`) that brings the
    /// plant's steered quantity (the putt's aim error) to 0 (docs/arm.md
    /// §5, aim): from `first`, measured at weight 0, a probe at a third of
    /// `shape.bound`, then secant steps, one rollout each, until the
    /// quantity is within the goal's tolerance or [`GOAL_STEPS`] steps
    /// have run, each weight within the bound; `result.theta` gets the
    /// weight nearest 0 and counts the rollouts. `None` for another mode.
    fn steer(
        &self,
        goal: &dyn WarmGoal,
        result: &mut WarmStartResult,
        first: Option<f64>,
    ) -> Result<Option<SteerRecord>, Error> {
        let shape = &self.loaded.config.shape;
        let one_bump = self.loaded.config.optimizer.mode == Mode::MultiPhaseShape
            && shape.around_target.is_some()
            && shape.joints.len() == 1;
        let dim = self.param().dim();
        if !one_bump || first.is_none() {
            return Ok(None);
        }
        let mut theta = result.theta.clone();
        theta.resize(dim, 0.0);
        let measure = |weight: f64| {
            let mut t = theta.clone();
            t[dim - 1] = weight;
            goal.steer(&self.plant.rollout(&t))
        };
        let tolerance = goal.steer_tolerance();
        let steps = secant_to_zero(first, shape.bound, tolerance, measure);
        let miss = |s: &SteerStep| s.measured.map_or(f64::INFINITY, f64::abs);
        let chosen =
            (0..steps.len()).min_by(|&a, &b| miss(&steps[a]).total_cmp(&miss(&steps[b]))).unwrap_or(0);
        theta[dim - 1] = steps[chosen].offset;
        result.theta = theta;
        result.rollouts += steps.len() - 1;
        Ok(Some(SteerRecord { steps, chosen }))
    }

    /// The initial policy mean and covariance diagonal: the paper's (the
    /// demonstration's reproduction, `[optimizer.variance]`), or `warm`'s.
    pub fn initial_policy(&self, warm: Option<&WarmStartResult>) -> (Vec<f64>, Vec<f64>) {
        match warm {
            Some(w) => {
                // A shape offset starts at 0 with its cold variance.
                let dim = self.param().dim();
                let mut theta = w.theta.clone();
                theta.resize(dim, 0.0);
                let mut variance = w.variance.clone();
                variance.resize(dim, self.loaded.config.optimizer.variance.offset);
                (theta, variance)
            }
            None => (self.param().initial_mean(), self.cold_variance()),
        }
    }

    /// A fresh optimizer starting from [`Setup::initial_policy`]: RWR, or
    /// CMA-ES with `optimizer.method = "cmaes"` (whose initial covariance
    /// matrix is the same diagonal, scaled by `optimizer.cmaes.sigma`).
    pub fn optimizer(&self, warm: Option<&WarmStartResult>) -> Result<Optimizer, Error> {
        let o = &self.loaded.config.optimizer;
        let (mean, variance) = self.initial_policy(warm);
        let (samples, seed, bounds) = (o.samples, o.seed, Some(self.param().bounds()));
        Ok(match o.method {
            Method::Rwr => {
                let settings =
                    RwrSettings { mean, variance, samples, seed, bounds, min_variance: o.min_variance };
                Optimizer::Rwr(settings.check().map_err(core("starting the optimizer"))?)
            }
            Method::Cmaes => {
                let settings = CmaesSettings { mean, variance, samples, seed, bounds, sigma: o.cmaes.sigma };
                Optimizer::Cmaes(settings.check().map_err(core("starting CMA-ES"))?)
            }
        })
    }
}

/// A run's rollouts: `theta` executed by the plant, rewarded by the task.
impl Evaluator for Setup {
    fn evaluate(&self, theta: &[f64]) -> Outcome {
        self.scored(self.plant.rollout(theta))
    }
}

impl Setup {
    /// `measured` scored by the task, tested for success only where
    /// `optimizer.stop` counts it (so that records without the rule hold
    /// no success flag).
    fn scored(&self, measured: crate::plant::Measured) -> Outcome {
        if self.loaded.config.optimizer.stop.enabled() {
            self.task.outcome(measured)
        } else {
            self.task.score(measured)
        }
    }

    /// True when the rollouts run one at a time, each saved in the
    /// checkpoint once finished: a plant or a task that may not run them
    /// in parallel (a robot, a person at the prompt).
    pub fn one_at_a_time(&self) -> bool {
        !self.plant.parallel() || !self.task.parallel()
    }

    /// Why the run cannot go on (the plant's fault, then the task's), once
    /// it cannot.
    pub fn fault(&self) -> Option<String> {
        self.plant.fault().or_else(|| self.task.fault())
    }

    /// What the plant and the task add to the run's outputs.
    pub fn extensions(&self) -> Vec<&dyn Extension> {
        self.plant.extension().into_iter().chain(self.task.extension()).collect()
    }

    /// `theta` executed whole by the plant, with the task's outcome;
    /// errors name it `what`.
    pub fn execute(&self, theta: &[f64], what: &str) -> Result<Scored, Error> {
        let execution = self.plant.execute(theta, what)?;
        let outcome = self.scored(execution.measured.clone());
        if let Some(message) = self.task.fault() {
            return Err(Error::Plant { what: format!("measuring {what}"), message });
        }
        Ok(Scored { execution, outcome })
    }
}

/// An execution and how the task scored it.
#[derive(Debug, Clone)]
pub struct Scored {
    /// What the plant executed and measured.
    pub execution: Execution,
    /// The task's reward of it.
    pub outcome: Outcome,
}

/// Largest number of secant steps towards a plant's goal after the
/// corrected plan's own rollout.
pub const GOAL_STEPS: usize = 3;

/// A measured quantity within this of the goal, relative, ends the steps.
pub const GOAL_TOLERANCE: f64 = 0.01;

/// Secant steps of a weight in `[-bound, bound]` on `measure`'s quantity
/// towards 0: the first step is `first`, measured at weight 0, the second
/// a probe at `bound / 3` (the response's slope is the plant's; a long
/// baseline, against the simulator's steps of the response), then along
/// the secant of the last two measured steps (clamped to the bound), until
/// a step measures within `tolerance` of 0 or [`GOAL_STEPS`] steps have
/// followed the first. Each step after the first is one call of `measure`.
pub(crate) fn secant_to_zero(
    first: Option<f64>,
    bound: f64,
    tolerance: f64,
    mut measure: impl FnMut(f64) -> Option<f64>,
) -> Vec<SteerStep> {
    let mut steps = vec![SteerStep { offset: 0.0, measured: first }];
    while steps.len() <= GOAL_STEPS {
        let last = &steps[steps.len() - 1];
        let Some(m) = last.measured else { break };
        if m.abs() <= tolerance {
            break;
        }
        let previous = steps.iter().rev().nth(1).and_then(|p| p.measured.map(|pm| (p.offset, pm)));
        let next = match previous {
            Some((po, pm)) if m != pm => last.offset - m * (last.offset - po) / (m - pm),
            Some(_) => break,
            None => bound / 3.0,
        };
        let next = next.clamp(-bound, bound);
        if !next.is_finite() || steps.iter().any(|s| s.offset == next) {
            break;
        }
        steps.push(SteerStep { offset: next, measured: measure(next) });
    }
    steps
}

/// The targets the warm start plans for: the first one's velocity replaced
/// by the plant's goal's, if it has one.
fn warm_targets(targets: &[Target], plant: &dyn Plant) -> Vec<Target> {
    let mut targets = targets.to_vec();
    if let Some(goal) = plant.warm_goal() {
        let (velocity, _) = goal.velocity();
        targets[0].velocity = DVector::from_vec(velocity);
    }
    targets
}

/// A run's rollouts on the phase parameters alone: every `theta` gets a
/// zero shape offset up to `dim` entries (the warm start of
/// `multi_phase_shape`; nothing is added for `multi_phase`).
struct ZeroOffset<'a> {
    rollouts: &'a Setup,
    dim: usize,
}

impl Evaluator for ZeroOffset<'_> {
    fn evaluate(&self, theta: &[f64]) -> Outcome {
        if theta.len() >= self.dim {
            return self.rollouts.evaluate(theta);
        }
        let mut padded = theta.to_vec();
        padded.resize(self.dim, 0.0);
        self.rollouts.evaluate(&padded)
    }
}

/// The recording at its own rate or the reproduction at the primitive's step.
pub(crate) fn reference_trajectory(demo: &Demonstration, reference: Reference) -> (&DMatrix<f64>, f64) {
    match reference {
        Reference::Recording => (&demo.recording.positions, 1.0 / demo.rate),
        Reference::Reproduction => (&demo.reproduction, demo.sampled.dt),
    }
}

/// How many times `q` crosses `position` (docs/method.md §2.5).
fn crossing_count(q: &[f64], position: f64) -> usize {
    let mut counter = CrossingCounter::new(position, usize::MAX).expect("counted from 1");
    q.iter().for_each(|&x| _ = counter.push(x));
    counter.seen()
}

/// `target`'s crossing velocities on the recording and on the reproduction.
fn original_velocity(demo: &Demonstration, target: &Target) -> Result<OriginalVelocity, Error> {
    let velocity = |reference| {
        let (q, dt) = reference_trajectory(demo, reference);
        target
            .crossing_on(q, dt)
            .map(|c| c.map(|c| c.velocity.iter().copied().collect()))
            .map_err(core("measuring the original crossing"))
    };
    Ok(OriginalVelocity {
        recording: velocity(Reference::Recording)?,
        reproduction: velocity(Reference::Reproduction)?,
    })
}

/// `exp(-x)` is 0 in `f64` for `x` beyond this (745.1): a reward this far
/// from its target is exactly 0.
const REWARD_UNDERFLOW: f64 = 745.0;

/// A warning when the original movement's reward is exactly 0 (`beta`
/// times its distance to the target beyond [`REWARD_UNDERFLOW`]): then so
/// is every sample's near it, and reward-weighted regression cannot move.
fn underflow_warning(loaded: &LoadedConfig, targets: &[BuiltTarget]) -> Option<String> {
    // Every target's gaps: the reward's distance is over all of them.
    let mut gaps = Vec::new();
    for t in targets {
        let v = t.original_velocity.recording.as_ref()?;
        gaps.extend(v.iter().zip(t.target.velocity.iter()).map(|(a, b)| (a - b).abs()));
    }
    // Scaled so that a far target (ratio 1e300) does not overflow to inf.
    let largest = gaps.iter().copied().fold(0.0, f64::max);
    let distance = if largest > 0.0 {
        largest * gaps.iter().map(|g| (g / largest).powi(2)).sum::<f64>().sqrt()
    } else {
        0.0
    };
    let beta = loaded.config.task.beta;
    (loaded.config.task.kind == crate::config::VELOCITY_TASK && beta * distance > REWARD_UNDERFLOW).then(|| {
        format!(
            "the target is {distance:.4e} rad/s from the original crossing velocity: with task.beta = {beta} every reward near the original is exactly 0 (beta x distance = {:.4e} > {REWARD_UNDERFLOW}), so the optimizer cannot learn; lower task.beta below {:.3e} or ask for a nearer target.ratio",
            beta * distance,
            REWARD_UNDERFLOW / distance
        )
    })
}

/// Largest relative difference between the reproduction's and the
/// recording's crossing velocity of the joint of interest that passes
/// without a warning.
pub const REPRODUCTION_TOLERANCE: f64 = 0.05;

/// A warning when the primitive's reproduction misses the recording's
/// crossing velocity of `joint` by more than [`REPRODUCTION_TOLERANCE`],
/// naming the finer shape bases (same overlap of neighbouring functions)
/// that would meet it.
fn reproduction_warning(
    loaded: &LoadedConfig,
    demo: &Demonstration,
    original: &OriginalVelocity,
    target: &Target,
) -> Result<Option<String>, Error> {
    let (joint, position) = (target.joint, target.position);
    let (Some(recording), Some(reproduction)) = (&original.recording, &original.reproduction) else {
        return Ok(None);
    };
    let miss = |v: f64| (v - recording[joint]).abs() / recording[joint].abs();
    if miss(reproduction[joint]) <= REPRODUCTION_TOLERANCE {
        return Ok(None);
    }
    let p = &loaded.config.primitive;
    let t0 = loaded.config.demonstration.resample;
    let z = uniform_phase(t0).map_err(core("the uniform phase"))?;
    let fits = [30, 40, 60, 80, 120].into_iter().filter(|&n| n > p.n && n <= t0).find_map(|n| {
        let spacing = (p.n as f64 - 1.0) / (n as f64 - 1.0);
        let settings = FitSettings { n, variance: p.variance * spacing * spacing, ridge: p.ridge };
        let fit = Primitive::fit(&demo.sampled.positions, &settings).ok()?;
        let q = fit.primitive.trajectory(&z, 1.0).ok()?;
        let v = target.crossing_on(&q, demo.sampled.dt).ok()??.velocity[joint];
        (miss(v) <= REPRODUCTION_TOLERANCE).then_some((settings, v))
    });
    let advice = match fits {
        Some((s, v)) => format!(
            "primitive.n = {} with primitive.variance = {:.4} (the same overlap of neighbouring basis functions) reproduces {v:.4} rad/s",
            s.n, s.variance
        ),
        None => "no finer basis of the same overlap up to 120 functions gets within the tolerance".into(),
    };
    Ok(Some(format!(
        "the primitive's reproduction crosses {position} rad at {:.4} rad/s, the recording at {:.4} rad/s ({:.1}% apart, more than {}%): the shape basis smooths the movement there; {advice}",
        reproduction[joint],
        recording[joint],
        100.0 * miss(reproduction[joint]),
        100.0 * REPRODUCTION_TOLERANCE
    )))
}

/// One configured target, built.
struct BuiltTarget {
    /// 0-based joint of interest.
    joint: usize,
    target: Target,
    original_velocity: OriginalVelocity,
}

/// Target `index` of the config: its joint checked against the
/// demonstration, its velocities measured on its reference.
fn built_target(loaded: &LoadedConfig, demo: &Demonstration, index: usize) -> Result<BuiltTarget, Error> {
    let targets = &loaded.config.target;
    let t = &targets.all()[index];
    let joints = demo.names().len();
    if t.joint > joints {
        let message = format!(
            "is {}, but the demonstration has {joints} joints ({})",
            t.joint,
            demo.names().join(", ")
        );
        return Err(loaded.error_at(&targets.key(index, "joint"), message).into());
    }
    let joint = t.joint - 1;
    let (reference, dt) = reference_trajectory(demo, t.reference);
    let unset = Target::new(joint, t.position, DVector::zeros(0)).at_crossing(t.crossing);
    let target = match unset.clone().with_ratio_of(reference, dt, t.ratio.unwrap_or(1.0)) {
        Ok(target) => wanted_velocity(loaded, demo, index, target)?,
        Err(phasemp_core::reward::RewardError::OriginalDoesNotCross { .. }) => {
            let q = reference.column(joint);
            let count = crossing_count(q.as_slice(), t.position);
            let (key, message) = if count == 0 {
                let message = format!(
                    "the demonstration's joint {} ({}) never passes {} rad (its range is {:.4} to {:.4} rad)",
                    t.joint,
                    demo.names()[joint],
                    t.position,
                    q.min(),
                    q.max()
                );
                ("position", message)
            } else {
                let message = format!(
                    "is {}, but the demonstration's joint {} ({}) passes {} rad {count} time{}",
                    t.crossing,
                    t.joint,
                    demo.names()[joint],
                    t.position,
                    if count == 1 { "" } else { "s" }
                );
                ("crossing", message)
            };
            return Err(loaded.error_at(&targets.key(index, key), message).into());
        }
        Err(e) => return Err(core("building the target")(e)),
    };
    let original_velocity = original_velocity(demo, &unset)?;
    Ok(BuiltTarget { joint, target, original_velocity })
}

/// `target` (the original crossing velocity, times the ratio) with
/// `target.velocity` in place, if the config gives it.
fn wanted_velocity(
    loaded: &LoadedConfig,
    demo: &Demonstration,
    index: usize,
    mut target: Target,
) -> Result<Target, Error> {
    use crate::config::TargetVelocity;
    let targets = &loaded.config.target;
    match &targets.all()[index].velocity {
        None => {}
        Some(TargetVelocity::Joint(v)) => target.velocity[target.joint] = *v,
        Some(TargetVelocity::Every(v)) if v.len() == target.velocity.len() => {
            target.velocity.iter_mut().zip(v).for_each(|(t, v)| *t = *v);
        }
        Some(TargetVelocity::Every(v)) => {
            let names = demo.names();
            let message = format!(
                "has {} entries, expected a number or one per joint ({}: {})",
                v.len(),
                names.len(),
                names.join(", ")
            );
            return Err(loaded.error_at(&targets.key(index, "velocity"), message).into());
        }
    }
    Ok(target)
}

#[cfg(test)]
mod tests {
    use super::secant_to_zero;

    /// A response linear in the weight, `e0 + k a`: the probe and one
    /// secant step find its root `-e0 / k` (to rounding), in three steps.
    #[test]
    fn the_steering_steps_find_the_root_of_a_linear_response() {
        let (e0, k, bound) = (-0.02, 0.25, 0.15);
        let mut calls = Vec::new();
        let steps = secant_to_zero(Some(e0), bound, 1e-9, |a| {
            calls.push(a);
            Some(e0 + k * a)
        });
        let offsets: Vec<f64> = steps.iter().map(|s| s.offset).collect();
        assert_eq!(offsets.len(), 3, "{offsets:?}");
        assert_eq!((offsets[0], offsets[1]), (0.0, bound / 3.0));
        assert!((offsets[2] - 0.08).abs() < 1e-12, "{offsets:?}");
        assert!(steps[2].measured.unwrap().abs() < 1e-12);
        assert_eq!(calls, offsets[1..]);
    }

    /// A root beyond the bound: the weight stops at the bound; a quantity
    /// within the tolerance at first, or not measured, takes no step.
    #[test]
    fn the_steering_stays_within_the_bound_and_stops_when_near_enough() {
        let (e0, k, bound) = (-0.05, 0.25, 0.15);
        let steps = secant_to_zero(Some(e0), bound, 1e-9, |a| Some(e0 + k * a));
        let offsets: Vec<f64> = steps.iter().map(|s| s.offset).collect();
        assert_eq!(offsets, [0.0, bound / 3.0, bound]);
        let steps = secant_to_zero(Some(-e0), bound, 1e-9, |a| Some(-e0 - k * a));
        assert_eq!(steps.last().unwrap().offset, 0.15);
        let never = |_: f64| -> Option<f64> { panic!("no step was needed") };
        assert_eq!(secant_to_zero(Some(0.001), bound, 0.002, never).len(), 1);
        assert_eq!(secant_to_zero(None, bound, 0.002, never).len(), 1);
        // A probe that measures nothing ends the steps there.
        assert_eq!(secant_to_zero(Some(0.01), bound, 0.002, |_| None).len(), 2);
    }
}
