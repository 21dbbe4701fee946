//! The Policies view's own state: the tool, a person driving or labelling,
//! a CBA lap taught by the user, the last rollouts, the comparison, the
//! forward model's errors, the lesson's step (never saved).

use egui::Pos2;
use lfd_core::policy::{Drive, DriveMetrics, Pose};
use serde::Serialize;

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
    /// Buttons pressed while background work (the learner's fit, a DAgger
    /// iteration) is under way: they run in order when it is done.
    pub waiting: std::collections::VecDeque<super::PolicyAction>,
    /// The method of the lap computed in the background.
    pub(crate) lap_method: Option<&'static str>,
    /// World → screen of the road canvas: centre, scale (points per m).
    pub(crate) frame: Option<(Pos2, [f64; 2], f32)>,
    /// Where the road canvas was drawn (screen points, for browser tests).
    pub canvas_rect: Option<[f32; 4]>,
}
