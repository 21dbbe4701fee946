//! The DMPs as movement models (`crate::movement`).

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::gmm::GmmParams;
use crate::movement::{Imitate, MovementModel, ReproduceConfig, Reproduction};
use crate::trajectory::Stroke;

use super::*;

/// The movement part of every DMP rollout: `samples` per τ.
pub(super) fn reproduce_config(config: &ReproduceConfig, tau: f64) -> DmpConfig {
    let tau = tau * config.duration_scale;
    DmpConfig {
        start: config.start.clone(),
        goal: config.goal.clone(),
        tau: Some(tau),
        dt: Some(tau / (config.samples - 1) as f64),
        horizon: Some(config.horizon),
        samples_per_tau: None,
        spatial_blend: None,
    }
}

impl Imitate for DmpParams {
    type Model = Dmp;

    fn imitate(&self, demos: &[Stroke], reference: usize) -> Result<Dmp> {
        let demo = demos.get(reference).ok_or(Error::NoDemonstrations)?;
        self.fit(demo)
    }
}

/// Both DMPs roll out from what they were learned from and reproduce the
/// same way: a rollout of the configured start, goal and duration,
/// `samples` per τ, run on to the horizon.
macro_rules! dmp_movement_model {
    ($model:ty) => {
        impl $model {
            /// What the rollout defaults to.
            pub(super) fn demonstrated(&self) -> Demonstrated<'_> {
                Demonstrated {
                    dim: self.dim,
                    start: &self.start,
                    goal: &self.goal,
                    tau: self.tau,
                    samples: self.samples,
                    extent: self.extent,
                }
            }
        }

        impl MovementModel for $model {
            fn as_any(&self) -> &dyn std::any::Any {
                self
            }

            fn dim(&self) -> usize {
                self.dim
            }

            fn start_goal(&self) -> Option<(Vec<f64>, Vec<f64>)> {
                Some((self.start.clone(), self.goal.clone()))
            }

            fn reproduce_fields(&self) -> crate::movement::ReproduceFields {
                crate::movement::ReproduceFields::GOAL_DIRECTED
            }

            fn reproduce(&self, config: &ReproduceConfig) -> Result<Reproduction> {
                config.check()?;
                Ok(Reproduction {
                    trajectory: self.rollout(&reproduce_config(config, self.tau))?,
                    movement_samples: config.samples,
                    covariances: None,
                    random: Vec::new(),
                })
            }

            fn warnings(&self) -> Vec<crate::movement::ModelWarning> {
                self.warnings.clone()
            }
        }
    };
}

dmp_movement_model!(Dmp);
dmp_movement_model!(DmpGmr);

/// DMP+GMR's hyper-parameters: the DMP and the GMM on its forcing terms.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DmpGmrParams {
    pub dmp: DmpParams,
    pub gmm: GmmParams,
}

impl Imitate for DmpGmrParams {
    type Model = DmpGmr;

    fn imitate(&self, demos: &[Stroke], _reference: usize) -> Result<DmpGmr> {
        DmpGmr::fit(&self.dmp, &self.gmm, demos)
    }
}
