//! The vehicle, what the learner observes, and the scripted expert.
//!
//! **Vehicle**: a kinematic unicycle at constant speed `v` with turn rate
//! `ω` as the action: `ẋ = v cos θ`, `ẏ = v sin θ`, `θ̇ = ω`, `|ω| ≤ ω_max`,
//! integrated exactly over each step `dt` with `ω` held (an arc of radius
//! `v/ω`, or a straight line).
//!
//! **Observation** (the learner's state): lateral offset from the centre
//! line `e` (m, left positive), heading error `ψ = θ − θ_road` (rad), and the
//! road's curvature `κ` a look-ahead distance ahead (1/m). No ray sensors.
//!
//! **Expert**: pure pursuit on the centre line (Coulter 1992): aim at the
//! centre-line point a look-ahead `L` ahead of the vehicle's projection;
//! with `α` the angle from the heading to it, `ω = 2 v sin α / L`, clamped.

use serde::{Deserialize, Serialize};

use super::road::{wrap_angle, Road};
use crate::error::{Error, Result};

/// The vehicle's pose.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub x: f64,
    pub y: f64,
    pub heading: f64,
}

/// The unicycle's constants.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Vehicle {
    /// Speed (m/s).
    pub speed: f64,
    /// Largest turn rate (rad/s).
    pub max_turn_rate: f64,
    /// Step (s).
    pub dt: f64,
    /// How far ahead the observed curvature is read (m).
    pub look_ahead: f64,
}

impl Default for Vehicle {
    /// 5 m/s, 1.5 rad/s, 0.05 s steps, curvature read 5 m ahead.
    fn default() -> Self {
        Self {
            speed: 5.0,
            max_turn_rate: 1.5,
            dt: 0.05,
            look_ahead: 5.0,
        }
    }
}

/// Observation dimension: lateral offset, heading error, curvature ahead.
pub const OBSERVATION_DIM: usize = 3;

/// The discrete actions of the classifiers: left, straight, right, as turn
/// rates (± half the largest).
pub const DISCRETE_ACTIONS: [f64; 3] = [0.5, 0.0, -0.5];

impl Vehicle {
    pub fn check(&self) -> Result<()> {
        for (name, v) in [
            ("speed", self.speed),
            ("max_turn_rate", self.max_turn_rate),
            ("dt", self.dt),
            ("look_ahead", self.look_ahead),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::not_positive(name, v));
            }
        }
        Ok(())
    }

    /// One exact step with turn rate `omega` (clamped to the limit).
    pub fn step(&self, pose: Pose, omega: f64) -> Pose {
        let omega = if omega.is_finite() {
            omega.clamp(-self.max_turn_rate, self.max_turn_rate)
        } else {
            0.0
        };
        let (v, dt) = (self.speed, self.dt);
        let heading = pose.heading + omega * dt;
        if omega.abs() < 1e-12 {
            Pose {
                x: pose.x + v * dt * pose.heading.cos(),
                y: pose.y + v * dt * pose.heading.sin(),
                heading,
            }
        } else {
            let r = v / omega;
            Pose {
                x: pose.x + r * (heading.sin() - pose.heading.sin()),
                y: pose.y - r * (heading.cos() - pose.heading.cos()),
                heading: wrap_angle(heading),
            }
        }
    }

    /// What the learner sees at `pose`.
    pub fn observe(&self, road: &Road, pose: Pose) -> [f64; OBSERVATION_DIM] {
        let p = road.project([pose.x, pose.y]);
        [
            p.lateral,
            wrap_angle(pose.heading - p.heading),
            road.curvature_at(p.s + self.look_ahead),
        ]
    }

    /// The pose at the road's start (arc length `s`), on the centre line,
    /// heading along it, offset `lateral` to the left.
    pub fn start(&self, road: &Road, s: f64, lateral: f64) -> Pose {
        let p = road.point_at(s);
        let h = road.heading_at(s);
        Pose {
            x: p[0] - lateral * h.sin(),
            y: p[1] + lateral * h.cos(),
            heading: h,
        }
    }
}

/// The scripted teacher: pure pursuit with look-ahead `look_ahead` (m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PurePursuit {
    pub look_ahead: f64,
}

impl Default for PurePursuit {
    /// 6 m look-ahead.
    fn default() -> Self {
        Self { look_ahead: 6.0 }
    }
}

impl PurePursuit {
    /// The expert's turn rate at `pose`.
    pub fn action(&self, vehicle: &Vehicle, road: &Road, pose: Pose) -> f64 {
        let p = road.project([pose.x, pose.y]);
        let target = road.point_at(p.s + self.look_ahead);
        let bearing = (target[1] - pose.y).atan2(target[0] - pose.x);
        let alpha = wrap_angle(bearing - pose.heading);
        let distance = (target[0] - pose.x).hypot(target[1] - pose.y).max(1e-6);
        (2.0 * vehicle.speed * alpha.sin() / distance)
            .clamp(-vehicle.max_turn_rate, vehicle.max_turn_rate)
    }
}
