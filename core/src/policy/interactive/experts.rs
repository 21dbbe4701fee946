//! Mixture and product of experts over the road's parts.

use crate::error::{Error, Result};
use crate::policy::learn::{Learner, PolicyData, Prediction};
use crate::policy::vehicle::Pose;

use super::*;

/// The lecture's mixture of experts `π(x) = Σ oᵢ(x)πᵢ(x) / Σ oᵢ(x)` with
/// each gate `oᵢ` the odds `c/(1 − c)` of its expert's confidence `c`;
/// expert `i` is trained on the pairs of the `i`-th of `parts` equal
/// stretches of the road.
pub struct MixtureOfExperts {
    pub experts: Vec<Driver>,
    /// The road part each expert was trained on, of `parts`.
    pub expert_parts: Vec<usize>,
    pub parts: usize,
}

impl MixtureOfExperts {
    pub fn fit(
        task: &Task,
        learner: &Learner,
        data: &PolicyData,
        poses: &[Pose],
        parts: usize,
        seed: u64,
    ) -> Result<Self> {
        data.check()?;
        if poses.len() != data.len() || !(1..=20).contains(&parts) {
            return Err(Error::invalid(
                "mixture",
                "one pose per pair and 1…20 parts",
            ));
        }
        let mut experts = Vec::new();
        let mut expert_parts = Vec::new();
        for part in 0..parts {
            let mut subset = PolicyData::default();
            for ((s, a), pose) in data.states.iter().zip(&data.actions).zip(poses) {
                if road_part(task, *pose, parts) == part {
                    subset.push(s.clone(), *a);
                }
            }
            if subset.len() >= 4 {
                experts.push(Driver::new(learner, &subset, task, seed)?);
                expert_parts.push(part);
            }
        }
        if experts.is_empty() {
            return Err(Error::invalid("mixture", "no part of the road has data"));
        }
        Ok(Self {
            experts,
            expert_parts,
            parts,
        })
    }

    /// The road part (of `parts`) at `pose`.
    pub fn part_at(&self, task: &Task, pose: Pose) -> usize {
        road_part(task, pose, self.parts)
    }

    /// Gated by where the vehicle is instead: the gate is 1 for the expert
    /// of the road part at `pose` and 0 for the others — a gate that knows
    /// what the observation does not say (where on the road the vehicle
    /// is). Where that part has no expert, the confidence gates decide.
    /// Returns the action and that expert's confidence.
    pub fn act_by_part(&self, task: &Task, pose: Pose, x: &[f64]) -> (f64, f64) {
        let part = self.part_at(task, pose);
        match self.expert_parts.iter().position(|&p| p == part) {
            Some(i) => {
                let (u, p) = self.experts[i].act(task, x);
                (u, p.confidence)
            }
            None => self.act(task, x),
        }
    }

    /// The gated action and the largest gate.
    pub fn act(&self, task: &Task, x: &[f64]) -> (f64, f64) {
        let mut num = 0.0;
        let mut den = 0.0;
        let mut top: f64 = 0.0;
        for e in &self.experts {
            let (u, p) = e.act(task, x);
            let gate = gate_of(p.confidence);
            num += gate * u;
            den += gate;
            top = top.max(p.confidence);
        }
        if den > 0.0 {
            (num / den, top)
        } else {
            (0.0, 0.0)
        }
    }
}

/// Which of `parts` equal stretches of the road `pose` is on.
pub(super) fn road_part(task: &Task, pose: Pose, parts: usize) -> usize {
    let at = task.road.project([pose.x, pose.y]).s / task.road.length();
    ((at * parts as f64) as usize).min(parts.saturating_sub(1))
}

/// An expert's gate from its confidence `c`: the odds `c / (1 − c)`. For
/// LWR (`c = n/(n + 1)`) that is the kernel mass `n` itself, so the gates
/// weigh the experts by how much of their data lies near `x` (the
/// confidences saturate near 1 where several experts have data and would
/// weigh them almost alike).
pub(super) fn gate_of(confidence: f64) -> f64 {
    let c = confidence.clamp(0.0, 1.0 - 1e-12);
    c / (1.0 - c)
}

/// The product of Gaussian experts `N(μᵢ, σᵢ²)`: precision-weighted,
/// `μ = Σ(μᵢ/σᵢ²) / Σ(1/σᵢ²)`, `σ² = 1 / Σ(1/σᵢ²)` (None when no expert
/// has a variance).
pub fn product_of_experts(predictions: &[Prediction]) -> Option<(f64, f64)> {
    let mut precision = 0.0;
    let mut weighted = 0.0;
    for p in predictions {
        if let Some(s) = p.std.filter(|s| *s > 0.0 && s.is_finite()) {
            precision += 1.0 / (s * s);
            weighted += p.action / (s * s);
        }
    }
    (precision > 0.0).then(|| (weighted / precision, 1.0 / precision))
}
