//! Inverse kinematics: damped least squares on the pen pose, joints
//! locked or limited.

use nalgebra::{Matrix3, Matrix6, SMatrix, Vector3, Vector6};
use serde::{Deserialize, Serialize};

use super::*;

/// Where the pen tip should be, and optionally which way it should point
/// (rotation about the pen's own axis is left free).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkTarget {
    pub tip: Vector3<f64>,
    pub axis: Option<Vector3<f64>>,
}

/// Settings of the damped least-squares solver.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IkOptions {
    pub max_iterations: usize,
    /// Converged when the tip is this close (metres) …
    pub position_tolerance: f64,
    /// … and the pen axis this close (radians).
    pub axis_tolerance: f64,
    /// Smallest damping λ: keeps steps finite at singularities.
    pub min_damping: f64,
    /// Metres of tip error one radian of axis error weighs as.
    pub axis_weight: f64,
    /// Gain of the null-space pull towards `rest` (per iteration).
    pub posture_gain: f64,
    /// The posture the redundancy is spent on staying near.
    pub rest: Joints,
    /// Largest change of one joint in one iteration (radians).
    pub max_step: f64,
    /// Joints the solver leaves where the seed has them. W2 (the last)
    /// turns the pen about its own axis, which the task leaves free: solving
    /// for it only lets the damped null-space projection jitter it, so it is
    /// held (as Li et al. 2018 hold it at 0).
    #[serde(default = "default_locked")]
    pub locked: [bool; JOINT_COUNT],
}

fn default_locked() -> [bool; JOINT_COUNT] {
    let mut locked = [false; JOINT_COUNT];
    locked[JOINT_COUNT - 1] = true;
    locked
}

impl Default for IkOptions {
    fn default() -> Self {
        Self {
            max_iterations: 200,
            position_tolerance: 1e-8,
            axis_tolerance: 1e-6,
            min_damping: 1e-3,
            axis_weight: 0.1,
            posture_gain: 0.05,
            rest: Arm::writing_posture(),
            max_step: 0.3,
            locked: default_locked(),
        }
    }
}

/// The solver's answer: always finite joint angles within the limits, and how
/// far the pen is from the target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkSolution {
    pub joints: Joints,
    /// Distance from the pen tip to the target tip (metres).
    pub position_error: f64,
    /// Angle between the pen axis and the target axis (radians; 0 when the
    /// target has no axis).
    pub axis_error: f64,
    pub iterations: usize,
    pub converged: bool,
}

/// The task error: tip error and the (weighted) rotation vector turning the
/// pen axis onto the target axis.
fn task_error(pose: &PenPose, target: &IkTarget, axis_weight: f64) -> (Vector6<f64>, f64, f64) {
    let dp = target.tip - pose.tip;
    let mut error = Vector6::zeros();
    error.fixed_rows_mut::<3>(0).copy_from(&dp);
    let mut angle = 0.0;
    if let Some(want) = target.axis {
        let cross = pose.axis.cross(&want);
        let sin = cross.norm();
        let cos = pose.axis.dot(&want);
        angle = sin.atan2(cos);
        let rotation_axis = if sin > 1e-12 {
            cross / sin
        } else if cos < 0.0 {
            // Opposite: any axis perpendicular to the pen turns it round.
            let helper = if pose.axis.x.abs() < 0.9 {
                Vector3::x()
            } else {
                Vector3::y()
            };
            pose.axis.cross(&helper).normalize()
        } else {
            Vector3::zeros()
        };
        error
            .fixed_rows_mut::<3>(3)
            .copy_from(&(rotation_axis * angle * axis_weight));
    }
    (error, dp.norm(), angle)
}

impl Arm {
    /// Damped least-squares IK (Levenberg–Marquardt damping λ² = λ₀² + ½‖e‖²
    /// after Sugihara 2011, so steps shrink far from reachable targets and
    /// near singularities). Joints that would cross a limit are clamped and
    /// taken out of the step (their Jacobian column zeroed) before it is
    /// solved again; the remaining redundancy pulls towards `options.rest`
    /// through the null-space projector `I − J⁺J`.
    ///
    /// Never fails: a non-finite target or seed gives the seed (clamped) back
    /// with an infinite error; an unreachable target gives the closest pose
    /// found and its error.
    pub fn solve_ik(&self, target: &IkTarget, seed: &Joints, options: &IkOptions) -> IkSolution {
        let mut q = self.clamp(seed);
        let finite_target = target.tip.iter().all(|v| v.is_finite())
            && target
                .axis
                .is_none_or(|a| a.iter().all(|v| v.is_finite()) && a.norm() > 1e-12);
        if !finite_target {
            return IkSolution {
                joints: q,
                position_error: f64::INFINITY,
                axis_error: f64::INFINITY,
                iterations: 0,
                converged: false,
            };
        }
        let target = IkTarget {
            tip: target.tip,
            axis: target.axis.map(|a| a.normalize()),
        };
        let weight = if target.axis.is_some() {
            options.axis_weight
        } else {
            0.0
        };
        let mut best = (f64::INFINITY, q, f64::INFINITY, f64::INFINITY);
        let mut iterations = 0;
        let mut converged = false;
        loop {
            let frames = self.frames(&q);
            let pose = self.pen_of(&frames[JOINT_COUNT]);
            let (error, position_error, axis_error) = task_error(&pose, &target, weight);
            let cost = error.norm_squared();
            if cost < best.0 {
                best = (cost, q, position_error, axis_error);
            }
            if position_error <= options.position_tolerance
                && (target.axis.is_none() || axis_error <= options.axis_tolerance)
            {
                converged = true;
                best = (cost, q, position_error, axis_error);
                break;
            }
            if iterations >= options.max_iterations {
                break;
            }
            iterations += 1;
            let mut jac = Self::jacobian_from(&frames, &pose.tip);
            if target.axis.is_some() {
                // Only turning the pen axis counts; spinning about it is free.
                let z = pose.axis;
                let projector = (Matrix3::identity() - z * z.transpose()) * weight;
                let angular = projector * jac.fixed_rows::<3>(3);
                jac.fixed_rows_mut::<3>(3).copy_from(&angular);
            } else {
                jac.fixed_rows_mut::<3>(3).fill(0.0);
            }
            let damping = options.min_damping.powi(2) + 0.5 * cost;
            // The damped projector leaks ~λ²/σ² of the posture pull into the
            // task; fading the pull near the target lets the error reach ~0.
            let fade = (cost.sqrt() / 1e-3).min(1.0);
            let posture = (options.rest - q) * (options.posture_gain * fade);
            let Some(step) =
                self.limited_step(&q, &jac, &error, &posture, damping, &options.locked)
            else {
                break;
            };
            let largest = step.amax();
            let step = if largest > options.max_step {
                step * (options.max_step / largest)
            } else {
                step
            };
            q = self.clamp(&(q + step));
        }
        let (_, joints, position_error, axis_error) = best;
        IkSolution {
            joints,
            position_error,
            axis_error,
            iterations,
            converged,
        }
    }

    /// One DLS step with clamping: joints pushed past a limit are frozen and
    /// the step is solved again without them.
    fn limited_step(
        &self,
        q: &Joints,
        jac: &Jacobian,
        error: &Vector6<f64>,
        posture: &Joints,
        damping: f64,
        locked: &[bool; JOINT_COUNT],
    ) -> Option<Joints> {
        let mut active = locked.map(|l| !l);
        let mut jac = *jac;
        for (i, &a) in active.iter().enumerate() {
            if !a {
                jac.fixed_view_mut::<6, 1>(0, i).fill(0.0);
            }
        }
        for _ in 0..JOINT_COUNT {
            let gram: Matrix6<f64> = jac * jac.transpose() + Matrix6::identity() * damping;
            let cholesky = gram.cholesky()?;
            let pseudo_inverse = jac.transpose() * cholesky.inverse();
            let nullspace =
                SMatrix::<f64, JOINT_COUNT, JOINT_COUNT>::identity() - pseudo_inverse * jac;
            let mut rest = *posture;
            for (r, &a) in rest.iter_mut().zip(active.iter()) {
                if !a {
                    *r = 0.0;
                }
            }
            let step = pseudo_inverse * error + nullspace * rest;
            let mut froze = false;
            for i in 0..JOINT_COUNT {
                let next = q[i] + step[i];
                let joint = &self.joints[i];
                let crossing = (next > joint.max && step[i] > 0.0 && q[i] >= joint.max - 1e-9)
                    || (next < joint.min && step[i] < 0.0 && q[i] <= joint.min + 1e-9);
                if active[i] && crossing {
                    active[i] = false;
                    jac.fixed_view_mut::<6, 1>(0, i).fill(0.0);
                    froze = true;
                }
            }
            if !froze {
                let mut step = step;
                for (s, &a) in step.iter_mut().zip(active.iter()) {
                    if !a {
                        *s = 0.0;
                    }
                }
                return step.iter().all(|v| v.is_finite()).then_some(step);
            }
        }
        None
    }

    /// IK along a path, each point warm-started from the previous solution.
    pub fn follow(
        &self,
        targets: &[IkTarget],
        seed: &Joints,
        options: &IkOptions,
    ) -> Vec<IkSolution> {
        let mut q = *seed;
        targets
            .iter()
            .map(|target| {
                let solution = self.solve_ik(target, &q, options);
                q = solution.joints;
                solution
            })
            .collect()
    }
}
