//! The session file: one versioned JSON document holding the [`Content`]
//! (demonstrations and every setting that shapes a result — what undo and
//! redo restore) and the [`ViewState`] (what the user looked at, restored
//! with the file but never undone). Loading checks the format and version,
//! migrates version 1 files, re-validates every stroke through `lfd-core`'s
//! types and every model's settings through its panel; any failure is an
//! [`AppError`] and the caller's current session stays untouched.

use crate::shared::Shared;
use lfd_core::dtw::Reference;
use lfd_core::trajectory::{Demonstration, Stroke};
use serde::{Deserialize, Serialize};

use crate::error::AppError;
pub use crate::models::ModelSettings;
use crate::scene3d::OrbitCamera;

/// The format tag every session file carries.
pub const FORMAT: &str = "lfd-studio-session";
/// The newest session version this build reads and the one it writes.
/// Version 2: per-model settings keyed by model id, the arm camera and
/// playback speed in the view state, ProMP via-point spread relative to the
/// demos' extent. Version 3: the fitted policy of the Policies mode
/// (`policy`, optional; version 2 files load unchanged).
pub const VERSION: u32 = 3;

/// The sample session a first start opens (written by
/// `app/examples/make_sample.rs`).
pub const SAMPLE_SESSION: &str = include_str!("../../../assets/sample-session.json");

/// Which views the studio offers (saved in sessions by their lowercase name,
/// the headless renderer's `--view`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(not(target_arch = "wasm32"), derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum View {
    /// Raw demonstrations only.
    Demos,
    /// Demonstrations with the GMM's 1σ/2σ ellipses.
    Gmm,
    /// Aligned demonstrations with the GMR mean and covariance tube.
    #[default]
    Gmr,
    /// The DTW accumulated-cost matrix of two demos, path and band.
    Dtw,
    /// x(t), y(t) with the GMM ellipses in (t, x) and (t, y).
    Time,
    /// The selected movement model with its handles.
    Model,
    /// DMP internals: forcing term, basis activations, canonical phase.
    Dmp,
    /// All models side by side on the same demos, with metrics.
    Compare,
    /// The simulated Baxter arm writing the selected model (3D).
    Arm,
    /// The arm's seven joint angles (Li et al. 2018, Fig. 6).
    Joints,
    /// Characters: teach one, write others from its strokes, recognise.
    Characters,
    /// A stable dynamical system's field: streamlines, the draggable
    /// attractor, rollouts from a click, perturbed by dragging.
    Ds,
    /// The keyframe model: way points with their variance, the spline.
    Keyframes,
    /// The lecture's comparison of representations, measured.
    Representations,
    /// Policies: behavioural cloning, distribution shift, DAgger, CBA.
    Policies,
}

impl View {
    /// The saved (and command-line) name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Demos => "demos",
            Self::Gmm => "gmm",
            Self::Gmr => "gmr",
            Self::Dtw => "dtw",
            Self::Time => "time",
            Self::Model => "model",
            Self::Dmp => "dmp",
            Self::Compare => "compare",
            Self::Arm => "arm",
            Self::Joints => "joints",
            Self::Characters => "characters",
            Self::Ds => "ds",
            Self::Keyframes => "keyframes",
            Self::Representations => "representations",
            Self::Policies => "policies",
        }
    }
}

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

/// What undo and redo restore: the demonstrations and every setting that
/// changes a result.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Content {
    /// The two large sections are [`Shared`]: an undo step holds a copy of
    /// a section only when its edit changed it.
    /// Shared per demo too: adding a stroke copies the list of pointers,
    /// not the other demos.
    pub demos: Shared<Vec<Shared<Demonstration>>>,
    pub params: FitParams,
    pub models: ModelSettings,
    pub arm: ArmSettings,
    pub characters: CharacterSettings,
    pub policies: Shared<PolicySettings>,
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

/// Demos as the document holds them (each shared between undo steps).
pub fn shared_demos(demos: Vec<Demonstration>) -> Shared<Vec<Shared<Demonstration>>> {
    demos
        .into_iter()
        .map(Shared::new)
        .collect::<Vec<_>>()
        .into()
}

impl Content {
    /// Every demo as one stroke (multi-stroke demos joined in time).
    pub fn demo_strokes(&self) -> Vec<Stroke> {
        self.demos.iter().map(|d| d.concatenated()).collect()
    }

    /// The demos as the core takes them (a copy).
    pub fn demo_list(&self) -> Vec<Demonstration> {
        self.demos.iter().map(|d| (**d).clone()).collect()
    }

    /// The largest side of the demos' bounding box (1 without demos): the
    /// scale relative settings refer to.
    pub fn extent(&self) -> f64 {
        demos_extent(self.demos.iter().map(|d| &**d))
    }

    /// The demonstrations as the core's CSV.
    pub fn export_csv(&self) -> Result<String, AppError> {
        let mut bytes = Vec::new();
        lfd_core::trajectory::write_csv(&self.demo_list(), &mut bytes)?;
        String::from_utf8(bytes).map_err(|e| AppError::Format(e.to_string()))
    }
}

/// The largest side of the bounding box of `demos` (1 when there are none).
pub fn demos_extent<'a>(demos: impl IntoIterator<Item = &'a Demonstration>) -> f64 {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for s in demos.into_iter().flat_map(Demonstration::strokes) {
        for (k, (a, b)) in s.bounds().into_iter().enumerate().take(2) {
            lo[k] = lo[k].min(a);
            hi[k] = hi[k].max(b);
        }
    }
    let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    if extent.is_finite() && extent > 0.0 {
        extent
    } else {
        1.0
    }
}

/// Reads demonstrations from the core's CSV format (2-D, as the studio draws).
pub fn demos_from_csv(text: &str) -> Result<Vec<Demonstration>, AppError> {
    let demos = lfd_core::trajectory::read_csv(text.as_bytes())?;
    if let Some(d) = demos.iter().position(|d| d.dim() != 2) {
        return Err(AppError::Format(format!(
            "the studio draws 2-D demonstrations; demo {d} of this CSV has {} coordinates",
            demos[d].dim()
        )));
    }
    Ok(demos)
}

/// One studio session as saved.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Session {
    #[serde(flatten)]
    pub content: Content,
    pub view: ViewState,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub policy: Option<SavedPolicy>,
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
    /// Whether it was fitted on what `policies` holds.
    pub fn fits(&self, policies: &PolicySettings) -> bool {
        self.learner == policies.learner
            && self.teacher_pairs == policies.teacher.len()
            && self.aggregated_pairs == policies.aggregated.len()
    }
}

/// A version 2 file as read: every top-level field by name.
#[derive(Deserialize, Default)]
#[serde(default)]
struct SessionFile {
    #[allow(dead_code)] // checked before, kept for the full field list
    format: String,
    #[allow(dead_code)]
    version: u32,
    demos: Vec<Demonstration>,
    params: FitParams,
    models: ModelSettings,
    arm: ArmSettings,
    characters: CharacterSettings,
    policies: PolicySettings,
    view: ViewState,
    policy: Option<SavedPolicy>,
}

#[derive(Serialize)]
struct Envelope<'a> {
    format: &'static str,
    version: u32,
    #[serde(flatten)]
    session: &'a Session,
}

impl Session {
    /// The embedded sample session.
    pub fn sample() -> Self {
        // The sample is committed and tested; should it ever be broken, an
        // empty session is still a working studio.
        Self::from_json(SAMPLE_SESSION).unwrap_or_default()
    }

    /// The session as versioned JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string(&Envelope {
            format: FORMAT,
            version: VERSION,
            session: self,
        })
        .unwrap_or_default()
    }

    /// Parses a session file (version 1 or 2) and holds every value to its
    /// range ([`crate::limits`]). Errors say where: the field path for a value
    /// of the wrong type (`demos[3].strokes[0].t[17]: invalid type …`) or out
    /// of range, the key for one the format does not know.
    pub fn from_json(text: &str) -> Result<Self, AppError> {
        let bad = |m: String| AppError::Session(m);
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| bad(format!("not a JSON session file: {e}")))?;
        let Some(object) = value.as_object() else {
            return Err(bad("not an lfd-studio session (not a JSON object)".into()));
        };
        let format = object.get("format").and_then(|f| f.as_str());
        if format != Some(FORMAT) {
            return Err(bad(format!(
                "not an lfd-studio session (format is {}, expected \"{FORMAT}\")",
                format.map_or("missing".to_owned(), |f| format!("\"{f}\""))
            )));
        }
        let version = match object.get("version") {
            None => return Err(bad("the session has no `version`".into())),
            Some(v) => v
                .as_u64()
                .ok_or_else(|| bad(format!("`version` must be a whole number like 2, got {v}")))?,
        };
        if version > u64::from(VERSION) {
            return Err(bad(format!(
                "this session was written by a newer lfd-studio (version {version}); this one reads versions up to {VERSION}"
            )));
        }
        const KEYS: [&str; 10] = [
            "format",
            "version",
            "demos",
            "params",
            "models",
            "arm",
            "characters",
            "policies",
            "view",
            "policy",
        ];
        if let Some(key) = object.keys().find(|k| !KEYS.contains(&k.as_str())) {
            return Err(bad(format!(
                "unknown key `{key}` (a session has {})",
                KEYS.join(", ")
            )));
        }
        let located = |e: serde_path_to_error::Error<serde_json::Error>| {
            bad(format!("{}: {}", e.path(), e.inner()))
        };
        let session = if version < 2 {
            let legacy: v1::SessionV1 = serde_path_to_error::deserialize(value).map_err(located)?;
            legacy.migrate()
        } else {
            // Field by field (not through `Session`'s flatten, which buffers
            // and loses the path of an error).
            let file: SessionFile = serde_path_to_error::deserialize(value).map_err(located)?;
            Session {
                content: Content {
                    demos: shared_demos(file.demos),
                    params: file.params,
                    models: file.models,
                    arm: file.arm,
                    characters: file.characters,
                    policies: file.policies.into(),
                },
                view: file.view,
                policy: file.policy,
            }
        };
        session.check()?;
        Ok(session)
    }

    /// Every range and cross-field rule serde cannot express.
    pub(crate) fn check(&self) -> Result<(), AppError> {
        use crate::limits::{self as lim, check_f64, check_point, check_usize};
        let bad = |m: String| AppError::Session(m);
        let c = &self.content;
        if c.demos.len() > lim::DEMOS {
            return Err(bad(format!(
                "{} demos, more than a session may hold ({})",
                c.demos.len(),
                lim::DEMOS
            )));
        }
        let mut samples = 0;
        for (i, demo) in c.demos.iter().enumerate() {
            if demo.dim() != 2 {
                return Err(bad(format!(
                    "demos[{i}] has {} coordinates: the studio draws 2-D demonstrations",
                    demo.dim()
                )));
            }
            for (j, stroke) in demo.strokes().iter().enumerate() {
                samples += stroke.len();
                for (k, p) in stroke.points().enumerate() {
                    check_point(&format!("demos[{i}].strokes[{j}].pos[{k}]"), p)?;
                }
                check_f64(
                    &format!("demos[{i}].strokes[{j}] duration (s)"),
                    stroke.duration(),
                    &(0.0..=lim::DEMO_SECONDS),
                )?;
                check_f64(
                    &format!("demos[{i}].strokes[{j}].t[0]"),
                    stroke.start_time(),
                    &(-lim::COORDINATE..=lim::COORDINATE),
                )?;
            }
            // The duration `concatenated()` would have (strokes shifted so
            // none starts before the last ended), without copying the demo.
            let strokes = demo.strokes();
            let end = strokes[1..].iter().fold(strokes[0].end_time(), |end, s| {
                s.end_time() + (end - s.start_time()).max(0.0)
            });
            let span = end - strokes[0].start_time();
            check_f64(
                &format!("demos[{i}] duration (s)"),
                span,
                &(0.0..=lim::DEMO_SECONDS),
            )?;
        }
        if samples > lim::SAMPLES {
            return Err(bad(format!(
                "{samples} samples, more than a session may hold ({})",
                lim::SAMPLES
            )));
        }
        let p = &c.params;
        check_usize("params.k", p.k, &lim::K)?;
        check_usize("params.max_k", p.max_k, &lim::K)?;
        check_usize("params.band", p.band, &lim::BAND)?;
        check_usize("params.resample", p.resample, &lim::RESAMPLE)?;
        if c.demos.len() * p.resample > lim::FIT_ROWS {
            return Err(bad(format!(
                "{} demos × params.resample {} = {} fit rows, more than a fit may have ({})",
                c.demos.len(),
                p.resample,
                c.demos.len() * p.resample,
                lim::FIT_ROWS
            )));
        }
        check_f64(
            "params.regularization",
            p.regularization,
            &lim::REGULARIZATION,
        )?;
        if let Reference::Index(i) = p.reference {
            check_usize(
                "params.reference",
                i,
                &(0..=c.demos.len().saturating_sub(1)),
            )?;
        }
        check_f64(
            "models.duration_scale",
            c.models.duration_scale,
            &lim::DURATION_SCALE,
        )?;
        crate::models::check_settings(&c.models)?;
        let a = &c.arm;
        check_usize("arm.ilc_trials", a.ilc_trials, &lim::ILC_TRIALS)?;
        check_f64("arm.learning_rate", a.learning_rate, &lim::LEARNING_RATE)?;
        check_f64("arm.bandwidth", a.bandwidth, &lim::BANDWIDTH)?;
        check_f64("arm.slowdown", a.slowdown, &lim::SLOWDOWN)?;
        check_usize(
            "arm.shown_trial",
            a.shown_trial,
            &(0..=*lim::ILC_TRIALS.end()),
        )?;
        let ch = &c.characters;
        if let Some(t) = ch.taught {
            if crate::layouts::layout(t).is_none() {
                return Err(bad(format!(
                    "characters.taught is {t}, which has no layout (the studio ships {})",
                    crate::layouts::shipped()
                )));
            }
        }
        check_usize(
            "characters.names (count)",
            ch.names.len(),
            &(0..=lim::CHARACTER_STROKES),
        )?;
        if let Some((i, n)) = ch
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
            ch.written.len(),
            &(0..=lim::WRITTEN),
        )?;
        check_f64("characters.speed", ch.speed, &lim::CHARACTER_SPEED)?;
        let pol = &c.policies;
        for (name, data) in [
            ("policies.teacher", &pol.teacher),
            ("policies.aggregated", &pol.aggregated),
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
        let pairs = pol.teacher.len() + pol.aggregated.len();
        if pairs > lim::POLICY_PAIRS {
            return Err(bad(format!(
                "policies: {pairs} state–action pairs, more than a session may hold ({})",
                lim::POLICY_PAIRS
            )));
        }
        if let lfd_core::policy::BetaSchedule::Decay { p } = pol.beta {
            check_f64("policies.beta.p", p, &(0.0..=1.0))?;
        }
        for (name, poses) in [
            ("policies.teacher_poses", &pol.teacher_poses),
            ("policies.aggregated_poses", &pol.aggregated_poses),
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
        if let Some(saved) = &self.policy {
            let dim = saved.driver.policy.input_dim();
            if dim != lfd_core::policy::OBSERVATION_DIM {
                return Err(bad(format!(
                    "policy: reads {dim} numbers, the observation has {}",
                    lfd_core::policy::OBSERVATION_DIM
                )));
            }
            if saved.driver.discrete != saved.learner.is_classifier() {
                return Err(bad(
                    "policy: `discrete` must say whether its learner is a classifier".into(),
                ));
            }
        }
        check_f64("policies.cba_threshold", pol.cba_threshold, &(0.0..=1.0))?;
        check_usize("policies.frames_per_step", pol.frames_per_step, &(1..=60))?;
        check_f64("characters.size", ch.size, &lim::CHARACTER_SIZE)?;
        let v = &self.view;
        check_f64("view.camera.zoom", f64::from(v.camera.zoom), &lim::ZOOM)?;
        check_point("view.camera.center", &v.camera.center.map(f64::from))?;
        let cam = &v.arm_camera;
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
        check_f64("view.arm_speed", v.arm_speed, &lim::ARM_SPEED)?;
        Ok(())
    }
}

mod v1;
