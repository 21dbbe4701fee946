//! The views' own state — what a view remembers between frames (a
//! rollout, a drag, the person driving) — as types below `state` (which
//! holds them in `UiState`) and `views` (which use them), so neither
//! imports the other's half. Caches of derived results live in
//! `derived`, not here.

use egui::Pos2;
use lfd_core::policy::{Drive, DriveMetrics, Pose};
use serde::Serialize;

/// Which stable system the view shows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub enum DsMethod {
    #[default]
    LpvDs,
    Seds,
}

/// The rollout's playback speeds (multiples of [`STEPS_PER_FRAME`]): ×1
/// shows the motion at about the demos' pace; the faster ones show where a
/// slow approach (SEDS near its attractor) ends without waiting for it.
pub const ROLLOUT_SPEEDS: [usize; 3] = [1, 4, 16];
/// The rollout's playback speed: RK4 steps a frame = `STEPS_PER_FRAME ×
/// speed`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RolloutSpeed(pub usize);

impl Default for RolloutSpeed {
    fn default() -> Self {
        Self(ROLLOUT_SPEEDS[0])
    }
}

/// A rollout in the view: its trail, how far it went, perturbations.
#[derive(Clone, Debug, Default, Serialize)]
pub struct DsRollout {
    pub trail: Vec<[f64; 2]>,
    pub steps: usize,
    pub perturbations: usize,
    pub done: bool,
}

/// What is being dragged in the view.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum DsDrag {
    Attractor,
    Point,
}

/// The view's transient state (never saved).
#[derive(Default)]
pub struct DsViewState {
    pub method: DsMethod,
    /// The rollout's playback speed, one of [`ROLLOUT_SPEEDS`] (×1 by default).
    pub speed: RolloutSpeed,
    pub rollout: Option<DsRollout>,
    pub dragging: Option<DsDrag>,
    /// Where the attractor was drawn (screen points, for tests).
    pub attractor_screen: Option<[f32; 2]>,
}

/// What the pointer does on the road canvas.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub enum PolicyTool {
    /// Drag to draw a new road's centre line.
    DrawRoad,
    /// Steer while driving (the pointer's direction from the vehicle).
    #[default]
    Steer,
}

/// A person driving (demonstrating, or labelling the learner's states).
#[derive(Clone, Debug, Default)]
pub struct Driving {
    pub pose: Option<Pose>,
    pub states: Vec<Vec<f64>>,
    pub actions: Vec<f64>,
    pub poses: Vec<Pose>,
    pub steps: usize,
    pub(crate) frames: usize,
    pub last_turn_rate: f64,
}

/// The user labelling a rollout's visited states (DAgger with the user as
/// the expert): one state per frame while the pointer is held down.
#[derive(Clone, Debug, Default)]
pub struct Labelling {
    pub poses: Vec<Pose>,
    pub states: Vec<Vec<f64>>,
    pub labels: Vec<f64>,
}

/// A lap of confidence-based autonomy with the user as the teacher: the
/// learner drives while confident; below `c₀` it stops and waits until the
/// user steers (button held, pointing where to go); the pair joins the
/// data and the learner is refitted at once.
#[derive(Clone, Debug, Default)]
pub struct CbaSession {
    pub pose: Option<Pose>,
    pub steps: usize,
    pub requests: usize,
    /// Stopped, asking for a demonstration.
    pub waiting: bool,
    pub poses: Vec<Pose>,
    pub confidences: Vec<f64>,
    pub(crate) frames: usize,
}

/// One point of the comparison: which method, expert labels used, and
/// the learner's lap on its own.
#[derive(Clone, Debug, Serialize)]
pub struct Compared {
    pub method: &'static str,
    pub labels: usize,
    pub metrics: DriveMetrics,
}

/// A forward model's mean prediction error (observation units) `h` steps
/// ahead, `h = 1…FORWARD_HORIZON`: on the drive it was learned from, and
/// on the learner's last lap.
#[derive(Clone, Debug, Serialize)]
pub struct ForwardErrors {
    pub on_teacher: Vec<f64>,
    pub on_learner: Option<Vec<f64>>,
}

/// The mode's transient state.
#[derive(Default)]
pub struct PolicyViewState {
    pub tool: PolicyTool,
    pub driving: Option<Driving>,
    pub labelling: Option<Labelling>,
    pub cba: Option<CbaSession>,
    pub(crate) drawn_road: Vec<[f64; 2]>,
    /// The last rollout of the learner alone and its measures.
    pub rollout: Option<(Drive, DriveMetrics)>,
    pub compared: Vec<Compared>,
    /// The learned forward model's error by horizon.
    pub forward: Option<ForwardErrors>,
    pub lesson: usize,
    pub presentation: bool,
    /// World → screen of the road canvas: centre, scale (points per m).
    pub(crate) frame: Option<(Pos2, [f64; 2], f32)>,
    /// Where the road canvas was drawn (screen points, for browser tests).
    pub canvas_rect: Option<[f32; 4]>,
}

/// One model's measured row.
#[derive(Clone, Debug, Serialize)]
pub struct RepresentationRow {
    pub model: crate::models::ModelId,
    pub label: &'static str,
    /// The core's measures (zeros, 8 pushed starts, when `error` says why
    /// there are none); the status shows their fields in the row itself.
    #[serde(flatten)]
    pub measures: lfd_core::representation::Measures,
    pub error: Option<String>,
}

/// A row reads as its measures (`row.stable`).
impl std::ops::Deref for RepresentationRow {
    type Target = lfd_core::representation::Measures;
    fn deref(&self) -> &Self::Target {
        &self.measures
    }
}
