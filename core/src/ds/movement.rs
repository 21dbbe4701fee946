//! The DS models as movement models (`crate::movement`).

use super::*;
use crate::error::Result;
use crate::trajectory::Stroke;

/// A DS reproduction: from the start (the demos' mean, or the one asked
/// for) towards the attractor (moved to the goal asked for), `samples`
/// samples over the demos' mean duration × `duration_scale`, then on for up
/// to `horizon` durations until it settles.
fn reproduce_ds(
    ds: &dyn DynamicalSystem,
    start: &[f64],
    duration: f64,
    config: &crate::movement::ReproduceConfig,
) -> Result<crate::movement::Reproduction> {
    config.check()?;
    let start = config.start.clone().unwrap_or_else(|| start.to_vec());
    let dt = duration / (config.samples - 1) as f64;
    let steps = ((config.samples - 1) as f64 * config.horizon.max(1.0)).ceil() as usize;
    let rollout = Rollout {
        dt,
        max_steps: steps.min(MAX_ROLLOUT_STEPS),
        stop_distance: 0.0,
        stop_speed: 0.0,
    }
    .run(ds, &start, |_, _| {})?;
    // The field has no clock: a slower reproduction is the same path with
    // stretched time.
    let times = rollout
        .times()
        .iter()
        .map(|t| t * config.duration_scale)
        .collect();
    let trajectory = Stroke::new(ds.dim(), times, rollout.positions().to_vec())?;
    Ok(crate::movement::Reproduction {
        movement_samples: config.samples.min(trajectory.len()),
        trajectory,
        covariances: None,
        random: Vec::new(),
    })
}

macro_rules! ds_movement_model {
    ($model:ty, $params:ty) => {
        impl crate::movement::Imitate for $params {
            type Model = $model;

            /// From the aligned demos (every second sample).
            fn imitate(&self, demos: &[Stroke], _reference: usize) -> Result<$model> {
                let data = DsData::new(demos, 2)?;
                Ok(self.fit(&data)?.into())
            }
        }

        impl crate::movement::MovementModel for $model {
            fn as_any(&self) -> &dyn std::any::Any {
                self
            }

            fn dim(&self) -> usize {
                self.frame.dim
            }

            fn start_goal(&self) -> Option<(Vec<f64>, Vec<f64>)> {
                Some((self.frame.start.clone(), self.frame.attractor.clone()))
            }

            fn reproduce_fields(&self) -> crate::movement::ReproduceFields {
                crate::movement::ReproduceFields::GOAL_DIRECTED
            }

            /// The demos were translated to end at one attractor (by more
            /// than a thousandth of their extent).
            fn warnings(&self) -> Vec<crate::movement::ModelWarning> {
                let share = self.frame.end_shift_share;
                if share > 1e-3 {
                    vec![crate::movement::ModelWarning::EndsTranslated {
                        share: 100.0 * share,
                    }]
                } else {
                    Vec::new()
                }
            }

            fn reproduce(
                &self,
                config: &crate::movement::ReproduceConfig,
            ) -> Result<crate::movement::Reproduction> {
                let moved;
                let ds: &$model = match &config.goal {
                    Some(goal) => {
                        moved = self.moved_to(goal)?;
                        &moved
                    }
                    None => self,
                };
                reproduce_ds(ds, &self.frame.start, self.frame.duration, config)
            }
        }
    };
}

impl From<SedsFit> for Seds {
    fn from(fit: SedsFit) -> Self {
        fit.model
    }
}

ds_movement_model!(Seds, SedsParams);
ds_movement_model!(ClfDm, ClfDmParams);
ds_movement_model!(LpvDs, LpvDsParams);
