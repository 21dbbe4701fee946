//! The lecture's comparison of trajectory representations, each property
//! measured through a model's one interface (`MovementModel::reproduce`),
//! not asserted (the studio's Representations view shows the table):
//!
//! - **time dependence** — restarted from the middle of its own
//!   reproduction, does the model finish the rest in the rest's time (a
//!   time-invariant field) or take its whole duration again (a clock or
//!   phase drives it)? The number: the restarted reproduction's time to the
//!   goal over the nominal's remaining time (ticked above 1.5); beside it
//!   the restarted path's mean distance from the rest of the nominal path,
//!   % of the demos' extent.
//! - **stable attraction** — from 8 starts pushed 30 % of the extent
//!   away, does the reproduction begin at the pushed start and end at the
//!   goal (within 2 %)? The number: how many of the 8.
//! - **stochasticity** — does the model give a variance? The mean σ along
//!   the reproduction, % of the extent.
//! - **spatial coordination** — are x and y coupled? The mean |ρ(x, y)|
//!   of the model's covariance, and how much y's path moves when only the
//!   start's x moves (per unit of that move); ticked when either ≥ 0.1.

use serde::Serialize;

use crate::error::Result;
use crate::movement::{MovementModel, ReproduceConfig};
use crate::trajectory::Stroke;

/// One model's measured properties.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Measures {
    /// Restarted mid-way: its time to the goal over the nominal's
    /// remaining time, and its path's mean distance from the nominal rest
    /// (% of the extent).
    pub restart_time_ratio: Option<f64>,
    pub restart_deviation: Option<f64>,
    pub time_dependent: bool,
    pub attracted: usize,
    pub pushed_starts: usize,
    pub stable: bool,
    pub sigma: Option<f64>,
    pub stochastic: bool,
    pub correlation: Option<f64>,
    pub coupling: Option<f64>,
    pub coordinated: bool,
}

/// How far starts are pushed (share of the extent) and the tolerances.
pub const PUSH: f64 = 0.3;
pub const TIME_DEPENDENCE_THRESHOLD: f64 = 1.5;
pub const GOAL_TOLERANCE: f64 = 0.02;
pub const START_TOLERANCE: f64 = 0.01;
pub const COORDINATION_THRESHOLD: f64 = 0.1;
const SAMPLES: usize = 100;
const HORIZON: f64 = 3.0;

fn nominal() -> ReproduceConfig {
    ReproduceConfig::new(SAMPLES).horizon(HORIZON)
}

/// The mean distance of `path`'s points from the polyline `to`.
fn path_deviation(path: &Stroke, to: &Stroke) -> f64 {
    let segment_distance = |p: &[f64], a: &[f64], b: &[f64]| {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let length = dx * dx + dy * dy;
        let s = if length > 0.0 {
            (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / length).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (p[0] - a[0] - s * dx).hypot(p[1] - a[1] - s * dy)
    };
    let n = path.len().max(1) as f64;
    path.points()
        .map(|p| {
            (1..to.len())
                .map(|i| segment_distance(p, to.point(i - 1), to.point(i)))
                .fold(f64::INFINITY, f64::min)
        })
        .sum::<f64>()
        / n
}

/// The four properties of `model`, `extent` the demos' extent (what the
/// pushes and tolerances are shares of).
pub fn measure(model: &dyn MovementModel, extent: f64) -> Result<Measures> {
    let base = model.reproduce(&nominal())?;
    let path = base.movement()?;
    let whole = &base.trajectory;
    let mid = path.len() / 2;
    // Time dependence: restart from the middle.
    let restarted_whole = model
        .reproduce(&nominal().start_goal(Some(path.point(mid).to_vec()), None))?
        .trajectory;
    let restarted = model
        .reproduce(&nominal().start_goal(Some(path.point(mid).to_vec()), None))?
        .movement()?;
    let rest = Stroke::new(
        2,
        path.times()[mid..].to_vec(),
        path.positions()[2 * mid..].to_vec(),
    )?;
    let restart_deviation = 100.0 * path_deviation(&restarted, &rest) / extent;
    let start = path.point(0);
    let goal = whole.point(whole.len() - 1);
    // When a trajectory first comes within 2 % of the extent of the goal.
    let arrival = |s: &Stroke| {
        (0..s.len())
            .find(|&i| {
                let p = s.point(i);
                (p[0] - goal[0]).hypot(p[1] - goal[1]) <= GOAL_TOLERANCE * extent
            })
            .map(|i| s.times()[i] - s.times()[0])
    };
    let restart_time_ratio = match (arrival(whole), arrival(&restarted_whole)) {
        (Some(nominal), Some(again)) => {
            let remaining = nominal - (path.times()[mid] - path.times()[0]);
            (remaining > 0.0).then(|| again / remaining)
        }
        _ => None,
    };
    // Stable attraction: pushed starts.
    let mut attracted = 0;
    for i in 0..8 {
        let angle = std::f64::consts::TAU * f64::from(i) / 8.0;
        let pushed = vec![
            start[0] + PUSH * extent * angle.cos(),
            start[1] + PUSH * extent * angle.sin(),
        ];
        let r = model
            .reproduce(&nominal().start_goal(Some(pushed.clone()), None))?
            .trajectory;
        let first = r.point(0);
        let last = r.point(r.len() - 1);
        let began = (first[0] - pushed[0]).hypot(first[1] - pushed[1]) <= START_TOLERANCE * extent;
        let ended = (last[0] - goal[0]).hypot(last[1] - goal[1]) <= GOAL_TOLERANCE * extent;
        attracted += usize::from(began && ended);
    }
    // Stochasticity and the covariance's correlation.
    let (sigma, correlation) = match &base.covariances {
        Some(c) if c.len() >= 4 * path.len() => {
            let (mut s, mut rho, mut count) = (0.0, 0.0, 0usize);
            for i in 0..path.len() {
                let (a, b, d) = (c[4 * i], c[4 * i + 1], c[4 * i + 3]);
                s += (0.5 * (a + d)).max(0.0).sqrt();
                if a > 0.0 && d > 0.0 {
                    rho += (b / (a * d).sqrt()).abs();
                    count += 1;
                }
            }
            (
                Some(100.0 * s / path.len() as f64 / extent),
                (count > 0).then(|| rho / count as f64),
            )
        }
        _ => (None, None),
    };
    // Coupling: move the start's x only; how far does y's path move?
    let shift = 0.1 * extent;
    let moved = model
        .reproduce(&nominal().start_goal(Some(vec![start[0] + shift, start[1]]), None))?
        .movement()?;
    let coupling = if moved.len() == path.len() {
        let dy = (0..path.len())
            .map(|i| (moved.point(i)[1] - path.point(i)[1]).abs())
            .fold(0.0, f64::max);
        Some(dy / shift)
    } else {
        None
    };
    let sigma_shown = sigma.filter(|s| *s > 1e-6);
    Ok(Measures {
        restart_time_ratio,
        restart_deviation: Some(restart_deviation),
        time_dependent: restart_time_ratio.is_some_and(|r| r > TIME_DEPENDENCE_THRESHOLD),
        attracted,
        pushed_starts: 8,
        stable: attracted == 8,
        sigma,
        stochastic: sigma_shown.is_some(),
        correlation,
        coupling,
        coordinated: correlation.is_some_and(|r| r >= COORDINATION_THRESHOLD)
            || coupling.is_some_and(|c| c >= COORDINATION_THRESHOLD),
    })
}
