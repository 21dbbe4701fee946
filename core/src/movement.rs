//! One interface for every movement model, so comparisons, metrics, the arm
//! and the studio work on any of them (in the spirit of `movement_primitives`'
//! `imitate → configure → open_loop`):
//!
//! - [`Imitate`]: hyper-parameters that learn a model from DTW-aligned
//!   demonstrations (`imitate(&demos, reference)`);
//! - [`MovementModel`]: the learned model reproduces the movement for a
//!   [`ReproduceConfig`] configuration (new start/goal, duration, via-points,
//!   samples) as a [`Reproduction`]: the mean trajectory, where the movement
//!   part ends, per-sample covariances when the model has them, and random
//!   samples when it is generative.
//!
//! GMR ([`TimeGmr`], here), DMP and DMP+GMR (in [`crate::dmp`]) and ProMP
//! (in [`crate::promp`]) implement both; a new model implements them in its
//! own module.
//!
//! ```
//! use lfd_core::movement::{Imitate, MovementModel, ReproduceConfig};
//! use lfd_core::dmp::DmpParams;
//! use lfd_core::trajectory::Stroke;
//! let t: Vec<f64> = (0..50).map(|i| i as f64 / 49.0).collect();
//! let demo = Stroke::new(1, t.clone(), t.iter().map(|u| u * u).collect()).unwrap();
//! let model = DmpParams::new(20).imitate(&[demo], 0).unwrap();
//! let out = model.reproduce(&ReproduceConfig::new(50).start_goal(None, Some(vec![2.0]))).unwrap();
//! assert!((out.trajectory.point(out.trajectory.len() - 1)[0] - 2.0).abs() < 1e-3);
//! ```

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::gmm::{Gmm, GmmParams};
/// A via-point: the trajectory passes through `position` (optionally with
/// `velocity`, per second) at phase `phase ∈ [0, 1]`, with observation noise
/// variance `noise` (a ProMP conditions on them; also `lfd_core::promp::ViaPoint`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ViaPoint {
    pub phase: f64,
    pub position: Vec<f64>,
    pub velocity: Option<Vec<f64>>,
    pub noise: f64,
}

/// The most trajectories a ProMP samples at once (`ProMp::sample`).
pub const MAX_DRAWS: usize = 10_000;

/// Default rollout length of a DMP in units of `τ`. At `t = τ` the spring
/// still trails the goal by ~1% of the amplitude; at `3τ` it has settled.
pub const DEFAULT_HORIZON: f64 = 3.0;
use crate::trajectory::{time_position_rows, Stroke};

/// How to reproduce a movement. Fields a model has no use for are ignored
/// (GMR has no start or goal; only a ProMP takes via-points and samples).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReproduceConfig {
    /// Samples over the movement itself (`t ∈ [0, duration]`), ≥ 2.
    pub samples: usize,
    /// Duration relative to the demonstrations (DMP τ, ProMP phase speed,
    /// GMR time axis).
    pub duration_scale: f64,
    /// New start and goal (`None`: as demonstrated).
    pub start: Option<Vec<f64>>,
    pub goal: Option<Vec<f64>>,
    /// Let a dynamical model run on for this many durations so it settles
    /// on its goal (DMPs; ≥ 1).
    pub horizon: f64,
    /// Via-points to condition on (ProMP).
    pub via_points: Vec<ViaPoint>,
    /// Random trajectories to draw from the (conditioned) distribution.
    pub random_samples: usize,
    pub seed: u64,
}

/// Which of a [`ReproduceConfig`]'s fields a model reads. `samples` is read
/// by every model and is not listed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ReproduceFields {
    pub duration_scale: bool,
    /// `start` and `goal`.
    pub start_goal: bool,
    pub horizon: bool,
    pub via_points: bool,
    /// `random_samples` and their `seed`.
    pub random_samples: bool,
}

impl ReproduceFields {
    /// A movement on the time axis (GMR): only its speed.
    pub const TIMED: Self = Self {
        duration_scale: true,
        start_goal: false,
        horizon: false,
        via_points: false,
        random_samples: false,
    };
    /// A movement to a goal that settles there (DMPs, stable DSs).
    pub const GOAL_DIRECTED: Self = Self {
        start_goal: true,
        horizon: true,
        ..Self::TIMED
    };
    /// A movement whose ends move but which stops at its duration
    /// (keyframes).
    pub const ENDS: Self = Self {
        start_goal: true,
        ..Self::TIMED
    };
    /// A distribution conditioned on via-points, sampled (ProMP).
    pub const DISTRIBUTION: Self = Self {
        via_points: true,
        random_samples: true,
        ..Self::TIMED
    };
}

impl ReproduceConfig {
    /// As demonstrated, `samples` samples over the movement, DMPs run on to
    /// [`DEFAULT_HORIZON`] τ.
    pub fn new(samples: usize) -> Self {
        Self {
            samples,
            duration_scale: 1.0,
            start: None,
            goal: None,
            horizon: DEFAULT_HORIZON,
            via_points: Vec::new(),
            random_samples: 0,
            seed: 0,
        }
    }

    /// A new start and goal (`None`: as demonstrated).
    pub fn start_goal(mut self, start: Option<Vec<f64>>, goal: Option<Vec<f64>>) -> Self {
        (self.start, self.goal) = (start, goal);
        self
    }

    pub fn duration_scale(mut self, scale: f64) -> Self {
        self.duration_scale = scale;
        self
    }

    pub fn horizon(mut self, horizon: f64) -> Self {
        self.horizon = horizon;
        self
    }

    pub fn via_points(mut self, via_points: Vec<ViaPoint>) -> Self {
        self.via_points = via_points;
        self
    }

    pub fn random_samples(mut self, count: usize, seed: u64) -> Self {
        self.random_samples = count;
        self.seed = seed;
        self
    }

    /// Rejects configurations no model can reproduce (every model's
    /// `reproduce` calls this first).
    pub fn check(&self) -> Result<()> {
        if !(2..=crate::trajectory::MAX_RESAMPLE).contains(&self.samples) {
            return Err(Error::out_of_range(
                "samples",
                self.samples,
                2,
                crate::trajectory::MAX_RESAMPLE,
            ));
        }
        if self.random_samples > MAX_DRAWS {
            return Err(Error::invalid(
                "random_samples",
                format!("at most {MAX_DRAWS}"),
            ));
        }
        if !(self.duration_scale.is_finite() && self.duration_scale > 0.0) {
            return Err(Error::not_positive("duration_scale", self.duration_scale));
        }
        if !(self.horizon.is_finite() && self.horizon >= 1.0) {
            return Err(Error::below("horizon", self.horizon, 1.0));
        }
        Ok(())
    }
}

/// What a model reproduced.
#[derive(Clone, Debug, PartialEq)]
pub struct Reproduction {
    /// The mean trajectory (times in seconds from 0); a DMP's includes the
    /// settling after its duration.
    pub trajectory: Stroke,
    /// Samples of `trajectory` that make up the movement (`t ≤ duration`);
    /// what metrics and the arm use.
    pub movement_samples: usize,
    /// Row-major `dim × dim` covariance per movement sample, for models with
    /// a distribution (GMR, ProMP).
    pub covariances: Option<Vec<f64>>,
    /// Random trajectories from the model's distribution (ProMP).
    pub random: Vec<Stroke>,
}

impl Reproduction {
    /// The movement without any settling tail.
    pub fn movement(&self) -> Result<Stroke> {
        let n = self.movement_samples.clamp(1, self.trajectory.len());
        let d = self.trajectory.dim();
        Stroke::new(
            d,
            self.trajectory.times()[..n].to_vec(),
            self.trajectory.positions()[..n * d].to_vec(),
        )
    }
}

/// A learned movement model.
pub trait MovementModel: Send + Sync + std::fmt::Debug {
    /// Degrees of freedom of the movement.
    fn dim(&self) -> usize;
    /// The demonstrated start and goal, when the model can be given new ones
    /// (`None`: it cannot; GMR and ProMP are changed through via-points).
    fn start_goal(&self) -> Option<(Vec<f64>, Vec<f64>)>;
    /// Reproduces the movement for `config`.
    fn reproduce(&self, config: &ReproduceConfig) -> Result<Reproduction>;
    /// Which of [`ReproduceConfig`]'s fields this model reads (it ignores
    /// the others; the studio offers only these).
    fn reproduce_fields(&self) -> ReproduceFields;
    /// What the user should know about the fit (empty: nothing).
    fn warnings(&self) -> Vec<ModelWarning> {
        Vec::new()
    }
    /// The concrete model, for views that show its internals (a DMP's
    /// forcing term).
    fn as_any(&self) -> &dyn std::any::Any;
}

/// Hyper-parameters that learn a [`MovementModel`] from DTW-aligned
/// demonstrations (same length and time base); `reference` is the index of
/// the demonstration the others were aligned to (a DMP learns from it alone).
pub trait Imitate {
    type Model: MovementModel + 'static;
    fn imitate(&self, demos: &[Stroke], reference: usize) -> Result<Self::Model>;
}

/// GMR of position on time as a movement model: a GMM on `(t, x, …)` rows,
/// conditioned on `t` at evenly spaced times over the demonstrations'
/// time span.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
pub struct TimeGmr {
    /// GMM on `(t, position)` rows.
    pub gmm: Gmm,
    /// The demonstrations' time span.
    pub start_time: f64,
    pub end_time: f64,
}

impl TimeGmr {
    /// Wraps an already fitted mixture (e.g. the live pipeline's).
    pub fn new(gmm: Gmm, start_time: f64, end_time: f64) -> Result<Self> {
        let model = Self {
            gmm,
            start_time,
            end_time,
        };
        model.validate()?;
        Ok(model)
    }

    /// A mixture on `(t, position)` (dimension ≥ 2) and a finite time span
    /// with start < end; run on deserialisation too.
    pub fn validate(&self) -> Result<()> {
        let (gmm, start_time, end_time) = (&self.gmm, self.start_time, self.end_time);
        if gmm.dim() < 2 {
            return Err(Error::invalid(
                "gmm",
                "GMR on time needs a mixture on (t, position), dimension ≥ 2",
            ));
        }
        if !(start_time.is_finite() && end_time.is_finite() && end_time > start_time) {
            return Err(Error::invalid(
                "time span",
                format!("needs start < end, got {start_time} … {end_time}"),
            ));
        }
        Ok(())
    }
}

/// GMR's hyper-parameters: the GMM on `(t, position)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TimeGmrParams {
    pub gmm: GmmParams,
}

impl Imitate for TimeGmrParams {
    type Model = TimeGmr;

    fn imitate(&self, demos: &[Stroke], reference: usize) -> Result<TimeGmr> {
        let rows = time_position_rows(demos)?;
        let fit = self.gmm.fit_rows(&rows)?;
        let span = demos.get(reference).ok_or(Error::NoDemonstrations)?;
        TimeGmr::new(fit.model, span.start_time(), span.end_time())
    }
}

impl MovementModel for TimeGmr {
    fn as_any(&self) -> &dyn std::any::Any {
        self
    }

    fn dim(&self) -> usize {
        self.gmm.dim() - 1
    }

    fn start_goal(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        None
    }

    fn reproduce_fields(&self) -> ReproduceFields {
        ReproduceFields::TIMED
    }

    fn reproduce(&self, config: &ReproduceConfig) -> Result<Reproduction> {
        config.check()?;
        let n = config.samples;
        let span = self.end_time - self.start_time;
        let queries: Vec<f64> = (0..n)
            .map(|i| self.start_time + span * i as f64 / (n - 1) as f64)
            .collect();
        let outputs: Vec<usize> = (1..self.gmm.dim()).collect();
        let regression = self.gmm.condition(&[0], &outputs)?.predict_many(&queries)?;
        let times = queries
            .iter()
            .map(|t| (t - self.start_time) * config.duration_scale)
            .collect();
        Ok(Reproduction {
            trajectory: Stroke::new(self.dim(), times, regression.means)?,
            movement_samples: n,
            covariances: Some(regression.covariances),
            random: Vec::new(),
        })
    }
}

validated_serde!(TimeGmr);

/// Something about a fitted model the user should know (today: the
/// DMPs' one warning).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, thiserror::Error)]
pub enum ModelWarning {
    /// Classic scaling on a coordinate whose start and goal nearly coincide:
    /// the forcing term is divided by `g − x₀`, so moving the goal rescales
    /// it by `(g' − x₀')/(g − x₀)` and the rollout overshoots.
    #[error(
        "coordinate {dof} starts and ends {share:.1}% of its extent apart: with the classic \
         (g − x₀) scaling a moved goal magnifies its forcing term; the Hoffmann or spatial \
         scaling keeps it bounded"
    )]
    SmallAmplitude { dof: usize, share: f64 },
    /// Spatial scaling on a demonstration whose start and goal are close
    /// for its size: the similarity would magnify a moved goal's forcing
    /// term by `‖g′ − x₀′‖ / ‖g − x₀‖`, so the rollout blends towards
    /// Hoffmann's ([`crate::dmp::spatial_blend`]).
    #[error(
        "the demonstration ends {share:.1}% of its extent from its start: spatial scaling \
         would magnify a moved goal's forcing term, so it applies {blend_percent:.0}% and \
         Hoffmann's scaling the rest (fully from 30%)",
        blend_percent = 100.0 * blend
    )]
    ShortSpatialBase { share: f64, blend: f64 },
    /// A stable DS has one attractor: the demos, which ended apart, were
    /// each translated to end at it (up to `share` % of their extent).
    #[error(
        "the demos ended apart: each was translated to end at one attractor (by up to \
         {share:.1}% of their extent)"
    )]
    EndsTranslated { share: f64 },
}
