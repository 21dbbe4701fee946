//! The Policies mode's section of the session: the road, the learner, the
//! teacher's and the labelled pairs, with its check. Below the session,
//! which holds it.

use serde::{Deserialize, Serialize};

use crate::error::AppError;
use crate::limits::{self as lim, check_f64, check_usize};

/// The Policies mode: the road, the learner, the teacher's state–action
/// pairs (and where they were driven), and the pairs labelled since
/// (DAgger, confidence-based autonomy). The fitted policy is saved beside
/// (the session's `policy`, [`SavedPolicy`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PolicySettings {
    /// `None`: the sample track.
    pub road: Option<lfd_core::policy::Road>,
    pub learner: lfd_core::policy::Learner,
    pub teacher: lfd_core::policy::PolicyData,
    pub teacher_poses: Vec<lfd_core::policy::Pose>,
    pub aggregated: lfd_core::policy::PolicyData,
    /// Where each labelled pair's state was visited (files from before it
    /// have none: the mixture of experts then trains on the teacher's).
    pub aggregated_poses: Vec<lfd_core::policy::Pose>,
    pub beta: lfd_core::policy::BetaSchedule,
    pub cba_threshold: f64,
    /// Frames per simulation step while a person drives (slow motion).
    pub frames_per_step: usize,
}

impl Default for PolicySettings {
    fn default() -> Self {
        Self {
            road: None,
            learner: lfd_core::policy::Learner::Lwr { bandwidth: 0.5 },
            teacher: lfd_core::policy::PolicyData::default(),
            teacher_poses: Vec::new(),
            aggregated: lfd_core::policy::PolicyData::default(),
            aggregated_poses: Vec::new(),
            beta: lfd_core::policy::BetaSchedule::Decay { p: 0.5 },
            cba_threshold: 0.8,
            frames_per_step: 2,
        }
    }
}

impl PolicySettings {
    /// The road driven on.
    pub fn road(&self) -> lfd_core::policy::Road {
        self.road
            .clone()
            .unwrap_or_else(lfd_core::policy::Road::sample)
    }

    /// Everything the learner is fitted on: the teacher's pairs and the
    /// labelled ones.
    pub fn training_data(&self) -> lfd_core::policy::PolicyData {
        let mut all = self.teacher.clone();
        all.extend(&self.aggregated);
        all
    }

    pub fn task(&self) -> lfd_core::policy::Task {
        lfd_core::policy::Task {
            road: self.road(),
            ..lfd_core::policy::Task::default()
        }
    }
}

impl PolicySettings {
    /// The pairs (with no strays), their count, β, the poses, the threshold.
    pub fn check(&self) -> Result<(), AppError> {
        let bad = |m: String| AppError::Session(m);
        for (name, data) in [
            ("policies.teacher", &self.teacher),
            ("policies.aggregated", &self.aggregated),
        ] {
            if data.is_empty() {
                // No pairs: nothing else either (a pair pushed later would
                // pair with a stray state or weight).
                let weights = data.weights.as_ref().map_or(0, Vec::len);
                if !data.states.is_empty() || weights > 0 {
                    return Err(bad(format!(
                        "{name}: {} states and {weights} weights but no actions",
                        data.states.len()
                    )));
                }
            } else {
                data.check()
                    .map_err(|e| AppError::Session(format!("{name}: {e}")))?;
                if data.dim() != lfd_core::policy::OBSERVATION_DIM {
                    return Err(AppError::Session(format!(
                        "{name}: states have {} numbers, the observation has {}",
                        data.dim(),
                        lfd_core::policy::OBSERVATION_DIM
                    )));
                }
            }
        }
        let pairs = self.teacher.len() + self.aggregated.len();
        if pairs > lim::POLICY_PAIRS {
            return Err(bad(format!(
                "policies: {pairs} state–action pairs, more than a session may hold ({})",
                lim::POLICY_PAIRS
            )));
        }
        if let lfd_core::policy::BetaSchedule::Decay { p } = self.beta {
            check_f64("policies.beta.p", p, &(0.0..=1.0))?;
        }
        for (name, poses) in [
            ("policies.teacher_poses", &self.teacher_poses),
            ("policies.aggregated_poses", &self.aggregated_poses),
        ] {
            if poses.len() > lim::POLICY_PAIRS {
                return Err(bad(format!("{name}: too many")));
            }
            if poses
                .iter()
                .any(|p| !(p.x.is_finite() && p.y.is_finite() && p.heading.is_finite()))
            {
                return Err(bad(format!("{name}: every pose must be finite")));
            }
        }
        check_f64("policies.cba_threshold", self.cba_threshold, &(0.0..=1.0))?;
        check_usize("policies.frames_per_step", self.frames_per_step, &(1..=60))?;
        Ok(())
    }
}

/// The Policies mode's fitted policy, saved with the session so opening it
/// does not refit (an MLP ensemble takes ~0.2 s natively, more in the
/// page). It is used when it was fitted with the session's learner on as
/// many teacher and labelled pairs as the session holds (pairs are only
/// appended or cleared); otherwise the studio refits — the learners are
/// seeded, so to the same policy.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SavedPolicy {
    pub learner: lfd_core::policy::Learner,
    pub teacher_pairs: usize,
    pub aggregated_pairs: usize,
    pub driver: lfd_core::policy::Driver,
}

impl SavedPolicy {
    /// The saved policy reads the observation and says whether it classifies.
    pub fn check(&self) -> Result<(), AppError> {
        let bad = |m: String| AppError::Session(m);
        let dim = self.driver.policy.input_dim();
        if dim != lfd_core::policy::OBSERVATION_DIM {
            return Err(bad(format!(
                "policy: reads {dim} numbers, the observation has {}",
                lfd_core::policy::OBSERVATION_DIM
            )));
        }
        if self.driver.discrete != self.learner.is_classifier() {
            return Err(bad(
                "policy: `discrete` must say whether its learner is a classifier".into(),
            ));
        }
        Ok(())
    }
}

impl SavedPolicy {
    /// Whether it was fitted on what `policies` holds.
    pub fn fits(&self, policies: &PolicySettings) -> bool {
        self.learner == policies.learner
            && self.teacher_pairs == policies.teacher.len()
            && self.aggregated_pairs == policies.aggregated.len()
    }
}
