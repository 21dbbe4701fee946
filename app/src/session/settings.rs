//! The document's settings sections, each with its check (the ranges and
//! cross-field rules serde cannot express, with the path of what is wrong).

use lfd_core::dtw::Reference;
use serde::{Deserialize, Serialize};

use super::View;
use crate::error::AppError;
use crate::limits::{self as lim, check_f64, check_point, check_usize};
use crate::scene3d::OrbitCamera;

/// Fit parameters the user controls.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FitParams {
    /// Number of GMM components.
    pub k: usize,
    /// Choose K by BIC over `1..=max_k` instead.
    pub choose_k_by_bic: bool,
    pub max_k: usize,
    /// Sakoe–Chiba band radius in samples.
    pub band: usize,
    pub reference: Reference,
    /// Samples per demonstration after resampling.
    pub resample: usize,
    /// Added to every covariance diagonal.
    pub regularization: f64,
    pub seed: u64,
    /// How EM starts: k-means++ (the default: on LASA it reaches the same
    /// or better log-likelihood more often) or equal time slices.
    pub em_start: lfd_core::gmm::GmmInit,
}

impl Default for FitParams {
    fn default() -> Self {
        Self {
            k: 6,
            choose_k_by_bic: false,
            max_k: 10,
            band: 20,
            reference: Reference::First,
            resample: 100,
            regularization: 1e-3,
            seed: 0,
            em_start: lfd_core::gmm::GmmInit::KMeans,
        }
    }
}

/// The arm: how it learns and how fast it writes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ArmSettings {
    /// ILC trials to run on the model's joint trajectory.
    pub ilc_trials: usize,
    /// ILC learning rate α.
    pub learning_rate: f64,
    /// Closed-loop bandwidth of the joint PD controllers (rad/s).
    pub bandwidth: f64,
    /// The arm writes this many times slower than the demos were drawn.
    pub slowdown: f64,
    /// The trial the arm plays (1-based; 0 or past the end: the last).
    pub shown_trial: usize,
    /// Draw the ink of the first trial and of the shown trial.
    pub first_ink: bool,
}

impl Default for ArmSettings {
    fn default() -> Self {
        let core = lfd_core::arm::WritingRunSettings::default();
        Self {
            ilc_trials: core.ilc_trials,
            learning_rate: core.learning_rate,
            bandwidth: core.bandwidth,
            slowdown: core.slowdown,
            shown_trial: 0,
            first_ink: true,
        }
    }
}

impl ArmSettings {
    /// The core's settings of a writing run.
    pub fn run_settings(&self) -> lfd_core::arm::WritingRunSettings {
        lfd_core::arm::WritingRunSettings {
            ilc_trials: self.ilc_trials.max(1),
            learning_rate: self.learning_rate,
            bandwidth: self.bandwidth,
            slowdown: self.slowdown,
            ..Default::default()
        }
    }
}

/// Which layers the canvas draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Layers {
    pub raw: bool,
    pub aligned: bool,
    pub ellipses: bool,
    pub regression: bool,
}

impl Default for Layers {
    fn default() -> Self {
        Self {
            raw: true,
            aligned: false,
            ellipses: true,
            regression: true,
        }
    }
}

/// Camera over the drawing plane: world point `center` sits at the canvas
/// centre, `zoom` screen points per world unit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    pub center: [f32; 2],
    pub zoom: f32,
}

impl Default for Camera {
    fn default() -> Self {
        Self {
            center: [0.0, 0.0],
            zoom: 1.0,
        }
    }
}

/// What the user looks at: saved with the session, never undone.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ViewState {
    pub view: View,
    pub layers: Layers,
    pub camera: Camera,
    /// The two demos the DTW view compares.
    pub dtw_pair: (usize, usize),
    /// Each pointer-down → up is a new demo (else strokes join the current demo).
    pub stroke_is_demo: bool,
    /// The 3D arm view's camera and playback speed (× real time).
    pub arm_camera: OrbitCamera,
    pub arm_speed: f64,
}

impl Default for ViewState {
    fn default() -> Self {
        Self {
            view: View::Gmr,
            layers: Layers::default(),
            camera: Camera::default(),
            dtw_pair: (0, 1),
            stroke_is_demo: true,
            arm_camera: OrbitCamera::default(),
            arm_speed: 1.0,
        }
    }
}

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

/// The character mode: what is taught (the session's demos are its
/// demonstrations), the strokes' names, and what to write. The stroke
/// library itself is learned from these (it is derived, never stale).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CharacterSettings {
    /// The character being taught (`None`: the built-in 木 library).
    pub taught: Option<char>,
    /// The taught character's stroke names, in stroke order (renames).
    pub names: Vec<String>,
    /// The characters of the last `write`.
    pub written: Vec<char>,
    /// Writing speed and size relative to the demonstrations.
    pub speed: f64,
    pub size: f64,
}

impl Default for CharacterSettings {
    fn default() -> Self {
        Self {
            taught: None,
            names: Vec::new(),
            written: Vec::new(),
            speed: 1.0,
            size: 1.0,
        }
    }
}

impl FitParams {
    /// `demos`: how many the session holds (the fit's rows grow with them).
    pub(crate) fn check(&self, demos: usize) -> Result<(), AppError> {
        let bad = |m: String| AppError::Session(m);
        check_usize("params.k", self.k, &lim::K)?;
        check_usize("params.max_k", self.max_k, &lim::K)?;
        check_usize("params.band", self.band, &lim::BAND)?;
        check_usize("params.resample", self.resample, &lim::RESAMPLE)?;
        if demos * self.resample > lim::FIT_ROWS {
            return Err(bad(format!(
                "{} demos × params.resample {} = {} fit rows, more than a fit may have ({})",
                demos,
                self.resample,
                demos * self.resample,
                lim::FIT_ROWS
            )));
        }
        check_f64(
            "params.regularization",
            self.regularization,
            &lim::REGULARIZATION,
        )?;
        if let Reference::Index(i) = self.reference {
            check_usize("params.reference", i, &(0..=demos.saturating_sub(1)))?;
        }
        Ok(())
    }
}

impl ArmSettings {
    /// The ILC and tracking settings' ranges.
    pub(crate) fn check(&self) -> Result<(), AppError> {
        check_usize("arm.ilc_trials", self.ilc_trials, &lim::ILC_TRIALS)?;
        check_f64("arm.learning_rate", self.learning_rate, &lim::LEARNING_RATE)?;
        check_f64("arm.bandwidth", self.bandwidth, &lim::BANDWIDTH)?;
        check_f64("arm.slowdown", self.slowdown, &lim::SLOWDOWN)?;
        check_usize(
            "arm.shown_trial",
            self.shown_trial,
            &(0..=*lim::ILC_TRIALS.end()),
        )?;
        Ok(())
    }
}

impl CharacterSettings {
    /// A taught character with a layout, names, what is written, speed and size.
    pub(crate) fn check(&self) -> Result<(), AppError> {
        let bad = |m: String| AppError::Session(m);
        if let Some(t) = self.taught {
            if crate::layouts::layout(t).is_none() {
                return Err(bad(format!(
                    "characters.taught is {t}, which has no layout (the studio ships {})",
                    crate::layouts::shipped()
                )));
            }
        }
        check_usize(
            "characters.names (count)",
            self.names.len(),
            &(0..=lim::CHARACTER_STROKES),
        )?;
        if let Some((i, n)) = self
            .names
            .iter()
            .enumerate()
            .find(|(_, n)| n.chars().count() > 16 || n.is_empty())
        {
            return Err(bad(format!(
                "characters.names[{i}] `{n}` must have 1…16 characters"
            )));
        }
        check_usize(
            "characters.written (count)",
            self.written.len(),
            &(0..=lim::WRITTEN),
        )?;
        check_f64("characters.speed", self.speed, &lim::CHARACTER_SPEED)?;
        check_f64("characters.size", self.size, &lim::CHARACTER_SIZE)?;
        Ok(())
    }
}

impl PolicySettings {
    /// The pairs (with no strays), their count, β, the poses, the threshold.
    pub(crate) fn check(&self) -> Result<(), AppError> {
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

impl ViewState {
    /// The cameras and the playback speed.
    pub(crate) fn check(&self) -> Result<(), AppError> {
        check_f64("view.camera.zoom", f64::from(self.camera.zoom), &lim::ZOOM)?;
        check_point("view.camera.center", &self.camera.center.map(f64::from))?;
        let cam = &self.arm_camera;
        check_f64(
            "view.arm_camera.distance",
            f64::from(cam.distance),
            &lim::ARM_DISTANCE,
        )?;
        check_point("view.arm_camera.target", &cam.target.map(f64::from))?;
        check_point(
            "view.arm_camera.yaw/pitch",
            &[f64::from(cam.yaw), f64::from(cam.pitch)],
        )?;
        check_f64("view.arm_speed", self.arm_speed, &lim::ARM_SPEED)?;
        Ok(())
    }
}
