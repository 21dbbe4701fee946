//! Driving with a policy, and the interactive fixes for behavioural
//! cloning's distribution shift: DAgger (Ross et al. 2011, Algorithm 3,
//! with β-mixing), confidence-based autonomy (Chernova & Veloso 2009,
//! Algorithm 2: confident execution + corrective demonstration), mixtures
//! and products of experts, and a learned forward model.

mod cba;
mod dagger;
mod experts;
mod forward;

pub use cba::*;
pub use dagger::*;
pub use experts::*;
pub use forward::*;

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

use super::learn::{Learner, Policy, PolicyData, Prediction, MAX_LAP_WORK};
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
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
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
        let steps = task.lap_steps();
        let work = steps as f64 * policy.predict_work();
        if work > MAX_LAP_WORK {
            return Err(Error::invalid(
                "learner",
                format!(
                    "a lap of {steps} steps with {} on {} pairs predicts ~{work:.1e} operations, more than a lap may take ({MAX_LAP_WORK:.0e}): {}",
                    learner.label(),
                    data.len(),
                    learner.what_to_lower()
                ),
            ));
        }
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
            return Err(Error::not_positive("look_ahead", self.expert.look_ahead));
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
            // A drive cannot fail: cancelled, it stops, and its caller checks.
            if crate::progress::report(step as f64 / steps as f64).is_err() {
                break;
            }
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
