//! A simulated 7-DOF Baxter arm that writes a trajectory on a page:
//! forward kinematics from DH parameters, the geometric Jacobian, damped
//! least-squares inverse kinematics with joint limits and a null-space
//! posture term, the canvas → page mapping with pen lifts, joint-space
//! dynamics under PD control, iterative learning control and joint CSV.
//!
//! Units: metres, radians, seconds. The base frame is the frame of joint S0:
//! z up, x forward (towards the page).

use nalgebra::{Matrix3, Matrix6, SMatrix, SVector, Vector3, Vector6};
use serde::{Deserialize, Serialize};

use crate::error::{ensure_finite, Error, Result};
use crate::trajectory::Stroke;

/// Number of joints of the arm.
pub const JOINT_COUNT: usize = 7;

/// Joint angles (radians), S0 … W2.
pub type Joints = SVector<f64, JOINT_COUNT>;

/// The geometric Jacobian: rows 0–2 linear velocity of the pen tip, rows
/// 3–5 angular velocity, one column per joint.
pub type Jacobian = SMatrix<f64, 6, JOINT_COUNT>;

/// Baxter's joint names (left arm), the column names of the joint CSV.
pub const JOINT_NAMES: [&str; JOINT_COUNT] = [
    "left_s0", "left_s1", "left_e0", "left_e1", "left_w0", "left_w1", "left_w2",
];

/// One joint in standard Denavit–Hartenberg form:
/// `A = Rz(θ + offset) · Tz(d) · Tx(a) · Rx(α)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DhJoint {
    pub d: f64,
    pub a: f64,
    pub alpha: f64,
    pub theta_offset: f64,
    /// Joint limits (radians).
    pub min: f64,
    pub max: f64,
}

/// A serial arm with a pen along the flange's z axis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
pub struct Arm {
    pub joints: [DhJoint; JOINT_COUNT],
    /// Distance from the last joint's frame to the pen tip along its z axis.
    pub pen_length: f64,
}

/// A frame: rotation and origin in the base frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    pub rotation: Matrix3<f64>,
    pub origin: Vector3<f64>,
}

impl Frame {
    const IDENTITY: Self = Self {
        rotation: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        origin: Vector3::new(0.0, 0.0, 0.0),
    };

    /// The frame's z axis (a joint's rotation axis, the pen's direction).
    pub fn z_axis(&self) -> Vector3<f64> {
        self.rotation.column(2).into_owned()
    }

    fn then_dh(&self, joint: &DhJoint, angle: f64) -> Self {
        let (st, ct) = (angle + joint.theta_offset).sin_cos();
        let (sa, ca) = joint.alpha.sin_cos();
        let local = Matrix3::new(ct, -st * ca, st * sa, st, ct * ca, -ct * sa, 0.0, sa, ca);
        let local_origin = Vector3::new(joint.a * ct, joint.a * st, joint.d);
        Self {
            rotation: self.rotation * local,
            origin: self.origin + self.rotation * local_origin,
        }
    }
}

/// The pen tip's pose: where it is and where it points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PenPose {
    pub tip: Vector3<f64>,
    /// Unit vector from the flange to the tip.
    pub axis: Vector3<f64>,
}

impl Arm {
    /// Finite DH parameters, joint limits with `min ≤ max`, a finite pen
    /// length (run on deserialisation).
    pub fn validate(&self) -> Result<()> {
        for (i, j) in self.joints.iter().enumerate() {
            let values = [j.d, j.a, j.alpha, j.theta_offset, j.min, j.max];
            if values.iter().any(|v| !v.is_finite()) || j.min > j.max {
                return Err(Error::invalid(
                    "joints",
                    format!("joint {i}: DH values must be finite and min ≤ max"),
                ));
            }
        }
        if !self.pen_length.is_finite() {
            return Err(Error::invalid("pen_length", "must be finite"));
        }
        Ok(())
    }

    /// Baxter's left arm, DH table of Ju, Yang, Li et al. 2014 ("Kinematics
    /// modeling and experimental verification of Baxter robot", Table I).
    ///
    /// Cross-check: R. L. Williams II, "Baxter Humanoid Robot Kinematics"
    /// (2017) gives link lengths 270.35, 69, 364.35, 69, 374.29, 10 mm, equal
    /// to Ju et al.'s d₁, a₁, d₃, a₃, d₅, a₅ within 0.05 mm. His last length,
    /// 368.3 mm, runs to an end-effector point past the flange; we use Ju et
    /// al.'s d₇ = 229.5 mm (to the W2 flange) and put our pen there.
    // W1's published lower limit is −1.5707 (not −π/2): keep the table's digits.
    #[allow(clippy::approx_constant)]
    pub fn baxter_left() -> Self {
        use std::f64::consts::FRAC_PI_2;
        let joint = |d, a, alpha, theta_offset, min, max| DhJoint {
            d,
            a,
            alpha,
            theta_offset,
            min,
            max,
        };
        Self {
            joints: [
                joint(0.2703, 0.069, -FRAC_PI_2, 0.0, -1.7016, 1.7016),
                joint(0.0, 0.0, FRAC_PI_2, FRAC_PI_2, -2.147, 1.047),
                joint(0.3644, 0.069, -FRAC_PI_2, 0.0, -3.0541, 3.0541),
                joint(0.0, 0.0, FRAC_PI_2, 0.0, -0.05, 2.618),
                joint(0.3743, 0.010, -FRAC_PI_2, 0.0, -3.059, 3.059),
                joint(0.0, 0.0, FRAC_PI_2, 0.0, -1.5707, 2.094),
                joint(0.2295, 0.0, 0.0, 0.0, -3.059, 3.059),
            ],
            pen_length: 0.12,
        }
    }

    /// A relaxed writing posture: elbow bent, pen pointing down in front of
    /// the shoulder. The IK's default seed and null-space rest posture.
    pub fn writing_posture() -> Joints {
        Joints::from_column_slice(&[0.0, -0.55, 0.0, 1.45, 0.0, 0.65, 0.0])
    }

    /// The frames after each joint: `frames[0]` is the base, `frames[i]` the
    /// frame of link i (joint i + 1 turns about `frames[i]`'s z axis).
    pub fn frames(&self, q: &Joints) -> [Frame; JOINT_COUNT + 1] {
        let mut frames = [Frame::IDENTITY; JOINT_COUNT + 1];
        for (i, joint) in self.joints.iter().enumerate() {
            frames[i + 1] = frames[i].then_dh(joint, q[i]);
        }
        frames
    }

    /// The pen tip of the last frame.
    fn pen_of(&self, last: &Frame) -> PenPose {
        let axis = last.z_axis();
        PenPose {
            tip: last.origin + axis * self.pen_length,
            axis,
        }
    }

    /// Forward kinematics of the pen tip.
    pub fn pen_pose(&self, q: &Joints) -> PenPose {
        self.pen_of(&self.frames(q)[JOINT_COUNT])
    }

    /// The geometric Jacobian of the pen tip at `q`.
    pub fn jacobian(&self, q: &Joints) -> Jacobian {
        let frames = self.frames(q);
        let tip = self.pen_of(&frames[JOINT_COUNT]).tip;
        Self::jacobian_from(&frames, &tip)
    }

    fn jacobian_from(frames: &[Frame; JOINT_COUNT + 1], tip: &Vector3<f64>) -> Jacobian {
        let mut jac = Jacobian::zeros();
        for i in 0..JOINT_COUNT {
            let z = frames[i].z_axis();
            let linear = z.cross(&(tip - frames[i].origin));
            jac.fixed_view_mut::<3, 1>(0, i).copy_from(&linear);
            jac.fixed_view_mut::<3, 1>(3, i).copy_from(&z);
        }
        jac
    }

    /// Whether every joint is within its limits (with `slack` radians).
    pub fn within_limits(&self, q: &Joints, slack: f64) -> bool {
        self.joints
            .iter()
            .zip(q.iter())
            .all(|(j, &v)| v >= j.min - slack && v <= j.max + slack)
    }

    /// `q` clamped into the joint limits (NaN becomes the range's middle).
    pub fn clamp(&self, q: &Joints) -> Joints {
        Joints::from_fn(|i, _| {
            let j = &self.joints[i];
            if q[i].is_nan() {
                0.5 * (j.min + j.max)
            } else {
                q[i].clamp(j.min, j.max)
            }
        })
    }

    /// The middle of each joint's range.
    pub fn limit_centres(&self) -> Joints {
        Joints::from_fn(|i, _| 0.5 * (self.joints[i].min + self.joints[i].max))
    }
}

// ---------------------------------------------------------------------------
// Inverse kinematics
// ---------------------------------------------------------------------------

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

// ---------------------------------------------------------------------------
// Writing on a page
// ---------------------------------------------------------------------------

/// A rectangular page lying in front of the robot.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
pub struct Page {
    /// Centre of the page (base frame, metres).
    pub centre: [f64; 3],
    /// Unit vector along the page's width (canvas x).
    pub right: [f64; 3],
    /// Unit vector along the page's height (canvas up).
    pub up: [f64; 3],
    pub width: f64,
    pub height: f64,
}

impl Default for Page {
    /// A landscape A4 page flat on a table 25 cm below the shoulder, 65 cm in
    /// front of it; its top edge faces away from the robot.
    fn default() -> Self {
        Self {
            centre: [0.65, 0.2, -0.25],
            right: [0.0, -1.0, 0.0],
            up: [1.0, 0.0, 0.0],
            width: 0.297,
            height: 0.21,
        }
    }
}

impl Page {
    pub fn right(&self) -> Vector3<f64> {
        Vector3::from(self.right)
    }

    pub fn up(&self) -> Vector3<f64> {
        Vector3::from(self.up)
    }

    /// The page's normal, pointing away from the table (the pen lifts along it).
    pub fn normal(&self) -> Vector3<f64> {
        self.right().cross(&self.up())
    }

    /// The point `(u, v)` metres from the centre, `height` above the page.
    pub fn point(&self, u: f64, v: f64, height: f64) -> Vector3<f64> {
        Vector3::from(self.centre) + self.right() * u + self.up() * v + self.normal() * height
    }

    /// Page coordinates `(u, v, height)` of a point.
    pub fn coordinates(&self, p: &Vector3<f64>) -> [f64; 3] {
        let d = p - Vector3::from(self.centre);
        [
            d.dot(&self.right()),
            d.dot(&self.up()),
            d.dot(&self.normal()),
        ]
    }

    /// IK targets for a canvas stroke written on the page: each point mapped
    /// by `mapping`, the pen pointing into the page.
    pub fn pen_targets(&self, stroke: &Stroke, mapping: &PageMapping) -> Vec<IkTarget> {
        let axis = Some(-self.normal());
        stroke
            .points()
            .map(|p| {
                let [u, v] = mapping.to_page(p[0], p[1]);
                IkTarget {
                    tip: self.point(u, v, 0.0),
                    axis,
                }
            })
            .collect()
    }

    /// The four corners, counter-clockwise seen from above.
    pub fn corners(&self) -> [Vector3<f64>; 4] {
        let (w, h) = (self.width / 2.0, self.height / 2.0);
        [
            self.point(-w, -h, 0.0),
            self.point(w, -h, 0.0),
            self.point(w, h, 0.0),
            self.point(-w, h, 0.0),
        ]
    }

    pub fn validate(&self) -> Result<()> {
        let values = [self.centre, self.right, self.up].concat();
        ensure_finite("page", &values, 3)?;
        let (right, up) = (self.right(), self.up());
        if (right.norm() - 1.0).abs() > 1e-6 || (up.norm() - 1.0).abs() > 1e-6 {
            return Err(Error::invalid(
                "page",
                "`right` and `up` must be unit vectors",
            ));
        }
        if right.dot(&up).abs() > 1e-6 {
            return Err(Error::invalid(
                "page",
                "`right` and `up` must be perpendicular",
            ));
        }
        if !(self.width > 0.0 && self.height > 0.0) {
            return Err(Error::invalid("page", "width and height must be positive"));
        }
        Ok(())
    }
}

/// How canvas coordinates land on the page: `u = s·(x − cx)`, `v = ∓s·(y − cy)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PageMapping {
    pub canvas_centre: [f64; 2],
    /// Metres per canvas unit.
    pub scale: f64,
    /// Canvas y grows downwards (screen convention): flip it so up is up.
    pub flip_y: bool,
}

impl PageMapping {
    /// The mapping that centres the strokes' bounding box on the page and
    /// scales it to fill `fill` (0–1) of the page, keeping proportions.
    pub fn fit(strokes: &[Stroke], page: &Page, fill: f64, flip_y: bool) -> Result<Self> {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for stroke in strokes {
            if stroke.dim() != 2 {
                return Err(Error::DimensionMismatch {
                    expected: 2,
                    got: stroke.dim(),
                });
            }
            for p in stroke.points() {
                for k in 0..2 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
        }
        if !lo[0].is_finite() {
            return Err(Error::TooFewSamples { needed: 1, got: 0 });
        }
        if !(fill > 0.0 && fill <= 1.0) {
            return Err(Error::invalid("fill", "must be in (0, 1]"));
        }
        // Fit the larger relative extent; a dot (no extent) keeps 1 mm/unit.
        let fit_axis = |range: f64, size: f64| {
            if range > 0.0 {
                size * fill / range
            } else {
                f64::INFINITY
            }
        };
        let scale = fit_axis(hi[0] - lo[0], page.width).min(fit_axis(hi[1] - lo[1], page.height));
        let scale = if scale.is_finite() { scale } else { 1e-3 };
        Ok(Self {
            canvas_centre: [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])],
            scale,
            flip_y,
        })
    }

    /// Page coordinates `(u, v)` of a canvas point.
    pub fn to_page(&self, x: f64, y: f64) -> [f64; 2] {
        let sign = if self.flip_y { -1.0 } else { 1.0 };
        [
            self.scale * (x - self.canvas_centre[0]),
            sign * self.scale * (y - self.canvas_centre[1]),
        ]
    }
}

/// How the pen moves between strokes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PenMotion {
    /// Height the pen lifts above the page for travel (metres).
    pub lift_height: f64,
    /// Time to lower or lift the pen (seconds).
    pub lift_duration: f64,
    /// Speed of pen-up travel between strokes (m/s).
    pub travel_speed: f64,
    /// Sample period of the plan and the joint trajectory (seconds).
    pub dt: f64,
    /// The arm writes each stroke this many times slower than it was drawn
    /// (a hand draws faster than Baxter's joints can follow).
    pub time_scale: f64,
}

impl Default for PenMotion {
    fn default() -> Self {
        Self {
            lift_height: 0.02,
            lift_duration: 0.4,
            travel_speed: 0.15,
            dt: 0.01,
            time_scale: 1.0,
        }
    }
}

/// The pen-tip path of a writing, sampled every `dt`.
#[derive(Clone, Debug, PartialEq)]
pub struct WritingPlan {
    pub dt: f64,
    pub tips: Vec<Vector3<f64>>,
    /// Whether the pen should touch the page at each sample.
    pub pen_down: Vec<bool>,
    /// The pen axis wanted throughout: into the page.
    pub axis: Vector3<f64>,
}

impl WritingPlan {
    pub fn duration(&self) -> f64 {
        self.dt * self.tips.len().saturating_sub(1) as f64
    }

    /// IK targets, one per sample.
    pub fn targets(&self) -> Vec<IkTarget> {
        self.targets_between(0, self.tips.len())
    }

    /// The IK targets of samples `from..to`.
    pub fn targets_between(&self, from: usize, to: usize) -> Vec<IkTarget> {
        self.tips
            .get(from..to)
            .unwrap_or_default()
            .iter()
            .map(|&tip| IkTarget {
                tip,
                axis: Some(self.axis),
            })
            .collect()
    }
}

/// Minimum-jerk blend 0 → 1 (zero velocity and acceleration at both ends).
fn min_jerk(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
}

/// The pen path that writes `strokes` (2-D canvas strokes, each drawn with
/// its own timing) on `page`: from above the first point the pen lowers,
/// writes, lifts, travels above the page to the next stroke, and lifts at
/// the end.
pub fn plan_writing(
    strokes: &[Stroke],
    page: &Page,
    mapping: &PageMapping,
    motion: &PenMotion,
) -> Result<WritingPlan> {
    page.validate()?;
    if strokes.is_empty() {
        return Err(Error::NoDemonstrations);
    }
    let positive = |v: f64| v.is_finite() && v > 0.0;
    let valid = positive(motion.dt)
        && positive(motion.travel_speed)
        && positive(motion.lift_duration)
        && positive(motion.time_scale)
        && motion.lift_height.is_finite()
        && motion.lift_height >= 0.0;
    if !valid {
        return Err(Error::invalid(
            "pen motion",
            "dt, travel speed, lift duration and time scale must be positive, lift height ≥ 0",
        ));
    }
    if !(mapping.scale.is_finite() && mapping.scale > 0.0) {
        return Err(Error::invalid("scale", "must be positive and finite"));
    }
    let dt = motion.dt;
    let mut tips = Vec::new();
    let mut pen_down = Vec::new();
    // Every count is checked against MAX_PLAN_SAMPLES before anything is
    // allocated: a 1e-9 s step or a 2e9 s stroke is an error, not an abort.
    let too_long = |samples: f64| {
        Error::invalid(
            "writing plan",
            format!(
                "{samples:.0} samples of {dt} s is more than a plan may have ({MAX_PLAN_SAMPLES}, \
                 {:.0} s)",
                MAX_PLAN_SAMPLES as f64 * dt
            ),
        )
    };
    let push_move = |tips: &mut Vec<Vector3<f64>>,
                     pen_down: &mut Vec<bool>,
                     from: Vector3<f64>,
                     to: Vector3<f64>,
                     duration: f64|
     -> Result<()> {
        let steps = (duration / dt).ceil().max(1.0);
        let total = tips.len() as f64 + steps;
        if total.is_nan() || total > MAX_PLAN_SAMPLES as f64 {
            return Err(too_long(total));
        }
        let steps = steps as usize;
        for k in 1..=steps {
            let s = min_jerk(k as f64 / steps as f64);
            tips.push(from + (to - from) * s);
            pen_down.push(false);
        }
        Ok(())
    };
    let lift = motion.lift_height;
    for stroke in strokes {
        if stroke.dim() != 2 {
            return Err(Error::DimensionMismatch {
                expected: 2,
                got: stroke.dim(),
            });
        }
        if stroke.is_empty() {
            return Err(Error::TooFewSamples { needed: 1, got: 0 });
        }
        // Uniform in (scaled) time at dt; a zero-duration stroke is one dot.
        let samples = (stroke.duration() * motion.time_scale / dt).round() + 1.0;
        let total = tips.len() as f64 + samples;
        if total.is_nan() || total > MAX_PLAN_SAMPLES as f64 {
            return Err(too_long(total));
        }
        let samples = (samples as usize).max(1);
        let stroke = if samples >= 2 && stroke.len() >= 2 {
            stroke.resample_time(samples)?
        } else {
            stroke.clone()
        };
        let on_page: Vec<Vector3<f64>> = stroke
            .points()
            .map(|p| {
                let [u, v] = mapping.to_page(p[0], p[1]);
                page.point(u, v, 0.0)
            })
            .collect();
        let first = on_page[0];
        let above_first = first + page.normal() * lift;
        match tips.last().copied() {
            None => {
                tips.push(above_first);
                pen_down.push(false);
            }
            Some(last) => {
                let travel = (above_first - last).norm() / motion.travel_speed;
                push_move(&mut tips, &mut pen_down, last, above_first, travel.max(dt))?;
            }
        }
        push_move(
            &mut tips,
            &mut pen_down,
            above_first,
            first,
            motion.lift_duration,
        )?;
        if let Some(last) = pen_down.last_mut() {
            *last = true;
        }
        for p in &on_page[1..] {
            tips.push(*p);
            pen_down.push(true);
        }
        let end = *on_page.last().unwrap_or(&first);
        push_move(
            &mut tips,
            &mut pen_down,
            end,
            end + page.normal() * lift,
            motion.lift_duration,
        )?;
    }
    let values: Vec<f64> = tips.iter().flat_map(|p| p.iter().copied()).collect();
    ensure_finite("writing plan", &values, 3)?;
    Ok(WritingPlan {
        dt,
        tips,
        pen_down,
        axis: -page.normal(),
    })
}

/// The most samples a writing plan may have: 10 minutes at the default
/// 10 ms step (the arm then solves IK and simulates every one of them).
pub const MAX_PLAN_SAMPLES: usize = 60_000;

/// Joint angles sampled every `dt` seconds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
pub struct JointTrajectory {
    pub dt: f64,
    pub joints: Vec<Joints>,
}

impl JointTrajectory {
    /// A finite step > 0, at most [`MAX_PLAN_SAMPLES`] samples of finite
    /// angles (run on deserialisation).
    pub fn validate(&self) -> Result<()> {
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(Error::invalid(
                "dt",
                format!("must be > 0, got {}", self.dt),
            ));
        }
        if self.joints.len() > MAX_PLAN_SAMPLES {
            return Err(Error::invalid(
                "joints",
                format!("{} samples, at most {MAX_PLAN_SAMPLES}", self.joints.len()),
            ));
        }
        for (i, q) in self.joints.iter().enumerate() {
            if q.iter().any(|v| !v.is_finite()) {
                return Err(Error::NonFinite {
                    what: "joint trajectory",
                    index: i,
                });
            }
        }
        Ok(())
    }

    pub fn len(&self) -> usize {
        self.joints.len()
    }

    pub fn is_empty(&self) -> bool {
        self.joints.is_empty()
    }

    pub fn duration(&self) -> f64 {
        self.dt * self.joints.len().saturating_sub(1) as f64
    }

    /// Linear interpolation at time `t` (clamped to the trajectory).
    pub fn at(&self, t: f64) -> Option<Joints> {
        let last = self.joints.len().checked_sub(1)?;
        let x = if t.is_finite() {
            (t / self.dt).clamp(0.0, last as f64)
        } else {
            0.0
        };
        let i = (x.floor() as usize).min(last);
        let j = (i + 1).min(last);
        let f = x - i as f64;
        Some(self.joints[i] * (1.0 - f) + self.joints[j] * f)
    }

    /// Root-mean-square joint-angle difference (radians) to `other`.
    pub fn rmse(&self, other: &Self) -> Result<f64> {
        if self.len() != other.len() {
            return Err(Error::DimensionMismatch {
                expected: self.len(),
                got: other.len(),
            });
        }
        if self.is_empty() {
            return Err(Error::TooFewSamples { needed: 1, got: 0 });
        }
        let sum: f64 = self
            .joints
            .iter()
            .zip(&other.joints)
            .map(|(a, b)| (a - b).norm_squared())
            .sum();
        Ok((sum / (self.len() * JOINT_COUNT) as f64).sqrt())
    }

    /// CSV with a header: `t` and the seven joint names, one row per sample —
    /// what one would play back on the robot.
    pub fn to_csv(&self) -> String {
        let mut out = String::from("t");
        for name in JOINT_NAMES {
            out.push(',');
            out.push_str(name);
        }
        out.push('\n');
        for (i, q) in self.joints.iter().enumerate() {
            out.push_str(&format!("{}", i as f64 * self.dt));
            for v in q.iter() {
                out.push_str(&format!(",{v}"));
            }
            out.push('\n');
        }
        out
    }

    /// Reads what [`Self::to_csv`] writes; times must be evenly spaced.
    pub fn from_csv(text: &str) -> Result<Self> {
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(true)
            .from_reader(text.as_bytes());
        let headers = reader.headers().map_err(|e| Error::Csv(e.to_string()))?;
        let expected: Vec<&str> = std::iter::once("t").chain(JOINT_NAMES).collect();
        if headers.iter().map(str::trim).ne(expected.iter().copied()) {
            return Err(Error::Csv(format!("header must be {}", expected.join(","))));
        }
        let mut times = Vec::new();
        let mut joints = Vec::new();
        for (row, record) in reader.records().enumerate() {
            let record = record.map_err(|e| Error::Csv(e.to_string()))?;
            let values: Vec<f64> = record
                .iter()
                .map(|v| v.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|e| Error::Csv(format!("row {}: {e}", row + 1)))?;
            ensure_finite("joint CSV", &values, JOINT_COUNT + 1)?;
            times.push(values[0]);
            joints.push(Joints::from_column_slice(&values[1..]));
        }
        if times.len() < 2 {
            return Err(Error::TooFewSamples {
                needed: 2,
                got: times.len(),
            });
        }
        let dt = (times[times.len() - 1] - times[0]) / (times.len() - 1) as f64;
        for (i, t) in times.iter().enumerate() {
            if dt.is_nan() || dt <= 0.0 || (t - times[0] - i as f64 * dt).abs() > 1e-6 * dt.max(1.0)
            {
                return Err(Error::BadTimes {
                    rule: "be evenly spaced and increasing",
                    index: i,
                });
            }
        }
        Ok(Self { dt, joints })
    }
}

/// The arm writing a plan: joint trajectory from IK and how well it does.
#[derive(Clone, Debug, PartialEq)]
pub struct Writing {
    pub plan: WritingPlan,
    pub commanded: JointTrajectory,
    /// Pen-tip error of each IK solution (metres).
    pub tip_errors: Vec<f64>,
    /// Pen-axis error of each IK solution (radians).
    pub axis_errors: Vec<f64>,
}

impl Writing {
    pub fn max_tip_error(&self) -> f64 {
        self.tip_errors.iter().copied().fold(0.0, f64::max)
    }
}

impl Arm {
    /// Solves IK along `plan` (first sample from `seed`, then warm-started).
    pub fn write(&self, plan: &WritingPlan, seed: &Joints, options: &IkOptions) -> Result<Writing> {
        if plan.tips.is_empty() {
            return Err(Error::TooFewSamples { needed: 1, got: 0 });
        }
        let solutions = self.follow(&plan.targets(), seed, options);
        Ok(Writing {
            plan: plan.clone(),
            commanded: JointTrajectory {
                dt: plan.dt,
                joints: solutions.iter().map(|s| s.joints).collect(),
            },
            tip_errors: solutions.iter().map(|s| s.position_error).collect(),
            axis_errors: solutions.iter().map(|s| s.axis_error).collect(),
        })
    }

    /// Pen-tip positions along a joint trajectory.
    pub fn pen_path(&self, trajectory: &JointTrajectory) -> Vec<Vector3<f64>> {
        trajectory
            .joints
            .iter()
            .map(|q| self.pen_pose(q).tip)
            .collect()
    }
}

// ---------------------------------------------------------------------------
// Dynamics, PD tracking and iterative learning control
// ---------------------------------------------------------------------------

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
            return Err(Error::Numerical("the simulated arm diverged".into()));
        }
        Ok(JointTrajectory {
            dt: command.dt,
            joints: executed,
        })
    }
}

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
fn check_ilc(trials: usize, learning_rate: f64) -> Result<()> {
    if !(1..=MAX_ILC_TRIALS).contains(&trials) {
        return Err(Error::invalid(
            "trials",
            format!("must be 1…{MAX_ILC_TRIALS}, got {trials}"),
        ));
    }
    if !(learning_rate.is_finite() && learning_rate > 0.0 && learning_rate <= 2.0) {
        return Err(Error::invalid("learning_rate", "must be in (0, 2]"));
    }
    Ok(())
}

/// One ILC trial: run `command`, then correct it for the next trial.
fn ilc_trial(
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

// ---------------------------------------------------------------------------
// A whole writing run: plan → IK → dynamics + ILC → executed pen tips → ink
// ---------------------------------------------------------------------------

/// The pen leaves ink while its tip is this close to the page (metres).
pub const CONTACT_HEIGHT: f64 = 0.0015;

/// Settings of a [`WritingRun`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WritingRunSettings {
    /// ILC trials (trial 1 = plain PD tracking), ≥ 1.
    pub ilc_trials: usize,
    /// ILC learning rate α ∈ (0, 2].
    pub learning_rate: f64,
    /// Closed-loop bandwidth of the joint PD controllers (rad/s).
    pub bandwidth: f64,
    /// Damping ratio of the joint PD controllers.
    pub zeta: f64,
    /// The arm writes this many times slower than the strokes were drawn.
    pub slowdown: f64,
    /// How much of the page the writing fills.
    pub page_fill: f64,
}

impl Default for WritingRunSettings {
    fn default() -> Self {
        Self {
            ilc_trials: 10,
            learning_rate: 1.0,
            bandwidth: 12.0,
            zeta: 0.9,
            slowdown: 3.0,
            page_fill: 0.75,
        }
    }
}

/// Runs of pen tips touching the page, projected onto it.
pub type Ink = Vec<Vec<Vector3<f64>>>;

/// The arm writing a movement — and the demonstrations, for comparison —
/// on the page: the desired joint trajectory (IK), the ILC trials on it and
/// what the pen did in each.
#[derive(Clone, Debug)]
pub struct WritingRun {
    pub arm: Arm,
    pub page: Page,
    pub mapping: PageMapping,
    /// IK of the movement's writing plan: the desired joint trajectory.
    pub writing: Writing,
    /// The demonstrations written the same way (for the joint plots).
    pub demo_joints: Vec<JointTrajectory>,
    /// ILC trials on the desired trajectory (trial 1 = plain PD tracking).
    pub trials: Vec<IlcTrial>,
    /// Executed pen tips of each trial.
    pub trial_tips: Vec<Vec<Vector3<f64>>>,
    /// Pen-tip RMSE of each trial against the desired tips (metres).
    pub tip_rmse: Vec<f64>,
}

/// IK samples one [`WritingRunJob::step`] solves (a few milliseconds).
pub const IK_SAMPLES_PER_STEP: usize = 1000;

/// How far a [`WritingRunJob`] has come, in units of work (an IK sample, or
/// a simulated sample of one ILC trial).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JobProgress {
    pub done: usize,
    pub total: usize,
    /// What it is doing now.
    pub stage: &'static str,
}

impl JobProgress {
    pub fn fraction(&self) -> f64 {
        self.done as f64 / self.total.max(1) as f64
    }
}

/// A [`WritingRun`] computed in bounded steps, so a caller can spread it
/// over frames, show its progress and drop it to cancel. The movement and
/// the demos are mapped together onto the page (canvas y down → page up
/// away from the robot), so they share one scale; then each path is solved
/// by IK [`IK_SAMPLES_PER_STEP`] samples per step, then one ILC trial per
/// step.
pub struct WritingRunJob {
    arm: Arm,
    page: Page,
    mapping: PageMapping,
    settings: WritingRunSettings,
    ik: IkOptions,
    /// Plans of the movement (first) and of every demo.
    plans: Vec<WritingPlan>,
    /// IK solutions of the path being solved, and of those done.
    solving: Vec<IkSolution>,
    solved: Vec<Writing>,
    /// The ILC state once every path is solved.
    ilc: Option<IlcState>,
    done: usize,
    total: usize,
}

struct IlcState {
    dynamics: JointDynamics,
    command: JointTrajectory,
    trials: Vec<IlcTrial>,
}

impl WritingRunJob {
    /// Checks the settings and plans every path (cheap); no IK yet.
    pub fn new(movement: &Stroke, demos: &[Stroke], settings: &WritingRunSettings) -> Result<Self> {
        Self::with_strokes(std::slice::from_ref(movement), demos, settings)
    }

    /// The movement as several strokes (a character): the pen lifts between
    /// them and travels above the page.
    pub fn with_strokes(
        movement: &[Stroke],
        demos: &[Stroke],
        settings: &WritingRunSettings,
    ) -> Result<Self> {
        if movement.is_empty() {
            return Err(Error::NoDemonstrations);
        }
        check_ilc(settings.ilc_trials, settings.learning_rate)?;
        let page = Page::default();
        let motion = PenMotion {
            time_scale: settings.slowdown,
            ..PenMotion::default()
        };
        let mut everything: Vec<Stroke> = demos.to_vec();
        everything.extend_from_slice(movement);
        let mapping = PageMapping::fit(&everything, &page, settings.page_fill, true)?;
        let mut plans = vec![plan_writing(movement, &page, &mapping, &motion)?];
        for demo in demos {
            plans.push(plan_writing(
                std::slice::from_ref(demo),
                &page,
                &mapping,
                &motion,
            )?);
        }
        if plans.iter().any(|p| p.tips.is_empty()) {
            return Err(Error::TooFewSamples { needed: 1, got: 0 });
        }
        let ik_samples: usize = plans.iter().map(|p| p.tips.len()).sum();
        let total = ik_samples + settings.ilc_trials * plans[0].tips.len();
        Ok(Self {
            arm: Arm::baxter_left(),
            page,
            mapping,
            settings: settings.clone(),
            ik: IkOptions::default(),
            plans,
            solving: Vec::new(),
            solved: Vec::new(),
            ilc: None,
            done: 0,
            total,
        })
    }

    pub fn progress(&self) -> JobProgress {
        let stage = match (&self.ilc, self.solved.len()) {
            (Some(_), _) => "iterative learning control",
            (None, 0) => "inverse kinematics of the movement",
            (None, _) => "inverse kinematics of the demonstrations",
        };
        JobProgress {
            done: self.done,
            total: self.total,
            stage,
        }
    }

    /// Does one bounded piece of the work; the finished run once it is all
    /// done.
    pub fn step(&mut self) -> Result<Option<WritingRun>> {
        if self.ilc.is_none() {
            self.step_ik()?;
            return Ok(None);
        }
        let Some(ilc) = self.ilc.as_mut() else {
            return Ok(None);
        };
        let desired = &self.solved[0].commanded;
        let trial = ilc_trial(
            &ilc.dynamics,
            &mut ilc.command,
            desired,
            self.settings.learning_rate,
        )?;
        ilc.trials.push(trial);
        self.done += desired.len();
        if ilc.trials.len() < self.settings.ilc_trials {
            return Ok(None);
        }
        let trials = std::mem::take(&mut ilc.trials);
        self.ilc = None;
        let mut solved = std::mem::take(&mut self.solved).into_iter();
        let Some(writing) = solved.next() else {
            return Err(Error::NoDemonstrations);
        };
        let desired_tips = self.arm.pen_path(&writing.commanded);
        let trial_tips: Vec<Vec<Vector3<f64>>> = trials
            .iter()
            .map(|t| self.arm.pen_path(&t.executed))
            .collect();
        let tip_rmse = trial_tips
            .iter()
            .map(|tips| tip_rmse(&desired_tips, tips))
            .collect::<Result<Vec<_>>>()?;
        Ok(Some(WritingRun {
            arm: self.arm.clone(),
            page: self.page.clone(),
            mapping: self.mapping,
            writing,
            demo_joints: solved.map(|w| w.commanded).collect(),
            trials,
            trial_tips,
            tip_rmse,
        }))
    }

    /// IK of the next [`IK_SAMPLES_PER_STEP`] samples of the current path,
    /// each warm-started from the one before (as [`Arm::follow`]).
    fn step_ik(&mut self) -> Result<()> {
        let index = self.solved.len();
        let plan = &self.plans[index];
        let from = self.solving.len();
        let to = (from + IK_SAMPLES_PER_STEP).min(plan.tips.len());
        let seed = self
            .solving
            .last()
            .map_or_else(Arm::writing_posture, |s| s.joints);
        let targets = plan.targets_between(from, to);
        self.solving
            .extend(self.arm.follow(&targets, &seed, &self.ik));
        self.done += to - from;
        if to < plan.tips.len() {
            return Ok(());
        }
        let solutions = std::mem::take(&mut self.solving);
        self.solved.push(Writing {
            plan: plan.clone(),
            commanded: JointTrajectory {
                dt: plan.dt,
                joints: solutions.iter().map(|s| s.joints).collect(),
            },
            tip_errors: solutions.iter().map(|s| s.position_error).collect(),
            axis_errors: solutions.iter().map(|s| s.axis_error).collect(),
        });
        if self.solved.len() == self.plans.len() {
            let commanded = &self.solved[0].commanded;
            self.ilc = Some(IlcState {
                dynamics: JointDynamics::baxter(
                    &self.arm,
                    &commanded.joints[0],
                    self.settings.bandwidth,
                    self.settings.zeta,
                )?,
                command: commanded.clone(),
                trials: Vec::new(),
            });
        }
        Ok(())
    }
}

/// RMSE between two pen paths of equal length (metres).
pub fn tip_rmse(desired: &[Vector3<f64>], executed: &[Vector3<f64>]) -> Result<f64> {
    if desired.len() != executed.len() || desired.is_empty() {
        return Err(Error::invalid(
            "pen paths",
            format!(
                "the RMSE needs equal non-empty paths, got {} and {} tips",
                desired.len(),
                executed.len()
            ),
        ));
    }
    let sum: f64 = desired
        .iter()
        .zip(executed)
        .map(|(a, b)| (a - b).norm_squared())
        .sum();
    Ok((sum / desired.len() as f64).sqrt())
}

impl WritingRun {
    /// Plans, solves, simulates and learns in one go (see
    /// [`WritingRunJob`] for the same work in steps).
    pub fn compute(
        movement: &Stroke,
        demos: &[Stroke],
        settings: &WritingRunSettings,
    ) -> Result<Self> {
        Self::compute_strokes(std::slice::from_ref(movement), demos, settings)
    }

    /// [`Self::compute`] for a movement of several strokes (pen lifts
    /// between them), e.g. a composed character.
    pub fn compute_strokes(
        movement: &[Stroke],
        demos: &[Stroke],
        settings: &WritingRunSettings,
    ) -> Result<Self> {
        let mut job = WritingRunJob::with_strokes(movement, demos, settings)?;
        loop {
            if let Some(run) = job.step()? {
                return Ok(run);
            }
        }
    }

    /// Seconds the writing takes.
    pub fn duration(&self) -> f64 {
        self.writing.commanded.duration()
    }

    /// The 0-based trial for a 1-based choice (0 or past the end: the last).
    pub fn trial_index(&self, one_based: usize) -> usize {
        let last = self.trials.len().saturating_sub(1);
        match one_based {
            0 => last,
            k => (k - 1).min(last),
        }
    }

    /// The executed joint angles of `trial` at time `t`.
    pub fn joints_at(&self, trial: usize, t: f64) -> Joints {
        self.trials
            .get(trial)
            .and_then(|tr| tr.executed.at(t))
            .unwrap_or_else(Arm::writing_posture)
    }

    /// The ink `trial` has left by time `t` (∞: all of it): runs of pen tips
    /// within [`CONTACT_HEIGHT`] of the page, projected onto it.
    pub fn ink(&self, trial: usize, t: f64) -> Ink {
        let Some(tips) = self.trial_tips.get(trial) else {
            return Vec::new();
        };
        let dt = self.writing.commanded.dt;
        let upto = if t.is_finite() {
            ((t / dt).floor().max(0.0) as usize + 1).min(tips.len())
        } else {
            tips.len()
        };
        let normal = self.page.normal();
        let mut runs: Ink = Vec::new();
        let mut touching = false;
        for tip in &tips[..upto] {
            let height = self.page.coordinates(tip)[2];
            if height <= CONTACT_HEIGHT {
                if !touching {
                    runs.push(Vec::new());
                }
                touching = true;
                if let Some(run) = runs.last_mut() {
                    run.push(tip - normal * height);
                }
            } else {
                touching = false;
            }
        }
        runs
    }
}

/// Medians of [`benchmark_writing`] (milliseconds).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WritingBenchmark {
    pub runs: usize,
    /// Points of the IK stage.
    pub ik_points: usize,
    /// IK along the movement resampled to `ik_points` (tip + axis,
    /// warm-started).
    pub ik_ms: f64,
    /// The largest tip error of those solutions (millimetres).
    pub ik_max_error_mm: f64,
    /// A whole [`WritingRun`] (plans, IK of movement and demos, ILC).
    pub arm_run_ms: f64,
    /// The same run as a [`WritingRunJob`]: its steps, and the longest one
    /// (what one frame of the studio's arm view may have to wait for).
    pub job_steps: usize,
    pub longest_step_ms: f64,
}

/// Times IK along `movement` at 1000 points and a whole writing run, `runs`
/// times each (median), with the caller's clock in seconds (`std::time` is
/// absent on wasm32): the same measurement natively and in the browser.
pub fn benchmark_writing(
    movement: &Stroke,
    demos: &[Stroke],
    settings: &WritingRunSettings,
    runs: usize,
    clock: &dyn Fn() -> f64,
) -> Result<WritingBenchmark> {
    let runs = runs.max(1);
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let arm = Arm::baxter_left();
    let page = Page::default();
    let points = 1000;
    let resampled = movement.resample_time(points)?;
    let mapping = PageMapping::fit(
        std::slice::from_ref(&resampled),
        &page,
        settings.page_fill,
        true,
    )?;
    let targets = page.pen_targets(&resampled, &mapping);
    let options = IkOptions::default();
    let seed = arm
        .solve_ik(&targets[0], &Arm::writing_posture(), &options)
        .joints;
    let mut worst_error = 0.0_f64;
    let mut ik = Vec::with_capacity(runs);
    for _ in 0..runs {
        let t0 = clock();
        let solutions = arm.follow(&targets, &seed, &options);
        ik.push(clock() - t0);
        for s in &solutions {
            worst_error = worst_error.max(s.position_error);
        }
    }
    let mut whole = Vec::with_capacity(runs);
    for _ in 0..runs {
        let t0 = clock();
        WritingRun::compute(movement, demos, settings)?;
        whole.push(clock() - t0);
    }
    let (mut longest, mut job_steps) = (Vec::with_capacity(runs), 0);
    for _ in 0..runs {
        let mut job = WritingRunJob::new(movement, demos, settings)?;
        let (mut steps, mut worst) = (0, 0.0_f64);
        loop {
            let t0 = clock();
            let finished = job.step()?.is_some();
            worst = worst.max(clock() - t0);
            steps += 1;
            if finished {
                break;
            }
        }
        longest.push(worst);
        job_steps = steps;
    }
    Ok(WritingBenchmark {
        runs,
        ik_points: points,
        ik_ms: median(ik) * 1e3,
        ik_max_error_mm: worst_error * 1e3,
        arm_run_ms: median(whole) * 1e3,
        job_steps,
        longest_step_ms: median(longest) * 1e3,
    })
}

validated_serde!(Arm, Page, JointTrajectory, JointDynamics);
