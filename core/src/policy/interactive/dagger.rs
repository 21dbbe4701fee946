//! DAgger (Ross et al. 2011): the learner drives, the expert labels, the pairs aggregate.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::policy::learn::{Learner, PolicyData};
use crate::policy::vehicle::Pose;

use super::*;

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
pub(super) fn validation_cost(m: &DriveMetrics) -> f64 {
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
        return Err(Error::out_of_range("iterations", params.iterations, 0, 100));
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
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DaggerMix {
    pub beta: f64,
    pub steps: usize,
    pub seed: u64,
}

/// What one DAgger iteration produced.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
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
    // Shares of an iteration's work: the drive, the refit, the lap.
    let drive = crate::progress::stage(0.0, 0.3, || {
        task.drive(task.start(0.0), mix.steps, |_, pose, x| {
            if rng.random::<f64>() < mix.beta {
                (task.expert_action(pose), Who::Expert, 1.0)
            } else {
                let (u, p) = current.act(task, x);
                (u, Who::Learner, p.confidence)
            }
        })
    });
    crate::progress::check()?;
    for (pose, state) in drive.poses.iter().zip(&drive.states) {
        data.push(state.clone(), label(*pose));
    }
    let driver = crate::progress::stage(0.3, 0.6, || Driver::new(learner, data, task, mix.seed))?;
    let lap = crate::progress::stage(0.6, 1.0, || task.roll_out(&driver, task.lap_steps()));
    crate::progress::check()?;
    let validation = task.metrics(&lap, &driver, teacher);
    Ok(DaggerStep {
        driver,
        labelled_poses: drive.poses,
        lap,
        validation,
    })
}
