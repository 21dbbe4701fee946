//! The studio's session: demonstrations + parameters + view, as one versioned
//! JSON document. Loading checks the format and version first, then every
//! stroke is re-validated by `lfd-core`'s types; any failure is an error
//! message and the caller's current session stays untouched.

use lfd_core::dtw::Reference;
use lfd_core::trajectory::{Demonstration, Stroke};
use serde::{Deserialize, Serialize};

/// The format tag every session file carries.
pub const FORMAT: &str = "lfd-studio-session";
/// The newest session version this build reads and the one it writes.
pub const VERSION: u32 = 1;

/// The sample session a first start opens (written by
/// `app/examples/make_sample.rs`).
pub const SAMPLE_SESSION: &str = include_str!("../../assets/sample-session.json");

/// Which views the studio offers (also the headless renderer's `--view`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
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
    /// The selected movement model (GMR, DMP, DMP+GMR, ProMP) with its
    /// handles: start/goal, via-points.
    Model,
    /// DMP internals: forcing term target vs learned, basis activations,
    /// canonical phase.
    Dmp,
    /// All models side by side on the same demos, with metrics.
    Compare,
    /// The simulated Baxter arm writing the selected model on a page (3D).
    Arm,
    /// The arm's seven joint angles for the demos and the model (Li et al.
    /// 2018, Fig. 6).
    Joints,
}

impl View {
    pub const ALL: [Self; 10] = [
        Self::Demos,
        Self::Gmm,
        Self::Gmr,
        Self::Dtw,
        Self::Time,
        Self::Model,
        Self::Dmp,
        Self::Compare,
        Self::Arm,
        Self::Joints,
    ];

    pub fn label(self) -> &'static str {
        match self {
            Self::Demos => "Demos",
            Self::Gmm => "GMM",
            Self::Gmr => "GMR",
            Self::Dtw => "DTW",
            Self::Time => "Time plots",
            Self::Model => "Model",
            Self::Dmp => "DMP plots",
            Self::Compare => "Compare",
            Self::Arm => "Arm",
            Self::Joints => "Joint plots",
        }
    }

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
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|v| v.name() == name)
    }
}

/// Fit parameters the user controls.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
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
        }
    }
}

/// The movement models the studio reproduces the demos with.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum ModelKind {
    /// GMR of position on time (the mean and covariance tube).
    #[default]
    Gmr,
    /// A DMP learned from the reference demonstration.
    Dmp,
    /// One DMP whose forcing term is GMR over all demos (Li et al. 2018).
    DmpGmr,
    /// A ProMP over all demos, conditioned on via-points.
    ProMp,
}

impl ModelKind {
    pub const ALL: [Self; 4] = [Self::Gmr, Self::Dmp, Self::DmpGmr, Self::ProMp];

    pub fn label(self) -> &'static str {
        match self {
            Self::Gmr => "GMR",
            Self::Dmp => "DMP",
            Self::DmpGmr => "DMP+GMR",
            Self::ProMp => "ProMP",
        }
    }
}

/// A ProMP via-point the user placed: position at a phase in [0, 1].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViaPointSetting {
    pub phase: f64,
    pub position: [f64; 2],
}

/// The selected model and its handles.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ModelSettings {
    pub kind: ModelKind,
    /// DMP start and goal (world coordinates); `None`: as demonstrated.
    pub dmp_start: Option<[f64; 2]>,
    pub dmp_goal: Option<[f64; 2]>,
    /// Duration relative to the demonstrations (DMP τ, ProMP phase speed).
    pub duration_scale: f64,
    pub dmp_basis: usize,
    pub promp_basis: usize,
    pub via_points: Vec<ViaPointSetting>,
    /// Observation noise variance of via-points (world units²).
    pub via_noise: f64,
    /// ProMP samples to draw (0: none).
    pub samples: usize,
    /// Seed of the samples ("New samples" draws another set).
    pub sample_seed: u64,
}

impl Default for ModelSettings {
    fn default() -> Self {
        Self {
            kind: ModelKind::Gmr,
            dmp_start: None,
            dmp_goal: None,
            duration_scale: 1.0,
            dmp_basis: 30,
            promp_basis: 20,
            via_points: Vec::new(),
            via_noise: 1.0,
            samples: 0,
            sample_seed: 0,
        }
    }
}

/// The arm view: ILC, playback and camera.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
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
    /// Playback speed (× real time).
    pub speed: f64,
    /// Draw the ink of the first trial and of the shown trial.
    pub first_ink: bool,
    pub camera: crate::scene3d::OrbitCamera,
}

impl Default for ArmSettings {
    fn default() -> Self {
        Self {
            ilc_trials: 10,
            learning_rate: 1.0,
            bandwidth: 12.0,
            slowdown: 3.0,
            shown_trial: 0,
            speed: 1.0,
            first_ink: true,
            camera: crate::scene3d::OrbitCamera::default(),
        }
    }
}

/// Which layers the canvas draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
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

/// What the user looks at.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ViewState {
    pub view: View,
    pub layers: Layers,
    pub camera: Camera,
    /// The two demos the DTW view compares.
    pub dtw_pair: (usize, usize),
    /// Each pointer-down → up is a new demo (else strokes join the current demo).
    pub stroke_is_demo: bool,
}

impl Default for ViewState {
    fn default() -> Self {
        Self {
            view: View::Gmr,
            layers: Layers::default(),
            camera: Camera::default(),
            dtw_pair: (0, 1),
            stroke_is_demo: true,
        }
    }
}

/// One studio session.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Session {
    pub demos: Vec<Demonstration>,
    pub params: FitParams,
    pub view: ViewState,
    pub models: ModelSettings,
    pub arm: ArmSettings,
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

    /// Parses a session file; the message says what is wrong with it.
    pub fn from_json(text: &str) -> Result<Self, String> {
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| format!("not a JSON session file: {e}"))?;
        let format = value.get("format").and_then(|f| f.as_str());
        if format != Some(FORMAT) {
            return Err(format!(
                "not an lfd-studio session (format is {}, expected \"{FORMAT}\")",
                format.map_or("missing".to_owned(), |f| format!("\"{f}\""))
            ));
        }
        let version = value
            .get("version")
            .and_then(serde_json::Value::as_u64)
            .ok_or("the session has no version number")?;
        if version > u64::from(VERSION) {
            return Err(format!(
                "this session was written by a newer lfd-studio (version {version}); this one reads versions up to {VERSION}"
            ));
        }
        let session: Self =
            serde_json::from_value(value).map_err(|e| format!("malformed session: {e}"))?;
        session.check()?;
        Ok(session)
    }

    /// Cross-field checks serde cannot express.
    fn check(&self) -> Result<(), String> {
        if let Some(first) = self.demos.first() {
            if let Some(bad) = self.demos.iter().position(|d| d.dim() != first.dim()) {
                return Err(format!(
                    "demo {bad} has {} dimensions, demo 0 has {}",
                    self.demos[bad].dim(),
                    first.dim()
                ));
            }
        }
        let m = &self.models;
        if m.dmp_basis < 2
            || m.promp_basis < 2
            || !(m.duration_scale.is_finite() && m.duration_scale > 0.0)
        {
            return Err("invalid model settings (basis counts or duration)".into());
        }
        let p = &self.params;
        if p.k == 0
            || p.max_k == 0
            || p.resample < 2
            || !(p.regularization.is_finite() && p.regularization.is_sign_positive())
        {
            return Err("invalid fit parameters (K, resample count or regularisation)".into());
        }
        Ok(())
    }

    /// Every demo as one stroke (multi-stroke demos joined in time).
    pub fn demo_strokes(&self) -> Vec<Stroke> {
        self.demos.iter().map(Demonstration::concatenated).collect()
    }

    /// Reads demonstrations from the core's CSV format.
    pub fn import_csv(&mut self, text: &str) -> Result<usize, String> {
        let demos = lfd_core::trajectory::read_csv(text.as_bytes()).map_err(|e| e.to_string())?;
        if demos.iter().any(|d| d.dim() != 2) {
            return Err("the studio draws 2-D demonstrations; this CSV is not 2-D".into());
        }
        let n = demos.len();
        self.demos = demos;
        Ok(n)
    }

    /// The demonstrations as the core's CSV.
    pub fn export_csv(&self) -> Result<String, String> {
        let mut bytes = Vec::new();
        lfd_core::trajectory::write_csv(&self.demos, &mut bytes).map_err(|e| e.to_string())?;
        String::from_utf8(bytes).map_err(|e| e.to_string())
    }
}
