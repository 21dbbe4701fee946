//! Joint dynamics and PD tracking.

use serde::{Deserialize, Serialize};

use crate::error::{ensure_finite, Error, Result};

use super::*;

/// Link masses of Baxter's left arm (kg, `baxter_description` URDF: upper
/// shoulder … wrist; the last includes our pen).
const BAXTER_LINK_MASSES: [f64; JOINT_COUNT] = [5.70, 3.23, 4.31, 2.07, 2.25, 1.61, 0.45];

/// A decoupled joint-space model: each joint is an inertia with viscous
/// damping driven by a saturated PD torque (gravity is compensated, as on
/// Baxter). The closed loop lags its command like the real arm.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
pub struct JointDynamics {
    /// Effective inertia about each joint (kg m²).
    pub inertia: [f64; JOINT_COUNT],
    /// Viscous damping (N m s / rad).
    pub damping: [f64; JOINT_COUNT],
    /// Torque limits (N m).
    pub torque_limit: [f64; JOINT_COUNT],
    /// PD gains: stiffness (N m / rad) and damping (N m s / rad).
    pub kp: [f64; JOINT_COUNT],
    pub kd: [f64; JOINT_COUNT],
    /// Integration sub-steps per trajectory sample.
    pub substeps: usize,
}

impl JointDynamics {
    /// Baxter-like dynamics at `posture`: each joint's inertia is that of the
    /// links beyond it as point masses at the link midpoints (plus a rotor
    /// term), torque limits 50 N m (shoulder, elbow) and 15 N m (wrist), PD
    /// gains giving a closed loop of `bandwidth` rad/s with damping ratio
    /// `zeta`.
    pub fn baxter(arm: &Arm, posture: &Joints, bandwidth: f64, zeta: f64) -> Result<Self> {
        if !(bandwidth.is_finite() && bandwidth > 0.0 && zeta.is_finite() && zeta > 0.0) {
            return Err(Error::invalid(
                "bandwidth",
                "bandwidth and ζ must be positive",
            ));
        }
        let frames = arm.frames(posture);
        let pen_tip = arm.pen_of(&frames[JOINT_COUNT]).tip;
        let centre = |k: usize| {
            let next = if k + 1 < JOINT_COUNT {
                frames[k + 2].origin
            } else {
                pen_tip
            };
            (frames[k + 1].origin + next) * 0.5
        };
        let mut inertia = [0.0; JOINT_COUNT];
        for (j, inertia_j) in inertia.iter_mut().enumerate() {
            let axis = frames[j].z_axis();
            let origin = frames[j].origin;
            let moment: f64 = (j..JOINT_COUNT)
                .map(|k| BAXTER_LINK_MASSES[k] * axis.cross(&(centre(k) - origin)).norm_squared())
                .sum();
            *inertia_j = moment + 0.02;
        }
        let damping = [2.0, 2.0, 1.0, 1.0, 0.5, 0.5, 0.3];
        let kp = inertia.map(|i| i * bandwidth * bandwidth);
        let kd =
            std::array::from_fn(|j| (2.0 * zeta * inertia[j] * bandwidth - damping[j]).max(0.0));
        Ok(Self {
            inertia,
            damping,
            torque_limit: [50.0, 50.0, 50.0, 50.0, 15.0, 15.0, 15.0],
            kp,
            kd,
            substeps: 10,
        })
    }

    pub fn validate(&self) -> Result<()> {
        let values: Vec<f64> = [
            self.inertia,
            self.damping,
            self.torque_limit,
            self.kp,
            self.kd,
        ]
        .concat();
        ensure_finite("joint dynamics", &values, JOINT_COUNT)?;
        if self.inertia.iter().any(|&i| i <= 0.0)
            || self.torque_limit.iter().any(|&t| t <= 0.0)
            || self
                .damping
                .iter()
                .chain(&self.kp)
                .chain(&self.kd)
                .any(|&v| v < 0.0)
            || self.substeps == 0
        {
            return Err(Error::invalid(
                "joint dynamics",
                "inertia and torque limits must be positive, gains and damping ≥ 0, substeps ≥ 1",
            ));
        }
        Ok(())
    }

    /// Runs the PD-controlled arm along `command` from rest at its first
    /// sample (semi-implicit Euler, `substeps` per sample; the command and
    /// its velocity are held over a sample). Returns the executed angles at
    /// the command's sample times.
    pub fn simulate(&self, command: &JointTrajectory) -> Result<JointTrajectory> {
        self.validate()?;
        if command.len() < 2 {
            return Err(Error::TooFewSamples {
                needed: 2,
                got: command.len(),
            });
        }
        if !(command.dt.is_finite() && command.dt > 0.0) {
            return Err(Error::invalid("dt", "must be positive"));
        }
        let h = command.dt / self.substeps as f64;
        let mut q = command.joints[0];
        let mut qd = Joints::zeros();
        let mut executed = Vec::with_capacity(command.len());
        executed.push(q);
        for i in 1..command.len() {
            let target = command.joints[i];
            let target_velocity = (command.joints[i] - command.joints[i - 1]) / command.dt;
            for _ in 0..self.substeps {
                for j in 0..JOINT_COUNT {
                    let torque = (self.kp[j] * (target[j] - q[j])
                        + self.kd[j] * (target_velocity[j] - qd[j]))
                        .clamp(-self.torque_limit[j], self.torque_limit[j]);
                    let acceleration = (torque - self.damping[j] * qd[j]) / self.inertia[j];
                    qd[j] += h * acceleration;
                    q[j] += h * qd[j];
                }
            }
            executed.push(q);
        }
        if executed.iter().any(|q| q.iter().any(|v| !v.is_finite())) {
            return Err(Error::numerical(crate::error::NumericalFailure::Diverged(
                "the simulated arm",
            )));
        }
        Ok(JointTrajectory {
            dt: command.dt,
            joints: executed,
        })
    }
}
