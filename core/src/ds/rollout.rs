//! Rollouts of a field: RK4 at a stated step, under a work budget.

use serde::{Deserialize, Serialize};

use super::*;
use crate::error::{Error, Result};

/// How a DS is integrated: classic RK4, one output sample every `dt`
/// seconds (with adaptive sub-steps, by step doubling, where the field is
/// stiff), until within `stop_distance` of the attractor or `max_steps`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rollout {
    pub dt: f64,
    pub max_steps: usize,
    /// Stop within this distance of the attractor…
    pub stop_distance: f64,
    /// …or once the field's speed falls to this (0: never; ds-opt stops
    /// its LASA rollouts at 0.1 mm/s).
    pub stop_speed: f64,
}

/// The most steps a rollout may take.
pub const MAX_ROLLOUT_STEPS: usize = 200_000;

/// RK4 evaluations a rollout may spend per output step on average: the
/// adaptive sub-steps (up to 4096 each) of a field stiff everywhere would
/// otherwise cost `4096 × 3` evaluations a step; past this the rollout is
/// an error ("too stiff"), not a frozen page.
pub const RK4_PER_STEP: usize = 64;

impl Rollout {
    /// Integrates from `start`; `perturb(step, x)` may move the state (a
    /// push mid-rollout).
    pub fn run(
        &self,
        ds: &dyn DynamicalSystem,
        start: &[f64],
        mut perturb: impl FnMut(usize, &mut Vec<f64>),
    ) -> Result<Stroke> {
        let d = ds.dim();
        check_point(start, d)?;
        if !(self.dt.is_finite() && self.dt > 0.0) || self.max_steps > MAX_ROLLOUT_STEPS {
            return Err(Error::invalid(
                "rollout",
                format!("dt must be > 0 and at most {MAX_ROLLOUT_STEPS} steps"),
            ));
        }
        let attractor = ds.attractor().to_vec();
        let mut x = start.to_vec();
        let mut times = vec![0.0];
        let mut positions = x.clone();
        let rk4 = |x: &[f64], h: f64| -> Vec<f64> {
            let add = |x: &[f64], k: &[f64], h: f64| -> Vec<f64> {
                x.iter().zip(k).map(|(a, b)| a + h * b).collect()
            };
            let k1 = ds.velocity(x);
            let k2 = ds.velocity(&add(x, &k1, h / 2.0));
            let k3 = ds.velocity(&add(x, &k2, h / 2.0));
            let k4 = ds.velocity(&add(x, &k3, h));
            (0..d)
                .map(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
                .collect()
        };
        // Sub-steps per output step, adapted by step doubling: one step of
        // h against two of h/2 agree to 1e-6 of the distance to the
        // attractor (a stiff field is integrated finely, not blown up).
        let mut substeps: usize = 1;
        let budget = RK4_PER_STEP * self.max_steps.max(1);
        let mut spent = 0usize;
        // The error is judged against the distance still to go, but never
        // finer than a millionth of where the rollout started.
        let floor = x
            .iter()
            .zip(&attractor)
            .map(|(a, b)| (a - b).abs())
            .fold(self.stop_distance, f64::max)
            * 1e-6;
        for step in 1..=self.max_steps {
            loop {
                spent += 2 + substeps;
                if spent > budget {
                    return Err(Error::numerical_at(
                        crate::error::NumericalFailure::Diverged("the RK4 integration"),
                        format!(
                            "the field is too stiff: {budget} RK4 steps were not enough for {step} of {} steps",
                            self.max_steps
                        ),
                    ));
                }
                let h = self.dt / substeps as f64;
                let whole = rk4(&x, h);
                let halves = rk4(&rk4(&x, h / 2.0), h / 2.0);
                let scale = x
                    .iter()
                    .zip(&attractor)
                    .map(|(a, b)| (a - b).abs())
                    .fold(floor.max(1e-300), f64::max);
                let error = whole
                    .iter()
                    .zip(&halves)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                if error <= 1e-6 * scale || substeps >= 4096 {
                    x = halves;
                    for _ in 1..substeps {
                        x = rk4(&x, h);
                    }
                    if error < 1e-9 * scale && substeps > 1 {
                        substeps /= 2;
                    }
                    break;
                }
                substeps *= 2;
            }
            perturb(step, &mut x);
            if x.iter().any(|v| !v.is_finite()) {
                return Err(Error::numerical(crate::error::NumericalFailure::Diverged(
                    "the rollout",
                )));
            }
            times.push(step as f64 * self.dt);
            positions.extend_from_slice(&x);
            let distance: f64 = x
                .iter()
                .zip(&attractor)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>()
                .sqrt();
            if distance <= self.stop_distance
                || (self.stop_speed > 0.0
                    && ds.velocity(&x).iter().map(|v| v * v).sum::<f64>().sqrt() <= self.stop_speed)
            {
                break;
            }
        }
        Stroke::new(d, times, positions)
    }
}
