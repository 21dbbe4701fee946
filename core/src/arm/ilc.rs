//! Iterative learning control over repeated trials.

use crate::error::{Error, Result};

use super::*;

/// The most ILC trials a run may have (each simulates the whole plan).
pub const MAX_ILC_TRIALS: usize = 100;

/// One ILC trial: what was commanded, what the arm did, how far off it was.
#[derive(Clone, Debug, PartialEq)]
pub struct IlcTrial {
    pub commanded: JointTrajectory,
    pub executed: JointTrajectory,
    /// Joint-angle RMSE between executed and desired (radians).
    pub rmse: f64,
}

/// Iterative learning control: trial 1 commands the desired trajectory;
/// after each trial the command is corrected by `−α (executed − desired)`
/// (P-type ILC) and the arm tries again.
pub fn iterative_learning_control(
    dynamics: &JointDynamics,
    desired: &JointTrajectory,
    trials: usize,
    learning_rate: f64,
) -> Result<Vec<IlcTrial>> {
    check_ilc(trials, learning_rate)?;
    let mut command = desired.clone();
    let mut out = Vec::with_capacity(trials);
    for _ in 0..trials {
        out.push(ilc_trial(dynamics, &mut command, desired, learning_rate)?);
    }
    Ok(out)
}

/// ILC's settings: 1…[`MAX_ILC_TRIALS`] trials, a learning rate in (0, 2].
pub(super) fn check_ilc(trials: usize, learning_rate: f64) -> Result<()> {
    if !(1..=MAX_ILC_TRIALS).contains(&trials) {
        return Err(Error::out_of_range("trials", trials, 1, MAX_ILC_TRIALS));
    }
    if !(learning_rate.is_finite() && learning_rate > 0.0 && learning_rate <= 2.0) {
        return Err(Error::invalid("learning_rate", "must be in (0, 2]"));
    }
    Ok(())
}

/// One ILC trial: run `command`, then correct it for the next trial.
pub(super) fn ilc_trial(
    dynamics: &JointDynamics,
    command: &mut JointTrajectory,
    desired: &JointTrajectory,
    learning_rate: f64,
) -> Result<IlcTrial> {
    let executed = dynamics.simulate(command)?;
    let rmse = executed.rmse(desired)?;
    let next = JointTrajectory {
        dt: command.dt,
        joints: command
            .joints
            .iter()
            .zip(executed.joints.iter().zip(&desired.joints))
            .map(|(u, (y, d))| u - (y - d) * learning_rate)
            .collect(),
    };
    Ok(IlcTrial {
        commanded: std::mem::replace(command, next),
        executed,
        rmse,
    })
}
