//! Driving with a policy, and the interactive fixes for behavioural
//! cloning's distribution shift: DAgger (Ross et al. 2011, Algorithm 3,
//! with β-mixing), confidence-based autonomy (Chernova & Veloso 2009,
//! Algorithm 2: confident execution + corrective demonstration), mixtures
//! and products of experts, and a learned forward model.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

use super::learn::{lwr_solve, Learner, Policy, PolicyData, Prediction, Scaler};
use super::road::Road;
use super::vehicle::{Pose, PurePursuit, Vehicle, DISCRETE_ACTIONS};
use crate::error::{Error, Result};

/// The driving task: road, vehicle, teacher.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Task {
    pub road: Road,
    pub vehicle: Vehicle,
    pub expert: PurePursuit,
}

impl Default for Task {
    fn default() -> Self {
        Self {
            road: Road::sample(),
            vehicle: Vehicle::default(),
            expert: PurePursuit::default(),
        }
    }
}

/// A learner's policy with how its output becomes a turn rate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Driver {
    pub policy: Policy,
    /// A classifier: its class is one of [`DISCRETE_ACTIONS`].
    pub discrete: bool,
}

/// What drove one drive's step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Who {
    Expert,
    Learner,
}

/// One drive: every step's pose, observation, action, who chose it, the
/// learner's confidence there.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Drive {
    pub poses: Vec<Pose>,
    pub states: Vec<Vec<f64>>,
    pub actions: Vec<f64>,
    pub who: Vec<Who>,
    pub confidences: Vec<f64>,
    /// Progress along the road (m) at each step.
    pub progress: Vec<f64>,
}

/// Per-drive measures.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DriveMetrics {
    /// Road travelled (m) before first leaving it (`|e| > width/2`); the
    /// whole distance when it never left.
    pub distance_before_leaving: f64,
    pub left_road: bool,
    pub mean_lateral_error: f64,
    pub off_road_fraction: f64,
    /// The learner's RMS action error against the expert on the states it
    /// visited itself, and on the teacher's states: the distribution-shift
    /// gap in numbers.
    pub error_on_own_states: f64,
    pub error_on_teacher_states: f64,
    /// Completed the road (a lap, or its end) without leaving it.
    pub completed: bool,
}

impl Driver {
    pub fn new(learner: &Learner, data: &PolicyData, task: &Task, seed: u64) -> Result<Self> {
        let discrete = learner.is_classifier();
        let policy = if discrete {
            learner.fit(&task.discretised(data), seed)?
        } else {
            learner.fit(data, seed)?
        };
        Ok(Self { policy, discrete })
    }

    /// The turn rate and confidence at observation `x`.
    pub fn act(&self, task: &Task, x: &[f64]) -> (f64, Prediction) {
        let p = self.policy.predict(x);
        let action = match (self.discrete, p.class) {
            (true, Some(c)) => DISCRETE_ACTIONS[c.min(2)] * task.vehicle.max_turn_rate,
            _ => p.action,
        };
        (action, p)
    }
}

impl Task {
    pub fn check(&self) -> Result<()> {
        self.vehicle.check()?;
        if !(self.expert.look_ahead.is_finite() && self.expert.look_ahead > 0.0) {
            return Err(Error::invalid("look_ahead", "must be > 0"));
        }
        Ok(())
    }

    /// The expert's turn rate at `pose`.
    pub fn expert_action(&self, pose: Pose) -> f64 {
        self.expert.action(&self.vehicle, &self.road, pose)
    }

    /// The class index of the discrete action nearest `omega`.
    pub fn class_of(&self, omega: f64) -> usize {
        let m = self.vehicle.max_turn_rate;
        (0..DISCRETE_ACTIONS.len())
            .min_by(|&a, &b| {
                (DISCRETE_ACTIONS[a] * m - omega)
                    .abs()
                    .total_cmp(&(DISCRETE_ACTIONS[b] * m - omega).abs())
            })
            .unwrap_or(1)
    }

    /// The data with each turn rate replaced by its class.
    pub fn discretised(&self, data: &PolicyData) -> PolicyData {
        PolicyData {
            states: data.states.clone(),
            actions: data
                .actions
                .iter()
                .map(|a| self.class_of(*a) as f64)
                .collect(),
            weights: data.weights.clone(),
        }
    }

    /// The start pose: arc length 0, `lateral` left of the centre line.
    pub fn start(&self, lateral: f64) -> Pose {
        self.vehicle.start(&self.road, 0.0, lateral)
    }

    /// Steps that cover the road once (a lap; its length on an open road)
    /// at the vehicle's speed.
    pub fn lap_steps(&self) -> usize {
        (self.road.length() / (self.vehicle.speed * self.vehicle.dt)).ceil() as usize
    }

    /// Drives `steps` from `start`; `choose(step, pose, observation)` gives
    /// the turn rate, who chose it, and the learner's confidence. A drive
    /// ends early once the vehicle is lost (three widths off the road) or
    /// reaches an open road's end.
    pub fn drive(
        &self,
        start: Pose,
        steps: usize,
        mut choose: impl FnMut(usize, Pose, &[f64]) -> (f64, Who, f64),
    ) -> Drive {
        let mut drive = Drive::default();
        let mut pose = start;
        let mut last_s = self.road.project([pose.x, pose.y]).s;
        let mut progress = 0.0;
        let length = self.road.length();
        for step in 0..steps {
            let x = self.vehicle.observe(&self.road, pose);
            let (action, who, confidence) = choose(step, pose, &x);
            drive.poses.push(pose);
            drive.states.push(x.to_vec());
            drive.actions.push(action);
            drive.who.push(who);
            drive.confidences.push(confidence);
            drive.progress.push(progress);
            pose = self.vehicle.step(pose, action);
            let p = self.road.project([pose.x, pose.y]);
            let mut ds = p.s - last_s;
            if self.road.closed {
                // Across the lap's seam.
                if ds < -0.5 * length {
                    ds += length;
                } else if ds > 0.5 * length {
                    ds -= length;
                }
            }
            progress += ds;
            last_s = p.s;
            if p.lateral.abs() > 3.0 * self.road.width
                || (!self.road.closed && p.s >= length - 1e-9)
            {
                break;
            }
        }
        drive
    }

    /// The teacher's demonstrations: `drives` drives of `steps` from starts
    /// offset across the road (so the data cover some width), the expert
    /// driving, with small steering noise (σ = `noise` rad/s) as a person's.
    pub fn expert_demos(&self, drives: usize, steps: usize, noise: f64, seed: u64) -> PolicyData {
        let mut rng = Pcg64::seed_from_u64(seed);
        let mut data = PolicyData::default();
        for d in 0..drives {
            let lateral = if drives > 1 {
                (d as f64 / (drives - 1) as f64 - 0.5) * 0.5 * self.road.width
            } else {
                0.0
            };
            let drive = self.drive(self.start(lateral), steps, |_, pose, _| {
                let u = self.expert_action(pose);
                let jitter = if noise > 0.0 {
                    noise * (rng.random::<f64>() * 2.0 - 1.0) * 3f64.sqrt()
                } else {
                    0.0
                };
                (u + jitter, Who::Expert, 1.0)
            });
            // The label is the expert's clean action at each visited state.
            for (pose, state) in drive.poses.iter().zip(&drive.states) {
                data.push(state.clone(), self.expert_action(*pose));
            }
        }
        data
    }

    /// The learner alone for `steps` from the start.
    pub fn roll_out(&self, driver: &Driver, steps: usize) -> Drive {
        self.drive(self.start(0.0), steps, |_, _, x| {
            let (u, p) = driver.act(self, x);
            (u, Who::Learner, p.confidence)
        })
    }

    /// The measures of a drive of `driver` (`teacher`: the teacher's pairs,
    /// for the error on the teacher's states).
    pub fn metrics(&self, drive: &Drive, driver: &Driver, teacher: &PolicyData) -> DriveMetrics {
        self.metrics_of(drive, &|_, x: &[f64]| driver.act(self, x).0, teacher, None)
    }

    /// [`Self::metrics`] of any policy `act(pose, x) → turn rate` (a
    /// mixture or product of experts; the pose, where known, for a gate that
    /// reads it), `teacher_poses` the poses of the teacher's pairs if known.
    pub fn metrics_of(
        &self,
        drive: &Drive,
        act: &dyn Fn(Option<Pose>, &[f64]) -> f64,
        teacher: &PolicyData,
        teacher_poses: Option<&[Pose]>,
    ) -> DriveMetrics {
        let half = 0.5 * self.road.width;
        let n = drive.states.len().max(1) as f64;
        let laterals: Vec<f64> = drive.states.iter().map(|s| s[0]).collect();
        let first_off = laterals.iter().position(|e| e.abs() > half);
        let end_progress = drive.progress.last().copied().unwrap_or(0.0);
        let distance_before_leaving = first_off.map_or(end_progress, |i| drive.progress[i]);
        let rms = |errors: &mut dyn Iterator<Item = f64>| -> f64 {
            let (mut sq, mut count) = (0.0, 0usize);
            for e in errors {
                sq += e * e;
                count += 1;
            }
            (sq / count.max(1) as f64).sqrt()
        };
        let own = rms(&mut drive
            .states
            .iter()
            .zip(&drive.poses)
            .map(|(s, p)| act(Some(*p), s) - self.expert_action(*p)));
        // At most 500 of the teacher's states (evenly spaced): the gap is a
        // mean, and the check stays cheap inside DAgger's loop.
        let stride = teacher.len().div_ceil(500).max(1);
        let poses = teacher_poses.filter(|p| p.len() == teacher.len());
        let teacher_error = rms(&mut (0..teacher.len())
            .step_by(stride)
            .map(|i| act(poses.map(|p| p[i]), &teacher.states[i]) - teacher.actions[i]));
        DriveMetrics {
            distance_before_leaving,
            left_road: first_off.is_some(),
            mean_lateral_error: laterals.iter().map(|e| e.abs()).sum::<f64>() / n,
            off_road_fraction: laterals.iter().filter(|e| e.abs() > half).count() as f64 / n,
            error_on_own_states: own,
            error_on_teacher_states: teacher_error,
            completed: first_off.is_none()
                && end_progress >= self.road.length() - 2.0 * self.vehicle.speed * self.vehicle.dt,
        }
    }
}

/// DAgger's β schedule: β₁ = 1 (the first iteration is the teacher's
/// demonstrations), then `β_i` for `i ≥ 2`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum BetaSchedule {
    /// `β_i = 0` for `i ≥ 2` (Ross et al.'s simplest choice).
    ZeroAfterFirst,
    /// `β_i = p^(i−1)`.
    Decay { p: f64 },
}

impl BetaSchedule {
    pub fn beta(self, iteration: usize) -> f64 {
        match self {
            _ if iteration <= 1 => 1.0,
            Self::ZeroAfterFirst => 0.0,
            Self::Decay { p } => p.clamp(0.0, 1.0).powi((iteration - 1) as i32),
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DaggerParams {
    /// Iterations after the first (the teacher's demonstrations).
    pub iterations: usize,
    /// Steps of each iteration's drive (whose states the expert labels).
    pub steps: usize,
    pub beta: BetaSchedule,
    pub seed: u64,
}

impl Default for DaggerParams {
    fn default() -> Self {
        Self {
            iterations: 5,
            steps: 0,
            beta: BetaSchedule::Decay { p: 0.5 },
            seed: 0,
        }
    }
}

/// One DAgger iteration: the learner π̂ᵢ fitted on everything so far and
/// how it drives alone (the validation), the labels it was fitted on, and
/// the β of the mixture this iteration then drove to collect new states.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DaggerIteration {
    pub iteration: usize,
    pub beta: f64,
    pub labels: usize,
    pub validation: DriveMetrics,
}

#[derive(Clone, Debug)]
pub struct DaggerRun {
    pub iterations: Vec<DaggerIteration>,
    /// The index (into `iterations`) of the best learner on validation.
    pub best: usize,
    pub driver: Driver,
    pub data: PolicyData,
}

/// How good a validation drive is (lower is better): leaving the road
/// dominates, then the lateral error.
fn validation_cost(m: &DriveMetrics) -> f64 {
    m.off_road_fraction * 1e3 + m.mean_lateral_error - if m.completed { 1e6 } else { 0.0 }
}

/// DAgger from the teacher's pairs `initial` (iteration 1, β₁ = 1): each
/// further iteration fits π̂ᵢ on everything so far, drives the mixture
/// `βᵢπ* + (1 − βᵢ)π̂ᵢ` (per step the expert's action with probability
/// βᵢ), has the expert label every state visited, aggregates, and finally
/// returns the best π̂ᵢ on validation (π̂ᵢ driving alone a lap).
/// `label(pose)` is the teacher (the scripted expert, or the user's labels).
pub fn dagger(
    task: &Task,
    learner: &Learner,
    initial: &PolicyData,
    params: &DaggerParams,
    mut label: impl FnMut(Pose) -> f64,
) -> Result<DaggerRun> {
    task.check()?;
    initial.check()?;
    if params.iterations > 100 {
        return Err(Error::invalid("iterations", "at most 100"));
    }
    let steps = if params.steps == 0 {
        task.lap_steps()
    } else {
        params.steps
    };
    let mut rng = Pcg64::seed_from_u64(params.seed);
    let mut data = initial.clone();
    let first = Driver::new(learner, &data, task, params.seed)?;
    let mut iterations = vec![DaggerIteration {
        iteration: 1,
        beta: params.beta.beta(2),
        labels: data.len(),
        validation: task.metrics(&task.roll_out(&first, task.lap_steps()), &first, initial),
    }];
    let mut drivers = vec![first];
    for i in 2..=params.iterations + 1 {
        let current = drivers.last().expect("the first driver is fitted above");
        let step = dagger_step(
            task,
            learner,
            current,
            &mut data,
            initial,
            DaggerMix {
                beta: params.beta.beta(i),
                steps,
                seed: params.seed,
            },
            &mut rng,
            &mut label,
        )?;
        iterations.push(DaggerIteration {
            iteration: i,
            beta: params.beta.beta(i + 1),
            labels: data.len(),
            validation: step.validation,
        });
        drivers.push(step.driver);
    }
    let best = iterations
        .iter()
        .enumerate()
        .min_by(|a, b| {
            validation_cost(&a.1.validation).total_cmp(&validation_cost(&b.1.validation))
        })
        .map_or(0, |(i, _)| i);
    Ok(DaggerRun {
        driver: drivers.swap_remove(best),
        iterations,
        best,
        data,
    })
}

/// How one DAgger iteration drives: the mixture's β, the drive's length,
/// the seed of the fit.
#[derive(Clone, Copy, Debug)]
pub struct DaggerMix {
    pub beta: f64,
    pub steps: usize,
    pub seed: u64,
}

/// What one DAgger iteration produced.
#[derive(Clone, Debug)]
pub struct DaggerStep {
    /// π̂ᵢ₊₁, fitted on the aggregated data.
    pub driver: Driver,
    /// Where each pair labelled this iteration was visited.
    pub labelled_poses: Vec<Pose>,
    /// π̂ᵢ₊₁ driving a lap alone, and its measures.
    pub lap: Drive,
    pub validation: DriveMetrics,
}

/// One DAgger iteration from π̂ᵢ (`current`, fitted on `data`), as the
/// studio runs it per click: drive the mixture `βπ* + (1 − β)π̂ᵢ` (per step
/// the expert's action with probability β), have `label(pose)` label every
/// state visited, aggregate them into `data`, fit π̂ᵢ₊₁ and validate it by
/// a lap alone (its error on the teacher's states measured on `teacher`).
#[allow(clippy::too_many_arguments)]
pub fn dagger_step(
    task: &Task,
    learner: &Learner,
    current: &Driver,
    data: &mut PolicyData,
    teacher: &PolicyData,
    mix: DaggerMix,
    rng: &mut impl Rng,
    mut label: impl FnMut(Pose) -> f64,
) -> Result<DaggerStep> {
    let drive = task.drive(task.start(0.0), mix.steps, |_, pose, x| {
        if rng.random::<f64>() < mix.beta {
            (task.expert_action(pose), Who::Expert, 1.0)
        } else {
            let (u, p) = current.act(task, x);
            (u, Who::Learner, p.confidence)
        }
    });
    for (pose, state) in drive.poses.iter().zip(&drive.states) {
        data.push(state.clone(), label(*pose));
    }
    let driver = Driver::new(learner, data, task, mix.seed)?;
    let lap = task.roll_out(&driver, task.lap_steps());
    let validation = task.metrics(&lap, &driver, teacher);
    Ok(DaggerStep {
        driver,
        labelled_poses: drive.poses,
        lap,
        validation,
    })
}

/// One lap of confidence-based autonomy.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CbaLap {
    pub lap: usize,
    /// Demonstrations the learner asked for in this lap.
    pub requests: usize,
    /// Refits during the lap (the one after it not counted).
    pub refits: usize,
    pub labels: usize,
    pub metrics: DriveMetrics,
}

#[derive(Clone, Debug)]
pub struct CbaRun {
    pub laps: Vec<CbaLap>,
    pub driver: Driver,
    pub data: PolicyData,
    /// Where each pair added to `data` was demonstrated.
    pub poses: Vec<Pose>,
}

/// CBA refits once the pairs have grown by this share since the last fit
/// (at least one pair): after every demonstration while the data are
/// small, then in batches, so a lap of `L` requests from `n₀` pairs costs
/// about `ln((n₀ + L)/n₀) / ln(1 + share)` fits instead of `L`.
pub const CBA_REFIT_GROWTH: f64 = 0.05;

/// The most fit work (see [`Learner::fit_work`]) one CBA lap's refits may
/// take together: two of the largest fits (a second natively). Past it the lap goes on with
/// the last policy, still asking and recording demonstrations (the studio
/// refits on all of them after the lap).
pub const CBA_LAP_FIT_WORK: f64 = 2.0 * super::learn::MAX_FIT_WORK;

/// Confidence-based autonomy: the learner drives while its confidence is
/// at least `threshold`; below it, it stops and asks — the teacher's action
/// is executed and the pair added, and the policy refitted (Chernova &
/// Veloso refit after each demonstration; here after each while the data
/// are small, then once they grew by [`CBA_REFIT_GROWTH`], within
/// [`CBA_LAP_FIT_WORK`] a lap). `laps` laps, each from the start.
pub fn confidence_based_autonomy(
    task: &Task,
    learner: &Learner,
    initial: &PolicyData,
    threshold: f64,
    laps: usize,
    seed: u64,
    mut label: impl FnMut(Pose) -> f64,
) -> Result<CbaRun> {
    task.check()?;
    initial.check()?;
    if !(threshold.is_finite() && (0.0..=1.0).contains(&threshold)) || laps > 100 {
        return Err(Error::invalid(
            "cba",
            "threshold in [0, 1], at most 100 laps",
        ));
    }
    let mut data = initial.clone();
    let mut poses = Vec::new();
    let mut driver = Driver::new(learner, &data, task, seed)?;
    let mut fitted_on = data.len();
    let mut out = Vec::new();
    for lap in 1..=laps {
        let mut requests = 0;
        let mut failure = None;
        let mut lap_work = 0.0;
        let mut refits = 0;
        let drive = task.drive(task.start(0.0), task.lap_steps(), |_, pose, x| {
            let (u, p) = driver.act(task, x);
            if p.confidence >= threshold {
                return (u, Who::Learner, p.confidence);
            }
            requests += 1;
            let taught = label(pose);
            data.push(x.to_vec(), taught);
            poses.push(pose);
            let grown = data.len() - fitted_on;
            let due = grown as f64 >= (CBA_REFIT_GROWTH * fitted_on as f64).max(1.0);
            let work = learner.fit_work(&data);
            if due && failure.is_none() && lap_work + work <= CBA_LAP_FIT_WORK {
                lap_work += work;
                refits += 1;
                fitted_on = data.len();
                match Driver::new(learner, &data, task, seed) {
                    Ok(d) => driver = d,
                    Err(e) => failure = Some(e),
                }
            }
            (taught, Who::Expert, p.confidence)
        });
        if let Some(e) = failure {
            return Err(e);
        }
        if fitted_on != data.len() {
            driver = Driver::new(learner, &data, task, seed)?;
            fitted_on = data.len();
        }
        let metrics = task.metrics(&drive, &driver, initial);
        out.push(CbaLap {
            lap,
            requests,
            refits,
            labels: data.len(),
            metrics,
        });
    }
    Ok(CbaRun {
        laps: out,
        driver,
        data,
        poses,
    })
}

/// The lecture's mixture of experts `π(x) = Σ oᵢ(x)πᵢ(x) / Σ oᵢ(x)` with
/// each gate `oᵢ` the odds `c/(1 − c)` of its expert's confidence `c`;
/// expert `i` is trained on the pairs of the `i`-th of `parts` equal
/// stretches of the road.
pub struct MixtureOfExperts {
    pub experts: Vec<Driver>,
    /// The road part each expert was trained on, of `parts`.
    pub expert_parts: Vec<usize>,
    pub parts: usize,
}

impl MixtureOfExperts {
    pub fn fit(
        task: &Task,
        learner: &Learner,
        data: &PolicyData,
        poses: &[Pose],
        parts: usize,
        seed: u64,
    ) -> Result<Self> {
        data.check()?;
        if poses.len() != data.len() || !(1..=20).contains(&parts) {
            return Err(Error::invalid(
                "mixture",
                "one pose per pair and 1…20 parts",
            ));
        }
        let mut experts = Vec::new();
        let mut expert_parts = Vec::new();
        for part in 0..parts {
            let mut subset = PolicyData::default();
            for ((s, a), pose) in data.states.iter().zip(&data.actions).zip(poses) {
                if road_part(task, *pose, parts) == part {
                    subset.push(s.clone(), *a);
                }
            }
            if subset.len() >= 4 {
                experts.push(Driver::new(learner, &subset, task, seed)?);
                expert_parts.push(part);
            }
        }
        if experts.is_empty() {
            return Err(Error::invalid("mixture", "no part of the road has data"));
        }
        Ok(Self {
            experts,
            expert_parts,
            parts,
        })
    }

    /// The road part (of `parts`) at `pose`.
    pub fn part_at(&self, task: &Task, pose: Pose) -> usize {
        road_part(task, pose, self.parts)
    }

    /// Gated by where the vehicle is instead: the gate is 1 for the expert
    /// of the road part at `pose` and 0 for the others — a gate that knows
    /// what the observation does not say (where on the road the vehicle
    /// is). Where that part has no expert, the confidence gates decide.
    /// Returns the action and that expert's confidence.
    pub fn act_by_part(&self, task: &Task, pose: Pose, x: &[f64]) -> (f64, f64) {
        let part = self.part_at(task, pose);
        match self.expert_parts.iter().position(|&p| p == part) {
            Some(i) => {
                let (u, p) = self.experts[i].act(task, x);
                (u, p.confidence)
            }
            None => self.act(task, x),
        }
    }

    /// The gated action and the largest gate.
    pub fn act(&self, task: &Task, x: &[f64]) -> (f64, f64) {
        let mut num = 0.0;
        let mut den = 0.0;
        let mut top: f64 = 0.0;
        for e in &self.experts {
            let (u, p) = e.act(task, x);
            let gate = gate_of(p.confidence);
            num += gate * u;
            den += gate;
            top = top.max(p.confidence);
        }
        if den > 0.0 {
            (num / den, top)
        } else {
            (0.0, 0.0)
        }
    }
}

/// Which of `parts` equal stretches of the road `pose` is on.
fn road_part(task: &Task, pose: Pose, parts: usize) -> usize {
    let at = task.road.project([pose.x, pose.y]).s / task.road.length();
    ((at * parts as f64) as usize).min(parts.saturating_sub(1))
}

/// An expert's gate from its confidence `c`: the odds `c / (1 − c)`. For
/// LWR (`c = n/(n + 1)`) that is the kernel mass `n` itself, so the gates
/// weigh the experts by how much of their data lies near `x` (the
/// confidences saturate near 1 where several experts have data and would
/// weigh them almost alike).
fn gate_of(confidence: f64) -> f64 {
    let c = confidence.clamp(0.0, 1.0 - 1e-12);
    c / (1.0 - c)
}

/// The product of Gaussian experts `N(μᵢ, σᵢ²)`: precision-weighted,
/// `μ = Σ(μᵢ/σᵢ²) / Σ(1/σᵢ²)`, `σ² = 1 / Σ(1/σᵢ²)` (None when no expert
/// has a variance).
pub fn product_of_experts(predictions: &[Prediction]) -> Option<(f64, f64)> {
    let mut precision = 0.0;
    let mut weighted = 0.0;
    for p in predictions {
        if let Some(s) = p.std.filter(|s| *s > 0.0 && s.is_finite()) {
            precision += 1.0 / (s * s);
            weighted += p.action / (s * s);
        }
    }
    (precision > 0.0).then(|| (weighted / precision, 1.0 / precision))
}

/// The longest continuous drive in `poses` recorded one step apart: the
/// teacher's pairs are laps one after another, so a new lap (or a new
/// drive) starts where the pose jumps by more than `2 × step` (m).
/// Returns the half-open index range (empty without poses).
pub fn longest_continuous_run(poses: &[Pose], step: f64) -> std::ops::Range<usize> {
    let mut best = 0..0;
    let mut start = 0;
    for i in 1..=poses.len() {
        let jump = i == poses.len()
            || (poses[i].x - poses[i - 1].x).hypot(poses[i].y - poses[i - 1].y) > 2.0 * step;
        if jump {
            if i - start > best.len() {
                best = start..i;
            }
            start = i;
        }
    }
    best
}

/// A learned forward model `x' = f(x, u)`: LWR of each observation
/// dimension's change on `(x, u)`, the dimensions sharing one weighting of
/// the pairs, and how its error grows with the prediction horizon.
pub struct ForwardModel {
    scaler: Scaler,
    /// The inputs `(x, u)`, scaled.
    inputs: Vec<Vec<f64>>,
    /// Per observation dimension, its change over each transition.
    changes: Vec<Vec<f64>>,
    bandwidth: f64,
}

/// The most transitions a forward model learns from (the drive's first):
/// each LWR prediction weighs all of them, and the error by horizon makes
/// `starts × horizon` predictions.
pub const FORWARD_MODEL_PAIRS: usize = 1000;

/// The most starts [`ForwardModel::error_by_horizon`] averages over (every
/// fifth state, or evenly spaced when there are more).
pub const FORWARD_MODEL_STARTS: usize = 100;

impl ForwardModel {
    /// From a drive's consecutive states and actions (the first
    /// [`FORWARD_MODEL_PAIRS`] transitions).
    pub fn fit(drive: &Drive, bandwidth: f64) -> Result<Self> {
        let n = drive.states.len().min(drive.actions.len());
        if n < 3 {
            return Err(Error::TooFewSamples { needed: 3, got: n });
        }
        if !(bandwidth.is_finite() && bandwidth > 0.0) {
            return Err(Error::invalid("bandwidth", "must be > 0"));
        }
        let n = n.min(FORWARD_MODEL_PAIRS + 1);
        let inputs: Vec<Vec<f64>> = (0..n - 1)
            .map(|i| {
                let mut v = drive.states[i].clone();
                v.push(drive.actions[i]);
                v
            })
            .collect();
        let d = drive.states[0].len();
        let changes: Vec<Vec<f64>> = (0..d)
            .map(|k| {
                (0..n - 1)
                    .map(|i| drive.states[i + 1][k] - drive.states[i][k])
                    .collect()
            })
            .collect();
        // The checks a policy's pairs get (lengths, finite values).
        for targets in &changes {
            PolicyData::new(inputs.clone(), targets.clone())?;
        }
        let scaler = Scaler::fit(&inputs);
        Ok(Self {
            inputs: inputs.iter().map(|s| scaler.apply(s)).collect(),
            scaler,
            changes,
            bandwidth,
        })
    }

    pub fn predict(&self, x: &[f64], u: f64) -> Vec<f64> {
        let mut input = x.to_vec();
        input.push(u);
        let outputs: Vec<&[f64]> = self.changes.iter().map(Vec::as_slice).collect();
        let (change, _) = lwr_solve(
            &self.inputs,
            &outputs,
            &self.scaler.apply(&input),
            self.bandwidth,
        );
        x.iter().zip(&change).map(|(v, c)| v + c).collect()
    }

    /// The mean error (Euclidean, observation units) of predictions `h`
    /// steps ahead for `h = 1…horizon`, from every fifth start of `drive`
    /// (at most [`FORWARD_MODEL_STARTS`], evenly spaced) with its recorded
    /// actions. Each start is rolled forward once, its error at every `h`
    /// recorded on the way.
    pub fn error_by_horizon(&self, drive: &Drive, horizon: usize) -> Vec<f64> {
        let n = drive.states.len().min(drive.actions.len() + 1);
        let stride = n.div_ceil(FORWARD_MODEL_STARTS).max(5);
        let mut total = vec![0.0; horizon];
        let mut count = vec![0usize; horizon];
        for start in (0..n.saturating_sub(1)).step_by(stride) {
            let mut x = drive.states[start].clone();
            for h in 1..=horizon.min(n - 1 - start) {
                x = self.predict(&x, drive.actions[start + h - 1]);
                let truth = &drive.states[start + h];
                total[h - 1] += x
                    .iter()
                    .zip(truth)
                    .map(|(a, b)| (a - b).powi(2))
                    .sum::<f64>()
                    .sqrt();
                count[h - 1] += 1;
            }
        }
        total
            .iter()
            .zip(&count)
            .map(|(t, c)| t / (*c).max(1) as f64)
            .collect()
    }
}
