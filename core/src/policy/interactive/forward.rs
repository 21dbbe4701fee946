//! A learned forward model of the vehicle and its error by horizon.

use crate::error::{Error, Result};
use crate::policy::learn::{lwr_solve, PolicyData, Scaler};
use crate::policy::vehicle::Pose;

use super::*;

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
            return Err(Error::not_positive("bandwidth", bandwidth));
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
