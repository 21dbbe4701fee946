//! Policies in action–state space: a vehicle on a road the user draws,
//! behavioural cloning with the lecture's losses and regressors, the
//! distribution shift it suffers, and DAgger, confidence-based autonomy,
//! mixtures and products of experts, a learned forward model.

pub mod interactive;
pub mod learn;
pub mod road;
pub mod vehicle;

pub use interactive::{
    confidence_based_autonomy, dagger, dagger_step, longest_continuous_run, product_of_experts,
    BetaSchedule, CbaLap, CbaRun, DaggerIteration, DaggerMix, DaggerParams, DaggerRun, DaggerStep,
    Drive, DriveMetrics, Driver, ForwardModel, MixtureOfExperts, Task, Who,
};
pub use learn::{losses, Learner, Policy, PolicyData, Prediction};
pub use road::{Projection, Road};
pub use vehicle::{Pose, PurePursuit, Vehicle, DISCRETE_ACTIONS, OBSERVATION_DIM};
